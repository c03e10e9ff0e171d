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
# # Lecture 2 — Linearisation with python-control
#
# **Aim.** A controller is designed on a linear model; this lecture builds the two
# linear models the course designs on — the duty-averaged six-step drive (a DC motor in
# disguise) and the rotor-frame (d-q) model of FOC — with python-control, the way a
# control engineer would: one nonlinear right-hand side `f(t, x, u, params)` as a
# `control.nlsys`, an operating point from `control.find_eqpt`, a Jacobian linearisation,
# transfer functions, poles, zeros and Bode diagrams. Then it puts the linear model next
# to the switching simulation of lecture 1 and finds where the two part company, and why.
#
# ## Learning goals
# After this lecture you can
#
# 1. reduce the six-step drive to a DC-equivalent motor (line-to-line `2R`, `2Ls`,
#    `2 ke`) and the FOC drive to the d-q model, and write each as one `control.nlsys`;
# 2. find a steady operating point with `find_eqpt`, including the *relative*
#    equilibrium of a turning rotor (its angle never stands still);
# 3. linearise about it and read the transfer functions, poles, zeros and Bode diagrams
#    in terms of the motor's time constants `tau_e = 164 us`, `tau_em = 0.61 ms`
#    (six-step) and `0.81 ms` (FOC);
# 4. validate a linear model against the switching simulation with a stated tolerance,
#    at small and large amplitude;
# 5. name the mechanisms that break the linear model here: commutation, discontinuous
#    conduction at light load, the duty and voltage limits, and a back-EMF that is not
#    sinusoidal.

# %%
import math

import control as ct
import numpy as np

from bldc_course import QUICK, DrivePars, MotorPars, plots
from bldc_course import linear as lin
from bldc_course.display import show_code, table
from bldc_course.simulate import run_open_loop

motor = MotorPars()  # the paper's motor (lecture 1), trapezoidal back-EMF
drive = DrivePars()  # 12 V, 20 kHz
tc = lin.time_constants(motor, drive)
TL = 0.02  # N m: the load of the validation runs (a fifth of the locked-rotor torque)


# %% [markdown]
# ## 1. Six-step as the controller sees it: a DC motor
#
# Under six-step two phases conduct in series, say `a` high and `b` low, with
# `i_a = -i_b = i` and `c` open. Subtracting the two phase equations of lecture 1
# removes the star point:
#
# `v_aN - v_bN = 2 R i + 2 Ls di/dt + (e_a - e_b)`.
#
# Inside a Hall sector both conducting phases sit on the flat tops of their trapezoids,
# `f_a = +1`, `f_b = -1`, so `e_a - e_b = 2 ke omega`. Averaged over a PWM period
# (H-PWM/L-ON: high side chopped with duty `d`, low side on) the line voltage is
# `d Vdc`, and a negative duty swaps the commutation table, so the law stays linear in
# the signed duty. With `Te = ke (f_a i_a + f_b i_b) = 2 ke i`:
#
# `2 Ls di/dt = d Vdc - 2 R i - 2 ke omega`,
# `J domega/dt = 2 ke i - B omega - T_L`, `dtheta/dt = omega`.
#
# This is a DC motor with resistance `2R`, inductance `2Ls` and constant `2 ke`
# (the line-to-line figures). The right-hand side, written once in the package:

# %%
show_code(lin.six_step_rhs)
sys6 = lin.six_step_nlsys(motor, drive)
print(sys6)

