"""Parameter models of the sliding-mode family and their packing.

The physical-flight options are nested models, ``None`` (or ``false`` in a
TOML file) meaning off; ``options = "physical"`` names the preset that the
physical-flight ASMC flies (docs/physical-asmc.md), and any option set beside
it overrides the preset's.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (BaseModel, ConfigDict, Discriminator, Field, Tag, field_validator,
                      model_validator)

from ..base import ChannelGains
from ...params import Airframe, GAIN_PRESETS, gains as resolve_gains
from .layout import (C_DHAT, C_FILT_WN, C_FILT_ZETA, C_FREEZE, C_GAMMA_M, C_LAW, C_LIFT, C_LIFT_MASS,
                     C_M_HI, C_M_LO, C_MKNEE, C_MREL, C_MSCALE, C_MSCALE_XY, C_OUTER,
                     C_PREFILTER, C_PREFILTER_PSI, C_PREFILTER_Z, C_SWITCH, C_TCAP,
                     C_THRUST_TILT, C_TILT_MAX, C_YAW_REACT, FREEZE_ALL, FREEZE_CHANNEL, FREEZE_OFF,
                     GAIN_BLOCKS, LAW_CODES, OUTER_CODES, PARAMS, SW_CODES)

PosF = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegF = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class _Options(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Liftoff(_Options):
    """Hold the horizontal loop on the ground until the climb clears ``height``."""

    height: PosF = Field(description="lift height above the start [m]")
    identify_mass: bool = Field(False, description="set the mass estimate from the "
                                                   "climb's momentum (m (dv + g dt) = int F dt)")


class Prefilter(_Options):
    """Initial-error prefilter rates per channel group (one number: all)."""

    xy: PosF = Field(description="rate of the x and y offsets [rad/s]")
    z: PosF = Field(description="rate of the z offset [rad/s]")
    psi: PosF = Field(description="rate of the yaw offset [rad/s]")


class MassAdaptation(_Options):
    """Thrust-gain (mass) adaptation m_hat' = rate s_z (g + a_z), with projection."""

    rate: NonNegF = Field(description="adaptation rate gamma_m [kg s^2/m^2]")
    bounds: tuple[PosF, PosF] = Field((0.05, 10.0), description="projection [kg]")
    relative: bool = Field(False, description="rate proportional to m_hat (adapts log m_hat)")


class MassScaling(_Options):
    """Attitude loop scaled with the lift-off mass: sc^2 = clip(m_id/(knee m), floor, 1);
    lam, kp and the command filter's rate by sc, ki by sc^2."""

    floor: float = Field(gt=0, le=1, allow_inf_nan=False, description="lowest sc^2")
    knee: float = Field(1.0, gt=0, le=1, allow_inf_nan=False,
                        description="m_hat/m below which the scaling acts")
    xy: bool = Field(False, description="scale the x/y loop as the attitude loop")


#: named option presets (``options = "physical"``)
OPTION_PRESETS: dict[str, dict[str, Any]] = {
    # the physical-flight ASMC (docs/physical-asmc.md)
    "physical": {
        "adaptive_law": "integral", "switching": "tanh", "thrust_tilt": True,
        "antiwindup": "channel", "liftoff": {"height": 0.03, "identify_mass": True},
        "mass": {"rate": 0.188, "bounds": (0.05, 10.0), "relative": True},
        "mass_scaling": {"floor": 0.26, "knee": 0.9, "xy": True},
        "torque_cap": 1.17, "filter_wn": 36.6, "prefilter": 4.13, "tilt_max": 0.8,
    },
}
# the claims configuration (docs/claims-config.md), flown by dob-asmc with the
# gains "claims": the physical options with per-channel prefilter rates
OPTION_PRESETS["claims"] = {
    **OPTION_PRESETS["physical"],
    "prefilter": {"xy": 5.2201, "z": 4.5, "psi": 24.7019},
    "mass_scaling": {"floor": 0.165, "knee": 0.8797, "xy": True},
    "torque_cap": 0.9, "filter_wn": 54.1421, "yaw_reaction": 0.6045,
}
_OFFABLE = ("options", "liftoff", "mass", "mass_scaling", "antiwindup", "torque_cap", "prefilter",
            "takeoff")


