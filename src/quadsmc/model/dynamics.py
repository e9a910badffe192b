"""Rigid-body dynamics as pure functions.

The ``*_rhs`` functions are the compiled kernel's building blocks: scalar
float arithmetic writing the derivative into ``out`` (no allocation).  The
``*_dynamics`` wrappers are the public ``f(t, x, u, p) -> dx/dt`` form.

Disturbances (3.37) enter as accelerations: ``dist = (d_phi, d_theta, d_psi,
d_z)`` in rad/s^2 (body axes for the Newton-Euler model) and m/s^2.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import jitable, jitable_inline
from ..params import (A_G, A_GC, A_GK, A_IM, A_IXX, A_IYY, A_IZZ, A_M, Airframe)
from .rotors import residual_speed
from ..state import (DPHI, DPSI, DTHETA, DX, DY, DZ, NE_P, NE_PHI, NE_PSI, NE_Q,
                     NE_R, NE_THETA, NE_U, NE_V, NE_W, NE_X, NE_Y, NE_Z, NX, PHI,
                     PSI, THETA, W1, X, Y, Z, MODEL_REDUCED, MODEL_CODES)


@jitable
def ground_force(ground, z, vx, vy, vz, k, c):
    """Landing-gear force (3.14-3.15) in the world frame, the ground at z = 0:
    a spring-damper that only pushes, with viscous friction while in contact
    (zero when ``ground`` is off or above the ground)."""
    if not ground or z >= 0.0:
        return 0.0, 0.0, 0.0
    fz = -k * z - c * vz
    if fz < 0.0:
        fz = 0.0
    return -c * vx, -c * vy, fz


@jitable_inline
def reduced_rhs(x, cphi, sphi, cth, sth, cpsi, spsi, U1, U2, U3, U4, Om, P,
                d_phi, d_theta, d_psi, d_z, ground, out):
    """The thesis's reduced model (3.26)-(3.31), z up, into ``out[0:12]``
    (cphi ... spsi: the cosines and sines of x's Euler angles)."""
    m, g = P[A_M], P[A_G]
    Ixx, Iyy, Izz, Im = P[A_IXX], P[A_IYY], P[A_IZZ], P[A_IM]
    dphi, dtheta, dpsi = x[DPHI], x[DTHETA], x[DPSI]
    out[PHI] = dphi
    out[DPHI] = (Iyy - Izz) / Ixx * dtheta * dpsi + dtheta * Im / Ixx * Om + U2 / Ixx + d_phi
    out[THETA] = dtheta
    out[DTHETA] = (Izz - Ixx) / Iyy * dphi * dpsi - dphi * Im / Iyy * Om + U3 / Iyy + d_theta
    out[PSI] = dpsi
    out[DPSI] = (Ixx - Iyy) / Izz * dphi * dtheta + U4 / Izz + d_psi
    gx, gy, gz = ground_force(ground, x[Z], x[DX], x[DY], x[DZ], P[A_GK], P[A_GC])
    a = U1 / m
    out[Z] = x[DZ]
    out[DZ] = -g + cphi * cth * a + d_z + gz / m
    out[X] = x[DX]
    out[DX] = a * (cphi * sth * cpsi + sphi * spsi) + gx / m
    out[Y] = x[DY]
    out[DY] = a * (cphi * sth * spsi - sphi * cpsi) + gy / m


@jitable
def attitude_drift(dphi, dtheta, dpsi, Om, Ixx, Iyy, Izz, Im):
    """The reduced model's angular accelerations without the torques, the f
    of (3.26)-(3.28): gyroscopic coupling of the Euler-angle rates and the
    rotors' gyroscopic term (net rotor speed ``Om``).  Returns
    (f_phi, f_theta, f_psi) [rad/s^2]."""
    return ((Iyy - Izz) / Ixx * dtheta * dpsi + Im / Ixx * dtheta * Om,
            (Izz - Ixx) / Iyy * dphi * dpsi - Im / Iyy * dphi * Om,
            (Ixx - Iyy) / Izz * dphi * dtheta)


@jitable
def angle_slots(model):
    """State slots of (phi, theta, psi) in ``model``'s layout."""
    if model == MODEL_REDUCED:
        return PHI, THETA, PSI
    return NE_PHI, NE_THETA, NE_PSI


#: largest angle increment that shifted_trig takes by its series [rad]
NEAR_MAX = 0.01
_S3, _S5, _S7 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0
_C2, _C4, _C6, _C8 = -0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0


@jitable
def shifted_trig(c, s, d):
    """(cos(a + d), sin(a + d)) from c = cos a and s = sin a by angle addition,
    cos d and sin d from their Taylor series for |d| <= NEAR_MAX (first
    omitted terms d^10/10! and d^9/9!: below 3e-24), from libm otherwise.
    An RK4 stage's angles are within a few 1e-3 rad of the step's start."""
    if abs(d) <= NEAR_MAX:
        d2 = d * d
        sd = d + d * d2 * (_S3 + d2 * (_S5 + d2 * _S7))
        cd = 1.0 + d2 * (_C2 + d2 * (_C4 + d2 * (_C6 + d2 * _C8)))
    else:
        sd, cd = math.sin(d), math.cos(d)
    return c * cd - s * sd, s * cd + c * sd


@jitable
def rotation(phi, theta, psi):
    """Entries of R = Rz(psi) Ry(theta) Rx(phi), the matrix of (3.23), row major."""
    return rotation_trig(math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                         math.cos(psi), math.sin(psi))


@jitable
def rotation_trig(cphi, sphi, cth, sth, cpsi, spsi):
    """:func:`rotation` from the cosines and sines of the angles."""
    return (cth * cpsi, sphi * sth * cpsi - cphi * spsi, cphi * sth * cpsi + sphi * spsi,
            cth * spsi, sphi * sth * spsi + cphi * cpsi, cphi * sth * spsi - sphi * cpsi,
            -sth, sphi * cth, cphi * cth)


@jitable
def body_rates(phi, theta, dphi, dtheta, dpsi):
    """Body rates (p, q, r) from ZYX Euler-angle rates, the inverse of (3.22):
    omega = W (phi', theta', psi'), W = [[1, 0, -s_theta], [0, c_phi,
    s_phi c_theta], [0, -s_phi, c_phi c_theta]]."""
    return body_rates_trig(math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                           dphi, dtheta, dpsi)


@jitable
def body_rates_trig(cphi, sphi, cth, sth, dphi, dtheta, dpsi):
    """:func:`body_rates` from the cosines and sines of the angles."""
    return (dphi - sth * dpsi,
            cphi * dtheta + sphi * cth * dpsi,
            -sphi * dtheta + cphi * cth * dpsi)


@jitable
def euler_rates(phi, theta, p, q, r):
    """Euler-angle rates from body rates, (3.22)."""
    return euler_rates_trig(math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                            p, q, r)


@jitable
def euler_rates_trig(cphi, sphi, cth, sth, p, q, r):
    """:func:`euler_rates` from the cosines and sines of the angles."""
    tth = sth / cth
    return (p + sphi * tth * q + cphi * tth * r,
            cphi * q - sphi * r,
            (sphi * q + cphi * r) / cth)


@jitable_inline
def newton_euler_rhs(x, cphi, sphi, cth, sth, cpsi, spsi, U1, U2, U3, U4, Om, P,
                     d_phi, d_theta, d_psi, d_z, ground, out):
    """Newton-Euler model (3.8)-(3.23) into ``out[0:12]``.

    Body-frame translation (3.8, 3.17) with the propeller force (3.12), weight
    (3.13) and landing gear (3.14); rotation (3.9, 3.18) with the torques of
    (3.32) and the rotor gyroscopic term (Im q Omega, -Im p Omega, 0), the
    signs of (3.26)-(3.27); navigation equations (3.19)-(3.23).
    """
    m, g = P[A_M], P[A_G]
    Ixx, Iyy, Izz, Im = P[A_IXX], P[A_IYY], P[A_IZZ], P[A_IM]
    u, v, w = x[NE_U], x[NE_V], x[NE_W]
    p, q, r = x[NE_P], x[NE_Q], x[NE_R]
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rotation_trig(cphi, sphi, cth, sth, cpsi, spsi)
    vx = r11 * u + r12 * v + r13 * w
    vy = r21 * u + r22 * v + r23 * w
    vz = r31 * u + r32 * v + r33 * w
    out[NE_X], out[NE_Y], out[NE_Z] = vx, vy, vz
    # world-frame specific forces other than thrust: gravity, ground, d_z
    fx, fy, fz = ground_force(ground, x[NE_Z], vx, vy, vz, P[A_GK], P[A_GC])
    ax, ay, az = fx / m, fy / m, fz / m - g + d_z
    # R^T a_world + thrust/m - omega x v_b
    out[NE_U] = r * v - q * w + r11 * ax + r21 * ay + r31 * az
    out[NE_V] = p * w - r * u + r12 * ax + r22 * ay + r32 * az
    out[NE_W] = q * u - p * v + r13 * ax + r23 * ay + r33 * az + U1 / m
    dphi, dth, dpsi = euler_rates_trig(cphi, sphi, cth, sth, p, q, r)
    out[NE_PHI], out[NE_THETA], out[NE_PSI] = dphi, dth, dpsi
    out[NE_P] = ((Iyy - Izz) * q * r + Im * q * Om + U2) / Ixx + d_phi
    out[NE_Q] = ((Izz - Ixx) * p * r - Im * p * Om + U3) / Iyy + d_theta
    out[NE_R] = ((Ixx - Iyy) * p * q + U4) / Izz + d_psi


@jitable_inline
def plant_rhs(model, x, cphi, sphi, cth, sth, cpsi, spsi, U1, U2, U3, U4, Om, P,
              d_phi, d_theta, d_psi, d_z, ground, out):
    """The model's derivative; cphi ... spsi: the cosines and sines of x's
    Euler angles (the caller has them: see the kernel's RK4)."""
    if model == MODEL_REDUCED:
        reduced_rhs(x, cphi, sphi, cth, sth, cpsi, spsi, U1, U2, U3, U4, Om, P,
                    d_phi, d_theta, d_psi, d_z, ground, out)
    else:
        newton_euler_rhs(x, cphi, sphi, cth, sth, cpsi, spsi, U1, U2, U3, U4, Om, P,
                         d_phi, d_theta, d_psi, d_z, ground, out)


@jitable
def observe_into(model, x, obs):
    """The controller's view of a state, in the thesis order (3.34)."""
    if model == MODEL_REDUCED:
        for i in range(12):
            obs[i] = x[i]
        return
    phi, theta, psi = x[NE_PHI], x[NE_THETA], x[NE_PSI]
    cphi, sphi, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rotation_trig(
        cphi, sphi, cth, sth, math.cos(psi), math.sin(psi))
    u, v, w = x[NE_U], x[NE_V], x[NE_W]
    dphi, dth, dpsi = euler_rates_trig(cphi, sphi, cth, sth, x[NE_P], x[NE_Q], x[NE_R])
    obs[PHI], obs[DPHI] = phi, dphi
    obs[THETA], obs[DTHETA] = theta, dth
    obs[PSI], obs[DPSI] = psi, dpsi
    obs[Z], obs[DZ] = x[NE_Z], r31 * u + r32 * v + r33 * w
    obs[X], obs[DX] = x[NE_X], r11 * u + r12 * v + r13 * w
    obs[Y], obs[DY] = x[NE_Y], r21 * u + r22 * v + r23 * w


# --- public pure-function API -------------------------------------------------

def _dynamics(model: int, t, x, u, p: Airframe, dist, ground, wind=None):
    x = np.asarray(x, dtype=np.float64)
    out = np.zeros(NX)
    w = x[W1:W1 + 4]
    P = p.to_array()
    om = residual_speed(float(w[0]), float(w[1]), float(w[2]), float(w[3]), P)
    d = (0.0, 0.0, 0.0, 0.0) if dist is None else tuple(map(float, dist))
    i, j, k = angle_slots(model)
    trig = (math.cos(x[i]), math.sin(x[i]), math.cos(x[j]), math.sin(x[j]),
            math.cos(x[k]), math.sin(x[k]))
    plant_rhs(model, x, *trig, *map(float, u), om, P, *d, bool(ground), out)
    from .aero import add_drag, has_drag
    if has_drag(p):
        wx, wy, wz = (0.0, 0.0, 0.0) if wind is None else tuple(map(float, wind))
        add_drag(model, x, *trig, P, wx, wy, wz, out)
    return out


def reduced_dynamics(t, x, u, p: Airframe, dist=None, ground=False, wind=None) -> np.ndarray:
    """dx/dt of the reduced model (3.26-3.31) for U = ``u`` = [U1..U4].

    The rotor gyroscopic term uses Omega from the rotor slots of ``x``; the
    rotor slots' own derivatives are zero here (the actuator owns them).
    With drag coefficients in ``p``, the drag (model.aero) of the velocity
    relative to the air moving at ``wind`` (world frame) [m/s], default still
    air, is added (the reaction torque needs the motor rates: kernel only)."""
    return _dynamics(MODEL_CODES["reduced"], t, x, u, p, dist, ground, wind)


def newton_euler_dynamics(t, x, u, p: Airframe, dist=None, ground=True,
                          wind=None) -> np.ndarray:
    """dx/dt of the Newton-Euler model (3.8-3.23) for U = ``u`` = [U1..U4],
    with drag in ``wind`` as in :func:`reduced_dynamics`."""
    return _dynamics(MODEL_CODES["newton-euler"], t, x, u, p, dist, ground, wind)


def observe(model: str, x) -> np.ndarray:
    """The thesis-order observation (3.34) of a state of ``model``."""
    obs = np.zeros(12)
    observe_into(MODEL_CODES[model], np.asarray(x, dtype=np.float64), obs)
    return obs


def rotation_matrix(phi, theta, psi) -> np.ndarray:
    """R_WB = Rz(psi) Ry(theta) Rx(phi) (3.23)."""
    return np.array(rotation(phi, theta, psi)).reshape(3, 3)
