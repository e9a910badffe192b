"""Disturbance schedules (3.37): steps on the roll, pitch, yaw and z channels.

A step of the given size acts on each channel for t0 <= t < t1, as an
acceleration [rad/s^2, m/s^2] added to the model.  The thesis's wind
(section 5.2) is +-1.8 from 5 s to 15 s on all four channels.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .jit import jitable_inline

D_T0, D_T1, D_PHI, D_THETA, D_PSI, D_Z = range(6)
N_DIST = 6


@jitable_inline
def dist_eval(D, t):
    """(d_phi, d_theta, d_psi, d_z) at time ``t`` (straight-line code: it is
    inlined into the kernel)."""
    on = 1.0 * (D[D_T0] <= t) * (t < D[D_T1])
    return on * D[D_PHI], on * D[D_THETA], on * D[D_PSI], on * D[D_Z]


class StepDisturbance(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")
    t0: float = Field(5.0, ge=0, allow_inf_nan=False)
    t1: float = Field(15.0, ge=0, allow_inf_nan=False)
    phi: float = Field(0.0, allow_inf_nan=False)
    theta: float = Field(0.0, allow_inf_nan=False)
    psi: float = Field(0.0, allow_inf_nan=False)
    z: float = Field(0.0, allow_inf_nan=False)

    def to_array(self) -> np.ndarray:
        return np.array([self.t0, self.t1, self.phi, self.theta, self.psi, self.z])

    @classmethod
    def wind(cls, size: float, t0: float = 5.0, t1: float = 15.0) -> "StepDisturbance":
        """The thesis's step wind: ``size`` on all four channels."""
        return cls(t0=t0, t1=t1, phi=size, theta=size, psi=size, z=size)

    @classmethod
    def wind_rows(cls, sizes, t0: float = 5.0, t1: float = 15.0) -> np.ndarray:
        """``wind(size, t0, t1).to_array()`` of every size in ``sizes``, one row
        each, validated as :meth:`wind` validates them (a sweep's many cases)."""
        sizes = np.asarray(sizes, dtype=float).ravel()
        for bad in sizes[~np.isfinite(sizes)][:1]:
            cls.wind(float(bad), t0, t1)                   # raises the model's error
        rows = np.tile(cls.wind(0.0, t0, t1).to_array(), (sizes.size, 1))
        rows[:, [D_PHI, D_THETA, D_PSI, D_Z]] = sizes[:, None]
        return rows


NO_DISTURBANCE = StepDisturbance(t0=0.0, t1=0.0)
