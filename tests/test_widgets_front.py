"""The position-PID panel: sliders, a front to load from, one simulation per update."""

import matplotlib

matplotlib.use("Agg")

import inspect
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure

from bldc_course import default_position_bounds, default_trajectory, simulate, widgets
from bldc_course.widgets import PositionPIDPanel, position_pid_panel

TRAJ = default_trajectory(duration=0.3)


@pytest.fixture(scope="module")
def front():
    """A small front: the non-dominated ones of a few gain sets, sorted by f1."""
    kp = np.array([1500.0, 1000.0, 700.0, 450.0, 300.0, 200.0, 120.0])
    X = np.column_stack([kp, kp**2 / 8, np.full(kp.size, 0.1)])
    r = simulate("six-step", X, trajectory=TRAJ)
    F = np.column_stack([r.objectives["iae"], r.objectives["thd"]])
    keep = [i for i in range(len(F)) if not np.any(np.all(F <= F[i], 1) & np.any(F < F[i], 1))]
    keep = sorted(keep, key=lambda i: F[i, 0])
    assert len(keep) >= 3
    return X[keep], F[keep]


@pytest.fixture()
def panel(front):
    return position_pid_panel("six-step", front, trajectory=TRAJ)


def test_panel_draws_once_on_creation(panel, front):
    X, F = front
    assert isinstance(panel.figure, Figure)
    assert np.array_equal(panel.gains, X[0])  # starts from the front's first solution
    assert panel.result.objectives["iae"] == pytest.approx(F[0, 0], rel=1e-9)
    assert "f1 =" in panel.status.value and "non-dominated" in panel.status.value
    assert len(panel.figure.axes) == 3


def test_sliders_follow_the_bounds_and_do_not_update_continuously(panel):
    xl, xu = default_position_bounds("six-step").as_arrays()
    for j, name in enumerate(("kp", "ki", "kd")):
        s = panel.sliders[name]
        assert s.continuous_update is False
        assert s.min == pytest.approx(xl[j]) and s.max == pytest.approx(xu[j])


def test_set_gains_simulates_exactly_once(panel, monkeypatch):
    calls = []
    original = panel.update
    monkeypatch.setattr(panel, "update", lambda: calls.append(1) or original())
    g = panel.set_gains([500.0, 1e5, 0.1])
    assert len(calls) == 1 and np.allclose(g, [500.0, 1e5, 0.1])
    # a single slider release simulates once
    panel.sliders["kd"].value = 0.2
    assert len(calls) == 2


def test_menu_loads_a_solution_and_the_objectives_match_the_front(panel, front):
    X, F = front
    panel.solution.value = 2
    assert np.allclose(panel.gains, X[2])
    assert panel.result.objectives["iae"] == pytest.approx(F[2, 0], rel=1e-9)
    assert panel.result.objectives["thd"] == pytest.approx(F[2, 1], rel=1e-9)


def test_update_reports_dominance_and_failure(panel, front):
    X, F = front
    panel.set_gains([X[0, 0], X[0, 1], X[0, 2]])
    out = panel.update()
    assert set(out) >= {"iae", "thd", "final_error", "failed"} and not out["failed"]
    panel.set_gains([0.0, 0.0, 0.0])  # no position control: the rotor never moves
    assert panel.result.objectives["failed"] and "failed" in panel.status.value


def test_panel_without_a_front_and_for_foc():
    p = PositionPIDPanel("foc", trajectory=TRAJ)
    assert p.result is None
    out = p.update()
    assert not out["failed"] and len(p.figure.axes) == 2
    assert p.solution.options == (("custom", -1),)


def test_bad_arguments_name_the_problem():
    with pytest.raises(ValueError, match="scheme"):
        PositionPIDPanel("sine")
    with pytest.raises(ValueError, match="gains"):
        PositionPIDPanel("six-step", gains=[1.0, 2.0])
    with pytest.raises(ValueError, match="bounds"):
        PositionPIDPanel("six-step", bounds=([1.0, 1.0, 1.0], [0.0, 2.0, 2.0]))


