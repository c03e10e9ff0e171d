"""Motor and drive parameters of the GBM2804H-100T gimbal motor, SI units throughout.

Physical parameters (``MotorPars``, ``DrivePars``) are kept apart from the settings of a
simulation (``SimCfg``), as motulator keeps ``...Pars`` apart from ``...Cfg``.  The
defaults are the paper's Table I with these fixes:

* "7 poles" is read as 7 pole PAIRS (the motor is a 12N14P outrunner: 14 magnets);
  ``P/2 = 3.5`` is not physical.
* The paper's ``L`` is used as ``Ls = L - M`` (M is not given).
* ``kt = 0.07 N m/A`` of Table I is inconsistent with ``ke``: energy conservation fixes the
  per-phase torque constant to ``ke`` (two-phase, line-to-line: ``2 ke = 0.094 N m/A``).
  The model is energy-consistent; ``TABLE_I["kt"]`` keeps the printed value for the lecture.
* ``Vdc = 12 V`` (Table I) is the default, 18 V (the paper's text) is :func:`paper_text_drive`.

Every value is validated in ``__post_init__``: a non-physical value is refused with a
``ValueError`` naming the field, the value and what is allowed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from .checks import ParameterError, check_real

__all__ = [
    "TABLE_I",
    "MotorPars",
    "DrivePars",
    "SimCfg",
    "paper_motor",
    "paper_text_drive",
    "line_to_line_ke_motor",
    "ParameterError",
]

#: The paper's Table I exactly as printed (units as printed, converted to SI here).
TABLE_I = {
    "R": 5.6,  # ohm
    "L": 0.92e-3,  # H
    "ke": 0.047,  # V s/rad
    "B": 550e-9,  # N m s/rad  ("550 nN.m.s")
    "J": 480e-9,  # kg m^2     ("480 nN.m.s^2")
    "P": 7,  # "Number of Poles"
    "Vdc": 12.0,  # V (the text says 18 V)
    "kt": 0.07,  # N m/A
}

EMF_SHAPES = ("trapezoidal", "sinusoidal")


@dataclass(frozen=True)
class MotorPars:
    """Physical parameters of a star-connected BLDC/PMSM motor without neutral wire.

    Parameters
    ----------
    R : float
        Phase resistance (ohm).
    Ls : float
        Synchronous phase inductance Ls = L - M (H).
    ke : float
        Per-phase peak back-EMF constant per mechanical speed (V s/rad); equals the
        per-phase torque constant (N m/A): ``e_x = ke * omega * f_x(theta_e)``.
    J : float
        Rotor and load inertia (kg m^2).
    B : float
        Viscous friction coefficient (N m s/rad).
    p : int
        Number of pole PAIRS (-); ``theta_e = p * theta_m``.
    emf_shape : str
        Back-EMF shape ``f``: ``"trapezoidal"`` (flat +-1 over 120 electrical degrees,
        linear ramps between) or ``"sinusoidal"``.
    """

    R: float = TABLE_I["R"]
    Ls: float = TABLE_I["L"]
    ke: float = TABLE_I["ke"]
    J: float = TABLE_I["J"]
    B: float = TABLE_I["B"]
    p: int = TABLE_I["P"]
    emf_shape: str = "trapezoidal"

    def __post_init__(self):
        o = "MotorPars"
        check_real("R", self.R, lo=0.0, unit="phase resistance in ohm", owner=o)
        check_real("Ls", self.Ls, lo=0.0, unit="phase inductance in H", owner=o)
        check_real("ke", self.ke, lo=0.0, unit="back-EMF constant in V s/rad", owner=o)
        check_real("J", self.J, lo=0.0, unit="inertia in kg m^2", owner=o)
        check_real("B", self.B, lo=0.0, lo_open=False, unit="friction in N m s/rad", owner=o)
        if (
            isinstance(self.p, bool)
            or not isinstance(self.p, (int, float))
            or not math.isfinite(float(self.p))
            or float(self.p) != int(self.p)
            or int(self.p) < 1
        ):
            raise ParameterError(
                f"MotorPars.p = {self.p!r}: the number of pole PAIRS must be a whole number "
                ">= 1 (the paper's 'P = 7' counts pole pairs of a 14-magnet rotor)"
            )
        object.__setattr__(self, "p", int(self.p))
        if self.emf_shape not in EMF_SHAPES:
            raise ParameterError(
                f"MotorPars.emf_shape = {self.emf_shape!r}: allowed are {', '.join(EMF_SHAPES)}"
            )

    # --- derived quantities (all SI) ---------------------------------------------------
    @property
    def kt(self) -> float:
        """Per-phase torque constant (N m/A); equal to ``ke`` by energy conservation."""
        return self.ke

    @property
    def tau_e(self) -> float:
        """Electrical time constant Ls/R (s)."""
        return self.Ls / self.R

    def tau_em(self) -> float:
        """Electromechanical time constant of six-step, J (2R) / (2 ke)^2 (s)."""
        return self.J * 2 * self.R / (2 * self.ke) ** 2

    def replace(self, **changes) -> MotorPars:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def scaled(self, **factors) -> MotorPars:
        """A copy with fields multiplied by factors, e.g. ``scaled(R=1.2, J=0.8)``."""
        return replace(self, **{k: getattr(self, k) * v for k, v in factors.items()})

    def as_dict(self) -> dict:
        """Fields as a plain dict (SI): numbers and strings, a new dict on every call."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class DrivePars:
    """The voltage-source inverter.

    Parameters
    ----------
    Vdc : float
        DC-link voltage (V).
    f_pwm : float
        PWM (and default control) frequency (Hz). The kernel locates events to
        ``SimCfg.t_res`` (1 ns); a PWM period must hold at least 1000 of them so that
        duty is resolved to 0.1 %: 1 Hz <= f_pwm <= 1 MHz.
    """

    Vdc: float = TABLE_I["Vdc"]
    f_pwm: float = 20e3

    def __post_init__(self):
        check_real("Vdc", self.Vdc, lo=0.0, unit="DC-link voltage in V", owner="DrivePars")
        check_real(
            "f_pwm",
            self.f_pwm,
            lo=1.0,
            lo_open=False,
            hi=1e6,
            unit="Hz; above 1 MHz the PWM period (< 1 us) cannot be resolved to 0.1 % duty "
            "by the 1 ns event resolution",
            owner="DrivePars",
        )

    @property
    def T_pwm(self) -> float:
        """PWM period (s)."""
        return 1.0 / self.f_pwm

    def replace(self, **changes) -> DrivePars:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)


