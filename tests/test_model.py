"""quadsmc.model: the mixer (3.32) and its inverse, equilibria, and the
Newton-Euler model against an independent numpy/scipy formulation."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadsmc.disturbance import NO_DISTURBANCE
from quadsmc.model import (inverse_mixer, mixer, newton_euler_dynamics, observe,
                           reduced_dynamics, rotation_matrix, rotor_speeds)
from quadsmc.model.dynamics import body_rates, euler_rates
from quadsmc.model.rotors import clamped_speed, mix, unmix_squared
from quadsmc.params import airframe
from quadsmc.sim.kernel import rk4_step
from quadsmc.sim.wind import NO_WIND
from quadsmc.sim.actuator import ACT_IDEAL
from quadsmc.state import (DPHI, DPSI, DTHETA, DX, DY, DZ, MODEL_NEWTON_EULER,
                           MODEL_REDUCED, NE_P, NE_PHI, NE_PSI, NE_Q, NE_R, NE_THETA,
                           NE_U, NE_W, NE_X, NE_Z, NX, PHI, PSI, THETA,
                           W1, X, Y, Z, pack)

P = airframe()  # thesis Table 5.1


def mixer_matrix(p):
    """(3.32) as a matrix acting on the squared rotor speeds."""
    b, d, L = p.b, p.d, p.L
    return np.array([[b, b, b, b],
                     [0.0, -b * L, 0.0, b * L],
                     [b * L, 0.0, -b * L, 0.0],
                     [-d, d, -d, d]])


# ------------------------------------------------------------------ mixer (3.32)
def test_mixer_matches_matrix_form_and_omega():
    rng = np.random.default_rng(1)
    M = mixer_matrix(P)
    for _ in range(20):
        w = rng.uniform(0.0, P.w_max, 4)
        out = mixer(w, P)
        np.testing.assert_allclose(out[:4], M @ w**2, rtol=1e-13, atol=1e-15)
        assert out[4] == pytest.approx(-w[0] + w[1] - w[2] + w[3], abs=1e-10)
        # the jitable scalar form is the same function
        np.testing.assert_array_equal(np.array(mix(*w, P.b, P.d, P.L)), out)


def test_inverse_mixer_inverts_mixer_inside_limits():
    rng = np.random.default_rng(2)
    M = mixer_matrix(P)
    for _ in range(50):
        w = rng.uniform(1.0, P.w_max * (1 - 1e-9), 4)
        u = mixer(w, P)[:4]
        np.testing.assert_allclose(inverse_mixer(u, P), w**2, rtol=1e-9)
        np.testing.assert_allclose(inverse_mixer(u, P), np.linalg.solve(M, u), rtol=1e-9)
        np.testing.assert_allclose(rotor_speeds(u, P), w, rtol=1e-9)
        np.testing.assert_allclose(rotor_speeds(u, P, clamp=False), w, rtol=1e-9)
        # and the other way round: mixer(rotor_speeds(u)) == u
        np.testing.assert_allclose(mixer(rotor_speeds(u, P), P)[:4], u, rtol=1e-9,
                                   atol=1e-12 * abs(u[0]))


def test_clamped_speed():
    assert clamped_speed(-1.0, 920.0) == 0.0
    assert clamped_speed(0.0, 920.0) == 0.0
    assert clamped_speed(400.0, 920.0) == pytest.approx(20.0, rel=1e-15)
    assert clamped_speed(2000.0**2, 920.0) == 920.0
    assert clamped_speed(2000.0**2, math.inf) == pytest.approx(2000.0, rel=1e-15)


def test_rotor_speeds_clamp_outside_limits():
    # roll torque far beyond what this thrust allows: w2^2 < 0 -> 0
    u = np.array([P.m * P.g, 2.0, 0.0, 0.0])
    sq = inverse_mixer(u, P)
    assert sq[1] < 0.0 and sq[3] > 0.0
    w = rotor_speeds(u, P)
    assert w[1] == 0.0
    np.testing.assert_allclose(w[[0, 2, 3]], np.sqrt(sq[[0, 2, 3]]), rtol=1e-12)
    # thrust above 4 b w_max^2 (106 N): every rotor at w_max
    u = np.array([200.0, 0.0, 0.0, 0.0])
    assert np.all(inverse_mixer(u, P) > P.w_max**2)
    np.testing.assert_array_equal(rotor_speeds(u, P), np.full(4, P.w_max))
    # without clamping the speed follows the demand
    np.testing.assert_allclose(rotor_speeds(u, P, clamp=False),
                               np.full(4, math.sqrt(200.0 / (4 * P.b))), rtol=1e-12)
    # a mixed case: one rotor above w_max, one below zero
    u = np.array([90.0, -12.0, 0.0, 0.0])
    sq = np.array(unmix_squared(*u, P.b, P.d, P.L))
    w = rotor_speeds(u, P)
    for s, wi in zip(sq, w):
        expected = 0.0 if s <= 0 else min(math.sqrt(s), P.w_max)
        assert wi == pytest.approx(expected, rel=1e-12)
    assert w.min() == 0.0 and w.max() == P.w_max


def test_mixer_signs():
    base = np.full(4, 300.0)
    w = base.copy()
    w[3] += 10.0                        # w4 > w2
    assert mixer(w, P)[1] > 0.0
    assert mixer(w[[0, 3, 2, 1]], P)[1] < 0.0
    w = base.copy()
    w[0] += 10.0                        # w1 > w3
    assert mixer(w, P)[2] > 0.0
    assert mixer(w[[2, 1, 0, 3]], P)[2] < 0.0
    w = np.array([300.0, 310.0, 300.0, 310.0])   # w2 = w4 > w1 = w3
    U = mixer(w, P)
    assert U[3] > 0.0 and U[4] == pytest.approx(20.0)
    assert U[1] == 0.0 and U[2] == 0.0
    # balanced speeds: thrust only
    U = mixer(base, P)
    assert U[0] == pytest.approx(4 * P.b * 300.0**2) and np.all(U[1:4] == 0.0)


# ------------------------------------------------------------------ hover
def test_hover_is_equilibrium_reduced():
    x = pack("reduced", z=1.0, x=0.3, y=-0.2, psi=0.4)
    u = [P.m * P.g, 0.0, 0.0, 0.0]
    np.testing.assert_allclose(reduced_dynamics(0.0, x, u, P), 0.0, atol=1e-12)
    # the same with hover rotor speeds in the rotor slots (Omega = 0)
    x[W1:W1 + 4] = rotor_speeds(u, P)
    np.testing.assert_allclose(reduced_dynamics(0.0, x, u, P), 0.0, atol=1e-12)
    # and not an equilibrium with a different thrust
    assert abs(reduced_dynamics(0.0, x, [1.1 * P.m * P.g, 0, 0, 0], P)[DZ]) > 0.1


def test_hover_is_equilibrium_newton_euler():
    x = pack("newton-euler", z=1.0, x=0.3, y=-0.2, psi=0.4)
    u = [P.m * P.g, 0.0, 0.0, 0.0]
    x[W1:W1 + 4] = rotor_speeds(u, P)
    np.testing.assert_allclose(newton_euler_dynamics(0.0, x, u, P, ground=True), 0.0,
                               atol=1e-12)
    np.testing.assert_allclose(newton_euler_dynamics(0.0, x, u, P, ground=False), 0.0,
                               atol=1e-12)
    assert abs(newton_euler_dynamics(0.0, x, [0.9 * P.m * P.g, 0, 0, 0], P)[NE_W]) > 0.1


# ------------------------------------------------------------------ ground (3.14)
def test_ground_contact_spring_damper():
    m, g, k, c = P.m, P.g, P.ground_k, P.ground_c
    # resting 1 cm inside the ground: pushed up by k * 0.01
    x = pack("newton-euler", z=-0.01)
    f = newton_euler_dynamics(0.0, x, [0, 0, 0, 0], P, ground=True)
    assert f[NE_W] == pytest.approx(-g + k * 0.01 / m, rel=1e-12)
    f = newton_euler_dynamics(0.0, x, [0, 0, 0, 0], P, ground=False)
    assert f[NE_W] == pytest.approx(-g, rel=1e-12)
    # sinking at 0.1 m/s with horizontal motion: damping and friction oppose it
    x = pack("newton-euler", z=-0.01, w=-0.1, u=0.2)
    f = newton_euler_dynamics(0.0, x, [0, 0, 0, 0], P, ground=True)
    assert f[NE_W] == pytest.approx(-g + (k * 0.01 + c * 0.1) / m, rel=1e-12)
    assert f[NE_U] == pytest.approx(-c * 0.2 / m, rel=1e-12)
    # the ground only pushes: leaving fast, no pull
    x = pack("newton-euler", z=-0.001, w=10.0)
    f = newton_euler_dynamics(0.0, x, [0, 0, 0, 0], P, ground=True)
    assert f[NE_W] == pytest.approx(-g, rel=1e-12)
    # the reduced model has the same ground, in world coordinates
    x = pack("reduced", z=-0.01, dz=-0.1)
    f = reduced_dynamics(0.0, x, [0, 0, 0, 0], P, ground=True)
    assert f[DZ] == pytest.approx(-g + (k * 0.01 + c * 0.1) / m, rel=1e-12)


# ------------------------------------------------------------------ independent formulation
def scipy_R(phi, theta, psi):
    return Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()


def random_ne_state(rng, p=P):
    x = np.zeros(NX)
    x[NE_X:NE_Z + 1] = rng.uniform(-2, 2, 3)
    x[NE_Z] = abs(x[NE_Z]) + 0.5          # above the ground
    x[NE_U:NE_W + 1] = rng.uniform(-3, 3, 3)
    x[NE_PHI] = rng.uniform(-1.2, 1.2)
    x[NE_THETA] = rng.uniform(-1.2, 1.2)
    x[NE_PSI] = rng.uniform(-math.pi, math.pi)
    x[NE_P:NE_R + 1] = rng.uniform(-4, 4, 3)
    x[W1:W1 + 4] = rng.uniform(100, p.w_max, 4)
    return x


def test_rotation_matrix_matches_scipy():
    rng = np.random.default_rng(3)
    for _ in range(50):
        phi, theta, psi = rng.uniform(-math.pi, math.pi, 3)
        R = rotation_matrix(phi, theta, psi)
        np.testing.assert_allclose(R, scipy_R(phi, theta, psi), atol=1e-14)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("Im", [6e-5, 0.0])
def test_newton_euler_against_vector_formulation(Im):
    p = airframe(Ixx=7.1e-3, Iyy=8.3e-3, Izz=1.3e-2, Im=Im)
    I = np.diag([p.Ixx, p.Iyy, p.Izz])
    rng = np.random.default_rng(4)
    for _ in range(50):
        x = random_ne_state(rng, p)
        U = np.array([rng.uniform(0, 20), *rng.uniform(-0.5, 0.5, 3)])
        dist = rng.uniform(-2, 2, 4)
        f = newton_euler_dynamics(0.0, x, U, p, dist=dist, ground=True)
        phi, theta, psi = x[NE_PHI:NE_PSI + 1]
        R = scipy_R(phi, theta, psi)
        v = x[NE_U:NE_W + 1]
        om = x[NE_P:NE_R + 1]
        Om = -x[W1] + x[W1 + 1] - x[W1 + 2] + x[W1 + 3]
        # position: world velocity
        np.testing.assert_allclose(f[NE_X:NE_Z + 1], R @ v, rtol=1e-12, atol=1e-12)
        # body velocity: -w x v + R^T (gravity + d_z) + thrust / m
        v_dot = (-np.cross(om, v) + R.T @ np.array([0.0, 0.0, -p.g + dist[3]])
                 + np.array([0.0, 0.0, U[0] / p.m]))
        np.testing.assert_allclose(f[NE_U:NE_W + 1], v_dot, rtol=1e-12, atol=1e-12)
        # Euler angle rates: solve omega = W(phi, theta) eta_dot
        W = np.array([[1.0, 0.0, -math.sin(theta)],
                      [0.0, math.cos(phi), math.sin(phi) * math.cos(theta)],
                      [0.0, -math.sin(phi), math.cos(phi) * math.cos(theta)]])
        np.testing.assert_allclose(f[NE_PHI:NE_PSI + 1], np.linalg.solve(W, om),
                                   rtol=1e-10, atol=1e-10)
        # body rates: I^-1 (tau - w x I w + gyroscopic (Im q Om, -Im p Om, 0)) + dist
        gyro = np.array([p.Im * om[1] * Om, -p.Im * om[0] * Om, 0.0])
        om_dot = np.linalg.solve(I, U[1:] - np.cross(om, I @ om) + gyro) + dist[:3]
        np.testing.assert_allclose(f[NE_P:NE_R + 1], om_dot, rtol=1e-11, atol=1e-11)
        # rotor slots belong to the actuator
        assert np.all(f[W1:] == 0.0)


def test_reduced_translation_against_vector_formulation():
    rng = np.random.default_rng(5)
    for _ in range(50):
        x = np.zeros(NX)
        x[:12] = rng.uniform(-1.2, 1.2, 12)
        x[Z] = 1.0 + abs(x[Z])
        U = np.array([rng.uniform(0, 20), *rng.uniform(-0.5, 0.5, 3)])
        f = reduced_dynamics(0.0, x, U, P, dist=[0, 0, 0, 0.7])
        R = scipy_R(x[PHI], x[THETA], x[PSI])
        a = R @ np.array([0.0, 0.0, U[0] / P.m]) + np.array([0.0, 0.0, -P.g + 0.7])
        np.testing.assert_allclose(f[[DX, DY, DZ]], a, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(f[[X, Y, Z]], x[[DX, DY, DZ]], rtol=0, atol=0)
        np.testing.assert_allclose(f[[PHI, THETA, PSI]], x[[DPHI, DTHETA, DPSI]], atol=0)


def test_reduced_rotation_equals_newton_euler_at_level_attitude():
    """At phi = theta = 0 the Euler rates are the body rates, and the reduced
    model's angular accelerations (3.26-3.28) must equal Euler's equations."""
    p = airframe(Ixx=7.1e-3, Iyy=8.3e-3, Izz=1.3e-2)
    rng = np.random.default_rng(6)
    for _ in range(20):
        rates = rng.uniform(-4, 4, 3)
        w = rng.uniform(100, 900, 4)
        U = [5.0, *rng.uniform(-0.5, 0.5, 3)]
        psi = rng.uniform(-3, 3)
        xr = pack("reduced", psi=psi, dphi=rates[0], dtheta=rates[1], dpsi=rates[2], z=1)
        xn = pack("newton-euler", psi=psi, p=rates[0], q=rates[1], r=rates[2], z=1)
        xr[W1:], xn[W1:] = w, w
        np.testing.assert_allclose(observe("newton-euler", xn)[[DPHI, DTHETA, DPSI]], rates,
                                   rtol=1e-14)
        fr = reduced_dynamics(0.0, xr, U, p)
        fn = newton_euler_dynamics(0.0, xn, U, p)
        np.testing.assert_allclose(fr[[DPHI, DTHETA, DPSI]], fn[[NE_P, NE_Q, NE_R]],
                                   rtol=1e-12, atol=1e-12)


def test_observe_newton_euler():
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = random_ne_state(rng)
        obs = observe("newton-euler", x)
        phi, theta, psi = x[NE_PHI:NE_PSI + 1]
        R = scipy_R(phi, theta, psi)
        f = newton_euler_dynamics(0.0, x, [0, 0, 0, 0], P)
        np.testing.assert_allclose(obs[[X, Y, Z]], x[NE_X:NE_Z + 1], atol=0)
        np.testing.assert_allclose(obs[[DX, DY, DZ]], R @ x[NE_U:NE_W + 1], rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(obs[[PHI, THETA, PSI]], [phi, theta, psi], atol=0)
        np.testing.assert_allclose(obs[[DPHI, DTHETA, DPSI]], f[NE_PHI:NE_PSI + 1],
                                   rtol=1e-12, atol=1e-12)
    # the reduced model's observation is its own state
    x = np.arange(NX, dtype=float)
    np.testing.assert_array_equal(observe("reduced", x), x[:12])


# ------------------------------------------------------------------ reduced vs Newton-Euler
def _integrate(model, x0, U, p, t_end, dt):
    x = np.array(x0, dtype=float)
    P_ = p.to_array()
    D = NO_DISTURBANCE.to_array()
    cmd = np.array(U, dtype=float)
    ks = [np.zeros(NX) for _ in range(5)]
    for k in range(int(round(t_end / dt))):
        rk4_step(model, ACT_IDEAL, x, cmd, P_, k * dt, dt, D, False, False, False, *NO_WIND, *ks)
    return x


def _reduced_vs_ne(scale):
    p = P
    U = [p.m * p.g, scale * 6e-5, -scale * 4e-5, scale * 1e-4]
    w = rotor_speeds(U, p)                  # gyroscopic term with realistic Omega
    xr = pack("reduced", z=1.0)
    xn = pack("newton-euler", z=1.0)
    xr[W1:], xn[W1:] = w, w
    fr = _integrate(MODEL_REDUCED, xr, U, p, 0.5, 1e-3)
    fn = observe("newton-euler", _integrate(MODEL_NEWTON_EULER, xn, U, p, 0.5, 1e-3))
    return fr[:12], fn


def test_reduced_and_newton_euler_agree_for_small_angles():
    r1, n1 = _reduced_vs_ne(1.0)
    # angles of order 1e-3 rad after 0.5 s: the inputs did something
    assert 5e-4 < np.max(np.abs(r1[[PHI, THETA, PSI]])) < 5e-3
    rel = np.linalg.norm(r1 - n1) / np.linalg.norm(r1)
    ang = [PHI, DPHI, THETA, DTHETA, PSI, DPSI]
    rel_ang = np.linalg.norm(r1[ang] - n1[ang]) / np.linalg.norm(r1[ang])
    assert rel < 2e-5          # z = 1 dominates the norm
    assert rel_ang < 1e-2      # second order in angles ~1e-3
    # the difference is second order: doubling the inputs doubles the
    # relative difference of the attitude states (quadruples the absolute)
    r2, n2 = _reduced_vs_ne(2.0)
    rel_ang2 = np.linalg.norm(r2[ang] - n2[ang]) / np.linalg.norm(r2[ang])
    assert 1.6 < rel_ang2 / rel_ang < 2.4


def test_body_rates_invert_the_euler_rate_kinematics():
    """model.dynamics.body_rates is the inverse of (3.22) (euler_rates), away
    from theta = +-pi/2 where (3.22) is singular; and two cases by hand."""
    rng = np.random.default_rng(3)
    for _ in range(500):
        phi = rng.uniform(-math.pi, math.pi)
        theta = rng.uniform(-1.5, 1.5)
        p, q, r = rng.uniform(-5.0, 5.0, 3)
        dphi, dtheta, dpsi = euler_rates(phi, theta, p, q, r)
        got = body_rates(phi, theta, dphi, dtheta, dpsi)
        np.testing.assert_allclose(got, (p, q, r), rtol=0, atol=1e-9 * (1 + abs(dpsi)))
    for _ in range(200):                     # moderate angles: to 1e-11
        phi, theta = rng.uniform(-1.2, 1.2, 2)
        p, q, r = rng.uniform(-5, 5, 3)
        back = body_rates(phi, theta, *euler_rates(phi, theta, p, q, r))
        np.testing.assert_allclose(back, (p, q, r), rtol=0, atol=1e-11)
    # level: the body rates are the Euler-angle rates
    assert body_rates(0.0, 0.0, 0.1, 0.2, 0.3) == pytest.approx((0.1, 0.2, 0.3))
    # nose straight up (theta = pi/2): a yaw rate is a body roll rate of the other sign
    assert body_rates(0.0, math.pi / 2, 0.0, 0.0, 1.0) == pytest.approx((-1.0, 0.0, 0.0),
                                                                          abs=1e-15)
