"""The design of the drive's loops on the linear models: the FOC current PI, the speed PI
for a phase margin at a crossover (stage 1 of the paper), and the position PID's
analysis and search box for NSGA-II (stage 2).

Built on :mod:`bldc_course.linear` (the averaged plants) and :mod:`bldc_course.loops`
(the sampled loops: ZOH, the one-sample delay, the discrete PI).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import control as ct
import numpy as np
import scipy.optimize

from .checks import check_real, check_scheme
from .linear import (
    foc_nlsys,
    linearise,
    operating_point,
    six_step_nlsys,
)
from .loops import (
    PI_METHODS,
    closed_loop_bandwidth,
    delay,
    discrete_loop,
    discrete_pi,
    freqresp,
    loop_margins,
    ss2tf,
    tf2ss,
)
from .params import DrivePars, MotorPars

__all__ = [
    "CurrentPI",
    "design_current_pi",
    "speed_plant",
    "SpeedPI",
    "design_speed_pi",
    "speed_loop",
    "SpeedLoopModel",
    "drop_theta",
    "io_tf",
    "omega_tf",
]


# ======================================================================================
# Current loop (FOC)
# ======================================================================================
@dataclass(frozen=True)
class CurrentPI:
    """A d or q current PI and what it achieves on the sampled loop with delay.

    Parameters
    ----------
    kp : float
        Proportional gain (V/A).
    ki : float
        Integral gain (V/(A s)).
    bandwidth_hz : float
        Design bandwidth (Hz): the closed-loop bandwidth of the delay-free loop.
    Ts : float
        Sample time (s).
    pi_method : str
        PI discretisation (see :func:`discrete_pi`).
    phase_margin_deg : float
        Phase margin with ZOH and the one-sample delay (deg).
    phase_margin_estimate_deg : float
        The design estimate ``90 - 360 f_bw 1.5 Ts`` (deg).
    gain_margin_db : float
        Gain margin with delay (dB).
    crossover_hz : float
        Gain crossover with delay (Hz).
    closed_loop_bandwidth_hz : float
        -3 dB bandwidth of the closed loop with delay (Hz).  It exceeds the design
        bandwidth: the delay's phase lag raises ``|T|`` above the first-order roll-off.
    """

    kp: float
    ki: float
    bandwidth_hz: float
    Ts: float
    pi_method: str
    phase_margin_deg: float
    phase_margin_estimate_deg: float
    gain_margin_db: float
    crossover_hz: float
    closed_loop_bandwidth_hz: float
    units: dict = field(default_factory=lambda: {"kp": "V/A", "ki": "V/(A s)"})


def _rl_plant(motor: MotorPars):
    """One d-q axis with the cross-coupling and back-EMF decoupled: ``1/(Ls s + R)`` (A/V)."""
    return ct.tf([1.0], [motor.Ls, motor.R], inputs="v", outputs="i", name="axis")


def design_current_pi(
    motor: MotorPars | None = None,
    drive: DrivePars | None = None,
    bandwidth_hz: float | None = None,
    pi_method: str = "backward",
) -> CurrentPI:
    r"""Current PI by internal-model control (pole-zero cancellation), for FOC's d and q.

    Derivation.  With the back-EMF and the ``p omega Ls`` cross-coupling treated as
    disturbances (or fed forward), each axis is ``G(s) = 1/(Ls s + R)`` (A/V).  The PI
    ``C(s) = kp + ki/s = kp (s + ki/kp)/s`` with ``ki/kp = R/Ls`` puts its zero on the
    plant pole, so ``L(s) = kp/(Ls s)`` and the closed loop is first order,
    ``T(s) = 1/(s/w_bw + 1)`` with ``w_bw = kp/Ls``::

        kp = 2 pi f_bw Ls   (V/A),      ki = 2 pi f_bw R   (V/(A s))

    (Harnefors and Nee, IEEE Trans. Ind. Appl. 34(1), 1998).  The sampled loop adds the
    ZOH and the one-sample computation delay, about ``1.5 Ts`` of dead time; on the
    crossover ``f_bw`` of ``L = w_bw/s`` this costs ``360 f_bw 1.5 Ts`` degrees, so the
    phase margin is ``PM ~ 90 - 540 f_bw/f_pwm`` (deg).

    Default bandwidth ``f_pwm/20`` (1 kHz at 20 kHz): ``PM ~ 90 - 27 = 63 deg``; the
    60 deg usually asked for allows ``f_bw <= f_pwm/18``, and the loop loses stability
    (``PM -> 0``) near ``f_pwm/6``.  The margins returned are computed, not estimated,
    on the sampled loop with delay.  Because of the delay the closed loop's -3 dB point
    lies above ``f_bw`` (about 2.7 kHz for the default); ``f_bw`` is the bandwidth of the
    loop as designed, i.e. without delay.

    Parameters
    ----------
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`): ``R`` (ohm), ``Ls`` (H).
    drive : DrivePars, optional
        Drive (default :class:`~bldc_course.params.DrivePars`): ``f_pwm`` (Hz).
    bandwidth_hz : float, optional
        Design bandwidth ``f_bw`` (Hz), ``0 < f_bw < f_pwm/6``; default ``f_pwm/20``.
    pi_method : str
        PI discretisation, see :func:`discrete_pi`.

    Returns
    -------
    CurrentPI
        Gains in V/A and V/(A s) with the achieved margins.
    """
    motor = MotorPars() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    f_pwm = drive.f_pwm
    if bandwidth_hz is None:
        bandwidth_hz = f_pwm / 20.0
    check_real(
        "bandwidth_hz",
        bandwidth_hz,
        0.0,
        f_pwm / 6.0,
        "Hz; at f_pwm/6 the 1.5 Ts delay eats the whole 90 deg phase margin",
        hi_open=True,
    )
    w = 2.0 * math.pi * float(bandwidth_hz)
    Ts = drive.T_pwm
    kp, ki = w * motor.Ls, w * motor.R
    L = discrete_loop(_rl_plant(motor), kp, ki, Ts, 1, pi_method)
    m = loop_margins(L)
    return CurrentPI(
        kp=kp,
        ki=ki,
        bandwidth_hz=float(bandwidth_hz),
        Ts=Ts,
        pi_method=pi_method,
        phase_margin_deg=m["phase_margin_deg"],
        phase_margin_estimate_deg=90.0 - 360.0 * float(bandwidth_hz) * 1.5 * Ts,
        gain_margin_db=m["gain_margin_db"],
        crossover_hz=m["gain_crossover_hz"],
        closed_loop_bandwidth_hz=closed_loop_bandwidth(ct.feedback(L, 1)),
    )


# ======================================================================================
# Speed loop
# ======================================================================================
def _sampled_foc_plant(motor, drive, omega0):
    """ZOH-sampled linear d-q plant about ``omega0`` (no-load, ``id = 0``)."""
    sys = foc_nlsys(motor, drive)
    lin = linearise(sys, operating_point(sys, omega0))
    return ct.sample_system(lin, drive.T_pwm, "zoh", name="plant")


def speed_plant(
    motor: MotorPars | None = None,
    drive: DrivePars | None = None,
    scheme: str = "six-step",
    current_pi: CurrentPI | None = None,
    omega0: float = 0.0,
    delay_samples: int = 1,
    pi_method: str = "backward",
):
    """The discrete plant the speed PI drives, delay included.

    six-step: ``d_cmd -> [omega, theta, i, Te]`` = ``z^-n`` then the ZOH-sampled averaged
    motor.  FOC: ``iq_ref -> [omega, theta, id, iq, Te]`` = both current loops closed
    around the ZOH-sampled d-q model linearised at ``omega0`` (``id_ref = 0``), each
    current PI followed by the ``z^-n`` computation delay.

    Parameters
    ----------
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`).
    drive : DrivePars, optional
        Drive (default :class:`~bldc_course.params.DrivePars`); ``Ts = 1/f_pwm`` (s).
    scheme : str
        ``"six-step"`` or ``"foc"``.
    current_pi : CurrentPI, optional
        FOC current PI (default :func:`design_current_pi`); ignored for six-step.
    omega0 : float
        Operating speed of the FOC linearisation (rad/s), default 0 (the d axis then
        decouples exactly).
    delay_samples : int
        Computation delay (samples), default 1.
    pi_method : str
        Discretisation of the current PIs.

    Returns
    -------
    control.StateSpace
        Discrete (``dt = Ts``) with named signals; input ``d_cmd`` (-) or ``iq_ref``
        (A), plus ``T_L`` (N m).
    """
    motor = MotorPars() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    check_scheme(scheme)
    Ts = drive.T_pwm
    if scheme == "six-step":
        sys = six_step_nlsys(motor, drive)
        lin = linearise(sys, operating_point(sys, omega0))
        Pd = ct.sample_system(lin, Ts, "zoh", name="plant")
        dl = ct.ss(delay(Ts, delay_samples, inp="d_cmd", out="d"), name="delay")
        return ct.interconnect(
            [Pd, dl],
            inplist=["d_cmd", "T_L"],
            outlist=["omega", "theta", "i", "Te"],
            inputs=["d_cmd", "T_L"],
            outputs=["omega", "theta", "i", "Te"],
            name="speed_plant",
        )
    current_pi = design_current_pi(motor, drive) if current_pi is None else current_pi
    Pd = _sampled_foc_plant(motor, drive, omega0)
    blocks = [Pd]
    for ax in ("d", "q"):
        C = tf2ss(discrete_pi(current_pi.kp, current_pi.ki, Ts, pi_method))
        C = ct.ss(C, inputs=f"e_{ax}", outputs=f"v{ax}_cmd", name=f"pi_{ax}")
        err = ct.summing_junction([f"i{ax}_ref", f"-i{ax}"], f"e_{ax}", dt=Ts, name=f"sum_{ax}")
        dl = delay(Ts, delay_samples, inp=f"v{ax}_cmd", out=f"v{ax}")
        dl = ct.ss(dl, name=f"delay_{ax}")
        blocks += [C, err, dl]
    return ct.interconnect(
        blocks,
        inplist=["iq_ref", "T_L"],
        outlist=["omega", "theta", "id", "iq", "Te"],
        inputs=["iq_ref", "T_L"],
        outputs=["omega", "theta", "id", "iq", "Te"],
        name="speed_plant",
        check_unused=False,
    )


def drop_theta(sys):
    """Remove the ``theta`` integrator state(s) and output from a linear model.

    ``theta`` integrates ``omega`` and feeds nothing back, so every other response is
    unchanged; left in, its pole at ``z = 1`` (or ``s = 0``) and a round-off zero next
    to it would spoil the speed-loop transfer functions.

    Parameters
    ----------
    sys : control.StateSpace
        A linear model with a state ``theta`` (or ``*_theta``) and an output ``theta``.
    """
    names = list(sys.state_labels)
    drop = [k for k, n in enumerate(names) if n == "theta" or n.endswith("_theta")]
    keep = [k for k in range(len(names)) if k not in drop]
    outs = [k for k, n in enumerate(sys.output_labels) if n != "theta"]
    A, B, C, D = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    if np.any(A[np.ix_(keep, drop)]) or np.any(C[np.ix_(outs, drop)]):
        raise ValueError(f"sys = {sys.name!r}: its theta state feeds back; cannot drop it")
    return ct.ss(
        A[np.ix_(keep, keep)],
        B[keep, :],
        C[np.ix_(outs, keep)],
        D[outs, :],
        sys.dt,
        inputs=list(sys.input_labels),
        outputs=[sys.output_labels[k] for k in outs],
        states=[names[k] for k in keep],
        name=f"{sys.name}_no_theta",
    )


def io_tf(sys, inp, out):
    """SISO transfer function ``inp -> out`` of a (discrete) state-space model.

    Parameters
    ----------
    sys : control.StateSpace
        The model.
    inp : str
        Input signal name.
    out : str
        Output signal name.
    """
    G = ss2tf(sys[sys.output_labels.index(out), sys.input_labels.index(inp)])
    return ct.tf(G.num[0][0], G.den[0][0], sys.dt, inputs=inp, outputs=out)


def omega_tf(P):
    """SISO transfer function from the speed plant's control input to ``omega``.

    Parameters
    ----------
    P : control.StateSpace
        The speed plant of :func:`speed_plant`.
    """
    return io_tf(drop_theta(P), P.input_labels[0], "omega")


@dataclass(frozen=True)
class SpeedPI:
    """A speed PI and what it achieves on the sampled loop with delay.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    kp : float
        Proportional gain: six-step duty per rad/s (s/rad); FOC A per rad/s (A s/rad).
    ki : float
        Integral gain: six-step duty per (rad/s) per s (1/rad); FOC A/rad.
    phase_margin_deg : float
        Phase margin (deg) from ``control.stability_margins`` on the discrete loop.
    gain_margin_db : float
        Gain margin (dB).
    crossover_hz : float
        Gain crossover (Hz).
    max_sensitivity : float
        Peak of ``|1/(1 + L)|`` (-).
    closed_loop_bandwidth_hz : float
        -3 dB bandwidth of ``omega_ref -> omega`` (Hz).
    method : str
        How the crossover was chosen.
    Ts : float
        Sample time (s).
    pi_method : str
        PI discretisation.
    current_pi : CurrentPI or None
        The FOC current PI the design assumed (``None`` for six-step).
    delay_samples : int
        Computation delay the design assumed (samples).
    units : dict
        Units of ``kp`` and ``ki``.
    """

    scheme: str
    kp: float
    ki: float
    phase_margin_deg: float
    gain_margin_db: float
    crossover_hz: float
    max_sensitivity: float
    closed_loop_bandwidth_hz: float
    method: str
    Ts: float
    pi_method: str
    current_pi: CurrentPI | None
    delay_samples: int
    units: dict


def _pi_for_crossover(P, w, pm_rad, Ts, pi_method):
    """(kp, ki) putting ``|L| = 1`` and ``arg L = -pi + pm`` at ``w`` (rad/s), arrays."""
    Pz = freqresp(P, w)
    z = np.exp(1j * w * Ts)
    integ = {"backward": Ts * z / (z - 1), "forward": Ts / (z - 1)}.get(pi_method)
    if integ is None:
        integ = Ts / 2 * (z + 1) / (z - 1)
    target = np.exp(1j * (-math.pi + pm_rad)) / Pz
    ki = target.imag / integ.imag
    kp = target.real - ki * integ.real
    return kp, ki


def design_speed_pi(
    motor: MotorPars | None = None,
    drive: DrivePars | None = None,
    scheme: str = "six-step",
    phase_margin_deg: float = 60.0,
    crossover_hz: float | None = None,
    current_pi: CurrentPI | None = None,
    omega0: float = 0.0,
    pi_method: str = "backward",
    delay_samples: int = 1,
) -> SpeedPI:
    r"""Speed PI from a phase-margin target, solved on the exact discrete loop with delay.

    Method.  ``L(z) = C(z) P(z)`` with ``P`` from :func:`speed_plant` (ZOH plant and
    computation delay; for FOC the closed sampled current loops) and
    ``C(z) = kp + ki I(z)``, ``I(z)`` the PI's integrator (``Ts z/(z-1)`` backward).  At
    a chosen crossover ``w_c`` the conditions ``|L| = 1`` and ``arg L = -180 + PM`` read
    ``kp + ki I(e^{j w_c Ts}) = e^{j(-pi + PM)}/P(e^{j w_c Ts})``; ``C`` is linear in
    ``(kp, ki)``, so the real and imaginary parts give both gains in closed form.

    * ``crossover_hz`` given: that is the design (an error if it needs ``kp < 0`` or
      ``ki < 0``).
    * ``crossover_hz = None``: among all crossovers with ``kp, ki >= 0`` the one with the
      largest ``ki`` is taken.  After a load-torque step the integral state must supply
      the whole steady change ``du`` of the PI output, so the integrated speed error is
      exactly ``du/ki``: the largest ``ki`` is the best load rejection at the required
      phase margin (the "maximum integral gain" criterion of Astrom and
      Hagglund, *Advanced PID Control*, ISA 2006, ch. 7, with the phase margin as the
      robustness constraint).  Above that crossover ``ki`` falls again while ``kp``
      keeps growing into the plant's (and delay's) phase roll-off.

    The achieved margins are then read off ``control.stability_margins`` on the discrete
    loop and the closed-loop bandwidth from :func:`closed_loop_bandwidth`, i.e. checked
    rather than assumed.

    Parameters
    ----------
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`).
    drive : DrivePars, optional
        Drive (default :class:`~bldc_course.params.DrivePars`).
    scheme : str
        ``"six-step"`` (PI output: signed duty, -) or ``"foc"`` (PI output: ``iq_ref``, A).
    phase_margin_deg : float
        Target phase margin (deg), 20 < PM < 85.
    crossover_hz : float, optional
        Gain crossover (Hz), ``0 < f_c < f_pwm/2``; default: maximum integral gain.
    current_pi : CurrentPI, optional
        FOC current PI (default :func:`design_current_pi`); ignored for six-step.
    omega0 : float
        Operating speed of the linearisation (rad/s), default 0.
    pi_method : str
        PI discretisation, see :func:`discrete_pi`.
    delay_samples : int
        Computation delay the design assumes (samples), default 1, as in the kernel.
        0 shows what a design that forgets it believes (its margins are then those
        of a loop that does not exist).

    Returns
    -------
    SpeedPI
        six-step ``kp`` (duty per rad/s = s/rad), ``ki`` (duty per rad = 1/rad); FOC
        ``kp`` (A s/rad), ``ki`` (A/rad); margins and closed-loop bandwidth.
    """
    motor = MotorPars() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    check_scheme(scheme)
    check_real("phase_margin_deg", phase_margin_deg, 20.0, 85.0, "deg", hi_open=True)
    if pi_method not in PI_METHODS:
        raise ValueError(f"pi_method = {pi_method!r}: allowed are {', '.join(PI_METHODS)}")
    Ts = drive.T_pwm
    if scheme == "foc":
        current_pi = design_current_pi(motor, drive) if current_pi is None else current_pi
    else:
        current_pi = None
    P = speed_plant(motor, drive, scheme, current_pi, omega0, delay_samples, pi_method)
    P = omega_tf(P)
    pm = math.radians(phase_margin_deg)
    w_ny = math.pi / Ts
    if crossover_hz is not None:
        check_real("crossover_hz", crossover_hz, 0.0, drive.f_pwm / 2.0, "Hz", hi_open=True)
        wc = 2.0 * math.pi * float(crossover_hz)
        kp, ki = (float(v[0]) for v in _pi_for_crossover(P, np.array([wc]), pm, Ts, pi_method))
        if kp < 0 or ki < 0:
            raise ValueError(
                f"crossover_hz = {crossover_hz!r}: a PI reaches PM = {phase_margin_deg} deg "
                f"there only with kp = {kp:.3g}, ki = {ki:.3g}; choose a crossover where both "
                "are >= 0 (omit crossover_hz for the maximum-integral-gain design)"
            )
        method = f"phase margin {phase_margin_deg:g} deg at a given crossover {crossover_hz:g} Hz"
    else:
        w = np.logspace(math.log10(w_ny) - 5, math.log10(0.9 * w_ny), 600)
        kps, kis = _pi_for_crossover(P, w, pm, Ts, pi_method)
        ok = (kps >= 0) & (kis >= 0)
        if not np.any(ok):
            raise ValueError(f"phase_margin_deg = {phase_margin_deg!r}: no PI crossover reaches it")
        k = int(np.argmax(np.where(ok, kis, -np.inf)))
        lo, hi = w[max(k - 1, 0)], w[min(k + 1, w.size - 1)]

        def neg_ki(x):
            kp_, ki_ = _pi_for_crossover(P, np.array([x]), pm, Ts, pi_method)
            return -ki_[0] if kp_[0] >= 0 else np.inf

        res = scipy.optimize.minimize_scalar(
            neg_ki, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6 * hi}
        )
        wc = float(res.x) if np.isfinite(res.fun) and -res.fun >= kis[k] else float(w[k])
        kp, ki = (float(v[0]) for v in _pi_for_crossover(P, np.array([wc]), pm, Ts, pi_method))
        method = (
            f"phase margin {phase_margin_deg:g} deg, crossover chosen for maximum integral "
            "gain (Astrom-Hagglund)"
        )
    L = discrete_loop(P, kp, ki, Ts, 0, pi_method)
    m = loop_margins(L)
    T = ct.feedback(L, 1)
    units = (
        {"kp": "s/rad (duty per rad/s)", "ki": "1/rad (duty per rad/s per s)"}
        if scheme == "six-step"
        else {"kp": "A s/rad (A per rad/s)", "ki": "A/rad (A per rad/s per s)"}
    )
    return SpeedPI(
        scheme=scheme,
        kp=kp,
        ki=ki,
        phase_margin_deg=m["phase_margin_deg"],
        gain_margin_db=m["gain_margin_db"],
        crossover_hz=m["gain_crossover_hz"],
        max_sensitivity=m["max_sensitivity"],
        closed_loop_bandwidth_hz=closed_loop_bandwidth(T),
        method=method,
        Ts=Ts,
        pi_method=pi_method,
        current_pi=current_pi,
        delay_samples=int(delay_samples),
        units=units,
    )


def speed_loop(
    motor: MotorPars | None = None,
    drive: DrivePars | None = None,
    speed_pi: SpeedPI | None = None,
    scheme: str | None = None,
    omega0: float = 0.0,
    delay_samples: int = 1,
):
    """The closed discrete speed loop (linear: no duty or current limits).

    Parameters
    ----------
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`).
    drive : DrivePars, optional
        Drive (default :class:`~bldc_course.params.DrivePars`).
    speed_pi : SpeedPI, optional
        Speed PI (default :func:`design_speed_pi` for ``scheme``).
    scheme : str, optional
        ``"six-step"`` or ``"foc"``; default that of ``speed_pi``, else six-step.
    omega0 : float
        Operating speed of the linearisation (rad/s).
    delay_samples : int
        Computation delay (samples), default 1.

    Returns
    -------
    control.StateSpace
        Discrete; inputs ``omega_ref`` (rad/s), ``T_L`` (N m); outputs ``omega``
        (rad/s), ``theta`` (rad), ``u`` (the PI output: duty, -, or ``iq_ref``, A),
        ``Te`` (N m).
    """
    motor = MotorPars() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    if scheme is None:
        scheme = speed_pi.scheme if speed_pi is not None else "six-step"
    check_scheme(scheme)
    if speed_pi is None:
        speed_pi = design_speed_pi(motor, drive, scheme, omega0=omega0)
    if speed_pi.scheme != scheme:
        raise ValueError(f"scheme = {scheme!r}: speed_pi was designed for {speed_pi.scheme!r}")
    Ts = drive.T_pwm
    P = speed_plant(
        motor, drive, scheme, speed_pi.current_pi, omega0, delay_samples, speed_pi.pi_method
    )
    cmd = P.input_labels[0]
    C = tf2ss(discrete_pi(speed_pi.kp, speed_pi.ki, Ts, speed_pi.pi_method))
    C = ct.ss(C, inputs="e_omega", outputs=cmd, name="speed_pi")
    err = ct.summing_junction(["omega_ref", "-omega"], "e_omega", dt=Ts, name="sum_w")
    sys = ct.interconnect(
        [P, C, err],
        inplist=["omega_ref", "T_L"],
        outlist=["omega", "theta", cmd, "Te"],
        inputs=["omega_ref", "T_L"],
        outputs=["omega", "theta", "u", "Te"],
        name="speed_loop",
        check_unused=False,
    )
    return sys


class SpeedLoopModel:
    """The linear, sampled speed loop of a scheme, for any speed-PI gains.

    Built once from :func:`bldc_course.design.speed_plant` (ZOH plant, one-sample
    computation delay, for FOC the closed current loops); the loop is
    ``L(z) = (kp + ki I(z)) P(z)`` with the PI's integrator ``I(z)``, exactly as
    :func:`~bldc_course.design.design_speed_pi` computes it.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`).
    drive : DrivePars, optional
        Drive (default :class:`~bldc_course.params.DrivePars`).
    delay_samples : int
        Computation delay (samples), default 1 as in the kernel.
    n_freq : int
        Points of the frequency grid of :meth:`margins` (-), log-spaced from
        ``1e-5`` of Nyquist to just below it.

    Attributes
    ----------
    design : SpeedPI
        The linear design (phase margin 60 deg) with this delay.
    plant : control.TransferFunction
        ``P(z)``: PI output (duty or ``iq_ref`` in A) to speed (rad/s).
    Ts : float
        Sample time (s).
    """

    def __init__(self, scheme="six-step", motor=None, drive=None, delay_samples=1, n_freq=6000):
        self.scheme = scheme
        self.motor = MotorPars() if motor is None else motor
        self.drive = DrivePars() if drive is None else drive
        self.delay_samples = int(delay_samples)
        self.design = design_speed_pi(
            self.motor, self.drive, scheme, delay_samples=self.delay_samples
        )
        self.Ts = self.drive.T_pwm
        S = speed_plant(
            self.motor, self.drive, scheme, self.design.current_pi, 0.0, self.delay_samples
        )
        # the same SISO plant design_speed_pi solves on (theta integrator removed)
        self.plant = omega_tf(S)
        w_ny = math.pi / self.Ts
        self._w = np.logspace(math.log10(w_ny) - 5, math.log10(w_ny * (1 - 1e-6)), int(n_freq))
        self._P = freqresp(self.plant, self._w)
        z = np.exp(1j * self._w * self.Ts)
        self._I = self.Ts * z / (z - 1.0)  # backward-Euler integrator, the kernel's PI

    def loop(self, kp: float, ki: float):
        """Loop transfer function ``L(z)`` for one gain pair.

        Parameters
        ----------
        kp : float
            Proportional gain (duty s/rad or A s/rad).
        ki : float
            Integral gain (duty/rad or A/rad).

        Returns
        -------
        control.TransferFunction
            ``L(z)`` (-), ``dt = Ts``.
        """
        return discrete_loop(self.plant, kp, ki, self.Ts, 0, self.design.pi_method)

    def margins(self, kp, ki):
        """Phase and gain margins for arrays of gains, from the frequency response.

        The gain crossovers are the sign changes of ``log|L|`` on the grid (refined by
        linear interpolation in ``log w``); the phase margin is the smallest over all
        crossovers.  The phase crossovers are those of the unwrapped phase through
        ``-180 - k 360`` deg; the gain margin is the smallest over them.

        Parameters
        ----------
        kp : array_like
            Proportional gains (duty s/rad or A s/rad).
        ki : array_like
            Integral gains (duty/rad or A/rad), broadcast against ``kp``.

        Returns
        -------
        tuple of numpy.ndarray
            ``(pm, gm)``: phase margin (deg) and gain margin (dB), broadcast shape;
            ``inf`` where there is no crossover.
        """
        kp, ki = np.broadcast_arrays(np.asarray(kp, float), np.asarray(ki, float))
        shape = kp.shape
        kp, ki = kp.reshape(-1, 1), ki.reshape(-1, 1)
        L = (kp + ki * self._I[None, :]) * self._P[None, :]
        mag = np.log(np.abs(L))
        ph = np.unwrap(np.angle(L), axis=1)
        pm = np.full(kp.shape[0], np.inf)
        gm = np.full(kp.shape[0], np.inf)
        for j in range(kp.shape[0]):
            s = np.nonzero(np.sign(mag[j, :-1]) != np.sign(mag[j, 1:]))[0]
            for i in s:
                a = mag[j, i] / (mag[j, i] - mag[j, i + 1])
                phi = ph[j, i] + a * (ph[j, i + 1] - ph[j, i])
                m = (math.degrees(phi) + 180.0 + 180.0) % 360.0 - 180.0
                pm[j] = min(pm[j], m)
            x = (ph[j] + math.pi) / (2 * math.pi)  # phase crossovers: x through an integer
            c = np.nonzero(np.floor(x[:-1]) != np.floor(x[1:]))[0]
            for i in c:
                target = math.ceil(min(x[i], x[i + 1]))
                a = (target - x[i]) / (x[i + 1] - x[i])
                g = mag[j, i] + a * (mag[j, i + 1] - mag[j, i])
                gm[j] = min(gm[j], -20.0 * g / math.log(10.0))
        return pm.reshape(shape), gm.reshape(shape)

    def exact_margins(self, kp: float, ki: float) -> dict:
        """``control.stability_margins`` of the loop for one gain pair.

        Parameters
        ----------
        kp : float
            Proportional gain (duty s/rad or A s/rad).
        ki : float
            Integral gain (duty/rad or A/rad).

        Returns
        -------
        dict
            :func:`bldc_course.loops.loop_margins` of ``L(z)``, plus
            ``closed_loop_bandwidth_hz`` (Hz) of ``omega_ref -> omega``.
        """
        L = self.loop(kp, ki)
        m = loop_margins(L)
        m["closed_loop_bandwidth_hz"] = closed_loop_bandwidth(ct.feedback(L, 1))
        return m

    def response(self, kp: float, ki: float, scenario, reference_lead: int = 0):
        """Linear prediction of a scenario: the speed for its reference and load steps.

        The closed loop of :func:`bldc_course.design.speed_loop` (inputs ``omega_ref``
        and ``T_L``), simulated with ``control.forced_response`` at the sample instants.
        No duty, current or voltage limit, no commutation, no discontinuous conduction:
        where the prediction leaves the simulation, one of these is at work.

        Parameters
        ----------
        kp : float
            Proportional gain (duty s/rad or A s/rad).
        ki : float
            Integral gain (duty/rad or A/rad).
        scenario : bldc_course.stage1.SpeedScenario
            Reference and load steps (any object with ``duration`` (s) and
            ``reference(t)``, ``load(t)``).
        reference_lead : int
            Samples by which the reference is read ahead (-). The simulation kernel's
            controller samples the plant and the reference at the same instant ``k T``
            (``e[k] = r[k] - y[k]``, the command applied one period later), so 0
            (default) reproduces :func:`~bldc_course.simulate.simulate_speed`'s timing;
            1 pairs each measurement with the next period's reference.

        Returns
        -------
        tuple of numpy.ndarray
            ``(t, omega)``: sample times (s) and speed (rad/s).
        """
        S = speed_loop(self.motor, self.drive, replace(self.design, kp=float(kp),
                                                           ki=float(ki)))  # fmt: skip
        S = S[S.output_labels.index("omega"), :]
        n = int(round(scenario.duration / self.Ts)) + 1
        t = np.arange(n) * self.Ts
        U = np.vstack([scenario.reference(t + reference_lead * self.Ts), scenario.load(t)])
        y = ct.forced_response(S, T=t, U=U).outputs
        return t, np.asarray(y, dtype=float).reshape(-1)

    def speed_pi(self, kp: float, ki: float):
        """The design's :class:`~bldc_course.design.SpeedPI` with other gains and their
        exact margins (for :func:`bldc_course.design.speed_loop` and friends).

        Parameters
        ----------
        kp : float
            Proportional gain (duty s/rad or A s/rad).
        ki : float
            Integral gain (duty/rad or A/rad).

        Returns
        -------
        SpeedPI
            ``method`` says the gains were set by hand or refined.
        """
        m = self.exact_margins(kp, ki)
        return replace(
            self.design,
            kp=float(kp),
            ki=float(ki),
            phase_margin_deg=m["phase_margin_deg"],
            gain_margin_db=m["gain_margin_db"],
            crossover_hz=m["gain_crossover_hz"],
            max_sensitivity=m["max_sensitivity"],
            closed_loop_bandwidth_hz=m["closed_loop_bandwidth_hz"],
            method="gains given (not designed); margins computed on the linear loop",
        )
