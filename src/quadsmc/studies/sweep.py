"""``quadsmc sweep``: a scenario over a grid of parameters (and Monte Carlo
draws), one row of status and metrics per case, and a robustness map.

Grid axes (``--grid``), ``name=lo:hi:n`` (``n`` points of ``linspace``) or
``name=v1,v2,...``:

* ``mass``: the plant's mass [kg] (a plant override: the controller keeps
  what it believes, ``controller.model`` or the nominal airframe);
* ``wind``: a step disturbance of that size on the roll, pitch, yaw and z
  channels [rad/s^2, m/s^2], from the scenario's ``disturbance.t0``/``t1``
  (5 s to 15 s when the scenario has none); it replaces the scenario's sizes;
* ``turbulence``: the continuous turbulence level, ``light``, ``moderate``,
  ``severe`` (or ``none``): ``wind.model`` Dryden (von Karman where the
  scenario's wind is von Karman) with ``wind.intensity`` set; the airframe
  needs drag (``params.preset = "physical-drag"``, docs/wind.md);
* ``gust``: the amplitude [m/s] of 1-cosine gusts on x and y (``wind.model =
  "gust"``, ``wind.amplitude = [v, v, 0]``, the scenario's gust timing and
  length when it has a gust, else the [wind] defaults);
* any scenario field path, e.g. ``params.Ixx`` (plant *and* controller model,
  as ``--set params.Ixx=...`` would) or ``controller.lam.z``: a ``--set``
  override per case.  Fields that set the timing or the envelope of the whole
  batch (``dt``, ``duration``, ``control_rate``, ``log_dt``, ``mode`` between
  modes of different rates, ``envelope.*``) are refused: the cases of one
  batch share them.

Monte Carlo (``--monte-carlo N --seed S``): N draws per grid point (N cases
when there is no grid) from ``numpy.random.default_rng(S)``, drawn for every
case at once in case order, so the draws do not depend on chunking or
resuming.  Each draw perturbs the plant's mass and each of Ixx, Iyy, Izz by an
independent factor uniform in [1 - 0.2, 1 + 0.2] (on top of the grid's
values) and, when the grid has no ``wind`` axis, sets a wind step of a size
uniform in [-1.8, 1.8] (the thesis's wind) on all four channels.  The factors,
the wind and the resulting plant values are columns of the results.

The scenario's own ``[[cases]]`` are not swept (the grid defines the cases);
its base settings, ``--set`` overrides and ``--mode`` are.

Metrics: flights are logged at 100 Hz (``log_dt = 0.01`` s, or every step if
``dt`` is larger) and :func:`quadsmc.metrics.flight_metrics` of every channel
is computed from that log (``band`` and ``t_from`` from the scenario's
``[metrics]``), flattened to columns ``<channel>_<metric>`` (``z_settling_time``,
``x_max_abs_error``, ...), plus ``pos_max_error`` = the largest of x, y and z's
``max_abs_error`` [m].  The log is dropped once its metrics are computed.  For
a flight that diverged or left the envelope the metrics cover its valid part;
``t_end`` is the time of its last logged sample.

Status: :func:`quadsmc.status.flight_status` of each case (the kernel's
``finished``/``diverged``/``left-envelope``, and ``grounded``, ``saturated``,
``off-track`` judged on the trajectory); the map marks every case whose status
is not ``finished`` as failed.

Resuming: every finished chunk of cases is written atomically (a temporary
name, then ``os.replace``) as ``DIR/.parts/<key>/part-<first case>.parquet``,
where ``key`` is a hash of the sweep's definition (the resolved scenario, the
axes, the Monte Carlo settings and the package's source).  A sweep started
again runs only the cases no part holds; at the end the parts are joined in
case order into ``DIR/results.parquet`` (atomically) and the map is drawn.
Parts of other definitions are removed once a sweep completes in ``DIR``.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import shutil
import time
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import QuadsmcError
from ..io import atomic_file, on_out, save_png
from .. import memory, outputs
from .common import LOG_BUDGET, SWEEP_LOG_DT, source_hash, timing, toml_value
from ..status import FAILED, STATUSES

DEFAULT_CHUNK = 256          # vehicles per batch
MC_MASS = 0.2                # mass factor uniform in [1 - MC_MASS, 1 + MC_MASS]
MC_INERTIA = 0.2             # Ixx, Iyy, Izz factors likewise, independently
MC_WIND = 1.8                # wind size uniform in [-MC_WIND, MC_WIND] (no wind axis)
DEFAULT_METRIC = "pos_max_error"
MAP_NAME = "robustness-map.png"
RESULTS_NAME = "results.parquet"
SPEC_NAME = "sweep.json"
FORMAT = 1                   # bump when the meaning of a part changes
MAX_CASES = 1_000_000        # cases per sweep at most
SWEEP_FILES = (".parts/", RESULTS_NAME, SPEC_NAME, MAP_NAME)   # what the manifest lists

KNOWN_AXES = {
    "mass": "plant mass [kg]",
    "wind": "wind step on roll, pitch, yaw, z [rad/s², m/s²]",
    "turbulence": "turbulence level (MIL-F-8785C)",
    "gust": "1-cosine gust on x and y [m/s]",
}
TURBULENCE_LEVELS = ("none", "light", "moderate", "severe")
#: axes that become per-combination --set overrides (with the scenario fields)
SET_AXES = ("turbulence", "gust")
# fields a case may not change: the batch shares them (or they are not scenario data)
_BATCH_WIDE = ("dt", "duration", "control_rate", "log_dt", "envelope", "cases")
MC_COLUMNS = ("mc_draw", "mc_mass_factor", "mc_Ixx_factor", "mc_Iyy_factor", "mc_Izz_factor")
PLANT_COLUMNS = ("plant_m", "plant_Ixx", "plant_Iyy", "plant_Izz")


# --------------------------------------------------------------------------- #
# axes
# --------------------------------------------------------------------------- #
@dataclass(frozen=True)
class Axis:
    """One grid axis: its name, its values (floats, or for a scenario field
    also booleans/strings), and the text it came from."""

    name: str
    values: tuple
    spec: str

    @property
    def numeric(self) -> bool:
        return all(isinstance(v, float) for v in self.values)

    @property
    def kind(self) -> str:
        return self.name if self.name in KNOWN_AXES else "field"

    def label(self) -> str:
        return KNOWN_AXES.get(self.name, self.name)


def _number(text: str, spec: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise QuadsmcError(f"--grid {spec!r}: {what} {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise QuadsmcError(f"--grid {spec!r}: {what} {text.strip()!r} is not finite")
    return v


def _value(text: str, spec: str):
    """A list item: a number, else a TOML value (true, "tanh"), else a word."""
    text = text.strip()
    if not text:
        raise QuadsmcError(f"--grid {spec!r}: empty value in the list")
    try:
        return _number(text, spec, "value")
    except QuadsmcError:
        pass
    try:
        v = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    if isinstance(v, float) and not math.isfinite(v):
        raise QuadsmcError(f"--grid {spec!r}: value {text!r} is not finite")
    if isinstance(v, (dict, list)):
        raise QuadsmcError(f"--grid {spec!r}: value {text!r}: tables and arrays are not "
                           f"axis values")
    return float(v) if isinstance(v, int) and not isinstance(v, bool) else v


def parse_axis(spec: str) -> Axis:
    """``name=lo:hi:n`` or ``name=v1,v2,...`` as an :class:`Axis`."""
    if "=" not in spec:
        raise QuadsmcError(f"--grid {spec!r}: expected name=lo:hi:n or name=v1,v2,..., "
                           f"e.g. mass=0.1:7:20")
    name, rhs = (s.strip() for s in spec.split("=", 1))
    if not name or any(not p for p in name.split(".")) or any(c.isspace() for c in name):
        raise QuadsmcError(f"--grid {spec!r}: the axis needs a name (mass, wind or a "
                           f"scenario field such as params.Ixx)")
    if not rhs:
        raise QuadsmcError(f"--grid {spec!r}: no values after '='")
    if ":" in rhs and "," not in rhs:
        parts = rhs.split(":")
        if len(parts) != 3:
            raise QuadsmcError(f"--grid {spec!r}: a range is lo:hi:n (three parts), "
                               f"e.g. mass=0.1:7:20")
        lo, hi = _number(parts[0], spec, "lo"), _number(parts[1], spec, "hi")
        try:
            n = int(parts[2])
        except ValueError:
            raise QuadsmcError(f"--grid {spec!r}: n = {parts[2].strip()!r} is not a whole "
                               f"number") from None
        if n < 1:
            raise QuadsmcError(f"--grid {spec!r}: n = {n}: needs at least 1 point")
        if n > MAX_CASES:
            raise QuadsmcError(f"--grid {spec!r}: n = {n}: too many points (a sweep has at "
                               f"most {MAX_CASES:,} cases)")
        if n > 1 and lo == hi:
            raise QuadsmcError(f"--grid {spec!r}: lo = hi gives {n} equal points")
        values = tuple(float(v) for v in np.linspace(lo, hi, n))
    else:
        values = tuple(_value(v, spec) for v in rhs.split(","))
    if len(set((type(v), v) for v in values)) != len(values):
        raise QuadsmcError(f"--grid {spec!r}: repeated value")
    ax = Axis(name, values, spec)
    if name == "turbulence":
        bad = [v for v in values if v not in TURBULENCE_LEVELS]
        if bad:
            raise QuadsmcError(f"--grid {spec!r}: turbulence level {bad[0]!r}: allowed: "
                               f"{', '.join(TURBULENCE_LEVELS)}")
        return ax
    if ax.kind != "field" and not ax.numeric:
        raise QuadsmcError(f"--grid {spec!r}: {name} takes numbers")
    if name == "mass" and min(values) <= 0:
        raise QuadsmcError(f"--grid {spec!r}: mass must be > 0 kg")
    return ax


def parse_grid(specs: list[str]) -> list[Axis]:
    axes = [parse_axis(s) for s in specs]
    seen: set[str] = set()
    for a in axes:
        if a.name in seen:
            raise QuadsmcError(f"--grid {a.spec!r}: axis {a.name!r} given twice")
        seen.add(a.name)
    fields = [a.name for a in axes if a.kind == "field"]
    for a, b in itertools.permutations(fields, 2):
        if b.startswith(a + "."):
            raise QuadsmcError(f"--grid {b}: overlaps the axis {a}")
    winds = [a.name for a in axes if a.kind in SET_AXES] + [f for f in fields if
                                                            f in ("wind", "wind.model")]
    if len(winds) > 1:
        raise QuadsmcError(f"--grid {winds[1]}: overlaps the axis {winds[0]} (both set the "
                           f"[wind] model); sweep one of them")
    return axes


# --------------------------------------------------------------------------- #
# the plan: every case's parameters and kernel inputs
# --------------------------------------------------------------------------- #
@dataclass
class Plan:
    scenario: object               # the base Scenario (sweep log rate, no [[cases]])
    label: str                     # the scenario as given
    axes: list[Axis]
    monte_carlo: int
    seed: int
    cases: pd.DataFrame            # one row per case: its parameters
    combos: list                   # scenarios of the field-axis combinations
    combo_of_case: np.ndarray
    combo_batch: object            # one vehicle per combination
    P: np.ndarray                  # the plant of every case
    D: np.ndarray                  # the disturbance of every case
    key: str
    dropped_cases: int = 0
    metric_columns: tuple = field(default_factory=tuple)

    def __len__(self) -> int:
        return len(self.cases)

    def take(self, idx: np.ndarray) -> "Plan":
        """The cases ``idx`` as a plan of their own (their rows, plants,
        disturbances and only the combinations they use): what one task of a
        cluster run needs, so that no worker is sent the whole plan.  Case
        numbers are kept (the ``case`` column), so its parts are the parts of
        ``run_chunk(self, idx)``."""
        used, inv = np.unique(self.combo_of_case[idx], return_inverse=True)
        return replace(self, cases=self.cases.iloc[idx].reset_index(drop=True),
                       combos=[self.combos[c] for c in used], combo_of_case=inv,
                       combo_batch=self.combo_batch.take(used),
                       P=np.ascontiguousarray(self.P[idx]), D=np.ascontiguousarray(self.D[idx]))


def metric_columns() -> tuple[str, ...]:
    """The flattened metric columns, in order (from flight_metrics itself)."""
    from ..metrics import flight_metrics
    from ..sim.layout import COMMON_COLUMNS
    df = pd.DataFrame(np.zeros((3, len(COMMON_COLUMNS))), columns=list(COMMON_COLUMNS))
    df["t"] = [0.0, 1.0, 2.0]
    cols = [f"{ch}_{k}" for ch, m in flight_metrics(df).items() for k in m]
    return tuple(cols) + ("pos_max_error",)


def result_columns(metrics: tuple[str, ...]) -> tuple[str, ...]:
    return ("status", "t_end") + metrics


def plan_sweep(scenario: str, sets: list[str] | None = None, mode: str | None = None,
               grid: list[str] | None = None, monte_carlo: int = 0, seed: int = 0,
               max_memory=None) -> Plan:
    """Parse and check everything, and resolve every case's kernel inputs.
    The case count and the memory are checked from the axis sizes, before any
    value is built."""
    from ..disturbance import StepDisturbance
    from ..params import A_IXX, A_IYY, A_IZZ, A_M
    # (case column, airframe field, kernel slot, draw) of the Monte Carlo plant
    mc_plant = tuple(zip(PLANT_COLUMNS, ("m", "Ixx", "Iyy", "Izz"), (A_M, A_IXX, A_IYY, A_IZZ),
                         ("mc_mass_factor", "mc_Ixx_factor", "mc_Iyy_factor", "mc_Izz_factor")))
    from ..scenarios.schema import apply_overrides, load, validate
    from ..scenarios.build import build_batch
    from ..sim.runner import Batch

    axes = parse_grid(list(grid or []))
    if monte_carlo < 0:
        raise QuadsmcError(f"--monte-carlo {monte_carlo}: must be >= 0")
    if seed < 0:
        raise QuadsmcError(f"--seed {seed}: must be >= 0")
    if not axes and monte_carlo == 0:
        raise QuadsmcError("nothing to sweep: give --grid name=lo:hi:n (e.g. mass=0.1:7:20) "
                           "and/or --monte-carlo N")
    n_cases = math.prod(len(a.values) for a in axes) * max(monte_carlo, 1)
    if n_cases > MAX_CASES:
        raise QuadsmcError(f"{n_cases} cases: too many (at most {MAX_CASES:,} per sweep)")
    memory.check(sweep_bytes(n_cases), max_memory, f"sweep of {n_cases} cases",
                 "fewer grid points or Monte Carlo draws")
    raw = load(scenario, sets=sets, mode=mode, shadow_check=False)   # its cases are not swept
    sc = validate({**raw.model_dump(), "cases": [],
                   "log_dt": SWEEP_LOG_DT if raw.dt < SWEEP_LOG_DT else None}, scenario)
    base = build_batch(sc)
    columns = metric_columns()
    taken = set(result_columns(columns)) | set(MC_COLUMNS) | set(PLANT_COLUMNS) | {
        "case", "mc_wind"}
    for a in axes:
        if a.name in taken:
            raise QuadsmcError(f"--grid {a.spec!r}: {a.name!r} is a results column; not an "
                               f"axis")

    # scenarios of the field axes' combinations, checked against the batch's timing
    field_axes = [a for a in axes if a.kind == "field" or a.kind in SET_AXES]
    for a in field_axes:
        if a.kind != "field":
            continue
        root = a.name.split(".")[0]
        if root in _BATCH_WIDE:
            raise QuadsmcError(f"--grid {a.name}: {root} is shared by every case of a batch; "
                               f"sweep it with separate commands (--set {a.name}=...)")
    combos, combo_batches = [], []
    data0 = sc.model_dump()
    for values in itertools.product(*(a.values for a in field_axes)):
        sets_c = [s for a, v in zip(field_axes, values) for s in _axis_sets(a, v, sc)]
        where = ", ".join(f"{a.name} = {v}" for a, v in zip(field_axes, values))
        if sets_c:
            try:
                sc_c = validate(apply_overrides(data0, sets_c), "scenario")
            except QuadsmcError as err:
                raise QuadsmcError(f"--grid ({where}): {str(err).removeprefix('scenario: ')}"
                                   ) from None
        else:
            sc_c = sc
        b = build_batch(sc_c) if sets_c else base
        if timing(b) != timing(base):
            raise QuadsmcError(f"--grid ({where}): changes the time step, duration, control "
                               f"rate, log rate or envelope; the cases of a batch share them")
        combos.append(sc_c)
        combo_batches.append(b)
    combo_batch = Batch.concat(combo_batches)

    # the case table: axes in order (the first slowest), Monte Carlo draws innermost
    shape = [len(a.values) for a in axes]
    n_draws = max(monte_carlo, 1)
    n = int(np.prod(shape, dtype=np.int64)) * n_draws
    if n > MAX_CASES:       # checked above from the axis sizes; kept as a guard
        raise QuadsmcError(f"{n} cases: too many (at most {MAX_CASES:,} per sweep)")
    idx = np.indices(shape + [n_draws]).reshape(len(shape) + 1, -1) if shape else \
        np.arange(n_draws)[None, :]
    cases = {"case": np.arange(n, dtype=np.int64)}
    for k, a in enumerate(axes):
        vals = np.asarray(a.values, dtype=float if a.numeric else object)[idx[k]]
        cases[a.name] = vals if a.numeric else np.array([str(v) for v in vals], dtype=object)
    strides = np.cumprod([1] + [len(a.values) for a in field_axes][::-1])[::-1][1:]
    combo_of_case = np.zeros(n, dtype=np.int64)
    for s, a in zip(strides, field_axes):
        combo_of_case += s * idx[axes.index(a)]

    mass_ax = next((k for k, a in enumerate(axes) if a.name == "mass"), None)
    wind_ax = next((k for k, a in enumerate(axes) if a.name == "wind"), None)
    draws = None
    if monte_carlo:
        u = np.random.default_rng(seed).uniform(size=(n, 5))
        draws = {"mc_draw": idx[-1].astype(np.int64),
                 "mc_mass_factor": 1.0 + MC_MASS * (2.0 * u[:, 0] - 1.0),
                 "mc_Ixx_factor": 1.0 + MC_INERTIA * (2.0 * u[:, 1] - 1.0),
                 "mc_Iyy_factor": 1.0 + MC_INERTIA * (2.0 * u[:, 2] - 1.0),
                 "mc_Izz_factor": 1.0 + MC_INERTIA * (2.0 * u[:, 3] - 1.0)}
        if wind_ax is None:
            draws["mc_wind"] = MC_WIND * (2.0 * u[:, 4] - 1.0)
        cases.update(draws)

    # every case's plant and disturbance arrays, through the Scenario API: one
    # validated airframe per combination and mass; the Monte Carlo factors
    # scale its m and inertias, which no other slot of the kernel's array
    # depends on (the mixer is geometry and b, d), and keep them positive
    P = np.ascontiguousarray(combo_batch.P[combo_of_case])
    D = np.ascontiguousarray(combo_batch.D[combo_of_case])
    if mass_ax is not None or draws is not None:
        mass = cases["mass"].tolist() if mass_ax is not None else [None] * n
        groups: dict = {}
        for i, key in enumerate(zip(combo_of_case.tolist(), mass)):
            groups.setdefault(key, []).append(i)
        if draws is not None:
            plants = {c: np.empty(n) for c in PLANT_COLUMNS}
        for (c, m), rows in groups.items():
            rows = np.asarray(rows)
            try:
                af = combos[c].airframe({} if m is None else {"m": float(m)})
            except QuadsmcError as err:
                raise QuadsmcError(f"case {rows[0]} ({_describe(cases, axes, rows[0])}): "
                                   f"{err}") from None
            P[rows] = af.to_array()
            if draws is not None:
                for col, f, slot, factor in mc_plant:
                    plants[col][rows] = P[rows, slot] = getattr(af, f) * draws[factor][rows]
        if draws is not None:
            cases.update(plants)
    wind = cases["wind"] if wind_ax is not None else (
        draws["mc_wind"] if draws is not None else None)
    if wind is not None:
        for c, sc_c in enumerate(combos):
            rows = np.flatnonzero(combo_of_case == c)
            d = sc_c.disturbance
            D[rows] = StepDisturbance.wind_rows(wind[rows], *((d.t0, d.t1) if d else (5.0, 15.0)))

    table = pd.DataFrame(cases)
    key = _key(sc, axes, monte_carlo, seed)
    return Plan(sc, scenario, axes, monte_carlo, seed, table, combos, combo_of_case,
                combo_batch, P, D, key, dropped_cases=len(raw.cases), metric_columns=columns)


def _axis_sets(a: Axis, v, sc) -> list[str]:
    """The ``--set`` overrides of value ``v`` of a field, turbulence or gust axis."""
    if a.kind == "turbulence":
        if v == "none":
            return ['wind.model="none"']
        model = "von-karman" if sc.wind.model == "von-karman" else "dryden"
        return [f'wind.model="{model}"', f'wind.intensity="{v}"']
    if a.kind == "gust":
        return ['wind.model="gust"', f"wind.amplitude=[{v!r}, {v!r}, 0.0]"]
    return [f"{a.name}={toml_value(v)}"]


def _describe(cases: dict, axes: list[Axis], i: int) -> str:
    return ", ".join(f"{a.name} = {cases[a.name][i]}" for a in axes) or "draw"


def _key(sc, axes: list[Axis], monte_carlo: int, seed: int) -> str:
    spec = {"format": FORMAT, "scenario": sc.model_dump(mode="json"),
            "axes": [[a.name, [[type(v).__name__, v] for v in a.values]] for a in axes],
            "monte_carlo": [monte_carlo, seed, MC_MASS, MC_INERTIA, MC_WIND] if monte_carlo
            else None, "log_dt": SWEEP_LOG_DT, "source": source_hash()}
    return hashlib.sha256(json.dumps(spec, sort_keys=True, default=str).encode()).hexdigest()


# --------------------------------------------------------------------------- #
# running
# --------------------------------------------------------------------------- #
def chunk_batch(plan: Plan, idx: np.ndarray):
    """The cases ``idx`` as one kernel batch."""
    b = plan.combo_batch.take(plan.combo_of_case[idx])
    return replace(b, names=[f"case{i}" for i in plan.cases["case"].to_numpy()[idx]],
                   P=np.ascontiguousarray(plan.P[idx]), D=np.ascontiguousarray(plan.D[idx]))


def _status_key(sc) -> tuple:
    """What a case's status and metrics depend on besides its log."""
    return (sc.metrics.band, sc.metrics.t_from, bool(sc.setting("ground")),
            sc.setting("actuator"), sc.envelope.max_tracking_error)


