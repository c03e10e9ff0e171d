"""Controllers and the closed cascade: each test fails when a control law is wrong."""

import math

import numpy as np
import pytest

from bldc_course import control as ctl
from bldc_course.defaults import default_gains
from bldc_course.params import ParameterError
from bldc_course.simulate import LoopCfg, simulate
from bldc_course.trajectory import Trajectory

Ts = 5e-5


def run_pid(r, y, kp, ki, kd, Tf, umax):
    """The compiled pid_step driven over arrays, as the kernel calls it."""
    I = D = 0.0
    out = []
    for k in range(len(y)):
        yp = y[k - 1] if k else y[0]
        u, I, D = ctl.pid_step(I, D, yp, r[k], y[k], kp, ki, kd, Tf, Ts, umax)
        out.append(u)
    return np.array(out)


def test_pid_equals_the_law_by_hand():
    rng = np.random.default_rng(1)
    r = np.repeat(rng.uniform(-1, 1, 20), 10)
    y = np.cumsum(rng.normal(0, 0.01, r.size))
    kp, ki, kd, Tf, umax = 40.0, 900.0, 0.05, 2e-4, 25.0
    u = run_pid(r, y, kp, ki, kd, Tf, umax)
    # by hand, the first three samples
    e0 = r[0] - y[0]
    assert u[0] == pytest.approx(kp * e0 + ki * Ts * e0)
    D1 = -kd / (Tf + Ts) * (y[1] - y[0])
    e1 = r[1] - y[1]
    assert u[1] == pytest.approx(kp * e1 + ki * Ts * (e0 + e1) + D1)
    np.testing.assert_allclose(u, ctl.pid_reference(r, y, kp, ki, kd, Tf, Ts, umax), rtol=1e-12)


def test_pi_equals_the_backward_form_of_the_linear_design():
    e = np.sin(np.arange(50) * 0.3)
    u = ctl.pi_reference(e, np.zeros_like(e), 2.0, 300.0, Ts, 1e9)
    np.testing.assert_allclose(u, 2.0 * e + 300.0 * Ts * np.cumsum(e), rtol=1e-12)


def test_kernels_pi_step_equals_the_law_by_hand():
    """The compiled pi_step (the kernel's speed and current PIs), unsaturated and
    saturated, against the law by hand and against pi_reference sample by sample."""
    rng = np.random.default_rng(2)
    r = np.repeat(rng.uniform(-1, 1, 30), 10)
    y = np.cumsum(rng.normal(0, 0.02, r.size))
    kp, ki = 0.7, 400.0
    for umax in (1e9, 0.5):  # linear, and saturating part of the time
        I, u = 0.0, []
        for k in range(r.size):
            uk, I = ctl.pi_step(I, r[k], y[k], kp, ki, Ts, umax)
            u.append(uk)
        u = np.array(u)
        np.testing.assert_allclose(u, ctl.pi_reference(r, y, kp, ki, Ts, umax), rtol=1e-12)
    e0, e1 = r[0] - y[0], r[1] - y[1]
    u0, I0 = ctl.pi_step(0.0, r[0], y[0], kp, ki, Ts, 1e9)
    assert u0 == pytest.approx(kp * e0 + ki * Ts * e0) and I0 == pytest.approx(ki * Ts * e0)
    u1, _ = ctl.pi_step(I0, r[1], y[1], kp, ki, Ts, 1e9)
    assert u1 == pytest.approx(kp * e1 + ki * Ts * (e0 + e1))  # backward: e[k] counts at k
    assert np.mean(np.abs(u) >= 0.5 - 1e-12) > 0.1  # the saturated case did saturate


def test_no_derivative_kick_on_a_setpoint_step():
    r = np.r_[np.zeros(10), np.ones(10)]
    y = np.zeros(20)
    u = run_pid(r, y, 0.0, 0.0, 1.0, 1e-4, 1e9)
    assert np.all(u == 0.0)  # a reference step moves no derivative term
    u2 = run_pid(np.zeros(20), r, 0.0, 0.0, 1.0, 1e-4, 1e9)
    assert u2[10] < -1000  # a measurement step does


