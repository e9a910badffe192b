"""The ``quadsmc`` command line as a user sees it: the installed console
script run in a fresh folder, its exit status, stdout, stderr and files.

Runs are kept short (``--set duration=...``); the first one compiles the
kernel (numba caches it on disk for the rest).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path

import pandas as pd
import pytest
from helpers import quadsmc_script

PACKAGED = (
    "thesis-openloop-throttle", "thesis-openloop-roll", "thesis-openloop-pitch",
    "thesis-openloop-yaw", "thesis-nominal", "thesis-wind", "thesis-mass",
    "thesis-smc-nominal", "thesis-smc-wind",
)
CASES = {
    "thesis-wind": ("wind+1.8", "wind-1.8"),
    "thesis-smc-wind": ("wind+1.8", "wind-1.8"),
    "thesis-mass": ("m0.1", "m0.5", "m1", "m3", "m5", "m7"),
}
REQUIRED_COLUMNS = (
    "t x y z phi theta psi dx dy dz dphi dtheta dpsi U1 U2 U3 U4 w1 w2 w3 w4 "
    "x_ref y_ref z_ref phi_ref theta_ref psi_ref "
    "gamma_phi gamma_theta gamma_psi gamma_z gamma_x gamma_y "
    "s_phi s_theta s_psi s_z s_x s_y").split()
CHANNELS = ("phi", "theta", "psi", "z", "x", "y")
SHORT = ["--set", "duration=0.2"]


QUADSMC = quadsmc_script()


def quadsmc(cwd: Path, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run the console script in ``cwd`` as a user at a (non-tty) 80-column
    terminal would."""
    env = {**os.environ, "COLUMNS": "80"}
    for k in ("FORCE_COLOR", "TERM_PROGRAM"):
        env.pop(k, None)
    return subprocess.run([QUADSMC, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env)


def ok(p: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert p.returncode == 0, f"exit {p.returncode}\nstdout:\n{p.stdout}\nstderr:\n{p.stderr}"
    assert "Traceback" not in p.stderr + p.stdout
    return p


def leftovers(folder: Path) -> list[str]:
    """Temporary or replaced folders the atomic writer must not leave behind."""
    return sorted(p.name for p in folder.iterdir() if ".tmp-" in p.name or ".old-" in p.name)


def listing(folder: Path) -> list[str]:
    """The folder's entries less the manifest quadsmc writes in every output folder."""
    return sorted(x.name for x in folder.iterdir() if x.name != ".quadsmc-manifest.json")


def read_run(folder: Path) -> tuple[pd.DataFrame, dict]:
    assert (folder / "trajectory.csv").is_file(), f"no trajectory.csv in {folder}"
    assert (folder / "metrics.json").is_file(), f"no metrics.json in {folder}"
    return (pd.read_csv(folder / "trajectory.csv"),
            json.loads((folder / "metrics.json").read_text()))


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="session", autouse=True)
def compiled(tmp_path_factory):
    """One short run first, so that the kernel is compiled (and cached) once."""
    ok(quadsmc(tmp_path_factory.mktemp("warm"), "run", "thesis-nominal",
               "--set", "duration=0.01", "--out", "W"))


# --- 1. a single run ------------------------------------------------------------

def test_run_writes_trajectory_and_metrics(tmp_path):
    p = ok(quadsmc(tmp_path, "run", "thesis-nominal", "--set", "duration=0.5", "--out", "D"))
    assert "finished" in p.stdout and "written to D" in p.stdout
    d = tmp_path / "D"
    assert listing(d) == ["columns.json", "metrics.json",
                                                   "scenario.toml", "trajectory.csv"]
    assert leftovers(tmp_path) == []

    header = (d / "trajectory.csv").read_text().splitlines()[0].split(",")
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    assert not missing, f"trajectory.csv lacks columns {missing}"
    assert len(header) == len(set(header))

    df, m = read_run(d)
    assert df["t"].iloc[0] == 0.0
    assert df["t"].iloc[-1] == pytest.approx(0.5)
    assert len(df) == 501                                   # dt = 1e-3, both ends
    assert df["t"].is_monotonic_increasing
    assert df.notna().all().all() and df.map(math.isfinite).all().all()

    assert m["status"] == "finished"
    assert m["scenario"] == m["case"] == "thesis-nominal"
    assert m["mode"] == "ideal" and m["controller"] == "asmc"
    assert m["duration"] == pytest.approx(0.5) and m["t_end"] == pytest.approx(0.5)
    assert set(CHANNELS) <= set(m["channels"])
    for ch in CHANNELS:
        per = m["channels"][ch]
        assert isinstance(per, dict) and {"settling_time", "overshoot", "max_abs_error",
                                          "rmse"} <= set(per), (ch, per)
        for v in per.values():                              # JSON: numbers or null
            assert v is None or isinstance(v, (int, float)), (ch, per)
    assert m["peaks"]["U1_max"] == pytest.approx(df["U1"].max())


def test_metrics_json_is_strict_json(tmp_path):
    """No NaN / Infinity tokens (not JSON): non-finite numbers are null."""
    ok(quadsmc(tmp_path, "run", "thesis-nominal", *SHORT, "--out", "D"))
    text = (tmp_path / "D" / "metrics.json").read_text()

    def refuse(tok):
        raise AssertionError(f"non-JSON number {tok} in metrics.json")
    json.loads(text, parse_constant=refuse)


def test_run_without_out_uses_the_default_folder(tmp_path):
    p = ok(quadsmc(tmp_path, "run", "thesis-nominal", *SHORT, "--mode", "physical"))
    d = tmp_path / "quadsmc-out" / "runs" / "thesis-nominal-physical"
    df, m = read_run(d)
    assert m["mode"] == "physical" and m["model"] == "newton-euler"
    assert m["actuator"] == "rotors"
    assert str(Path("quadsmc-out") / "runs" / "thesis-nominal-physical") in p.stdout


# --- 2. several cases ------------------------------------------------------------

@pytest.mark.parametrize("scenario", ["thesis-wind", "thesis-mass"])
def test_cases_get_one_folder_each(tmp_path, scenario):
    p = ok(quadsmc(tmp_path, "run", scenario, *SHORT, "--out", "D"))
    d = tmp_path / "D"
    assert listing(d) == sorted(CASES[scenario])
    assert leftovers(tmp_path) == []
    for case in CASES[scenario]:
        assert case in p.stdout
        df, m = read_run(d / case)
        assert m["case"] == case and m["scenario"] == scenario
        assert m["status"] == "finished"
        assert df["t"].iloc[-1] == pytest.approx(0.2)
        assert set(REQUIRED_COLUMNS) <= set(df.columns)
    if scenario == "thesis-mass":     # each case its own plant mass
        masses = {c: json.loads((d / c / "metrics.json").read_text())["plant"]["m"]
                  for c in CASES[scenario]}
        assert masses == {"m0.1": 0.1, "m0.5": 0.5, "m1": 1, "m3": 3, "m5": 5, "m7": 7}


# --- 3. the packaged scenarios ------------------------------------------------------

def test_scenarios_lists_all_packaged(tmp_path):
    p = ok(quadsmc(tmp_path, "scenarios"))
    listed = {w for line in p.stdout.splitlines() for w in line.replace("│", " ").split()
              if w.startswith("thesis-")}
    assert listed == set(PACKAGED)
    assert p.stderr.strip() == ""


@pytest.mark.parametrize("scenario", PACKAGED)
def test_every_packaged_scenario_runs(tmp_path, scenario):
    ok(quadsmc(tmp_path, "run", scenario, *SHORT, "--out", "D"))
    folders = [tmp_path / "D" / c for c in CASES[scenario]] if scenario in CASES \
        else [tmp_path / "D"]
    for f in folders:
        df, m = read_run(f)
        assert m["status"] == "finished", (f, m["status"])
        assert df.map(math.isfinite).all().all()


# --- 4. bad input -------------------------------------------------------------------

BAD = {
    # id: (files to write, arguments, words the one stderr line must hold)
    "toml-syntax": ({"bad.toml": 'name = "unterminated\nduration = 1\n'},
                    ["bad.toml"], ["bad.toml", "not valid TOML"]),
    "unknown-top-key": ({"s.toml": "colour = 1\n"}, ["s.toml"], ["colour", "unknown key"]),
    "unknown-nested-key": ({"s.toml": "[controller]\nfoo = 1\n"}, ["s.toml"],
                           ["controller.foo", "unknown key"]),
    "unknown-params-key": ({"s.toml": "[params]\nmass = 1\n"}, ["s.toml"],
                           ["params.mass", "unknown key"]),
    "file-params-m": ({"s.toml": "[params]\nm = -1\n"}, ["s.toml"],
                      ["params.m", "-1", "greater than 0"]),
    "no-such-file": ({}, ["nope.toml"], ["nope.toml", "no such file"]),
    "no-such-file-in-folder": ({}, ["sub/nope.toml"], ["sub/nope.toml", "no such file"]),
    "no-such-scenario": ({}, ["thesis-nope"], ["thesis-nope", "quadsmc scenarios"]),
    "binary-file": ({"bin.toml": b"\xff\xfe\x00\x81garbage"}, ["bin.toml"], ["bin.toml"]),
    "set-params-m": ({}, ["thesis-nominal", "--set", "params.m=-1"],
                     ["params.m", "-1", "greater than 0"]),
    "set-params-m-multicase": ({}, ["thesis-wind", "--set", "params.m=-1"],
                               ["params.m", "greater than 0"]),
    "set-params-m-inf": ({}, ["thesis-nominal", "--set", "params.m=inf"],
                         ["params.m", "finite"]),
    "mode": ({}, ["thesis-nominal", "--mode", "sideways"], ["--mode", "sideways", "ideal",
                                                            "physical"]),
    "lam-z-zero": ({}, ["thesis-nominal", "--set", "controller.lam.z=0"],
                   ["controller.lam.z", "greater than 0"]),
    "adaptive-law": ({}, ["thesis-nominal", "--set", "controller.adaptive_law=bogus"],
                     ["controller.adaptive_law", "bogus", "integral", "proportional"]),
    "duration": ({}, ["thesis-nominal", "--set", "duration=-1"], ["duration", "greater than 0"]),
    "set-without-value": ({}, ["thesis-nominal", "--set", "params.m"],
                          ["--set", "params.m", "key=value"]),
    "set-unknown-key": ({}, ["thesis-nominal", "--set", "params.foo=1"],
                        ["params.foo", "unknown key"]),
    "physical-control-rate": ({}, ["thesis-nominal", "--mode", "physical", "--set", "dt=0.003",
                                   "--set", "duration=0.3"],   # whole steps of dt
                              ["control_rate", "dt"]),
    # a key that looks like console markup is printed as it is, not rendered
    "markup-in-key": ({"s.toml": '"[/x]" = 1\n'}, ["s.toml"], ["[/x]", "unknown key"]),
    "markup-in-path": ({"a[b]c.toml": "colour = 1\n"}, ["a[b]c.toml"], ["a[b]c.toml", "colour"]),
    # case names become folder names: nothing may be written outside the run
    "case-name-escapes": ({"s.toml": 'duration = 0.1\n[[cases]]\nname = "../escape"\n'
                                     '[[cases]]\nname = "ok"\n'}, ["s.toml"],
                          ["cases.0.name", "../escape"]),
    "case-name-duplicate": ({"s.toml": 'duration = 0.1\n[[cases]]\nname = "a"\n'
                                       '[[cases]]\nname = "a"\n'}, ["s.toml"],
                            ["cases.1.name", "duplicate"]),
}


def assert_one_line_error(p: subprocess.CompletedProcess, words) -> str:
    assert p.returncode == 2, f"exit {p.returncode}\nstdout:\n{p.stdout}\nstderr:\n{p.stderr}"
    assert "Traceback" not in p.stderr + p.stdout
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    line = lines[0]
    assert line.startswith("error: "), line
    for w in words:
        assert w in line, f"{w!r} not in {line!r}"
    return line


def invoke(cwd: Path, monkeypatch, *args: str) -> subprocess.CompletedProcess:
    """The command in-process through typer's CliRunner (no subprocess: for
    errors that end before any simulation), as a CompletedProcess."""
    from typer.testing import CliRunner

    from quadsmc.cli import app
    monkeypatch.chdir(cwd)
    monkeypatch.setenv("COLUMNS", "80")
    r = CliRunner().invoke(app, list(args))
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        raise r.exception
    return subprocess.CompletedProcess(args, r.exit_code, r.stdout, r.stderr)


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, monkeypatch, case):
    files, args, words = BAD[case]
    for name, content in files.items():
        f = tmp_path / name
        f.write_bytes(content) if isinstance(content, bytes) else f.write_text(content)
    before = sorted(x.name for x in tmp_path.iterdir())
    p = invoke(tmp_path, monkeypatch, "run", *SHORT, *args, "--out", "out/D")  # args' --set wins
    assert_one_line_error(p, words)
    assert sorted(x.name for x in tmp_path.iterdir()) == before   # no out/, no escape/
    assert not (tmp_path / "out").exists()


