"""Disturbance observer ("dob"): a first-order observer per channel of the
lumped disturbance on the roll, pitch, yaw and z accelerations.

The disturbance-observer idea of Ohishi et al. (1987), in the form of the
survey by Chen, Yang, Guo and Li (2016), "Disturbance-observer-based control
and related methods: an overview" (IEEE Trans. Ind. Electron. 63(2)): per
channel the measured velocity obeys the nominal model plus a lumped
disturbance,

    dw/dt = a(x, u) + d,      w = dphi, dtheta, dpsi (Euler-angle rates), dz,

with a from the thesis's reduced model (3.26)-(3.29) and the airframe the
controller believes:

    a_phi   = f_phi   + U2 / Ixx        f of (3.26)-(3.28), rotors' gyroscopic
    a_theta = f_theta + U3 / Iyy        term with the net speed of the
    a_psi   = f_psi   + U4 / Izz        previous command
    a_z     = -g + cos(phi) cos(theta) U1 / m

and the estimate follows the first-order observer dhat' = wn (d - dhat),
realised without differentiating w (internal state p = dhat - wn w):
p' = -wn (p + wn w + a).  Everything the nominal model leaves out lands in
d: the wind, a wrong mass or inertia, the Newton-Euler plant's difference
from the reduced model, allocation and rotor limits.

Discretisation (explicit Euler at the control rate, period h): at update k,
from the velocity increment over the last period and the model's
acceleration over it (the previous command ``out_prev`` held over the
period),

    dhat_k = dhat_{k-1} + wn (w_k - w_{k-1} - h (a_{k-1} + dhat_{k-1})).

For a constant d and a model that matches the plant, w_k - w_{k-1} =
h (a_{k-1} + d), so dhat_k - d = (1 - wn h) (dhat_{k-1} - d): the sampled
first-order response, time constant about 1/wn (wn h < 1 is required: a
monotone response; ``pack`` refuses more).

Nominal-model details:

* the inputs as the actuator lets them through (the usual guard of a
  disturbance observer against actuator saturation: an input the rotors
  cannot deliver is not mistaken for a disturbance).  With the rotor
  actuator the held command goes through the scenario's allocation and the
  rotor limits (``sim.actuator``, with the believed airframe's b, d, L and
  w_max), the mixer (3.32) of the speeds commanded, and a first-order lag of
  the motor time constant ``motor_tau`` (exact over the period: its mean; the
  lag states are estimator state, at rest at the start as the plant's
  rotors are); the net rotor speed of the gyroscopic term is the lagged
  commanded speeds'.  The lag is linear in U: what the motors' square law
  adds (thrust lost to speed jitter under noise) stays in d and is
  compensated.  With the ideal actuator: the command itself;
* the z channel's mass is the one the controller's thrust law used for the
  previous command when the controller logs it (info column ``m_hat``), so
  that the observer estimates what that law did not account for;
* on the ground the contact force is not a disturbance to compensate: with
  ground contact the z estimate is held at 0 until the measured height has
  risen ``liftoff_height`` above the start.

The estimate is written on every update; the first update only initialises
(dhat = 0).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from ..errors import QuadsmcError
from ..jit import Layout, jitable
from ..model.dynamics import attitude_drift, body_rates_trig
from ..model.rotors import clamped_speed, mix, unmix_squared
from ..sim.actuator import ALLOC_AIRMODE, ALLOC_CODES, ALLOC_PRIORITY, allocate_priority
from ..params import (A_B, A_D, A_G, A_IM, A_IXX, A_IYY, A_IZZ, A_L, A_M, A_WMAX,
                      N_AIRFRAME)
from ..state import DPHI, DPSI, DTHETA, DZ, PHI, THETA, Z
from .base import EstimatorContext, EstimatorSpec

#: the observer's channels, the order of ``dhat``
DOB_CHANNELS = ("phi", "theta", "psi", "z")

PARAMS = Layout(
    ("airframe", N_AIRFRAME),      # the nominal model: what the controller believes
    ("wn", DOB_CHANNELS),          # observer bandwidths [rad/s]
    ("tau", 1),                    # motor lag of the rotors [s] (0: none)
    ("rotors", 1),                 # 1: the rotor actuator (allocation, limits, lag)
    ("alloc", 1),                  # its allocation (sim.actuator ALLOC_* code)
    ("liftoff", 1),                # z estimate held until this height above the start [m]
    ("mass_slot", 1),              # slot of out_prev holding the controller's mass (-1: none)
    ("body", 1),                   # 1: rotation model in body rates (Newton-Euler plant)
    ("react", 1),                  # 1: the rotors' reaction torque in the yaw model
)
E_WN, E_TAU, E_ROTORS, E_ALLOC, E_LIFT, E_MASS_SLOT, E_BODY, E_REACT = PARAMS.starts(
    "wn", "tau", "rotors", "alloc", "liftoff", "mass_slot", "body", "react")

STATE = Layout(
    ("dhat", DOB_CHANNELS),                          # the estimate
    ("rate", ("phi", "theta", "psi", "z")),          # the model's velocities at the previous update
    ("u_lag", ("U1", "U2", "U3", "U4")),             # the applied inputs (their lag)
    ("w", ("w1", "w2", "w3", "w4")),                 # the rotors' speeds (their lag) [rad/s]
    ("tilt", 1),                                     # cos(phi) cos(theta) at the previous update
    ("z0", 1),                                       # height at the first update [m]
    ("air", 1),                                      # 1 once the z estimate runs
    ("started", 1),
)
S_DHAT, S_RATE, S_ULAG, S_W, S_TILT, S_Z0, S_AIR, S_STARTED = STATE.starts(
    "dhat", "rate", "u_lag", "w", "tilt", "z0", "air", "started")

#: default bandwidth of every channel [rad/s]
WN_DEFAULT = 20.0
#: default z hold height with ground contact [m] (the physical ASMC's lift-off height)
LIFTOFF_DEFAULT = 0.03


class DOBParams(BaseModel):
    """The disturbance observer's parameters (``[estimator] name = "dob"``)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    name: Literal["dob"] = "dob"
    wn: dict[str, float] | float = Field(
        {}, description="observer bandwidth per channel (phi, theta, psi, z), over the "
                        f"default {WN_DEFAULT:g}, or one number for all [rad/s]; wn x "
                        "control period must be < 1")
    motor_tau: float | None = Field(
        None, ge=0, allow_inf_nan=False,
        description="first-order motor lag of the nominal model [s]; default: the believed "
                    "airframe's motor_tau (rotor actuator only)")
    liftoff_height: float | None = Field(
        None, ge=0, allow_inf_nan=False,
        description="z estimate held at 0 until the measured height exceeds the start by "
                    f"this [m]; default {LIFTOFF_DEFAULT:g} with ground contact, 0 without")
    reaction: bool = Field(
        False, description="the rotors' spin-up reaction torque Im dOmega/dt (of the lagged "
                           "speeds) in the nominal yaw model (rotor actuator only)")
    controller_mass: bool = Field(
        True, description="z model with the mass the controller's thrust law used (its "
                          "m_hat info column) when it logs one; false: the believed "
                          "airframe's mass")

    @field_validator("wn")
    @classmethod
    def _channels(cls, v):
        table = v if isinstance(v, dict) else dict.fromkeys(DOB_CHANNELS, v)
        for c, w in table.items():
            if c not in DOB_CHANNELS:
                raise ValueError(f"unknown channel {c!r}; allowed: {', '.join(DOB_CHANNELS)}")
            if not (math.isfinite(w) and w > 0.0):
                raise ValueError(f"{c} = {w}: a bandwidth must be finite and > 0 [rad/s]")
        return v

    def wn_vector(self) -> np.ndarray:
        """The four bandwidths [rad/s], order of ``DOB_CHANNELS``."""
        over = self.wn if isinstance(self.wn, dict) else dict.fromkeys(DOB_CHANNELS, self.wn)
        table = {**dict.fromkeys(DOB_CHANNELS, WN_DEFAULT), **over}
        return np.array([table[c] for c in DOB_CHANNELS], dtype=np.float64)


