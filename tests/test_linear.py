"""Tests of bldc_course.linear: each one fails when the physics or the loop algebra is wrong.

Reference values are derived here from the equations (the phase model of plant.py), never copied
from the code under test.
"""

import inspect
import math
import re

import control as ct
import numpy as np
import pytest

from bldc_course import design, loops, position_design
from bldc_course import linear as lin
from bldc_course.params import DrivePars, MotorPars

M = MotorPars()
D = DrivePars()
TS = 1.0 / D.f_pwm
OMEGA_NL = D.Vdc / (2 * M.ke + M.R * M.B / M.ke)  # no-load six-step speed, full duty (rad/s)


@pytest.fixture(scope="module")
def speed_pis():
    return {s: design.design_speed_pi(M, D, s) for s in ("six-step", "foc")}


@pytest.fixture(scope="module")
def bounds(speed_pis):
    return {
        s: position_design.position_pid_bounds(M, D, s, speed_pi=speed_pis[s]) for s in speed_pis
    }


# ------------------------------------------------------------------------------------
# Operating points
# ------------------------------------------------------------------------------------
def test_six_step_full_duty_no_load_speed():
    op = lin.operating_point(lin.six_step_nlsys(M, D), u={"d": 1.0})
    assert op.x("omega") == pytest.approx(OMEGA_NL, rel=1e-9)
    assert op.x("omega") == pytest.approx(
        127.6, abs=0.05
    )  # the no-load speed of the README's reference figures
    # the current only overcomes friction: 2 ke i = B omega
    assert 2 * M.ke * op.x("i") == pytest.approx(M.B * OMEGA_NL, rel=1e-9)
    assert op.y("Te") == pytest.approx(M.B * OMEGA_NL, rel=1e-9)


def test_six_step_duty_for_a_speed_with_load():
    T_L = 2e-3  # N m
    op = lin.operating_point(lin.six_step_nlsys(M, D), 80.0, T_L=T_L)
    i = (M.B * 80.0 + T_L) / (2 * M.ke)
    assert op.x("i") == pytest.approx(i, rel=1e-9)
    assert op.u("d") == pytest.approx((2 * M.R * i + 2 * M.ke * 80.0) / D.Vdc, rel=1e-9)


def test_foc_same_speed_both_ways():
    foc = lin.foc_nlsys(M, D)
    op = lin.operating_point(foc, OMEGA_NL)
    iq = M.B * OMEGA_NL / (1.5 * M.ke)
    assert op.x("id") == pytest.approx(0.0, abs=1e-12)
    assert op.x("iq") == pytest.approx(iq, rel=1e-9)
    assert op.u("vq") == pytest.approx(M.R * iq + M.ke * OMEGA_NL, rel=1e-9)
    assert op.u("vd") == pytest.approx(-M.p * OMEGA_NL * M.Ls * iq, rel=1e-9)
    # and back: these voltages, applied, give that speed with id = 0
    back = lin.operating_point(foc, u={"vd": op.u("vd"), "vq": op.u("vq")})
    assert back.x("omega") == pytest.approx(OMEGA_NL, rel=1e-9)
    assert back.x("id") == pytest.approx(0.0, abs=1e-9)


def test_theta_is_pinned_not_solved_and_does_not_matter():
    sys = lin.six_step_nlsys(M, D)
    a = lin.operating_point(sys, 50.0, theta=0.0)
    b = lin.operating_point(sys, 50.0, theta=1.3)
    assert b.x("theta") == 1.3
    assert np.allclose(np.delete(a.xe, 2), np.delete(b.xe, 2))
    assert np.allclose(a.ue, b.ue)
    # theta keeps turning: no strict equilibrium, its derivative is omega
    assert sys.dynamics(0, a.xe, a.ue)[2] == pytest.approx(50.0)
    A1, A2 = lin.linearise(sys, a).A, lin.linearise(sys, b).A
    assert np.allclose(A1, A2)


