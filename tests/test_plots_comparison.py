"""The figures of lectures 7 and 8: FOC's d and q currents, fronts over seeds, robustness."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.figure import Figure

from bldc_course import default_trajectory, plots, simulate

TRAJ = default_trajectory(seed=0, duration=0.3)


@pytest.fixture(scope="module")
def foc():
    return simulate("foc", [[300.0, 1000.0, 0.0], [600.0, 1e4, 0.0]], trajectory=TRAJ)


def test_new_functions_are_exported():
    for name in ("dq_currents", "fronts_over_seeds", "robustness_view"):
        assert name in plots.__all__, name


def test_dq_currents_draws_iq_against_its_reference_and_id(foc):
    fig = plots.dq_currents(foc, t_window=(0.09, 0.12), k=1)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    top = fig.axes[0].get_lines()
    assert len(top) == 2 and len(fig.axes[1].get_lines()) == 1
    m = (foc.t >= 0.09) & (foc.t <= 0.12)
    np.testing.assert_array_equal(top[1].get_ydata(), foc.iq[1][m])


def test_dq_currents_refuses_a_six_step_run():
    r = simulate("six-step", [300.0, 1000.0, 0.0], trajectory=TRAJ)
    with pytest.raises(ValueError, match="pass a FOC run"):
        plots.dq_currents(r)


def test_fronts_over_seeds_one_line_per_front_and_its_ends():
    fronts = {
        "a": [np.array([[1.0, 3.0], [2.0, 1.0]]), np.array([[1.1, 2.0], [1.5, 1.5], [3.0, 0.5]])],
        "b": [(np.zeros((2, 3)), np.array([[1.0, 2.5], [1.2, 2.0]]))],
    }
    fig = plots.fronts_over_seeds(fronts)
    lines = fig.axes[0].get_lines()
    assert len(lines) == 2 * 3  # a line and its two end points per front
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["a (2 seeds)", "b (1 seed)"]
    with pytest.raises(ValueError, match="no front"):
        plots.fronts_over_seeds({"a": []})


def test_robustness_view_checks_shapes(foc):
    F = np.column_stack([foc.objectives["iae"], foc.objectives["thd"]])
    fig = plots.robustness_view((np.zeros((2, 3)), F), F, 1.01 * F, foc, t_window=(0.2, 0.3))
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    assert len(fig.axes[0].get_lines()) == 2  # one error curve per solution
    with pytest.raises(ValueError, match="must be"):
        plots.robustness_view((np.zeros((2, 3)), F), F, F[:1], foc)
