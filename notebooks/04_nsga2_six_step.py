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
# # Lecture 4 — NSGA-II, then the trapezoidal (six-step) front
#
# **Aim.** Take the paper's stage 2 apart: the position PID `[kp, ki, kd]` of the
# six-step cascade is tuned by NSGA-II for two objectives, the IAE of the position
# (f1) and the torque distortion (f2). First NSGA-II itself, worked by hand on eight
# points and checked against pymoo; then the search box from the linear analysis; then
# the run at the paper's settings (population 10), its front (the paper's Fig. 6), its
# hypervolume history, and three chosen solutions simulated again (Figs. 8 and 9).
# Finally we ask what the two objectives really measure in this model: f1 is pinned
# from below by the speed limit, and f2 turns out to be dominated not by commutation or
# PWM ripple but by the acceleration pulses of the motion itself.
#
# ## Learning goals
# After this lecture you can
#
# 1. name NSGA-II's seven steps as the paper lists them, say where each happens in
#    pymoo, and spot the paper's slip in step 2;
# 2. sort points into non-dominated fronts and compute crowding distances by hand,
#    and say what the paper's crowding-distance equation leaves out;
# 3. justify the search box of the position PID from the speed loop's bandwidth;
# 4. run the tuning, read an indexed Pareto front and a hypervolume history, and
#    explain why the archive's hypervolume never falls while the population's may;
# 5. choose boundary and knee solutions and check the paper's statements about them
#    against simulated responses;
# 6. derive the lower bound of the IAE that the speed limit sets, and find out, from a
#    torque spectrum, what dominates the "ripple" energy that f2 counts.

# %%
import functools
import math
from pathlib import Path

import numpy as np
from IPython.display import Markdown, display
from pymoo.core.population import Population
from pymoo.core.problem import Problem
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding
from pymoo.operators.survival.rank_and_crowding.metrics import calc_crowding_distance
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from bldc_course import (
    QUICK,
    DrivePars,
    LoopCfg,
    MotorPars,
    default_position_bounds,
    default_trajectory,
    plots,
    select_solutions,
    simulate,
    tune,
)
from bldc_course import objectives as obj
from bldc_course.pareto import crowding_distance, hypervolume, non_dominated_fronts
from bldc_course.runs import REPRODUCE_RTOL, tune_or_load
from bldc_course.trajectory import time_optimal_motion
from bldc_course.tuning import make_evaluator
from bldc_course.widgets import position_pid_panel

SCHEME = "six-step"
POP = 10  # the paper's population size
N_GEN = 4 if QUICK else 30  # generations (the initial population is generation 1)
SEED = 0
RESULTS = Path("results")  # git-ignored; runs are saved and reused, never overwritten
motor = MotorPars()  # the paper's motor: trapezoidal back-EMF, 7 pole pairs
trajectory = default_trajectory(seed=SEED)  # the tuning reference, 0.6 s
W_MAX = LoopCfg().w_max  # speed-reference limit of the position PID (rad/s)
np.set_printoptions(precision=5, suppress=True)

# %% [markdown]
# ## 1. NSGA-II in seven steps (the paper's section III)
#
# NSGA-II (Deb et al., 2002) evolves a population of `N` candidate gain sets. The
# paper's list, and where each step happens in pymoo's `NSGA2` as `bldc_course.tuning`
# drives it:
#
# 1. *"P0: a set of `[kp, ki, kd]`"*: `N` points uniform in the search box
#    (pymoo `FloatRandomSampling`).
# 2. *"Q0 and R0 from P0 by crossover and mutation"*: the offspring `Q_t`, `N`
#    children by binary tournament, SBX crossover and polynomial mutation
#    (`TournamentSelection`, `SBX`, `PM`).
# 3. *"f1 = IAE, f2 = THD of torque"*: one closed-loop simulation per child
#    (`PositionPIDProblem._evaluate`, one batched call per generation).
# 4. *"non-dominated sorting of P0, Q0, R0"*: fronts `F1, F2, ...` of the union
#    `R_t = P_t ∪ Q_t`, 2N points (`NonDominatedSorting`).
# 5. *"crowding distance"*: how isolated each point is within its front
#    (`calc_crowding_distance`).
# 6. *"sort by rank, then crowding; truncate to the size of P0"*: the survivors
#    `P_{t+1}` (`RankAndCrowding`).
# 7. *"if the maximum number of iterations is reached, F1 is the result"*: after
#    `n_gen` generations, the last population's first front.
#
# One slip in the paper: step 2 creates *two* sets `Q0` and `R0` from `P0`. In NSGA-II
# only the offspring `Q_t` is created; `R_t` is the *union* `P_t ∪ Q_t` of parents and
# children, which steps 4-6 sort and truncate back to `N`. This union is what makes
# NSGA-II elitist: a good parent survives unless `N` better points push it out.
#
# Steps 4-6 are the heart of it. We do them by hand on eight points.

# %% [markdown]
# ## 2. Worked example: non-dominated sorting
#
# Eight points `A..H` of a two-objective minimisation, plain numbers without units:
# think of them as the union `R_t` of parents and children, of which section 4 keeps
# six. Point `a` **dominates** `b` if `a` is no worse in both objectives and better in
# at least one.

# %%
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
dom = np.array(
    [
        [bool(np.all(F_ex[p] <= F_ex[q]) and np.any(F_ex[p] < F_ex[q])) for q in range(n_ex)]
        for p in range(n_ex)
    ]
)  # dom[p, q]: p dominates q
rows = ["| point | f1 | f2 | dominates (S_p) | dominated by (n_p) |", "|---|---|---|---|---|"]
for p in range(n_ex):
    S_p = ", ".join(names[q] for q in np.flatnonzero(dom[p])) or "-"
    rows.append(f"| {names[p]} | {F_ex[p, 0]:g} | {F_ex[p, 1]:g} | {S_p} | {dom[:, p].sum()} |")
