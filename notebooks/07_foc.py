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
# # Lecture 7 — Field-oriented control, and the motor it is made for
#
# **Aim.** Field-oriented control (FOC) measures the three phase currents, turns them
# into two currents in the rotor's frame (Clarke and Park), and holds the flux-producing
# one at zero while it commands the torque-producing one. We write the transforms out and
# check them, look at the two current loops inside the speed loop, and find what FOC's
# sinusoidal currents do in the paper's motor, whose back-EMF is *trapezoidal*: a torque
# ripple at six times the electrical frequency. Then we tune the FOC position PID with
# pymoo's own call, as lecture 6 did for six-step, pick the paper's three solutions
# (Figs. 7, 10 and 11), and tune once more on the *matched* drive: the same motor with a
# sinusoidal back-EMF.
#
# ## Learning goals
# After this lecture you can
#
# 1. write the amplitude-invariant Clarke and Park transforms, check them, and get the
#    torque from the q current;
# 2. explain what the d and q current loops do inside the cascade, and check that they do
#    it in the switching simulation;
# 3. predict the torque ripple of sinusoidal currents in a trapezoidal-EMF motor: its
#    size and its frequency at a given speed;
# 4. tune the FOC position PID with pymoo (`Problem`, `NSGA2`, `minimize`) and read the
#    front, the paper's three solutions and their responses;
# 5. compare FOC on the paper's motor with FOC on the motor it is made for.
#
# **Time:** about 45 minutes.

# %%
import math

import numpy as np
import sympy as sp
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
from bldc_course import control as ctl
from bldc_course import objectives as obj
from bldc_course.display import show_code
from bldc_course.plant import back_emf_shape
from bldc_course.simulate import simulate_speed
from bldc_course.tuning import PositionPIDProblem, make_evaluator
from bldc_course.widgets import position_pid_panel

POP = 10  # the paper's population size
N_GEN = 4 if QUICK else 30  # generations (the initial population is generation 1)
SEED = 0
trap = MotorPars()  # the paper's motor: trapezoidal back-EMF
sine = MotorPars(emf_shape="sinusoidal")  # the same motor with a sinusoidal back-EMF
drive = DrivePars()  # 12 V, 20 kHz PWM
p, ke = trap.p, trap.ke  # pole pairs (-), back-EMF constant (V s/rad)
trajectory = default_trajectory(seed=SEED)
W_MAX = LoopCfg().w_max  # speed-reference limit (rad/s)
# The speed PI of lecture 4, refined for the paper's motor. The sinusoidal-EMF motor gets
# the same one, so that the EMF shape is the only change.
SPEED = default_gains("foc")["speed"]
np.set_printoptions(precision=5, suppress=True)

# %% [markdown]
# ## 1. Clarke and Park
#
# The three phase currents of a star without neutral add up to zero, so two numbers hold
# them. **Clarke** projects them on two fixed orthogonal axes, `alpha` along phase a and
# `beta` 90 degrees ahead; **Park** rotates that pair into the rotor's frame: `d` along the
# magnet's flux, `q` 90 electrical degrees ahead of it. The package uses the
# *amplitude-invariant* scaling (the factor 2/3): a balanced set of amplitude `I` becomes
# a vector of length `I`. The price is a factor 3/2 in power and torque,
# `P = 3/2 (v_d i_d + v_q i_q)`. The other common choice, the *power-invariant*
# `sqrt(2/3)`, keeps `P = v_d i_d + v_q i_q` but makes the vector `sqrt(3/2) I` long.
#
# Which angle? Park's angle is **electrical**, `theta_e = p theta_m` with `p = 7` pole
# pairs: the currents go round once per pole pair. With the package's convention
# (lecture 1: `f_a` in phase with `sin(theta_e)`) the magnet's d axis lies at
# `theta_e + pi`, so that the back-EMF, and with it the torque-producing current, lies
# on `+q`. Here are the three functions the controller runs every PWM period:

# %%
show_code(ctl.clarke.py_func)
show_code(ctl.rotate.py_func)
show_code(ctl.park.py_func)

