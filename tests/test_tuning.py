"""Tests of bldc_course.tuning, on cheap synthetic evaluators with known Pareto fronts."""

import inspect
import json
import subprocess
import sys
import types
import warnings

import numpy as np
import pytest

from bldc_course import tuning
from bldc_course.objectives import PENALTY_IAE, PENALTY_THD
from bldc_course.pareto import Choice, hypervolume, select_solutions
from bldc_course.runs import load_run, save_run
from bldc_course.tuning import PositionPIDProblem, TuningRun, make_evaluator, tune

XL = np.array([0.0, 0.0, 0.0])
XU = np.array([50.0, 400.0, 0.5])  # kp (1/s), ki (1/s^2), kd (-): a box like the real one
BOUNDS = (XL, XU)


def unit(X):
    return (np.asarray(X) - XL) / (XU - XL)


def zdt1(X):
    """ZDT1 on 3 variables: true front u1 = u2 = 0, f2 = 1 - sqrt(f1), f1 in [0, 1]."""
    u = unit(X)
    f1 = u[:, 0]
    g = 1.0 + 9.0 * (u[:, 1] + u[:, 2]) / 2.0
    return f1, g * (1.0 - np.sqrt(f1 / g)), np.zeros(len(X), dtype=bool)


def failing(X):
    """ZDT1 where kp above 60 % of its range 'diverges' (NaN and failed=True), and a band
    of ki returns inf / NaN without flagging (safe_objectives must catch those)."""
    u = unit(X)
    f1, f2, _ = zdt1(X)
    bad = u[:, 0] > 0.6
    f1 = np.where(bad, np.nan, f1)
    f2 = np.where(bad, np.nan, f2)
    f2 = np.where((u[:, 1] > 0.8) & (u[:, 1] < 0.9), np.inf, f2)
    f1 = np.where((u[:, 1] > 0.9), np.nan, f1)
    return f1, f2, bad


def failed_mask(X):
    u = unit(X)
    return (u[:, 0] > 0.6) | ((u[:, 1] > 0.8) & (u[:, 1] < 0.9)) | (u[:, 1] > 0.9)


def mutually_non_dominated(F):
    for i in range(len(F)):
        for j in range(len(F)):
            if i != j and np.all(F[j] <= F[i]) and np.any(F[j] < F[i]):
                return False
    return True


@pytest.fixture(scope="module")
def run():
    return tune(zdt1, BOUNDS, pop_size=10, n_gen=40, seed=1, progress=False)


@pytest.fixture(scope="module")
def fail_run():
    return tune(failing, BOUNDS, pop_size=10, n_gen=25, seed=3, progress=False)


# --- the problem ---------------------------------------------------------------------
def test_problem_one_call_per_population_and_G():
    calls = []

    def ev(X):
        calls.append(X.shape)
        return failing(X)

    p = PositionPIDProblem(ev, BOUNDS)
    assert (p.n_var, p.n_obj, p.n_ieq_constr) == (3, 2, 1)
    np.testing.assert_array_equal(p.xl, XL)
    np.testing.assert_array_equal(p.xu, XU)
    X = XL + (XU - XL) * np.random.default_rng(0).random((12, 3))
    out = p.evaluate(X, return_as_dictionary=True)
    assert calls == [(12, 3)]
    assert p.n_eval == 12 and p.n_calls == 1
    bad = failed_mask(X)
    assert bad.any() and (~bad).any()
    assert np.all(np.isfinite(out["F"]))
    np.testing.assert_array_equal(out["G"].ravel(), np.where(bad, 1.0, -1.0))
    assert np.all(out["F"][bad] == [PENALTY_IAE, PENALTY_THD])
    np.testing.assert_array_equal(out["F"][~bad, 0], zdt1(X)[0][~bad])


def test_problem_accepts_position_bounds_like_object():
    class PB:
        def as_arrays(self):
            return XL.copy(), XU.copy()

    p = PositionPIDProblem(zdt1, PB())
    np.testing.assert_array_equal(p.xu, XU)


def test_evaluator_called_once_per_generation(run):
    calls = []

    def ev(X):
        calls.append(len(X))
        return zdt1(X)

    r = tune(ev, BOUNDS, pop_size=10, n_gen=6, seed=0, progress=False)
    assert len(calls) == 6 == len(r.history)
    assert sum(calls) == r.n_eval == r.history[-1].n_eval
    assert calls[0] == 10
    np.testing.assert_array_equal(r.n_evals, np.cumsum(calls))


