"""The checks a run passes before the kernel starts: one line naming what is wrong and what
is allowed (a :class:`~bldc_course.params.ParameterError`), never a traceback from deep in
numpy or minutes of swapping.

Ranges that are physical (an initial speed, a load, an angle), sizes that fit this machine
(memory, the kernel's intervals), and numbers that are numbers (finite gains >= 0).
"""

from __future__ import annotations

import math
import os
import warnings

import numpy as np

from . import kernel as K
from .params import DT_MAX_DEFAULT, ParameterError

__all__ = [
    "check_duration",
    "physical_memory",
    "check_memory",
    "shown",
    "finite",
    "scalar",
    "nonnegative",
    "no_load_speed",
    "stall_torque",
    "check_omega0",
    "check_load_peak",
    "check_angle",
    "intervals_per_period",
    "check_intervals",
    "load_profile",
    "check_dt_out",
    "gain_rows",
    "sample_trajectory",
    "GAIN_NAMES",
    "OMEGA0_MAX",
    "LOAD_MAX",
    "ANGLE_MAX",
    "INTERVALS_WARN",
    "INTERVALS_MAX",
    "MEMORY_SHARE",
]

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

#: A run whose kernel intervals (all candidates) are estimated above this count gets a
#: one-line RuntimeWarning before it starts (-): at the kernel's 1-5 million intervals a
#: second, a minute or more. The default closed loop takes 2.4e4 (six-step) to 6.4e4
#: (FOC); the largest run of the tests and lectures is estimated at 8.4e5.
INTERVALS_WARN = 1e8

#: A run estimated above this count of kernel intervals is refused (-): hours of CPU time.
INTERVALS_MAX = 1e10

#: Share of the machine's physical memory one simulation may take for its arrays (-).
MEMORY_SHARE = 0.5

#: What each gain is, for the refusal of a negative one.
GAIN_NAMES = {
    "position_gains": ("kp (1/s)", "ki (1/s^2)", "kd (-)"),
    "speed_gains": ("kp", "ki"),
    "current_gains": ("kp (V/A)", "ki (V/(A s))"),
}


def check_duration(duration, drive):
    """The number of PWM periods of ``duration`` (s) at ``drive``'s frequency; refuses a
    duration that is not a finite time of at least two periods and at most 2e8."""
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


def check_dt_out(dt_out, cfg):
    """A sample interval ``dt_out`` (s) the kernel resolves: finite and at least
    ``cfg.t_res``."""
    v = scalar("dt_out", dt_out, "s")
    if not v >= cfg.t_res:
        raise ParameterError(
            f"dt_out = {dt_out!r}: allowed is dt_out >= t_res = {cfg.t_res:g} s (samples "
            "closer than the event resolution are not resolved)"
        )
    return v


