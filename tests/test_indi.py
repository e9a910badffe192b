"""The INDI controller (control/indi.py): its kinematics and actuator-model
helpers, its textbook property (a constant torque disturbance rejected with
no integrator, where the same loop without the increment keeps d / kp), and
the synchronisation of its torque estimate with the torque the actuator
applied.  The flights use the conformance suite's kernel specialisation
(every scenario of one controller shares it)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadsmc.model.dynamics import body_rates
from quadsmc.control import indi
from quadsmc.control.api import controller_params
from quadsmc.errors import QuadsmcError
from quadsmc.params import airframe
from quadsmc.scenarios.build import build_batch
from quadsmc.scenarios.schema import validate
from quadsmc.sim.actuator import ACT_ROTORS, ALLOC_CODES, command_actuator
from quadsmc.sim.runner import run_batch_full

HOVER = {"x": {"amp": 0.0}, "y": {"amp": 0.0}, "z": {"offset": 1.0}, "psi": {"amp": 0.0}}
MILD = {"x": {"amp": 0.2, "freq": 1.0}, "y": {"amp": 0.2, "freq": 1.0, "phase": 1.5707963},
        "z": {"offset": 1.0}, "psi": {"amp": 0.2, "freq": 1.0}}
AF = airframe()
J = {"p": AF.Ixx, "q": AF.Iyy, "r": AF.Izz}


def fly(mode="ideal", reference=HOVER, duration=8.0, controller=None, **extra):
    """(kernel status, {column: values}) of one INDI flight from hover at z = 1."""
    data = {"duration": duration, "dt": 1e-3, "mode": mode,
            "controller": {"name": "indi", **(controller or {})},
            "initial": {"z": 1.0}, "reference": reference, **extra}
    b = build_batch(validate(data))
    run = run_batch_full(b)
    n = run.n_valid[0]
    return int(run.status[0]), {c: run.log[0, :n, i] for i, c in enumerate(b.columns)}


# --- kinematics ---------------------------------------------------------------------

def test_body_accel_is_the_time_derivative_of_body_rates():
    """Along a smooth Euler-angle motion, body_accel equals the central
    difference of body_rates (error O(h^2), h = 1e-5 s)."""
    def eta(t):   # angles, rates, accelerations
        a = (0.5 * math.sin(2 * t), 0.4 * math.cos(3 * t), 1.0 + 0.8 * math.sin(t))
        da = (math.cos(2 * t), -1.2 * math.sin(3 * t), 0.8 * math.cos(t))
        dda = (-2 * math.sin(2 * t), -3.6 * math.cos(3 * t), -0.8 * math.sin(t))
        return a, da, dda
    h = 1e-5
    for t in np.linspace(0.0, 3.0, 13):
        (phi, theta, _), (dphi, dtheta, dpsi), (ddphi, ddtheta, ddpsi) = eta(t)
        got = indi.body_accel(phi, theta, dphi, dtheta, dpsi, ddphi, ddtheta, ddpsi)
        (a1, d1, _), (a0, d0, _) = eta(t + h), eta(t - h)
        num = (np.array(body_rates(a1[0], a1[1], *d1))
               - np.array(body_rates(a0[0], a0[1], *d0))) / (2 * h)
        np.testing.assert_allclose(got, num, rtol=0, atol=1e-6)


# --- actuator model and filter ------------------------------------------------------

def _lag(w0, wc, tau, h, n=20000):
    """The mean of w^2 over h and w(h), w' = (wc - w) / tau, by a fine midpoint sum."""
    t = (np.arange(n) + 0.5) * h / n
    w = wc + (w0 - wc) * np.exp(-t / tau)
    return float(np.mean(w * w)), wc + (w0 - wc) * math.exp(-h / tau)


def test_rotor_and_torque_lag_models_are_exact_over_a_held_period():
    for w0, wc, tau, h in ((0.0, 600.0, 0.02, 2e-3), (900.0, 100.0, 0.02, 2e-3),
                           (300.0, 310.0, 0.005, 1e-3), (500.0, 0.0, 0.03, 4e-3)):
        ms, w1 = indi.rotor_mean_square(w0, wc, tau, h)
        ms_ref, w1_ref = _lag(w0, wc, tau, h)
        assert ms == pytest.approx(ms_ref, rel=1e-7)
        assert w1 == pytest.approx(w1_ref, rel=1e-12)
        # torque model: the mean of a linear lag and its end
        m, a1 = indi.motor_mean(w0, wc, tau, h)
        t = (np.arange(20000) + 0.5) * h / 20000
        assert m == pytest.approx(float(np.mean(wc + (w0 - wc) * np.exp(-t / tau))), rel=1e-7)
        assert a1 == pytest.approx(w1_ref, rel=1e-12)
    # no lag: the command at once
    assert indi.rotor_mean_square(123.0, 456.0, 0.0, 2e-3) == (456.0 ** 2, 456.0)
    assert indi.motor_mean(0.1, -0.2, 0.0, 2e-3) == (-0.2, -0.2)


