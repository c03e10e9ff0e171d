"""Tests of bldc_course.statespace: the paper's state-space form, printed and corrected."""

import inspect
import math

import numpy as np
import pytest
import scipy.signal

from bldc_course import statespace as ss
from bldc_course.params import TABLE_I, MotorPars, paper_motor

MOTOR = paper_motor()
THETAS = (0.0, 0.3, math.pi / 3, 2.0, 3.5, 5.9)


# --------------------------------------------------------------------------------------
# back-EMF shape
# --------------------------------------------------------------------------------------
def test_sinusoidal_shape_sums_to_zero_and_is_sin():
    th = np.linspace(-7.0, 7.0, 1001)
    f = ss.back_emf_shape(th, "sinusoidal")
    assert f.shape == (1001, 3)
    np.testing.assert_allclose(f.sum(axis=-1), 0.0, atol=1e-12)
    np.testing.assert_allclose(f[:, 0], np.sin(th), atol=1e-15)
    np.testing.assert_allclose(f[:, 1], np.sin(th - 2 * np.pi / 3), atol=1e-15)


def test_trapezoid_flat_top_120_deg_and_ramps_60_deg():
    deg = np.arange(0, 360, 0.01)
    fa = ss.back_emf_shape(np.deg2rad(deg), "trapezoidal")[:, 0]
    top = deg[np.isclose(fa, 1.0, rtol=0, atol=1e-12)]
    bottom = deg[np.isclose(fa, -1.0, rtol=0, atol=1e-12)]
    assert top.min() == pytest.approx(30.0, abs=0.011)
    assert top.max() == pytest.approx(150.0, abs=0.011)
    assert top.max() - top.min() == pytest.approx(120.0, abs=0.02)
    assert bottom.min() == pytest.approx(210.0, abs=0.011)
    assert bottom.max() - bottom.min() == pytest.approx(120.0, abs=0.02)
    # the ramps: slope 6/pi per rad, values at the ramp midpoints
    f = lambda d: ss.back_emf_shape(np.deg2rad(d))[0]
    assert f(15.0) == pytest.approx(0.5, abs=1e-12)
    assert f(165.0) == pytest.approx(0.5, abs=1e-12)
    assert f(195.0) == pytest.approx(-0.5, abs=1e-12)
    assert f(345.0) == pytest.approx(-0.5, abs=1e-12)
    assert np.all(np.abs(fa) <= 1.0)


def test_trapezoid_has_the_zero_crossings_and_sign_of_sin():
    th = np.linspace(-10.0, 10.0, 4001)
    f = ss.back_emf_shape(th)
    s = np.sin(th[:, None] - np.array([0.0, 2 * np.pi / 3, -2 * np.pi / 3]))
    away = np.abs(s) > 1e-9
    assert np.array_equal(np.sign(f[away]), np.sign(s[away]))
    for z in (0.0, np.pi, 2 * np.pi, -np.pi):
        assert ss.back_emf_shape(z)[0] == pytest.approx(0.0, abs=1e-12)
    assert np.all((f >= -1.0) & (f <= 1.0))


def test_trapezoid_phase_shifts():
    th = np.linspace(0, 2 * np.pi, 97)
    f = ss.back_emf_shape(th)
    fa = lambda t: ss.back_emf_shape(t)[..., 0]
    np.testing.assert_allclose(f[:, 1], fa(th - 2 * np.pi / 3), atol=1e-12)
    np.testing.assert_allclose(f[:, 2], fa(th + 2 * np.pi / 3), atol=1e-12)
    # at 60 deg: a at +1, b at -1, c on its ramp at 0 (the a+ b- sector)
    np.testing.assert_allclose(ss.back_emf_shape(np.pi / 3), [1.0, -1.0, 0.0], atol=1e-12)


def test_shape_refuses_bad_input():
    with pytest.raises(ValueError, match="shape = 'square'"):
        ss.back_emf_shape(0.0, "square")
    with pytest.raises(ValueError, match="theta_e"):
        ss.back_emf_shape([0.0, np.nan])


