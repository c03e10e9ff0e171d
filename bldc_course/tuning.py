"""Stage 2 of the paper: NSGA-II (pymoo) on the position PID ``[kp, ki, kd]``.

The tuning knows nothing about the motor. It drives an *evaluator*, one batched call per
generation::

    f1, f2, failed = evaluate(X)      # X: (n, 3) rows [kp (1/s), ki (1/s^2), kd (-)]

``f1`` (n,) is the IAE of the position (rad s), ``f2`` (n,) the torque distortion (-),
``failed`` (n,) bool flags a diverged or aborted run. :func:`make_evaluator` builds one from
:func:`bldc_course.simulate.simulate`; the tests use cheap synthetic ones.

The paper's seven steps (section III) and where they happen in pymoo's ``NSGA2``:

1. ``P_0``: ``pop_size`` random gain sets in the box (``FloatRandomSampling``).
2. Offspring ``Q_t`` by binary tournament (dominance, then crowding distance), SBX
   crossover and polynomial mutation; duplicates of evaluated candidates are discarded.
3. ``f1``, ``f2`` for every new candidate: :class:`PositionPIDProblem` (one evaluator
   call for the whole offspring population).
4. Non-dominated sorting of ``P_t + Q_t`` (:func:`non_dominated_fronts` is a readable
   version of it; pymoo's is ``NonDominatedSorting``).
5. Crowding distance (:func:`crowding_distance`; pymoo's ``calc_crowding_distance``).
6. Survival by rank, then crowding distance, truncated to ``pop_size`` (``RankAndCrowding``).
7. After ``n_gen`` generations the first front of the population is the result.

A failed candidate never reaches the front: :func:`~bldc_course.objectives.safe_objectives`
gives it finite penalty objectives, and the problem's constraint ``G = +1`` (``-1`` for a
sound candidate) makes pymoo rank it after every feasible one. A NaN objective instead
would silently take over the non-dominated sorting and the crowding distance of a whole
population.

:func:`tune` returns a :class:`TuningRun`: the final front, the whole history (population,
its own front, the archive of every non-dominated feasible candidate found so far, their
hypervolumes against one fixed reference point, evaluations), settings, seed and package
versions; :func:`select_solutions` picks the two boundary solutions and a knee, as the
paper does for its Figs. 8-11. :mod:`bldc_course.pareto` holds the sorting, crowding and
hypervolume; :mod:`bldc_course.runs` stores a run as CSV + JSON and loads it back.

This module imports neither matplotlib nor ipywidgets.
"""

from __future__ import annotations

import math
import platform
import warnings
from dataclasses import dataclass, field
from datetime import datetime, timezone

import numpy as np

from .checks import check_int, check_real
from .objectives import safe_objectives
from .params import ParameterError
from .pareto import (
    check_ref_point,
    derive_ref,
    hypervolume,
    population_front,
    update_archive,
)

try:  # pymoo is needed to run NSGA-II, not to load or inspect a saved run
    from pymoo.core.problem import Problem as _PymooProblem
except ImportError:  # pragma: no cover - exercised only without pymoo
    _PymooProblem = object

__all__ = [
    "VARIABLES",
    "VARIABLE_UNITS",
    "OBJECTIVES",
    "OBJECTIVE_UNITS",
    "PositionPIDProblem",
    "Generation",
    "TuningRun",
    "make_evaluator",
    "tune",
    "check_bounds",
    "check_population_memory",
    "MIN_POP",
    "utc_now",
]

#: Decision variables, in the order of the columns of ``X``.
VARIABLES = ("kp", "ki", "kd")
#: Their units: kp (1/s), ki (1/s^2), kd (-).
VARIABLE_UNITS = ("1/s", "1/s^2", "-")
#: Objectives, in the order of the columns of ``F``: f1 = IAE, f2 = torque distortion.
OBJECTIVES = ("iae", "thd")
#: Their units: IAE (rad s), torque distortion (-).
OBJECTIVE_UNITS = ("rad s", "-")

#: pymoo 0.6.2 defaults of NSGA2's operators, kept as the defaults of :func:`tune`.
_SBX_ETA, _SBX_PROB, _SBX_PROB_VAR = 15.0, 0.9, 0.5
_PM_ETA, _PM_PROB = 20.0, 0.9

#: Smallest population: a tournament needs two parents, and the crowding distance can rank
#: an interior point only in a front of >= 3 points (the boundaries are infinite).
MIN_POP = 4


# ======================================================================================
# Argument checks
# ======================================================================================
def check_bounds(bounds):
    """Return ``(xl, xu)`` float arrays of shape (3,) from ``bounds``, a PositionBounds or a
    pair."""
    if hasattr(bounds, "as_arrays"):
        pair = bounds.as_arrays()
    else:
        pair = bounds
    try:
        xl, xu = pair
        xl = np.array(xl, dtype=float)
        xu = np.array(xu, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(
            f"bounds = {bounds!r}: must be a PositionBounds (with .as_arrays()) or a pair "
            "(xl, xu) of 3 numbers each, in the order [kp (1/s), ki (1/s^2), kd (-)]"
        ) from err
    for name, a in (("xl", xl), ("xu", xu)):
        if a.shape != (3,):
            raise ValueError(
                f"bounds: {name} has shape {a.shape}: must hold 3 numbers [kp, ki, kd]"
            )
        if not np.all(np.isfinite(a)):
            raise ValueError(f"bounds: {name} = {a.tolist()} contains NaN or inf: must be finite")
    bad = np.flatnonzero(~(xl < xu))
    if bad.size:
        j = int(bad[0])
        raise ValueError(
            f"bounds: {VARIABLES[j]} has lower {float(xl[j])!r} >= upper {float(xu[j])!r} "
            f"({VARIABLE_UNITS[j]}): each lower bound must be below its upper bound"
        )
    return xl, xu


def _check_evaluator_output(res, n):
    """Unpack and check ``(f1, f2, failed)`` returned by an evaluator for ``n`` rows."""
    try:
        f1, f2, failed = res
    except (TypeError, ValueError) as err:
        raise ValueError(
            f"the evaluator returned {type(res).__name__}: must return a tuple "
            "(f1, f2, failed) of three arrays of shape (n,)"
        ) from err
    out = []
    for name, a in (("f1", f1), ("f2", f2), ("failed", failed)):
        a = np.asarray(a)
        if a.shape != (n,):
            raise ValueError(
                f"the evaluator returned {name} of shape {a.shape} for {n} candidates: "
                f"must have shape ({n},)"
            )
        out.append(a)
    f1, f2, failed = out
    if failed.dtype != bool:
        if not np.all(np.isin(failed, (0, 1))):
            raise ValueError(
                "the evaluator returned failed with values other than True/False: "
                "must be a bool array (True = the simulation of that candidate failed)"
            )
        failed = failed.astype(bool)
    with np.errstate(invalid="ignore"):
        return f1.astype(float), f2.astype(float), failed


# ======================================================================================
# The pymoo problem
# ======================================================================================
class PositionPIDProblem(_PymooProblem):
    """pymoo ``Problem`` for the position PID: 3 gains, 2 objectives, 1 constraint.

    ``_evaluate`` calls the evaluator ONCE with the whole population ``X`` (n, 3), passes
    the objectives through :func:`~bldc_course.objectives.safe_objectives` (finite,
    penalties for failed candidates, never NaN or inf) and sets::

        out["F"] = [f1, f2]                      (rad s, -)
        out["G"] = +1 if failed else -1          (pymoo: feasible where G <= 0)

    so a failed candidate is infeasible and ranked after every feasible one. Every
    evaluation is logged (``log``) and counted (``n_eval``, ``n_calls``).

    Parameters
    ----------
    evaluator : callable
        ``evaluator(X) -> (f1, f2, failed)``, X of shape (n, 3) with rows
        [kp (1/s), ki (1/s^2), kd (-)]; f1 (rad s), f2 (-), failed (bool), each (n,).
    bounds : PositionBounds or tuple
        Search box: an object with ``.as_arrays() -> (xl, xu)``
        (:func:`bldc_course.position_design.position_pid_bounds`) or a pair ``(xl, xu)``, each 3
        values in the order [kp (1/s), ki (1/s^2), kd (-)], ``xl < xu``.

    Attributes
    ----------
    n_eval : int
        Candidates evaluated so far.
    n_calls : int
        Evaluator calls so far (one per generation).
    log : list of tuple
        ``(X, F, failed)`` of every call, in order.
    """

    def __init__(self, evaluator, bounds):
        if not callable(evaluator):
            raise TypeError(
                f"evaluator = {evaluator!r}: must be callable, X (n, 3) -> (f1, f2, failed)"
            )
        xl, xu = check_bounds(bounds)
        super().__init__(n_var=3, n_obj=2, n_ieq_constr=1, xl=xl, xu=xu)
        self.evaluator = evaluator
        self.n_eval = 0
        self.n_calls = 0
        self.log = []

    def _evaluate(self, X, out, *args, **kwargs):
        X = np.array(X, dtype=float)  # a copy: the evaluator may not alter the population
        n = len(X)
        f1, f2, failed = _check_evaluator_output(self.evaluator(X.copy()), n)
        f1, f2, failed = safe_objectives(f1, f2, ok=~failed)
        F = np.column_stack([f1, f2])
        out["F"] = F
        out["G"] = np.where(failed, 1.0, -1.0)[:, None]
        self.n_eval += n
        self.n_calls += 1
        self.log.append((X, F, np.array(failed, dtype=bool)))


# ======================================================================================
# Results
# ======================================================================================
@dataclass
class Generation:
    """State after one generation of NSGA-II (generation 1 = the initial population).

    Parameters
    ----------
    generation : int
        Generation number, 1-based (pymoo's ``n_gen``).
    n_eval : int
        Candidates evaluated up to and including this generation.
    X : numpy.ndarray, shape (n, 3)
        Surviving population [kp (1/s), ki (1/s^2), kd (-)].
    F : numpy.ndarray, shape (n, 2)
        Its objectives [IAE (rad s), torque distortion (-)], finite (penalties if failed).
    G : numpy.ndarray, shape (n,)
        Constraint values: +1 failed, -1 feasible.
    front : numpy.ndarray of int
        Indices into ``X`` of the population's own feasible first front, sorted by f1.
    archive_X : numpy.ndarray, shape (k, 3)
        Every non-dominated feasible candidate evaluated so far (gains), sorted by f1.
    archive_F : numpy.ndarray, shape (k, 2)
        Their objectives (rad s, -).
    hv_population : float
        Hypervolume of the population's front against the run's reference point (rad s);
        may dip from one generation to the next (crowding truncation drops points).
    hv_archive : float
        Hypervolume of the archive (rad s); never decreases.
    """

    generation: int
    n_eval: int
    X: np.ndarray
    F: np.ndarray
    G: np.ndarray
    front: np.ndarray
    archive_X: np.ndarray
    archive_F: np.ndarray
    hv_population: float
    hv_archive: float

    @property
    def failed(self):
        """Bool mask of the failed (infeasible) members of the population."""
        return self.G > 0.0


@dataclass
class TuningRun:
    """Result of :func:`tune` (or :func:`load_run`): the front and the whole history.

    Parameters
    ----------
    X : numpy.ndarray, shape (m, 3)
        Final front (the last population's feasible first front, the paper's ``F1``),
        gains [kp (1/s), ki (1/s^2), kd (-)], sorted by f1. Row ``i`` is the paper's
        solution number ``i + 1`` (Figs. 6-7).
    F : numpy.ndarray, shape (m, 2)
        Its objectives [IAE (rad s), torque distortion (-)], finite, mutually
        non-dominated.
    archive_X : numpy.ndarray, shape (k, 3)
        Every non-dominated feasible candidate evaluated in the run (gains), sorted by f1.
        Contains the front's points and possibly more, which crowding truncation dropped.
    archive_F : numpy.ndarray, shape (k, 2)
        Their objectives (rad s, -).
    history : list of Generation
        One entry per generation, generation 1 = the initial population.
    eval_generation : numpy.ndarray of int, shape (N,)
        Generation in which each evaluated candidate was created, in evaluation order.
    eval_X : numpy.ndarray, shape (N, 3)
        Every evaluated candidate (gains).
    eval_F : numpy.ndarray, shape (N, 2)
        Its objectives after :func:`~bldc_course.objectives.safe_objectives` (rad s, -).
    eval_failed : numpy.ndarray of bool, shape (N,)
        True where the candidate failed (penalised, infeasible).
    bounds : tuple of numpy.ndarray
        ``(xl, xu)`` of the search box, each [kp (1/s), ki (1/s^2), kd (-)].
    ref_point : numpy.ndarray, shape (2,)
        Reference point of every hypervolume in the run [f1 (rad s), f2 (-)].
    settings : dict
        Algorithm settings (population, generations, operators, reference-point rule,
        evaluator description); JSON-serialisable.
    seed : int
        Seed of the run; the same seed gives the same front to the bit.
    versions : dict
        Package versions (python, numpy, pymoo, moocore, bldc_course).
    date : str
        ISO 8601 UTC time the run finished.
    interrupted : bool
        True for a partial run: :func:`tune` was interrupted (Ctrl-C) and the run holds
        only the generations finished before (``settings["n_gen_done"]`` of
        ``settings["n_gen"]``); its front is that of the last finished generation.
    """

    X: np.ndarray
    F: np.ndarray
    archive_X: np.ndarray
    archive_F: np.ndarray
    history: list
    eval_generation: np.ndarray
    eval_X: np.ndarray
    eval_F: np.ndarray
    eval_failed: np.ndarray
    bounds: tuple
    ref_point: np.ndarray
    settings: dict = field(default_factory=dict)
    seed: int | None = None
    versions: dict = field(default_factory=dict)
    date: str = ""
    interrupted: bool = False

    @property
    def n_eval(self):
        """Candidates evaluated in the whole run (int)."""
        return int(len(self.eval_X))

    @property
    def generations(self):
        """Generation numbers of the history (int array)."""
        return np.array([g.generation for g in self.history], dtype=int)

    @property
    def n_evals(self):
        """Cumulative evaluations after each generation (int array)."""
        return np.array([g.n_eval for g in self.history], dtype=int)

    @property
    def hv_population(self):
        """Hypervolume of each generation's population front (rad s, float array)."""
        return np.array([g.hv_population for g in self.history], dtype=float)

    @property
    def hv_archive(self):
        """Hypervolume of the archive after each generation (rad s, float array)."""
        return np.array([g.hv_archive for g in self.history], dtype=float)


# ======================================================================================
# Evaluator adapter for the simulator
# ======================================================================================
def make_evaluator(scheme="six-step", **simulate_kwargs):
    """Evaluator on the closed-loop simulator: one batched simulation per population.

    It holds one prepared run, built and checked here::

        run = bldc_course.simulate.ClosedLoop(scheme, **simulate_kwargs)

    and each call simulates the rows of ``X`` on it, one candidate each, returning
    ``objectives["iae"]``, ``["thd"]`` and ``["failed"]`` as arrays of shape (n,): the
    setting (trajectory, speed PI, kernel parameters) is made once per tuning run, not once
    per generation.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` (trapezoidal) or ``"foc"``.
    **simulate_kwargs
        Passed on to :class:`~bldc_course.simulate.ClosedLoop` unchanged (motor, drive,
        trajectory, duration, ...); among them ``objective``, the reading of f2
        (``"band"``, ``"band:100"``, ``"hold:0.005"``, ``"harmonic:6"``:
        :data:`bldc_course.readings.READINGS`), and ``reference``, the kind of the
        default trajectory (``"steps"`` or ``"smooth"``).

    Returns
    -------
    callable
        ``evaluate(X) -> (f1 (rad s), f2 (-), failed (bool))``, with attributes
        ``scheme``, ``simulate_kwargs``, ``description`` (recorded in the run settings),
        ``objective`` (the reading, ``"name:value"``), ``objective_units`` (of f1, f2),
        ``run`` (the prepared :class:`~bldc_course.simulate.ClosedLoop`) and
        ``check_batch(n)``, which raises the :class:`~bldc_course.params.ParameterError`
        a batch of ``n`` candidates too large for memory would raise, without
        simulating (:func:`tune` calls it before the first generation).

    Raises
    ------
    ParameterError
        On settings the simulator refuses, naming what is wrong (before any tuning).
    """
    if scheme not in ("six-step", "foc"):
        raise ValueError(f"scheme = {scheme!r}: allowed is 'six-step' or 'foc'")
    from .simulate import ClosedLoop

    kwargs = dict(simulate_kwargs)
    run = ClosedLoop(scheme, **kwargs)

    def evaluate(X):
        o = run.run(np.atleast_2d(np.asarray(X, dtype=float))).objectives
        f1 = np.asarray(o["iae"], dtype=float).reshape(-1)
        f2 = np.asarray(o["thd"], dtype=float).reshape(-1)
        failed = np.asarray(o["failed"], dtype=bool).reshape(-1)
        return f1, f2, failed

    evaluate.scheme = scheme
    evaluate.simulate_kwargs = kwargs
    made = getattr(run, "settings", {})  # (a stand-in ClosedLoop may have none)
    evaluate.objective = made.get("objective", "band")
    evaluate.objective_units = (OBJECTIVE_UNITS[0], made.get("objective_unit", "-"))
    evaluate.run = run
    evaluate.check_batch = run.check_batch
    shown = ", ".join(f"{k}={v!r}" for k, v in kwargs.items())
    evaluate.description = f"bldc_course.simulate.simulate({scheme!r}, position_gains=X" + (
        f", {shown})" if shown else ")"
    )
    return evaluate


# ======================================================================================
# NSGA-II
# ======================================================================================
def _versions():
    from importlib import metadata

    out = {"python": platform.python_version(), "numpy": np.__version__}
    for pkg in ("pymoo", "moocore", "bldc_course"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "unknown"
    return out


def utc_now():
    """The time now, UTC, as ISO 8601 to the second (a run's date, a save's stamp)."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


#: Memory of pymoo's NSGA2 per generation, bytes per ``pop_size**2``: its duplicate check
#: holds a distance matrix of the offspring against themselves and the population
#: (float64) and the indices of its upper triangle; measured 18 B on pymoo 0.6.2
#: (tracemalloc, pop_size 2000-4000), with a margin.
_PYMOO_BYTES_PER_POP2 = 24.0
#: ... and bytes per candidate (pymoo's Individual objects of parents and offspring).
_PYMOO_BYTES_PER_POP = 8192.0


def check_population_memory(pop_size, evaluator):
    """Refuse a population too large for memory before anything is allocated.

    The limit is the simulator's (:data:`bldc_course.guards.MEMORY_SHARE` of the
    physical memory): NSGA-II's own arrays grow as ``pop_size**2``, and an evaluator with
    a ``check_batch(n)`` method (:func:`make_evaluator`'s) is asked whether it can
    simulate ``pop_size`` candidates in one batch. The message gives the largest
    population that passes both.
    """
    from . import guards

    share, phys = guards.MEMORY_SHARE, guards.physical_memory()
    limit = share * phys if phys else 4.0 * 2**30  # the simulator's fallback too
    check_batch = getattr(evaluator, "check_batch", None)

    def reason(n):
        nf = float(n) if n < 2**64 else math.inf  # (a float of a 400-digit int overflows)
        need = _PYMOO_BYTES_PER_POP2 * nf * nf + _PYMOO_BYTES_PER_POP * nf
        if need > limit:
            return (
                f"NSGA-II would need about {need / 2**30:.1f} GiB for a population of {n} "
                f"(pymoo's duplicate check holds {n} x {n} distances); allowed is "
                f"{limit / 2**30:.1f} GiB ({share:g} of this machine's memory)"
            )
        if callable(check_batch):
            try:
                with warnings.catch_warnings():  # a probe: the run itself warns, once
                    warnings.simplefilter("ignore")
                    check_batch(n)
            except ParameterError as err:
                return f"each generation simulates the population in one batch, and {err}"
        return None

    why = reason(pop_size)
    if why is None:
        return
    lo, hi = MIN_POP, pop_size  # reason(hi) is not None
    if reason(lo) is not None:
        raise ParameterError(f"pop_size = {pop_size}: even pop_size = {lo} does not fit: {why}")
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if reason(mid) is None else (lo, mid)
    raise ParameterError(
        f"pop_size = {pop_size}: too large for this machine's memory: {why}; the largest "
        f"population that fits is pop_size = {lo}"
    )


def tune(
    evaluator,
    bounds,
    *,
    pop_size=10,
    n_gen=30,
    seed=0,
    crossover_eta=_SBX_ETA,
    crossover_prob=_SBX_PROB,
    crossover_prob_var=_SBX_PROB_VAR,
    mutation_eta=_PM_ETA,
    mutation_prob=_PM_PROB,
    mutation_prob_var=None,
    ref_point=None,
    progress=True,
    on_generation=None,
):
    """Tune the position PID by NSGA-II (pymoo ``NSGA2``): the paper's stage 2.

    pymoo's ``NSGA2`` with random initial sampling, binary tournament, SBX crossover,
    polynomial mutation, rank-and-crowding survival and ``eliminate_duplicates=True``,
    run for ``n_gen`` generations (generation 1 is the initial population, so
    ``pop_size * n_gen`` evaluations at most). The random generator is pymoo's
    ``numpy.random.default_rng(seed)``: the same seed gives the same front and history
    to the bit (for a deterministic evaluator).

    Hypervolumes in the history use ONE reference point for the whole run: ``ref_point``
    if given, else derived once from the first generation that holds a feasible
    candidate (normally the initial population) as ``F_max + 0.1 max(|F_max|, F_max -
    F_min)`` per objective, i.e. ``1.1 F_max`` for positive objectives. Generations before
    it have hypervolume 0; points not strictly better than the reference add nothing.

    Interrupting (Ctrl-C, ``KeyboardInterrupt``) keeps the work done: the run is returned
    with the generations finished so far, flagged ``run.interrupted = True`` (and
    ``settings["interrupted"]``, ``settings["n_gen_done"] < settings["n_gen"]``), with a
    ``RuntimeWarning``; :func:`save_run` and :func:`load_run` keep the flag. A generation
    interrupted half-way is dropped whole (its evaluations too). Only an interrupt before
    the first generation has finished is raised again (there is nothing to keep).

    Before anything is allocated, a population too large for memory is refused: pymoo's
    duplicate check grows as ``pop_size**2`` (about 24 B each), and an evaluator with a
    ``check_batch(n)`` method (:func:`make_evaluator`'s) is asked whether one batch of
    ``pop_size`` simulations fits; the limit is the simulator's
    (:data:`bldc_course.guards.MEMORY_SHARE` of the physical memory) and the message
    names the largest population that fits.

    Parameters
    ----------
    evaluator : callable
        ``evaluator(X) -> (f1, f2, failed)``: X (n, 3) rows [kp (1/s), ki (1/s^2),
        kd (-)]; f1 (rad s), f2 (-), failed (bool) of shape (n,). Called once per
        generation, e.g. :func:`make_evaluator`.
    bounds : PositionBounds or tuple
        Search box: :func:`bldc_course.position_design.position_pid_bounds` or ``(xl, xu)``.
    pop_size : int
        Population size (>= 4; the paper uses 10). Odd sizes work (pymoo drops the
        surplus SBX child).
    n_gen : int
        Number of generations (>= 1), the initial population included.
    seed : int or None
        Seed (>= 0). None draws one from the operating system and records it.
    crossover_eta : float
        SBX distribution index (-), > 0; pymoo's default 15. Larger: children nearer
        their parents.
    crossover_prob : float
        Probability that a pair of parents is crossed (-), 0..1; default 0.9.
    crossover_prob_var : float
        Probability that SBX recombines a given variable (-), 0..1; default 0.5.
    mutation_eta : float
        Polynomial mutation distribution index (-), > 0; pymoo's default 20.
    mutation_prob : float
        Probability that a child is mutated (-), 0..1; default 0.9.
    mutation_prob_var : float, optional
        Probability per variable (-), 0..1; default ``1/3`` (pymoo: ``1/n_var``).
    ref_point : array_like, optional
        Hypervolume reference point [f1 (rad s), f2 (-)]; default derived as above.
    progress : bool
        Show a tqdm bar (generation, evaluations, archive hypervolume, front size).
    on_generation : callable, optional
        Called as ``on_generation(gen)`` with each :class:`Generation`, e.g. to update a
        live plot in a notebook.

    Returns
    -------
    TuningRun
        Final front, history, evaluations, settings, seed and versions; a partial run
        (``interrupted``) after Ctrl-C.

    Raises
    ------
    ValueError
        On bad bounds, ``pop_size < 4``, ``n_gen < 1``, operator settings out of range,
        a bad reference point, or an evaluator returning the wrong shapes;
        :class:`~bldc_course.params.ParameterError` (a ValueError) for a population too
        large for this machine's memory.
    KeyboardInterrupt
        If interrupted before the first generation has finished.
    """
    problem = PositionPIDProblem(evaluator, bounds)
    xl, xu = problem.xl.copy(), problem.xu.copy()
    opts = _checked_options(problem, pop_size, n_gen, seed, crossover_eta, crossover_prob,
                            crossover_prob_var, mutation_eta, mutation_prob,
                            mutation_prob_var, ref_point, on_generation)  # fmt: skip
    check_population_memory(opts["pop_size"], evaluator)
    algorithm = _nsga2(problem, opts)
    history, marks, interrupted = _generations(algorithm, problem, opts, progress, on_generation)
    return _tuning_run(problem, evaluator, (xl, xu), opts, history, marks, interrupted)


def _checked_options(problem, pop_size, n_gen, seed, c_eta, c_prob, c_pvar, m_eta, m_prob,
                     m_pvar, ref_point, on_generation):  # fmt: skip
    """:func:`tune`'s settings, each checked (one line naming what is wrong)."""
    if seed is None:
        seed = int(np.random.SeedSequence().entropy % 2**32)
    m_pvar = 1.0 / problem.n_var if m_pvar is None else m_pvar
    if on_generation is not None and not callable(on_generation):
        raise TypeError(f"on_generation = {on_generation!r}: must be callable or None")
    return {
        "pop_size": check_int("pop_size", pop_size, MIN_POP),
        "n_gen": check_int("n_gen", n_gen, 1),
        "seed": check_int("seed", seed, 0),
        "c_eta": check_real("crossover_eta", c_eta, 0.0, math.inf),
        "c_prob": check_real("crossover_prob", c_prob, 0.0, 1.0, lo_open=False),
        "c_pvar": check_real("crossover_prob_var", c_pvar, 0.0, 1.0, lo_open=False),
        "m_eta": check_real("mutation_eta", m_eta, 0.0, math.inf),
        "m_prob": check_real("mutation_prob", m_prob, 0.0, 1.0, lo_open=False),
        "m_pvar": check_real("mutation_prob_var", m_pvar, 0.0, 1.0, lo_open=False),
        "ref": None if ref_point is None else check_ref_point(ref_point),
    }


def _nsga2(problem, opts):
    """pymoo's NSGA2 with the paper's operators, set up for ``opts["n_gen"]`` generations."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM

    algorithm = NSGA2(
        pop_size=opts["pop_size"],
        crossover=SBX(eta=opts["c_eta"], prob=opts["c_prob"], prob_var=opts["c_pvar"]),
        mutation=PM(eta=opts["m_eta"], prob=opts["m_prob"], prob_var=opts["m_pvar"]),
        eliminate_duplicates=True,
    )
    algorithm.setup(problem, termination=("n_gen", opts["n_gen"]), seed=opts["seed"],
                    verbose=False)  # fmt: skip
    return algorithm


def _generations(algorithm, problem, opts, progress, on_generation):
    """Run the generations; returns ``(history, marks, interrupted)``: one
    :class:`Generation` per finished generation, per finished generation the state
    ``(log entries, ref, ref_source)`` up to it, and whether Ctrl-C stopped the run."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=opts["n_gen"], desc="NSGA-II", unit="gen")

    history = []
    marks = []  # per finished generation: (log entries, ref, ref_source) up to it
    AX, AF = np.zeros((0, 3)), np.zeros((0, 2))
    ref = opts["ref"]
    ref_source = "given" if ref is not None else None
    n_logged = 0
    k = 0
    interrupted = False
    try:
        while algorithm.has_next():
            algorithm.next()
            k += 1
            for Xn, Fn, failed in problem.log[n_logged:]:
                AX, AF = update_archive(AX, AF, Xn[~failed], Fn[~failed])
            n_logged = len(problem.log)
            pop = algorithm.pop
            X = np.array(pop.get("X"), dtype=float)
            F = np.array(pop.get("F"), dtype=float)
            G = np.array(pop.get("G"), dtype=float).reshape(-1)
            front = population_front(X, F, G)
            if ref is None and len(AF):
                ref = derive_ref(np.vstack([Fn[~fl] for _, Fn, fl in problem.log]))
                ref_source = f"derived from generation {k}: F_max + 0.1 max(|F_max|, F_max - F_min)"
            hv_pop = hypervolume(F[front], ref) if ref is not None else 0.0
            hv_arc = hypervolume(AF, ref) if ref is not None else 0.0
            gen = Generation(
                generation=k,
                n_eval=problem.n_eval,
                X=X,
                F=F,
                G=G,
                front=front,
                archive_X=AX,
                archive_F=AF,
                hv_population=hv_pop,
                hv_archive=hv_arc,
            )
            marks.append((n_logged, ref, ref_source))
            history.append(gen)  # generation k is finished from here on
            if bar is not None:
                bar.update(1)
                bar.set_postfix(n_eval=problem.n_eval, hv=f"{hv_arc:.4g}", front=len(front))
            if on_generation is not None:
                on_generation(gen)
    except KeyboardInterrupt:
        if not history:
            raise  # not one generation finished: nothing to keep
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
    return history, marks, interrupted


def _tuning_run(problem, evaluator, bounds, opts, history, marks, interrupted):
    """The :class:`TuningRun` of the finished generations, with a warning for an
    interrupted run, pymoo's early stop or an empty front."""
    pop_size, n_gen = opts["pop_size"], opts["n_gen"]
    last = history[-1]
    # the state of the last finished generation (an interrupted one may have evaluated)
    n_logged, ref, ref_source = marks[len(history) - 1]
    log = problem.log[:n_logged]
    if interrupted:
        warnings.warn(
            f"tune: interrupted after {len(history)} of {n_gen} generations; the run returned "
            f"holds the {len(history)} finished (run.interrupted is True)",
            RuntimeWarning,
            stacklevel=3,
        )
    stopped_early = not interrupted and len(history) < n_gen
    if stopped_early:  # pymoo's own termination: mating found no candidate not yet evaluated
        warnings.warn(
            f"tune: pymoo stopped after {len(history)} of {n_gen} generations: it could make "
            "no new candidate (every offspring a duplicate); is the search box too small?",
            RuntimeWarning,
            stacklevel=3,
        )
    if len(last.front) == 0:
        warnings.warn(
            "tune: no feasible candidate was found (every simulation failed); the front is "
            "empty. Check the bounds and the evaluator.",
            RuntimeWarning,
            stacklevel=3,
        )
    if ref is None:  # no feasible point at all: a placeholder keeps the run well-formed
        ref = np.array([np.nan, np.nan])
        ref_source = "none: no feasible candidate"
    gen_of_eval = np.concatenate(
        [np.full(len(Xn), i + 1, dtype=int) for i, (Xn, _, _) in enumerate(log)]
    )
    settings = {
        "algorithm": "pymoo NSGA2",
        "pop_size": pop_size,
        "n_gen": n_gen,
        "n_gen_done": len(history),
        "interrupted": interrupted,
        "stopped_early": stopped_early,
        "n_offsprings": pop_size,
        "sampling": "FloatRandomSampling",
        "selection": "binary tournament: constraint violation, dominance, crowding distance",
        "survival": "RankAndCrowding (crowding distance 'cd')",
        "eliminate_duplicates": True,
        "crossover": {
            "name": "SBX",
            "eta": opts["c_eta"],
            "prob": opts["c_prob"],
            "prob_var": opts["c_pvar"],
        },
        "mutation": {
            "name": "PM",
            "eta": opts["m_eta"],
            "prob": opts["m_prob"],
            "prob_var": opts["m_pvar"],
        },
        "ref_point": ref.tolist(),
        "ref_point_source": ref_source,
        "constraint": "G = +1 for a failed candidate, -1 otherwise (feasible: G <= 0)",
        "variables": list(VARIABLES),
        "variable_units": list(VARIABLE_UNITS),
        "objectives": list(OBJECTIVES),
        "objective_units": list(getattr(evaluator, "objective_units", OBJECTIVE_UNITS)),
        "evaluator": getattr(evaluator, "description", None)
        or getattr(evaluator, "__qualname__", repr(evaluator)),
    }
    return TuningRun(
        X=last.X[last.front],
        F=last.F[last.front],
        archive_X=last.archive_X,
        archive_F=last.archive_F,
        history=history,
        eval_generation=gen_of_eval,
        eval_X=np.vstack([Xn for Xn, _, _ in log]),
        eval_F=np.vstack([Fn for _, Fn, _ in log]),
        eval_failed=np.concatenate([fl for _, _, fl in log]),
        bounds=bounds,
        ref_point=ref,
        settings=settings,
        seed=opts["seed"],
        versions=_versions(),
        date=utc_now(),
        interrupted=interrupted,
    )
