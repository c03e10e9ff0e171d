"""Stage 1: the speed-PI scenario, its metrics and objective, the refinement, the defaults.

The refinement must never return something worse than its start; the defaults file must
never change behind the user's back.
"""

import importlib
import inspect
import json
import math
import re
from pathlib import Path
from types import SimpleNamespace

import control as ct
import numpy as np
import pytest

from bldc_course import defaults, design
from bldc_course import stage1 as s1

# a short scenario: one step without load, a load step, one step under load (14 ms)
SHORT = s1.SpeedScenario(steps=((0.001, 30.0), (0.008, 50.0)), load_time=0.005,
                         load_torque=0.02, duration=0.014)  # fmt: skip


@pytest.fixture(scope="module")
def models():
    return {s: design.SpeedLoopModel(s) for s in ("six-step", "foc")}


# --- scenario ------------------------------------------------------------------------
def test_scenario_reference_load_and_windows():
    sc = s1.SpeedScenario()
    t = np.array([0.0, 0.0019, 0.002, 0.02, 0.0365, 0.05, 0.059])
    np.testing.assert_array_equal(sc.reference(t), [0, 0, 40, 80, 30, 60, 60])
    np.testing.assert_array_equal(sc.load(np.array([0.025, 0.026, 0.05])), [0, 0.02, 0.02])
    np.testing.assert_array_equal(sc.step_sizes, [40, 40, -50, 30])
    # the load step ends the window of the step before it
    np.testing.assert_allclose(sc.window_ends, [0.014, 0.026, 0.048, 0.06])


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(steps=()),
        dict(steps=((0.002, 10.0), (0.001, 20.0))),
        dict(steps=((0.002, 10.0), (0.004, 10.0))),
        dict(load_time=0.014),
        dict(duration=0.04),
        dict(load_torque=math.nan),
    ],
)
def test_scenario_refuses_nonsense(kwargs):
    with pytest.raises(ValueError):
        s1.SpeedScenario(**kwargs)


# --- metrics and objective -----------------------------------------------------------
def fake_result(t, omega, ref, failed=False):
    return SimpleNamespace(t=t, omega=omega, omega_ref=ref, stats={"failed": failed})


def test_metrics_on_a_known_response():
    """A first-order rise with a known overshoot bump: IAE, overshoot, settling exact."""
    sc = s1.SpeedScenario(steps=((0.0, 100.0),), load_time=0.05, load_torque=0.0,
                          duration=0.1)  # fmt: skip
    t = np.linspace(0.0, 0.1, 100001)
    tau = 1e-3
    w = 100.0 * (1 - np.exp(-t / tau))
    w = w + 10.0 * np.exp(-(((t - 0.01) / 1e-3) ** 2))  # a bump of 10 % at 10 ms
    m = s1.speed_metrics(fake_result(t, w, sc.reference(t)), sc, band=0.05, band_min=0.0)
    assert m["overshoot"][0] == pytest.approx(0.10, rel=1e-3)
    # IAE of the rise is 100 tau; the bump adds 10 sqrt(pi) ms where it is above the ref
    assert m["iae"] == pytest.approx(100 * tau + 10 * math.sqrt(math.pi) * 1e-3, rel=2e-3)
    assert m["iae_norm"] == pytest.approx(m["iae"] / 100.0)
    # the bump leaves the 5 % band after its peak: 10 exp(-x^2) = 5 -> x = sqrt(ln 2)
    assert m["settling_time"][0] == pytest.approx(0.01 + 1e-3 * math.sqrt(math.log(2)), abs=2e-6)
    assert not m["failed"]


def test_settling_floor_and_never_settling():
    sc = s1.SpeedScenario(steps=((0.0, 10.0),), load_time=0.05, load_torque=0.0,
                          duration=0.1)  # fmt: skip
    t = np.linspace(0.0, 0.1, 10001)
    ripple = 10.0 + 3.0 * np.cos(2 * np.pi * 500 * t)  # +-3 rad/s for ever
    m = s1.speed_metrics(fake_result(t, ripple, sc.reference(t)), sc)  # band_min 4 rad/s
    assert m["settling_time"][0] == 0.0
    m = s1.speed_metrics(fake_result(t, ripple, sc.reference(t)), sc, band_min=1.0)
    assert m["settling_time"][0] == np.inf


