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
# # Lecture 4 — The speed loop (stage 1)
#
# **Aim.** The paper tunes its cascade in two stages: first the speed PI with the position
# loop open, then the position PID by NSGA-II. For stage 1 it cites "the methodology
# outlined in [10]" — but [10] is the NSGA-II paper, so the speed-PI method is in fact not
# given. This lecture supplies one a control engineer can defend: design the speed PI (and,
# for FOC, the current PIs) on the linear, *sampled* loop of lecture 3 with python-control,
# the closed-form design written in the cell; read its margins with
# `ct.stability_margins`; see what the computation delay costs; check the design on the
# switching simulation; and refine it there, which gives the package's default gains.
#
# ## Learning goals
# After this lecture you can
#
# 1. build the sampled loop a microcontroller really closes: ZOH plant, one-sample
#    computation delay, backward-Euler PI;
# 2. design FOC's current PIs by internal-model control and check their margins;
# 3. solve `kp + ki I(z) = e^{j(-pi+PM)} / P(z)` for a PI with a given phase margin at a
#    given crossover, and choose the crossover for the best load rejection;
# 4. show by how much ignoring the computation delay overstates the margin, and why;
# 5. check a linear design on the switching simulation and explain where it differs;
# 6. refine gains on the nonlinear simulation with a stated objective and a robustness
#    floor, and judge whether the result is better.
#
# **Time:** about 45 minutes.

# %%
import math
import warnings

import control as ct
import ipywidgets
import numpy as np
from IPython.display import display

from bldc_course import QUICK, DrivePars, MotorPars, defaults, design, plots, stage1, widgets
from bldc_course import linear as lin
from bldc_course.control import pi_step
from bldc_course.display import show_code, table
from bldc_course.loops import closed_loop_bandwidth  # ct.bandwidth misreads discrete systems
from bldc_course.simulate import simulate_speed

motor = MotorPars()  # the paper's motor (trapezoidal back-EMF)
drive = DrivePars()  # 12 V, 20 kHz: Ts = 50 us
Ts = drive.T_pwm
SCHEMES = ("six-step", "foc")
UNITS = {"six-step": ("s/rad", "1/rad"), "foc": ("A s/rad", "A/rad")}
z = ct.tf([1.0, 0.0], [1.0], Ts)  # the shift operator, dt = Ts


def margins(L):
    """ct.stability_margins of a loop: gm (-), pm (deg), sm (-), w_pc, w_gc, w_ms (rad/s)."""
    with warnings.catch_warnings():  # its 'poly' method falls back to 'frd' where
        warnings.simplefilter("ignore")  # round-off threatens, and says so each time
        return ct.stability_margins(L)


def overshoot(t, w, t_step, w0, w1):
    """Overshoot (-) of a step from w0 to w1 (rad/s) at t_step (s), over the step size."""
    m = t >= t_step
    return float(np.max((w[m] - w1) * np.sign(w1 - w0)) / abs(w1 - w0))


# %% [markdown]
# ## 1. The loop a microcontroller closes
#
# The kernel samples the speed (and the currents) at the start of every PWM period,
# computes the new command, and applies it from the *next* period on, held for one period:
# a one-sample computation delay followed by a zero-order hold. Together they act like a
# dead time of about `1.5 Ts` = 75 µs, a phase lag of `360 f 1.5 Ts` degrees at the
# frequency `f`: 10.8° at 400 Hz, 54° at 2 kHz. The linear design is therefore done on the
# *discrete* loop
#
# `L(z) = C(z) z^-1 G_zoh(z)`,   `C(z) = kp + ki I(z)`,   `I(z) = Ts z/(z - 1)`,
#
# with `G_zoh` the exact ZOH sampling of the continuous plant of lecture 3 and `C` the
# backward-Euler PI the kernel computes (with clamping anti-windup): the new error enters
# the integral before the output is formed.

# %%
show_code(pi_step.py_func)

# %% [markdown]
# The six-step plant `P(z) = z^-1 G_zoh(z)` from duty to speed, built from lecture 3's
# model: linearise (at standstill; the model is linear anyway), keep `d -> omega`, sample
# with a ZOH, add the delay. `design.speed_plant` builds the same plant (and, for FOC, the
# one with the current loops closed, section 2); the check compares the two.

