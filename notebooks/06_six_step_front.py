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
# # Lecture 6 — The six-step front
#
# **Aim.** Run the paper's stage 2 on the six-step drive: NSGA-II tunes the position PID
# `[kp, ki, kd]` for two objectives, the IAE of the position (f1) and the torque
# distortion (f2), written as pymoo's own `minimize` call on a `Problem` that simulates
# the switching drive, in a search box taken from the linear analysis. We compute how
# small f1 can possibly be, read the front (the paper's Fig. 6), its hypervolume, the
# boundary and knee solutions (Figs. 8 and 9), correct a common reading of the cascade's
# integrators, ask what f2 really measures, and give the front's features as ranges over
# ten seeds, since one run is one draw of a random search.
#
# ## Learning goals
# After this lecture you can
# 1. write an NSGA-II tuning as pymoo's `minimize` call around a simulation, with a
#    callback that records what each generation did;
# 2. justify the search box of the position PID from the speed loop's bandwidth;
# 3. derive the lower bound `sum d²/(2 w_max)` that the speed limit sets on f1, and use
#    it to read how wide a front really is;
# 4. pick boundary and knee solutions of a front and test the paper's statements about
#    them on simulated responses;
# 5. explain which integrator of the cascade rejects a constant load, and why;
# 6. say, from a split of the torque's energy into bands, what f2 measures on this
#    model, and report a result of a random search as a range over seeds.
#
# **Time:** about 45 minutes.

# %%
import inspect
import math
from types import SimpleNamespace

import numpy as np
from IPython.display import Markdown, display
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.callback import Callback
from pymoo.indicators.hv import HV
from pymoo.optimize import minimize
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from bldc_course import (
    QUICK,
    DrivePars,
    LoopCfg,
    MotorPars,
    default_gains,
    default_position_bounds,
    default_trajectory,
    plots,
    select_solutions,
    simulate,
    tune,
)
from bldc_course import objectives as obj
from bldc_course.trajectory import time_optimal_motion
from bldc_course.tuning import PositionPIDProblem, make_evaluator
from bldc_course.widgets import position_pid_panel

SCHEME = "six-step"
POP = 10  # the paper's population size
N_GEN = 4 if QUICK else 30  # generations (the initial population is generation 1)
SEED = 0
motor = MotorPars()  # the paper's motor: trapezoidal back-EMF, 7 pole pairs
trajectory = default_trajectory(seed=SEED)  # the tuning reference: five steps in 0.6 s
W_MAX = LoopCfg().w_max  # speed-reference limit of the position PID (rad/s)
np.set_printoptions(precision=5, suppress=True)

# %% [markdown]
# ## 1. The problem: one simulation per candidate
#
# Each candidate is a gain set; its two objectives come from a closed-loop simulation of
# the six-step cascade (switching inverter, the speed PI of lecture 4, the position PID
# under test) tracking the reference `trajectory`:
#
# * **f1** = IAE = `∫ |θ_ref - θ| dt` over the 0.6 s run (rad s);
# * **f2** = the torque distortion `sqrt(E_high / E_low)`: the torque's energy above
#   50 Hz over that below (dimensionless), the paper's "THD of the torque" made precise
#   for a torque that has no fundamental (section 9 asks what it measures).
#
# `make_evaluator` prepares that simulation once and returns a function `X -> (f1, f2,
# failed)` for a whole population (one batched call). `PositionPIDProblem` wraps it as a
# pymoo `Problem`: three variables, two objectives, one constraint. A candidate whose
# simulation fails gets finite penalty objectives and `G = +1`, so pymoo ranks it after
# every feasible one instead of letting a NaN spoil the sorting:

# %%
print(inspect.getsource(PositionPIDProblem._evaluate))

# %% [markdown]
# ## 2. The search box, from the linear analysis
#
# `default_position_bounds` derives the box from the closed speed loop of lecture 4, so
# that the outer loop stays slower than the inner one:
#
# * Up to the speed bandwidth `w_s` the closed speed loop is `T_w ≈ 1` and the position
#   loop sees `P ≈ 1/s`; with a P controller it crosses over near `w = kp`. The box puts
#   the crossover at `w_c = w_s / 3` at most: `kp_max = 1 / |P(e^{j w_c Ts})|`.
# * The integral zero `ki / kp` stays below `w_c / 4`: `ki_max = kp_max w_c / 4` (with
#   `P ≈ 1/s` that is `kp² / 4`, the critically damped `s² + kp s + ki`).
# * The derivative feeds back a (filtered) speed; its loop part `kd D P` must stay well
#   below 1 up to and beyond `w_s`, or it would fight the speed loop:
#   `kd_max = (1/3) / max |D P|`.
#
# The lower bounds are 0. Some corners (no `kp`) swing or fail; the objectives must
# penalise them, not crash.

