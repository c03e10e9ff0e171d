# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     notebook_metadata_filter: kernelspec,jupytext
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.7
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---


# %% [markdown]
# # Lecture 5 — NSGA-II by hand
#
# **Aim.** The paper's stage 2 tunes the position PID with NSGA-II, a genetic algorithm
# for several objectives. Before we let pymoo run it on the motor (lecture 6), we take
# it apart: the seven steps of the paper's section III and the one slip in them; then
# the three steps that make NSGA-II what it is, done by hand on eight points and checked
# against pymoo's own code: non-dominated sorting, the crowding distance, and survival by
# rank and crowding; finally the hypervolume, the number that says how good a whole front
# is, and why the front of a population can lose some of it while the archive cannot.
#
# ## Learning goals
# After this lecture you can
# 1. name NSGA-II's seven steps as the paper lists them, say where each happens in
#    pymoo, and explain the paper's slip with `Q0` and `R0`;
# 2. decide by the definition whether one point dominates another, and sort a set of
#    points into non-dominated fronts by hand;
# 3. compute crowding distances, including the boundary rule the paper's equation
#    leaves out, and say why it matters;
# 4. carry out step 6, survival by rank and then crowding, and predict which points a
#    truncation drops;
# 5. compute a two-objective hypervolume by a sweep, and explain why an archive's
#    hypervolume never falls while a population front's can.
#
# **Time:** about 45 minutes.

# %%
import math

import numpy as np
from IPython.display import Markdown, display
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.population import Population
from pymoo.core.problem import Problem
from pymoo.indicators.hv import HV
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding
from pymoo.operators.survival.rank_and_crowding.metrics import calc_crowding_distance
from pymoo.problems import get_problem
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from bldc_course import plots
from bldc_course.pareto import hypervolume
from bldc_course.widgets import front_sort_panel

np.set_printoptions(precision=4, suppress=True)

# %% [markdown]
# ## 1. NSGA-II in seven steps (the paper's section III)
#
# NSGA-II (Deb et al., 2002) evolves a population of `N` candidates; for us a candidate
# is a gain set `[kp, ki, kd]` of the position PID, and `N = 10` in the paper. Its list,
# and where each step happens in pymoo's `NSGA2`:
#
# 1. *"P0: a set of `[kp, ki, kd]`"*: `N` points drawn uniformly in the search box
#    (`FloatRandomSampling`).
# 2. *"Q0 and R0 from P0 by crossover and mutation"*: the offspring `Q_t`, `N` children
#    of parents picked by binary tournament, recombined by simulated binary crossover and
#    perturbed by polynomial mutation (`TournamentSelection`, `SBX`, `PM`).
# 3. *"f1 = IAE, f2 = THD of torque"*: each child is evaluated; for us one closed-loop
#    simulation each (lecture 6).
# 4. *"non-dominated sorting of P0, Q0, R0"*: the union `R_t = P_t ∪ Q_t` (2N points) is
#    sorted into fronts `F1, F2, ...` (`NonDominatedSorting`).
# 5. *"crowding distance"*: how isolated each point is within its front
#    (`calc_crowding_distance`).
# 6. *"sort by rank, then crowding; truncate to the size of P0"*: the `N` survivors are
#    `P_{t+1}` (`RankAndCrowding`).
# 7. *"if the maximum number of iterations is reached, F1 is the result"*: after
#    `n_gen` generations, the first front of the last population.
#
# **The slip.** Step 2 makes *two* sets, `Q0` and `R0`, from `P0`. NSGA-II makes only the
# offspring `Q_t`; `R_t` is not bred at all, it is the *union* `P_t ∪ Q_t` of parents and
# children that steps 4-6 sort and cut back to `N`. This union is what makes NSGA-II
# *elitist*: a good parent survives unless `N` better points push it out, so the best
# front found can never be lost by an unlucky generation of children.
#
# We can watch this in pymoo. Its ask-and-tell interface hands us each generation's new
# candidates to evaluate ourselves. Here on ZDT1, a standard test problem with a known
# front (three variables, two objectives, evaluated in microseconds), with `N = 10`:

