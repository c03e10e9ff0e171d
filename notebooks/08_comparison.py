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
# # Lecture 8 — The comparison and the paper's claims
#
# **Aim.** The paper's section IV compares six-step and FOC on their Pareto fronts and
# concludes that FOC gives lower torque distortion, better position control and a broader
# range of solutions. We test each claim. Both schemes go on common axes; the ripple is
# measured on its own, where the position gains play no part; the chosen solutions meet a
# load step and a motor 20 % off its data sheet; and because one NSGA-II run is one draw
# of a random search, every front claim is decided for one run, as the paper does, and
# across seeds; and because "THD of the torque" can be read in more than one way, the
# claims are decided once more over 20 seeds, under three readings of f2 and two
# references, from a study the course ships (`make study`). Three facts from lectures 6
# and 7 frame the answers: f1 is pinned from below by the speed limit, f2 is dominated by
# the motion's own acceleration pulses, and the paper's motor has a trapezoidal back-EMF,
# for which FOC's sinusoidal currents are not the matched drive.
#
# ## Learning goals
# After this lecture you can
#
# 1. compare two fronts fairly: on common axes, with one hypervolume reference point, and
#    at comparable tracking;
# 2. measure a drive's torque ripple where the controller's gains do not matter, and tell
#    it apart from what f2 measures;
# 3. check tuned gains against a load step and parameter errors, and say which loop
#    rejects a constant load and which one tracks a ramp;
# 4. say how much of a front is the seed, as ranges over seeds;
# 5. decide a paper's claim for one run and across seeds, under a stated reading of the
#    objective, and say why a model disagrees where it does;
# 6. decide a claim over many seeds from a study's table: the share of seeds where it
#    holds, a bootstrap interval over the seeds, and a verdict rule stated in advance.
#
# **Time:** about 55 minutes.

# %%
import math

import numpy as np
from IPython.display import Markdown, display
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.optimize import minimize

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
)
from bldc_course import objectives as obj
from bldc_course.design import design_current_pi, design_speed_pi
from bldc_course.pareto import hypervolume
from bldc_course.tuning import PositionPIDProblem, make_evaluator
from bldc_course.widgets import robustness_panel

POP = 10  # the paper's population size
N_GEN = 4 if QUICK else 30  # generations (the initial population is generation 1)
SEEDS = tuple(range(2 if QUICK else 8))  # NSGA-II seeds (-)
trap = MotorPars()  # the paper's motor: trapezoidal back-EMF
sine = MotorPars(emf_shape="sinusoidal")  # the same motor with a sinusoidal back-EMF
drive = DrivePars()
trajectory = default_trajectory(seed=0)
W_MAX = LoopCfg().w_max  # speed-reference limit (rad/s)
SPEED = {s_: default_gains(s_)["speed"] for s_ in ("six-step", "foc")}  # lecture 4's PIs
# The reading of f2 under which every verdict below holds: sqrt(E_high / E_low), the
# torque's energy above 50 Hz over that below (lecture 6), of a run on the step reference.
READING = "f2 = 50 Hz band split of the torque of a step-reference run"
np.set_printoptions(precision=5, suppress=True)

# %% [markdown]
# ## 1. The fronts, seed by seed
#
# The search of lectures 6 and 7, written once as a function: pymoo's `NSGA2` on the
# package's `PositionPIDProblem`, 10 x 30 (300 evaluations), for a scheme, a motor and a
# seed. The sinusoidal-EMF motor keeps the speed PI of the paper's motor, so that the EMF
# shape is its only change.


# %%
def front(scheme, seed, motor=trap):
    """One NSGA-II run of the paper's size: its front (X, F), sorted by f1."""
    evaluator = make_evaluator(
        scheme, trajectory=trajectory, motor=motor, speed_gains=SPEED[scheme]
    )
    problem = PositionPIDProblem(evaluator, default_position_bounds(scheme, motor))
    res = minimize(problem, NSGA2(pop_size=POP), ("n_gen", N_GEN), seed=seed)
    o = np.argsort(res.F[:, 0])
    return res.X[o], res.F[o]


fronts = {(s_, sd): front(s_, sd) for s_ in ("six-step", "foc") for sd in SEEDS}
fronts_sine = {s_: front(s_, 0, motor=sine) for s_ in ("six-step", "foc")}
print(f"{len(fronts) + len(fronts_sine)} runs of {POP} x {N_GEN}")

# %%
# Checks: every front is finite and mutually non-dominated.
for key, (_X, F_) in list(fronts.items()) + list(fronts_sine.items()):
    assert len(F_) >= 3 and np.all(np.isfinite(F_)), key
    assert not any(
        np.all(F_[j] <= F_[i]) and np.any(F_[j] < F_[i])
        for i in range(len(F_))
        for j in range(len(F_))
    ), key

# %% [markdown]
# ## 2. Both schemes on common axes
#
# Each run's own hypervolume uses its own reference point, so those numbers cannot be
# compared across runs. Against **one** reference point they can: the worst f1 and f2 of
# the fronts compared, plus 10 % of their spread. First the paper's comparison, seed 0,
# both schemes on the paper's motor; then all four drives (the two schemes on the two
# motors).

# %%
F6, Ff = fronts["six-step", 0][1], fronts["foc", 0][1]


def common_ref(Fs):
    """The worst f1 and f2 over the fronts Fs plus 10 % of their spread."""
    P = np.vstack(Fs)
    return P.max(axis=0) + 0.1 * (P.max(axis=0) - P.min(axis=0))


ref_pair = common_ref([F6, Ff])
hv_pair = {"six-step": hypervolume(F6, ref_pair), "FOC": hypervolume(Ff, ref_pair)}
plots.fronts_compared(
    {"six-step (Fig. 6)": fronts["six-step", 0], "FOC (Fig. 7)": fronts["foc", 0]},
    ref_point=ref_pair,
    title="The paper's motor, seed 0: both schemes on common axes",
)

# %%
four = {
    "six-step, paper's motor": fronts["six-step", 0],
    "FOC, paper's motor": fronts["foc", 0],
    "six-step, sinusoidal EMF": fronts_sine["six-step"],
    "FOC, sinusoidal EMF": fronts_sine["foc"],
}
plots.fronts_compared(four, numbers=False, title="Four drives, seed 0")

# %% [markdown]
# A fair comparison is at **comparable tracking**: for a tracking requirement `f1 <= x`,
# the best f2 each front offers. The requirements both fronts can meet start at `x0`, the
# larger of the two best f1; the *tight* ones lie within 0.2 % of `x0` (the fast ends,
# which every run finds), and all of them run up to the slowest point of either front.

# %%
TIGHT = 0.002  # tight tracking: requirements within 0.2 % of x0 (-)


def best_f2(F, x):
    """The smallest f2 of front F among its points with f1 <= x (inf if none)."""
    ok = F[:, 0] <= x
    return F[ok, 1].min() if ok.any() else math.inf


def foc_lower(F_six, F_foc, band=None, n=200):
    """Share (-) of the tracking requirements where FOC's best f2 is below six-step's:
    from x0 (the larger best f1) to x0 (1 + band), or to the slowest point of either."""
    lo = max(F_six[:, 0].min(), F_foc[:, 0].min())
    hi = lo * (1 + band) if band else max(F_six[:, 0].max(), F_foc[:, 0].max())
    xs = np.linspace(lo, hi, n) if hi > lo else np.array([lo])
    return float(np.mean([best_f2(F_foc, x) < best_f2(F_six, x) for x in xs]))


share = {
    sd: (foc_lower(fronts["six-step", sd][1], fronts["foc", sd][1], TIGHT),
         foc_lower(fronts["six-step", sd][1], fronts["foc", sd][1]))
    for sd in SEEDS
}  # fmt: skip
print(f"seed 0: hypervolume (common reference {np.round(ref_pair, 5)}) six-step "
      f"{hv_pair['six-step']:.4g}, FOC {hv_pair['FOC']:.4g} rad s")  # fmt: skip
print(f"seed 0: FOC's best f2 is lower on {100 * share[0][0]:.0f} % of the tight requirements "
      f"and on {100 * share[0][1]:.0f} % of all")  # fmt: skip