# %%
bounds = default_position_bounds(SCHEME, motor)
xl, xu = bounds.as_arrays()
print(f"speed-loop bandwidth         {bounds.speed_bandwidth_hz:8.1f} Hz")
print(f"position crossover at kp_max {bounds.crossover_hz:8.1f} Hz  (ratio {bounds.ratio:.3g})")
for name, lo, hi, unit in zip(("kp", "ki", "kd"), xl, xu, ("1/s", "1/s^2", "-"), strict=True):
    print(f"{name}: {lo:g} .. {hi:.5g} {unit}")
evaluator = make_evaluator(SCHEME, motor=motor, trajectory=trajectory)
corners = np.array(
    [[a, b, c] for a in (xl[0], xu[0]) for b in (xl[1], xu[1]) for c in (xl[2], xu[2])]
)
f1_c, f2_c, failed_c = evaluator(corners)
for g, f1, f2, failed in zip(corners, f1_c, f2_c, failed_c, strict=True):
    tag = "FAILED: penalised" if failed else f"f1 = {f1:.4f} rad s, f2 = {f2:.3f}"
    print(f"corner kp = {g[0]:7.1f}, ki = {g[1]:9.4g}, kd = {g[2]:.3f}:  {tag}")

# %%
# Checks: the box follows the rules above; at the corners without kp and ki the rotor does
# not move (failed), the stiff corners never fail, and every objective is finite.
wc = 2 * math.pi * bounds.crossover_hz
assert math.isclose(bounds.crossover_hz, bounds.ratio * bounds.speed_bandwidth_hz, rel_tol=1e-12)
assert math.isclose(xu[1], xu[0] * wc / 4, rel_tol=1e-12)
assert np.all(xl == 0) and 0 < xu[2] <= 1 and 0.5 < xu[0] / wc < 2
no_kp, stiff = corners[:, 0] == 0, corners[:, 0] == xu[0]
assert np.all(failed_c[no_kp & (corners[:, 1] == 0)]) and not np.any(failed_c[stiff])
assert np.all(np.isfinite(f1_c)) and np.all(np.isfinite(f2_c))

# %% [markdown]
# ## 3. Before the run: how small can f1 be?
#
# The position PID's output is a speed reference, clipped at `w_max = 100 rad/s`. After a
# reference step of size `d` the error can at best fall at `w_max`: `e(t) = |d| - w_max
# (t - t_i)` until it reaches zero. Its integral is a triangle of height `|d|` and base
# `|d| / w_max`, so
#
# $$ \text{IAE}_i \ge \frac{d_i^2}{2\, w_{max}}, \qquad
#    f_1 \ge \sum_i \frac{d_i^2}{2\, w_{max}} . $$
#
# The bound ignores the acceleration time and assumes no overshoot; no gains can beat
# it. (The first move of the trajectory is at `t = 0`, where the rotor starts on the
# reference: `d = 0`.)

# %%
steps = np.diff(np.concatenate([[trajectory.reference(0.0)], trajectory.targets]))
iae_floor = float(np.sum(steps**2) / (2 * W_MAX))
print("move sizes d_i (rad):", np.round(steps, 4))
print(f"IAE floor set by w_max = {W_MAX:g} rad/s: {iae_floor:.5f} rad s")

# %%
# Check: the floor holds for the stiffest corner of the box, within a few per cent.
assert iae_floor <= f1_c[stiff].min() <= 1.05 * iae_floor
assert math.isclose(iae_floor, 0.162, rel_tol=0.01)  # the number the text quotes

# %% [markdown]
# The stiffest gains of the box already come within a few per cent of the floor: the fast
# end of any front will lie there, and what NSGA-II trades against f2 is how far beyond
# it a solution may be.
#
# ## 4. The run, as pymoo's own call
#
# The whole of stage 2 is one `minimize` call. A `Callback` is called after every
# generation; ours records the hypervolume of the population's front and of the archive
# (every feasible, non-dominated candidate evaluated so far, lecture 5 section 6), both
# against one reference point fixed at the first generation (`1.1 F_max` of its
# feasible candidates). The problem's own log holds every evaluation.


# %%
class HypervolumeHistory(Callback):
    """After each generation: hypervolume of the population front and of the archive."""

    def __init__(self, problem):
        super().__init__()
        self.problem, self.ref = problem, None
        self.hv_population, self.hv_archive = [], []

    def notify(self, algorithm):
        nds = NonDominatedSorting()
        feasible = np.vstack([F[~failed] for _, F, failed in self.problem.log])  # so far
        if self.ref is None:  # fixed once, from the first generation
            self.ref = 1.1 * feasible.max(axis=0)
        hv = HV(ref_point=self.ref)
        F, G = algorithm.pop.get("F"), algorithm.pop.get("G")[:, 0]
        F = F[G <= 0]
        self.hv_population.append(hv(F[nds.do(F, only_non_dominated_front=True)]))
        self.hv_archive.append(hv(feasible[nds.do(feasible, only_non_dominated_front=True)]))