# %% [markdown]
# The model leaves out, on purpose, everything that is not averaged away: the PWM
# ripple, the commutation intervals (when one phase hands its current to the next), the
# floating phase, and discontinuous conduction. Section 7 measures what that costs.
#
# ## 2. FOC: the rotor-frame (d-q) model
#
# With the amplitude-invariant Clarke and Park transforms on the angle of the magnet's
# d axis, a sinusoidal machine's three phase equations become two, in which the
# back-EMF is a constant `ke omega` on the q axis and the speed couples the axes through
# `p omega Ls`. Mind the angle: the package's back-EMF of phase a goes as
# `sin(theta_e)`, so the flux linkage of phase a is `-(ke/p) cos(theta_e)` and the
# magnet's d axis lies at `theta_e + pi`; Park on `theta_e` itself would put the
# back-EMF on the *negative* q axis (`control.park` uses `theta_e + pi`):
#
# `Ls did/dt = vd - R id + p omega Ls iq`,
# `Ls diq/dt = vq - R iq - p omega Ls id - ke omega`,
# `J domega/dt = (3/2) ke iq - B omega - T_L`.
#
# The energy balance fixes the torque factor 3/2 (see `bldc_course.linear`): the q axis is
# a DC motor with resistance `R`, constant `ke` and torque constant `(3/2) ke`. The product
# `omega * iq` in the d equation makes this model truly nonlinear: its linearisation
# depends on the speed.

# %%
show_code(lin.foc_rhs)
sysf = lin.foc_nlsys(motor, drive)
print(sysf)

# %% [markdown]
# *Study question.* The d-q model assumes a sinusoidal back-EMF, but the paper's motor
# is trapezoidal. Which of the three equations would you expect to be wrong for it, and
# how would the error show up in a speed measurement? (Section 6 answers it.)
#
# ## 3. Operating points with `find_eqpt`
#
# A turning rotor is never at an equilibrium: `dtheta/dt = omega` is not zero. Nothing
# else depends on `theta` (both averaged models are rotation invariant), so the
# operating point is a *relative* equilibrium: all states but `theta` constant.
# `operating_point` hands this to `control.find_eqpt` by leaving `dtheta/dt` out of the
# equations (`deriv_indices`) and pinning `theta`. It takes either the inputs (solve for
# the speed) or the speed (solve for the inputs).

# %%
op_full = lin.operating_point(sys6, u={"d": 1.0})  # full duty, no load
w_formula = drive.Vdc / (2 * motor.ke + motor.R * motor.B / motor.ke)
op_load = lin.operating_point(sys6, u={"d": 0.5}, T_L=TL)  # half duty, 20 mN m
op_80 = lin.operating_point(sys6, 80.0, T_L=TL)  # which duty gives 80 rad/s at 20 mN m?
opf = lin.operating_point(sysf, 50.0, T_L=TL)  # FOC at 50 rad/s, 20 mN m, id = 0
table(
    ["point", "given", "solved by find_eqpt"],
    [
        ["six-step, no load", "d = 1", f"ω = {op_full.x('omega'):.2f} rad/s, "
         f"i = {1e3 * op_full.x('i'):.3f} mA"],
        ["six-step, 20 mN m", "d = 0.5", f"ω = {op_load.x('omega'):.2f} rad/s, "
         f"i = {op_load.x('i'):.4f} A"],
        ["six-step, 20 mN m", "ω = 80 rad/s", f"d = {op_80.u('d'):.4f}"],
        ["FOC, 20 mN m", "ω = 50 rad/s, i_d = 0", f"v_d = {opf.u('vd'):.4f} V, "
         f"v_q = {opf.u('vq'):.4f} V, i_q = {opf.x('iq'):.4f} A"],
    ],
)  # fmt: skip
print(f"no-load speed formula Vdc/(2 ke + R B/ke) = {w_formula:.2f} rad/s")

# %%
# Checks: find_eqpt reproduces the no-load speed 127.6 rad/s of lecture 1; the FOC point
# satisfies the steady d-q equations: vd = -p w Ls iq, vq = R iq + ke w, 1.5 ke iq = B w + T_L.
assert math.isclose(op_full.x("omega"), 127.6, rel_tol=1e-3)
assert math.isclose(op_full.x("omega"), w_formula, rel_tol=1e-9)
w, iq = opf.x("omega"), opf.x("iq")
assert math.isclose(opf.u("vd"), -motor.p * w * motor.Ls * iq, rel_tol=1e-9)
assert math.isclose(opf.u("vq"), motor.R * iq + motor.ke * w, rel_tol=1e-9)
assert math.isclose(1.5 * motor.ke * iq, motor.B * w + TL, rel_tol=1e-9)

