"""Honest flight statuses: what the kernel says, and what the trajectory shows.

The kernel ends a flight ``finished``, ``diverged`` (a non-finite state) or
``left-envelope`` (tilt, position or speed beyond ``[envelope]``).  A flight
the kernel calls ``finished`` may still be a failure; :func:`flight_status`
judges the logged trajectory and returns one of:

``finished``
    flew the whole duration and passed every check below;
``diverged``, ``left-envelope``
    the kernel's verdict (kept as it is);
``grounded``
    never left the ground: ground contact on (physical mode), the reference
    asks for more than :data:`LIFT_HEIGHT` of altitude, and ``z`` never rose
    above :data:`LIFT_HEIGHT` (0.05 m);
``saturated``
    held a rotor at its limit most of the time: in more than
    :data:`SATURATED_FRACTION` (50 %) of the samples of the metrics window the
    actuator command was clipped (the log's ``saturated`` flag) or a rotor
    speed was within 0.1 % of ``w_max`` (rotor actuator);
``off-track``
    ended far from the reference: the position error ``|p - p_ref|`` at the
    last sample exceeds ``envelope.max_tracking_error`` (default 3 m).

The checks run in this order (the first that applies names the status) and
only on flights that reach the metrics window (``t_end >= metrics.t_from``):
a shorter flight (a smoke test) keeps the kernel's status.
"""

from __future__ import annotations

import numpy as np

#: statuses, the kernel's first
KERNEL_STATUSES = ("finished", "diverged", "left-envelope")
STATUSES = KERNEL_STATUSES + ("grounded", "saturated", "off-track")
FAILED = tuple(s for s in STATUSES if s != "finished")

LIFT_HEIGHT = 0.05          # m: a flight that never rises above this never left the ground
SATURATED_FRACTION = 0.5    # of the window's samples with a rotor at its limit
W_LIMIT_REL = 1e-3          # a rotor within this fraction of w_max is at its limit

MEANING = {
    "finished": "flew the whole duration and passed the checks",
    "diverged": "the state became non-finite (the kernel stopped it)",
    "left-envelope": "tilt, position or speed beyond [envelope] (the kernel stopped it)",
    "grounded": f"never rose above {LIFT_HEIGHT} m although the reference asks for more "
                f"(ground contact)",
    "saturated": f"a rotor at its limit in more than {SATURATED_FRACTION:.0%} of the metrics "
                 f"window's samples",
    "off-track": "last position error above envelope.max_tracking_error",
}


def _col(data, name: str):
    return data[name].to_numpy(dtype=float) if name in data else None


def _rows_of(data) -> dict[str, np.ndarray]:
    """One flight's table as the block of one row the ``*_rows`` functions take."""
    return {c: data[c].to_numpy(dtype=float)[None, :] for c in data.columns}


def _w_max(airframe):
    return None if airframe is None else np.array([float(airframe.w_max)])


def limit_fraction_rows(t, series, scenario, w_max=None) -> np.ndarray:
    """:func:`limit_fraction` of a block of flights that share their sample
    times ``t`` (n,) and ``scenario``: ``series`` maps log columns to (k, n)
    arrays, ``w_max`` (k,) is each flight's rotor limit (``None``: not
    checked).  Returns (k,) fractions."""
    t = np.asarray(t, dtype=float)
    k = len(next(iter(series.values())))
    lo = int(np.searchsorted(t, scenario.metrics.t_from, side="left"))
    if lo == t.size:
        return np.full(k, np.nan)
    at_limit = np.zeros((k, t.size), dtype=bool)
    if (sat := series.get("saturated")) is not None:
        at_limit |= np.nan_to_num(sat) != 0
    if w_max is not None and scenario.setting("actuator") == "rotors":
        limit = (np.asarray(w_max, dtype=float) * (1.0 - W_LIMIT_REL))[:, None]
        for c in ("w1", "w2", "w3", "w4"):
            if (w := series.get(c)) is not None:
                at_limit |= w >= limit
    return at_limit[:, lo:].mean(axis=1)


def limit_fraction(data, scenario, airframe=None) -> float:
    """The fraction of the metrics window's samples (``t >= metrics.t_from``)
    with an actuator at its limit: the log's ``saturated`` flag set, or (rotor
    actuator, ``airframe`` given) a rotor speed within :data:`W_LIMIT_REL` of
    ``w_max``.  ``nan`` when the window holds no sample.  The ``saturated``
    status is this fraction above :data:`SATURATED_FRACTION`."""
    t = _col(data, "t")
    if t is None or len(t) == 0:
        return float("nan")
    return float(limit_fraction_rows(t, _rows_of(data), scenario,
                                     _w_max(airframe))[0])


def flight_status_rows(kernel_status, t, series, scenario, w_max=None) -> list[str]:
    """:func:`flight_status` of a block of flights that share their sample
    times ``t`` (n,) and ``scenario``.

    Parameters
    ----------
    kernel_status : sequence of str
        The kernel's status of each of the k flights.
    t : (n,) array_like
        The sample times.
    series : mapping of str to (k, n) array
        The log columns, one flight a row (a column that is absent is not
        judged, as in :func:`flight_status`).
    scenario : Scenario
        Their scenario (its ground and actuator settings, metrics window and
        envelope).
    w_max : (k,) array_like, optional
        Each flight's rotor limit; ``None``: rotor speeds are not checked.
    """
    out = list(kernel_status)
    t = np.asarray(t, dtype=float)
    judged = np.array([s == "finished" for s in out])
    if t.size == 0 or t[-1] < scenario.metrics.t_from or not judged.any():
        return out                     # nothing to judge, or too short to judge
    verdict = np.full(len(out), "", dtype=object)
    z, z_ref = series.get("z"), series.get("z_ref")
    if scenario.setting("ground") and z is not None and z_ref is not None:
        grounded = (np.nanmax(z_ref, axis=1) > LIFT_HEIGHT) & (np.nanmax(z, axis=1) <= LIFT_HEIGHT)
        verdict[grounded] = "grounded"
    saturated = limit_fraction_rows(t, series, scenario, w_max) > SATURATED_FRACTION  # nan: no
    verdict[saturated & (verdict == "")] = "saturated"
    pos = [series.get(c) for c in ("x", "y", "z", "x_ref", "y_ref", "z_ref")]
    if all(p is not None for p in pos):
        err2 = 0.0
        for y, r in zip(pos[:3], pos[3:]):
            err2 = err2 + (y[:, -1] - r[:, -1]) ** 2
        off = ~(np.sqrt(err2) <= scenario.envelope.max_tracking_error)
        verdict[off & (verdict == "")] = "off-track"
    return [v or "finished" if j else s for s, v, j in zip(out, verdict, judged)]


def flight_status(kernel_status: str, data, scenario, airframe=None) -> str:
    """The status of one flight from the kernel's status, its logged
    trajectory ``data`` (a DataFrame with the columns of
    :data:`quadsmc.sim.layout.COMMON_COLUMNS`, then the controller's), its scenario and (optionally) its
    plant airframe (for ``w_max``).  A sweep judges a whole chunk at once
    (:func:`flight_status_rows`, the same arithmetic)."""
    if kernel_status != "finished":
        return kernel_status
    t = _col(data, "t")
    if t is None or len(t) == 0:
        return kernel_status
    return flight_status_rows([kernel_status], t, _rows_of(data), scenario,
                              _w_max(airframe))[0]
