"""The compiled batched kernel: plant + controller + RK4 over many vehicles.

One source for every run: a single flight is a batch of one, and
``simulate_batch.py_func`` is the plain-Python reference of the same
arithmetic (every helper is ``register_jitable``); the two agree to 1e-9, the
compiled one differing in the last bits where it fuses multiply-adds and
multiplies by reciprocals (``jit.JIT_OPTIONS``).

Time stepping: fixed-step classical RK4 on the plant; the controller runs every
``ctrl_every`` plant steps and its output is held (zero-order hold); the
disturbance is evaluated at each RK4 stage time.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.asmc import control_update
from ..control.layout import (ALLOC_AIRMODE, ALLOC_PRIORITY, I_AX, I_AY, I_GAMMA, I_MHAT, I_PHI_REF, I_S,
                              MAX_DELAY, N_INFO, N_S, S_SAT)
from ..disturbance import dist_eval
from ..jit import JIT_OPTIONS, borrow, jitable, jitable_inline, njit, prange
from ..model.dynamics import angle_slots, observe_into, plant_rhs, shifted_trig
from ..model.rotors import clamped_speed, mix, unmix_squared
from ..params import A_B, A_D, A_L, A_TAU, A_WMAX
from ..reference import REF_PSI, REF_X, REF_Y, REF_Z, ref_eval
from ..state import (DPHI, DPSI, DTHETA, DX, DY, DZ, NX, PHI, PSI, THETA, W1,
                     X, Y, Z)
from .sensor import sense
from .layout import (ACT_IDEAL, CFG_ACTUATOR, CFG_ALLOC, CFG_CTRL, CFG_GROUND, CFG_LAW,
                     CFG_MODEL, CFG_SATURATE, CFG_SWITCH, DIVERGED, E_MAX_POS,
                     E_MAX_TILT, E_MAX_VEL, FINISHED, LEFT_ENVELOPE, N_COL)


@jitable
def applied_inputs(act, w1, w2, w3, w4, c1, c2, c3, c4, b, d, L):
    """(U1..U4, Omega) acting on the body: the command itself (ideal) or the
    mixer (3.32) of the rotor speeds (rotors)."""
    if act == ACT_IDEAL:
        return c1, c2, c3, c4, -w1 + w2 - w3 + w4
    return mix(w1, w2, w3, w4, b, d, L)


@jitable
def motor_rate(act, cmd, w, tau):
    """First-order motor lag towards the commanded speed (rotors only)."""
    if act == ACT_IDEAL or tau <= 0.0:
        return 0.0
    return (cmd - w) / tau


# Functions marked jitable_inline must stay straight-line code (no variable
# defined differently in two branches): numba's IR inliner mishandles those.

@jitable_inline
def actuator_rhs(model, act, x, cphi, sphi, cth, sth, cpsi, spsi, cmd, P, t, D, ground, out):
    """Plant derivative with the actuator: ideal (U applied as commanded) or
    rotors (U from the rotor speeds; first-order motor lag towards ``cmd``);
    cphi ... spsi: the cosines and sines of x's Euler angles."""
    d_phi, d_theta, d_psi, d_z = dist_eval(D, t)
    U1, U2, U3, U4, Om = applied_inputs(act, x[W1], x[W1 + 1], x[W1 + 2], x[W1 + 3],
                                        cmd[0], cmd[1], cmd[2], cmd[3], P[A_B], P[A_D], P[A_L])
    tau = P[A_TAU]
    for i in range(4):
        out[W1 + i] = motor_rate(act, cmd[i], x[W1 + i], tau)
    plant_rhs(model, x, cphi, sphi, cth, sth, cpsi, spsi, U1, U2, U3, U4, Om, P,
              d_phi, d_theta, d_psi, d_z, ground, out)