# %%
sys6 = lin.six_step_nlsys(motor, drive)  # the ct.nlsys of lecture 3
op0 = lin.operating_point(sys6, 0.0)  # standstill, no load
G6 = ct.minreal(ct.ss2tf(sys6.linearize(op0.xe, op0.ue, copy_names=True)["omega", "d"]),
                verbose=False)  # d -> omega (rad/s per unit duty), continuous  # fmt: skip
P6 = ct.sample_system(G6, Ts, "zoh") / z  # ZOH, then one sample of computation delay
P6_free = ct.sample_system(G6, Ts, "zoh")  # the same without the delay
PLANT = {
    "six-step": P6,
    "foc": design.omega_tf(design.speed_plant(motor, drive, "foc")),  # iq_ref -> omega
}
print(P6)

# %%
# Check: the plant written here is the package's (the frequency response to 1e-6).
w_chk = 2 * np.pi * np.array([10.0, 300.0, 3000.0])
P_pkg = design.omega_tf(design.speed_plant(motor, drive, "six-step"))
assert np.allclose(P6(np.exp(1j * w_chk * Ts)), P_pkg(np.exp(1j * w_chk * Ts)), rtol=1e-6)

# %% [markdown]
# ## 2. FOC: the current PIs
#
# With the back-EMF and the cross-coupling treated as disturbances each d-q axis is
# `1/(Ls s + R)`. Internal-model control cancels the plant pole with the PI zero,
# `ki/kp = R/Ls`, leaving `L = kp/(Ls s)`, which crosses over at `kp/Ls`: without delay a
# first-order closed loop of that bandwidth. At `f_bw = f_pwm/20 = 1 kHz`:
# `kp = 2 pi f_bw Ls`, `ki = 2 pi f_bw R`. The delay costs `360 f_bw 1.5 Ts = 27°`, so the
# phase margin is about 63°; the exact value comes from the sampled loop. The delay also
# lifts the closed loop around and above the crossover, so its -3 dB bandwidth lies well
# above `f_bw`: `f_bw` is the design's crossover, not the closed loop's bandwidth.
#
# `ct.stability_margins` returns six values: the gain margin (a ratio), the phase margin
# (deg), the stability margin (the least distance of the Nyquist curve to -1, i.e.
# `1/max|S|`), and the three frequencies (rad/s) where they are read.

# %%
f_bw = drive.f_pwm / 20  # Hz
kp_i, ki_i = 2 * math.pi * f_bw * motor.Ls, 2 * math.pi * f_bw * motor.R  # V/A, V/(A s)
G_axis = ct.sample_system(ct.tf([1.0], [motor.Ls, motor.R]), Ts, "zoh")  # 1/(Ls s + R), A/V
C_i = kp_i + ki_i * Ts * z / (z - 1)
L_i, L_i0 = C_i * G_axis / z, C_i * G_axis  # with and without the delay
gm_i, pm_i, sm_i, _wpc, wgc_i, _wms = margins(L_i)
pm_i0 = margins(L_i0)[1]
bw_i = closed_loop_bandwidth(ct.feedback(L_i, 1))  # Hz, -3 dB of i_ref -> i
cur = design.design_current_pi(motor, drive)  # the package's design, which FOC runs use
table(
    ["current PI", "value"],
    [
        ["kp, ki", f"{kp_i:.3f} V/A, {ki_i:.0f} V/(A s)"],
        ["phase margin: estimate 90 - 540 f_bw/f_pwm", f"{90 - 540 * f_bw / drive.f_pwm:.1f}°"],
        ["phase margin: sampled loop with delay", f"{pm_i:.1f}°"],
        ["phase margin: sampled loop, delay ignored", f"{pm_i0:.1f}°"],
        ["gain margin (with delay)", f"{20 * math.log10(gm_i):.1f} dB"],
        ["crossover (with delay)", f"{wgc_i / (2 * math.pi):.0f} Hz"],
        ["closed-loop -3 dB bandwidth (with delay)", f"{bw_i:.0f} Hz"],
    ],
)  # fmt: skip
plots.bode({"current loop, with delay": L_i, "current loop, delay ignored": L_i0},
           margins=True, title="FOC current loop (each axis), sampled")  # fmt: skip

