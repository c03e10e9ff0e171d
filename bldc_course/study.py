"""Studies: a grid of independent NSGA-II tuning runs on Dask distributed, in one table.

A *spec* (a JSON object, :func:`check_spec`) is the grid

    seeds x schemes x readings x references x motor variations x budgets (pop, gen)

and every point of it is one tuning run (:func:`run_point`: :func:`bldc_course.tuning.tune`
on :func:`bldc_course.tuning.make_evaluator`, nothing else). :func:`run_study` submits the
runs to a Dask ``Client`` (a ``LocalCluster`` of single-threaded worker processes on this
machine by default, or an existing scheduler's address: the same code) and writes each
run as it arrives (``as_completed``).

The study folder::

    DIR/runs/<key>.csv     the run's rows: one per front solution (written last, atomically)
    DIR/fronts/<key>/      the whole run (runs.save_run: pareto.csv, history.csv, ...)
    DIR/specs/<hash>.json  every spec run on the folder
    DIR/study.csv          the tidy table: every run's rows merged (rewritten on each study)

``key`` is a hash of the run's spec point and of the code that computes it
(:func:`point_key`, :func:`code_fingerprint`): a run whose row file exists is done and is
not run again, while a run made by other code (an edited model, another numba) is not
taken for it, so a study stopped part-way (Ctrl-C, a lost machine) resumes
where it stopped, and a spec that grows runs only its new points. A row file is published
by one hard link of a complete, fsync'ed temporary file: it is there whole or not at all,
and a second copy of a run (Dask retrying a task whose worker was lost after all) finds it
there and is dropped, so no run is written twice. The table's columns are
:data:`COLUMNS`; :func:`read_table` reads a folder's rows back (floats to the bit).
"""

from __future__ import annotations

import copy
import csv
import hashlib
import io
import itertools
import json
import logging
import math
import os
import platform
import shutil
import sys
import tempfile
import time
import warnings
from pathlib import Path

from .params import MotorPars, ParameterError

__all__ = [
    "COLUMNS",
    "EXAMPLE_SPEC",
    "VARIED",
    "check_spec",
    "grid",
    "point_key",
    "code_fingerprint",
    "run_point",
    "run_study",
    "read_table",
]

#: Version of a spec point's meaning; part of every key (a change of meaning, new keys).
STUDY_FORMAT = 1

#: Motor parameters a variation may scale (MotorPars fields), each by a factor > 0.
VARIED = ("R", "Ls", "ke", "J", "B")

#: The columns of the table, in order (units: kp 1/s, ki 1/s^2, kd -, f1 rad s, f2 that
#: of ``objective_unit``, seconds s).
COLUMNS = (
    "key", "study", "scheme", "seed", "objective", "objective_unit", "reference",
    "variation", "pop", "gen", "inverter", "duration", "solution", "kp", "ki", "kd", "f1",
    "f2", "front_size", "n_eval", "interrupted", "seconds", "bldc_course", "numpy", "pymoo",
    "python", "machine", "date",
)  # fmt: skip
_FLOATS = ("kp", "ki", "kd", "f1", "f2", "seconds")
_INTS = ("seed", "pop", "gen", "solution", "front_size", "n_eval")

#: A small study (48 runs of 6 x 3 on the switching model, the nominal motor and one with
#: 20 % more inertia) that takes about a minute on two worker processes here.
EXAMPLE_SPEC = {
    "name": "example",
    "seeds": [0, 1],
    "schemes": ["six-step", "foc"],
    "readings": ["band:50", "hold:0.005", "harmonic:6"],
    "references": ["steps", "smooth"],
    "variations": [{}, {"J": 1.2}],
    "budgets": [[6, 3]],
}