def pack(p: DOBParams, ctx: EstimatorContext) -> np.ndarray:
    """The parameter vector (``PARAMS``) of a disturbance observer.

    Parameters
    ----------
    p : DOBParams
        The validated parameters.
    ctx : EstimatorContext
        The believed airframe, the control period, the actuator and ground.

    Returns
    -------
    ndarray (PARAMS.size,)

    Raises
    ------
    QuadsmcError
        A bandwidth with wn x control period >= 1.
    """
    E = np.zeros(PARAMS.size)
    E[PARAMS.slice("airframe")] = ctx.model.to_array()
    wn = p.wn_vector()
    for c, w in zip(DOB_CHANNELS, wn):
        if w * ctx.dtc >= 1.0:
            raise QuadsmcError(f"estimator.wn.{c} = {w:g}: wn x control period = "
                               f"{w * ctx.dtc:.3g}; must be < 1 (wn < {1.0 / ctx.dtc:g} "
                               f"rad/s at this control rate)")
    E[PARAMS.slice("wn")] = wn
    if ctx.rotors:
        E[E_TAU] = ctx.model.motor_tau if p.motor_tau is None else p.motor_tau
    E[E_ROTORS] = float(ctx.rotors)
    E[E_ALLOC] = ALLOC_CODES[ctx.allocation]
    if p.liftoff_height is not None:
        E[E_LIFT] = p.liftoff_height
    else:
        E[E_LIFT] = LIFTOFF_DEFAULT if ctx.ground else 0.0
    E[E_MASS_SLOT] = (ctx.info_start + ctx.info.index("m_hat")
                      if p.controller_mass and "m_hat" in ctx.info else -1.0)
    E[E_BODY] = float(ctx.plant == "newton-euler")
    E[E_REACT] = float(p.reaction and ctx.rotors)
    return E


