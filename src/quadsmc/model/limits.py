"""Physical limits of a manoeuvre on an airframe, computed from its rotor
limits (docs/claims-config.md, "What limits C3").

The fastest rest-to-rest climb: rotors cannot pull down, so the vertical
deceleration is at most g (all rotors stopped).  With first-order motors
(tau) the time-optimal command is bang-bang (Pontryagin, for a thrust that
is monotone in the commanded speed): every rotor at ``w_max`` from rest until
a switch time, then at the floor speed (``floor`` times hover thrust; 0:
rotors off) until the apex.  The switch time that puts the apex at the
target height is found by root finding; the climb's 2 % band is entered
where the height first reaches ``(1 - band) * height``.
"""

from __future__ import annotations

import math

from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ..params import Airframe


def _climb(af: Airframe, tau: float, w_floor: float, t_switch: float, m: float):
    b, g, w_max = af.b, af.g, af.w_max

    def rhs(t, y):
        w, z, v = y
        wc = w_max if t < t_switch else w_floor
        acc = 4.0 * b * w * w / m - g
        if z <= 0.0 and v <= 0.0 and acc < 0.0:     # on the ground
            acc = 0.0
        return [(wc - w) / tau, v, acc]

    def apex(t, y):
        return y[2] if t > t_switch else 1.0
    apex.terminal, apex.direction = True, -1
    return solve_ivp(rhs, (0.0, 30.0), [0.0, 0.0, 0.0], events=apex, max_step=1e-3,
                     rtol=1e-9, atol=1e-12, dense_output=True)


def climb_bound(af: Airframe, tau: float, floor: float = 0.0, height: float = 1.0,
                band: float = 0.02, m: float | None = None) -> dict:
    """The fastest climb by ``height`` [m] from rest on the ground to an apex.

    Parameters
    ----------
    af : Airframe
        The airframe (b, g, w_max; its mass unless ``m`` is given).
    tau : float
        Motor time constant [s] (first-order lag of the rotor speeds).
    floor : float
        Thrust kept during the coast, as a fraction of hover thrust (0: rotors
        off; attitude and yaw authority need some).
    height, band : float
        Target height [m] and the settling band (fraction of ``height``).
    m : float, optional
        Mass [kg] (default the airframe's).

    Returns
    -------
    dict
        ``t_switch_s`` (end of the full-thrust phase), ``apex_s`` (time of
        the apex at ``height``), ``band_entry_s`` (first time at
        ``(1 - band) height``: no controller's 2 % settling time can be
        shorter), ``peak_thrust_N``.
    """
    m = af.m if m is None else m
    w_floor = math.sqrt(max(floor, 0.0) * m * af.g / (4.0 * af.b))

    def miss(ts):
        ev = _climb(af, tau, w_floor, ts, m).y_events[0]
        return (ev[0][1] if len(ev) else 0.0) - height     # no apex: never left the ground
    ts = brentq(miss, 1e-4, 0.2, xtol=1e-9)
    sol = _climb(af, tau, w_floor, ts, m)
    t_apex = float(sol.t_events[0][0])
    entry = brentq(lambda t: sol.sol(t)[1] - (1.0 - band) * height, ts, t_apex, xtol=1e-9)
    w_peak = float(sol.sol(ts)[0])
    return {"t_switch_s": ts, "apex_s": t_apex, "band_entry_s": float(entry),
            "peak_thrust_N": 4.0 * af.b * w_peak * w_peak}