#: Default interval cap ``SimCfg.dt_max`` (s) per (scheme, fidelity).  Chosen by a
#: convergence study against a 4x and an 8x finer cap (0.3 s open loop at duties
#: 0.15-1.0 and vq = 2-12 V, and the closed loop on the default trajectory):
#:
#: * six-step, switching, 50 us (each PWM on- and off-time in one interval), with the
#:   corrected freeze speed of :data:`DT_CORRECT_DEFAULT` on intervals over 25 us.
#:   Without the correction a long interval is wrong: the off-time of duty 0.3 (35 us)
#:   freezes the back-EMF at a speed predicted from the acceleration at its start while
#:   the torque falls through it, and at 0.01 N m the mean speed comes out 0.3 % low and
#:   the torque ripple 1.6 % high (so the cap was 25 us until the correction came).  With
#:   it, over duties 0.15-1.0 and loads 0-0.05 N m (32 runs against 3.125 us) the mean
#:   speed is within 0.14 % RMS (worst 0.6 %, at 0.25 rad/s of net speed) where the
#:   uncorrected 25 us cap gave 0.35 % (worst 1.9 %); torque ripple 0.48 and 0.47 % RMS
#:   (worst 1.1 % and 1.6 %), peak current 0.9 % and 1.1 % RMS (a maximum over events;
#:   worst 4-5 % both, at no load).  The default loaded case (duty 0.6, 0.02 N m) is
#:   within 0.06 % in speed and 0.4 % in ripple.  Closed-loop f1 and f2 within 0.11 %;
#: * six-step, average, 50 us (one interval per 20 kHz period): speed and peak current
#:   within 0.01 %, torque ripple within 0.3 %;
#: * FOC, both fidelities, 50 us: the back-EMF is frozen once per window of at most
#:   dt_max; speed within 0.02 %, loaded peak current and ripple within 0.2 %, closed-loop
#:   f1 and f2 within 0.13 %.  The largest difference is at no load, 12 V: 0.35 mA of
#:   the switching model's 70 mA peak current (0.5 %), and 1.4 mA of the averaged model's
#:   tiny ripple-free 21 mA (7 %).
#:
#: Always capped at the electrical time constant Ls/R.
DT_MAX_DEFAULT = {
    ("six-step", "switching"): 50e-6,
    ("six-step", "average"): 50e-6,
    ("foc", "switching"): 50e-6,
    ("foc", "average"): 50e-6,
}

#: Default ``SimCfg.dt_correct`` (s): intervals longer than this get the corrected freeze
#: speed (see :mod:`bldc_course.kernel`).  Only six-step switching needs it, where the
#: PWM chops the current and the torque changes most inside one interval; elsewhere
#: (``inf``) the start-of-interval prediction passed the convergence study as it is.
#: At 25 us, the old cap, every interval the old cap allowed is still computed as it was.
DT_CORRECT_DEFAULT = {
    ("six-step", "switching"): 25e-6,
    ("six-step", "average"): math.inf,
    ("foc", "switching"): math.inf,
    ("foc", "average"): math.inf,
}


