"""The thesis's adaptive sliding mode controller, classical SMC, and the
physical-flight ASMC: one sliding-mode law with options.

Six channels share one law (the channel order of ``state.CHANNELS``).  For a
channel with error e = r - y (r the reference) and model y'' = f + b U + delta:

    s     = lam e + de + ki I,  I = int e dt           PD sliding surface (4.3),
                                                      plus an optional integral
    U     = (r'' - f + lam de + ki e + kp s + Gamma sw(s/eps)) / b

(equivalent control 4.7, 4.14, 4.17, 4.21 plus switching 4.12, 4.15, 4.18,
4.22), which gives ds/dt = -kp s - Gamma sw(s/eps) - delta, so V = s^2/2
decreases while Gamma > |delta| and |s| is outside the boundary layer
(4.28-4.47).  The switching sign is the one that makes that argument hold:
the thesis's roll law (4.12) has a minus, pitch and yaw a plus (erratum 4).
The thesis's controller is kp = ki = 0.

Gamma per law: ``integral`` dGamma/dt = (|s| - sigma Gamma)/beta (4.13 with
sigma = 0; with the dead zone, |s| below ``dead`` counts as 0), integrated at
the control rate; ``proportional`` Gamma = |s|/beta (Appendix B's code);
``fixed`` Gamma = K, classical SMC (4.8).  ``sw`` is tanh (section 4.2) or
sign (4.9).  Gamma is bounded by ``gamma_max``.

Outer loop: x and y get the same law for a desired acceleration (a_x, a_y)
(Appendix B's s5, s6).  Altitude (4.21, with z''_d added, erratum 5) gives a_z
and U1 = m_hat (g + a_z) / (cos phi cos theta).  The desired roll and pitch
turn the thrust vector towards (a_x, a_y, g + a_z) at the measured yaw
(erratum 10).  Desired attitude rates and accelerations come from a
second-order command filter whose states are controller state.

Physical-flight options (all off in the thesis's controller), see
docs/physical-asmc.md: mass (thrust-gain) adaptation m_hat' = gamma_m s_z
(g + a_z) with projection, which makes V = s_z^2/2 + (m_hat - m)^2/(2 gamma_m m)
non-increasing (or its rate proportional to m_hat, log m_hat adapting); the
mass identified at lift-off from the climb's momentum; attitude and x/y loops
slowed with that mass, whose hover thrust sets the torque authority; a
thrust-limited tilt; freezing of Gamma, the integrals and m_hat while the
actuators saturate (anti-windup).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..jit import jitable, jitable_inline
from ..model.rotors import mix
from ..params import (A_B, A_G, A_IM, A_IXX, A_IYY, A_IZZ, A_L, A_D, A_M, A_TAU, A_WMAX,
                      Airframe, Gains, N_AIRFRAME)
from ..reference import REF_PSI, REF_X, REF_Y, REF_Z, ref_eval
from ..state import (CH_PHI, CH_PSI, CH_THETA, CH_X, CH_Y, CH_Z, DPHI, DPSI,
                     DTHETA, DX, DY, DZ, PHI, PSI, THETA, X, Y, Z)
from .layout import (ALLOC_CODES, C_BETA, C_DEAD, C_DELAY, C_EPS, C_FILT_WN, C_FILT_ZETA,
                     C_FREEZE, C_GAMMA0, C_GAMMA_M, C_GMAX, C_K, C_KI, C_KP, C_LAM, C_LIFT,
                     C_LIFT_MASS, C_M_HI, C_M_LO, C_MKNEE, C_MREL, C_MSCALE, C_MSCALE_XY,
                     C_NOISE, C_PREFILTER, C_SEED, C_SIGMA, C_TCAP, C_THRUST_TILT,
                     C_TILT_MAX, C_W_OPEN, CTRL_CODES, CTRL_OPENLOOP, FREEZE_ALL,
                     FREEZE_CHANNEL, I_AX, I_AY, I_GAMMA, I_MHAT, I_PHI_REF, I_S, LAW_CODES,
                     LAW_FIXED, LAW_INTEGRAL, LAW_PROPORTIONAL, MAX_DELAY, N_C, N_INFO, N_S,
                     S_AIR, S_DDE0, S_DE0, S_E0, S_FILT, S_FLAG, S_GAMMA, S_ID_F, S_ID_M,
                     S_ID_T, S_ID_V, S_INT, S_MHAT, S_SAT, S_STARTED, S_T0, S_T0XY, S_Z0,
                     SW_CODES, SW_TANH)


@jitable
def gain_in_force(law, s, K, beta, gamma_state, gmax):
    """Gamma of one channel: fixed K, |s|/beta, or the integrated state."""
    if law == LAW_FIXED:
        gam = K
    elif law == LAW_PROPORTIONAL:
        gam = abs(s) / beta
    else:
        gam = gamma_state
    return gam if gam < gmax else gmax


@jitable
def switch(z, switching):
    if switching == SW_TANH:
        return math.tanh(z)
    if z > 0.0:
        return 1.0
    if z < 0.0:
        return -1.0
    return 0.0


@jitable
def prefilter_offset(e0, de0, dde0, w, tau):
    """Offset o(tau) = (A + B tau + Cq tau^2) exp(-w tau) and its two
    derivatives: a third-order (triple-pole) decay of the initial error with
    o(0) = e0, o'(0) = de0 and o''(0) = dde0, the reference's acceleration at
    the start (the vehicle starts at rest).  The controller tracks r - o,
    whose error starts at zero with zero rate and whose acceleration starts at
    zero: no step in the demanded acceleration when the loop starts."""
    if w <= 0.0:
        return 0.0, 0.0, 0.0
    A = e0
    B = de0 + w * e0
    Cq = 0.5 * dde0 + w * B - 0.5 * w * w * A
    ex = math.exp(-w * tau)
    P = A + (B + Cq * tau) * tau
    dP = B + 2.0 * Cq * tau
    return P * ex, (dP - w * P) * ex, (2.0 * Cq - 2.0 * w * dP + w * w * P) * ex


@jitable_inline
def channel(k, e, de, C, cs, law, switching, info, sc):
    """lam de + ki e + kp s + Gamma sw(s/eps) of channel ``k``, with lam and kp
    scaled by ``sc`` and ki by sc^2; stores s and Gamma in ``info``."""
    lam, ki = sc * C[C_LAM + k], sc * sc * C[C_KI + k]
    s = lam * e + de + ki * cs[S_INT + k]
    gam = gain_in_force(law, s, C[C_K + k], C[C_BETA + k], cs[S_GAMMA + k], C[C_GMAX + k])
    info[I_S + k] = s
    info[I_GAMMA + k] = gam
    return lam * de + ki * e + sc * C[C_KP + k] * s + gam * switch(s / C[C_EPS + k], switching)


@jitable
def hold_initial_error(cs, k, r, dr, ddr, y, dy):
    """Store prefilter channel k's initial error, its rate and the
    reference's acceleration (channels x, y, z, psi)."""
    cs[S_E0 + k], cs[S_DE0 + k], cs[S_DDE0 + k] = r - y, dr - dy, ddr


