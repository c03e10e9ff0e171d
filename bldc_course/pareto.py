"""Pareto tools of the tuning: hypervolume, the non-dominated mask, the archive of
non-dominated candidates a run keeps, and the choice of boundary and knee solutions.

Non-dominated sorting and the crowding distance are pymoo's (``NonDominatedSorting``,
``calc_crowding_distance``); lecture 5 writes both by hand in its cells and checks them
against pymoo. :func:`hypervolume` measures a front against a reference point. All
minimise every objective; ``F`` is an array of points x objectives.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Choice",
    "select_solutions",
    "hypervolume",
    "non_dominated_mask",
    "front_order",
    "population_front",
    "update_archive",
    "derive_ref",
    "objective_matrix",
    "check_ref_point",
]

#: Derived reference point: F_max + this fraction of max(|F_max|, F_max - F_min).
REF_MARGIN = 0.1
# Normalised distance below which a front counts as a straight line (select_solutions).
_STRAIGHT_TOL = 1e-9
# Elementwise comparisons per block in non_dominated_mask (a few MiB of bools).
_BLOCK = 2**22


def objective_matrix(name, F, n_obj=None):
    """``F`` as a finite float array of shape (n, m) (rows = points); ``name`` for the
    message, ``n_obj`` the number of objectives m if it is fixed."""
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


def check_ref_point(ref):
    """``ref`` as 2 finite numbers [f1 (rad s), f2 (-)] (a hypervolume reference point)."""
    r = np.array(ref, dtype=float)
    if r.shape != (2,) or not np.all(np.isfinite(r)):
        raise ValueError(f"ref_point = {ref!r}: must be 2 finite numbers [f1 (rad s), f2 (-)]")
    return r


# ======================================================================================
# Hypervolume
# ======================================================================================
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
    F = objective_matrix("F", F, n_obj=2)
    ref = check_ref_point(ref)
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
def non_dominated_mask(F):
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


def front_order(X, F):
    """Indices sorting the points ``X`` (n, 3) with objectives ``F`` (n, 2) by f1, then f2,
    then kp, ki, kd (a total order)."""
    return np.lexsort((X[:, 2], X[:, 1], X[:, 0], F[:, 1], F[:, 0]))


def population_front(X, F, G):
    """Indices of the feasible first front of a population (gains ``X``, objectives ``F``,
    constraint ``G``, feasible where ``G <= 0``), sorted by f1."""
    feas = np.flatnonzero(G <= 0.0)
    nd = feas[non_dominated_mask(F[feas])]
    return nd[front_order(X[nd], F[nd])]


def update_archive(AX, AF, X, F):
    """The non-dominated set of an archive (``AX``, ``AF``) and new feasible points (``X``,
    ``F``), sorted by f1: ``(X, F)``."""
    X = np.vstack([AX, X])
    F = np.vstack([AF, F])
    keep = non_dominated_mask(F)
    X, F = X[keep], F[keep]
    # identical (X, F) rows would be counted twice; pymoo's duplicate elimination
    # prevents them, this guards a user evaluator fed identical rows
    if len(X):
        _, first = np.unique(np.hstack([X, F]), axis=0, return_index=True)
        X, F = X[np.sort(first)], F[np.sort(first)]
    o = front_order(X, F)
    return X[o], F[o]


def derive_ref(F):
    """Reference point from feasible F: ``F_max + 0.1 max(|F_max|, F_max - F_min)``."""
    hi, lo = F.max(axis=0), F.min(axis=0)
    margin = REF_MARGIN * np.maximum(np.abs(hi), hi - lo)
    margin[margin == 0.0] = 1.0
    return hi + margin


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
    if hasattr(run, "X") and hasattr(run, "F"):  # a TuningRun
        X, F = run.X, run.F
    else:
        try:
            X, F = run
        except (TypeError, ValueError) as err:
            raise ValueError("run: must be a TuningRun or a pair (X, F) of a front") from err
    X = np.asarray(X, dtype=float)
    F = objective_matrix("F", F, n_obj=2)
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
