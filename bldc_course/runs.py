"""Saving and loading tuning runs: CSV + JSON a person can read, checked when loaded.

:func:`save_run` writes a :class:`~bldc_course.tuning.TuningRun` to a folder
(``pareto.csv``, ``history.csv``, ``populations.csv``, ``evaluations.csv``,
``settings.json``); :func:`load_run` reads it back and refuses, naming the file, anything
that does not fit together (a row deleted, a NaN, another schema, a binary file).
:func:`prepare_folder`, :func:`remove_created` and :func:`save_or_rescue` are the command
line's: a folder is checked before a run is made, and a run that cannot be saved where asked
is saved elsewhere (nothing saved is overwritten).
"""

from __future__ import annotations

import json
import math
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
    utc_now,
)

__all__ = ["save_run", "load_run", "prepare_folder", "remove_created", "save_or_rescue"]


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
