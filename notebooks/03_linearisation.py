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
# # Lecture 3 — Linearisation with python-control
#
# **Aim.** A controller is designed on a linear model. This lecture builds the two linear
# models the course designs on — the duty-averaged six-step drive (a DC motor in disguise)
# and the rotor-frame (d-q) model of FOC — with python-control, written in the cells the
# way a control engineer writes them: one nonlinear right-hand side wrapped in
# `ct.nlsys`, an operating point from `ct.find_eqpt`, a Jacobian linearisation with
# `linearize`, transfer functions, poles, zeros and Bode diagrams. Then the linear model
# is put next to the switching simulation of lectures 1 and 2 to find where the two part
# company, and why.
#
# ## Learning goals
# After this lecture you can
#
# 1. reduce the six-step drive to a DC-equivalent motor (line-to-line `2R`, `2Ls`,
#    `2 ke`) and the FOC drive to the d-q model, and write each as one `ct.nlsys`;
# 2. find a steady operating point with `ct.find_eqpt`, including the *relative*
#    equilibrium of a turning rotor (its angle never stands still);
# 3. linearise about it and read the transfer functions, poles, zeros and DC gains in
#    terms of the motor's time constants;
# 4. validate a linear model against the switching simulation with a stated tolerance,
#    at small and large amplitude;
# 5. name the mechanisms that break the linear model: commutation, discontinuous
#    conduction at light load, the duty and voltage limits, a non-sinusoidal back-EMF.
#
# **Time:** about 45 minutes.

# %%
import math

import control as ct
import numpy as np

from bldc_course import QUICK, DrivePars, MotorPars, plots, widgets
from bldc_course import linear as lin
from bldc_course.display import show_code, table
from bldc_course.simulate import run_open_loop

motor = MotorPars()  # the paper's motor (lecture 1), trapezoidal back-EMF
drive = DrivePars()  # 12 V, 20 kHz
TL = 0.02  # N m: the load of the validation runs (a fifth of the locked-rotor torque)
np.set_printoptions(precision=4, suppress=False, linewidth=100)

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
# (H-PWM/L-ON, lecture 2: high side chopped with duty `d`, low side on) the line voltage
# is `d Vdc`, and a negative duty swaps the commutation table, so the law stays linear in
# the signed duty. With `Te = ke (f_a i_a + f_b i_b) = 2 ke i`:
#
# `2 Ls di/dt = d Vdc - 2 R i - 2 ke omega`,
# `J domega/dt = 2 ke i - B omega - T_L`, `dtheta/dt = omega`.
#
# A DC motor with resistance `2R`, inductance `2Ls` and constant `2 ke` (the line-to-line
# figures). The package writes the right-hand side once, in python-control's signature
# `f(t, x, u, params)` (the speed-PI design of lecture 4 uses it too):

# %%
show_code(lin.six_step_rhs)

# %% [markdown]
# Wrapping it as a python-control system names the signals; `params` carries the motor
# and drive parameters (SI units), so one system serves any motor:

# %%
sys6 = ct.nlsys(
    lin.six_step_rhs,  # dx/dt = f(t, x, u, params)
    lin.six_step_output,  # y = [i, omega, theta, Te = 2 ke i]
    states=["i", "omega", "theta"],  # A, rad/s, rad (mechanical)
    inputs=["d", "T_L"],  # signed duty (-), load torque (N m)
    outputs=["i", "omega", "theta", "Te"],
    name="six_step",
    params=lin.plant_params(motor, drive),  # R, Ls, ke, J, B, p, Vdc
)
print(sys6)

# %% [markdown]
# The model leaves out, on purpose, everything that is not averaged away: the PWM ripple,
# the commutation intervals (when one phase hands its current to the next), the floating
# phase, discontinuous conduction. Section 6 measures what that costs.
#
# ## 2. FOC: the rotor-frame (d-q) model
#
# With the amplitude-invariant Clarke and Park transforms on the angle of the magnet's d
# axis, a sinusoidal machine's three phase equations become two, in which the back-EMF is
# a constant `ke omega` on the q axis and the speed couples the axes through `p omega Ls`.
# (The package's back-EMF of phase a goes as `sin(theta_e)`, which puts the magnet's d
# axis at `theta_e + pi`; `bldc_course.control.park` uses that angle.)
#
# `Ls did/dt = vd - R id + p omega Ls iq`,
# `Ls diq/dt = vq - R iq - p omega Ls id - ke omega`,
# `J domega/dt = (3/2) ke iq - B omega - T_L`.
#
# The energy balance fixes the torque factor 3/2 (the derivation is in the docstring of
# `bldc_course.linear`): the q axis is a DC motor with resistance `R`, back-EMF constant
# `ke` and torque constant `(3/2) ke`. The products `omega iq` and `omega id` make this
# model truly nonlinear: its linearisation depends on the speed.