# --- the front ---------------------------------------------------------------------------
def test_front_finite_non_dominated_sorted(run):
    assert len(run.F) >= 5
    assert np.all(np.isfinite(run.F)) and np.all(np.isfinite(run.X))
    assert mutually_non_dominated(run.F)
    assert np.all(np.diff(run.F[:, 0]) >= 0)
    assert np.all((run.X >= XL) & (run.X <= XU))
    assert mutually_non_dominated(run.archive_F)
    # the front is the last population's feasible first front
    last = run.history[-1]
    np.testing.assert_array_equal(run.X, last.X[last.front])


def test_converges_to_known_zdt1_front(run):
    u = unit(run.X)
    # the true front: u1 = u2 = 0 and f2 = 1 - sqrt(f1)
    assert np.max(u[:, 1:]) < 0.02
    np.testing.assert_allclose(run.F[:, 1], 1.0 - np.sqrt(run.F[:, 0]), atol=0.05)
    assert run.F[:, 0].max() - run.F[:, 0].min() > 0.5  # spread along the front


def test_no_failed_candidate_on_front(fail_run):
    r = fail_run
    assert r.eval_failed.sum() >= 5  # the failing region was really sampled
    np.testing.assert_array_equal(r.eval_failed, failed_mask(r.eval_X))
    assert not failed_mask(r.X).any() and not failed_mask(r.archive_X).any()
    assert len(r.F) >= 3 and np.all(r.F < 10.0)
    for g in r.history:
        assert np.all(np.isfinite(g.F))
        np.testing.assert_array_equal(g.failed, failed_mask(g.X))
        assert not g.failed[g.front].any()
        assert np.all(g.F[g.failed] == [PENALTY_IAE, PENALTY_THD])
        assert not failed_mask(g.archive_X).any()
    assert any(g.failed.any() for g in r.history)  # the G path was exercised in populations


def test_no_feasible_candidate_warns_and_gives_empty_front():
    def all_fail(X):
        n = len(X)
        return np.full(n, np.nan), np.full(n, np.nan), np.ones(n, dtype=bool)

    with pytest.warns(RuntimeWarning, match="no feasible candidate"):
        r = tune(all_fail, BOUNDS, n_gen=2, progress=False)
    assert r.F.shape == (0, 2) and r.X.shape == (0, 3)
    assert np.all(r.hv_archive == 0.0)
    with pytest.raises(ValueError, match="empty"):
        select_solutions(r)


# --- determinism -----------------------------------------------------------------------
def test_same_seed_identical_bitwise(run):
    again = tune(zdt1, BOUNDS, pop_size=10, n_gen=40, seed=1, progress=False)
    assert np.array_equal(run.X, again.X) and np.array_equal(run.F, again.F)
    assert np.array_equal(run.hv_archive, again.hv_archive)
    assert np.array_equal(run.hv_population, again.hv_population)
    assert np.array_equal(run.eval_X, again.eval_X)
    for a, b in zip(run.history, again.history, strict=True):
        assert np.array_equal(a.X, b.X) and np.array_equal(a.F, b.F)
        assert np.array_equal(a.archive_F, b.archive_F)


def test_different_seed_differs(run):
    other = tune(zdt1, BOUNDS, pop_size=10, n_gen=40, seed=2, progress=False)
    assert other.X.shape != run.X.shape or not np.array_equal(other.X, run.X)
    assert not np.array_equal(other.history[0].X, run.history[0].X)


def test_seed_none_is_drawn_and_recorded():
    r = tune(zdt1, BOUNDS, n_gen=3, seed=None, progress=False)
    assert isinstance(r.seed, int)
    again = tune(zdt1, BOUNDS, n_gen=3, seed=r.seed, progress=False)
    assert np.array_equal(r.X, again.X)


# --- hypervolume in the history --------------------------------------------------------
def test_archive_hypervolume_never_decreases(run, fail_run):
    for r in (run, fail_run):
        hv_a, hv_p = r.hv_archive, r.hv_population
        assert np.all(np.diff(hv_a) >= 0.0)
        assert np.all(hv_p <= hv_a + 1e-12)  # the archive dominates the population front
        assert hv_a[-1] > hv_a[0] > 0.0
        assert hv_a[-1] == hypervolume(r.archive_F, r.ref_point)
        assert hv_p[-1] == hypervolume(r.F, r.ref_point)


