"""The sliding-mode law, as jitable stages.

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

Stages of one update (:func:`sliding_mode_step`): references (first-update
initialisation, lift-off hold, initial-error prefilter), loop scaling with
the identified mass, the outer x/y/z law (desired accelerations), thrust and
desired attitude (:mod:`..outer_loop`), the command filter, the attitude law
(4.7, 4.14, 4.17 with f from 3.26-3.28), the torque cap, and adaptation.
Physical-flight options (all off in the thesis's controller) are documented
in docs/physical-asmc.md.

``outer_loop = "literal"`` (the ``outer`` slot) replaces the thrust and
desired-attitude stage and the command filter by Appendix B's reading
(:func:`..outer_loop.appendix_b_references`, docs/thesis-notes.md row 10):
the x/y laws give virtual controls Ux, Uy of x'' = U1 Ux / m, and the roll
and pitch laws track the measured x and y, with x', y' and U1 Ux / m,
U1 Uy / m as their reference rates and accelerations.

The estimator's disturbance (``dhat``, off but for dob-asmc: the ``dhat``
slot of the parameter vector): with it the equivalent control also cancels
the estimate, U = (r'' - f - dhat + ...) / b on roll, pitch and yaw and the
vertical demand a_z - dhat_z, so that ds/dt = ... - (delta - dhat): the
switching and integral terms only see what the estimator misses
(docs/controllers.md, "dob-asmc and the estimator stage").
"""

from __future__ import annotations

import math

from ...jit import jitable, jitable_inline
from ...params import A_B, A_D, A_G, A_IM, A_IXX, A_IYY, A_IZZ, A_L, A_M, A_TAU, A_WMAX
from ...reference import REF_PSI, REF_X, REF_Y, REF_Z, ref_eval
from ...state import (CH_PHI, CH_PSI, CH_THETA, CH_X, CH_Y, CH_Z, DPHI, DPSI, DTHETA, DX,
                      DY, DZ, PHI, PSI, THETA, X, Y, Z)
from ..base import N_OUT, OUT_PHI_REF, OUT_THETA_REF
from ..outer_loop import (appendix_b_references, filter_accel, filter_advance,
                          thrust_and_attitude)
from .layout import (C_BETA, C_YAW_REACT, C_DEAD, C_DHAT, C_EPS, C_FILT_WN, C_FILT_ZETA, C_FREEZE, C_GAMMA0,
                     C_GAMMA_M, C_GMAX, C_K, C_KI, C_KP, C_LAM, C_LAW, C_LIFT, C_LIFT_MASS,
                     C_M_HI, C_M_LO, C_MKNEE, C_MREL, C_MSCALE, C_MSCALE_XY, C_OUTER,
                     C_PREFILTER, C_PREFILTER_PSI, C_PREFILTER_Z,
                     C_SIGMA, C_SWITCH, C_TCAP, C_THRUST_TILT, C_TILT_MAX, FREEZE_ALL,
                     FREEZE_CHANNEL, I_AX, I_AY, I_DHAT, I_DPHI_REF, I_DTHETA_REF, I_GAMMA,
                     I_MHAT,
                     I_S, LAW_FIXED, LAW_INTEGRAL, LAW_PROPORTIONAL, OUTER_LITERAL, S_AIR, S_DDE0, S_DE0,
                     S_E0, S_FILT, S_FLAG, S_U4F, S_GAMMA, S_ID_F, S_ID_M, S_ID_T, S_ID_V, S_INT,
                     S_MHAT, S_STARTED, S_T0, S_T0XY, S_Z0, SW_TANH)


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
def start(t, obs, C, cs, xr, dxr, ddxr, yr, dyr, ddyr, zr, dzr, ddzr, psr, dpsr, ddpsr):
    """The first update: initial gains, integrals, mass estimate, and the
    initial errors the prefilter decays."""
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