# %%
# Checks: the current loop meets a 60 deg target with delay, within 2 deg of the 1.5 Ts
# estimate; ignoring the delay would claim about 20 deg more; GM above 6 dB; the closed
# loop's bandwidth lies above f_bw; the package's design_current_pi is this design.
assert pm_i >= 60.0 and abs(pm_i - (90 - 540 * f_bw / drive.f_pwm)) < 2.0
assert pm_i0 - pm_i > 15.0
assert 20 * math.log10(gm_i) > 6.0
assert 2.5e3 < bw_i < 3e3  # about 2.7 kHz, above f_bw = 1 kHz
assert math.isclose(cur.kp, kp_i) and math.isclose(cur.ki, ki_i)
assert math.isclose(cur.phase_margin_deg, pm_i, abs_tol=1e-6)

# %% [markdown]
# ## 3. The speed PI from a phase-margin target
#
# The speed PI sees the plant `P(z)`: for six-step `d -> omega` with delay, for FOC the
# closed current loops around the d-q model (`iq_ref -> omega`). At a chosen crossover
# `w_c` the two conditions `|L| = 1` and `arg L = -180° + PM` say that
#
# `kp + ki I(z) = e^{j(-pi + PM)} / P(z)`   at `z = e^{j w_c Ts}`.
#
# The left side is linear in `(kp, ki)` with complex coefficients `1` and `I(z)`, so the
# real and imaginary parts give both gains in closed form: `ki = Im(rhs)/Im(I)`,
# `kp = Re(rhs) - ki Re(I)`. Written out:


# %%
def pi_for_crossover(P, f_c, pm_deg, integrator=lambda zc: Ts * zc / (zc - 1)):
    """(kp, ki) with |L| = 1 and arg L = -180 + pm_deg at f_c (Hz, scalar or array)."""
    zc = np.exp(1j * 2 * np.pi * np.asarray(f_c, dtype=float) * Ts)
    rhs = np.exp(1j * (-np.pi + np.radians(pm_deg))) / P(zc)  # what C(z_c) must be
    I_c = integrator(zc)  # backward Euler: Ts z/(z - 1)
    ki = rhs.imag / I_c.imag
    kp = rhs.real - ki * I_c.real
    return kp, ki


# %% [markdown]
# Each crossover gives one PI. Which one? After a load-torque step the integral state must
# supply the whole steady change `Δu` of the PI output, so the integral of the speed error
# is exactly `Δu/ki`: the largest `ki` is the best load rejection at the required phase
# margin (the "maximum integral gain" criterion of Åström and Hägglund). Sweep the
# crossover, keep `kp, ki >= 0`, take the largest `ki`. Target: PM = 60°.

# %%
f_sweep = np.logspace(1, math.log10(0.45 / Ts), 4000)  # Hz, up to 0.9 Nyquist
sweep, design_here = {}, {}
for s in SCHEMES:
    kp_s, ki_s = pi_for_crossover(PLANT[s], f_sweep, 60.0)
    ok = (kp_s >= 0) & (ki_s >= 0)
    k = int(np.argmax(np.where(ok, ki_s, -np.inf)))
    sweep[s] = (kp_s, ki_s, ok)
    design_here[s] = (kp_s[k], ki_s[k], f_sweep[k])
plots.pi_gains_against_crossover(
    f_sweep, sweep, {s: d[2] for s, d in design_here.items()}, units=UNITS,
    title="PI gains for PM = 60° against the crossover",
)  # fmt: skip

# %% [markdown]
# `ct.stability_margins` of the loop with these gains reads the margins back: a check,
# not an assumption. The package's `design.design_speed_pi` is the same design (it refines
# the crossover with a scalar optimiser instead of the grid); the default gains of every
# simulation start from it.

# %%
rows, L_design, m_design = [], {}, {}
for s in SCHEMES:
    kp, ki, f_c = design_here[s]
    L = (kp + ki * Ts * z / (z - 1)) * PLANT[s]
    L_design[s] = L
    gm, pm, sm, _wpc, wgc, _wms = m_design[s] = margins(L)
    T = ct.feedback(L, 1)
    info = ct.step_info(T)
    rows.append([
        s, f"{kp:.4g} {UNITS[s][0]}", f"{ki:.4g} {UNITS[s][1]}", f"{pm:.2f}°",
        f"{20 * math.log10(gm):.1f} dB", f"{wgc / (2 * math.pi):.0f} Hz",
        f"{closed_loop_bandwidth(T):.0f} Hz", f"{1 / sm:.2f}", f"{info['Overshoot']:.1f} %",
        f"{1e3 * info['SettlingTime']:.2f} ms",
    ])  # fmt: skip
