"""Compose motor, inverter and controller, run the compiled kernel, return a ``Result``.

``run_open_loop`` drives the motor with a fixed command (a signed duty for six-step, a
rotor-frame voltage vector for three-leg modulation), for the model lectures and the
reference figures.  Closed-loop simulation (cascaded position control) is
:func:`bldc_course.simulate.simulate`, built on the same kernel call.
"""

from __future__ import annotations

import functools
import math
import os
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import control as ctl
from . import kernel as K
from . import objectives as obj
from .defaults import default_gains
from .params import DT_MAX_DEFAULT, DrivePars, MotorPars, ParameterError, SimCfg
from .plant import SHAPE_CODES

__all__ = [
    "Result",
    "run_open_loop",
    "simulate",
    "simulate_speed",
    "LoopCfg",
    "default_trajectory",
    "SCHEMES",
    "FIDELITIES",
]

SCHEMES = {"six-step": K.SCHEME_SIX_STEP, "foc": K.SCHEME_FOC}
FIDELITIES = {"switching": 0, "average": 1}

#: Largest initial speed, as a multiple of the no-load speed ``Vdc / (2 ke)`` (-). The
#: kernel freezes the back-EMF over an interval of up to ``dt_max`` (50 us); at 10 x the
#: paper motor's no-load speed the electrical angle turns 0.45 rad in that time and the
#: energy balance still closes to 0.1 % (six-step) and 0.25 % (FOC) of its largest term,
#: at 50 x six-step's is off by 1.6 % and at 78 x (1e4 rad/s) by 3 %: the numerics no
#: longer hold.
OMEGA0_MAX = 10.0

#: Largest load torque, as a multiple of the stall torque ``ke Vdc / R`` (-) (two phases
#: in series at full duty; 0.1 N m for the paper's motor at 12 V). A load beyond a few
#: stall torques is more than the motor can hold or brake at any speed: the rotor runs
#: away until the kernel's guard (100 x the no-load speed) stops the run, flagged
#: ``failed``. Three orders of magnitude beyond stall a load is a slip of units; it is
#: refused before the run.
LOAD_MAX = 1000.0

#: Largest electrical angle ``p |theta|`` a run may start at (rad): a double resolves an
#: angle of 1e6 rad to 1.2e-10 rad; beyond, the Hall sectors and the back-EMF shape lose
#: their resolution (at 1e20 rad a step of the angle rounds away entirely).
ANGLE_MAX = 1e6

#: Largest energy-balance residual of a run, as a share of its largest energy term (-),
#: beyond which the run is flagged ``failed`` (the numerics did not hold). Valid runs
#: close the balance to 0.2 % of it or better: over the 6700 runs of the tests and the
#: lectures (tuning included) at most 0.2 % (a 20 us electrical time constant), most of
#: them 0.01-0.05 %; the tests ask for 0.1 % of the DC energy.
ENERGY_TOL = 1e-2

#: A run whose kernel intervals (all candidates) are estimated above this count gets a
#: one-line RuntimeWarning before it starts (-): at the kernel's 1-5 million intervals a
#: second, a minute or more. The default closed loop takes 2.4e4 (six-step) to 6.4e4
#: (FOC); the largest run of the tests and lectures is estimated at 8.4e5.
INTERVALS_WARN = 1e8

#: A run estimated above this count of kernel intervals is refused (-): hours of CPU time.
INTERVALS_MAX = 1e10

#: :meth:`Result.summary` gives the relative torque ripple only where the mean torque is
#: at least this share of the torque's RMS (-).
RIPPLE_MEAN_SHARE = 0.1


class Series(dict):
    """Time series by name; the d/q currents and the Hall sector are derived on demand.

    ``id``, ``iq`` (A): amplitude-invariant Clarke and Park of the sampled phase currents
    on the d axis ``theta_e + pi``; ``sector`` (0..5): the Hall sector of ``theta_e``.
    """

    DERIVED = ("id", "iq", "sector")

    def __init__(self, data, pole_pairs):
        super().__init__(data)
        self.pole_pairs = pole_pairs

    def __missing__(self, key):
        if key not in self.DERIVED:
            raise KeyError(key)
        th_e = self["theta_m"] * self.pole_pairs
        if key == "sector":
            self[key] = np.floor((th_e - np.pi / 6) / (np.pi / 3)) % 6
            return self[key]
        alpha = (2 * self["ia"] - self["ib"] - self["ic"]) / 3
        beta = (self["ib"] - self["ic"]) / np.sqrt(3)
        c, s_ = np.cos(th_e + np.pi), np.sin(th_e + np.pi)
        self["id"] = c * alpha + s_ * beta
        self["iq"] = -s_ * alpha + c * beta
        return self[key]

    def __contains__(self, key):
        return key in self.DERIVED or super().__contains__(key)

    def row(self, k):
        """The series of candidate k (1-D arrays)."""
        return Series({n: v[k] for n, v in self.items()}, self.pole_pairs)


