"""Compose motor, inverter and controller, run the compiled kernel, return a ``Result``.

Three prepared runs, each built once for a setting and run for one command or a batch:
:class:`OpenLoop` drives the motor with a fixed command (a signed duty for six-step, a
rotor-frame voltage vector for three-leg modulation), for the model lectures and the
reference figures; :class:`SpeedLoop` is the speed loop alone (stage 1); :class:`ClosedLoop`
is the cascaded position control that the tuning and the widgets run thousands of times.
:func:`run_open_loop`, :func:`simulate_speed` and :func:`simulate` are the one-call forms.
The checks a run passes first are in :mod:`bldc_course.guards`, what it returns in
:mod:`bldc_course.result`.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from . import control as ctl
from . import guards
from . import kernel as K
from . import objectives as obj
from . import readings as rd
from .checks import check_real
from .defaults import default_gains
from .params import DrivePars, MotorPars, ParameterError, SimCfg
from .plant import SHAPE_CODES
from .result import Result, make_result

__all__ = [
    "Result",
    "OpenLoop",
    "SpeedLoop",
    "ClosedLoop",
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
        check_real("w_max", self.w_max, lo=0.0, unit="rad/s", owner="LoopCfg")
        check_real("duty_max", self.duty_max, lo=0.0, hi=1.0, unit="-", owner="LoopCfg")
        check_real("i_max", self.i_max, lo=0.0, unit="A", owner="LoopCfg")
        if self.v_max is not None:
            check_real("v_max", self.v_max, lo=0.0, unit="V", owner="LoopCfg")
        if self.Tf is not None:
            check_real("Tf", self.Tf, lo=0.0, lo_open=False, unit="s", owner="LoopCfg")
        check_real("Tf_speed", self.Tf_speed, lo=0.0, lo_open=False, unit="s", owner="LoopCfg")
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


def _reading(objective, f_cut):
    """The reading of f2 (``readings.READINGS``) and its parameter; ``f_cut`` is the
    band reading's cutoff (Hz), kept as its own keyword."""
    spec = rd.READING_DEFAULT if objective is None else objective
    try:
        reading, value = rd.parse_reading(spec)
        if f_cut is not None:
            if reading.name != "band" or ":" in spec:
                raise ValueError(
                    f"f_cut = {f_cut!r} with objective = {spec!r}: f_cut is the band "
                    "reading's parameter; give it once (objective='band:F' or f_cut=F)"
                )
            return reading, f_cut  # checked with the record (check_cutoff), as before
    except ValueError as err:
        raise ParameterError(str(err)) from None
    return reading, value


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


def closed_cpar(scheme, mode, spd, cur, loop, drive, Tf_default):
    """The controller settings vector of the cascade (see ``control.CPAR_NAMES``).

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    mode : int
        ``control.MODE_CLOSED`` (position loop) or ``control.MODE_SPEED`` (speed loop).
    spd, cur : sequence of float
        Speed PI and FOC current PI gains ``[kp, ki]``.
    loop : LoopCfg
        Limits, rates and sensors.
    drive : DrivePars
        The inverter (its DC link sets the default voltage limit).
    Tf_default : float
        Derivative filter time constant (s) when ``loop.Tf`` is None.
    """
    cpar = np.zeros(ctl.N_CPAR)
    cpar[ctl.C_MODE] = mode
    cpar[ctl.C_ANGLE_COMP] = 1.0 if loop.angle_compensation else 0.0
    cpar[ctl.C_W_KP], cpar[ctl.C_W_KI] = float(spd[0]), float(spd[1])
    cpar[ctl.C_W_MAX] = loop.w_max
    cpar[ctl.C_U_MAX] = loop.duty_max if scheme == "six-step" else loop.i_max
    cpar[ctl.C_I_KP], cpar[ctl.C_I_KI] = float(cur[0]), float(cur[1])
    cpar[ctl.C_V_MAX] = drive.Vdc / math.sqrt(3.0) if loop.v_max is None else loop.v_max
    cpar[ctl.C_TF] = Tf_default if loop.Tf is None else loop.Tf
    cpar[ctl.C_N_POS] = loop.n_pos
    cpar[ctl.C_N_SPD] = loop.n_spd
    cpar[ctl.C_ENC_BITS] = loop.encoder_bits
    cpar[ctl.C_SPEED_SENSOR] = SPEED_SENSORS[loop.speed_sensor]
    cpar[ctl.C_TF_SPEED] = loop.Tf_speed
    return cpar


