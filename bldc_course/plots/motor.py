"""Figures of the motor model (lectures 1 and 2): back-EMF shapes, phase currents and
terminal voltages, torque, speed, the energy balance, Euler against ZOH."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..inverter import HIGH, LOW
from ..params import DrivePars, MotorPars
from ..plant import back_emf_shape, hall_sector
from ..statespace import (
    STATE_NAMES,
    discretise,
    euler_stability_limit,
    paper_matrices,
    simulate_statespace,
    spectral_radius,
)
from ._common import TIME_LABEL, figure, finish, is_six_step, n_candidates, series, window

__all__ = [
    "PHASE_COLORS",
    "PHASE_NAMES",
    "back_emf_shapes",
    "phase_currents",
    "terminal_voltages",
    "torque",
    "speed",
    "energy_bars",
    "euler_vs_zoh",
    "statespace_states",
    "emf_torque_at",
    "open_loop_run",
]

#: Colours of phases a, b, c in every figure.
PHASE_COLORS = ("C0", "C1", "C2")
#: Names of the phases, in order.
PHASE_NAMES = ("a", "b", "c")

_DEG = 180.0 / math.pi
_RPM = 60.0 / (2.0 * math.pi)  # rpm per rad/s
_STATE_UNITS = {"i_a": "A", "i_b": "A", "i_c": "A", "omega": "rad/s", "theta_e": "rad"}
_STATE_TEX = {
    "i_a": "$i_a$",
    "i_b": "$i_b$",
    "i_c": "$i_c$",
    "omega": r"$\omega$",
    "theta_e": r"$\theta_e$",
}


def _vdc(result):
    return float(result.settings.get("drive", {}).get("Vdc", DrivePars().Vdc))


def _commutations(ax, result, mask, k=0, label=True):
    """Dotted vertical lines at the Hall commutations inside the window."""
    s = series(result, "sector", k)[mask]
    t = 1e3 * np.asarray(result.t)[mask]
    idx = np.nonzero(np.diff(s) != 0)[0] + 1
    for j, i in enumerate(idx):
        ax.axvline(
            t[i],
            color="0.4",
            lw=0.8,
            ls=":",
            label="Hall commutation" if (label and j == 0) else None,
        )
    return t[idx]


def _floating_phase(result, k=0):
    """Index (0, 1, 2) of the phase neither high nor low in each sample's Hall sector."""
    s = series(result, "sector", k).astype(int) % 6
    return 3 - np.asarray(HIGH)[s] - np.asarray(LOW)[s]


def _shade(ax, t, on, color, label=None, alpha=0.18):
    """Shade the runs of ``on`` (boolean per sample) along the time axis ``t``."""
    on = np.asarray(on, dtype=bool)
    if not on.any():
        return
    edges = np.diff(np.concatenate([[0], on.astype(int), [0]]))
    starts, stops = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1
    for j, (a, b) in enumerate(zip(starts, stops, strict=True)):
        ax.axvspan(
            t[a], t[max(b, a)], color=color, alpha=alpha, lw=0, label=label if j == 0 else None
        )


