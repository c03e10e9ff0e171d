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
# # Lecture 2 — The power stage and six-step
#
# **Aim.** Put the motor model of lecture 1 behind a real three-leg inverter and drive it
# six-step with H-PWM/L-ON: the Hall sector picks a chopped high phase and a low phase
# held on, and the third phase floats. Follow what the switches and the freewheeling
# diodes do to the terminal voltages and the currents, why the torque dips at every
# commutation, how the energy from the DC link is accounted for, and why at light load
# the current stops flowing within each PWM period (discontinuous conduction), where a
# duty-averaged inverter model is wrong by a factor of five. Finally, why the course's
# simulation solves each interval between switching edges exactly instead of taking small
# forward-Euler steps as the paper does.
#
# ## Learning goals
# After this lecture you can
#
# 1. describe H-PWM/L-ON six-step: which leg is chopped, which is on, which floats, and
#    where each phase current flows in the PWM off-time;
# 2. explain the floating phase, its diode clamps after a commutation and the
#    commutation torque dip;
# 3. close the energy balance of a run (DC link, copper, friction, load, kinetic,
#    magnetic) and check its terms independently;
# 4. explain discontinuous conduction at light load and predict the speed it gives,
#    where the duty-averaged model predicts `d Vdc / (2 ke)`;
# 5. state why forward Euler `A_d = I + Ts A` is stable only for `Ts < 2 Ls/R` and
#    inaccurate well before, and why exact switching edges beat small Euler steps.
#
# **Time:** about 45 minutes.

# %%
import math
import os

import numpy as np
from scipy.optimize import brentq

from bldc_course import DrivePars, MotorPars, inverter, plots, widgets
from bldc_course import statespace as ss
from bldc_course.display import show_code
from bldc_course.inverter import HIGH, LOW
from bldc_course.simulate import run_open_loop

# Under test (BLDC_COURSE_TEST=1) the heavy runs are shortened; every code path still runs.
QUICK = os.environ.get("BLDC_COURSE_TEST") == "1"

motor = MotorPars()  # the paper's motor, corrected as in lecture 1
drive = DrivePars()  # 12 V, 20 kHz
w0 = drive.Vdc / (2 * motor.ke + motor.R * motor.B / motor.ke)  # rad/s, no load, full duty

# %% [markdown]
# ## 1. The inverter and H-PWM/L-ON
#
# Each of the three legs is a pair of switches with anti-parallel diodes between the DC
# link rails 0 and `Vdc`. A leg is either *driven* (one switch on: its terminal sits at
# that rail whatever the sign of the current) or *off* (both switches open). Six-step
# with H-PWM/L-ON drives, in every Hall sector of lecture 1's table:
#
# * the **high** phase through its upper switch, chopped at the duty `d`: on for `d T`
#   at the start of each PWM period `T = 50 µs`, off for the rest;
# * the **low** phase through its lower switch, on for the whole sector;
# * the third phase not at all: both its switches stay open, it **floats**.
#
# The leg commands, as the kernel computes them (`bldc_course/inverter.py`):

# %%
show_code(inverter.six_step_legs.py_func)

# %% [markdown]
# When the high switch opens, the phase current cannot stop at once (the inductance
# holds it): it commutates to the **lower diode** of the same leg and freewheels through
# the low phase's switch, so the high terminal drops to 0 V. A leg that is off and
# carries no current floats at `e_x + v_n`, the back-EMF plus the star point, until that
# leaves `[0, Vdc]` and a diode clamps it.
#
# Now an open-loop run: duty 0.6, a constant load of 20 mN m, from standstill, sampled
# every 2 µs. The kernel resolves every PWM edge, commutation and diode turn-off exactly.
# If lecture 1 has not run on this machine yet, the first simulation compiles the kernel
# (about 30-60 s, once; cached after).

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
# ## 2. Currents, diodes and the floating phase
#
# The commutations in the second half of the run choose the zoom windows: one electrical
# period for the currents, one commutation for the voltages and the torque.

