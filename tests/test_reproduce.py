"""`quadsmc reproduce --quick`: every figure file, a well-formed claims table."""

import json
import subprocess
import sys
from pathlib import Path

from quadsmc.report.figures import FIGURE_IDS

CLAIM_IDS = [f"C{i}" for i in range(1, 13)]
VERDICTS = {"holds", "does not hold", "not measurable"}


def test_reproduce_quick_writes_figures_and_claims(tmp_path):
    exe = Path(sys.executable).with_name("quadsmc")
    p = subprocess.run([str(exe), "reproduce", "--quick", "--out", "R"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    out = tmp_path / "R"
    for name in FIGURE_IDS.values():          # one PNG per thesis figure
        f = out / name
        assert f.is_file() and f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    assert len(FIGURE_IDS) == 36
    data = json.loads((out / "claims.json").read_text())
    assert data["quick"] is True
    assert data["tuning"] is None            # the GA finding on C2 runs in full runs only
    assert data["modes"] == ["ideal", "physical", "physical-asmc", "physical-claims",
                             "ideal-literal"]
    assert [c["id"] for c in data["claims"]] == CLAIM_IDS
    for c in data["claims"]:
        assert c["claim"] and c["figure"] in FIGURE_IDS
        for mode in data["modes"]:
            e = c["modes"][mode]
            assert e["verdict"] in VERDICTS, (c["id"], mode, e)
            assert isinstance(e["value"], str) and e["value"]
    # open-loop decoupling is measurable even on a short run, and holds in ideal mode
    c12 = data["claims"][-1]["modes"]["ideal"]
    assert c12["verdict"] == "holds" and c12["numbers"]["throttle_max_angle_rad"] <= 1e-9
    md = (out / "claims.md").read_text()
    assert all(f"| {cid} |" in md for cid in CLAIM_IDS)
    # its report too: one page with the claims table, listed in the manifest
    page = (out / "report.html").read_text()
    assert "C12" in page and "plotly" in page.lower()
    assert "report.html" in (out / ".quadsmc-manifest.json").read_text()
    header = (out / "metrics.csv").read_text().splitlines()[0].split(",")
    assert {"scenario", "mode", "controller", "channel", "settling_time", "overshoot",
            "rmse", "chattering"} <= set(header)