# %% [markdown]
# ## 3. The ripple itself
#
# f2 mixes the motion's pulses with the ripple (lecture 6). To see the ripple alone,
# watch the torque while the rotor cruises at the speed limit in the middle of the
# longest move (0.41 to 0.44 s). There the speed reference is clipped at `w_max`, so the
# position gains play no part: this is a property of the drive, not of a front. At no
# load the current is nearly zero, and so is most of the ripple that scales with it; a
# constant load of 10 or 20 mN m makes the drives carry a current. At 20 mN m the paper's
# motor meets its drive's limits at 100 rad/s (six-step's duty reaches 1; FOC's voltage
# the SVPWM limit `Vdc/sqrt(3)`, most of it taken by the trapezoidal EMF's fundamental
# `1.216 ke omega`), so both cruise a little below `w_max`. 10 µs bins, so that the PWM
# shows.

# %%
cruise = (0.41, 0.44)  # s
LOADS = (0.0, 0.01, 0.02)  # constant load torque (N m)
DRIVES = {  # name -> (scheme, motor, fast-end gains of its seed-0 front)
    "six-step, paper's motor": ("six-step", trap, fronts["six-step", 0][0][0]),
    "FOC, paper's motor": ("foc", trap, fronts["foc", 0][0][0]),
    "six-step, sinusoidal EMF": ("six-step", sine, fronts_sine["six-step"][0][0]),
    "FOC, sinusoidal EMF": ("foc", sine, fronts_sine["foc"][0][0]),
}
ripple, res_cruise = {}, {}  # (drive, load) -> (mean speed rad/s, ripple RMS N m, crest -)
for name, (s_, motor, g) in DRIVES.items():
    for TL in LOADS:
        r = simulate(s_, g, motor=motor, speed_gains=SPEED[s_], trajectory=trajectory,
                     load_torque=TL, dt_out=1e-5)  # fmt: skip
        m = (r.t > cruise[0]) & (r.t <= cruise[1])
        tm, sq = r.torque_mean[m], r.torque_sq_mean[m]
        rms = math.sqrt(max(float(np.mean(sq) - np.mean(tm) ** 2), 0.0))
        crest = float(np.max(np.abs(tm - tm.mean()))) / rms
        ripple[name, TL] = (float(np.mean(np.abs(r.omega[m]))), rms, crest)
        res_cruise[name, TL] = r
rows = [
    "| drive | " + " | ".join(f"ripple RMS at {1e3 * v:g} mN m (mN m)" for v in LOADS)
    + " | crest factor at no load (-) | mean speed at 0, 10, 20 mN m (rad/s) |",
    "|---" * (len(LOADS) + 3) + "|",
]  # fmt: skip
for name in DRIVES:
    vals = " | ".join(f"{1e3 * ripple[name, v][1]:.3f}" for v in LOADS)
    speeds = ", ".join(f"{ripple[name, v][0]:.1f}" for v in LOADS)
    rows.append(f"| {name} | {vals} | {ripple[name, 0.0][2]:.1f} | {speeds} |")
display(Markdown("\n".join(rows)))

# %%
plots.torque(res_cruise["six-step, paper's motor", 0.01], t_window=(0.415, 0.425), load_torque=0.01)

# %%
plots.torque(res_cruise["FOC, paper's motor", 0.01], t_window=(0.415, 0.425), load_torque=0.01)

# %%
plots.torque(res_cruise["FOC, sinusoidal EMF", 0.01], t_window=(0.415, 0.425), load_torque=0.01)

# %%
# Checks: under load, FOC on the sinusoidal-EMF motor has the least ripple of the four
# drives, at most 60 % of either scheme's on the paper's motor. At no load FOC's ripple on
# the paper's motor is persistent (the crest factor of a near-sinusoid, below 4) where
# six-step's comes in commutation spikes (a large crest factor). At 10 mN m every drive
# cruises at w_max; at 20 mN m the paper's motor falls short of it.
for TL in LOADS[1:]:
    rms_c = {name: ripple[name, TL][1] for name in DRIVES}
    assert rms_c["FOC, sinusoidal EMF"] == min(rms_c.values())
    assert rms_c["FOC, sinusoidal EMF"] < 0.6 * min(
        rms_c["six-step, paper's motor"], rms_c["FOC, paper's motor"]
    )
assert ripple["FOC, paper's motor", 0.0][2] < 4 < ripple["six-step, paper's motor", 0.0][2]
assert all(ripple[name, 0.01][0] > 0.995 * W_MAX for name in DRIVES)
assert ripple["FOC, paper's motor", 0.02][0] < 0.99 * W_MAX
assert ripple["six-step, paper's motor", 0.02][0] < 0.999 * W_MAX

# %% [markdown]
# At equal *gains* (not equal tracking) the comparison is free of the search too: a sweep
# of a P controller over `kp` on the paper's motor.

# %%
kp_sweep = np.geomspace(50.0, 1500.0, 8)
G_sweep = np.column_stack([kp_sweep, np.zeros(8), np.zeros(8)])
sw = {s_: simulate(s_, G_sweep, trajectory=trajectory).objectives for s_ in ("six-step", "foc")}
print("kp (1/s):     ", np.round(kp_sweep, 1))
print("f2 six-step:  ", np.round(sw["six-step"]["thd"], 3))
print("f2 FOC:       ", np.round(sw["foc"]["thd"], 3))

# %%
# Check: at the same position gains FOC has the lower f2 everywhere in the sweep.
assert np.all(sw["foc"]["thd"] < sw["six-step"]["thd"])

# %% [markdown]
# ## 4. Which scheme tracks better?
#
# Both fronts start within a few per cent of the speed-limit floor, and their best f1
# differ by a fraction of a per cent. Is that the scheme or the speed loop under it? A
# stiff P controller (`kp = 1500 1/s`) on both schemes, once with lecture 4's refined
# speed PI (the default) and once with the linear design it started from: the PI for a
# 60-degree phase margin on the sampled loop, `design_speed_pi`, with FOC's current loops
# from `design_current_pi` inside it.

# %%
G_stiff = [1500.0, 0.0, 0.0]
speed_pis = {}
for s_ in ("six-step", "foc"):
    lin = design_speed_pi(trap, drive, scheme=s_, current_pi=design_current_pi(trap, drive))
    speed_pis[s_] = {"refined": SPEED[s_], "linear design": [lin.kp, lin.ki]}
stiff = {}  # (scheme, speed PI) -> f1 (rad s)
for s_ in ("six-step", "foc"):
    for name, pi in speed_pis[s_].items():
        r = simulate(s_, G_stiff, speed_gains=pi, trajectory=trajectory)
        stiff[s_, name] = float(r.objectives["iae"])
d_stiff = {}
for name in ("refined", "linear design"):
    a6, af = stiff["six-step", name], stiff["foc", name]
    d_stiff[name] = af / a6 - 1
    print(
        f"speed PI {name:13s} (six-step {np.round(speed_pis['six-step'][name], 4)}, FOC "
        f"{np.round(speed_pis['foc'][name], 4)}): f1 six-step {a6:.5f}, FOC {af:.5f} rad s, "
        f"FOC/six-step - 1 = {100 * d_stiff[name]:+.2f} %"
    )

# %%
# Checks: the two speed PIs really differ; whichever is used, the schemes' f1 differ by
# less than 1 %, and the sign of the difference changes with the speed PI (FOC ahead with
# the refined PIs, six-step with the linear designs).
for s_ in ("six-step", "foc"):
    assert not np.allclose(speed_pis[s_]["refined"], speed_pis[s_]["linear design"], rtol=0.05)
assert all(abs(v) < 0.01 for v in d_stiff.values())
assert d_stiff["refined"] < 0 < d_stiff["linear design"]

# %% [markdown]
# With the refined PIs FOC is ahead by 0.2 %, with the linear designs six-step by 0.5 %:
# the position loop's f1 follows the speed loop under it, and with `w_max = 100 rad/s`
# the IAE measures the speed limit, not the scheme.
#
# ## 5. Robustness of the chosen solutions
#
# Gains tuned on a nominal model meet a real motor. The boundary and knee solutions of
# both schemes (seed 0), on the paper's motor, with the speed and current controllers
# *kept* as designed for the nominal motor (passed explicitly; by default `simulate`
# would design new ones for a changed motor): a load step of 20 mN m at 0.5 s, in the
# final hold, and `R`, `J`, `ke` off by ±20 %, one at a time.

