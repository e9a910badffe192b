"""A time-optimal take-off in front of the claims configuration (``asmc-claims``,
docs/claims-config.md, "How C3 is met").

From rest on the ground to a set-point 1 m up, rotors that cannot pull down
decelerate the climb by at most g, so the fastest climb is bang-bang: every
rotor at ``w_max`` for a few tens of milliseconds, then a coast near free fall
(quadsmc.model.limits.climb_bound).  A smooth prefilter cannot do that: its
deceleration must stay under g, which puts its 2 % time above 0.75 s.  This
module flies the climb as a supervisor, then hands over, bumplessly, to the
sliding-mode law it wraps (the parameter and state vectors of the family come
first in this controller's, unchanged, so the wrapped law reads them at its
own offsets):

0. **probe** (``check``, 8 ms): the wrapped law flies its own first updates
   while the mass is checked (below);
1. **boost**: the collective at ``w_max``; at each update the apex that
   switching to the coast now would reach is computed (below), and in the
   update where it reaches the aim the collective is set, by bisection, to the
   speed that puts the apex exactly there (the 2 ms control period alone would
   otherwise move the apex by up to 0.3 m: the climb gains 7 m/s in 38 ms);
2. **coast**: a small collective (``coast`` times hover thrust, enough for
   attitude and yaw authority), corrected by constant-deceleration guidance:
   the deceleration that takes the remaining velocity to the flare's entry
   speed over the remaining distance; the vehicle is tilted meanwhile toward
   the horizontal catch that follows (``pre_tilt``: the acceleration that
   gives the law's x/y prefilter no initial jerk, a0 = r'' + w e' + w^2 e/3);
3. **flare**: hover thrust commanded; the 20 ms motors take the thrust back up
   (the flare's velocity loss and height gain have a closed form, below), and
   the vehicle arrives at the aim with speed and acceleration near zero;
4. hand-over: the wrapped law starts from the vehicle's state (its
   prefilters from the current errors, rates and horizontal acceleration, its
   command filter from the measured attitude, its yaw command's shaping state
   from the yaw torque flown), so nothing steps; for the catch its x/y
   prefilter rate and torque cap are the take-off's and its x/y integrals are
   held for a while (:func:`after_takeoff`).

The vertical model (nominal mass m, thrust 4 b w^2 of the mean-square rotor
speed w, first-order motors of time constant tau): after the collective
command drops from w0 to w_c at t = 0, w(t) = w_c + delta e^(-t/tau),
delta = w0 - w_c, and the thrust above the coast level is
F(t) = 4 b (2 w_c delta e^(-t/tau) + delta^2 e^(-2t/tau)), of impulse
I = 4 b tau (2 w_c delta + delta^2 / 2) and first moment
M = 4 b tau^2 (2 w_c delta + delta^2 / 4).  With the coast deceleration
a_c = g - 4 b w_c^2 / m the height is z + v t - a_c t^2 / 2 + (I t - M) / m
once the transient is over, so the apex is
z - M/m + (v + I/m)^2 / (2 a_c).  The flare is the same transient with the
sign turned: a hover command from the coast speed (Delta = w_h - w_c) takes
off V_f = 4 b tau (2 w_h Delta - Delta^2/2) / m of velocity and adds
Z_f = 4 b tau^2 (2 w_h Delta - Delta^2/4) / m of height: entered at v = V_f
it ends at rest (4.9 mm and 0.22 m/s at 10.3 % hover thrust).

Yaw through the rotors' angular momentum.  With the rotors' momentum
-Im Omega about body z (model/aero.py), the body's yaw obeys
Izz r - Im Omega = P, dP/dt = U4 (the drag torque) plus disturbances: a change
of the rotor pairs' speed difference Omega sets the yaw rate directly,
Delta r = Im Delta Omega / Izz (0.46 rad/s per 100 rad/s on this airframe),
whatever the collective, and the drag torque d (w_b^2 - w_a^2) per pair
spins P up quickly while the rotors are fast (the boost).  So the take-off's
yaw law commands Omega: r_des = psi_ref' + k_psi (psi_ref - psi), and
Omega = (Izz r_des - P - U4 tau) / Im with P = Izz r - Im Omega measured
(Omega of the rotors as they turn), U4 tau the drag torque's momentum over
one motor lag.  Roll and pitch follow the pre-tilt (level in the boost) by a
PD law with the rotors' gyroscopic terms cancelled, the horizontal loop is
held (as the wrapped law does on the ground), and the speeds are set directly: the pair speeds
(w_a for rotors 1, 3 and w_b for 2, 4) from the collective and Omega, the
roll and pitch torques as differences of squared speeds within each pair.

Mass: the plan uses the mass the controller believes.  In the probe the
wrapped law flies; the supervisor integrates the vertical motion a vehicle of
the believed mass would make under that thrust (the lagged commanded speeds)
on the believed spring-damper ground contact and compares it with the
measured vertical speed (``tol_v`` + ``tol`` of it).  A vehicle lighter or
heavier (it sinks less or more into the contact, lifts earlier or later), or
a start that is not at rest on the ground below its set-point, keeps the
wrapped law: its flight is the law's own, with the law's smooth take-off and
lift-off mass identification.
"""

