"""Saved tuning runs: partial runs after Ctrl-C, the memory guard, and load_run's checks.

A run is never lost (interrupted: the finished generations are kept and load back as a
partial run; a population too large for memory is refused before anything is
allocated), and a folder that is not what save_run wrote is refused with one
``ValueError`` naming the file, what is wrong and what was expected.
"""

import json
import pickle
import warnings

import numpy as np
import pytest

from bldc_course import runs, tuning
from bldc_course.params import ParameterError
from bldc_course.runs import load_run, save_run
from bldc_course.tuning import TuningRun, tune

XL = np.array([0.0, 0.0, 0.0])
XU = np.array([50.0, 400.0, 0.5])  # kp (1/s), ki (1/s^2), kd (-)
BOUNDS = (XL, XU)


def zdt1(X):
    """ZDT1 on 3 variables (known front f2 = 1 - sqrt(f1)); kp above 90 % 'fails'."""
    u = (np.asarray(X) - XL) / (XU - XL)
    g = 1.0 + 9.0 * (u[:, 1] + u[:, 2]) / 2.0
    return u[:, 0], g * (1.0 - np.sqrt(u[:, 0] / g)), u[:, 0] > 0.9


def stopping_at(n, evaluator=zdt1):
    """``evaluator`` that raises KeyboardInterrupt (as Ctrl-C does) on its n-th call."""
    calls = []

    def ev(X):
        calls.append(len(X))
        if len(calls) == n:
            raise KeyboardInterrupt
        return evaluator(X)

    ev.calls = calls
    return ev


@pytest.fixture(scope="module")
def full():
    return tune(zdt1, BOUNDS, pop_size=8, n_gen=6, seed=2, progress=False)


@pytest.fixture
def saved(full, tmp_path):
    return save_run(full, tmp_path / "run")


# --- Ctrl-C ---------------------------------------------------------------------------------
def test_interrupt_returns_the_finished_generations_bit_for_bit(full):
    """Ctrl-C in generation 4's evaluation: generations 1-3 as an uninterrupted run has
    them (same seed), its evaluations up to there, the front and archive of generation 3."""
    ev = stopping_at(4)
    with pytest.warns(RuntimeWarning, match="interrupted after 3 of 6 generations"):
        part = tune(ev, BOUNDS, pop_size=8, n_gen=6, seed=2, progress=False)
    assert part.interrupted and part.settings["interrupted"] is True
    assert part.settings["n_gen_done"] == 3 and part.settings["n_gen"] == 6
    assert not full.interrupted and full.settings["interrupted"] is False
    assert len(part.history) == 3
    for a, b in zip(part.history, full.history[:3], strict=False):
        for name in ("X", "F", "G", "front", "archive_X", "archive_F"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), (a.generation, name)
        assert (a.hv_population, a.hv_archive, a.n_eval) == (
            b.hv_population, b.hv_archive, b.n_eval,
        )  # fmt: skip
    g3 = full.history[2]
    n3 = g3.n_eval
    assert part.n_eval == n3
    assert np.array_equal(part.eval_X, full.eval_X[:n3])
    assert np.array_equal(part.eval_F, full.eval_F[:n3])
    assert np.array_equal(part.eval_generation, full.eval_generation[:n3])
    assert np.array_equal(part.X, g3.X[g3.front]) and np.array_equal(part.F, g3.F[g3.front])
    assert np.array_equal(part.archive_F, g3.archive_F)
    assert np.array_equal(part.ref_point, full.ref_point)


def test_interrupt_in_the_callback_keeps_that_generation():
    def on_generation(gen):
        if gen.generation == 2:
            raise KeyboardInterrupt

    with pytest.warns(RuntimeWarning, match="interrupted after 2 of 5"):
        part = tune(zdt1, BOUNDS, pop_size=6, n_gen=5, progress=False, on_generation=on_generation)
    assert part.interrupted and len(part.history) == 2 and part.n_eval == part.history[-1].n_eval


def test_interrupt_before_the_first_generation_is_raised():
    ev = stopping_at(1)
    with pytest.raises(KeyboardInterrupt):
        tune(ev, BOUNDS, pop_size=6, n_gen=5, progress=False)
    assert ev.calls == [6]


