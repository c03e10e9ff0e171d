"""Interactive panels for the lectures (ipywidgets): dial parameters, see the response.

Each panel is a small class that holds its sliders, an ``ipywidgets.Output`` and its last
result, with an ``update()`` method that simulates and redraws. The sliders call it; a
notebook test calls it directly (no front end needed), so every panel runs headless.
``widget`` is the ipywidgets box; a panel displays itself as that box. Sliders use
``continuous_update=False`` (kf_book's habit): a redraw simulates the motor and draws a
figure, which costs more than a frame. Figures come from :mod:`bldc_course.plots`.

Physics modules never import this one; it imports ipywidgets and (through plots)
matplotlib.
"""

from __future__ import annotations

import ipywidgets as widgets
import numpy as np
from IPython.display import clear_output, display

__all__: list[str] = []


# --------------------------------------------------------------------------------------
# the position PID against a Pareto front (lectures 4 and 5)
# --------------------------------------------------------------------------------------
__all__ += ["PositionPIDPanel", "position_pid_panel"]


class PositionPIDPanel:
    """Dial the position PID ``[kp, ki, kd]`` and see the response against a front.

    Three sliders (``continuous_update=False``: each release simulates the closed loop
    once, tens of milliseconds, and redraws) and a menu that loads a solution of the front.
    :meth:`update` runs the simulation and redraws; it is what the sliders call and what a
    test calls directly. :attr:`widget` is the ipywidgets box; the panel displays itself
    as that box in a notebook.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    run : TuningRun or tuple, optional
        A front (``run.X``, ``run.F`` or a pair ``(X, F)``) to draw the candidate
        against and to load gains from; a TuningRun's ``bounds`` set the slider ranges.
    gains : array_like, optional
        Initial ``[kp (1/s), ki (1/s^2), kd (-)]``; default the front's first solution,
        else :func:`~bldc_course.defaults.default_gains`.
    bounds : PositionBounds or tuple, optional
        Slider ranges ``(xl, xu)`` [kp, ki, kd]; default the run's bounds, else
        :func:`~bldc_course.defaults.default_position_bounds`.
    **simulate_kwargs
        Passed to :func:`~bldc_course.simulate.simulate` (``motor``, ``trajectory``,
        ``inverter``, ``loop``, ``speed_gains``, ...); use the settings of the run the
        front came from, or the candidate's (f1, f2) is not comparable with it.

    Attributes
    ----------
    sliders : dict
        ``{"kp", "ki", "kd"}`` -> ``ipywidgets.FloatSlider``.
    solution : ipywidgets.Dropdown
        Loads a solution of the front into the sliders.
    output : ipywidgets.Output
        Where the figure is drawn.
    result : Result or None
        The last simulation.
    figure : matplotlib.figure.Figure or None
        The last figure (:func:`bldc_course.plots.candidate_view`).
    widget : ipywidgets.VBox
        The whole panel.
    """

    def __init__(self, scheme="six-step", run=None, *, gains=None, bounds=None, **simulate_kwargs):
        from .defaults import default_gains, default_position_bounds
        from .simulate import SCHEMES

        if scheme not in SCHEMES:
            raise ValueError(f"scheme = {scheme!r}: allowed are {', '.join(SCHEMES)}")
        self.scheme = scheme
        self.run = run
        self.simulate_kwargs = dict(simulate_kwargs)
        self._closed_loop = None  # the ClosedLoop of these settings, made by update()
        if run is not None:
            X, F = (run.X, run.F) if hasattr(run, "X") else run
            self._X = np.asarray(X, dtype=float).reshape(-1, 3)
            self._F = np.asarray(F, dtype=float).reshape(-1, 2)
        else:
            self._X, self._F = np.zeros((0, 3)), np.zeros((0, 2))
        if bounds is None:
            if run is not None and getattr(run, "bounds", None) is not None:
                bounds = run.bounds
            else:
                bounds = default_position_bounds(
                    scheme, self.simulate_kwargs.get("motor"), self.simulate_kwargs.get("drive")
                )
        xl, xu = bounds.as_arrays() if hasattr(bounds, "as_arrays") else bounds
        xl, xu = np.asarray(xl, dtype=float), np.asarray(xu, dtype=float)
        if xl.shape != (3,) or xu.shape != (3,) or not np.all(xl < xu):
            raise ValueError(f"bounds = {bounds!r}: need (xl, xu) with 3 values each, xl < xu")
        if gains is None:
            gains = self._X[0] if len(self._X) else default_gains(scheme)["position"]
        g = np.asarray(gains, dtype=float).reshape(-1)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gains = {gains!r}: must be 3 finite numbers [kp, ki, kd]")
        units = ("1/s", "1/s^2", "-")
        self.sliders = {}
        for j, name in enumerate(("kp", "ki", "kd")):
            lo, hi = float(xl[j]), float(xu[j])
            hi = max(hi, float(g[j]))  # a given gain beyond the box widens the slider
            self.sliders[name] = widgets.FloatSlider(
                value=float(np.clip(g[j], lo, hi)),
                min=lo,
                max=hi,
                step=(hi - lo) / 1000.0,
                description=f"{name} ({units[j]})",
                readout_format=".4g",
                continuous_update=False,
                style={"description_width": "initial"},
                layout=widgets.Layout(width="32%"),
            )
        options = [("custom", -1)] + [
            (f"solution {i + 1}: f1 = {f[0]:.5g} rad s, f2 = {f[1]:.4g}", i)
            for i, f in enumerate(self._F)
        ]
        self.solution = widgets.Dropdown(
            options=options, value=-1, description="load", layout=widgets.Layout(width="60%")
        )
        self.status = widgets.HTML()
        self.output = widgets.Output()
        self.result = None
        self.figure = None
        self._busy = False
        for s in self.sliders.values():
            s.observe(self._on_slider, names="value")
        self.solution.observe(self._on_solution, names="value")
        self.widget = widgets.VBox(
            [self.solution, widgets.HBox(list(self.sliders.values())), self.status, self.output]
        )

    # --- callbacks ----------------------------------------------------------------------
    @property
    def gains(self):
        """The slider values ``[kp (1/s), ki (1/s^2), kd (-)]`` (numpy array)."""
        return np.array([self.sliders[n].value for n in ("kp", "ki", "kd")], dtype=float)

    def set_gains(self, gains, update=True):
        """Move the sliders to ``gains`` [kp (1/s), ki (1/s^2), kd (-)] (clipped to range).

        Parameters
        ----------
        gains : array_like
            Three gains.
        update : bool
            Simulate and redraw once afterwards (not once per slider).

        Returns
        -------
        numpy.ndarray
            The gains the sliders now hold.
        """
        g = np.asarray(gains, dtype=float).reshape(-1)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gains = {gains!r}: must be 3 finite numbers [kp, ki, kd]")
        self._busy = True
        try:
            for name, v in zip(("kp", "ki", "kd"), g, strict=True):
                s = self.sliders[name]
                s.value = float(np.clip(v, s.min, s.max))
        finally:
            self._busy = False
        if update:
            self.update()
        return self.gains

    def _on_slider(self, change):
        if not self._busy:
            self.update()

    def _on_solution(self, change):
        i = change["new"]
        if i is not None and i >= 0:
            self.set_gains(self._X[i])

    def update(self):
        """Simulate the closed loop with the slider gains and redraw the figure.

        Returns
        -------
        dict
            The candidate's objectives: ``iae`` (rad s), ``thd`` (-), ``final_error``
            (rad), ``failed`` (bool).
        """
        from . import plots
        from .simulate import ClosedLoop

        if self._closed_loop is None:  # the panel's setting, prepared on the first draw
            self._closed_loop = ClosedLoop(self.scheme, **self.simulate_kwargs)
        g = self.gains
        self.result = self._closed_loop.run(g)
        obj = {
            k: (bool(v) if k == "failed" else float(v)) for k, v in self.result.objectives.items()
        }
        dom = ""
        if len(self._F) and not obj["failed"]:
            f = np.array([obj["iae"], obj["thd"]])
            tol = 1e-9 * np.abs(self._F)  # equal to rounding (a batch and a single run
            # take different compiled paths) is equal, not better
            beaten = np.all(self._F <= f + tol, axis=1) & np.any(self._F < f - tol, axis=1)
            beats = np.all(f <= self._F + tol, axis=1) & np.any(f < self._F - tol, axis=1)
            if beats.any():
                dom = f"dominates {int(beats.sum())} point(s) of the front"
            elif beaten.any():
                dom = f"dominated by {int(beaten.sum())} point(s) of the front"
            else:
                dom = "non-dominated with respect to the front"
        self.status.value = (
            f"<b>{self.scheme}</b> kp = {g[0]:.4g} 1/s, ki = {g[1]:.4g} 1/s², kd = {g[2]:.4g}: "
            + (
                "<b>failed</b>"
                if obj["failed"]
                else f"f1 = {obj['iae']:.5g} rad s, f2 = {obj['thd']:.4g}, "
                f"final error {obj['final_error']:.2e} rad; {dom}"
            )
        )
        self.figure = plots.candidate_view(
            self.result, self.run if len(self._F) else None, title=self.scheme
        )
        with self.output:
            clear_output(wait=True)
            display(self.figure)
        return obj

    def _ipython_display_(self):
        display(self.widget)


def position_pid_panel(scheme="six-step", run=None, **kwargs):
    """A :class:`PositionPIDPanel`, drawn once: display it as the last line of a cell.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    run : TuningRun or tuple, optional
        The front to draw the candidate against (see :class:`PositionPIDPanel`).
    **kwargs
        ``gains``, ``bounds`` and the keyword arguments of
        :func:`~bldc_course.simulate.simulate` (see :class:`PositionPIDPanel`).

    Returns
    -------
    PositionPIDPanel
        The panel after its first :meth:`~PositionPIDPanel.update`.
    """
    panel = PositionPIDPanel(scheme, run, **kwargs)
    panel.update()
    return panel


# --------------------------------------------------------------------------------------
# the speed PI (lecture 3)
# --------------------------------------------------------------------------------------
__all__ += ["SpeedPIPanel", "speed_pi_panel"]


class SpeedPIPanel:
    """Dial the speed PI ``[kp, ki]``: nonlinear response, torque and linear margins.

    Two logarithmic sliders (``continuous_update=False``: a release simulates the
    speed-loop scenario on the switching model once, ~10 ms, and redraws) and a menu of
    preset gains (the linear design, the refined ones, ...).  :meth:`update` simulates,
    computes the margins of the linear loop and its prediction of the scenario, and
    redraws; it is what the sliders call and what a test calls directly.  The time each
    part took is kept in :attr:`timing`.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    gains : array_like, optional
        Initial ``[kp, ki]`` (six-step: duty s/rad, duty/rad; FOC: A s/rad, A/rad);
        default the first preset, else the linear design.
    presets : mapping of str to array_like, optional
        Label -> ``[kp, ki]`` offered in the menu; the linear design is always offered.
    scenario : SpeedScenario, optional
        Default :class:`~bldc_course.stage1.SpeedScenario` ().
    span : float
        Each slider spans ``gain/span`` to ``gain*span`` around the linear design (-).
    model : SpeedLoopModel, optional
        The linear loop (built for ``scheme`` when not given).
    **evaluate_kwargs
        Passed to :func:`~bldc_course.stage1.evaluate_speed_pi` (``motor``, ``drive``,
        ``inverter``, ``overshoot_free``, ``overshoot_weight``, ``dt_out``).

    Attributes
    ----------
    sliders : dict
        ``{"kp", "ki"}`` -> ``ipywidgets.FloatLogSlider``.
    preset : ipywidgets.Dropdown
        Loads preset gains into the sliders.
    status : ipywidgets.HTML
        Margins, objective and timing of the last update.
    output : ipywidgets.Output
        Where the figure is drawn.
    result : Result or None
        The last simulation.
    summary : dict
        The last update's figures (see :meth:`update`).
    timing : dict
        Seconds spent in the last update: ``simulate_s``, ``linear_s``, ``plot_s``,
        ``total_s``.
    figure : matplotlib.figure.Figure or None
        The last figure (:func:`bldc_course.plots.speed_loop_runs`).
    widget : ipywidgets.VBox
        The whole panel.
    """

    def __init__(
        self, scheme="six-step", gains=None, *, presets=None, scenario=None, span=8.0,
        model=None, **evaluate_kwargs,
    ):  # fmt: skip
        from .design import SpeedLoopModel
        from .simulate import SCHEMES
        from .stage1 import SpeedScenario

        if scheme not in SCHEMES:
            raise ValueError(f"scheme = {scheme!r}: allowed are {', '.join(SCHEMES)}")
        if not (np.isfinite(span) and span > 1.0):
            raise ValueError(f"span = {span!r}: allowed is span > 1 (-)")
        self.scheme = scheme
        self.evaluate_kwargs = dict(evaluate_kwargs)
        self.model = (
            SpeedLoopModel(scheme, evaluate_kwargs.get("motor"), evaluate_kwargs.get("drive"))
            if model is None
            else model
        )
        self.scenario = SpeedScenario() if scenario is None else scenario
        d = self.model.design
        self.presets = {"linear design": np.array([d.kp, d.ki])}
        for label, g in (presets or {}).items():
            self.presets[label] = self._check(g)
        if gains is None:
            gains = list(self.presets.values())[1 if len(self.presets) > 1 else 0]
        g = self._check(gains)
        units = ("s/rad", "1/rad") if scheme == "six-step" else ("A s/rad", "A/rad")
        self.sliders = {}
        for j, name in enumerate(("kp", "ki")):
            centre = np.log10((d.kp, d.ki)[j])
            lo, hi = centre - np.log10(span), centre + np.log10(span)
            lo, hi = min(lo, np.log10(g[j])), max(hi, np.log10(g[j]))
            self.sliders[name] = widgets.FloatLogSlider(
                value=float(g[j]),
                base=10.0,
                min=float(lo),
                max=float(hi),
                step=(hi - lo) / 200.0,
                description=f"{name} ({units[j]})",
                readout_format=".4g",
                continuous_update=False,
                style={"description_width": "initial"},
                layout=widgets.Layout(width="48%"),
            )
        self.preset = widgets.Dropdown(
            options=[("custom", "")] + [(k, k) for k in self.presets],
            value="",
            description="load",
            layout=widgets.Layout(width="40%"),
        )
        self.status = widgets.HTML()
        self.output = widgets.Output()
        self.result = None
        self.figure = None
        self.summary = {}
        self.timing = {}
        self._busy = False
        for s in self.sliders.values():
            s.observe(self._on_slider, names="value")
        self.preset.observe(self._on_preset, names="value")
        self.widget = widgets.VBox(
            [self.preset, widgets.HBox(list(self.sliders.values())), self.status, self.output]
        )

    @staticmethod
    def _check(g):
        a = np.asarray(g, dtype=float).reshape(-1)
        if a.shape != (2,) or not np.all(np.isfinite(a)) or np.any(a <= 0):
            raise ValueError(f"gains = {g!r}: must be [kp, ki], two finite numbers > 0")
        return a

    @property
    def gains(self):
        """The slider values ``[kp, ki]`` (numpy array)."""
        return np.array([self.sliders["kp"].value, self.sliders["ki"].value], dtype=float)

    def set_gains(self, gains, update=True):
        """Move the sliders to ``gains`` ``[kp, ki]`` (clipped to their range).

        Parameters
        ----------
        gains : array_like
            Two gains (six-step: duty s/rad, duty/rad; FOC: A s/rad, A/rad).
        update : bool
            Simulate and redraw once afterwards (not once per slider).

        Returns
        -------
        numpy.ndarray
            The gains the sliders now hold.
        """
        g = self._check(gains)
        self._busy = True
        try:
            for name, v in zip(("kp", "ki"), g, strict=True):
                s = self.sliders[name]
                s.value = float(np.clip(v, s.base**s.min, s.base**s.max))
        finally:
            self._busy = False
        if update:
            self.update()
        return self.gains

    def _on_slider(self, change):
        if not self._busy:
            self.update()

    def _on_preset(self, change):
        if change["new"]:
            self.set_gains(self.presets[change["new"]])

    def update(self):
        """Simulate the scenario with the slider gains, recompute the margins, redraw.

        Returns
        -------
        dict
            ``kp``, ``ki``; ``J`` (s, :func:`~bldc_course.stage1.speed_objective`);
            ``overshoot`` (-, largest of the steps); ``settling_time`` (s, slowest
            step); ``phase_margin_deg`` (deg), ``gain_margin_db`` (dB),
            ``crossover_hz`` and ``bandwidth_hz`` (Hz) of the linear loop; ``failed``.
        """
        import time

        from . import plots
        from .stage1 import evaluate_speed_pi

        t0 = time.perf_counter()
        kp, ki = self.gains
        J, met, self.result = evaluate_speed_pi(
            self.scheme, [kp, ki], self.scenario, **self.evaluate_kwargs
        )
        t1 = time.perf_counter()
        m = self.model.exact_margins(kp, ki)
        stable = m["phase_margin_deg"] > 0 and m["gain_margin_db"] > 0
        linear = None
        if stable:
            linear = {"linear model": self.model.response(kp, ki, self.scenario)}
        t2 = time.perf_counter()
        self.figure = plots.speed_loop_runs(
            self.result,
            [f"switching model, kp = {kp:.3g}, ki = {ki:.3g}"],
            linear=linear,
            title=f"{self.scheme}: speed loop on the stage-1 scenario",
        )
        with self.output:
            clear_output(wait=True)
            display(self.figure)
        t3 = time.perf_counter()
        self.timing = {"simulate_s": t1 - t0, "linear_s": t2 - t1, "plot_s": t3 - t2,
                       "total_s": t3 - t0}  # fmt: skip
        self.summary = {
            "kp": float(kp),
            "ki": float(ki),
            "J": float(J),
            "overshoot": float(np.max(met["overshoot"])),
            "settling_time": float(np.max(met["settling_time"])),
            "phase_margin_deg": m["phase_margin_deg"],
            "gain_margin_db": m["gain_margin_db"],
            "crossover_hz": m["gain_crossover_hz"],
            "bandwidth_hz": m["closed_loop_bandwidth_hz"],
            "failed": bool(met["failed"]),
        }
        s = self.summary
        lin_txt = (
            f"linear loop: PM {s['phase_margin_deg']:.1f}°, GM {s['gain_margin_db']:.1f} dB, "
            f"crossover {s['crossover_hz']:.0f} Hz, bandwidth {s['bandwidth_hz']:.0f} Hz"
            if stable
            else "<b>linear loop unstable</b> (no linear prediction drawn)"
        )
        self.status.value = (
            f"<b>{self.scheme}</b> kp = {kp:.4g}, ki = {ki:.4g} &nbsp;|&nbsp; {lin_txt}"
            f"<br>switching model: J = {1e3 * s['J']:.3f} ms, largest overshoot "
            f"{100 * s['overshoot']:.1f} %, slowest settling {1e3 * s['settling_time']:.2f} ms"
            + (" <b>(failed)</b>" if s["failed"] else "")
            + f" &nbsp;|&nbsp; redraw {1e3 * self.timing['total_s']:.0f} ms (simulation "
            f"{1e3 * self.timing['simulate_s']:.0f} ms)"
        )
        return dict(self.summary)

    def _ipython_display_(self):
        display(self.widget)


def speed_pi_panel(scheme="six-step", gains=None, **kwargs):
    """A :class:`SpeedPIPanel`, drawn once: display it as the last line of a cell.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    gains : array_like, optional
        Initial ``[kp, ki]``; default the first preset, else the linear design.
    **kwargs
        ``presets``, ``scenario``, ``span``, ``model`` and the keyword arguments of
        :func:`~bldc_course.stage1.evaluate_speed_pi` (see :class:`SpeedPIPanel`).

    Returns
    -------
    SpeedPIPanel
        The panel after its first :meth:`~SpeedPIPanel.update`.
    """
    panel = SpeedPIPanel(scheme, gains, **kwargs)
    panel.update()
    return panel


# --------------------------------------------------------------------------------------
# lecture 1 (the motor model): back-EMF, Hall sector and phase torques at one angle
# --------------------------------------------------------------------------------------
__all__ += ["MotorModelPanel", "motor_model_panel"]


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
        from .params import MotorPars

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
        from . import plots
        from .inverter import HIGH, LOW
        from .plant import back_emf_shape, hall_sector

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
__all__ += ["OpenLoopPanel", "open_loop_panel"]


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
        from . import plots
        from .simulate import run_open_loop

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