def front_of(res):
    """(X, F) of a pymoo result's front, sorted by f1 (row i = the paper's solution i + 1)."""
    X, F = res.opt.get("X"), res.opt.get("F")
    o = np.lexsort((F[:, 1], F[:, 0]))
    return X[o], F[o]


problem = PositionPIDProblem(evaluator, bounds)
history = HypervolumeHistory(problem)
algorithm = NSGA2(pop_size=POP)
res = minimize(problem, algorithm, ("n_gen", N_GEN), seed=SEED, callback=history)
X, F = front_of(res)
print(f"{problem.n_eval} evaluations in {problem.n_calls} generations; front of {len(F)}")
rows = ["| solution | kp (1/s) | ki (1/s²) | kd (-) | f1 = IAE (rad s) | f2 (-) |"]
rows += ["|---" * 6 + "|"]
for i, (x, f) in enumerate(zip(X, F, strict=True)):
    rows.append(f"| {i + 1} | {x[0]:.1f} | {x[1]:.4g} | {x[2]:.3f} | {f[0]:.5f} | {f[1]:.3f} |")
display(Markdown("\n".join(rows)))

# %%
# Checks: the package's tune (what the command line's `tune` calls) is this same call with
# pymoo's default operators: the same front to the bit, and the same hypervolumes.
run = tune(evaluator, bounds, pop_size=POP, n_gen=N_GEN, seed=SEED, progress=False)
assert np.array_equal(run.X, X) and np.array_equal(run.F, F)
assert np.allclose(run.hv_archive, history.hv_archive, rtol=1e-9)
assert np.allclose(run.hv_population, history.hv_population, rtol=1e-9)

# %% [markdown]
# The run costs `pop_size x n_gen` = 300 simulations of 0.6 s of the drive, about a
# second on one core: cheap enough to run several seeds in a lecture (section 10).
#
# ## 5. The front (the paper's Fig. 6)

# %%
log = problem.log
evaluated = SimpleNamespace(
    X=X,
    F=F,
    eval_F=np.vstack([f for _, f, _ in log]),
    eval_failed=np.concatenate([fl for _, _, fl in log]),
    eval_generation=np.concatenate([np.full(len(x), k + 1) for k, (x, _, _) in enumerate(log)]),
)
choices = select_solutions((X, F))
plots.pareto_front(evaluated, choices=choices, title="Six-step: Pareto front (the paper's Fig. 6)")

# %%
# Checks: the front is finite and mutually non-dominated; no failed candidate is on it; it
# respects the floor of section 3 and its fast end lies within a few per cent of it.
assert len(F) >= 3 and np.all(np.isfinite(F))
assert not any(
    np.all(F[j] <= F[i]) and np.any(F[j] < F[i]) for i in range(len(F)) for j in range(len(F))
)
assert np.all(F < obj.PENALTY_THD) and np.all((X >= xl) & (X <= xu))
assert iae_floor <= F[:, 0].min() <= 1.05 * iae_floor
width_f1 = F[:, 0].max() / F[:, 0].min() - 1
print(
    f"fast end {100 * (F[0, 0] / iae_floor - 1):.2f} % above the floor; the front spans "
    f"{100 * width_f1:.2f} % in f1 and f2 = {F[:, 1].min():.3f} .. {F[:, 1].max():.3f}"
)

# %% [markdown]
# The fast end lies a few per cent above the floor: there the speed limit decides the
# IAE, not the gains. The front's width in f1 is the run's (section 10). What the gains
# decide is how the rotor *arrives*: braking late and hard (large `kp`, solution 1) or
# earlier and softer, at the slow end with overshoot. The right panel shows every
# feasible candidate evaluated, coloured by generation.
#
# ## 6. Hypervolume per generation
#
# The archive's hypervolume cannot fall; the population front's can, when crowding
# truncation drops a non-dominated point (lecture 5 section 6).

# %%
hv_run = SimpleNamespace(
    generations=np.arange(1, len(history.hv_archive) + 1),
    hv_population=np.array(history.hv_population),
    hv_archive=np.array(history.hv_archive),
    ref_point=history.ref,
)
plots.hypervolume_history(hv_run)

