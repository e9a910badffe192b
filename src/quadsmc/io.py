"""Writing results: files appear whole or not at all (the folders: quadsmc.outputs)."""

from __future__ import annotations

import json
import math
import os
import uuid
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .errors import QuadsmcError


def _clean(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item"):  # numpy scalar
        return _clean(obj.item())
    return obj


def write_json(path: Path, data) -> None:
    """JSON with non-finite numbers (inf: never settled) written as null."""
    Path(path).write_text(json.dumps(_clean(data), indent=2, allow_nan=False) + "\n")


_CSV_PLAIN = set(",\"\r\n")
_CSV_CHUNK = 4096   # rows formatted per string operation (bounds the memory used)


def write_csv(path: Path, df, float_format: str = "%.9g") -> None:
    """``df.to_csv(path, index=False, float_format=float_format)``, the same
    bytes, several times faster for a frame of float64 columns (the
    trajectories): the whole table goes through one C-level ``%`` per chunk
    instead of one Python call per value.  Anything else goes to pandas."""
    names = [str(c) for c in df.columns]
    plain = (len(names) > 0 and all(dt == np.float64 for dt in df.dtypes)
             and not any(_CSV_PLAIN & set(n) for n in names))
    if not plain:
        df.to_csv(path, index=False, float_format=float_format)
        return
    values = df.to_numpy(dtype=np.float64)
    eol = os.linesep
    row = ",".join([float_format] * values.shape[1]) + eol
    with open(path, "w", newline="") as fh:
        fh.write(",".join(names) + eol)
        for start in range(0, values.shape[0], _CSV_CHUNK):
            block = values[start:start + _CSV_CHUNK]
            text = (row * block.shape[0]) % tuple(block.ravel().tolist())
            if np.isnan(block).any():
                # pandas writes NaN as an empty field; no number's text holds "nan"
                text = text.replace("nan", "")
            fh.write(text)


@contextmanager
def atomic_file(path: Path):
    """Yield a temporary sibling of ``path`` to write; on success it is synced
    to disk and renamed to ``path``, on failure removed (``path`` untouched)."""
    path = Path(path)
    # the pid in the name: the next writer removes the temporaries of dead processes
    tmp = path.parent / f".tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}-{path.name}"
    try:
        yield tmp
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def on_out(out: Path, fn, *args):
    """``fn(*args)``, an OS error on the output folder ``out`` as one line."""
    try:
        return fn(*args)
    except OSError as err:
        raise QuadsmcError(f"output folder '{out}': {err.strerror or err}"
                           f"{' (' + str(err.filename) + ')' if err.filename else ''}") from None


def save_png(fig, path: Path) -> None:
    """Save a matplotlib figure as ``path`` atomically and close it."""
    import matplotlib.pyplot as plt
    try:
        with atomic_file(path) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
