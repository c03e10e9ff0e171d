"""The panels in a real browser: Playwright driving the system's Chromium.

- the tuning dashboard (``make app``) served by Voila: it loads, a slider moved from the
  keyboard changes the figure (screenshots before and after differ) and the f1 / f2
  readout, and a bad entry shows one line in the page, no traceback;
- a lecture opened in JupyterLab from its paired ``.py`` (through jupytext's contents
  manager, in a temporary copy: JupyterLab's autosave writes there), run up to its panel,
  the panel's slider moved, the figure redrawn.

Every test has a hard time limit: Playwright's timeouts on each page action, and a
watchdog (:func:`faulthandler.dump_traceback_later`) that ends the test process with every
thread's traceback when a test overruns, so a hung page fails ``make test`` instead of
blocking it. The servers run on free ports from temporary folders and are stopped after
the tests (and die with the test process). Playwright's own browser download is not used:
``make test`` installs Debian's ``chromium`` package where it is missing; without it
(and without root or sudo to install it) the tests are skipped, saying so.

``BLDC_COURSE_SCREENSHOT=docs/dashboard.png`` saves a screenshot of the dashboard there
(the README's); ``BLDC_COURSE_RESULTS`` then gives the saved runs to draw (default: a tiny
run made here). Nothing else writes a file outside the temporary folders.
"""

import contextlib
import ctypes
import faulthandler
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import jupytext
import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Hard limit of one test (s), set-up of its servers included.
LIMIT_S = 420
#: Playwright's limit on one page action (ms), and on a page's first load.
ACTION_MS = 60_000
LOAD_MS = 240_000
SCREENSHOT = os.environ.get("BLDC_COURSE_SCREENSHOT")
#: A figure redrawn: its image's (blob) address changed and the new image is loaded.
NEW_IMAGE = """([sel, old]) => { const i = document.querySelector(sel);
    return i !== null && i.src !== old && i.complete && i.naturalWidth > 0; }"""


def _chromium():
    for name in (os.environ.get("BLDC_COURSE_CHROMIUM"), "chromium", "chromium-browser"):
        path = shutil.which(name) if name else None
        if path:
            return path
    return None


CHROMIUM = _chromium()
pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="no Chromium on PATH (make test installs Debian's chromium package when it runs as "
    "root or with sudo; otherwise install it: apt-get install chromium)",
)


def _terminal(config):
    """The terminal's stderr while pytest captures fd 2 (else sys.stderr)."""
    capman = config.pluginmanager.getplugin("capturemanager") if config else None
    err = getattr(getattr(capman, "_global_capturing", None), "err", None)
    fd = getattr(err, "targetfd_save", None)
    return os.fdopen(os.dup(fd), "w") if isinstance(fd, int) else sys.stderr


@contextlib.contextmanager
def hard_limit(seconds, config=None):
    """End the process if the block overruns ``seconds``: "Timeout" and every thread's
    traceback on the terminal, exit code 1 (a hung page fails the run, not blocks it)."""
    out = _terminal(config)
    faulthandler.dump_traceback_later(seconds, exit=True, file=out)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()
        if out is not sys.stderr:
            out.close()


@pytest.fixture(autouse=True)
def _limit(request):
    with hard_limit(LIMIT_S, request.config):
        yield


def _die_with_parent():  # (Linux) the server gets SIGTERM when the test process dies
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def server(cmd, cwd, url, env=None, wait_s=120.0):
    """Run a web server ``cmd`` until ``url`` answers; stop it (and its kernels) after."""
    log = Path(cwd) / "server.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            cmd, cwd=cwd, env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})},
            stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
            preexec_fn=_die_with_parent,
        )  # fmt: skip
    try:
        deadline = time.monotonic() + wait_s
        while True:
            if proc.poll() is not None:
                pytest.fail(f"{cmd[2]} exited ({proc.returncode}):\n{log.read_text()[-3000:]}")
            try:
                with urllib.request.urlopen(url, timeout=5):
                    break
            except OSError:
                if time.monotonic() > deadline:
                    pytest.fail(f"{url} did not answer in {wait_s} s:\n{log.read_text()[-3000:]}")
                time.sleep(0.5)
        yield proc
    finally:
        if proc.poll() is None:  # SIGTERM: the server shuts its kernels down and exits
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(10)