def test_objective_penalises_overshoot_and_failure():
    met = {
        "iae_norm": np.array([1e-3, 1e-3, 1e-3]),
        "overshoot": np.array([[0.0, 0.05], [0.15, 0.25], [0.0, 0.0]]),
        "failed": np.array([False, False, True]),
    }
    J = s1.speed_objective(met, overshoot_free=0.05, overshoot_weight=1e-3)
    assert J[0] == pytest.approx(1e-3)
    assert J[1] == pytest.approx(1e-3 + 1e-3 * (0.10 + 0.20))
    assert J[2] == s1.FAILED_OBJECTIVE
    met1 = {k: v[1] for k, v in met.items()}
    assert s1.speed_objective(met1) == pytest.approx(J[1])


def test_evaluate_batch_equals_single():
    d = design.design_speed_pi()
    G = np.array([[d.kp, d.ki], [2 * d.kp, d.ki]])
    J, met, res = s1.evaluate_speed_pi("six-step", G, SHORT)
    J1, met1, _ = s1.evaluate_speed_pi("six-step", G[1], SHORT)
    assert J.shape == (2,) and np.all(np.isfinite(J))
    assert J1 == pytest.approx(J[1], rel=1e-12)
    assert met["overshoot"].shape == (2, 2)


# --- the linear loop for any gains ---------------------------------------------------
@pytest.mark.parametrize("scheme", ["six-step", "foc"])
def test_fast_margins_equal_python_control(models, scheme):
    m = models[scheme]
    for f in [(1, 1), (3, 1), (0.5, 2), (2, 0.5), (4, 4)]:
        kp, ki = m.design.kp * f[0], m.design.ki * f[1]
        pm, gm = m.margins(kp, ki)
        ex = m.exact_margins(kp, ki)
        assert pm == pytest.approx(ex["phase_margin_deg"], abs=0.02), f
        assert gm == pytest.approx(ex["gain_margin_db"], abs=0.02), f
    pm, gm = m.margins(np.full((2, 3), m.design.kp), m.design.ki)  # broadcasting
    assert pm.shape == (2, 3) and np.allclose(pm, 60.0, atol=0.01)


def test_linear_response_is_the_closed_loop_step(models):
    """The scenario response with one step and no load is the step response of L/(1 + L)."""
    m = models["six-step"]
    sc = s1.SpeedScenario(steps=((0.002, 10.0),), load_time=0.009, load_torque=0.0,
                          duration=0.01)  # fmt: skip
    t, w = m.response(m.design.kp, m.design.ki, sc)
    T = ct.feedback(m.loop(m.design.kp, m.design.ki), 1)
    y = 10.0 * np.interp(t - 0.002, t, ct.step_response(T, T=t).outputs, left=0.0)
    np.testing.assert_allclose(w, y, atol=1e-9)
    # reading the reference one sample ahead shifts the response one sample earlier
    _t, w1 = m.response(m.design.kp, m.design.ki, sc, reference_lead=1)
    np.testing.assert_allclose(w[1:], w1[:-1], atol=1e-9)


# --- refinement ----------------------------------------------------------------------
@pytest.mark.parametrize("scheme", ["six-step", "foc"])
def test_refinement_improves_the_objective(models, scheme):
    """The linear design is not the nonlinear optimum: even a short refinement (3 x 3
    grid, 8 iterations) lowers J by more than 10 % (16 % six-step, 39 % FOC here); a
    search that never moves, or moves the wrong way, fails."""
    r = s1.refine_speed_pi(scheme, scenario=SHORT, model=models[scheme], grid_points=3,
                           maxiter=8)  # fmt: skip
    assert r.J < 0.9 * r.J_start
    np.testing.assert_allclose(r.history[0, :2], r.start)  # the start is evaluated first
    assert r.J_start == pytest.approx(r.history[0, 2])
    assert r.J == pytest.approx(r.history[:, 2].min())
    assert r.n_grid == 1 + 9 - 1  # start + grid (the grid centre is the start)
    assert r.path.shape == (r.n_evaluations - r.n_grid, 2)
    assert r.grid["J"].shape == (3, 3)
    # deterministic: the same call gives the same gains
    r2 = s1.refine_speed_pi(scheme, scenario=SHORT, model=models[scheme], grid_points=3,
                            maxiter=8)  # fmt: skip
    np.testing.assert_array_equal(r.gains, r2.gains)


