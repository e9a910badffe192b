"""The cascaded PID (control/pid.py) and the LQR about hover (control/lqr.py):
kinematics, linearisation, the textbook properties of each law, and their
packaged scenarios.  The flights use the settings of tests/test_conformance.py
(ideal: dt = 1e-3; physical: the packaged scenarios), so they share its
kernel specialisations."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from quadsmc.control import CONTROLLERS, Controller
from quadsmc.control import lqr, pid
from quadsmc.model.dynamics import (body_rates, newton_euler_dynamics, observe,
                                    reduced_dynamics, rotation_matrix)
from quadsmc.params import airframe
from quadsmc.reference import Reference
from quadsmc.scenarios.build import simulate
from quadsmc.scenarios.schema import load, validate
from quadsmc.state import (CH_PHI, CH_Y, CH_Z, DPHI, DPSI, DTHETA, DX, DY, DZ, NE_P, NE_PHI,
                           NE_PSI, NE_Q, NE_R, NE_THETA, NE_U, NE_W, NE_X, NE_Y, NE_Z, NX,
                           PHI, PSI, THETA, W1, X, Y, Z)
from quadsmc.studies.tune import parse_params

HOVER = {"x": {"amp": 0.0}, "y": {"amp": 0.0}, "z": {"offset": 1.0}, "psi": {"amp": 0.0}}
AF = airframe()


def ideal(controller: dict, **extra):
    """An ideal-mode flight (reduced model, no actuator limits) from hover at
    (0, 0, 1), as the conformance suite's."""
    data = {"duration": 20.0, "dt": 1e-3, "controller": controller, "initial": {"z": 1.0},
            "reference": HOVER, "log_dt": 0.01, **extra}
    (r,) = simulate(validate(data))
    assert r.status == "finished"
    return r.data


# --- kinematics -----------------------------------------------------------------------

def test_body_rates_are_those_of_the_rotation_matrix():
    """[omega]_x = R^T dR/dt along a trajectory of ZYX angles, R of (3.23) by a
    central difference: the body rates of the helper, to 1e-8."""
    def angles(t):
        return (0.4 * math.sin(1.3 * t), -0.3 * math.cos(0.7 * t) + 0.1, 2.0 * math.sin(0.5 * t))

    def rates(t):
        return (0.52 * math.cos(1.3 * t), 0.21 * math.sin(0.7 * t), 1.0 * math.cos(0.5 * t))

    h = 1e-6
    for t in np.linspace(0.0, 6.0, 13):
        Rm = rotation_matrix(*angles(t))
        dR = (rotation_matrix(*angles(t + h)) - rotation_matrix(*angles(t - h))) / (2 * h)
        W = Rm.T @ dR
        assert np.max(np.abs(W + W.T)) < 1e-8          # skew-symmetric
        omega = (W[2, 1], W[0, 2], W[1, 0])
        phi, theta, _ = angles(t)
        got = body_rates(phi, theta, *rates(t))
        np.testing.assert_allclose(got, omega, rtol=0, atol=1e-8)


# --- PID: the textbook property of integral action ---------------------------------------

D_STEP = 1.8        # m/s^2 on z, rad/s^2 on roll, from t = 2 s


def _disturbed(ki):
    return ideal({"name": "pid", **({} if ki else {"ki": 0.0})},
                 disturbance={"t0": 2.0, "t1": 1e3, "z": D_STEP, "phi": D_STEP})


def test_pid_integrators_remove_a_constant_disturbance():
    """z and roll step disturbances: with the integrators the steady-state
    errors of z, y, phi and the roll set point go to ~0."""
    d = _disturbed(ki=True)
    end = d[d.t >= 18.0]
    assert (d.z - 1.0).abs().max() > 0.01        # the step does disturb it
    assert (end.z - end.z_ref).abs().max() < 1e-4
    assert (end.y - end.y_ref).abs().max() < 1e-4
    assert end.phi.abs().max() < 1e-5 and end.phi_ref.abs().max() < 1e-5
    # the rate integrator holds the roll disturbance, the z one the z disturbance
    assert end.integ_phi.iloc[-1] == pytest.approx(-D_STEP, rel=1e-3)
    assert end.integ_z.iloc[-1] == pytest.approx(-D_STEP, rel=1e-3)


