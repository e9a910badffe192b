"""quadsmc's speed benchmark: one workload, every simulator, one run.

The workload is quadsmc's packaged ``thesis-nominal`` scenario: the thesis
ASMC (Appendix B's proportional law, tanh boundary layer) on the reduced
model with an ideal actuator, x = sin t, y = cos t, z = 1, psi = sin t, 20 s,
classical RK4 at dt = 1 ms with the controller every step (1 kHz).

Entries (each ``{"vehicle_steps_per_s": ..., ...}``; a vehicle-step is one
1 ms step of one vehicle: plant integration + controller update):

``plain_python``
    ``simulate_batch.py_func``, the kernel's own source run by the Python
    interpreter (the same arithmetic, no compilation), on a shorter horizon.
``solve_ivp``
    scipy's ``solve_ivp`` (RK45, default tolerances) of the same closed loop:
    ``quadsmc.model.reduced_dynamics`` as f(t, x, u, p) and
    ``quadsmc.control.Controller`` at 1 kHz with zero-order hold, i.e. one
    ``solve_ivp`` call per 1 ms control interval (the faithful equivalent:
    the controller has state and a sampling period, so it cannot be called
    inside f).  Steps counted as simulated_s / 1 ms.
``quadsmc_single`` / ``quadsmc_batch``
    the compiled kernel (``run_batch(b, log=False)``: no trajectory kept),
    one vehicle and ``batch`` copies of it, after a warm-up call; best of
    ``repeats`` wall times.
``quadsmc_batch_turbulence``
    ``quadsmc_batch`` with drag (``params.preset = "physical-drag"``) and
    moderate Dryden turbulence (``wind.model = "dryden"``), measured in the
    same run right after it: ``turbulence_cost`` = 1 - its speed / quadsmc_batch's
    (docs/wind.md; the issue asks for at most 25 %).
``rotorpy_single`` / ``rotorpy_batch``
    RotorPy 3 from PyPI (optional extra ``bench``), see ``rotorpy_peer.py``;
    ``null`` with ``skipped`` where it cannot run.

``c_reference``
    the same closed loop written in plain C (``c_reference.c``: thesis
    path only), compiled with ``cc -O3 -march=native`` into a temporary
    folder at bench time (skipped, with the reason, where no compiler is
    found); best of ``repeats`` in-process wall times of the whole flight;
    ``final_pos_diff_vs_kernel_m`` is how far its final position is from the
    kernel's (the same flight: < 1e-6 m).  ``ratios.quadsmc_single_to_c_reference``.
``gym_vector`` (another workload, not in the table's ratios)
    ``quadsmc.gym``'s vector env, ``quadsmc/Hover-v0`` (physical-nominal:
    Newton-Euler, rotors with 20 ms lag, RK4 at 1 ms, 500 Hz control), N
    vehicles, uniform random actions; one env step is one control period =
    2 plant steps.  ``vehicle_steps_per_s`` counts plant steps (as above),
    ``env_steps_per_s`` env steps; measured with 1 and 2 numba threads (the
    best is the entry's number: on a loaded machine one thread can win).
``gym_vector_rates``
    the same with ``action="thrust_rates"``: collective thrust and body
    rates, the body-rate loop (``control/rates.py``) and the airmode
    allocation running in the kernel at every control update.

Also ``jit_compile_s`` (the first kernel call in a fresh process with an
empty numba cache) and ``warm_run_s`` (wall time of ``quadsmc run
thesis-nominal`` as a subprocess, the second of two runs on that cache),
with ``warm_run_breakdown_s`` (where a warm run's time goes).

Timings are wall clock on this machine, whatever else it is doing: the
load average before and after is recorded in ``machine``.
"""

from __future__ import annotations

import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

SCENARIO = "thesis-nominal"
KEYS = ("plain_python", "solve_ivp", "quadsmc_single", "quadsmc_batch",
        "quadsmc_batch_turbulence", "rotorpy_single", "rotorpy_batch")
#: the turbulence entry's overrides of the workload
TURBULENCE_SETS = ('params.preset="physical-drag"', 'wind.model="dryden"',
                   'wind.intensity="moderate"')
PEER = Path(__file__).with_name("rotorpy_peer.py")
#: quadsmc_single's and quadsmc_batch's measurements, to repeat next to a peer's
#: (set by measure_kernel): vehicle-steps/s now
AGAIN: dict = {}
C_SOURCE = Path(__file__).with_name("c_reference.c")


@dataclass(frozen=True)
class Config:
    """What to run; the defaults are the benchmark, ``QUICK`` a smoke test."""

    duration: float | None = None      # kernel horizon [s]; None: the scenario's (20 s)
    batch: int = 1000                  # vehicles in quadsmc_batch and rotorpy_batch
    python_s: float = 2.0              # plain-Python horizon [s]
    solve_ivp_s: float = 2.0           # solve_ivp horizon [s]
    rotorpy_single_s: float = 2.0      # RotorPy single horizon [s]
    rotorpy_batch_s: float = 0.5       # RotorPy batched horizon [s]
    rotorpy_batch_ns: tuple[int, ...] = (100, 1000, 10000)   # batch sizes; the best is compared
    rotorpy_torch_threads: tuple[int, ...] = (1, 2)   # torch's threads for each; the best counts
    repeats: int = 5                   # best-of for the fast entries
    batch_repeats: int = 2             # best-of for quadsmc_batch
    gym_n: int = 1000                  # vehicles in gym_vector
    gym_steps: int = 500               # env steps timed in gym_vector
    rotorpy: bool = True               # run the RotorPy entries where installed
    subprocess_timings: bool = True    # jit_compile_s and warm_run_s
    run_sets: tuple[str, ...] = ()     # --set overrides of the warm `quadsmc run`
    later_runs: int = 2                # more warm runs after the timed one (context only)
    quick: bool = False


