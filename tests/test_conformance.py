"""The controller contract, checked for every registered controller with no
per-controller code: a new controller's one registry line puts it here."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import compiled_vs_plain, random_obs
from quadsmc.columns import trajectory_columns
from quadsmc.control import CONTROLLERS, Controller
from quadsmc.control.base import N_OUT
from quadsmc.params import airframe
from quadsmc.reference import Reference
from quadsmc.scenarios.build import build_batch
from quadsmc.scenarios.schema import validate
from quadsmc.sim.layout import COMMON_COLUMNS
from quadsmc.sim.runner import run_batch_full

SPECS = list(CONTROLLERS.values())
IDS = [s.name for s in SPECS]
CLOSED = [s for s in SPECS if s.closed_loop]
HOVER = {"x": {"amp": 0.0}, "y": {"amp": 0.0}, "z": {"offset": 1.0}, "psi": {"amp": 0.0}}
MILD = {"x": {"amp": 0.2, "freq": 1.0}, "y": {"amp": 0.2, "freq": 1.0, "phase": 1.5707963},
        "z": {"offset": 1.0}, "psi": {"amp": 0.2, "freq": 1.0}}


def scenario(spec, **extra):
    data = {"duration": 0.3, "dt": 1e-3, "controller": {"name": spec.name},
            "initial": {"z": 1.0}, "reference": MILD, **extra}
    return validate(data)


@pytest.mark.parametrize("mode", ["ideal", "physical"])
@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_compiled_equals_plain_python(spec, mode):
    b = build_batch(scenario(spec, mode=mode, sensor={"noise": [1e-3, 1e-3, 1e-3, 1e-3]}))
    a, r, _ = compiled_vs_plain(b)
    for fa, fr in ((a.x, r.x), (a.cs, r.cs), (a.ss, r.ss), (a.es, r.es)):
        assert np.max(np.abs(fa - fr) / np.maximum(1.0, np.abs(fr)), initial=0.0) < 1e-9


@pytest.mark.parametrize("spec", CLOSED, ids=[s.name for s in CLOSED])
def test_hover_is_an_equilibrium(spec):
    """At the hover reference, at rest, in ideal mode: within 1e-6 m for 5 s."""
    b = build_batch(scenario(spec, duration=5.0, reference=HOVER, log_dt=0.01))
    run = run_batch_full(b)
    assert run.status[0] == 0
    n = run.n_valid[0]
    assert n == 501
    cols = b.columns
    pos = run.log[0, :n][:, [cols.index(c) for c in ("x", "y", "z")]]
    dev = np.abs(pos - np.array([0.0, 0.0, 1.0]))
    assert dev.max() < 1e-6, dev.max()


@pytest.mark.parametrize("mode", ["ideal", "physical"])
@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_two_half_flights_equal_one_flight(spec, mode):
    """Every state goes in and comes out: flying 0.2 s and then the next 0.2 s
    from where it stopped gives the 0.4 s flight, bit for bit (the estimator
    stage's state too: the controller's default estimator runs)."""
    sc = scenario(spec, mode=mode, duration=0.4, sensor={"noise": [1e-3, 1e-3, 1e-3, 1e-3],
                                                         "delay": 2})
    full = build_batch(sc)
    one = run_batch_full(full)
    half = build_batch(scenario(spec, mode=mode, duration=0.2,
                                sensor={"noise": [1e-3, 1e-3, 1e-3, 1e-3], "delay": 2}))
    first = run_batch_full(half)
    assert first.status[0] == 0            # the split falls inside the valid flight
    second = run_batch_full(half.resume(first, full.n_steps - half.n_steps))
    k = half.n_steps
    assert second.status[0] == one.status[0]
    assert second.n_valid[0] == one.n_valid[0] - k
    np.testing.assert_array_equal(first.log[0, :k + 1], one.log[0, :k + 1])
    np.testing.assert_array_equal(second.log[0, :second.n_valid[0]],
                                  one.log[0, k:one.n_valid[0]])
    for a, b in ((second.x, one.x), (second.cs, one.cs), (second.ss, one.ss),
                 (second.es, one.es), (second.hold, one.hold), (second.ws, one.ws)):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_info_columns_match_the_declared_names(spec):
    b = build_batch(scenario(spec))
    assert b.columns == COMMON_COLUMNS + spec.info.columns()
    # every column has a unit and a meaning (columns.json, docs/outputs.md)
    doc = trajectory_columns(b.columns)
    assert list(doc) == list(b.columns) and all(v["unit"] and v["meaning"] for v in doc.values())
    assert len(set(b.columns)) == len(b.columns)
    run = run_batch_full(b)
    assert run.log.shape[2] == len(b.columns)
    assert run.cs.shape[1] == spec.state.size and b.C.shape[1] == spec.params.size
    ctrl = Controller({"name": spec.name}, airframe(), Reference(), 1e-3)
    _, state, info = ctrl.step(0.0, np.zeros(12), ctrl.init())
    assert len(info) == len(ctrl.info_columns()) == N_OUT - 4 + spec.info.size
    assert state.shape == (spec.state.size,)


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_outputs_finite_on_random_admissible_states(spec):
    rng = np.random.default_rng(7)
    ctrl = Controller({"name": spec.name}, airframe(), Reference(), 2e-3)
    state = ctrl.init()
    for k in range(200):
        obs = random_obs(rng, angle=0.6, yaw=3.0, rate=3.0, pos=2.0, z=3.0, vel=2.0)
        u, state, info = ctrl.step(k * 2e-3, obs, state, Omega=rng.uniform(-50, 50),
                                   sat=bool(rng.integers(2)))
        assert np.all(np.isfinite(u)) and np.all(np.isfinite(info)), k
        assert np.all(np.isfinite(state)), k