# %%
zdt1 = get_problem("zdt1", n_var=3)
N = 10
algorithm = NSGA2(pop_size=N)
algorithm.setup(zdt1, termination=("n_gen", 2), seed=1)

P0 = algorithm.ask()  # step 1: the initial population
algorithm.evaluator.eval(zdt1, P0)  # step 3 for it
algorithm.tell(infills=P0)
P_t = algorithm.pop.get("X").copy()  # the parents
F_parents = algorithm.pop.get("F").copy()

Q_t = algorithm.ask()  # step 2: N children
algorithm.evaluator.eval(zdt1, Q_t)
algorithm.tell(infills=Q_t)  # steps 4-6 on P_t ∪ Q_t
P_next = algorithm.pop.get("X")
from_parent = np.array([np.any(np.all(P_t == x, axis=1)) for x in P_next])
from_child = np.array([np.any(np.all(Q_t.get("X") == x, axis=1)) for x in P_next])
print(f"children made: {len(Q_t)}; survivors: {len(P_next)}, of which "
      f"{from_parent.sum()} parents and {from_child.sum()} children")  # fmt: skip

# %%
# Checks: step 2 makes N children, not 2N; every survivor comes from the union of parents
# and children (there is no third set R0), and the best parents survive (elitism).
assert len(Q_t) == N and len(P_next) == N
assert np.all(from_parent | from_child)
assert from_parent.any()

# %% [markdown]
# ## 2. Dominance
#
# All objectives are *minimised*. Point `a` **dominates** point `b` if `a` is no worse
# than `b` in every objective and strictly better in at least one. Two points equal in
# one objective can still dominate each other through the other one; two identical
# points do not dominate each other; and two points each better in a different objective
# do not dominate each other either: neither is better, they are a trade-off.
#
# Eight points `A..H`, plain numbers without units: think of them as the union `R_t` of
# four parents and four children, of which section 5 keeps six.


# %%
def dominates(a, b):
    """True if a is no worse than b in every objective and better in at least one."""
    a, b = np.asarray(a), np.asarray(b)
    return bool(np.all(a <= b) and np.any(a < b))


names = list("ABCDEFGH")
F_ex = np.array(
    [
        [3.0, 6.0],  # A
        [1.0, 8.0],  # B
        [7.0, 2.5],  # C
        [5.0, 7.0],  # D
        [2.0, 5.0],  # E
        [1.5, 9.5],  # F
        [6.0, 1.5],  # G
        [4.0, 5.5],  # H
    ]
)
n_ex = len(F_ex)
dom = np.array([[dominates(F_ex[p], F_ex[q]) for q in range(n_ex)] for p in range(n_ex)])
rows = ["| point | f1 | f2 | dominates (S_p) | dominated by (n_p) |", "|---|---|---|---|---|"]
for p in range(n_ex):
    S_p = ", ".join(names[q] for q in np.flatnonzero(dom[p])) or "-"
    rows.append(f"| {names[p]} | {F_ex[p, 0]:g} | {F_ex[p, 1]:g} | {S_p} | {dom[:, p].sum()} |")
display(Markdown("\n".join(rows)))

# %%
# Checks: dominance is a strict order: never mutual, never of a point over itself.
assert not np.any(dom & dom.T) and not np.any(np.diag(dom))
assert dominates([1, 2], [1, 3]) and not dominates([1, 2], [1, 2]) and not dominates([1, 3], [2, 2])

# %% [markdown]
# ## 3. Non-dominated sorting (step 4)
#
# Deb's *fast non-dominated sort* needs the two columns of the table: for every point
# `p` the set `S_p` of points it dominates and the count `n_p` of points that dominate
# it. The points with `n_p = 0` form the first front `F1`. Removing them lowers `n_q` of
# every `q` in their `S_p`; those that reach zero form `F2`; and so on until every point
# has a front. It costs `O(M N²)` comparisons for `M` objectives, as the paper says.


