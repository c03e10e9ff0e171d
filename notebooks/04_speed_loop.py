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
# # Lecture 3 — The speed PI loop (the paper's stage 1)
#
# **Aim.** The paper tunes its cascade in two stages: first the speed PI with the
# position loop open, then the position PID by NSGA-II. For stage 1 it cites "the
# methodology outlined in [10]" — but [10] is the NSGA-II paper, so the speed-PI method
# is in fact not given. This lecture supplies one a control engineer can defend: design
# the speed PI (and, for FOC, the current PIs) on the linear, *sampled* loop of lecture 2
# with python-control; check the design on the nonlinear switching simulation; refine it
# there with a single-objective optimiser under a robustness floor; and store the result
# as the package's default for stage 2.
#
# ## Learning goals
# After this lecture you can
#
# 1. build the sampled loop a microcontroller really closes: ZOH plant, one-sample
#    computation delay, backward-Euler PI;
# 2. design FOC's current PIs by internal-model control and check their margins;
# 3. design a speed PI from a phase-margin target on the exact discrete loop, and read
#    its margins, bandwidth and step response;
# 4. show by how much ignoring the computation delay overstates the margin, and why;
# 5. check a linear design on the switching simulation and explain where it differs;
# 6. refine gains on the nonlinear simulation with a stated objective and a robustness
#    floor, and judge whether the result is better;
# 7. check tuned gains against the package's shipped defaults, and say how those change.

# %%
import math
import time

import control as ct
import numpy as np
from IPython.display import display

from bldc_course import QUICK, DrivePars, MotorPars, defaults, plots, stage1, widgets
from bldc_course.control import pi_step
from bldc_course.defaults import default_gains
from bldc_course.design import (
    SpeedLoopModel,
    current_loop,
    design_current_pi,
    design_speed_pi,
)
from bldc_course.display import show_code, table
from bldc_course.loops import loop_margins
from bldc_course.simulate import simulate_speed

motor = MotorPars()  # the paper's motor (trapezoidal back-EMF)
drive = DrivePars()  # 12 V, 20 kHz: Ts = 50 us
Ts = drive.T_pwm
SCHEMES = ("six-step", "foc")
UNITS = {"six-step": ("s/rad", "1/rad"), "foc": ("A s/rad", "A/rad")}


def overshoot(t, w, t_step, w0, w1):
    """Overshoot (-) of a step from w0 to w1 (rad/s) at t_step (s), over the step size."""
    m = t >= t_step
    return float(np.max((w[m] - w1) * np.sign(w1 - w0)) / abs(w1 - w0))


# %% [markdown]
# ## 1. The loop a microcontroller closes
#
# The kernel samples the speed (and the currents) at the start of every PWM period,
# computes the new command, and applies it from the *next* period on, held for one
# period: a one-sample computation delay followed by a zero-order hold. Together they
# act like a dead time of about `1.5 Ts` = 75 µs, a phase lag of `360 f 1.5 Ts` degrees
# at the frequency `f`: 10.8° at 400 Hz, 54° at 2 kHz. The linear design must therefore
# be done on the *discrete* loop
#
# `L(z) = C(z) z^-1 G_zoh(z)`,   `C(z) = kp + ki Ts z/(z - 1)`,
#
# with `G_zoh` the exact ZOH sampling of the continuous plant of lecture 2 and `C` the
# backward-Euler PI the kernel computes (clamping anti-windup):

# %%
show_code(pi_step.py_func)

# %% [markdown]
# One detail of timing: at the start of period `k` the kernel samples the measurement and
# the reference together, `e[k] = r[k] - y[k]`, and the command computed from them is
# applied in period `k + 1` (the one-sample delay of the loop above). The linear
# predictions below use the same timing (`reference_lead=0`).
#
# ## 2. FOC: the current PIs
#
# With the back-EMF and the cross-coupling treated as disturbances each d-q axis is
# `1/(Ls s + R)`. Internal-model control cancels the plant pole with the PI zero,
# `ki/kp = R/Ls`, leaving `L = kp/(Ls s)`, which crosses over at `kp/Ls`: without delay a
# first-order closed loop of that bandwidth. At `f_bw = f_pwm/20 = 1 kHz`: `kp = 2 pi f_bw
# Ls`, `ki = 2 pi f_bw R`. The delay costs `360 f_bw 1.5 Ts = 27°`, so the phase margin
# is about 63°; the exact value comes from the sampled loop. The delay also lifts the
# closed loop around and above the crossover, so its -3 dB bandwidth (the table's last
# row) lies well above `f_bw`, at about 2.7 kHz: `f_bw` is the design's crossover, not
# the closed loop's bandwidth.

