"""The tuning dashboard (``make app``: a Voila page) built from the position-PID panel."""

from __future__ import annotations

import ipywidgets as widgets
import numpy as np
from IPython.display import display

from ._common import FigureImage, rescale
from .gains import PositionPIDPanel

__all__ = ["TuningDashboard", "MOTORS", "READINGS", "find_front"]

# --------------------------------------------------------------------------------------
# the tuning dashboard (make app: a Voila page)
# --------------------------------------------------------------------------------------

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

    from ..runs import load_run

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

        from ..checks import check_scheme

        check_scheme(scheme)
        if motor not in MOTORS:
            raise ValueError(f"motor = {motor!r}: allowed are {', '.join(MOTORS)}")
        if reading not in READINGS:
            raise ValueError(f"reading = {reading!r}: allowed are {', '.join(READINGS)}")
        if results is None:
            results = Path(__file__).resolve().parents[2] / "notebooks" / "results"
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
        self._speed_view = FigureImage()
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
        from ..params import MotorPars

        return MotorPars(**MOTORS[motor]) if MOTORS[motor] else None

    def _lecture_speed(self, scheme):
        """The speed PI of the lectures (the paper's motor's, for both motors)."""
        from ..defaults import default_gains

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
        from ..defaults import default_position_bounds
        from ..tuning import make_evaluator, tune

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
                from ..defaults import default_gains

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
        from ..checks import check_real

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
        from .. import plots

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
            rescale(ax)
            self._speed_view.refresh([ax.lines[0]])

    def _ipython_display_(self):
        display(self.widget)
