r"""Stage 1 of the paper's tuning: the speed PI, judged and refined on the switching model.

The paper tunes the cascade in two stages: first the speed PI with the position loop
open, then the position PID by NSGA-II.  :func:`bldc_course.design.design_speed_pi`
designs the speed PI on the linear, sampled loop (a phase-margin target with ZOH and the
one-sample computation delay).  This module checks that design on the nonlinear
switching simulation (:func:`bldc_course.simulate.simulate_speed`) and refines it there
with a single-objective optimiser.

Scenario (:class:`SpeedScenario`)
---------------------------------
A sequence of speed-reference steps, first without load (where six-step conducts
discontinuously, lecture 1), then a load-torque step, then steps under load.
Defaults: 0 -> 40 rad/s at 2 ms and 40 -> 80 rad/s at 14 ms without load, 20 mN m of
load from 26 ms on, 80 -> 30 rad/s at 36 ms (braking) and 30 -> 60 rad/s at 48 ms,
60 ms in all.  The steps see different nonlinearities: the duty or current limit,
discontinuous conduction at no load, the reverse commutation table when braking.

Objective (:func:`speed_objective`), in seconds::

    J = IAE / sum_k |dw_k|  +  w_os * sum_k max(0, os_k - os_free)  [+ margin penalty]

* ``IAE = integral |omega_ref - omega| dt`` over the whole scenario (rad), divided by
  the sum of the reference step sizes (rad/s): an "equivalent delay" per unit of step,
  which also counts the speed dip after the load step.
* ``os_k``: overshoot of reference step k, the largest excursion beyond the new
  reference in the direction of the step, over the step size (-), up to the next event.
  ``os_free = 5 %`` is free, each unit beyond costs ``w_os = 1 ms`` (10 % too much costs
  0.1 ms).
* Robustness floor (:func:`refine_speed_pi`): tuning on one model overfits that model,
  and the position loop of stage 2 sees every overshoot of the speed loop, so the
  linear loop of the candidate must keep ``PM >= 45 deg`` and ``GM >= 6 dB``; each
  10 deg or 6 dB short costs ``margin_weight = 10 ms``.
* A run that diverges costs :data:`FAILED_OBJECTIVE` (1 s), finite and dominated.

Margins are computed for whole arrays of gains at once by :class:`SpeedLoopModel` from
the loop's frequency response on a fine grid (checked against
``control.stability_margins`` in the tests), so maps over ``(kp, ki)`` are cheap.

The shipped gains
-----------------
``bldc_course/defaults.json`` ships the refined gains (:mod:`bldc_course.defaults` reads
and writes it).  Running the course never writes it: lecture 4 refines the gains and
compares them with the shipped ones.  The file changes only by the explicit command
``python -m bldc_course design --write``, which refines both schemes with the settings of
:data:`DESIGN_REFINEMENT` (:func:`refine_speed_defaults`) and stores gains that differ
from the shipped ones by more than :data:`bldc_course.defaults.DEFAULTS_RTOL`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

from .design import SpeedLoopModel
from .params import DrivePars, MotorPars

__all__ = [
    "FAILED_OBJECTIVE",
    "SpeedScenario",
    "speed_metrics",
    "speed_objective",
    "evaluate_speed_pi",
    "Refinement",
    "refine_speed_pi",
    "DESIGN_REFINEMENT",
    "refine_speed_defaults",
]

#: Objective (s) of a run that diverged or produced NaN: finite, and worse than any run.
FAILED_OBJECTIVE = 1.0


# ======================================================================================
# Scenario and metrics
# ======================================================================================
@dataclass(frozen=True)
class SpeedScenario:
    """Speed-reference steps and a load-torque step: what a speed PI is judged on.

    Parameters
    ----------
    steps : tuple of (float, float)
        ``(t_k, omega_k)``: from time ``t_k`` (s) on the reference is ``omega_k``
        (rad/s); before the first step it is 0.  Times strictly increasing.
    load_time : float
        Time of the load-torque step (s), >= 0 and not at a step time.
    load_torque : float
        Load torque from ``load_time`` on (N m); 0 disables the load step.
    duration : float
        Simulated time (s), after the last step and ``load_time``.
    """

    steps: tuple = ((0.002, 40.0), (0.014, 80.0), (0.036, 30.0), (0.048, 60.0))
    load_time: float = 0.026
    load_torque: float = 0.02
    duration: float = 0.06

    def __post_init__(self):
        steps = tuple((float(t), float(w)) for t, w in self.steps)
        if not steps:
            raise ValueError("steps = (): give at least one (time s, speed rad/s) step")
        times = [t for t, _ in steps]
        if times[0] < 0 or any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError(f"steps = {self.steps!r}: times must be >= 0 s and increasing")
        if not all(math.isfinite(v) for s in steps for v in s):
            raise ValueError(f"steps = {self.steps!r}: must be finite numbers")
        prev = 0.0
        for t, w in steps:
            if w == prev:
                raise ValueError(f"steps: the step at {t} s does not change the reference")
            prev = w
        if not (math.isfinite(self.load_time) and self.load_time >= 0.0):
            raise ValueError(f"load_time = {self.load_time!r}: must be a time >= 0 (s)")
        if self.load_time in times:
            raise ValueError(f"load_time = {self.load_time!r}: must differ from the step times")
        if not math.isfinite(self.load_torque):
            raise ValueError(f"load_torque = {self.load_torque!r}: must be finite (N m)")
        if not (math.isfinite(self.duration) and self.duration > max(self.load_time, times[-1])):
            raise ValueError(
                f"duration = {self.duration!r}: must end after the last step and the load step (s)"
            )
        object.__setattr__(self, "steps", steps)

    def reference(self, t):
        """Speed reference at given times.

        Parameters
        ----------
        t : array_like
            Times (s).

        Returns
        -------
        numpy.ndarray
            Reference (rad/s).
        """
        t = np.asarray(t, dtype=float)
        r = np.zeros_like(t)
        for tk, wk in self.steps:
            r = np.where(t >= tk, wk, r)
        return r

    def load(self, t):
        """Load torque at given times.

        Parameters
        ----------
        t : array_like
            Times (s).

        Returns
        -------
        numpy.ndarray
            Load torque (N m).
        """
        t = np.asarray(t, dtype=float)
        return np.where(t >= self.load_time, self.load_torque, 0.0)

    @property
    def step_sizes(self) -> np.ndarray:
        """Reference change of each step (rad/s), signed."""
        w = np.array([0.0] + [w for _, w in self.steps])
        return np.diff(w)

    @property
    def window_ends(self) -> np.ndarray:
        """End of each step's window (s): the next step, the load step, or the end."""
        times = [t for t, _ in self.steps] + [self.duration]
        out = []
        for k, (tk, _w) in enumerate(self.steps):
            end = times[k + 1]
            if self.load_torque != 0.0 and tk < self.load_time < end:
                end = self.load_time
            out.append(end)
        return np.array(out)


