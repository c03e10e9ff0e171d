"""Every figure function runs on a small result and returns a labelled Figure."""

import matplotlib

matplotlib.use("Agg")

import re

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from bldc_course import plots
from bldc_course.inverter import HIGH, LOW
from bldc_course.params import DrivePars, MotorPars
from bldc_course.simulate import run_open_loop
from bldc_course.statespace import simulate_statespace

UNIT = re.compile(r"\(.+\)")  # every axis label names its unit in parentheses


@pytest.fixture(scope="module")
def six_step():
    """4 ms of six-step from standstill: start-up, a commutation, PWM ripple."""
    return run_open_loop(duty=0.6, load_torque=0.02, duration=0.004, dt_out=5e-6)


@pytest.fixture(scope="module")
def batch():
    return run_open_loop(duty=[0.3, 0.6], duration=0.003)


def check_figure(fig, n_axes=None, x_unit=True):
    """A Figure whose panels have data and a unit-labelled y axis, and whose bottom panels
    have a unit-labelled x axis (unless the x axis is categorical: ``x_unit=False``)."""
    assert isinstance(fig, Figure)
    axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    main = [ax for ax in axes if ax.get_subplotspec() is not None]
    if n_axes is not None:
        assert len(main) == n_axes
    for ax in main:
        assert UNIT.search(ax.get_ylabel()), f"y label without unit: {ax.get_ylabel()!r}"
        assert ax.has_data()
    bottom = [ax for ax in main if ax.get_subplotspec().is_last_row()]
    for ax in bottom if x_unit else []:
        assert UNIT.search(ax.get_xlabel()), f"x label without unit: {ax.get_xlabel()!r}"
    fig.canvas.draw()  # renders without error
    return main


def test_back_emf_shapes_both_shapes():
    for shape in ("trapezoidal", "sinusoidal"):
        (ax,) = check_figure(plots.back_emf_shapes(shape), 1)
        assert len(ax.get_lines()) >= 3
        texts = " ".join(t.get_text() for t in ax.texts)
        for sector in range(6):  # every sector is annotated with its six-step phases
            assert f"S{sector}" in texts


def test_back_emf_shapes_annotate_the_inverter_table():
    (ax,) = plots.back_emf_shapes().axes
    texts = {t.get_text().split("\n")[0]: t.get_text() for t in ax.texts}
    for sector in range(6):
        hi, lo = "abc"[HIGH[sector]], "abc"[LOW[sector]]
        assert f"{hi}+ {lo}-" in texts[f"S{sector}"]


def test_phase_currents(six_step):
    (ax,) = check_figure(plots.phase_currents(six_step), 1)
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert {"$i_a$", "$i_b$", "$i_c$"} <= set(labels)
    check_figure(plots.phase_currents(six_step, (0.001, 0.003)), 1)


def test_terminal_voltages_six_step_and_foc(six_step):
    axv, axi = check_figure(plots.terminal_voltages(six_step, (0.0015, 0.003)), 2)
    assert "floating phase terminal" in [ln.get_label() for ln in axv.get_lines()]
    foc = run_open_loop("foc", v_dq=(0.0, 3.0), duration=0.002)
    check_figure(plots.terminal_voltages(foc), 2)


def test_floating_phase_is_neither_high_nor_low(six_step):
    fl = plots.motor._floating_phase(six_step)
    s = six_step.sector.astype(int)
    assert np.all(fl != np.asarray(HIGH)[s]) and np.all(fl != np.asarray(LOW)[s])


def test_torque_bin_means_are_exact_pwm_period_means(six_step):
    (ax,) = check_figure(plots.torque(six_step, load_torque=0.02), 1)
    steps = [p for p in ax.patches if p.get_label().startswith("mean per")]
    assert len(steps) == 1
    values = steps[0].get_data()[0]  # mN m
    coarse = run_open_loop(duty=0.6, load_torque=0.02, duration=0.004)  # dt_out = 1/f_pwm
    np.testing.assert_allclose(values, 1e3 * coarse.torque_mean[1 : 1 + values.size], rtol=1e-9)


def test_speed_single_batch_and_several(six_step, batch):
    check_figure(plots.speed(six_step), 1)
    check_figure(plots.speed(batch, labels=["d = 0.3", "d = 0.6"]), 1)
    fig = plots.speed([six_step, batch], references={"no-load": 127.6}, t_window=(0, 0.002))
    (ax,) = check_figure(fig, 1)
    assert len(ax.get_lines()) == 3 + 1
    with pytest.raises(ValueError, match="labels"):
        plots.speed(batch, labels=["only one"])


def test_energy_bars(six_step):
    (ax,) = check_figure(plots.energy_bars(six_step), 1, x_unit=False)
    assert "residual" in ax.get_title()
    assert [t.get_text() for t in ax.get_xticklabels()] == ["DC link", "sinks"]


def test_euler_vs_zoh():
    axes = check_figure(plots.euler_vs_zoh(MotorPars(), DrivePars(), Ts=(50e-6, 300e-6)), 3)
    euler, zoh = (ln for ln in axes[2].get_lines() if ln.get_label() in ("Euler", "ZOH"))
    assert np.max(zoh.get_ydata()) <= 1.0 < np.max(euler.get_ydata())


def test_statespace_states():
    m = MotorPars()
    x = simulate_statespace(m, [0, 0, 0, 0, 1.0], [0, 0, 0, 0], 50e-6, 50, printed=True)
    check_figure(plots.statespace_states({"printed": x}, 50e-6, title="t"), 2)
    check_figure(plots.statespace_states({"printed": x}, 50e-6, states=("i_a",)), 1)
    with pytest.raises(ValueError, match="unknown"):
        plots.statespace_states({"printed": x}, 50e-6, states=("speed",))


def test_window_errors(six_step):
    with pytest.raises(ValueError, match="t0 < t1"):
        plots.phase_currents(six_step, (0.002, 0.001))
    with pytest.raises(ValueError, match="fewer than two samples"):
        plots.phase_currents(six_step, (1.0, 2.0))


def test_figures_do_not_accumulate_in_pyplot(six_step):
    plt.close("all")
    plots.phase_currents(six_step)
    plots.back_emf_shapes()
    assert plt.get_fignums() == []
