"""Position references and load-torque profiles: the paper's "random trajectory".

A :class:`Trajectory` is a move-and-hold position reference (mechanical rad): it starts
at ``theta0`` and at each move time ``times[i]`` goes to ``targets[i]``, either as a step
(the paper's reference, the default) or along a raised-cosine ramp of length ``ramp``
(s), which makes the reference C1 (continuous with a continuous slope). Optional
load-torque steps (N m) test disturbance rejection. Evaluation is vectorised, so the
kernel can take the reference at every control sample.

:func:`random_trajectory` draws the targets from ``numpy.random.default_rng(seed)``: the
same seed gives the same reference to the bit. Its defaults are the tuning reference:
0.6 s, moves every 0.1 s (at 0, 0.1, ..., 0.4 s) to targets uniform in +-pi rad, then a
final hold of 0.2 s in which a well-tuned loop settles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

__all__ = ["Trajectory", "random_trajectory", "time_optimal_motion"]

# Tolerance (s) when fitting moves into a duration, so that 0.4 / 0.1 counts as 4.
_T_TOL = 1e-12


def _real(name, value, lo=None, lo_open=False, why=""):
    """Refuse a value that is not a finite real (optionally >= or > lo); return a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} = {value!r}: must be a real number{why}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} = {value!r}: must be a finite number{why}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ValueError(
            f"{name} = {value!r}: allowed is {name} {'>' if lo_open else '>='} {lo:g}{why}"
        )
    return v


