"""The design of the drive's loops on the linear models: the FOC current PI, the speed PI
for a phase margin at a crossover (stage 1 of the paper), and the position PID's
analysis and search box for NSGA-II (stage 2).

Built on :mod:`bldc_course.linear` (the averaged plants) and :mod:`bldc_course.loops`
(the sampled loops: ZOH, the one-sample delay, the discrete PI).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np
import scipy.optimize

from .checks import check_positive, check_range, check_scheme
from .linear import (
    foc_nlsys,
    linearise,
    operating_point,
    six_step_nlsys,
)
from .loops import (
    NYQ,
    PI_METHODS,
    closed_loop_bandwidth,
    delay,
    discrete_loop,
    discrete_pi,
    freqresp,
    loop_margins,
    max_abs_pole,
    ss2tf,
    tf2ss,
)
from .params import DrivePars, MotorPars

__all__ = [
    "CurrentPI",
    "current_loop",
    "design_current_pi",
    "speed_plant",
    "SpeedPI",
    "design_speed_pi",
    "speed_loop",
    "PositionLoop",
    "default_filter_tc",
    "position_loop",
    "PositionBounds",
    "position_pid_bounds",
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


def current_loop(motor: MotorPars, drive: DrivePars, pi: CurrentPI, delay_samples: int = 1):
    """The sampled current loop of one axis, open and closed.

    Parameters
    ----------
    motor : MotorPars
        Motor (``R`` ohm, ``Ls`` H).
    drive : DrivePars
        Drive (``f_pwm`` Hz gives ``Ts``).
    pi : CurrentPI
        The PI (V/A, V/(A s)).
    delay_samples : int
        Computation delay (samples), default 1.

    Returns
    -------
    tuple of control.TransferFunction
        ``(L, T)``: loop ``C z^-n G_zoh`` (-) and closed loop ``i_ref -> i`` (A/A) of the
        decoupled axis ``1/(Ls s + R)``.
    """
    L = discrete_loop(_rl_plant(motor), pi.kp, pi.ki, drive.T_pwm, delay_samples, pi.pi_method)
    return L, ct.feedback(L, 1)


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
    check_range(
        "bandwidth_hz",
        bandwidth_hz,
        0.0,
        f_pwm / 6.0,
        "Hz; at f_pwm/6 the 1.5 Ts delay eats the whole 90 deg phase margin",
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


def _drop_theta(sys):
    """Remove the ``theta`` integrator state(s) and output from a linear model.

    ``theta`` integrates ``omega`` and feeds nothing back, so every other response is
    unchanged; left in, its pole at ``z = 1`` (or ``s = 0``) and a round-off zero next
    to it would spoil the speed-loop transfer functions.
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


def _io_tf(sys, inp, out):
    """SISO transfer function ``inp -> out`` of a (discrete) state-space model."""
    G = ss2tf(sys[sys.output_labels.index(out), sys.input_labels.index(inp)])
    return ct.tf(G.num[0][0], G.den[0][0], sys.dt, inputs=inp, outputs=out)


def omega_tf(P):
    """SISO transfer function from the speed plant's control input to ``omega``."""
    return _io_tf(_drop_theta(P), P.input_labels[0], "omega")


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
    check_range("phase_margin_deg", phase_margin_deg, 20.0, 85.0, "deg")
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
        check_range("crossover_hz", crossover_hz, 0.0, drive.f_pwm / 2.0, "Hz")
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


# ======================================================================================
# Position loop
# ======================================================================================
def _pid_parts(kp, ki, kd, Tf, Ts, pi_method="backward"):
    """PI part (on the error) and filtered derivative part (on the measurement) as TFs.

    Derivative ``kd s/(Tf s + 1)`` by backward Euler:
    ``kd (z - 1)/((Tf + Ts) z - Tf)``.
    """
    Cpi = discrete_pi(kp, ki, Ts, pi_method)
    Cd = ct.tf([kd, -kd], [Tf + Ts, -Tf], Ts) if kd != 0.0 else ct.tf([0.0], [1.0], Ts)
    return Cpi, Cd