def speed_metrics(
    result, scenario: SpeedScenario, band: float = 0.05, band_min: float = 4.0
) -> dict:
    """Figures of merit of speed-loop runs on a scenario, one entry per candidate.

    Parameters
    ----------
    result : Result
        Of :func:`~bldc_course.simulate.simulate_speed` on ``scenario`` (one candidate or
        a batch), sampled uniformly.
    scenario : SpeedScenario
        The scenario that was simulated.
    band : float
        Settling band as a fraction of each step's size (-), default 5 %.
    band_min : float
        Smallest settling band (rad/s), default 4 rad/s: six-step's commutation ripple
        of the speed reaches 7 rad/s peak to peak at 80 rad/s, a band inside it is
        never entered for good.

    Returns
    -------
    dict
        ``iae`` (rad): integral of ``|omega_ref - omega|`` (trapezoidal rule);
        ``iae_norm`` (s): ``iae`` over the sum of step sizes; ``overshoot`` (-, shape
        ``(n, n_steps)``): beyond the new reference, in the step's direction, over the
        step size; ``settling_time`` (s, ``(n, n_steps)``): from the step until the speed
        stays within ``max(band |dw_k|, band_min)`` of the new reference up to the next
        event, ``inf`` if it never does; ``load_dip`` (rad/s): largest
        ``omega_ref - omega`` after the load step (signed for a positive speed);
        ``failed`` (bool).  A single run gives scalars and ``(n_steps,)`` arrays.
    """
    t = np.asarray(result.t, dtype=float)
    w = np.atleast_2d(np.asarray(result.omega, dtype=float))
    r = np.atleast_2d(np.asarray(result.omega_ref, dtype=float))
    failed = np.atleast_1d(np.asarray(result.stats["failed"], dtype=bool)) | ~np.all(
        np.isfinite(w), axis=1
    )
    err = np.abs(r - w)
    iae = np.trapezoid(err, t, axis=1)
    sizes = scenario.step_sizes
    iae_norm = iae / np.sum(np.abs(sizes))
    ends = scenario.window_ends
    n, ns = w.shape[0], len(sizes)
    os_ = np.zeros((n, ns))
    ts = np.full((n, ns), np.inf)
    for k, ((tk, wk), dk, te) in enumerate(zip(scenario.steps, sizes, ends, strict=True)):
        m = (t >= tk) & (t < te)
        if not np.any(m):
            continue
        exc = (w[:, m] - wk) * np.sign(dk) / abs(dk)
        os_[:, k] = np.maximum(0.0, np.max(exc, axis=1))
        outside = np.abs(w[:, m] - wk) > max(band * abs(dk), band_min)
        tm = t[m]
        for j in range(n):
            idx = np.nonzero(outside[j])[0]
            if idx.size == 0:
                ts[j, k] = 0.0
            elif idx[-1] < tm.size - 1:
                ts[j, k] = tm[idx[-1] + 1] - tk
    later = [tk for tk, _ in scenario.steps if tk > scenario.load_time]
    m = (t >= scenario.load_time) & (t < (later[0] if later else np.inf))
    dip = np.max(r[:, m] - w[:, m], axis=1) if np.any(m) else np.zeros(n)
    out = {
        "iae": iae,
        "iae_norm": iae_norm,
        "overshoot": os_,
        "settling_time": ts,
        "load_dip": dip,
        "failed": failed,
    }
    if np.asarray(result.omega).ndim == 1:
        out = {k: v[0] for k, v in out.items()}
    return out