@dataclass(frozen=True)
class Trajectory:
    """A move-and-hold position reference with optional load-torque steps.

    Parameters
    ----------
    duration : float
        Length of the run (s), > 0.
    times : tuple of float
        Start times of the moves (s), strictly increasing, ``>= 0``; at least one.
    targets : tuple of float
        Mechanical position reached by each move (rad), finite, one per move.
    ramp : float
        Length of each move (s): 0 for a step (the reference jumps at ``times[i]`` and
        takes the new target there), > 0 for a raised-cosine ramp
        ``a + (b - a) (1 - cos(pi s / ramp)) / 2`` over ``0 <= s = t - times[i] <= ramp``.
        At most the shortest gap between moves, and the last move must end by
        ``duration``.
    theta0 : float
        Reference before the first move (rad).
    load_steps : tuple of (float, float)
        Load torque profile as ``(time (s), torque (N m))`` pairs, times strictly
        increasing and ``>= 0``: the load torque takes the given level from that time on
        (a level, not an increment); before the first pair it is 0.
    seed : int or None
        Seed the targets were drawn with, kept for the record (not used to evaluate).

    Notes
    -----
    Outside ``[0, duration]`` the reference is ``theta0`` before the first move and the
    last target after the last; the load keeps its last level.
    """

    duration: float
    times: tuple
    targets: tuple
    ramp: float = 0.0
    theta0: float = 0.0
    load_steps: tuple = field(default=())
    seed: int | None = None

    def __post_init__(self):
        o = "Trajectory"
        dur = _real(f"{o}.duration", self.duration, lo=0.0, lo_open=True, why=" (s)")
        times = np.asarray(self.times, dtype=float).ravel()
        targets = np.asarray(self.targets, dtype=float).ravel()
        if times.size < 1:
            raise ValueError(f"{o}.times = {self.times!r}: must hold at least one move time")
        if targets.size != times.size:
            raise ValueError(
                f"{o}.targets has {targets.size} entries and times {times.size}: "
                "must be one target per move"
            )
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(targets))):
            raise ValueError(f"{o}.times and {o}.targets must be finite (s, rad)")
        if times[0] < 0 or np.any(np.diff(times) <= 0):
            raise ValueError(
                f"{o}.times = {tuple(times.tolist())!r}: must be >= 0 and strictly increasing"
            )
        ramp = _real(f"{o}.ramp", self.ramp, lo=0.0, why=" (s)")
        if times.size > 1 and ramp > np.min(np.diff(times)) + _T_TOL:
            raise ValueError(
                f"{o}.ramp = {ramp!r} s: must not exceed the shortest gap between moves, "
                f"{np.min(np.diff(times)):g} s (ramps would overlap)"
            )
        if times[-1] + ramp > dur + _T_TOL:
            raise ValueError(
                f"{o}.duration = {dur!r} s: the last move ends at {times[-1] + ramp:g} s, "
                "after the end of the run"
            )
        theta0 = _real(f"{o}.theta0", self.theta0, why=" (rad)")
        steps = []
        for i, pair in enumerate(self.load_steps):
            if np.ndim(pair) != 1 or len(pair) != 2:
                raise ValueError(
                    f"{o}.load_steps[{i}] = {pair!r}: must be a (time s, torque N m) pair"
                )
            tl = _real(f"{o}.load_steps[{i}] time", pair[0], lo=0.0, why=" (s)")
            TL = _real(f"{o}.load_steps[{i}] torque", pair[1], why=" (N m)")
            if steps and tl <= steps[-1][0]:
                raise ValueError(
                    f"{o}.load_steps[{i}] time = {tl!r} s: load step times must be strictly "
                    f"increasing (previous {steps[-1][0]!r} s)"
                )
            steps.append((tl, TL))
        if self.seed is not None and (
            isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer))
        ):
            raise ValueError(f"{o}.seed = {self.seed!r}: must be a whole number or None")
        object.__setattr__(self, "duration", dur)
        object.__setattr__(self, "times", tuple(times.tolist()))
        object.__setattr__(self, "targets", tuple(targets.tolist()))
        object.__setattr__(self, "ramp", ramp)
        object.__setattr__(self, "theta0", theta0)
        object.__setattr__(self, "load_steps", tuple(steps))
        object.__setattr__(self, "seed", None if self.seed is None else int(self.seed))

    # --- derived ------------------------------------------------------------------------
    @property
    def n_moves(self) -> int:
        """Number of moves (-)."""
        return len(self.times)

    @property
    def final_hold(self) -> float:
        """Time from the end of the last move to the end of the run (s)."""
        return self.duration - (self.times[-1] + self.ramp)

    # --- evaluation ---------------------------------------------------------------------
    def reference(self, t):
        """Position reference at times ``t``.

        Parameters
        ----------
        t : array_like or float
            Times (s), finite; any shape.

        Returns
        -------
        numpy.ndarray or float
            Mechanical position reference theta_ref (rad), the shape of ``t``.
        """
        t = _times(t)
        starts = np.asarray(self.times)
        b = np.asarray(self.targets)
        a = np.concatenate(([self.theta0], b[:-1]))
        k = np.searchsorted(starts, t, side="right") - 1
        kk = np.maximum(k, 0)
        theta = b[kk]
        if self.ramp > 0:
            s = (t - starts[kk]) / self.ramp
            on = (k >= 0) & (s < 1.0)
            c = np.cos(np.pi * np.clip(s, 0.0, 1.0))
            d = b[kk] - a[kk]
            # from the nearer end, so that rounding never leaves [min(a, b), max(a, b)]
            ramped = np.where(s < 0.5, a[kk] + d * (0.5 * (1.0 - c)), b[kk] - d * (0.5 * (1.0 + c)))
            theta = np.where(on, ramped, theta)
        theta = np.where(k < 0, self.theta0, theta)
        return theta if theta.ndim else float(theta)

    def load_torque(self, t):
        """Load torque at times ``t``.

        Parameters
        ----------
        t : array_like or float
            Times (s), finite; any shape.

        Returns
        -------
        numpy.ndarray or float
            Load torque T_L (N m), the shape of ``t``; 0 before the first load step.
        """
        t = _times(t)
        if not self.load_steps:
            out = np.zeros_like(t)
        else:
            st = np.asarray([s[0] for s in self.load_steps])
            lv = np.concatenate(([0.0], [s[1] for s in self.load_steps]))
            out = lv[np.searchsorted(st, t, side="right")]
        return out if out.ndim else float(out)

    def sample(self, t):
        """Reference and load torque at times ``t``, as the simulation kernel takes them.

        Parameters
        ----------
        t : array_like
            Times (s), e.g. the control sample instants ``k / f_s``.

        Returns
        -------
        theta_ref : numpy.ndarray
            Mechanical position reference (rad), the shape of ``t``.
        T_L : numpy.ndarray
            Load torque (N m), the shape of ``t``.
        """
        t = np.asarray(t, dtype=float)
        return np.asarray(self.reference(t)), np.asarray(self.load_torque(t))

    def with_load_step(self, t0, TL):
        """A copy with one more load step: the load torque becomes ``TL`` from ``t0`` on.

        Parameters
        ----------
        t0 : float
            Time of the step (s), after any existing load step.
        TL : float
            New load torque level (N m).

        Returns
        -------
        Trajectory
            The new trajectory (validated again).
        """
        return replace(self, load_steps=self.load_steps + ((t0, TL),))


def _times(t):
    """``t`` as a float array (any shape), refusing NaN and inf."""
    t = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(t)):
        raise ValueError("t contains NaN or inf: times (s) must be finite")
    return t


