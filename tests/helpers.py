"""Shared test helpers (imported by the test modules)."""

import shutil
import sys
from pathlib import Path


def quadsmc_script() -> str:
    """The installed ``quadsmc`` console script beside this interpreter."""
    exe = Path(sys.executable).parent / "quadsmc"
    if exe.is_file():
        return str(exe)
    found = shutil.which("quadsmc")
    assert found, "the quadsmc console script is not installed"
    return found
