"""Runs that are physically meaningless say so (issue 16, part B).

Every bad input ends in one of two ways: refused before the run with one line naming what
was wrong and what is allowed (``ParameterError`` in the API, exit code 2 and one stderr
line on the command line, never a traceback), or a result flagged ``failed`` (or, closed
loop, not ``settled``) with a one-line reason. Valid runs keep their figures and stay well
inside every new tolerance.
"""

import json
import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from bldc_course import guards as G  # noqa: E402
from bldc_course import objectives as obj
from bldc_course import result as R  # noqa: E402
from bldc_course.display import markdown_table
from bldc_course.params import DrivePars, MotorPars, ParameterError, SimCfg
from bldc_course.simulate import run_open_loop, simulate, simulate_speed
from bldc_course.trajectory import Trajectory, time_optimal_motion

S = sys.modules["bldc_course.simulate"]  # (the package's ``simulate`` is the function)
ROOT = Path(__file__).resolve().parent.parent
M, D = MotorPars(), DrivePars()
W_NL = D.Vdc / (2 * M.ke)  # no-load speed, 127.66 rad/s
T_STALL = M.ke * D.Vdc / M.R  # stall torque, 0.1007 N m


def cli(*args):
    """``python -m bldc_course simulate ARGS`` in a subprocess: (returncode, stdout, stderr)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run(
        [sys.executable, "-m", "bldc_course", "simulate", *args],
        capture_output=True, text=True, env=env, cwd=ROOT,
    )  # fmt: skip
    return p.returncode, p.stdout, p.stderr


def strict_json(text):
    """Parse JSON refusing NaN and inf (``json.loads`` accepts them by default)."""

    def refuse(name):
        raise ValueError(f"non-finite {name} in the output")

    return json.loads(text, parse_constant=refuse)


def refused_in_one_line(rc, err, start):
    assert rc == 2 and "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: " + start), err


# --- 1. gains ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: simulate(position_gains=[300.0, 1000.0, -1.0], duration=0.1), r"kd \(-\) = -1"),
        (lambda: simulate(position_gains=[[300, 1000, 0], [300, -1, 0]], duration=0.1),
         r"ki \(1/s\^2\) = -1 in row 1"),
        (lambda: simulate(speed_gains=[0.01, -1.0], duration=0.1), "speed_gains: ki = -1"),
        (lambda: simulate("foc", current_gains=[-1.0, 100.0], duration=0.1),
         r"current_gains: kp \(V/A\) = -1"),
        (lambda: simulate_speed(speed_gains=[-0.01, 1.0]), "speed_gains: kp = -0.01"),
        (lambda: simulate_speed("foc", current_gains=[5.0, -1.0]), "current_gains: ki"),
    ],
)  # fmt: skip
def test_negative_gains_are_refused_naming_the_gain_and_the_range(call, match):
    with pytest.raises(ParameterError, match=match + r".*allowed are finite gains >= 0"):
        call()


def test_cli_refuses_a_negative_position_gain_in_one_line():
    rc, _, err = cli("--position-gains=-300,1000,0", "--json")
    refused_in_one_line(rc, err, "position_gains: kp (1/s) = -300")


def test_huge_gains_are_a_valid_run_flagged_not_settled():
    """Gains of 1e12 drive the cascade into a chattering limit cycle at its saturations:
    a bounded, numerically sound run (no failure, the energy balance closes) that ends
    more than a radian off target. It is flagged not settled, with the reason; the
    default gains in the same batch settle to about 1 mrad."""
    r = simulate(position_gains=[[300.0, 1000.0, 0.0], [1e12, 1e12, 1e12]])
    o = r.objectives
    assert not o["failed"].any() and list(o["settled"]) == [True, False]
    assert o["hold_error"][0] < 2e-3 and o["hold_error"][1] > 1.0
    assert r.stats["energy_error"][1] < 1e-3
    assert r.reason(0) is None
    why = r.reason(1)
    assert why.startswith("not settled: the position error reaches 1.") and "0.05 rad" in why
    s = r.summary(1)
    assert s["settled"] is False and s["failed"] is False and s["reason"] == why
    assert s["torque_ripple"] is None  # a mean of 2e-14 N m: no relative ripple


def test_cli_reports_a_limit_cycle_as_not_settled_with_its_reason():
    rc, out, err = cli("--position-gains=1e12,1e12,1e12", "--json")
    assert rc == 0 and "Traceback" not in err
    d = strict_json(out)
    assert d["settled"] is False and d["failed"] is False
    assert d["hold_error"] > obj.SETTLE_TOL and d["reason"].startswith("not settled")
    assert d["torque_ripple"] is None and d["torque_ac_rms"] > 0.01


def test_hold_error_takes_the_second_half_of_the_final_hold():
    """The final hold is where the reference keeps its last value (from sample 6 here);
    its second half starts at sample 8, so the larger errors before it do not count."""
    r = np.array([0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0, 2.0])
    m = np.array([0.0, 0.0, 0.5, 0.9, 1.0, 1.0, 1.0, 1.5, 1.9, 2.02, 1.99])
    err, start = obj.hold_error(r, m)
    assert start == 8 and err == pytest.approx(0.1)
    # rows: one settled, one oscillating, one NaN in the window; the reference shared
    rows = np.vstack([m, m + np.where(np.arange(11) % 2, 0.3, -0.3), m])
    rows[2, -1] = np.nan
    err, start = obj.hold_error(r, rows)
    assert err[0] == pytest.approx(0.1) and err[1] == pytest.approx(0.4) and np.isnan(err[2])
    assert list(start) == [8, 8, 8]
    # a reference moving to its end leaves its last sample: the final error
    ramp = np.linspace(0.0, 1.0, 11)
    assert obj.hold_error(ramp, ramp - 0.01) == (pytest.approx(0.01), 10)
    with pytest.raises(ValueError, match="rows"):
        obj.hold_error(np.vstack([r, r]), rows)
    with pytest.raises(ValueError, match="reference contains NaN"):
        obj.hold_error(np.full(11, np.nan), m)


# --- 2. speeds, loads, energy balance ------------------------------------------------------------
def test_an_initial_speed_beyond_ten_no_load_speeds_is_refused():
    with pytest.raises(ParameterError, match=r"omega0 = 10000 rad/s: allowed is \|omega0\| "
                       r"<= 1276.6 rad/s, 10 x the no-load speed"):  # fmt: skip
        run_open_loop(duty=0.5, duration=0.01, omega0=1e4)
    # within the range: a generator run whose energy balance still closes
    r = run_open_loop("foc", v_dq=(0.0, 6.0), duration=0.02, omega0=-9.9 * W_NL)
    assert not r.stats["failed"] and r.stats["energy_error"] < 5e-3 and r.reason() is None


def test_a_broken_energy_balance_fails_the_run_with_the_reason(monkeypatch):
    """The brief's case: 1e4 rad/s (78 no-load speeds) leaves a residual of 3 J in an
    energy turnover of 24 J. Let through the range check, the run is flagged failed,
    the reason naming the balance and the range where the numerics hold."""
    monkeypatch.setattr(G, "OMEGA0_MAX", 100.0)
    r = run_open_loop(duty=0.5, duration=0.05, omega0=1e4)
    assert not r.stats["diverged"] and r.stats["failed"]
    assert r.stats["energy_error"] > 2 * R.ENERGY_TOL
    s = r.summary()
    assert s["failed"] and s["reason"].startswith("the numerics do not hold: the energy balance")
    assert "holds for speeds up to about 100 x the no-load speed (12766 rad/s)" in s["reason"]


def test_valid_runs_close_the_energy_balance_far_inside_the_tolerance():
    """The default open and closed loops of both schemes, a loaded and a locked rotor:
    an energy error below a tenth of ENERGY_TOL (they are near 1e-4)."""
    runs = [
        run_open_loop(duty=0.6, duration=0.05, load_torque=0.02),
        run_open_loop("foc", v_dq=(0.0, 8.0), duration=0.05),
        run_open_loop(duty=0.5, duration=0.01, locked_rotor=True),
        simulate("foc", duration=0.3),
    ]
    for r in runs:
        assert r.stats["energy_error"] < 0.1 * R.ENERGY_TOL and not r.stats["failed"]


@pytest.mark.parametrize(
    "call",
    [
        lambda: simulate(load_torque=1e6),
        lambda: run_open_loop(duty=0.5, duration=0.01, load_torque=-1e6),
        lambda: run_open_loop(duty=0.5, duration=0.01, load_torque=lambda t: 1e6 * (t > 0.005)),
        lambda: simulate_speed(load_torque=200.0),
        lambda: simulate(trajectory=Trajectory(0.3, (0.0,), (1.0,), load_steps=((0.1, 500.0),))),
    ],
)
def test_a_load_beyond_a_thousand_stall_torques_is_refused(call):
    with pytest.raises(ParameterError, match=r"allowed is at most 100.714 N m, 1000 x the stall"):
        call()


def test_cli_refuses_an_absurd_load_and_flags_a_runaway():
    rc, _, err = cli("--load-torque", "1e6", "--json")
    refused_in_one_line(rc, err, "trajectory and load_torque: |load torque| up to 1e+06 N m")
    # ten stall torques are allowed, and more than the motor holds at any speed: the rotor
    # runs away to the kernel's guard, which stops the run; flagged, with the reason
    rc, out, err = cli("--load-torque", "1", "--duration", "0.1", "--json")
    assert rc == 0 and "Traceback" not in err
    d = strict_json(out)
    assert d["failed"] is True and d["reason"].startswith("diverged: at t = ")
    assert d["speed_mean"] is None  # stopped before the statistics window
    assert d["window_end"] == d["window_start"] == 0.05


def test_an_angle_beyond_what_a_double_resolves_is_refused():
    with pytest.raises(ParameterError, match=r"theta0 = 1e\+20 rad: allowed is \|theta0\| <= "):
        run_open_loop(duty=0.5, duration=0.01, theta0=1e20)
    far = Trajectory(0.3, (0.0,), (1e7,), theta0=1e7)
    with pytest.raises(ParameterError, match=r"trajectory.reference up to 1e\+07 rad"):
        simulate(trajectory=far)


# --- 3. ripple and the statistics window -----------------------------------------------------
def test_readme_example_gives_the_ripple_in_newton_metres_and_its_window():
    """README: a closed loop whose mean torque is 2e-6 N m; the relative ripple would be
    2319 (an RMS over nearly nothing), so it is null and the AC RMS is given in N m,
    with the window the statistics cover: the second half of the 0.6 s run."""
    rc, out, err = cli("--scheme", "foc", "--position-gains", "300,1000,0", "--seed", "1", "--json")
    assert rc == 0 and "Traceback" not in err
    d = strict_json(out)
    assert (d["window_start"], d["window_end"]) == (0.3, 0.6)
    assert d["torque_ripple"] is None and abs(d["torque_mean"]) < 1e-5
    assert 1e-3 < d["torque_ac_rms"] < 1e-2 and d["settled"] is True and d["reason"] is None
    rc, out, err = cli("--scheme", "foc", "--position-gains", "300,1000,0", "--seed", "1")
    assert rc == 0
    text = out.splitlines()
    assert text[0].split()[:3] == ["window_start", "0.3", "s"] and "statistics window" in text[0]
    assert any(line.split()[:3] == ["torque_ac_rms", f"{d['torque_ac_rms']:.6g}", "N"]
               for line in text)  # fmt: skip
    assert any(line.startswith("torque_ripple") and "see torque_ac_rms" in line for line in text)


def test_summary_ripple_is_relative_only_with_a_meaningful_mean():
    """A loaded open loop: a mean well above a tenth of the RMS gives the ratio, the same
    as the statistics, and ``torque_ac_rms`` is that ratio times the mean."""
    r = run_open_loop(duty=0.6, duration=0.05, load_torque=0.02, dt_out=3.3e-4)
    s = r.summary()
    assert s["torque_ripple"] == r.stats["torque_ripple"]
    assert s["torque_ac_rms"] == pytest.approx(s["torque_ripple"] * abs(s["torque_mean"]))
    # the window: stats_from 0.5 of the run, to its end (not to the last output sample)
    assert (s["window_start"], s["window_end"]) == (pytest.approx(0.025), pytest.approx(0.05))
    assert r.t[-1] < 0.05
    # no load: the mean is the friction torque, 7e-5 N m, still eight times the AC RMS,
    # so a ratio; a closed loop's hold and moves average to nearly nothing: no ratio
    free = run_open_loop(duty=1.0, duration=0.2).summary()
    assert free["torque_ripple"] == pytest.approx(0.1266, rel=1e-3)
    hold = simulate(duration=0.3).summary()
    assert hold["torque_ripple"] is None and hold["torque_ac_rms"] > 0


# --- 4. torque_distortion and ripple_ratio: rounding near zero ----------------------------------
def test_torque_distortion_takes_a_denormal_rounding_of_the_bin_means():
    """A bin whose torque is 2.3e-162 N m: its square rounds to the denormal 5e-324 and the
    mean of squares to 0. That is rounding (a double has no relative precision there),
    not a mean of squares below the squared mean: f2 as for the consistent input."""
    fs, n = 1e3, 1000
    t = np.arange(n) / fs
    x = 0.01 * np.sin(2 * np.pi * 5 * t) + 1e-3 * np.sin(2 * np.pi * 300 * t)
    x[-100:] = 2.3e-162
    sq = x * x
    assert sq[-1] == 5e-324
    bad = sq.copy()
    bad[-100:] = 0.0
    f2 = obj.torque_distortion(x, fs, 50.0, torque_sq=bad)
    assert f2 == obj.torque_distortion(x, fs, 50.0, torque_sq=sq) and 0.05 < f2 < 0.2
    assert obj.ripple_ratio(2.3e-162, 0.0) == obj.ripple_ratio(2.3e-162, 5e-324)
    # a genuinely inconsistent input is still refused, naming the bin with plain numbers
    wrong = sq.copy()
    wrong[10] = 0.5 * sq[10]
    with pytest.raises(ValueError, match=r"torque_sq\[10\] = [0-9.e-]+ < torque\[10\]\*\*2"):
        obj.torque_distortion(x, fs, 50.0, torque_sq=wrong)
    with pytest.raises(ValueError, match="below the square of the mean"):
        obj.ripple_ratio(1e-3, 0.5e-6)


def test_the_lagged_time_optimal_torque_of_lecture_4_has_an_f2():
    """The case that raised: the fastest motion's torque through the current's lag decays
    to denormals in the holds; its 100 us bin means of the torque and of its square."""
    from bldc_course.simulate import default_trajectory

    _, _, T = time_optimal_motion(default_trajectory(), M, D, w_max=100.0, current_lag=True)
    x, sq = T.reshape(-1, 10).mean(axis=1), (T**2).reshape(-1, 10).mean(axis=1)
    assert np.any(sq < x * x)  # the rounding that was refused
    assert 1.0 < obj.torque_distortion(x, 1e4, torque_sq=sq) < 10.0


# --- 5. Markdown tables ------------------------------------------------------------------------
def test_markdown_table_escapes_pipes_in_titles_and_cells():
    text = markdown_table(["scheme", "max |S|"], [["six-step", "|x| = 1.3"], ["foc", 2.0]])
    lines = text.splitlines()
    assert lines[0] == r"| scheme | max \|S\| |"
    assert lines[2] == r"| six-step | \|x\| = 1.3 |"
    for line in lines:  # every line has two cells: three unescaped pipes
        assert len(line.replace(r"\|", "")) - len(line.replace(r"\|", "").replace("|", "")) == 3


# --- 6. runs too long for their electrical time constant ------------------------------------------
def test_an_inductance_whose_time_constant_the_kernel_cannot_resolve_is_refused():
    """Ls = 1 pH: Ls/R = 0.18 ps caps the intervals below the 1 ns event resolution;
    six-step took 30 s for 10 ms (the kernel zeroed gigabytes of window schedule), FOC
    silently computed nothing (every window below t_res was skipped: zero energies)."""
    for scheme, kw in (("six-step", dict(duty=0.5)), ("foc", dict(v_dq=(0.0, 6.0)))):
        for Ls in (1e-12, 1e-9):
            with pytest.raises(ParameterError, match=r"Ls/R = .* s caps the kernel's intervals "
                               r"below twice the event resolution.*allowed is Ls/R >= 2 t_res, "
                               r"here Ls >= 1.12e-08 H"):  # fmt: skip
                run_open_loop(scheme, duration=0.01, motor=MotorPars(Ls=Ls), **kw)
    with pytest.raises(ParameterError, match=r"SimCfg.dt_max = 1e-09 s caps"):
        run_open_loop(duty=0.5, duration=0.01, cfg=SimCfg(dt_max=1e-9))


def test_the_interval_estimate_matches_the_kernel():
    """The estimate per PWM period against the kernel's count: a 3.6 ns time constant
    (14 000 intervals a period) and the default motor (about 2 and 5)."""
    fast = MotorPars(Ls=2e-8)
    r = run_open_loop(duty=0.5, duration=0.002, motor=fast, dt_out=1e-4)
    est = G.intervals_per_period(fast, D, SimCfg(), "six-step")[1]
    assert r.stats["n_intervals"] / 40 == pytest.approx(est, rel=0.05)
    for scheme in ("six-step", "foc"):
        res = simulate(scheme, duration=0.3)
        est = G.intervals_per_period(M, D, SimCfg(), scheme)[1]
        assert 0.5 * est <= res.stats["n_intervals"] / 6000 <= 1.5 * est


def test_a_huge_run_is_refused_and_a_long_one_warns_in_one_line(monkeypatch):
    big = (r"about 2.8e\+11 kernel intervals .* by the electrical time constant Ls/R = "
           r"3.57e-09 s.*allowed are at most 1e\+10")  # fmt: skip
    with pytest.raises(ParameterError, match=big):
        run_open_loop(duty=0.5, duration=1000.0, motor=MotorPars(Ls=2e-8), dt_out=1.0)
    monkeypatch.setattr(G, "INTERVALS_WARN", 1e5)  # 5.6e5 for this run
    with pytest.warns(RuntimeWarning, match=r"about 5.6e\+05 kernel intervals") as rec:
        run_open_loop(duty=0.5, duration=0.002, motor=MotorPars(Ls=2e-8), dt_out=1e-4)
    assert len(rec) == 1 and "\n" not in str(rec[0].message)


def test_normal_runs_do_not_warn():
    """The default motor, a 40-candidate batch and the lectures' motor variants."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        simulate("foc", np.tile([300.0, 1000.0, 0.0], (40, 1)), duration=0.3)
        for motor in (MotorPars(ke=M.ke / 2), M.scaled(R=1.5, Ls=0.5, J=3.0),
                      MotorPars(emf_shape="sinusoidal")):  # fmt: skip
            run_open_loop(duty=0.6, duration=0.05, motor=motor)
    est = G.intervals_per_period(M, D, SimCfg(), "foc")[1] * 50 * 12000
    assert est < 0.1 * G.INTERVALS_WARN  # a population of 50 on the 0.6 s trajectory