# %%
def fast_non_dominated_sort(F):
    """Fronts F1, F2, ... of the rows of F (index arrays, ascending), by Deb's algorithm."""
    n = len(F)
    S = [[q for q in range(n) if dominates(F[p], F[q])] for p in range(n)]  # S_p
    n_dom = np.array([sum(dominates(F[q], F[p]) for q in range(n)) for p in range(n)])  # n_p
    fronts = []
    current = [p for p in range(n) if n_dom[p] == 0]
    while current:
        fronts.append(np.array(sorted(current), dtype=int))
        following = []
        for p in current:
            for q in S[p]:
                n_dom[q] -= 1
                if n_dom[q] == 0:
                    following.append(q)
        current = following
    return fronts


fronts_hand = fast_non_dominated_sort(F_ex)
for k, front in enumerate(fronts_hand):
    print(f"F{k + 1}: " + ", ".join(names[i] for i in front))

# %% [markdown]
# pymoo's `NonDominatedSorting` (which calls the compiled `moocore` library) must give the
# same fronts, here and on sixty random sets, half of them coarse integers with many
# ties and duplicates, where a wrong `<` for `<=` would show at once.

# %%
fronts_pymoo = NonDominatedSorting().do(F_ex)
assert len(fronts_hand) == len(fronts_pymoo) == 3
for a, b in zip(fronts_hand, fronts_pymoo, strict=True):
    assert np.array_equal(a, np.sort(b))
assert [names[i] for i in fronts_hand[0]] == ["B", "E", "G"]


def random_points(rng, trial):
    """A random set of 1-29 points; odd trials coarse integers (ties and duplicates)."""
    n = int(rng.integers(1, 30))
    return rng.integers(0, 5, (n, 2)).astype(float) if trial % 2 else rng.random((n, 2))


rng = np.random.default_rng(0)
for trial in range(60):
    R = random_points(rng, trial)
    ours, theirs = fast_non_dominated_sort(R), NonDominatedSorting().do(R)
    assert len(ours) == len(theirs)
    assert all(np.array_equal(a, np.sort(b)) for a, b in zip(ours, theirs, strict=True))

# %% [markdown]
# ## 4. The crowding distance (step 5)
#
# Within a front, the paper's equation scores how isolated point `i` is: sort the front
# by one objective, take the gap between `i`'s two neighbours, normalise it by the
# front's range in that objective, and add over the objectives:
#
# $$ CD_i = \frac{|f_1^{(i+1)} - f_1^{(i-1)}|}{f_1^{max} - f_1^{min}}
#         + \frac{|f_2^{(i+1)} - f_2^{(i-1)}|}{f_2^{max} - f_2^{min}} $$
#
# The normalisation matters: our f1 (an IAE in rad s) spans a few thousandths on a
# front, f2 (a ratio) a few units; without it f2 alone would decide. And the equation
# says nothing about the two **end points** of each sort, which have only one
# neighbour. NSGA-II gives them an *infinite* distance, so that the extremes of a front
# always survive truncation: without that rule the front would shrink from its ends,
# generation by generation. pymoo does the same, and divides the sum by the number of
# objectives (a mean, which ranks the same). An objective without any spread on the
# front adds nothing (pymoo's rule; Deb's paper leaves the case open).


# %%
def crowding_distance(F):
    """The paper's crowding distance of the points of one front, inf at the ends."""
    n, m = F.shape
    cd = np.zeros(n)
    for k in range(m):
        order = np.argsort(F[:, k], kind="stable")
        f = F[order, k]
        span = f[-1] - f[0]
        if span == 0.0:
            continue
        cd[order[0]] = cd[order[-1]] = np.inf
        cd[order[1:-1]] += (f[2:] - f[:-2]) / span
    return cd