# %%
cur = design_current_pi(motor, drive)
L_i, T_i = current_loop(motor, drive, cur)
L_i0, T_i0 = current_loop(motor, drive, cur, delay_samples=0)
m_i, m_i0 = loop_margins(L_i), loop_margins(L_i0)
table(
    ["current PI", "value"],
    [
        ["kp, ki", f"{cur.kp:.3f} V/A, {cur.ki:.0f} V/(A s)"],
        ["phase margin: estimate 90 - 540 f_bw/f_pwm", f"{cur.phase_margin_estimate_deg:.1f}°"],
        ["phase margin: sampled loop with delay", f"{cur.phase_margin_deg:.1f}°"],
        ["phase margin: sampled loop, delay ignored", f"{m_i0['phase_margin_deg']:.1f}°"],
        ["gain margin (with delay)", f"{cur.gain_margin_db:.1f} dB"],
        ["closed-loop bandwidth (with delay)", f"{cur.closed_loop_bandwidth_hz:.0f} Hz"],
    ],
)  # fmt: skip
plots.bode({"current loop, with delay": L_i, "current loop, delay ignored": L_i0},
           margins=True, title="FOC current loop (each axis), sampled")  # fmt: skip

# %%
# Checks: the current loop meets a 60 deg target with delay, within 2 deg of the
# 1.5 Ts estimate; ignoring the delay would claim about 20 deg more; GM above 6 dB.
assert cur.phase_margin_deg >= 60.0
assert abs(cur.phase_margin_deg - cur.phase_margin_estimate_deg) < 2.0
assert m_i0["phase_margin_deg"] - cur.phase_margin_deg > 15.0
assert cur.gain_margin_db > 6.0
assert 2.5e3 < cur.closed_loop_bandwidth_hz < 3e3  # "about 2.7 kHz", above f_bw = 1 kHz

# %% [markdown]
# ## 3. The speed PI from a phase-margin target
#
# The speed PI sees the plant `P(z)`: for six-step the delayed ZOH plant `d -> omega`,
# for FOC the closed current loops around the d-q model (`iq_ref -> omega`). At a chosen
# crossover `w_c` the two conditions `|L| = 1` and `arg L = -180° + PM` are linear in
# `(kp, ki)` and give both gains in closed form. Of all crossovers with `kp, ki >= 0`,
# `design_speed_pi` takes the one with the **largest integral gain** — after a load
# step the integral of the speed error is exactly `Δu/ki`, so this is the best load
# rejection at the required phase margin (Åström and Hägglund's criterion). Target:
# PM = 60°. `SpeedLoopModel` holds the same loop for any gains (for the maps and the
# panel below).

# %%
models = {s: SpeedLoopModel(s, motor, drive) for s in SCHEMES}
design = {s: models[s].design for s in SCHEMES}
rows = []
for s in SCHEMES:
    d = design[s]
    T = ct.feedback(models[s].loop(d.kp, d.ki), 1)
    info = ct.step_info(T)
    rows.append([
        s, f"{d.kp:.4g} {UNITS[s][0]}", f"{d.ki:.4g} {UNITS[s][1]}",
        f"{d.phase_margin_deg:.1f}°", f"{d.gain_margin_db:.1f} dB",
        f"{d.crossover_hz:.0f} Hz", f"{d.closed_loop_bandwidth_hz:.0f} Hz",
        f"{d.max_sensitivity:.2f}", f"{info['Overshoot']:.1f} %",
        f"{1e3 * info['SettlingTime']:.2f} ms",
    ])  # fmt: skip
table(
    ["scheme", "kp", "ki", "PM", "GM", "crossover", "bandwidth", "max |S|", "overshoot",
     "settling (2 %)"],
    rows,
)  # fmt: skip
plots.bode(
    {f"{s}: L(z)": models[s].loop(design[s].kp, design[s].ki) for s in SCHEMES},
    margins=True,
    title="Speed loops as designed (ZOH plant, one-sample delay, backward PI)",
)

