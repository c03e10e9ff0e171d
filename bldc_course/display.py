"""Small display helpers the lecture notebooks share (IPython only, no physics).

Kept out of the physics modules, like ``plots`` and ``widgets``: a notebook cell then
reads ``show_code(six_step_rhs)`` or ``table(header, rows)``.
"""

from __future__ import annotations

import ast
import inspect
import textwrap

__all__ = ["show_code", "table", "markdown_table"]


def show_code(func):
    """Print a function's source without its docstring: the equations as code.

    Parameters
    ----------
    func : callable
        A Python function (for a numba function pass its ``py_func``).
    """
    src = textwrap.dedent(inspect.getsource(func))
    node = ast.parse(src).body[0]
    lines = src.splitlines()
    doc = node.body[0]
    has_doc = isinstance(doc, ast.Expr) and isinstance(getattr(doc, "value", None), ast.Constant)
    if has_doc and isinstance(doc.value.value, str):
        lines = lines[: doc.lineno - 1] + lines[doc.end_lineno :]
    print("\n".join(lines))


def table(header, rows):
    """Display a Markdown table in the notebook.

    A ``|`` inside a title or a cell (``|S|``, a magnitude) is escaped as ``\\|``, so it
    shows as itself instead of ending the cell.

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : iterable of sequences
        One sequence of cells per row (formatted with ``str``).
    """
    from IPython.display import Markdown, display

    display(Markdown(markdown_table(header, rows)))


def markdown_table(header, rows):
    """The Markdown text :func:`table` displays (one line per row, ``|`` escaped).

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : iterable of sequences
        One sequence of cells per row (formatted with ``str``).

    Returns
    -------
    str
        The table, header line and separator first.
    """

    def cell(c):
        return str(c).replace("|", "\\|")

    out = ["| " + " | ".join(cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(cell(c) for c in row) + " |" for row in rows]
    return "\n".join(out)
