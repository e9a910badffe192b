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
    "flight_metrics",
    "flight_metrics_rows",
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


# --------------------------------------------------------------------------- #
# the arithmetic, on rows: t (n,), y and ref (k, n), one flight a row
# --------------------------------------------------------------------------- #
# Every metric is computed here, once, on a block of flights that share their
# sample times (a sweep's chunk, or one flight as a block of one row).  The
# blocks are row-major and every reduction runs along their last axis, which
# numpy sums row by row with the same pairwise summation as a 1-D array: a
# row's figure is bit-identical to the same flight's figure computed alone
# (tests/test_metrics.py, tests/test_sweep.py).
def _span(t: np.ndarray, t_from: float, t_to: float | None = None) -> slice:
    """The samples with ``t_from <= t`` (and ``t <= t_to``): a slice, since
    ``t`` is strictly increasing."""
    lo = int(np.searchsorted(t, t_from, side="left"))
    hi = t.size if t_to is None else int(np.searchsorted(t, t_to, side="right"))
    return slice(lo, max(lo, hi))


def _rows_settling(t, y, ref, band: float, scale: float | None) -> np.ndarray:
    if scale is None:
        s = np.abs(ref[:, -1] - y[:, 0])
        s[(s == 0) | ~np.isfinite(s)] = 1.0
    else:
        s = np.full(y.shape[0], float(scale))
    inside = np.abs(y - ref) <= band * s[:, None]       # NaN counts as outside
    out = np.full(y.shape[0], float(t[0]))
    any_out = ~inside.all(axis=1)
    last_out = y.shape[1] - 1 - np.argmax(~inside[:, ::-1], axis=1)
    settled = any_out & inside[:, -1]
    out[settled] = t[last_out[settled] + 1]
    out[~inside[:, -1]] = math.inf
    return out


