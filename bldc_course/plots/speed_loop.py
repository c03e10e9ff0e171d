"""Figures of the linear models and the speed loop (lectures 3 and 4): Bode plots, poles,
step responses, the static characteristic, the refinement's runs and objective map."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ._common import TIME_LABEL, figure, finish, is_six_step, n_candidates, series, window

__all__ = [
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
    fig, axes = figure(2, 1, width=8.5, height=6.0, sharex=True)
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
    finish(am, None, "magnitude (dB)", title, loc="best")
    finish(ap, "frequency f (Hz)", "phase (deg)", None, legend=False)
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
    fig, axes = figure(width=7.5, height=4.2)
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
    finish(ax, "real part (1/s)", "imaginary part (1/s)", title, loc="outside")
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
    fig, axes = figure(1, n, width=4.6 * n + 0.8, height=3.6)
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
        finish(ax, TIME_LABEL, ylabel if c == 0 else "", name, loc="best")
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
    fig, axes = figure(width=7.5, height=4.0)
    ax = axes[0, 0]
    for j, (label, w) in enumerate(linear.items()):
        ax.plot(d, np.asarray(w, dtype=float), "-", color=f"C{j % 10}", lw=1.3, label=label)
    for j, (label, w) in enumerate(switching.items()):
        ax.plot(d, np.asarray(w, dtype=float), "o", color=f"C{j % 10}", ms=5, label=label)
    finish(ax, "duty cycle d (-)", r"mean speed $\omega$ (rad/s)", title, loc="best")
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
    fig, axes = figure(3, 1, width=9.0, height=7.4, sharex=True)
    aw, au, at = axes[0, 0], axes[1, 0], axes[2, 0]
    six = is_six_step(runs[0])
    j = 0
    for r in runs:
        mask, t = window(r, t_window)
        for k in range(n_candidates(r)):
            lab = None if labels is None else labels[j]
            color = f"C{j % 10}"
            aw.plot(t, series(r, "omega", k)[mask], color=color, lw=1.4, label=lab)
            u = series(r, "command" if is_six_step(r) else "iq_ref", k)[mask]
            au.plot(t, u, color=color, lw=1.2, label=lab)
            at.plot(t, 1e3 * series(r, "torque_mean", k)[mask], color=color, lw=1.0)
            j += 1
    if labels is not None and len(labels) != j:
        raise ValueError(f"labels: {len(labels)} given for {j} runs")
    mask, t = window(runs[0], t_window)
    aw.plot(t, series(runs[0], "omega_ref")[mask], color="0.45", lw=1.2, ls="--",
            label="reference", zorder=1)  # fmt: skip
    for name, (tl, wl) in (linear or {}).items():
        tl = np.asarray(tl, dtype=float)
        keep = np.ones(tl.shape, bool) if t_window is None else (
            (tl >= t_window[0]) & (tl <= t_window[1]))  # fmt: skip
        aw.plot(1e3 * tl[keep], np.asarray(wl, dtype=float)[keep], "--", color="k", lw=1.3,
                label=name, zorder=4)  # fmt: skip
    finish(aw, None, r"speed $\omega$ (rad/s)", title, loc="outside")
    finish(au, None, "duty d (-)" if six else r"$i_{q,ref}$ (A)", "speed-PI output",
            legend=False)  # fmt: skip
    finish(at, TIME_LABEL, r"torque $T_e$ (mN m)", None, legend=False)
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
    fig, axes = figure(width=7.8, height=5.4)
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
    finish(ax, f"speed-PI $k_p$ ({units[0]})", f"speed-PI $k_i$ ({units[1]})", title,
            loc="best")  # fmt: skip
    return fig


__all__ += ["operating_point_view"]


def operating_point_view(t, switching, linear, poles, *, step=0.05, title=None):
    """A small duty step at an operating point, and the poles of the linearisation there.

    Parameters
    ----------
    t : array_like
        Time from the step (s).
    switching : array_like
        Speed change of the switching simulation (rad/s).
    linear : array_like
        Speed change the linear model predicts (rad/s).
    poles : array_like
        Poles of the linearisation (1/s, complex).
    step : float
        The duty step (-), for the panel's title.
    title : str or None
        Overall title.

    Returns
    -------
    matplotlib.figure.Figure
        Left: speed change (rad/s) against time (ms); right: the poles in the s-plane.
    """
    fig, axes = figure(1, 2, width=10.5, height=3.6)
    ax = axes[0, 0]
    tm = 1e3 * np.asarray(t, dtype=float)
    ax.plot(tm, np.asarray(switching, dtype=float), color="C0", lw=1.4, label="switching model")
    ax.plot(tm, np.asarray(linear, dtype=float), "--", color="k", lw=1.6, label="linear model")
    finish(ax, TIME_LABEL, "speed change (rad/s)", f"duty step of +{step:g}", loc="best")
    ax = axes[0, 1]
    p = np.atleast_1d(np.asarray(poles, dtype=complex))
    ax.plot(p.real, p.imag, "x", ms=9, mew=2, color="C3", label="poles")
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.axvline(0.0, color="0.3", lw=0.8)
    finish(ax, "real part (1/s)", "imaginary part (1/s)", "poles of the linearisation")
    if title:
        fig.suptitle(title)
    return fig


__all__ += ["pi_gains_against_crossover"]


def pi_gains_against_crossover(f, sweeps, chosen=None, *, units=None, title=None):
    """The PI gains that give a phase margin at each crossover, one panel per gain.

    Parameters
    ----------
    f : array_like
        Crossover frequencies (Hz).
    sweeps : mapping of str to (array_like, array_like, array_like)
        Label -> ``(kp, ki, ok)`` at each crossover; ``ok`` (bool) marks ``kp, ki >= 0``,
        the only part drawn.
    chosen : mapping of str to float or None
        Label -> the chosen crossover (Hz), marked on both panels.
    units : mapping of str to (str, str) or None
        Label -> units of ``kp`` and ``ki``, for the legend.
    title : str or None
        Overall title.

    Returns
    -------
    matplotlib.figure.Figure
        ``kp`` and ``ki`` (log scale, each in its scheme's unit) against crossover (Hz).
    """
    f = np.asarray(f, dtype=float)
    fig, axes = figure(1, 2, width=10.5, height=3.6)
    for j, (label, (kp, ki, ok)) in enumerate(sweeps.items()):
        ok = np.asarray(ok, dtype=bool)
        u = (units or {}).get(label, ("", ""))
        for a, (g, unit) in enumerate(((kp, u[0]), (ki, u[1]))):
            g = np.where(ok, np.asarray(g, dtype=float), np.nan)
            axes[0, a].loglog(f, g, color=f"C{j % 10}", lw=1.4, label=f"{label} ({unit})")
            if chosen and label in chosen:
                fc = float(chosen[label])
                axes[0, a].plot(fc, np.interp(fc, f, g), "o", color=f"C{j % 10}", ms=7)
    finish(axes[0, 0], "crossover frequency f_c (Hz)", "kp", "proportional gain")
    finish(axes[0, 1], "crossover frequency f_c (Hz)", "ki", "integral gain (dot: the largest)")
    if title:
        fig.suptitle(title)
    return fig
