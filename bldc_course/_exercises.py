"""Graded exercises: find them in the lectures, write the student edition, grade submissions.

Course tooling (not physics), built on otter-grader.  A lecture source ``notebooks/NN_*.py``
holds its exercises in otter's notebook format (raw ``# BEGIN QUESTION`` cells with ``name``
and ``points``, one code cell with ``# BEGIN SOLUTION`` / ``# END SOLUTION`` lines, the test
cells between raw ``# BEGIN TESTS`` / ``# END TESTS`` cells); :func:`questions` finds them.

:func:`build` converts each lecture that has questions with jupytext, adds otter's
ASSIGNMENT CONFIG cell and runs ``otter assign``: ``build/student/NN_name.ipynb`` (solutions
replaced by ``...``, the checks kept in its metadata, so ``grader.check("...")`` works in the
student's notebook) and ``build/autograder/NN_name.zip``.  A question scores its points only
when all its test cells pass (``all_or_nothing``).

:func:`grade` grades every ``NN_name*.ipynb`` of a folder with otter's local grader (no
Docker), in quick mode by default (``BLDC_COURSE_TEST=1``, what the checks are made for), and
returns the score table that ``python -m bldc_course._exercises grade DIR`` writes as CSV.
The saved runs of ``notebooks/results`` are copied next to each submission before it runs
(:class:`SavedRuns`), so grading reuses them and never writes into the checkout.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import runpy
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import yaml
from otter.plugins import AbstractOtterPlugin

from ._notebooks import NOTEBOOK_DIR, TEST_SWITCH, notebook_sources

__all__ = ["Question", "ExerciseError", "questions", "load_mistakes", "build", "grade"]

QUESTIONS = "bldc_questions.json"  # added to each autograder zip
MISTAKES_DIR = NOTEBOOK_DIR.parent / "tests" / "exercises"
_BLOCK = re.compile(r"#\s+(begin|end)\s+(question|tests|solution|prompt)\b", re.IGNORECASE)
_SOLUTION_LINE = re.compile(r"\s*# BEGIN SOLUTION\b")


class ExerciseError(ValueError):
    """A lecture's exercises, or a folder of submissions, that cannot be used (one line)."""


@dataclass(frozen=True)
class Question:
    """One exercise of a lecture: indices are into the jupytext-read notebook's cells."""

    name: str
    points: object  # as written in the BEGIN QUESTION cell (a number for a valid question)
    config: dict
    solutions: tuple[int, ...]  # code cells with a ``# BEGIN SOLUTION`` line
    tests: tuple[int, ...]  # code cells between BEGIN TESTS and END TESTS
    begin: int  # the BEGIN QUESTION cell


def _read(source: Path):
    import jupytext

    return jupytext.read(source)


def _boundary(cell):
    """``("begin"|"end", block)`` for an otter block boundary cell, else None."""
    m = cell.cell_type == "raw" and _BLOCK.match(cell.source.lstrip())
    return (m.group(1).lower(), m.group(2).lower()) if m else None


def questions(source: Path, nb=None) -> list[Question]:
    """The questions of one lecture, in order.

    Parameters
    ----------
    source : pathlib.Path
        The lecture's percent-format source (``NN_name.py``).
    nb : nbformat.NotebookNode, optional
        The source already read with jupytext (the indices refer to its cells).

    Raises
    ------
    ExerciseError
        On a block begun inside another, ended without a begin or never ended, or a
        question config that is not YAML ``key: value`` lines.
    """
    nb = _read(source) if nb is None else nb
    found, open_ = [], []  # open_: stack of open blocks
    q = None
    for i, cell in enumerate(nb.cells):
        b = _boundary(cell)
        where = f"{Path(source).name}, cell {i + 1}"
        if b and b[0] == "begin":
            if (b[1] == "question") != (not open_):
                top = open_[-1].upper() if open_ else "no"
                raise ExerciseError(f"{where}: BEGIN {b[1].upper()} inside {top} block")
            open_.append(b[1])
            if b[1] == "question":
                body = cell.source.split("\n", 1)[1] if "\n" in cell.source else ""
                try:
                    config = yaml.safe_load(body) or {}
                except yaml.YAMLError:
                    raise ExerciseError(f"{where}: the question's YAML does not parse") from None
                if not isinstance(config, dict):
                    raise ExerciseError(f"{where}: the question config must be 'key: value' lines")
                q = {"config": config, "solutions": [], "tests": [], "begin": i}
        elif b:
            if not open_ or open_[-1] != b[1]:
                top = open_[-1].upper() if open_ else "any"
                raise ExerciseError(f"{where}: END {b[1].upper()} does not close {top} block")
            open_.pop()
            if b[1] == "question":
                c = q["config"]
                sol, tests = tuple(q["solutions"]), tuple(q["tests"])
                found.append(
                    Question(str(c.get("name")), c.get("points"), c, sol, tests, q["begin"])
                )
        elif open_ and cell.cell_type == "code":
            if open_[-1] == "tests":
                q["tests"].append(i)
            elif any(_SOLUTION_LINE.match(line) for line in cell.source.splitlines()):
                q["solutions"].append(i)
    if open_:
        raise ExerciseError(f"{Path(source).name}: BEGIN {open_[-1].upper()} is never ended")
    return found


