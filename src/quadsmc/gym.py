"""Gymnasium environments on the compiled kernel: one vehicle, or N at once.

``import quadsmc.gym`` registers

``quadsmc/Hover-v0``
    hold a fixed point (0, 0, 1 m, yaw 0) from a perturbed hover;
``quadsmc/Track-v0``
    follow the scenario's reference (physical-nominal: x = sin t,
    y = cos t, z = 1, psi = sin t) from its initial state;

each as a single-vehicle :class:`QuadEnv` (``gymnasium.make``) and as a
:class:`QuadVectorEnv` of N vehicles stepped together by the batched kernel
(``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``).

Two action modes (option ``action``):

``"rotor_speeds"`` (default)
    the action sets the four rotor speeds of the open-loop controller
    (section 3.8, ``control/openloop.py``) in each vehicle's parameter row;
    they reach the plant with the ``clamp`` allocation (the inverse mixer
    returns the commanded speeds);
``"thrust_rates"``
    the action sets a collective thrust and body rates (T, p_d, q_d, r_d) in
    the parameter row of the body-rate loop (``control/rates.py``): every
    control period, inside the kernel, U = (T, J k_rate (w_d - w) + w x J w
    + rotor gyroscopic term), w the body rates from the measured Euler rates
    by the ZYX kinematics, then the scenario's allocation (physical
    scenarios: ``airmode``, rotors clamped to [0, w_max]).

One call of the kernel (``sim.kernel.run_kernel``) then advances every
vehicle by one control period (``ctrl_every`` RK4 steps of ``dt``; 2 ms at
physical mode's 500 Hz), the rotor speeds reaching the plant through the
scenario's actuator (physical mode: 20 ms motor lag).  Every vehicle
keeps its own episode clock: the kernel runs from plant step 0 each call and
the disturbance's time window is shifted by the vehicle's episode time, so a
step wind hits each vehicle at its own episode's t0..t1.

Observation (12, float32): the thesis-order observation (3.34)
``[phi, dphi, theta, dtheta, psi, dpsi, z, dz, x, dx, y, dy]`` of the true
state, plus (``sensor_noise=True``) Gaussian noise of the scenario's
``[sensor] noise`` stds (angle, rate, position, velocity) drawn from the
environment's seeded generator.  Action (4, float32) in [-1, 1]:
rotor_speeds: ``w_i = (a_i + 1) / 2 w_max``; thrust_rates: ``T = (a_0 + 1) / 2
T_max`` with T_max = 4 b w_max^2 (the mixer's thrust row times w_max^2) and
``(p, q, r)_d = (a_1, a_2, a_3) rate_max`` (option ``rate_max``, default 3
rad/s per axis, allowed (0, 20] rad/s).  Reward, termination, truncation: see
``docs/gym.md``.

Gymnasium: Towers et al. (2024), "Gymnasium: a standard interface for
reinforcement learning environments".  The expert (:func:`expert_policy`)
is any registered quadsmc controller, e.g. the physical ASMC
(docs/physical-asmc.md), for behaviour cloning (Pomerleau 1991).
"""

from __future__ import annotations

import math

import gymnasium
import numba
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from .control.base import N_OUT
from .control.openloop import C_W, PARAMS as OPENLOOP_PARAMS
from .control.rates import C_CMD, C_K, K_RATE, PARAMS as RATES_PARAMS, RatesParams
from .control.registry import KERNEL_INDEX, control_step, get
from .disturbance import D_T0, D_T1
from .errors import QuadsmcError, one_line
from .estimators import ESTIMATOR_INDEX, ESTIMATORS
from .jit import JIT_OPTIONS
from .model.dynamics import observe_into
from .params import A_B, A_G, A_M, A_MIX, A_WMAX, N_AIRFRAME
from .reference import REF_PSI, REF_X, REF_Y, REF_Z, Reference, Sinusoid, ref_eval
from .sim.actuator import ACT_ROTORS, ALLOC_CLAMP, H_OUT, command_actuator
from .sim.kernel import simulate_batch
from .sim.layout import CFG_ALLOC, CFG_MODEL, FINISHED, columns
from .sim.sensor import STATE as SENSOR_STATE
from .sim.wind import STATE as WIND_STATE, WIND_GUST, WIND_STEP, WP_MODEL
from .state import DZ, MODEL_REDUCED, NE_X, NE_Y, NE_Z, PHI, PSI, THETA, W1, X, Y, Z