@dataclass
class Result:
    """Time series and figures of one simulation (a batch of candidates).

    Every time series is an array of shape ``(n_candidates, n_samples)`` (or
    ``(n_samples,)`` when a single candidate was simulated), sampled at ``t`` (s).

    Attributes
    ----------
    t : numpy.ndarray
        Sample times (s).
    ia, ib, ic : numpy.ndarray
        Phase currents (A).
    omega : numpy.ndarray
        Mechanical speed (rad/s).
    theta_m : numpy.ndarray
        Mechanical angle (rad).
    torque : numpy.ndarray
        Electromagnetic torque at the sample instant (N m).
    torque_mean, torque_sq_mean : numpy.ndarray
        Exact mean of the torque (N m) and of its square (N^2 m^2) over the bin that ends
        at each sample (closed form, independent of the sampling rate); the kernel keeps
        ``torque_sq_mean >= torque_mean**2``, which the closed form can miss by rounding.
    va, vb, vc : numpy.ndarray
        Terminal voltages from the DC-link minus rail (V); a floating terminal shows
        ``e_x + v_n``.
    theta_ref, omega_ref, command, id, iq, iq_ref : numpy.ndarray
        Position reference (rad), speed reference (rad/s), the controller's output (duty
        (-) for six-step, q voltage (V) for FOC), d and q currents (A), q-current
        reference (A). Each sample shows what the controller saw and computed at its
        last sampling instant before it (the one-sample delay); the first sample shows
        the reference the run starts on, and zero commands.
    sector : numpy.ndarray
        Hall sector 0..5 (-).
    energy : dict
        Energies over the run (J): ``dc`` drawn from the DC link, ``copper`` loss,
        ``friction`` loss, ``load`` work, change of ``kinetic`` and ``magnetic`` energy,
        and ``residual`` = dc minus the other five.
    stats : dict
        Over the statistics window ``window`` (the last half by default; up to the abort
        for a run that diverged): ``speed_mean`` (rad/s), ``current_peak`` (A, the
        largest phase current at the ends of the kernel's intervals), ``torque_mean``
        (N m), ``torque_rms`` (N m), ``torque_ac_rms`` (N m, RMS of torque minus its
        mean: the ripple), ``torque_ripple`` (-, ``torque_ac_rms`` over |mean|, inf for
        a zero mean; see :meth:`summary` for when it means something), ``n_intervals``
        (-); and over the whole run: ``diverged`` (bool, the kernel's guard stopped the
        run), ``t_diverged`` (s, when; 0 if it did not), ``energy_error`` (-, |residual|
        over the largest energy term; inf if not finite) and ``failed`` (bool: diverged,
        or the numerics did not hold: an energy error above :data:`ENERGY_TOL`, or a mean
        square of the torque below zero).
    window : tuple of float
        Start and end of the statistics window (s).
    objectives : dict
        Closed loop only (:func:`simulate`): ``iae`` (rad s), ``thd`` (-),
        ``final_error`` (rad), ``failed`` (bool), ``hold_error`` (rad), ``settled``
        (bool); see :func:`simulate`.
    """

    t: np.ndarray
    series: dict
    energy: dict
    stats: dict
    window: tuple
    settings: dict = field(default_factory=dict)
    single: bool = False
    objectives: dict = field(default_factory=dict)
    limits: dict = field(default_factory=dict)

    def __getattr__(self, name):
        series = self.__dict__.get("series", {})
        if name in series:
            return series[name]
        raise AttributeError(name)

    def __dir__(self):
        return list(super().__dir__()) + list(self.series) + list(Series.DERIVED)

    def summary(self, k: int = 0) -> dict:
        """The scalar figures of candidate k as a plain dict (SI units).

        Keys: ``speed_mean`` (rad/s), ``current_peak`` (A), ``torque_mean`` (N m),
        ``torque_ripple`` (-), ``torque_ac_rms`` (N m), over the statistics window
        ``window_start`` .. ``window_end`` (s; the last half of the run by default, so a
        start-up transient is not in them: ``run_open_loop(..., stats_from=0)`` takes the
        whole run; a diverged run's window ends where it was stopped, and its figures
        are None if that was before the window); ``failed`` (bool) and ``reason`` (str, or
        None); ``energy`` (J, over the whole run, as :attr:`energy`). A closed-loop run adds
        ``settled`` (bool) and ``hold_error`` (rad) of its :attr:`objectives`.

        ``torque_ripple`` is the relative ripple ``torque_ac_rms / |torque_mean|``. It is
        None where the mean is less than :data:`RIPPLE_MEAN_SHARE` (a tenth) of the
        torque's RMS: a torque that averages to nearly nothing (a hold, a move and its
        braking, friction alone) has a ratio that measures how small the mean is, not
        the ripple (the default closed loop's mean of 2e-6 N m gives thousands); read
        ``torque_ac_rms`` there.

        ``failed`` is True when the kernel's guard stopped a diverging run, when the
        energy balance does not close to :data:`ENERGY_TOL` (the numerics did not hold)
        or, closed loop, when the candidate was penalised (``objectives["failed"]``).
        ``reason`` says which, in one line, or that a closed loop did not settle (its
        position error over the final hold beyond
        :data:`bldc_course.objectives.SETTLE_TOL`); None for a run that is neither.

        Parameters
        ----------
        k : int
            Candidate (row of the batch); 0 for a single candidate.
        """

        def pick(x):
            a = np.asarray(x)
            return a.item() if a.ndim == 0 else a[k].item()

        start, end = float(self.window[0]), float(self.window[1])
        if pick(self.stats["diverged"]):
            end = min(end, pick(self.stats["t_diverged"]))
        keys = ("speed_mean", "current_peak", "torque_mean")
        if end > start:
            out = {key: pick(self.stats[key]) for key in keys}
            tm = out["torque_mean"]
            rms = pick(self.stats["torque_rms"])
            meaningful = abs(tm) >= RIPPLE_MEAN_SHARE * rms and abs(tm) > 0.0
            out["torque_ripple"] = pick(self.stats["torque_ripple"]) if meaningful else None
            out["torque_ac_rms"] = pick(self.stats["torque_ac_rms"])
        else:  # stopped before the window: no statistics
            out = dict.fromkeys(keys + ("torque_ripple", "torque_ac_rms"))
        out["window_start"] = start
        out["window_end"] = max(end, start)
        o = self.objectives
        failed = bool(pick(self.stats["failed"]))
        if o:
            failed = failed or bool(pick(o["failed"]))
            out["settled"] = bool(pick(o["settled"]))
            out["hold_error"] = pick(o["hold_error"])
        out["failed"] = failed
        out["reason"] = self.reason(k)
        out["energy"] = {key: pick(v) for key, v in self.energy.items()}
        return out

    def reason(self, k: int = 0):
        """Why candidate k's figures are not a meaningful result, in one line, or None.

        See :meth:`summary` (``failed``, ``reason``).

        Parameters
        ----------
        k : int
            Candidate (row of the batch); 0 for a single candidate.
        """

        def pick(x):
            a = np.asarray(x)
            return a.item() if a.ndim == 0 else a[k].item()

        st, lim = self.stats, self.limits
        if pick(st["diverged"]):
            return (
                f"diverged: at t = {pick(st['t_diverged']):.4g} s the phase currents or the "
                "speed left the kernel's bounds (sum of |i| up to "
                f"{lim.get('current', math.nan):.4g} A, 600 x the locked-rotor current; |speed| "
                f"up to {lim.get('speed', math.nan):.4g} rad/s, 100 x the no-load speed) or "
                "stopped being finite, and the run was stopped there"
            )
        err = pick(st["energy_error"])
        if pick(st["failed"]):
            return (
                "the numerics do not hold: the energy balance is off by "
                f"{100 * err:.3g} % of its largest term (allowed {100 * ENERGY_TOL:g} %; "
                "valid runs close it to 0.2 % or better); the kernel's frozen back-EMF holds "
                f"for speeds up to about {OMEGA0_MAX:g} x the no-load speed "
                f"({lim.get('speed_no_load', math.nan) * OMEGA0_MAX:.6g} rad/s) and loads "
                "the motor can hold"
            )
        o = self.objectives
        if not o:
            return None
        if pick(o["failed"]):
            return (
                "penalised: an objective is undefined or at its penalty (no torque to "
                "measure f2 against, or a non-finite result); the tuning ranks it last"
            )
        if not pick(o["settled"]):
            return (
                f"not settled: the position error reaches {pick(o['hold_error']):.3g} rad "
                "in the second half of the final hold, beyond SETTLE_TOL = "
                f"{obj.SETTLE_TOL:g} rad (a limit cycle, an unstable loop or one too "
                "slow for the hold)"
            )
        return None


def _check_duration(duration, drive):
    if isinstance(duration, bool) or not isinstance(duration, (int, float)):
        raise ParameterError(f"duration = {duration!r}: must be a number of seconds > 0")
    if not math.isfinite(duration) or duration <= 0:
        raise ParameterError(f"duration = {duration!r}: must be a finite time > 0 s")
    n = int(round(duration / drive.T_pwm))
    if n < 2:
        raise ParameterError(
            f"duration = {duration!r} s: must span at least two PWM periods ({2 * drive.T_pwm:g} s)"
        )
    if n > 200_000_000:
        raise ParameterError(f"duration = {duration!r} s: more than 2e8 PWM periods")
    return n


#: Share of the machine's physical memory one simulation may take for its arrays (-).
MEMORY_SHARE = 0.5