QUICK = Config(duration=0.2, batch=8, python_s=0.05, solve_ivp_s=0.05, rotorpy_single_s=0.02,
               rotorpy_batch_s=0.02, rotorpy_batch_ns=(8,), rotorpy_torch_threads=(1,), gym_n=8, gym_steps=5, repeats=1, batch_repeats=1,
               run_sets=("duration=0.2",), later_runs=0, quick=True)


# --- helpers ------------------------------------------------------------------

def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _best(fn, repeats: int) -> float:
    """The shortest wall time of ``repeats`` calls of ``fn``."""
    best = math.inf
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _entry(steps: int, vehicles: int, dt: float, wall: float, what: str, **extra) -> dict:
    return {"vehicle_steps_per_s": steps / wall, "vehicle_steps": int(steps),
            "vehicles": int(vehicles), "simulated_s": steps / vehicles * dt, "wall_s": wall,
            "what": what, **extra}


def _skipped(why: str, what: str = "") -> dict:
    return {"vehicle_steps_per_s": None, "skipped": why, "what": what}


def _scenario(duration: float | None, sets=()):
    from quadsmc.scenarios import load
    return load(SCENARIO, sets=list(sets) + ([] if duration is None else
                                             [f"duration={float(duration)!r}"]))


def _statuses(status) -> dict:
    from quadsmc.sim.layout import STATUS_NAMES
    names, counts = np.unique(np.asarray(status), return_counts=True)
    return {STATUS_NAMES[int(k)]: int(c) for k, c in zip(names, counts)}


def _machine() -> dict:
    import numba
    import scipy
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count()
    return {"cpu": cpu, "cores": cores, "platform": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "scipy": scipy.__version__,
            "numba_threads": numba.get_num_threads(),
            "loadavg_before": _loadavg()}


def _loadavg():
    try:
        return list(os.getloadavg())
    except OSError:  # pragma: no cover
        return None


# --- quadsmc: the kernel, its plain-Python twin ------------------------------------

def measure_kernel(cfg: Config, say=_say) -> tuple[dict, dict, dict, dict]:
    """(quadsmc_single, quadsmc_batch, quadsmc_batch_turbulence, workload) on
    the scenario's horizon."""
    from quadsmc.scenarios.build import build_batch
    from quadsmc.sim.runner import run_batch
    sc = _scenario(cfg.duration)
    b = build_batch(sc)
    workload = {"scenario": SCENARIO, "description": sc.description, "mode": sc.mode,
                "model": sc.setting("model"), "actuator": sc.setting("actuator"),
                "controller": sc.controller.name, **sc.controller.summary(),
                "integrator": "classical RK4",
                "dt_s": b.dt, "control_rate_hz": 1.0 / (b.dt * b.ctrl_every),
                "duration_s": b.n_steps * b.dt}
    say(f"quadsmc kernel: warm-up (compiles or loads the numba cache) ...")
    t0 = time.perf_counter()
    run_batch(b, log=False)
    warmup = time.perf_counter() - t0
    st = {}

    def one():
        st["single"] = run_batch(b, log=False)[1]
    wall = _best(one, cfg.repeats)
    what = (f"quadsmc kernel, 1 vehicle, {b.n_steps * b.dt:g} s, run_batch(log=False), "
            f"best of {max(1, cfg.repeats)}")
    single = _entry(b.n_steps, 1, b.dt, wall, what, repeats=max(1, cfg.repeats),
                    warmup_call_s=warmup, statuses=_statuses(st["single"]))
    say(f"  single: {single['vehicle_steps_per_s']:.4g} vehicle-steps/s")
    AGAIN["single"] = lambda: b.n_steps / _best(one, cfg.repeats)

    bb = b.take(np.zeros(cfg.batch, dtype=np.int64))
    say(f"quadsmc kernel: batch of {cfg.batch} ...")

    def many():
        st["batch"] = run_batch(bb, log=False)[1]
    wall = _best(many, cfg.batch_repeats)
    what = (f"quadsmc kernel, batch of {cfg.batch} copies (Batch.take), {b.n_steps * b.dt:g} s, "
            f"run_batch(log=False), best of {max(1, cfg.batch_repeats)}")
    batch = _entry(b.n_steps * cfg.batch, cfg.batch, b.dt, wall, what,
                   repeats=max(1, cfg.batch_repeats), statuses=_statuses(st["batch"]))
    say(f"  batch: {batch['vehicle_steps_per_s']:.4g} vehicle-steps/s")
    AGAIN["batch"] = lambda: b.n_steps * cfg.batch / _best(many, cfg.batch_repeats)

    bt = build_batch(_scenario(cfg.duration, TURBULENCE_SETS)).take(
        np.zeros(cfg.batch, dtype=np.int64))
    say(f"quadsmc kernel: batch of {cfg.batch} with drag and moderate Dryden turbulence ...")
    run_batch(bt.take(np.zeros(1, dtype=np.int64)), log=False)      # (the same specialisation)

    def turbulent():
        st["turbulence"] = run_batch(bt, log=False)[1]
    wall = _best(turbulent, cfg.batch_repeats)
    what = (f"quadsmc_batch's workload with --set {' '.join(TURBULENCE_SETS)}: drag and moderate "
            f"Dryden turbulence (5 m), best of {max(1, cfg.batch_repeats)}")
    turb = _entry(b.n_steps * cfg.batch, cfg.batch, b.dt, wall, what,
                  repeats=max(1, cfg.batch_repeats), statuses=_statuses(st["turbulence"]),
                  turbulence_cost=1.0 - (b.n_steps * cfg.batch / wall) /
                  batch["vehicle_steps_per_s"])
    say(f"  turbulence: {turb['vehicle_steps_per_s']:.4g} vehicle-steps/s (cost "
        f"{100 * turb['turbulence_cost']:.1f} % of quadsmc_batch's speed)")
    return single, batch, turb, workload


def measure_plain_python(cfg: Config, say=_say) -> dict:
    from quadsmc.scenarios.build import build_batch
    from quadsmc.sim.runner import run_batch
    b = build_batch(_scenario(cfg.python_s))
    say(f"plain Python (simulate_batch.py_func), {cfg.python_s:g} s simulated ...")
    st = {}

    def one():
        st["s"] = run_batch(b, reference=True, log=False)[1]
    reps = min(3, max(1, cfg.repeats))
    wall = _best(one, reps)
    e = _entry(b.n_steps, 1, b.dt, wall,
               f"simulate_batch.py_func (the kernel's source, interpreted), 1 vehicle, "
               f"{b.n_steps * b.dt:g} s simulated, best of {reps}",
               repeats=reps, statuses=_statuses(st["s"]))
    say(f"  {e['vehicle_steps_per_s']:.4g} vehicle-steps/s")
    return e


def _controller(sc):
    """The scenario's controller through the public API (the configuration that
    build_batch gives the kernel)."""
    from quadsmc.control import Controller
    rate = sc.setting("control_rate")
    dtc = sc.dt if not rate else 1.0 / rate
    return Controller(sc.controller, sc.controller_model(), sc.reference, dtc), dtc


def solve_ivp_loop(sc):
    """The closed loop with scipy: one ``solve_ivp`` (RK45) per control interval,
    the controller's output held over it (zero-order hold).

    As in the kernel's ideal actuator, the rotor slots of the state carry the
    speeds the command implies (they give the gyroscopic Omega)."""
    from scipy.integrate import solve_ivp

    from quadsmc.model import observe, reduced_dynamics, rotor_speeds
    from quadsmc.scenarios.build import initial_state
    from quadsmc.state import W1
    if sc.setting("model") != "reduced" or sc.setting("actuator") != "ideal" or sc.disturbance:
        raise ValueError("the solve_ivp loop covers the reduced model, ideal actuator, "
                         "no disturbance (thesis-nominal in ideal mode)")
    p = sc.airframe()
    ground = bool(sc.setting("ground"))
    ctrl, dtc = _controller(sc)
    n = int(round(sc.duration / dtc))
    x = initial_state(sc)
    cs = ctrl.init()
    nfev = 0
    for k in range(n):
        t = k * dtc
        om = -x[W1] + x[W1 + 1] - x[W1 + 2] + x[W1 + 3]
        u, cs, _ = ctrl.step(t, observe("reduced", x), cs, om)
        x[W1:W1 + 4] = rotor_speeds(u, p, clamp=False)
        sol = solve_ivp(lambda tt, xx: reduced_dynamics(tt, xx, u, p, ground=ground),
                        (t, t + dtc), x, method="RK45")
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed at t = {t:g}: {sol.message}")
        nfev += sol.nfev
        x = sol.y[:, -1].copy()
    return x, n, nfev, dtc


def measure_solve_ivp(cfg: Config, say=_say) -> dict:
    from quadsmc.scenarios.build import simulate
    from quadsmc.state import X, Y, Z
    sc = _scenario(cfg.solve_ivp_s)
    say(f"scipy solve_ivp (RK45 per 1 ms ZOH interval), {cfg.solve_ivp_s:g} s simulated ...")
    t0 = time.perf_counter()
    x, n, nfev, dtc = solve_ivp_loop(sc)
    wall = time.perf_counter() - t0
    # the same flight in the kernel: how far apart they end
    d = simulate(sc)[0].data.iloc[-1]
    diff = float(max(abs(x[X] - d["x"]), abs(x[Y] - d["y"]), abs(x[Z] - d["z"])))
    e = _entry(n, 1, dtc, wall,
               f"scipy.integrate.solve_ivp RK45 (rtol 1e-3, atol 1e-6), one call per 1 ms "
               f"control interval (ZOH), quadsmc.model.reduced_dynamics + "
               f"quadsmc.control.Controller, {n * dtc:g} s simulated, steps = simulated_s / 1 ms",
               rhs_evals_per_step=nfev / max(n, 1), final_pos_diff_vs_kernel_m=diff)
    say(f"  {e['vehicle_steps_per_s']:.4g} vehicle-steps/s (end position within {diff:.2g} m "
        f"of the kernel's)")
    return e


