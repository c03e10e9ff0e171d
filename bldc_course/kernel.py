"""The compiled simulation kernel: motor + inverter + controller, a batch at a time.

One call simulates a batch of candidates (rows of ``gains``) that share the motor, the
drive, the load profile and the reference; ``numba.prange`` spreads the rows over the
cores, and each row runs exactly the same code as it would alone, so a batch result is
identical to simulating its rows one at a time.

Time is cut into control periods (one PWM period).  At the start of period ``k`` the
controller samples the plant and computes the command that the PWM applies in period
``k + 1`` (a one-sample computation delay, as on a microcontroller); in period ``k`` it
applies the command computed at ``k - 1``.  :func:`run_one` is the loop::

    for each control period k:
        sense, control          -> the command of period k + 1      (control.py)
        PWM schedule            -> sub-periods of fixed leg state   (inverter.py)
        for each sub-period, interval by interval up to its end:
            _propose            its length, six-step's legs for the Hall sector
            _freeze             the back-EMF frozen, the legs solved, the interval cut at
                                the first event (a diode current reaching zero, a Hall
                                edge)                               (inverter.py)
            _advance            the plant over it, in closed form   (plant.py)
            _sample, _record    the output samples inside it
            _end_of_interval    the state at its end, a diode turned off

The stages are inlined into one compiled loop (``jit_inline``) and pass scalars and
tuples (phase quantities as triples), never arrays: an array handed to an inlined stage
inside the loop costs an atomic reference count each time.  Where branches meet, the
currents, shapes and voltages are scalars, not triples: the order in which LLVM receives
a triple's elements decides which products it fuses into FMAs, and the scalars keep the
results identical to the bit with the kernel this one was restructured from.  The
measurements behind these choices are in ``benchmarks/README.md``.

Everything comes in as flat float arrays with the named indices below, so the kernel is
one compiled function for every scheme and fidelity.  :mod:`bldc_course.simulate` builds
them from the dataclasses; use that, not this module, from notebooks.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba

from . import control as ctl
from ._jit import jit, jit_inline, jit_parallel
from .inverter import (
    _ONE_THIRD,
    PH_OFF,
    diode_off,
    shift_emf,
    six_step_legs,
    six_step_schedule,
    solve_legs,
    star_point_driven,
    svpwm_duties,
    svpwm_edges,
    svpwm_sub_period,
    terminal_voltages,
)
from .plant import (
    advance,
    currents_at,
    diode_zero_time,
    emf_shape,
    hall_count,
    interval_integrals,
    mechanics,
    one_minus_exp,
    sector_of_count,
    sector_start,
    time_to_turn,
    trap_in_sector,
)

# the series' names in this module before they moved to plant.py (tests import them)
_one_minus_exp = one_minus_exp
_diode_zero_time = diode_zero_time

# ---- parameter vector P -------------------------------------------------------------
P_R, P_LS, P_KE, P_J, P_B, P_P, P_VDC, P_T = 0, 1, 2, 3, 4, 5, 6, 7
P_SHAPE, P_DTMAX, P_TRES, P_LOCKED, P_FID, P_SCHEME = 8, 9, 10, 11, 12, 13
P_TSTAT, P_DTOUT, P_W0, P_TH0, P_DIVERGE_I, P_DIVERGE_W = 14, 15, 16, 17, 18, 19
P_DTCORR = 20  # intervals longer than this (s) get the corrected freeze speed
N_P = 21

SCHEME_SIX_STEP, SCHEME_FOC = 0, 1

#: A first pass whose uncorrected solve puts a diode's zero below this fraction of the
#: interval skips the freeze-speed correction (see ``_pass_py``): the kernel passes again
#: over the shorter interval. Chosen by a refinement study (``benchmarks/README.md``).
_EARLY_CUT = 0.35

# ---- output channels, sampled every dt_out ------------------------------------------
CH_IA, CH_IB, CH_IC, CH_W, CH_TH, CH_TE, CH_TEM, CH_TE2 = 0, 1, 2, 3, 4, 5, 6, 7
CH_VA, CH_VB, CH_VC = 8, 9, 10
CH_REF, CH_WREF, CH_CMD, CH_ID, CH_IQ, CH_IQREF, CH_SECTOR = 11, 12, 13, 14, 15, 16, 17
N_CH = 18
CHANNELS = (
    "ia ib ic omega theta_m torque torque_mean torque_sq_mean va vb vc "
    "theta_ref omega_ref command id iq iq_ref sector"
).split()

# ---- per-candidate statistics over the window [t_stat, t_end] ----------------------
S_WINT, S_TEINT, S_TE2INT, S_IPEAK, S_TWIN, S_NINT, S_FAIL, S_TFAIL = 0, 1, 2, 3, 4, 5, 6, 7
N_S = 8

# ---- energies (J) over the whole run -------------------------------------------------
E_DC, E_CU, E_FR, E_LOAD, E_KIN0, E_KIN1, E_MAG0, E_MAG1, E_AIR = 0, 1, 2, 3, 4, 5, 6, 7, 8
N_E = 9

#: The run's constants, read from ``P`` once (SI units; ``inv_*`` are reciprocals, so
#: the loop multiplies instead of dividing). ``hall_events``: Hall edges cut intervals
#: (six-step, or the Hall speed sensor); ``six_trap``: six-step on a trapezoidal motor
#: (shapes linear inside a sector); ``freeze_win``: FOC switching without Hall events,
#: the back-EMF frozen once per window of ``t_win = T / n_win <= dt_max``; ``freeze``
#: the constants of ``_pass_py``.
Run = namedtuple(
    "Run",
    "R Ls ke J B p Vdc T shape dtmax dtcorr tres locked tstat dtout scheme fid tau lam "
    "beta inv_R inv_J inv_p inv_den i_diverge w_diverge n_win t_win inv_t_win "
    "hall_events six_trap freeze_win freeze",
)

#: Six-step's leg state: commands ``c`` (1 driven) and voltages ``cv`` (V) of the legs,
#: the Hall count ``m`` and sector they were set for, the sub-period's phase
#: (``PH_ON``/``PH_OFF``/``PH_AVG``), the phase they were set for (-1: set them again)
#: and the duty (-). FOC's ``cv`` are the sub-period's leg voltages.
Legs = namedtuple("Legs", "c cv m sector phase phase_set duty")

#: Running sums of one candidate: energies over the run (J) and integrals over the
#: statistics window (``w_int`` rad, ``te_int`` N m s, ``te2_int`` N^2 m^2 s, ``t_win``
#: s), the peak current (A) and the number of intervals.
Sums = namedtuple("Sums", "dc cu air fr load w_int te_int te2_int t_win i_peak n_int")


@jit_inline
def _constants(P, sensor):
    """The :data:`Run` constants of the parameter vector ``P`` and the controller's
    ``sensor`` settings (:func:`~bldc_course.control.sensors`)."""
    R = P[P_R]
    Ls = P[P_LS]
    ke = P[P_KE]
    J = P[P_J]
    B = P[P_B]
    p = P[P_P]
    Vdc = P[P_VDC]
    T = P[P_T]
    dtmax = P[P_DTMAX]
    dtcorr = P[P_DTCORR]
    scheme = int(P[P_SCHEME])
    shape = int(P[P_SHAPE])
    fid = int(P[P_FID])
    tau = Ls / R
    lam = 1.0 / tau
    beta = B / J
    inv_R = 1.0 / R
    inv_J = 1.0 / J
    n_win = max(1, int(math.ceil(T / dtmax - 1e-9)))
    t_win = T / n_win
    # (flags as names: a call this long with an inline condition does not compile)
    locked = P[P_LOCKED] > 0.5
    hall_events = scheme == SCHEME_SIX_STEP or sensor[1] == 2
    six_trap = scheme == SCHEME_SIX_STEP and shape == 0
    freeze_win = scheme == SCHEME_FOC and fid == 0 and not hall_events
    freeze = (p, ke, Vdc, dtcorr, lam, tau, inv_R, inv_J, beta)
    return Run(
        R, Ls, ke, J, B, p, Vdc, T, shape, dtmax, dtcorr, P[P_TRES], locked, P[P_TSTAT],
        P[P_DTOUT], scheme, fid, tau, lam, beta, inv_R, inv_J, 1.0 / p, 1.0 / (beta - lam),
        P[P_DIVERGE_I], P[P_DIVERGE_W], n_win, t_win, 1.0 / t_win, hall_events, six_trap,
        freeze_win, freeze,
    )  # fmt: skip


@jit_inline
def _diode_cut(d, i, u, inv_R, Eh, tau, hnew, ev, evx):
    """The first diode current to reach zero before ``hnew`` (s): ``(hnew, ev, evx)``
    cut to its zero time (event 1 on leg ``evx``), or as given when none does.

    ``d`` are the diode states of ``solve_legs``, ``i`` the start currents (A), ``u`` the
    driving voltages (V), ``Eh = exp(-h/tau)`` of the interval ``h`` the legs were solved
    for."""
    for x in range(3):
        dx = d[0] if x == 0 else (d[1] if x == 1 else d[2])
        ix = i[0] if x == 0 else (i[1] if x == 1 else i[2])
        ux = u[0] if x == 0 else (u[1] if x == 1 else u[2])
        if dx != 0 and ix != 0.0:
            ax = ux * inv_R
            # heading through zero within h (its value at h has the other sign)
            if ax * ix < 0.0 and (ax + (ix - ax) * Eh) * ix <= 0.0:
                ts = diode_zero_time(ix, ax, tau)
                if ts < hnew:
                    hnew = ts
                    ev = 1
                    evx = x
    return hnew, ev, evx


def _pass_py(h, h0, oneE0, w, acc, th, six_trap, sec_m, sector, shape, c, cv, i, locked,
             ts_hall, ev, evx, kc):  # fmt: skip
    """One pass over a proposed interval of length ``h`` (s): freeze the back-EMF, solve
    the legs, locate the first event.

    The shapes are frozen at the predicted mid-interval angle and the back-EMF at the
    predicted mid-interval speed (``w`` rad/s, ``acc`` rad/s^2, ``th`` electrical rad at
    the start), corrected on intervals over ``dtcorr`` (s) by the torque the interval
    ends with; then the legs ``c``, ``cv`` are solved for the currents ``i``
    (:func:`~bldc_course.inverter.solve_legs`) and the first diode zero or the Hall
    boundary (its time ``ts_hall`` (s) found before) inside ``h`` located. ``h0`` and
    ``oneE0`` are the interval as first proposed and its ``1 - exp(-h0/tau)``;
    ``ev``/``evx`` the event that cut a first pass (0 / -1 on the first). ``kc`` holds
    ``(p, ke, Vdc, dtcorr, lam, tau, inv_R, inv_J, beta)``.

    Returns ``(f, e, legs, hnew, ev, evx, Eh)``: the shapes (-) and back-EMF (V), the
    solution ``(n, v, d, u, vn)`` of ``solve_legs``, the interval up to the first event
    (s), the event (1 diode on leg ``evx``, 2 Hall) and ``exp(-h/tau)`` when a diode
    conducts (-1 otherwise).

    A first pass cut to below half of ``h`` skips the correction: the kernel passes
    again over the shorter interval (a diode's zero found on the uncorrected solve is
    trusted below ``_EARLY_CUT h``). One source, compiled twice: inlined for the first
    pass, called for the second.
    """
    p, ke, Vdc, dtcorr, lam, tau, inv_R, inv_J, beta = kc
    wm = w + 0.5 * h * acc
    thf = th + p * h * (0.5 * w + 0.125 * h * acc)
    if six_trap:  # linear inside the sector the legs were set for
        fa, fb, fc = trap_in_sector(thf, sec_m, sector)
    else:
        fa, fb, fc = emf_shape(thf, shape)
    f = (fa, fb, fc)
    e = (ke * wm * fa, ke * wm * fb, ke * wm * fc)
    n, v, d, u, vn = solve_legs(c, cv, i, e, Vdc)
    e0, e1, e2 = e
    u0, u1, u2 = u
    hnew = h
    Eh = -1.0
    diodes = d[0] != 0 or d[1] != 0 or d[2] != 0
    corrected = h > dtcorr and not locked
    oE = oneE0  # 1 - exp(-h/tau), for the diodes' check and the correction
    if h != h0 and (diodes or corrected):
        oE = one_minus_exp(h * lam)
    if diodes:
        Eh = 1.0 - oE
    if corrected and h == h0:
        # an event in the first half of h makes the kernel pass again
        if ts_hall < 0.5 * h:
            corrected = False
        elif diodes:
            hd, evd, evxd = _diode_cut(d, i, u, inv_R, Eh, tau, h, ev, evx)
            if hd < _EARLY_CUT * h:
                return f, e, (n, v, d, u, vn), hd, evd, evxd, Eh
    if corrected:
        # the mean speed over h with the acceleration taken linear from acc to its value
        # at the end of this solve is w + h (acc / 3 + acc_end / 6): the freeze speed
        # moves by h (acc_end - acc) / 6, on the legs of this solve
        fu = (f[0] * u[0] + f[1] * u[1] + f[2] * u[2]) * inv_R
        dte = ke * oE * (fu - (f[0] * i[0] + f[1] * i[1] + f[2] * i[2]))
        dke = ke * h * (dte * inv_J - beta * h * acc) * (1.0 / 6.0)
        e, u, vn = shift_emf(n, (e0, e1, e2), (u0, u1, u2), vn, f, dke)
        e0, e1, e2 = e
        u0, u1, u2 = u
    e = (e0, e1, e2)
    u = (u0, u1, u2)
    if diodes:
        hnew, ev, evx = _diode_cut(d, i, u, inv_R, Eh, tau, hnew, ev, evx)
    if ts_hall < hnew:
        hnew = ts_hall
        ev = 2
        evx = -1
    return f, e, (n, v, d, u, vn), hnew, ev, evx, Eh


_interval_pass = jit_inline(_pass_py)
_interval_pass_again = jit(_pass_py)


@jit_inline
def _hall_boundary(rc, th, w, acc, m0, direction, h):
    """The next Hall boundary (electrical rad) in the direction of motion and the time
    (s) to reach it; inf when it lies beyond ``h (|p w| + |p acc| h / 2)``, the angle
    turned in ``h`` (s) at most."""
    if direction > 0.0:
        thb = sector_start(m0 + 1.0)
        dist = thb - th
    else:
        thb = sector_start(m0)
        dist = th - thb
    pw = rc.p * w * direction
    pa = rc.p * acc * direction
    if h * (abs(pw) + 0.5 * abs(pa) * h) >= dist:
        return thb, time_to_turn(dist, pw, pa)
    return thb, math.inf


@jit_inline
def _window_emf(rc, k, t, w, th, acc, win):
    """FOC's back-EMF over its window (one per ``t_win`` of period ``k``), frozen at the
    window's predicted middle from the speed ``w`` (rad/s), angle ``th`` (rad) and
    acceleration ``acc`` (rad/s^2) at ``t`` (s): ``(window, f, e, mean e)``, kept while
    ``t`` stays in window ``win[0]``."""
    T = rc.T
    wj = int(math.floor((t - k * T) * rc.inv_t_win + 1e-6))
    if wj == win[0]:
        return win
    sm = k * T + (wj + 0.5) * rc.t_win - t
    wm = w + sm * acc
    f = emf_shape(th + rc.p * sm * (w + 0.5 * sm * acc), rc.shape)
    e = (rc.ke * wm * f[0], rc.ke * wm * f[1], rc.ke * wm * f[2])
    return wj, f, e, (e[0] + e[1] + e[2]) * _ONE_THIRD


@jit_inline
def _propose(rc, t, t_end, w, th, acc, legs):
    """The next interval as first proposed: ``h`` up to ``dt_max`` and the sub-period's
    end ``t_end`` (s), the direction of motion, ``1 - exp(-h/tau)``, the Hall count; and
    six-step's legs, set again only at a commutation, a new duty or a new sub-period.
    Returns ``(h, direction, oneE, m, legs)``."""
    h = min(t_end - t, rc.dtmax)
    direction = 0.0
    if w > 0.0 or (w == 0.0 and acc > 0.0):
        direction = 1.0
    elif w < 0.0 or (w == 0.0 and acc < 0.0):
        direction = -1.0
    # the diode check and the advance share it (an event cut recomputes it)
    oneE0 = one_minus_exp(h * rc.lam)
    m0 = hall_count(th, direction) if rc.hall_events else 0.0
    c, cv, m, sector, phase, phase_set, duty = legs
    if rc.scheme == SCHEME_SIX_STEP:
        if m0 != m:
            m = m0
            sector = sector_of_count(m0)
            phase_set = -1
        if phase != phase_set:
            phase_set = phase
            c, cv = six_step_legs(sector, duty, phase, rc.Vdc)
    return h, direction, oneE0, m0, Legs(c, cv, m, sector, phase, phase_set, duty)


@jit_inline
def _freeze(rc, t, t_end, h0, oneE0, i, w, th, acc, m0, direction, legs, win):
    """The back-EMF frozen over the interval proposed from ``t`` (s), the legs solved for
    it, the interval cut at its first event.

    FOC's window: every leg driven, no events, the window's back-EMF. Otherwise the
    passes of ``_pass_py``: a second one over an interval cut to below half of ``h0``.
    Returns ``(h, f, e, n, v, u, vn, ev, evx, Eh, hE, thb, direction)``: the interval
    (s), shapes (-), back-EMF, legs and star point (V) as ``solve_legs``, the event (1
    diode on leg ``evx``, 2 Hall boundary ``thb``), ``exp(-hE/tau)`` of the last pass's
    interval ``hE`` when a diode conducts (-1 otherwise), the direction of motion.
    """
    h = h0
    ev = 0
    evx = -1
    thb = 0.0
    Eh = -1.0
    hE = 0.0
    if rc.freeze_win:
        h = t_end - t
        fa, fb, fc = win[1]
        e0, e1, e2 = win[2]
        n0 = n1 = n2 = 1
        v0, v1, v2 = legs.cv
        vn = star_point_driven((v0, v1, v2), win[3])
        u0 = v0 - vn - e0
        u1 = v1 - vn - e1
        u2 = v2 - vn - e2
    else:
        # the next Hall boundary, found before the passes (neither changes it)
        ts_hall = math.inf
        if rc.hall_events and direction != 0.0 and not rc.locked:
            thb, ts_hall = _hall_boundary(rc, th, w, acc, m0, direction, h)
        f, e, legsol, hnew, ev, evx, Eh = _interval_pass(
            h, h0, oneE0, w, acc, th, rc.six_trap, legs.m, legs.sector, rc.shape, legs.c,
            legs.cv, i, rc.locked, ts_hall, ev, evx, rc.freeze,
        )  # fmt: skip
        hE = h
        if hnew < 0.5 * h:
            # freeze again for the shorter interval (a called function: its code stays off
            # the registers of the first pass; ``evx + 0``: typed as the literal -1, the
            # leg would make numba compile the whole pass a second time)
            hE = hnew
            f, e, legsol, hnew, ev, evx, Eh = _interval_pass_again(
                hnew, h0, oneE0, w, acc, th, rc.six_trap, legs.m, legs.sector, rc.shape,
                legs.c, legs.cv, i, rc.locked, ts_hall, ev, evx + 0, rc.freeze,
            )  # fmt: skip
        fa, fb, fc = f
        e0, e1, e2 = e
        (n0, n1, n2), (v0, v1, v2), d, (u0, u1, u2), vn = legsol
        h = hnew
    if h < rc.tres:
        h = rc.tres
    return (h, (fa, fb, fc), (e0, e1, e2), (n0, n1, n2), (v0, v1, v2), (u0, u1, u2), vn, ev,
            evx, Eh, hE, thb, direction)  # fmt: skip


@jit_inline
def _decay(rc, h, h0, oneE0, Eh, hE):
    """``(1 - exp(-h/tau), exp(-h/tau))`` of the interval, reusing the proposal's or the
    pass's when ``h`` is theirs."""
    if h == h0:
        return oneE0, 1.0 - oneE0
    if Eh >= 0.0 and h == hE and h * rc.lam > 1e-3:
        return 1.0 - Eh, Eh
    oneE = one_minus_exp(h * rc.lam)
    return oneE, 1.0 - oneE


