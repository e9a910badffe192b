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
from numba.core import cgutils, types
from numba.extending import intrinsic, overload, register_jitable


#: numpy's error model: a division by zero gives inf/nan instead of raising,
#: which spares a branch per division (inputs are validated upstream).
#: Two of LLVM's fast-math flags, no more: ``contract`` (fused multiply-add)
#: and ``arcp`` (x / y as x * (1 / y)), about 8 % of a step.  Both change
#: results in the last bits only, so the compiled kernel stays within 1e-9 of
#: its plain-Python source (tested); the flags that assume no NaN or inf
#: (``nnan``, ``ninf``, hence ``fast``) are left out, because the kernel's
#: divergence check relies on NaN and inf.
JIT_OPTIONS = {"error_model": "numpy", "fastmath": {"contract", "arcp"}}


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


# --- borrowed arrays: no reference counting in the hot loop ------------------

def borrow(a):
    """``a`` itself in Python; in compiled code, a view of ``a`` that owns no
    reference (null meminfo).

    numba increments and decrements an array's reference count, with atomic
    instructions, whenever it passes the array to a helper that is not inlined.
    In the kernel's step loop that was most of the time, and on a view of a
    shared array (a row of the batch's parameters) the threads contended for
    one counter.  A borrowed view skips all of it.  The caller must keep ``a``
    alive while the view is used: borrow from arrays that outlive the loop."""
    return a


@intrinsic
def _borrow(typingctx, a):
    if not isinstance(a, types.Array):
        return None

    def codegen(context, builder, sig, args):
        view = cgutils.create_struct_proxy(sig.args[0])(context, builder, value=args[0])
        view.meminfo = cgutils.get_null_value(view.meminfo.type)
        view.parent = cgutils.get_null_value(view.parent.type)
        return view._getvalue()

    return a(a), codegen


@overload(borrow, jit_options=JIT_OPTIONS)
def _borrow_overload(a):
    return lambda a: _borrow(a)


# --- flat-vector layouts -----------------------------------------------------

class Layout:
    """Named blocks of a flat float vector, declared once by name and width;
    offsets follow from the order (never hand-chained).

    A block's width is an int, or a tuple of suffixes (one slot each), which
    also names its columns: ``("s", ("phi", "theta"))`` gives ``s_phi, s_theta``.

    >>> L = Layout(("lam", 6), ("wn", 1))
    >>> L.offset("wn"), L.size
    (6, 7)
    """

    def __init__(self, *blocks: tuple[str, int | tuple[str, ...]]):
        self.offsets: dict[str, int] = {}
        self.widths: dict[str, int] = {}
        self.suffixes: dict[str, tuple[str, ...] | None] = {}
        off = 0
        for name, width in blocks:
            if name in self.offsets:
                raise ValueError(f"layout: block {name!r} declared twice")
            sfx = tuple(width) if isinstance(width, (tuple, list)) else None
            n = len(sfx) if sfx is not None else int(width)
            self.offsets[name], self.widths[name], self.suffixes[name] = off, n, sfx
            off += n
        self.size = off

    def offset(self, name: str) -> int:
        return self.offsets[name]

    def slice(self, name: str) -> slice:
        o = self.offsets[name]
        return slice(o, o + self.widths[name])

    def starts(self, *names: str) -> tuple[int, ...]:
        """The offsets of ``names``, to bind as module constants for the
        compiled code (numba folds module-level ints)."""
        return tuple(self.offsets[n] for n in names)

    def columns(self) -> tuple[str, ...]:
        """One name per slot: ``name`` (width 1), ``name_suffix``, or
        ``name_i``."""
        out: list[str] = []
        for name, n in self.widths.items():
            sfx = self.suffixes[name]
            if sfx is not None:
                out += [f"{name}_{s}" for s in sfx]
            elif n == 1:
                out.append(name)
            else:
                out += [f"{name}_{i}" for i in range(n)]
        return tuple(out)

    def __repr__(self) -> str:
        return "Layout(" + ", ".join(f"{k}:{self.widths[k]}" for k in self.offsets) + ")"


# --- compile only what runs: dispatch on a literal index ---------------------

def literal_pick(impls: tuple, kind):
    """For an ``@overload`` of a dispatch ``f(kind, ...) = impls[kind](...)``:
    ``impls[kind]`` when numba types ``kind`` as a literal integer (the
    kernel asks for one with ``numba.literally``), else None (numba then
    retries with the literal).  So a kernel specialisation compiles one
    implementation, whatever the length of the table, and numba's disk
    cache keeps each specialisation."""
    if not isinstance(kind, types.IntegerLiteral):
        return None
    return impls[kind.literal_value]