# %%
# Checks: the archive never loses area and never has less than the population front.
assert np.all(np.diff(hv_run.hv_archive) >= 0)
assert np.all(hv_run.hv_archive >= hv_run.hv_population - 1e-12)
dips = int(np.sum(np.diff(hv_run.hv_population) < 0))
print(f"population-front dips: {dips} of {len(hv_run.generations) - 1} generations")

# %% [markdown]
# ## 7. Three solutions: the boundaries and the knee (Figs. 8 and 9)
#
# The paper picks the two boundary solutions and a knee from Fig. 6. `select_solutions`
# does the same: the smallest f1 (solution 1), the smallest f2 (the last) and a knee,
# found by pymoo's `HighTradeoffPoints` on the front normalised to `[0, 1]` (a point
# whose trade-off with its neighbours stands out). We simulate the three again.

# %%
keys = ("min_f1", "knee", "min_f2")
for k in keys:
    c = choices[k]
    print(f"{k:7s} solution {c.index + 1}: gains {c.gains}, objectives {c.objectives}")
G3 = np.array([choices[k].gains for k in keys])
labels3 = [f"solution {choices[k].index + 1} ({k})" for k in keys]
res3 = simulate(SCHEME, G3, motor=motor, trajectory=trajectory)
F3 = np.array([choices[k].objectives for k in keys])
# the same simulation: the same objectives to rounding (a batch of 3, not of 10)
assert np.allclose(res3.objectives["iae"], F3[:, 0], rtol=1e-9)
assert np.allclose(res3.objectives["thd"], F3[:, 1], rtol=1e-9)

# %%
plots.position_responses(res3, labels3, title="Six-step: tracked position (the paper's Fig. 8)")

# %%
plots.torque_profiles(
    res3, labels3, f_cut=obj.F_CUT_DEFAULT, title="Six-step: torque profiles (the paper's Fig. 9)"
)

# %% [markdown]
# The black line in each torque panel is the torque below f2's cutoff (50 Hz), what f2
# counts as *demanded*; everything around it counts as distortion.
#
# To compare the responses with the paper's words we measure, for every move after the
# first: the settling time (the error stays inside 2 % of the move, at least 1 mrad; a
# move that never settles makes the mean infinite), the overshoot (% of the move), and
# the error at the end of the final 0.2 s hold. With a speed loop much faster than the
# position loop, the position loop is second order, `(1 + kd) s² + kp s + ki`, with the
# damping ratio `ζ = kp / (2 sqrt(ki (1 + kd)))`.


# %%
def response_figures(res, gains, trajectory):
    """Per candidate: mean settling time (s, inf if a move never settles), largest
    overshoot (%), final error (rad) and the damping ratio of the position loop (-)."""
    out = []
    for k, (kp, ki, kd) in enumerate(gains):
        m = obj.move_metrics(res.t, res.theta_m[k], trajectory)
        settle = np.inf if np.isnan(m[:, 0]).any() else float(m[:, 0].mean())
        zeta = kp / (2 * math.sqrt(ki * (1 + kd))) if ki > 0 else np.inf
        out.append((settle, float(m[:, 1].max()), float(res.objectives["final_error"][k]), zeta))
    return np.array(out)


fig3 = response_figures(res3, G3, trajectory)
rows = ["| solution | mean settling (ms) | max overshoot (%) | final error (rad) | ζ (-) |"]
rows += ["|---" * 5 + "|"]
for lab, (st, ov, fe, z) in zip(labels3, fig3, strict=True):
    rows.append(f"| {lab} | {1e3 * st:.1f} | {ov:.1f} | {fe:.1e} | {z:.2f} |")
display(Markdown("\n".join(rows)))

# %% [markdown]
# The paper's statements about Figs. 8 and 9, and how they fare on this run (section 10
# repeats the test on ten runs; the verdicts hold *under this reading of f2*, the 50 Hz
# band split of a step-reference torque):
#
# * *"Solution 1, with its faster response, is well-suited for ... quick positioning."*
#   Solution 1 (min f1) settles no slower than the min-f2 end: **holds**.
# * *"... Solution 6 exhibiting slightly improved damping after the transition."* The
#   min-f2 end has the *smaller* ζ and overshoots more; its torque keeps oscillating
#   where solution 1's is a short braking pulse, yet its f2 is the lowest (section 9
#   shows why). **Refuted**, on every seed of section 10.
# * *"Solution 6, which exhibits the lowest steady-state error ..."* In this run both ends
#   finish the final hold within a micro-radian (the table): both errors are zero for any
#   purpose, so the run neither confirms nor refutes it. On some seeds (section 10) the
#   min-f2 end is still swinging at the end, tens of mrad off: there it is **refuted**.
#   Which integrator removes a steady error is the subject of the next section.