def test_pid_without_integrators_keeps_the_predicted_offset():
    """ki = 0: the steady state of the cascade.  z: a = kv (kp (r - z)) = -d,
    so z - z_r = d / (kp_z kv_z).  Roll: the rate loop needs alpha = kv_p p_sp =
    -d, the attitude P p_sp = kp_phi phi_d, so phi_d = -d / (kp_phi kv_phi);
    the vehicle stays level (phi = 0: no lateral acceleration), the thrust
    direction asks a_y = -g tan(phi_d), so y_r - y = g tan(-phi_d) / (kp_y kv_y)."""
    d = _disturbed(ki=False)
    end = d[d.t >= 18.0]
    g = pid.PIDParams().gain_vector
    kp, kv = g("kp"), g("kv")
    dz = D_STEP / (kp[CH_Z] * kv[CH_Z])
    phi_d = -D_STEP / (kp[CH_PHI] * kv[CH_PHI])
    ey = AF.g * math.tan(-phi_d) / (kp[CH_Y] * kv[CH_Y])
    assert dz > 0.05 and ey > 0.004
    np.testing.assert_allclose(end.z - end.z_ref, dz, rtol=1e-3)
    np.testing.assert_allclose(end.phi_ref, phi_d, rtol=1e-3)
    np.testing.assert_allclose(end.y_ref - end.y, ey, rtol=1e-3)
    assert end.phi.abs().max() < 1e-5
    assert np.all(end[[c for c in end.columns if c.startswith("integ_")]] == 0.0)


def test_pid_integrators_freeze_while_saturated_and_stay_clamped():
    """Anti-windup: with ``sat`` no integrator moves; without, they move by
    ki e dtc and stop at the clamp."""
    ctrl = Controller({"name": "pid", "i_max": {"phi": 0.7}}, AF,
                      Reference.model_validate(HOVER), 2e-3)
    obs = np.zeros(12)
    obs[Z] = 1.0
    obs[DPHI] = -2.0                       # a roll rate error of +2 rad/s (hover reference)
    s0 = ctrl.init()
    _, s_sat, _ = ctrl.step(0.0, obs, s0, sat=True)
    integ = pid.STATE.slice("integ")
    np.testing.assert_array_equal(s_sat[integ], 0.0)
    _, s_free, _ = ctrl.step(0.0, obs, s0, sat=False)
    assert np.count_nonzero(s_free[integ]) == 1
    ki = pid.PIDParams().gain_vector("ki")
    e_p = 0.0 - (-2.0)                     # p_sp - p: level, at the reference
    assert s_free[integ][CH_PHI] == pytest.approx(ki[CH_PHI] * e_p * 2e-3)
    s = s0
    for k in range(50):
        _, s, _ = ctrl.step(k * 2e-3, obs, s)
    assert s[integ][CH_PHI] == pytest.approx(0.7)


# --- LQR: the linearisation --------------------------------------------------------------

def _u(du):
    return np.array([AF.m * AF.g + du[0], du[1], du[2], du[3]])


def _reduced_rhs(xm, du):
    x = np.zeros(NX)
    x[:12] = xm
    return reduced_dynamics(0.0, x, _u(du), AF)[:12]


def _ne_state(xm):
    """The Newton-Euler state whose observation is ``xm`` (thesis order)."""
    x = np.zeros(NX)
    phi, theta, psi = xm[PHI], xm[THETA], xm[PSI]
    x[NE_PHI], x[NE_THETA], x[NE_PSI] = phi, theta, psi
    x[NE_P], x[NE_Q], x[NE_R] = body_rates(phi, theta, xm[DPHI], xm[DTHETA],
                                                          xm[DPSI])
    x[NE_X], x[NE_Y], x[NE_Z] = xm[X], xm[Y], xm[Z]
    x[NE_U:NE_W + 1] = rotation_matrix(phi, theta, psi).T @ np.array([xm[DX], xm[DY], xm[DZ]])
    return x


def _ne_rhs(xm, du):
    """d/dt of the observation along the Newton-Euler model: the directional
    derivative of observe() along f, by a fourth-order central difference."""
    x = _ne_state(xm)
    f = newton_euler_dynamics(0.0, x, _u(du), AF, ground=False)
    f[W1:] = 0.0
    h = 1e-3
    o = [observe("newton-euler", x + k * h * f) for k in (-2, -1, 1, 2)]
    return (o[0] - 8 * o[1] + 8 * o[2] - o[3]) / (12 * h)


