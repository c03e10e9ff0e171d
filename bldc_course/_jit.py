"""One place that compiles the simulation kernel with numba.

``jit`` is ``numba.njit(cache=True)`` with one fix: numba's on-disk cache only checks the
file that defines a function, so a change to ``plant.py`` would leave a stale compiled
``kernel.py`` that still runs the old physics. The cache here lives in a folder named after
a hash of every kernel source file, so editing any of them (as a student changing the
model does) recompiles everything. ``NUMBA_DISABLE_JIT=1`` runs the same functions as plain
Python, for teaching and debugging.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba
from numba.core import config

__all__ = ["jit", "jit_plain", "jit_inline", "jit_parallel", "KERNEL_SOURCES", "cache_dir"]

_HERE = Path(__file__).resolve().parent
#: The files whose numba functions call each other; any change to one recompiles all.
KERNEL_SOURCES = ("_jit.py", "plant.py", "inverter.py", "control.py", "kernel.py")


def _source_hash() -> str:
    h = hashlib.sha256(numba.__version__.encode())
    for name in KERNEL_SOURCES:
        path = _HERE / name
        if path.exists():
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> str:
    """The folder holding this source version's compiled kernel."""
    base = os.environ.get("BLDC_COURSE_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache"), "bldc_course"
    )
    return os.path.join(base, "numba-" + _source_hash())


_CACHE = cache_dir()


def _decorate(fn, **kw):
    old = config.CACHE_DIR
    config.CACHE_DIR = _CACHE
    try:
        return numba.njit(cache=True, **kw)(fn)
    finally:
        config.CACHE_DIR = old


#: The one fast-math flag: ``contract`` lets LLVM fuse a multiply and an add into one FMA
#: instruction (one rounding instead of two, so at least as accurate; the interval loop is
#: bound by instruction count). The other flags stay off: ``reassoc`` would let the
#: compiler reorder sums, ``nnan``/``ninf`` drop the NaN and inf tests that flag a
#: diverged candidate, and ``arcp``/``nsz`` gained nothing (``benchmarks/README.md``).
#: A batch still equals its rows simulated alone to the bit: every batch size runs the
#: same compiled code (``run_batch``), and contraction is decided at compile time.
FASTMATH = {"contract"}


def jit(fn):
    """Compile ``fn`` in nopython mode, cached per kernel source version, with
    :data:`FASTMATH` (FMA contraction only)."""
    return _decorate(fn, fastmath=FASTMATH, error_model="numpy")


def jit_plain(fn):
    """Compile ``fn`` in nopython mode, cached, WITHOUT fast-math: not even FMA contraction,
    so that it repeats numpy's arithmetic to the bit (for the objectives' glue that
    replaced numpy expressions, not for the kernel)."""
    return _decorate(fn, error_model="numpy")


def jit_inline(fn):
    """Like :func:`jit`, and inlined into numba callers at numba's IR level.

    For the small scalar helpers of the interval loop: called, each passes its arguments
    and tuple results through memory, and the interval is bound by instruction count.
    """
    return _decorate(fn, fastmath=FASTMATH, error_model="numpy", inline="always")


def jit_parallel(fn):
    """Like :func:`jit`, with ``numba.prange`` loops run on all threads."""
    return _decorate(fn, parallel=True, fastmath=FASTMATH, error_model="numpy")