@jitable
def liftoff_hold(t, dtc, obs, C, cs, xr, dxr, ddxr, yr, dyr, ddyr):
    """Horizontal hold until airborne: on the ground the horizontal loop cannot
    act (ground friction), so its prefilter restarts from the current errors
    and its integrals and adaptive gains stay at their initial values.  With
    ``lift_mass`` the mass is identified over the climb from a third of the
    lift height (clear of the ground) to the lift height: m (dv + g dt) =
    int F dt, F the thrust command through the motors' lag."""
    if obs[Z] - cs[S_Z0] > C[C_LIFT]:
        cs[S_AIR] = 1.0
        if C[C_LIFT_MASS] > 0.0 and cs[S_ID_T] > 0.0:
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


@jitable_inline
def loop_scale(C, cs, m_hat):
    """Attitude (and x/y) loop scale from the mass identified at lift-off
    (m_hat before): the torque authority near hover is proportional to the
    mass, the inertia is not (1: off; see docs/physical-asmc.md)."""
    sc = 1.0
    if C[C_MSCALE] > 0.0:
        m_s = cs[S_ID_M] if cs[S_ID_M] > 0.0 else m_hat
        sc = math.sqrt(min(1.0, max(C[C_MSCALE], m_s / (C[A_M] * C[C_MKNEE]))))
    sxy = sc if C[C_MSCALE_XY] > 0.0 else 1.0
    return sc, sxy


@jitable_inline
def torque_cap(U1, U2, U3, U4, C):
    """The torques a thrust of U1 leaves room for without the allocation
    raising the collective (a light vehicle, or a descent, would otherwise be
    pushed up by its own attitude demands): (U2, U3, U4, roll/pitch clipped,
    yaw clipped)."""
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
    return U2, U3, U4, t_clip, y_clip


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
    tests as the actuator's ``allocate_priority``."""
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


@jitable_inline
def adapt(dtc, sat, C, cs, info, law, U1, U2, U3, U4, e_phi, e_theta, e_psi, e_z, e_x, e_y,
          az, m_hat, capped, z_floor, phi_d, theta_d, t_clip, y_clip):
    """Adaptation and integrals, frozen while the actuators saturate (if
    asked): FREEZE_ALL on the actuator's saturation flag of the last command;
    FREEZE_CHANNEL per channel, from the allocation this command needs
    (controller's model; the collective one-sided: only updates that would
    push the thrust demand further past the limit it is at are held:
    conditional integration).  Then the mass estimate (projection onto
    [m_lo, m_hi]), held only against the upper thrust limit: at the lower one
    (a light vehicle whose torques keep the collective up) its decrease is the
    needed correction."""
    g = C[A_G]
    tmax = C[C_TILT_MAX]
    fz_rp, fz_psi, coll, fz_xy = False, False, 0.0, False
    if C[C_FREEZE] == FREEZE_ALL and sat:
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
    # with the estimator's dhat (dob-asmc) the mass adapts only on the ground:
    # airborne, the observer takes up what the identified mass leaves (two
    # integrators of one residual would drift together)
    if C[C_GAMMA_M] > 0.0 and not (coll > 0.0 and info[I_S + CH_Z] * (g + az) > 0.0) and not (
            C[C_DHAT] > 0.0 and cs[S_AIR] > 0.0):
        rate = C[C_GAMMA_M] * (m_hat / C[A_M] if C[C_MREL] > 0.0 else 1.0)
        m_new = m_hat + dtc * rate * info[I_S + CH_Z] * (g + az)
        cs[S_MHAT] = min(max(m_new, C[C_M_LO]), C[C_M_HI])


@jitable
def yaw_reaction_shape(U4, U1, dtc, C, cs):
    """The yaw command that, with the rotors' spin-up reaction torque, gives
    the yaw torque ``U4`` asked (docs/claims-config.md, "What limits C7").

    About a rotor speed w, the drag torque of a speed difference Omega is
    2 d w Omega and its change adds Im dOmega/dt (model/aero.py): the torque of
    a command u is u (1 + c s) through the motors, c = Im / (2 d w), a zero
    that kicks every change of the yaw command.  The command is u = U4 /
    (1 + c s): a first-order lag of time constant c (exact over the period),
    w the collective speed of U1; ``yaw_react`` scales c (the share of the
    zero cancelled)."""
    w = math.sqrt(max(U1, 0.0) / (4.0 * C[A_B]))
    c = max(C[C_YAW_REACT] * C[A_IM] / (2.0 * C[A_D] * max(w, 1.0)), 1e-6)
    keep = math.exp(-dtc / c)
    cs[S_U4F] = U4 + (cs[S_U4F] - U4) * keep
    return cs[S_U4F]


