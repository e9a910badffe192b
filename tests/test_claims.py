"""The claim functions C1-C12 (quadsmc.studies.claims) on synthetic flights.

No simulation: every flight is a hand-built table of the columns its claim
reads, on a 1 kHz grid t = k / 1000 (so t = 5.0, 10.0, 15.0 are samples and a
sine sin(2 pi t) reaches +-1 on the grid).  Each test's docstring gives the
hand-computed number the claim must measure and the verdict it must give.

Conventions of the claims: an error is ``ref - value``; the settling,
recovery and window metrics take no interpolation, so a threshold crossed at
t* is reported as the first 1 ms sample after t*.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from quadsmc.scenarios.schema import validate
from quadsmc.sim.runner import SimResult
from quadsmc.studies import claims as C
from quadsmc.studies.claims import FAILS, HOLDS, NA

MODE = "ideal"
RATE = 1000                      # samples per second of every synthetic flight
NOMINAL = validate({"name": "thesis-nominal"})   # thesis-table-5.1: m 0.5 kg, g 9.8


def grid(t_end: float) -> np.ndarray:
    """0, 1 ms, ..., t_end (exact multiples of 1/1000 where representable)."""
    return np.arange(int(round(t_end * RATE)) + 1) / RATE


def flight(t, case="c", status="finished", scenario=NOMINAL, **cols) -> SimResult:
    """One SimResult of the columns given (scalars are broadcast to t)."""
    data = {"t": t, **{k: np.broadcast_to(np.asarray(v, float), t.shape).copy()
                       for k, v in cols.items()}}
    return SimResult(case, status, pd.DataFrame(data), 0, scenario)


def res(**by_scenario) -> dict:
    """results[scenario][MODE] -> list of flights; keyword thesis_nominal
    stands for the scenario thesis-nominal."""
    return {k.replace("_", "-"): {MODE: v if isinstance(v, list) else [v]}
            for k, v in by_scenario.items()}


def tracking(t, ch, err, ref=0.0) -> dict:
    """Columns ch and ch_ref with ref - ch = err."""
    ref = np.broadcast_to(np.asarray(ref, float), t.shape)
    return {ch: ref - err, f"{ch}_ref": ref}


def decay(t, t0, amp, tau):
    """amp * exp(-(t - t0) / tau) from t0 on, 0 before."""
    return np.where(t >= t0, amp * np.exp(-np.clip(t - t0, 0, None) / tau), 0.0)


SIN = lambda t: np.sin(2 * np.pi * t)   # noqa: E731  1 Hz, peaks +-1 at t = k/4 (grid points)


# --- helpers --------------------------------------------------------------------

@pytest.mark.parametrize("err, band, expected", [
    ("never", 0.01, 0.0),        # |e| = 0.005 throughout: never left the band
    ("decay", 0.01, 0.161),      # 0.05 e^{-(t-5)/0.1} <= 0.01 from t - 5 = 0.1 ln 5 = 0.16094
    ("stuck", 0.01, math.inf),   # 0.05 to the end of the window: not back
    ("late", 0.01, 0.161),       # the same decay, a 0.3 error before t_step is not looked at
])
def test_recovery_time(err, band, expected):
    """recovery_time: seconds after t_step = 5 s until every error is back in
    the band for good, on [5, 10] s: 0 if it never left, inf if still out at
    the window's end; the worst of several columns counts."""
    t = grid(12.0)
    e = {"never": 0.005 * SIN(t),
         "decay": decay(t, 5.0, 0.05, 0.1),
         "stuck": np.where(t >= 5.0, 0.05, 0.0),
         "late": decay(t, 5.0, 0.05, 0.1) + np.where(t < 5.0, 0.3, 0.0)}[err]
    d = flight(t, **tracking(t, "x", e), **tracking(t, "y", 0.5 * e)).data
    assert C.recovery_time(d, ("x", "y"), 5.0, band) == pytest.approx(expected, abs=1e-9)
    # the y error is half the x error: alone it is back sooner (0.1 ln 2.5 = 0.0916 -> 0.092)
    if err == "decay":
        assert C.recovery_time(d, ("y",), 5.0, band) == pytest.approx(0.092, abs=1e-9)
    # a window with fewer than two samples measures nothing
    assert math.isnan(C.recovery_time(d, ("x",), 11.9995, band))


