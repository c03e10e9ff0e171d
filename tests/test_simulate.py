"""The simulation core against reference figures computed from the motor's equations.

Every test here fails when the physics is wrong: a wrong current law, a missing diode,
a wrong star point or a leaky energy account moves the figures beyond their tolerance.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from bldc_course import DrivePars, MotorPars, ParameterError, SimCfg, params
from bldc_course.plant import back_emf_shape, emf_shape, hall_sector
from bldc_course.simulate import run_open_loop

M = MotorPars()
D = DrivePars()


def no_load_speed(motor=M, drive=D, duty=1.0):
    """Six-step steady state: duty Vdc = 2 ke w + 2 R i, 2 ke i = B w."""
    return duty * drive.Vdc / (2 * motor.ke + motor.R * motor.B / motor.ke)


# --- shapes and sectors ------------------------------------------------------------------
def test_kernel_shape_equals_vectorised_shape():
    th = np.linspace(-20, 20, 4001)
    for name, code in (("trapezoidal", 0), ("sinusoidal", 1)):
        vec = back_emf_shape(th, name)
        ker = np.array([emf_shape(x, code) for x in th])
        np.testing.assert_allclose(ker, vec, atol=1e-12)


def test_trapezoid_in_sector_equals_kernel_shape():
    """The six-step kernel's per-sector linear trapezoid (no wrapping, no branches) gives
    emf_shape's values in every sector, both directions, many turns either side of 0."""
    from bldc_course.plant import hall_count, trap_in_sector

    rng = np.random.default_rng(5)
    for th in rng.uniform(-60.0, 60.0, 3000):
        for direction in (1.0, -1.0):
            m = hall_count(th, direction)
            assert int(m) % 6 == hall_sector(th, direction)
            got = trap_in_sector(th, m, int(m) % 6)
            np.testing.assert_allclose(got, emf_shape(th, 0), rtol=0, atol=1e-13)


def test_hall_sector_picks_flat_tops():
    """In every sector the high phase has f = +1 and the low phase f = -1."""
    from bldc_course.inverter import HIGH, LOW

    for th in np.linspace(0.01, 4 * math.pi, 997):
        s = hall_sector(th, 0.0)
        f = back_emf_shape(th)
        assert f[HIGH[s]] == pytest.approx(1.0)
        assert f[LOW[s]] == pytest.approx(-1.0)


# --- reference figures -------------------------------------------------------------------
def test_locked_rotor_current_and_torque():
    r = run_open_loop("six-step", duty=1.0, duration=0.01, locked_rotor=True, theta0=0.3)
    assert r.stats["current_peak"] == pytest.approx(D.Vdc / (2 * M.R), rel=1e-9)  # 1.071 A
    assert r.stats["torque_mean"] == pytest.approx(2 * M.ke * D.Vdc / (2 * M.R), rel=1e-9)
    # the current rises with the electrical time constant Ls/R = 164 us
    i_end = D.Vdc / (2 * M.R)
    k = np.searchsorted(r.t, M.tau_e)
    i_hi = max(abs(r.ia[k]), abs(r.ib[k]), abs(r.ic[k]))
    assert i_hi == pytest.approx(i_end * (1 - math.exp(-r.t[k] / M.tau_e)), rel=1e-6)


@pytest.mark.parametrize("inverter", ["switching", "average"])
def test_no_load_speed_full_duty(inverter):
    r = run_open_loop("six-step", duty=1.0, duration=0.2, inverter=inverter)
    assert r.stats["speed_mean"] == pytest.approx(no_load_speed(), rel=2e-4)  # 127.6 rad/s


def test_no_load_speed_reverse():
    r = run_open_loop("six-step", duty=-1.0, duration=0.2)
    assert r.stats["speed_mean"] == pytest.approx(-no_load_speed(), rel=2e-4)


def test_no_load_speed_18V_and_line_to_line_ke():
    r = run_open_loop("six-step", duty=1.0, duration=0.2, drive=DrivePars(Vdc=18.0))
    assert r.stats["speed_mean"] == pytest.approx(no_load_speed(drive=DrivePars(Vdc=18)), 2e-4)
    m2 = MotorPars(ke=0.0235)
    r = run_open_loop("six-step", duty=1.0, duration=0.4, motor=m2)
    assert r.stats["speed_mean"] == pytest.approx(no_load_speed(motor=m2), rel=5e-4)