@jit_inline
def _advance(rc, h0, oneE0, frozen, i, w, th, TLk, sums):
    """The plant over the interval of :func:`_freeze`, in closed form
    (:func:`~bldc_course.plant.advance`), and its energies added to ``sums``.

    ``h0``, ``oneE0`` the interval as proposed (:func:`_propose`); ``i``, ``w``, ``th``
    the currents (A), speed (rad/s) and electrical angle (rad) at its start; ``TLk`` the
    load (N m). Returns ``(sums, interval, event)``: ``interval = (h, E, th, w, sol,
    vterm, teint, te2int)`` for :func:`_sample` and :func:`_end_of_interval`, ``event
    = (ev, evx, thb, direction)``.
    """
    h, f, e, n, v, u, vn, ev, evx, Eh, hE, thb, direction = frozen
    oneE, E = _decay(rc, h, h0, oneE0, Eh, hE)
    m = (rc.ke, rc.inv_R, rc.inv_J, rc.beta, rc.lam, rc.inv_den, rc.locked)
    sol = advance(i, w, u, f, TLk, h, E, m)
    a, b, ti, dT, A0, C0, w1, wint = sol
    q, cu, teint, te2int = interval_integrals(a, b, ti, dT, h, rc.tau, oneE, oneE * (1.0 + E))
    fr = sums.fr
    load = sums.load
    if not rc.locked:
        # friction: integral of w^2 with w taken linear over the interval
        fr += rc.B * h * _ONE_THIRD * (w * w + w * w1 + w1 * w1)
        load += TLk * wint
    s = sums
    sums = Sums(
        s.dc + (v[0] * q[0] + v[1] * q[1] + v[2] * q[2]),  # v = 0 on a leg without current
        s.cu + rc.R * cu,
        s.air + (e[0] * q[0] + e[1] * q[1] + e[2] * q[2]),
        fr, load, s.w_int, s.te_int, s.te2_int, s.t_win, s.i_peak, s.n_int,
    )  # fmt: skip
    interval = (h, E, th, w, sol, terminal_voltages(n, v, e, vn), teint, te2int)
    return sums, interval, (ev, evx, thb, direction)