def _rows_overshoot(y, ref) -> np.ndarray:
    r = ref[:, -1]
    d = r - y[:, 0]
    peak = np.max((y - r[:, None]) * np.sign(d)[:, None], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        pct = 100.0 * np.maximum(peak, 0.0) / np.abs(d)
    return np.where(d == 0, 0.0, pct)


def _rows_first_crossing(t, p, level: float) -> np.ndarray:
    """Interpolated time at which each row's progress ``p`` first reaches ``level``."""
    hit = p >= level
    k = np.argmax(hit, axis=1)
    rows = np.arange(p.shape[0])
    km = np.maximum(k - 1, 0)
    p0, p1 = p[rows, km], p[rows, k]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = t[km] + (level - p0) / (p1 - p0) * (t[k] - t[km])
    x = np.where(k == 0, t[0], x)
    return np.where(hit[rows, k], x, math.inf)


def _rows_rise_time(t, y, ref, lo: float, hi: float) -> np.ndarray:
    d = ref[:, -1] - y[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):     # zero steps, never reached
        p = (y - y[:, :1]) / d[:, None]
        t_hi = _rows_first_crossing(t, p, hi)
        out = np.where(np.isinf(t_hi), math.inf, t_hi - _rows_first_crossing(t, p, lo))
    return np.where(d == 0, math.nan, out)


def _rows_in(t, rows, t_from: float, t_to: float | None = None, min_samples: int = 1):
    """The window's sample times and ``rows`` over it; ``(None, None)`` when it
    holds fewer than ``min_samples`` samples."""
    w = _span(t, t_from, t_to)
    if w.stop - w.start < min_samples:
        return None, None
    return t[w], rows[:, w]


def _nan_rows(rows) -> np.ndarray:
    return np.full(rows.shape[0], math.nan)


def _rows_steady_state(t, err, window: float) -> np.ndarray:
    """``|mean(err)|`` over ``t >= t[-1] - window`` (never empty)."""
    _, e = _rows_in(t, err, t[-1] - window)
    return np.abs(np.mean(e, axis=1))


def _rows_max(t, abs_err, t_from: float, t_to: float | None = None) -> np.ndarray:
    _, e = _rows_in(t, abs_err, t_from, t_to)
    return _nan_rows(abs_err) if e is None else np.max(e, axis=1)


def _rows_rms(t, err, t_from: float) -> np.ndarray:
    _, e = _rows_in(t, err, t_from)
    return _nan_rows(err) if e is None else np.sqrt(np.mean(e ** 2, axis=1))


def _rows_integral(t, rows, t_from: float, time_weighted: bool = False) -> np.ndarray:
    """Trapezoid integral of ``rows dt`` (``(t - t[0]) rows dt``) over ``t >= t_from``."""
    tw, r = _rows_in(t, rows, t_from)
    if r is None:
        return _nan_rows(rows)
    return np.trapezoid((tw - t[0]) * r if time_weighted else r, tw, axis=1)


def _rows_variation(t, u, t_from: float, t_to: float | None = None) -> np.ndarray:
    """Total variation per second over the window (``nan``: under two samples)."""
    tw, r = _rows_in(t, u, t_from, t_to, min_samples=2)
    if r is None:
        return _nan_rows(u)
    return np.sum(np.abs(np.diff(r, axis=1)), axis=1) / (tw[-1] - tw[0])


def _one(rows_fn, t, *series, **kw) -> float:
    """A row function on one flight: its 1-D series as a block of one row."""
    return float(rows_fn(t, *(s[None, :] for s in series), **kw)[0])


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
    if scale is not None and not scale > 0:
        raise ValueError(f"scale must be > 0, got {scale}")
    return _one(_rows_settling, t, y, ref, band=band, scale=scale)


def overshoot(t, y, ref) -> float:
    """Percent overshoot of the step ``y[0] -> r = ref[-1]``; 0.0 if ``r == y[0]``."""
    t, y, ref = _prep(t, y, ref)
    return float(_rows_overshoot(y[None, :], ref[None, :])[0])


def rise_time(t, y, ref, lo: float = 0.1, hi: float = 0.9) -> float:
    """Time from first reaching ``lo`` to first reaching ``hi`` of the step
    ``y[0] -> ref[-1]`` (linear interpolation between samples).

    ``math.inf`` if ``hi`` is never reached; ``nan`` for a zero step.
    """
    t, y, ref = _prep(t, y, ref)
    if not 0.0 <= lo < hi:
        raise ValueError(f"need 0 <= lo < hi, got lo={lo}, hi={hi}")
    return _one(_rows_rise_time, t, y, ref, lo=lo, hi=hi)


# --------------------------------------------------------------------------- #
# error metrics
# --------------------------------------------------------------------------- #
def steady_state_error(t, y, ref, window: float = 1.0) -> float:
    """``|mean(ref - y)|`` over samples with ``t >= t[-1] - window``."""
    t, y, ref = _prep(t, y, ref)
    if window < 0:
        raise ValueError(f"window must be >= 0, got {window}")
    return _one(_rows_steady_state, t, ref - y, window=window)


def max_abs_error(t, y, ref, t_from: float = 0.0, t_to: float | None = None) -> float:
    """Max ``|ref - y|`` over ``t_from <= t <= t_to`` (``t_to=None``: to the end)."""
    t, y, ref = _prep(t, y, ref)
    return _one(_rows_max, t, np.abs(ref - y), t_from=t_from, t_to=t_to)


def rmse(t, y, ref, t_from: float = 0.0) -> float:
    """Root-mean-square of ``ref - y`` over samples with ``t >= t_from``."""
    t, y, ref = _prep(t, y, ref)
    return _one(_rows_rms, t, ref - y, t_from=t_from)


def iae(t, y, ref, t_from: float = 0.0) -> float:
    """Trapezoid integral of ``|ref - y| dt`` over ``t >= t_from``."""
    t, y, ref = _prep(t, y, ref)
    return _one(_rows_integral, t, np.abs(ref - y), t_from=t_from)


def itae(t, y, ref, t_from: float = 0.0) -> float:
    """Trapezoid integral of ``(t - t[0]) * |ref - y| dt`` over ``t >= t_from``."""
    t, y, ref = _prep(t, y, ref)
    return _one(_rows_integral, t, np.abs(ref - y), t_from=t_from, time_weighted=True)


# --------------------------------------------------------------------------- #
# control-signal metrics
# --------------------------------------------------------------------------- #
def control_effort(t, u, t_from: float = 0.0) -> float:
    """Trapezoid integral of ``u**2 dt`` over ``t >= t_from``."""
    t = _time(t)
    u = _series("u", u, t.size, scalar_ok=True)
    return _one(_rows_integral, t, u ** 2, t_from=t_from)


def chattering_index(t, u, t_from: float = 0.0, t_to: float | None = None) -> float:
    """Total variation of ``u`` per second over ``t_from <= t <= t_to``:
    ``sum |u[k+1] - u[k]|`` divided by the window's duration.

    ``nan`` if the window holds fewer than two samples.
    """
    t = _time(t)
    u = _series("u", u, t.size, scalar_ok=True)
    return _one(_rows_variation, t, u, t_from=t_from, t_to=t_to)


# --------------------------------------------------------------------------- #
# bundle
# --------------------------------------------------------------------------- #
def _rows_channel(t, y, ref, u, band: float, t_from: float,
                  scale: float | None = None) -> dict[str, np.ndarray]:
    """:func:`channel_metrics` of a block of flights, a row each."""
    err = ref - y
    abs_err = np.abs(err)
    out = {
        "settling_time": _rows_settling(t, y, ref, band=band, scale=scale),
        "overshoot": _rows_overshoot(y, ref),
        "rise_time": _rows_rise_time(t, y, ref, lo=0.1, hi=0.9),
        "steady_state_error": _rows_steady_state(t, err, window=1.0),
        "max_abs_error": _rows_max(t, abs_err, t_from),
        "rmse": _rows_rms(t, err, t_from),
        "iae": _rows_integral(t, abs_err, t_from),
        "itae": _rows_integral(t, abs_err, t_from, time_weighted=True),
    }
    if u is not None:
        out["effort"] = _rows_integral(t, u ** 2, t_from)
        out["chattering"] = _rows_variation(t, u, t_from)
    return out


def channel_metrics(t, y, ref, u=None, band: float = 0.02, t_from: float = 0.0) -> dict[str, float]:
    """All metrics of one channel as a dict.

    Keys: settling_time, overshoot, rise_time, steady_state_error,
    max_abs_error, rmse, iae, itae (``t_from`` applies to the last four), and
    with ``u``: effort, chattering (both from ``t_from``).
    """
    t, y, ref = _prep(t, y, ref)
    if band < 0:
        raise ValueError(f"band must be >= 0, got {band}")
    if u is not None:
        u = _series("u", u, t.size, scalar_ok=True)[None, :]
    rows = _rows_channel(t, y[None, :], ref[None, :], u, band=band, t_from=t_from)
    return {k: float(v[0]) for k, v in rows.items()}


# --------------------------------------------------------------------------- #
# a whole flight
# --------------------------------------------------------------------------- #
#: channel -> (signal column, reference column, control column or None)
FLIGHT_CHANNELS = {
    "x": ("x", "x_ref", None), "y": ("y", "y_ref", None), "z": ("z", "z_ref", "U1"),
    "phi": ("phi", "phi_ref", "U2"), "theta": ("theta", "theta_ref", "U3"),
    "psi": ("psi", "psi_ref", "U4"),
}


#: every log column the flight metrics read
FLIGHT_COLUMNS = tuple(sorted({c for spec in FLIGHT_CHANNELS.values() for c in spec if c}))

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


def flight_metrics_rows(t, series, band: float = 0.02,
                       t_from: float = 1.0) -> dict[str, dict[str, np.ndarray]]:
    """:func:`flight_metrics` of a block of flights that share their sample times.

    Parameters
    ----------
    t : (n,) array_like
        The sample times, strictly increasing, at least two.
    series : mapping of str to (k, n) array_like
        Every column of :data:`FLIGHT_CHANNELS` (signal, reference, control),
        one flight a row.
    band, t_from : float
        As in :func:`flight_metrics`.

    Returns
    -------
    dict
        ``{channel: {metric: (k,) array}}``; row ``i`` of every array is
        bit-identical to :func:`flight_metrics` of flight ``i`` alone (the same
        arithmetic: the 1-D metrics are this function on a block of one row).
    """
    t = _time(t)
    if band < 0:
        raise ValueError(f"band must be >= 0, got {band}")
    out: dict[str, dict[str, np.ndarray]] = {}
    for ch, (col, rcol, ucol) in FLIGHT_CHANNELS.items():
        # row-major, so that every row is reduced as a 1-D array would be
        y, ref = (np.ascontiguousarray(series[c], dtype=float) for c in (col, rcol))
        u = np.ascontiguousarray(series[ucol], dtype=float) if ucol else None
        step = np.all(ref == ref[:, :1], axis=1)
        m = _rows_channel(t, y, ref, u, band=band, t_from=t_from,
                          scale=None if ch == "z" else 1.0)
        for k in STEP_METRICS:
            m[k][~step] = math.nan
        out[ch] = m
    return out


def flight_metrics(df, band: float = 0.02, t_from: float = 1.0) -> dict[str, dict[str, float]]:
    """:func:`channel_metrics` of every channel of a trajectory table.

    Step metrics (settling time, overshoot, rise time) only on step channels
    (a constant reference, :func:`is_step_channel`); on tracking channels they
    are ``nan`` (null in JSON): a step response of a moving reference means
    nothing.  The settling band of a step is ``band`` times the step (z) or
    ``band`` in metres or radians (scale 1) on x, y and the angles.  Error
    metrics use the window ``t >= t_from``.  A sweep computes the same figures
    for a whole chunk at once (:func:`flight_metrics_rows`)."""
    t = df["t"].to_numpy()
    if len(t) < 2:
        return {}
    rows = flight_metrics_rows(t, {c: df[c].to_numpy(dtype=float)[None, :] for c in FLIGHT_COLUMNS},
                               band=band, t_from=t_from)
    return {ch: {k: float(v[0]) for k, v in m.items()} for ch, m in rows.items()}