# --------------------------------------------------------------------------------------
# printed and corrected matrices
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("theta", THETAS)
def test_printed_matrices_reproduce_eqs_6_7(theta):
    A, B = ss.paper_matrices(MOTOR, theta, printed=True)
    R, L, ke, J, Bf = TABLE_I["R"], TABLE_I["L"], TABLE_I["ke"], TABLE_I["J"], TABLE_I["B"]
    f = ss.back_emf_shape(theta)
    assert A.shape == (5, 5) and B.shape == (5, 5)
    assert A[3, 4] == 3.5 and A[4, 3] == -3.5
    assert TABLE_I["P"] / 2 == 3.5
    np.testing.assert_allclose(np.diag(A)[:3], -R / L, rtol=1e-15)
    np.testing.assert_allclose(A[:3, 3], -ke * f / L, rtol=1e-15)
    np.testing.assert_allclose(A[3, :3], ke * f / J, rtol=1e-15)
    assert A[3, 3] == pytest.approx(-Bf / J, rel=1e-15)
    assert np.all(A[:3, 4] == 0) and np.all(A[4, :3] == 0) and A[4, 4] == 0
    off = A[:3, :3] - np.diag(np.diag(A[:3, :3]))
    assert np.all(off == 0)
    expected_B = np.zeros((5, 5))
    expected_B[:3, :3] = np.eye(3) / L
    expected_B[3, 3] = -1 / J
    np.testing.assert_allclose(B, expected_B, rtol=1e-15)


def test_printed_L_argument_replaces_L():
    A, B = ss.paper_matrices(MOTOR, 0.4, printed=True, L=2e-3)
    assert A[0, 0] == pytest.approx(-MOTOR.R / 2e-3)
    assert B[1, 1] == pytest.approx(1 / 2e-3)
    with pytest.raises(ValueError, match="L = 0.002"):
        ss.paper_matrices(MOTOR, 0.4, printed=False, L=2e-3)
    with pytest.raises(ValueError, match="L = -1"):
        ss.paper_matrices(MOTOR, 0.4, printed=True, L=-1)


@pytest.mark.parametrize("theta", THETAS)
def test_corrected_matrices(theta):
    A, B = ss.paper_matrices(MOTOR, theta, printed=False)
    assert A[3, 4] == 0.0
    assert A[4, 3] == 7.0 == MOTOR.p
    assert B.shape == (5, 4)
    assert B[3, 3] == pytest.approx(-1 / MOTOR.J)
    np.testing.assert_allclose(B[:3, :3], np.eye(3) / MOTOR.Ls)
    assert np.count_nonzero(B) == 4
    np.testing.assert_allclose(np.diag(A)[:3], -MOTOR.R / MOTOR.Ls)


def test_sinusoidal_motor_uses_sin_in_matrices():
    m = MOTOR.replace(emf_shape="sinusoidal")
    A, _ = ss.paper_matrices(m, 1.0, printed=False)
    f = np.sin(1.0 - np.array([0.0, 2 * np.pi / 3, -2 * np.pi / 3]))
    np.testing.assert_allclose(A[3, :3], m.ke * f / m.J)


def test_matrices_refuse_bad_theta():
    with pytest.raises(ValueError, match="theta_e"):
        ss.paper_matrices(MOTOR, float("nan"))
    with pytest.raises(ValueError, match="theta_e"):
        ss.paper_matrices(MOTOR, np.array([0.0, 1.0]))