display(Markdown("\n".join(rows)))

# %% [markdown]
# The fast non-dominated sort peels the table: the points with `n_p = 0` form `F1`.
# Removing them lowers `n_q` of every point they dominate; those that reach zero form
# `F2`, and so on.

# %%
n_p = dom.sum(axis=0).astype(int)
remaining = np.ones(n_ex, dtype=bool)
fronts_hand = []
while remaining.any():
    front = np.flatnonzero(remaining & (n_p == 0))
    fronts_hand.append(front)
    remaining[front] = False
    n_p = n_p - dom[front].sum(axis=0)
    n_p[~remaining] = -1  # removed points never come back
for k, front in enumerate(fronts_hand):
    print(f"F{k + 1}: " + ", ".join(names[i] for i in front))

# %%
# Checks: the hand peeling, bldc_course's readable version and pymoo's NonDominatedSorting
# (which calls moocore) give the same fronts.
fronts_pymoo = NonDominatedSorting().do(F_ex)
fronts_course = non_dominated_fronts(F_ex)
assert len(fronts_hand) == len(fronts_pymoo) == len(fronts_course) == 3
for a, b, c in zip(fronts_hand, fronts_pymoo, fronts_course, strict=True):
    assert np.array_equal(a, np.sort(b)) and np.array_equal(a, c)
assert [names[i] for i in fronts_hand[0]] == ["B", "E", "G"]

# %% [markdown]
# ## 3. Worked example: the crowding distance
#
# Within a front, the paper's equation scores how isolated point `i` is: sort the
# front by one objective, take the gap between its two neighbours, normalise by the
# front's range in that objective, and add over the objectives:
#
# $$ CD_i = \frac{|f_1^{(i+1)} - f_1^{(i-1)}|}{|f_1^{max} - f_1^{min}|}
#         + \frac{|f_2^{(i+1)} - f_2^{(i-1)}|}{|f_2^{max} - f_2^{min}|} $$
#
# The equation says nothing about the two **end points** of the sort, which have only
# one neighbour. NSGA-II gives them an *infinite* distance, so that the extremes of the
# front always survive truncation: without that rule the front would shrink from its
# ends generation by generation. pymoo does the same, and divides the sum by the number
# of objectives (a mean, which ranks the same).
#
# By hand, for the second front `F2 = {A, C, F, H}`:

# %%
F2_idx = fronts_hand[1]
F2 = F_ex[F2_idx]
order = np.argsort(F2[:, 0])  # sorted by f1; on a 2-D front f2 then falls
span = F2.max(axis=0) - F2.min(axis=0)
cd_hand = np.full(len(F2), np.inf)
for j in range(1, len(F2) - 1):  # interior points of the sort only
    prev, nxt = F2[order[j - 1]], F2[order[j + 1]]
    cd_hand[order[j]] = abs(nxt[0] - prev[0]) / span[0] + abs(nxt[1] - prev[1]) / span[1]
rows = ["| point | f1 | f2 | CD (paper's eq.) |", "|---|---|---|---|"]
for j in order:
    rows.append(f"| {names[F2_idx[j]]} | {F2[j, 0]:g} | {F2[j, 1]:g} | {cd_hand[j]:.4g} |")
display(Markdown("\n".join(rows)))

# %%
# Checks: the hand values against bldc_course (the paper's sum, with the boundary rule)
# and against pymoo (the same divided by m = 2), for every front of the example.
assert np.array_equal(crowding_distance(F2), cd_hand)
H, A = F2_idx.tolist().index(7), F2_idx.tolist().index(0)
assert math.isclose(cd_hand[H], 4 / 5.5 + 3.5 / 7) and math.isclose(cd_hand[A], 2.5 / 5.5 + 4 / 7)
for front in fronts_hand:
    ours, theirs = crowding_distance(F_ex[front], mean=True), calc_crowding_distance(F_ex[front])
    assert np.array_equal(np.isinf(ours), np.isinf(theirs))
    assert np.allclose(ours[np.isfinite(ours)], theirs[np.isfinite(theirs)], rtol=1e-12)

# %% [markdown]
# ## 4. Worked example: survival (step 6)
#
# Keep `N = 6` of the eight. `F1` (3 points) fits whole. `F2` (4 points) does not: only
# 3 places are left, so `F2` is sorted by crowding distance and its least isolated point
# is dropped. Both ends of `F2` have `CD = inf`; of the interior points, `H` (1.227) is
# more isolated than `A` (1.026), so `A` goes. `F3 = {D}` is not reached at all.

# %%
N_keep = 6
survivors_hand = list(fronts_hand[0])
for front in fronts_hand[1:]:
    room = N_keep - len(survivors_hand)
    if room <= 0:
        break
    if len(front) <= room:
        survivors_hand += list(front)
    else:
        cd = crowding_distance(F_ex[front])
        survivors_hand += list(front[np.argsort(-cd, kind="stable")[:room]])
print("survivors (by hand):", ", ".join(names[i] for i in sorted(survivors_hand)))

pop = Population.new("F", F_ex)
surv = RankAndCrowding().do(
    Problem(n_var=1, n_obj=2), pop, n_survive=N_keep, random_state=np.random.default_rng(0)
)
kept = sorted(names[int(np.flatnonzero(np.all(F_ex == f, axis=1))[0])] for f in surv.get("F"))
print("survivors (pymoo RankAndCrowding):", ", ".join(kept))

