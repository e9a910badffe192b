"""``quadsmc reproduce``: every thesis scenario in both modes, the figures of
sections 3.8 and chapter 5, the claims C1-C12 measured and judged."""

from __future__ import annotations

import time
from pathlib import Path

import pandas as pd
from rich.progress import Progress

from ..io import write_json
from .. import memory, outputs
from .run import case_summary
from ..scenarios import load
from ..scenarios.build import simulate
from ..report.claims import claims_section
from .claims import evaluate_claims

THESIS_SCENARIOS = (
    "thesis-openloop-throttle", "thesis-openloop-roll", "thesis-openloop-pitch",
    "thesis-openloop-yaw", "thesis-nominal", "thesis-wind", "thesis-mass",
    "thesis-smc-nominal", "thesis-smc-wind",
)
MODES = ("ideal", "physical")
#: the physical-flight ASMC's scenarios (physical mode), measured against the
#: same claims as the thesis scenario they stand in for
PHYSICAL_ASMC = {"thesis-nominal": "physical-nominal", "thesis-wind": "physical-wind",
                 "thesis-mass": "physical-mass", "thesis-smc-nominal": "physical-smc-nominal",
                 "thesis-smc-wind": "physical-smc-wind"}
NEW = "physical-asmc"
#: the claims configuration (docs/claims-config.md), physical mode, against the
#: same retuned classical SMC for C9-C11
CLAIMS_CFG = "physical-claims"
CLAIMS_SCENARIOS = {"thesis-nominal": "claims-nominal", "thesis-wind": "claims-wind",
                    "thesis-mass": "claims-mass", "thesis-smc-nominal": "physical-smc-nominal",
                    "thesis-smc-wind": "physical-smc-wind"}
#: the claims-table columns beyond the two modes: name -> (mode, --set
#: overrides, {thesis scenario: the scenario flown in its place}); a thesis
#: scenario not named is the mode's own run (the open loop).  Runs with
#: overrides are kept under the column's name, the others under the mode.
COLUMNS: dict[str, tuple[str, tuple[str, ...], dict[str, str]]] = {
    NEW: ("physical", (), PHYSICAL_ASMC),
    CLAIMS_CFG: ("physical", (), CLAIMS_SCENARIOS),
    # Appendix B's literal outer loop (docs/thesis-notes.md row 10)
    "ideal-literal": ("ideal", ('controller.outer_loop="literal"',),
                      {s: s for s in ("thesis-nominal", "thesis-wind", "thesis-mass",
                                      "thesis-smc-nominal", "thesis-smc-wind")}),
}
CLAIM_MODES = MODES + tuple(COLUMNS)
QUICK_DURATION = 1.0
MODE_NOTES = {
    "ideal": "the thesis's conditions: reduced model, U applied as commanded, thesis gains "
             "(Table 5.2, Appendix B's adaptive law)",
    "physical": "the same thesis controller and gains on the Newton-Euler plant, rotor speeds "
                "clamped to [0, 920] rad/s, 20 ms motor lag, ground contact, 500 Hz control",
    NEW: "the physical-flight ASMC (docs/physical-asmc.md) in physical mode: scenarios "
         "physical-nominal, -wind, -mass (0.1-7 kg), and classical SMC retuned to fly "
         "(physical-smc-*) for C9-C11",
    CLAIMS_CFG: "the claims configuration asmc-claims (docs/claims-config.md: a time-optimal "
                "take-off supervisor, then dob-asmc with the gains and options \"claims\", the "
                "yaw command shaped for the rotors' reaction torque, an observer that models it) "
                "in physical mode, one gain set: "
                "scenarios claims-nominal, -wind, -mass (0.1-7 kg); C9-C11 against the same "
                "retuned classical SMC (physical-smc-*)",
    "ideal-literal": "ideal mode with Appendix B's literal outer loop "
                     "(controller.outer_loop = \"literal\"): the x/y laws' virtual controls "
                     "Ux, Uy of x'' = U1 Ux / m, the measured x and y as the roll and pitch "
                     "references (docs/thesis-notes.md row 10)",
}


def _jobs(scenarios, modes):
    """(scenario, results key, mode, extra --set overrides) of every run."""
    jobs = [(s, m, m, ()) for s in scenarios for m in modes]
    for col, (mode, over, flown) in COLUMNS.items():
        if mode not in modes:
            continue
        key = col if over else mode
        for s in scenarios:
            if s in flown and (job := (flown[s], key, mode, over)) not in jobs:
                jobs.append(job)
    return jobs


def check_memory(quick: bool = False, scenarios=THESIS_SCENARIOS, modes=MODES,
                 max_memory=None) -> None:
    """Refuse before any simulation if every job's trajectories (all are held
    until the figures are drawn) would not fit."""
    from ..scenarios.build import build_batch
    sets = [f"duration={QUICK_DURATION}"] if quick else []
    need = sum(memory.log_bytes(build_batch(load(s, sets=sets + list(over), mode=m)))
               for s, _, m, over in _jobs(scenarios, modes))
    memory.check(memory.RUN_COPIES * need, max_memory, "reproduce (every thesis scenario, "
                 "both modes)", "--quick runs short horizons")


