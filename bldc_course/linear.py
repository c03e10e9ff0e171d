r"""Linear models of the drive with python-control: averaged plants, operating points,
linearisation (the speed-PI design of :mod:`bldc_course.design` is built on them; lecture 3
writes the same python-control calls in its cells and reads the transfer functions).

The switching simulation resolves every PWM edge; this module keeps only what a linear
controller design needs, in the form python-control wants (one right-hand side
``f(t, x, u, params)`` serves ``ct.nlsys``, ``find_eqpt`` and ``linearize``).

Models (SI units; ``omega`` and ``theta`` are MECHANICAL speed (rad/s) and angle (rad))
-------------------------------------------------------------------------------------
**Six-step, duty-cycle averaged** (:func:`six_step_nlsys`).  Two phases conduct in
series, say a (high) and b (low), ``i_a = -i_b = i``, c open.  Subtracting the phase
equations ``v_xN = R i_x + Ls di_x/dt + e_x + v_n`` eliminates the star point::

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

The sampled loops built on these models are in :mod:`bldc_course.loops`, the PI and
position-loop designs in :mod:`bldc_course.design`.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from .checks import check_real
from .params import DrivePars, MotorPars

__all__ = [
    "plant_params",
    "six_step_rhs",
    "six_step_output",
    "six_step_nlsys",
    "foc_rhs",
    "foc_output",
    "foc_nlsys",
    "OpPoint",
    "operating_point",
    "linearise",
]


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
        :func:`six_step_nlsys` or :func:`foc_nlsys` (or a system like them): states
        include ``theta``, outputs include ``omega`` and ``theta``, and one input is
        ``T_L``.
    omega : float, optional
        Required mechanical speed (rad/s).  The control inputs (duty or voltages) are
        solved for; for FOC ``id`` is held at ``id0``.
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
        check_real("omega", omega, unit="rad/s")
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