F2_idx = fronts_hand[1]
F2 = F_ex[F2_idx]
cd_F2 = crowding_distance(F2)
rows = ["| point | f1 | f2 | CD (paper's eq.) |", "|---|---|---|---|"]
for j in np.argsort(F2[:, 0]):
    rows.append(f"| {names[F2_idx[j]]} | {F2[j, 0]:g} | {F2[j, 1]:g} | {cd_F2[j]:.4g} |")
display(Markdown("\n".join(rows)))

# %% [markdown]
# By hand for `H = (4, 5.5)`: its neighbours in f1 are `A` (3) and `C` (7), the range of
# f1 on `F2` is `7 - 1.5 = 5.5`; in f2 its neighbours are `C` (2.5) and `A` (6), the range
# `9.5 - 2.5 = 7`. So `CD_H = 4/5.5 + 3.5/7 = 1.227`; for `A`, `2.5/5.5 + 4/7 = 1.026`.

# %%
# Checks: the hand values; the function against pymoo (times m = 2) on every front of the
# example and of sixty random sets with ties; and the ends are infinite.
H, A = F2_idx.tolist().index(7), F2_idx.tolist().index(0)
assert math.isclose(cd_F2[H], 4 / 5.5 + 3.5 / 7) and math.isclose(cd_F2[A], 2.5 / 5.5 + 4 / 7)
rng = np.random.default_rng(1)
sets = [F_ex] + [random_points(rng, trial) for trial in range(60)]
for R in sets:
    for front in fast_non_dominated_sort(R):
        ours, theirs = crowding_distance(R[front]), 2 * calc_crowding_distance(R[front])
        assert np.array_equal(np.isinf(ours), np.isinf(theirs))
        assert np.allclose(ours[np.isfinite(ours)], theirs[np.isfinite(theirs)], rtol=1e-12)
assert np.all(np.isinf(cd_F2[[np.argmin(F2[:, 0]), np.argmax(F2[:, 0])]]))

# %% [markdown]
# All eight points with their fronts and crowding distances (the figure the panel of
# section 7 redraws as you move the points); a front's staircase bounds the region it
# dominates.

# %%
rank_ex, cd_ex = np.zeros(n_ex, dtype=int), np.zeros(n_ex)
for k, front in enumerate(fronts_hand):
    rank_ex[front], cd_ex[front] = k + 1, crowding_distance(F_ex[front])
plots.ranked_points(F_ex, rank_ex, cd_ex, names=names, title="The eight points: fronts and CD")

# %% [markdown]
# ## 5. Survival (step 6)
#
# Keep `N = 6` of the eight. Fronts are taken whole, best first, while they fit: `F1`
# (3 points) fits. `F2` (4 points) does not: 3 places are left, so `F2` is sorted by
# crowding distance and its least isolated point is dropped. Both ends of `F2` have
# `CD = inf`; of the interior points `H` (1.227) is more isolated than `A` (1.026), so
# `A` goes. `F3 = {D}` is not reached at all.


# %%
def survive(F, n_keep):
    """Step 6: indices of the n_keep survivors, by rank, then crowding distance."""
    kept = []
    for front in fast_non_dominated_sort(F):
        room = n_keep - len(kept)
        if room <= 0:
            break
        if len(front) <= room:
            kept += list(front)
        else:
            cd = crowding_distance(F[front])
            kept += list(front[np.argsort(-cd, kind="stable")[:room]])
    return sorted(kept)


survivors_hand = survive(F_ex, 6)
print("survivors (by hand):", ", ".join(names[i] for i in survivors_hand))

pop = Population.new("F", F_ex, "index", np.arange(n_ex))
surv = RankAndCrowding().do(
    Problem(n_var=1, n_obj=2), pop, n_survive=6, random_state=np.random.default_rng(0)
)
kept_pymoo = sorted(int(i) for i in surv.get("index"))
print("survivors (pymoo RankAndCrowding):", ", ".join(names[i] for i in kept_pymoo))

# %%
# Check: step 6 by hand equals pymoo's survival; A (the most crowded) and D are dropped.
assert kept_pymoo == survivors_hand
assert names.index("A") not in kept_pymoo and names.index("D") not in kept_pymoo