@jit_inline
def _bin_add(bins, ti, dT, tau, ds, E0, E1):
    """The torque bin integrals ``(integral Te, integral Te^2)`` plus a stretch of ``ds``
    (s) from ``E0`` to ``E1 = exp(-s/tau)`` of ``Te = ti + dT exp(-s/tau)``."""
    te = ti * ds + dT * tau * (E0 - E1)
    te2 = ti * ti * ds + 2.0 * ti * dT * tau * (E0 - E1) + dT * dT * 0.5 * tau * (E0 * E0 - E1 * E1)
    return bins[0] + te, bins[1] + te2


@jit_inline
def _sample(rc, t, n, s_prev, E_prev, bins, interval):
    """Output sample ``n`` (at ``n dt_out``) inside the interval from ``t`` (s).

    ``interval`` comes from :func:`_advance`; ``s_prev``, ``E_prev`` are the last
    sample's time in it (s) and decay, ``bins`` the torque bin integrals since. Returns
    ``(s, E_s, bins, values)`` with the values :func:`_record` writes.
    """
    h, E, th, w, sol, vterm, teint, te2int = interval
    a, b, ti, dT, A0, C0, w1, wint = sol
    s = min(max(n * rc.dtout - t, 0.0), h)
    wsmp = w1
    wis = wint
    if s >= h - 0.5 * rc.tres:
        # on the interval's end (to within t_res), where most samples fall: known
        s = h
        Es = E
    else:
        Es = 1.0 - one_minus_exp(s * rc.lam)
        if not rc.locked:
            wsmp, wis = mechanics(w, s, rc.beta, rc.lam, rc.inv_den, A0, C0, Es)
    bins = _bin_add(bins, ti, dT, rc.tau, s - s_prev, E_prev, Es)
    values = (currents_at(a, b, Es), wsmp, (th + rc.p * wis) * rc.inv_p, ti + dT * Es,
              bins[0] / rc.dtout, bins[1] / rc.dtout, vterm)  # fmt: skip
    return s, Es, bins, values


