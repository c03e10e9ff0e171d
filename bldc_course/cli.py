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
    d = sub.add_parser(
        "design",
        help="refine the stage-1 speed PIs as lecture 3 does and compare them with the shipped "
        "defaults.json; --write stores them (a few seconds, plus a first compilation)",
    )
    d.add_argument("--write", action="store_true", help="write the refined gains to the file")
    d.add_argument("--defaults", default=None, help="defaults file (default: the package's)")
    d.add_argument("--no-progress", action="store_true")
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
    s = res.summary()
    out = {k: _finite_or_none(s[k]) for k in ("speed_mean", "current_peak", "torque_mean")}
    out["torque_ripple"] = _finite_or_none(s["torque_ripple"])
    out["failed"] = s["failed"]
    out["energy"] = {k: float(v) for k, v in s["energy"].items()}
    return out


_UNITS = {
    "speed_mean": "rad/s",
    "current_peak": "A",
    "torque_mean": "N m",
    "torque_ripple": "-",
    "iae": "rad s",
    "thd": "-",
    "final_error": "rad",
}


def _print_human(d):
    for k, v in d.items():
        if k == "energy":
            print("energy (J):")
            for ek, ev in v.items():
                print(f"  {ek:<10s} {ev: .6g}")
        else:
            unit = _UNITS.get(k, "")
            print(f"{k:<14s} {v if isinstance(v, bool) or v is None else f'{v:.6g}'} {unit}")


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
    from .defaults import default_position_bounds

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


def _design(a) -> int:
    from . import defaults, stage1

    def note(line):
        print(line, file=sys.stderr, flush=True)

    refined = stage1.refine_speed_defaults(progress=None if a.no_progress else note)
    gains = {s: r.gains for s, r in refined.items()}
    cmp = defaults.compare_speed_defaults(gains, a.defaults)
    path = defaults.defaults_path(a.defaults)
    units = {"six-step": ("duty s/rad", "duty/rad"), "foc": ("A s/rad", "A/rad")}
    print(f"{'scheme':9s} {'gain':4s} {'shipped':>22s} {'refined':>22s} {'rel. diff':>9s}  unit")
    for s, c in cmp.items():
        for j, name in enumerate(("kp", "ki")):
            old = "(none)" if c["shipped"] is None else repr(c["shipped"][j])
            print(f"{s:9s} {name:4s} {old:>22s} {c['new'][j]!r:>22s} {c['rel_diff'][j]:9.1e}  "
                  f"{units[s][j]}")  # fmt: skip
    for s, r in refined.items():
        m = r.margins
        print(f"{s}: refined = linear design x {r.gains[0] / r.start[0]:.2f} (kp), "
              f"x {r.gains[1] / r.start[1]:.2f} (ki); linear loop PM "
              f"{m['phase_margin_deg']:.1f} deg, GM {m['gain_margin_db']:.1f} dB; objective "
              f"{1e3 * r.J_start:.3f} -> {1e3 * r.J:.3f} ms")  # fmt: skip
    rtol = defaults.DEFAULTS_RTOL
    same = [s for s, c in cmp.items() if c["agree"]]
    if same:
        print(f"{', '.join(same)}: agree with {path} within rtol {rtol:g} (the last-digit "
              "differences between machines): not rewritten")  # fmt: skip
    if len(same) == len(cmp):
        return 0
    if not a.write:
        print(f"nothing written: pass --write to store the refined gains in {path}")
        return 0
    info = defaults.save_speed_defaults(
        gains, path, source=defaults.DEFAULTS_SOURCE, overwrite=True, rtol=rtol
    )
    for s, c in info["changed"].items():
        print(f"wrote {info['path']}: {s} speed gains {c['old']} -> {c['new']}")
    return 0


def main(argv=None) -> int:
    """Entry point; returns the exit code."""
    try:
        a = _parser().parse_args(argv)
        if a.command == "design":
            return _design(a)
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