@functools.lru_cache(maxsize=1)
def _physical_memory():
    """This machine's physical memory (bytes), or None where the OS does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):
        return None


def _check_memory(n_cand, n_out, n_per, m_win=1):
    """Refuse a run whose arrays would not fit in memory, before any is made.

    The output record (``n_cand`` candidates x ``kernel.N_CH`` channels x ``n_out``
    samples), the per-period arrays (times, load, reference: ``n_per`` each) and the
    kernel's PWM schedule of a period (six arrays of ``8 + m_win`` entries, ``m_win`` the
    back-EMF freeze windows of a period, per candidate running at once), 8 B a number,
    against :data:`MEMORY_SHARE` of the physical memory (4 GiB where the OS does not
    report it). A long run at a fine output rate would otherwise fill a laptop's memory
    and swap for minutes before numpy gives up.
    """
    sched = 6.0 * (8 + m_win) * min(max(n_cand, 1), os.cpu_count() or 1)
    need = 8.0 * (n_cand * K.N_CH * n_out + 4 * n_per + sched)
    phys = _physical_memory()
    limit = MEMORY_SHARE * phys if phys else 4.0 * 2**30
    if need > limit:
        gib = 2.0**30
        if 8.0 * sched > 0.5 * need:
            raise ParameterError(
                f"the run would need {need / gib:.1f} GiB for the kernel's schedule of "
                f"{m_win} back-EMF freeze windows per PWM period (the interval cap against "
                f"the period); allowed is {limit / gib:.1f} GiB ({MEMORY_SHARE:g} of this "
                "machine's memory): a larger interval cap (Ls/R, SimCfg.dt_max) or a lower "
                "PWM frequency"
            )
        raise ParameterError(
            f"the run would need {need / gib:.1f} GiB for its arrays ({n_cand} candidate(s) x "
            f"{K.N_CH} channels x {n_out} output samples, and {n_per} PWM periods); allowed "
            f"is {limit / gib:.1f} GiB ({MEMORY_SHARE:g} of this machine's memory): shorten "
            "the duration, sample less often (a larger dt_out) or simulate fewer candidates"
        )


def _shown(value):
    """``repr(value)`` on one line, at most 80 characters (for a refusal's message)."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 80 else text[:77] + "..."


def _finite(name, value, lo=None, hi=None):
    if type(value) is float or type(value) is int:  # the common case, without array reductions
        v = float(value)
        if math.isfinite(v) and (lo is None or v >= lo) and (hi is None or v <= hi):
            return np.asarray(v)
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {_shown(value)}: must be a number (or numbers)") from None
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} = {_shown(value)}: must be finite numbers")
    if lo is not None and np.any(a < lo) or hi is not None and np.any(a > hi):
        rng = " <= ".join(([] if lo is None else [f"{lo:g}"]) + [name]
                          + ([] if hi is None else [f"{hi:g}"]))  # fmt: skip
        raise ParameterError(f"{name} = {_shown(value)}: allowed is {rng}")
    return a


def _scalar(name, value, unit):
    """A finite real number (a float), or a ParameterError naming ``name`` and ``unit``."""
    a = _finite(name, value)
    if a.ndim != 0:
        raise ParameterError(f"{name} = {_shown(value)}: must be one number ({unit})")
    return float(a)


#: What each gain is, for the refusal of a negative one.
_GAIN_NAMES = {
    "position_gains": ("kp (1/s)", "ki (1/s^2)", "kd (-)"),
    "speed_gains": ("kp", "ki"),
    "current_gains": ("kp (V/A)", "ki (V/(A s))"),
}


def _nonnegative(name, g):
    """Refuse a negative gain in the finite array ``g`` (last axis: the gains)."""
    if g.size and g.min() < 0.0:
        idx = tuple(int(i) for i in np.argwhere(g < 0.0)[0])
        row = f" in row {idx[0]}" if g.ndim > 1 and g.shape[0] > 1 else ""
        raise ParameterError(
            f"{name}: {_GAIN_NAMES[name][idx[-1]]} = {float(g[idx]):g}{row}; allowed are "
            "finite gains >= 0 (a negative gain turns its term's feedback positive: the loop "
            "runs away or limit-cycles at its saturations, not a controller of this cascade)"
        )
    return g


def _no_load_speed(motor, drive):
    """Six-step no-load speed ``Vdc / (2 ke)`` (rad/s): the back-EMF of two phases in series
    equal to the DC link."""
    return drive.Vdc / (2.0 * motor.ke)


def _stall_torque(motor, drive):
    """Stall torque ``ke Vdc / R`` (N m): two phases in series at full duty, at rest."""
    return motor.ke * drive.Vdc / motor.R


def _check_omega0(omega0, motor, drive):
    w = _scalar("omega0", omega0, "rad/s")
    top = OMEGA0_MAX * _no_load_speed(motor, drive)
    if abs(w) > top:
        raise ParameterError(
            f"omega0 = {w:g} rad/s: allowed is |omega0| <= {top:.6g} rad/s, {OMEGA0_MAX:g} x "
            f"the no-load speed Vdc/(2 ke) = {top / OMEGA0_MAX:.6g} rad/s (beyond it the "
            "kernel's frozen back-EMF no longer holds over an interval)"
        )
    return w


def _check_load_peak(name, peak, motor, drive):
    top = LOAD_MAX * _stall_torque(motor, drive)
    if not peak <= top:
        raise ParameterError(
            f"{name}: |load torque| up to {peak:g} N m; allowed is at most {top:.6g} N m, "
            f"{LOAD_MAX:g} x the stall torque ke Vdc/R = {top / LOAD_MAX:.6g} N m (a load "
            "beyond a few stall torques already runs the rotor away)"
        )


def _check_angle(name, theta, motor, peak=False):
    if not abs(theta) * motor.p <= ANGLE_MAX:
        raise ParameterError(
            f"{name} {'up to' if peak else '='} {theta:g} rad: allowed is |{name}| <= "
            f"{ANGLE_MAX / motor.p:.6g} rad, an electrical angle p |{name}| of at most "
            f"{ANGLE_MAX:g} rad (beyond it a double no longer resolves the angle)"
        )


@functools.lru_cache(maxsize=32)
def _intervals_per_period(motor, drive, cfg, scheme):
    """``(windows, intervals)``: the back-EMF freeze windows of one PWM period (as the
    kernel's ``m_win``) and about how many intervals a period takes (-), from the interval
    cap ``cfg.step`` (``dt_max``, by default capped at Ls/R) against the period, plus the
    PWM's sub-periods (Hall edges and diode turn-offs add a few more). Refuses a cap the
    event resolution cannot keep."""
    cap = cfg.step(scheme, motor)
    T, tres = drive.T_pwm, cfg.t_res
    if cap < 2.0 * tres:
        if cfg.dt_max is None:
            what = (
                f"the electrical time constant Ls/R = {motor.tau_e:.3g} s caps the kernel's "
                "intervals"
            )
            fix = (
                f"allowed is Ls/R >= 2 t_res, here Ls >= {2.0 * tres * motor.R:.3g} H at R = "
                f"{motor.R:g} ohm (or a smaller SimCfg.t_res)"
            )
        else:
            what = f"SimCfg.dt_max = {cap:.3g} s caps the kernel's intervals"
            fix = f"allowed is dt_max >= 2 t_res = {2.0 * tres:.3g} s"
        who = f"MotorPars.Ls = {motor.Ls:g} H" if cfg.dt_max is None else "SimCfg.dt_max"
        raise ParameterError(
            f"{who}, SimCfg.t_res = {tres:g} s: {what} below twice the event resolution "
            "t_res, which the kernel cannot keep to (six-step would stretch every interval "
            f"to t_res, FOC skip them); {fix}"
        )
    m_win = max(1, math.ceil(T / cap - 1e-9))
    if cfg.fidelity == "average":
        per = m_win
    elif scheme == "foc":
        per = m_win + 6  # the 7 sub-periods of centre-aligned SVPWM, cut by the windows
    else:
        per = m_win + 1  # the on- and the off-time
    return m_win, per