def test_reference_point_fixed_from_first_generation(run):
    F0 = run.history[0].F[run.history[0].G <= 0]
    np.testing.assert_allclose(run.ref_point, 1.1 * F0.max(axis=0), rtol=1e-15)
    assert "generation 1" in run.settings["ref_point_source"]
    ref = np.array([1.5, 12.0])
    r = tune(zdt1, BOUNDS, n_gen=3, ref_point=ref, progress=False)
    assert np.array_equal(r.ref_point, ref) and r.settings["ref_point_source"] == "given"
    assert r.hv_archive[-1] == hypervolume(r.archive_F, ref)


def test_archive_holds_every_nondominated_feasible_evaluation(fail_run):
    r = fail_run
    ok = ~r.eval_failed
    Fo = r.eval_F[ok]
    nd = [i for i in range(len(Fo)) if not np.any(np.all(Fo <= Fo[i], 1) & np.any(Fo < Fo[i], 1))]
    assert sorted(map(tuple, Fo[nd])) == sorted(map(tuple, r.archive_F))


# --- the hypervolume against pymoo -------------------------------------------------------
# (non-dominated sorting and the crowding distance are pymoo's; lecture 5 writes them by
# hand and checks them against pymoo in its cells)
def random_F(rng, trial):
    n = int(rng.integers(1, 30))
    if trial % 2:  # coarse integers: many ties and duplicates
        return rng.integers(0, 5, (n, 2)).astype(float)
    return rng.random((n, 2))


def test_hypervolume_hand_example():
    F = np.array([[1.0, 5.0], [2.0, 3.0], [4.0, 1.0], [3.0, 4.0], [5.0, 5.0]])
    # rectangles (6-1)(6-5) + (6-2)(5-3) + (6-4)(3-1) = 5 + 8 + 4; [3, 4], [5, 5] dominated
    assert hypervolume(F, [6.0, 6.0]) == 17.0


def test_hypervolume_equals_pymoo():
    from pymoo.indicators.hv import HV

    rng = np.random.default_rng(2)
    for trial in range(80):
        F = random_F(rng, trial)
        ref = np.array([3.5, 4.0]) if trial % 2 else np.array([0.8, 0.9])  # some points beyond
        theirs = HV(ref_point=ref)(F)
        assert hypervolume(F, ref) == pytest.approx(theirs, rel=1e-12, abs=1e-15)
    assert hypervolume(np.zeros((0, 2)), [1.0, 1.0]) == 0.0
    assert hypervolume([[2.0, 0.0]], [1.0, 1.0]) == 0.0


def test_hypervolume_refuses_non_finite():
    with pytest.raises(ValueError, match="NaN or inf"):
        hypervolume([[0.0, np.inf], [1.0, 0.0]], [2.0, 2.0])
    with pytest.raises(ValueError, match="ref_point"):
        hypervolume([[0.0, 0.0]], [1.0, np.nan])
    with pytest.raises(ValueError, match="2 \\(objectives\\)"):
        hypervolume([[0.0, 0.0, 0.0]], [1.0, 1.0])


# --- selecting solutions ----------------------------------------------------------------
def front_of(F):
    F = np.asarray(F, dtype=float)
    X = np.column_stack([np.arange(len(F)), np.ones(len(F)), np.zeros(len(F))]).astype(float)
    return X, F


def test_select_boundaries_and_knee_on_convex_front(run):
    sel = select_solutions(run)
    assert set(sel) == {"min_f1", "min_f2", "knee"}
    assert all(isinstance(c, Choice) for c in sel.values())
    assert sel["min_f1"].index == 0 and sel["min_f2"].index == len(run.F) - 1
    np.testing.assert_array_equal(sel["min_f2"].gains, run.X[-1])
    np.testing.assert_array_equal(sel["knee"].objectives, run.F[sel["knee"].index])
    assert 0 < sel["knee"].index < len(run.F) - 1
    # a front with an obvious knee at (0.1, 0.1)
    t = np.linspace(0.0, 1.0, 6)
    F = np.vstack([np.column_stack([0.1 * t, 1.0 - 0.9 * t]), [[0.4, 0.07]], [[1.0, 0.0]]])
    F = F[np.argsort(F[:, 0])]
    sel = select_solutions(front_of(F))
    np.testing.assert_allclose(sel["knee"].objectives, [0.1, 0.1], rtol=1e-12)
    assert sel["knee"].method == "HighTradeoffPoints on normalised F"