table(["scheme", "kp", "ki", "PM", "GM", "crossover", "bandwidth", "max |S|", "overshoot",
       "settling (2 %)"], rows)  # fmt: skip
plots.bode({f"{s}: L(z)": L_design[s] for s in SCHEMES}, margins=True,
           title="Speed loops as designed (ZOH plant, one-sample delay, backward PI)")  # fmt: skip

# %%
# Checks: each design meets its 60 deg target (to 0.1 deg) with more than 6 dB of gain
# margin; its -3 dB bandwidth lies above the crossover; the package's design_speed_pi
# finds the same gains (within 0.5 %: the grid here against its scalar optimiser).
for s in SCHEMES:
    gm, pm, _sm, _wpc, wgc, _wms = m_design[s]
    assert abs(pm - 60.0) < 0.1 and 20 * math.log10(gm) > 6.0, (s, pm, gm)
    assert closed_loop_bandwidth(ct.feedback(L_design[s], 1)) > wgc / (2 * math.pi)
    pkg = design.design_speed_pi(motor, drive, s)
    assert np.allclose(design_here[s][:2], [pkg.kp, pkg.ki], rtol=5e-3), (s, pkg)

# %% [markdown]
# *Study question.* Both loops cross over near 400-460 Hz although the six-step plant has
# its corner at `1/(2 pi tau_em) = 260 Hz` and the FOC plant (with its current loop) looks
# like an integrator. What limits the crossover in each case: the plant or the delay?
#
# ## 4. What the computation delay costs
#
# Two ways to forget the `z^-1`: design without it (and run the gains on the real loop), or
# design with it but *analyse* without it. Both overstate the margin. For FOC the delay
# sits inside the current loops; `design.speed_plant(..., delay_samples=0)` removes it
# there.

# %%
PLANT_FREE = {
    "six-step": P6_free,
    "foc": design.omega_tf(design.speed_plant(motor, drive, "foc", delay_samples=0)),
}
rows, lost = [], {}
for s in SCHEMES:
    kp_f, ki_f = pi_for_crossover(PLANT_FREE[s], f_sweep, 60.0)
    k = int(np.argmax(np.where((kp_f >= 0) & (ki_f >= 0), ki_f, -np.inf)))
    pm_true = margins((kp_f[k] + ki_f[k] * Ts * z / (z - 1)) * PLANT[s])[1]
    kp, ki, f_c = design_here[s]
    pm_claim = margins((kp + ki * Ts * z / (z - 1)) * PLANT_FREE[s])[1]
    lost[s] = (pm_true, pm_claim, 360.0 * m_design[s][4] / (2 * math.pi) * Ts)
    rows.append([s, f"{pm_true:.1f}°", f"{pm_claim:.1f}°", f"{pm_claim - 60:.1f}°",
                 f"{lost[s][2]:.1f}°"])  # fmt: skip
table(["scheme", "designed without delay: true PM", "real design analysed without delay",
       "overstated by", "360 f_c Ts"], rows)  # fmt: skip

# %% [markdown]
# For six-step the missing `z^-1` is exactly the phase `360 f_c Ts` at the crossover (the
# ZOH's half sample is in both models). For FOC the delay sits inside the current loop,
# whose bandwidth (2.7 kHz) is six times the speed crossover: the speed loop only sees what
# the delay does to the closed current loop, which is much less.

# %%
# Checks: forgetting the delay overstates the margin for both schemes; for six-step the
# overstatement equals the delay's phase 360 f_c Ts at the crossover within 0.5 deg.
for s in SCHEMES:
    pm_true, pm_claim, _phase = lost[s]
    assert pm_true < 60.0 - 1.0 and pm_claim > 60.0 + 1.0, (s, pm_true, pm_claim)
assert abs((lost["six-step"][1] - 60.0) - lost["six-step"][2]) < 0.5

# %% [markdown]
# ## 5. The linear design on the switching simulation
#
# A speed step 20 → 40 rad/s at 10 ms, from a steady 20 rad/s, with a 20 mN m load (the
# drive conducts continuously) and without load. The dashed line is the linear prediction
# of the sampled loop, `ct.step_response` of `T = L/(1 + L)` at the sample instants. FOC is
# also run on a motor with a sinusoidal back-EMF, the d-q model's assumption.

# %%
t_s = 0.010  # s


