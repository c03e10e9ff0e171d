"""The tuning dashboard (``make app``) driven from Python: fronts found, entries checked."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from bldc_course.defaults import default_position_bounds
from bldc_course.runs import save_run
from bldc_course.tuning import MIN_POP, make_evaluator, tune
from bldc_course.widgets import TuningDashboard, find_front


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """A results folder: a tiny six-step run on the default setting, and a broken folder."""
    top = tmp_path_factory.mktemp("results")
    ev = make_evaluator("six-step")
    run = tune(ev, default_position_bounds("six-step"), pop_size=MIN_POP, n_gen=2, seed=0,
               progress=False)  # fmt: skip
    save_run(run, top / "tiny")
    (top / "broken").mkdir()
    (top / "broken" / "settings.json").write_text("{not json")
    return top, run


@pytest.fixture()
def dash(results):
    return TuningDashboard(results[0], tune_missing=False)


def test_find_front_matches_the_evaluator_text_and_skips_what_does_not_load(results):
    top, run = results
    found, folder = find_front(top, make_evaluator("six-step").description)
    assert folder.name == "tiny" and np.array_equal(found.F, run.F)
    assert find_front(top, make_evaluator("foc").description) == (None, None)
    assert find_front(top / "missing", "x") == (None, None)


def test_the_dashboard_draws_the_candidate_on_the_saved_front(dash, results):
    _, run = results
    assert "tiny" in dash.front_info.value
    assert np.array_equal(dash.panel.gains, run.X[0])  # the front's first solution
    assert "f1 = " in dash.panel.status.value and "front" in dash.panel.status.value
    assert dash.boxes["kp"].value == f"{run.X[0, 0]:.6g}"
    assert dash.panel.image.value and dash._speed_view.image.value


def test_a_slider_move_changes_readout_figures_and_boxes(dash):
    status, png = dash.panel.status.value, dash._speed_view.image.value
    w0 = dash.speed_figure.axes[0].lines[0].get_ydata().copy()
    dash.panel.sliders["kp"].value = 0.5 * dash.panel.sliders["kp"].value
    assert dash.panel.status.value != status
    assert dash._speed_view.image.value != png
    w1 = dash.speed_figure.axes[0].lines[0].get_ydata()
    assert not np.array_equal(w0, w1)
    np.testing.assert_array_equal(w1, dash.panel.result.omega)
    assert dash.boxes["kp"].value == f"{dash.panel.gains[0]:.6g}"


def test_the_speed_pi_changes_the_run_and_says_it_is_not_like_for_like(dash):
    f1 = dash.panel.result.objectives["iae"]
    dash.speed_sliders["kp"].value = 1.5 * dash.speed_sliders["kp"].value
    s = dash.panel.result.settings["speed_gains"]
    assert s[0] == pytest.approx(dash.speed_sliders["kp"].value, rel=1e-12)
    assert dash.panel.result.objectives["iae"] != f1
    assert "not like for like" in dash.panel.status.value


@pytest.mark.parametrize(
    ("box", "text", "said"),
    [("kd", "-0.1", "allowed is 0 <= kd"), ("kp", "abc", "must be a real number"),
     ("ki", "nan", "finite"), ("speed kp", "0", "allowed is 0 < speed_kp")],
)  # fmt: skip
def test_a_bad_entry_is_one_line_and_changes_nothing(dash, box, text, said):
    g, spd = dash.panel.gains, dash.speed_gains
    dash.boxes[box].value = text
    assert said in dash.message.value and "\n" not in dash.message.value
    assert np.array_equal(dash.panel.gains, g) and np.array_equal(dash.speed_gains, spd)
    dash.boxes["kd"].value = "0.01"  # a good one clears the message and moves the slider
    assert dash.message.value == "" and dash.panel.gains[2] == pytest.approx(0.01)


def test_a_typed_gain_beyond_the_slider_widens_it(dash):
    hi = dash.panel.sliders["kp"].max
    dash.boxes["kp"].value = f"{2 * hi:g}"
    assert dash.panel.sliders["kp"].max == pytest.approx(2 * hi)
    assert dash.panel.gains[0] == pytest.approx(2 * hi)


def test_scheme_and_motor_without_a_saved_front(dash):
    dash.scheme.value = "foc"
    assert dash.panel.scheme == "foc" and "No saved front" in dash.front_info.value
    assert dash.panel.result.settings["scheme"] == "foc"
    assert "A s/rad" in dash.speed_sliders["kp"].description
    dash.motor.value = "sinusoidal"
    assert dash.panel.result.settings["motor"]["emf_shape"] == "sinusoidal"
    assert dash.message.value == ""


def test_a_setting_without_a_saved_front_gets_one_tuned_in_memory(results, tmp_path):
    dash = TuningDashboard(tmp_path, tune_missing=True)  # an empty results folder
    assert "tuned now" in dash.front_info.value and dash.front_folder is None
    run = dash.panel.run
    assert len(run.F) >= 1 and run.settings["pop_size"] == 10 and run.settings["n_gen"] == 30
    assert list(tmp_path.iterdir()) == [], "the tuned front is not written anywhere"


def test_the_torque_reading_menu_changes_what_f2_measures(dash):
    f2_band = dash.panel.result.objectives["thd"]
    dash.reading_menu.value = "hold"
    assert dash.reading == "hold" and dash.message.value == ""
    assert "No saved front" in dash.front_info.value  # the saved run is a band-reading run
    f2_hold = dash.panel.result.objectives["thd"]
    assert f2_hold != f2_band
    assert 1e-6 < float(np.squeeze(f2_hold)) < 1e-2, "a hold ripple in N m (a few tenths of mN m)"


def test_bad_arguments():
    with pytest.raises(ValueError, match="motor"):
        TuningDashboard(motor="square")
    with pytest.raises(ValueError, match="reading"):
        TuningDashboard(reading="peak")
    with pytest.raises(ValueError, match="scheme"):
        TuningDashboard(scheme="dc")


def test_the_default_results_folder_is_the_lectures(monkeypatch):
    from pathlib import Path

    import bldc_course

    dash = TuningDashboard(tune_missing=False)
    assert (
        dash.results == Path(bldc_course.__file__).resolve().parent.parent / "notebooks" / "results"
    )
