"""The scenario schema (pydantic) and loading of TOML files with overrides.

A scenario names the model and fidelity mode, the airframe (a preset plus
overrides), the controller and gains, reference, disturbance, timing and
seed, and optionally several *cases* (plant overrides, disturbances) that run
as one batch.  Keys follow the TOML tables: ``--set params.m=0.6`` or
``--set controller.lam.z=40``.
"""

from __future__ import annotations

import copy
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..disturbance import StepDisturbance
from ..errors import QuadsmcError, one_line
from ..control.registry import CONTROLLERS, get as get_controller, params_union
from ..control.smc.config import ThesisASMC
from ..params import AIRFRAME_PRESETS, Airframe, airframe
from ..reference import Reference
from ..sim.sensor import MAX_DELAY

MODES = ("ideal", "physical")
MODE_DEFAULTS = {
    # the thesis's conditions: U straight into the reduced model
    "ideal": dict(model="reduced", actuator="ideal", ground=False, control_rate=0.0),
    # what an airframe allows: Newton-Euler plant, rotor limits, motor lag,
    # ground contact, 500 Hz control with zero-order hold
    "physical": dict(model="newton-euler", actuator="rotors", ground=True, control_rate=500.0),
}


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ParamsSection(BaseModel):
    """``[params]``: ``preset`` plus any Airframe field as an override."""

    model_config = ConfigDict(extra="allow", frozen=True)
    preset: str = "thesis-table-5.1"

    def overrides(self) -> dict[str, Any]:
        return dict(self.model_extra or {})


#: the ``[controller]`` table: the parameter model of the controller it names
#: (a union over the registry, discriminated by ``name``; default asmc)
ControllerSection = params_union()


class SensorSection(_Strict):
    """``[sensor]``: what the controller measures (sim/sensor.py)."""

    noise: tuple[float, float, float, float] = Field(
        (0.0, 0.0, 0.0, 0.0), description="noise std: angle [rad], rate [rad/s], "
                                           "position [m], velocity [m/s]")
    delay: int = Field(0, ge=0, le=MAX_DELAY - 1, description="measurement delay "
                                                               "[control periods]")

    def model_post_init(self, _ctx) -> None:
        for v in self.noise:
            if not (v >= 0 and v != float("inf")):
                raise ValueError(f"sensor.noise = {list(self.noise)}: each std must be "
                                 f"finite and >= 0")


class ActuatorSection(_Strict):
    """``[actuator]``: what turns the controller's U into forces and torques
    (``actuator = "rotors"`` at the top level is short for ``kind``)."""

    kind: Literal["ideal", "rotors"] | None = Field(
        None, description="ideal: U applied as commanded | rotors: rotor speeds clamped to "
                          "[0, w_max] with motor lag (default: the mode's)")
    allocation: Literal["clamp", "priority", "airmode"] = Field(
        "clamp", description="clamp (inverse mixer, each rotor clamped) | priority | airmode")


class Envelope(_Strict):
    max_tilt: float = Field(1.5, gt=0, description="|phi|, |theta| limit [rad]")
    max_pos: float = Field(1000.0, gt=0, description="|x|, |y|, |z| limit [m]")
    max_vel: float = Field(1000.0, gt=0, description="world speed limit per axis [m/s]")


class MetricsSection(_Strict):
    band: float = Field(0.02, gt=0, lt=1)
    t_from: float = Field(1.0, ge=0, description="start of the error window [s]")


class Case(_Strict):
    name: str
    plant: dict[str, float] = {}
    disturbance: dict[str, float] | None = None


class Scenario(_Strict):
    name: str = "custom"
    description: str = ""
    mode: Literal["ideal", "physical"] = "ideal"
    model: Literal["reduced", "newton-euler"] | None = None
    ground: bool | None = None
    saturate: bool = False
    duration: float = Field(20.0, gt=0, le=3600)
    dt: float = Field(1e-3, gt=0, le=0.1)
    control_rate: float | None = Field(None, ge=0, description="Hz; 0 = every plant step")
    log_dt: float | None = Field(None, ge=0, description="s; None = every plant step")
    seed: int = Field(0, ge=0)
    params: ParamsSection = ParamsSection()
    controller: ControllerSection = ThesisASMC()
    sensor: SensorSection = SensorSection()
    actuator: ActuatorSection = ActuatorSection()
    reference: Reference = Reference()
    disturbance: StepDisturbance | None = None
    initial: dict[str, float] = {}
    envelope: Envelope = Envelope()
    metrics: MetricsSection = MetricsSection()
    cases: list[Case] = []

    # --- resolved settings --------------------------------------------------
    @model_validator(mode="before")
    @classmethod
    def _actuator_kind_shorthand(cls, data):
        if isinstance(data, dict) and isinstance(data.get("actuator"), str):
            data = {**data, "actuator": {"kind": data["actuator"]}}
        return data

    def setting(self, key: str):
        val = self.actuator.kind if key == "actuator" else getattr(self, key)
        return MODE_DEFAULTS[self.mode][key] if val is None else val

    def airframe(self, plant: dict[str, float] | None = None) -> Airframe:
        over = {**self.params.overrides(), **(plant or {})}
        return _validated(lambda: airframe(self.params.preset, **over), "params")

    def controller_model(self) -> Airframe:
        over = {**self.params.overrides(), **self.controller.model}
        return _validated(lambda: airframe(self.params.preset, **over), "controller.model")

    def controller_spec(self):
        return get_controller(self.controller.name)

    def case_list(self) -> list[Case]:
        return list(self.cases) or [Case(name=self.name)]