# %%
TL_step, t_load = 0.02, 0.5  # N m, s
load_traj = trajectory.with_load_step(t_load, TL_step)
keys = ("min_f1", "knee", "min_f2")


def kept(scheme):
    """The nominal motor's speed PI, current PIs and derivative filter, as simulate's
    keyword arguments: a changed motor keeps the controllers it was given."""
    d = default_gains(scheme)
    return dict(speed_gains=d["speed"], current_gains=d["current"], loop=LoopCfg(Tf=d["Tf"]))


robust = {}
for s_ in ("six-step", "foc"):
    ch = select_solutions(fronts[s_, 0])
    G = np.array([ch[k].gains for k in keys])
    nominal = simulate(s_, G, trajectory=trajectory, **kept(s_)).objectives
    loaded = simulate(s_, G, trajectory=load_traj, **kept(s_))
    moved = {
        f"{par} x {fac:g}": simulate(
            s_, G, motor=trap.scaled(**{par: fac}), trajectory=trajectory, **kept(s_)
        ).objectives
        for par in ("R", "J", "ke")
        for fac in (0.8, 1.2)
    }
    worst = [np.max([np.abs(m[o] / nominal[o] - 1) for m in moved.values()], axis=0)
             for o in ("iae", "thd")]  # fmt: skip
    robust[s_] = dict(G=G, nominal=nominal, loaded=loaded, moved=moved, worst=worst)

rows = [
    "| scheme | solution | peak error after the load step (mrad) | error at 0.6 s (rad) | "
    "f1 change, worst of ±20 % (%) | f2 change, worst (%) |",
    "|---" * 6 + "|",
]
for s_, rb in robust.items():
    e = rb["loaded"].theta_ref - rb["loaded"].theta_m
    after = rb["loaded"].t >= t_load
    for j, k in enumerate(keys):
        rows.append(
            f"| {s_} | {k} | {1e3 * np.abs(e[j, after]).max():.2f} | {abs(e[j, -1]):.1e} | "
            f"{100 * rb['worst'][0][j]:.2f} | {100 * rb['worst'][1][j]:.1f} |"
        )
display(Markdown("\n".join(rows)))

# %%
for s_, rb in robust.items():
    N = np.column_stack([rb["nominal"]["iae"], rb["nominal"]["thd"]])
    P = {case: np.column_stack([m["iae"], m["thd"]]) for case, m in rb["moved"].items()}
    display(plots.objective_shifts(fronts[s_, 0], N, P, labels=list(keys), title=f"{s_}: ±20 %"))

# %%
# Checks: no perturbed or loaded run fails; the IAE of the min-f1 solution, which sits
# on the speed-limit floor, moves by less than 1 % for ±20 % parameter errors, and f2
# moves by more than f1: f2 is the fragile objective.
for s_, rb in robust.items():
    assert not np.any(rb["loaded"].objectives["failed"]), s_
    assert not any(np.any(m["failed"]) for m in rb["moved"].values()), s_
    d_f1, d_f2 = rb["worst"]
    assert d_f1[0] < 0.01 and d_f2.max() > d_f1.max(), s_

# %% [markdown]
# **Which integrator rejects the load?** It is tempting to credit the position PID's
# integral action. Take it away: a pure P controller, `kp = 1500 1/s, ki = kd = 0`, under
# the same load step. The speed PI sits between the position controller and the motor,
# and *its* integrator supplies the steady torque: at rest the speed error must average
# zero, so the position error, `omega_ref / kp`, goes to zero too. Take the speed PI's
# integrator away instead (`ki = 0` in the speed PI) and the load is no longer rejected.
# What the position integrator adds is the next order: a load that *ramps* (here 20 mN m
# over 0.1 s, as a staircase of small steps) needs a steady speed-loop error, and only
# an integrator in the position loop drives the position error to zero then.

# %%
G_pi = np.array([G_stiff, [1500.0, 1e6, 0.0]])  # P, and PI in the position loop
ramp_traj = trajectory
for k in range(100):  # 20 mN m in 100 steps of 0.2 mN m, 1 ms apart, from 0.5 s
    ramp_traj = ramp_traj.with_load_step(t_load + 1e-3 * k, TL_step * (k + 1) / 100)
load_rej = {}
for s_ in ("six-step", "foc"):
    sp0 = [SPEED[s_][0], 0.0]  # the speed PI without its integrator
    r_step = simulate(s_, G_pi, trajectory=load_traj)
    r_noint = simulate(s_, G_stiff, speed_gains=sp0, trajectory=load_traj)
    r_ramp = simulate(s_, G_pi, trajectory=ramp_traj)
    lag = (r_ramp.t > 0.55) & (r_ramp.t < 0.6)  # the second half of the ramp
    load_rej[s_] = {
        "step, P": abs(r_step.theta_ref[0, -1] - r_step.theta_m[0, -1]),
        "step, P, speed PI without ki": abs(r_noint.theta_ref[-1] - r_noint.theta_m[-1]),
        "ramp, P": np.abs(r_ramp.theta_ref[0, lag] - r_ramp.theta_m[0, lag]).mean(),
        "ramp, PI": np.abs(r_ramp.theta_ref[1, lag] - r_ramp.theta_m[1, lag]).mean(),
    }
for s_, v in load_rej.items():
    print(f"{s_:8s}: " + ", ".join(f"{k} {1e6 * x:.1f} µrad" for k, x in v.items()))

# %%
# Checks: with a pure P position controller the load step is rejected to within 0.1 mrad
# at 0.6 s (the speed PI's integrator); without the speed integrator the error is ten
# times larger; on the ramp the position integrator cuts the mean error at least fivefold.
for s_, v in load_rej.items():
    assert v["step, P"] < 1e-4, s_
    assert v["step, P, speed PI without ki"] > 10 * v["step, P"], s_
    assert v["ramp, PI"] < 0.2 * v["ramp, P"], s_

# %% [markdown]
# The IAE of the solutions near the floor barely moves with the motor: the speed limit
# sets it, and the speed loop delivers `w_max` with any of these motors. f2 moves by up to
# some ten to twenty per cent: a lighter rotor or a smaller `R` makes the acceleration
# pulses sharper. A front is a statement about one model; its ranking can change on the
# real motor. Try it on the panel: the sliders move `R`, `J` and `ke` and add a load step,
# with the controllers kept; the arrows show where the three FOC solutions go.

# %%
ch_foc = select_solutions(fronts["foc", 0])
panel = robustness_panel(
    "foc", fronts["foc", 0], [ch_foc[k].gains for k in keys], labels=list(keys),
    trajectory=trajectory, t_load=t_load,
)  # fmt: skip
moved_J = panel.settings(J=0.8, load=20.0)  # a lighter rotor and the load step
assert np.allclose(panel.nominal[:, 0], robust["foc"]["nominal"]["iae"], rtol=1e-9)
assert abs(moved_J[0, 0] / panel.nominal[0, 0] - 1) < 0.01  # f1 at the floor barely moves
panel

# %% [markdown]
# ## 6. How much of a front is the seed?
#
# Lecture 6 warned that one run of the paper's size is one draw. Here are all the seeds:
# per scheme, the best f1, the lowest f2, the breadth (the relative range of f1 and the
# range of f2) and the hypervolume against one reference point common to all the runs.

# %%
ref_all = common_ref([F_ for _, F_ in fronts.values()])


def spread(F):
    """Relative range of f1 (max/min - 1) and the range of f2 of a front."""
    return F[:, 0].max() / F[:, 0].min() - 1.0, F[:, 1].max() - F[:, 1].min()


seed_tab = {
    s_: np.array([
        (F_[:, 0].min(), F_[:, 1].min(), *spread(F_), hypervolume(F_, ref_all))
        for F_ in (fronts[s_, sd][1] for sd in SEEDS)
    ])
    for s_ in ("six-step", "foc")
}  # fmt: skip
rows = ["| scheme | seed | best f1 (rad s) | lowest f2 (-) | f1 spread (%) | f2 range (-) | "
        "hypervolume (rad s) |", "|---" * 7 + "|"]  # fmt: skip
for s_, tab in seed_tab.items():
    for sd, (f1, f2, sp1, sp2, hv) in zip(SEEDS, tab, strict=True):
        rows.append(
            f"| {s_} | {sd} | {f1:.5f} | {f2:.3f} | {100 * sp1:.2f} | {sp2:.2f} | {hv:.4g} |"
        )
