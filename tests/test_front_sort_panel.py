"""Lecture 5's panel: a small population sorted into fronts, crowded, truncated."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.figure import Figure

from bldc_course.plots import ranked_points
from bldc_course.widgets import FrontSortPanel, front_sort_panel

F0 = np.array([[3.0, 6.0], [1.0, 8.0], [7.0, 2.5], [5.0, 7.0], [2.0, 5.0], [6.0, 1.5]])


def dominates(a, b):
    return bool(np.all(a <= b) and np.any(a < b))


def test_ranks_follow_dominance_and_ends_are_infinite():
    p = front_sort_panel(F0, n_keep=4)
    F, r = p.F, p.rank
    for i in range(len(F)):
        better = [j for j in range(len(F)) if dominates(F[j], F[i])]
        assert (r[i] == 1) == (not better)
        if r[i] > 1:  # dominated by a point of the front just above, by none of its own
            assert any(r[j] == r[i] - 1 for j in better)
        assert not any(r[j] == r[i] for j in better)
    front1 = np.flatnonzero(r == 1)
    ends = front1[[np.argmin(F[front1, 0]), np.argmax(F[front1, 0])]]
    assert np.all(np.isinf(p.crowding[ends]))
    assert isinstance(p.figure, Figure) and len(p.survivors) == 4


def test_moving_a_point_and_n_updates_ranks_and_survivors():
    p = front_sort_panel(F0, n_keep=6)
    assert p.survivors.tolist() == list(range(6))
    p.keep.value = 3  # the slider's observer redraws
    assert len(p.survivors) == 3 and set(p.survivors) <= set(np.flatnonzero(p.rank == 1))
    moved = F0.copy()
    moved[3] = [0.5, 0.5]  # D now dominates every other point
    p.set_points(moved)
    assert p.rank[3] == 1 and np.all(p.rank[np.arange(6) != 3] > 1)
    assert 3 in p.survivors


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(F=np.zeros((1, 2))), "2 <= n <= 12"),
        (dict(F=F0, n_keep=0), "n_keep"),
        (dict(F=F0, span=(0.0, 5.0)), "within span"),
        (dict(F=F0, names=["A"]), "names"),
    ],
)
def test_bad_input_is_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FrontSortPanel(**kwargs)


def test_ranked_points_refuses_mismatched_lengths():
    with pytest.raises(ValueError, match="same number"):
        ranked_points(F0, [1, 1], np.zeros(6))