def test_select_straight_front_falls_back():
    from pymoo.mcdm.high_tradeoff import HighTradeoffPoints

    t = np.linspace(0.0, 1.0, 9)
    F = np.column_stack([3.0 * t, 8.0 - 7.0 * t])  # straight, unequal scales
    # pymoo alone on the raw (unnormalised) straight front names a boundary point
    with warnings.catch_warnings():
        found = HighTradeoffPoints().do(F)
    assert found is None or set(np.atleast_1d(found)) <= {0, 8}
    sel = select_solutions(front_of(F))
    assert sel["knee"].method.startswith("fallback: straight")
    assert sel["knee"].index == 4


def test_select_fallback_when_pymoo_finds_nothing(monkeypatch):
    from pymoo.mcdm import high_tradeoff

    monkeypatch.setattr(high_tradeoff.HighTradeoffPoints, "do", lambda self, F: None)
    t = np.linspace(0.0, 1.0, 7)
    F = np.column_stack([t, (1.0 - np.sqrt(t)) ** 2])  # convex, bulge near (0.25, 0.25)
    sel = select_solutions(front_of(F))
    assert sel["knee"].method.startswith("fallback: max normalised distance")
    s = 1.0 - F[:, 0] - F[:, 1]  # distance to the line f1 + f2 = 1 (already normalised)
    assert sel["knee"].index == int(np.argmax(s))


def test_select_small_fronts_and_warning_filters():
    before = list(warnings.filters)
    sel = select_solutions(front_of([[0.0, 1.0], [1.0, 0.0]]))
    assert sel["knee"].index == 0 and sel["knee"].method.startswith("fallback: front of < 3")
    sel = select_solutions(front_of([[0.5, 0.5]]))
    assert sel["min_f1"].index == sel["min_f2"].index == sel["knee"].index == 0
    select_solutions(front_of([[0.0, 1.0], [0.1, 0.1], [0.5, 0.05], [1.0, 0.0]]))
    assert warnings.filters == before  # HighTradeoffPoints' global "ignore" does not leak


# --- save / load -------------------------------------------------------------------------
class FakeFigure:
    def __init__(self):
        self.calls = []

    def savefig(self, path, dpi=None):
        self.calls.append((path, dpi))
        with open(path, "wb") as fh:
            fh.write(b"\x89PNG fake")


def test_save_load_round_trip(fail_run, tmp_path):
    folder = tmp_path / "six-step"
    fig = FakeFigure()
    save_run(fail_run, folder, figures={"front": fig})
    lines = (folder / "pareto.csv").read_text().splitlines()
    assert lines[0] == "kp,ki,kd,iae,thd"
    assert len(lines) == 1 + len(fail_run.F)
    assert (folder / "history.csv").read_text().splitlines()[0] == (
        "generation,n_eval,hv_population,hv_archive"
    )
    assert (folder / "front.png").read_bytes().startswith(b"\x89PNG") and len(fig.calls) == 1
    meta = json.loads((folder / "settings.json").read_text())
    assert meta["seed"] == 3 and meta["bounds"]["xu"] == XU.tolist()
    assert set(meta["versions"]) >= {"numpy", "pymoo", "bldc_course"}
    assert meta["settings"]["pop_size"] == 10 and "date" in meta

    back = load_run(folder)
    assert isinstance(back, TuningRun)
    for name in ("X", "F", "archive_X", "archive_F", "eval_X", "eval_F", "eval_failed"):
        assert np.array_equal(getattr(back, name), getattr(fail_run, name)), name
    assert np.array_equal(back.eval_generation, fail_run.eval_generation)
    assert np.array_equal(back.hv_archive, fail_run.hv_archive)
    assert np.array_equal(back.hv_population, fail_run.hv_population)
    assert np.array_equal(back.n_evals, fail_run.n_evals)
    assert np.array_equal(back.ref_point, fail_run.ref_point)
    assert back.seed == fail_run.seed and back.settings == json.loads(json.dumps(fail_run.settings))
    for a, b in zip(back.history, fail_run.history, strict=True):
        assert a.generation == b.generation
        for name in ("X", "F", "G", "front", "archive_X", "archive_F"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), (a.generation, name)
    for xa, xb in zip(back.bounds, fail_run.bounds, strict=True):
        assert np.array_equal(xa, xb)
    assert select_solutions(back)["knee"].index == select_solutions(fail_run)["knee"].index


