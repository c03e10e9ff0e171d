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
# # Lecture 1 — The motor model
#
# **Aim.** Write the phase equations of the paper's gimbal motor (GBM2804H-100T), a
# star-connected BLDC motor without a neutral wire, and solve them with sympy in the
# cells: eliminate the floating star-point voltage with `i_a + i_b + i_c = 0`, take the
# Jacobian and read off `A` and `B`. Then set the derived matrices against the paper's
# printed eqs. 6-7 and Table I, and turn each inconsistency (the missing `omega` in the
# back-EMF, a spring that is not there, half the pole pairs, `L` for `L - M`, a 5x5 `B`)
# into a number or a simulation. The lecture ends with the back-EMF shapes, the Hall
# sectors and the six-step commutation table, and with the package's simulation checked
# against the derivation.
#
# ## Learning goals
# After this lecture you can
#
# 1. write the phase-variable model of a star-connected BLDC motor (voltage, back-EMF,
#    torque, motion) and say what each parameter means and in which unit;
# 2. eliminate the star-point voltage of a motor without neutral wire and derive `A` and
#    `B` with sympy;
# 3. spot the errata of the paper's eqs. 2, 4, 6 and 7 and show each as a number;
# 4. explain why the torque is `ke sum f_x i_x` and not `sum e_x i_x / omega`;
# 5. read the six-step commutation table off the back-EMF shapes and the Hall sectors;
# 6. check a simulation against closed-form reference figures (locked rotor, no load).
#
# **Time:** about 45 minutes.

# %%
import math
import os

import numpy as np
import sympy as sp
from IPython.display import Markdown, Math, display

from bldc_course import TABLE_I, DrivePars, MotorPars, paper_text_drive, plant, plots, widgets
from bldc_course import statespace as ss
from bldc_course.display import show_code
from bldc_course.inverter import HIGH, LOW, star_point
from bldc_course.params import field_units
from bldc_course.simulate import run_open_loop

# Under test (BLDC_COURSE_TEST=1) the heavy runs are shortened; every code path still runs.
QUICK = os.environ.get("BLDC_COURSE_TEST") == "1"

motor = MotorPars()  # the paper's motor, with the fixes this lecture explains
drive = DrivePars()  # 12 V, 20 kHz


def show_eqs(*eqs):
    """Display sympy expressions or equations one per line, rendered as LaTeX."""
    for eq in eqs:
        display(Math(sp.latex(eq)))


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
# Three entries of Table I raise questions before any equation is written:
#
# * **7 poles.** An odd number of poles does not exist; the 14-magnet rotor has 7 pole
#   *pairs*. Eq. 4's `P/2 = 3.5` is half the physical electrical-to-mechanical ratio.
# * **12 V or 18 V.** Table I says 12 V, the text 18 V; speeds scale with it.
# * **kt against ke.** Section 2 derives `Te = ke sum f_x i_x`: the per-phase torque
#   constant *is* `ke`, and with two phases conducting (six-step) the torque per ampere of
#   line current is `2 ke = 0.094 N m/A`. Table I's `kt = 0.07 N m/A` is neither. It is
#   `3/2 ke = 0.0705 N m/A` to within 1 %: the constant of a sinusoidal drive in
#   amplitude-invariant d-q quantities, `Te = (3/2) ke i_q` (lecture 7). The model uses
#   `ke` only, which keeps it energy-consistent for either drive.

# %%
kt_six_step = 2 * motor.ke  # N m/A, two phases in series
kt_dq = 1.5 * motor.ke  # N m/A, FOC in amplitude-invariant d-q quantities
print(f"Table I kt = {TABLE_I['kt']} N m/A")
print(f"2 ke       = {kt_six_step:.4f} N m/A  (ratio {TABLE_I['kt'] / kt_six_step:.3f})")
print(f"3/2 ke     = {kt_dq:.4f} N m/A  (ratio {TABLE_I['kt'] / kt_dq:.4f})")
print(f"P/2 with P = {TABLE_I['P']} poles: {TABLE_I['P'] / 2} (the motor has p = {motor.p} pairs)")
# Checks: Table I's kt is far (> 20 %) from six-step's 2 ke and within 1 % of 3/2 ke;
# the printed P/2 is not an integer.
assert abs(TABLE_I["kt"] / kt_six_step - 1) > 0.2
assert abs(TABLE_I["kt"] / kt_dq - 1) < 0.01
assert TABLE_I["P"] / 2 != int(TABLE_I["P"] / 2) and motor.p == 7