# %% [markdown]
# The same steps 4-6 by hand on the ZDT1 generation of section 1: the union `R_t` of the
# ten parents and ten children, cut back to ten, must be the population pymoo kept.

# %%
R_t = np.vstack([F_parents, Q_t.get("F")])  # 2N points: parents and children
kept_zdt1 = survive(R_t, N)
assert len(R_t) == 2 * N
assert sorted(map(tuple, R_t[kept_zdt1])) == sorted(map(tuple, algorithm.pop.get("F"))), (
    "steps 4-6 by hand keep other points than pymoo"
)
print(f"by hand: {sum(i < N for i in kept_zdt1)} parents and {sum(i >= N for i in kept_zdt1)} "
      "children survive, as in pymoo")  # fmt: skip

# %% [markdown]
# *Study question.* Move `H` to `(3.2, 5.8)`, close to `A`. Which point of `F2` is
# dropped now, and why does it matter for the spread of the front that the two ends of
# `F2` are never candidates for dropping? (The panel in section 7 answers it.)
#
# ## 6. The hypervolume
#
# How good is a front as a whole? The **hypervolume** is the area that a set of points
# dominates, bounded by a reference point `r` worse than all of them. In two objectives
# it is a staircase of rectangles: sort the points by f1 and walk from left to right;
# each point that improves the best f2 so far adds `(r1 - f1) (best f2 - f2)`. Dominated
# points add nothing, so the set need not be a front. A larger hypervolume is better,
# and only a point that is not dominated can add to it: no dominated front can beat the
# front that dominates it. The number depends on `r`, so two fronts are compared only
# against one common reference point.


# %%
def hypervolume_sweep(F, ref):
    """Area dominated by the points F (n, 2) and bounded by ref (both minimised)."""
    P = F[np.all(F < ref, axis=1)]
    hv, best_f2 = 0.0, ref[1]
    for f1, f2 in P[np.lexsort((P[:, 1], P[:, 0]))]:
        if f2 < best_f2:
            hv += (ref[0] - f1) * (best_f2 - f2)
            best_f2 = f2
    return hv


ref = np.array([10.0, 10.0])
hv_F1 = hypervolume_sweep(F_ex[fronts_hand[0]], ref)
hv_all = hypervolume_sweep(F_ex, ref)
print(f"F1 = B, E, G: hypervolume {hv_F1:g}; all eight points: {hv_all:g}")

# %%
# Checks: by hand, B (1, 8) adds 9 x 2, E (2, 5) adds 8 x 3, G (6, 1.5) adds 4 x 3.5; the
# dominated points add nothing; pymoo's HV and the package's hypervolume (the one the
# tuning records every generation) agree.
assert hv_F1 == 9 * 2 + 8 * 3 + 4 * 3.5 == hv_all
assert math.isclose(HV(ref_point=ref)(F_ex), hv_F1, rel_tol=1e-12)
assert hypervolume(F_ex, ref) == hv_F1

# %% [markdown]
# **Archive and population front.** During a run two sets can be scored generation by
# generation: the **archive** of every non-dominated candidate evaluated so far, and
# the **population front**, the first front of the `N` survivors. The archive's
# hypervolume cannot fall: a point leaves the archive only when a new point dominates
# it, and that adds area. The population front's can: when more than `N` points are
# non-dominated, step 6 drops the most crowded of them even though no new point
# dominates it. Eight points on one front, `N = 6`:

# %%
F_line = np.array([[x, 8.0 / (1.0 + x)] for x in (0.0, 0.4, 0.5, 1.5, 3.0, 3.3, 5.0, 7.0)])
assert len(fast_non_dominated_sort(F_line)) == 1  # all eight non-dominated
kept_line = survive(F_line, 6)
ref_line = np.array([8.0, 9.0])
hv_before = hypervolume_sweep(F_line, ref_line)
hv_after = hypervolume_sweep(F_line[kept_line], ref_line)
print(f"dropped: points {sorted(set(range(8)) - set(kept_line))}; hypervolume "
      f"{hv_before:.4f} -> {hv_after:.4f}")  # fmt: skip

