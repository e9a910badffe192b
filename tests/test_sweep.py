"""``quadsmc sweep``: a grid (and Monte Carlo) of flights, results.parquet with
one row per case, the robustness map, and resuming after a kill.

The command-line tests run the installed console script in a fresh folder;
flights are kept short (``--set duration=...``).  The first run compiles the
kernel (numba caches it on disk for the rest).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from quadsmc.errors import QuadsmcError
from quadsmc.studies.sweep import parse_axis, parse_grid, plan_sweep
from helpers import quadsmc_script


QUADSMC = quadsmc_script()
GRID = ["--grid", "mass=0.3:1.2:4", "--grid", "wind=-2,0,2"]
PNG = b"\x89PNG\r\n\x1a\n"


def _env() -> dict:
    env = {**os.environ, "COLUMNS": "80"}
    for k in ("FORCE_COLOR", "TERM_PROGRAM"):
        env.pop(k, None)
    return env


def quadsmc(cwd: Path, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([QUADSMC, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=_env())


def ok(p: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert p.returncode == 0, f"exit {p.returncode}\nstdout:\n{p.stdout}\nstderr:\n{p.stderr}"
    assert "Traceback" not in p.stderr + p.stdout
    return p


@pytest.fixture(scope="module", autouse=True)
def compiled(tmp_path_factory):
    """One tiny sweep first, so that the kernel is compiled (and cached) once."""
    ok(quadsmc(tmp_path_factory.mktemp("warm"), "sweep", "thesis-nominal", "--grid",
               "mass=0.5", "--set", "duration=0.01", "--out", "W"))


# --- 1. a small sweep -------------------------------------------------------------

def test_small_sweep_writes_results_and_map(tmp_path):
    p = ok(quadsmc(tmp_path, "sweep", "thesis-nominal", *GRID, "--set", "duration=1.0",
                   "--out", "S"))
    assert "12 cases (12 run now, 0 from earlier parts)" in p.stdout
    d = tmp_path / "S"
    df = pd.read_parquet(d / "results.parquet")
    assert len(df) == 12
    assert df["case"].tolist() == list(range(12))
    for col in ("mass", "wind", "status", "t_end", "z_settling_time", "z_overshoot",
                "x_max_abs_error", "psi_rmse", "z_effort", "pos_max_error"):
        assert col in df.columns, col
    # the grid: mass slowest, wind fastest
    assert np.allclose(df["mass"], np.repeat([0.3, 0.6, 0.9, 1.2], 3))
    assert np.allclose(df["wind"], np.tile([-2.0, 0.0, 2.0], 4))
    assert set(df["status"]) <= {"finished", "diverged", "left-envelope"}
    fin = df["status"] == "finished"
    assert np.allclose(df.loc[fin, "t_end"], 1.0)
    assert np.isfinite(df.loc[fin, "pos_max_error"]).all()
    assert np.allclose(df["pos_max_error"],
                       df[["x_max_abs_error", "y_max_abs_error", "z_max_abs_error"]].max(axis=1))
    assert (d / "robustness-map.png").read_bytes()[:8] == PNG
    spec = json.loads((d / "sweep.json").read_text())
    assert spec["cases"] == 12 and [a["name"] for a in spec["axes"]] == ["mass", "wind"]
    assert spec["log_dt"] == pytest.approx(0.01)
    assert not [f for f in d.rglob("*") if ".tmp-" in f.name]

    # the same command again: nothing runs, the same results
    p = ok(quadsmc(tmp_path, "sweep", "thesis-nominal", *GRID, "--set", "duration=1.0",
                   "--out", "S"))
    assert "12 cases (0 run now, 12 from earlier parts)" in p.stdout
    pd.testing.assert_frame_equal(pd.read_parquet(d / "results.parquet"), df)

    # another command in the same folder: its own parts, not the stale ones
    p = ok(quadsmc(tmp_path, "sweep", "thesis-nominal", *GRID, "--set", "duration=0.5",
                   "--out", "S"))
    assert "12 cases (12 run now, 0 from earlier parts)" in p.stdout
    assert np.allclose(pd.read_parquet(d / "results.parquet")["t_end"], 0.5)
    assert len(list((d / ".parts").iterdir())) == 1


def test_monte_carlo_rows_hold_the_draws(tmp_path):
    args = ("sweep", "thesis-nominal", "--grid", "mass=0.5,1", "--monte-carlo", "3",
            "--seed", "7", "--set", "duration=0.3")
    ok(quadsmc(tmp_path, *args, "--out", "A"))
    df = pd.read_parquet(tmp_path / "A" / "results.parquet")
    assert len(df) == 6
    assert df["mc_draw"].tolist() == [0, 1, 2, 0, 1, 2]
    for c in ("mc_mass_factor", "mc_Ixx_factor", "mc_Iyy_factor", "mc_Izz_factor"):
        assert ((df[c] >= 0.8) & (df[c] <= 1.2)).all(), c
    assert np.allclose(df["plant_m"], df["mass"] * df["mc_mass_factor"])
    assert np.allclose(df["plant_Ixx"], 7.5e-3 * df["mc_Ixx_factor"])
    assert ((df["mc_wind"] >= -1.8) & (df["mc_wind"] <= 1.8)).all()
    assert df["mc_mass_factor"].nunique() == 6
    # deterministic in the seed
    ok(quadsmc(tmp_path, *args, "--chunk", "4", "--out", "B"))
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "B" / "results.parquet"), df)


# --- 2. killed midway, resumed ------------------------------------------------------

def test_killed_sweep_resumes_to_the_same_results(tmp_path):
    args = ["sweep", "thesis-nominal", "--grid", "mass=0.3:1.5:6", "--grid", "wind=-2:2:4",
            "--chunk", "2"]                       # 24 flights of 20 s, 12 parts of 2
    parts = tmp_path / "K" / ".parts"
    proc = subprocess.Popen([QUADSMC, *args, "--out", "K"], cwd=tmp_path, env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 300
        while not list(parts.glob("*/part-*.parquet")):
            assert proc.poll() is None, "the sweep ended before writing a part"
            assert time.monotonic() < deadline, "no part after 300 s"
            time.sleep(0.001)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    n_parts = len(list(parts.glob("*/part-*.parquet")))
    assert not (tmp_path / "K" / "results.parquet").exists(), "killed too late"
    assert 1 <= n_parts < 12

    p = ok(quadsmc(tmp_path, *args, "--out", "K"))
    reused = 2 * n_parts
    assert f"24 cases ({24 - reused} run now, {reused} from earlier parts)" in p.stdout
    resumed = pd.read_parquet(tmp_path / "K" / "results.parquet")
    assert resumed["case"].is_unique and resumed["case"].tolist() == list(range(24))

    ok(quadsmc(tmp_path, *args, "--out", "U"))
    whole = pd.read_parquet(tmp_path / "U" / "results.parquet")
    pd.testing.assert_frame_equal(resumed, whole)
    assert len(list((tmp_path / "K" / ".parts").glob("*/part-*.parquet"))) == 12


# --- 3. bad input: one line, exit 2 ---------------------------------------------------

@pytest.mark.parametrize("args", [
    ["--grid", "mass"],
    ["--grid", "mass=1:2"],
    ["--grid", "mass=0.1:7:x"],
    ["--grid", "wind=a,b"],
    ["--grid", "dt=0.001,0.002"],
    ["--grid", "mass=1,2", "--metric", "no_such_metric"],
    [],
])
def test_bad_sweep_is_one_line_exit_2(tmp_path, args):
    p = quadsmc(tmp_path, "sweep", "thesis-nominal", *args, "--set", "duration=0.1",
                "--out", "X")
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), p.stderr
    assert "Traceback" not in p.stderr + p.stdout
    assert not (tmp_path / "X" / "results.parquet").exists()


# --- the plan, in process (no flights) --------------------------------------------------

def test_parse_axis():
    a = parse_axis("mass=0.1:7:20")
    assert a.name == "mass" and len(a.values) == 20 and a.values[0] == 0.1 and a.values[-1] == 7
    assert parse_axis("wind=-3:3:13").values[6] == 0.0
    assert parse_axis("params.Ixx=0.006, 0.0075").values == (0.006, 0.0075)
    assert parse_axis("controller.switching=tanh,sign").values == ("tanh", "sign")
    assert parse_axis("mass=2").values == (2.0,)


@pytest.mark.parametrize("spec", [
    "mass", "=1,2", "mass=", "mass=1:2", "mass=1:2:3:4", "mass=a:2:3", "mass=1:2:0",
    "mass=1:2:2.5", "mass=1:1:3", "mass=0,1", "mass=-1:1:3", "wind=tanh,sign", "mass=1,,2",
    "mass=1,1", "mass=nan,1", "mass=1:inf:3", "a..b=1,2",
])
def test_bad_axis_is_one_line(spec):
    with pytest.raises(QuadsmcError) as err:
        parse_axis(spec)
    assert "\n" not in str(err.value) and spec.split("=")[0] in str(err.value)


@pytest.mark.parametrize("grid", [
    ["mass=1,2", "mass=3,4"],
    ["params.m=1,2", "params=1,2"],
])
def test_bad_grid(grid):
    with pytest.raises(QuadsmcError):
        parse_grid(grid)


@pytest.mark.parametrize("grid, word", [
    (["duration=1,2"], "shared"),
    (["envelope.max_tilt=1,1.2"], "shared"),
    (["mode=ideal,physical"], "control rate"),
    (["nosuch=1,2"], "unknown key"),
    (["params.Ixx=0,1"], "greater than 0"),
    (["status=1,2"], "results column"),
])
def test_bad_field_axis_is_one_line(grid, word):
    with pytest.raises(QuadsmcError) as err:
        plan_sweep("thesis-nominal", ["duration=0.1"], grid=grid)
    assert "\n" not in str(err.value) and word in str(err.value)


def test_plan_sets_each_case_plant_and_disturbance():
    from quadsmc.disturbance import D_PHI, D_T0, D_T1, D_Z
    from quadsmc.params import A_IXX, A_M
    plan = plan_sweep("thesis-nominal", ["duration=0.1"],
                      grid=["mass=0.5,2", "wind=-1,1", "params.Ixx=0.006,0.009"])
    assert len(plan) == 8
    assert np.allclose(plan.P[:, A_M], np.repeat([0.5, 2.0], 4))
    assert np.allclose(plan.P[:, A_IXX], np.tile([0.006, 0.009], 4))
    assert np.allclose(plan.D[:, D_PHI], np.tile(np.repeat([-1.0, 1.0], 2), 2))
    assert np.allclose(plan.D[:, D_Z], plan.D[:, D_PHI])
    assert np.allclose(plan.D[:, D_T0], 5.0) and np.allclose(plan.D[:, D_T1], 15.0)
    # the controller keeps the nominal mass; params.Ixx is the controller's too
    b = plan.combo_batch
    assert len(b) == 2 and not np.array_equal(b.C[0], b.C[1])
    # the scenario's own disturbance window
    plan = plan_sweep("thesis-wind", ["duration=0.1", "disturbance.t0=2", "disturbance.t1=3"],
                      grid=["wind=0.5"])
    assert plan.dropped_cases == 2
    assert plan.D[0, D_T0] == 2.0 and plan.D[0, D_T1] == 3.0 and plan.D[0, D_PHI] == 0.5


def test_plan_key_follows_the_definition():
    a = plan_sweep("thesis-nominal", ["duration=0.1"], grid=["mass=1,2"])
    assert plan_sweep("thesis-nominal", ["duration=0.1"], grid=["mass=1,2"]).key == a.key
    assert plan_sweep("thesis-nominal", ["duration=0.2"], grid=["mass=1,2"]).key != a.key
    assert plan_sweep("thesis-nominal", ["duration=0.1"], grid=["mass=1,3"]).key != a.key
    assert plan_sweep("thesis-nominal", ["duration=0.1"], grid=["mass=1,2"],
                      monte_carlo=2, seed=1).key != a.key
    m1 = plan_sweep("thesis-nominal", ["duration=0.1"], monte_carlo=4, seed=1)
    m2 = plan_sweep("thesis-nominal", ["duration=0.1"], monte_carlo=4, seed=1)
    m3 = plan_sweep("thesis-nominal", ["duration=0.1"], monte_carlo=4, seed=2)
    pd.testing.assert_frame_equal(m1.cases, m2.cases)
    assert not m1.cases["mc_mass_factor"].equals(m3.cases["mc_mass_factor"])
    assert m1.key != m3.key


def test_map_scale_is_log_or_clipped_and_failed_cells_are_marked(tmp_path, monkeypatch):
    """A hand-made results frame on a planned 3 x 3 grid (no flight): one 53 m
    outlier among centimetre errors gets a log colour scale, not a linear one
    set by the outlier; a grounded and a diverged cell are marked by status
    in the legend."""
    import quadsmc.studies.sweep as sw
    plan = sw.plan_sweep("thesis-nominal", grid=["mass=0.3,0.6,0.9", "wind=-2,0,2"])
    seen = {}
    monkeypatch.setattr(sw, "save_png", lambda fig, path: seen.setdefault("fig", fig))
    err = np.array([0.01, 0.02, 0.015, 53.0, 0.012, 0.03, 0.02, 0.01, 0.011])
    status = ["finished"] * 9
    status[1], status[5] = "grounded", "diverged"
    res = pd.DataFrame({"case": range(9), "mass": np.repeat([0.3, 0.6, 0.9], 3),
                        "wind": np.tile([-2.0, 0.0, 2.0], 3), "status": status,
                        "pos_max_error": err})
    sw.draw_map(res, plan, "pos_max_error", tmp_path / "m.png")
    fig = seen["fig"]
    from matplotlib.collections import QuadMesh
    from matplotlib.colors import LogNorm
    meshes = [c for ax in fig.axes for c in ax.collections
              if isinstance(c, QuadMesh) and c.get_array() is not None
              and c.get_array().size == 9]
    assert meshes and all(isinstance(m.norm, LogNorm) for m in meshes)
    labels = " ".join(t.get_text() for ax in fig.axes if ax.get_legend()
                      for t in ax.get_legend().get_texts())
    assert "grounded" in labels and "diverged" in labels


# --- the chunk's status and metrics, computed a block at a time ------------------

def _same(a: float, b: float) -> bool:
    return (np.isnan(a) and np.isnan(b)) or a == b


def test_chunk_figures_are_those_of_each_flight_alone():
    """run_chunk judges blocks of cases at once (flight_status_rows,
    flight_metrics_rows); each case's status and every metric must be
    bit-identical to its flight's table judged alone (flight_status,
    flight_metrics), here with flights of several lengths (two leave the
    envelope after the metrics window opens, one before it) and statuses."""
    from quadsmc.metrics import flight_metrics
    from quadsmc.params import AIRFRAME_FIELDS, Airframe
    from quadsmc.sim.layout import STATUS_NAMES
    from quadsmc.sim.runner import run_batch
    from quadsmc.status import flight_status
    from quadsmc.studies.sweep import chunk_batch, run_chunk

    plan = plan_sweep("thesis-nominal", grid=["mass=0.1,0.5,3", "wind=-40,0,10"],
                      sets=["envelope.max_pos=1.5", "duration=8"])
    idx = np.arange(len(plan))
    got = run_chunk(plan, idx)
    b = chunk_batch(plan, idx)
    rows, status, n_valid = run_batch(b, log=True)
    lengths = {int(n) for n in n_valid}
    assert len(lengths) >= 3, lengths            # the blocks differ in length
    assert {"finished", "left-envelope"} <= set(got["status"])
    metric_cols = [c for c in got.columns if c.split("_", 1)[0] in
                   ("x", "y", "z", "phi", "theta", "psi") and c not in ("x", "y", "z")]
    assert len(metric_cols) == 6 * 8 + 4 * 2       # 8 a channel, effort and chattering on 4
    for j in idx:
        df = pd.DataFrame(rows[j, :n_valid[j]], columns=list(b.columns))
        af = Airframe.model_construct(**dict(zip(AIRFRAME_FIELDS, plan.P[j].tolist())))
        sc = plan.combos[plan.combo_of_case[j]]
        assert got["status"][j] == flight_status(STATUS_NAMES[int(status[j])], df, sc, af)
        alone = flight_metrics(df, band=sc.metrics.band, t_from=sc.metrics.t_from)
        for c in metric_cols:
            ch, k = c.split("_", 1)
            if ch in alone:
                assert _same(got[c][j], alone[ch][k]), (j, c, got[c][j], alone[ch][k])
            else:
                assert np.isnan(got[c][j]), (j, c)


def test_plan_rows_are_those_of_the_scenario_api():
    """plan_sweep fills the plants and winds of a Monte Carlo on a mass grid a
    block at a time; every case's kernel arrays must be what the Scenario API
    gives that case alone (its airframe with the drawn m and inertias, its
    step wind)."""
    from quadsmc.disturbance import StepDisturbance

    plan = plan_sweep("physical-nominal", grid=["mass=0.3,1"], monte_carlo=6, seed=4)
    assert len(plan) == 12
    for i in range(len(plan)):
        row = plan.cases.iloc[i]
        sc = plan.combos[plan.combo_of_case[i]]
        base = sc.airframe({"m": float(row["mass"])})
        drawn = {"m": base.m * row["mc_mass_factor"], "Ixx": base.Ixx * row["mc_Ixx_factor"],
                 "Iyy": base.Iyy * row["mc_Iyy_factor"], "Izz": base.Izz * row["mc_Izz_factor"]}
        assert plan.P[i].tobytes() == sc.airframe(drawn).to_array().tobytes(), i
        assert row["plant_m"] == drawn["m"] and row["plant_Izz"] == drawn["Izz"]
        d = sc.disturbance
        want = StepDisturbance.wind(float(row["mc_wind"]), *((d.t0, d.t1) if d else (5.0, 15.0)))
        assert plan.D[i].tobytes() == want.to_array().tobytes(), i
    assert len(set(plan.P[:, 0].tolist())) == 12            # every case its own mass
