"""The ``quadsmc`` command line."""

from __future__ import annotations

import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table
from rich.text import Text

from .errors import QuadsmcError

# help text is plain (no Rich markup: "[controller]" and "[s]" stay as written)
app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="quadsmc: robust control of quadrotor UAVs (thesis ASMC and beyond).",
                  pretty_exceptions_enable=False, rich_markup_mode=None)
# no emoji codes (":b:" stays ":b:"); user text is printed with markup=False or escaped
out_console = Console(emoji=False)
err_console = Console(stderr=True, emoji=False)


def _fail(msg: str) -> None:
    err_console.print(f"[bold red]error:[/] {escape(msg)}", highlight=False, soft_wrap=True)
    raise typer.Exit(2)


@contextmanager
def _user_errors(scenario: str):
    """Input problems as one line and exit status 2, never a traceback."""
    try:
        yield
    except QuadsmcError as err:
        _fail(str(err))
    except UnicodeDecodeError:
        _fail(f"scenario file {scenario!r}: not a text (UTF-8) file")
    except MemoryError:
        _fail(_OOM)
    except OSError as err:
        _fail(f"scenario {scenario!r}: {err.strerror or err}")


_OOM = ("out of memory (the estimate before the run was too low): lower --max-memory, or "
        "shorten duration, raise log_dt, run fewer cases or candidates")


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _show_table(title: str, columns: list[str], rows: list[list[str]],
                styles: list[list[str | None]] | None = None) -> None:
    """A table of plain text (never markup): on a terminal a Rich table that
    folds cells to fit its width; off a terminal (a pipe, a file) a Markdown
    table, every cell whole."""
    if not out_console.is_terminal:
        lines = [f"**{_md_cell(title)}**", "",
                 "| " + " | ".join(_md_cell(c) for c in columns) + " |",
                 "|" + "|".join("---" for _ in columns) + "|"]
        lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
        out_console.print("\n".join(lines), markup=False, highlight=False, soft_wrap=True)
        return
    table = Table(title=Text(title))
    for col in columns:
        table.add_column(Text(col), overflow="fold")
    for k, row in enumerate(rows):
        st = styles[k] if styles else [None] * len(row)
        table.add_row(*(Text(str(c), style=s or "") for c, s in zip(row, st)))
    out_console.print(table)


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


#: the --max-memory option of every command that allocates flights
Scheduler = Annotated[Optional[str], typer.Option(
    help="run the batches on this dask.distributed scheduler (e.g. tcp://host:8786; workers: "
         "`dask worker ADDRESS`); docs/dask.md")]
Workers = Annotated[Optional[int], typer.Option(
    help="run the batches on N local single-threaded Dask worker processes")]
MaxMemory = Annotated[Optional[str], typer.Option(
    "--max-memory", help="refuse (before allocating) if the estimated peak memory is above "
                         "this, e.g. 2G, 500M (default: half the machine's memory)")]


def _max_memory(text: Optional[str]) -> Optional[int]:
    """--max-memory as bytes (None: the default limit); a bad size is one line."""
    if text is None:
        return None
    from .memory import parse_size
    try:
        return parse_size(text)
    except QuadsmcError as err:
        _fail(str(err))


@app.command()
def run(
    scenario: Annotated[str, typer.Argument(help="packaged scenario name or a TOML file")],
    mode: Annotated[Optional[str], typer.Option(help="ideal | physical")] = None,
    set_: Annotated[Optional[list[str]], typer.Option("--set", help="override, e.g. params.m=0.6")] = None,
    out: Annotated[Optional[Path], typer.Option(help="output folder")] = None,
    gains: Annotated[Optional[Path], typer.Option(
        "--gains", help="TOML file whose [controller] table (gains and options, e.g. "
                        "quadsmc tune's best-gains.toml) overrides the scenario's; --set "
                        "still wins")] = None,
    max_memory: MaxMemory = None,
) -> None:
    """Run a scenario: writes trajectory.csv and metrics.json (one folder per case)."""
    from .studies.run import run_scenario
    with _user_errors(scenario):
        summary = run_scenario(scenario, sets=set_ or [], mode=mode, out=out, gains=gains,
                               max_memory=_max_memory(max_memory))
    rows = []
    for c in summary["cases"]:
        ch = c["channels"]
        g = lambda k, m: ch.get(k, {}).get(m)  # noqa: E731
        rows.append([c["case"], c["status"], _fmt(c["t_end"]),
                     _fmt(g("z", "settling_time")), _fmt(g("z", "overshoot")),
                     _fmt(g("x", "max_abs_error")), _fmt(g("y", "max_abs_error")),
                     _fmt(g("psi", "max_abs_error")), _fmt(c["peaks"]["U1_max"])])
    _show_table(f"{summary['scenario']} ({summary['mode']} mode)",
                ["case", "status", "t_end", "z_ts[s]", "z_os[%]", "ex[m]", "ey[m]",
                 "epsi[rad]", "U1max[N]"], rows)
    out_console.print(f"z_ts: 2 % settling time, z_os: overshoot, e*: max |error| after "
                      f"t = {summary['t_from']} s; written to {summary['out']}",
                      markup=False, highlight=False, soft_wrap=True)