# %% [markdown]
# ## 4. Linearisation, transfer functions, poles and zeros
#
# `linearise` is `nlsys.linearize` about the operating point, signal names kept. For the
# six-step model the Jacobian is the same everywhere (the averaged model is linear in
# its states and in `d`); only the deviations are measured from the operating point.

# %%
lin6 = lin.linearise(sys6, op_load)
np.set_printoptions(precision=4, suppress=False, linewidth=100)
print("states", lin6.state_labels, "inputs", lin6.input_labels)
print("A =\n", lin6.A, "\nB =\n", lin6.B)
tfs6 = lin.plant_tfs(motor, drive, "six-step")
for name in ("d->omega", "d->i", "T_L->omega", "omega->theta"):
    G = tfs6[name]
    print(f"\n{name}: poles {np.round(ct.poles(G), 1)} 1/s, zeros {np.round(ct.zeros(G), 3)} 1/s")
    print(G)

# %% [markdown]
# Read the transfer functions through the DC-motor picture. Dividing the characteristic
# polynomial `2Ls J s^2 + (2R J + 2Ls B) s + 2R B + (2ke)^2` by `(2ke)^2` gives, with
# `tau_e = Ls/R`, `tau_em = J 2R/(2ke)^2` and `b = B/J`,
#
# `tau_e tau_em s^2 + tau_em (1 + tau_e b) s + (1 + tau_em b)`.
#
# Since `tau_em < 4 tau_e` the two poles are a (barely) complex pair, not the "two real
# time constants" of the textbook approximation. The DC gain of `d -> omega` is the
# no-load speed at full duty: the model is linear in `d`. The zero of `d -> i` at
# `-B/J` says that at steady state only friction needs current; the zero of
# `T_L -> omega` at `-R/Ls` is the inductance delaying the current's answer to a load.

# %%
p6 = ct.poles(tfs6["d->omega"])
zeta = -p6[0].real / abs(p6[0])
table(
    ["quantity", "formula", "value"],
    [
        ["τ_e", "Ls/R", f"{1e6 * tc.tau_e:.1f} µs"],
        ["τ_em six-step", "J 2R/(2ke)²", f"{1e3 * tc.tau_em:.3f} ms"],
        ["τ_em FOC", "J R/(1.5 ke²)", f"{1e3 * tc.tau_em_foc:.3f} ms"],
        ["τ_m", "J/B", f"{tc.tau_m:.3f} s"],
        ["poles d→ω", "roots of the polynomial above", f"{p6[0]:.1f}, {p6[1]:.1f} 1/s"],
        ["damping of the pair", "", f"{zeta:.3f}"],
        ["-1/τ_e, -1/τ_em", "textbook 'two time constants'",
         f"{-1 / tc.tau_e:.0f}, {-1 / tc.tau_em:.0f} 1/s"],
        ["DC gain d→ω", "", f"{tfs6['d->omega'].dcgain():.2f} rad/s"],
    ],
)  # fmt: skip

# %%
# Checks: the reference time constants; the poles are the roots of the polynomial built
# from them; the DC gain d -> omega is the no-load speed; omega -> theta is 1/s;
# the zeros sit at -B/J (d -> i) and -R/Ls (T_L -> omega).
assert math.isclose(tc.tau_e, 164e-6, rel_tol=2e-3)
assert math.isclose(tc.tau_em, 0.61e-3, rel_tol=0.01)
assert math.isclose(tc.tau_em_foc, 0.81e-3, rel_tol=0.01)
assert np.allclose(np.sort_complex(p6), np.sort_complex(tc.poles("six-step")), rtol=1e-9)
assert math.isclose(float(tfs6["d->omega"].dcgain()), op_full.x("omega"), rel_tol=1e-9)
G_th = tfs6["omega->theta"]
assert np.allclose(G_th.num[0][0], [1.0]) and np.allclose(G_th.den[0][0], [1.0, 0.0])
assert np.allclose(ct.zeros(tfs6["d->i"]), [-motor.B / motor.J], rtol=1e-6)
assert np.allclose(ct.zeros(tfs6["T_L->omega"]), [-motor.R / motor.Ls], rtol=1e-6)