def _c_input(b, repeats: int) -> str:
    """c_reference.c's stdin for batch ``b`` (thesis path), or a ValueError
    naming the option the C program does not implement."""
    from quadsmc.control.smc import layout as L
    from quadsmc.params import A_B, A_D, A_G, A_IM, A_IXX, A_IYY, A_IZZ, A_L, A_M, A_WMAX
    from quadsmc.sim.layout import CFG_ACTUATOR, CFG_GROUND, CFG_MODEL, CFG_SATURATE
    C, P = b.C[0], b.P[0]
    if b.controller != "asmc" or len(b) != 1:
        raise ValueError(f"c_reference covers the thesis asmc, one vehicle (got {b.controller!r})")
    if tuple(b.cfg[0, [CFG_MODEL, CFG_ACTUATOR, CFG_GROUND, CFG_SATURATE]]) != (0, 0, 0, 0):
        raise ValueError("c_reference covers the reduced model, ideal actuator, no ground, "
                         "no saturation")
    if b.D[0, 2:].any() or b.estimator != "none" or b.S[0, :4].any() or b.S[0, 4]:
        raise ValueError("c_reference covers no disturbance, no estimator, an ideal sensor")
    off = {"law": (L.C_LAW, L.LAW_PROPORTIONAL), "switching": (L.C_SWITCH, L.SW_TANH)}
    for name, (i, want) in off.items():
        if C[i] != want:
            raise ValueError(f"c_reference covers {name} = {want}, got {C[i]}")
    for name in ("gamma_m", "thrust_tilt", "freeze", "prefilter", "lift", "tcap", "mscale",
                 "lift_mass"):
        if C[L.PARAMS.offset(name)] != 0.0:
            raise ValueError(f"c_reference covers the thesis path only: {name} is on")
    if np.isfinite(C[L.C_GMAX:L.C_GMAX + 6]).any():
        raise ValueError("c_reference covers gamma_max = inf")
    vals = [P[k] for k in (A_M, A_L, A_B, A_D, A_IM, A_IXX, A_IYY, A_IZZ, A_G, A_WMAX)]
    for start in (L.C_LAM, L.C_BETA, L.C_EPS, L.C_KP, L.C_KI):
        vals += list(C[start:start + 6])
    vals += [C[L.C_FILT_WN], C[L.C_FILT_ZETA], C[L.C_TILT_MAX], 0.0]
    vals += list(b.R[0]) + list(b.x0[0])
    vals += [b.dt, b.n_steps, *b.env, repeats]
    if b.ctrl_every != 1 or b.s0 != 0:
        raise ValueError("c_reference covers the controller every plant step, from step 0")
    return " ".join(repr(float(v)) for v in vals) + "\n"


def measure_c_reference(cfg: Config, say=_say) -> dict:
    """The benchmark's flight in plain C: compiled now, checked against the kernel."""
    from quadsmc.scenarios.build import build_batch
    from quadsmc.sim.runner import run_batch_full
    from quadsmc.state import X, Y, Z
    what = "benchmarks/c_reference.c, cc -O3 -march=native, 1 vehicle"
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        return _skipped("no C compiler found (cc, gcc, clang or $CC)", what)
    b = build_batch(_scenario(cfg.duration))
    try:
        stdin = _c_input(b, max(1, cfg.repeats))
    except ValueError as err:
        return _skipped(str(err), what)
    with tempfile.TemporaryDirectory(prefix="quadsmc-cref-") as tmp:
        exe = Path(tmp) / "c_reference"
        cmd = [cc, "-O3", "-march=native", "-std=c99", "-D_POSIX_C_SOURCE=199309L",
               "-o", str(exe), str(C_SOURCE), "-lm"]
        say(f"C reference: {' '.join(cmd[:3])} ...")
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            return _skipped(f"{cc} failed: {(r.stderr or r.stdout).strip()[-500:]}", what)
        r = subprocess.run([str(exe)], input=stdin, capture_output=True, text=True, timeout=600)
        if r.returncode != 0:
            return _skipped(f"c_reference exited {r.returncode}: {r.stderr.strip()[-500:]}", what)
    status, cx, cy, cz, wall = r.stdout.split()
    run = run_batch_full(b, log=False)
    kx = run.x[0]
    diff = float(max(abs(float(cx) - kx[X]), abs(float(cy) - kx[Y]), abs(float(cz) - kx[Z])))
    from quadsmc.sim.layout import STATUS_NAMES
    e = _entry(b.n_steps, 1, b.dt, float(wall),
               f"{what}, {b.n_steps * b.dt:g} s, best of {max(1, cfg.repeats)} in-process",
               repeats=max(1, cfg.repeats), compiler=cc, final_pos_diff_vs_kernel_m=diff,
               statuses={STATUS_NAMES[int(status)]: 1},
               kernel_statuses=_statuses(run.status))
    say(f"  {e['vehicle_steps_per_s']:.4g} vehicle-steps/s (end position within {diff:.2g} m "
        f"of the kernel's)")
    return e


def measure_gym_vector(cfg: Config, say=_say, action: str = "rotor_speeds") -> dict:
    """The vector env's throughput with a random policy (actions drawn
    beforehand), in action mode ``action``."""
    import gymnasium
    import numba
    import quadsmc.gym  # noqa: F401  (registers the ids)
    v = gymnasium.make_vec("quadsmc/Hover-v0", num_envs=cfg.gym_n,
                           vectorization_mode="vector_entry_point", episode_s=1e6,
                           action=action)
    v.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, size=(8, cfg.gym_n, 4)).astype(np.float32)
    say(f"gym vector env ({action}): {cfg.gym_n} vehicles, {cfg.gym_steps} steps "
        f"(random actions) ...")
    v.step(acts[0])                   # compiles or loads the kernel
    f = v.unwrapped.fleet
    threads0 = numba.get_num_threads()
    per = {}
    try:
        for nt in sorted({1, threads0}):
            numba.set_num_threads(nt)
            v.reset(seed=0)

            def loop():
                for k in range(cfg.gym_steps):
                    v.step(acts[k % 8])
            wall = _best(loop, min(2, max(1, cfg.repeats)))
            per[nt] = wall
    finally:
        numba.set_num_threads(threads0)
    best_nt = min(per, key=per.get)
    wall = per[best_nt]
    steps = cfg.gym_n * cfg.gym_steps * f.ctrl_every
    e = _entry(steps, cfg.gym_n, f.dt, wall,
               f"quadsmc.gym QuadVectorEnv (quadsmc/Hover-v0, action={action}), "
               f"{cfg.gym_n} vehicles, {cfg.gym_steps} env steps of {f.ctrl_every} plant "
               f"steps, random actions, numba threads {best_nt}",
               env_steps_per_s=cfg.gym_n * cfg.gym_steps / wall, plant_steps_per_env_step=
               f.ctrl_every, numba_threads=best_nt, action=action,
               vehicle_steps_per_s_by_threads={str(k): steps / w for k, w in per.items()})
    say(f"  {e['vehicle_steps_per_s']:.4g} plant vehicle-steps/s, {e['env_steps_per_s']:.4g} "
        f"env vehicle-steps/s")
    return e


# --- subprocess timings: a fresh numba cache, a warm `quadsmc run` ---------------

_JIT_PROBE = r"""
import json, sys, time
t0 = time.perf_counter()
import numba
from quadsmc.scenarios import load
from quadsmc.scenarios.build import build_batch
from quadsmc.sim.runner import run_batch
b = build_batch(load(sys.argv[1], sets=["duration=0.01"]))
t1 = time.perf_counter()
run_batch(b, log=False)
t2 = time.perf_counter()
run_batch(b, log=False)
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_call_s": t2 - t1, "second_call_s": t3 - t2,
                  "cache_dir": numba.config.CACHE_DIR}))
"""

_RUN_PROBE = r"""
import json, sys, time
from pathlib import Path
T = time.perf_counter
t0 = T()
import quadsmc.cli  # what the console script imports first
from quadsmc.studies.run import case_summary, write_results
from quadsmc.scenarios.schema import load
from quadsmc.scenarios.build import simulate
t1 = T()
sc = load(sys.argv[1], sets=json.loads(sys.argv[2]))
t2 = T()
res = simulate(sc)
t3 = T()
[case_summary(r) for r in res]
t4 = T()
write_results(res, Path(sys.argv[3]))
t5 = T()
print(json.dumps({"import": t1 - t0, "load_scenario": t2 - t1, "simulate": t3 - t2,
                  "metrics": t4 - t3, "write_results (metrics + trajectory.csv + json)": t5 - t4}))
"""


def _console_script() -> list[str]:
    exe = Path(sys.executable).parent / "quadsmc"
    if exe.is_file():
        return [str(exe)]
    found = shutil.which("quadsmc")
    return [found] if found else [sys.executable, "-m", "quadsmc.cli"]


def _run(cmd, env, timeout=900) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd[:3]))} ... exited {r.returncode}: "
                           f"{(r.stderr or r.stdout).strip()[-2000:]}")
    return wall, r


def _last_json(text: str) -> dict:
    return json.loads(text.strip().splitlines()[-1])


def measure_subprocesses(cfg: Config, tmp: Path, say=_say) -> dict:
    cache = tmp / "numba-cache"
    cache.mkdir()
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    say("jit: first kernel call in a fresh process, empty numba cache ...")
    _, r = _run([sys.executable, "-c", _JIT_PROBE, SCENARIO], env)
    probe = _last_json(r.stdout)
    files = sum(1 for p in cache.rglob("*") if p.is_file())
    jit = {"first_call_s": probe["first_call_s"], "import_s": probe["import_s"],
           "second_call_s": probe["second_call_s"], "cache_files_written": files,
           "what": "python -c: import quadsmc, build thesis-nominal (10 steps), time the first "
                   "run_batch call (compile + 10 steps) with NUMBA_CACHE_DIR an empty folder"}
    if files == 0:
        jit["warning"] = ("nothing was written to the empty cache folder: the kernel may have "
                          "been loaded from another cache, so this may not be a compile time")
    say(f"  {probe['first_call_s']:.3g} s")

    sets = list(cfg.run_sets)
    cmd = [*_console_script(), "run", SCENARIO, "--out", str(tmp / "run")]
    for s in sets:
        cmd += ["--set", s]
    say(f"warm run: {' '.join(cmd[-(3 + 2 * len(sets)):])} (twice, the second timed) ...")
    first, _ = _run(cmd, env)
    second, _ = _run(cmd, env)
    later = [_run(cmd, env)[0] for _ in range(cfg.later_runs)]
    _, r = _run([sys.executable, "-c", _RUN_PROBE, SCENARIO, json.dumps(sets),
                 str(tmp / "run-probe")], env)
    breakdown = _last_json(r.stdout)
    say(f"  {second:.3g} s")
    return {"jit_compile_s": probe["first_call_s"], "jit_compile": jit,
            "warm_run_s": second,
            "warm_run": {"command": "quadsmc " + " ".join(cmd[1:]).replace(str(tmp), "TMP"),
                         "first_run_s": first, "second_run_s": second, "later_runs_s": later,
                         "what": "wall time of the console script as a subprocess (interpreter "
                                 "start, imports, numba cache load, 20 s flight, metrics, "
                                 "trajectory.csv and metrics.json), the numba cache filled by "
                                 "the jit probe and the first run"},
            "warm_run_breakdown_s": breakdown}


