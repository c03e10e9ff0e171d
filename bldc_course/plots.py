"""Figures for the lectures: one call, one ``matplotlib.figure.Figure``.

Every function takes SI inputs (a :class:`~bldc_course.simulate.Result`, parameter
dataclasses, seconds) and returns a Figure with labelled axes and units. Conversions
to milliseconds, degrees or rpm happen only here, at the plotting edge, and the axis
labels say so.

Each Figure is made by pyplot (so the active backend, e.g. Jupyter's inline one, draws
it) and at once closed, i.e. detached from pyplot's list of open figures: a notebook shows
it exactly once when it is the last expression of a cell, a script saves it with
``fig.savefig(...)``, and nothing accumulates in pyplot's global state. No function calls
``pyplot.show``.

The common look (figure size per panel, grid, legend, commutation marks, the time axis
of a window) lives in a few private helpers (``_figure``, ``_finish``, ``_window``,
``_commutations``), so functions added by later lectures share it.

Functions
---------
back_emf_shapes     f_a, f_b, f_c over one electrical period, Hall sectors, six-step table.
phase_currents      i_a, i_b, i_c of a run, commutations marked.
terminal_voltages   v_aN, v_bN, v_cN with the floating phase, its diode clamps and current.
torque              instantaneous torque and its exact bin means.
speed               mechanical speed of one or more runs (rad/s, rpm on the right).
energy_bars         energy drawn from the DC link against where it went.
euler_vs_zoh        forward Euler against the exact (ZOH) discretisation: accuracy, stability.
statespace_states   states of :func:`~bldc_course.statespace.simulate_statespace` runs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np

from .inverter import HIGH, LOW
from .params import DrivePars, MotorPars
from .plant import back_emf_shape, hall_sector
from .statespace import (
    STATE_NAMES,
    discretise,
    euler_stability_limit,
    paper_matrices,
    simulate_statespace,
    spectral_radius,
)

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
]

#: Colours of phases a, b, c in every figure.
PHASE_COLORS = ("C0", "C1", "C2")
#: Names of the phases, in order.
PHASE_NAMES = ("a", "b", "c")

_DEG = 180.0 / math.pi
_RPM = 60.0 / (2.0 * math.pi)  # rpm per rad/s
_TIME_LABEL = "time t (ms)"
_STATE_UNITS = {"i_a": "A", "i_b": "A", "i_c": "A", "omega": "rad/s", "theta_e": "rad"}
_STATE_TEX = {
    "i_a": "$i_a$",
    "i_b": "$i_b$",
    "i_c": "$i_c$",
    "omega": r"$\omega$",
    "theta_e": r"$\theta_e$",
}


# --------------------------------------------------------------------------------------
# shared helpers: the common look of every figure
# --------------------------------------------------------------------------------------
def _figure(nrows=1, ncols=1, *, width=None, height=None, sharex=False, squeeze=False):
    """A constrained-layout Figure and its axes (2-D array unless ``squeeze``)."""
    width = 4.2 * ncols + 1.5 if width is None else width
    height = 2.5 * nrows + 0.6 if height is None else height
    fig = plt.figure(figsize=(width, height), layout="constrained")
    plt.close(fig)  # detached from pyplot: shown once as a cell's value, never twice
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=squeeze)
    return fig, axes


def _finish(ax, xlabel=None, ylabel=None, title=None, *, legend=True, loc="best"):
    """Labels, a light grid and (if anything is labelled) a legend; ``loc="outside"``
    puts the legend to the right of the axes, clear of the data."""
    if xlabel is not None:
        ax.set_xlabel(xlabel)
    if ylabel is not None:
        ax.set_ylabel(ylabel)
    if title is not None:
        ax.set_title(title, fontsize="medium")
    ax.grid(True, alpha=0.3)
    if legend and ax.get_legend_handles_labels()[0]:
        if loc == "outside":
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
        else:
            ax.legend(loc=loc, fontsize="small", framealpha=0.85)
    return ax


def _series(result, name, k=0):
    """Series ``name`` of candidate ``k`` as a 1-D array (a single run has 1-D series)."""
    x = np.asarray(getattr(result, name))
    return x if x.ndim == 1 else x[k]


def _n_candidates(result):
    x = np.asarray(result.omega)
    return 1 if x.ndim == 1 else x.shape[0]


def _window(result, t_window=None):
    """Sample mask of ``t_window = (t0, t1)`` (s; ``None``: all) and the time in ms."""
    t = np.asarray(result.t)
    if t_window is None:
        mask = np.ones(t.shape, dtype=bool)
    else:
        t0, t1 = (float(v) for v in t_window)
        if not t1 > t0:
            raise ValueError(f"t_window = {t_window!r}: needs t0 < t1 (s)")
        mask = (t >= t0) & (t <= t1)
        if np.count_nonzero(mask) < 2:
            raise ValueError(
                f"t_window = {t_window!r} s holds fewer than two samples of a run "
                f"sampled from {t[0]:g} s to {t[-1]:g} s every {t[1] - t[0]:g} s"
            )
    return mask, 1e3 * t[mask]


def _vdc(result):
    return float(result.settings.get("drive", {}).get("Vdc", DrivePars().Vdc))


def _is_six_step(result):
    return result.settings.get("scheme", "six-step") == "six-step"


def _commutations(ax, result, mask, k=0, label=True):
    """Dotted vertical lines at the Hall commutations inside the window."""
    s = _series(result, "sector", k)[mask]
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
    s = _series(result, "sector", k).astype(int) % 6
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


# --------------------------------------------------------------------------------------
# the motor
# --------------------------------------------------------------------------------------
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
    fig, axes = _figure(width=8.5, height=3.8)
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
    _finish(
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
    mask, t = _window(result, t_window)
    fig, axes = _figure(width=9.5, height=3.4)
    ax = axes[0, 0]
    for x, name in enumerate(("ia", "ib", "ic")):
        ax.plot(
            t,
            _series(result, name, k)[mask],
            color=PHASE_COLORS[x],
            lw=1.2,
            label=f"$i_{PHASE_NAMES[x]}$",
        )
    if _is_six_step(result):
        _commutations(ax, result, mask, k)
    ax.axhline(0.0, color="k", lw=0.6)
    _finish(ax, _TIME_LABEL, "phase current (A)", "Phase currents", loc="outside")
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
    mask, t = _window(result, t_window)
    Vdc = _vdc(result)
    fig, axes = _figure(2, 1, width=9.5, height=5.6, sharex=True)
    axv, axi = axes[0, 0], axes[1, 0]
    V = np.stack([_series(result, n, k)[mask] for n in ("va", "vb", "vc")])
    I = np.stack([_series(result, n, k)[mask] for n in ("ia", "ib", "ic")])
    for x in range(3):
        axv.plot(
            t, V[x], color=PHASE_COLORS[x], lw=0.9, alpha=0.8, label=f"$v_{{{PHASE_NAMES[x]}N}}$"
        )
        axi.plot(t, I[x], color=PHASE_COLORS[x], lw=1.2, label=f"$i_{PHASE_NAMES[x]}$")
    for rail in (0.0, Vdc):
        axv.axhline(rail, color="k", lw=1.0, ls="--")
    axv.text(t[0], Vdc, f" Vdc = {Vdc:g} V (upper diode)", va="bottom", fontsize="small")
    axv.text(t[0], 0.0, " 0 V (lower diode)", va="top", fontsize="small")
    if _is_six_step(result):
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
    _finish(
        axv,
        None,
        "terminal voltage (V)",
        "Terminal voltages from the DC-link minus rail",
        loc="outside",
    )
    axi.axhline(0.0, color="k", lw=0.6)
    _finish(axi, _TIME_LABEL, "phase current (A)", loc="outside")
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
    mask, t = _window(result, t_window)
    tt = np.asarray(result.t)
    dt = float(tt[1] - tt[0])
    f_pwm = float(result.settings.get("drive", {}).get("f_pwm", DrivePars().f_pwm))
    bw = 1.0 / f_pwm if bin_width is None else float(bin_width)
    m = max(int(round(bw / dt)), 1)
    te = 1e3 * _series(result, "torque", k)
    tm = 1e3 * _series(result, "torque_mean", k)
    # the sample i holds the exact mean over (t_{i-1}, t_i]: average m of them per bin
    n_bins = (tm.size - 1) // m
    bins = tm[1 : 1 + n_bins * m].reshape(n_bins, m).mean(axis=1)
    t_edges = 1e3 * tt[0 : 1 + n_bins * m : m]
    fig, axes = _figure(width=9.5, height=3.6)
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
    if _is_six_step(result):
        _commutations(ax, result, mask, k)
    _finish(ax, _TIME_LABEL, "torque $T_e$ (mN m)", "Electromagnetic torque", loc="outside")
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
    fig, axes = _figure(width=9.5, height=3.4)
    ax = axes[0, 0]
    lines = []
    for r in runs:
        mask, t = _window(r, t_window)
        for k in range(_n_candidates(r)):
            lines.append((t, _series(r, "omega", k)[mask]))
    if labels is not None and len(labels) != len(lines):
        raise ValueError(f"labels: {len(labels)} given for {len(lines)} speed curves")
    for j, (t, w) in enumerate(lines):
        ax.plot(t, w, lw=1.4, color=f"C{j % 10}", label=None if labels is None else labels[j])
    for j, (name, value) in enumerate((references or {}).items()):
        ax.axhline(value, color="0.3", lw=1.0, ls=("--", "-.", ":")[j % 3], label=name)
    sec = ax.secondary_yaxis("right", functions=(lambda w: w * _RPM, lambda n: n / _RPM))
    sec.set_ylabel("speed (rpm)")
    _finish(ax, _TIME_LABEL, r"mechanical speed $\omega$ (rad/s)", "Rotor speed", loc="best")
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
    fig, axes = _figure(width=7.5, height=4.2)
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
    _finish(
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

    fig, axes = _figure(1, 3, width=13.5, height=4.0)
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
    _finish(ax0, _TIME_LABEL, "$i_a$ (A)", "Locked-rotor current step", loc="upper right")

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
    _finish(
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
    _finish(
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
    fig, axes = _figure(len(states), 1, width=8.5, height=2.4 * len(states) + 0.6, sharex=True)
    for row, name in enumerate(states):
        ax = axes[row, 0]
        col = STATE_NAMES.index(name)
        for j, (label, x) in enumerate(runs.items()):
            x = np.asarray(x)
            ax.plot(Ts * np.arange(x.shape[0]), x[:, col], color=f"C{j}", lw=1.6, label=label)
        _finish(
            ax,
            "time t (s)" if row == len(states) - 1 else None,
            f"{_STATE_TEX[name]} ({_STATE_UNITS[name]})",
            title if row == 0 else None,
            loc="best",
        )
    return fig


# --------------------------------------------------------------------------------------
# tuning: Pareto fronts, hypervolume, responses of chosen solutions (lectures 4 and 5)
# --------------------------------------------------------------------------------------
__all__ += [
    "pareto_front",
    "hypervolume_history",
    "position_responses",
    "torque_profiles",
    "fronts_compared",
    "torque_spectrum",
    "energy_bands",
    "objective_shifts",
    "candidate_view",
]

_IAE_LABEL = r"$f_1$ = IAE of position (rad s)"
_THD_LABEL = r"$f_2$ = torque distortion (-)"
#: Marker and colour of the solutions :func:`~bldc_course.tuning.select_solutions` picks.
_CHOICE_STYLE = {"min_f1": ("o", "C3"), "knee": ("D", "C2"), "min_f2": ("s", "C0")}


def _front_xf(run):
    """``(X, F)`` of a TuningRun or of a pair ``(X, F)`` (gains, objectives) as arrays."""
    if hasattr(run, "X") and hasattr(run, "F"):
        X, F = run.X, run.F
    else:
        X, F = run
    X = np.asarray(X, dtype=float).reshape(-1, 3)
    F = np.asarray(F, dtype=float).reshape(-1, 2)
    if len(X) != len(F):
        raise ValueError(f"run: {len(X)} gain rows but {len(F)} objective rows")
    return X, F


def _choice_items(choices, F):
    """``[(name, index)]`` from a select_solutions dict, or from indices/a mapping."""
    if choices is None:
        return []
    if isinstance(choices, Mapping):
        items = [(str(k), int(getattr(v, "index", v))) for k, v in choices.items()]
    else:
        items = [(f"solution {int(i) + 1}", int(i)) for i in choices]
    for name, i in items:
        if not 0 <= i < len(F):
            raise ValueError(f"choices: {name} has index {i}, the front has {len(F)} points")
    return items


def _limits(ax, P, margin=0.12):
    """Axis limits around the points ``P`` (k, 2) with a relative margin."""
    lo, hi = P.min(axis=0), P.max(axis=0)
    span = np.where(hi > lo, hi - lo, np.maximum(np.abs(hi), 1e-12) * 0.01)
    ax.set_xlim(lo[0] - margin * span[0], hi[0] + margin * span[0])
    ax.set_ylim(lo[1] - margin * span[1], hi[1] + margin * span[1])


def _draw_front(ax, F, *, color="k", label=None, numbers=True, marker="o", ls="-"):
    """A front as a line through its points (sorted by f1), numbered from 1."""
    o = np.argsort(F[:, 0], kind="stable")
    ax.plot(F[o, 0], F[o, 1], ls=ls, marker=marker, color=color, lw=1.2, ms=5, label=label)
    if numbers:
        for i, (f1, f2) in enumerate(F):
            ax.annotate(
                str(i + 1),
                (f1, f2),
                textcoords="offset points",
                xytext=(5, 4),
                fontsize="small",
                color=color,
            )


def pareto_front(run, *, choices=None, extra=None, show_evaluated=True, title=None):
    """The final front of a tuning run, each solution numbered (the paper's Figs. 6-7).

    Parameters
    ----------
    run : TuningRun or tuple
        A run of :func:`~bldc_course.tuning.tune` / :func:`~bldc_course.tuning.load_run`,
        or a pair ``(X, F)`` of a front: gains (m, 3) and objectives (m, 2) [IAE (rad s),
        torque distortion (-)]. Row ``i`` is labelled ``i + 1`` (a run's front is sorted
        by f1, so the numbers are the paper's solution numbers).
    choices : dict or sequence of int, optional
        Solutions to highlight: the dict of :func:`~bldc_course.tuning.select_solutions`
        (``name -> Choice``), a mapping ``name -> index``, or a sequence of indices.
    extra : mapping of str to array_like, optional
        More points to draw, label -> objectives (k, 2) [rad s, -] (e.g. the same gains
        on a perturbed motor).
    show_evaluated : bool
        With a TuningRun: add a second panel with every feasible candidate the run
        evaluated, coloured by generation, with the front on top (log axes).
    title : str, optional
        Title of the front panel.

    Returns
    -------
    matplotlib.figure.Figure
        Left: the front, f2 (-) against f1 (rad s), numbered; chosen solutions ringed.
        Right (optional): all feasible evaluations.
    """
    from matplotlib import ticker

    X, F = _front_xf(run)
    if len(F) == 0:
        raise ValueError("run: the front is empty, nothing to draw")
    evaluated = show_evaluated and hasattr(run, "eval_F")
    fig, axes = _figure(1, 2 if evaluated else 1, width=12.5 if evaluated else 7.0, height=4.6)
    ax = axes[0, 0]
    pts = [F]
    _draw_front(ax, F, label=f"Pareto front ({len(F)} solutions)")
    for j, (name, i) in enumerate(_choice_items(choices, F)):
        marker, color = _CHOICE_STYLE.get(name, ("o", f"C{(j + 4) % 10}"))
        ax.plot(
            F[i, 0],
            F[i, 1],
            marker=marker,
            ms=13,
            mfc="none",
            mec=color,
            mew=2.2,
            ls="none",
            label=f"{name}: solution {i + 1}",
        )
    for j, (name, P) in enumerate((extra or {}).items()):
        P = np.asarray(P, dtype=float).reshape(-1, 2)
        ax.plot(P[:, 0], P[:, 1], marker="x", ls="none", ms=8, mew=1.8, color=f"C{(j + 5) % 10}",
                label=name)  # fmt: skip
        pts.append(P)
    _limits(ax, np.vstack(pts))
    ax.ticklabel_format(axis="x", style="plain", useOffset=False)
    _finish(ax, _IAE_LABEL, _THD_LABEL, title or "Pareto front, solutions numbered by f1")
    if evaluated:
        ax2 = axes[0, 1]
        ok = ~np.asarray(run.eval_failed, dtype=bool)
        Fe = np.asarray(run.eval_F)[ok]
        gen = np.asarray(run.eval_generation)[ok]
        sc = ax2.scatter(Fe[:, 0], Fe[:, 1], c=gen, s=14, cmap="viridis", alpha=0.8,
                         label=f"evaluated, feasible ({len(Fe)})")  # fmt: skip
        _draw_front(ax2, F, numbers=False, label="final front")
        n_failed = int(np.count_nonzero(~ok))
        if n_failed:
            ax2.plot([], [], ls="none", label=f"failed (penalised, not shown): {n_failed}")
        ax2.set_xscale("log")
        ax2.set_yscale("log")
        fmt = ticker.FuncFormatter(lambda v, _pos: f"{v:.3g}")
        for axis in (ax2.xaxis, ax2.yaxis):
            axis.set_major_locator(ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(fmt)
            axis.set_minor_formatter(ticker.NullFormatter())
        fig.colorbar(sc, ax=ax2, label="generation (-)")
        _finish(ax2, _IAE_LABEL, _THD_LABEL, "Every evaluated candidate (log axes)")
    return fig


def hypervolume_history(run, *, title=None):
    """Hypervolume per generation: the archive's and the population front's.

    Parameters
    ----------
    run : TuningRun
        A run; its ``hv_archive`` and ``hv_population`` (rad s) against ``ref_point``.
    title : str, optional
        Title; default names the reference point.

    Returns
    -------
    matplotlib.figure.Figure
        Hypervolume (rad s) against generation (-): the archive of every non-dominated
        candidate found so far (never decreases) and the front of the surviving population
        (may dip when crowding truncation drops a point); dips are marked.
    """
    g = np.asarray(run.generations)
    hp = np.asarray(run.hv_population, dtype=float)
    ha = np.asarray(run.hv_archive, dtype=float)
    if g.size == 0:
        raise ValueError("run: the history is empty, nothing to draw")
    fig, axes = _figure(width=8.0, height=3.8)
    ax = axes[0, 0]
    ax.step(g, ha, where="post", color="k", lw=2.0, label="archive (all non-dominated so far)")
    ax.plot(g, hp, "o-", color="C1", ms=4, lw=1.0, label="population front")
    dips = np.flatnonzero(np.diff(hp) < 0) + 1
    if dips.size:
        ax.plot(g[dips], hp[dips], "x", color="C3", ms=9, mew=2,
                label=f"population front dips ({dips.size})")  # fmt: skip
    ref = np.asarray(run.ref_point, dtype=float)
    ax.ticklabel_format(axis="y", style="plain", useOffset=False)
    _finish(
        ax,
        "generation (-)",
        "hypervolume (rad s)",
        title or f"Hypervolume against the reference point ({ref[0]:.4g} rad s, {ref[1]:.4g})",
        loc="lower right",
    )
    return fig


def _curves(results, labels, name):
    """``[(result, k, label)]`` for every candidate of every run; labels checked."""
    runs = [results] if not isinstance(results, Sequence) else list(results)
    if not runs:
        raise ValueError("results: give at least one Result")
    items = [(r, k) for r in runs for k in range(_n_candidates(r))]
    if labels is not None and len(labels) != len(items):
        raise ValueError(f"labels: {len(labels)} given for {len(items)} {name} curves")
    labels = [f"{name} {j + 1}" for j in range(len(items))] if labels is None else list(labels)
    return [(r, k, lab) for (r, k), lab in zip(items, labels, strict=True)]


def position_responses(results, labels=None, *, t_window=None, title=None):
    """Position responses of chosen solutions against the reference (the paper's Figs. 8, 10).

    Parameters
    ----------
    results : Result or sequence of Result
        Closed-loop runs of :func:`~bldc_course.simulate.simulate`; every candidate of a
        batch is a curve.
    labels : sequence of str, optional
        One label per curve.
    t_window : (float, float), optional
        Time window (s); default the whole run.
    title : str, optional
        Title of the top panel.

    Returns
    -------
    matplotlib.figure.Figure
        Top: reference and mechanical position (rad) against time (ms). Bottom: the error
        ``theta_ref - theta_m`` (rad) on a symmetric-log axis (linear within +-1 mrad), so
        that the moves and the steady-state error show together.
    """
    items = _curves(results, labels, "solution")
    fig, axes = _figure(2, 1, width=9.5, height=6.0, sharex=True)
    ax, axe = axes[0, 0], axes[1, 0]
    drawn_refs = []
    for j, (r, k, lab) in enumerate(items):
        mask, t = _window(r, t_window)
        ref = _series(r, "theta_ref", k)[mask]
        if not any(len(d) == len(ref) and np.array_equal(d, ref) for d in drawn_refs):
            ax.plot(t, ref, color="k", lw=1.2, ls="--",
                    label="reference $\\theta_{ref}$" if not drawn_refs else None)  # fmt: skip
            drawn_refs.append(ref)
        th = _series(r, "theta_m", k)[mask]
        ax.plot(t, th, color=f"C{j % 10}", lw=1.4, label=lab)
        axe.plot(t, ref - th, color=f"C{j % 10}", lw=1.2, label=lab)
    _finish(ax, None, r"position $\theta_m$ (rad)", title or "Tracked position", loc="outside")
    axe.set_yscale("symlog", linthresh=1e-3)
    axe.axhline(0.0, color="k", lw=0.6)
    _finish(axe, _TIME_LABEL, r"error $\theta_{ref} - \theta_m$ (rad)", legend=False)
    return fig


def _low_band(x, fs, f_cut):
    """The part of ``x`` at or below ``f_cut`` (ideal DFT low-pass, mean kept)."""
    X = np.fft.rfft(x - x.mean())
    f = np.fft.rfftfreq(x.size, 1.0 / fs)
    X[f > f_cut] = 0.0
    return np.fft.irfft(X, n=x.size) + x.mean()


def torque_profiles(results, labels=None, *, t_window=None, f_cut=None, title=None):
    """Torque profiles of chosen solutions, one panel each (the paper's Figs. 9, 11).

    Parameters
    ----------
    results : Result or sequence of Result
        Closed-loop runs; every candidate of a batch gets a panel.
    labels : sequence of str, optional
        One label per panel.
    t_window : (float, float), optional
        Time window (s); default the whole run.
    f_cut : float, optional
        Draw also the part of the torque at or below ``f_cut`` (Hz), the "demanded"
        band of the objective f2 (an ideal DFT low-pass of the bin means over the whole
        run); what lies above it is what f2 counts as ripple.
    title : str, optional
        Title over the top panel.

    Returns
    -------
    matplotlib.figure.Figure
        Exact bin means of the electromagnetic torque (mN m, bins of the output interval)
        against time (ms); each panel names its f1 (rad s) and f2 (-) when the result
        carries objectives.
    """
    items = _curves(results, labels, "solution")
    n = len(items)
    fig, axes = _figure(n, 1, width=9.5, height=2.0 * n + 0.9, sharex=True)
    for j, (r, k, lab) in enumerate(items):
        ax = axes[j, 0]
        mask, t = _window(r, t_window)
        tm = _series(r, "torque_mean", k)
        ax.plot(t, 1e3 * tm[mask], color=f"C{j % 10}", lw=0.8, label=lab)
        if f_cut is not None:
            tt = np.asarray(r.t)
            low = np.empty_like(tm)
            low[0] = tm[0]
            low[1:] = _low_band(tm[1:], 1.0 / float(tt[1] - tt[0]), float(f_cut))
            ax.plot(t, 1e3 * low[mask], color="k", lw=1.3, label=f"part at or below {f_cut:g} Hz")
        obj = getattr(r, "objectives", None) or {}
        if "iae" in obj and "thd" in obj:
            f1 = float(np.asarray(obj["iae"]).reshape(-1)[k])
            f2 = float(np.asarray(obj["thd"]).reshape(-1)[k])
            lab = f"{lab}: f1 = {f1:.5g} rad s, f2 = {f2:.4g}"
        ax.axhline(0.0, color="k", lw=0.5)
        _finish(
            ax,
            _TIME_LABEL if j == n - 1 else None,
            "$T_e$ (mN m)",
            (title + "\n" if (title and j == 0) else "") + lab,
            loc="upper right",
        )
    return fig


def _default_common_ref(fronts):
    """Common reference point: the worst f1, f2 over the fronts plus 10 % of their spread."""
    P = np.vstack(fronts)
    hi, lo = P.max(axis=0), P.min(axis=0)
    margin = 0.1 * np.where(hi > lo, hi - lo, np.maximum(np.abs(hi), 1e-12))
    return hi + margin


def fronts_compared(runs, labels=None, *, ref_point=None, numbers=True, title=None):
    """Several fronts on common axes and their hypervolumes against one reference point.

    Parameters
    ----------
    runs : mapping of str to TuningRun, or sequence
        Label -> run (or pair ``(X, F)``); or a sequence of them with ``labels``.
    labels : sequence of str, optional
        Labels when ``runs`` is a sequence.
    ref_point : array_like, optional
        Common reference point [f1 (rad s), f2 (-)]. Default: the largest f1 and f2 over
        all fronts plus 10 % of their spread (each run's own reference point differs, so
        its stored hypervolumes cannot be compared).
    numbers : bool
        Number the solutions of each front (1 = smallest f1).
    title : str, optional
        Title of the front panel.

    Returns
    -------
    matplotlib.figure.Figure
        Left: the fronts, f2 (-) against f1 (rad s), numbered, with the reference point.
        Right: the hypervolume of each front (rad s) against that reference point.
    """
    from .tuning import hypervolume

    if isinstance(runs, Mapping):
        labels = list(runs.keys())
        runs = list(runs.values())
    else:
        runs = list(runs)
        if labels is None or len(labels) != len(runs):
            raise ValueError("labels: give one label per run (or pass a mapping)")
    if not runs:
        raise ValueError("runs: nothing to compare")
    fronts = [_front_xf(r)[1] for r in runs]
    if any(len(F) == 0 for F in fronts):
        raise ValueError("runs: a front is empty")
    ref = _default_common_ref(fronts) if ref_point is None else np.asarray(ref_point, float)
    hv = [hypervolume(F, ref) for F in fronts]
    fig, axes = _figure(1, 2, width=13.0, height=4.8)
    ax, axb = axes[0]
    markers = "os^Dv<>p"
    for j, (F, lab) in enumerate(zip(fronts, labels, strict=True)):
        _draw_front(ax, F, color=f"C{j % 10}", label=lab, marker=markers[j % len(markers)],
                    numbers=numbers)  # fmt: skip
    ax.plot(*ref, "k+", ms=12, mew=2, label="common reference point")
    _limits(ax, np.vstack(fronts + [ref[None, :]]), margin=0.06)
    ax.ticklabel_format(axis="x", style="plain", useOffset=False)
    _finish(ax, _IAE_LABEL, _THD_LABEL, title or "Fronts on common axes")
    bars = axb.bar(range(len(hv)), hv, color=[f"C{j % 10}" for j in range(len(hv))])
    for b, v in zip(bars, hv, strict=True):
        axb.annotate(f"{v:.4g}", (b.get_x() + b.get_width() / 2, v), ha="center", va="bottom",
                     fontsize="small")  # fmt: skip
    axb.set_xticks(range(len(hv)), labels, rotation=15, ha="right")
    _finish(
        axb,
        None,
        "hypervolume (rad s)",
        f"Hypervolume, reference ({ref[0]:.4g} rad s, {ref[1]:.4g})",
        legend=False,
    )
    return fig


def _energy_spectrum(result, k=0):
    """One-sided energy spectrum of the torque bin means (N^2 m^2 s per bin), DC removed.

    Returns ``(f (Hz), E (N^2 m^2 s), intra (N^2 m^2 s))``: ``intra`` is the energy inside
    the bins (above fs/2, mostly PWM), from the exact bin means of torque^2.
    """
    tt = np.asarray(result.t)
    fs = 1.0 / float(tt[1] - tt[0])
    x = _series(result, "torque_mean", k)[1:]
    sq = _series(result, "torque_sq_mean", k)[1:]
    n = x.size
    X = np.fft.rfft(x - x.mean())
    w = np.full(X.size, 2.0)
    w[0] = 1.0
    if n % 2 == 0:
        w[-1] = 1.0
    E = w * (X.real**2 + X.imag**2) / (n * fs)
    intra = float(np.sum(np.maximum(sq - x * x, 0.0)) / fs)
    return np.fft.rfftfreq(n, 1.0 / fs), E, intra


def torque_spectrum(results, labels=None, *, f_cut=50.0, marks=None, n_bands=60, title=None):
    """Where the torque's energy lies: the spectrum behind the objective f2.

    Parameters
    ----------
    results : Result or sequence of Result
        Closed-loop runs (their exact torque bin means ``torque_mean`` and
        ``torque_sq_mean``); every candidate of a batch is a curve.
    labels : sequence of str, optional
        One label per curve.
    f_cut : float
        The cutoff of f2 (Hz), drawn as a line.
    marks : mapping of str to float, optional
        Frequencies to mark, label -> Hz (e.g. the commutation frequency at the speed
        limit).
    n_bands : int
        Number of logarithmic frequency bands of the left panel (-).
    title : str, optional
        Title of the left panel.

    Returns
    -------
    matplotlib.figure.Figure
        Left: torque energy per logarithmic band ((mN m)^2 s) against frequency (Hz).
        Right: share of the AC energy at or below each frequency (-); the rest of the
        curve to 1 is the energy inside the output bins (above fs/2: PWM). At ``f_cut``
        the share ``c`` gives f2 = sqrt((1 - c) / c) (before the bin-average correction
        of :func:`~bldc_course.objectives.torque_distortion`, below 1e-4 at 50 Hz).
    """
    items = _curves(results, labels, "solution")
    fig, axes = _figure(1, 2, width=13.0, height=4.4)
    ax, axc = axes[0]
    for j, (r, k, lab) in enumerate(items):
        f, E, intra = _energy_spectrum(r, k)
        f, E = f[1:], E[1:]
        edges = np.geomspace(f[0], f[-1] * 1.0001, int(n_bands) + 1)
        idx = np.clip(np.searchsorted(edges, f, side="right") - 1, 0, len(edges) - 2)
        band = np.bincount(idx, weights=E, minlength=len(edges) - 1)
        ax.stairs(1e6 * band, edges, color=f"C{j % 10}", lw=1.4, label=lab)
        total = float(np.sum(E)) + intra
        cum = np.cumsum(E) / total
        axc.plot(f, cum, color=f"C{j % 10}", lw=1.4, label=lab)
    for ax_ in (ax, axc):
        ax_.set_xscale("log")
        ax_.axvline(f_cut, color="k", lw=1.2, ls="--", label=f"f_cut = {f_cut:g} Hz")
        for j, (name, fm) in enumerate((marks or {}).items()):
            ax_.axvline(fm, color="0.4", lw=1.0, ls=(":", "-.")[j % 2], label=name)
    ax.set_yscale("log")
    _finish(ax, "frequency f (Hz)", "energy per band ((mN m)$^2$ s)",
            title or "Torque energy spectrum", loc="lower left")  # fmt: skip
    axc.set_ylim(0.0, 1.02)
    _finish(axc, "frequency f (Hz)", "share of AC energy at or below f (-)",
            "Cumulative energy", loc="upper left")  # fmt: skip
    return fig


def energy_bands(table, edges, *, log=False, title=None):
    """Torque energy per frequency band for several cases, as grouped bars.

    Parameters
    ----------
    table : mapping of str to array_like
        Case label -> energies (N^2 m^2 s), one per band: ``len(edges) - 1`` bands, plus
        optionally one more, the energy inside the output bins (labelled "in bins").
    edges : sequence of float
        Band edges (Hz), increasing.
    log : bool
        Logarithmic energy axis (its bottom at 1e-5 of the largest bar).
    title : str, optional
        Title.

    Returns
    -------
    matplotlib.figure.Figure
        Energy ((mN m)^2 s) per band, one bar per case in each band.
    """
    edges = [float(e) for e in edges]
    names = [f"{a:g}-{b:g} Hz" for a, b in zip(edges[:-1], edges[1:], strict=True)]
    rows = {k: np.asarray(v, dtype=float).reshape(-1) for k, v in table.items()}
    if not rows:
        raise ValueError("table: give at least one case")
    m = {len(v) for v in rows.values()}
    if len(m) != 1 or m.pop() not in (len(names), len(names) + 1):
        raise ValueError(f"table: every case needs {len(names)} (or {len(names) + 1}) energies")
    if len(next(iter(rows.values()))) == len(names) + 1:
        names.append(f"in bins (> {edges[-1]:g} Hz)")
    fig, axes = _figure(width=11.0, height=4.2)
    ax = axes[0, 0]
    w = 0.8 / len(rows)
    for j, (lab, v) in enumerate(rows.items()):
        x = np.arange(len(names)) + (j - (len(rows) - 1) / 2) * w
        ax.bar(x, 1e6 * np.maximum(v, 0.0), width=w, color=f"C{j % 10}", label=lab)
    ax.set_xticks(range(len(names)), names, rotation=15, ha="right")
    if log:
        top = 1e6 * max(float(np.max(v)) for v in rows.values())
        ax.set_yscale("log")
        ax.set_ylim(1e-5 * top, 2.0 * top)
    _finish(ax, None, "torque energy ((mN m)$^2$ s)", title or "Torque energy per band",
            loc="outside")  # fmt: skip
    return fig


def objective_shifts(run, nominal, moved, *, labels=None, title=None):
    """How chosen solutions move in objective space when the plant changes.

    Parameters
    ----------
    run : TuningRun or tuple
        The nominal front (drawn as a line, numbered).
    nominal : array_like, shape (k, 2)
        Objectives [f1 (rad s), f2 (-)] of the chosen solutions on the nominal plant.
    moved : mapping of str to array_like
        Case label -> objectives (k, 2) of the same solutions on a changed plant.
    labels : sequence of str, optional
        Names of the k solutions.
    title : str, optional
        Title.

    Returns
    -------
    matplotlib.figure.Figure
        f2 (-) against f1 (rad s): the front, the nominal solutions and an arrow from each
        to where every case moves it.
    """
    _, F = _front_xf(run)
    N = np.asarray(nominal, dtype=float).reshape(-1, 2)
    labels = [f"solution {j + 1}" for j in range(len(N))] if labels is None else list(labels)
    if len(labels) != len(N):
        raise ValueError(f"labels: {len(labels)} given for {len(N)} solutions")
    fig, axes = _figure(width=9.5, height=5.0)
    ax = axes[0, 0]
    _draw_front(ax, F, color="0.5", label="nominal front")
    pts = [F, N]
    for j, lab in enumerate(labels):
        ax.plot(*N[j], marker="o", ms=10, color=f"C{j % 10}", ls="none", label=f"{lab}, nominal")
    case_markers = "xv^<>sDP*"
    for c, (case, P) in enumerate(moved.items()):
        P = np.asarray(P, dtype=float).reshape(-1, 2)
        if P.shape != N.shape:
            raise ValueError(f"moved[{case!r}] has shape {P.shape}: must be {N.shape}")
        pts.append(P)
        for j in range(len(N)):
            ax.annotate("", P[j], N[j], arrowprops={"arrowstyle": "->", "color": f"C{j % 10}",
                        "lw": 0.9, "alpha": 0.7})  # fmt: skip
            ax.plot(*P[j], marker=case_markers[c % len(case_markers)], ms=7, mew=1.5,
                    color=f"C{j % 10}", ls="none", label=case if j == 0 else None)  # fmt: skip
    _limits(ax, np.vstack(pts))
    ax.ticklabel_format(axis="x", style="plain", useOffset=False)
    _finish(ax, _IAE_LABEL, _THD_LABEL, title or "Chosen solutions on a changed plant",
            loc="outside")  # fmt: skip
    return fig


def candidate_view(result, run=None, *, title=None):
    """One candidate's response and where it lands against a front (for the widgets).

    Parameters
    ----------
    result : Result
        A single-candidate closed-loop run (its ``objectives`` give f1, f2).
    run : TuningRun or tuple, optional
        A front to draw the candidate against.
    title : str, optional
        Title over the response panels.

    Returns
    -------
    matplotlib.figure.Figure
        Left: reference and position (rad), and torque bin means (mN m) against time
        (ms). Right (with ``run``): the front, f2 (-) against f1 (rad s), and the
        candidate as a star.
    """
    obj = result.objectives
    f1 = float(np.asarray(obj["iae"]).reshape(-1)[0])
    f2 = float(np.asarray(obj["thd"]).reshape(-1)[0])
    failed = bool(np.asarray(obj["failed"]).reshape(-1)[0])
    fig = plt.figure(figsize=(13.0 if run is not None else 9.0, 5.4), layout="constrained")
    plt.close(fig)
    gs = fig.add_gridspec(2, 2 if run is not None else 1, width_ratios=[1.6, 1] if run is not None
                          else None)  # fmt: skip
    axp = fig.add_subplot(gs[0, 0])
    axt = fig.add_subplot(gs[1, 0], sharex=axp)
    mask, t = _window(result, None)
    axp.plot(t, _series(result, "theta_ref", 0)[mask], "k--", lw=1.1, label="reference")
    axp.plot(t, _series(result, "theta_m", 0)[mask], color="C0", lw=1.3, label="position")
    state = "FAILED (penalised)" if failed else f"f1 = {f1:.5g} rad s, f2 = {f2:.4g}"
    _finish(axp, None, r"position (rad)", (title + ": " if title else "") + state)
    axt.plot(t, 1e3 * _series(result, "torque_mean", 0)[mask], color="C1", lw=0.8)
    _finish(axt, _TIME_LABEL, "$T_e$ (mN m)", legend=False)
    if run is not None:
        axf = fig.add_subplot(gs[:, 1])
        _, F = _front_xf(run)
        _draw_front(axf, F, color="0.3", label="front")
        pts = [F]
        if not failed:
            axf.plot(f1, f2, marker="*", ms=16, color="C3", ls="none", label="this candidate")
            pts.append(np.array([[f1, f2]]))
        _limits(axf, np.vstack(pts))
        axf.ticklabel_format(axis="x", style="plain", useOffset=False)
        _finish(axf, _IAE_LABEL, _THD_LABEL, "Against the front")
    return fig


# --------------------------------------------------------------------------------------
# lectures 2 and 3: linear models, the speed loop and its refinement
# --------------------------------------------------------------------------------------
__all__ += [
    "bode",
    "poles",
    "step_comparison",
    "static_characteristic",
    "speed_loop_runs",
    "objective_map",
]


def _hz_grid(sys, f_range):
    """Frequency grid (Hz) for a Bode plot: given, or 4 decades below Nyquist / 1 Hz up."""
    if f_range is not None:
        f0, f1 = (float(v) for v in f_range)
    elif sys.isdtime(strict=True):
        f1 = 0.5 / sys.dt * (1.0 - 1e-6)
        f0 = f1 * 1e-4
    else:
        f0, f1 = 1.0, 1e5
    return np.logspace(math.log10(f0), math.log10(f1), 1500)


def bode(systems, *, f_range=None, margins=False, marks=None, title=None):
    """Bode diagram (magnitude in dB, phase in degrees) of SISO systems against Hz.

    Parameters
    ----------
    systems : mapping of str to control.LTI
        Label -> continuous or discrete SISO system (a discrete one is drawn up to its
        Nyquist frequency).  Magnitudes are in dB of the system's own unit ratio (e.g.
        rad/s per unit duty), so curves of different units are only compared in shape.
    f_range : (float, float) or None
        Frequency range (Hz); default 1 Hz to 100 kHz, or 4 decades below Nyquist.
    margins : bool
        Treat each system as a loop ``L`` and mark its gain crossover and phase margin
        (``control.stability_margins``).
    marks : mapping of str to float or None
        Vertical reference lines, label -> frequency (Hz), e.g. ``1/(2 pi tau_e)``.
    title : str or None
        Title over the magnitude panel.

    Returns
    -------
    matplotlib.figure.Figure
        Magnitude (dB) and phase (deg) against frequency (Hz).
    """
    import warnings

    import control as ct

    if not isinstance(systems, Mapping) or not systems:
        raise ValueError("systems: give a non-empty mapping label -> SISO system")
    fig, axes = _figure(2, 1, width=8.5, height=6.0, sharex=True)
    am, ap = axes[0, 0], axes[1, 0]
    for j, (label, sys) in enumerate(systems.items()):
        f = _hz_grid(sys, f_range)
        H = np.atleast_1d(np.squeeze(sys.frequency_response(2 * math.pi * f).complex))
        mag = 20 * np.log10(np.abs(H))
        ph = np.degrees(np.unwrap(np.angle(H)))
        if ph[0] > 90.0:  # start the phase in (-270, 90] deg
            ph -= 360.0 * np.ceil((ph[0] - 90.0) / 360.0)
        color = f"C{j % 10}"
        am.semilogx(f, mag, color=color, lw=1.5, label=label)
        ap.semilogx(f, ph, color=color, lw=1.5, label=label)
        if margins:
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore")  # python-control's 'frd' fallback notice
                _gm, pm, _sm, _wpc, wgc, _wms = ct.stability_margins(sys)
            if np.isfinite(wgc) and wgc > 0:
                fc = wgc / (2 * math.pi)
                am.axvline(fc, color=color, lw=0.8, ls=":")
                ap.axvline(fc, color=color, lw=0.8, ls=":")
                ap.annotate(
                    f"PM {pm:.0f}°",
                    xy=(fc, -180.0 + pm),
                    xytext=(4, 6 + 12 * j),
                    textcoords="offset points",
                    color=color,
                    fontsize="small",
                )
                ap.plot([fc, fc], [-180.0, -180.0 + pm], color=color, lw=2.5, alpha=0.5)
    if margins:
        am.axhline(0.0, color="0.3", lw=0.8)
        ap.axhline(-180.0, color="0.3", lw=0.8)
    for j, (name, fm) in enumerate((marks or {}).items()):
        for ax in (am, ap):
            ax.axvline(fm, color="0.35", lw=1.0, ls=("--", "-.", ":")[j % 3],
                       label=name if ax is am else None)  # fmt: skip
    _finish(am, None, "magnitude (dB)", title, loc="best")
    _finish(ap, "frequency f (Hz)", "phase (deg)", None, legend=False)
    return fig


def poles(sets, *, zeros=None, title=None):
    """Poles (crosses) and zeros (circles) in the complex s-plane.

    Parameters
    ----------
    sets : mapping of str to array_like
        Label -> poles (1/s, complex).
    zeros : mapping of str to array_like or None
        Label -> zeros (1/s, complex), drawn in the colour of the same label in ``sets``
        (or a new one).
    title : str or None
        Title.

    Returns
    -------
    matplotlib.figure.Figure
        Imaginary against real part (1/s).
    """
    if not isinstance(sets, Mapping) or not sets:
        raise ValueError("sets: give a non-empty mapping label -> poles (1/s)")
    fig, axes = _figure(width=7.5, height=4.2)
    ax = axes[0, 0]
    labels = list(sets)
    for j, (label, p) in enumerate(sets.items()):
        p = np.atleast_1d(np.asarray(p, dtype=complex))
        ax.plot(p.real, p.imag, "x", ms=9, mew=2, color=f"C{j % 10}", label=f"{label}: poles")
    for label, z in (zeros or {}).items():
        j = labels.index(label) if label in labels else len(labels)
        z = np.atleast_1d(np.asarray(z, dtype=complex))
        if z.size:
            ax.plot(z.real, z.imag, "o", ms=8, mfc="none", mew=1.5, color=f"C{j % 10}",
                    label=f"{label}: zeros")  # fmt: skip
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.axvline(0.0, color="0.3", lw=0.8)
    _finish(ax, "real part (1/s)", "imaginary part (1/s)", title, loc="outside")
    return fig


def step_comparison(cases, *, ylabel="speed change (rad/s)", title=None):
    """Time responses side by side, e.g. the linear model over the switching simulation.

    Parameters
    ----------
    cases : mapping of str to mapping of str to (array_like, array_like)
        Panel title -> (curve label -> ``(t, y)``), ``t`` in s.  Curves whose label
        contains ``"linear"`` are drawn dashed in black, on top.
    ylabel : str
        Y-axis label with its unit.
    title : str or None
        Overall title.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per case, ``y`` against time (ms).
    """
    if not isinstance(cases, Mapping) or not cases:
        raise ValueError("cases: give a non-empty mapping title -> {label: (t, y)}")
    n = len(cases)
    fig, axes = _figure(1, n, width=4.6 * n + 0.8, height=3.6)
    for c, (name, curves) in enumerate(cases.items()):
        ax = axes[0, c]
        j = 0
        for label, (t, y) in curves.items():
            t = 1e3 * np.asarray(t, dtype=float)
            y = np.asarray(y, dtype=float)
            if "linear" in label:
                ax.plot(t, y, "--", color="k", lw=1.6, label=label, zorder=5)
            else:
                ax.plot(t, y, color=f"C{j % 10}", lw=1.4, label=label)
                j += 1
        _finish(ax, _TIME_LABEL, ylabel if c == 0 else "", name, loc="best")
        if c > 0:
            ax.set_ylabel(ylabel)
    if title:
        fig.suptitle(title)
    return fig


def static_characteristic(duty, switching, linear, *, title=None):
    """Steady speed against duty: the linear model's straight line and the simulation.

    Parameters
    ----------
    duty : array_like
        Duty cycles (-).
    switching : mapping of str to array_like
        Label -> mean speed of the switching simulation at each duty (rad/s), dots.
    linear : mapping of str to array_like
        Label -> speed of the linear model at each duty (rad/s), lines, in the same
        order (the i-th linear curve shares the colour of the i-th switching one).
    title : str or None
        Title.

    Returns
    -------
    matplotlib.figure.Figure
        Speed (rad/s) against duty (-).
    """
    d = np.asarray(duty, dtype=float)
    fig, axes = _figure(width=7.5, height=4.0)
    ax = axes[0, 0]
    for j, (label, w) in enumerate(linear.items()):
        ax.plot(d, np.asarray(w, dtype=float), "-", color=f"C{j % 10}", lw=1.3, label=label)
    for j, (label, w) in enumerate(switching.items()):
        ax.plot(d, np.asarray(w, dtype=float), "o", color=f"C{j % 10}", ms=5, label=label)
    _finish(ax, "duty cycle d (-)", r"mean speed $\omega$ (rad/s)", title, loc="best")
    return fig


def speed_loop_runs(results, labels=None, *, linear=None, t_window=None, title=None):
    """Speed, speed-PI output and torque of speed-loop runs (``simulate_speed``).

    Parameters
    ----------
    results : Result or sequence of Result
        Runs of :func:`~bldc_course.simulate.simulate_speed`; every candidate of a batch
        is a line.  The reference of the first run is drawn dashed in grey.
    labels : sequence of str or None
        One label per line; ``None``: numbered.
    linear : mapping of str to (array_like, array_like) or None
        Label -> ``(t, omega)`` (s, rad/s) of linear predictions, drawn dashed in black.
    t_window : (float, float) or None
        Time window (s).
    title : str or None
        Title over the top panel.

    Returns
    -------
    matplotlib.figure.Figure
        Speed (rad/s), PI output (duty (-) for six-step, ``iq_ref`` (A) for FOC) and
        electromagnetic torque, mean per output interval (mN m), against time (ms).
    """
    runs = [results] if not isinstance(results, Sequence) else list(results)
    if not runs:
        raise ValueError("results: give at least one Result")
    fig, axes = _figure(3, 1, width=9.0, height=7.4, sharex=True)
    aw, au, at = axes[0, 0], axes[1, 0], axes[2, 0]
    six = _is_six_step(runs[0])
    j = 0
    for r in runs:
        mask, t = _window(r, t_window)
        for k in range(_n_candidates(r)):
            lab = None if labels is None else labels[j]
            color = f"C{j % 10}"
            aw.plot(t, _series(r, "omega", k)[mask], color=color, lw=1.4, label=lab)
            u = _series(r, "command" if _is_six_step(r) else "iq_ref", k)[mask]
            au.plot(t, u, color=color, lw=1.2, label=lab)
            at.plot(t, 1e3 * _series(r, "torque_mean", k)[mask], color=color, lw=1.0)
            j += 1
    if labels is not None and len(labels) != j:
        raise ValueError(f"labels: {len(labels)} given for {j} runs")
    mask, t = _window(runs[0], t_window)
    aw.plot(t, _series(runs[0], "omega_ref")[mask], color="0.45", lw=1.2, ls="--",
            label="reference", zorder=1)  # fmt: skip
    for name, (tl, wl) in (linear or {}).items():
        tl = np.asarray(tl, dtype=float)
        keep = np.ones(tl.shape, bool) if t_window is None else (
            (tl >= t_window[0]) & (tl <= t_window[1]))  # fmt: skip
        aw.plot(1e3 * tl[keep], np.asarray(wl, dtype=float)[keep], "--", color="k", lw=1.3,
                label=name, zorder=4)  # fmt: skip
    _finish(aw, None, r"speed $\omega$ (rad/s)", title, loc="outside")
    _finish(au, None, "duty d (-)" if six else r"$i_{q,ref}$ (A)", "speed-PI output",
            legend=False)  # fmt: skip
    _finish(at, _TIME_LABEL, r"torque $T_e$ (mN m)", None, legend=False)
    return fig


def objective_map(kp, ki, J, *, pm=None, points=None, path=None, units=("", ""), title=None):
    """An objective over a (kp, ki) grid, with phase-margin contours and marked points.

    Parameters
    ----------
    kp : array_like
        Grid of proportional gains, shape ``(n,)`` (unit ``units[0]``).
    ki : array_like
        Grid of integral gains, shape ``(m,)`` (unit ``units[1]``).
    J : array_like
        Objective (s), shape ``(m, n)`` (``J[i, j]`` at ``ki[i], kp[j]``); drawn in ms.
    pm : array_like or None
        Phase margin (deg) on the same grid; contours at 30, 45 and 60 deg.
    points : mapping of str to (float, float) or None
        Label -> ``(kp, ki)`` markers.
    path : array_like or None
        ``(k, 2)`` gains the optimiser tried, in order: small dots on a thin line.
    units : (str, str)
        Units of ``kp`` and ``ki`` for the axis labels.
    title : str or None
        Title.

    Returns
    -------
    matplotlib.figure.Figure
        Filled contours of ``J`` (ms) over log-scaled ``kp`` and ``ki`` axes.
    """
    kp = np.asarray(kp, dtype=float)
    ki = np.asarray(ki, dtype=float)
    Jm = 1e3 * np.asarray(J, dtype=float)
    if Jm.shape != (ki.size, kp.size):
        raise ValueError(f"J: shape {Jm.shape}, expected (len(ki), len(kp)) = {(ki.size, kp.size)}")
    fig, axes = _figure(width=7.8, height=5.4)
    ax = axes[0, 0]
    lo, hi = np.nanmin(Jm), np.nanpercentile(Jm, 90)
    levels = np.geomspace(lo, max(hi, 1.01 * lo), 14)
    cs = ax.contourf(kp, ki, np.clip(Jm, lo, levels[-1]), levels=levels, cmap="viridis_r")
    cb = fig.colorbar(cs, ax=ax, format="%.2f")
    cb.set_label("objective J (ms)")
    if pm is not None:
        c = ax.contour(kp, ki, np.asarray(pm, dtype=float), levels=[30, 45, 60],
                       colors="w", linewidths=1.0, linestyles=[":", "--", "-"])  # fmt: skip
        ax.clabel(c, fmt="PM %d°", fontsize="small")
    if path is not None:
        P = np.asarray(path, dtype=float)
        ax.plot(P[:, 0], P[:, 1], ".-", color="0.9", lw=0.5, ms=3, label="optimiser candidates")
    for j, (label, (x, y)) in enumerate((points or {}).items()):
        ax.plot([x], [y], ("o", "*", "s", "D")[j % 4], ms=11, mec="k",
                color=("w", "C3", "C1", "C2")[j % 4], label=label)  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    _finish(ax, f"speed-PI $k_p$ ({units[0]})", f"speed-PI $k_i$ ({units[1]})", title,
            loc="best")  # fmt: skip
    return fig