def _check_intervals(counts, n_cand, n_per, motor, drive, cfg, scheme):
    """Estimate the kernel intervals of a run before it starts, from ``counts`` of
    :func:`_intervals_per_period`: refuse above :data:`INTERVALS_MAX`, warn (one
    RuntimeWarning) above :data:`INTERVALS_WARN`."""
    per = counts[1]
    total = float(n_cand) * n_per * per
    if total <= INTERVALS_WARN:
        return
    cap = cfg.step(scheme, motor)
    what = (
        f"about {total:.2g} kernel intervals ({n_cand} candidate(s) x {n_per} PWM periods x "
        f"about {per} per period: intervals are capped at {cap:.3g} s"
    )
    if cfg.dt_max is None and cap < DT_MAX_DEFAULT[(scheme, cfg.fidelity)]:
        what += f" by the electrical time constant Ls/R = {motor.tau_e:.3g} s)"
        fix = "a larger Ls/R, a shorter duration or fewer candidates"
    else:
        what += f" against the PWM period {drive.T_pwm:g} s)"
        fix = "a shorter duration, fewer candidates" + (
            " or a larger SimCfg.dt_max" if cfg.dt_max is not None else ""
        )
    if total > INTERVALS_MAX:
        raise ParameterError(
            f"the run would take {what}; allowed are at most {INTERVALS_MAX:.0e} (hours of "
            f"CPU time): {fix}"
        )
    warnings.warn(
        f"bldc_course: the run will take {what}, a minute of CPU time or more; for a quicker "
        f"run: {fix}",
        RuntimeWarning,
        stacklevel=3,
    )


@functools.lru_cache(maxsize=8)
def _constant(value, n):
    """An array of n equal values, kept: only the kernel sees it, and reads it. (Not
    marked read-only: numba would compile the kernel a second time for that type.)"""
    return np.full(n, value)


def _load_profile(load_torque, n_periods, T, motor, drive):
    """The load torque at the control instants ``k T`` (N m): an array of ``n_periods``,
    checked finite and within :data:`LOAD_MAX` stall torques."""
    if callable(load_torque):
        tk = np.arange(n_periods) * T  # only here: for a constant load it cost 4 % of the call
        try:
            TL = np.asarray(load_torque(tk), dtype=float)
            TL = TL * np.ones(n_periods)
        except (TypeError, ValueError):
            raise ParameterError(
                "load_torque: the function must return a number or one number per time it "
                f"is given (N m), for an array of {n_periods} times (s)"
            ) from None
        if TL.shape != (n_periods,):
            raise ParameterError(
                f"load_torque: the function returned shape {TL.shape}: must be one number "
                f"per time it is given ({n_periods},) (N m)"
            )
        if not np.all(np.isfinite(TL)):
            raise ParameterError("load_torque: the profile contains NaN or inf")
        _check_load_peak("load_torque", float(np.max(np.abs(TL), initial=0.0)), motor, drive)
        return TL
    v = _scalar("load_torque", load_torque, "N m")
    _check_load_peak("load_torque", abs(v), motor, drive)
    return _constant(v, n_periods)


def _check_dt_out(dt_out, cfg):
    """A sample interval (s) the kernel resolves: finite and at least ``cfg.t_res``."""
    v = _scalar("dt_out", dt_out, "s")
    if not v >= cfg.t_res:
        raise ParameterError(
            f"dt_out = {dt_out!r}: allowed is dt_out >= t_res = {cfg.t_res:g} s (samples "
            "closer than the event resolution are not resolved)"
        )
    return v


def build_P(motor, drive, cfg, scheme, *, locked_rotor=False, omega0=0.0, theta0=0.0,
            t_stat=0.0, dt_out=None) -> np.ndarray:  # fmt: skip
    """The kernel's parameter vector (see ``kernel.P_*``)."""
    cfg.check_against(motor, drive)
    P = np.zeros(K.N_P)
    P[K.P_R] = motor.R
    P[K.P_LS] = motor.Ls
    P[K.P_KE] = motor.ke
    P[K.P_J] = motor.J
    P[K.P_B] = motor.B
    P[K.P_P] = motor.p
    P[K.P_VDC] = drive.Vdc
    P[K.P_T] = drive.T_pwm
    P[K.P_SHAPE] = SHAPE_CODES[motor.emf_shape]
    P[K.P_DTMAX] = cfg.step(scheme, motor)
    P[K.P_DTCORR] = cfg.correct_above(scheme)
    P[K.P_TRES] = cfg.t_res
    P[K.P_LOCKED] = 1.0 if locked_rotor else 0.0
    P[K.P_FID] = FIDELITIES[cfg.fidelity]
    P[K.P_SCHEME] = SCHEMES[scheme]
    P[K.P_TSTAT] = t_stat
    P[K.P_DTOUT] = drive.T_pwm if dt_out is None else dt_out
    P[K.P_W0] = omega0
    P[K.P_TH0] = theta0
    # divergence guards: the sum |ia| + |ib| + |ic| at 600x the locked-rotor current
    # Vdc / (2 R) (300x per phase with two conducting), the speed at 100x the no-load speed
    P[K.P_DIVERGE_I] = 200.0 * drive.Vdc / (2.0 * motor.R) * 3.0
    P[K.P_DIVERGE_W] = 100.0 * drive.Vdc / (2.0 * motor.ke)
    P[K.P_NDIV] = 1.0
    return P


@functools.lru_cache(maxsize=32)
def _P_cached(motor, drive, cfg, scheme, locked_rotor, omega0, theta0, t_stat, dt_out):
    """:func:`build_P` for the run functions, kept for the last few settings (frozen
    dataclasses and floats: a tuning run builds the same vector thousands of times).
    Shared: only the kernel and :func:`make_result` read it."""
    return build_P(motor, drive, cfg, scheme, locked_rotor=locked_rotor, omega0=omega0,
                   theta0=theta0, t_stat=t_stat, dt_out=dt_out)  # fmt: skip


@functools.lru_cache(maxsize=16)
def _sampled_cached(trajectory, n_per, T):
    tk = np.arange(n_per) * T
    try:
        ref = np.ascontiguousarray(trajectory.reference(tk), dtype=float)
        TL = np.ascontiguousarray(trajectory.load_torque(tk), dtype=float)
    except (TypeError, ValueError, AttributeError):
        ref = TL = None
    if ref is None or ref.shape != (n_per,) or TL.shape != (n_per,):
        raise ParameterError(
            f"trajectory = {_shown(trajectory)}: must be a bldc_course.trajectory.Trajectory, "
            "or give one reference (rad) and one load torque (N m) per time of an array "
            "through reference(t) and load_torque(t)"
        )
    if not (np.all(np.isfinite(ref)) and np.all(np.isfinite(TL))):
        raise ParameterError("trajectory: the reference or the load torque contains NaN or inf")
    peaks = (float(np.max(np.abs(ref))), float(TL.min()), float(TL.max()))
    return ref, TL, peaks


def _sampled(trajectory, n_per, T):
    """The trajectory at the control instants ``k T``: (reference (rad), load torque
    (N m), (max |reference| (rad), min and max load torque (N m))); ``ref[0]`` is the
    reference at t = 0; checked finite.

    Kept for the last few (trajectory, n, T) when ``trajectory`` is a (frozen)
    :class:`~bldc_course.trajectory.Trajectory`: a tuning run simulates the same one
    thousands of times. The arrays only go to the kernel, which reads them. The last
    call's is found by identity first (hashing the trajectory costs more than the rest).
    """
    last = _LAST_SAMPLED
    if last and last[0] is trajectory and last[1] == n_per and last[2] == T:
        return last[3]
    from .trajectory import Trajectory

    if type(trajectory) is Trajectory:  # frozen and compared by value: safe to key on
        out = _sampled_cached(trajectory, n_per, T)
        _LAST_SAMPLED[:] = [trajectory, n_per, T, out]
        return out
    return _sampled_cached.__wrapped__(trajectory, n_per, T)