def back_emf_shapes(shape="trapezoidal", *, n=721):
    """Back-EMF shapes over one electrical period, with Hall sectors and six-step table.

    Parameters
    ----------
    shape : str
        ``"trapezoidal"`` or ``"sinusoidal"`` (see :func:`~bldc_course.plant.back_emf_shape`).
    n : int
        Number of angle samples over 0..360 electrical degrees (-).

    Returns
    -------
    matplotlib.figure.Figure
        ``f_a, f_b, f_c`` (-) against ``theta_e`` (electrical degrees). Each 60-degree
        Hall sector is shaded and labelled with its number and the six-step phases for
        positive torque: high (``+``, chopped), low (``-``, on) and floating (``o``).
    """
    theta = np.linspace(0.0, 2.0 * math.pi, int(n))
    f = back_emf_shape(theta, shape)
    fig, axes = figure(width=8.5, height=3.8)
    ax = axes[0, 0]
    for x in range(3):
        ax.plot(theta * _DEG, f[:, x], color=PHASE_COLORS[x], lw=2, label=f"$f_{PHASE_NAMES[x]}$")
    # Hall sectors: sector s spans [30 + 60 s, 90 + 60 s) electrical degrees (mod 360)
    for lo in range(-30, 360, 60):
        mid = lo + 30.0
        sec = hall_sector(math.radians(mid), 0)
        a, b = max(lo, 0), min(lo + 60, 360)
        ax.axvspan(a, b, color="0.5" if sec % 2 else "0.85", alpha=0.18, lw=0)
        if lo > 0:
            ax.axvline(lo, color="0.4", lw=0.8, ls=":")
        hi_, lo_ = HIGH[sec], LOW[sec]
        fl = 3 - hi_ - lo_
        txt = f"S{sec}\n{PHASE_NAMES[hi_]}+ {PHASE_NAMES[lo_]}-\n{PHASE_NAMES[fl]} o"
        xm = min(max(mid, 15.0), 345.0)
        ax.text(xm, 1.22, txt, ha="center", va="bottom", fontsize="small", family="monospace")
    ax.set_xlim(0, 360)
    ax.set_xticks(range(0, 361, 30))
    ax.set_ylim(-1.25, 1.2)
    ax.set_title(
        f"{shape} back-EMF; Hall sector S, six-step: high +, low -, floating o",
        fontsize="medium",
        pad=48,
    )
    finish(
        ax,
        r"electrical angle $\theta_e$ (deg)",
        r"shape $f_x = e_x / (k_e \omega)$ (-)",
        legend=True,
        loc="lower left",
    )
    return fig


def phase_currents(result, t_window=None, *, k=0):
    """Phase currents of a run, with the Hall commutations marked.

    Parameters
    ----------
    result : Result
        A run of :func:`~bldc_course.simulate.run_open_loop` or ``simulate``.
    t_window : (float, float) or None
        Time window (s); ``None`` shows the whole run.
    k : int
        Candidate of a batch (-).

    Returns
    -------
    matplotlib.figure.Figure
        ``i_a, i_b, i_c`` (A) against time (ms).
    """
    mask, t = window(result, t_window)
    fig, axes = figure(width=9.5, height=3.4)
    ax = axes[0, 0]
    for x, name in enumerate(("ia", "ib", "ic")):
        ax.plot(
            t,
            series(result, name, k)[mask],
            color=PHASE_COLORS[x],
            lw=1.2,
            label=f"$i_{PHASE_NAMES[x]}$",
        )
    if is_six_step(result):
        _commutations(ax, result, mask, k)
    ax.axhline(0.0, color="k", lw=0.6)
    finish(ax, TIME_LABEL, "phase current (A)", "Phase currents", loc="outside")
    return fig


