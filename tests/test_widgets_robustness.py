"""Lecture 8's robustness panel builds and updates headless (matplotlib Agg)."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.figure import Figure

from bldc_course import default_trajectory, simulate, widgets

TRAJ = default_trajectory(seed=0, duration=0.3)
GAINS = np.array([[1500.0, 1e6, 0.0], [300.0, 1e5, 0.0]])


@pytest.fixture(scope="module")
def panel():
    o = simulate("six-step", GAINS, trajectory=TRAJ).objectives
    front = (GAINS, np.column_stack([o["iae"], o["thd"]]))
    return widgets.robustness_panel("six-step", front, GAINS, trajectory=TRAJ, t_load=0.25)


def test_nominal_settings_reproduce_the_nominal_objectives(panel):
    assert isinstance(panel.figure, Figure) and panel.result is not None
    assert all(not s.continuous_update for s in panel.sliders.values())
    np.testing.assert_array_equal(panel.settings(R=1.0, J=1.0, ke=1.0, load=0.0), panel.nominal)


def test_a_changed_plant_moves_the_solutions_and_keeps_the_controllers(panel):
    moved = panel.settings(J=0.8, load=20.0)
    assert not np.array_equal(moved, panel.nominal)
    # the load step is in the error panel's run, not in the objectives
    e = panel.result.theta_ref - panel.result.theta_m
    after = panel.result.t > 0.25
    assert np.abs(e[:, after]).max() > 1e-5  # the step shows
    # kept controllers: the same as simulating with the nominal motor's, passed explicitly
    d = panel.fixed
    r = simulate("six-step", GAINS, motor=panel.motor.scaled(J=0.8), trajectory=TRAJ, **d)
    np.testing.assert_array_equal(moved[:, 0], r.objectives["iae"])
    panel.settings(J=1.0, load=0.0)


def test_unknown_setting_is_refused_in_one_line(panel):
    with pytest.raises(ValueError, match="allowed are R, J, ke, load"):
        panel.settings(L=1.2)
