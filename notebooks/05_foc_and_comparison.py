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
# # Lecture 5 — FOC, and the comparison of the schemes
#
# **Aim.** Tune the FOC cascade's position PID the same way (the paper's Figs. 7, 10 and
# 11), put both fronts on common axes, and then take the paper's section IV claim by
# claim: is each one confirmed or refuted by this model, and why? Two facts from
# lecture 4 frame the answers: the IAE is pinned from below by the speed limit, and f2 is
# dominated by the motion's own acceleration pulses. A third comes in here: the paper's
# motor has a *trapezoidal* back-EMF, and FOC's sinusoidal currents are not the matched
# drive for it. We therefore also tune both schemes on the same motor with a
# sinusoidal back-EMF. Finally the chosen solutions meet a load step and a motor that is
# 20 % off its data sheet, and a panel lets you dial the gains yourself.
#
# ## Learning goals
# After this lecture you can
#
# 1. explain why sinusoidal currents in a trapezoidal-EMF machine produce a torque
#    ripple at six times the electrical frequency, and compute its size;
# 2. tune the FOC position PID with NSGA-II and read its front against the six-step one,
#    on common axes and with hypervolumes against a common reference point;
# 3. compare two schemes fairly: at comparable tracking, and on the ripple itself
#    rather than on one ratio;
# 4. test each claim of a paper against a figure or a number, and say why a model
#    disagrees where it does;
# 5. check the robustness of tuned gains against a load step and parameter errors.

# %%
import functools
import math
import os
from pathlib import Path

import numpy as np
from IPython.display import Markdown, display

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
from bldc_course.pareto import hypervolume
from bldc_course.plant import back_emf_shape
from bldc_course.runs import REPRODUCE_RTOL, tune_or_load
from bldc_course.widgets import position_pid_panel

POP = 10  # the paper's population size
N_GEN = 4 if QUICK else 30  # generations (the initial population is generation 1)
SEED = 0
RESULTS = Path("results")  # git-ignored; runs are saved and reused, never overwritten
trap = MotorPars()  # the paper's motor: trapezoidal back-EMF
sine = MotorPars(emf_shape="sinusoidal")  # the same motor with a sinusoidal back-EMF
drive = DrivePars()
trajectory = default_trajectory(seed=SEED)
W_MAX = LoopCfg().w_max  # speed-reference limit (rad/s)
# The speed PI of lecture 3 (refined for the paper's motor). The sinusoidal-EMF motor gets
# the same one, so that the EMF shape is the only change (by default `simulate` would use
# the linear design for a motor other than the paper's).
SPEED = {s_: default_gains(s_)["speed"] for s_ in ("six-step", "foc")}
np.set_printoptions(precision=5, suppress=True)

# %% [markdown]
# ## 1. FOC on a trapezoidal-EMF motor: the sixth harmonic
#
# FOC controls `i_d = 0` and `i_q` (lecture 3), so in steady state the phase currents are
# sinusoidal: `i_x = I s_x(theta_e)` with `s_x` the sinusoidal shape of phase `x`. The
# torque is `Te = ke sum_x f_x i_x` (lecture 1). With a sinusoidal back-EMF, `f_x = s_x`
# and `sum_x s_x^2 = 3/2` for every angle: a constant torque. With the paper's
# trapezoidal `f_x`, whose spectrum holds the 5th, 7th, 11th, 13th... harmonics, the
# product does not add up to a constant: the 5th and 7th EMF harmonics beat with the
# fundamental current into a torque ripple at `6 theta_e`, the 11th and 13th at
# `12 theta_e`, and so on.

# %%
theta = np.linspace(0.0, 2 * np.pi, 3600, endpoint=False)
s = back_emf_shape(theta, "sinusoidal")  # the current pattern of FOC, per ampere
T_sine = np.sum(s * s, axis=1)  # Te / (ke I), sinusoidal EMF
T_trap = np.sum(back_emf_shape(theta, "trapezoidal") * s, axis=1)  # trapezoidal EMF
H = np.abs(np.fft.rfft(T_trap)) / theta.size * 2
ripple_pp = (T_trap.max() - T_trap.min()) / T_trap.mean()
print(f"sinusoidal EMF: Te/(ke I) = {T_sine.min():.12f} .. {T_sine.max():.12f}")
print(f"trapezoidal EMF: mean {T_trap.mean():.4f}, peak-to-peak ripple {100 * ripple_pp:.1f} %")
print(
    "harmonics of Te/(ke I) present (order: amplitude):",
    {k: round(float(H[k]), 4) for k in range(1, 25) if H[k] > 1e-6},
)

# %%
# Checks: constant torque for the matched pair; a 6th-harmonic ripple of about 15 %
# peak-to-peak (and only multiples of 6) for FOC currents in the trapezoidal machine.
assert np.allclose(T_sine, 1.5, rtol=0, atol=1e-12)
assert 0.10 < ripple_pp < 0.20
orders = [k for k in range(1, 40) if H[k] > 1e-6]
assert orders[0] == 6 and all(k % 6 == 0 for k in orders)

# %% [markdown]
# This is the *load-proportional* part: it scales with the current. A second part does
# not: at speed, the EMF's 5th and 7th harmonics are voltages the current controllers
# must cancel; what they do not cancel drives harmonic currents, and with them a
# 6th-harmonic torque even without load. Section 6 measures both drives while cruising.
#
# ## 2. The FOC run on the paper's motor (Fig. 7)
#
# The same tuning as lecture 4: population 10, the default trajectory, switching
# inverter, the speed PI of lecture 3 for FOC, and the search box from FOC's speed-loop
# bandwidth. `tuned` is the loader of lecture 4: it reuses a saved run with the same
# settings and checks that the model still gives its front.


# %%


def report(label, run, info):
    how = "loaded from" if info["loaded"] else "tuned and saved to"
    sec = "?" if info["seconds"] is None else f"{info['seconds']:.1f} s"
    print(f"{label}: {how} {info['folder']}, {run.n_eval} evaluations, tuning took {sec}")


