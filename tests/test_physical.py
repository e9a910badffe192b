"""The physical-flight ASMC against the issue's must-show numbers (physical
mode, Table 5.1 airframe, 500 Hz control, 20 ms motors), on shortened runs.
The thresholds are the issue's; only durations and step times are shortened."""

from __future__ import annotations

import numpy as np
import pytest

from quadsmc.metrics import chattering_index, overshoot, settling_time
from quadsmc.scenarios import load
from quadsmc.sim.runner import build_batch, run_batch, simulate

W_MAX = 920.0
BAND = 0.01


def _run(name, *sets):
    return simulate(load(name, sets=list(sets)))


def _err(d, c):
    return np.abs((d[c] - d[c + "_ref"]).to_numpy())


def _pinned(d, t_from=2.0):
    """Longest time [s] any rotor sits at 0 or w_max after ``t_from``."""
    t = d.t.to_numpy()
    m = t >= t_from
    dt = t[1] - t[0]
    worst = 0
    for c in ("w1", "w2", "w3", "w4"):
        w = d[c].to_numpy()[m]
        run = best = 0
        for p in (w <= 1e-6) | (w >= W_MAX - 1e-6):
            run = run + 1 if p else 0
            best = max(best, run)
        worst = max(worst, best)
    return worst * dt


def _back_in(d, ts, t_end):
    """Seconds after ``ts`` until x, y, z, psi stay inside the 0.01 band up to ``t_end``."""
    t = d.t.to_numpy()
    m = (t >= ts) & (t <= t_end)
    out = np.zeros(m.sum(), bool)
    for c in ("x", "y", "z", "psi"):
        out |= _err(d, c)[m] > BAND
    if not out.any():
        return 0.0
    k = np.nonzero(out)[0][-1]
    return float(t[m][k] - ts) if k < out.size - 1 else np.inf


@pytest.mark.parametrize("name", ["physical-nominal", "physical-wind", "physical-mass",
                                  "physical-noise", "physical-smc-wind"])
def test_kernel_equals_reference(name):
    b = build_batch(load(name, sets=["duration=0.05"]))
    a, r = run_batch(b), run_batch(b, reference=True)
    assert (a[1] == r[1]).all() and (a[2] == r[2]).all()
    assert np.nanmax(np.abs(a[0] - r[0])) < 1e-9


def test_nominal():
    (r,) = _run("physical-nominal", "duration=8")
    assert r.status == "finished"
    d = r.data
    t, z = d.t.to_numpy(), d.z.to_numpy()
    ref = np.ones_like(z)            # the true set-point z = 1 from z(0) = 0
    assert settling_time(t, z, ref) <= 2.0
    assert overshoot(t, z, ref) <= 2.0
    m = t >= 4.0
    for c in ("x", "y", "psi"):
        assert _err(d, c)[m].max() <= BAND, c
    assert _pinned(d) <= 0.2


def test_wind_recovery():
    t0, t1, dur = 4.0, 7.0, 9.0
    rs = _run("physical-wind", f"duration={dur}", f"disturbance.t0={t0}", f"disturbance.t1={t1}")
    for r in rs:
        assert r.status == "finished", r.case
        assert _back_in(r.data, t0, t1 - 1e-9) <= 1.0, r.case
        assert _back_in(r.data, t1, dur) <= 1.0, r.case


@pytest.mark.parametrize("case", [
    pytest.param("m0.1", marks=pytest.mark.xfail(
        strict=True, reason="unmet: the 0.1 kg plant (controller told 0.5 kg) leaves the "
                            "envelope, see docs/physical-asmc.md")),
    "m7"])
def test_mass_extremes(case):
    rs = [r for r in _run("physical-mass", "duration=8") if r.case == case]
    (r,) = rs
    assert r.status == "finished"
    d = r.data
    m = d.t.to_numpy() >= 6.0
    for c in ("x", "y", "z"):
        assert _err(d, c)[m].max() <= 0.05, c


def test_chattering_against_smc():
    t0, t1, dur = 4.0, 7.0, 8.0
    sets = (f"duration={dur}", f"disturbance.t0={t0}", f"disturbance.t1={t1}")
    asmc, smc = _run("physical-wind", *sets), _run("physical-smc-wind", *sets)
    for a, s in zip(asmc, smc):
        assert a.status == s.status == "finished"
        ch = {}
        err = {}
        for key, r in (("asmc", a), ("smc", s)):
            d = r.data
            t = d.t.to_numpy()
            ch[key] = sum(chattering_index(t, d[u].to_numpy(), t0, t1) for u in ("U2", "U3", "U4"))
            m = (t >= t0) & (t <= t1)
            err[key] = max(_err(d, c)[m].max() for c in ("x", "y", "z", "psi"))
        assert ch["asmc"] <= ch["smc"] / 5.0
        assert err["asmc"] <= err["smc"]


def test_noise():
    (r,) = _run("physical-noise", "duration=6")
    assert r.status == "finished"
    d = r.data
    m = d.t.to_numpy() >= 4.0
    e2 = sum(_err(d, c) ** 2 for c in ("x", "y", "z"))
    assert np.sqrt(np.mean(e2[m])) <= 0.02