_KEYS = {
    "name": "a label for the table's study column (str)",
    "seeds": "NSGA-II seeds, whole numbers >= 0",
    "schemes": "'six-step' and/or 'foc'",
    "readings": "readings of f2, 'name' or 'name:value' (readings.READINGS)",
    "references": "'steps' and/or 'smooth'",
    "variations": "motor variations, objects of factors on R, Ls, ke, J, B ({} is nominal)",
    "budgets": "NSGA-II budgets, [pop >= 4, gen >= 1] pairs",
    "inverter": "'switching' (default) or 'average'",
    "duration": "length of the reference (s), default 0.6",
    "trajectory_seed": "seed of the reference, default 0",
}


# ======================================================================================
# The spec
# ======================================================================================
def _list(spec, name, default=None):
    v = spec.get(name, default)
    if not isinstance(v, list) or not v:
        raise ParameterError(f"spec {name} = {v!r}: must be a non-empty list of {_KEYS[name]}")
    return v


def _whole(name, v, lo):
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ParameterError(f"spec {name} = {v!r}: must be a whole number >= {lo}")
    return v


def variation_label(factors):
    """``"nominal"`` or e.g. ``"J*1.2,R*0.8"`` (sorted by name) for a variation."""
    if not factors:
        return "nominal"
    return ",".join(f"{k}*{factors[k]:g}" for k in sorted(factors))


def check_spec(spec):
    """Check a study spec and return it normalised (a new dict).

    Parameters
    ----------
    spec : dict
        The keys of :data:`EXAMPLE_SPEC` and optionally ``inverter``, ``duration`` (s) and
        ``trajectory_seed``; readings normalised to ``"name:value"``, variations to sorted
        factor objects.

    Raises
    ------
    ParameterError
        One line naming the key, the value and what is allowed.
    """
    from .readings import parse_reading
    from .trajectory import REFERENCES

    if not isinstance(spec, dict):
        raise ParameterError(
            f"spec = {spec!r}: must be a JSON object with the keys {', '.join(_KEYS)}"
        )
    unknown = sorted(set(spec) - set(_KEYS))
    if unknown:
        raise ParameterError(f"spec: unknown key {unknown[0]!r}; allowed are {', '.join(_KEYS)}")
    name = spec.get("name", "study")
    if not isinstance(name, str):
        raise ParameterError(f"spec name = {name!r}: must be a string")
    seeds = [_whole("seeds[]", s, 0) for s in _list(spec, "seeds")]
    schemes = _list(spec, "schemes")
    for s in schemes:
        if s not in ("six-step", "foc"):
            raise ParameterError(f"spec schemes: {s!r}: allowed are 'six-step', 'foc'")
    readings = []
    for r in _list(spec, "readings"):
        try:
            rd, v = parse_reading(r)
        except ValueError as err:
            raise ParameterError(f"spec readings: {err}") from None
        readings.append(rd.label(v))
    refs = _list(spec, "references")
    for r in refs:
        if r not in REFERENCES:
            raise ParameterError(f"spec references: {r!r}: allowed are {', '.join(REFERENCES)}")
    variations = []
    for v in _list(spec, "variations", [{}]):
        if not isinstance(v, dict):
            raise ParameterError(f"spec variations: {v!r}: must be an object such as {{'J': 1.2}}")
        for k, f in v.items():
            if k not in VARIED:
                raise ParameterError(
                    f"spec variations: {k!r}: allowed are {', '.join(VARIED)} (MotorPars fields)"
                )
            if (
                isinstance(f, bool)
                or not isinstance(f, (int, float))
                or not (math.isfinite(f) and f > 0)
            ):
                raise ParameterError(f"spec variations: {k} factor {f!r}: must be a number > 0")
        variations.append({k: float(v[k]) for k in sorted(v)})
    budgets = []
    for b in _list(spec, "budgets"):
        if not isinstance(b, list) or len(b) != 2:
            raise ParameterError(f"spec budgets: {b!r}: must be a pair [pop, gen]")
        budgets.append([_whole("budgets pop", b[0], 4), _whole("budgets gen", b[1], 1)])
    inverter = spec.get("inverter", "switching")
    if inverter not in ("switching", "average"):
        raise ParameterError(f"spec inverter = {inverter!r}: allowed are 'switching', 'average'")
    duration = spec.get("duration")
    if duration is not None and (
        isinstance(duration, bool) or not isinstance(duration, (int, float))
        or not (math.isfinite(duration) and duration > 0)
    ):  # fmt: skip
        raise ParameterError(f"spec duration = {duration!r}: must be a number > 0 (s)")
    out = {
        "name": name, "seeds": seeds, "schemes": list(schemes), "readings": readings,
        "references": list(refs), "variations": variations, "budgets": budgets,
        "inverter": inverter, "duration": None if duration is None else float(duration),
        "trajectory_seed": _whole("trajectory_seed", spec.get("trajectory_seed", 0), 0),
    }  # fmt: skip
    return out