@pytest.fixture(scope="module")
def browser(request):
    from playwright.sync_api import sync_playwright

    with hard_limit(120, request.config), sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"], timeout=ACTION_MS)
        try:
            yield b
        finally:
            b.close()


def _page(browser, height=1000):
    page = browser.new_page(viewport={"width": 1400, "height": height})
    page.set_default_timeout(ACTION_MS)
    return page


def _objectives(text):
    """``(f1, f2)`` from a readout line."""
    m = re.search(r"f1 = ([-+0-9.e]+) rad s, f2 = ([-+0-9.e]+)", text)
    assert m, f"no f1 / f2 in the readout: {text!r}"
    return float(m.group(1)), float(m.group(2))


# --------------------------------------------------------------------------------------
# the dashboard under Voila
# --------------------------------------------------------------------------------------
def _tiny_results(top):
    """A saved six-step run (4 x 2 generations) on the dashboard's default setting."""
    from bldc_course.defaults import default_position_bounds
    from bldc_course.runs import save_run
    from bldc_course.tuning import MIN_POP, make_evaluator, tune

    ev = make_evaluator("six-step")
    run = tune(ev, default_position_bounds("six-step"), pop_size=MIN_POP, n_gen=2, seed=0,
               progress=False)  # fmt: skip
    save_run(run, top / "tiny")
    return top


@pytest.fixture(scope="module")
def dashboard(tmp_path_factory, request):
    top = tmp_path_factory.mktemp("app")
    with hard_limit(LIMIT_S, request.config):
        given = os.environ.get("BLDC_COURSE_RESULTS")
        results = Path(given).resolve() if SCREENSHOT and given else _tiny_results(top / "results")
        nb = top / "dashboard.ipynb"
        jupytext.write(jupytext.read(ROOT / "app" / "dashboard.py"), nb)
        port = _free_port()
        url = f"http://127.0.0.1:{port}/"
        cmd = [sys.executable, "-m", "voila", str(nb), "--no-browser", f"--port={port}",
               "--Voila.ip=127.0.0.1", "--Voila.port_retries=0"]  # fmt: skip
        with server(cmd, top, url, env={"BLDC_COURSE_RESULTS": str(results)}):
            yield url


def open_dashboard(browser, url, height=1000):
    """The dashboard's page, loaded (the kernel ran it: the figure is there)."""
    page = _page(browser, height)
    page.goto(url, timeout=LOAD_MS)
    page.wait_for_function(NEW_IMAGE, arg=["img.bldc-figure", ""], timeout=LOAD_MS)
    page.locator(".bldc-readout").filter(has_text="f1 = ").wait_for()
    return page


def move_kd(page, key):
    """Press ``key`` on the kd slider's handle; wait for the new figure. Returns its address."""
    old = page.locator("img.bldc-figure").get_attribute("src")
    page.locator(".bldc-slider-kd .noUi-handle").press(key)
    page.wait_for_function(NEW_IMAGE, arg=["img.bldc-figure", old])
    return page.locator("img.bldc-figure").get_attribute("src")


def test_dashboard_slider_redraws_figure_and_readout_and_a_bad_entry_is_one_line(
    browser, dashboard
):
    page = open_dashboard(browser, dashboard, height=1250 if SCREENSHOT else 1000)
    fig, readout = page.locator("img.bldc-figure"), page.locator(".bldc-readout")
    assert "front" in page.locator("body").inner_text()
    before, text0 = fig.screenshot(), readout.inner_text()
    kd0 = page.locator(".bldc-box-kd input").input_value()
    move_kd(page, "End")  # kd to the top of its range
    page.wait_for_function(
        "old => document.querySelector('.bldc-readout').innerText !== old", arg=text0
    )
    after, text1 = fig.screenshot(), readout.inner_text()
    assert after != before, "the figure did not change with the slider"
    assert _objectives(text1) != _objectives(text0), (text0, text1)
    assert page.locator(".bldc-box-kd input").input_value() != kd0  # the box follows
    if SCREENSHOT:
        page.screenshot(path=SCREENSHOT)
    src = fig.get_attribute("src")
    box = page.locator(".bldc-box-kd input")
    box.fill("-1")
    box.press("Enter")
    msg = page.locator(".bldc-message").filter(has_text="kd")
    msg.wait_for()
    line = msg.inner_text().strip()
    assert "kd = -1.0: allowed is 0 <= kd" in line and "\n" not in line, line
    body = page.locator("body").inner_text()
    assert "Traceback" not in body and "Error" not in body
    assert fig.get_attribute("src") == src and readout.inner_text() == text1  # unchanged
    page.close()