def front_table(run):
    rows = ["| solution | kp (1/s) | ki (1/s²) | kd (-) | f1 (rad s) | f2 (-) |", "|---" * 6 + "|"]
    for i, (x, f) in enumerate(zip(run.X, run.F, strict=True)):
        rows.append(f"| {i + 1} | {x[0]:.1f} | {x[1]:.4g} | {x[2]:.3f} | {f[0]:.5f} | {f[1]:.3f} |")
    display(Markdown("\n".join(rows)))


def non_dominated(F):
    return not any(
        np.all(F[j] <= F[i]) and np.any(F[j] < F[i]) for i in range(len(F)) for j in range(len(F))
    )


runs, infos = {}, {}
# `tune_or_load` (in `bldc_course.tuning`) runs NSGA-II, or loads a saved run with the
# same settings whose front this model still reproduces; it never overwrites a run.
tuned = functools.partial(tune_or_load, results=RESULTS, prefix="quick-" if QUICK else "")
runs["FOC"], infos["FOC"] = tuned("foc", "foc", pop_size=POP, n_gen=N_GEN, seed=SEED)
report("FOC, trapezoidal EMF", runs["FOC"], infos["FOC"])
front_table(runs["FOC"])

# %%
choices_foc = select_solutions(runs["FOC"])
plots.pareto_front(runs["FOC"], choices=choices_foc, title="FOC: Pareto front (the paper's Fig. 7)")

# %%
plots.hypervolume_history(runs["FOC"])

# %%
# Checks: a finite, mutually non-dominated front; the archive's hypervolume never falls.
F_foc = runs["FOC"].F
assert len(F_foc) >= 3 and np.all(np.isfinite(F_foc)) and non_dominated(F_foc)
assert np.all(np.diff(runs["FOC"].hv_archive) >= 0)

# %% [markdown]
# ## 3. The paper's three FOC solutions (Figs. 10 and 11)
#
# For FOC the paper does not take the boundaries: "given the wide spread of fitness values
# and the clustering of certain solutions", it picks solutions 2, 4 and 6. We do the
# same on our front (sorted by f1, so the numbers mean the same thing).


# %%


def metrics_table(res, labels):
    rows = [
        "| solution | f1 (rad s) | f2 (-) | mean settling (ms) | max overshoot (%) | "
        "final error (rad) |",
        "|---" * 6 + "|",
    ]
    out = []
    for k, lab in enumerate(labels):
        m = obj.move_metrics(res.t, res.theta_m[k], trajectory)
        o = res.objectives
        out.append((np.nanmean(m[:, 0]), np.max(m[:, 1]), o["final_error"][k]))
        rows.append(
            f"| {lab} | {o['iae'][k]:.5f} | {o['thd'][k]:.3f} | "
            f"{1e3 * out[-1][0]:.1f} | {out[-1][1]:.1f} | {out[-1][2]:.2e} |"
        )
    display(Markdown("\n".join(rows)))
    return np.array(out)


m_foc = len(runs["FOC"].X)
pick_foc = [1, 3, 5] if m_foc >= 6 else [choices_foc[k].index for k in ("min_f1", "knee", "min_f2")]
labels_foc = [f"FOC solution {i + 1}" for i in pick_foc]
res_foc = simulate("foc", runs["FOC"].X[pick_foc], trajectory=trajectory)
met_foc = metrics_table(res_foc, labels_foc)

# %%
plots.position_responses(res_foc, labels_foc, title="FOC: tracked position (the paper's Fig. 10)")

# %%
plots.torque_profiles(
    res_foc, labels_foc, f_cut=obj.F_CUT_DEFAULT, title="FOC: torque profiles (the paper's Fig. 11)"
)

# %%
# Checks: the re-simulation reproduces the front; every chosen FOC solution ends the
# final hold within 0.1 mrad (integral action: zero steady-state error).
assert np.allclose(
    res_foc.objectives["iae"], runs["FOC"].F[pick_foc, 0], rtol=REPRODUCE_RTOL, atol=0.0
)
assert np.all(res_foc.objectives["final_error"] < 1e-4)

# %% [markdown]
# ## 4. The matched drive: the same motor with a sinusoidal back-EMF
#
# To separate "FOC" from "FOC on the wrong motor", both schemes are tuned again on
# `MotorPars(emf_shape="sinusoidal")`: same `R, Ls, ke, J, B, p`, a sinusoidal
# back-EMF, and the same speed PI (lecture 3's, refined for the paper's motor). For
# six-step this motor is now the mismatched one. The six-step run on the
# paper's motor is lecture 4's (loaded when lecture 4 has run, else tuned here).

# %%
runs["six-step"], infos["six-step"] = tuned(
    "six-step", "six-step", pop_size=POP, n_gen=N_GEN, seed=SEED
)
runs["FOC, sine EMF"], infos["FOC, sine EMF"] = tuned(
    "foc-sine", "foc", pop_size=POP, n_gen=N_GEN, seed=SEED, motor=sine, speed_gains=SPEED["foc"]
)
runs["six-step, sine EMF"], infos["six-step, sine EMF"] = tuned(
    "six-step-sine",
    "six-step",
    pop_size=POP,
    n_gen=N_GEN,
    seed=SEED,
    motor=sine,
    speed_gains=SPEED["six-step"],
)
for key in ("six-step", "FOC, sine EMF", "six-step, sine EMF"):
    report(key, runs[key], infos[key])
front_table(runs["FOC, sine EMF"])

# %%
# Checks: every front is finite and mutually non-dominated.
for key, r in runs.items():
    assert len(r.F) >= 3 and np.all(np.isfinite(r.F)) and non_dominated(r.F), key

# %% [markdown]
# ## 5. Both schemes on common axes
#
# Each run's own hypervolume history uses its own reference point (derived from its
# first generation), so those numbers cannot be compared across runs. Against **one**
# reference point they can. First the paper's comparison, both schemes on the paper's
# motor, against the worst f1 and f2 of the two fronts plus 10 % of their spread:

# %%
order = ["six-step", "FOC", "six-step, sine EMF", "FOC, sine EMF"]
names = {
    "six-step": "six-step, paper's motor (trapezoidal EMF)",
    "FOC": "FOC, paper's motor (trapezoidal EMF)",
    "six-step, sine EMF": "six-step, sinusoidal EMF",
    "FOC, sine EMF": "FOC, sinusoidal EMF",
}