@jitable
def smc_update(t, dtc, obs, Om, R, C, law, switching, cs, u):
    """One control update of the sliding-mode family: U1..U4 into u[0:4], the
    info vector into u[4:]; advances the controller state ``cs``."""
    info = u[4:]
    xr, dxr, ddxr = ref_eval(R, REF_X, t)
    yr, dyr, ddyr = ref_eval(R, REF_Y, t)
    zr, dzr, ddzr = ref_eval(R, REF_Z, t)
    psr, dpsr, ddpsr = ref_eval(R, REF_PSI, t)
    if cs[S_STARTED] == 0.0:
        for k in range(6):
            cs[S_GAMMA + k] = C[C_GAMMA0 + k]
            cs[S_INT + k] = 0.0
        cs[S_MHAT] = C[A_M]
        cs[S_T0] = t
        hold_initial_error(cs, 0, xr, dxr, ddxr, obs[X], obs[DX])
        hold_initial_error(cs, 1, yr, dyr, ddyr, obs[Y], obs[DY])
        hold_initial_error(cs, 2, zr, dzr, ddzr, obs[Z], obs[DZ])
        hold_initial_error(cs, 3, psr, dpsr, ddpsr, obs[PSI], obs[DPSI])
        cs[S_T0XY] = t
        cs[S_Z0] = obs[Z]
        cs[S_AIR] = 0.0
    # horizontal hold until airborne: on the ground the horizontal loop cannot
    # act (ground friction), so its prefilter restarts from the current errors
    # and its integrals and adaptive gains stay at their initial values
    if C[C_LIFT] > 0.0 and cs[S_AIR] == 0.0:
        if obs[Z] - cs[S_Z0] > C[C_LIFT]:
            cs[S_AIR] = 1.0
            if C[C_LIFT_MASS] > 0.0 and cs[S_ID_T] > 0.0:
                # momentum over the climb from a third of the lift height
                # (clear of the ground) to the lift height: m (dv + g dt) = int F dt
                dv_g = obs[DZ] - cs[S_ID_V] + C[A_G] * (t - cs[S_ID_T])
                if dv_g > 0.0 and cs[S_ID_F] > 0.0:
                    cs[S_MHAT] = min(max(cs[S_ID_F] / dv_g, C[C_M_LO]), C[C_M_HI])
                    cs[S_ID_M] = cs[S_MHAT]
        else:
            if C[C_LIFT_MASS] > 0.0 and obs[Z] - cs[S_Z0] > C[C_LIFT] / 3.0:
                if cs[S_ID_T] == 0.0:
                    cs[S_ID_T], cs[S_ID_V], cs[S_ID_F] = t, obs[DZ], 0.0
                cs[S_ID_F] += dtc * cs[S_FLAG]
            hold_initial_error(cs, 0, xr, dxr, ddxr, obs[X], obs[DX])
            hold_initial_error(cs, 1, yr, dyr, ddyr, obs[Y], obs[DY])
            cs[S_T0XY] = t
            cs[S_INT + CH_X], cs[S_INT + CH_Y] = 0.0, 0.0
            cs[S_GAMMA + CH_X], cs[S_GAMMA + CH_Y] = C[C_GAMMA0 + CH_X], C[C_GAMMA0 + CH_Y]
    wp, tau, tau_xy = C[C_PREFILTER], t - cs[S_T0], t - cs[S_T0XY]
    if wp > 0.0:   # track r - o: the initial errors decay smoothly
        o, do, ddo = prefilter_offset(cs[S_E0], cs[S_DE0], cs[S_DDE0], wp, tau_xy)
        xr, dxr, ddxr = xr - o, dxr - do, ddxr - ddo
        o, do, ddo = prefilter_offset(cs[S_E0 + 1], cs[S_DE0 + 1], cs[S_DDE0 + 1], wp, tau_xy)
        yr, dyr, ddyr = yr - o, dyr - do, ddyr - ddo
        o, do, ddo = prefilter_offset(cs[S_E0 + 2], cs[S_DE0 + 2], cs[S_DDE0 + 2], wp, tau)
        zr, dzr, ddzr = zr - o, dzr - do, ddzr - ddo
        o, do, ddo = prefilter_offset(cs[S_E0 + 3], cs[S_DE0 + 3], cs[S_DDE0 + 3], wp, tau)
        psr, dpsr, ddpsr = psr - o, dpsr - do, ddpsr - ddo
    g = C[A_G]
    m_hat = cs[S_MHAT]
    Ixx, Iyy, Izz, Im = C[A_IXX], C[A_IYY], C[A_IZZ], C[A_IM]
    phi, theta, psi = obs[PHI], obs[THETA], obs[PSI]
    dphi, dtheta, dpsi = obs[DPHI], obs[DTHETA], obs[DPSI]
    # attitude (and x/y) loops scaled with the mass identified at lift-off
    # (m_hat before): the torque authority near hover is proportional to the
    # mass, the inertia is not (sc = 1: off; see docs/physical-asmc.md)
    sc = 1.0
    if C[C_MSCALE] > 0.0:
        m_s = cs[S_ID_M] if cs[S_ID_M] > 0.0 else m_hat
        sc = math.sqrt(min(1.0, max(C[C_MSCALE], m_s / (C[A_M] * C[C_MKNEE]))))
    sxy = sc if C[C_MSCALE_XY] > 0.0 else 1.0
    # outer loop: desired accelerations
    e_x, e_y, e_z = xr - obs[X], yr - obs[Y], zr - obs[Z]
    ax = ddxr + channel(CH_X, e_x, dxr - obs[DX], C, cs, law, switching, info, sxy)
    ay = ddyr + channel(CH_Y, e_y, dyr - obs[DY], C, cs, law, switching, info, sxy)
    az = ddzr + channel(CH_Z, e_z, dzr - obs[DZ], C, cs, law, switching, info, 1.0)
    if C[C_LIFT] > 0.0 and cs[S_AIR] == 0.0:   # on the ground: stay level
        ax, ay = 0.0, 0.0
    # rotors cannot pull down: with thrust_tilt the vertical demand is bounded
    # below by -0.9 g (thrust >= 0.1 m g), and the thrust law, its mass
    # regressor and the tilt all see the bounded demand
    z_floor = C[C_THRUST_TILT] > 0.0 and az < -0.9 * g
    if z_floor:
        az = -0.9 * g
    # U1 (4.21) with b_z = cos(phi) cos(theta) / m
    tilt = math.cos(phi) * math.cos(theta)
    if tilt < 0.05:
        tilt = 0.05
    U1 = m_hat * (g + az) / tilt
    # desired roll and pitch: thrust direction along (ax, ay, g + az) at yaw psi
    # (an ideal actuator may demand U1 < 0: the body z axis then points
    # against (ax, ay, g + az), so the horizontal demand flips sign)
    # (rotors cannot: with thrust_tilt the demand never flips, the vertical
    # demand is bounded below by 0.1 g instead)
    gz = g + az
    sg = 1.0 if (gz >= 0.0 or C[C_THRUST_TILT] > 0.0) else -1.0
    gz = abs(gz) if sg > 0.0 or C[C_THRUST_TILT] <= 0.0 else 0.0
    if gz < 0.1 * g:
        gz = 0.1 * g
    if C[C_THRUST_TILT] > 0.0 and gz < 0.5 * g:
        # a small vertical demand (descending, or a light vehicle whose thrust
        # the controller overestimates) must not turn a small horizontal
        # demand into a large tilt: the direction is taken at g/2
        gz = 0.5 * g
    hx, hy = sg * ax, sg * ay
    tmax = C[C_TILT_MAX]
    capped = False
    if C[C_THRUST_TILT] > 0.0:
        # keep the horizontal demand within what 90 % of full thrust leaves
        t_max = 4.0 * C[A_B] * C[A_WMAX] * C[A_WMAX] / m_hat
        h_avail = math.sqrt(max(0.0, (0.9 * t_max) ** 2 - gz * gz))
        h_cap = min(h_avail, gz * math.tan(tmax))
        h = math.sqrt(hx * hx + hy * hy)
        if h > h_cap:
            hx, hy = hx * h_cap / h, hy * h_cap / h
            capped = True
    norm = math.sqrt(hx * hx + hy * hy + gz * gz)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    sphi_d = min(1.0, max(-1.0, (spsi * hx - cpsi * hy) / norm))
    phi_d = min(tmax, max(-tmax, math.asin(sphi_d)))
    theta_d = min(tmax, max(-tmax, math.atan2(cpsi * hx + spsi * hy, gz)))
    # command filter: phi_f'' = wn^2 (phi_d - phi_f) - 2 zeta wn phi_f'
    if cs[S_STARTED] == 0.0:
        cs[S_FILT], cs[S_FILT + 1] = phi_d, 0.0
        cs[S_FILT + 2], cs[S_FILT + 3] = theta_d, 0.0
        cs[S_STARTED] = 1.0
    wn, zeta = sc * C[C_FILT_WN], C[C_FILT_ZETA]
    phr, dphr = cs[S_FILT], cs[S_FILT + 1]
    thr, dthr = cs[S_FILT + 2], cs[S_FILT + 3]
    ddphr = wn * wn * (phi_d - phr) - 2.0 * zeta * wn * dphr
    ddthr = wn * wn * (theta_d - thr) - 2.0 * zeta * wn * dthr
    # attitude (4.7, 4.14, 4.17): f from (3.26)-(3.28)
    f_phi = (Iyy - Izz) / Ixx * dtheta * dpsi + Im / Ixx * dtheta * Om
    f_theta = (Izz - Ixx) / Iyy * dphi * dpsi - Im / Iyy * dphi * Om
    f_psi = (Ixx - Iyy) / Izz * dphi * dtheta
    e_phi, e_theta, e_psi = phr - phi, thr - theta, psr - psi
    U2 = Ixx * (ddphr - f_phi + channel(CH_PHI, e_phi, dphr - dphi, C, cs, law, switching,
                                        info, sc))
    U3 = Iyy * (ddthr - f_theta + channel(CH_THETA, e_theta, dthr - dtheta, C, cs, law,
                                          switching, info, sc))
    U4 = Izz * (ddpsr - f_psi + channel(CH_PSI, e_psi, dpsr - dpsi, C, cs, law, switching,
                                        info, sc))
    # torque cap: the torques a thrust of U1 leaves room for without the
    # allocation raising the collective (a light vehicle, or a descent, would
    # otherwise be pushed up by its own attitude demands)
    tcap = C[C_TCAP]
    t_clip = False
    y_clip = False
    if tcap > 0.0:
        u1p = max(U1, 0.0)
        lim_rp = tcap * C[A_L] * u1p / 2.0 + 1e-9
        lim_y = tcap * C[A_D] * u1p / (2.0 * C[A_B]) + 1e-9
        t_clip = abs(U2) > lim_rp or abs(U3) > lim_rp
        y_clip = abs(U4) > lim_y
        U2 = min(max(U2, -lim_rp), lim_rp)
        U3 = min(max(U3, -lim_rp), lim_rp)
        U4 = min(max(U4, -lim_y), lim_y)
    u[0], u[1], u[2], u[3] = U1, U2, U3, U4
    if C[C_LIFT_MASS] > 0.0 and cs[S_AIR] == 0.0:
        # for the lift-off identification: the thrust as the motors deliver
        # it (first-order lag, the controller's tau)
        tau_m = C[A_TAU]
        cs[S_FLAG] = U1 if tau_m <= 0.0 else cs[S_FLAG] + dtc * (U1 - cs[S_FLAG]) / max(tau_m, dtc)
    info[I_PHI_REF], info[I_PHI_REF + 1] = phr, dphr
    info[I_PHI_REF + 2], info[I_PHI_REF + 3] = thr, dthr
    info[I_AX], info[I_AY] = ax, ay
    info[I_MHAT] = m_hat
    # advance the command filter with its acceleration held over the control
    # period (as the plant's is)
    cs[S_FILT] = phr + dtc * dphr + 0.5 * dtc * dtc * ddphr
    cs[S_FILT + 1] = dphr + dtc * ddphr
    cs[S_FILT + 2] = thr + dtc * dthr + 0.5 * dtc * dtc * ddthr
    cs[S_FILT + 3] = dthr + dtc * ddthr
    # adaptation and integrals, frozen while the actuators saturate (if asked):
    # FREEZE_ALL on the kernel's saturation flag of the last command; FREEZE_CHANNEL
    # per channel, from the allocation this command needs (controller's model)
    # (the collective one-sided: only updates that would push the thrust demand
    # further past the limit it is at are held: conditional integration)
    fz_rp, fz_psi, coll, fz_xy = False, False, 0.0, False
    if C[C_FREEZE] == FREEZE_ALL and cs[S_SAT] > 0.5:
        return
    if C[C_FREEZE] == FREEZE_CHANNEL:
        fz_rp, fz_psi, coll = allocation_limits(U1, U2, U3, U4, C[A_B], C[A_D], C[A_L],
                                                C[A_WMAX] * C[A_WMAX])
        fz_xy = fz_rp or capped or abs(phi_d) >= tmax or abs(theta_d) >= tmax
    fz_rp = fz_rp or t_clip
    fz_psi = fz_psi or y_clip
    fz_xy = fz_xy or t_clip
    if z_floor and coll == 0.0:
        coll = -1.0
    fz_z = coll * info[I_S + CH_Z] > 0.0
    tmp_e = (e_phi, e_theta, e_psi, e_z, e_x, e_y)
    for k in range(6):
        if channel_frozen(k, fz_rp, fz_psi, fz_z, fz_xy):
            continue
        cs[S_INT + k] += dtc * tmp_e[k]
        if law == LAW_INTEGRAL:   # (4.13), with leakage sigma and dead zone
            drive = max(abs(info[I_S + k]) - C[C_DEAD + k], 0.0)
            gam = cs[S_GAMMA + k] + dtc * (drive - C[C_SIGMA + k] * cs[S_GAMMA + k]) / C[C_BETA + k]
            cs[S_GAMMA + k] = min(max(gam, 0.0), C[C_GMAX + k])
    # the mass estimate is held only against the upper thrust limit: at the
    # lower one (a light vehicle whose torques keep the collective up) its
    # decrease is the needed correction, and the projection bounds it
    if C[C_GAMMA_M] > 0.0 and not (coll > 0.0 and info[I_S + CH_Z] * (g + az) > 0.0):
        rate = C[C_GAMMA_M] * (m_hat / C[A_M] if C[C_MREL] > 0.0 else 1.0)
        m_new = m_hat + dtc * rate * info[I_S + CH_Z] * (g + az)
        cs[S_MHAT] = min(max(m_new, C[C_M_LO]), C[C_M_HI])


