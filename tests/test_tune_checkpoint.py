"""Tune checkpoints are data: a planted pickle never runs, a tampered or
foreign checkpoint is a one-line error (exit 2), a resumed tune replays the
stored generations bit for bit.  Elitism: the start gains are a first-
generation candidate and the written gains are never worse than the start.
An empty cost window is an error."""

from __future__ import annotations

import io
import json
import os
import pickle
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest

from quadsmc.errors import QuadsmcError
from quadsmc.studies.tune import KILL_AFTER_ENV, plan_tune

SMALL = ["physical-nominal", "--params", "lam.z,kp.xy", "--bounds", "0.3x:3x", "--pop", "4",
         "--gens", "2", "--set", "duration=0.5", "--set", "metrics.t_from=0.1"]


def quadsmc(cwd: Path, *args: str, **env) -> subprocess.CompletedProcess:
    e = {**os.environ, "COLUMNS": "100", **env}
    return subprocess.run([sys.executable, "-m", "quadsmc.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600, env=e)


def ok(p):
    assert p.returncode == 0, f"exit {p.returncode}\n{p.stdout}\n{p.stderr}"
    return p


def error_line(p, *words) -> str:
    assert p.returncode == 2, f"exit {p.returncode}\n{p.stdout}\n{p.stderr}"
    assert "Traceback" not in p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), p.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


class Payload:
    """Unpickling this writes a file (what an attacker's checkpoint would do)."""

    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (Path(self.marker), "pwned"))


def test_the_tune_module_holds_no_pickle():
    import quadsmc.studies.tune as tune
    src = Path(tune.__file__).read_text()
    assert "import pickle" not in src and "pickle.load" not in src
    assert not hasattr(tune, "_Pickler")


@pytest.fixture(scope="module")
def tuned(tmp_path_factory) -> Path:
    """A finished small tune's folder (quadsmc's manifest, a true checkpoint)."""
    d = tmp_path_factory.mktemp("tuned")
    ok(quadsmc(d, "tune", *SMALL, "--out", "T"))
    return d / "T"


def tune_folder(tuned: Path, tmp_path: Path) -> Path:
    out = tmp_path / "T"
    shutil.copytree(tuned, out)
    assert (out / "checkpoint.npz").is_file()
    return out


def test_a_planted_pickle_checkpoint_runs_nothing(tuned, tmp_path):
    marker = tmp_path / "pwned.txt"
    out = tune_folder(tuned, tmp_path)
    (out / "checkpoint.pkl").write_bytes(pickle.dumps({"format": 1, "x": Payload(str(marker))}))
    error_line(quadsmc(tmp_path, "tune", *SMALL, "--out", "T"), "checkpoint.pkl",
               "never loads pickles")
    assert not marker.exists()


def test_a_pickle_inside_an_npz_runs_nothing(tuned, tmp_path):
    marker = tmp_path / "pwned.txt"
    out = tune_folder(tuned, tmp_path)
    obj = np.empty(1, dtype=object)
    obj[0] = Payload(str(marker))
    buf = io.BytesIO()
    np.savez(buf, meta=np.array("{}"), X=obj, F=np.zeros((0, 1)), cost=np.zeros(0),
             sizes=np.zeros(0, dtype=np.int64))
    (out / "checkpoint.npz").write_bytes(buf.getvalue())
    error_line(quadsmc(tmp_path, "tune", *SMALL, "--out", "T"), "checkpoint.npz",
               "nothing in it was run")
    assert not marker.exists()


def test_a_foreign_file_is_an_error(tuned, tmp_path):
    out = tune_folder(tuned, tmp_path)
    (out / "checkpoint.npz").write_text("not a zip")
    error_line(quadsmc(tmp_path, "tune", *SMALL, "--out", "T"), "not a quadsmc tune checkpoint")


@pytest.mark.slow
def test_a_tampered_checkpoint_is_an_error_and_a_true_one_resumes(tmp_path):
    ok(quadsmc(tmp_path, "tune", *SMALL, "--out", "U"))
    p = quadsmc(tmp_path, "tune", *SMALL, "--out", "K", **{KILL_AFTER_ENV: "1"})
    assert p.returncode == -9
    ck = tmp_path / "K" / "checkpoint.npz"
    good = ck.read_bytes()
    with np.load(ck, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    assert arrays["X"].shape == (4, 2) and arrays["sizes"].tolist() == [4]
    # one candidate altered by one ulp: the replay finds it
    bad = dict(arrays)
    bad["X"] = arrays["X"].copy()
    bad["X"][1, 0] = np.nextafter(bad["X"][1, 0], np.inf)
    buf = io.BytesIO()
    np.savez(buf, **bad)
    ck.write_bytes(buf.getvalue())
    error_line(quadsmc(tmp_path, "tune", *SMALL, "--out", "K"), "does not replay")
    # a bad history: malformed
    meta = json.loads(str(arrays["meta"]))
    meta["history"] = [{"gen": "1"}]
    bad = {**arrays, "meta": np.array(json.dumps(meta))}
    buf = io.BytesIO()
    np.savez(buf, **bad)
    ck.write_bytes(buf.getvalue())
    error_line(quadsmc(tmp_path, "tune", *SMALL, "--out", "K"), "malformed")
    # the true checkpoint resumes to the uninterrupted result
    ck.write_bytes(good)
    p = ok(quadsmc(tmp_path, "tune", *SMALL, "--out", "K"))
    assert "resumed after generation 1" in p.stdout
    for name in ("best-gains.toml", "history.csv"):
        assert (tmp_path / "K" / name).read_bytes() == (tmp_path / "U" / name).read_bytes()
    assert zipfile.is_zipfile(ck)


def test_the_start_gains_are_a_first_generation_candidate(tmp_path):
    from quadsmc.studies import tune
    plan = plan_tune(["physical-nominal"], "lam.z,kp.xy", "0.3x:3x", pop=4, gens=1,
                     sets=["duration=0.3", "metrics.t_from=0.1"])
    alg = tune.make_algorithm(plan)
    X = alg.ask().get("X")
    assert any(np.array_equal(x, plan.start_x) for x in X)


def test_written_gains_are_never_worse_than_the_start(tmp_path):
    """Bounds far from the start (attitude kp 50 to 100 times the start's):
    every candidate costs more than ten times the start; the start gains are
    written and the closing line says so."""
    p = ok(quadsmc(tmp_path, "tune", "physical-nominal", "--params", "kp.att", "--bounds",
                   "50x:100x", "--pop", "4", "--gens", "1", "--set", "duration=1.0",
                   "--set", "metrics.t_from=0.1", "--out", "T"))
    s = json.loads((tmp_path / "T" / "tune.json").read_text())
    assert s["best_cost"] <= s["start_cost"]
    assert s["improved"] is False and "no improvement" in p.stdout and "% less" not in p.stdout
    table = tomllib.loads((tmp_path / "T" / "best-gains.toml").read_text())["controller"]
    assert "kp" not in table                       # the scenario's own gains
    assert s["params"][0]["best"] == s["params"][0]["start"]


def test_an_empty_cost_window_is_an_error():
    with pytest.raises(QuadsmcError, match="cost window .* holds fewer than two samples"):
        plan_tune(["physical-nominal"], "lam.z", "0.3x:3x", sets=["duration=0.5"])
    with pytest.raises(QuadsmcError, match="cost window"):
        plan_tune(["physical-nominal"], "lam.z", "0.3x:3x",
                  sets=["duration=1.0", "metrics.t_from=1.0"])
