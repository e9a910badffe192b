"""What the controller measures: the true observation, delayed by a whole
number of control periods and with seeded Gaussian noise.

Noise comes from a Park-Miller generator (x <- 48271 x mod 2^31 - 1) and the
Box-Muller transform: integer arithmetic that is exact both in numba and in
plain Python, so the compiled kernel and the reference draw the same numbers
from the same seed.
"""

from __future__ import annotations

import math

from ..control.layout import C_DELAY, C_NOISE, C_SEED, MAX_DELAY, S_RNG
from ..jit import jitable

_M = 2147483647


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
def sense(obs, C, cs, buf, k_ctrl, meas):
    """``meas`` = obs delayed by C[C_DELAY] control periods, plus noise of std
    C[C_NOISE:+4] (angle, rate, position, velocity) on the thesis-order slots."""
    delay = int(C[C_DELAY])
    if delay == 0:
        for i in range(12):
            meas[i] = obs[i]
    else:
        slot = k_ctrl % MAX_DELAY
        for i in range(12):
            buf[slot, i] = obs[i]
        src = (k_ctrl - delay if k_ctrl >= delay else 0) % MAX_DELAY
        for i in range(12):
            meas[i] = buf[src, i]
    if C[C_NOISE] + C[C_NOISE + 1] + C[C_NOISE + 2] + C[C_NOISE + 3] <= 0.0:
        return
    state = cs[S_RNG]
    if state == 0.0:
        state = 1.0 + float((int(C[C_SEED]) * 7919 + 12345) % (_M - 2))
    for i in range(0, 12, 2):
        state, n1, n2 = normal_pair(state)
        # slots i (angle or position) and i + 1 (its rate)
        lo = C_NOISE if i < 6 else C_NOISE + 2
        meas[i] += C[lo] * n1
        meas[i + 1] += C[lo + 1] * n2
    cs[S_RNG] = state