def test_anti_windup_bounds_the_integrator_and_recovers_faster():
    """The kernel's compiled PI and PID on a plant that saturates (an integrator, output
    limit 0.2): with their clamping the integrator stays bounded and the overshoot is
    less than half of that of the same law without it (the limit applied outside, after
    an unclamped controller)."""

    def closed(step):
        y, I, out = 0.0, 0.0, []
        for _ in range(4000):
            u, I = step(I, 1.0, y)
            y += Ts * 20.0 * u
            out.append((y, I))
        return np.array(out)

    def pid(umax):
        def step(I, r, y):
            u, I, _ = ctl.pid_step(I, 0.0, y, r, y, 1.0, 50.0, 0.0, 0.0, Ts, umax)
            return u, I

        return step

    def windup(step):
        def outside(I, r, y):
            u, I = step(I, r, y)
            return min(max(u, -0.2), 0.2), I

        return outside

    cases = {
        "pi_step": (lambda I, r, y: ctl.pi_step(I, r, y, 1.0, 50.0, Ts, 0.2),
                    windup(lambda I, r, y: ctl.pi_step(I, r, y, 1.0, 50.0, Ts, 1e9))),
        "pid_step": (pid(0.2), windup(pid(1e9))),
    }  # fmt: skip
    for name, (clamped, unclamped) in cases.items():
        a, b = closed(clamped), closed(unclamped)
        assert np.abs(a[:, 1]).max() < 0.25 < np.abs(b[:, 1]).max(), name
        assert a[:, 0].max() - 1.0 < 0.5 * (b[:, 0].max() - 1.0), name
    # saturated from the first step, the PID's integrator does not move at all
    I = 0.0
    for _ in range(1000):
        _, I, _ = ctl.pid_step(I, 0.0, 0.0, 10.0, 0.0, 1.0, 100.0, 0.0, 0.0, Ts, 0.5)
    assert I == 0.0


def test_clarke_park_round_trip_and_constant_dq():
    th = np.linspace(0, 4 * math.pi, 50)
    for vd, vq in ((0.3, -1.2), (1.0, 0.0)):
        for t in th:
            va, vb, vc = ctl.inv_park_abc(vd, vq, t)
            assert va + vb + vc == pytest.approx(0.0, abs=1e-12)
            d, q = ctl.park(va, vb, vc, t)
            assert (d, q) == pytest.approx((vd, vq), abs=1e-12)
    # a balanced set along the back-EMF maps to a constant +q
    for t in th:
        f = np.sin([t, t - 2 * math.pi / 3, t + 2 * math.pi / 3])
        d, q = ctl.park(*f, t)
        assert (d, q) == pytest.approx((0.0, 1.0), abs=1e-12)


# --- closed loop -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def defaults():
    return {s: simulate(s) for s in ("six-step", "foc")}


@pytest.mark.parametrize("scheme", ["six-step", "foc"])
def test_default_gains_settle_on_the_default_trajectory(defaults, scheme):
    r = defaults[scheme]
    assert not r.objectives["failed"]
    assert r.objectives["final_error"] < 1e-3  # rad, after the 0.2 s final hold
    # every move (the rotor starts on the first target) is within 12 mrad of its hold
    # from 0.06 s after it on (speed-limited at 100 rad/s, moves of up to 6 rad): 3-10
    # mrad here, the position integrator taking the rest away during the hold
    err = np.abs(r.theta_ref - r.theta_m)
    assert np.all(err[r.t < 0.1] == 0.0)
    for t0 in (0.1, 0.2, 0.3, 0.4):
        k = (r.t > t0 + 0.06) & (r.t < t0 + 0.1)
        assert err[k].max() < 0.012


@pytest.mark.parametrize("scheme", ["six-step", "foc"])
def test_load_step_is_rejected(scheme):
    traj = Trajectory(0.4, (0.0,), (1.0,), load_steps=((0.2, 0.03),))
    r = simulate(scheme, trajectory=traj)
    err = r.theta_ref - r.theta_m
    k_dip = (r.t > 0.2) & (r.t < 0.25)
    assert np.abs(err[k_dip]).max() > 1e-4  # the step is felt ...
    assert abs(err[-1]) < 1e-3  # ... and the integral action removes it


@pytest.mark.parametrize("scheme", ["six-step", "foc"])
def test_unstable_gains_take_the_penalty_path(scheme):
    """Huge gains stay bounded by the cascade's saturations: finite objectives, dominated
    by the stable gains, and (the largest) flagged as not settled; negative gains are
    positive feedback and refused before the run (tests/test_bad_runs.py has the rest)."""
    g = np.array([[300.0, 1000.0, 0.0], [1e7, 1e10, 10.0], [1e12, 1e12, 1e12]])
    r = simulate(scheme, position_gains=g)
    o = r.objectives
    assert not o["failed"].any() and o["settled"][0] and not o["settled"][2]
    assert all(np.isfinite(o[k]).all() for k in ("iae", "thd", "final_error"))
    assert o["iae"][2] > o["iae"][0] and o["thd"][2] > 10 * o["thd"][0]
    assert o["final_error"][2] > 0.1
    with pytest.raises(ParameterError, match="position_gains: kp.*-300.*>= 0"):
        simulate(scheme, position_gains=[[300.0, 1000.0, 0.0], [-300.0, 0.0, 0.0]])
    with pytest.raises(ParameterError, match="speed_gains: kp = -0.5.*>= 0"):
        simulate(scheme, position_gains=[300.0, 1000.0, 0.0], speed_gains=[-0.5, -100.0])