TASKS = ("hover", "track")
#: action modes: rotor speeds (the open loop), collective thrust and body rates
ACTIONS = ("rotor_speeds", "thrust_rates")
ACT_SPEEDS, ACT_RATES = 0, 1
RATE_MAX = 3.0           # default body-rate limit of thrust_rates [rad/s]
RATE_MAX_LIMIT = 20.0    # the largest allowed [rad/s]
OBS_SIZE = 12
OBS_BOUND = 1e6        # observations are clipped to +-OBS_BOUND (a diverged state: 0)


@numba.njit(cache=True, **JIT_OPTIONS)
def _observe_all(model, x, R, t, obs, ref):
    """Per vehicle: the thesis-order observation of ``x[i]`` and the reference
    (x, y, z, psi) at its episode time ``t[i]``."""
    for i in range(x.shape[0]):
        observe_into(model[i], x[i], obs[i])
        ref[i, 0] = ref_eval(R[i], REF_X, t[i])[0]
        ref[i, 1] = ref_eval(R[i], REF_Y, t[i])[0]
        ref[i, 2] = ref_eval(R[i], REF_Z, t[i])[0]
        ref[i, 3] = ref_eval(R[i], REF_PSI, t[i])[0]


@numba.njit(cache=True, **JIT_OPTIONS)
def _before_step(action, mode, col, top, C, D, D0, t):
    """Actions (clipped to [-1, 1]) -> the commands in the controller's rows
    from column ``col``: rotor speeds (a + 1) / 2 w_max (``mode`` ACT_SPEEDS),
    or thrust (a_0 + 1) / 2 T_max and body rates a_j rate_max (ACT_RATES), with
    ``top[i]`` = (w_max x 4) or (T_max, rate_max x 3); each vehicle's
    disturbance window shifted to its episode clock.  Returns the clipped
    actions (float64)."""
    n = C.shape[0]
    a = np.empty((n, 4))
    for i in range(n):
        for k in range(4):
            v = min(max(float(action[i, k]), -1.0), 1.0)
            a[i, k] = v
            if mode == ACT_SPEEDS or k == 0:
                C[i, col + k] = 0.5 * (v + 1.0) * top[i, k]
            else:
                C[i, col + k] = v * top[i, k]
        D[i, D_T0] = D0[i, D_T0] - t[i]
        D[i, D_T1] = D0[i, D_T1] - t[i]
    return a


@numba.njit(cache=True, **JIT_OPTIONS)
def _after_step(model, x, R, t, status, steps, max_steps, a, a_hover, wts, max_distance,
                hover, obs, ref, obs32, e_pos, reward, terminated, truncated):
    """Observation, reward, termination and truncation of every vehicle
    (docs/gym.md); wts = (alive, pos, att, effort, crash)."""
    _observe_all(model, x, R, t, obs, ref)
    for i in range(x.shape[0]):
        o = obs[i]
        for k in range(OBS_SIZE):
            v = o[k]
            if not math.isfinite(v):
                v = 0.0 if math.isnan(v) else math.copysign(OBS_BOUND, v)
            obs32[i, k] = min(max(v, -OBS_BOUND), OBS_BOUND)
        ex, ey, ez = o[X] - ref[i, 0], o[Y] - ref[i, 1], o[Z] - ref[i, 2]
        ep = math.sqrt(ex * ex + ey * ey + ez * ez)
        dpsi = (o[PSI] - ref[i, 3] + math.pi) % (2.0 * math.pi) - math.pi
        ea = abs(o[PHI]) + abs(o[THETA]) + abs(dpsi)
        eff = 0.0
        for k in range(4):
            eff += (a[i, k] - a_hover[i, k]) ** 2
        if hover:
            ground = o[Z] <= 0.0 and o[DZ] <= 0.0
        else:
            ground = o[Z] < -0.05
        fin = math.isfinite(ep)
        term = status[i] != FINISHED or not fin or ep > max_distance or ground
        if not fin:
            ep, ea = max_distance, math.pi
        if not math.isfinite(ea):
            ea = math.pi
        e_pos[i] = ep
        terminated[i] = term
        truncated[i] = steps[i] >= max_steps and not term
        reward[i] = (wts[0] - wts[1] * ep - wts[2] * ea - wts[3] * eff
                     - (wts[4] if term else 0.0))