class Takeoff(_Options):
    """The time-optimal take-off in front of the law (asmc-claims only;
    control/smc/takeoff.py, docs/claims-config.md "How C3 is met"): full
    collective, a coast near free fall pre-tilted for the horizontal catch, a
    flare, then the hand-over.  Defaults: the values of the seeded search of
    docs/claims-config.md (kept as found)."""

    coast: float = Field(0.1031, gt=0, lt=1, allow_inf_nan=False,
                         description="coast thrust [fraction of the believed hover thrust]")
    floor: float = Field(0.03, gt=0, lt=1, allow_inf_nan=False,
                         description="lowest coast thrust of the guidance [fraction]")
    aim: NonNegF = Field(0.0033, description="apex aim below the z set-point [m]")
    k_psi: PosF = Field(33.785, description="yaw law's position gain [1/s]")
    w_att: PosF = Field(18.9471, description="roll/pitch natural frequency [rad/s]")
    check: PosF = Field(0.008, description="mass check: how long the wrapped law flies "
                                           "first, on the ground [s]")
    tol: PosF = Field(0.1, description="mass check: allowed error of the climb speed "
                                       "against the believed mass's, relative (plus tol_v)")
    tol_v: PosF = Field(0.003, description="mass check: allowed error of the climb speed, "
                                           "absolute [m/s]")
    min_climb: PosF = Field(0.3, description="shortest climb flown [m]; a smaller one, or a "
                                             "start not at rest on the ground: the law alone")
    flare: PosF = Field(4.5202, description="flare length before the hand-over [motor time "
                                            "constants]")
    xy_rate: NonNegF = Field(5.8475, description="after the take-off: the x/y prefilter rate "
                                                 "[rad/s] (0: the law's)")
    torque_cap: NonNegF = Field(0.9512, description="after the take-off: the torque cap (0: "
                                                    "the law's)")
    hold_integral: NonNegF = Field(0.8, description="after the take-off: the x/y integrals "
                                                    "held at 0 for this long [s]")
    pre_tilt: NonNegF = Field(1.1596, description="pre-tilt in the coast: share of the "
                                                  "catch's initial acceleration (0: level)")
    pre_tilt_max: PosF = Field(0.8396, description="pre-tilt limit [rad]")


