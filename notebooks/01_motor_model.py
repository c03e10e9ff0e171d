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
# # Lecture 1 — The BLDC motor model and the paper's errata
#
# **Aim.** Build the model of the paper's gimbal motor (GBM2804H-100T) from first
# principles, derive its state-space form with sympy, and compare it line by line with
# the paper's eqs. 1-7 and Table I. Every inconsistency of the paper is shown as a number
# or a simulation, and the corrected model is then run with a six-step inverter to see
# what a BLDC drive really does: a floating phase, freewheeling diodes, commutation dips
# in the torque, and a light-load surprise.
#
# ## Learning goals
# After this lecture you can
#
# 1. write the phase-variable model of a star-connected BLDC motor (voltage, back-EMF,
#    torque, motion) and state what each parameter means and in which unit;
# 2. derive the matrices `A` and `B` from it and spot the errata of the paper's eqs. 6-7;
# 3. explain why the torque is `ke * sum f_x i_x` and not `sum e_x i_x / omega`;
# 4. read the six-step commutation table off the back-EMF shapes and the Hall sectors;
# 5. explain the floating phase, its diode clamps and the commutation torque dip;
# 6. check a simulation against closed-form reference figures and an energy balance;
# 7. explain why a duty-averaged inverter model fails at light load (discontinuous
#    conduction), and why forward Euler `A_d = I + Ts A` is stable only for `Ts < 2 Ls/R`
#    and inaccurate well before that.

# %%
import math
import os

import numpy as np
import sympy as sp
from IPython.display import Markdown, Math, display

from bldc_course import TABLE_I, DrivePars, MotorPars, paper_text_drive, plots
from bldc_course import statespace as ss
from bldc_course.inverter import HIGH, LOW
from bldc_course.params import field_units
from bldc_course.simulate import run_open_loop

# Under test (BLDC_COURSE_TEST=1) the heavy runs are shortened; every code path still runs.
QUICK = os.environ.get("BLDC_COURSE_TEST") == "1"

motor = MotorPars()  # the paper's motor, with the fixes section 1 explains
drive = DrivePars()  # 12 V, 20 kHz
E = ss.errata_numbers(motor, drive)  # the paper's inconsistencies as numbers


def show(name):
    """Print one entry of the errata numbers with its unit and note."""
    e = E[name]
    v = e["value"]
    v = f"{v:.4g}" if isinstance(v, float) else str(v)
    print(f"{name:36s} {v:>12s} {e['unit']:14s} {e['note']}")


# %% [markdown]
# ## 1. The motor and its parameters
#
# The paper's motor is a 12N14P gimbal outrunner: 12 stator teeth, 14 magnets, three
# phases in star, no neutral wire. Table I of the paper, as printed, against what the
# course uses (`MotorPars`, `DrivePars`, SI units):

# %%
units = {**field_units(MotorPars), **field_units(DrivePars)}
rows = [  # symbol, as printed, course field, value, unit, note
    ("R", "5.6 Ω", "R", motor.R, units["R"], "as printed"),
    ("L", "0.92 mH", "Ls", motor.Ls, units["Ls"], "used as Ls = L - M (M not given)"),
    ("k_e", "0.047 V s/rad", "ke", motor.ke, units["ke"], "per-phase peak, per mechanical rad/s"),
    ("k_t", "0.07 N m/A", "kt", motor.kt, "N m/A", "kt = ke per phase (energy); 2 ke two-phase"),
    ("J", "480 nN m s²", "J", motor.J, units["J"], "nN m s² read as 1e-9 kg m²"),
    ("B", "550 nN m s", "B", motor.B, units["B"], "viscous friction"),
    ("P", "7 poles", "p", motor.p, units["p"], "7 pole PAIRS (14 magnets)"),
    ("V_dc", "12 V (text: 18 V)", "Vdc", drive.Vdc, units["Vdc"], "18 V: paper_text_drive()"),
    ("f_pwm", "20 kHz (text)", "f_pwm", drive.f_pwm, units["f_pwm"], "as printed"),
]
table = ["| Table I | printed | course field | value (SI) | unit | note |", "|---" * 6 + "|"]
for symbol, printed, name, value, unit, note in rows:
    table.append(f"| {symbol} | {printed} | `{name}` | {value:g} | {unit} | {note} |")
display(Markdown("\n".join(table)))