def test_a_partial_run_saves_and_loads_as_partial(tmp_path):
    with pytest.warns(RuntimeWarning):
        part = tune(stopping_at(3), BOUNDS, pop_size=6, n_gen=5, seed=1, progress=False)
    folder = save_run(part, tmp_path / "part")
    meta = json.loads((folder / "settings.json").read_text())
    assert meta["interrupted"] is True and meta["settings"]["n_gen_done"] == 2
    with pytest.warns(RuntimeWarning, match="interrupted run: 2 of 5 generations"):
        back = load_run(folder)
    assert back.interrupted and len(back.history) == 2
    assert np.array_equal(back.F, part.F) and np.array_equal(back.eval_X, part.eval_X)


def test_a_finished_run_loads_without_a_warning(saved):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not load_run(saved).interrupted


def test_a_run_pymoo_stopped_early_saves_and_loads(tmp_path):
    """In a box of a few denormal numbers every offspring is a duplicate and pymoo ends the
    run after 2 generations: a warning, stopped_early, and it loads (not taken for a
    settings.json whose n_gen was edited)."""

    def flat(X):
        return np.ones(len(X)), np.ones(len(X)), np.zeros(len(X), dtype=bool)

    with pytest.warns(RuntimeWarning, match="pymoo stopped after 2 of 10 generations"):
        run = tune(flat, ([0.0] * 3, [2e-323] * 3), pop_size=4, n_gen=10, progress=False)
    assert run.settings["stopped_early"] and not run.interrupted and len(run.history) == 2
    back = load_run(save_run(run, tmp_path / "early"))
    assert len(back.history) == 2 and back.settings["stopped_early"]


# --- the memory guard -------------------------------------------------------------------------
@pytest.fixture
def machine(monkeypatch):
    """``machine(bytes)`` makes the machine report that much memory (half is allowed)."""
    import importlib

    G = importlib.import_module("bldc_course.guards")

    def set_memory(n_bytes):
        monkeypatch.setattr(G, "physical_memory", lambda: n_bytes)
        return importlib.import_module("bldc_course.simulate")  # the module, not the function

    return set_memory


def largest(err):
    return int(str(err).rsplit("the largest population that fits is pop_size = ", 1)[1])


def test_a_population_too_large_for_memory_is_refused_before_anything_runs(machine):
    machine(64 * 2**20)
    calls = []

    def ev(X):
        calls.append(len(X))
        return zdt1(X)

    with pytest.raises(ParameterError, match=r"pop_size = 5000: too large.*GiB") as exc:
        tune(ev, BOUNDS, pop_size=5000, n_gen=2, progress=False)
    assert calls == []  # refused before the first evaluation (and before pymoo sampled)
    n = largest(exc.value)
    assert 100 < n < 5000
    with pytest.raises(ParameterError, match=f"pop_size = {n + 1}"):
        tune(ev, BOUNDS, pop_size=n + 1, n_gen=1, progress=False)
    tune(ev, BOUNDS, pop_size=n, n_gen=1, progress=False)  # the bound given passes
    assert calls == [n]


def test_the_bound_for_the_simulator_is_the_simulators_own(machine):
    """make_evaluator's check_batch agrees with simulate's guard: the population the
    message names fits one simulate call, one more candidate does not (1.5 MiB allowed:
    a handful of 0.15 s simulations)."""
    S = machine(3 * 2**20)
    ev = tuning.make_evaluator("six-step", inverter="average", duration=0.15)
    with pytest.raises(ParameterError, match="one batch, and the run would need") as exc:
        tune(ev, (XL, XU), pop_size=50, n_gen=1, progress=False)
    n = largest(exc.value)
    assert 4 <= n < 50
    with pytest.raises(ParameterError, match="GiB"):
        S.simulate("six-step", np.ones((n + 1, 3)), inverter="average", duration=0.15)
    ev.check_batch(n)
    res = S.simulate("six-step", np.ones((n, 3)), inverter="average", duration=0.15)
    assert res.objectives["iae"].shape == (n,)


