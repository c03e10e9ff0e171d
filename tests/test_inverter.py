"""The inverter on its own: the star point, which legs conduct, the diodes, the PWM
schedules; and the plant's closed-form interval against a numerical integration.

Each case of ``solve_legs`` is checked against the formula of its conduction pattern,
written out here, so a wrong star point, a missing clamp or a diode on the wrong rail
fails by name.
"""

import math

import numpy as np
import pytest

from bldc_course import inverter as inv
from bldc_course import plant

VDC = 12.0


def legs(c, cv, i, e):
    return inv.solve_legs(tuple(c), tuple(float(x) for x in cv), tuple(float(x) for x in i),
                          tuple(float(x) for x in e), VDC)  # fmt: skip


def test_three_phases_conducting():
    """Every leg driven: v_n = (sum v_xN - sum e_x) / 3 and u_x = v_xN - v_n - e_x."""
    cv, e = (12.0, 0.0, 7.5), (1.3, -2.2, 0.4)
    n, v, d, u, vn = legs((1, 1, 1), cv, (0.1, -0.3, 0.2), e)
    assert n == (1, 1, 1) and d == (0, 0, 0) and v == cv
    assert vn == pytest.approx((sum(cv) - sum(e)) / 3.0, abs=1e-14)
    assert u == pytest.approx([cv[x] - vn - e[x] for x in range(3)], abs=1e-14)
    assert sum(u) == pytest.approx(0.0, abs=1e-14)  # currents stay zero-sum


def test_one_open_phase_floats_between_the_rails():
    """Two legs driven, the third off without current: v_n = (v_aN + v_bN - e_a - e_b)/2,
    the open terminal at e_c + v_n, the two phases driven by +-(v_a - v_b - e_a + e_b)/2."""
    cv, e = (12.0, 0.0, 0.0), (3.0, -3.0, 1.0)
    n, v, d, u, vn = legs((1, 1, 0), cv, (0.2, -0.2, 0.0), e)
    assert n == (1, 1, 0) and d == (0, 0, 0)
    assert vn == pytest.approx((cv[0] + cv[1] - e[0] - e[1]) / 2.0, abs=1e-14)
    ux = (cv[0] - cv[1] - e[0] + e[1]) / 2.0
    assert u == pytest.approx((ux, -ux, 0.0), abs=1e-14)
    vt = inv.terminal_voltages(n, v, e, vn)
    assert vt[2] == pytest.approx(e[2] + vn, abs=1e-14) and 0.0 < vt[2] < VDC
    assert vt[:2] == cv[:2]


@pytest.mark.parametrize("ec, rail, diode", [(10.0, VDC, -1), (-10.0, 0.0, 1)])
def test_a_floating_terminal_leaving_the_rails_is_clamped_by_its_diode(ec, rail, diode):
    """The open terminal e_c + v_n beyond Vdc (below 0) is clamped at Vdc (at 0) by the
    upper (lower) diode, which needs a negative (positive) current; with three phases
    conducting the star point is the three-phase one."""
    cv, e = (12.0, 0.0, 0.0), (2.0, -2.0, ec)
    vn2 = (cv[0] + cv[1] - e[0] - e[1]) / 2.0
    assert not 0.0 <= e[2] + vn2 <= VDC  # it would leave the rails
    n, v, d, u, vn = legs((1, 1, 0), cv, (0.2, -0.2, 0.0), e)
    assert n == (1, 1, 1) and v[2] == rail and d == (0, 0, diode)
    assert vn == pytest.approx((cv[0] + cv[1] + rail - sum(e)) / 3.0, abs=1e-14)
    assert u[2] == pytest.approx(rail - vn - e[2], abs=1e-14)
    assert np.sign(u[2]) == diode  # it drives the current the diode lets through


@pytest.mark.parametrize("i_off, rail, diode", [(0.3, 0.0, 1), (-0.3, VDC, -1)])
def test_an_off_leg_with_current_freewheels_through_its_diode(i_off, rail, diode):
    """Both switches off with current flowing: a positive current through the lower
    diode (terminal at 0), a negative one through the upper (at Vdc)."""
    n, v, d, u, vn = legs((1, 1, 0), (12.0, 0.0, 0.0), (-i_off, 0.0, i_off), (1.0, -1.0, 0.5))
    assert n == (1, 1, 1) and v[2] == rail and d[2] == diode


