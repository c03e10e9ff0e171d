"""Saving and loading tuning runs: CSV + JSON a person can read, checked when loaded.

:func:`save_run` writes a :class:`~bldc_course.tuning.TuningRun` to a folder
(``pareto.csv``, ``history.csv``, ``populations.csv``, ``evaluations.csv``,
``settings.json``); :func:`load_run` reads it back and refuses, naming the file, anything
that does not fit together (a row deleted, a NaN, another schema, a binary file).
:func:`tune_or_load` is what the lectures call: a saved run of the same settings that the
current model still reproduces is loaded, otherwise the tuning runs and is saved in a new
folder (nothing saved is overwritten).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

from .pareto import hypervolume, population_front, update_archive
from .tuning import (
    MIN_POP,
    OBJECTIVES,
    VARIABLE_UNITS,
    VARIABLES,
    Generation,
    TuningRun,
    check_bounds,
    make_evaluator,
    tune,
    utc_now,
)

__all__ = ["save_run", "load_run", "tune_or_load", "REPRODUCE_RTOL", "prepare_folder",
           "remove_created", "save_or_rescue"]  # fmt: skip


def _fmt(v, integer):
    return str(int(v)) if integer else repr(float(v))


def _write_csv(path, header, columns, integer=()):
    """Write columns (1-D arrays of equal length) with exact float text (repr)."""
    n = len(columns[0]) if columns else 0
    lines = [",".join(header)]
    for r in range(n):
        lines.append(",".join(_fmt(col[r], j in integer) for j, col in enumerate(columns)))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


#: ``settings.json["format"]`` of the files :func:`save_run` writes.
_RUN_FORMAT = "bldc_course.tuning run, version 1"
_NOT_SAVED = "not a folder written by save_run?"


def _read_text(path, what):
    """The text of ``path``; a missing or binary file is refused naming it."""
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing ({_NOT_SAVED})")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(
            f"{path}: not a text file (binary data, e.g. a pickle); expected {what} as "
            "written by save_run"
        ) from None


def _read_csv(path, header, integer=()):
    """Read a file written by :func:`_write_csv` into an (n, k) float array.

    Refused (ValueError naming the file and line): a binary file, another header, a row
    with another number of fields, a field that is not a number, NaN or inf (save_run
    writes none), and a non-whole number in the columns ``integer``.
    """
    lines = _read_text(path, f"a CSV table with header {','.join(header)!r}").splitlines()
    expected = ",".join(header)
    if not lines or lines[0].strip() != expected:
        got = lines[0] if lines else "(empty file)"
        raise ValueError(f"{path}: header is {got!r}, expected {expected!r}")
    rows = []
    for i, ln in enumerate(lines[1:], start=2):
        if not ln.strip():
            continue
        row = ln.split(",")
        if len(row) != len(header):
            raise ValueError(f"{path}, line {i}: {len(row)} fields, expected {len(header)}")
        try:
            vals = [float(v) for v in row]
        except ValueError:
            raise ValueError(
                f"{path}, line {i}: {ln.strip()!r} holds a field that is not a number; "
                f"expected {len(header)} numbers ({expected})"
            ) from None
        for j, v in enumerate(vals):
            if not math.isfinite(v):
                raise ValueError(
                    f"{path}, line {i}: {header[j]} = {row[j].strip()}; expected finite "
                    "numbers (save_run writes no NaN or inf)"
                )
            if j in integer and v != int(v):
                raise ValueError(
                    f"{path}, line {i}: {header[j]} = {row[j].strip()}; expected a whole number"
                )
        rows.append(vals)
    return np.array(rows, dtype=float).reshape(-1, len(header))


def _read_settings(path):
    """``settings.json`` as a dict, checked for what :func:`load_run` needs."""
    what = "the JSON settings of a run"
    try:
        meta = json.loads(_read_text(path, what))
    except json.JSONDecodeError as err:
        raise ValueError(
            f"{path}: not valid JSON ({err.msg}, line {err.lineno} column {err.colno}); "
            f"expected {what} as written by save_run"
        ) from None
    if not isinstance(meta, dict) or meta.get("format") != _RUN_FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise ValueError(
            f"{path}: format is {got!r}; expected {_RUN_FORMAT!r} ({what}, {_NOT_SAVED})"
        )
    missing = [k for k in ("settings", "bounds", "ref_point") if k not in meta]
    if missing:
        raise ValueError(
            f"{path}: no {', '.join(repr(k) for k in missing)}; expected the keys 'settings', "
            "'bounds' and 'ref_point' of a run written by save_run"
        )
    if not isinstance(meta["settings"], dict):
        raise ValueError(f"{path}: 'settings' is {meta['settings']!r}; expected a JSON object")
    b = meta["bounds"]
    try:
        bounds = check_bounds((b["xl"], b["xu"]))
    except (TypeError, KeyError, ValueError) as err:
        why = f"no {err}" if isinstance(err, KeyError) else str(err)
        raise ValueError(
            f"{path}: 'bounds' is not a search box ({why}); expected {{'xl': [kp, ki, kd], "
            "'xu': [kp, ki, kd]}, finite, xl < xu"
        ) from None
    try:
        ref = np.array([float(v) for v in meta["ref_point"]], dtype=float)
    except (TypeError, ValueError):
        ref = None
    if (
        ref is None
        or ref.shape != (2,)
        or (not np.all(np.isfinite(ref)) and not np.all(np.isnan(ref)))
    ):
        raise ValueError(
            f"{path}: 'ref_point' = {meta['ref_point']!r}; expected 2 finite numbers "
            "[f1 (rad s), f2 (-)] (or 2 NaN for a run without a feasible candidate)"
        )
    s = meta["settings"]
    for key, lo in (("pop_size", MIN_POP), ("n_gen", 1), ("n_gen_done", 1)):
        whole = isinstance(s.get(key), int) and not isinstance(s.get(key), bool)
        if key in s and not (whole and s[key] >= lo):
            raise ValueError(
                f"{path}: settings {key} = {s[key]!r}; expected a whole number >= {lo}"
            )
    return meta, bounds, ref


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else repr(v)  # JSON has no NaN/inf
    if obj is None or isinstance(obj, str):
        return obj
    return repr(obj)


def _check_folder(folder, overwrite):
    """Refuse a destination that is a file, or a non-empty folder without ``overwrite``."""
    if folder.exists() and not folder.is_dir():
        raise FileExistsError(
            f"{folder} exists and is a file, not a folder: choose a new or empty folder"
        )
    if folder.is_dir() and any(folder.iterdir()) and not overwrite:
        raise FileExistsError(
            f"{folder} exists and is not empty; refusing to overwrite it. Pass "
            "overwrite=True to replace its files, or choose another folder."
        )


def prepare_folder(folder, overwrite=False):
    """Make sure :func:`save_run` can write to ``folder``, before a run is made.

    The checks of :func:`save_run`, then the folder is created (with its parents) and a
    temporary file is written in it and removed, so that a folder that cannot be made or
    written is refused before the first generation, not after the last.

    Parameters
    ----------
    folder : str or pathlib.Path
        The destination.
    overwrite : bool
        As :func:`save_run`.

    Returns
    -------
    pathlib.Path or None
        The topmost folder this call created (to remove it again if no run is saved
        after all, see :func:`remove_created`), or None if ``folder`` existed.

    Raises
    ------
    OSError
        ``FileExistsError`` as :func:`save_run`; another ``OSError`` (``strerror`` saying
        what failed and why, ``filename`` the folder) if it cannot be created or written.
    """

    folder = Path(folder)
    _check_folder(folder, overwrite)
    top = None
    for p in [folder, *folder.parents]:
        if p.exists():
            break
        top = p
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise type(err)(
            err.errno, f"cannot create the folder ({err.strerror or err})", str(folder)
        ) from None
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".write-test-") as fh:
            fh.write(b"bldc_course")
            fh.flush()
    except OSError as err:
        remove_created(folder, top)
        raise type(err)(
            err.errno, f"cannot write in the folder ({err.strerror or err})", str(folder)
        ) from None
    return top


def remove_created(folder, top):
    """Remove the empty folders from ``folder`` up to ``top`` (made by prepare_folder)."""
    if top is None:
        return
    folder, top = Path(folder), Path(top)
    for p in [folder, *folder.parents]:
        try:
            p.rmdir()  # only if empty
        except OSError:
            return
        if p == top:
            return


def save_or_rescue(run, folder, overwrite=False):
    """:func:`save_run` of ``run`` into ``folder`` (``overwrite`` as there), and if that
    fails for any reason, into a new temporary folder.

    Returns
    -------
    tuple
        ``(path, error)``: the folder the run was saved to and None, or the rescue folder
        (``bldc_course-unsaved-run-*`` in the system's temporary folder) and the error of
        the first attempt. ``path`` is None if the rescue failed as well.
    """

    try:
        return save_run(run, folder, overwrite=overwrite), None
    except (OSError, ValueError) as err:
        first = err
    try:
        rescue = Path(tempfile.mkdtemp(prefix="bldc_course-unsaved-run-"))
        return save_run(run, rescue), first
    except (OSError, ValueError):
        return None, first


def save_run(run, folder, overwrite=False, figures=None, dpi=150):
    """Write a run to ``folder``: CSV tables, ``settings.json`` and optional PNG figures.

    Files (floats written with ``repr``, so they read back to the bit):

    * ``pareto.csv``: header ``kp,ki,kd,iae,thd``, one row per solution of the final front,
      sorted by f1 (kp 1/s, ki 1/s^2, kd -, iae rad s, thd -).
    * ``history.csv``: ``generation,n_eval,hv_population,hv_archive`` (hypervolumes rad s).
    * ``populations.csv``: ``generation,kp,ki,kd,iae,thd,g``, the survivors of every
      generation (``g`` = +1 failed, -1 feasible).
    * ``evaluations.csv``: ``generation,kp,ki,kd,iae,thd,failed``, every evaluated
      candidate in evaluation order (from which :func:`load_run` rebuilds the archives).
    * ``settings.json``: settings, seed, bounds, reference point, package versions, the
      run's date and the save date, the number of evaluations and of front solutions,
      and whether the run was interrupted (a partial run); written last.
    * ``<name>.png`` for each entry of ``figures``, via ``fig.savefig``.

    Parameters
    ----------
    run : TuningRun
        The run to save.
    folder : str or pathlib.Path
        Destination folder, created if missing.
    overwrite : bool
        Replace the files in an existing non-empty folder (default False: refuse).
    figures : dict, optional
        ``{name: figure}`` of matplotlib figures (anything with ``savefig``); ``name``
        becomes the file name ``name.png`` and may not contain a path separator.
    dpi : float
        Resolution of the PNG files (dots per inch).

    Returns
    -------
    pathlib.Path
        The folder.

    Raises
    ------
    FileExistsError
        If ``folder`` exists, is not empty and ``overwrite`` is False, or is a file.
    ValueError
        On a bad figure name or an object without ``savefig``.
    OSError
        If the folder cannot be created or written.
    """
    if not isinstance(run, TuningRun):
        raise ValueError(f"run is {type(run).__name__}: must be a TuningRun")
    folder = Path(folder)
    _check_folder(folder, overwrite)
    figures = {} if figures is None else dict(figures)
    for name, fig in figures.items():
        if (
            not isinstance(name, str)
            or not name
            or "/" in name
            or "\\" in name
            or name
            in (
                ".",
                "..",
            )
        ):
            raise ValueError(f"figures: name {name!r} must be a plain file name (no folders)")
        if not hasattr(fig, "savefig"):
            raise ValueError(f"figures[{name!r}] has no savefig method: must be a figure")
    folder.mkdir(parents=True, exist_ok=True)

    header_xf = list(VARIABLES) + list(OBJECTIVES)
    _write_csv(
        folder / "pareto.csv",
        header_xf,
        [run.X[:, 0], run.X[:, 1], run.X[:, 2], run.F[:, 0], run.F[:, 1]],
    )
    _write_csv(
        folder / "history.csv",
        ["generation", "n_eval", "hv_population", "hv_archive"],
        [run.generations, run.n_evals, run.hv_population, run.hv_archive],
        integer=(0, 1),
    )
    gens = [np.full(len(g.X), g.generation) for g in run.history]
    P = np.vstack([g.X for g in run.history]) if run.history else np.zeros((0, 3))
    PF = np.vstack([g.F for g in run.history]) if run.history else np.zeros((0, 2))
    PG = np.concatenate([g.G for g in run.history]) if run.history else np.zeros(0)
    _write_csv(
        folder / "populations.csv",
        ["generation"] + header_xf + ["g"],
        [np.concatenate(gens) if gens else np.zeros(0), *P.T, *PF.T, PG],
        integer=(0,),
    )
    _write_csv(
        folder / "evaluations.csv",
        ["generation"] + header_xf + ["failed"],
        [run.eval_generation, *run.eval_X.T, *run.eval_F.T, run.eval_failed.astype(int)],
        integer=(0, 6),
    )
    xl, xu = run.bounds
    meta = {
        "format": _RUN_FORMAT,
        "settings": run.settings,
        "seed": run.seed,
        "bounds": {
            "variables": list(VARIABLES),
            "units": list(VARIABLE_UNITS),
            "xl": np.asarray(xl, dtype=float),
            "xu": np.asarray(xu, dtype=float),
        },
        "ref_point": np.asarray(run.ref_point, dtype=float),
        "versions": run.versions,
        "date": run.date,
        "saved": utc_now(),
        "n_eval": run.n_eval,
        "n_pareto": int(len(run.F)),
        "interrupted": bool(run.interrupted),
        "figures": sorted(f"{name}.png" for name in figures),
    }
    (folder / "settings.json").write_text(
        json.dumps(_jsonable(meta), indent=2) + "\n", encoding="utf-8"
    )
    for name, fig in figures.items():
        fig.savefig(folder / f"{name}.png", dpi=dpi)
    return folder


def load_run(folder):
    """Read a run written by :func:`save_run` back into a :class:`TuningRun`.

    The front, the populations, the evaluations and the hypervolumes are read as saved
    (to the bit); each generation's front and archive are rebuilt from them by the same
    code :func:`tune` uses, so plots of the front and the history need no re-run.

    The files are checked against each other, so an edited, truncated or foreign file
    is refused rather than loaded as a different run: every number finite; the
    generations of ``history.csv`` 1, 2, ... and as many as ``settings.json`` says
    (``n_gen_done``, and ``n_gen`` unless interrupted or stopped early by pymoo); its
    evaluation counts those of ``evaluations.csv``; ``pareto.csv`` the front of the last
    generation of ``populations.csv``, row for row (and as many rows as ``settings.json``
    records); and each generation's hypervolumes those of its rebuilt front and archive.

    A partial run (:func:`tune` interrupted) loads with ``interrupted = True`` and a
    ``RuntimeWarning`` saying how many generations it holds.

    Parameters
    ----------
    folder : str or pathlib.Path
        A folder written by :func:`save_run`.

    Returns
    -------
    TuningRun
        The run.

    Raises
    ------
    FileNotFoundError
        If the folder or one of its files is missing.
    ValueError
        If a file is not what :func:`save_run` writes or disagrees with the others; the
        message names the file, what is wrong and what was expected.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such folder")
    meta_path = folder / "settings.json"
    meta, bounds, ref = _read_settings(meta_path)
    settings = meta["settings"]
    header_xf = list(VARIABLES) + list(OBJECTIVES)
    front_path, hist_path = folder / "pareto.csv", folder / "history.csv"
    pops_path, evals_path = folder / "populations.csv", folder / "evaluations.csv"
    front = _read_csv(front_path, header_xf)
    hist = _read_csv(
        hist_path, ["generation", "n_eval", "hv_population", "hv_archive"], integer=(0, 1)
    )
    pops = _read_csv(pops_path, ["generation"] + header_xf + ["g"], integer=(0,))
    evals = _read_csv(evals_path, ["generation"] + header_xf + ["failed"], integer=(0, 6))

    # --- the files against each other -------------------------------------------------
    n_hist = len(hist)
    gens = hist[:, 0].astype(int)
    if n_hist == 0 or not np.array_equal(gens, np.arange(1, n_hist + 1)):
        raise ValueError(
            f"{hist_path}: generations {gens.tolist()[:10]}{'...' if n_hist > 10 else ''}; "
            "expected 1, 2, 3, ... in order, at least one"
        )
    interrupted = bool(meta.get("interrupted", settings.get("interrupted", False)))
    n_gen, n_done = settings.get("n_gen"), settings.get("n_gen_done")
    if n_done is not None and n_done != n_hist:
        raise ValueError(
            f"{meta_path}: n_gen_done = {n_done}, but {hist_path.name} holds {n_hist} "
            "generations; expected the same number"
        )
    # fewer generations than asked for: interrupted, or pymoo found no new candidate (runs
    # saved before these were recorded say neither)
    short_ok = interrupted or settings.get("stopped_early", "interrupted" not in settings)
    if n_gen is not None and (n_hist > n_gen or (n_hist < n_gen and not short_ok)):
        raise ValueError(
            f"{meta_path}: n_gen = {n_gen}{'' if short_ok else ' (a finished run)'}, but "
            f"{hist_path.name} holds {n_hist} generations; expected "
            + ("at most n_gen" if short_ok else "n_gen")
        )
    if not np.all(np.isin(evals[:, 6], (0.0, 1.0))):
        raise ValueError(f"{evals_path}: 'failed' other than 0 and 1; expected 0 or 1")
    if not np.all(np.isin(pops[:, 6], (-1.0, 1.0))):
        raise ValueError(f"{pops_path}: 'g' other than -1 and +1; expected -1 or +1")
    eval_gen = evals[:, 0].astype(int)
    if np.any(np.diff(eval_gen) < 0) or np.any((eval_gen < 1) | (eval_gen > n_hist)):
        raise ValueError(
            f"{evals_path}: generations not in 1..{n_hist} in order; expected the "
            f"generations of {hist_path.name}, in evaluation order"
        )
    counts = np.cumsum(np.bincount(eval_gen, minlength=n_hist + 1)[1:])
    if not np.array_equal(counts, hist[:, 1].astype(int)):
        raise ValueError(
            f"{evals_path}: {counts.tolist()[-1] if n_hist else 0} evaluations, "
            f"{counts.tolist()} after each generation, but {hist_path.name} counts "
            f"{hist[:, 1].astype(int).tolist()}; expected the same (a row deleted or added?)"
        )
    if "n_eval" in meta and meta["n_eval"] != len(evals):
        raise ValueError(
            f"{meta_path}: n_eval = {meta['n_eval']!r}, but {evals_path.name} holds "
            f"{len(evals)} evaluations; expected the same number"
        )
    pop_gen = pops[:, 0].astype(int)
    empty = np.setdiff1d(gens, pop_gen)
    if empty.size or np.any((pop_gen < 1) | (pop_gen > n_hist)):
        raise ValueError(
            f"{pops_path}: generations {np.unique(pop_gen).tolist()[:10]}; expected a "
            f"population for each of the {n_hist} generations of {hist_path.name}"
        )

    eval_X, eval_F = evals[:, 1:4], evals[:, 4:6]
    eval_failed = evals[:, 6].astype(bool)
    history = []
    AX, AF = np.zeros((0, 3)), np.zeros((0, 2))
    has_ref = bool(np.all(np.isfinite(ref)))
    for gen, n_eval, hv_p, hv_a in hist:
        gen = int(gen)
        new = (eval_gen == gen) & ~eval_failed
        AX, AF = update_archive(AX, AF, eval_X[new], eval_F[new])
        rows = pops[pop_gen == gen]
        X, F, G = rows[:, 1:4], rows[:, 4:6], rows[:, 6]
        g = Generation(
            generation=gen,
            n_eval=int(n_eval),
            X=X,
            F=F,
            G=G,
            front=population_front(X, F, G),
            archive_X=AX,
            archive_F=AF,
            hv_population=float(hv_p),
            hv_archive=float(hv_a),
        )
        for name, hv, pts in (
            ("hv_population", g.hv_population, F[g.front]),
            ("hv_archive", g.hv_archive, AF),
        ):
            want = hypervolume(pts, ref) if has_ref else 0.0
            if hv != want:
                raise ValueError(
                    f"{hist_path}, generation {gen}: {name} = {hv!r}, but the saved "
                    f"{'population' if name == 'hv_population' else 'evaluations'} give "
                    f"{want!r}; expected the same (a file edited?)"
                )
        history.append(g)
    last = history[-1]
    want = np.hstack([last.X[last.front], last.F[last.front]])
    n_pareto = meta.get("n_pareto", len(front))
    if n_pareto != len(front):
        raise ValueError(
            f"{front_path}: {len(front)} solutions, but settings.json records {n_pareto!r}; "
            "expected the same number (a row deleted or added?)"
        )
    if len(front) != len(want):
        raise ValueError(
            f"{front_path}: {len(front)} solutions, but the last generation of "
            f"{pops_path.name} has a front of {len(want)}; expected the same solutions, row "
            "for row (a row deleted or added?)"
        )
    for i in np.flatnonzero(~np.all(front == want, axis=1))[:1]:
        raise ValueError(
            f"{front_path}, line {i + 2}: {front[i].tolist()}, but solution {i + 1} of the "
            f"last generation's front in {pops_path.name} is {want[i].tolist()}; expected "
            "the same solutions, row for row (a value edited?)"
        )
    if interrupted:
        warnings.warn(
            f"load_run: {folder} holds an interrupted run: {n_hist} of {n_gen} generations "
            "(run.interrupted is True)",
            RuntimeWarning,
            stacklevel=2,
        )
    return TuningRun(
        X=front[:, :3],
        F=front[:, 3:],
        archive_X=AX,
        archive_F=AF,
        history=history,
        eval_generation=eval_gen,
        eval_X=eval_X,
        eval_F=eval_F,
        eval_failed=eval_failed,
        bounds=bounds,
        ref_point=ref,
        settings=settings,
        seed=meta.get("seed"),
        versions=meta.get("versions", {}),
        date=meta.get("date", ""),
        interrupted=interrupted,
    )


#: Relative tolerance to which a saved run's objectives must re-simulate for it to count as
#: this model's run (:func:`tune_or_load`, and the lectures' re-simulation checks): the
#: same code reproduces a run to the bit. Round-off is not a safe margin: the event-driven
#: closed loop amplifies it, and reordering a few multiplications in the kernel moved f1
#: by up to 5e-7 and f2 by up to 2e-6 (relative) on a saved front. So any change of the
#: arithmetic tunes again (into a new folder; nothing saved is overwritten).
REPRODUCE_RTOL = 1e-12


def tune_or_load(name, scheme, *, results, pop_size=10, n_gen=30, seed=0, prefix="",
                 **simulate_kwargs):  # fmt: skip
    """Tune (and save) or load a saved run with the same settings; never overwrite one.

    A saved run under ``results/<prefix><name>`` (or a ``-vN`` sibling) is loaded when its
    population, generations, seed, evaluator and bounds match and its two boundary
    solutions still simulate to the saved objectives (the model has not changed since);
    otherwise the run is made and saved to the first free folder name.

    A saved partial run (interrupted) is never reused, and a folder that does not load
    (:func:`load_run` refuses it) is left as it is with a ``RuntimeWarning``. The new
    folder is created and test-written before the tuning starts, so an unwritable
    ``results`` is refused at once; if saving still fails at the end, the run is saved to
    a new ``bldc_course-unsaved-run-*`` folder in the system's temporary folder instead
    (``RuntimeWarning`` naming it; ``info["folder"]`` is where it went, None if nowhere).
    Ctrl-C during the tuning saves the generations finished so far as a partial run and
    raises ``KeyboardInterrupt`` naming its folder.

    Parameters
    ----------
    name : str
        Folder name of the run under ``results``.
    scheme : str
        ``"six-step"`` or ``"foc"``.
    results : pathlib.Path
        Folder that holds the saved runs.
    pop_size, n_gen, seed : int
        NSGA-II settings (see :func:`tune`).
    prefix : str
        Prefix of the folder name (the notebooks use ``"quick-"`` under test).
    **simulate_kwargs
        Passed to :func:`make_evaluator` (motor, trajectory, ...).

    Returns
    -------
    tuple
        The :class:`TuningRun` and a dict: ``folder``, ``seconds`` (wall time of the
        tuning as measured when it ran, s) and ``loaded`` (bool).

    Raises
    ------
    OSError
        If the folder for a new run cannot be created or written (before tuning).
    KeyboardInterrupt
        On Ctrl-C, after the partial run is saved.
    """
    import json
    import time
    from pathlib import Path

    from .defaults import default_position_bounds

    results = Path(results)
    evaluator = make_evaluator(scheme, **simulate_kwargs)
    box = default_position_bounds(scheme, simulate_kwargs.get("motor"))
    want = (pop_size, n_gen, seed, evaluator.description)
    base = results / (prefix + name)
    for folder in [base] + sorted(results.glob(base.name + "-v*")):
        if not (folder / "settings.json").is_file():
            continue
        try:
            with warnings.catch_warnings():  # a partial run is skipped below anyway
                warnings.filterwarnings("ignore", "load_run: ", RuntimeWarning)
                run = load_run(folder)
        except (OSError, ValueError) as err:
            warnings.warn(
                f"tune_or_load: {folder} does not load, so it is left as it is and not used: {err}",
                RuntimeWarning,
                stacklevel=2,
            )
            continue
        s = run.settings
        same = (s.get("pop_size"), s.get("n_gen"), run.seed, s.get("evaluator")) == want
        if run.interrupted or not same:
            continue
        if not np.allclose(np.array(run.bounds), np.array(box.as_arrays())):
            continue
        # is the saved front still this model's front? (its ends; a run where every
        # candidate failed has no front: its first and last evaluations then)
        Xc, Fc = (run.X, run.F) if len(run.X) else (run.eval_X, run.eval_F)
        ends = [0, len(Xc) - 1]
        f1, f2, _ = evaluator(Xc[ends])  # (a batch, as in the tuning: same kernel path)
        if np.allclose(np.column_stack([f1, f2]), Fc[ends], rtol=REPRODUCE_RTOL, atol=0.0):
            try:
                sec = json.loads((folder / "timing.json").read_text())["seconds"]
            except (OSError, ValueError, KeyError, TypeError):
                sec = None
            return run, {"folder": folder, "seconds": sec, "loaded": True}
    folder, k = base, 2
    while folder.exists():  # a different or stale run lives there: keep it, use a new name
        folder, k = base.with_name(f"{base.name}-v{k}"), k + 1
    top = prepare_folder(folder)  # an unwritable results folder is refused now, not after
    try:
        evaluator(np.vstack(box.as_arrays()).mean(axis=0, keepdims=True).repeat(2, axis=0))
        t0 = time.perf_counter()  # timed after that warm-up (compilation, caches)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", "tune: interrupted", RuntimeWarning)
            run = tune(evaluator, box, pop_size=pop_size, n_gen=n_gen, seed=seed, progress=False)
        sec = time.perf_counter() - t0
    except BaseException:
        remove_created(folder, top)  # no run: no empty folder left behind
        raise
    saved, err = save_or_rescue(run, folder)  # overwrite=False: never replaces a run
    if run.interrupted:
        done = run.settings["n_gen_done"]
        raise KeyboardInterrupt(
            f"tune_or_load: interrupted after {done} of {n_gen} generations; the partial run "
            + (f"was saved to {saved}" if saved else f"could not be saved ({err})")
        )
    if err is not None:
        warnings.warn(
            f"tune_or_load: could not save the run to {folder} ({err}); "
            + (f"it was saved to {saved} instead" if saved else "it is only in memory"),
            RuntimeWarning,
            stacklevel=2,
        )
    if saved is not None:
        timing = {"seconds": sec, "cpu_count": os.cpu_count()}
        try:
            (saved / "timing.json").write_text(json.dumps(timing))
        except OSError:
            pass  # the run is saved; only its timing is not
    return run, {"folder": saved, "seconds": sec, "loaded": False}
