"""Every lecture notebook is a test: it runs top to bottom, its assert cells included.

Heavy cells are shrunk by ``BLDC_COURSE_TEST=1`` (see ``bldc_course._notebooks``). The
claims about converged NSGA-II fronts (and lecture 4's refined gains against the shipped
defaults) are asserted only in a full run (``if not QUICK``): the notebooks that hold such
claims run a second time in full, as ``make course`` runs them (each NSGA-II run of the
paper's budget takes one to three seconds, so the lectures tune their fronts live).

Running the notebooks must leave the checkout as it found it: they write only under
git-ignored folders. The last test compares ``git status`` (and the content of every file
it lists) with a snapshot taken before the first notebook ran.
"""

import pytest

from bldc_course._notebooks import changes, checkout_state, execute, notebook_sources

SOURCES = notebook_sources()
FULL_CLAIMS = [s for s in SOURCES if "if not QUICK" in s.read_text(encoding="utf-8")]
RAN = []  # notebooks executed in this session, for the final check


@pytest.fixture(scope="module", autouse=True)
def checkout_before():
    """The checkout's git state before the first notebook of this module runs."""
    return checkout_state()


def _run(source, quick):
    RAN.append((source.stem, quick))
    return execute(source, quick=quick)


def _errors(nb):
    return [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if o.get("output_type") == "error"
    ]


def test_there_are_lecture_notebooks():
    assert SOURCES, "no notebooks/NN_*.py found"
    assert FULL_CLAIMS, "no notebook asserts a full-run claim"


@pytest.mark.parametrize("source", SOURCES, ids=[s.stem for s in SOURCES])
def test_notebook_runs_and_its_claims_hold(source):
    assert not _errors(_run(source, quick=True))


@pytest.mark.parametrize("source", FULL_CLAIMS, ids=[s.stem for s in FULL_CLAIMS])
def test_notebook_full_run_claims_hold(source):
    assert not _errors(_run(source, quick=False))


def test_checkout_state_sees_what_a_run_writes(tmp_path):
    """The snapshot catches a tracked file rewritten (also one already modified) and a new
    file outside the ignored folders, and not a file under an ignored folder."""
    import shutil
    import subprocess

    if shutil.which("git") is None:
        pytest.skip("git is not installed")

    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / ".gitignore").write_text("results/\n")
    (tmp_path / "defaults.json").write_text("{}\n")
    (tmp_path / "edited.py").write_text("a = 1\n")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "start")
    (tmp_path / "edited.py").write_text("a = 2\n")  # modified before the run
    before = checkout_state(tmp_path)
    assert set(before) == {"edited.py"}
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "run.csv").write_text("1\n")  # ignored: allowed
    assert changes(before, checkout_state(tmp_path)) == []
    (tmp_path / "defaults.json").write_text('{"foc": 1}\n')
    (tmp_path / "edited.py").write_text("a = 3\n")
    (tmp_path / "figure.png").write_bytes(b"png")
    assert changes(before, checkout_state(tmp_path)) == ["defaults.json", "edited.py", "figure.png"]
    assert checkout_state(tmp_path.parent / "nowhere") is None


# keep last: pytest runs a module's tests in the order they are written
def test_the_notebooks_leave_the_checkout_as_they_found_it(checkout_before):
    if checkout_before is None:
        pytest.skip("not a git checkout (or no git): nothing to compare the run against")
    if not RAN:
        pytest.skip("no notebook ran in this session (deselected)")
    changed = changes(checkout_before, checkout_state())
    assert not changed, (
        f"running {RAN} changed files git tracks or does not ignore: {changed}; the course "
        "must write only under git-ignored folders (notebooks/results/, build/)"
    )