# %% [markdown]
# ## 2. The phase equations with a floating star point
#
# Each phase is a resistance `R`, a self-inductance `L` coupled to the other two phases
# by the mutual inductance `M`, and a back-EMF `e_x` in series (the paper's eq. 1). The
# inverter sets the **terminal** voltages `v_aN, v_bN, v_cN`, measured from the DC-link
# minus rail. The three phases meet in the star point at the voltage `v_n`, which no
# wire holds: it floats wherever the currents put it. Written out:
#
#     v_xN = R i_x + L di_x/dt + M (di_y/dt + di_z/dt) + e_x + v_n
#
# Everything below is sympy in the cells: change a line and re-run to see what follows.

# %%
R, L, M, ke, J, Bf, p = sp.symbols("R L M k_e J B p", positive=True)
fa, fb, fc = sp.symbols("f_a f_b f_c", real=True)  # back-EMF shapes, frozen at theta_e
ia, ib, ic, w, th = sp.symbols(r"i_a i_b i_c \omega \theta_e", real=True)
vaN, vbN, vcN, vn, TL = sp.symbols("v_{aN} v_{bN} v_{cN} v_n T_L", real=True)
dia, dib, dic = sp.symbols(r"\dot{i}_a \dot{i}_b \dot{i}_c", real=True)
i_s, di_s, f_s, vN_s = (ia, ib, ic), (dia, dib, dic), (fa, fb, fc), (vaN, vbN, vcN)

# the paper's eq. 1: inductance matrix with self L and mutual M
L_mat = sp.Matrix([[L, M, M], [M, L, M], [M, M, L]])
flux_rate = L_mat * sp.Matrix(di_s)
show_eqs(sp.Eq(sp.Symbol(r"L \, \dot{i}"), flux_rate, evaluate=False))

# %% [markdown]
# No neutral wire: `i_a + i_b + i_c = 0` at every instant, so also
# `di_a/dt + di_b/dt + di_c/dt = 0`. Substituting `di_c/dt = -di_a/dt - di_b/dt` turns
# the coupled inductances into one effective inductance per phase, `Ls = L - M`:

# %%
no_neutral = {dic: -dia - dib}
print("phase a's flux rate with the constraint:")
show_eqs(sp.factor(flux_rate[0].subs(no_neutral)))
assert sp.simplify(flux_rate[0].subs(no_neutral) - (L - M) * dia) == 0
Ls = L - M  # the effective phase inductance: the printed 0.92 mH is used as Ls

# %% [markdown]
# The back-EMF is proportional to the speed: `e_x = ke omega f_x(theta_e)` with the
# normalised shapes `f_x` (section 5). Four unknowns, `di_a/dt, di_b/dt, di_c/dt` and
# `v_n`, and four equations: the three phase equations and the constraint. sympy solves
# them; `v_n` comes out as the mean of the terminal voltages minus the mean back-EMF
# (the `R` term drops with `i_a + i_b + i_c = 0`).

# %%
emf = [ke * w * f for f in f_s]
phase_eqs = [
    sp.Eq(v, R * i + Ls * di + e + vn) for v, i, di, e in zip(vN_s, i_s, di_s, emf, strict=True)
]
constraint = sp.Eq(dia + dib + dic, 0)
sol = sp.solve([*phase_eqs, constraint], [dia, dib, dic, vn], dict=True)[0]
on_constraint = {ic: -ia - ib}  # i_a + i_b + i_c = 0
vn_sol = sp.simplify(sol[vn].subs(on_constraint))
show_eqs(*phase_eqs, sp.Eq(vn, vn_sol))
# Check: the star point is the mean terminal voltage minus the mean back-EMF.
assert sp.simplify(vn_sol - (sum(vN_s) - sum(emf)) / 3) == 0

# %% [markdown]
# The torque of eq. 2 is the electrical power the back-EMFs convert, divided by the
# speed. Substituting the back-EMF, `omega` cancels: the *shape form*
# `Te = ke sum f_x i_x` is defined at standstill too, where eq. 2 is `0/0`. With eq. 3
# (motion) and eq. 4 (`dtheta_e/dt = p omega`, `p` pole pairs) the model is complete.

# %%
power = sum(e * i for e, i in zip(emf, i_s, strict=True))  # W, converted by the back-EMFs
Te_eq2 = sp.Mul(power, 1 / w, evaluate=False)  # eq. 2, kept unsimplified for display
Te = sp.factor(sp.cancel(Te_eq2))
show_eqs(sp.Eq(sp.Symbol("T_e"), Te_eq2), sp.Eq(sp.Symbol("T_e"), Te))
assert sp.expand(Te - ke * (fa * ia + fb * ib + fc * ic)) == 0

