"""Property-based tests (hypothesis).

* The loader: random TOML trees and random ``--set`` strings into
  ``validate``/``apply_overrides``/``load`` give a Scenario or a QuadsmcError,
  never another exception; the command line (typer's CliRunner) exits 0 or 2,
  an error being one line.
* The models: for random admissible airframes and states, hover is an
  equilibrium of both models; in free rotation (no torque, no rotor
  imbalance) the world-frame angular momentum R I omega is conserved, and
  with no thrust the world acceleration is gravity alone; for random gains
  the ideal-mode closed loop started at hover stays there exactly.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadsmc.errors import QuadsmcError
from quadsmc.scenarios.schema import Scenario, _read, apply_overrides, load, validate

KEYS = ["name", "mode", "duration", "dt", "seed", "ground", "saturate", "control_rate",
        "log_dt", "params", "controller", "reference", "disturbance", "envelope", "metrics",
        "cases", "initial", "m", "Ixx", "preset", "lam", "z", "phi", "plant", "t0", "t1",
        "max_pos", "max_tracking_error", "t_from", "band", "adaptive_law", "offset", "amp",
        "", "..", "x.y"]
SCALARS = (st.booleans() | st.integers(-10, 10 ** 6) | st.floats(allow_nan=True)
           | st.text(max_size=8) | st.sampled_from(["ideal", "physical", "asmc", "tanh",
                                                     "integral", "thesis-table-5.1"]))
TREES = st.recursive(SCALARS, lambda kids: st.lists(kids, max_size=3)
                     | st.dictionaries(st.sampled_from(KEYS), kids, max_size=4),
                     max_leaves=12)
SET_KEYS = ["params.m", "params..m", ".m", "m.", "duration", "dt", "controller.lam.z",
            "controller.name", "disturbance.phi", "envelope.max_pos", "cases", "mode",
            "reference.z.offset", "initial.z", "ground", "seed", "controller", "params",
            "metrics.t_from", "x", "controller.model.m", "controller.noise"]
NUMERIC_KEYS = {"params.m", "duration", "dt", "controller.lam.z", "disturbance.phi",
                "envelope.max_pos", "reference.z.offset", "initial.z", "seed", "metrics.t_from",
                "controller.model.m"}
SET_VALUES = ["true", "false", "1", "-1", "0", "1e308", "nan", "inf", '"a"', "[1, 2]",
              "{ z = 1 }", "", "=", "0.6", "asmc", '"tanh"', "[[x]]", "1.5e-3", "{", "'"]


def _ok_or_user_error(fn):
    try:
        return fn()
    except QuadsmcError as err:
        assert "\n" not in str(err), str(err)
        return None


@settings(max_examples=100, deadline=None)
@given(st.dictionaries(st.sampled_from(KEYS), TREES, max_size=6))
def test_random_toml_trees_validate_or_fail_in_one_line(tree):
    sc = _ok_or_user_error(lambda: validate(tree))
    assert sc is None or isinstance(sc, Scenario)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(SET_KEYS), st.sampled_from(SET_VALUES)
                          | st.text(max_size=6)), max_size=4))
def test_random_sets_load_or_fail_in_one_line(pairs):
    sets = [f"{k}={v}" for k, v in pairs]
    sc = _ok_or_user_error(lambda: load("thesis-nominal", sets=sets))
    if sc is not None:
        # a loaded scenario holds what was set, with its real types: a boolean
        # (or an empty key segment) given to a number never loads
        last = dict(pairs)
        for k, v in last.items():
            assert not (k in NUMERIC_KEYS and v in ("true", "false")), (k, v)
            assert not any(seg == "" for seg in k.split(".")), k
        assert isinstance(sc.duration, float) and not isinstance(sc.seed, bool)
        assert sc.dt <= sc.duration
        n = sc.duration / sc.dt
        assert abs(round(n) - n) < 1e-6 * n


@settings(max_examples=150, deadline=None)
@given(st.text(max_size=20))
def test_random_set_strings_apply_or_fail_in_one_line(item):
    data, _ = _read("thesis-mass")
    _ok_or_user_error(lambda: validate(apply_overrides(data, [item])))


@settings(max_examples=8, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.sampled_from(SET_KEYS), st.sampled_from(SET_VALUES)),
                min_size=1, max_size=2))
def test_cli_exits_0_or_2_with_one_line(tmp_path, pairs):
    from typer.testing import CliRunner

    from quadsmc.cli import app
    args = ["run", "thesis-nominal"]
    for k, v in pairs:
        args += ["--set", f"{k}={v}"]
    # short and light whatever was set before (later --set wins)
    args += ["--set", "duration=0.01", "--set", "dt=0.001", "--set", "log_dt=0.005",
             "--out", str(tmp_path / "D")]
    res = CliRunner().invoke(app, args)
    assert res.exit_code in (0, 2), (args, res.exit_code, res.output, res.exception)
    assert "Traceback" not in res.output
    if res.exit_code == 2:
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error:"), res.stderr


# --- the models ---------------------------------------------------------------------------

def _airframe(m, ixx, iyy, izz):
    from quadsmc.params import airframe
    return airframe(m=m, Ixx=ixx, Iyy=iyy, Izz=izz)


POS = st.floats(-50, 50)
ANGLE = st.floats(-math.pi, math.pi)
MASS = st.floats(0.05, 10.0)
INERTIA = st.floats(1e-4, 0.1)


@settings(max_examples=100, deadline=None)
@given(MASS, INERTIA, INERTIA, INERTIA, POS, POS, st.floats(0.1, 50), ANGLE)
def test_hover_is_an_equilibrium_of_both_models(m, ixx, iyy, izz, x, y, z, psi):
    from quadsmc.model import newton_euler_dynamics, reduced_dynamics, rotor_speeds
    from quadsmc.state import W1, pack
    p = _airframe(m, ixx, iyy, izz)
    u = [p.m * p.g, 0.0, 0.0, 0.0]
    xr = pack("reduced", x=x, y=y, z=z, psi=psi)
    np.testing.assert_allclose(reduced_dynamics(0.0, xr, u, p), 0.0, atol=1e-9)
    xn = pack("newton-euler", x=x, y=y, z=z, psi=psi)
    xn[W1:W1 + 4] = rotor_speeds(u, p)
    np.testing.assert_allclose(newton_euler_dynamics(0.0, xn, u, p, ground=False), 0.0,
                               atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(INERTIA, INERTIA, INERTIA, st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), ANGLE,
       st.tuples(*[st.floats(-5, 5)] * 3), st.floats(0, 900))
def test_free_rotation_conserves_angular_momentum(ixx, iyy, izz, phi, theta, psi, om, w):
    from quadsmc.model import newton_euler_dynamics, rotation_matrix
    from quadsmc.state import NE_P, NE_PHI, NE_PSI, NE_R, NE_THETA, NE_U, NE_W, W1, pack
    p = _airframe(0.5, ixx, iyy, izz)
    x = pack("newton-euler", z=10.0)
    x[NE_PHI], x[NE_THETA], x[NE_PSI] = phi, theta, psi
    x[NE_P:NE_R + 1] = om
    x[W1:W1 + 4] = w                    # equal rotor speeds: Omega = 0, no gyroscopic torque
    f = newton_euler_dynamics(0.0, x, [0.0, 0.0, 0.0, 0.0], p, ground=False)
    R = rotation_matrix(phi, theta, psi)
    I = np.diag([p.Ixx, p.Iyy, p.Izz])
    omega = np.asarray(om, dtype=float)
    # d/dt (R I omega) = R (omega x I omega + I omega_dot)
    dL = R @ (np.cross(omega, I @ omega) + I @ f[NE_P:NE_R + 1])
    scale = max(1.0, float(np.abs(I @ omega).max() * np.abs(omega).max()))
    np.testing.assert_allclose(dL, 0.0, atol=1e-10 * scale)
    # no thrust: the world acceleration is gravity, whatever the rotation
    v = x[NE_U:NE_W + 1]
    a_world = R @ (f[NE_U:NE_W + 1] + np.cross(omega, v))
    np.testing.assert_allclose(a_world, [0.0, 0.0, -p.g], atol=1e-9)


GAIN = st.floats(0.5, 100.0)
BETA = st.floats(0.01, 10.0)


@settings(max_examples=15, deadline=None)
@given(st.tuples(*[GAIN] * 6), st.tuples(*[BETA] * 6), st.floats(0.1, 5.0),
       st.sampled_from(["proportional", "integral"]))
def test_any_gains_hold_an_exact_hover(lam, beta, m, law):
    """Ideal mode, started at hover on a constant reference: whatever the
    gains and adaptive law, the closed loop stays at the equilibrium (zero
    error, U1 = m g), i.e. the controller's equivalent control is the model's
    hover thrust."""
    from quadsmc.scenarios import simulate
    from quadsmc.state import CHANNELS

    def table(v):
        return "{ " + ", ".join(f"{c} = {x!r}" for c, x in zip(CHANNELS, v)) + " }"
    sets = [f"reference.{c}={{ offset = {o} }}" for c, o in
            (("x", 0.0), ("y", 0.0), ("z", 1.0), ("psi", 0.0))]
    sets += ["initial.z=1.0", "duration=0.1", f"params.m={m!r}", f"controller.model.m={m!r}",
             f"controller.lam={table(lam)}", f"controller.beta={table(beta)}",
             f'controller.adaptive_law="{law}"']
    sc = load("thesis-nominal", sets=sets)
    r = simulate(sc)[0]
    d = r.data
    assert r.status == "finished"
    assert np.abs(d[["x", "y", "phi", "theta", "psi", "dx", "dy", "dz"]].to_numpy()).max() \
        < 1e-12
    assert np.abs(d["z"].to_numpy() - 1.0).max() < 1e-12
    af = sc.airframe()
    np.testing.assert_allclose(d["U1"].to_numpy(), af.m * af.g, rtol=1e-12)