for s_, tab in seed_tab.items():
    lo, hi = tab.min(axis=0), tab.max(axis=0)
    rows.append(
        f"| **{s_}, range** | {SEEDS[0]}-{SEEDS[-1]} | {lo[0]:.5f}-{hi[0]:.5f} | "
        f"{lo[1]:.2f}-{hi[1]:.2f} | {100 * lo[2]:.2f}-{100 * hi[2]:.2f} | "
        f"{lo[3]:.2f}-{hi[3]:.2f} | {lo[4]:.3g}-{hi[4]:.3g} |"
    )
display(Markdown("\n".join(rows)))

# %%
plots.fronts_over_seeds(
    {lab: [fronts[s_, sd][1] for sd in SEEDS] for s_, lab in (("six-step",) * 2, ("foc", "FOC"))},
    title="The paper's motor: every seed's front",
)

# %%
# Checks: the best f1 of a scheme is reproducible across seeds; in a full run the lowest
# f2 is not: its range over seeds exceeds the gap between the schemes in seed 0.
for s_, tab in seed_tab.items():
    assert np.all(np.isfinite(tab)), s_
    if not QUICK:
        assert np.ptp(tab[:, 0]) < 1e-3 * tab[:, 0].min(), s_
        assert np.ptp(tab[:, 1]) > abs(seed_tab["six-step"][0, 1] - seed_tab["foc"][0, 1]), s_

# %% [markdown]
# The best f1 is the same in every run to a few parts in 10^4: the search finds the
# speed-limited floor every time. The low-f2 end is not reproducible: whether a run
# reaches the slow, low-`kp` solutions decides its lowest f2 and its breadth, and that
# changes from seed to seed by more than the difference between the schemes in any one
# run. A claim about a front's shape is therefore a claim about a *distribution* over
# seeds, and one run, as in the paper, shows one draw of it.
#
# ## 7. The paper's claims, one by one
#
# Each claim of section IV (and the conclusion), the number that tests it, and two
# verdicts: for **one run** (seed 0, as the paper has one run per scheme) and **across
# the seeds** of section 6. A claim about fronts is *confirmed* across seeds only if it
# holds in every seed, *refuted* if in none, and otherwise *not decidable* from runs of
# this size (the count says how split it is). All verdicts hold **under this reading of
# f2**: a 50 Hz band split of the torque of a run on the step reference (lecture 6).
# Another reading of the torque objective, or a smooth reference, can change them:
# section 8 decides the front claims under two more readings and on a smooth reference,
# over 20 seeds.
#
# First the figures the verdicts need: the three chosen FOC solutions (2, 4 and 6, as in
# the paper) and six-step's boundary solutions, simulated for every seed.

# %%
def chosen_metrics(scheme, X_, F_):
    """Mean settling time (s) and final error (rad) of the paper's chosen solutions."""
    if scheme == "foc" and len(F_) >= 6:
        idx = [1, 3, 5]  # the paper's FOC solutions 2, 4, 6
    else:
        ch = select_solutions((X_, F_))
        idx = [ch["min_f1"].index, ch["min_f2"].index]  # six-step: solution 1 and the last
    r = simulate(scheme, X_[idx], trajectory=trajectory)
    out = []
    for j in range(len(idx)):
        mm = obj.move_metrics(r.t, r.theta_m[j], trajectory)
        settle = mm[np.isfinite(mm[:, 0]), 0]
        out.append((settle.mean() if settle.size else math.inf, r.objectives["final_error"][j]))
    return np.array(out), r.objectives["thd"]


chosen = {(s_, sd): chosen_metrics(s_, *fronts[s_, sd]) for s_, sd in fronts}
ZERO = 1e-4  # rad: a final error below 0.1 mrad (a 16-bit encoder's step is 96 µrad) is zero
r10 = {name: ripple[name, 0.01][1] for name in DRIVES}  # cruise ripple at 10 mN m (N m)


def ripple_verdict(ratio, claim="less"):
    """Verdict on "FOC has less (or more) ripple" from the ratio FOC / six-step of RMS."""
    if 0.8 <= ratio <= 1.25:
        return f"no clear difference (FOC/six-step = {ratio:.2f})"
    holds = ratio < 0.8 if claim == "less" else ratio > 1.25
    return f"{'confirmed' if holds else 'refuted'} (FOC/six-step = {ratio:.2f})"


def across(holds):
    """Verdict across seeds from one bool per seed."""
    k, n = int(np.sum(holds)), len(holds)
    if k == n:
        return f"confirmed in all {n} seeds"
    if k == 0:
        return f"refuted in all {n} seeds"
    return f"not decidable: holds in {k} of {n} seeds"


def one(ok, yes="confirmed", no="refuted"):
    return yes if ok else no


def claim_verdicts(fr, ch):
    """The claims, each as (claim, evidence, verdict for seed 0, verdict across seeds),
    from the fronts ``fr[scheme, seed]`` and chosen-solution figures ``ch`` of one reading
    of f2. Claims about the drive itself (the cruise ripple) need no seeds."""
    F6_, Ff_ = fr["six-step", 0][1], fr["foc", 0][1]
    lower = [fr["foc", sd][1][:, 1].min() < fr["six-step", sd][1][:, 1].min() for sd in SEEDS]
    tight = [foc_lower(fr["six-step", sd][1], fr["foc", sd][1], TIGHT) > 0.5 for sd in SEEDS]
    d_f1 = [fr["foc", sd][1][:, 0].min() / fr["six-step", sd][1][:, 0].min() - 1 for sd in SEEDS]
    broader = [all(np.greater(spread(fr["foc", sd][1]), spread(fr["six-step", sd][1])))
               for sd in SEEDS]  # fmt: skip
    zero_foc = [bool(np.all(ch["foc", sd][0][:, 1] < ZERO)) for sd in SEEDS]
    f2_order = [bool(np.all(np.diff(ch["foc", sd][1]) < 0)) for sd in SEEDS]
    settle_order = [bool(np.all(np.diff(ch["foc", sd][0][:, 0]) >= 0)) for sd in SEEDS]
    six_faster = [ch["six-step", sd][0][0, 0] <= ch["six-step", sd][0][-1, 0] for sd in SEEDS]
    six_err = np.array([ch["six-step", sd][0][:, 1] for sd in SEEDS])  # (seeds, 2) rad
    zero6 = six_err.max(axis=1) < ZERO  # both final errors zero for any purpose
    last_lower = six_err[:, 1] <= six_err[:, 0]
    undecided = "not decidable: |difference| < 1 %, and its sign follows the speed PI (sec. 4)"
    ratio_paper = r10["FOC, paper's motor"] / r10["six-step, paper's motor"]
    ratio_sine = r10["FOC, sinusoidal EMF"] / r10["six-step, sinusoidal EMF"]
    c_paper, c_six = ripple["FOC, paper's motor", 0.0][2], ripple["six-step, paper's motor", 0.0][2]
    ripple_v = (f"paper's motor: {ripple_verdict(ratio_paper)}; sinusoidal EMF: "
                f"{ripple_verdict(ratio_sine)}")  # fmt: skip
    fig11_v = (f"higher: {ripple_verdict(ratio_paper, 'more')}; persistent: "
               f"{one(c_paper < c_six)}")  # fmt: skip
    return {
        "lower_f2": (
            "FOC has lower torque distortion (its front reaches the lower f2)",
            f"lowest f2, seed 0: six-step {F6_[:, 1].min():.3f}, FOC {Ff_[:, 1].min():.3f}",
            one(lower[0]), across(lower),
        ),
        "tight_f2": (
            "(the same at tight tracking: best f2 within 0.2 % of the best f1 both reach)",
            f"seed 0: FOC lower on {100 * foc_lower(F6_, Ff_, TIGHT):.0f} % of the requirements",
            one(tight[0]), across(tight),
        ),
        "ripple": (
            "(the same on the ripple itself: cruising at 100 rad/s under 10 mN m, sec. 3)",
            "ripple RMS (mN m): " + ", ".join(f"{k} {1e3 * v:.2f}" for k, v in r10.items()),
            ripple_v, "a property of the drive: no seeds",
        ),
        "position": (
            "FOC achieves superior position control",
            f"best f1, FOC/six-step - 1: seed 0 {100 * d_f1[0]:+.2f} %, over the seeds "
            f"{100 * min(d_f1):+.2f} to {100 * max(d_f1):+.2f} %",
            undecided if abs(d_f1[0]) < 0.01 else one(d_f1[0] < 0),
            undecided if max(map(abs, d_f1)) < 0.01 else across([d < 0 for d in d_f1]),
        ),
        "broader": (
            "FOC provides a broader range of solutions (f1 spread and f2 range both larger)",
            f"seed 0: f1 spread six-step {100 * spread(F6_)[0]:.2f} %, FOC "
            f"{100 * spread(Ff_)[0]:.2f} %; f2 range six-step {spread(F6_)[1]:.2f}, FOC "
            f"{spread(Ff_)[1]:.2f}",
            one(broader[0]), across(broader),
        ),
        "zero_error": (
            "All chosen FOC solutions converge with zero steady-state error",
            "final errors, seed 0: " + ", ".join(f"{v:.1e}" for v in ch["foc", 0][0][:, 1])
            + " rad",
            one(zero_foc[0]), across(zero_foc),
        ),
        "foc_order": (
            "FOC: solution 2 fastest with most ripple, solution 6 slowest with least",
            "seed 0, settling (ms): " + ", ".join(f"{1e3 * v:.1f}" for v in ch["foc", 0][0][:, 0])
            + "; f2: " + ", ".join(f"{v:.3f}" for v in ch["foc", 0][1]),
            f"f2 order {one(f2_order[0])}; settling order {one(settle_order[0])}",
            f"f2 order {across(f2_order)} (by construction); settling order "
            f"{across(settle_order)}",
        ),
        "fig11": (
            "FOC torque ripple higher, more irregular and persistent (Fig. 11)",
            f"no-load crest factor six-step {c_six:.1f}, FOC {c_paper:.1f}; RMS as above",
            fig11_v, "a property of the drive: no seeds",
        ),
        "six_step": (
            "Six-step: solution 1 faster, the last solution lowest steady-state error (Fig. 8)",
            f"seed 0: settling {1e3 * ch['six-step', 0][0][0, 0]:.1f} vs "
            f"{1e3 * ch['six-step', 0][0][-1, 0]:.1f} ms; final error "
            f"{six_err[0, 0]:.1e} vs {six_err[0, 1]:.1e} rad",
            f"faster: {one(six_faster[0])}; lowest error: "
            + ("not decidable, both zero for any purpose" if six_err[0].max() < ZERO
               else one(six_err[0, 1] <= six_err[0, 0])),
            f"faster: {across(six_faster)}; lowest error: both zero (not decidable) in "
            f"{int(zero6.sum())} of {len(SEEDS)} seeds"
            + ("" if zero6.all() else f"; of the other {int((~zero6).sum())}: "
               + across(last_lower[~zero6]).replace(f" in all {int((~zero6).sum())} seeds", "")),
        ),
    }  # fmt: skip


