"""The tuning figures of lectures 5 to 8: fronts, hypervolume, responses, spectra."""

import matplotlib

matplotlib.use("Agg")

import inspect
import re

import numpy as np
import pytest
from matplotlib.figure import Figure

from bldc_course import default_trajectory, plots, simulate
from bldc_course import objectives as obj
from bldc_course.pareto import hypervolume, select_solutions
from bldc_course.tuning import tune

UNIT = re.compile(r"\(.+\)")
XL = np.array([0.0, 0.0, 0.0])
XU = np.array([1500.0, 5e5, 0.3])  # kp (1/s), ki (1/s^2), kd (-), like the real box
NEW = (
    "pareto_front",
    "hypervolume_history",
    "position_responses",
    "torque_profiles",
    "fronts_compared",
    "torque_spectrum",
    "energy_bands",
    "objective_shifts",
    "candidate_view",
)


def zdt1(X):
    """A cheap evaluator with a known convex front (f1, f2 in [0, 1] and [0, ~10])."""
    u = (np.asarray(X) - XL) / (XU - XL)
    g = 1.0 + 9.0 * (u[:, 1] + u[:, 2]) / 2.0
    f1 = u[:, 0]
    return f1, g * (1.0 - np.sqrt(f1 / g)), np.zeros(len(X), dtype=bool)


@pytest.fixture(scope="module")
def run():
    return tune(zdt1, (XL, XU), pop_size=8, n_gen=12, seed=3, progress=False)


@pytest.fixture(scope="module")
def short():
    return default_trajectory(duration=0.3)


@pytest.fixture(scope="module")
def batch(short):
    G = np.array([[1200.0, 3e5, 0.05], [300.0, 1e5, 0.2]])
    return simulate("six-step", G, trajectory=short)


def check_figure(fig, n_axes=None):
    assert isinstance(fig, Figure)
    main = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    if n_axes is not None:
        assert len(main) == n_axes
    for ax in main:
        assert ax.has_data()
        assert UNIT.search(ax.get_ylabel()), f"y label without unit: {ax.get_ylabel()!r}"
    fig.canvas.draw()
    return main


def test_new_functions_are_exported_and_document_every_argument():
    for name in NEW:
        assert name in plots.__all__, name
        fn = getattr(plots, name)
        doc = inspect.getdoc(fn) or ""
        assert "Returns" in doc, name
        for p in inspect.signature(fn).parameters:
            assert f"{p} :" in doc, f"{name}: argument {p!r} is not documented"


def test_pareto_front_numbers_every_solution_and_rings_the_choices(run):
    ch = select_solutions(run)
    fig = plots.pareto_front(run, choices=ch, extra={"moved": run.F[:2] * 1.01})
    ax, ax2 = check_figure(fig, 2)
    numbers = sorted(int(t.get_text()) for t in ax.texts)
    assert numbers == list(range(1, len(run.F) + 1))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    for k, c in ch.items():
        assert f"{k}: solution {c.index + 1}" in labels
    assert "moved" in labels
    assert ax2.get_xscale() == "log" and ax2.get_yscale() == "log"
    assert UNIT.search(ax.get_xlabel()) and UNIT.search(ax2.get_xlabel())
    # every feasible evaluation is drawn on the right
    offsets = ax2.collections[0].get_offsets()
    assert len(offsets) == int(np.sum(~run.eval_failed))


def test_pareto_front_of_a_pair_and_its_errors(run):
    (ax,) = check_figure(plots.pareto_front((run.X, run.F), choices=[0, 2]), 1)
    assert "solution 3: solution 3" in [t.get_text() for t in ax.get_legend().get_texts()]
    with pytest.raises(ValueError, match="front is empty"):
        plots.pareto_front((np.zeros((0, 3)), np.zeros((0, 2))))
    with pytest.raises(ValueError, match="index"):
        plots.pareto_front(run, choices=[len(run.F)])


def test_hypervolume_history_shows_both_curves_and_counts_the_dips(run):
    (ax,) = check_figure(plots.hypervolume_history(run), 1)
    lines = ax.get_lines()
    assert np.array_equal(lines[1].get_ydata(), run.hv_population)
    dips = int(np.sum(np.diff(run.hv_population) < 0))
    text = " ".join(t.get_text() for t in ax.get_legend().get_texts())
    assert ("dips" in text) == (dips > 0)
    assert ax.get_xlabel() == "generation (-)"


def test_position_responses_one_curve_per_candidate(batch):
    fig = plots.position_responses(batch, ["stiff", "soft"], t_window=(0.05, 0.3))
    ax, axe = check_figure(fig, 2)
    assert [ln.get_label() for ln in axe.get_lines() if not ln.get_label().startswith("_")] == [
        "stiff",
        "soft",
    ]
    assert axe.get_yscale() == "symlog"
    assert len([ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]) == 1  # one reference
    with pytest.raises(ValueError, match="labels"):
        plots.position_responses(batch, ["one"])
    with pytest.raises(ValueError, match="at least one"):
        plots.position_responses([])


