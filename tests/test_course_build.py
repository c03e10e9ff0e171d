"""The published course (``make course``): its course page and HTML that reads offline."""

import re

import nbformat
import pytest

from bldc_course._notebooks import (
    WIDGET_VIEW,
    _offline_mathjax,
    _offline_require,
    course_page,
    execute,
    lecture_card,
    notebook_sources,
    static_widgets,
)


@pytest.mark.parametrize("source", notebook_sources(), ids=lambda s: s.stem)
def test_every_lecture_header_gives_the_course_page_its_card(source):
    card = lecture_card(source)
    assert re.match(r"Lecture \d+ — \S", card["title"]), card["title"]
    assert len(card["aim"].split()) >= 15, "the Aim paragraph is the lecture's synopsis"
    assert len(card["goals"]) >= 3, "numbered learning goals under '## Learning goals'"
    assert all(g and not g[0].isdigit() for g in card["goals"])


def test_course_page_lists_each_lecture_with_its_goals_and_run_time():
    done = [(s.stem, 12.3) for s in notebook_sources()]
    page = course_page(done)
    for stem, _ in done:
        assert f'href="{stem}.html"' in page
    assert page.count("<section>") == len(done)
    assert page.count("runs in 12 s") == len(done)
    assert "<li>" in page


def test_a_header_without_goals_still_gives_a_card(tmp_path):
    src = tmp_path / "01_x.py"
    src.write_text("# %% [markdown]\n# # Lecture 1 — A title\n#\n# **Aim.** Say what.\n\n"
                   "# %%\nx = 1\n", encoding="utf-8")  # fmt: skip
    card = lecture_card(src)
    assert card == {"title": "Lecture 1 — A title", "aim": "Say what.", "goals": [], "time": ""}


@pytest.fixture(scope="module")
def panel_notebook(tmp_path_factory):
    """A two-cell notebook that shows the speed-PI panel, executed as the course does."""
    src = tmp_path_factory.mktemp("nb") / "panel.py"
    src.write_text("# %%\nfrom bldc_course import widgets\n\n# %%\n"
                   "widgets.speed_pi_panel('six-step')\n", encoding="utf-8")  # fmt: skip
    return execute(src, quick=True)


def test_a_panel_in_the_html_is_a_picture_of_its_initial_state(panel_notebook):
    nb = nbformat.from_dict(panel_notebook)
    assert any(WIDGET_VIEW in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))
    assert static_widgets(nb) == 1
    data = [o.get("data", {}) for c in nb.cells for o in c.get("outputs", [])]
    assert not any(WIDGET_VIEW in d for d in data)
    assert any("image/png" in d for d in data), "the panel's figure is kept as a picture"
    assert "widgets" not in nb.metadata


def test_the_html_loads_mathjax_from_beside_the_pages(tmp_path):
    from nbconvert import HTMLExporter

    url = _offline_mathjax(tmp_path)
    assert (tmp_path / url.split("?")[0]).is_file()
    for config in url.split("config=")[1].split(","):  # each configuration MathJax loads
        assert (tmp_path / "mathjax" / "config" / f"{config}.js").is_file(), config
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell("$\\omega = k_e$")])
    body, _ = HTMLExporter(mathjax_url=url).from_notebook_node(nb)
    scripts = re.findall(r'<script[^>]+src="([^"]+)"', body)
    assert any(s.startswith("mathjax/MathJax.js") for s in scripts)
    assert not any("mathjax" in s.lower() and s.startswith("http") for s in scripts)


def _documented(x):
    """Say what."""
    return x + 1


def _undocumented(x):
    y = x * 2
    return y + 1


def test_show_code_drops_the_docstring_and_nothing_else(capsys):
    from bldc_course.display import show_code

    show_code(_documented)
    out = capsys.readouterr().out
    assert "Say what" not in out and "return x + 1" in out
    show_code(_undocumented)
    out = capsys.readouterr().out
    assert "y = x * 2" in out and "return y + 1" in out


def test_the_html_loads_require_js_from_beside_the_pages(tmp_path):
    from nbconvert import HTMLExporter

    url = _offline_require(tmp_path)
    assert url is not None and (tmp_path / url).is_file()
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("1")])
    body, _ = HTMLExporter(require_js_url=url).from_notebook_node(nb)
    scripts = re.findall(r'<script[^>]+src="([^"]+)"', body)
    assert url in scripts and not any("require" in s and s.startswith("http") for s in scripts)


def test_a_cell_without_a_reply_runs_the_notebook_again_once(tmp_path, capsys):
    """A lost reply (or a hang) times out; the notebook runs again in a fresh kernel, and a
    cell that hangs every time still fails."""
    import nbclient

    flag = tmp_path / "ran_once"
    src = tmp_path / "hang.py"
    src.write_text("# %%\nimport pathlib, time\nflag = pathlib.Path(%r)\n"
                   "if not flag.exists():\n    flag.touch()\n    time.sleep(60)\n"
                   "x = 1\n" % str(flag), encoding="utf-8")  # fmt: skip
    nb = execute(src, quick=True, timeout=5)
    assert flag.exists() and not any(o.get("output_type") == "error" for o in nb.cells[0].outputs)
    assert "running it again in a fresh kernel" in capsys.readouterr().err
    hang = tmp_path / "always.py"
    hang.write_text("# %%\nimport time\ntime.sleep(60)\n", encoding="utf-8")
    with pytest.raises(nbclient.exceptions.CellTimeoutError):
        execute(hang, quick=True, timeout=3, retries=1)
