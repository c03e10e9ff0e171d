"""Objectives of the position-control tuning: pure functions of arrays, SI units.

* ``f1`` = :func:`iae`, the integral of the absolute position error (rad s).
* ``f2`` = :func:`torque_distortion`, the paper's "THD of the torque" made precise for a
  torque that is not periodic and may average to zero (a move-and-hold trajectory).
* :func:`thd` is the classical total harmonic distortion of a periodic signal, exact on
  the textbook waveforms; with ``f1 <= f_cut < 2 f1`` :func:`torque_distortion` equals it.
* :func:`safe_objectives` turns a failed candidate (NaN, inf, unstable) into finite,
  dominated penalty values and a flag, so a NaN never reaches the Pareto front.
* :func:`ripple_ratio` is the open-loop torque ripple (RMS of the AC part over the mean)
  from exact window integrals.

Nothing here knows about the simulation: each function takes arrays (1-D, or 2-D with one
row per candidate) and returns numbers. Bad arguments raise ``ValueError`` naming the
argument, the value and what is allowed. Non-finite values in a candidate's *outcome*
(``measured`` of :func:`iae`, ``torque`` of :func:`torque_distortion`) are not an error:
that row's result is NaN, which :func:`safe_objectives` then penalises.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ._jit import jit
from .checks import check_positive, check_signal

__all__ = [
    "torque_band_energies",
    "move_metrics",
    "F_CUT_DEFAULT",
    "PENALTY_IAE",
    "PENALTY_THD",
    "iae",
    "thd",
    "torque_distortion",
    "check_cutoff",
    "iae_rows",
    "f2_rows",
    "low_band_top",
    "safe_objectives",
    "ripple_ratio",
    "hold_error",
    "hold_rows",
    "SETTLE_TOL",
]

#: Default cutoff of :func:`torque_distortion` between demanded torque and ripple (Hz).
#:
#: The intent: below it the torque the reference demands, which changes every 0.1 s
#: (10 Hz); above it the ripple: six-step commutation ripple at ``6 p omega / (2 pi)`` Hz
#: (p = 7 pole pairs: 6.68 Hz per rad/s of mechanical speed, 334 Hz at 50 rad/s), the
#: 20 kHz PWM ripple and current-loop ringing. 50 Hz separates commutation ripple from
#: the reference for speeds above ``50 * 2 pi / (6 p) = 7.5 rad/s``; below that speed
#: the commutation ripple is slow enough to count as demanded torque. The cutoff is a
#: choice, not a property of the loop: the tuned position loops cross over at tens to
#: hundreds of Hz (lecture 6's search box reaches a third of the speed loop's bandwidth,
#: about 370 Hz for six-step), and the acceleration and braking pulses of their moves,
#: about a millisecond each, put most of their energy between 50 Hz and 1 kHz, above
#: the cutoff. Lecture 6 shows that this motion torque, not ripple, dominates f2.
F_CUT_DEFAULT = 50.0

#: Penalty for f1 of a failed candidate (rad s). A position error cannot grow faster than
#: the no-load speed (about 128 rad/s at 12 V, 255 rad/s with the line-to-line reading of
#: ke), so a finite run of seconds stays orders of magnitude below this value.
PENALTY_IAE = 1.0e6

#: Penalty for f2 (and cap of :func:`torque_distortion`, :func:`ripple_ratio`) (-).
PENALTY_THD = 1.0e6

#: Settling tolerance of a closed-loop run (rad): the loop has settled when the position
#: error stays within it over the second half of the final hold (:func:`hold_error`).
#: 0.05 rad (2.9 degrees) is 1.6 % of the default trajectory's largest move (pi rad), in
#: the 2 % band :func:`move_metrics` settles to, and 30 to 50 times the final errors of
#: the tuned fronts (about 1 mrad); a limit cycle or a loop that runs away leaves it by
#: far (the gains 1e12 1/s, 1e12 1/s^2, 1e12 chatter 1.1 rad off the target).
SETTLE_TOL = 0.05

# An energy below this fraction of the record's total energy is rounding noise (-).
_REL_ENERGY_FLOOR = 1e-24
# Relative rounding allowed between a mean of squares and the square of a mean (-), taken
# of the larger of the two but never of less than the smallest normal double (N^2 m^2):
# below it a double has no relative precision left (a square of 2e-162 N m rounds to 0 or
# to the denormal 5e-324), so any difference there is rounding.
_SQ_REL_TOL = 1e-9
_SQ_FLOOR = 2.2250738585072014e-308
# Tolerance (samples) for "a whole number of periods spans a whole number of samples".
_SAMPLE_TOL = 1e-6


# --- f1 ---------------------------------------------------------------------------------
def iae(t, reference, measured):
    """Integral of the absolute error, ``integral |reference - measured| dt``.

    The error ``e`` is taken as piecewise linear between samples and ``|e|`` is integrated
    exactly: the trapezoidal rule on ``|e|``, with a zero crossing inside an interval
    located so that the rule does not bridge it (for ``e = [-1, 1]`` over 1 s the result
    is 0.5, not 1). Without sign changes this is the plain trapezoidal rule.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times (s), finite and strictly increasing, n >= 2; need not be uniform.
    reference : array_like, shape (n,) or (k, n)
        Reference, e.g. the mechanical position reference (rad); finite. A 1-D reference
        is shared by all rows of a 2-D ``measured``.
    measured : array_like, shape (n,) or (k, n)
        Measured value, e.g. the mechanical position (rad), one row per candidate.
        Non-finite samples are allowed and make that row's result NaN.

    Returns
    -------
    float or numpy.ndarray, shape (k,)
        The integral (unit of the signal times s: rad s for positions); a float when both
        inputs are 1-D, otherwise one value per row.

    Raises
    ------
    ValueError
        If ``t`` is not finite, not strictly increasing or shorter than 2 samples, if the
        shapes do not match, or if ``reference`` is not finite.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t has shape {t.shape}: must be 1-D with at least 2 samples")
    if not np.all(np.isfinite(t)):
        raise ValueError("t contains NaN or inf: sample times must be finite")
    dt = np.diff(t)
    if not np.all(dt > 0):
        i = int(np.argmin(dt > 0))
        raise ValueError(
            f"t must be strictly increasing: t[{i + 1}] = {t[i + 1]!r} <= t[{i}] = {t[i]!r}"
        )
    r = check_signal("reference", reference, n=t.size)
    m = check_signal("measured", measured, n=t.size, finite=False)
    if r.ndim == 2 and m.ndim == 2 and r.shape[0] != m.shape[0]:
        raise ValueError(
            f"reference has {r.shape[0]} rows and measured {m.shape[0]}: must be equal "
            "(or give a 1-D reference shared by all rows)"
        )
    out = iae_rows(dt, np.atleast_2d(r), np.atleast_2d(m))
    if r.ndim == 1 and m.ndim == 1:
        return float(out[0])
    return out


