"""The paper's state-space form (eqs. 5-7), as printed and as corrected (lectures 1 and 2).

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

Errata of the printed form (eqs. 6-7), which :func:`paper_matrices` keeps with
``printed=True`` (lecture 1 derives the corrected form with sympy and shows each):

1. ``A[omega, theta] = P/2``: theta does not drive omega (no spring acts on the rotor);
   the entry is 0. With it, the mechanical block is an oscillator and the rotor starts to
   turn from rest with no input (see :func:`simulate_statespace`).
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
7. The text's back-EMF ``e = k_e f(theta)`` lacks the speed: ``e_x = ke omega f_x``,
   which the printed ``A`` itself uses in its omega column.

The input voltages are PHASE voltages relative to the star point, as in the paper's
eq. 1; both the printed and the corrected matrices keep that convention. Without a
neutral wire, ``i_a + i_b + i_c = 0`` then holds only if ``sum v_x = sum e_x``; the
elimination of the star-point voltage from the inverter's terminal voltages is the
simulation kernel's (:func:`bldc_course.inverter.star_point`); lecture 1 derives that form
with sympy as well.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from .checks import check_positive
from .params import MotorPars
from .plant import back_emf_shape

__all__ = [
    "STATE_NAMES",
    "INPUT_NAMES",
    "back_emf_shape",
    "paper_matrices",
    "discretise",
    "euler_stability_limit",
    "spectral_radius",
    "simulate_statespace",
]

#: Names of the states, in order (A, A, A, rad/s, rad).
STATE_NAMES = ("i_a", "i_b", "i_c", "omega", "theta_e")
#: Names of the inputs, in order (V, V, V, N m).
INPUT_NAMES = ("V_a", "V_b", "V_c", "T_L")

_METHODS = ("euler", "zoh")


# --------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------
def _check_motor(motor):
    if not isinstance(motor, MotorPars):
        raise TypeError(f"motor = {motor!r}: must be a MotorPars instance")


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
        ind = motor.Ls if L is None else check_positive("L", L)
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
    Ts = check_positive("Ts", Ts)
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
    Ts = check_positive("Ts", Ts)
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
