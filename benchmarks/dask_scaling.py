"""Dask scaling, measured: a Monte Carlo sweep on a ``LocalCluster`` of W
single-threaded workers against the in-process run, on the same machine in
the same run (``benchmarks/README.md``, section "Dask: scaling").

    python -m benchmarks.dask_scaling [--cases 10000] [--duration 5] [--workers 2]
                                      [--chunk 256] [--rounds 3] [--out DIR] [--quick]

from the repository root (``PYTHONPATH=src`` for a checkout that is not the
installed one).  Writes ``DIR/dask_scaling.json`` and prints a summary.  Not
part of ``quadsmc bench`` (a 10,000-case sweep takes minutes on 2 cores).

The workload: ``quadsmc sweep thesis-nominal --monte-carlo CASES --seed 0
--set duration=DURATION --chunk CHUNK`` (1 kHz steps: CASES x DURATION / 1 ms
vehicle-steps; mass, inertias and wind drawn per case).  Every round measures,
in this order:

``kernel_in_process``
    the kernel call of every sweep chunk, ``run_batch(chunk_batch(plan, idx),
    log=True)`` (the 100 Hz log a chunk's metrics need), in this process,
    numba on all its threads: what the in-process kernel does for the sweep.
``sweep_in_process``
    ``run_sweep(plan, chunk=CHUNK)`` in this process (``quadsmc sweep`` without
    ``--workers``): the kernel, then every case's status and metrics (pandas,
    one thread), the parts written, results.parquet and the map.
``kernel_cluster``
    the same kernel calls, one task per chunk (``Pool.map``, the pool of
    ``--workers``), each returning its status counts and its own wall time.
``sweep_cluster``
    ``run_sweep(plan, chunk=CHUNK, pool=POOL)`` (``quadsmc sweep --workers W``),
    whose results.parquet must be byte-identical to ``sweep_in_process``'s.

Speeds are vehicle-steps per second of the simulation wall (``sim_s``: the
sweep's own figure, the chunks' time, without the final join and map; the
sweeps' ``total_s`` is recorded too).  The machine is shared: ``best`` takes
each measurement's best round (its highest speed) and the ratios of those.
Once per run: the command's planning (``plan_sweep``) and the pickled size
of one sweep task's own plan (``Plan.take``); with the cluster up: its
start, the plan's scatter for the kernel tasks (and its pickled size), every
worker's first task (imports and numba cache load), the
per-task overhead: ``noop_tasks`` no-op tasks through the pool (wall per task)
and, from ``kernel_cluster``, (W x wall - the sum of the tasks' own wall
times) per task (scheduling, transfers, the idle tail); and, after the
rounds, the sweep's chunks once more as timed tasks (``sweep_chunks_cpu``:
each task's thread CPU time, so the cost of a case on a core of its own).
``estimate``: the paper estimate of a 1,000,000-case study on 100
single-threaded workers from these figures (the arithmetic in README.md).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SCENARIO = "thesis-nominal"


def _kernel_chunk(plan, idx):
    """A task: the kernel call of sweep chunk ``idx``; (its wall [s], its
    thread's CPU time [s], statuses).  With one numba thread the kernel runs in
    the calling thread, so the CPU time is the chunk's cost on a core of its
    own, whatever else the machine runs."""
    from quadsmc.sim.layout import STATUS_NAMES
    from quadsmc.sim.runner import run_batch
    from quadsmc.studies.sweep import chunk_batch
    t0, c0 = time.perf_counter(), time.thread_time()
    _, status, _ = run_batch(chunk_batch(plan, idx), log=True)
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    names, counts = np.unique(status, return_counts=True)
    return wall, cpu, {STATUS_NAMES[int(k)]: int(c) for k, c in zip(names, counts)}


def _sweep_chunk(plan, idx):
    """A task: ``run_chunk(plan, idx)`` (kernel, status, metrics) timed: (wall,
    thread CPU time [s], its rows)."""
    from quadsmc.studies.sweep import run_chunk
    t0, c0 = time.perf_counter(), time.thread_time()
    part = run_chunk(plan, idx)
    return time.perf_counter() - t0, time.thread_time() - c0, len(part)


def _noop(shared, item):
    return item


def _whoami(shared, item):
    """A task: (worker name, wall of one tiny chunk: its imports and numba cache load)."""
    from distributed import get_worker
    t0 = time.perf_counter()
    _kernel_chunk(shared, np.arange(1))
    return get_worker().name, time.perf_counter() - t0


def _chunks(plan, chunk: int) -> list[np.ndarray]:
    """The sweep's own chunking of a fresh run (studies.sweep._run_sweep)."""
    from quadsmc.studies.common import LOG_BUDGET
    b0 = plan.combo_batch
    n_log = b0.n_steps // b0.log_every + 1
    cap = max(1, min(chunk, LOG_BUDGET // (n_log * len(b0.columns) * 8)))
    n = len(plan)
    k = -(-n // cap)
    todo = np.arange(n)
    return [todo[i * n // k:(i + 1) * n // k] for i in range(k)]


def _loadavg():
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:  # pragma: no cover
        return None


def _speed(steps: int, wall: float) -> float:
    return steps / wall if wall > 0 else float("nan")


def run(cases: int = 10_000, duration: float = 5.0, workers: int = 2, chunk: int = 256,
        rounds: int = 3, noop_tasks: int = 1000, out: Path | None = None,
        say=lambda m: print(m, file=sys.stderr, flush=True)) -> dict:
    """Measure everything (see the module docstring); return the record."""
    import cloudpickle
    import numba

    from quadsmc.studies.distributed import open_pool
    from quadsmc.studies.sweep import plan_sweep, run_sweep

    cloudpickle.register_pickle_by_value(sys.modules[__name__])   # the tasks above
    t_start = time.perf_counter()
    sets = [f"duration={float(duration)!r}"]
    small = max(1, cases // 10)          # planning's per-case slope: two sizes
    plan_sweep(SCENARIO, sets=sets, monte_carlo=small, seed=0)      # imports, caches
    t0 = time.perf_counter()
    plan_sweep(SCENARIO, sets=sets, monte_carlo=small, seed=0)
    small_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    plan = plan_sweep(SCENARIO, sets=sets, monte_carlo=cases, seed=0)
    plan_s = time.perf_counter() - t0
    slope = max(0.0, (plan_s - small_s) / max(1, cases - small))
    chunks = _chunks(plan, chunk)
    b0 = plan.combo_batch
    steps = int(b0.n_steps) * len(plan)
    rec: dict = {
        "workload": {"command": f"quadsmc sweep {SCENARIO} --monte-carlo {cases} --seed 0 "
                                f"--set duration={duration:g} --chunk {chunk}",
                     "cases": len(plan), "duration_s": duration, "dt_s": b0.dt,
                     "vehicle_steps": steps, "chunks": len(chunks),
                     "chunk_cases": [int(min(len(c) for c in chunks)),
                                     int(max(len(c) for c in chunks))]},
        "workers": workers, "threads_per_worker": 1,
        "in_process_numba_threads": numba.get_num_threads(),
        "cores": len(os.sched_getaffinity(0)), "loadavg": {"before": _loadavg()},
        # the command's serial planning, and what one sweep task carries (Plan.take)
        "plan_s": plan_s, "plan_s_per_case": slope,
        "plan_fixed_s": max(0.0, plan_s - slope * cases),
        "task_payload_bytes": len(cloudpickle.dumps(plan.take(chunks[0]))),
        "task_payload_cases": len(chunks[0]),
        "rounds": []}
    say(f"{len(plan)} cases x {duration:g} s = {steps:.3g} vehicle-steps, {len(chunks)} chunks; "
        f"warm-up (numba cache) ...")
    _kernel_chunk(plan, np.arange(1))                 # this process's compile / cache load

    tmp = tempfile.TemporaryDirectory(prefix="quadsmc-dask-scaling-")
    root = Path(tmp.name)
    try:
        t0 = time.perf_counter()
        with open_pool(workers=workers) as pool:
            rec["cluster_start_s"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            plan_f = pool._scattered(plan)                 # what the sweeps reuse
            rec["scatter_s"] = time.perf_counter() - t0
            rec["plan_pickled_bytes"] = len(pickle.dumps(plan, protocol=5))
            # every worker's first task (imports, numba cache load), pinned to it
            from quadsmc.studies.distributed import _task
            t0 = time.perf_counter()
            futs = [pool.client.submit(_task, _whoami, plan_f, k, workers=[addr], pure=False)
                    for k, addr in enumerate(pool.client.scheduler_info()["workers"])]
            rec["worker_warmup_s"] = {str(n): w for n, w in pool.client.gather(futs)}
            rec["warmup_wall_s"] = time.perf_counter() - t0
            warm = rec["worker_warmup_s"]
            t0 = time.perf_counter()
            list(pool.map(_noop, {"n": noop_tasks}, range(noop_tasks)))
            noop = time.perf_counter() - t0
            rec["noop"] = {"tasks": noop_tasks, "wall_s": noop,
                           "per_task_ms": 1e3 * noop / noop_tasks}
            say(f"cluster up in {rec['cluster_start_s']:.1f} s; worker warm-up "
                f"{', '.join(f'{v:.2f}' for v in warm.values())} s; {noop_tasks} no-op tasks "
                f"{1e3 * noop / noop_tasks:.2f} ms each; plan "
                f"{rec['plan_pickled_bytes'] / 2 ** 20:.1f} MiB pickled")
            for r in range(rounds):
                rd: dict = {"loadavg_before": _loadavg()}
                say(f"round {r + 1}/{rounds}: kernel in-process ...")
                t0 = time.perf_counter()
                for idx in chunks:
                    _kernel_chunk(plan, idx)
                w = time.perf_counter() - t0
                rd["kernel_in_process"] = {"sim_s": w, "vehicle_steps_per_s": _speed(steps, w)}
                say(f"  {_speed(steps, w) / 1e6:.3g} M vehicle-steps/s ({w:.1f} s); sweep "
                    f"in-process ...")
                a = run_sweep(plan, out=root / f"A{r}", chunk=chunk)
                rd["sweep_in_process"] = {"sim_s": a["sim_s"], "total_s": a["total_s"],
                                          "vehicle_steps_per_s": _speed(steps, a["sim_s"])}
                say(f"  {_speed(steps, a['sim_s']) / 1e6:.3g} M vehicle-steps/s "
                    f"({a['sim_s']:.1f} s); kernel on the cluster ...")
                t0 = time.perf_counter()
                got = dict(pool.map(_kernel_chunk, plan, chunks))
                w = time.perf_counter() - t0
                busy = sum(got[k][0] for k in range(len(chunks)))
                cpu = sum(got[k][1] for k in range(len(chunks)))
                rd["kernel_cluster"] = {
                    "sim_s": w, "vehicle_steps_per_s": _speed(steps, w),
                    "tasks_busy_s": busy, "tasks_cpu_s": cpu,
                    "per_task_overhead_ms": 1e3 * (workers * w - busy) / len(chunks),
                    "per_core_vehicle_steps_per_s": _speed(steps, cpu)}
                say(f"  {_speed(steps, w) / 1e6:.3g} M vehicle-steps/s ({w:.1f} s; overhead "
                    f"{rd['kernel_cluster']['per_task_overhead_ms']:.1f} ms per task); sweep "
                    f"on the cluster ...")
                b = run_sweep(plan, out=root / f"B{r}", chunk=chunk, pool=pool)
                rd["sweep_cluster"] = {"sim_s": b["sim_s"], "total_s": b["total_s"],
                                       "vehicle_steps_per_s": _speed(steps, b["sim_s"])}
                same = ((root / f"A{r}" / "results.parquet").read_bytes()
                        == (root / f"B{r}" / "results.parquet").read_bytes())
                rd["results_identical"] = same
                rd["loadavg_after"] = _loadavg()
                k_in = rd["kernel_in_process"]["vehicle_steps_per_s"]
                s_in = rd["sweep_in_process"]["vehicle_steps_per_s"]
                rd["ratios"] = {
                    "sweep_cluster_to_sweep_in_process":
                        rd["sweep_cluster"]["vehicle_steps_per_s"] / s_in,
                    "kernel_cluster_to_kernel_in_process":
                        rd["kernel_cluster"]["vehicle_steps_per_s"] / k_in,
                    "sweep_cluster_to_kernel_in_process":
                        rd["sweep_cluster"]["vehicle_steps_per_s"] / k_in,
                    "sweep_in_process_to_kernel_in_process": s_in / k_in}
                say(f"  {rd['sweep_cluster']['vehicle_steps_per_s'] / 1e6:.3g} M "
                    f"vehicle-steps/s ({b['sim_s']:.1f} s); identical results: {same}; "
                    + ", ".join(f"{k} {v:.2f}" for k, v in rd["ratios"].items()))
                if not same:
                    raise SystemExit("the cluster's results.parquet differs from the "
                                     "in-process one")
                rec["rounds"].append(rd)
            say("the sweep's chunks as timed tasks (CPU time per case) ...")
            t0 = time.perf_counter()
            got = dict(pool.map(_sweep_chunk, plan, chunks))
            w = time.perf_counter() - t0
            cpu = sum(got[k][1] for k in range(len(chunks)))
            rec["sweep_chunks_cpu"] = {
                "wall_s": w, "tasks_busy_s": sum(got[k][0] for k in range(len(chunks))),
                "tasks_cpu_s": cpu, "cpu_ms_per_case": 1e3 * cpu / len(plan),
                "per_core_vehicle_steps_per_s": _speed(steps, cpu)}
            say(f"  {1e3 * cpu / len(plan):.2f} ms of CPU per case ({_speed(steps, cpu) / 1e6:.3g} "
                f"M vehicle-steps per CPU-second)")
    finally:
        tmp.cleanup()
    rec["loadavg"]["after"] = _loadavg()
    rec["best"] = best_of(rec)
    rec["estimate"] = estimate(rec)
    rec["total_s"] = time.perf_counter() - t_start
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "dask_scaling.json").write_text(json.dumps(rec, indent=2) + "\n")
    return rec


def best_of(rec: dict) -> dict:
    """Each measurement's best round (the highest speed: the least disturbed by
    the machine's other jobs) and the ratios of those bests."""
    kinds = ("kernel_in_process", "sweep_in_process", "kernel_cluster", "sweep_cluster")
    b = {k: max(r[k]["vehicle_steps_per_s"] for r in rec["rounds"]) for k in kinds}
    return {**{k: {"vehicle_steps_per_s": v} for k, v in b.items()},
            "ratios": {"sweep_cluster_to_sweep_in_process": b["sweep_cluster"] /
                       b["sweep_in_process"],
                       "kernel_cluster_to_kernel_in_process": b["kernel_cluster"] /
                       b["kernel_in_process"],
                       "sweep_cluster_to_kernel_in_process": b["sweep_cluster"] /
                       b["kernel_in_process"],
                       "sweep_in_process_to_kernel_in_process": b["sweep_in_process"] /
                       b["kernel_in_process"]}}


def estimate(rec: dict, cases: float = 1e6, cores: int = 100, chunk: int = 256,
             bandwidth: float = 1e9) -> dict:
    """The paper estimate of a ``cases`` study on ``cores`` single-threaded
    workers (a core each): the command's planning (its fixed part and its
    per-case slope, measured at two sizes; serial), the sweep chunks' measured CPU time per case, the measured
    per-task overhead (the larger of the no-op and the kernel-task figures),
    the tasks' own plans (``Plan.take``: measured bytes per case, each sent
    once) at ``bandwidth`` bytes/s, and the command's final join and map
    (measured per case, serial)."""
    n = rec["workload"]["cases"]
    cpu_case = rec["sweep_chunks_cpu"]["cpu_ms_per_case"] / 1e3
    tasks = -(-int(cases) // chunk)
    overhead_ms = max(max(r["kernel_cluster"]["per_task_overhead_ms"] for r in rec["rounds"]),
                      rec["noop"]["per_task_ms"])
    planning = rec["plan_fixed_s"] + rec["plan_s_per_case"] * cases
    compute = cases * cpu_case / cores
    overhead = tasks * overhead_ms / 1e3 / cores
    plan_bytes = rec["task_payload_bytes"] / rec["task_payload_cases"] * cases
    transfer = plan_bytes / bandwidth
    join = min(r["sweep_cluster"]["total_s"] - r["sweep_cluster"]["sim_s"]
               for r in rec["rounds"]) / n * cases
    return {"cases": cases, "cores": cores, "chunk": chunk, "tasks": tasks,
            "planning_s": planning, "cpu_s_per_case": cpu_case, "compute_s": compute,
            "per_task_overhead_ms": overhead_ms, "task_overhead_s": overhead,
            "plan_bytes": plan_bytes, "transfer_s": transfer,
            "bandwidth_bytes_per_s": bandwidth, "join_and_map_s": join,
            "total_s": planning + compute + overhead + transfer + join,
            "one_core_s": cases * cpu_case}


def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m benchmarks.dask_scaling",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", type=int, default=10_000)
    p.add_argument("--duration", type=float, default=5.0, help="flight length [s]")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--chunk", type=int, default=256)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--noop-tasks", type=int, default=1000)
    p.add_argument("--out", type=Path, default=Path("quadsmc-out/bench"))
    p.add_argument("--quick", action="store_true",
                   help="40 cases of 0.2 s, chunks of 8, one round: a smoke test")
    a = p.parse_args(argv)
    if a.quick:
        a.cases, a.duration, a.chunk, a.rounds, a.noop_tasks = 40, 0.2, 8, 1, 20
    rec = run(a.cases, a.duration, a.workers, a.chunk, a.rounds, a.noop_tasks, a.out)
    print(json.dumps({"ratios": [r["ratios"] for r in rec["rounds"]],
                      "best": rec["best"], "estimate": rec["estimate"]}, indent=2))
    print(f"dask_scaling.json in {a.out}")


if __name__ == "__main__":
    main()