@jit
def iae_rows(dt, r, m):
    """The integral of ``|r - m|`` per row: the computation of :func:`iae`, without its
    checks (the simulation calls it on its own samples). Compiled: one pass, no error
    array.

    Parameters
    ----------
    dt : numpy.ndarray, shape (n - 1,)
        Sample intervals (s).
    r : numpy.ndarray, shape (1, n) or (k, n)
        Reference (rad), one row shared or one per row of ``m``.
    m : numpy.ndarray, shape (k, n)
        Measured value (rad).

    Returns
    -------
    numpy.ndarray, shape (k,)
        The integral (rad s), with the error linear between samples.
    """
    k = max(r.shape[0], m.shape[0])
    out = np.empty(k)
    for j in range(k):
        jr = j if r.shape[0] > 1 else 0
        jm = j if m.shape[0] > 1 else 0
        acc = 0.0
        for i in range(m.shape[1] - 1):
            x0 = r[jr, i] - m[jm, i]
            x1 = r[jr, i + 1] - m[jm, i + 1]
            a0 = abs(x0)
            a1 = abs(x1)
            if (x0 < 0.0 < x1) or (x1 < 0.0 < x0):
                # across a zero crossing the two triangles have area
                # (a0^2 + a1^2) / (2 (a0 + a1)) dt
                acc += (a0 * a0 + a1 * a1) / (2.0 * (a0 + a1)) * dt[i]
            else:  # no sign change (a zero sample included): trapezoid; NaN stays NaN
                acc += 0.5 * (a0 + a1) * dt[i]
        out[j] = acc
    return out


# --- classical THD ----------------------------------------------------------------------
def thd(x, fs, f1, n_harmonics=None):
    """Classical total harmonic distortion ``sqrt(sum_{h=2..N} X_h^2) / X_1`` (a ratio).

    ``X_h`` is the amplitude of harmonic ``h`` of the fundamental ``f1``; the DC part is
    ignored. The amplitudes are read from the DFT bins of a record of whole periods, where
    every harmonic falls exactly on a bin, so a periodic signal whose harmonics lie below
    fs/2 gives its THD to rounding.

    Record handling (leakage): the function uses the last ``M`` samples of ``x`` (the end
    of a record is the most settled) where ``M = K fs / f1`` spans the largest whole
    number ``K`` of periods that is also a whole number of samples (to 1e-6 sample). If no
    such ``K >= 1`` fits in the record (``fs / f1`` not commensurate), ``M`` is rounded to
    the nearest sample for the largest ``K`` that fits and a ``RuntimeWarning`` says so: the
    leakage error is then of the order of ``0.5 / M`` of the fundamental. A record shorter
    than one period is refused.

    Textbook values: a square wave has THD ``sqrt(pi^2/8 - 1) = 0.48343``, a triangle
    ``sqrt(pi^4/96 - 1) = 0.12115`` and a sawtooth ``sqrt(pi^2/6 - 1) = 0.80308``, with
    harmonics to infinity. A *sampled* waveform carries its harmonics above fs/2 aliased
    onto lower ones; sampled at bin centres with 4096 samples per period and all harmonics
    below fs/2 included, this function gives the three values to within 5e-7 (the error
    falls as ``(f1/fs)^2``; at 64 samples per period it is about 1e-3).

    Parameters
    ----------
    x : array_like, shape (n,) or (k, n)
        Uniformly sampled signal (any unit), finite; one row per signal if 2-D.
    fs : float
        Sampling rate (Hz).
    f1 : float
        Fundamental frequency (Hz), ``0 < f1 < fs/2``.
    n_harmonics : int, optional
        Highest harmonic order ``N`` included (``N >= 2`` and ``N f1 < fs/2``). Default:
        every harmonic strictly below fs/2 (a harmonic exactly at fs/2 has no defined
        amplitude and is left out).

    Returns
    -------
    float or numpy.ndarray, shape (k,)
        THD as a ratio (not percent); one value per row for a 2-D ``x``.

    Raises
    ------
    ValueError
        On a non-finite ``x``, ``fs <= 0``, ``f1 <= 0`` or ``f1 >= fs/2``, a record shorter
        than one period, an out-of-range ``n_harmonics``, or a zero fundamental.
    """
    fs = check_positive("fs", fs)
    if isinstance(f1, bool) or not isinstance(f1, (int, float, np.integer, np.floating)):
        raise ValueError(f"f1 = {f1!r}: must be a real number (Hz)")
    f1 = float(f1)
    if not math.isfinite(f1) or f1 <= 0.0 or f1 >= fs / 2:
        raise ValueError(
            f"f1 = {f1!r} Hz: allowed is 0 < f1 < fs/2 = {fs / 2:g} Hz (the fundamental "
            "must be sampled at least twice per period)"
        )
    a = check_signal("x", x)
    n = a.shape[-1]
    P = fs / f1  # samples per period
    k_max = math.floor(n / P + 1e-9)
    if k_max < 1:
        raise ValueError(
            f"x holds {n} samples = {n / P:.3g} periods of f1 = {f1:g} Hz at fs = {fs:g} Hz: "
            "need at least one whole period"
        )
    ks = np.arange(k_max, 0, -1)
    m = ks * P
    exact = np.abs(m - np.rint(m)) <= _SAMPLE_TOL
    if np.any(exact):
        K = int(ks[np.argmax(exact)])
    else:
        K = k_max
        warnings.warn(
            f"thd: fs/f1 = {P:.9g} samples per period; no whole number of periods in the "
            f"record is a whole number of samples, so {K} periods are rounded to "
            f"{int(np.rint(K * P))} samples (leakage error of order {0.5 / (K * P):.1g})",
            RuntimeWarning,
            stacklevel=2,
        )
    M = int(np.rint(K * P))
    h_max = math.ceil(M / (2 * K)) - 1  # highest h with h K < M / 2
    if n_harmonics is None:
        N = h_max
    else:
        if (
            isinstance(n_harmonics, bool)
            or not isinstance(n_harmonics, (int, np.integer))
            or not 2 <= n_harmonics <= h_max
        ):
            raise ValueError(
                f"n_harmonics = {n_harmonics!r}: allowed is a whole number 2 <= n_harmonics "
                f"<= {h_max} (harmonics must lie below fs/2 = {fs / 2:g} Hz)"
            )
        N = int(n_harmonics)
    if N < 2:
        raise ValueError(
            f"f1 = {f1:g} Hz at fs = {fs:g} Hz leaves no harmonic below fs/2: "
            "allowed is f1 < fs/4 for a THD"
        )
    seg = a[..., n - M :]
    X = np.abs(np.fft.rfft(seg, axis=-1))
    fund = X[..., K]
    harm = X[..., 2 * K : N * K + 1 : K]
    scale = np.sqrt(M * np.sum(seg * seg, axis=-1))  # = sqrt(sum |X_full|^2) by Parseval
    if np.any(fund <= 1e-12 * scale) or np.any(scale == 0):
        raise ValueError(
            f"x has no component at f1 = {f1:g} Hz: the THD of a zero fundamental is undefined"
        )
    out = np.sqrt(np.sum(harm * harm, axis=-1)) / fund
    if out.ndim == 0:
        return float(out)
    return out


# --- f2 ---------------------------------------------------------------------------------
def check_cutoff(f_cut, fs, n):
    """Refuse a cutoff :func:`torque_distortion` cannot use on ``n`` samples at rate ``fs``.

    Allowed is ``0 < f_cut < fs/2`` and a record long enough to hold one DFT bin below the
    cutoff, ``n / fs >= 1 / f_cut``. Returns ``(f_cut, fs)`` as floats (Hz); raises
    ValueError naming what is wrong. :func:`bldc_course.simulate.simulate` calls it before
    simulating, so a too-short run is refused before its cost is paid.
    """
    fs = check_positive("fs", fs)
    if isinstance(f_cut, bool) or not isinstance(f_cut, (int, float, np.integer, np.floating)):
        raise ValueError(f"f_cut = {f_cut!r}: must be a real number (Hz)")
    f_cut = float(f_cut)
    if not math.isfinite(f_cut) or not 0.0 < f_cut < fs / 2:
        raise ValueError(f"f_cut = {f_cut!r} Hz: allowed is 0 < f_cut < fs/2 = {fs / 2:g} Hz")
    if math.floor(f_cut * n / fs + 1e-9) < 1:
        raise ValueError(
            f"f_cut = {f_cut:g} Hz is below the frequency resolution fs/n = {fs / n:g} Hz of "
            f"a record of n = {n} samples: need a record of at least 1/f_cut = "
            f"{1 / f_cut:g} s"
        )
    return f_cut, fs


def torque_distortion(torque, fs, f_cut=F_CUT_DEFAULT, torque_sq=None):
    """Torque distortion f2: ripple energy over demanded energy, ``sqrt(E_high / E_low)``.

    Definition. Remove the mean of the torque (DC is excluded, as in the classical THD),
    take its one-sided energy spectrum (``rfft`` scaled by Parseval, so the bins add up
    to ``integral (T - mean)^2 dt`` in N^2 m^2 s) and split it at ``f_cut``::

        E_low  = energy in 0 < f <= f_cut       (the torque the motion demands)
        E_high = energy in f > f_cut            (ripple)
        f2     = sqrt(E_high / E_low)

    Rationale. The paper ranks gains by the "THD of the torque", but a move-and-hold
    torque has no fundamental and may average to zero, so harmonics of what? The low band
    plays the fundamental's role: accelerating, braking and holding against a load is
    what the motion needs and lies below the position loop's bandwidth; commutation ripple,
    PWM ripple and current-loop ringing lie above. For a periodic torque with fundamental
    ``f1``, a record of whole periods and ``f1 <= f_cut < 2 f1`` the low band holds exactly
    the fundamental and f2 equals :func:`thd` (all harmonics below fs/2; a component
    exactly at fs/2, which :func:`thd` leaves out, counts here as ripple). See
    :data:`F_CUT_DEFAULT` for the choice of the cutoff.

    Bin means. ``torque`` is a uniformly sampled series of BIN MEANS: sample ``j`` is the
    exact mean of the torque over ``[j/fs, (j+1)/fs)``, as the simulation kernel computes
    it. Averaging hides the ripple inside a bin (with fs = f_pwm, all of the PWM ripple).
    Without ``torque_sq`` the series is split as given (the formula above), which is what
    equals :func:`thd`. With ``torque_sq``, the exact bin mean of torque^2, the split is
    of the energy of the continuous torque, independent of ``fs``::

        E_total = sum((torque - mean)^2) / fs + sum(torque_sq - torque^2) / fs   (exact)
        E_low   = sum over bins 0 < f_k <= f_cut of  E_k / sinc(f_k / fs)^2
        E_high  = max(E_total - E_low, 0)

    The second term of ``E_total`` is the intra-bin energy. Most of it is ripple above
    fs/2, but it also holds the slope of the slow torque inside each bin: a component at
    ``f`` loses the factor ``sinc(f/fs)^2`` of its energy to it (the box response of the
    bin average), about ``(pi f/fs)^2 / 3``. Adding the intra-bin energy to E_high as it
    is would put a floor of about ``(pi f/fs) / sqrt(3)`` under f2 (0.9 % at fs = 1 kHz
    for a 5 Hz move, 0.05 % at 20 kHz) and make f2 depend on the output rate; dividing
    the low band by the box response gives that energy back to E_low. It is exact for a
    torque whose content in the low band does not come from aliases of frequencies
    above fs - f_cut (a torque ripple that is periodic within each bin aliases nowhere).

    No motion. If E_low is zero (to rounding: below 1e-24 of the record's total energy)
    the ratio is undefined; the result is then :data:`PENALTY_THD`, never NaN or inf, and
    every result is capped at it. :func:`safe_objectives` flags such a value as failed.

    Parameters
    ----------
    torque : array_like, shape (n,) or (k, n)
        Bin means of the electromagnetic torque (N m) at rate ``fs``, one row per
        candidate. Non-finite samples make that row's result NaN.
    fs : float
        Sample (bin) rate (Hz).
    f_cut : float, optional
        Cutoff between demanded torque and ripple (Hz), ``0 < f_cut < fs/2``, and at least
        one DFT bin ``fs/n`` of the record: ``f_cut >= fs/n``. Default
        :data:`F_CUT_DEFAULT`.
    torque_sq : array_like, shape of ``torque``, optional
        Bin means of torque^2 (N^2 m^2). Must not fall below ``torque**2`` by more than
        rounding (mean of squares >= square of mean; 1e-9 of the larger, and values
        below the smallest normal double, 2.2e-308 N^2 m^2, count as equal). Given, f2
        measures the continuous torque (see above); omitted, the series as sampled.

    Returns
    -------
    float or numpy.ndarray, shape (k,)
        f2 (-), in ``[0, PENALTY_THD]`` or NaN for a non-finite row; one value per row.

    Raises
    ------
    ValueError
        On a bad ``fs`` or ``f_cut``, a record too short to hold a bin below ``f_cut``,
        mismatched shapes, or a ``torque_sq`` below ``torque**2``.
    """
    x = check_signal("torque", torque, finite=False)
    n = x.shape[-1]
    f_cut, fs = check_cutoff(f_cut, fs, n)
    sq = None
    if torque_sq is not None:
        sq = np.asarray(torque_sq, dtype=float)
        if sq.shape != x.shape:
            raise ValueError(
                f"torque_sq has shape {sq.shape}: must equal the shape of torque {x.shape}"
            )
        with np.errstate(invalid="ignore", over="ignore"):
            scale = np.maximum(np.maximum(np.abs(sq), x * x), _SQ_FLOOR)
            bad = sq - x * x < -_SQ_REL_TOL * scale
        if np.any(bad):
            i = np.unravel_index(int(np.argmax(bad)), bad.shape)
            raise ValueError(
                f"torque_sq{[int(v) for v in i]} = {float(sq[i])!r} < torque{[int(v) for v in i]}"
                f"**2 = {float(x[i]) ** 2!r}: a bin mean of torque^2 cannot be below the square "
                "of the bin mean by more than rounding (1e-9 of the larger)"
            )
        sq = np.atleast_2d(sq)
    out = f2_rows(np.atleast_2d(x), sq, fs, low_band_top(f_cut, fs, n))
    return float(out[0]) if x.ndim == 1 else out


def low_band_top(f_cut, fs, n):
    """Highest DFT bin index (-) in the low band ``0 < f <= f_cut`` of a record.

    Parameters
    ----------
    f_cut : float
        Cutoff (Hz).
    fs : float
        Sample rate (Hz).
    n : int
        Number of samples of the record.
    """
    return math.floor(f_cut * n / fs + 1e-9)


def f2_rows(x, sq, fs, k_cut):
    """f2 per row: the computation of :func:`torque_distortion`, without its checks.

    The simulation calls it on its own samples (the cutoff checked before the run), the
    public function after checking its arguments: one implementation for both.

    Parameters
    ----------
    x : numpy.ndarray, shape (k, n)
        Bin means of the torque (N m), one row per candidate.
    sq : numpy.ndarray, shape (k, n) or None
        Bin means of torque^2 (N^2 m^2), or None to split the series as sampled.
    fs : float
        Bin rate (Hz).
    k_cut : int
        Highest DFT bin of the low band (:func:`low_band_top`).

    Returns
    -------
    numpy.ndarray, shape (k,)
        f2 (-) per row; NaN for a non-finite row, :data:`PENALTY_THD` for a silent one.
    """
    n = x.shape[-1]
    with np.errstate(invalid="ignore", over="ignore"):
        xc = x - np.mean(x, axis=-1, keepdims=True)
        E = _bin_energies(xc, n, fs)  # N^2 m^2 s per bin
        total = np.sum(x * x, axis=-1) / fs  # with DC: the scale of rounding
        if sq is None:
            e_low = np.sum(E[..., 1 : k_cut + 1], axis=-1)
            e_high = np.sum(E[..., k_cut + 1 :], axis=-1)
        else:
            # the bin average hides sinc(f/fs)^2 of each slow component: give it back to
            # the low band; the high band is the rest of the exact AC energy
            box = np.sinc(np.arange(1, k_cut + 1) / n) ** 2
            e_low = np.sum(E[..., 1 : k_cut + 1] / box, axis=-1)
            intra = np.sum(np.maximum(sq - x * x, 0.0), axis=-1) / fs
            total = total + intra
            e_high = np.maximum(np.sum(xc * xc, axis=-1) / fs + intra - e_low, 0.0)
        silent = e_low <= _REL_ENERGY_FLOOR * total  # no motion to measure against
        f2 = np.minimum(np.sqrt(e_high / np.where(silent, 1.0, e_low)), PENALTY_THD)
    return np.where(np.isfinite(total), np.where(silent, PENALTY_THD, f2), np.nan)


def _bin_energies(xc, n, fs):
    """One-sided energy per DFT bin (N^2 m^2 s) of the rows of ``xc``, scaled by Parseval so
    that the bins add up to ``sum(xc^2) / fs``."""
    X = np.fft.rfft(xc, axis=-1)
    w = np.full(X.shape[-1], 2.0)
    w[0] = 1.0
    if n % 2 == 0:
        w[-1] = 1.0
    return w * (X.real**2 + X.imag**2) / (n * fs)


# --- failed candidates ------------------------------------------------------------------
def safe_objectives(f1, f2, ok=None):
    """Finite objectives for every candidate, with failed ones penalised and flagged.

    A candidate has failed if ``ok`` is False for it (the simulation reported a diverged
    or aborted run), if either objective is NaN, inf or negative, or if it reaches its
    penalty (:data:`PENALTY_IAE`, :data:`PENALTY_THD`; :func:`torque_distortion` returns
    the latter for a torque without motion). A failed candidate gets BOTH penalties, so
    every sane candidate dominates it; no NaN or inf is returned and nothing raises.

    The tuning layer also turns ``failed`` into a constraint violation, e.g.
    ``out["G"] = np.where(failed, 1.0, -1.0)``: pymoo ranks infeasible candidates after
    every feasible one, while a NaN objective would poison the non-dominated sorting
    and the crowding distance of a whole population.

    Parameters
    ----------
    f1 : array_like
        Position objective per candidate (rad s), e.g. from :func:`iae`.
    f2 : array_like
        Torque objective per candidate (-), e.g. from :func:`torque_distortion`.
    ok : array_like of bool, optional
        True where the simulation of the candidate succeeded. Default: all True.

    Returns
    -------
    f1 : numpy.ndarray
        Finite f1 (rad s), ``PENALTY_IAE`` where failed.
    f2 : numpy.ndarray
        Finite f2 (-), ``PENALTY_THD`` where failed.
    failed : numpy.ndarray of bool
        True for a failed candidate. All three share the broadcast shape of the inputs.
    """
    a, b, o = np.broadcast_arrays(
        np.asarray(f1, dtype=float), np.asarray(f2, dtype=float),
        np.asarray(True if ok is None else ok, dtype=bool),
    )  # fmt: skip
    # sane: in [0, penalty); NaN fails every comparison, inf one of them
    with np.errstate(invalid="ignore"):
        sane = o & (a >= 0.0) & (a < PENALTY_IAE) & (b >= 0.0) & (b < PENALTY_THD)
    return np.where(sane, a, PENALTY_IAE), np.where(sane, b, PENALTY_THD), ~sane


# --- open-loop ripple -------------------------------------------------------------------
def ripple_ratio(torque_mean, torque_sq_mean):
    """Relative torque ripple, RMS of (torque - mean) over |mean|, from exact integrals.

    Over a window, with ``m`` the mean torque and ``ms`` the mean of torque^2 (both exact
    integrals divided by the window length, as the kernel accumulates them)::

        ripple = sqrt(max(ms - m^2, 0)) / |m|

    ``max(., 0)`` absorbs rounding; the difference cancels, so a ripple below about 1e-8
    is not resolved. For a window of uniform bins, pass ``tau.mean()`` and
    ``tau_sq.mean()`` of the bin means. Where ``m == 0`` the relative ripple is undefined
    and the result is :data:`PENALTY_THD` (finite); every result is capped at it.

    Parameters
    ----------
    torque_mean : array_like
        Mean torque over the window (N m).
    torque_sq_mean : array_like
        Mean of torque^2 over the window (N^2 m^2), >= ``torque_mean**2`` up to rounding.

    Returns
    -------
    float or numpy.ndarray
        Ripple ratio (-), elementwise over the broadcast inputs.

    Raises
    ------
    ValueError
        If an input is not finite or the mean of squares is below the squared mean by
        more than rounding (1e-9 relative, of at least the smallest normal double
        2.2e-308 N^2 m^2: values that small have no relative precision).
    """
    m = np.asarray(torque_mean, dtype=float)
    ms = np.asarray(torque_sq_mean, dtype=float)
    for name, v in (("torque_mean", m), ("torque_sq_mean", ms)):
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name} contains NaN or inf: must be finite")
    m, ms = np.broadcast_arrays(m, ms)
    var = ms - m * m
    bad = var < -_SQ_REL_TOL * np.maximum(np.maximum(np.abs(ms), m * m), _SQ_FLOOR)
    if np.any(bad):
        i = np.unravel_index(int(np.argmax(bad)), bad.shape)
        raise ValueError(
            f"torque_sq_mean = {ms[i]!r} < torque_mean**2 = {m[i] ** 2!r}: a mean of squares "
            "cannot be below the square of the mean"
        )
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r = np.sqrt(np.maximum(var, 0.0)) / np.abs(m)
    out = np.where(m == 0, PENALTY_THD, np.minimum(r, PENALTY_THD))
    if out.ndim == 0:
        return float(out)
    return out


def hold_error(reference, measured):
    """Largest position error over the second half of the final hold (rad).

    The final hold is the trailing stretch of samples in which the reference keeps its
    last value (after the last move of a move-and-hold trajectory); its second half, at
    least the last sample, is where a loop that settles has settled. A reference that
    moves up to its last sample leaves only that sample: the result is then the final
    error. Compared with :data:`SETTLE_TOL` it tells a settled loop from a limit cycle,
    an unstable loop or one too slow for the hold.

    Parameters
    ----------
    reference : array_like, shape (n,) or (k, n)
        Position reference at the samples (rad), finite; a 1-D reference is shared by
        all rows of a 2-D ``measured``.
    measured : array_like, shape (n,) or (k, n)
        Measured position (rad), one row per candidate; a non-finite sample in the window
        makes that row's result NaN.

    Returns
    -------
    error : float or numpy.ndarray, shape (k,)
        ``max |reference - measured|`` over the window (rad).
    start : int or numpy.ndarray, shape (k,)
        Index of the window's first sample (-).

    Raises
    ------
    ValueError
        If the shapes do not match, a row is empty, or ``reference`` is not finite.
    """
    m = check_signal("measured", measured, finite=False)
    r = check_signal("reference", reference, n=m.shape[-1])
    if m.shape[-1] < 1:
        raise ValueError("measured has no samples: need at least one")
    if r.ndim == 2 and m.ndim == 2 and r.shape[0] != m.shape[0]:
        raise ValueError(
            f"reference has {r.shape[0]} rows and measured {m.shape[0]}: must be equal "
            "(or give a 1-D reference shared by all rows)"
        )
    err, start = hold_rows(np.atleast_2d(r), np.atleast_2d(m))
    if r.ndim == 1 and m.ndim == 1:
        return float(err[0]), int(start[0])
    return err, start


@jit
def hold_rows(r, m):
    """:func:`hold_error` per row, without its checks (the simulation calls it on its own
    samples).

    Parameters
    ----------
    r : numpy.ndarray, shape (1, n) or (k, n)
        Position reference (rad), one row shared or one per row of ``m``.
    m : numpy.ndarray, shape (k, n)
        Measured position (rad).

    Returns
    -------
    tuple of numpy.ndarray, shape (k,)
        The error (rad) and the window's first index (-).
    """
    k = max(r.shape[0], m.shape[0])
    n = m.shape[1]
    err = np.empty(k)
    start = np.empty(k, dtype=np.int64)
    for j in range(k):
        jr = j if r.shape[0] > 1 else 0
        jm = j if m.shape[0] > 1 else 0
        last = r[jr, n - 1]
        i0 = n - 1
        while i0 > 0 and r[jr, i0 - 1] == last:
            i0 -= 1
        s = i0 + (n - i0) // 2  # the second half of the hold, its last sample at least
        e = 0.0
        for i in range(s, n):
            d = abs(r[jr, i] - m[jm, i])
            if d != d:  # a NaN stays NaN
                e = d
                break
            if d > e:
                e = d
        err[j] = e
        start[j] = s
    return err, start


def move_metrics(t, theta, trajectory, tol=0.02):
    """Per move of a move-and-hold reference (after the first): settling, overshoot, error.

    Parameters
    ----------
    t : array_like
        Sample times (s).
    theta : array_like
        Measured mechanical position at ``t`` (rad), one candidate.
    trajectory : bldc_course.trajectory.Trajectory
        The reference (its move times and targets).
    tol : float
        Settling band as a fraction of the move (-), at least 1 mrad.

    Returns
    -------
    numpy.ndarray
        One row per move: settling time (s, NaN if it never settles), overshoot (%),
        absolute error at the end of the hold (rad).
    """
    t = np.asarray(t, dtype=float)
    th = np.asarray(theta, dtype=float)
    traj = trajectory
    ends = list(traj.times[1:]) + [traj.duration + 1.0]
    out = []
    for i in range(1, traj.n_moves):
        seg = (t >= traj.times[i]) & (t < ends[i])
        d = traj.targets[i] - traj.targets[i - 1]
        e = traj.targets[i] - th[seg]
        outside = np.flatnonzero(np.abs(e) > max(tol * abs(d), 1e-3))
        settle = (
            math.nan
            if outside.size == 0 or outside[-1] + 1 >= e.size
            else (t[seg][outside[-1] + 1] - traj.times[i])
        )
        over = 100 * max(0.0, float(np.max(-np.sign(d) * e))) / abs(d)
        out.append((settle, over, abs(e[-1])))
    return np.array(out)


def torque_band_energies(x, sq, fs, edges):
    """Torque energy (N^2 m^2 s) per frequency band, plus the energy inside the bins.

    The split of :func:`torque_distortion` into more bands, for the lecture on what f2
    measures: the mean removed, a Parseval-scaled rfft of the bin means; the bin average
    hides the factor sinc^2(f/fs) of each slow component, so the lowest band is divided by
    it and that part is taken back from the in-bin energy, and the bands add up to the
    exact AC energy.  With ``edges = [0, f_cut, fs/2]``, sqrt(sum of the bands above the
    first / the first) is ``torque_distortion(x, fs, f_cut, sq)`` (lecture 6 checks it).

    Parameters
    ----------
    x : array_like
        Exact bin means of the torque (N m) at the bin rate ``fs``.
    sq : array_like
        Exact bin means of the torque squared (N^2 m^2).
    fs : float
        Bin rate (Hz).
    edges : sequence of float
        Band edges (Hz), increasing from 0; ``edges[1]`` is the low band's top.

    Returns
    -------
    numpy.ndarray
        ``len(edges) - 1`` band energies and, last, the in-bin energy above ``fs/2``.
    """
    x = np.asarray(x, dtype=float)
    sq = np.asarray(sq, dtype=float)
    n = x.size
    X = np.fft.rfft(x - x.mean())
    f = np.fft.rfftfreq(n, 1.0 / fs)
    w = np.where((f > 0) & (f < fs / 2), 2.0, 1.0)
    E = w * np.abs(X) ** 2 / (n * fs)
    E[0] = 0.0
    low = (f > 0) & (f <= edges[1])
    in_bins = np.sum(np.maximum(sq - x * x, 0.0)) / fs
    moved = np.sum(E[low] * (1.0 / np.sinc(f[low] / fs) ** 2 - 1.0))
    E[low] /= np.sinc(f[low] / fs) ** 2
    bands = [E[(f > a) & (f <= b)].sum() for a, b in zip(edges[:-1], edges[1:], strict=True)]
    return np.array(bands + [max(in_bins - moved, 0.0)])


# --- readings of the torque objective -------------------------------------------------