def test_electromechanical_time_constant():
    """The start-up at full duty follows the 0.61 ms time constant J 2R/(2ke)^2."""
    r = run_open_loop("six-step", duty=1.0, duration=0.01, dt_out=1e-5, inverter="average")
    w_end = no_load_speed()
    k = np.searchsorted(r.t, 5e-3)
    assert r.omega[k] == pytest.approx(w_end, rel=1e-3)
    # 63 % of the final speed is reached near tau_em + tau_e (second-order, small tau_e)
    t63 = r.t[np.argmax(r.omega > (1 - math.exp(-1)) * w_end)]
    assert 0.9 * M.tau_em() < t63 < M.tau_em() + 2 * M.tau_e


@pytest.mark.parametrize(
    "duty, TL",
    [(0.6, 0.02), (0.15, 0.0), (1.0, 0.05), (-0.7, -0.03)],
    ids=["loaded", "light-load-DCM", "full-duty-loaded", "reverse"],
)
def test_energy_balance_closes(duty, TL):
    r = run_open_loop("six-step", duty=duty, duration=0.3, load_torque=TL)
    e = r.energy
    assert e["dc"] > 0
    assert abs(e["residual"]) < 1e-3 * e["dc"]
    assert min(e["copper"], e["friction"], e["kinetic"]) > 0
    if TL:
        assert e["load"] * np.sign(TL) * np.sign(duty) > 0


@pytest.mark.parametrize("duty, TL", [(0.6, 0.02), (0.15, 0.0)])
def test_each_energy_term_is_what_the_series_say(duty, TL):
    """Each term on its own, against the sampled series (1 us samples): copper R int
    sum i^2, friction B int w^2, load TL int w, kinetic and magnetic from the end
    states. The balance alone (0.1 %) cannot see the magnetic term (1e-4 of dc) or
    friction in some cases; these can."""
    from scipy.integrate import trapezoid

    m = MotorPars()
    r = run_open_loop("six-step", duty=duty, duration=0.05, dt_out=1e-6, load_torque=TL)
    e, t = r.energy, r.t
    i2 = r.ia**2 + r.ib**2 + r.ic**2
    assert e["copper"] == pytest.approx(m.R * trapezoid(i2, t), rel=3e-3)
    assert e["friction"] == pytest.approx(m.B * trapezoid(r.omega**2, t), rel=2e-3)
    assert e["load"] == pytest.approx(TL * trapezoid(r.omega, t), rel=1e-6, abs=1e-15)
    assert e["kinetic"] == pytest.approx(0.5 * m.J * (r.omega[-1] ** 2 - r.omega[0] ** 2), rel=1e-9)
    assert e["magnetic"] == pytest.approx(0.5 * m.Ls * (i2[-1] - i2[0]), rel=1e-9, abs=1e-15)
    if TL:
        assert e["magnetic"] > 1e-5  # a current flows at the end: the check has teeth


def test_energy_balance_foc_and_sinusoidal():
    m = MotorPars(emf_shape="sinusoidal")
    r = run_open_loop("foc", v_dq=(0.0, 4.0), duration=0.2, motor=m, load_torque=0.01)
    e = r.energy
    assert abs(e["residual"]) < 1e-3 * e["dc"]


def test_floating_phase_diode_conducts_at_commutation():
    """After each commutation the outgoing phase freewheels through a diode: its terminal
    is clamped at a rail while its current decays to zero, then it floats."""
    r = run_open_loop("six-step", duty=0.6, duration=0.05, load_torque=0.02, dt_out=2e-6)
    k = r.t > 0.02
    ia, va = r.ia[k], r.va[k]
    sec = r.sector[k]
    # phase a floats in sectors 2 and 5 (HIGH/LOW tables): there, after the commutation,
    # either a clamped terminal (0 or Vdc) with current, or no current and a floating
    # terminal strictly inside the rails
    floating = np.isin(sec, (2, 5))
    with_current = floating & (np.abs(ia) > 1e-9)
    assert with_current.any() and (floating & (ia == 0)).any()
    clamped = np.isclose(va[with_current], 0) | np.isclose(va[with_current], D.Vdc)
    assert clamped.all()
    free = floating & (ia == 0)
    assert ((va[free] > -1e-9) & (va[free] < D.Vdc + 1e-9)).all()


def test_sum_of_currents_is_zero():
    r = run_open_loop("six-step", duty=0.4, duration=0.05, load_torque=0.01, dt_out=3e-6)
    assert np.abs(r.ia + r.ib + r.ic).max() < 1e-12