# %%
# Check: step 6 by hand equals pymoo's survival, and A (the most crowded point) is dropped.
assert kept == sorted(names[i] for i in survivors_hand)
assert "A" not in kept and "D" not in kept

# %% [markdown]
# *Study question.* Move `H` to `(3.2, 5.8)`, close to `A`. Which point of `F2` is
# dropped now, and why does it matter for the spread of the front that the two ends of
# `F2` are never candidates for dropping?

# %% [markdown]
# ## 5. The search box, from the linear analysis
#
# NSGA-II only searches where it is told to. `default_position_bounds` (in
# `bldc_course.design`) derives the box from the closed speed loop of the previous
# lecture, so that the outer loop stays a cascade: slower than the inner one.
#
# * Up to the speed bandwidth `w_s` the closed speed loop is `T_w ≈ 1` and the position
#   loop sees `P ≈ 1/s`; with a P controller it crosses over near `w = kp`. The box
#   puts the crossover at `w_c = w_s / 3` at most: `kp_max = 1 / |P(e^{j w_c Ts})|`.
# * The integral zero `ki / kp` stays below `w_c / 4`: `ki_max = kp_max w_c / 4`
#   (with `P ≈ 1/s` that is `kp² / 4`, the critically damped `s² + kp s + ki`).
# * The derivative feeds back a (filtered) speed; its loop part `kd D P` must stay well
#   below 1 up to and beyond `w_s`, or it would fight the speed loop:
#   `kd_max = (1/3) / max |D P|`.
#
# The lower bounds are 0. The box is a box: some corners (small `kp` with large `ki`, an
# undamped double integrator) are badly damped or unstable, and the objectives must
# penalise them rather than crash.

# %%
bounds = default_position_bounds(SCHEME, motor)
xl, xu = bounds.as_arrays()
print(f"speed-loop bandwidth       {bounds.speed_bandwidth_hz:8.1f} Hz")
print(f"position crossover at kp_max {bounds.crossover_hz:6.1f} Hz  (ratio {bounds.ratio:.3g})")
print(f"derivative filter Tf       {bounds.Tf * 1e6:8.1f} us")
for name, lo, hi, unit in zip(("kp", "ki", "kd"), xl, xu, ("1/s", "1/s^2", "-"), strict=True):
    print(f"{name}: {lo:g} .. {hi:.5g} {unit}")

# %%
# Checks: the box follows the rules above.
wc = 2 * math.pi * bounds.crossover_hz
assert math.isclose(bounds.crossover_hz, bounds.ratio * bounds.speed_bandwidth_hz, rel_tol=1e-12)
assert math.isclose(xu[1], xu[0] * wc / 4, rel_tol=1e-12)
assert np.all(xl == 0) and 0 < xu[2] <= 1
assert 0.5 < xu[0] / wc < 2  # P ~ 1/s near the crossover: kp_max is close to w_c

# %% [markdown]
# What the corners of the box do on the nonlinear simulation (one batched call, the
# same simulation the tuning uses):

# %%
corners = np.array(
    [[a, b, c] for a in (xl[0], xu[0]) for b in (xl[1], xu[1]) for c in (xl[2], xu[2])]
)
res_c = simulate(SCHEME, corners, motor=motor, trajectory=trajectory)
for g, f1, f2, failed in zip(
    corners,
    res_c.objectives["iae"],
    res_c.objectives["thd"],
    res_c.objectives["failed"],
    strict=True,
):
    tag = "FAILED: penalised" if failed else f"f1 = {f1:.4f} rad s, f2 = {f2:.3f}"
    print(f"kp = {g[0]:7.1f}, ki = {g[1]:9.4g}, kd = {g[2]:.3f}:  {tag}")

# %%
# Checks: every objective is finite, even for the failed corners (penalties, never NaN).
# Without kp the rotor does not move at all (failed: no torque, f2 undefined) or, with the
# integral alone, swings: a larger IAE than the stiff corners and more than twice their f2.
# (The pure-integral loop is nearly unstable; its exact numbers are fragile.)
iae_c, thd_c, failed_c = (res_c.objectives[k] for k in ("iae", "thd", "failed"))
assert np.all(np.isfinite(iae_c)) and np.all(np.isfinite(thd_c))
no_kp, stiff = corners[:, 0] == 0, corners[:, 0] == xu[0]
assert np.all(failed_c[no_kp & (corners[:, 1] == 0)]) and not np.any(failed_c[stiff])
swing = no_kp & (corners[:, 1] > 0)
assert np.all(iae_c[swing] > iae_c[stiff].max()) and np.all(thd_c[swing] > 2 * thd_c[stiff].max())

# %% [markdown]
# ## 6. Before the run: how small can f1 be?
#
# The position PID's output is a speed reference, clipped at `w_max = 100 rad/s`. After
# a reference step of size `d` the error can at best fall at `w_max`:
# `e(t) = |d| - w_max (t - t_i)` until it reaches zero. Its integral is a triangle,
#
# $$ \text{IAE}_i \ge \frac{d_i^2}{2\, w_{max}}, \qquad
#    f_1 \ge \sum_i \frac{d_i^2}{2\, w_{max}} . $$
#
# (The first move of the default trajectory is at `t = 0`, where the rotor starts at the
# reference, so it has `d = 0`.) The bound ignores the acceleration time and assumes no
# speed overshoot; no gains can beat it by more than that.

# %%
targets = np.asarray(trajectory.targets)
steps = np.diff(np.concatenate([[trajectory.reference(0.0)], targets]))
iae_floor = float(np.sum(steps**2) / (2 * W_MAX))
print("move sizes d_i (rad):", np.round(steps, 4))
print(f"IAE floor set by w_max = {W_MAX:g} rad/s: {iae_floor:.5f} rad s")