# %% [markdown]
# The state vector is the paper's, `x = [i_a, i_b, i_c, omega, theta_e]`; the input is
# now what an inverter really sets, `u = [v_aN, v_bN, v_cN, T_L]`. The current rows use
# the star point just found (in which `v_n` is a function of the inputs and the state).
# With the shapes `f_x` frozen, the right-hand side is linear, and its Jacobians are `A`
# and `B` exactly.

# %%
x = sp.Matrix([ia, ib, ic, w, th])
u = sp.Matrix([vaN, vbN, vcN, TL])
# di_x/dt = (v_xN - v_n - R i_x - e_x) / Ls with the star point just found
di_sol = [
    sp.simplify((v - vn_sol - R * i - e) / Ls) for v, i, e in zip(vN_s, i_s, emf, strict=True)
]
rhs = sp.Matrix([*di_sol, (Te - Bf * w - TL) / J, p * w])
A = rhs.jacobian(x)
B = rhs.jacobian(u)
display(Math(r"A = " + sp.latex(A)))
display(Math(r"B = " + sp.latex(B)))

# %%
# Checks: the model is exactly A x + B u at frozen shapes; the solved current rows agree
# with sympy's own solution on the constraint; the currents keep summing to zero (the
# current rows of A sum to zero in the omega column, those of B in every column).
assert sp.simplify(rhs - (A * x + B * u)) == sp.zeros(5, 1)
for d, expr in zip(di_s, di_sol, strict=True):
    assert sp.simplify((sol[d] - expr).subs(on_constraint)) == 0
assert sp.simplify(sum(A[k, 3] for k in range(3))) == 0
assert all(sp.simplify(sum(B[k, j] for k in range(3))) == 0 for j in range(4))

# %% [markdown]
# Read `B`: a terminal voltage acts on its own phase with `2/(3 Ls)` and on the other two
# with `-1/(3 Ls)`. Raising all three terminals together (a common-mode voltage) only
# lifts the star point and drives no current. Read `A`: the speed drives each current
# through `f_x` minus the *mean* shape, the star point taking the mean back-EMF.
#
# "Frozen" hides one thing: `f_x` depends on `theta_e`, so the true Jacobian has a
# `theta_e` column (`-ke omega f_x'/Ls` in the current rows, `ke sum f_x' i_x / J` in
# the omega row) that eqs. 6-7 and this `A` drop. Lecture 3 removes the dependence
# differently: it averages the model over a sector before linearising it.

# %% [markdown]
# ## 3. The package's phase model, checked against the derivation
#
# The course's simulation kernel does not step these equations with a fixed step. Between
# two events (a PWM edge, a Hall commutation, a diode current reaching zero) the legs'
# state is fixed, and each current is a first-order exponential towards `u_x / R`, where
# `u_x = v_xN - v_n - e_x` is held. The star point is the formula derived above, over the
# phases that conduct (`bldc_course/inverter.py`). Below it, the closed-form interval
# (`bldc_course/plant.py`): currents first, then the torque and the mechanics, solved
# exactly for the exponential torque.

# %%
show_code(star_point.py_func)
show_code(plant.advance.py_func)
show_code(plant.exponential_currents.py_func)

# %% [markdown]
# To compare, take the package's state derivative by advancing a tiny interval
# `h = 0.1 ns` from a state with all three legs driven, and the derived `rhs` evaluated
# numerically (`sympy.lambdify`). Both must agree at any state and any terminal voltages.
# The first call compiles the numba functions it uses (a few seconds; the whole
# simulation kernel, first run in section 6, compiles once in about 30-60 s).

# %%
H_FD = 1e-10  # s: the interval of the numerical derivative


def package_rhs(state, v_terminal, mot=motor, load=0.0):
    """dx/dt of the package's phase model (all three legs driven), by a 0.1 ns interval.

    state = [i_a, i_b, i_c, omega, theta_e] (A, A, A, rad/s, rad); v_terminal (V) from
    the minus rail; load torque in N m.
    """
    i0 = tuple(float(v) for v in state[:3])
    w0, th0 = float(state[3]), float(state[4])
    f = tuple(float(v) for v in plant.back_emf_shape(th0, mot.emf_shape))
    e = tuple(mot.ke * w0 * fx for fx in f)
    v = tuple(float(vx) for vx in v_terminal)
    v_n = star_point(v, e, (1, 1, 1))
    u_drive = tuple(v[k] - v_n - e[k] for k in range(3))
    beta, lam = mot.B / mot.J, mot.R / mot.Ls
    pars = (mot.ke, 1.0 / mot.R, 1.0 / mot.J, beta, lam, 1.0 / (beta - lam), False)
    E = math.exp(-H_FD * lam)
    a, b, _, _, _, _, w1, _ = plant.advance(i0, w0, u_drive, f, float(load), H_FD, E, pars)
    i1 = plant.currents_at(a, b, E)
    return np.array([*((i1[k] - i0[k]) / H_FD for k in range(3)), (w1 - w0) / H_FD, mot.p * w0])