def _jacobian(rhs, psi0, h):
    x0 = np.zeros(12)
    x0[Z], x0[PSI] = 1.0, psi0
    A = np.zeros((12, 12))
    B = np.zeros((12, 4))
    for j in range(12):
        dx = np.zeros(12)
        dx[j] = h
        A[:, j] = (rhs(x0 + dx, np.zeros(4)) - rhs(x0 - dx, np.zeros(4))) / (2 * h)
    for j in range(4):
        du = np.zeros(4)
        du[j] = h
        B[:, j] = (rhs(x0, du) - rhs(x0, -du)) / (2 * h)
    return A, B


@pytest.mark.parametrize("psi0", [0.0, 0.7])
@pytest.mark.parametrize("model", ["reduced", "newton-euler"])
def test_hover_jacobian_equals_finite_differences_of_the_dynamics(model, psi0):
    """The analytic A, B equal central differences of the project's own
    dynamics (the reduced model directly; the Newton-Euler model through the
    observation) to 1e-6, at yaw 0 and 0.7 rad."""
    rhs, h = (_reduced_rhs, 1e-6) if model == "reduced" else (_ne_rhs, 1e-5)
    A_fd, B_fd = _jacobian(rhs, psi0, h)
    A, B = lqr.hover_jacobian(AF, psi0)
    assert np.max(np.abs(A_fd - A)) < 1e-6
    assert np.max(np.abs(B_fd - B)) < 1e-6
    assert np.count_nonzero(A) == (8 if psi0 == 0.0 else 10) and np.count_nonzero(B) == 4


def test_the_heading_frame_makes_one_gain_serve_every_yaw():
    """A(psi0) in heading-frame coordinates (x, dx, y, dy turned by -psi0) is A(0)."""
    psi0 = 0.9
    T = np.eye(12)
    c, s = math.cos(psi0), math.sin(psi0)
    for p_, q_ in ((X, Y), (DX, DY)):
        T[p_, p_], T[p_, q_], T[q_, p_], T[q_, q_] = c, s, -s, c
    A0, B0 = lqr.hover_jacobian(AF)
    A, B = lqr.hover_jacobian(AF, psi0)
    np.testing.assert_allclose(T @ A @ np.linalg.inv(T), A0, atol=1e-12)
    np.testing.assert_allclose(T @ B, B0, atol=1e-12)


# --- LQR: closed loop ---------------------------------------------------------------------

@pytest.mark.parametrize("integral", [True, False])
def test_lqr_poles_equal_python_control_feedback(integral):
    """eig(A - B K) of the packed gain = the poles of python-control's
    feedback(ss(A, B, I, 0), K); all in the left half plane."""
    p = lqr.LQRParams(integral=integral)
    C = lqr.pack(p, AF)
    K = C[lqr.PARAMS.slice("k")].reshape(4, lqr.N_XA)
    n = lqr.N_XA if integral else lqr.N_X
    assert np.all(K[:, n:] == 0.0)
    A, B = lqr.augment(*lqr.hover_jacobian(AF))
    A, B, K = A[:n, :n], B[:n], K[:, :n]
    ours = np.linalg.eigvals(A - B @ K)
    cl = control.feedback(control.ss(A, B, np.eye(n), np.zeros((n, 4))), K)
    theirs = cl.poles()
    key = lambda z: (round(z.real, 6), round(z.imag, 6))      # noqa: E731
    np.testing.assert_allclose(sorted(ours, key=key), sorted(theirs, key=key),
                               rtol=1e-8, atol=1e-10)
    assert ours.real.max() < -0.1


DTC = 2e-3          # 500 Hz control, the physical scenarios' rate


def _linear_step(K, e0, n):
    """The linear closed loop sampled at the control instants: the plant
    discretised with the zero-order hold of the control period
    (control.c2d), the integrals advanced as the controller does
    (xi += dtc e_pos), u = -K [e; xi]; its initial response (python-control)."""
    A, B = lqr.hover_jacobian(AF)
    sysd = control.c2d(control.ss(A, B, np.eye(12), np.zeros((12, 4))), DTC, "zoh")
    Aa = np.zeros((16, 16))
    Ba = np.zeros((16, 4))
    Aa[:12, :12], Ba[:12] = sysd.A, sysd.B
    Aa[12:, 12:] = np.eye(4)
    for i, j in ((12, X), (13, Y), (14, Z), (15, PSI)):
        Aa[i, j] = DTC
    cl = control.ss(Aa - Ba @ K, np.zeros((16, 1)), np.eye(16), np.zeros((16, 1)), dt=DTC)
    x0 = np.zeros(16)
    x0[:12] = e0
    resp = control.initial_response(cl, T=np.arange(n) * DTC, X0=x0)
    return resp.states


