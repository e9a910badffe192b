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
import types
import typing
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..disturbance import StepDisturbance
from ..estimators import ESTIMATORS, EstimatorContext, params_union as estimator_union
from ..errors import QuadsmcError, one_line
from ..control.base import N_OUT
from ..control.registry import CONTROLLERS, get as get_controller, params_union
from ..control.smc.config import ThesisASMC
from ..params import AIRFRAME_FIELDS, AIRFRAME_PRESETS, Airframe, airframe
from ..reference import Reference
from ..sim.sensor import MAX_DELAY
from ..wind import WindSection

MODES = ("ideal", "physical")
MODE_DEFAULTS = {
    # the thesis's conditions: U straight into the reduced model
    "ideal": dict(model="reduced", actuator="ideal", ground=False, control_rate=0.0,
                  reaction_torque=False),
    # what an airframe allows: Newton-Euler plant, rotor limits, motor lag,
    # ground contact, 500 Hz control with zero-order hold, the rotors'
    # spin-up reaction torque on yaw (docs/wind.md)
    "physical": dict(model="newton-euler", actuator="rotors", ground=True, control_rate=500.0,
                     reaction_torque=True),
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

#: the ``[estimator]`` table: the parameter model of the estimator it names
#: (a union over the estimator registry, discriminated by ``name``; without
#: the table a flight runs the controller's default estimator)
EstimatorSection = estimator_union()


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
    max_tracking_error: float = Field(
        3.0, gt=0, description="|p - p_ref| at the end of a flight above this: status "
                               "off-track [m] (judged after the flight, not by the kernel)")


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
    reaction_torque: bool | None = Field(
        None, description="rotor spin-up reaction torque Im dOmega/dt on yaw (default: the "
                          "mode's: off in ideal, on in physical)")
    saturate: bool = False
    duration: float = Field(20.0, gt=0, le=3600)
    dt: float = Field(1e-3, gt=0, le=0.1)
    control_rate: float | None = Field(None, ge=0, description="Hz; 0 = every plant step")
    log_dt: float | None = Field(None, ge=0, description="s; None = every plant step")
    seed: int = Field(0, ge=0)
    params: ParamsSection = ParamsSection()
    controller: ControllerSection = ThesisASMC()
    estimator: EstimatorSection | None = Field(
        None, description="the estimator stage (name and parameters); default: the "
                          "controller's (ControllerSpec.estimator)")
    sensor: SensorSection = SensorSection()
    actuator: ActuatorSection = ActuatorSection()
    reference: Reference = Reference()
    disturbance: StepDisturbance | None = None
    wind: WindSection = WindSection()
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

    @model_validator(mode="before")
    @classmethod
    def _estimator_name_shorthand(cls, data):
        # estimator = "dob" is short for [estimator] name = "dob"
        if isinstance(data, dict) and isinstance(data.get("estimator"), str):
            data = {**data, "estimator": {"name": data["estimator"]}}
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

    def estimator_params(self) -> BaseModel:
        """The estimator stage's validated parameters: the ``[estimator]``
        table, else the controller's default estimator with its defaults."""
        if self.estimator is not None:
            return self.estimator
        spec = self.controller_spec()
        return ESTIMATORS[spec.estimator].params_model(**spec.estimator_defaults)

    def estimator_spec(self):
        return ESTIMATORS[self.estimator_params().name]

    def control_period(self) -> float:
        """The control period [s]: a whole number of plant steps."""
        rate = self.setting("control_rate")
        every = 1 if rate == 0 else max(1, int(round(1.0 / (rate * self.dt))))
        return self.dt * every

    def estimator_context(self) -> EstimatorContext:
        """What the estimator's ``pack`` knows of this flight."""
        return EstimatorContext(model=self.controller_model(), dtc=self.control_period(),
                                rotors=self.setting("actuator") == "rotors",
                                ground=bool(self.setting("ground")),
                                allocation=self.actuator.allocation,
                                plant=self.setting("model"),
                                info=self.controller_spec().info.columns(), info_start=N_OUT)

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
    """A ``--set`` value: a TOML value (``0.6``, ``true``, ``"tanh"``, ``{ z = 30 }``),
    else the text itself as a string (``asmc``)."""
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw


def split_key(item: str) -> tuple[list[str], str]:
    """``--set`` ``a.b.c=value`` as (['a', 'b', 'c'], 'value'); every key
    segment must be a non-empty name (``params..m``, ``.m``, ``m.`` are refused)."""
    if "=" not in item:
        raise QuadsmcError(f"--set {item!r}: expected key=value, e.g. params.m=0.6")
    key, raw = item.split("=", 1)
    key = key.strip()
    if not key:
        raise QuadsmcError(f"--set {item!r}: empty key")
    parts = key.split(".")
    for p in parts:
        if not p.strip():
            raise QuadsmcError(f"--set {item!r}: empty segment in the key {key!r} "
                               f"(write e.g. params.m=0.6)")
        if p != p.strip() or any(c.isspace() for c in p):
            raise QuadsmcError(f"--set {item!r}: key segment {p!r} holds a space")
    return parts, raw.strip()


def apply_overrides(data: dict, sets: list[str]) -> dict:
    """Apply ``key.sub=value`` overrides (TOML values) to scenario data."""
    data = copy.deepcopy(data)
    for item in sets:
        parts, raw = split_key(item)
        node = data
        for k, p in enumerate(parts[:-1]):
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise QuadsmcError(f"--set {'.'.join(parts)}: {'.'.join(parts[:k + 1])!r} is "
                                   f"not a table")
            node = nxt
        node[parts[-1]] = _parse_value(raw)
    return data


def check_shadowed(data: dict, sets: list[str]) -> None:
    """A ``--set`` of the plant (``params.*``) or of the disturbance that a
    ``[[cases]]`` table sets too would be silently overridden by the case:
    an error naming both."""
    cases = data.get("cases")
    if not isinstance(cases, list) or not cases:
        return
    for item in sets:
        parts, raw = split_key(item)
        if parts[0] not in ("params", "disturbance"):
            continue
        table = "plant" if parts[0] == "params" else "disturbance"
        if len(parts) == 1:
            val = _parse_value(raw)
            keys = list(val) if isinstance(val, dict) else []
        else:
            keys = [parts[1]]
        for i, case in enumerate(cases):
            sub = case.get(table) if isinstance(case, dict) else None
            if not isinstance(sub, dict):
                continue
            for k in keys:
                if k in sub:
                    name = case.get("name", i)
                    raise QuadsmcError(
                        f"--set {item}: shadowed by [[cases]] {name!r}, whose "
                        f"{table}.{k} = {sub[k]!r} wins for its flight; change that case's "
                        f"{table}.{k} in the scenario file or drop the --set")


# --- strict numbers: a bool (or a string) is not a number ----------------------------

def _numeric_kinds(ann) -> tuple[bool, bool]:
    """(numbers accepted, bools or strings accepted) of an annotation."""
    origin = typing.get_origin(ann)
    if origin is typing.Annotated:
        return _numeric_kinds(typing.get_args(ann)[0])
    if origin in (typing.Union, types.UnionType):
        kinds = [_numeric_kinds(a) for a in typing.get_args(ann) if a is not type(None)]
        return any(k[0] for k in kinds), any(k[1] for k in kinds)
    if ann in (float, int):
        return True, False
    if ann in (bool, str) or origin is Literal:
        return False, True
    return False, False


def _sub_annotation(ann, value):
    """The annotation of the items of ``value`` (a dict or a list) under ``ann``."""
    origin = typing.get_origin(ann)
    if origin is typing.Annotated:
        return _sub_annotation(typing.get_args(ann)[0], value)
    if origin in (typing.Union, types.UnionType):
        for a in typing.get_args(ann):
            o = typing.get_origin(a) or a
            if isinstance(value, dict) and o is dict or isinstance(value, (list, tuple)) and o in (
                    tuple, list):
                return _sub_annotation(a, value)
        return None
    args = typing.get_args(ann)
    if origin is dict and args:
        return args[1]
    if origin in (tuple, list) and args:
        return args[0]
    return None


def _toml_repr(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v)


def _bool_only(ann) -> bool:
    if typing.get_origin(ann) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(ann) if a is not type(None)]
        return len(args) == 1 and args[0] is bool
    return ann is bool