def test_linearise_keeps_names():
    L = lin.linearise(lin.foc_nlsys(M, D), lin.operating_point(lin.foc_nlsys(M, D), 50.0))
    assert L.state_labels == ["id", "iq", "omega", "theta"]
    assert L.input_labels == ["vd", "vq", "T_L"]
    assert "Te" in L.output_labels


def test_operating_point_refuses_ambiguous_request():
    sys = lin.six_step_nlsys(M, D)
    with pytest.raises(ValueError, match="omega"):
        lin.operating_point(sys)
    with pytest.raises(ValueError, match="omega"):
        lin.operating_point(sys, 10.0, u={"d": 0.5})
    with pytest.raises(ValueError, match="missing"):
        lin.operating_point(lin.foc_nlsys(M, D), u={"vq": 1.0})


# ------------------------------------------------------------------------------------
# Linearisation (lecture 3 checks the transfer functions, poles and time constants)
# ------------------------------------------------------------------------------------
def test_foc_speed_couples_the_axes_in_the_linearisation():
    # at standstill vd does not reach omega; at speed the p omega Ls coupling does
    still = lin.linearise(lin.foc_nlsys(M, D), lin.operating_point(lin.foc_nlsys(M, D), 0.0))
    fast = lin.linearise(lin.foc_nlsys(M, D), lin.operating_point(lin.foc_nlsys(M, D), 100.0))
    iq, i_d = 1, 0
    assert still.A[iq, i_d] == 0.0
    assert fast.A[iq, i_d] == pytest.approx(-M.p * 100.0, rel=1e-6)


# ------------------------------------------------------------------------------------
# Energy
# ------------------------------------------------------------------------------------
def test_dq_power_balance_at_random_states():
    rng = np.random.default_rng(7)
    pars = lin.plant_params(M, D)
    for _ in range(20):
        x = rng.normal(size=4) * [2.0, 2.0, 300.0, 3.0]
        u = rng.normal(size=3) * [10.0, 10.0, 1e-2]
        did, diq, domega, _ = lin.foc_rhs(0, x, u, pars)
        Te = lin.foc_output(0, x, u, pars)[4]
        i_d, i_q, omega = x[:3]
        p_in = 1.5 * (u[0] * i_d + u[1] * i_q)
        copper = 1.5 * M.R * (i_d**2 + i_q**2)
        magnetic = 1.5 * M.Ls * (i_d * did + i_q * diq)  # d/dt (3/4) Ls (id^2 + iq^2)
        assert p_in == pytest.approx(copper + magnetic + Te * omega, rel=1e-10, abs=1e-12)
        # and the shaft: Te omega = d/dt(J omega^2/2) + B omega^2 + T_L omega
        assert Te * omega == pytest.approx(
            M.J * omega * domega + M.B * omega**2 + u[2] * omega, rel=1e-9
        )


def test_six_step_power_balance_at_random_states():
    rng = np.random.default_rng(11)
    pars = lin.plant_params(M, D)
    for _ in range(20):
        x = rng.normal(size=3) * [1.0, 200.0, 1.0]
        u = np.array([rng.uniform(-1, 1), rng.normal() * 1e-2])
        di = lin.six_step_rhs(0, x, u, pars)[0]
        Te = lin.six_step_output(0, x, u, pars)[3]
        p_in = u[0] * D.Vdc * x[0]
        want = 2 * M.R * x[0] ** 2 + 2 * M.Ls * x[0] * di + Te * x[1]
        assert p_in == pytest.approx(want, rel=1e-10, abs=1e-12)


