"""The physical-flight ASMC against the issue's must-show numbers (physical
mode, Table 5.1 airframe, 500 Hz control, 20 ms motors), on shortened runs.
The thresholds are the issue's; only durations and step times are shortened."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import quadsmc.scenarios

from quadsmc.metrics import chattering_index, overshoot, settling_time
from quadsmc.scenarios import load
from quadsmc.scenarios import build_batch, simulate
from quadsmc.sim.runner import run_batch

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


def test_every_mass_converges():
    """All eight plant masses, 0.1-7 kg, the controller told 0.5 kg."""
    rs = _run("physical-mass", "duration=8")
    assert len(rs) == 8
    _assert_converged(rs)


def _assert_converged(rs):
    """Every flight finished and within 0.05 m in x, y, z after 6 s."""
    for r in rs:
        assert r.status == "finished", r.case
        m = r.data.t.to_numpy() >= 6.0
        for c in ("x", "y", "z"):
            assert _err(r.data, c)[m].max() <= 0.05, (r.case, c)


def test_lift_off_identifies_the_mass():
    """The momentum over the climb to the lift height puts the mass estimate
    within 10 % of the plant's, for every mass, a few control periods after
    lift-off (from 0.5 kg; without the identification it stays near 0.5)."""
    for on in (True, False):
        flag = f"controller.liftoff.identify_mass={str(on).lower()}"
        for r in _run("physical-mass", "duration=0.6", flag):
            d = r.data
            z, m_hat = d.z.to_numpy(), d.m_hat.to_numpy()
            j = int(np.argmax(z - z[0] > 0.03)) + 3         # the lift height is 3 cm
            m_true = float(r.case[1:])
            if on:
                assert abs(m_hat[j] - m_true) <= 0.1 * m_true, r.case
            elif r.case == "m0.1":
                assert m_hat[j] > 0.4


def test_light_masses_between_the_cases(tmp_path):
    """Masses between the scenario's 0.1 and 0.3 kg converge too (the
    mass-scaled loops are not tuned to the listed cases only)."""
    src = (Path(quadsmc.scenarios.__file__).parent / "data" / "physical-mass.toml").read_text()
    head = src[:src.index("[[cases]]")]
    masses = (0.09, 0.12, 0.15, 0.2, 0.25)
    cases = "".join(f'[[cases]]\nname = "m{m}"\nplant = {{ m = {m} }}\n\n' for m in masses)
    f = tmp_path / "light.toml"
    f.write_text(head + cases)
    rs = simulate(load(str(f), sets=["duration=8"]))
    assert [r.case for r in rs] == [f"m{m}" for m in masses]
    _assert_converged(rs)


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
