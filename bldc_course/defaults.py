"""The package's default gains, and the file that ships the refined speed PIs.

:func:`default_gains` is what every closed-loop simulation, the tuning and the widgets use
when no gains are given: the speed PI from ``bldc_course/defaults.json`` (the stage-1
refinement of lecture 4, for the default motor and drive), else the linear design of
:mod:`bldc_course.design`; FOC's current PIs always from the linear design; the position
PID's derivative filter from the speed loop in use.  The file is written only by an
explicit command, ``python -m bldc_course design --write`` (:func:`save_speed_defaults`
refuses to change it silently); running the course never writes it.
"""

from __future__ import annotations

import copy
import functools
import json
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

from .checks import SCHEMES, check_scheme
from .params import DrivePars, MotorPars, ParameterError

__all__ = [
    "DEFAULTS_FILE",
    "DEFAULTS_RTOL",
    "DEFAULTS_SOURCE",
    "DEFAULT_POSITION_GAINS",
    "default_gains",
    "speed_pi_in_use",
    "default_position_bounds",
    "defaults_path",
    "load_speed_defaults",
    "save_speed_defaults",
    "compare_speed_defaults",
]

#: The file that ships the refined speed-PI gains.
DEFAULTS_FILE = Path(__file__).with_name("defaults.json")

#: A moderate position PID [kp (1/s), ki (1/s^2), kd (-)] that tracks the default
#: trajectory with either scheme.
DEFAULT_POSITION_GAINS = (300.0, 1000.0, 0.0)


@functools.cache
def _defaults(scheme, motor, drive):
    """The default gains of one setting, computed once (python-control designs take tenths
    of a second); cleared by :func:`save_speed_defaults` when it rewrites the file.
    Returns a tuple of items so that nothing a caller holds can change it."""
    from .design import design_current_pi, design_speed_pi
    from .position_design import default_filter_tc

    cur = design_current_pi(motor, drive)
    spd = design_speed_pi(motor, drive, scheme=scheme, current_pi=cur)
    out = {
        "position": list(DEFAULT_POSITION_GAINS),
        "speed": [spd.kp, spd.ki],
        "current": [cur.kp, cur.ki],
        "Tf": default_filter_tc(spd),
        "source": "linear design (bldc_course.design)",
    }
    if motor == MotorPars() and drive == DrivePars() and DEFAULTS_FILE.exists():
        saved = json.loads(DEFAULTS_FILE.read_text(encoding="utf-8")).get(scheme)
        if saved:
            out.update({k: saved[k] for k in ("speed", "position") if k in saved})
            out["source"] = f"{DEFAULTS_FILE.name} ({saved.get('source', 'saved')})"
            # the derivative filter follows the speed loop actually in use
            out["Tf"] = default_filter_tc(speed_pi_in_use(scheme, out["speed"], motor, drive))
    return tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in out.items())


def default_gains(scheme: str = "six-step", motor=None, drive=None) -> dict:
    """The package's default gains for a scheme.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    motor, drive : MotorPars, DrivePars, optional
        Default the paper's motor at 12 V; ``defaults.json`` holds gains for these only.

    Returns
    -------
    dict
        ``position`` [kp (1/s), ki (1/s^2), kd (-)], ``speed`` [kp, ki] (six-step:
        duty s/rad, duty/rad; FOC: A s/rad, A/rad), ``current`` [kp (V/A), ki (V/(A s))],
        ``Tf`` (s), ``source`` (str): a new dict on every call.
    """
    check_scheme(scheme)
    motor = motor or MotorPars()
    drive = drive or DrivePars()
    try:  # the warnings of a design that fails are its error's, not news of their own
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            items = _defaults(scheme, motor, drive)
    except (ValueError, ArithmeticError) as err:
        if isinstance(err, ParameterError):
            raise
        msg = " ".join(str(err).split())
        raise ParameterError(
            f"no default gains for this motor and drive (Vdc = {drive.Vdc:g} V, R = "
            f"{motor.R:g} ohm, Ls = {motor.Ls:g} H, ke = {motor.ke:g} V s/rad, J = "
            f"{motor.J:g} kg m^2): the linear design of the speed and current PI fails "
            f"({msg}); it needs a motor and drive of physical size (see bldc_course.design)"
        ) from None
    for w in caught:  # a design that succeeds passes its warnings on
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in items}