def terminal_voltages(result, t_window=None, *, k=0):
    """Terminal voltages, the floating phase and its freewheeling diodes (six-step).

    Parameters
    ----------
    result : Result
        A six-step run (for FOC only the three voltages and currents are drawn).
    t_window : (float, float) or None
        Time window (s); ``None`` shows the whole run (choose a zoom: PWM is 20 kHz).
    k : int
        Candidate of a batch (-).

    Returns
    -------
    matplotlib.figure.Figure
        Top: ``v_aN, v_bN, v_cN`` (V, from the DC-link minus rail) with the rails 0 and
        ``Vdc`` where the diodes clamp, and the floating phase's terminal drawn in black
        (it shows ``e_x + v_n`` while its current is zero). Bottom: the phase currents.
        Shaded red: the floating phase still conducts through a freewheeling diode, so
        its terminal sits on a rail (0 for a positive current, ``Vdc`` for a negative one).
    """
    mask, t = window(result, t_window)
    Vdc = _vdc(result)
    fig, axes = figure(2, 1, width=9.5, height=5.6, sharex=True)
    axv, axi = axes[0, 0], axes[1, 0]
    V = np.stack([series(result, n, k)[mask] for n in ("va", "vb", "vc")])
    I = np.stack([series(result, n, k)[mask] for n in ("ia", "ib", "ic")])
    for x in range(3):
        axv.plot(
            t, V[x], color=PHASE_COLORS[x], lw=0.9, alpha=0.8, label=f"$v_{{{PHASE_NAMES[x]}N}}$"
        )
        axi.plot(t, I[x], color=PHASE_COLORS[x], lw=1.2, label=f"$i_{PHASE_NAMES[x]}$")
    for rail in (0.0, Vdc):
        axv.axhline(rail, color="k", lw=1.0, ls="--")
    axv.text(t[0], Vdc, f" Vdc = {Vdc:g} V (upper diode)", va="bottom", fontsize="small")
    axv.text(t[0], 0.0, " 0 V (lower diode)", va="top", fontsize="small")
    if is_six_step(result):
        fl = _floating_phase(result, k)[mask]
        n = np.arange(fl.size)
        v_fl, i_fl = V[fl, n], I[fl, n]
        axv.plot(t, v_fl, color="k", lw=1.8, label="floating phase terminal")
        scale = max(float(np.max(np.abs(I))), 1e-30)
        conducting = np.abs(i_fl) > 1e-9 * scale
        _shade(axv, t, conducting, "C3", "floating phase: diode conducts")
        _shade(axi, t, conducting, "C3", "floating phase: diode conducts")
        axi.plot(t, i_fl, color="k", lw=1.8, ls="--", label="floating phase current")
        _commutations(axv, result, mask, k, label=False)
        _commutations(axi, result, mask, k)
    axv.set_ylim(-0.12 * Vdc, 1.25 * Vdc)
    finish(
        axv,
        None,
        "terminal voltage (V)",
        "Terminal voltages from the DC-link minus rail",
        loc="outside",
    )
    axi.axhline(0.0, color="k", lw=0.6)
    finish(axi, TIME_LABEL, "phase current (A)", loc="outside")
    return fig


def torque(result, t_window=None, *, bin_width=None, k=0, load_torque=None):
    """Electromagnetic torque: instantaneous, its exact means per bin, and the window mean.

    Parameters
    ----------
    result : Result
        A run.
    t_window : (float, float) or None
        Time window (s); ``None`` shows the whole run.
    bin_width : float or None
        Width of the averaging bins (s); rounded to a whole number of output samples.
        ``None`` takes one PWM period. The bin means are exact (from
        ``result.torque_mean``, the closed-form mean over each output interval).
    k : int
        Candidate of a batch (-).
    load_torque : float or None
        A load torque (N m) to draw as a reference line.

    Returns
    -------
    matplotlib.figure.Figure
        Torque (mN m) against time (ms), Hall commutations marked.
    """
    mask, t = window(result, t_window)
    tt = np.asarray(result.t)
    dt = float(tt[1] - tt[0])
    f_pwm = float(result.settings.get("drive", {}).get("f_pwm", DrivePars().f_pwm))
    bw = 1.0 / f_pwm if bin_width is None else float(bin_width)
    m = max(int(round(bw / dt)), 1)
    te = 1e3 * series(result, "torque", k)
    tm = 1e3 * series(result, "torque_mean", k)
    # the sample i holds the exact mean over (t_{i-1}, t_i]: average m of them per bin
    n_bins = (tm.size - 1) // m
    bins = tm[1 : 1 + n_bins * m].reshape(n_bins, m).mean(axis=1)
    t_edges = 1e3 * tt[0 : 1 + n_bins * m : m]
    fig, axes = figure(width=9.5, height=3.6)
    ax = axes[0, 0]
    ax.plot(t, te[mask], color="C0", lw=0.7, alpha=0.7, label="instantaneous $T_e$")
    eps = 1e-6 * (t[-1] - t[0])  # bins wholly inside the window (ms)
    sel = (t_edges[:-1] >= t[0] - eps) & (t_edges[1:] <= t[-1] + eps)
    if sel.any():
        ax.stairs(
            bins[sel],
            np.append(t_edges[:-1][sel], t_edges[1:][sel][-1]),
            baseline=None,
            color="C3",
            lw=1.8,
            label=f"mean per {bw * 1e6:.4g} us bin",
        )
    mean = 1e3 * float(np.asarray(result.stats["torque_mean"]).reshape(-1)[k])
    ax.axhline(mean, color="k", lw=1.0, ls="--", label=f"mean over stats window {mean:.4g} mN m")
    if load_torque is not None:
        ax.axhline(1e3 * load_torque, color="C2", lw=1.0, ls="-.", label="load torque")
    if is_six_step(result):
        _commutations(ax, result, mask, k)
    finish(ax, TIME_LABEL, "torque $T_e$ (mN m)", "Electromagnetic torque", loc="outside")
    return fig