def test_a_schedule_too_large_for_memory_is_refused(monkeypatch):
    """With a finer event resolution the 1 pH motor's cap is allowed, and the kernel
    would need 2.8e8 back-EMF windows per PWM period: refused on the memory it needs."""
    monkeypatch.setattr(G, "physical_memory", lambda: 2**30)
    with pytest.raises(ParameterError, match=r"kernel's schedule of 280000000 back-EMF"):
        run_open_loop(duty=0.5, duration=0.01, motor=MotorPars(Ls=1e-12),
                      cfg=SimCfg(t_res=1e-14))  # fmt: skip


# --- other bad inputs ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: run_open_loop(duty="a", duration=0.01), "duty = 'a': must be a number"),
        (lambda: run_open_loop(duty=0.5, duration=0.01, load_torque="x"), "load_torque = 'x'"),
        (lambda: run_open_loop(duty=0.5, duration=0.01, load_torque=lambda t: np.ones(3)),
         "load_torque: the function"),
        (lambda: run_open_loop(duty=0.5, duration=0.01, stats_from="half"), "stats_from = 'half'"),
        (lambda: run_open_loop(duty=0.5, duration=0.01, omega0=math.nan), "omega0 = nan"),
        (lambda: run_open_loop(duty=0.5, duration=0.01, dt_out=1e-320), "dt_out = 1e-320: all"),
        (lambda: run_open_loop(duty=0.5, duration=0.01, dt_out=-1.0), "dt_out = -1.0"),
        (lambda: simulate(duration=0.1, load_torque=np.ones(3)), "load_torque = array"),
        (lambda: simulate(duration=0.1, dt_out="a"), "dt_out = 'a'"),
        (lambda: simulate(duration=0.1, trajectory="abc"), "trajectory = 'abc': must be a"),
        (lambda: simulate(seed=-1), "seed = -1"),
        (lambda: simulate(duration=0.1, drive=DrivePars(Vdc=1e300)), "no default gains"),
        (lambda: simulate(duration=0.1, motor=MotorPars(J=1e300)), "no default gains"),
        (lambda: simulate_speed(t_step=math.nan), "t_step = nan"),
        (lambda: simulate_speed(t_step="a"), "t_step = 'a'"),
        (lambda: simulate_speed(speed_ref=lambda t: np.ones(2)), "speed_ref: the function"),
        (lambda: simulate_speed("foc", current_gains=[1.0, 2.0, 3.0]), "current_gains = "),
    ],
)  # fmt: skip
def test_other_bad_inputs_are_refused_in_one_line(call, match):
    with pytest.raises(ParameterError, match=match) as e:
        call()
    assert "\n" not in str(e.value)


