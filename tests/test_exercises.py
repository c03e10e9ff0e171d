"""The graded exercises: well-formed, solutions pass, mistakes fail, the grader scores them.

For every lecture with questions: the questions are well formed (unique ``lNN_`` names,
one solution cell, test cells, points, recorded mistakes); ONE quick run of the lecture in
which, at each question, every recorded mistake replaces the solution and fails the test
cells, then the solution passes them; the student edition shows no solution line.

The grading itself (student edition scores zero on every exercise, a folder of three
notebooks gives the expected table) runs on the small fixture lecture of
``tests/exercises/fixture`` only, so that it does not depend on which lectures have landed.
"""

import csv
import json
import re
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import nbformat
import pytest
from nbclient.exceptions import CellExecutionError

with warnings.catch_warnings():  # otter 7.0.0 declares traits as traitlets deprecates
    warnings.simplefilter("ignore", DeprecationWarning)
    from bldc_course import _exercises as E
from bldc_course._notebooks import execute, notebook_sources

FIXTURE = Path(__file__).parent / "exercises" / "fixture" / "00_fixture.py"
SOURCES = notebook_sources()
WITH_QUESTIONS = [s for s in SOURCES if E.questions(s)]
IDS = [s.stem for s in WITH_QUESTIONS]


def problems(source, mistakes):
    """What is wrong with the questions of one lecture (an empty list when nothing is)."""
    nn = source.name[:2]
    out = []
    qs = E.questions(source)
    names = [q.name for q in qs]
    for q in qs:
        if not re.fullmatch(rf"l{nn}_[a-z0-9_]+", q.name):
            out.append(f"{q.name}: a name is l{nn}_snake_case in {source.name}")
        if len(q.solutions) != 1:
            out.append(f"{q.name}: {len(q.solutions)} solution cells, one is allowed")
        if not q.tests:
            out.append(f"{q.name}: no test cell")
        p = q.points
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not p > 0:
            out.append(f"{q.name}: points {p!r}, a number > 0 is needed")
        if not mistakes.get(q.name):
            out.append(f"{q.name}: no recorded mistake")
    out += [f"{n}: two questions of that name" for n in sorted(set(names)) if names.count(n) > 1]
    out += [f"{n}: a mistake for an unknown question" for n in mistakes if n not in names]
    return out


def otter_tests(source, build_dir):
    """The folder of otter's tests of a lecture (from its autograder, hidden ones included)."""
    tests = build_dir / "tests" / source.stem
    if not tests.is_dir():
        assert E.build(build_dir, [source]) == [source.stem]
        with zipfile.ZipFile(build_dir / "autograder" / f"{source.stem}.zip") as z:
            z.extractall(tests, [n for n in z.namelist() if n.startswith("tests/")])
    return tests / "tests"


HARNESS = """\
import os
from otter.test_files.ok_test import OKTestFile
os.chdir({cwd!r})
_bldc_outcomes = []
def _bldc_grade(name, code=None):
    if code is not None:
        try:
            exec(compile(code, f"<mistake for {{name}}>", "exec"), globals())
        except (NameError, SyntaxError) as e:  # a broken mistake tests nothing
            return f"does not run: {{type(e).__name__}}: {{e}}"
        except Exception as e:  # a mistake may raise, as a student's code would
            return f"{{type(e).__name__}}: {{e}}"
    t = OKTestFile.from_file(os.path.join({tests!r}, name + ".py"))
    t.run(globals())
    bad = [_bldc_why(r.message) for r in t.test_case_results if not r.passed]
    return bad[0] if bad else None
def _bldc_why(report):
    lines = [x.strip() for x in report.splitlines()]
    if "Failed example:" not in lines:
        return lines[-1]
    block = []
    for x in lines[lines.index("Failed example:") + 1 :]:
        if x.startswith(("Trying:", "****")):
            break
        block.append(x)
    if "Got:" in block:
        return "prints " + " ".join(block[block.index("Got:") + 1 :]).strip()
    return [x for x in block if x][-1]
"""