def ref_20_40(t):
    """Speed reference (rad/s): 20 rad/s, then 40 rad/s from t_s on."""
    return np.where(t >= t_s, 40.0, 20.0)


def linear_step(L, t, t_step, amplitude):
    """Speed change (rad/s) of the closed loop L/(1 + L) after a reference step at t_step."""
    n = int(math.ceil(np.max(t) / Ts)) + 2
    y = ct.step_response(ct.feedback(L, 1), T=np.arange(n) * Ts).outputs
    return amplitude * np.interp(t - t_step, np.arange(n) * Ts, y, left=0.0)


checks5, os_lin = {}, {}
t_lin = np.arange(0.0, 0.016, 1e-5)
for s in SCHEMES:
    kp, ki, _f = design_here[s]
    w_lin = 20.0 + linear_step(L_design[s], t_lin, t_s, 20.0)
    os_lin[s] = overshoot(t_lin, w_lin, t_s, 20, 40)
    cases = {}
    for load in (0.02, 0.0):
        curves = {}
        motors = {"paper's motor": motor}
        if s == "foc":
            motors["sinusoidal back-EMF"] = motor.replace(emf_shape="sinusoidal")
        for name, mot in motors.items():
            r = simulate_speed(s, [kp, ki], speed_ref=ref_20_40, load_torque=load,
                               duration=0.016, motor=mot, dt_out=1e-5)  # fmt: skip
            curves[f"switching, {name}"] = (r.t, r.omega)
            after = (r.t >= t_s) & (r.t < t_s + 0.003)
            checks5[(s, load, name)] = (
                overshoot(r.t, r.omega, t_s, 20, 40),
                np.max(np.abs(r.omega[after] - np.interp(r.t, t_lin, w_lin)[after])) / 20.0,
            )
        curves["linear model"] = (t_lin, w_lin)
        cases[f"{s}, T_L = {1e3 * load:.0f} mN m"] = curves
    display(plots.step_comparison(cases, ylabel="speed ω (rad/s)",
                                  title=f"{s}: linear design on the switching model"))  # fmt: skip
table(
    ["run", "overshoot", "largest deviation from the linear model (first 3 ms)"],
    [[f"{s}, {1e3 * load:.0f} mN m, {name}", f"{100 * o:.1f} %", f"{100 * e:.1f} % of the step"]
     for (s, load, name), (o, e) in checks5.items()]
    + [[f"{s}, linear model", f"{100 * os_lin[s]:.1f} %", ""] for s in SCHEMES],
)  # fmt: skip

# %% [markdown]
# * **Six-step under load** follows the linear prediction up to its first overshoot; after
#   that the commutation dips (a few rad/s at this load) ride on the response.
# * **Six-step without load** does not: at 20 rad/s the drive idles in discontinuous
#   conduction with a duty of a few percent, far below the `d Vdc = 2 ke omega` of the
#   averaged model (lecture 3, section 7). A duty increase first has to fill that gap (a
#   slow start), then the integrator overshoots, and once the current falls back to zero
#   the motor can only be braked by a *negative* duty: the speed hangs above the reference
#   until the integrator has unwound. The linear model knows nothing of this.
# * **FOC on the sinusoidal motor** is the linear model to within a fraction of a percent.
#   **FOC on the paper's trapezoidal motor** rises faster: its torque per ampere of `iq` is
#   `12/pi^2 = 1.216` times what the d-q model assumes (lecture 3), so the speed loop's gain
#   is 1.7 dB higher than designed.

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
# **Scenario** (`stage1.SpeedScenario()`): 0 → 40 rad/s at 2 ms and 40 → 80 rad/s at 14 ms
# without load; a 20 mN m load from 26 ms on; then 80 → 30 rad/s (braking) at 36 ms and
# 30 → 60 rad/s at 48 ms; 60 ms in all.
#
# **Objective**, in seconds:
#
# `J = ∫|ω_ref - ω| dt / Σ|Δω_k|  +  1 ms · Σ_k max(0, os_k - 5 %)  +  floor penalty`
#
# — the IAE of the speed over the whole scenario per unit of reference step (an
# "equivalent delay", which includes the dip after the load step), plus 1 ms per unit of
# overshoot beyond 5 % for each reference step. **Robustness floor:** a tuning on one
# model overfits that model, and the position loop of stage 2 sees every overshoot of the
# speed loop; so each candidate's *linear* loop must keep PM ≥ 45° and GM ≥ 6 dB, each 10°
# or 6 dB short costing 10 ms.

