"""Numba helpers: one source for compiled and plain-Python code.

Functions decorated with :func:`jitable` stay ordinary Python functions when
called from Python and are compiled inline when called from a numba kernel.
The kernel's ``py_func`` is therefore the plain-Python reference of the very
same arithmetic.

numba's on-disk cache only watches the file of the compiled function, not the
helpers it inlines from other modules, so the cache lives in a folder keyed by
a hash of the whole package's source: any edit means a fresh compile.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba
from numba import njit, prange  # noqa: F401  (re-exported)
from numba.extending import register_jitable


#: numpy's error model: a division by zero gives inf/nan instead of raising,
#: which spares a branch per division (inputs are validated upstream)
JIT_OPTIONS = {"error_model": "numpy"}


def jitable(fn):
    """A helper: plain Python from Python, compiled when a kernel calls it."""
    return register_jitable(**JIT_OPTIONS)(fn)


def jitable_inline(fn):
    """A hot helper that takes arrays: also inlined at numba IR level into its
    compiled callers, which saves the reference counting of its array
    arguments on every call (a large share of a step's cost).  Use it for
    small functions with one call site per step: inlining multiplies compile
    time by the number of call sites."""
    return register_jitable(inline="always", **JIT_OPTIONS)(fn)


def _source_key() -> str:
    h = hashlib.sha1()
    root = Path(__file__).parent
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


if not os.environ.get("NUMBA_CACHE_DIR"):
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    numba.config.CACHE_DIR = str(base / "quadsmc" / f"numba-{_source_key()}")