@jitable
def lag(c, x0, keep, share):
    """A first-order lag over one period of the held input ``c`` from ``x0``,
    x(t) = c + (x0 - c) exp(-t/tau): (its mean over the period, its value at
    the end), with keep = exp(-h/tau), share = tau/h (1 - keep) (both 0
    without lag)."""
    dx = x0 - c
    return c + dx * share, c + dx * keep


@jitable
def applied_inputs_mean(out_prev, E, es, dtc):
    """The inputs the actuator applied over the last period, on the mean:
    (U1, U2, U3, U4, Omega); advances the lag states in ``es`` (rotor
    actuator).  Ideal actuator: the command, Omega of its inverse mixer."""
    U1, U2, U3, U4 = out_prev[0], out_prev[1], out_prev[2], out_prev[3]
    b, d, L = E[A_B], E[A_D], E[A_L]
    if E[E_ROTORS] == 0.0:
        s1, s2, s3, s4 = unmix_squared(U1, U2, U3, U4, b, d, L)
        Om = (-clamped_speed(s1, math.inf) + clamped_speed(s2, math.inf)
              - clamped_speed(s3, math.inf) + clamped_speed(s4, math.inf))
        return U1, U2, U3, U4, Om
    wmax = E[A_WMAX]
    alloc = E[E_ALLOC]
    if alloc == ALLOC_PRIORITY or alloc == ALLOC_AIRMODE:
        s1, s2, s3, s4, _ = allocate_priority(U1, U2, U3, U4, b, d, L, wmax * wmax,
                                              alloc == ALLOC_AIRMODE)
    else:
        s1, s2, s3, s4 = unmix_squared(U1, U2, U3, U4, b, d, L)
    c1, c2 = clamped_speed(s1, wmax), clamped_speed(s2, wmax)
    c3, c4 = clamped_speed(s3, wmax), clamped_speed(s4, wmax)
    # what the rotor limits let through (3.32 of the speeds commanded)
    V1, V2, V3, V4, _ = mix(c1, c2, c3, c4, b, d, L)
    tau = E[E_TAU]
    keep, share = 0.0, 0.0
    if tau > 0.0:
        keep = math.exp(-dtc / tau)
        share = tau / dtc * (1.0 - keep)
    V1, es[S_ULAG] = lag(V1, es[S_ULAG], keep, share)
    V2, es[S_ULAG + 1] = lag(V2, es[S_ULAG + 1], keep, share)
    V3, es[S_ULAG + 2] = lag(V3, es[S_ULAG + 2], keep, share)
    V4, es[S_ULAG + 3] = lag(V4, es[S_ULAG + 3], keep, share)
    m1, es[S_W] = lag(c1, es[S_W], keep, share)
    m2, es[S_W + 1] = lag(c2, es[S_W + 1], keep, share)
    m3, es[S_W + 2] = lag(c3, es[S_W + 2], keep, share)
    m4, es[S_W + 3] = lag(c4, es[S_W + 3], keep, share)
    return V1, V2, V3, V4, -m1 + m2 - m3 + m4


@jitable
def net_speed(es):
    """The net rotor speed Omega = -w1 + w2 - w3 + w4 of the lag states at the
    end of the last period."""
    return -es[S_W] + es[S_W + 1] - es[S_W + 2] + es[S_W + 3]