# --- RotorPy ----------------------------------------------------------------------

def _peer(args: dict) -> dict:
    _, r = _run([sys.executable, str(PEER), json.dumps(args)], dict(os.environ), timeout=3600)
    return _last_json(r.stdout)


def measure_rotorpy(cfg: Config, say=_say, again=None) -> dict:
    """RotorPy's entries, each batch size and torch thread count in its own
    process (the fastest counts: with 2 threads, torch's many small parallel
    regions lose much of their speed whenever another job takes a core).
    ``again()``: the kernel's quadsmc_batch measurement repeated, called before
    and after every RotorPy run (``quadsmc_batch_adjacent``): the machine is
    shared, and the ratio of two speeds measured minutes apart mixes in the
    change of load."""
    import importlib.util
    if importlib.util.find_spec("rotorpy") is None:
        why = "RotorPy is not installed: pip install -e '.[bench]' (the optional extra)"
        return {"rotorpy_single": _skipped(why), "rotorpy_batch": _skipped(why), "versions": {}}
    say(f"RotorPy (own process): single {cfg.rotorpy_single_s:g} s, batches of "
        f"{', '.join(map(str, cfg.rotorpy_batch_ns))} for {cfg.rotorpy_batch_s:g} s (the best "
        f"compared), torch threads {', '.join(map(str, cfg.rotorpy_torch_threads))}; quadsmc_batch "
        f"timed again before and after each) ...")
    try:
        out = _peer({"single_s": cfg.rotorpy_single_s, "batch_n": [],
                     "batch_s": cfg.rotorpy_batch_s})
        runs, adjacent = {}, {}
        for n in cfg.rotorpy_batch_ns:
            for th in cfg.rotorpy_torch_threads:
                key = (int(n), int(th))
                before = again() if again else None
                r = _peer({"single_s": 0, "batch_n": [int(n)], "batch_s": cfg.rotorpy_batch_s,
                           "torch_threads": int(th)})
                after = again() if again else None
                runs[key] = r["rotorpy_batch"]
                adjacent[key] = [before, after]
                v = runs[key].get("vehicle_steps_per_s")
                say(f"  rotorpy_batch N = {n}, torch threads {th}: "
                    + (f"{v:.4g} vehicle-steps/s" if v else
                       f"skipped ({runs[key].get('skipped')})")
                    + (f"; quadsmc_batch before/after {before:.4g}/{after:.4g}" if again else ""))
    except Exception as err:  # noqa: BLE001 - recorded as the reason, never a number
        why = f"the RotorPy run failed: {type(err).__name__}: {err}"
        return {"rotorpy_single": _skipped(why), "rotorpy_batch": _skipped(why), "versions": {}}
    speed = {k: r.get("vehicle_steps_per_s") or 0.0 for k, r in runs.items()}
    best = max(speed, key=speed.get)
    runs_of = {}
    for k, r in runs.items():
        adj = [a for a in adjacent[k] if a]
        runs_of[f"{k[0]}/{k[1]}"] = {
            "vehicle_steps_per_s": r.get("vehicle_steps_per_s"),
            "core_loop_vehicle_steps_per_s": r.get("core_loop_vehicle_steps_per_s"),
            "quadsmc_batch_adjacent": adjacent[k],
            "quadsmc_batch_to_it_adjacent":
                (sum(adj) / len(adj)) / speed[k] if adj and speed[k] else None}
    ns = sorted({k[0] for k in runs})
    out["rotorpy_batch"] = {
        **runs[best], "batch_sizes_tried": ns, "best_batch_size": best[0],
        "torch_threads_tried": sorted({k[1] for k in runs}), "best_torch_threads": best[1],
        "by_batch_size": {str(n): max(speed[k] for k in runs if k[0] == n) or None for n in ns},
        "runs": runs_of, "adjacent": runs_of[f"{best[0]}/{best[1]}"]}
    if not speed[best]:
        out["rotorpy_batch"] = runs[best]          # skipped, with its reason
    v = out["rotorpy_single"].get("vehicle_steps_per_s")
    say("  rotorpy_single: " + (f"{v:.4g} vehicle-steps/s" if v else
                                f"skipped ({out['rotorpy_single'].get('skipped')})"))
    return out


# --- the whole run ----------------------------------------------------------------