# %% [markdown]
# ## 7. The run: six-step, population 10
#
# `make_evaluator` wraps the simulation (switching inverter, the default trajectory,
# the speed PI of lecture 3) in the evaluator NSGA-II calls once per generation with the
# whole population. `tuned` below runs `tune` or, when a saved run with the same
# settings exists under `results/`, loads it: a saved run is never overwritten. Before a
# saved run is trusted, its two boundary solutions are simulated again; if the model has
# changed since, the numbers differ and a new run is made into a new folder.


# %%


# `tune_or_load` (in `bldc_course.tuning`) runs NSGA-II, or loads a saved run with the
# same settings whose front this model still reproduces; it never overwrites a run.
tuned = functools.partial(tune_or_load, results=RESULTS, prefix="quick-" if QUICK else "")
run, info = tuned("six-step", SCHEME, pop_size=POP, n_gen=N_GEN, seed=SEED)
how = "loaded from" if info["loaded"] else "tuned and saved to"
sec = "?" if info["seconds"] is None else f"{info['seconds']:.1f} s"
print(f"{how} {info['folder']}: {run.n_eval} evaluations, {N_GEN} generations, tuning took {sec}")
F, X = run.F, run.X
rows = [
    "| solution | kp (1/s) | ki (1/s²) | kd (-) | f1 = IAE (rad s) | f2 (-) |",
    "|---" * 6 + "|",
]
for i, (x, f) in enumerate(zip(X, F, strict=True)):
    rows.append(f"| {i + 1} | {x[0]:.1f} | {x[1]:.4g} | {x[2]:.3f} | {f[0]:.5f} | {f[1]:.3f} |")
display(Markdown("\n".join(rows)))

# %%
choices = select_solutions(run)
plots.pareto_front(run, choices=choices, title="Six-step: Pareto front (the paper's Fig. 6)")

# %%
# Checks: the front is finite and mutually non-dominated, sorted by f1; no failed
# candidate is on it; it respects the speed-limit floor of section 6 and lies within a
# few per cent of it.
assert len(F) >= 3 and np.all(np.isfinite(F)) and np.all(np.isfinite(X))
assert not any(
    np.all(F[j] <= F[i]) and np.any(F[j] < F[i]) for i in range(len(F)) for j in range(len(F))
)
assert np.all(np.diff(F[:, 0]) >= 0) and np.all(np.diff(F[:, 1]) <= 0)
assert np.all(F < obj.PENALTY_THD) and np.all((X >= xl) & (X <= xu))
assert iae_floor <= F[:, 0].min() <= 1.05 * iae_floor

# %% [markdown]
# The fast end of the front lies within a few per cent of the floor `sum d²/(2 w_max)`,
# on every run: there the IAE is decided by the speed limit, not by the gains. How far
# the slow end reaches is the run's: from a fraction of a per cent to some 60 % above the
# fast end over seeds (lecture 5 tabulates it), the far end being badly damped gains
# (section 10). What the gains decide is how the rotor *arrives*: braking late and hard
# (large `kp`: solution 1) or earlier and softer, and at the slow end with overshoot.
#
# ## 8. Hypervolume per generation
#
# The hypervolume is the area dominated by a set of points and bounded by a reference
# point (here derived once from the first generation, `1.1 F_max`). Two sets are
# tracked: the **archive** of every non-dominated candidate ever evaluated, and the
# **population front**, the first front of the `N` survivors. The archive's hypervolume
# cannot fall: a point leaves the archive only when a new point dominates it, which adds
# area. The population front can lose area: when more than `N` points are
# non-dominated, crowding truncation (step 6) throws out the most crowded one, even if
# no new point dominates it.

# %%
plots.hypervolume_history(run)

# %%
# Checks: the archive's hypervolume never decreases, and it is never below the
# population front's (the archive holds every point the population ever had).
hv_a, hv_p = run.hv_archive, run.hv_population
assert np.all(np.diff(hv_a) >= 0)
assert np.all(hv_a >= hv_p - 1e-12)
assert math.isclose(hv_a[-1], hypervolume(run.archive_F, run.ref_point), rel_tol=1e-12)
print(f"population-front dips: {int(np.sum(np.diff(hv_p) < 0))} of {len(hv_p) - 1} generations")
print(f"archive: {len(run.archive_F)} points, final front: {len(F)} points")

# %% [markdown]
# ## 9. Same seed, same front
#
# NSGA-II is random, but pymoo draws every random number from one generator seeded by
# `seed`, and the simulation is deterministic. A tiny run (population 6, 3 generations,
# a 0.3 s trajectory) twice with the same seed must give the same front to the bit,
# and a different seed a different one.

# %%
tiny_eval = make_evaluator(SCHEME, trajectory=default_trajectory(duration=0.3))
tiny = [tune(tiny_eval, bounds, pop_size=6, n_gen=3, seed=s, progress=False) for s in (7, 7, 8)]

# %%
assert np.array_equal(tiny[0].X, tiny[1].X) and np.array_equal(tiny[0].F, tiny[1].F)
assert np.array_equal(tiny[0].eval_X, tiny[1].eval_X)
assert not np.array_equal(tiny[0].eval_X, tiny[2].eval_X)

# %% [markdown]
# ## 10. Three solutions: the boundaries and the knee (Figs. 8 and 9)
#
# The paper picks the two boundary solutions and a knee from Fig. 6 "due to the narrow
# spread of both fitness values". `select_solutions` does the same: smallest f1
# (solution 1), smallest f2 (solution `m`) and the knee, found by pymoo's
# `HighTradeoffPoints` on the normalised front. We simulate them again with the
# evaluator's settings; the objectives must come out as the front says (to the bit for a
# run made now, to `REPRODUCE_RTOL` for one loaded from `results/`).

