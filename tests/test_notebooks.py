"""Every lecture notebook is a test: it runs top to bottom, its assert cells included.

Heavy cells are shrunk by ``BLDC_COURSE_TEST=1`` (see ``bldc_course._notebooks``). The
claims about converged NSGA-II fronts are asserted only in a full run (``if not QUICK``):
the notebooks that hold such claims run a second time in full, as ``make course`` runs
them (saved runs under ``notebooks/results`` are loaded when the model still reproduces
them, otherwise tuned again, about half a second each).
"""

import pytest

from bldc_course._notebooks import execute, notebook_sources

SOURCES = notebook_sources()
FULL_CLAIMS = [s for s in SOURCES if "if not QUICK" in s.read_text(encoding="utf-8")]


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
    assert not _errors(execute(source, quick=True))


@pytest.mark.parametrize("source", FULL_CLAIMS, ids=[s.stem for s in FULL_CLAIMS])
def test_notebook_full_run_claims_hold(source):
    assert not _errors(execute(source, quick=False))