def common_ref(keys):
    """The worst f1 and f2 over the fronts of ``keys`` plus 10 % of their spread."""
    P = np.vstack([runs[k].F for k in keys])
    return P.max(axis=0) + 0.1 * (P.max(axis=0) - P.min(axis=0))


ref_pair = common_ref(["six-step", "FOC"])
hv_pair = {k: hypervolume(runs[k].F, ref_pair) for k in ("six-step", "FOC")}
plots.fronts_compared(
    {names[k]: runs[k] for k in ("six-step", "FOC")},
    ref_point=ref_pair,
    title="The paper's motor: six-step (Fig. 6) and FOC (Fig. 7) on common axes",
)

# %% [markdown]
# Then all four drives, against one reference point for all four fronts (solutions not
# numbered; the tables above and below give them):

# %%
ref = common_ref(order)
hv = {k: hypervolume(runs[k].F, ref) for k in order}
plots.fronts_compared({names[k]: runs[k] for k in order}, ref_point=ref, numbers=False)


# %%
def spread(F):
    """Relative range of f1 (max/min - 1) and the range of f2 of a front."""
    return F[:, 0].max() / F[:, 0].min() - 1.0, F[:, 1].max() - F[:, 1].min()


def best_f2(F, x):
    """Attainment: the smallest f2 of the front among its points with f1 <= x (inf if none)."""
    ok = F[:, 0] <= x
    return F[ok, 1].min() if ok.any() else math.inf


rows = [
    "| front | f1 range (rad s) | f1 spread (%) | f2 range (-) | hypervolume (rad s) |",
    "|---|---|---|---|---|",
]
for k in order:
    F = runs[k].F
    sp = spread(F)
    rows.append(
        f"| {names[k]} | {F[:, 0].min():.5f} .. {F[:, 0].max():.5f} | {100 * sp[0]:.2f} | "
        f"{F[:, 1].min():.3f} .. {F[:, 1].max():.3f} | {hv[k]:.4g} |"
    )
display(Markdown("\n".join(rows)))
print(f"common reference point of the four: f1 = {ref[0]:.5f} rad s, f2 = {ref[1]:.4f}")
print(
    f"paper's motor alone (reference {np.round(ref_pair, 5)}): hypervolume six-step "
    f"{hv_pair['six-step']:.4g}, FOC {hv_pair['FOC']:.4g} rad s"
)

# %% [markdown]
# A fair comparison at **comparable tracking**: for a tracking requirement `f1 <= x`, the
# best f2 each front offers (`best_f2`). The requirements both fronts can meet start at
# `x0`, the larger of the two best f1, and run up to the slowest point of either front
# (beyond it neither improves). Two fronts need not overlap in f1 for this: when one
# lies wholly at lower f1, every requirement it meets is met by its whole front. Two
# views: the *tight* requirements, within `TIGHT` = 0.2 % of `x0` (the fast ends, which
# every run finds, see the seed study below), and all of them.

# %%
TIGHT = 0.002  # tight tracking: requirements within 0.2 % of x0 (-)


def attainment(Fa, Fb, band=None, n=200):
    """Grid of requirements x (rad s) from x0 = the larger best f1 to x0 (1 + band), or to
    the slowest point of either front, and the best f2 of each front at each x."""
    lo = max(Fa[:, 0].min(), Fb[:, 0].min())
    hi = lo * (1 + band) if band else max(Fa[:, 0].max(), Fb[:, 0].max())
    xs = np.linspace(lo, hi, n) if hi > lo else np.array([lo])
    return xs, np.array([best_f2(Fa, x) for x in xs]), np.array([best_f2(Fb, x) for x in xs])


def foc_lower(F_six, F_foc, band=None):
    """Share (-) of the requirements where FOC's best f2 is below six-step's."""
    _xs, g_six, g_foc = attainment(F_six, F_foc, band)
    return float(np.mean(g_foc < g_six))


att = {}
for motor_name, a, b in (
    ("paper's motor", "six-step", "FOC"),
    ("sinusoidal EMF", "six-step, sine EMF", "FOC, sine EMF"),
):
    Fa, Fb = runs[a].F, runs[b].F
    overlap = min(Fa[:, 0].max(), Fb[:, 0].max()) > max(Fa[:, 0].min(), Fb[:, 0].min())
    att[motor_name] = (foc_lower(Fa, Fb, TIGHT), foc_lower(Fa, Fb))
    print(
        f"{motor_name}: f1 six-step {Fa[:, 0].min():.5f} .. {Fa[:, 0].max():.5f}, FOC "
        f"{Fb[:, 0].min():.5f} .. {Fb[:, 0].max():.5f} rad s (the fronts "
        f"{'overlap' if overlap else 'do not overlap'}); FOC's best f2 is lower on "
        f"{100 * att[motor_name][0]:.0f} % of the tight requirements and on "
        f"{100 * att[motor_name][1]:.0f} % of all"
    )

# %% [markdown]
# ## 6. The ripple itself
#
# f2 mixes the motion's pulses with the ripple (lecture 4). To look at the ripple alone,
# watch the torque while the rotor cruises at the speed limit, in the middle of the
# longest move (0.41 to 0.44 s, about 100 rad/s). There the speed reference is clipped
# at `w_max`, so the position gains play no part: this is a property of the drive. The
# demanded torque is constant (friction plus a load), and everything else is ripple. At
# no load the current is nearly zero and so is most ripple that scales with it; a
# constant load torque (`load_torque` of `simulate`) of 10 and 20 mN m makes the drives
# carry a current. At 20 mN m the paper's motor meets its drive's limits at 100 rad/s:
# six-step's duty reaches 1, and FOC's voltage the SVPWM limit `Vdc/sqrt(3)` (its
# trapezoidal EMF's fundamental, `1.216 ke omega`, takes most of it), so both cruise a
# little below `w_max` (the table's mean speeds) and their ripple is that of a drive at
# its limit. 10 µs bins, so that the PWM shows.