@jitable
def model_rates(body, meas, cphi, sphi, cth, sth):
    """The rotation model's rates from the measured Euler-angle rates: the
    body rates (p, q, r) (inverse of 3.22) with ``body``, else the Euler-angle
    rates themselves."""
    dphi, dth, dpsi = meas[DPHI], meas[DTHETA], meas[DPSI]
    if body:
        return body_rates_trig(cphi, sphi, cth, sth, dphi, dth, dpsi)
    return dphi, dth, dpsi


@jitable
def estimate_dob(t, dtc, meas, out_prev, E, es, dhat):
    """One update of the disturbance observer (the contract of
    :mod:`quadsmc.estimators.base`): writes ``dhat`` and advances ``es``."""
    body = E[E_BODY] > 0.0
    cphi, sphi = math.cos(meas[PHI]), math.sin(meas[PHI])
    cth, sth = math.cos(meas[THETA]), math.sin(meas[THETA])
    w0, w1, w2 = model_rates(body, meas, cphi, sphi, cth, sth)
    if es[S_STARTED] == 0.0:
        for i in range(4):
            es[S_DHAT + i] = 0.0
            es[S_ULAG + i] = 0.0
            es[S_W + i] = 0.0
        es[S_Z0] = meas[Z]
        es[S_AIR] = 0.0
        es[S_STARTED] = 1.0
    else:
        react = E[E_REACT] > 0.0
        om0 = net_speed(es) if react else 0.0
        u1, u2, u3, u4, Om = applied_inputs_mean(out_prev, E, es, dtc)
        if react:   # Im dOmega/dt over the period, of the lagged speeds
            u4 += E[A_IM] * (net_speed(es) - om0) / dtc
        Ixx, Iyy, Izz = E[A_IXX], E[A_IYY], E[A_IZZ]
        # (3.26)-(3.28) in the Euler-angle rates, or (3.18) in the body rates:
        # the same gyroscopic terms
        f0, f1, f2 = attitude_drift(es[S_RATE], es[S_RATE + 1], es[S_RATE + 2], Om,
                                    Ixx, Iyy, Izz, E[A_IM])
        m = E[A_M]
        slot = int(E[E_MASS_SLOT])
        if slot >= 0 and out_prev[slot] > 0.0:
            m = out_prev[slot]
        a0 = f0 + u2 / Ixx
        a1 = f1 + u3 / Iyy
        a2 = f2 + u4 / Izz
        a3 = -E[A_G] + es[S_TILT] * u1 / m
        es[S_DHAT] += E[E_WN] * (w0 - es[S_RATE] - dtc * (a0 + es[S_DHAT]))
        es[S_DHAT + 1] += E[E_WN + 1] * (w1 - es[S_RATE + 1] - dtc * (a1 + es[S_DHAT + 1]))
        es[S_DHAT + 2] += E[E_WN + 2] * (w2 - es[S_RATE + 2] - dtc * (a2 + es[S_DHAT + 2]))
        if es[S_AIR] > 0.0:
            es[S_DHAT + 3] += E[E_WN + 3] * (meas[DZ] - es[S_RATE + 3]
                                             - dtc * (a3 + es[S_DHAT + 3]))
    # the z estimate starts once airborne (from the next period on)
    if es[S_AIR] == 0.0 and meas[Z] - es[S_Z0] >= E[E_LIFT]:
        es[S_AIR] = 1.0
    es[S_RATE], es[S_RATE + 1], es[S_RATE + 2], es[S_RATE + 3] = w0, w1, w2, meas[DZ]
    es[S_TILT] = cphi * cth
    d0, d1, d2 = es[S_DHAT], es[S_DHAT + 1], es[S_DHAT + 2]
    if body:
        # a body-axis angular acceleration in the Euler-angle accelerations
        # the controller's model (3.26)-(3.28) has: the matrix of (3.22)
        tth = sth / cth
        d0, d1, d2 = (d0 + sphi * tth * d1 + cphi * tth * d2, cphi * d1 - sphi * d2,
                      (sphi * d1 + cphi * d2) / cth)
    dhat[0], dhat[1], dhat[2], dhat[3] = d0, d1, d2, es[S_DHAT + 3]


SPEC = EstimatorSpec(
    name="dob", description="disturbance observer: first-order, per channel, on the roll, "
                            "pitch, yaw and z accelerations (Chen et al. 2016)",
    params_model=DOBParams, params=PARAMS, state=STATE, pack=pack, step=estimate_dob)
