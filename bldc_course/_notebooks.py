"""Run the lecture notebooks headless: as tests (shrunk) or for the course build (full).

The percent-format ``notebooks/NN_*.py`` files are the source; they are converted with
jupytext in memory and executed with nbclient in a fresh kernel.  Under test the switch
``BLDC_COURSE_TEST=1`` shrinks the heavy cells while every code path still runs.

``python -m bldc_course._notebooks --html build`` runs every notebook in full and writes
``build/NN_name.html`` and ``build/index.html``.
"""

from __future__ import annotations

import argparse
import html
import os
import time
from pathlib import Path

__all__ = ["NOTEBOOK_DIR", "notebook_sources", "execute", "build_html"]

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
TEST_SWITCH = "BLDC_COURSE_TEST"


def notebook_sources(folder: Path = NOTEBOOK_DIR) -> list[Path]:
    """The lecture notebooks' percent-format sources, in lecture order."""
    return sorted(folder.glob("[0-9][0-9]_*.py"))


def execute(source: Path, quick: bool = True, timeout: int = 300):
    """Execute one notebook source in a fresh kernel; returns the executed notebook.

    Raises ``nbclient.exceptions.CellExecutionError`` (with the failing cell and its
    traceback) when a cell fails, including a failed ``assert`` of a lecture claim.
    """
    import jupytext
    import nbclient

    nb = jupytext.read(source)
    old = os.environ.get(TEST_SWITCH)
    os.environ[TEST_SWITCH] = "1" if quick else "0"
    os.environ.setdefault("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    try:
        client = nbclient.NotebookClient(
            nb,
            timeout=timeout,
            kernel_name="python3",
            resources={"metadata": {"path": str(source.parent)}},
        )
        client.execute()
    finally:
        if old is None:
            os.environ.pop(TEST_SWITCH, None)
        else:
            os.environ[TEST_SWITCH] = old
    return nb


def build_html(out: Path, quick: bool = False) -> list[tuple[str, float]]:
    """Run every notebook and write it as HTML under ``out`` with an index page."""
    from nbconvert import HTMLExporter

    out.mkdir(parents=True, exist_ok=True)
    exporter = HTMLExporter()
    done = []
    for src in notebook_sources():
        t0 = time.perf_counter()
        nb = execute(src, quick=quick)
        body, _ = exporter.from_notebook_node(nb)
        (out / (src.stem + ".html")).write_text(body, encoding="utf-8")
        done.append((src.stem, time.perf_counter() - t0))
        print(f"{src.stem}: {done[-1][1]:.1f} s", flush=True)
    items = "\n".join(
        f'<li><a href="{html.escape(n)}.html">{html.escape(n.replace("_", " "))}</a>'
        f" ({t:.0f} s)</li>"
        for n, t in done
    )
    (out / "index.html").write_text(
        "<!doctype html><html><head><meta charset='utf-8'><title>bldc_course</title></head>"
        "<body><h1>bldc_course: cascaded position control of a BLDC motor</h1>"
        f"<ol>{items}</ol></body></html>\n",
        encoding="utf-8",
    )
    return done


def _main():
    ap = argparse.ArgumentParser(description="run the lecture notebooks")
    ap.add_argument("--html", default="build", help="output folder (default build)")
    ap.add_argument("--quick", action="store_true", help="shrunk run, as under test")
    a = ap.parse_args()
    build_html(Path(a.html), quick=a.quick)


if __name__ == "__main__":
    _main()