# %%
# Checks on this run: the fastest-arriving solution settles no slower than the softest
# and ends the hold within 1 mrad; on the converged front the min-f2 end is the less
# damped, and both ends' final errors are below a micro-radian (as the text says).
assert fig3[0, 0] <= fig3[2, 0] and fig3[0, 2] < 1e-3
if not QUICK:
    assert np.all(fig3[[0, 2], 2] < 1e-6)
    assert fig3[2, 3] < fig3[0, 3] and fig3[2, 1] > fig3[0, 1]

# %% [markdown]
# ## 8. Which integrator holds a load?
#
# A tempting reading of the cascade: the position PID's integral term `ki` is what holds
# the rotor on target against a constant load torque. Try it: the stiffest *P-only*
# position controller, `kp = 1500 1/s, ki = kd = 0`, on the same reference with a load
# step of 20 mN m at 0.5 s; and the same with the speed PI's integrator switched off.

# %%
TL, t_load = 0.02, 0.5  # N m, s
load_traj = trajectory.with_load_step(t_load, TL)
speed_pi = np.array(default_gains(SCHEME)["speed"])  # [kp, ki] of the speed PI (lecture 4)
err = {}
for label, sg in (("speed PI", speed_pi), ("speed P only", [speed_pi[0], 0.0])):
    r = simulate(SCHEME, [1500.0, 0.0, 0.0], speed_gains=sg, trajectory=load_traj, motor=motor)
    e = r.theta_ref - r.theta_m
    err[label] = (float(np.abs(e[r.t >= t_load]).max()), float(abs(e[-1])))
    print(f"{label:13s}: peak error after the step {1e3 * err[label][0]:.2f} mrad, "
          f"error at {r.t[-1]:.1f} s: {err[label][1]:.1e} rad")  # fmt: skip

# %%
# Checks: with the speed PI, the P-only position loop holds the load to tens of µrad after
# 0.1 s; without the speed integrator the same load leaves a steady error 100x larger.
assert err["speed PI"][1] < 1e-4
assert err["speed P only"][1] > 100 * err["speed PI"][1]

# %% [markdown]
# The speed PI's integrator rejects the constant load. At rest (`w = 0`) that integrator
# stops changing only when its input `w_ref - w = kp e` is zero: it winds up until it
# supplies the load's torque *and* the position error is zero. The load enters inside
# the speed loop, where that integrator sits. Without it the torque must come from a
# standing error, `e = T_L / (kp kp_w k_t)`: milliradians. What the position integrator
# adds is *ramp tracking*: a reference moving at constant speed `v` needs `w_ref = v`,
# which a P controller gives only with a standing error `e = v / kp`. On steps and holds,
# as here, `ki` mostly shapes the transient (and the damping ζ above).
#
# ## 9. What f2 measures here: where the torque's energy lies
#
# f2 is `sqrt(E_high / E_low)` with the split at 50 Hz. Its values on the front, mostly
# above 1, say that more torque energy lies above 50 Hz than below. Is that ripple:
# commutation (at `6 p w / 2 pi` = 668 Hz at 100 rad/s), PWM (20 kHz), speed-loop
# ringing? We split the torque energy of the three solutions into bands, simulated again
# with 10 µs bins so that the bins resolve the PWM (the energy *inside* the bins, above
# 50 kHz, comes from the exact bin means of torque²).

# %%
EDGES = [0.0, 50.0, 500.0, 2000.0, 5e4]  # torque bands (Hz)


def bands_of(res, k):
    """Torque energy per band of candidate k of a simulation (the first sample is no bin)."""
    fs = 1.0 / (res.t[1] - res.t[0])
    return obj.torque_band_energies(res.torque_mean[k, 1:], res.torque_sq_mean[k, 1:], fs, EDGES)


res3f = simulate(SCHEME, G3, motor=motor, trajectory=trajectory, dt_out=1e-5)
bands3 = np.array([bands_of(res3f, k) for k in range(len(keys))])
f2_bands = np.sqrt(bands3[:, 1:].sum(axis=1) / bands3[:, 0])
f_comm = 6 * motor.p * W_MAX / (2 * math.pi)
plots.torque_spectrum(
    res3f,
    labels3,
    f_cut=obj.F_CUT_DEFAULT,
    marks={f"commutation at w_max: {f_comm:.0f} Hz": f_comm, "PWM 20 kHz": 2e4},
)

# %%
# Check: the band split reproduces f2 (the same definition at 10 µs bins; f2 does not
# depend on the output rate to within 1 %).
assert np.allclose(f2_bands, res3f.objectives["thd"], rtol=1e-3)
assert np.allclose(res3f.objectives["thd"], res3.objectives["thd"], rtol=1e-2)

