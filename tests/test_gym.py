"""quadsmc.gym: the single env passes gymnasium's checker, the vector env has
the right spaces, shapes, dtypes, seeding and autoreset; the physics behind the
actions is right (hover speed holds, no thrust falls at g); the expert flies.
The thrust_rates action mode: the same checks, and the body-rate loop's
textbook properties (a commanded rate is tracked with the loop's time
constants, zero rates at m g hover, a thrust gives z'' = T/m - g through the
motor lag, the gyroscopic feed-forward decouples the axes)."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import quadsmc.gym as qg
from quadsmc.control.rates import K_RATE
from quadsmc.params import (A_B, A_CDX, A_CDY, A_CDZ, A_D, A_G, A_IM, A_IXX, A_IYY, A_IZZ, A_KD,
                            A_KZ, A_M, A_TAU)
from quadsmc.sim.layout import CFG_REACTION
from quadsmc.state import DZ, NE_P, NE_Q, NE_R, NE_U, NE_V, NE_W, X, Y, Z

N = 6
ACTIONS = ("rotor_speeds", "thrust_rates")


def _vec(n=N, **kw):
    return gymnasium.make_vec("quadsmc/Hover-v0", num_envs=n,
                              vectorization_mode="vector_entry_point", **kw)


def _hover_action(env):
    f = env.unwrapped.fleet
    return (2.0 * f.w_hover / f.w_max - 1.0).astype(np.float32)


def test_registered_ids():
    for env_id in ("quadsmc/Hover-v0", "quadsmc/Track-v0"):
        assert env_id in gymnasium.registry


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("action", ACTIONS)
def test_single_env_passes_check_env(action):
    env = gymnasium.make("quadsmc/Hover-v0", action=action)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (12,) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize("action", ACTIONS)
def test_vector_env_spaces_shapes_dtypes(action):
    v = _vec(action=action)
    assert v.num_envs == N
    assert v.single_observation_space.shape == (12,)
    assert v.single_action_space.shape == (4,)
    assert v.observation_space.shape == (N, 12) and v.action_space.shape == (N, 4)
    obs, info = v.reset(seed=1)
    assert obs.shape == (N, 12) and obs.dtype == np.float32
    assert v.observation_space.contains(obs)
    v.action_space.seed(0)
    obs, rew, term, trunc, info = v.step(v.action_space.sample())
    assert obs.shape == (N, 12) and obs.dtype == np.float32
    assert rew.shape == (N,) and np.issubdtype(rew.dtype, np.floating)
    assert term.shape == (N,) and term.dtype == bool
    assert trunc.shape == (N,) and trunc.dtype == bool
    assert v.observation_space.contains(obs)
    assert np.all(np.isfinite(rew))
    assert v.unwrapped.fleet.action == action


def test_vector_env_seeding_determinism():
    def roll(seed):
        v = _vec()
        obs0, _ = v.reset(seed=seed)
        v.action_space.seed(seed)
        out = [obs0]
        for _ in range(10):
            out.append(v.step(v.action_space.sample())[0])
        return np.array(out)
    a, b, c = roll(7), roll(7), roll(8)
    assert np.array_equal(a, b)
    assert not np.array_equal(a[0], c[0])          # another seed, other initial states
    # every vehicle its own perturbation
    assert len(np.unique(a[0][:, X])) == N


def test_vehicles_are_independent_and_match_the_single_env():
    """Vehicle i of the vector env flies exactly what one env flies from its state."""
    v = _vec()
    obs, _ = v.reset(seed=3)
    s = gymnasium.make("quadsmc/Hover-v0").unwrapped
    s.reset(seed=0)
    i = 4
    s.fleet.x[0] = v.unwrapped.fleet.x[i]
    rng = np.random.default_rng(5)
    acts = rng.uniform(-0.2, 0.2, size=(20, N, 4)).astype(np.float32) + _hover_action(v)[:, None]
    for a in acts:
        ov = v.step(a)[0]
        os_ = s.step(a[i])[0]
    assert np.array_equal(ov[i], os_)


def test_hover_speed_holds_and_no_thrust_falls_at_g():
    v = _vec(init_noise=0.0)
    obs0, _ = v.reset(seed=0)
    hover = np.tile(_hover_action(v)[:, None], (1, 4))
    for _ in range(50):                        # 0.1 s at 500 Hz
        obs = v.step(hover)[0]
    assert np.allclose(obs[:, [X, Y, Z]], obs0[:, [X, Y, Z]], atol=1e-5)
    f = v.unwrapped.fleet
    v.reset(seed=0)
    # all rotors commanded off: the 20 ms motor lag decays, then free fall (dz -> -g t)
    for _ in range(100):                       # 0.2 s
        obs, rew, term, trunc, _ = v.step(-np.ones((N, 4), dtype=np.float32))
    t = 100 * f.dt_step
    g = f.P[0, qg.A_G]
    assert np.all(obs[:, DZ] < 0)
    # lost thrust: between free fall from t = 0 and from t = 20 ms (the motor lag's decay)
    assert np.all(-obs[:, DZ] <= g * t + 1e-6) and np.all(-obs[:, DZ] >= g * (t - 0.05))
    assert np.all(rew < 0)


def test_termination_autoreset_and_truncation():
    v = _vec(n=2, episode_s=0.1)        # 50 steps
    v.reset(seed=0)
    off = -np.ones((2, 4), dtype=np.float32)
    hover = np.tile(_hover_action(v)[:, None], (1, 4))
    # vehicle 0 falls from 1 m to the ground (terminated), vehicle 1 hovers (truncated)
    ended = {}
    for k in range(60):
        a = np.stack([off[0], hover[1]])
        obs, rew, term, trunc, info = v.step(a)
        for i in range(2):
            if (term[i] or trunc[i]) and i not in ended:
                ended[i] = (k, bool(term[i]), bool(trunc[i]))
                if i == 1:
                    break
        if 1 in ended:
            break
    assert ended[1] == (49, False, True)       # the time limit: truncated, not terminated
    # 1 m of free fall takes ~0.45 s > 0.1 s: vehicle 0 is truncated too at the limit
    assert ended[0][2] is True
    # next step: both are reset (reward 0, not done) with a new first observation
    obs, rew, term, trunc, info = v.step(hover)
    assert np.all(rew == 0.0) and not term.any() and not trunc.any()
    assert np.allclose(obs[:, Z], 1.0, atol=0.11)
    assert np.all(v.unwrapped.fleet.steps == 0)


def test_ground_contact_terminates():
    v = _vec(n=1, episode_s=2.0)
    v.reset(seed=0)
    for k in range(1000):
        obs, rew, term, trunc, _ = v.step(-np.ones((1, 4), dtype=np.float32))
        if term[0]:
            break
    assert term[0] and k < 999
    assert obs[0, Z] <= 1e-3
    assert rew[0] < -qg.Fleet.WEIGHTS["crash"] + 1e-9


def test_sensor_noise_option():
    clean = _vec(n=2, init_noise=0.0)
    noisy = _vec(n=2, init_noise=0.0, scenario="physical-noise", sensor_noise=True)
    o1, _ = clean.reset(seed=0)
    o2, _ = noisy.reset(seed=0)
    std = np.asarray(noisy.unwrapped.fleet.sc.sensor.noise)
    assert std.any()
    assert not np.array_equal(o1, o2)
    assert np.all(np.abs(o2[:, Z] - o1[:, Z]) < 6 * std[2] + 1e-12)


def test_expert_policy_flies_and_random_policy_does_not():
    env = gymnasium.make("quadsmc/Hover-v0", episode_s=1.0)
    pol = qg.expert_policy(env, "asmc-physical")
    obs, _ = env.reset(seed=2)
    e0 = None
    for k in range(500):
        a = pol(obs)
        assert env.action_space.contains(a)
        obs, rew, term, trunc, info = env.step(a)
        e0 = info["position_error"] if e0 is None else e0
        assert not term
    assert trunc and info["position_error"] < 0.1
    # the vector env and a random policy (the smoke run): it leaves the hover
    v = _vec(n=4, episode_s=1.0)
    v.reset(seed=0)
    v.action_space.seed(0)
    worst = 0.0
    n_term = 0
    for _ in range(500):
        obs, rew, term, trunc, info = v.step(v.action_space.sample())
        worst = max(worst, float(np.max(info["position_error"])))
        n_term += int(term.sum())
    assert n_term > 0 or worst > 0.5


def test_expert_policy_rejects_other_envs():
    with pytest.raises(qg.QuadsmcError, match="quadsmc.gym"):
        qg.expert_policy(gymnasium.make("CartPole-v1"), "pd")


def test_bad_options_are_one_line_errors():
    with pytest.raises(qg.QuadsmcError, match="task"):
        qg.Fleet(1, task="loop")
    with pytest.raises(qg.QuadsmcError, match="num_envs"):
        qg.Fleet(0)
    with pytest.raises(qg.QuadsmcError, match="episode_s"):
        qg.Fleet(1, episode_s=0.0)


# --- thrust_rates: collective thrust and body rates ---------------------------

def _rates(n=1, **kw):
    v = _vec(n=n, action="thrust_rates", init_noise=0.0, **kw)
    v.reset(seed=0)
    return v, v.unwrapped.fleet


def _fly(v, f, cmd, steps):
    """Fly the command (n, 4) = (T [N], p, q, r [rad/s]) for ``steps`` env
    steps; the plant states after each (steps, n, 16)."""
    a = f.action_of(cmd)
    xs = []
    for _ in range(steps):
        v.step(a)
        xs.append(f.x.copy())
    return np.array(xs)


def test_thrust_rates_action_mapping():
    """a_0 = -1..1 -> T = 0..T_max = 4 b w_max^2; a_1..3 -> +-rate_max; the
    hover action is T = m g at zero rates."""
    _, f = _rates(n=2, rate_max=(2.0, 3.0, 1.0))
    P = f.P[0]
    t_max = 4.0 * P[A_B] * f.w_max[0] ** 2
    assert f.t_max[0] == pytest.approx(t_max, rel=1e-12)
    c = f.command(np.array([[-1, -1, 1, 0.5], [1, 0.25, -0.5, -2]], dtype=np.float32))
    np.testing.assert_allclose(c, [[0.0, -2.0, 3.0, 0.5], [t_max, 0.5, -1.5, -1.0]],
                               rtol=1e-12)
    np.testing.assert_allclose(f.command(f.action_of(c)), c, rtol=1e-6, atol=1e-6)
    hover = f.command(np.array([[f.a_hover[0], 0.0, 0.0, 0.0]] * 2))
    np.testing.assert_allclose(hover[:, 0], P[A_M] * P[A_G], rtol=1e-12)
    assert np.all(hover[:, 1:] == 0.0)


def test_zero_rates_at_mg_hovers():
    """T = m g, p = q = r = 0 from hover: velocity and rates stay ~0 for 1 s."""
    v, f = _rates()
    xs = _fly(v, f, [[f.t_hover[0], 0.0, 0.0, 0.0]], 500)      # 1 s at 500 Hz
    vel = xs[:, 0, [NE_U, NE_V, NE_W]]
    rates = xs[:, 0, [NE_P, NE_Q, NE_R]]
    # the float32 action carries T to ~1e-7 relative: < 1e-5 m/s after 1 s
    assert np.abs(vel).max() < 1e-5, np.abs(vel).max()
    assert np.abs(rates).max() < 1e-9


def _rate_step_response(t, k, tau, c):
    """Unit step response of the linearised rate loop about hover: torque
    J k (w_d - w) through the first-order motor lag tau, plus (yaw, with the
    spin-up reaction torque) c = Im / (2 d w_h) times the torque's rate:
    w / w_d = k (1 + c s) / (tau s^2 + (1 + k c) s + k)."""
    from scipy.signal import lti
    num = [k * c, k] if c else [k]
    return lti(num, [tau, 1.0 + k * c, k]).step(T=np.concatenate([[0.0], t]))[1][1:]


def _slowest_time_constant(k, tau, c):
    """1 / the smallest decay rate of the poles of tau s^2 + (1 + k c) s + k [s]."""
    return 1.0 / min(-np.roots([tau, 1.0 + k * c, k]).real)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_commanded_body_rate_is_tracked(axis):
    """From hover, a constant body rate on one axis: each axis is the loop
    w' = k (w_d - w) (1/k = 50 ms) behind the 20 ms motor lag; on yaw the
    rotors' spin-up reaction torque Im dOmega/dt (on in physical mode) adds
    c = Im / (2 d w_h) = 0.2 s of torque rate, which slows the loop to a
    dominant time constant of ~0.25 s.  The response follows that linear
    model, and after 5 time constants (1/k + tau on roll and pitch, whose
    poles are a damped pair decaying at 1/(2 tau); the slow pole on yaw) the
    measured rate is within 2 % of the command, the other axes ~0."""
    v, f = _rates()
    P = f.P[0]
    k, tau = K_RATE[axis], P[A_TAU]
    assert tau == pytest.approx(0.02) and f.cfg[0, CFG_REACTION] == 1
    c = P[A_IM] / (2.0 * P[A_D] * f.w_hover[0]) if axis == 2 else 0.0
    t_slow = _slowest_time_constant(k, tau, c)
    assert t_slow == pytest.approx(2 * tau if axis < 2 else 0.246, rel=0.02)
    t_slow = max(t_slow, 1.0 / k + tau)
    wd = (1.0, 1.0, 0.3)[axis]                       # yaw: within its weak authority
    cmd = np.zeros((1, 4))
    cmd[0, 0], cmd[0, 1 + axis] = f.t_hover[0], wd
    n = round(5 * t_slow / f.dt_step)
    xs = _fly(v, f, cmd, n)
    w = xs[:, 0, [NE_P, NE_Q, NE_R]]
    assert abs(w[-1, axis] - wd) < 0.02 * wd, w[-1]
    others = [j for j in range(3) if j != axis]
    assert np.abs(w[:, others]).max() < 0.01 * wd
    t = f.dt_step * np.arange(1, n + 1)
    err = np.abs(w[:, axis] / wd - _rate_step_response(t, k, tau, c))
    # within 2 % of the linear model once its fast pole (yaw: 4 ms, two control
    # periods, where the zero-order hold shows) has passed; 10 % before
    assert err[t >= 0.02].max() < 0.02 and err.max() < 0.1, (err[t >= 0.02].max(), err.max())
    # not instantaneous: after one loop time constant 1/k it is short of the command
    assert w[round(1.0 / k / f.dt_step) - 1, axis] < 0.9 * wd


def test_gyroscopic_feed_forward_decouples_the_axes():
    """Roll and yaw at once: the rigid-body coupling (Izz - Ixx) p r / Iyy would
    drive q to (Izz - Ixx) p r / (Iyy k) at steady state without the w x J w
    term; with it q stays well below that."""
    v, f = _rates()
    p_d, r_d = 0.5, 0.3
    xs = _fly(v, f, [[f.t_hover[0], p_d, 0.0, r_d]], 450)      # 0.9 s
    w = xs[:, 0, [NE_P, NE_Q, NE_R]]
    P = f.P[0]
    coupled = (P[A_IZZ] - P[A_IXX]) * p_d * r_d / (P[A_IYY] * K_RATE[1])
    assert coupled > 0.005
    assert abs(w[-1, 0] - p_d) < 0.02 * p_d and abs(w[-1, 2] - r_d) < 0.02 * r_d
    assert np.abs(w[-50:, 1]).max() < 0.05 * coupled


def test_thrust_at_level_attitude_gives_the_vertical_acceleration():
    """T from hover at zero rates: the rotors follow their first-order lag from
    w_h to w_c = sqrt(T / 4b), so the thrust is 4 b w(t)^2 and the climb rate
    dz(t) = 4b/m [w_c^2 t + 2 w_c D tau (1 - e^-t/tau) + D^2 tau/2 (1 - e^-2t/tau)]
    - g t (D = w_h - w_c); once the lag has settled, z'' = T/m - g."""
    v, f = _rates()
    P = f.P[0]
    assert P[[A_CDX, A_CDY, A_CDZ, A_KD, A_KZ]].max() == 0.0     # no drag in this airframe
    m, g, b, tau = P[A_M], P[A_G], P[A_B], P[A_TAU]
    T = 1.5 * m * g
    a0 = f.action_of([[T, 0.0, 0.0, 0.0]])
    T = f.command(a0)[0, 0]                              # what the float32 action commands
    steps = 200                                          # 0.4 s = 20 motor time constants
    dz = []
    for _ in range(steps):
        obs = v.step(a0)[0]
        dz.append(float(f.obs[0, DZ]))
    t = f.dt_step * np.arange(1, steps + 1)
    wc, wh = math.sqrt(T / (4 * b)), f.w_hover[0]
    D = wh - wc
    ana = 4 * b / m * (wc * wc * t + 2 * wc * D * tau * (1 - np.exp(-t / tau))
                       + D * D * tau / 2 * (1 - np.exp(-2 * t / tau))) - g * t
    np.testing.assert_allclose(dz, ana, rtol=1e-5, atol=1e-7)
    acc = (dz[-1] - dz[-51]) / (50 * f.dt_step)          # the last 0.1 s
    assert acc == pytest.approx(T / m - g, rel=1e-4)
    assert obs[0, DZ] > 0


@pytest.mark.parametrize("action", ACTIONS)
def test_random_policy_smoke_run(action):
    """64 vehicles, 300 steps of uniform random actions: finite rewards, and
    episodes end and restart (autoreset)."""
    v = _vec(n=64, action=action, episode_s=0.2)
    v.reset(seed=0)
    v.action_space.seed(0)
    f = v.unwrapped.fleet
    ended = restarted = 0
    done = np.zeros(64, dtype=bool)
    for _ in range(300):
        obs, rew, term, trunc, _ = v.step(v.action_space.sample())
        assert np.all(np.isfinite(rew)) and np.all(np.isfinite(obs))
        restarted += int((done & (f.steps == 0)).sum())
        done = term | trunc
        ended += int(done.sum())
    assert ended >= 64 and restarted >= 64


def test_thrust_rates_options_are_one_line_errors():
    with pytest.raises(qg.QuadsmcError, match="action"):
        qg.Fleet(1, action="torques")
    for bad in (0.0, -1.0, 25.0, (1.0, 2.0), float("nan"), "fast"):
        with pytest.raises(qg.QuadsmcError, match=r"rate_max .*\(0, 20\]"):
            qg.Fleet(1, action="thrust_rates", rate_max=bad)
    with pytest.raises(qg.QuadsmcError, match="k_rate"):
        qg.Fleet(1, action="thrust_rates", k_rate=(20.0, -1.0, 20.0))
    env = gymnasium.make("quadsmc/Hover-v0", action="thrust_rates")
    with pytest.raises(qg.QuadsmcError, match="thrust_rates"):
        qg.expert_policy(env, "pd")
    # the controller's own table: thrust >= 0 or "hover"
    from quadsmc.control.rates import RatesParams
    assert RatesParams(thrust=3.0).thrust == 3.0 and RatesParams().thrust == "hover"
    for bad in (-1.0, float("inf")):
        with pytest.raises(ValueError, match="finite thrust >= 0"):
            RatesParams(thrust=bad)
