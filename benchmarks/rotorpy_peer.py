"""RotorPy 3 (PyPI) on a workload close to quadsmc's thesis-nominal.

A standalone script: ``run_bench`` runs it in its own process (so that torch's
threads and imports stay out of the quadsmc measurements) as

    python benchmarks/rotorpy_peer.py '{"single_s": 2.0, "batch_n": [100, 1000, 10000], "batch_s": 0.5}'

and reads one JSON object from the last line of its stdout: the entries
``rotorpy_single`` and ``rotorpy_batch`` (each ``vehicle_steps_per_s`` or
``null`` with ``skipped``: the reason) and the versions used.  ``single_s``
0 leaves ``rotorpy_single`` out, an empty ``batch_n`` ``rotorpy_batch``;
``torch_threads`` sets torch's intra-op threads (``run_bench`` starts one
process per batch size and thread count, the kernel timed again between
them).

What runs (RotorPy's own parts, nothing re-implemented):

* vehicle: RotorPy's Crazyflie (``rotorpy.vehicles.crazyflie_params``), its
  default model (``aero=True``, motor dynamics), starting at rest at the
  origin with hover rotor speeds;
* reference: a circle of radius 1 m at z = 1 m, 1 rad/s, yaw 0
  (``ThreeDCircularTraj``): the thesis reference's path (x = sin t,
  y = cos t, z = 1) run the other way round and without its yaw sine; the
  start error is sqrt(2) m as in thesis-nominal;
* controller: RotorPy's SE3 geometric controller (``SE3Control``,
  ``BatchedSE3Control``) with its default gains, every step, 1 kHz.

``rotorpy_single``: ``rotorpy.simulate.simulate`` (one vehicle; each 1 ms step
is one ``scipy.integrate.solve_ivp`` RK45 call, RotorPy's Multirotor default;
the loop also runs RotorPy's IMU, motion-capture and null-estimator models and
keeps the whole history, as the function does).  ``rotorpy_batch``:
``rotorpy.simulate.simulate_batch`` with ``BatchedMultirotor`` (torch, CPU,
``integrator="rk4"``: one fixed RK4 step per 1 ms, quadsmc's integrator) for N
vehicles.  Both also report ``core_loop_vehicle_steps_per_s``: the bare loop
``vehicle.step`` + ``trajectory.update`` + ``controller.update``, without the
sensors, exit checks and history of the simulate functions (RotorPy's cost
floor on this workload).

The numbers count simulated steps actually taken (``vehicle_steps``), one
warm-up call first.
"""

from __future__ import annotations

import copy
import json
import sys
import time

RATE_HZ = 1000.0
FREQ_HZ = 1.0 / (2.0 * 3.141592653589793)   # 1 rad/s
WORKLOAD = ("RotorPy Crazyflie (aero, motor lag), SE3 controller every step at 1 kHz, "
            "circle r = 1 m at z = 1 m, 1 rad/s, yaw 0, from rest at the origin")


def _entry(steps, vehicles, dt, wall, what, **extra):
    return {"vehicle_steps_per_s": steps / wall if wall > 0 else None,
            "vehicle_steps": int(steps), "vehicles": int(vehicles),
            "simulated_s": steps / vehicles * dt, "wall_s": wall, "what": what, **extra}


def _skipped(why, what):
    return {"vehicle_steps_per_s": None, "skipped": why, "what": what}


def _mocap(rate):
    from rotorpy.sensors.external_mocap import MotionCapture
    import numpy as np
    # the parameters of rotorpy.environments.Environment's default motion capture
    params = {"pos_noise_density": 0.0005 * np.ones(3), "vel_noise_density": 0.0010 * np.ones(3),
              "att_noise_density": 0.0005 * np.ones(3), "rate_noise_density": 0.0005 * np.ones(3),
              "vel_artifact_max": 5, "vel_artifact_prob": 0.001,
              "rate_artifact_max": 1, "rate_artifact_prob": 0.0002}
    return MotionCapture(sampling_rate=rate, mocap_params=params, with_artifacts=False)