# %%
cruise = (0.41, 0.44)
LOADS = (0.0, 0.01, 0.02)  # constant load torque (N m)
ripple = {}  # (drive, load) -> (mean speed rad/s, ripple RMS N m, crest factor -)
res_cruise = {}
for k in order:
    scheme = "foc" if "FOC" in k else "six-step"
    for TL_c in LOADS:
        r = simulate(
            scheme,
            runs[k].X[0],
            motor=sine if "sine" in k else trap,
            speed_gains=SPEED[scheme],
            trajectory=trajectory,
            load_torque=TL_c,
            dt_out=1e-5,
        )
        m = (r.t > cruise[0]) & (r.t <= cruise[1])
        tm, sq = r.torque_mean[m], r.torque_sq_mean[m]
        rms = math.sqrt(max(float(np.mean(sq) - np.mean(tm) ** 2), 0.0))
        crest = float(np.max(np.abs(tm - tm.mean()))) / rms
        ripple[k, TL_c] = (float(np.mean(np.abs(r.omega[m]))), rms, crest)
        res_cruise[k, TL_c] = r
rows = [
    "| drive | "
    + " | ".join(f"ripple RMS at {1e3 * v:g} mN m (mN m)" for v in LOADS)
    + " | crest factor at no load (-) | mean speed at "
    + ", ".join(f"{1e3 * v:g}" for v in LOADS)
    + " mN m (rad/s) |",
    "|---" * (len(LOADS) + 3) + "|",
]
for k in order:
    vals = " | ".join(f"{1e3 * ripple[k, v][1]:.3f}" for v in LOADS)
    speeds = ", ".join(f"{ripple[k, v][0]:.1f}" for v in LOADS)
    rows.append(f"| {names[k]} | {vals} | {ripple[k, 0.0][2]:.1f} | {speeds} |")
display(Markdown("\n".join(rows)))

# %%
plots.torque(res_cruise["six-step", 0.01], t_window=(0.415, 0.425), load_torque=0.01)

# %%
plots.torque(res_cruise["FOC", 0.01], t_window=(0.415, 0.425), load_torque=0.01)

# %%
plots.torque(res_cruise["FOC, sine EMF", 0.01], t_window=(0.415, 0.425), load_torque=0.01)

# %%
# Checks: under load, FOC on the sinusoidal-EMF motor has the least ripple of the four
# drives, at most 60 % of six-step's on the paper's motor and of FOC's on it (the
# trapezoidal EMF's 6th harmonic is gone). At no load, FOC's ripple on the paper's motor
# is persistent (the crest factor of a near-sinusoid, below 4) where six-step's comes in
# commutation spikes (a large crest factor).
for TL_c in LOADS[1:]:
    rms_c = {k: ripple[k, TL_c][1] for k in order}
    assert rms_c["FOC, sine EMF"] == min(rms_c.values())
    assert rms_c["FOC, sine EMF"] < 0.6 * min(rms_c["six-step"], rms_c["FOC"])
assert ripple["FOC", 0.0][2] < 4 < ripple["six-step", 0.0][2]
# At 10 mN m every drive cruises at w_max; at 20 mN m the paper's motor falls short of it.
assert all(ripple[k, 0.01][0] > 0.995 * W_MAX for k in order)
assert ripple["FOC", 0.02][0] < 0.99 * W_MAX and ripple["six-step", 0.02][0] < 0.999 * W_MAX

# %% [markdown]
# At equal gains (not equal tracking) the comparison is also free of the search: a sweep
# of a P controller over `kp` on the paper's motor.

# %%
kp_sweep = np.geomspace(50.0, 1500.0, 8)
G_sweep = np.column_stack([kp_sweep, np.zeros(8), np.zeros(8)])
sw = {s_: simulate(s_, G_sweep, trajectory=trajectory).objectives for s_ in ("six-step", "foc")}
print("kp (1/s):      ", np.round(kp_sweep, 1))
print("f2 six-step:   ", np.round(sw["six-step"]["thd"], 3))
print("f2 FOC:        ", np.round(sw["foc"]["thd"], 3))
print("f1 six-step:   ", np.round(sw["six-step"]["iae"], 5))
print("f1 FOC:        ", np.round(sw["foc"]["iae"], 5))

# %%
# Check: at the same position gains FOC has the lower f2 everywhere in the sweep.
assert np.all(sw["foc"]["thd"] < sw["six-step"]["thd"])

# %% [markdown]
# Which scheme tracks better? Both fronts start within a few per cent of the speed-limit
# floor, and the difference between them is a fraction of a per cent. Is it a property of
# the scheme or of the speed loop under it? A stiff P controller (`kp = 1500 1/s`) on
# both schemes, once with lecture 3's refined speed PI (the default) and once with the
# linear design it started from:

# %%
G_stiff = [1500.0, 0.0, 0.0]
stiff = {}
for s_ in ("six-step", "foc"):
    lin = default_position_bounds(s_).speed_pi  # the linear design of lecture 3
    for name_pi, spd in (("refined", SPEED[s_]), ("linear design", [lin.kp, lin.ki])):
        r = simulate(s_, G_stiff, speed_gains=spd, trajectory=trajectory)
        stiff[s_, name_pi] = float(r.objectives["iae"])
for name_pi in ("refined", "linear design"):
    a6, af = stiff["six-step", name_pi], stiff["foc", name_pi]
    print(
        f"speed PI {name_pi:13s}: f1 six-step {a6:.5f}, FOC {af:.5f} rad s "
        f"(FOC/six-step - 1 = {100 * (af / a6 - 1):+.2f} %)"
    )

# %%
# Check: whichever speed PI, the two schemes' f1 differ by less than 1 %.
for name_pi in ("refined", "linear design"):
    assert abs(stiff["foc", name_pi] / stiff["six-step", name_pi] - 1) < 0.01

# %% [markdown]
# ## 7. The paper's claims, one by one
#
# Each claim of section IV (and the conclusion), the number that tests it, and the
# verdict for this model. The table is computed; the verdicts below the table are
# written for the full run (30 generations) and asserted there.

# %%
F6, Ff = runs["six-step"].F, runs["FOC"].F
F6s, Ffs = runs["six-step, sine EMF"].F, runs["FOC, sine EMF"].F
iae_floor = float(
    np.sum(np.diff(np.r_[trajectory.reference(0.0), trajectory.targets]) ** 2) / (2 * W_MAX)
)
choices_six = select_solutions(runs["six-step"])
keys = ("min_f1", "knee", "min_f2")
res_six = simulate(
    "six-step", np.array([choices_six[k].gains for k in keys]), trajectory=trajectory
)
met_six = np.array(
    [
        (
            np.nanmean(obj.move_metrics(res_six.t, res_six.theta_m[j], trajectory)[:, 0]),
            res_six.objectives["final_error"][j],
        )
        for j in range(3)
    ]
)
sp6, spf = spread(F6), spread(Ff)
d_f1 = Ff[:, 0].min() / F6[:, 0].min() - 1  # relative difference of the best f1
att_tight, att_all = att["paper's motor"]  # shares of the requirements where FOC is lower