VERDICTS = {READING: claim_verdicts(fronts, chosen)}  # reading -> claim -> verdicts
head = "| claim | evidence | " + " | ".join(
    f"seed 0 ({r}) | {len(SEEDS)} seeds ({r})" for r in VERDICTS
) + " |"  # fmt: skip
rows = [head, "|---" * (2 + 2 * len(VERDICTS)) + "|"]
for key, (claim, evidence, *_) in VERDICTS[READING].items():
    cells = " | ".join(f"{v[key][2]} | {v[key][3]}" for v in VERDICTS.values())
    rows.append(f"| {claim} | {evidence} | {cells} |")
display(Markdown("\n".join(rows)))

# %% [markdown]
# What the full run shows (8 seeds), and why, under this reading of f2:
#
# 1. **Lower torque distortion.** For one run the table gives that run's answer (seed 0:
#    six-step reaches the lower f2). Across seeds it is *not decidable*: FOC's front
#    reaches the lower f2 in some seeds and not in others, because the low-f2 end is
#    where one run of 10 x 30 happens to search, not a property of the drive (section
#    6). What holds in every seed is the comparison at *tight* tracking (the fast ends
#    every run finds) and at equal gains (the sweep of section 3): there FOC's f2 is
#    lower. On the ripple itself the answer depends on the motor: on the paper's
#    trapezoidal-EMF motor FOC's sixth harmonic is about as large as six-step's
#    commutation ripple; with a sinusoidal EMF FOC has two to three times less. So the
#    claim holds for the matched drive, and the paper's own measure f2 barely shows it:
#    it is dominated by the motion.
# 2. **Superior position control.** *Not decidable*, for one run and across seeds: the
#    best f1 of the two schemes differ by less than 1 %, and the sign of the difference
#    follows the speed PI under the position loop (section 4). The IAE measures the
#    speed limit.
# 3. **Broader front.** For one run and across seeds the table says *refuted*:
#    six-step's front spans at least as much f1, or as much f2, in every seed. The
#    breadth of a 300-evaluation front is set by how far the search got towards low
#    `kp`, and six-step's slow end (ringing, low-`kp` solutions) lies further out.
# 4. **Zero steady-state error of the chosen FOC solutions.** For one run *confirmed*:
#    integral action and well-damped loops end the final hold within a micro-radian.
#    Across seeds *not decidable*: in a run whose front reaches the slow, low-`kp` end,
#    the paper's solution 6 is such a slow solution and is still moving at 0.6 s (the
#    table counts the seeds). "Zero" here means below 0.1 mrad, about one step of a 16-bit
#    encoder.
# 5. **Fig. 11: FOC's ripple higher, more irregular and persistent.** On the paper's
#    motor it is not clearly higher in RMS, but it is *persistent*: a sixth-harmonic
#    oscillation at every speed (lecture 7), where six-step's ripple comes in commutation
#    spikes. That is what FOC on a trapezoidal-EMF machine does, and it suggests that the
#    paper's FOC also drove the trapezoidal model. With a sinusoidal EMF it is gone.
# 6. **Solution 2 fastest and roughest, solution 6 slowest and smoothest.** The f2 order
#    holds by construction of a two-objective front sorted by f1; the settling times of
#    the three differ by about a millisecond, and their order is not always the f1 order.
# 7. **Six-step: solution 1 faster, the last one with the lowest steady-state error.**
#    Faster: as the table says. Lowest error: in seed 0 *not decidable*: the two final
#    errors, some 1e-14 rad and 4e-7 rad, are both zero for any purpose (a 16-bit
#    encoder resolves 96 µrad), so neither solution has the lower error in any sense a
#    drive could measure; the same holds in most seeds. Where a run's front reaches the
#    slow, ringing end (lecture 6), its last solution has not settled by 0.6 s, and the
#    claim is refuted there.

# %%
# Checks: the table says what the text says (full run; the quick run's 4-generation
# fronts are not converged). Every verdict is decided under the stated reading of f2.
v = VERDICTS[READING]
if not QUICK:
    assert v["lower_f2"][3].startswith("not decidable")  # point 1, across seeds
    assert v["tight_f2"][2] == "confirmed" and v["tight_f2"][3].startswith("confirmed")
    assert v["position"][2].startswith("not decidable") and v["position"][3].startswith("not")
    assert v["broader"][2] == "refuted" and v["broader"][3].startswith("refuted")  # point 3
    assert v["zero_error"][2] == "confirmed" and v["zero_error"][3].startswith("not")  # 4
    assert "settling order not decidable" in v["foc_order"][3]  # point 6
    assert "not decidable, both zero" in v["six_step"][2]  # point 7
    assert "both zero (not decidable) in" in v["six_step"][3] and "refuted" in v["six_step"][3]
# Point 1 and 5: drive properties, which need no converged front.
assert v["ripple"][2].startswith("paper's motor: no clear difference")
assert "sinusoidal EMF: confirmed" in v["ripple"][2]
assert "persistent: confirmed" in v["fig11"][2]