# %% [markdown]
# A derivation first, in sympy: a balanced set of sinusoidal currents in phase with the
# back-EMF, `i_x = I f_x(theta_e)` with `f_a = sin(theta_e)`, must come out as `i_d = 0`,
# `i_q = I` at every angle.

# %%
th, I = sp.symbols("theta_e I", real=True)
i_abc = [I * sp.sin(th), I * sp.sin(th - 2 * sp.pi / 3), I * sp.sin(th + 2 * sp.pi / 3)]
alpha = (2 * i_abc[0] - i_abc[1] - i_abc[2]) / 3
beta = (i_abc[1] - i_abc[2]) / sp.sqrt(3)
d_ax = th + sp.pi  # the d axis (electrical rad)
i_d = sp.simplify(sp.cos(d_ax) * alpha + sp.sin(d_ax) * beta)
i_q = sp.simplify(-sp.sin(d_ax) * alpha + sp.cos(d_ax) * beta)
T_e = sp.simplify(ke * sum(sp.sin(th - k * 2 * sp.pi / 3) * i_abc[k] for k in range(3)))
display(sp.Eq(sp.Symbol("i_d"), i_d), sp.Eq(sp.Symbol("i_q"), i_q), sp.Eq(sp.Symbol("T_e"), T_e))

# %%
# Checks: in phase with the back-EMF, the whole current is on q; the torque
# ke sum f_x i_x of sinusoidal currents in a sinusoidal-EMF motor is 3/2 ke i_q.
assert sp.simplify(i_d) == 0 and sp.simplify(i_q - I) == 0
assert sp.simplify(T_e - sp.Rational(3, 2) * ke * I) == 0

# %% [markdown]
# And the numerical functions the controller runs: an arbitrary `(i_d, i_q)` taken back
# to the phases by the inverse transform and forward again must come out unchanged, at
# any angle; the vector length is the phase amplitude; and the power in the phases is
# 3/2 times the power in d and q.

# %%
rng = np.random.default_rng(1)
checks = []
for theta_e, idq, vdq in zip(
    rng.uniform(0, 2 * np.pi, 50), rng.normal(size=(50, 2)), rng.normal(size=(50, 2)), strict=True
):
    i3 = np.array(ctl.inv_park_abc(*idq, theta_e))
    v3 = np.array(ctl.inv_park_abc(*vdq, theta_e))
    back = np.array(ctl.park(*i3, theta_e))
    checks.append(
        (
            np.max(np.abs(back - idq)),  # forward(inverse(x)) - x (A)
            abs(i3.sum()),  # zero-sum phases (A)
            abs(v3 @ i3 - 1.5 * vdq @ idq),  # power in the phases - 3/2 power in dq (W)
        )
    )
checks = np.array(checks)
print("largest residuals (A, A, W):", checks.max(axis=0))
# amplitude invariance: a vector (0, I) gives phases of amplitude I
amp = max(np.max(np.abs(ctl.inv_park_abc(0.0, 1.0, t))) for t in np.linspace(0, 2 * np.pi, 721))
print(f"phase amplitude of (i_d, i_q) = (0, 1 A): {amp:.6f} A")

# %%
assert np.all(checks < 1e-12)
assert abs(amp - 1.0) < 1e-5

# %% [markdown]
# ## 2. The current loops
#
# In the FOC cascade (lecture 4) the speed PI asks for a q current `i_q,ref` (limited to
# `i_max = 1 A`) and two current PIs, one per axis, set `v_d` and `v_q` so that
# `i_d -> 0` and `i_q -> i_q,ref`; inverse Park turns `(v_d, v_q)` into the three phase
# voltages, and space-vector PWM makes them. Each axis is, with the back-EMF and the
# `p omega Ls` cross-coupling treated as disturbances, the first-order plant
# `1/(Ls s + R)`. Lecture 4 designed its PI by internal-model control: put the PI's zero
# on the plant's pole, `ki/kp = R/Ls`, so that the loop is `kp/(Ls s)` and the closed loop
# first order with bandwidth `kp/Ls`. At `f_pwm/20` = 1 kHz:

