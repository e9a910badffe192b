"""``quadsmc compare``: the leaderboard.  Every registered controller flies the
same plant, reference and wind, and is scored by the same code.

What is flown
    Each controller (default: every registered controller whose spec is
    ``closed_loop``) on each scenario (default: :data:`DEFAULT_SCENARIOS`),
    with its documented defaults: the scenario's ``[controller]`` table is
    replaced by ``{name = NAME}`` plus the scenario's ``model`` belief when it
    has one (physical-mass tells every controller m = 0.5 kg), as the
    override ``--set controller={ name = "NAME", model = {...} }``; the
    controller's ``mode_defaults`` then fill in per-mode defaults (schema
    ``validate``).  ``quadsmc run SCENARIO --set 'controller=...'`` flies the
    same flight (``compare.json`` lists every entry's overrides).  All cases of
    all scenarios of one controller that share a timing (time step, duration,
    control and log rate, envelope) fly as one kernel batch.

What is scored
    One row per controller x scenario x case (:data:`COLUMNS`), every number
    taken from the flight's ``metrics.json`` summary
    (:func:`quadsmc.studies.run.case_summary`, the dictionary ``quadsmc run``
    writes), by :func:`leaderboard_row`.

Claims
    The thesis claims C1-C11 judged per controller by
    :func:`quadsmc.studies.claims.evaluate_claims`, on the view that
    ``quadsmc reproduce`` builds for its ``physical-asmc`` column
    (:data:`quadsmc.studies.reproduce.PHYSICAL_ASMC`): physical-nominal for
    thesis-nominal, physical-wind for thesis-wind, physical-mass for
    thesis-mass, and for C9-C11 the classical SMC baseline
    ``physical-smc-wind`` (flown once, with its own retuned gains, when
    physical-wind is flown).  A claim whose scenario was not flown is "not
    measurable" (claims.py's verdict, "scenario not run").

Robustness
    Per controller the fraction of a mass x wind grid (default
    :data:`DEFAULT_GRID` on :data:`ROBUSTNESS_SCENARIO`, the wind a step from
    5 s to 15 s) whose flights end with status ``finished``
    (:func:`quadsmc.status.flight_status`, what a sweep's map marks as not
    failed), planned and flown by :mod:`quadsmc.studies.sweep`
    (``plan_sweep``, ``run_chunk``) and mapped by its ``draw_map``.

Fairness
    ``--tune``: each controller is also tuned by :mod:`quadsmc.studies.tune`
    (its declared tunable gains, bounds ``0.3x:3x``, the same GA budget, seed
    and cost for every controller, over the same scenarios) and flown again
    with its best gains; ``--gains NAME=FILE`` flies an existing
    ``best-gains.toml`` instead of tuning NAME.
"""

from __future__ import annotations

import json
import math
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import QuadsmcError
from ..io import write_json
from .. import memory, outputs
from .common import LOG_BUDGET, timing, toml_value

DEFAULT_SCENARIOS = ("physical-nominal", "physical-wind", "physical-mass", "physical-noise")
ROBUSTNESS_SCENARIO = "physical-nominal"
#: plant mass [kg] x wind step [rad/s^2, m/s^2 on roll, pitch, yaw, z; 5-15 s]
DEFAULT_GRID = ("mass=0.1,0.3,0.5,1,3,7", "wind=-3:3:7")
ROBUSTNESS_METRIC = "pos_max_error"     # the map's colour (its crosses: the failures)
#: the classical SMC of C9-C11 (reproduce's physical-asmc column uses the same)
SMC_BASELINE = "physical-smc-wind"
CLAIM_IDS = tuple(f"C{k}" for k in range(1, 12))
TUNE_BOUNDS = "0.3x:3x"
OVERLAY_DT = 0.01                       # s: overlay curves are drawn from a 100 Hz subsample
OVERLAY_COLUMNS = ("t", "x", "y", "z", "psi", "x_ref", "y_ref", "z_ref", "psi_ref")
SPEC_NAME = "compare.json"
COMMAND = "compare"