values = {R: motor.R, L: motor.Ls, M: 0.0, ke: motor.ke, J: motor.J, Bf: motor.B, p: motor.p}
rhs_num = sp.lambdify((x, u, f_s), rhs.subs(values), "numpy")

rng = np.random.default_rng(1)
for _ in range(4):
    i_ab = rng.uniform(-0.5, 0.5, 2)
    state = np.array([i_ab[0], i_ab[1], -i_ab.sum(), rng.uniform(-100, 100), rng.uniform(0, 7)])
    v_t = rng.uniform(0.0, drive.Vdc, 3)
    f_now = plant.back_emf_shape(state[4])
    derived = np.asarray(rhs_num(state, [*v_t, 0.0], f_now), dtype=float).ravel()
    print(np.array2string(derived, precision=1), "derived")
    print(np.array2string(package_rhs(state, v_t), precision=1), "package")
    np.testing.assert_allclose(package_rhs(state, v_t), derived, rtol=1e-4, atol=1e-3)

# %% [markdown]
# The agreement to the fourth digit (the 0.1 ns interval's truncation) says the kernel
# integrates the model just derived. A wrong star point, `L` in place of `L - M`, or a
# torque with `e_x/omega` would break the assert above.

# %% [markdown]
# ## 4. The paper's A and B beside the derived ones
#
# The paper writes the model in the **phase** voltages `V_x = v_xN - v_n`, measured from
# the star point, as if `v_n` were known. In that convention `V_x` is the input and the
# star point drops out of the current rows. The same Jacobian, in the paper's input:

# %%
Va, Vb, Vc = sp.symbols("V_a V_b V_c", real=True)
V_s = (Va, Vb, Vc)
rhs_ph = sp.Matrix(
    [*[(V - R * i - e) / Ls for V, i, e in zip(V_s, i_s, emf, strict=True)], rhs[3], rhs[4]]
)
A_ph = rhs_ph.jacobian(x)
B_ph = rhs_ph.jacobian(sp.Matrix([Va, Vb, Vc, TL]))

P, Lp = sp.symbols("P L", positive=True)  # the paper's poles and its printed L
A_printed = sp.Matrix(
    [
        [-R / Lp, 0, 0, -ke * fa / Lp, 0],
        [0, -R / Lp, 0, -ke * fb / Lp, 0],
        [0, 0, -R / Lp, -ke * fc / Lp, 0],
        [ke * fa / J, ke * fb / J, ke * fc / J, -Bf / J, P / 2],
        [0, 0, 0, -P / 2, 0],
    ]
)
B_printed = sp.Matrix(
    [
        [1 / Lp, 0, 0, 0, 0],
        [0, 1 / Lp, 0, 0, 0],
        [0, 0, 1 / Lp, 0, 0],
        [0, 0, 0, -1 / J, 0],
        [0, 0, 0, 0, 0],
    ]
)
display(Math(r"A_\mathrm{derived} = " + sp.latex(A_ph)))
display(Math(r"A_\mathrm{printed} = " + sp.latex(A_printed)))

# %% [markdown]
# Read the printed symbols as eqs. 1 and 4 define them (`P = 2 p` poles, the printed `L`
# as `L - M`): what is left of `A - A_printed` are the errata proper.

# %%
paper_reading = {P: 2 * p, Lp: L - M}
A_diff = sp.simplify(A_ph - A_printed.subs(paper_reading))
B_diff = sp.simplify(B_ph - B_printed[:, :4].subs(paper_reading))
display(Math(r"\left(A - A_\mathrm{printed}\right)_{P = 2p,\ L \to L - M} = " + sp.latex(A_diff)))
nonzero = {(i, j) for i in range(5) for j in range(5) if A_diff[i, j] != 0}
print("remaining errata of A at (row, column):", sorted(nonzero))
assert nonzero == {(3, 4), (4, 3)} and B_diff == sp.zeros(5, 4)

# %%
# Check: the derived (phase-voltage) A, B and the printed ones, evaluated numerically, are
# the package's ss.paper_matrices, corrected and printed, at several angles, both shapes.
for shape in ("trapezoidal", "sinusoidal"):
    m_shape = motor.replace(emf_shape=shape)
    for th_val in (0.0, 0.3, math.pi / 3, 2.0, 3.5, 5.9):
        num = {**values, **dict(zip(f_s, map(float, plant.back_emf_shape(th_val, shape)),
                                    strict=True))}  # fmt: skip
        A_c, B_c = ss.paper_matrices(m_shape, th_val, printed=False)
        A_p, B_p = ss.paper_matrices(m_shape, th_val, printed=True)
        num_p = {**num, Lp: motor.Ls, P: TABLE_I["P"]}
        for sym_m, pkg in ((A_ph.subs(num), A_c), (B_ph.subs(num), B_c),
                           (A_printed.subs(num_p), A_p), (B_printed.subs(num_p), B_p)):  # fmt: skip
            np.testing.assert_allclose(np.array(sym_m, dtype=float), pkg, rtol=1e-12, atol=1e-9)

