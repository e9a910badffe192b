"""Rotors: the mixer (3.32), its inverse with rotor-speed clamping (4.24-4.27).

Plus configuration, rotor numbering and signs of (3.32)::

    U1 = b (w1^2 + w2^2 + w3^2 + w4^2)      collective thrust [N]
    U2 = b L (w4^2 - w2^2)                   roll torque [N m]
    U3 = b L (w1^2 - w3^2)                   pitch torque [N m]
    U4 = d (-w1^2 + w2^2 - w3^2 + w4^2)      yaw torque [N m]
    Omega = -w1 + w2 - w3 + w4               residual rotor speed [rad/s]
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import jitable


@jitable
def mix(w1, w2, w3, w4, b, d, L):
    """(U1, U2, U3, U4, Omega) from rotor speeds, (3.32)."""
    s1, s2, s3, s4 = w1 * w1, w2 * w2, w3 * w3, w4 * w4
    return (b * (s1 + s2 + s3 + s4), b * L * (s4 - s2), b * L * (s1 - s3),
            d * (-s1 + s2 - s3 + s4), -w1 + w2 - w3 + w4)


@jitable
def unmix_squared(U1, U2, U3, U4, b, d, L):
    """Squared rotor speeds that produce (U1..U4): the exact inverse of (3.32)."""
    t = U1 / (4.0 * b)
    y = U4 / (4.0 * d)
    return (t + U3 / (2.0 * b * L) - y, t - U2 / (2.0 * b * L) + y,
            t - U3 / (2.0 * b * L) - y, t + U2 / (2.0 * b * L) + y)


@jitable
def clamped_speed(w_sq, w_max):
    """Rotor speed from a squared-speed demand, clamped to [0, w_max]."""
    if w_sq <= 0.0:
        return 0.0
    w = math.sqrt(w_sq)
    return w if w < w_max else w_max


def mixer(w, p) -> np.ndarray:
    """[U1, U2, U3, U4, Omega] for rotor speeds ``w`` (4,) and an Airframe ``p``."""
    return np.array(mix(*map(float, w), p.b, p.d, p.L))


def rotor_speeds(u, p, clamp: bool = True) -> np.ndarray:
    """Rotor speeds for U = ``u`` (4,): the inverse mixer, clamped to [0, w_max]
    when ``clamp`` (4.24-4.27 as rotor limits); negative squared speeds give 0."""
    sq = unmix_squared(*map(float, u), p.b, p.d, p.L)
    wmax = p.w_max if clamp else math.inf
    return np.array([clamped_speed(s, wmax) for s in sq])


def inverse_mixer(u, p) -> np.ndarray:
    """Squared rotor speeds for U = ``u``, unclamped (may be negative)."""
    return np.array(unmix_squared(*map(float, u), p.b, p.d, p.L))
