"""State layouts and conventions, in one place.

Conventions: SI units, radians; world frame x, y horizontal, z up (gravity is
-g along z); Euler angles ZYX (yaw psi, pitch theta, roll phi) with the
body-to-world rotation R = Rz(psi) Ry(theta) Rx(phi), the matrix of (3.23).

Every plant state vector has ``NX = 16`` slots: the first twelve hold the
model's own layout, the last four the rotor speeds w1..w4 [rad/s] (motor
states in physical mode, the speeds implied by the command in ideal mode).

Reduced (thesis) model, the order of (3.34)::

    [phi, dphi, theta, dtheta, psi, dpsi, z, dz, x, dx, y, dy, w1, w2, w3, w4]

Newton-Euler model (3.8-3.23)::

    [x, y, z, u, v, w, phi, theta, psi, p, q, r, w1, w2, w3, w4]

with the position in the world frame, (u, v, w) the body-frame velocity and
(p, q, r) the body rates.

The controllers always see an *observation* in the thesis order (3.34):
angles, Euler-angle rates, world position and world velocity, whatever the
plant's layout (see :func:`quadsmc.model.observe`).
"""

from __future__ import annotations

import numpy as np

NX = 16
N_ROTORS = 4

# reduced model, thesis order (3.34); also the observation layout
PHI, DPHI, THETA, DTHETA, PSI, DPSI, Z, DZ, X, DX, Y, DY = range(12)
# Newton-Euler model
NE_X, NE_Y, NE_Z, NE_U, NE_V, NE_W = range(6)
NE_PHI, NE_THETA, NE_PSI, NE_P, NE_Q, NE_R = range(6, 12)
# rotor speeds (both layouts)
W1, W2, W3, W4 = range(12, 16)

N_OBS = 12
REDUCED_NAMES = ("phi", "dphi", "theta", "dtheta", "psi", "dpsi",
                 "z", "dz", "x", "dx", "y", "dy", "w1", "w2", "w3", "w4")
NEWTON_EULER_NAMES = ("x", "y", "z", "u", "v", "w", "phi", "theta", "psi",
                      "p", "q", "r", "w1", "w2", "w3", "w4")

# model codes
MODEL_REDUCED = 0
MODEL_NEWTON_EULER = 1
MODEL_CODES = {"reduced": MODEL_REDUCED, "newton-euler": MODEL_NEWTON_EULER}

# control channels, in the order used by every gain vector
CHANNELS = ("phi", "theta", "psi", "z", "x", "y")
CH_PHI, CH_THETA, CH_PSI, CH_Z, CH_X, CH_Y = range(6)
N_CH = 6


def names(model: str) -> tuple[str, ...]:
    """Slot names of a model's state vector."""
    return REDUCED_NAMES if model == "reduced" else NEWTON_EULER_NAMES


def pack(model: str, **values: float) -> np.ndarray:
    """A state vector with the named slots set and every other slot zero.

    >>> pack("reduced", z=1.0)[Z]
    1.0
    """
    layout = names(model)
    x = np.zeros(NX)
    for key, val in values.items():
        if key not in layout:
            raise ValueError(f"state: unknown slot {key!r} for model {model!r}; "
                             f"allowed: {', '.join(layout)}")
        x[layout.index(key)] = float(val)
    return x


def unpack(model: str, x: np.ndarray) -> dict[str, float]:
    """The named slots of a state vector."""
    return {k: float(v) for k, v in zip(names(model), x)}