# %% [markdown]
# ### Erratum 1: `e = k_e f(theta)` — the speed is missing
#
# The text under eq. 2 defines the back-EMF as `e = k_e f(theta)`. With `ke` in V s/rad
# that is not even a voltage, and it makes a motor at rest generate `ke f` volts. Put
# the printed definition into the derivation and see what `A` it gives: the omega column
# of the current rows vanishes, while the printed eq. 6 has `-ke f_x / L` there. The
# paper's own matrix thus uses `e = ke omega f(theta)`, the definition used here.

# %%
emf_text = [ke * f for f in f_s]  # the printed e = k_e f(theta)
rhs_text = sp.Matrix([(V - R * i - e) / Ls for V, i, e in zip(V_s, i_s, emf_text, strict=True)])
A_text = rhs_text.jacobian(x)
show_eqs(sp.Eq(sp.Symbol(r"\partial \dot{i}_a / \partial \omega"), A_text[0, 3]))
e_at_rest = motor.ke * plant.back_emf_shape(1.0)  # "V": ke f(theta) with no speed in it
print("back-EMF of a rotor AT REST at theta_e = 1 rad, printed definition:", e_at_rest.round(4))
assert A_text[0, 3] == 0 and A_printed[0, 3] != 0  # the printed A contradicts its text
assert sp.simplify(A_ph[0, 3] - A_printed[0, 3].subs(paper_reading)) == 0

# %% [markdown]
# ### Erratum 2: a spring that is not there (`A[omega, theta] = P/2`)
#
# The printed omega row has `+P/2` in the theta column: a torque proportional to the
# angle, a torsion spring. Its mechanical block `[[-B/J, P/2], [-P/2, 0]]` is an
# oscillator. A rotor at rest at `theta_e = 1 rad`, with no voltage and no load, must stay
# at rest; simulate both forms with the paper's own step (forward Euler at
# `Ts = 1/f_pwm`, `ss.simulate_statespace`):

# %%
A_pr_num, B_pr_num = ss.paper_matrices(motor, math.pi / 3, printed=True)
A_co_num, B_co_num = ss.paper_matrices(motor, math.pi / 3, printed=False)
eig_mech = np.linalg.eigvals(A_pr_num[3:, 3:])
print(f"printed mechanical block: eigenvalues {np.round(eig_mech, 4)} 1/s, "
      f"a swing of period {2 * math.pi / abs(eig_mech.imag).max():.3f} s")  # fmt: skip
T_ss = 0.25 if QUICK else 1.0  # simulated time (s)
n_ss = int(round(T_ss / drive.T_pwm))
x0 = [0.0, 0.0, 0.0, 0.0, 1.0]  # at rest, theta_e = 1 rad
x_printed = ss.simulate_statespace(motor, x0, [0, 0, 0, 0], drive.T_pwm, n_ss, printed=True)
x_correct = ss.simulate_statespace(motor, x0, [0, 0, 0, 0], drive.T_pwm, n_ss, printed=False)
plots.statespace_states(
    {"printed eqs. 6-7": x_printed, "corrected": x_correct},
    drive.T_pwm,
    states=("omega", "theta_e"),
    title="Rotor at rest, no voltage, no load: forward Euler at Ts = 50 us",
)

# %%
# Checks: the printed block oscillates; the corrected model stays exactly at rest, the
# printed one turns with no input.
assert np.all(np.abs(eig_mech.imag) > 3.0)  # 1/s: about P/2
assert np.all(x_correct[:, 3] == 0.0) and np.all(x_correct[:, 4] == 1.0)
assert abs(x_printed[-1, 3]) > 1e-3  # rad/s

# %% [markdown]
# ### Erratum 3: `A[theta, omega] = -P/2` — wrong sign, half the pole pairs
#
# Eq. 4 says `dtheta_e/dt = (P/2) omega` with `P` the number of poles, yet eq. 6 prints
# `-P/2`, and Table I's `P = 7` counts pole pairs. A rotor turning forward would see its
# electrical angle run backwards at half the rate, and the commutation would follow it.

# %%
ratio = A_pr_num[4, 3] / A_co_num[4, 3]
print(f"printed A[theta, omega] = {A_pr_num[4, 3]:g}, physical p = {A_co_num[4, 3]:g}: "
      f"ratio {ratio:g}")  # fmt: skip