def _blocks(n_valid: np.ndarray, key: np.ndarray, t_rows: np.ndarray):
    """The chunk's cases in blocks that share their log length, their
    :func:`_status_key` and their sample times: index arrays."""
    for nv, k in sorted(set(zip(n_valid.tolist(), key.tolist()))):
        left = np.flatnonzero((n_valid == nv) & (key == k))
        while left.size:
            same = np.all(t_rows[left, :nv] == t_rows[left[0], :nv], axis=1)
            yield left[same]
            left = left[~same]


def run_chunk(plan: Plan, idx: np.ndarray) -> pd.DataFrame:
    """Run the cases ``idx``; their parameter rows with status and metrics.

    Status and metrics are computed on blocks of cases at once
    (:func:`quadsmc.status.flight_status_rows`,
    :func:`quadsmc.metrics.flight_metrics_rows`): each case's figures are
    bit-identical to those of its flight judged alone."""
    from ..metrics import FLIGHT_COLUMNS, flight_metrics_rows
    from ..params import A_WMAX
    from ..sim.layout import STATUS_NAMES
    from ..sim.runner import run_batch
    from ..status import flight_status_rows

    b = chunk_batch(plan, idx)
    rows, status, n_valid = run_batch(b, log=True)
    col = {c: i for i, c in enumerate(b.columns)}
    wanted = FLIGHT_COLUMNS + ("saturated", "w1", "w2", "w3", "w4")
    n_valid = np.asarray(n_valid, dtype=np.int64)
    combos = plan.combo_of_case[idx]
    keys = {}
    key = np.array([keys.setdefault(_status_key(plan.combos[c]), len(keys)) for c in combos])
    out = {c: np.full(len(idx), np.nan) for c in plan.metric_columns}
    out["t_end"] = np.where(n_valid > 0, rows[np.arange(len(idx)), np.maximum(n_valid - 1, 0), 0],
                            0.0)
    kernel = [STATUS_NAMES[int(s)] for s in status]
    st = list(kernel)
    for blk in _blocks(n_valid, key, rows[:, :, 0]):
        nv, sc_c = int(n_valid[blk[0]]), plan.combos[combos[blk[0]]]
        t = rows[blk[0], :nv, 0].copy()
        series = {c: np.ascontiguousarray(rows[blk, :nv, col[c]]) for c in wanted}
        # the kernel's status judged on the trajectory (grounded, saturated, off-track)
        for j, s in zip(blk, flight_status_rows([kernel[j] for j in blk], t, series, sc_c,
                                                plan.P[idx[blk], A_WMAX])):
            st[j] = s
        if nv < 2:
            continue
        m = flight_metrics_rows(t, series, band=sc_c.metrics.band, t_from=sc_c.metrics.t_from)
        for ch, d in m.items():
            for k, v in d.items():
                if (c := f"{ch}_{k}") in out:
                    out[c][blk] = v
    errs = np.stack([out[f"{c}_max_abs_error"] for c in ("x", "y", "z")])
    fin = np.all(np.isfinite(errs), axis=0)
    out["pos_max_error"][fin] = np.max(errs[:, fin], axis=0)
    del rows
    part = plan.cases.iloc[idx].reset_index(drop=True)
    res = pd.DataFrame({"status": pd.Series(st, dtype=object), "t_end": out["t_end"],
                        **{c: out[c] for c in plan.metric_columns}})
    return pd.concat([part, res], axis=1)


