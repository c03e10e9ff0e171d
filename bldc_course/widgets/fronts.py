"""Panels of the tuning: a small population sorted into fronts (lecture 5), the
robustness of chosen solutions (lecture 8)."""

from __future__ import annotations

import ipywidgets as widgets
import numpy as np
from IPython.display import clear_output, display

__all__ = ["FrontSortPanel", "front_sort_panel", "RobustnessPanel", "robustness_panel"]

# --------------------------------------------------------------------------------------
# lecture 5 (NSGA-II by hand): a small population sorted into fronts
# --------------------------------------------------------------------------------------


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
        from ..checks import check_int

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

        from .. import plots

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
        from ..defaults import default_gains
        from ..params import DrivePars, MotorPars
        from ..simulate import LoopCfg, default_trajectory, simulate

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
        from .. import plots
        from ..simulate import simulate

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
