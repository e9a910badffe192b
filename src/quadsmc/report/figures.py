"""The thesis's figures (3.4-3.8, 5.1-5.31), one PNG each, from simulation results.

``write_figures(results, out_dir)`` takes ``results[scenario][mode]`` (a list of
:class:`~quadsmc.sim.runner.SimResult`, one per case) and draws every figure
whose scenario is there.  In each figure the ideal-mode curve (the thesis's own
conditions) is solid, the physical-mode curve dash-dotted in a second colour
(in figures of several runs, in its run's colour), the reference dashed black;
the outer loop's desired angles are the references of roll and pitch.  A run
that stopped early says so in its label; when a physical curve blew up, the
y-range is clipped to the ideal curves so those stay readable.

A small table (``SPECS``) drives a handful of plotting helpers.  Figures are
drawn on :class:`matplotlib.figure.Figure` objects (the Agg canvas, no pyplot
state), so nothing stays open after saving.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

DPI = 110
FIGSIZE = (7.0, 4.0)
MODES = ("ideal", "physical")
IDEAL_COLOR, PHYS_COLOR = "C0", "C3"
STYLE = {"ideal": dict(ls="-", lw=1.4), "physical": dict(ls="-.", lw=1.2)}
REF_STYLE = dict(color="black", ls="--", lw=1.0)
CLIP_RATIO = 3.0   # clip when the physical curves widen the y-range more than this

UNITS = {"x": "m", "y": "m", "z": "m", "phi": "rad", "theta": "rad", "psi": "rad",
         "U1": "N", "U2": "N m", "U3": "N m", "U4": "N m",
         "ax_cmd": "m/s$^2$", "ay_cmd": "m/s$^2$"}
SYMBOL = {"x": "x", "y": "y", "z": "z", "phi": r"$\phi$", "theta": r"$\theta$",
          "psi": r"$\psi$", "U1": "$U_1$", "U2": "$U_2$", "U3": "$U_3$", "U4": "$U_4$",
          "ax_cmd": r"$U_x = \ddot x_d$", "ay_cmd": r"$U_y = \ddot y_d$"}
REF_NAME = {"phi": r"desired $\phi$ (outer loop)", "theta": r"desired $\theta$ (outer loop)"}
U_COLS = ("U1", "U2", "U3", "U4")
ATT_COLS = ("phi", "theta", "psi")
POS_COLS = ("x", "y", "z")
WIND_CASES = ("wind+1.8", "wind-1.8")
MASS_CASES = ("m0.1", "m0.5", "m1", "m3", "m5", "m7")


@dataclass(frozen=True)
class Spec:
    """One figure: thesis id, file stem, caption, what to plot and from where.

    ``kind``: ``panels`` (one subplot per column, no reference), ``track``
    (signal and reference), ``error`` (reference minus signal).  ``series`` are
    ``(scenario, case or None, label)``: ``None`` takes the scenario's first
    result, a label of ``None`` means "the only series" (plain mode labels).
    """

    fid: str
    stem: str
    caption: str
    kind: str
    cols: tuple[str, ...]
    series: tuple[tuple[str, str | None, str | None], ...]
    note: str = ""

    @property
    def file(self) -> str:
        major, minor = self.fid.split(".")
        return f"fig{major}_{int(minor):02d}_{self.stem}.png"


def _one(scen):
    return ((scen, None, None),)


NOM, WIND, MASS = "thesis-nominal", "thesis-wind", "thesis-mass"
_WIND = tuple((WIND, c, c) for c in WIND_CASES)
_MASS = tuple((MASS, c, c) for c in MASS_CASES)
_CMP = ((WIND, "wind+1.8", "ASMC"), ("thesis-smc-wind", "wind+1.8", "SMC"))
_NAMES = {  # file stem, caption of 5.4-5.22, caption of 5.23-5.28
    "x": ("x", "X position", "X position"), "y": ("y", "Y position", "Y position"),
    "z": ("altitude", "Altitude (Z)", "Altitude"),
    "phi": ("roll", "Roll orientation", "Roll angle"),
    "theta": ("pitch", "Pitch orientation", "Pitch angle"),
    "psi": ("yaw", "Yaw orientation", "Yaw angle")}

SPECS: list[Spec] = [
    Spec("3.4", "openloop_throttle_attitude", "Response of nonlinear orientation to throttle "
         "input, $\\Omega_{1..4}$ = 103 rad/s", "panels", ATT_COLS,
         _one("thesis-openloop-throttle")),
    Spec("3.5", "openloop_roll", "Response of nonlinear orientation to roll input, "
         "$\\Omega_2$ = 102.9, $\\Omega_4$ = 103.1 rad/s", "panels", ATT_COLS,
         _one("thesis-openloop-roll")),
    Spec("3.6", "openloop_pitch", "Response of nonlinear angular orientation to pitch input, "
         "$\\Omega_1$ = 102.9, $\\Omega_3$ = 103.1 rad/s", "panels", ATT_COLS,
         _one("thesis-openloop-pitch")),
    Spec("3.7", "openloop_yaw", "Angular orientation to yaw input, $\\Omega_{1,3}$ = 103, "
         "$\\Omega_{2,4}$ = 104 rad/s", "panels", ATT_COLS, _one("thesis-openloop-yaw")),
    Spec("3.8", "openloop_throttle_position", "Response of nonlinear translational position "
         "to throttle input, $\\Omega_{1..4}$ = 103 rad/s", "panels", POS_COLS,
         _one("thesis-openloop-throttle")),
    Spec("5.1", "control_inputs", "Control input signals for attitude and altitude dynamics "
         "without external disturbance", "panels", U_COLS, _one(NOM)),
    Spec("5.2", "x_control", "Control input signal for X position without external "
         "disturbance", "panels", ("ax_cmd",), _one(NOM)),
    Spec("5.3", "y_control", "Control input signal for Y position without external "
         "disturbance", "panels", ("ay_cmd",), _one(NOM)),
]
_CHANNELS = ("x", "y", "z", "phi", "theta", "psi")
for _i, _c in enumerate(_CHANNELS):
    _stem, _cap, _short = _NAMES[_c]
    SPECS += [Spec(f"5.{4 + 2 * _i}", _stem, f"{_cap} tracking performance", "track", (_c,),
                   _one(NOM)),
              Spec(f"5.{5 + 2 * _i}", f"{_stem}_error", f"{_cap} tracking performance error",
                   "error", (_c,), _one(NOM))]
SPECS.append(Spec("5.16", "control_inputs_wind", "Control input signals with external "
                  "disturbance", "panels", U_COLS, _WIND))
for _i, _c in enumerate(_CHANNELS):
    _stem, _cap, _short = _NAMES[_c]
    SPECS += [Spec(f"5.{17 + _i}", f"{_stem}_wind", f"{_cap} tracking performance with "
                   "external disturbance", "track", (_c,), _WIND),
              Spec(f"5.{23 + _i}", f"{_stem}_mass", f"{_short} performance when different "
                   "mass values applied on", "track", (_c,), _MASS)]
SPECS += [
    Spec("5.29", "roll_asmc_vs_smc", "Roll angle performance when external disturbance is "
         "applied on (ASMC vs SMC, wind +1.8)", "track", ("phi",), _CMP),
    Spec("5.30", "pitch_asmc_vs_smc", "Pitch angle performance when external disturbance is "
         "applied on (ASMC vs SMC, wind +1.8)", "track", ("theta",), _CMP),
    Spec("5.31", "yaw_asmc_vs_smc", "Roll angle performance when external disturbance is "
         "applied on (ASMC vs SMC, wind +1.8)", "track", ("psi",), _CMP,
         note="captioned 'Roll' in the thesis; its text describes a sinusoidal "
              "reference, i.e. yaw, plotted here"),
]
del _i, _c, _stem, _cap, _short

SPECS.sort(key=lambda s: tuple(map(int, s.fid.split("."))))
FIGURE_IDS: dict[str, str] = {s.fid: s.file for s in SPECS}
assert len(FIGURE_IDS) == 36


# ------------------------------------------------------------------ data access
def _find(results, scen, mode, case):
    rs = (results.get(scen) or {}).get(mode) or []
    for r in rs:
        if case is None or r.case == case:
            return r if r.data is not None and len(r.data) else None
    return None


def _mass_label(r, case):
    m = (getattr(r, "plant", None) or {}).get("m")
    if m is None:
        hit = re.fullmatch(r"m([0-9.]+)", case or "")
        m = float(hit.group(1)) if hit else None
    return f"m = {m:g} kg" if m is not None else case


def _curves(results, spec):
    """[(label, mode, colour, SimResult)] for the spec's series that have data."""
    out = []
    multi = len(spec.series) > 1
    for i, (scen, case, name) in enumerate(spec.series):
        for mode in MODES:
            r = _find(results, scen, mode, case)
            if r is None:
                continue
            if scen == MASS and name is not None:
                name = _mass_label(r, case)
            label = mode if not multi else (name if mode == "ideal" else f"{name}, {mode}")
            if r.status != "finished":
                label += f" ({r.status}, ends t = {r.t_end:.2f} s)"
            colour = f"C{i}" if multi else (IDEAL_COLOR if mode == "ideal" else PHYS_COLOR)
            out.append((label, mode, colour, r))
    return out


