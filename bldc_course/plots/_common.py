"""The common look of every course figure: figure size per panel, grid, legend, the time
window of a run.  Shared by the figure modules of :mod:`bldc_course.plots`."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["TIME_LABEL", "figure", "finish", "series", "n_candidates", "window", "is_six_step"]

TIME_LABEL = "time t (ms)"


def figure(nrows=1, ncols=1, *, width=None, height=None, sharex=False, squeeze=False):
    """A constrained-layout Figure and its axes (2-D array unless ``squeeze``)."""
    width = 4.2 * ncols + 1.5 if width is None else width
    height = 2.5 * nrows + 0.6 if height is None else height
    fig = plt.figure(figsize=(width, height), layout="constrained")
    plt.close(fig)  # detached from pyplot: shown once as a cell's value, never twice
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=squeeze)
    return fig, axes


def finish(ax, xlabel=None, ylabel=None, title=None, *, legend=True, loc="best"):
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


def series(result, name, k=0):
    """Series ``name`` of candidate ``k`` as a 1-D array (a single run has 1-D series)."""
    x = np.asarray(getattr(result, name))
    return x if x.ndim == 1 else x[k]


def n_candidates(result):
    x = np.asarray(result.omega)
    return 1 if x.ndim == 1 else x.shape[0]


def window(result, t_window=None):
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


def is_six_step(result):
    return result.settings.get("scheme", "six-step") == "six-step"