def test_save_refuses_to_overwrite(run, tmp_path):
    folder = tmp_path / "out"
    save_run(run, folder)
    before = (folder / "pareto.csv").read_text()
    with pytest.raises(FileExistsError, match="overwrite=True") as exc:
        save_run(run, folder)
    assert str(folder) in str(exc.value)
    assert (folder / "pareto.csv").read_text() == before
    other = tmp_path / "user"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(FileExistsError, match="not empty"):
        save_run(run, other)
    assert not (other / "pareto.csv").exists()
    save_run(run, folder, overwrite=True)  # allowed when asked
    empty = tmp_path / "empty"
    empty.mkdir()
    save_run(run, empty)  # an existing empty folder is fine
    assert (empty / "settings.json").is_file()


def test_save_rejects_bad_figures(run, tmp_path):
    with pytest.raises(ValueError, match="plain file name"):
        save_run(run, tmp_path / "a", figures={"../x": FakeFigure()})
    with pytest.raises(ValueError, match="savefig"):
        save_run(run, tmp_path / "b", figures={"x": object()})


def test_load_reports_missing_and_bad_files(run, tmp_path):
    with pytest.raises(FileNotFoundError):
        load_run(tmp_path / "nowhere")
    folder = save_run(run, tmp_path / "r")
    (folder / "history.csv").unlink()
    with pytest.raises(FileNotFoundError, match="history.csv"):
        load_run(folder)
    folder = save_run(run, tmp_path / "s")
    (folder / "pareto.csv").write_text("a,b\n")
    with pytest.raises(ValueError, match="header"):
        load_run(folder)


# --- arguments ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "bounds, match",
    [
        ((XL, XU[:2]), "shape"),
        ((XL, [1.0, np.nan, 1.0]), "NaN or inf"),
        ((XL, [1.0, 0.0, 1.0]), "ki has lower"),
        ((XU, XL), "kp has lower"),
        (5.0, "PositionBounds"),
    ],
)
def test_bad_bounds(bounds, match):
    with pytest.raises(ValueError, match=match):
        tune(zdt1, bounds, n_gen=1, progress=False)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"pop_size": 3}, "pop_size"),
        ({"pop_size": 10.0}, "pop_size"),
        ({"pop_size": True}, "pop_size"),
        ({"n_gen": 0}, "n_gen"),
        ({"seed": -1}, "seed"),
        ({"crossover_eta": -1.0}, "crossover_eta"),
        ({"mutation_eta": np.nan}, "mutation_eta"),
        ({"crossover_prob": 1.5}, "crossover_prob"),
        ({"mutation_prob_var": -0.1}, "mutation_prob_var"),
        ({"ref_point": [1.0]}, "ref_point"),
    ],
)
def test_bad_settings(kwargs, match):
    with pytest.raises(ValueError, match=match):
        tune(zdt1, BOUNDS, progress=False, **{"n_gen": 2, **kwargs})


def test_odd_population_and_operator_settings_recorded():
    r = tune(zdt1, BOUNDS, pop_size=5, n_gen=3, crossover_eta=5.0, mutation_eta=30.0,
             progress=False)  # fmt: skip
    assert all(len(g.X) == 5 for g in r.history)
    assert r.settings["crossover"]["eta"] == 5.0 and r.settings["mutation"]["eta"] == 30.0
    assert r.settings["mutation"]["prob_var"] == pytest.approx(1 / 3)
    d = tune(zdt1, BOUNDS, n_gen=2, progress=False).settings
    assert d["crossover"] == {"name": "SBX", "eta": 15.0, "prob": 0.9, "prob_var": 0.5}
    assert d["mutation"]["eta"] == 20.0 and d["eliminate_duplicates"] is True


@pytest.mark.parametrize(
    "bad",
    [
        lambda X: (zdt1(X)[0], zdt1(X)[1]),
        lambda X: (zdt1(X)[0][:-1], zdt1(X)[1], zdt1(X)[2]),
        lambda X: (zdt1(X)[0], zdt1(X)[1], np.full(len(X), 0.5)),
    ],
)
def test_bad_evaluator_output(bad):
    with pytest.raises(ValueError, match="evaluator returned"):
        tune(bad, BOUNDS, n_gen=1, progress=False)
    with pytest.raises(TypeError, match="callable"):
        tune("not a function", BOUNDS, n_gen=1, progress=False)


