"""Geometric tracking controller on SE(3) ("se3").

T. Lee, M. Leok and N. H. McClamroch (2010), "Geometric tracking control of a
quadrotor UAV on SE(3)", 49th IEEE Conference on Decision and Control,
pp. 5420-5425.  Written here in quadsmc's z-up convention (the paper's e3
points down; here gravity is -g e3 and the thrust acts along +R e3).

Position errors and the desired force (world frame)::

    e_x = x - x_d,   e_v = v - v_d
    F   = m (-k_x o e_x - k_v o e_v + g e3 + xdd_d)
    f   = F . R e3                                       collective thrust U1 [N]

Desired attitude: b3_d = F / |F|; b1_d from the reference yaw through
b1_c = (cos psi_d, sin psi_d, 0): b2_d = b3_d x b1_c / |b3_d x b1_c|,
b1_d = b2_d x b3_d, R_d = [b1_d b2_d b3_d].  Attitude errors::

    e_R = 1/2 vee(R_d^T R - R^T R_d),   e_Omega = Omega - R^T R_d Omega_d
    Psi = 1/2 tr(I - R_d^T R)                            attitude error function

Moment (body frame), J = diag(Ixx, Iyy, Izz)::

    M = -J (k_R o e_R + k_Omega o e_Omega) + Omega x J Omega
        - J (Omega^ R^T R_d Omega_d - R^T R_d dOmega_d/dt)

Gains are per axis and per unit mass or inertia (``o``: element-wise): the
paper's k_x [N/m] is m k_x here, its k_R [N m] is J k_R (diagonal gain
matrices; with J-scaled gains the attitude error obeys
de_Omega/dt = -k_R e_R - k_Omega e_Omega about a constant R_d, the paper's
dynamics with J = I, so its Lyapunov argument and exponential bound carry
over unchanged; tests/test_se3.py checks that bound).  RotorPy's
``SE3Control`` uses the same normalisation (its kp_pos, kd_pos, kp_att, kd_att).

Feed-forward of the desired angular velocity (``rate_ff``):

* ``flat`` (default): Omega_d is the rate of the reference's own attitude,
  the frame whose b3 is along xdd_d + g e3 (no feedback) and whose b1 follows
  the reference yaw; it is exact from the reference's acceleration, jerk, yaw
  and yaw rate (differential flatness, as in Mellinger and Kumar, 2011) and is
  applied as the paper's Omega_d in R_d's frame; dOmega_d/dt is the central
  difference of that exact Omega_d over +-1 ms of the reference (a known
  function of time, so no measurement noise enters it).  Both feed-forward
  terms of the paper's moment are used:
  M = ... - J (Omega^ R^T R_d Omega_d - R^T R_d dOmega_d/dt).
* ``yaw``: e_Omega = Omega - (0, 0, dpsi_d) in body axes, and no further term
  (RotorPy's SE3Control, "oversimplified" in its own words).
* ``none``: Omega_d = 0, e_Omega = Omega.

Body rates Omega from the measured ZYX Euler angles and rates (the inverse of
(3.22)): p = dphi - sin(theta) dpsi, q = cos(phi) dtheta + sin(phi) cos(theta)
dpsi, r = -sin(phi) dtheta + cos(phi) cos(theta) dpsi.  The rotor gyroscopic
torque (Im Omega_r terms of the plant) is not compensated (a disturbance to
the loop); no integral action; the estimator's ``dhat`` is not used.

``thrust_tilt`` (on by default in physical mode: rotors cannot pull down) is
not part of the paper: the vertical component of F is bounded below by
0.1 m g and the tilt of b3_d capped at ``tilt_max``, so that a large
downward or sideways demand never asks the vehicle to turn over.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ..jit import Layout, jitable
from ..model.dynamics import body_rates_trig
from ..params import A_G, A_IXX, A_IYY, A_IZZ, A_M, N_AIRFRAME, Airframe
from ..reference import REF_PSI, REF_X, REF_Y, REF_Z, ref_eval, ref_jerk
from ..state import (CH_PHI, CH_PSI, CH_THETA, CH_X, CH_Y, CH_Z, CHANNELS, DPHI, DPSI,
                     DTHETA, DX, DY, DZ, PHI, PSI, THETA, X, Y, Z)
from .base import (N_OUT, OUT_PHI_REF, OUT_THETA_REF, ChannelGains, ControllerSpec,
                   PresetGainsParams)

# --- layouts ------------------------------------------------------------------------

PARAMS = Layout(
    ("airframe", N_AIRFRAME),      # what the controller believes (params.Airframe order)
    ("kp", CHANNELS),              # k_R (phi, theta, psi: body x, y, z) and k_x (z, x, y) [1/s^2]
    ("kd", CHANNELS),              # k_Omega and k_v [1/s]
    ("rate_ff", 1),                # RATE_FF_* code
    ("thrust_tilt", 1),            # 1: bound the vertical force below, cap the tilt
    ("tilt_max", 1),               # tilt cap of b3_d with thrust_tilt [rad]
)
C_KP, C_KD, C_RATE_FF, C_THRUST_TILT, C_TILT_MAX = PARAMS.starts(
    "kp", "kd", "rate_ff", "thrust_tilt", "tilt_max")

STATE = Layout()                   # the law is static: no controller state

INFO = Layout(
    ("att_err", 1),                # |e_R| [-]
    ("att_psi", 1),                # Psi = 1/2 tr(I - R_d^T R) [-]
    ("rate_err", 1),               # |e_Omega| [rad/s]
    ("force_des", 1),              # |F|, the desired force's magnitude [N]
)
I_ER, I_PSI, I_EW, I_F = INFO.starts("att_err", "att_psi", "rate_err", "force_des")

RATE_FF_NONE, RATE_FF_YAW, RATE_FF_FLAT = 0, 1, 2
RATE_FF_CODES = {"none": RATE_FF_NONE, "yaw": RATE_FF_YAW, "flat": RATE_FF_FLAT}

# --- parameters ---------------------------------------------------------------------

#: gain presets, per channel (order of state.CHANNELS); kp = wn^2, kd = 2 wn
PRESETS: dict[str, dict[str, dict[str, float]]] = {
    # Critically damped about hover, the bandwidths of pd's "pd-critical" (the
    # linearisation of the attitude law with J-scaled gains is the same double
    # integrator loop): attitude wn = 16 rad/s (crossover near 33 rad/s, where
    # the 20 ms motors and the 500 Hz hold leave ~35 deg of phase margin), yaw
    # 8 rad/s, position 3 rad/s in z and 2 rad/s horizontally (well below the
    # attitude loop, which here follows R_d without a command filter).
    "se3-critical": {
        "kp": {"phi": 256.0, "theta": 256.0, "psi": 64.0, "z": 9.0, "x": 4.0, "y": 4.0},
        "kd": {"phi": 32.0, "theta": 32.0, "psi": 16.0, "z": 6.0, "x": 4.0, "y": 4.0},
    },
}


class SE3Params(PresetGainsParams):
    """Geometric SE(3) tracking: a gain preset plus per-channel overrides, the
    airframe the controller believes, the rate feed-forward and the thrust/tilt
    bound."""

    PRESETS: ClassVar[dict[str, dict[str, dict[str, float]]]] = PRESETS
    name: Literal["se3"] = "se3"
    gains: Literal["se3-critical"] = Field("se3-critical", description="gain preset")
    kp: ChannelGains = Field({}, description="over the preset, per channel: k_R about body "
                                             "x, y, z (phi, theta, psi) and k_x (z, x, y) "
                                             "per unit inertia / mass [1/s^2]")
    kd: ChannelGains = Field({}, description="over the preset, per channel: k_Omega (phi, "
                                             "theta, psi) and k_v (z, x, y) [1/s]")
    rate_ff: Literal["flat", "yaw", "none"] = Field(
        "flat", description="desired angular velocity: flat (from the reference's "
                            "acceleration, jerk and yaw rate) | yaw ((0, 0, dpsi_d), "
                            "RotorPy's) | none [-]")
    thrust_tilt: bool = Field(False, description="bound the vertical desired force below "
                                                 "by 0.1 m g and the tilt of b3_d by "
                                                 "tilt_max (rotors cannot pull down)")
    tilt_max: float = Field(0.6, gt=0, lt=math.pi / 2,
                            description="tilt cap of b3_d with thrust_tilt [rad]")


def pack(p: SE3Params, model: Airframe) -> np.ndarray:
    """The parameter vector (``PARAMS``) of an SE(3) controller.

    Parameters
    ----------
    p : SE3Params
        The validated parameters.
    model : quadsmc.params.Airframe
        The airframe the controller believes (mass and inertia scale the gains).

    Returns
    -------
    ndarray (PARAMS.size,)
    """
    C = np.zeros(PARAMS.size)
    C[PARAMS.slice("airframe")] = model.to_array()
    C[PARAMS.slice("kp")] = p.gain_vector("kp")
    C[PARAMS.slice("kd")] = p.gain_vector("kd")
    C[C_RATE_FF] = RATE_FF_CODES[p.rate_ff]
    C[C_THRUST_TILT] = float(p.thrust_tilt)
    C[C_TILT_MAX] = p.tilt_max
    return C


# --- the step -----------------------------------------------------------------------

@jitable
def desired_frame(F1, F2, F3, psi):
    """R_d = [b1_d b2_d b3_d] (row major) from a force direction and a yaw: b3_d
    along F, b2_d = b3_d x b1_c / |.|, b1_d = b2_d x b3_d, b1_c = (cos psi, sin psi, 0).
    Also returns |F| and |b3_d x b1_c|."""
    nF = math.sqrt(F1 * F1 + F2 * F2 + F3 * F3)
    if nF > 1e-12:
        z1, z2, z3 = F1 / nF, F2 / nF, F3 / nF
    else:
        z1, z2, z3 = 0.0, 0.0, 1.0
    c, s = math.cos(psi), math.sin(psi)
    # b3_d x b1_c
    n1, n2, n3 = -z3 * s, z3 * c, z1 * s - z2 * c
    nn = math.sqrt(n1 * n1 + n2 * n2 + n3 * n3)
    if nn < 1e-12:                 # b3_d along b1_c: any b2_d normal to b3_d
        n1, n2, n3, nn = -z2, z1, 0.0, math.sqrt(z1 * z1 + z2 * z2)
        if nn < 1e-12:
            n1, n2, n3, nn = 0.0, 1.0, 0.0, 1.0
    y1, y2, y3 = n1 / nn, n2 / nn, n3 / nn
    # b1_d = b2_d x b3_d
    x1, x2, x3 = y2 * z3 - y3 * z2, y3 * z1 - y1 * z3, y1 * z2 - y2 * z1
    return x1, y1, z1, x2, y2, z2, x3, y3, z3, nF, nn


@jitable
def flat_rate(a1, a2, a3, j1, j2, j3, psi, dpsi, g):
    """Angular velocity (p, q, r), in its own axes, of the reference's attitude:
    b3 along the reference acceleration plus g e3, b1 from the reference yaw
    (:func:`desired_frame`); exact from the acceleration ``a``, the jerk ``j``,
    the yaw and the yaw rate."""
    t1, t2, t3 = a1, a2, a3 + g
    r11, r12, z1, r21, r22, z2, r31, r32, z3, nt, nn = desired_frame(t1, t2, t3, psi)
    if nt < 1e-3 * g:
        return 0.0, 0.0, dpsi
    # db3/dt = (j - (b3 . j) b3) / |t|
    zj = z1 * j1 + z2 * j2 + z3 * j3
    h1, h2, h3 = (j1 - zj * z1) / nt, (j2 - zj * z2) / nt, (j3 - zj * z3) / nt
    p = -(r12 * h1 + r22 * h2 + r32 * h3)
    q = r11 * h1 + r21 * h2 + r31 * h3
    # r = db1/dt . b2 = -(dn/dt . b1) / |n|, n = b3 x b1_c
    c, s = math.cos(psi), math.sin(psi)
    dc1, dc2 = -s * dpsi, c * dpsi
    # dn/dt = db3/dt x b1_c + b3 x db1_c/dt, b1_c = (c, s, 0), db1_c/dt = (dc1, dc2, 0)
    dn1 = -h3 * s - z3 * dc2
    dn2 = h3 * c + z3 * dc1
    dn3 = h1 * s - h2 * c + z1 * dc2 - z2 * dc1
    r = -(dn1 * r11 + dn2 * r21 + dn3 * r31) / nn
    return p, q, r


#: half-width of the central difference that gives dOmega_d/dt [s]
FF_DT = 1e-3


@jitable
def reference_rate(R, t, g):
    """:func:`flat_rate` of the reference ``R`` at time ``t``."""
    return flat_rate(ref_eval(R, REF_X, t)[2], ref_eval(R, REF_Y, t)[2],
                     ref_eval(R, REF_Z, t)[2], ref_jerk(R, REF_X, t), ref_jerk(R, REF_Y, t),
                     ref_jerk(R, REF_Z, t), ref_eval(R, REF_PSI, t)[0],
                     ref_eval(R, REF_PSI, t)[1], g)


@jitable
def step(t, dtc, meas, Om, dhat, sat, R, C, cs, out):
    """One SE(3) update (the contract of :func:`quadsmc.control.base.step_signature`).

    Writes U1 = f, U2..U4 = M, the desired roll/pitch of R_d and the info slots
    (|e_R|, Psi, |e_Omega|, |F|) into ``out``; the law has no state."""
    info = out[N_OUT:]
    m, g = C[A_M], C[A_G]
    Ixx, Iyy, Izz = C[A_IXX], C[A_IYY], C[A_IZZ]
    xr, dxr, ddxr = ref_eval(R, REF_X, t)
    yr, dyr, ddyr = ref_eval(R, REF_Y, t)
    zr, dzr, ddzr = ref_eval(R, REF_Z, t)
    psr, dpsr, _ = ref_eval(R, REF_PSI, t)
    # desired force F = m (-k_x e_x - k_v e_v + g e3 + xdd_d)
    F1 = m * (-C[C_KP + CH_X] * (meas[X] - xr) - C[C_KD + CH_X] * (meas[DX] - dxr) + ddxr)
    F2 = m * (-C[C_KP + CH_Y] * (meas[Y] - yr) - C[C_KD + CH_Y] * (meas[DY] - dyr) + ddyr)
    F3 = m * (-C[C_KP + CH_Z] * (meas[Z] - zr) - C[C_KD + CH_Z] * (meas[DZ] - dzr) + g + ddzr)
    if C[C_THRUST_TILT] > 0.0:
        F3 = max(F3, 0.1 * m * g)
        h = math.sqrt(F1 * F1 + F2 * F2)
        cap = F3 * math.tan(C[C_TILT_MAX])
        if h > cap:
            F1, F2 = F1 * cap / h, F2 * cap / h
    # attitude R (ZYX, 3.23) and body rates (inverse of 3.22)
    phi, theta, psi = meas[PHI], meas[THETA], meas[PSI]
    cph, sph, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cps, sps = math.cos(psi), math.sin(psi)
    R11, R12, R13 = cth * cps, sph * sth * cps - cph * sps, cph * sth * cps + sph * sps
    R21, R22, R23 = cth * sps, sph * sth * sps + cph * cps, cph * sth * sps - sph * cps
    R31, R32, R33 = -sth, sph * cth, cph * cth
    dph, dth, dps = meas[DPHI], meas[DTHETA], meas[DPSI]
    wp, wq, wr = body_rates_trig(cph, sph, cth, sth, dph, dth, dps)
    # thrust along the current body z axis
    f = F1 * R13 + F2 * R23 + F3 * R33
    D11, D12, D13, D21, D22, D23, D31, D32, D33, nF, _ = desired_frame(F1, F2, F3, psr)
    # E = R_d^T R
    E11 = D11 * R11 + D21 * R21 + D31 * R31
    E12 = D11 * R12 + D21 * R22 + D31 * R32
    E13 = D11 * R13 + D21 * R23 + D31 * R33
    E21 = D12 * R11 + D22 * R21 + D32 * R31
    E22 = D12 * R12 + D22 * R22 + D32 * R32
    E23 = D12 * R13 + D22 * R23 + D32 * R33
    E31 = D13 * R11 + D23 * R21 + D33 * R31
    E32 = D13 * R12 + D23 * R22 + D33 * R32
    E33 = D13 * R13 + D23 * R23 + D33 * R33
    # e_R = 1/2 vee(E - E^T), Psi = 1/2 tr(I - E)
    eR1, eR2, eR3 = 0.5 * (E32 - E23), 0.5 * (E13 - E31), 0.5 * (E21 - E12)
    psi_err = 0.5 * (3.0 - E11 - E22 - E33)
    # desired rate, in body axes (R^T R_d Omega_d = E^T Omega_d)
    ff = C[C_RATE_FF]
    od1, od2, od3 = 0.0, 0.0, 0.0
    dd1, dd2, dd3 = 0.0, 0.0, 0.0
    if ff == RATE_FF_YAW:
        od3 = dpsr
    elif ff == RATE_FF_FLAT:
        wd1, wd2, wd3 = reference_rate(R, t, g)
        # dOmega_d/dt: central difference of the exact Omega_d of the reference
        # (a known function of time: no measurement, no noise in it)
        wa1, wa2, wa3 = reference_rate(R, t + FF_DT, g)
        wb1, wb2, wb3 = reference_rate(R, t - FF_DT, g)
        ad1, ad2, ad3 = ((wa1 - wb1) / (2.0 * FF_DT), (wa2 - wb2) / (2.0 * FF_DT),
                         (wa3 - wb3) / (2.0 * FF_DT))
        od1 = E11 * wd1 + E21 * wd2 + E31 * wd3
        od2 = E12 * wd1 + E22 * wd2 + E32 * wd3
        od3 = E13 * wd1 + E23 * wd2 + E33 * wd3
        dd1 = E11 * ad1 + E21 * ad2 + E31 * ad3
        dd2 = E12 * ad1 + E22 * ad2 + E32 * ad3
        dd3 = E13 * ad1 + E23 * ad2 + E33 * ad3
    ew1, ew2, ew3 = wp - od1, wq - od2, wr - od3
    # M = -J (k_R e_R + k_Omega e_Omega) + Omega x J Omega
    #     - J (Omega x R^T R_d Omega_d - R^T R_d dOmega_d/dt)
    M1 = -Ixx * (C[C_KP + CH_PHI] * eR1 + C[C_KD + CH_PHI] * ew1) + (Izz - Iyy) * wq * wr
    M2 = -Iyy * (C[C_KP + CH_THETA] * eR2 + C[C_KD + CH_THETA] * ew2) + (Ixx - Izz) * wr * wp
    M3 = -Izz * (C[C_KP + CH_PSI] * eR3 + C[C_KD + CH_PSI] * ew3) + (Iyy - Ixx) * wp * wq
    if ff == RATE_FF_FLAT:
        M1 += Ixx * (dd1 - (wq * od3 - wr * od2))
        M2 += Iyy * (dd2 - (wr * od1 - wp * od3))
        M3 += Izz * (dd3 - (wp * od2 - wq * od1))
    out[0], out[1], out[2], out[3] = f, M1, M2, M3
    # the roll and pitch of R_d (ZYX)
    out[OUT_PHI_REF] = math.atan2(D32, D33)
    out[OUT_THETA_REF] = -math.asin(min(1.0, max(-1.0, D31)))
    info[I_ER] = math.sqrt(eR1 * eR1 + eR2 * eR2 + eR3 * eR3)
    info[I_PSI] = psi_err
    info[I_EW] = math.sqrt(ew1 * ew1 + ew2 * ew2 + ew3 * ew3)
    info[I_F] = nF


SPEC = ControllerSpec(
    name="se3", description="geometric tracking on SE(3) (Lee, Leok & McClamroch 2010): "
                            "force from position PD, attitude error on SO(3)",
    params_model=SE3Params, params=PARAMS, state=STATE, info=INFO, pack=pack, step=step,
    tunable=("kp.att", "kd.att", "kp.psi", "kd.psi", "kp.z", "kd.z", "kp.xy", "kd.xy"),
    presets={"gains": "se3-critical (critically damped about hover, pd's bandwidths)"},
    # rotors cannot pull down: bound the vertical force, cap the tilt
    mode_defaults={"physical": {"thrust_tilt": True}})
