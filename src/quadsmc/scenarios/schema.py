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

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..disturbance import StepDisturbance
from ..errors import QuadsmcError, one_line
from ..control.asmc import ControllerConfig
from ..params import (AIRFRAME_PRESETS, GAIN_FIELDS, GAIN_PRESETS, Airframe, Gains, airframe,
                      gains)
from ..reference import Reference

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


ChannelGains = dict[str, float] | float


class ControllerSection(ControllerConfig):
    """``[controller]``: the controller's options, a gain preset plus
    per-channel overrides (a table such as ``lam = { z = 30 }`` or one number
    for every channel), and what the controller believes of the airframe."""

    name: Literal["asmc", "smc", "asmc-physical", "openloop"] = "asmc"
    adaptive_law: Literal["integral", "proportional", "fixed"] = "integral"
    switching: Literal["tanh", "sign"] | None = None
    allocation: Literal["clamp", "priority", "airmode"] = "clamp"
    gains: str = "thesis-table-5.2"
    lam: ChannelGains = {}
    beta: ChannelGains = {}
    K: ChannelGains = {}
    eps: ChannelGains = {}
    gamma0: ChannelGains = {}
    gamma_max: ChannelGains = {}
    kp: ChannelGains = {}
    ki: ChannelGains = {}
    sigma: ChannelGains = {}
    dead: ChannelGains = {}
    model: dict[str, float] = {}    # what the controller believes, if not the nominal airframe

    def config(self) -> ControllerConfig:
        return ControllerConfig(**{k: getattr(self, k) for k in ControllerConfig.model_fields})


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
    actuator: Literal["ideal", "rotors"] | None = None
    ground: bool | None = None
    saturate: bool = False
    duration: float = Field(20.0, gt=0, le=3600)
    dt: float = Field(1e-3, gt=0, le=0.1)
    control_rate: float | None = Field(None, ge=0, description="Hz; 0 = every plant step")
    log_dt: float | None = Field(None, ge=0, description="s; None = every plant step")
    seed: int = Field(0, ge=0)
    params: ParamsSection = ParamsSection()
    controller: ControllerSection = ControllerSection()
    reference: Reference = Reference()
    disturbance: StepDisturbance | None = None
    initial: dict[str, float] = {}
    envelope: Envelope = Envelope()
    metrics: MetricsSection = MetricsSection()
    cases: list[Case] = []

    # --- resolved settings --------------------------------------------------
    def setting(self, key: str):
        val = getattr(self, key)
        return MODE_DEFAULTS[self.mode][key] if val is None else val

    def airframe(self, plant: dict[str, float] | None = None) -> Airframe:
        over = {**self.params.overrides(), **(plant or {})}
        return _validated(lambda: airframe(self.params.preset, **over), "params")

    def controller_model(self) -> Airframe:
        over = {**self.params.overrides(), **self.controller.model}
        return _validated(lambda: airframe(self.params.preset, **over), "controller.model")

    def gains(self) -> Gains:
        c = self.controller
        over = {k: getattr(c, k) for k in GAIN_FIELDS if getattr(c, k) != {}}
        return _validated(lambda: gains(c.gains, **over), "controller")

    def switching(self) -> str:
        return self.controller.resolved_switching()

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
    try:
        sc = Scenario(**data)
    except ValidationError as err:
        raise QuadsmcError(f"{label}: {one_line(err)}") from None
    except TypeError as err:
        raise QuadsmcError(f"{label}: {err}") from None
    if sc.params.preset not in AIRFRAME_PRESETS:
        raise QuadsmcError(f"params.preset = {sc.params.preset!r}: unknown; allowed: "
                           f"{', '.join(AIRFRAME_PRESETS)}")
    if sc.controller.gains not in GAIN_PRESETS:
        raise QuadsmcError(f"controller.gains = {sc.controller.gains!r}: unknown; allowed: "
                           f"{', '.join(GAIN_PRESETS)}")
    # resolve everything once so that bad numbers fail before any run
    for case in sc.case_list():
        sc.airframe(case.plant)
        if case.disturbance is not None:
            _validated(lambda: StepDisturbance(**{**(sc.disturbance or StepDisturbance()
                                                     ).model_dump(), **case.disturbance}),
                       f"cases.{case.name}.disturbance")
    sc.controller_model()
    sc.gains()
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