class SlidingModeParams(BaseModel):
    """The sliding-mode family's parameters: gains per channel (a preset plus
    overrides), what the controller believes of the airframe, the law, and the
    physical-flight options."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    gains: str = Field("thesis-table-5.2", description="gain preset")
    lam: ChannelGains = Field({}, description="sliding-surface slope (4.3) [1/s]")
    beta: ChannelGains = Field({}, description="adaptation gain (4.13 / Appendix B)")
    K: ChannelGains = Field({}, description="fixed switching gain (classical SMC, 4.8)")
    eps: ChannelGains = Field({}, description="boundary-layer width of tanh(s/eps)")
    gamma0: ChannelGains = Field({}, description="initial adaptive gain")
    gamma_max: ChannelGains = Field({}, description="adaptive gain bound")
    kp: ChannelGains = Field({}, description="proportional reaching term [1/s]")
    ki: ChannelGains = Field({}, description="integral term of the surface [1/s^2]")
    sigma: ChannelGains = Field({}, description="leakage of the integral law")
    dead: ChannelGains = Field({}, description="dead zone of the integral law")
    model: dict[str, float] = Field({}, description="airframe overrides the controller "
                                                    "believes (params.Airframe fields)")
    adaptive_law: Literal["integral", "proportional", "fixed"] = Field(
        "integral", description="integral (4.13) | proportional (Appendix B) | fixed")
    switching: Literal["tanh", "sign"] | None = Field(
        None, description="tanh(s/eps) (4.2) | sign (4.9); default sign for smc, else tanh")
    filter_wn: PosF = Field(60.0, description="command filter natural frequency [rad/s]")
    filter_zeta: PosF = Field(1.0, description="command filter damping")
    tilt_max: float = Field(1.2, gt=0, lt=math.pi / 2, description="desired tilt limit [rad]")
    options: Literal["physical", "claims"] | None = Field(None, description="named option "
                                                                           "preset")
    prefilter: Annotated[Annotated[PosF, Tag("rate")] | Annotated[Prefilter, Tag("table")],
                         Discriminator(lambda v: "table" if isinstance(v, dict | Prefilter)
                                       else "rate")] | None = Field(
        None, description="initial-error prefilter rate [rad/s]: one for x, y, z, psi, or a "
                          "table {xy, z, psi}")
    liftoff: Liftoff | None = None
    mass: MassAdaptation | None = None
    mass_scaling: MassScaling | None = None
    thrust_tilt: bool = Field(False, description="limit the tilt to the thrust available")
    yaw_reaction: float = Field(0.0, ge=0, le=1, allow_inf_nan=False,
                                description="shape the yaw command for the rotors' spin-up "
                                            "reaction torque: the share of its zero "
                                            "cancelled, 0 (off) to 1 (docs/claims-config.md)")
    antiwindup: Literal["all", "channel"] | None = Field(
        None, description="freeze adaptation and integrals while saturated: all (on the "
                          "actuator's flag) | channel (the channels whose demand cannot be met)")
    torque_cap: PosF | None = Field(None, description="cap the torques at this multiple of "
                                                       "what U1 allows without raising the "
                                                       "collective")
    outer_loop: Literal["thrust-vector", "literal"] = Field(
        "thrust-vector",
        description="thrust-vector: desired roll/pitch point the thrust along the x/y law's "
                    "desired accelerations [rad] (default) | literal: Appendix B's reading, "
                    "virtual controls Ux, Uy of x'' = U1 Ux / m and the measured x, y "
                    "[m] as the roll, pitch references (docs/thesis-notes.md row 10)")

    @model_validator(mode="before")
    @classmethod
    def _preset_then_overrides(cls, data):
        if not isinstance(data, dict):
            return data
        name = data.get("options", cls.model_fields["options"].default)
        base = dict(OPTION_PRESETS.get(name, {})) if isinstance(name, str) else {}
        merged = {**base, **data}
        for key, val in data.items():    # a nested option: its fields over the preset's
            if isinstance(val, dict) and isinstance(base.get(key), dict):
                merged[key] = {**base[key], **val}
        for key in _OFFABLE:        # `false` in a TOML file: off
            if merged.get(key) is False:
                merged[key] = None
        return merged

    @model_validator(mode="after")
    def _literal_has_no_tilt_limit(self):
        if self.outer_loop == "literal" and self.thrust_tilt:
            raise ValueError("outer_loop = 'literal' (Appendix B) has no thrust-limited tilt; "
                             "set thrust_tilt = false")
        return self

    @field_validator("gains")
    @classmethod
    def _known_preset(cls, v):
        if v not in GAIN_PRESETS:
            raise ValueError(f"unknown gain preset {v!r}; allowed: {', '.join(GAIN_PRESETS)}")
        return v

    # --- resolved ------------------------------------------------------------
    def resolved_law(self) -> str:
        return self.adaptive_law

    def resolved_switching(self) -> str:
        return self.switching or "tanh"

    def gain_set(self):
        over = {k: getattr(self, k) for k in GAIN_BLOCKS if getattr(self, k) != {}}
        return resolve_gains(self.gains, **over)

    def summary(self) -> dict:
        """What metrics.json records of the controller."""
        return {"adaptive_law": self.resolved_law(), "switching": self.resolved_switching()}

    def uses_dhat(self) -> bool:
        """Whether the law subtracts the estimator's dhat (dob-asmc only)."""
        return False


def pack_sliding_mode(p: SlidingModeParams, model: Airframe) -> np.ndarray:
    """The parameter vector (``layout.PARAMS``) of a sliding-mode controller."""
    C = np.zeros(PARAMS.size)
    C[PARAMS.slice("airframe")] = model.to_array()
    g = p.gain_set()
    for name in GAIN_BLOCKS:
        C[PARAMS.slice(name)] = g.vector(name)
    C[C_LAW] = LAW_CODES[p.resolved_law()]
    C[C_SWITCH] = SW_CODES[p.resolved_switching()]
    C[C_FILT_WN], C[C_FILT_ZETA], C[C_TILT_MAX] = p.filter_wn, p.filter_zeta, p.tilt_max
    if p.mass is not None:
        C[C_GAMMA_M] = p.mass.rate
        C[C_M_LO], C[C_M_HI] = p.mass.bounds
        C[C_MREL] = float(p.mass.relative)
    else:
        C[C_M_LO], C[C_M_HI] = MassAdaptation.model_fields["bounds"].default
    C[C_THRUST_TILT] = float(p.thrust_tilt)
    C[C_YAW_REACT] = float(p.yaw_reaction)
    C[C_FREEZE] = {None: FREEZE_OFF, "all": FREEZE_ALL, "channel": FREEZE_CHANNEL}[p.antiwindup]
    pf = p.prefilter
    if isinstance(pf, Prefilter):
        C[C_PREFILTER], C[C_PREFILTER_Z], C[C_PREFILTER_PSI] = pf.xy, pf.z, pf.psi
    else:
        C[C_PREFILTER] = C[C_PREFILTER_Z] = C[C_PREFILTER_PSI] = pf or 0.0
    if p.liftoff is not None:
        C[C_LIFT] = p.liftoff.height
        C[C_LIFT_MASS] = float(p.liftoff.identify_mass)
    C[C_TCAP] = p.torque_cap or 0.0
    if p.mass_scaling is not None:
        C[C_MSCALE] = p.mass_scaling.floor
        C[C_MKNEE] = p.mass_scaling.knee
        C[C_MSCALE_XY] = float(p.mass_scaling.xy)
    else:
        C[C_MKNEE] = 1.0
    C[C_DHAT] = float(p.uses_dhat())
    C[C_OUTER] = OUTER_CODES[p.outer_loop]
    return C