def speed(results, labels=None, *, t_window=None, references=None):
    """Mechanical speed of one or more runs, rad/s on the left and rpm on the right.

    Parameters
    ----------
    results : Result or sequence of Result
        Runs; every candidate of a batch is a line.
    labels : sequence of str or None
        One label per run (or per candidate of a single batch); ``None``: numbered.
    t_window : (float, float) or None
        Time window (s).
    references : mapping of str to float or None
        Horizontal reference lines, label -> speed (rad/s).

    Returns
    -------
    matplotlib.figure.Figure
        ``omega`` (rad/s) against time (ms).
    """
    runs = [results] if not isinstance(results, Sequence) else list(results)
    fig, axes = figure(width=9.5, height=3.4)
    ax = axes[0, 0]
    lines = []
    for r in runs:
        mask, t = window(r, t_window)
        for k in range(n_candidates(r)):
            lines.append((t, series(r, "omega", k)[mask]))
    if labels is not None and len(labels) != len(lines):
        raise ValueError(f"labels: {len(labels)} given for {len(lines)} speed curves")
    for j, (t, w) in enumerate(lines):
        ax.plot(t, w, lw=1.4, color=f"C{j % 10}", label=None if labels is None else labels[j])
    for j, (name, value) in enumerate((references or {}).items()):
        ax.axhline(value, color="0.3", lw=1.0, ls=("--", "-.", ":")[j % 3], label=name)
    sec = ax.secondary_yaxis("right", functions=(lambda w: w * _RPM, lambda n: n / _RPM))
    sec.set_ylabel("speed (rpm)")
    finish(ax, TIME_LABEL, r"mechanical speed $\omega$ (rad/s)", "Rotor speed", loc="best")
    return fig


def energy_bars(result, *, k=0):
    """Energy drawn from the DC link against copper, friction, load, kinetic, magnetic.

    Parameters
    ----------
    result : Result
        A run (its ``energy`` dict, J).
    k : int
        Candidate of a batch (-).

    Returns
    -------
    matplotlib.figure.Figure
        Two bars (mJ): the DC-link energy, and the stacked sinks (a negative change of
        stored energy is stacked downwards); the title gives the residual in % of the DC
        energy.
    """
    e = {key: float(np.asarray(v).reshape(-1)[k]) for key, v in result.energy.items()}
    parts = ("copper", "friction", "load", "kinetic", "magnetic")
    names = {
        "copper": "copper loss",
        "friction": "friction loss",
        "load": "load work",
        "kinetic": "kinetic energy change",
        "magnetic": "magnetic energy change",
    }
    fig, axes = figure(width=7.5, height=4.2)
    ax = axes[0, 0]
    ax.bar(
        0,
        1e3 * e["dc"],
        width=0.6,
        color="0.35",
        label=f"drawn from DC link {1e3 * e['dc']:.4g} mJ",
    )
    up = down = 0.0
    for j, p in enumerate(parts):
        v = 1e3 * e[p]
        base = up if v >= 0 else down
        ax.bar(1, v, width=0.6, bottom=base, color=f"C{j}", label=f"{names[p]} {v:.3g} mJ")
        if v >= 0:
            up += v
        else:
            down += v
    ax.set_xticks([0, 1], ["DC link", "sinks"])
    ax.set_xlim(-0.6, 1.6)
    rel = e["residual"] / e["dc"] if e["dc"] != 0 else math.nan
    finish(
        ax,
        None,
        "energy over the run (mJ)",
        f"Energy balance: residual {1e3 * e['residual']:.3g} mJ = {100 * rel:.2g} % of DC",
        loc="outside",
    )
    return fig