# %% [markdown]
# **FOC.** The d-q model's Jacobian depends on the speed through `p omega Ls`. At
# standstill the d axis decouples (pole `-R/Ls`) and the q axis is the DC motor with
# `tau_em = 0.81 ms` (two real poles: here `tau_em > 4 tau_e`); at speed the axes couple
# and the three poles move: above about 110 rad/s the two fast ones merge into a
# complex pair (140 rad/s is close to the top speed the SVPWM voltage allows).

# %%
foc_poles = {}
foc_tfs = {}
for w0 in (0.0, 50.0, 100.0, 140.0):
    lf = lin.linearise(sysf, lin.operating_point(sysf, w0))
    p = ct.poles(lf)
    foc_poles[f"ω0 = {w0:.0f} rad/s"] = p[np.abs(p) > 1e-6]  # drop theta's integrator
    foc_tfs[w0] = lin.plant_tfs(motor, drive, "foc", omega0=w0)
for label, p in foc_poles.items():
    print(f"{label}: poles {np.round(np.sort_complex(p), 1)} 1/s")
print("vq -> omega at standstill:", foc_tfs[0.0]["vq->omega"])
plots.poles(foc_poles, title="FOC d-q model: poles of the linearisation against speed")

# %%
# Checks: at standstill the FOC poles are -R/Ls (d axis) and the roots built from the
# FOC time constants (q axis); at speed they move, by more than 10 %.
p0 = np.sort(foc_poles["ω0 = 0 rad/s"].real)
expect = np.sort(np.concatenate([[-motor.R / motor.Ls], tc.poles("foc").real]))
assert np.allclose(p0, expect, rtol=1e-6)
p100 = np.sort(foc_poles["ω0 = 100 rad/s"].real)
assert np.max(np.abs(p100 - p0) / np.abs(p0)) > 0.1

# %% [markdown]
# ## 5. Bode diagrams
#
# The duty-to-speed response is flat up to about `1/(2 pi tau_em)` and then falls at
# 40 dB per decade; the current responds up to the electrical corner. (The speed loop of
# lecture 3 will cross over near 400 Hz, right where the phase of `d -> omega` drops.)

# %%
plots.bode(
    {
        "d → ω (rad/s per unit duty)": tfs6["d->omega"],
        "d → i (A per unit duty)": tfs6["d->i"],
        "T_L → ω (rad/s per N m)": tfs6["T_L->omega"],
    },
    marks={
        "1/(2π τ_em)": 1 / (2 * math.pi * tc.tau_em),
        "1/(2π τ_e)": 1 / (2 * math.pi * tc.tau_e),
    },
    title="Six-step, duty-averaged: plant transfer functions",
)

# %%
plots.bode(
    {
        "v_q → i_q, ω0 = 0 (A/V)": foc_tfs[0.0]["vq->iq"],
        "v_q → i_q, ω0 = 100 rad/s (A/V)": foc_tfs[100.0]["vq->iq"],
        "v_q → ω, ω0 = 0 (rad/s per V)": foc_tfs[0.0]["vq->omega"],
        "v_q → ω, ω0 = 100 rad/s (rad/s per V)": foc_tfs[100.0]["vq->omega"],
    },
    marks={"1/(2π τ_e)": 1 / (2 * math.pi * tc.tau_e)},
    title="FOC d-q model: the q axis at standstill and at 100 rad/s",
)

# %% [markdown]
# *Study question.* `d -> omega` of six-step has a DC gain of 127.6 rad/s per unit duty,
# `vq -> omega` of FOC 21.3 rad/s per volt. Convert both to rad/s per volt of "what the
# winding sees" and explain the factor of two between them.
#
# ## 6. Validation against the switching simulation
#
# **Six-step.** `run_open_loop` holds the duty constant, so a duty step is made from two
# runs that start in the same state — the operating point's speed, no current yet — one
# with the operating duty `d0`, one with `d0 + Δd`. Both models are exactly linear in
# the input, so by superposition the *difference* of the two runs is the step response
# of the plant; the linear model predicts it as `Δd * (d -> omega)`. The runs start just
# after a Hall commutation, so the first sector is free of commutations: `(pi/3) / p /
# omega` = 3.9 ms at the operating 38 rad/s, less for the stepped run, which
# accelerates and leaves it first (the comparison's window, printed below).

