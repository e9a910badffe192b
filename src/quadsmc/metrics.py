"""Performance metrics for one run's time series, one channel at a time.

All functions take ``t`` (1-D, strictly increasing sample times, at least two
samples) and per-sample arrays of the same length.  ``ref`` may also be a
scalar, which is broadcast to ``t``'s length.  Only numpy is used.

Step metrics (settling, overshoot, rise time) describe a step from ``y[0]`` to
the final reference value ``ref[-1]``.  Windowed metrics take samples with
``t_from <= t`` (and ``t <= t_to`` where offered) and return ``nan`` when the
window holds no sample.  Integrals use the trapezoid rule over the samples in
the window (no interpolation at the window's edges).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "settling_time",
    "overshoot",
    "rise_time",
    "steady_state_error",
    "max_abs_error",
    "rmse",
    "iae",
    "itae",
    "control_effort",
    "chattering_index",
    "channel_metrics",
]


# --------------------------------------------------------------------------- #
# validation helpers
# --------------------------------------------------------------------------- #
def _time(t) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"t must be 1-D, got shape {t.shape}")
    if t.size < 2:
        raise ValueError(f"t must have at least 2 samples, got {t.size}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t must be finite")
    if not np.all(np.diff(t) > 0):
        raise ValueError("t must be strictly increasing")
    return t


def _series(name: str, x, n: int, scalar_ok: bool) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim == 0 and scalar_ok:
        return np.full(n, float(x))
    if x.ndim != 1 or x.size != n:
        raise ValueError(
            f"{name} must be a 1-D array of length {n} (same as t), got shape {x.shape}"
        )
    return x


def _prep(t, y, ref):
    t = _time(t)
    y = _series("y", y, t.size, scalar_ok=False)
    ref = _series("ref", ref, t.size, scalar_ok=True)
    return t, y, ref


def _window(t: np.ndarray, t_from: float, t_to: float | None) -> np.ndarray:
    mask = t >= t_from
    if t_to is not None:
        mask &= t <= t_to
    return mask


# --------------------------------------------------------------------------- #
# step-response metrics
# --------------------------------------------------------------------------- #
def settling_time(t, y, ref, band: float = 0.02, scale: float | None = None) -> float:
    """First sample time after which ``|y - ref| <= band*scale`` holds to the end.

    ``scale`` defaults to the step amplitude ``|ref[-1] - y[0]|`` (1.0 if that
    is 0).  Returns ``t[0]`` if in band throughout, ``math.inf`` if the last
    sample is outside the band.  No interpolation between samples.
    """
    t, y, ref = _prep(t, y, ref)
    if band < 0:
        raise ValueError(f"band must be >= 0, got {band}")
    if scale is None:
        scale = abs(ref[-1] - y[0])
        if scale == 0 or not math.isfinite(scale):
            scale = 1.0
    elif not scale > 0:
        raise ValueError(f"scale must be > 0, got {scale}")
    inside = np.abs(y - ref) <= band * scale  # NaN counts as outside
    if not inside[-1]:
        return math.inf
    outside = np.flatnonzero(~inside)
    if outside.size == 0:
        return float(t[0])
    return float(t[outside[-1] + 1])


def overshoot(t, y, ref) -> float:
    """Percent overshoot of the step ``y[0] -> r = ref[-1]``; 0.0 if ``r == y[0]``."""
    t, y, ref = _prep(t, y, ref)
    r = ref[-1]
    d = r - y[0]
    if d == 0:
        return 0.0
    peak = np.max((y - r) * np.sign(d))
    return float(100.0 * np.maximum(peak, 0.0) / abs(d))


def _first_crossing(t: np.ndarray, p: np.ndarray, level: float) -> float:
    """Interpolated time at which normalised progress ``p`` first reaches ``level``."""
    hit = np.flatnonzero(p >= level)
    if hit.size == 0:
        return math.inf
    k = hit[0]
    if k == 0:
        return float(t[0])
    p0, p1 = p[k - 1], p[k]
    return float(t[k - 1] + (level - p0) / (p1 - p0) * (t[k] - t[k - 1]))


def rise_time(t, y, ref, lo: float = 0.1, hi: float = 0.9) -> float:
    """Time from first reaching ``lo`` to first reaching ``hi`` of the step
    ``y[0] -> ref[-1]`` (linear interpolation between samples).

    ``math.inf`` if ``hi`` is never reached; ``nan`` for a zero step.
    """
    t, y, ref = _prep(t, y, ref)
    if not 0.0 <= lo < hi:
        raise ValueError(f"need 0 <= lo < hi, got lo={lo}, hi={hi}")
    d = ref[-1] - y[0]
    if d == 0:
        return math.nan
    p = (y - y[0]) / d
    t_hi = _first_crossing(t, p, hi)
    if math.isinf(t_hi):
        return math.inf
    return t_hi - _first_crossing(t, p, lo)


# --------------------------------------------------------------------------- #
# error metrics
# --------------------------------------------------------------------------- #
def steady_state_error(t, y, ref, window: float = 1.0) -> float:
    """``|mean(ref - y)|`` over samples with ``t >= t[-1] - window``."""
    t, y, ref = _prep(t, y, ref)
    if window < 0:
        raise ValueError(f"window must be >= 0, got {window}")
    m = t >= t[-1] - window
    return float(abs(np.mean(ref[m] - y[m])))


def max_abs_error(t, y, ref, t_from: float = 0.0, t_to: float | None = None) -> float:
    """Max ``|ref - y|`` over ``t_from <= t <= t_to`` (``t_to=None``: to the end)."""
    t, y, ref = _prep(t, y, ref)
    m = _window(t, t_from, t_to)
    if not m.any():
        return math.nan
    return float(np.max(np.abs(ref[m] - y[m])))


def rmse(t, y, ref, t_from: float = 0.0) -> float:
    """Root-mean-square of ``ref - y`` over samples with ``t >= t_from``."""
    t, y, ref = _prep(t, y, ref)
    m = _window(t, t_from, None)
    if not m.any():
        return math.nan
    return float(np.sqrt(np.mean((ref[m] - y[m]) ** 2)))


def iae(t, y, ref, t_from: float = 0.0) -> float:
    """Trapezoid integral of ``|ref - y| dt`` over ``t >= t_from``."""
    t, y, ref = _prep(t, y, ref)
    m = _window(t, t_from, None)
    if not m.any():
        return math.nan
    return float(np.trapezoid(np.abs(ref[m] - y[m]), t[m]))


def itae(t, y, ref, t_from: float = 0.0) -> float:
    """Trapezoid integral of ``(t - t[0]) * |ref - y| dt`` over ``t >= t_from``."""
    t, y, ref = _prep(t, y, ref)
    m = _window(t, t_from, None)
    if not m.any():
        return math.nan
    return float(np.trapezoid((t[m] - t[0]) * np.abs(ref[m] - y[m]), t[m]))


# --------------------------------------------------------------------------- #
# control-signal metrics
# --------------------------------------------------------------------------- #
def control_effort(t, u, t_from: float = 0.0) -> float:
    """Trapezoid integral of ``u**2 dt`` over ``t >= t_from``."""
    t = _time(t)
    u = _series("u", u, t.size, scalar_ok=True)
    m = _window(t, t_from, None)
    if not m.any():
        return math.nan
    return float(np.trapezoid(u[m] ** 2, t[m]))


def chattering_index(t, u, t_from: float = 0.0, t_to: float | None = None) -> float:
    """Total variation of ``u`` per second over ``t_from <= t <= t_to``:
    ``sum |u[k+1] - u[k]|`` divided by the window's duration.

    ``nan`` if the window holds fewer than two samples.
    """
    t = _time(t)
    u = _series("u", u, t.size, scalar_ok=True)
    m = _window(t, t_from, t_to)
    tw, uw = t[m], u[m]
    if tw.size < 2:
        return math.nan
    return float(np.sum(np.abs(np.diff(uw))) / (tw[-1] - tw[0]))


# --------------------------------------------------------------------------- #
# bundle
# --------------------------------------------------------------------------- #
def channel_metrics(t, y, ref, u=None, band: float = 0.02, t_from: float = 0.0) -> dict[str, float]:
    """All metrics of one channel as a dict.

    Keys: settling_time, overshoot, rise_time, steady_state_error,
    max_abs_error, rmse, iae, itae (``t_from`` applies to the last four), and
    with ``u``: effort, chattering (both from ``t_from``).
    """
    t, y, ref = _prep(t, y, ref)
    out = {
        "settling_time": settling_time(t, y, ref, band=band),
        "overshoot": overshoot(t, y, ref),
        "rise_time": rise_time(t, y, ref),
        "steady_state_error": steady_state_error(t, y, ref),
        "max_abs_error": max_abs_error(t, y, ref, t_from=t_from),
        "rmse": rmse(t, y, ref, t_from=t_from),
        "iae": iae(t, y, ref, t_from=t_from),
        "itae": itae(t, y, ref, t_from=t_from),
    }
    if u is not None:
        out["effort"] = control_effort(t, u, t_from=t_from)
        out["chattering"] = chattering_index(t, u, t_from=t_from)
    return out


# --------------------------------------------------------------------------- #
# a whole flight
# --------------------------------------------------------------------------- #
#: channel -> (signal column, reference column, control column or None)
FLIGHT_CHANNELS = {
    "x": ("x", "x_ref", None), "y": ("y", "y_ref", None), "z": ("z", "z_ref", "U1"),
    "phi": ("phi", "phi_ref", "U2"), "theta": ("theta", "theta_ref", "U3"),
    "psi": ("psi", "psi_ref", "U4"),
}


STEP_METRICS = ("settling_time", "overshoot", "rise_time")


def is_step_channel(ref) -> bool:
    """A channel whose reference is constant over the flight is a step
    channel; one whose reference moves is a tracking channel."""
    ref = np.asarray(ref, dtype=float)
    return bool(ref.size == 0 or np.all(ref == ref[0]))


def channel_kinds(df) -> dict[str, str]:
    """``{channel: "step" | "tracking"}`` from the logged references."""
    return {ch: "step" if is_step_channel(df[rcol].to_numpy()) else "tracking"
            for ch, (_, rcol, _) in FLIGHT_CHANNELS.items()}


def flight_metrics(df, band: float = 0.02, t_from: float = 1.0) -> dict[str, dict[str, float]]:
    """:func:`channel_metrics` of every channel of a trajectory table.

    Step metrics (settling time, overshoot, rise time) only on step channels
    (a constant reference, :func:`is_step_channel`); on tracking channels they
    are ``nan`` (null in JSON): a step response of a moving reference means
    nothing.  The settling band of a step is ``band`` times the step (z) or
    ``band`` in metres or radians (scale 1) on x, y and the angles.  Error
    metrics use the window ``t >= t_from``."""
    t = df["t"].to_numpy()
    out: dict[str, dict[str, float]] = {}
    if len(t) < 2:
        return out
    for ch, (col, rcol, ucol) in FLIGHT_CHANNELS.items():
        y, ref = df[col].to_numpy(), df[rcol].to_numpy()
        u = df[ucol].to_numpy() if ucol else None
        m = channel_metrics(t, y, ref, u=u, band=band, t_from=t_from)
        if not is_step_channel(ref):
            m.update(dict.fromkeys(STEP_METRICS, math.nan))
        elif ch != "z":
            m["settling_time"] = settling_time(t, y, ref, band=band, scale=1.0)
        out[ch] = m
    return out