# --- load_run's checks ------------------------------------------------------------------------
def edit(folder, name, change):
    path = folder / name
    path.write_text(change(path.read_text()))


def lines_edit(fn):
    return lambda text: "\n".join(fn(text.splitlines())) + "\n"


def settings_edit(fn):
    def change(text):
        meta = json.loads(text)
        fn(meta)
        return json.dumps(meta)

    return change


def set_field(line, j, value):
    v = line.split(",")
    v[j] = value
    return ",".join(v)


def nudge(line, j):
    v = line.split(",")
    v[j] = repr(float(v[j]) * (1 + 1e-15) + 1e-300)
    return ",".join(v)


def drop_key(*keys):
    def fn(meta):
        for k in keys:
            meta.pop(k)

    return fn


CASES = {
    # pareto.csv: what the issue found loading silently
    "pareto NaN row": ("pareto.csv", lines_edit(lambda L: L[:1] + ["nan,nan,nan,nan,nan"] + L[1:]),
                       "line 2: kp = nan; expected finite"),
    "pareto row deleted": ("pareto.csv", lines_edit(lambda L: L[:2] + L[3:]),
                           "7 solutions, but settings.json records 8"),
    "pareto row added": ("pareto.csv", lines_edit(lambda L: L + [L[1]]), "a row deleted or added"),
    "pareto value edited": ("pareto.csv", lines_edit(lambda L: [L[0], nudge(L[1], 3)] + L[2:]),
                            "line 2: [", "a value edited"),
    "pareto not a number": ("pareto.csv", lines_edit(lambda L: [L[0], set_field(L[1], 0, "abc")]
                                                     + L[2:]), "not a number"),
    # the tables against each other
    "n_gen disagrees": ("settings.json", settings_edit(lambda m: m["settings"].update(n_gen=7)),
                        "n_gen = 7 (a finished run), but history.csv holds 6 generations"),
    "n_gen_done disagrees": ("settings.json",
                             settings_edit(lambda m: m["settings"].update(n_gen_done=5)),
                             "n_gen_done = 5, but history.csv holds 6"),
    "history row deleted": ("history.csv", lines_edit(lambda L: L[:-1]), "history.csv"),
    "history generations": ("history.csv", lines_edit(lambda L: [L[0], set_field(L[1], 0, "2")]
                                                      + L[2:]), "expected 1, 2, 3"),
    "history hv edited": ("history.csv", lines_edit(lambda L: L[:-1] + [nudge(L[-1], 3)]),
                          "hv_archive"),
    "evaluation deleted": ("evaluations.csv", lines_edit(lambda L: L[:-1]),
                           "a row deleted or added"),
    "evaluation failed=2": ("evaluations.csv", lines_edit(lambda L: [L[0], set_field(L[1], 6, "2")]
                                                          + L[2:]), "0 or 1"),
    "population g=0": ("populations.csv", lines_edit(lambda L: [L[0], set_field(L[1], 6, "0.0")]
                                                     + L[2:]), "-1 or +1"),
    "n_eval disagrees": ("settings.json", settings_edit(lambda m: m.update(n_eval=1)),
                         "n_eval = 1, but evaluations.csv holds"),
    "n_pareto disagrees": ("settings.json", settings_edit(lambda m: m.update(n_pareto=99)),
                           "records 99"),
    # settings.json that is not one
    "other JSON schema": ("settings.json", lambda t: json.dumps({"pareto": [1, 2]}),
                          "format is None; expected 'bldc_course.tuning run, version 1'"),
    "JSON list": ("settings.json", lambda t: "[1, 2]", "format is 'list'"),
    "no bounds": ("settings.json", settings_edit(drop_key("bounds")), "no 'bounds'"),
    "bad bounds": ("settings.json",
                   settings_edit(lambda m: m["bounds"].update(xl=[1.0, 0.0, 0.0], xu=[0.0] * 3)),
                   "'bounds'"),
    "bad ref_point": ("settings.json", settings_edit(lambda m: m.update(ref_point=[1.0])),
                      "'ref_point'"),
    "bad n_gen": ("settings.json", settings_edit(lambda m: m["settings"].update(n_gen="30")),
                  "n_gen = '30'; expected a whole number"),
    "bad JSON": ("settings.json", lambda t: t[: len(t) // 2], "not valid JSON"),
    # what was already refused well
    "truncated CSV": ("populations.csv", lambda t: t[: len(t) // 2].rsplit(",", 1)[0] + "\n",
                      "fields, expected 7"),
    "extra column": ("pareto.csv", lines_edit(lambda L: [s + ",1" for s in L]), "header"),
    "reordered header": ("pareto.csv", lines_edit(lambda L: ["ki,kp,kd,iae,thd"] + L[1:]),
                         "header"),
}  # fmt: skip


@pytest.mark.parametrize("name", list(CASES))
def test_load_refuses_a_file_save_run_did_not_write_naming_it(saved, name):
    fname, change, *words = CASES[name]
    edit(saved, fname, change)
    with pytest.raises(ValueError) as exc:
        load_run(saved)
    assert type(exc.value) is ValueError  # not KeyError, JSONDecodeError, UnicodeDecodeError
    msg = str(exc.value)
    assert str(saved) in msg and "expected" in msg, msg
    assert all(w in msg for w in words), msg
    assert "\n" not in msg


@pytest.mark.parametrize("fname", ["settings.json", "pareto.csv"])
def test_load_refuses_a_binary_file_naming_it(saved, fname):
    (saved / fname).write_bytes(pickle.dumps({"bounds": np.zeros(3)}))
    with pytest.raises(ValueError) as exc:
        load_run(saved)
    assert type(exc.value) is ValueError
    assert str(saved / fname) in str(exc.value) and "not a text file" in str(exc.value)


def test_load_reads_files_saved_before_the_new_fields(full, saved):
    """Runs saved before n_pareto and interrupted were recorded still load."""
    edit(saved, "settings.json", settings_edit(drop_key("n_pareto", "interrupted")))
    back = load_run(saved)
    assert not back.interrupted and np.array_equal(back.F, full.F)
    edit(saved, "pareto.csv", lines_edit(lambda L: L[:-1]))  # still found without n_pareto
    with pytest.raises(ValueError, match="populations.csv has a front of 8; expected"):
        load_run(saved)


def test_load_checks_a_hand_made_run_without_settings(tmp_path, full):
    """A TuningRun built by hand (no settings) round-trips; the counts are still checked."""
    run = TuningRun(**{**full.__dict__, "settings": {}})
    folder = save_run(run, tmp_path / "hand")
    assert np.array_equal(load_run(folder).F, full.F)
    edit(folder, "pareto.csv", lines_edit(lambda L: L[:-1]))
    with pytest.raises(ValueError, match="pareto.csv"):
        load_run(folder)


# --- the folder ------------------------------------------------------------------------------
def test_prepare_folder_creates_and_test_writes_and_cleans_up(tmp_path):
    deep = tmp_path / "a" / "b" / "c"
    top = runs.prepare_folder(deep)
    assert top == tmp_path / "a" and deep.is_dir() and list(deep.iterdir()) == []
    runs.remove_created(deep, top)
    assert not (tmp_path / "a").exists()
    (tmp_path / "f").write_text("mine")
    with pytest.raises(FileExistsError, match="is a file"):
        runs.prepare_folder(tmp_path / "f")
    with pytest.raises(OSError, match="cannot create the folder") as exc:
        runs.prepare_folder(tmp_path / "f" / "sub")
    assert exc.value.filename == str(tmp_path / "f" / "sub")
    assert (tmp_path / "f").read_text() == "mine"


def test_save_or_rescue_saves_elsewhere_when_saving_fails(full, tmp_path, monkeypatch):
    real = runs.save_run

    def failing(run, folder, **kw):
        if "bldc_course-unsaved-run-" not in str(folder):
            raise OSError(28, "No space left on device")
        return real(run, folder, **kw)

    monkeypatch.setattr(runs, "save_run", failing)
    path, err = runs.save_or_rescue(full, tmp_path / "x")
    try:
        assert "No space left" in str(err) and "bldc_course-unsaved-run-" in path.name
        assert np.array_equal(load_run(path).F, full.F)
    finally:
        for f in path.iterdir():
            f.unlink()
        path.rmdir()