def _resolve(motor, drive, cfg, loop, inverter, scheme):
    motor = motor or MotorPars()
    drive = drive or DrivePars()
    cfg = cfg or SimCfg()
    loop = loop or LoopCfg()
    if inverter is not None:
        if inverter not in FIDELITIES:
            raise ParameterError(f"inverter = {inverter!r}: allowed are {', '.join(FIDELITIES)}")
        cfg = cfg.replace(fidelity=inverter)
    if scheme not in SCHEMES:
        raise ParameterError(f"scheme = {scheme!r}: allowed are {', '.join(SCHEMES)}")
    return motor, drive, cfg, loop


class _Prepared:
    """What the three prepared runs share: the kernel's inputs, made once, and one call.

    A subclass sets ``P`` (the parameter vector), ``cpar`` (the controller settings),
    ``TL`` and ``ref`` (load (N m) and reference per PWM period), ``n_out``, the
    ``(scheme, motor, drive, cfg, n_per)`` of the run and its ``settings``; :meth:`_run`
    checks a batch's size and calls the kernel (with these controller settings, or the
    ones given: the speed loop's hold the gains it runs). Nothing here is shared between two
    objects, and the kernel only reads these arrays.
    """

    def check_batch(self, n_cand):
        """Refuse a batch of ``n_cand`` candidates too large for memory or time, before
        it is simulated (a ParameterError naming the size and what to change).

        Parameters
        ----------
        n_cand : int
            Number of candidates simulated in one call.
        """
        counts = guards.intervals_per_period(self.motor, self.drive, self.cfg, self.scheme)
        guards.check_memory(n_cand, self.n_out, self.n_per, counts[0])
        guards.check_intervals(counts, n_cand, self.n_per, self.motor, self.drive, self.cfg,
                               self.scheme)  # fmt: skip

    def _run(self, gains, single, extra=None, cpar=None):
        if gains.shape[0] != 1:
            self.check_batch(gains.shape[0])
        cpar = self.cpar if cpar is None else cpar
        out, en, st = run_kernel(self.P, cpar, gains, self.TL, self.ref, self.n_out)
        settings = copy.deepcopy(self.settings)
        settings.update(extra or {})
        return make_result(self.P, out, en, st, self.n_out, single, settings), out, st


class OpenLoop(_Prepared):
    """The motor driven open loop with a fixed command, prepared once.

    ``OpenLoop(scheme, ...).run(duty=...)`` (six-step) or ``.run(v_dq=...)`` (FOC); see
    :func:`run_open_loop` for the parameters, which it takes except the command.
    """

    def __init__(self, scheme="six-step", *, duration=0.1, motor=None, drive=None, cfg=None,
                 inverter=None, load_torque=0.0, locked_rotor=False, omega0=0.0, theta0=0.0,
                 dt_out=None, stats_from=0.5, angle_compensation=True):  # fmt: skip
        motor, drive, cfg, _ = _resolve(motor, drive, cfg, None, inverter, scheme)
        n_per = guards.check_duration(duration, drive)
        guards.scalar("omega0", omega0, "rad/s")
        if not locked_rotor:
            guards.check_omega0(omega0, motor, drive)
        guards.check_angle("theta0", guards.scalar("theta0", theta0, "rad"), motor)
        frac = guards.scalar("stats_from", stats_from, "-")
        if not (0.0 <= frac < 1.0):
            raise ParameterError(f"stats_from = {stats_from!r}: allowed is 0 <= stats_from < 1")
        if dt_out is not None:
            guards.check_dt_out(dt_out, cfg)
        self.scheme, self.motor, self.drive, self.cfg, self.n_per = scheme, motor, drive, cfg, n_per
        dur = n_per * drive.T_pwm
        self.P = build_P(
            motor, drive, cfg, scheme, locked_rotor=locked_rotor,
            omega0=0.0 if locked_rotor else omega0, theta0=theta0,
            t_stat=round(stats_from * n_per) * drive.T_pwm, dt_out=dt_out,
        )  # fmt: skip
        self.n_out = int(math.floor(dur / self.P[K.P_DTOUT] + 1e-9)) + 1
        self.check_batch(1)
        self.TL = guards.load_profile(load_torque, n_per, drive.T_pwm, motor, drive)
        self.cpar = np.zeros(ctl.N_CPAR)
        self.cpar[ctl.C_MODE] = ctl.MODE_OPEN
        self.cpar[ctl.C_ANGLE_COMP] = 1.0 if angle_compensation else 0.0
        self.ref = np.zeros(n_per)
        self.settings = {
            "scheme": scheme,
            "fidelity": cfg.fidelity,
            "motor": motor.as_dict(),
            "drive": {"Vdc": drive.Vdc, "f_pwm": drive.f_pwm},
            "duration": dur,
            "locked_rotor": locked_rotor,
        }

    def run(self, duty=None, v_dq=None) -> Result:
        """Simulate one command or a batch of them.

        Parameters
        ----------
        duty : float or array_like
            Six-step: signed duty (-), -1..1; an array simulates one candidate per entry.
        v_dq : (float, float) or array_like of shape (n, 2)
            FOC: rotor-frame voltage vector (vd, vq) (V).
        """
        if self.scheme == "six-step":
            if duty is None:
                raise ParameterError("duty: six-step needs a signed duty, -1 <= duty <= 1")
            if v_dq is not None:
                raise ParameterError("v_dq: only for scheme 'foc'; six-step takes duty")
            g = guards.finite("duty", duty, -1.0, 1.0)
            single, gains = g.ndim == 0, g.reshape(-1, 1)
        else:
            if v_dq is None:
                raise ParameterError("v_dq: FOC open loop needs a voltage vector (vd, vq) in V")
            if duty is not None:
                raise ParameterError("duty: only for scheme 'six-step'; FOC takes v_dq")
            g = guards.finite("v_dq", v_dq)
            if g.shape[-1:] != (2,) or g.ndim > 2:
                raise ParameterError(f"v_dq = {v_dq!r}: must be (vd, vq) or an (n, 2) array")
            single, gains = g.ndim == 1, g.reshape(-1, 2)
        return self._run(np.ascontiguousarray(gains), single)[0]


