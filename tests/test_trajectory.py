"""Tests of bldc_course.trajectory: determinism, bounds, holds, ramps, load steps."""

import math

import numpy as np
import pytest
from scipy import stats

from bldc_course.trajectory import Trajectory, random_trajectory

T_GRID = np.linspace(0.0, 0.6, 12_001)


def test_defaults_are_the_documented_tuning_reference():
    tr = random_trajectory()
    assert tr.duration == 0.6 and tr.seed == 0 and tr.ramp == 0.0
    np.testing.assert_allclose(tr.times, [0.0, 0.1, 0.2, 0.3, 0.4], atol=1e-15)
    assert tr.final_hold == pytest.approx(0.2, abs=1e-12)
    assert all(abs(x) <= math.pi for x in tr.targets)


def test_same_seed_same_reference_to_the_bit_and_other_seed_differs():
    a = random_trajectory(seed=7).reference(T_GRID)
    b = random_trajectory(seed=7).reference(T_GRID)
    assert a.tobytes() == b.tobytes()
    c = random_trajectory(seed=8).reference(T_GRID)
    assert not np.array_equal(a, c)
    # the targets are the documented draw of numpy's default_rng(seed)
    expected = np.random.default_rng(7).uniform(-math.pi, math.pi, 5)
    assert random_trajectory(seed=7).targets == tuple(expected.tolist())


def test_targets_uniform_within_bounds():
    amp = 2.0
    tr = random_trajectory(duration=5.0, interval=0.001, hold_final=0.0, amplitude=amp, seed=3)
    x = np.asarray(tr.targets)
    assert x.size == 5001
    assert np.all(np.abs(x) <= amp)
    # fixed seed: deterministic; a wrong range or distribution gives p ~ 0
    assert stats.kstest(x, stats.uniform(loc=-amp, scale=2 * amp).cdf).pvalue > 1e-3
    assert x.min() < -0.99 * amp and x.max() > 0.99 * amp


@pytest.mark.parametrize("ramp", [0.0, 0.03, 0.1])
def test_reference_stays_within_bounds_of_each_move(ramp):
    for seed in range(20):
        tr = random_trajectory(seed=seed, ramp=ramp, hold_final=0.2 - ramp)
        r = tr.reference(T_GRID)
        lo = min(min(tr.targets), tr.theta0)
        hi = max(max(tr.targets), tr.theta0)
        assert np.all((r >= lo) & (r <= hi))
        assert np.all(np.abs(r) <= math.pi)


def test_steps_take_the_new_target_at_the_move_time():
    tr = random_trajectory(seed=1)
    for i, (ti, xi) in enumerate(zip(tr.times, tr.targets, strict=True)):
        assert tr.reference(ti) == xi
        before = tr.theta0 if i == 0 else tr.targets[i - 1]
        if ti > 0:
            assert tr.reference(ti - 1e-9) == before
    assert tr.reference(-1.0) == tr.theta0
    assert tr.reference(5.0) == tr.targets[-1]


def test_final_hold_is_constant_at_the_last_target():
    for ramp in (0.0, 0.05):
        tr = random_trajectory(seed=4, ramp=ramp, hold_final=0.15)
        assert tr.final_hold >= 0.15 - 1e-12
        t = np.linspace(tr.duration - tr.final_hold, tr.duration, 1001)
        np.testing.assert_array_equal(tr.reference(t), tr.targets[-1])


def test_raised_cosine_ramp_is_c1():
    ramp = 0.02
    tr = random_trajectory(seed=2, ramp=ramp)
    a, b, t0 = tr.theta0, tr.targets[0], tr.times[0]
    assert tr.reference(t0 + ramp / 2) == pytest.approx((a + b) / 2, abs=1e-14)
    h = 1e-7
    for i, ti in enumerate(tr.times):
        start = tr.theta0 if i == 0 else tr.targets[i - 1]
        dx = tr.targets[i] - start
        # slope at each end of the ramp is 0 (C1); its peak is pi dx / (2 ramp) at mid-ramp
        for te in (ti, ti + ramp):
            slope = (tr.reference(te + h) - tr.reference(te - h)) / (2 * h) if te > h else 0.0
            assert abs(slope) < 1e-3 * abs(math.pi * dx / (2 * ramp)) + 1e-9
        mid = ti + ramp / 2
        slope = (tr.reference(mid + h) - tr.reference(mid - h)) / (2 * h)
        assert slope == pytest.approx(math.pi * dx / (2 * ramp), rel=1e-6)