def test_refinement_grid_only_and_bad_arguments(models):
    r = s1.refine_speed_pi("six-step", scenario=SHORT, model=models["six-step"],
                           grid_points=1, maxiter=0)  # fmt: skip
    assert r.n_evaluations == 1 and r.J == r.J_start and r.message == "grid only"
    with pytest.raises(ValueError):
        s1.refine_speed_pi("foc", model=models["six-step"])
    with pytest.raises(ValueError):
        s1.refine_speed_pi("six-step", start=[-1.0, 1.0], model=models["six-step"])
    with pytest.raises(ValueError):
        s1.refine_speed_pi("six-step", grid_span=1.0, model=models["six-step"])


def test_margin_floor_is_a_penalty(models):
    """A start below the floor costs margin_weight per 10 deg missing."""
    m = models["six-step"]
    g = np.array([3 * m.design.kp, m.design.ki])
    pm, gm = m.margins(*g)
    assert pm < 45 and gm > 6
    r = s1.refine_speed_pi("six-step", start=g, scenario=SHORT, model=m, grid_points=1,
                           maxiter=0)  # fmt: skip
    J, _met, _res = s1.evaluate_speed_pi("six-step", g, SHORT)
    assert r.J_start == pytest.approx(J + 1e-2 * (45 - pm) / 10, rel=1e-9)


# --- defaults file -------------------------------------------------------------------
def test_save_round_trips_and_keeps_other_keys(tmp_path):
    p = tmp_path / "defaults.json"
    p.write_text(json.dumps({"six-step": {"position": [1.0, 2.0, 3.0]}, "note": "keep me"}))
    with pytest.raises(FileExistsError):  # an existing file would change
        defaults.save_speed_defaults({"six-step": [0.02, 20.0]}, p)
    info = defaults.save_speed_defaults({"six-step": [0.02, 20.0], "foc": [0.03, 12.0]}, p,
                                  overwrite=True, source="test")  # fmt: skip
    assert info["written"] and set(info["changed"]) == {"six-step", "foc"}
    assert defaults.load_speed_defaults(p) == {"six-step": [0.02, 20.0], "foc": [0.03, 12.0]}
    data = json.loads(p.read_text())
    assert data["note"] == "keep me" and data["six-step"]["position"] == [1.0, 2.0, 3.0]
    assert data["foc"]["source"] == "test"


def test_save_refuses_a_different_file_and_skips_an_equal_one(tmp_path):
    p = tmp_path / "defaults.json"
    assert defaults.save_speed_defaults({"foc": [0.03, 12.0]}, p)["written"]  # a new file
    before = p.read_text()
    again = defaults.save_speed_defaults({"foc": [0.03, 12.0]}, p, source="other words")
    assert not again["written"] and again["changed"] == {} and p.read_text() == before
    with pytest.raises(FileExistsError, match="overwrite=True"):
        defaults.save_speed_defaults({"foc": [0.04, 12.0]}, p)
    assert p.read_text() == before  # refused: untouched
    info = defaults.save_speed_defaults({"foc": [0.04, 12.0]}, p, overwrite=True)
    assert info["changed"]["foc"] == {"old": [0.03, 12.0], "new": [0.04, 12.0]}
    assert defaults.load_speed_defaults(p)["foc"] == [0.04, 12.0]
    assert not list(tmp_path.glob("*.tmp"))  # no temporary left behind


@pytest.mark.parametrize("gains", [{"dc": [1.0, 1.0]}, {"foc": [1.0]}, {"foc": [0.0, 1.0]},
                                   {"foc": [math.inf, 1.0]}])  # fmt: skip
def test_save_refuses_bad_gains(tmp_path, gains):
    with pytest.raises(ValueError):
        defaults.save_speed_defaults(gains, tmp_path / "d.json")
    assert not (tmp_path / "d.json").exists()