from __future__ import annotations

import math

from ...jit import Layout, jitable
from ...model.dynamics import body_rates
from ...params import (
    A_B,
    A_D,
    A_G,
    A_GC,
    A_GK,
    A_IM,
    A_IXX,
    A_IYY,
    A_IZZ,
    A_L,
    A_M,
    A_TAU,
    A_WMAX,
)
from ...reference import REF_PSI, REF_X, REF_Y, REF_Z, ref_eval
from ...state import (
    CH_X,
    CH_Y,
    DPHI,
    DPSI,
    DTHETA,
    DX,
    DY,
    DZ,
    PHI,
    PSI,
    THETA,
    X,
    Y,
    Z,
)
from ..base import N_OUT, OUT_PHI_REF, OUT_THETA_REF
from .law import sliding_mode_step, start
from .layout import (
    C_PREFILTER,
    C_TCAP,
    I_MHAT,
    INFO_DHAT,
    PARAMS,
    S_AIR,
    S_DDE0,
    S_FILT,
    S_FLAG,
    S_ID_M,
    S_INT,
    S_MHAT,
    S_STARTED,
    S_T0XY,
    S_U4F,
    STATE,
)


def _blocks(layout: Layout):
    return tuple((n, layout.suffixes[n] or layout.widths[n]) for n in layout.offsets)


#: the family's parameters, then the take-off's (all 0: off)
TAKEOFF_PARAMS = Layout(
    *_blocks(PARAMS),
    ("to_on", 1),          # 1: the take-off supervisor
    ("to_coast", 1),       # coast thrust [fraction of the believed hover thrust]
    ("to_floor", 1),       # lowest coast thrust of the guidance [fraction]
    ("to_aim", 1),         # apex aim below the z set-point [m]
    ("to_kpsi", 1),        # yaw law's position gain [1/s]
    ("to_watt", 1),        # roll/pitch hold: natural frequency [rad/s]
    ("to_check", 1),       # the mass check: time after the start [s]
    ("to_tol", 1),         # the mass check: allowed relative speed error
    ("to_min", 1),         # shortest climb flown [m] (smaller: the wrapped law)
    ("to_flare", 1),       # flare length before the hand-over [multiples of tau]
    ("to_xy", 1),          # after the take-off: the x/y prefilter rate [rad/s] (0: the law's)
    ("to_tcap", 1),        # after the take-off: the torque cap (0: the law's)
    ("to_tint", 1),        # after the take-off: x/y integrals held for this long [s]
    ("to_pre", 1),         # pre-tilt: share of the catch's initial acceleration (0: level)
    ("to_pre_max", 1),     # pre-tilt limit [rad]
    ("to_tolv", 1),        # the mass check: allowed absolute speed error [m/s]
)
(C_TO_ON, C_TO_COAST, C_TO_FLOOR, C_TO_AIM, C_TO_KPSI, C_TO_WATT, C_TO_CHECK, C_TO_TOL,
 C_TO_MIN, C_TO_FLARE, C_TO_XY, C_TO_TCAP, C_TO_TINT) = TAKEOFF_PARAMS.starts(
    "to_on", "to_coast", "to_floor", "to_aim", "to_kpsi", "to_watt", "to_check", "to_tol",
    "to_min", "to_flare", "to_xy", "to_tcap", "to_tint")