def test_park_angle_puts_sinusoidal_back_emf_on_q():
    # the module docstring's claim: f_a = sin(theta_e)  ->  theta_park = theta_e - pi
    ke, omega = M.ke, 80.0
    for th in np.linspace(0.1, 6.0, 7):
        e = ke * omega * np.sin(th - np.array([0.0, 2 * np.pi / 3, -2 * np.pi / 3]))
        a = np.exp(2j * np.pi / 3)
        e_ab = 2 / 3 * (e[0] + a * e[1] + a * a * e[2])
        e_dq = np.exp(-1j * (th - np.pi)) * e_ab
        assert e_dq == pytest.approx(1j * ke * omega, abs=1e-12)


# ------------------------------------------------------------------------------------
# Discrete building blocks
# ------------------------------------------------------------------------------------
def test_closed_loop_bandwidth_discrete_first_order_exact():
    a, K = 0.8, 3.0
    T = ct.tf([K * (1 - a)], [1, -a], TS)
    g2 = 10 ** (-3 / 10)  # |T|^2 at -3 dB
    cos_t = (1 + a * a - (1 - a) ** 2 / g2) / (2 * a)
    want = math.acos(cos_t) / TS / (2 * math.pi)
    assert loops.closed_loop_bandwidth(T) == pytest.approx(want, rel=1e-6)


def test_closed_loop_bandwidth_continuous_matches_control():
    T = ct.tf([50.0], [1.0, 50.0])
    assert loops.closed_loop_bandwidth(T) == pytest.approx(ct.bandwidth(T) / (2 * math.pi))


def test_loop_margins_analytic_third_order():
    # L = 2/(s+1)^3: phase -180 deg at w = sqrt(3), |L| there = 2/8 -> GM = 4
    m = loops.loop_margins(ct.tf([2.0], [1.0, 3.0, 3.0, 1.0]))
    assert m["gain_margin"] == pytest.approx(4.0, rel=1e-6)
    assert m["gain_margin_db"] == pytest.approx(20 * math.log10(4.0), rel=1e-6)
    assert m["phase_crossover_hz"] == pytest.approx(math.sqrt(3) / (2 * math.pi), rel=1e-6)
    wc = math.sqrt(2 ** (2 / 3) - 1)  # |L| = 1
    assert m["gain_crossover_hz"] == pytest.approx(wc / (2 * math.pi), rel=1e-6)
    assert m["phase_margin_deg"] == pytest.approx(180 - 3 * math.degrees(math.atan(wc)))


def test_discrete_pi_backward_law():
    C = loops.discrete_pi(2.0, 300.0, TS)
    # u[k] = kp e[k] + x[k], x[k] = x[k-1] + ki Ts e[k], on a unit step
    y = ct.forced_response(C, T=np.arange(5) * TS, U=np.ones(5)).outputs
    assert np.allclose(np.squeeze(y), 2.0 + 300.0 * TS * np.arange(1, 6))


# ------------------------------------------------------------------------------------
# Current loop
# ------------------------------------------------------------------------------------
def test_current_pi_cancels_the_rl_pole_and_meets_its_bandwidth():
    pi = design.design_current_pi(M, D)
    assert pi.bandwidth_hz == pytest.approx(D.f_pwm / 20)
    assert pi.ki / pi.kp == pytest.approx(M.R / M.Ls, rel=1e-12)
    # the IMC design loop (continuous, no delay) is first order: -3 dB at f_bw
    T = ct.feedback(ct.tf([pi.kp, pi.ki], [1, 0]) * ct.tf([1], [M.Ls, M.R]), 1)
    assert loops.closed_loop_bandwidth(T) == pytest.approx(pi.bandwidth_hz, rel=0.10)


def test_current_loop_with_delay_has_margin_and_is_stable():
    pi = design.design_current_pi(M, D)
    L = loops.discrete_loop(ct.tf([1.0], [M.Ls, M.R]), pi.kp, pi.ki, TS, 1)
    T = ct.feedback(L, 1)
    m = loops.loop_margins(L)
    assert m["phase_margin_deg"] > 45.0
    assert m["phase_margin_deg"] == pytest.approx(pi.phase_margin_deg)
    assert np.max(np.abs(T.poles())) < 1.0
    # the 1.5 Ts estimate of the design rule holds to a few degrees
    assert abs(m["phase_margin_deg"] - (90 - 360 * pi.bandwidth_hz * 1.5 * TS)) < 3.0