# %%
t_comm = run.t[np.nonzero(np.diff(run.sector))[0] + 1]  # Hall commutation instants (s)
t_c = t_comm[-2]  # a commutation at steady state
print(f"commutations every {np.mean(np.diff(t_comm[-4:])) * 1e3:.3f} ms")
plots.phase_currents(run, (t_comm[-7] if len(t_comm) > 6 else run.t[0], t_comm[-1]))

# %% [markdown]
# Each phase carries a flat block of current for 120° and is off for 60° on either side;
# the 20 kHz PWM ripple rides on it. At every commutation one phase takes over from
# another. Zoom in on two consecutive commutations: in the first the high phase changes,
# in the second the low phase (they alternate).

# %%
plots.terminal_voltages(run, (t_comm[-3] - 80e-6, t_comm[-3] + 200e-6))

# %%
plots.terminal_voltages(run, (t_c - 80e-6, t_c + 200e-6))

# %% [markdown]
# Away from a commutation the chopped high phase toggles between `Vdc` (switch on) and
# 0 V (switch off: its current freewheels through the lower diode), the low phase sits
# at 0 V, and the floating phase (black) shows `e_x + v_n`, which jumps with the PWM. At
# a commutation the outgoing phase is switched off while its inductance still carries
# current: the current flows on through a freewheeling diode, which clamps the terminal
# to a rail (red band) until the current has decayed to zero — the lower diode (0 V) if
# the outgoing phase was the high one (positive current), the upper diode (`Vdc`) if it
# was the low one (negative current).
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
# *Study question.* In the full-period current plot the floating phase carries small
# triangular pulses early in some sectors, long after any commutation. During which part
# of the PWM period do they flow, and which voltage pulls the floating terminal below
# 0 V then? (Hint: the high terminal is at 0 V during the off-time.)

# %% [markdown]
# ## 3. The commutation dip
#
# While the outgoing current decays and the incoming one rises, their sum is not the
# flat current of the sector, and the torque `ke sum f_x i_x` dips at every commutation.
# The thin line is the instantaneous torque (its 20 kHz ripple from the PWM), the red
# steps the exact mean of each PWM period.

# %%
plots.torque(run, (t_c - 400e-6, t_c + 800e-6), load_torque=TL)

