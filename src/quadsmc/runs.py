"""``quadsmc run``: a scenario's cases as one batch, written to a folder."""

from __future__ import annotations

from pathlib import Path

from .io import atomic_dir, write_json
from .metrics import flight_metrics
from .scenarios.schema import Scenario, load
from .sim.runner import SimResult, simulate


def case_summary(r: SimResult) -> dict:
    sc = r.scenario
    d = r.data
    peaks = {f"{c}_max": float(d[c].max()) if len(d) else None for c in ("U1", "U2", "U3", "U4")}
    peaks.update({f"{c}_min": float(d[c].min()) if len(d) else None for c in ("U1", "U2", "U3", "U4")})
    return {"scenario": sc.name, "case": r.case, "mode": sc.mode, "model": sc.setting("model"),
            "actuator": sc.setting("actuator"), "controller": sc.controller.name,
            "adaptive_law": sc.controller.adaptive_law if sc.controller.name == "asmc" else "fixed",
            "status": r.status, "t_end": r.t_end, "duration": sc.duration, "seed": r.seed,
            "plant": r.plant, "t_from": sc.metrics.t_from, "band": sc.metrics.band,
            "peaks": peaks,
            "channels": flight_metrics(d, band=sc.metrics.band, t_from=sc.metrics.t_from)}


def default_out(sc: Scenario) -> Path:
    return Path("quadsmc-out") / "runs" / f"{sc.name}-{sc.mode}"


def write_results(results: list[SimResult], out: Path) -> list[dict]:
    """trajectory.csv + metrics.json per case; several cases get sub-folders."""
    summaries = [case_summary(r) for r in results]
    with atomic_dir(out) as tmp:
        for r, s in zip(results, summaries):
            folder = tmp if len(results) == 1 else tmp / r.case
            folder.mkdir(exist_ok=True)
            r.data.to_csv(folder / "trajectory.csv", index=False, float_format="%.9g")
            write_json(folder / "metrics.json", s)
    return summaries


def run_scenario(name_or_path: str, sets: list[str] | None = None, mode: str | None = None,
                 out: Path | None = None) -> dict:
    sc = load(name_or_path, sets=sets, mode=mode)
    results = simulate(sc)
    out = Path(out) if out is not None else default_out(sc)
    summaries = write_results(results, out)
    return {"scenario": sc.name, "mode": sc.mode, "out": str(out), "t_from": sc.metrics.t_from,
            "cases": summaries}
