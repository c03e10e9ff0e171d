"""Every public function documents every argument (python-control's docstrings_test)."""

import importlib
import inspect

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