def speed_objective(metrics: dict, overshoot_free: float = 0.05, overshoot_weight: float = 1e-3):
    """The speed-loop objective ``J`` (s) of the module docstring, without margin penalty.

    Parameters
    ----------
    metrics : dict
        From :func:`speed_metrics`.
    overshoot_free : float
        Overshoot that costs nothing (-), default 0.05.
    overshoot_weight : float
        Cost per unit of overshoot beyond ``overshoot_free`` (s), default 1 ms.

    Returns
    -------
    numpy.ndarray or float
        ``iae_norm + overshoot_weight * sum_k max(0, os_k - overshoot_free)`` (s);
        :data:`FAILED_OBJECTIVE` for failed or non-finite runs.
    """
    os_ = np.asarray(metrics["overshoot"], dtype=float)
    pen = np.sum(np.maximum(0.0, os_ - overshoot_free), axis=-1)
    J = np.asarray(metrics["iae_norm"], dtype=float) + overshoot_weight * pen
    bad = np.asarray(metrics["failed"], dtype=bool) | ~np.isfinite(J)
    J = np.where(bad, FAILED_OBJECTIVE, J)
    return float(J) if J.ndim == 0 else J


# ======================================================================================
# The linear loop for any gains
# ======================================================================================
# ======================================================================================
# Evaluation and refinement on the nonlinear simulation
# ======================================================================================
def evaluate_speed_pi(
    scheme: str,
    gains,
    scenario: SpeedScenario | None = None,
    *,
    motor: MotorPars | None = None,
    drive: DrivePars | None = None,
    inverter: str = "switching",
    overshoot_free: float = 0.05,
    overshoot_weight: float = 1e-3,
    dt_out: float = 5e-5,
):
    """Simulate speed-PI gains on a scenario and score them (one kernel call).

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    gains : array_like
        ``[kp, ki]`` or an ``(n, 2)`` batch (six-step: duty s/rad, duty/rad; FOC:
        A s/rad, A/rad).
    scenario : SpeedScenario, optional
        Default :class:`SpeedScenario` ().
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`).
    drive : DrivePars, optional
        Drive (default :class:`~bldc_course.params.DrivePars`).
    inverter : str
        ``"switching"`` (default) or ``"average"``.
    overshoot_free : float
        See :func:`speed_objective` (-).
    overshoot_weight : float
        See :func:`speed_objective` (s).
    dt_out : float
        Output sample interval (s); default one PWM period at 20 kHz, so that the
        result's ``torque_mean`` holds PWM-period means.

    Returns
    -------
    tuple
        ``(J, metrics, result)``: objective (s, without margin penalty), the
        :func:`speed_metrics` and the :class:`~bldc_course.simulate.Result`.
    """
    from .simulate import simulate_speed

    scenario = SpeedScenario() if scenario is None else scenario
    res = simulate_speed(
        scheme,
        gains,
        speed_ref=scenario.reference,
        load_torque=scenario.load,
        duration=scenario.duration,
        motor=motor,
        drive=drive,
        inverter=inverter,
        dt_out=dt_out,
    )
    met = speed_metrics(res, scenario)
    return speed_objective(met, overshoot_free, overshoot_weight), met, res