# --- fidelity, refinement, sampling ------------------------------------------------------
def test_average_and_switching_agree_in_continuous_conduction():
    """Mean speed within 0.5 % (the issue asks 2 %; they differ by 0.24 % for six-step
    and 0.02 % for FOC: a 1 % error in either model fails)."""
    kw = dict(duty=0.6, duration=0.3, load_torque=0.02)
    sw = run_open_loop("six-step", inverter="switching", **kw)
    av = run_open_loop("six-step", inverter="average", **kw)
    assert av.stats["speed_mean"] == pytest.approx(sw.stats["speed_mean"], rel=0.005)
    kw = dict(v_dq=(0.0, 5.0), duration=0.2, load_torque=0.02)
    sw = run_open_loop("foc", inverter="switching", **kw)
    av = run_open_loop("foc", inverter="average", **kw)
    assert av.stats["speed_mean"] == pytest.approx(sw.stats["speed_mean"], rel=0.005)


def test_average_disagrees_at_light_load():
    """A finding, kept: at light load H-PWM/L-ON conducts discontinuously, the off-time
    terminal floats at the back-EMF, and the speed rises far above duty * no-load speed;
    the duty-averaged model cannot show it."""
    sw = run_open_loop("six-step", duty=0.15, duration=0.3)
    av = run_open_loop("six-step", duty=0.15, duration=0.3, inverter="average")
    assert av.stats["speed_mean"] == pytest.approx(0.15 * no_load_speed(), rel=0.01)
    assert sw.stats["speed_mean"] > 3 * av.stats["speed_mean"]


@pytest.mark.parametrize(
    "scheme, fidelity, command, TL",
    [
        ("six-step", "switching", 0.6, 0.02),
        ("six-step", "switching", 0.15, 0.0),
        ("six-step", "average", 0.6, 0.02),
        ("six-step", "average", 0.15, 0.0),
        ("foc", "switching", 5.0, 0.02),
        ("foc", "average", 5.0, 0.02),
    ],
)
def test_refining_the_integration_changes_little(scheme, fidelity, command, TL):
    """The default interval cap of every scheme and fidelity against a 4x finer one."""
    if scheme == "six-step":
        kw = dict(duty=command)
    else:
        kw = dict(v_dq=(0.0, command))
    kw.update(duration=0.3, load_torque=TL)
    h = SimCfg(fidelity=fidelity).step(scheme, MotorPars())
    assert h == params.DT_MAX_DEFAULT[(scheme, fidelity)]
    a = run_open_loop(scheme, cfg=SimCfg(fidelity=fidelity), **kw).stats
    b = run_open_loop(scheme, cfg=SimCfg(fidelity=fidelity, dt_max=h / 4), **kw).stats
    for key in ("speed_mean", "current_peak", "torque_ripple"):
        assert a[key] == pytest.approx(b[key], rel=5e-3), key


def test_long_intervals_need_the_corrected_freeze_speed():
    """Duty 0.3 at 0.01 N m leaves the 35 us off-time in one interval of the 50 us cap.

    Frozen at the speed predicted from its start, where the torque is high, the back-EMF
    is too high while the torque falls; the corrected freeze speed (intervals over
    ``dt_correct``) puts the default back on a 6.25 us reference (where no interval is
    corrected), and turning it off shows the error it removes.
    """
    kw = dict(duty=0.3, load_torque=0.01, duration=0.3)
    assert SimCfg().correct_above("six-step") == 25e-6
    assert SimCfg().correct_above("foc") == math.inf
    ref = run_open_loop("six-step", cfg=SimCfg(dt_max=6.25e-6), **kw).stats
    good = run_open_loop("six-step", **kw).stats
    bad = run_open_loop("six-step", cfg=SimCfg(dt_correct=math.inf), **kw).stats
    assert good["speed_mean"] == pytest.approx(ref["speed_mean"], rel=5e-4)
    assert good["torque_ripple"] == pytest.approx(ref["torque_ripple"], rel=2e-3)
    assert bad["speed_mean"] < ref["speed_mean"] * (1 - 2e-3)
    assert bad["torque_ripple"] > ref["torque_ripple"] * (1 + 1e-2)


def test_default_step_is_capped_at_the_electrical_time_constant():
    fast = MotorPars(Ls=MotorPars().R * 20e-6)  # Ls/R = 20 us, below every default
    assert SimCfg().step("foc", fast) == pytest.approx(20e-6)
    assert SimCfg(dt_max=5e-6).step("foc", fast) == 5e-6
    run_open_loop("foc", v_dq=(0.0, 2.0), duration=0.005, motor=fast)  # not refused