def single(duration: float, rate: float = RATE_HZ) -> dict:
    """RotorPy's ``simulate`` for one vehicle over ``duration`` s."""
    import numpy as np
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.estimators.nullestimator import NullEstimator
    from rotorpy.sensors.imu import Imu
    from rotorpy.simulate import ExitStatus, simulate
    from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.wind.default_winds import NoWind
    from rotorpy.world import World

    dt = 1.0 / rate
    hover = float(np.sqrt(quad_params["mass"] * 9.81 / (4.0 * quad_params["k_eta"])))
    x0 = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]),
          "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": np.full(4, hover)}
    world = World.empty((-100.0, 100.0, -100.0, 100.0, -100.0, 100.0))

    def parts():
        traj = ThreeDCircularTraj(center=np.array([0.0, 0.0, 1.0]),
                                  radius=np.array([1.0, 1.0, 0.0]), freq=np.full(3, FREQ_HZ))
        return (Multirotor(quad_params, initial_state=copy.deepcopy(x0)), SE3Control(quad_params),
                traj)

    def run(t_final):
        veh, ctrl, traj = parts()
        imu = Imu(p_BS=np.zeros(3), R_BS=np.eye(3), sampling_rate=rate)
        t0 = time.perf_counter()
        res = simulate(world, copy.deepcopy(x0), veh, ctrl, traj, NoWind(), imu, _mocap(rate),
                       NullEstimator(), t_final, dt, 0.25, False, terminate=False)
        return time.perf_counter() - t0, res, traj

    run(10 * dt)                                  # warm-up
    wall, res, traj = run(duration)
    t, state, exit_status = res[0], res[1], res[8]
    steps = len(t) - 1
    err = float(np.linalg.norm(state["x"][-1] - traj.update(t[-1])["x"]))
    what = ("rotorpy.simulate.simulate: " + WORKLOAD + "; solve_ivp RK45 per 1 ms step "
            "(Multirotor's default), IMU + mocap + null estimator, full history kept")

    # bare loop: vehicle.step + trajectory.update + controller.update
    veh, ctrl, traj = parts()
    st = copy.deepcopy(x0)
    n = int(round(duration * rate))
    c = ctrl.update(0.0, st, traj.update(0.0))
    t0 = time.perf_counter()
    for k in range(1, n + 1):
        st = veh.step(st, c, dt)
        tk = k * dt
        c = ctrl.update(tk, st, traj.update(tk))
    core = time.perf_counter() - t0
    return _entry(steps, 1, dt, wall, what, exit_status=exit_status.name,
                  completed=exit_status == ExitStatus.TIMEOUT, final_pos_error_m=err,
                  core_loop_vehicle_steps_per_s=n / core, core_loop_wall_s=core)


class _TorchTime:
    """``simulate_batch`` passes the time as a numpy array, which RotorPy 3.0.0's
    ``BatchedThreeDCircularTraj.update`` cannot multiply with its tensors
    (``TypeError``); hand it a torch tensor instead.  Same trajectory."""

    def __init__(self, traj):
        self.traj = traj

    def update(self, t):
        import torch
        return self.traj.update(torch.as_tensor(t, dtype=torch.double))


def batch(n: int, duration: float, rate: float = RATE_HZ) -> dict:
    """RotorPy's ``simulate_batch`` (torch, CPU) for ``n`` vehicles."""
    import numpy as np
    import torch
    from rotorpy.controllers.quadrotor_control import BatchedSE3Control
    from rotorpy.sensors.imu import BatchedImu
    from rotorpy.simulate import ExitStatus, simulate_batch
    from rotorpy.trajectories.circular_traj import BatchedThreeDCircularTraj
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import BatchedMultirotor, BatchedMultirotorParams
    from rotorpy.wind.default_winds import BatchedNoWind
    from rotorpy.world import World

    dev = torch.device("cpu")
    dt = 1.0 / rate
    hover = float(np.sqrt(quad_params["mass"] * 9.81 / (4.0 * quad_params["k_eta"])))
    world = World.empty((-100.0, 100.0, -100.0, 100.0, -100.0, 100.0))

    def x0():
        return {"x": torch.zeros(n, 3, dtype=torch.double),
                "v": torch.zeros(n, 3, dtype=torch.double),
                "q": torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=torch.double).repeat(n, 1),
                "w": torch.zeros(n, 3, dtype=torch.double),
                "wind": torch.zeros(n, 3, dtype=torch.double),
                "rotor_speeds": torch.full((n, 4), hover, dtype=torch.double)}

    def parts():
        params = BatchedMultirotorParams([quad_params] * n, n, dev)
        init = x0()
        veh = BatchedMultirotor(params, n, init, dev, integrator="rk4")
        ctrl = BatchedSE3Control(params, n, dev)
        traj = _TorchTime(BatchedThreeDCircularTraj([[0.0, 0.0, 1.0]] * n, [[1.0, 1.0, 0.0]] * n,
                                                    [[FREQ_HZ] * 3] * n, [False] * n, device=dev))
        return init, veh, ctrl, traj

    def run(t_final):
        init, veh, ctrl, traj = parts()
        imu = BatchedImu(n, sampling_rate=rate, device=dev)
        t0 = time.perf_counter()
        res = simulate_batch(world, init, veh, ctrl, traj, BatchedNoWind(n), imu,
                             np.full(n, t_final), dt, 0.25, terminate=False,
                             check_collisions=False)
        return time.perf_counter() - t0, res, traj

    run(10 * dt)                                  # warm-up
    wall, res, traj = run(duration)
    t, state, exit_status, exit_steps = res[0], res[1], res[6], res[7]
    steps_each = len(t) - 1                       # every vehicle runs to the same end
    steps = steps_each * n
    done = [s == ExitStatus.TIMEOUT for s in exit_status]
    ref = traj.update(t[-1])["x"].numpy()
    err = float(np.max(np.linalg.norm(state["x"][-1] - ref, axis=-1)))
    what = (f"rotorpy.simulate.simulate_batch, N = {n}: " + WORKLOAD + "; BatchedMultirotor "
            "integrator='rk4' (one RK4 step per 1 ms), BatchedImu, full history kept; torch CPU")

    # bare loop: vehicles.step + trajectory.update + controller.update
    init, veh, ctrl, traj = parts()
    st, idxs = init, np.arange(n)
    k_steps = int(round(duration * rate))
    tk = np.zeros(n)
    c = ctrl.update(tk, st, traj.update(tk), idxs=idxs)
    t0 = time.perf_counter()
    for k in range(1, k_steps + 1):
        st = veh.step(st, c, dt, idxs=idxs)
        tk = np.full(n, k * dt)
        c = ctrl.update(tk, st, traj.update(tk), idxs=idxs)
    core = time.perf_counter() - t0
    return _entry(steps, n, dt, wall, what, completed=all(done),
                  exit_steps_max=int(np.max(exit_steps)), final_pos_error_max_m=err,
                  torch_threads=torch.get_num_threads(),
                  core_loop_vehicle_steps_per_s=n * k_steps / core, core_loop_wall_s=core)


def versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version
    out = {}
    for pkg in ("rotorpy", "torch", "torchdiffeq", "roma"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = None
    return out


def batch_best(ns, duration: float, rate: float = RATE_HZ) -> dict:
    """:func:`batch` at each batch size of ``ns``; the fastest is the entry
    (``by_batch_size``: every size's vehicle-steps/s).  Torch missing: a skip."""
    import importlib.util
    if importlib.util.find_spec("torch") is None:
        return _skipped("torch is not installed: RotorPy's batched simulator (BatchedMultirotor) "
                        "needs it; pip install -e '.[bench]'", WORKLOAD)
    runs = {int(n): batch(int(n), duration, rate) for n in ns}
    best = max(runs, key=lambda n: runs[n].get("vehicle_steps_per_s") or 0.0)
    return {**runs[best], "batch_sizes_tried": sorted(runs), "best_batch_size": best,
            "by_batch_size": {str(n): r.get("vehicle_steps_per_s") for n, r in runs.items()}}


def measure(single_s: float, batch_n, batch_s: float, rate: float = RATE_HZ) -> dict:
    """Both entries; a part that cannot run here is ``null`` with the reason
    (``batch_n``: one batch size or a list of them, the best one is reported)."""
    ns = list(batch_n) if isinstance(batch_n, (list, tuple)) else [int(batch_n)]
    out = {"versions": versions()}
    try:
        import rotorpy  # noqa: F401
    except Exception as err:  # noqa: BLE001 - any failure to import is a reason
        why = f"RotorPy not importable ({type(err).__name__}: {err}); install the extra: pip install -e '.[bench]'"
        return {**out, "rotorpy_single": _skipped(why, WORKLOAD),
                "rotorpy_batch": _skipped(why, WORKLOAD)}
    for key, fn in (("rotorpy_single", lambda: single(single_s, rate)),
                    ("rotorpy_batch", lambda: batch_best(ns, batch_s, rate))):
        if (key == "rotorpy_single" and single_s <= 0) or (key == "rotorpy_batch" and not ns):
            continue                              # not asked for in this call
        try:
            out[key] = fn()
        except Exception as err:  # noqa: BLE001 - recorded, never faked
            out[key] = _skipped(f"{type(err).__name__}: {err}", WORKLOAD)
    return out


if __name__ == "__main__":
    args = json.loads(sys.argv[1]) if len(sys.argv) > 1 else {}
    if args.get("torch_threads"):                 # torch's intra-op threads (default: cores)
        import importlib.util
        if importlib.util.find_spec("torch") is not None:     # (missing: batch() says so)
            import torch
            torch.set_num_threads(int(args["torch_threads"]))
    res = measure(float(args.get("single_s", 2.0)), args.get("batch_n", [100, 1000, 10000]),
                  float(args.get("batch_s", 0.5)), float(args.get("rate", RATE_HZ)))
    print(json.dumps(res, default=str))