# %% [markdown]
# Four entries of Table I do not fit together.
#
# * **kt against ke.** Power balance of eq. 2, `Te omega = sum e_x i_x`, with
#   `e_x = ke omega f_x` gives `Te = ke sum f_x i_x`: the per-phase torque constant *is*
#   `ke`. With two phases conducting (six-step) the torque per ampere of line current is
#   `2 ke = 0.094 N m/A`. Table I's `kt = 0.07 N m/A` is neither, but it is `3/2 ke =
#   0.0705 N m/A` to within 1 %: the torque constant of a *sinusoidal* drive in
#   amplitude-invariant d-q quantities, `Te = (3/2) ke i_q` with `i_q` the phase-current
#   amplitude (lecture 2 derives it). So Table I most likely quotes FOC's constant. The
#   model does not use `kt` at all: its torque follows from `ke` and the shape functions,
#   which keeps it energy-consistent for either drive.
# * **7 poles.** An odd number of poles does not exist; the 14-magnet rotor has 7 pole
#   *pairs*, so eq. 4's `P/2 = 3.5` is half the physical electrical-to-mechanical ratio.
# * **12 V or 18 V.** Table I says 12 V, the text 18 V; the no-load speed scales with it.
# * **ke per phase or line-to-line.** The motor's published KV (about 206 rpm/V, i.e.
#   0.046 V s/rad line-to-line) suggests 0.047 is a line-to-line figure; then the
#   per-phase `ke` is half and the no-load speed doubles. The course keeps the paper's
#   per-phase reading as default; the exercise at the end explores the other.

# %%
for name in ("kt_table", "kt_line_to_line_energy_consistent", "kt_ratio", "kt_dq_sinusoidal",
             "kt_ratio_dq"):  # fmt: skip
    show(name)
for name in ("P_half_printed", "p_pole_pairs"):
    show(name)
print()
print("no-load speed at full duty, six-step (rad/s):")
print(f"{'':26s}{'12 V':>10s}{'18 V':>10s}")
print(
    f"{'ke per phase (default)':26s}{E['no_load_speed']['value']:10.1f}"
    f"{E['no_load_speed_text_18V']['value']:10.1f}"
)
print(
    f"{'ke line-to-line':26s}{E['no_load_speed_ll_ke']['value']:10.1f}"
    f"{E['no_load_speed_ll_ke_text_18V']['value']:10.1f}"
)

# %%
# Checks: Table I's kt is 26 % below six-step's 2 ke and within 1 % of the d-q constant
# 3/2 ke; P/2 is not an integer; 18 V spins 1.5 times faster than 12 V; the line-to-line
# reading nearly doubles the speed.
assert abs(TABLE_I["kt"] / (2 * motor.ke) - 1) > 0.2
assert abs(E["kt_ratio_dq"]["value"] - 1) < 0.01
assert E["P_half_printed"]["value"] != int(E["P_half_printed"]["value"]) and motor.p == 7
w12, w18 = E["no_load_speed"]["value"], E["no_load_speed_text_18V"]["value"]
assert math.isclose(w18 / w12, paper_text_drive().Vdc / drive.Vdc, rel_tol=1e-12)
assert 1.9 < E["no_load_speed_ll_ke"]["value"] / w12 < 2.0

# %% [markdown]
# *Study question.* The friction term `R B / ke` in the no-load speed formula is small
# here. Which line of the table makes it small, and would it still be small for a motor
# with ten times the friction?

# %% [markdown]
# ## 2. The phase model, derived step by step
#
# Each phase is a resistance, an inductance `Ls = L - M` and a back-EMF in series
# (eq. 1). Phase voltages `V_x` are measured from the star point here, as in the
# paper; the inverter's terminal voltages and the star-point voltage come in section 5.
# `derive_symbolic()` writes the equations in sympy and derives the state matrices.

# %%
sym = ss.derive_symbolic()
steps = sym.steps


def show_eqs(*eqs):
    """Display sympy equations one per line, rendered as LaTeX."""
    for eq in eqs:
        display(Math(sp.latex(eq)))


print("eq. 1, voltage of each phase:")
show_eqs(*steps["eq1_voltage"])
print("back-EMF, e_x = ke omega f_x(theta_e):")
show_eqs(*steps["emf"])

# %% [markdown]
# The torque of eq. 2 is the electrical power converted by the back-EMFs divided by the
# speed. Substituting the back-EMF, `omega` cancels: the *shape form* is defined at
# standstill too, where eq. 2 is `0/0`.

# %%
print("eq. 2 as printed, and after substituting e_x (omega cancelled):")
show_eqs(steps["eq2_torque"], steps["eq2_torque_shape_form"])
print("eq. 3, motion; eq. 4, electrical angle (p pole pairs):")
show_eqs(steps["eq3_motion"], steps["eq4_position"])