def test_vectorised_equals_pointwise():
    tr = random_trajectory(seed=5, ramp=0.04, load_steps=[(0.2, 0.01), (0.45, -0.005)])
    t = np.random.default_rng(0).uniform(-0.1, 0.7, 300)
    r, tl = tr.sample(t)
    assert r.shape == t.shape and tl.shape == t.shape
    np.testing.assert_array_equal(r, [tr.reference(float(x)) for x in t])
    np.testing.assert_array_equal(tl, [tr.load_torque(float(x)) for x in t])
    assert tr.reference(t.reshape(20, 15)).shape == (20, 15)


def test_load_steps_are_levels():
    tr = random_trajectory(load_steps=[(0.25, 0.01), (0.5, 0.0)])
    np.testing.assert_array_equal(
        tr.load_torque([0.0, 0.2499, 0.25, 0.4, 0.5, 0.6]), [0, 0, 0.01, 0.01, 0.0, 0.0]
    )
    tr2 = random_trajectory().with_load_step(0.45, 0.02)
    assert tr2.load_torque(0.44) == 0.0 and tr2.load_torque(0.45) == 0.02
    assert tr2.reference(0.3) == random_trajectory().reference(0.3)
    assert np.all(random_trajectory().load_torque(T_GRID) == 0.0)


