"""House rules over the whole package.

Every public function documents every argument (python-control's docstrings_test), the
physics modules never import matplotlib or ipywidgets (motulator's model/utils split), and
no test or notebook cell asserts on wall-clock time (a loaded machine would fail it; timing
belongs to ``make bench``, benchmarks/run.py).
"""

import ast
import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import pytest

import bldc_course

#: Every module of the package, found on disk (a new module cannot be forgotten here).
MODULES = sorted(
    m.name.removeprefix("bldc_course.")
    for m in pkgutil.walk_packages(bldc_course.__path__, "bldc_course.")
    if not m.name.rsplit(".", 1)[-1].startswith("_") and m.name != "bldc_course.__main__"
)
#: Modules that draw or make widgets; every other one holds physics, numerics or I/O.
PRESENTATION = {m for m in MODULES if m.split(".")[0] in ("plots", "widgets", "display")}


def test_the_module_list_is_the_package():
    assert {"simulate", "kernel", "defaults", "plots.fronts", "widgets.gains"} <= set(MODULES)


def _public_functions():
    for name in MODULES:
        mod = importlib.import_module(f"bldc_course.{name}")
        for attr in getattr(mod, "__all__", []):
            obj = getattr(mod, attr)
            if inspect.isfunction(obj) or hasattr(obj, "py_func"):
                yield f"{name}.{attr}", getattr(obj, "py_func", obj)


@pytest.mark.parametrize("name, fn", list(_public_functions()), ids=lambda x: str(x))
def test_every_argument_is_documented(name, fn):
    doc = inspect.getdoc(fn) or ""
    assert doc, f"{name} has no docstring"
    sig = inspect.signature(fn)
    missing = [p for p in sig.parameters if p not in ("self", "args", "kwargs") and p not in doc]
    assert not missing, f"{name}: arguments not documented: {missing}"


#: Modules that hold physics or numerics: no plotting, no widgets.
PHYSICS = [m for m in MODULES if m not in PRESENTATION] + ["_jit"]


@pytest.mark.parametrize("name", PHYSICS)
def test_physics_modules_import_no_plotting_or_widgets(name):
    mod = importlib.import_module(f"bldc_course.{name}")
    tree = ast.parse(Path(mod.__file__).read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module.split(".")[0])
    assert not names & {"matplotlib", "ipywidgets"}


# --- no assert on elapsed time ----------------------------------------------------------
ROOT = Path(__file__).resolve().parent.parent

#: What an assert on wall-clock time mentions: a clock, an elapsed or wall time, a redraw
#: time, or a value read out of a ``timing`` dict (its keys alone are fine to check).
CLOCK = re.compile(
    r"\b(t_redraw|elapsed\w*|wall\w*|seconds|perf_counter\w*|monotonic\w*|process_time\w*"
    r"|timeit|time\.time)\b"
    r"|timing\s*\[|timing\.(values|get|items)\b"
)


def timing_asserts(source: str) -> list[tuple[int, str]]:
    """``(line, text)`` of every ``assert`` statement whose condition mentions the clock
    (its message may talk about time), and every such call of an ``assert*`` function
    (``np.testing.assert_array_less``, ...), in line order."""
    found = []
    for node in ast.walk(ast.parse(source)):
        is_call = isinstance(node, ast.Call) and (
            getattr(node.func, "attr", None) or getattr(node.func, "id", "")
        ).startswith("assert")
        if isinstance(node, ast.Assert) or is_call:
            checked = node.test if isinstance(node, ast.Assert) else node
            if CLOCK.search(ast.get_source_segment(source, checked) or ""):
                text = ast.get_source_segment(source, node) or ""
                found.append((node.lineno, text.splitlines()[0]))
    return sorted(found)


def test_the_timing_check_catches_what_it_is_for():
    bad = (
        "assert max(t_redraw) < 1.0\n"
        "assert panel.timing['total_s'] < 1.0  # one redraw\n"
        "assert (\n    time.perf_counter() - t0\n    < 2\n)\n"
        "np.testing.assert_array_less(elapsed, 1.0)\n"
        "assert info['seconds'] < 20\n"
    )
    assert [line for line, _ in timing_asserts(bad)] == [1, 2, 3, 7, 8]
    fine = (
        "assert set(panel.timing) == {'simulate_s', 'total_s'}\n"
        "assert second_half.min() < 0.85 * T_avg\n"
        "t = time.perf_counter()\n"
        "print(f'{panel.timing[\"total_s\"]:.3f} s')\n"
        "assert ok, f'took {elapsed:.1f} s'\n"  # the message may talk about time
    )
    assert timing_asserts(fine) == []


@pytest.mark.parametrize(
    "path",
    sorted((ROOT / "tests").glob("*.py")) + sorted((ROOT / "notebooks").glob("*.py")),
    ids=lambda p: f"{p.parent.name}/{p.name}",
)
def test_no_assert_on_wall_clock_time(path):
    found = timing_asserts(path.read_text(encoding="utf-8"))
    assert not found, (
        f"{path.name} asserts on elapsed time, which a loaded machine fails: {found}; print "
        "it if it teaches something, and measure it in benchmarks/run.py (make bench)"
    )