_LAST_SAMPLED: list = []  # [trajectory, n_per, T, (ref, TL, peaks)] of the last frozen one


def run_kernel(P, cpar, gains, TL, ref, n_out, threads=None):
    """Call the compiled kernel; returns (out, energy, stats) arrays, batch-shaped."""
    gains = np.ascontiguousarray(np.atleast_2d(np.asarray(gains, dtype=float)))
    nc = gains.shape[0]
    # channel-major: each series is a contiguous row for the numpy code that reads it;
    # the kernel writes every sample of its channels
    out = np.empty((nc, K.N_CH, n_out))
    en = np.zeros((nc, K.N_E))
    st = np.zeros((nc, K.N_S))
    if nc == 1:
        # one candidate: run_batch's body without its thread pool, whose start-up and
        # scheduling cost a single call more than the simulation when the machine is busy;
        # the same compiled run_one, so the row equals a batch's to the bit
        K.run_one(P, cpar, gains[0], TL, ref, out[0], en[0], st[0])
    else:
        K.run_batch(P, cpar, gains, TL, ref, out, en, st)
    return out, en, st


@functools.lru_cache(maxsize=8)
def _time_axis(n_out, dt_out):
    """The sample times ``n dt_out`` (s) of an n_out-sample record and their steps (s),
    kept for the last few records (a tuning run asks for the same one thousands of
    times). Internal: :func:`make_result` hands out a copy of the times."""
    t = np.arange(n_out, dtype=float)
    t *= dt_out  # in place: one array, not two
    return t, np.diff(t)


def make_result(P, out, en, st, n_out, single, settings) -> Result:
    """Package kernel arrays as a :class:`Result`."""
    t = _time_axis(n_out, float(P[K.P_DTOUT]))[0].copy()
    # the channel views by iterating over the channel axis (made in C, not one index each);
    # 1-D views of the one candidate when single
    chans = out[0] if single else out.transpose(1, 0, 2)
    series = Series(
        {name: v for name, v in zip(K.CHANNELS, chans, strict=True)
         if name not in Series.DERIVED},
        pole_pairs=int(P[K.P_P]),
    )  # fmt: skip
    # the figures per candidate from Python floats: the same IEEE arithmetic as numpy's,
    # without a dozen numpy calls on arrays of a few elements (they cost a tenth of an
    # averaged simulation's wall time)
    rows = [_figures(e, s) for e, s in zip(en.tolist(), st.tolist(), strict=True)]
    if single:
        energy, stats = rows[0]
    else:  # one array per figure (the names and types of an all-zero row if the batch is empty)
        e0, s0 = rows[0] if rows else _figures([0.0] * K.N_E, [0.0] * K.N_S)
        energy = {k: np.array([r[0][k] for r in rows], dtype=type(v)) for k, v in e0.items()}
        stats = {k: np.array([r[1][k] for r in rows], dtype=type(v)) for k, v in s0.items()}
    return Result(
        t=t,
        series=series,
        energy=energy,
        stats=stats,
        # the kernel gathers the statistics from t_stat to the end of the run
        window=(float(P[K.P_TSTAT]), float(settings.get("duration", t[-1] if n_out else 0.0))),
        settings=settings,
        single=single,
        limits={
            "current": float(P[K.P_DIVERGE_I]),
            "speed": float(P[K.P_DIVERGE_W]),
            "speed_no_load": float(P[K.P_VDC] / (2.0 * P[K.P_KE])),
        },
    )


def _figures(e, s):
    """Energies (J) and statistics of one candidate from its rows of the kernel's ``en``
    and ``st`` (lists of floats): ``(energy, stats)`` as :class:`Result` documents them."""
    dc, cu, fr, ld = e[K.E_DC], e[K.E_CU], e[K.E_FR], e[K.E_LOAD]
    kin, mag = e[K.E_KIN1] - e[K.E_KIN0], e[K.E_MAG1] - e[K.E_MAG0]
    res = dc - (((((0.0 + cu) + fr) + ld) + kin) + mag)  # as sum() adds them, to the bit
    energy = {"dc": dc, "copper": cu, "friction": fr, "load": ld, "kinetic": kin,
              "magnetic": mag, "residual": res}  # fmt: skip
    tw = max(s[K.S_TWIN], 1e-300)
    tm = s[K.S_TEINT] / tw
    tms = s[K.S_TE2INT] / tw
    var = max(tms - tm * tm, 0.0)
    # the energy balance against its largest term: how far the numerics held (a NaN
    # residual or term makes it inf)
    scale = max(abs(dc), abs(cu), abs(fr), abs(ld), abs(kin), abs(mag))
    err = abs(res) / scale if scale > 0.0 else abs(res)  # (nothing moved: every term is 0)
    if not err <= 1e300:
        err = math.inf
    diverged = s[K.S_FAIL] > 0
    stats = {
        "speed_mean": s[K.S_WINT] / tw,
        "current_peak": s[K.S_IPEAK],
        "torque_mean": tm,
        "torque_rms": math.sqrt(tms) if tms >= 0.0 else math.nan,
        "torque_ac_rms": math.sqrt(var),
        "torque_ripple": math.sqrt(var) / abs(tm) if abs(tm) > 0.0 else math.inf,
        "failed": diverged or not (err <= ENERGY_TOL and tms >= 0.0),
        "diverged": diverged,
        "t_diverged": s[K.S_TFAIL],
        "energy_error": err,
        "n_intervals": s[K.S_NINT],
    }
    return energy, stats


