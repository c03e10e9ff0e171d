"""Every lecture notebook is a test: it runs top to bottom, its assert cells included.

Heavy cells are shrunk by ``BLDC_COURSE_TEST=1`` (see ``bldc_course._notebooks``).
"""

import pytest

from bldc_course._notebooks import execute, notebook_sources

SOURCES = notebook_sources()


def test_there_are_lecture_notebooks():
    assert SOURCES, "no notebooks/NN_*.py found"


@pytest.mark.parametrize("source", SOURCES, ids=[s.stem for s in SOURCES])
def test_notebook_runs_and_its_claims_hold(source):
    nb = execute(source, quick=True)
    errors = [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if o.get("output_type") == "error"
    ]
    assert not errors
