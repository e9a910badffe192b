"""Body-rate loop ("rates"): a commanded collective thrust and body rates
(T, p_d, q_d, r_d) -> U, the inner loop of the gym's ``thrust_rates`` action
mode (``quadsmc.gym``).

The action interface "collective thrust and body rates" is the one most
learned quadrotor policies command (Kaufmann, Bauersfeld & Scaramuzza 2022,
"A benchmark comparison of learned control policies for agile quadrotor
flight", ICRA); the loop below it is the proportional body-rate loop of a
flight stack's rate controller (PX4's ``mc_rate_control``, its P term) with
the rigid body's dynamics fed forward (computed torque; the rotational
dynamics J w' = tau - w x J w as in Mahony, Kumar & Corke 2012, "Multirotor
aerial vehicles", IEEE Robotics & Automation Magazine).

The measured body rates come from the measured Euler angles and rates by the
ZYX kinematics, w = W(phi, theta) (dphi, dtheta, dpsi) with
W = [[1, 0, -s_theta], [0, c_phi, s_phi c_theta], [0, -s_phi, c_phi c_theta]]
(the inverse of (3.22); e.g. Stevens, Lewis & Johnson, "Aircraft control and
simulation", the Euler kinematical equations): :func:`quadsmc.model.dynamics.body_rates`.
Then, with J = diag(Ixx, Iyy, Izz) and Im the rotor inertia the controller
believes, Omega the net rotor speed::

    U1 = T
    (U2, U3, U4) = J k_rate (w_d - w) + w x J w + (-Im q Omega, Im p Omega, 0)

The last two terms cancel the Newton-Euler plant's rigid-body and rotor
gyroscopic terms (3.9, 3.18; the signs of (3.26)-(3.27)), so with exact
torques each axis is w_j' = k_j (w_d,j - w_j): a first-order lag of time
constant 1/k_j, to which the rotors add their motor lag.  U then goes
through the scenario's allocation (``sim/actuator.py``: the inverse mixer of
the airframe, rotors clamped to [0, w_max]; ``airmode`` in the physical
scenarios).  No integrator (no state): the loop rests on the model's inertia.
On yaw, physical mode's rotor spin-up reaction torque Im dOmega/dt (not fed
forward) adds c = Im / (2 d w_h) times the torque's rate, so the yaw loop is
k (1 + c s) / (tau_m s^2 + (1 + k c) s + k) and settles slower than roll and
pitch (docs/gym.md).

The command lives in the parameter row (``cmd``: T, p, q, r), which the gym
rewrites every step (as the open loop's rotor speeds); in a scenario it is a
fixed command (``thrust``, ``rates``).  It does not track the scenario's
reference, so ``closed_loop`` is False (``quadsmc compare`` leaves it out,
the conformance suite skips the hover-at-reference property; tests/test_gym.py
tests the loop's own properties).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from ..jit import Layout, jitable
from ..model.dynamics import body_rates
from ..params import A_IM, A_IXX, A_IYY, A_IZZ, N_AIRFRAME, Airframe
from ..state import DPHI, DPSI, DTHETA, PHI, THETA
from .base import OUT_PHI_REF, OUT_THETA_REF, ControllerSpec

PARAMS = Layout(("airframe", N_AIRFRAME), ("cmd", ("thrust", "p", "q", "r")),
                ("k_rate", ("p", "q", "r")))
C_CMD, C_K = PARAMS.starts("cmd", "k_rate")
STATE = Layout()
INFO = Layout()

#: default rate-loop gains [1/s]: time constant 50 ms, which with the 20 ms
#: motor lag of physical mode gives the pair of poles of 0.02 s^2 + s + 20 = 0,
#: damping 0.79 (below the 500 Hz control rate's reach by a factor of ~10)
K_RATE = (20.0, 20.0, 20.0)

_Gain = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
_Rate = Annotated[float, Field(allow_inf_nan=False)]


class RatesParams(BaseModel):
    """A collective thrust and body-rate command, and the rate loop's gains."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    name: Literal["rates"] = "rates"
    thrust: float | Literal["hover"] = Field(
        "hover", description="collective thrust command T [N] (>= 0); hover: m g of the "
                             "believed airframe")
    rates: tuple[_Rate, _Rate, _Rate] = Field(
        (0.0, 0.0, 0.0), description="body-rate command (p, q, r) [rad/s]")
    k_rate: tuple[_Gain, _Gain, _Gain] = Field(
        K_RATE, description="rate-loop gain per body axis (p, q, r), > 0: 1 / the loop's "
                            "time constant without motor lag [1/s]")
    model: dict[str, float] = Field({}, description="airframe overrides the controller "
                                                    "believes (params.Airframe fields)")

    @field_validator("thrust")
    @classmethod
    def _thrust(cls, v):
        if v != "hover" and not (math.isfinite(v) and v >= 0.0):
            raise ValueError("must be a finite thrust >= 0, or 'hover'")
        return v

    def summary(self) -> dict:
        return {"adaptive_law": None, "switching": None}


def pack(p: RatesParams, model: Airframe) -> np.ndarray:
    C = np.zeros(PARAMS.size)
    C[PARAMS.slice("airframe")] = model.to_array()
    C[C_CMD] = model.m * model.g if p.thrust == "hover" else p.thrust
    C[C_CMD + 1:C_CMD + 4] = p.rates
    C[PARAMS.slice("k_rate")] = p.k_rate
    return C


@jitable
def step(t, dtc, meas, Om, dhat, sat, R, C, cs, out):
    phi, theta = meas[PHI], meas[THETA]
    p, q, r = body_rates(phi, theta, meas[DPHI], meas[DTHETA], meas[DPSI])
    Ixx, Iyy, Izz, Im = C[A_IXX], C[A_IYY], C[A_IZZ], C[A_IM]
    # J k (w_d - w) + w x J w + the rotor gyroscopic term's cancellation
    out[0] = C[C_CMD]
    out[1] = Ixx * C[C_K] * (C[C_CMD + 1] - p) + (Izz - Iyy) * q * r - Im * q * Om
    out[2] = Iyy * C[C_K + 1] * (C[C_CMD + 2] - q) + (Ixx - Izz) * p * r + Im * p * Om
    out[3] = Izz * C[C_K + 2] * (C[C_CMD + 3] - r) + (Iyy - Ixx) * p * q
    out[OUT_PHI_REF], out[OUT_THETA_REF] = 0.0, 0.0      # no attitude target
    for k in range(OUT_THETA_REF + 1, out.shape[0]):
        out[k] = 0.0


SPEC = ControllerSpec(name="rates",
                      description="collective thrust and body rates: a P rate loop with "
                                  "inertia and gyroscopic feed-forward (the gym's thrust_rates)",
                      params_model=RatesParams, params=PARAMS, state=STATE, info=INFO,
                      pack=pack, step=step, closed_loop=False)