# %% [markdown]
# Solving eq. 1 for the current derivatives and eq. 3 for the acceleration gives the
# state equations in `x = [i_a, i_b, i_c, omega, theta_e]`, `u = [V_a, V_b, V_c, T_L]`.
# With the shapes `f_x` frozen they are linear: `dx/dt = A x + B u` exactly.

# %%
show_eqs(*steps["state_equations"])
display(Math(r"A = \partial f / \partial x = " + sp.latex(sym.A)))
display(Math(r"B = \partial f / \partial u = " + sp.latex(sym.B)))

# %%
# Check: the state equations are exactly A x + B u (zero residual) at frozen theta_e.
assert steps["linearity_residual"] == sp.zeros(5, 1)
print("f(x, u) - (A x + B u) =", list(steps["linearity_residual"]))

# %% [markdown]
# "Frozen" hides something: `f_x` depends on `theta_e`, so the true Jacobian has a
# `theta_e` column that eqs. 6-7 (and our `A`) drop. The linearisation lecture gets rid
# of it differently: it *averages* the model over a sector first (six-step) or turns it
# into the rotor frame (FOC), after which nothing depends on `theta_e` and the column is
# zero. Here it is not, and it is large where a phase's back-EMF changes fastest:

# %%
display(Math(r"\partial f / \partial \theta_e = " + sp.latex(steps["dropped_theta_column"])))

# %% [markdown]
# ## 3. The paper's A and B beside the derived ones
#
# Eqs. 6-7 as printed (with the paper's `L` and `P`), next to the derived matrices:

# %%
display(Math(r"A_\mathrm{derived} = " + sp.latex(sym.A)))
display(Math(r"A_\mathrm{printed} = " + sp.latex(sym.A_printed)))
display(Math(r"B_\mathrm{derived} = " + sp.latex(sym.B)))
display(Math(r"B_\mathrm{printed} = " + sp.latex(sym.B_printed)))

# %% [markdown]
# The difference `A - A_printed`, first raw, then after reading the paper's symbols as
# eqs. 1 and 4 define them (`P = 2 p` poles, `L = Ls` since `M` is not given). What is
# left are the errata proper: the two entries linking `omega` and `theta_e`.

# %%
A_diff_read = sp.simplify(sym.A_diff.subs(sym.paper_reading))
B_diff_read = sp.simplify(sym.B_diff.subs(sym.paper_reading))
display(Math(r"A - A_\mathrm{printed} = " + sp.latex(sym.A_diff)))
display(Math(r"\left(A - A_\mathrm{printed}\right)_{P = 2p,\ L = L_s} = " + sp.latex(A_diff_read)))
display(Math(r"\left(B - B_\mathrm{printed}[:, :4]\right)_{L = L_s} = " + sp.latex(B_diff_read)))

# %%
# Check: after the reading, only A[omega, theta] and A[theta, omega] differ; B agrees.
nonzero = {(i, j) for i in range(5) for j in range(5) if A_diff_read[i, j] != 0}
assert nonzero == {(3, 4), (4, 3)}, nonzero
assert B_diff_read == sp.zeros(5, 4)
print("remaining errata of A at (row, column):", sorted(nonzero))

# %% [markdown]
# Numerically, at `theta_e = 60°` (phase a at `+1`, b at `-1`, c on its ramp at 0):

# %%
A_pr, B_pr = ss.paper_matrices(motor, math.pi / 3, printed=True)
A_co, B_co = ss.paper_matrices(motor, math.pi / 3, printed=False)
with np.printoptions(precision=4, suppress=False, linewidth=110):
    print("A printed (1/s and mixed SI):\n", A_pr)
    print("A corrected:\n", A_co)

# %% [markdown]
# ### Erratum 1: a spring that is not there (`A[omega, theta] = P/2`)
#
# The printed omega row contains `+P/2` in the `theta` column: an angle-proportional
# torque, a torsion spring. Its mechanical block is an oscillator:

# %%
for name in ("eig_mech_block_printed", "spurious_oscillation_period"):
    show(name)
for name in ("spurious_slow_pole_printed", "spurious_slow_time_constant_printed"):
    show(name)

# %% [markdown]
# With the windings shorted (`V = 0`) the back-EMF currents damp that swing into a slow
# creep. Either way, a rotor at rest at `theta_e = 1 rad` with no voltage and no load
# must stay at rest. Simulate both forms with the paper's own step, forward Euler at
# `Ts = 1/f_pwm`:

