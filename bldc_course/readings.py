"""Readings of the torque objective f2: what "THD of torque" is taken to mean.

The paper's f2 is the "THD of torque" of a step-reference run; the course has read it
as the band split of :func:`bldc_course.objectives.torque_distortion` (torque energy
above 50 Hz over the energy below). That reading decides what a front trades, so the
course offers two others beside it: the ripple in the holds under a load (the gimbal's
case: holding still against a torque), and the ripple at a harmonic of the electrical
angle while the motor cruises. :data:`READINGS` names them; ``ClosedLoop(objective=...)``,
the tuning Problem, the CLI (``--objective``) and the dashboard take their names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import jit
from .checks import check_positive, check_signal
from .objectives import F_CUT_DEFAULT

__all__ = [
    "Reading",
    "READINGS",
    "READING_DEFAULT",
    "parse_reading",
    "HOLD_LOAD_DEFAULT",
    "HARMONIC_ORDER_DEFAULT",
    "CRUISE_FRACTION",
    "hold_mask",
    "hold_ripple",
    "hold_ripple_rows",
    "harmonic_ripple",
    "harmonic_ripple_rows",
]


#: Default load of the ``hold`` reading (N m): a gimbal holding still against a torque,
#: about 5 % of the six-step stall torque ``ke Vdc / R`` = 0.10 N m of the paper's motor.
HOLD_LOAD_DEFAULT = 5e-3

#: Default harmonic order of the ``harmonic`` reading (-): the 6th harmonic of the
#: electrical angle, the commutation ripple of six-step (six sectors per electrical turn)
#: and the ripple FOC's sinusoidal currents leave on a trapezoidal-EMF motor.
HARMONIC_ORDER_DEFAULT = 6

#: A bin cruises, for the ``harmonic`` reading, when its mean speed is at least this
#: fraction of the run's cruise speed (-): the speed limit of a step reference, the speed
#: limit of a smooth one. Below it the motor accelerates or brakes, and the motion torque
#: would leak into the demodulation.
CRUISE_FRACTION = 0.9


@dataclass(frozen=True)
class Reading:
    """One reading of the torque objective f2: its name, its one parameter, its unit.

    Parameters
    ----------
    name : str
        Key in :data:`READINGS`.
    param : str
        Name of its parameter.
    param_unit : str
        Unit of the parameter.
    default : float
        Default value of the parameter.
    unit : str
        Unit of f2 under this reading.
    summary : str
        One line: what the reading measures.
    """

    name: str
    param: str
    param_unit: str
    default: float
    unit: str
    summary: str

    def label(self, value=None):
        """``name:value`` (the spelling :func:`parse_reading` reads back)."""
        return f"{self.name}:{self.default if value is None else value:g}"


#: The readings of f2 (name -> :class:`Reading`): the band split of
#: :func:`torque_distortion` (the default, as the course has always read the paper), the
#: ripple in the holds under a load (:func:`hold_ripple`) and the harmonic ripple while
#: cruising (:func:`harmonic_ripple`).
READINGS = {
    "band": Reading("band", "f_cut", "Hz", F_CUT_DEFAULT, "-",
                    "torque energy above f_cut over the energy below, sqrt(E_high / E_low)"),
    "hold": Reading("hold", "load", "N m", HOLD_LOAD_DEFAULT, "N m",
                    "AC RMS of the torque in the holds of the reference, under a constant load"),
    "harmonic": Reading("harmonic", "order", "-", float(HARMONIC_ORDER_DEFAULT), "N m",
                        "RMS of the torque's harmonic `order` of the electrical angle, cruising"),
}  # fmt: skip

#: The default reading (today's f2).
READING_DEFAULT = "band"


def parse_reading(spec, param=None):
    """A reading spelled ``"name"`` or ``"name:value"`` as ``(Reading, value)``.

    Parameters
    ----------
    spec : str
        ``"band"``, ``"band:100"`` (cutoff 100 Hz), ``"hold:0.005"`` (load 5 mN m),
        ``"harmonic:6"`` (order 6), ...; see :data:`READINGS`.
    param : float, optional
        The parameter, if not given in ``spec`` (giving both is refused).

    Returns
    -------
    reading : Reading
    value : float
        The parameter (its default if neither gives one): f_cut (Hz) > 0, load (N m)
        finite, order a whole number >= 1.

    Raises
    ------
    ValueError
        Naming what was wrong and what is allowed.
    """
    allowed = ", ".join(f"{r.name}[:{r.param} ({r.param_unit})]" for r in READINGS.values())
    if not isinstance(spec, str):
        raise ValueError(f"objective = {spec!r}: must be a string; allowed are {allowed}")
    name, sep, text = spec.partition(":")
    name = name.strip()
    if name not in READINGS:
        raise ValueError(f"objective = {spec!r}: unknown reading {name!r}; allowed are {allowed}")
    r = READINGS[name]
    if sep:
        if param is not None:
            raise ValueError(
                f"objective = {spec!r} and its parameter {param!r}: give the {r.param} once"
            )
        try:
            param = float(text)
        except ValueError:
            raise ValueError(
                f"objective = {spec!r}: {r.param} = {text!r} is not a number ({r.param_unit})"
            ) from None
    v = r.default if param is None else param
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ValueError(f"objective {name}: {r.param} = {v!r}: must be a number ({r.param_unit})")
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"objective {name}: {r.param} = {v!r}: must be finite ({r.param_unit})")
    if name == "band" and v <= 0:
        raise ValueError(f"objective band: f_cut = {v!r} Hz: allowed is f_cut > 0")
    if name == "harmonic" and (v < 1 or v != math.floor(v)):
        raise ValueError(f"objective harmonic: order = {v!r}: allowed is a whole number >= 1")
    return r, v


def hold_mask(reference):
    """Bins of the second half of each hold of a reference sampled at the bin edges.

    Bin ``i`` lies between samples ``i`` and ``i + 1``; it is in a hold when the reference
    has the same value at both edges, and a hold is a maximal run of such bins. Its first
    half is left for the loop to settle (as :func:`hold_error` does for the final hold);
    the mask marks the second half (the last bin at least).

    Parameters
    ----------
    reference : array_like, shape (n + 1,)
        Position reference at the bin edges (rad).

    Returns
    -------
    numpy.ndarray of bool, shape (n,)
    """
    r = np.asarray(reference, dtype=float)
    flat = r[1:] == r[:-1]
    mask = np.zeros(flat.size, dtype=bool)
    i, n = 0, flat.size
    while i < n:
        if not flat[i]:
            i += 1
            continue
        j = i
        while j < n and flat[j] and r[j] == r[i]:
            j += 1
        mask[i + (j - i) // 2 : j] = True
        i = j
    return mask


def hold_ripple(torque, reference, torque_sq=None):
    """Torque ripple in the holds (N m): the ``hold`` reading of f2.

    Definition. Over the second half of each hold ``s`` of the reference
    (:func:`hold_mask`), with ``N_s`` bins and mean torque ``m_s``::

        var_s  = mean_s((T - m_s)^2) + mean_s(torque_sq - T^2)     (N^2 m^2)
        ripple = sqrt(sum_s N_s var_s / sum_s N_s)                  (N m)

    the AC RMS of the continuous torque in the holds, each hold's own mean (the torque
    that balances the load there) removed; the second term is the ripple inside the bins
    (PWM), omitted without ``torque_sq``. A step reference holds from each step on, the
    move included: its first half (50 ms of the default 0.1 s) leaves the move and the
    settling out, and a loop still moving in the second half counts that as ripple.

    Reason. The gimbal's case: a camera held still against a load (an imbalance, gravity).
    What shakes the picture is the torque ripple while holding, not the torque that moves
    it; the band split (:func:`torque_distortion`) instead mixes the two. The reading
    depends on the load: unloaded, a six-step drive holding still sits in one sector with
    almost no current; under a load both schemes chop a current, so the reading is made
    under one (:data:`HOLD_LOAD_DEFAULT`, ``READINGS["hold"]``).

    Parameters
    ----------
    torque : array_like, shape (n,) or (k, n)
        Bin means of the torque (N m), one row per candidate.
    reference : array_like, shape (n + 1,)
        Position reference at the bin edges (rad), shared by the rows; finite.
    torque_sq : array_like, shape of ``torque``, optional
        Bin means of torque^2 (N^2 m^2).

    Returns
    -------
    float or numpy.ndarray, shape (k,)
        Ripple (N m); NaN for a row with a non-finite sample in the holds.

    Raises
    ------
    ValueError
        On mismatched shapes, a non-finite reference, or a reference without a hold.
    """
    x = check_signal("torque", torque, finite=False)
    r = check_signal("reference", reference)
    if r.ndim != 1 or r.size != x.shape[-1] + 1:
        raise ValueError(
            f"reference has shape {r.shape}: must be 1-D with one sample per bin edge, "
            f"{x.shape[-1] + 1} for {x.shape[-1]} bins"
        )
    mask = hold_mask(r)
    if not mask.any():
        raise ValueError("reference has no hold (no two equal neighbouring samples)")
    sq = None
    if torque_sq is not None:
        sq = np.asarray(torque_sq, dtype=float)
        if sq.shape != x.shape:
            raise ValueError(f"torque_sq has shape {sq.shape}: must equal torque's {x.shape}")
        sq = np.atleast_2d(sq)
    out = hold_ripple_rows(np.atleast_2d(x), sq, mask)
    return float(out[0]) if x.ndim == 1 else out


def hold_ripple_rows(x, sq, mask):
    """:func:`hold_ripple` per row, without its checks (the simulation calls it).

    Parameters
    ----------
    x : numpy.ndarray, shape (k, n)
        Bin means of the torque (N m).
    sq : numpy.ndarray, shape (k, n) or None
        Bin means of torque^2 (N^2 m^2).
    mask : numpy.ndarray of bool, shape (n,)
        The hold bins (:func:`hold_mask`).

    Returns
    -------
    numpy.ndarray, shape (k,)
        Ripple (N m).
    """
    idx = np.flatnonzero(mask)
    # split the masked bins into their holds (a gap in the indices starts a new one)
    cuts = np.flatnonzero(np.diff(idx) > 1) + 1
    acc = np.zeros(x.shape[0])
    with np.errstate(invalid="ignore", over="ignore"):
        for seg in np.split(idx, cuts):
            xs = x[:, seg]
            m = np.mean(xs, axis=-1, keepdims=True)
            v = np.sum((xs - m) ** 2, axis=-1)
            if sq is not None:
                v = v + np.sum(np.maximum(sq[:, seg] - xs * xs, 0.0), axis=-1)
            acc += v
        return np.sqrt(acc / idx.size)


def harmonic_ripple(torque, theta, dt, p, order=HARMONIC_ORDER_DEFAULT, w_min=None):
    """Torque ripple at harmonic ``order`` of the electrical angle while cruising (N m).

    Definition. A bin ``i`` (between samples ``i`` and ``i + 1``) cruises when its mean
    speed ``w_i = (theta[i+1] - theta[i]) / dt`` keeps its sign and ``|w_i| >= w_min``. On
    each run ``s`` of cruising bins, cut to the whole number ``K_s >= 1`` of harmonic
    periods that ends nearest to one (in angle), the torque is demodulated at the angle
    ``phi = order p theta`` taken at the bin's middle::

        c_s    = (2 / N_s) sum_i (T_i - m_s) exp(-j phi_i) / sinc(dphi_i / (2 pi))
        ripple = sqrt(sum_s N_s |c_s|^2 / 2 / sum_s N_s)                         (N m)

    ``m_s`` the run's mean torque, ``dphi_i`` the angle the bin spans: dividing by the
    sinc gives back what the bin average takes off a harmonic (exact at constant speed).
    The result is the RMS of a sinusoid of amplitude ``|c|``: ``A / sqrt(2)`` for a torque
    ``m + A cos(order p theta + phase)``.

    Reason. Commutation ripple is locked to the rotor angle: six-step's sector changes at
    six per electrical turn (order 6), FOC's sinusoidal currents on a trapezoidal
    back-EMF leave the same 6th harmonic; order 1 picks a per-turn asymmetry. Read while
    the motor cruises, the reading sees this ripple and not the torque of the moves, which
    dominates the band split (:func:`torque_distortion`).

    Parameters
    ----------
    torque : array_like, shape (n,) or (k, n)
        Bin means of the torque (N m), one row per candidate.
    theta : array_like, shape (n + 1,) or (k, n + 1)
        Mechanical position at the bin edges (rad).
    dt : float
        Bin length (s), > 0.
    p : int
        Pole pairs (-), >= 1.
    order : int
        Harmonic of the electrical angle (-), >= 1.
    w_min : float, optional
        Cruise threshold (rad/s), > 0; default :data:`CRUISE_FRACTION` of the largest
        bin speed of each row.

    Returns
    -------
    float or numpy.ndarray, shape (k,)
        Ripple (N m); NaN for a row without one whole harmonic period of cruise (or with a
        non-finite sample).

    Raises
    ------
    ValueError
        On mismatched shapes, or a bad ``dt``, ``p``, ``order`` or ``w_min``.
    """
    x = check_signal("torque", torque, finite=False)
    th = check_signal("theta", theta, finite=False)
    if th.shape[-1] != x.shape[-1] + 1 or (th.ndim == 2 and x.ndim == 2
                                           and th.shape[0] != x.shape[0]):  # fmt: skip
        raise ValueError(
            f"theta has shape {th.shape}: must have one sample per bin edge, "
            f"{x.shape[-1] + 1} for torque of shape {x.shape}"
        )
    dt = check_positive("dt", dt)
    for name, v in (("p", p), ("order", order)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name} = {v!r}: must be a whole number >= 1")
    X, TH = np.atleast_2d(x), np.atleast_2d(th)
    if TH.shape[0] == 1 and X.shape[0] > 1:
        TH = np.repeat(TH, X.shape[0], axis=0)
    if w_min is None:
        with np.errstate(invalid="ignore"):
            wmin = CRUISE_FRACTION * np.max(np.abs(np.diff(TH, axis=-1)), axis=-1) / dt
    else:
        wmin = np.full(X.shape[0], check_positive("w_min", w_min))
    out = harmonic_ripple_rows(X, TH, dt, float(p * order), wmin)
    return float(out[0]) if x.ndim == 1 else out


@jit
def harmonic_ripple_rows(x, th, dt, ph, w_min):
    """:func:`harmonic_ripple` per row, without its checks (the simulation calls it).
    Compiled: one pass over the bins per row.

    Parameters
    ----------
    x : numpy.ndarray, shape (k, n)
        Bin means of the torque (N m).
    th : numpy.ndarray, shape (k, n + 1)
        Mechanical position at the bin edges (rad).
    dt : float
        Bin length (s).
    ph : float
        Harmonic angle per mechanical radian, ``order p`` (-).
    w_min : numpy.ndarray, shape (k,)
        Cruise threshold per row (rad/s).

    Returns
    -------
    numpy.ndarray, shape (k,)
        Ripple (N m), NaN where no whole period cruises.
    """
    k, n = x.shape
    out = np.empty(k)
    two_pi = 2.0 * np.pi
    for j in range(k):
        num = 0.0  # sum N_s |c_s|^2 / 2
        den = 0  # sum N_s
        bad = False
        i = 0
        while i < n:
            d0 = th[j, i + 1] - th[j, i]
            if not (abs(d0) >= w_min[j] * dt):
                if d0 != d0:
                    bad = True
                i += 1
                continue
            e = i  # the run [i, e): cruising bins of one sign
            while e < n:
                d = th[j, e + 1] - th[j, e]
                if not (abs(d) >= w_min[j] * dt) or (d > 0) != (d0 > 0):
                    break
                e += 1
            # whole periods: the bin edge whose travelled angle is nearest K 2 pi
            total = ph * abs(th[j, e] - th[j, i])
            K = math.floor(total / two_pi + 1e-9)
            if K >= 1:
                target = K * two_pi
                best, m_end = 1e300, i + 1
                for m in range(i + 1, e + 1):
                    g = abs(ph * abs(th[j, m] - th[j, i]) - target)
                    if g < best:
                        best, m_end = g, m
                N = m_end - i
                mean = 0.0
                for m in range(i, m_end):
                    mean += x[j, m]
                mean /= N
                re = 0.0
                im = 0.0
                for m in range(i, m_end):
                    dphi = ph * (th[j, m + 1] - th[j, m])
                    phi = 0.5 * ph * (th[j, m] + th[j, m + 1])
                    h = 0.5 * dphi
                    s = 1.0 if h == 0.0 else math.sin(h) / h
                    v = (x[j, m] - mean) / s
                    re += v * math.cos(phi)
                    im -= v * math.sin(phi)
                cr = 2.0 * re / N
                ci = 2.0 * im / N
                num += N * (cr * cr + ci * ci) / 2.0
                den += N
            i = e
        out[j] = np.nan if bad or den == 0 else math.sqrt(num / den)
    return out