# --- the three named controllers of the family ---------------------------------

class ThesisASMC(SlidingModeParams):
    """The thesis's adaptive sliding mode controller (Table 5.2 gains).

    Its default law is Appendix B's ``proportional`` one, the code the
    thesis's figures come from: with Table 5.2's betas the text's
    ``integral`` law (4.13) leaves the flight envelope at 0.28 s
    (docs/thesis-notes.md), so a scenario that names no law flies."""

    name: Literal["asmc"] = "asmc"
    adaptive_law: Literal["integral", "proportional", "fixed"] = Field(
        "proportional", description="proportional (Appendix B, default) | integral (4.13) | "
                                    "fixed")


class ClassicalSMC(SlidingModeParams):
    """Classical SMC: the fixed switching gain K (4.8), sign switching by default."""

    name: Literal["smc"] = "smc"

    def resolved_law(self) -> str:
        return "fixed"

    def resolved_switching(self) -> str:
        return self.switching or "sign"


class PhysicalASMC(SlidingModeParams):
    """The physical-flight ASMC: the same law with the ``physical`` options and
    gains (docs/physical-asmc.md)."""

    name: Literal["asmc-physical"] = "asmc-physical"
    gains: str = Field("physical-asmc", description="gain preset")
    options: Literal["physical", "claims"] | None = Field("physical", description="named "
                                                                               "option preset")



class DobASMC(PhysicalASMC):
    """The physical-flight ASMC with the estimator's disturbance estimate in its
    equivalent control (default estimator: the disturbance observer "dob";
    docs/controllers.md, "dob-asmc and the estimator stage")."""

    name: Literal["dob-asmc"] = "dob-asmc"
    gains: str = Field("dob-asmc", description="gain preset")

    def uses_dhat(self) -> bool:
        return True


class ClaimsASMC(DobASMC):
    """The claims configuration (docs/claims-config.md): dob-asmc with the gains
    and options "claims" (the yaw command shaped for the rotors' reaction
    torque), an observer that models that torque, and the time-optimal
    take-off in front of it; one gain set for the nominal, wind and mass
    scenarios."""

    name: Literal["asmc-claims"] = "asmc-claims"
    gains: str = Field("claims", description="gain preset")
    options: Literal["physical", "claims"] | None = Field("claims", description="named "
                                                                             "option preset")
    takeoff: Takeoff | None = Field(Takeoff(), description="the time-optimal take-off "
                                                           "(false: off)")


def pack_claims(p: ClaimsASMC, model: Airframe) -> np.ndarray:
    """The parameter vector of asmc-claims (``takeoff.TAKEOFF_PARAMS``): the
    family's, then the take-off's (zeros when off)."""
    from .takeoff import (C_TO_AIM, C_TO_CHECK, C_TO_COAST, C_TO_FLARE, C_TO_FLOOR,
                          C_TO_KPSI, C_TO_MIN, C_TO_ON, C_TO_PRE, C_TO_PRE_MAX, C_TO_TCAP,
                          C_TO_TINT, C_TO_TOL, C_TO_TOLV, C_TO_WATT, C_TO_XY, TAKEOFF_PARAMS)
    C = np.zeros(TAKEOFF_PARAMS.size)
    C[:PARAMS.size] = pack_sliding_mode(p, model)
    to = p.takeoff
    if to is not None:
        C[C_TO_ON] = 1.0
        C[C_TO_COAST], C[C_TO_FLOOR], C[C_TO_AIM] = to.coast, to.floor, to.aim
        C[C_TO_KPSI], C[C_TO_WATT] = to.k_psi, to.w_att
        C[C_TO_CHECK], C[C_TO_TOL], C[C_TO_MIN] = to.check, to.tol, to.min_climb
        C[C_TO_FLARE] = to.flare
        C[C_TO_XY], C[C_TO_TCAP], C[C_TO_TINT] = to.xy_rate, to.torque_cap, to.hold_integral
        C[C_TO_PRE], C[C_TO_PRE_MAX], C[C_TO_TOLV] = to.pre_tilt, to.pre_tilt_max, to.tol_v
    return C