@dataclass(frozen=True)
class PositionLoop:
    """The position loop around the closed speed loop, for given PID gains.

    Parameters
    ----------
    L : control.TransferFunction
        Loop transfer function ``(C_pi + C_d) P`` (-), broken at the position measurement.
    T : control.StateSpace
        Closed loop ``theta_ref -> theta`` (rad/rad), derivative on the measurement.
    margins : dict
        :func:`loop_margins` of ``L``.
    stable : bool
        All closed-loop poles strictly inside the unit circle.
    max_pole : float
        Largest closed-loop pole magnitude (-).
    """

    L: object
    T: object
    margins: dict
    stable: bool
    max_pole: float


def _position_plant(motor, drive, speed_pi, omega0=0.0):
    """``omega_ref -> theta`` and ``omega_ref -> omega`` of the closed speed loop, as TFs."""
    S = speed_loop(motor, drive, speed_pi, omega0=omega0)
    P = _io_tf(S, "omega_ref", "theta")
    Tw = _io_tf(_drop_theta(S), "omega_ref", "omega")
    return S, P, Tw


def default_filter_tc(speed_pi: SpeedPI) -> float:
    """Default derivative filter time constant (s): ``1/(2 pi f_bw,speed)``.

    The derivative acts on the measured position, i.e. it feeds back a speed; the speed
    loop cannot follow anything faster than its bandwidth, so the filter corner is put
    there.

    Parameters
    ----------
    speed_pi : SpeedPI
        The speed design (its closed-loop bandwidth, Hz).

    Returns
    -------
    float
        ``Tf`` (s).
    """
    return 1.0 / (2.0 * math.pi * speed_pi.closed_loop_bandwidth_hz)


def position_loop(
    motor: MotorPars | None = None,
    drive: DrivePars | None = None,
    scheme: str = "six-step",
    *,
    kp: float,
    ki: float = 0.0,
    kd: float = 0.0,
    Tf: float | None = None,
    speed_pi: SpeedPI | None = None,
) -> PositionLoop:
    r"""Linear position loop: a PID around the closed, sampled speed loop.

    The position PID (sampled at ``Ts``, backward-Euler integral, derivative on the
    measurement with a first-order filter) gives the speed reference::

        omega_ref = kp e + ki sum(e) Ts - kd s/(Tf s + 1) theta,   e = theta_ref - theta

    ``kp`` (1/s), ``ki`` (1/s^2), ``kd`` (-: rad/s of speed reference per rad/s of
    measured speed), ``Tf`` (s).  Because the derivative acts on the measurement only,
    the loop transfer function, hence the margins, equals that of the textbook PID,
    ``L = (kp + ki I(z) + kd D(z)) P(z)``, ``P = omega_ref -> theta``; only the reference
    path differs: ``T = (kp + ki I) P/(1 + L)``.

    Parameters
    ----------
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`).
    drive : DrivePars, optional
        Drive (default :class:`~bldc_course.params.DrivePars`).
    scheme : str
        ``"six-step"`` or ``"foc"``.
    kp : float
        Proportional gain (1/s), >= 0.
    ki : float
        Integral gain (1/s^2), >= 0.
    kd : float
        Derivative gain (-), >= 0.
    Tf : float, optional
        Derivative filter time constant (s), > 0; default :func:`default_filter_tc`.
    speed_pi : SpeedPI, optional
        Inner speed PI (default :func:`design_speed_pi` for ``scheme``).

    Returns
    -------
    PositionLoop
        Loop, closed loop, margins and stability.
    """
    motor = MotorPars() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    check_scheme(scheme)
    for name, v, unit in (("kp", kp, "1/s"), ("ki", ki, "1/s^2"), ("kd", kd, "-")):
        check_range(name, v, 0.0, math.inf, unit, lo_open=False)
    speed_pi = design_speed_pi(motor, drive, scheme) if speed_pi is None else speed_pi
    Tf = default_filter_tc(speed_pi) if Tf is None else Tf
    check_positive("Tf", Tf, "s")
    Ts = drive.T_pwm
    S, P, _Tw = _position_plant(motor, drive, speed_pi)
    Cpi, Cd = _pid_parts(kp, ki, kd, Tf, Ts)
    C = Cpi + Cd
    L = C * P
    L = ct.tf(L.num[0][0], L.den[0][0], Ts, name="L_pos")
    # closed loop in state space (better conditioned than polynomial algebra)
    Pss = S[S.output_labels.index("theta"), S.input_labels.index("omega_ref")]
    Pss = ct.ss(Pss, inputs="omega_ref", outputs="theta", name="P")
    pi_ss = ct.ss(tf2ss(Cpi), inputs="e", outputs="u_pi", name="pid_pi")
    d_ss = ct.ss(tf2ss(Cd), inputs="theta", outputs="u_d", name="pid_d")
    e_sum = ct.summing_junction(["theta_ref", "-theta"], "e", dt=Ts, name="sum_e")
    u_sum = ct.summing_junction(["u_pi", "-u_d"], "omega_ref", dt=Ts, name="sum_u")
    T = ct.interconnect(
        [Pss, pi_ss, d_ss, e_sum, u_sum],
        inplist=["theta_ref"],
        outlist=["theta"],
        inputs=["theta_ref"],
        outputs=["theta"],
        name="position_loop",
    )
    rho = max_abs_pole(T)
    return PositionLoop(L=L, T=T, margins=loop_margins(L), stable=rho < 1.0, max_pole=rho)