C_TO_PRE, C_TO_PRE_MAX, C_TO_TOLV = TAKEOFF_PARAMS.starts("to_pre", "to_pre_max", "to_tolv")

#: phases (slot ``to_phase``)
PH_IDLE, PH_PROBE, PH_BOOST, PH_COAST, PH_FLARE, PH_HANDED, PH_WRAPPED = (
    0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0)

TAKEOFF_STATE = Layout(
    *_blocks(STATE),
    ("to_phase", 1),       # PH_*
    ("to_t0", 1),          # start time [s]
    ("to_tf", 1),          # flare start [s]
    ("to_w", ("w1", "w2", "w3", "w4")),     # the commanded speeds through the motors' lag
    ("to_wc", ("w1", "w2", "w3", "w4")),    # the speeds commanded last [rad/s]
    ("to_v", 1),           # vertical speed a vehicle of the believed mass would have
    ("to_z", 1),           # and its height [m]
    ("to_u4", 1),          # the yaw drag torque commanded last [N m]
    ("to_th", 1),          # hand-over time [s]
)
(S_TO_PHASE, S_TO_T0, S_TO_TF, S_TO_W, S_TO_WC, S_TO_V, S_TO_Z, S_TO_U4,
 S_TO_TH) = TAKEOFF_STATE.starts("to_phase", "to_t0", "to_tf", "to_w", "to_wc", "to_v", "to_z",
                                 "to_u4", "to_th")

TAKEOFF_INFO = Layout(*_blocks(INFO_DHAT), ("phase", 1))
I_PHASE, = TAKEOFF_INFO.starts("phase")


@jitable
def coast_apex(z, v, w0, wc, m, b, g, tau):
    """Apex height after the collective drops from w0 to wc (module docstring)."""
    dl = w0 - wc
    imp = 4.0 * b * tau * (2.0 * wc * dl + 0.5 * dl * dl)
    mom = 4.0 * b * tau * tau * (2.0 * wc * dl + 0.25 * dl * dl)
    ac = g - 4.0 * b * wc * wc / m
    vv = v + imp / m
    return z - mom / m + vv * vv / (2.0 * ac)


@jitable
def flare_gain(wc, wh, m, b, tau):
    """(V_f, Z_f): the velocity a hover command removes from the coast speed wc
    and the height it adds (module docstring)."""
    dl = wh - wc
    return (4.0 * b * tau * (2.0 * wh * dl - 0.5 * dl * dl) / m,
            4.0 * b * tau * tau * (2.0 * wh * dl - 0.25 * dl * dl) / m)


@jitable
def final_height(z, v, w0, wc, wh, m, b, g, tau):
    """Where a coast from (z, v) at speed wc, then the flare, ends."""
    vf, zf = flare_gain(wc, wh, m, b, tau)
    dl = w0 - wc
    imp = 4.0 * b * tau * (2.0 * wc * dl + 0.5 * dl * dl)
    mom = 4.0 * b * tau * tau * (2.0 * wc * dl + 0.25 * dl * dl)
    ac = g - 4.0 * b * wc * wc / m
    vv = v + imp / m
    return z - mom / m + (vv * vv - vf * vf) / (2.0 * ac) + zf


@jitable
def after_period(z, v, w, u, dtc, m, b, g, tau):
    """The vertical state after one control period with the collective
    commanded at u (mean-square speed w now; eight sub-steps)."""
    h = dtc / 8.0
    k = math.exp(-h / tau) if tau > 0.0 else 0.0
    for _ in range(8):
        w1 = u + (w - u) * k
        a = 4.0 * b * 0.5 * (w * w + w1 * w1) / m - g
        z += h * v + 0.5 * h * h * a
        v += h * a
        w = w1
    return z, v, w


@jitable
def ground_climb(z, v, f0, f1, m, g, k, c, dtc):
    """The vertical state one period on, of a vehicle of mass m under a thrust
    going from f0 to f1 [N], on the spring-damper ground contact
    (model/dynamics.ground_force; eight sub-steps: the contact is stiff)."""
    h = dtc / 8.0
    for i in range(8):
        f = f0 + (f1 - f0) * (i + 0.5) / 8.0
        fg = max(-k * z - c * v, 0.0) if z < 0.0 else 0.0
        a = (f + fg) / m - g
        z += h * v + 0.5 * h * h * a
        v += h * a
    return z, v