# %%
w_bw = 2 * np.pi * drive.f_pwm / 20  # design bandwidth (rad/s)
kp_i, ki_i = w_bw * trap.Ls, w_bw * trap.R  # V/A, V/(A s)
cur = default_gains("foc")["current"]
print(f"IMC current PI: kp = {kp_i:.4f} V/A, ki = {ki_i:.1f} V/(A s); in use: {cur}")
print(f"electrical time constant Ls/R = {1e3 * trap.tau_e:.3f} ms; closed loop {1e3 / w_bw:.3f} ms")

# %%
assert np.allclose(cur, [kp_i, ki_i], rtol=1e-12)

# %% [markdown]
# In the switching simulation: the second move of the default trajectory (at 0.1 s)
# under a moderate position PID. The speed PI asks for the full `i_max` at once.

# %%
res_dq = simulate("foc", [300.0, 1000.0, 0.0], trajectory=trajectory, dt_out=2e-5)
plots.dq_currents(res_dq, t_window=(0.099, 0.106))

# %%
mv = (res_dq.t > 0.1) & (res_dq.t < 0.16)  # the second move
t_50 = res_dq.t[mv][np.argmax(np.abs(res_dq.omega[mv]) > 50.0)] - 0.1  # s
V_LIM = drive.Vdc / math.sqrt(3)  # SVPWM linear range Vdc/sqrt(3) (V)
print(
    f"|i_q,ref| up to {np.abs(res_dq.iq_ref[mv]).max():.2f} A, |i_q| up to "
    f"{np.abs(res_dq.iq[mv]).max():.3f} A, |i_d| up to {1e3 * np.abs(res_dq.id[mv]).max():.0f} mA; "
    f"|v_q| up to {np.abs(res_dq.command[mv]).max():.2f} V of {V_LIM:.2f} V; "
    f"50 rad/s after {1e3 * t_50:.2f} ms"
)

# %%
# Checks: the speed PI asks for the current limit; the rotor passes 50 rad/s within a
# millisecond; the voltage, not the current PI, caps i_q below 1 A (|v_q| near the SVPWM
# limit); i_d stays below a tenth of the current limit.
assert np.abs(res_dq.iq_ref[mv]).max() > 0.999
assert t_50 < 1e-3
assert 0.5 < np.abs(res_dq.iq[mv]).max() < 0.95
assert np.abs(res_dq.command[mv]).max() > 0.9 * V_LIM
assert np.abs(res_dq.id[mv]).max() < 0.1

# %% [markdown]
# The rotor is so light (`J = 480 g mm²`) that it reaches 50 rad/s in about half a
# millisecond, within the current loop's own rise time (`1/w_bw` = 0.16 ms plus 1.5 PWM
# periods of delay). By then the back-EMF, `1.216 ke omega` per phase in the d-q frame,
# takes most of the voltage the inverter has, `Vdc/sqrt(3)`: `i_q` peaks near 0.74 A and
# falls while the speed rises. So inside a move the current loops are voltage-limited,
# and `i_q = i_q,ref` holds only at low speed; `i_d` stays near zero throughout.

# %% [markdown]
# ## 3. FOC on a trapezoidal-EMF motor: the sixth harmonic
#
# With `i_d = 0` FOC makes the phase currents sinusoidal, `i_x = I s_x(theta_e)`. The
# torque is `Te = ke sum_x f_x i_x` (lecture 1). With a sinusoidal back-EMF, `f_x = s_x`
# and `sum_x s_x^2 = 3/2` at every angle: a constant torque (section 1). The paper's `f_x`
# is trapezoidal: its spectrum holds the 5th, 7th, 11th, 13th... harmonics, and these
# beat with the fundamental current into a torque ripple at `6 theta_e`, `12 theta_e`,
# and so on (the 5th and the 7th both land on the 6th, the 11th and the 13th on the 12th).
# Its size, per unit of the mean torque:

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
    "harmonics of Te/(ke I) (order: amplitude):",
    {k: round(float(H[k]), 4) for k in range(1, 25) if H[k] > 1e-6},
)