def test_torque_ripple_independent_of_output_rate():
    kw = dict(duty=0.6, duration=0.2, load_torque=0.02)
    ripples = [
        run_open_loop("six-step", dt_out=dt, **kw).stats["torque_ripple"]
        for dt in (None, 1e-5, 3.3e-4, 7e-3)
    ]
    assert np.ptp(ripples) == 0.0
    r = run_open_loop("six-step", dt_out=1e-5, **kw)
    # the bin means integrate to the same mean as the kernel's own statistics
    k = r.t > r.window[0] + 1e-12
    assert r.torque_mean[k].mean() == pytest.approx(r.stats["torque_mean"], rel=1e-9)


def test_foc_open_loop_constant_torque_sinusoidal_motor():
    """A sinusoidal motor under FOC-style voltage vectors runs with small torque ripple,
    the trapezoidal one with more (the shape harmonics)."""
    kw = dict(v_dq=(0.0, 5.0), duration=0.2, load_torque=0.02)
    sin_ = run_open_loop("foc", motor=MotorPars(emf_shape="sinusoidal"), **kw).stats
    trap = run_open_loop("foc", **kw).stats
    assert sin_["torque_ripple"] < 0.5 * trap["torque_ripple"]
    assert sin_["torque_ripple"] < 0.1


# --- batch, JIT ----------------------------------------------------------------------------
def test_batch_equals_one_at_a_time():
    duties = [0.3, -0.5, 0.8, 1.0]
    batch = run_open_loop("six-step", duty=duties, duration=0.05, load_torque=0.01)
    for k, d in enumerate(duties):
        one = run_open_loop("six-step", duty=d, duration=0.05, load_torque=0.01)
        np.testing.assert_array_equal(batch.omega[k], one.omega)
        np.testing.assert_array_equal(batch.ia[k], one.ia)
        assert batch.energy["dc"][k] == one.energy["dc"]


def test_disable_jit_runs_the_same_code():
    code = (
        "import json; from bldc_course.simulate import run_open_loop as r;"
        "x = r('six-step', duty=0.7, duration=0.002, load_torque=0.01);"
        "y = r('foc', v_dq=(0.5, 4.0), duration=0.001);"
        "print(json.dumps([x.omega.tolist(), x.ia.tolist(), y.ib.tolist()]))"
    )
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    w, ia, ib = json.loads(out.stdout)
    x = run_open_loop("six-step", duty=0.7, duration=0.002, load_torque=0.01)
    y = run_open_loop("foc", v_dq=(0.5, 4.0), duration=0.001)
    np.testing.assert_allclose(w, x.omega, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ia, x.ia, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ib, y.ib, rtol=1e-12, atol=1e-12)


# --- refusals --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: MotorPars(R=0.0), "R"),
        (lambda: MotorPars(R=-1.0), "R"),
        (lambda: MotorPars(Ls=float("nan")), "Ls"),
        (lambda: MotorPars(p=3.5), "p"),
        (lambda: MotorPars(ke=float("inf")), "ke"),
        (lambda: MotorPars(J=0), "J"),
        (lambda: MotorPars(B=-1e-9), "B"),
        (lambda: MotorPars(emf_shape="square"), "emf_shape"),
        (lambda: DrivePars(Vdc=0), "Vdc"),
        (lambda: DrivePars(f_pwm=2e6), "f_pwm"),
        (lambda: DrivePars(f_pwm=float("nan")), "f_pwm"),
        (lambda: SimCfg(dt_max=0), "dt_max"),
        (lambda: SimCfg(dt_correct=-1e-6), "dt_correct"),
        (lambda: SimCfg(dt_correct=float("nan")), "dt_correct"),
        (lambda: SimCfg(fidelity="exact"), "fidelity"),
    ],
)
def test_non_physical_parameters_are_refused(make, field):
    with pytest.raises(ParameterError, match=field):
        make()


def test_pwm_frequency_the_step_cannot_resolve():
    with pytest.raises(ParameterError, match="f_pwm"):
        run_open_loop(
            "six-step", duty=0.5, duration=0.01, drive=DrivePars(f_pwm=1e6),
            cfg=SimCfg(t_res=1e-8),
        )  # fmt: skip
    with pytest.raises(ParameterError, match="dt_max"):
        run_open_loop("six-step", duty=0.5, duration=0.01, cfg=SimCfg(dt_max=1e-3))