# --------------------------------------------------------------------------------------
# the state-space model
# --------------------------------------------------------------------------------------
def _current_step(motor, Vdc, theta_e, Ts, t_end, method):
    """Locked-rotor two-phase current step of the state-space model: (t, i_a)."""
    n = max(int(math.ceil(t_end / Ts)), 1)
    x = simulate_statespace(
        motor,
        [0.0, 0.0, 0.0, 0.0, theta_e],
        [Vdc / 2.0, -Vdc / 2.0, 0.0, 0.0],
        Ts,
        n,
        method,
        locked_rotor=True,
    )
    return Ts * np.arange(n + 1), x[:, 0]


def _step_error(Ai, Bi, u, Ts, t_end, tau, I_end, method):
    """Largest error of the discretised current step at the samples (% of the final value)."""
    Ad, Bd = discretise(Ai, Bi, Ts, method)
    x, worst = np.zeros(Ai.shape[0]), 0.0
    for step in range(1, int(math.ceil(t_end / Ts)) + 1):
        x = Ad @ x + Bd @ u
        worst = max(worst, abs(x[0] - I_end * (1.0 - math.exp(-step * Ts / tau))))
    return 100.0 * worst / I_end


def euler_vs_zoh(motor=None, drive=None, *, Ts=None, Ts_max=None, theta_e=math.pi / 3):
    """Forward Euler (the paper's ``A_d = I + Ts A``) against the exact ZOH discretisation.

    Parameters
    ----------
    motor : MotorPars or None
        Motor; ``None``: the paper's.
    drive : DrivePars or None
        Drive (its ``Vdc`` for the step and ``T_pwm`` as the paper's step); ``None``:
        12 V, 20 kHz.
    Ts : sequence of float or None
        Sampling periods (s) for the step responses; ``None``: the PWM period, 0.8 and
        1.15 times the Euler limit ``2 Ls / R``.
    Ts_max : float or None
        Right end of the sweep (s); ``None``: 1.6 times the limit.
    theta_e : float
        Electrical angle (rad) at which the matrices are frozen (60 deg: phase a at +1,
        b at -1).

    Returns
    -------
    matplotlib.figure.Figure
        Left: locked-rotor current step ``i_a`` (A) for ``V_a = -V_b = Vdc/2`` against
        time (ms), exact, ZOH and Euler samples. Middle: largest error of that step
        response at the samples (% of its final value) against ``Ts`` (us) below the
        Euler limit; ZOH is exact up to round-off.
        Right: spectral radius of ``A_d`` of ``A[:4, :4]`` against ``Ts`` (us), with the
        limit ``2 Ls / R`` and the PWM period marked.
    """
    motor = MotorPars() if motor is None else motor
    drive = DrivePars() if drive is None else drive
    lim = euler_stability_limit(motor)
    Ts_list = (drive.T_pwm, 0.8 * lim, 1.15 * lim) if Ts is None else tuple(Ts)
    Ts_max = 1.6 * lim if Ts_max is None else float(Ts_max)
    I_end = drive.Vdc / (2.0 * motor.R)
    tau = motor.tau_e
    t_end = 8.0 * tau

    fig, axes = figure(1, 3, width=13.5, height=4.0)
    ax0, ax1, ax2 = axes[0]
    tc = np.linspace(0.0, t_end, 400)
    ax0.plot(1e3 * tc, I_end * (1 - np.exp(-tc / tau)), color="k", lw=2, label="exact")
    for j, ts in enumerate(Ts_list):
        t, i_e = _current_step(motor, drive.Vdc, theta_e, ts, t_end, "euler")
        ax0.plot(
            1e3 * t, i_e, "o-", color=f"C{j}", ms=3.5, lw=1, label=f"Euler, Ts = {ts * 1e6:.3g} us"
        )
        t, i_z = _current_step(motor, drive.Vdc, theta_e, ts, t_end, "zoh")
        ax0.plot(1e3 * t, i_z, "x", color=f"C{j}", ms=6, label="ZOH, same Ts" if j == 0 else None)
    ax0.set_ylim(-0.6 * I_end, 2.2 * I_end)
    ax0.set_xlim(0, 1e3 * t_end)
    finish(ax0, TIME_LABEL, "$i_a$ (A)", "Locked-rotor current step", loc="upper right")

    A, B = paper_matrices(motor, theta_e, printed=False)
    Ai, Bi = A[:3, :3], B[:3, :3]
    u = np.array([drive.Vdc / 2.0, -drive.Vdc / 2.0, 0.0])
    grid = np.linspace(Ts_max / 200.0, Ts_max, 200)
    stable = grid[grid < lim]  # beyond the limit the Euler error grows without bound
    err = {
        m: np.array([_step_error(Ai, Bi, u, ts, t_end, tau, I_end, m) for ts in stable])
        for m in ("euler", "zoh")
    }
    ax1.plot(1e6 * stable, err["euler"], color="C0", lw=1.8, label="Euler")
    ax1.plot(
        1e6 * stable,
        err["zoh"],
        color="C1",
        lw=1.8,
        label=f"ZOH (max {np.max(err['zoh']):.1e} %: round-off)",
    )
    e_pwm = _step_error(Ai, Bi, u, drive.T_pwm, t_end, tau, I_end, "euler")
    ax1.plot(1e6 * drive.T_pwm, e_pwm, "o", color="C0")
    ax1.annotate(
        f" {e_pwm:.2g} % at 1/f_pwm", (1e6 * drive.T_pwm, e_pwm), fontsize="small", va="bottom"
    )
    ax1.axvline(1e6 * lim, color="C3", ls="--", label=f"2 Ls/R = {lim * 1e6:.4g} us")
    ax1.axvline(
        1e6 * drive.T_pwm, color="0.3", ls=":", label=f"1/f_pwm = {drive.T_pwm * 1e6:.3g} us"
    )
    finish(
        ax1,
        "sampling period Ts (us)",
        "max error of the step (% of final)",
        "Accuracy below the Euler limit",
        loc="upper left",
    )

    A4 = A[:4, :4]
    for method, c in (("euler", "C0"), ("zoh", "C1")):
        ax2.plot(
            1e6 * grid,
            spectral_radius(A4, grid, method),
            color=c,
            lw=1.8,
            label="Euler" if method == "euler" else "ZOH",
        )
    ax2.axhline(1.0, color="k", lw=0.8)
    ax2.axvline(1e6 * lim, color="C3", ls="--", label="2 Ls/R")
    ax2.axvline(1e6 * drive.T_pwm, color="0.3", ls=":", label="1/f_pwm")
    finish(
        ax2,
        "sampling period Ts (us)",
        r"spectral radius of $A_d$ (-)",
        r"Stability of $A_d$ ($A[:4,:4]$)",
        loc="upper left",
    )
    return fig