@jitable_inline
def rk4_step(model, act, x, cmd, P, t, dt, D, ground, k1, k2, k3, k4, xt):
    """One classical RK4 step of ``x`` in place (the four stages in one loop,
    so the inlined right-hand side appears once in the compiled code).

    The Euler angles' cosines and sines come from libm once per step; each
    stage's follow from them by angle addition (``shifted_trig``; the first
    stage's increment is zero, which leaves them exact)."""
    n = x.shape[0]
    for i in range(n):
        xt[i] = x[i]
    ia, ib, ic = angle_slots(model)
    ca, sa = math.cos(x[ia]), math.sin(x[ia])
    cb, sb = math.cos(x[ib]), math.sin(x[ib])
    cc, sc = math.cos(x[ic]), math.sin(x[ic])
    ks = (k1, k2, k3, k4)
    c = (0.0, 0.5, 0.5, 1.0, 1.0)      # stage times; c[stage + 1]: next stage's step
    for stage in range(4):
        k = ks[stage]
        c1, s1 = shifted_trig(ca, sa, xt[ia] - x[ia])
        c2, s2 = shifted_trig(cb, sb, xt[ib] - x[ib])
        c3, s3 = shifted_trig(cc, sc, xt[ic] - x[ic])
        actuator_rhs(model, act, xt, c1, s1, c2, s2, c3, s3, cmd, P, t + c[stage] * dt, D,
                     ground, k)
        h = c[stage + 1] * dt
        for i in range(n):
            xt[i] = x[i] + h * k[i]
    for i in range(n):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@jitable
def allocate_priority(U1, U2, U3, U4, b, d, L, W, airmode):
    """Squared rotor speeds for (U1..U4) within [0, W] with priorities: roll
    and pitch torques first, then yaw, then collective thrust (as PX4's mixer
    desaturates).  Where the collective is too low for the torques, ``airmode``
    raises it; otherwise the torques are scaled down to what the requested
    collective leaves (torque authority shrinks with thrust).  Returns the four
    squares and whether anything gave way."""
    a1, a2, a3, a4 = U3 / (2.0 * b * L), -U2 / (2.0 * b * L), -U3 / (2.0 * b * L), U2 / (2.0 * b * L)
    y = U4 / (4.0 * d)
    sat = False
    span = max(a1, a2, a3, a4) - min(a1, a2, a3, a4)
    if span > W:          # roll/pitch alone do not fit: scale them, drop yaw
        k = W / span
        a1, a2, a3, a4 = k * a1, k * a2, k * a3, k * a4
        y = 0.0
        sat = True
    # largest share of the yaw demand that fits beside roll/pitch (bisection)
    q1, q2, q3, q4 = a1 - y, a2 + y, a3 - y, a4 + y
    if max(q1, q2, q3, q4) - min(q1, q2, q3, q4) > W:
        lo, hi = 0.0, 1.0
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            ym = mid * y
            if max(a1 - ym, a2 + ym, a3 - ym, a4 + ym) - min(a1 - ym, a2 + ym, a3 - ym, a4 + ym) > W:
                hi = mid
            else:
                lo = mid
        ym = lo * y
        q1, q2, q3, q4 = a1 - ym, a2 + ym, a3 - ym, a4 + ym
        sat = True
    # collective: the closest thrust that keeps every square in [0, W]
    c = U1 / (4.0 * b)
    c_lo = -min(q1, q2, q3, q4)
    c_hi = W - max(q1, q2, q3, q4)
    if c < c_lo and not airmode:
        k = max(c, 0.0) / c_lo           # c_lo > 0 here: some share is negative
        q1, q2, q3, q4 = k * q1, k * q2, k * q3, k * q4
        c = max(c, 0.0)
        sat = True
    elif c < c_lo:
        c, sat = c_lo, True
    elif c > c_hi:
        c, sat = c_hi, True
    return c + q1, c + q2, c + q3, c + q4, sat