class Fleet:
    """N vehicles of one scenario, stepped a control period at a time.

    Parameters
    ----------
    n : int
        Vehicles (>= 1).
    scenario : str
        A packaged scenario name or a TOML path (default ``physical-nominal``).
    sets : list of str
        ``--set``-style overrides of the scenario (e.g. ``"disturbance.z=-1.8"``).
    task : {"hover", "track"}
        hover: hold ``target`` from a hover perturbed by up to ``init_noise``
        per position axis; track: the scenario's reference from its initial
        state, x and y perturbed by up to ``init_noise``.
    episode_s : float
        Episode length [s] (truncation).
    target : tuple of float
        The hover point (x, y, z) [m].
    init_noise : float
        Half-width of the uniform initial position perturbation [m].
    sensor_noise : bool
        Add the scenario's ``[sensor] noise`` to the observation.
    max_distance : float
        Terminate when the position error exceeds it [m].
    weights : dict
        Reward weights ``pos``, ``att``, ``effort``, ``alive``, ``crash``.
    action : {"rotor_speeds", "thrust_rates"}
        What the action commands: the four rotor speeds, or collective thrust
        and body rates (through the body-rate loop ``control/rates.py``).
    rate_max : float or (float, float, float)
        thrust_rates: the body rates of actions +-1, per axis (p, q, r) or one
        number for all [rad/s], in (0, 20].
    k_rate : float or (float, float, float)
        thrust_rates: the rate loop's gains (p, q, r) [1/s] (> 0; default
        ``control.rates.K_RATE``, 20 1/s).
    """

    WEIGHTS = {"pos": 1.0, "att": 0.1, "effort": 0.01, "alive": 0.0, "crash": 10.0}

    def __init__(self, n: int, scenario: str = "physical-nominal", sets=(), task: str = "hover",
                 episode_s: float = 5.0, target=(0.0, 0.0, 1.0), init_noise: float = 0.1,
                 sensor_noise: bool = False, max_distance: float = 5.0, weights=None,
                 action: str = "rotor_speeds", rate_max=RATE_MAX, k_rate=K_RATE):
        from .scenarios import load
        from .scenarios.build import build_batch
        if int(n) < 1:
            raise QuadsmcError(f"gym: num_envs = {n}: must be >= 1")
        if task not in TASKS:
            raise QuadsmcError(f"gym: task = {task!r}: allowed {', '.join(TASKS)}")
        if not episode_s > 0:
            raise QuadsmcError(f"gym: episode_s = {episode_s}: must be > 0 [s]")
        if not init_noise >= 0:
            raise QuadsmcError(f"gym: init_noise = {init_noise}: must be >= 0 [m]")
        if action not in ACTIONS:
            raise QuadsmcError(f"gym: action = {action!r}: allowed {', '.join(ACTIONS)}")
        try:
            rmax = np.broadcast_to(np.asarray(rate_max, dtype=np.float64), (3,)).copy()
        except (TypeError, ValueError):
            rmax = None
        if rmax is None or not np.all((rmax > 0) & (rmax <= RATE_MAX_LIMIT)):
            raise QuadsmcError(f"gym: rate_max = {rate_max!r}: must be one number or three "
                               f"(p, q, r), each in (0, {RATE_MAX_LIMIT:g}] [rad/s]")
        kr = (k_rate,) * 3 if np.ndim(k_rate) == 0 else tuple(k_rate)
        try:
            rates_params = RatesParams(k_rate=kr)
        except ValueError as err:
            raise QuadsmcError(one_line(err, "gym")) from None
        self.action = action
        self.mode = ACT_SPEEDS if action == "rotor_speeds" else ACT_RATES
        self.rate_max = rmax
        self.n, self.task, self.episode_s = int(n), task, float(episode_s)
        self.init_noise, self.max_distance = float(init_noise), float(max_distance)
        self.weights = {**self.WEIGHTS, **(weights or {})}
        bad = set(self.weights) - set(self.WEIGHTS)
        if bad:
            raise QuadsmcError(f"gym: unknown reward weight(s) {sorted(bad)}; allowed "
                               f"{', '.join(self.WEIGHTS)}")
        self.scenario, self.sets = scenario, list(sets)
        self.sc = sc = load(scenario, sets=self.sets)
        b = build_batch(sc)
        b = b.take(np.arange(self.n) % len(b))      # the scenario's cases, cycled
        self.dt, self.ctrl_every = b.dt, b.ctrl_every
        self.dt_step = b.dt * b.ctrl_every
        self.max_steps = int(math.ceil(self.episode_s / self.dt_step - 1e-9))
        self.model = b.cfg[:, CFG_MODEL].copy()
        # wind: steady and turbulent winds only; the kernel restarts its clock
        # every control period here, which a step or gust timed on it would not survive
        self.W = np.ascontiguousarray(b.W, dtype=np.float64)
        if np.isin(self.W[:, WP_MODEL], (WIND_STEP, WIND_GUST)).any():
            raise QuadsmcError(f"gym: scenario {scenario!r}: wind.model step and gust are not "
                               f"supported in the environments; allowed: none, constant, "
                               f"dryden, von-karman (a step disturbance: [disturbance])")
        self.ws = np.zeros((self.n, WIND_STATE.size))
        self.P, self.S, self.D0 = b.P, b.S, b.D
        self.D = b.D.copy()
        self.cfg = b.cfg.copy()
        if self.mode == ACT_SPEEDS:
            self.cfg[:, CFG_ALLOC] = ALLOC_CLAMP     # commanded speeds pass through unchanged
        # (thrust_rates: the scenario's allocation turns the rate loop's U into speeds)
        self.env = b.env
        self.noise = np.asarray(sc.sensor.noise, dtype=np.float64) if sensor_noise else None
        if task == "hover":
            tx, ty, tz = (float(v) for v in target)
            ref = Reference(x=Sinusoid(offset=tx), y=Sinusoid(offset=ty),
                            z=Sinusoid(offset=tz), psi=Sinusoid())
            self.R = np.tile(ref.to_array(), (self.n, 1))
        else:
            self.R = b.R.copy()
        self.x_init = b.x0.copy()
        self.w_max = self.P[:, A_WMAX].copy()
        self.w_hover = np.sqrt(self.P[:, A_M] * self.P[:, A_G] / (4.0 * self.P[:, A_B]))
        # most thrust the rotors give: the mixer's thrust row at w_max (4 b w_max^2)
        self.t_max = self.P[:, A_MIX:A_MIX + 4].sum(axis=1) * self.w_max ** 2
        self.t_hover = self.P[:, A_M] * self.P[:, A_G]
        self._wts = np.array([self.weights[k] for k in ("alive", "pos", "att", "effort",
                                                         "crash")])
        self.est = ESTIMATOR_INDEX["none"]
        est = ESTIMATORS["none"]
        if self.mode == ACT_SPEEDS:
            self.a_hover = 2.0 * self.w_hover / self.w_max - 1.0
            self._a_hover4 = np.repeat(self.a_hover[:, None], 4, axis=1)
            spec, self._col = get("openloop"), C_W
            self._top = np.repeat(self.w_max[:, None], 4, axis=1)
            self.C = np.zeros((self.n, OPENLOOP_PARAMS.size))
        else:
            self.a_hover = 2.0 * self.t_hover / self.t_max - 1.0
            self._a_hover4 = np.zeros((self.n, 4))
            self._a_hover4[:, 0] = self.a_hover
            spec, self._col = get("rates"), C_CMD
            self._top = np.column_stack([self.t_max, np.tile(self.rate_max, (self.n, 1))])
            self.C = np.zeros((self.n, RATES_PARAMS.size))
            self.C[:, C_K:C_K + 3] = rates_params.k_rate
        self.kind = KERNEL_INDEX[spec.name]
        # the open loop mixes, the rate loop feeds forward, with the true airframe
        self.C[:, :N_AIRFRAME] = self.P
        self.x = np.zeros_like(b.x0)
        self.cs = np.zeros((self.n, spec.state.size))
        self.ss = np.zeros((self.n, SENSOR_STATE.size))
        self.E = np.zeros((self.n, est.params.size))
        self.es = np.zeros((self.n, est.state.size))
        self.hold = np.zeros((self.n, H_OUT + spec.out_size()))
        self.log = np.zeros((self.n, 0, len(columns(spec))))
        self.status = np.zeros(self.n, dtype=np.int64)
        self.n_valid = np.zeros(self.n, dtype=np.int64)
        self.t = np.zeros(self.n)
        self.steps = np.zeros(self.n, dtype=np.int64)
        self.obs = np.zeros((self.n, OBS_SIZE))
        self.ref = np.zeros((self.n, 4))
        self.sat = np.zeros(self.n, dtype=bool)
        self._entry = None
        self._args = None

    # --- the kernel -------------------------------------------------------
    def _call(self) -> None:
        args = (self.x, self.cs, self.ss, self.es, self.ws, self.hold, self.P, self.C, self.S,
                self.E, self.W, self.R, self.D, self.cfg, self.env, 0, self.dt, self.ctrl_every,
                self.ctrl_every, 0, self.log, self.status, self.n_valid)
        if self._entry is None:
            from numba.core import types
            sig = (types.literal(self.kind), types.literal(self.est)) + tuple(
                numba.typeof(a) for a in args)
            cres = simulate_batch.overloads.get(sig)
            if cres is None:
                simulate_batch.compile(sig)
                cres = simulate_batch.overloads[sig]
            self._entry = cres.entry_point
        self._entry(self.kind, self.est, *args)

    def _observe(self, rng) -> np.ndarray:
        _observe_all(self.model, self.x, self.R, self.t, self.obs, self.ref)
        return self._noisy(rng)

    def _noisy(self, rng) -> np.ndarray:
        """self.obs (already computed) with the sensor noise, as float32."""
        obs = self.obs
        if self.noise is not None and self.noise.any():
            std = np.empty(OBS_SIZE)
            std[0:6:2], std[1:6:2] = self.noise[0], self.noise[1]
            std[6::2], std[7::2] = self.noise[2], self.noise[3]
            obs = obs + rng.standard_normal(obs.shape) * std
        return np.clip(np.nan_to_num(obs, nan=0.0), -OBS_BOUND, OBS_BOUND).astype(np.float32)

    # --- episodes -------------------------------------------------------------
    def reset(self, idx, rng) -> None:
        """Start new episodes for the vehicles ``idx`` (an index array)."""
        idx = np.asarray(idx, dtype=np.int64)
        k = len(idx)
        x = self.x_init[idx].copy()
        d = rng.uniform(-self.init_noise, self.init_noise, size=(k, 3))
        reduced = self.model[idx] == MODEL_REDUCED
        slots = np.where(reduced[:, None], np.array([X, Y, Z]), np.array([NE_X, NE_Y, NE_Z]))
        rows = np.arange(k)[:, None]
        if self.task == "hover":
            t3 = self.R[idx][:, [4 * REF_X, 4 * REF_Y, 4 * REF_Z]]
            x[rows, slots] = t3 + d
            x[:, W1:W1 + 4] = self.w_hover[idx, None]
        else:
            x[rows[:, 0], slots[:, 0]] += d[:, 0]
            x[rows[:, 0], slots[:, 1]] += d[:, 1]
        self.x[idx] = x
        self.cs[idx] = 0.0
        self.ss[idx] = 0.0
        self.es[idx] = 0.0
        self.ws[idx] = 0.0
        self.hold[idx] = 0.0
        self.t[idx] = 0.0
        self.steps[idx] = 0
        self.status[idx] = FINISHED
        self.sat[idx] = False

    def speeds(self, action) -> np.ndarray:
        """Rotor speeds [rad/s] of normalised actions (clipped to [-1, 1];
        rotor_speeds mode)."""
        if self.mode != ACT_SPEEDS:
            raise QuadsmcError("gym: speeds() is for action = 'rotor_speeds'; this env's "
                               "action is 'thrust_rates' (see command())")
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(self.n, 4), -1.0, 1.0)
        return 0.5 * (a + 1.0) * self.w_max[:, None]

    def command(self, action) -> np.ndarray:
        """What normalised actions (clipped to [-1, 1]) command, shape (n, 4):
        rotor speeds [rad/s], or (T [N], p, q, r [rad/s])."""
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(self.n, 4), -1.0, 1.0)
        if self.mode == ACT_SPEEDS:
            return 0.5 * (a + 1.0) * self._top
        return np.column_stack([0.5 * (a[:, 0] + 1.0) * self._top[:, 0],
                                a[:, 1:] * self._top[:, 1:]])

    def action_of(self, command) -> np.ndarray:
        """The normalised action (float32, unclipped) of a command (n, 4) in
        the units of :meth:`command`."""
        c = np.asarray(command, dtype=np.float64).reshape(self.n, 4)
        a = np.empty_like(c)
        if self.mode == ACT_SPEEDS:
            a[:] = 2.0 * c / self._top - 1.0
        else:
            a[:, 0] = 2.0 * c[:, 0] / self._top[:, 0] - 1.0
            a[:, 1:] = c[:, 1:] / self._top[:, 1:]
        return a.astype(np.float32)

    def step(self, action, rng):
        """Advance every vehicle one control period; (obs, reward, terminated,
        truncated, info arrays).  The error in ``info["position_error"]`` is
        the reward's (max_distance for a diverged vehicle)."""
        act = np.asarray(action)
        if act.dtype not in (np.float32, np.float64):
            act = act.astype(np.float64)
        a = _before_step(act.reshape(self.n, 4), self.mode, self._col, self._top, self.C,
                         self.D, self.D0, self.t)
        self._call()
        self.t += self.dt_step
        self.steps += 1
        n = self.n
        obs32 = np.empty((n, OBS_SIZE), dtype=np.float32)
        e_pos, reward = np.empty(n), np.empty(n)
        term, trunc = np.empty(n, dtype=np.bool_), np.empty(n, dtype=np.bool_)
        _after_step(self.model, self.x, self.R, self.t, self.status, self.steps, self.max_steps,
                    a, self._a_hover4, self._wts, self.max_distance, self.task == "hover",
                    self.obs, self.ref, obs32, e_pos, reward, term, trunc)
        if self.noise is not None and self.noise.any():
            obs32 = self._noisy(rng)
        info = {"position_error": e_pos, "status": self.status.copy(), "t": self.t.copy()}
        return obs32, reward, term, trunc, info