def statespace_states(runs, Ts, *, states=("omega", "theta_e"), title=None):
    """Chosen states of one or more state-space runs against time.

    Parameters
    ----------
    runs : mapping of str to array_like
        Label -> states of :func:`~bldc_course.statespace.simulate_statespace`, shape
        ``(n + 1, 5)``, row k at ``t = k Ts``.
    Ts : float
        Step of the runs (s).
    states : sequence of str
        Names from ``STATE_NAMES`` (``i_a, i_b, i_c, omega, theta_e``), one panel each.
    title : str or None
        Title over the top panel.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per state (SI units) against time (s).
    """
    if not isinstance(runs, Mapping) or not runs:
        raise ValueError("runs: give a non-empty mapping label -> (n + 1, 5) state array")
    unknown = [s for s in states if s not in STATE_NAMES]
    if unknown:
        raise ValueError(f"states = {states!r}: unknown {unknown}, allowed are {STATE_NAMES}")
    fig, axes = figure(len(states), 1, width=8.5, height=2.4 * len(states) + 0.6, sharex=True)
    for row, name in enumerate(states):
        ax = axes[row, 0]
        col = STATE_NAMES.index(name)
        for j, (label, x) in enumerate(runs.items()):
            x = np.asarray(x)
            ax.plot(Ts * np.arange(x.shape[0]), x[:, col], color=f"C{j}", lw=1.6, label=label)
        finish(
            ax,
            "time t (s)" if row == len(states) - 1 else None,
            f"{_STATE_TEX[name]} ({_STATE_UNITS[name]})",
            title if row == 0 else None,
            loc="best",
        )
    return fig


