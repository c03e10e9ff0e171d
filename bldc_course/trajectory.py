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

:func:`smooth_trajectory` is a reference the drive can follow: seeded random targets
reached by jerk-limited moves (a double-S profile with limited speed, acceleration and
jerk, well inside the drive's limits, :func:`drive_limits`), each followed by a seeded
random hold. With steps the speed limit decides the IAE (a step of ``d`` costs at least
``d^2 / (2 w_max)``); a followable reference makes f1 measure tracking.
:func:`reference_trajectory` picks one of the kinds in :data:`REFERENCES` by name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

__all__ = [
    "Trajectory",
    "SmoothTrajectory",
    "random_trajectory",
    "smooth_trajectory",
    "drive_limits",
    "LOOP_LIMITS",
    "scurve_durations",
    "REFERENCES",
    "reference_trajectory",
    "time_optimal_motion",
]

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


# --- a reference the drive can follow ---------------------------------------------------
#: Defaults of :func:`smooth_trajectory` as fractions of :func:`drive_limits` (-): the
#: speed at half the cascade's speed limit (the position PID can then add as much again
#: to correct an error), the acceleration at a twentieth of the torque limit over J
#: (6.4e3 rad/s^2 for the paper's motor: six-step's 61 mN m at 50 rad/s is the smaller
#: limit; 50 rad/s in 9.8 ms, a torque of 3.1 mN m), the jerk such that the acceleration
#: builds up in 2 ms.
SMOOTH_SPEED_FRACTION = 0.5
SMOOTH_ACCEL_FRACTION = 0.05
SMOOTH_JERK_TIME = 2e-3


#: The cascade's limits :func:`drive_limits` uses without a ``loop``: those of the default
#: :class:`bldc_course.simulate.LoopCfg` (speed rad/s, q current A, duty -).
LOOP_LIMITS = {"w_max": 100.0, "i_max": 1.0, "duty_max": 1.0}


def drive_limits(motor=None, drive=None, loop=None, speed=None):
    """The speed (rad/s) and acceleration (rad/s^2) limits of the cascade's drive.

    The speed limit is the position PID's output limit ``loop.w_max``. The torque limit
    is the smaller of the two schemes' at ``speed``: FOC's q-current limit,
    ``1.5 ke i_max`` (N m), and six-step's torque at full duty, ``ke (duty_max Vdc -
    2 ke w) / R``; less friction ``B w``, over ``J``. A reference within both can be
    followed by either scheme, so the two compare on the same reference.

    Parameters
    ----------
    motor, drive : MotorPars, DrivePars, optional
        Defaults: the paper's motor, 12 V.
    loop : LoopCfg, optional
        The cascade (its ``w_max``, ``i_max``, ``duty_max``); default
        :data:`LOOP_LIMITS`, the defaults of :class:`bldc_course.simulate.LoopCfg` (this
        module sits below ``simulate`` and does not import it; a test keeps the two equal).
    speed : float, optional
        Speed at which the torque is taken (rad/s), default ``loop.w_max``.

    Returns
    -------
    w_max : float
        Speed limit (rad/s).
    a_max : float
        Acceleration limit (rad/s^2), > 0 (or <= 0 if the drive has no torque left at
        ``speed``).
    """
    from .params import DrivePars, MotorPars

    m = motor or MotorPars()
    d = drive or DrivePars()
    lim = LOOP_LIMITS if loop is None else {k: getattr(loop, k) for k in LOOP_LIMITS}
    w = lim["w_max"] if speed is None else float(speed)
    t_foc = 1.5 * m.ke * lim["i_max"]
    t_six = m.ke * (lim["duty_max"] * d.Vdc - 2.0 * m.ke * w) / m.R
    return lim["w_max"], (min(t_foc, t_six) - m.B * w) / m.J


def scurve_durations(distance, v_max, a_max, j_max):
    """Phase lengths of the rest-to-rest double-S move (Biagiotti and Melchiorri, 3.4).

    Parameters
    ----------
    distance : float
        Length of the move (rad), >= 0.
    v_max, a_max, j_max : float
        Limits (rad/s, rad/s^2, rad/s^3), > 0.

    Returns
    -------
    Tj : float
        Length of each jerk phase (s).
    Ta : float
        Length of the acceleration (and of the deceleration) (s).
    Tv : float
        Length of the cruise (s); the move lasts ``2 Ta + Tv``.
    """
    D = abs(float(distance))
    if D == 0.0:
        return 0.0, 0.0, 0.0
    if v_max * j_max >= a_max * a_max:
        Tj = a_max / j_max
        Ta = Tj + v_max / a_max
    else:
        Tj = math.sqrt(v_max / j_max)
        Ta = 2.0 * Tj
    Tv = D / v_max - Ta
    if Tv < 0.0:  # v_max is not reached
        Tv = 0.0
        if D >= 2.0 * a_max**3 / j_max**2:
            Tj = a_max / j_max
            Ta = 0.5 * Tj + math.sqrt((0.5 * Tj) ** 2 + D / a_max)
        else:
            Tj = (D / (2.0 * j_max)) ** (1.0 / 3.0)
            Ta = 2.0 * Tj
    return Tj, Ta, Tv


def _scurve_position(s, D, Tj, Ta, Tv, j):
    """Travelled distance (rad) at times ``s`` (s) into a double-S move of ``D`` > 0."""
    durs = [Tj, Ta - 2 * Tj, Tj, Tv, Tj, Ta - 2 * Tj, Tj]
    jerks = [j, 0.0, -j, 0.0, -j, 0.0, j]
    starts = np.concatenate(([0.0], np.cumsum(durs)))
    p0, v0, a0 = [0.0], [0.0], [0.0]
    for dur, jk in zip(durs, jerks, strict=True):  # the state at each phase's start
        p, v, a = p0[-1], v0[-1], a0[-1]
        p0.append(p + v * dur + a * dur**2 / 2 + jk * dur**3 / 6)
        v0.append(v + a * dur + jk * dur**2 / 2)
        a0.append(a + jk * dur)
    k = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, 6)
    u = s - starts[k]
    jk = np.asarray(jerks)[k]
    x = np.asarray(p0)[k] + np.asarray(v0)[k] * u + np.asarray(a0)[k] * u**2 / 2 + jk * u**3 / 6
    # from the nearer end, so that rounding never leaves [0, D] or misses D at the end
    return np.where(s >= starts[-1], D, np.clip(x, 0.0, D))