# %%
# Check: truncation alone lowers the population front's hypervolume; its ends are kept,
# and the two points dropped are the close pair at x = 3.0 and 3.3 (the text below).
assert hv_after < hv_before
assert 0 in kept_line and 7 in kept_line
assert sorted(set(range(8)) - set(kept_line)) == [4, 5]

# %% [markdown]
# The two points dropped are the close pair at `x = 3.0` and `3.3`, where the front is
# flat and both objectives change little from one to the other. The pair at `0.4` and
# `0.5` looks as close in f1 but lies where f2 falls steeply, so in f2 it is far apart:
# the crowding distance adds both objectives. Crowding keeps the front *spread*, at the
# price of some area.
# Lecture 6 plots both hypervolumes of the motor's run, generation by generation.
#
# ## 7. Dial it yourself
#
# The panel holds the eight points of sections 2-5. Move a point (its f1 and f2 sliders)
# and the fronts, the crowding distances and the survivors of step 6 follow; the slider
# `keep N` sets how many survive (hollow points are dropped). Try the study question of
# section 5, make two points equal in f1, or pull one point below and left of all others.
# Under the notebook test the panel is moved once from code.

# %%
panel = front_sort_panel(F_ex, names, n_keep=6)
assert panel.rank.tolist() == [
    1 + next(k for k, f in enumerate(fronts_hand) if i in f) for i in range(n_ex)
]
assert panel.survivors.tolist() == survivors_hand
moved = F_ex.copy()
moved[names.index("H")] = [3.2, 5.8]
panel.set_points(moved)
panel

# %% [markdown]
# ## 8. Summary
#
# * NSGA-II breeds `N` children `Q_t` from the parents `P_t`; the union `R_t = P_t ∪ Q_t`
#   is sorted and cut back to `N`. The paper's "Q0 and R0 from P0" is a slip: `R_t` is
#   not bred. The union makes the algorithm elitist.
# * `a` dominates `b` when it is no worse in every objective and better in one; the
#   fronts are peeled off by counting dominators (`n_p`) and dominated sets (`S_p`).
# * The crowding distance adds the normalised gaps between neighbours; the ends of each
#   front are infinite, a rule the paper's equation omits and without which the front
#   would shrink.
# * Survival takes whole fronts while they fit and splits the last by crowding.
# * The hypervolume measures a front against a reference point; an archive's never
#   falls, a population front's may, when truncation drops a crowded point.
#
# ## References
#
# * Vedadi et al. (the course's paper), Sec. III: the seven steps of NSGA-II and the
#   crowding-distance equation.
# * K. Deb, A. Pratap, S. Agarwal, T. Meyarivan, "A fast and elitist multiobjective
#   genetic algorithm: NSGA-II", *IEEE Trans. Evolutionary Computation* 6(2), 182-197,
#   2002: fast non-dominated sorting (Sec. III.A), crowding distance (III.B), the main
#   loop (III.C).
# * E. Zitzler, L. Thiele, "Multiobjective evolutionary algorithms: a comparative case
#   study and the strength Pareto approach", *IEEE TEC* 3(4), 1999: the hypervolume.
# * pymoo documentation (pymoo.org, version 0.6): `NSGA2`, `NonDominatedSorting`,
#   `RankAndCrowding`, the `HV` indicator, the ask-and-tell interface.
#
# **Next: Lecture 6 — The six-step front**: the same algorithm on the motor, written as
# pymoo's own `minimize` call.
#
# ## Exercises

# %% [raw]
# # BEGIN QUESTION
# name: l05_sort_front
# points: 2

# %% [markdown]
# **Exercise 5.1 -- sort a small front by hand.** The nine points below (two objectives,
# both minimised) are a population. Sort them into non-dominated fronts by hand and put
# the front of each point (1 = non-dominated, 2 = the next front, ...) in `my_ranks`, in
# the order of the rows. Watch the points that are equal in one objective.

