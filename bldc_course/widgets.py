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
# an operating point of the duty-averaged six-step model (lecture 3)
# --------------------------------------------------------------------------------------
__all__ += ["OperatingPointPanel", "operating_point_panel"]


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
        from .checks import check_real
        from .params import DrivePars, MotorPars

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
        from .checks import check_real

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

        from . import linear, plots
        from .simulate import run_open_loop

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
# lecture 5 (NSGA-II by hand): a small population sorted into fronts
# --------------------------------------------------------------------------------------
__all__ += ["FrontSortPanel", "front_sort_panel"]


class FrontSortPanel:
    """Move the points of a small two-objective population and see NSGA-II's steps 4-6.

    Two sliders per point (its f1 and f2, plain numbers, both minimised) and one for the
    number ``N`` of points that survive. Each change sorts the points into fronts
    (pymoo's ``NonDominatedSorting``), computes the crowding distance within each front
    (pymoo's ``calc_crowding_distance`` times the number of objectives: the paper's sum,
    ``inf`` at the ends) and truncates to ``N`` by rank, then crowding (pymoo's
    ``RankAndCrowding``), and redraws (:func:`bldc_course.plots.ranked_points`). No
    simulation: a redraw is cheap, but the sliders still update on release.

    Parameters
    ----------
    F : array_like, shape (n, 2)
        Initial points [f1, f2], 2 <= n <= 12, finite, within ``span``.
    names : sequence of str, optional
        A label per point; default ``"A"``, ``"B"``, ...
    n_keep : int, optional
        Initial number of survivors, 1..n; default ``n // 2 + 1``.
    span : tuple of float
        Range ``(lo, hi)`` of every slider.

    Attributes
    ----------
    sliders : list of tuple
        ``(f1 slider, f2 slider)`` per point (``ipywidgets.FloatSlider``).
    keep : ipywidgets.IntSlider
        The number of survivors ``N``.
    rank : numpy.ndarray of int
        Front of each point after the last update (1 = non-dominated).
    crowding : numpy.ndarray
        Crowding distance of each point within its front (-).
    survivors : numpy.ndarray of int
        Indices of the ``N`` survivors, ascending.
    figure : matplotlib.figure.Figure or None
        The last figure.
    widget : ipywidgets.VBox
        The whole panel.
    """

    def __init__(self, F, names=None, *, n_keep=None, span=(0.0, 10.0)):
        from .checks import check_int

        P = np.array(F, dtype=float)
        if P.ndim != 2 or P.shape[1] != 2 or not 2 <= len(P) <= 12:
            raise ValueError(f"F has shape {P.shape}: must be (n, 2) with 2 <= n <= 12 points")
        lo, hi = (float(v) for v in span)
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise ValueError(f"span = {span!r}: must be (lo, hi), finite, lo < hi")
        if not np.all(np.isfinite(P)) or np.any((P < lo) | (P > hi)):
            raise ValueError(f"F: every value must be finite and within span = {span!r}")
        n = len(P)
        self.names = [chr(ord("A") + i) for i in range(n)] if names is None else list(names)
        if len(self.names) != n:
            raise ValueError(f"names: {len(self.names)} labels for {n} points")
        n_keep = check_int("n_keep", n // 2 + 1 if n_keep is None else n_keep, 1)
        if n_keep > n:
            raise ValueError(f"n_keep = {n_keep}: must be at most the {n} points")

        def slider(v, label):
            return widgets.FloatSlider(
                value=float(v), min=lo, max=hi, step=(hi - lo) / 200.0, description=label,
                continuous_update=False, readout_format=".2f",
                layout=widgets.Layout(width="48%"),
            )  # fmt: skip

        self.sliders = [
            (slider(p[0], f"{nm}: f1"), slider(p[1], f"{nm}: f2"))
            for nm, p in zip(self.names, P, strict=True)
        ]
        self.keep = widgets.IntSlider(
            value=int(n_keep), min=1, max=n, description="keep N", continuous_update=False
        )
        self.status = widgets.HTML()
        self.output = widgets.Output()
        self.figure = None
        self.rank = self.crowding = self.survivors = None
        for pair in self.sliders:
            for s in pair:
                s.observe(self._on_change, names="value")
        self.keep.observe(self._on_change, names="value")
        rows = [widgets.HBox(list(pair)) for pair in self.sliders]
        self.widget = widgets.HBox(
            [widgets.VBox([self.keep, *rows], layout=widgets.Layout(width="45%")),
             widgets.VBox([self.output, self.status])]
        )  # fmt: skip

    @property
    def F(self):
        """The points on the sliders, (n, 2) [f1, f2]."""
        return np.array([[a.value, b.value] for a, b in self.sliders], dtype=float)

    def set_points(self, F, update=True):
        """Move the sliders to the points ``F`` (n, 2) (clipped to their range) and, with
        ``update``, sort and redraw once; returns the points the sliders now hold."""
        P = np.asarray(F, dtype=float)
        if P.shape != (len(self.sliders), 2) or not np.all(np.isfinite(P)):
            raise ValueError(f"F has shape {P.shape}: must be ({len(self.sliders)}, 2), finite")
        self._busy = True
        try:
            for (a, b), p in zip(self.sliders, P, strict=True):
                a.value = float(np.clip(p[0], a.min, a.max))
                b.value = float(np.clip(p[1], b.min, b.max))
        finally:
            self._busy = False
        if update:
            self.update()
        return self.F

    _busy = False

    def _on_change(self, change):
        if not self._busy:
            self.update()

    def update(self):
        """Sort, compute the crowding distances, truncate, redraw.

        Returns
        -------
        dict
            ``rank`` (int per point, 1 = non-dominated), ``crowding`` (per point, within
            its front, the paper's sum) and ``survivors`` (indices, ascending).
        """
        from pymoo.core.population import Population
        from pymoo.core.problem import Problem
        from pymoo.operators.survival.rank_and_crowding import RankAndCrowding
        from pymoo.operators.survival.rank_and_crowding.metrics import calc_crowding_distance
        from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

        from . import plots

        F = self.F
        rank = np.zeros(len(F), dtype=int)
        cd = np.zeros(len(F))
        for r, front in enumerate(NonDominatedSorting().do(F), start=1):
            rank[front] = r
            cd[front] = F.shape[1] * calc_crowding_distance(F[front])
        pop = Population.new("F", F, "index", np.arange(len(F)))
        kept = RankAndCrowding().do(Problem(n_var=1, n_obj=2), pop, n_survive=self.keep.value,
                                    random_state=np.random.default_rng(0))  # fmt: skip
        self.rank, self.crowding = rank, cd
        self.survivors = np.sort(np.asarray(kept.get("index"), dtype=int))
        self.figure = plots.ranked_points(F, rank, cd, names=self.names, survivors=self.survivors)
        dropped = [self.names[i] for i in range(len(F)) if i not in set(self.survivors)]
        self.status.value = (
            f"{rank.max()} front(s); keeping N = {self.keep.value}: dropped "
            f"{', '.join(dropped) if dropped else 'none'}"
        )
        with self.output:
            clear_output(wait=True)
            display(self.figure)
        return {"rank": rank, "crowding": cd, "survivors": self.survivors}

    def _ipython_display_(self):
        display(self.widget)


def front_sort_panel(F, names=None, **kwargs):
    """A :class:`FrontSortPanel`, drawn once: display it as the last line of a cell.

    Parameters
    ----------
    F : array_like, shape (n, 2)
        Initial points [f1, f2] (see :class:`FrontSortPanel`).
    names : sequence of str, optional
        A label per point.
    **kwargs
        ``n_keep`` and ``span`` (see :class:`FrontSortPanel`).

    Returns
    -------
    FrontSortPanel
        The panel after its first :meth:`~FrontSortPanel.update`.
    """
    panel = FrontSortPanel(F, names, **kwargs)
    panel.update()
    return panel


# --------------------------------------------------------------------------------------
# lecture 8: the robustness of chosen solutions
# --------------------------------------------------------------------------------------
__all__ += ["RobustnessPanel", "robustness_panel"]


class RobustnessPanel:
    """Move the motor off its data sheet and add a load step: where do chosen gains go?

    Sliders scale ``R``, ``J`` and ``ke`` (0.5 to 1.5 times nominal) and set a load-torque
    step (mN m) at ``t_load``; the speed PI, the current PIs and the derivative filter stay
    as designed for the nominal motor (a real drive does not redesign them). :meth:`update`
    simulates the chosen solutions on the changed plant (the objectives without the load
    step, whose constant torque would count as low-frequency torque in f2; the error panel
    with it) and redraws
    (:func:`bldc_course.plots.robustness_view`); the sliders call it, and so can a test.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    run : TuningRun or tuple
        The nominal front (``run.F`` or a pair ``(X, F)``).
    gains : array_like, shape (k, 3)
        The chosen solutions [kp (1/s), ki (1/s^2), kd (-)].
    labels : sequence of str, optional
        Their names.
    trajectory : Trajectory, optional
        Reference; default :func:`~bldc_course.simulate.default_trajectory`.
    t_load : float
        Time of the load step (s), in the final hold by default.
    motor, drive : MotorPars, DrivePars, optional
        The nominal plant; default the paper's motor at 12 V.

    Attributes
    ----------
    sliders : dict
        ``{"R", "J", "ke", "load"}`` -> ``ipywidgets.FloatSlider``.
    nominal : numpy.ndarray
        Objectives (k, 2) [f1 (rad s), f2 (-)] on the nominal plant, no load step.
    result : Result or None
        The last simulation on the changed plant (with the load step, if any).
    figure : matplotlib.figure.Figure or None
        The last figure.
    widget : ipywidgets.VBox
        The whole panel.
    """

    def __init__(self, scheme, run, gains, *, labels=None, trajectory=None, t_load=0.5,
                 motor=None, drive=None):  # fmt: skip
        from .defaults import default_gains
        from .params import DrivePars, MotorPars
        from .simulate import LoopCfg, default_trajectory, simulate

        self.scheme = scheme
        self.run = run
        self.gains = np.asarray(gains, dtype=float).reshape(-1, 3)
        self.labels = labels
        self.trajectory = default_trajectory() if trajectory is None else trajectory
        self.t_load = float(t_load)
        self.motor = MotorPars() if motor is None else motor
        self.drive = DrivePars() if drive is None else drive
        d = default_gains(scheme, self.motor, self.drive)
        self.fixed = dict(speed_gains=d["speed"], current_gains=d["current"],
                          loop=LoopCfg(Tf=d["Tf"]), drive=self.drive)  # fmt: skip
        o = simulate(scheme, self.gains, motor=self.motor, trajectory=self.trajectory,
                     **self.fixed).objectives  # fmt: skip
        self.nominal = np.column_stack([o["iae"], o["thd"]])
        self.sliders = {}
        for name, lo, hi, v, desc in (
            ("R", 0.5, 1.5, 1.0, "R x"),
            ("J", 0.5, 1.5, 1.0, "J x"),
            ("ke", 0.5, 1.5, 1.0, "ke x"),
            ("load", 0.0, 40.0, 0.0, f"load step at {self.t_load:g} s (mN m)"),
        ):
            self.sliders[name] = widgets.FloatSlider(
                value=v, min=lo, max=hi, step=0.05 if name != "load" else 1.0,
                description=desc, continuous_update=False,
                style={"description_width": "initial"}, layout=widgets.Layout(width="24%"),
            )  # fmt: skip
            self.sliders[name].observe(self._on_slider, names="value")
        self._busy = False
        self.status = widgets.HTML()
        self.output = widgets.Output()
        self.result = None
        self.figure = None
        self.widget = widgets.VBox(
            [widgets.HBox(list(self.sliders.values())), self.status, self.output]
        )

    def settings(self, **values):
        """Set sliders (``R``, ``J``, ``ke`` factors, ``load`` in mN m) and redraw once.

        Returns
        -------
        numpy.ndarray
            :meth:`update`'s objectives on the changed plant.
        """
        unknown = set(values) - set(self.sliders)
        if unknown:
            raise ValueError(f"settings: unknown {sorted(unknown)}; allowed are R, J, ke, load")
        self._busy = True
        try:
            for name, v in values.items():
                s = self.sliders[name]
                s.value = float(np.clip(v, s.min, s.max))
        finally:
            self._busy = False
        return self.update()

    def _on_slider(self, change):
        if not self._busy:
            self.update()

    def update(self):
        """Simulate the chosen solutions on the changed plant and redraw.

        Returns
        -------
        numpy.ndarray
            Objectives (k, 2) [f1 (rad s), f2 (-)] on the changed plant.
        """
        from . import plots
        from .simulate import simulate

        f = {n: self.sliders[n].value for n in ("R", "J", "ke")}
        TL = 1e-3 * self.sliders["load"].value
        motor = self.motor.scaled(**f)
        # the objectives without the load step (a constant load in the hold would count as
        # low-frequency torque in f2), the error panel with it
        res = simulate(self.scheme, self.gains, motor=motor, trajectory=self.trajectory,
                       **self.fixed)  # fmt: skip
        o = res.objectives
        if TL > 0:
            traj = self.trajectory.with_load_step(self.t_load, TL)
            res = simulate(self.scheme, self.gains, motor=motor, trajectory=traj, **self.fixed)
        self.result = res
        moved = np.column_stack([o["iae"], o["thd"]])
        change = 100 * (moved / self.nominal - 1)
        e_end = np.abs(self.result.theta_ref[:, -1] - self.result.theta_m[:, -1])
        self.status.value = (
            f"<b>{self.scheme}</b> R x {f['R']:g}, J x {f['J']:g}, ke x {f['ke']:g}, "
            f"load step {1e3 * TL:g} mN m: f1 change {np.round(change[:, 0], 2)} %, "
            f"f2 change {np.round(change[:, 1], 1)} %; final error "
            + ", ".join(f"{v:.1e}" for v in e_end)
            + " rad"
            + ("; <b>failed</b>" if np.any(o["failed"]) or np.any(res.objectives["failed"]) else "")
        )
        t_end = float(self.result.t[-1])
        self.figure = plots.robustness_view(
            self.run, self.nominal, moved, self.result, labels=self.labels,
            t_window=(min(self.t_load, t_end) - 0.01, min(self.t_load + 0.05, t_end)),
            title=self.scheme,
        )  # fmt: skip
        with self.output:
            clear_output(wait=True)
            display(self.figure)
        return moved

    def _ipython_display_(self):
        display(self.widget)


def robustness_panel(scheme, run, gains, **kwargs):
    """A :class:`RobustnessPanel`, drawn once: display it as the last line of a cell.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    run : TuningRun or tuple
        The nominal front.
    gains : array_like, shape (k, 3)
        The chosen solutions.
    **kwargs
        ``labels``, ``trajectory``, ``t_load``, ``motor``, ``drive`` (see the class).

    Returns
    -------
    RobustnessPanel
        The panel after its first :meth:`~RobustnessPanel.update`.
    """
    panel = RobustnessPanel(scheme, run, gains, **kwargs)
    panel.update()
    return panel