@pytest.mark.parametrize(
    "kw, word",
    [
        (dict(duty=1.5), "duty"),
        (dict(duty=float("nan")), "duty"),
        (dict(duty=0.5, duration=-1), "duration"),
        (dict(duty=0.5, duration=1e-5), "duration"),
        (dict(duty=0.5, load_torque=float("nan")), "load_torque"),
        (dict(duty=0.5, inverter="exact"), "inverter"),
        (dict(), "duty"),
        (dict(duty=0.5, dt_out=0.0), "dt_out"),
    ],
)
def test_bad_simulation_input_is_refused(kw, word):
    with pytest.raises(ParameterError, match=word):
        run_open_loop("six-step", **{"duration": 0.01, **kw})


def test_a_run_too_large_for_memory_is_refused_before_it_starts(monkeypatch):
    """A long run at a fine output rate gets a clear refusal naming its size and the fix,
    from every entry point and from the command line, instead of filling the memory (the
    machine is made to report 64 MiB, of which 32 MiB are allowed: a 3 s closed-loop run
    of one candidate, 6 MiB, passes, ten candidates or a 20 s run do not)."""
    import bldc_course.cli as cli
    from bldc_course import guards

    S = sys.modules["bldc_course.simulate"]  # (the package's ``simulate`` is the function)
    monkeypatch.setattr(guards, "physical_memory", lambda: 64 * 2**20)
    guards.check_memory(1, 30_001, 60_000)  # one candidate for 3 s
    for call in (
        lambda: S.run_open_loop("six-step", duty=0.5, duration=20.0, dt_out=1e-4),
        lambda: S.simulate("six-step", duration=20.0),
        lambda: S.simulate("six-step", np.ones((10, 3)), duration=3.0),
        lambda: S.simulate_speed("six-step", duration=20.0),
    ):
        with pytest.raises(ParameterError, match=r"GiB.*dt_out"):
            call()
    assert cli.main(["simulate", "--scheme", "six-step", "--duration", "20"]) == 2


def test_inlined_one_minus_exp_is_expm1_to_rounding():
    """The kernel's inlined series for 1 - exp(-h/tau) against libm, over its range and the
    libm fallback beyond it."""
    from bldc_course.kernel import _one_minus_exp

    for y in np.concatenate([np.linspace(1e-12, 0.35, 2001), [0.3500001, 0.6, 1.0]]):
        ref = -math.expm1(-y)
        assert abs(_one_minus_exp(y) - ref) <= 4.5e-16 * ref, y


def test_inlined_diode_zero_time_is_exact_to_rounding():
    """The kernel's series for a diode current's zero time tau log(1 - i/a) against
    120-bit arithmetic, over the series' range (zeros up to 0.34 tau), both signs of the
    current, and the log1p fallback beyond it; a term left out fails (the last one is
    5e-16 of the result at the range's end), as does a wrong coefficient below z^8."""
    import mpmath

    from bldc_course.kernel import _diode_zero_time

    mpmath.mp.prec = 120
    tau = 1.64e-4
    rng = np.random.default_rng(0)
    ys = np.concatenate([np.geomspace(1e-12, 0.4, 400), rng.uniform(0.0, 0.4, 400),
                         [0.4000001, 0.8, 1.7]])  # fmt: skip
    for y in ys:
        for a in (1.3, -0.02):
            i = -y * a
            exact = mpmath.mpf(tau) * mpmath.log1p(-mpmath.mpf(i) / mpmath.mpf(a))
            got = _diode_zero_time(i, a, tau)
            assert abs(got - float(exact)) <= 4e-16 * float(exact), (y, a)


def test_every_job_runs_the_one_compiled_kernel():
    """Open loop (both fidelities, cached constant inputs) and closed loop call the kernel
    with the same array types, so it is compiled once: a second signature (e.g. a
    read-only input array) would cost students a second compilation of the kernel."""
    import bldc_course.kernel as K
    from bldc_course.simulate import default_trajectory, simulate

    run_open_loop("six-step", duty=0.6, duration=0.002)
    run_open_loop("six-step", duty=0.6, duration=0.002, inverter="average")
    run_open_loop("foc", v_dq=(0.0, 2.0), duration=0.002, load_torque=lambda t: 0.0 * t)
    simulate("six-step", trajectory=default_trajectory(), duration=0.05)
    assert len(K.run_batch.signatures) == 1, K.run_batch.signatures


