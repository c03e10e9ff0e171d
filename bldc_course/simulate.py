"""Compose motor, inverter and controller, run the compiled kernel, return a ``Result``.

``run_open_loop`` drives the motor with a fixed command (a signed duty for six-step, a
rotor-frame voltage vector for three-leg modulation), for the model lectures and the
reference figures.  Closed-loop simulation (cascaded position control) is
:func:`bldc_course.simulate.simulate`, built on the same kernel call.
"""

from __future__ import annotations

import functools
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import control as ctl
from . import kernel as K
from . import objectives as obj
from .params import DrivePars, MotorPars, ParameterError, SimCfg
from .plant import SHAPE_CODES

__all__ = [
    "Result",
    "run_open_loop",
    "simulate",
    "simulate_speed",
    "LoopCfg",
    "default_gains",
    "default_trajectory",
    "default_position_bounds",
    "SCHEMES",
    "FIDELITIES",
]

SCHEMES = {"six-step": K.SCHEME_SIX_STEP, "foc": K.SCHEME_FOC}
FIDELITIES = {"switching": 0, "average": 1}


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
        Over the statistics window (the last half by default): ``speed_mean`` (rad/s),
        ``current_peak`` (A), ``torque_mean`` (N m), ``torque_rms`` (N m),
        ``torque_ripple`` (-, RMS of torque minus its mean over |mean|), ``failed``
        (bool, the run diverged), ``n_intervals`` (-).
    """

    t: np.ndarray
    series: dict
    energy: dict
    stats: dict
    window: tuple
    settings: dict = field(default_factory=dict)
    single: bool = False
    objectives: dict = field(default_factory=dict)

    def __getattr__(self, name):
        series = self.__dict__.get("series", {})
        if name in series:
            return series[name]
        raise AttributeError(name)

    def __dir__(self):
        return list(super().__dir__()) + list(self.series) + list(Series.DERIVED)

    def summary(self, k: int = 0) -> dict:
        """The scalar figures of candidate k as a plain dict (SI units)."""

        def pick(x):
            a = np.asarray(x)
            return a.item() if a.ndim == 0 else a[k].item()

        out = {
            key: pick(self.stats[key])
            for key in (
                "speed_mean",
                "current_peak",
                "torque_mean",
                "torque_ripple",
            )
        }
        out["failed"] = bool(pick(self.stats["failed"]))
        out["energy"] = {key: pick(v) for key, v in self.energy.items()}
        return out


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


def _check_memory(n_cand, n_out, n_per):
    """Refuse a run whose arrays would not fit in memory, before any is made.

    The output record (``n_cand`` candidates x ``kernel.N_CH`` channels x ``n_out``
    samples) and the per-period arrays (times, load, reference: ``n_per`` each), 8 B a
    number, against :data:`MEMORY_SHARE` of the physical memory (4 GiB where the OS does
    not report it). A long run at a fine output rate would otherwise fill a laptop's
    memory and swap for minutes before numpy gives up.
    """
    need = 8.0 * (n_cand * K.N_CH * n_out + 4 * n_per)
    phys = _physical_memory()
    limit = MEMORY_SHARE * phys if phys else 4.0 * 2**30
    if need > limit:
        gib = 2.0**30
        raise ParameterError(
            f"the run would need {need / gib:.1f} GiB for its arrays ({n_cand} candidate(s) x "
            f"{K.N_CH} channels x {n_out} output samples, and {n_per} PWM periods); allowed "
            f"is {limit / gib:.1f} GiB ({MEMORY_SHARE:g} of this machine's memory): shorten "
            "the duration, sample less often (a larger dt_out) or simulate fewer candidates"
        )


def _finite(name, value, lo=None, hi=None):
    if type(value) is float or type(value) is int:  # the common case, without array reductions
        v = float(value)
        if math.isfinite(v) and (lo is None or v >= lo) and (hi is None or v <= hi):
            return np.asarray(v)
    a = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} = {value!r}: must be finite numbers")
    if lo is not None and np.any(a < lo) or hi is not None and np.any(a > hi):
        raise ParameterError(f"{name} = {value!r}: allowed is {lo:g} <= {name} <= {hi:g}")
    return a


@functools.lru_cache(maxsize=8)
def _constant(value, n):
    """An array of n equal values, kept: only the kernel sees it, and reads it. (Not
    marked read-only: numba would compile the kernel a second time for that type.)"""
    return np.full(n, value)


def _load_profile(load_torque, n_periods, T):
    if callable(load_torque):
        tk = np.arange(n_periods) * T  # only here: for a constant load it cost 4 % of the call
        TL = np.asarray(load_torque(tk), dtype=float) * np.ones(n_periods)
        if not np.all(np.isfinite(TL)):
            raise ParameterError("load_torque: the profile contains NaN or inf")
        return TL
    return _constant(float(_finite("load_torque", load_torque)), n_periods)  # checked finite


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
    ref = np.ascontiguousarray(trajectory.reference(tk), dtype=float)
    TL = np.ascontiguousarray(trajectory.load_torque(tk), dtype=float)
    return ref, TL


def _sampled(trajectory, n_per, T):
    """The trajectory at the control instants ``k T``: (reference (rad), load torque
    (N m)); ``ref[0]`` is the reference at t = 0.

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