def _spaces():
    obs = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(OBS_SIZE,), dtype=np.float32)
    act = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
    return obs, act


class QuadEnv(gymnasium.Env):
    """One quadrotor on the compiled kernel (keyword arguments: :class:`Fleet`'s,
    less ``n``)."""

    metadata = {"render_modes": []}

    def __init__(self, **kwargs):
        self.fleet = Fleet(1, **kwargs)
        self.observation_space, self.action_space = _spaces()
        self.dt = self.fleet.dt_step

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.fleet.reset(np.array([0]), self.np_random)
        obs = self.fleet._observe(self.np_random)[0]
        return obs, {"t": 0.0}

    def step(self, action):
        obs, rew, term, trunc, info = self.fleet.step(np.asarray(action)[None, :], self.np_random)
        return (obs[0], float(rew[0]), bool(term[0]), bool(trunc[0]),
                {k: v[0].item() for k, v in info.items()})


class QuadVectorEnv(gymnasium.vector.VectorEnv):
    """N quadrotors stepped together by one kernel call per step.

    Autoreset: gymnasium 1.x's ``NEXT_STEP`` mode: the step after a
    vehicle's episode ended resets it (its action is ignored, reward 0,
    neither terminated nor truncated) and returns its first observation."""

    metadata = {"render_modes": [], "autoreset_mode": gymnasium.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, **kwargs):
        self.fleet = Fleet(num_envs, **kwargs)
        self.num_envs = self.fleet.n
        self.single_observation_space, self.single_action_space = _spaces()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._done = np.zeros(self.num_envs, dtype=bool)
        self.dt = self.fleet.dt_step

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.fleet.reset(np.arange(self.num_envs), self.np_random)
        self._done[:] = False
        return self.fleet._observe(self.np_random), {}

    def step(self, actions):
        f = self.fleet
        done = self._done.copy()
        obs, rew, term, trunc, info = f.step(actions, self.np_random)
        if done.any():
            idx = np.flatnonzero(done)
            f.reset(idx, self.np_random)
            obs = f._observe(self.np_random)
            rew[idx], term[idx], trunc[idx] = 0.0, False, False
        self._done = term | trunc
        return obs, rew, term, trunc, info


