"""Figures of the tuning (lectures 5 to 8): Pareto fronts, ranked points, hypervolume, the
responses and torque spectra of chosen solutions, fronts compared."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np

from ._common import TIME_LABEL, figure, finish, is_six_step, n_candidates, series, window

__all__ = [
    "pareto_front",
    "hypervolume_history",
    "position_responses",
    "torque_profiles",
    "fronts_compared",
    "torque_spectrum",
    "energy_bands",
    "objective_shifts",
    "candidate_view",
    "ranked_points",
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
    fig, axes = figure(1, 2 if evaluated else 1, width=12.5 if evaluated else 7.0, height=4.6)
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
    finish(ax, _IAE_LABEL, _THD_LABEL, title or "Pareto front, solutions numbered by f1")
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
        finish(ax2, _IAE_LABEL, _THD_LABEL, "Every evaluated candidate (log axes)")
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
    fig, axes = figure(width=8.0, height=3.8)
    ax = axes[0, 0]
    ax.step(g, ha, where="post", color="k", lw=2.0, label="archive (all non-dominated so far)")
    ax.plot(g, hp, "o-", color="C1", ms=4, lw=1.0, label="population front")
    dips = np.flatnonzero(np.diff(hp) < 0) + 1
    if dips.size:
        ax.plot(g[dips], hp[dips], "x", color="C3", ms=9, mew=2,
                label=f"population front dips ({dips.size})")  # fmt: skip
    ref = np.asarray(run.ref_point, dtype=float)
    ax.ticklabel_format(axis="y", style="plain", useOffset=False)
    finish(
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
    items = [(r, k) for r in runs for k in range(n_candidates(r))]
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
    fig, axes = figure(2, 1, width=9.5, height=6.0, sharex=True)
    ax, axe = axes[0, 0], axes[1, 0]
    drawn_refs = []
    for j, (r, k, lab) in enumerate(items):
        mask, t = window(r, t_window)
        ref = series(r, "theta_ref", k)[mask]
        if not any(len(d) == len(ref) and np.array_equal(d, ref) for d in drawn_refs):
            ax.plot(t, ref, color="k", lw=1.2, ls="--",
                    label="reference $\\theta_{ref}$" if not drawn_refs else None)  # fmt: skip
            drawn_refs.append(ref)
        th = series(r, "theta_m", k)[mask]
        ax.plot(t, th, color=f"C{j % 10}", lw=1.4, label=lab)
        axe.plot(t, ref - th, color=f"C{j % 10}", lw=1.2, label=lab)
    finish(ax, None, r"position $\theta_m$ (rad)", title or "Tracked position", loc="outside")
    axe.set_yscale("symlog", linthresh=1e-3)
    axe.axhline(0.0, color="k", lw=0.6)
    finish(axe, TIME_LABEL, r"error $\theta_{ref} - \theta_m$ (rad)", legend=False)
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
    fig, axes = figure(n, 1, width=9.5, height=2.0 * n + 0.9, sharex=True)
    for j, (r, k, lab) in enumerate(items):
        ax = axes[j, 0]
        mask, t = window(r, t_window)
        tm = series(r, "torque_mean", k)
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
        finish(
            ax,
            TIME_LABEL if j == n - 1 else None,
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
    from ..pareto import hypervolume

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
    fig, axes = figure(1, 2, width=13.0, height=4.8)
    ax, axb = axes[0]
    markers = "os^Dv<>p"
    for j, (F, lab) in enumerate(zip(fronts, labels, strict=True)):
        _draw_front(ax, F, color=f"C{j % 10}", label=lab, marker=markers[j % len(markers)],
                    numbers=numbers)  # fmt: skip
    ax.plot(*ref, "k+", ms=12, mew=2, label="common reference point")
    _limits(ax, np.vstack(fronts + [ref[None, :]]), margin=0.06)
    ax.ticklabel_format(axis="x", style="plain", useOffset=False)
    finish(ax, _IAE_LABEL, _THD_LABEL, title or "Fronts on common axes")
    bars = axb.bar(range(len(hv)), hv, color=[f"C{j % 10}" for j in range(len(hv))])
    for b, v in zip(bars, hv, strict=True):
        axb.annotate(f"{v:.4g}", (b.get_x() + b.get_width() / 2, v), ha="center", va="bottom",
                     fontsize="small")  # fmt: skip
    axb.set_xticks(range(len(hv)), labels, rotation=15, ha="right")
    finish(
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
    x = series(result, "torque_mean", k)[1:]
    sq = series(result, "torque_sq_mean", k)[1:]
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
    fig, axes = figure(1, 2, width=13.0, height=4.4)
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
    finish(ax, "frequency f (Hz)", "energy per band ((mN m)$^2$ s)",
            title or "Torque energy spectrum", loc="lower left")  # fmt: skip
    axc.set_ylim(0.0, 1.02)
    finish(axc, "frequency f (Hz)", "share of AC energy at or below f (-)",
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
    fig, axes = figure(width=11.0, height=4.2)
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
    finish(ax, None, "torque energy ((mN m)$^2$ s)", title or "Torque energy per band",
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
    fig, axes = figure(width=9.5, height=5.0)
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
    finish(ax, _IAE_LABEL, _THD_LABEL, title or "Chosen solutions on a changed plant",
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
    mask, t = window(result, None)
    axp.plot(t, series(result, "theta_ref", 0)[mask], "k--", lw=1.1, label="reference")
    axp.plot(t, series(result, "theta_m", 0)[mask], color="C0", lw=1.3, label="position")
    state = "FAILED (penalised)" if failed else f"f1 = {f1:.5g} rad s, f2 = {f2:.4g}"
    finish(axp, None, r"position (rad)", (title + ": " if title else "") + state)
    axt.plot(t, 1e3 * series(result, "torque_mean", 0)[mask], color="C1", lw=0.8)
    finish(axt, TIME_LABEL, "$T_e$ (mN m)", legend=False)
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
        finish(axf, _IAE_LABEL, _THD_LABEL, "Against the front")
    return fig


def ranked_points(F, rank, crowding, *, names=None, survivors=None, title=None):
    """A small population sorted into fronts: rank and crowding distance of every point
    (lecture 5's worked example and its panel).

    Parameters
    ----------
    F : array_like, shape (n, 2)
        Objective values [f1, f2] of the points (any units, minimised).
    rank : array_like of int, shape (n,)
        Front of each point, 1 = non-dominated.
    crowding : array_like, shape (n,)
        Crowding distance of each point within its front (-), ``inf`` at the ends.
    names : sequence of str, optional
        A label per point; default ``"1"``, ``"2"``, ...
    survivors : array_like of int, optional
        Indices of the points that survive truncation: drawn filled, the others hollow.
    title : str, optional
        Title of the axes.

    Returns
    -------
    matplotlib.figure.Figure
        f2 against f1; each front a colour, joined as a staircase (the region it
        dominates), each point labelled with its name and crowding distance.
    """
    F = np.asarray(F, dtype=float).reshape(-1, 2)
    rank = np.asarray(rank, dtype=int).reshape(-1)
    cd = np.asarray(crowding, dtype=float).reshape(-1)
    if not (len(F) == len(rank) == len(cd)) or len(F) == 0:
        raise ValueError(f"F, rank, crowding: {len(F)}, {len(rank)}, {len(cd)} points; "
                         "need the same number, at least one")  # fmt: skip
    names = [str(i + 1) for i in range(len(F))] if names is None else [str(n) for n in names]
    keep = np.zeros(len(F), dtype=bool)
    if survivors is not None:
        keep[np.asarray(survivors, dtype=int)] = True
    fig, axes = figure(width=7.5, height=5.0)
    ax = axes[0, 0]
    for r in np.unique(rank):
        idx = np.flatnonzero(rank == r)
        o = idx[np.argsort(F[idx, 0], kind="stable")]
        color = f"C{(r - 1) % 10}"
        ax.step(F[o, 0], F[o, 1], where="post", color=color, lw=1.0, alpha=0.6)
        for i in o:
            filled = survivors is None or keep[i]
            ax.plot(F[i, 0], F[i, 1], "o", ms=9, color=color,
                    mfc=color if filled else "none", mew=1.8)  # fmt: skip
            txt = "inf" if np.isinf(cd[i]) else f"{cd[i]:.3g}"
            ax.annotate(f"{names[i]}: CD {txt}", (F[i, 0], F[i, 1]), textcoords="offset points",
                        xytext=(6, 5), fontsize="small", color=color)  # fmt: skip
        ax.plot([], [], "o", color=color, label=f"front {r} ({idx.size})")
    if survivors is not None:
        ax.plot([], [], "o", color="0.4", mfc="none", mew=1.8, label="dropped by truncation")
    _limits(ax, F, margin=0.2)
    finish(ax, "$f_1$ (-)", "$f_2$ (-)", title or "Fronts by rank; crowding distance CD",
           loc="upper right")  # fmt: skip
    return fig


# --------------------------------------------------------------------------------------
# lecture 7: FOC
# --------------------------------------------------------------------------------------
__all__ += ["dq_currents"]


def dq_currents(result, t_window=None, *, k=0, title=None):
    """The FOC current loops at work: ``i_q`` against its reference, and ``i_d``.

    Parameters
    ----------
    result : Result
        A FOC run (its ``id``, ``iq``, ``iq_ref`` series, A).
    t_window : tuple of float, optional
        Time window (s); default the whole run.
    k : int
        Candidate of a batch.
    title : str, optional
        Title.

    Returns
    -------
    matplotlib.figure.Figure
        Top: ``i_q,ref`` and ``i_q`` (A) against time (ms); bottom: ``i_d`` (mA).
    """
    if is_six_step(result):
        raise ValueError(
            "dq_currents: a six-step run has no q-current reference (its speed PI sets a "
            "duty); pass a FOC run"
        )
    fig, axes = figure(2, 1, height=5.2, sharex=True)
    ax, axd = axes[0, 0], axes[1, 0]
    mask, t = window(result, t_window)
    ax.plot(t, series(result, "iq_ref", k)[mask], "k--", lw=1.1, label=r"$i_{q,ref}$")
    ax.plot(t, series(result, "iq", k)[mask], color="C0", lw=1.0, label=r"$i_q$")
    finish(ax, None, "current (A)", title or "FOC current loops")
    axd.plot(t, 1e3 * series(result, "id", k)[mask], color="C1", lw=1.0, label=r"$i_d$")
    finish(axd, TIME_LABEL, r"$i_d$ (mA)", legend=False)
    return fig


# --------------------------------------------------------------------------------------
# lecture 8: the comparison
# --------------------------------------------------------------------------------------
__all__ += ["fronts_over_seeds", "robustness_view"]


def fronts_over_seeds(fronts, *, title=None):
    """The fronts of several NSGA-II runs (seeds) of each scheme on common axes.

    Parameters
    ----------
    fronts : mapping of str to sequence
        Label (a scheme or drive) -> one front per seed: objective arrays (m, 2)
        [f1 (rad s), f2 (-)], or runs / pairs ``(X, F)``.
    title : str, optional
        Title.

    Returns
    -------
    matplotlib.figure.Figure
        f2 (-) against f1 (rad s): every front a thin line, one colour per label, and its
        end points marked.
    """
    if not fronts:
        raise ValueError("fronts: give at least one label")
    fig, axes = figure(width=10.0, height=5.0)
    ax = axes[0, 0]
    for j, (lab, runs) in enumerate(fronts.items()):
        runs = list(runs)
        if not runs:
            raise ValueError(f"fronts[{lab!r}]: no front")
        for s, r in enumerate(runs):
            pair = hasattr(r, "F") or isinstance(r, tuple)
            F = _front_xf(r)[1] if pair else np.asarray(r, dtype=float).reshape(-1, 2)
            o = np.argsort(F[:, 0], kind="stable")
            ax.plot(F[o, 0], F[o, 1], "-", color=f"C{j % 10}", lw=0.9, alpha=0.7,
                    label=f"{lab} ({len(runs)} seed{'s' * (len(runs) != 1)})" if s == 0
                    else None)  # fmt: skip
            ax.plot(F[o[[0, -1]], 0], F[o[[0, -1]], 1], "o", color=f"C{j % 10}", ms=4)
    ax.ticklabel_format(axis="x", style="plain", useOffset=False)
    finish(ax, _IAE_LABEL, _THD_LABEL, title or "Fronts of several seeds")
    return fig


def robustness_view(run, nominal, moved, result, *, labels=None, t_window=None, title=None):
    """Chosen solutions on a changed plant: their position error, and where they move.

    Parameters
    ----------
    run : TuningRun or tuple
        The nominal front (drawn as a line, numbered).
    nominal, moved : array_like, shape (k, 2)
        Objectives [f1 (rad s), f2 (-)] of the k solutions on the nominal and on the
        changed plant.
    result : Result
        The changed plant's run of the k solutions (its ``theta_ref``, ``theta_m``).
    labels : sequence of str, optional
        Names of the k solutions.
    t_window : tuple of float, optional
        Time window of the error panel (s); default the whole run.
    title : str, optional
        Title of the error panel.

    Returns
    -------
    matplotlib.figure.Figure
        Left: position error (mrad) against time (ms), one curve per solution. Right: the
        front, each solution nominal (circle) and on the changed plant (cross), joined by
        an arrow.
    """
    _, F = _front_xf(run)
    N = np.asarray(nominal, dtype=float).reshape(-1, 2)
    P = np.asarray(moved, dtype=float).reshape(-1, 2)
    if P.shape != N.shape:
        raise ValueError(f"moved has shape {P.shape}: must be {N.shape} like nominal")
    labels = [f"solution {j + 1}" for j in range(len(N))] if labels is None else list(labels)
    if len(labels) != len(N) or n_candidates(result) != len(N):
        raise ValueError(f"labels and result: need one per solution ({len(N)})")
    fig, axes = figure(1, 2, width=13.0, height=4.8)
    ax, axf = axes[0]
    mask, t = window(result, t_window)
    for j, lab in enumerate(labels):
        e = series(result, "theta_ref", j) - series(result, "theta_m", j)
        ax.plot(t, 1e3 * e[mask], color=f"C{j % 10}", lw=1.0, label=lab)
    finish(ax, TIME_LABEL, "position error (mrad)", title or "Position error on the changed plant")
    _draw_front(axf, F, color="0.5", label="nominal front")
    for j in range(len(N)):
        axf.plot(*N[j], "o", ms=9, color=f"C{j % 10}", label="nominal" if j == 0 else None)
        axf.plot(*P[j], "x", ms=9, mew=2, color=f"C{j % 10}", label="changed" if j == 0 else None)
        axf.annotate("", P[j], N[j], arrowprops={"arrowstyle": "->", "color": f"C{j % 10}"})
    _limits(axf, np.vstack([F, N, P]))
    axf.ticklabel_format(axis="x", style="plain", useOffset=False)
    finish(axf, _IAE_LABEL, _THD_LABEL, "Where the solutions move")
    return fig