# %%
# Checks: each design meets its 60 deg target on the exact discrete loop (to 0.1 deg),
# keeps more than 6 dB of gain margin, and its -3 dB bandwidth lies above the crossover.
for s in SCHEMES:
    d = design[s]
    assert abs(d.phase_margin_deg - 60.0) < 0.1, (s, d.phase_margin_deg)
    assert d.gain_margin_db > 6.0
    assert d.closed_loop_bandwidth_hz > d.crossover_hz
    m = models[s].exact_margins(d.kp, d.ki)  # python-control on the same loop agrees
    assert math.isclose(m["phase_margin_deg"], d.phase_margin_deg, abs_tol=1e-6)

# %% [markdown]
# *Study question.* Both loops cross over near 400-460 Hz although the six-step plant
# has its corner at `1/(2 pi tau_em) = 260 Hz` and the FOC plant (with its current loop)
# looks like an integrator. What limits the crossover in each case: the plant or the
# delay?
#
# ## 4. What the computation delay costs
#
# Two ways to forget the `z^-1`: design without it (and run the gains on the real loop),
# or design with it but *analyse* without it. Both overstate the margin.

# %%
rows, lost = [], {}
for s in SCHEMES:
    m_real = models[s]
    m_free = SpeedLoopModel(s, motor, drive, delay_samples=0)  # a loop without z^-1
    d_free = m_free.design  # designed for PM 60 without the delay
    pm_true = m_real.exact_margins(d_free.kp, d_free.ki)["phase_margin_deg"]
    pm_claim = m_free.exact_margins(design[s].kp, design[s].ki)["phase_margin_deg"]
    lost[s] = (pm_true, pm_claim, 360.0 * design[s].crossover_hz * Ts)
    rows.append([
        s, f"{pm_true:.1f}°", f"{pm_claim:.1f}°",
        f"{pm_claim - design[s].phase_margin_deg:.1f}°", f"{lost[s][2]:.1f}°",
    ])  # fmt: skip
table(
    ["scheme", "designed without delay: true PM", "real design analysed without delay",
     "overstated by", "360 f_c Ts"],
    rows,
)  # fmt: skip

# %% [markdown]
# For six-step the missing `z^-1` is exactly the phase `360 f_c Ts` at the crossover
# (the ZOH's half sample is in both models). For FOC the delay sits inside the current
# loop, whose bandwidth (2.7 kHz) is six times the speed crossover: the speed loop only
# sees what the delay does to the closed current loop, which is much less. A design that
# forgets the delay ends with 51.5° instead of 60° (six-step) or 57.3° (FOC); an analysis
# that forgets it claims 7.0° (six-step) or 1.9° (FOC) that are not there.

# %%
# Checks: forgetting the delay overstates the margin for both schemes; for six-step the
# overstatement equals the delay's phase 360 f_c Ts at the crossover within 0.5 deg.
for s in SCHEMES:
    pm_true, pm_claim, phase = lost[s]
    assert pm_true < 60.0 - 1.0 and pm_claim > 60.0 + 1.0, (s, pm_true, pm_claim)
assert abs((lost["six-step"][1] - 60.0) - lost["six-step"][2]) < 0.5

# %% [markdown]
# ## 5. The linear design on the switching simulation
#
# A speed step 20 → 40 rad/s at 10 ms, from a steady 20 rad/s, with a 20 mN m load
# (the drive conducts continuously) and without load. The dashed line is the linear
# prediction of the sampled loop. FOC is also run on a motor with a sinusoidal back-EMF,
# the d-q model's assumption.

# %%
t_s = 0.010  # s


def ref_20_40(t):
    """Speed reference (rad/s): 20 rad/s, then 40 rad/s from t_s on."""
    return np.where(t >= t_s, 40.0, 20.0)


checks5 = {}
for s in SCHEMES:
    d = design[s]
    cases = {}
    for load in (0.02, 0.0):
        curves = {}
        motors = {"paper's motor": motor}
        if s == "foc":
            motors["sinusoidal back-EMF"] = motor.replace(emf_shape="sinusoidal")
        for name, mot in motors.items():
            r = simulate_speed(s, [d.kp, d.ki], speed_ref=ref_20_40, load_torque=load,
                                   duration=0.016, motor=mot, dt_out=1e-5)  # fmt: skip
            curves[f"switching, {name}"] = (r.t, r.omega)
            after = (r.t >= t_s) & (r.t < t_s + 0.003)
            w_lin = 20.0 + models[s].step(d.kp, d.ki, r.t - t_s, 20.0)
            checks5[(s, load, name)] = (
                overshoot(r.t, r.omega, t_s, 20, 40),
                np.max(np.abs(r.omega[after] - w_lin[after])) / 20.0,
            )
        t_lin = np.arange(0.0, 0.016, 1e-5)
        curves["linear model"] = (t_lin, 20.0 + models[s].step(d.kp, d.ki, t_lin - t_s, 20.0))
        cases[f"{s}, T_L = {1e3 * load:.0f} mN m"] = curves
    display(plots.step_comparison(cases, ylabel="speed ω (rad/s)",
                                  title=f"{s}: linear design on the switching model"))  # fmt: skip
