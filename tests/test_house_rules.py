"""House rules over the whole package.

Every public function documents every argument (python-control's docstrings_test), and
the physics modules never import matplotlib or ipywidgets (motulator's model/utils split).
"""

import ast
import importlib
import inspect
from pathlib import Path

import pytest

MODULES = [
    "params", "plant", "inverter", "control", "simulate", "objectives", "trajectory",
    "statespace", "linear", "tuning", "plots", "widgets", "stage1", "display",
]  # fmt: skip


def _public_functions():
    for name in MODULES:
        try:
            mod = importlib.import_module(f"bldc_course.{name}")
        except ModuleNotFoundError:
            continue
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
PHYSICS = [
    "params", "plant", "inverter", "control", "kernel", "_jit", "simulate", "objectives",
    "trajectory", "statespace", "linear", "tuning", "stage1", "cli",
]  # fmt: skip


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