def test_a_diode_current_heading_to_zero():
    """A freewheeling current driven towards the other sign: its zero time is where the
    exponential current is zero, the kernel's cut finds it, and diode_off makes it zero
    exactly with the currents still summing to zero."""
    from bldc_course.kernel import _diode_cut

    R, tau = 1.2, 1.64e-4
    i = (-0.25, -0.05, 0.3)
    n, v, d, u, vn = legs((1, 1, 0), (12.0, 0.0, 0.0), i, (5.0, -5.0, 3.0))
    a, b = plant.exponential_currents(i, u, 1.0 / R)
    assert d[2] == 1 and a[2] < 0.0 < i[2]  # lower diode, current heading negative
    ts = plant.diode_zero_time(i[2], a[2], tau)
    assert plant.currents_at(a, b, math.exp(-ts / tau))[2] == pytest.approx(0.0, abs=1e-15)
    h = 2.0 * ts
    hnew, ev, evx = _diode_cut(d, i, u, 1.0 / R, math.exp(-h / tau), tau, h, 0, -1)
    assert (hnew, ev, evx) == (ts, 1, 2)
    at_zero = plant.currents_at(a, b, math.exp(-ts / tau))
    off = inv.diode_off(at_zero, 2)
    assert off[2] == 0.0 and sum(off) == 0.0
    assert off[:2] == pytest.approx(at_zero[:2], abs=1e-15)


def test_all_legs_open():
    """No current and every switch off: nothing conducts while the EMF spread fits in
    Vdc (the star point then midway); beyond, the highest-EMF phase is clamped at Vdc and
    the lowest at 0."""
    n, v, d, u, vn = legs((0, 0, 0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (3.0, -2.0, 1.0))
    assert n == (0, 0, 0) and u == (0.0, 0.0, 0.0)
    assert vn == pytest.approx(0.5 * VDC - 0.5 * (3.0 - 2.0))
    n, v, d, u, vn = legs((0, 0, 0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (7.0, -6.0, 0.5))
    assert n[0] == n[1] == 1 and v[:2] == (VDC, 0.0) and d[:2] == (-1, 1)


def test_star_point_of_each_pattern_and_its_driven_form():
    v, e = (12.0, 0.0, 6.0), (1.0, -2.0, 0.5)
    assert inv.star_point(v, e, (1, 1, 1)) == pytest.approx((18.0 + 0.5) / 3.0)
    assert inv.star_point(v, e, (0, 1, 1)) == pytest.approx((6.0 + 1.5) / 2.0)
    assert inv.star_point(v, e, (1, 0, 1)) == pytest.approx((18.0 - 1.5) / 2.0)
    assert inv.star_point(v, e, (1, 1, 0)) == pytest.approx((12.0 + 1.0) / 2.0)
    assert inv.star_point(v, e, (0, 1, 0)) == pytest.approx(2.0)
    assert inv.star_point_driven(v, sum(e) / 3.0) == pytest.approx(
        inv.star_point(v, e, (1, 1, 1)), rel=1e-15
    )


@pytest.mark.parametrize("c", [(1, 1, 1), (1, 1, 0), (1, 0, 1), (0, 1, 1)])
def test_shifting_the_emf_equals_solving_again_on_the_same_legs(c):
    cv, i, e = (12.0, 0.0, 5.0), (0.1, -0.3, 0.2), (1.0, -2.0, 0.5)
    f, de = (0.7, -1.0, 0.3), 0.37
    n, v, d, u, vn = legs(c, cv, i, e)
    e2, u2, vn2 = inv.shift_emf(n, e, u, vn, f, de)
    moved = tuple(e[x] + de * f[x] for x in range(3))
    assert e2 == pytest.approx(moved, abs=1e-15)
    n3, v3, d3, u3, vn3 = legs(c, cv, i, moved)
    assert n3 == n and vn2 == pytest.approx(vn3, abs=1e-14)
    assert u2 == pytest.approx(u3, abs=1e-14)


def _reference_svpwm_schedule(d, T, tres, n_win):
    """The schedule as the kernel built it before: every edge in one array, insertion
    sorted, gaps up to tres skipped."""
    t_win = T / n_win
    edges = [0.0] + [x for j in range(3) for x in (0.5 * T * (1 - d[j]), 0.5 * T * (1 + d[j]))]
    edges += [T] + [j * t_win for j in range(1, n_win)]
    edges.sort()
    out = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        if hi - lo <= tres:
            continue
        mid = 0.5 * (lo + hi)
        out.append((hi, tuple(VDC if abs(mid - 0.5 * T) < 0.5 * T * d[x] else 0.0
                              for x in range(3))))  # fmt: skip
    return out


@pytest.mark.parametrize("n_win", [1, 3, 4])
def test_svpwm_sub_periods_are_the_sorted_edges_and_windows(n_win):
    rng = np.random.default_rng(3)
    T, tres = 5e-5, 1e-9
    duties = [tuple(rng.uniform(0, 1, 3)) for _ in range(200)]
    duties += [(0.0, 0.5, 1.0), (0.5, 0.5, 0.5), (1.0, 1.0, 0.0), (0.25, 0.5, 0.75)]
    for d in duties:
        edges = inv.svpwm_edges(d, T)
        assert list(edges) == sorted(edges)
        got, it = [], (0, 1, 0.0)
        while True:
            found, end, cv, it = inv.svpwm_sub_period(edges, d, VDC, T, tres, n_win, T / n_win,
                                                      it)  # fmt: skip
            if not found:
                break
            got.append((end, cv))
        assert got == _reference_svpwm_schedule(d, T, tres, n_win), d


def test_six_step_schedule():
    T, tres = 5e-5, 1e-9
    assert inv.six_step_schedule(0.6, T, tres, False) == (2, (0.6 * T, T), (inv.PH_ON, inv.PH_OFF))
    assert inv.six_step_schedule(-1.0, T, tres, False)[0] == 1
    assert inv.six_step_schedule(0.0, T, tres, False) == (1, (T, T), (inv.PH_OFF, inv.PH_OFF))
    assert inv.six_step_schedule(0.3, T, tres, True) == (1, (T, T), (inv.PH_AVG, inv.PH_AVG))


def test_six_step_legs_follow_the_high_low_table():
    for sector in range(6):
        hi, lo = inv.HIGH[sector], inv.LOW[sector]
        c, cv = inv.six_step_legs(sector, 0.5, inv.PH_ON, VDC)
        assert c[hi] == c[lo] == 1 and sum(c) == 2 and cv[hi] == VDC and cv[lo] == 0.0
        c, cv = inv.six_step_legs(sector, 0.5, inv.PH_OFF, VDC)
        assert c[hi] == 0 and c[lo] == 1 and sum(c) == 1
        c, cv = inv.six_step_legs(sector, -0.5, inv.PH_AVG, VDC)
        assert cv[lo] == 0.5 * VDC and cv[hi] == 0.0 and c[hi] == c[lo] == 1


def test_advance_solves_the_phase_model():
    """plant.advance over one interval against scipy's integration of the model it
    solves: L di/dt = u - R i, J dw/dt = ke f.i - B w - TL, with u and f frozen."""
    from scipy.integrate import solve_ivp

    R, Ls, ke, J, B, TL = 1.2, 1.97e-4, 0.047, 8.0e-6, 3.0e-6, 0.01
    i, w, u, f, h = (0.4, -0.1, -0.3), 40.0, (3.0, -1.0, -2.0), (0.9, -1.0, 0.1), 1e-4
    tau, lam, beta = Ls / R, R / Ls, B / J
    m = (ke, 1.0 / R, 1.0 / J, beta, lam, 1.0 / (beta - lam), False)
    a, b, ti, dT, A0, C0, w1, wint = plant.advance(i, w, u, f, TL, h, math.exp(-h / tau), m)

    def rhs(t, x):
        cur = x[:3]
        te = ke * float(np.dot(f, cur))
        return [*(np.array(u) - R * cur) / Ls, (te - B * x[3] - TL) / J, x[3]]

    sol = solve_ivp(rhs, (0.0, h), [*i, w, 0.0], rtol=1e-12, atol=1e-14, method="DOP853")
    end = sol.y[:, -1]
    np.testing.assert_allclose(plant.currents_at(a, b, math.exp(-h / tau)), end[:3], atol=1e-11)
    assert w1 == pytest.approx(end[3], rel=1e-10) and wint == pytest.approx(end[4], rel=1e-10)
    q, sum_i2, te_int, te2_int = plant.interval_integrals(
        a, b, ti, dT, h, tau, -math.expm1(-h / tau), -math.expm1(-2 * h / tau)
    )
    s = np.linspace(0.0, h, 20001)
    cur = np.array([a[x] + b[x] * np.exp(-s / tau) for x in range(3)])
    te = ke * (np.array(f) @ cur)
    from scipy.integrate import simpson

    assert q == pytest.approx([simpson(c, x=s) for c in cur], rel=1e-9)
    assert sum_i2 == pytest.approx(simpson((cur**2).sum(axis=0), x=s), rel=1e-9)
    assert te_int == pytest.approx(simpson(te, x=s), rel=1e-9)
    assert te2_int == pytest.approx(simpson(te**2, x=s), rel=1e-9)