# %%
T_ss = 0.25 if QUICK else 1.0  # simulated time (s)
n_ss = int(round(T_ss / drive.T_pwm))
x0 = [0.0, 0.0, 0.0, 0.0, 1.0]  # at rest, theta_e = 1 rad
u0 = [0.0, 0.0, 0.0, 0.0]  # no voltage, no load
x_printed = ss.simulate_statespace(motor, x0, u0, drive.T_pwm, n_ss, printed=True)
x_correct = ss.simulate_statespace(motor, x0, u0, drive.T_pwm, n_ss, printed=False)
print(
    f"after {T_ss:g} s: printed omega = {x_printed[-1, 3] * 1e3:.3f} mrad/s, "
    f"theta_e = {x_printed[-1, 4]:.5f} rad; corrected omega = {x_correct[-1, 3]:g} rad/s"
)

# %%
plots.statespace_states(
    {"printed eqs. 6-7": x_printed, "corrected": x_correct},
    drive.T_pwm,
    states=("omega", "theta_e"),
    title="Rotor at rest, no voltage, no load: forward Euler at Ts = 50 us",
)

# %%
# Check: the corrected model stays exactly at rest; the printed one turns with no input.
assert np.all(x_correct[:, 3] == 0.0) and np.all(x_correct[:, 4] == 1.0)
assert abs(x_printed[-1, 3]) > 1e-3  # rad/s
assert E["A_omega_theta_corrected"]["value"] == 0.0

# %% [markdown]
# ### Erratum 2: `A[theta, omega] = -P/2` — wrong sign and half the pole pairs
#
# Eq. 4 says `dtheta_e/dt = (P/2) omega` with `P` the number of poles, yet eq. 6 prints
# `-P/2`, and Table I's `P = 7` counts pole pairs. A rotor turning forward would see its
# electrical angle run backwards at half the rate, and the commutation would follow it.

# %%
show("A_theta_omega_printed")
show("A_theta_omega_corrected")
ratio = E["A_theta_omega_printed"]["value"] / E["A_theta_omega_corrected"]["value"]
print(f"printed / physical electrical speed: {ratio:g}")
assert ratio == -0.5

# %% [markdown]
# ### Erratum 3: `L` where eq. 1 has `L - M`
# Symbolic only (section 3, raw `A - A_printed`): the paper gives no `M`, so the course
# uses the printed 0.92 mH as `Ls = L - M` and the two forms coincide numerically.
#
# ### Erratum 4: `B` printed 5x5 for a 4-entry input
# `u = [V_a, V_b, V_c, T_L]` has four entries, so `B` is 5x4; `-1/J` acts on `T_L`.

# %%
show("B_columns_printed")
show("input_entries")
u4 = np.array([6.0, -6.0, 0.0, 0.01])  # V, V, V, N m
print("B_corrected @ u has shape", (B_co @ u4).shape)
try:
    B_pr @ u4
except ValueError as err:
    print("B_printed @ u fails:", err)
assert B_pr.shape == (5, 5) and B_co.shape == (5, 4) and B_co[3, 3] == -1.0 / motor.J

# %% [markdown]
# ### Erratum 5: eq. 2 is singular at standstill
# At a locked rotor (`omega = 0`) with the locked-rotor current through phases a and b,
# eq. 2 is `0/0`; the shape form gives the starting torque `2 ke I`. Section 7 checks it
# against the simulation.

# %%
show("locked_rotor_current")
show("locked_rotor_torque_eq2")
show("locked_rotor_torque_shape_form")
assert math.isnan(E["locked_rotor_torque_eq2"]["value"])
assert math.isclose(
    E["locked_rotor_torque_shape_form"]["value"],
    2 * motor.ke * E["locked_rotor_current"]["value"],
    rel_tol=1e-12,
)

# %% [markdown]
# The sixth point, forward Euler `A_d = I + Ts A`, has its own section (9).
#
# *Study question.* The printed `A` has an eigenvalue near `-0.0074 1/s` where the
# corrected one has exactly 0. What does an eigenvalue 0 of `A` mean physically for
# `theta_e`, and why must every correct model of a free rotor have one?

# %% [markdown]
# ## 4. Back-EMF shapes, Hall sectors and the six-step table
#
# The back-EMF shape `f_a` is a trapezoid with flat tops 120 electrical degrees wide,
# `f_b` lags it by 120°, `f_c` leads it by 120°. Three Hall sensors split the electrical
# period into six 60° sectors (sector 0 is `[30°, 90°)`). In each sector six-step drives
# current into the phase whose back-EMF is flat at `+1` (high side, chopped by PWM) and
# out of the phase flat at `-1` (low side, on); the third phase, on its ramp, floats.