def verdict(ok, yes="confirmed", no="refuted"):
    return yes if ok else no


def ripple_verdict(ratio, claim="less"):
    """Verdict on "FOC has less (or more) ripple" from the ratio FOC / six-step of RMS."""
    if 0.8 <= ratio <= 1.25:
        return f"no clear difference (FOC/six-step = {ratio:.2f})"
    holds = ratio < 0.8 if claim == "less" else ratio > 1.25
    return f"{'confirmed' if holds else 'refuted'} (FOC/six-step = {ratio:.2f})"


r10 = {k: ripple[k, 0.01][1] for k in order}  # cruise ripple under 10 mN m (N m)
ratio_paper = r10["FOC"] / r10["six-step"]  # both on the paper's motor
ratio_sine = r10["FOC, sine EMF"] / r10["six-step, sine EMF"]  # both on the sine-EMF motor
ratio_matched = r10["FOC, sine EMF"] / r10["six-step"]  # each on the motor it is made for


claims = [
    (
        "FOC has lower torque distortion (f2) than trapezoidal",
        f"min f2: six-step {F6[:, 1].min():.3f}, FOC {Ff[:, 1].min():.3f}; at a tracking "
        f"requirement both meet FOC is lower on {100 * att_tight:.0f} % of the tight ones "
        f"(within {100 * TIGHT:g} % of the floor both reach) and {100 * att_all:.0f} % of all",
        verdict(Ff[:, 1].min() < F6[:, 1].min(), "confirmed", "refuted over the whole front")
        + "; "
        + verdict(att_tight > 0.5, "confirmed", "refuted")
        + " at tight tracking",
    ),
    (
        "(the same, on the ripple itself: cruising at 100 rad/s under 10 mN m)",
        "ripple RMS (mN m): paper's motor six-step "
        f"{1e3 * r10['six-step']:.2f}, FOC {1e3 * r10['FOC']:.2f}; sine EMF six-step "
        f"{1e3 * r10['six-step, sine EMF']:.2f}, FOC {1e3 * r10['FOC, sine EMF']:.2f}",
        f"paper's motor: {ripple_verdict(ratio_paper)}; sine EMF: "
        f"{ripple_verdict(ratio_sine)}; each on its matched motor: "
        f"{ripple_verdict(ratio_matched)}",
    ),
    (
        "FOC achieves superior position control",
        f"min f1: six-step {F6[:, 0].min():.5f}, FOC {Ff[:, 0].min():.5f} rad s (floor "
        f"{iae_floor:.5f})",
        (
            f"not decidable: FOC/six-step - 1 = {100 * d_f1:+.2f} %, below 1 %, and its sign "
            "follows the speed PI (the check above)"
            if abs(d_f1) < 0.01
            else verdict(d_f1 < 0)
        ),
    ),
    (
        "FOC provides a broader range of solutions (broader front)",
        f"f1 spread: six-step {100 * sp6[0]:.2f} %, FOC {100 * spf[0]:.2f} %; f2 range: "
        f"six-step {sp6[1]:.2f}, FOC {spf[1]:.2f}; hypervolume (common reference) six-step "
        f"{hv_pair['six-step']:.4g}, FOC {hv_pair['FOC']:.4g} rad s",
        verdict(spf[0] > sp6[0] and spf[1] > sp6[1]),
    ),
    (
        "All chosen FOC solutions converge with zero steady-state error",
        f"final errors of FOC solutions {[i + 1 for i in pick_foc]}: "
        + ", ".join(f"{v:.1e}" for v in res_foc.objectives["final_error"])
        + " rad",
        verdict(bool(np.all(res_foc.objectives["final_error"] < 1e-4))),
    ),
    (
        "FOC: solution 2 fastest with most ripple, solution 6 slowest with least",
        "settling (ms): "
        + ", ".join(f"{1e3 * v:.1f}" for v in met_foc[:, 0])
        + "; f2: "
        + ", ".join(f"{v:.3f}" for v in res_foc.objectives["thd"]),
        verdict(
            bool(np.all(np.diff(res_foc.objectives["thd"]) < 0)),
            "f2 order confirmed",
            "f2 order refuted",
        )
        + ", "
        + verdict(
            bool(np.all(np.diff(met_foc[:, 0]) >= 0)),
            "settling order confirmed",
            "settling order not monotone",
        ),
    ),
    (
        "FOC torque ripple higher, more irregular and persistent than trapezoidal (Fig. 11)",
        f"no-load crest factor six-step {ripple['six-step', 0.0][2]:.1f}, FOC "
        f"{ripple['FOC', 0.0][2]:.1f}; RMS as above",
        "higher: "
        + ripple_verdict(ratio_paper, claim="more")
        + "; persistent: "
        + verdict(ripple["FOC", 0.0][2] < ripple["six-step", 0.0][2])
        + " (the 6th harmonic of the trapezoidal EMF)",
    ),
    (
        "Six-step: solution 1 faster, the last solution lowest steady-state error (Fig. 8)",
        f"settling {1e3 * met_six[0, 0]:.1f} vs {1e3 * met_six[2, 0]:.1f} ms; final error "
        f"{met_six[0, 1]:.1e} vs {met_six[2, 1]:.1e} rad",
        verdict(met_six[0, 0] <= met_six[2, 0], "faster: confirmed", "faster: refuted")
        + "; "
        + verdict(
            met_six[2, 1] <= met_six[0, 1], "lowest error: confirmed", "lowest error: refuted"
        ),
    ),
]
rows = ["| claim | evidence | verdict |", "|---|---|---|"]
rows += [f"| {c} | {e} | {v} |" for c, e, v in claims]
display(Markdown("\n".join(rows)))