def grid(spec):
    """The spec's points, in a fixed order (seeds outermost, budgets innermost).

    Parameters
    ----------
    spec : dict
        The grid (:func:`check_spec`).

    Returns
    -------
    list of dict
        One per run: scheme, seed, objective, reference, variation (factors), pop, gen,
        inverter, duration, trajectory_seed, format.
    """
    s = check_spec(spec)
    pts = []
    for seed, scheme, obj, ref, var, (pop, gen) in itertools.product(
        s["seeds"], s["schemes"], s["readings"], s["references"], s["variations"], s["budgets"]
    ):
        pts.append({
            "format": STUDY_FORMAT, "scheme": scheme, "seed": seed, "objective": obj,
            "reference": ref, "variation": var, "pop": pop, "gen": gen,
            "inverter": s["inverter"], "duration": s["duration"],
            "trajectory_seed": s["trajectory_seed"],
        })  # fmt: skip
    return pts


#: What does not decide a run's numbers: presentation and course tooling.
_NOT_PHYSICS = ("plots", "widgets", "display.py", "cli.py", "__main__.py", "_notebooks.py",
                "_exercises.py")  # fmt: skip


def code_fingerprint():
    """Hash (16 hex digits) of the code that computes a run: the package's source files
    (all but plots, widgets and tooling), the shipped default gains, and the numba,
    numpy and pymoo versions. An edit to the model changes it, so a resumed study does not
    mix rows of two models."""
    import numba
    import numpy
    import pymoo

    here = Path(__file__).resolve().parent
    h = hashlib.sha256(f"{numba.__version__} {numpy.__version__} {pymoo.__version__}".encode())
    files = sorted(here.rglob("*.py")) + [here / "defaults.json"]
    for f in files:
        rel = f.relative_to(here).as_posix()
        if rel.split("/")[0] in _NOT_PHYSICS or not f.is_file():
            continue
        h.update(rel.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def point_key(point, code=None):
    """Hash (16 hex digits) of a spec point and the code: what identifies a run in the table.

    Parameters
    ----------
    point : dict
        A point of :func:`grid` (its canonical JSON, keys sorted, is hashed).
    code : str, optional
        The code's fingerprint; default :func:`code_fingerprint` of this checkout.
    """
    code = code_fingerprint() if code is None else code
    text = json.dumps({"point": point, "code": code}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ======================================================================================
# One run (on a worker)
# ======================================================================================
def run_point(point):
    """One tuning run of a spec point; what a worker computes.

    The controller is the one designed for the nominal motor (its speed and current PIs,
    derivative filter and search box); a variation scales the simulated motor only, so a
    run asks how tuning fares on a motor that differs from its model. The smooth
    reference is made with the nominal motor's limits, so every variation follows the
    same reference.

    Parameters
    ----------
    point : dict
        A point of :func:`grid`.

    Returns
    -------
    dict
        ``key``, ``rows`` (one dict per front solution, the table's columns but
        ``study``), ``run`` (the :class:`~bldc_course.tuning.TuningRun`), ``warnings``.
    """
    from .defaults import default_gains, default_position_bounds
    from .params import SimCfg
    from .simulate import LoopCfg
    from .trajectory import reference_trajectory
    from .tuning import make_evaluator, tune

    t0 = time.perf_counter()
    scheme = point["scheme"]
    kw = {"cfg": SimCfg(fidelity=point["inverter"])}
    if point["objective"] != "band:50":
        kw["objective"] = point["objective"]
    if point["duration"] is not None or point["reference"] != "steps":
        kw["trajectory"] = reference_trajectory(point["reference"], seed=point["trajectory_seed"],
                                                duration=point["duration"])  # fmt: skip
    elif point["trajectory_seed"] != 0:
        kw["seed"] = point["trajectory_seed"]
    if point["variation"]:
        nominal = MotorPars()
        d = default_gains(scheme)
        kw["motor"] = nominal.replace(**{k: getattr(nominal, k) * f
                                         for k, f in point["variation"].items()})  # fmt: skip
        kw["speed_gains"], kw["current_gains"] = d["speed"], d["current"]
        kw["loop"] = LoopCfg(Tf=d["Tf"])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ev = make_evaluator(scheme, **kw)
        run = tune(ev, default_position_bounds(scheme), pop_size=point["pop"],
                   n_gen=point["gen"], seed=point["seed"], progress=False)  # fmt: skip
    seconds = time.perf_counter() - t0
    key = point_key(point)
    v = run.versions
    common = {
        "key": key, "scheme": scheme, "seed": point["seed"], "objective": point["objective"],
        "objective_unit": ev.objective_units[1], "reference": point["reference"],
        "variation": variation_label(point["variation"]), "pop": point["pop"],
        "gen": point["gen"], "inverter": point["inverter"],
        "duration": "" if point["duration"] is None else repr(point["duration"]),
        "front_size": len(run.F), "n_eval": run.n_eval, "interrupted": run.interrupted,
        "seconds": seconds, "bldc_course": v.get("bldc_course"), "numpy": v.get("numpy"),
        "pymoo": v.get("pymoo"), "python": v.get("python"), "machine": platform.node(),
        "date": run.date,
    }  # fmt: skip
    rows = []
    for i, (x, f) in enumerate(zip(run.X.tolist(), run.F.tolist(), strict=True)):
        rows.append({**common, "solution": i, "kp": x[0], "ki": x[1], "kd": x[2],
                     "f1": f[0], "f2": f[1]})  # fmt: skip
    if not rows:  # no feasible candidate: one row that says so, so the run counts as done
        rows.append({**common, "solution": -1, **dict.fromkeys(("kp", "ki", "kd", "f1", "f2"),
                                                               math.nan)})  # fmt: skip
    return {"key": key, "rows": rows, "run": run, "warnings": [str(w.message) for w in caught]}


# ======================================================================================
# Writing and reading the table
# ======================================================================================
def _csv_text(rows, study):
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        r = {**r, "study": study}
        w.writerow({c: (repr(r[c]) if c in _FLOATS else r[c]) for c in COLUMNS})
    return buf.getvalue()


def _publish(path, text):
    """Write ``text`` to ``path`` whole or not at all, and only if ``path`` does not exist.

    The text goes to a temporary file beside it, fsync'ed, then is hard-linked to ``path``
    (which fails if ``path`` exists: a second copy of a run is dropped). Returns True if
    this call published it.
    """
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        try:
            os.link(tmp, path)
        except FileExistsError:
            return False
        _fsync_dir(path.parent)
        return True
    finally:
        os.unlink(tmp)


def _fsync_dir(folder):
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover - a system without directory descriptors
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _save_front(run, folder, key):
    """The whole run to ``fronts/<key>`` (replacing a stale copy a crash left)."""
    from .runs import save_run

    dest = folder / "fronts" / key
    tmp = Path(tempfile.mkdtemp(dir=folder / "fronts", prefix=f".{key}."))
    try:
        save_run(run, tmp, overwrite=True)
        for f in tmp.iterdir():  # on disk before the row file says the run is done
            with open(f, "rb") as fh:
                os.fsync(fh.fileno())
        if dest.exists():
            shutil.rmtree(dest)
        os.replace(tmp, dest)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)


def _write(folder, result, study):
    """Store one finished run: its front folder, then its rows (which mark it done).
    Returns False if the run was already in the table (nothing written)."""
    rows_path = folder / "runs" / f"{result['key']}.csv"
    if rows_path.exists():
        return False
    _save_front(result["run"], folder, result["key"])
    return _publish(rows_path, _csv_text(result["rows"], study))


def _parse(row):
    out = dict(row)
    for c in _FLOATS:
        out[c] = float(row[c])
    for c in _INTS:
        out[c] = int(row[c])
    out["interrupted"] = row["interrupted"] == "True"
    return out


def read_table(folder, keys=None):
    """The rows of a study folder (the merge of ``runs/*.csv``), floats to the bit.

    Parameters
    ----------
    folder : str or pathlib.Path
        The study folder.
    keys : sequence of str, optional
        Order of the runs (e.g. a spec's grid); the folder's other runs follow, by key.

    Returns
    -------
    list of dict
        One per run and front solution, the columns of :data:`COLUMNS` (numbers parsed).
    """
    folder = Path(folder)
    files = {p.stem: p for p in sorted((folder / "runs").glob("*.csv"))}
    order = [k for k in (keys or []) if k in files] + sorted(set(files) - set(keys or []))
    rows = []
    for k in order:
        with open(files[k], newline="", encoding="utf-8") as f:
            rows.extend(_parse(r) for r in csv.DictReader(f))
    return rows


def _write_table(folder, keys):
    rows = read_table(folder, keys)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: (repr(r[c]) if c in _FLOATS else r[c]) for c in COLUMNS})
    dest = folder / "study.csv"
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".study.csv.", suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(buf.getvalue())
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, dest)
    return dest, len(rows)