@jit_inline
def _bins_to_end(rc, bins, s_prev, E_prev, interval):
    """The torque bins carried on from the last sample at ``s_prev`` (s; 0: none in the
    interval, which the bins then get whole) to the end of the interval."""
    h, E, th, w, sol, vterm, teint, te2int = interval
    if s_prev == 0.0:
        return bins[0] + teint, bins[1] + te2int
    return _bin_add(bins, sol[2], sol[3], rc.tau, h - s_prev, E_prev, E)


@jit_inline
def _record(out, n, values, cs):
    """Write output sample ``n``: ``values = (i, w, theta_m, te, tm, tm2, v)``, the
    state, the torque's bin mean ``tm`` (N m) and mean square ``tm2`` over the last
    dt_out, the terminal voltages ``v`` (V); the references and the command from the
    controller state ``cs``. (d/q currents and the Hall sector are computed after the
    run.) Straight-line code: the compiler drops the reference count of ``out``."""
    i, w, theta_m, te, tm, tm2, v = values
    out[CH_IA, n] = i[0]
    out[CH_IB, n] = i[1]
    out[CH_IC, n] = i[2]
    out[CH_W, n] = w
    out[CH_TH, n] = theta_m
    out[CH_TE, n] = te
    out[CH_TEM, n] = tm
    # the closed-form bin integral of Te^2 can round below (bin mean)^2 when the torque
    # is ~0 (differences of ~1e-20): no bin has a negative variance (NaN stays NaN)
    out[CH_TE2, n] = tm * tm if (tm2 < tm * tm or tm != tm) else tm2
    out[CH_VA, n] = v[0]
    out[CH_VB, n] = v[1]
    out[CH_VC, n] = v[2]
    out[CH_REF, n] = cs[ctl.S_THETA_REF]
    out[CH_WREF, n] = cs[ctl.S_W_REF]
    out[CH_CMD, n] = cs[ctl.S_COMMAND]
    out[CH_IQREF, n] = cs[ctl.S_U_SPD]


