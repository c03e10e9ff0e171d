"""Argument checks shared by the modules: one line naming the argument, its value and what
is allowed.

Each raises :class:`~bldc_course.params.ParameterError` (a ``ValueError``), so a caller
can catch either.
"""

from __future__ import annotations

import math

import numpy as np

from .params import ParameterError

__all__ = ["SCHEMES", "check_finite", "check_positive", "check_range", "check_samples",
           "check_scheme"]  # fmt: skip

#: The drive schemes: trapezoidal six-step commutation and field-oriented control.
SCHEMES = ("six-step", "foc")


def check_finite(name, value, unit):
    """A real, finite number ``value`` for argument ``name`` in ``unit``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ParameterError(f"{name} = {value!r}: must be a real number ({unit})")
    if not math.isfinite(float(value)):
        raise ParameterError(f"{name} = {value!r}: must be finite ({unit})")


def check_positive(name, value, unit):
    """A real number ``value`` > 0 for argument ``name`` in ``unit``."""
    check_range(name, value, 0.0, math.inf, unit)


def check_range(name, value, lo, hi, unit, lo_open=True):
    """A real number ``value`` with ``lo < value < hi`` (``lo <= value`` when not
    ``lo_open``) for argument ``name`` in ``unit``."""
    check_finite(name, value, unit)
    v = float(value)
    bad = (v <= lo if lo_open else v < lo) or v >= hi
    if bad:
        lo_s = f"{lo:g} {'<' if lo_open else '<='} "
        hi_s = f" < {hi:g}" if math.isfinite(hi) else ""
        raise ParameterError(f"{name} = {value!r}: allowed is {lo_s}{name}{hi_s} ({unit})")


def check_samples(samples, name="samples"):
    """A whole number ``samples`` >= 0 for argument ``name``; returns it as int."""
    if (
        isinstance(samples, bool)
        or not isinstance(samples, (int, np.integer, float))
        or samples != int(samples)
        or samples < 0
    ):
        raise ParameterError(f"{name} = {samples!r}: allowed is a whole number >= 0 (samples)")
    return int(samples)


def check_scheme(scheme):
    """``scheme``: one of :data:`SCHEMES`."""
    if scheme not in SCHEMES:
        raise ParameterError(f"scheme = {scheme!r}: allowed are {', '.join(SCHEMES)}")