def run_open_loop(
    scheme: str = "six-step",
    *,
    duty=None,
    v_dq=None,
    duration: float = 0.1,
    motor: MotorPars | None = None,
    drive: DrivePars | None = None,
    cfg: SimCfg | None = None,
    inverter: str | None = None,
    load_torque=0.0,
    locked_rotor: bool = False,
    omega0: float = 0.0,
    theta0: float = 0.0,
    dt_out: float | None = None,
    stats_from: float = 0.5,
    angle_compensation: bool = True,
) -> Result:
    """Drive the motor open loop with a fixed command.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` (Hall commutation, H-PWM/L-ON) or ``"foc"`` (three-leg SVPWM).
    duty : float or array_like
        Six-step: signed duty (-), -1..1; an array simulates one candidate per entry.
    v_dq : (float, float) or array_like of shape (n, 2)
        FOC: rotor-frame voltage vector (vd, vq) (V).
    duration : float
        Simulated time (s).
    motor, drive, cfg : MotorPars, DrivePars, SimCfg
        Defaults: the paper's motor at 12 V, 20 kHz, switching fidelity.
    inverter : str, optional
        ``"switching"`` or ``"average"``; overrides ``cfg.fidelity``.
    load_torque : float or callable
        Load torque T_L (N m), constant or a function of time (s) evaluated once per
        control period.
    locked_rotor : bool
        Hold the rotor at ``theta0`` (speed 0).
    omega0, theta0 : float
        Initial mechanical speed (rad/s) and angle (rad).
    dt_out : float, optional
        Output sample interval (s); default one PWM period.  Any value: samples are taken
        from the closed-form solution and do not change the integration.
    stats_from : float
        Start of the statistics window as a fraction of ``duration`` (-), rounded to a
        PWM period.
    angle_compensation : bool
        FOC: advance the Park angle by the 1.5 periods of delay.

    Returns
    -------
    Result
        ``stats["failed"]`` and :meth:`Result.reason` flag a run the kernel stopped
        (diverged) or whose numerics did not hold (its energy balance).

    Raises
    ------
    ParameterError
        On a value outside its range, naming it and what is allowed: ``omega0`` beyond
        :data:`OMEGA0_MAX` no-load speeds, a load beyond :data:`LOAD_MAX` stall torques,
        ``theta0`` beyond :data:`ANGLE_MAX` electrical radians, a ``dt_out`` below the
        event resolution, an interval cap (Ls/R) below twice it, or a run too large
        (:data:`INTERVALS_MAX` kernel intervals, memory).
    """
    motor, drive, cfg, _ = _resolve(motor, drive, cfg, None, inverter, scheme)
    n_per = _check_duration(duration, drive)
    if scheme == "six-step":
        if duty is None:
            raise ParameterError("duty: six-step needs a signed duty, -1 <= duty <= 1")
        if v_dq is not None:
            raise ParameterError("v_dq: only for scheme 'foc'; six-step takes duty")
        g = _finite("duty", duty, -1.0, 1.0)
        single = g.ndim == 0
        gains = g.reshape(-1, 1)
    else:
        if v_dq is None:
            raise ParameterError("v_dq: FOC open loop needs a voltage vector (vd, vq) in V")
        if duty is not None:
            raise ParameterError("duty: only for scheme 'six-step'; FOC takes v_dq")
        g = _finite("v_dq", v_dq)
        if g.shape[-1:] != (2,) or g.ndim > 2:
            raise ParameterError(f"v_dq = {v_dq!r}: must be (vd, vq) or an (n, 2) array")
        single = g.ndim == 1
        gains = g.reshape(-1, 2)
    _scalar("omega0", omega0, "rad/s")
    if not locked_rotor:
        _check_omega0(omega0, motor, drive)
    _check_angle("theta0", _scalar("theta0", theta0, "rad"), motor)
    frac = _scalar("stats_from", stats_from, "-")
    if not (0.0 <= frac < 1.0):
        raise ParameterError(f"stats_from = {stats_from!r}: allowed is 0 <= stats_from < 1")
    if dt_out is not None:
        _check_dt_out(dt_out, cfg)
    dur = n_per * drive.T_pwm
    t_stat = round(stats_from * n_per) * drive.T_pwm
    P = build_P(
        motor, drive, cfg, scheme, locked_rotor=locked_rotor, omega0=0.0 if locked_rotor else
        omega0, theta0=theta0, t_stat=t_stat, dt_out=dt_out,
    )  # fmt: skip
    n_out = int(math.floor(dur / P[K.P_DTOUT] + 1e-9)) + 1
    counts = _intervals_per_period(motor, drive, cfg, scheme)  # (refuses a cap below t_res)
    _check_memory(gains.shape[0], n_out, n_per, counts[0])
    _check_intervals(counts, gains.shape[0], n_per, motor, drive, cfg, scheme)
    TL = _load_profile(load_torque, n_per, drive.T_pwm, motor, drive)
    cpar = np.zeros(ctl.N_CPAR)
    cpar[ctl.C_MODE] = ctl.MODE_OPEN
    cpar[ctl.C_ANGLE_COMP] = 1.0 if angle_compensation else 0.0
    ref = _constant(0.0, n_per)
    out, en, st = run_kernel(P, cpar, gains, TL, ref, n_out)
    settings = {
        "scheme": scheme,
        "fidelity": cfg.fidelity,
        "motor": motor.as_dict(),
        "drive": {"Vdc": drive.Vdc, "f_pwm": drive.f_pwm},
        "duration": dur,
        "locked_rotor": locked_rotor,
    }
    return make_result(P, out, en, st, n_out, single, settings)


# ---------------------------------------------------------------------------------------
# closed loop: cascaded position control
# ---------------------------------------------------------------------------------------
SPEED_SENSORS = {"ideal": 0, "encoder": 1, "hall": 2}