@pytest.fixture
def fresh_defaults():
    """default_gains reads the defaults file once per process: start and end with none
    kept, so a test that points the package at another file leaks nothing."""
    defaults._defaults.cache_clear()
    yield
    defaults._defaults.cache_clear()


def test_saving_the_package_file_resets_default_gains(tmp_path, monkeypatch, fresh_defaults):
    """default_gains keeps the file's gains; saving the defaults file clears them."""
    target = tmp_path / "defaults.json"
    monkeypatch.setattr(defaults, "DEFAULTS_FILE", target)
    first = defaults.default_gains("foc")
    assert first["source"].startswith("linear design")
    info = defaults.save_speed_defaults({"foc": [0.031, 12.5]})  # path None: the package file
    assert info["written"] and Path(info["path"]) == target
    g = defaults.default_gains("foc")
    assert g["speed"] == [0.031, 12.5] and "defaults.json" in g["source"]
    assert defaults.load_speed_defaults() == {"foc": [0.031, 12.5]}


def test_save_round_trips_every_bit(tmp_path):
    """Refined gains carry 17 significant digits; the file gives them back to the bit."""
    p = tmp_path / "defaults.json"
    g = {"six-step": [0.018310122042712682, 19.42655858998085],
         "foc": [0.034848933441070366 * (1 + 3e-16), 14.235706368546156]}  # fmt: skip
    assert defaults.save_speed_defaults(g, p)["written"]
    back = defaults.load_speed_defaults(p)
    assert all(back[s] == g[s] for s in g)  # ==, not allclose


# --- the shipped defaults: compared by the course, changed by one command only --------
def test_compare_speed_defaults_within_the_machine_tolerance(tmp_path):
    p = tmp_path / "defaults.json"
    defaults.save_speed_defaults({"six-step": [0.02, 20.0], "foc": [0.03, 12.0]}, p)
    before = p.read_bytes()
    near = 1 + 0.5 * defaults.DEFAULTS_RTOL  # a last-digit difference between machines, and more
    far = 1 + 2.0 * defaults.DEFAULTS_RTOL
    c = defaults.compare_speed_defaults({"six-step": [0.02 * near, 20.0 / near],
                                   "foc": [0.03, 12.0 * far]}, p)  # fmt: skip
    assert c["six-step"]["agree"] and not c["foc"]["agree"]
    np.testing.assert_allclose(c["foc"]["rel_diff"], [0.0, 2.0 * defaults.DEFAULTS_RTOL], rtol=1e-9)
    assert c["foc"]["shipped"] == [0.03, 12.0] and c["foc"]["new"] == [0.03, 12.0 * far]
    missing = defaults.compare_speed_defaults({"foc": [0.03, 12.0]}, tmp_path / "none.json")
    assert not missing["foc"]["agree"] and missing["foc"]["shipped"] is None
    assert p.read_bytes() == before  # comparing never writes
    # the tolerance covers the 7th digit and no more than a relative 1e-4
    assert 1e-6 < defaults.DEFAULTS_RTOL <= 1e-4


def test_refine_speed_defaults_uses_the_shipped_settings(monkeypatch):
    calls, lines = [], []

    def fake(scheme, **kw):
        calls.append((scheme, kw))
        return SimpleNamespace(gains=np.array([1.0, 2.0]), n_evaluations=3, message="ok")

    monkeypatch.setattr(s1, "refine_speed_pi", fake)
    out = s1.refine_speed_defaults(progress=lines.append)
    assert calls == [("six-step", s1.DESIGN_REFINEMENT), ("foc", s1.DESIGN_REFINEMENT)]
    assert s1.DESIGN_REFINEMENT == {"grid_points": 7, "maxiter": 80}  # what lecture 4 says
    assert set(out) == {"six-step", "foc"} and len(lines) == 4
    assert "7 x 7 grid" in lines[0] and "3 simulations" in lines[1]