# %%
keys = ("min_f1", "knee", "min_f2")
for k in keys:
    c = choices[k]
    print(
        f"{k:7s} solution {c.index + 1}: gains {np.round(c.gains, 4)}, objectives "
        f"{np.round(c.objectives, 5)}  ({c.method})"
    )
G3 = np.array([choices[k].gains for k in keys])
labels3 = [f"solution {choices[k].index + 1} ({k})" for k in keys]
res3 = simulate(SCHEME, G3, motor=motor, trajectory=trajectory)
F3 = np.array([choices[k].objectives for k in keys])
assert np.allclose(res3.objectives["iae"], F3[:, 0], rtol=REPRODUCE_RTOL, atol=0.0)
assert np.allclose(res3.objectives["thd"], F3[:, 1], rtol=REPRODUCE_RTOL, atol=0.0)

# %%
plots.position_responses(res3, labels3, title="Six-step: tracked position (the paper's Fig. 8)")

# %%
plots.torque_profiles(
    res3, labels3, f_cut=obj.F_CUT_DEFAULT, title="Six-step: torque profiles (the paper's Fig. 9)"
)

# %% [markdown]
# The black line in each torque panel is the part of the torque at or below the cutoff
# of f2 (50 Hz): what f2 counts as *demanded* torque. Everything around it counts as
# ripple.
#
# To compare the responses with the paper's words we measure, for every move after the
# first: the settling time (the error stays inside 2 % of the move, at least 1 mrad), the
# overshoot (% of the move), and the error just before the next move; and the error at
# the end of the final 0.2 s hold (`final_error`).


# %%


metrics = [obj.move_metrics(res3.t, res3.theta_m[k], trajectory) for k in range(len(keys))]
rows = [
    "| solution | mean settling time (ms) | max overshoot (%) | max error before next move "
    "(rad) | final error (rad) |",
    "|---|---|---|---|---|",
]
for lab, m, fe in zip(labels3, metrics, res3.objectives["final_error"], strict=True):
    rows.append(
        f"| {lab} | {1e3 * np.nanmean(m[:, 0]):.1f} | {np.max(m[:, 1]):.1f} | "
        f"{np.max(m[:, 2]):.2e} | {fe:.2e} |"
    )
display(Markdown("\n".join(rows)))

# %% [markdown]
# What the paper says about Figs. 8 and 9, and how to test it on this model. A front is
# one NSGA-II run: which gains sit at its ends moves from run to run (lecture 5 measures
# how much over seeds), so the verdicts below are computed from the three solutions of
# the run in front of you, and only what holds for any front is asserted.
#
# * *"Solution 1, with its faster response, is well-suited for ... quick positioning."*
#   Solution 1 (min f1) settles no slower than the min-f2 solution: **holds** (on all ten
#   runs of the study below; f1 rewards a quick arrival).
# * *"Solution 6, which exhibits the lowest steady-state error, is ideal for precision
#   instruments."* See the next point: the steady-state error is not what the end of the
#   front is chosen by. Solution 1 ends the final hold within 1 mrad on all ten runs of
#   the study.
# * *"Similarities between Solutions 1 and 6, with Solution 6 exhibiting slightly improved
#   damping after the transition."* With a speed loop much faster than the position
#   loop, the position loop is second order, `(1 + kd) s² + kp s + ki`, with damping ratio
#   `ζ = kp / (2 sqrt(ki (1 + kd)))`: below 1 it overshoots and rings. The cell below
#   computes ζ and the overshoot of the three solutions and says which way this run
#   goes; the study after it repeats this on ten runs of the search (seeds 0-9). In
#   every one the min-f2 end is the less damped of the two, with ζ well below 1 against
#   about 1 or more for solution 1, and it overshoots far more; in about half of them its
#   error at the end of the final hold is still above 10 µrad. Its torque keeps
#   oscillating where solution 1's is a short braking pulse, yet it has the lowest
#   f2 (section 11 shows why). **Refuted**, and with it the "lowest steady-state
#   error": the error at the end of a hold is the integrator's business, and the least
#   damped solution is the one most likely still to be moving.

# %%
settle = np.array([np.nanmean(m[:, 0]) for m in metrics])
overshoot = np.array([np.max(m[:, 1]) for m in metrics])
final_err = np.asarray(res3.objectives["final_error"])
kp3, ki3, kd3 = G3.T
zeta = kp3 / (2 * np.sqrt(ki3 * (1 + kd3)))  # damping of (1 + kd) s^2 + kp s + ki
for lab, z, o, st_, fe in zip(labels3, zeta, overshoot, settle, final_err, strict=True):
    print(
        f"{lab:22s} zeta = {z:.2f}, max overshoot {o:5.1f} %, mean settling "
        f"{1e3 * st_:.1f} ms, final error {fe:.1e} rad"
    )
print(
    "the paper's 'improved damping' of the min-f2 solution:",
    "holds in this run" if zeta[2] > zeta[0] else "refuted in this run",
)
# Checks on this run (the study below makes them on ten): the fastest-arriving solution
# settles no slower than the softest one (a solution that never settles counts as
# infinitely slow) and ends the hold within 1 mrad; solution m is the less damped of
# the two (smaller ζ) and overshoots more.
settle_ = np.where(np.isnan(settle), np.inf, settle)
assert settle_[0] <= settle_[2]
assert final_err[0] < 1e-3
if not QUICK:  # the full run's front
    assert zeta[2] < zeta[0] and overshoot[2] > overshoot[0]