class SpeedLoop(_Prepared):
    """The speed loop alone (stage 1, position loop open), prepared once.

    ``SpeedLoop(scheme, ...).run(speed_gains)``; see :func:`simulate_speed` for the
    parameters, which it takes except the speed gains.
    """

    def __init__(self, scheme="six-step", *, current_gains=None, speed_ref=50.0, t_step=0.005,
                 duration=0.05, motor=None, drive=None, cfg=None, loop=None, inverter=None,
                 load_torque=0.0, dt_out=2e-5):  # fmt: skip
        motor, drive, cfg, loop = _resolve(motor, drive, cfg, loop, inverter, scheme)
        n_per = guards.check_duration(duration, drive)
        dflt = default_gains(scheme, motor, drive)
        self.default_speed = dflt["speed"]
        cur = guards.finite("current_gains", dflt["current"] if current_gains is None
                            else current_gains)  # fmt: skip
        if cur.shape != (2,):
            raise ParameterError(
                f"current_gains = {guards.shown(current_gains)}: two gains [kp (V/A), ki (V/(A s))]"
            )
        guards.nonnegative("current_gains", cur)
        guards.check_dt_out(dt_out, cfg)
        self.scheme, self.motor, self.drive, self.cfg, self.n_per = scheme, motor, drive, cfg, n_per
        T = drive.T_pwm
        self.n_out = int(math.floor(n_per * T / dt_out + 1e-9)) + 1
        self.check_batch(1)
        tk = np.arange(n_per) * T
        if callable(speed_ref):
            try:
                ref = np.asarray(speed_ref(tk), dtype=float) * np.ones(n_per)
            except (TypeError, ValueError):
                raise ParameterError(
                    "speed_ref: the function must return a number or one number per time it "
                    f"is given (rad/s), for an array of {n_per} times (s)"
                ) from None
            if ref.shape != (n_per,):
                raise ParameterError(
                    f"speed_ref: the function returned shape {ref.shape}: must be one number "
                    f"per time it is given ({n_per},) (rad/s)"
                )
        else:
            step = guards.scalar("t_step", t_step, "s")
            ref = np.where(tk >= step, guards.scalar("speed_ref", speed_ref, "rad/s"), 0.0)
        if not np.all(np.isfinite(ref)):
            raise ParameterError("speed_ref: the reference contains NaN or inf")
        self.ref = ref
        self.TL = np.ascontiguousarray(guards.load_profile(load_torque, n_per, T, motor, drive))
        self.P = build_P(motor, drive, cfg, scheme, t_stat=round(0.5 * n_per) * T, dt_out=dt_out)
        self._cur, self._loop = cur, loop
        self.settings = {"scheme": scheme, "fidelity": cfg.fidelity,
                         "current_gains": cur.tolist(), "duration": n_per * T}  # fmt: skip

    def run(self, speed_gains=None) -> Result:
        """Simulate one speed-PI gain pair or a batch of them.

        Parameters
        ----------
        speed_gains : array_like, optional
            ``[kp, ki]`` or an ``(n, 2)`` array, one candidate per row (six-step: duty
            s/rad, duty/rad; FOC: A s/rad, A/rad), finite and >= 0; default
            :func:`~bldc_course.defaults.default_gains`.
        """
        g = guards.gain_rows("speed_gains", self.default_speed if speed_gains is None
                             else speed_gains, 2)  # fmt: skip
        guards.nonnegative("speed_gains", g)
        single = speed_gains is None or np.asarray(speed_gains).ndim == 1
        # the speed PI's gains go in the controller settings (one row: a batch shares it)
        cpar = closed_cpar(self.scheme, ctl.MODE_SPEED, g[0], self._cur, self._loop,
                           self.drive, 0.0)  # fmt: skip
        gains = np.hstack([g, np.zeros((g.shape[0], 1))])
        res = self._run(gains, single, {"speed_gains": g.tolist()}, cpar)[0]
        res.objectives = {}
        return res


