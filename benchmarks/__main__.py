"""``python -m benchmarks [--out DIR] [--quick]`` from the repository root: the
same as ``quadsmc bench``."""

import argparse
from pathlib import Path

from rich.console import Console

from .run_bench import QUICK, Config, run, tables

parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
parser.add_argument("--out", type=Path, default=Path("quadsmc-out/bench"))
parser.add_argument("--quick", action="store_true", help="tiny horizons (a smoke test)")
args = parser.parse_args()
res = run(args.out, QUICK if args.quick else Config())
console = Console()
for item in tables(res):
    console.print(item)
console.print(f"bench.json in {args.out}", markup=False, highlight=False)