# %% [markdown]
# ## 8. The claims under three readings, over 20 seeds
#
# Section 7 decided the claims under one reading of f2, the paper's. Two other readings of
# "THD of the torque" are as defensible (`objectives.READINGS`), and the step reference
# has one of its own alternatives too:
#
# * `band:50`: `sqrt(E_high / E_low)`, the torque's energy above 50 Hz over that below (-):
#   the paper's reading, that of sections 1-7;
# * `hold:0.005`: the AC RMS of the torque in the second half of each hold, the run made
#   under a constant load of 5 mN m (N m): the gimbal's case, holding still against a load;
# * `harmonic:6`: the RMS of the torque's sixth harmonic of the electrical angle while the
#   motor cruises (N m): the commutation ripple itself;
#
# each on the paper's `steps` and on `smooth`, jerk-limited moves at half the speed limit
# that the drive can follow, so that f1 measures tracking rather than the speed limit. The
# study `notebooks/studies/claims.json` is that grid: 20 seeds x 2 schemes x 3 readings x 2
# references, every run NSGA-II at the paper's budget (10 x 30), 240 runs. `make study` runs
# it (`python -m bldc_course study notebooks/studies/claims.json --out
# notebooks/results/claims-study`, about 3.5 minutes on two cores; a rerun computes only the
# runs not yet in the folder). When its table is there this section loads it; otherwise it
# computes a small study live, with the same code (3 seeds, 6 x 4): that shows how the
# table is made, and decides nothing.

# %%
import json
import platform
import tempfile
from collections import defaultdict
from importlib import metadata
from pathlib import Path

import bldc_course
from bldc_course import study

NB_DIR = Path.cwd() if (Path.cwd() / "studies").is_dir() else (
    Path(bldc_course.__file__).resolve().parents[1] / "notebooks")  # fmt: skip
CLAIMS_SPEC = json.loads((NB_DIR / "studies" / "claims.json").read_text(encoding="utf-8"))
STUDY_DIR = NB_DIR / "results" / "claims-study"


def study_rows(spec, folder):
    """A study's rows of the spec's runs (read_table), and its fronts per (reading,
    reference, scheme, seed), sorted by f1, and the seeds in which every run is there."""
    keys = [study.point_key(p) for p in study.grid(spec)]
    rows_ = [r for r in study.read_table(folder, keys) if r["key"] in set(keys)]
    pts = defaultdict(list)
    for r in rows_:
        if r["solution"] >= 0:  # -1: a run that found no feasible gains
            pts[r["objective"], r["reference"], r["scheme"], r["seed"]].append((r["f1"], r["f2"]))
    fr = {k: np.array(sorted(p)) for k, p in pts.items()}
    cases = [(rd, ref) for rd in spec["readings"] for ref in spec["references"]]
    sds = [sd for sd in spec["seeds"] if all((rd, ref, s_, sd) in fr for rd, ref in cases
                                             for s_ in ("six-step", "foc"))]  # fmt: skip
    return rows_, fr, sds, len(keys)


LOADED = False
if (STUDY_DIR / "study.csv").is_file():
    spec_used = study.check_spec(CLAIMS_SPEC)
    rows_study, study_fronts, seeds, n_runs = study_rows(spec_used, STUDY_DIR)
    LOADED = bool(seeds)  # a study stopped before one seed was complete: the small one
    study_note = f"the study of `make study`, loaded from {STUDY_DIR}"
if not LOADED:
    spec_used = study.check_spec(
        {**CLAIMS_SPEC, "name": "claims-small", "seeds": [0, 1, 2], "budgets": [[6, 4]]}
    )
    with tempfile.TemporaryDirectory(prefix="claims-small-") as tmp:
        info = study.run_study(spec_used, tmp, serial=True, progress=False)
        rows_study, study_fronts, seeds, n_runs = study_rows(spec_used, tmp)
    assert info["computed"] == info["total"] and not info["failed"], info
    study_note = ("a SMALL study computed live (3 seeds, 6 x 4), which decides nothing: "
                  "`make study` gives the 20-seed figures")  # fmt: skip
S_READINGS, S_REFS = spec_used["readings"], spec_used["references"]
CASES = [(rd, ref) for rd in S_READINGS for ref in S_REFS]
f2_unit = {r["objective"]: r["objective_unit"] for r in rows_study}
budget = spec_used["budgets"][0]
print(f"{study_note}: {len({r['key'] for r in rows_study})} of {n_runs} runs, "
      f"{len(rows_study)} rows; seeds with every run: {len(seeds)}; budget "
      f"{budget[0]} x {budget[1]}")  # fmt: skip

# %% [markdown]
# Each claim is a yes or no per seed, from that seed's two fronts (section 7's tests):
#
# * **lower f2**: FOC's front reaches the lower f2;
# * **tight**: at tight tracking (requirements within 0.2 % of the best f1 both reach,
#   section 2) FOC's best f2 is lower on most requirements;
# * **position**: FOC's best f1 is lower;
# * **broader**: FOC's front has the larger f1 spread *and* the larger f2 range.
#
# The figure is the share of the seeds in which the claim holds, with a 95 % bootstrap
# interval over the seeds (the seeds resampled with replacement 10 000 times, numpy's
# `default_rng(0)`, the 2.5 and 97.5 percentiles of the share). **The verdict rule:**
# *confirmed* if the interval lies above 0.5 (the claim holds in most runs, beyond what
# the draw of seeds explains), *refuted* if it lies below 0.5, *not decidable* if it
# contains 0.5; with fewer than 10 seeds, no verdict. For **position** the difference must
# also be material: a median difference in best f1 under 1 % is *not decidable*, since the
# speed PI alone moves it by that much (section 4). This rule is looser than section 7's
# (which confirms only what holds in every one of 8 seeds); with 20 seeds the interval
# says how split the seeds are. When a claim holds in all n seeds, the bootstrap interval
# is [1, 1]: a bootstrap cannot reach beyond the seeds it has. The exact binomial bound says
# more there: n of n puts the true share above `0.025^(1/n)`, 0.83 for 20 seeds.
#
# The steady-state-error claims (section 7, points 4 and 7) are not in this table: the
# study keeps each solution's gains and objectives, and the final errors need every chosen
# solution simulated again. They are decided over 8 seeds in section 7, under the paper's
# reading only.

# %%
N_BOOT = 10_000  # bootstrap resamples of the seeds
MIN_SEEDS = 10  # with fewer seeds: no verdict
MATERIAL = 0.01  # a best-f1 difference below 1 % is one the speed PI alone makes (sec. 4)


def boot_share(holds, seed=0):
    """Share (-) of the seeds where a claim holds, with its 95 % percentile-bootstrap
    interval over the seeds (N_BOOT resamples, numpy's default_rng(seed))."""
    h = np.asarray(holds, dtype=float)
    rng = np.random.default_rng(seed)
    boot = h[rng.integers(0, h.size, (N_BOOT, h.size))].mean(axis=1)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return float(h.mean()), float(lo), float(hi)


def rule(lo, hi, n):
    """The verdict rule: from the interval [lo, hi] of a share over n seeds."""
    if n < MIN_SEEDS:
        return f"no verdict ({n} seeds)"
    return "confirmed" if lo > 0.5 else "refuted" if hi < 0.5 else "not decidable"


CLAIMS = {  # key -> (claim, test on one seed's (six-step front, FOC front))
    "lower_f2": ("FOC lower f2", lambda a, b: b[:, 1].min() < a[:, 1].min()),
    "tight_f2": ("tight", lambda a, b: foc_lower(a, b, TIGHT) > 0.5),
    "position": ("position (lower f1)", lambda a, b: b[:, 0].min() < a[:, 0].min()),
    "broader": ("broader", lambda a, b: bool(np.all(np.greater(spread(b), spread(a))))),
}
claims_tab, d_best_f1, low_f2 = {}, {}, {}  # (reading, reference[, claim]) -> ...
for rd, ref in CASES:
    A = [study_fronts[rd, ref, "six-step", sd] for sd in seeds]
    B = [study_fronts[rd, ref, "foc", sd] for sd in seeds]
    d_best_f1[rd, ref] = np.array([b[:, 0].min() / a[:, 0].min() - 1 for a, b in zip(A, B)])  # noqa: B905
    low_f2[rd, ref] = [np.median([F_[:, 1].min() for F_ in AB]) for AB in (A, B)]
    for key, (_, test) in CLAIMS.items():
        holds = np.array([bool(test(a, b)) for a, b in zip(A, B)], dtype=bool)  # noqa: B905
        share_, lo, hi = boot_share(holds) if len(seeds) else (math.nan,) * 3
        verdict = rule(lo, hi, len(seeds))
        small_d = abs(np.median(d_best_f1[rd, ref])) < MATERIAL
        if key == "position" and verdict in ("confirmed", "refuted") and small_d:
            verdict = "not decidable (< 1 %)"
        claims_tab[rd, ref, key] = dict(holds=holds, share=share_, lo=lo, hi=hi, verdict=verdict)