# --------------------------------------------------------------------------------------
# a lecture's panel in JupyterLab
# --------------------------------------------------------------------------------------
PANEL = re.compile(r"\b(speed_pi_panel|position_pid_panel)\(")


def _lecture_with_a_panel():
    """The first lecture source with a panel cell (lectures are rewritten: found, not named)."""
    from bldc_course._notebooks import notebook_sources

    for src in notebook_sources(ROOT / "notebooks"):
        if PANEL.search(src.read_text(encoding="utf-8")):
            return src
    pytest.fail("no lecture under notebooks/ makes a panel (speed_pi_panel / position_pid_panel)")


@pytest.fixture(scope="module")
def lab(tmp_path_factory, request):
    top = tmp_path_factory.mktemp("lab")
    src = _lecture_with_a_panel()
    shutil.copy(src, top / src.name)
    shutil.copy(ROOT / "jupytext.toml", top / "jupytext.toml")
    port, token = _free_port(), "bldc-course-test"
    cmd = [
        sys.executable,
        "-m",
        "jupyterlab",
        "--no-browser",
        f"--port={port}",
        "--ServerApp.ip=127.0.0.1",
        "--ServerApp.port_retries=0",
        f"--ServerApp.token={token}",
        f"--ServerApp.root_dir={top}",
        "--LabApp.expose_app_in_browser=True",
        "--LabApp.news_url=",
        f"--LabApp.workspaces_dir={top / '.ws'}",
        f"--LabApp.user_settings_dir={top / '.us'}",
    ]
    if os.geteuid() == 0:
        cmd.append("--allow-root")  # fmt: skip
    with hard_limit(LIMIT_S, request.config), server(cmd, top, f"http://127.0.0.1:{port}/api?token={token}",
                                     env={"BLDC_COURSE_TEST": "1"}):  # fmt: skip
        yield f"http://127.0.0.1:{port}/lab?token={token}&reset", src.name


#: Open the paired .py as a notebook, run every cell above the panel cell and the panel
#: cell; returns the panel cell's index.
RUN_TO_PANEL = r"""async (name) => {
  const app = window.jupyterapp;
  const w = await app.commands.execute('docmanager:open', {path: name, factory: 'Notebook'});
  await w.context.ready;
  await w.sessionContext.ready;
  const nb = w.content;
  const re = /\b(speed_pi_panel|position_pid_panel)\(/;
  const idx = nb.widgets.findIndex(
    c => c.model.type === 'code' && re.test(c.model.sharedModel.getSource()));
  if (idx < 0) return -1;
  nb.activeCellIndex = idx + 1 < nb.widgets.length ? idx + 1 : idx;
  if (idx + 1 < nb.widgets.length) {
    await app.commands.execute('notebook:run-all-above');
  } else {
    await app.commands.execute('notebook:run-all-cells');
  }
  return idx;
}"""


def test_lecture_panel_in_jupyterlab_redraws_when_its_slider_moves(browser, lab):
    url, name = lab
    page = _page(browser)
    page.goto(url, timeout=LOAD_MS)
    page.wait_for_function("() => window.jupyterapp && window.jupyterapp.started",
                           timeout=LOAD_MS)  # fmt: skip
    page.wait_for_function("() => window.jupyterapp.commands.hasCommand('docmanager:open')")
    idx = page.evaluate(RUN_TO_PANEL, name)
    assert idx >= 0, f"{name}: no panel cell"
    sel = "img.bldc-panel-figure"
    page.wait_for_function(NEW_IMAGE, arg=[sel, ""], timeout=LOAD_MS)
    fig = page.locator(sel).first
    fig.scroll_into_view_if_needed()
    before, old = fig.screenshot(), fig.get_attribute("src")
    handle = page.locator(".bldc-slider-kp .noUi-handle").first
    handle.press("PageUp")  # a few steps up
    page.wait_for_function(NEW_IMAGE, arg=[sel, old])
    assert fig.screenshot() != before, "the panel's figure did not change with the slider"
    assert "Traceback" not in "\n".join(page.locator(".jp-OutputArea").all_inner_texts())
    page.close()