# %% [markdown]
# Almost all the energy above 50 Hz lies between 50 Hz and 2 kHz, far below the PWM.
# These bands hold the **acceleration and braking pulses** of each move: the speed
# reference jumps to `w_max`, the speed loop applies full torque for about a
# millisecond, and again to brake. A pulse of a millisecond spreads its energy up to
# about a kilohertz, right over the commutation ripple at speed, so the spectrum alone
# cannot tell the two apart. Two experiments can:
#
# 1. **No PWM**: the duty-averaged inverter (`inverter="average"`) removes the PWM
#    ripple and the switching-level commutation transients.
# 2. **No ripple at all**: the fastest motion the drive allows
#    (`trajectory.time_optimal_motion`): each move at full duty up the drive's
#    torque-speed line, a cruise at `w_max`, full reverse duty to stop on the target. Its
#    torque has no ripple of any kind. Its f2 is computed with the same function, once
#    with the torque stepping, once through the lag of the line current (`Ls / R` =
#    164 µs), as fast as a real current can follow.

# %%
drive_limits = dict(w_max=W_MAX, duty_max=LoopCfg().duty_max)
t_i, pos_i, T_i = time_optimal_motion(trajectory, motor, DrivePars(), **drive_limits)
_, _, T_il = time_optimal_motion(trajectory, motor, DrivePars(), **drive_limits, current_lag=True)
f2_ideal, f2_ideal_lag = (
    obj.torque_distortion(x.reshape(-1, 10).mean(axis=1), 1e4)  # 100 µs bins, as the tuning's
    for x in (T_i, T_il)
)
iae_ideal = obj.iae(t_i, trajectory.reference(t_i), pos_i)
res_avg = simulate(SCHEME, G3[:1], motor=motor, trajectory=trajectory, inverter="average",
                   dt_out=1e-5)  # fmt: skip
bands_avg = bands_of(res_avg, 0)
ideal_bands = obj.torque_band_energies(T_il, T_il**2, 1e5, EDGES)  # 10 µs samples
print(f"fastest ripple-free motion: f1 = {iae_ideal:.5f} rad s, f2 = {f2_ideal:.3f} "
      f"({f2_ideal_lag:.3f} with the current's lag)")  # fmt: skip
print(f"solution 1, averaged inverter: f2 = {res_avg.objectives['thd'][0]:.3f} "
      f"(switching: {res3.objectives['thd'][0]:.3f})")  # fmt: skip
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
# Checks: (1) for solution 1 the 50 Hz-2 kHz bands hold ten times the energy of the PWM
# band and the in-bin energy together; (2) removing the PWM changes f2 by less than 20 %;
# (3) a torque without any ripple, tracking better than any solution, has f2 > 1, above
# the front's low end even with the current's lag; (4) the lag lowers it.
b1 = bands3[0]
assert b1[1] + b1[2] > 10 * (b1[3] + b1[4])
assert abs(res_avg.objectives["thd"][0] / res3.objectives["thd"][0] - 1) < 0.2
assert iae_ideal < F[:, 0].min()
assert f2_ideal > f2_ideal_lag > max(1.0, F[:, 1].min())
assert (round(f2_ideal_lag, 1), round(f2_ideal, 1)) == (3.9, 4.8)  # as the text says

# %% [markdown]
# Without PWM, f2 of solution 1 changes by less than a fifth. The fastest ripple-free
# motion tracks better than every solution, yet its f2 (3.9 with the current's lag, 4.8
# without) is as high as the front's fast end. So on this model f2 measures, to first
# order, how *impulsive the motion's own torque* is, and only to second order ripple.
# Along the front f2 falls because the solutions brake more softly (braking torque moves
# below 50 Hz) and because the slow ones ring (a 30-50 Hz oscillation needs torque below
# 50 Hz, which f2 counts as demanded). A lower f2 is not necessarily a smoother torque;
# lecture 8 compares the schemes on f2 *and* on the ripple itself.
#
# ## 10. One run is one draw: the front over ten seeds
#
# NSGA-II is random: another seed, another initial population and other children, and
# after 300 evaluations the search ends elsewhere. A front's features are therefore
# ranges over seeds (the same `minimize` call each; two short runs under the test).

# %%
SEEDS = (0, 1) if QUICK else tuple(range(10))
study = []
for sd in SEEDS:
    res_sd = minimize(PositionPIDProblem(evaluator, bounds), NSGA2(pop_size=POP), ("n_gen", N_GEN),
                      seed=sd)  # fmt: skip
    X_sd, F_sd = front_of(res_sd)
    ch = select_solutions((X_sd, F_sd))
    G_sd = np.array([ch[k].gains for k in keys])
    r_sd = simulate(SCHEME, G_sd, motor=motor, trajectory=trajectory)
    study.append((F_sd, response_figures(r_sd, G_sd, trajectory)))