# %%
show_code(lin.foc_rhs)
sysf = ct.nlsys(
    lin.foc_rhs,
    lin.foc_output,  # y = [id, iq, omega, theta, Te = 1.5 ke iq]
    states=["id", "iq", "omega", "theta"],  # A, A, rad/s, rad
    inputs=["vd", "vq", "T_L"],  # V, V, N m
    outputs=["id", "iq", "omega", "theta", "Te"],
    name="foc",
    params=lin.plant_params(motor, drive),
)

# %% [markdown]
# *Study question.* The d-q model assumes a sinusoidal back-EMF, but the paper's motor is
# trapezoidal. Which of the three equations would you expect to be wrong for it, and how
# would the error show up in a speed measurement? (Section 6 answers it.)
#
# ## 3. Operating points with `find_eqpt`
#
# A turning rotor is never at an equilibrium: `dtheta/dt = omega` is not zero. Nothing
# else depends on `theta` (both averaged models are rotation invariant), so the operating
# point is a *relative* equilibrium: all states but `theta` constant. `find_eqpt` is told
# so with lists of indices: `deriv_indices`, the derivatives that must vanish (all but
# `dtheta/dt`); `input_indices`, the inputs held at their given value; `output_indices`,
# the outputs held at theirs — always `theta` (pinned at 0, any angle would do), and the
# speed when it is given. The rest is solved for, and the count must balance: one unknown
# per equation.
#
# * Duty and load given: unknowns `i`, `omega`, `theta`; equations `di/dt = 0`,
#   `domega/dt = 0`, `theta = 0`.
# * Speed and load given: the output `omega` is held too, and the duty is the fourth
#   unknown.

# %%
def six_step_point(d=None, omega=None, T_L=0.0):
    """Operating point of sys6 for a duty (-) or a speed (rad/s), under a load (N m)."""
    if omega is None:  # the duty is given: solve for the states; hold the output theta
        op = ct.find_eqpt(sys6, [0.0, 0.0, 0.0], [d, T_L], [0.0, 0.0, 0.0, 0.0],
                          input_indices=[0, 1], output_indices=[2], deriv_indices=[0, 1],
                          return_result=True)  # fmt: skip
    else:  # the speed is given: hold the outputs omega and theta, solve for the duty too
        op = ct.find_eqpt(sys6, [0.0, omega, 0.0], [0.0, T_L], [0.0, omega, 0.0, 0.0],
                          input_indices=[1], output_indices=[1, 2], deriv_indices=[0, 1],
                          return_result=True)  # fmt: skip
    assert op.result.success, op.result.message
    return op


op_full = six_step_point(d=1.0)  # full duty, no load
op_load = six_step_point(d=0.5, T_L=TL)  # half duty, 20 mN m
op_80 = six_step_point(omega=80.0, T_L=TL)  # which duty gives 80 rad/s at 20 mN m?
w_formula = drive.Vdc / (2 * motor.ke + motor.R * motor.B / motor.ke)

# FOC at 50 rad/s under 20 mN m with id = 0: hold T_L and the outputs id, omega, theta
opf = ct.find_eqpt(sysf, [0.0, 0.0, 50.0, 0.0], [0.0, 0.0, TL], [0.0, 0.0, 50.0, 0.0, 0.0],
                   input_indices=[2], output_indices=[0, 2, 3], deriv_indices=[0, 1, 2],
                   return_result=True)  # fmt: skip