def speed_pi_in_use(scheme, gains, motor=None, drive=None):
    """The :class:`~bldc_course.design.SpeedPI` record of given speed-PI gains.

    The linear design with ``gains`` in place of its own and the margins and bandwidth
    recomputed on the same sampled loop (:class:`bldc_course.design.SpeedLoopModel`).

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    gains : sequence of float
        ``[kp, ki]`` (six-step: duty s/rad, duty/rad; FOC: A s/rad, A/rad).
    motor, drive : MotorPars, DrivePars, optional
        Default the paper's motor at 12 V.
    """
    from .design import SpeedLoopModel

    return SpeedLoopModel(scheme, motor, drive).speed_pi(float(gains[0]), float(gains[1]))


def default_position_bounds(scheme: str = "six-step", motor=None, drive=None):
    """NSGA-II search box for [kp, ki, kd] from the linear analysis of the speed loop in use.

    Parameters
    ----------
    scheme : str
        ``"six-step"`` or ``"foc"``.
    motor, drive : MotorPars, DrivePars, optional
        Default the paper's motor at 12 V.

    Returns
    -------
    bldc_course.position_design.PositionBounds
        With the reasoning in its docstring; ``.as_arrays()`` gives (xl, xu).
    """
    from .position_design import position_pid_bounds

    d = default_gains(scheme, motor, drive)
    sp = speed_pi_in_use(scheme, d["speed"], motor, drive)
    return position_pid_bounds(motor, drive, scheme=scheme, Tf=d["Tf"], speed_pi=sp)


#: Relative tolerance (-) within which refined gains are the shipped ones.  The refinement
#: is deterministic on one machine, but the last bits of the floating-point arithmetic
#: (the compiled kernel, the libraries) differ between machines, and the FOC gains move in
#: their 7th significant digit (a relative 1e-6); 1e-4 covers that a hundred times over and
#: is far below a change of the physics or of the method.
DEFAULTS_RTOL = 1e-4

#: How the shipped gains were made: stored as each entry's ``source``.
DEFAULTS_SOURCE = (
    "lecture 4: linear design (PM 60 deg) refined by refine_speed_pi (grid + Nelder-Mead) on "
    "the switching simulation, stage-1 scenario, PM >= 45 deg, GM >= 6 dB"
)


def compare_speed_defaults(gains: dict, path=None, rtol: float = DEFAULTS_RTOL) -> dict:
    """Compare speed-PI gains with those a defaults file holds.

    Parameters
    ----------
    gains : dict
        ``scheme -> [kp, ki]`` (six-step: duty s/rad, duty/rad; FOC: A s/rad, A/rad).
    path : str or Path, optional
        Default ``bldc_course/defaults.json``.
    rtol : float
        Relative tolerance under which two gains agree (-), default :data:`DEFAULTS_RTOL`.

    Returns
    -------
    dict
        ``scheme -> {"shipped": [kp, ki] or None, "new": [kp, ki], "rel_diff": array of
        the two relative differences (-, ``nan`` without shipped gains), "agree": bool}``.
    """
    shipped = load_speed_defaults(path)
    out = {}
    for scheme, g in gains.items():
        new = np.asarray(g, dtype=float)
        old = shipped.get(scheme)
        if old is None:
            rel, agree = np.full(new.shape, np.nan), False
        else:
            rel = np.abs(new - np.asarray(old)) / np.abs(np.asarray(old))
            agree = bool(np.all(rel <= rtol))
        out[scheme] = {"shipped": old, "new": [float(v) for v in new], "rel_diff": rel,
                       "agree": agree}  # fmt: skip
    return out


def defaults_path(path=None) -> Path:
    """The defaults file: ``path`` (str or Path), or :data:`DEFAULTS_FILE` when None."""
    return Path(DEFAULTS_FILE if path is None else path)