# %%
d0 = op_load.u("d")
theta0 = (math.pi / 6 + 1e-3) / motor.p  # just after a commutation (mechanical rad)
cases, errs = {}, {}
for dd in (0.05, 0.5):  # small and large: 5 % and 50 % of full duty
    run = run_open_loop(duty=[d0, d0 + dd], duration=0.02, load_torque=TL,
                        omega0=op_load.x("omega"), theta0=theta0, dt_out=1e-5)  # fmt: skip
    dw = run.omega[1] - run.omega[0]  # rad/s
    y = dd * np.asarray(ct.step_response(tfs6["d->omega"], T=run.t).outputs).ravel()
    first = run.t < min(run.t[np.nonzero(np.diff(s))[0][0] + 1] for s in run.sector)
    late = run.t >= 0.01
    errs[dd] = (
        np.max(np.abs(dw[first] - y[first])) / abs(y[-1]),  # first sector, of the final
        dw[late].mean() / y[-1] - 1.0,  # mean over the last 10 ms against the DC gain
        run.t[first][-1],
        dw[late].mean() - y[-1],  # the same in rad/s
    )
    cases[f"duty step {d0:.1f} → {d0 + dd:.2f}, 20 mN m"] = {
        "switching model": (run.t, dw),
        "linear model": (run.t, y),
    }
    print(
        f"Δd = {dd}: first sector ({1e3 * errs[dd][2]:.2f} ms) largest error "
        f"{100 * errs[dd][0]:.1f} % of the final change; mean of the last 10 ms "
        f"{100 * errs[dd][1]:+.1f} % ({errs[dd][3]:+.2f} rad/s) against the DC gain"
    )
plots.step_comparison(cases, title="Six-step: linear model over the switching simulation")

# %% [markdown]
# Until the first commutation the averaged model follows the switching one closely, at
# 5 % and at 50 % of full duty: nothing nonlinear happens in between (the motor current
# stays continuous under this load). After it, every commutation takes a bite out of the
# torque (lecture 1), the speed dips, and the mean falls a little short of the DC gain:
# by more rad/s the faster the motor turns, since commutations come more often, though
# by less *in per cent* for the large step, whose change grows faster still.

# %%
# Checks (tolerances stated): within the first Hall sector the linear step response is
# within 5 % of the final speed change of the switching model, small and large step;
# the mean over the last 10 ms is within 5 % of the DC-gain prediction, and below it.
# the shortfall in rad/s is larger for the large step (the faster motor).
for dd, (e_first, e_mean, _t, _dw) in errs.items():
    assert e_first < 0.05, (dd, e_first)
    assert -0.05 < e_mean < 0.0, (dd, e_mean)
assert errs[0.5][3] < errs[0.05][3] < 0.0

# %% [markdown]
# **FOC.** The same two-run experiment with a q-voltage step, first on a motor with a
# *sinusoidal* back-EMF, the d-q model's assumption. The rotor starts at the operating
# speed; the voltage vector is rotated with the rotor (the open-loop FOC of the kernel).

# %%
sine = motor.replace(emf_shape="sinusoidal")
vd0, vq0 = opf.u("vd"), opf.u("vq")
G_vq = lin.siso_tf(lin.linearise(sysf, opf), "vq", "omega")
cases_f, errs_f = {}, {}
STEPS_V = (0.2, 2.8)  # 5 % and 70 % of the operating vq (V): the large one ends inside
# the SVPWM range |v| <= Vdc/sqrt(3) (a larger one would test the modulator's limit)
assert math.hypot(vd0, vq0 + max(STEPS_V)) < drive.Vdc / math.sqrt(3)
for dv in STEPS_V:
    run = run_open_loop("foc", v_dq=[(vd0, vq0), (vd0, vq0 + dv)], duration=0.02,
                        load_torque=TL, omega0=50.0, dt_out=1e-5, motor=sine)  # fmt: skip
    dw = run.omega[1] - run.omega[0]
    y = dv * np.asarray(ct.step_response(G_vq, T=run.t).outputs).ravel()
    errs_f[dv] = np.max(np.abs(dw - y)) / abs(y[-1])
    cases_f[f"v_q step +{dv} V, sinusoidal motor"] = {
        "switching model": (run.t, dw),
        "linear model (ω0 = 50 rad/s)": (run.t, y),
    }
    print(f"Δv_q = {dv} V: largest error {100 * errs_f[dv]:.2f} % of the final change")