@jitable
def channel_frozen(k, fz_rp, fz_psi, fz_z, fz_xy):
    if k == CH_PHI or k == CH_THETA:
        return fz_rp
    if k == CH_PSI:
        return fz_psi
    if k == CH_Z:
        return fz_z
    return fz_xy


@jitable
def allocation_limits(U1, U2, U3, U4, b, d, L, W):
    """Which demands a priority allocation (roll/pitch, then yaw, then
    collective, squared speeds in [0, W]) cannot meet: (roll/pitch, yaw,
    collective: +1 demand above what is left, -1 below, 0 met).  The same
    tests as the kernel's ``allocate_priority``."""
    a1 = U3 / (2.0 * b * L)
    a2 = -U2 / (2.0 * b * L)
    y = U4 / (4.0 * d)
    rp = 2.0 * max(abs(a1), abs(a2)) > W
    qmax = max(a1 - y, a2 + y, -a1 - y, -a2 + y)
    qmin = min(a1 - y, a2 + y, -a1 - y, -a2 + y)
    yaw = rp or (qmax - qmin > W)
    c = U1 / (4.0 * b)
    coll = 1.0 if c > W - qmax else 0.0
    if c < -qmin:
        coll = -1.0
    return rp, yaw, coll


@jitable
def openloop_update(t, C, u):
    """Fixed rotor speeds (section 3.8): U from the mixer (3.32)."""
    U1, U2, U3, U4, _ = mix(C[C_W_OPEN], C[C_W_OPEN + 1], C[C_W_OPEN + 2],
                            C[C_W_OPEN + 3], C[A_B], C[A_D], C[A_L])
    u[0], u[1], u[2], u[3] = U1, U2, U3, U4
    for k in range(4, u.shape[0]):
        u[k] = 0.0