assert opf.result.success
table(
    ["point", "given", "solved by find_eqpt"],
    [
        ["six-step, no load", "d = 1", f"ω = {op_full.states[1]:.2f} rad/s, "
         f"i = {1e3 * op_full.states[0]:.3f} mA"],
        ["six-step, 20 mN m", "d = 0.5", f"ω = {op_load.states[1]:.2f} rad/s, "
         f"i = {op_load.states[0]:.4f} A"],
        ["six-step, 20 mN m", "ω = 80 rad/s", f"d = {op_80.inputs[0]:.4f}"],
        ["FOC, 20 mN m", "ω = 50 rad/s, i_d = 0", f"v_d = {opf.inputs[0]:.4f} V, "
         f"v_q = {opf.inputs[1]:.4f} V, i_q = {opf.states[1]:.4f} A"],
    ],
)  # fmt: skip
print(f"no-load speed formula Vdc/(2 ke + R B/ke) = {w_formula:.2f} rad/s")

# %%
# Checks: find_eqpt reproduces the no-load speed 127.6 rad/s of lecture 2; the FOC point
# satisfies the steady d-q equations: vd = -p w Ls iq, vq = R iq + ke w, 1.5 ke iq = B w + T_L;
# the package's operating_point (which the speed-PI design of lecture 4 uses) agrees.
assert math.isclose(op_full.states[1], 127.6, rel_tol=1e-3)
assert math.isclose(op_full.states[1], w_formula, rel_tol=1e-9)
w, iq = opf.states[2], opf.states[1]
assert math.isclose(opf.inputs[0], -motor.p * w * motor.Ls * iq, rel_tol=1e-9)
assert math.isclose(opf.inputs[1], motor.R * iq + motor.ke * w, rel_tol=1e-9)
assert math.isclose(1.5 * motor.ke * iq, motor.B * w + TL, rel_tol=1e-9)
assert math.isclose(lin.operating_point(sys6, 80.0, T_L=TL).u("d"), op_80.inputs[0], rel_tol=1e-9)

# %% [markdown]
# ## 4. Linearisation, transfer functions, poles and zeros
#
# `linearize` computes the Jacobians `A = df/dx`, `B = df/du` (and `C`, `D` of the
# output) at the operating point by finite differences; `copy_names=True` keeps the
# signal names, so the model can be indexed by them. The result describes *deviations*
# from the operating point. For six-step the Jacobian is the same everywhere (the
# averaged model is linear in its states and in `d`).

# %%
lin6 = sys6.linearize(op_load.states, op_load.inputs, copy_names=True)
print("states", lin6.state_labels, "inputs", lin6.input_labels)
print("A =\n", lin6.A, "\nB =\n", lin6.B)


# %% [markdown]
# A transfer function of one input-output pair comes from `ss2tf` of that entry.
# `minreal` cancels the `theta` integrator (it does not reach `omega` or `i`), and the
# finite differences leave round-off in the numerator (a coefficient of `1e-12` in front
# of `s`, a "zero" at `1e20 rad/s`), which the helper drops:


# %%
def tf_of(linsys, inp, out):
    """Minimal SISO transfer function inp -> out, round-off numerator terms dropped."""
    G = ct.minreal(ct.ss2tf(linsys[out, inp]), tol=1e-6, verbose=False)
    num, den = G.num[0][0], G.den[0][0]
    num = np.trim_zeros(np.where(np.abs(num) < 1e-9 * np.max(np.abs(num)), 0.0, num), "f")
    return ct.tf(num, den, inputs=inp, outputs=out, name=f"{inp}->{out}")


tfs6 = {f"{i}->{o}": tf_of(lin6, i, o) for i, o in (("d", "omega"), ("d", "i"), ("T_L", "omega"))}
for name, G in tfs6.items():
    print(f"\n{name}: poles {np.round(ct.poles(G), 1)} 1/s, zeros {np.round(ct.zeros(G), 3)} 1/s,"
          f" DC gain {G.dcgain():.4g}")  # fmt: skip
    print(G)

# %% [markdown]
# Read the transfer functions through the DC-motor picture. Dividing the characteristic
# polynomial `2Ls J s^2 + (2R J + 2Ls B) s + 2R B + (2ke)^2` by `(2ke)^2` gives, with the
# electrical time constant `tau_e = Ls/R`, the electromechanical `tau_em = J 2R/(2ke)^2`
# and `b = B/J`,
#
# `tau_e tau_em s^2 + tau_em (1 + tau_e b) s + (1 + tau_em b)`.
#
# Since `tau_em < 4 tau_e` the two poles are a (barely) complex pair, not the "two real
# time constants" of the textbook approximation. The DC gain of `d -> omega` is the
# no-load speed at full duty: the model is linear in `d`. The zero of `d -> i` at `-B/J`
# says that at steady state only friction needs current; the zero of `T_L -> omega` at
# `-R/Ls` is the inductance delaying the current's answer to a load. For FOC the q axis
# has `R`, `ke` and `1.5 ke`: `tau_em,FOC = J R/(1.5 ke^2)`, four thirds of six-step's.