assert ratio == -0.5

# %% [markdown]
# ### Erratum 4: `L` where eq. 1 has `L - M`, and a 5x5 `B`
#
# Eq. 1 has `L - M` but eqs. 6-7 print `L`; the paper gives no `M`, so the course uses
# the printed 0.92 mH as `Ls = L - M` and the numbers coincide. The input
# `u = [V_a, V_b, V_c, T_L]` has four entries, so `B` is 5x4 (`-1/J` on `T_L`); the
# printed `B` is 5x5 with a zero fifth column, and `B u` does not even multiply.

# %%
u4 = np.array([6.0, -6.0, 0.0, 0.01])  # V, V, V, N m
try:
    B_pr_num @ u4
except ValueError as err:
    print("B_printed @ u fails:", err)
assert B_pr_num.shape == (5, 5) and B_co_num.shape == (5, 4)
assert B_co_num[3, 3] == -1.0 / motor.J

# %% [markdown]
# ### Erratum 5: eq. 2 is `0/0` at standstill
#
# At a locked rotor with the locked-rotor current `I = Vdc/(2R)` through phases a and b,
# eq. 2 divides zero power by zero speed; the shape form gives the starting torque
# `ke (f_a - f_b) I = 2 ke I` at `theta_e = 60°` (section 6 checks it by simulation).

# %%
I_lr = drive.Vdc / (2 * motor.R)  # A
at_standstill = {ia: I_lr, ib: -I_lr, ic: 0, fa: 1, fb: -1, fc: 0, ke: motor.ke}
power_at_rest = sum(e * i for e, i in zip(emf, i_s, strict=True)).subs(at_standstill).subs(w, 0)
Te_eq2_at_rest = power_at_rest / sp.Integer(0)  # eq. 2 evaluated as printed: power / omega
print("eq. 2 at omega = 0:", power_at_rest, "W / 0 rad/s =", Te_eq2_at_rest)
T_start = float(Te.subs(at_standstill))
print(f"shape form: {T_start * 1e3:.2f} mN m (2 ke I = {2 * motor.ke * I_lr * 1e3:.2f} mN m)")
assert Te_eq2_at_rest is sp.nan
assert math.isclose(T_start, 2 * motor.ke * I_lr, rel_tol=1e-12)

# %% [markdown]
# The sixth point, forward Euler `A_d = I + Ts A` (eq. 5), belongs to the power stage
# and has its section in lecture 2.
#
# *Study question.* The printed `A` has an eigenvalue near `-0.0074 1/s` where the
# corrected one has exactly 0. What does an eigenvalue 0 of `A` mean physically for
# `theta_e`, and why must every correct model of a free rotor have one?

# %% [markdown]
# ## 5. Back-EMF shapes, Hall sectors and the six-step table
#
# The trapezoid `f_a` has flat tops 120 electrical degrees wide; `f_b` lags it by 120°,
# `f_c` leads it by 120°. Three Hall sensors split the electrical period into six 60°
# sectors (sector 0 is `[30°, 90°)`). In each sector six-step drives current into the
# phase whose back-EMF is flat at `+1` (high side) and out of the phase flat at `-1` (low
# side); the third phase, on its ramp, floats. Then the torque
# `ke (f_high - f_low) I = 2 ke I` is flat across the sector.

# %%
plots.back_emf_shapes("trapezoidal")

# %%
# Check: at the middle of every sector the high phase sits at +1, the low phase at -1 and
# the floating phase crosses zero.
print("sector: high, low, floating phase")
for sector in range(6):
    mid = math.radians(60.0 + 60.0 * sector)
    f = plant.back_emf_shape(mid, "trapezoidal")
    hi, lo = HIGH[sector], LOW[sector]
    fl = 3 - hi - lo
    assert math.isclose(f[hi], 1.0) and math.isclose(f[lo], -1.0) and abs(f[fl]) < 1e-12
    print(f"  {sector}: {'abc'[hi]}, {'abc'[lo]}, {'abc'[fl]}")

# %% [markdown]
# Dial the rotor angle and the current in the panel below: it shows where the angle
# sits on the shapes, which Hall sector it is in, and what each phase contributes to the
# torque `ke f_x i_x` with the six-step currents of that sector (`+I` into the high
# phase, `-I` in the low one). With the trapezoid the total is `2 ke I` everywhere; switch
# to the sinusoidal shape (a PMSM, for the FOC lectures) and the same currents give a
# torque that ripples with the angle.

# %%
emf_panel = widgets.motor_model_panel(motor=motor, theta_e_deg=75.0, current=0.5)
emf_panel