os_lin = {s: overshoot(t_lin, 20 + models[s].step(design[s].kp, design[s].ki, t_lin - t_s, 20),
                       t_s, 20, 40) for s in SCHEMES}  # fmt: skip
table(
    ["run", "overshoot", "largest deviation from the linear model (first 3 ms)"],
    [[f"{s}, {1e3 * load:.0f} mN m, {name}", f"{100 * o:.1f} %", f"{100 * e:.1f} % of the step"]
     for (s, load, name), (o, e) in checks5.items()]
    + [[f"{s}, linear model", f"{100 * os_lin[s]:.1f} %", ""] for s in SCHEMES],
)  # fmt: skip

# %% [markdown]
# * **Six-step under load** follows the linear prediction up to its first overshoot;
#   after that the commutation dips (a few rad/s at this load) ride on the response.
# * **Six-step without load** does not: at 20 rad/s the drive idles in discontinuous
#   conduction with a duty of a few percent, far below the `d Vdc = 2 ke omega` of the
#   averaged model, because the floating terminal already supplies the back-EMF. A duty
#   increase first has to fill that gap (a slow start), then the integrator overshoots,
#   and once the current falls back to zero the motor cannot be braked except by a
#   *negative* duty: the speed hangs above the reference until the integrator has
#   unwound. The linear model knows nothing of this.
# * **FOC on the sinusoidal motor** is the linear model to within a fraction of a
#   percent. **FOC on the paper's trapezoidal motor** rises faster: its torque per
#   ampere of `iq` is `12/pi^2 = 1.216` times what the d-q model assumes (lecture 2),
#   so the speed loop's gain is 1.7 dB higher than designed.

# %%
# Checks: FOC on a sinusoidal motor matches the linear loop within 3 % of the step; under
# load six-step's first overshoot is within 5 points of the linear one; without load
# (discontinuous conduction) six-step overshoots more than 3 times as much as predicted.
assert checks5[("foc", 0.0, "sinusoidal back-EMF")][1] < 0.03
assert checks5[("foc", 0.02, "sinusoidal back-EMF")][1] < 0.03
assert abs(checks5[("six-step", 0.02, "paper's motor")][0] - os_lin["six-step"]) < 0.05
assert checks5[("six-step", 0.0, "paper's motor")][0] > 3 * os_lin["six-step"]

# %% [markdown]
# ## 6. Refinement on the nonlinear simulation
#
# The linear design is a good start but not the end: the switching model adds
# discontinuous conduction, commutation, limits and (FOC) a stronger motor. Stage 1 is
# therefore finished on the switching simulation with a single-objective optimiser.
#
# **Scenario** (`stage1.SpeedScenario()`): 0 → 40 rad/s at 2 ms and 40 → 80 rad/s at
# 14 ms without load; a 20 mN m load from 26 ms on; then 80 → 30 rad/s (braking) at
# 36 ms and 30 → 60 rad/s at 48 ms; 60 ms in all.
#
# **Objective**, in seconds:
#
# `J = ∫|ω_ref - ω| dt / Σ|Δω_k|  +  1 ms · Σ_k max(0, os_k - 5 %)  +  floor penalty`
#
# — the IAE of the speed over the whole scenario per unit of reference step (an
# "equivalent delay", which includes the dip after the load step), plus 1 ms per unit of
# overshoot beyond 5 % for each reference step. **Robustness floor:** a tuning on one
# model overfits that model, and the position loop of stage 2 sees every overshoot of
# the speed loop; so each candidate's *linear* loop must keep PM ≥ 45° and GM ≥ 6 dB,
# each 10° or 6 dB short costing 10 ms.
#
# **Optimiser** (`stage1.refine_speed_pi`): the gains move by factors, `x = ln(g/g0)`;
# a 7 × 7 grid from 1/4 to 4 times the linear design is simulated in one batched call,
# then Nelder-Mead (scipy, at most 80 iterations) starts from the best grid point
# (`stage1.DESIGN_REFINEMENT`; under test: a 3 × 3 grid and 15 iterations). The simulation is
# deterministic, so the result is reproducible. The start is always evaluated, so the
# refined objective can only be lower or equal.