# %% [markdown]
# What the full run shows, and why:
#
# 1. **Lower torque distortion.** Over the whole front, *not decidable from one run*
#    (the table gives this run's answer). Which front reaches the lower f2 is decided by
#    where one NSGA-II run of 10 x 30 happens to search, not by the drive: the seed study
#    below shows the lowest f2 of each scheme moving by a factor of three to five from seed
#    to seed on one model (it prints the ranges). The search is chaotic: a change of the
#    model far below anything this lecture shows (0.1 % of f2 at fixed gains, or the
#    speed PI's gains in their last digits) moves one run's front as much as another
#    seed does, so one run's digits are no property of the drive. What holds in every run is the
#    comparison at *tight* tracking (requirements within 0.2 % of the best f1 both
#    reach, the fast ends every run finds) and at equal gains (the sweep above): there
#    FOC's f2 is lower. Over all the requirements both fronts meet it is not: that share
#    changes with the seed as much as the lowest f2 does (the seed study). Six-step's
#    low-f2 end is made of
#    slow, ringing solutions that raise the *demanded* energy below 50 Hz (lecture 4),
#    not of smoother ones. On the ripple itself
#    (cruising under load) the answer depends on the motor: on the paper's trapezoidal-EMF
#    motor FOC's 6th-harmonic ripple is about as large as six-step's commutation ripple;
#    on the sinusoidal-EMF motor FOC has two to three times less ripple than six-step.
#    So the claim holds for the matched drive (FOC with a sinusoidal EMF), not for the
#    paper's motor, and the paper's own measure f2 barely shows the difference: it is
#    dominated by the motion.
# 2. **Superior position control.** *Not decidable here*: both fronts start within a few
#    per cent of the floor `sum d²/(2 w_max)` set by the speed limit, and differ by a
#    fraction of a per cent, whose sign changes with the speed PI under the position loop
#    (refined or linear design). With `w_max = 100 rad/s` the IAE measures the speed
#    limit, not the scheme.
# 3. **Broader front.** *Not decidable from one run*, for the reason of point 1: the
#    breadth of a 300-evaluation front in f2 is set by how far the search got towards
#    low `kp`. Near the floor both fronts offer a cheap trade-off, in the spirit of the
#    paper's remark that balanced solutions are "more readily attainable": within 1 % of
#    the best f1, f2 falls in every run of the seed study, by a fifth or more in most (it
#    prints the range for each scheme), and FOC's is not the cheaper one in every run.
# 4. **Zero steady-state error of the chosen FOC solutions.** *Confirmed*: integral
#    action and a well-damped loop end the final hold within a micro-radian.
# 5. **Fig. 11: FOC ripple higher, more irregular and persistent.** Here the paper
#    contradicts its own first claim. On the paper's motor FOC's ripple is not clearly
#    higher in RMS, but it is *persistent*: a 6th-harmonic oscillation at every speed,
#    from the trapezoidal EMF, where six-step's ripple comes in commutation spikes. That
#    is what FOC on a trapezoidal-EMF machine does, and it suggests that the paper's FOC
#    also drove the trapezoidal model. With a sinusoidal EMF the persistent ripple is gone.
# 6. **Solution 2 fastest and roughest, solution 6 slowest and smoothest.** The f2 order is
#    true by construction of a two-objective front sorted by f1; the settling times of the
#    three differ by about a millisecond.
# 7. **Six-step (lecture 4).** Solution 1 is the fastest (confirmed); the min-f2 solution
#    does *not* have the lowest steady-state error: it rings (refuted).

# %%
# Checks of the verdicts (full run; under the test switch the 4-generation fronts are not
# converged). Which front reaches the lower f2, and which is broader, are left to the
# table: they change between NSGA-II runs (point 1).
if not QUICK:
    assert att_tight > 0.5  # FOC is lower at tight tracking (the seed study: in every run)
    assert abs(Ff[:, 0].min() / F6[:, 0].min() - 1) < 0.01  # position control: a tie
    assert max(Ff[:, 0].min(), F6[:, 0].min()) <= 1.05 * iae_floor  # near the floor
    assert met_six[2, 1] > met_six[0, 1]  # the six-step min-f2 solution rings
# Checks that hold for any front: the fronts respect the floor; FOC's chosen solutions
# have zero steady-state error.
for key in order:
    assert runs[key].F[:, 0].min() >= 0.99 * iae_floor, key
assert np.all(res_foc.objectives["final_error"] < 1e-4)
if not QUICK:  # the converged run's: within a micro-radian, as point 4 says
    assert np.all(res_foc.objectives["final_error"] < 1e-6)

# %% [markdown]
# ### How much of a front is the seed?
#
# Points 1 and 3 say that one run of the paper's size cannot decide the front-shape
# claims. The evidence: the same search, the same model, five more seeds of the random
# generator. Each row is one complete NSGA-II run of 10 x 30 (about half a second).

# %%
SEEDS = (1, 2) if QUICK else (1, 2, 3, 4, 5)
seed_rows, seed_fronts = {}, {}
for key, name, scheme in (("six-step", "six-step", "six-step"), ("FOC", "foc", "foc")):
    Fs = [runs[key].F]
    for sd in SEEDS:
        r, _ = tuned(f"{name}-seed{sd}", scheme, pop_size=POP, n_gen=N_GEN, seed=sd)
        Fs.append(r.F)
    seed_fronts[key] = Fs
    seed_rows[key] = np.array(
        [(F[:, 0].min(), F[:, 1].min(), 100 * spread(F)[0], spread(F)[1]) for F in Fs]
    )
lines = ["| scheme | seed | min f1 (rad s) | min f2 (-) | f1 spread (%) | f2 range (-) |"]
lines.append("|---|---|---|---|---|---|")
for key, tab in seed_rows.items():
    for sd, row in zip((SEED,) + SEEDS, tab, strict=True):
        f1, f2, sp1, sp2 = row
        lines.append(f"| {key} | {sd} | {f1:.5f} | {f2:.3f} | {sp1:.2f} | {sp2:.2f} |")
display(Markdown("\n".join(lines)))


def cheap_fall(F):
    """How much f2 falls (-) within 1 % of a front's best f1, against f2 at the best f1."""
    near = F[:, 0] <= 1.01 * F[:, 0].min()
    return 1.0 - F[near, 1].min() / F[np.argmin(F[:, 0]), 1]