#: leaderboard columns: name -> (unit, window, meaning); the numbers of metrics.json
COLUMNS: dict[str, tuple[str, str, str]] = {
    "z_settling_time": ("s", "whole flight", "z 2 % settling time: first time after which "
                        "|z - z_ref| stays within 2 % of the step (metrics.json "
                        "channels.z.settling_time; inf: never)"),
    "z_overshoot": ("%", "whole flight", "z overshoot beyond the final reference, percent "
                    "of the step (channels.z.overshoot)"),
    "pos_max_error": ("m", "t >= t_from", "max over x, y, z of max |ref - y| "
                      "(channels.{x,y,z}.max_abs_error; as a sweep's pos_max_error)"),
    "pos_rmse": ("m", "t >= t_from", "RMS of the position error |p - p_ref|: "
                 "sqrt(rmse_x^2 + rmse_y^2 + rmse_z^2) (channels.{x,y,z}.rmse)"),
    "psi_max_error": ("rad", "t >= t_from", "max |psi_ref - psi| "
                      "(channels.psi.max_abs_error)"),
    "psi_rmse": ("rad", "t >= t_from", "RMS of psi_ref - psi (channels.psi.rmse)"),
    "wind_recovery": ("s", "5 s after each step", "disturbed flights only: worse of the times "
                      "after the step comes on and goes off until |e_x|, |e_y|, |e_z| <= "
                      "0.01 m for good (claim C6's measure; disturbance_recovery.worst; "
                      "inf: not back within 5 s)"),
    "effort_U1": ("N^2 s", "t >= t_from", "integral of U1^2 dt (channels.z.effort)"),
    "effort_U234": ("(N m)^2 s", "t >= t_from", "integral of U2^2 + U3^2 + U4^2 dt "
                    "(channels.{phi,theta,psi}.effort summed)"),
    "chattering": ("N m/s", "t >= t_from", "total variation per second of U2 + U3 + U4 "
                   "(channels.{phi,theta,psi}.chattering summed; the tune's and C11's "
                   "chattering)"),
    "saturation_fraction": ("-", "t >= t_from", "fraction of samples with the actuator at "
                            "its limit (saturation_fraction; status saturated above 0.5)"),
    "U1_max": ("N", "whole flight", "peak commanded total thrust U1 (peaks.U1_max)"),
    "t_end": ("s", "-", "time of the last logged sample (t_end)"),
}
#: the metric columns the winners are picked on (lower is better for each)
WINNER_METRICS = tuple(c for c in COLUMNS if c != "t_end")
ID_COLUMNS = ("entry", "controller", "gains", "scenario", "case", "status", "kernel_status",
              "t_from")


# --------------------------------------------------------------------------- #
# the plan
# --------------------------------------------------------------------------- #
@dataclass
class Entry:
    """One column of the leaderboard: a controller with a set of gains."""

    key: str                        # "pd", "pd (tuned)"
    controller: str
    gains: str                      # "default" | "tuned (...)" | "gains file ..."
    gains_sets: list[str] = field(default_factory=list)   # controller.* of a gains file
    gains_file: str | None = None
    sets: dict[str, list[str]] = field(default_factory=dict)   # per scenario: every --set


@dataclass
class TuneSettings:
    pop: int = 32
    gens: int = 20
    seed: int = 0
    bounds: str = TUNE_BOUNDS


@dataclass
class ComparePlan:
    controllers: list[str]
    scenarios: list[str]            # as given (packaged names or files)
    mode: str | None
    sets: list[str]                 # --set, for every scenario and controller
    grid: list[str] | None          # None: no robustness grid
    tune: TuneSettings | None
    gains_files: dict[str, Path]
    out: Path
    tune_root: Path
    entries: list[Entry]
    tune_plans: dict = field(default_factory=dict)       # controller -> TunePlan
    notes: list[str] = field(default_factory=list)
    baseline: bool = False          # physical-smc-wind flown for C9-C11


def parse_controllers(names: list[str] | None) -> list[str]:
    """The controllers named (checked), or every closed-loop one."""
    from ..control.registry import CONTROLLERS
    if not names:
        return [n for n, s in CONTROLLERS.items() if s.closed_loop]
    seen = []
    for n in names:
        if n not in CONTROLLERS:
            raise QuadsmcError(f"controller {n!r}: unknown; allowed: {', '.join(CONTROLLERS)}")
        if n in seen:
            raise QuadsmcError(f"controller {n!r}: named twice")
        seen.append(n)
    return seen


def parse_scenarios(text: str | list[str] | None) -> list[str]:
    """``a,b,c`` as scenario names (packaged, or TOML files that exist)."""
    from ..scenarios.schema import list_packaged
    items = [text] if isinstance(text, str) else list(text or [])
    names = [p.strip() for it in items for p in it.split(",") if p.strip()]
    if not names:
        raise QuadsmcError(f"--scenarios: empty; allowed: {', '.join(list_packaged())} or "
                           f"TOML files")
    packaged = list_packaged()
    for n in names:
        is_file = n.endswith(".toml") or "/" in n or Path(n).exists()
        if not is_file and n not in packaged:
            raise QuadsmcError(f"--scenarios {n!r}: not a packaged scenario; allowed: "
                               f"{', '.join(packaged)} or a TOML file")
        if is_file and not Path(n).is_file():
            raise QuadsmcError(f"--scenarios {n!r}: no such file")
    dup = [n for n in names if names.count(n) > 1]
    if dup:
        raise QuadsmcError(f"--scenarios {dup[0]!r}: named twice")
    return names


def parse_gains(items: list[str] | None, controllers: list[str]) -> dict[str, Path]:
    """``--gains NAME=FILE`` items, each a gains file of a compared controller."""
    from .run import gains_sets
    out: dict[str, Path] = {}
    for it in items or []:
        name, sep, path = it.partition("=")
        name, path = name.strip(), path.strip()
        if not sep or not name or not path:
            raise QuadsmcError(f"--gains {it!r}: expected CONTROLLER=FILE, e.g. "
                               f"pd=quadsmc-out/tunes/x/best-gains.toml")
        if name not in controllers:
            raise QuadsmcError(f"--gains {it!r}: controller {name!r} is not compared; "
                               f"allowed: {', '.join(controllers)}")
        if name in out:
            raise QuadsmcError(f"--gains {it!r}: controller {name!r} given twice")
        named = [s for s in gains_sets(Path(path)) if s.startswith("controller.name=")]
        if named and json.loads(named[0].split("=", 1)[1]) != name:
            raise QuadsmcError(f"--gains {it!r}: the file's controller is "
                               f"{named[0].split('=', 1)[1]}, not {name!r}")
        out[name] = Path(path)
    return out