rows = ["| seed | points | fast end above floor (%) | width in f1 (%) | f2 range (-) | "
        "ζ: min f1, min f2 | overshoot (%): min f1, min f2 | final error: min f1, min f2 "
        "(rad) |", "|---" * 8 + "|"]  # fmt: skip
for sd, (F_sd, q) in zip(SEEDS, study, strict=True):
    rows.append(
        f"| {sd} | {len(F_sd)} | {100 * (F_sd[0, 0] / iae_floor - 1):.2f} | "
        f"{100 * (F_sd[-1, 0] / F_sd[0, 0] - 1):.2f} | "
        f"{F_sd[:, 1].min():.2f}-{F_sd[:, 1].max():.2f} | {q[0, 3]:.2f}, {q[2, 3]:.2f} | "
        f"{q[0, 1]:.0f}, {q[2, 1]:.0f} | {q[0, 2]:.1e}, {q[2, 2]:.1e} |"
    )
display(Markdown("\n".join(rows)))
above = np.array([F_sd[0, 0] / iae_floor - 1 for F_sd, _ in study])
width = np.array([F_sd[-1, 0] / F_sd[0, 0] - 1 for F_sd, _ in study])
f2_low = np.array([F_sd[:, 1].min() for F_sd, _ in study])
print(f"over {len(SEEDS)} seeds: fast end {100 * above.min():.2f}-{100 * above.max():.2f} % "
      f"above the floor; width in f1 {100 * width.min():.2f}-{100 * width.max():.1f} %; "
      f"lowest f2 {f2_low.min():.2f}-{f2_low.max():.2f}")  # fmt: skip
still_moving = np.array([q[2, 2] > 1e-3 for _, q in study])
print(f"min-f2 end more than 1 mrad off at the end of the final hold: {still_moving.sum()} "
      f"of {len(SEEDS)} seeds")  # fmt: skip

# %%
# Checks on every run (full mode: the verdicts of section 7 across seeds): the fast end
# sits within 3 % of the floor; solution 1 settles no slower than the min-f2 end and ends
# the hold within 0.1 mrad; the min-f2 end is the less damped and overshoots more, and on
# some seeds (not all) it is still more than 1 mrad off at the end.
q_all = np.array([q for _, q in study])  # (seed, solution, figure)
assert np.all(above >= 0)
if not QUICK:
    assert np.all(above < 0.03)
    assert np.all(q_all[:, 0, 0] <= q_all[:, 2, 0]) and np.all(q_all[:, 0, 2] < 1e-4)
    assert 0 < still_moving.sum() < len(SEEDS)
    assert np.all(q_all[:, 2, 3] < q_all[:, 0, 3]) and np.all(q_all[:, 2, 1] > q_all[:, 0, 1])
    assert width.max() > 10 * width.min()  # the width is the run's, not the method's

# %%
plots.fronts_compared(
    {
        f"seed {sd}": (np.zeros((len(F_sd), 3)), F_sd)
        for sd, (F_sd, _) in zip(SEEDS, study, strict=True)
    },
    numbers=False,
    title=f"Six-step fronts of {len(SEEDS)} seeds, on common axes",
)

# %% [markdown]
# What holds on every seed is what the floor fixes: the fast end, about 2.7 % above it.
# How far the front reaches towards low f2, and so its width in f1, is the run's: from a
# fifth of a per cent to slow, ringing gains (overshoots of 200-300 %) at almost twice
# the fast end's f1. A front's width or knee is not a property of the drive; the ranges
# are. The verdicts of section 7 hold on every seed.
#
# ## 11. Dial it yourself
#
# The panel simulates the six-step cascade with the gains on the sliders (on release)
# and draws the response and where the candidate lands against the front; the menu
# loads a solution of the front. Under the notebook test it is updated once from code.

# %%
panel = position_pid_panel(SCHEME, (X, F), motor=motor, trajectory=trajectory)
panel.set_gains(choices["knee"].gains)
assert math.isclose(panel.result.objectives["iae"], choices["knee"].objectives[0], rel_tol=1e-9)
panel

