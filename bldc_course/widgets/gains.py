"""Panels that dial the cascade's gains: the position PID against a Pareto front (lectures 6
and 7) and the speed PI (lecture 4)."""

from __future__ import annotations

import ipywidgets as widgets
import numpy as np
from IPython.display import display

from ._common import FigureImage, legends, rescale

__all__ = ["PositionPIDPanel", "position_pid_panel", "SpeedPIPanel", "speed_pi_panel"]

# --------------------------------------------------------------------------------------
# the position PID against a Pareto front (lectures 6 and 7)
# --------------------------------------------------------------------------------------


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
        Where the figure is drawn (it holds :attr:`image`).
    image : ipywidgets.Image
        The figure as a PNG, redrawn in place by :meth:`update`.
    result : Result or None
        The last simulation.
    figure : matplotlib.figure.Figure or None
        The figure (:func:`bldc_course.plots.candidate_view`), built on the first draw;
        each :meth:`update` puts the new run into its lines.
    on_update : list of callable
        Called as ``f(panel)`` after each :meth:`update` (a dashboard redraws its other
        figures from :attr:`result`).
    widget : ipywidgets.VBox
        The whole panel.
    """

    def __init__(self, scheme="six-step", run=None, *, gains=None, bounds=None, **simulate_kwargs):
        from ..simulate import SCHEMES

        if scheme not in SCHEMES:
            raise ValueError(f"scheme = {scheme!r}: allowed are {', '.join(SCHEMES)}")
        self.sliders = {}
        units = ("1/s", "1/s^2", "-")
        for name, unit in zip(("kp", "ki", "kd"), units, strict=True):
            self.sliders[name] = widgets.FloatSlider(
                description=f"{name} ({unit})",
                readout_format=".4g",
                continuous_update=False,
                style={"description_width": "initial"},
                layout=widgets.Layout(width="32%"),
            ).add_class(f"bldc-slider-{name}")
        self.solution = widgets.Dropdown(
            options=[("custom", -1)], value=-1, description="load",
            layout=widgets.Layout(width="60%"),
        )  # fmt: skip
        self.status = widgets.HTML()
        self._view = FigureImage()
        self.output = self._view.output
        self.image = self._view.image
        self.result = None
        self.figure = None
        self.on_update = []
        self._busy = False
        self.configure(scheme, run, gains=gains, bounds=bounds, update=False, **simulate_kwargs)
        for s in self.sliders.values():
            s.observe(self._on_slider, names="value")
        self.solution.observe(self._on_solution, names="value")
        self.widget = widgets.VBox(
            [self.solution, widgets.HBox(list(self.sliders.values())), self.status, self.output]
        )

    def configure(self, scheme, run=None, *, gains=None, bounds=None, update=True,
                  **simulate_kwargs):  # fmt: skip
        """Change the setting: scheme, front and simulation settings (a dashboard's menus).

        The arguments are those of :class:`PositionPIDPanel`; ``gains`` default to the
        sliders' values (the front's first solution, or the default gains, when the panel
        is new). The sliders take the new ranges, the menu the new front.

        Parameters
        ----------
        scheme : str
            ``"six-step"`` or ``"foc"``.
        run : TuningRun or tuple, optional
            The front (see :class:`PositionPIDPanel`).
        gains : array_like, optional
            ``[kp (1/s), ki (1/s^2), kd (-)]``.
        bounds : PositionBounds or tuple, optional
            Slider ranges ``(xl, xu)``.
        update : bool
            Simulate and redraw afterwards.
        **simulate_kwargs
            As for :class:`PositionPIDPanel`.

        Returns
        -------
        numpy.ndarray
            The gains the sliders now hold.
        """
        from ..defaults import default_gains, default_position_bounds
        from ..simulate import SCHEMES

        if scheme not in SCHEMES:
            raise ValueError(f"scheme = {scheme!r}: allowed are {', '.join(SCHEMES)}")
        if run is not None:
            X, F = (run.X, run.F) if hasattr(run, "X") else run
            X = np.asarray(X, dtype=float).reshape(-1, 3)
            F = np.asarray(F, dtype=float).reshape(-1, 2)
        else:
            X, F = np.zeros((0, 3)), np.zeros((0, 2))
        if bounds is None:
            if run is not None and getattr(run, "bounds", None) is not None:
                bounds = run.bounds
            else:
                bounds = default_position_bounds(
                    scheme, simulate_kwargs.get("motor"), simulate_kwargs.get("drive")
                )
        xl, xu = bounds.as_arrays() if hasattr(bounds, "as_arrays") else bounds
        xl, xu = np.asarray(xl, dtype=float), np.asarray(xu, dtype=float)
        if xl.shape != (3,) or xu.shape != (3,) or not np.all(xl < xu):
            raise ValueError(f"bounds = {bounds!r}: need (xl, xu) with 3 values each, xl < xu")
        if gains is None:
            if self.result is not None:  # a configured panel keeps its gains
                gains = self.gains
            else:
                gains = X[0] if len(X) else default_gains(scheme)["position"]
        g = np.asarray(gains, dtype=float).reshape(-1)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gains = {gains!r}: must be 3 finite numbers [kp, ki, kd]")
        self.scheme = scheme
        self.run = run
        self.simulate_kwargs = dict(simulate_kwargs)
        self._closed_loop = None  # the ClosedLoop of these settings, made by update()
        self._X, self._F = X, F
        self._busy = True
        try:
            for j, s in enumerate(self.sliders.values()):
                lo, hi = float(xl[j]), max(float(xu[j]), float(g[j]))  # a given gain beyond
                # the box widens the slider
                if lo > s.max:  # (the order keeps min <= max at every step)
                    s.max, s.min = hi, lo
                else:
                    s.min, s.max = lo, hi
                s.step = (hi - lo) / 1000.0
                s.value = float(np.clip(g[j], lo, hi))
            options = [("custom", -1)] + [
                (f"solution {i + 1}: f1 = {f[0]:.5g} rad s, f2 = {f[1]:.4g}", i)
                for i, f in enumerate(F)
            ]
            self.solution.value = -1
            self.solution.options = options
            self.solution.value = -1
        finally:
            self._busy = False
        self.figure = None  # another setting: a new figure on the next draw
        if update:
            self.update()
        return self.gains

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
        from ..simulate import ClosedLoop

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
        self._draw(obj)
        for listener in self.on_update:
            listener(self)
        return obj

    def _draw(self, obj):
        """The figure: built on the first draw, then its lines take the new data."""
        from .. import plots
        from ..plots.fronts import _limits

        star = None
        if self.figure is not None and len(self._F):
            star = [ln for ln in self.figure.axes[2].lines if ln.get_label() == "this candidate"]
        if self.figure is None or (len(self._F) and not star and not obj["failed"]):
            self.figure = plots.candidate_view(
                self.result, self.run if len(self._F) else None, title=self.scheme
            )
            self._view.show(self.figure)
            return
        r, fig = self.result, self.figure
        axp, axt = fig.axes[0], fig.axes[1]
        t = 1e3 * np.asarray(r.t)
        for ln in axp.lines:  # (the reference is the setting's: it stays)
            if ln.get_label() == "position":
                ln.set_data(t, np.asarray(r.theta_m))
        axt.lines[0].set_data(t, 1e3 * np.asarray(r.torque_mean))
        # the title candidate_view writes
        state = (
            "FAILED (penalised)"
            if obj["failed"]
            else f"f1 = {obj['iae']:.5g} rad s, f2 = {obj['thd']:.4g}"
        )
        axp.set_title(f"{self.scheme}: {state}", fontsize="medium")
        rescale(axp, axt)
        dynamic = [ln for ln in axp.lines if ln.get_label() == "position"]
        dynamic += [axt.lines[0], axp.title]  # (the legends stay: "reference", "position")
        if len(self._F):
            axf = fig.axes[2]
            star[0].set_visible(not obj["failed"])
            if not obj["failed"]:
                star[0].set_data([obj["iae"]], [obj["thd"]])
                (x0, x1), (y0, y1) = axf.get_xlim(), axf.get_ylim()
                if not (x0 < obj["iae"] < x1 and y0 < obj["thd"] < y1):  # else kept
                    _limits(axf, np.vstack([self._F, [[obj["iae"], obj["thd"]]]]))
            dynamic += star
        self._view.refresh(dynamic)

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
# the speed PI (lecture 4)
# --------------------------------------------------------------------------------------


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
        Where the figure is drawn (it holds :attr:`image`).
    image : ipywidgets.Image
        The figure as a PNG, redrawn in place by :meth:`update`.
    result : Result or None
        The last simulation.
    summary : dict
        The last update's figures (see :meth:`update`).
    timing : dict
        Seconds spent in the last update: ``simulate_s``, ``linear_s``, ``plot_s``,
        ``total_s``.
    figure : matplotlib.figure.Figure or None
        The figure (:func:`bldc_course.plots.speed_loop_runs`), built on the first draw
        (again when the linear prediction appears or goes); an update puts the new run
        into its lines.
    widget : ipywidgets.VBox
        The whole panel.
    """

    def __init__(
        self, scheme="six-step", gains=None, *, presets=None, scenario=None, span=8.0,
        model=None, **evaluate_kwargs,
    ):  # fmt: skip
        from ..design import SpeedLoopModel
        from ..simulate import SCHEMES
        from ..stage1 import SpeedScenario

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
            ).add_class(f"bldc-slider-{name}")
        self.preset = widgets.Dropdown(
            options=[("custom", "")] + [(k, k) for k in self.presets],
            value="",
            description="load",
            layout=widgets.Layout(width="40%"),
        )
        self.status = widgets.HTML()
        self._view = FigureImage()
        self.output = self._view.output
        self.image = self._view.image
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

        from ..stage1 import evaluate_speed_pi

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
        self._draw(f"switching model, kp = {kp:.3g}, ki = {ki:.3g}", linear)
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

    def _draw(self, label, linear):
        """The figure: built anew when the linear curve comes or goes, else new line data."""
        from .. import plots

        fig = self.figure
        lin = None
        if fig is not None:
            lin = [ln for ln in fig.axes[0].lines if ln.get_label() == "linear model"]
        if fig is None or bool(lin) != (linear is not None):
            self.figure = plots.speed_loop_runs(
                self.result,
                [label],
                linear=linear,
                title=f"{self.scheme}: speed loop on the stage-1 scenario",
            )
            self._view.show(self.figure)
            return
        r = self.result
        aw, au, at = fig.axes[0], fig.axes[1], fig.axes[2]
        t = 1e3 * np.asarray(r.t)
        aw.lines[0].set_data(t, np.asarray(r.omega))
        aw.lines[0].set_label(label)
        aw.get_legend().get_texts()[0].set_text(label)
        au.lines[0].set_data(t, np.asarray(r.command if self.scheme == "six-step" else r.iq_ref))
        at.lines[0].set_data(t, 1e3 * np.asarray(r.torque_mean))
        if linear is not None:
            tl, wl = linear["linear model"]
            lin[0].set_data(1e3 * np.asarray(tl, dtype=float), np.asarray(wl, dtype=float))
        rescale(aw, au, at)
        self._view.refresh([aw.lines[0], au.lines[0], at.lines[0], *lin, *legends(aw)])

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
