"""Helpers the studies share: log budget and rate, batch timing, the
package's source hash (results of another version are not reused), TOML
values for ``--set`` overrides."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np

from ..errors import QuadsmcError

SWEEP_LOG_DT = 0.01          # s: the log the metrics are computed from (100 Hz)
LOG_BUDGET = 256 * 2 ** 20   # bytes of log rows per batch at most (chunks shrink to fit)


def timing(b) -> tuple:
    return (b.dt, b.n_steps, b.ctrl_every, b.log_every, tuple(np.asarray(b.env).tolist()))


def source_hash() -> str:
    """The package's source: results of another version are not reused."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parent.parent
    for f in sorted(root.rglob("*.py")):
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    for f in sorted(root.rglob("*.toml")):
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def toml_value(v) -> str:
    """A TOML value (inline tables and arrays included) of v, floats exactly."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else
                                                   "inf" if v > 0 else "-inf")
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise QuadsmcError(f"{v!r}: not a TOML value")