@dataclass(frozen=True)
class SmoothTrajectory(Trajectory):
    """A move-and-hold reference whose moves are double-S profiles (C2: continuous
    position, speed and acceleration) with limited speed, acceleration and jerk.

    Parameters
    ----------
    duration, times, targets, theta0, load_steps, seed
        As :class:`Trajectory`; ``ramp`` must be 0 (each move's length follows from its
        distance and the limits, :func:`scurve_durations`).
    v_max : float
        Speed limit of the moves (rad/s), > 0.
    a_max : float
        Acceleration limit (rad/s^2), > 0.
    j_max : float
        Jerk limit (rad/s^3), > 0.

    Notes
    -----
    Each move must end before the next starts and by ``duration``.
    """

    v_max: float = 50.0
    a_max: float = 6.4e3
    j_max: float = 3.2e6

    def __post_init__(self):
        super().__post_init__()
        o = "SmoothTrajectory"
        if self.ramp != 0.0:
            raise ValueError(f"{o}.ramp = {self.ramp!r}: must be 0 (moves are double-S profiles)")
        for name in ("v_max", "a_max", "j_max"):
            unit = {"v_max": "rad/s", "a_max": "rad/s^2", "j_max": "rad/s^3"}[name]
            v = _real(f"{o}.{name}", getattr(self, name), lo=0.0, lo_open=True, why=f" ({unit})")
            object.__setattr__(self, name, v)
        ends = self.move_ends
        nxt = list(self.times[1:]) + [self.duration]
        for i, (e, t1) in enumerate(zip(ends, nxt, strict=True)):
            if e > t1 + _T_TOL:
                raise ValueError(
                    f"{o}: move {i} ends at {e:.6g} s, after "
                    + ("the end of the run" if i == len(ends) - 1 else "the next move starts")
                    + f" ({t1:.6g} s); allowed is a move that ends before"
                )

    @property
    def move_ends(self):
        """End time of each move (s)."""
        prev = [self.theta0] + list(self.targets[:-1])
        return tuple(
            t0 + 2 * ta + tv
            for t0, a, b in zip(self.times, prev, self.targets, strict=True)
            for _, ta, tv in [scurve_durations(b - a, self.v_max, self.a_max, self.j_max)]
        )

    @property
    def final_hold(self) -> float:
        """Time from the end of the last move to the end of the run (s)."""
        return self.duration - self.move_ends[-1]

    def reference(self, t):
        """Position reference at times ``t`` (rad): :meth:`Trajectory.reference` with
        double-S moves."""
        t = _times(t)
        theta = np.full(t.shape, self.theta0, dtype=float)
        prev = self.theta0
        for t0, b in zip(self.times, self.targets, strict=True):
            D = b - prev
            Tj, Ta, Tv = scurve_durations(D, self.v_max, self.a_max, self.j_max)
            on = t >= t0
            if D != 0.0:
                x = _scurve_position(t[on] - t0, abs(D), Tj, Ta, Tv, self.j_max)
                theta[on] = prev + math.copysign(1.0, D) * x
            else:
                theta[on] = b
            prev = b
        return theta if theta.ndim else float(theta)