# %%
tau_e = motor.Ls / motor.R  # s
tau_em = motor.J * 2 * motor.R / (2 * motor.ke) ** 2  # s, six-step
tau_em_foc = motor.J * motor.R / (1.5 * motor.ke**2)  # s, FOC q axis
tau_m = motor.J / motor.B  # s, friction alone
b = 1 / tau_m


def char_poly(tem):
    """tau_e tau_em s^2 + tau_em (1 + tau_e b) s + (1 + tau_em b), highest power first."""
    return np.array([tau_e * tem, tem * (1 + tau_e * b), 1 + tem * b])


p6 = ct.poles(tfs6["d->omega"])
zeta = -p6[0].real / abs(p6[0])
table(
    ["quantity", "formula", "value"],
    [
        ["τ_e", "Ls/R", f"{1e6 * tau_e:.1f} µs"],
        ["τ_em six-step", "J 2R/(2ke)²", f"{1e3 * tau_em:.3f} ms"],
        ["τ_em FOC", "J R/(1.5 ke²)", f"{1e3 * tau_em_foc:.3f} ms"],
        ["τ_m", "J/B", f"{tau_m:.3f} s"],
        ["poles d→ω", "roots of the polynomial above", f"{p6[0]:.1f}, {p6[1]:.1f} 1/s"],
        ["damping of the pair", "", f"{zeta:.3f}"],
        ["-1/τ_e, -1/τ_em", "textbook 'two time constants'",
         f"{-1 / tau_e:.0f}, {-1 / tau_em:.0f} 1/s"],
        ["DC gain d→ω", "", f"{tfs6['d->omega'].dcgain():.2f} rad/s"],
        ["DC gain T_L→ω", "", f"{tfs6['T_L->omega'].dcgain():.1f} rad/s per N m"],
    ],
)  # fmt: skip

# %%
# Checks: the reference time constants (164 us, 0.61 ms, 0.81 ms); the poles are the roots
# of the polynomial built from them; the DC gain d -> omega is the no-load speed at full
# duty; the zeros sit at -B/J (d -> i) and -R/Ls (T_L -> omega).
assert math.isclose(tau_e, 164e-6, rel_tol=2e-3)
assert math.isclose(tau_em, 0.61e-3, rel_tol=0.01)
assert math.isclose(tau_em_foc, 0.81e-3, rel_tol=0.01)
assert np.allclose(np.sort_complex(p6), np.sort_complex(np.roots(char_poly(tau_em))), rtol=1e-6)
assert math.isclose(float(tfs6["d->omega"].dcgain()), op_full.states[1], rel_tol=1e-6)
assert np.allclose(ct.zeros(tfs6["d->i"]), [-motor.B / motor.J], rtol=1e-5)
assert np.allclose(ct.zeros(tfs6["T_L->omega"]), [-motor.R / motor.Ls], rtol=1e-5)

# %% [markdown]
# **FOC.** The d-q model's Jacobian depends on the speed through `p omega Ls`. At
# standstill the d axis decouples (pole `-R/Ls`) and the q axis is the DC motor with
# `tau_em,FOC` (two real poles: here `tau_em > 4 tau_e`); at speed the axes couple and the
# poles move: above about 110 rad/s the two fast ones merge into a complex pair (140 rad/s
# is close to the top speed the SVPWM voltage allows).


# %%
def foc_point(omega, T_L=0.0, motor_=motor):
    """FOC operating point at a speed (rad/s) with id = 0, for any motor's parameters."""
    op = ct.find_eqpt(sysf, [0.0, 0.0, omega, 0.0], [0.0, 0.0, T_L],
                      [0.0, 0.0, omega, 0.0, 0.0], input_indices=[2],
                      output_indices=[0, 2, 3], deriv_indices=[0, 1, 2], return_result=True,
                      params=lin.plant_params(motor_, drive))  # fmt: skip
    assert op.result.success, op.result.message
    return op


