r"""Linear models of the drive with python-control, and the design of its PI loops.

The switching simulation resolves every PWM edge; this module keeps only what a linear
controller design needs, in the form python-control wants (STYLE.md: one right-hand side
``f(t, x, u, params)`` serves ``ct.nlsys``, ``find_eqpt`` and ``linearize``).

Models (SI units; ``omega`` and ``theta`` are MECHANICAL speed (rad/s) and angle (rad))
-------------------------------------------------------------------------------------
**Six-step, duty-cycle averaged** (:func:`six_step_nlsys`).  Two phases conduct in
series, say a (high) and b (low), ``i_a = -i_b = i``, c open.  Subtracting the phase
equations of DESIGN.md section 1 eliminates the star point::

    v_ab = v_aN - v_bN = 2 R i + 2 Ls di/dt + (e_a - e_b)

On the flat top of the trapezoid ``f_a = +1``, ``f_b = -1``, so ``e_a - e_b = 2 ke omega``.
Under H-PWM/L-ON the high leg is chopped with duty ``|d|`` while the low switch stays
on, so the period average is ``v_ab = d Vdc``; a negative duty swaps the commutation
table (reverse torque), which keeps the averaged law linear in the signed duty
``d`` in [-1, 1]::

    d Vdc = 2 R i + 2 Ls di/dt + 2 ke omega                 (V)
    Te    = ke (f_a i_a + f_b i_b) = 2 ke i                 (N m)
    J domega/dt = Te - B omega - T_L,   dtheta/dt = omega

Energy check: multiplying the circuit by ``i``, ``d Vdc i = 2 R i^2 + d/dt(Ls i^2) +
Te omega``: copper loss of two phases, the magnetic energy ``2 * (Ls i^2 / 2)`` of two
phases, and the electromechanical power.  The averaged model ignores the commutation
intervals, the floating phase and discontinuous conduction; the duty limit is the
controller's business, so the plant stays linear in ``d``.

**FOC, rotor frame** (:func:`foc_nlsys`).  Amplitude-invariant Clarke
``x_alpha + j x_beta = (2/3)(x_a + a x_b + a^2 x_c)``, ``a = exp(j 2 pi/3)``, so a
balanced set of peak ``X`` has ``|x_alpha + j x_beta| = X``, and Park
``x_d + j x_q = exp(-j theta_park) (x_alpha + j x_beta)``.  With ``i_a + i_b + i_c = 0``
the zero sequence vanishes and the phase equations ``v_x = R i_x + Ls di_x/dt + e_x``
(``v_x`` from the star point) become, with ``d/dt exp(-j theta_park) = -j p omega (...)``::

    vd = R id + Ls did/dt - p omega Ls iq                   (V)
    vq = R iq + Ls diq/dt + p omega Ls id + ke omega        (V)
    Te = (3/2) ke iq                                        (N m)

The back-EMF of a sinusoidal machine is a vector of length ``ke omega`` (per-phase
peak); the model puts it on the q axis, ``e_d + j e_q = j ke omega``, which defines the
Park angle: if phase a's back-EMF is ``ke omega cos(theta_e - delta)`` (peak at electrical
angle ``delta``), then ``theta_park = theta_e - delta - pi/2`` (for ``f_a = sin(theta_e)``,
``delta = pi/2`` and ``theta_park = theta_e - pi``).  The kernel's Park transform must use
the same angle, or ``ke omega`` leaks into the d axis.

Factors, checked by energy: amplitude invariance gives ``sum v_x i_x = (3/2)(vd id + vq
iq)`` and ``sum i_x^2 = (3/2)(id^2 + iq^2)``.  Multiplying the d and q equations by
``(3/2) id`` and ``(3/2) iq`` and adding, the cross-coupling terms ``-p omega Ls iq id +
p omega Ls id iq`` cancel (they move energy between the axes, none in or out), so::

    (3/2)(vd id + vq iq) = (3/2) R (id^2 + iq^2) + d/dt[(3/4) Ls (id^2 + iq^2)]
                           + (3/2) ke omega iq

with ``(3/4) Ls (id^2 + iq^2) = sum Ls i_x^2 / 2`` the magnetic energy of the three
phases and ``(3/2) ke omega iq = Te omega``: hence ``Te = (3/2) ke iq``.  In a DC-motor
picture the q axis is a motor with resistance ``R``, back-EMF constant ``ke`` and torque
constant ``(3/2) ke``; six-step is one with ``2 R``, ``2 ke`` and ``2 ke``.

The speed (hence d-q cross-coupling) enters the FOC model bilinearly: its linearisation
depends on the operating point, which :func:`operating_point` finds with
``control.find_eqpt``.

Sampled loops
-------------
The kernel samples the controllers at ``Ts = 1/f_pwm`` and applies a computed voltage
one sample later (one-sample computation delay, as on an MCU).  Everything here is
therefore analysed in discrete time: the continuous linearised plant is sampled with
a zero-order hold (``control.sample_system(..., 'zoh')``, exact for piecewise-constant
averaged voltages), a ``z^-1`` models the computation delay, and the PI is
:func:`discrete_pi`.  ZOH (``Ts/2`` on average) plus the computation delay cost an
equivalent dead time of ``1.5 Ts``, a phase lag of ``360 f 1.5 Ts`` degrees at ``f`` (Hz).
No continuous and discrete ``nlsys`` are ever interconnected (python-control refuses
that); the discrete loops are linear ``StateSpace``/``TransferFunction`` objects.

In FOC the speed PI's output (the q-current reference) feeds the current PIs in the
same interrupt, so the speed loop sees the one-sample delay once, inside the closed
current loop; in six-step the speed PI drives the duty and sees it directly.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import control as ct
import numpy as np
import scipy.optimize
import scipy.signal

from .params import DrivePars, MotorPars

__all__ = [
    "six_step_rhs",
    "six_step_output",
    "six_step_nlsys",
    "foc_rhs",
    "foc_output",
    "foc_nlsys",
    "foc_current_controlled_nlsys",
    "plant_params",
    "OpPoint",
    "operating_point",
    "linearise",
    "siso_tf",
    "plant_tfs",
    "TimeConstants",
    "time_constants",
    "discrete_pi",
    "delay",
    "discrete_loop",
    "closed_loop_bandwidth",
    "loop_margins",
    "CurrentPI",
    "design_current_pi",
    "current_loop",
    "SpeedPI",
    "design_speed_pi",
    "speed_plant",
    "speed_loop",
    "default_filter_tc",
    "PositionLoop",
    "position_loop",
    "PositionBounds",
    "position_pid_bounds",
]

SCHEMES = ("six-step", "foc")
PI_METHODS = ("backward", "forward", "tustin")


# ======================================================================================
# Plants: each written once as f(t, x, u, params) / g(t, x, u, params)
# ======================================================================================
def plant_params(motor: MotorPars, drive: DrivePars | None = None) -> dict:
    """The ``params`` dict the right-hand sides read (SI units).

    Parameters
    ----------
    motor : MotorPars
        Motor parameters (SI).
    drive : DrivePars, optional
        Drive parameters; ``Vdc`` (V) is added when given.

    Returns
    -------
    dict
        ``R`` (ohm), ``Ls`` (H), ``ke`` (V s/rad), ``J`` (kg m^2), ``B`` (N m s/rad),
        ``p`` (-) and, with a drive, ``Vdc`` (V).
    """
    pars = {
        "R": float(motor.R),
        "Ls": float(motor.Ls),
        "ke": float(motor.ke),
        "J": float(motor.J),
        "B": float(motor.B),
        "p": int(motor.p),
    }
    if drive is not None:
        pars["Vdc"] = float(drive.Vdc)
    return pars


def _mechanics(Te, omega, T_L, params):
    """Rotor: ``J domega/dt = Te - B omega - T_L`` (rad/s^2); the one place it is written."""
    return (Te - params["B"] * omega - T_L) / params["J"]


def six_step_rhs(t, x, u, params):
    """Right-hand side of the duty-averaged six-step motor (python-control signature).

    ``2 Ls di/dt = d Vdc - 2 R i - 2 ke omega``, ``J domega/dt = 2 ke i - B omega - T_L``,
    ``dtheta/dt = omega`` (see the module docstring for the derivation).

    Parameters
    ----------
    t : float
        Time (s); unused, the plant is time invariant.
    x : array_like
        State ``[i, omega, theta]``: DC-equivalent (two-phase) current (A), mechanical
        speed (rad/s), mechanical angle (rad).
    u : array_like
        Input ``[d, T_L]``: signed duty cycle (-, in [-1, 1] when the controller limits
        it) and load torque (N m).
    params : dict
        ``R`` (ohm), ``Ls`` (H), ``ke`` (V s/rad), ``J`` (kg m^2), ``B`` (N m s/rad),
        ``Vdc`` (V), as :func:`plant_params` makes them.

    Returns
    -------
    numpy.ndarray
        ``[di/dt (A/s), domega/dt (rad/s^2), dtheta/dt (rad/s)]``.
    """
    i, omega, _theta = x[0], x[1], x[2]
    d, T_L = u[0], u[1]
    R, Ls, ke = params["R"], params["Ls"], params["ke"]
    di = (d * params["Vdc"] - 2.0 * R * i - 2.0 * ke * omega) / (2.0 * Ls)
    domega = _mechanics(2.0 * ke * i, omega, T_L, params)
    return np.array([di, domega, omega])


def six_step_output(t, x, u, params):
    """Outputs of the six-step model: ``[i (A), omega (rad/s), theta (rad), Te (N m)]``.

    Parameters
    ----------
    t : float
        Time (s); unused.
    x : array_like
        State ``[i, omega, theta]`` (A, rad/s, rad).
    u : array_like
        Input ``[d, T_L]`` (-, N m); unused.
    params : dict
        Needs ``ke`` (V s/rad); ``Te = 2 ke i``.

    Returns
    -------
    numpy.ndarray
        ``[i, omega, theta, Te]`` (A, rad/s, rad, N m).
    """
    return np.array([x[0], x[1], x[2], 2.0 * params["ke"] * x[0]])


def six_step_nlsys(motor: MotorPars | None = None, drive: DrivePars | None = None):
    """The duty-averaged six-step motor as a continuous ``control.nlsys``.

    Parameters
    ----------
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`).
    drive : DrivePars, optional
        Drive (default :class:`~bldc_course.params.DrivePars`); only ``Vdc`` (V) enters.

    Returns
    -------
    control.NonlinearIOSystem
        Named ``"six_step"``; states ``i`` (A), ``omega`` (rad/s), ``theta`` (rad);
        inputs ``d`` (-), ``T_L`` (N m); outputs ``i``, ``omega``, ``theta``, ``Te`` (N m).
        The model is linear (in ``d`` too): no duty saturation, that is the controller's.
    """
    motor = MotorPars() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    return ct.nlsys(
        six_step_rhs,
        six_step_output,
        name="six_step",
        states=["i", "omega", "theta"],
        inputs=["d", "T_L"],
        outputs=["i", "omega", "theta", "Te"],
        params=plant_params(motor, drive),
    )


def foc_rhs(t, x, u, params):
    """Right-hand side of the surface PMSM in the rotor (d-q) frame, amplitude invariant.

    ``Ls did/dt = vd - R id + p omega Ls iq``,
    ``Ls diq/dt = vq - R iq - p omega Ls id - ke omega``,
    ``J domega/dt = (3/2) ke iq - B omega - T_L``, ``dtheta/dt = omega``.

    Parameters
    ----------
    t : float
        Time (s); unused.
    x : array_like
        State ``[id, iq, omega, theta]``: d and q currents (A, amplitude invariant, i.e.
        phase peak), mechanical speed (rad/s) and angle (rad).
    u : array_like
        Input ``[vd, vq, T_L]``: d and q voltages (V, phase peak) and load torque (N m).
    params : dict
        ``R`` (ohm), ``Ls`` (H), ``ke`` (V s/rad), ``J`` (kg m^2), ``B`` (N m s/rad),
        ``p`` (pole pairs, -).

    Returns
    -------
    numpy.ndarray
        ``[did/dt (A/s), diq/dt (A/s), domega/dt (rad/s^2), dtheta/dt (rad/s)]``.
    """
    i_d, i_q, omega = x[0], x[1], x[2]
    vd, vq, T_L = u[0], u[1], u[2]
    R, Ls, ke = params["R"], params["Ls"], params["ke"]
    w_e = params["p"] * omega  # electrical speed (rad/s)
    did = (vd - R * i_d + w_e * Ls * i_q) / Ls
    diq = (vq - R * i_q - w_e * Ls * i_d - ke * omega) / Ls
    domega = _mechanics(1.5 * ke * i_q, omega, T_L, params)
    return np.array([did, diq, domega, omega])


def foc_output(t, x, u, params):
    """Outputs of the d-q model: ``[id, iq (A), omega (rad/s), theta (rad), Te (N m)]``.

    Parameters
    ----------
    t : float
        Time (s); unused.
    x : array_like
        State ``[id, iq, omega, theta]`` (A, A, rad/s, rad).
    u : array_like
        Input ``[vd, vq, T_L]`` (V, V, N m); unused.
    params : dict
        Needs ``ke`` (V s/rad); ``Te = (3/2) ke iq``.

    Returns
    -------
    numpy.ndarray
        ``[id, iq, omega, theta, Te]`` (A, A, rad/s, rad, N m).
    """
    return np.array([x[0], x[1], x[2], x[3], 1.5 * params["ke"] * x[1]])


def foc_nlsys(motor: MotorPars | None = None, drive: DrivePars | None = None):
    """The surface PMSM in the rotor frame as a continuous ``control.nlsys``.

    Parameters
    ----------
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`); ``ke`` is read as the
        per-phase peak back-EMF constant of a sinusoidal machine (V s/rad).
    drive : DrivePars, optional
        Drive; ``Vdc`` (V) is stored in the parameters for reference only, the inputs
        are the d-q voltages (the modulator's linear range is ``|v| <= Vdc/sqrt(3)``
        for SVPWM).

    Returns
    -------
    control.NonlinearIOSystem
        Named ``"foc"``; states ``id``, ``iq`` (A), ``omega`` (rad/s), ``theta`` (rad);
        inputs ``vd``, ``vq`` (V), ``T_L`` (N m); outputs ``id``, ``iq``, ``omega``,
        ``theta``, ``Te`` (N m).
    """
    motor = MotorPars() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    return ct.nlsys(
        foc_rhs,
        foc_output,
        name="foc",
        states=["id", "iq", "omega", "theta"],
        inputs=["vd", "vq", "T_L"],
        outputs=["id", "iq", "omega", "theta", "Te"],
        params=plant_params(motor, drive),
    )


def _cc_ideal_rhs(t, x, u, params):
    """Ideal current loop: ``iq = iq_ref``; states ``[omega, theta]``."""
    omega = x[0]
    domega = _mechanics(1.5 * params["ke"] * u[0], omega, u[1], params)
    return np.array([domega, omega])


def _cc_ideal_out(t, x, u, params):
    """Outputs ``[iq, omega, theta, Te]`` of the ideal current-controlled model."""
    return np.array([u[0], x[0], x[1], 1.5 * params["ke"] * u[0]])


def _cc_first_order_rhs(t, x, u, params):
    """First-order current loop ``diq/dt = w_c (iq_ref - iq)``; states ``[iq, omega, theta]``."""
    i_q, omega = x[0], x[1]
    diq = params["w_c"] * (u[0] - i_q)
    domega = _mechanics(1.5 * params["ke"] * i_q, omega, u[1], params)
    return np.array([diq, domega, omega])


def _cc_first_order_out(t, x, u, params):
    """Outputs ``[iq, omega, theta, Te]`` of the first-order current-controlled model."""
    return np.array([x[0], x[1], x[2], 1.5 * params["ke"] * x[0]])


def foc_current_controlled_nlsys(
    motor: MotorPars | None = None,
    drive: DrivePars | None = None,
    current_bandwidth_hz: float | None = None,
):
    """FOC seen by the speed loop: the q current is the input (``id = 0``).

    Parameters
    ----------
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`).
    drive : DrivePars, optional
        Drive (default :class:`~bldc_course.params.DrivePars`), kept in the parameters.
    current_bandwidth_hz : float, optional
        ``None`` (default): ideal current loop, ``iq = iq_ref``.  A value ``f_c`` (Hz,
        > 0): first-order current loop ``diq/dt = 2 pi f_c (iq_ref - iq)``, what the IMC
        current PI of :func:`design_current_pi` gives when the delay is neglected.

    Returns
    -------
    control.NonlinearIOSystem
        Named ``"foc_cc"``; inputs ``iq_ref`` (A), ``T_L`` (N m); states ``omega``
        (rad/s), ``theta`` (rad), preceded by ``iq`` (A) for the first-order loop;
        outputs ``iq``, ``omega``, ``theta``, ``Te`` (N m).
    """
    motor = MotorPars() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    pars = plant_params(motor, drive)
    common = dict(inputs=["iq_ref", "T_L"], outputs=["iq", "omega", "theta", "Te"])
    if current_bandwidth_hz is None:
        return ct.nlsys(
            _cc_ideal_rhs,
            _cc_ideal_out,
            name="foc_cc",
            states=["omega", "theta"],
            params=pars,
            **common,
        )
    _check_positive("current_bandwidth_hz", current_bandwidth_hz, "Hz")
    pars["w_c"] = 2.0 * math.pi * float(current_bandwidth_hz)
    return ct.nlsys(
        _cc_first_order_rhs,
        _cc_first_order_out,
        name="foc_cc",
        states=["iq", "omega", "theta"],
        params=pars,
        **common,
    )


# ======================================================================================
# Operating points and linearisation
# ======================================================================================
@dataclass(frozen=True)
class OpPoint:
    """A steady operating point of a plant (a relative equilibrium: theta keeps turning).

    Iterating gives ``(xe, ue)`` so that ``xe, ue = operating_point(...)`` works.

    Parameters
    ----------
    xe : numpy.ndarray
        State (SI units of the plant's states; ``theta`` (rad) is the pinned value).
    ue : numpy.ndarray
        Input (SI units of the plant's inputs).
    ye : numpy.ndarray
        Output (SI units of the plant's outputs).
    states : tuple of str
        State names, in order.
    inputs : tuple of str
        Input names, in order.
    outputs : tuple of str
        Output names, in order.
    """

    xe: np.ndarray
    ue: np.ndarray
    ye: np.ndarray
    states: tuple
    inputs: tuple
    outputs: tuple

    def __iter__(self):
        return iter((self.xe, self.ue))

    def x(self, name: str) -> float:
        """State ``name`` at the operating point (SI)."""
        return float(self.xe[self.states.index(name)])

    def u(self, name: str) -> float:
        """Input ``name`` at the operating point (SI)."""
        return float(self.ue[self.inputs.index(name)])

    def y(self, name: str) -> float:
        """Output ``name`` at the operating point (SI)."""
        return float(self.ye[self.outputs.index(name)])


def operating_point(
    sys,
    omega: float | None = None,
    *,
    u: dict | None = None,
    T_L: float = 0.0,
    theta: float = 0.0,
    id0: float = 0.0,
) -> OpPoint:
    """Steady operating point at a given speed, or for given inputs (``control.find_eqpt``).

    ``theta`` is a pure integrator, ``dtheta/dt = omega``: at a non-zero speed there is
    no equilibrium in the strict sense.  Nothing else depends on ``theta`` (the averaged
    six-step and the d-q models are rotation invariant), so the operating point is a
    relative equilibrium: every state except ``theta`` is constant.  This is handed to
    ``find_eqpt`` by leaving ``dtheta/dt`` out of the equations (``deriv_indices``) and
    pinning ``theta`` through its output (``output_indices``); the number of unknowns
    then equals the number of equations.  The linearisation about the point does not
    depend on the pinned value.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        One of :func:`six_step_nlsys`, :func:`foc_nlsys`,
        :func:`foc_current_controlled_nlsys`: states include ``theta``, outputs include
        ``omega`` and ``theta``, and one input is ``T_L``.
    omega : float, optional
        Required mechanical speed (rad/s).  The control inputs (duty, voltages or
        current reference) are solved for; for FOC ``id`` is held at ``id0``.
    u : dict, optional
        Instead of ``omega``: the control inputs by name, e.g. ``{"d": 1.0}`` (-) or
        ``{"vd": ..., "vq": ...}`` (V); the speed and currents are solved for.
    T_L : float
        Load torque (N m), default 0.
    theta : float
        Pinned mechanical angle (rad), default 0.
    id0 : float
        d-axis current (A) of an FOC point found by speed, default 0 (no field weakening).

    Returns
    -------
    OpPoint
        ``xe``, ``ue``, ``ye`` with their names.

    Raises
    ------
    ValueError
        If both or neither of ``omega`` and ``u`` are given, or ``u`` names an unknown
        input or misses one.
    RuntimeError
        If the root finder does not converge.
    """
    states = list(sys.state_labels)
    inputs = list(sys.input_labels)
    outputs = list(sys.output_labels)
    for need, where in (("theta", states), ("omega", outputs), ("theta", outputs)):
        if need not in where:
            raise ValueError(f"sys = {sys.name!r}: has no {need!r} among {where}")
    if "T_L" not in inputs:
        raise ValueError(f"sys = {sys.name!r}: has no input 'T_L' among {inputs}")
    if (omega is None) == (u is None):
        raise ValueError(
            f"omega = {omega!r}, u = {u!r}: give exactly one (a speed in rad/s, or the "
            "control inputs as a dict)"
        )
    controls = [n for n in inputs if n != "T_L"]
    x0 = np.zeros(len(states))
    u0 = np.zeros(len(inputs))
    y0 = np.zeros(len(outputs))
    u0[inputs.index("T_L")] = float(T_L)
    x0[states.index("theta")] = float(theta)
    y0[outputs.index("theta")] = float(theta)
    iy = [outputs.index("theta")]
    if omega is not None:
        _check_finite("omega", omega, "rad/s")
        iu = [inputs.index("T_L")]
        iy.append(outputs.index("omega"))
        y0[outputs.index("omega")] = float(omega)
        x0[states.index("omega")] = float(omega)
        if "id" in states:
            iy.append(outputs.index("id"))
            y0[outputs.index("id")] = float(id0)
            x0[states.index("id")] = float(id0)
    else:
        unknown = sorted(set(u) - set(controls))
        missing = sorted(set(controls) - set(u))
        if unknown or missing:
            raise ValueError(
                f"u = {u!r}: must give exactly the control inputs {controls} "
                f"(unknown {unknown}, missing {missing})"
            )
        for name, value in u.items():
            u0[inputs.index(name)] = float(value)
        iu = list(range(len(inputs)))
    idx = [k for k, n in enumerate(states) if n != "theta"]
    op = ct.find_eqpt(
        sys,
        x0,
        u0,
        y0,
        input_indices=iu,
        output_indices=sorted(iy),
        deriv_indices=idx,
        return_outputs=True,
        return_result=True,
    )
    res = op.result
    xe, ue = np.asarray(op.states, float), np.asarray(op.inputs, float)
    resid = np.asarray(sys.dynamics(0.0, xe, ue))[idx]
    if not res.success or not np.all(np.isfinite(xe)) or np.max(np.abs(resid)) > 1e-6:
        raise RuntimeError(f"find_eqpt did not converge for {sys.name!r}: {res.message}")
    ye = np.asarray(sys.output(0.0, xe, ue), float)
    return OpPoint(xe, ue, ye, tuple(states), tuple(inputs), tuple(outputs))


def linearise(sys, xe, ue=None):
    """Jacobian linearisation about an operating point, signal names kept.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        Continuous plant (SI units).
    xe : OpPoint or array_like
        Operating point, or its state (SI).
    ue : array_like, optional
        Input at the operating point (SI); taken from ``xe`` when that is an
        :class:`OpPoint`.

    Returns
    -------
    control.StateSpace
        ``sys.linearize(xe, ue, copy_names=True)``: same state, input and output names
        and units as ``sys``, deviations from the operating point.
    """
    if isinstance(xe, OpPoint):
        xe, ue = xe.xe, xe.ue
    if ue is None:
        raise ValueError("ue = None: give the input at the operating point (or an OpPoint)")
    return sys.linearize(np.asarray(xe, float), np.asarray(ue, float), copy_names=True)


def siso_tf(lin, inp: str, out: str, tol: float = 1e-8):
    """Minimal transfer function of one input-output pair of a linear model.

    Modes that do not connect ``inp`` to ``out`` (e.g. the ``theta`` integrator for a
    speed output) cancel and are removed.

    Parameters
    ----------
    lin : control.StateSpace
        Linear model with named signals.
    inp : str
        Input name.
    out : str
        Output name.
    tol : float
        Relative tolerance of the pole-zero cancellation (-).

    Returns
    -------
    control.TransferFunction
        From ``inp`` to ``out`` (units: output unit per input unit), named
        ``"inp->out"``.
    """
    for name, labels in ((inp, lin.input_labels), (out, lin.output_labels)):
        if name not in labels:
            raise ValueError(f"{name!r}: not a signal of {lin.name!r}; allowed are {labels}")
    sub = lin[lin.output_labels.index(out), lin.input_labels.index(inp)]
    G = _clean_tf(_ss2tf(sub), tol)
    return ct.tf(G.num[0][0], G.den[0][0], G.dt, inputs=inp, outputs=out, name=f"{inp}->{out}")


def _clean_tf(G, tol=1e-8):
    """Cancel pole-zero pairs and drop round-off numerator terms of a continuous SISO TF.

    ``ss2tf`` leaves leading numerator coefficients of round-off size (a "zero" at
    1e20 rad/s); a leading coefficient is dropped when its term is below ``1e-9`` of
    the numerator at ``1e3`` times the largest pole magnitude.
    """
    den = np.atleast_1d(np.asarray(G.den[0][0], float))
    scale = max(1.0, float(np.max(np.abs(np.concatenate([np.roots(den), [0.0]])))))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.signal.BadCoefficients)
        G = G.minreal(tol * scale)
    num = np.atleast_1d(np.asarray(G.num[0][0], float))
    den = np.atleast_1d(np.asarray(G.den[0][0], float))
    W = 1e3 * max(1.0, float(np.max(np.abs(np.concatenate([np.roots(den), [0.0]])))))
    while num.size > 1:
        n = num.size - 1
        terms = np.abs(num) * W ** np.arange(n, -1, -1, dtype=float)
        if terms[0] < 1e-9 * np.max(terms[1:]):
            num = num[1:]
        else:
            break
    return ct.tf(num / den[0], den / den[0], G.dt)


def plant_tfs(
    motor: MotorPars | None = None,
    drive: DrivePars | None = None,
    scheme: str = "six-step",
    omega0: float = 0.0,
) -> dict:
    """The plant transfer functions a speed or current loop is designed on.

    Linearised with :func:`linearise` about :func:`operating_point` at ``omega0``.

    Parameters
    ----------
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`).
    drive : DrivePars, optional
        Drive (default :class:`~bldc_course.params.DrivePars`).
    scheme : str
        ``"six-step"`` or ``"foc"``.
    omega0 : float
        Operating speed (rad/s), default 0.  The six-step model is linear, so it does
        not matter there; in FOC it sets the d-q cross-coupling ``p omega0 Ls``.

    Returns
    -------
    dict of control.TransferFunction
        six-step: ``"d->omega"`` (rad/s per unit duty), ``"d->i"`` (A), ``"T_L->omega"``
        (rad/s per N m), ``"omega->theta"`` (rad per rad/s, i.e. ``1/s``).
        FOC: ``"vq->iq"`` (A/V), ``"vq->omega"`` (rad/s per V), ``"vd->id"`` (A/V),
        ``"iq->omega"`` (rad/s per A, ideal current loop), ``"omega->theta"``.
        ``omega->theta`` is computed as the ratio of the ``theta`` and ``omega``
        responses and reduces to ``1/s``.
    """
    motor = MotorPars() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    _check_scheme(scheme)
    if scheme == "six-step":
        sys = six_step_nlsys(motor, drive)
        lin = linearise(sys, operating_point(sys, omega0))
        tfs = {
            "d->omega": siso_tf(lin, "d", "omega"),
            "d->i": siso_tf(lin, "d", "i"),
            "T_L->omega": siso_tf(lin, "T_L", "omega"),
        }
        ref = ("d", tfs["d->omega"])
    else:
        sys = foc_nlsys(motor, drive)
        lin = linearise(sys, operating_point(sys, omega0))
        tfs = {
            "vq->iq": siso_tf(lin, "vq", "iq"),
            "vq->omega": siso_tf(lin, "vq", "omega"),
            "vd->id": siso_tf(lin, "vd", "id"),
        }
        cc = foc_current_controlled_nlsys(motor, drive)
        cc_lin = linearise(cc, operating_point(cc, omega0))
        tfs["iq->omega"] = siso_tf(cc_lin, "iq_ref", "omega")
        ref = ("vq", tfs["vq->omega"])
    G_theta = siso_tf(lin, ref[0], "theta")
    ratio = _clean_tf(G_theta / ref[1], 1e-6)
    tfs["omega->theta"] = ct.tf(
        ratio.num[0][0], ratio.den[0][0], inputs="omega", outputs="theta", name="omega->theta"
    )
    return tfs


@dataclass(frozen=True)
class TimeConstants:
    """Time constants of the drive (s) and the characteristic polynomials they give.

    Parameters
    ----------
    tau_e : float
        Electrical time constant ``Ls/R`` (s), the same for six-step (``2Ls/2R``) and
        for each d-q axis.
    tau_em : float
        Six-step electromechanical time constant ``J (2R)/(2 ke)^2`` (s): the speed time
        constant the motor would have with ``Ls -> 0`` and ``B = 0``.
    tau_em_foc : float
        FOC analogue ``J R/(ke (3/2) ke)`` (s): q-axis resistance ``R``, back-EMF
        constant ``ke``, torque constant ``(3/2) ke``; ``4/3`` of the six-step value.
    tau_m : float
        Mechanical time constant ``J/B`` (s), ``inf`` without friction.
    Ts : float
        Control sample time ``1/f_pwm`` (s), for comparison.
    """

    tau_e: float
    tau_em: float
    tau_em_foc: float
    tau_m: float
    Ts: float

    def char_poly(self, scheme: str = "six-step") -> np.ndarray:
        """Characteristic polynomial of the voltage-to-speed dynamics, from the constants.

        A DC-equivalent motor with resistance ``R'``, inductance ``L'``, back-EMF
        constant ``k_v`` and torque constant ``k_t`` (six-step: ``2R, 2Ls, 2ke, 2ke``;
        FOC q axis: ``R, Ls, ke, 1.5 ke``) has the voltage-to-speed characteristic
        polynomial ``L' J s^2 + (R' J + L' B) s + R' B + k_t k_v``.  Divided by
        ``k_t k_v``, with ``tau_e = L'/R'``, ``tau_em = J R'/(k_t k_v)`` and
        ``b = B/J = 1/tau_m`` (1/s)::

            tau_e tau_em s^2 + tau_em (1 + tau_e b) s + (1 + tau_em b)

        i.e. ``(tau_e s + 1)(tau_m s + 1) + tau_m/tau_em`` scaled by ``tau_em/tau_m``.

        Parameters
        ----------
        scheme : str
            ``"six-step"`` (uses ``tau_em``) or ``"foc"`` (uses ``tau_em_foc``; the
            q axis at standstill, where the d axis decouples).

        Returns
        -------
        numpy.ndarray
            Coefficients, highest power first (s^2, s, 1; units s^2, s, -).
        """
        _check_scheme(scheme)
        tem = self.tau_em if scheme == "six-step" else self.tau_em_foc
        b = 1.0 / self.tau_m
        return np.array([self.tau_e * tem, tem * (1.0 + self.tau_e * b), 1.0 + tem * b])

    def poles(self, scheme: str = "six-step") -> np.ndarray:
        """Roots of :meth:`char_poly` (1/s).

        Parameters
        ----------
        scheme : str
            ``"six-step"`` or ``"foc"``.

        Returns
        -------
        numpy.ndarray
            The two poles (1/s): complex where ``tau_em < 4 tau_e`` (six-step on the
            default motor), real otherwise (FOC on it: -4369 and -1719 1/s).
        """
        return np.roots(self.char_poly(scheme))


def time_constants(motor: MotorPars | None = None, drive: DrivePars | None = None):
    """Electrical and electromechanical time constants of both schemes.

    For the default motor: ``tau_e = Ls/R = 164 us``, six-step ``tau_em = J 2R/(2ke)^2 =
    0.61 ms``, FOC ``tau_em_foc = J R/(1.5 ke^2) = 0.81 ms``, ``tau_m = J/B = 0.87 s``,
    ``Ts = 50 us``.  Since ``tau_em < 4 tau_e`` the voltage-to-speed poles are a lightly
    complex pair (damping ``0.5 sqrt(tau_em/tau_e)`` = 0.96 for six-step), not the
    "two real time constants" of the textbook approximation.

    Parameters
    ----------
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`).
    drive : DrivePars, optional
        Drive (default :class:`~bldc_course.params.DrivePars`); gives ``Ts`` (s).

    Returns
    -------
    TimeConstants
        All in seconds.
    """
    motor = MotorPars() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    R, Ls, ke, J, B = motor.R, motor.Ls, motor.ke, motor.J, motor.B
    return TimeConstants(
        tau_e=Ls / R,
        tau_em=J * 2.0 * R / (2.0 * ke) ** 2,
        tau_em_foc=J * R / (1.5 * ke * ke),
        tau_m=J / B if B > 0 else math.inf,
        Ts=1.0 / drive.f_pwm,
    )


# ======================================================================================
# Discrete-time building blocks
# ======================================================================================
def discrete_pi(kp: float, ki: float, Ts: float, method: str = "backward", name=None):
    """A sampled PI controller as a discrete transfer function.

    The law (error ``e`` in, ``u`` out, integrator state ``x``)::

        backward:  x[k] = x[k-1] + ki Ts e[k],   u[k] = kp e[k] + x[k]
                   C(z) = kp + ki Ts z/(z - 1)
        forward:   x[k] = x[k-1] + ki Ts e[k-1]  C(z) = kp + ki Ts/(z - 1)
        tustin:    trapezoidal integral          C(z) = kp + ki Ts/2 (z + 1)/(z - 1)

    ``backward`` is the default: it is what a clamping anti-windup PI computes per
    sample (the new error enters the integral before the output is formed).  The kernel
    should use the same form for the margins here to hold.

    Parameters
    ----------
    kp : float
        Proportional gain (output unit per error unit).
    ki : float
        Integral gain (output unit per error unit per second).
    Ts : float
        Sample time (s), > 0.
    method : str
        ``"backward"``, ``"forward"`` or ``"tustin"``.
    name : str, optional
        System name.

    Returns
    -------
    control.TransferFunction
        Discrete (``dt = Ts``), input ``e``, output ``u``.
    """
    _check_positive("Ts", Ts, "s")
    kp, ki = float(kp), float(ki)
    if method == "backward":
        num = [kp + ki * Ts, -kp]
    elif method == "forward":
        num = [kp, ki * Ts - kp]
    elif method == "tustin":
        num = [kp + ki * Ts / 2, ki * Ts / 2 - kp]
    else:
        raise ValueError(f"method = {method!r}: allowed are {', '.join(PI_METHODS)}")
    kw = {} if name is None else {"name": name}
    if ki == 0.0:  # no integrator: a pole-zero pair at z = 1 would stay in state space
        return ct.tf([kp], [1.0], Ts, inputs="e", outputs="u", **kw)
    return ct.tf(num, [1.0, -1.0], Ts, inputs="e", outputs="u", **kw)


def delay(Ts: float, samples: int = 1, inp: str = "u", out: str = "y"):
    """A delay of whole samples, ``z^-samples``, as a discrete state-space system.

    Parameters
    ----------
    Ts : float
        Sample time (s), > 0.
    samples : int
        Number of samples of delay (-), >= 0.
    inp : str
        Input name.
    out : str
        Output name.

    Returns
    -------
    control.StateSpace
        Discrete, ``samples`` states (a shift register), unit gain.
    """
    _check_positive("Ts", Ts, "s")
    n = _check_samples(samples)
    if n == 0:
        return ct.ss([], [], [], [[1.0]], Ts, inputs=inp, outputs=out)
    A = np.eye(n, k=-1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, n))
    C[0, -1] = 1.0
    return ct.ss(A, B, C, [[0.0]], Ts, inputs=inp, outputs=out)


def _check_samples(samples, name="samples"):
    """A whole, non-negative number of samples, or ValueError."""
    if (
        isinstance(samples, bool)
        or not isinstance(samples, (int, np.integer, float))
        or samples != int(samples)
        or samples < 0
    ):
        raise ValueError(f"{name} = {samples!r}: allowed is a whole number >= 0 (samples)")
    return int(samples)


#: Frequency grids stop this close below Nyquist (python-control warns above it).
_NYQ = 1.0 - 1e-9


def _ss2tf(sys):
    """``control.ss2tf`` without scipy's round-off warnings, round-off leading terms dropped.

    A discrete numerator's leading coefficient below ``1e-12`` of its largest is the
    round-off of a term that is exactly zero (a delay removes the direct feedthrough)
    and is removed; continuous ones are cleaned by :func:`_clean_tf`.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.signal.BadCoefficients)
        G = ct.ss2tf(sys)
    num = np.atleast_1d(np.asarray(G.num[0][0], float))
    den = np.atleast_1d(np.asarray(G.den[0][0], float))
    if G.isdtime(strict=True):
        while num.size > 1 and abs(num[0]) < 1e-12 * np.max(np.abs(num)):
            num = num[1:]
    return ct.tf(num, den, G.dt, inputs=sys.input_labels, outputs=sys.output_labels)


def _tf2ss(G):
    """``control.tf2ss`` without scipy's round-off warnings."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.signal.BadCoefficients)
        return ct.tf2ss(G)


def _sampled(plant, Ts):
    """ZOH-sample a continuous LTI plant, or check a discrete one's sample time."""
    if plant.isdtime(strict=True):
        if not math.isclose(plant.dt, Ts, rel_tol=1e-12):
            raise ValueError(f"plant.dt = {plant.dt!r} s: must equal Ts = {Ts!r} s")
        return plant
    return ct.sample_system(plant, Ts, "zoh")


def discrete_loop(
    plant,
    kp: float,
    ki: float,
    Ts: float,
    delay_samples: int = 1,
    pi_method: str = "backward",
):
    """Loop transfer function of a sampled PI, the computation delay and a ZOH plant.

    ``L(z) = C(z) z^-delay_samples G_zoh(z)`` with ``G_zoh = control.sample_system(G, Ts,
    'zoh')``: the controller reads the error at sample k and its output is applied from
    sample k + 1 on, held constant over the period.

    Parameters
    ----------
    plant : control.LTI
        SISO plant, continuous (sampled here) or already discrete with ``dt = Ts``.
    kp : float
        Proportional gain (plant-input unit per error unit).
    ki : float
        Integral gain (plant-input unit per error unit per second).
    Ts : float
        Sample time (s).
    delay_samples : int
        Computation delay (samples), default 1; 0 ignores it.
    pi_method : str
        PI discretisation, see :func:`discrete_pi`.

    Returns
    -------
    control.TransferFunction
        ``L(z)`` (-), discrete with ``dt = Ts``.
    """
    n = _check_samples(delay_samples)
    Gd = _sampled(plant, Ts)
    if not isinstance(Gd, ct.TransferFunction):
        Gd = _ss2tf(Gd)
    C = discrete_pi(kp, ki, Ts, pi_method)
    L = C * ct.tf([1.0], [1.0] + [0.0] * n, Ts) * Gd
    return ct.tf(L.num[0][0], L.den[0][0], Ts, name="L")


def closed_loop_bandwidth(T, dbdrop: float = -3.0) -> float:
    """First frequency (Hz) where ``|T|`` falls ``dbdrop`` dB below its DC gain.

    Continuous systems go to ``control.bandwidth``.  For discrete systems
    ``control.bandwidth`` of python-control 0.10.2 evaluates ``T(j w)`` instead of
    ``T(exp(j w Ts))`` in its root search (fixed upstream in python-control PR #1212),
    so the bracket and the root are found here on the unit circle, up to Nyquist.

    Parameters
    ----------
    T : control.LTI
        SISO system, typically a closed loop.
    dbdrop : float
        Drop (dB), negative; default -3.

    Returns
    -------
    float
        Bandwidth (Hz); ``inf`` if the gain never drops that far below Nyquist, ``nan``
        for an infinite DC gain.
    """
    if not (np.isscalar(dbdrop) and dbdrop < 0):
        raise ValueError(f"dbdrop = {dbdrop!r}: allowed is a negative number (dB)")
    if not T.isdtime(strict=True):
        return float(ct.bandwidth(T, dbdrop)) / (2.0 * math.pi)
    Ts = T.dt
    dc = abs(complex(np.squeeze(T.dcgain())))
    if not math.isfinite(dc):
        return math.nan
    level = dc * 10.0 ** (dbdrop / 20.0)
    w_ny = _NYQ * math.pi / Ts
    w = np.logspace(math.log10(w_ny) - 7, math.log10(w_ny), 3000)
    mag = np.abs(_freqresp(T, w))
    below = np.nonzero(mag < level)[0]
    if below.size == 0:
        return math.inf
    k = below[0]
    if k == 0:
        return 0.0
    root = scipy.optimize.brentq(
        lambda x: abs(_freqresp(T, np.array([x]))[0]) - level, w[k - 1], w[k], xtol=1e-9
    )
    return root / (2.0 * math.pi)


def _freqresp(sys, w):
    """Complex frequency response of a SISO system at angular frequencies ``w`` (rad/s)."""
    resp = sys.frequency_response(np.atleast_1d(w))
    return np.atleast_1d(np.squeeze(resp.complex))


def loop_margins(L) -> dict:
    """Stability margins of a loop transfer function, named and with units.

    Wraps ``control.stability_margins`` (gm, pm, sm, wpc, wgc, wms) for the loop broken
    at the measurement, negative feedback assumed.

    Parameters
    ----------
    L : control.LTI
        SISO loop transfer function, continuous or discrete.

    Returns
    -------
    dict
        ``gain_margin`` (-, ratio; ``inf`` if the phase never crosses -180 deg),
        ``gain_margin_db`` (dB), ``phase_margin_deg`` (deg), ``stability_margin``
        (-, the least distance of the Nyquist curve to -1), ``max_sensitivity``
        (-, ``1/stability_margin``), ``phase_crossover_hz``, ``gain_crossover_hz``,
        ``stability_margin_hz`` (Hz; ``nan`` where undefined).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, sm, wpc, wgc, wms = ct.stability_margins(L)

    def hz(w):
        w = float(w)
        return w / (2.0 * math.pi) if math.isfinite(w) else math.nan

    gm = float(gm)
    sm = float(sm)
    return {
        "gain_margin": gm,
        "gain_margin_db": 20.0 * math.log10(gm) if gm > 0 and math.isfinite(gm) else math.inf,
        "phase_margin_deg": float(pm),
        "stability_margin": sm,
        "max_sensitivity": 1.0 / sm if sm > 0 else math.inf,
        "phase_crossover_hz": hz(wpc),
        "gain_crossover_hz": hz(wgc),
        "stability_margin_hz": hz(wms),
    }


def _max_abs_pole(sys) -> float:
    """Largest pole magnitude of a discrete system (-)."""
    p = ct.poles(sys)
    return float(np.max(np.abs(p))) if p.size else 0.0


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
    _check_real_range(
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
def _check_scheme(scheme):
    if scheme not in SCHEMES:
        raise ValueError(f"scheme = {scheme!r}: allowed are {', '.join(SCHEMES)}")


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
    _check_scheme(scheme)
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
        C = _tf2ss(discrete_pi(current_pi.kp, current_pi.ki, Ts, pi_method))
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
    G = _ss2tf(sys[sys.output_labels.index(out), sys.input_labels.index(inp)])
    return ct.tf(G.num[0][0], G.den[0][0], sys.dt, inputs=inp, outputs=out)


def _omega_tf(P):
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
    Pz = _freqresp(P, w)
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
    _check_scheme(scheme)
    _check_real_range("phase_margin_deg", phase_margin_deg, 20.0, 85.0, "deg")
    if pi_method not in PI_METHODS:
        raise ValueError(f"pi_method = {pi_method!r}: allowed are {', '.join(PI_METHODS)}")
    Ts = drive.T_pwm
    if scheme == "foc":
        current_pi = design_current_pi(motor, drive) if current_pi is None else current_pi
    else:
        current_pi = None
    P = speed_plant(motor, drive, scheme, current_pi, omega0, delay_samples, pi_method)
    P = _omega_tf(P)
    pm = math.radians(phase_margin_deg)
    w_ny = math.pi / Ts
    if crossover_hz is not None:
        _check_real_range("crossover_hz", crossover_hz, 0.0, drive.f_pwm / 2.0, "Hz")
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
    _check_scheme(scheme)
    if speed_pi is None:
        speed_pi = design_speed_pi(motor, drive, scheme, omega0=omega0)
    if speed_pi.scheme != scheme:
        raise ValueError(f"scheme = {scheme!r}: speed_pi was designed for {speed_pi.scheme!r}")
    Ts = drive.T_pwm
    P = speed_plant(
        motor, drive, scheme, speed_pi.current_pi, omega0, delay_samples, speed_pi.pi_method
    )
    cmd = P.input_labels[0]
    C = _tf2ss(discrete_pi(speed_pi.kp, speed_pi.ki, Ts, speed_pi.pi_method))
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
    _check_scheme(scheme)
    for name, v, unit in (("kp", kp, "1/s"), ("ki", ki, "1/s^2"), ("kd", kd, "-")):
        _check_real_range(name, v, 0.0, math.inf, unit, lo_open=False)
    speed_pi = design_speed_pi(motor, drive, scheme) if speed_pi is None else speed_pi
    Tf = default_filter_tc(speed_pi) if Tf is None else Tf
    _check_positive("Tf", Tf, "s")
    Ts = drive.T_pwm
    S, P, _Tw = _position_plant(motor, drive, speed_pi)
    Cpi, Cd = _pid_parts(kp, ki, kd, Tf, Ts)
    C = Cpi + Cd
    L = C * P
    L = ct.tf(L.num[0][0], L.den[0][0], Ts, name="L_pos")
    # closed loop in state space (better conditioned than polynomial algebra)
    Pss = S[S.output_labels.index("theta"), S.input_labels.index("omega_ref")]
    Pss = ct.ss(Pss, inputs="omega_ref", outputs="theta", name="P")
    pi_ss = ct.ss(_tf2ss(Cpi), inputs="e", outputs="u_pi", name="pid_pi")
    d_ss = ct.ss(_tf2ss(Cd), inputs="theta", outputs="u_d", name="pid_d")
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
    rho = _max_abs_pole(T)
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
    _check_scheme(scheme)
    _check_real_range("ratio", ratio, 0.0, 1.0, "-, position crossover / speed bandwidth")
    speed_pi = design_speed_pi(motor, drive, scheme) if speed_pi is None else speed_pi
    Tf = default_filter_tc(speed_pi) if Tf is None else Tf
    _check_positive("Tf", Tf, "s")
    Ts = drive.T_pwm
    _S, P, Tw = _position_plant(motor, drive, speed_pi)
    f_s = closed_loop_bandwidth(Tw)
    wc = 2.0 * math.pi * ratio * f_s
    kp_max = 1.0 / abs(_freqresp(P, np.array([wc]))[0])
    ki_max = kp_max * wc / 4.0
    _Cpi, Cd = _pid_parts(0.0, 0.0, 1.0, Tf, Ts)
    w = np.logspace(math.log10(wc) - 3, math.log10(_NYQ * math.pi / Ts), 2000)
    # kd D P -> T_w(1) = 1 at DC (D's zero at z = 1 cancels P's integrator)
    peak = max(float(np.max(np.abs(_freqresp(Cd * P, w)))), abs(float(np.real(Tw.dcgain()))))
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


# ======================================================================================
# Argument checks (ValueError naming argument, value and allowed range)
# ======================================================================================
def _check_finite(name, value, unit):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name} = {value!r}: must be a real number ({unit})")
    if not math.isfinite(float(value)):
        raise ValueError(f"{name} = {value!r}: must be finite ({unit})")


def _check_positive(name, value, unit):
    _check_real_range(name, value, 0.0, math.inf, unit)


def _check_real_range(name, value, lo, hi, unit, lo_open=True):
    _check_finite(name, value, unit)
    v = float(value)
    bad = (v <= lo if lo_open else v < lo) or v >= hi
    if bad:
        lo_s = f"{lo:g} {'<' if lo_open else '<='} "
        hi_s = f" < {hi:g}" if math.isfinite(hi) else ""
        raise ValueError(f"{name} = {value!r}: allowed is {lo_s}{name}{hi_s} ({unit})")