@pytest.mark.parametrize("scheme", ["six-step", "foc"])
def test_a_diverging_run_is_aborted_flagged_and_penalised(scheme):
    """The saturated cascade keeps unstable gains bounded (above), so divergence is
    forced: a load torque of -50 N m drives the rotor far past any speed the drive can
    reach. The kernel's guard (100x the no-load speed) aborts the run; the candidate is
    flagged, gets both penalties, and every series stays finite, holding its last
    sample; without the load the same gains are fine."""
    from bldc_course.objectives import PENALTY_IAE, PENALTY_THD

    g = np.array([[300.0, 1000.0, 0.0]])
    ok = simulate(scheme, g[0], duration=0.2)
    r = simulate(scheme, g, duration=0.2, load_torque=-50.0)
    assert bool(r.stats["failed"][0]) and bool(r.objectives["failed"][0])
    assert r.objectives["iae"][0] == PENALTY_IAE and r.objectives["thd"][0] == PENALTY_THD
    assert r.objectives["final_error"][0] == PENALTY_IAE
    for name in ("omega", "theta_m", "ia", "torque", "torque_mean", "command"):
        x = getattr(r, name)[0]
        assert np.all(np.isfinite(x)), name
        assert x[-1] == x[-2] == x[-50], name  # held after the abort
    assert np.max(np.abs(r.omega)) > 50 * 127.6  # it did run away before the abort
    assert not ok.objectives["failed"] and ok.objectives["iae"] < 1.0


def test_same_seed_same_objectives_to_the_bit():
    g = [[300.0, 1000.0, 0.0], [100.0, 0.0, 0.02]]
    a = simulate("six-step", position_gains=g, seed=3).objectives
    b = simulate("six-step", position_gains=g, seed=3).objectives
    c = simulate("six-step", position_gains=g, seed=4).objectives
    assert np.array_equal(a["iae"], b["iae"]) and np.array_equal(a["thd"], b["thd"])
    assert not np.array_equal(a["iae"], c["iae"])


def test_one_call_leaks_nothing_into_the_next():
    """A constant load added on one call does not reach the next, and an equal trajectory
    built anew gives the same run (nothing a call makes is kept for another)."""
    from bldc_course.simulate import default_trajectory

    tr = default_trajectory(seed=2, duration=0.3)
    g = [300.0, 1000.0, 0.0]
    plain = simulate("six-step", position_gains=g, trajectory=tr)
    loaded = simulate("six-step", position_gains=g, trajectory=tr, load_torque=0.01)
    again = simulate("six-step", position_gains=g, trajectory=default_trajectory(2, 0.3))
    fresh = simulate("six-step", position_gains=g, trajectory=tr)
    assert loaded.objectives["iae"] != plain.objectives["iae"]
    for r in (again, fresh):
        assert r.objectives["iae"] == plain.objectives["iae"]
        assert r.objectives["thd"] == plain.objectives["thd"]


def test_closed_loop_objectives_are_the_public_functions_of_its_series():
    """simulate's f1 and f2 take a compiled shortcut on the kernel's own samples; they
    must equal iae() and torque_distortion() of the result's series, to the bit."""
    from bldc_course import objectives as obj

    g = np.array([default_gains("six-step")["position"]]) * np.array([[1.0], [1.3]])
    r = simulate("six-step", position_gains=g, duration=0.3)
    fs = 1.0 / (r.t[1] - r.t[0])
    f1 = obj.iae(r.t, r.theta_ref, r.theta_m)
    f2 = obj.torque_distortion(r.torque_mean[:, 1:], fs, torque_sq=r.torque_sq_mean[:, 1:])
    np.testing.assert_array_equal(r.objectives["iae"], f1)
    np.testing.assert_array_equal(r.objectives["thd"], f2)