@jit_inline
def _end_of_interval(rc, t, TLk, acc, interval, event, edges, sums):
    """The state at the end of the interval from ``t`` (s) of :func:`_advance`: the
    currents (a diode current that reached zero made exactly zero), speed, angle
    (snapped onto a Hall boundary that ended it) and the acceleration predictor; the
    Hall edges the controller sees; the window's statistics. Returns ``(t + h, i, w, th,
    acc, edges, sums)``."""
    h, E, th, w, sol, vterm, teint, te2int = interval
    a, b, ti, dT, A0, C0, w1, wint = sol
    ev, evx, thb, direction = event
    i0, i1, i2 = currents_at(a, b, E)
    if ev == 1:  # a diode current reached zero
        i0, i1, i2 = diode_off((i0, i1, i2), evx)
    w = w1
    th = th + rc.p * wint
    if not rc.locked:
        acc = (ti + dT * E - rc.B * w - TLk) * rc.inv_J
    if ev == 2:
        if abs(th - thb) < 1e-6:
            # located by a quadratic predictor: snap onto the sector boundary
            th = thb + 1e-9 * direction
        edges = (t + h, edges[0], direction)
    s = sums
    w_int, te_int, te2_int, t_win, i_peak = s.w_int, s.te_int, s.te2_int, s.t_win, s.i_peak
    if t >= rc.tstat - 0.5 * rc.tres:
        w_int += wint
        te_int += teint
        te2_int += te2int
        t_win += h
        i_peak = max(i_peak, max(abs(i0), max(abs(i1), abs(i2))))
    sums = Sums(s.dc, s.cu, s.air, s.fr, s.load, w_int, te_int, te2_int, t_win, i_peak,
                s.n_int + 1.0)  # fmt: skip
    return t + h, (i0, i1, i2), w, th, acc, edges, sums