def _check_numbers(value, ann, path: str) -> None:
    if value is None:
        return          # pydantic says whether None is allowed
    if typing.get_origin(ann) in (typing.Union, types.UnionType) and isinstance(value, dict):
        for a in typing.get_args(ann):
            if isinstance(a, type) and issubclass(a, BaseModel):
                ann = a
                break
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        if isinstance(value, dict):
            _check_model(ann, value, path)
        return
    if _bool_only(ann) and not isinstance(value, bool):
        raise QuadsmcError(f"{path} = {_toml_repr(value)}: must be true or false")
    num, other = _numeric_kinds(ann)
    if num and not other and (isinstance(value, (bool, str))):
        what = "a boolean" if isinstance(value, bool) else "a string"
        raise QuadsmcError(f"{path} = {_toml_repr(value)}: must be a number, not {what}")
    if isinstance(value, (dict, list, tuple)):
        sub = _sub_annotation(ann, value)
        if sub is None:
            return
        items = value.items() if isinstance(value, dict) else enumerate(value)
        for k, v in items:
            _check_numbers(v, sub, f"{path}.{k}")


def _check_model(model: type[BaseModel], data: dict, prefix: str = "") -> None:
    for key, value in data.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if model is ParamsSection:
            if key != "preset":
                # the numeric Airframe fields, or the rotor geometry's own types
                f = Airframe.model_fields.get(key)
                geometry = f is not None and key not in AIRFRAME_FIELDS
                _check_numbers(value, f.annotation if geometry else float, path)
            continue
        if model is Case and key in ("plant", "disturbance"):
            _check_numbers(value, dict[str, float], path)
            continue
        if model is Scenario and key == "estimator" and isinstance(value, dict):
            est = ESTIMATORS.get(value.get("name"))
            if est is not None:
                _check_model(est.params_model, value, path)
            continue
        if model is Scenario and key == "controller" and isinstance(value, dict):
            # the union's member: the parameter model of the controller named
            spec = CONTROLLERS.get(value.get("name", "asmc"))
            if spec is not None:
                _check_model(spec.params_model, value, path)
            continue
        info = model.model_fields.get(key)
        if info is None:
            continue        # pydantic reports unknown keys
        _check_numbers(value, info.annotation, path)


