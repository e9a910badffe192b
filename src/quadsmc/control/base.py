"""The controller contract.

A controller is one module that declares a :class:`ControllerSpec`:

* ``name`` and a one-line ``description``;
* ``params_model``: its pydantic parameter model (gains included), whose
  field ``name`` is ``Literal[<name>]`` (the scenario schema's
  ``[controller]`` table is the union of these models, discriminated by
  ``name``), with units in the field descriptions and named ``presets``;
* three :class:`~quadsmc.jit.Layout` s: ``params`` (the flat parameter
  vector C), ``state`` (the controller state, passed in and out), ``info``
  (what it logs beside the common columns, one column per slot);
* ``pack(params, airframe) -> C``: the offline part (presets resolved, a
  Riccati solve, ...), from the parameter model and the airframe the
  controller believes;
* ``step``: one jitable control update with the signature of
  :func:`step_signature`.

The kernel knows nothing else of a controller: it calls
:func:`quadsmc.control.registry.control_step` with the registry index, which
compiles only the one controller a run flies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from ..jit import Layout
from ..state import CHANNELS

#: the common head of the controller output vector: U1 [N], U2..U4 [N m],
#: and the roll and pitch the controller steers to [rad] (logged as
#: phi_ref, theta_ref; 0 for a controller without an attitude target)
OUT_U, OUT_PHI_REF, OUT_THETA_REF = 0, 4, 5
N_OUT = 6

#: a per-channel gain table of a parameter model (``{ z = 30 }`` over the
#: preset), or one number for every channel (channels of ``state.CHANNELS``)
ChannelGains = dict[str, float] | float


def check_channel_gains(v: ChannelGains, positive: bool = False, finite: bool = True,
                        what: str = "a gain") -> ChannelGains:
    """A :data:`ChannelGains` value checked: known channels, finite (unless
    not ``finite``: inf allowed), >= 0 (> 0 with ``positive``); raises
    ``ValueError`` (pydantic's one-line error) naming ``what`` it is."""
    table = v if isinstance(v, dict) else dict.fromkeys(CHANNELS, v)
    bound = "> 0" if positive else ">= 0"
    for c, g in table.items():
        if c not in CHANNELS:
            raise ValueError(f"unknown channel {c!r}; allowed: {', '.join(CHANNELS)}")
        if not ((g > 0.0 if positive else g >= 0.0) and (math.isfinite(g) or not finite)):
            raise ValueError(f"{c} = {g}: {what} must be "
                             + (f"finite and {bound}" if finite else bound))
    return v


def preset_vector(preset: dict[str, float], over: ChannelGains) -> np.ndarray:
    """The six values of a gain block, order of ``state.CHANNELS``: the
    preset's table with the overrides ``over`` (a table, or one number for all)."""
    table = {**preset, **(over if isinstance(over, dict) else dict.fromkeys(CHANNELS, over))}
    return np.array([table[c] for c in CHANNELS], dtype=np.float64)


class PresetGainsParams(BaseModel):
    """The head of a parameter model whose gains are a named preset with
    per-channel overrides (pd, se3, indi): ``name``, ``gains``, ``kp``,
    ``kd`` and the believed airframe ``model``.  A subclass narrows ``name``
    and ``gains`` to its Literals and sets ``PRESETS`` (preset -> block ->
    channel -> gain); it may redeclare ``kp``/``kd`` for their meaning."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    PRESETS: ClassVar[dict[str, dict[str, dict[str, float]]]] = {}
    name: str
    gains: str
    kp: ChannelGains = Field({}, description="proportional gains over the preset, per "
                                             "channel (phi, theta, psi, z, x, y) [1/s^2]")
    kd: ChannelGains = Field({}, description="derivative gains over the preset, per "
                                             "channel [1/s]")
    model: dict[str, float] = Field({}, description="airframe overrides the controller "
                                                    "believes (params.Airframe fields)")

    @field_validator("kp", "kd")
    @classmethod
    def _channels(cls, v):
        return check_channel_gains(v)

    def gain_vector(self, block: str) -> np.ndarray:
        """The six gains of ``block`` ("kp" or "kd"), order of ``state.CHANNELS``."""
        return preset_vector(self.PRESETS[self.gains][block], getattr(self, block))

    def summary(self) -> dict:
        """What metrics.json records of the controller."""
        return {"adaptive_law": None, "switching": None}


class FilteredTiltParams(PresetGainsParams):
    """:class:`PresetGainsParams` with the command filter of the desired
    attitude and the tilt limits of a thrust-vector outer loop (pd, indi)."""

    filter_wn: float = Field(30.0, gt=0, allow_inf_nan=False,
                             description="command filter natural frequency [rad/s]")
    filter_zeta: float = Field(1.0, gt=0, allow_inf_nan=False,
                               description="command filter damping [-]")
    tilt_max: float = Field(0.6, gt=0, lt=math.pi / 2,
                            description="desired roll/pitch limit [rad]")
    thrust_tilt: bool = Field(False, description="bound the vertical demand below and cap "
                                                 "the tilt to the thrust the rotors have")


def critical_gains(wn: dict[str, float]) -> dict[str, dict[str, float]]:
    """kp = wn^2, kd = 2 wn per channel: each loop a critically damped double
    pole at -wn (a preset of :class:`PresetGainsParams`)."""
    return {"kp": {c: w * w for c, w in wn.items()}, "kd": {c: 2.0 * w for c, w in wn.items()}}


def step_signature(t, dtc, meas, Om, dhat, sat, R, C, cs, out):
    """The contract of ``ControllerSpec.step`` (documentation only).

    Parameters
    ----------
    t : float
        Time of the update [s].
    dtc : float
        Control period [s] (zero-order hold until the next update).
    meas : ndarray (12,)
        What the controller sees, thesis order (3.34): angles, Euler-angle
        rates, world position, world velocity (after the sensor and delay).
    Om : float
        Net rotor speed w2 + w4 - w1 - w3 [rad/s] (gyroscopic term).
    dhat : ndarray (4,)
        The estimator stage's disturbance estimate on the roll, pitch, yaw and
        z accelerations (zeros with no estimator).
    sat : bool
        Whether the actuator could not apply the previous command.
    R : ndarray
        The reference vector (:mod:`quadsmc.reference`).
    C : ndarray
        The controller's parameter vector (``params`` layout, from ``pack``).
    cs : ndarray
        The controller state (``state`` layout), advanced in place; all
        zeros before the first update.
    out : ndarray (N_OUT + info.size,)
        Written: U1..U4, phi_ref, theta_ref, then the info slots.
    """


@dataclass(frozen=True)
class ControllerSpec:
    """What a controller declares (see the module docstring)."""

    name: str
    description: str
    params_model: type[BaseModel]
    params: Layout
    state: Layout
    info: Layout
    pack: Callable[[BaseModel, object], np.ndarray]
    step: Callable
    #: gain blocks of ``params`` that ``quadsmc tune`` tunes without --params
    tunable: tuple[str, ...] = ()
    #: named parameter presets (documentation; the model resolves them)
    presets: dict[str, str] = field(default_factory=dict)
    #: False for a controller that does not track the scenario's reference
    #: (the open loop; the gym's body-rate loop ``rates``): the conformance
    #: suite then skips the closed-loop properties, ``quadsmc compare`` leaves
    #: it out
    closed_loop: bool = True
    #: per fidelity mode ("ideal", "physical"), parameter values that apply
    #: unless the scenario's [controller] table sets them: the documented
    #: default a controller flies with in that mode (e.g. thrust limits that
    #: only rotors need); the table always wins
    mode_defaults: dict[str, dict] = field(default_factory=dict)
    #: the estimator stage (``quadsmc.estimators``) a flight of this
    #: controller runs when its scenario has no ``[estimator]`` table
    estimator: str = "none"
    #: that estimator's parameters when the scenario has no ``[estimator]``
    #: table (a table replaces them: its missing fields take the estimator's
    #: own defaults)
    estimator_defaults: dict = field(default_factory=dict)

    def info_columns(self) -> tuple[str, ...]:
        return self.info.columns()

    def out_size(self) -> int:
        return N_OUT + self.info.size
