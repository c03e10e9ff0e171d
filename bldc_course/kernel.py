"""The compiled simulation kernel: motor + inverter + controller, a batch at a time.

One call simulates a batch of candidates (rows of ``cpar``) that share the motor, the
drive, the load profile and the reference; ``numba.prange`` spreads the rows over the
cores, and each row runs exactly the same code as it would alone, so a batch result is
identical to simulating its rows one at a time.

Time is cut into control periods (one PWM period by default).  At the start of period
``k`` the controller samples the plant and computes the command that the PWM applies in
period ``k + 1`` (a one-sample computation delay, as on a microcontroller); in period
``k`` it applies the command computed at ``k - 1``.  Inside a period the PWM edges, the
Hall commutations and the diode turn-offs cut the period into intervals that
:mod:`bldc_course.plant` solves in closed form.

Everything is passed as flat float arrays with the named indices below, so the kernel is
one compiled function for every scheme and fidelity.  :mod:`bldc_course.simulate` builds
them from the dataclasses; use that, not this module, from notebooks.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import control as ctl
from ._jit import jit, jit_inline, jit_parallel
from .inverter import _ONE_THIRD, PH_AVG, PH_OFF, PH_ON, six_step_legs, solve_legs, svpwm_duties
from .plant import diode_zero_time as _diode_zero_time
from .plant import (
    emf_shape,
    hall_count,
    sector_of_count,
    sector_start,
    trap_in_sector,
)
from .plant import mechanics as _mech
from .plant import one_minus_exp as _one_minus_exp
from .plant import time_to_turn as _hall_time

# ---- parameter vector P -------------------------------------------------------------
P_R, P_LS, P_KE, P_J, P_B, P_P, P_VDC, P_T = 0, 1, 2, 3, 4, 5, 6, 7
P_SHAPE, P_DTMAX, P_TRES, P_LOCKED, P_FID, P_SCHEME = 8, 9, 10, 11, 12, 13
P_TSTAT, P_DTOUT, P_W0, P_TH0, P_DIVERGE_I, P_DIVERGE_W = 14, 15, 16, 17, 18, 19
P_DTCORR = 20  # intervals longer than this (s) get the corrected freeze speed
N_P = 21

SCHEME_SIX_STEP, SCHEME_FOC = 0, 1

#: A first pass whose uncorrected solve puts a diode's zero below this fraction of the
#: interval skips the freeze-speed correction (see ``_pass_py``). Between it and 1/2 the
#: correction can carry the zero past h/2, where no second pass follows: at 1/2, duty
#: 0.15 and no load, the peak current came out 2.9 % low against a 3.125 us reference
#: (0.27 % with the correction always made). 0.35 is the largest of 0.25, 0.35, 0.45 and
#: 0.5 at which a 32-run study (duties 0.15-1, loads 0-0.05 N m, against 3.125 us)
#: matched the always-corrected kernel: speed, peak current and ripple within 0.138,
#: 0.90 and 0.47 % RMS, as before.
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


@jit_inline
def _diode_cut(d0, d1, d2, i0, i1, i2, u0, u1, u2, inv_R, Eh, tau, hnew, ev, evx):
    """The first diode current to reach zero before ``hnew`` (s): ``(hnew, ev, evx)``
    cut to its zero time (event 1 on leg ``evx``), or as given when none does.

    ``d`` are the diode states of ``solve_legs``, ``i`` the start currents (A), ``u`` the
    driving voltages (V), ``Eh = exp(-h/tau)`` of the interval ``h`` the legs were solved
    for."""
    for xx in range(3):
        dx = d0 if xx == 0 else (d1 if xx == 1 else d2)
        ix = i0 if xx == 0 else (i1 if xx == 1 else i2)
        ux = u0 if xx == 0 else (u1 if xx == 1 else u2)
        if dx != 0 and ix != 0.0:
            ax = ux * inv_R
            # a diode current heading through zero within h (its value at h has the
            # other sign): locate the zero exactly
            if ax * ix < 0.0 and (ax + (ix - ax) * Eh) * ix <= 0.0:
                ts = _diode_zero_time(ix, ax, tau)
                if ts < hnew:
                    hnew = ts
                    ev = 1
                    evx = xx
    return hnew, ev, evx


def _pass_py(h, h0, oneE0, w, acc, th, six_trap, sec_m, sector, shape,
             c0, c1, c2, cv0, cv1, cv2, i0, i1, i2, locked, ts_hall, ev, evx, kc):  # fmt: skip
    """One pass over a proposed interval of length ``h`` (s) that is not FOC's window:
    freeze the back-EMF, solve the legs, locate the first event.

    The shapes are frozen at the predicted mid-interval angle and the back-EMF at the
    predicted mid-interval speed, corrected on intervals over ``dtcorr`` (s); then the
    legs are solved (:func:`~bldc_course.inverter.solve_legs`) and the first diode zero
    or the Hall boundary (its time ``ts_hall`` (s) found before) inside ``h`` located.
    ``h0`` and ``oneE0`` are the interval as first proposed and its ``1 - exp(-h0/tau)``.
    ``ev``/``evx`` come in as the event that cut a first pass (0 / -1 on the first): it
    stays the cause of the cut unless an earlier one appears.  ``kc`` holds the run's
    constants ``(p, ke, Vdc, dtcorr, lam, tau, inv_R, inv_J, beta)`` (one argument
    instead of nine: past 30 arguments Python passes them as ``*args``, which numba
    cannot inline).

    Returns ``(fa, fb, fc, e0, e1, e2, n0, n1, n2, v0, v1, v2, d0, d1, d2, u0, u1, u2, vn,
    hnew, ev, evx, Eh)``: as ``solve_legs`` plus the shapes and back-EMF (V), the
    interval up to the first event (s), the event (1 diode on leg ``evx``, 2 Hall) and
    ``exp(-h/tau)`` when a diode conducts (-1 otherwise).

    A first pass that an event cuts to below half of ``h`` returns before the correction:
    the kernel passes again over the shorter interval, so the correction would be
    wasted. About half of them were, on the long off-times of a hold where a diode
    current dies early; skipping them took 8 % off the closed-loop six-step kernel and
    4-5 % off the open loop's. The Hall time is known before the pass; a diode's zero is
    located on the uncorrected solve, and trusted when it falls below
    :data:`_EARLY_CUT` of ``h``.

    One source, compiled twice: inlined into the kernel for the first pass, and called
    for the second (after a cut to below half of ``h``: about one six-step interval in
    five, mostly a floating phase's diode current dying early in the on-time). Written
    as a loop of two passes, both in the kernel, it cost 4 % of six-step's time and 6 %
    of the average fidelity's (the loop kept registers and the second copy live on every
    interval).
    """
    p, ke, Vdc, dtcorr, lam, tau, inv_R, inv_J, beta = kc
    wm = w + 0.5 * h * acc
    thf = th + p * h * (0.5 * w + 0.125 * h * acc)
    if six_trap:  # linear inside the sector the legs were set for
        fa, fb, fc = trap_in_sector(thf, sec_m, sector)
    else:
        fa, fb, fc = emf_shape(thf, shape)
    e0 = ke * wm * fa
    e1 = ke * wm * fb
    e2 = ke * wm * fc
    n0, n1, n2, v0, v1, v2, d0, d1, d2, u0, u1, u2, vn = solve_legs(
        c0, c1, c2, cv0, cv1, cv2, i0, i1, i2, e0, e1, e2, Vdc
    )
    hnew = h
    Eh = -1.0
    diodes = d0 != 0 or d1 != 0 or d2 != 0
    corrected = h > dtcorr and not locked
    oE = oneE0  # 1 - exp(-h/tau), for the diodes' check and the correction
    if h != h0 and (diodes or corrected):
        oE = _one_minus_exp(h * lam)
    if diodes:
        Eh = 1.0 - oE
    if corrected and h == h0:
        # first pass: an event in the first half of h makes the kernel pass again over
        # the shorter interval, and the correction below would be wasted (a diode's zero
        # from this uncorrected solve is trusted below _EARLY_CUT h)
        if ts_hall < 0.5 * h:
            corrected = False
        elif diodes:
            hd, evd, evxd = _diode_cut(d0, d1, d2, i0, i1, i2, u0, u1, u2, inv_R, Eh, tau,
                                       h, ev, evx)  # fmt: skip
            if hd < _EARLY_CUT * h:
                return (fa, fb, fc, e0, e1, e2, n0, n1, n2, v0, v1, v2, d0, d1, d2, u0, u1,
                        u2, vn, hd, evd, evxd, Eh)  # fmt: skip
    if corrected:
        # corrected freeze speed: wm assumed the start acceleration all through h.  With
        # the torque at the end of h from this solve and the acceleration taken linear in
        # between, the mean speed is w + h (acc / 3 + acc_end / 6): wm moves by
        # dw = h (acc_end - acc) / 6.  The legs stay those of this solve, for which u is
        # affine in e, so the solve is updated instead of repeated (e_x += ke dw f_x,
        # v_n -= ke dw mean f over the legs that conduct): u_x = v_x - v_n - e_x still
        # holds, and with it the energy balance
        fu = (fa * u0 + fb * u1 + fc * u2) * inv_R
        dte = ke * oE * (fu - (fa * i0 + fb * i1 + fc * i2))
        dke = ke * h * (dte * inv_J - beta * h * acc) * (1.0 / 6.0)
        e0 += dke * fa
        e1 += dke * fb
        e2 += dke * fc
        nn = n0 + n1 + n2
        if nn > 0:
            fm = (n0 * fa + n1 * fb + n2 * fc) * (
                1.0 if nn == 1 else (0.5 if nn == 2 else _ONE_THIRD)
            )
            vn -= dke * fm
            u0 -= n0 * dke * (fa - fm)
            u1 -= n1 * dke * (fb - fm)
            u2 -= n2 * dke * (fc - fm)
    if diodes:
        hnew, ev, evx = _diode_cut(d0, d1, d2, i0, i1, i2, u0, u1, u2, inv_R, Eh, tau,
                                   hnew, ev, evx)  # fmt: skip
    if ts_hall < hnew:
        hnew = ts_hall
        ev = 2
        evx = -1
    return (fa, fb, fc, e0, e1, e2, n0, n1, n2, v0, v1, v2, d0, d1, d2, u0, u1, u2, vn,
            hnew, ev, evx, Eh)  # fmt: skip


_interval_pass = jit_inline(_pass_py)
_interval_pass_again = jit(_pass_py)


@jit
def _record(out, n, i0, i1, i2, w, th, te, binte, binte2, dtout, va, vb, vc, p, cs):
    """Write output sample n (instantaneous values, bin means over the last dt_out).

    d/q currents and the Hall sector are computed from these after the run.
    """
    out[CH_IA, n] = i0
    out[CH_IB, n] = i1
    out[CH_IC, n] = i2
    out[CH_W, n] = w
    out[CH_TH, n] = th / p
    out[CH_TE, n] = te
    out[CH_TEM, n] = binte / dtout
    out[CH_TE2, n] = binte2 / dtout
    out[CH_VA, n] = va
    out[CH_VB, n] = vb
    out[CH_VC, n] = vc
    out[CH_REF, n] = cs[8]
    out[CH_WREF, n] = cs[6]
    out[CH_CMD, n] = cs[9]
    out[CH_IQREF, n] = cs[7]


@jit
def run_one(P, cpar, gains, TL, ref, out, en, st):
    """Simulate one candidate over ``len(TL)`` control periods.

    Parameters
    ----------
    P : float64[N_P]
        Motor, drive and kernel settings (indices ``P_*``).
    cpar : float64[:]
        Controller settings shared by the batch (see :mod:`bldc_course.control`).
    gains : float64[:]
        This candidate's gains / open-loop command.
    TL : float64[n_periods]
        Load torque per control period (N m).
    ref : float64[n_periods]
        Position reference per control period (mechanical rad).
    out : float64[N_CH, n_out]
        Output samples at times ``n * P[P_DTOUT]``, written in place, one row per channel
        (each series is then a contiguous array for the numpy code that reads it).
    en : float64[N_E], st : float64[N_S]
        Energies and statistics, written in place.

    Returns
    -------
    int
        Number of output samples written before the end (or a divergence).

    Notes
    -----
    Three nested loops: control periods, the PWM sub-periods of one period (fixed switch
    state), and the intervals between events inside a sub-period.  They are written out in
    one function on purpose: numba reference-counts every array passed to a call, and on
    this hot path that cost more than the interval arithmetic.  The interval loop works on
    scalars only.
    """
    R = P[P_R]
    Ls = P[P_LS]
    ke = P[P_KE]
    J = P[P_J]
    B = P[P_B]
    p = P[P_P]
    Vdc = P[P_VDC]
    T = P[P_T]
    shape = int(P[P_SHAPE])
    dtmax = P[P_DTMAX]
    dtcorr = P[P_DTCORR]
    tres = P[P_TRES]
    locked = P[P_LOCKED] > 0.5
    tstat = P[P_TSTAT]
    dtout = P[P_DTOUT]
    scheme = int(P[P_SCHEME])
    fid = int(P[P_FID])
    tau = Ls / R
    lam = 1.0 / tau
    beta = B / J
    # reciprocals once: without fast-math every x / R stays a division (~14 cycles, few per
    # cycle); multiplying by these took ~10 % off an interval
    inv_R = 1.0 / R
    inv_J = 1.0 / J
    inv_p = 1.0 / p
    inv_den = 1.0 / (beta - lam)
    nmax = out.shape[1]
    kc = (p, ke, Vdc, dtcorr, lam, tau, inv_R, inv_J, beta)  # for _interval_pass
    # state: phase currents (A), speed (rad/s), electrical angle (rad), time (s)
    i0 = 0.0
    i1 = 0.0
    i2 = 0.0
    w = P[P_W0]
    th = P[P_TH0] * p
    t = 0.0
    binacc = np.zeros(2)
    cmd = np.zeros(3)
    cmd_next = np.zeros(3)
    duties = np.zeros(3)
    # the PWM schedule of one period: up to 7 sub-periods with a fixed switch state
    # FOC freezes the back-EMF once per window of T/m <= dt_max (window edges are extra
    # breakpoints of the schedule)
    m_win = max(1, int(math.ceil(T / dtmax - 1e-9)))
    t_win = T / m_win
    inv_t_win = 1.0 / t_win
    sub_end = np.zeros(8 + m_win)
    sub_phase = np.zeros(8 + m_win, dtype=np.int64)
    sub_cv = np.zeros((8 + m_win, 3))
    edges = np.zeros(8 + m_win)
    nper = TL.shape[0]
    for k in range(N_E):
        en[k] = 0.0
    for k in range(N_S):
        st[k] = 0.0
    en[E_KIN0] = 0.5 * J * w * w
    # energy and statistics accumulators live in registers; written out at the end
    acc_dc = 0.0
    acc_cu = 0.0
    acc_air = 0.0
    acc_fr = 0.0
    acc_load = 0.0
    acc_wint = 0.0
    acc_teint = 0.0
    acc_te2int = 0.0
    acc_twin = 0.0
    acc_ipeak = 0.0
    acc_nint = 0.0
    acc_fail = 0.0
    acc_tfail = 0.0
    # controller settings and state as tuples: a control step then moves no arrays
    c = (
        cpar[0], cpar[1], cpar[2], cpar[3], cpar[4], cpar[5], cpar[6], cpar[7],
        cpar[8], cpar[9], cpar[10], cpar[11], cpar[12], cpar[13], cpar[14],
    )  # fmt: skip
    g0 = gains[0]
    g1 = gains[1] if gains.shape[0] > 1 else 0.0
    g2 = gains[2] if gains.shape[0] > 2 else 0.0
    cs = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    # sensors: encoder quantum (rad, 0 ideal), speed from encoder differences or Hall edges
    enc_bits = int(c[ctl.C_ENC_BITS])
    q_enc = 2.0 * math.pi / 2.0**enc_bits if enc_bits > 0 else 0.0
    speed_sensor = int(c[ctl.C_SPEED_SENSOR])
    tf_w = c[ctl.C_TF_SPEED]
    hall_events = scheme == SCHEME_SIX_STEP or speed_sensor == 2
    six_trap = scheme == SCHEME_SIX_STEP and shape == 0
    w_meas = w
    thq_prev = th / p
    t_edge = -1.0
    t_edge_prev = -1.0
    edge_dir = 0.0
    thm = th / p
    if q_enc > 0.0:
        thm = math.floor(thm / q_enc + 0.5) * q_enc
    # six-step open loop: one fixed duty for the whole run, so the controller is not
    # sampled per period (FOC's open-loop voltages turn with the rotor and are)
    fixed_cmd = c[ctl.C_MODE] < 0.5 and scheme == SCHEME_SIX_STEP
    if c[ctl.C_MODE] < 0.5:
        # open loop: the fixed command applies from the first period
        cs, cmd[0], cmd[1], cmd[2] = ctl.step(
            cs, c, scheme, T, p, g0, g1, g2, 0.0, 0.0, 0.0, w, th, thm, ref[0], 0
        )
        for j in range(3):
            cmd_next[j] = cmd[j]
    # closed loop: nothing has been computed before the first sample, the command of
    # period 0 is zero; the reference is the one the run starts on (each later sample
    # shows the reference of the last control instant before it)
    _record(out, 0, 0.0, 0.0, 0.0, w, th, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, p, cs)
    if nper > 0:
        out[CH_REF, 0] = ref[0]
    # acceleration predictor (rad/s^2) for the freeze of the next interval and the Hall
    # time: from the state at t = 0, then from the end of each interval
    TLk = TL[0] if nper > 0 else 0.0
    acc = 0.0
    if not locked:
        f0a, f0b, f0c = emf_shape(th, shape)
        acc = (ke * (f0a * i0 + f0b * i1 + f0c * i2) - B * w - TLk) * inv_J
    nout = 1
    c0 = 1
    c1 = 1
    c2 = 1
    sec_m = math.nan  # Hall sector count the six-step legs were set for
    sector = 0
    legs_phase = -1
    cv0 = 0.0
    cv1 = 0.0
    cv2 = 0.0
    for k in range(nper):
        t = k * T
        # sample the plant and the reference at the start of period k; the command
        # computed from them is applied in period k + 1
        if k + 1 < nper and not fixed_cmd:
            thm = th / p
            if q_enc > 0.0:
                thm = math.floor(thm / q_enc + 0.5) * q_enc
            if speed_sensor == 0:
                w_meas = w
            elif speed_sensor == 1:
                w_meas += T / (tf_w + T) * ((thm - thq_prev) / T - w_meas)
            else:
                # Hall: 60 electrical degrees over the time between the last two edges,
                # bounded by the time since the last edge (the speed decays at standstill)
                w_meas = 0.0
                if t_edge_prev >= 0.0:
                    dt_e = max(t_edge - t_edge_prev, t - t_edge)
                    w_meas = edge_dir * (math.pi / 3.0) / p / dt_e
            thq_prev = thm
            cs, cmd_next[0], cmd_next[1], cmd_next[2] = ctl.step(
                cs, c, scheme, T, p, g0, g1, g2, i0, i1, i2, w_meas, th, thm, ref[k], k
            )
        nsub = 0
        duty = 0.0
        if not fixed_cmd:
            legs_phase = -1  # a new duty: six-step leg commands again
        if scheme == SCHEME_SIX_STEP:
            duty = min(1.0, max(-1.0, cmd[0]))
            if fid == 1:
                sub_end[0] = T
                sub_phase[0] = PH_AVG
                nsub = 1
            else:
                ton = abs(duty) * T
                if ton > tres:
                    sub_end[nsub] = ton
                    sub_phase[nsub] = PH_ON
                    nsub += 1
                if T - ton > tres:
                    sub_end[nsub] = T
                    sub_phase[nsub] = PH_OFF
                    nsub += 1
        else:
            da, db, dc = svpwm_duties(cmd[0], cmd[1], cmd[2], Vdc)
            duties[0] = da
            duties[1] = db
            duties[2] = dc
            if fid == 1:
                sub_end[0] = T
                for j in range(3):
                    sub_cv[0, j] = duties[j] * Vdc
                nsub = 1
            else:
                # centre-aligned: leg j is high on [T(1-d)/2, T(1+d)/2]
                edges[0] = 0.0
                for j in range(3):
                    edges[1 + 2 * j] = 0.5 * T * (1.0 - duties[j])
                    edges[2 + 2 * j] = 0.5 * T * (1.0 + duties[j])
                edges[7] = T
                for j in range(1, m_win):
                    edges[7 + j] = j * t_win
                ne = 7 + m_win
                for a_ in range(1, ne):  # insertion sort: a handful of edges
                    x_ = edges[a_]
                    b_ = a_ - 1
                    while b_ >= 0 and edges[b_] > x_:
                        edges[b_ + 1] = edges[b_]
                        b_ -= 1
                    edges[b_ + 1] = x_
                for j in range(ne - 1):
                    if edges[j + 1] - edges[j] <= tres:
                        continue
                    mid = 0.5 * (edges[j] + edges[j + 1])
                    sub_end[nsub] = edges[j + 1]
                    for q in range(3):
                        on = abs(mid - 0.5 * T) < 0.5 * T * duties[q]
                        sub_cv[nsub, q] = Vdc if on else 0.0
                    nsub += 1
        # the acceleration predictor carries on from the end of the last interval, with
        # this period's load (re-evaluating the torque here cost 3 % of six-step's time
        # and 8 % of the average fidelity's, for a predictor that is second order anyway)
        TLprev = TLk
        TLk = TL[k]
        if not locked:
            acc += (TLprev - TLk) * inv_J
        # FOC: no diodes conduct and no Hall edge cuts the period, so the back-EMF is
        # frozen once per window (the same second-order freeze as one interval of length
        # t_win <= dt_max, predicted to the window's middle)
        freeze_win = scheme == SCHEME_FOC and fid == 0 and not hall_events
        win = -1
        pfa = pfb = pfc = 0.0
        pe0 = pe1 = pe2 = pes = 0.0
        pwm_ = 0.0
        hE = 0.0
        for j in range(nsub):
            t_end = k * T + sub_end[j]
            phase = sub_phase[j]
            if scheme == SCHEME_FOC:
                cv0 = sub_cv[j, 0]
                cv1 = sub_cv[j, 1]
                cv2 = sub_cv[j, 2]
            if freeze_win:
                wj = int(math.floor((t - k * T) * inv_t_win + 1e-6))
                if wj != win:
                    win = wj
                    sm = k * T + (wj + 0.5) * t_win - t
                    pwm_ = w + sm * acc
                    pfa, pfb, pfc = emf_shape(th + p * sm * (w + 0.5 * sm * acc), shape)
                    # the window's back-EMF (V) and its share of the star point
                    pe0 = ke * pwm_ * pfa
                    pe1 = ke * pwm_ * pfb
                    pe2 = ke * pwm_ * pfc
                    pes = (pe0 + pe1 + pe2) * _ONE_THIRD
            while True:
                rem = t_end - t
                if rem <= tres:
                    t = t_end
                    break
                h = min(rem, dtmax)
                direction = 0.0
                if w > 0.0 or (w == 0.0 and acc > 0.0):
                    direction = 1.0
                elif w < 0.0 or (w == 0.0 and acc < 0.0):
                    direction = -1.0
                # exp(-h/tau) of the interval as first proposed: the diode check and the advance
                # share it (an event cut recomputes it)
                h0 = h
                oneE0 = _one_minus_exp(h * lam)
                # the Hall sector count, once per interval: the six-step sector and the next
                # commutation boundary come from it
                m0 = hall_count(th, direction) if hall_events else 0.0
                if scheme == SCHEME_SIX_STEP:
                    # the sector and the leg commands change only at a commutation, a new
                    # duty or a new sub-period: kept, they are computed on a few intervals
                    # instead of all
                    if m0 != sec_m:
                        sec_m = m0
                        sector = sector_of_count(m0)
                        legs_phase = -1
                    if phase != legs_phase:
                        legs_phase = phase
                        c0, c1, c2, cv0, cv1, cv2 = six_step_legs(sector, duty, phase, Vdc)
                ev = 0
                evx = -1
                thb = 0.0
                fa = 0.0
                fb = 0.0
                fc = 0.0
                e0 = 0.0
                e1 = 0.0
                e2 = 0.0
                n0 = n1 = n2 = d0 = d1 = d2 = 0
                v0 = v1 = v2 = u0 = u1 = u2 = vn = 0.0
                if freeze_win:
                    # FOC: every leg driven, no events; one freeze per window
                    h = rem
                    fa = pfa
                    fb = pfb
                    fc = pfc
                    e0 = pe0
                    e1 = pe1
                    e2 = pe2
                    n0 = n1 = n2 = 1
                    v0 = cv0
                    v1 = cv1
                    v2 = cv2
                    vn = (v0 + v1 + v2) * _ONE_THIRD - pes
                    u0 = v0 - vn - e0
                    u1 = v1 - vn - e1
                    u2 = v2 - vn - e2
                    Eh = -1.0
                else:
                    # the next Hall boundary: its time depends on neither pass, so it is
                    # found once, before them, and only when the boundary is within reach
                    # of h (reach >= the distance travelled; beyond it the root is > h)
                    ts_hall = math.inf
                    if hall_events and direction != 0.0 and not locked:
                        if direction > 0.0:
                            thb = sector_start(m0 + 1.0)
                            dist = thb - th
                        else:
                            thb = sector_start(m0)
                            dist = th - thb
                        pw = p * w * direction
                        pa = p * acc * direction
                        if h * (abs(pw) + 0.5 * abs(pa) * h) >= dist:
                            ts_hall = _hall_time(dist, pw, pa)
                    hp = h
                    (fa, fb, fc, e0, e1, e2, n0, n1, n2, v0, v1, v2, d0, d1, d2, u0, u1, u2, vn,
                     hnew, ev, evx, Eh) = _interval_pass(
                        h, h0, oneE0, w, acc, th, six_trap, sec_m, sector, shape,
                        c0, c1, c2, cv0, cv1, cv2, i0, i1, i2, locked, ts_hall, ev, evx, kc,
                    )  # fmt: skip
                    if hnew < 0.5 * h:
                        # an event cut the interval to less than half: freeze again for
                        # the shorter one (a called function: its code stays off the
                        # registers of the first pass)
                        hp = hnew
                        (fa, fb, fc, e0, e1, e2, n0, n1, n2, v0, v1, v2, d0, d1, d2, u0, u1,
                         u2, vn, hnew, ev, evx, Eh) = _interval_pass_again(
                            hnew, h0, oneE0, w, acc, th, six_trap, sec_m, sector, shape,
                            c0, c1, c2, cv0, cv1, cv2, i0, i1, i2, locked, ts_hall, ev, evx, kc,
                        )  # fmt: skip
                    h = hnew
                    hE = hp
                if h < tres:
                    h = tres
                # ---- advance in closed form over [0, h] ----
                if h == h0:
                    oneE = oneE0
                    E = 1.0 - oneE
                elif Eh >= 0.0 and h == hE and h * lam > 1e-3:
                    E = Eh
                    oneE = 1.0 - Eh
                else:
                    oneE = _one_minus_exp(h * lam)
                    E = 1.0 - oneE
                oneE2 = oneE * (1.0 + E)
                a0 = u0 * inv_R
                a1 = u1 * inv_R
                a2 = u2 * inv_R
                b0 = i0 - a0
                b1 = i1 - a1
                b2 = i2 - a2
                ti = ke * (fa * a0 + fb * a1 + fc * a2)
                dT = ke * (fa * b0 + fb * b1 + fc * b2)
                q0 = a0 * h + b0 * tau * oneE
                q1 = a1 * h + b1 * tau * oneE
                q2 = a2 * h + b2 * tau * oneE
                cu = (
                    (a0 * a0 + a1 * a1 + a2 * a2) * h
                    + 2.0 * (a0 * b0 + a1 * b1 + a2 * b2) * tau * oneE
                    + (b0 * b0 + b1 * b1 + b2 * b2) * 0.5 * tau * oneE2
                )
                acc_dc += v0 * q0 + v1 * q1 + v2 * q2  # v = 0 on a leg that does not conduct
                acc_cu += R * cu
                acc_air += e0 * q0 + e1 * q1 + e2 * q2
                teint = ti * h + dT * tau * oneE
                te2int = ti * ti * h + 2.0 * ti * dT * tau * oneE + dT * dT * 0.5 * tau * oneE2
                A0 = 0.0
                C0 = 0.0
                w1 = 0.0
                wint = 0.0
                if not locked:
                    A0 = (ti - TLk) * inv_J
                    C0 = dT * inv_J
                    w1, wint = _mech(w, h, beta, lam, inv_den, A0, C0, E)
                    # friction: integral of w^2 with w taken linear over the interval (|error| ~
                    # h^2 |w w''| / 30: 1e-9 of the friction loss here)
                    acc_fr += B * h * _ONE_THIRD * (w * w + w * w1 + w1 * w1)
                    acc_load += TLk * wint
                # ---- output samples falling inside (t, t + h] ----
                s_prev = 0.0
                E_prev = 1.0
                while nout < nmax and (nout * dtout) <= t + h + 0.5 * tres:
                    s = min(max(nout * dtout - t, 0.0), h)
                    wsmp = w1
                    wis = wint
                    if s >= h - 0.5 * tres:
                        # on the interval's end (to within t_res), where most samples fall
                        # (dt_out a multiple of the PWM period): the end state is known
                        s = h
                        Es = E
                    else:
                        Es = 1.0 - _one_minus_exp(s * lam)
                        if not locked:
                            wsmp, wis = _mech(w, s, beta, lam, inv_den, A0, C0, Es)
                    binacc[0] += ti * (s - s_prev) + dT * tau * (E_prev - Es)
                    binacc[1] += (
                        ti * ti * (s - s_prev)
                        + 2.0 * ti * dT * tau * (E_prev - Es)
                        + dT * dT * 0.5 * tau * (E_prev * E_prev - Es * Es)
                    )
                    # the sample (as _record, written out: no call on the hot path)
                    out[CH_IA, nout] = a0 + b0 * Es
                    out[CH_IB, nout] = a1 + b1 * Es
                    out[CH_IC, nout] = a2 + b2 * Es
                    out[CH_W, nout] = wsmp
                    out[CH_TH, nout] = (th + p * wis) * inv_p
                    out[CH_TE, nout] = ti + dT * Es
                    tm = binacc[0] / dtout
                    tm2 = binacc[1] / dtout
                    out[CH_TEM, nout] = tm
                    # the closed-form bin integral of Te^2 can round below (bin mean)^2
                    # when the torque is ~0 (differences of ~1e-20): no bin has a negative
                    # variance (NaN stays NaN, as np.maximum keeps it)
                    out[CH_TE2, nout] = tm * tm if (tm2 < tm * tm or tm != tm) else tm2
                    out[CH_VA, nout] = v0 if n0 == 1 else e0 + vn
                    out[CH_VB, nout] = v1 if n1 == 1 else e1 + vn
                    out[CH_VC, nout] = v2 if n2 == 1 else e2 + vn
                    out[CH_REF, nout] = cs[8]
                    out[CH_WREF, nout] = cs[6]
                    out[CH_CMD, nout] = cs[9]
                    out[CH_IQREF, nout] = cs[7]
                    binacc[0] = 0.0
                    binacc[1] = 0.0
                    s_prev = s
                    E_prev = Es
                    nout += 1
                if s_prev == 0.0:  # no sample inside: the bin gets the whole interval
                    binacc[0] += teint
                    binacc[1] += te2int
                else:
                    binacc[0] += ti * (h - s_prev) + dT * tau * (E_prev - E)
                    binacc[1] += (
                        ti * ti * (h - s_prev)
                        + 2.0 * ti * dT * tau * (E_prev - E)
                        + dT * dT * 0.5 * tau * (E_prev * E_prev - E * E)
                    )
                # ---- new state ----
                i0 = a0 + b0 * E
                i1 = a1 + b1 * E
                i2 = a2 + b2 * E
                if ev == 1:
                    # the diode current reached zero: exactly zero; the round-off left over goes to
                    # the largest current, and a leg left with a round-off current is zero as well
                    if evx == 0:
                        i0 = 0.0
                    elif evx == 1:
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
                w = w1
                th = th + p * wint
                if not locked:
                    acc = (ti + dT * E - B * w - TLk) * inv_J
                if ev == 2:
                    if abs(th - thb) < 1e-6:
                        # located by a quadratic predictor: snap onto the sector boundary
                        th = thb + 1e-9 * direction
                    t_edge_prev = t_edge
                    t_edge = t + h
                    edge_dir = direction
                if t >= tstat - 0.5 * tres:
                    acc_wint += wint
                    acc_teint += teint
                    acc_te2int += te2int
                    acc_twin += h
                    acc_ipeak = max(acc_ipeak, max(abs(i0), max(abs(i1), abs(i2))))
                t = t + h
                acc_nint += 1.0
                if not (abs(i0) + abs(i1) + abs(i2) < P[P_DIVERGE_I] and abs(w) < P[P_DIVERGE_W]):
                    acc_fail = 1.0
                    acc_tfail = t
                    break
            if acc_fail != 0.0:
                break
        if acc_fail != 0.0:
            break
        for j in range(3):
            cmd[j] = cmd_next[j]
    # a failed run: hold the last sample to the end so every array stays finite
    if nout > 0:
        for ch in range(N_CH):
            for n in range(nout, out.shape[1]):
                out[ch, n] = out[ch, nout - 1]
    en[E_DC] = acc_dc
    en[E_CU] = acc_cu
    en[E_AIR] = acc_air
    en[E_FR] = acc_fr
    en[E_LOAD] = acc_load
    st[S_WINT] = acc_wint
    st[S_TEINT] = acc_teint
    st[S_TE2INT] = acc_te2int
    st[S_TWIN] = acc_twin
    st[S_IPEAK] = acc_ipeak
    st[S_NINT] = acc_nint
    st[S_FAIL] = acc_fail
    st[S_TFAIL] = acc_tfail
    en[E_KIN1] = 0.5 * J * w * w
    en[E_MAG1] = 0.5 * Ls * (i0 * i0 + i1 * i1 + i2 * i2)
    return nout


@jit_parallel
def run_batch(P, cpar, gains, TL, ref, out, en, st):
    """Simulate every row of ``gains`` (one candidate each) in parallel; see run_one."""
    n = gains.shape[0]
    for j in numba.prange(n):
        run_one(P, cpar, gains[j], TL, ref, out[j], en[j], st[j])
