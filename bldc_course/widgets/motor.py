"""Panels of the motor and its drive: the motor model at one angle (lecture 1), an
open-loop run at a duty and a load (lecture 2), an operating point of the averaged
model (lecture 3)."""

from __future__ import annotations

import ipywidgets as widgets
import numpy as np
from IPython.display import clear_output, display

__all__ = [
    "OperatingPointPanel",
    "operating_point_panel",
    "MotorModelPanel",
    "motor_model_panel",
    "OpenLoopPanel",
    "open_loop_panel",
]

# --------------------------------------------------------------------------------------
# an operating point of the duty-averaged six-step model (lecture 3)
# --------------------------------------------------------------------------------------


class OperatingPointPanel:
    """Dial a six-step operating point (duty, load): linearisation against the simulation.

    Two sliders (``continuous_update=False``). :meth:`update` finds the operating point of
    the duty-averaged model (:func:`bldc_course.linear.operating_point`), linearises there
    (:func:`bldc_course.linear.linearise`), and puts the linear response to a duty step
    of ``step`` over the difference of two switching runs (the operating duty and the
    stepped one, both from the operating speed, just after a commutation).

    Parameters
    ----------
    duty : float
        Initial duty (-), 0.05 to 0.9.
    load : float
        Initial load torque (N m), 0 to 0.05.
    step : float
        Duty step (-), ``0 < step <= 0.1``, default 0.05.
    duration : float
        Simulated time after the step (s), ``0 < duration <= 0.2``, default 20 ms.
    motor, drive : MotorPars, DrivePars, optional
        Default the paper's motor at 12 V.

    Attributes
    ----------
    sliders : dict
        ``{"duty", "load"}`` -> ``ipywidgets.FloatSlider`` (load in mN m).
    status : ipywidgets.HTML
        The operating point and its poles.
    output : ipywidgets.Output
        Where the figure is drawn.
    summary : dict
        The last update's figures (see :meth:`update`).
    figure : matplotlib.figure.Figure or None
        The last figure (:func:`bldc_course.plots.operating_point_view`).
    widget : ipywidgets.VBox
        The whole panel.
    """

    def __init__(self, duty=0.5, load=0.02, *, step=0.05, duration=0.02, motor=None, drive=None):
        from ..checks import check_real
        from ..params import DrivePars, MotorPars

        self.motor = MotorPars() if motor is None else motor
        self.drive = DrivePars() if drive is None else drive
        check_real("duty", duty, 0.05, 0.9, lo_open=False)
        check_real("load", load, 0.0, 0.05, "N m", lo_open=False)
        self.step = check_real("step", step, 0.0, 0.1)
        self.duration = check_real("duration", duration, 0.0, 0.2, "s")
        self.sliders = {
            "duty": widgets.FloatSlider(value=float(duty), min=0.05, max=0.9, step=0.01,
                                        description="duty d (-)", continuous_update=False),
            "load": widgets.FloatSlider(value=1e3 * float(load), min=0.0, max=50.0, step=1.0,
                                        description="load (mN m)", continuous_update=False),
        }  # fmt: skip
        self.status = widgets.HTML()
        self.output = widgets.Output()
        self.summary = {}
        self.figure = None
        self._busy = False
        for s in self.sliders.values():
            s.observe(self._on_slider, names="value")
        self.widget = widgets.VBox(
            [widgets.HBox(list(self.sliders.values())), self.status, self.output]
        )

    def _on_slider(self, change):
        if not self._busy:
            self.update()

    def set_point(self, duty, load):
        """Move the sliders to ``duty`` (-) and ``load`` (N m), update once, return the summary."""
        from ..checks import check_real

        check_real("duty", duty, 0.05, 0.9, lo_open=False)
        check_real("load", load, 0.0, 0.05, "N m", lo_open=False)
        self._busy = True
        try:
            self.sliders["duty"].value = float(duty)
            self.sliders["load"].value = 1e3 * float(load)
        finally:
            self._busy = False
        return self.update()

    def update(self):
        """Find the operating point, linearise, simulate the step, redraw.

        Returns
        -------
        dict
            ``duty`` (-), ``load`` (N m), ``omega`` (rad/s), ``i`` (A) at the operating
            point; ``poles`` (1/s); ``final_linear``, ``final_switching`` (rad/s, mean
            speed change over the last quarter); ``switching_over_linear`` (-).
        """
        import math

        import control as ct

        from .. import linear, plots
        from ..simulate import run_open_loop

        d0 = float(self.sliders["duty"].value)
        TL = 1e-3 * float(self.sliders["load"].value)
        sys = linear.six_step_nlsys(self.motor, self.drive)
        op = linear.operating_point(sys, u={"d": d0}, T_L=TL)
        lin = linear.linearise(sys, op)
        p = ct.poles(lin)
        p = p[np.abs(p) > 1e-6]  # theta's integrator
        w0 = max(op.x("omega"), 0.0)
        theta0 = (math.pi / 6 + 1e-3) / self.motor.p
        run = run_open_loop(duty=[d0, d0 + self.step], duration=self.duration,
                            load_torque=TL, omega0=w0, theta0=theta0, dt_out=1e-5,
                            motor=self.motor, drive=self.drive)  # fmt: skip
        dw = run.omega[1] - run.omega[0]
        sub = lin[lin.output_labels.index("omega"), lin.input_labels.index("d")]
        y = self.step * np.ravel(ct.step_response(sub, T=run.t).outputs)
        late = run.t >= 0.75 * self.duration
        fl, fs = float(np.mean(y[late])), float(np.mean(dw[late]))
        self.summary = {"duty": d0, "load": TL, "omega": op.x("omega"), "i": op.x("i"),
                        "poles": p, "final_linear": fl, "final_switching": fs,
                        "switching_over_linear": fs / fl}  # fmt: skip
        self.figure = plots.operating_point_view(
            run.t,
            dw,
            y,
            p,
            step=self.step,
            title=f"six-step at d = {d0:.2f}, T_L = {1e3 * TL:.0f} mN m",
        )
        with self.output:
            clear_output(wait=True)
            display(self.figure)
        poles_txt = ", ".join(f"{v.real:.0f}{v.imag:+.0f}j" for v in p)
        self.status.value = (
            f"operating point: ω = {op.x('omega'):.2f} rad/s, i = {op.x('i'):.4f} A; poles "
            f"{poles_txt} 1/s; speed change after the step: linear {fl:.2f} rad/s, "
            f"switching {fs:.2f} rad/s"
        )
        return dict(self.summary)

    def _ipython_display_(self):
        display(self.widget)


