"""quadsmc's speed benchmark (``quadsmc bench``, or ``python -m benchmarks`` from
the repository root).  See README.md beside this file."""

from .run_bench import KEYS, QUICK, Config, run, tables  # noqa: F401