@dataclass(frozen=True)
class PositionBounds:
    """Suggested search box for the position PID (for NSGA-II), with its reasons.

    Parameters
    ----------
    kp : tuple of float
        ``(0, kp_max)`` (1/s).
    ki : tuple of float
        ``(0, ki_max)`` (1/s^2).
    kd : tuple of float
        ``(0, kd_max)`` (-).
    ratio : float
        Position crossover at ``kp_max`` over the speed-loop bandwidth (-).
    speed_bandwidth_hz : float
        Closed speed-loop -3 dB bandwidth (Hz).
    crossover_hz : float
        Position crossover at ``kp_max`` (Hz).
    Tf : float
        Derivative filter time constant used (s).
    speed_pi : SpeedPI
        The inner loop the bounds refer to.
    """

    kp: tuple
    ki: tuple
    kd: tuple
    ratio: float
    speed_bandwidth_hz: float
    crossover_hz: float
    Tf: float
    speed_pi: SpeedPI

    def as_arrays(self):
        """Lower and upper bounds ``(xl, xu)`` in the order ``[kp, ki, kd]`` (pymoo style)."""
        lo = np.array([self.kp[0], self.ki[0], self.kd[0]])
        hi = np.array([self.kp[1], self.ki[1], self.kd[1]])
        return lo, hi