# %%
plots.back_emf_shapes("trapezoidal")

# %%
# Check: at the middle of every sector the high phase sits at +1, the low phase at -1 and
# the floating phase crosses zero, so the torque ke (f_high - f_low) I = 2 ke I is flat.
for sector in range(6):
    mid = math.radians(60.0 + 60.0 * sector)
    f = ss.back_emf_shape(mid, "trapezoidal")
    hi, lo = HIGH[sector], LOW[sector]
    fl = 3 - hi - lo
    assert math.isclose(f[hi], 1.0) and math.isclose(f[lo], -1.0) and abs(f[fl]) < 1e-12
print("sector: high, low, floating phase")
for sector in range(6):
    hi, lo = HIGH[sector], LOW[sector]
    print(f"  {sector}: {'abc'[hi]}, {'abc'[lo]}, {'abc'[3 - hi - lo]}")

# %% [markdown]
# The course also offers a sinusoidal back-EMF (a PMSM), for field-oriented control:

# %%
plots.back_emf_shapes("sinusoidal")

# %% [markdown]
# ## 5. An open-loop six-step run
#
# Now the corrected model with the real power stage: duty 0.6, a constant load of
# 20 mN m, 50 ms from standstill, sampled every 2 µs. The kernel resolves every PWM edge,
# commutation and diode turn-off exactly.

# %%
T_run = 0.02 if QUICK else 0.05  # s
TL = 0.02  # N m
run = run_open_loop(duty=0.6, load_torque=TL, duration=T_run, dt_out=2e-6)
s6 = run.summary()
print(
    f"mean speed {s6['speed_mean']:.2f} rad/s, mean torque {s6['torque_mean'] * 1e3:.3f} mN m, "
    f"torque ripple {100 * s6['torque_ripple']:.1f} % (RMS/mean) over the last half"
)
plots.speed(run)

# %% [markdown]
# The commutations in the second half of the run choose the zoom windows: one
# electrical period for the currents, one commutation for the voltages and the torque.

# %%
t_comm = run.t[np.nonzero(np.diff(run.sector))[0] + 1]  # Hall commutation instants (s)
t_c = t_comm[-2]  # a commutation at steady state
print(
    f"commutations every {np.mean(np.diff(t_comm[-4:])) * 1e3:.3f} ms; "
    f"zooms at {t_comm[-3] * 1e3:.3f} ms and {t_c * 1e3:.3f} ms"
)
plots.phase_currents(run, (t_comm[-7] if len(t_comm) > 6 else run.t[0], t_comm[-1]))

# %% [markdown]
# Each phase carries a flat block of current for 120° and is off for 60° on either side;
# the PWM ripple at 20 kHz rides on it. At every commutation one phase takes over from
# another. What happens to the current of the phase that is switched off? Zoom in on two
# consecutive commutations: in the first the high phase changes, in the second the low
# phase (they alternate).

# %%
plots.terminal_voltages(run, (t_comm[-3] - 80e-6, t_comm[-3] + 200e-6))

# %%
plots.terminal_voltages(run, (t_c - 80e-6, t_c + 200e-6))

# %% [markdown]
# Away from a commutation the chopped high phase toggles between `Vdc` (switch on) and
# 0 V (switch off: its current freewheels through the lower diode), the low phase sits
# at 0 V, and the floating phase (black) shows its back-EMF plus the star-point voltage,
# `e_x + v_n`, which jumps with the PWM. At a commutation the outgoing phase is switched
# off while its inductance still carries current: the current keeps flowing through a
# freewheeling diode, which clamps the terminal to a rail (red band) until the current
# has decayed to zero — the lower diode (0 V) if the outgoing phase was the high one
# (positive current), the upper diode (`Vdc`) if it was the low one (negative current).
# In some sectors the floating terminal also touches 0 V in the PWM off-time and
# conducts briefly (see the study question below).
#
# Check this on every sample of the run: whenever the floating phase conducts, its
# terminal sits on a rail (0 V for a positive current, `Vdc` for a negative one), and
# otherwise it floats between the rails.