def run_with_mistakes(source, mistakes, tests, timeout=240):
    """Run the lecture once, quick; at each question grade each mistake, then the solution.

    Before the solution cell, each mistake runs in its place and otter's tests of the
    question (from ``tests``, as the grader runs them) are run on the notebook's namespace.
    Returns ``outcomes[(name, k)]``: the error of the k-th mistake's first failing test
    case (or of the mistake itself; "does not run: ..." for a NameError or SyntaxError
    there), None when it passed them all.  Then the solution and
    the test cells run as in the lecture, and otter's tests must pass after them: if not
    (a failing assert, a test cell that prints), ``CellExecutionError`` is raised.
    """
    nb = E._read(source)
    qs = E.questions(source, nb)
    cells = [nbformat.v4.new_code_cell(HARNESS.format(cwd=str(source.parent), tests=str(tests)))]
    for i, cell in enumerate(nb.cells):
        for q in qs:
            if i in q.solutions:
                for k, m in enumerate(mistakes.get(q.name, [])):
                    cells.append(nbformat.v4.new_code_cell(
                        f"_bldc_outcomes.append(({q.name!r}, {k}, _bldc_grade({q.name!r}, {m!r})))"
                    ))  # fmt: skip
        cells.append(cell)
        for q in qs:
            if q.tests and i == q.tests[-1]:
                cells.append(nbformat.v4.new_code_cell(
                    f"_r = _bldc_grade({q.name!r})\n"
                    f"assert _r is None, 'otter fails the solution of {q.name}: ' + _r"
                ))  # fmt: skip
    cells.append(nbformat.v4.new_code_cell("import json\nprint(json.dumps(_bldc_outcomes))"))
    nb.cells = cells
    run = tests.parent / f"{source.stem}-mistakes.ipynb"
    nbformat.write(nb, run)
    done = execute(run, quick=True, timeout=timeout)
    last = "".join(o.get("text", "") for o in done.cells[-1].outputs)
    return {(n, k): err for n, k, err in json.loads(last)}


def fill(student, answers):
    """A copy of a student notebook with the answer cells of ``answers`` (name: code) filled."""
    nb = nbformat.from_dict(json.loads(json.dumps(student)))
    answer = None
    for cell in nb.cells:
        if "otter_answer_cell" in cell.metadata.get("tags", []):
            answer = cell
        m = re.fullmatch(r'grader\.check\("(\w+)"\)', cell.source.strip())
        if m and answer is not None and m.group(1) in answers:
            answer.source = answers[m.group(1)]
    return nb


def solution_code(source, name):
    nb = E._read(source)
    (q,) = [q for q in E.questions(source, nb) if q.name == name]
    return nb.cells[q.solutions[0]].source


# -- the real lectures ------------------------------------------------------------------


@pytest.mark.parametrize("source", WITH_QUESTIONS, ids=IDS)
def test_lecture_questions_are_well_formed(source):
    assert not problems(source, E.load_mistakes(source))
    assert len(E.questions(source)) >= 2, "a lecture with exercises has at least two"


def test_question_names_are_unique_across_the_course():
    names = [q.name for s in SOURCES for q in E.questions(s)]
    assert len(names) == len(set(names)), sorted(n for n in names if names.count(n) > 1)


def test_every_mistakes_file_belongs_to_a_lecture():
    lectures = {s.name[:2]: s for s in SOURCES}
    for f in sorted(E.MISTAKES_DIR.glob("mistakes_*.py")):
        nn = f.stem.removeprefix("mistakes_")
        assert nn in lectures, f"{f.name}: no lecture notebooks/{nn}_*.py"
        names = {q.name for q in E.questions(lectures[nn])}
        unknown = set(E.load_mistakes(lectures[nn])) - names
        assert not unknown, f"{f.name} names questions lecture {nn} does not have: {unknown}"