_LAST_SAMPLED: list = []  # [trajectory, n_per, T, (ref, TL)] of the last frozen one


def run_kernel(P, cpar, gains, TL, ref, n_out, threads=None):
    """Call the compiled kernel; returns (out, energy, stats) arrays, batch-shaped."""
    gains = np.ascontiguousarray(np.atleast_2d(np.asarray(gains, dtype=float)))
    nc = gains.shape[0]
    # channel-major: each series is a contiguous row for the numpy code that reads it;
    # the kernel writes every sample of its channels
    out = np.empty((nc, K.N_CH, n_out))
    en = np.zeros((nc, K.N_E))
    st = np.zeros((nc, K.N_S))
    # one compiled path for every batch size, so a row of a batch equals the same gains
    # simulated alone to the bit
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
        window=(P[K.P_TSTAT], t[-1] if n_out else 0.0),
        settings=settings,
        single=single,
    )


def _figures(e, s):
    """Energies (J) and statistics of one candidate from its rows of the kernel's ``en``
    and ``st`` (lists of floats): ``(energy, stats)`` as :class:`Result` documents them."""
    energy = {
        "dc": e[K.E_DC],
        "copper": e[K.E_CU],
        "friction": e[K.E_FR],
        "load": e[K.E_LOAD],
        "kinetic": e[K.E_KIN1] - e[K.E_KIN0],
        "magnetic": e[K.E_MAG1] - e[K.E_MAG0],
    }
    energy["residual"] = energy["dc"] - sum(
        energy[k] for k in ("copper", "friction", "load", "kinetic", "magnetic")
    )
    tw = max(s[K.S_TWIN], 1e-300)
    tm = s[K.S_TEINT] / tw
    tms = s[K.S_TE2INT] / tw
    var = max(tms - tm * tm, 0.0)
    stats = {
        "speed_mean": s[K.S_WINT] / tw,
        "current_peak": s[K.S_IPEAK],
        "torque_mean": tm,
        "torque_rms": math.sqrt(tms) if tms >= 0.0 else math.nan,
        "torque_ripple": math.sqrt(var) / abs(tm) if abs(tm) > 0.0 else math.inf,
        "failed": s[K.S_FAIL] > 0,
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
    for name, val in (("omega0", omega0), ("theta0", theta0)):
        _finite(name, val)
    if not (0.0 <= stats_from < 1.0):
        raise ParameterError(f"stats_from = {stats_from!r}: allowed is 0 <= stats_from < 1")
    if dt_out is not None:
        _finite("dt_out", dt_out)
        if dt_out <= 0:
            raise ParameterError(f"dt_out = {dt_out!r}: must be > 0 s")
    dur = n_per * drive.T_pwm
    t_stat = round(stats_from * n_per) * drive.T_pwm
    P = build_P(
        motor, drive, cfg, scheme, locked_rotor=locked_rotor, omega0=0.0 if locked_rotor else
        omega0, theta0=theta0, t_stat=t_stat, dt_out=dt_out,
    )  # fmt: skip
    n_out = int(math.floor(dur / P[K.P_DTOUT] + 1e-9)) + 1
    _check_memory(gains.shape[0], n_out, n_per)
    TL = _load_profile(load_torque, n_per, drive.T_pwm)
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
DEFAULTS_FILE = Path(__file__).with_name("defaults.json")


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
        bandwidth) from :func:`bldc_course.linear.default_filter_tc`.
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


def _design(scheme, motor, drive):
    """Speed and current PI from the linear design (python-control), with the filter Tf."""
    from . import linear

    cur = linear.design_current_pi(motor, drive)
    spd = linear.design_speed_pi(motor, drive, scheme=scheme, current_pi=cur)
    return spd, cur, linear.default_filter_tc(spd)


_DESIGN_CACHE: dict = {}


