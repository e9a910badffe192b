"""Bounded memory: every command estimates its peak memory before it
allocates, and refuses (one line, exit status 2) past a limit.

The limit is ``--max-memory`` (``2G``, ``500M``, ``1.5GB``, bytes) or, by
default, :data:`DEFAULT_FRACTION` of the machine's physical memory.  The
estimates are of the large arrays only (kernel logs, per-case tables,
optimiser populations), with a margin for the copies made of them.
"""

from __future__ import annotations

import os
import re

from .errors import QuadsmcError

DEFAULT_FRACTION = 0.5
_UNITS = {"": 1, "B": 1, "K": 2 ** 10, "M": 2 ** 20, "G": 2 ** 30, "T": 2 ** 40}
#: a multi-case run holds the kernel log, one DataFrame copy of it and a case's
#: temporaries while its files are written
RUN_COPIES = 3
#: a tune candidate's share of pymoo's population objects (measured: ~1.5 kB)
TUNE_PER_CANDIDATE = 4096


def physical_memory() -> int:
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 8 * 2 ** 30


def default_limit() -> int:
    return int(DEFAULT_FRACTION * physical_memory())


def parse_size(text: str | int | None) -> int:
    """``--max-memory``: ``2G``, ``500M``, ``1.5GB``, ``800k``, bytes; None: the default."""
    if text is None:
        return default_limit()
    if isinstance(text, int):
        return text
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([kKmMgGtT]?)(i?[bB])?\s*",
                     str(text))
    if not m:
        raise QuadsmcError(f"--max-memory {text!r}: expected a size such as 2G, 500M or "
                           f"1.5GB")
    n = float(m.group(1)) * _UNITS[m.group(2).upper()]
    if not n >= 1:
        raise QuadsmcError(f"--max-memory {text!r}: must be at least 1 byte")
    return int(n)


def fmt(n: float) -> str:
    for unit, size in (("TB", 2 ** 40), ("GB", 2 ** 30), ("MB", 2 ** 20), ("kB", 2 ** 10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def check(need: float, limit: int | str | None, what: str, hint: str = "") -> None:
    """Refuse ``what`` if it needs more than ``limit`` bytes (one line)."""
    lim = parse_size(limit)
    if need > lim:
        src = "--max-memory" if limit is not None else (
            f"default: {DEFAULT_FRACTION:.0%} of this machine's {fmt(physical_memory())}; "
            f"--max-memory to change it")
        raise QuadsmcError(f"{what}: needs about {fmt(need)} of memory, more than the limit "
                           f"{fmt(lim)} ({src}){'; ' + hint if hint else ''}")


def log_rows(batch) -> int:
    """Rows of the kernel log of one vehicle of ``batch``."""
    from .sim.runner import log_shape
    return log_shape(batch)[1]


def log_bytes(batch, vehicles: int | None = None) -> int:
    """Bytes of the kernel log ``run_batch`` allocates for ``batch`` (its
    controller's columns)."""
    n = len(batch) if vehicles is None else vehicles
    return int(n) * log_rows(batch) * len(batch.columns) * 8