# %%
# Checks: constant torque for the matched pair; a ripple of about 15 % peak-to-peak, of
# orders 6, 12, 18... only, for FOC currents in the trapezoidal machine.
assert np.allclose(T_sine, 1.5, rtol=0, atol=1e-12)
assert 0.10 < ripple_pp < 0.20
orders = [k for k in range(1, 40) if H[k] > 1e-6]
assert orders[0] == 6 and all(k % 6 == 0 for k in orders)

# %% [markdown]
# The mean, about 1.82, is why FOC's torque per ampere on this motor is `1.82 ke` and
# not `1.5 ke`: the fundamental of a trapezoid with 60-degree ramps is
# `(4/pi) sin(pi/6)/(pi/6) = 12/pi²`, about 1.216 times its flat top, and sinusoidal
# currents meet only the fundamental on average: `3/2 x 12/pi² = 18/pi²`. In time, the
# ripple's frequency is six times the *electrical* frequency, `f_6 = 6 p omega / (2 pi)`.
# The speed loop alone (the position loop open) holds 60 rad/s under a 10 mN m load; the
# spectrum of the torque shows where the ripple lies.

# %%
w_test, TL_test = 60.0, 0.01  # speed (rad/s), load torque (N m)
f6 = 6 * p * w_test / (2 * np.pi)  # Hz
cruise60 = simulate_speed(
    "foc", speed_ref=w_test, t_step=0.0, duration=0.15, load_torque=TL_test, dt_out=2e-5
)


def ripple_peak(res, t_from=0.05, f_max=2e3):
    """Frequency (Hz) of the largest torque component below f_max after t_from (s)."""
    m = res.t > t_from
    x = res.torque_mean[m]
    f = np.fft.rfftfreq(x.size, float(res.t[1] - res.t[0]))
    X = np.abs(np.fft.rfft(x - x.mean()))
    band = (f > 20.0) & (f < f_max)
    return float(f[band][np.argmax(X[band])])


f_peak = ripple_peak(cruise60)
print(f"6 p omega / (2 pi) = {f6:.1f} Hz; largest torque component below 2 kHz: {f_peak:.1f} Hz")
plots.torque(cruise60, t_window=(0.10, 0.11), load_torque=TL_test)

# %%
# Checks: the mean torque per ampere is 18/pi² ke; the ripple lies at 6 p omega / (2 pi).
assert abs(T_trap.mean() - 18 / np.pi**2) < 1e-4
assert abs(f_peak - f6) < 0.03 * f6

# %% [markdown]
# This is the *load-proportional* part: it scales with the current. A second part does
# not: at speed the back-EMF's 5th and 7th harmonics are voltages the current PIs must
# cancel, and what they leave drives harmonic currents, and with them a 6th-harmonic
# torque even at no load. Lecture 8 measures both drives while cruising.
#
# ## 4. The FOC front, with pymoo's own call
#
# The same tuning as lecture 6 for six-step: the `Problem` is
# `bldc_course.tuning.PositionPIDProblem` (3 gains, 2 objectives, a constraint that marks
# a failed simulation), its evaluator simulates a whole population in one batch on the
# default trajectory with the switching inverter, and the search box comes from FOC's
# speed-loop bandwidth (`default_position_bounds`; its docstring gives the reasons).
# pymoo does the rest: `NSGA2(pop_size=10)`, `minimize(problem, algorithm, ("n_gen", 30),
# seed=...)`: 300 evaluations, one or two seconds.

# %%
evaluator = make_evaluator("foc", trajectory=trajectory)
box = default_position_bounds("foc")
problem = PositionPIDProblem(evaluator, box)
algorithm = NSGA2(pop_size=POP)
res = minimize(problem, algorithm, ("n_gen", N_GEN), seed=SEED)
order = np.argsort(res.F[:, 0])
X_foc, F_foc = res.X[order], res.F[order]  # the front, sorted by f1 (solution 1 = fastest)
print(f"box: kp 0..{box.kp[1]:.4g} 1/s, ki 0..{box.ki[1]:.4g} 1/s², kd 0..{box.kd[1]:.4g}")
print(f"{problem.n_eval} evaluations, {len(F_foc)} non-dominated solutions")