def position_pid_bounds(
    motor: MotorPars | None = None,
    drive: DrivePars | None = None,
    scheme: str = "six-step",
    ratio: float = 1.0 / 3.0,
    Tf: float | None = None,
    speed_pi: SpeedPI | None = None,
) -> PositionBounds:
    r"""A search box for the position PID that keeps the cascade a cascade.

    A cascade works when the outer loop is slower than the inner one: up to the speed
    bandwidth ``w_s`` the closed speed loop is ``T_w ~ 1`` and the plant the position PID
    sees is ``P = T_w/s ~ 1/s``; beyond it ``P`` falls faster and lags.  So:

    * ``kp``: with a P controller ``L = kp P`` crosses over near ``w = kp``.  The bound
      puts the crossover at ``w_c = ratio * w_s`` on the exact discrete loop:
      ``kp_max = 1/|P(e^{j w_c Ts})|`` (1/s).
    * ``ki``: the integral must act below the crossover; its zero ``ki/kp`` is kept at
      ``<= w_c/4`` with ``kp = kp_max``: ``ki_max = kp_max w_c/4`` (1/s^2).  With
      ``P ~ 1/s`` this is ``kp^2/4``, the critically damped ``s^2 + kp s + ki``, and costs
      about ``atan(1/4) = 14 deg`` of phase at the crossover.
    * ``kd``: the derivative feeds back the (filtered) speed; its part of the loop,
      ``kd D(z) P(z) ~ kd T_w/(Tf s + 1)``, is flat up to the speed bandwidth and only
      falls beyond.  If it reached 1 it would create a crossover at or above ``w_s``,
      i.e. fight the speed loop.  ``kd_max = ratio/max|D P|`` keeps it at ``ratio``
      (-).

    ``ratio = 1/3`` (default) leaves, for the default motor, phase margins of 33 to
    62 deg and gain margins of about 5 to 10 dB at the four corners of the
    ``kp = kp_max`` face (both schemes); ``ratio = 1/2`` is still stable there, but its
    worst corner (``ki = ki_max``, ``kd = 0``) keeps only 13 deg (FOC) or 18 deg
    (six-step) and 2-3 dB: too close to the speed loop, whose -3 dB bandwidth lies well
    above its crossover.  The box is a box: corners such as small ``kp`` with large ``ki``
    (an undamped double integrator) are badly damped or unstable, which the objectives
    must penalise.

    Parameters
    ----------
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`).
    drive : DrivePars, optional
        Drive (default :class:`~bldc_course.params.DrivePars`).
    scheme : str
        ``"six-step"`` or ``"foc"``.
    ratio : float
        Position crossover over speed bandwidth at ``kp_max`` (-), 0 < ratio < 1;
        default 1/3.
    Tf : float, optional
        Derivative filter time constant (s); default :func:`default_filter_tc`.
    speed_pi : SpeedPI, optional
        Inner speed PI (default :func:`design_speed_pi` for ``scheme``).

    Returns
    -------
    PositionBounds
        ``kp`` (1/s), ``ki`` (1/s^2), ``kd`` (-) ranges and the numbers behind them.
    """
    motor = MotorPars() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    check_scheme(scheme)
    check_range("ratio", ratio, 0.0, 1.0, "-, position crossover / speed bandwidth")
    speed_pi = design_speed_pi(motor, drive, scheme) if speed_pi is None else speed_pi
    Tf = default_filter_tc(speed_pi) if Tf is None else Tf
    check_positive("Tf", Tf, "s")
    Ts = drive.T_pwm
    _S, P, Tw = _position_plant(motor, drive, speed_pi)
    f_s = closed_loop_bandwidth(Tw)
    wc = 2.0 * math.pi * ratio * f_s
    kp_max = 1.0 / abs(freqresp(P, np.array([wc]))[0])
    ki_max = kp_max * wc / 4.0
    _Cpi, Cd = _pid_parts(0.0, 0.0, 1.0, Tf, Ts)
    w = np.logspace(math.log10(wc) - 3, math.log10(NYQ * math.pi / Ts), 2000)
    # kd D P -> T_w(1) = 1 at DC (D's zero at z = 1 cancels P's integrator)
    peak = max(float(np.max(np.abs(freqresp(Cd * P, w)))), abs(float(np.real(Tw.dcgain()))))
    kd_max = ratio / peak
    return PositionBounds(
        kp=(0.0, float(kp_max)),
        ki=(0.0, float(ki_max)),
        kd=(0.0, float(kd_max)),
        ratio=float(ratio),
        speed_bandwidth_hz=float(f_s),
        crossover_hz=float(wc / (2.0 * math.pi)),
        Tf=float(Tf),
        speed_pi=speed_pi,
    )