# %%
EX_POINTS = np.array(
    [[2.0, 7.0], [3.0, 7.0], [1.0, 9.0], [4.0, 4.0], [4.0, 5.0], [6.0, 2.0], [5.0, 5.0],
     [7.0, 2.0], [3.0, 8.0]]
)  # fmt: skip

# %%
# BEGIN SOLUTION
# F1: (2, 7), (1, 9), (4, 4), (6, 2): no point is at least as good in both and better
# in one. (3, 7) is beaten by (2, 7), (4, 5) by (4, 4), (7, 2) by (6, 2): equal in one
# objective, worse in the other, so dominated. Without F1: (3, 7), (4, 5), (7, 2) are
# non-dominated: F2. Left: (5, 5) (beaten by (4, 5)) and (3, 8) (beaten by (3, 7)): F3.
my_ranks = [1, 2, 1, 1, 2, 1, 3, 2, 3]
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
r = np.asarray(my_ranks)
assert r.shape == (len(EX_POINTS),), f"give one rank per point: {len(EX_POINTS)} numbers"
assert np.all(r == np.round(r)) and r.min() == 1, "ranks are whole numbers from 1"
for i, p in enumerate(EX_POINTS):
    # the definition: q dominates p if q <= p in both objectives and q < p in one
    beaten_by = [j for j, q in enumerate(EX_POINTS) if np.all(q <= p) and np.any(q < p)]
    assert (r[i] == 1) == (not beaten_by), f"point {p}: rank 1 if and only if nothing dominates it"
    assert all(r[j] < r[i] for j in beaten_by), (
        f"point {p} has a dominator on its own or a later front"
    )
    assert r[i] == 1 or any(r[j] == r[i] - 1 for j in beaten_by), (
        f"point {p}: no point of the front just above dominates it; it belongs higher"
    )

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION

# %% [raw]
# # BEGIN QUESTION
# name: l05_crowding
# points: 2

# %% [markdown]
# **Exercise 5.2 -- crowding distance of a front.** Six solutions of a six-step front
# (f1 = IAE in rad s, f2 = torque distortion, dimensionless; the rows sorted by f1). Put
# the crowding distance of each row, by the paper's equation with NSGA-II's boundary
# rule (the sum over both objectives, not pymoo's mean), in `my_cd` (dimensionless; use
# `np.inf` where it is infinite).

# %%
EX_FRONT = np.array(
    [[0.16683, 4.526], [0.16686, 3.879], [0.16702, 3.397], [0.16733, 3.127], [0.16798, 3.013],
     [0.16964, 2.788]]
)  # fmt: skip

# %%
# BEGIN SOLUTION
f1, f2 = EX_FRONT[:, 0], EX_FRONT[:, 1]  # sorted by f1, so f2 falls
my_cd = np.full(len(EX_FRONT), np.inf)  # the two ends
for i in range(1, len(EX_FRONT) - 1):
    my_cd[i] = (f1[i + 1] - f1[i - 1]) / (f1[-1] - f1[0]) + (f2[i - 1] - f2[i + 1]) / (
        f2[0] - f2[-1]
    )
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
cd_given = np.asarray(my_cd, dtype=float)
assert cd_given.shape == (len(EX_FRONT),), f"give one distance per row: {len(EX_FRONT)} numbers"
assert np.isinf(cd_given[0]) and np.isinf(cd_given[-1]), "the two ends of the front are infinite"
assert np.all(np.isfinite(cd_given[1:-1])), "only the ends are infinite"
assert np.all(cd_given[1:-1] <= 2.0), "each normalised gap is at most 1: normalise by the range"

# %%
ref_cd = 2 * calc_crowding_distance(EX_FRONT)  # pymoo's mean, times the 2 objectives
assert np.allclose(cd_given[1:-1], ref_cd[1:-1], rtol=1e-6), (
    "the interior distances differ from the paper's equation (normalised gaps, summed)"
)

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION
