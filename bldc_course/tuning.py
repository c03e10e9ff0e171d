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
versions. :func:`save_run` / :func:`load_run` store it as CSV + JSON; :func:`select_solutions`
picks the two boundary solutions and a knee, as the paper does for its Figs. 8-11.

This module imports neither matplotlib nor ipywidgets.
"""

from __future__ import annotations

import json
import math
import platform
import warnings
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from .checks import check_int, check_real
from .objectives import safe_objectives
from .params import ParameterError

try:  # pymoo is needed to run NSGA-II, not to load or inspect a saved run
    from pymoo.core.problem import Problem as _PymooProblem
except ImportError:  # pragma: no cover - exercised only without pymoo
    _PymooProblem = object

__all__ = [
    "tune_or_load",
    "REPRODUCE_RTOL",
    "VARIABLES",
    "VARIABLE_UNITS",
    "OBJECTIVES",
    "OBJECTIVE_UNITS",
    "PositionPIDProblem",
    "Generation",
    "TuningRun",
    "Choice",
    "make_evaluator",
    "tune",
    "select_solutions",
    "non_dominated_fronts",
    "crowding_distance",
    "hypervolume",
    "save_run",
    "load_run",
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

# Smallest population: a tournament needs two parents, and the crowding distance can rank
# an interior point only in a front of >= 3 points (the boundaries are infinite).
_MIN_POP = 4
# Derived reference point: F_max + this fraction of max(|F_max|, F_max - F_min).
_REF_MARGIN = 0.1
# Normalised distance below which a front counts as a straight line (select_solutions).
_STRAIGHT_TOL = 1e-9
# Elementwise comparisons per block in _non_dominated_mask (a few MiB of bools).
_BLOCK = 2**22


# ======================================================================================
# Argument checks
# ======================================================================================
def _check_bounds(bounds):
    """Return ``(xl, xu)`` float arrays of shape (3,) from a PositionBounds or a pair."""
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


def _objective_matrix(name, F, n_obj=None):
    """``F`` as a finite float array of shape (n, m) (rows = points)."""
    F = np.array(F, dtype=float)
    if F.ndim == 1 and F.size == 0:
        F = F.reshape(0, n_obj or 2)
    if F.ndim != 2:
        raise ValueError(f"{name} has shape {F.shape}: must be 2-D (points x objectives)")
    if n_obj is not None and F.shape[1] != n_obj:
        raise ValueError(f"{name} has {F.shape[1]} columns: must have {n_obj} (objectives)")
    if not np.all(np.isfinite(F)):
        raise ValueError(f"{name} contains NaN or inf: objective values must be finite")
    return F


def _check_ref(ref):
    r = np.array(ref, dtype=float)
    if r.shape != (2,) or not np.all(np.isfinite(r)):
        raise ValueError(f"ref_point = {ref!r}: must be 2 finite numbers [f1 (rad s), f2 (-)]")
    return r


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
# Worked-example helpers (notebook 4 computes these by hand and compares with pymoo)
# ======================================================================================
def _dominates(a, b):
    """True if point ``a`` Pareto-dominates ``b`` (minimisation)."""
    return bool(np.all(a <= b) and np.any(a < b))


def non_dominated_fronts(F):
    """Fast non-dominated sorting (Deb et al. 2002): the fronts ``F1, F2, ...`` of ``F``.

    ``a`` dominates ``b`` if ``a`` is no worse in every objective and better in at least
    one (all objectives minimised). For every point ``p`` the algorithm counts how many
    points dominate it (``n_p``) and lists the points it dominates (``S_p``). The points
    with ``n_p = 0`` form ``F1``; removing them (decrementing ``n_q`` for each ``q`` in their
    ``S_p``) exposes ``F2``, and so on. Equal points do not dominate each other, so they
    share a front. Cost ``O(M N^2)`` comparisons, as the paper states.

    Equals ``pymoo.util.nds.non_dominated_sorting.NonDominatedSorting().do(F)`` (which
    calls moocore's ``pareto_rank`` in pymoo 0.6.2), front by front.

    Parameters
    ----------
    F : array_like, shape (n, m)
        Objective values (any units), finite; one row per point.

    Returns
    -------
    list of numpy.ndarray
        Index arrays into the rows of ``F``, ``F1`` first, each sorted ascending; every
        row appears in exactly one front. Empty list for ``n = 0``.
    """
    F = _objective_matrix("F", F)
    n = len(F)
    dominated_by_p = [[] for _ in range(n)]  # S_p
    n_dominating = np.zeros(n, dtype=int)  # n_p
    for p in range(n):
        for q in range(n):
            if _dominates(F[p], F[q]):
                dominated_by_p[p].append(q)
            elif _dominates(F[q], F[p]):
                n_dominating[p] += 1
    fronts = []
    current = [p for p in range(n) if n_dominating[p] == 0]
    while current:
        fronts.append(np.array(sorted(current), dtype=int))
        following = []
        for p in current:
            for q in dominated_by_p[p]:
                n_dominating[q] -= 1
                if n_dominating[q] == 0:
                    following.append(q)
        current = following
    return fronts


def crowding_distance(F, mean=False):
    r"""Crowding distance of the points of one front (the paper's eq., with boundaries).

    For each objective ``k`` the points are sorted by ``f_k`` (stable sort: ties keep
    their row order) and, for an interior point ``i`` of that order::

        CD_i += |f_k(i+1) - f_k(i-1)| / |f_k,max - f_k,min|

    The paper prints only this interior sum. NSGA-II (Deb et al. 2002) also gives the two
    boundary points of every objective an *infinite* distance, so the extremes of the
    front always survive truncation; this function does that, as pymoo does. An objective
    with no spread (``f_k,max = f_k,min``) adds nothing, not even to its boundaries
    (pymoo's rule too; Deb's paper leaves the case open).

    pymoo 0.6.2 (``pymoo.operators.survival.rank_and_crowding.metrics
    .calc_crowding_distance``, the ``"cd"`` of NSGA2's ``RankAndCrowding``) returns the same
    distances divided by the number of objectives ``m`` (``mean=True`` here), which does
    not change any ranking. Its survival wrapper returns ``inf`` for every point of a front
    of <= 2 points.

    Parameters
    ----------
    F : array_like, shape (n, m)
        Objective values of the points of one front (any units), finite.
    mean : bool
        Divide by ``m``, as pymoo does (default False: the paper's sum).

    Returns
    -------
    numpy.ndarray, shape (n,)
        Crowding distance (-, normalised), ``inf`` at the boundaries.
    """
    F = _objective_matrix("F", F)
    n, m = F.shape
    cd = np.zeros(n)
    for k in range(m):
        order = np.argsort(F[:, k], kind="stable")
        f = F[order, k]
        span = f[-1] - f[0] if n else 0.0
        if span == 0.0:
            continue
        cd[order[0]] = np.inf
        cd[order[-1]] = np.inf
        cd[order[1:-1]] += (f[2:] - f[:-2]) / span
    if mean and m:
        cd = cd / m
    return cd


def hypervolume(F, ref):
    """Exact 2-D hypervolume (area) dominated by ``F`` and bounded by ``ref``.

    Sweep: keep the points strictly better than ``ref`` in both objectives, sort them by
    ``f1`` (then ``f2``) and walk from left to right; each point that improves the best
    ``f2`` so far adds the rectangle ``(ref1 - f1) x (best_f2 - f2)``. Dominated and
    duplicate points add nothing, so ``F`` need not be a front. Equals
    ``pymoo.indicators.hv.HV(ref_point=ref)(F)`` (moocore's hypervolume in pymoo 0.6.2).

    Parameters
    ----------
    F : array_like, shape (n, 2)
        Objective values [f1, f2] (rad s, -), finite; ``n = 0`` allowed.
    ref : array_like, shape (2,)
        Reference point [f1, f2] (rad s, -), finite.

    Returns
    -------
    float
        Hypervolume (rad s, the product of the two objectives' units); 0 if no point is
        strictly better than ``ref``.
    """
    F = _objective_matrix("F", F, n_obj=2)
    ref = _check_ref(ref)
    P = F[np.all(F < ref, axis=1)]
    hv = 0.0
    best_f2 = ref[1]
    for f1, f2 in P[np.lexsort((P[:, 1], P[:, 0]))]:
        if f2 < best_f2:
            hv += (ref[0] - f1) * (best_f2 - f2)
            best_f2 = f2
    return float(hv)


# ======================================================================================
# Internal front and archive helpers (vectorised)
# ======================================================================================
def _non_dominated_mask(F):
    """Bool mask of the rows of ``F`` that no other row dominates.

    Compared in blocks of rows (at most ``_BLOCK`` comparisons at a time), so an
    archive of many thousand points needs a few MiB, not ``n^2`` bytes at once.
    """
    n = len(F)
    out = np.zeros(n, dtype=bool)
    step = max(1, _BLOCK // max(n * F.shape[1], 1)) if n else 1
    for s in range(0, n, step):
        B = F[s : s + step, None, :]
        le = np.all(F[None, :, :] <= B, axis=2)  # [i, j]: F[j] <= F[s + i]
        lt = np.any(F[None, :, :] < B, axis=2)
        out[s : s + step] = ~np.any(le & lt, axis=1)
    return out


def _front_order(X, F):
    """Indices sorting a front by f1, then f2, then kp, ki, kd (a total order)."""
    return np.lexsort((X[:, 2], X[:, 1], X[:, 0], F[:, 1], F[:, 0]))


def _population_front(X, F, G):
    """Indices of the population's feasible first front, sorted by f1."""
    feas = np.flatnonzero(G <= 0.0)
    nd = feas[_non_dominated_mask(F[feas])]
    return nd[_front_order(X[nd], F[nd])]


def _update_archive(AX, AF, X, F):
    """Non-dominated set of the archive plus new feasible points, sorted by f1."""
    X = np.vstack([AX, X])
    F = np.vstack([AF, F])
    keep = _non_dominated_mask(F)
    X, F = X[keep], F[keep]
    # identical (X, F) rows would be counted twice; pymoo's duplicate elimination
    # prevents them, this guards a user evaluator fed identical rows
    if len(X):
        _, first = np.unique(np.hstack([X, F]), axis=0, return_index=True)
        X, F = X[np.sort(first)], F[np.sort(first)]
    o = _front_order(X, F)
    return X[o], F[o]


def _derive_ref(F):
    """Reference point from feasible F: ``F_max + 0.1 max(|F_max|, F_max - F_min)``."""
    hi, lo = F.max(axis=0), F.min(axis=0)
    margin = _REF_MARGIN * np.maximum(np.abs(hi), hi - lo)
    margin[margin == 0.0] = 1.0
    return hi + margin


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
        xl, xu = _check_bounds(bounds)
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


@dataclass(frozen=True)
class Choice:
    """One solution picked from a front by :func:`select_solutions`.

    Parameters
    ----------
    name : str
        ``"min_f1"``, ``"min_f2"`` or ``"knee"``.
    index : int
        Row of the front (sorted by f1); the paper's solution number is ``index + 1``.
    gains : numpy.ndarray, shape (3,)
        [kp (1/s), ki (1/s^2), kd (-)].
    objectives : numpy.ndarray, shape (2,)
        [IAE (rad s), torque distortion (-)].
    method : str
        How it was chosen.
    """

    name: str
    index: int
    gains: np.ndarray
    objectives: np.ndarray
    method: str


# ======================================================================================
# Evaluator adapter for the simulator
# ======================================================================================
def make_evaluator(scheme="six-step", **simulate_kwargs):
    """Evaluator on the closed-loop simulator: one batched simulation per population.

    The returned function calls (imported on first use, so this module does not depend on
    the simulator being importable)::

        res = bldc_course.simulate.simulate(scheme, position_gains=X, **simulate_kwargs)

    with every row of ``X`` one candidate, and returns ``res.objectives["iae"]``,
    ``res.objectives["thd"]`` and ``res.objectives["failed"]`` as arrays of shape (n,).

    Parameters
    ----------
    scheme : str
        ``"six-step"`` (trapezoidal) or ``"foc"``.
    **simulate_kwargs
        Passed on to ``simulate`` unchanged (motor, drive, trajectory, duration, ...).

    Returns
    -------
    callable
        ``evaluate(X) -> (f1 (rad s), f2 (-), failed (bool))``, with attributes
        ``scheme``, ``simulate_kwargs``, ``description`` (recorded in the run settings)
        and ``check_batch(n)``, which raises the
        :class:`~bldc_course.params.ParameterError` ``simulate`` would raise for a batch
        of ``n`` candidates too large for memory, without simulating (:func:`tune` calls
        it before the first generation).
    """
    if scheme not in ("six-step", "foc"):
        raise ValueError(f"scheme = {scheme!r}: allowed is 'six-step' or 'foc'")
    kwargs = dict(simulate_kwargs)

    def evaluate(X):
        from bldc_course.simulate import simulate

        X = np.atleast_2d(np.asarray(X, dtype=float))
        res = simulate(scheme, position_gains=X, **kwargs)
        obj = res.objectives
        if callable(obj):
            obj = obj()
        f1 = np.asarray(obj["iae"], dtype=float).reshape(-1)
        f2 = np.asarray(obj["thd"], dtype=float).reshape(-1)
        failed = np.asarray(obj["failed"], dtype=bool).reshape(-1)
        return f1, f2, failed

    sizes = []

    def check_batch(n):
        import importlib

        S = importlib.import_module("bldc_course.simulate")  # the module, not the function
        if not sizes:  # (n_out, n_per) of one simulation, as simulate computes them
            try:
                drive = kwargs.get("drive") or S.DrivePars()
                dt_out = float(kwargs.get("dt_out", _default_arg(S.simulate, "dt_out")))
                duration = kwargs.get("duration")
                if duration is None:
                    traj = kwargs.get("trajectory")
                    if traj is None:
                        traj = S.default_trajectory(seed=kwargs.get("seed", 0))
                    duration = traj.duration
                n_per = S._check_duration(duration, drive)
                n_out = int(math.floor(n_per * drive.T_pwm / dt_out + 1e-9)) + 1
            except (TypeError, ValueError, AttributeError, KeyError, ArithmeticError):
                return  # bad settings: simulate refuses them on its first call, in its words
            sizes.append((n_out, n_per))
        n_out, n_per = sizes[0]
        S._check_memory(int(n), n_out, n_per)

    evaluate.scheme = scheme
    evaluate.simulate_kwargs = kwargs
    evaluate.check_batch = check_batch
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


def _now():
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _default_arg(fn, name):
    import inspect

    return inspect.signature(fn).parameters[name].default


#: Memory of pymoo's NSGA2 per generation, bytes per ``pop_size**2``: its duplicate check
#: holds a distance matrix of the offspring against themselves and the population
#: (float64) and the indices of its upper triangle; measured 18 B on pymoo 0.6.2
#: (tracemalloc, pop_size 2000-4000), with a margin.
_PYMOO_BYTES_PER_POP2 = 24.0
#: ... and bytes per candidate (pymoo's Individual objects of parents and offspring).
_PYMOO_BYTES_PER_POP = 8192.0


def _check_population_memory(pop_size, evaluator):
    """Refuse a population too large for memory before anything is allocated.

    The limit is the simulator's (:data:`bldc_course.simulate.MEMORY_SHARE` of the
    physical memory): NSGA-II's own arrays grow as ``pop_size**2``, and an evaluator with
    a ``check_batch(n)`` method (:func:`make_evaluator`'s) is asked whether it can
    simulate ``pop_size`` candidates in one batch. The message gives the largest
    population that passes both.
    """
    import importlib

    try:  # the simulator's limit (a stand-in simulator, as in the tests, may lack it)
        S = importlib.import_module("bldc_course.simulate")
        share, phys = S.MEMORY_SHARE, S._physical_memory()
    except (ImportError, AttributeError):
        share, phys = 0.5, None
    limit = share * phys if phys else 4.0 * 2**30  # simulate's fallback too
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
                check_batch(n)
            except ParameterError as err:
                return f"each generation simulates the population in one batch, and {err}"
        return None

    why = reason(pop_size)
    if why is None:
        return
    lo, hi = _MIN_POP, pop_size  # reason(hi) is not None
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
    (:data:`bldc_course.simulate.MEMORY_SHARE` of the physical memory) and the message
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
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM

    problem = PositionPIDProblem(evaluator, bounds)
    xl, xu = problem.xl.copy(), problem.xu.copy()
    pop_size = check_int("pop_size", pop_size, _MIN_POP)
    n_gen = check_int("n_gen", n_gen, 1)
    if seed is None:
        seed = int(np.random.SeedSequence().entropy % 2**32)
    seed = check_int("seed", seed, 0)
    c_eta = check_real("crossover_eta", crossover_eta, 0.0, math.inf)
    c_prob = check_real("crossover_prob", crossover_prob, 0.0, 1.0, lo_open=False)
    c_pvar = check_real("crossover_prob_var", crossover_prob_var, 0.0, 1.0, lo_open=False)
    m_eta = check_real("mutation_eta", mutation_eta, 0.0, math.inf)
    m_prob = check_real("mutation_prob", mutation_prob, 0.0, 1.0, lo_open=False)
    m_pvar = 1.0 / problem.n_var if mutation_prob_var is None else mutation_prob_var
    m_pvar = check_real("mutation_prob_var", m_pvar, 0.0, 1.0, lo_open=False)
    ref = None if ref_point is None else _check_ref(ref_point)
    if on_generation is not None and not callable(on_generation):
        raise TypeError(f"on_generation = {on_generation!r}: must be callable or None")
    _check_population_memory(pop_size, evaluator)

    algorithm = NSGA2(
        pop_size=pop_size,
        crossover=SBX(eta=c_eta, prob=c_prob, prob_var=c_pvar),
        mutation=PM(eta=m_eta, prob=m_prob, prob_var=m_pvar),
        eliminate_duplicates=True,
    )
    algorithm.setup(problem, termination=("n_gen", n_gen), seed=seed, verbose=False)

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_gen, desc="NSGA-II", unit="gen")

    history = []
    marks = []  # per finished generation: (log entries, ref, ref_source) up to it
    AX, AF = np.zeros((0, 3)), np.zeros((0, 2))
    ref_source = "given" if ref is not None else None
    n_logged = 0
    k = 0
    interrupted = False
    try:
        while algorithm.has_next():
            algorithm.next()
            k += 1
            for Xn, Fn, failed in problem.log[n_logged:]:
                AX, AF = _update_archive(AX, AF, Xn[~failed], Fn[~failed])
            n_logged = len(problem.log)
            pop = algorithm.pop
            X = np.array(pop.get("X"), dtype=float)
            F = np.array(pop.get("F"), dtype=float)
            G = np.array(pop.get("G"), dtype=float).reshape(-1)
            front = _population_front(X, F, G)
            if ref is None and len(AF):
                ref = _derive_ref(np.vstack([Fn[~fl] for _, Fn, fl in problem.log]))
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

    last = history[-1]
    # the state of the last finished generation (an interrupted one may have evaluated)
    n_logged, ref, ref_source = marks[len(history) - 1]
    log = problem.log[:n_logged]
    if interrupted:
        warnings.warn(
            f"tune: interrupted after {len(history)} of {n_gen} generations; the run returned "
            f"holds the {len(history)} finished (run.interrupted is True)",
            RuntimeWarning,
            stacklevel=2,
        )
    stopped_early = not interrupted and len(history) < n_gen
    if stopped_early:  # pymoo's own termination: mating found no candidate not yet evaluated
        warnings.warn(
            f"tune: pymoo stopped after {len(history)} of {n_gen} generations: it could make "
            "no new candidate (every offspring a duplicate); is the search box too small?",
            RuntimeWarning,
            stacklevel=2,
        )
    if len(last.front) == 0:
        warnings.warn(
            "tune: no feasible candidate was found (every simulation failed); the front is "
            "empty. Check the bounds and the evaluator.",
            RuntimeWarning,
            stacklevel=2,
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
        "crossover": {"name": "SBX", "eta": c_eta, "prob": c_prob, "prob_var": c_pvar},
        "mutation": {"name": "PM", "eta": m_eta, "prob": m_prob, "prob_var": m_pvar},
        "ref_point": ref.tolist(),
        "ref_point_source": ref_source,
        "constraint": "G = +1 for a failed candidate, -1 otherwise (feasible: G <= 0)",
        "variables": list(VARIABLES),
        "variable_units": list(VARIABLE_UNITS),
        "objectives": list(OBJECTIVES),
        "objective_units": list(OBJECTIVE_UNITS),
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
        bounds=(xl, xu),
        ref_point=ref,
        settings=settings,
        seed=seed,
        versions=_versions(),
        date=_now(),
        interrupted=interrupted,
    )


# ======================================================================================
# Choosing solutions on the front
# ======================================================================================
def select_solutions(run):
    """The two boundary solutions and a knee of a front, as the paper picks for Figs. 8-11.

    * ``"min_f1"``: smallest IAE (ties: smaller f2); ``"min_f2"``: smallest torque
      distortion (ties: smaller f1).
    * ``"knee"``: the objectives are normalised over the front to ``[0, 1]`` (ideal 0,
      nadir 1) and pymoo's ``HighTradeoffPoints`` (``pymoo.mcdm.high_tradeoff``) finds the
      points whose trade-off with their neighbours is an outlier. If it names several
      interior points, the one farthest from the straight line joining the two boundary
      solutions, on the side of the ideal point, is taken.

    Fallback (``method`` says which was used): when the front has fewer than 3 points, when
    it is a straight line (every point within 1e-9 of the boundary line, normalised: no
    point is a better trade-off than another, and HighTradeoffPoints would only see
    rounding), or when HighTradeoffPoints returns nothing or only boundary points. Then
    the knee is the interior point with the largest signed normalised distance from the
    boundary line towards the ideal point (the most bulging point of a convex front); on a
    straight front, the point nearest the middle of the line; with < 3 points, the min-f1
    solution.

    HighTradeoffPoints sets a global ``warnings.filterwarnings("ignore")``; it is called
    inside ``warnings.catch_warnings()`` here so the caller's warning filters survive.

    Parameters
    ----------
    run : TuningRun or tuple
        A run (its front ``run.X``, ``run.F``) or a pair ``(X, F)``: gains (m, 3)
        [kp (1/s), ki (1/s^2), kd (-)] and objectives (m, 2) [IAE (rad s), THD (-)] of a
        front. The indices returned refer to the rows in the order given (a
        :class:`TuningRun` front is sorted by f1, so ``index + 1`` is the paper's
        solution number).

    Returns
    -------
    dict
        ``{"min_f1": Choice, "min_f2": Choice, "knee": Choice}`` (see :class:`Choice`).

    Raises
    ------
    ValueError
        If the front is empty or the shapes do not match.
    """
    if isinstance(run, TuningRun):
        X, F = run.X, run.F
    else:
        try:
            X, F = run
        except (TypeError, ValueError) as err:
            raise ValueError("run: must be a TuningRun or a pair (X, F) of a front") from err
    X = np.asarray(X, dtype=float)
    F = _objective_matrix("F", F, n_obj=2)
    if X.ndim != 2 or X.shape != (len(F), 3):
        raise ValueError(f"X has shape {X.shape}: must be ({len(F)}, 3) like F has {len(F)} rows")
    m = len(F)
    if m == 0:
        raise ValueError("the front is empty: no feasible solution to select from")

    i1 = int(np.lexsort((F[:, 1], F[:, 0]))[0])
    i2 = int(np.lexsort((F[:, 0], F[:, 1]))[0])

    def choice(name, i, method):
        return Choice(name, int(i), X[i].copy(), F[i].copy(), method)

    out = {
        "min_f1": choice("min_f1", i1, "smallest f1 (IAE)"),
        "min_f2": choice("min_f2", i2, "smallest f2 (torque distortion)"),
    }
    if m < 3:
        out["knee"] = choice("knee", i1, "fallback: front of < 3 points, no interior point")
        return out

    lo, hi = F.min(axis=0), F.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    Fn = (F - lo) / span
    # signed distance from the line boundary(min f1) -> boundary(min f2), > 0 towards ideal
    a, b = Fn[i1], Fn[i2]
    d = b - a
    length = float(np.hypot(d[0], d[1]))
    cross = d[0] * (Fn[:, 1] - a[1]) - d[1] * (Fn[:, 0] - a[0])
    ideal_side = d[0] * (0.0 - a[1]) - d[1] * (0.0 - a[0])
    s = np.zeros(m) if length == 0.0 else cross / length * (-1.0 if ideal_side < 0 else 1.0)
    interior = np.setdiff1d(np.arange(m), [i1, i2])

    if np.all(np.abs(s[interior]) <= _STRAIGHT_TOL):
        mid = 0.5 * (a + b)
        dist = np.hypot(Fn[interior, 0] - mid[0], Fn[interior, 1] - mid[1])
        k = interior[int(np.argmin(dist))]
        out["knee"] = choice("knee", k, "fallback: straight front, point nearest its middle")
        return out

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its scipy import is deprecated; it divides 0/0
        from pymoo.mcdm.high_tradeoff import HighTradeoffPoints

        found = HighTradeoffPoints().do(Fn)
    cand = np.intersect1d(np.asarray([] if found is None else found, dtype=int), interior)
    if cand.size:
        k = cand[int(np.argmax(s[cand]))]
        out["knee"] = choice("knee", k, "HighTradeoffPoints on normalised F")
    else:
        k = interior[int(np.argmax(s[interior]))]
        out["knee"] = choice("knee", k, "fallback: max normalised distance from the boundary line")
    return out


# ======================================================================================
# Save and load
# ======================================================================================
def _fmt(v, integer):
    return str(int(v)) if integer else repr(float(v))


def _write_csv(path, header, columns, integer=()):
    """Write columns (1-D arrays of equal length) with exact float text (repr)."""
    n = len(columns[0]) if columns else 0
    lines = [",".join(header)]
    for r in range(n):
        lines.append(",".join(_fmt(col[r], j in integer) for j, col in enumerate(columns)))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


#: ``settings.json["format"]`` of the files :func:`save_run` writes.
_RUN_FORMAT = "bldc_course.tuning run, version 1"
_NOT_SAVED = "not a folder written by save_run?"


def _read_text(path, what):
    """The text of ``path``; a missing or binary file is refused naming it."""
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing ({_NOT_SAVED})")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(
            f"{path}: not a text file (binary data, e.g. a pickle); expected {what} as "
            "written by save_run"
        ) from None


def _read_csv(path, header, integer=()):
    """Read a file written by :func:`_write_csv` into an (n, k) float array.

    Refused (ValueError naming the file and line): a binary file, another header, a row
    with another number of fields, a field that is not a number, NaN or inf (save_run
    writes none), and a non-whole number in the columns ``integer``.
    """
    lines = _read_text(path, f"a CSV table with header {','.join(header)!r}").splitlines()
    expected = ",".join(header)
    if not lines or lines[0].strip() != expected:
        got = lines[0] if lines else "(empty file)"
        raise ValueError(f"{path}: header is {got!r}, expected {expected!r}")
    rows = []
    for i, ln in enumerate(lines[1:], start=2):
        if not ln.strip():
            continue
        row = ln.split(",")
        if len(row) != len(header):
            raise ValueError(f"{path}, line {i}: {len(row)} fields, expected {len(header)}")
        try:
            vals = [float(v) for v in row]
        except ValueError:
            raise ValueError(
                f"{path}, line {i}: {ln.strip()!r} holds a field that is not a number; "
                f"expected {len(header)} numbers ({expected})"
            ) from None
        for j, v in enumerate(vals):
            if not math.isfinite(v):
                raise ValueError(
                    f"{path}, line {i}: {header[j]} = {row[j].strip()}; expected finite "
                    "numbers (save_run writes no NaN or inf)"
                )
            if j in integer and v != int(v):
                raise ValueError(
                    f"{path}, line {i}: {header[j]} = {row[j].strip()}; expected a whole number"
                )
        rows.append(vals)
    return np.array(rows, dtype=float).reshape(-1, len(header))


def _read_settings(path):
    """``settings.json`` as a dict, checked for what :func:`load_run` needs."""
    what = "the JSON settings of a run"
    try:
        meta = json.loads(_read_text(path, what))
    except json.JSONDecodeError as err:
        raise ValueError(
            f"{path}: not valid JSON ({err.msg}, line {err.lineno} column {err.colno}); "
            f"expected {what} as written by save_run"
        ) from None
    if not isinstance(meta, dict) or meta.get("format") != _RUN_FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise ValueError(
            f"{path}: format is {got!r}; expected {_RUN_FORMAT!r} ({what}, {_NOT_SAVED})"
        )
    missing = [k for k in ("settings", "bounds", "ref_point") if k not in meta]
    if missing:
        raise ValueError(
            f"{path}: no {', '.join(repr(k) for k in missing)}; expected the keys 'settings', "
            "'bounds' and 'ref_point' of a run written by save_run"
        )
    if not isinstance(meta["settings"], dict):
        raise ValueError(f"{path}: 'settings' is {meta['settings']!r}; expected a JSON object")
    b = meta["bounds"]
    try:
        bounds = _check_bounds((b["xl"], b["xu"]))
    except (TypeError, KeyError, ValueError) as err:
        why = f"no {err}" if isinstance(err, KeyError) else str(err)
        raise ValueError(
            f"{path}: 'bounds' is not a search box ({why}); expected {{'xl': [kp, ki, kd], "
            "'xu': [kp, ki, kd]}, finite, xl < xu"
        ) from None
    try:
        ref = np.array([float(v) for v in meta["ref_point"]], dtype=float)
    except (TypeError, ValueError):
        ref = None
    if (
        ref is None
        or ref.shape != (2,)
        or (not np.all(np.isfinite(ref)) and not np.all(np.isnan(ref)))
    ):
        raise ValueError(
            f"{path}: 'ref_point' = {meta['ref_point']!r}; expected 2 finite numbers "
            "[f1 (rad s), f2 (-)] (or 2 NaN for a run without a feasible candidate)"
        )
    s = meta["settings"]
    for key, lo in (("pop_size", _MIN_POP), ("n_gen", 1), ("n_gen_done", 1)):
        whole = isinstance(s.get(key), int) and not isinstance(s.get(key), bool)
        if key in s and not (whole and s[key] >= lo):
            raise ValueError(
                f"{path}: settings {key} = {s[key]!r}; expected a whole number >= {lo}"
            )
    return meta, bounds, ref


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else repr(v)  # JSON has no NaN/inf
    if obj is None or isinstance(obj, str):
        return obj
    return repr(obj)


def _check_folder(folder, overwrite):
    """Refuse a destination that is a file, or a non-empty folder without ``overwrite``."""
    if folder.exists() and not folder.is_dir():
        raise FileExistsError(
            f"{folder} exists and is a file, not a folder: choose a new or empty folder"
        )
    if folder.is_dir() and any(folder.iterdir()) and not overwrite:
        raise FileExistsError(
            f"{folder} exists and is not empty; refusing to overwrite it. Pass "
            "overwrite=True to replace its files, or choose another folder."
        )


def _prepare_folder(folder, overwrite=False):
    """Make sure :func:`save_run` can write to ``folder``, before a run is made.

    The checks of :func:`save_run`, then the folder is created (with its parents) and a
    temporary file is written in it and removed, so that a folder that cannot be made or
    written is refused before the first generation, not after the last.

    Parameters
    ----------
    folder : str or pathlib.Path
        The destination.
    overwrite : bool
        As :func:`save_run`.

    Returns
    -------
    pathlib.Path or None
        The topmost folder this call created (to remove it again if no run is saved
        after all, see :func:`_remove_created`), or None if ``folder`` existed.

    Raises
    ------
    OSError
        ``FileExistsError`` as :func:`save_run`; another ``OSError`` (``strerror`` saying
        what failed and why, ``filename`` the folder) if it cannot be created or written.
    """
    import tempfile

    folder = Path(folder)
    _check_folder(folder, overwrite)
    top = None
    for p in [folder, *folder.parents]:
        if p.exists():
            break
        top = p
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise type(err)(
            err.errno, f"cannot create the folder ({err.strerror or err})", str(folder)
        ) from None
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".write-test-") as fh:
            fh.write(b"bldc_course")
            fh.flush()
    except OSError as err:
        _remove_created(folder, top)
        raise type(err)(
            err.errno, f"cannot write in the folder ({err.strerror or err})", str(folder)
        ) from None
    return top


def _remove_created(folder, top):
    """Remove the empty folders from ``folder`` up to ``top`` (made by _prepare_folder)."""
    if top is None:
        return
    folder, top = Path(folder), Path(top)
    for p in [folder, *folder.parents]:
        try:
            p.rmdir()  # only if empty
        except OSError:
            return
        if p == top:
            return


def _save_or_rescue(run, folder, overwrite=False):
    """:func:`save_run`, and if that fails for any reason, into a new temporary folder.

    Returns
    -------
    tuple
        ``(path, error)``: the folder the run was saved to and None, or the rescue folder
        (``bldc_course-unsaved-run-*`` in the system's temporary folder) and the error of
        the first attempt. ``path`` is None if the rescue failed as well.
    """
    import tempfile

    try:
        return save_run(run, folder, overwrite=overwrite), None
    except (OSError, ValueError) as err:
        first = err
    try:
        rescue = Path(tempfile.mkdtemp(prefix="bldc_course-unsaved-run-"))
        return save_run(run, rescue), first
    except (OSError, ValueError):
        return None, first


def save_run(run, folder, overwrite=False, figures=None, dpi=150):
    """Write a run to ``folder``: CSV tables, ``settings.json`` and optional PNG figures.

    Files (floats written with ``repr``, so they read back to the bit):

    * ``pareto.csv``: header ``kp,ki,kd,iae,thd``, one row per solution of the final front,
      sorted by f1 (kp 1/s, ki 1/s^2, kd -, iae rad s, thd -).
    * ``history.csv``: ``generation,n_eval,hv_population,hv_archive`` (hypervolumes rad s).
    * ``populations.csv``: ``generation,kp,ki,kd,iae,thd,g``, the survivors of every
      generation (``g`` = +1 failed, -1 feasible).
    * ``evaluations.csv``: ``generation,kp,ki,kd,iae,thd,failed``, every evaluated
      candidate in evaluation order (from which :func:`load_run` rebuilds the archives).
    * ``settings.json``: settings, seed, bounds, reference point, package versions, the
      run's date and the save date, the number of evaluations and of front solutions,
      and whether the run was interrupted (a partial run); written last.
    * ``<name>.png`` for each entry of ``figures``, via ``fig.savefig``.

    Parameters
    ----------
    run : TuningRun
        The run to save.
    folder : str or pathlib.Path
        Destination folder, created if missing.
    overwrite : bool
        Replace the files in an existing non-empty folder (default False: refuse).
    figures : dict, optional
        ``{name: figure}`` of matplotlib figures (anything with ``savefig``); ``name``
        becomes the file name ``name.png`` and may not contain a path separator.
    dpi : float
        Resolution of the PNG files (dots per inch).

    Returns
    -------
    pathlib.Path
        The folder.

    Raises
    ------
    FileExistsError
        If ``folder`` exists, is not empty and ``overwrite`` is False, or is a file.
    ValueError
        On a bad figure name or an object without ``savefig``.
    OSError
        If the folder cannot be created or written.
    """
    if not isinstance(run, TuningRun):
        raise ValueError(f"run is {type(run).__name__}: must be a TuningRun")
    folder = Path(folder)
    _check_folder(folder, overwrite)
    figures = {} if figures is None else dict(figures)
    for name, fig in figures.items():
        if (
            not isinstance(name, str)
            or not name
            or "/" in name
            or "\\" in name
            or name
            in (
                ".",
                "..",
            )
        ):
            raise ValueError(f"figures: name {name!r} must be a plain file name (no folders)")
        if not hasattr(fig, "savefig"):
            raise ValueError(f"figures[{name!r}] has no savefig method: must be a figure")
    folder.mkdir(parents=True, exist_ok=True)

    header_xf = list(VARIABLES) + list(OBJECTIVES)
    _write_csv(
        folder / "pareto.csv",
        header_xf,
        [run.X[:, 0], run.X[:, 1], run.X[:, 2], run.F[:, 0], run.F[:, 1]],
    )
    _write_csv(
        folder / "history.csv",
        ["generation", "n_eval", "hv_population", "hv_archive"],
        [run.generations, run.n_evals, run.hv_population, run.hv_archive],
        integer=(0, 1),
    )
    gens = [np.full(len(g.X), g.generation) for g in run.history]
    P = np.vstack([g.X for g in run.history]) if run.history else np.zeros((0, 3))
    PF = np.vstack([g.F for g in run.history]) if run.history else np.zeros((0, 2))
    PG = np.concatenate([g.G for g in run.history]) if run.history else np.zeros(0)
    _write_csv(
        folder / "populations.csv",
        ["generation"] + header_xf + ["g"],
        [np.concatenate(gens) if gens else np.zeros(0), *P.T, *PF.T, PG],
        integer=(0,),
    )
    _write_csv(
        folder / "evaluations.csv",
        ["generation"] + header_xf + ["failed"],
        [run.eval_generation, *run.eval_X.T, *run.eval_F.T, run.eval_failed.astype(int)],
        integer=(0, 6),
    )
    xl, xu = run.bounds
    meta = {
        "format": _RUN_FORMAT,
        "settings": run.settings,
        "seed": run.seed,
        "bounds": {
            "variables": list(VARIABLES),
            "units": list(VARIABLE_UNITS),
            "xl": np.asarray(xl, dtype=float),
            "xu": np.asarray(xu, dtype=float),
        },
        "ref_point": np.asarray(run.ref_point, dtype=float),
        "versions": run.versions,
        "date": run.date,
        "saved": _now(),
        "n_eval": run.n_eval,
        "n_pareto": int(len(run.F)),
        "interrupted": bool(run.interrupted),
        "figures": sorted(f"{name}.png" for name in figures),
    }
    (folder / "settings.json").write_text(
        json.dumps(_jsonable(meta), indent=2) + "\n", encoding="utf-8"
    )
    for name, fig in figures.items():
        fig.savefig(folder / f"{name}.png", dpi=dpi)
    return folder


def load_run(folder):
    """Read a run written by :func:`save_run` back into a :class:`TuningRun`.

    The front, the populations, the evaluations and the hypervolumes are read as saved
    (to the bit); each generation's front and archive are rebuilt from them by the same
    code :func:`tune` uses, so plots of the front and the history need no re-run.

    The files are checked against each other, so an edited, truncated or foreign file
    is refused rather than loaded as a different run: every number finite; the
    generations of ``history.csv`` 1, 2, ... and as many as ``settings.json`` says
    (``n_gen_done``, and ``n_gen`` unless interrupted or stopped early by pymoo); its
    evaluation counts those of ``evaluations.csv``; ``pareto.csv`` the front of the last
    generation of ``populations.csv``, row for row (and as many rows as ``settings.json``
    records); and each generation's hypervolumes those of its rebuilt front and archive.

    A partial run (:func:`tune` interrupted) loads with ``interrupted = True`` and a
    ``RuntimeWarning`` saying how many generations it holds.

    Parameters
    ----------
    folder : str or pathlib.Path
        A folder written by :func:`save_run`.

    Returns
    -------
    TuningRun
        The run.

    Raises
    ------
    FileNotFoundError
        If the folder or one of its files is missing.
    ValueError
        If a file is not what :func:`save_run` writes or disagrees with the others; the
        message names the file, what is wrong and what was expected.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such folder")
    meta_path = folder / "settings.json"
    meta, bounds, ref = _read_settings(meta_path)
    settings = meta["settings"]
    header_xf = list(VARIABLES) + list(OBJECTIVES)
    front_path, hist_path = folder / "pareto.csv", folder / "history.csv"
    pops_path, evals_path = folder / "populations.csv", folder / "evaluations.csv"
    front = _read_csv(front_path, header_xf)
    hist = _read_csv(
        hist_path, ["generation", "n_eval", "hv_population", "hv_archive"], integer=(0, 1)
    )
    pops = _read_csv(pops_path, ["generation"] + header_xf + ["g"], integer=(0,))
    evals = _read_csv(evals_path, ["generation"] + header_xf + ["failed"], integer=(0, 6))

    # --- the files against each other -------------------------------------------------
    n_hist = len(hist)
    gens = hist[:, 0].astype(int)
    if n_hist == 0 or not np.array_equal(gens, np.arange(1, n_hist + 1)):
        raise ValueError(
            f"{hist_path}: generations {gens.tolist()[:10]}{'...' if n_hist > 10 else ''}; "
            "expected 1, 2, 3, ... in order, at least one"
        )
    interrupted = bool(meta.get("interrupted", settings.get("interrupted", False)))
    n_gen, n_done = settings.get("n_gen"), settings.get("n_gen_done")
    if n_done is not None and n_done != n_hist:
        raise ValueError(
            f"{meta_path}: n_gen_done = {n_done}, but {hist_path.name} holds {n_hist} "
            "generations; expected the same number"
        )
    # fewer generations than asked for: interrupted, or pymoo found no new candidate (runs
    # saved before these were recorded say neither)
    short_ok = interrupted or settings.get("stopped_early", "interrupted" not in settings)
    if n_gen is not None and (n_hist > n_gen or (n_hist < n_gen and not short_ok)):
        raise ValueError(
            f"{meta_path}: n_gen = {n_gen}{'' if short_ok else ' (a finished run)'}, but "
            f"{hist_path.name} holds {n_hist} generations; expected "
            + ("at most n_gen" if short_ok else "n_gen")
        )
    if not np.all(np.isin(evals[:, 6], (0.0, 1.0))):
        raise ValueError(f"{evals_path}: 'failed' other than 0 and 1; expected 0 or 1")
    if not np.all(np.isin(pops[:, 6], (-1.0, 1.0))):
        raise ValueError(f"{pops_path}: 'g' other than -1 and +1; expected -1 or +1")
    eval_gen = evals[:, 0].astype(int)
    if np.any(np.diff(eval_gen) < 0) or np.any((eval_gen < 1) | (eval_gen > n_hist)):
        raise ValueError(
            f"{evals_path}: generations not in 1..{n_hist} in order; expected the "
            f"generations of {hist_path.name}, in evaluation order"
        )
    counts = np.cumsum(np.bincount(eval_gen, minlength=n_hist + 1)[1:])
    if not np.array_equal(counts, hist[:, 1].astype(int)):
        raise ValueError(
            f"{evals_path}: {counts.tolist()[-1] if n_hist else 0} evaluations, "
            f"{counts.tolist()} after each generation, but {hist_path.name} counts "
            f"{hist[:, 1].astype(int).tolist()}; expected the same (a row deleted or added?)"
        )
    if "n_eval" in meta and meta["n_eval"] != len(evals):
        raise ValueError(
            f"{meta_path}: n_eval = {meta['n_eval']!r}, but {evals_path.name} holds "
            f"{len(evals)} evaluations; expected the same number"
        )
    pop_gen = pops[:, 0].astype(int)
    empty = np.setdiff1d(gens, pop_gen)
    if empty.size or np.any((pop_gen < 1) | (pop_gen > n_hist)):
        raise ValueError(
            f"{pops_path}: generations {np.unique(pop_gen).tolist()[:10]}; expected a "
            f"population for each of the {n_hist} generations of {hist_path.name}"
        )

    eval_X, eval_F = evals[:, 1:4], evals[:, 4:6]
    eval_failed = evals[:, 6].astype(bool)
    history = []
    AX, AF = np.zeros((0, 3)), np.zeros((0, 2))
    has_ref = bool(np.all(np.isfinite(ref)))
    for gen, n_eval, hv_p, hv_a in hist:
        gen = int(gen)
        new = (eval_gen == gen) & ~eval_failed
        AX, AF = _update_archive(AX, AF, eval_X[new], eval_F[new])
        rows = pops[pop_gen == gen]
        X, F, G = rows[:, 1:4], rows[:, 4:6], rows[:, 6]
        g = Generation(
            generation=gen,
            n_eval=int(n_eval),
            X=X,
            F=F,
            G=G,
            front=_population_front(X, F, G),
            archive_X=AX,
            archive_F=AF,
            hv_population=float(hv_p),
            hv_archive=float(hv_a),
        )
        for name, hv, pts in (
            ("hv_population", g.hv_population, F[g.front]),
            ("hv_archive", g.hv_archive, AF),
        ):
            want = hypervolume(pts, ref) if has_ref else 0.0
            if hv != want:
                raise ValueError(
                    f"{hist_path}, generation {gen}: {name} = {hv!r}, but the saved "
                    f"{'population' if name == 'hv_population' else 'evaluations'} give "
                    f"{want!r}; expected the same (a file edited?)"
                )
        history.append(g)
    last = history[-1]
    want = np.hstack([last.X[last.front], last.F[last.front]])
    n_pareto = meta.get("n_pareto", len(front))
    if n_pareto != len(front):
        raise ValueError(
            f"{front_path}: {len(front)} solutions, but settings.json records {n_pareto!r}; "
            "expected the same number (a row deleted or added?)"
        )
    if len(front) != len(want):
        raise ValueError(
            f"{front_path}: {len(front)} solutions, but the last generation of "
            f"{pops_path.name} has a front of {len(want)}; expected the same solutions, row "
            "for row (a row deleted or added?)"
        )
    for i in np.flatnonzero(~np.all(front == want, axis=1))[:1]:
        raise ValueError(
            f"{front_path}, line {i + 2}: {front[i].tolist()}, but solution {i + 1} of the "
            f"last generation's front in {pops_path.name} is {want[i].tolist()}; expected "
            "the same solutions, row for row (a value edited?)"
        )
    if interrupted:
        warnings.warn(
            f"load_run: {folder} holds an interrupted run: {n_hist} of {n_gen} generations "
            "(run.interrupted is True)",
            RuntimeWarning,
            stacklevel=2,
        )
    return TuningRun(
        X=front[:, :3],
        F=front[:, 3:],
        archive_X=AX,
        archive_F=AF,
        history=history,
        eval_generation=eval_gen,
        eval_X=eval_X,
        eval_F=eval_F,
        eval_failed=eval_failed,
        bounds=bounds,
        ref_point=ref,
        settings=settings,
        seed=meta.get("seed"),
        versions=meta.get("versions", {}),
        date=meta.get("date", ""),
        interrupted=interrupted,
    )


#: Relative tolerance to which a saved run's objectives must re-simulate for it to count as
#: this model's run (:func:`tune_or_load`, and the lectures' re-simulation checks): the
#: same code reproduces a run to the bit. Round-off is not a safe margin: the event-driven
#: closed loop amplifies it, and reordering a few multiplications in the kernel moved f1
#: by up to 5e-7 and f2 by up to 2e-6 (relative) on a saved front. So any change of the
#: arithmetic tunes again (into a new folder; nothing saved is overwritten).
REPRODUCE_RTOL = 1e-12


def tune_or_load(name, scheme, *, results, pop_size=10, n_gen=30, seed=0, prefix="",
                 **simulate_kwargs):  # fmt: skip
    """Tune (and save) or load a saved run with the same settings; never overwrite one.

    A saved run under ``results/<prefix><name>`` (or a ``-vN`` sibling) is loaded when its
    population, generations, seed, evaluator and bounds match and its two boundary
    solutions still simulate to the saved objectives (the model has not changed since);
    otherwise the run is made and saved to the first free folder name.

    A saved partial run (interrupted) is never reused, and a folder that does not load
    (:func:`load_run` refuses it) is left as it is with a ``RuntimeWarning``. The new
    folder is created and test-written before the tuning starts, so an unwritable
    ``results`` is refused at once; if saving still fails at the end, the run is saved to
    a new ``bldc_course-unsaved-run-*`` folder in the system's temporary folder instead
    (``RuntimeWarning`` naming it; ``info["folder"]`` is where it went, None if nowhere).
    Ctrl-C during the tuning saves the generations finished so far as a partial run and
    raises ``KeyboardInterrupt`` naming its folder.

    Parameters
    ----------
    name : str
        Folder name of the run under ``results``.
    scheme : str
        ``"six-step"`` or ``"foc"``.
    results : pathlib.Path
        Folder that holds the saved runs.
    pop_size, n_gen, seed : int
        NSGA-II settings (see :func:`tune`).
    prefix : str
        Prefix of the folder name (the notebooks use ``"quick-"`` under test).
    **simulate_kwargs
        Passed to :func:`make_evaluator` (motor, trajectory, ...).

    Returns
    -------
    tuple
        The :class:`TuningRun` and a dict: ``folder``, ``seconds`` (wall time of the
        tuning as measured when it ran, s) and ``loaded`` (bool).

    Raises
    ------
    OSError
        If the folder for a new run cannot be created or written (before tuning).
    KeyboardInterrupt
        On Ctrl-C, after the partial run is saved.
    """
    import json
    import os
    import time
    from pathlib import Path

    from .defaults import default_position_bounds

    results = Path(results)
    evaluator = make_evaluator(scheme, **simulate_kwargs)
    box = default_position_bounds(scheme, simulate_kwargs.get("motor"))
    want = (pop_size, n_gen, seed, evaluator.description)
    base = results / (prefix + name)
    for folder in [base] + sorted(results.glob(base.name + "-v*")):
        if not (folder / "settings.json").is_file():
            continue
        try:
            with warnings.catch_warnings():  # a partial run is skipped below anyway
                warnings.filterwarnings("ignore", "load_run: ", RuntimeWarning)
                run = load_run(folder)
        except (OSError, ValueError) as err:
            warnings.warn(
                f"tune_or_load: {folder} does not load, so it is left as it is and not used: {err}",
                RuntimeWarning,
                stacklevel=2,
            )
            continue
        s = run.settings
        same = (s.get("pop_size"), s.get("n_gen"), run.seed, s.get("evaluator")) == want
        if run.interrupted or not same:
            continue
        if not np.allclose(np.array(run.bounds), np.array(box.as_arrays())):
            continue
        # is the saved front still this model's front? (its ends; a run where every
        # candidate failed has no front: its first and last evaluations then)
        Xc, Fc = (run.X, run.F) if len(run.X) else (run.eval_X, run.eval_F)
        ends = [0, len(Xc) - 1]
        f1, f2, _ = evaluator(Xc[ends])  # (a batch, as in the tuning: same kernel path)
        if np.allclose(np.column_stack([f1, f2]), Fc[ends], rtol=REPRODUCE_RTOL, atol=0.0):
            try:
                sec = json.loads((folder / "timing.json").read_text())["seconds"]
            except (OSError, ValueError, KeyError, TypeError):
                sec = None
            return run, {"folder": folder, "seconds": sec, "loaded": True}
    folder, k = base, 2
    while folder.exists():  # a different or stale run lives there: keep it, use a new name
        folder, k = base.with_name(f"{base.name}-v{k}"), k + 1
    top = _prepare_folder(folder)  # an unwritable results folder is refused now, not after
    try:
        evaluator(np.vstack(box.as_arrays()).mean(axis=0, keepdims=True).repeat(2, axis=0))
        t0 = time.perf_counter()  # timed after that warm-up (compilation, caches)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", "tune: interrupted", RuntimeWarning)
            run = tune(evaluator, box, pop_size=pop_size, n_gen=n_gen, seed=seed, progress=False)
        sec = time.perf_counter() - t0
    except BaseException:
        _remove_created(folder, top)  # no run: no empty folder left behind
        raise
    saved, err = _save_or_rescue(run, folder)  # overwrite=False: never replaces a run
    if run.interrupted:
        done = run.settings["n_gen_done"]
        raise KeyboardInterrupt(
            f"tune_or_load: interrupted after {done} of {n_gen} generations; the partial run "
            + (f"was saved to {saved}" if saved else f"could not be saved ({err})")
        )
    if err is not None:
        warnings.warn(
            f"tune_or_load: could not save the run to {folder} ({err}); "
            + (f"it was saved to {saved} instead" if saved else "it is only in memory"),
            RuntimeWarning,
            stacklevel=2,
        )
    if saved is not None:
        timing = {"seconds": sec, "cpu_count": os.cpu_count()}
        try:
            (saved / "timing.json").write_text(json.dumps(timing))
        except OSError:
            pass  # the run is saved; only its timing is not
    return run, {"folder": saved, "seconds": sec, "loaded": False}