# --------------------------------------------------------------------------------------
# lecture 1: the shapes, the Hall sector and the torque at one angle
# --------------------------------------------------------------------------------------
def emf_torque_at(theta_e, current, motor=None, *, shape=None, n=361):
    """The back-EMF shapes with a marker at ``theta_e`` and the phase torques there.

    The phases carry the six-step currents of the Hall sector of ``theta_e``: ``+I`` into
    the high phase, ``-I`` out of the low one, 0 in the floating phase.

    Parameters
    ----------
    theta_e : float
        Electrical angle (rad).
    current : float
        Line current ``I`` (A).
    motor : MotorPars or None
        Motor (its ``ke``; its ``emf_shape`` unless ``shape`` is given); ``None``: the
        paper's.
    shape : str or None
        ``"trapezoidal"`` or ``"sinusoidal"``; ``None``: ``motor.emf_shape``.
    n : int
        Angle samples over one electrical period (-).

    Returns
    -------
    matplotlib.figure.Figure
        Left: ``f_a, f_b, f_c`` (-) against the electrical angle (deg), the Hall sector of
        ``theta_e`` shaded, a marker at ``theta_e``, and the six-step torque over the
        angle at the same line current (mN m, right axis; the currents follow the
        sector). Right: bars of each phase's torque
        ``ke f_x i_x`` and their sum (mN m).
    """
    motor = MotorPars() if motor is None else motor
    shape = motor.emf_shape if shape is None else shape
    th = float(theta_e)
    sec = int(hall_sector(th, 0))
    hi, lo = HIGH[sec], LOW[sec]
    i = np.zeros(3)
    i[hi], i[lo] = current, -current
    f_now = back_emf_shape(th, shape)
    t_x = motor.ke * f_now * i  # N m per phase
    grid = np.linspace(0.0, 2.0 * math.pi, int(n))
    f = back_emf_shape(grid, shape)
    fig, axes = figure(1, 2, width=12.0, height=3.9)
    ax, axb = axes[0]
    for x in range(3):
        ax.plot(grid * _DEG, f[:, x], color=PHASE_COLORS[x], lw=2, label=f"$f_{PHASE_NAMES[x]}$")
        ax.plot(th % (2 * math.pi) * _DEG, f_now[x], "o", color=PHASE_COLORS[x], ms=7)
    start = math.degrees(math.pi / 6.0 + sec * math.pi / 3.0) % 360.0
    for a in (start, start - 360.0):
        ax.axvspan(a, a + 60.0, color="0.6", alpha=0.2, lw=0)
    ax.axvline(th % (2 * math.pi) * _DEG, color="k", lw=1)
    ax.set_xlim(0, 360)
    ax.set_xticks(range(0, 361, 60))
    ax.set_ylim(-1.2, 1.2)
    finish(
        ax,
        r"electrical angle $\theta_e$ (deg)",
        "shape $f_x$ (-)",
        f"{shape}: Hall sector {sec}, high {PHASE_NAMES[hi]}, low {PHASE_NAMES[lo]}",
        loc="lower left",
    )
    ax2 = ax.twinx()
    secs = np.array([hall_sector(float(g), 0) for g in grid])
    rows = np.arange(grid.size)
    six_step = motor.ke * (f[rows, np.asarray(HIGH)[secs]] - f[rows, np.asarray(LOW)[secs]])
    ax2.plot(grid * _DEG, 1e3 * six_step * current, color="k", ls="--", lw=1,
             label="six-step torque over the angle")  # fmt: skip
    ax2.set_ylim(-1e3 * 2.4 * motor.ke * max(abs(current), 1e-6),
                 1e3 * 2.4 * motor.ke * max(abs(current), 1e-6))  # fmt: skip
    ax2.set_ylabel("torque (mN m)")
    ax2.legend(loc="lower right", fontsize="small")
    names = [f"phase {c}" for c in PHASE_NAMES] + ["total"]
    vals = 1e3 * np.append(t_x, t_x.sum())
    vals = np.where(np.abs(vals) < 5e-3, 0.0, vals)  # no "-0.00" for a floating phase
    axb.bar(names, vals, color=[*PHASE_COLORS, "0.3"])
    for k, v in enumerate(vals):
        axb.annotate(f"{v:.2f}", (k, v), ha="center", va="bottom" if v >= 0 else "top")
    axb.axhline(0.0, color="k", lw=0.8)
    lim = 1e3 * 2.4 * motor.ke * max(abs(current), 1e-6)
    axb.set_ylim(-lim, lim)
    finish(axb, None, r"$k_e f_x i_x$ (mN m)", f"Torque at {math.degrees(th):.1f} deg, I = "
           f"{current:g} A", legend=False)  # fmt: skip
    return fig


