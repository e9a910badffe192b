"""One-line user-facing errors."""

from __future__ import annotations

from pydantic import ValidationError


class QuadsmcError(ValueError):
    """A problem with user input, reported as one line (exit status 2)."""


def one_line(err: ValidationError, prefix: str = "") -> str:
    """The first problem of a pydantic error as 'field = value: reason'."""
    e = err.errors()[0]
    loc = ".".join(str(p) for p in e["loc"] if not isinstance(p, int) or True)
    field = f"{prefix}.{loc}" if prefix and loc else (prefix or loc)
    msg = e["msg"]
    if e["type"] == "extra_forbidden":
        return f"{field}: unknown key"
    if "input" in e and not isinstance(e["input"], dict):
        return f"{field} = {e['input']!r}: {msg.lower()}"
    return f"{field}: {msg.lower()}"
