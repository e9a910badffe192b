"""The claims configuration ``asmc-claims`` (docs/claims-config.md) against the
thesis's claims in physical mode, full 20 s flights, judged by the same code
as ``quadsmc reproduce`` (studies/claims.py, through reproduce.claim_view).

Each test asserts a claim's figure at its band (the claim's own threshold);
the margin the measured figure leaves is stated beside each one in
docs/claims-config.md.  C3 holds through the take-off supervisor
(control/smc/takeoff.py); its test also checks the figure against the
physical lower bound of a climb on this airframe (quadsmc.model.limits).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from quadsmc.control.smc.config import OPTION_PRESETS, Prefilter, pack_sliding_mode
from quadsmc.control.smc.layout import C_PREFILTER, C_PREFILTER_PSI, C_PREFILTER_Z
from quadsmc.params import airframe
from quadsmc.scenarios import load, simulate
from quadsmc.studies import claims as cl
from quadsmc.studies.reproduce import CLAIMS_CFG, CLAIMS_SCENARIOS, claim_view

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def rows():
    results = {}
    for thesis, scen in CLAIMS_SCENARIOS.items():
        if thesis == "thesis-smc-nominal":
            continue
        results.setdefault(scen, {})["physical"] = simulate(load(scen))
    for inp in ("roll", "pitch", "yaw", "throttle"):
        s = f"thesis-openloop-{inp}"
        results[s] = {"physical": simulate(load(s, mode="physical"))}
    view = claim_view(results)
    out = {r["id"]: r["modes"][CLAIMS_CFG]
           for r in cl.evaluate_claims(view, modes=(CLAIMS_CFG,))}
    return out, results


def _n(rows, cid):
    return rows[0][cid]["numbers"]


def test_every_flight_finishes(rows):
    for scen, by_mode in rows[1].items():
        for r in by_mode["physical"]:
            assert r.status == "finished", (scen, r.case, r.status, r.t_end)


def test_c1_settling_under_2s_no_overshoot(rows):
    n = _n(rows, "C1")
    assert max(n["settling_time_s"].values()) < 2.0
    assert n["z_overshoot_pct"] <= 0.1


def test_c2_tracking_within_1cm_after_2s(rows):
    n = _n(rows, "C2")
    assert max(n["max_abs_ex_m"], n["max_abs_ey_m"]) <= 0.01


def test_c4_attitude_within_001_rad_after_1s(rows):
    assert max(_n(rows, "C4")["max_abs_error_rad"].values()) <= 0.01


def test_c5_thrust_peak_then_hover(rows):
    n = _n(rows, "C5")
    assert n["U1_peak_t_s"] <= 0.5
    assert abs(n["U1_mean_after_10s_N"] - n["hover_N"]) <= 0.05 * n["hover_N"]


def test_c6_wind_recovery_within_half_a_second(rows):
    assert max(_n(rows, "C6")["recovery_s"].values()) <= 0.5


def test_c7_yaw_settles_within_half_a_second_and_stays_quiet(rows):
    n = _n(rows, "C7")
    assert n["psi_settling_s"] <= 0.5
    assert max(n["max_abs_epsi_away_from_steps_rad"].values()) <= 0.01


def test_c8_every_mass_within_5cm_after_3s(rows):
    n = _n(rows, "C8")
    assert not n["failed"] and len(n["max_abs_pos_error_after_3s_m"]) == 8
    assert max(n["max_abs_pos_error_after_3s_m"].values()) <= 0.05


@pytest.mark.parametrize("cid", ["C9", "C10", "C11", "C12"])
def test_c9_to_c12_hold(rows, cid):
    assert rows[0][cid]["verdict"] == cl.HOLDS, rows[0][cid]["value"]


def test_c3_altitude_settles_within_half_a_second(rows):
    assert _n(rows, "C3")["z_settling_s"] <= 0.5


def test_c3_no_faster_than_the_climb_bound(rows):
    """z cannot settle before a rest-to-rest climb of 1 m can end on this
    airframe (full rotor speed, then rotors off, 20 ms motors): the bound of
    quadsmc.model.limits, 0.42 s to the 2 % band; the take-off's coast keeps
    10 % of hover thrust (0.445 s with 10 %, docs/claims-config.md)."""
    from quadsmc.model.limits import climb_bound
    bound = climb_bound(airframe("thesis-table-5.1"), tau=0.02, floor=0.0)["band_entry_s"]
    assert 0.40 < bound < 0.45
    assert bound < _n(rows, "C3")["z_settling_s"] <= 0.5


def test_no_rotor_pinned_over_5_percent_of_a_nominal_flight(rows):
    """A rotor's command clamped at 0 or w_max (the actuator's ``saturated``
    flag), or its speed within 0.1 % of w_max, on at most 5 % of the samples
    of the nominal and wind flights (the mass flights: docs/claims-config.md)."""
    w_max = airframe("thesis-table-5.1").w_max
    for scen in ("claims-nominal", "claims-wind"):
        for r in rows[1][scen]["physical"]:
            w = r.data[["w1", "w2", "w3", "w4"]].to_numpy()
            pinned = (w >= w_max * (1 - 1e-3)).any(axis=1) | (r.data["saturated"] != 0)
            assert pinned.mean() <= 0.05, (scen, r.case, pinned.mean())


def test_prefilter_table_packs_per_channel_and_one_number_packs_all():
    model = airframe("thesis-table-5.1")
    from quadsmc.control.smc.config import DobASMC
    c = pack_sliding_mode(DobASMC(prefilter={"xy": 5.0, "z": 6.0, "psi": 12.0}), model)
    assert (c[C_PREFILTER], c[C_PREFILTER_Z], c[C_PREFILTER_PSI]) == (5.0, 6.0, 12.0)
    c = pack_sliding_mode(DobASMC(prefilter=4.13), model)
    assert c[C_PREFILTER] == c[C_PREFILTER_Z] == c[C_PREFILTER_PSI] == 4.13
    assert isinstance(OPTION_PRESETS["claims"]["prefilter"], dict)
    with pytest.raises(ValueError, match="z"):
        Prefilter(xy=1.0, z=-1.0, psi=1.0)
    # a bad table names its entry, a bad rate the rate (not the other form)
    with pytest.raises(ValueError, match=r"prefilter\.table\.xy\n.*greater than 0"):
        DobASMC(prefilter={"xy": -1.0, "z": 1.0, "psi": 1.0})
    with pytest.raises(ValueError, match=r"prefilter\.rate\n.*greater than 0"):
        DobASMC(prefilter=-2.0)
    assert math.isfinite(float(np.sum(c)))
