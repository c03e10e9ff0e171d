"""The BLDC motor: phase model without neutral, solved in closed form between events.

Model (SI units, star connection without neutral wire)::

    v_xN = R i_x + Ls di_x/dt + e_x + v_n        x in {a, b, c}
    i_a + i_b + i_c = 0
    e_x  = ke * omega * f_x(theta_e)
    Te   = ke * (f_a i_a + f_b i_b + f_c i_c)     (never divided by omega)
    J domega/dt = Te - B omega - T_L
    dtheta_e/dt = p omega

``v_xN`` is the terminal voltage from the DC-link minus rail, ``v_n`` the star point.

How it is integrated.  Between two events (a PWM edge, a Hall commutation, a diode current
reaching zero) the inverter state is fixed.  Over such an interval of length ``h`` (split so
that ``h <= SimCfg.dt_max``) the shape functions ``f_x`` are frozen at the predicted
mid-interval angle and the back-EMF at the predicted mid-interval speed (on intervals longer
than ``SimCfg.dt_correct``, at the mean speed corrected by the torque the interval ends
with).  Then, with equal R and Ls in every phase, each phase current is the first-order
exponential::

    i_x(s) = a_x + (i_x(0) - a_x) exp(-s R / Ls),     a_x = u_x / R

where ``u_x = v_xN - v_n - e_x`` is constant (``v_n`` from whichever phases conduct).  The
torque is then ``Te(s) = T_inf + dT exp(-s/tau)`` and the mechanical equation is linear with
an exponential forcing, solved exactly too.  Energies and torque integrals are accumulated
in closed form per interval, so no result depends on how often the caller samples it.

The numba functions here are called by :mod:`bldc_course.kernel`; :func:`back_emf_shape`
is the vectorised form for plots and notebooks.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit, jit_inline

__all__ = [
    "back_emf_shape",
    "SHAPE_CODES",
    "emf_shape",
    "hall_count",
    "hall_sector",
    "sector_of_count",
    "phi1",
    "phi2",
    "sector_start",
    "trap_in_sector",
    "one_minus_exp",
    "exponential_currents",
    "currents_at",
    "torque_terms",
    "mechanics",
    "advance",
    "interval_integrals",
    "diode_zero_time",
    "time_to_turn",
]

#: Integer codes of the back-EMF shapes inside the kernel.
SHAPE_CODES = {"trapezoidal": 0, "sinusoidal": 1}

_K = 6.0 / math.pi  # slope of the trapezoid ramps (1/rad)
_TWO_PI = 2.0 * math.pi
_THIRD = _TWO_PI / 3.0
_INV_TWO_PI = 1.0 / _TWO_PI
_3_PI = 3.0 / math.pi  # Hall sectors per electrical rad


@jit
def _trap(x):
    """Trapezoid in phase with sin(x) for x in [0, 2 pi): +1 on [30, 150] deg, -1 on [210, 330]."""
    if x < math.pi / 6.0:
        return _K * x
    if x <= 5.0 * math.pi / 6.0:
        return 1.0
    if x < 7.0 * math.pi / 6.0:
        return 1.0 - _K * (x - 5.0 * math.pi / 6.0)
    if x <= 11.0 * math.pi / 6.0:
        return -1.0
    return -1.0 + _K * (x - 11.0 * math.pi / 6.0)


@jit_inline
def emf_shape(theta_e, shape):
    """Back-EMF shape functions (f_a, f_b, f_c) at electrical angle theta_e (rad).

    ``shape`` 0: trapezoidal, 1: sinusoidal.  ``f_b`` lags ``f_a`` by 120 degrees,
    ``f_c`` leads it by 120 degrees; ``f_a`` has the phase of ``sin(theta_e)``.
    """
    if shape == 1:
        return math.sin(theta_e), math.sin(theta_e - _THIRD), math.sin(theta_e + _THIRD)
    x = theta_e - _TWO_PI * math.floor(theta_e * _INV_TWO_PI)
    xb = x - _THIRD
    if xb < 0.0:
        xb += _TWO_PI
    xc = x + _THIRD
    if xc >= _TWO_PI:
        xc -= _TWO_PI
    return _trap(x), _trap(xb), _trap(xc)


def _sector_start(m):
    """Electrical angle (rad) of the Hall boundary ``pi/6 + m pi/3`` where sector count
    ``m`` (from :func:`hall_count`) starts; sector ``m`` ends at ``sector_start(m + 1)``."""
    return math.pi / 6.0 + m * (math.pi / 3.0)


# compiled for the kernel; the plain function builds the sector tables at import
sector_start = jit_inline(_sector_start)


def _sector_tables():
    """Trapezoid shapes inside each Hall sector: ``f_x = F0 + S (theta_e - theta_s)``.

    The trapezoid's corners sit on the Hall boundaries ``theta_s = pi/6 + m pi/3``, so
    inside a sector every ``f_x`` is linear in the angle: two phases flat at +-1, one
    ramping with slope +-6/pi. Returns ``(F0, S)``, 18 values each, index ``3 sector + x``;
    built from :func:`back_emf_shape` and rounded to the exact values +-1, 0, +-6/pi.
    """
    F0, S = [], []
    for k in range(6):
        f0 = back_emf_shape(_sector_start(k) + 1e-9)
        f1 = back_emf_shape(_sector_start(k + 1) - 1e-9)
        for x in range(3):
            F0.append(float(round(f0[x])))
            S.append(float(round((f1[x] - f0[x]) / 2.0)) * _K)
    return tuple(F0), tuple(S)


@jit_inline
def trap_in_sector(theta_e, m, sector):
    """Trapezoidal (f_a, f_b, f_c) at ``theta_e`` (rad) in Hall sector ``sector`` (0..5),
    which starts at :func:`sector_start` ``(m)`` (``m`` from :func:`hall_count`).

    The same values as :func:`emf_shape` (to round-off) without wrapping or branches:
    the six-step kernel knows the sector and evaluates this on every interval.
    """
    dx = theta_e - sector_start(m)
    j = 3 * sector
    return (
        _TRAP_F0[j] + _TRAP_S[j] * dx,
        _TRAP_F0[j + 1] + _TRAP_S[j + 1] * dx,
        _TRAP_F0[j + 2] + _TRAP_S[j + 2] * dx,
    )


@jit_inline
def hall_count(theta_e, direction):
    """Unwrapped Hall sector count ``m`` of electrical angle theta_e (rad): the sector
    starts at the boundary ``pi/6 + m pi/3``; :func:`hall_sector` is ``m mod 6``.

    A boundary reached within 1e-7 of a sector counts as crossed in the direction of
    motion ``direction`` (+1, -1 or 0), so a located commutation is never taken twice.
    """
    return math.floor((theta_e - math.pi / 6.0) * _3_PI + 1e-7 * direction)


@jit_inline
def sector_of_count(m):
    """Hall sector 0..5 of the unwrapped sector count ``m`` from :func:`hall_count`."""
    return int(m) % 6


@jit
def hall_sector(theta_e, direction):
    """Hall sector 0..5 of electrical angle theta_e (rad) when moving in ``direction``
    (+1, -1 or 0; see :func:`hall_count` for how a boundary counts).

    Sector 0 spans [30, 90) electrical degrees, where f_a = +1 and f_b = -1.
    """
    return sector_of_count(hall_count(theta_e, direction))


@jit
def phi1(x):
    """(exp(x) - 1) / x, exact at 0 and for small |x|."""
    if abs(x) < 1e-8:
        return 1.0 + 0.5 * x
    return math.expm1(x) / x


@jit
def phi2(x):
    """(exp(x) - 1 - x) / x^2, exact at 0 and for small |x|."""
    if abs(x) < 1e-3:
        return 0.5 + x / 6.0 + x * x / 24.0
    return (math.expm1(x) - x) / (x * x)


# ---- one interval in closed form ----------------------------------------------------
# (-1)^k / (k + 2)! for k = 0 .. 13: 1 - exp(-y) = y - y^2 (D0 + D1 y + ... + D13 y^13)
_D = tuple((-1.0) ** k / math.factorial(k + 2) for k in range(14))


@jit_inline
def one_minus_exp(y):
    """``1 - exp(-y)`` for ``y >= 0``: how far an interval of ``y`` electrical time
    constants has decayed.

    Parameters
    ----------
    y : float
        ``h / tau`` (-), ``y >= 0``.

    Returns
    -------
    float
        ``1 - exp(-y)`` (-), within 1 ulp of libm: its Taylor series to y^15 for
        ``y <= 0.35`` (no libm call on the interval path), ``-expm1(-y)`` beyond.
    """
    if y <= 0.35:
        y2 = y * y
        y4 = y2 * y2
        y8 = y4 * y4
        r0 = (_D[0] + _D[1] * y) + (_D[2] + _D[3] * y) * y2
        r1 = (_D[4] + _D[5] * y) + (_D[6] + _D[7] * y) * y2
        r2 = (_D[8] + _D[9] * y) + (_D[10] + _D[11] * y) * y2
        return y - y2 * ((r0 + r1 * y4) + (r2 + (_D[12] + _D[13] * y) * y4) * y8)
    return -math.expm1(-y)


@jit_inline
def exponential_currents(i, u, inv_R):
    """The phase currents over an interval: ``i_x(s) = a_x + b_x exp(-s/tau)``.

    With every conducting phase driven by a constant ``u_x = v_xN - v_n - e_x`` and equal
    R and Ls, ``Ls di_x/dt = u_x - R i_x`` is a first-order exponential.

    Parameters
    ----------
    i : (float, float, float)
        Currents at the interval's start (A).
    u : (float, float, float)
        Driving voltages (V), 0 for a phase without current.
    inv_R : float
        ``1 / R`` (1/Ohm).

    Returns
    -------
    tuple
        ``(a, b)``: the asymptotes ``a = u / R`` and the decaying parts ``b = i - a`` (A),
        triples.
    """
    a0 = u[0] * inv_R
    a1 = u[1] * inv_R
    a2 = u[2] * inv_R
    return (a0, a1, a2), (i[0] - a0, i[1] - a1, i[2] - a2)


@jit_inline
def currents_at(a, b, E):
    """The phase currents ``a_x + b_x E`` (A) of :func:`exponential_currents`.

    Parameters
    ----------
    a, b : (float, float, float)
        Asymptotes and decaying parts (A).
    E : float
        ``exp(-s/tau)`` (-) at the time ``s`` wanted.
    """
    return a[0] + b[0] * E, a[1] + b[1] * E, a[2] + b[2] * E


@jit_inline
def torque_terms(ke, f, a, b):
    """The torque over an interval, ``Te(s) = T_inf + dT exp(-s/tau)``.

    ``Te = ke sum_x f_x i_x`` with the shapes frozen and the currents of
    :func:`exponential_currents`.

    Parameters
    ----------
    ke : float
        Back-EMF constant (V s/rad).
    f : (float, float, float)
        Back-EMF shapes (-), frozen over the interval.
    a, b : (float, float, float)
        Asymptotes and decaying parts of the currents (A).

    Returns
    -------
    tuple
        ``(T_inf, dT)`` (N m).
    """
    return (ke * (f[0] * a[0] + f[1] * a[1] + f[2] * a[2]),
            ke * (f[0] * b[0] + f[1] * b[1] + f[2] * b[2]))  # fmt: skip


@jit_inline
def mechanics(w0, s, beta, lam, inv_den, A0, C0, el):
    """Speed and its integral after ``s`` for ``w' = A0 + C0 exp(-lam s) - beta w``:
    ``J w' = Te - B w - T_L`` with the torque of :func:`torque_terms`, solved exactly.

    Parameters
    ----------
    w0 : float
        Speed at the start (rad/s).
    s : float
        Time since the start (s).
    beta, lam : float
        ``B / J`` and ``R / Ls`` (1/s).
    inv_den : float
        ``1 / (beta - lam)`` (s), once per run instead of a division per interval.
    A0, C0 : float
        ``(T_inf - T_L) / J`` and ``dT / J`` (rad/s^2).
    el : float
        ``exp(-lam s)`` (-), which the currents need too. ``exp(-beta s)`` comes from
        its series when ``beta s < 1e-3`` (B/J times a few us is ~1e-5).

    Returns
    -------
    tuple
        ``(w(s), integral_0^s w)`` (rad/s, rad).
    """
    # (constants as products: without fast-math the compiler keeps x / 6.0 a division)
    x = beta * s
    if x < 1e-3:
        eb = 1.0 - x * (1.0 - x * (0.5 - x * (1.0 / 6.0)))
        p1b = 1.0 - x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0)))
        p2b = 0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x * (1.0 / 120.0)))
    else:
        eb = math.exp(-x)
        p1b = phi1(-x)
        p2b = phi2(-x)
    ls = lam * s
    # s phi1(-lam s) = (1 - el) / lam, with 1 / lam hoisted out of the loop by the compiler
    sp1l = (1.0 - el) * (1.0 / lam) if ls > 1e-8 else s * (1.0 - 0.5 * ls)
    w = w0 * eb + A0 * s * p1b + C0 * (el - eb) * inv_den
    wi = w0 * s * p1b + A0 * s * s * p2b + C0 * (sp1l - s * p1b) * inv_den
    return w, wi


@jit_inline
def advance(i, w, u, f, TL, h, E, m):
    """The phase model solved over an interval of length ``h`` with the driving
    voltages, the shapes and the load constant.

    Parameters
    ----------
    i : (float, float, float)
        Currents at the start (A).
    w : float
        Speed at the start (rad/s).
    u : (float, float, float)
        Driving voltages (V), see :func:`exponential_currents`.
    f : (float, float, float)
        Back-EMF shapes (-).
    TL : float
        Load torque (N m).
    h : float
        Interval (s).
    E : float
        ``exp(-h/tau)`` (-).
    m : tuple
        The motor as ``(ke, inv_R, inv_J, beta, lam, inv_den, locked)`` (see
        :func:`mechanics`); a locked rotor keeps ``w = 0``.

    Returns
    -------
    tuple
        ``(a, b, T_inf, dT, A0, C0, w(h), integral of w)``: currents and torque as
        functions of time (:func:`exponential_currents`, :func:`torque_terms`), the
        mechanics' forcing (rad/s^2), the end speed (rad/s) and angle turned (rad).
    """
    ke, inv_R, inv_J, beta, lam, inv_den, locked = m
    a, b = exponential_currents(i, u, inv_R)
    ti, dT = torque_terms(ke, f, a, b)
    A0 = 0.0
    C0 = 0.0
    w1 = 0.0
    wint = 0.0
    if not locked:
        A0 = (ti - TL) * inv_J
        C0 = dT * inv_J
        w1, wint = mechanics(w, h, beta, lam, inv_den, A0, C0, E)
    return a, b, ti, dT, A0, C0, w1, wint


@jit_inline
def interval_integrals(a, b, ti, dT, h, tau, oneE, oneE2):
    """Integrals over an interval of length ``h``, in closed form.

    Parameters
    ----------
    a, b : (float, float, float)
        Asymptotes and decaying parts of the currents (A).
    ti, dT : float
        ``T_inf`` and ``dT`` of the torque (N m).
    h, tau : float
        The interval and the electrical time constant ``Ls / R`` (s).
    oneE, oneE2 : float
        ``1 - exp(-h/tau)`` and ``1 - exp(-2 h/tau)`` (-).

    Returns
    -------
    tuple
        ``(q, sum_i2, te, te2)``: each phase's charge ``integral i_x`` (A s, a triple),
        ``integral sum_x i_x^2`` (A^2 s), ``integral Te`` (N m s) and ``integral Te^2``
        (N^2 m^2 s).
    """
    q = (a[0] * h + b[0] * tau * oneE, a[1] * h + b[1] * tau * oneE,
         a[2] * h + b[2] * tau * oneE)  # fmt: skip
    cu = (
        (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) * h
        + 2.0 * (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) * tau * oneE
        + (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]) * 0.5 * tau * oneE2
    )
    teint = ti * h + dT * tau * oneE
    te2int = ti * ti * h + 2.0 * ti * dT * tau * oneE + dT * dT * 0.5 * tau * oneE2
    return q, cu, teint, te2int


# 1 / (2k + 3) for k = 0 .. 8: log(1 + y) = 2 s + 2 s z (L0 + L1 z + ... + L8 z^8), with
# s = y / (2 + y) and z = s^2 (the series of 2 atanh(s))
_L = tuple(1.0 / (2 * k + 3) for k in range(9))


@jit_inline
def diode_zero_time(i, a, tau):
    """When a freewheeling diode turns off: the time at which ``a + (i - a)
    exp(-t/tau)`` reaches zero, for a current ``i`` heading for an asymptote ``a`` of the
    other sign (``i / a < 0``).

    Parameters
    ----------
    i, a : float
        Current now and its asymptote (A).
    tau : float
        Electrical time constant (s).

    Returns
    -------
    float
        ``tau log(1 + y)`` (s) with ``y = -i/a``: through ``s = y / (2 + y)`` and the
        series of ``2 atanh(s)`` for ``s <= 1/6`` (zeros up to 0.34 tau; within 3.4e-16
        of the exact time), ``log1p`` beyond.
    """
    s = i / (i - 2.0 * a)
    if s <= 1.0 / 6.0:
        z = s * s
        z2 = z * z
        z4 = z2 * z2
        q0 = (_L[0] + _L[1] * z) + (_L[2] + _L[3] * z) * z2
        q1 = (_L[4] + _L[5] * z) + (_L[6] + _L[7] * z) * z2
        s2 = s + s
        return tau * (s2 + (s2 * z) * ((q0 + q1 * z4) + _L[8] * (z4 * z4)))
    return tau * math.log1p(-i / a)


@jit
def time_to_turn(dist, pw, pa):
    """Time for the rotor to turn ``dist`` at speed ``pw`` and acceleration ``pa``:
    the smallest positive root of ``pw s + pa s^2 / 2 = dist``.

    Compiled on its own, not inlined into the kernel: it is needed only when a Hall
    boundary is within reach.

    Parameters
    ----------
    dist : float
        Angle to go (electrical rad), > 0.
    pw, pa : float
        Electrical speed (rad/s) and acceleration (rad/s^2) in the direction of motion.

    Returns
    -------
    float
        The time (s); inf when the angle is never reached.
    """
    disc = pw * pw + 2.0 * pa * dist
    if disc < 0.0:
        return math.inf
    den = pw + math.sqrt(disc)
    if den <= 0.0:
        return math.inf
    return 2.0 * dist / den


def _trapezoid(th):
    """Phase-a trapezoid of ``th`` (rad): zero rising at 0, flat +1 on [pi/6, 5 pi/6]."""
    th = np.mod(th, _TWO_PI)
    # triangle with the phase and zero crossings of sin, slope +-1, range [-pi/2, pi/2]
    tri = np.where(th < 0.5 * math.pi, th, np.where(th < 1.5 * math.pi, math.pi - th, th - _TWO_PI))
    return np.clip((6.0 / math.pi) * tri, -1.0, 1.0)


def back_emf_shape(theta_e, shape="trapezoidal"):
    """Normalised back-EMF shapes ``f_a, f_b, f_c`` of the three phases (vectorised).

    The same functions as the kernel's :func:`emf_shape` (a test checks they agree).

    ``e_x = ke * omega * f_x(theta_e)`` and ``Te = ke * sum f_x i_x``. Phase b lags phase
    a by 120 electrical degrees, ``f_b(theta) = f_a(theta - 2 pi/3)``, phase c leads it,
    ``f_c(theta) = f_a(theta + 2 pi/3)``.

    Parameters
    ----------
    theta_e : float or array_like
        Electrical rotor angle (rad), any shape, finite.
    shape : str
        ``"trapezoidal"``: for ``theta`` wrapped to [0, 2 pi), ``f_a`` ramps from 0 to 1
        on [0, 30 deg) (slope 6/pi per rad), is flat +1 on [30, 150 deg], ramps from +1 to
        -1 on (150, 210 deg), is flat -1 on [210, 330 deg] and ramps back to 0 on
        (330, 360 deg): flat tops 120 deg wide, ramps 60 deg wide, the same zero crossings
        as ``sin(theta)``. ``"sinusoidal"``: ``f_a = sin(theta)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., 3)``: ``[f_a, f_b, f_c]`` (-), each in [-1, 1].

    Raises
    ------
    ValueError
        If ``shape`` is not one of the two shapes or ``theta_e`` is not finite.
    """
    if shape not in SHAPE_CODES:
        raise ValueError(f"shape = {shape!r}: allowed are {', '.join(map(repr, SHAPE_CODES))}")
    th = np.asarray(theta_e, dtype=float)
    if not np.all(np.isfinite(th)):
        raise ValueError(f"theta_e = {theta_e!r}: every angle must be finite (rad)")
    shifted = np.stack([th, th - _TWO_PI / 3.0, th + _TWO_PI / 3.0], axis=-1)
    if shape == "sinusoidal":
        return np.sin(shifted)
    return _trapezoid(shifted)


_TRAP_F0, _TRAP_S = _sector_tables()
