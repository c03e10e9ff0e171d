"""The lecture 1-2 panels (motor model, open loop) and their figures, headless.

The panels are also exercised by the lectures' assert cells; here: their summaries
against the model's closed forms, the figures' labels, and bad input refused.
"""

import matplotlib

matplotlib.use("Agg")

import math
import re

import numpy as np
import pytest
from matplotlib.figure import Figure

from bldc_course import plots, widgets
from bldc_course.inverter import HIGH, LOW
from bldc_course.params import MotorPars
from bldc_course.simulate import run_open_loop

UNIT = re.compile(r"\(.+\)")
MOTOR = MotorPars()


def _labels_have_units(fig):
    for ax in fig.axes:
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            if label:
                assert UNIT.search(label), label


@pytest.mark.parametrize("deg", [31.0, 75.0, 150.0, 269.0, 359.0])
def test_motor_model_panel_six_step_torque_is_2_ke_I_on_the_trapezoid(deg):
    panel = widgets.motor_model_panel(MOTOR, theta_e_deg=deg, current=0.8)
    s = panel.summary
    assert s["high"] == HIGH[s["sector"]] and s["low"] == LOW[s["sector"]]
    assert s["torque"] == pytest.approx(2 * MOTOR.ke * 0.8, rel=1e-9)
    assert s["phase_torque"][3 - s["high"] - s["low"]] == pytest.approx(0.0, abs=1e-12)
    assert isinstance(panel.figure, Figure)
    _labels_have_units(panel.figure)
    assert all(not w.continuous_update for w in panel.sliders.values())


def test_motor_model_panel_sine_shape_ripples():
    panel = widgets.motor_model_panel(MOTOR, theta_e_deg=60.0, current=1.0)
    mid = panel.set(shape="sinusoidal")["torque"]
    edge = panel.set(theta_e_deg=30.0 + 1e-9)["torque"]
    assert mid == pytest.approx(math.sqrt(3) * MOTOR.ke, rel=1e-9)
    assert edge == pytest.approx(1.5 * MOTOR.ke, rel=1e-6)


def test_open_loop_panel_balances_its_load_and_follows_the_sliders():
    panel = widgets.open_loop_panel(duty=0.6, load_torque=0.02, duration=0.01)
    s = panel.summary
    assert not s["failed"] and s["inverter"] == "switching"
    assert s["torque_mean"] == pytest.approx(0.02 + MOTOR.B * s["speed_mean"], rel=0.03)
    assert panel.set(duty=0.9)["speed_mean"] > s["speed_mean"]
    avg = panel.set(duty=0.6, inverter="average")
    assert avg["inverter"] == "average" and avg["speed_mean"] > 0
    assert isinstance(panel.figure, Figure)
    _labels_have_units(panel.figure)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"duty": 0.0}, "duty"),
        ({"load_torque": -0.01}, "load_torque"),
        ({"duration": float("nan")}, "duration"),
    ],
)
def test_open_loop_panel_refuses_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        widgets.OpenLoopPanel(**kwargs)


@pytest.mark.parametrize("kwargs, match", [({"theta_e_deg": 400.0}, "theta_e_deg"),
                                           ({"current": -1.0}, "current")])  # fmt: skip
def test_motor_model_panel_refuses_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        widgets.MotorModelPanel(MOTOR, **kwargs)


def test_open_loop_run_figure_draws_the_pwm_period_mean():
    r = run_open_loop(duty=0.6, load_torque=0.02, duration=0.004, dt_out=5e-6)
    fig = plots.open_loop_run(r, load_torque=0.02, t_zoom=0.001)
    _labels_have_units(fig)
    labels = [ln.get_label() for ln in fig.axes[2].get_lines()]
    assert "PWM-period mean" in labels and "load" in labels
    means = [ln for ln in fig.axes[2].get_lines() if ln.get_label() == "PWM-period mean"][0]
    # each drawn mean is the mean of the 10 torque bins of its 50 us period
    y = np.asarray(means.get_ydata())
    n_per = (r.t.size - 1) // 10
    expected = 1e3 * r.torque_mean[1 : 1 + 10 * n_per].reshape(n_per, 10).mean(axis=1)
    assert y.size >= 15
    np.testing.assert_allclose(y, expected[-y.size :], rtol=1e-12)