@jitable
def sliding_mode_step(t, dtc, obs, Om, dhat, sat, R, C, cs, out):
    """One control update of the sliding-mode family (the contract of
    :func:`quadsmc.control.base.step_signature`)."""
    info = out[N_OUT:]
    law, switching = C[C_LAW], C[C_SWITCH]
    xr, dxr, ddxr = ref_eval(R, REF_X, t)
    yr, dyr, ddyr = ref_eval(R, REF_Y, t)
    zr, dzr, ddzr = ref_eval(R, REF_Z, t)
    psr, dpsr, ddpsr = ref_eval(R, REF_PSI, t)
    first = cs[S_STARTED] == 0.0
    if first:
        start(t, obs, C, cs, xr, dxr, ddxr, yr, dyr, ddyr, zr, dzr, ddzr, psr, dpsr, ddpsr)
    if C[C_LIFT] > 0.0 and cs[S_AIR] == 0.0:
        liftoff_hold(t, dtc, obs, C, cs, xr, dxr, ddxr, yr, dyr, ddyr)
    wp, tau, tau_xy = C[C_PREFILTER], t - cs[S_T0], t - cs[S_T0XY]
    wz, wpsi = C[C_PREFILTER_Z], C[C_PREFILTER_PSI]
    if wp > 0.0:   # track r - o: the initial errors decay smoothly
        o, do, ddo = prefilter_offset(cs[S_E0], cs[S_DE0], cs[S_DDE0], wp, tau_xy)
        xr, dxr, ddxr = xr - o, dxr - do, ddxr - ddo
        o, do, ddo = prefilter_offset(cs[S_E0 + 1], cs[S_DE0 + 1], cs[S_DDE0 + 1], wp, tau_xy)
        yr, dyr, ddyr = yr - o, dyr - do, ddyr - ddo
    if wz > 0.0:
        o, do, ddo = prefilter_offset(cs[S_E0 + 2], cs[S_DE0 + 2], cs[S_DDE0 + 2], wz, tau)
        zr, dzr, ddzr = zr - o, dzr - do, ddzr - ddo
    if wpsi > 0.0:
        o, do, ddo = prefilter_offset(cs[S_E0 + 3], cs[S_DE0 + 3], cs[S_DDE0 + 3], wpsi, tau)
        psr, dpsr, ddpsr = psr - o, dpsr - do, ddpsr - ddo
    m_hat = cs[S_MHAT]
    Ixx, Iyy, Izz, Im = C[A_IXX], C[A_IYY], C[A_IZZ], C[A_IM]
    phi, theta, psi = obs[PHI], obs[THETA], obs[PSI]
    dphi, dtheta, dpsi = obs[DPHI], obs[DTHETA], obs[DPSI]
    sc, sxy = loop_scale(C, cs, m_hat)
    # outer loop: desired accelerations
    e_x, e_y, e_z = xr - obs[X], yr - obs[Y], zr - obs[Z]
    ax = ddxr + channel(CH_X, e_x, dxr - obs[DX], C, cs, law, switching, info, sxy)
    ay = ddyr + channel(CH_Y, e_y, dyr - obs[DY], C, cs, law, switching, info, sxy)
    az = ddzr + channel(CH_Z, e_z, dzr - obs[DZ], C, cs, law, switching, info, 1.0)
    if C[C_LIFT] > 0.0 and cs[S_AIR] == 0.0:   # on the ground: stay level
        ax, ay = 0.0, 0.0
    # dob-asmc: the estimator's disturbance taken out in the equivalent control
    d_phi, d_theta, d_psi = 0.0, 0.0, 0.0
    if C[C_DHAT] > 0.0:
        d_phi, d_theta, d_psi = dhat[0], dhat[1], dhat[2]
        az = az - dhat[3]
        for i in range(4):
            info[I_DHAT + i] = dhat[i]
    literal = C[C_OUTER] == OUTER_LITERAL
    if literal:
        # Appendix B's reading: virtual controls of x'' = U1 Ux / m, and the
        # measured x, y as the roll, pitch references (no command filter)
        U1, phr, dphr, ddphr, thr, dthr, ddthr = appendix_b_references(
            ax, ay, az, phi, theta, m_hat, C[A_G], obs[X], obs[DX], obs[Y], obs[DY])
        phi_d, theta_d, capped, z_floor = phr, thr, False, False
        cs[S_STARTED] = 1.0
    else:
        U1, phi_d, theta_d, az, capped, z_floor = thrust_and_attitude(
            ax, ay, az, phi, theta, psi, m_hat, C[A_G], C[C_TILT_MAX], C[C_THRUST_TILT],
            C[A_B], C[A_WMAX])
        # command filter: phi_f'' = wn^2 (phi_d - phi_f) - 2 zeta wn phi_f'
        if first:
            cs[S_FILT], cs[S_FILT + 1] = phi_d, 0.0
            cs[S_FILT + 2], cs[S_FILT + 3] = theta_d, 0.0
            cs[S_STARTED] = 1.0
        wn, zeta = sc * C[C_FILT_WN], C[C_FILT_ZETA]
        phr, dphr = cs[S_FILT], cs[S_FILT + 1]
        thr, dthr = cs[S_FILT + 2], cs[S_FILT + 3]
        ddphr = filter_accel(wn, zeta, phi_d, phr, dphr)
        ddthr = filter_accel(wn, zeta, theta_d, thr, dthr)
    # attitude (4.7, 4.14, 4.17): f from (3.26)-(3.28)
    f_phi = (Iyy - Izz) / Ixx * dtheta * dpsi + Im / Ixx * dtheta * Om
    f_theta = (Izz - Ixx) / Iyy * dphi * dpsi - Im / Iyy * dphi * Om
    f_psi = (Ixx - Iyy) / Izz * dphi * dtheta
    e_phi, e_theta, e_psi = phr - phi, thr - theta, psr - psi
    U2 = Ixx * (ddphr - f_phi - d_phi + channel(CH_PHI, e_phi, dphr - dphi, C, cs, law,
                                                switching, info, sc))
    U3 = Iyy * (ddthr - f_theta - d_theta + channel(CH_THETA, e_theta, dthr - dtheta, C, cs,
                                                    law, switching, info, sc))
    U4 = Izz * (ddpsr - f_psi - d_psi + channel(CH_PSI, e_psi, dpsr - dpsi, C, cs, law,
                                                switching, info, sc))
    if C[C_YAW_REACT] > 0.0:
        U4 = yaw_reaction_shape(U4, U1, dtc, C, cs)
    U2, U3, U4, t_clip, y_clip = torque_cap(U1, U2, U3, U4, C)
    out[0], out[1], out[2], out[3] = U1, U2, U3, U4
    if C[C_LIFT_MASS] > 0.0 and cs[S_AIR] == 0.0:
        # for the lift-off identification: the thrust as the motors deliver
        # it (first-order lag, the controller's tau)
        tau_m = C[A_TAU]
        cs[S_FLAG] = U1 if tau_m <= 0.0 else cs[S_FLAG] + dtc * (U1 - cs[S_FLAG]) / max(tau_m, dtc)
    out[OUT_PHI_REF], out[OUT_THETA_REF] = phr, thr
    info[I_DPHI_REF], info[I_DTHETA_REF] = dphr, dthr
    info[I_AX], info[I_AY] = ax, ay
    info[I_MHAT] = m_hat
    if not literal:
        cs[S_FILT], cs[S_FILT + 1] = filter_advance(phr, dphr, ddphr, dtc)
        cs[S_FILT + 2], cs[S_FILT + 3] = filter_advance(thr, dthr, ddthr, dtc)
    adapt(dtc, sat, C, cs, info, law, U1, U2, U3, U4, e_phi, e_theta, e_psi, e_z, e_x, e_y,
          az, m_hat, capped, z_floor, phi_d, theta_d, t_clip, y_clip)