# %%
show_code(stage1.speed_objective)

# %% [markdown]
# **Optimiser** (`stage1.refine_speed_pi`, the one the `design` command runs): the gains
# move by factors, `x = ln(g/g0)`; a 7 × 7 grid from 1/4 to 4 times the linear design is
# simulated in one batched call, then Nelder-Mead (scipy, at most 80 iterations) starts
# from the best grid point. Under test the grid is 3 × 3 with 15 iterations. The
# simulation is deterministic, so the result is reproducible; the start is always
# evaluated, so the refined objective can only be lower or equal.

# %%
scenario = stage1.SpeedScenario()
models = {s: design.SpeedLoopModel(s, motor, drive) for s in SCHEMES}  # margins of any gains
opts = dict(grid_points=3, maxiter=15) if QUICK else stage1.DESIGN_REFINEMENT
ref = {s: stage1.refine_speed_pi(s, scenario=scenario, model=models[s], **opts) for s in SCHEMES}
evals = {s: stage1.evaluate_speed_pi(s, np.array([ref[s].start, ref[s].gains]), scenario)
         for s in SCHEMES}  # fmt: skip
rows = []
for s in SCHEMES:
    r, (_J, met, _res) = ref[s], evals[s]
    for k, name in enumerate(("linear design", "refined")):
        g, mg = (r.start, r.gains)[k], (r.margins_start, r.margins)[k]
        rows.append([
            s, name, f"{g[0]:.4g}", f"{g[1]:.4g}", f"{1e3 * (r.J_start, r.J)[k]:.3f} ms",
            f"{mg['phase_margin_deg']:.1f}° / {mg['gain_margin_db']:.1f} dB",
            " ".join(f"{100 * v:.0f}" for v in met["overshoot"][k]),
            " ".join(f"{1e3 * v:.1f}" for v in met["settling_time"][k]),
        ])  # fmt: skip
    print(f"{s}: {r.n_evaluations} simulations ({r.message}); gains x "
          f"{r.gains[0] / r.start[0]:.2f} (kp), x {r.gains[1] / r.start[1]:.2f} (ki); "
          f"J {100 * r.improvement:.0f} % lower")  # fmt: skip
table(["scheme", "gains", "kp", "ki", "J", "PM / GM (linear loop)", "overshoot per step (%)",
       "settling per step (ms)"], rows)  # fmt: skip