# %% [markdown]
# ### The same on ten runs
#
# One front is one draw (lecture 5 measures how much), so the verdicts above are checked
# on ten runs of this search, seeds 0-9 (saved and loaded like the first; a run takes
# about half a second): per run, the damping ratio ζ, the largest overshoot and the error
# at the end of the final hold of the front's two ends, and how the torque energies
# change from the knee to the min-f2 end.

# %%
EDGES = [0.0, 50.0, 500.0, 2000.0, 5e4]  # torque bands (Hz), for section 11 as well


def bands_of(res, k):
    """obj.torque_band_energies of candidate k of a simulation (its first sample is not a bin)."""
    fs = 1.0 / (res.t[1] - res.t[0])
    return obj.torque_band_energies(res.torque_mean[k, 1:], res.torque_sq_mean[k, 1:], fs, EDGES)


STUDY_SEEDS = (SEED, 1) if QUICK else tuple(range(10))
study = []  # per seed: zeta, overshoot (%), settling (s), final error (rad), E_low, E_high
for sd in STUDY_SEEDS:
    r_sd = run if sd == SEED else tuned(f"six-step-seed{sd}", SCHEME, pop_size=POP,
                                        n_gen=N_GEN, seed=sd)[0]  # fmt: skip
    ch = select_solutions(r_sd)
    G = np.array([ch[k].gains for k in keys])  # min f1, knee, min f2
    res_sd = simulate(SCHEME, G, motor=motor, trajectory=trajectory)
    m_sd = [obj.move_metrics(res_sd.t, res_sd.theta_m[k], trajectory) for k in range(len(keys))]
    st_sd = np.array([np.nanmean(m[:, 0]) for m in m_sd])
    b_sd = np.array([bands_of(res_sd, k) for k in range(len(keys))])
    study.append(
        dict(
            zeta=G[:, 0] / (2 * np.sqrt(G[:, 1] * (1 + G[:, 2]))),
            overshoot=np.array([np.max(m[:, 1]) for m in m_sd]),
            settle=np.where(np.isnan(st_sd), np.inf, st_sd),
            final=np.asarray(res_sd.objectives["final_error"]),
            E_lo=b_sd[:, 0],
            E_hi=b_sd[:, 1:].sum(axis=1),
        )
    )
rows = [
    "| seed | ζ: min f1, min f2 | max overshoot (%): min f1, min f2 | final error of min f2 "
    "(µrad) | knee -> min f2: E_low, E_high |",
    "|---" * 5 + "|",
]
for sd, q in zip(STUDY_SEEDS, study, strict=True):
    rows.append(
        f"| {sd} | {q['zeta'][0]:.2f}, {q['zeta'][2]:.2f} | {q['overshoot'][0]:.0f}, "
        f"{q['overshoot'][2]:.0f} | {1e6 * q['final'][2]:.1f} | "
        f"x {q['E_lo'][2] / q['E_lo'][1]:.2f}, x {q['E_hi'][2] / q['E_hi'][1]:.2f} |"
    )
display(Markdown("\n".join(rows)))
col = {k: np.array([q[k] for q in study]) for k in study[0]}  # (run, solution) per figure
n_runs = len(study)
print(
    f"min-f2 end less damped than solution 1 in {np.sum(col['zeta'][:, 2] < col['zeta'][:, 0])}"
    f" of {n_runs} runs (ζ {col['zeta'][:, 2].min():.2f}-{col['zeta'][:, 2].max():.2f} "
    f"against {col['zeta'][:, 0].min():.2f}-{col['zeta'][:, 0].max():.2f}); overshoot "
    f"{col['overshoot'][:, 2].min():.0f}-{col['overshoot'][:, 2].max():.0f} % against "
    f"{col['overshoot'][:, 0].min():.0f}-{col['overshoot'][:, 0].max():.0f} %; final error "
    f"above 10 µrad in {np.sum(col['final'][:, 2] > 1e-5)} of {n_runs}; from the knee to the "
    f"min-f2 end E_low grew and E_high shrank in "
    f"{np.sum((col['E_lo'][:, 2] > col['E_lo'][:, 1]) & (col['E_hi'][:, 2] < col['E_hi'][:, 1]))}"
    f" of {n_runs}"
)

# %%
# Checks on every run of the study (the verdicts above): solution 1 settles no slower than
# the min-f2 end and ends the hold within 1 mrad; the min-f2 end is the less damped and
# overshoots more, and has more torque energy below 50 Hz than solution 1.
if not QUICK:
    assert np.all(col["settle"][:, 0] <= col["settle"][:, 2])
    assert np.all(col["final"][:, 0] < 1e-3)
    assert np.all(col["zeta"][:, 2] < col["zeta"][:, 0])
    assert np.all(col["overshoot"][:, 2] > col["overshoot"][:, 0])
    assert np.all(col["E_lo"][:, 2] > col["E_lo"][:, 0])

# %% [markdown]
# ## 11. What f2 measures here: where the torque's energy lies
#
# f2 is `sqrt(E_high / E_low)`: the torque energy above 50 Hz over that below
# (`objectives.torque_distortion`, the paper's "THD of the torque" made precise for a
# torque that has no fundamental). The values on the front, mostly above 1 (the table
# below), say that more energy lies above 50 Hz than below. Is that ripple: commutation
# (at `6 p w / 2 pi` = 668 Hz at 100 rad/s), PWM (20 kHz), speed-loop ringing? We split
# the energy of the three solutions into bands. The torque is simulated again with 10 µs
# bins (`dt_out = 1e-5`) so that the bins resolve the PWM; the energy *inside* the bins
# (above 50 kHz) comes from the exact bin means of torque².