def test_progress_bar_and_callback(capsys):
    seen = []
    tune(zdt1, BOUNDS, n_gen=3, progress=True, on_generation=lambda g: seen.append(g.generation))
    assert seen == [1, 2, 3]
    err = capsys.readouterr().err
    assert "NSGA-II" in err and "3/3" in err and "hv=" in err
    tune(zdt1, BOUNDS, n_gen=2, progress=False)
    assert capsys.readouterr().err == ""


# --- the simulator adapter -----------------------------------------------------------------
def test_make_evaluator_prepares_once_and_simulates_once_per_population(monkeypatch):
    made, calls = [], []

    class ClosedLoop:
        def __init__(self, scheme, **kwargs):
            made.append((scheme, kwargs))

        def run(self, gains):
            calls.append(gains.shape)
            f1, f2, _ = zdt1(gains)
            objectives = {"iae": f1, "thd": f2, "failed": unit(gains)[:, 0] > 0.9}
            return types.SimpleNamespace(objectives=objectives)

        def check_batch(self, n):
            pass

    fake = types.ModuleType("bldc_course.simulate")
    fake.ClosedLoop = ClosedLoop
    monkeypatch.setitem(sys.modules, "bldc_course.simulate", fake)
    ev = make_evaluator("foc", duration=0.5)
    X = XL + (XU - XL) * np.random.default_rng(0).random((7, 3))
    f1, f2, failed = ev(X)
    assert made == [("foc", {"duration": 0.5})] and calls == [(7, 3)]
    assert f1.shape == f2.shape == failed.shape == (7,) and failed.dtype == bool
    r = tune(ev, BOUNDS, n_gen=3, progress=False)
    assert len(calls) == 1 + 3 and len(made) == 1  # one prepared run for the whole tuning
    assert "'foc'" in r.settings["evaluator"] and "duration=0.5" in r.settings["evaluator"]
    with pytest.raises(ValueError, match="scheme"):
        make_evaluator("sine")


def test_import_is_light():
    code = (
        "import sys, bldc_course.tuning; "
        "bad = [m for m in ('matplotlib', 'ipywidgets') if m in sys.modules]; print(bad)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_public_api_documented():
    for name in tuning.__all__:
        obj = getattr(tuning, name)
        if not callable(obj):
            continue
        doc = inspect.getdoc(obj) or ""
        assert doc, name
        for p in inspect.signature(obj).parameters:
            if p in ("self", "args", "kwargs") or p.startswith("_"):
                continue
            assert p in doc, f"{name}: parameter {p} undocumented"


def test_make_evaluator_on_the_real_simulator():
    """The adapter against the real contract (short, averaged inverter: a smoke test)."""
    sim = pytest.importorskip("bldc_course.simulate")
    if not hasattr(sim, "simulate"):
        pytest.skip("bldc_course.simulate.simulate not available yet")
    from bldc_course.defaults import default_position_bounds

    bounds = default_position_bounds("six-step")
    ev = make_evaluator("six-step", inverter="average", duration=0.2)
    r = tune(ev, bounds, pop_size=4, n_gen=2, progress=False)
    assert r.n_eval == 8 and len(r.F) >= 1
    assert np.all(np.isfinite(r.F)) and np.all(r.eval_F >= 0)


def test_a_run_in_which_every_candidate_failed_saves_and_loads(tmp_path):
    """0.05 s ends before the first move: no motion, every candidate takes the penalty and
    the front is empty; such a run still saves and loads back (its evaluations to the bit)."""
    ev = make_evaluator("six-step", duration=0.05)
    with pytest.warns(RuntimeWarning, match="no feasible candidate"):
        run1 = tune(ev, ((0.0, 0.0, 0.0), (50.0, 400.0, 0.5)), pop_size=4, n_gen=2, seed=1,
                    progress=False)  # fmt: skip
    assert len(run1.X) == 0 and run1.eval_failed.all()
    run2 = load_run(save_run(run1, tmp_path / "none"))
    assert len(run2.X) == 0 and np.array_equal(run2.eval_F, run1.eval_F)
