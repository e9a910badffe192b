"""What the controller measures: the true observation, delayed by a whole
number of control periods and with seeded Gaussian noise.

Noise comes from a Park-Miller generator (x <- 48271 x mod 2^31 - 1) and the
Box-Muller transform: integer arithmetic that is exact both in numba and in
plain Python, so the compiled kernel and the reference draw the same numbers
from the same seed.
"""

from __future__ import annotations

import math

from ..jit import Layout, jitable

_M = 2147483647
MAX_DELAY = 32                 # measurement delay buffer [control periods]

#: sensor parameters: noise std (angle [rad], rate [rad/s], position [m],
#: velocity [m/s]), delay [control periods], noise seed
PARAMS = Layout(("noise", ("angle", "rate", "pos", "vel")), ("delay", 1), ("seed", 1))
SP_NOISE, SP_DELAY, SP_SEED = PARAMS.starts("noise", "delay", "seed")
#: sensor state: generator state, control updates so far, the delay buffer
STATE = Layout(("rng", 1), ("k", 1), ("buffer", MAX_DELAY * 12))
SS_RNG, SS_K, SS_BUF = STATE.starts("rng", "k", "buffer")


@jitable
def rng_next(state):
    nxt = (48271 * int(state)) % _M
    return float(nxt), nxt / _M


@jitable
def normal_pair(state):
    """Two standard normal numbers and the new generator state."""
    state, u1 = rng_next(state)
    state, u2 = rng_next(state)
    r = math.sqrt(-2.0 * math.log(u1))
    return state, r * math.cos(2.0 * math.pi * u2), r * math.sin(2.0 * math.pi * u2)


@jitable
def sense(obs, S, ss, meas):
    """``meas`` = obs delayed by S[SP_DELAY] control periods, plus noise of
    std S[SP_NOISE:+4] (angle, rate, position, velocity) on the thesis-order
    slots; advances the sensor state ``ss`` (one call per control update)."""
    delay = int(S[SP_DELAY])
    k_ctrl = int(ss[SS_K])
    ss[SS_K] = k_ctrl + 1
    if delay == 0:
        for i in range(12):
            meas[i] = obs[i]
    else:
        slot = SS_BUF + (k_ctrl % MAX_DELAY) * 12
        for i in range(12):
            ss[slot + i] = obs[i]
        src = SS_BUF + ((k_ctrl - delay if k_ctrl >= delay else 0) % MAX_DELAY) * 12
        for i in range(12):
            meas[i] = ss[src + i]
    if S[SP_NOISE] + S[SP_NOISE + 1] + S[SP_NOISE + 2] + S[SP_NOISE + 3] <= 0.0:
        return
    state = ss[SS_RNG]
    if state == 0.0:
        state = 1.0 + float((int(S[SP_SEED]) * 7919 + 12345) % (_M - 2))
    for i in range(0, 12, 2):
        state, n1, n2 = normal_pair(state)
        # slots i (angle or position) and i + 1 (its rate)
        lo = SP_NOISE if i < 6 else SP_NOISE + 2
        meas[i] += S[lo] * n1
        meas[i + 1] += S[lo + 1] * n2
    ss[SS_RNG] = state