# %%
# Check: the panel's torque is 2 ke I with the trapezoid anywhere in a sector, and ripples
# with the sine shape: sqrt(3) ke I mid-sector, 1.5 ke I at a boundary (13 % less).
for deg in (35.0, 60.0, 89.0, 200.0):
    s = emf_panel.set(theta_e_deg=deg, shape="trapezoidal")
    assert math.isclose(s["torque"], 2 * motor.ke * 0.5, rel_tol=1e-9), s
s = emf_panel.set(theta_e_deg=60.0, shape="sinusoidal")
assert math.isclose(s["torque"], math.sqrt(3) * motor.ke * 0.5, rel_tol=1e-9), s
s = emf_panel.set(theta_e_deg=30.0 + 1e-6, shape="sinusoidal")
assert math.isclose(s["torque"], 1.5 * motor.ke * 0.5, rel_tol=1e-5), s
_ = emf_panel.set(theta_e_deg=75.0, shape="trapezoidal")  # back to the start

# %% [markdown]
# ## 6. The first simulations: closed-form reference figures
#
# Now the whole model with the real power stage, from the package's kernel. **The first
# simulation compiles the kernel (about 30-60 s, once); it is cached after that**, so
# every later run takes milliseconds to seconds.
#
# Any correct plant reproduces these closed-form figures of the default motor at 12 V,
# full duty (the high switch always on, so no PWM):
#
# * Locked rotor: two phases in series, `I = Vdc / (2R)`, reached with the electrical
#   time constant `tau_e = Ls/R`, and the starting torque `2 ke I` (erratum 5).
# * No load: in steady state `Vdc = 2 R I + 2 ke omega` and `2 ke I = B omega`, so
#   `omega_0 = Vdc / (2 ke + R B / ke)`.

# %%
locked = run_open_loop(duty=1.0, locked_rotor=True, duration=0.005, dt_out=1e-6)
i_line = np.max(np.abs(np.stack([locked.ia, locked.ib, locked.ic])), axis=0)  # A
i_at_tau = np.interp(motor.tau_e, locked.t, i_line)
print(f"locked-rotor current {locked.stats['current_peak']:.4f} A (Vdc/2R = {I_lr:.4f} A)")
print(f"current at t = tau_e = {motor.tau_e * 1e6:.1f} us: {i_at_tau / I_lr:.4f} of final "
      f"(1 - 1/e = {1 - math.exp(-1):.4f})")  # fmt: skip
print(f"locked-rotor torque {locked.stats['torque_mean'] * 1e3:.3f} mN m "
      f"(2 ke I = {T_start * 1e3:.3f} mN m)")  # fmt: skip
w0 = drive.Vdc / (2 * motor.ke + motor.R * motor.B / motor.ke)  # rad/s
no_load = run_open_loop(duty=1.0, duration=0.02 if QUICK else 0.05)
print(f"no-load speed {no_load.stats['speed_mean']:.2f} rad/s (formula {w0:.2f} rad/s, "
      f"{w0 * 60 / (2 * math.pi):.0f} rpm); at the text's 18 V: "
      f"{w0 * paper_text_drive().Vdc / drive.Vdc:.1f} rad/s")  # fmt: skip
plots.speed(no_load, references={"Vdc / (2 ke + R B / ke)": w0})

# %%
# Checks: locked-rotor current 1.071 A, its rise with tau_e = 164 us, the starting torque
# 2 ke I, the no-load speed of the formula within 0.1 %.
assert math.isclose(locked.stats["current_peak"], I_lr, rel_tol=1e-3)
assert abs(i_at_tau / I_lr - (1 - math.exp(-1))) < 0.01
assert math.isclose(locked.stats["torque_mean"], T_start, rel_tol=1e-3)
assert math.isclose(no_load.stats["speed_mean"], w0, rel_tol=1e-3)
assert math.isclose(motor.tau_e, 164e-6, rel_tol=2e-3)

# %% [markdown]
# *Study question.* The motor's published KV (about 206 rpm/V) suggests that Table I's
# 0.047 V s/rad is a line-to-line figure. What would the per-phase `ke` and the no-load
# speed be then? (Exercise 1.2 asks for a loaded speed; mind which `ke` the formula takes.)