def table_set(label: str, controller: str) -> str:
    """The ``--set`` that replaces scenario ``label``'s ``[controller]`` table
    by ``{name = controller}`` plus the scenario's ``model`` belief."""
    from ..scenarios.schema import _read
    data, _ = _read(label)
    ctrl = data.get("controller")
    table: dict = {"name": controller}
    if isinstance(ctrl, dict) and isinstance(ctrl.get("model"), dict) and ctrl["model"]:
        table["model"] = ctrl["model"]
    return f"controller={toml_value(table)}"


def entry_sets(plan: ComparePlan, e: Entry, label: str) -> list[str]:
    """Every ``--set`` of entry ``e``'s flight of ``label``: the table, then the
    gains file's entries, then the user's ``--set`` (which win)."""
    return [table_set(label, e.controller)] + list(e.gains_sets) + list(plan.sets)


def load_entry(plan: ComparePlan, e: Entry, label: str):
    from ..scenarios.schema import load
    sets = entry_sets(plan, e, label)
    e.sets[label] = sets
    try:
        return load(label, sets=sets, mode=plan.mode)
    except QuadsmcError as err:
        raise QuadsmcError(f"{e.key} on {label}: {err}") from None


def default_out(scenarios: list[str], modes: list[str], tuned: bool) -> Path:
    name = "default" if tuple(scenarios) == DEFAULT_SCENARIOS else "-".join(
        Path(s).stem for s in scenarios)
    return outputs.default_out("compare", name + ("-tuned" if tuned else ""), "-".join(modes))


def _gains_label(path: Path) -> str:
    """A gains file's label: its tune's budget, seed and cost when the tune.json
    of ``quadsmc tune`` lies beside it."""
    try:
        t = json.loads((Path(path).parent / "tune.json").read_text())
        return (f"tuned (pop {t['pop']} x {t['gens']} gens, seed {t['seed']}, cost "
                f"{t['best_cost']:.4g}; {path})")
    except (OSError, ValueError, KeyError, TypeError):
        return f"gains file {path}"