@pytest.mark.parametrize("alloc", list(ALLOC_CODES))
def test_rotor_model_commands_are_the_actuators(alloc):
    """The rotor model makes of (U1..U4) the rotor-speed commands the
    actuator makes (sim.actuator.command_actuator), for every allocation,
    inside and beyond the rotor limits."""
    P = AF.to_array()
    rng = np.random.default_rng(11)
    code = ALLOC_CODES[alloc]
    for _ in range(300):
        u = np.array([rng.uniform(0.0, 120.0), *rng.uniform(-4.0, 4.0, 2), rng.uniform(-1.5, 1.5)])
        cmd, x = np.zeros(4), np.zeros(16)
        command_actuator(ACT_ROTORS, False, code, u, P, x, cmd)
        got = indi.rotor_commands(*u, AF.b, AF.d, AF.L, AF.w_max, code)
        np.testing.assert_allclose(got, cmd, rtol=1e-12, atol=1e-9)


def test_lowpass_is_the_second_order_filter_it_claims():
    """Unit DC gain, and the step response of x'' = wn^2 (1 - x) - 2 zeta wn x'
    (underdamped, analytic) to O(h)."""
    wn, zeta, h = 50.0, 0.7, 2e-3
    z = np.zeros(2)
    ys = np.array([indi.lowpass(z, 0, 1.0, wn, zeta, h) for _ in range(500)])
    t = h * np.arange(1, 501)
    wd = wn * math.sqrt(1 - zeta ** 2)
    exact = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    assert np.max(np.abs(ys - exact)) < 0.05
    assert ys[-1] == pytest.approx(1.0, abs=1e-9)


# --- the textbook property ----------------------------------------------------------

D = 1.8         # rad/s^2 on the roll, pitch and yaw accelerations, from t = 2 s on
STEP = {"t0": 2.0, "t1": 100.0, "phi": D, "theta": D, "psi": D}


def test_constant_torque_disturbance_is_rejected_without_an_integrator():
    """Ideal mode, hover at z = 1 m, a constant 1.8 rad/s^2 on the roll, pitch
    and yaw accelerations from 2 s.  INDI (no integrator anywhere in its
    state) brings the attitude error back to ~0 and its increment implies
    the disturbance exactly (alpha_hat - tau_hat / J = d); the same loop
    with the increment off (the pd controller's attitude law) keeps the
    analytic steady offset r - y = -d / kp."""
    assert not any("int" in c for c in indi.STATE.columns())
    kp = indi.PRESETS["indi-critical"]["kp"]
    st, L = fly(disturbance=STEP)
    assert st == 0
    w = L["t"] >= 7.0                 # 5 s after the step
    before = (L["t"] > 1.0) & (L["t"] < 2.0)
    for c in ("phi", "theta", "psi"):
        e = L[f"{c}_ref"] - L[c]
        assert np.max(np.abs(e[before])) < 1e-9, c        # hover: no error before the step
        assert np.max(np.abs(e[w])) < 1e-6, (c, np.max(np.abs(e[w])))
    for a in ("p", "q", "r"):
        d_implied = L[f"alpha_hat_{a}"][w] - L[f"tau_hat_{a}"][w] / J[a]
        assert np.max(np.abs(d_implied - D)) < 1e-3, a
    for c in ("x", "y", "z"):
        assert np.max(np.abs(L[c][w] - L[f"{c}_ref"][w])) < 1e-5, c
    # the increment off: a dynamic inversion with no model of the disturbance
    st, L = fly(disturbance=STEP, controller={"incremental": False})
    assert st == 0
    for c in ("phi", "theta", "psi"):
        e = L[f"{c}_ref"][w] - L[c][w]
        assert np.mean(e) == pytest.approx(-D / kp[c], rel=1e-3), c
        assert np.ptp(e) < 1e-3 * D / kp[c], c          # steady, not a transient


# --- synchronisation of the torque estimate -----------------------------------------

