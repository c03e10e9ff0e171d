"""Command line: ``python -m bldc_course simulate ...`` and ``python -m bldc_course tune ...``.

Every figure is printed in SI units.  A bad flag or a non-physical value gets one line on
stderr naming what was wrong and what is allowed, and exit code 2; never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from .params import DrivePars, MotorPars, ParameterError, SimCfg

__all__ = ["main"]


class _OneLineParser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line."""

    def error(self, message):
        raise ParameterError(f"{self.prog}: {message} (see --help)")


def _floats(text, n, name):
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise ParameterError(f"{name} = {text!r}: expected {n} comma-separated numbers") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise ParameterError(f"{name} = {text!r}: expected {n} finite comma-separated numbers")
    return vals


def _finite_or_none(x):
    x = float(x)
    return x if math.isfinite(x) else None


def _parser():
    p = _OneLineParser(prog="python -m bldc_course", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=_OneLineParser)
    s = sub.add_parser("simulate", help="simulate one run and print its figures")
    s.add_argument("--scheme", choices=["six-step", "foc"], default="six-step")
    s.add_argument("--duty", type=float, help="open loop six-step: signed duty, -1..1")
    s.add_argument("--vd", type=float, help="open loop FOC: d voltage (V)")
    s.add_argument("--vq", type=float, help="open loop FOC: q voltage (V)")
    s.add_argument("--position-gains", help="closed loop: KP,KI,KD (1/s, 1/s^2, -)")
    s.add_argument("--speed-gains", help="closed loop: KP,KI of the speed PI")
    s.add_argument("--seed", type=int, default=0, help="closed loop: trajectory seed")
    s.add_argument("--duration", type=float, help="simulated time (s)")
    s.add_argument("--inverter", choices=["switching", "average"], default="switching")
    s.add_argument("--load-torque", type=float, default=0.0, help="load torque (N m)")
    s.add_argument("--locked-rotor", action="store_true", help="hold the rotor still")
    s.add_argument("--vdc", type=float, default=None, help="DC-link voltage (V)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    t = sub.add_parser("tune", help="NSGA-II on the position PID, writes DIR/pareto.csv")
    t.add_argument("--scheme", choices=["six-step", "foc"], default="six-step")
    t.add_argument("--pop", type=int, default=10, help="population size")
    t.add_argument("--gen", type=int, default=30, help="generations")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--out", default=None, help="result folder (default results/<scheme>)")
    t.add_argument("--overwrite", action="store_true", help="replace an existing result")
    t.add_argument("--inverter", choices=["switching", "average"], default="switching")
    t.add_argument("--no-progress", action="store_true")
    return p


def _simulate(a) -> dict:
    from .simulate import run_open_loop

    drive = DrivePars() if a.vdc is None else DrivePars(Vdc=a.vdc)
    open_loop = a.duty is not None or a.vd is not None or a.vq is not None
    if open_loop:
        if a.position_gains or a.speed_gains:
            raise ParameterError(
                "--position-gains/--speed-gains are for closed loop; drop --duty/--vd/--vq"
            )
        if a.scheme == "six-step":
            if a.vd is not None or a.vq is not None:
                raise ParameterError("--vd/--vq are for --scheme foc; six-step takes --duty")
            kw = dict(duty=a.duty)
        else:
            if a.duty is not None:
                raise ParameterError("--duty is for --scheme six-step; FOC takes --vd/--vq")
            kw = dict(v_dq=(a.vd or 0.0, a.vq or 0.0))
        res = run_open_loop(
            a.scheme,
            duration=0.2 if a.duration is None else a.duration,
            drive=drive,
            cfg=SimCfg(fidelity=a.inverter),
            load_torque=a.load_torque,
            locked_rotor=a.locked_rotor,
            dt_out=1e-3,
            **kw,
        )
        return _summary(res)
    from .simulate import simulate

    if a.locked_rotor:
        raise ParameterError("--locked-rotor is for open loop (--duty or --vd/--vq)")
    pos = None if a.position_gains is None else _floats(a.position_gains, 3, "--position-gains")
    spd = None if a.speed_gains is None else _floats(a.speed_gains, 2, "--speed-gains")
    res = simulate(
        a.scheme,
        position_gains=pos,
        speed_gains=spd,
        seed=a.seed,
        duration=a.duration,
        motor=MotorPars(),
        drive=drive,
        cfg=SimCfg(fidelity=a.inverter),
        load_torque=a.load_torque,
    )
    out = _summary(res)
    obj = res.objectives
    out["iae"] = _finite_or_none(obj["iae"])
    out["thd"] = _finite_or_none(obj["thd"])
    out["final_error"] = _finite_or_none(obj["final_error"])
    out["failed"] = bool(obj["failed"])
    return out


def _summary(res) -> dict:
    def num(x):  # None stays None (a figure the run does not have), NaN and inf become None
        return None if x is None else _finite_or_none(x)

    s = res.summary()
    keys = ("window_start", "window_end", "speed_mean", "current_peak", "torque_mean",
            "torque_ac_rms", "torque_ripple")  # fmt: skip
    out = {k: num(s[k]) for k in keys}
    out["failed"] = s["failed"]
    if "settled" in s:
        out["settled"] = s["settled"]
        out["hold_error"] = num(s["hold_error"])
    out["reason"] = s["reason"]
    out["energy"] = {k: num(v) for k, v in s["energy"].items()}
    return out


_UNITS = {
    "window_start": "s",
    "window_end": "s",
    "speed_mean": "rad/s",
    "current_peak": "A",
    "torque_mean": "N m",
    "torque_ac_rms": "N m",
    "torque_ripple": "-",
    "hold_error": "rad",
    "iae": "rad s",
    "thd": "-",
    "final_error": "rad",
}

#: What the human-readable output adds after a figure's unit (the JSON keys stay plain).
_NOTES = {
    "window_start": "(the statistics window: speed_mean .. torque_ripple)",
}


def _print_human(d):
    for k, v in d.items():
        if k == "energy":
            print("energy (J):")
            for ek, ev in v.items():
                print(f"  {ek:<10s} {'None' if ev is None else f'{ev: .6g}'}")
        elif k == "reason":
            if v is not None:
                print(f"{k:<17s}{v}")
        else:
            shown = v if isinstance(v, bool) or v is None else f"{v:.6g}"
            note = _NOTES.get(k, "")
            if k == "torque_ripple" and v is None and d.get("torque_mean") is not None:
                note = "(|torque_mean| below a tenth of the torque's RMS: see torque_ac_rms)"
            print(f"{k:<17s}{shown} {_UNITS.get(k, '')}  {note}".rstrip())


def _tune(a) -> int:
    from .tuning import make_evaluator, save_run, tune

    if a.pop < 4:
        raise ParameterError(f"--pop = {a.pop}: allowed is --pop >= 4")
    if a.gen < 1:
        raise ParameterError(f"--gen = {a.gen}: allowed is --gen >= 1")
    out = a.out or f"results/{a.scheme}"
    from pathlib import Path

    folder = Path(out)
    if folder.exists() and any(folder.iterdir()) and not a.overwrite:
        raise ParameterError(
            f"--out {out}: the folder exists and is not empty; pass --overwrite to replace it"
        )
    from .simulate import default_position_bounds

    ev = make_evaluator(a.scheme, cfg=SimCfg(fidelity=a.inverter))
    run = tune(
        ev,
        default_position_bounds(a.scheme),
        pop_size=a.pop,
        n_gen=a.gen,
        seed=a.seed,
        progress=not a.no_progress,
    )
    save_run(run, folder, overwrite=a.overwrite)
    print(f"{len(run.F)} non-dominated solutions written to {folder / 'pareto.csv'}")
    return 0


def main(argv=None) -> int:
    """Entry point; returns the exit code."""
    try:
        a = _parser().parse_args(argv)
        if a.command == "tune":
            return _tune(a)
        d = _simulate(a)
    except ParameterError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except FileExistsError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps(d))
    else:
        _print_human(d)
    return 0