# %%
scenario = stage1.SpeedScenario()
opts = dict(grid_points=3, maxiter=15) if QUICK else stage1.DESIGN_REFINEMENT
ref, t_ref = {}, {}
for s in SCHEMES:
    t0 = time.perf_counter()
    ref[s] = stage1.refine_speed_pi(s, scenario=scenario, model=models[s], **opts)
    t_ref[s] = time.perf_counter() - t0
evals = {}
for s in SCHEMES:
    J, met, res = stage1.evaluate_speed_pi(s, np.array([ref[s].start, ref[s].gains]), scenario)
    evals[s] = (J, met, res)
rows = []
for s in SCHEMES:
    r, (J, met, _res) = ref[s], evals[s]
    for k, name in enumerate(("linear design", "refined")):
        g = (r.start, r.gains)[k]
        mg = (r.margins_start, r.margins)[k]
        rows.append([
            s, name, f"{g[0]:.4g}", f"{g[1]:.4g}", f"{1e3 * (r.J_start, r.J)[k]:.3f} ms",
            f"{mg['phase_margin_deg']:.1f}° / {mg['gain_margin_db']:.1f} dB",
            " ".join(f"{100 * v:.0f}" for v in met["overshoot"][k]),
            " ".join(f"{1e3 * v:.1f}" for v in met["settling_time"][k]),
            f"{met['load_dip'][k]:.1f}",
        ])  # fmt: skip
    print(f"{s}: {r.n_evaluations} simulations in {t_ref[s]:.2f} s ({r.message}); "
          f"gains x {r.gains[0] / r.start[0]:.2f} (kp), x {r.gains[1] / r.start[1]:.2f} (ki); "
          f"J {100 * r.improvement:.0f} % lower")  # fmt: skip
table(
    ["scheme", "gains", "kp", "ki", "J", "PM / GM (linear loop)", "overshoot per step (%)",
     "settling per step (ms)", "load dip (rad/s)"],
    rows,
)  # fmt: skip

# %%
for s in SCHEMES:
    _J, _met, res = evals[s]
    t_lin, w_lin = models[s].response(*ref[s].start, scenario)
    display(plots.speed_loop_runs(
        res, ["linear design", "refined on the switching model"],
        linear={"linear model, linear design": (t_lin, w_lin)},
        title=f"{s}: stage-1 scenario before and after refinement",
    ))  # fmt: skip

# %% [markdown]
# Where the optimiser went: the objective over the `(kp, ki)` plane (without the floor
# penalty), the phase-margin contours of the linear loop, the linear design, the
# Nelder-Mead path and the refined gains.

# %%
n_map = 5 if QUICK else 13
f_map = np.exp(np.linspace(math.log(0.25), math.log(4.0), n_map))
for s in SCHEMES:
    g0 = ref[s].start
    KP, KI = np.meshgrid(g0[0] * f_map, g0[1] * f_map)
    G = np.column_stack([KP.ravel(), KI.ravel()])
    J_map, _m, _r = stage1.evaluate_speed_pi(s, G, scenario)
    pm_map, _gm = models[s].margins(KP, KI)
    display(plots.objective_map(
        g0[0] * f_map, g0[1] * f_map, np.asarray(J_map).reshape(KP.shape), pm=pm_map,
        points={"linear design": g0, "refined": ref[s].gains}, path=ref[s].path,
        units=UNITS[s], title=f"{s}: objective J on the switching model",
    ))  # fmt: skip

# %% [markdown]
# Both schemes want more proportional gain than the 60° design gives. For six-step the
# optimum sits on the 45° floor: the no-load steps, where discontinuous conduction makes
# the drive overshoot and brake late, reward a stiffer loop. For FOC the optimum lies
# inside the floor; the trapezoidal motor's higher torque constant already stiffens its
# loop, and the current limit (1 A) caps what a higher gain can buy on the large steps.