foc_poles, foc_tfs = {}, {}
for w0 in (0.0, 50.0, 100.0, 140.0):
    op = foc_point(w0)
    lf = sysf.linearize(op.states, op.inputs, copy_names=True)
    p = ct.poles(lf)
    foc_poles[f"ω0 = {w0:.0f} rad/s"] = p[np.abs(p) > 1e-6]  # drop theta's integrator
    foc_tfs[w0] = {f"{i}->{o}": tf_of(lf, i, o) for i, o in (("vq", "iq"), ("vq", "omega"))}
for label, p in foc_poles.items():
    print(f"{label}: poles {np.round(np.sort_complex(p), 1)} 1/s")
print("vq -> omega at standstill:", foc_tfs[0.0]["vq->omega"])
plots.poles(foc_poles, title="FOC d-q model: poles of the linearisation against speed")

# %%
# Checks: at standstill the FOC poles are -R/Ls (d axis) and the roots built from the FOC
# time constants (q axis); at 100 rad/s they have moved, by more than 10 %.
p0 = np.sort(foc_poles["ω0 = 0 rad/s"].real)
expect = np.sort(np.concatenate([[-motor.R / motor.Ls], np.roots(char_poly(tau_em_foc)).real]))
assert np.allclose(p0, expect, rtol=1e-5)
p100 = np.sort(foc_poles["ω0 = 100 rad/s"].real)
assert np.max(np.abs(p100 - p0) / np.abs(p0)) > 0.1

# %% [markdown]
# ## 5. Bode diagrams
#
# The duty-to-speed response is flat up to about `1/(2 pi tau_em)` and then falls at 40 dB
# per decade; the current responds up to the electrical corner. (The speed loop of
# lecture 4 will cross over near 400 Hz, right where the phase of `d -> omega` drops.)