@app.command()
def reproduce(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("quadsmc-out/reproduce"),
    quick: Annotated[bool, typer.Option(help="short horizons (for tests)")] = False,
    update_readme: Annotated[Optional[Path], typer.Option(
        help="rewrite the claims table of this README from claims.json")] = None,
    max_memory: MaxMemory = None,
) -> None:
    """Run every thesis scenario in ideal and physical mode; write the figures,
    claims.json / claims.md (C1-C12 measured and judged) and metrics.csv."""
    from .studies.reproduce import CLAIM_MODES as MODES, reproduce as run_reproduce
    try:
        res = run_reproduce(out, quick=quick, max_memory=_max_memory(max_memory))
    except QuadsmcError as err:
        _fail(str(err))
    except MemoryError:
        _fail(_OOM)
    columns = ["id", "claim"] + [x for m in MODES for x in (f"{m}: measured", m)]
    colour = {"holds": "green", "does not hold": "red"}
    rows, styles = [], []
    for c in res["claims"]:
        cells, st = [c["id"], c["claim"]], [None, None]
        for m in MODES:
            e = c["modes"][m]
            cells += [e["value"], e["verdict"]]
            st += [None, colour.get(e["verdict"], "yellow")]
        rows.append(cells)
        styles.append(st)
    _show_table("the thesis's claims, measured", columns, rows, styles)
    if update_readme is not None:
        from .report.readme import update_readme as upd
        upd(update_readme, out)
    _write_report(Path(res["out"]))
    out_console.print(f"{res['figures']} figures, claims.json, claims.md, metrics.csv in "
                      f"{res['out']} ({res['total_s']:.1f} s, simulation {res['sim_s']:.1f} s)",
                      markup=False, highlight=False, soft_wrap=True)


@app.command()
def scenarios() -> None:
    """List the packaged scenarios."""
    from .scenarios import list_packaged
    _show_table("packaged scenarios", ["name", "description"],
                [[name, desc] for name, desc in list_packaged().items()])


def _parameter_rows(model, value, prefix: str = ""):
    """(name, value, meaning) of a parameter model's fields as ``value`` (the
    controller's defaults, presets resolved) has them; nested option models
    expanded (``liftoff.height``)."""
    import typing

    from pydantic import BaseModel
    for key, f in model.model_fields.items():
        if key == "name":
            continue
        v = getattr(value, key, None) if value is not None else None
        sub = [a for a in typing.get_args(f.annotation) or (f.annotation,)
               if isinstance(a, type) and issubclass(a, BaseModel)]
        doc = (sub[0].__doc__ or "").strip().split("\n")[0] if sub else ""
        shown = "(off)" if sub and v is None else "" if sub else (
            "(required)" if value is None and f.is_required() else repr(v))
        if v == {} and hasattr(value, "gain_set") and key in type(value.gain_set()).model_fields:
            # a gain block left to the preset: the preset's values
            shown = ", ".join(f"{ch} {g:g}" for ch, g in getattr(value.gain_set(), key).items())
        yield prefix + key, shown, f.description or doc
        if sub:
            yield from _parameter_rows(sub[0], v, prefix + key + ".")


