"""The paper's state-space form (eqs. 5-7), as printed and as corrected, for lecture 1.

States ``x = [i_a, i_b, i_c, omega, theta_e]`` (A, A, A, rad/s, rad), input
``u = [V_a, V_b, V_c, T_L]`` (V, V, V, N m), the paper's choice. The phase model
(the paper's eqs. 1-4, corrected) is::

    v_x = R i_x + Ls di_x/dt + e_x        phase voltage v_x measured from the star point
    e_x = ke * omega * f_x(theta_e)
    Te  = ke * (f_a i_a + f_b i_b + f_c i_c)
    J domega/dt = Te - B omega - T_L
    dtheta_e/dt = p omega

It is linear in ``x`` and ``u`` only for a frozen ``theta_e`` (the back-EMF shape ``f``
depends on it): every matrix here is evaluated at a given ``theta_e``, and the
simulation :func:`simulate_statespace` re-evaluates it at every step.

Errata of the printed form (eqs. 6-7), each shown by a function of this module:

1. ``A[omega, theta] = P/2``: theta does not drive omega (no spring acts on the rotor);
   the entry is 0. With it, the mechanical block is an oscillator and the rotor starts to
   turn from rest with no input (see :func:`errata_numbers`, :func:`simulate_statespace`).
2. ``A[theta, omega] = -P/2``: wrong sign, and ``P = 7`` of Table I counts pole PAIRS
   (12N14P motor), so ``P/2 = 3.5`` is half the physical ``p = 7``: the entry is ``+p``.
3. ``L`` is printed where eq. 1 has ``L - M`` (``Ls``).
4. ``B`` is printed 5x5 for the 4-entry input ``[V_a, V_b, V_c, T_L]``: it is 5x4, with
   ``-1/J`` in the omega row, T_L column.
5. ``A_d = I + Ts A``, ``B_d = Ts B`` is forward Euler: stable on the current rows only
   for ``Ts < 2 Ls / R`` and inaccurate well before that; compare :func:`discretise`
   with ``method="zoh"`` (exact for an input held over the step).
6. Eq. 2, ``Te = sum e_x i_x / omega``, is 0/0 at standstill; ``Te = ke sum f_x i_x``
   is its continuous extension and is used here.

The input voltages are PHASE voltages relative to the star point, as in the paper's
eq. 1; both the printed and the corrected matrices keep that convention. Without a
neutral wire, ``i_a + i_b + i_c = 0`` then holds only if ``sum v_x = sum e_x``; the
elimination of the star-point voltage from the inverter's terminal voltages belongs to the
simulation kernel, not to this lecture model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .params import DrivePars, MotorPars, paper_motor
from .plant import back_emf_shape

__all__ = [
    "STATE_NAMES",
    "INPUT_NAMES",
    "back_emf_shape",
    "paper_matrices",
    "discretise",
    "euler_stability_limit",
    "spectral_radius",
    "SymbolicStateSpace",
    "derive_symbolic",
    "errata_numbers",
    "simulate_statespace",
]

#: Names of the states, in order (A, A, A, rad/s, rad).
STATE_NAMES = ("i_a", "i_b", "i_c", "omega", "theta_e")
#: Names of the inputs, in order (V, V, V, N m).
INPUT_NAMES = ("V_a", "V_b", "V_c", "T_L")

_SHAPES = ("trapezoidal", "sinusoidal")
_METHODS = ("euler", "zoh")
_TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------
def _check_motor(motor):
    if not isinstance(motor, MotorPars):
        raise TypeError(f"motor = {motor!r}: must be a MotorPars instance")


def _check_positive_finite(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} = {value!r}: must be a real number > 0 (s)")
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} = {value!r}: allowed is a finite {name} > 0")
    return v


def _check_theta(theta_e):
    if isinstance(theta_e, bool) or not isinstance(theta_e, (int, float, np.integer, np.floating)):
        raise ValueError(
            f"theta_e = {theta_e!r}: must be a real scalar electrical angle (rad), "
            "the angle at which the matrices are frozen"
        )
    v = float(theta_e)
    if not math.isfinite(v):
        raise ValueError(f"theta_e = {theta_e!r}: must be a finite angle (rad)")
    return v


def _check_method(method):
    if method not in _METHODS:
        raise ValueError(f"method = {method!r}: allowed are {', '.join(map(repr, _METHODS))}")


# --------------------------------------------------------------------------------------
# back-EMF shape
# --------------------------------------------------------------------------------------
# --------------------------------------------------------------------------------------
# numeric matrices
# --------------------------------------------------------------------------------------
def paper_matrices(motor, theta_e, *, printed=True, L=None):
    """The continuous-time ``A`` and ``B`` of the paper's eqs. 6-7 at a frozen angle.

    Parameters
    ----------
    motor : MotorPars
        Motor parameters; its ``emf_shape`` selects ``f``.
    theta_e : float
        Electrical angle (rad) at which ``f_x(theta_e)`` is frozen.
    printed : bool
        ``True``: eqs. 6-7 exactly as printed, errata included, with ``P`` the number
        Table I prints for the motor (``motor.p``, 7) read as poles, as the paper does:

        * ``A[3, 4] = +P/2 = 3.5`` (a spring from theta to omega that does not exist),
        * ``A[4, 3] = -P/2 = -3.5`` (wrong sign, and half the physical ``p``),
        * ``L`` where eq. 1 has ``L - M``,
        * ``B`` 5x5, ``1/L`` on the current rows and ``-1/J`` at ``B[3, 3]`` (so on the
          4th input, T_L, as printed), the 5th column zero.

        ``False``: the corrected form, ``A[3, 4] = 0``, ``A[4, 3] = +p`` (pole pairs),
        ``Ls`` on the current rows, ``B`` 5x4 with ``-1/J`` on T_L (column 3).
        Both forms take phase voltages relative to the star point (the paper's eq. 1);
        eliminating the star-point voltage is the simulation kernel's job.
    L : float or None
        Inductance (H) for the printed form's ``L``; ``None`` takes ``motor.Ls`` (the
        paper gives no ``M``, so its ``L`` and ``L - M`` coincide numerically). Only
        allowed with ``printed=True``.

    Returns
    -------
    A : numpy.ndarray
        State matrix, shape (5, 5) (SI: 1/s, A/(rad/s) s^-1, ...).
    B : numpy.ndarray
        Input matrix, shape (5, 5) if ``printed`` else (5, 4).

    Raises
    ------
    ValueError
        If ``theta_e`` is not a finite scalar, or ``L`` is not a finite positive number or
        is given with ``printed=False``.
    """
    _check_motor(motor)
    th = _check_theta(theta_e)
    f = back_emf_shape(th, motor.emf_shape)
    if printed:
        ind = motor.Ls if L is None else _check_positive_finite("L", L)
        half_P = motor.p / 2.0  # the paper's P/2 with P = 7 read as poles
        theta_from_omega = -half_P
        omega_from_theta = half_P
        n_in = 5
    else:
        if L is not None:
            raise ValueError(
                f"L = {L!r}: only the printed form (printed=True) takes L; the corrected "
                "form uses motor.Ls = L - M"
            )
        ind = motor.Ls
        theta_from_omega = float(motor.p)
        omega_from_theta = 0.0
        n_in = 4
    A = np.zeros((5, 5))
    A[:3, :3] = -motor.R / ind * np.eye(3)
    A[:3, 3] = -motor.ke * f / ind
    A[3, :3] = motor.ke * f / motor.J
    A[3, 3] = -motor.B / motor.J
    A[3, 4] = omega_from_theta
    A[4, 3] = theta_from_omega
    B = np.zeros((5, n_in))
    B[:3, :3] = np.eye(3) / ind
    B[3, 3] = -1.0 / motor.J
    return A, B


def _check_A(A):
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ValueError(f"A has shape {A.shape}: allowed is a square (n, n) matrix, n >= 1")
    if not np.all(np.isfinite(A)):
        raise ValueError("A must be finite")
    return A


def _check_AB(A, B):
    A = _check_A(A)
    B = np.asarray(B, dtype=float)
    if B.ndim != 2 or B.shape[0] != A.shape[0]:
        raise ValueError(
            f"B has shape {B.shape}: allowed is (n, m) with n = {A.shape[0]} rows, like A"
        )
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise ValueError("A and B must be finite")
    return A, B


def discretise(A, B, Ts, method="euler"):
    """Discrete-time ``(A_d, B_d)`` of ``dx/dt = A x + B u`` with ``u`` held over a step.

    Parameters
    ----------
    A : array_like
        Continuous state matrix, shape (n, n) (1/s).
    B : array_like
        Continuous input matrix, shape (n, m).
    Ts : float
        Sampling period (s), finite and > 0.
    method : str
        ``"euler"``: forward Euler, the paper's ``A_d = I + Ts A``, ``B_d = Ts B``.
        ``"zoh"``: exact for a zero-order-held input, from the matrix exponential of the
        augmented matrix ``[[A, B], [0, 0]] Ts``.

    Returns
    -------
    A_d : numpy.ndarray
        Shape (n, n) (-).
    B_d : numpy.ndarray
        Shape (n, m).

    Raises
    ------
    ValueError
        On a non-square ``A``, a ``B`` with a different number of rows, non-finite
        entries, ``Ts`` not finite and > 0, or an unknown ``method``.
    """
    A, B = _check_AB(A, B)
    Ts = _check_positive_finite("Ts", Ts)
    _check_method(method)
    n, m = B.shape
    if method == "euler":
        return np.eye(n) + Ts * A, Ts * B
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = scipy.linalg.expm(M * Ts)
    return E[:n, :n], E[:n, n:]


def euler_stability_limit(motor):
    """Largest stable forward-Euler step on the current rows, ``2 Ls / R`` (s).

    The current rows have the eigenvalue ``-R/Ls``; Euler maps it to ``1 - Ts R/Ls``,
    inside the unit circle only for ``Ts < 2 Ls/R`` (328.6 us for the paper's motor,
    against ``Ts = 50 us`` at 20 kHz). The electromechanical pair is stable to a longer
    step for this motor, so this is the limit of the whole ``A[:4, :4]``.

    Parameters
    ----------
    motor : MotorPars
        Motor parameters.

    Returns
    -------
    float
        ``2 Ls / R`` (s).
    """
    _check_motor(motor)
    return 2.0 * motor.Ls / motor.R


def spectral_radius(A, Ts, method="euler"):
    """Spectral radius of the discretised ``A_d`` for one or many sampling periods.

    Parameters
    ----------
    A : array_like
        Continuous state matrix, shape (n, n) (1/s), e.g. ``paper_matrices(...)[0]`` or
        its current block ``[:3, :3]``.
    Ts : float or array_like
        Sampling period(s) (s), each finite and > 0.
    method : str
        ``"euler"`` or ``"zoh"``, as in :func:`discretise`.

    Returns
    -------
    float or numpy.ndarray
        ``max |eig(A_d)|`` (-), the shape of ``Ts``. Above 1 the discrete model diverges.
        The corrected full ``A`` has the eigenvalue 0 (theta integrates omega), so its
        ``A_d`` has the eigenvalue 1 for any ``Ts``: look at ``A[:4, :4]`` for stability.
    """
    A = _check_A(A)
    _check_method(method)
    Ts_arr = np.asarray(Ts, dtype=float)
    out = np.empty(Ts_arr.shape)
    B0 = np.zeros((A.shape[0], 1))
    for idx, ts in np.ndenumerate(Ts_arr):
        Ad, _ = discretise(A, B0, float(ts), method)
        out[idx] = np.max(np.abs(np.linalg.eigvals(Ad)))
    return float(out) if out.ndim == 0 else out


# --------------------------------------------------------------------------------------
# symbolic derivation
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SymbolicStateSpace:
    """The symbolic state space of eqs. 1-4 and the paper's printed eqs. 6-7 (sympy).

    Parameters
    ----------
    x : sympy.Matrix
        State vector ``[i_a, i_b, i_c, omega, theta_e]``.
    u : sympy.Matrix
        Input vector ``[V_a, V_b, V_c, T_L]``.
    rhs : sympy.Matrix
        ``dx/dt = f(x, u)`` at frozen ``f_x`` (5x1).
    A : sympy.Matrix
        Derived ``df/dx`` (5x5), with ``Ls`` and the pole-pair count ``p``.
    B : sympy.Matrix
        Derived ``df/du`` (5x4).
    A_printed : sympy.Matrix
        Eq. 6 as printed (5x5), with ``L`` and the paper's ``P`` (poles).
    B_printed : sympy.Matrix
        Eq. 7 as printed (5x5).
    A_diff : sympy.Matrix
        ``A - A_printed``; its nonzero entries are the errata.
    B_diff : sympy.Matrix
        ``B - B_printed[:, :4]``; the printed 5th column is dropped (there is no 5th input).
    paper_reading : dict
        ``{P: 2 p, L: Ls}``: the substitution that makes the paper's symbols mean what
        eq. 1 and eq. 4 say (``P`` poles, ``M = 0``); after it only the two omega/theta
        entries of ``A_diff`` remain.
    steps : dict
        The equations of the derivation, in order, for display (sympy ``Eq`` or lists of
        them).
    symbols : dict
        Name -> sympy symbol: ``R, Ls, ke, J, B, p`` (the ``MotorPars`` fields), ``L, P``
        (the paper's), ``theta_e``, ``f_a, f_b, f_c``, the states and the inputs.
    """

    x: object
    u: object
    rhs: object
    A: object
    B: object
    A_printed: object
    B_printed: object
    A_diff: object
    B_diff: object
    paper_reading: dict = field(default_factory=dict)
    steps: dict = field(default_factory=dict)
    symbols: dict = field(default_factory=dict)


def derive_symbolic():
    """Derive ``A`` and ``B`` from the paper's eqs. 1-4 with sympy, and set the printed ones.

    The back-EMF shapes ``f_a, f_b, f_c`` are treated as constants: the model is linear
    in ``x`` and ``u`` only at a frozen ``theta_e``, and the Jacobian column of
    ``theta_e`` is then zero. The true linearisation would keep
    ``-ke omega f_x'(theta_e) / Ls`` in the current rows and ``ke sum f_x' i_x / J`` in
    the omega row; they are in ``steps["dropped_theta_column"]``.

    Returns
    -------
    SymbolicStateSpace
        Derived and printed matrices, their difference, the derivation steps and the
        symbols. Steps: ``"eq1_voltage"``, ``"emf"``, ``"eq2_torque"``,
        ``"eq2_torque_shape_form"`` (omega cancelled: valid for omega != 0, and the
        continuous extension at omega = 0), ``"eq3_motion"``, ``"eq4_position"``,
        ``"state_equations"``, ``"linearity_residual"`` (``f - (A x + B u)``, zero),
        ``"dropped_theta_column"``.
    """
    import sympy as sp

    R, Ls, ke, J, Bf, p = sp.symbols("R L_s k_e J B p", positive=True)
    L, P = sp.symbols("L P", positive=True)
    th = sp.Symbol(r"\theta_e", real=True)
    fa, fb, fc = sp.symbols("f_a f_b f_c", real=True)
    ia, ib, ic, w = sp.symbols(r"i_a i_b i_c \omega", real=True)
    Va, Vb, Vc, TL = sp.symbols("V_a V_b V_c T_L", real=True)
    ea, eb, ec, Te = sp.symbols("e_a e_b e_c T_e", real=True)
    dia, dib, dic, dw, dth = sp.symbols(
        r"\dot{i}_a \dot{i}_b \dot{i}_c \dot{\omega} \dot{\theta}_e", real=True
    )
    i_s, v_s, e_s, f_s = (ia, ib, ic), (Va, Vb, Vc), (ea, eb, ec), (fa, fb, fc)
    di_s = (dia, dib, dic)

    eq1 = [sp.Eq(v, R * i + Ls * di + e) for v, i, di, e in zip(v_s, i_s, di_s, e_s, strict=True)]
    emf = [sp.Eq(e, ke * w * f) for e, f in zip(e_s, f_s, strict=True)]
    emf_subs = {eq.lhs: eq.rhs for eq in emf}
    eq2 = sp.Eq(Te, (ea * ia + eb * ib + ec * ic) / w)
    Te_shape = sp.factor(sp.cancel(eq2.rhs.subs(emf_subs)))
    eq2_shape = sp.Eq(Te, Te_shape)
    eq3 = sp.Eq(Te, J * dw + Bf * w + TL)
    eq4 = sp.Eq(dth, p * w)  # the paper's (P/2) omega with P the number of poles

    di_sol = [sp.solve(eq.subs(emf_subs), di)[0] for eq, di in zip(eq1, di_s, strict=True)]
    dw_sol = sp.solve(eq3.subs(Te, Te_shape), dw)[0]
    rhs = sp.Matrix([*di_sol, dw_sol, eq4.rhs])
    x = sp.Matrix([ia, ib, ic, w, th])
    u = sp.Matrix([Va, Vb, Vc, TL])
    A = rhs.jacobian(x)
    B = rhs.jacobian(u)
    residual = sp.simplify(rhs - (A * x + B * u))

    Ffun = [sp.Function(name)(th) for name in ("f_a", "f_b", "f_c")]
    rhs_true = rhs.subs(dict(zip(f_s, Ffun, strict=True)))
    dropped = rhs_true.diff(th)

    A_pr = sp.Matrix(
        [
            [-R / L, 0, 0, -ke * fa / L, 0],
            [0, -R / L, 0, -ke * fb / L, 0],
            [0, 0, -R / L, -ke * fc / L, 0],
            [ke * fa / J, ke * fb / J, ke * fc / J, -Bf / J, P / 2],
            [0, 0, 0, -P / 2, 0],
        ]
    )
    B_pr = sp.Matrix(
        [
            [1 / L, 0, 0, 0, 0],
            [0, 1 / L, 0, 0, 0],
            [0, 0, 1 / L, 0, 0],
            [0, 0, 0, -1 / J, 0],
            [0, 0, 0, 0, 0],
        ]
    )
    A_diff = sp.simplify(A - A_pr)
    B_diff = sp.simplify(B - B_pr[:, :4])
    state_eqs = [sp.Eq(d, r) for d, r in zip((dia, dib, dic, dw, dth), rhs, strict=True)]
    steps = {
        "eq1_voltage": eq1,
        "emf": emf,
        "eq2_torque": eq2,
        "eq2_torque_shape_form": eq2_shape,
        "eq3_motion": eq3,
        "eq4_position": eq4,
        "state_equations": state_eqs,
        "linearity_residual": residual,
        "dropped_theta_column": dropped,
    }
    symbols = {
        "R": R,
        "Ls": Ls,
        "ke": ke,
        "J": J,
        "B": Bf,
        "p": p,
        "L": L,
        "P": P,
        "theta_e": th,
        "f_a": fa,
        "f_b": fb,
        "f_c": fc,
        "i_a": ia,
        "i_b": ib,
        "i_c": ic,
        "omega": w,
        "V_a": Va,
        "V_b": Vb,
        "V_c": Vc,
        "T_L": TL,
        "T_e": Te,
    }
    return SymbolicStateSpace(
        x=x,
        u=u,
        rhs=rhs,
        A=A,
        B=B,
        A_printed=A_pr,
        B_printed=B_pr,
        A_diff=A_diff,
        B_diff=B_diff,
        paper_reading={P: 2 * p, L: Ls},
        steps=steps,
        symbols=symbols,
    )


# --------------------------------------------------------------------------------------
# errata as numbers
# --------------------------------------------------------------------------------------
def _entry(value, unit, note):
    return {"value": value, "unit": unit, "note": note}


def _no_load_speed(motor, Vdc):
    """Six-step no-load speed at full duty, two phases in series: Vdc / (2 ke + R B / ke)."""
    return Vdc / (2.0 * motor.ke + motor.R * motor.B / motor.ke)


def errata_numbers(motor=None, drive=None):
    """The paper's errata and inconsistencies as numbers, for lecture 1.

    Parameters
    ----------
    motor : MotorPars or None
        Motor; ``None`` takes :func:`~bldc_course.params.paper_motor`.
    drive : DrivePars or None
        Drive; ``None`` takes ``DrivePars()`` (12 V, 20 kHz).

    Returns
    -------
    dict
        Name -> ``{"value": ..., "unit": str, "note": str}``. Eigenvalues are evaluated at
        ``theta_e = 60 deg`` (phase a at +1, b at -1 for the trapezoid). Entries:
        ``P_half_printed``, ``p_pole_pairs``, ``A_omega_theta_printed``,
        ``A_omega_theta_corrected``, ``A_theta_omega_printed``,
        ``A_theta_omega_corrected``, ``eig_A_printed``, ``eig_A_corrected``,
        ``eig_mech_block_printed``, ``spurious_oscillation_frequency``,
        ``spurious_oscillation_period``, ``spurious_slow_pole_printed``,
        ``spurious_slow_time_constant_printed``, ``B_columns_printed``, ``input_entries``,
        ``kt_table``, ``kt_line_to_line_energy_consistent``, ``kt_ratio``, ``kt_dq_sinusoidal``,
        ``kt_ratio_dq``,
        ``no_load_speed``, ``no_load_speed_text_18V``, ``no_load_speed_ll_ke``,
        ``no_load_speed_ll_ke_text_18V``, ``locked_rotor_current``,
        ``locked_rotor_torque_shape_form``, ``locked_rotor_torque_eq2``,
        ``euler_stability_limit``, ``Ts``, ``Ts_over_euler_limit``,
        ``current_decay_zoh``, ``current_decay_euler``, ``current_decay_rel_error``,
        ``current_step_max_error_euler``, ``tau_e``.
    """
    motor = paper_motor() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    _check_motor(motor)
    if not isinstance(drive, DrivePars):
        raise TypeError(f"drive = {drive!r}: must be a DrivePars instance")
    from .params import TABLE_I

    th = math.pi / 3.0
    Ap, _ = paper_matrices(motor, th, printed=True)
    Ac, _ = paper_matrices(motor, th, printed=False)
    eig_p = np.linalg.eigvals(Ap)
    eig_c = np.linalg.eigvals(Ac)
    eig_p = eig_p[np.lexsort((eig_p.imag, eig_p.real))]
    eig_c = eig_c[np.lexsort((eig_c.imag, eig_c.real))]
    eig_mech = np.linalg.eigvals(Ap[3:, 3:])
    eig_mech = eig_mech[np.argsort(eig_mech.imag)]
    w_spur = float(np.max(np.abs(eig_mech.imag)))
    slow = eig_p[np.argmin(np.abs(eig_p))]  # printed: the spurious pole where 0 belongs

    kt_ll = 2.0 * motor.ke
    ll = motor.replace(ke=motor.ke / 2.0)
    Vtext = 18.0
    I_lr = drive.Vdc / (2.0 * motor.R)
    i_lr = np.array([I_lr, -I_lr, 0.0])
    f_lr = back_emf_shape(th, "trapezoidal")
    Te_shape = motor.ke * float(f_lr @ i_lr)
    with np.errstate(invalid="ignore", divide="ignore"):
        e0 = motor.ke * np.float64(0.0) * f_lr
        Te_eq2 = float(np.sum(e0 * i_lr) / np.float64(0.0))

    Ts = drive.T_pwm
    lim = euler_stability_limit(motor)
    a = Ts * motor.R / motor.Ls
    d_zoh = math.exp(-a)
    d_eul = 1.0 - a
    k = np.arange(0, int(np.ceil(10.0 / a)) + 1)
    step_err = float(np.max(np.abs(d_eul**k - d_zoh**k)))

    return {
        "P_half_printed": _entry(
            motor.p / 2.0,
            "rad/s per rad/s",
            f"eq. 4 with Table I's P = {motor.p} read as poles: theta_e rate per omega",
        ),
        "p_pole_pairs": _entry(
            float(motor.p), "rad/s per rad/s", "physical: 12N14P, 7 pole PAIRS, p = P/2 of 14"
        ),
        "A_omega_theta_printed": _entry(
            float(Ap[3, 4]), "1/s^2", "printed A[omega, theta] = P/2: a spring that is not there"
        ),
        "A_omega_theta_corrected": _entry(float(Ac[3, 4]), "1/s^2", "theta does not drive omega"),
        "A_theta_omega_printed": _entry(float(Ap[4, 3]), "-", "printed -P/2: wrong sign"),
        "A_theta_omega_corrected": _entry(float(Ac[4, 3]), "-", "+p, dtheta_e/dt = p omega"),
        "eig_A_printed": _entry(
            tuple(complex(z) for z in eig_p), "1/s", "printed A at theta_e = 60 deg"
        ),
        "eig_A_corrected": _entry(
            tuple(complex(z) for z in eig_c),
            "1/s",
            "corrected A at theta_e = 60 deg; the 0 is theta integrating omega",
        ),
        "eig_mech_block_printed": _entry(
            tuple(complex(z) for z in eig_mech),
            "1/s",
            "[[-B/J, P/2], [-P/2, 0]]: lambda^2 + (B/J) lambda + (P/2)^2 = 0, an oscillator",
        ),
        "spurious_oscillation_frequency": _entry(
            w_spur,
            "rad/s",
            "imaginary part of the printed mechanical block's eigenvalues: with the currents "
            "held, theta_e swings about 0 on a spring of stiffness J (P/2)^2 that is not there",
        ),
        "spurious_oscillation_period": _entry(
            _TWO_PI / w_spur if w_spur else math.inf, "s", "period of that swing"
        ),
        "spurious_slow_pole_printed": _entry(
            float(slow.real),
            "1/s",
            "the printed A's eigenvalue where the corrected A has 0: with the voltages held, "
            "back-EMF damping makes the spring overdamped and theta_e creeps back to 0",
        ),
        "spurious_slow_time_constant_printed": _entry(
            -1.0 / float(slow.real) if slow.real < 0 else math.inf,
            "s",
            "time constant of that creep; the real rotor stays where it is",
        ),
        "B_columns_printed": _entry(5, "-", "eq. 7 is printed 5x5"),
        "input_entries": _entry(4, "-", "u = [V_a, V_b, V_c, T_L]: B is 5x4"),
        "kt_table": _entry(TABLE_I["kt"], "N m/A", "Table I"),
        "kt_line_to_line_energy_consistent": _entry(
            kt_ll, "N m/A", "2 ke: energy balance, two phases in series"
        ),
        "kt_ratio": _entry(TABLE_I["kt"] / kt_ll, "-", "Table I kt / (2 ke)"),
        "kt_dq_sinusoidal": _entry(
            1.5 * motor.ke, "N m/A", "3/2 ke: Te = (3/2) ke i_q, amplitude-invariant d-q (FOC)"
        ),
        "kt_ratio_dq": _entry(TABLE_I["kt"] / (1.5 * motor.ke), "-", "Table I kt / (3/2 ke)"),
        "no_load_speed": _entry(
            _no_load_speed(motor, drive.Vdc),
            "rad/s",
            f"six-step, full duty, Vdc = {drive.Vdc:g} V: Vdc / (2 ke + R B / ke)",
        ),
        "no_load_speed_text_18V": _entry(
            _no_load_speed(motor, Vtext), "rad/s", "the paper's text: Vdc = 18 V"
        ),
        "no_load_speed_ll_ke": _entry(
            _no_load_speed(ll, drive.Vdc),
            "rad/s",
            f"ke read line-to-line (per-phase ke = {ll.ke:g} V s/rad), Vdc = {drive.Vdc:g} V",
        ),
        "no_load_speed_ll_ke_text_18V": _entry(
            _no_load_speed(ll, Vtext), "rad/s", "ke read line-to-line, Vdc = 18 V"
        ),
        "locked_rotor_current": _entry(I_lr, "A", "Vdc / (2 R), two phases in series"),
        "locked_rotor_torque_shape_form": _entry(
            Te_shape, "N m", "ke sum f_x i_x at theta_e = 60 deg, i = [I, -I, 0]: 2 ke I"
        ),
        "locked_rotor_torque_eq2": _entry(
            Te_eq2, "N m", "eq. 2, sum e_x i_x / omega at omega = 0: 0/0 = nan"
        ),
        "euler_stability_limit": _entry(lim, "s", "2 Ls / R"),
        "Ts": _entry(Ts, "s", f"1 / f_pwm at {drive.f_pwm:g} Hz"),
        "Ts_over_euler_limit": _entry(Ts / lim, "-", "stable, but see the accuracy below"),
        "current_decay_zoh": _entry(d_zoh, "-", "exact per-step decay exp(-Ts R / Ls)"),
        "current_decay_euler": _entry(d_eul, "-", "Euler per-step decay 1 - Ts R / Ls"),
        "current_decay_rel_error": _entry(
            (d_eul - d_zoh) / d_zoh, "-", "(Euler - exact) / exact, per step"
        ),
        "current_step_max_error_euler": _entry(
            step_err,
            "-",
            "max Euler error of a current step response, fraction of the final value",
        ),
        "tau_e": _entry(motor.tau_e, "s", "Ls / R"),
    }


# --------------------------------------------------------------------------------------
# simulation with the state-space form
# --------------------------------------------------------------------------------------
def simulate_statespace(motor, x0, u, Ts, n, method="euler", *, printed=False, locked_rotor=False):
    """Iterate ``x[k+1] = A_d(theta_k) x[k] + B_d(theta_k) u[k]``, theta frozen per step.

    ``A`` and ``B`` are evaluated by :func:`paper_matrices` at ``theta_k = x[k, 4]`` at
    every step and discretised by :func:`discretise`. The input voltages are phase
    voltages relative to the star point (see the module docstring): the sum of the
    currents stays zero only if ``V_a + V_b + V_c = e_a + e_b + e_c``, e.g.
    ``u = [V/2, -V/2, 0, T_L]`` at standstill.

    Parameters
    ----------
    motor : MotorPars
        Motor parameters.
    x0 : array_like
        Initial state ``[i_a, i_b, i_c, omega, theta_e]`` (A, A, A, rad/s, rad), shape (5,).
    u : array_like
        Input ``[V_a, V_b, V_c, T_L]`` (V, V, V, N m): shape (4,) held for all steps, or
        (n, 4) one row per step. With ``printed=True`` a zero 5th input is appended for
        the printed 5x5 ``B``.
    Ts : float
        Step (s), finite and > 0.
    n : int
        Number of steps, >= 1.
    method : str
        ``"euler"`` (the paper's) or ``"zoh"``.
    printed : bool
        Use the printed eqs. 6-7 (errata included) instead of the corrected form.
    locked_rotor : bool
        Hold omega and theta_e at their initial values (zero mechanical rows of ``A`` and
        ``B``); needs ``x0[3] = 0``.

    Returns
    -------
    numpy.ndarray
        States, shape (n + 1, 5), row k at ``t = k Ts`` (s); row 0 is ``x0``.

    Raises
    ------
    ValueError
        On a wrong shape or non-finite ``x0`` or ``u``, ``Ts`` not finite and > 0, ``n``
        not a whole number >= 1, an unknown ``method``, or ``locked_rotor`` with a
        nonzero initial speed.
    """
    _check_motor(motor)
    Ts = _check_positive_finite("Ts", Ts)
    _check_method(method)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n = {n!r}: allowed is a whole number of steps >= 1")
    n = int(n)
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (5,) or not np.all(np.isfinite(x0)):
        raise ValueError(
            f"x0 has shape {x0.shape}: allowed is a finite (5,) state "
            "[i_a, i_b, i_c, omega, theta_e]"
        )
    u = np.asarray(u, dtype=float)
    if u.shape == (4,):
        u = np.broadcast_to(u, (n, 4))
    if u.shape != (n, 4) or not np.all(np.isfinite(u)):
        raise ValueError(
            f"u has shape {u.shape}: allowed is a finite (4,) or (n, 4) = ({n}, 4) input "
            "[V_a, V_b, V_c, T_L]"
        )
    if locked_rotor and x0[3] != 0.0:
        raise ValueError(
            f"x0[3] = {x0[3]!r}: a locked rotor (locked_rotor=True) needs omega = 0 rad/s"
        )
    if printed:
        u = np.concatenate([u, np.zeros((n, 1))], axis=1)

    x = np.empty((n + 1, 5))
    x[0] = x0
    cache_f, cache_AB = None, None
    for k in range(n):
        th = float(x[k, 4])
        f = back_emf_shape(th, motor.emf_shape)
        if cache_f is None or not np.array_equal(f, cache_f):
            A, B = paper_matrices(motor, th, printed=printed)
            if locked_rotor:
                A[3:, :] = 0.0
                B[3:, :] = 0.0
            cache_AB = discretise(A, B, Ts, method)
            cache_f = f
        Ad, Bd = cache_AB
        x[k + 1] = Ad @ x[k] + Bd @ u[k]
    return x