def ratios(res: dict) -> dict:
    """Per entry: its speed over plain Python's, quadsmc_batch's over its."""
    def v(k):
        x = res.get(k, {}).get("vehicle_steps_per_s")
        return x if isinstance(x, (int, float)) and x > 0 and math.isfinite(x) else None
    pp, qb = v("plain_python"), v("quadsmc_batch")
    out = {}
    for k in KEYS:
        x = v(k)
        out[k] = {"to_plain_python": x / pp if x and pp else None,
                  "quadsmc_batch_to_it": qb / x if x and qb else None}
    for k in ("rotorpy_single", "rotorpy_batch"):
        core = res.get(k, {}).get("core_loop_vehicle_steps_per_s")
        if core and qb:
            out[k]["quadsmc_batch_to_core_loop"] = qb / core
    qs, c = v("quadsmc_single"), v("c_reference")
    out["quadsmc_single_to_c_reference"] = qs / c if qs and c else None
    rb = v("rotorpy_batch")          # rotorpy_batch is its best batch size
    out["quadsmc_batch_to_rotorpy_batch_best"] = qb / rb if qb and rb else None
    # the same ratios with the kernel timed right before and after the peer (mean)
    adj = [a for a in (res.get("c_reference") or {}).get("quadsmc_single_adjacent") or [] if a]
    out["quadsmc_single_to_c_reference_adjacent"] = (
        sum(adj) / len(adj) / c if adj and c else None)
    rbs = res.get("rotorpy_batch") or {}
    out["quadsmc_batch_to_rotorpy_batch_best_adjacent"] = (
        (rbs.get("adjacent") or {}).get("quadsmc_batch_to_it_adjacent"))
    return out


def targets(res: dict) -> list[dict]:
    """The issue's speed targets, judged on this run (None: not measured)."""
    def v(k):
        return res.get(k, {}).get("vehicle_steps_per_s")
    r = res["ratios"]
    rows = [("quadsmc_batch >= 5e6 vehicle-steps/s", v("quadsmc_batch"), 5e6),
            ("quadsmc_single >= 2e6 vehicle-steps/s", v("quadsmc_single"), 2e6),
            ("quadsmc_batch / plain_python >= 50", r["plain_python"]["quadsmc_batch_to_it"], 50.0),
            ("quadsmc_batch / rotorpy_batch >= 200", r["rotorpy_batch"]["quadsmc_batch_to_it"], 200.0),
            ("quadsmc_batch_turbulence / quadsmc_batch >= 0.75 (turbulence costs <= 25 %)",
             1.0 / r["quadsmc_batch_turbulence"]["quadsmc_batch_to_it"]
             if r["quadsmc_batch_turbulence"]["quadsmc_batch_to_it"] else None, 0.75)]
    out = [{"target": name, "value": val, "holds": None if val is None else bool(val >= lim)}
           for name, val, lim in rows]
    w = res.get("warm_run_s")
    out.append({"target": "warm_run_s <= 2 s", "value": w,
                "holds": None if w is None else bool(w <= 2.0)})
    return out


def run(out: Path, cfg: Config = Config(), progress=_say) -> dict:
    """Run everything in ``cfg``, write ``out/bench.json``, return its content."""
    from quadsmc.io import atomic_file, write_json
    say = progress or (lambda m: None)
    t_start = time.perf_counter()
    out = Path(out)
    res: dict = {"machine": _machine(), "config": asdict(cfg)}
    if cfg.quick:
        res["note"] = "quick configuration (a smoke test): tiny horizons and batch, numbers mean nothing"
    single, batch, turb, workload = measure_kernel(cfg, say)
    res["workload"] = workload
    res["plain_python"] = measure_plain_python(cfg, say)
    res["solve_ivp"] = measure_solve_ivp(cfg, say)
    res["quadsmc_single"], res["quadsmc_batch"] = single, batch
    res["quadsmc_batch_turbulence"] = turb
    peer = (measure_rotorpy(cfg, say, AGAIN["batch"]) if cfg.rotorpy else
            {k: _skipped("not requested") for k in ("rotorpy_single", "rotorpy_batch")})
    res["rotorpy_single"], res["rotorpy_batch"] = peer["rotorpy_single"], peer["rotorpy_batch"]
    res["rotorpy_versions"] = peer.get("versions", {})
    before = AGAIN["single"]()
    res["c_reference"] = measure_c_reference(cfg, say)
    if res["c_reference"].get("vehicle_steps_per_s"):
        res["c_reference"]["quadsmc_single_adjacent"] = [before, AGAIN["single"]()]
    res["gym_vector"] = measure_gym_vector(cfg, say)
    res["gym_vector_rates"] = measure_gym_vector(cfg, say, action="thrust_rates")
    if cfg.subprocess_timings:
        with tempfile.TemporaryDirectory(prefix="quadsmc-bench-") as tmp:
            res.update(measure_subprocesses(cfg, Path(tmp), say))
    else:
        res.update({"jit_compile_s": None, "warm_run_s": None})
    res["ratios"] = ratios(res)
    res["targets"] = targets(res)
    res["machine"]["loadavg_after"] = _loadavg()
    res["total_s"] = time.perf_counter() - t_start
    out.mkdir(parents=True, exist_ok=True)
    with atomic_file(out / "bench.json") as tmp_file:
        write_json(tmp_file, res)
    return res


# --- what the command line prints --------------------------------------------------------

LABELS = {"plain_python": "kernel source, interpreted",
          "solve_ivp": "scipy RK45, 1 kHz ZOH",
          "quadsmc_single": "compiled kernel",
          "quadsmc_batch": "compiled kernel",
          "quadsmc_batch_turbulence": "compiled kernel, drag + Dryden turbulence",
          "rotorpy_single": "RotorPy simulate",
          "rotorpy_batch": "RotorPy simulate_batch"}


def _g(v, fmt="{:.3g}") -> str:
    return "-" if v is None else fmt.format(v)


