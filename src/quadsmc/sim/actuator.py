"""The actuator: controller output U -> what acts on the plant.

ideal: U itself (optionally boxed by 4.24-4.27); rotors: rotor speed
commands from an allocation (its parameter: the ``allocation`` code of the
kernel configuration), clamped to [0, w_max], reaching the rotors through a
first-order motor lag (the motor speeds are plant state).  The actuator
reports whether it could apply the command (the ``sat`` flag passed to the
controller at the next update).
"""

from __future__ import annotations

import math

from ..jit import Layout, jitable
from ..model.rotors import clamped_speed, mix, unmix_squared
from ..params import A_B, A_D, A_L, A_TAU, A_WMAX
from ..state import W1

ACT_IDEAL, ACT_ROTORS = 0, 1
ACTUATOR_CODES = {"ideal": ACT_IDEAL, "rotors": ACT_ROTORS}
# control allocation (rotor actuator)
# clamp: inverse mixer, each rotor clamped (Appendix B); airmode: torques first,
# the collective raised or lowered to fit them (PX4 with airmode); priority:
# torques first at the top, but at the bottom the torques shrink with the
# collective rather than lifting it (PX4 without airmode)
ALLOC_CLAMP, ALLOC_PRIORITY, ALLOC_AIRMODE = 0, 1, 2
ALLOC_CODES = {"clamp": ALLOC_CLAMP, "priority": ALLOC_PRIORITY, "airmode": ALLOC_AIRMODE}

#: what is held between control updates (zero-order hold), per vehicle: the
#: actuator's saturation flag, its command (U or rotor speeds), and the
#: controller's output vector (U1..U4, attitude target, info), which follows
#: (its width is the controller's)
HOLD = Layout(("sat", 1), ("cmd", 4))
H_SAT, H_CMD = HOLD.starts("sat", "cmd")
H_OUT = HOLD.size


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