# --------------------------------------------------------------------------------------
# lecture 2: an open-loop six-step run at one duty and load
# --------------------------------------------------------------------------------------
def open_loop_run(result, *, load_torque=None, t_zoom=None):
    """Speed, phase currents and torque of an open-loop run.

    Parameters
    ----------
    result : Result
        A single open-loop run (:func:`~bldc_course.simulate.run_open_loop`).
    load_torque : float or None
        Constant load (N m) drawn on the torque panel.
    t_zoom : float or None
        Length (s) of the window at the end of the run for the currents and the torque;
        ``None``: the last 10 % of the run.

    Returns
    -------
    matplotlib.figure.Figure
        Speed (rad/s) over the whole run; phase currents (A) and torque (mN m, with the
        exact mean of each PWM period if sampled finer than a period) over the final
        window.
    """
    t = np.asarray(result.t)
    zoom = 0.1 * t[-1] if t_zoom is None else float(t_zoom)
    mask = t >= t[-1] - zoom
    fig, axes = figure(1, 3, width=14.0, height=3.6)
    a0, a1, a2 = axes[0]
    a0.plot(1e3 * t, series(result, "omega"), color="C0", lw=1.5, label="speed")
    finish(a0, TIME_LABEL, r"speed $\omega$ (rad/s)", "Speed", loc="lower right")
    for x, name in enumerate(("ia", "ib", "ic")):
        a1.plot(1e3 * t[mask], series(result, name)[mask], color=PHASE_COLORS[x], lw=1,
                label=f"$i_{PHASE_NAMES[x]}$")  # fmt: skip
    finish(a1, TIME_LABEL, "phase current (A)", "Currents, end of the run", loc="upper right")
    a2.plot(1e3 * t[mask], 1e3 * series(result, "torque")[mask], color="0.5", lw=0.8,
            label="instantaneous")  # fmt: skip
    f_pwm = float(result.settings.get("drive", {}).get("f_pwm", DrivePars().f_pwm))
    m = int(round(1.0 / (f_pwm * (t[1] - t[0]))))  # samples per PWM period
    n_per = (t.size - 1) // m
    if m > 1 and n_per > 0:  # exact mean of each PWM period, drawn at the period's end
        tm = series(result, "torque_mean")[1 : 1 + n_per * m].reshape(n_per, m).mean(axis=1)
        t_end = t[m : 1 + n_per * m : m]
        keep = t_end >= t[-1] - zoom
        a2.step(1e3 * t_end[keep], 1e3 * tm[keep], where="pre", color="C3", lw=1.5,
                label="PWM-period mean")  # fmt: skip
    if load_torque is not None:
        a2.axhline(1e3 * load_torque, color="k", ls="--", lw=1, label="load")
    finish(a2, TIME_LABEL, "torque (mN m)", "Torque, end of the run", loc="upper right")
    return fig