@jit_inline
def _pwm_schedule(rc, cmd):
    """The PWM period of command ``cmd``: six-step's clipped duty and sub-periods
    (:func:`~bldc_course.inverter.six_step_schedule`), or the leg duties and edges of
    three-leg modulation (:func:`~bldc_course.inverter.svpwm_edges`)."""
    if rc.scheme == SCHEME_SIX_STEP:
        duty = min(1.0, max(-1.0, cmd[0]))
        n, ends, phases = six_step_schedule(duty, rc.T, rc.tres, rc.fid == 1)
        return duty, n, ends, phases, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    d = svpwm_duties(cmd[0], cmd[1], cmd[2], rc.Vdc)
    return 0.0, 0, (0.0, 0.0), (PH_OFF, PH_OFF), d, svpwm_edges(d, rc.T)


@jit_inline
def _next_sub_period(rc, sched, it):
    """The next sub-period of the PWM period ``sched`` (:func:`_pwm_schedule`):
    ``(found, end, phase, cv, it)``, its end (s from the period's start), six-step's
    leg phase, three-leg modulation's leg voltages (V); ``it`` the position in the
    period, ``(0, 1, 0.0)`` at its start."""
    duty, n, ends, phases, d, edges = sched
    j = it[0]
    if rc.scheme == SCHEME_SIX_STEP:
        if j >= n:
            return False, rc.T, PH_OFF, (0.0, 0.0, 0.0), it
        return True, ends[j], phases[j], (0.0, 0.0, 0.0), (j + 1, 0, 0.0)
    if rc.fid == 1:  # average: the duty-averaged voltages over the period
        cv = (d[0] * rc.Vdc, d[1] * rc.Vdc, d[2] * rc.Vdc)
        return j == 0, rc.T, PH_OFF, cv, (1, 0, 0.0)
    found, end, cv, it = svpwm_sub_period(edges, d, rc.Vdc, rc.T, rc.tres, rc.n_win, rc.t_win,
                                          it)  # fmt: skip
    return found, end, PH_OFF, cv, it


