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
import re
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


def execute(source: Path, quick: bool = True, timeout: int = 300, retries: int = 1):
    """Execute one notebook source in a fresh kernel; returns the executed notebook.

    Raises ``nbclient.exceptions.CellExecutionError`` (with the failing cell and its
    traceback) when a cell fails, including a failed ``assert`` of a lecture claim. A cell
    with no reply within ``timeout`` s makes the whole notebook run again in a fresh kernel,
    up to ``retries`` times, saying so on stderr: ipykernel now and then loses an execute
    reply under nbclient, and both sides then wait, idle; a cell that really hangs times
    out every time and fails.
    """
    import nbclient

    for attempt in range(retries + 1):
        try:
            return _execute_once(source, quick, timeout)
        except nbclient.exceptions.CellTimeoutError as err:
            if attempt == retries:
                raise
            first = " ".join(str(err).split())[:160]
            print(f"{Path(source).name}: no reply within {timeout} s ({first}); running it "
                  "again in a fresh kernel", file=sys.stderr, flush=True)  # fmt: skip
    raise AssertionError("unreachable")


def _execute_once(source, quick, timeout):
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
            resources={"metadata": {"path": str(Path(source).parent)}},
        )
        client.execute()
    finally:
        if old is None:
            os.environ.pop(TEST_SWITCH, None)
        else:
            os.environ[TEST_SWITCH] = old
    return nb


def lecture_card(source: Path) -> dict:
    """What the course page says about a lecture, read from its first markdown cell.

    The header every lecture opens with: ``# Lecture N — Title``, a paragraph starting
    ``**Aim.**`` (the synopsis), ``## Learning goals`` with a numbered list, and optionally
    a line ``**Time:** ...`` (the time presented).
    """
    lines = []
    for line in source.read_text(encoding="utf-8").splitlines():
        if line.startswith("# %%") and lines:
            break
        if line.startswith("# %% [markdown]"):
            lines.append("")
        elif lines and (line.startswith("# ") or line == "#"):
            lines.append(line[2:])
    text = "\n".join(lines)
    title = re.search(r"^# (.+)$", text, re.M)
    aim = re.search(r"\*\*Aim\.\*\*(.+?)(?:\n\s*\n|$)", text, re.S)
    time_ = re.search(r"\*\*Time:\*\*\s*(.+)$", text, re.M)
    goals_block = text.split("## Learning goals", 1)[1] if "## Learning goals" in text else ""
    goals, cur = [], None
    for line in goals_block.splitlines():
        m = re.match(r"^\d+\.\s+(.*)", line)
        if m:
            cur = m.group(1)
            goals.append(cur)
        elif goals and line.startswith("   ") and line.strip():
            goals[-1] += " " + line.strip()
        elif goals and not line.strip():
            cur = None
        elif line.startswith("**") or line.startswith("#"):
            break
    return {
        "title": title.group(1).strip() if title else source.stem,
        "aim": " ".join(aim.group(1).split()) if aim else "",
        "goals": goals,
        "time": time_.group(1).strip() if time_ else "",
    }


def _md_inline(text: str) -> str:
    """Escape ``text`` for HTML, keeping ``code`` and **bold** of the lecture headers."""
    out = html.escape(text)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", out)


def course_page(done: list[tuple[str, float]], folder: Path = NOTEBOOK_DIR) -> str:
    """The course's index page: each lecture's title, synopsis, goals and run time."""
    cards = []
    for stem, seconds in done:
        c = lecture_card(folder / (stem + ".py"))
        goals = "".join(f"<li>{_md_inline(g)}</li>" for g in c["goals"])
        when = ", ".join(x for x in (c["time"].rstrip("."), f"runs in {seconds:.0f} s") if x)
        cards.append(
            f'<section><h2><a href="{html.escape(stem)}.html">{_md_inline(c["title"])}</a></h2>'
            f"<p>{_md_inline(c['aim'])}</p>"
            + (f"<p>After this lecture you can</p><ol>{goals}</ol>" if goals else "")
            + f"<p><i>{html.escape(when)}</i></p></section>"
        )
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>bldc_course</title>"
        "<style>body{font-family:sans-serif;max-width:52em;margin:2em auto;line-height:1.45}"
        "section{border-top:1px solid #ccc;padding-top:.5em}</style></head><body>"
        "<h1>bldc_course: cascaded position control of a BLDC motor</h1>"
        "<p>Six-step and field-oriented control of a GBM2804H-100T gimbal motor, each with a "
        "cascaded position PID and speed PI tuned by NSGA-II against the IAE of position and "
        "the distortion of torque.</p>" + "".join(cards) + "</body></html>\n"
    )


WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
_PANEL_NOTE = (
    "<p><i>An interactive panel, shown here in its initial state. Run the lecture in "
    "JupyterLab (<code>make lab</code>) or open the dashboard (<code>make app</code>) to "
    "move it.</i></p>"
)