def test_batch_equals_single_closed_loop():
    g = np.array([[300.0, 1000.0, 0.0], [100.0, 0.0, 0.02], [50.0, 100.0, 0.0]])
    batch = simulate("foc", position_gains=g)
    for k in range(3):
        one = simulate("foc", position_gains=g[k])
        np.testing.assert_array_equal(batch.theta_m[k], one.theta_m)
        assert batch.objectives["thd"][k] == one.objectives["thd"]


def test_foc_has_less_torque_ripple_than_six_step_at_comparable_tracking(defaults):
    """The paper's expectation: with the same position gains both schemes track alike
    (the speed limit sets the move time) and FOC distorts the torque less, on the paper's
    trapezoidal-EMF motor and on a sinusoidal one, where FOC is the matched drive."""
    from bldc_course.params import MotorPars

    six, foc = defaults["six-step"].objectives, defaults["foc"].objectives
    assert abs(foc["iae"] - six["iae"]) < 0.05 * six["iae"]
    assert foc["thd"] < six["thd"]
    m = MotorPars(emf_shape="sinusoidal")
    six = simulate("six-step", motor=m).objectives
    foc = simulate("foc", motor=m).objectives
    assert abs(foc["iae"] - six["iae"]) < 0.1 * six["iae"]
    assert foc["thd"] < six["thd"]


def test_sensors_encoder_and_hall():
    base = simulate("six-step").objectives
    enc = simulate("six-step", loop=LoopCfg(encoder_bits=12, speed_sensor="encoder")).objectives
    assert not enc["failed"] and enc["final_error"] < 5e-3  # 12 bits: 1.5 mrad quantum
    assert enc["thd"] > base["thd"]  # the differenced speed is noisy: more torque ripple
    # A finding, kept: speed from Hall edges (60 electrical degrees apart, none at
    # standstill) cannot carry the speed PI designed for ideal sensing; holding a
    # position then limit-cycles.  The lecture shows it; here it is pinned as a number.
    hall = simulate("six-step", loop=LoopCfg(speed_sensor="hall")).objectives
    assert not hall["failed"] and np.isfinite(hall["iae"])
    assert hall["iae"] > 3 * base["iae"]


def test_slower_outer_loops_still_track():
    r = simulate("foc", loop=LoopCfg(n_pos=10, n_spd=2))
    assert not r.objectives["failed"] and r.objectives["final_error"] < 5e-3


def test_editing_a_results_settings_leaves_the_next_run_alone():
    """A result's settings are its own copies: writing into them (as a student exploring
    a result might) must not change the defaults every later simulation uses."""
    r = simulate("six-step", duration=0.05)
    r.settings["loop"]["w_max"] = -1.0
    r.settings["motor"]["R"] = 0.0
    again = simulate("six-step", duration=0.05)
    assert again.settings["loop"]["w_max"] == LoopCfg().w_max
    assert again.settings["motor"]["R"] > 0.0
    assert again.objectives["iae"] == r.objectives["iae"]


def test_bad_loop_settings_are_refused():
    for kw, word in (
        (dict(w_max=-1), "w_max"),
        (dict(n_pos=0), "n_pos"),
        (dict(encoder_bits=40), "encoder_bits"),
        (dict(speed_sensor="radar"), "speed_sensor"),
    ):
        with pytest.raises(ParameterError, match=word):
            LoopCfg(**kw)
    with pytest.raises(ParameterError, match="position_gains"):
        simulate("six-step", position_gains=[1.0, 2.0])
    with pytest.raises(ParameterError, match="position_gains"):
        simulate("six-step", position_gains=[1.0, float("nan"), 0.0])
    # f2 needs a record of at least 1/f_cut: refused up front, naming the duration
    with pytest.raises(ParameterError, match="duration = 0.01 s.*1/f_cut = 0.02 s"):
        simulate("six-step", duration=0.01)
    with pytest.raises(ParameterError, match="f_cut"):
        simulate("six-step", duration=0.05, f_cut=6000.0)


def test_cli_refuses_a_closed_loop_too_short_for_f2_in_one_line():
    import subprocess
    import sys

    p = subprocess.run(
        [sys.executable, "-m", "bldc_course", "simulate", "--scheme", "foc", "--duration",
         "0.01", "--json"], capture_output=True, text=True,
    )  # fmt: skip
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip().startswith("error: duration = 0.01 s")
    assert len(p.stderr.strip().splitlines()) == 1


def test_default_gains_documented_units():
    d = default_gains("foc")
    assert len(d["position"]) == 3 and len(d["speed"]) == 2 and d["Tf"] > 0