def front_table(X, F):
    rows = ["| solution | kp (1/s) | ki (1/s²) | kd (-) | f1 (rad s) | f2 (-) |", "|---" * 6 + "|"]
    for i, (x, f) in enumerate(zip(X, F, strict=True)):
        rows.append(f"| {i + 1} | {x[0]:.1f} | {x[1]:.4g} | {x[2]:.3f} | {f[0]:.5f} | {f[1]:.3f} |")
    display(Markdown("\n".join(rows)))


front_table(X_foc, F_foc)

# %%
choices_foc = select_solutions((X_foc, F_foc))
plots.pareto_front(
    (X_foc, F_foc), choices=choices_foc, title="FOC: Pareto front (the paper's Fig. 7)"
)

# %% [markdown]
# The fast end lies within a few per cent of the floor the speed limit sets,
# `sum d_i² / (2 w_max)` (lecture 6): no gains move the rotor faster than `w_max`, and the
# IAE of a move of size `d` at that speed is `d²/(2 w_max)`.

# %%
steps = np.diff(np.concatenate([[trajectory.reference(0.0)], trajectory.targets]))
iae_floor = float(np.sum(steps**2) / (2 * W_MAX))
print(f"IAE floor: {iae_floor:.5f} rad s; best f1 of the front: {F_foc[0, 0]:.5f} rad s")

# %%
# Checks: a finite, mutually non-dominated front, no failed candidate on it, inside the
# box, above the floor; in a full run its fast end lies within a few per cent of it.
assert len(F_foc) >= 3 and np.all(np.isfinite(F_foc)) and np.all(res.G <= 0)
assert not any(
    np.all(F_foc[j] <= F_foc[i]) and np.any(F_foc[j] < F_foc[i])
    for i in range(len(F_foc))
    for j in range(len(F_foc))
)
assert np.all((X_foc >= box.as_arrays()[0]) & (X_foc <= box.as_arrays()[1]))
assert F_foc[0, 0] >= 0.99 * iae_floor
if not QUICK:
    assert F_foc[0, 0] <= 1.05 * iae_floor

# %% [markdown]
# ## 5. The paper's three FOC solutions (Figs. 10 and 11)
#
# For FOC the paper does not take the boundaries: "given the wide spread of fitness values
# and the clustering of certain solutions", it picks solutions 2, 4 and 6. We do the same
# on our front (sorted by f1, so the numbers mean the same thing), simulate them again,
# and measure each move's settling time and overshoot.

# %%
keys = ("min_f1", "knee", "min_f2")  # the fallback for a front of fewer than 6 points
pick = [1, 3, 5] if len(F_foc) >= 6 else [choices_foc[k].index for k in keys]
labels = [f"FOC solution {i + 1}" for i in pick]
res3 = simulate("foc", X_foc[pick], trajectory=trajectory)
rows = [
    "| solution | f1 (rad s) | f2 (-) | mean settling (ms) | max overshoot (%) | "
    "final error (rad) |",
    "|---" * 6 + "|",
]
for k, lab in enumerate(labels):
    mm = obj.move_metrics(res3.t, res3.theta_m[k], trajectory)
    settle = mm[np.isfinite(mm[:, 0]), 0]
    o3 = res3.objectives
    rows.append(
        f"| {lab} | {o3['iae'][k]:.5f} | {o3['thd'][k]:.3f} | "
        f"{1e3 * settle.mean() if settle.size else math.nan:.1f} | {np.max(mm[:, 1]):.1f} | "
        f"{o3['final_error'][k]:.1e} |"
    )
display(Markdown("\n".join(rows)))

# %%
plots.position_responses(res3, labels, title="FOC: tracked position (the paper's Fig. 10)")