def random_trajectory(
    duration=0.6,
    seed=0,
    n_moves=None,
    interval=0.1,
    amplitude=math.pi,
    hold_final=0.2,
    ramp=0.0,
    theta0=0.0,
    load_steps=(),
):
    """The paper's random trajectory: moves at a fixed interval to uniformly random targets.

    Move ``i`` starts at ``i * interval`` (the first at t = 0) and goes to a target drawn
    uniformly in ``[-amplitude, amplitude]`` by ``numpy.random.default_rng(seed)``; the
    last move ends at least ``hold_final`` before ``duration``. With the defaults: 0.6 s,
    moves at 0, 0.1, 0.2, 0.3 and 0.4 s, targets in +-pi rad (mechanical), steps, and a
    final hold of 0.2 s. Steps are the default because the paper uses steps; a ramp > 0
    gives a C1 reference, kinder to the current limit.

    Parameters
    ----------
    duration : float
        Length of the run (s), > 0.
    seed : int
        Seed of the target draw (-), a whole number >= 0; same seed, same reference.
    n_moves : int, optional
        Number of moves, >= 1. Default: as many as fit, ``floor((duration - hold_final -
        ramp) / interval) + 1``.
    interval : float
        Time between the starts of consecutive moves (s), > 0.
    amplitude : float
        Targets are uniform in ``[-amplitude, amplitude]`` (rad), ``amplitude >= 0``.
    hold_final : float
        Shortest final hold after the last move ends (s), ``0 <= hold_final < duration``
        (met to rounding: 0.6 - 4 * 0.1 is 0.19999999999999996 in floating point).
    ramp : float
        Length of each move (s): 0 for steps, else a raised-cosine ramp with
        ``ramp <= interval``.
    theta0 : float
        Initial position and reference before the first move (rad).
    load_steps : sequence of (float, float)
        Load-torque levels ``(time (s), torque (N m))``, see :class:`Trajectory`.

    Returns
    -------
    Trajectory
        The reference, with ``seed`` recorded.

    Raises
    ------
    ValueError
        On a non-finite or out-of-range argument, or when ``n_moves`` moves do not fit.
    """
    duration = _real("duration", duration, lo=0.0, lo_open=True, why=" (s)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed = {seed!r}: must be a whole number >= 0")
    interval = _real("interval", interval, lo=0.0, lo_open=True, why=" (s)")
    amplitude = _real("amplitude", amplitude, lo=0.0, why=" (rad)")
    hold_final = _real("hold_final", hold_final, lo=0.0, why=" (s)")
    if hold_final >= duration:
        raise ValueError(
            f"hold_final = {hold_final!r} s: must be shorter than duration = {duration!r} s"
        )
    ramp = _real("ramp", ramp, lo=0.0, why=" (s)")
    if ramp > interval:
        raise ValueError(
            f"ramp = {ramp!r} s: must not exceed interval = {interval!r} s (ramps would overlap)"
        )
    span = duration - hold_final - ramp  # latest start of the last move (s)
    if span < -_T_TOL:
        raise ValueError(
            f"ramp = {ramp!r} s: a move does not fit before the final hold "
            f"(duration - hold_final = {duration - hold_final:g} s)"
        )
    fit = math.floor(max(span, 0.0) / interval + 1e-9) + 1
    if n_moves is None:
        n = fit
    else:
        if isinstance(n_moves, bool) or not isinstance(n_moves, (int, np.integer)) or n_moves < 1:
            raise ValueError(f"n_moves = {n_moves!r}: must be a whole number >= 1")
        n = int(n_moves)
        if n > fit:
            raise ValueError(
                f"n_moves = {n}: at most {fit} moves every {interval:g} s fit in "
                f"duration = {duration:g} s with hold_final = {hold_final:g} s and "
                f"ramp = {ramp:g} s"
            )
    rng = np.random.default_rng(int(seed))
    targets = rng.uniform(-amplitude, amplitude, size=n)
    times = np.arange(n) * interval
    return Trajectory(
        duration=duration,
        times=tuple(times.tolist()),
        targets=tuple(targets.tolist()),
        ramp=ramp,
        theta0=theta0,
        load_steps=tuple(load_steps),
        seed=int(seed),
    )