# %% [markdown]
# ## 12. Summary
#
# * Stage 2 is one call: `minimize(PositionPIDProblem(evaluator, bounds),
#   NSGA2(pop_size=10), ("n_gen", 30), seed=..., callback=...)`, 300 simulations.
# * The search box comes from the speed loop: crossover at a third of its bandwidth.
# * The speed limit sets a floor `sum d²/(2 w_max)` = 0.162 rad s under f1; the fast end
#   of every front sits about 2.7 % above it.
# * A constant load is rejected by the *speed* PI's integrator; the position integrator
#   adds ramp tracking.
# * Under this reading of f2 (a 50 Hz band split of a step-reference torque), the energy
#   above 50 Hz is mostly the motion's own acceleration pulses. The min-f2 end is the
#   less damped: the paper's "improved damping" for it does not hold.
# * One run is one draw: the front's width and knee change from seed to seed.
#
# ## References
#
# * Vedadi et al. (the course's paper), Sec. III (NSGA-II tuning), Sec. IV, Figs. 6, 8
#   and 9 (the six-step front and the chosen solutions).
# * K. Deb et al., "A fast and elitist multiobjective genetic algorithm: NSGA-II",
#   *IEEE TEC* 6(2), 2002.
# * K. J. Åström, R. M. Murray, *Feedback Systems*, 2nd ed., Princeton 2021: Ch. 11
#   (PID, integral action and disturbances), Ch. 12 (cascade control).
# * R. Krishnan, *Permanent Magnet Synchronous and Brushless DC Motor Drives*, CRC 2010:
#   the six-step drive's torque and its commutation ripple.
# * pymoo documentation (pymoo.org, 0.6): `minimize`, `NSGA2`, `Callback`, the `HV`
#   indicator, `HighTradeoffPoints`.
#
# **Next: Lecture 7 — FOC**: field-oriented control of the same motor, its current loops,
# and its own front.
#
# ## Exercises

# %% [raw]
# # BEGIN QUESTION
# name: l06_knee
# points: 2

# %% [markdown]
# **Exercise 6.1 -- choose a knee.** Below is a six-step front of ten solutions (one run,
# seed 0; f1 in rad s, f2 dimensionless, sorted by f1). Take as the knee the solution
# nearest the ideal point `(min f1, min f2)` *after normalising each objective to
# `[0, 1]` over the front* (ideal 0, worst 1). Put its row index (0-based) in `my_knee`.

# %%
EX_KNEE_FRONT = np.array(
    [[0.16683, 4.52597], [0.16684, 4.09622], [0.16686, 3.87908], [0.16693, 3.52794],
     [0.16702, 3.39708], [0.16733, 3.12745], [0.16798, 3.01305], [0.16800, 3.00462],
     [0.16882, 2.93077], [0.16964, 2.78835]]
)  # fmt: skip

# %%
# BEGIN SOLUTION
lo, hi = EX_KNEE_FRONT.min(axis=0), EX_KNEE_FRONT.max(axis=0)
normalised = (EX_KNEE_FRONT - lo) / (hi - lo)
my_knee = int(np.argmin(np.hypot(normalised[:, 0], normalised[:, 1])))
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
assert int(my_knee) == my_knee and 0 <= my_knee < len(EX_KNEE_FRONT), "give a row of the front"
Fk = EX_KNEE_FRONT
Fn_k = (Fk - Fk.min(axis=0)) / np.ptp(Fk, axis=0)
dist_k = np.hypot(Fn_k[:, 0], Fn_k[:, 1])
assert my_knee not in (0, len(Fk) - 1), (
    "a boundary solution is no knee: both ends are at distance 1"
)
assert dist_k[int(my_knee)] <= dist_k.min() + 1e-12, (
    "another solution lies nearer the ideal point on the normalised front"
)

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION

# %% [raw]
# # BEGIN QUESTION
# name: l06_floor
# points: 2

# %% [markdown]
# **Exercise 6.2 -- move the floor.** Lower the speed limit to `w_max = 80 rad/s`.
# Predict the smallest IAE any gains can reach on the lecture's `trajectory` and put it
# (rad s) in `my_floor`. The check simulates the stiffest P controller of the box with
# that limit: its f1 must be at least your floor and no more than 3 % above it.

# %%
# BEGIN SOLUTION
d = np.diff(np.concatenate([[trajectory.reference(0.0)], trajectory.targets]))  # rad
my_floor = float(np.sum(d**2) / (2 * 80.0))
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
stiff_p = [bounds.as_arrays()[1][0], 0.0, 0.0]  # kp_max (1/s), ki = kd = 0
sim80 = simulate(SCHEME, stiff_p, motor=motor, trajectory=trajectory, loop=LoopCfg(w_max=80.0))
f1_80 = float(sim80.objectives["iae"])
assert np.isfinite(my_floor) and my_floor > 0, "the floor is a positive number (rad s)"
assert f1_80 >= 0.999 * my_floor, f"the simulation ({f1_80:.4f} rad s) beats your floor"
assert f1_80 <= 1.03 * my_floor, f"more than 3 % below the simulation ({f1_80:.4f} rad s)"

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION
