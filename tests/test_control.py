"""The sliding-mode family (quadsmc.control.smc): explicit state, the sliding
dynamics it imposes on the reduced model, and V = s^2/2 along closed-loop runs."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from helpers import random_obs
from quadsmc.control import Controller
from quadsmc.control.smc import layout as L
from quadsmc.control.smc.layout import S_FILT, S_GAMMA, S_MHAT, S_STARTED, STATE
from quadsmc.model import reduced_dynamics
from quadsmc.params import airframe, gains
from quadsmc.reference import Reference
from quadsmc.scenarios import load
from quadsmc.scenarios import simulate
from quadsmc.state import (CH_PHI, CH_PSI, CH_THETA, CH_X, CH_Y, CH_Z, DPHI, DPSI,
                           DTHETA, DX, DY, DZ, NX, PHI, PSI, THETA, W1, X, Y, Z)

P = airframe()
REF = Reference()           # the thesis's: x = sin t, y = cos t, z = 1, psi = sin t
DTC = 1e-3


def make(name="asmc", law="proportional", switching="tanh", **gain_over):
    return Controller(dict(name=name, adaptive_law=law, switching=switching, **gain_over),
                      P, REF, DTC)


# Controller.step's info: phi_ref, theta_ref, then the family's info layout
I_S, I_GAMMA = 2 + L.I_S, 2 + L.I_GAMMA


def attitude_ref(info):
    """(phi_ref, dphi_ref, theta_ref, dtheta_ref) of a step's info."""
    return info[0], info[2 + L.I_DPHI_REF], info[1], info[2 + L.I_DTHETA_REF]




# ------------------------------------------------------------------ explicit state
@pytest.mark.parametrize("law", ["integral", "proportional"])
def test_step_returns_new_state_and_leaves_input_alone(law):
    ctrl = make(law=law, gamma0=0.5)
    obs = random_obs(np.random.default_rng(0))
    s0 = ctrl.init()
    assert s0.shape == (STATE.size,) and np.all(s0 == 0.0)
    keep = s0.copy()
    u1, s1, info1 = ctrl.step(0.0, obs, s0)
    np.testing.assert_array_equal(s0, keep)              # input untouched
    assert s1 is not s0 and not np.shares_memory(s1, s0)
    assert s1[S_STARTED] == 1.0 and not np.array_equal(s1, s0)
    # no hidden state: the same call gives the same answer
    u1b, s1b, info1b = ctrl.step(0.0, obs, s0)
    np.testing.assert_array_equal(u1, u1b)
    np.testing.assert_array_equal(s1, s1b)
    np.testing.assert_array_equal(info1, info1b)
    # a second step from s1 leaves s1 untouched too, and moves on
    keep1 = s1.copy()
    u2, s2, _ = ctrl.step(DTC, obs, s1)
    np.testing.assert_array_equal(s1, keep1)
    assert not np.array_equal(s2, s1)
    # mutating what step returned does not change the controller
    u1[:] = 0.0
    s1[:] = 0.0
    np.testing.assert_array_equal(ctrl.step(0.0, obs, s0)[0], u1b)


def test_integral_law_updates_gain_by_euler_step():
    """dGamma/dt = |s| / beta (4.13): Gamma+ = min(Gamma + dtc |s| / beta, Gamma_max)."""
    ctrl = make(law="integral", gamma_max={"z": 0.501})
    g = gains(gamma_max={"z": 0.501})
    beta, gmax = g.vector("beta"), g.vector("gamma_max")
    obs = random_obs(np.random.default_rng(1))
    _, state, _ = ctrl.step(0.3, obs, ctrl.init())
    gam = np.array([0.5, 0.45, 0.4, 0.5, 0.3, 0.2])
    state[S_GAMMA:S_GAMMA + 6] = gam
    _, s1, info = ctrl.step(0.3 + DTC, obs, state)
    s = info[I_S:I_S + 6]
    np.testing.assert_array_equal(info[I_GAMMA:I_GAMMA + 6], gam)   # gain in force
    expected = np.minimum(gam + DTC * np.abs(s) / beta, gmax)
    np.testing.assert_allclose(s1[S_GAMMA:S_GAMMA + 6], expected, rtol=1e-14)
    assert s1[S_GAMMA + CH_Z] == 0.501                                # capped
    assert np.all(s1[S_GAMMA:S_GAMMA + 6] > gam - 1e-15)             # never decreases
    # the next step uses the updated gain
    _, _, info2 = ctrl.step(0.3 + 2 * DTC, obs, s1)
    np.testing.assert_array_equal(info2[I_GAMMA:I_GAMMA + 6], s1[S_GAMMA:S_GAMMA + 6])


def test_first_step_uses_gamma0_in_every_channel():
    ctrl = make(law="integral", gamma0=0.5)
    obs = random_obs(np.random.default_rng(1))
    _, _, info = ctrl.step(0.3, obs, ctrl.init())
    np.testing.assert_array_equal(info[I_GAMMA:I_GAMMA + 6], 0.5)


def _sliding_rates(ctrl, obs, t, om, state=None):
    """s and ds/dt of the z, psi, phi, theta channels when the controller's U
    drives the reduced model.  The attitude reference is the command filter's
    state (value, rate) with the acceleration the filter applies in this step."""
    state0 = ctrl.init() if state is None else state
    u, state1, info = ctrl.step(t, obs, state0, om)
    x = np.zeros(NX)
    x[:12] = obs
    x[W1:W1 + 4] = [0.0, om, 0.0, 0.0] if om >= 0 else [-om, 0.0, 0.0, 0.0]
    f = reduced_dynamics(t, x, u, P)
    phr, dphr, thr, dthr = attitude_ref(info)
    if state is None:      # first step: the filter starts at rest on the desired angle
        assert dphr == 0.0 and dthr == 0.0
    else:
        np.testing.assert_array_equal([phr, dphr, thr, dthr], state[S_FILT:S_FILT + 4])
    ddphr = (state1[S_FILT + 1] - dphr) / DTC
    ddthr = (state1[S_FILT + 3] - dthr) / DTC
    g = gains()
    lam = dict(zip(("phi", "theta", "psi", "z"), g.vector("lam")[:4]))
    chans = {
        # channel: (r, dr, ddr, y, dy, ddy)
        CH_Z: (1.0, 0.0, 0.0, obs[Z], obs[DZ], f[DZ]),
        CH_PSI: (math.sin(t), math.cos(t), -math.sin(t), obs[PSI], obs[DPSI], f[DPSI]),
        CH_PHI: (phr, dphr, ddphr, obs[PHI], obs[DPHI], f[DPHI]),
        CH_THETA: (thr, dthr, ddthr, obs[THETA], obs[DTHETA], f[DTHETA]),
    }
    names = {CH_Z: "z", CH_PSI: "psi", CH_PHI: "phi", CH_THETA: "theta"}
    out = {}
    for k, (r, dr, ddr, y, dy, ddy) in chans.items():
        s = lam[names[k]] * (r - y) + (dr - dy)
        sdot = lam[names[k]] * (dr - dy) + (ddr - ddy)
        assert info[I_S + k] == pytest.approx(s, rel=1e-12, abs=1e-12)
        out[k] = (s, sdot, info[I_GAMMA + k])
    return out, u, info


@pytest.mark.parametrize("start", ["first-step", "running"])
@pytest.mark.parametrize("name,law,switching", [
    ("asmc", "proportional", "tanh"), ("asmc", "integral", "tanh"),
    ("smc", "fixed", "sign"), ("smc", "fixed", "tanh")])
def test_closed_loop_sliding_dynamics(name, law, switching, start):
    """On the reduced model the control law gives ds/dt = -Gamma sw(s/eps) exactly."""
    ctrl = make(name=name, law=law, switching=switching, eps=0.5)
    g = gains(eps=0.5)
    beta, K = g.vector("beta"), g.vector("K")
    gam_state = np.array([0.7, 0.8, 0.9, 1.0, 1.1, 1.2])
    rng = np.random.default_rng(2)
    for _ in range(20):
        obs = random_obs(rng)
        t = rng.uniform(0, 5)
        om = rng.uniform(-200, 200)
        state = None
        if start == "running":
            state = ctrl.init()
            state[S_STARTED] = 1.0
            state[S_MHAT] = P.m          # a started state carries the mass estimate
            state[S_GAMMA:S_GAMMA + 6] = gam_state
            state[S_FILT:S_FILT + 4] = rng.uniform(-0.3, 0.3, 4)
        rates, _, _ = _sliding_rates(ctrl, obs, t, om, state)
        for k, (s, sdot, gam) in rates.items():
            if name == "smc":
                expected_gam = K[k]
            elif law == "proportional":
                expected_gam = abs(s) / beta[k]
            else:
                expected_gam = 0.0 if state is None else gam_state[k]
            assert gam == pytest.approx(expected_gam, rel=1e-12)
            sw = math.tanh(s / 0.5) if switching == "tanh" else math.copysign(1.0, s)
            assert sdot == pytest.approx(-expected_gam * sw, rel=1e-9, abs=1e-9), k


def test_desired_attitude_points_thrust_along_desired_acceleration():
    """Erratum 10: R(phi_d, theta_d, psi) e3 is parallel to (a_x, a_y, g + a_z)."""
    ctrl = make()
    g = gains()
    lam, beta = g.vector("lam"), g.vector("beta")
    rng = np.random.default_rng(3)
    for _ in range(20):
        obs = random_obs(rng)
        t = rng.uniform(0, 5)
        u, _, info = ctrl.step(t, obs, ctrl.init())
        a = []
        for k, (r, dr, ddr, y, dy) in ((CH_X, (math.sin(t), math.cos(t), -math.sin(t),
                                               obs[X], obs[DX])),
                                       (CH_Y, (math.cos(t), -math.sin(t), -math.cos(t),
                                               obs[Y], obs[DY])),
                                       (CH_Z, (1.0, 0.0, 0.0, obs[Z], obs[DZ]))):
            s = lam[k] * (r - y) + (dr - dy)
            a.append(ddr + lam[k] * (dr - dy) + abs(s) / beta[k] * math.tanh(s))
        h = np.array([a[0], a[1], P.g + a[2]])
        phi_d, theta_d = info[0], info[1]
        if max(abs(phi_d), abs(theta_d)) >= 1.2 - 1e-12 or h[2] < 0.1 * P.g:
            continue                                    # clamped: not this check
        e3 = Rotation.from_euler("ZYX", [obs[PSI], theta_d, phi_d]).as_matrix()[:, 2]
        assert np.linalg.norm(np.cross(e3, h / np.linalg.norm(h))) < 1e-12
        # and U1 gives the desired vertical acceleration: cos(phi)cos(theta) U1/m = g + a_z
        tilt = math.cos(obs[PHI]) * math.cos(obs[THETA])
        assert tilt * u[0] / P.m == pytest.approx(P.g + a[2], rel=1e-12)


def test_command_filter_state_is_the_attitude_reference():
    """The filter starts at the desired angle with zero rate, then is passed on."""
    ctrl = make()
    obs = random_obs(np.random.default_rng(4))
    _, s1, info1 = ctrl.step(0.0, obs, ctrl.init())
    # second step: the reference reported is the filter state handed in
    _, s2, info2 = ctrl.step(DTC, obs, s1)
    np.testing.assert_array_equal(attitude_ref(info2), s1[S_FILT:S_FILT + 4])


# ------------------------------------------------------------------ Lyapunov along runs
def lyapunov_violations(s, eps=1.0):
    """Samples k with |s_k| > eps where V = s^2/2 grows beyond the ZOH tolerance."""
    V = 0.5 * s * s
    out = np.abs(s[:-1]) > eps
    grows = V[1:] > V[:-1] * (1 + 1e-9) + 1e-12
    return np.nonzero(out & grows)[0], int(out.sum())


@pytest.mark.parametrize("sets", [[], ["initial.psi=-0.3"]],
                         ids=["thesis-nominal", "yaw-offset"])
def test_lyapunov_altitude_and_yaw(sets):
    """Ideal mode, proportional ASMC: ds/dt = -|s|/beta tanh(s) in z and psi, so
    V = s^2/2 must not grow between samples while |s| > eps."""
    r = simulate(load("thesis-nominal", sets=["duration=3.0", *sets]))[0]
    assert r.status == "finished"
    checked = 0
    for ch in ("z", "psi"):
        s = r.data[f"s_{ch}"].to_numpy()
        bad, n = lyapunov_violations(s)
        checked += n
        assert len(bad) == 0, (ch, r.data["t"].to_numpy()[bad[:5]], s[bad[:5]])
    t = r.data["t"].to_numpy()
    s_z = r.data["s_z"].to_numpy()
    assert s_z[0] == pytest.approx(30.0)          # z starts 1 m below: lam_z * 1
    # near the surface the proportional law gives s' = -s|s|/beta tanh(s) ~ -s^2/beta:
    # 1/s grows linearly at 1/beta (algebraic, not exponential, convergence)
    k2 = int(np.searchsorted(t, 2.0))
    assert 0 < s_z[-1] < s_z[k2] < 0.01
    slope = (1 / s_z[-1] - 1 / s_z[k2]) / (t[-1] - t[k2])
    assert slope == pytest.approx(1 / gains().beta["z"], rel=5e-3)
    assert abs(r.data["s_psi"].to_numpy()[-1]) < 0.01
    assert checked > 40
    if sets:   # with the yaw offset the yaw check is not vacuous
        assert lyapunov_violations(r.data["s_psi"].to_numpy())[1] > 10


# The command filter advances its reference with the acceleration held over the
# control period, as the plant's is; with the rotor gyroscopic term off (Im = 0)
# nothing else changes within a hold and V = s^2/2 must fall at every sample
# outside the boundary layer.  (With Im > 0 the controller's Omega is one
# command old, which leaves a few O(dt) violations: see the test below.)
def test_lyapunov_attitude_channels():
    r = simulate(load("thesis-nominal", sets=["duration=3.0", "params.Im=0.0"]))[0]
    assert r.status == "finished"
    for ch in ("phi", "theta"):
        s = r.data[f"s_{ch}"].to_numpy()
        bad, n = lyapunov_violations(s)
        assert n > 20                        # the check is not vacuous
        assert len(bad) == 0, (ch, len(bad), r.data["t"].to_numpy()[bad[:5]])


def test_lyapunov_attitude_violations_are_discretisation_effects():
    """The phi/theta violations above shrink with the step: a discrete-time effect
    (the continuous-time argument holds), not a sign error in the law."""
    counts = {}
    for dt in (1e-3, 1e-4):
        r = simulate(load("thesis-nominal", sets=["duration=1.0", f"dt={dt}"]))[0]
        assert r.status == "finished"
        worst = 0.0
        for ch in ("phi", "theta"):
            s = r.data[f"s_{ch}"].to_numpy()
            V = 0.5 * s * s
            out = np.abs(s[:-1]) > 1.0
            worst = max(worst, float(np.max(((V[1:] - V[:-1]) / V[:-1])[out])))
        counts[dt] = worst
    # what is left (the controller's Omega is one command old) falls at least
    # linearly with the step: 10x smaller step, > 10x smaller growth
    assert counts[1e-3] > 0.0                 # there is something to shrink
    assert counts[1e-4] < counts[1e-3] / 10, counts


# ------------------------------------------------------------------ light vehicles
def _mass_ctrl(relative=False, scaling=None):
    """The physical-flight ASMC with only mass adaptation (and, if given, the
    mass scaling) on, the thesis gains."""
    return Controller(dict(name="asmc-physical", gains="thesis-table-5.2", options=None,
                           adaptive_law="integral",
                           mass=dict(rate=0.2, relative=relative), mass_scaling=scaling),
                      P, REF, DTC)


def test_relative_mass_rate_scales_the_update_with_the_estimate():
    """m_hat' = gamma_m (m_hat/m) s_z (g + a_z): the additive law's step at
    m_hat = m, twice it at m_hat = 2 m."""
    obs = random_obs(np.random.default_rng(3))
    steps = {}
    for rel in (False, True):
        ctrl = _mass_ctrl(relative=rel)
        _, state, _ = ctrl.step(0.2, obs, ctrl.init())
        for k in (1.0, 2.0):
            st = state.copy()
            st[S_MHAT] = k * P.m
            _, s1, _ = ctrl.step(0.2 + DTC, obs, st)
            steps[rel, k] = s1[S_MHAT] - st[S_MHAT]
    assert steps[False, 1.0] != 0.0
    assert steps[True, 1.0] == pytest.approx(steps[False, 1.0], rel=1e-12)
    assert steps[True, 2.0] == pytest.approx(2.0 * steps[False, 2.0], rel=1e-12)


@pytest.mark.parametrize("ratio", [0.1, 0.5, 0.8, 1.0, 3.0])
def test_mass_scaled_attitude_surface(ratio):
    """With the scaling on, the roll surface is s = sc lam e + de with
    sc^2 = clip(m_hat / (knee m), floor, 1); off, sc = 1."""
    floor, knee = 0.26, 0.9
    sc2 = min(1.0, max(floor, ratio / knee))
    obs = np.zeros(12)
    obs[Z] = 1.0
    s_phi = {}
    for on in (False, True):
        ctrl = _mass_ctrl(scaling=dict(floor=floor, knee=knee) if on else None)
        _, state, info = ctrl.step(0.0, obs, ctrl.init())
        state[S_MHAT] = ratio * P.m
        state[S_FILT:S_FILT + 4] = (0.05, 0.0, 0.0, 0.0)      # phi_ref 0.05, at rest
        _, _, info = ctrl.step(DTC, obs, state)
        s_phi[on] = info[I_S + CH_PHI]
    assert s_phi[False] == pytest.approx(gains().vector("lam")[CH_PHI] * 0.05, rel=1e-12)
    assert s_phi[True] == pytest.approx(math.sqrt(sc2) * s_phi[False], rel=1e-12)


def test_physical_options_preset_and_overrides():
    """asmc-physical flies the ``physical`` option preset; an option set beside
    it wins, ``false`` turns one off, ``options = false`` drops the preset."""
    from quadsmc.control import controller_params
    p = controller_params({"name": "asmc-physical"})
    assert p.liftoff.identify_mass and p.mass.rate == 0.188 and p.antiwindup == "channel"
    q = controller_params({"name": "asmc-physical", "liftoff": False,
                           "mass": {"rate": 0.1}})
    # a nested option's fields over the preset's: the rest of the preset stays
    assert q.liftoff is None and q.mass.rate == 0.1 and q.mass.relative is True
    assert controller_params({"name": "asmc-physical",
                              "liftoff": {"identify_mass": False}}).liftoff.height == 0.03
    assert q.torque_cap == p.torque_cap
    r = controller_params({"name": "asmc-physical", "options": False})
    assert r.liftoff is None and r.mass is None and r.torque_cap is None
    with pytest.raises(ValueError, match="height"):
        controller_params({"name": "asmc", "liftoff": {"identify_mass": True}})