def test_every_lecture_has_two_questions():
    assert len(SOURCES) == 8, [s.stem for s in SOURCES]
    assert {s.stem: len(E.questions(s)) for s in SOURCES} == {
        s.stem: max(2, len(E.questions(s))) for s in SOURCES
    }


@pytest.mark.parametrize("source", WITH_QUESTIONS, ids=IDS)
def test_mistakes_fail_and_solutions_pass(source, build_dir):
    mistakes = E.load_mistakes(source)
    outcomes = run_with_mistakes(source, mistakes, otter_tests(source, build_dir))
    assert len(outcomes) == sum(len(m) for m in mistakes.values())
    passed = [key for key, err in outcomes.items() if err is None]
    broken = {key: err for key, err in outcomes.items() if err and err.startswith("does not")}
    assert not broken, f"mistakes that do not run (they test nothing): {broken}"
    assert not passed, f"mistakes (question, index) that pass the checks: {passed}"


@pytest.mark.parametrize("source", WITH_QUESTIONS, ids=IDS)
def test_student_edition_shows_no_solution(source, build_dir):
    otter_tests(source, build_dir)  # builds it
    assert not list((build_dir / "student").glob("*.py")), "a .py source in the student edition"
    _assert_stripped(source, build_dir / "student" / (source.stem + ".ipynb"))


def _assert_stripped(source, student):
    text = student.read_text(encoding="utf-8")
    lines = E.solution_lines(source)
    assert lines, "no solution line to look for"
    cells = nbformat.reads(text, as_version=4).cells
    shown = {x.strip() for c in cells for x in c.source.splitlines()}
    assert not [line for line in lines if line in shown], "solution lines in the student edition"
    names = [q.name for q in E.questions(source)]
    checks = [c.source for c in cells if c.source.startswith("grader.check(")]
    assert checks == [f'grader.check("{n}")' for n in names]
    assert sorted(nbformat.reads(text, as_version=4).metadata.otter.tests) == sorted(names)


# -- the machinery, on the fixture lecture --------------------------------------------------


def test_fixture_questions_are_found_and_well_formed():
    qs = E.questions(FIXTURE)
    assert [(q.name, q.points, len(q.solutions), len(q.tests)) for q in qs] == [
        ("l00_back_emf", 1, 1, 1),
        ("l00_loaded_speed", 2, 1, 2),
    ]
    assert not problems(FIXTURE, E.load_mistakes(FIXTURE, FIXTURE.parent))


def test_problems_and_broken_blocks_are_reported(tmp_path):
    src = tmp_path / "07_broken.py"
    text = FIXTURE.read_text(encoding="utf-8")
    src.write_text(
        text.replace("l00_loaded_speed", "l00_back_emf").replace("points: 1", "points: 0")
    )
    found = problems(src, {"l00_nothing": ["x = 1"]})
    assert any("l07_snake_case" in p for p in found)
    assert any("points 0" in p for p in found)
    assert any("two questions" in p for p in found)
    assert any("no recorded mistake" in p for p in found)
    assert any("unknown question" in p for p in found)
    src.write_text(text.replace("# # END TESTS\n", "", 1))
    with pytest.raises(E.ExerciseError, match="END QUESTION does not close TESTS block"):
        E.questions(src)


def test_run_with_mistakes_reports_a_mistake_that_passes(build_dir):
    mistakes = E.load_mistakes(FIXTURE, FIXTURE.parent)
    solution = solution_code(FIXTURE, "l00_back_emf")
    mistakes["l00_back_emf"] = [*mistakes["l00_back_emf"], solution, "my_ke = u_l / 100.0"]
    outcomes = run_with_mistakes(FIXTURE, mistakes, otter_tests(FIXTURE, build_dir))
    assert [k for k, err in outcomes.items() if err is None] == [("l00_back_emf", 2)]
    assert outcomes[("l00_back_emf", 0)].startswith("AssertionError: a line-to-line flat top")
    assert outcomes[("l00_back_emf", 3)] == "does not run: NameError: name 'u_l' is not defined"
    assert len(outcomes) == 6