# %%
for s in SCHEMES:
    t_l, w_l = models[s].response(*ref[s].start, scenario)
    display(plots.speed_loop_runs(
        evals[s][2], ["linear design", "refined on the switching model"],
        linear={"linear model, linear design": (t_l, w_l)},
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
    J_map, _m, _r = stage1.evaluate_speed_pi(s, np.column_stack([KP.ravel(), KI.ravel()]),
                                             scenario)  # fmt: skip
    display(plots.objective_map(
        g0[0] * f_map, g0[1] * f_map, np.asarray(J_map).reshape(KP.shape),
        pm=models[s].margins(KP, KI)[0], points={"linear design": g0, "refined": ref[s].gains},
        path=ref[s].path, units=UNITS[s], title=f"{s}: objective J on the switching model",
    ))  # fmt: skip

# %% [markdown]
# Both schemes want more proportional gain than the 60° design gives. For six-step the
# optimum sits on the 45° floor: the no-load steps, where discontinuous conduction makes
# the drive overshoot and brake late, reward a stiffer loop. For FOC the optimum lies
# inside the floor; the trapezoidal motor's higher torque constant already stiffens its
# loop, and the current limit (1 A) caps what a higher gain can buy on the large steps.
#
# **The shipped gains.** The gains refined in a full run of this section are the package's
# defaults (`bldc_course/defaults.json`, read by `defaults.default_gains`): what stage 2 and
# every closed-loop simulation use when no speed gains are given. The check below compares
# them within the package's tolerance `defaults.DEFAULTS_RTOL` (the last bits of
# floating-point arithmetic differ between machines). Should the model change, the command
# `python -m bldc_course design --write` reruns this refinement and rewrites the file.

# %%
# Checks: the refined objective is no worse than the linear design's; the refined loops
# keep the floor (PM >= 45 deg within 1 deg, the floor is a penalty; GM >= 6 dB within
# 0.3 dB); FOC settles every step within 1 ms (+-5 % or 4 rad/s) with less than 15 %
# overshoot; six-step settles the steps under load within 2 ms with less than 10 %
# overshoot, the no-load 40 -> 80 rad/s step within 10 ms. In a full run the refinement
# reproduces the shipped default gains.
for s in SCHEMES:
    r = ref[s]
    assert r.J <= r.J_start, (s, r.J, r.J_start)
    assert r.margins["phase_margin_deg"] >= 44.0 and r.margins["gain_margin_db"] >= 5.7
met_f, met_6 = evals["foc"][1], evals["six-step"][1]
assert np.all(met_f["settling_time"][1] < 1e-3) and np.all(met_f["overshoot"][1] < 0.15)
assert np.all(met_6["settling_time"][1][2:] < 2e-3) and np.all(met_6["overshoot"][1][2:] < 0.10)
assert met_6["settling_time"][1][1] < 10e-3
if not QUICK:
    for s in SCHEMES:
        shipped = defaults.default_gains(s)["speed"]
        assert np.allclose(ref[s].gains, shipped, rtol=defaults.DEFAULTS_RTOL, atol=0), (s, shipped)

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
    print(f"floor {name}: J = {1e3 * r.J:.3f} ms, PM {r.margins['phase_margin_deg']:.1f}°, "
          f"gains {r.gains[0]:.4g}, {r.gains[1]:.4g}; loaded-step overshoot {100 * o:.0f} %")

# %%
# Check: without the floor the refined loop has less margin and overshoots more on the
# step outside the scenario.
assert low.margins["phase_margin_deg"] < ref["six-step"].margins["phase_margin_deg"]
assert os_floor[1] > os_floor[0]

# %% [markdown]
# *Study question.* The objective weights overshoot at 1 ms per unit. Which way would the
# six-step optimum move if the scenario contained only loaded steps? Try it with a
# `stage1.SpeedScenario(load_time=0.0005, ...)`.
#
# ## 7. A panel to dial the speed PI, for both schemes
#
# Choose the scheme with the tab, move the sliders (released, not dragged: each change
# simulates the 60 ms scenario on the switching model and redraws). The status line shows
# the linear loop's margins and bandwidth and the objective of the switching run; the
# dashed line is the linear prediction, drawn while the linear loop is stable. The menu
# loads the linear design or the refined gains.

# %%
panels = {s: widgets.speed_pi_panel(s, presets={"refined": ref[s].gains}, model=models[s])
          for s in SCHEMES}  # fmt: skip
tabs = ipywidgets.Tab(children=[panels[s].widget for s in SCHEMES])
for k, s in enumerate(SCHEMES):
    tabs.set_title(k, s)
tabs

# %%
# Checks: loaded with the linear design, each panel reports the 60 deg margin of section 3.
for s in SCHEMES:
    panels[s].set_gains(design_here[s][:2])
    assert abs(panels[s].summary["phase_margin_deg"] - 60.0) < 0.2, (s, panels[s].summary)

# %% [markdown]
# ## 8. Summary
#
# * The speed loop is designed on the sampled loop with ZOH and the one-sample delay; the
#   PI is the backward-Euler law the kernel runs. At a crossover the PI with a given phase
#   margin is `kp + ki I(z) = e^{j(-pi+PM)}/P(z)`, two real equations; the crossover with the
#   largest `ki` rejects loads best.
# * Forgetting the delay overstates the phase margin by `360 f_c Ts` (7° for six-step; less
#   for FOC, whose delay hides inside the current loop); a design that forgets it keeps
#   only about 51.5° of its 60°.
# * Linear designs for PM = 60°: six-step crosses over near 390 Hz, FOC near 460 Hz
#   (current loops by IMC, crossover 1 kHz, PM 64°).
# * On the switching model the linear design holds where the drive conducts continuously
#   (six-step under load, FOC on a sinusoidal motor) and not at light load (six-step DCM)
#   or with a trapezoidal motor under FOC (21.6 % more torque per ampere).
# * Refining on the switching model with a stated objective and a margin floor lowers the
#   objective by 40-50 %; the floor keeps the loop fit for what the scenario does not test.
#   The refined gains are the package defaults for stage 2.
#
# ## References
#
# * Vedadi et al., the paper of this course: Sec. III (the cascade and its two-stage
#   tuning; stage 1 cites [10], the NSGA-II paper, for the speed PI).
# * K. J. Åström and R. M. Murray, *Feedback Systems*, 2nd ed., Princeton 2021: ch. 10-11
#   (loop shaping, stability margins, PID design), ch. 9 (frequency response).
# * K. J. Åström and T. Hägglund, *Advanced PID Control*, ISA 2006, ch. 7 (maximum integral
#   gain under a robustness constraint).
# * L. Harnefors and H.-P. Nee, "Model-based current control of AC machines using the
#   internal model control method", IEEE Trans. Ind. Appl. 34(1), 1998.
# * R. Krishnan, *Permanent Magnet Synchronous and Brushless DC Motor Drives*, CRC 2010
#   (current and speed loops of the PMSM and BLDC drives).
# * python-control documentation: `sample_system`, `stability_margins`, `feedback`,
#   `step_response`, `step_info` (https://python-control.readthedocs.io); scipy's
#   `optimize.minimize` (Nelder-Mead).
#
# **Next: Lecture 5 — NSGA-II by hand.** With the speed loop fixed, stage 2 tunes the
# position PID by a multi-objective search; lecture 5 takes the algorithm apart.
#
# ## Exercises

# %% [raw]
# # BEGIN QUESTION
# name: l04_pi_for_pm
# points: 3

# %% [markdown]
# **Exercise 4.1 — a PI for a phase margin.** Design the six-step speed PI that crosses over
# at 300 Hz with a phase margin of 50° on the sampled loop the kernel closes (ZOH plant,
# one-sample computation delay, backward-Euler integrator). Put the gains in `my_kp`
# (s/rad, duty per rad/s) and `my_ki` (1/rad). The check builds `L(z)` from your gains on
# the true plant and reads `ct.stability_margins`: the phase margin must be within 1° of
# 50° and the crossover within 2 % of 300 Hz.

# %%
# BEGIN SOLUTION
my_kp, my_ki = (float(g) for g in pi_for_crossover(PLANT["six-step"], 300.0, 50.0))
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
assert float(my_kp) > 0 and float(my_ki) > 0, "both gains of this PI are positive"
_L = (float(my_kp) + float(my_ki) * Ts * z / (z - 1)) * PLANT["six-step"]
_gm, _pm, _sm, _wpc, _wgc, _wms = margins(_L)
assert abs(_wgc / (2 * math.pi) / 300.0 - 1) < 0.02, (
    f"the loop crosses over at {_wgc / (2 * math.pi):.1f} Hz, not 300 Hz"
)
assert abs(_pm - 50.0) < 1.0, f"the phase margin is {_pm:.2f} deg, not 50 deg"

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION

# %% [raw]
# # BEGIN QUESTION
# name: l04_pm_no_overshoot
# points: 2

# %% [markdown]
# **Exercise 4.2 — a phase-margin target for a step without overshoot.** Choose the
# phase-margin target (degrees) of the six-step speed PI (the maximum-integral-gain design
# of section 3) so that the linear loop's step response overshoots by less than 2 % while
# its -3 dB bandwidth stays above 600 Hz. Put the target in `my_pm`. The check designs the
# PI with `design.design_speed_pi(..., phase_margin_deg=my_pm)` and checks both properties
# on the linear loop.

# %%
# BEGIN SOLUTION
for my_pm in np.arange(60.0, 85.0, 1.0):
    _d = design.design_speed_pi(motor, drive, "six-step", phase_margin_deg=float(my_pm))
    _T = ct.feedback((_d.kp + _d.ki * Ts * z / (z - 1)) * PLANT["six-step"], 1)
    if ct.step_info(_T)["Overshoot"] < 1.0:  # a little room below 2 %
        break
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
assert 20.0 < float(my_pm) < 85.0, "a phase margin in degrees, 20 to 85"
_d = design.design_speed_pi(motor, drive, "six-step", phase_margin_deg=float(my_pm))
_T = ct.feedback((_d.kp + _d.ki * Ts * z / (z - 1)) * PLANT["six-step"], 1)
_os = ct.step_info(_T)["Overshoot"]
assert _os < 2.0, f"with PM {float(my_pm):g} deg the linear step overshoots by {_os:.1f} %"
assert closed_loop_bandwidth(_T) > 600.0, (
    f"with PM {float(my_pm):g} deg the bandwidth is {closed_loop_bandwidth(_T):.0f} Hz"
)

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION
