"""Tests of bldc_course.objectives: each checks a law against an analytic value."""

import math
import warnings

import numpy as np
import pytest

from bldc_course.objectives import (
    F_CUT_DEFAULT,
    PENALTY_IAE,
    PENALTY_THD,
    iae,
    ripple_ratio,
    safe_objectives,
    thd,
    torque_distortion,
)

SQUARE = math.sqrt(math.pi**2 / 8 - 1)  # 0.48343
TRIANGLE = math.sqrt(math.pi**4 / 96 - 1)  # 0.12115
SAWTOOTH = math.sqrt(math.pi**2 / 6 - 1)  # 0.80308


def phase(P, periods):
    """Phase in [0, 1) at bin centres, P samples per period."""
    n = np.arange(int(P * periods))
    return ((n + 0.5) / P) % 1.0


def square(ph):
    return np.where(ph < 0.5, 1.0, -1.0)


def triangle(ph):
    return 2 * np.abs(2 * ph - 1) - 1


def sawtooth(ph):
    return 2 * ph - 1


def synthetic(t, f1):
    """Fundamental (amplitude 1) + harmonics 2, 3, 5 of amplitudes 0.1, 0.3, 0.2."""
    w = 2 * np.pi * f1
    return (
        np.sin(w * t)
        + 0.1 * np.sin(2 * w * t + 0.4)
        + 0.3 * np.sin(3 * w * t)
        + 0.2 * np.cos(5 * w * t)
    )


SYN_THD = math.sqrt(0.1**2 + 0.3**2 + 0.2**2)


# --- thd --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "wave, expected", [(square, SQUARE), (triangle, TRIANGLE), (sawtooth, SAWTOOTH)]
)
def test_thd_textbook_waveforms(wave, expected):
    P, f1 = 4096, 50.0
    x = wave(phase(P, 2))
    # docstring: sampled at 4096 samples/period the aliasing error is below 5e-7
    assert thd(x, P * f1, f1) == pytest.approx(expected, abs=1e-6)


def test_thd_textbook_error_shrinks_with_oversampling():
    # the aliasing error of the sampled square falls as (f1/fs)^2
    errs = [abs(thd(square(phase(P, 1)), P, 1.0) - SQUARE) for P in (64, 256)]
    assert errs[0] > 1e-4
    assert errs[1] == pytest.approx(errs[0] / 16, rel=0.05)


def test_thd_sine_and_dc_offset():
    P = 1000
    x = np.sin(2 * np.pi * phase(P, 3))
    assert thd(x, P, 1.0) < 1e-9
    sq = square(phase(256, 4))
    assert thd(sq + 3.0, 256, 1.0) == pytest.approx(thd(sq, 256, 1.0), rel=1e-12)


def test_thd_synthetic_exact_and_n_harmonics():
    fs, f1 = 10_000.0, 100.0
    t = np.arange(400) / fs  # 4 periods
    x = synthetic(t, f1)
    assert thd(x, fs, f1) == pytest.approx(SYN_THD, rel=1e-12)
    assert thd(x, fs, f1, n_harmonics=3) == pytest.approx(math.hypot(0.1, 0.3), rel=1e-12)
    assert thd(x, fs, f1, n_harmonics=2) == pytest.approx(0.1, rel=1e-12)


def test_thd_truncates_to_whole_periods_at_the_end():
    fs, f1 = 10_000.0, 100.0
    t = np.arange(250) / fs  # 2.5 periods: the last 2 are used
    x = synthetic(t, f1)
    x[:50] = np.linspace(5.0, -3.0, 50)  # a start-up transient in the first half period
    # the first 2 periods would include the transient: the result would be far off
    assert thd(x, fs, f1) == pytest.approx(SYN_THD, rel=1e-12)


def test_thd_uses_commensurate_window_when_it_exists():
    fs, f1 = 1000.0, 3.0  # 333.33 samples per period: 3 periods = 1000 samples exactly
    t = np.arange(1100) / fs
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert thd(synthetic(t, f1), fs, f1) == pytest.approx(SYN_THD, rel=1e-9)


def test_thd_incommensurate_warns_and_is_close():
    fs, f1 = 1000.0, 3.0
    t = np.arange(833) / fs  # 2.5 periods, no whole-period window on whole samples
    with pytest.warns(RuntimeWarning, match="rounded"):
        value = thd(synthetic(t, f1), fs, f1)
    # leakage of order 0.5 / M = 7.5e-4 of the fundamental
    assert value == pytest.approx(SYN_THD, abs=3e-3)


def test_thd_rows_equal_single_calls():
    P = 512
    rows = np.vstack([square(phase(P, 2)), triangle(phase(P, 2)), sawtooth(phase(P, 2))])
    out = thd(rows, P, 1.0)
    assert out.shape == (3,)
    for r, v in zip(rows, out, strict=True):
        assert v == thd(r, P, 1.0)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(f1=0.0), "f1"),
        (dict(f1=-1.0), "f1"),
        (dict(f1=500.0), "f1"),  # = fs/2
        (dict(f1=float("nan")), "f1"),
        (dict(fs=0.0), "fs"),
        (dict(n_harmonics=1), "n_harmonics"),
        (dict(n_harmonics=1000), "n_harmonics"),
        (dict(n_harmonics=2.5), "n_harmonics"),
    ],
)
def test_thd_refuses_bad_arguments(kwargs, name):
    args = dict(x=np.sin(2 * np.pi * np.arange(1000) / 100), fs=1000.0, f1=10.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        thd(**args)


def test_thd_refuses_nan_short_record_and_zero_fundamental():
    x = np.sin(2 * np.pi * np.arange(1000) / 100)
    x[3] = np.nan
    with pytest.raises(ValueError, match="x contains NaN"):
        thd(x, 1000.0, 10.0)
    with pytest.raises(ValueError, match="period"):
        thd(np.ones(99), 1000.0, 10.0)
    with pytest.raises(ValueError, match="no component"):
        thd(np.sin(2 * np.pi * 3 * np.arange(1000) / 100), 1000.0, 10.0)


# --- torque_distortion --------------------------------------------------------------------
@pytest.mark.parametrize("cut_factor", [1.0, 1.5, 1.99])
def test_f2_equals_thd_for_periodic_torque(cut_factor):
    fs, f1 = 10_000.0, 100.0
    t = np.arange(800) / fs
    for x in (synthetic(t, f1), 0.02 * square(phase(100, 8)) + 0.01):
        assert torque_distortion(x, fs, cut_factor * f1) == pytest.approx(thd(x, fs, f1), rel=1e-10)


def test_f2_cutoff_above_second_harmonic_moves_it_to_the_low_band():
    fs, f1 = 10_000.0, 100.0
    x = synthetic(np.arange(800) / fs, f1)
    expected = math.hypot(0.3, 0.2) / math.hypot(1.0, 0.1)
    assert torque_distortion(x, fs, 2.5 * f1) == pytest.approx(expected, rel=1e-10)


def test_f2_counts_nyquist_component_with_full_energy():
    # A sin (energy A^2/2 per s) + a (-1)^j (energy a^2 per s): f2 = sqrt(2) a / A
    fs, n = 1000.0, 1000
    j = np.arange(n)
    x = 0.5 * np.sin(2 * np.pi * 5 * j / fs) + 0.01 * (-1.0) ** j
    assert torque_distortion(x, fs, 20.0) == pytest.approx(math.sqrt(2) * 0.01 / 0.5, rel=1e-10)


def test_f2_adds_intra_bin_variance_as_ripple():
    fs, A, v, f0 = 2000.0, 0.03, 1e-6, 4.0  # bin means: slow sine; intra-bin variance v
    t = np.arange(2000) / fs
    tau = A * np.sin(2 * np.pi * f0 * t)
    assert torque_distortion(tau, fs, 20.0) < 1e-10
    f2 = torque_distortion(tau, fs, 20.0, torque_sq=tau**2 + v)
    # E_low = (A^2/2) / s^2 with the box response s = sinc(f0/fs); E_high = E_total - E_low
    s2 = np.sinc(f0 / fs) ** 2
    expected = math.sqrt((v - A**2 / 2 * (1 / s2 - 1)) * s2 / (A**2 / 2))
    assert f2 == pytest.approx(expected, rel=1e-9)
    assert f2 == pytest.approx(math.sqrt(2 * v) / A, rel=1e-2)  # the box term is small


def bin_integrals(c, f0, B, fs, n):
    """Exact bin means of tau and tau^2 for tau = c sin(2 pi f0 t) + B tri(fs t).

    tri is a triangle of amplitude 1 with one period per bin, -1 at the bin centre, so
    its bin mean is 0 and its bin mean square 1/3: a PWM current ripple hidden in bins.
    """
    a = 2 * np.pi * f0 / fs
    tc = (np.arange(n) + 0.5) / fs
    sn = np.sin(2 * np.pi * f0 * tc)
    mean_sin = np.sinc(f0 / fs) * sn
    mean_sin2 = 0.5 - 0.5 * np.sinc(2 * f0 / fs) * np.cos(4 * np.pi * f0 * tc)
    K = 2 * np.sin(a / 2) / a + 8 * (np.cos(a / 2) - 1) / a**2  # mean of cos(a v)(4|v| - 1)
    return c * mean_sin, c**2 * mean_sin2 + 2 * c * B * sn * K + B**2 / 3


@pytest.mark.parametrize("fs", [1000.0, 4000.0])
def test_f2_of_ripple_hidden_in_bins_is_exact_and_rate_independent(fs):
    # continuous truth: a 5 Hz sine (demand) and a triangle ripple at fs (ripple)
    c, B, f0 = 1.0, 0.05, 5.0
    m, ms = bin_integrals(c, f0, B, fs, int(fs))  # 1 s: whole periods of f0
    truth = math.sqrt((B**2 / 3) / (c**2 / 2))
    assert torque_distortion(m, fs, 50.0, torque_sq=ms) == pytest.approx(truth, rel=1e-9)
    assert torque_distortion(m, fs, 50.0) < 1e-9  # bin means alone lose the ripple
    # a load torque (DC) is excluded, like the DC part in the classical THD
    d = 0.02
    f2_dc = torque_distortion(m + d, fs, 50.0, torque_sq=ms + 2 * d * m + d**2)
    assert f2_dc == pytest.approx(truth, rel=1e-9)
    # adding the intra-bin energy without the box correction would be rate dependent
    naive = math.sqrt(np.sum(ms - m**2) / np.sum(m**2))
    assert abs(naive - truth) > 1e-4 * (1000.0 / fs) ** 2


def test_f2_of_continuous_square_torque_approaches_textbook():
    # bins aligned with the edges: bin means are the samples, torque_sq = 1 exactly
    P = 4096
    x = square(phase(P, 4))
    f2 = torque_distortion(x, float(P), 1.5, torque_sq=np.ones_like(x))
    assert f2 == pytest.approx(SQUARE, abs=1e-6)  # aliasing error ~ (f1/fs)^2


def test_f2_without_motion_is_finite_penalty():
    fs = 1000.0
    j = np.arange(1000)
    for x in (np.zeros(1000), np.full(1000, 0.037), 0.037 + 0.001 * (-1.0) ** j):
        v = torque_distortion(x, fs, 50.0)
        assert v == PENALTY_THD and np.isfinite(v)
    assert torque_distortion(np.zeros(1000), fs, 50.0, torque_sq=np.full(1000, 1e-4)) == (
        PENALTY_THD
    )


def test_f2_rows_equal_single_calls_and_nan_row_is_isolated():
    fs = 2000.0
    t = np.arange(1200) / fs
    rng = np.random.default_rng(1)
    rows = np.sin(2 * np.pi * 5 * t) + 0.05 * rng.standard_normal((4, t.size))
    sq = rows**2 + 1e-4
    rows[2, 17] = np.nan
    out = torque_distortion(rows, fs, torque_sq=sq)
    assert out.shape == (4,)
    assert np.isnan(out[2])
    for i in (0, 1, 3):
        assert out[i] == torque_distortion(rows[i], fs, torque_sq=sq[i])
        assert 0.0 < out[i] < 1.0


@pytest.mark.parametrize("f_cut", [0.0, -5.0, 1000.0, 2000.0, float("inf")])
def test_f2_refuses_bad_cutoff(f_cut):
    with pytest.raises(ValueError, match="f_cut"):
        torque_distortion(np.ones(1000), 2000.0, f_cut)


def test_f2_refuses_short_record_and_bad_torque_sq():
    with pytest.raises(ValueError, match="f_cut"):
        torque_distortion(np.ones(100), 20_000.0, F_CUT_DEFAULT)  # 5 ms < 1/50 Hz
    x = np.sin(np.arange(1000) / 30)
    with pytest.raises(ValueError, match="torque_sq"):
        torque_distortion(x, 1000.0, 50.0, torque_sq=np.ones(999))
    with pytest.raises(ValueError, match="torque_sq"):
        torque_distortion(x, 1000.0, 50.0, torque_sq=x**2 - 1e-3)


def test_default_cutoff_separates_loop_bandwidth_from_commutation_ripple():
    p = 7
    commutation = lambda omega: 6 * p * omega / (2 * np.pi)  # Hz at omega rad/s
    assert commutation(50.0) == pytest.approx(334.2, abs=0.1)
    assert 20.0 < F_CUT_DEFAULT < commutation(50.0)


# --- iae --------------------------------------------------------------------------------
def test_iae_abs_sine_over_a_period():
    w = 2 * np.pi * 3.0
    t = np.linspace(0, 2 * np.pi / w, 10_001)
    # |sin| over a period integrates to 4 / w; trapezoid error (h w)^2 / 12 = 3e-8
    assert iae(t, np.sin(w * t), np.zeros_like(t)) == pytest.approx(4 / w, rel=1e-6)
    u = np.linspace(0, 1, 20_001)
    tn = (u + 0.08 * np.sin(2 * np.pi * u)) * 2 * np.pi / w  # non-uniform, same endpoints
    assert iae(tn, np.zeros_like(tn), np.sin(w * tn)) == pytest.approx(4 / w, rel=1e-5)


def test_iae_locates_zero_crossings_inside_an_interval():
    assert iae([0.0, 1.0], [0.0, 0.0], [1.0, -1.0]) == pytest.approx(0.5, rel=1e-15)
    t = np.array([0.0, 0.5, 1.0])
    # integral of |t - 0.3| over [0, 1] = 0.045 + 0.245 (plain trapezoid: 0.35)
    assert iae(t, t, np.full(3, 0.3)) == pytest.approx(0.29, rel=1e-14)


def test_iae_rows_equal_single_calls_with_shared_reference():
    t = np.sort(np.random.default_rng(2).uniform(0, 0.6, 500))
    ref = np.sign(np.sin(2 * np.pi * 5 * t))
    meas = np.vstack([np.tanh(3 * k * np.sin(2 * np.pi * 5 * t)) for k in (1, 2, 5)])
    out = iae(t, ref, meas)
    assert out.shape == (3,)
    for i in range(3):
        assert out[i] == iae(t, ref, meas[i])
    assert np.all(np.diff(out) < 0)  # a tighter tracking has a smaller IAE
    np.testing.assert_array_equal(iae(t, np.tile(ref, (3, 1)), meas), out)


def test_iae_nan_measured_gives_nan_row_only():
    t = np.linspace(0, 1, 101)
    meas = np.vstack([t, t, t])
    meas[1, 50] = np.nan
    meas[2, 60] = np.inf
    out = iae(t, np.zeros_like(t), meas)
    assert out[0] == pytest.approx(0.5, rel=1e-12)
    assert not np.isfinite(out[1]) and not np.isfinite(out[2])


@pytest.mark.parametrize(
    "t, ref, meas, name",
    [
        ([0.0, 1.0, 1.0], [0, 0, 0], [1, 1, 1], "t must be strictly increasing"),
        ([0.0, 2.0, 1.0], [0, 0, 0], [1, 1, 1], "t must be strictly increasing"),
        ([0.0, np.nan, 1.0], [0, 0, 0], [1, 1, 1], "t contains NaN"),
        ([0.0], [0], [1], "t has shape"),
        ([0.0, 1.0, 2.0], [0, 0], [1, 1, 1], "reference"),
        ([0.0, 1.0, 2.0], [0, 0, 0], [1, 1], "measured"),
        ([0.0, 1.0, 2.0], [0, np.nan, 0], [1, 1, 1], "reference contains NaN"),
        ([0.0, 1.0], [[0, 0]] * 2, [[1, 1]] * 3, "rows"),
    ],
)
def test_iae_refuses_bad_inputs(t, ref, meas, name):
    with pytest.raises(ValueError, match=name):
        iae(t, ref, meas)


# --- penalties ----------------------------------------------------------------------------
def test_safe_objectives_penalises_and_flags_failures():
    f1 = np.array([0.3, np.nan, 0.2, 0.4, np.inf, -1.0, 2e6, 0.1])
    f2 = np.array([0.1, 0.2, np.inf, 0.3, 0.1, 0.1, 0.1, PENALTY_THD])
    ok = np.array([True, True, True, False, True, True, True, True])
    F1, F2, failed = safe_objectives(f1, f2, ok)
    np.testing.assert_array_equal(failed, [False, True, True, True, True, True, True, True])
    assert np.all(np.isfinite(F1)) and np.all(np.isfinite(F2))
    np.testing.assert_array_equal(F1[failed], PENALTY_IAE)
    np.testing.assert_array_equal(F2[failed], PENALTY_THD)
    assert F1[0] == 0.3 and F2[0] == 0.1
    # every sane candidate dominates every failed one (both objectives strictly better)
    for i in np.flatnonzero(~failed):
        for j in np.flatnonzero(failed):
            assert F1[i] < F1[j] and F2[i] < F2[j]


def test_safe_objectives_never_raises_on_all_nan_and_defaults_ok():
    F1, F2, failed = safe_objectives([np.nan, np.nan], [np.nan, 0.1])
    assert failed.all() and np.isfinite(F1).all() and np.isfinite(F2).all()
    F1, F2, failed = safe_objectives([0.1, 0.2], [0.3, 0.4])
    assert not failed.any()
    np.testing.assert_array_equal(F1, [0.1, 0.2])


def test_pipeline_no_motion_candidate_is_flagged():
    fs = 1000.0
    t = np.arange(1000) / fs
    tau = np.vstack([np.sin(2 * np.pi * 3 * t), np.zeros_like(t)])
    f2 = torque_distortion(tau, fs)
    _, F2, failed = safe_objectives([0.1, 0.1], f2)
    np.testing.assert_array_equal(failed, [False, True])
    assert F2[1] == PENALTY_THD


# --- ripple_ratio ---------------------------------------------------------------------------
@pytest.mark.parametrize("m", [0.05, -0.05])
def test_ripple_ratio_of_dc_plus_sine(m):
    a = 0.004  # torque = m + a sin: mean m, mean square m^2 + a^2/2
    assert ripple_ratio(m, m**2 + a**2 / 2) == pytest.approx(a / math.sqrt(2) / abs(m), rel=1e-9)
    # the same from bin means of a sampled waveform over whole periods
    ph = phase(1000, 1)
    tau = m + a * np.sin(2 * np.pi * ph)
    assert ripple_ratio(tau.mean(), (tau**2).mean()) == pytest.approx(
        a / math.sqrt(2) / abs(m), rel=1e-9
    )


def test_ripple_ratio_guards():
    assert ripple_ratio(0.0, 1e-4) == PENALTY_THD
    assert ripple_ratio(0.0, 0.0) == PENALTY_THD
    assert ripple_ratio(0.1, 0.01 * (1 - 1e-14)) == 0.0  # rounding below m^2 is absorbed
    np.testing.assert_allclose(ripple_ratio([1.0, 2.0], [1.0, 4.25]), [0.0, 0.25])
    with pytest.raises(ValueError, match="torque_sq_mean"):
        ripple_ratio(0.1, 0.005)
    with pytest.raises(ValueError, match="torque_mean"):
        ripple_ratio(np.nan, 0.01)


def test_band_energies_reproduce_torque_distortion():
    """The lecture's band split is the objective's split with more bands."""
    from bldc_course.objectives import torque_band_energies, torque_distortion

    fs = 10_000.0
    t = np.arange(6000) / fs
    x = 0.02 * np.sin(2 * np.pi * 5 * t) + 0.004 * np.sign(np.sin(2 * np.pi * 700 * t))
    sq = x**2 + 1e-6  # some energy inside the bins
    b = torque_band_energies(x, sq, fs, [0.0, 50.0, 500.0, fs / 2])
    f2 = torque_distortion(x, fs, 50.0, torque_sq=sq)
    assert np.sqrt(b[1:].sum() / b[0]) == pytest.approx(f2, rel=1e-9)


# --- readings of f2 (issue 19) ----------------------------------------------------------
from bldc_course import objectives as _obj  # noqa: E402
from bldc_course import readings as _rd  # noqa: E402


def _bin_mean_cos(phi0, phi1):
    """Exact mean of cos(phi) over a bin whose angle runs linearly from phi0 to phi1."""
    return (np.sin(phi1) - np.sin(phi0)) / (phi1 - phi0)


def test_hold_ripple_of_a_sine_in_each_hold_under_different_loads():
    # reference: three holds of 0.1 s at 10 kHz, the load (mean torque) different in each;
    # a 200 Hz ripple of 1.5 mN m; in the first 40 % of every hold a huge transient that
    # the reading must not see
    fs, n_hold = 1e4, 1000
    r = np.repeat([0.0, 1.0, -2.0], n_hold)
    r = np.append(r, r[-1])  # samples at the bin edges: one more than bins
    t = np.arange(r.size - 1) / fs
    x = 0.0015 * np.sin(2 * np.pi * 200 * t) + np.repeat([0.005, -0.003, 0.01], n_hold)
    first_half = (np.arange(x.size) % n_hold) < 0.4 * n_hold
    x[first_half] += 0.5 * np.cos(2 * np.pi * 30 * t[first_half])
    # the bins where the reference jumps (bin 999 -> sample 1000) are not holds
    mask = _rd.hold_mask(r)
    assert not mask[n_hold - 1] and mask[n_hold - 2]
    got = _rd.hold_ripple(x, r)
    assert got == pytest.approx(0.0015 / math.sqrt(2), rel=1e-12)  # whole periods per hold


def test_hold_ripple_adds_the_ripple_inside_the_bins():
    # a constant torque per bin, but inside each bin a ripple of RMS 2 mN m (torque_sq)
    r = np.zeros(501)
    x = np.full(500, 0.004)
    sq = x * x + 0.002**2
    assert _rd.hold_ripple(x, r, sq) == pytest.approx(0.002, rel=1e-12)
    assert _rd.hold_ripple(x, r) < 1e-15  # as sampled: no ripple (to rounding)


def test_hold_ripple_refuses_a_reference_without_hold_and_bad_shapes():
    with pytest.raises(ValueError, match="no hold"):
        _rd.hold_ripple(np.ones(10), np.arange(11.0))
    with pytest.raises(ValueError, match="bin edge"):
        _rd.hold_ripple(np.ones(10), np.zeros(10))


@pytest.mark.parametrize("order, amplitude", [(6, 0.003), (1, 0.002)])
def test_harmonic_ripple_of_a_pure_sinusoid_of_the_angle(order, amplitude):
    # constant speed chosen so that every harmonic period spans whole bins: 6 p w / (2 pi)
    # = 500 Hz at 10 kHz (20 bins), the electrical frequency 83.3 Hz (120 bins);
    # the bin means are exact, so the bin average's sinc must be undone
    p, fs = 7, 1e4
    w = 500 * 2 * np.pi / (6 * p)
    n = 2400
    th = 0.2 + w * np.arange(n + 1) / fs
    e = p * th
    x = 0.01 + 0.003 * _bin_mean_cos(6 * e[:-1] + 0.3, 6 * e[1:] + 0.3)
    x = x + 0.002 * _bin_mean_cos(e[:-1] + 1.0, e[1:] + 1.0)
    got = _rd.harmonic_ripple(x, th, 1 / fs, p, order)
    assert got == pytest.approx(amplitude / math.sqrt(2), rel=1e-9)
    # the same motion backwards: the same ripple
    assert _rd.harmonic_ripple(x, -th, 1 / fs, p, order) == pytest.approx(got, rel=1e-9)


def test_harmonic_ripple_reads_only_the_cruise():
    # at rest for 1000 bins with a large torque swing, then cruising with a known ripple
    p, fs = 7, 1e4
    w = 500 * 2 * np.pi / (6 * p)
    th = np.concatenate([np.zeros(1000), w * np.arange(1, 2401) / fs])
    x = np.concatenate([0.05 * np.sin(np.arange(999) / 7.0), np.zeros(2400)])
    e6 = 6 * p * th[999:]
    x[999:] = 0.001 * _bin_mean_cos(e6[:-1], e6[1:])
    got = _rd.harmonic_ripple(x, th, 1 / fs, p, 6, w_min=0.5 * w)
    assert got == pytest.approx(0.001 / math.sqrt(2), rel=1e-9)
    # a threshold above the speed: no cruise, so no value (NaN, which the tuning penalises)
    assert math.isnan(_rd.harmonic_ripple(x, th, 1 / fs, p, 6, w_min=2 * w))


def test_band_reading_of_a_step_train_is_the_band_energy_ratio():
    # a square torque (a train of steps) at 20 Hz, sampled at bin centres: the band split
    # at 50 Hz keeps the fundamental below and the odd harmonics above, so f2 is the
    # square wave's THD; the reading's default is that cutoff
    reading, f_cut = _rd.parse_reading("band")
    assert (reading.name, f_cut) == ("band", F_CUT_DEFAULT)
    fs, P = 20480.0, 1024
    x = np.where(phase(P, 20) < 0.5, 1.0, -1.0)
    E = _obj.torque_band_energies(x, x * x, fs, [0.0, f_cut, fs / 2])
    assert math.sqrt(E[1] / E[0]) == pytest.approx(SQUARE, rel=2e-3)
    assert torque_distortion(x, fs, f_cut) == pytest.approx(SQUARE, rel=2e-3)


@pytest.mark.parametrize(
    "spec, match",
    [("thd", "unknown reading 'thd'"), ("band:fast", "not a number"), ("band:0", "f_cut > 0"),
     ("harmonic:2.5", "whole number"), ("hold:nan", "finite"), (6, "must be a string")],
)  # fmt: skip
def test_parse_reading_refuses_in_one_line(spec, match):
    with pytest.raises(ValueError, match=match) as err:
        _rd.parse_reading(spec)
    assert "\n" not in str(err.value)


def test_readings_table_names_parameter_and_unit():
    assert set(_rd.READINGS) == {"band", "hold", "harmonic"}
    assert _rd.READINGS[_rd.READING_DEFAULT].name == "band"
    r, v = _rd.parse_reading("hold:0.002")
    assert (r.unit, v, r.label(v)) == ("N m", 0.002, "hold:0.002")


def test_closed_loop_default_reading_is_todays_f2_to_the_bit():
    from bldc_course.simulate import ClosedLoop

    G = np.array([[300.0, 1000.0, 0.0], [150.0, 10.0, 0.01]])
    base = ClosedLoop("six-step", seed=3).run(G)
    # today's f2: the checked public function on the run's own torque bins
    tm, t2 = base.series["torque_mean"][:, 1:], base.series["torque_sq_mean"][:, 1:]
    today = torque_distortion(tm, 1e4, F_CUT_DEFAULT, t2)
    assert base.objectives["thd"].tobytes() == today.tobytes()
    for kw in ({"objective": "band"}, {"objective": "band:50"}, {"f_cut": 50.0}):
        again = ClosedLoop("six-step", seed=3, **kw).run(G)
        assert again.objectives["thd"].tobytes() == today.tobytes(), kw
    assert base.settings["objective"] == "band:50" and base.settings["objective_unit"] == "-"
    # a wider band moves f2 (the reading's parameter is used)
    wide = ClosedLoop("six-step", seed=3, objective="band:200").run(G)
    assert np.all(wide.objectives["thd"] < today)


def test_closed_loop_hold_and_harmonic_readings_are_their_functions():
    from bldc_course.simulate import ClosedLoop

    g = [300.0, 1000.0, 0.0]
    hold = ClosedLoop("foc", seed=1, objective="hold:0.004").run(g)
    s = hold.series
    want = _rd.hold_ripple(s["torque_mean"][1:], s["theta_ref"], s["torque_sq_mean"][1:])
    assert hold.objectives["thd"] == pytest.approx(want, rel=1e-12)
    # the reading ran under its load: the mean torque holds it
    assert s["torque_mean"][-1000:].mean() == pytest.approx(0.004, rel=0.05)
    harm = ClosedLoop("six-step", seed=1, objective="harmonic").run(g)
    s = harm.series
    want = _rd.harmonic_ripple(s["torque_mean"][1:], s["theta_m"], 1e-4, 7, 6, w_min=90.0)
    assert harm.objectives["thd"] == pytest.approx(want, rel=1e-12)
    assert harm.settings["objective"] == "harmonic:6" and harm.settings["objective_unit"] == "N m"


@pytest.mark.parametrize(
    "kw, match",
    [({"objective": "ripple"}, "unknown reading 'ripple'; allowed are band"),
     ({"objective": "hold", "f_cut": 100.0}, "f_cut is the band reading's parameter"),
     ({"reference": "ramps"}, "reference = 'ramps': allowed are steps, smooth")],
)  # fmt: skip
def test_closed_loop_refuses_bad_reading_or_reference(kw, match):
    from bldc_course.params import ParameterError
    from bldc_course.simulate import ClosedLoop

    with pytest.raises(ParameterError, match=match):
        ClosedLoop("six-step", **kw)