def _validated(make, prefix: str):
    try:
        return make()
    except ValidationError as err:
        raise QuadsmcError(one_line(err, prefix)) from None


# --- loading ------------------------------------------------------------------

def list_packaged() -> dict[str, str]:
    """Packaged scenario names and descriptions."""
    out = {}
    for f in sorted(resources.files(__package__).joinpath("data").iterdir()):
        if f.name.endswith(".toml"):
            data = tomllib.loads(f.read_text())
            out[f.name[:-5]] = data.get("description", "")
    return out


def _read(name_or_path: str) -> tuple[dict, str]:
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists() or "/" in name_or_path:
        if not path.is_file():
            raise QuadsmcError(f"scenario file {name_or_path!r}: no such file")
        text, label = path.read_text(), str(path)
    else:
        res = resources.files(__package__).joinpath("data", f"{name_or_path}.toml")
        if not res.is_file():
            raise QuadsmcError(f"scenario {name_or_path!r}: not a packaged scenario and no such "
                               f"file (see 'quadsmc scenarios')")
        text, label = res.read_text(), name_or_path
    try:
        return tomllib.loads(text), label
    except tomllib.TOMLDecodeError as err:
        raise QuadsmcError(f"scenario {label!r}: not valid TOML ({err})") from None


def _parse_value(raw: str):
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw


def apply_overrides(data: dict, sets: list[str]) -> dict:
    """Apply ``key.sub=value`` overrides (TOML values) to scenario data."""
    data = copy.deepcopy(data)
    for item in sets:
        if "=" not in item:
            raise QuadsmcError(f"--set {item!r}: expected key=value, e.g. params.m=0.6")
        key, raw = item.split("=", 1)
        parts = [p for p in key.strip().split(".") if p]
        if not parts:
            raise QuadsmcError(f"--set {item!r}: empty key")
        node = data
        for p in parts[:-1]:
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise QuadsmcError(f"--set {key}: {p!r} is not a table")
            node = nxt
        node[parts[-1]] = _parse_value(raw.strip())
    return data


def validate(data: dict, label: str = "scenario") -> Scenario:
    """A Scenario from raw data, every error one line naming the field."""
    ctrl = data.get("controller")
    if isinstance(ctrl, dict):
        name = ctrl.get("name", "asmc")
        if not isinstance(name, str) or name not in CONTROLLERS:
            raise QuadsmcError(f"controller.name = {name!r}: unknown; allowed: "
                               f"{', '.join(CONTROLLERS)}")
        data = {**data, "controller": {"name": name, **ctrl}}
    try:
        sc = Scenario(**data)
    except ValidationError as err:
        raise QuadsmcError(f"{label}: {one_line(err)}") from None
    except TypeError as err:
        raise QuadsmcError(f"{label}: {err}") from None
    if sc.params.preset not in AIRFRAME_PRESETS:
        raise QuadsmcError(f"params.preset = {sc.params.preset!r}: unknown; allowed: "
                           f"{', '.join(AIRFRAME_PRESETS)}")
    # resolve everything once so that bad numbers fail before any run
    for case in sc.case_list():
        sc.airframe(case.plant)
        if case.disturbance is not None:
            _validated(lambda: StepDisturbance(**{**(sc.disturbance or StepDisturbance()
                                                     ).model_dump(), **case.disturbance}),
                       f"cases.{case.name}.disturbance")
    model = sc.controller_model()
    try:
        sc.controller_spec().pack(sc.controller, model)
    except ValidationError as err:
        raise QuadsmcError(one_line(err, "controller")) from None
    return sc


def load(name_or_path: str, sets: list[str] | None = None, mode: str | None = None) -> Scenario:
    """Load a packaged scenario or a TOML file, apply overrides and a mode."""
    data, label = _read(name_or_path)
    data = apply_overrides(data, list(sets or []))
    if mode is not None:
        if mode not in MODES:
            raise QuadsmcError(f"--mode {mode!r}: allowed: {', '.join(MODES)}")
        data["mode"] = mode
    return validate(data, label)