def test_low_band_is_an_ideal_low_pass():
    fs, n = 1e4, 4000
    t = np.arange(n) / fs
    x = 1.0 + np.sin(2 * np.pi * 10 * t) + 0.3 * np.sin(2 * np.pi * 1000 * t)
    low = plots.fronts._low_band(x, fs, 50.0)
    np.testing.assert_allclose(low, 1.0 + np.sin(2 * np.pi * 10 * t), atol=1e-9)


def test_torque_profiles_a_panel_each_with_the_low_band(batch):
    fig = plots.torque_profiles(batch, ["a", "b"], f_cut=obj.F_CUT_DEFAULT, title="T")
    axes = check_figure(fig, 2)
    for ax, k in zip(axes, range(2), strict=True):
        data, low = ax.get_lines()[0].get_ydata(), ax.get_lines()[1].get_ydata()
        assert abs(np.mean(low[1:]) - np.mean(data[1:])) < 1e-9 * max(1.0, np.abs(data).max())
        f2 = batch.objectives["thd"][k]
        assert f"f2 = {f2:.4g}" in ax.get_title()
    assert UNIT.search(axes[-1].get_xlabel())


def test_fronts_compared_hypervolumes_against_the_common_reference(run):
    other = (run.X, run.F * [1.05, 0.95])
    fig = plots.fronts_compared({"a": run, "b": other})
    ax, axb = check_figure(fig, 2)
    P = np.vstack([run.F, other[1]])
    ref = P.max(0) + 0.1 * (P.max(0) - P.min(0))
    heights = [p.get_height() for p in axb.patches]
    np.testing.assert_allclose(heights, [hypervolume(run.F, ref), hypervolume(other[1], ref)])
    fig2 = plots.fronts_compared([run, other], ["a", "b"], ref_point=ref * 2)
    heights2 = [p.get_height() for p in fig2.axes[1].patches]
    assert heights2[0] == pytest.approx(hypervolume(run.F, ref * 2))
    with pytest.raises(ValueError, match="labels"):
        plots.fronts_compared([run, other])


def test_torque_spectrum_cumulative_share_gives_f2(short):
    r = simulate("six-step", [800.0, 2e5, 0.1], trajectory=short, dt_out=1e-5)
    fig = plots.torque_spectrum(r, ["x"], marks={"commutation": 668.0})
    ax, axc = check_figure(fig, 2)
    assert ax.get_xscale() == "log" and axc.get_xscale() == "log"
    f, c = axc.get_lines()[0].get_xdata(), axc.get_lines()[0].get_ydata()
    assert np.all(np.diff(c) >= -1e-15) and c[-1] <= 1.0 + 1e-12
    share = c[np.searchsorted(f, obj.F_CUT_DEFAULT, side="right") - 1]
    assert np.sqrt((1 - share) / share) == pytest.approx(r.objectives["thd"], rel=2e-3)


def test_energy_bands_grouped_bars_and_checks():
    table = {"a": [1e-6, 2e-6, 3e-6], "b": [2e-6, 1e-6, 0.0]}
    (ax,) = check_figure(plots.energy_bands(table, [0, 50, 500, 5000]), 1)
    assert len(ax.patches) == 6
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0-50 Hz", "50-500 Hz", "500-5000 Hz"]
    (ax,) = check_figure(
        plots.energy_bands({"a": [1e-6, 1e-6, 1e-6, 1e-9]}, [0, 1, 2, 3], log=True)
    )
    assert ax.get_yscale() == "log" and "in bins" in ax.get_xticklabels()[-1].get_text()
    with pytest.raises(ValueError, match="energies"):
        plots.energy_bands({"a": [1.0]}, [0, 1, 2, 3])


def test_objective_shifts_arrows_for_every_case(run):
    N = run.F[:2]
    fig = plots.objective_shifts(
        run, N, {"R x 1.2": N * 1.01, "J x 0.8": N * 0.99}, labels=["p", "q"]
    )
    (ax,) = check_figure(fig, 1)
    assert sum(1 for t in ax.texts if t.arrow_patch is not None) == 4
    with pytest.raises(ValueError, match="shape"):
        plots.objective_shifts(run, N, {"bad": N[:1]})


def test_candidate_view_with_and_without_a_front(run, short):
    r = simulate("foc", [900.0, 3e5, 0.1], trajectory=short)
    check_figure(plots.candidate_view(r, (run.X, run.F), title="FOC"), 3)
    axes = check_figure(plots.candidate_view(r), 2)
    assert "f1 =" in axes[0].get_title()
    dead = simulate("six-step", [0.0, 0.0, 0.0], trajectory=short)  # no motion: failed
    assert dead.objectives["failed"]
    axes = check_figure(plots.candidate_view(dead, (run.X, run.F)), 3)
    assert "FAILED" in axes[0].get_title()