# --------------------------------------------------------------------------------------
# discretisation and stability
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("Ts", [1e-6, 50e-6, 1e-3])
def test_zoh_matches_cont2discrete_and_euler_is_I_plus_TsA(Ts):
    A, B = ss.paper_matrices(MOTOR, 0.7, printed=False)
    Ad, Bd = ss.discretise(A, B, Ts, "zoh")
    ref = scipy.signal.cont2discrete((A, B, np.eye(5), np.zeros((5, 4))), Ts, method="zoh")
    np.testing.assert_allclose(Ad, ref[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(Bd, ref[1], rtol=1e-9, atol=1e-12 * np.abs(ref[1]).max())
    Ae, Be = ss.discretise(A, B, Ts, "euler")
    np.testing.assert_array_equal(Ae, np.eye(5) + Ts * A)
    np.testing.assert_array_equal(Be, Ts * B)


def test_euler_stability_limit_and_spectral_radius():
    lim = ss.euler_stability_limit(MOTOR)
    assert lim == pytest.approx(2 * 0.92e-3 / 5.6)
    assert lim == pytest.approx(328.6e-6, abs=0.05e-6)
    for printed in (False, True):
        A, _ = ss.paper_matrices(MOTOR, 1.1, printed=printed)
        for block in (A[:3, :3], A[:4, :4]):
            assert ss.spectral_radius(block, 0.99 * lim, "euler") < 1.0
            assert ss.spectral_radius(block, 1.01 * lim, "euler") > 1.0
            rz = ss.spectral_radius(block, np.array([1e-6, lim, 10 * lim, 1.0]), "zoh")
            assert rz.shape == (4,)
            assert np.all(rz < 1.0)
    # the corrected full A has theta's integrator: radius exactly 1 below the limit
    A, _ = ss.paper_matrices(MOTOR, 1.1, printed=False)
    assert ss.spectral_radius(A, 0.5 * lim) == pytest.approx(1.0, abs=1e-12)


def test_euler_error_is_first_order_in_Ts():
    """Global error of a locked-rotor current step at t = 1 ms halves with Ts."""
    V = 6.0
    u = [V / 2, -V / 2, 0.0, 0.0]
    x0 = [0.0, 0.0, 0.0, 0.0, math.pi / 3]
    t_end = 1e-3
    errs = []
    for Ts in (20e-6, 10e-6, 5e-6, 2.5e-6):
        n = round(t_end / Ts)
        xe = ss.simulate_statespace(MOTOR, x0, u, Ts, n, "euler", locked_rotor=True)
        xz = ss.simulate_statespace(MOTOR, x0, u, Ts, n, "zoh", locked_rotor=True)
        errs.append(abs(xe[-1, 0] - xz[-1, 0]))
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    np.testing.assert_allclose(ratios, 2.0, rtol=0.1)


def test_discretise_refuses_bad_input():
    A, B = ss.paper_matrices(MOTOR, 0.0, printed=False)
    for bad in (0.0, -1e-6, float("inf"), float("nan")):
        with pytest.raises(ValueError, match="Ts"):
            ss.discretise(A, B, bad)
    with pytest.raises(ValueError, match="method = 'rk4'"):
        ss.discretise(A, B, 1e-5, "rk4")
    with pytest.raises(ValueError, match="A has shape"):
        ss.discretise(A[:4], B, 1e-5)
    with pytest.raises(ValueError, match="B has shape"):
        ss.discretise(A, B[:4], 1e-5)


# --------------------------------------------------------------------------------------
# energy
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("printed", [False, True])
@pytest.mark.parametrize("theta", THETAS)
def test_electromechanical_coupling_is_skew_consistent(printed, theta):
    A, _ = ss.paper_matrices(MOTOR, theta, printed=printed)
    np.testing.assert_allclose(A[3, :3] * MOTOR.J, -A[:3, 3] * MOTOR.Ls, rtol=1e-14)
    assert np.any(A[3, :3] != 0)


def _power_residual(A, B, x, u, motor):
    """u.i - T_L omega - [R|i|^2 + B omega^2 + d/dt(Ls|i|^2/2 + J omega^2/2)] (W)."""
    uu = np.concatenate([u, np.zeros(B.shape[1] - 4)])
    xdot = A @ x + B @ uu
    i, w = x[:3], x[3]
    p_in = u[:3] @ i - u[3] * w
    p_out = motor.R * i @ i + motor.B * w**2 + motor.Ls * i @ xdot[:3] + motor.J * w * xdot[3]
    return p_in - p_out, p_in


def test_power_balance_holds_for_corrected_and_fails_for_printed():
    rng = np.random.default_rng(7)
    for _ in range(20):
        theta = rng.uniform(0, 2 * np.pi)
        x = np.concatenate([rng.normal(0, 1, 3), [rng.normal(0, 100)], [theta]])
        u = np.concatenate([rng.normal(0, 6, 3), [rng.normal(0, 0.05)]])
        A, B = ss.paper_matrices(MOTOR, theta, printed=False)
        res, p_in = _power_residual(A, B, x, u, MOTOR)
        assert abs(res) <= 1e-9 * max(1.0, abs(p_in))
        Ap, Bp = ss.paper_matrices(MOTOR, theta, printed=True)
        res_p, _ = _power_residual(Ap, Bp, x, u, MOTOR)
        # the printed omega row adds J (P/2) theta omega out of nothing
        spurious = -MOTOR.J * 3.5 * theta * x[3]
        assert res_p == pytest.approx(spurious, rel=1e-6)


def test_printed_spring_creates_kinetic_energy_from_nothing():
    """No current, no input: the real rotor's kinetic energy only decays (friction)."""
    x = np.array([0.0, 0.0, 0.0, 1.0, 2.0])
    for printed, expect_gain in ((False, False), (True, True)):
        A, B = ss.paper_matrices(MOTOR, x[4], printed=printed)
        dKE = MOTOR.J * x[3] * (A @ x)[3]
        if expect_gain:
            assert dKE > 0
        else:
            assert dKE == pytest.approx(-MOTOR.B * x[3] ** 2, rel=1e-12)


# --------------------------------------------------------------------------------------
# simulation
# --------------------------------------------------------------------------------------
def test_locked_rotor_current_step_zoh_exact_euler_closed_form():
    V, Ts, n = 12.0, 50e-6, 40
    u = [V / 2, -V / 2, 0.0, 0.0]
    x0 = [0.0, 0.0, 0.0, 0.0, math.pi / 3]
    k = np.arange(n + 1)
    a = Ts * MOTOR.R / MOTOR.Ls
    I_inf = V / (2 * MOTOR.R)
    xz = ss.simulate_statespace(MOTOR, x0, u, Ts, n, "zoh", locked_rotor=True)
    np.testing.assert_allclose(xz[:, 0], I_inf * (1 - np.exp(-a * k)), rtol=1e-10, atol=1e-14)
    xe = ss.simulate_statespace(MOTOR, x0, u, Ts, n, "euler", locked_rotor=True)
    np.testing.assert_allclose(xe[:, 0], I_inf * (1 - (1 - a) ** k), rtol=1e-10, atol=1e-14)
    for x in (xz, xe):
        np.testing.assert_allclose(x[:, 1], -x[:, 0], atol=1e-15)
        assert np.all(x[:, 2] == 0) and np.all(x[:, 3] == 0)
        assert np.all(x[:, 4] == math.pi / 3)
    assert xz[-1, 0] == pytest.approx(1.0714, abs=1e-3)


def test_printed_rotor_moves_from_rest_without_input():
    x0 = [0.0, 0.0, 0.0, 0.0, 1.0]
    xc = ss.simulate_statespace(MOTOR, x0, [0, 0, 0, 0], 50e-6, 200, "zoh", printed=False)
    xp = ss.simulate_statespace(MOTOR, x0, [0, 0, 0, 0], 50e-6, 200, "zoh", printed=True)
    np.testing.assert_array_equal(xc, np.broadcast_to(x0, xc.shape))
    assert xp[-1, 3] > 1e-3  # the spring from theta accelerates the rotor


def test_free_rotor_accelerates_with_positive_torque_and_theta_advances_at_p():
    x0 = [0.0, 0.0, 0.0, 0.0, math.pi / 3]
    V, Ts, n = 12.0, 5e-6, 100
    x = ss.simulate_statespace(MOTOR, x0, [V / 2, -V / 2, 0, 0], Ts, n, "zoh")
    assert x[-1, 3] > 0
    # dtheta_e/dt = p omega, integrated by the discrete model
    dtheta = np.diff(x[:, 4])
    assert np.all(dtheta >= 0)
    assert x[-1, 4] - x[0, 4] == pytest.approx(MOTOR.p * Ts * x[:-1, 3].sum(), rel=0.05)


def test_simulate_refuses_bad_input():
    x0 = np.zeros(5)
    with pytest.raises(ValueError, match="x0 has shape"):
        ss.simulate_statespace(MOTOR, np.zeros(4), np.zeros(4), 1e-5, 3)
    with pytest.raises(ValueError, match="u has shape"):
        ss.simulate_statespace(MOTOR, x0, np.zeros((2, 4)), 1e-5, 3)
    with pytest.raises(ValueError, match="n = 0"):
        ss.simulate_statespace(MOTOR, x0, np.zeros(4), 1e-5, 0)
    with pytest.raises(ValueError, match="Ts"):
        ss.simulate_statespace(MOTOR, x0, np.zeros(4), -1e-5, 3)
    with pytest.raises(ValueError, match="locked rotor"):
        ss.simulate_statespace(MOTOR, [0, 0, 0, 1.0, 0], np.zeros(4), 1e-5, 3, locked_rotor=True)
    with pytest.raises(TypeError, match="MotorPars"):
        ss.simulate_statespace({"R": 1}, x0, np.zeros(4), 1e-5, 3)


def test_per_step_input_rows_are_used():
    u = np.zeros((3, 4))
    u[1, :2] = [1.0, -1.0]
    x = ss.simulate_statespace(MOTOR, np.zeros(5), u, 1e-5, 3, "euler", locked_rotor=True)
    assert x[1, 0] == 0.0 and x[2, 0] == pytest.approx(1e-5 / MOTOR.Ls)


# --------------------------------------------------------------------------------------
# documentation
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", [n for n in ss.__all__ if callable(getattr(ss, n))])
def test_public_functions_document_every_argument(name):
    obj = getattr(ss, name)
    doc = inspect.getdoc(obj) or ""
    for pname in inspect.signature(obj).parameters:
        assert f"{pname} :" in doc, f"{name}: argument {pname!r} is not documented"


def test_no_plotting_imports():
    src = inspect.getsource(ss)
    assert "matplotlib" not in src and "ipywidgets" not in src


def test_motor_scaling_propagates():
    m = MotorPars(R=2.0, Ls=1e-3, ke=0.05, J=1e-6, B=1e-6, p=4)
    A, _ = ss.paper_matrices(m, 0.0, printed=False)
    assert A[4, 3] == 4 and A[0, 0] == pytest.approx(-2000.0)
    Ap, _ = ss.paper_matrices(m, 0.0, printed=True)
    assert Ap[3, 4] == 2.0 and Ap[4, 3] == -2.0
    assert ss.euler_stability_limit(m) == pytest.approx(1e-3)