def _available(results, spec):
    """Every scenario the figure needs has at least one run with data."""
    needed = {scen for scen, _, _ in spec.series}
    return needed == {scen for scen, case, _ in spec.series
                      if any(_find(results, scen, m, case) is not None for m in MODES)}


# ------------------------------------------------------------------ drawing
def _finite_range(arrays):
    vals = [a[np.isfinite(a)] for a in arrays]
    vals = [v for v in vals if v.size]
    if not vals:
        return None
    return float(min(v.min() for v in vals)), float(max(v.max() for v in vals))


def _clip(ax, ideal, physical):
    """Clip the y-range to the ideal curves when the physical ones go far beyond."""
    ri, rp = _finite_range(ideal), _finite_range(physical)
    if ri is None or rp is None:
        return False
    lo, hi = ri
    span = (hi - lo) or max(abs(lo), abs(hi))
    if span == 0 or max(hi, rp[1]) - min(lo, rp[0]) <= CLIP_RATIO * span:
        return False
    ax.set_ylim(lo - 0.1 * span, hi + 0.1 * span)
    return True


def _same(a_t, a, b_t, b):
    n = min(len(a), len(b))
    return n == 0 or (np.allclose(a_t[:n], b_t[:n]) and np.allclose(a[:n], b[:n], atol=1e-9,
                                                                      equal_nan=True))