# %%
plots.torque_profiles(
    res3, labels, f_cut=obj.F_CUT_DEFAULT, title="FOC: torque profiles (the paper's Fig. 11)"
)

# %%
# Checks: the re-simulation reproduces the front; every chosen solution ends the final
# hold within 1 µrad in a full run (0.1 mrad for the short quick search): integral action.
assert np.allclose(res3.objectives["iae"], F_foc[pick, 0], rtol=1e-9, atol=0.0)
assert np.allclose(res3.objectives["thd"], F_foc[pick, 1], rtol=1e-9, atol=0.0)
assert np.all(res3.objectives["final_error"] < (1e-4 if QUICK else 1e-6))

# %% [markdown]
# The three responses are hard to tell apart in position: all of them run at the speed
# limit for most of every move. They differ in how they *arrive* (the torque profiles:
# braking late and hard, or earlier and softer), which is what f2 weighs. Between the
# moves the FOC torque shows the sixth harmonic of section 3 whenever the rotor turns.
#
# ## 6. The matched drive: the same motor with a sinusoidal back-EMF
#
# To separate "FOC" from "FOC on the wrong motor", we tune once more on
# `MotorPars(emf_shape="sinusoidal")`: the same `R, Ls, ke, J, B, p`, a sinusoidal
# back-EMF, and the same speed PI. Only `motor=` and `speed_gains=` change in the call.

# %%
ev_sine = make_evaluator("foc", trajectory=trajectory, motor=sine, speed_gains=SPEED)
problem_sine = PositionPIDProblem(ev_sine, default_position_bounds("foc", sine))
res_sine = minimize(problem_sine, NSGA2(pop_size=POP), ("n_gen", N_GEN), seed=SEED)
o = np.argsort(res_sine.F[:, 0])
X_sine, F_sine = res_sine.X[o], res_sine.F[o]
front_table(X_sine, F_sine)
plots.fronts_compared(
    {
        "FOC, paper's motor (trapezoidal EMF)": (X_foc, F_foc),
        "FOC, sinusoidal EMF": (X_sine, F_sine),
    },
    title="FOC on the two motors (one seed each)",
)

# %% [markdown]
# The two fronts lie close in f1 (the speed limit sets it on both motors) and differ in
# f2, but a front is one draw of a random search (lecture 8 takes seeds). The ripple
# itself is a property of the drive and needs no search: cruise at the speed limit in the
# middle of the longest move (0.41 to 0.44 s, where the speed reference is clipped at
# `w_max` and the position gains play no part) under a constant load of 10 mN m, in 10 µs
# bins so that the PWM shows, and measure the RMS of the torque around its mean.

# %%
cruise = (0.41, 0.44)  # s


def cruise_ripple(r):
    """RMS (N m) of the torque around its mean in the cruise window (exact bin means)."""
    m = (r.t > cruise[0]) & (r.t <= cruise[1])
    return math.sqrt(max(float(np.mean(r.torque_sq_mean[m]) - np.mean(r.torque_mean[m]) ** 2), 0.0))


kw = dict(trajectory=trajectory, load_torque=0.01, dt_out=1e-5, speed_gains=SPEED)
rc_trap = simulate("foc", X_foc[0], motor=trap, **kw)
rc_sine = simulate("foc", X_sine[0], motor=sine, **kw)
rms = {"trapezoidal EMF": cruise_ripple(rc_trap), "sinusoidal EMF": cruise_ripple(rc_sine)}
print({k: f"{1e3 * v:.3f} mN m" for k, v in rms.items()})
plots.torque(rc_trap, t_window=(0.415, 0.425), load_torque=0.01)

# %%
plots.torque(rc_sine, t_window=(0.415, 0.425), load_torque=0.01)

# %%
# Check: on the matched motor FOC's cruise ripple is about half of that on the paper's
# motor: the sixth harmonic is gone, the PWM ripple is what remains.
assert rms["sinusoidal EMF"] < 0.6 * rms["trapezoidal EMF"]

# %% [markdown]
# ## 7. Dial it yourself
#
# The position-PID panel of lecture 6, for FOC: the sliders set `[kp, ki, kd]`, the menu
# loads a solution of the front, and the candidate is drawn against it. First on the
# paper's motor:

# %%
panel = position_pid_panel("foc", (X_foc, F_foc), trajectory=trajectory)
out = panel.set_gains(X_foc[pick[1]])
assert math.isclose(out[0], X_foc[pick[1], 0]) and not panel.result.objectives["failed"]
panel

# %% [markdown]
# And on the matched drive: the sinusoidal-EMF motor with the same speed PI, against its
# own front. Exercise 7.3 asks for gains on this panel.

# %%
panel_sine = position_pid_panel(
    "foc", (X_sine, F_sine), trajectory=trajectory, motor=sine, speed_gains=SPEED
)
panel_sine.set_gains(X_sine[-1])
assert math.isclose(panel_sine.result.objectives["iae"], F_sine[-1, 0], rel_tol=1e-9)
panel_sine

# %% [markdown]
# ## 8. Summary
#
# * Clarke and Park turn three phase currents into `(i_d, i_q)` in the rotor's frame,
#   at the *electrical* angle; with the amplitude-invariant scaling `|i_dq|` is the phase
#   amplitude and the torque of a sinusoidal-EMF motor is `3/2 ke i_q`.
# * Two current PIs (internal-model design, 1 kHz) hold `i_d` near 0 and `i_q` on the
#   speed PI's demand, up to the inverter's voltage: in a move the light rotor reaches
#   speed within a millisecond, and the back-EMF caps `i_q` below the current limit.
# * FOC's sinusoidal currents in the paper's trapezoidal-EMF motor give a torque ripple of
#   about 15 % peak-to-peak at `6 p omega / (2 pi)` (400 Hz at 60 rad/s), and a torque per
#   ampere of `1.82 ke`.
# * The FOC front, from the same pymoo call as six-step's, starts on the speed-limit floor
#   of f1; the paper's solutions 2, 4 and 6 end with zero steady-state error.
# * On the matched motor (sinusoidal EMF) the sixth harmonic is gone: the cruise ripple
#   falls to about half. Whether FOC beats six-step is lecture 8's question.
#
# ## References
#
# * Vedadi et al. (the paper): Sec. II (the cascade and the FOC scheme), Sec. III
#   (NSGA-II), Sec. IV, Figs. 7, 10, 11.
# * Krishnan, *Permanent Magnet Synchronous and Brushless DC Motor Drives* (CRC 2010):
#   the dq model and vector control of PMSMs; torque ripple of PMSM and BLDC drives.
# * Harnefors and Nee, "Model-based current control of AC machines using the internal
#   model control method", IEEE Trans. Ind. Appl. 34(1), 1998.
# * Mohan, Undeland & Robbins, *Power Electronics*: PWM inverters and space vectors.
# * Deb et al., "A fast and elitist multiobjective genetic algorithm: NSGA-II",
#   IEEE TEC 6(2), 2002; the pymoo documentation (`NSGA2`, `minimize`, `Problem`).
# * The sympy documentation (`simplify`).
#
# Next: Lecture 8 — The comparison and the paper's claims.

# %% [markdown]
# ## Exercises
#
# The data for the exercises: a set of phase currents measured at a mechanical angle.

# %%
theta_m_ex = 0.9  # mechanical rotor angle (rad)
i_abc_ex = np.array(ctl.inv_park_abc(0.2, 0.7, p * theta_m_ex))  # phase currents (A)
print("phase currents (A):", i_abc_ex)

# %% [raw]
# # BEGIN QUESTION
# name: l07_park
# points: 2

# %% [markdown]
# **Exercise 7.1 -- Park by hand.** The rotor of the paper's motor stands at
# `theta_m_ex` (mechanical rad) and the phase currents are `i_abc_ex` (A). Compute the d
# and q currents (A) with the amplitude-invariant Clarke transform and the package's
# convention (d axis at `theta_e + pi`). Put them in `my_idq = (i_d, i_q)`.