@jitable
def command_actuator(act, saturate, alloc, u, P, x, cmd):
    """Controller output U -> actuator command, and whether it saturated.

    ideal: U itself (optionally boxed by 4.24-4.27, with L in the torque
    limits); the rotor slots of ``x`` take the speeds the command implies
    (for Omega and the logs).  rotors: speeds from the inverse mixer clamped to
    [0, w_max] (``clamp``, 4.24-4.27 as rotor limits) or from the priority
    allocation (``priority``)."""
    b, d, L, wmax = P[A_B], P[A_D], P[A_L], P[A_WMAX]
    U1, U2, U3, U4 = u[0], u[1], u[2], u[3]
    sat = False
    if act == ACT_IDEAL:
        if saturate:
            t = b * wmax * wmax
            V1 = min(max(U1, 0.0), 4.0 * t)
            V2 = min(max(U2, -L * t), L * t)
            V3 = min(max(U3, -L * t), L * t)
            V4 = min(max(U4, -2.0 * d * wmax * wmax), 2.0 * d * wmax * wmax)
            sat = V1 != U1 or V2 != U2 or V3 != U3 or V4 != U4
            U1, U2, U3, U4 = V1, V2, V3, V4
        cmd[0], cmd[1], cmd[2], cmd[3] = U1, U2, U3, U4
        s1, s2, s3, s4 = unmix_squared(U1, U2, U3, U4, b, d, L)
        x[W1] = clamped_speed(s1, math.inf)
        x[W1 + 1] = clamped_speed(s2, math.inf)
        x[W1 + 2] = clamped_speed(s3, math.inf)
        x[W1 + 3] = clamped_speed(s4, math.inf)
        return sat
    W = wmax * wmax
    if alloc == ALLOC_PRIORITY or alloc == ALLOC_AIRMODE:
        s1, s2, s3, s4, sat = allocate_priority(U1, U2, U3, U4, b, d, L, W,
                                                alloc == ALLOC_AIRMODE)
    else:
        s1, s2, s3, s4 = unmix_squared(U1, U2, U3, U4, b, d, L)
        sat = (min(s1, s2, s3, s4) < 0.0) or (max(s1, s2, s3, s4) > W)
    cmd[0] = clamped_speed(s1, wmax)
    cmd[1] = clamped_speed(s2, wmax)
    cmd[2] = clamped_speed(s3, wmax)
    cmd[3] = clamped_speed(s4, wmax)
    if P[A_TAU] <= 0.0:
        for i in range(4):
            x[W1 + i] = cmd[i]
    return sat


@jitable
def check_status(obs, x, env):
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return DIVERGED
    if abs(obs[PHI]) > env[E_MAX_TILT] or abs(obs[THETA]) > env[E_MAX_TILT]:
        return LEFT_ENVELOPE
    if max(abs(obs[X]), abs(obs[Y]), abs(obs[Z])) > env[E_MAX_POS]:
        return LEFT_ENVELOPE
    if max(abs(obs[DX]), abs(obs[DY]), abs(obs[DZ])) > env[E_MAX_VEL]:
        return LEFT_ENVELOPE
    return FINISHED


@jitable
def write_row(row, t, obs, x, u, R, act, cmd, P, sat):
    row[0] = t
    row[1], row[2], row[3] = obs[X], obs[Y], obs[Z]
    row[4], row[5], row[6] = obs[PHI], obs[THETA], obs[PSI]
    row[7], row[8], row[9] = obs[DX], obs[DY], obs[DZ]
    row[10], row[11], row[12] = obs[DPHI], obs[DTHETA], obs[DPSI]
    for i in range(4):
        row[13 + i] = u[i]
        row[17 + i] = x[W1 + i]
    row[21] = ref_eval(R, REF_X, t)[0]
    row[22] = ref_eval(R, REF_Y, t)[0]
    row[23] = ref_eval(R, REF_Z, t)[0]
    row[24] = u[4 + I_PHI_REF]
    row[25] = u[4 + I_PHI_REF + 2]
    row[26] = ref_eval(R, REF_PSI, t)[0]
    for k in range(6):
        row[27 + k] = u[4 + I_GAMMA + k]
        row[33 + k] = u[4 + I_S + k]
    if act == ACT_IDEAL:
        for i in range(4):
            row[39 + i] = cmd[i]
    else:
        U1, U2, U3, U4, _ = mix(x[W1], x[W1 + 1], x[W1 + 2], x[W1 + 3], P[A_B], P[A_D], P[A_L])
        row[39], row[40], row[41], row[42] = U1, U2, U3, U4
    row[43], row[44] = u[4 + I_AX], u[4 + I_AY]
    row[45] = u[4 + I_MHAT]
    row[46] = 1.0 if sat else 0.0


