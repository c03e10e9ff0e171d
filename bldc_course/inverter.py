"""The power stage: a three-leg voltage-source inverter with freewheeling diodes.

Each leg is a pair of switches with anti-parallel diodes between the DC-link rails 0 and
``Vdc``.  A leg is either *driven* (one switch on: the terminal sits at that rail whatever
the current's sign; in average fidelity at the duty-averaged voltage) or *off* (both switches
open): then its current, if any, freewheels through a diode -- a positive current (into the
motor) through the lower diode, terminal at 0; a negative one through the upper diode,
terminal at ``Vdc`` -- until it reaches zero.  With zero current the terminal floats at
``e_x + v_n`` until that leaves ``[0, Vdc]``, when a diode clamps it and current starts.

Two modulations:

* six-step (trapezoidal): the Hall sector picks the high and the low phase (tables
  ``HIGH``, ``LOW``), the third floats; H-PWM/L-ON: the high side is chopped at duty ``|d|``
  (edge-aligned: on for ``|d| T`` at the start of each PWM period), the low side stays on.
  A negative duty (reverse torque) swaps the high and low phase.
* three-leg (FOC): every leg switches complementarily, centre-aligned, at duty ``d_x``; the
  duties come from space-vector modulation, implemented as sine-triangle with min-max
  zero-sequence injection (the two are the same switching pattern), linear up to a
  phase-voltage amplitude of ``Vdc / sqrt(3)``, scaled down (angle kept) beyond it.
  No dead time.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit, jit_inline

__all__ = ["HIGH", "LOW", "solve_legs", "six_step_legs", "svpwm_duties", "svpwm"]

#: High (positive) and low (negative) phase per Hall sector for positive torque.
HIGH = (0, 0, 1, 1, 2, 2)
LOW = (1, 2, 2, 0, 0, 1)

#: Leg command codes for six-step: high side on, off, or duty-averaged.
PH_ON, PH_OFF, PH_AVG = 1, 0, 2
_ONE_THIRD = 1.0 / 3.0  # a multiply: x / 3.0 would compile to a division


@jit
def six_step_legs(sector, duty, phase, Vdc):
    """Leg commands of six-step H-PWM/L-ON in Hall ``sector`` (0..5) for signed ``duty``.

    ``phase`` is ``PH_ON`` / ``PH_OFF`` (switching) or ``PH_AVG`` (average fidelity);
    ``Vdc`` the DC-link voltage (V).
    Returns ``(c_a, c_b, c_c, v_a, v_b, v_c)``: 1 for a driven leg (0 both switches off)
    and the driven legs' voltages (V).
    """
    hi = HIGH[sector]
    lo = LOW[sector]
    if duty < 0.0:
        hi, lo = lo, hi
    vhi = 0.0
    chi = 0
    if phase == PH_ON:
        chi = 1
        vhi = Vdc
    elif phase == PH_AVG:
        chi = 1
        vhi = abs(duty) * Vdc
    c0 = chi if hi == 0 else (1 if lo == 0 else 0)
    c1 = chi if hi == 1 else (1 if lo == 1 else 0)
    c2 = chi if hi == 2 else (1 if lo == 2 else 0)
    return (
        c0,
        c1,
        c2,
        (vhi if hi == 0 else 0.0),
        (vhi if hi == 1 else 0.0),
        (vhi if hi == 2 else 0.0),
    )


@jit
def _leg(c, cv, i, Vdc):
    """(connected, voltage, diode) of one leg from its command and current."""
    if c == 1:
        return 1, cv, 0
    if i > 0.0:
        return 1, 0.0, 1
    if i < 0.0:
        return 1, Vdc, -1
    return 0, 0.0, 0


@jit
def _clamp(vfloat, Vdc):
    """Diode that clamps a floating terminal at ``vfloat`` (V): (voltage, diode)."""
    if vfloat < 0.0:
        return 0.0, 1
    return Vdc, -1


@jit
def _violation(vf, Vdc):
    """How far a floating terminal voltage lies outside [0, Vdc] (V; <= 0 inside)."""
    return max(-vf, vf - Vdc)


@jit_inline
def solve_legs(c0, c1, c2, cv0, cv1, cv2, i0, i1, i2, e0, e1, e2, Vdc):
    """Terminal voltages and current-driving voltages of one interval.

    Parameters
    ----------
    c0, c1, c2 : int
        Leg commands: 1 driven at ``cv`` (V), 0 both switches off.
    cv0, cv1, cv2 : float
        Voltages of the driven legs from the minus rail (V).
    i0, i1, i2 : float
        Phase currents at the start of the interval (A).
    e0, e1, e2 : float
        Back-EMF frozen over the interval (V).
    Vdc : float
        DC-link voltage (V).

    Returns
    -------
    tuple
        ``(n0, n1, n2, v0, v1, v2, d0, d1, d2, u0, u1, u2, vn)``: ``n`` 1 where the terminal
        voltage ``v`` (V) is known (driven or diode-clamped), ``d`` 0 for a driven leg, +1
        for a diode that needs ``i > 0`` (clamped at 0), -1 for one that needs ``i < 0``
        (clamped at ``Vdc``); ``u_x = v_x - v_n - e_x`` (V) so that
        ``Ls di_x/dt = u_x - R i_x``; ``vn`` the star-point voltage (V): a floating
        terminal sits at ``e_x + v_n``.
    """
    n0, v0, d0 = _leg(c0, cv0, i0, Vdc)
    n1, v1, d1 = _leg(c1, cv1, i1, Vdc)
    n2, v2, d2 = _leg(c2, cv2, i2, Vdc)
    vn = 0.0
    if n0 + n1 + n2 == 0:
        # all open; conduction starts only if the EMF spread exceeds Vdc.  Handled before
        # the loop, not in it: there the compiler evaluated this case on every call
        emax = max(e0, max(e1, e2))
        emin = min(e0, min(e1, e2))
        vn = 0.5 * Vdc - 0.5 * (emax + emin)
        if emax - emin <= Vdc:
            return n0, n1, n2, v0, v1, v2, d0, d1, d2, 0.0, 0.0, 0.0, vn
        hi = 0 if e0 == emax else (1 if e1 == emax else 2)
        lo = 0 if e0 == emin else (1 if e1 == emin else 2)
        for x, vx, dx in ((hi, Vdc, -1), (lo, 0.0, 1)):
            if x == 0:
                n0, v0, d0 = 1, vx, dx
            elif x == 1:
                n1, v1, d1 = 1, vx, dx
            else:
                n2, v2, d2 = 1, vx, dx
    for _ in range(4):
        n = n0 + n1 + n2
        if n == 3:
            vn = (v0 + v1 + v2 - e0 - e1 - e2) * _ONE_THIRD
            return n0, n1, n2, v0, v1, v2, d0, d1, d2, v0 - vn - e0, v1 - vn - e1, v2 - vn - e2, vn
        if n == 2:
            if n0 == 0:
                vn = 0.5 * (v1 + v2 - e1 - e2)
                if _violation(e0 + vn, Vdc) > 0.0:
                    v0, d0 = _clamp(e0 + vn, Vdc)
                    n0 = 1
                    continue
                ux = 0.5 * (v1 - v2 - e1 + e2)
                return n0, n1, n2, v0, v1, v2, d0, d1, d2, 0.0, ux, -ux, vn
            if n1 == 0:
                vn = 0.5 * (v0 + v2 - e0 - e2)
                if _violation(e1 + vn, Vdc) > 0.0:
                    v1, d1 = _clamp(e1 + vn, Vdc)
                    n1 = 1
                    continue
                ux = 0.5 * (v0 - v2 - e0 + e2)
                return n0, n1, n2, v0, v1, v2, d0, d1, d2, ux, 0.0, -ux, vn
            vn = 0.5 * (v0 + v1 - e0 - e1)
            if _violation(e2 + vn, Vdc) > 0.0:
                v2, d2 = _clamp(e2 + vn, Vdc)
                n2 = 1
                continue
            ux = 0.5 * (v0 - v1 - e0 + e1)
            return n0, n1, n2, v0, v1, v2, d0, d1, d2, ux, -ux, 0.0, vn
        if n == 1:
            if n0 == 1:
                vn = v0 - e0
            elif n1 == 1:
                vn = v1 - e1
            else:
                vn = v2 - e2
            q0 = _violation(e0 + vn, Vdc) if n0 == 0 else 0.0
            q1 = _violation(e1 + vn, Vdc) if n1 == 0 else 0.0
            q2 = _violation(e2 + vn, Vdc) if n2 == 0 else 0.0
            if q0 <= 0.0 and q1 <= 0.0 and q2 <= 0.0:
                return n0, n1, n2, v0, v1, v2, d0, d1, d2, 0.0, 0.0, 0.0, vn
            if q0 >= q1 and q0 >= q2:
                v0, d0 = _clamp(e0 + vn, Vdc)
                n0 = 1
            elif q1 >= q2:
                v1, d1 = _clamp(e1 + vn, Vdc)
                n1 = 1
            else:
                v2, d2 = _clamp(e2 + vn, Vdc)
                n2 = 1
            continue
    return n0, n1, n2, v0, v1, v2, d0, d1, d2, 0.0, 0.0, 0.0, vn


@jit
def svpwm_duties(va, vb, vc, Vdc):
    """Leg duties (0..1) for phase-voltage references va, vb, vc (V) from a DC link Vdc (V).

    Min-max zero-sequence injection (equivalent to space-vector PWM); beyond the linear
    range the references are scaled down together, keeping the voltage angle.
    Returns ``(d_a, d_b, d_c)``.
    """
    vmax = max(va, max(vb, vc))
    vmin = min(va, min(vb, vc))
    spread = vmax - vmin
    scale = 1.0
    if spread > Vdc:
        scale = Vdc / spread
    v0 = -0.5 * (vmax + vmin)
    da = min(1.0, max(0.0, 0.5 + scale * (va + v0) / Vdc))
    db = min(1.0, max(0.0, 0.5 + scale * (vb + v0) / Vdc))
    dc = min(1.0, max(0.0, 0.5 + scale * (vc + v0) / Vdc))
    return da, db, dc


def svpwm(v_alpha, v_beta, Vdc):
    """Leg duties (-) for a stationary-frame voltage vector (V); vectorised helper.

    Parameters
    ----------
    v_alpha, v_beta : array_like
        Amplitude-invariant Clarke components of the phase-voltage reference (V).
    Vdc : float
        DC-link voltage (V).

    Returns
    -------
    numpy.ndarray
        Duties of legs a, b, c, shape ``(..., 3)``.
    """
    va = np.asarray(v_alpha, dtype=float)
    vb_ = np.asarray(v_beta, dtype=float)
    a = va
    b = -0.5 * va + 0.5 * math.sqrt(3.0) * vb_
    c = -0.5 * va - 0.5 * math.sqrt(3.0) * vb_
    out = np.empty(np.broadcast(a, b).shape + (3,))
    flat = out.reshape(-1, 3)
    for k, (x, y, z) in enumerate(zip(a.ravel(), b.ravel(), c.ravel(), strict=True)):
        flat[k] = svpwm_duties(float(x), float(y), float(z), float(Vdc))
    return out