def load_mistakes(source: Path, folder: Path = MISTAKES_DIR) -> dict[str, list[str]]:
    """The recorded mistakes of lecture NN: ``MISTAKES`` of ``folder/mistakes_NN.py``.

    Parameters
    ----------
    source : pathlib.Path
        The lecture source; its first two characters are NN.
    folder : pathlib.Path
        Where the ``mistakes_NN.py`` files are (default ``tests/exercises``).

    Returns
    -------
    dict
        Question name -> list of code replacing the solution cell; {} without a file.
    """
    f = Path(folder) / f"mistakes_{Path(source).name[:2]}.py"
    return runpy.run_path(str(f)).get("MISTAKES", {}) if f.is_file() else {}


def _master(source: Path):
    """The lecture as otter's master notebook: config cell, solution blocks, all-or-nothing."""
    import nbformat

    nb = _read(source)
    qs = questions(source, nb)
    nb.metadata.pop("jupytext", None)  # a plain notebook for the student
    config = {
        "name": source.stem,
        "run_tests": False,  # the tests run each lecture's solutions and mistakes instead
        "init_cell": True,
        "check_all_cell": False,
        "export_cell": False,
        "tests": {"files": False, "ok_format": True},
        "generate": {"plugins": ["bldc_course._exercises.SavedRuns"]},
    }
    for q in qs:
        cfg = {**q.config}
        cfg.setdefault("all_or_nothing", True)
        nb.cells[q.begin].source = "# BEGIN QUESTION\n" + yaml.safe_dump(cfg, sort_keys=False)
    wrap = {i for q in qs for i in q.solutions}
    for i in wrap:  # the student sees ``my_x = ...`` for each answer the solution defines
        lines = nb.cells[i].source.splitlines()
        answers = _answers(nb.cells[i].source)
        if answers:  # else otter's prompt: ``...``
            lines = [re.sub(r"# BEGIN SOLUTION\b(?! NO PROMPT)", "# BEGIN SOLUTION NO PROMPT", x)
                     for x in lines]  # fmt: skip
        nb.cells[i].source = "\n".join(lines + [f"{n} = {n}  # SOLUTION" for n in answers])
    cells = [nbformat.v4.new_raw_cell("# ASSIGNMENT CONFIG\n" + yaml.safe_dump(config))]
    for i, cell in enumerate(nb.cells):
        if i in wrap:
            cells += [nbformat.v4.new_raw_cell("# BEGIN SOLUTION"), cell,
                      nbformat.v4.new_raw_cell("# END SOLUTION")]  # fmt: skip
        else:
            cells.append(cell)
    nb.cells = cells
    return nb, qs


def _answers(code: str) -> list[str]:
    """The global names ``my_*`` the code assigns or defines, in order."""
    import ast

    try:
        todo = [ast.parse(code)]
    except SyntaxError:  # IPython syntax: otter's plain ``...`` prompt then
        return []
    names = []
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.append((node.lineno, node.col_offset, node.name))  # its body is not global
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.append((node.lineno, node.col_offset, node.id))
        elif not isinstance(node, (ast.Lambda, ast.comprehension)):
            todo.extend(ast.iter_child_nodes(node))
    return list(dict.fromkeys(n for *_, n in sorted(names) if n.startswith("my_")))


def solution_lines(source: Path) -> list[str]:
    """The lines between a lecture's solution markers that no other cell of it shows.

    Stripped, non-blank: what must not appear in the student edition.
    """
    nb = _read(source)
    out = []
    qs = questions(source, nb)
    sol = {i for q in qs for i in q.solutions}
    shown = {x.strip() for i, c in enumerate(nb.cells) if i not in sol
             for x in c.source.splitlines()}  # fmt: skip
    for q in qs:
        for i in q.solutions:
            inside = False
            for line in nb.cells[i].source.splitlines():
                if line.strip().startswith("# END SOLUTION"):
                    inside = False
                elif inside and line.strip() and line.strip() not in shown:
                    out.append(line.strip())
                elif _SOLUTION_LINE.match(line):
                    inside = True
    return out


def build(out: Path = Path("build"), sources=None) -> list[str]:
    """Write ``out/student/NN_name.ipynb`` and ``out/autograder/NN_name.zip`` per lecture.

    Parameters
    ----------
    out : pathlib.Path
        Output folder (default ``build``).
    sources : list of pathlib.Path, optional
        Lecture sources (default every ``notebooks/NN_*.py``); those without questions
        are skipped.

    Returns
    -------
    list of str
        The names of the lectures built.

    Raises
    ------
    ExerciseError
        When ``otter assign`` fails, or a solution line survives in a student notebook.
    """
    import nbformat

    sources = notebook_sources() if sources is None else [Path(s) for s in sources]
    student, grader = Path(out) / "student", Path(out) / "autograder"
    built = []
    here = str(Path(__file__).resolve().parents[1])  # otter assign imports SavedRuns from here
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([here, os.environ.get("PYTHONPATH", "")])}
    for src in sources:
        nb, qs = _master(src)
        if not qs:
            continue
        with tempfile.TemporaryDirectory(prefix="bldc-assign-") as tmp:
            master, dist = Path(tmp) / f"{src.stem}.ipynb", Path(tmp) / "dist"
            nbformat.write(nb, master)
            cmd = [sys.executable, "-m", "otter", "assign", "--no-pdfs", str(master), str(dist)]
            r = subprocess.run(cmd, capture_output=True, text=True, env=env)
            if r.returncode:
                raise ExerciseError(f"otter assign failed on {src.name}: "
                                    + (r.stderr.strip().splitlines() or ["?"])[-1])  # fmt: skip
            text = (dist / "student" / master.name).read_text(encoding="utf-8")
            cells = nbformat.reads(text, as_version=4).cells
            shown = {x.strip() for c in cells for x in c.source.splitlines()}
            left = [s for s in solution_lines(src) if s in shown]
            if left:
                raise ExerciseError(f"{src.name}: the student edition shows a solution: {left[0]}")
            student.mkdir(parents=True, exist_ok=True)
            grader.mkdir(parents=True, exist_ok=True)
            (student / master.name).write_text(text, encoding="utf-8")
            zipped = grader / f"{src.stem}.zip"
            shutil.copyfile(next((dist / "autograder").glob("*.zip")), zipped)
            with zipfile.ZipFile(zipped, "a") as z:  # the questions in lecture order, for grade
                z.writestr(QUESTIONS, json.dumps({q.name: q.points for q in qs}))
        built.append(src.stem)
    return built


class SavedRuns(AbstractOtterPlugin):
    """otter plugin: copy ``notebooks/results`` (saved tuning runs) next to the submission."""

    def before_grading(self, config):
        """Runs in the grading folder, before the submission is executed."""
        saved = NOTEBOOK_DIR / "results"
        if saved.is_dir() and not Path("results").exists():
            shutil.copytree(saved, "results")


def grade(submissions: Path, autograder: Path = Path("build/autograder"), quick: bool = True):
    """Grade every ``NN_name*.ipynb`` of a folder with the autograder of its lecture.

    Parameters
    ----------
    submissions : pathlib.Path
        Folder of filled-in student notebooks, each named after its lecture (a name that
        starts with ``NN_name``).
    autograder : pathlib.Path
        Folder of the ``NN_name.zip`` that :func:`build` wrote.
    quick : bool
        Run the notebooks in quick mode (``BLDC_COURSE_TEST=1``), as the checks are made.

    Returns
    -------
    header : list of str
        ``submission, lecture, <question>..., total, max, error``.
    rows : list of dict
        One per submission: points per question, total, max; ``error`` says why a
        notebook could not be graded at all (its points are then 0).

    Raises
    ------
    ExerciseError
        When no autograder exists, the folder is missing or holds no notebook, or a
        notebook matches no lecture.
    """
    from otter.api import grade_submission

    zips = sorted(Path(autograder).glob("[0-9][0-9]_*.zip"))
    if not zips:
        raise ExerciseError(f"no autograder in {autograder}: run `make student` first")
    if not Path(submissions).is_dir():
        raise ExerciseError(f"SUBMISSIONS={submissions} is not a folder")
    files = sorted(Path(submissions).glob("*.ipynb"))
    if not files:
        raise ExerciseError(f"no .ipynb notebook in {submissions}")
    lecture = {}
    for f in files:
        match = [z for z in zips if f.name.startswith(z.stem)]
        if not match:
            names = ", ".join(z.stem for z in zips)
            raise ExerciseError(f"{f.name} matches no lecture: names start with one of {names}")
        lecture[f] = max(match, key=lambda z: len(z.stem))
    columns = {}  # question: points, in lecture order, per autograder
    for z in sorted(set(lecture.values())):
        try:
            with zipfile.ZipFile(z) as zf:
                columns[z.stem] = json.loads(zf.read(QUESTIONS))
        except (OSError, KeyError, ValueError, zipfile.BadZipFile):
            raise ExerciseError(f"{z} is not an autograder of `make student`") from None
    header = ["submission", "lecture", *[n for ns in columns.values() for n in ns],
              "total", "max", "error"]  # fmt: skip
    rows = []
    old = os.environ.get(TEST_SWITCH)
    os.environ[TEST_SWITCH] = "1" if quick else "0"
    os.environ.setdefault("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    try:
        for f in files:
            z = lecture[f]
            row = dict.fromkeys(header, "")
            row.update(submission=f.name, lecture=z.stem)
            try:
                res = grade_submission(str(f.resolve()), str(z.resolve()), quiet=True)
                err = res.catastrophic_error
            except Exception as e:  # a broken file must not stop the others
                res, err = None, e
            for n in columns[z.stem]:
                row[n] = res.get_score(n) if res is not None and err is None else 0.0
            row["total"] = sum(row[n] for n in columns[z.stem])
            row["max"] = float(sum(columns[z.stem].values()))
            row["error"] = "" if err is None else f"{type(err).__name__}: {err}".splitlines()[0]
            rows.append(row)
    finally:
        if old is None:
            os.environ.pop(TEST_SWITCH, None)
        else:
            os.environ[TEST_SWITCH] = old
    return header, rows


def _main(argv=None):
    ap = argparse.ArgumentParser(
        prog="python -m bldc_course._exercises", description="student edition and grading"
    )
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("student", help="write build/student and build/autograder")
    s.add_argument("--out", default="build")
    s.add_argument("--source", action="append", type=Path,
                   help="a lecture source (repeatable; default notebooks/NN_*.py)")  # fmt: skip
    g = sub.add_parser("grade", help="grade a folder of filled-in student notebooks")
    g.add_argument("submissions")
    g.add_argument("--autograder", default="build/autograder")
    g.add_argument("--csv", default="build/grades.csv")
    g.add_argument("--full", action="store_true", help="run the lectures in full, not quick")
    a = ap.parse_args(argv)
    try:
        if a.cmd == "student":
            built = build(Path(a.out), a.source)
            for name in built:
                print(f"{a.out}/student/{name}.ipynb, {a.out}/autograder/{name}.zip")
            if not built:
                print(f"no lecture in {NOTEBOOK_DIR} has exercises yet", file=sys.stderr)
            return
        header, rows = grade(Path(a.submissions), Path(a.autograder), quick=not a.full)
    except ExerciseError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    Path(a.csv).parent.mkdir(parents=True, exist_ok=True)
    with open(a.csv, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, header)
        w.writeheader()
        w.writerows(rows)
    for r in rows:
        print(f"{r['submission']}: {r['total']} / {r['max']} {r['error']}".rstrip())
    print(f"wrote {a.csv}")


if __name__ == "__main__":
    _main()