@dataclass(frozen=True)
class TableData:
    """A table of plain text (no markup) for the caller to print."""

    title: str
    columns: list
    rows: list
    styles: list | None = None


def tables(res: dict) -> list:
    """What to print: the speeds and ratios, the targets (:class:`TableData`),
    then the notes (plain strings)."""
    wl = res.get("workload", {})
    rows = []
    for k in KEYS:
        e, r = res[k], res["ratios"][k]
        if e.get("vehicle_steps_per_s") is None:
            rows.append([k, "-", "-", "skipped", "-", "-"])
            continue
        rows.append([k, str(e["vehicles"]), _g(e["simulated_s"]),
                     _g(e["vehicle_steps_per_s"], "{:,.0f}"), _g(r["to_plain_python"]),
                     _g(r["quadsmc_batch_to_it"])])
    t = TableData(f"{wl.get('scenario', SCENARIO)}: ASMC closed loop, RK4, "
                  f"{wl.get('control_rate_hz', 1000):g} Hz control; wall clock",
                  ["entry", "N", "sim [s]", "vehicle-steps/s", "/ plain Python",
                   "quadsmc_batch / it"], rows)
    verdict = {True: ("yes", "green"), False: ("no", "red"), None: ("not measured", "yellow")}
    g = TableData("targets (this run)", ["target", "measured", "holds"],
                  [[row["target"], _g(row["value"]), verdict[row["holds"]][0]]
                   for row in res["targets"]],
                  [[None, None, verdict[row["holds"]][1]] for row in res["targets"]])
    notes = ["entries: " + "; ".join(f"{k} = {v}" for k, v in LABELS.items())]
    notes += [f"{k} skipped: {res[k]['skipped']}" for k in KEYS
             if res[k].get("vehicle_steps_per_s") is None]
    for k in ("rotorpy_single", "rotorpy_batch"):
        core = res[k].get("core_loop_vehicle_steps_per_s")
        if core:
            notes.append(f"{k}: bare loop (step + trajectory + controller, no sensors or history) "
                         f"{core:,.0f} vehicle-steps/s; quadsmc_batch / it = "
                         f"{_g(res['ratios'][k].get('quadsmc_batch_to_core_loop'))}")
    if res.get("jit_compile_s") is not None:
        wr = res["warm_run"]
        later = "".join(f", {v:.3g}" for v in wr.get("later_runs_s", []))
        notes.append(f"jit_compile_s = {res['jit_compile_s']:.3g} (empty cache); warm_run_s = "
                     f"{res['warm_run_s']:.3g} ({wr['command']}; runs 1..n: "
                     f"{wr['first_run_s']:.3g}, {wr['second_run_s']:.3g}{later})")
        bd = res.get("warm_run_breakdown_s") or {}
        if bd:
            notes.append("warm run breakdown [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in bd.items()))
    cr = res.get("c_reference") or {}
    if cr.get("vehicle_steps_per_s"):
        notes.append(f"c_reference (plain C, -O3 -march=native): {cr['vehicle_steps_per_s']:,.0f} "
                     f"vehicle-steps/s; quadsmc_single / c_reference = "
                     f"{_g(res['ratios'].get('quadsmc_single_to_c_reference'))}; final position "
                     f"within {cr['final_pos_diff_vs_kernel_m']:.2g} m of the kernel's")
    elif cr:
        notes.append(f"c_reference skipped: {cr.get('skipped')}")
    rbb = res["ratios"].get("quadsmc_batch_to_rotorpy_batch_best")
    if rbb:
        by_n = res["rotorpy_batch"].get("by_batch_size") or {}
        notes.append(f"rotorpy_batch best batch size {res['rotorpy_batch'].get('best_batch_size')}, "
                     f"torch threads {res['rotorpy_batch'].get('best_torch_threads')} "
                     f"(" + ", ".join(f"N = {n}: {_g(v, '{:,.0f}')}" for n, v in by_n.items())
                     + f"): quadsmc_batch / rotorpy_batch_best = {rbb:.3g}; with quadsmc_batch "
                     f"timed next to it: "
                     f"{_g(res['ratios'].get('quadsmc_batch_to_rotorpy_batch_best_adjacent'))}")
    ca = res["ratios"].get("quadsmc_single_to_c_reference_adjacent")
    if ca:
        notes.append(f"quadsmc_single / c_reference with quadsmc_single timed next to it: "
                     f"{ca:.3g}")
    for key, what in (("gym_vector", "rotor speeds"), ("gym_vector_rates", "thrust and rates")):
        gv = res.get(key) or {}
        if gv.get("vehicle_steps_per_s"):
            notes.append(f"{key} ({gv['vehicles']} vehicles, Hover-v0, {what}, random "
                         f"actions): {gv['env_steps_per_s']:,.0f} env vehicle-steps/s = "
                         f"{gv['vehicle_steps_per_s']:,.0f} plant vehicle-steps/s "
                         f"(numba threads {gv['numba_threads']})")
    la = res["machine"].get("loadavg_before"), res["machine"].get("loadavg_after")
    notes.append(f"machine: {res['machine']['cpu']}, {res['machine']['cores']} cores, numba "
                 f"threads {res['machine']['numba_threads']}, load average before/after "
                 f"{_g(la[0][0] if la[0] else None, '{:.2f}')}/{_g(la[1][0] if la[1] else None, '{:.2f}')}")
    if res.get("note"):
        notes.append(res["note"])
    return [t, g, *notes]