# %%
# Checks: the refined objective is no worse than the linear design's (both schemes);
# the refined loops keep the floor (PM >= 45 deg within 1 deg, the floor is a penalty;
# GM >= 6 dB within 0.3 dB); FOC settles every step within 1 ms (+-5 % or 4 rad/s) with
# less than 15 % overshoot; six-step settles the steps under load within 2 ms with
# less than 10 % overshoot, and the no-load 40 -> 80 rad/s step within 10 ms.
for s in SCHEMES:
    r = ref[s]
    assert r.J <= r.J_start, (s, r.J, r.J_start)
    assert r.margins["phase_margin_deg"] >= 44.0 and r.margins["gain_margin_db"] >= 5.7
_J, met_f, _r = evals["foc"]
assert np.all(met_f["settling_time"][1] < 1e-3) and np.all(met_f["overshoot"][1] < 0.15)
_J, met_6, _r = evals["six-step"]
assert np.all(met_6["settling_time"][1][2:] < 2e-3) and np.all(met_6["overshoot"][1][2:] < 0.10)
assert met_6["settling_time"][1][1] < 10e-3

# %% [markdown]
# **Why a floor?** Without it the optimiser takes what this scenario pays for. Refine
# six-step again with the floor lowered to 20° and compare both results on a step the
# scenario does not contain, 20 → 40 rad/s under load:

# %%
low = stage1.refine_speed_pi("six-step", scenario=scenario, model=models["six-step"],
                             min_phase_margin_deg=20.0, **opts)  # fmt: skip
chk = simulate_speed("six-step", np.array([ref["six-step"].gains, low.gains]),
                         speed_ref=ref_20_40, load_torque=0.02, duration=0.016)  # fmt: skip
os_floor = [overshoot(chk.t, chk.omega[k], t_s, 20, 40) for k in range(2)]
for name, r, o in (("45°", ref["six-step"], os_floor[0]), ("20°", low, os_floor[1])):
    print(
        f"floor {name}: J = {1e3 * r.J:.3f} ms, PM {r.margins['phase_margin_deg']:.1f}°, "
        f"gains {r.gains[0]:.4g}, {r.gains[1]:.4g}; loaded-step overshoot {100 * o:.0f} %"
    )

# %%
# Check: without the floor the refined loop has less margin and overshoots more on
# the step outside the scenario.
assert low.margins["phase_margin_deg"] < ref["six-step"].margins["phase_margin_deg"]
assert os_floor[1] > os_floor[0]

# %% [markdown]
# *Study question.* The objective weights overshoot at 1 ms per unit. Which way would
# the six-step optimum move if the scenario contained only loaded steps? Try it with a
# `SpeedScenario(load_time=0.0005, ...)`.
#
# ## 7. A panel to dial the speed PI
#
# Move the sliders (released, not dragged: each change simulates the 60 ms scenario on
# the switching model and redraws). The status line shows the linear loop's margins
# and bandwidth and the objective of the switching run; the dashed line is the linear
# prediction, drawn while the linear loop is stable.

# %%
panel = widgets.speed_pi_panel(
    "six-step", presets={"refined": ref["six-step"].gains}, model=models["six-step"]
)
panel

# %%
# What a slider release does, programmatically (as the test runs it): three redraws. Where
# the time of the last one went (it varies with the machine's load; `make bench` measures
# the redraw over many moves):
for f in (1.5, 1.0 / 1.5, 1.0):
    panel.set_gains(ref["six-step"].gains * np.array([f, 1.0]))
tm = {k: f"{1e3 * v:.0f} ms" for k, v in panel.timing.items()}
print(
    f"last redraw {tm['total_s']}: simulation {tm['simulate_s']}, linear loop "
    f"{tm['linear_s']}, figure {tm['plot_s']}"
)

# %% [markdown]
# ## 8. The refined gains are the package defaults
#
# `default_gains(scheme)` — what stage 2 and every closed-loop simulation use when no
# speed gains are given — reads `bldc_course/defaults.json`, which ships with the package,
# and falls back to the linear design for a scheme it does not hold. This lecture does not
# write that file: running the course leaves the package as it found it. The shipped gains
# change only by an explicit command,
#
# `python -m bldc_course design --write`
#
# which runs the refinement of section 6 with the same settings
# (`stage1.DESIGN_REFINEMENT`) for both schemes, prints the refined gains against the
# shipped ones, and writes a scheme's gains only where they differ by more than
# `defaults.DEFAULTS_RTOL`; without `--write` it only prints (a few seconds). The refinement
# is deterministic on one machine, but the last bits of floating-point arithmetic differ
# between machines and move the FOC gains in their 7th digit, so the check below compares
# within a relative 1e-4, not to the bit. (Under test the refinement is shortened and ends
# elsewhere: the comparison is shown, not asserted.)

