"""``python -m benchmarks [--out DIR] [--quick]`` from the repository root: the
same as ``quadsmc bench``."""

import argparse
from pathlib import Path

from rich.console import Console
from rich.table import Table
from rich.text import Text

from .run_bench import QUICK, Config, TableData, run, tables

parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
parser.add_argument("--out", type=Path, default=Path("quadsmc-out/bench"))
parser.add_argument("--quick", action="store_true", help="tiny horizons (a smoke test)")
args = parser.parse_args()
res = run(args.out, QUICK if args.quick else Config())
console = Console()
for item in tables(res):
    if isinstance(item, TableData):
        t = Table(title=Text(item.title))
        for c in item.columns:
            t.add_column(Text(c), overflow="fold")
        for k, row in enumerate(item.rows):
            st = item.styles[k] if item.styles else [None] * len(row)
            t.add_row(*(Text(c, style=s or "") for c, s in zip(row, st)))
        console.print(t)
    else:
        console.print(item, markup=False, highlight=False, soft_wrap=True)
console.print(f"bench.json in {args.out}", markup=False, highlight=False)