# %%
# Check: the PWM-period mean torque dips by more than 15 % after the commutations, while
# its mean over the second half balances the load plus friction within 1 %.
m = int(round(drive.T_pwm / (run.t[1] - run.t[0])))  # samples per PWM period
n_per = (run.t.size - 1) // m
T_pwm_mean = run.torque_mean[1 : 1 + n_per * m].reshape(n_per, m).mean(axis=1)  # N m
second_half = T_pwm_mean[n_per // 2 :]
print(
    f"PWM-period mean torque, second half: min {second_half.min() * 1e3:.2f} mN m, "
    f"mean {s6['torque_mean'] * 1e3:.3f} mN m, "
    f"load + friction {(TL + motor.B * s6['speed_mean']) * 1e3:.3f} mN m"
)
assert second_half.min() < 0.85 * s6["torque_mean"]
assert math.isclose(s6["torque_mean"], TL + motor.B * s6["speed_mean"], rel_tol=0.01)

# %% [markdown]
# ## 4. The energy balance
#
# The kernel integrates the energies in closed form per interval. What the DC link
# delivers must reappear as copper loss, friction loss, load work, and the change of the
# kinetic energy `J omega^2 / 2` and of the magnetic energy `Ls sum i_x^2 / 2`. The
# switches and diodes are ideal here (no voltage drop), so they take no energy; a real
# stage would add their conduction and switching losses as one more term.

# %%
en = run.energy
for key in ("dc", "copper", "friction", "load", "kinetic", "magnetic", "residual"):
    print(f"{key:10s} {en[key] * 1e3:10.4f} mJ")
rel_residual = abs(en["residual"]) / en["dc"]
print(f"residual: {100 * rel_residual:.4f} % of the DC-link energy")
plots.energy_bars(run)

# %% [markdown]
# The residual, a few hundredths of a percent, is what freezing the shapes `f_x` over
# each interval costs (the kernel freezes them and the back-EMF). Three of the terms can be
# checked from the samples alone: the load work is `T_L` times the angle turned, the
# kinetic and the magnetic energy follow from the final state (the run starts at rest
# with no current), and the copper loss is `R` times the integral of `sum i_x^2`, here
# by the trapezoid rule on the 2 µs samples.

# %%
load_work = TL * (run.theta_m[-1] - run.theta_m[0])  # J
kinetic = 0.5 * motor.J * run.omega[-1] ** 2  # J
i_end = np.array([run.ia[-1], run.ib[-1], run.ic[-1]])
magnetic = 0.5 * motor.Ls * np.sum(i_end**2)  # J
i_sq = run.ia**2 + run.ib**2 + run.ic**2  # A^2
copper = motor.R * np.sum(0.5 * (i_sq[1:] + i_sq[:-1]) * np.diff(run.t))  # J
for name, mine in (("load", load_work), ("kinetic", kinetic), ("magnetic", magnetic),
                   ("copper", copper)):  # fmt: skip
    print(f"{name:9s} kernel {en[name] * 1e3:9.4f} mJ, from the samples {mine * 1e3:9.4f} mJ")

# %%
# Checks: the balance closes to 1e-3 of the DC-link energy; the load, kinetic and
# magnetic terms match the samples to 1e-6 relative; the sampled copper loss within 1 %.
assert rel_residual < 1e-3
for name, mine in (("load", load_work), ("kinetic", kinetic), ("magnetic", magnetic)):
    assert math.isclose(en[name], mine, rel_tol=1e-6), name
assert math.isclose(en["copper"], copper, rel_tol=0.01)

# %% [markdown]
# ## 5. Light load: discontinuous conduction, where the averaged model is wrong
#
# A duty-averaged inverter model replaces the chopped high terminal by its mean,
# `d Vdc`. At duty 0.15 without load it predicts 15 % of the no-load speed,
# `0.15 Vdc / (2 ke)`. The switching model disagrees by a factor of about five.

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
# Friction alone needs a current of well under a milliampere, so in each PWM period the
# current rises while the high switch is on, decays through the lower diode after it
# opens, and reaches **zero** long before the next period: discontinuous conduction
# (DCM). From then on neither a switch nor a diode conducts in the high phase, and its
# terminal floats at its back-EMF plus the star point (about 10 V here), not at 0 V. The
# windings thus see far more than `0.15 Vdc` on average, and the motor accelerates until
# the line-to-line back-EMF `E = 2 ke omega` nearly matches `Vdc`. The averaged model
# assumes the terminal follows the switch, i.e. continuous conduction, and misses this.
#
# The pulse is easy to write down. With `R i` negligible, the loop of the high and the
# low phase is `2 Ls di/dt = Vdc - E` while the switch is on (for `d T`), and
# `2 Ls di/dt = -E` while the current freewheels through the lower diode. A triangle:
# it rises to `I_p = (Vdc - E) d T / (2 Ls)` and falls back to zero in `I_p 2 Ls / E`.
# (Exercise 2.1 turns this into a speed.)

# %%
kz = np.arange(zoom.t.size)
sz = zoom.sector.astype(int)
V = np.stack([zoom.va, zoom.vb, zoom.vc])  # V
v_ll = V[np.asarray(HIGH)[sz], kz] - V[np.asarray(LOW)[sz], kz]  # high minus low terminal
I = np.stack([zoom.ia, zoom.ib, zoom.ic])  # A
dcm = np.all(np.abs(I) < 1e-12, axis=0)
E_ll = 2 * motor.ke * float(zoom.omega.mean())  # V
I_p = (drive.Vdc - E_ll) * 0.15 * drive.T_pwm / (2 * motor.Ls)  # A
print(
    f"all currents zero in {100 * dcm.mean():.0f} % of the time; mean high-low terminal "
    f"voltage {v_ll.mean():.2f} V against 0.15 Vdc = {0.15 * drive.Vdc:.2f} V"
)
I_peak_sim = zoom.stats["current_peak"]  # A, at the ends of the kernel's intervals: exact
print(f"triangle peak (Vdc - E) d T / (2 Ls) = {I_p * 1e3:.2f} mA; "
      f"simulated peak {I_peak_sim * 1e3:.2f} mA")  # fmt: skip

# %%
# Checks: the switching model runs more than 3 times faster than the averaged one; the
# averaged one is at duty x no-load speed within 1 %; the switching one is in DCM most of
# the time, its windings see more than 3 times 0.15 Vdc on average, and its current
# peaks at the triangle's I_p within 5 % (R i neglected).
assert w_sw > 3 * w_av
assert math.isclose(w_av, 0.15 * w0, rel_tol=0.01)
assert dcm.mean() > 0.5
assert v_ll.mean() > 3 * 0.15 * drive.Vdc
assert math.isclose(I_peak_sim, I_p, rel_tol=0.05)

# %% [markdown]
# This is why an open-loop duty is a poor speed command at light load, and why the speed
# loop of lecture 4 is tuned on the switching model.
#
# ## 6. Exact edges against small Euler steps
#
# The paper discretises its model with `A_d = I + Ts A`, `B_d = Ts B` (eq. 5): forward
# Euler. On the current rows the eigenvalue `-R/Ls` maps to `1 - Ts R/Ls`, inside the
# unit circle only for `Ts < 2 Ls/R`. The zero-order-hold discretisation
# `A_d = exp(A Ts)` maps it to `exp(-Ts R/Ls)`, always inside, and is exact at the
# samples for an input held over the step.

# %%
lim = 2 * motor.Ls / motor.R  # s: the forward-Euler stability limit of the current rows
A_co, _ = ss.paper_matrices(motor, math.pi / 3, printed=False)
A4 = A_co[:4, :4]  # currents and speed (theta only integrates)
rho = {m_: ss.spectral_radius(A4, np.array([0.95, 1.05]) * lim, m_) for m_ in ("euler", "zoh")}
print(f"2 Ls/R = {lim * 1e6:.1f} us against Ts = {drive.T_pwm * 1e6:.0f} us")
print(f"spectral radius at 0.95 and 1.05 x 2 Ls/R: Euler {rho['euler'].round(4)}, "
      f"ZOH {rho['zoh'].round(4)}")  # fmt: skip
plots.euler_vs_zoh(motor, drive)

# %%
# Checks: Euler is stable just below 2 Ls/R and unstable just above; ZOH is stable.
assert ss.euler_stability_limit(motor) == lim
assert rho["euler"][0] < 1 < rho["euler"][1] and np.all(rho["zoh"] < 1)

# %% [markdown]
# Stable is not accurate: at the paper's `Ts = 50 µs` the Euler current step is off by
# about 6 % of its final value (middle panel). Worse, a fixed step cannot place the PWM
# edges. A simulation that switches only at its steps rounds the on-time `d T` to a whole
# number of steps `h`, so the duty it applies is quantised to `h / T`, and the current
# ripple is drawn as a few straight segments. Take the locked rotor chopped at duty 0.33
# and compare, over one steady PWM period, a forward-Euler run with step `h` against the
# exact exponentials the kernel uses:

# %%
tau = motor.Ls / motor.R  # s
d_chop, T = 0.33, drive.T_pwm
ton = d_chop * T  # s
I_inf = drive.Vdc / (2 * motor.R)  # A, two phases in series
# exact steady state of the chopped R-L loop (rises to I_inf while on, decays while off)
a_on, a_off = math.exp(-ton / tau), math.exp(-(T - ton) / tau)
i_low = I_inf * (1 - a_on) * a_off / (1 - a_on * a_off)  # A, at the start of a period
i_high = I_inf + (i_low - I_inf) * a_on  # A, at the end of the on-time
print(f"exact: ripple band {i_low * 1e3:.2f} .. {i_high * 1e3:.2f} mA")
for h in (0.5e-6, 2e-6, 10e-6):  # s
    n_step = int(round(T / h))
    n_on = int(round(ton / h))  # the on-time rounded to whole steps
    i = 0.0
    for _ in range(400):  # periods, to steady state
        trace = []
        for j in range(n_step):
            v = drive.Vdc if j < n_on else 0.0
            i += h * (v - 2 * motor.R * i) / (2 * motor.Ls)
            trace.append(i)
    print(f"Euler h = {h * 1e6:4.1f} us: applied duty {n_on / n_step:.3f}, "
          f"ripple band {min(trace) * 1e3:.2f} .. {max(trace) * 1e3:.2f} mA")  # fmt: skip

# %% [markdown]
# At `h = 10 µs` the applied duty is 0.4 instead of 0.33, a 20 % error in the mean
# voltage no step-size analysis of `A` would reveal; at 0.5 µs it is close, at the price
# of 100 steps per PWM period for a model whose solution between edges is known in
# closed form. The kernel instead puts an interval boundary at every edge and solves each
# interval exactly: no stability limit, no duty quantisation, and the diode turn-off of
# section 2 located to round-off.
#
# ## 7. Dial it yourself: duty and load
#
# The panel runs the switching model open loop for 30 ms at the chosen duty and load
# torque and shows the speed, the phase currents and the torque at the end of the run.
# Try duty 0.15 with no load and with 10 mN m (does DCM survive a load?), and the averaged
# inverter beside the switching one.

# %%
panel = widgets.open_loop_panel(duty=0.6, load_torque=0.02, duration=0.02 if QUICK else 0.03)
panel

# %%
# Check: the panel's run balances its load torque plus friction within 1.5 % (the
# commutation dips are in the mean), and raising the load at fixed duty slows the motor.
s_a = panel.summary
assert math.isclose(s_a["torque_mean"], 0.02 + motor.B * s_a["speed_mean"], rel_tol=0.015)
s_b = panel.set(load_torque=0.03)
assert s_b["speed_mean"] < s_a["speed_mean"]
_ = panel.set(load_torque=0.02)  # back to the start

# %% [markdown]
# ## 8. Summary
#
# * H-PWM/L-ON: the high phase is chopped, the low one held on, the third floats; in the
#   off-time the high current freewheels through the lower diode.
# * At a commutation the outgoing current decays through a diode that clamps its
#   terminal to a rail; the torque dips by more than 15 % meanwhile.
# * The energy balance closes within 0.1 % (the shapes frozen per interval); load,
#   kinetic and magnetic terms follow from the samples, the copper loss from the sampled
#   currents within 1 %.
# * At light load the current is discontinuous, the off-phase terminal floats at its
#   back-EMF, and the motor runs about five times faster than `d Vdc / (2 ke)`.
# * Forward Euler needs `Ts < 2 Ls/R` (329 µs) and is 6 % off at 50 µs; a fixed step also
#   quantises the duty. Exact intervals between edges avoid both.
#
# ## References
#
# * Vedadi et al. (the course paper), Sec. II.A, eq. 5 (the discretisation) and Sec. III
#   (six-step drive).
# * N. Mohan, T. M. Undeland, W. P. Robbins, *Power Electronics: Converters,
#   Applications, and Design*, 3rd ed., Wiley, 2003: ch. 7 (PWM, discontinuous conduction)
#   and ch. 8 (switch-mode inverters).
# * R. Krishnan, *Permanent Magnet Synchronous and Brushless DC Motor Drives*, CRC Press,
#   2010, ch. 10 (PMBDC converters and commutation torque ripple).
#
# Next: Lecture 3 — Linearisation with python-control.

# %% [markdown]
# ## Exercises

# %% [raw]
# # BEGIN QUESTION
# name: l02_dcm_speed
# points: 2

# %% [markdown]
# **Exercise 2.1 -- the speed in discontinuous conduction.** The paper's motor runs at
# duty 0.15 with no load (section 5). Predict its steady speed from the triangle current
# pulse of section 5: its mean over a PWM period (rise and fall) times `2 ke` must balance
# the friction torque `B omega`. Put the speed (rad/s) in `my_dcm_speed`. It is checked by
# starting the switching simulation at your speed: there, the mean motor torque must
# balance friction within 20 %.

# %%
# BEGIN SOLUTION
def torque_surplus(w):
    """Mean motor torque minus friction (N m) at speed w (rad/s), DCM triangle."""
    E = 2 * motor.ke * w  # V, line-to-line back-EMF
    d, T = 0.15, drive.T_pwm
    I_peak = (drive.Vdc - E) * d * T / (2 * motor.Ls)  # A
    t_fall = I_peak * 2 * motor.Ls / E  # s
    I_mean = 0.5 * I_peak * (d * T + t_fall) / T  # A
    return 2 * motor.ke * I_mean - motor.B * w


my_dcm_speed = brentq(torque_surplus, 1.0, drive.Vdc / (2 * motor.ke) * (1 - 1e-9))
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
_w = float(my_dcm_speed)
assert 0.0 < _w < 2 * w0, f"my_dcm_speed = {_w!r}: expected a speed in rad/s, 0..{2 * w0:.0f}"
_probe = run_open_loop(duty=0.15, duration=0.02, omega0=_w, stats_from=0.0)
_ratio = _probe.stats["torque_mean"] / (motor.B * _probe.stats["speed_mean"])
assert 0.8 < _ratio < 1.2, (
    f"at {_w:.1f} rad/s the motor torque is {_ratio:.2f} x the friction torque: "
    f"the motor {'accelerates' if _ratio > 1 else 'slows down'}, not a steady speed"
)

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION

# %% [raw]
# # BEGIN QUESTION
# name: l02_euler_step
# points: 2

# %% [markdown]
# **Exercise 2.2 -- an Euler step for 1 % accuracy.** Find the largest forward-Euler step
# `Ts` (s) for which the locked-rotor current step of the paper's motor (two phases in
# series, `V_a = -V_b = Vdc/2`) stays within 1 % of its final value of the exact
# response at every sample. Put it in `my_euler_step`. It is checked with the package's
# state-space simulation at your step and at a 10 % longer one.

# %%
# BEGIN SOLUTION
def euler_step_error(Ts):
    """Largest |Euler - exact| of the current step at the samples, fraction of final."""
    a = Ts * motor.R / motor.Ls
    k_s = np.arange(int(10 / a) + 2)
    return np.max(np.abs((1 - a) ** k_s - np.exp(-a * k_s)))


my_euler_step = brentq(lambda Ts: euler_step_error(Ts) - 0.01, 1e-7, lim)
# END SOLUTION

# %% [raw]
# # BEGIN TESTS

# %%
def _step_error(Ts):
    n_s = int(math.ceil(10 * motor.tau_e / Ts))
    u_s = [drive.Vdc / 2, -drive.Vdc / 2, 0.0, 0.0]  # V, V, V, N m
    xs = ss.simulate_statespace(motor, np.zeros(5), u_s, Ts, n_s, "euler", locked_rotor=True)
    t_s = Ts * np.arange(n_s + 1)
    I_end = drive.Vdc / (2 * motor.R)
    return np.max(np.abs(xs[:, 0] - I_end * (1 - np.exp(-t_s / motor.tau_e)))) / I_end


_Ts = float(my_euler_step)
assert 0.0 < _Ts < 1e-3, f"my_euler_step = {_Ts!r}: expected a model step Ts in s, 0 < Ts < 1 ms"
assert _step_error(_Ts) <= 0.01 + 1e-9, (
    f"at Ts = {_Ts * 1e6:.2f} us the Euler step response is {100 * _step_error(_Ts):.2f} % off"
)
assert _step_error(1.1 * _Ts) > 0.01, (
    f"a 10 % longer step ({1.1 * _Ts * 1e6:.2f} us) still stays within 1 %: not the largest"
)

# %% [raw]
# # END TESTS

# %% [raw]
# # END QUESTION
