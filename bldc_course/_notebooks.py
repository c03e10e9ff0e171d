"""Run the lecture notebooks headless: as tests (shrunk) or for the course build (full).

The percent-format ``notebooks/NN_*.py`` files are the source; they are converted with
jupytext in memory and executed with nbclient in a fresh kernel.  Under test the switch
``BLDC_COURSE_TEST=1`` shrinks the heavy cells while every code path still runs.

``python -m bldc_course._notebooks --html build`` runs every notebook in full and writes
``build/NN_name.html`` and ``build/index.html``.

Running the course writes only under git-ignored folders (``build/``, ``notebooks/results/``,
caches): :func:`checkout_state` is what git sees changed in the checkout, and the build
fails when running the notebooks changed it (the notebook tests check the same).
"""

from __future__ import annotations

import argparse
import hashlib
import html
import os
import subprocess
import sys
import time
from pathlib import Path

__all__ = ["NOTEBOOK_DIR", "notebook_sources", "execute", "build_html", "checkout_state", "changes"]

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
TEST_SWITCH = "BLDC_COURSE_TEST"


def notebook_sources(folder: Path = NOTEBOOK_DIR) -> list[Path]:
    """The lecture notebooks' percent-format sources, in lecture order."""
    return sorted(folder.glob("[0-9][0-9]_*.py"))


def checkout_state(root: Path = NOTEBOOK_DIR.parent) -> dict | None:
    """What git sees changed in the checkout holding ``root``, to compare before and after.

    Every path ``git status --porcelain --untracked-files=all`` lists (modified, added,
    deleted, untracked and not ignored) mapped to ``(status, sha256 of its content or
    None)``, so that a further change of an already modified file shows too.  An empty
    dict is a clean checkout; ``None`` means ``root`` is not in a git work tree (or git
    is missing): nothing to compare.
    """
    try:
        top = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--show-toplevel"],
            capture_output=True, text=True, check=True,
        ).stdout.strip()  # fmt: skip
        out = subprocess.run(
            ["git", "--no-optional-locks", "-C", top, "status", "--porcelain=v1", "-z",
             "--untracked-files=all"],
            capture_output=True, check=True,
        ).stdout  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return None
    state = {}
    entries = out.decode("utf-8", "surrogateescape").split("\0")
    k = 0
    while k < len(entries):
        e = entries[k]
        k += 1
        if len(e) < 4:
            continue
        status, path = e[:2], e[3:]
        if status[0] in "RC":  # a rename or copy: the next entry is the old path
            k += 1
        f = Path(top) / path
        digest = hashlib.sha256(f.read_bytes()).hexdigest() if f.is_file() else None
        state[path] = (status, digest)
    return state


def changes(before: dict | None, after: dict | None) -> list[str]:
    """Paths whose git state differs between two :func:`checkout_state` snapshots."""
    if before is None or after is None:
        return []
    return sorted(p for p in before.keys() | after.keys() if before.get(p) != after.get(p))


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
    before = checkout_state()
    build_html(Path(a.html), quick=a.quick)
    changed = changes(before, checkout_state())
    if changed:
        print("error: running the course changed files git tracks or does not ignore:\n  "
              + "\n  ".join(changed), file=sys.stderr)  # fmt: skip
        sys.exit(1)


if __name__ == "__main__":
    _main()