@jitable
def pair_speeds(T, Om, b, W):
    """Squared speeds (s_a of rotors 1, 3; s_b of 2, 4) for the total thrust T
    and Omega = 2 (w_b - w_a): 2 b (w_a^2 + w_b^2) = T (the collective rises
    where T is too small for Omega; speeds within [0, sqrt(W)])."""
    wm = math.sqrt(W)
    ao = abs(Om)
    disc = 4.0 * T / b - ao * ao
    lo = (-ao + math.sqrt(disc)) / 4.0 if disc > 0.0 else 0.0
    lo = max(lo, 0.0)
    hi = lo + 0.5 * ao
    if hi > wm:
        hi, lo = wm, max(wm - 0.5 * ao, 0.0)
    if Om >= 0.0:
        return lo * lo, hi * hi
    return hi * hi, lo * lo


@jitable
def split(s, dd, W):
    """A pair's squared speeds (s + dd/2, s - dd/2) within [0, W], the
    difference cut where the range does not allow it: the pair's thrust (the
    collective of the climb) comes first."""
    h = max(min(0.5 * abs(dd), s, W - s), 0.0)     # the pair's sum (its thrust) kept
    hi, lo = s + h, s - h
    if dd >= 0.0:
        return hi, lo
    return lo, hi


@jitable
def takeoff_step(t, dtc, obs, Om, dhat, sat, R, C, cs, out):
    """One update of ``asmc-claims``: the take-off's phases, then the wrapped
    sliding-mode law (the contract of :func:`quadsmc.control.base.step_signature`)."""
    info = out[N_OUT:]
    ph = cs[S_TO_PHASE]
    if C[C_TO_ON] == 0.0 or ph == PH_WRAPPED:
        sliding_mode_step(t, dtc, obs, Om, dhat, sat, R, C, cs, out)
        info[I_PHASE] = ph
        return
    if ph == PH_HANDED:
        after_takeoff(t, dtc, obs, Om, dhat, sat, R, C, cs, out)
        return
    m, b, g, tau, W = C[A_M], C[A_B], C[A_G], max(C[A_TAU], 1e-4), C[A_WMAX] ** 2
    L, d, Im = C[A_L], C[A_D], C[A_IM]
    Ixx, Iyy, Izz = C[A_IXX], C[A_IYY], C[A_IZZ]
    zr = ref_eval(R, REF_Z, t)[0]
    aim = zr - C[C_TO_AIM]
    z, v = obs[Z], obs[DZ]
    # the commanded speeds through the motors' lag (rotors at rest at the start)
    keep = math.exp(-dtc / tau)
    msq_prev = 0.0
    for i in range(4):
        msq_prev += cs[S_TO_W + i] * cs[S_TO_W + i]
    for i in range(4):
        wl = cs[S_TO_W + i]
        cs[S_TO_W + i] = cs[S_TO_WC + i] + (wl - cs[S_TO_WC + i]) * keep
    msq = 0.0
    for i in range(4):
        msq += cs[S_TO_W + i] * cs[S_TO_W + i]
    w_eff = math.sqrt(0.25 * msq)
    thrust = b * msq
    if ph == PH_IDLE:
        at_rest = abs(v) < 0.05 and abs(obs[DX]) < 0.05 and abs(obs[DY]) < 0.05
        cs[S_TO_T0], cs[S_TO_V], cs[S_TO_Z] = t, v, z
        if not (zr - z >= C[C_TO_MIN] and at_rest and z < 0.05):
            start_wrapped(t, dtc, obs, Om, dhat, sat, R, C, cs, out, False, 0.0)
            return
        cs[S_TO_PHASE] = ph = PH_PROBE
    if ph == PH_PROBE:
        # the mass check: the wrapped law flies its own first updates while
        # the climb a vehicle of the believed mass would make with that
        # thrust on the believed ground contact (spring-damper,
        # model/dynamics.ground_force) is compared with the one measured; a
        # vehicle that differs keeps the wrapped law: its flight is the law's
        if t > cs[S_TO_T0]:
            cs[S_TO_Z], cs[S_TO_V] = ground_climb(cs[S_TO_Z], cs[S_TO_V], b * msq_prev, b * msq,
                                                  m, g, C[A_GK], C[A_GC], dtc)
            if abs(v - cs[S_TO_V]) > C[C_TO_TOLV] + C[C_TO_TOL] * abs(cs[S_TO_V]):
                cs[S_TO_PHASE] = PH_WRAPPED
                sliding_mode_step(t, dtc, obs, Om, dhat, sat, R, C, cs, out)
                out[N_OUT + I_PHASE] = PH_WRAPPED
                return
        if t - cs[S_TO_T0] < C[C_TO_CHECK] - 0.5 * dtc:
            sliding_mode_step(t, dtc, obs, Om, dhat, sat, R, C, cs, out)
            # the speeds it commands (plus mixer 3.32 inverted), for the lag model
            U1, U2, U3, U4 = out[0], out[1], out[2], out[3]
            c0, cr, cy = U1 / (4.0 * b), 1.0 / (2.0 * b * L), U4 / (4.0 * d)
            cs[S_TO_WC] = math.sqrt(min(max(c0 + U3 * cr - cy, 0.0), W))
            cs[S_TO_WC + 1] = math.sqrt(min(max(c0 - U2 * cr + cy, 0.0), W))
            cs[S_TO_WC + 2] = math.sqrt(min(max(c0 - U3 * cr - cy, 0.0), W))
            cs[S_TO_WC + 3] = math.sqrt(min(max(c0 + U2 * cr + cy, 0.0), W))
            out[N_OUT + I_PHASE] = PH_PROBE
            return
        cs[S_TO_PHASE] = ph = PH_BOOST
    wh = math.sqrt(m * g / (4.0 * b))
    wc = wh * math.sqrt(C[C_TO_COAST])
    tilt = max(math.cos(obs[PHI]) * math.cos(obs[THETA]), 0.5)
    if ph == PH_BOOST:
        u = math.sqrt(W)
        z1, v1, w1 = after_period(z, v, w_eff, u, dtc, m, b, g, tau)
        if final_height(z1, v1, w1, wc, wh, m, b, g, tau) >= aim:
            lo, hi = wc, u       # bisect the collective of this period
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                z1, v1, w1 = after_period(z, v, w_eff, mid, dtc, m, b, g, tau)
                if final_height(z1, v1, w1, wc, wh, m, b, g, tau) >= aim:
                    hi = mid
                else:
                    lo = mid
            u = 0.5 * (lo + hi)
            cs[S_TO_PHASE] = PH_COAST
        T = 4.0 * b * u * u
    elif ph == PH_COAST:
        # constant-deceleration guidance to the flare's entry (the deceleration
        # from the state one motor time constant ahead); the flare starts when
        # the vehicle is on it
        vf, zf = flare_gain(w_eff, wh, m, b, tau)
        acc = thrust * tilt / m - g
        zp, vp = z + v * tau + 0.5 * acc * tau * tau, v + acc * tau
        rem = aim - zf - zp
        if v <= vf or z >= aim - zf:
            cs[S_TO_PHASE], cs[S_TO_TF] = PH_FLARE, t
            T = m * g / tilt
        elif rem <= 0.0 or vp <= vf:
            T = C[C_TO_FLOOR] * m * g
        else:
            a_req = (vp * vp - vf * vf) / (2.0 * rem)
            T = min(max(m * (g - a_req) / tilt, C[C_TO_FLOOR] * m * g), m * g)
    else:
        # flare: hover thrust; the motors' lag does the rest (module docstring)
        T = m * g / tilt
        if t - cs[S_TO_TF] >= C[C_TO_FLARE] * tau:
            start_wrapped(t, dtc, obs, Om, dhat, sat, R, C, cs, out, True, thrust)
            return
    # yaw: the rotors' momentum sets the rate (module docstring)
    psr, dpsr, ddpsr = ref_eval(R, REF_PSI, t)
    r_des = dpsr + tau * ddpsr + C[C_TO_KPSI] * (psr - obs[PSI])
    # body yaw rates (the vehicle may be tilted: pre-tilt)
    r_body = body_rates(obs[PHI], obs[THETA], obs[DPHI], obs[DTHETA], obs[DPSI])[2]
    r_des = body_rates(obs[PHI], obs[THETA], obs[DPHI], obs[DTHETA], r_des)[2]
    P = Izz * r_body - Im * Om
    Om_cmd = (Izz * r_des - P - cs[S_TO_U4] * tau) / Im
    ph_d, th_d = 0.0, 0.0
    if C[C_TO_PRE] > 0.0 and cs[S_TO_PHASE] >= PH_COAST:
        ph_d, th_d = pre_tilt(t, obs, R, C, v, thrust * tilt / m - g, tau)
    # roll, pitch level (gyroscopic terms of 3.26-3.27 cancelled)
    wa_ = C[C_TO_WATT]
    dphi, dtheta, dpsi = obs[DPHI], obs[DTHETA], obs[DPSI]
    f_phi = (Iyy - Izz) / Ixx * dtheta * dpsi + Im / Ixx * dtheta * Om
    f_theta = (Izz - Ixx) / Iyy * dphi * dpsi - Im / Iyy * dphi * Om
    U2 = Ixx * (wa_ * wa_ * (ph_d - obs[PHI]) - 2.0 * wa_ * dphi - f_phi)
    U3 = Iyy * (wa_ * wa_ * (th_d - obs[THETA]) - 2.0 * wa_ * dtheta - f_theta)
    # squared speeds kept a hair inside [0, W] (1e-6 W): commands on the
    # limits would make the actuator's saturation test a matter of rounding
    Wi, s_lo = W * (1.0 - 1e-6), W * 1e-6
    sa, sb = pair_speeds(T, Om_cmd, b, Wi)
    s1, s3 = split(sa, U3 / (b * L), Wi)      # U3 = b L (w1^2 - w3^2)
    s4, s2 = split(sb, U2 / (b * L), Wi)      # U2 = b L (w4^2 - w2^2)
    s1, s2 = min(max(s1, s_lo), Wi), min(max(s2, s_lo), Wi)
    s3, s4 = min(max(s3, s_lo), Wi), min(max(s4, s_lo), Wi)
    out[0] = b * (s1 + s2 + s3 + s4)
    out[1] = b * L * (s4 - s2)
    out[2] = b * L * (s1 - s3)
    out[3] = d * (-s1 + s2 - s3 + s4)
    cs[S_TO_U4] = out[3]
    cs[S_TO_WC], cs[S_TO_WC + 1] = math.sqrt(s1), math.sqrt(s2)
    cs[S_TO_WC + 2], cs[S_TO_WC + 3] = math.sqrt(s3), math.sqrt(s4)
    out[OUT_PHI_REF], out[OUT_THETA_REF] = ph_d, th_d
    for i in range(N_OUT, out.size):
        out[i] = 0.0
    info[I_MHAT] = m
    info[I_PHASE] = cs[S_TO_PHASE]