def operating_point_panel(duty=0.5, load=0.02, **kwargs):
    """An :class:`OperatingPointPanel`, drawn once: display it as the last line of a cell.

    Parameters
    ----------
    duty : float
        Initial duty (-).
    load : float
        Initial load torque (N m).
    **kwargs
        ``step``, ``duration``, ``motor``, ``drive`` (see :class:`OperatingPointPanel`).

    Returns
    -------
    OperatingPointPanel
        The panel after its first :meth:`~OperatingPointPanel.update`.
    """
    panel = OperatingPointPanel(duty, load, **kwargs)
    panel.update()
    return panel


# --------------------------------------------------------------------------------------
# lecture 1 (the motor model): back-EMF, Hall sector and phase torques at one angle
# --------------------------------------------------------------------------------------


class MotorModelPanel:
    """Dial the rotor angle and the line current; see the shapes, the sector, the torques.

    A slider for the electrical angle (deg), one for the six-step line current ``I`` (A)
    and a menu for the back-EMF shape. :meth:`update` evaluates the model at that angle
    (no simulation: it is instant) and redraws :func:`bldc_course.plots.emf_torque_at`.

    Parameters
    ----------
    motor : MotorPars, optional
        Motor (its ``ke`` and default shape); default the paper's.
    theta_e_deg : float
        Initial electrical angle (deg), 0..360.
    current : float
        Initial line current (A), 0..2.

    Attributes
    ----------
    sliders : dict
        ``{"theta_e_deg", "current"}`` -> ``ipywidgets.FloatSlider``.
    shape : ipywidgets.Dropdown
        ``"trapezoidal"`` or ``"sinusoidal"``.
    summary : dict
        The last update's figures (see :meth:`update`).
    figure : matplotlib.figure.Figure or None
        The last figure.
    widget : ipywidgets.VBox
        The whole panel.
    """

    def __init__(self, motor=None, *, theta_e_deg=75.0, current=0.5):
        from ..params import MotorPars

        self.motor = MotorPars() if motor is None else motor
        for name, v, lo, hi in (("theta_e_deg", theta_e_deg, 0.0, 360.0),
                                ("current", current, 0.0, 2.0)):  # fmt: skip
            if not (np.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"{name} = {v!r}: allowed is {lo:g} <= {name} <= {hi:g}")
        common = {"continuous_update": False, "style": {"description_width": "initial"},
                  "layout": widgets.Layout(width="45%")}  # fmt: skip
        self.sliders = {
            "theta_e_deg": widgets.FloatSlider(value=float(theta_e_deg), min=0.0, max=360.0,
                                               step=1.0, description="theta_e (deg)", **common),
            "current": widgets.FloatSlider(value=float(current), min=0.0, max=2.0, step=0.05,
                                           description="I (A)", **common),
        }  # fmt: skip
        self.shape = widgets.Dropdown(
            options=["trapezoidal", "sinusoidal"], value=self.motor.emf_shape, description="shape"
        )
        self.status = widgets.HTML()
        self.output = widgets.Output()
        self.figure = None
        self.summary = {}
        self._busy = False
        for s in (*self.sliders.values(), self.shape):
            s.observe(self._on_change, names="value")
        self.widget = widgets.VBox(
            [widgets.HBox([*self.sliders.values(), self.shape]), self.status, self.output]
        )

    def _on_change(self, change):
        if not self._busy:
            self.update()

    def set(self, theta_e_deg=None, current=None, shape=None):
        """Move the controls (any of them) and update once.

        Parameters
        ----------
        theta_e_deg : float, optional
            Electrical angle (deg), clipped to 0..360.
        current : float, optional
            Line current (A), clipped to 0..2.
        shape : str, optional
            ``"trapezoidal"`` or ``"sinusoidal"``.

        Returns
        -------
        dict
            As :meth:`update`.
        """
        self._busy = True
        try:
            if theta_e_deg is not None:
                self.sliders["theta_e_deg"].value = float(np.clip(theta_e_deg, 0.0, 360.0))
            if current is not None:
                self.sliders["current"].value = float(np.clip(current, 0.0, 2.0))
            if shape is not None:
                self.shape.value = shape
        finally:
            self._busy = False
        return self.update()

    def update(self):
        """Evaluate the model at the dialled angle and current, and redraw.

        Returns
        -------
        dict
            ``theta_e`` (rad), ``sector`` (0..5), ``high``, ``low`` (phase indices),
            ``f`` (the three shapes, -), ``phase_torque`` (N m, three), ``torque`` (N m).
        """
        from .. import plots
        from ..inverter import HIGH, LOW
        from ..plant import back_emf_shape, hall_sector

        th = np.radians(self.sliders["theta_e_deg"].value)
        current = self.sliders["current"].value
        sec = int(hall_sector(float(th), 0))
        f = back_emf_shape(th, self.shape.value)
        i = np.zeros(3)
        i[HIGH[sec]], i[LOW[sec]] = current, -current
        t_x = self.motor.ke * f * i
        self.summary = {"theta_e": float(th), "sector": sec, "high": HIGH[sec], "low": LOW[sec],
                        "f": f, "phase_torque": t_x, "torque": float(t_x.sum())}  # fmt: skip
        self.figure = plots.emf_torque_at(th, current, self.motor, shape=self.shape.value)
        with self.output:
            clear_output(wait=True)
            display(self.figure)
        self.status.value = (
            f"Hall sector {sec}: high phase {'abc'[HIGH[sec]]}, low {'abc'[LOW[sec]]}; "
            f"torque {1e3 * self.summary['torque']:.3f} mN m "
            f"(2 ke I = {2e3 * self.motor.ke * current:.3f} mN m)"
        )
        return dict(self.summary)

    def _ipython_display_(self):
        display(self.widget)


