"""Argument checks shared by the modules: one line naming the argument, its value and what
is allowed.

Each raises :class:`~bldc_course.params.ParameterError` (a ``ValueError``), so a caller
can catch either.
"""

from __future__ import annotations

import math

import numpy as np

from .params import ParameterError

__all__ = ["SCHEMES", "check_real", "check_int", "check_samples", "check_scheme"]

#: The drive schemes: trapezoidal six-step commutation and field-oriented control.
SCHEMES = ("six-step", "foc")


def check_real(name, value, lo=None, hi=None, unit="-", *, lo_open=True, hi_open=False):
    """A real, finite number for argument ``name``, within ``lo < value <= hi``.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : object
        The value to check.
    lo, hi : float, optional
        Bounds; None for none.
    unit : str
        The value's unit, for the message.
    lo_open, hi_open : bool
        Whether ``lo`` and ``hi`` themselves are refused (default: ``lo`` is, ``hi`` not).

    Returns
    -------
    float
        The value.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise ParameterError(f"{name} = {value!r}: must be a real number ({unit})")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{name} = {value!r}: must be finite ({unit})")
    bad_lo = lo is not None and (v <= lo if lo_open else v < lo)
    bad_hi = hi is not None and (v >= hi if hi_open else v > hi)
    if bad_lo or bad_hi:
        lo_s = "" if lo is None else f"{lo:g} {'<' if lo_open else '<='} "
        hi_s = "" if hi is None else f" {'<' if hi_open else '<='} {hi:g}"
        raise ParameterError(f"{name} = {value!r}: allowed is {lo_s}{name}{hi_s} ({unit})")
    return v


def check_int(name, value, lo):
    """A whole number ``value`` >= ``lo`` for argument ``name``; returns it as int.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : object
        The value to check.
    lo : int
        Smallest allowed value.
    """
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if not ok or value < lo:
        raise ParameterError(f"{name} = {value!r}: must be a whole number >= {lo}")
    return int(value)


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