# %%
k = np.arange(run.t.size)
sector = run.sector.astype(int)
floating = 3 - np.asarray(HIGH)[sector] - np.asarray(LOW)[sector]
i_fl = np.stack([run.ia, run.ib, run.ic])[floating, k]  # A
v_fl = np.stack([run.va, run.vb, run.vc])[floating, k]  # V
conducts = np.abs(i_fl) > 1e-9
print(f"floating phase conducts in {100 * conducts.mean():.1f} % of the samples")
assert np.any(conducts & (i_fl > 0)) and np.any(conducts & (i_fl < 0))  # both diodes
assert np.allclose(v_fl[conducts & (i_fl > 0)], 0.0, atol=1e-9)
assert np.allclose(v_fl[conducts & (i_fl < 0)], drive.Vdc, atol=1e-9)
assert np.all((v_fl[~conducts] >= -1e-9) & (v_fl[~conducts] <= drive.Vdc + 1e-9))

# %% [markdown]
# While the outgoing current decays and the incoming one rises, their sum is not the
# flat current of the sector: the torque dips at every commutation. The thin line is the
# instantaneous torque (its 20 kHz ripple from the PWM), the red steps the exact mean of
# each PWM period.

# %%
plots.torque(run, (t_c - 400e-6, t_c + 800e-6), load_torque=TL)

# %%
# Check: the PWM-period mean torque dips by more than 15 % after the commutations,
# while its mean over the second half balances the load (plus friction) within 1 %.
m = int(round(drive.T_pwm / (run.t[1] - run.t[0])))  # samples per PWM period
n_per = (run.t.size - 1) // m
T_pwm_mean = run.torque_mean[1 : 1 + n_per * m].reshape(n_per, m).mean(axis=1)  # N m
second_half = T_pwm_mean[n_per // 2 :]
T_avg = s6["torque_mean"]
print(
    f"PWM-period mean torque, second half: min {second_half.min() * 1e3:.2f} mN m, "
    f"mean {T_avg * 1e3:.3f} mN m, "
    f"load + friction {(TL + motor.B * s6['speed_mean']) * 1e3:.3f} mN m"
)
assert second_half.min() < 0.85 * T_avg
assert math.isclose(T_avg, TL + motor.B * s6["speed_mean"], rel_tol=0.01)

# %% [markdown]
# *Study question.* In the full-period current plot the floating phase carries small
# triangular pulses early in some sectors, long after any commutation. During which part
# of the PWM period do they flow, and which voltage pulls the floating terminal below
# 0 V then? (Hint: the high terminal is at 0 V during the off-time.)

# %% [markdown]
# ## 6. The energy balance closes
#
# The kernel integrates the energies in closed form per interval. What the DC link
# delivers must reappear as copper loss, friction loss, load work and the change of the
# kinetic and the magnetic energy.

# %%
en = run.energy
for key in ("dc", "copper", "friction", "load", "kinetic", "magnetic", "residual"):
    print(f"{key:10s} {en[key] * 1e3:10.4f} mJ")
rel_residual = abs(en["residual"]) / en["dc"]
print(f"residual: {100 * rel_residual:.4f} % of the DC-link energy")
assert rel_residual < 1e-3
plots.energy_bars(run)

# %% [markdown]
# ## 7. Reference figures
#
# Any correct plant reproduces these closed-form figures of the default motor at 12 V.
#
# * Locked rotor, full duty: two phases in series, `I = Vdc / (2R)`, reached with the
#   electrical time constant `tau_e = Ls/R`, and the starting torque `2 ke I` (section 3).
# * No load, full duty: in steady state `Vdc = 2 R I + 2 ke omega` and `2 ke I = B omega`,
#   so `omega_0 = Vdc / (2 ke + R B / ke)`.

# %%
locked = run_open_loop(duty=1.0, locked_rotor=True, duration=0.005, dt_out=1e-6)
I_lr = E["locked_rotor_current"]["value"]  # A
i_line = np.max(np.abs(np.stack([locked.ia, locked.ib, locked.ic])), axis=0)  # A
i_at_tau = np.interp(motor.tau_e, locked.t, i_line)
print(f"locked-rotor current {locked.stats['current_peak']:.4f} A (Vdc/2R = {I_lr:.4f} A)")
print(
    f"current at t = tau_e = {motor.tau_e * 1e6:.1f} us: {i_at_tau / I_lr:.4f} of final "
    f"(1 - 1/e = {1 - math.exp(-1):.4f})"
)
print(
    f"locked-rotor torque {locked.stats['torque_mean'] * 1e3:.3f} mN m "
    f"(2 ke I = {2 * motor.ke * I_lr * 1e3:.3f} mN m)"
)

# %%
no_load = run_open_loop(duty=1.0, duration=0.02 if QUICK else 0.05)
w0 = E["no_load_speed"]["value"]  # rad/s
print(
    f"no-load speed {no_load.stats['speed_mean']:.2f} rad/s (formula {w0:.2f} rad/s, "
    f"{w0 * 60 / (2 * math.pi):.0f} rpm)"
)
print(
    f"tau_e = Ls/R = {motor.tau_e * 1e6:.1f} us, "
    f"tau_em = J 2R/(2 ke)^2 = {motor.tau_em() * 1e3:.3f} ms"
)

# %%
# Checks: locked-rotor current 1.071 A, its rise with tau_e = 164 us, the starting
# torque 2 ke I, the no-load speed 127.6 rad/s within 0.1 %.
assert math.isclose(locked.stats["current_peak"], 1.0714, rel_tol=1e-3)
assert math.isclose(I_lr, 1.0714, rel_tol=1e-4)
assert abs(i_at_tau / I_lr - (1 - math.exp(-1))) < 0.01
assert math.isclose(locked.stats["torque_mean"], 2 * motor.ke * I_lr, rel_tol=1e-3)
assert math.isclose(no_load.stats["speed_mean"], 127.6, rel_tol=1e-3)
assert math.isclose(motor.tau_e, 164e-6, rel_tol=2e-3)
assert math.isclose(motor.tau_em(), 0.61e-3, rel_tol=0.01)

# %% [markdown]
# ## 8. Light load: the duty-averaged model is wrong, and why
#
# At duty 0.15 without load, a duty-averaged inverter applies 15 % of `Vdc` and the
# motor runs at 15 % of the no-load speed. The switching model disagrees by a factor
# of about five.

# %%
T_ll = 0.3 if QUICK else 1.0  # s: the speed creeps up slowly at light load
light_sw = run_open_loop(duty=0.15, duration=T_ll)
light_av = run_open_loop(duty=0.15, duration=T_ll, inverter="average")
w_sw, w_av = light_sw.stats["speed_mean"], light_av.stats["speed_mean"]
print(
    f"duty 0.15, no load: switching {w_sw:.1f} rad/s, averaged {w_av:.2f} rad/s, "
    f"0.15 x no-load speed {0.15 * w0:.2f} rad/s"
)
plots.speed(
    [light_sw, light_av],
    labels=["switching inverter", "duty-averaged inverter"],
    references={"0.15 x no-load speed": 0.15 * w0, "no-load speed (full duty)": w0},
)

# %% [markdown]
# Zoom into the switching run at its final speed (a short restart from its last state,
# sampled every microsecond):

# %%
zoom = run_open_loop(
    duty=0.15,
    duration=0.004,
    omega0=float(light_sw.omega[-1]),
    theta0=float(light_sw.theta_m[-1]),
    dt_out=1e-6,
    stats_from=0.0,
)
plots.terminal_voltages(zoom, (0.001, 0.0012))

# %% [markdown]
# The current needed to overcome friction alone is a few milliamperes, so in each PWM
# period it rises while the high switch is on, decays through the lower diode after it
# turns off, and reaches **zero** long before the next period: discontinuous conduction
# (DCM). From then on no switch and no diode conducts in the high phase, and its terminal
# floats at its back-EMF plus the star-point voltage (about 10 V here), not at 0 V. The
# winding thus sees, on average, far more than `0.15 Vdc`, and the motor accelerates
# until the line-to-line back-EMF nearly matches the peak voltage. The averaged model
# assumes the terminal follows the switch, i.e. continuous conduction, and misses this.
# The effect is real: it is why open-loop duty is a poor speed command at light load,
# and why the speed loop of lecture 3 must work on the switching model.

# %%
kz = np.arange(zoom.t.size)
sz = zoom.sector.astype(int)
V = np.stack([zoom.va, zoom.vb, zoom.vc])  # V
v_ll = V[np.asarray(HIGH)[sz], kz] - V[np.asarray(LOW)[sz], kz]  # high minus low terminal
I = np.stack([zoom.ia, zoom.ib, zoom.ic])
dcm = np.all(np.abs(I) < 1e-12, axis=0)
print(
    f"all currents zero in {100 * dcm.mean():.0f} % of the time; mean high-low terminal "
    f"voltage {v_ll.mean():.2f} V against 0.15 Vdc = {0.15 * drive.Vdc:.2f} V"
)

# %%
# Checks: the switching model runs more than 3 times faster than the averaged one; the
# averaged one is at duty x no-load speed within 1 %; the switching one is in DCM most
# of the time and its windings see more than 3 times 0.15 Vdc on average.
assert w_sw > 3 * w_av
assert math.isclose(w_av, 0.15 * w0, rel_tol=0.01)
assert dcm.mean() > 0.5
assert v_ll.mean() > 3 * 0.15 * drive.Vdc

# %% [markdown]
# *Study question.* Would a small load torque (say 10 mN m) bring the two models back
# together? Predict first, then try it with `run_open_loop(..., load_torque=0.01)`.

# %% [markdown]
# ## 9. Forward Euler against the exact (ZOH) discretisation
#
# The paper discretises with `A_d = I + Ts A`, `B_d = Ts B`: forward Euler. On the
# current rows the eigenvalue `-R/Ls` maps to `1 - Ts R/Ls`, inside the unit circle only
# for `Ts < 2 Ls/R`. The zero-order-hold discretisation `A_d = exp(A Ts)` maps it to
# `exp(-Ts R/Ls)`, always inside, and is exact at the samples for a held input.

# %%
lim = ss.euler_stability_limit(motor)
show("euler_stability_limit")
show("Ts")
show("current_decay_rel_error")
show("current_step_max_error_euler")
plots.euler_vs_zoh(motor, drive)

# %%
# Checks: Euler is stable just below 2 Ls/R and unstable just above; ZOH is stable at
# any step; at the paper's Ts = 50 us Euler is stable but off by more than 5 % already.
A4 = A_co[:4, :4]
assert ss.spectral_radius(A4, 0.95 * lim, "euler") < 1
assert ss.spectral_radius(A4, 1.05 * lim, "euler") > 1
assert np.all(ss.spectral_radius(A4, np.array([1.05, 2.0, 5.0]) * lim, "zoh") < 1)
assert E["current_step_max_error_euler"]["value"] > 0.05
print(
    f"Euler limit 2 Ls/R = {lim * 1e6:.1f} us; spectral radius at 1.05 x limit: "
    f"Euler {ss.spectral_radius(A4, 1.05 * lim, 'euler'):.3f}, "
    f"ZOH {ss.spectral_radius(A4, 1.05 * lim, 'zoh'):.3f}"
)

# %% [markdown]
# *Study question.* The course's simulation kernel uses neither: it solves each
# interval between switching events in closed form. Why would a fixed-step Euler
# simulation at 50 µs misrepresent the 20 kHz current ripple, however stable it is?

# %% [markdown]
# ## 10. Summary
#
# * The corrected model: `A[omega, theta] = 0`, `A[theta, omega] = +p` with `p = 7` pole
#   pairs, `Ls` on the current rows, `B` 5x4, torque `ke sum f_x i_x`, `kt = ke`.
# * Reference figures of the default motor at 12 V: 1.071 A locked, 127.6 rad/s no-load,
#   `tau_e` = 164 µs, `tau_em` = 0.61 ms; the energy balance closes.
# * Six-step has a floating phase, diode freewheeling after each commutation and a
#   torque dip with it; at light load it conducts discontinuously, which a duty-averaged
#   model cannot show.
# * Forward Euler needs `Ts < 2 Ls/R` and is inaccurate well before; ZOH is exact.
#
# ## Exercise: the other reading of ke
#
# Suppose Table I's 0.047 V s/rad is the *line-to-line* back-EMF constant, as the
# motor's published KV suggests.
#
# 1. In the cell below, set `ex_motor` to the motor with that reading (per-phase `ke`
#    is what `MotorPars` takes).
# 2. Predict its six-step no-load speed at full duty and 12 V from the steady-state
#    circuit equations, and put your number (rad/s) in `my_prediction`.
#
# The check below simulates your motor and passes when your prediction is within 1 % of
# the simulated speed.

# %%
# modify here: the motor with ke read as line-to-line, and your prediction (rad/s)
ex_motor = MotorPars()
my_prediction = None

# %%
if my_prediction is None:
    print(
        "Exercise not attempted yet: set ex_motor and my_prediction above. Hint: two "
        "phases in series see the line-to-line back-EMF; at no load the torque only "
        "balances friction."
    )
else:
    assert ex_motor.ke != MotorPars().ke, "ex_motor still has the paper's per-phase ke"
    ex_run = run_open_loop(duty=1.0, duration=0.05, motor=ex_motor)
    w_ex = ex_run.stats["speed_mean"]
    print(f"simulated no-load speed {w_ex:.2f} rad/s, your prediction {my_prediction:.2f} rad/s")
    assert abs(my_prediction - w_ex) <= 0.01 * w_ex, "more than 1 % off the simulation"
    print("Check passed.")