# %%
# BEGIN SOLUTION
ia_, ib_, ic_ = i_abc_ex
theta_e_ex = p * theta_m_ex  # Park needs the electrical angle
al_ = (2 * ia_ - ib_ - ic_) / 3
be_ = (ib_ - ic_) / np.sqrt(3)
ang = theta_e_ex + np.pi
my_idq = (np.cos(ang) * al_ + np.sin(ang) * be_, -np.sin(ang) * al_ + np.cos(ang) * be_)
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
idq_ = np.asarray(my_idq, dtype=float).reshape(-1)
assert idq_.shape == (2,) and np.all(np.isfinite(idq_)), "my_idq must be two finite numbers"
back_ = np.array(ctl.inv_park_abc(idq_[0], idq_[1], p * theta_m_ex))
assert np.allclose(back_, i_abc_ex, atol=1e-6), (
    "the inverse transform of my_idq does not give the phase currents back "
    "(check the scaling and the angle)"
)

# %%
idq_ = np.asarray(my_idq, dtype=float).reshape(-1)
T_phase = ke * float(back_emf_shape(p * theta_m_ex, "sinusoidal") @ i_abc_ex)
assert abs(1.5 * ke * idq_[1] - T_phase) < 1e-6 * ke, (
    "3/2 ke i_q is not the torque ke sum f_x i_x of these currents in a sinusoidal-EMF motor"
)

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION

# %% [raw]
# # BEGIN QUESTION
# name: l07_sixth_harmonic
# points: 1

# %% [markdown]
# **Exercise 7.2 -- where the ripple lies.** FOC holds the paper's motor at a steady
# 85 rad/s under a 10 mN m load. At what frequency (Hz) is the largest component of the
# torque ripple below 2 kHz? Put it in `my_f_ripple` (Hz). The check simulates the run
# and looks at the spectrum.

# %%
# BEGIN SOLUTION
my_f_ripple = 6 * p * 85.0 / (2 * np.pi)
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
cruise85 = simulate_speed(
    "foc", speed_ref=85.0, t_step=0.0, duration=0.15, load_torque=0.01, dt_out=2e-5
)
f85 = ripple_peak(cruise85)
assert math.isfinite(float(my_f_ripple)), "my_f_ripple must be a number (Hz)"
assert abs(float(my_f_ripple) - f85) < 0.03 * f85, (
    f"the largest ripple component of the simulated torque is not at {float(my_f_ripple):.1f} Hz"
)

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION

# %% [raw]
# # BEGIN QUESTION
# name: l07_matched_gains
# points: 2

# %% [markdown]
# **Exercise 7.3 -- gains for the matched drive.** Find gains `[kp, ki, kd]` for FOC on
# the sinusoidal-EMF motor `sine` (with the speed PI `SPEED`, the default trajectory)
# that reach, at once,
#
# * `f1 < 0.1715 rad s` and
# * `f2 < 2.15`.
#
# The panel of section 7 for the matched drive will help (or a few simulations). Put the
# gains in `my_gains` (1/s, 1/s², -); the check simulates them.

# %%
# BEGIN SOLUTION
my_gains = [250.0, 1.2e5, 0.0]  # dialled on the panel: a soft kp, ki for the hold
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
g_ = np.asarray(my_gains, dtype=float).reshape(-1)
assert g_.shape == (3,) and np.all(np.isfinite(g_)) and np.all(g_ >= 0), (
    "my_gains must be three finite, non-negative numbers [kp, ki, kd]"
)
ex_ = simulate("foc", g_, trajectory=trajectory, motor=sine, speed_gains=SPEED).objectives
assert not ex_["failed"], "the simulation of these gains failed"
assert ex_["iae"] < 0.1715, f"tracking: f1 = {ex_['iae']:.5f} rad s is not below 0.1715"
assert ex_["thd"] < 2.15, f"torque distortion: f2 = {ex_['thd']:.3f} is not below 2.15"

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION
