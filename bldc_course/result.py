"""What a simulation returns: the time series, the energies and statistics of each
candidate, and the figures a person reads (:meth:`Result.summary`, :meth:`Result.reason`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import guards
from . import kernel as K
from . import objectives as obj

__all__ = ["Series", "Result", "make_result", "ENERGY_TOL", "RIPPLE_MEAN_SHARE"]

#: Largest energy-balance residual of a run, as a share of its largest energy term (-),
#: beyond which the run is flagged ``failed`` (the numerics did not hold). Valid runs
#: close the balance to 0.2 % of it or better: over the 6700 runs of the tests and the
#: lectures (tuning included) at most 0.2 % (a 20 us electrical time constant), most of
#: them 0.01-0.05 %; the tests ask for 0.1 % of the DC energy.
ENERGY_TOL = 1e-2

#: :meth:`Result.summary` gives the relative torque ripple only where the mean torque is
#: at least this share of the torque's RMS (-).
RIPPLE_MEAN_SHARE = 0.1


class Series(dict):
    """Time series by name; the d/q currents and the Hall sector are derived on demand.

    ``id``, ``iq`` (A): amplitude-invariant Clarke and Park of the sampled phase currents
    on the d axis ``theta_e + pi``; ``sector`` (0..5): the Hall sector of ``theta_e``.
    """

    DERIVED = ("id", "iq", "sector")

    def __init__(self, data, pole_pairs):
        super().__init__(data)
        self.pole_pairs = pole_pairs

    def __missing__(self, key):
        if key not in self.DERIVED:
            raise KeyError(key)
        th_e = self["theta_m"] * self.pole_pairs
        if key == "sector":
            self[key] = np.floor((th_e - np.pi / 6) / (np.pi / 3)) % 6
            return self[key]
        alpha = (2 * self["ia"] - self["ib"] - self["ic"]) / 3
        beta = (self["ib"] - self["ic"]) / np.sqrt(3)
        c, s_ = np.cos(th_e + np.pi), np.sin(th_e + np.pi)
        self["id"] = c * alpha + s_ * beta
        self["iq"] = -s_ * alpha + c * beta
        return self[key]

    def __contains__(self, key):
        return key in self.DERIVED or super().__contains__(key)

    def row(self, k):
        """The series of candidate k (1-D arrays)."""
        return Series({n: v[k] for n, v in self.items()}, self.pole_pairs)


@dataclass
class Result:
    """Time series and figures of one simulation (a batch of candidates).

    Every time series is an array of shape ``(n_candidates, n_samples)`` (or
    ``(n_samples,)`` when a single candidate was simulated), sampled at ``t`` (s).

    Attributes
    ----------
    t : numpy.ndarray
        Sample times (s).
    ia, ib, ic : numpy.ndarray
        Phase currents (A).
    omega : numpy.ndarray
        Mechanical speed (rad/s).
    theta_m : numpy.ndarray
        Mechanical angle (rad).
    torque : numpy.ndarray
        Electromagnetic torque at the sample instant (N m).
    torque_mean, torque_sq_mean : numpy.ndarray
        Exact mean of the torque (N m) and of its square (N^2 m^2) over the bin that ends
        at each sample (closed form, independent of the sampling rate); the kernel keeps
        ``torque_sq_mean >= torque_mean**2``, which the closed form can miss by rounding.
    va, vb, vc : numpy.ndarray
        Terminal voltages from the DC-link minus rail (V); a floating terminal shows
        ``e_x + v_n``.
    theta_ref, omega_ref, command, id, iq, iq_ref : numpy.ndarray
        Position reference (rad), speed reference (rad/s), the controller's output (duty
        (-) for six-step, q voltage (V) for FOC), d and q currents (A), q-current
        reference (A). Each sample shows what the controller saw and computed at its
        last sampling instant before it (the one-sample delay); the first sample shows
        the reference the run starts on, and zero commands.
    sector : numpy.ndarray
        Hall sector 0..5 (-).
    energy : dict
        Energies over the run (J): ``dc`` drawn from the DC link, ``copper`` loss,
        ``friction`` loss, ``load`` work, change of ``kinetic`` and ``magnetic`` energy,
        and ``residual`` = dc minus the other five.
    stats : dict
        Over the statistics window ``window`` (the last half by default; up to the abort
        for a run that diverged): ``speed_mean`` (rad/s), ``current_peak`` (A, the
        largest phase current at the ends of the kernel's intervals), ``torque_mean``
        (N m), ``torque_rms`` (N m), ``torque_ac_rms`` (N m, RMS of torque minus its
        mean: the ripple), ``torque_ripple`` (-, ``torque_ac_rms`` over |mean|, inf for
        a zero mean; see :meth:`summary` for when it means something), ``n_intervals``
        (-); and over the whole run: ``diverged`` (bool, the kernel's guard stopped the
        run), ``t_diverged`` (s, when; 0 if it did not), ``energy_error`` (-, |residual|
        over the largest energy term; inf if not finite) and ``failed`` (bool: diverged,
        or the numerics did not hold: an energy error above :data:`ENERGY_TOL`, or a mean
        square of the torque below zero).
    window : tuple of float
        Start and end of the statistics window (s).
    objectives : dict
        Closed loop only (:func:`simulate`): ``iae`` (rad s), ``thd`` (-),
        ``final_error`` (rad), ``failed`` (bool), ``hold_error`` (rad), ``settled``
        (bool); see :func:`simulate`.
    """

    t: np.ndarray
    series: dict
    energy: dict
    stats: dict
    window: tuple
    settings: dict = field(default_factory=dict)
    single: bool = False
    objectives: dict = field(default_factory=dict)
    limits: dict = field(default_factory=dict)

    def __getattr__(self, name):
        series = self.__dict__.get("series", {})
        if name in series:
            return series[name]
        raise AttributeError(name)

    def __dir__(self):
        return list(super().__dir__()) + list(self.series) + list(Series.DERIVED)

    def summary(self, k: int = 0) -> dict:
        """The scalar figures of candidate k as a plain dict (SI units).

        Keys: ``speed_mean`` (rad/s), ``current_peak`` (A), ``torque_mean`` (N m),
        ``torque_ripple`` (-), ``torque_ac_rms`` (N m), over the statistics window
        ``window_start`` .. ``window_end`` (s; the last half of the run by default, so a
        start-up transient is not in them: ``run_open_loop(..., stats_from=0)`` takes the
        whole run; a diverged run's window ends where it was stopped, and its figures
        are None if that was before the window); ``failed`` (bool) and ``reason`` (str, or
        None); ``energy`` (J, over the whole run, as :attr:`energy`). A closed-loop run adds
        ``settled`` (bool) and ``hold_error`` (rad) of its :attr:`objectives`.

        ``torque_ripple`` is the relative ripple ``torque_ac_rms / |torque_mean|``. It is
        None where the mean is less than :data:`RIPPLE_MEAN_SHARE` (a tenth) of the
        torque's RMS: a torque that averages to nearly nothing (a hold, a move and its
        braking, friction alone) has a ratio that measures how small the mean is, not
        the ripple (the default closed loop's mean of 2e-6 N m gives thousands); read
        ``torque_ac_rms`` there.

        ``failed`` is True when the kernel's guard stopped a diverging run, when the
        energy balance does not close to :data:`ENERGY_TOL` (the numerics did not hold)
        or, closed loop, when the candidate was penalised (``objectives["failed"]``).
        ``reason`` says which, in one line, or that a closed loop did not settle (its
        position error over the final hold beyond
        :data:`bldc_course.objectives.SETTLE_TOL`); None for a run that is neither.

        Parameters
        ----------
        k : int
            Candidate (row of the batch); 0 for a single candidate.
        """

        def pick(x):
            a = np.asarray(x)
            return a.item() if a.ndim == 0 else a[k].item()

        start, end = float(self.window[0]), float(self.window[1])
        if pick(self.stats["diverged"]):
            end = min(end, pick(self.stats["t_diverged"]))
        keys = ("speed_mean", "current_peak", "torque_mean")
        if end > start:
            out = {key: pick(self.stats[key]) for key in keys}
            tm = out["torque_mean"]
            rms = pick(self.stats["torque_rms"])
            meaningful = abs(tm) >= RIPPLE_MEAN_SHARE * rms and abs(tm) > 0.0
            out["torque_ripple"] = pick(self.stats["torque_ripple"]) if meaningful else None
            out["torque_ac_rms"] = pick(self.stats["torque_ac_rms"])
        else:  # stopped before the window: no statistics
            out = dict.fromkeys(keys + ("torque_ripple", "torque_ac_rms"))
        out["window_start"] = start
        out["window_end"] = max(end, start)
        o = self.objectives
        failed = bool(pick(self.stats["failed"]))
        if o:
            failed = failed or bool(pick(o["failed"]))
            out["settled"] = bool(pick(o["settled"]))
            out["hold_error"] = pick(o["hold_error"])
        out["failed"] = failed
        out["reason"] = self.reason(k)
        out["energy"] = {key: pick(v) for key, v in self.energy.items()}
        return out

    def reason(self, k: int = 0):
        """Why candidate k's figures are not a meaningful result, in one line, or None.

        See :meth:`summary` (``failed``, ``reason``).

        Parameters
        ----------
        k : int
            Candidate (row of the batch); 0 for a single candidate.
        """

        def pick(x):
            a = np.asarray(x)
            return a.item() if a.ndim == 0 else a[k].item()

        st, lim = self.stats, self.limits
        if pick(st["diverged"]):
            return (
                f"diverged: at t = {pick(st['t_diverged']):.4g} s the phase currents or the "
                "speed left the kernel's bounds (sum of |i| up to "
                f"{lim.get('current', math.nan):.4g} A, 600 x the locked-rotor current; |speed| "
                f"up to {lim.get('speed', math.nan):.4g} rad/s, 100 x the no-load speed) or "
                "stopped being finite, and the run was stopped there"
            )
        err = pick(st["energy_error"])
        if pick(st["failed"]):
            return (
                "the numerics do not hold: the energy balance is off by "
                f"{100 * err:.3g} % of its largest term (allowed {100 * ENERGY_TOL:g} %; "
                "valid runs close it to 0.2 % or better); the kernel's frozen back-EMF holds "
                f"for speeds up to about {guards.OMEGA0_MAX:g} x the no-load speed "
                f"({lim.get('speed_no_load', math.nan) * guards.OMEGA0_MAX:.6g} rad/s) and loads "
                "the motor can hold"
            )
        o = self.objectives
        if not o:
            return None
        if pick(o["failed"]):
            return (
                "penalised: an objective is undefined or at its penalty (no torque to "
                "measure f2 against, or a non-finite result); the tuning ranks it last"
            )
        if not pick(o["settled"]):
            return (
                f"not settled: the position error reaches {pick(o['hold_error']):.3g} rad "
                "in the second half of the final hold, beyond SETTLE_TOL = "
                f"{obj.SETTLE_TOL:g} rad (a limit cycle, an unstable loop or one too "
                "slow for the hold)"
            )
        return None


def make_result(P, out, en, st, n_out, single, settings) -> Result:
    """Package the kernel's arrays as a :class:`Result`: the parameter vector ``P``, the
    output ``out`` (candidates x channels x ``n_out`` samples), energies ``en`` and
    statistics ``st`` per candidate; 1-D series when ``single``; ``settings`` kept as
    they are."""
    t = np.arange(n_out, dtype=float) * float(P[K.P_DTOUT])
    # the channel views by iterating over the channel axis (made in C, not one index each);
    # 1-D views of the one candidate when single
    chans = out[0] if single else out.transpose(1, 0, 2)
    series = Series(
        {name: v for name, v in zip(K.CHANNELS, chans, strict=True)
         if name not in Series.DERIVED},
        pole_pairs=int(P[K.P_P]),
    )  # fmt: skip
    # the figures per candidate from Python floats: the same IEEE arithmetic as numpy's,
    # without a dozen numpy calls on arrays of a few elements (they cost a tenth of an
    # averaged simulation's wall time)
    rows = [_figures(e, s) for e, s in zip(en.tolist(), st.tolist(), strict=True)]
    if single:
        energy, stats = rows[0]
    else:  # one array per figure (the names and types of an all-zero row if the batch is empty)
        e0, s0 = rows[0] if rows else _figures([0.0] * K.N_E, [0.0] * K.N_S)
        energy = {k: np.array([r[0][k] for r in rows], dtype=type(v)) for k, v in e0.items()}
        stats = {k: np.array([r[1][k] for r in rows], dtype=type(v)) for k, v in s0.items()}
    return Result(
        t=t,
        series=series,
        energy=energy,
        stats=stats,
        # the kernel gathers the statistics from t_stat to the end of the run
        window=(float(P[K.P_TSTAT]), float(settings.get("duration", t[-1] if n_out else 0.0))),
        settings=settings,
        single=single,
        limits={
            "current": float(P[K.P_DIVERGE_I]),
            "speed": float(P[K.P_DIVERGE_W]),
            "speed_no_load": float(P[K.P_VDC] / (2.0 * P[K.P_KE])),
        },
    )


def _figures(e, s):
    """Energies (J) and statistics of one candidate from its rows of the kernel's ``en``
    and ``st`` (lists of floats): ``(energy, stats)`` as :class:`Result` documents them."""
    dc, cu, fr, ld = e[K.E_DC], e[K.E_CU], e[K.E_FR], e[K.E_LOAD]
    kin, mag = e[K.E_KIN1] - e[K.E_KIN0], e[K.E_MAG1] - e[K.E_MAG0]
    res = dc - (((((0.0 + cu) + fr) + ld) + kin) + mag)  # as sum() adds them, to the bit
    energy = {"dc": dc, "copper": cu, "friction": fr, "load": ld, "kinetic": kin,
              "magnetic": mag, "residual": res}  # fmt: skip
    tw = max(s[K.S_TWIN], 1e-300)
    tm = s[K.S_TEINT] / tw
    tms = s[K.S_TE2INT] / tw
    var = max(tms - tm * tm, 0.0)
    # the energy balance against its largest term: how far the numerics held (a NaN
    # residual or term makes it inf)
    scale = max(abs(dc), abs(cu), abs(fr), abs(ld), abs(kin), abs(mag))
    err = abs(res) / scale if scale > 0.0 else abs(res)  # (nothing moved: every term is 0)
    if not err <= 1e300:
        err = math.inf
    diverged = s[K.S_FAIL] > 0
    stats = {
        "speed_mean": s[K.S_WINT] / tw,
        "current_peak": s[K.S_IPEAK],
        "torque_mean": tm,
        "torque_rms": math.sqrt(tms) if tms >= 0.0 else math.nan,
        "torque_ac_rms": math.sqrt(var),
        "torque_ripple": math.sqrt(var) / abs(tm) if abs(tm) > 0.0 else math.inf,
        "failed": diverged or not (err <= ENERGY_TOL and tms >= 0.0),
        "diverged": diverged,
        "t_diverged": s[K.S_TFAIL],
        "energy_error": err,
        "n_intervals": s[K.S_NINT],
    }
    return energy, stats