rows = ["| reading of f2 | reference | seeds | " + " | ".join(c for c, _ in CLAIMS.values())
        + " | lowest f2, median: six-step, FOC | best f1, FOC/six-step - 1: median (range) |",
        "|---" * (5 + len(CLAIMS)) + "|"]  # fmt: skip
for rd, ref in CASES:
    cells = " | ".join(
        f"**{c['verdict']}**: {c['share']:.2f} [{c['lo']:.2f}, {c['hi']:.2f}]"
        for c in (claims_tab[rd, ref, k] for k in CLAIMS)
    )
    d_ = 100 * d_best_f1[rd, ref]
    k_, u_ = (1e3, "mN m") if f2_unit[rd] == "N m" else (1.0, f2_unit[rd])
    rows.append(
        f"| {rd} | {ref} | {len(seeds)} | {cells} | {k_ * low_f2[rd, ref][0]:.3g}, "
        f"{k_ * low_f2[rd, ref][1]:.3g} {u_} | {np.median(d_):+.2f} % ({d_.min():+.2f} to "
        f"{d_.max():+.2f} %) |"
    )
display(Markdown(f"*From {study_note}.* Share of seeds where the claim holds "
                 "[95 % bootstrap interval]; the verdict by the rule above.\n\n"
                 + "\n".join(rows)))  # fmt: skip

# %% [markdown]
# Why FOC's best f1 is lower on the smooth reference: its speed loop is wider (the refined
# PIs of lecture 4 with FOC's current loops inside), and the search box of the position
# PID, which scales with the speed loop's bandwidth (lecture 6), reaches further; on the
# smooth reference both fronts' fast ends sit near the top of their box in `kp`.

# %%
boxes = {s_: default_position_bounds(s_) for s_ in ("six-step", "foc")}
best_kp = {}  # (reading, reference, scheme, seed) -> (best f1, its kp)
for r in rows_study:
    k_ = (r["objective"], r["reference"], r["scheme"], r["seed"])
    if r["solution"] >= 0 and (k_ not in best_kp or r["f1"] < best_kp[k_][0]):
        best_kp[k_] = (r["f1"], r["kp"])
kp_top = {  # the best-f1 solution's kp over the box's top, median over the seeds (-)
    (rd, ref, s_): np.median([best_kp[rd, ref, s_, sd][1] for sd in seeds]) / b.kp[1]
    for rd, ref in CASES
    for s_, b in boxes.items()
}
for s_, b in boxes.items():
    print(f"{s_:8s}: speed-loop bandwidth {b.speed_bandwidth_hz:.0f} Hz, box kp up to "
          f"{b.kp[1]:.0f} 1/s; best-f1 kp / box top, median over seeds: "
          + ", ".join(f"{rd} {ref} {kp_top[rd, ref, s_]:.2f}" for rd, ref in CASES))  # fmt: skip

# %%
# Checks: the table says what its numbers say. Each share is the mean of its seeds' yes
# and no, inside its interval; a claim that holds in all seeds or in none has an interval
# of one point; each verdict follows the rule. The live small study has every run.
if not LOADED:
    assert len(seeds) == len(spec_used["seeds"]), "the small study lacks runs"
for (rd, ref, key), c in claims_tab.items():
    h = c["holds"]
    assert h.shape == (len(seeds),) and c["share"] == h.mean(), (rd, ref, key)
    assert 0.0 <= c["lo"] <= c["share"] <= c["hi"] <= 1.0, (rd, ref, key)
    if h.all() or not h.any():
        assert c["lo"] == c["hi"] == c["share"], (rd, ref, key)
    v = c["verdict"]
    if len(seeds) < MIN_SEEDS:
        assert v.startswith("no verdict"), (rd, ref, key)
    elif key == "position" and abs(np.median(d_best_f1[rd, ref])) < MATERIAL:
        assert v.startswith("not decidable"), (rd, ref, key)
    else:
        assert v == ("confirmed" if c["lo"] > 0.5 else "refuted" if c["hi"] < 0.5
                     else "not decidable"), (rd, ref, key)  # fmt: skip
# The study's paper-reading runs are this lecture's own (section 1: the same problem, the
# same seeds): where the budget and the machine and versions match, the fronts are equal to
# the bit.
here = (platform.node(), np.__version__, metadata.version("pymoo"))
same = LOADED and not QUICK and budget == [POP, N_GEN]
same = same and all((r["machine"], r["numpy"], r["pymoo"]) == here for r in rows_study)
if same:
    both = sorted(set(SEEDS) & set(seeds))
    for s_ in ("six-step", "foc"):
        for sd in both:
            assert np.array_equal(study_fronts["band:50", "steps", s_, sd], fronts[s_, sd][1])
    print(f"the study's band:50 steps fronts of seeds {both} equal section 1's, to the bit")
else:
    print("section 1's fronts not compared with the study's (another budget, machine or "
          "numpy/pymoo, or the small study)")

# %% [markdown]
# What the 20-seed study shows (`make study`; the live small study decides nothing):
#
# 1. **Lower torque distortion** depends on the reading. Under the paper's reading on the
#    step reference it is *not decidable*: FOC's front reaches the lower f2 in half the
#    seeds, 0.50 [0.30, 0.70], as section 7 found over 8; at tight tracking FOC is lower,
#    0.95 [0.85, 1.00], *confirmed*. On the smooth reference the band split sees FOC lower
#    in 19 of 20 seeds, *confirmed*. Read as the ripple in the holds under a load
#    (`hold:0.005`), FOC is lower in every seed on both references, half six-step's
#    (0.21 against 0.42 mN m): *confirmed*. Read as the sixth harmonic while cruising
#    (`harmonic:6`), six-step is lower in every seed on both references, 0.00 [0.00,
#    0.00]: *refuted*: on the paper's trapezoidal-EMF motor FOC's sinusoidal currents make
#    a sixth harmonic of their own (section 3, lecture 7). At tight tracking on the smooth
#    reference FOC's is the lower all the same: its front reaches six-step's best f1 with
#    tracking to spare, and six-step gets its low harmonic only on its slow solutions.
# 2. **Superior position control.** FOC's best f1 is lower in every seed under every
#    reading. On the step reference by 0.2-0.7 %, which the speed PI alone reverses
#    (section 4): *not decidable*. On the smooth reference, where f1 measures tracking,
#    by 17-33 %: *confirmed*, for the drives as designed, the speed loop included: FOC's
#    is 1.6 times wider and its fast end sits near the top of a box that reaches 1.4 times
#    six-step's `kp`. This study does not separate the commutation scheme from the speed
#    loop under it.
# 3. **Broader front.** *Refuted* under five of the six pairs (FOC broader in 0 to 20 % of
#    the seeds); *not decidable* for the sixth harmonic on steps, 0.40 [0.20, 0.60].
#
# Section 7's front verdicts belong to the `band:50`, `steps` row (the paper's reading),
# over 8 seeds and under its stricter every-seed rule; the other five rows are the other
# questions a reader of the paper may have meant by "torque distortion" and "position
# control".