def _draw(ax, curves, col, kind, t_max, multi, outside):
    """One axes: each curve (and for track/error its reference); returns clipped?"""
    ideal, physical = [], []
    ref_col = f"{col}_ref"
    drawn_refs = []                      # (t, ref) already on the axes
    own_ref = False
    for label, mode, colour, r in curves:
        d = r.data
        if col not in d.columns:
            continue
        t = d["t"].to_numpy()
        y = d[col].to_numpy(dtype=float)
        ref = d[ref_col].to_numpy(dtype=float) if ref_col in d.columns else None
        if kind == "error":
            if ref is None:
                continue
            y = ref - y
        ax.plot(t, y, color=colour, label=label, **STYLE[mode])
        if r.status != "finished":
            ax.plot(t[-1:], y[-1:], "x", color=colour, ms=6)
        group = ideal if mode == "ideal" else physical
        group.append(y)
        if kind != "track" or ref is None:
            continue
        if not drawn_refs:
            ax.plot(t, ref, label=REF_NAME.get(col, "reference"), **REF_STYLE)
        elif any(_same(t0, r0, t, ref) for t0, r0 in drawn_refs) or (multi and mode != "ideal"):
            continue
        else:   # a reference of its own (this run's outer loop asks for other angles)
            ax.plot(t, ref, color=colour, ls="--", lw=0.8, alpha=0.8,
                    label="_" if multi else f"{mode}: its reference")
            own_ref = own_ref or multi
        drawn_refs.append((t, ref))
        group.append(ref)
    if own_ref:
        ax.plot([], [], color="grey", ls="--", lw=0.8, label="each run's own reference")
    clipped = _clip(ax, ideal, physical)
    if t_max:
        ax.set_xlim(0.0, t_max)
    sym, unit = SYMBOL.get(col, col), UNITS.get(col, "")
    if kind == "error":
        ax.set_ylabel(f"{sym}$_{{ref}}$ $-$ {sym} [{unit}]")
    else:
        ax.set_ylabel(f"{sym} [{unit}]")
    ax.grid(True, alpha=0.4)
    fs = "x-small" if outside or len(curves) > 4 else "small"
    where = dict(loc="upper left", bbox_to_anchor=(1.01, 1.0)) if outside else dict(loc="best")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=fs, title="(physical clipped)" if clipped else None,
                  title_fontsize=fs, **where)
    return clipped


def _figure(spec, curves):
    n = len(spec.cols)
    multi = len(spec.series) > 1
    outside = len(spec.series) > 2
    size = (FIGSIZE[0] + (3.2 if outside else 0.0), FIGSIZE[1] if n == 1 else 1.0 + 2.1 * n)
    fig = Figure(figsize=size, dpi=DPI)
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    ideal_t = [r.t_end for _, m, _, r in curves if m == "ideal"]
    t_max = max(ideal_t) if ideal_t else max(r.t_end for *_, r in curves)
    for ax, col in zip(axes, spec.cols):
        _draw(ax, curves, col, spec.kind, t_max, multi, outside)
    axes[-1].set_xlabel("t [s]")
    title = f"Figure {spec.fid}: {spec.caption}"
    if spec.note:
        title += f"\n({spec.note})"
    fig.suptitle(title, fontsize="medium" if len(title) < 80 else "small")
    fig.tight_layout()
    return fig


def write_figures(results, out_dir) -> list[Path]:
    """Write one PNG per thesis figure whose data is in ``results``; the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for spec in SPECS:
        if not _available(results, spec):
            continue
        curves = _curves(results, spec)
        if not curves:
            continue
        fig = _figure(spec, curves)
        path = out / spec.file
        fig.savefig(path, dpi=DPI)
        fig.clear()
        written.append(path)
    return written