def _prepare(folder, spec):
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ParameterError(f"--out {folder}: is a file; allowed is a new folder or a study's")
    if folder.is_dir() and any(folder.iterdir()) and not (folder / "runs").is_dir():
        raise ParameterError(
            f"--out {folder}: the folder is not empty and holds no study (no runs/); "
            "allowed is a new or empty folder, or a study's folder to resume"
        )
    try:
        for sub in ("runs", "fronts", "specs"):
            (folder / sub).mkdir(parents=True, exist_ok=True)
        text = json.dumps(spec, indent=1, sort_keys=True) + "\n"
        path = folder / "specs" / f"{hashlib.sha256(text.encode()).hexdigest()[:16]}.json"
        if not path.exists():
            _publish(path, text)
    except OSError as err:
        raise ParameterError(
            f"--out {folder}: {err.strerror or err}; allowed is a folder that can be written"
        ) from None
    return folder


# ======================================================================================
# The study
# ======================================================================================
def _line(i, n, point, result, elapsed):
    rows = result["rows"]
    f1 = [r["f1"] for r in rows]
    return (
        f"[{i}/{n}] {point['scheme']} seed {point['seed']} {point['objective']} "
        f"{point['reference']} {variation_label(point['variation'])} "
        f"{point['pop']}x{point['gen']}: {len(rows)} solution(s), f1 "
        f"{min(f1):.4g}-{max(f1):.4g} rad s (at {elapsed:.1f} s)"
    )


def run_study(spec, out, *, workers=None, scheduler=None, client=None, serial=False,
              progress=True, on_result=None):  # fmt: skip
    """Run a study's missing runs and write them to ``out`` as they finish.

    Parameters
    ----------
    spec : dict
        The grid (:func:`check_spec`).
    out : str or pathlib.Path
        The study folder (new, empty, or a study's: then only its missing runs are run).
    workers : int, optional
        Worker processes of the ``LocalCluster`` (one thread each); default the machine's
        CPU count.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``) instead of a local cluster.
    client : distributed.Client, optional
        A client to use as it is (the caller closes it).
    serial : bool
        Run the points one after the other in this process, without Dask (the reference
        the tests compare a distributed study with).
    progress : bool or callable
        One line per finished run on stderr (True), nothing (False), or a callable taking
        the line.
    on_result : callable, optional
        Called as ``on_result(result, client)`` after each run is written.

    Returns
    -------
    dict
        ``total`` (points), ``done_before`` (already in the table), ``computed`` (run
        now), ``failed`` (``(key, message)`` of runs that raised: not stored, run again
        next time), ``table`` (path of study.csv), ``rows`` (its row count).
    """
    spec = check_spec(spec)
    folder = _prepare(out, spec)
    points = grid(spec)
    code = code_fingerprint()
    keys = [point_key(p, code) for p in points]
    done = {p.stem for p in (folder / "runs").glob("*.csv")}
    todo = [(k, p) for k, p in zip(keys, points, strict=True) if k not in done]
    say = (lambda s: print(s, file=sys.stderr, flush=True)) if progress is True else (
        progress or (lambda s: None))  # fmt: skip
    say(f"study {spec['name']}: {len(points)} runs, {len(points) - len(todo)} already in "
        f"{folder}, {len(todo)} to run")  # fmt: skip
    computed = 0
    t_start = time.perf_counter()

    def store(result, point, cl):
        nonlocal computed
        if _write(folder, result, spec["name"]):
            computed += 1
            say(_line(len(points) - len(todo) + computed, len(points), point, result,
                      time.perf_counter() - t_start))  # fmt: skip
        for w in result["warnings"]:
            say(f"  warning ({result['key']}): {w}")
        if on_result is not None:
            on_result(result, cl)

    errors = []

    def failed(point, err):
        errors.append((point_key(point), f"{type(err).__name__}: {err}"))
        say(
            f"  run {point_key(point)} ({point['scheme']} seed {point['seed']} "
            f"{point['objective']} {point['reference']}) failed, not stored: {errors[-1][1]}"
        )

    try:
        if serial:
            for _, p in todo:
                try:
                    result = run_point(p)
                except (ValueError, ArithmeticError) as err:
                    failed(p, err)
                    continue
                store(result, p, None)
        elif todo:
            _run_distributed(todo, store, failed, workers, scheduler, client)
    finally:
        table, n_rows = _write_table(folder, keys)
    return {"total": len(points), "done_before": len(points) - len(todo), "computed": computed,
            "failed": errors, "table": table, "rows": n_rows}  # fmt: skip


def _run_point_on_one_core(point):
    """:func:`run_point` with numba's parallel batches on one thread: a study runs one
    tuning run per worker, so a run's batch must not spread over the cores the other
    workers use. Set in the task, not through ``NUMBA_NUM_THREADS``: a worker process that
    re-imports the caller's main module has imported numba before the nanny sets its
    environment. The results do not depend on it (a batch equals its rows run alone)."""
    import numba

    numba.set_num_threads(1)
    return run_point(point)


def _run_distributed(todo, store, failed, workers, scheduler, client):
    from distributed import Client, LocalCluster, as_completed

    own = []
    try:
        if client is None:
            if scheduler is not None:
                client = Client(scheduler)
            else:
                cluster = LocalCluster(
                    n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                    processes=True, dashboard_address=None, silence_logs=logging.ERROR,
                    env={"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
                )  # fmt: skip
                own.append(cluster)
                client = Client(cluster)
            own.insert(0, client)
        by_key = {}
        futures = []
        for k, p in todo:  # the run's key is the task's: one task per run, however resubmitted
            fut = client.submit(_run_point_on_one_core, copy.deepcopy(p), key=f"bldc-run-{k}",
                                pure=False)  # fmt: skip
            by_key[fut.key] = p
            futures.append(fut)
        for fut in as_completed(futures):
            p = by_key[fut.key]
            if fut.status == "error":  # this run's own error: the others go on
                failed(p, fut.exception())
            else:
                store(fut.result(), p, client)
            fut.release()
    finally:
        for o in own:
            o.close()