LPF = {"wn": 50.0, "zeta": 0.7}


def _filtered(means, h):
    """The controller's low-pass applied to a sequence of period means."""
    z = np.zeros(2)
    return np.array([indi.lowpass(z, 0, m, LPF["wn"], LPF["zeta"], h) for m in means])


def test_torque_estimate_is_the_filtered_applied_torque_in_ideal_mode():
    """Ideal actuator (U applied at once, held over the 1 ms period) and the
    ideal-mode model (torque, no lag): the torque estimate is the applied
    torque of the previous period through the same low-pass as the
    acceleration, to rounding; believing a 20 ms lag the plant does not have
    breaks that."""
    st, L = fly(reference=MILD, duration=3.0)
    assert st == 0
    for a, k in (("p", 2), ("q", 3), ("r", 4)):
        u = L[f"U{k}_applied"]
        ref = _filtered(np.concatenate(([0.0], u[:-1])), 1e-3)   # period k: command of k - 1
        assert np.max(np.abs(L[f"tau_hat_{a}"] - ref)) < 1e-12, a
        assert np.max(np.abs(ref)) > 1e-3, a                     # a flight that moves
    st, L = fly(reference=MILD, duration=3.0, controller={"motor_tau": 0.02})
    u = L["U2_applied"]
    ref = _filtered(np.concatenate(([0.0], u[:-1])), 1e-3)
    assert np.max(np.abs(L["tau_hat_p"] - ref)) > 1e-3


def test_rotor_model_tracks_the_torque_the_rotors_applied():
    """Physical mode (Newton-Euler plant, rotors clamped to [0, w_max],
    airmode, 20 ms motors, 500 Hz control): with the believed motor_tau equal
    to the plant's, the torque estimate equals the torque the rotors applied
    (the mixer of the plant's rotor speeds, logged every 1 ms, averaged over
    each 2 ms period by Simpson's rule), through the same low-pass, to
    1e-6 N m (measured 8e-9, for torques up to 0.04 N m); a believed 10 ms or
    40 ms is off by more than 1e-3 N m."""
    h = 2e-3
    errs = {}
    for tau in (None, 0.01, 0.04):
        st, L = fly(mode="physical", reference=MILD, duration=3.0,
                    controller={} if tau is None else {"motor_tau": tau})
        assert st == 0
        idx = np.arange(0, len(L["t"]), 2)           # the control updates
        for a, k in (("p", 2), ("q", 3), ("r", 4)):
            u = L[f"U{k}_applied"]
            means = [0.0] + [(u[i - 2] + 4 * u[i - 1] + u[i]) / 6.0 for i in idx[1:]]
            err = np.max(np.abs(_filtered(means, h) - L[f"tau_hat_{a}"][idx]))
            errs[tau, a] = err
        assert np.max(np.abs(L["tau_hat_p"])) > 0.01
    for a in ("p", "q", "r"):
        assert errs[None, a] < 1e-6, (a, errs[None, a])
    assert errs[0.01, "p"] > 1e-3 and errs[0.04, "p"] > 1e-3, errs


# --- parameters ---------------------------------------------------------------------

def test_defaults_per_mode_and_bad_values_are_one_line_errors():
    sc = validate({"mode": "physical", "controller": {"name": "indi"}})
    assert sc.controller.actuator_model == "rotors" and sc.controller.thrust_tilt
    C = indi.pack(sc.controller, sc.controller_model())
    assert C[indi.C_MOTOR_TAU] == sc.controller_model().motor_tau == 0.02
    sc = validate({"mode": "ideal", "controller": {"name": "indi"}})
    assert sc.controller.actuator_model == "torque" and sc.controller.motor_tau == 0.0
    assert indi.pack(sc.controller, AF)[indi.C_MOTOR_TAU] == 0.0
    # the table wins over the mode's default
    sc = validate({"mode": "ideal", "controller": {"name": "indi", "motor_tau": 0.03}})
    assert indi.pack(sc.controller, AF)[indi.C_MOTOR_TAU] == 0.03
    for bad, field in (({"lpf_wn": 0.0}, "lpf_wn"), ({"motor_tau": -0.1}, "motor_tau"),
                       ({"allocation": "mixer"}, "allocation"), ({"kp": {"w": 1.0}}, "kp")):
        with pytest.raises(QuadsmcError) as err:
            controller_params({"name": "indi", **bad})
        msg = str(err.value)
        assert "\n" not in msg and field in msg, msg