class ExpertPolicy:
    """A quadsmc controller flying the environment's vehicles: ``policy(obs)``
    gives the normalised rotor speeds the env accepts.

    Per vehicle it runs the controller (its plain-Python step, the jitable
    function the kernel inlines) on the observation, then the rotor
    allocation of the scenario (``[actuator] allocation``, rotors clamped to
    [0, w_max]), and keeps the controller's state, restarting it when the
    vehicle's episode restarts."""

    def __init__(self, env, controller: str):
        from .scenarios import load
        self.env = env
        self.fleet = f = env.unwrapped.fleet
        if f.mode != ACT_SPEEDS:
            raise QuadsmcError("expert_policy: the expert gives rotor speeds; this env's action "
                               "is 'thrust_rates' (make it with action='rotor_speeds')")
        sc = load(f.scenario, sets=[*f.sets, f'controller.name="{controller}"'])
        self.spec = get(controller)
        self.kind = KERNEL_INDEX[controller]
        self.C = self.spec.pack(sc.controller, sc.controller_model())
        self.alloc = f.sc.actuator.allocation
        from .sim.actuator import ALLOC_CODES
        self.alloc_code = ALLOC_CODES[self.alloc]
        self.cs = np.zeros((f.n, self.spec.state.size))
        self.out = np.zeros((f.n, N_OUT + self.spec.info.size))
        self.sat = np.zeros(f.n, dtype=bool)

    def __call__(self, obs) -> np.ndarray:
        f = self.fleet
        o = np.asarray(obs, dtype=np.float64).reshape(f.n, OBS_SIZE)
        act = np.zeros((f.n, 4), dtype=np.float32)
        dhat = np.zeros(4)
        cmd = np.zeros(4)
        for i in range(f.n):
            if f.steps[i] == 0:
                self.cs[i] = 0.0
                self.sat[i] = False
            x = f.x[i].copy()
            om = -x[W1] + x[W1 + 1] - x[W1 + 2] + x[W1 + 3]
            control_step(self.kind, float(f.t[i]), f.dt_step, o[i], om, dhat, bool(self.sat[i]),
                         f.R[i], self.C, self.cs[i], self.out[i])
            self.sat[i] = command_actuator(ACT_ROTORS, 0, self.alloc_code, self.out[i], f.P[i],
                                           x, cmd)
            act[i] = 2.0 * cmd / f.w_max[i] - 1.0
        act = np.clip(act, -1.0, 1.0)
        return act if isinstance(self.env.unwrapped, gymnasium.vector.VectorEnv) else act[0]


