"""Honest statuses: quadsmc.status.flight_status on made-up trajectories, and
the statuses a run, a sweep and a tune report for flights the kernel calls
``finished``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from quadsmc.params import airframe
from quadsmc.scenarios.schema import load
from quadsmc.control import CONTROLLERS
from quadsmc.sim.layout import columns

COLUMNS = columns(CONTROLLERS["asmc"])
from quadsmc.status import FAILED, LIFT_HEIGHT, STATUSES, flight_status

PHYSICAL = load("physical-nominal")
IDEAL = load("thesis-nominal")


def flight(t_end=3.0, **cols) -> pd.DataFrame:
    """A hovering flight at its reference (z = 1, x = y = 0) unless told."""
    t = np.linspace(0.0, t_end, int(round(t_end / 0.01)) + 1)
    df = pd.DataFrame(np.zeros((len(t), len(COLUMNS))), columns=list(COLUMNS))
    df["t"] = t
    df["z"] = df["z_ref"] = 1.0
    for k, v in cols.items():
        df[k] = v(t) if callable(v) else v
    return df


def test_a_good_flight_is_finished():
    assert flight_status("finished", flight(), PHYSICAL, airframe()) == "finished"
    assert flight_status("finished", flight(), IDEAL) == "finished"


def test_kernel_failures_pass_through():
    for s in ("diverged", "left-envelope"):
        assert flight_status(s, flight(z=0.0), PHYSICAL, airframe()) == s


def test_never_left_the_ground():
    df = flight(z=-0.001)                       # sitting in the ground spring
    assert flight_status("finished", df, PHYSICAL, airframe()) == "grounded"
    # a hop above the lift height is a lift-off
    hop = flight(z=lambda t: np.where(t < 1, 2 * LIFT_HEIGHT, 0.0))
    assert flight_status("finished", hop, PHYSICAL, airframe()) != "grounded"
    # no ground (ideal mode): no such check
    assert flight_status("finished", df, IDEAL) == "finished"


def test_rotor_at_its_limit_most_of_the_time():
    af = airframe()
    most = flight(saturated=lambda t: (t < 2.5).astype(float))     # 75 % of the window
    assert flight_status("finished", most, PHYSICAL, af) == "saturated"
    some = flight(saturated=lambda t: (t < 1.5).astype(float))     # 25 % of it
    assert flight_status("finished", some, PHYSICAL, af) == "finished"
    # a rotor pinned at w_max counts without the flag
    pinned = flight(w3=af.w_max)
    assert flight_status("finished", pinned, PHYSICAL, af) == "saturated"


def test_ended_far_from_the_reference():
    far = flight(x=lambda t: 53.0 * t / 3.0)
    assert flight_status("finished", far, IDEAL) == "off-track"
    near = flight(x=2.9)
    assert flight_status("finished", near, IDEAL) == "finished"           # default 3 m
    tight = load("thesis-nominal", sets=["envelope.max_tracking_error=1.0"])
    assert flight_status("finished", near, tight) == "off-track"


def test_a_flight_shorter_than_the_metrics_window_keeps_the_kernel_status():
    assert flight_status("finished", flight(t_end=0.5, z=0.0), PHYSICAL, airframe()) == \
        "finished"


def test_status_names():
    assert STATUSES == ("finished", "diverged", "left-envelope", "grounded", "saturated",
                        "off-track")
    assert "finished" not in FAILED and len(FAILED) == 5


# --- the commands ----------------------------------------------------------------------

def quadsmc(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "100"}
    p = subprocess.run([sys.executable, "-m", "quadsmc.cli", *args], cwd=cwd,
                       capture_output=True, text=True, timeout=600, env=env)
    assert p.returncode == 0, f"exit {p.returncode}\n{p.stdout}\n{p.stderr}"
    return p


@pytest.mark.slow
def test_a_50_kg_flight_is_grounded_and_a_falling_one_saturated(tmp_path):
    p = quadsmc(tmp_path, "run", "physical-nominal", "--set", "params.m=50", "--set",
                "duration=1.5", "--out", "G")
    m = json.loads((tmp_path / "G" / "metrics.json").read_text())
    assert m["kernel_status"] == "finished" and m["status"] == "grounded"
    assert "grounded" in p.stdout
    quadsmc(tmp_path, "run", "physical-nominal", "--set", "params.m=50", "--set",
            "initial.z=5.0", "--set", "duration=1.5", "--out", "S")
    m = json.loads((tmp_path / "S" / "metrics.json").read_text())
    assert m["kernel_status"] == "finished" and m["status"] == "saturated"


@pytest.mark.slow
def test_sweep_cells_off_track_are_failed(tmp_path):
    p = quadsmc(tmp_path, "sweep", "thesis-nominal", "--grid", "mass=0.5,0.6", "--set",
                "duration=1.2", "--set", "envelope.max_tracking_error=1e-6", "--out", "S")
    assert "0 finished" in p.stdout and "2 off-track" in p.stdout
    res = pd.read_parquet(tmp_path / "S" / "results.parquet")
    assert res["status"].tolist() == ["off-track", "off-track"]