# %%
# Checks, on the 20-seed study only (a small one decides nothing): the findings above.
if len(seeds) >= 20:
    T = claims_tab
    c = T["band:50", "steps", "lower_f2"]
    assert c["lo"] < 0.5 < c["hi"] and c["verdict"] == "not decidable"  # point 1
    assert T["band:50", "steps", "tight_f2"]["verdict"] == "confirmed"
    assert T["band:50", "smooth", "lower_f2"]["verdict"] == "confirmed"
    assert T["harmonic:6", "smooth", "tight_f2"]["verdict"] == "confirmed"
    for ref in S_REFS:
        assert T["hold:0.005", ref, "lower_f2"]["holds"].all()  # FOC lower in every seed
        assert not T["harmonic:6", ref, "lower_f2"]["holds"].any()  # six-step lower in every
        for rd in S_READINGS:  # point 2
            assert T[rd, ref, "position"]["holds"].all(), (rd, ref)
            d_ = np.median(d_best_f1[rd, ref])
            if ref == "steps":
                assert -MATERIAL < d_ < 0 and T[rd, ref, "position"]["verdict"].startswith("not")
            else:
                assert d_ < -0.1 and T[rd, ref, "position"]["verdict"] == "confirmed", (rd, ref)
                assert kp_top[rd, ref, "six-step"] > 0.9 and kp_top[rd, ref, "foc"] > 0.9
    broader_v = [T[rd, ref, "broader"]["verdict"] for rd, ref in CASES]  # point 3
    assert broader_v.count("refuted") == 5 and "confirmed" not in broader_v
    assert T["harmonic:6", "steps", "broader"]["verdict"] == "not decidable"
    assert boxes["foc"].speed_bandwidth_hz > 1.5 * boxes["six-step"].speed_bandwidth_hz
    assert boxes["foc"].kp[1] > 1.35 * boxes["six-step"].kp[1]

# %% [markdown]
# ## 9. Summary
#
# * On common axes the two schemes' fronts start on the same speed-limit floor of f1; the
#   best f1 differ by less than 1 %, with a sign that follows the speed PI: "better
#   position control" cannot be decided while the speed limit sets the IAE.
# * The ripple itself, cruising under load, is a property of the drive: FOC on the
#   paper's trapezoidal-EMF motor has a persistent sixth harmonic about as large as
#   six-step's commutation ripple; FOC on a sinusoidal-EMF motor has the least ripple of
#   the four drives. f2, dominated by the motion's pulses, hardly shows either.
# * Chosen gains near the f1 floor are robust in f1 to ±20 % parameter errors; f2 is the
#   fragile objective. A constant load is rejected by the *speed* PI's integrator; the
#   position integrator adds the tracking of a ramp.
# * One NSGA-II run of the paper's size is one draw: the best f1 is reproducible across
#   seeds, the lowest f2 and the breadth are not. Claims about a front's shape are decided
#   across seeds, and, like every verdict here, under a stated reading of f2.
# * Over 20 seeds (`make study`) the verdicts follow the reading. FOC's lower distortion
#   is not decidable under the paper's reading on steps (0.50 [0.30, 0.70] of the seeds),
#   confirmed for the ripple in a loaded hold (every seed) and refuted for the sixth
#   harmonic while cruising (no seed). Its better position control is confirmed only on a
#   reference the drive can follow (17-33 % lower f1, its wider speed loop included); the
#   broader front is refuted or not decidable under every reading.
#
# ## References
#
# * Vedadi et al. (the paper): Sec. IV (results and comparison), Figs. 6-11; the
#   conclusion.
# * Deb et al., "A fast and elitist multiobjective genetic algorithm: NSGA-II", IEEE TEC
#   6(2), 2002; Zitzler et al., "Performance assessment of multiobjective optimizers",
#   IEEE TEC 7(2), 2003 (hypervolume, comparing fronts).
# * Krishnan, *Permanent Magnet Synchronous and Brushless DC Motor Drives* (CRC 2010):
#   torque ripple of PMSM and BLDC drives.
# * Åström & Murray, *Feedback Systems* (2nd ed.): disturbance rejection and integral
#   action (the internal model principle).
# * Efron & Tibshirani, *An Introduction to the Bootstrap* (Chapman & Hall 1993):
#   percentile intervals (section 8).
# * The pymoo documentation (`NSGA2`, `minimize`, `Problem`); the Dask distributed
#   documentation (`LocalCluster`, `Client`: what `python -m bldc_course study` runs on).
#
# Next: the course ends here. Lectures 1-8 together: the motor model, the power stage,
# linearisation, the speed loop, NSGA-II, the six-step front, FOC, and this comparison.

# %% [markdown]
# ## Exercises
#
# Data for exercise 8.1: the fronts of every seed, as two lists of objective arrays.

# %%
fronts_six = [fronts["six-step", sd][1] for sd in SEEDS]  # F (m, 2) per seed
fronts_foc = [fronts["foc", sd][1] for sd in SEEDS]

# %% [raw]
# # BEGIN QUESTION
# name: l08_seed_share
# points: 2

# %% [markdown]
# **Exercise 8.1 -- a claim across seeds.** Write a function `my_share(F_a, F_b)` that
# takes two lists of fronts, one front per seed (the same seeds in the same order; each
# an array of rows `[f1, f2]`), and returns the share of the seeds (0..1) in which front
# `b` reaches a lower f2 than front `a`. `my_share(fronts_six, fronts_foc)` then decides
# the claim "FOC reaches the lower f2" across the seeds of section 6.

# %%
# BEGIN SOLUTION
def my_share(F_a, F_b):
    wins = [np.min(fb[:, 1]) < np.min(fa[:, 1]) for fa, fb in zip(F_a, F_b, strict=True)]
    return float(np.mean(wins))
# END SOLUTION


# %% [raw]
# # BEGIN TESTS

# %%
want_ = np.mean([fb[:, 1].min() < fa[:, 1].min() for fa, fb in zip(fronts_six, fronts_foc)])  # noqa: B905
got_ = float(my_share(fronts_six, fronts_foc))
assert 0.0 <= got_ <= 1.0, "a share of seeds lies between 0 and 1"
assert abs(got_ - want_) < 1e-12, "my_share(fronts_six, fronts_foc) is not the share of seeds"

# %%
# four made-up seeds: b lower in seeds 1 and 3 only
A_ = [np.array([[1.0, 2.0], [2.0, 1.0]]), np.array([[1.0, 3.0], [2.0, 2.5]]),
      np.array([[1.0, 2.0], [3.0, 0.5]]), np.array([[1.0, 4.0], [2.0, 3.0]])]  # fmt: skip
B_ = [np.array([[1.0, 1.5]]), np.array([[1.5, 2.0]]), np.array([[1.2, 0.7]]),
      np.array([[1.0, 2.9], [1.1, 2.0]])]  # fmt: skip
assert abs(float(my_share(A_, B_)) - 0.5) < 1e-12, (
    "on four made-up seeds, b lower in two, my_share does not give 0.5"
)

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION

# %% [raw]
# # BEGIN QUESTION
# name: l08_robust_f2
# points: 2

# %% [markdown]
# **Exercise 8.2 -- a robustness figure.** The inertia of the real rotor is not known to
# better than ±20 %. For FOC's knee solution of seed 0, `select_solutions(fronts["foc",
# 0])["knee"].gains`, find the largest relative change of f2 (-, e.g. 0.05 for 5 %) over
# `J x 0.8` and `J x 1.2`, with the speed PI, current PIs and derivative filter kept as
# designed for the nominal motor. Put it in `my_worst_f2`.

# %%
# BEGIN SOLUTION
g_knee = select_solutions(fronts["foc", 0])["knee"].gains
f2_nom = simulate("foc", g_knee, trajectory=trajectory, **kept("foc")).objectives["thd"]
f2_J = [
    simulate("foc", g_knee, motor=trap.scaled(J=f), trajectory=trajectory, **kept("foc"))
    .objectives["thd"]
    for f in (0.8, 1.2)
]
my_worst_f2 = max(abs(v / f2_nom - 1) for v in f2_J)
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
gk_ = select_solutions(fronts["foc", 0])["knee"].gains
d_ = default_gains("foc")
fix_ = dict(speed_gains=d_["speed"], current_gains=d_["current"], loop=LoopCfg(Tf=d_["Tf"]))
motors_ = [trap, trap.scaled(J=0.8), trap.scaled(J=1.2)]
f2s_ = [simulate("foc", gk_, motor=m_, trajectory=trajectory, **fix_).objectives["thd"]
        for m_ in motors_]  # fmt: skip
truth_ = max(abs(f2s_[1] / f2s_[0] - 1), abs(f2s_[2] / f2s_[0] - 1))
assert math.isfinite(float(my_worst_f2)) and float(my_worst_f2) >= 0, (
    "my_worst_f2 must be a non-negative number (-)"
)
assert abs(float(my_worst_f2) - truth_) < 0.02 * truth_ + 1e-4, (
    f"the largest relative change of f2 is not {float(my_worst_f2):.4g} (-; a fraction, "
    "not per cent; both directions of J; the nominal controllers kept)"
)

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION
