"""Interactive panels for the lectures (ipywidgets): dial parameters, see the response.

Each panel is a small class that holds its sliders, an ``ipywidgets.Output`` and its last
result, with an ``update()`` method that simulates and redraws. The sliders call it; a
notebook test calls it directly (no front end needed), so every panel runs headless.
``widget`` is the ipywidgets box; a panel displays itself as that box. Sliders use
``continuous_update=False`` (kf_book's habit): a redraw simulates the motor and draws a
figure, which costs more than a frame. Figures come from :mod:`bldc_course.plots`.

A panel builds its figure once and, on a slider move, puts the new data into the figure's
lines and redraws only that figure (laid out on the first draw, then kept), sent to the
page as a PNG in an ``ipywidgets.Image``: a tenth of a second where displaying a new
figure each time (a second layout pass and a tight bounding box) took several.

Physics modules never import this one; it imports ipywidgets and (through plots)
matplotlib.
"""

from __future__ import annotations

import io

import ipywidgets as widgets
import numpy as np
from IPython.display import clear_output, display

__all__: list[str] = []

#: Resolution (dots per inch) of the panels' figures in the page.
DPI = 80


class _FigureImage:
    """A figure shown in an ``ipywidgets.Image`` and redrawn in place.

    :meth:`show` takes a new figure: drawn once with its own (constrained) layout, which
    is then kept. :meth:`refresh` redraws it after the data of some of its artists (the
    *dynamic* ones: a run's lines, a title, a legend) changed: while every axis keeps its
    limits, the rest (axes, ticks, labels, a front: most of the text, which is most of
    the drawing time) is a saved background, restored, and only the dynamic artists are
    drawn on it; when a limit moved, the whole figure is drawn again. Then a fast PNG
    encoding. ``output`` is an ``ipywidgets.Output`` that holds the image (so a panel's
    ``output`` still shows its figure).
    """

    def __init__(self):
        self.image = widgets.Image(format="png", layout=widgets.Layout(max_width="100%"))
        self.image.add_class("bldc-panel-figure")  # (for the browser tests)
        self.output = widgets.Output()
        self.output.outputs = (
            {
                "output_type": "display_data",
                "metadata": {},
                "data": {
                    "text/plain": "figure",
                    "application/vnd.jupyter.widget-view+json": {
                        "version_major": 2,
                        "version_minor": 0,
                        "model_id": self.image.model_id,
                    },
                },
            },
        )
        self.figure = None
        self._background = None
        self._limits = None

    def show(self, fig):
        """Lay out and draw a new figure, then show it."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        fig.set_dpi(DPI)
        fig.patch.set_facecolor("white")  # an RGBA PNG on any page background
        FigureCanvasAgg(fig)  # (sets fig.canvas)
        fig.canvas.draw()  # the layout engine places the axes once ...
        fig.set_layout_engine("none")  # ... and they stay there
        for ax in fig.axes:  # so does a legend placed "best": its search through the
            lg = ax.get_legend()  # data is slower than drawing the figure
            if lg is not None and getattr(lg, "_loc", None) == 0 and hasattr(lg, "set_loc"):
                lg.set_loc(tuple(lg.get_window_extent().transformed(ax.transAxes.inverted()).p0))
        self.figure, self._background = fig, None
        self._send()

    def _axis_limits(self):
        axes = list(self.figure.axes)
        axes += [c for ax in self.figure.axes for c in ax.child_axes]  # (secondary axes)
        return tuple((ax.get_xlim(), ax.get_ylim()) for ax in axes)

    def refresh(self, dynamic):
        """Redraw after the artists ``dynamic`` changed; send the PNG to the page.

        Parameters
        ----------
        dynamic : sequence of matplotlib.artist.Artist
            Every artist whose data, text or visibility changed since the last draw.
        """
        fig, canvas = self.figure, self.figure.canvas
        limits = self._axis_limits()
        if self._background is None or limits != self._limits:
            for a in dynamic:  # the background: the figure without them
                a.set_animated(True)
            try:
                canvas.draw()
            finally:
                for a in dynamic:  # (at rest the figure draws whole, e.g. in savefig)
                    a.set_animated(False)
            self._background, self._limits = canvas.copy_from_bbox(fig.bbox), limits
        else:
            canvas.restore_region(self._background)
        for a in dynamic:
            if a.get_visible():
                fig.draw_artist(a)
        self._send()

    def _send(self):
        from PIL import Image

        buf = io.BytesIO()  # (RGB: the background is opaque)
        rgb = np.ascontiguousarray(np.asarray(self.figure.canvas.buffer_rgba())[..., :3])
        Image.fromarray(rgb).save(buf, format="png", compress_level=1)
        self.image.value = buf.getvalue()


def _rescale(*axes):
    """The y limits of ``axes`` (time series: x stays) refitted to their changed line data,
    on round tick values; the old ones are kept while they hold the new data and it fills
    most of them (so that a small change keeps them, and the redraw can skip the axes)."""
    import matplotlib as mpl

    with mpl.rc_context({"axes.autolimit_mode": "round_numbers"}):
        for ax in axes:
            o0, o1 = ax.get_ylim()
            ax.relim()
            ax.autoscale_view(scalex=False)
            n0, n1 = ax.get_ylim()
            if o0 <= n0 and n1 <= o1 and n1 - n0 >= 0.6 * (o1 - o0):
                ax.set_ylim(o0, o1, auto=None)  # (auto=None: still autoscaled next time)


def _legends(*axes):
    return [lg for lg in (ax.get_legend() for ax in axes) if lg is not None]


# --------------------------------------------------------------------------------------
# the position PID against a Pareto front (lectures 6 and 7)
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
        from .simulate import SCHEMES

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
        self._view = _FigureImage()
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
        from .defaults import default_gains, default_position_bounds
        from .simulate import SCHEMES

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
        self._draw(obj)
        for listener in self.on_update:
            listener(self)
        return obj

    def _draw(self, obj):
        """The figure: built on the first draw, then its lines take the new data."""
        from . import plots
        from .plots.fronts import _limits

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
        _rescale(axp, axt)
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
            ).add_class(f"bldc-slider-{name}")
        self.preset = widgets.Dropdown(
            options=[("custom", "")] + [(k, k) for k in self.presets],
            value="",
            description="load",
            layout=widgets.Layout(width="40%"),
        )
        self.status = widgets.HTML()
        self._view = _FigureImage()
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
        from . import plots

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
        _rescale(aw, au, at)
        self._view.refresh([aw.lines[0], au.lines[0], at.lines[0], *lin, *_legends(aw)])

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
# the tuning dashboard (make app: a Voila page)
# --------------------------------------------------------------------------------------
__all__ += ["TuningDashboard", "MOTORS", "READINGS", "find_front"]

#: The motor variants of the dashboard: label -> ``MotorPars`` field changes (the
#: paper's motor, and the same motor with a sinusoidal back-EMF, as in lecture 7).
MOTORS = {"trapezoidal": {}, "sinusoidal": {"emf_shape": "sinusoidal"}}

#: The torque readings the dashboard offers as f2 (name -> menu label): those of
#: :data:`bldc_course.readings.READINGS`, passed to ClosedLoop as ``objective=``.
READINGS = {
    "band": "f2: band split at 50 Hz (-)",
    "hold": "f2: ripple in the holds, 5 mN m load (N m)",
    "harmonic": "f2: 6th harmonic while cruising (N m)",
}


def find_front(results, evaluator_description):
    """The saved run (``bldc_course.runs.save_run`` folders) tuned on a given setting.

    Parameters
    ----------
    results : str or pathlib.Path
        Folder holding saved runs (the lectures' ``notebooks/results``); missing: none.
    evaluator_description : str
        ``make_evaluator(...).description`` of the setting; a run matches when its
        ``settings["evaluator"]`` is this text (same scheme, motor, speed PI, trajectory).

    Returns
    -------
    tuple
        ``(run, folder)``: the complete run with the most generations (then the lowest
        seed, then the first name), loaded with :func:`~bldc_course.runs.load_run`, or
        ``(None, None)``. A folder that does not load is passed over.
    """
    import json
    import warnings
    from pathlib import Path

    from .runs import load_run

    found = []
    for meta in sorted(Path(results).glob("*/settings.json")):
        try:
            d = json.loads(meta.read_text(encoding="utf-8"))
            s = d["settings"]
            if s.get("evaluator") != evaluator_description or s["n_gen_done"] != s["n_gen"]:
                continue
            found.append((-int(s["n_gen"]), int(d.get("seed", 0)), meta.parent.name, meta.parent))
        except (OSError, ValueError, KeyError, TypeError):
            continue
    for *_, folder in sorted(found):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                return load_run(folder), folder
        except (OSError, ValueError):
            continue
    return None, None


class TuningDashboard:
    """One page to tune the cascade: scheme, motor, the position PID and the speed PI.

    Built from :class:`PositionPIDPanel` (its sliders, front menu, readout and figure of
    position, torque and the candidate on the front) with a scheme and a motor menu, the
    speed PI's two sliders, a text box for each of the five gains, and the rotor speed.
    The front is the saved run (under ``results``) tuned on the chosen scheme, motor and
    torque reading with the lectures' speed PI (:func:`find_front`), else one tuned when
    the setting is first chosen (``tune_missing``; 1-3 s); with another speed PI on the
    sliders the candidate is still drawn on it, and the readout says it is not like for
    like.
    A value typed into a text box is checked: a bad one shows one line in
    :attr:`message` and changes nothing. ``make app`` serves it with Voila.

    Parameters
    ----------
    results : str or pathlib.Path, optional
        Folder of saved runs (default: the lectures' ``notebooks/results`` next to the
        package, which ``make course`` fills).
    scheme : str
        ``"six-step"`` or ``"foc"``.
    motor : str
        A key of :data:`MOTORS`: ``"trapezoidal"`` or ``"sinusoidal"`` (back-EMF).
    reading : str
        A key of :data:`READINGS`: the torque reading reported as f2.
    trajectory : Trajectory, optional
        Default :func:`~bldc_course.simulate.default_trajectory` (the lectures' and the
        saved runs'; another one finds no front).
    tune_missing : bool
        Tune a front (NSGA-II 10 x 30, seed 0, in memory) for a setting without a saved
        one; False: draw the candidate alone.

    Attributes
    ----------
    panel : PositionPIDPanel
        The position PID, its readout (``panel.status``) and its figure.
    scheme, motor : ipywidgets.ToggleButtons
        The menus.
    reading_menu : ipywidgets.Dropdown
        The torque reading f2 stands for (:data:`READINGS`).
    speed_sliders : dict
        ``{"kp", "ki"}`` -> ``ipywidgets.FloatLogSlider`` of the speed PI.
    boxes : dict
        ``{"kp", "ki", "kd", "speed kp", "speed ki"}`` -> ``ipywidgets.Text``.
    message : ipywidgets.HTML
        One line about the last bad entry (empty when none).
    front_info : ipywidgets.HTML
        Which saved front is drawn.
    speed_figure : matplotlib.figure.Figure
        Rotor speed of the last run.
    widget : ipywidgets.VBox
        The page.
    """

    _UNITS = {"kp": "1/s", "ki": "1/s^2", "kd": "-"}

    def __init__(self, results=None, *, scheme="six-step", motor="trapezoidal", reading="band",
                 trajectory=None, tune_missing=True):  # fmt: skip
        from pathlib import Path

        from .checks import check_scheme

        check_scheme(scheme)
        if motor not in MOTORS:
            raise ValueError(f"motor = {motor!r}: allowed are {', '.join(MOTORS)}")
        if reading not in READINGS:
            raise ValueError(f"reading = {reading!r}: allowed are {', '.join(READINGS)}")
        if results is None:
            results = Path(__file__).resolve().parents[1] / "notebooks" / "results"
        self.results = Path(results)
        self.reading = reading
        self.tune_missing = bool(tune_missing)
        self.trajectory = trajectory
        self.front_folder = None
        self._fronts = {}
        self._busy = False
        self.scheme = widgets.ToggleButtons(options=[("six-step", "six-step"), ("FOC", "foc")],
                                            value=scheme, description="scheme")  # fmt: skip
        self.motor = widgets.ToggleButtons(
            options=[(f"{k} EMF", k) for k in MOTORS], value=motor, description="motor"
        )
        self.reading_menu = widgets.Dropdown(
            options=[(label, k) for k, label in READINGS.items()], value=reading,
            description="torque", layout=widgets.Layout(width="26em"),
        ).add_class("bldc-reading")  # fmt: skip
        self.speed_sliders = {
            name: widgets.FloatLogSlider(
                base=10.0,
                description=f"speed {name}",
                readout_format=".4g",
                continuous_update=False,
                style={"description_width": "initial"},
                layout=widgets.Layout(width="48%"),
            ).add_class(f"bldc-slider-speed-{name}")
            for name in ("kp", "ki")
        }
        self.boxes = {
            name: widgets.Text(
                description=name,
                continuous_update=False,
                placeholder="type a value",
                style={"description_width": "initial"},
                layout=widgets.Layout(width="19%"),
            ).add_class(f"bldc-box-{name.replace(' ', '-')}")
            for name in ("kp", "ki", "kd", "speed kp", "speed ki")
        }
        self.message = widgets.HTML().add_class("bldc-message")
        self.front_info = widgets.HTML()
        self._speed_view = _FigureImage()
        self.speed_figure = None
        self.panel = PositionPIDPanel(scheme, **self._reset_speed(scheme, motor))
        self.panel.status.add_class("bldc-readout")
        self.panel.image.add_class("bldc-figure")
        self.panel.on_update.append(self._after_update)
        self._set_front(scheme, motor, gains=None)
        self.scheme.observe(self._on_setting, names="value")
        self.motor.observe(self._on_setting, names="value")
        self.reading_menu.observe(self._on_setting, names="value")
        for s in self.speed_sliders.values():
            s.observe(self._on_speed, names="value")
        for name, box in self.boxes.items():
            box.observe(lambda ch, name=name: self._on_box(name, ch["new"]), names="value")
        p = self.panel
        self.widget = widgets.VBox([
            widgets.HBox([self.scheme, self.motor]), self.reading_menu,
            self.front_info,
            widgets.HTML("<b>position PID</b>"), p.solution, widgets.HBox(list(p.sliders.values())),
            widgets.HTML("<b>speed PI</b>"), widgets.HBox(list(self.speed_sliders.values())),
            widgets.HBox(list(self.boxes.values())),
            self.message, p.status, p.output, self._speed_view.output,
        ])  # fmt: skip

    # --- the setting --------------------------------------------------------------------
    def _motor(self, motor):
        from .params import MotorPars

        return MotorPars(**MOTORS[motor]) if MOTORS[motor] else None

    def _lecture_speed(self, scheme):
        """The speed PI of the lectures (the paper's motor's, for both motors)."""
        from .defaults import default_gains

        return np.array(default_gains(scheme)["speed"], dtype=float)

    def setting(self, scheme, motor, speed_gains=None):
        """The keyword arguments of :class:`~bldc_course.simulate.ClosedLoop` for a setting.

        As the lectures pass them (so that a run saved by them has this evaluator text):
        the motor only when not the paper's, the speed PI only when not the default one.

        Parameters
        ----------
        scheme : str
            ``"six-step"`` or ``"foc"``.
        motor : str
            A key of :data:`MOTORS`.
        speed_gains : array_like, optional
            ``[kp, ki]``; default the lectures'.

        Returns
        -------
        dict
            ``motor``, ``speed_gains``, ``trajectory`` where they are needed.
        """
        kw = {}
        m = self._motor(motor)
        lecture = self._lecture_speed(scheme)
        spd = lecture if speed_gains is None else np.asarray(speed_gains, dtype=float)
        if m is not None:
            kw["motor"] = m
        if m is not None or not np.array_equal(spd, lecture):
            kw["speed_gains"] = [float(v) for v in spd]
        if self.trajectory is not None:
            kw["trajectory"] = self.trajectory
        if self.reading != "band":
            kw["objective"] = self.reading
        return kw

    def _reset_speed(self, scheme, motor):
        """Speed sliders around the lectures' speed PI of ``scheme``; the setting's kwargs."""
        g = self._lecture_speed(scheme)
        self._busy = True
        try:
            for j, s in enumerate(self.speed_sliders.values()):
                c = np.log10(g[j])
                lo, hi = float(c - 1.0), float(c + 1.0)  # a decade either side
                if lo > s.max:
                    s.max, s.min = hi, lo
                else:
                    s.min, s.max = lo, hi
                s.step = 0.01
                s.value = float(g[j])
            unit = ("s/rad", "1/rad") if scheme == "six-step" else ("A s/rad", "A/rad")
            for name, u in zip(("kp", "ki"), unit, strict=True):
                self.speed_sliders[name].description = f"speed {name} ({u})"
        finally:
            self._busy = False
        return self.setting(scheme, motor)

    def _front(self, scheme, motor):
        """The front of a setting: a saved run tuned on it, else (``tune_missing``) one
        tuned now as the lectures tune it (NSGA-II 10 x 30, seed 0; kept in memory)."""
        from .defaults import default_position_bounds
        from .tuning import make_evaluator, tune

        key = (scheme, motor, self.reading)
        if key not in self._fronts:
            kw = self.setting(scheme, motor)
            evaluator = make_evaluator(scheme, **kw)
            found = find_front(self.results, evaluator.description)
            if found[0] is None and self.tune_missing:
                bounds = default_position_bounds(scheme, motor=kw.get("motor"))
                found = (tune(evaluator, bounds, pop_size=10, n_gen=30, seed=0,
                              progress=False), None)  # fmt: skip
            self._fronts[key] = found
        return self._fronts[key]

    def _set_front(self, scheme, motor, gains):
        run, folder = self._front(scheme, motor)
        self.front_folder = folder
        label = f"{scheme}, {motor} EMF"
        if run is None:
            self.front_info.value = (
                f"No saved front for {label} under {self.results} (<code>python -m "
                "bldc_course tune --out DIR</code> saves one); the candidate is drawn alone."
            )
            gains = self.panel.gains if gains is None and self.panel.result else gains
        elif folder is None:
            self.front_info.value = (
                f"Front: tuned now for {label} (NSGA-II, 10 x 30 generations, seed 0, "
                f"{len(run.F)} points, as lecture 6 tunes it; not saved)"
            )
        else:
            self.front_info.value = (
                f"Front: <code>{folder.name}</code> (NSGA-II, {run.settings['pop_size']} x "
                f"{run.settings['n_gen']} generations, seed {run.seed}, {len(run.F)} points)"
            )
        kw = self.setting(scheme, motor, self.speed_gains)
        self.panel.configure(scheme, run, gains=gains, **kw)

    @property
    def speed_gains(self):
        """The speed sliders ``[kp, ki]`` (numpy array)."""
        return np.array([s.value for s in self.speed_sliders.values()], dtype=float)

    # --- callbacks ----------------------------------------------------------------------
    def _say(self, text=""):
        self.message.value = f'<span style="color:#b00">{text}</span>' if text else ""

    def _guard(self, action):
        """Run ``action``; a refused value becomes the one-line message."""
        try:
            action()
        except ValueError as err:  # ParameterError included
            self._say(" ".join(str(err).split()))
            return False
        return True

    def _on_setting(self, change):
        scheme, motor = self.scheme.value, self.motor.value
        self.reading = self.reading_menu.value
        self._say()

        def act():
            self._reset_speed(scheme, motor)
            run, _ = self._front(scheme, motor)
            gains = None if run is None else run.X[0]
            if run is None:
                from .defaults import default_gains

                gains = default_gains(scheme)["position"]
            self._set_front(scheme, motor, gains)

        self._guard(act)

    def _on_speed(self, change):
        if self._busy:
            return
        self._say()
        scheme, motor = self.scheme.value, self.motor.value
        kw = self.setting(scheme, motor, self.speed_gains)
        self._guard(lambda: self.panel.configure(scheme, self.panel.run, **kw))

    def _on_box(self, name, text):
        from .checks import check_real

        text = text.strip()
        if not text or self._busy:
            return
        speed = name.startswith("speed")
        unit = self.speed_sliders[name[6:]].description.split("(")[-1].rstrip(")") if speed \
            else self._UNITS[name]  # fmt: skip

        def act():
            try:
                v = float(text)
            except ValueError:
                v = text  # check_real names it: not a number
            v = check_real(name.replace(" ", "_"), v, 0.0, None, unit, lo_open=speed)
            self._say()
            if speed:
                s = self.speed_sliders[name[6:]]
                s.min, s.max = min(s.min, np.log10(v)), max(s.max, np.log10(v))
            else:
                s = self.panel.sliders[name]
                s.max = max(s.max, v)  # a typed gain beyond the box widens the slider
                s.min = min(s.min, v)
                s.step = (s.max - s.min) / 1000.0
            s.value = v

        self._guard(act)

    def _after_update(self, panel):
        from . import plots

        self._busy = True
        try:
            for name, v in zip(("kp", "ki", "kd"), panel.gains, strict=True):
                self.boxes[name].value = f"{v:.6g}"
            for name, v in zip(("kp", "ki"), self.speed_gains, strict=True):
                self.boxes[f"speed {name}"].value = f"{v:.6g}"
        finally:
            self._busy = False
        run = panel.run
        if run is not None:
            front_spd = self.setting(self.scheme.value, self.motor.value).get("speed_gains")
            mine = self.setting(self.scheme.value, self.motor.value, self.speed_gains)
            if mine.get("speed_gains") != front_spd:
                panel.status.value += (
                    "<br><i>The front was tuned with the lectures' speed PI; with this one the "
                    "comparison is not like for like.</i>"
                )
        r = panel.result
        if self.speed_figure is None:
            self.speed_figure = plots.speed(r, ["speed"])
            self._speed_view.show(self.speed_figure)
        else:
            ax = self.speed_figure.axes[0]
            ax.lines[0].set_data(1e3 * np.asarray(r.t), np.asarray(r.omega))
            _rescale(ax)
            self._speed_view.refresh([ax.lines[0]])

    def _ipython_display_(self):
        display(self.widget)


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