def test_window_max_error():
    """_window_max_error: max |ref - value| over t0 <= t <= t1, both ends
    included: 0.3 at 4.9 s and 0.5 at 15.1 s lie outside [5, 15]; inside it
    the error is 0.002 sin(2 pi t) plus 0.004 exactly at t = 5 and t = 15."""
    t = grid(16.0)
    e = 0.002 * SIN(t)
    e[np.isclose(t, 4.9)] = 0.3
    e[np.isclose(t, 15.1)] = 0.5
    e[np.isclose(t, 5.0)] = e[np.isclose(t, 15.0)] = -0.004
    r = flight(t, **tracking(t, "theta", e))
    assert C._window_max_error(r, "theta", 5.0, 15.0) == pytest.approx(0.004, abs=1e-12)
    assert C._window_max_error(r, "theta", 5.001, 14.999) == pytest.approx(0.002, abs=1e-9)
    assert C._window_max_error(r, "theta", 5.0, None) == pytest.approx(0.5, abs=1e-12)


def test_asmc_vs_smc():
    """_asmc_vs_smc: the measure of the wind+1.8 flight of thesis-wind (ASMC)
    and thesis-smc-wind (SMC); not measurable when either is missing (or only
    another case flew), does not hold when one did not finish."""
    t = grid(20.0)
    measure = lambda r: (r.case, r.t_end, float(r.data["tag"].iloc[0]))  # noqa: E731
    runs = res(thesis_wind=[flight(t, "wind-1.8", tag=0), flight(t, "wind+1.8", tag=1)],
               thesis_smc_wind=flight(t, "wind+1.8", tag=2))
    out, na = C._asmc_vs_smc(runs, MODE, measure)
    assert na is None
    assert out == {"asmc": ("wind+1.8", 20.0, 1.0), "smc": ("wind+1.8", 20.0, 2.0)}

    only_minus = res(thesis_wind=flight(t, "wind+1.8", tag=1),
                     thesis_smc_wind=flight(t, "wind-1.8", tag=2))
    for missing in (res(thesis_wind=flight(t, "wind+1.8", tag=1)), only_minus):
        out, na = C._asmc_vs_smc(missing, MODE, measure)
        assert out is None and (na["verdict"], na["note"]) == (NA, "scenario not run")

    crashed = res(thesis_wind=flight(t, "wind+1.8", tag=1),
                  thesis_smc_wind=flight(grid(7.25), "wind+1.8", "diverged", tag=2))
    out, na = C._asmc_vs_smc(crashed, MODE, measure)
    assert out is None
    assert (na["verdict"], na["note"]) == (FAILS, "flight diverged at t = 7.25 s")


# --- the paths every claim shares ---------------------------------------------

ALL = [C.c1, C.c2, C.c3, C.c4, C.c5, C.c6, C.c7, C.c8, C.c9, C.c10, C.c11, C.c12]
THESIS = ["thesis-nominal", "thesis-wind", "thesis-smc-wind", "thesis-mass",
          "thesis-openloop-roll", "thesis-openloop-pitch", "thesis-openloop-yaw",
          "thesis-openloop-throttle"]


def every_scenario(make) -> dict:
    """Every thesis scenario flown once, as case wind+1.8 (what C9-C11 look for)."""
    return {s: {MODE: [make()]} for s in THESIS}


@pytest.mark.parametrize("fn", ALL, ids=lambda f: f.__name__)
def test_not_run_is_not_measurable(fn):
    """No flights at all (or only in another mode): every claim is
    'not measurable', reason 'scenario not run', no numbers."""
    for results in ({}, {s: {"physical": [flight(grid(20.0))]} for s in THESIS}):
        e = fn(results, MODE)
        assert (e["verdict"], e["note"], e["numbers"]) == (NA, "scenario not run", {})


# (claim, the shortest run it judges, a reason for one 0.1 s shorter)
SHORT = [(C.c1, 4.0, "run too short (3.9 s < 4.0 s)"),
         (C.c2, 4.0, "run too short (3.9 s < 4.0 s)"),
         (C.c3, 1.0, "run too short (0.9 s < 1.0 s)"),
         (C.c4, 2.0, "run too short (1.9 s < 2.0 s)"),
         (C.c5, 10.0, "run too short (9.9 s < 10.0 s)"),
         (C.c6, 16.0, "run too short (15.9 s < 16.0 s)"),
         (C.c7, 2.0, "run too short (1.9 s < 2.0 s)"),
         (C.c8, 4.0, "run too short"),
         (C.c9, 16.0, "run too short (15.9 s < 16.0 s)"),
         (C.c10, 16.0, "run too short (15.9 s < 16.0 s)"),
         (C.c11, 16.0, "run too short (15.9 s < 16.0 s)"),
         (C.c12, 0.0, "run too short (1 samples < 2)")]


@pytest.mark.parametrize("fn, t_min, reason", SHORT, ids=lambda v: getattr(v, "__name__", ""))
def test_too_short_is_not_measurable(fn, t_min, reason):
    """A finished flight 0.1 s shorter than the claim needs (C12: a single
    sample) is 'not measurable', with the reason; the claim reads no column
    but t (the flights have no other)."""
    results = every_scenario(lambda: flight(grid(max(t_min - 0.1, 0.0)), "wind+1.8"))
    e = fn(results, MODE)
    assert (e["verdict"], e["note"], e["numbers"]) == (NA, reason, {})


@pytest.mark.parametrize("fn", ALL[:11], ids=lambda f: f.__name__)
def test_unfinished_flight_does_not_hold(fn):
    """A flight that diverged at 0.41 s does not hold, whatever it measured
    before; the reason names the status and the time (C8 lists it among the
    masses that failed).  C12 judges open-loop flights by their angles only."""
    results = every_scenario(lambda: flight(grid(0.41), "wind+1.8", "diverged"))
    e = fn(results, MODE)
    assert e["verdict"] == FAILS
    if fn is C.c8:
        assert e["value"] == "worst position error after 3 s inf m; wind+1.8 diverged at t = 0.41 s"
        assert e["numbers"]["failed"] == ["wind+1.8 diverged at t = 0.41 s"]
    else:
        assert e["note"] == "flight diverged at t = 0.41 s"


# --- one test per claim -----------------------------------------------------------

def nominal_c1(t, slow_y=False, z_overshoot=False):
    """x, y, z, psi of a nominal flight for C1 (see test_c1)."""
    z_err = np.exp(-t / 0.05)
    if z_overshoot:      # a 1 cm bump from 0.5 s on, peak 0.01 at t = 1 s
        z_err = z_err - 0.01 * np.where(t >= 0.5, (t - 0.5) / 0.5 * np.exp(1 - (t - 0.5) / 0.5), 0)
    return flight(t, **tracking(t, "x", 0.5 * np.exp(-t / 0.1), np.sin(t)),
                  **tracking(t, "y", np.exp(-t / (1.0 if slow_y else 0.2)), np.cos(t)),
                  **tracking(t, "z", z_err, 1.0), **tracking(t, "psi", 0.0))


@pytest.mark.parametrize("case, verdict, slowest, ch, os_z", [
    ("ok", HOLDS, 0.783, "y", 0.0),
    ("slow_y", FAILS, 3.913, "y", 0.0),
    ("z_overshoot", FAILS, 0.783, "y", 1.0),
])
def test_c1_settling_and_overshoot(case, verdict, slowest, ch, os_z):
    """C1 (slowest 2 % settling < 2 s, z overshoot <= 0.1 %), 6 s flight.
    Errors: e_x = 0.5 e^{-t/0.1} (absolute band 0.02: t = 0.1 ln 25 = 0.322),
    e_y = e^{-t/0.2} (0.2 ln 50 = 0.7824 -> 0.783 s, the slowest), z = 1 -
    e^{-t/0.05} (2 % of the 1 m step: 0.05 ln 50 = 0.196 s), psi exact (0 s).
    slow_y: tau_y = 1 s -> ln 50 = 3.912 -> 3.913 s > 2 s: fails.
    z_overshoot: z plus a bump 0.01 s e^{1 - s}, s = (t - 0.5)/0.5, from 0.5 s
    on, peak 1 cm at t = 1 s (e^{-20} of the rise left): overshoot 1.0 % >
    0.1 %: fails though every channel settles (the bump stays inside the 2 %
    band, so z still settles at 0.196 s)."""
    t = grid(6.0)
    e = C.c1(res(thesis_nominal=nominal_c1(t, case == "slow_y", case == "z_overshoot")), MODE)
    ts = e["numbers"]["settling_time_s"]
    assert e["verdict"] == verdict
    assert ts["x"] == pytest.approx(0.322, abs=1e-9)
    assert ts["z"] == pytest.approx(0.196, abs=1e-9)
    assert ts["psi"] == 0.0
    assert max(ts.values()) == pytest.approx(slowest, abs=1e-9)
    assert max(ts, key=ts.get) == ch
    assert e["numbers"]["z_overshoot_pct"] == pytest.approx(os_z, abs=1e-6)


@pytest.mark.parametrize("amp_x, verdict", [(0.005, HOLDS), (0.02, FAILS)])
def test_c2_tracking_after_2s(amp_x, verdict):
    """C2 (max |e_x|, |e_y| after 2 s <= 0.01 m), x = sin t, y = cos t, 5 s.
    e_x = amp_x sin(2 pi t) (max amp_x, reached at 2.25 s), e_y = e^{-t/0.1}
    (the 1 m initial offset, e^{-20} = 2e-9 by 2 s, excluded) + 0.004 sin(2 pi t):
    0.005 m holds, 0.02 m does not; max |e_y| = 0.004 m either way."""
    t = grid(5.0)
    r = flight(t, **tracking(t, "x", amp_x * SIN(t), np.sin(t)),
               **tracking(t, "y", np.exp(-t / 0.1) + 0.004 * SIN(t), np.cos(t)))
    e = C.c2(res(thesis_nominal=r), MODE)
    assert e["verdict"] == verdict
    assert e["numbers"]["max_abs_ex_m"] == pytest.approx(amp_x, abs=1e-12)
    assert e["numbers"]["max_abs_ey_m"] == pytest.approx(0.004, abs=1e-8)


@pytest.mark.parametrize("tau, verdict, ts", [(0.05, HOLDS, 0.196), (0.5, FAILS, 1.957)])
def test_c3_altitude_settling(tau, verdict, ts):
    """C3 (z 2 % settling <= 0.5 s), z = 1 - e^{-t/tau}, 4 s: settles at
    tau ln 50, i.e. 0.1956 -> 0.196 s (tau 0.05 s, holds) or 1.956 -> 1.957 s
    (tau 0.5 s, does not hold)."""
    t = grid(4.0)
    e = C.c3(res(thesis_nominal=flight(t, **tracking(t, "z", np.exp(-t / tau), 1.0))), MODE)
    assert e["verdict"] == verdict
    assert e["numbers"]["z_settling_s"] == pytest.approx(ts, abs=1e-9)


@pytest.mark.parametrize("amp_theta, verdict", [(0.008, HOLDS), (0.02, FAILS)])
def test_c4_attitude_after_1s(amp_theta, verdict):
    """C4 (max |error| of phi, theta, psi after 1 s <= 0.01 rad), 3 s flight:
    e_phi = 0.3 e^{-t/0.05} (take-off transient, 6e-10 by 1 s) + 0.005 sin(2 pi t),
    e_theta = amp_theta sin(2 pi t), e_psi = 0.002 sin(2 pi t): maxima 0.005,
    amp_theta, 0.002 rad; 0.008 holds, 0.02 does not."""
    t = grid(3.0)
    r = flight(t, **tracking(t, "phi", 0.3 * np.exp(-t / 0.05) + 0.005 * SIN(t)),
               **tracking(t, "theta", amp_theta * SIN(t)), **tracking(t, "psi", 0.002 * SIN(t)))
    e = C.c4(res(thesis_nominal=r), MODE)
    assert e["verdict"] == verdict
    assert e["numbers"]["max_abs_error_rad"] == pytest.approx(
        {"phi": 0.005, "theta": amp_theta, "psi": 0.002}, abs=1e-9)


@pytest.mark.parametrize("t_peak, hover_offset, verdict", [
    (0.1, 0.0, HOLDS),     # peak 9.9 N at 0.1 s, mean after 10 s = m g
    (1.0, 0.0, FAILS),     # the peak comes at 1 s > 0.5 s
    (0.1, 0.5, FAILS),     # late thrust 5.4 N, 10 % above m g = 4.9 N (> 5 %)
])
def test_c5_thrust_peak_then_hover(t_peak, hover_offset, verdict):
    """C5 (U1 peak within 0.5 s; mean U1 after 10 s within 5 % of m g), 12 s
    flight of thesis-nominal (m 0.5 kg, g 9.8: m g = 4.9 N, 5 % = 0.245 N).
    U1 = 4.9 + offset + 5 exp(-((t - t_peak)/0.05)^2): peak 9.9 N (+ offset)
    at t_peak (a grid point); after 10 s the pulse is 0 to double precision,
    so the mean is 4.9 N + offset."""
    t = grid(12.0)
    u1 = 4.9 + hover_offset + 5.0 * np.exp(-((t - t_peak) / 0.05) ** 2)
    e = C.c5(res(thesis_nominal=flight(t, U1=u1)), MODE)
    n = e["numbers"]
    assert e["verdict"] == verdict
    assert n["hover_N"] == pytest.approx(4.9, abs=1e-12)
    assert n["U1_peak_t_s"] == pytest.approx(t_peak, abs=1e-9)
    assert n["U1_peak_N"] == pytest.approx(9.9 + hover_offset, abs=1e-9)
    assert n["U1_mean_after_10s_N"] == pytest.approx(4.9 + hover_offset, abs=1e-12)


@pytest.mark.parametrize("tau_off, verdict, worst", [(0.1, HOLDS, 0.161), (0.5, FAILS, 0.805)])
def test_c6_wind_recovery(tau_off, verdict, worst):
    """C6 (every position error back within 0.01 m in <= 0.5 s after the
    5 s and 15 s wind steps), both wind signs, 20 s flights.  At 5 s e_x =
    +-0.05 e^{-(t-5)/0.1}: back after 0.1 ln 5 = 0.1609 -> 0.161 s.  At 15 s
    e_z = -+0.05 e^{-(t-15)/tau_off} and a smaller e_y (0.02, same decay):
    tau_off 0.1 s -> 0.161 s (holds); 0.5 s -> 0.5 ln 5 = 0.8047 -> 0.805 s
    (does not hold); the worst over both cases and both steps counts."""
    t = grid(20.0)
    runs = []
    for sign, case in ((1, "wind+1.8"), (-1, "wind-1.8")):
        off = decay(t, 15.0, 1.0, tau_off)
        runs.append(flight(t, case, **tracking(t, "x", sign * decay(t, 5.0, 0.05, 0.1)),
                           **tracking(t, "y", sign * 0.02 * off),
                           **tracking(t, "z", -sign * 0.05 * off)))
    e = C.c6(res(thesis_wind=runs), MODE)
    rec = e["numbers"]["recovery_s"]
    assert e["verdict"] == verdict
    assert set(rec) == {"wind+1.8@5s", "wind+1.8@15s", "wind-1.8@5s", "wind-1.8@15s"}
    assert rec["wind-1.8@5s"] == pytest.approx(0.161, abs=1e-9)
    assert max(rec.values()) == pytest.approx(worst, abs=1e-9)


@pytest.mark.parametrize("case, verdict, ts, quiet", [
    ("ok", HOLDS, 0.150, 0.004),
    ("slow_yaw", FAILS, 1.498, 0.004),
    ("spike_mid_wind", FAILS, 0.150, 0.034),
    ("no_wind_run", HOLDS, 0.150, None),
])
def test_c7_yaw(case, verdict, ts, quiet):
    """C7 (psi within 0.01 rad in <= 0.5 s in thesis-nominal; in the wind
    |e_psi| <= 0.01 rad except within 1 s after the 5 s and 15 s steps).
    Nominal e_psi = 0.2 e^{-t/tau}: tau 0.05 -> 0.05 ln 20 = 0.1498 -> 0.150 s,
    slow_yaw tau 0.5 -> 1.4979 -> 1.498 s.  Wind (20 s): e_psi = 0.05
    e^{-(t-5)/0.1} + 0.05 e^{-(t-15)/0.1} (spikes at the steps, ignored) +
    0.004 sin(2 pi t): 0.004 rad away from them; spike_mid_wind adds a 0.03 rad
    pulse at 10.25 s (where the sine peaks too: 0.034 rad), which counts.  Without a wind run the claim is
    judged on the nominal flight (max away from the steps: nan)."""
    t, tw = grid(4.0), grid(20.0)
    nominal = flight(t, **tracking(t, "psi", 0.2 * np.exp(-t / (0.5 if case == "slow_yaw"
                                                                  else 0.05))))
    e_w = decay(tw, 5.0, 0.05, 0.1) + decay(tw, 15.0, 0.05, 0.1) + 0.004 * SIN(tw)
    if case == "spike_mid_wind":
        e_w = e_w + 0.03 * np.exp(-((tw - 10.25) / 0.05) ** 2)
    wind = [] if case == "no_wind_run" else [flight(tw, "wind+1.8", **tracking(tw, "psi", e_w))]
    e = C.c7({"thesis-nominal": {MODE: [nominal]}, "thesis-wind": {MODE: wind}}, MODE)
    assert e["verdict"] == verdict
    assert e["numbers"]["psi_settling_s"] == pytest.approx(ts, abs=1e-9)
    spikes = e["numbers"]["max_abs_epsi_away_from_steps_rad"]
    if quiet is None:
        assert spikes == {} and "nan rad" in e["value"]
    else:
        assert spikes["wind+1.8"] == pytest.approx(quiet, abs=1e-6)


@pytest.mark.parametrize("case, verdict, worst, failed", [
    ("ok", HOLDS, 0.02, []),
    ("m7_off", FAILS, 0.08, []),
    ("m7_crashed", FAILS, 0.01, ["m7 diverged at t = 1.06 s"]),
])
def test_c8_mass(case, verdict, worst, failed):
    """C8 (every mass finishes; max position error after 3 s <= 0.05 m),
    masses 0.1 and 7 kg, 5 s flights: e_z = 0.3 e^{-t/0.3} (overshoot before
    3 s, 1.4e-5 at 3 s) on both; e_x = 0.01 sin(2 pi t) at 0.1 kg and 0.02
    sin(2 pi t) at 7 kg: worst 0.02 m (holds).  m7_off: 0.08 m at 7 kg (does
    not hold).  m7_crashed: the 7 kg flight diverged at 1.06 s: does not hold
    (listed as failed); the error is measured on the finished one (0.01 m)."""
    t = grid(5.0)
    amp7 = {"ok": 0.02, "m7_off": 0.08, "m7_crashed": 0.02}[case]

    def mass(case_name, amp, tt, status="finished"):
        return flight(tt, case_name, status, **tracking(tt, "x", amp * SIN(tt)),
                      **tracking(tt, "y", 0.0), **tracking(tt, "z", 0.3 * np.exp(-tt / 0.3)))

    m7 = mass("m7", amp7, grid(1.06), "diverged") if case == "m7_crashed" else mass("m7", amp7, t)
    e = C.c8(res(thesis_mass=[mass("m0.1", 0.01, t), m7]), MODE)
    n = e["numbers"]
    assert e["verdict"] == verdict
    assert n["failed"] == failed
    assert set(n["max_abs_pos_error_after_3s_m"]) == (
        {"m0.1"} if case == "m7_crashed" else {"m0.1", "m7"})
    assert max(n["max_abs_pos_error_after_3s_m"].values()) == pytest.approx(worst, abs=1e-9)
    if case == "m7_crashed":
        assert e["value"] == "worst position error after 3 s 0.010 m; m7 diverged at t = 1.06 s"


def wind_pair(t, asmc: dict, smc: dict) -> dict:
    """The wind+1.8 flight of thesis-wind (ASMC) and thesis-smc-wind (SMC)."""
    return res(thesis_wind=flight(t, "wind+1.8", **asmc),
               thesis_smc_wind=flight(t, "wind+1.8", **smc))


@pytest.mark.parametrize("tau_asmc, tau_smc, verdict, rec_asmc, rec_smc", [
    (0.02, 0.2, HOLDS, 0.033, 0.322),
    (0.2, 0.5, FAILS, 0.322, 0.805),      # ASMC slower than 0.2 s
    (0.02, 0.01, FAILS, 0.033, 0.017),    # SMC faster than ASMC
])
def test_c9_roll_recovery(tau_asmc, tau_smc, verdict, rec_asmc, rec_smc):
    """C9 (after the 5 s step roll is back within 0.01 rad in <= 0.2 s with
    ASMC, faster than SMC), 20 s flights: e_phi = 0.05 e^{-(t-5)/tau} is back
    after tau ln 5: 0.02 -> 0.0322 -> 0.033 s, 0.2 -> 0.322 s, 0.5 -> 0.805 s,
    0.01 -> 0.0161 -> 0.017 s."""
    t = grid(20.0)
    e = C.c9(wind_pair(t, tracking(t, "phi", decay(t, 5.0, 0.05, tau_asmc)),
                       tracking(t, "phi", decay(t, 5.0, 0.05, tau_smc))), MODE)
    assert e["verdict"] == verdict
    assert e["numbers"]["asmc_s"] == pytest.approx(rec_asmc, abs=1e-9)
    assert e["numbers"]["smc_s"] == pytest.approx(rec_smc, abs=1e-9)


@pytest.mark.parametrize("amp_asmc, amp_smc, verdict", [
    (0.005, 0.03, HOLDS), (0.02, 0.03, FAILS), (0.005, 0.008, FAILS)])
def test_c10_pitch_peak(amp_asmc, amp_smc, verdict):
    """C10 (peak |e_theta| over 5-15 s: ASMC <= 0.01 rad < SMC), 20 s flights:
    e_theta = 0.3 e^{-t/0.05} (take-off, 0 by 5 s) + amp sin(2 pi t) on 5-15 s
    only, plus 0.5 rad at 16 s (after the window): the peaks are the two amps."""
    t = grid(20.0)
    inside = (t >= 5.0) & (t <= 15.0)
    late = 0.5 * np.isclose(t, 16.0)
    err = lambda amp: 0.3 * np.exp(-t / 0.05) + amp * SIN(t) * inside + late  # noqa: E731
    e = C.c10(wind_pair(t, tracking(t, "theta", err(amp_asmc)),
                        tracking(t, "theta", err(amp_smc))), MODE)
    assert e["verdict"] == verdict
    assert e["numbers"]["peak_abs_etheta_rad"] == pytest.approx(
        {"asmc": amp_asmc, "smc": amp_smc}, abs=1e-9)


@pytest.mark.parametrize("smc_u, verdict, tv_asmc, tv_smc, ratio", [
    ("chatter", HOLDS, 0.04, 2.0, 50.0),
    ("smooth", FAILS, 0.04, 0.06, 1.5),
    ("zero", FAILS, 0.0, 0.0, math.nan),
])
def test_c11_chattering(smc_u, verdict, tv_asmc, tv_smc, ratio):
    """C11 (total variation per s of U2+U3+U4 over 5.5-15 s: SMC >= 2x ASMC).
    ASMC: U2 = 0.01 sin(2 pi t), U3 = U4 = 0: 9.5 periods from a zero
    crossing, TV 38 x 0.01 over 9.5 s = 0.04 per s.  SMC 'chatter': U2 a
    +-0.01 square wave switching every 10 ms, 950 switches of 0.02 = 19 over
    9.5 s = 2.0 per s, ratio 50 (holds); 'smooth': 0.015 sin(2 pi t), 0.06
    per s, ratio 1.5 (does not hold).  'zero': both controls constant:
    neither vibrates, so 'SMC vibrates' does not hold (ratio 0/0 = nan)."""
    t = grid(20.0)
    k = np.arange(t.size)
    u2_smc = {"chatter": 0.01 * np.where((k // 10) % 2 == 0, 1.0, -1.0),
              "smooth": 0.015 * SIN(t), "zero": np.zeros_like(t)}[smc_u]
    u2_asmc = np.zeros_like(t) if smc_u == "zero" else 0.01 * SIN(t)
    e = C.c11(wind_pair(t, dict(U2=u2_asmc, U3=0.0, U4=0.0), dict(U2=u2_smc, U3=0.0, U4=0.0)),
              MODE)
    n = e["numbers"]
    assert e["verdict"] == verdict
    assert n["chattering_Nm_per_s"] == pytest.approx({"asmc": tv_asmc, "smc": tv_smc}, abs=1e-9)
    assert n["ratio"] == pytest.approx(ratio, rel=1e-6, nan_ok=True)


def openloop(case: str) -> dict:
    """The four open-loop flights of C12 over 1 s (see test_c12)."""
    t = grid(1.0)
    q = t ** 2
    angles = {"roll": dict(phi=0.5 * q, theta=1e-4 * q, psi=0.0),
              "pitch": dict(phi=2e-4 * q, theta=0.5 * q, psi=0.0),
              "yaw": dict(phi=0.0, theta=0.0, psi=0.2 * q),
              "throttle": dict(phi=0.0, theta=0.0, psi=0.0, z=0.01 * q)}
    if case == "coupled_roll":
        angles["roll"]["theta"] = 0.01 * q
    if case == "tilting_throttle":
        angles["throttle"]["phi"] = 1e-6 * q
    if case == "dead_yaw":
        angles["yaw"]["psi"] = 0.0
    return {f"thesis-openloop-{k}": {MODE: [flight(t, k, **v)]} for k, v in angles.items()}


@pytest.mark.parametrize("case, verdict, ratios, att", [
    ("ok", HOLDS, {"roll": 5000.0, "pitch": 2500.0, "yaw": math.inf}, 0.0),
    ("coupled_roll", FAILS, {"roll": 50.0, "pitch": 2500.0, "yaw": math.inf}, 0.0),
    ("tilting_throttle", FAILS, {"roll": 5000.0, "pitch": 2500.0, "yaw": math.inf}, 1e-6),
    ("dead_yaw", FAILS, {"roll": 5000.0, "pitch": 2500.0, "yaw": math.nan}, 0.0),
])
def test_c12_open_loop_decoupling(case, verdict, ratios, att):
    """C12 (throttle moves no angle, <= 1e-9 rad; each of roll, pitch, yaw
    moves its own angle >= 100x the others), 1 s open-loop flights with
    angles growing as t^2: roll phi 0.5, theta 1e-4 -> 5000; pitch theta 0.5,
    phi 2e-4 -> 2500; yaw psi 0.2 alone -> inf; throttle z 0.01 m, no angle.
    coupled_roll: theta 0.01 -> 50 < 100; tilting_throttle: phi 1e-6 rad;
    dead_yaw: the yaw input moves nothing (0/0 = nan): it does not show that
    it moves its own angle, so it does not hold."""
    e = C.c12(openloop(case), MODE)
    n = e["numbers"]
    assert e["verdict"] == verdict
    assert n["own_to_other_ratio"] == pytest.approx(ratios, rel=1e-9, nan_ok=True)
    assert n["throttle_max_angle_rad"] == pytest.approx(att, abs=1e-15)
    assert n["throttle_max_dz_m"] == pytest.approx(0.01, abs=1e-12)


def test_c12_throttle_not_run():
    """C12 without the throttle flight is not measurable."""
    results = openloop("ok")
    del results["thesis-openloop-throttle"]
    e = C.c12(results, MODE)
    assert (e["verdict"], e["note"]) == (NA, "scenario not run")


# --- evaluate_claims ------------------------------------------------------------------

def test_evaluate_claims_table():
    """evaluate_claims: one row per claim C1..C12 in order, with its figure
    file from figure_files (None where absent) and an entry per mode; a mode
    with no flights is 'not measurable' everywhere.  Only the open-loop
    flights of test_c12 ('ok'): C12 holds in that mode (min ratio 2500), the
    other claims are not measurable."""
    rows = C.evaluate_claims(openloop("ok"), modes=(MODE, "physical"),
                             figure_files={"3.5": "fig3_05_openloop.png"})
    assert [r["id"] for r in rows] == [f"C{i}" for i in range(1, 13)]
    by_id = {r["id"]: r for r in rows}
    assert by_id["C12"]["figure_file"] == "fig3_05_openloop.png"
    assert by_id["C1"]["figure_file"] is None
    assert all(set(r["modes"]) == {MODE, "physical"} for r in rows)
    assert all(r["modes"]["physical"]["verdict"] == NA for r in rows)
    assert [r["modes"][MODE]["verdict"] for r in rows] == [NA] * 11 + [HOLDS]
    assert by_id["C12"]["modes"][MODE]["numbers"]["own_to_other_ratio"]["pitch"] == \
        pytest.approx(2500.0, rel=1e-9)


def test_evaluate_claims_propagates_a_claims_exception():
    """A claim that raises is a bug, not a verdict: a finished 5 s nominal
    flight with no x column makes C1 raise KeyError('x') out of evaluate_claims."""
    t = grid(5.0)
    results = res(thesis_nominal=flight(t, **tracking(t, "z", np.exp(-t / 0.05), 1.0)))
    with pytest.raises(KeyError, match="'x'"):
        C.evaluate_claims(results, modes=(MODE,))