def load_speed_defaults(path=None) -> dict:
    """Speed-PI gains stored in a defaults file.

    Parameters
    ----------
    path : str or Path, optional
        Default ``bldc_course/defaults.json`` (:data:`DEFAULTS_FILE`).

    Returns
    -------
    dict
        ``scheme -> [kp, ki]`` for every scheme with a ``speed`` entry; empty if the file
        does not exist.
    """
    p = defaults_path(path)
    if not p.exists():
        return {}
    data = json.loads(p.read_text(encoding="utf-8"))
    return {s: [float(v) for v in e["speed"]] for s, e in data.items()
            if isinstance(e, dict) and "speed" in e}  # fmt: skip


def save_speed_defaults(
    gains: dict,
    path=None,
    *,
    source: str = "lecture 4: speed PI refined on the switching simulation",
    overwrite: bool = False,
    rtol: float = 1e-12,
) -> dict:
    """Store speed-PI gains as the package defaults (``defaults.json``).

    Semantics: the file is only written when this is called.  Entries of other schemes
    and other keys of an entry (e.g. ``position``) are kept.  If the file already holds
    speed gains for a scheme given here and they equal the new ones (within ``rtol``),
    nothing is written.  If the file exists and would change, it is written only with
    ``overwrite=True``; otherwise ``FileExistsError`` names what differs.  A new file
    is always written.  Writing the package's own file clears what
    :func:`default_gains` keeps, so the next call reads it.

    Parameters
    ----------
    gains : dict
        ``scheme -> [kp, ki]`` (six-step: duty s/rad, duty/rad; FOC: A s/rad, A/rad),
        both > 0.
    path : str or Path, optional
        Default ``bldc_course/defaults.json``.
    source : str
        Where the gains come from, stored as each entry's ``source``.
    overwrite : bool
        Allow replacing different values in an existing file.
    rtol : float
        Relative tolerance under which stored gains count as equal (-).

    Returns
    -------
    dict
        ``path`` (str), ``written`` (bool), ``changed``: ``scheme -> {"old": [kp, ki] or
        None, "new": [kp, ki]}`` for the schemes whose values changed.

    Raises
    ------
    FileExistsError
        The file holds different values and ``overwrite`` is False.
    ValueError
        Unknown scheme or gains that are not two positive finite numbers.
    """
    new_gains = {}
    for scheme, g in gains.items():
        if scheme not in SCHEMES:
            raise ValueError(f"gains: scheme {scheme!r} unknown; allowed are six-step, foc")
        a = np.asarray(g, dtype=float)
        if a.shape != (2,) or not np.all(np.isfinite(a)) or np.any(a <= 0):
            raise ValueError(f"gains[{scheme!r}] = {g!r}: give [kp, ki], both > 0 and finite")
        new_gains[scheme] = [float(a[0]), float(a[1])]
    p = defaults_path(path)
    exists = p.exists()
    old = json.loads(p.read_text(encoding="utf-8")) if exists else {}
    changed = {}
    for scheme, g in new_gains.items():
        prev = old.get(scheme, {}).get("speed") if isinstance(old.get(scheme), dict) else None
        if prev is None or not np.allclose(prev, g, rtol=rtol, atol=0.0):
            changed[scheme] = {"old": None if prev is None else [float(v) for v in prev],
                               "new": g}  # fmt: skip
    info = {"path": str(p), "written": False, "changed": changed}
    if not changed:
        return info
    if exists and not overwrite:
        what = "; ".join(f"{s}: {c['old']} -> {c['new']}" for s, c in changed.items())
        raise FileExistsError(
            f"{p} exists and would change ({what}); call with overwrite=True to replace it"
        )
    data = copy.deepcopy(old)
    for scheme in changed:
        entry = data.get(scheme) if isinstance(data.get(scheme), dict) else {}
        entry["speed"] = new_gains[scheme]
        entry["source"] = source
        entry["speed_units"] = (
            "[duty s/rad, duty/rad]" if scheme == "six-step" else "[A s/rad, A/rad]"
        )
        data[scheme] = entry
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=p.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=2, sort_keys=True)
            f.write("\n")
        os.replace(tmp, p)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    if p.resolve() == Path(DEFAULTS_FILE).resolve():
        _defaults.cache_clear()  # default_gains keeps the file's gains: read the new ones
    info["written"] = True
    return info