# the per-vehicle scratch block of simulate_batch: offsets
W_X = 0
W_OBS = W_X + NX
W_MEAS = W_OBS + 12
W_BUF = W_MEAS + 12
W_CS = W_BUF + MAX_DELAY * 12
W_U = W_CS + N_S
W_CMD = W_U + 4 + N_INFO
W_K = W_CMD + 4                  # k1..k4 and the stage state, NX each
N_WORK = W_K + 5 * NX


@njit(cache=True, parallel=True, **JIT_OPTIONS)
def simulate_batch(x0, P, C, R, D, cfg, env, dt, n_steps, ctrl_every, log_every,
                   log, status, n_valid):
    """Simulate ``x0.shape[0]`` vehicles for ``n_steps`` RK4 steps of ``dt``.

    Writes ``log[i, j]`` (row j = step j * log_every) until vehicle i stops,
    ``status[i]`` and ``n_valid[i]`` (rows written, all valid)."""
    n = x0.shape[0]
    n_log = log.shape[1]
    # every vehicle's scratch arrays, owned here for the whole loop, used
    # through borrowed views (no reference counting per helper call)
    work = np.zeros((n, N_WORK))
    for i in prange(n):
        w = borrow(work[i])
        x = w[W_X:W_X + NX]
        obs, meas = w[W_OBS:W_OBS + 12], w[W_MEAS:W_MEAS + 12]
        buf = w[W_BUF:W_BUF + MAX_DELAY * 12].reshape((MAX_DELAY, 12))
        cs, u, cmd = w[W_CS:W_CS + N_S], w[W_U:W_U + 4 + N_INFO], w[W_CMD:W_CMD + 4]
        k1, k2, k3, k4, xt = (w[W_K:W_K + NX], w[W_K + NX:W_K + 2 * NX],
                              w[W_K + 2 * NX:W_K + 3 * NX], w[W_K + 3 * NX:W_K + 4 * NX],
                              w[W_K + 4 * NX:W_K + 5 * NX])
        for j in range(NX):
            x[j] = x0[i, j]
        Pi, Ci, Ri, Di = borrow(P[i]), borrow(C[i]), borrow(R[i]), borrow(D[i])
        envi, logi = borrow(env), borrow(log[i])
        model, act, ground = cfg[i, CFG_MODEL], cfg[i, CFG_ACTUATOR], cfg[i, CFG_GROUND] != 0
        kind, law, sw = cfg[i, CFG_CTRL], cfg[i, CFG_LAW], cfg[i, CFG_SWITCH]
        sat_box, alloc = cfg[i, CFG_SATURATE], cfg[i, CFG_ALLOC]
        dtc = dt * ctrl_every
        st = FINISHED
        rows = 0
        k_ctrl = 0
        sat = False
        for step in range(n_steps + 1):
            t = step * dt
            observe_into(model, x, obs)
            st = check_status(obs, x, envi)
            if st != FINISHED:
                break
            if step % ctrl_every == 0:
                Om = -x[W1] + x[W1 + 1] - x[W1 + 2] + x[W1 + 3]
                sense(obs, Ci, cs, buf, k_ctrl, meas)
                control_update(kind, t, dtc, meas, Om, Ri, Ci, law, sw, cs, u)
                sat = command_actuator(act, sat_box, alloc, u, Pi, x, cmd)
                cs[S_SAT] = 1.0 if sat else 0.0
                k_ctrl += 1
            if log_every > 0 and step % log_every == 0:
                if rows < n_log:
                    write_row(logi[rows], t, obs, x, u, Ri, act, cmd, Pi, sat)
                rows += 1
            if step == n_steps:
                break
            rk4_step(model, act, x, cmd, Pi, t, dt, Di, ground, k1, k2, k3, k4, xt)
        status[i] = st
        n_valid[i] = rows