def test_run_with_mistakes_fails_a_check_that_prints(build_dir, tmp_path):
    """otter's doctest fails a test cell that shows a value; the run says so."""
    text = FIXTURE.read_text(encoding="utf-8")
    text = text[: text.index("# %% [raw]\n# # BEGIN QUESTION\n# name: l00_loaded_speed")]
    src = tmp_path / FIXTURE.name  # its first question only, with a test cell showing my_ke
    src.write_text(
        text.replace("# %% [raw]\n# # END TESTS", "# %%\nmy_ke\n\n# %% [raw]\n# # END TESTS")
    )
    assert [len(q.tests) for q in E.questions(src)] == [2]
    says = "otter fails the solution of l00_back_emf: prints 0.047"
    with pytest.raises(CellExecutionError, match=says):
        run_with_mistakes(src, {}, otter_tests(src, tmp_path))


def test_the_student_sees_the_answer_names_the_solution_sets():
    code = (
        "my_kp, my_ki = 1.0, 2.0\nfor my_pm in range(3):\n    _d = my_pm\n"
        "def my_f(x):\n    my_local = x\n    return x\nz = [my_q for my_q in ()]\n"
    )
    assert E._answers(code) == ["my_kp", "my_ki", "my_pm", "my_f"]


def test_saved_runs_are_copied_next_to_the_submission(tmp_path, monkeypatch):
    (tmp_path / "notebooks" / "results" / "quick-run").mkdir(parents=True)
    monkeypatch.setattr(E, "NOTEBOOK_DIR", tmp_path / "notebooks")
    (tmp_path / "submission").mkdir()
    monkeypatch.chdir(tmp_path / "submission")
    E.SavedRuns("x.ipynb", {}, None).before_grading(None)
    assert (tmp_path / "submission" / "results" / "quick-run").is_dir()


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    """One build folder for this module's student editions and autograders."""
    return tmp_path_factory.mktemp("build")