@pytest.fixture
def design_cli(tmp_path, monkeypatch, fresh_defaults):
    """``python -m bldc_course design`` with a fast fake refinement and a temporary copy of
    the package's defaults file in its place (the real one is only read)."""
    cli = importlib.import_module("bldc_course.cli")
    pkg = tmp_path / "defaults.json"
    pkg.write_bytes(Path(defaults.DEFAULTS_FILE).read_bytes())
    monkeypatch.setattr(defaults, "DEFAULTS_FILE", pkg)
    shipped = defaults.load_speed_defaults(pkg)
    refined = {s: np.array(g) for s, g in shipped.items()}
    margins = {"phase_margin_deg": 45.0, "gain_margin_db": 8.0}
    monkeypatch.setattr(s1, "refine_speed_pi", lambda scheme, **kw: SimpleNamespace(
        gains=refined[scheme].copy(), start=refined[scheme] / [2.0, 1.0], margins=margins,
        J_start=2e-3, J=1e-3, n_evaluations=1, message="fake"))  # fmt: skip
    return SimpleNamespace(main=cli.main, pkg=pkg, shipped=shipped, refined=refined)


def test_design_command_compares_and_writes_nothing_without_write(design_cli, capsys):
    d = design_cli
    before = d.pkg.read_bytes()
    d.refined["foc"] = d.refined["foc"] * [1.01, 1.0]  # the method changed: 1 % in kp
    assert d.main(["design"]) == 0
    out = capsys.readouterr()
    assert "six-step: agree" in out.out and "nothing written: pass --write" in out.out
    assert "1.0e-02" in out.out  # the relative difference of FOC's kp
    assert "six-step: refined = linear design x 2.00 (kp), x 1.00 (ki)" in out.out
    assert "PM 45.0 deg, GM 8.0 dB; objective 2.000 -> 1.000 ms" in out.out
    assert "refining the speed PI" in out.err  # progress goes to stderr
    assert d.pkg.read_bytes() == before


def test_design_command_write_stores_only_what_changed(design_cli, tmp_path, capsys):
    d = design_cli
    last_digits = 1 + 0.1 * defaults.DEFAULTS_RTOL
    d.refined["six-step"] = d.refined["six-step"] * last_digits
    d.refined["foc"] = d.refined["foc"] * [1.01, 1.0]
    assert d.main(["design", "--write", "--no-progress"]) == 0
    out = capsys.readouterr()
    assert "wrote" in out.out and out.err == ""
    now = defaults.load_speed_defaults(d.pkg)
    assert now["six-step"] == d.shipped["six-step"]  # within DEFAULTS_RTOL: kept as shipped
    assert now["foc"] == list(d.refined["foc"])
    data = json.loads(d.pkg.read_text())
    assert data["foc"]["source"] == defaults.DEFAULTS_SOURCE
    # a second run finds its own gains: agrees, writes nothing
    before = d.pkg.read_bytes()
    assert d.main(["design", "--write", "--no-progress"]) == 0
    assert "not rewritten" in capsys.readouterr().out and d.pkg.read_bytes() == before
    # another file, given by --defaults, is written instead of the package's
    other = tmp_path / "sub" / "other.json"
    assert d.main(["design", "--write", "--no-progress", "--defaults", str(other)]) == 0
    assert defaults.load_speed_defaults(other) == {s: list(g) for s, g in d.refined.items()}
    assert d.pkg.read_bytes() == before


def test_design_command_equal_gains_leave_the_file_alone(design_cli, capsys):
    d = design_cli
    before = d.pkg.read_bytes()
    assert d.main(["design", "--write", "--no-progress"]) == 0
    assert "six-step, foc: agree" in capsys.readouterr().out
    assert d.pkg.read_bytes() == before


# --- hygiene (imports: tests/test_house_rules.py) -------------------------------------
def _public_callables():
    for name in s1.__all__:
        obj = getattr(s1, name)
        if isinstance(obj, type):
            yield name, obj
            for meth, f in vars(obj).items():
                if callable(f) and not meth.startswith("_"):
                    yield f"{name}.{meth}", f
        elif callable(obj):
            yield name, obj


def test_every_public_argument_is_documented():
    for name, obj in _public_callables():
        doc = inspect.getdoc(obj) or ""
        for arg in inspect.signature(obj).parameters:
            if arg == "self":
                continue
            assert re.search(rf"^{re.escape(arg)} :", doc, re.M), f"{name}: {arg} undocumented"