def test_n_moves_and_interval():
    tr = random_trajectory(duration=1.0, n_moves=3, interval=0.2, hold_final=0.3)
    np.testing.assert_allclose(tr.times, [0.0, 0.2, 0.4])
    assert tr.final_hold == pytest.approx(0.6)
    # as many as fit: (1.0 - 0.3 - 0.05) / 0.1 -> 7 gaps, 8 moves
    assert random_trajectory(duration=1.0, hold_final=0.3, ramp=0.05).n_moves == 7
    assert random_trajectory(duration=1.0, hold_final=0.3).n_moves == 8


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(duration=0.0), "duration"),
        (dict(duration=-1.0), "duration"),
        (dict(duration=float("nan")), "duration"),
        (dict(hold_final=0.6), "hold_final"),
        (dict(hold_final=-0.1), "hold_final"),
        (dict(amplitude=float("inf")), "amplitude"),
        (dict(amplitude=-1.0), "amplitude"),
        (dict(interval=0.0), "interval"),
        (dict(ramp=0.2), "ramp"),
        (dict(ramp=-0.01), "ramp"),
        (dict(n_moves=6), "n_moves"),
        (dict(n_moves=0), "n_moves"),
        (dict(seed=-1), "seed"),
        (dict(seed=1.5), "seed"),
        (dict(load_steps=[(0.3, 0.01), (0.2, 0.0)]), "load_steps"),
        (dict(load_steps=[(0.3, float("nan"))]), "load_steps"),
        (dict(load_steps=[0.3]), "load_steps"),
    ],
)
def test_random_trajectory_refuses_bad_arguments(kwargs, name):
    with pytest.raises(ValueError, match=name):
        random_trajectory(**kwargs)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(times=(0.0, 0.1), targets=(1.0,)), "targets"),
        (dict(times=(0.2, 0.1), targets=(1.0, 2.0)), "times"),
        (dict(times=(), targets=()), "times"),
        (dict(times=(0.0, 0.1), targets=(1.0, 2.0), ramp=0.2), "ramp"),
        (dict(times=(0.0, 0.9), targets=(1.0, 2.0), ramp=0.2), "duration"),
        (dict(times=(0.0,), targets=(np.nan,)), "targets"),
    ],
)
def test_trajectory_refuses_inconsistent_fields(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Trajectory(duration=1.0, **kwargs)


def test_reference_refuses_non_finite_times():
    with pytest.raises(ValueError, match="t contains NaN"):
        random_trajectory().reference([0.1, np.nan])


def test_time_optimal_motion_obeys_newton_and_the_drives_limits():
    """The ripple-free reference motion: stops on every target, never exceeds w_max, its
    torque is Newton's J w' + B w of its own motion and lies on the drive's torque-speed
    line while accelerating (full duty) and braking (full reverse duty); a short move
    peaks below w_max; the current's lag keeps the torque's area and lowers f2."""
    from bldc_course import DrivePars, MotorPars
    from bldc_course import objectives as obj
    from bldc_course.trajectory import time_optimal_motion

    m, d = MotorPars(), DrivePars()
    tr = Trajectory(duration=0.3, times=(0.0, 0.05, 0.15), targets=(0.5, -2.0, -1.95))
    fs = 1e5
    t, th, T = time_optimal_motion(tr, m, d, w_max=100.0, fs=fs)
    for t1, target in zip((0.15, 0.3), tr.targets[1:], strict=True):
        assert th[np.searchsorted(t, t1) - 1] == pytest.approx(target, abs=1e-9)
    assert th[0] == 0.5  # starts where simulate() starts the rotor
    w = np.gradient(th, 1 / fs)
    assert np.max(np.abs(w)) <= 100.0 + 1e-6
    short = (t > 0.15) & (t < 0.2)
    assert 1.0 < np.max(np.abs(w[short])) < 0.9 * 100.0  # a 0.05 rad move: no cruise
    # Newton on the motion, away from the kinks between phases
    newton = m.J * np.gradient(w, 1 / fs) + m.B * w
    jump = np.abs(np.diff(T)) > 0.05 * np.abs(T).max()  # the steps between phases
    near = np.convolve(np.r_[jump, False].astype(float), np.ones(7), mode="same") > 0
    smooth = ~near
    assert 0.9 < smooth.mean() < 1.0
    np.testing.assert_allclose(newton[smooth], T[smooth], atol=2e-4 * np.abs(T).max())
    # on the torque-speed line: T = +-ke (Vdc -+ 2 ke |w|) / R while accelerating / braking
    line = m.ke * (d.Vdc - 2 * m.ke * np.abs(w)) / m.R
    brake = m.ke * (d.Vdc + 2 * m.ke * np.abs(w)) / m.R
    on_limit = np.isclose(np.abs(T), line, rtol=1e-3) | np.isclose(np.abs(T), brake, rtol=1e-3)
    moving = np.abs(T) > 0.01
    assert np.mean(on_limit[moving & smooth]) > 0.99
    # the current's lag: same area, smoother edges, lower f2
    _, _, T_lag = time_optimal_motion(tr, m, d, w_max=100.0, fs=fs, current_lag=True)
    assert np.sum(T_lag) == pytest.approx(np.sum(T), rel=1e-6, abs=1e-9)
    f2 = [obj.torque_distortion(x.reshape(-1, 10).mean(axis=1), 1e4) for x in (T, T_lag)]
    assert f2[1] < f2[0]


def test_time_optimal_motion_refuses_what_it_cannot_do():
    from bldc_course import DrivePars, MotorPars
    from bldc_course.trajectory import time_optimal_motion

    m, d = MotorPars(), DrivePars()
    tr = random_trajectory()
    with pytest.raises(ValueError, match="w_max"):
        time_optimal_motion(tr, m, d, w_max=200.0)
    with pytest.raises(ValueError, match="duty_max"):
        time_optimal_motion(tr, m, d, w_max=100.0, duty_max=1.5)
    crowded = Trajectory(duration=0.1, times=(0.0, 0.01, 0.02), targets=(0.0, 3.0, 0.0))
    with pytest.raises(ValueError, match="does not end"):
        time_optimal_motion(crowded, m, d, w_max=100.0)


# --- the smooth reference (issue 19) ----------------------------------------------------
from bldc_course.trajectory import (  # noqa: E402
    SmoothTrajectory,
    drive_limits,
    reference_trajectory,
    smooth_trajectory,
)


@pytest.mark.parametrize("seed", [0, 1, 5, 11])
def test_smooth_reference_respects_its_limits_and_the_drives(seed):
    tr = smooth_trajectory(seed=seed)
    w_lim, _ = drive_limits()
    a_lim = drive_limits(speed=tr.v_max)[1]
    assert tr.v_max <= w_lim and tr.a_max <= a_lim
    dt = 2e-6
    t = np.arange(0.0, tr.duration, dt)
    r = tr.reference(t)
    v = np.diff(r) / dt
    a = np.diff(v) / dt
    j = np.diff(a) / dt
    # numerical derivatives: speed and acceleration within their limits to the
    # differencing error, jerk to one sample's rounding (a jerk phase ends inside a step)
    assert np.max(np.abs(v)) <= tr.v_max * (1 + 1e-6)
    assert np.max(np.abs(a)) <= tr.a_max * (1 + 1e-3)
    assert np.max(np.abs(j)) <= tr.j_max * (1 + 1e-2)
    # continuous: no step anywhere (a step of 1 rad would be 5e5 rad/s here)
    assert np.max(np.abs(v)) > 0.5 * tr.v_max


def test_smooth_reference_has_holds_and_reaches_each_target():
    tr = smooth_trajectory(seed=2)
    assert tr.n_moves >= 2 and tr.final_hold >= 0.15 - 1e-12
    prev_end = 0.0
    for t0, t1, x in zip(tr.times, tr.move_ends, tr.targets, strict=True):
        assert t0 - prev_end >= 0.03 - 1e-12  # a hold before every move
        hold = np.linspace(t1, t1 + 0.02, 50)
        assert np.all(tr.reference(hold) == x)  # at rest on the target, exactly
        prev_end = t1
    assert np.all(tr.reference(np.linspace(0, tr.times[0], 20)) == tr.theta0)


def test_smooth_reference_same_seed_same_bits():
    t = np.linspace(0, 0.6, 6001)
    a = smooth_trajectory(seed=4).reference(t)
    assert a.tobytes() == smooth_trajectory(seed=4).reference(t).tobytes()
    assert not np.array_equal(a, smooth_trajectory(seed=5).reference(t))
    assert reference_trajectory("smooth", seed=4) == smooth_trajectory(seed=4)
    assert reference_trajectory("steps", seed=4) == random_trajectory(seed=4)


@pytest.mark.parametrize(
    "kw, match",
    [({"v_max": 150.0}, "v_max = 150.0 rad/s: allowed is 0 < v_max <= 100"),
     ({"a_max": 1e6}, "a_max = 1000000.0 rad/s\\^2: allowed is 0 < a_max <="),
     ({"j_max": -1.0}, "j_max = -1.0: allowed is j_max > 0"),
     ({"seed": -1}, "seed = -1: must be a whole number >= 0"),
     ({"hold": (0.05, 0.01)}, "hold\\[1\\] = 0.01"),
     ({"duration": 0.17}, "not one move"),
     ({"hold_final": 1.0}, "hold_final = 1.0 s: must be shorter")],
)  # fmt: skip
def test_smooth_reference_refuses_bad_input_in_one_line(kw, match):
    with pytest.raises(ValueError, match=match) as err:
        smooth_trajectory(**kw)
    assert "\n" not in str(err.value)


def test_smooth_trajectory_refuses_overlapping_moves():
    with pytest.raises(ValueError, match="move 0 ends at .* after the next move starts"):
        SmoothTrajectory(duration=1.0, times=(0.0, 0.01), targets=(3.0, 0.0))
    with pytest.raises(ValueError, match="ramp"):
        SmoothTrajectory(duration=1.0, times=(0.0,), targets=(0.1,), ramp=0.1)
    with pytest.raises(ValueError, match="reference = 'ramp'"):
        reference_trajectory("ramp")


def test_loop_limits_are_the_default_cascades():
    from bldc_course.simulate import LoopCfg
    from bldc_course.trajectory import LOOP_LIMITS

    assert LOOP_LIMITS == {k: getattr(LoopCfg(), k) for k in LOOP_LIMITS}
    assert drive_limits(loop=LoopCfg()) == drive_limits()
    assert drive_limits(loop=LoopCfg(w_max=60.0))[0] == 60.0