@dataclass
class Refinement:
    """Outcome of :func:`refine_speed_pi`.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    start : numpy.ndarray
        Starting gains ``[kp, ki]`` (the linear design unless given).
    gains : numpy.ndarray
        Refined gains ``[kp, ki]`` (six-step: duty s/rad, duty/rad; FOC: A s/rad, A/rad).
    J_start : float
        Objective of the start, margin penalty included (s).
    J : float
        Objective of the refined gains, margin penalty included (s); ``<= J_start``.
    margins_start : dict
        Exact linear-loop margins of the start (see :meth:`SpeedLoopModel.exact_margins`).
    margins : dict
        Exact linear-loop margins of the refined gains.
    history : numpy.ndarray
        Every evaluation ``[kp, ki, J]`` in order, ``(n_evaluations, 3)``: the start,
        the grid, then the Nelder-Mead candidates.
    n_grid : int
        Number of evaluations before Nelder-Mead started (start and grid) (-).
    grid : dict
        The coarse grid: ``factors`` (-, applied to the start), ``J`` (s, ``[ki, kp]``
        indexed), ``pm`` (deg), ``gm`` (dB).
    settings : dict
        Scenario and objective settings used.
    message : str
        The optimiser's message.
    """

    scheme: str
    start: np.ndarray
    gains: np.ndarray
    J_start: float
    J: float
    margins_start: dict
    margins: dict
    history: np.ndarray
    n_grid: int
    grid: dict
    settings: dict = field(default_factory=dict)
    message: str = ""

    @property
    def n_evaluations(self) -> int:
        """Number of simulated candidates (-)."""
        return int(self.history.shape[0])

    @property
    def path(self) -> np.ndarray:
        """Gains ``[kp, ki]`` Nelder-Mead tried, in order, ``(k, 2)``."""
        return self.history[self.n_grid :, :2]

    @property
    def improvement(self) -> float:
        """Relative decrease of the objective, ``1 - J/J_start`` (-)."""
        return 1.0 - self.J / self.J_start