@pytest.mark.parametrize("channel, size", [("z", 0.01), ("x", 0.01), ("psi", 0.01)])
def test_small_steps_of_the_nonlinear_kernel_match_the_linear_closed_loop(channel, size):
    """A 1 cm z or x step, a 0.01 rad yaw step: the nonlinear kernel (ideal
    mode, reduced model, 500 Hz control) follows the discrete linear closed
    loop within 2 % of the step at every control instant."""
    ref = {k: dict(v) for k, v in HOVER.items()}
    ref[channel]["offset"] = ref[channel].get("offset", 0.0) + size
    data = {"duration": 4.0, "dt": 1e-3, "control_rate": 500.0,
            "controller": {"name": "lqr"}, "initial": {"z": 1.0}, "reference": ref,
            "log_dt": DTC}
    (r,) = simulate(validate(data))
    assert r.status == "finished"
    d = r.data
    K = lqr.lqr_gain(lqr.LQRParams(), AF)
    e0 = np.zeros(12)
    slot = {"z": Z, "x": X, "psi": PSI}[channel]
    e0[slot] = -size
    states = _linear_step(K, e0, len(d))
    for col, s in (("z", Z), ("x", X), ("y", Y), ("psi", PSI), ("phi", PHI), ("theta", THETA)):
        # the error state: position and yaw relative to the reference, the tilt itself
        nl = d[col].to_numpy() - (0.0 if col in ("phi", "theta") else d[col + "_ref"].to_numpy())
        err = np.max(np.abs(nl - states[s]))
        assert err < 0.02 * size, (col, err)
    main = d[channel].to_numpy() - d[channel + "_ref"].to_numpy()
    assert main[0] == pytest.approx(-size) and abs(main[-1]) < 0.1 * size   # the step was made


# --- both: declarations and the packaged scenarios -----------------------------------------

@pytest.mark.parametrize("name", ["pid", "lqr"])
def test_tunable_groups_name_gain_slots(name):
    spec = CONTROLLERS[name]
    params = parse_params("", spec)
    assert [p.name for p in params] == list(spec.tunable)
    C = spec.pack(spec.params_model(), AF)
    for p in params:
        assert all(C[s] > 0 for s in p.slots), p.name


@pytest.mark.parametrize("name", ["pid", "lqr"])
def test_info_columns_are_documented_in_outputs_md(name):
    """Each info column with its unit and meaning, as columns.json has it."""
    from pathlib import Path

    from quadsmc.columns import trajectory_columns
    from quadsmc.sim.layout import COMMON_COLUMNS
    text = (Path(__file__).parent.parent / "docs" / "outputs.md").read_text()
    doc = trajectory_columns(COMMON_COLUMNS + CONTROLLERS[name].info.columns())
    for c in CONTROLLERS[name].info.columns():
        assert f"| `{c}` | {doc[c]['unit']} | {doc[c]['meaning']} |" in text, c


def test_physical_mode_defaults_bound_the_thrust():
    sc = validate({"mode": "physical", "controller": {"name": "pid"}})
    assert sc.controller.thrust_tilt is True
    assert validate({"controller": {"name": "pid"}}).controller.thrust_tilt is False


@pytest.mark.slow
@pytest.mark.parametrize("scenario, bounds", [
    # measured (docs/controllers.md): pid 0.013, 0.019, 0.0027, 0.0039;
    # lqr 0.0025, 0.0034, 0.0011, 0.0009 (x, y, z [m], psi [rad] after 4 s),
    # before the rotor reaction torque; with it (on in physical mode) lqr's
    # yaw error is 0.0024 rad
    ("pid-nominal", (0.03, 0.04, 0.006, 0.008)),
    ("lqr-nominal", (0.006, 0.007, 0.003, 0.005)),
])
def test_packaged_scenario_flies_from_the_ground(scenario, bounds):
    (r,) = simulate(load(scenario))
    assert r.status == "finished" and r.t_end == pytest.approx(20.0)
    w = r.data[r.data.t >= 4.0]
    for c, b in zip(("x", "y", "z", "psi"), bounds):
        assert (w[c] - w[c + "_ref"]).abs().max() < b, c