# %%
plots.bode(
    {
        "d → ω (rad/s per unit duty)": tfs6["d->omega"],
        "d → i (A per unit duty)": tfs6["d->i"],
        "T_L → ω (rad/s per N m)": tfs6["T_L->omega"],
        "v_q → ω, FOC, ω0 = 0 (rad/s per V)": foc_tfs[0.0]["vq->omega"],
    },
    marks={"1/(2π τ_em)": 1 / (2 * math.pi * tau_em), "1/(2π τ_e)": 1 / (2 * math.pi * tau_e)},
    title="Duty-averaged six-step and the FOC q axis: plant transfer functions",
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
# with the operating duty `d0`, one with `d0 + Δd`. The averaged model is linear in the
# input, so by superposition the *difference* of the two runs is the step response of the
# plant; the linear model predicts it as `Δd * (d -> omega)`. The runs start just after a
# Hall commutation, so the first sector is free of commutations: `(pi/3) / p / omega` =
# 3.9 ms at the operating 38 rad/s, less for the stepped run, which accelerates and
# leaves it first.

# %%
d0, w0 = op_load.inputs[0], op_load.states[1]
theta0 = (math.pi / 6 + 1e-3) / motor.p  # just after a commutation (mechanical rad)
cases, errs = {}, {}
for dd in (0.05, 0.5):  # small and large: 5 % and 50 % of full duty
    run = run_open_loop(duty=[d0, d0 + dd], duration=0.02, load_torque=TL,
                        omega0=w0, theta0=theta0, dt_out=1e-5)  # fmt: skip
    dw = run.omega[1] - run.omega[0]  # rad/s
    y = dd * ct.step_response(tfs6["d->omega"], T=run.t).outputs
    first = run.t < min(run.t[np.nonzero(np.diff(s))[0][0] + 1] for s in run.sector)
    late = run.t >= 0.01
    errs[dd] = (
        np.max(np.abs(dw[first] - y[first])) / abs(y[-1]),  # first sector, of the final
        dw[late].mean() / y[-1] - 1.0,  # mean over the last 10 ms against the DC gain
        dw[late].mean() - y[-1],  # the same in rad/s
    )
    cases[f"duty step {d0:.1f} → {d0 + dd:.2f}, 20 mN m"] = {
        "switching model": (run.t, dw),
        "linear model": (run.t, y),
    }
    print(f"Δd = {dd}: first sector largest error {100 * errs[dd][0]:.1f} % of the final "
          f"change; mean of the last 10 ms {100 * errs[dd][1]:+.1f} % ({errs[dd][2]:+.2f} "
          "rad/s) against the DC gain")  # fmt: skip
plots.step_comparison(cases, title="Six-step: linear model over the switching simulation")

# %% [markdown]
# Until the first commutation the averaged model follows the switching one closely, at 5 %
# and at 50 % of full duty: nothing nonlinear happens in between (the current stays
# continuous under this load). After it, every commutation takes a bite out of the torque
# (lecture 2), the speed dips, and the mean falls a little short of the DC gain: by more
# rad/s the faster the motor turns, since commutations come more often.

# %%
# Checks (tolerances stated): within the first Hall sector the linear step response is
# within 5 % of the final speed change of the switching model, small and large step; the
# mean over the last 10 ms is within 5 % of the DC-gain prediction, and below it; the
# shortfall in rad/s is larger for the large step (the faster motor).
for dd, (e_first, e_mean, _dw) in errs.items():
    assert e_first < 0.05, (dd, e_first)
    assert -0.05 < e_mean < 0.0, (dd, e_mean)
assert errs[0.5][2] < errs[0.05][2] < 0.0

# %% [markdown]
# **FOC.** The same two-run experiment with a q-voltage step, first on a motor with a
# *sinusoidal* back-EMF, the d-q model's assumption. The rotor starts at the operating
# speed; the voltage vector turns with the rotor (the open-loop FOC of the kernel).

# %%
sine = motor.replace(emf_shape="sinusoidal")
vd0, vq0 = opf.inputs[0], opf.inputs[1]
G_vq = tf_of(sysf.linearize(opf.states, opf.inputs, copy_names=True), "vq", "omega")
cases_f, errs_f = {}, {}
STEPS_V = (0.2, 2.8)  # 5 % and 70 % of the operating vq (V), inside |v| <= Vdc/sqrt(3)
assert math.hypot(vd0, vq0 + max(STEPS_V)) < drive.Vdc / math.sqrt(3)
for dv in STEPS_V:
    run = run_open_loop("foc", v_dq=[(vd0, vq0), (vd0, vq0 + dv)], duration=0.02,
                        load_torque=TL, omega0=50.0, dt_out=1e-5, motor=sine)  # fmt: skip
    dw = run.omega[1] - run.omega[0]
    y = dv * ct.step_response(G_vq, T=run.t).outputs
    errs_f[dv] = np.max(np.abs(dw - y)) / abs(y[-1])
    cases_f[f"v_q step +{dv} V, sinusoidal motor"] = {
        "switching model": (run.t, dw),
        "linear model (ω0 = 50 rad/s)": (run.t, y),
    }
    print(f"Δv_q = {dv} V: largest error {100 * errs_f[dv]:.2f} % of the final change")
plots.step_comparison(cases_f, title="FOC on a sinusoidal motor: d-q model over the simulation")

# %% [markdown]
# The d-q model holds to a fraction of a percent, even for the large step, which moves the
# speed from 50 to about 110 rad/s: the cross-coupling changes with speed, but it barely
# matters for `vq -> omega`.
#
# Now the paper's motor, whose back-EMF is *trapezoidal*. Its fundamental is larger than
# `ke`: for a trapezoid flat over 120° with linear ramps the first Fourier coefficient is
# `12/pi^2 = 1.216`. Under sinusoidal currents the motor therefore behaves like a
# sinusoidal one with `ke_eff = 1.216 ke`, plus harmonics (the 5th and 7th of the back-EMF
# drive harmonic currents that ripple the torque at 6 times the electrical frequency).
# `find_eqpt` takes other parameters through `params`: the same system, `ke_eff`.

# %%
eff = sine.replace(ke=12 / math.pi**2 * motor.ke)
trap = run_open_loop("foc", v_dq=(vd0, vq0), duration=0.05, load_torque=TL, omega0=50.0)
w_trap = trap.stats["speed_mean"]
op_eff = ct.find_eqpt(sysf, [0.0, 0.0, 50.0, 0.0], [vd0, vq0, TL], [0.0] * 5,
                      input_indices=[0, 1, 2], output_indices=[3], deriv_indices=[0, 1, 2],
                      params=lin.plant_params(eff, drive), return_result=True)  # fmt: skip
w_eff = op_eff.states[2]
print(f"v = ({vd0:.3f}, {vq0:.3f}) V, 20 mN m: d-q model with ke 50.00 rad/s, with "
      f"ke_eff = 12/π² ke {w_eff:.2f} rad/s, switching (trapezoidal motor) {w_trap:.2f} rad/s")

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
# removed. The clearest is the static characteristic, the steady speed against duty. The
# linear model gives straight lines, `omega = 127.6 d - (2R/(2ke)^2) T_L`. Under load the
# switching simulation sits on them (a little below: the commutation dips). At no load it
# does not: at light duty the current needed is only what friction takes, the high phase
# conducts discontinuously (lecture 2), its terminal floats at the back-EMF instead of
# following the switch, and the winding sees far more than `d Vdc`. The slow creep towards
# that speed (friction alone decelerates, `J/B = 0.87 s`) sets the duration of these runs.

# %%
duty = np.round(np.linspace(0.05, 1.0, 20), 4)
T_static = 0.3 if QUICK else 1.0  # s
static_sw, static_lin = {}, {}
for load in (0.0, 0.01):
    w_lin = np.array([six_step_point(d=d, T_L=load).states[1] for d in duty])
    run = run_open_loop(duty=duty, duration=T_static, load_torque=load, dt_out=1e-3,
                        omega0=0.0, stats_from=0.5)  # fmt: skip
    static_lin[f"linear model, T_L = {1e3 * load:.0f} mN m"] = w_lin
    static_sw[f"switching model, T_L = {1e3 * load:.0f} mN m"] = run.stats["speed_mean"]
plots.static_characteristic(duty, static_sw, static_lin,
                            title="Six-step: steady speed against duty")  # fmt: skip

# %%
w_sw0, w_sw1 = static_sw.values()
w_li0, w_li1 = static_lin.values()
light, on = duty <= 0.2, duty >= 0.2
print("no load, duty <= 0.2: switching / linear speed =", np.round(w_sw0[light] / w_li0[light], 1))
dev = np.max(np.abs(w_sw1[on] - w_li1[on]) / w_li1[on])
print(f"10 mN m, duty >= 0.2: largest deviation {100 * dev:.1f} %")

# %%
# Checks: at no load and light duty the switching drive runs more than 3 times faster than
# the averaged model predicts (discontinuous conduction); under 10 mN m it stays within 3 %
# of the linear prediction wherever the motor turns forward at >= 0.2 duty.
assert np.all(w_sw0[light] > 3 * w_li0[light])
assert dev < 0.03

# %% [markdown]
# What else breaks the linear model, in the order a controller meets it:
#
# * **Limits.** The duty is confined to `[-1, 1]`, the FOC voltage vector to
#   `|v| <= Vdc/sqrt(3) = 6.9 V`; the linear model extrapolates past both (191 rad/s for
#   `d = 1.5`). Large steps saturate, and the limit, not the transfer function, sets them.
# * **Commutation.** Every 60 electrical degrees the torque dips: a disturbance at
#   `6 p omega` the averaged model cannot know.
# * **Discontinuous conduction.** At light load the duty-to-speed gain is many times the
#   model's: a speed loop tuned on the linear model is then more aggressive than designed.
# * **Non-sinusoidal back-EMF under FOC** (the factor 1.216 above) and the **speed
#   dependence** of the d-q linearisation through the cross-coupling.
#
# ## 8. Dial an operating point
#
# The panel below repeats sections 3, 4 and 6 for any duty and load: it finds the
# operating point, linearises there, and puts a small duty step (5 % of full duty) of the
# linear model over the switching simulation, with the poles of the linearisation. Try a
# light load at low duty (discontinuous conduction: the switching model answers far more
# strongly) and a heavy load (the linear model holds until the first commutation).

# %%
op_panel = widgets.operating_point_panel(duty=0.5, load=TL)
op_panel

# %%
# Checks: the panel's operating point is the one found above, and at 0.1 duty without
# load (discontinuous conduction) the switching model's step is larger than predicted.
assert math.isclose(op_panel.summary["omega"], op_load.states[1], rel_tol=1e-6)
light_step = op_panel.set_point(duty=0.1, load=0.0)
assert light_step["switching_over_linear"] > 1.2, light_step

# %% [markdown]
# ## 9. Summary
#
# * Six-step averaged is a DC motor with `2R`, `2Ls`, `2ke`; FOC is the d-q model whose q
#   axis is a DC motor with `R`, `Ls`, `ke` and torque constant `1.5 ke`. Each is one
#   right-hand side in a `ct.nlsys`.
# * `find_eqpt` finds relative equilibria once `dtheta/dt` is left out of the equations
#   and `theta` is pinned; at full duty and no load it returns 127.6 rad/s.
# * `linearize(..., copy_names=True)` gives the named Jacobian model; its poles are fixed by
#   `tau_e = 164 us` and `tau_em = 0.61 ms` (six-step, a barely complex pair) or `0.81 ms`
#   (FOC, real, and moving with speed).
# * The linear models hold within a few percent wherever the drive conducts continuously
#   and is not limited; they fail at light load (DCM), at the limits, and, for FOC on the
#   trapezoidal motor, by the factor `12/pi^2` of the back-EMF fundamental.
#
# ## References
#
# * Vedadi et al., the paper of this course: Sec. II (the motor model, eqs. 1-7) and
#   Sec. III (the cascade the linear models are designed for).
# * R. Krishnan, *Permanent Magnet Synchronous and Brushless DC Motor Drives*, CRC 2010:
#   ch. 9-10 (the BLDC drive as a DC motor; the d-q model of the PMSM).
# * K. J. Åström and R. M. Murray, *Feedback Systems*, 2nd ed., Princeton 2021: ch. 6
#   (linearisation about an equilibrium), ch. 8-9 (transfer functions, Bode diagrams).
# * python-control documentation: `nlsys`, `find_eqpt`, `NonlinearIOSystem.linearize`,
#   `ss2tf`, `minreal`, `step_response`
#   (https://python-control.readthedocs.io).
#
# **Next: Lecture 4 — The speed loop (stage 1).** The plants of this lecture, sampled as a
# microcontroller samples them, get their speed PI.
#
# ## Exercises

# %% [raw]
# # BEGIN QUESTION
# name: l03_operating_point
# points: 2

# %% [markdown]
# **Exercise 3.1 — a duty for a speed.** The motor must run at 60 rad/s against a load of
# 10 mN m under six-step, open loop. Find the duty that does it with `ct.find_eqpt` on the
# six-step model (section 3) and put it in `my_duty` (dimensionless, between 0 and 1).
# Before you run the check: will the switching drive run a little faster or a little
# slower than 60 rad/s at that duty, and why (section 6)? The check runs the switching
# simulation at your duty and passes when its mean speed is within 3 % of 60 rad/s.

# %%
# BEGIN SOLUTION
my_duty = float(six_step_point(omega=60.0, T_L=0.01).inputs[0])
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
assert 0.0 < float(my_duty) < 1.0, "a forward duty lies between 0 and 1"
_ex = run_open_loop(duty=float(my_duty), duration=0.05, load_torque=0.01, omega0=60.0)
assert abs(_ex.stats["speed_mean"] - 60.0) <= 0.03 * 60.0, (
    f"at duty {float(my_duty):.4f} the switching drive runs at "
    f"{_ex.stats['speed_mean']:.1f} rad/s under 10 mN m, not 60 rad/s (within 3 %)"
)

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION

# %% [raw]
# # BEGIN QUESTION
# name: l03_load_gain
# points: 2

# %% [markdown]
# **Exercise 3.2 — what a load costs.** At a fixed duty, by how much does the six-step
# motor slow down per newton metre of load? Find the DC gain of `T_L -> omega` (rad/s per
# N m; mind the sign) from a linearisation of `sys6` and put it in `my_load_gain`. The
# check applies a 2 mN m load step to the nonlinear system `sys6` at half duty with
# `ct.input_output_response` and compares the speed change with your gain (within 2 %).

# %%
# BEGIN SOLUTION
_op = six_step_point(d=0.5)
_lin = sys6.linearize(_op.states, _op.inputs, copy_names=True)
my_load_gain = float(tf_of(_lin, "T_L", "omega").dcgain())
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
_op0 = six_step_point(d=0.5)
_t = np.linspace(0.0, 0.02, 2001)
_U = np.vstack([np.full_like(_t, 0.5), np.full_like(_t, 0.002)])
_resp = ct.input_output_response(sys6, _t, _U, X0=_op0.states)
_dw = _resp.outputs[1][-1] - _op0.states[1]  # rad/s
assert float(my_load_gain) < 0.0, "a load slows the motor down: the gain is negative"
assert abs(float(my_load_gain) * 0.002 / _dw - 1.0) < 0.02, (
    f"a 2 mN m load step changes the speed by {_dw:.3f} rad/s, your gain predicts "
    f"{float(my_load_gain) * 0.002:.3f} rad/s"
)

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION
