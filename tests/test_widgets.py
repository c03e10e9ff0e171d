"""The lecture panels build and update headless (no front end), with matplotlib Agg.

Each section tests one panel of :mod:`bldc_course.widgets`.
"""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.figure import Figure

from bldc_course import design, stage1, widgets

# --------------------------------------------------------------------------------------
# the speed PI (lecture 4)
# --------------------------------------------------------------------------------------
SHORT = stage1.SpeedScenario(steps=((0.001, 30.0), (0.008, 50.0)), load_time=0.005,
                             load_torque=0.02, duration=0.014)  # fmt: skip


@pytest.fixture(scope="module")
def model():
    return design.SpeedLoopModel("six-step")


def test_speed_pi_panel_builds_and_updates(model):
    d = model.design
    refined = [2 * d.kp, 1.2 * d.ki]
    panel = widgets.speed_pi_panel(
        "six-step", presets={"refined": refined}, scenario=SHORT, model=model
    )
    # built with the first user preset, drawn once
    np.testing.assert_allclose(panel.gains, refined, rtol=1e-9)
    assert isinstance(panel.figure, Figure) and panel.result is not None
    assert all(not s.continuous_update for s in panel.sliders.values())
    s = panel.summary
    for key in ("J", "overshoot", "settling_time", "phase_margin_deg", "gain_margin_db",
                "crossover_hz", "bandwidth_hz", "failed"):  # fmt: skip
        assert key in s
    assert np.isfinite(s["J"]) and not s["failed"]
    assert set(panel.timing) == {"simulate_s", "linear_s", "plot_s", "total_s"}  # make bench
    assert "PM" in panel.status.value


def test_speed_pi_panel_presets_sliders_and_margins(model):
    panel = widgets.SpeedPIPanel("six-step", scenario=SHORT, model=model)
    assert panel.result is None  # the class does not draw until asked
    panel.preset.value = "linear design"  # the menu loads and redraws
    np.testing.assert_allclose(panel.gains, [model.design.kp, model.design.ki], rtol=1e-9)
    assert panel.summary["phase_margin_deg"] == pytest.approx(60.0, abs=0.05)
    before = panel.summary["J"]
    panel.sliders["kp"].value = 2 * model.design.kp  # a slider release redraws
    assert panel.summary["kp"] == pytest.approx(2 * model.design.kp, rel=1e-9)
    assert panel.summary["J"] != before
    assert panel.summary["phase_margin_deg"] < 60.0
    g = panel.set_gains([1e3, 1e-6], update=False)  # clipped to the slider range
    assert g[0] < 1e3 and g[1] > 1e-6


def test_speed_pi_panel_unstable_gains_draw_without_a_linear_curve(model):
    panel = widgets.SpeedPIPanel("six-step", scenario=SHORT, model=model, span=20.0)
    panel.set_gains([15 * model.design.kp, model.design.ki])
    assert panel.summary["gain_margin_db"] < 0
    assert "unstable" in panel.status.value
    assert isinstance(panel.figure, Figure)


def test_speed_pi_panel_foc_and_bad_arguments():
    panel = widgets.speed_pi_panel("foc", scenario=SHORT)
    assert panel.summary["phase_margin_deg"] == pytest.approx(60.0, abs=0.05)
    with pytest.raises(ValueError):
        widgets.SpeedPIPanel("dc")
    with pytest.raises(ValueError):
        widgets.SpeedPIPanel("six-step", gains=[0.0, 1.0])
    with pytest.raises(ValueError):
        widgets.SpeedPIPanel("six-step", span=1.0)


def test_speed_pi_panel_redraws_its_figure_in_place(model):
    panel = widgets.speed_pi_panel("six-step", scenario=SHORT, model=model)
    fig, png = panel.figure, panel.image.value
    w0 = fig.axes[0].lines[0].get_ydata().copy()
    panel.set_gains([1.5 * model.design.kp, model.design.ki])
    assert panel.figure is fig and panel.image.value != png
    w1 = fig.axes[0].lines[0].get_ydata()
    assert not np.array_equal(w0, w1)
    np.testing.assert_array_equal(w1, panel.result.omega)
    assert (
        "kp = " + f"{1.5 * model.design.kp:.3g}"
        in fig.axes[0].get_legend().get_texts()[0].get_text()
    )
    lin = [ln for ln in fig.axes[0].lines if ln.get_label() == "linear model"]
    assert len(lin) == 1  # stable: one linear prediction, moved with the gains