class ClosedLoop(_Prepared):
    """Cascaded position control on one setting, prepared once; :meth:`run` simulates
    position-gain sets on it.

    Everything but the position PID's gains is fixed here and checked once: the scheme,
    motor, drive and kernel settings, the cascade's limits and sensors, the speed (and
    current) PI, the trajectory sampled at the control instants, the load, the output
    rate, the torque objective's reading (``objective``, with its parameter) and, without
    a trajectory, the kind of reference (``reference``). A tuning run or a widget builds
    one and calls :meth:`run` for every candidate (as pymoo's ``Problem`` and motulator's
    ``Simulation`` reuse their setting); :func:`simulate` is ``ClosedLoop(...).run(...)``.
    The parameters are :func:`simulate`'s except ``position_gains``.
    """

    def __init__(self, scheme="six-step", *, speed_gains=None, current_gains=None,
                 trajectory=None, seed=0, duration=None, motor=None, drive=None, cfg=None,
                 loop=None, inverter=None, load_torque=0.0, dt_out=1e-4, f_cut=None,
                 objective=None, reference="steps"):  # fmt: skip
        motor, drive, cfg, loop = _resolve(motor, drive, cfg, loop, inverter, scheme)
        reading, rparam = _reading(objective, f_cut)
        if trajectory is None:
            try:
                if reference == "steps":
                    trajectory = default_trajectory(seed=seed)
                else:
                    from .trajectory import reference_trajectory

                    trajectory = reference_trajectory(reference, seed=seed, motor=motor,
                                                      drive=drive, loop=loop)  # fmt: skip
            except ValueError as err:
                raise ParameterError(str(err)) from None
        elif reference != "steps":
            raise ParameterError(
                f"reference = {reference!r} and a trajectory: give one of them (reference "
                "names the kind of trajectory made when none is given)"
            )
        if reading.name == "hold":  # the reading is made under its load
            load_torque = guards.scalar("load_torque", load_torque, "N m") + rparam
        if duration is None:
            duration = getattr(trajectory, "duration", None)
        n_per = guards.check_duration(duration, drive)
        dflt = default_gains(scheme, motor, drive)
        self.default_position = dflt["position"]
        spd = guards.finite("speed_gains", dflt["speed"] if speed_gains is None else speed_gains)
        cur = guards.finite("current_gains", dflt["current"] if current_gains is None
                            else current_gains)  # fmt: skip
        if spd.shape != (2,) or cur.shape != (2,):
            raise ParameterError("speed_gains and current_gains: two gains [kp, ki] each")
        if speed_gains is not None:
            guards.nonnegative("speed_gains", spd)
        if current_gains is not None:
            guards.nonnegative("current_gains", cur)
        load = guards.scalar("load_torque", load_torque, "N m")
        guards.check_dt_out(dt_out, cfg)
        self.scheme, self.motor, self.drive, self.cfg, self.n_per = scheme, motor, drive, cfg, n_per
        T = drive.T_pwm
        dur = n_per * T
        self.n_out = int(math.floor(dur / dt_out + 1e-9)) + 1
        self.check_batch(1)
        try:  # the check torque_distortion makes on the bins, before the cost of a run
            self._fc, self._fs = obj.check_cutoff(rparam if reading.name == "band"
                                                  else obj.F_CUT_DEFAULT,
                                                  1.0 / dt_out, self.n_out - 1)  # fmt: skip
        except ValueError as err:
            raise ParameterError(
                f"duration = {duration!r} s, dt_out = {dt_out!r} s: the torque objective f2 "
                f"cannot be formed: {err}"
            ) from None
        self._k_cut = obj.low_band_top(self._fc, self._fs, self.n_out - 1)
        ref, TL, (ref_peak, tl_lo, tl_hi) = guards.sample_trajectory(trajectory, n_per, T)
        guards.check_angle("trajectory.reference", ref_peak, motor, peak=True)
        guards.check_load_peak("trajectory and load_torque",
                               max(abs(tl_lo + load), abs(tl_hi + load)), motor, drive)  # fmt: skip
        self.ref = ref
        self.TL = TL if load == 0 else TL + load
        self.P = build_P(motor, drive, cfg, scheme, theta0=float(ref[0]),
                         t_stat=round(0.5 * n_per) * T, dt_out=dt_out)  # fmt: skip
        self.cpar = closed_cpar(scheme, ctl.MODE_CLOSED, spd, cur, loop, drive, dflt["Tf"])
        self.trajectory = trajectory
        self.reading, self.reading_param = reading, rparam
        self._reading_setup(dt_out, T, loop)
        self.settings = {
            "scheme": scheme,
            "fidelity": cfg.fidelity,
            "motor": motor.as_dict(),
            "drive": {"Vdc": drive.Vdc, "f_pwm": drive.f_pwm},
            "duration": dur,
            "speed_gains": spd.tolist(),
            "current_gains": cur.tolist(),
            "loop": dict(vars(loop)),
            "gains_source": dflt["source"],
            "objective": reading.label(rparam),
            "objective_unit": reading.unit,
        }

    def _reading_setup(self, dt_out, T, loop):
        """What the torque reading needs of the run, made once: a check that the
        reference has a hold (``hold``; one without is refused), the cruise speed
        (``harmonic``: the smooth reference's speed limit, else the cascade's)."""
        name = self.reading.name
        if name == "hold":
            # the reference the controller used at each output sample (its control instant)
            k = np.minimum(np.floor(np.arange(self.n_out) * dt_out / T + 1e-9).astype(int),
                           self.n_per - 1)  # fmt: skip
            if not rd.hold_mask(self.ref[k]).any():
                raise ParameterError("objective hold: the reference has no hold to measure in")
        elif name == "harmonic":
            w = getattr(self.trajectory, "v_max", None) or loop.w_max
            self._w_cruise = rd.CRUISE_FRACTION * float(w)

    def _f2(self, out):
        """f2 of a batch's samples under the prepared reading (rows: candidates)."""
        name = self.reading.name
        if name == "band":
            return obj.f2_rows(out[:, K.CH_TEM, 1:], out[:, K.CH_TE2, 1:], self._fs, self._k_cut)
        if name == "hold":  # the holds of the reference the run records (as hold_error's)
            return rd.hold_ripple_rows(out[:, K.CH_TEM, 1:], out[:, K.CH_TE2, 1:],
                                        rd.hold_mask(out[0, K.CH_REF]))  # fmt: skip
        th = np.ascontiguousarray(out[:, K.CH_TH])
        return rd.harmonic_ripple_rows(
            np.ascontiguousarray(out[:, K.CH_TEM, 1:]), th, 1.0 / self._fs,
            float(self.motor.p * int(self.reading_param)),
            np.full(th.shape[0], self._w_cruise),
        )  # fmt: skip

    def run(self, position_gains=None) -> Result:
        """Simulate one position-gain set or a batch of them (one kernel call).

        Parameters
        ----------
        position_gains : array_like, optional
            ``[kp, ki, kd]`` (1/s, 1/s^2, -) or an ``(n, 3)`` array, one candidate per row,
            finite and >= 0; default :func:`~bldc_course.defaults.default_gains`.

        Returns
        -------
        Result
            As :func:`simulate`.
        """
        if position_gains is None:
            pos = guards.gain_rows("position_gains", self.default_position, 3)
        else:
            pos = guards.nonnegative(
                "position_gains", guards.gain_rows("position_gains", position_gains, 3)
            )
        single = position_gains is None or np.asarray(position_gains).ndim == 1
        res, out, st = self._run(np.ascontiguousarray(pos), single,
                                 {"position_gains": pos.tolist()})  # fmt: skip
        # the objectives of the batch's samples: the cores of obj.iae,
        # obj.torque_distortion and obj.hold_error (their arguments are this run's own
        # samples, the cutoff was checked when it was prepared). A non-finite end makes f1
        # non-finite: failed. A run whose energy balance did not close (its numerics did
        # not hold) fails as one the kernel aborted
        ref_s, th_s = out[:, K.CH_REF], out[:, K.CH_TH]
        ok = (st[:, K.S_FAIL] <= 0) & ~np.atleast_1d(res.stats["failed"])
        with np.errstate(all="ignore"):
            f1 = obj.iae_rows(np.diff(res.t), ref_s, th_s)
            f2 = self._f2(out)
            f1, f2, failed = obj.safe_objectives(f1, f2, ok)
            hold, _ = obj.hold_rows(ref_s, th_s)
        final = np.where(failed, obj.PENALTY_IAE, np.abs(ref_s[:, -1] - th_s[:, -1]))
        settled = ~failed & (hold <= obj.SETTLE_TOL)
        res.objectives = {"iae": f1, "thd": f2, "final_error": final, "failed": failed,
                          "hold_error": hold, "settled": settled}  # fmt: skip
        if single:
            res.objectives = {k: v[0] for k, v in res.objectives.items()}
        return res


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
        :data:`~.guards.OMEGA0_MAX` no-load speeds, a load beyond
        :data:`~.guards.LOAD_MAX` stall torques, ``theta0`` beyond
        :data:`~.guards.ANGLE_MAX` electrical radians, a ``dt_out`` below the event
        resolution, an interval cap (Ls/R) below twice it, or a run too large
        (:data:`~.guards.INTERVALS_MAX` kernel intervals, memory).
    """
    return OpenLoop(
        scheme, duration=duration, motor=motor, drive=drive, cfg=cfg, inverter=inverter,
        load_torque=load_torque, locked_rotor=locked_rotor, omega0=omega0, theta0=theta0,
        dt_out=dt_out, stats_from=stats_from, angle_compensation=angle_compensation,
    ).run(duty=duty, v_dq=v_dq)  # fmt: skip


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
        load beyond :data:`~.guards.LOAD_MAX` stall torques, and as :func:`run_open_loop`).
    """
    return SpeedLoop(
        scheme, current_gains=current_gains, speed_ref=speed_ref, t_step=t_step,
        duration=duration, motor=motor, drive=drive, cfg=cfg, loop=loop, inverter=inverter,
        load_torque=load_torque, dt_out=dt_out,
    ).run(speed_gains)  # fmt: skip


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
    objective: str | None = None,
    reference: str = "steps",
) -> Result:
    """Cascaded position control, closed loop, for a batch of position-gain sets.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    position_gains : array_like, optional
        ``[kp, ki, kd]`` (1/s, 1/s^2, -) or an ``(n, 3)`` array, one candidate per row,
        simulated in one kernel call; finite and >= 0.  Default
        :func:`~bldc_course.defaults.default_gains`.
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
    objective : str, optional
        The reading of f2, ``"name"`` or ``"name:value"`` (``readings.READINGS``):
        ``"band"`` (default; the band split at ``f_cut``, e.g. ``"band:100"``), ``"hold"``
        (torque ripple in the holds, N m, under a load added to ``load_torque``, default
        ``"hold:0.005"``), ``"harmonic"`` (RMS of harmonic ``order`` of the electrical
        angle while cruising, N m, default ``"harmonic:6"``).
    reference : str
        Kind of the default trajectory when none is given: ``"steps"`` (the paper's) or
        ``"smooth"`` (:func:`~bldc_course.trajectory.smooth_trajectory`, seeded by ``seed``).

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
        non-finite gain, a load beyond :data:`~.guards.LOAD_MAX` stall torques, a reference beyond
        :data:`~.guards.ANGLE_MAX` electrical radians, a ``dt_out`` below the event resolution, a
        record too short for f2, or a run too large (:data:`~.guards.INTERVALS_MAX`, memory).
    """
    return ClosedLoop(
        scheme, speed_gains=speed_gains, current_gains=current_gains, trajectory=trajectory,
        seed=seed, duration=duration, motor=motor, drive=drive, cfg=cfg, loop=loop,
        inverter=inverter, load_torque=load_torque, dt_out=dt_out, f_cut=f_cut,
        objective=objective, reference=reference,
    ).run(position_gains)  # fmt: skip
