"""``quadsmc bench``: glue between the command line and ``benchmarks/``.

The measuring code lives in the repository's ``benchmarks/`` folder (beside
``src/``), not in the installed package: ``quadsmc bench`` therefore needs a
source checkout with an editable install (``pip install -e '.[bench]'``),
and loads that folder by path as the package ``quadsmc_benchmarks``.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from ..errors import QuadsmcError

PACKAGE = "quadsmc_benchmarks"
BENCH_FILE = "bench.json"


def benchmarks_dir() -> Path:
    """``<repository>/benchmarks`` for this (editable, src-layout) install."""
    return Path(__file__).resolve().parents[3] / "benchmarks"


def load_benchmarks():
    """The ``benchmarks/`` package, imported from its path."""
    if PACKAGE in sys.modules:
        return sys.modules[PACKAGE]
    where = benchmarks_dir()
    init = where / "__init__.py"
    if not init.is_file():
        raise QuadsmcError(f"quadsmc bench needs the repository's benchmarks/ folder, not found "
                           f"at {where}: run it from a source checkout installed with "
                           f"pip install -e '.[bench]'")
    spec = importlib.util.spec_from_file_location(PACKAGE, init,
                                                  submodule_search_locations=[str(where)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[PACKAGE] = mod
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        sys.modules.pop(PACKAGE, None)
        raise
    return mod


def run_bench(out: Path, quick: bool = False, progress=None) -> tuple[dict, list]:
    """Run the benchmark (``quick``: the tiny smoke-test configuration), write
    ``out/bench.json``; return its content and what to print."""
    from .. import outputs
    bm = load_benchmarks()
    out = Path(out)
    cfg = bm.QUICK if quick else bm.Config()
    # checked (not a foreign folder, writable), locked, its manifest written first
    with outputs.open_output(out, "bench") as o:
        o.claim([BENCH_FILE])
        try:
            res = bm.run(out, cfg, progress=progress)
        except OSError as err:
            raise QuadsmcError(f"output folder '{out}': {err.strerror or err}") from None
    return res, bm.tables(res)
