"""The estimator stage and dob-asmc: the disturbance observer's textbook
property (a first-order response of bandwidth wn to a step disturbance), its
wiring through the scenario, and dob-asmc's wind recovery against the
physical ASMC's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadsmc.control import CONTROLLERS
from quadsmc.errors import QuadsmcError
from quadsmc.estimators import ESTIMATORS, EstimatorContext
from quadsmc.estimators.dob import (DOB_CHANNELS, S_DHAT, WN_DEFAULT, DOBParams,
                                    applied_inputs_mean, estimate_dob, pack)
from quadsmc.model.dynamics import attitude_drift
from quadsmc.params import airframe
from quadsmc.scenarios.build import build_batch, simulate
from quadsmc.scenarios.schema import load, validate
from quadsmc.state import DPHI, DPSI, DTHETA, DZ, PHI, THETA, Z

HOVER = {"x": {"amp": 0.0}, "y": {"amp": 0.0}, "z": {"offset": 1.0}, "psi": {"amp": 0.0}}
STEP = {"phi": 0.5, "theta": -0.4, "psi": 0.3, "z": 1.0}


def first_order(t, t0, d, wn, h):
    """The sampled first-order response of the observer to a step d at t0:
    d (1 - (1 - wn h)^n) after n updates (0 before)."""
    n = np.clip(np.round((np.asarray(t) - t0) / h), 0, None)
    return d * (1.0 - (1.0 - wn * h) ** n)


# --- the observer alone ----------------------------------------------------------------

def test_observer_is_a_first_order_filter_of_the_disturbance():
    """On a plant that is its nominal model (reduced, ideal actuator, sampled
    exactly as the observer assumes: w_k = w_{k-1} + h (a_{k-1} + d)), with
    arbitrary commands and rates, dhat_k - d = (1 - wn h)^k (0 - d) to
    rounding: the response does not depend on the inputs."""
    rng = np.random.default_rng(11)
    model = airframe()
    h = 2e-3
    p = DOBParams(wn={"phi": 10.0, "theta": 20.0, "psi": 40.0, "z": 60.0})
    E = pack(p, EstimatorContext(model=model, dtc=h, rotors=False, ground=False))
    es = np.zeros(ESTIMATORS["dob"].state.size)
    d = np.array([0.7, -1.3, 0.4, 2.0])
    meas = np.zeros(12)
    meas[Z] = 1.0
    meas[[PHI, THETA]] = 0.1, -0.05
    meas[[DPHI, DTHETA, DPSI, DZ]] = rng.uniform(-1, 1, 4)
    u = np.zeros(6)
    dhat = np.zeros(4)
    wn = p.wn_vector()
    for k in range(400):
        estimate_dob(k * h, h, meas, u, E, es, dhat)
        np.testing.assert_allclose(dhat, d * (1.0 - (1.0 - wn * h) ** k), rtol=0, atol=1e-12)
        # the next period: a new command, held; the plant as the observer's model
        u[:4] = rng.uniform(3, 7), *rng.uniform(-0.05, 0.05, 3)
        w = meas[[DPHI, DTHETA, DPSI]]
        u1, u2, u3, u4, Om = applied_inputs_mean(u, E, es.copy(), h)
        f = attitude_drift(*w, Om, model.Ixx, model.Iyy, model.Izz, model.Im)
        acc = (f[0] + u2 / model.Ixx, f[1] + u3 / model.Iyy, f[2] + u4 / model.Izz,
               -model.g + math.cos(meas[PHI]) * math.cos(meas[THETA]) * u1 / model.m)
        for i, slot in enumerate((DPHI, DTHETA, DPSI, DZ)):
            meas[slot] += h * (acc[i] + d[i])


def test_z_estimate_waits_for_liftoff_with_ground_contact():
    h = 2e-3
    E = pack(DOBParams(), EstimatorContext(model=airframe(), dtc=h, rotors=False, ground=True))
    es, dhat = np.zeros(ESTIMATORS["dob"].state.size), np.zeros(4)
    meas, u = np.zeros(12), np.zeros(6)
    for k in range(50):           # on the ground: the contact force is no disturbance
        meas[DZ] = 0.0
        estimate_dob(k * h, h, meas, u, E, es, dhat)
        assert dhat[3] == 0.0
    meas[Z] = 0.031               # airborne: from the next period on
    estimate_dob(50 * h, h, meas, u, E, es, dhat)
    assert dhat[3] == 0.0
    estimate_dob(51 * h, h, meas, u, E, es, dhat)
    assert dhat[3] == pytest.approx(WN_DEFAULT * h * 9.8, rel=1e-12)   # a = -g, no rise
    assert es[S_DHAT + 3] == dhat[3]


def test_bandwidth_limit_is_a_one_line_error():
    with pytest.raises(QuadsmcError, match=r"estimator\.wn\.z = 600: .* must be < 1"):
        load("physical-nominal", sets=['estimator.name="dob"', "estimator.wn={z=600}"])
    with pytest.raises(QuadsmcError, match=r"estimator\.name = 'kalman': unknown; allowed: "
                                           r"none, dob"):
        load("physical-nominal", sets=['estimator.name="kalman"'])
    with pytest.raises(QuadsmcError, match=r"estimator\.wn: .*unknown channel 'x'"):
        load("physical-nominal", sets=['estimator.name="dob"', "estimator.wn={x=3}"])
    with pytest.raises(QuadsmcError, match=r"estimator\.wn = true: must be a number"):
        load("physical-nominal", sets=['estimator.name="dob"', "estimator.wn=true"])


# --- wiring -----------------------------------------------------------------------------

def test_the_controller_names_its_default_estimator():
    with_dob = ("dob-asmc", "asmc-claims")
    assert all(CONTROLLERS[n].estimator == "dob" for n in with_dob)
    assert all(s.estimator == "none" for n, s in CONTROLLERS.items() if n not in with_dob)
    # a controller's estimator defaults apply without a table; a table replaces them
    from quadsmc.control.smc import CLAIMS_DOB
    claims = load("claims-nominal")
    assert claims.estimator is None
    assert claims.estimator_params().wn == CLAIMS_DOB["wn"]
    assert claims.estimator_params().reaction is True
    assert list(load("claims-nominal", sets=["estimator.name=\"dob\""]).estimator_params()
                .wn_vector()) == [20.0] * 4
    b = build_batch(load("physical-nominal"))
    assert b.estimator == "none" and b.E.shape == (1, 0) and b.es0.shape == (1, 0)
    sc = load("physical-nominal", sets=['controller.name="dob-asmc"'])
    b = build_batch(sc)
    assert b.estimator == "dob" and b.E.shape == (1, ESTIMATORS["dob"].params.size)
    assert b.es0.shape == (1, ESTIMATORS["dob"].state.size)
    # the [estimator] table wins; a table without a name is the controller's default's
    assert load("physical-nominal", sets=['controller.name="dob-asmc"',
                                          'estimator.name="none"']).estimator_spec().name == "none"
    sc = load("physical-nominal", sets=['controller.name="dob-asmc"', "estimator.wn=30"])
    assert sc.estimator_spec().name == "dob" and list(sc.estimator_params().wn_vector()) == [30] * 4
    assert validate({"estimator": "dob"}).estimator_spec().name == "dob"
    # the nominal model follows the scenario: rotors, allocation, lag, plant, ground
    from quadsmc.estimators import dob
    E = build_batch(sc).E[0]
    assert E[dob.E_ROTORS] == 1.0 and E[dob.E_TAU] == 0.02 and E[dob.E_BODY] == 1.0
    assert E[dob.E_LIFT] == 0.03 and E[dob.E_ALLOC] == 2.0
    assert E[dob.E_MASS_SLOT] == 6 + CONTROLLERS["dob-asmc"].info.columns().index("m_hat")


def test_resolved_scenario_keeps_the_estimator():
    import tomllib

    from quadsmc.scenarios.schema import scenario_toml
    sc = load("dob-asmc-nominal", sets=["estimator.wn={psi=12.0}"])
    back = validate(tomllib.loads(scenario_toml(sc)))
    assert back == sc and back.estimator_params().wn_vector()[2] == 12.0


# --- closed loop ------------------------------------------------------------------------

def hover_step(mode: str, t0: float, **extra):
    data = {"mode": mode, "duration": t0 + 1.0, "dt": 1e-3, "log_dt": 1e-3,
            "controller": {"name": "dob-asmc"}, "reference": HOVER,
            "disturbance": {"t0": t0, "t1": 100.0, **STEP}, **extra}
    return simulate(validate(data))[0]


@pytest.mark.slow
def test_estimate_follows_the_first_order_response_ideal():
    """Ideal mode (reduced plant = the observer's model), hover, no
    physical options, control at every plant step: after the step each dhat
    follows d (1 - (1 - wn h)^n) to within 1 % of d, |dhat - d| < 5 % of d
    from 3.5/wn on (e^-3.5 = 3 %), and before the step dhat is ~0."""
    t0, h, wn = 1.0, 1e-3, WN_DEFAULT
    r = hover_step("ideal", t0, initial={"z": 1.0},
                   controller={"name": "dob-asmc", "options": False})
    assert r.status == "finished"
    t = r.data.t.to_numpy()
    for c in DOB_CHANNELS:
        d, est = STEP[c], r.data[f"dhat_{c}"].to_numpy()
        assert np.abs(est[t < t0]).max() < 1e-6 * abs(d), c
        win = (t >= t0) & (t <= t0 + 5.0 / wn)
        assert np.abs(est[win] - first_order(t[win], t0, d, wn, h)).max() < 0.01 * abs(d), c
        after = t >= t0 + 3.5 / wn
        assert np.abs(est[after] - d).max() < 0.05 * abs(d), c
        # not yet at 1/wn: a first-order lag, not an instantaneous estimate
        i1 = np.searchsorted(t, t0 + 1.0 / wn)
        assert abs(est[i1] - d) > 0.3 * abs(d), c


@pytest.mark.slow
def test_estimate_converges_within_its_bandwidth_physical():
    """Physical mode (Newton-Euler plant, rotors, 20 ms motors, 500 Hz, from
    the ground), hover, step at 3 s: |dhat - d| < 5 % of d from 4/wn after
    the step on, and within 6 % of d of the sampled first-order response
    over the first 5/wn.  The rotor reaction torque is off: the observer's
    model leaves it out, so with it on the yaw estimate holds the step plus
    the reaction torque of the rotors' speed changes, not d alone."""
    t0, h, wn = 3.0, 2e-3, WN_DEFAULT
    r = hover_step("physical", t0, reaction_torque=False)
    assert r.status == "finished"
    t = r.data.t.to_numpy()
    for c in DOB_CHANNELS:
        d, est = STEP[c], r.data[f"dhat_{c}"].to_numpy()
        win = (t >= t0) & (t <= t0 + 5.0 / wn)
        assert np.abs(est[win] - first_order(t[win], t0, d, wn, h)).max() < 0.06 * abs(d), c
        after = t >= t0 + 4.0 / wn
        assert np.abs(est[after] - d).max() < 0.05 * abs(d), c


@pytest.mark.slow
def test_wind_recovery_beats_the_physical_asmc():
    """physical-wind (+-1.8 on roll, pitch, yaw, z from 5 s), the first 5 s
    of wind: dob-asmc's worst z, yaw and horizontal errors are under half the
    physical ASMC's, and its z error is back within 2 mm by 2 s after the
    onset, which the physical ASMC's is not by 3 s.  Measured (20 s flights,
    docs/controllers.md): z peak 0.015 vs 0.048 / 0.035 m, yaw 0.0019 vs
    0.0058 rad, x-y 0.0026 vs 0.0087 / 0.0058 m; back within 2 mm after
    1.5 s vs 5.7 / 3.9 s."""
    def recovered(t, e, thr):
        late = np.flatnonzero(e > thr)
        return t[late[-1]] - 5.0 if late.size else 0.0

    worst = {}
    for name in ("asmc-physical", "dob-asmc"):
        rs = simulate(load("physical-wind", sets=["duration=10.0", f'controller.name="{name}"']))
        for r in rs:
            assert r.status == "finished", (name, r.case)
            w = r.data[r.data.t >= 5.0]
            ez = np.abs(w.z - w.z_ref).to_numpy()
            worst[name, r.case] = (ez.max(), np.abs(w.psi - w.psi_ref).max(),
                                   np.hypot(w.x - w.x_ref, w.y - w.y_ref).max(),
                                   recovered(w.t.to_numpy(), ez, 0.002))
    for case in ("wind+1.8", "wind-1.8"):
        a, b = worst["asmc-physical", case], worst["dob-asmc", case]
        assert all(b[i] < 0.5 * a[i] for i in range(3)), (case, a, b)
        assert b[3] < 2.0 and a[3] > 3.0, (case, a, b)


def test_reaction_torque_in_the_yaw_model_leaves_the_observer_little_to_explain():
    """With ``reaction = true`` the observer's nominal yaw model has the rotors'
    spin-up reaction torque Im dOmega/dt (model/aero.py) of its lagged speeds:
    in a disturbance-free flight whose yaw follows sin t from the ground (the
    physical plant has that torque), the yaw estimate it must explain falls
    to a fraction of the estimate without the term.  The law's own take-off
    (``takeoff = false``): the take-off supervisor logs no estimate while it
    flies (docs/claims-config.md)."""
    def peak(reaction):
        sc = load("claims-nominal", sets=["duration=1.0", 'estimator.name="dob"',
                                          "controller.takeoff=false",
                                          f"estimator.reaction={str(reaction).lower()}"])
        d = simulate(sc)[0].data
        return float(np.abs(d["dhat_psi"].to_numpy()).max())
    with_term, without = peak(True), peak(False)
    assert with_term < 0.3 * without, (with_term, without)