def time_optimal_motion(traj, motor, drive, w_max, duty_max=1.0, fs=1e5, current_lag=False):
    """The fastest motion through ``traj``'s moves that the six-step drive allows, with no
    ripple of any kind: a reference for what the torque of a *move* costs in f2.

    The rotor starts at rest at the reference at ``t = 0``, where
    :func:`~bldc_course.simulate.simulate` starts it. Each move starts from rest at its
    time, accelerates at full duty ``duty_max``, cruises at the speed limit ``w_max``
    (rad/s) if it gets there, and brakes at full reverse duty so as to stop on its target.
    The drive is the duty-averaged six-step model in steady state (two phases in series,
    the inductance neglected): at mechanical speed ``w`` (rad/s) and duty ``d`` it gives
    the torque ``ke (d Vdc - 2 ke w) / R`` (N m), the torque-speed line from the stall
    torque ``ke Vdc / R`` to the no-load speed. With
    ``J w' = T - B w`` both acceleration and braking are first-order in ``w`` with the
    time constant ``J / (2 ke^2 / R + B)`` (the electromechanical 0.61 ms of the paper's
    motor), so every phase of a move has a closed form; a move too short to reach
    ``w_max`` peaks where its acceleration and braking curves meet (found by bisection).
    No load (``traj``'s load steps are ignored).

    Parameters
    ----------
    traj : Trajectory
        Step reference (``ramp`` is ignored: the motion is as fast as the drive allows).
    motor : MotorPars
    drive : DrivePars
    w_max : float
        Speed limit (rad/s), ``0 < w_max <`` the no-load speed.
    duty_max : float
        Duty limit (-), ``0 < duty_max <= 1``.
    fs : float
        Sample rate (Hz); samples at the bin centres ``(n + 1/2) / fs``.
    current_lag : bool
        Pass the torque through the first-order lag of the line current, ``Ls / R`` (s):
        the torque as far as a real current could follow the steps. The position stays
        that of the unlagged motion.

    Returns
    -------
    t, theta, torque : numpy.ndarray
        Sample times (s), mechanical position (rad), electromagnetic torque (N m).

    Raises
    ------
    ValueError
        When ``w_max`` or ``duty_max`` is out of range, or a move does not end before the
        next one starts (or the run ends).
    """
    ke, R, J, B = motor.ke, motor.R, motor.J, motor.B
    k_w = 2.0 * ke * ke / R + B  # torque lost per rad/s (N m s): back-EMF through 2R, friction
    tau = J / k_w  # s
    if not (0.0 < duty_max <= 1.0):
        raise ValueError(f"duty_max = {duty_max!r}: allowed is 0 < duty_max <= 1")
    T_s = ke * duty_max * drive.Vdc / R  # torque at standstill (N m)
    w_inf = T_s / k_w  # the speed the acceleration heads for (rad/s)
    if not (0.0 < w_max < w_inf):
        raise ValueError(
            f"w_max = {w_max!r} rad/s: allowed is 0 < w_max < {w_inf:.4g} rad/s, the no-load "
            "speed at duty_max"
        )

    def accel(w):  # time (s) and distance (rad) from rest to w
        ta = -tau * math.log1p(-w / w_inf)
        return ta, w_inf * ta - w * tau

    def brake(w):  # time (s) and distance (rad) from w to rest
        tb = tau * math.log1p(w / w_inf)
        return tb, w * tau - w_inf * tb

    def peak(D):  # peak speed (rad/s) of a move of D (rad)
        if accel(w_max)[1] + brake(w_max)[1] <= D:
            return w_max
        lo, hi = 0.0, w_max
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if accel(mid)[1] + brake(mid)[1] > D else (mid, hi)
        return 0.5 * (lo + hi)

    t = (np.arange(int(round(traj.duration * fs))) + 0.5) / fs
    prev = float(traj.reference(0.0))  # where simulate() starts the rotor (a move at 0 is done)
    theta = np.full_like(t, prev)
    torque = np.zeros_like(t)
    ends = list(traj.times[1:]) + [traj.duration]
    for t0, t1, target in zip(traj.times, ends, traj.targets, strict=True):
        D, sgn = abs(target - prev), math.copysign(1.0, target - prev)
        wp = peak(D) if D > 0 else 0.0
        (ta, xa), (tb, xb) = accel(wp), brake(wp)
        tc = (D - xa - xb) / wp if wp > 0 else 0.0
        if t0 + ta + tc + tb > t1:
            raise ValueError(
                f"the move at {t0:g} s takes {1e3 * (ta + tc + tb):.3g} ms and does not end "
                f"before the next one or the end of the run, at {t1:g} s"
            )
        seg = t >= t0  # this move and the hold after it (the next move overwrites)
        u = t[seg] - t0
        e_a = np.exp(-u / tau)
        v = np.maximum(u - ta - tc, 0.0)
        e_b = np.exp(-v / tau)
        w_a = w_inf * (1.0 - e_a)  # accelerating (rad/s)
        w_b = (wp + w_inf) * e_b - w_inf  # braking
        x_b = xa + wp * tc + (wp - w_b) * tau - w_inf * v  # braking (rad)
        phases = [u < ta, u < ta + tc, u < ta + tc + tb]  # accelerate, cruise, brake
        x = np.select(phases, [w_inf * u - w_a * tau, xa + wp * (u - ta), x_b], D)
        T = np.select(phases, [T_s - (k_w - B) * w_a, B * wp, -T_s - (k_w - B) * w_b], 0.0)
        theta[seg] = prev + sgn * x
        torque[seg] = sgn * T
        prev = target
    if current_lag:  # y[n] = a y[n-1] + (1 - a) x[n], the step-invariant first-order lag
        from scipy.signal import lfilter

        a = math.exp(-1.0 / (fs * motor.Ls / R))
        torque = lfilter([1.0 - a], [1.0, -a], torque)
    return t, theta, torque