plots.step_comparison(cases_f, title="FOC on a sinusoidal motor: d-q model over the simulation")

# %% [markdown]
# The d-q model holds to a fraction of a percent, even for the large step, which moves
# the speed from 50 to about 110 rad/s: the cross-coupling changes with speed, but it
# barely matters for `vq -> omega`.
#
# Now the paper's motor, whose back-EMF is *trapezoidal*. Its fundamental is larger than
# `ke`: for a trapezoid flat over 120° with linear ramps the first Fourier coefficient
# is `12/pi^2 = 1.216`. Under sinusoidal currents the motor therefore behaves like a
# sinusoidal one with `ke_eff = 1.216 ke`, plus harmonics (the 5th and 7th of the
# back-EMF drive harmonic currents that brake the rotor and ripple the torque at 6 times
# the electrical frequency).

# %%
k_fund = 12 / math.pi**2
eff = sine.replace(ke=k_fund * motor.ke)
trap = run_open_loop("foc", v_dq=(vd0, vq0), duration=0.05, load_torque=TL, omega0=50.0)
w_trap = trap.stats["speed_mean"]
w_eff = lin.operating_point(lin.foc_nlsys(eff, drive), u={"vd": vd0, "vq": vq0}, T_L=TL)
w_eff = w_eff.x("omega")
print(
    f"v = ({vd0:.3f}, {vq0:.3f}) V, 20 mN m: d-q model with ke 50.00 rad/s, with "
    f"ke_eff = 12/π² ke {w_eff:.2f} rad/s, switching (trapezoidal motor) {w_trap:.2f} rad/s"
)

# %%
# Checks: on the trapezoidal motor the d-q model with ke misses the speed by more than 5 %;
# with the fundamental ke_eff = 12/pi^2 ke it is within 1 %; on the sinusoidal motor the
# d-q step responses are within 2 %, small and large.
assert abs(w_trap / 50.0 - 1) > 0.05
assert abs(w_trap / w_eff - 1) < 0.01
assert max(errs_f.values()) < 0.02

# %% [markdown]
# ## 7. Where the linear model stops holding
#
# The six-step model is linear by construction; its failures come from what averaging
# removed. The clearest is the static characteristic: the steady speed against duty.
# The linear model gives straight lines, `omega = 127.6 d - (2R/(2ke)^2) T_L`. Under load
# the switching simulation sits on them (a little below, the commutation dips). At no
# load it does not: at light duty the current needed is only what friction takes, the
# high phase conducts discontinuously (lecture 1, section 8), its terminal floats at the
# back-EMF instead of following the switch, and the winding sees far more than
# `d Vdc`. The slow creep towards that speed (friction alone decelerates, `J/B = 0.87 s`)
# sets the duration of these runs.

# %%
duty = np.round(np.linspace(0.05, 1.0, 20), 4)
T_static = 0.3 if QUICK else 1.0  # s
static_sw, static_lin = {}, {}
for load in (0.0, 0.01):
    w_lin = np.array([lin.operating_point(sys6, u={"d": d}, T_L=load).x("omega") for d in duty])
    run = run_open_loop(duty=duty, duration=T_static, load_torque=load, dt_out=1e-3,
                        omega0=0.0, stats_from=0.5)  # fmt: skip
    static_lin[f"linear model, T_L = {1e3 * load:.0f} mN m"] = w_lin
    static_sw[f"switching model, T_L = {1e3 * load:.0f} mN m"] = run.stats["speed_mean"]
plots.static_characteristic(duty, static_sw, static_lin,
                            title="Six-step: steady speed against duty")  # fmt: skip

