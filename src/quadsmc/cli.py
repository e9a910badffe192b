"""The ``quadsmc`` command line."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from .errors import QuadsmcError

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="quadsmc: robust control of quadrotor UAVs (thesis ASMC and beyond).",
                  pretty_exceptions_enable=False)
out_console = Console()
err_console = Console(stderr=True)


def _fail(msg: str) -> None:
    err_console.print(f"[bold red]error:[/] {escape(msg)}", highlight=False, soft_wrap=True)
    raise typer.Exit(2)


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if v != v:
            return "nan"
        if v == float("inf"):
            return "never"
        return f"{v:.4g}"
    return str(v)


@app.command()
def run(
    scenario: Annotated[str, typer.Argument(help="packaged scenario name or a TOML file")],
    mode: Annotated[Optional[str], typer.Option(help="ideal | physical")] = None,
    set_: Annotated[Optional[list[str]], typer.Option("--set", help="override, e.g. params.m=0.6")] = None,
    out: Annotated[Optional[Path], typer.Option(help="output folder")] = None,
) -> None:
    """Run a scenario: writes trajectory.csv and metrics.json (one folder per case)."""
    from .runs import run_scenario
    try:
        summary = run_scenario(scenario, sets=set_ or [], mode=mode, out=out)
    except QuadsmcError as err:
        _fail(str(err))
    except UnicodeDecodeError:
        _fail(f"scenario file {scenario!r}: not a text (UTF-8) file")
    except OSError as err:
        _fail(f"scenario {scenario!r}: {err.strerror or err}")
    table = Table(title=escape(f"{summary['scenario']} ({summary['mode']} mode)"))
    for col in ("case", "status", "t_end", "z_ts[s]", "z_os[%]", "ex[m]", "ey[m]",
                "epsi[rad]", "U1max[N]"):
        table.add_column(col, overflow="fold")  # 'left-en…' would hide the status
    for c in summary["cases"]:
        ch = c["channels"]
        g = lambda k, m: ch.get(k, {}).get(m)  # noqa: E731
        table.add_row(escape(c["case"]), c["status"], _fmt(c["t_end"]),
                      _fmt(g("z", "settling_time")), _fmt(g("z", "overshoot")),
                      _fmt(g("x", "max_abs_error")), _fmt(g("y", "max_abs_error")),
                      _fmt(g("psi", "max_abs_error")),
                      _fmt(c["peaks"]["U1_max"]))
    out_console.print(table)
    out_console.print(f"z_ts: 2 % settling time, z_os: overshoot, e*: max |error| after "
                      f"t = {summary['t_from']} s; written to {summary['out']}",
                      markup=False, highlight=False, soft_wrap=True)


@app.command()
def reproduce(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("quadsmc-out/reproduce"),
    quick: Annotated[bool, typer.Option(help="short horizons (for tests)")] = False,
    update_readme: Annotated[Optional[Path], typer.Option(
        help="rewrite the claims table of this README from claims.json")] = None,
) -> None:
    """Run every thesis scenario in ideal and physical mode; write the figures,
    claims.json / claims.md (C1-C12 measured and judged) and metrics.csv."""
    from .report.reproduce import CLAIM_MODES as MODES, reproduce as run_reproduce
    try:
        res = run_reproduce(out, quick=quick)
    except QuadsmcError as err:
        _fail(str(err))
    table = Table(title="the thesis's claims, measured")
    table.add_column("id")
    table.add_column("claim")
    for m in MODES:
        table.add_column(f"{m}: measured")
        table.add_column(m)
    colour = {"holds": "green", "does not hold": "red"}
    for c in res["claims"]:
        cells = []
        for m in MODES:
            e = c["modes"][m]
            cells += [e["value"], f"[{colour.get(e['verdict'], 'yellow')}]{e['verdict']}[/]"]
        table.add_row(c["id"], c["claim"], *cells)
    out_console.print(table)
    if update_readme is not None:
        from .report.readme import update_readme as upd
        upd(update_readme, out)
    out_console.print(f"{res['figures']} figures, claims.json, claims.md, metrics.csv in "
                      f"{res['out']} ({res['total_s']:.1f} s, simulation {res['sim_s']:.1f} s)")


@app.command()
def scenarios() -> None:
    """List the packaged scenarios."""
    from .scenarios import list_packaged
    table = Table(title="packaged scenarios")
    table.add_column("name")
    table.add_column("description")
    for name, desc in list_packaged().items():
        table.add_row(name, desc)
    out_console.print(table)


@app.command()
def sweep(
    scenario: Annotated[str, typer.Argument(help="packaged scenario name or a TOML file")],
    grid: Annotated[Optional[list[str]], typer.Option(
        "--grid", help="axis name=lo:hi:n or name=v1,v2,...: mass, wind or a scenario "
                       "field such as params.Ixx (repeatable)")] = None,
    monte_carlo: Annotated[int, typer.Option(
        "--monte-carlo", help="N random draws per grid point (mass and inertias +-20 %, "
                              "wind +-1.8 if no wind axis)")] = 0,
    seed: Annotated[int, typer.Option(help="seed of the Monte Carlo draws")] = 0,
    metric: Annotated[str, typer.Option(help="metric of the map, a results column")
                      ] = "pos_max_error",
    chunk: Annotated[int, typer.Option(help="vehicles per batch (and per resumable part)")
                     ] = 256,
    mode: Annotated[Optional[str], typer.Option(help="ideal | physical")] = None,
    set_: Annotated[Optional[list[str]], typer.Option("--set", help="override, e.g. params.m=0.6")] = None,
    out: Annotated[Optional[Path], typer.Option(help="output folder")] = None,
) -> None:
    """Sweep a scenario over a grid (and Monte Carlo draws): writes results.parquet
    (one row per case: parameters, status, metrics from a 100 Hz log) and
    robustness-map.png; an interrupted sweep run again resumes."""
    from .sweep import RichProgress, plan_sweep, run_sweep
    try:
        plan = plan_sweep(scenario, sets=set_ or [], mode=mode, grid=grid or [],
                          monte_carlo=monte_carlo, seed=seed)
        if plan.dropped_cases:
            err_console.print(f"note: the scenario's {plan.dropped_cases} [[cases]] are not "
                              f"swept; the grid defines the cases", markup=False,
                              highlight=False, soft_wrap=True)
        with RichProgress(err_console) as progress:
            res = run_sweep(plan, out=out, chunk=chunk, metric=metric, progress=progress)
    except QuadsmcError as err:
        _fail(str(err))
    except UnicodeDecodeError:
        _fail(f"scenario file {scenario!r}: not a text (UTF-8) file")
    except OSError as err:
        _fail(f"scenario {scenario!r}: {err.strerror or err}")
    except KeyboardInterrupt:
        err_console.print("interrupted: finished chunks are kept; run the same command again "
                          "to resume", markup=False, highlight=False, soft_wrap=True)
        raise typer.Exit(130)
    st = res["status"]
    out_console.print(f"{res['cases']} cases ({res['ran']} run now, {res['reused']} from earlier "
                      f"parts): {st['finished']} finished, {st['diverged']} diverged, "
                      f"{st['left-envelope']} left the envelope; results.parquet and "
                      f"robustness-map.png ({res['metric']}) in {res['out']} "
                      f"({res['total_s']:.1f} s, simulation {res['sim_s']:.1f} s)",
                      markup=False, highlight=False, soft_wrap=True)


@app.command()
def bench(
    out: Annotated[Path, typer.Option(help="output folder (bench.json)")] = Path("quadsmc-out/bench"),
    quick: Annotated[bool, typer.Option(help="tiny horizons and batch: a smoke test, the "
                                             "numbers mean nothing")] = False,
) -> None:
    """Speed benchmark: the thesis ASMC closed loop (thesis-nominal, RK4 at 1 kHz) in
    plain Python, scipy solve_ivp, the quadsmc kernel (1 and 1000 vehicles) and, with
    the optional extra 'bench', RotorPy; prints vehicle-steps/s and ratios, writes
    bench.json (needs the source checkout's benchmarks/ folder)."""
    from .bench import run_bench
    try:
        _, shown = run_bench(out, quick=quick, progress=lambda m: err_console.print(
            m, markup=False, highlight=False, soft_wrap=True))
    except QuadsmcError as err:
        _fail(str(err))
    for item in shown:
        out_console.print(item, soft_wrap=isinstance(item, str))
    out_console.print(f"bench.json written to {out}", markup=False, highlight=False,
                      soft_wrap=True)


def main() -> None:
    try:
        app()
    except QuadsmcError as err:  # pragma: no cover - commands catch their own
        err_console.print(f"error: {err}")
        sys.exit(2)


if __name__ == "__main__":
    main()