def smooth_trajectory(
    duration=0.6,
    seed=0,
    amplitude=math.pi,
    hold=(0.03, 0.08),
    hold_final=0.15,
    v_max=None,
    a_max=None,
    j_max=None,
    motor=None,
    drive=None,
    loop=None,
    theta0=0.0,
    load_steps=(),
):
    """A seeded random move-and-hold reference the drive can follow.

    From ``theta0`` at rest, draw (``numpy.random.default_rng(seed)``) a hold uniform in
    ``hold`` and a target uniform in ``[-amplitude, amplitude]``; after the hold, move to
    the target along a double-S profile (:class:`SmoothTrajectory`), and repeat while the
    move and ``hold_final`` still fit in ``duration`` (the draw that does not fit is
    dropped). The same seed gives the same reference to the bit.

    Parameters
    ----------
    duration : float
        Length of the run (s), > 0.
    seed : int
        Seed (-), a whole number >= 0.
    amplitude : float
        Targets uniform in +-amplitude (rad), >= 0.
    hold : (float, float)
        Range of the hold before each move (s), ``0 < lo <= hi``.
    hold_final : float
        Shortest hold after the last move (s), ``0 <= hold_final < duration``.
    v_max, a_max, j_max : float, optional
        Limits (rad/s, rad/s^2, rad/s^3). Defaults: :data:`SMOOTH_SPEED_FRACTION` of the
        speed limit and :data:`SMOOTH_ACCEL_FRACTION` of the acceleration limit of
        :func:`drive_limits`, the jerk that builds the acceleration in
        :data:`SMOOTH_JERK_TIME`. ``v_max`` above the speed limit or ``a_max`` above the
        acceleration limit at ``v_max`` is refused: the drive could not follow.
    motor, drive, loop : MotorPars, DrivePars, LoopCfg, optional
        The drive whose limits bound the reference; defaults as :func:`drive_limits`.
    theta0 : float
        Start position (rad).
    load_steps : sequence of (float, float)
        As :class:`Trajectory`.

    Returns
    -------
    SmoothTrajectory

    Raises
    ------
    ValueError
        On an out-of-range argument, limits beyond the drive's, or when not one move fits.
    """
    duration = _real("duration", duration, lo=0.0, lo_open=True, why=" (s)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed = {seed!r}: must be a whole number >= 0")
    amplitude = _real("amplitude", amplitude, lo=0.0, why=" (rad)")
    hold_final = _real("hold_final", hold_final, lo=0.0, why=" (s)")
    if hold_final >= duration:
        raise ValueError(
            f"hold_final = {hold_final!r} s: must be shorter than duration = {duration!r} s"
        )
    if np.ndim(hold) != 1 or len(hold) != 2:
        raise ValueError(f"hold = {hold!r}: must be a pair (shortest, longest) in s")
    h_lo = _real("hold[0]", hold[0], lo=0.0, lo_open=True, why=" (s)")
    h_hi = _real("hold[1]", hold[1], lo=h_lo, why=" (s), at least hold[0]")
    w_lim, _ = drive_limits(motor, drive, loop)
    v = SMOOTH_SPEED_FRACTION * w_lim if v_max is None else v_max
    v = _real("v_max", v, lo=0.0, lo_open=True, why=" (rad/s)")
    if v > w_lim:
        raise ValueError(
            f"v_max = {v!r} rad/s: allowed is 0 < v_max <= {w_lim:g} rad/s, the speed limit "
            "of the cascade (LoopCfg.w_max)"
        )
    a_lim = drive_limits(motor, drive, loop, speed=v)[1]
    a = SMOOTH_ACCEL_FRACTION * a_lim if a_max is None else a_max
    a = _real("a_max", a, lo=0.0, lo_open=True, why=" (rad/s^2)")
    if a > a_lim:
        raise ValueError(
            f"a_max = {a!r} rad/s^2: allowed is 0 < a_max <= {a_lim:.4g} rad/s^2, the "
            f"drive's torque limit over J at v_max = {v:g} rad/s"
        )
    j = a / SMOOTH_JERK_TIME if j_max is None else j_max
    j = _real("j_max", j, lo=0.0, lo_open=True, why=" (rad/s^3)")
    rng = np.random.default_rng(int(seed))
    times, targets = [], []
    t, prev = 0.0, float(theta0)
    while True:
        h = rng.uniform(h_lo, h_hi)
        x = rng.uniform(-amplitude, amplitude)
        _, ta, tv = scurve_durations(x - prev, v, a, j)
        if t + h + 2 * ta + tv + hold_final > duration:
            break
        times.append(t + h)
        targets.append(x)
        t, prev = t + h + 2 * ta + tv, x
    if not times:
        raise ValueError(
            f"duration = {duration!r} s: not one move (hold {h_lo:g}-{h_hi:g} s, a move of up "
            f"to {2 * amplitude:g} rad at {v:g} rad/s) fits before the final hold of "
            f"{hold_final:g} s"
        )
    return SmoothTrajectory(
        duration=duration, times=tuple(times), targets=tuple(targets), theta0=theta0,
        load_steps=tuple(load_steps), seed=int(seed), v_max=v, a_max=a, j_max=j,
    )  # fmt: skip


#: The kinds of reference :func:`reference_trajectory` makes: the paper's steps
#: (:func:`random_trajectory`'s defaults) and one the drive can follow
#: (:func:`smooth_trajectory`'s).
REFERENCES = ("steps", "smooth")


def reference_trajectory(kind="steps", seed=0, duration=None, motor=None, drive=None, loop=None):
    """The tuning reference of a kind in :data:`REFERENCES`.

    Parameters
    ----------
    kind : str
        ``"steps"`` (the paper's) or ``"smooth"`` (:func:`smooth_trajectory`).
    seed : int
        Seed of the reference.
    duration : float, optional
        Length (s); default 0.6 s.
    motor, drive, loop : optional
        The drive whose limits bound a smooth reference.

    Returns
    -------
    Trajectory
    """
    if kind not in REFERENCES:
        raise ValueError(f"reference = {kind!r}: allowed are {', '.join(REFERENCES)}")
    kw = {} if duration is None else {"duration": duration}
    if kind == "steps":
        return random_trajectory(seed=seed, **kw)
    return smooth_trajectory(seed=seed, motor=motor, drive=drive, loop=loop, **kw)