@jit_inline
def _sub_period_legs(rc, legs, phase, cv, duty):
    """The :data:`Legs` for a new sub-period: six-step's ``phase`` and ``duty`` (its legs
    are set on the next interval), FOC's leg voltages ``cv`` (V)."""
    if rc.scheme == SCHEME_FOC:
        return Legs(legs.c, cv, legs.m, legs.sector, phase, legs.phase_set, duty)
    return Legs(legs.c, legs.cv, legs.m, legs.sector, phase, legs.phase_set, duty)


@jit_inline
def _start(rc, P, c, g, sensor, TL, ref, out):
    """The state at t = 0: speed (rad/s) and electrical angle (rad) from ``P``, the
    currents zero; the controller state with open loop's command, which applies from
    the first period (closed loop: zero in period 0); output sample 0 on the reference
    the run starts on; the acceleration predictor (rad/s^2) and the load (N m).
    Returns ``(w, th, acc, TL_0, cs, cmd)``."""
    i = (0.0, 0.0, 0.0)
    w = P[P_W0]
    th = P[P_TH0] * rc.p
    cs = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    cmd = (0.0, 0.0, 0.0)
    if c[ctl.C_MODE] < 0.5:
        thm = ctl.encoder_angle(th / rc.p, sensor[0])
        cs, cmd = ctl.step(cs, c, rc.scheme, rc.T, rc.p, g, i, w, th, thm, ref[0], 0)
    _record(out, 0, (i, w, th / rc.p, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0)), cs)
    TLk = 0.0
    if TL.shape[0] > 0:
        out[CH_REF, 0] = ref[0]
        TLk = TL[0]
    acc = 0.0
    if not rc.locked:
        f0 = emf_shape(th, rc.shape)
        acc = (rc.ke * (f0[0] * i[0] + f0[1] * i[1] + f0[2] * i[2]) - rc.B * w - TLk) * rc.inv_J
    return w, th, acc, TLk, cs, cmd


@jit_inline
def _finish(out, nout, en, st, rc, sums, fail, t_fail, w0, w, i):
    """Hold the last sample to the end (a failed run: every array stays finite) and write
    the energies and statistics."""
    if nout > 0:
        for ch in range(N_CH):
            for n in range(nout, out.shape[1]):
                out[ch, n] = out[ch, nout - 1]
    for k in range(N_E):
        en[k] = 0.0
    en[E_KIN0] = 0.5 * rc.J * w0 * w0
    en[E_DC] = sums.dc
    en[E_CU] = sums.cu
    en[E_AIR] = sums.air
    en[E_FR] = sums.fr
    en[E_LOAD] = sums.load
    en[E_KIN1] = 0.5 * rc.J * w * w
    en[E_MAG1] = 0.5 * rc.Ls * (i[0] * i[0] + i[1] * i[1] + i[2] * i[2])
    st[S_WINT] = sums.w_int
    st[S_TEINT] = sums.te_int
    st[S_TE2INT] = sums.te2_int
    st[S_TWIN] = sums.t_win
    st[S_IPEAK] = sums.i_peak
    st[S_NINT] = sums.n_int
    st[S_FAIL] = 1.0 if fail else 0.0
    st[S_TFAIL] = t_fail