# %%
res3f = simulate(SCHEME, G3, motor=motor, trajectory=trajectory, dt_out=1e-5)
bands3 = np.array([bands_of(res3f, k) for k in range(len(keys))])
f2_bands = np.sqrt(bands3[:, 1:].sum(axis=1) / bands3[:, 0])
print("f2 from the bands:", np.round(f2_bands, 4), " f2 of simulate:", res3f.objectives["thd"])
f_comm = 6 * motor.p * W_MAX / (2 * math.pi)
plots.torque_spectrum(
    res3f,
    labels3,
    f_cut=obj.F_CUT_DEFAULT,
    marks={f"commutation at w_max: {f_comm:.0f} Hz": f_comm, "PWM 20 kHz": 2e4},
)

# %%
# Check: the band split reproduces the package's f2 (the same definition, here at 10 us
# bins; f2 does not depend on the output rate to within 0.1 %).
assert np.allclose(f2_bands, res3f.objectives["thd"], rtol=1e-3)
assert np.allclose(res3f.objectives["thd"], res3.objectives["thd"], rtol=1e-2)

# %% [markdown]
# Almost all the energy above 50 Hz lies between 50 Hz and 2 kHz, far below the PWM; the
# 50-500 Hz and 500-2000 Hz bands are of the same size. These bands hold the
# acceleration and braking pulses of each move: the speed reference jumps to `w_max`,
# the speed loop applies the full torque for about a millisecond, and again to brake. A
# pulse of a millisecond spreads its energy up to about a kilohertz, right over the
# commutation ripple at speed (668 Hz at `w_max`), so the spectrum alone cannot tell the
# two apart. Two experiments separate motion from ripple.
#
# 1. **No PWM.** The duty-averaged inverter (`inverter="average"`) removes the PWM
#    ripple and the switching-level commutation transients.
# 2. **No ripple at all.** The fastest motion the drive allows
#    (`trajectory.time_optimal_motion`): each move at full duty up the drive's
#    torque-speed line (from the stall torque `ke Vdc / R` at rest to 22 mN m at
#    `w_max`), a cruise at `w_max`, and full reverse duty to stop on the target. Its
#    torque has no ripple of any kind. Its f2 is computed with the same function, once
#    with the torque stepping as the averaged drive's steady state would (the inductance
#    neglected), once through the lag of the line current (`Ls / R` = 164 us), which is
#    as fast as a real current can follow.

# %%
drive_limits = dict(w_max=W_MAX, duty_max=LoopCfg().duty_max)
t_i, pos_i, T_i = time_optimal_motion(trajectory, motor, DrivePars(), **drive_limits)
_, _, T_il = time_optimal_motion(trajectory, motor, DrivePars(), **drive_limits, current_lag=True)
f2_ideal, f2_ideal_lag = (
    obj.torque_distortion(x.reshape(-1, 10).mean(axis=1), 1e4)  # 100 us bins, as tuning's
    for x in (T_i, T_il)
)
iae_ideal = obj.iae(t_i, trajectory.reference(t_i), pos_i)
res_avg = simulate(
    SCHEME, G3[:1], motor=motor, trajectory=trajectory, inverter="average", dt_out=1e-5
)
bands_avg = bands_of(res_avg, 0)
# 10 us samples of a piecewise-smooth torque
ideal_bands = obj.torque_band_energies(T_il, T_il**2, 1e5, EDGES)
print(
    f"fastest ripple-free motion: f1 = {iae_ideal:.5f} rad s, f2 = {f2_ideal:.3f} "
    f"({f2_ideal_lag:.3f} with the current's lag); the front: f1 from {F[:, 0].min():.5f} "
    f"rad s, f2 {F[:, 1].min():.3f} .. {F[:, 1].max():.3f}"
)
print(
    f"solution 1, averaged inverter: f2 = {res_avg.objectives['thd'][0]:.3f} "
    f"(switching: {res3.objectives['thd'][0]:.3f})"
)
plots.energy_bands(
    {
        labels3[0]: bands3[0],
        labels3[1]: bands3[1],
        labels3[2]: bands3[2],
        f"{labels3[0]}, averaged inverter": bands_avg,
        "fastest motion, no ripple (current's lag)": ideal_bands,
    },
    EDGES,
    title="Torque energy per band: what f2 puts above and below 50 Hz",
)

# %%
# Checks: (1) for solution 1 the 50 Hz-2 kHz bands (motion pulses and commutation) hold
# ten times the energy of the PWM band and the in-bin energy together; (2) removing the
# PWM changes f2 by less than 20 %; (3) a torque without any ripple, and tracking better
# than any solution, has f2 > 1, above the front's low end even with the current's lag:
# f2 cannot tell ripple from a decisive move; (4) the lag, which smooths the edges,
# lowers it.
b1 = bands3[0]
assert b1[1] + b1[2] > 10 * (b1[3] + b1[4])
assert abs(res_avg.objectives["thd"][0] / res3.objectives["thd"][0] - 1) < 0.2
assert iae_ideal < F[:, 0].min()
assert f2_ideal > f2_ideal_lag > max(1.0, F[:, 1].min())
assert (round(f2_ideal_lag, 1), round(f2_ideal, 1)) == (3.9, 4.8)  # as the text says
if not QUICK:  # the bands against solution 1 of the converged front, as the text says
    assert ideal_bands[1] > b1[1] and ideal_bands[2] < 0.6 * b1[2]

