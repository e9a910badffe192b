"""``quadsmc bench`` in its tiny configuration (``--quick``: 0.2 s flights, a
batch of 8): the command runs, prints its tables and writes bench.json with
every entry.  No timing is judged here: speeds are measured, not asserted."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

KEYS = ("plain_python", "solve_ivp", "quadsmc_single", "quadsmc_batch",
        "quadsmc_batch_turbulence", "rotorpy_single", "rotorpy_batch")
ALWAYS = ("plain_python", "solve_ivp", "quadsmc_single", "quadsmc_batch",
          "quadsmc_batch_turbulence")


def _script() -> str:
    exe = Path(sys.executable).parent / "quadsmc"
    return str(exe) if exe.is_file() else shutil.which("quadsmc")


def _positive(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v) and v > 0


def _installed(*mods) -> bool:
    return all(importlib.util.find_spec(m) is not None for m in mods)


#: what each RotorPy entry needs: the single flight is numpy; the batched one torch
NEEDS = {"rotorpy_single": ("rotorpy",), "rotorpy_batch": ("rotorpy", "torch")}


def test_bench_quick(tmp_path):
    out = tmp_path / "bench"
    env = {**os.environ, "COLUMNS": "100"}
    r = subprocess.run([_script(), "bench", "--quick", "--out", str(out)], cwd=tmp_path,
                       capture_output=True, text=True, timeout=1200, env=env)
    assert r.returncode == 0, r.stderr
    for k in ALWAYS:
        assert k in r.stdout
    data = json.loads((out / "bench.json").read_text())
    for k in KEYS:
        assert k in data, k
        assert "vehicle_steps_per_s" in data[k], k
    for k in ALWAYS:
        e = data[k]
        assert _positive(e["vehicle_steps_per_s"]), (k, e)
        assert _positive(e["simulated_s"]) and e["vehicle_steps"] >= 1, (k, e)
    assert data["quadsmc_batch"]["vehicles"] == 8
    assert data["quadsmc_single"]["statuses"] == {"finished": 1}
    assert data["quadsmc_batch"]["statuses"] == {"finished": 8}
    assert data["quadsmc_batch_turbulence"]["statuses"] == {"finished": 8}
    assert math.isfinite(data["quadsmc_batch_turbulence"]["turbulence_cost"])
    # the scipy loop flies the same flight as the kernel
    assert data["solve_ivp"]["final_pos_diff_vs_kernel_m"] < 1e-4
    for k in ("rotorpy_single", "rotorpy_batch"):
        e = data[k]
        if _installed(*NEEDS[k]):
            assert _positive(e["vehicle_steps_per_s"]), (k, e)
            assert e["completed"], (k, e)
        else:
            assert e["vehicle_steps_per_s"] is None and e["skipped"], (k, e)
    if _installed("rotorpy") and not _installed("torch"):
        assert "torch" in data["rotorpy_batch"]["skipped"]
        assert data["ratios"]["quadsmc_batch_to_rotorpy_batch_best"] is None
    if _installed("rotorpy", "torch"):
        assert data["rotorpy_batch"]["best_batch_size"] in data["rotorpy_batch"]["batch_sizes_tried"]
    # the C reference flies the kernel's flight (where a compiler exists)
    c = data["c_reference"]
    if shutil.which("cc") or shutil.which("gcc") or shutil.which("clang"):
        assert _positive(c["vehicle_steps_per_s"]), c
        assert c["final_pos_diff_vs_kernel_m"] < 1e-6
        assert c["statuses"] == {"finished": 1}
        assert _positive(data["ratios"]["quadsmc_single_to_c_reference"])
    else:
        assert c["vehicle_steps_per_s"] is None and "compiler" in c["skipped"]
    for key, action in (("gym_vector", "rotor_speeds"), ("gym_vector_rates", "thrust_rates")):
        g = data[key]
        assert _positive(g["vehicle_steps_per_s"]) and g["vehicles"] == 8
        assert g["action"] == action
        assert g["vehicle_steps_per_s"] == pytest.approx(g["env_steps_per_s"]
                                                         * g["plant_steps_per_env_step"])
    assert _positive(data["jit_compile_s"]) and _positive(data["warm_run_s"])
    assert data["jit_compile"]["cache_files_written"] > 0
    assert set(KEYS) <= set(data["ratios"])
    assert data["ratios"]["plain_python"]["to_plain_python"] == 1.0


def test_bench_refuses_a_file_as_output(tmp_path):
    f = tmp_path / "f"
    f.write_text("x")
    r = subprocess.run([_script(), "bench", "--quick", "--out", str(f)], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "not a folder" in r.stderr
    assert f.read_text() == "x"


@pytest.mark.slow
def test_dask_scaling_quick(tmp_path):
    """benchmarks/dask_scaling.py in its tiny configuration (40 cases of 0.2 s on 2
    local workers): it runs, the cluster's sweep gives the in-process results, and
    dask_scaling.json holds every figure the README quotes."""
    pytest.importorskip("distributed")
    root = Path(__file__).resolve().parents[1]
    r = subprocess.run([sys.executable, "-m", "benchmarks.dask_scaling", "--quick", "--out",
                        str(tmp_path)], cwd=root, capture_output=True, text=True, timeout=600,
                       check=False,
                       env={**os.environ, "COLUMNS": "100"})
    assert r.returncode == 0, r.stderr
    d = json.loads((tmp_path / "dask_scaling.json").read_text())
    assert d["workload"]["cases"] == 40 and d["workload"]["vehicle_steps"] == 40 * 200
    assert len(d["worker_warmup_s"]) == 2
    (rd,) = d["rounds"]
    assert rd["results_identical"] is True
    for k in ("kernel_in_process", "sweep_in_process", "kernel_cluster", "sweep_cluster"):
        assert _positive(rd[k]["vehicle_steps_per_s"]), k
    for k, v in d["best"]["ratios"].items():
        assert _positive(v), k
    assert _positive(d["noop"]["per_task_ms"]) and _positive(d["plan_pickled_bytes"])
    e = d["estimate"]
    assert e["tasks"] == -(-1_000_000 // 256)
    assert _positive(d["plan_s"]) and d["plan_s_per_case"] >= 0
    assert _positive(d["task_payload_bytes"])
    assert e["total_s"] == pytest.approx(e["planning_s"] + e["compute_s"] + e["task_overhead_s"]
                                         + e["transfer_s"] + e["join_and_map_s"])
    assert e["transfer_s"] == pytest.approx(1e6 * d["task_payload_bytes"]
                                            / d["task_payload_cases"] / 1e9)
    assert e["compute_s"] == pytest.approx(1e6 * d["sweep_chunks_cpu"]["cpu_ms_per_case"]
                                           / 1e3 / 100)