def test_bad_input_leaves_no_temporary_folder_beside_out(tmp_path, monkeypatch):
    (tmp_path / "out").mkdir()
    for args in (["thesis-nominal", "--set", "params.m=-1"], ["thesis-nominal", "--mode", "x"],
                 ["nope.toml"]):
        assert_one_line_error(invoke(tmp_path, monkeypatch, "run", *args, "--out", "out/D"), [])
    assert list((tmp_path / "out").iterdir()) == []


# --- output folders that must not be replaced ------------------------------------------

def test_out_that_is_a_file_is_refused(tmp_path):
    (tmp_path / "precious").write_text("mine\n")
    p = quadsmc(tmp_path, "run", "thesis-nominal", *SHORT, "--out", "precious")
    assert_one_line_error(p, ["precious", "not a folder"])
    assert (tmp_path / "precious").read_text() == "mine\n"
    assert leftovers(tmp_path) == []


def test_out_inside_a_file_is_one_line(tmp_path):
    (tmp_path / "afile").write_text("mine\n")
    p = quadsmc(tmp_path, "run", "thesis-nominal", *SHORT, "--out", "afile/D")
    assert_one_line_error(p, ["afile/D"])
    assert (tmp_path / "afile").read_text() == "mine\n"
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("out", [".", "..", "sub/.."])
def test_out_that_is_the_current_folder_is_refused(tmp_path, out):
    work = tmp_path / "work"
    (work / "sub").mkdir(parents=True)
    (work / "mine.txt").write_text("mine\n")
    p = quadsmc(work, "run", "thesis-nominal", *SHORT, "--out", out)
    assert_one_line_error(p, ["current folder"])
    assert (work / "mine.txt").read_text() == "mine\n"
    assert leftovers(work) == [] and leftovers(tmp_path) == []


