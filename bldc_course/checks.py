"""Argument checks shared by the modules: one line naming the argument, its value and what
is allowed.

Each raises :class:`ParameterError` (a ``ValueError``), so a caller can catch either.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "ParameterError", "SCHEMES", "check_real", "check_int", "check_samples", "check_scheme",
    "check_positive", "check_signal",
]  # fmt: skip


class ParameterError(ValueError):
    """A parameter value that is not physical or not supported; the message says which."""


#: The drive schemes: trapezoidal six-step commutation and field-oriented control.
SCHEMES = ("six-step", "foc")


def check_real(name, value, lo=None, hi=None, unit="-", *, lo_open=True, hi_open=False,
               owner=None):  # fmt: skip
    """A real, finite number for argument ``name``, within ``lo < value <= hi``.

    Parameters
    ----------
    name : str
        The argument's (or field's) name, for the message.
    value : object
        The value to check.
    lo, hi : float, optional
        Bounds; None for none.
    unit : str
        The value's unit (or what it is), for the message; empty for none.
    lo_open, hi_open : bool
        Whether ``lo`` and ``hi`` themselves are refused (default: ``lo`` is, ``hi`` not).
    owner : str, optional
        The dataclass the field belongs to: the message then names ``owner.name``.

    Returns
    -------
    float
        The value.
    """
    label = name if owner is None else f"{owner}.{name}"
    tail = f" ({unit})" if unit else ""
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise ParameterError(f"{label} = {value!r}: must be a real number{tail}")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{label} = {value!r}: must be a finite number{tail}")
    bad_lo = lo is not None and (v <= lo if lo_open else v < lo)
    bad_hi = hi is not None and (v >= hi if hi_open else v > hi)
    if bad_lo or bad_hi:
        lo_s = "" if lo is None else f"{lo:g} {'<' if lo_open else '<='} "
        hi_s = "" if hi is None else f" {'<' if hi_open else '<='} {hi:g}"
        raise ParameterError(f"{label} = {value!r}: allowed is {lo_s}{name}{hi_s}{tail}")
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


def check_positive(name, value):
    """Refuse a value that is not a finite real number > 0; return it as float.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : object
        The value to check.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} = {value!r}: must be a real number")
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} = {value!r}: must be a finite number > 0")
    return v


def check_signal(name, x, n=None, finite=True):
    """Return ``x`` as a float array of 1 or 2 dimensions (rows = candidates).

    Parameters
    ----------
    name : str
        The signal's name, for the message.
    x : array_like
        Samples (1-D), or candidates x samples (2-D).
    n : int, optional
        The number of samples per row it must have.
    finite : bool
        Refuse NaN and inf.
    """
    a = np.asarray(x, dtype=float)
    if a.ndim not in (1, 2):
        raise ValueError(
            f"{name} has shape {a.shape}: must be 1-D (samples) or 2-D (candidates x samples)"
        )
    if n is not None and a.shape[-1] != n:
        raise ValueError(f"{name} has {a.shape[-1]} samples per row: must have {n} (as t)")
    if finite and not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf: all samples must be finite")
    return a