@jitable
def pre_tilt(t, obs, R, C, v, acc, tau):
    """The attitude that the catch after the hand-over starts with (roll,
    pitch [rad]): a share of the initial acceleration that gives the catch's
    triple-pole prefilter (rate w) no initial jerk, a0 = r'' + w e' + w^2 e / 3
    per axis of the errors e, e' expected at the hand-over (t_h: the coast's
    remaining time at its present deceleration, plus the flare).  Tilting
    during the coast costs nothing (the thrust is small) and a tilt rate given
    while the rotors are still fast carries the vehicle round."""
    w = C[C_TO_XY] if C[C_TO_XY] > 0.0 else C[C_PREFILTER]
    t_h = t + max(v, 0.0) / max(-acc, 1.0) + C[C_TO_FLARE] * tau
    r, dr, ddr = ref_eval(R, REF_X, t_h)
    ax = C[C_TO_PRE] * (ddr + w * (dr - obs[DX]) + w * w * (r - obs[X]) / 3.0)
    r, dr, ddr = ref_eval(R, REF_Y, t_h)
    ay = C[C_TO_PRE] * (ddr + w * (dr - obs[DY]) + w * w * (r - obs[Y]) / 3.0)
    g = C[A_G]
    tx, ty = ax / g, ay / g
    n = math.sqrt(tx * tx + ty * ty)
    lim = C[C_TO_PRE_MAX]
    if n > lim:
        tx, ty = tx * lim / n, ty * lim / n
    cps, sps = math.cos(obs[PSI]), math.sin(obs[PSI])
    # x'' ~ g (theta cos psi + phi sin psi), y'' ~ g (theta sin psi - phi cos psi)
    return tx * sps - ty * cps, tx * cps + ty * sps