def run_all(quick: bool = False, scenarios=THESIS_SCENARIOS, modes=MODES, progress=None):
    """results[scenario][mode] -> list of SimResult (and results[scenario][column]
    for the runs of a :data:`COLUMNS` entry with overrides)."""
    results: dict[str, dict[str, list]] = {}
    sets = [f"duration={QUICK_DURATION}"] if quick else []
    jobs = _jobs(scenarios, modes)
    task = progress.add_task("simulating", total=len(jobs)) if progress else None
    for scen, key, mode, over in jobs:
        if progress:
            progress.update(task, description=f"{scen} [{key}]")
        results.setdefault(scen, {})[key] = simulate(load(scen, sets=sets + list(over),
                                                          mode=mode))
        if progress:
            progress.advance(task)
    return results


def claim_view(results) -> dict:
    """results keyed by thesis scenario with a column per entry of
    :data:`COLUMNS` (the physical-flight ASMC's scenarios, the claims
    configuration's, Appendix B's literal reading; for a thesis scenario a
    column does not name, the mode's own run)."""
    view = {}
    for scen in THESIS_SCENARIOS:
        by_mode = dict(results.get(scen, {}))
        for name, (mode, over, flown) in COLUMNS.items():
            key = name if over and scen in flown else mode
            rs = results.get(flown.get(scen, scen), {}).get(key)
            if rs is not None:
                by_mode[name] = rs
        view[scen] = by_mode
    return view


def tuned_c2(out: Path, seed: int = 0) -> dict:
    """Issue 6's question, measured: does a GA (the thesis's own tuning method)
    find gains of the thesis ASMC for which C2 holds in ideal mode?  A small
    seeded GA over the surface slopes and adaptation gains, then C2 on a full
    run with the best gains."""
    from .run import gains_sets
    from .tune import plan_tune, run_tune
    from .claims import c2
    spec = dict(params="lam.xy,lam.att,lam.z,beta", bounds="0.3x:3x", pop=16, gens=8)
    plan = plan_tune(["thesis-nominal"], spec["params"], spec["bounds"], pop=spec["pop"],
                     gens=spec["gens"], seed=seed, sets=["duration=10", "metrics.t_from=2"],
                     mode="ideal")
    res = run_tune(plan, out=out)
    r = simulate(load("thesis-nominal", sets=gains_sets(out / "best-gains.toml"),
                      mode="ideal"))[0]
    entry = c2({"thesis-nominal": {"ideal": [r]}}, "ideal")
    return {"claim": "C2", "mode": "ideal", "tune": {**spec, "seed": seed,
            "start_cost": res.get("start_cost"), "best_cost": res.get("best_cost")},
            "gains_file": f"{out.name}/best-gains.toml", **entry}


def metrics_table(results) -> pd.DataFrame:
    rows = []
    for scen, by_mode in results.items():
        for mode, rs in by_mode.items():
            for r in rs:
                s = case_summary(r)
                base = {"scenario": scen, "mode": mode, "case": r.case,
                        **{k: s[k] for k in ("controller", "adaptive_law", "status", "t_end")}}
                for ch, m in s["channels"].items():
                    rows.append({**base, "channel": ch, **m})
    return pd.DataFrame(rows)


def reproduce(out: Path, quick: bool = False, show_progress: bool = True,
              max_memory=None) -> dict:
    """The memory and the output folder (not a foreign folder, writable,
    locked) are checked before any simulation; the files are written beside
    it and moved in at the end (only the files of an earlier reproduce's
    manifest are replaced)."""
    check_memory(quick=quick, max_memory=max_memory)
    with outputs.open_output(Path(out), "reproduce") as o:
        return _reproduce(o, out, quick, show_progress)


def _reproduce(o, out, quick: bool, show_progress: bool) -> dict:
    from ..report.figures import FIGURE_IDS, write_figures
    t0 = time.perf_counter()
    with Progress(disable=not show_progress, transient=False) as progress:
        results = run_all(quick=quick, progress=progress)
        t_sim = time.perf_counter() - t0
        task = progress.add_task("figures, claims", total=1)
        with o.replace() as tmp:
            figs = write_figures(results, tmp)
            claims = evaluate_claims(claim_view(results), CLAIM_MODES, FIGURE_IDS)
            tuning = None if quick else tuned_c2(tmp / "tune-c2")
            write_json(tmp / "claims.json", {"quick": quick, "modes": list(CLAIM_MODES),
                                             "mode_notes": MODE_NOTES, "claims": claims,
                                             "tuning": tuning})
            (tmp / "claims.md").write_text(
                "# The thesis's claims, measured\n\n" + ("(quick run: short horizons, most "
                                                         "claims not measurable)\n\n" if quick else "")
                + claims_section(claims, CLAIM_MODES, MODE_NOTES, tuning))
            metrics_table(results).to_csv(tmp / "metrics.csv", index=False)
        progress.advance(task)
    return {"out": str(out), "figures": len(figs), "claims": claims,
            "sim_s": t_sim, "total_s": time.perf_counter() - t0}