def validate(data: dict, label: str = "scenario") -> Scenario:
    """A Scenario from raw data, every error one line naming the field."""
    ctrl = data.get("controller") if isinstance(data, dict) else None
    if isinstance(ctrl, dict):
        name = ctrl.get("name", "asmc")
        if not isinstance(name, str) or name not in CONTROLLERS:
            raise QuadsmcError(f"controller.name = {name!r}: unknown; allowed: "
                               f"{', '.join(CONTROLLERS)}")
        mode = data.get("mode", "ideal")
        under = CONTROLLERS[name].mode_defaults.get(mode, {}) if isinstance(mode, str) else {}
        data = {**data, "controller": {"name": name, **under, **ctrl}}
    est = data.get("estimator") if isinstance(data, dict) else None
    if isinstance(est, str):
        est = {"name": est}
    if isinstance(est, dict):
        # a table without a name: the controller's default estimator's parameters
        ctrl = data.get("controller")
        cname = ctrl.get("name", "asmc") if isinstance(ctrl, dict) else "asmc"
        ename = est.get("name", CONTROLLERS[cname].estimator if cname in CONTROLLERS
                        else "none")
        if not isinstance(ename, str) or ename not in ESTIMATORS:
            raise QuadsmcError(f"estimator.name = {ename!r}: unknown; allowed: "
                               f"{', '.join(ESTIMATORS)}")
        data = {**data, "estimator": {**est, "name": ename}}
    if isinstance(data, dict):
        _check_model(Scenario, data)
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
    if sc.wind.model != "none":
        from ..model.aero import has_drag
        for case in sc.case_list():
            if not has_drag(sc.airframe(case.plant)):
                raise QuadsmcError(
                    f"wind.model = {sc.wind.model!r}: the wind acts only through drag and the "
                    f"airframe has none; set params.preset = \"physical-drag\" or params.c_dx "
                    f"... params.k_z (docs/wind.md)")
    model = sc.controller_model()
    try:
        sc.controller_spec().pack(sc.controller, model)
    except ValidationError as err:
        raise QuadsmcError(one_line(err, "controller")) from None
    check_timing(sc)
    sc.estimator_spec().pack(sc.estimator_params(), sc.estimator_context())
    return sc


def check_timing(sc: Scenario) -> None:
    """``dt <= duration`` and ``duration`` a whole number of steps of ``dt``
    (to 1e-9 relative: ``0.05 / 1e-3`` is 50 steps)."""
    if sc.dt > sc.duration:
        raise QuadsmcError(f"dt = {sc.dt!r}: larger than duration = {sc.duration!r} "
                           f"(not one step would run)")
    n = sc.duration / sc.dt
    if abs(round(n) * sc.dt - sc.duration) > 1e-9 * sc.duration:
        raise QuadsmcError(f"duration = {sc.duration!r}: not a whole number of steps of "
                           f"dt = {sc.dt!r} ({n:.6g} steps); make it a multiple of dt")


def _plain(obj):
    """Model data as TOML-writable values: no None, tuples as lists."""
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


def scenario_data(sc: Scenario) -> dict:
    """The resolved scenario as plain data; ``validate(scenario_data(sc)) == sc``."""
    return _plain(sc.model_dump())


def scenario_toml(sc: Scenario) -> str:
    """The resolved scenario as a TOML file that flies the same flights."""
    import tomli_w
    return ("# the resolved scenario of this run (file, --set and --gains applied);\n"
            "# quadsmc run THIS_FILE flies the same flights\n" + tomli_w.dumps(scenario_data(sc)))


def load(name_or_path: str, sets: list[str] | None = None, mode: str | None = None,
         shadow_check: bool = True) -> Scenario:
    """Load a packaged scenario or a TOML file, apply overrides and a mode.

    ``shadow_check``: a ``--set`` that a ``[[cases]]`` table overrides is an
    error (off where the cases are not flown, as in a sweep)."""
    data, label = _read(name_or_path)
    if shadow_check:
        check_shadowed(data, list(sets or []))
    data = apply_overrides(data, list(sets or []))
    if mode is not None:
        if mode not in MODES:
            raise QuadsmcError(f"--mode {mode!r}: allowed: {', '.join(MODES)}")
        data["mode"] = mode
    return validate(data, label)