@jitable
def after_takeoff(t, dtc, obs, Om, dhat, sat, R, C, cs, out):
    """The wrapped law after a take-off: its x/y prefilter rate and torque cap
    as the take-off's options set them (the catch of the horizontal errors
    the climb left; the law's own values restored after the update), and its
    x/y integrals held at 0 while the catch runs (conditional integration:
    the catch's transient is not an offset to integrate)."""
    keep_xy, keep_cap = C[C_PREFILTER], C[C_TCAP]
    if C[C_TO_XY] > 0.0:
        C[C_PREFILTER] = C[C_TO_XY]
    if C[C_TO_TCAP] > 0.0:
        C[C_TCAP] = C[C_TO_TCAP]
    sliding_mode_step(t, dtc, obs, Om, dhat, sat, R, C, cs, out)
    C[C_PREFILTER], C[C_TCAP] = keep_xy, keep_cap
    if t - cs[S_TO_TH] < C[C_TO_TINT]:
        cs[S_INT + CH_X], cs[S_INT + CH_Y] = 0.0, 0.0
    out[N_OUT + I_PHASE] = PH_HANDED


@jitable
def start_wrapped(t, dtc, obs, Om, dhat, sat, R, C, cs, out, fast, thrust):
    """Hand over to the wrapped law at ``t``: ``fast`` after the take-off
    (airborne, the believed mass, prefilters from the vehicle's errors, rate
    and acceleration, the command filter from the measured attitude, the yaw
    command's shaping state from the yaw torque flown); else as from the
    ground (its own lift-off hold; its thrust lag from the rotors' thrust)."""
    if fast:
        xr, dxr, ddxr = ref_eval(R, REF_X, t)
        yr, dyr, ddyr = ref_eval(R, REF_Y, t)
        zr, dzr, ddzr = ref_eval(R, REF_Z, t)
        psr, dpsr, ddpsr = ref_eval(R, REF_PSI, t)
        start(t, obs, C, cs, xr, dxr, ddxr, yr, dyr, ddyr, zr, dzr, ddzr, psr, dpsr, ddpsr)
        cs[S_FILT], cs[S_FILT + 1] = obs[PHI], obs[DPHI]
        cs[S_FILT + 2], cs[S_FILT + 3] = obs[THETA], obs[DTHETA]
        cs[S_STARTED], cs[S_AIR], cs[S_T0XY] = 1.0, 1.0, t
        # the catch starts from the vehicle's horizontal acceleration (tilt)
        f_m = thrust / cs[S_MHAT] if cs[S_MHAT] > 0.0 else 0.0
        cph, sph = math.cos(obs[PHI]), math.sin(obs[PHI])
        sth = math.sin(obs[THETA])
        cps, sps = math.cos(obs[PSI]), math.sin(obs[PSI])
        cs[S_DDE0] = ddxr - f_m * (cph * sth * cps + sph * sps)
        cs[S_DDE0 + 1] = ddyr - f_m * (cph * sth * sps - sph * cps)
        cs[S_ID_M] = cs[S_MHAT]
        cs[S_U4F] = cs[S_TO_U4]
        cs[S_TO_PHASE], cs[S_TO_TH] = PH_HANDED, t
        after_takeoff(t, dtc, obs, Om, dhat, sat, R, C, cs, out)
        return
    else:
        cs[S_FLAG] = thrust
        cs[S_TO_PHASE] = PH_WRAPPED
    sliding_mode_step(t, dtc, obs, Om, dhat, sat, R, C, cs, out)
    out[N_OUT + I_PHASE] = cs[S_TO_PHASE]