@dataclass(frozen=True)
class SimCfg:
    """Settings of the simulation kernel (not physics).

    Parameters
    ----------
    fidelity : str
        ``"switching"`` (every PWM edge resolved exactly) or ``"average"``
        (duty-cycle-averaged leg voltages).
    dt_max : float or None
        Longest sub-interval over which the back-EMF is frozen (s); intervals between
        events (PWM edges, commutations, diode turn-off) longer than this are split.
        Must not exceed the electrical time constant Ls/R.  ``None`` (default) takes
        :data:`DT_MAX_DEFAULT` for the scheme and fidelity (50 us); see :meth:`step`.
    dt_correct : float or None
        Intervals longer than this (s) freeze the back-EMF at a speed corrected by the
        torque the interval ends with, not only the acceleration it starts with.
        ``math.inf`` turns the correction off; ``None`` (default) takes
        :data:`DT_CORRECT_DEFAULT` (25 us for six-step switching, off otherwise).
    t_res : float
        Event resolution (s): events closer than this are merged.
    """

    fidelity: str = "switching"
    dt_max: float | None = None
    dt_correct: float | None = None
    t_res: float = 1e-9

    def __post_init__(self):
        if self.fidelity not in ("switching", "average"):
            raise ParameterError(
                f"SimCfg.fidelity = {self.fidelity!r}: allowed are 'switching', 'average'"
            )
        if self.dt_max is not None:
            check_real(
                "dt_max", self.dt_max, lo=0.0, unit="s, or None for the default", owner="SimCfg"
            )
        if self.dt_correct is not None and self.dt_correct != math.inf:
            check_real(
                "dt_correct", self.dt_correct, lo=0.0,
                unit="s, math.inf for no correction, or None for the default", owner="SimCfg",
            )  # fmt: skip
        check_real("t_res", self.t_res, lo=0.0, hi=1e-6, unit="s", owner="SimCfg")

    def step(self, scheme: str, motor: MotorPars) -> float:
        """The interval cap (s) the kernel uses for ``scheme`` on ``motor``: ``dt_max`` when
        given, else :data:`DT_MAX_DEFAULT` capped at Ls/R."""
        if self.dt_max is not None:
            return float(self.dt_max)
        return min(DT_MAX_DEFAULT[(scheme, self.fidelity)], motor.tau_e)

    def correct_above(self, scheme: str) -> float:
        """Intervals longer than this (s) get the corrected freeze speed: ``dt_correct``
        when given, else :data:`DT_CORRECT_DEFAULT` for the scheme and fidelity."""
        if self.dt_correct is not None:
            return float(self.dt_correct)
        return DT_CORRECT_DEFAULT[(scheme, self.fidelity)]

    def check_against(self, motor: MotorPars, drive: DrivePars) -> None:
        """Refuse an integration step that cannot resolve the PWM or the electrics."""
        if self.dt_max is not None and self.dt_max > motor.tau_e:
            raise ParameterError(
                f"SimCfg.dt_max = {self.dt_max:g} s: must not exceed the electrical time "
                f"constant Ls/R = {motor.tau_e:g} s (the back-EMF is frozen over dt_max)"
            )
        if drive.T_pwm < 1000 * self.t_res:
            raise ParameterError(
                f"DrivePars.f_pwm = {drive.f_pwm:g} Hz: the PWM period {drive.T_pwm:g} s is "
                f"shorter than 1000 event resolutions ({1000 * self.t_res:g} s)"
            )

    def replace(self, **changes) -> SimCfg:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)


def paper_motor() -> MotorPars:
    """The paper's Table I motor with the course's fixes (7 pole pairs, Ls = L, kt = ke)."""
    return MotorPars()


def line_to_line_ke_motor() -> MotorPars:
    """The other reading of ke: 0.047 V s/rad line-to-line, so per-phase ke = 0.0235 V s/rad.

    Published data (KV about 206 rpm/V) point to this reading; the no-load speed doubles.
    """
    return MotorPars(ke=TABLE_I["ke"] / 2)


def paper_text_drive() -> DrivePars:
    """The paper's text variant of the drive: 18 V DC link, 20 kHz PWM."""
    return DrivePars(Vdc=18.0)


def field_units(cls) -> dict:
    """Map field name -> unit string, parsed from the numpydoc of a parameter dataclass."""
    units = {}
    doc = cls.__doc__ or ""
    lines = doc.splitlines()
    for f in fields(cls):
        for i, line in enumerate(lines):
            if line.strip().startswith(f.name + " :") and i + 1 < len(lines):
                desc = lines[i + 1]
                if "(" in desc and ")" in desc:
                    units[f.name] = desc[desc.rfind("(") + 1 : desc.rfind(")")]
                break
    return units
