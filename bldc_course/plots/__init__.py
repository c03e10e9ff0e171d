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

The figures live in three modules by lecture: :mod:`~bldc_course.plots.motor` (the
model), :mod:`~bldc_course.plots.speed_loop` (linear models and the speed loop) and
:mod:`~bldc_course.plots.fronts` (the tuning); all are re-exported here, so a lecture
writes ``plots.pareto_front(run)``. The common look (figure size per panel, grid, legend,
the time axis of a window) is in :mod:`bldc_course.plots._common`, so functions added by
later lectures share it.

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
bode, poles, ...    linear models and the speed loop (lectures 3 and 4): see ``speed_loop``.
pareto_front, ...   fronts, hypervolume, chosen solutions (lectures 5 to 8): see ``fronts``.
"""

from . import fronts, motor, speed_loop
from .fronts import *  # noqa: F403
from .motor import *  # noqa: F403
from .speed_loop import *  # noqa: F403

__all__ = motor.__all__ + speed_loop.__all__ + fronts.__all__