@jit
def run_one(P, cpar, gains, TL, ref, out, en, st):
    """Simulate one candidate over ``len(TL)`` control periods.

    Parameters
    ----------
    P : float64[N_P]
        Motor, drive and kernel settings (indices ``P_*``).
    cpar : float64[N_CPAR]
        Controller settings shared by the batch (see :mod:`bldc_course.control`).
    gains : float64[:]
        This candidate's gains / open-loop command.
    TL, ref : float64[n_periods]
        Load torque (N m) and position reference (mechanical rad) per control period.
    out : float64[N_CH, n_out]
        Output samples at times ``n * P[P_DTOUT]``, written in place, one row per channel.
    en : float64[N_E], st : float64[N_S]
        Energies and statistics, written in place.

    Returns
    -------
    int
        Number of output samples written before the end (or a divergence).
    """
    c = ctl.settings(cpar)
    sensor = ctl.sensors(c)
    rc = _constants(P, sensor)
    g = (gains[0], gains[1] if gains.shape[0] > 1 else 0.0, gains[2] if gains.shape[0] > 2 else 0.0)
    w, th, acc, TLk, cs, cmd = _start(rc, P, c, g, sensor, TL, ref, out)
    i0 = i1 = i2 = 0.0  # phase currents (A)
    sens = (w, th / rc.p)  # measured speed (rad/s), last encoder reading (rad)
    edges = (-1.0, -1.0, 0.0)  # the last two Hall edges (s) and the direction
    legs = Legs((1, 1, 1), (0.0, 0.0, 0.0), math.nan, 0, PH_OFF, -1, 0.0)
    sums = Sums(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    bins = (0.0, 0.0)  # torque bin integrals since the last sample
    nout = 1
    fail = False
    t = t_fail = 0.0
    cmd_next = cmd
    fixed = c[ctl.C_MODE] < 0.5 and rc.scheme == SCHEME_SIX_STEP  # one duty for the run
    n_per = TL.shape[0]
    for k in range(n_per):
        t = k * rc.T
        if k + 1 < n_per and not fixed:  # sample now, apply in period k + 1
            sens, thm = ctl.sense(sens, sensor, rc.T, rc.p, w, th, t, edges)
            cs, cmd_next = ctl.step(cs, c, rc.scheme, rc.T, rc.p, g, (i0, i1, i2), sens[0], th,
                                    thm, ref[k], k)  # fmt: skip
        sched = _pwm_schedule(rc, cmd)
        if not fixed:  # a new duty: six-step's legs set again
            legs = Legs(legs.c, legs.cv, legs.m, legs.sector, legs.phase, -1, legs.duty)
        # the predictor carries on from the last interval, with this period's load
        TLprev = TLk
        TLk = TL[k]
        if not rc.locked:
            acc += (TLprev - TLk) * rc.inv_J
        win = (-1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
        it = (0, 1, 0.0)
        while True:  # the sub-periods of fixed leg state
            more, end, phase, cv, it = _next_sub_period(rc, sched, it)
            if not more:
                break
            t_end = k * rc.T + end
            legs = _sub_period_legs(rc, legs, phase, cv, sched[0])
            if rc.freeze_win:
                win = _window_emf(rc, k, t, w, th, acc, win)
            while t_end - t > rc.tres:  # the intervals up to its end
                h0, direction, oneE0, m0, legs = _propose(rc, t, t_end, w, th, acc, legs)
                frozen = _freeze(rc, t, t_end, h0, oneE0, (i0, i1, i2), w, th, acc, m0,
                                 direction, legs, win)  # fmt: skip
                sums, iv, event = _advance(rc, h0, oneE0, frozen, (i0, i1, i2), w, th, TLk, sums)
                s_prev = 0.0
                E_prev = 1.0
                while nout < out.shape[1] and nout * rc.dtout <= t + iv[0] + 0.5 * rc.tres:
                    s_prev, E_prev, bins, values = _sample(rc, t, nout, s_prev, E_prev, bins, iv)
                    _record(out, nout, values, cs)
                    bins = (0.0, 0.0)
                    nout += 1
                bins = _bins_to_end(rc, bins, s_prev, E_prev, iv)
                t, (i0, i1, i2), w, th, acc, edges, sums = _end_of_interval(
                    rc, t, TLk, acc, iv, event, edges, sums
                )
                if not (abs(i0) + abs(i1) + abs(i2) < rc.i_diverge and abs(w) < rc.w_diverge):
                    fail = True
                    t_fail = t
                    break
            if fail:
                break
            t = t_end
        if fail:
            break
        cmd = cmd_next
    _finish(out, nout, en, st, rc, sums, fail, t_fail, P[P_W0], w, (i0, i1, i2))
    return nout


@jit_parallel
def run_batch(P, cpar, gains, TL, ref, out, en, st):
    """Simulate every row of ``gains`` (one candidate each) in parallel; see run_one."""
    n = gains.shape[0]
    for j in numba.prange(n):
        run_one(P, cpar, gains[j], TL, ref, out[j], en[j], st[j])