# %%
shipped = defaults.load_speed_defaults()
cmp = defaults.compare_speed_defaults({s: ref[s].gains for s in SCHEMES})
table(
    ["scheme", "shipped kp, ki", "refined here kp, ki", "largest relative difference"],
    [[s, ", ".join(f"{v:.6g}" for v in c["shipped"]), ", ".join(f"{v:.6g}" for v in c["new"]),
      f"{np.max(c['rel_diff']):.1e}"] for s, c in cmp.items()],
)  # fmt: skip
for s in SCHEMES:
    g = default_gains(s)
    print(f"default_gains({s!r})['speed'] = {g['speed']}  ({g['source']})")
agree = all(c["agree"] for c in cmp.values())
print(f"refined here and shipped {'agree' if agree else 'differ'} within rtol "
      f"{defaults.DEFAULTS_RTOL:g}" + (" (a shortened test run)" if QUICK else ""))  # fmt: skip

# %%
# Checks: default_gains serves the shipped file's speed gains; the full run's refinement
# reproduces them within DEFAULTS_RTOL = 1e-4 (machines differ in the 7th digit).
for s in SCHEMES:
    assert default_gains(s)["speed"] == shipped[s], s
assert defaults.DEFAULTS_RTOL == 1e-4  # the tolerance the text states
if not QUICK:
    assert agree, f"{cmp}: see `python -m bldc_course design`; --write stores the refined gains"

# %% [markdown]
# ## 9. Summary
#
# * The speed loop is designed on the sampled loop with ZOH and the one-sample delay;
#   the PI is the backward-Euler law the kernel runs. Forgetting the delay overstates
#   the phase margin by `360 f_c Ts` (7° for six-step; less for FOC, whose delay hides
#   inside the current loop), and a design that forgets it keeps only 51.5° of its 60°.
# * Linear designs for PM = 60°: six-step crosses over near 390 Hz, FOC near 460 Hz
#   (current loops by IMC, crossover 1 kHz, PM 64°).
# * On the switching model the linear design holds where the drive conducts
#   continuously (six-step under load, FOC on a sinusoidal motor) and not at light
#   load (six-step DCM) or with a trapezoidal motor under FOC (21.6 % more torque per
#   ampere).
# * Refining on the switching model with a stated objective and a margin floor lowers
#   the objective by 40-50 %; the floor keeps the loop fit for what the scenario does
#   not test. The refined gains are the package defaults for stage 2.
#
# ## Exercise: a phase-margin target for a step without overshoot
#
# Choose the phase-margin target of the six-step speed PI so that the linear loop's
# step response overshoots by less than 2 % while its -3 dB bandwidth stays above
# 600 Hz. Put the target in `my_pm` (degrees); the check designs the PI with it, checks
# both properties on the linear loop, and also shows what the switching model does
# with it on the loaded 20 → 40 rad/s step.

# %%
# modify here: the phase-margin target (deg)
my_pm = None

# %%
if my_pm is None:
    print("Exercise not attempted yet: set my_pm above. Hint: design_speed_pi takes "
          "phase_margin_deg; compare a few values with ct.step_info.")  # fmt: skip
else:
    d_ex = design_speed_pi(motor, drive, "six-step", phase_margin_deg=float(my_pm))
    info_ex = ct.step_info(ct.feedback(models["six-step"].loop(d_ex.kp, d_ex.ki), 1))
    r_ex = simulate_speed("six-step", [d_ex.kp, d_ex.ki], speed_ref=ref_20_40,
                              load_torque=0.02, duration=0.016)  # fmt: skip
    print(f"PM {my_pm}°: linear overshoot {info_ex['Overshoot']:.2f} %, bandwidth "
          f"{d_ex.closed_loop_bandwidth_hz:.0f} Hz; switching model, loaded step: overshoot "
          f"{100 * overshoot(r_ex.t, r_ex.omega, t_s, 20, 40):.1f} %")  # fmt: skip
    assert info_ex["Overshoot"] < 2.0, "the linear step overshoots by 2 % or more"
    assert d_ex.closed_loop_bandwidth_hz > 600.0, "the bandwidth fell below 600 Hz"
    print("Check passed.")