def test_current_bandwidth_limit_refused():
    with pytest.raises(ValueError, match=r"bandwidth_hz = 4000"):
        design.design_current_pi(M, D, bandwidth_hz=4000.0)  # > f_pwm/6: PM would be < 0


# ------------------------------------------------------------------------------------
# Speed loop
# ------------------------------------------------------------------------------------
@pytest.mark.parametrize("scheme", ["six-step", "foc"])
def test_speed_pi_meets_phase_margin_on_discrete_loop_with_delay(scheme, speed_pis):
    pi = speed_pis[scheme]
    assert pi.kp > 0 and pi.ki > 0
    # rebuild the loop from the pieces, independently of the design's own TF
    S = design.speed_loop(M, D, pi)
    rho = np.sort(np.abs(S.poles()))
    assert rho[-1] == pytest.approx(1.0, abs=1e-12)  # the theta integrator, outside the loop
    assert rho[-2] < 1.0
    P = design.speed_plant(M, D, scheme, pi.current_pi, delay_samples=1)
    Pw = ct.ss2tf(P[P.output_labels.index("omega"), 0]).minreal(1e-7)
    L = loops.discrete_pi(pi.kp, pi.ki, TS) * Pw
    m = loops.loop_margins(L)
    assert m["phase_margin_deg"] == pytest.approx(60.0, abs=2.0)
    assert m["gain_margin_db"] > 6.0
    # the same margins with the PI written out by hand (backward form, u[k] = kp e[k] +
    # ki Ts sum e[0..k]) and python-control's own stability_margins
    C = ct.tf([pi.kp + pi.ki * TS, -pi.kp], [1.0, -1.0], TS)
    gm, pm, *_ = ct.stability_margins(C * Pw, method="frd")
    assert pm == pytest.approx(m["phase_margin_deg"], abs=0.5)
    assert 20 * math.log10(gm) == pytest.approx(m["gain_margin_db"], abs=0.2)
    assert pi.closed_loop_bandwidth_hz > pi.crossover_hz


def test_speed_pi_at_given_crossover():
    pi = design.design_speed_pi(M, D, "six-step", phase_margin_deg=50.0, crossover_hz=250.0)
    assert pi.crossover_hz == pytest.approx(250.0, rel=1e-3)
    assert pi.phase_margin_deg == pytest.approx(50.0, abs=2.0)


def test_speed_pi_maximises_integral_gain(speed_pis):
    pi = speed_pis["six-step"]
    for f in (0.8 * pi.crossover_hz, 1.2 * pi.crossover_hz):
        other = design.design_speed_pi(M, D, "six-step", crossover_hz=f)
        assert other.ki < pi.ki


def test_ignoring_the_delay_overstates_the_phase_margin(speed_pis):
    pi = speed_pis["six-step"]
    P_true = design.speed_plant(M, D, "six-step", delay_samples=1)
    P_nodelay = design.speed_plant(M, D, "six-step", delay_samples=0)

    def pm(P, kp, ki):
        G = ct.ss2tf(P[P.output_labels.index("omega"), 0]).minreal(1e-7)
        return loops.loop_margins(loops.discrete_pi(kp, ki, TS) * G)

    with_d, without = pm(P_true, pi.kp, pi.ki), pm(P_nodelay, pi.kp, pi.ki)
    # same gains, same |L|: the delay costs exactly w_c Ts of phase at the crossover
    assert without["gain_crossover_hz"] == pytest.approx(with_d["gain_crossover_hz"], rel=1e-6)
    lag = 360.0 * with_d["gain_crossover_hz"] * TS
    assert without["phase_margin_deg"] - with_d["phase_margin_deg"] == pytest.approx(lag, rel=1e-4)
    # a design that forgets the delay promises 60 deg and delivers far less
    naive = design.design_speed_pi(M, D, "six-step", delay_samples=0)
    assert naive.phase_margin_deg == pytest.approx(60.0, abs=0.5)
    assert pm(P_true, naive.kp, naive.ki)["phase_margin_deg"] < 55.0


# ------------------------------------------------------------------------------------
# Position loop bounds
# ------------------------------------------------------------------------------------
@pytest.mark.parametrize("scheme", ["six-step", "foc"])
def test_position_bounds_keep_positive_margins(scheme, speed_pis, bounds):
    b = bounds[scheme]
    kp = b.kp[1]
    for ki in (0.0, b.ki[1]):
        for kd in (0.0, b.kd[1]):
            loop = position_design.position_loop(
                M, D, scheme, kp=kp, ki=ki, kd=kd, Tf=b.Tf, speed_pi=speed_pis[scheme]
            )
            assert loop.stable, (ki, kd, loop.max_pole)
            assert loop.margins["gain_margin"] > 1.0
            assert loop.margins["phase_margin_deg"] > 0.0
    # the P loop crosses over where the bound put it, a third of the speed bandwidth
    p_only = position_design.position_loop(M, D, scheme, kp=kp, Tf=b.Tf, speed_pi=speed_pis[scheme])
    assert p_only.margins["gain_crossover_hz"] == pytest.approx(b.crossover_hz, rel=1e-3)
    assert b.crossover_hz == pytest.approx(b.speed_bandwidth_hz / 3, rel=1e-9)
    assert b.ki[1] == pytest.approx(b.kp[1] * 2 * math.pi * b.crossover_hz / 4, rel=1e-9)


@pytest.mark.parametrize("scheme", ["six-step", "foc"])
def test_position_crossover_at_speed_bandwidth_loses_the_margin(scheme, speed_pis, bounds):
    # the reason for the ratio: kp three times larger leaves (almost) no phase margin
    b = bounds[scheme]
    loop = position_design.position_loop(
        M, D, scheme, kp=3 * b.kp[1], Tf=b.Tf, speed_pi=speed_pis[scheme]
    )
    assert (not loop.stable) or loop.margins["phase_margin_deg"] < 10.0


def test_position_derivative_bound_uses_speed_loop_peak(bounds):
    """At kd = kd_max the derivative's part of the loop, |kd D(z) P(z)|, peaks at exactly
    `ratio` over frequency (python-control's frequency response on a dense grid). Where
    the speed loop peaks above its DC gain (FOC here) kd_max is below `ratio`: a bound
    of `ratio` alone, or one scaled wrong, fails."""

    for s, b in bounds.items():
        _S, P, _Tw = position_design._position_plant(M, D, b.speed_pi)
        _c, Cd = position_design._pid_parts(0.0, 0.0, 1.0, b.Tf, D.T_pwm)
        w = np.logspace(-1, math.log10(math.pi / D.T_pwm) - 1e-6, 6000)
        mag = np.abs(np.asarray(ct.frequency_response(Cd * P, w).complex).ravel())
        assert b.kd[1] * mag.max() == pytest.approx(b.ratio, rel=1e-3), s
    assert bounds["foc"].kd[1] < 0.95 * bounds["foc"].ratio


# ------------------------------------------------------------------------------------
# House rules
# ------------------------------------------------------------------------------------
@pytest.mark.parametrize("mod", [lin, loops, design, position_design], ids=lambda m: m.__name__)
def test_every_public_argument_is_documented(mod):
    for name in mod.__all__:
        obj = getattr(mod, name)
        if not callable(obj) or isinstance(obj, type):
            continue
        doc = inspect.getdoc(obj) or ""
        for arg in inspect.signature(obj).parameters:
            assert re.search(rf"^{re.escape(arg)} :", doc, re.M), f"{name}: {arg} undocumented"
