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