@dataclass(frozen=True)
class LoopCfg:
    """Limits, rates and sensors of the cascade (controller settings, not physics).

    Parameters
    ----------
    w_max : float
        Speed-reference limit of the position PID (rad/s).
    duty_max : float
        Six-step speed-PI output limit (-), at most 1.
    i_max : float
        FOC q-current reference limit (A).
    v_max : float or None
        FOC voltage limit (V); default the SVPWM linear range Vdc/sqrt(3).
    Tf : float or None
        Position PID derivative filter time constant (s); default 1/(2 pi speed-loop
        bandwidth) from :func:`bldc_course.position_design.default_filter_tc`.
    n_pos, n_spd : int
        The position and speed loops run every n control periods (-).
    encoder_bits : int
        Position encoder resolution (bits per mechanical turn); 0 is ideal.
    speed_sensor : str
        ``"ideal"``, ``"encoder"`` (difference of the encoder angle, first-order filter
        ``Tf_speed``) or ``"hall"`` (60 electrical degrees over the time between Hall edges).
    Tf_speed : float
        Speed-measurement filter time constant (s) for ``"encoder"``.
    angle_compensation : bool
        FOC: advance the Park angle by the 1.5 periods of delay.
    """

    w_max: float = 100.0
    duty_max: float = 1.0
    i_max: float = 1.0
    v_max: float | None = None
    Tf: float | None = None
    n_pos: int = 1
    n_spd: int = 1
    encoder_bits: int = 0
    speed_sensor: str = "ideal"
    Tf_speed: float = 2e-4
    angle_compensation: bool = True

    def __post_init__(self):
        from .params import _check_real

        _check_real("LoopCfg", "w_max", self.w_max, lo=0.0, why="rad/s")
        _check_real("LoopCfg", "duty_max", self.duty_max, lo=0.0, hi=1.0, why="-")
        _check_real("LoopCfg", "i_max", self.i_max, lo=0.0, why="A")
        if self.v_max is not None:
            _check_real("LoopCfg", "v_max", self.v_max, lo=0.0, why="V")
        if self.Tf is not None:
            _check_real("LoopCfg", "Tf", self.Tf, lo=0.0, lo_open=False, why="s")
        _check_real("LoopCfg", "Tf_speed", self.Tf_speed, lo=0.0, lo_open=False, why="s")
        for name in ("n_pos", "n_spd"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ParameterError(f"LoopCfg.{name} = {v!r}: must be a whole number >= 1")
        b = self.encoder_bits
        if isinstance(b, bool) or not isinstance(b, int) or not 0 <= b <= 32:
            raise ParameterError(f"LoopCfg.encoder_bits = {b!r}: allowed is 0 (ideal) to 32")
        if self.speed_sensor not in SPEED_SENSORS:
            raise ParameterError(
                f"LoopCfg.speed_sensor = {self.speed_sensor!r}: allowed are "
                + ", ".join(SPEED_SENSORS)
            )
        if self.speed_sensor == "encoder" and self.encoder_bits == 0:
            pass  # differences of the ideal angle: allowed, a filtered ideal speed


def default_trajectory(seed: int = 0, duration: float | None = None):
    """The tuning reference: :func:`bldc_course.trajectory.random_trajectory` defaults.

    Parameters
    ----------
    seed : int
        Seed of the random targets.
    duration : float, optional
        Length (s); default that of ``random_trajectory`` (0.6 s).
    """
    from .trajectory import random_trajectory

    if duration is None:
        return random_trajectory(seed=seed)
    return random_trajectory(duration=duration, seed=seed)


def _gain_rows(name, gains, n):
    g = _finite(name, gains)
    if g.ndim == 1:
        g = g.reshape(1, -1)
    if g.ndim != 2 or g.shape[1] != n:
        raise ParameterError(f"{name}: expected {n} gains per row, got shape {g.shape}")
    return g


def _closed_cpar(scheme, mode, spd, cur, loop, drive, Tf_default):
    """The controller settings vector of the cascade (see ``control.CPAR_NAMES``), kept
    for the last few settings (shared: only the kernel reads it)."""
    return _closed_cpar_cached(scheme, mode, float(spd[0]), float(spd[1]), float(cur[0]),
                               float(cur[1]), loop, drive, Tf_default)  # fmt: skip


@functools.lru_cache(maxsize=32)
def _closed_cpar_cached(scheme, mode, w_kp, w_ki, i_kp, i_ki, loop, drive, Tf_default):
    spd, cur = (w_kp, w_ki), (i_kp, i_ki)
    cpar = np.zeros(ctl.N_CPAR)
    cpar[ctl.C_MODE] = mode
    cpar[ctl.C_ANGLE_COMP] = 1.0 if loop.angle_compensation else 0.0
    cpar[ctl.C_W_KP], cpar[ctl.C_W_KI] = spd
    cpar[ctl.C_W_MAX] = loop.w_max
    cpar[ctl.C_U_MAX] = loop.duty_max if scheme == "six-step" else loop.i_max
    cpar[ctl.C_I_KP], cpar[ctl.C_I_KI] = cur
    cpar[ctl.C_V_MAX] = drive.Vdc / math.sqrt(3.0) if loop.v_max is None else loop.v_max
    cpar[ctl.C_TF] = Tf_default if loop.Tf is None else loop.Tf
    cpar[ctl.C_N_POS] = loop.n_pos
    cpar[ctl.C_N_SPD] = loop.n_spd
    cpar[ctl.C_ENC_BITS] = loop.encoder_bits
    cpar[ctl.C_SPEED_SENSOR] = SPEED_SENSORS[loop.speed_sensor]
    cpar[ctl.C_TF_SPEED] = loop.Tf_speed
    return cpar


@functools.lru_cache(maxsize=8)
def _default(cls):
    """The default instance of a frozen settings class, built (and validated) once."""
    return cls()


@functools.lru_cache(maxsize=32)
def _with_fidelity(cfg, inverter):
    return cfg.replace(fidelity=inverter)


def _resolve(motor, drive, cfg, loop, inverter, scheme):
    motor = motor or _default(MotorPars)
    drive = drive or _default(DrivePars)
    cfg = cfg or _default(SimCfg)
    loop = loop or _default(LoopCfg)
    if inverter is not None:
        if inverter not in FIDELITIES:
            raise ParameterError(f"inverter = {inverter!r}: allowed are {', '.join(FIDELITIES)}")
        cfg = _with_fidelity(cfg, inverter)
    if scheme not in SCHEMES:
        raise ParameterError(f"scheme = {scheme!r}: allowed are {', '.join(SCHEMES)}")
    return motor, drive, cfg, loop


def simulate_speed(
    scheme: str = "six-step",
    speed_gains=None,
    current_gains=None,
    *,
    speed_ref=50.0,
    t_step: float = 0.005,
    duration: float = 0.05,
    motor: MotorPars | None = None,
    drive: DrivePars | None = None,
    cfg: SimCfg | None = None,
    loop: LoopCfg | None = None,
    inverter: str | None = None,
    load_torque=0.0,
    dt_out: float = 2e-5,
) -> Result:
    """The speed loop alone (the paper's stage 1, position loop open).

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    speed_gains : array_like, optional
        ``[kp, ki]`` or an ``(n, 2)`` array, one candidate per row (six-step: duty s/rad,
        duty/rad; FOC: A s/rad, A/rad), finite and >= 0.  Default :func:`default_gains`.
    current_gains : array_like, optional
        FOC current PI ``[kp (V/A), ki (V/(A s))]``, finite and >= 0.
    speed_ref : float or callable
        A speed step of this size (rad/s) at ``t_step`` (s), or a function of time.
    t_step, duration : float
        Step time and simulated time (s).
    motor, drive, cfg, loop, inverter
        As :func:`simulate`.
    load_torque : float or callable
        Load torque (N m), constant or a function of time (s).
    dt_out : float
        Output sample interval (s).

    Returns
    -------
    Result
        ``omega_ref`` holds the reference; ``command`` the duty (six-step) or q voltage.

    Raises
    ------
    ParameterError
        On a value outside its range, naming it and what is allowed (negative gains, a
        load beyond :data:`LOAD_MAX` stall torques, and as :func:`run_open_loop`).
    """
    motor, drive, cfg, loop = _resolve(motor, drive, cfg, loop, inverter, scheme)
    n_per = _check_duration(duration, drive)
    dflt = default_gains(scheme, motor, drive)
    g = _gain_rows("speed_gains", dflt["speed"] if speed_gains is None else speed_gains, 2)
    _nonnegative("speed_gains", g)
    single = speed_gains is None or np.asarray(speed_gains).ndim == 1
    cur = _finite("current_gains", dflt["current"] if current_gains is None else current_gains)
    if cur.shape != (2,):
        raise ParameterError(
            f"current_gains = {_shown(current_gains)}: two gains [kp (V/A), ki (V/(A s))]"
        )
    _nonnegative("current_gains", cur)
    _check_dt_out(dt_out, cfg)
    T = drive.T_pwm
    n_out = int(math.floor(n_per * T / dt_out + 1e-9)) + 1
    counts = _intervals_per_period(motor, drive, cfg, scheme)  # (refuses a cap below t_res)
    _check_memory(g.shape[0], n_out, n_per, counts[0])
    _check_intervals(counts, g.shape[0], n_per, motor, drive, cfg, scheme)
    tk = np.arange(n_per) * T
    if callable(speed_ref):
        try:
            ref = np.asarray(speed_ref(tk), dtype=float) * np.ones(n_per)
        except (TypeError, ValueError):
            raise ParameterError(
                "speed_ref: the function must return a number or one number per time it is "
                f"given (rad/s), for an array of {n_per} times (s)"
            ) from None
        if ref.shape != (n_per,):
            raise ParameterError(
                f"speed_ref: the function returned shape {ref.shape}: must be one number per "
                f"time it is given ({n_per},) (rad/s)"
            )
    else:
        step = _scalar("t_step", t_step, "s")
        ref = np.where(tk >= step, _scalar("speed_ref", speed_ref, "rad/s"), 0.0)
    if not np.all(np.isfinite(ref)):
        raise ParameterError("speed_ref: the reference contains NaN or inf")
    TL = _load_profile(load_torque, n_per, T, motor, drive)
    P = build_P(motor, drive, cfg, scheme, t_stat=round(0.5 * n_per) * T, dt_out=dt_out)
    cpar = _closed_cpar(scheme, ctl.MODE_SPEED, g[0], cur, loop, drive, 0.0)
    gains = np.hstack([g, np.zeros((g.shape[0], 1))])
    out, en, st = run_kernel(P, cpar, gains, np.ascontiguousarray(TL), ref, n_out)
    settings = {"scheme": scheme, "fidelity": cfg.fidelity, "speed_gains": g.tolist(),
                "current_gains": cur.tolist(), "duration": n_per * T}  # fmt: skip
    res = make_result(P, out, en, st, n_out, single=single, settings=settings)
    res.objectives = {}
    return res


def simulate(
    scheme: str = "six-step",
    position_gains=None,
    speed_gains=None,
    current_gains=None,
    *,
    trajectory=None,
    seed: int = 0,
    duration: float | None = None,
    motor: MotorPars | None = None,
    drive: DrivePars | None = None,
    cfg: SimCfg | None = None,
    loop: LoopCfg | None = None,
    inverter: str | None = None,
    load_torque: float = 0.0,
    dt_out: float = 1e-4,
    f_cut: float | None = None,
) -> Result:
    """Cascaded position control, closed loop, for a batch of position-gain sets.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    position_gains : array_like, optional
        ``[kp, ki, kd]`` (1/s, 1/s^2, -) or an ``(n, 3)`` array, one candidate per row,
        simulated in one kernel call; finite and >= 0.  Default :func:`default_gains`.
    speed_gains, current_gains : array_like, optional
        ``[kp, ki]`` shared by the batch, finite and >= 0; default :func:`default_gains`.
    trajectory : Trajectory, optional
        Position reference and load steps; default the seeded random trajectory.
    seed : int
        Seed of the default trajectory.
    duration : float, optional
        Simulated time (s); default the trajectory's duration.
    motor, drive, cfg, loop : dataclasses
        Physics, kernel and cascade settings.
    inverter : str, optional
        ``"switching"`` (default) or ``"average"``; overrides ``cfg.fidelity``.
    load_torque : float
        Constant load torque added to the trajectory's load steps (N m).
    dt_out : float
        Output sample interval (s); the objectives use these samples (IAE) and the exact
        torque bin means (f2).
    f_cut : float, optional
        Cutoff of the torque objective (Hz); default ``objectives.F_CUT_DEFAULT``.

    Returns
    -------
    Result
        With ``objectives``: ``iae`` (rad s), ``thd`` (-, f2), ``final_error`` (rad),
        ``failed`` (bool); finite for every candidate (failed ones get the penalties).
        ``failed`` is what the tuning penalises: the kernel aborted a diverging run, the
        energy balance did not close (``stats["failed"]``: the numerics did not hold),
        or an objective is undefined (:func:`~bldc_course.objectives.safe_objectives`).
        ``hold_error`` (rad) is the largest position error over the second half of the
        final hold (:func:`~bldc_course.objectives.hold_error`), and ``settled`` (bool)
        says that the run did not fail and that error stays within
        :data:`~bldc_course.objectives.SETTLE_TOL` (0.05 rad). A loop in a limit cycle,
        unstable under its saturations or too slow for the hold is not settled, yet not
        failed: its objectives are valid, and dominated. ``Result.summary`` and
        ``Result.reason`` give the reason in one line.

    Raises
    ------
    ParameterError
        On a value outside its range, naming it and what is allowed: a negative or
        non-finite gain, a load beyond :data:`LOAD_MAX` stall torques, a reference beyond
        :data:`ANGLE_MAX` electrical radians, a ``dt_out`` below the event resolution, a
        record too short for f2, or a run too large (:data:`INTERVALS_MAX`, memory).
    """
    motor, drive, cfg, loop = _resolve(motor, drive, cfg, loop, inverter, scheme)
    if trajectory is None:
        try:
            trajectory = default_trajectory(seed=seed)
        except ValueError as err:
            raise ParameterError(str(err)) from None
    if duration is None:
        duration = getattr(trajectory, "duration", None)
    n_per = _check_duration(duration, drive)
    dflt = default_gains(scheme, motor, drive)
    if position_gains is None:
        pos = _gain_rows("position_gains", dflt["position"], 3)
    else:
        pos = _nonnegative("position_gains", _gain_rows("position_gains", position_gains, 3))
    single = position_gains is None or np.asarray(position_gains).ndim == 1
    spd = _finite("speed_gains", dflt["speed"] if speed_gains is None else speed_gains)
    cur = _finite("current_gains", dflt["current"] if current_gains is None else current_gains)
    if spd.shape != (2,) or cur.shape != (2,):
        raise ParameterError("speed_gains and current_gains: two gains [kp, ki] each")
    if speed_gains is not None:
        _nonnegative("speed_gains", spd)
    if current_gains is not None:
        _nonnegative("current_gains", cur)
    load = _scalar("load_torque", load_torque, "N m")
    _check_dt_out(dt_out, cfg)
    T = drive.T_pwm
    dur = n_per * T
    n_out = int(math.floor(dur / dt_out + 1e-9)) + 1
    counts = _intervals_per_period(motor, drive, cfg, scheme)  # (refuses a cap below t_res)
    _check_memory(pos.shape[0], n_out, n_per, counts[0])
    _check_intervals(counts, pos.shape[0], n_per, motor, drive, cfg, scheme)
    try:  # the check torque_distortion makes on the bins, before the cost of the run
        fc, fs = obj.check_cutoff(obj.F_CUT_DEFAULT if f_cut is None else f_cut,
                                  1.0 / dt_out, n_out - 1)  # fmt: skip
    except ValueError as err:
        raise ParameterError(
            f"duration = {duration!r} s, dt_out = {dt_out!r} s: the torque objective f2 "
            f"cannot be formed: {err}"
        ) from None
    ref, TL0, (ref_peak, tl_lo, tl_hi) = _sampled(trajectory, n_per, T)
    _check_angle("trajectory.reference", ref_peak, motor, peak=True)
    _check_load_peak("trajectory and load_torque", max(abs(tl_lo + load), abs(tl_hi + load)),
                     motor, drive)  # fmt: skip
    P = _P_cached(motor, drive, cfg, scheme, False, 0.0, float(ref[0]), round(0.5 * n_per) * T,
                  dt_out)  # fmt: skip
    # a new array when a load is added (the cached one stays as sampled); the kernel only
    # reads it
    TL = TL0 if load_torque == 0 else TL0 + float(load_torque)
    cpar = _closed_cpar(scheme, ctl.MODE_CLOSED, spd, cur, loop, drive, dflt["Tf"])
    out, en, st = run_kernel(P, cpar, pos, TL, ref, n_out)
    settings = {
        "scheme": scheme,
        "fidelity": cfg.fidelity,
        "motor": motor.as_dict(),
        "drive": {"Vdc": drive.Vdc, "f_pwm": drive.f_pwm},
        "duration": dur,
        "speed_gains": spd.tolist(),
        "current_gains": cur.tolist(),
        "loop": dict(vars(loop)),  # a copy: the default LoopCfg is shared by every call
        "gains_source": dflt["source"],
    }
    res = make_result(P, out, en, st, n_out, single=single, settings=settings)
    # the objectives of the batch-shaped samples: the cores of obj.iae,
    # obj.torque_distortion and obj.hold_error (their arguments are this function's own
    # samples, the cutoff was checked above). A non-finite end makes f1 non-finite:
    # failed. A run whose energy balance did not close (its numerics did not hold) fails
    # as one the kernel aborted
    ref_s, th_s = out[:, K.CH_REF], out[:, K.CH_TH]
    ok = (st[:, K.S_FAIL] <= 0) & ~np.atleast_1d(res.stats["failed"])
    with np.errstate(all="ignore"):
        f1 = obj.iae_rows(np.diff(res.t), ref_s, th_s)
        f2 = obj.f2_rows(out[:, K.CH_TEM, 1:], out[:, K.CH_TE2, 1:], fs,
                         obj.low_band_top(fc, fs, n_out - 1))  # fmt: skip
        f1, f2, failed = obj.safe_objectives(f1, f2, ok)
        hold, _ = obj.hold_rows(ref_s, th_s)
    final = np.where(failed, obj.PENALTY_IAE, np.abs(ref_s[:, -1] - th_s[:, -1]))
    settled = ~failed & (hold <= obj.SETTLE_TOL)
    res.objectives = {"iae": f1, "thd": f2, "final_error": final, "failed": failed,
                      "hold_error": hold, "settled": settled}  # fmt: skip
    if single:
        res.objectives = {k: v[0] for k, v in res.objectives.items()}
    res.settings["position_gains"] = pos.tolist()
    return res
