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

For the kernel: the star point is written once (:func:`star_point`); :func:`solve_legs`
finds which legs conduct over an interval and their voltages, :func:`shift_emf` moves
that solution with the back-EMF, :func:`diode_off` ends a freewheeling current;
:func:`six_step_schedule` and :func:`svpwm_edges` / :func:`svpwm_sub_period` cut a PWM
period into sub-periods of fixed leg state.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit, jit_inline

__all__ = [
    "HIGH",
    "LOW",
    "diode_off",
    "shift_emf",
    "six_step_legs",
    "six_step_schedule",
    "solve_legs",
    "star_point",
    "star_point_driven",
    "svpwm",
    "svpwm_duties",
    "svpwm_edges",
    "svpwm_sub_period",
    "terminal_voltages",
]

#: High (positive) and low (negative) phase per Hall sector for positive torque.
HIGH = (0, 0, 1, 1, 2, 2)
LOW = (1, 2, 2, 0, 0, 1)

#: Leg command codes for six-step: high side on, off, or duty-averaged.
PH_ON, PH_OFF, PH_AVG = 1, 0, 2
_ONE_THIRD = 1.0 / 3.0  # a multiply: x / 3.0 would compile to a division


@jit
def six_step_legs(sector, duty, phase, Vdc):
    """Leg commands of six-step H-PWM/L-ON in a Hall sector.

    The ``HIGH`` phase of the sector is chopped, the ``LOW`` one stays on, the third is
    off; a negative duty swaps high and low (reverse torque).

    Parameters
    ----------
    sector : int
        Hall sector 0..5.
    duty : float
        Signed duty (-), -1..1.
    phase : int
        ``PH_ON`` / ``PH_OFF`` (switching, high side on or off) or ``PH_AVG`` (average
        fidelity: the high leg at ``|duty| Vdc``).
    Vdc : float
        DC-link voltage (V).

    Returns
    -------
    tuple
        ``(c, cv)``: per leg 1 driven / 0 both switches off, and the driven legs'
        voltages (V).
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
    return (c0, c1, c2), (
        (vhi if hi == 0 else 0.0),
        (vhi if hi == 1 else 0.0),
        (vhi if hi == 2 else 0.0),
    )


@jit_inline
def six_step_schedule(duty, T, tres, average):
    """One PWM period of six-step as sub-periods of fixed leg commands.

    Edge-aligned H-PWM: ``PH_ON`` for ``|duty| T``, then ``PH_OFF`` to ``T``; average
    fidelity one ``PH_AVG`` sub-period.

    Parameters
    ----------
    duty : float
        Signed duty (-), -1..1.
    T : float
        PWM period (s).
    tres : float
        Time resolution (s): shorter sub-periods are left out.
    average : bool
        Average fidelity.

    Returns
    -------
    tuple
        ``(n, ends, phases)``: the number of sub-periods and, as pairs, their ends (s
        from the period's start) and phases.
    """
    if average:
        return 1, (T, T), (PH_AVG, PH_AVG)
    ton = abs(duty) * T
    if ton > tres:
        return (2 if T - ton > tres else 1), (ton, T), (PH_ON, PH_OFF)
    return (1 if T - ton > tres else 0), (T, T), (PH_OFF, PH_OFF)


@jit_inline
def _sort3(a, b, c):
    """``a``, ``b``, ``c`` in ascending order."""
    if a > b:
        a, b = b, a
    if b > c:
        b, c = c, b
    if a > b:
        a, b = b, a
    return a, b, c


@jit_inline
def svpwm_edges(d, T):
    """The switching instants of one period of centre-aligned PWM, in time order.

    Leg x is at ``Vdc`` on ``[T (1 - d_x)/2, T (1 + d_x)/2]``: every rising edge comes
    before ``T/2``, every falling one after.

    Parameters
    ----------
    d : (float, float, float)
        Leg duties (-), 0..1 (:func:`svpwm_duties`).
    T : float
        PWM period (s).

    Returns
    -------
    tuple
        The three rising edges, the three falling ones and ``T`` (s).
    """
    r = _sort3(0.5 * T * (1.0 - d[0]), 0.5 * T * (1.0 - d[1]), 0.5 * T * (1.0 - d[2]))
    f = _sort3(0.5 * T * (1.0 + d[0]), 0.5 * T * (1.0 + d[1]), 0.5 * T * (1.0 + d[2]))
    return r[0], r[1], r[2], f[0], f[1], f[2], T


@jit_inline
def svpwm_sub_period(edges, d, Vdc, T, tres, n_win, t_win, it):
    """The next sub-period of fixed leg voltages in a period of centre-aligned PWM.

    The breakpoints are the PWM edges and the back-EMF windows' edges in time order; a
    gap of up to ``tres`` between two is left to the next sub-period.

    Parameters
    ----------
    edges : tuple of 7 float
        The PWM edges of :func:`svpwm_edges` (s).
    d : (float, float, float)
        Leg duties (-).
    Vdc : float
        DC-link voltage (V).
    T, tres : float
        PWM period and time resolution (s).
    n_win : int
        Back-EMF windows per period: ``n_win - 1`` extra breakpoints ``j t_win``.
    t_win : float
        Window length (s).
    it : tuple
        ``(ie, jw, lo)``: the edges and windows passed and the last breakpoint (s);
        ``(0, 1, 0.0)`` at the period's start.

    Returns
    -------
    tuple
        ``(found, end, cv, it)``: the sub-period's end (s) and leg voltages (V, from the
        duties at its middle); ``found`` is False after the last.
    """
    ie, jw, lo = it
    while True:
        tw = jw * t_win if jw < n_win else math.inf
        if ie < 7 and edges[ie] <= tw:
            hi = edges[ie]
            ie += 1
        elif jw < n_win:
            hi = tw
            jw += 1
        else:
            return False, T, (0.0, 0.0, 0.0), (ie, jw, lo)
        if hi - lo > tres:
            mid = 0.5 * (lo + hi)
            cv = (
                Vdc if abs(mid - 0.5 * T) < 0.5 * T * d[0] else 0.0,
                Vdc if abs(mid - 0.5 * T) < 0.5 * T * d[1] else 0.0,
                Vdc if abs(mid - 0.5 * T) < 0.5 * T * d[2] else 0.0,
            )
            return True, hi, cv, (ie, jw, hi)
        lo = hi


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


@jit
def star_point(v, e, n):
    """The star-point voltage of the phases that conduct.

    Summed over the conducting phases, whose currents sum to zero, the phase equations
    ``v_xN = R i_x + Ls di_x/dt + e_x + v_n`` leave ``v_n = (sum v_xN - sum e_x) /
    (number conducting)``; a phase without current floats at ``e_x + v_n``.

    Parameters
    ----------
    v : (float, float, float)
        Terminal voltages from the minus rail (V), of the conducting phases.
    e : (float, float, float)
        Back-EMF (V).
    n : (int, int, int)
        1 for a conducting phase.

    Returns
    -------
    float
        ``v_n`` (V); 0 when none conducts (not defined).
    """
    n0, n1, n2 = n
    nn = n0 + n1 + n2
    if nn == 3:
        return (v[0] + v[1] + v[2] - e[0] - e[1] - e[2]) * _ONE_THIRD
    if nn == 2:
        if n0 == 0:
            return 0.5 * (v[1] + v[2] - e[1] - e[2])
        if n1 == 0:
            return 0.5 * (v[0] + v[2] - e[0] - e[2])
        return 0.5 * (v[0] + v[1] - e[0] - e[1])
    if nn == 1:
        return v[0] - e[0] if n0 == 1 else (v[1] - e[1] if n1 == 1 else v[2] - e[2])
    return 0.0


@jit_inline
def star_point_driven(v, e_mean):
    """:func:`star_point` with every phase conducting and the back-EMF's mean known:
    ``v_n = (v_aN + v_bN + v_cN)/3 - e_mean``. The same law, rounded differently: for
    FOC's windows, whose back-EMF mean is taken once per window.

    Parameters
    ----------
    v : (float, float, float)
        Terminal voltages (V).
    e_mean : float
        Mean of the three back-EMFs (V).
    """
    return (v[0] + v[1] + v[2]) * _ONE_THIRD - e_mean


@jit_inline
def solve_legs(c, cv, i, e, Vdc):
    """Which legs conduct over an interval, their terminal voltages and the star point.

    A driven leg sits at its voltage; an off leg with current freewheels through the
    diode its current's sign opens (at 0 for ``i > 0``, ``Vdc`` for ``i < 0``); an off
    leg without current floats at ``e_x + v_n`` (:func:`star_point`) until that leaves
    ``[0, Vdc]``, where its diode clamps it and current starts (the farthest outside
    first, then the star point again).

    Parameters
    ----------
    c : (int, int, int)
        Leg commands: 1 driven at ``cv``, 0 both switches off.
    cv : (float, float, float)
        Voltages of the driven legs from the minus rail (V).
    i : (float, float, float)
        Phase currents at the start of the interval (A).
    e : (float, float, float)
        Back-EMF frozen over the interval (V).
    Vdc : float
        DC-link voltage (V).

    Returns
    -------
    tuple
        ``(n, v, d, u, vn)``, triples but ``vn``: ``n`` 1 where the terminal voltage
        ``v`` (V) is known (driven or diode-clamped), ``d`` 0 for a driven leg, +1 for a
        diode that needs ``i > 0`` (clamped at 0), -1 for one that needs ``i < 0``
        (clamped at ``Vdc``); ``u_x = v_x - v_n - e_x`` (V) so that
        ``Ls di_x/dt = u_x - R i_x``; ``vn`` the star-point voltage (V): a floating
        terminal sits at ``e_x + v_n``.
    """
    e0, e1, e2 = e
    n0, v0, d0 = _leg(c[0], cv[0], i[0], Vdc)
    n1, v1, d1 = _leg(c[1], cv[1], i[1], Vdc)
    n2, v2, d2 = _leg(c[2], cv[2], i[2], Vdc)
    if n0 + n1 + n2 == 0:
        # all open: the star point midway, conduction only if the EMF spread exceeds
        # Vdc (handled before the loop, not in it: there the compiler evaluated this
        # case on every call)
        emax = max(e0, max(e1, e2))
        emin = min(e0, min(e1, e2))
        vn = 0.5 * Vdc - 0.5 * (emax + emin)
        if emax - emin <= Vdc:
            return (n0, n1, n2), (v0, v1, v2), (d0, d1, d2), (0.0, 0.0, 0.0), vn
        hi = 0 if e0 == emax else (1 if e1 == emax else 2)
        lo = 0 if e0 == emin else (1 if e1 == emin else 2)
        for x, vx, dx in ((hi, Vdc, -1), (lo, 0.0, 1)):
            if x == 0:
                n0, v0, d0 = 1, vx, dx
            elif x == 1:
                n1, v1, d1 = 1, vx, dx
            else:
                n2, v2, d2 = 1, vx, dx
    # one case per number of conducting phases (the star point's pattern a constant in
    # each, so its law compiles to the one formula); each pass clamps one more terminal
    for _ in range(3):
        n = (n0, n1, n2)
        v = (v0, v1, v2)
        d = (d0, d1, d2)
        nn = n0 + n1 + n2
        if nn == 3:  # every phase conducts: u_x = v_x - v_n - e_x
            vn = star_point(v, e, (1, 1, 1))
            return n, v, d, (v0 - vn - e0, v1 - vn - e1, v2 - vn - e2), vn
        if nn == 2:
            # the open phase floats at e_x + v_n, unless that leaves the rails: clamped;
            # the two conducting ones carry equal and opposite currents
            if n0 == 0:
                vn = star_point(v, e, (0, 1, 1))
                if _violation(e0 + vn, Vdc) > 0.0:
                    v0, d0 = _clamp(e0 + vn, Vdc)
                    n0 = 1
                    continue
                ux = 0.5 * (v1 - v2 - e1 + e2)
                return n, v, d, (0.0, ux, -ux), vn
            if n1 == 0:
                vn = star_point(v, e, (1, 0, 1))
                if _violation(e1 + vn, Vdc) > 0.0:
                    v1, d1 = _clamp(e1 + vn, Vdc)
                    n1 = 1
                    continue
                ux = 0.5 * (v0 - v2 - e0 + e2)
                return n, v, d, (ux, 0.0, -ux), vn
            vn = star_point(v, e, (1, 1, 0))
            if _violation(e2 + vn, Vdc) > 0.0:
                v2, d2 = _clamp(e2 + vn, Vdc)
                n2 = 1
                continue
            ux = 0.5 * (v0 - v1 - e0 + e1)
            return n, v, d, (ux, -ux, 0.0), vn
        # one phase conducts (no current path): the two open terminals float; the one
        # farther outside the rails is clamped first
        vn = star_point(v, e, n)
        q0 = _violation(e0 + vn, Vdc) if n0 == 0 else 0.0
        q1 = _violation(e1 + vn, Vdc) if n1 == 0 else 0.0
        q2 = _violation(e2 + vn, Vdc) if n2 == 0 else 0.0
        if q0 <= 0.0 and q1 <= 0.0 and q2 <= 0.0:
            return n, v, d, (0.0, 0.0, 0.0), vn
        if q0 >= q1 and q0 >= q2:
            v0, d0 = _clamp(e0 + vn, Vdc)
            n0 = 1
        elif q1 >= q2:
            v1, d1 = _clamp(e1 + vn, Vdc)
            n1 = 1
        else:
            v2, d2 = _clamp(e2 + vn, Vdc)
            n2 = 1
    return (n0, n1, n2), (v0, v1, v2), (d0, d1, d2), (0.0, 0.0, 0.0), 0.0  # (not reached)


@jit_inline
def terminal_voltages(n, v, e, vn):
    """The terminal voltages from the minus rail (V): known where a leg conducts,
    ``e_x + v_n`` on a floating terminal (no current: the phase drops nothing).

    Parameters
    ----------
    n : (int, int, int)
        1 where the terminal voltage is known (:func:`solve_legs`).
    v, e : (float, float, float)
        Known terminal voltages and back-EMF (V).
    vn : float
        Star-point voltage (V).
    """
    return (v[0] if n[0] == 1 else e[0] + vn, v[1] if n[1] == 1 else e[1] + vn,
            v[2] if n[2] == 1 else e[2] + vn)  # fmt: skip


@jit_inline
def shift_emf(n, e, u, vn, f, de):
    """The solution of :func:`solve_legs` after the back-EMF moves by ``de f`` on the
    same conducting legs.

    :func:`star_point` is affine in the EMF: ``v_n`` falls by ``de`` times the mean of
    ``f`` over the conducting phases, and each conducting ``u_x = v_x - v_n - e_x`` by
    ``de (f_x - mean)``.

    Parameters
    ----------
    n : (int, int, int)
        1 for a conducting phase.
    e, u : (float, float, float)
        Back-EMF and driving voltages (V) of the solution.
    vn : float
        Its star-point voltage (V).
    f : (float, float, float)
        Direction of the move: the shapes (-).
    de : float
        Size of the move (V).

    Returns
    -------
    tuple
        The new ``(e, u, vn)`` (V).
    """
    n0, n1, n2 = n
    fa, fb, fc = f
    u0, u1, u2 = u
    e = (e[0] + de * fa, e[1] + de * fb, e[2] + de * fc)
    nn = n0 + n1 + n2
    if nn > 0:
        fm = (n0 * fa + n1 * fb + n2 * fc) * (1.0 if nn == 1 else (0.5 if nn == 2 else _ONE_THIRD))
        vn -= de * fm
        u0 -= n0 * de * (fa - fm)
        u1 -= n1 * de * (fb - fm)
        u2 -= n2 * de * (fc - fm)
    return e, (u0, u1, u2), vn


@jit_inline
def diode_off(i, x):
    """The phase currents once a freewheeling diode has turned off.

    Its phase's current is made exactly zero; what the sum then lacks of zero
    (round-off) goes to the largest current, and a phase left with a round-off current
    (below 1e-12 A) is zero as well.

    Parameters
    ----------
    i : (float, float, float)
        Currents at the diode's zero (A).
    x : int
        The phase whose diode turned off.

    Returns
    -------
    tuple
        The currents (A).
    """
    i0, i1, i2 = i
    if x == 0:
        i0 = 0.0
    elif x == 1:
        i1 = 0.0
    else:
        i2 = 0.0
    r = i0 + i1 + i2
    if abs(i0) >= abs(i1) and abs(i0) >= abs(i2):
        i0 -= r
    elif abs(i1) >= abs(i2):
        i1 -= r
    else:
        i2 -= r
    if abs(i0) < 1e-12:
        i0 = 0.0
    if abs(i1) < 1e-12:
        i1 = 0.0
    if abs(i2) < 1e-12:
        i2 = 0.0
    r = i0 + i1 + i2
    if r != 0.0:
        if abs(i0) >= abs(i1) and abs(i0) >= abs(i2):
            i0 -= r
        elif abs(i1) >= abs(i2):
            i1 -= r
        else:
            i2 -= r
    return i0, i1, i2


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
