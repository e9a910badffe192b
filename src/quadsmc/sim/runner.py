"""From a scenario to typed results: build the kernel's arrays, run, unpack."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from ..control.layout import N_C
from ..disturbance import NO_DISTURBANCE, N_DIST, StepDisturbance
from ..errors import QuadsmcError
from ..params import N_AIRFRAME
from ..reference import N_REF
from ..scenarios.schema import Scenario
from ..state import MODEL_CODES, NX, pack
from .kernel import simulate_batch
from .layout import (ACTUATOR_CODES, CFG_ACTUATOR, CFG_ALLOC, CFG_CTRL, CFG_GROUND, CFG_LAW,
                     CFG_MODEL, CFG_SATURATE, CFG_SWITCH, COLUMNS, N_CFG, N_COL, N_ENV,
                     STATUS_NAMES)


@dataclass(frozen=True)
class SimResult:
    """One flight: its case name, status, the valid part of its trajectory."""

    case: str
    status: str                 # finished | diverged | left-envelope
    data: pd.DataFrame          # columns of sim.layout.COLUMNS, valid rows only
    seed: int
    scenario: Scenario = field(repr=False)
    plant: dict = field(default_factory=dict)

    @property
    def t_end(self) -> float:
        return float(self.data["t"].iloc[-1]) if len(self.data) else 0.0


@dataclass
class Batch:
    """The kernel's inputs for a list of flights."""

    names: list[str]
    x0: np.ndarray
    P: np.ndarray
    C: np.ndarray
    R: np.ndarray
    D: np.ndarray
    cfg: np.ndarray
    env: np.ndarray
    dt: float
    n_steps: int
    ctrl_every: int
    log_every: int

    PER_VEHICLE = ("x0", "P", "C", "R", "D", "cfg")

    def __len__(self) -> int:
        return self.x0.shape[0]

    def take(self, idx) -> "Batch":
        """The vehicles ``idx`` (an index array or slice) as a new batch."""
        parts = {k: np.ascontiguousarray(getattr(self, k)[idx]) for k in self.PER_VEHICLE}
        names = list(np.asarray(self.names, dtype=object)[idx])
        return replace(self, names=names, **parts)

    @staticmethod
    def concat(batches: list["Batch"]) -> "Batch":
        """One batch of several with the same timing (dt, steps, rates)."""
        first = batches[0]
        for b in batches[1:]:
            if (b.dt, b.n_steps, b.ctrl_every, b.log_every) != (
                    first.dt, first.n_steps, first.ctrl_every, first.log_every):
                raise QuadsmcError("batches to concatenate need the same dt, duration, "
                                   "control rate and log rate")
        parts = {k: np.concatenate([getattr(b, k) for b in batches]) for k in Batch.PER_VEHICLE}
        return replace(first, names=[n for b in batches for n in b.names], **parts)


def _steps(sc: Scenario) -> tuple[int, int, int]:
    n_steps = int(round(sc.duration / sc.dt))
    rate = sc.setting("control_rate")
    ctrl_every = 1 if rate == 0 else max(1, int(round(1.0 / (rate * sc.dt))))
    if rate and abs(ctrl_every * sc.dt * rate - 1.0) > 1e-6:
        raise QuadsmcError(f"control_rate = {rate}: 1/control_rate must be a multiple of "
                           f"dt = {sc.dt}")
    log_every = 1 if not sc.log_dt else max(1, int(round(sc.log_dt / sc.dt)))
    return n_steps, ctrl_every, log_every


def initial_state(sc: Scenario) -> np.ndarray:
    model = sc.setting("model")
    try:
        return pack(model, **sc.initial)
    except ValueError as err:
        raise QuadsmcError(f"initial: {err}") from None


def build_batch(sc: Scenario) -> Batch:
    cases = sc.case_list()
    n = len(cases)
    n_steps, ctrl_every, log_every = _steps(sc)
    ctrl = sc.controller.config()
    kind, law, sw, alloc = ctrl.codes()
    C1 = ctrl.to_array(sc.controller_model(), sc.gains(), seed=sc.seed)
    cfg = np.zeros((n, N_CFG), dtype=np.int64)
    cfg[:, CFG_MODEL] = MODEL_CODES[sc.setting("model")]
    cfg[:, CFG_ACTUATOR] = ACTUATOR_CODES[sc.setting("actuator")]
    cfg[:, CFG_GROUND] = int(sc.setting("ground"))
    cfg[:, CFG_CTRL], cfg[:, CFG_LAW], cfg[:, CFG_SWITCH] = kind, law, sw
    cfg[:, CFG_SATURATE] = int(sc.saturate)
    cfg[:, CFG_ALLOC] = alloc
    P = np.zeros((n, N_AIRFRAME))
    D = np.zeros((n, N_DIST))
    base_d = sc.disturbance or NO_DISTURBANCE
    for i, case in enumerate(cases):
        P[i] = sc.airframe(case.plant).to_array()
        d = base_d if case.disturbance is None else StepDisturbance(
            **{**(sc.disturbance or StepDisturbance()).model_dump(), **case.disturbance})
        D[i] = d.to_array()
    x0 = np.tile(initial_state(sc), (n, 1))
    env = np.array([sc.envelope.max_tilt, sc.envelope.max_pos, sc.envelope.max_vel])
    assert env.shape == (N_ENV,) and x0.shape[1] == NX
    return Batch([c.name for c in cases], x0, P, np.tile(C1, (n, 1)),
                 np.tile(sc.reference.to_array(), (n, 1)), D, cfg, env,
                 sc.dt, n_steps, ctrl_every, log_every)


def run_batch(b: Batch, reference: bool = False, log: bool = True):
    """Run the kernel (or, with ``reference``, its plain-Python twin).

    Returns ``(log, status, n_valid)``: log[i, :n_valid[i]] are vehicle i's
    valid rows (``log=False``: no rows are kept, n_valid counts them)."""
    n = b.x0.shape[0]
    n_log = b.n_steps // b.log_every + 1 if (b.log_every > 0 and log) else 0
    try:
        rows = np.full((n, n_log, N_COL), np.nan)
    except (MemoryError, ValueError):
        # the callers estimate this first (quadsmc.memory); a one-line error, not a traceback
        raise QuadsmcError(f"kernel log of {n} vehicle(s) x {n_log} rows x {N_COL} columns "
                           f"({n * n_log * N_COL * 8 / 2 ** 30:.3g} GB): not enough memory; "
                           f"shorten duration, raise log_dt or run fewer cases") from None
    status = np.zeros(n, dtype=np.int64)
    n_valid = np.zeros(n, dtype=np.int64)
    fn = simulate_batch.py_func if reference else simulate_batch
    assert b.C.shape[1] == N_C and b.R.shape[1] == N_REF
    fn(b.x0, b.P, b.C, b.R, b.D, b.cfg, b.env, b.dt, b.n_steps, b.ctrl_every, b.log_every,
       rows, status, n_valid)
    return rows, status, n_valid


def simulate(sc: Scenario, reference: bool = False) -> list[SimResult]:
    """Every case of a scenario as one batch; one result per case."""
    b = build_batch(sc)
    log, status, n_valid = run_batch(b, reference=reference)
    out = []
    for i, (name, case) in enumerate(zip(b.names, sc.case_list())):
        df = pd.DataFrame(log[i, :n_valid[i]], columns=list(COLUMNS))
        out.append(SimResult(name, STATUS_NAMES[int(status[i])], df, sc.seed, sc, dict(case.plant)))
    return out