def default_gains(scheme: str = "six-step", motor=None, drive=None) -> dict:
    """The package's default gains for a scheme.

    ``speed`` comes from ``defaults.json`` (written by lecture 3 after refining the speed
    PI on the nonlinear simulation) when it holds this scheme for the default motor and
    drive, else from the linear design of :mod:`bldc_course.linear`; ``current`` (FOC's
    current PIs) always from the linear design. ``position`` is a moderate PID that
    tracks the default trajectory (``defaults.json`` may hold one too).

    Returns
    -------
    dict
        ``position`` [kp (1/s), ki (1/s^2), kd (-)], ``speed`` [kp, ki] (six-step:
        duty s/rad, duty/rad; FOC: A s/rad, A/rad), ``current`` [kp (V/A), ki (V/(A s))],
        ``Tf`` (s), ``source`` (str).
    """
    if scheme not in SCHEMES:
        raise ParameterError(f"scheme = {scheme!r}: allowed are {', '.join(SCHEMES)}")
    motor = motor or MotorPars()
    drive = drive or DrivePars()
    key = (scheme, motor, drive)
    if key not in _DESIGN_CACHE:
        spd, cur, Tf = _design(scheme, motor, drive)
        out = {
            "position": [300.0, 1000.0, 0.0],
            "speed": [spd.kp, spd.ki],
            "current": [cur.kp, cur.ki],
            "Tf": Tf,
            "source": "linear design (bldc_course.linear)",
        }
        if motor == MotorPars() and drive == DrivePars() and DEFAULTS_FILE.exists():
            saved = json.loads(DEFAULTS_FILE.read_text()).get(scheme)
            if saved:
                out.update({k: saved[k] for k in ("speed", "position") if k in saved})
                out["source"] = f"{DEFAULTS_FILE.name} ({saved.get('source', 'saved')})"
                # the derivative filter follows the speed loop actually in use
                out["Tf"] = _linear().default_filter_tc(speed_pi_in_use(scheme, out["speed"]))
        _DESIGN_CACHE[key] = out
    d = _DESIGN_CACHE[key]
    return {k: (list(v) if isinstance(v, list) else v) for k, v in d.items()}


def _design_defaults(scheme, motor, drive):
    """:func:`default_gains` for :func:`simulate`, which only reads it: ``(dflt, pos, spd,
    cur)``, the dict without its defensive copy and its gains as the arrays simulate
    passes on (position rows (1, 3), speed (2,), current (2,)). Checked and made once per
    (scheme, motor, drive) and kept with the design (cleared with it when
    ``defaults.json`` is rewritten); only the kernel and the controller settings read the
    arrays."""
    key = ("arrays", scheme, motor, drive)
    if key not in _DESIGN_CACHE:
        default_gains(scheme, motor, drive)  # fills the design's entry
        dflt = _DESIGN_CACHE[(scheme, motor, drive)]
        _DESIGN_CACHE[key] = (
            dflt,
            _gain_rows("position_gains", dflt["position"], 3),
            _finite("speed_gains", dflt["speed"]),
            _finite("current_gains", dflt["current"]),
        )
    return _DESIGN_CACHE[key]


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


def _linear():
    from . import linear

    return linear


def speed_pi_in_use(scheme, gains, motor=None, drive=None):
    """The :class:`~bldc_course.linear.SpeedPI` record of given speed-PI gains.

    The linear design with ``gains`` in place of its own and the margins and bandwidth
    recomputed on the same sampled loop (:class:`bldc_course.stage1.SpeedLoopModel`).

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    gains : sequence of float
        ``[kp, ki]`` (six-step: duty s/rad, duty/rad; FOC: A s/rad, A/rad).
    motor, drive : MotorPars, DrivePars, optional
        Default the paper's motor at 12 V.
    """
    from .stage1 import SpeedLoopModel

    key = ("model", scheme, motor, drive)
    if key not in _DESIGN_CACHE:
        _DESIGN_CACHE[key] = SpeedLoopModel(scheme, motor, drive)
    return _DESIGN_CACHE[key].speed_pi(float(gains[0]), float(gains[1]))