def expert_policy(env, controller: str = "asmc-physical") -> ExpertPolicy:
    """A registered quadsmc controller as an expert for ``env`` (a
    :class:`QuadEnv` or :class:`QuadVectorEnv`, wrapped or not).

    Parameters
    ----------
    env : gymnasium.Env or gymnasium.vector.VectorEnv
        A quadsmc environment.
    controller : str
        A registry name (``quadsmc controllers``), e.g. ``asmc-physical``, ``pd``.

    Returns
    -------
    ExpertPolicy
        ``policy(obs) -> action`` (shape (4,) or (num_envs, 4), in [-1, 1]).
    """
    if not isinstance(getattr(env.unwrapped, "fleet", None), Fleet):
        raise QuadsmcError("expert_policy: env must be a quadsmc.gym environment")
    return ExpertPolicy(env, controller)


def _register() -> None:
    for name, task in (("Hover-v0", "hover"), ("Track-v0", "track")):
        env_id = f"quadsmc/{name}"
        if env_id in gymnasium.registry:
            continue
        kwargs = {"task": task}
        if task == "track":
            kwargs["episode_s"] = 20.0
        gymnasium.register(id=env_id, entry_point="quadsmc.gym:QuadEnv",
                           vector_entry_point="quadsmc.gym:QuadVectorEnv", kwargs=kwargs,
                           disable_env_checker=False)


_register()