def test_public_api_documented():
    for name in ("PositionPIDPanel", "position_pid_panel"):
        assert name in widgets.__all__
        obj = getattr(widgets, name)
        doc = inspect.getdoc(obj) or ""
        assert doc, name
        for p in inspect.signature(obj).parameters:
            if p in ("self", "kwargs", "simulate_kwargs"):
                continue
            assert f"{p} :" in doc, f"{name}: argument {p!r} is not documented"
    for meth in ("set_gains", "update"):
        assert "Returns" in inspect.getdoc(getattr(PositionPIDPanel, meth))


def test_physics_does_not_import_widgets():
    code = (
        "import sys, bldc_course, bldc_course.simulate, bldc_course.tuning; "
        "print([m for m in ('ipywidgets', 'bldc_course.widgets') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def _line(fig, ax, label):
    return next(ln for ln in fig.axes[ax].lines if ln.get_label() == label)


def test_a_gain_change_redraws_the_same_figure_with_the_new_data(panel, front):
    fig, png = panel.figure, panel.image.value
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    before = _line(fig, 0, "position").get_ydata().copy()
    star = _line(fig, 2, "this candidate").get_xydata().copy()
    panel.set_gains([700.0, 700.0**2 / 8, 0.1])
    assert panel.figure is fig  # the lines take the data, no new figure
    after = _line(fig, 0, "position").get_ydata()
    assert not np.array_equal(before, after)
    np.testing.assert_array_equal(after, panel.result.theta_m)
    np.testing.assert_array_equal(fig.axes[1].lines[0].get_ydata(), 1e3 * panel.result.torque_mean)
    f1, f2 = panel.result.objectives["iae"], panel.result.objectives["thd"]
    np.testing.assert_array_equal(_line(fig, 2, "this candidate").get_xydata(), [[f1, f2]])
    assert not np.array_equal(star, [[f1, f2]])
    assert f"f1 = {f1:.5g} rad s" in fig.axes[0].get_title()
    lo, hi = fig.axes[0].get_ylim()  # the limits follow the new data
    assert lo <= after.min() and after.max() <= hi
    assert panel.image.value != png


def test_a_failed_candidate_hides_the_star_and_a_good_one_shows_it_again(panel):
    panel.set_gains([0.0, 0.0, 0.0])
    assert not _line(panel.figure, 2, "this candidate").get_visible()
    assert "FAILED" in panel.figure.axes[0].get_title()
    panel.solution.value = 0
    assert _line(panel.figure, 2, "this candidate").get_visible()


def test_configure_changes_scheme_front_and_ranges(panel, front):
    X, F = front
    g = panel.configure("foc", None, trajectory=TRAJ)
    assert panel.scheme == "foc" and panel.solution.options == (("custom", -1),)
    xl, xu = default_position_bounds("foc").as_arrays()
    for j, name in enumerate(("kp", "ki", "kd")):
        s = panel.sliders[name]
        assert s.min == pytest.approx(xl[j]) and s.max == pytest.approx(max(xu[j], X[0, j]))
    np.testing.assert_allclose(g, np.clip(X[0], xl, np.maximum(xu, X[0])))  # gains kept
    assert len(panel.figure.axes) == 2 and panel.result.settings["scheme"] == "foc"


def test_the_redraw_in_place_draws_what_a_full_draw_draws(panel, front):
    import io

    from PIL import Image

    X, _ = front
    for g in (X[1], X[2], [600.0, 4e4, 0.05]):  # the axes kept or refitted
        panel.set_gains(g)
        sent = np.asarray(Image.open(io.BytesIO(panel.image.value)).convert("RGB"))
        panel.figure.canvas.draw()
        full = np.asarray(panel.figure.canvas.buffer_rgba())[..., :3]
        assert sent.shape == full.shape
        assert np.mean(np.any(sent != full, axis=-1)) < 1e-3