def _run_part(_, sub: Plan) -> pd.DataFrame:
    """A cluster task: every case of a plan of one chunk (:meth:`Plan.take`)."""
    return run_chunk(sub, np.arange(len(sub)))


def _atomic_parquet(df: pd.DataFrame, path: Path) -> None:
    with atomic_file(path) as tmp:
        df.to_parquet(tmp, index=False)


def _load_parts(folder: Path, n: int) -> list[pd.DataFrame]:
    """Finished parts (an unreadable one is removed: its cases run again)."""
    parts, seen = [], np.zeros(n, dtype=bool)
    for f in sorted(folder.glob("part-*.parquet")):
        try:
            df = pd.read_parquet(f)
            case = df["case"].to_numpy()
            if case.size and (case.min() < 0 or case.max() >= n):
                raise ValueError("case index out of range")
        except Exception:  # noqa: BLE001 - a torn or foreign file: run its cases again
            f.unlink(missing_ok=True)
            continue
        keep = ~seen[case]
        seen[case] = True
        parts.append(df if keep.all() else df[keep])
    return parts


def sweep_bytes(n_cases: int) -> int:
    """Peak memory of a sweep of ``n_cases`` (estimate): per case its plant and
    disturbance rows, its row of parameters and of results (the parts and
    their join), and one chunk's kernel log (at most LOG_BUDGET, and its copy)."""
    from ..disturbance import N_DIST
    from ..params import N_AIRFRAME
    per_case = 8 * (2 * (N_AIRFRAME + N_DIST) + 3 * (len(metric_columns()) + 16)) + 512
    return n_cases * per_case + 2 * LOG_BUDGET


