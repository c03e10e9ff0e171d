"""Stage 2's linear analysis: the position loop around the closed speed loop, the
derivative filter, and the search box the NSGA-II tuning of the position PID uses.

Built on the speed loop of :mod:`bldc_course.design`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from .checks import check_real, check_scheme
from .design import SpeedPI, design_speed_pi, drop_theta, io_tf, speed_loop
from .loops import (
    NYQ,
    closed_loop_bandwidth,
    discrete_pi,
    freqresp,
    loop_margins,
    max_abs_pole,
    tf2ss,
)
from .params import DrivePars, MotorPars

__all__ = ["default_filter_tc", "PositionLoop", "position_loop", "PositionBounds",
           "position_pid_bounds"]  # fmt: skip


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
    P = io_tf(S, "omega_ref", "theta")
    Tw = io_tf(drop_theta(S), "omega_ref", "omega")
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
        check_real(name, v, 0.0, unit=unit, lo_open=False)
    speed_pi = design_speed_pi(motor, drive, scheme) if speed_pi is None else speed_pi
    Tf = default_filter_tc(speed_pi) if Tf is None else Tf
    check_real("Tf", Tf, 0.0, unit="s")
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
    check_real("ratio", ratio, 0.0, 1.0, "-, position crossover / speed bandwidth", hi_open=True)
    speed_pi = design_speed_pi(motor, drive, scheme) if speed_pi is None else speed_pi
    Tf = default_filter_tc(speed_pi) if Tf is None else Tf
    check_real("Tf", Tf, 0.0, unit="s")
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