def test_out_folder_of_other_files_is_refused(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "thesis.pdf").write_text("not a run\n")
    p = quadsmc(tmp_path, "run", "thesis-nominal", *SHORT, "--out", "docs")
    assert_one_line_error(p, ["docs", "not written by quadsmc"])
    assert (tmp_path / "docs" / "thesis.pdf").read_text() == "not a run\n"
    assert leftovers(tmp_path) == []


def test_empty_out_folder_is_used(tmp_path):
    (tmp_path / "D").mkdir()
    ok(quadsmc(tmp_path, "run", "thesis-nominal", *SHORT, "--out", "D"))
    read_run(tmp_path / "D")
    assert leftovers(tmp_path) == []


# --- 5. an earlier run survives a failed one ----------------------------------------------

def test_failed_run_keeps_the_previous_results(tmp_path):
    (tmp_path / "bad.toml").write_text("[params\nm = 1\n")
    ok(quadsmc(tmp_path, "run", "thesis-nominal", *SHORT, "--out", "D"))
    d = tmp_path / "D"
    before = snapshot(d)
    assert {"trajectory.csv", "metrics.json", ".quadsmc-manifest.json"} <= set(before)
    for args in (["thesis-nominal", "--set", "params.m=-1"],
                 ["thesis-nominal", "--mode", "sideways"],
                 ["thesis-nominal", "--set", "controller.lam.z=0"],
                 ["thesis-wind", "--set", "params.m=-1"],
                 ["bad.toml"], ["missing.toml"]):
        assert_one_line_error(quadsmc(tmp_path, "run", *args, *SHORT, "--out", "D"), [])
        assert snapshot(d) == before, args
    assert leftovers(tmp_path) == []