def test_a_single_candidate_reports_the_figures_of_its_batch_row():
    """One candidate's energies and statistics (Python floats) equal those of the same
    candidate in a batch (arrays), to the bit, and have the same names."""
    one = run_open_loop("six-step", duty=0.6, duration=0.05, load_torque=0.01)
    two = run_open_loop("six-step", duty=[0.6, 0.3], duration=0.05, load_torque=0.01)
    assert one.stats.keys() == two.stats.keys() and one.energy.keys() == two.energy.keys()
    for k, v in one.stats.items():
        assert v == two.stats[k][0], k
    for k, v in one.energy.items():
        assert v == two.energy[k][0], k
    np.testing.assert_array_equal(one.t, two.t)
    np.testing.assert_array_equal(one.torque_sq_mean, two.torque_sq_mean[0])


def test_a_single_closed_loop_candidate_reports_its_batch_row():
    """The same for the cascade: objectives, statistics and energies of one gain set equal
    those of its row in a batch, to the bit."""
    from bldc_course.defaults import default_gains
    from bldc_course.simulate import default_trajectory, simulate

    tr = default_trajectory()
    g = default_gains("six-step")["position"]
    one = simulate("six-step", g, trajectory=tr, duration=0.3)
    two = simulate("six-step", [g, 0.8 * np.asarray(g)], trajectory=tr, duration=0.3)
    for a, b in ((one.objectives, two.objectives), (one.stats, two.stats),
                 (one.energy, two.energy)):  # fmt: skip
        assert a.keys() == b.keys()
        for k, v in a.items():
            assert v == b[k][0], k
    np.testing.assert_array_equal(one.theta_m, two.theta_m[0])


def test_kept_settings_follow_the_arguments():
    """simulate() keeps the kernel's settings of recent calls (per value) and the last
    sampled trajectory (by identity): alternating motors, loops, trajectories and gains
    gives each call its own result, and the first call's again when it comes back."""
    from bldc_course.simulate import LoopCfg, default_trajectory, simulate
    from bldc_course.trajectory import random_trajectory

    m, m2 = MotorPars(), MotorPars().scaled(R=1.2)
    tr, tr2 = default_trajectory(), random_trajectory(seed=5)
    calls = [
        dict(motor=m, trajectory=tr),
        dict(motor=m2, trajectory=tr),
        dict(motor=m, trajectory=tr2),
        dict(motor=m, trajectory=tr, loop=LoopCfg(w_max=80.0)),
        dict(motor=m, trajectory=tr, speed_gains=[0.004, 0.2]),
    ]
    first = [simulate("six-step", duration=0.2, **kw).objectives["iae"] for kw in calls]
    assert len(set(first)) == len(first)  # every change of argument changes the result
    again = [simulate("six-step", duration=0.2, **kw).objectives["iae"] for kw in calls[::-1]]
    assert again[::-1] == first


def test_a_prepared_run_equals_simulate_to_the_bit():
    """ClosedLoop(...).run(gains), called several times and for a batch, is simulate(...)
    to the bit; so are OpenLoop and SpeedLoop against their one-call forms."""
    from bldc_course.simulate import ClosedLoop, OpenLoop, SpeedLoop, simulate, simulate_speed

    gains = np.array([[300.0, 1000.0, 0.0], [900.0, 2500.0, 0.1]])
    for scheme in ("six-step", "foc"):
        run = ClosedLoop(scheme, duration=0.2, load_torque=0.003)
        for g in (gains[0], gains, gains[1]):
            a, b = run.run(g), simulate(scheme, g, duration=0.2, load_torque=0.003)
            for k in ("iae", "thd", "final_error", "hold_error"):
                np.testing.assert_array_equal(a.objectives[k], b.objectives[k])
            np.testing.assert_array_equal(a.torque_mean, b.torque_mean)
            assert a.settings == b.settings
    o = OpenLoop(duration=0.02, load_torque=0.01)
    np.testing.assert_array_equal(o.run(duty=0.4).omega, run_open_loop(duty=0.4, duration=0.02,
                                  load_torque=0.01).omega)  # fmt: skip
    s = SpeedLoop("foc", duration=0.02)
    np.testing.assert_array_equal(
        s.run([0.02, 8.0]).omega, simulate_speed("foc", [0.02, 8.0], duration=0.02).omega
    )
