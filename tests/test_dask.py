"""``quadsmc sweep`` / ``tune`` / ``compare`` on a real Dask cluster: a ``dask
scheduler`` and two ``dask worker`` processes on localhost (free ports), the
results identical to the in-process run's, also when a worker is killed in
the middle of the sweep (its batch runs again elsewhere)."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import ok, quadsmc_script

pytest.importorskip("distributed")

QUADSMC = quadsmc_script()
DASK = str(Path(sys.executable).parent / "dask")
#: sweep size (the issue's 1,000 cases of 0.5 s; QUADSMC_DASK_CASES to change it)
N_CASES = int(os.environ.get("QUADSMC_DASK_CASES", "1000"))
SWEEP = ["thesis-nominal", "--monte-carlo", str(N_CASES), "--seed", "11", "--set",
         "duration=0.5", "--chunk", "50"]
TUNE = ["physical-nominal", "physical-mass@m0.1", "--params", "lam.z,kp.xy,ki.att",
        "--bounds", "0.3x:3x", "--pop", "8", "--gens", "2", "--set", "duration=1.0",
        "--set", "metrics.t_from=0.5"]

#: a small compare: 2 controllers on physical-wind (2 cases; the SMC baseline of
#: C9-C11 flown too), 2 s with the wind from 1.2 s to 1.6 s, a 2 x 2 robustness grid
COMPARE = ["compare", "pd", "asmc-physical", "--scenarios", "physical-wind", "--set",
           "duration=2", "--set", "disturbance.t0=1.2", "--set", "disturbance.t1=1.6",
           "--grid", "mass=0.5,3", "--grid", "wind=0,2"]
COMPARE_FILES = ("leaderboard.csv", "leaderboard.parquet", "winners.csv", "claims.json",
                 "claims.md", "robustness.parquet")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _run(cwd, *args, timeout=600):
    env = {**os.environ, "COLUMNS": "100"}
    return subprocess.run([QUADSMC, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env)


def _wait_workers(address: str, n: int, timeout: float = 60.0) -> None:
    from distributed import Client
    with Client(address, timeout=timeout) as c:
        c.wait_for_workers(n, timeout=timeout)


@pytest.fixture
def cluster(tmp_path):
    """(address, worker processes); every process it starts is ended by its id."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = []
    logs = tmp_path / "dask-logs"
    logs.mkdir()

    def start(name, *cmd):
        f = open(logs / f"{name}.log", "w")
        p = subprocess.Popen([DASK, *cmd], stdout=f, stderr=subprocess.STDOUT,
                             env={**os.environ}, cwd=tmp_path)
        procs.append(p)
        return p

    try:
        start("scheduler", "scheduler", "--host", "127.0.0.1", "--port", str(port),
              "--no-dashboard")
        workers = [start(f"worker{k}", "worker", address, "--nthreads", "1", "--no-nanny",
                         "--no-dashboard", "--name", f"w{k}") for k in range(2)]
        _wait_workers(address, 2)
        yield address, workers
    finally:
        for p in procs[::-1]:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


@pytest.mark.slow
def test_sweep_and_tune_on_a_cluster_match_in_process(tmp_path, cluster):
    address, workers = cluster
    # in-process references
    ok(_run(tmp_path, "sweep", *SWEEP, "--out", "S0"))
    ok(_run(tmp_path, "tune", *TUNE, "--out", "T0"))
    # the tune on the cluster: the same gains file, history and costs
    ok(_run(tmp_path, "tune", *TUNE, "--out", "T1", "--scheduler", address))
    for name in ("best-gains.toml", "history.csv"):
        assert (tmp_path / "T1" / name).read_bytes() == (tmp_path / "T0" / name).read_bytes()
    # the sweep on the cluster, one worker killed once the first parts are written
    env = {**os.environ, "COLUMNS": "100"}
    p = subprocess.Popen([QUADSMC, "sweep", *SWEEP, "--out", "S1", "--scheduler", address],
                         cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env)
    parts = tmp_path / "S1" / ".parts"
    killed_at = None
    t0 = time.time()
    while p.poll() is None and time.time() - t0 < 300:
        n = len(list(parts.glob("*/part-*.parquet"))) if parts.exists() else 0
        if n >= 1 and killed_at is None:
            os.kill(workers[0].pid, signal.SIGKILL)
            killed_at = n
        time.sleep(0.05)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert killed_at is not None, "the sweep ended before a worker could be killed"
    n_chunks = -(-N_CASES // 50)
    assert killed_at < n_chunks            # killed while chunks were still to run
    assert workers[0].wait(timeout=10) == -signal.SIGKILL
    a = (tmp_path / "S0" / "results.parquet").read_bytes()
    b = (tmp_path / "S1" / "results.parquet").read_bytes()
    assert a == b
    assert f"{N_CASES} cases ({N_CASES} run now" in out


@pytest.mark.slow
def test_compare_on_a_cluster_matches_in_process(tmp_path, cluster):
    """Every entry's flights and its grid's chunks run as tasks on the cluster's
    workers; the leaderboard, winners, claims and robustness files are the same
    bytes, compare.json the same but for its timing."""
    address, _ = cluster
    ok(_run(tmp_path, *COMPARE, "--out", "C0"))
    p = ok(_run(tmp_path, *COMPARE, "--out", "C1", "--scheduler", address))
    # 2 entries: 2 flight tasks and 2 x 2 grid chunks (the grid split per worker)
    assert "2 entries: 6 tasks on the cluster (2 workers)" in p.stderr
    for name in COMPARE_FILES:
        assert (tmp_path / "C1" / name).read_bytes() == (tmp_path / "C0" / name).read_bytes(), \
            name
    a, b = (json.loads((tmp_path / c / "compare.json").read_text()) for c in ("C0", "C1"))
    assert a.pop("timing").keys() == b.pop("timing").keys()
    assert a == b
    board = (tmp_path / "C0" / "leaderboard.csv").read_text().splitlines()
    assert len(board) == 1 + 2 * 2           # a row per controller and case


@pytest.mark.slow
def test_local_workers_match_in_process(tmp_path):
    small = ["thesis-nominal", "--monte-carlo", "60", "--set", "duration=0.3", "--chunk", "16"]
    ok(_run(tmp_path, "sweep", *small, "--out", "A"))
    ok(_run(tmp_path, "sweep", *small, "--out", "B", "--workers", "2"))
    assert (tmp_path / "A" / "results.parquet").read_bytes() == \
        (tmp_path / "B" / "results.parquet").read_bytes()
    # resume: a finished sweep run again on the cluster runs nothing
    p = ok(_run(tmp_path, "sweep", *small, "--out", "B", "--workers", "2"))
    assert "(0 run now, 60 from earlier parts)" in p.stdout


def test_scheduler_and_workers_together_is_a_one_line_error(tmp_path):
    p = _run(tmp_path, "sweep", "thesis-nominal", "--monte-carlo", "2", "--workers", "2",
             "--scheduler", "tcp://127.0.0.1:1")
    assert p.returncode != 0
    assert "--scheduler and --workers" in p.stderr
    assert "Traceback" not in p.stderr
    p = _run(tmp_path, "sweep", "thesis-nominal", "--monte-carlo", "2", "--workers", "0")
    assert p.returncode != 0 and "--workers 0: must be >= 1" in p.stderr
    p = _run(tmp_path, "compare", "pd", "--scenarios", "physical-nominal", "--no-robustness",
             "--workers", "2", "--scheduler", "tcp://127.0.0.1:1", "--out", "C")
    assert p.returncode == 2
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "--scheduler and --workers" in lines[0], p.stderr
    assert not (tmp_path / "C").exists()
