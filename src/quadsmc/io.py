"""Writing results: whole folders appear at once or not at all."""

from __future__ import annotations

import json
import math
import os
import shutil
import uuid
from contextlib import contextmanager
from pathlib import Path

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


def refuse_cwd(out: Path) -> None:
    """Replacing the current folder (or one above it) would lose it all."""
    here, target = Path.cwd().resolve(), Path(out).resolve()
    if target == here or target in here.parents:
        raise QuadsmcError(f"output folder '{out}': is the current folder or above it; "
                           f"name a sub-folder")


@contextmanager
def atomic_dir(out: Path):
    """Yield a temporary sibling folder; on success it replaces ``out``
    whole; on failure it is removed and ``out`` is left as it was."""
    refuse_cwd(out)
    out = Path(os.path.abspath(out))  # 'a/b/..' gets a real name
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.parent / f".{out.name}.tmp-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    old = None
    try:
        yield tmp
        if out.exists() or out.is_symlink():
            old = out.parent / f".{out.name}.old-{uuid.uuid4().hex[:8]}"
            os.replace(out, old)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None and not out.exists():
            os.replace(old, out)  # put the previous results back
        raise
    if old is not None:
        if old.is_dir() and not old.is_symlink():
            shutil.rmtree(old, ignore_errors=True)
        else:
            old.unlink(missing_ok=True)