def test_absurd_motor_values_fail_with_a_reason_instead_of_a_silent_nan():
    """1e300 V on the DC link overflows the currents at once: the kernel's guard stops
    the run and the reason says so; the command line prints null for the non-finite
    energies (valid JSON) instead of NaN."""
    r = run_open_loop(duty=0.5, duration=0.01, drive=DrivePars(Vdc=1e300))
    s = r.summary()
    assert s["failed"] and s["reason"].startswith("diverged: at t = 5e-05 s")
    rc, out, err = cli("--duty", "0.5", "--vdc", "1e300", "--duration", "0.01", "--json")
    assert rc == 0 and "Traceback" not in err
    d = strict_json(out)
    assert d["failed"] is True and d["reason"].startswith("diverged") and d["speed_mean"] is None
    assert d["energy"]["residual"] is None


@pytest.mark.parametrize(
    "args, start",
    [
        (["--vdc", "1e300"], "no default gains for this motor and drive"),
        (["--seed", "-1"], "--seed = -1"),  # the CLI names its flag
        (["--duration", "nan"], "duration = nan"),
        (["--duty", "0.5", "--load-torque", "inf"], "load_torque = inf"),
    ],
)
def test_cli_bad_values_exit_2_in_one_line(args, start):
    rc, _, err = cli(*args, "--json")
    refused_in_one_line(rc, err, start)