def check_out(out: Path) -> None:
    """An output folder a sweep may write (see :mod:`quadsmc.outputs`)."""
    with outputs.open_output(out, "sweep"):
        pass


def default_out(plan: Plan) -> Path:
    return outputs.default_out("sweeps", plan.scenario.name, plan.scenario.mode)


def map_metrics(plan: Plan) -> tuple[str, ...]:
    return ("t_end",) + plan.metric_columns


def run_sweep(plan: Plan, out: Path | None = None, chunk: int = DEFAULT_CHUNK,
              metric: str = DEFAULT_METRIC, progress=None, pool=None) -> dict:
    """Run the cases no part holds yet, join the parts, draw the map.

    ``progress(advance, total)`` is called once with the number of cases
    found finished in earlier parts, then after every chunk with its size.
    ``pool``: a :class:`quadsmc.studies.distributed.Pool` running the chunks
    on a Dask cluster (None: in-process); the same chunks, the same results.
    The output folder is locked for the whole sweep."""
    if metric not in map_metrics(plan):
        raise QuadsmcError(f"--metric {metric!r}: unknown; allowed: "
                           f"{', '.join(map_metrics(plan))}")
    if chunk < 1:
        raise QuadsmcError(f"--chunk {chunk}: must be >= 1")
    out = Path(out) if out is not None else default_out(plan)
    with outputs.open_output(out, "sweep") as o:
        o.claim(SWEEP_FILES)
        return _run_sweep(plan, out, chunk, metric, progress, pool)