def refine_speed_pi(
    scheme: str = "six-step",
    start=None,
    scenario: SpeedScenario | None = None,
    *,
    motor: MotorPars | None = None,
    drive: DrivePars | None = None,
    grid_points: int = 7,
    grid_span: float = 4.0,
    maxiter: int = 80,
    overshoot_free: float = 0.05,
    overshoot_weight: float = 1e-3,
    min_phase_margin_deg: float = 45.0,
    min_gain_margin_db: float = 6.0,
    margin_weight: float = 1e-2,
    inverter: str = "switching",
    model: SpeedLoopModel | None = None,
) -> Refinement:
    r"""Refine a speed PI on the nonlinear simulation: a coarse grid, then Nelder-Mead.

    Search space: ``x = ln(g/g_start)`` for ``g = [kp, ki]``, so both gains move by
    factors.  (1) A ``grid_points x grid_points`` grid of factors from ``1/grid_span``
    to ``grid_span`` (log-spaced; with an odd count the start is its centre) is
    simulated in one batched kernel call.  (2) ``scipy.optimize.minimize`` with
    Nelder-Mead starts from the best grid point (initial simplex steps of 25 %) and
    runs at most ``maxiter`` iterations.  Every candidate is scored by
    :func:`speed_objective` plus the margin penalty::

        margin_weight * (max(0, PM_min - PM)/10 deg + max(0, GM_min - GM)/6 dB)

    on its linear loop (:meth:`SpeedLoopModel.margins`).  The best candidate seen is
    returned; the start is always evaluated, so ``J <= J_start``.  The simulation is
    deterministic, hence so is the result.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    start : array_like, optional
        Starting gains ``[kp, ki]``; default the linear design
        (:func:`bldc_course.design.design_speed_pi`, 60 deg).
    scenario : SpeedScenario, optional
        Default :class:`SpeedScenario` ().
    motor : MotorPars, optional
        Motor (default :class:`~bldc_course.params.MotorPars`).
    drive : DrivePars, optional
        Drive (default :class:`~bldc_course.params.DrivePars`).
    grid_points : int
        Grid points per gain (-), >= 1 (1: no grid, Nelder-Mead from the start).
    grid_span : float
        Largest grid factor (-), > 1.
    maxiter : int
        Nelder-Mead iterations (-), >= 0 (0: grid only).
    overshoot_free : float
        Free overshoot (-), see :func:`speed_objective`.
    overshoot_weight : float
        Cost per unit of excess overshoot (s).
    min_phase_margin_deg : float
        Phase-margin floor of the linear loop (deg).
    min_gain_margin_db : float
        Gain-margin floor of the linear loop (dB).
    margin_weight : float
        Cost of a margin deficit of 10 deg or 6 dB (s).
    inverter : str
        ``"switching"`` (default) or ``"average"``.
    model : SpeedLoopModel, optional
        The linear loop (built for ``scheme`` if not given).

    Returns
    -------
    Refinement
        Start and refined gains, objectives, margins and the evaluation history.
    """
    motor = MotorPars() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    scenario = SpeedScenario() if scenario is None else scenario
    if model is None:
        model = SpeedLoopModel(scheme, motor, drive)
    if model.scheme != scheme:
        raise ValueError(f"model is for {model.scheme!r}, scheme = {scheme!r}")
    if isinstance(grid_points, bool) or int(grid_points) != grid_points or grid_points < 1:
        raise ValueError(f"grid_points = {grid_points!r}: allowed is a whole number >= 1")
    if not (math.isfinite(grid_span) and grid_span > 1.0):
        raise ValueError(f"grid_span = {grid_span!r}: allowed is grid_span > 1 (-)")
    if isinstance(maxiter, bool) or int(maxiter) != maxiter or maxiter < 0:
        raise ValueError(f"maxiter = {maxiter!r}: allowed is a whole number >= 0")
    g0 = np.array([model.design.kp, model.design.ki] if start is None else start, dtype=float)
    if g0.shape != (2,) or not np.all(np.isfinite(g0)) or np.any(g0 <= 0):
        raise ValueError(f"start = {start!r}: give [kp, ki], both > 0")

    history: list = []
    cache: dict = {}

    def penalty(kp, ki):
        pm, gm = model.margins(kp, ki)
        return margin_weight * (
            np.maximum(0.0, min_phase_margin_deg - pm) / 10.0
            + np.maximum(0.0, min_gain_margin_db - gm) / 6.0
        )

    def score(G):
        G = np.atleast_2d(G)
        keys = [tuple(np.round(np.log(g / g0), 12)) for g in G]
        todo = [i for i, k in enumerate(keys) if k not in cache]
        if todo:
            Gt = G[todo]
            J, _m, _r = evaluate_speed_pi(
                scheme,
                Gt,
                scenario,
                motor=motor,
                drive=drive,
                inverter=inverter,
                overshoot_free=overshoot_free,
                overshoot_weight=overshoot_weight,
            )
            J = np.atleast_1d(J) + penalty(Gt[:, 0], Gt[:, 1])
            for i, Ji in zip(todo, J, strict=True):
                cache[keys[i]] = float(Ji)
                history.append([G[i, 0], G[i, 1], float(Ji)])
        return np.array([cache[k] for k in keys])

    J_start = float(score(g0)[0])
    n = int(grid_points)
    factors = np.exp(np.linspace(-math.log(grid_span), math.log(grid_span), n)) if n > 1 else (
        np.ones(1)
    )  # fmt: skip
    FK, FI = np.meshgrid(factors, factors)  # [ki, kp] indexed
    Gg = np.column_stack([g0[0] * FK.ravel(), g0[1] * FI.ravel()])
    Jg = score(Gg).reshape(FK.shape)
    pm_g, gm_g = model.margins(Gg[:, 0], Gg[:, 1])
    best = Gg[int(np.argmin(Jg.ravel()))]
    n_before = len(history)
    message = "grid only"
    if maxiter > 0:
        x0 = np.log(best / g0)
        step = math.log(1.25)
        simplex = np.array([x0, x0 + [step, 0.0], x0 + [0.0, step]])
        res = scipy.optimize.minimize(
            lambda x: float(score(g0 * np.exp(x))[0]),
            x0,
            method="Nelder-Mead",
            options={
                "maxiter": int(maxiter),
                "initial_simplex": simplex,
                "xatol": 5e-3,
                "fatol": 1e-7,
            },
        )
        message = str(res.message)
    H = np.array(history)
    k = int(np.argmin(H[:, 2]))
    gains = H[k, :2].copy()
    return Refinement(
        scheme=scheme,
        start=g0,
        gains=gains,
        J_start=J_start,
        J=float(H[k, 2]),
        margins_start=model.exact_margins(*g0),
        margins=model.exact_margins(*gains),
        history=H,
        n_grid=n_before,
        grid={
            "factors": factors,
            "J": Jg,
            "pm": pm_g.reshape(FK.shape),
            "gm": gm_g.reshape(FK.shape),
        },  # fmt: skip
        settings={
            "scenario": scenario,
            "inverter": inverter,
            "overshoot_free": overshoot_free,
            "overshoot_weight": overshoot_weight,
            "min_phase_margin_deg": min_phase_margin_deg,
            "min_gain_margin_db": min_gain_margin_db,
            "margin_weight": margin_weight,
            "grid_points": n,
            "grid_span": grid_span,
            "maxiter": int(maxiter),
        },
        message=message,
    )