@app.command()
def controllers(
    name: Annotated[Optional[str], typer.Argument(help="one controller (default: all)")] = None,
) -> None:
    """List the registered controllers with their parameters, units and presets."""
    from .control.registry import CONTROLLERS, get
    with _user_errors(name or ""):
        specs = [get(name)] if name else list(CONTROLLERS.values())
    for spec in specs:
        rows = [list(r) for r in _parameter_rows(spec.params_model, spec.params_model())]
        _show_table(f"{spec.name}: {spec.description}", ["parameter", "default",
                                                          "meaning [unit]"], rows)
        extra = []
        if spec.presets:
            extra.append("presets: " + ", ".join(f"{k} = {v}" for k, v in spec.presets.items()))
        if spec.tunable:
            extra.append("tuned by default (quadsmc tune): " + ", ".join(spec.tunable))
        if spec.estimator != "none":
            extra.append(f"estimator (without an [estimator] table): {spec.estimator}")
        extra.append(f"info columns: {', '.join(spec.info.columns()) or '(none)'}")
        for line in extra:
            out_console.print(line, markup=False, highlight=False, soft_wrap=True)
        out_console.print()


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
    max_memory: MaxMemory = None,
    scheduler: Scheduler = None,
    workers: Workers = None,
) -> None:
    """Sweep a scenario over a grid (and Monte Carlo draws): writes results.parquet
    (one row per case: parameters, status, metrics from a 100 Hz log) and
    robustness-map.png; an interrupted sweep run again resumes."""
    from .studies.distributed import open_pool
    from .studies.sweep import RichProgress, plan_sweep, run_sweep
    try:
        with _user_errors(scenario):
            plan = plan_sweep(scenario, sets=set_ or [], mode=mode, grid=grid or [],
                              monte_carlo=monte_carlo, seed=seed,
                              max_memory=_max_memory(max_memory))
            if plan.dropped_cases:
                err_console.print(f"note: the scenario's {plan.dropped_cases} [[cases]] are not "
                                  f"swept; the grid defines the cases", markup=False,
                                  highlight=False, soft_wrap=True)
            with open_pool(scheduler, workers) as pool, RichProgress(err_console) as progress:
                res = run_sweep(plan, out=out, chunk=chunk, metric=metric, progress=progress,
                                pool=pool)
    except KeyboardInterrupt:
        err_console.print("interrupted: finished chunks are kept; run the same command again "
                          "to resume", markup=False, highlight=False, soft_wrap=True)
        raise typer.Exit(130)
    st = res["status"]
    out_console.print(f"{res['cases']} cases ({res['ran']} run now, {res['reused']} from earlier "
                      f"parts): {st['finished']} finished, {st['diverged']} diverged, "
                      f"{st['left-envelope']} left the envelope, {st.get('grounded', 0)} "
                      f"grounded, {st.get('saturated', 0)} saturated, "
                      f"{st.get('off-track', 0)} off-track; results.parquet and "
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
    from .studies.bench import run_bench
    try:
        _, shown = run_bench(out, quick=quick, progress=lambda m: err_console.print(
            m, markup=False, highlight=False, soft_wrap=True))
    except QuadsmcError as err:
        _fail(str(err))
    except MemoryError:
        _fail(_OOM)
    for item in shown:
        if isinstance(item, str):
            out_console.print(item, markup=False, highlight=False, soft_wrap=True)
        else:          # the benchmark's TableData
            _show_table(item.title, item.columns, item.rows, item.styles)
    out_console.print(f"bench.json written to {out}", markup=False, highlight=False,
                      soft_wrap=True)


@app.command()
def tune(
    scenarios: Annotated[list[str], typer.Argument(
        help="scenarios (packaged names or TOML files); NAME@CASE,CASE picks cases, "
             "e.g. physical-mass@m0.1,m7")],
    bounds: Annotated[list[str], typer.Option(
        "--bounds", help="LOW:HIGH per parameter, comma-separated (one pair: for all); "
                         "0.3x:3x = multiples of the start value")],
    params: Annotated[Optional[list[str]], typer.Option(
        "--params", help="gains to tune, comma-separated: FIELD.CHANNEL (lam.z, kp.phi), "
                         "FIELD.xy, FIELD.att (phi+theta), FIELD (all six); default: the "
                         "gains the controller declares tunable (quadsmc controllers)")] = None,
    controller: Annotated[Optional[str], typer.Option(
        help="controller of every scenario (default: the scenarios' own)")] = None,
    algorithm: Annotated[str, typer.Option(
        help="ga: the weighted cost; nsga2: the tracking-versus-chattering (or effort) "
             "Pareto front")] = "ga",
    pop: Annotated[int, typer.Option(help="population size")] = 64,
    gens: Annotated[int, typer.Option(help="generations")] = 50,
    seed: Annotated[int, typer.Option(help="seed of the initial draws and the GA")] = 0,
    scale: Annotated[str, typer.Option(help="log | linear: the search coordinates")] = "log",
    w_chat: Annotated[float, typer.Option(help="cost weight of the chattering of U2..U4 "
                                               "[per N m/s]")] = 1.0,
    w_os: Annotated[float, typer.Option(help="cost weight of the z overshoot [per %]")] = 0.05,
    w_psi: Annotated[float, typer.Option(help="cost weight of the yaw ITAE")] = 1.0,
    normalize: Annotated[bool, typer.Option(
        help="divide each flight's cost by its cost with the start gains")] = False,
    fail_penalty: Annotated[float, typer.Option(
        help="cost of a flight that diverged or left the envelope")] = 1e3,
    fail_per_s: Annotated[float, typer.Option(
        help="and per second of flight it did not fly")] = 100.0,
    objective2: Annotated[str, typer.Option(
        help="nsga2's second objective: chattering | effort")] = "chattering",
    mode: Annotated[Optional[str], typer.Option(help="ideal | physical")] = None,
    set_: Annotated[Optional[list[str]], typer.Option(
        "--set", help="override for every scenario, e.g. duration=10")] = None,
    out: Annotated[Optional[Path], typer.Option(help="output folder")] = None,
    max_memory: MaxMemory = None,
    scheduler: Scheduler = None,
    workers: Workers = None,
) -> None:
    """Tune controller gains with a genetic algorithm (pymoo), every candidate flown on
    every scenario case by the batched kernel: writes best-gains.toml (for quadsmc run
    --gains), history.csv, convergence.png (pareto.png with nsga2); checkpoints every
    generation, and the same command run again resumes."""
    import time
    from .studies.distributed import open_pool
    from .studies.tune import Weights, plan_tune, run_tune
    t0 = time.perf_counter()
    label = scenarios[0] if scenarios else "-"
    try:
        with _user_errors(label):
            plan = plan_tune(scenarios, params, bounds, controller=controller,
                             algorithm=algorithm, pop=pop, gens=gens, seed=seed, scale=scale,
                             weights=Weights(w_chat=w_chat, w_os=w_os, w_psi=w_psi,
                                             fail_penalty=fail_penalty, fail_per_s=fail_per_s,
                                             normalize=normalize),
                             objective2=objective2, sets=set_ or [], mode=mode)
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)
            with open_pool(scheduler, workers) as pool, Progress(
                    TextColumn("[bold]tune[/]"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("generations  best {task.fields[best]}"),
                    TimeElapsedColumn(), TimeRemainingColumn(), console=err_console) as bar:
                task = None

                def progress(gen, total, best):
                    nonlocal task
                    b = "-" if best is None else f"{best:.5g}"
                    if task is None:
                        task = bar.add_task("tune", total=total, completed=gen, best=b)
                    else:
                        bar.update(task, completed=gen, best=b)
                res = run_tune(plan, out=out, progress=progress,
                               max_memory=_max_memory(max_memory), pool=pool)
    except KeyboardInterrupt:
        err_console.print("interrupted: the last generation's checkpoint is kept; run the same "
                          "command again to resume", markup=False, highlight=False,
                          soft_wrap=True)
        raise typer.Exit(130)
    if res["note"]:
        err_console.print(f"note: {res['note']}", markup=False, highlight=False, soft_wrap=True)
    _show_table(f"tuned {plan.algorithm}: {', '.join(plan.specs)}",
                ["param", "start", "low", "high", "best"],
                [[p["name"], *(_fmt(float(p[k])) for k in ("start", "low", "high", "best"))]
                 for p in res["params"]])
    red = res["reduction"]
    files = "best-gains.toml, history.csv, convergence.png" + (
        ", pareto.png" if plan.algorithm == "nsga2" else "")
    less = (" (no improvement: the start gains are written)" if not res.get("improved", True)
            else f" ({100 * red:.1f} % less)" if red is not None else "")
    resumed = ("" if not res["resumed_at_gen"] else
               " (all from the checkpoint)" if res["resumed_at_gen"] == plan.gens else
               f" (resumed after generation {res['resumed_at_gen']})")
    out_console.print(
        f"cost {res['start_cost']:.6g} (start gains) -> {res['best_cost']:.6g}{less} over "
        f"{len(plan.flights)} flights; {res['evals']} candidates{resumed}; "
        f"{files} in {res['out']} ({time.perf_counter() - t0:.1f} s)",
        markup=False, highlight=False, soft_wrap=True)


@app.command()
def compare(
    controllers: Annotated[Optional[list[str]], typer.Argument(
        help="controllers to compare (default: every registered closed-loop controller; "
             "quadsmc controllers lists them)", show_default=False)] = None,
    scenarios: Annotated[str, typer.Option(
        "--scenarios", help="comma-separated scenarios (packaged names or TOML files)")
    ] = "physical-nominal,physical-wind,physical-mass,physical-noise",
    mode: Annotated[Optional[str], typer.Option(
        help="ideal | physical (default: each scenario's own; the defaults are physical)")
    ] = None,
    set_: Annotated[Optional[list[str]], typer.Option(
        "--set", help="override for every scenario and controller, e.g. duration=10")] = None,
    out: Annotated[Optional[Path], typer.Option(
        help="output folder (default quadsmc-out/compare/<slug>)")] = None,
    gains: Annotated[Optional[list[str]], typer.Option(
        "--gains", help="CONTROLLER=FILE: also fly CONTROLLER with this gains file (e.g. "
                        "quadsmc tune's best-gains.toml) instead of tuning it (repeatable)")
    ] = None,
    tune: Annotated[bool, typer.Option(
        "--tune", help="also tune every controller with quadsmc tune's GA (the same budget, "
                       "seed and cost for each) and score its best gains")] = False,
    tune_pop: Annotated[int, typer.Option("--tune-pop", help="GA population (--tune)")] = 32,
    tune_gens: Annotated[int, typer.Option("--tune-gens", help="GA generations (--tune)")
                         ] = 20,
    seed: Annotated[int, typer.Option(help="seed of the GA (--tune)")] = 0,
    tune_bounds: Annotated[str, typer.Option(
        "--tune-bounds", help="bounds of every tuned gain (--tune), LOW:HIGH; 0.3x:3x = "
                              "multiples of the default")] = "0.3x:3x",
    tune_out: Annotated[Optional[Path], typer.Option(
        "--tune-out", help="folder of the tune folders, one per controller (default: "
                           "OUT-tunes beside the output folder); a tune run again resumes")
    ] = None,
    grid: Annotated[Optional[list[str]], typer.Option(
        "--grid", help="robustness grid axes on physical-nominal, as quadsmc sweep's "
                       "(repeatable; default mass=0.1,0.3,0.5,1,3,7 and wind=-3:3:7)")] = None,
    robustness: Annotated[bool, typer.Option(
        "--robustness/--no-robustness", help="fly the robustness grid")] = True,
    update_readme: Annotated[Optional[Path], typer.Option(
        help="rewrite the compare section (<!-- compare:start/end -->) of this README")
    ] = None,
    max_memory: MaxMemory = None,
    scheduler: Scheduler = None,
    workers: Workers = None,
) -> None:
    """The leaderboard: every controller flies the same scenarios (plant, reference,
    wind), scored by the same code as quadsmc run; writes leaderboard.csv/.parquet/.md,
    claims.md/.json (C1-C11 per controller), robustness maps, overlay figures and
    compare.json."""
    from .studies.compare import DEFAULT_GRID, TuneSettings, plan_compare, run_compare
    from .studies.distributed import open_pool
    lim = _max_memory(max_memory)
    if grid and not robustness:
        _fail("--grid with --no-robustness: the grid would not be flown; drop one")
    try:
        with _user_errors(scenarios):
            plan = plan_compare(
                controllers, scenarios, mode=mode, sets=set_ or [], out=out, gains=gains,
                tune=TuneSettings(tune_pop, tune_gens, seed, tune_bounds) if tune else None,
                grid=(grid or list(DEFAULT_GRID)) if robustness else None,
                tune_out=tune_out, max_memory=lim)
            for note in plan.notes:
                err_console.print(f"note: {note}", markup=False, highlight=False,
                                  soft_wrap=True)
            with open_pool(scheduler, workers) as pool:
                res = run_compare(plan, max_memory=lim, pool=pool,
                                  progress=lambda m: err_console.print(
                                      m, markup=False, highlight=False, soft_wrap=True))
            if update_readme is not None:
                from .report.compare import update_readme as upd
                upd(update_readme, Path(res["out"]))
    except KeyboardInterrupt:
        err_console.print("interrupted: nothing was written (a tune keeps its checkpoint and "
                          "resumes)", markup=False, highlight=False, soft_wrap=True)
        raise typer.Exit(130)
    table = res["table"]
    rows = []
    for key, df in table.groupby("entry", sort=False):
        held = sum(c["modes"][key]["verdict"] == "holds" for c in res["claims"])
        rob = res["robustness"].get(key)
        rows.append([key, str(df["gains"].iloc[0]),
                     f"{int((df['status'] == 'finished').sum())}/{len(df)}",
                     _fmt(float(df["pos_max_error"].max())), _fmt(float(df["pos_rmse"].max())),
                     "-" if rob is None else f"{rob:.0%}", f"{held}/{len(res['claims'])}"])
    _show_table("quadsmc compare", ["entry", "gains", "finished", "worst e_pos[m]",
                                    "worst rms e_pos[m]", "robust", "claims held"], rows)
    _write_report(Path(res["out"]))
    out_console.print(f"leaderboard.md/.csv/.parquet, claims.md/.json, compare.json and "
                      f"{res['figures']} figures in {res['out']} ({res['total_s']:.1f} s, "
                      f"simulation {res['sim_s']:.1f} s)", markup=False, highlight=False,
                      soft_wrap=True)
@contextmanager
def _folder_errors(folder: Path):
    """report / export: problems with the folder as one line, exit status 2."""
    try:
        yield
    except QuadsmcError as err:
        _fail(str(err))
    except MemoryError:
        _fail(_OOM)
    except OSError as err:
        _fail(f"folder '{folder}': {err.strerror or err}"
              f"{' (' + str(err.filename) + ')' if err.filename else ''}")


def _write_report(folder: Path) -> None:
    """reproduce / compare: their folder's report.html too (docs/report.md)."""
    from .report.html import write_report
    with _folder_errors(folder):
        res = write_report(folder)
    out_console.print(f"{res['path']} written ({res['bytes'] / 2 ** 20:.1f} MiB)",
                      markup=False, highlight=False, soft_wrap=True)


@app.command()
def report(
    folder: Annotated[Path, typer.Argument(help="an output folder of quadsmc run, sweep, "
                                                "tune, reproduce or compare")],
) -> None:
    """Write DIR/report.html: one self-contained page (plotly inline, opens offline) with
    the folder's time series, 3D flight animation, robustness map, claims or leaderboard
    (docs/report.md)."""
    from .report.html import write_report
    with _folder_errors(folder):
        res = write_report(folder)
    rates = res["rates"]
    shown = ", ".join(x for x in (
        f"time series {rates['series']:.3g} Hz" if "series" in rates else "",
        f"animation {rates['anim']:.3g} frames/s" if "anim" in rates else "") if x)
    out_console.print(f"{res['path']} written ({res['bytes'] / 2 ** 20:.1f} MiB, "
                      f"{res['seconds']:.2f} s" + (f"; {shown}" if shown else "") + ")",
                      markup=False, highlight=False, soft_wrap=True)


@app.command()
def export(
    folder: Annotated[Path, typer.Argument(help="an output folder holding flights "
                                                "(trajectory.csv): quadsmc run, compare")],
    format_: Annotated[str, typer.Option("--format", help="mat (MATLAB v5: t, x, U, "
                                                          "U_applied, ref, metrics, scenario) "
                                                          "| parquet")] = "mat",
) -> None:
    """Write each flight of DIR (trajectory, metrics, resolved scenario) as flight.mat or
    flight.parquet beside its trajectory.csv (docs/export.md)."""
    from .report.export import export_folder
    with _folder_errors(folder):
        res = export_folder(folder, format_)
    out_console.print(f"{res['flights']} flight(s) exported: "
                      + ", ".join(str(Path(folder) / f) for f in res["files"]),
                      markup=False, highlight=False, soft_wrap=True)


def main() -> None:
    try:
        app()
    except QuadsmcError as err:  # pragma: no cover - commands catch their own
        err_console.print(f"error: {err}", markup=False, highlight=False, soft_wrap=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