def test_good_rerun_replaces_the_folder_whole(tmp_path):
    d = tmp_path / "D"
    ok(quadsmc(tmp_path, "run", "thesis-wind", *SHORT, "--out", "D"))
    assert listing(d) == sorted(CASES["thesis-wind"])
    # a one-case run over a several-case one: no stale sub-folders stay behind
    ok(quadsmc(tmp_path, "run", "thesis-nominal", "--set", "duration=0.1", "--out", "D"))
    assert listing(d) == ["columns.json", "metrics.json",
                                                   "scenario.toml", "trajectory.csv"]
    df, m = read_run(d)
    assert m["t_end"] == pytest.approx(0.1) and df["t"].iloc[-1] == pytest.approx(0.1)
    # and back: no stale top-level files
    ok(quadsmc(tmp_path, "run", "thesis-mass", *SHORT, "--out", "D"))
    assert listing(d) == sorted(CASES["thesis-mass"])
    assert leftovers(tmp_path) == []


# --- 6. runs that end early are results, not errors -------------------------------------------

def _assert_valid_prefix(df: pd.DataFrame, m: dict, duration: float):
    assert len(df) >= 1
    assert df.map(math.isfinite).all().all(), "non-finite values in the trajectory"
    assert m["t_end"] == pytest.approx(df["t"].iloc[-1])
    assert m["t_end"] < duration
    assert len(df) == round(m["t_end"] / 1e-3) + 1       # every step up to the stop
    assert m["duration"] == pytest.approx(duration)


def test_integral_law_leaves_the_envelope(tmp_path):
    """(4.13)'s integral law on the nominal flight tips over within 0.3 s in
    ideal mode (the packaged scenario uses the proportional law)."""
    p = ok(quadsmc(tmp_path, "run", "thesis-nominal", "--set", 'controller.adaptive_law="integral"',
                   "--set", "duration=2", "--out", "D"))
    df, m = read_run(tmp_path / "D")
    assert m["status"] == "left-envelope" and m["adaptive_law"] == "integral"
    _assert_valid_prefix(df, m, 2.0)
    assert m["t_end"] < 1.0
    # the logged rows are inside the envelope (|phi|, |theta| <= 1.5 rad) ...
    assert (df[["phi", "theta"]].abs() <= 1.5).all().all()
    # ... and it stopped at its edge
    assert df[["phi", "theta"]].abs().iloc[-1].max() > 1.4
    assert "left-env" in p.stdout and "left-en…" not in p.stdout   # shown, not cut


def test_tiny_inertia_leaves_the_envelope_at_once(tmp_path):
    ok(quadsmc(tmp_path, "run", "thesis-nominal", "--set", "params.Ixx=1e-9", *SHORT,
               "--out", "D"))
    df, m = read_run(tmp_path / "D")
    assert m["status"] == "left-envelope"
    _assert_valid_prefix(df, m, 0.2)
    assert m["t_end"] < 0.05


def test_divergence_is_a_result(tmp_path):
    """With the envelope out of the way the same plant overflows to inf."""
    huge = [f"envelope.{k}=1e308" for k in ("max_tilt", "max_pos", "max_vel")]
    p = ok(quadsmc(tmp_path, "run", "thesis-nominal", "--set", "params.Ixx=1e-9",
                   *[a for h in huge for a in ("--set", h)], *SHORT, "--out", "D"))
    df, m = read_run(tmp_path / "D")
    assert m["status"] == "diverged"
    _assert_valid_prefix(df, m, 0.2)
    assert "diverged" in p.stdout
    json.loads((tmp_path / "D" / "metrics.json").read_text(),
               parse_constant=lambda tok: pytest.fail(f"{tok} in metrics.json"))


def test_one_case_diverging_leaves_the_others(tmp_path):
    """Cases of one batch end independently."""
    (tmp_path / "s.toml").write_text(
        'name = "mixed"\nduration = 0.2\n'
        '[[cases]]\nname = "fine"\n'
        '[[cases]]\nname = "tippy"\nplant = { Ixx = 1e-9 }\n')
    ok(quadsmc(tmp_path, "run", "s.toml", "--out", "D"))
    df_ok, m_ok = read_run(tmp_path / "D" / "fine")
    df_bad, m_bad = read_run(tmp_path / "D" / "tippy")
    assert m_ok["status"] == "finished" and m_ok["t_end"] == pytest.approx(0.2)
    assert m_bad["status"] == "left-envelope"
    _assert_valid_prefix(df_bad, m_bad, 0.2)


def test_controllers_lists_every_registered_controller(tmp_path, monkeypatch):
    """quadsmc controllers: every registry entry with its parameters, units and
    presets resolved; off a terminal, whole Markdown tables; an unknown name
    is one line naming the allowed."""
    from quadsmc.control import CONTROLLERS
    p = invoke(tmp_path, monkeypatch, "controllers")
    assert p.returncode == 0, p.stderr
    for name, spec in CONTROLLERS.items():
        assert f"**{name}: {spec.description}**" in p.stdout
    assert "| parameter | default | meaning [unit] |" in p.stdout
    # presets resolved: asmc's lam from Table 5.2, asmc-physical's lift-off option on
    assert "| lam | phi 37, theta 37, psi 10, z 30, x 6, y 6 | sliding-surface slope (4.3) [1/s] |" \
        in p.stdout
    assert "| liftoff.height | 0.03 | lift height above the start [m] |" in p.stdout
    one = invoke(tmp_path, monkeypatch, "controllers", "openloop")
    assert "rotor_speeds" in one.stdout and "asmc" not in one.stdout
    assert_one_line_error(invoke(tmp_path, monkeypatch, "controllers", "nope"),
                          ["controller.name", "nope", "asmc-physical"])