# ======================================================================================
# The package defaults file
# ======================================================================================
#: Settings of :func:`refine_speed_pi` whose gains ``defaults.json`` ships (lecture 4's full
#: run and ``python -m bldc_course design``): a 7 x 7 grid, then at most 80 Nelder-Mead
#: iterations, on the default :class:`SpeedScenario` and margin floor.
DESIGN_REFINEMENT = {"grid_points": 7, "maxiter": 80}


def refine_speed_defaults(schemes=("six-step", "foc"), *, progress=None) -> dict:
    """Refine the speed PIs the package ships, as lecture 4's full run does.

    :func:`refine_speed_pi` from the linear design with :data:`DESIGN_REFINEMENT`, on the
    default motor, drive and :class:`SpeedScenario` (a few seconds per scheme; the first
    call in a fresh checkout also compiles the kernel, a minute or two).

    Parameters
    ----------
    schemes : sequence of str
        ``"six-step"`` and/or ``"foc"``.
    progress : callable, optional
        Called with a line of text (str) before and after each scheme.

    Returns
    -------
    dict
        ``scheme -> Refinement``.
    """
    out = {}
    for scheme in schemes:
        if progress is not None:
            n = DESIGN_REFINEMENT["grid_points"]
            progress(
                f"{scheme}: refining the speed PI on the switching simulation ({n} x {n} grid, "
                f"then at most {DESIGN_REFINEMENT['maxiter']} Nelder-Mead iterations) ..."
            )
        t0 = time.perf_counter()
        out[scheme] = refine_speed_pi(scheme, **DESIGN_REFINEMENT)
        if progress is not None:
            r = out[scheme]
            progress(
                f"{scheme}: {r.n_evaluations} simulations in {time.perf_counter() - t0:.1f} s"
                f" ({r.message})"
            )
    return out