@jitable
def control_update(kind, t, dtc, obs, Om, R, C, law, switching, cs, u):
    if kind == CTRL_OPENLOOP:
        openloop_update(t, C, u)
    else:
        smc_update(t, dtc, obs, Om, R, C, law, switching, cs, u)


# --- configuration and the state-passing Python API --------------------------

class ControllerConfig(BaseModel):
    """Which controller and its options (the gains are a :class:`Gains`)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    name: str = Field("asmc", description="asmc | smc | asmc-physical | openloop")
    adaptive_law: str = Field("integral", description="integral | proportional | fixed")
    switching: str | None = Field(None, description="tanh | sign (default: sign for smc)")
    filter_wn: float = Field(60.0, gt=0, allow_inf_nan=False)
    filter_zeta: float = Field(1.0, gt=0, allow_inf_nan=False)
    tilt_max: float = Field(1.2, gt=0, lt=math.pi / 2)
    rotor_speeds: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    gamma_m: float = Field(0.0, ge=0, allow_inf_nan=False,
                           description="mass adaptation rate [kg s^2/m^2], 0 = off")
    m_bounds: tuple[float, float] = (0.05, 10.0)
    thrust_tilt: bool = Field(False, description="limit the tilt to the thrust available")
    freeze_on_saturation: bool = False
    allocation: str = Field("clamp", description="clamp | priority | airmode (rotor actuator)")
    noise: tuple[float, float, float, float] = Field(
        (0.0, 0.0, 0.0, 0.0), description="sensor noise std: angle [rad], rate [rad/s], "
                                           "position [m], velocity [m/s]")
    delay: int = Field(0, ge=0, le=MAX_DELAY - 1, description="measurement delay [control periods]")
    prefilter: float = Field(0.0, ge=0, allow_inf_nan=False,
                             description="initial-error prefilter rate [rad/s], 0 = off")
    lift_height: float = Field(0.0, ge=0, allow_inf_nan=False,
                               description="hold the horizontal loop until this height "
                                           "above the start [m], 0 = off")
    torque_cap: float = Field(0.0, ge=0, allow_inf_nan=False,
                              description="cap the torques at this multiple of what U1 "
                                          "allows without raising the collective, 0 = off")
    mass_scaled_attitude: float = Field(
        0.0, ge=0, le=1, allow_inf_nan=False,
        description="scale the attitude loop's lam, kp and filter rate by sc, ki by sc^2, "
                    "sc^2 = m_id/(knee m) (m_id: lift-off mass, else m_hat) floored at "
                    "this value and capped at 1; 0 = off")
    liftoff_mass: bool = Field(False, description="with lift_height: set the mass estimate "
                                                  "from the climb to that height")
    relative_mass_rate: bool = Field(False, description="mass adaptation rate proportional "
                                                        "to m_hat (adapts log m_hat)")
    mass_scale_knee: float = Field(1.0, gt=0, le=1, allow_inf_nan=False,
                                   description="m_hat/m below which the mass scaling acts")
    mass_scaled_xy: bool = Field(False, description="scale the x/y loop as the attitude loop")
    antiwindup: str = Field("all", description="all | channel: with freeze_on_saturation, "
                                               "freeze everything on the kernel's flag or "
                                               "only the channels whose demand cannot be met")

    @model_validator(mode="after")
    def _liftoff_needs_a_lift_height(self):
        if self.liftoff_mass and self.lift_height <= 0.0:
            raise ValueError("liftoff_mass needs lift_height > 0 (the climb it measures)")
        return self

    def resolved_switching(self) -> str:
        return self.switching or ("sign" if self.name == "smc" else "tanh")

    def codes(self) -> tuple[int, int, int, int]:
        """(kind, law, switching, allocation) codes."""
        from ..errors import QuadsmcError
        for key, table, val in (("name", CTRL_CODES, self.name),
                                ("adaptive_law", LAW_CODES, self.adaptive_law),
                                ("switching", SW_CODES, self.resolved_switching()),
                                ("allocation", ALLOC_CODES, self.allocation)):
            if val not in table:
                raise QuadsmcError(f"controller.{key} = {val!r}: unknown; allowed: "
                                   f"{', '.join(table)}")
        law = LAW_FIXED if self.name == "smc" else LAW_CODES[self.adaptive_law]
        return (CTRL_CODES[self.name], law, SW_CODES[self.resolved_switching()],
                ALLOC_CODES[self.allocation])

    def to_array(self, model: Airframe, gains: Gains, seed: int = 0) -> np.ndarray:
        C = np.zeros(N_C)
        C[:N_AIRFRAME] = model.to_array()
        for off, name in ((C_LAM, "lam"), (C_BETA, "beta"), (C_K, "K"), (C_EPS, "eps"),
                          (C_GAMMA0, "gamma0"), (C_GMAX, "gamma_max"), (C_KP, "kp"),
                          (C_KI, "ki"), (C_SIGMA, "sigma"), (C_DEAD, "dead")):
            C[off:off + 6] = gains.vector(name)
        C[C_FILT_WN], C[C_FILT_ZETA], C[C_TILT_MAX] = self.filter_wn, self.filter_zeta, self.tilt_max
        C[C_W_OPEN:C_W_OPEN + 4] = self.rotor_speeds
        C[C_GAMMA_M] = self.gamma_m
        C[C_M_LO], C[C_M_HI] = self.m_bounds
        C[C_THRUST_TILT] = float(self.thrust_tilt)
        if self.antiwindup not in ("all", "channel"):
            from ..errors import QuadsmcError
            raise QuadsmcError(f"controller.antiwindup = {self.antiwindup!r}: unknown; "
                               "allowed: all, channel")
        C[C_FREEZE] = (0.0 if not self.freeze_on_saturation else
                       FREEZE_ALL if self.antiwindup == "all" else FREEZE_CHANNEL)
        C[C_NOISE:C_NOISE + 4] = self.noise
        C[C_DELAY] = self.delay
        C[C_SEED] = seed
        C[C_PREFILTER] = self.prefilter
        C[C_LIFT] = self.lift_height
        C[C_TCAP] = self.torque_cap
        C[C_MSCALE] = self.mass_scaled_attitude
        C[C_MKNEE] = self.mass_scale_knee
        C[C_MSCALE_XY] = float(self.mass_scaled_xy)
        C[C_MREL] = float(self.relative_mass_rate)
        C[C_LIFT_MASS] = float(self.liftoff_mass)
        return C


class Controller:
    """A controller as data: ``init() -> state``, ``step(t, obs, state) -> (u, state, info)``.

    The state (adaptive gains, command-filter states, integrals, mass
    estimate) is passed in and returned; nothing is hidden in attributes.
    The compiled kernel calls the same ``control_update``.
    """

    def __init__(self, config: ControllerConfig, model: Airframe, gains: Gains,
                 reference, dt_control: float):
        self.kind, self.law, self.switching, self.allocation = config.codes()
        self.C = config.to_array(model, gains)
        self.R = reference.to_array()
        self.dtc = float(dt_control)

    def init(self) -> np.ndarray:
        return np.zeros(N_S)

    def step(self, t: float, obs: np.ndarray, state: np.ndarray, Omega: float = 0.0):
        cs = np.array(state, dtype=np.float64)
        u = np.zeros(4 + N_INFO)
        control_update(self.kind, float(t), self.dtc, np.asarray(obs, dtype=np.float64),
                       float(Omega), self.R, self.C, self.law, self.switching, cs, u)
        return u[:4].copy(), cs, u[4:].copy()