# %% [markdown]
# Without PWM (the averaged inverter) the energy above 2 kHz is gone, yet f2 of solution 1
# changes by less than a fifth (checked above; the 500-2000 Hz band even grows a little,
# the averaged drive commutates a little harder). The fastest ripple-free motion tracks
# better than every solution of the front (its f1 is lower: it needs no loop to get
# there) and has as much energy as solution 1 between 50 and 500 Hz, where most of f2's
# high band lies; only above 500 Hz does the current's lag take about half of it away.
# Its f2, 3.9 with the lag and 4.8 without, is as high as the front's fast end. So the
# f2 of this model is, to first order, a measure of how *impulsive the motion's own
# torque* is, and only to second order of ripple: a motion with no ripple at all, and
# the best tracking, scores among the worst.
# Along the front, f2 falls mostly because the solutions brake more softly, which moves
# braking torque from above 50 Hz to below it, and partly because the slower solutions
# ring: a 30-50 Hz oscillation of the position needs torque below 50 Hz, which f2 counts
# as *demanded*. The table shows both energies, not only their ratio.

# %%
res_front = simulate(SCHEME, X, motor=motor, trajectory=trajectory)
E_lo, E_hi = [], []
for k in range(len(X)):
    b = bands_of(res_front, k)
    E_lo.append(b[0])
    E_hi.append(b[1:].sum())
E_lo, E_hi = np.array(E_lo), np.array(E_hi)
rows = [
    "| solution | f1 (rad s) | f2 (-) | E_low (µN² m² s) | E_high (µN² m² s) |",
    "|---" * 5 + "|",
]
for i in range(len(X)):
    rows.append(
        f"| {i + 1} | {F[i, 0]:.5f} | {F[i, 1]:.3f} | {1e6 * E_lo[i]:.3f} | {1e6 * E_hi[i]:.2f} |"
    )
display(Markdown("\n".join(rows)))

# %%
# Checks: the bands give the front's f2; the min-f2 end has more low-band energy than
# solution 1 (as on every run of the study in section 10). From the knee to the min-f2
# end the split between the two effects is the run's: E_low grew and E_high shrank on
# some runs of the study, on the others not both (its table).
assert np.allclose(np.sqrt(E_hi / E_lo), F[:, 1], rtol=1e-6)
assert E_lo[-1] > E_lo[0]
i_knee = choices["knee"].index
print(
    f"knee -> min f2: E_low x {E_lo[-1] / E_lo[i_knee]:.2f}, E_high x {E_hi[-1] / E_hi[i_knee]:.2f}"
)

# %% [markdown]
# What this means for the paper's claims: a lower f2 is not necessarily a smoother torque.
# On this model and this trajectory (step references, `w_max = 100 rad/s`) the measure
# rewards soft braking and, at the slow end of the front, badly damped ringing. Lecture 5
# compares the schemes on f2 *and* on the ripple itself.
#
# *Study questions.*
# 1. Simulate solution 1 with `f_cut=500.0` (an argument of `simulate`): the braking
#    pulses then count as demanded torque. How do f2 and the ranking of the three
#    solutions change, and which cutoff would you defend?
# 2. The floor of section 6 scales as `1/w_max`. What would raising `w_max` to 120 rad/s
#    cost in terms of the six-step drive (its no-load speed is 127.6 rad/s at 12 V)?

# %% [markdown]
# ## 12. Dial it yourself
#
# The panel simulates the six-step cascade with the gains on the sliders (on release)
# and draws the response and where the candidate lands against the front. The menu
# loads a solution of the front. Under the notebook test the panel is updated once from
# code.

# %%
panel = position_pid_panel(SCHEME, run, motor=motor, trajectory=trajectory)
panel.set_gains(choices["knee"].gains)
assert math.isclose(panel.result.objectives["iae"], choices["knee"].objectives[0], rel_tol=1e-9)
panel

# %% [markdown]
# ## 13. Summary
#
# * NSGA-II: offspring by tournament, SBX and mutation; parents and children together
#   sorted into fronts and truncated by rank, then crowding distance, whose boundary
#   points are infinite (the paper's equation omits this rule).
# * The search box comes from the speed loop: crossover at a third of its bandwidth.
# * The speed limit sets a floor `sum d²/(2 w_max)` under f1, a few per cent below the
#   front's fastest solution; how far the front reaches beyond it is the run's.
# * The torque energy above 50 Hz is mostly the motion's acceleration pulses, not
#   commutation or PWM ripple; the fastest motion the drive allows, with no ripple at
#   all, has an f2 as high as the front's fast end. The min-f2 end is the less damped one (smaller
#   `ζ = kp / (2 sqrt(ki (1 + kd)))`, more overshoot, on every run of the seed study):
#   the paper's "lowest steady-state error" and "improved damping" for it do not hold.
#
# ## Exercise: move the floor
#
# Lower the speed limit to `w_max = 80 rad/s`. Predict the smallest IAE any gains can
# reach on the default trajectory and put it (rad s) in `my_floor`. The check simulates
# solution 1 of the front with that limit and passes when the simulated f1 is at least
# your prediction (to 0.1 %) and no more than 2 % above it.

# %%
# modify here: your predicted IAE floor (rad s) for w_max = 80 rad/s
my_floor = None

# %%
if my_floor is None:
    print("Exercise not attempted yet: set my_floor above (rad s). Hint: section 6.")
else:
    ex = simulate(SCHEME, X[0], motor=motor, trajectory=trajectory, loop=LoopCfg(w_max=80.0))
    f1_ex = float(ex.objectives["iae"])
    print(f"simulated f1 = {f1_ex:.5f} rad s, your floor = {my_floor:.5f} rad s")
    assert f1_ex >= 0.999 * my_floor, "the simulation beats your floor: it is too high"
    assert f1_ex <= 1.02 * my_floor, "more than 2 % below the simulation: the floor is too low"
    print("Check passed.")