def plan_compare(controllers: list[str] | None = None, scenarios=DEFAULT_SCENARIOS,
                 mode: str | None = None, sets: list[str] | None = None,
                 out: Path | None = None, gains: list[str] | None = None,
                 tune: TuneSettings | None = None, grid: list[str] | None = DEFAULT_GRID,
                 tune_out: Path | None = None, max_memory=None) -> ComparePlan:
    """Parse and check everything (controllers, scenarios, gains files, the
    grid, the tunes, the memory) before any flight."""
    from ..scenarios.build import build_batch
    from ..scenarios.schema import MODES
    from .sweep import parse_grid, plan_sweep
    from . import tune as tune_mod

    names = parse_controllers(controllers)
    labels = parse_scenarios(scenarios)
    if mode is not None and mode not in MODES:
        raise QuadsmcError(f"--mode {mode!r}: allowed: {', '.join(MODES)}")
    n_grid = 0
    if grid is not None:
        grid = list(grid)
        if not grid:
            raise QuadsmcError("--grid: give at least one axis, e.g. mass=0.1:7:6 (or "
                               "--no-robustness)")
        n_grid = math.prod(len(a.values) for a in parse_grid(grid))
    if tune is not None:
        for k, lo in (("pop", 2), ("gens", 1), ("seed", 0)):
            if getattr(tune, k) < lo:
                raise QuadsmcError(f"--tune-{k} {getattr(tune, k)}: must be >= {lo}")
    gains_files = parse_gains(gains, names)
    entries = [Entry(n, n, "default") for n in names]
    plan = ComparePlan(names, labels, mode, list(sets or []), grid, tune, gains_files,
                       Path("."), Path("."), entries)

    # every default flight resolved (bad --set, a controller that cannot pack: one line)
    scen = {e.key: {lb: load_entry(plan, e, lb) for lb in labels} for e in entries}
    first = scen[entries[0].key]
    plan.baseline = "physical-wind" in labels
    modes = sorted({sc.mode for sc in first.values()})
    plan.out = Path(out) if out is not None else default_out(
        labels, modes, tune is not None or bool(gains_files))
    plan.tune_root = Path(tune_out) if tune_out is not None else plan.out.with_name(
        plan.out.name + "-tunes")

    # gains files: an entry each
    for n, path in gains_files.items():
        from .run import gains_sets
        label = _gains_label(path)
        e = Entry(f"{n} (tuned)" if label.startswith("tuned") else f"{n} (gains file)", n,
                  label, gains_sets(path), str(path))
        scen[e.key] = {lb: load_entry(plan, e, lb) for lb in labels}
        plan.entries.append(e)

    # the tunes: planned now (their errors before any flight), run in run_compare
    if tune is not None:
        for n in names:
            if n in gains_files:
                continue
            try:
                tp = tune_mod.plan_tune(labels, None, tune.bounds, controller=n,
                                        pop=tune.pop, gens=tune.gens, seed=tune.seed,
                                        sets=plan.sets, mode=mode)
            except QuadsmcError as err:
                plan.notes.append(f"{n}: not tuned ({err})")
                continue
            own = {lb: scen[n][lb].controller for lb in labels}
            bad = [lb for lb, sc in zip(labels, tp.scenarios) if sc.controller != own[lb]]
            if bad:
                plan.notes.append(f"{n}: not tuned (quadsmc tune --controller {n} keeps more "
                                  f"of {bad[0]}'s [controller] table than compare flies)")
                continue
            tune_mod.check_memory(tp, max_memory)
            plan.tune_plans[n] = tp

    # memory: the largest entry's logs (and their copies), every entry's overlay
    # curves, the robustness grid (one grid at a time); the tunes checked above
    per_entry = max(sum(memory.log_bytes(build_batch(sc)) for sc in s.values())
                    for s in scen.values())
    need = memory.RUN_COPIES * per_entry
    n_entries = len(plan.entries) + len(plan.tune_plans)
    rows = 0
    for sc in first.values():
        step = sc.log_dt or sc.dt
        k = max(1, int(round(OVERLAY_DT / step)))
        rows += (memory.log_rows(build_batch(sc)) // k + 2) * len(sc.case_list())
    need += n_entries * rows * len(OVERLAY_COLUMNS) * 8
    if grid is not None:
        from .sweep import sweep_bytes
        need += sweep_bytes(n_grid) + LOG_BUDGET
    memory.check(need, max_memory, f"compare of {n_entries} controller entries x "
                 f"{len(labels)} scenarios", "fewer controllers or scenarios, --set "
                 "duration=..., a coarser --grid or --no-robustness")
    if grid is not None:     # the grid on the robustness scenario (its errors before flying)
        plan_sweep(ROBUSTNESS_SCENARIO, sets=robustness_sets(plan, entries[0]), mode=mode,
                   grid=grid, max_memory=max_memory)
    return plan


# --------------------------------------------------------------------------- #
# flying
# --------------------------------------------------------------------------- #
def fly(scenarios: dict) -> dict:
    """``{label: [SimResult per case]}``: every scenario's cases, the scenarios
    of one timing (and controller) joined into one kernel batch.  Each result
    equals :func:`quadsmc.scenarios.build.simulate`'s (a vehicle's flight does
    not depend on its batch)."""
    from ..scenarios.build import build_batch
    from ..sim.runner import Batch, BatchRun, results, run_batch_full
    batches = {lb: build_batch(sc) for lb, sc in scenarios.items()}
    groups: dict[tuple, list[str]] = {}
    for lb, b in batches.items():
        groups.setdefault((timing(b), b.controller, b.estimator), []).append(lb)
    out = {}
    for members in groups.values():
        joined = Batch.concat([batches[lb] for lb in members])
        run = run_batch_full(joined)
        k = 0
        for lb in members:
            sc, n = scenarios[lb], len(batches[lb])
            part = BatchRun(*(a[k:k + n] for a in run))
            out[lb] = results(batches[lb], part, seed=sc.seed, scenario=sc,
                              plants=[dict(c.plant) for c in sc.case_list()])
            k += n
        del run, joined
    return {lb: out[lb] for lb in scenarios}


def _num(v) -> float:
    return math.nan if v is None else float(v)


def leaderboard_row(summary: dict) -> dict:
    """A leaderboard row's numbers from a flight's metrics.json summary
    (:func:`quadsmc.studies.run.case_summary`, or the file read back; null
    reads as nan)."""
    ch = summary["channels"]

    def g(c, m):
        return _num(ch.get(c, {}).get(m))
    errs = [g(c, "max_abs_error") for c in ("x", "y", "z")]
    rms = [g(c, "rmse") for c in ("x", "y", "z")]
    rec = summary.get("disturbance_recovery")
    return {
        "z_settling_time": g("z", "settling_time"),
        "z_overshoot": g("z", "overshoot"),
        "pos_max_error": max(errs) if all(math.isfinite(e) for e in errs) else math.nan,
        "pos_rmse": (math.sqrt(sum(r * r for r in rms)) if all(math.isfinite(r) for r in rms)
                     else math.nan),
        "psi_max_error": g("psi", "max_abs_error"),
        "psi_rmse": g("psi", "rmse"),
        "wind_recovery": _num(rec["worst"]) if rec else math.nan,
        "effort_U1": g("z", "effort"),
        "effort_U234": sum(g(c, "effort") for c in ("phi", "theta", "psi")),
        "chattering": sum(g(c, "chattering") for c in ("phi", "theta", "psi")),
        "saturation_fraction": _num(summary.get("saturation_fraction")),
        "U1_max": _num(summary["peaks"]["U1_max"]),
        "t_end": _num(summary["t_end"]),
    }


def score(e: Entry, label: str, rs: list) -> list[dict]:
    """The leaderboard rows of one entry's flights of one scenario."""
    from .run import case_summary
    rows = []
    for r in rs:
        s = case_summary(r, {"set": e.sets[label], "gains_file": e.gains_file})
        rows.append({"entry": e.key, "controller": e.controller, "gains": e.gains,
                     "scenario": label, "case": r.case, "status": s["status"],
                     "kernel_status": s["kernel_status"], "t_from": s["t_from"],
                     **leaderboard_row(s)})
    return rows


def overlay_traces(rs: list, status: dict[str, str]) -> dict:
    """Per case a 100 Hz subsample of the positions, yaw and references, and
    the flight's status (``status[case]``)."""
    out = {}
    for r in rs:
        d = r.data
        if len(d) > 1:
            step = float(d["t"].iloc[1] - d["t"].iloc[0])
            k = max(1, int(round(OVERLAY_DT / step))) if step > 0 else 1
            idx = np.r_[np.arange(0, len(d), k), len(d) - 1] if (len(d) - 1) % k else \
                np.arange(0, len(d), k)
            d = d.iloc[idx]
        out[r.case] = {"data": d[list(OVERLAY_COLUMNS)].reset_index(drop=True),
                       "status": status.get(r.case, r.status), "t_end": r.t_end}
    return out


def entry_flights(shared: dict, item) -> dict:
    """One entry's flights, scored: ``item`` = (entry, {label: Scenario}) (the
    scenarios loaded by :func:`load_entry`), ``shared["baseline"]`` the SMC
    baseline's results (or None).  Flies them (:func:`fly`) and returns the
    leaderboard ``rows``, the ``overlays`` ({label: {case: trace}}), the
    ``claims`` and ``sim_s`` (the flights' wall time).  A pure function of its
    inputs: a Dask task of ``compare --scheduler/--workers``, or called
    in-process."""
    e, scen = item
    ts = time.perf_counter()
    flown = fly(scen)
    sim_s = time.perf_counter() - ts
    rows: list[dict] = []
    overlays: dict = {}
    for lb, rs in flown.items():
        scored = score(e, lb, rs)
        rows.extend(scored)
        st = {r["case"]: r["status"] for r in scored}
        for case, tr in overlay_traces(rs, st).items():
            key = case if scen[lb].cases else None      # None: the scenario's one flight
            overlays.setdefault(lb, {})[key] = tr
    claims = judge_claims(flown, e.key, shared["baseline"])
    return {"rows": rows, "overlays": overlays, "claims": claims, "sim_s": sim_s}


# --------------------------------------------------------------------------- #
# claims
# --------------------------------------------------------------------------- #
def claims_view(flown: dict, key: str, baseline: list | None) -> dict:
    """``results[thesis scenario][key]``: reproduce's physical-asmc view
    (:data:`quadsmc.studies.reproduce.PHYSICAL_ASMC`) of one entry's flights
    ``flown`` (by scenario as given), the SMC baseline for thesis-smc-wind."""
    from .reproduce import PHYSICAL_ASMC
    view: dict = {}
    for thesis, phys in PHYSICAL_ASMC.items():
        if phys == SMC_BASELINE:
            if baseline is not None:
                view[thesis] = {key: baseline}
        elif phys in flown:
            view[thesis] = {key: flown[phys]}
    return view


def judge_claims(flown: dict, key: str, baseline: list | None) -> list[dict]:
    """C1-C11 of one entry (studies.claims' judging, its thresholds)."""
    from .claims import evaluate_claims
    rows = evaluate_claims(claims_view(flown, key, baseline), modes=(key,))
    return [r for r in rows if r["id"] in CLAIM_IDS]


def merge_claims(per_entry: dict[str, list[dict]]) -> list[dict]:
    """One row per claim with every entry's verdict under ``modes``."""
    merged: list[dict] = []
    for key, rows in per_entry.items():
        if not merged:
            merged = [{**r, "modes": {}} for r in rows]
        for m, r in zip(merged, rows):
            m["modes"][key] = r["modes"][key]
    return merged


# --------------------------------------------------------------------------- #
# robustness
# --------------------------------------------------------------------------- #
def robustness_sets(plan: ComparePlan, e: Entry) -> list[str]:
    return ([table_set(ROBUSTNESS_SCENARIO, e.controller)] + list(e.gains_sets)
            + list(plan.sets) + [f"name={json.dumps(f'{ROBUSTNESS_SCENARIO}, {e.key}')}"])


def robustness_fraction(results: pd.DataFrame) -> float:
    """The fraction of a grid's flights that converge: status ``finished``
    (every other status is a failure, as on a sweep's map); nan for none."""
    if len(results) == 0:
        return math.nan
    return float((results["status"] == "finished").mean())


def grid_chunks(plan: ComparePlan, e: Entry, max_memory=None, n_workers: int = 1):
    """The robustness grid of entry ``e``: (sweep plan, the case indices of each
    kernel batch: at most LOG_BUDGET of log each, and at most a ``n_workers``-th
    of the grid)."""
    from .sweep import plan_sweep
    sp = plan_sweep(ROBUSTNESS_SCENARIO, sets=robustness_sets(plan, e), mode=plan.mode,
                    grid=plan.grid, max_memory=max_memory)
    b0 = sp.combo_batch
    n_log = b0.n_steps // b0.log_every + 1
    n = len(sp)
    cap = max(1, min(LOG_BUDGET // (n_log * len(b0.columns) * 8), -(-n // max(1, n_workers))))
    return sp, [np.arange(k, min(n, k + cap)) for k in range(0, n, cap)]


def run_grid(plan: ComparePlan, e: Entry, max_memory=None):
    """The robustness grid of entry ``e``: (sweep plan, results frame)."""
    from .sweep import run_chunk
    sp, chunks = grid_chunks(plan, e, max_memory)
    return sp, pd.concat([run_chunk(sp, idx) for idx in chunks], ignore_index=True)


# --------------------------------------------------------------------------- #
# winners
# --------------------------------------------------------------------------- #
def winners(table: pd.DataFrame, metrics=WINNER_METRICS) -> pd.DataFrame:
    """Per scenario and metric the entry with the lowest value.

    An entry's value on a scenario is its worst (largest) over the scenario's
    cases; only entries whose every flight of that scenario finished (status
    ``finished``) compete, since a flight cut short has small integrals and no
    late errors.  Ties name every tied entry.  Metrics without a value on the
    scenario (wind recovery without wind) are left out."""
    out = []
    for scen, df in table.groupby("scenario", sort=False):
        ok = df.groupby("entry", sort=False)["status"].agg(lambda s: bool((s == "finished").all()))
        for m in metrics:
            worst = df.groupby("entry", sort=False)[m].max()     # skips nan
            cand = worst[ok & worst.notna()]
            if not worst.notna().any():
                continue
            if cand.empty:
                out.append({"scenario": scen, "metric": m, "winner": None, "value": math.nan,
                            "competing": 0, "excluded": ", ".join(ok.index[~ok])})
                continue
            best = cand.min()
            out.append({"scenario": scen, "metric": m,
                        "winner": ", ".join(cand.index[cand == best]), "value": float(best),
                        "competing": int(len(cand)), "excluded": ", ".join(ok.index[~ok])})
    return pd.DataFrame(out, columns=["scenario", "metric", "winner", "value", "competing",
                                      "excluded"])


# --------------------------------------------------------------------------- #
# the command
# --------------------------------------------------------------------------- #
def _say(progress, msg: str) -> None:
    if progress:
        progress(msg)


def run_compare(plan: ComparePlan, max_memory=None, progress=None, pool=None) -> dict:
    """Fly, score and write everything (the output folder checked and locked
    first; tune folders checked before any flight).  ``pool``: a
    :class:`quadsmc.studies.distributed.Pool`; every entry's flights
    (:func:`entry_flights`), its robustness grid's chunks and the tunes'
    generations run on its Dask cluster, the entries without a tune all at
    once, then the tunes, then the tuned entries; the same files (bar
    compare.json's timing) as in-process."""
    from . import tune as tune_mod
    with outputs.open_output(plan.out, COMMAND) as o:
        for n in plan.tune_plans:
            tune_mod.check_out(plan.tune_root / n)
        return _run(plan, o, max_memory, progress, pool)


def _run(plan: ComparePlan, o, max_memory, progress, pool=None) -> dict:
    from ..report import compare as rep
    from ..scenarios.schema import load
    from .distributed import run_jobs
    from .sweep import draw_map, run_chunk
    from . import tune as tune_mod
    from .run import gains_sets

    t0 = time.perf_counter()
    t_sim = 0.0
    rows: list[dict] = []
    claims: dict[str, list[dict]] = {}
    overlays: dict[str, dict] = {}          # label -> case -> entry -> trace
    robust: dict[str, float] = {}
    grids: list[pd.DataFrame] = []
    maps: dict[str, tuple] = {}
    tunes: dict[str, dict] = {}
    flown_entries: list[Entry] = []         # the plan's, and the tuned ones

    baseline = None
    if plan.baseline:
        ts = time.perf_counter()
        baseline = fly({SMC_BASELINE: load(SMC_BASELINE, sets=plan.sets,
                                           mode=plan.mode)})[SMC_BASELINE]
        t_sim += time.perf_counter() - ts

    ctx = {"baseline": baseline}
    n_workers = 1 if pool is None else pool.n_workers

    def jobs_of(e: Entry) -> tuple:
        """(grid's sweep plan or None, the entry's jobs: its flights, its grid)."""
        scen = {lb: load_entry(plan, e, lb) for lb in plan.scenarios}
        jobs = [(entry_flights, ctx, [(e, scen)])]
        sp = None
        if plan.grid is not None:
            sp, chunks = grid_chunks(plan, e, max_memory, n_workers)
            jobs.append((run_chunk, sp, chunks))
        return sp, jobs

    def record(e: Entry, sp, done: list) -> None:
        """Entry ``e``'s results (``done``: its jobs' results) into the tables."""
        flown_entries.append(e)
        w = done[0][0]
        rows.extend(w["rows"])
        for lb, by_case in w["overlays"].items():
            for key, tr in by_case.items():
                overlays.setdefault(lb, {}).setdefault(key, {})[e.key] = tr
        claims[e.key] = w["claims"]
        mine = w["rows"]
        msg = (f"{e.key}: {len(mine)} flights, "
               f"{sum(r['status'] == 'finished' for r in mine)} finished")
        if sp is not None:
            res = pd.concat(done[1], ignore_index=True)
            robust[e.key] = robustness_fraction(res)
            grids.append(pd.concat([pd.DataFrame({"entry": [e.key] * len(res)}), res], axis=1))
            maps[e.key] = (sp, res)
            msg += f"; robustness {robust[e.key]:.0%} of {len(res)} grid flights"
        _say(progress, msg)

    def do_entry(e: Entry) -> None:                 # in-process
        nonlocal t_sim
        sp, jobs = jobs_of(e)
        done = run_jobs(None, jobs[:1])
        t_sim += done[0][0]["sim_s"]
        ts = time.perf_counter()
        done += run_jobs(None, jobs[1:])
        t_sim += time.perf_counter() - ts
        record(e, sp, done)

    def do_entries(entries: list[Entry]) -> None:   # on the cluster, all at once
        nonlocal t_sim
        prepared = [jobs_of(e) for e in entries]
        flat = [job for _, jobs in prepared for job in jobs]
        _say(progress, f"{len(entries)} entries: {sum(len(j[2]) for j in flat)} tasks on the "
                       f"cluster ({n_workers} workers)")
        ts = time.perf_counter()
        done = run_jobs(pool, flat)
        t_sim += time.perf_counter() - ts
        k = 0
        for e, (sp, jobs) in zip(entries, prepared):
            results[e.key] = (sp, done[k:k + len(jobs)])
            k += len(jobs)

    def do_tune(n: str) -> Entry:
        tp, tdir = plan.tune_plans[n], plan.tune_root / n

        def tick(gen, total, best, n=n):
            if gen:
                _say(progress, f"tune {n}: generation {gen}/{total}, best cost "
                               f"{best:.5g}")
        ts = time.perf_counter()
        res = tune_mod.run_tune(tp, out=tdir, progress=tick, max_memory=max_memory, pool=pool)
        t_tune = time.perf_counter() - ts
        st = plan.tune
        label = (f"tuned (GA pop {st.pop} x {st.gens} gens, seed {st.seed}, cost "
                 f"{res['best_cost']:.4g} from {res['start_cost']:.4g}"
                 + ("" if res["improved"] else "; no improvement: the default gains")
                 + ")")
        gfile = tdir / tune_mod.GAINS_NAME
        tunes[n] = {"out": str(tdir), "gains_file": str(gfile),
                    "start_cost": res["start_cost"], "best_cost": res["best_cost"],
                    "improved": res["improved"], "evals": res["evals"],
                    "params": res["params"], "tune_s": t_tune,
                    "command": tune_command(plan, n, tdir)}
        return Entry(f"{n} (tuned)", n, label, gains_sets(gfile), str(gfile))

    def own_entries(n: str) -> list[Entry]:
        """Controller ``n``'s default entry and its gains-file entry (if any)."""
        es = [next(e for e in plan.entries if e.key == n)]
        if n in plan.gains_files:
            es.append(next(e for e in plan.entries if e.controller == n and e.key != n))
        return es

    if pool is None:
        for n in plan.controllers:
            for e in own_entries(n):
                do_entry(e)
            if n in plan.tune_plans:
                do_entry(do_tune(n))
    else:
        results: dict[str, tuple] = {}
        do_entries([e for n in plan.controllers for e in own_entries(n)])
        tuned = {n: do_tune(n) for n in plan.controllers if n in plan.tune_plans}
        if tuned:
            do_entries(list(tuned.values()))
        for n in plan.controllers:          # the in-process order
            for e in own_entries(n) + ([tuned[n]] if n in tuned else []):
                record(e, *results[e.key])

    table = pd.DataFrame(rows, columns=list(ID_COLUMNS) + list(COLUMNS))
    win = winners(table)
    merged = merge_claims(claims)
    # entries in flying order (a tuned one right after its default)
    order = [e.key for e in flown_entries]
    t_flown = time.perf_counter() - t0
    spec = compare_spec(plan, flown_entries, robust, tunes, t_sim, t_flown)
    with o.replace() as tmp:
        table.to_csv(tmp / "leaderboard.csv", index=False)
        table.to_parquet(tmp / "leaderboard.parquet", index=False)
        win.to_csv(tmp / "winners.csv", index=False)
        (tmp / "leaderboard.md").write_text(rep.leaderboard_markdown(table, win, spec))
        write_json(tmp / "claims.json", {"entries": order, "baseline": spec["claims_baseline"],
                                         "scenario_map": spec["claims_scenarios"],
                                         "claims": merged})
        (tmp / "claims.md").write_text(rep.claims_markdown(merged, order, spec))
        figures = rep.draw_overlays(overlays, order, tmp)
        for key, (sp, res) in maps.items():
            draw_map(res, sp, ROBUSTNESS_METRIC, tmp / f"robustness-{rep.file_slug(key)}.png")
        if grids:
            pd.concat(grids, ignore_index=True).to_parquet(tmp / "robustness.parquet",
                                                           index=False)
        for e in flown_entries:
            if e.gains_file:
                shutil.copy(e.gains_file, tmp / f"gains-{rep.file_slug(e.key)}.toml")
        spec["timing"]["total_s"] = time.perf_counter() - t0
        write_json(tmp / SPEC_NAME, spec)
    return {"out": str(plan.out), "table": table, "winners": win, "claims": merged,
            "robustness": robust, "entries": order, "figures": len(figures) + len(maps),
            "notes": plan.notes, "tunes": tunes, "sim_s": t_sim,
            "total_s": time.perf_counter() - t0}


def tune_command(plan: ComparePlan, controller: str, out: Path) -> str:
    st = plan.tune
    parts = ["quadsmc tune", *plan.scenarios, f"--controller {controller}",
             f"--bounds {st.bounds}", f"--pop {st.pop}", f"--gens {st.gens}",
             f"--seed {st.seed}"]
    parts += [f"--set '{s}'" for s in plan.sets]
    if plan.mode:
        parts.append(f"--mode {plan.mode}")
    return " ".join(parts + [f"--out {out}"])


def compare_spec(plan: ComparePlan, entries: list[Entry], robust: dict, tunes: dict,
                 t_sim: float, t_flown: float) -> dict:
    """compare.json: what was flown, how it was scored, how to fly it again."""
    from . import tune as tune_mod
    from .run import RECOVERY_BAND, RECOVERY_WINDOW
    from .reproduce import PHYSICAL_ASMC
    by_key = {e.key: e for e in entries}
    order = [e.key for e in entries]
    st = plan.tune
    return {
        "command": COMMAND, "controllers": plan.controllers, "scenarios": plan.scenarios,
        "mode": plan.mode, "set": plan.sets,
        "entries": [{"key": k, "controller": by_key[k].controller, "gains": by_key[k].gains,
                     "gains_file": by_key[k].gains_file, "sets": by_key[k].sets,
                     "run": {lb: "quadsmc run " + lb + "".join(f" --set '{s}'" for s in ss)
                             + (f" --mode {plan.mode}" if plan.mode else "")
                             for lb, ss in by_key[k].sets.items()},
                     "robustness": robust.get(k)} for k in order],
        "tune": None if st is None else {
            "algorithm": "ga", "pop": st.pop, "gens": st.gens, "seed": st.seed,
            "bounds": st.bounds, "params": "each controller's declared tunable gains",
            "weights": vars(tune_mod.Weights()), "scenarios": plan.scenarios,
            "cost": "sum over the flights of ITAE(x)+ITAE(y)+ITAE(z)+w_psi ITAE(psi)+w_os "
                    "overshoot(z)+w_chat chattering(U2..U4)+failure penalty "
                    "(quadsmc.studies.tune)",
            "tunes": tunes, "tune_root": str(plan.tune_root)},
        "gains_files": {k: str(v) for k, v in plan.gains_files.items()},
        "robustness": None if plan.grid is None else {
            "scenario": ROBUSTNESS_SCENARIO, "grid": plan.grid,
            "converges": "status finished (quadsmc.status.flight_status; a sweep's map marks "
                         "every other status failed)", "map_metric": ROBUSTNESS_METRIC},
        "claims_baseline": SMC_BASELINE if plan.baseline else None,
        "claims_baseline_run": ("quadsmc run " + SMC_BASELINE
                                + "".join(f" --set '{s}'" for s in plan.sets)
                                + (f" --mode {plan.mode}" if plan.mode else "")
                                if plan.baseline else None),
        "claims_scenarios": {t: p for t, p in PHYSICAL_ASMC.items()
                             if p in plan.scenarios or (p == SMC_BASELINE and plan.baseline)},
        "recovery": {"band_m": RECOVERY_BAND, "window_s": RECOVERY_WINDOW},
        "columns": {c: {"unit": u, "window": w, "meaning": m}
                    for c, (u, w, m) in COLUMNS.items()},
        "notes": plan.notes,
        "timing": {"sim_s": t_sim, "flown_s": t_flown},
    }


def readme_table(out: Path) -> str:
    """The leaderboard of a compare folder as the README's Markdown table
    (:func:`quadsmc.report.compare.readme_markdown`)."""
    from ..report.compare import readme_markdown
    out = Path(out)
    try:
        table = pd.read_parquet(out / "leaderboard.parquet")
        spec = json.loads((out / SPEC_NAME).read_text())
        claims = json.loads((out / "claims.json").read_text())
    except (OSError, ValueError) as err:
        raise QuadsmcError(f"compare folder '{out}': {err}") from None
    return (readme_markdown(table, spec, claims["claims"]) + "\n\n"
            + readme_winners(winners(table, README_WINNER_METRICS)))


#: the metrics the README's "who wins what" table names the winner of
README_WINNER_METRICS = ("pos_max_error", "pos_rmse", "psi_max_error", "z_settling_time",
                         "wind_recovery", "chattering", "effort_U234", "saturation_fraction")


def readme_winners(win: pd.DataFrame) -> str:
    """Who wins what: per metric (rows) and scenario (columns) the entry with
    the lowest worst-case value among those whose flights all finished
    (:func:`winners`), with the value; "-" where the metric does not apply."""
    from ..report.compare import fmt
    scen = list(dict.fromkeys(win["scenario"]))
    lines = ["Who wins what (lowest worst-case value among the entries whose flights of the "
             "scenario all finished; computed by `winners()` from the table above):", "",
             "| metric [unit] | " + " | ".join(scen) + " |",
             "|---|" + "---|" * len(scen)]
    for m in dict.fromkeys(win["metric"]):
        cells = []
        for sname in scen:
            r = win[(win["metric"] == m) & (win["scenario"] == sname)]
            if r.empty:
                cells.append("-")
            elif pd.isna(r["winner"].iloc[0]):
                cells.append("none finished")
            else:
                cells.append(f"{r['winner'].iloc[0]} ({fmt(float(r['value'].iloc[0]), m)})")
        lines.append(f"| {m} [{COLUMNS[m][0]}] | " + " | ".join(cells) + " |")
    return "\n".join(lines)
