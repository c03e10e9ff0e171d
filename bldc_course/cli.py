"""Command line: ``python -m bldc_course simulate|tune|design|study ...``.

Every figure is printed in SI units.  A bad flag or a non-physical value gets one line on
stderr naming what was wrong and what is allowed, and exit code 2; never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import signal
import sys

from .params import DrivePars, MotorPars, ParameterError, SimCfg

__all__ = ["main"]

#: What ``--help`` says first (plain text: argparse prints it as it is).
_DESCRIPTION = (
    "Simulate one run of the BLDC position loop, or tune its PID by NSGA-II. "
    "Every figure is in SI units."
)

#: A value that starts with '-' and is a number (argparse would take "-300,1000,0" or
#: "-1e-3" for an option).
_NEGATIVE = re.compile(r"-(\d|\.\d|inf|nan)", re.IGNORECASE)

#: Exit code after Ctrl-C (128 + SIGINT), as shells use.
EXIT_INTERRUPTED = 130


class _OneLineParser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and knows its value options."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.value_options = set()

    def add_argument(self, *args, **kwargs):
        action = super().add_argument(*args, **kwargs)
        if action.option_strings and action.nargs != 0:
            self.value_options.update(action.option_strings)
        return action

    def error(self, message):
        raise ParameterError(f"{self.prog}: {message} (see --help)")


def _attach_negative_values(argv, value_options):
    """``--opt -1,2`` as ``--opt=-1,2`` for the options that take a value.

    argparse takes any word that starts with '-' (and is not a plain number such as
    ``-0.5``) for an option, so ``--position-gains -300,1000,0`` and ``--load-torque
    -1e-3`` would fail with "expected one argument" before the value is even looked at.
    An unambiguous prefix of an option (``--pos``) counts, as argparse allows it.
    """
    out = []
    i = 0
    while i < len(argv):
        word = argv[i]
        if word == "--":
            return out + list(argv[i:])
        nxt = argv[i + 1] if i + 1 < len(argv) else None
        if (
            nxt is not None
            and word.startswith("--")
            and "=" not in word
            and _NEGATIVE.match(nxt)
            and any(o.startswith(word) for o in value_options)
        ):
            out.append(f"{word}={nxt}")
            i += 2
        else:
            out.append(word)
            i += 1
    return out


def _floats(text, n, name):
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise ParameterError(f"{name} = {text!r}: expected {n} comma-separated numbers") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise ParameterError(f"{name} = {text!r}: expected {n} finite comma-separated numbers")
    return vals


def _whole(name, value, lo, what):
    """Refuse an integer option below ``lo``, naming it and what it is."""
    if value < lo:
        raise ParameterError(f"{name} = {value}: allowed is {name} >= {lo} ({what})")
    return value


def _finite_or_none(x):
    x = float(x)
    return x if math.isfinite(x) else None


def _reading_options(parser):
    """``--objective READING`` and ``--reference KIND`` (closed loop and tune)."""
    from .readings import READINGS
    from .trajectory import REFERENCES

    names = ", ".join(f"{r.name}[:{r.param} ({r.param_unit}), default {r.default:g}]"
                      for r in READINGS.values())  # fmt: skip
    parser.add_argument(
        "--objective",
        metavar="READING",
        default=None,
        help=f"reading of the torque objective f2: {names} (default: band:50)",
    )
    parser.add_argument(
        "--reference",
        choices=list(REFERENCES),
        default="steps",
        help="kind of trajectory: the paper's steps, or a smooth one the drive can follow "
        "(default: %(default)s)",
    )


def _reading_kwargs(a):
    """The ClosedLoop keywords of ``--objective``/``--reference`` (none for the defaults, so
    a default run is described as before)."""
    kw = {}
    if a.objective is not None:
        kw["objective"] = a.objective
    if a.reference != "steps":
        kw["reference"] = a.reference
    return kw


def _parser():
    p = _OneLineParser(prog="python -m bldc_course", description=_DESCRIPTION)
    sub = p.add_subparsers(dest="command", required=True, parser_class=_OneLineParser)
    s = sub.add_parser(
        "simulate",
        help="simulate one run and print its figures",
        description="Simulate one run and print its figures (SI units). Closed loop by "
        "default (the tuning trajectory); --duty (six-step) or --vd/--vq (FOC) run open loop.",
    )
    s.add_argument(
        "--scheme",
        choices=["six-step", "foc"],
        default="six-step",
        help="commutation (default: %(default)s)",
    )
    s.add_argument("--duty", type=float, help="open loop six-step: signed duty, -1..1")
    s.add_argument("--vd", type=float, help="open loop FOC: d voltage (V) (default: 0)")
    s.add_argument("--vq", type=float, help="open loop FOC: q voltage (V) (default: 0)")
    s.add_argument(
        "--position-gains",
        metavar="KP,KI,KD",
        help="closed loop: position PID (1/s, 1/s^2, -); default the design's",
    )
    s.add_argument(
        "--speed-gains",
        metavar="KP,KI",
        help="closed loop: speed PI (six-step duty s/rad, duty/rad; FOC A s/rad, A/rad); "
        "default the design's",
    )
    s.add_argument(
        "--seed",
        type=int,
        default=0,
        help="closed loop: trajectory seed, >= 0 (default: %(default)s)",
    )
    s.add_argument(
        "--duration",
        type=float,
        help="simulated time (s) (default: 0.2 open loop, the trajectory's 0.6 closed loop)",
    )
    s.add_argument(
        "--inverter",
        choices=["switching", "average"],
        default="switching",
        help="inverter model (default: %(default)s)",
    )
    s.add_argument(
        "--load-torque", type=float, default=0.0, help="load torque (N m) (default: %(default)s)"
    )
    s.add_argument("--locked-rotor", action="store_true", help="open loop: hold the rotor still")
    s.add_argument(
        "--vdc",
        type=float,
        default=None,
        help=f"DC-link voltage (V) (default: {DrivePars().Vdc:g})",
    )
    _reading_options(s)
    s.add_argument("--json", action="store_true", help="print one JSON object")
    t = sub.add_parser(
        "tune",
        help="NSGA-II on the position PID, writes DIR/pareto.csv",
        description="Tune the position PID by NSGA-II and save the run (pareto.csv, "
        "history.csv, populations.csv, evaluations.csv, settings.json) to --out. Ctrl-C "
        "saves the generations finished so far as a partial run.",
    )
    t.add_argument(
        "--scheme",
        choices=["six-step", "foc"],
        default="six-step",
        help="commutation (default: %(default)s)",
    )
    t.add_argument(
        "--pop", type=int, default=10, help="population size, >= 4 (default: %(default)s)"
    )
    t.add_argument("--gen", type=int, default=30, help="generations, >= 1 (default: %(default)s)")
    t.add_argument(
        "--seed", type=int, default=0, help="seed of NSGA-II, >= 0 (default: %(default)s)"
    )
    t.add_argument(
        "--out", default=None, metavar="DIR", help="result folder (default: results/<scheme>)"
    )
    t.add_argument(
        "--overwrite", action="store_true", help="replace the files of an existing result folder"
    )
    t.add_argument(
        "--inverter",
        choices=["switching", "average"],
        default="switching",
        help="inverter model (default: %(default)s)",
    )
    _reading_options(t)
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    d = sub.add_parser(
        "design",
        help="refine the stage-1 speed PIs as lecture 4 does and compare them with the shipped "
        "defaults.json; --write stores them (a few seconds, plus a first compilation)",
    )
    d.add_argument("--write", action="store_true", help="write the refined gains to the file")
    d.add_argument(
        "--defaults", default=None, metavar="PATH", help="defaults file (default: the package's)"
    )
    d.add_argument("--no-progress", action="store_true", help="no progress lines")
    st = sub.add_parser(
        "study",
        help="a grid of tuning runs on Dask (seeds x schemes x readings x references x "
        "motor variations x budgets), resumable, into DIR/study.csv",
        description="Run a study: every point of the spec's grid is one NSGA-II tuning run, "
        "on a Dask LocalCluster (or --scheduler); each finished run is written to DIR at "
        "once, and a rerun computes only the runs not yet in DIR. --example prints a spec.",
    )
    st.add_argument("spec", nargs="?", metavar="SPEC", help="the spec, a JSON file")
    st.add_argument("--out", metavar="DIR", help="study folder (new, or a study's to resume)")
    g = st.add_mutually_exclusive_group()
    g.add_argument(
        "--workers", type=int, default=None,
        help="worker processes of the local cluster, one thread each (default: CPU count)",
    )  # fmt: skip
    g.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler instead")
    st.add_argument("--example", action="store_true", help="print a small spec and exit")
    st.add_argument("--no-progress", action="store_true", help="no line per finished run")
    p.value_options = s.value_options | t.value_options | d.value_options | st.value_options
    return p


def _study(a) -> int:
    """``study``: check the spec and --out, run the missing runs, report."""
    from . import study

    if a.example:
        if a.spec or a.out:
            raise ParameterError("--example prints a spec: give it alone")
        print(json.dumps(study.EXAMPLE_SPEC, indent=1))
        return 0
    if not a.spec or not a.out:
        raise ParameterError("study needs SPEC (a JSON file) and --out DIR (or --example)")
    if a.workers is not None:
        _whole("--workers", a.workers, 1, "worker processes")
    try:
        with open(a.spec, encoding="utf-8") as f:
            spec = json.load(f)
    except OSError as err:
        raise ParameterError(f"SPEC {a.spec}: {err.strerror or err}") from None
    except json.JSONDecodeError as err:
        raise ParameterError(f"SPEC {a.spec}: not JSON ({err})") from None
    study.check_spec(spec)  # before a cluster is started
    try:
        info = study.run_study(spec, a.out, workers=a.workers, scheduler=a.scheduler,
                               progress=not a.no_progress)  # fmt: skip
    except KeyboardInterrupt:
        print(f"interrupted: the finished runs are in {a.out}; the same command resumes",
              file=sys.stderr)  # fmt: skip
        return EXIT_INTERRUPTED
    except OSError as err:  # e.g. a scheduler that cannot be reached
        raise ParameterError(f"--scheduler {a.scheduler}: {err}") from None
    print(f"{info['computed']} run(s) computed, {info['done_before']} already done, "
          f"{len(info['failed'])} failed, of {info['total']}; {info['rows']} rows in "
          f"{info['table']}")  # fmt: skip
    return 1 if info["failed"] else 0


def _simulate(a) -> dict:
    from .simulate import run_open_loop

    drive = DrivePars() if a.vdc is None else DrivePars(Vdc=a.vdc)
    open_loop = a.duty is not None or a.vd is not None or a.vq is not None
    if open_loop:
        if a.position_gains or a.speed_gains or _reading_kwargs(a):
            raise ParameterError(
                "--position-gains/--speed-gains/--objective/--reference are for closed loop; "
                "drop --duty/--vd/--vq"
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
    _whole("--seed", a.seed, 0, "the seed of the random trajectory")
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
        **_reading_kwargs(a),
    )
    out = _summary(res)
    obj = res.objectives
    out["iae"] = _finite_or_none(obj["iae"])
    out["thd"] = _finite_or_none(obj["thd"])
    if _reading_kwargs(a):
        out["objective"] = res.settings["objective"]
        out["objective_unit"] = res.settings["objective_unit"]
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
        elif k == "objective_unit":
            continue
        else:
            shown = v if isinstance(v, (bool, str)) or v is None else f"{v:.6g}"
            note = _NOTES.get(k, "")
            if k == "torque_ripple" and v is None and d.get("torque_mean") is not None:
                note = "(|torque_mean| below a tenth of the torque's RMS: see torque_ac_rms)"
            unit = d.get("objective_unit", "-") if k == "thd" else _UNITS.get(k, "")
            print(f"{k:<17s}{shown} {unit}  {note}".rstrip())


def _tune(a) -> int:
    """``tune``: check everything, make sure --out can be written, tune, save.

    Nothing finished is lost: ``--out`` is created and test-written before the first
    generation (an unwritable one is refused with exit code 2). Ctrl-C keeps the
    generations finished so far as a partial run (``load_run`` marks it ``interrupted``)
    in ``--out``, or, when ``--out`` holds an earlier run that ``--overwrite`` was to
    replace, in a new ``<out>-interrupted`` folder beside it, and exits with 130. If
    saving fails at the end all the same, the run goes to a new
    ``bldc_course-unsaved-run-*`` folder in the system's temporary folder, and the
    message names it (exit code 1); if that fails too, the front is printed as CSV on
    stdout.
    """
    import warnings
    from pathlib import Path

    from .runs import prepare_folder, remove_created, save_or_rescue
    from .tuning import make_evaluator, tune

    _whole("--pop", a.pop, 4, "the population size")
    _whole("--gen", a.gen, 1, "the number of generations")
    _whole("--seed", a.seed, 0, "the seed of NSGA-II")
    out = f"results/{a.scheme}" if a.out is None else a.out
    if not out.strip():
        raise ParameterError(f"--out {out!r}: allowed is the path of a folder")
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise ParameterError(
            f"--out {out}: is a file, not a folder; allowed is a new or empty folder, or a "
            "result folder to replace with --overwrite"
        )
    if folder.is_dir() and any(folder.iterdir()) and not a.overwrite:
        raise ParameterError(
            f"--out {out}: the folder exists and is not empty; pass --overwrite to replace "
            "its files, or choose another folder"
        )
    from .defaults import default_position_bounds
    from .tuning import check_population_memory

    ev = make_evaluator(a.scheme, cfg=SimCfg(fidelity=a.inverter), **_reading_kwargs(a))
    try:
        check_population_memory(a.pop, ev)  # before --out is made
    except ParameterError as err:
        raise ParameterError(str(err).replace("pop_size = ", "--pop ")) from None
    had_files = folder.is_dir() and any(folder.iterdir())
    try:
        top = prepare_folder(folder, overwrite=a.overwrite)
    except OSError as err:
        raise ParameterError(
            f"--out {out}: {err.strerror or err}; allowed is a folder that can be created "
            "and written"
        ) from None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.filterwarnings("ignore", "tune: interrupted", RuntimeWarning)
        try:
            run = tune(
                ev,
                default_position_bounds(a.scheme),
                pop_size=a.pop,
                n_gen=a.gen,
                seed=a.seed,
                progress=not a.no_progress,
            )
        except BaseException:
            remove_created(folder, top)  # no run: no empty folder left behind
            raise
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    dest, overwrite = folder, a.overwrite
    if run.interrupted and had_files:  # keep the earlier run: Ctrl-C is not a yes
        k = 1
        while True:
            dest = folder.with_name(f"{folder.name}-interrupted" + (f"-{k}" if k > 1 else ""))
            if not dest.exists():
                break
            k += 1
        overwrite = False
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C waits
    try:
        saved, err = save_or_rescue(run, dest, overwrite=overwrite)
    finally:
        signal.signal(signal.SIGINT, previous)
    if saved is None:
        print("kp,ki,kd,iae,thd")
        for x, f in zip(run.X, run.F, strict=True):
            print(",".join(repr(float(v)) for v in (*x, *f)))
        print(
            f"error: could not save the run to {dest} ({err}), nor to a temporary folder; "
            "its front is printed above as CSV",
            file=sys.stderr,
        )
        return 1
    if err is not None:
        print(
            f"error: could not save the run to {dest} ({err}); it was saved to {saved} instead",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED if run.interrupted else 1
    if run.interrupted:
        done = run.settings["n_gen_done"]
        print(
            f"interrupted: the {done} finished generation(s) of {a.gen} were saved to {saved} "
            "as a partial run (load_run marks it interrupted)",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    print(f"{len(run.F)} non-dominated solutions written to {saved / 'pareto.csv'}")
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
    """Entry point; returns the exit code.

    0 on success; 2 for bad input (one line on stderr naming what was wrong and what is
    allowed); 130 after Ctrl-C; 1 when a finished run could only be saved elsewhere.
    ``argv`` is the list of arguments (default ``sys.argv[1:]``).
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        parser = _parser()
        a = parser.parse_args(_attach_negative_values(argv, parser.value_options))
        if a.command == "design":
            return _design(a)
        if a.command == "tune":
            return _tune(a)
        if a.command == "study":
            return _study(a)
        d = _simulate(a)
    except ParameterError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except FileExistsError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted (Ctrl-C) before anything was finished: nothing saved", file=sys.stderr)
        return EXIT_INTERRUPTED
    if a.json:
        print(json.dumps(d))
    else:
        _print_human(d)
    return 0
