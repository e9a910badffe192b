"""Open loop (thesis section 3.8, claim C12): each input moves only its own states."""

import numpy as np
import pytest

from quadsmc.params import airframe
from quadsmc.scenarios import load
from quadsmc.scenarios import simulate

ANGLES = ("phi", "theta", "psi")


def run(name):
    sc = load(name)
    assert sc.mode == "ideal" and sc.setting("model") == "reduced"
    assert sc.setting("actuator") == "ideal" and sc.setting("ground") is False
    r = simulate(sc)[0]
    assert r.status == "finished"
    assert r.t_end == pytest.approx(sc.duration)
    return r.data, sc


def test_throttle_moves_only_z():
    d, sc = run("thesis-openloop-throttle")
    p = airframe()
    for a in ANGLES:
        assert np.max(np.abs(d[a])) <= 1e-9
    for c in ("x", "y"):
        assert np.max(np.abs(d[c])) <= 1e-9
    z = d["z"].to_numpy()
    t = d["t"].to_numpy()
    assert abs(z[-1]) > 0.1
    # four rotors at 103 rad/s: U1 = 4 b 103^2 = 1.33 N < m g = 4.9 N, so it sinks
    U1 = 4 * p.b * 103.0**2
    assert U1 == pytest.approx(1.33, abs=5e-3) and U1 < p.m * p.g
    np.testing.assert_allclose(d["U1"], U1, rtol=1e-12)
    assert np.all(np.diff(z) < 0.0)
    # and it follows z = -(g - U1/m) t^2 / 2 (RK4 is exact on a parabola)
    np.testing.assert_allclose(z, -(p.g - U1 / p.m) * t**2 / 2, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name,own,sign", [
    ("thesis-openloop-roll", "phi", +1),    # w4 > w2: U2 > 0
    ("thesis-openloop-pitch", "theta", -1),  # w1 < w3: U3 < 0
    ("thesis-openloop-yaw", "psi", +1),     # w2 = w4 > w1 = w3: U4 > 0
])
def test_attitude_inputs_move_their_own_angle(name, own, sign):
    d, sc = run(name)
    peak = {a: float(np.max(np.abs(d[a]))) for a in ANGLES}
    assert peak[own] > 1e-2
    for a in ANGLES:
        if a != own:
            assert peak[own] >= 100 * peak[a], (own, a, peak)
    # the sign follows (3.32)
    assert np.sign(d[own].iloc[-1]) == sign
    # starting from rest with a constant torque: angle ~ U / I t^2 / 2 (the
    # gyroscopic and cross terms are of second order here)
    p = airframe()
    U = {"phi": ("U2", p.Ixx), "theta": ("U3", p.Iyy), "psi": ("U4", p.Izz)}[own]
    torque = float(d[U[0]].iloc[0])
    np.testing.assert_allclose(d[U[0]], torque, rtol=1e-12)
    t_end = float(d["t"].iloc[-1])
    assert d[own].iloc[-1] == pytest.approx(torque / U[1] * t_end**2 / 2, rel=1e-3)