def default_position_bounds(scheme: str = "six-step", motor=None, drive=None):
    """NSGA-II search box for [kp, ki, kd] from the linear analysis of the speed loop in use.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    motor, drive : MotorPars, DrivePars, optional
        Default the paper's motor at 12 V.

    Returns
    -------
    bldc_course.linear.PositionBounds
        With the reasoning in its docstring; ``.as_arrays()`` gives (xl, xu).
    """
    d = default_gains(scheme, motor, drive)
    sp = speed_pi_in_use(scheme, d["speed"], motor, drive)
    return _linear().position_pid_bounds(motor, drive, scheme=scheme, Tf=d["Tf"], speed_pi=sp)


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
        duty/rad; FOC: A s/rad, A/rad).  Default :func:`default_gains`.
    current_gains : array_like, optional
        FOC current PI ``[kp (V/A), ki (V/(A s))]``.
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
    """
    motor, drive, cfg, loop = _resolve(motor, drive, cfg, loop, inverter, scheme)
    n_per = _check_duration(duration, drive)
    dflt = default_gains(scheme, motor, drive)
    g = _gain_rows("speed_gains", dflt["speed"] if speed_gains is None else speed_gains, 2)
    single = speed_gains is None or np.asarray(speed_gains).ndim == 1
    cur = _finite("current_gains", dflt["current"] if current_gains is None else current_gains)
    _finite("dt_out", dt_out)
    if dt_out <= 0:
        raise ParameterError(f"dt_out = {dt_out!r}: must be > 0 s")
    T = drive.T_pwm
    n_out = int(math.floor(n_per * T / dt_out + 1e-9)) + 1
    _check_memory(g.shape[0], n_out, n_per)
    tk = np.arange(n_per) * T
    if callable(speed_ref):
        ref = np.asarray(speed_ref(tk), dtype=float) * np.ones(n_per)
    else:
        ref = np.where(tk >= t_step, float(_finite("speed_ref", speed_ref)), 0.0)
    if not np.all(np.isfinite(ref)):
        raise ParameterError("speed_ref: the reference contains NaN or inf")
    TL = _load_profile(load_torque, n_per, T)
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
        simulated in one kernel call.  Default :func:`default_gains`.
    speed_gains, current_gains : array_like, optional
        ``[kp, ki]`` shared by the batch; default :func:`default_gains`.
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
    """
    motor, drive, cfg, loop = _resolve(motor, drive, cfg, loop, inverter, scheme)
    if trajectory is None:
        trajectory = default_trajectory(seed=seed)
    if duration is None:
        duration = trajectory.duration
    n_per = _check_duration(duration, drive)
    dflt, d_pos, d_spd, d_cur = _design_defaults(scheme, motor, drive)
    pos = d_pos if position_gains is None else _gain_rows("position_gains", position_gains, 3)
    single = position_gains is None or np.asarray(position_gains).ndim == 1
    spd = d_spd if speed_gains is None else _finite("speed_gains", speed_gains)
    cur = d_cur if current_gains is None else _finite("current_gains", current_gains)
    if spd.shape != (2,) or cur.shape != (2,):
        raise ParameterError("speed_gains and current_gains: two gains [kp, ki] each")
    _finite("load_torque", load_torque)
    _finite("dt_out", dt_out)
    if dt_out <= 0:
        raise ParameterError(f"dt_out = {dt_out!r}: must be > 0 s")
    T = drive.T_pwm
    dur = n_per * T
    n_out = int(math.floor(dur / dt_out + 1e-9)) + 1
    _check_memory(pos.shape[0], n_out, n_per)
    try:  # the check torque_distortion makes on the bins, before the cost of the run
        fc, fs = obj.check_cutoff(obj.F_CUT_DEFAULT if f_cut is None else f_cut,
                                  1.0 / dt_out, n_out - 1)  # fmt: skip
    except ValueError as err:
        raise ParameterError(
            f"duration = {duration!r} s, dt_out = {dt_out!r} s: the torque objective f2 "
            f"cannot be formed: {err}"
        ) from None
    ref, TL0 = _sampled(trajectory, n_per, T)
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
    # the objectives from the batch-shaped samples (views of out)
    # obj.iae, obj.torque_distortion and obj.safe_objectives without their argument checks
    # (the samples are this function's own, the cutoff was checked above): the same
    # arithmetic, to the bit. A non-finite end makes the IAE's last trapezoid, and so f1,
    # non-finite: failed
    with np.errstate(all="ignore"):
        f1, f2, failed, final = obj._closed_loop_objectives(
            _time_axis(n_out, float(P[K.P_DTOUT]))[1], out[:, K.CH_REF], out[:, K.CH_TH],
            out[:, K.CH_TEM, 1:], out[:, K.CH_TE2, 1:], fs, obj._low_band_top(fc, fs, n_out - 1),
            st[:, K.S_FAIL],
        )  # fmt: skip
    res.objectives = {"iae": f1, "thd": f2, "final_error": final, "failed": failed}
    if single:
        res.objectives = {k: v[0] for k, v in res.objectives.items()}
    res.settings["position_gains"] = pos.tolist()
    return res