def motor_model_panel(motor=None, *, theta_e_deg=75.0, current=0.5):
    """A :class:`MotorModelPanel`, drawn once: display it as the last line of a cell.

    Parameters
    ----------
    motor : MotorPars, optional
        Motor; default the paper's.
    theta_e_deg, current : float
        Initial electrical angle (deg) and line current (A).

    Returns
    -------
    MotorModelPanel
        The panel after its first :meth:`~MotorModelPanel.update`.
    """
    panel = MotorModelPanel(motor, theta_e_deg=theta_e_deg, current=current)
    panel.update()
    return panel


# --------------------------------------------------------------------------------------
# lecture 2 (the power stage and six-step): an open-loop run at a duty and a load
# --------------------------------------------------------------------------------------


class OpenLoopPanel:
    """Dial the six-step duty and the load torque; see speed, currents and torque.

    A release of a slider simulates the open-loop run on the switching (or the averaged)
    inverter (:func:`~bldc_course.simulate.run_open_loop`, from standstill) and redraws
    :func:`bldc_course.plots.open_loop_run`.

    Parameters
    ----------
    duty : float
        Initial duty (-), 0.05..1.
    load_torque : float
        Initial constant load (N m), 0..0.05.
    duration : float
        Simulated time per update (s).
    motor, drive : MotorPars, DrivePars, optional
        Default: the paper's motor at 12 V, 20 kHz.

    Attributes
    ----------
    sliders : dict
        ``{"duty", "load_torque"}`` -> ``ipywidgets.FloatSlider``.
    inverter : ipywidgets.Dropdown
        ``"switching"`` or ``"average"``.
    result : Result or None
        The last run.
    summary : dict
        The last update's figures (see :meth:`update`).
    figure : matplotlib.figure.Figure or None
        The last figure.
    widget : ipywidgets.VBox
        The whole panel.
    """

    def __init__(self, *, duty=0.6, load_torque=0.02, duration=0.03, motor=None, drive=None):
        for name, v, lo, hi in (("duty", duty, 0.05, 1.0), ("load_torque", load_torque, 0.0, 0.05),
                                ("duration", duration, 1e-3, 0.5)):  # fmt: skip
            if not (np.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"{name} = {v!r}: allowed is {lo:g} <= {name} <= {hi:g}")
        self.duration, self.motor, self.drive = float(duration), motor, drive
        common = {"continuous_update": False, "style": {"description_width": "initial"},
                  "layout": widgets.Layout(width="40%")}  # fmt: skip
        self.sliders = {
            "duty": widgets.FloatSlider(value=float(duty), min=0.05, max=1.0, step=0.01,
                                        description="duty (-)", **common),
            "load_torque": widgets.FloatSlider(value=float(load_torque), min=0.0, max=0.05,
                                               step=0.001, readout_format=".3f",
                                               description="load (N m)", **common),
        }  # fmt: skip
        self.inverter = widgets.Dropdown(
            options=["switching", "average"], value="switching", description="inverter"
        )
        self.status = widgets.HTML()
        self.output = widgets.Output()
        self.result = None
        self.figure = None
        self.summary = {}
        self._busy = False
        for s in (*self.sliders.values(), self.inverter):
            s.observe(self._on_change, names="value")
        self.widget = widgets.VBox(
            [widgets.HBox([*self.sliders.values(), self.inverter]), self.status, self.output]
        )

    def _on_change(self, change):
        if not self._busy:
            self.update()

    def set(self, duty=None, load_torque=None, inverter=None):
        """Move the controls (any of them) and update once.

        Parameters
        ----------
        duty : float, optional
            Duty (-), clipped to 0.05..1.
        load_torque : float, optional
            Load (N m), clipped to 0..0.05.
        inverter : str, optional
            ``"switching"`` or ``"average"``.

        Returns
        -------
        dict
            As :meth:`update`.
        """
        self._busy = True
        try:
            for name, v in (("duty", duty), ("load_torque", load_torque)):
                if v is not None:
                    s = self.sliders[name]
                    s.value = float(np.clip(v, s.min, s.max))
            if inverter is not None:
                self.inverter.value = inverter
        finally:
            self._busy = False
        return self.update()

    def update(self):
        """Simulate the run at the dialled duty, load and inverter, and redraw.

        Returns
        -------
        dict
            ``duty`` (-), ``load_torque`` (N m), ``inverter``; over the last half of the
            run ``speed_mean`` (rad/s), ``torque_mean`` (N m), ``current_peak`` (A);
            ``failed`` (bool).
        """
        from .. import plots
        from ..simulate import run_open_loop

        duty = self.sliders["duty"].value
        TL = self.sliders["load_torque"].value
        self.result = run_open_loop(
            duty=duty, load_torque=TL, duration=self.duration, motor=self.motor,
            drive=self.drive, inverter=self.inverter.value, dt_out=5e-6,
        )  # fmt: skip
        s = self.result.summary()
        self.summary = {"duty": float(duty), "load_torque": float(TL),
                        "inverter": self.inverter.value, "speed_mean": s["speed_mean"],
                        "torque_mean": s["torque_mean"], "current_peak": s["current_peak"],
                        "failed": s["failed"]}  # fmt: skip
        self.figure = plots.open_loop_run(self.result, load_torque=TL, t_zoom=0.002)
        with self.output:
            clear_output(wait=True)
            display(self.figure)
        self.status.value = (
            f"duty {duty:.2f}, load {1e3 * TL:.1f} mN m, {self.inverter.value} inverter: "
            f"speed {s['speed_mean']:.1f} rad/s, torque {1e3 * s['torque_mean']:.2f} mN m, "
            f"peak current {s['current_peak']:.3f} A (last half of the run)"
            + (" <b>(failed)</b>" if s["failed"] else "")
        )
        return dict(self.summary)

    def _ipython_display_(self):
        display(self.widget)


def open_loop_panel(*, duty=0.6, load_torque=0.02, duration=0.03, motor=None, drive=None):
    """An :class:`OpenLoopPanel`, drawn once: display it as the last line of a cell.

    Parameters
    ----------
    duty, load_torque, duration : float
        Initial duty (-), load (N m) and the simulated time per update (s).
    motor, drive : MotorPars, DrivePars, optional
        Default: the paper's motor at 12 V, 20 kHz.

    Returns
    -------
    OpenLoopPanel
        The panel after its first :meth:`~OpenLoopPanel.update`.
    """
    panel = OpenLoopPanel(duty=duty, load_torque=load_torque, duration=duration, motor=motor,
                          drive=drive)  # fmt: skip
    panel.update()
    return panel
