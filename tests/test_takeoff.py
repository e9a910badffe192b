"""The take-off supervisor of asmc-claims (control/smc/takeoff.py): its layouts
extend the sliding-mode family's, off it flies as the wrapped law, its state
goes in and out across the hand-over, the compiled kernel equals the plain
Python through every phase, the climb meets C3's 0.5 s, and the mass check
hands vehicles of another mass to the wrapped law before they leave the
ground."""
from __future__ import annotations

import numpy as np
import pytest
from helpers import compiled_vs_plain

from quadsmc.control import CONTROLLERS
from quadsmc.control.smc.config import (
    ClaimsASMC,
    DobASMC,
    Takeoff,
    pack_claims,
    pack_sliding_mode,
)
from quadsmc.control.smc.layout import INFO_DHAT, PARAMS, STATE
from quadsmc.control.smc.takeoff import (
    PH_BOOST,
    PH_COAST,
    PH_FLARE,
    PH_HANDED,
    PH_PROBE,
    PH_WRAPPED,
    TAKEOFF_INFO,
    TAKEOFF_PARAMS,
    TAKEOFF_STATE,
)
from quadsmc.params import airframe
from quadsmc.scenarios import load, simulate
from quadsmc.scenarios.build import build_batch
from quadsmc.sim.runner import run_batch_full

AF = airframe("thesis-table-5.1")
ON = Takeoff()    # the option's defaults (asmc-claims flies them)


def _on(sets=()):
    assert ClaimsASMC().takeoff == ON
    return list(sets)


def test_layouts_extend_the_family_at_its_offsets():
    for big, small in ((TAKEOFF_PARAMS, PARAMS), (TAKEOFF_STATE, STATE),
                       (TAKEOFF_INFO, INFO_DHAT)):
        for name, off in small.offsets.items():
            assert big.offset(name) == off and big.widths[name] == small.widths[name]
        assert big.size > small.size
    spec = CONTROLLERS["asmc-claims"]
    assert spec.params is TAKEOFF_PARAMS and spec.state is TAKEOFF_STATE
    # the tunable gain blocks are the family's own
    assert all(spec.params.suffixes[b] is not None for b in spec.tunable)


def test_packs_the_family_vector_then_the_takeoff_zeros_when_off():
    p = ClaimsASMC(takeoff=ON)
    c = pack_claims(p, AF)
    np.testing.assert_array_equal(c[:PARAMS.size], pack_sliding_mode(p, AF))
    off = pack_claims(ClaimsASMC(takeoff=False), AF)
    np.testing.assert_array_equal(off[:PARAMS.size], c[:PARAMS.size])
    assert not off[PARAMS.size:].any() and c[PARAMS.size] == 1.0
    with pytest.raises(ValueError):
        DobASMC(takeoff=ON.model_dump())     # an option of asmc-claims only


def _ground(name, duration, **ctrl):
    return load("claims-nominal", sets=[f"duration={duration}", f'controller.name="{name}"']
                + [f"controller.{k}={v}" for k, v in ctrl.items()])


def test_off_it_flies_as_the_wrapped_law():
    """takeoff = false: asmc-claims is dob-asmc with the claims gains, options
    and observer, sample for sample."""
    a = simulate(load("claims-nominal", sets=["duration=1.0", "controller.takeoff=false"]))[0]
    b = simulate(load("claims-nominal", sets=[
        "duration=1.0", 'controller.name="dob-asmc"', 'controller.gains="claims"',
        'controller.options="claims"', "estimator.name=\"dob\"",
        "estimator.wn={phi=47.0782, theta=47.0782, psi=34.7895, z=47.0782}",
        "estimator.reaction=true"]))[0]
    cols = [c for c in b.data.columns if c in a.data.columns]
    assert len(cols) == len(b.data.columns)
    np.testing.assert_array_equal(a.data[cols].to_numpy(), b.data[cols].to_numpy())
    assert (a.data["phase"] == 0.0).all()


def test_compiled_equals_plain_python_through_every_phase():
    sc = load("claims-nominal", sets=["duration=0.7", "log_dt=0.002"] + _on())
    b = build_batch(sc)
    _, _, log = compiled_vs_plain(b)
    phases = set(np.unique(log[:, b.columns.index("phase")]))
    assert {PH_PROBE, PH_BOOST, PH_COAST, PH_FLARE, PH_HANDED} <= phases


def test_two_halves_across_the_hand_over_equal_one_flight():
    full = build_batch(load("claims-nominal", sets=["duration=0.7"] + _on()))
    half = build_batch(load("claims-nominal", sets=["duration=0.35"] + _on()))
    one, first = run_batch_full(full), run_batch_full(half)
    second = run_batch_full(half.resume(first, full.n_steps - half.n_steps))
    k = half.n_steps
    np.testing.assert_array_equal(second.log[0, :second.n_valid[0]],
                                  one.log[0, k:one.n_valid[0]])
    np.testing.assert_array_equal(second.cs, one.cs)


def test_the_climb_enters_the_band_before_half_a_second_without_overshoot():
    d = simulate(load("claims-nominal", sets=["duration=1.0"] + _on()))[0].data
    t, z = d["t"].to_numpy(), d["z"].to_numpy()
    inside = np.abs(z - 1.0) <= 0.02
    first_in = t[np.argmax(inside)]
    assert first_in < 0.5 and inside[t >= first_in].all()
    assert z.max() <= 1.001
    ph = d["phase"].to_numpy()
    order = [p for i, p in enumerate(ph) if i == 0 or p != ph[i - 1]]
    assert order == [PH_PROBE, PH_BOOST, PH_COAST, PH_FLARE, PH_HANDED]
    # the hand-over is bumpless in thrust: U1 within 10 % of m g either side
    i = int(np.argmax(ph == PH_HANDED))
    assert abs(d["U1"].iloc[i] - d["U1"].iloc[i - 1]) < 0.1 * AF.m * AF.g


def test_the_mass_check_leaves_other_masses_the_wrapped_laws_own_flight():
    """A vehicle whose first 8 ms on the ground do not match the believed
    mass keeps the wrapped law: its flight is, sample for sample, the flight
    of the law alone (takeoff = false)."""
    rs = simulate(load("claims-mass", sets=["duration=1.0"] + _on()))
    off = simulate(load("claims-mass", sets=["duration=1.0", "controller.takeoff=false"]))
    cols = [c for c in off[0].data.columns if c != "phase"]
    for r, o in zip(rs, off):
        ph = r.data["phase"].to_numpy()
        if r.case == "m0.5":
            assert PH_WRAPPED not in ph and PH_HANDED in ph
            continue
        t = r.data["t"].to_numpy()
        assert PH_WRAPPED in ph and t[np.argmax(ph == PH_WRAPPED)] <= 0.008, r.case
        np.testing.assert_array_equal(r.data[cols].to_numpy(), o.data[cols].to_numpy())