def _run_sweep(plan: Plan, out: Path, chunk: int, metric: str, progress, pool=None) -> dict:

    t_start = time.perf_counter()
    parts_dir = out / ".parts" / plan.key[:16]
    on_out(out, lambda: parts_dir.mkdir(parents=True, exist_ok=True))
    n = len(plan)
    parts = _load_parts(parts_dir, n)
    done = np.zeros(n, dtype=bool)
    for p in parts:
        done[p["case"].to_numpy()] = True
    n_before = int(done.sum())
    todo = np.flatnonzero(~done)
    if progress:
        progress(n_before, n)

    # chunks: at most `chunk` vehicles and LOG_BUDGET bytes of log, balanced
    b0 = plan.combo_batch
    n_log = b0.n_steps // b0.log_every + 1
    cap = max(1, min(chunk, LOG_BUDGET // (n_log * len(b0.columns) * 8)))
    n_chunks = -(-len(todo) // cap) if len(todo) else 0
    t_sim = 0.0
    chunks = [todo[k * len(todo) // n_chunks:(k + 1) * len(todo) // n_chunks]
              for k in range(n_chunks)]

    def finished(idx, part):
        on_out(out, _atomic_parquet, part, parts_dir / f"part-{int(idx[0]):08d}.parquet")
        parts.append(part)
        if progress:
            progress(len(idx), n)

    if pool is None:
        for idx in chunks:
            t0 = time.perf_counter()
            part = run_chunk(plan, idx)
            t_sim += time.perf_counter() - t0
            finished(idx, part)
    elif chunks:
        t0 = time.perf_counter()         # the cluster's wall time
        # each task carries its own chunk's plan: the whole plan goes nowhere
        for k, part in pool.map(_run_part, None, (plan.take(idx) for idx in chunks)):
            finished(chunks[k], part)
        t_sim = time.perf_counter() - t0

    results = pd.concat(parts, ignore_index=True).sort_values("case", kind="stable")
    results = results.reset_index(drop=True)
    if len(results) != n or not np.array_equal(results["case"].to_numpy(), np.arange(n)):
        raise QuadsmcError(f"output folder '{out}': the parts do not cover every case once")
    on_out(out, _atomic_parquet, results, out / RESULTS_NAME)
    on_out(out, _write_spec, plan, out)
    on_out(out, draw_map, results, plan, metric, out / MAP_NAME)
    for stale in (out / ".parts").iterdir():
        if stale.name != plan.key[:16] and stale.is_dir() and not stale.is_symlink():
            shutil.rmtree(stale, ignore_errors=True)
    counts = results["status"].value_counts().to_dict()
    return {"scenario": plan.scenario.name, "mode": plan.scenario.mode, "out": str(out),
            "cases": n, "ran": int(len(todo)), "reused": n_before, "chunks": n_chunks,
            "status": {s: int(counts.get(s, 0)) for s in STATUSES},
            "metric": metric, "sim_s": t_sim, "total_s": time.perf_counter() - t_start,
            "results": str(out / RESULTS_NAME), "map": str(out / MAP_NAME)}


def _write_spec(plan: Plan, out: Path) -> None:
    spec = {"scenario": plan.label, "name": plan.scenario.name, "mode": plan.scenario.mode,
            "key": plan.key, "cases": len(plan),
            "axes": [{"name": a.name, "spec": a.spec, "values": list(a.values)}
                     for a in plan.axes],
            "monte_carlo": {"n": plan.monte_carlo, "seed": plan.seed, "mass": MC_MASS,
                            "inertia": MC_INERTIA, "wind": MC_WIND} if plan.monte_carlo
            else None,
            "log_dt": plan.scenario.log_dt or plan.scenario.dt,
            "duration": plan.scenario.duration, "dt": plan.scenario.dt,
            "metrics": plan.scenario.metrics.model_dump()}
    with atomic_file(out / SPEC_NAME) as tmp:
        tmp.write_text(json.dumps(spec, indent=2, default=str) + "\n")


# --------------------------------------------------------------------------- #
# the map
# --------------------------------------------------------------------------- #
_UNITS = {"settling_time": "s", "rise_time": "s", "overshoot": "%", "t_end": "s"}
_LIN = {"x": "m", "y": "m", "z": "m", "phi": "rad", "theta": "rad", "psi": "rad"}
_CTRL = {"z": "N", "phi": "N m", "theta": "N m", "psi": "N m"}


def metric_label(metric: str) -> str:
    """``metric [unit]``."""
    if metric == "pos_max_error":
        return "max position error |x|, |y|, |z| [m]"
    if metric == "t_end":
        return "flight time t_end [s]"
    ch, _, what = metric.partition("_")
    if what in _UNITS:
        unit = _UNITS[what]
    elif what in ("steady_state_error", "max_abs_error", "rmse"):
        unit = _LIN.get(ch, "")
    elif what == "iae":
        unit = f"{_LIN.get(ch, '')} s"
    elif what == "itae":
        unit = f"{_LIN.get(ch, '')} s²"
    elif what == "effort":
        unit = f"({_CTRL.get(ch, '')})² s" if " " in _CTRL.get(ch, "") else \
            f"{_CTRL.get(ch, '')}² s"
    elif what == "chattering":
        unit = f"{_CTRL.get(ch, '')}/s"
    else:
        unit = ""
    return f"{metric} [{unit}]" if unit else metric


def _edges(vals: np.ndarray) -> np.ndarray:
    if len(vals) == 1:
        w = abs(vals[0]) * 0.1 or 0.5
        return np.array([vals[0] - w, vals[0] + w])
    mid = (vals[1:] + vals[:-1]) / 2
    return np.concatenate([[2 * vals[0] - mid[0]], mid, [2 * vals[-1] - mid[-1]]])


def _log_spaced(vals: np.ndarray) -> bool:
    """A short list of positive values, unevenly spaced over more than a
    decade (mass=0.1,0.3,0.5,1,3,7): drawn at log positions, so that the small
    values' cells and labels do not crowd together.  Even grids (lo:hi:n)
    keep their linear axis."""
    if not (2 < len(vals) <= 13 and vals[0] > 0 and vals[-1] >= 10 * vals[0]):
        return False
    d = np.diff(vals)
    return not np.allclose(d, d[0], rtol=1e-6)


def _axis_positions(ax: Axis):
    """(sorted values, their plot positions, tick labels or None)."""
    if ax.numeric:
        vals = np.sort(np.asarray(ax.values, dtype=float))
        if _log_spaced(vals):
            return vals, np.log10(vals), [f"{v:.3g}" for v in vals]
        return vals, vals, None
    labels = [str(v) for v in ax.values]
    return np.array(labels, dtype=object), np.arange(len(labels), dtype=float), labels


def _axis_label(ax: Axis) -> str:
    spaced = ax.numeric and _log_spaced(np.sort(np.asarray(ax.values, dtype=float)))
    return ax.label() + (" (log scale)" if spaced else "")


def _aggregate(results: pd.DataFrame, by: list[str], metric: str) -> pd.DataFrame:
    """Per cell: the worst metric of its finished cases and whether any failed."""
    worse_is_low = metric == "t_end"
    df = results[by + [metric, "status"]].copy()
    df["failed"] = df["status"] != "finished"
    df["v"] = df[metric].where(~df["failed"])
    order = {s: k for k, s in enumerate(FAILED)}
    df["rank"] = df["status"].map(lambda s: order.get(s, len(order)) if s != "finished"
                                  else len(order) + 1)
    out = df.groupby(by, sort=False).agg(v=("v", "min" if worse_is_low else "max"),
                                         failed=("failed", "sum"), n=("v", "size"),
                                         rank=("rank", "min"))
    # the cell's failure (the first in status.FAILED's order among its cases)
    out["fstatus"] = out["rank"].map(lambda k: FAILED[k] if k < len(FAILED) else "")
    return out.drop(columns="rank")


#: map markers of the failed cells, per status (status.py)
FAIL_MARKERS = {"diverged": ("X", "diverged"), "left-envelope": ("^", "left the envelope"),
                "grounded": ("v", "never took off (grounded)"), "saturated": ("s", "saturated"),
                "off-track": ("D", "off-track")}
LOG_RATIO = 20.0     # a positive metric spanning more than this: log colour scale
CLIP_Q = 0.95        # else: colours clipped at this quantile when the max is an outlier


def draw_map(results: pd.DataFrame, plan: Plan, metric: str, path: Path) -> None:
    """The robustness map: ``metric`` over the first two axes (the worst case
    of each cell's Monte Carlo draws and further axes), failed cells marked."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch
    from matplotlib.lines import Line2D

    sc = plan.scenario
    per_cell = len(results) // max(1, int(np.prod([len(a.values) for a in plan.axes[:2]])))
    title = f"{sc.name} ({sc.mode} mode, {sc.duration:g} s): {metric}"
    if per_cell > 1 and plan.axes:
        title += f"\nworst of {per_cell} cases per cell" + (
            f" ({plan.monte_carlo} Monte Carlo draws)" if plan.monte_carlo else "")
    label = metric_label(metric)
    fig, axp = plt.subplots(figsize=(8, 5.6), dpi=120, layout="constrained")
    legend = []
    if len(plan.axes) >= 2:
        ax_x, ax_y = plan.axes[0], plan.axes[1]
        agg = _aggregate(results, [ax_x.name, ax_y.name], metric)
        xv, xp, xl = _axis_positions(ax_x)
        yv, yp, yl = _axis_positions(ax_y)
        Z = np.full((len(yv), len(xv)), np.nan)
        F = np.zeros((len(yv), len(xv)), dtype=bool)
        xi = {v: k for k, v in enumerate(xv.tolist())}
        yi = {v: k for k, v in enumerate(yv.tolist())}
        for (vx, vy), row in agg.iterrows():
            Z[yi[vy], xi[vx]] = row["v"]
            F[yi[vy], xi[vx]] = row["failed"] > 0
        fin = np.isfinite(Z)
        inf = np.isposinf(Z) | np.isneginf(Z)
        cmap = matplotlib.colormaps["viridis"].with_extremes(
            bad="#d9d9d9", over="#e41a1c", under="#e41a1c")
        vmin, vmax = (float(Z[fin].min()), float(Z[fin].max())) if fin.any() else (0.0, 1.0)
        if vmin == vmax:
            vmin, vmax = vmin - 0.5 * (abs(vmin) or 1), vmax + 0.5 * (abs(vmax) or 1)
        norm, clipped_max = None, False
        if vmin > 0 and vmax / vmin > LOG_RATIO:
            norm = matplotlib.colors.LogNorm(vmin=vmin, vmax=vmax)
        elif fin.sum() >= 5:
            q = float(np.quantile(Z[fin], CLIP_Q))
            if q > vmin and vmax - vmin > 3.0 * (q - vmin):
                vmax, clipped_max = q, True
                if not np.isposinf(Z).any():
                    cmap = cmap.with_extremes(over=cmap(1.0))
        Zp = np.where(fin, Z, np.where(inf, np.sign(Z) * np.inf, np.nan))
        Zp = np.where(np.isposinf(Zp), vmax + 1e9 * (vmax - vmin + 1), Zp)
        Zp = np.where(np.isneginf(Zp), vmin - 1e9 * (vmax - vmin + 1), Zp)
        scale = (dict(norm=norm) if norm is not None else dict(vmin=vmin, vmax=vmax))
        mesh = axp.pcolormesh(_edges(xp), _edges(yp), np.ma.masked_invalid(Zp), cmap=cmap,
                              shading="flat", **scale,
                              **(dict(edgecolors="white", linewidth=0.3)
                                 if max(Z.shape) <= 30 else {}))
        hi_ext = np.isposinf(Z).any() or clipped_max
        extend = ("both" if (np.isneginf(Z).any() and hi_ext) else
                  "max" if hi_ext else "min" if np.isneginf(Z).any() else "neither")
        scale_note = (" (log scale)" if norm is not None else
                      f" (clipped at the {CLIP_Q:.0%} quantile, max {float(Z[fin].max()):.3g})"
                      if clipped_max else "")
        fig.colorbar(mesh, ax=axp, label=label + scale_note, extend=extend)
        if F.any():
            S = np.full(F.shape, "", dtype=object)
            for (vx, vy), row in agg.iterrows():
                S[yi[vy], xi[vx]] = row["fstatus"]
            for st, (mk, name) in FAIL_MARKERS.items():
                fy, fx = np.nonzero(F & (S == st))
                if not fy.size:
                    continue
                axp.scatter(xp[fx], yp[fy], marker=mk, facecolors="white", edgecolors="black",
                            s=40, linewidths=1.0, zorder=3)
                legend.append(Line2D([], [], marker=mk, color="black", mfc="white", ls="",
                                     label=f"{name}" + (" (a case of the cell)"
                                                        if per_cell > 1 else "")))
        if inf.any():
            legend.append(Patch(color="#e41a1c", label="never settled (inf)"))
        if (~fin & ~inf & ~F).any():
            legend.append(Patch(color="#d9d9d9", label="no value"))
        axp.set_xlabel(_axis_label(ax_x))
        axp.set_ylabel(_axis_label(ax_y))
        for setter, lab, pos, vals in ((axp.set_xticks, xl, xp, xv), (axp.set_yticks, yl, yp, yv)):
            if lab is not None:
                setter(pos, lab)
            elif len(vals) <= 13:
                setter(pos, [f"{v:.3g}" for v in vals])
        if len(plan.axes) > 2:
            title += f"; worst over {', '.join(a.name for a in plan.axes[2:])}"
    elif len(plan.axes) == 1:
        ax_x = plan.axes[0]
        agg = _aggregate(results, [ax_x.name], metric)
        xv, xp, xl = _axis_positions(ax_x)
        xi = {v: k for k, v in enumerate(xv.tolist())}
        Y = np.full(len(xv), np.nan)
        F = np.zeros(len(xv), dtype=bool)
        for vx, row in agg.iterrows():
            Y[xi[vx]] = row["v"]
            F[xi[vx]] = row["failed"] > 0
        axp.plot(xp, np.where(np.isfinite(Y), Y, np.nan), "o-", color="#1f77b4")
        if F.any():
            lo = np.nanmin(Y[np.isfinite(Y)]) if np.isfinite(Y).any() else 0.0
            axp.scatter(xp[F], np.full(F.sum(), lo), marker="x", c="#e41a1c", s=50, zorder=3)
            legend.append(Line2D([], [], marker="x", color="#e41a1c", ls="",
                                 label="failed (see status)"))
        if np.isinf(Y).any():
            for x in xp[np.isinf(Y)]:
                axp.axvline(x, color="#e41a1c", alpha=0.3)
            legend.append(Patch(color="#e41a1c", alpha=0.3, label="never settled (inf)"))
        axp.set_xlabel(_axis_label(ax_x))
        axp.set_ylabel(label)
        if xl is not None:
            axp.set_xticks(xp, xl)
        axp.grid(alpha=0.3)
    else:
        ok = results["status"] == "finished"
        v = results.loc[ok, metric].to_numpy()
        fv = v[np.isfinite(v)]
        axp.hist(fv, bins=min(50, max(5, int(np.sqrt(len(fv)) or 5))), color="#1f77b4")
        axp.set_xlabel(label)
        axp.set_ylabel("cases")
        title += (f"\n{int((~ok).sum())} of {len(results)} failed (status not finished); "
                  f"{int(len(v) - len(fv))} without a finite value")
    axp.set_title(title)
    if legend:
        axp.legend(handles=legend, loc="upper left", bbox_to_anchor=(0, -0.12), ncol=3,
                   fontsize="small", frameon=False)
    save_png(fig, path)


# --------------------------------------------------------------------------- #
# the command
# --------------------------------------------------------------------------- #
class RichProgress:
    """A rich progress bar over cases (on ``console``), as a callback."""

    def __init__(self, console, total_hint: str = "cases"):
        from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                   TimeElapsedColumn, TimeRemainingColumn)
        self.progress = Progress(TextColumn("[bold]sweep[/]"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn(total_hint), TimeElapsedColumn(),
                                 TimeRemainingColumn(), console=console, transient=False)
        self.task = None

    def __enter__(self):
        self.progress.__enter__()
        return self

    def __exit__(self, *exc):
        return self.progress.__exit__(*exc)

    def __call__(self, advance: int, total: int) -> None:
        if self.task is None:
            self.task = self.progress.add_task("sweep", total=total)
        self.progress.advance(self.task, advance)