fall = {key: np.array([cheap_fall(F) for F in Fs]) for key, Fs in seed_fronts.items()}
for key, tab in seed_rows.items():
    print(f"{key}, over {len(tab)} seeds: lowest f2 {tab[:, 1].min():.2f}-{tab[:, 1].max():.2f}, "
          f"f1 spread {tab[:, 2].min():.2f}-{tab[:, 2].max():.2f} %; within 1 % of the best "
          f"f1 f2 falls by {100 * fall[key].min():.0f}-{100 * fall[key].max():.0f} %")  # fmt: skip

# %% [markdown]
# The two schemes of each seed side by side: the share of tracking requirements where
# FOC's best f2 is lower, for requirements up to 0.2, 0.5, 1 and 2 % above the best f1
# both reach, and over all of them.

# %%
BANDS = (0.002, 0.005, 0.01, 0.02, None)
seed_lower = np.array(
    [[foc_lower(F6s, Ffs, b) for b in BANDS]
     for F6s, Ffs in zip(seed_fronts["six-step"], seed_fronts["FOC"], strict=True)]
)  # fmt: skip
head = " | ".join(f"up to {100 * b:g} %" for b in BANDS[:-1])
lines = [f"| seed | {head} | all |", "|---" * (len(BANDS) + 1) + "|"]
for sd, row in zip((SEED,) + SEEDS, seed_lower, strict=True):
    lines.append(f"| {sd} | " + " | ".join(f"{100 * v:.0f} %" for v in row) + " |")
display(Markdown("\n".join(lines)))

# %% [markdown]
# The best f1 of a scheme is the same in every run to a few parts in 10^4: the search
# finds the speed-limited floor every time, and there, at tight tracking, FOC's f2 is
# the lower in every run; further from the floor the share swings from seed to seed.
# The low-f2 end is not reproducible: whether a run reaches
# the slow, low-`kp` solutions decides its lowest f2 and its breadth, and that changes
# from seed to seed by more than the difference between the schemes in any one run. To
# test the paper's front-shape claims one would compare distributions over seeds, or
# run the search long enough to converge; a single front of 300 evaluations, as in the
# paper, shows one draw.

# %%
# Checks: the best f1 is reproducible across seeds; the lowest f2 is not, and its spread
# over seeds exceeds the gap between the schemes in the seed-0 runs. Near the floor f2
# falls in every run, by a fifth or more in most (point 3).
for key, tab in seed_rows.items():
    assert np.all(np.isfinite(tab)), key
    if not QUICK:
        assert np.ptp(tab[:, 0]) < 1e-3 * tab[:, 0].min(), key
        gap = abs(seed_rows["six-step"][0, 1] - seed_rows["FOC"][0, 1])
        assert np.ptp(tab[:, 1]) > gap, key
        assert np.all(fall[key] > 0) and np.mean(fall[key] >= 0.2) > 0.5, key
# At tight tracking FOC is lower in every run; over all requirements not in every run.
if not QUICK:
    assert np.all(seed_lower[:, 0] > 0.5)
    assert np.any(seed_lower[:, -1] < 0.5)

# %% [markdown]
# ## 8. Robustness of the chosen solutions
#
# Gains tuned on a nominal model meet a real motor. Two tests for the boundary and knee
# solutions of both schemes on the paper's motor, with the speed and current
# controllers *kept* as designed for the nominal motor (passing them explicitly; by
# default `simulate` would redesign them for the perturbed motor):
#
# * a load-torque step of 20 mN m (about a quarter of FOC's torque limit on this motor,
#   `1.82 ke i_max`, section 1) at 0.5 s, in the final hold;
# * `R`, `J` and `ke` off by +-20 %, one at a time (`MotorPars.scaled`).

# %%
TL, t_load = 0.02, 0.5
load_traj = trajectory.with_load_step(t_load, TL)
robust = {}
for scheme, key, ch in (("six-step", "six-step", choices_six), ("foc", "FOC", choices_foc)):
    G = np.array([ch[k].gains for k in keys])
    d = default_gains(scheme)
    fixed = dict(speed_gains=d["speed"], current_gains=d["current"], loop=LoopCfg(Tf=d["Tf"]))
    nominal = simulate(scheme, G, trajectory=trajectory, **fixed)
    loaded = simulate(scheme, G, trajectory=load_traj, **fixed)
    moved = {}
    for par in ("R", "J", "ke"):
        for fac in (0.8, 1.2):
            r = simulate(scheme, G, motor=trap.scaled(**{par: fac}), trajectory=trajectory, **fixed)
            moved[f"{par} x {fac:g}"] = r.objectives
    robust[key] = (G, nominal, loaded, moved)

rows = [
    "| scheme | solution | peak error after the load step (mrad) | error at 0.6 s (rad) | "
    "f1 change, worst of +-20 % (%) | f2 change, worst (%) |",
    "|---" * 6 + "|",
]
worst = {}  # per scheme: the largest relative change of f1 and of f2 of each solution
for key, (_G, nominal, loaded, moved) in robust.items():
    worst[key] = [
        np.max([np.abs(m[o] / nominal.objectives[o] - 1) for m in moved.values()], axis=0)
        for o in ("iae", "thd")
    ]
    e = loaded.theta_ref - loaded.theta_m
    after = loaded.t >= t_load
    for j, k in enumerate(keys):
        d1, d2 = worst[key][0][j], worst[key][1][j]
        rows.append(
            f"| {key} | {k} | {1e3 * np.abs(e[j, after]).max():.2f} | "
            f"{abs(e[j, -1]):.1e} | {100 * d1:.2f} | {100 * d2:.1f} |"
        )
display(Markdown("\n".join(rows)))

# %%
G_f, nom_f, load_f, _ = robust["FOC"]
G_s, nom_s, load_s, _ = robust["six-step"]
plots.position_responses(
    [load_s, load_f],
    [f"six-step {k}" for k in keys] + [f"FOC {k}" for k in keys],
    t_window=(0.49, 0.6),
    title=f"Load step of {1e3 * TL:g} mN m at {t_load:g} s",
)

# %%
for key in robust:
    G, nominal, loaded, moved = robust[key]
    N = np.column_stack([nominal.objectives["iae"], nominal.objectives["thd"]])
    P = {case: np.column_stack([m["iae"], m["thd"]]) for case, m in moved.items()}
    display(plots.objective_shifts(runs[key], N, P, labels=list(keys), title=f"{key}: +-20 %"))

# %%
# Checks: no perturbed or loaded run fails; the integral action of FOC's chosen solutions
# and of six-step's stiffest one rejects the load (error at 0.6 s below 1 mrad, 0.1 s
# after the step); the IAE of the min-f1 solution, which sits on the speed-limit floor,
# moves by less than 1 % for +-20 % parameter errors, and f2 moves by more than f1.
for key, (_G, _nominal, loaded, moved) in robust.items():
    assert not np.any(loaded.objectives["failed"])
    assert not any(np.any(m["failed"]) for m in moved.values())
    d_f1, d_f2 = worst[key]
    assert d_f1[0] < 0.01 and d_f2.max() > d_f1.max(), key
e_end = np.abs(load_f.theta_ref[:, -1] - load_f.theta_m[:, -1])
assert np.all(e_end < 1e-3)
assert abs(load_s.theta_ref[0, -1] - load_s.theta_m[0, -1]) < 1e-3

# %% [markdown]
# The IAE of the solutions near the floor barely moves: it is set by the speed limit,
# and the speed loop delivers `w_max` with any of these motors. A badly damped end of a
# front (six-step's min-f2 solution on some runs: the seed study above, lecture 4) is the
# exception: its ringing, and with it its IAE, depends on the plant. f2 moves by up to
# some ten to twenty per cent: a lighter rotor or a smaller `R` makes the acceleration
# pulses sharper. A front is a statement about one model; its ranking can change on the
# real motor.
#
# ## 9. Speed: both schemes at the paper's settings
#
# Population 10, 30 generations, the default 0.6 s trajectory, switching inverter: the
# wall time of each tuning as measured when it ran (loaded runs report the time recorded
# in their folder).

# %%
t_six, t_foc = infos["six-step"]["seconds"], infos["FOC"]["seconds"]
fmt = lambda v: "not recorded" if v is None else f"{v:.2f} s"
print(f"{N_GEN} generations on {os.cpu_count()} cores: six-step {fmt(t_six)}, FOC {fmt(t_foc)}")
if t_six is not None and t_foc is not None:
    print(f"both schemes together: {t_six + t_foc:.2f} s")

# %% [markdown]
# ## 10. Dial it yourself: FOC
#
# The panel of lecture 4, for FOC on the paper's motor: the sliders set `[kp, ki, kd]`,
# the menu loads a solution of the FOC front, and the candidate is drawn against it.

# %%
panel = position_pid_panel("foc", runs["FOC"], trajectory=trajectory)
out = panel.set_gains(runs["FOC"].X[pick_foc[1]])
assert math.isclose(panel.result.objectives["iae"], runs["FOC"].F[pick_foc[1], 0], rel_tol=1e-9)
panel

# %% [markdown]
# ## 11. Summary
#
# * FOC currents in the paper's trapezoidal-EMF motor give a 6th-harmonic torque
#   ripple (about 15 % peak-to-peak of the load torque, plus an EMF-driven part at speed).
# * On this model the paper's headline claims come out mixed. FOC has clearly less torque
#   ripple only with a sinusoidal EMF; on the paper's trapezoidal-EMF motor its 6th
#   harmonic is about as large as six-step's commutation ripple, and the f2 measure,
#   dominated by the motion's pulses, hardly shows either. "Better position control"
#   cannot be decided: the speed limit sets f1, and the schemes differ by less than 1 %,
#   with a sign that follows the speed PI. Which front is broader, and which reaches the
#   lower f2, changes from one NSGA-II run of the paper's size to the next; at tight
#   tracking (near the f1 floor) FOC's f2 is the lower in every run. FOC's chosen
#   solutions do end with zero steady-state error.
# * The gains near the f1 floor are robust in f1 to +-20 % parameter errors and reject
#   a load step; a badly damped end of a front (six-step's min-f2 solution in some runs)
#   is neither. f2 is the fragile objective.
#
# *Study questions.*
# 1. Which single change of the problem would let the paper's "better position control"
#    claim be tested at all? (Think of what bounds f1 here.)
# 2. FOC's torque limit is set by `LoopCfg.i_max = 1 A`. What `i_max` would give FOC the
#    six-step's torque at standstill, and what would that do to the current and to f2?
#
# ## Exercise: gains for the matched drive
#
# Find gains `[kp, ki, kd]` for FOC on the sinusoidal-EMF motor (`sine`) that
#
# * track with `f1 < 0.1685 rad s`,
# * keep the torque ripple while cruising (0.41 to 0.44 s) below 1.5 mN m RMS, and
# * reject the 20 mN m load step: position error at 0.6 s below 0.1 mrad.
#
# The panel above (with `motor=sine, speed_gains=SPEED["foc"]`) or a few simulations
# will help. Put your gains in `my_gains`; the check simulates them.

# %%
# modify here: your gains [kp (1/s), ki (1/s^2), kd (-)] for FOC on the sinusoidal-EMF motor
my_gains = None

# %%
if my_gains is None:
    print("Exercise not attempted yet: set my_gains above.")
else:
    kw = dict(motor=sine, speed_gains=SPEED["foc"])
    ex = simulate("foc", my_gains, trajectory=trajectory, dt_out=1e-5, **kw)
    ex_load = simulate("foc", my_gains, trajectory=load_traj, **kw)
    m = (ex.t > cruise[0]) & (ex.t <= cruise[1])
    rms = math.sqrt(max(float(np.mean(ex.torque_sq_mean[m]) - np.mean(ex.torque_mean[m]) ** 2), 0))
    err = abs(ex_load.theta_ref[-1] - ex_load.theta_m[-1])
    print(
        f"f1 = {ex.objectives['iae']:.5f} rad s, cruise ripple {1e3 * rms:.3f} mN m, "
        f"error at 0.6 s under load {err:.1e} rad"
    )
    assert not ex.objectives["failed"], "the run failed"
    assert ex.objectives["iae"] < 0.1685, "tracking: f1 too large"
    assert rms < 1.5e-3, "ripple while cruising too large"
    assert err < 1e-4, "the load step is not rejected"
    print("Check passed.")