# %% [markdown]
# ## 7. Summary
#
# * Without a neutral wire the star point floats at `v_n = mean(v_xN) - mean(e_x)`;
#   eliminating it gives `Ls = L - M`, a `B` that ignores common-mode voltage and an `A`
#   in which the speed drives `f_x - mean f`.
# * In the paper's phase-voltage convention the derived `A`, `B` differ from the printed
#   ones in: the speed in `e = ke omega f` (printed without it), `A[omega, theta] = 0`
#   (printed `P/2`, a spring), `A[theta, omega] = +p = 7` (printed `-P/2 = -3.5`), `Ls`
#   for `L`, `B` 5x4 (printed 5x5); torque `ke sum f_x i_x` (eq. 2 is 0/0 at rest).
# * Table I's `kt = 0.07 N m/A` matches FOC's `3/2 ke`, not six-step's `2 ke`.
# * Six-step: the Hall sector picks a high and a low phase, both on flat tops, so the
#   torque is `2 ke I`; the third phase floats.
# * The package's kernel integrates the derived model (its state derivative agrees to
#   1e-4), and reproduces 1.071 A locked, 127.6 rad/s no-load, `tau_e` = 164 µs.
#
# ## References
#
# * Vedadi et al. (the course paper), Sec. II.A, eqs. 1-7 and Table I.
# * R. Krishnan, *Permanent Magnet Synchronous and Brushless DC Motor Drives*, CRC Press,
#   2010, ch. 9 (the PMBDC machine, phase-variable model, six-step operation).
# * The sympy documentation: `solve`, `Matrix.jacobian`, `lambdify`
#   (https://docs.sympy.org).
#
# Next: Lecture 2 — The power stage and six-step.

# %% [markdown]
# ## Exercises

# %% [raw]
# # BEGIN QUESTION
# name: l01_jacobian_entry
# points: 2

# %% [markdown]
# **Exercise 1.1 -- a Jacobian entry.** For the motor with the floating star point driven
# by terminal voltages (section 2), derive `d(di_a/dt)/d(omega)`: how much faster phase
# a's current changes per rad/s of speed, at frozen shapes. Put it in `my_dia_domega` as
# a sympy expression in the symbols of this lecture (`R, L, M, ke, J, Bf, p, fa, fb, fc`,
# ...). It is checked against the package's right-hand side at several angles and for
# two values of the mutual inductance `M` (the motor fixes only `L - M`).

# %%
# BEGIN SOLUTION
my_dia_domega = sp.simplify(rhs.diff(w)[0])
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
def _check_dia_domega(expr):
    assert isinstance(expr, sp.Expr), "my_dia_domega must be a sympy expression"
    for M_val in (0.0, 0.3e-3):  # H: the answer may depend on L and M only through L - M
        for deg in (20.0, 45.0, 100.0, 170.0):
            th_val = math.radians(deg)
            f_val = plant.back_emf_shape(th_val)
            subs = {**values, L: motor.Ls + M_val, M: M_val}
            subs.update(dict(zip(f_s, (float(v) for v in f_val), strict=True)))
            val = expr.subs(subs)
            assert not val.free_symbols, f"my_dia_domega still contains {val.free_symbols}"
            st = np.array([0.1, -0.05, -0.05, 40.0, th_val])
            d_w = 1.0  # rad/s
            hi_, lo_ = st.copy(), st.copy()
            hi_[3] += d_w
            lo_[3] -= d_w
            v_t = [9.0, 2.0, 5.0]  # V
            fd = (package_rhs(hi_, v_t)[0] - package_rhs(lo_, v_t)[0]) / (2 * d_w)
            assert abs(float(val) - fd) <= 1e-3 * abs(fd) + 1e-6, (
                f"at theta_e = {deg} deg, M = {M_val * 1e3} mH: {float(val):.4g} A/s per rad/s, "
                f"the package's right-hand side gives {fd:.4g}"
            )


_check_dia_domega(my_dia_domega)

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION

# %% [raw]
# # BEGIN QUESTION
# name: l01_loaded_speed
# points: 2

# %% [markdown]
# **Exercise 1.2 -- a loaded speed from the circuit.** At full duty (no PWM) and 12 V, a
# constant load of 10 mN m acts on the paper's motor (`MotorPars()`, per-phase
# `ke = 0.047 V s/rad`). Predict its steady six-step speed from the steady-state circuit
# and torque equations (two phases in series, as in section 6) and put it in `my_speed`
# (rad/s). It is checked against a simulation of the package's motor.

# %%
# BEGIN SOLUTION
T_load = 0.01  # N m
my_speed = (drive.Vdc - motor.R * T_load / motor.ke) / (2 * motor.ke + motor.R * motor.B / motor.ke)
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
_loaded = run_open_loop(duty=1.0, load_torque=0.01, duration=0.03, motor=MotorPars())
_w_sim = _loaded.stats["speed_mean"]  # rad/s
assert np.isfinite(float(my_speed)), "my_speed must be a number (rad/s)"
assert abs(float(my_speed) - _w_sim) <= 0.02 * _w_sim, (
    f"the simulated motor runs at {_w_sim:.1f} rad/s under 10 mN m, not {float(my_speed):.1f}"
)

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION
