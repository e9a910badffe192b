"""Tests for quadsmc.metrics against hand-computed and analytic values."""

import math

import numpy as np
import pytest

from quadsmc import metrics as M

TAU = 0.5
DT = 1e-4


@pytest.fixture
def first_order():
    t = np.arange(0.0, 10.0 + DT / 2, DT)
    return t, 1.0 - np.exp(-t / TAU), np.ones_like(t)


def second_order(zeta, wn=2.0, t_end=20.0, dt=1e-4):
    t = np.arange(0.0, t_end + dt / 2, dt)
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) / math.sqrt(1 - zeta**2) * np.sin(wd * t + math.acos(zeta))
    return t, y


# ----------------------------------------------------------------- settling
def test_settling_first_order(first_order):
    t, y, ref = first_order
    assert M.settling_time(t, y, ref) == pytest.approx(TAU * math.log(50), abs=1.01 * DT)
    # 5 % band: tau*ln(20)
    assert M.settling_time(t, y, ref, band=0.05) == pytest.approx(TAU * math.log(20), abs=1.01 * DT)


def test_settling_uses_last_entry_not_first():
    t = [0.0, 1.0, 2.0, 3.0, 4.0]
    y = [0.0, 1.0, 1.1, 1.01, 1.0]  # in band at t=1, leaves at t=2, back at t=3
    assert M.settling_time(t, y, 1.0) == 3.0


def test_settling_returns_sample_time_no_interpolation():
    t = [0.0, 1.0, 2.0, 3.0]
    y = [0.0, 0.5, 0.99, 1.0]
    assert M.settling_time(t, y, 1.0) == 2.0


def test_settling_in_band_from_start_returns_t0():
    t = np.linspace(2.0, 5.0, 7)
    y = np.full(7, 3.0)
    assert M.settling_time(t, y, 3.0) == 2.0  # zero step -> scale 1.0


def test_settling_never_settles_inf():
    t = np.linspace(0, 10, 1001)
    y = 1 + 0.5 * np.sin(3 * t)
    assert M.settling_time(t, y, 1.0) == math.inf
    # inside most of the way, outside only at the very last sample
    y = np.ones(5)
    y[-1] = 1.5
    assert M.settling_time(np.arange(5.0), y, 1.0) == math.inf


def test_settling_scale_and_amplitude():
    t = np.arange(5.0)
    # step 0 -> 10: band 2 % of 10 = 0.2
    y = [0.0, 9.0, 9.7, 9.85, 10.1]
    assert M.settling_time(t, y, 10.0) == 3.0
    # explicit scale=1: band 0.02 -> only last sample? 10.1 is outside -> inf
    assert M.settling_time(t, y, 10.0, scale=1.0) == math.inf


def test_settling_time_varying_ref():
    t = np.arange(4.0)
    ref = np.array([0.0, 1.0, 2.0, 3.0])
    y = np.array([0.0, 0.0, 2.0, 3.0])  # tracks from t=2
    assert M.settling_time(t, y, ref) == 2.0


# ---------------------------------------------------------------- overshoot
def test_overshoot_first_order_zero(first_order):
    assert M.overshoot(*first_order) == 0.0


@pytest.mark.parametrize("zeta", [0.2, 0.5, 0.7])
def test_overshoot_second_order(zeta):
    t, y = second_order(zeta)
    expected = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert M.overshoot(t, y, 1.0) == pytest.approx(expected, abs=0.1)
    assert M.overshoot(t, y, 1.0) == pytest.approx(expected, rel=1e-3)


def test_overshoot_offset_and_negative_step():
    zeta = 0.3
    t, y = second_order(zeta)
    expected = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    # step from 2 down to -1 (amplitude 3)
    yneg = 2.0 - 3.0 * y
    assert M.overshoot(t, yneg, -1.0) == pytest.approx(expected, rel=1e-3)


def test_overshoot_hand_cases():
    t = np.arange(4.0)
    assert M.overshoot(t, [0.0, 1.2, 0.9, 1.0], 1.0) == pytest.approx(20.0)
    # undershoot only (wrong-way dip then approach) -> 0
    assert M.overshoot(t, [0.0, -0.5, 0.5, 0.9], 1.0) == 0.0
    # step down from 4 to 2, dips to 1.5 -> 25 %
    assert M.overshoot(t, [4.0, 1.5, 2.0, 2.0], 2.0) == pytest.approx(25.0)
    # zero step
    assert M.overshoot(t, [1.0, 2.0, 0.0, 1.0], 1.0) == 0.0


# ---------------------------------------------------------------- rise time
def test_rise_time_first_order(first_order):
    assert M.rise_time(*first_order) == pytest.approx(TAU * math.log(9), abs=1e-6)


def test_rise_time_interpolates():
    t = [0.0, 1.0, 2.0]
    y = [0.0, 0.5, 1.0]
    assert M.rise_time(t, y, 1.0) == pytest.approx(1.6)  # 0.2 -> 1.8
    assert M.rise_time(t, y, 1.0, lo=0.0, hi=0.5) == pytest.approx(1.0)


def test_rise_time_negative_step_and_offset():
    t = [0.0, 1.0, 2.0]
    assert M.rise_time(t, [1.0, 0.5, 0.0], 0.0) == pytest.approx(1.6)
    assert M.rise_time(t, [3.0, 4.0, 5.0], 5.0) == pytest.approx(1.6)


def test_rise_time_never_reaches_hi():
    assert M.rise_time([0.0, 1.0, 2.0], [0.0, 0.5, 0.8], 1.0) == math.inf


# ------------------------------------------------------------ error metrics
def test_steady_state_error_constant_offset():
    t = np.linspace(0, 10, 101)
    y = np.full_like(t, 1.1)
    assert M.steady_state_error(t, y, 1.0) == pytest.approx(0.1)
    # large early error outside the window does not count
    y2 = y.copy()
    y2[t < 8] = 6.0
    assert M.steady_state_error(t, y2, 1.0, window=1.0) == pytest.approx(0.1)


def test_steady_state_error_window_inclusive_mean():
    t = np.arange(11.0)
    y = np.zeros(11)
    y[8:] = [1.0, 2.0, 3.0]  # samples t=8,9,10 are in a 2 s window
    assert M.steady_state_error(t, y, 0.0, window=2.0) == pytest.approx(2.0)
    # errors of opposite sign cancel in the mean
    y[8:] = [1.0, -1.0, 0.0]
    assert M.steady_state_error(t, y, 0.0, window=2.0) == pytest.approx(0.0)


def test_max_abs_error_windowing():
    t = np.arange(0.0, 5.0, 0.5)  # 0 .. 4.5
    e = np.full_like(t, 0.5)
    e[t == 1.0] = -5.0
    y = -e  # ref 0
    assert M.max_abs_error(t, y, 0.0) == 5.0
    assert M.max_abs_error(t, y, 0.0, t_from=1.5) == 0.5
    assert M.max_abs_error(t, y, 0.0, t_to=0.5) == 0.5
    assert M.max_abs_error(t, y, 0.0, t_from=1.0, t_to=1.0) == 5.0
    assert math.isnan(M.max_abs_error(t, y, 0.0, t_from=10.0))


def test_rmse():
    t = [0.0, 1.0, 2.0]
    y = [0.0, 3.0, -4.0]
    assert M.rmse(t, y, 0.0) == pytest.approx(math.sqrt(25 / 3))
    assert M.rmse(t, y, 0.0, t_from=0.5) == pytest.approx(math.sqrt(12.5))


def test_iae_constant_and_ramp():
    t = np.linspace(0, 4, 41)
    assert M.iae(t, np.full_like(t, 0.5), 2.0) == pytest.approx(6.0)  # |e|=1.5, 4 s
    assert M.iae(t, t, 0.0) == pytest.approx(8.0)  # int_0^4 t dt
    assert M.iae(t, -t, 0.0) == pytest.approx(8.0)  # sign irrelevant
    assert M.iae(t, np.full_like(t, 0.5), 2.0, t_from=1.0) == pytest.approx(4.5)


def test_itae():
    t = np.linspace(0, 4, 41)
    # constant |e| = 2: int_0^4 2 t dt = 16 (integrand linear -> trapezoid exact)
    assert M.itae(t, np.full_like(t, 2.0), 0.0) == pytest.approx(16.0)
    # time is measured from t[0]
    assert M.itae(t + 5.0, np.full_like(t, 2.0), 0.0, t_from=5.0) == pytest.approx(16.0)
    # window: int_2^4 2 t dt = 12
    assert M.itae(t, np.full_like(t, 2.0), 0.0, t_from=2.0) == pytest.approx(12.0)
    # coarse ramp: trapezoid of t*|e| = [0, 1, 4] on [0,1,2] is 0.5 + 2.5 = 3
    assert M.itae([0.0, 1.0, 2.0], [0.0, 1.0, 2.0], 0.0) == pytest.approx(3.0)


# ---------------------------------------------------------- control signals
def test_control_effort():
    t = np.linspace(0, 3, 31)
    assert M.control_effort(t, np.full_like(t, 2.0)) == pytest.approx(12.0)
    assert M.control_effort(t, -2.0) == pytest.approx(12.0)  # scalar broadcast
    assert M.control_effort([0.0, 1.0], [0.0, 1.0]) == pytest.approx(0.5)  # trapezoid
    assert M.control_effort(t, np.full_like(t, 2.0), t_from=1.0) == pytest.approx(8.0)


def test_chattering_hand_count():
    t = [0.0, 1.0, 2.0, 3.0, 4.0]
    u = [0.0, 1.0, -1.0, -1.0, 2.0]  # TV = 1 + 2 + 0 + 3 = 6 over 4 s
    assert M.chattering_index(t, u) == pytest.approx(1.5)
    # window [1, 3]: u = 1, -1, -1 -> TV 2 over 2 s
    assert M.chattering_index(t, u, t_from=1.0, t_to=3.0) == pytest.approx(1.0)
    assert math.isnan(M.chattering_index(t, u, t_from=3.5, t_to=3.9))


def test_chattering_bang_bang():
    t = np.arange(0.0, 1.0 + 1e-9, 0.01)  # 101 samples, 1 s
    u = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)
    assert M.chattering_index(t, u) == pytest.approx(200.0)
    assert M.chattering_index(t, np.sin(2 * np.pi * 0 * t)) == 0.0  # constant


# ---------------------------------------------------------------- bundle
def test_channel_metrics(first_order):
    t, y, ref = first_order
    d = M.channel_metrics(t, y, ref)
    assert set(d) == {
        "settling_time", "overshoot", "rise_time", "steady_state_error",
        "max_abs_error", "rmse", "iae", "itae",
    }
    assert all(isinstance(v, float) for v in d.values())
    assert d["settling_time"] == M.settling_time(t, y, ref)
    assert d["iae"] == pytest.approx(TAU, rel=1e-3)  # int exp(-t/tau) = tau
    u = np.cos(t)
    d = M.channel_metrics(t, y, ref, u=u, t_from=1.0)
    assert d["effort"] == M.control_effort(t, u, t_from=1.0)
    assert d["chattering"] == M.chattering_index(t, u, t_from=1.0)
    assert d["max_abs_error"] == pytest.approx(math.exp(-1.0 / TAU), rel=1e-9)
    assert d["rmse"] == M.rmse(t, y, ref, t_from=1.0)


# ------------------------------------------------------------ validation
@pytest.mark.parametrize(
    "args, name",
    [
        (([0.0, 1.0, 2.0], [0.0, 1.0], 1.0), "y"),
        (([0.0, 1.0, 2.0], [0.0, 1.0, 2.0], [1.0, 1.0]), "ref"),
        (([0.0], [0.0], [0.0]), "t"),
        (([[0.0, 1.0]], [0.0, 1.0], 1.0), "t"),
        (([0.0, 2.0, 1.0], [0.0, 1.0, 2.0], 1.0), "t"),
        (([0.0, 1.0, 2.0], 1.0, 1.0), "y"),
    ],
)
def test_validation(args, name):
    for f in (M.settling_time, M.overshoot, M.rise_time, M.steady_state_error,
              M.max_abs_error, M.rmse, M.iae, M.itae, M.channel_metrics):
        with pytest.raises(ValueError, match=rf"^{name}\b"):
            f(*args)


def test_validation_u():
    with pytest.raises(ValueError, match=r"^u\b"):
        M.control_effort([0.0, 1.0, 2.0], [1.0, 2.0])
    with pytest.raises(ValueError, match=r"^u\b"):
        M.chattering_index([0.0, 1.0, 2.0], [1.0, 2.0])
    with pytest.raises(ValueError, match=r"^u\b"):
        M.channel_metrics([0.0, 1.0], [0.0, 1.0], 1.0, u=[1.0, 2.0, 3.0])


# ------------------------------------------------------- a block of flights
def test_block_rows_are_bit_identical_to_flights_alone():
    """flight_metrics_rows on a block (here column-major, with a NaN flight,
    a step channel and windows that start mid-way) gives each row exactly
    what flight_metrics gives that flight alone: numpy's pairwise sums depend
    on the layout, so a block reduced the wrong way differs in the last bits."""
    import pandas as pd

    rng = np.random.default_rng(7)
    k, n = 9, 1003
    t = np.cumsum(rng.uniform(0.5e-2, 1.5e-2, n))
    block = {c: rng.standard_normal((k, n)) * 10 ** rng.uniform(-3, 3) for c in M.FLIGHT_COLUMNS}
    block["z_ref"][:] = 1.0                                   # a step channel
    block["z"] = (1.0 - np.exp(-t / rng.uniform(0.2, 2.0, (k, 1)))
                  + 1e-4 * rng.standard_normal((k, n)))       # settles within 2 %
    block["phi"][3, 500] = np.nan
    fortran = {c: np.asfortranarray(v) for c, v in block.items()}
    rows = M.flight_metrics_rows(t, fortran, band=0.02, t_from=2.3)
    n_checked = 0
    for i in range(k):
        alone = M.flight_metrics(pd.DataFrame({"t": t, **{c: v[i] for c, v in block.items()}}),
                                 band=0.02, t_from=2.3)
        for ch, m in alone.items():
            for key, v in m.items():
                r = rows[ch][key][i]
                assert (np.isnan(v) and np.isnan(r)) or v == r, (i, ch, key, v, r)
                n_checked += not np.isnan(v)
    assert n_checked > 9 * 40
    assert np.isfinite(rows["z"]["settling_time"]).all()     # the step channel was judged
    assert np.isnan(rows["phi"]["rmse"][3]) and np.isfinite(rows["phi"]["rmse"][2])