@pytest.fixture(scope="module")
def graded(build_dir):
    """The fixture's student edition, and a folder of three graded notebooks (CLI)."""
    out = build_dir
    otter_tests(FIXTURE, out)  # builds it
    student = nbformat.read(out / "student" / "00_fixture.ipynb", as_version=4)
    right = {n: solution_code(FIXTURE, n) for n in ("l00_back_emf", "l00_loaded_speed")}
    wrong = {**right, "l00_back_emf": E.load_mistakes(FIXTURE, FIXTURE.parent)["l00_back_emf"][0]}
    subs = out / "submissions"
    subs.mkdir()
    nbformat.write(fill(student, right), subs / "00_fixture-full.ipynb")
    nbformat.write(student, subs / "00_fixture-empty.ipynb")
    nbformat.write(fill(student, wrong), subs / "00_fixture-mistake.ipynb")
    csv_file = out / "grades.csv"
    r = subprocess.run(
        [sys.executable, "-m", "bldc_course._exercises", "grade", str(subs),
         "--autograder", str(out / "autograder"), "--csv", str(csv_file)],
        capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    with open(csv_file, newline="", encoding="utf-8") as f:
        return out, list(csv.DictReader(f))


def test_fixture_student_edition_is_stripped(graded):
    out, _ = graded
    assert (out / "autograder" / "00_fixture.zip").is_file()
    assert not list((out / "student").glob("*.py"))
    _assert_stripped(FIXTURE, out / "student" / "00_fixture.ipynb")
    cells = nbformat.read(out / "student" / "00_fixture.ipynb", as_version=4).cells
    answers = [c.source for c in cells if "otter_answer_cell" in c.metadata.get("tags", [])]
    assert answers == ["my_ke = ...", "my_speed = ..."]
    with pytest.raises(AssertionError, match="solution lines in the student edition"):
        _assert_stripped(FIXTURE, out / "submissions" / "00_fixture-full.ipynb")  # the search works


def test_student_edition_scores_zero_on_every_exercise(graded):
    _, rows = graded
    (empty,) = [r for r in rows if r["submission"] == "00_fixture-empty.ipynb"]
    assert {k: empty[k] for k in ("l00_back_emf", "l00_loaded_speed", "total", "max", "error")} == {
        "l00_back_emf": "0.0", "l00_loaded_speed": "0.0", "total": "0.0", "max": "3.0", "error": ""
    }  # fmt: skip


def test_a_folder_of_three_notebooks_gives_the_expected_table(graded):
    _, rows = graded
    table = [[r[k] for k in ("submission", "lecture", "l00_back_emf", "l00_loaded_speed",
                             "total", "max", "error")] for r in rows]  # fmt: skip
    assert table == [
        ["00_fixture-empty.ipynb", "00_fixture", "0.0", "0.0", "0.0", "3.0", ""],
        ["00_fixture-full.ipynb", "00_fixture", "1.0", "2.0", "3.0", "3.0", ""],
        ["00_fixture-mistake.ipynb", "00_fixture", "0.0", "2.0", "2.0", "3.0", ""],
    ]


def test_grade_refuses_a_folder_it_cannot_grade(graded, tmp_path):
    out, _ = graded
    (tmp_path / "subs").mkdir()
    nbformat.write(nbformat.v4.new_notebook(), tmp_path / "subs" / "99_no_lecture.ipynb")
    for folder, autograder, says in [
        (tmp_path / "nowhere", out / "autograder", "is not a folder"),
        (out / "autograder", out / "autograder", "no .ipynb notebook"),
        (tmp_path / "subs", tmp_path, "no autograder in"),
    ]:
        with pytest.raises(E.ExerciseError, match=says):
            E.grade(folder, autograder)
    cmd = [sys.executable, "-m", "bldc_course._exercises", "grade", str(tmp_path / "subs"),
           "--autograder", str(out / "autograder"), "--csv", str(tmp_path / "g.csv")]  # fmt: skip
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    said = r.stderr.strip()
    assert "\n" not in said, said
    # the autograder folder may hold the real lectures' too (built by the tests above)
    assert said.startswith("error: 99_no_lecture.ipynb matches no lecture: names start with ")
    assert "00_fixture" in said.split("one of ", 1)[1]
    assert not (tmp_path / "g.csv").exists()


def test_a_notebook_that_cannot_be_graded_scores_zero_with_the_reason(graded, tmp_path):
    out, _ = graded
    (tmp_path / "subs").mkdir()
    (tmp_path / "subs" / "00_fixture-broken.ipynb").write_text("not a notebook")
    cmd = [sys.executable, "-m", "bldc_course._exercises", "grade", str(tmp_path / "subs"),
           "--autograder", str(out / "autograder"), "--csv", str(tmp_path / "g.csv")]  # fmt: skip
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "g.csv", newline="", encoding="utf-8") as f:
        (row,) = list(csv.DictReader(f))
    assert [row[k] for k in ("l00_back_emf", "l00_loaded_speed", "total", "max")] == [
        "0.0", "0.0", "0.0", "3.0"
    ]  # fmt: skip
    assert row["error"], "no reason given"


def test_make_students_command_builds_in_a_fresh_process(tmp_path):
    """``make student`` runs this module as ``__main__``: otter must still find its plugin."""
    cmd = [sys.executable, "-m", "bldc_course._exercises", "student", "--out", str(tmp_path),
           "--source", str(FIXTURE)]  # fmt: skip
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert (tmp_path / "student" / "00_fixture.ipynb").is_file()
    assert (tmp_path / "autograder" / "00_fixture.zip").is_file()