def shown(value):
    """``repr(value)`` on one line, at most 80 characters (for a refusal's message)."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 80 else text[:77] + "..."


def finite(name, value, lo=None, hi=None):
    """``value`` as a float array for argument ``name``: finite numbers, within ``lo`` and
    ``hi`` when given."""
    if type(value) is float or type(value) is int:  # the common case, without array reductions
        v = float(value)
        if math.isfinite(v) and (lo is None or v >= lo) and (hi is None or v <= hi):
            return np.asarray(v)
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {shown(value)}: must be a number (or numbers)") from None
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} = {shown(value)}: must be finite numbers")
    if lo is not None and np.any(a < lo) or hi is not None and np.any(a > hi):
        rng = " <= ".join(([] if lo is None else [f"{lo:g}"]) + [name]
                          + ([] if hi is None else [f"{hi:g}"]))  # fmt: skip
        raise ParameterError(f"{name} = {shown(value)}: allowed is {rng}")
    return a


def scalar(name, value, unit):
    """``value`` as one finite float for argument ``name`` in ``unit``."""
    a = finite(name, value)
    if a.ndim != 0:
        raise ParameterError(f"{name} = {shown(value)}: must be one number ({unit})")
    return float(a)


def gain_rows(name, gains, n):
    """Gains ``gains`` of argument ``name`` as rows of ``n`` finite numbers, shape (k, n)."""
    g = finite(name, gains)
    if g.ndim == 1:
        g = g.reshape(1, -1)
    if g.ndim != 2 or g.shape[1] != n:
        raise ParameterError(f"{name}: expected {n} gains per row, got shape {g.shape}")
    return g


def nonnegative(name, g):
    """Refuse a negative gain in the finite array ``g`` of argument ``name`` (one of
    :data:`GAIN_NAMES`; last axis: the gains); returns ``g``."""
    if g.size and g.min() < 0.0:
        idx = tuple(int(i) for i in np.argwhere(g < 0.0)[0])
        row = f" in row {idx[0]}" if g.ndim > 1 and g.shape[0] > 1 else ""
        raise ParameterError(
            f"{name}: {GAIN_NAMES[name][idx[-1]]} = {float(g[idx]):g}{row}; allowed are "
            "finite gains >= 0 (a negative gain turns its term's feedback positive: the loop "
            "runs away or limit-cycles at its saturations, not a controller of this cascade)"
        )
    return g


def no_load_speed(motor, drive):
    """Six-step no-load speed ``Vdc / (2 ke)`` (rad/s) of ``motor`` and ``drive``: the
    back-EMF of two phases in series equal to the DC link."""
    return drive.Vdc / (2.0 * motor.ke)


def stall_torque(motor, drive):
    """Stall torque ``ke Vdc / R`` (N m) of ``motor`` and ``drive``: two phases in series
    at full duty, at rest."""
    return motor.ke * drive.Vdc / motor.R


def check_omega0(omega0, motor, drive):
    """An initial speed ``omega0`` (rad/s) within :data:`OMEGA0_MAX` no-load speeds of
    ``motor`` and ``drive``."""
    w = scalar("omega0", omega0, "rad/s")
    top = OMEGA0_MAX * no_load_speed(motor, drive)
    if abs(w) > top:
        raise ParameterError(
            f"omega0 = {w:g} rad/s: allowed is |omega0| <= {top:.6g} rad/s, {OMEGA0_MAX:g} x "
            f"the no-load speed Vdc/(2 ke) = {top / OMEGA0_MAX:.6g} rad/s (beyond it the "
            "kernel's frozen back-EMF no longer holds over an interval)"
        )
    return w


def check_load_peak(name, peak, motor, drive):
    """Refuse a load whose largest magnitude ``peak`` (N m, of argument ``name``) passes
    :data:`LOAD_MAX` stall torques of ``motor`` and ``drive``."""
    top = LOAD_MAX * stall_torque(motor, drive)
    if not peak <= top:
        raise ParameterError(
            f"{name}: |load torque| up to {peak:g} N m; allowed is at most {top:.6g} N m, "
            f"{LOAD_MAX:g} x the stall torque ke Vdc/R = {top / LOAD_MAX:.6g} N m (a load "
            "beyond a few stall torques already runs the rotor away)"
        )


def check_angle(name, theta, motor, peak=False):
    """Refuse an angle ``theta`` (rad, of argument ``name``; its largest magnitude when
    ``peak``) beyond :data:`ANGLE_MAX` electrical radians of ``motor``."""
    if not abs(theta) * motor.p <= ANGLE_MAX:
        raise ParameterError(
            f"{name} {'up to' if peak else '='} {theta:g} rad: allowed is |{name}| <= "
            f"{ANGLE_MAX / motor.p:.6g} rad, an electrical angle p |{name}| of at most "
            f"{ANGLE_MAX:g} rad (beyond it a double no longer resolves the angle)"
        )


def load_profile(load_torque, n_periods, T, motor, drive):
    """The load torque ``load_torque`` (N m, a number or a function of time) at the
    ``n_periods`` control instants ``k T``, checked finite and within :data:`LOAD_MAX`
    stall torques of ``motor`` and ``drive``."""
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
        check_load_peak("load_torque", float(np.max(np.abs(TL), initial=0.0)), motor, drive)
        return TL
    v = scalar("load_torque", load_torque, "N m")
    check_load_peak("load_torque", abs(v), motor, drive)
    return np.full(n_periods, v)


def physical_memory():
    """This machine's physical memory (bytes), or None where the OS does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):
        return None


def check_memory(n_cand, n_out, n_per, m_win=1):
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
    phys = physical_memory()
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


def intervals_per_period(motor, drive, cfg, scheme):
    """``(windows, intervals)``: the back-EMF freeze windows of one PWM period (as the
    kernel's ``m_win``) and about how many intervals a period takes (-), from the interval
    cap ``cfg.step`` (``dt_max``, by default capped at Ls/R) against the period, plus the
    PWM's sub-periods (Hall edges and diode turn-offs add a few more), for ``motor``,
    ``drive``, ``cfg`` and ``scheme``. Refuses a cap the event resolution cannot keep."""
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


def check_intervals(counts, n_cand, n_per, motor, drive, cfg, scheme):
    """Estimate the kernel intervals of a run before it starts: ``n_cand`` candidates x
    ``n_per`` PWM periods x the per-period count of ``counts`` (from
    :func:`intervals_per_period` of ``motor``, ``drive``, ``cfg``, ``scheme``); refuse
    above :data:`INTERVALS_MAX`, warn (one RuntimeWarning) above :data:`INTERVALS_WARN`."""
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


def sample_trajectory(trajectory, n_per, T):
    """The ``trajectory`` at the ``n_per`` control instants ``k T``: (reference (rad),
    load torque (N m), (max |reference| (rad), min and max load torque (N m))); ``ref[0]``
    is the reference at t = 0; checked finite."""
    tk = np.arange(n_per) * T
    try:
        ref = np.ascontiguousarray(trajectory.reference(tk), dtype=float)
        TL = np.ascontiguousarray(trajectory.load_torque(tk), dtype=float)
    except (TypeError, ValueError, AttributeError):
        ref = TL = None
    if ref is None or ref.shape != (n_per,) or TL.shape != (n_per,):
        raise ParameterError(
            f"trajectory = {shown(trajectory)}: must be a bldc_course.trajectory.Trajectory, "
            "or give one reference (rad) and one load torque (N m) per time of an array "
            "through reference(t) and load_torque(t)"
        )
    if not (np.all(np.isfinite(ref)) and np.all(np.isfinite(TL))):
        raise ParameterError("trajectory: the reference or the load torque contains NaN or inf")
    peaks = (float(np.max(np.abs(ref))), float(TL.min()), float(TL.max()))
    return ref, TL, peaks
