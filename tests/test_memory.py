"""Bounded memory (quadsmc.memory): every command estimates its peak memory
before it allocates and refuses past the limit with one line, exit status 2,
in a few seconds; no MemoryError traceback reaches the user."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadsmc import memory
from quadsmc.errors import QuadsmcError

SRC = str(Path(__file__).resolve().parents[1] / "src")


def quadsmc(cwd: Path, *args: str, timeout: float = 120):
    env = {**os.environ, "COLUMNS": "80",
           "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "quadsmc.cli", *args], cwd=cwd,
                       capture_output=True, text=True, timeout=timeout, env=env)
    return p, time.perf_counter() - t0


def refused(p, took, *words) -> str:
    assert p.returncode == 2, f"exit {p.returncode}\n{p.stdout}\n{p.stderr}"
    assert "Traceback" not in p.stdout + p.stderr and "MemoryError" not in p.stderr
    lines = [x for x in p.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), p.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert took < 5, f"took {took:.1f} s"
    return lines[0]


TUNE = ["tune", "thesis-nominal", "--params", "lam.z", "--bounds", "0.5x:2x"]


@pytest.mark.parametrize("args, words", [
    # the population alone: 10^8 candidates (the kernel's OOM killer at 24 GB before)
    (TUNE + ["--pop", "100000000", "--out", "T"], ["tune", "pop 100000000", "memory"]),
    (TUNE + ["--pop", "5000", "--gens", "20", "--max-memory", "100M", "--out", "T"],
     ["memory", "--max-memory"]),
    # the sweep cap from the axis sizes, before any value is built (181 s before)
    (["sweep", "thesis-nominal", "--grid", "mass=0.1:7:100000000", "--out", "S"],
     ["mass=0.1:7:100000000", "1,000,000"]),
    (["sweep", "thesis-nominal", "--grid", "mass=0.1:7:5000", "--grid", "wind=-1:1:5000",
      "--out", "S"], ["25000000 cases", "1,000,000"]),
    (["sweep", "thesis-nominal", "--monte-carlo", "200000000", "--out", "S"],
     ["200000000 cases"]),
    (["sweep", "thesis-nominal", "--monte-carlo", "900000", "--max-memory", "100M",
      "--out", "S"], ["900000 cases", "memory", "--max-memory"]),
    # a long multi-case run: 6 cases x 3.6 M log rows (a MemoryError traceback before)
    (["run", "thesis-mass", "--set", "duration=3600", "--max-memory", "2G", "--out", "D"],
     ["thesis-mass", "6 case(s)", "memory", "2 GB"]),
    (["reproduce", "--max-memory", "10M", "--out", "R"], ["reproduce", "memory"]),
    (["run", "thesis-nominal", "--max-memory", "lots", "--out", "D"],
     ["--max-memory", "lots", "2G"]),
])
def test_memory_is_refused_before_allocating(tmp_path, args, words):
    p, took = quadsmc(tmp_path, *args)
    refused(p, took, *words)
    assert list(tmp_path.iterdir()) == []                # nothing written


def test_default_limit_is_a_fraction_of_the_machine(tmp_path, monkeypatch):
    from quadsmc.studies.run import run_scenario
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(memory, "physical_memory", lambda: 4 * 2 ** 30)
    assert memory.default_limit() == 2 * 2 ** 30
    ran = []
    monkeypatch.setattr("quadsmc.studies.run.simulate", lambda *a: ran.append(1) or [])
    with pytest.raises(QuadsmcError) as e:
        run_scenario("thesis-mass", sets=["duration=3600"], out=Path("never"))
    assert "50% of this machine's 4 GB" in str(e.value) and "\n" not in str(e.value)
    assert ran == [] and not Path("never").exists()


def test_parse_size():
    assert memory.parse_size("2G") == 2 * 2 ** 30
    assert memory.parse_size("500M") == 500 * 2 ** 20
    assert memory.parse_size("1.5GB") == int(1.5 * 2 ** 30)
    assert memory.parse_size("800k") == 800 * 2 ** 10
    assert memory.parse_size("123") == 123
    assert memory.parse_size("2GiB") == 2 * 2 ** 30
    assert memory.parse_size(None) == memory.default_limit()
    for bad in ("", "G", "-1G", "0", "1X", "two"):
        with pytest.raises(QuadsmcError):
            memory.parse_size(bad)


def test_estimates_follow_the_allocations():
    """The run estimate is the log run_batch allocates (x RUN_COPIES)."""
    from quadsmc.scenarios import build_batch, load
    b = build_batch(load("thesis-mass", sets=["duration=2"]))
    assert memory.log_rows(b) == 2001
    assert memory.log_bytes(b) == 6 * 2001 * len(b.columns) * 8
    from quadsmc.studies.sweep import sweep_bytes
    assert sweep_bytes(2000) > sweep_bytes(1000) > 0


def test_memory_error_reaches_the_user_as_one_line(tmp_path, monkeypatch):
    """Should an estimate be too low: the MemoryError is one line, exit 2."""
    from typer.testing import CliRunner

    from quadsmc import cli

    def boom(*a, **k):
        raise MemoryError()
    monkeypatch.setattr("quadsmc.studies.run.simulate", boom)
    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(cli.app, ["run", "thesis-nominal", "--set", "duration=0.05",
                                     "--out", "D"])
    assert r.exit_code == 2, r.output
    lines = [x for x in r.output.splitlines() if x.strip()]
    assert len(lines) == 1 and "out of memory" in lines[0], r.output
    assert not (tmp_path / "D").exists() or list((tmp_path / "D").iterdir()) == []


def test_an_unallocatable_log_is_one_line():
    """run_batch's own allocation, with no estimate in front of it."""
    import numpy as np
    from dataclasses import replace

    from quadsmc.scenarios import build_batch, load
    from quadsmc.sim.runner import run_batch
    b = build_batch(load("thesis-nominal", sets=["duration=0.01"]))
    huge = replace(b, n_steps=2 ** 50)
    with pytest.raises(QuadsmcError) as e:
        run_batch(huge)
    assert "not enough memory" in str(e.value) and "\n" not in str(e.value)
    assert np.isfinite(b.dt)