# %%
w_sw0, w_sw1 = static_sw.values()
w_li0, w_li1 = static_lin.values()
light = duty <= 0.2
print("no load, duty <= 0.2: switching / linear speed =", np.round(w_sw0[light] / w_li0[light], 1))
on = duty >= 0.2
dev = np.max(np.abs(w_sw1[on] - w_li1[on]) / w_li1[on])
print(f"10 mN m, duty >= 0.2: largest deviation {100 * dev:.1f} %")

# %%
# Checks: at no load and light duty the switching drive runs more than 3 times faster
# than the averaged model predicts (discontinuous conduction); under 10 mN m it stays
# within 3 % of the linear prediction wherever the motor turns forward at >= 0.2 duty.
assert np.all(w_sw0[light] > 3 * w_li0[light])
assert dev < 0.03

# %% [markdown]
# What else breaks the linear model, in the order a controller meets it:
#
# * **Limits.** The duty is confined to `[-1, 1]` and the FOC voltage vector to the
#   SVPWM range `|v| <= Vdc/sqrt(3) = 6.9 V`; the linear model extrapolates happily past
#   both (it predicts 191 rad/s for `d = 1.5`). In closed loop the controller clamps its
#   output (and its integrator): large steps saturate, and then the response is set by
#   the limit, not by the transfer function. A current limit acts in the same way.
# * **Commutation.** Every 60 electrical degrees the torque dips (section 6). The
#   averaged model knows no angle; the dips are a disturbance at `6 p omega`.
# * **Discontinuous conduction.** At light load the effective gain from duty to speed
#   is many times the model's: a speed loop tuned on the linear model is then far more
#   aggressive than designed (lecture 3).
# * **Non-sinusoidal back-EMF under FOC.** The paper's trapezoidal motor has 1.216
#   times the torque and back-EMF constant the d-q model assumes, plus a torque ripple
#   at 6 times the electrical frequency.
# * **Speed dependence (FOC).** The linearisation changes with `omega0` through the
#   cross-coupling; a current loop that decouples the axes removes most of it.
#
# *Study question.* Which of these would a *current* loop (as in FOC) hide from the speed
# loop, and which would it not?
#
# ## 8. Summary
#
# * Six-step averaged is a DC motor with `2R`, `2Ls`, `2ke`; FOC is the d-q model whose
#   q axis is a DC motor with `R`, `Ls`, `ke` and torque constant `1.5 ke`.
# * `find_eqpt` finds relative equilibria once `theta` is taken out of the equations;
#   at full duty and no load it returns 127.6 rad/s.
# * The poles are fixed by `tau_e = 164 us` and `tau_em = 0.61 ms` (six-step, a barely
#   complex pair) or `0.81 ms` (FOC, real, and moving with speed).
# * The linear models hold within a few percent wherever the drive conducts
#   continuously and is not limited; they fail at light load (DCM), at the limits, and,
#   for FOC on the trapezoidal motor, by the factor `12/pi^2` of the back-EMF fundamental.
#
# ## Exercise: a duty for a speed
#
# The motor must run at 60 rad/s against a load of 10 mN m under six-step, open loop.
#
# 1. Use `lin.operating_point` on the six-step model to find the duty that does it, and
#    put it in `my_duty`.
# 2. Predict whether the switching drive will run a little faster or a little slower
#    than 60 rad/s at that duty, and why (section 6).
#
# The check below runs the switching simulation at your duty and passes when its mean
# speed is within 3 % of 60 rad/s.

# %%
# modify here: the duty (-) that runs the motor at 60 rad/s against 10 mN m
my_duty = None

# %%
if my_duty is None:
    print(
        "Exercise not attempted yet: set my_duty above. Hint: operating_point accepts "
        "the speed as its second argument and solves for the input."
    )
else:
    ex = run_open_loop(duty=float(my_duty), duration=0.05, load_torque=0.01, omega0=60.0)
    w_ex = ex.stats["speed_mean"]
    print(f"duty {my_duty:.4f}: mean speed {w_ex:.2f} rad/s")
    assert abs(w_ex - 60.0) <= 0.03 * 60.0, "more than 3 % away from 60 rad/s"
    print("Check passed.")