def static_widgets(nb) -> int:
    """Replace each live widget in an executed notebook by a picture of its initial state.

    A published HTML page has no kernel, and the widget manager nbconvert would embed
    loads from the network: the panels would be blank.  Each widget output becomes a
    short note plus what the widget showed when the cell ran: its ``Image`` children
    (the panels' figures), the outputs of its ``Output`` children and the text of its
    ``HTML`` children, in the stored widget state.  Returns the number of widgets replaced.
    """
    import nbformat

    state = nb.metadata.get("widgets", {}).get(WIDGET_STATE, {}).get("state", {})

    def shown(model_id, seen):
        model = state.get(model_id)
        if model is None or model_id in seen:
            return
        seen.add(model_id)
        st = model.get("state", {})
        if model.get("model_name") == "OutputModel":
            for out in st.get("outputs", []):
                inner = out.get("data", {}).get(WIDGET_VIEW)
                if inner is None:
                    yield out
                else:  # a widget displayed inside the Output
                    yield from shown(inner.get("model_id"), seen)
        elif model.get("model_name") == "ImageModel":
            for buf in model.get("buffers", []):
                if buf.get("path") == ["value"] and buf.get("encoding") == "base64":
                    mime = "image/" + st.get("format", "png")
                    yield {"output_type": "display_data", "metadata": {},
                           "data": {mime: buf["data"]}}  # fmt: skip
        elif model.get("model_name") == "HTMLModel" and st.get("value"):
            yield {"output_type": "display_data", "metadata": {},
                   "data": {"text/html": st["value"]}}  # fmt: skip
        for child in st.get("children", []):
            yield from shown(str(child).removeprefix("IPY_MODEL_"), seen)

    replaced = 0
    for cell in nb.cells:
        outputs = []
        for o in cell.get("outputs", []):
            view = o.get("data", {}).get(WIDGET_VIEW)
            if view is None:
                outputs.append(o)
                continue
            replaced += 1
            note = {"output_type": "display_data", "metadata": {},
                    "data": {"text/html": _PANEL_NOTE}}  # fmt: skip
            for out in (note, *shown(view.get("model_id"), set())):
                outputs.append(nbformat.from_dict(out))
        if "outputs" in cell:
            cell.outputs = outputs
    nb.metadata.pop("widgets", None)
    return replaced


#: MathJax settings for the copied MathJax: the package ships the STIX-Web fonts only.
_MATHJAX_LOCAL = """MathJax.Hub.Config({"HTML-CSS": {availableFonts: [], preferredFont: null,
  webFont: "STIX-Web", imageFont: null}});
MathJax.Ajax.loadComplete("[MathJax]/config/local/bldc_course.js");
"""


def _offline_mathjax(out: Path) -> str:
    """Copy MathJax (the jupyter-server-mathjax package's) next to the pages: the HTML
    then renders equations without a network.  Returns the URL the pages load it from."""
    import shutil

    import jupyter_server_mathjax

    src = Path(jupyter_server_mathjax.__file__).resolve().parent / "static"
    shutil.copytree(src, out / "mathjax", dirs_exist_ok=True)
    local = out / "mathjax" / "config" / "local"
    local.mkdir(parents=True, exist_ok=True)
    (local / "bldc_course.js").write_text(_MATHJAX_LOCAL, encoding="utf-8")
    # the configurations it ships, then the fonts it ships
    return "mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full,Safe,local/bldc_course"


def _offline_require(out: Path) -> str | None:
    """Copy require.js (the one Voila ships) next to the pages, which nbconvert's
    template loads from a CDN otherwise; returns its URL, or None when not found."""
    import shutil

    from jupyter_core.paths import jupyter_path

    for folder in jupyter_path("voila", "templates", "base", "static"):
        src = Path(folder) / "require.min.js"
        if src.is_file():
            shutil.copy(src, out / "require.min.js")
            return "require.min.js"
    return None


def build_html(out: Path, quick: bool = False) -> list[tuple[str, float]]:
    """Run every notebook and write it as HTML under ``out`` with a course page."""
    from nbconvert import HTMLExporter

    out.mkdir(parents=True, exist_ok=True)
    exporter = HTMLExporter(mathjax_url=_offline_mathjax(out))
    require = _offline_require(out)
    if require is not None:
        exporter.require_js_url = require
    done = []
    for src in notebook_sources():
        t0 = time.perf_counter()
        nb = execute(src, quick=quick)
        static_widgets(nb)
        body, _ = exporter.from_notebook_node(nb)
        (out / (src.stem + ".html")).write_text(body, encoding="utf-8")
        done.append((src.stem, time.perf_counter() - t0))
        print(f"{src.stem}: {done[-1][1]:.1f} s", flush=True)
    (out / "index.html").write_text(course_page(done), encoding="utf-8")
    return done


def warm_kernel() -> float:
    """Compile (or load from numba's cache) every kernel the lectures use: open loop,
    speed loop and closed loop of both schemes, one candidate and a batch.  Returns the
    time it took (s).  ``make`` runs it once at set-up, so the first lecture cell does
    not wait for the compiler."""
    import numpy as np

    from bldc_course.simulate import run_open_loop, simulate, simulate_speed

    t0 = time.perf_counter()
    run_open_loop(duty=0.5, duration=0.002)
    for scheme in ("six-step", "foc"):
        simulate_speed(scheme, duration=0.002)
        simulate(scheme, duration=0.05)
        simulate(scheme, duration=0.05, position_gains=np.array([[300.0, 1000, 0]] * 2))
    return time.perf_counter() - t0


def _main():
    ap = argparse.ArgumentParser(description="run the lecture notebooks")
    ap.add_argument("--html", default="build", help="output folder (default build)")
    ap.add_argument("--quick", action="store_true", help="shrunk run, as under test")
    ap.add_argument("--warm", action="store_true", help="only compile the kernels, then exit")
    a = ap.parse_args()
    if a.warm:
        print(f"simulation kernels ready ({warm_kernel():.0f} s)")
        return
    before = checkout_state()
    build_html(Path(a.html), quick=a.quick)
    changed = changes(before, checkout_state())
    if changed:
        print("error: running the course changed files git tracks or does not ignore:\n  "
              + "\n  ".join(changed), file=sys.stderr)  # fmt: skip
        sys.exit(1)


if __name__ == "__main__":
    _main()
