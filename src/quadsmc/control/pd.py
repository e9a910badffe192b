"""Cascaded PD controller ("pd"): the worked example of docs/adding-a-controller.md.

Outer loop, per world axis i in (x, y, z), desired acceleration

    a_i = ddr_i + kd_i (dr_i - di) + kp_i (r_i - i),

then collective thrust U1 and desired roll/pitch from
:func:`~.outer_loop.thrust_and_attitude`, a second-order command filter
(:func:`~.outer_loop.filter_accel`, :func:`~.outer_loop.filter_advance`) that
gives the attitude loop its reference rates and accelerations, and attitude PD
through the inertia:

    U2 = Ixx (ddphi_r   + kd_phi   (dphi_r   - dphi)   + kp_phi   (phi_r   - phi))
    U3 = Iyy (ddtheta_r + kd_theta (dtheta_r - dtheta) + kp_theta (theta_r - theta))
    U4 = Izz (ddpsi_r   + kd_psi   (dpsi_r   - dpsi)   + kp_psi   (psi_r   - psi))

No gyroscopic or Coriolis feed-forward (the f terms that the sliding-mode
family cancels): the PD loop treats them as a disturbance.  No integral
action: a constant disturbance or a wrong mass leaves a steady error.  The
estimator's ``dhat`` is not used.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ..jit import Layout, jitable
from ..params import A_B, A_G, A_IXX, A_IYY, A_IZZ, A_M, A_WMAX, N_AIRFRAME, Airframe
from ..reference import REF_PSI, REF_X, REF_Y, REF_Z, ref_eval
from ..state import (CH_PHI, CH_PSI, CH_THETA, CH_X, CH_Y, CH_Z, CHANNELS, DPHI, DPSI,
                     DTHETA, DX, DY, DZ, PHI, PSI, THETA, X, Y, Z)
from .base import (N_OUT, OUT_PHI_REF, OUT_THETA_REF, ControllerSpec,
                   FilteredTiltParams, critical_gains)
from .outer_loop import filter_accel, filter_advance, thrust_and_attitude

# --- layouts: declared once, offsets derived by name -------------------------------

PARAMS = Layout(
    ("airframe", N_AIRFRAME),      # what the controller believes (params.Airframe order)
    ("kp", CHANNELS),              # proportional gains [1/s^2]
    ("kd", CHANNELS),              # derivative gains [1/s]
    ("filter_wn", 1),              # command filter natural frequency [rad/s]
    ("filter_zeta", 1),            # command filter damping [-]
    ("tilt_max", 1),               # desired roll/pitch limit [rad]
    ("thrust_tilt", 1),            # 1: keep the tilt within the thrust available
)
C_KP, C_KD, C_FILT_WN, C_FILT_ZETA, C_TILT_MAX, C_THRUST_TILT = PARAMS.starts(
    "kp", "kd", "filter_wn", "filter_zeta", "tilt_max", "thrust_tilt")

STATE = Layout(
    ("filt", ("phi", "dphi", "theta", "dtheta")),   # command filter (phi_r, dphi_r, ...)
    ("started", 1),                                 # 0 before the first update
)
S_FILT, S_STARTED = STATE.starts("filt", "started")

INFO = Layout(("ax_cmd", 1), ("ay_cmd", 1), ("az_cmd", 1))   # outer loop's demand [m/s^2]
I_AX, I_AY, I_AZ = INFO.starts("ax_cmd", "ay_cmd", "az_cmd")

# --- parameters ---------------------------------------------------------------------


#: gain presets (per channel, order of state.CHANNELS)
PRESETS: dict[str, dict[str, dict[str, float]]] = {
    # Critically damped loops (kp = wn^2, kd = 2 wn), bandwidths chosen for a
    # 500 Hz loop with 20 ms motors: roll/pitch wn = 16 rad/s puts the
    # open-loop crossover near 33 rad/s, where the motor lag (atan(0.02 * 33)
    # = 33 deg) and the hold and one-period delay (about 6 deg) still leave
    # ~35 deg of phase margin; yaw (weak drag-torque authority) 8 rad/s; the
    # position loop, which must sit well below the attitude loop and the 30
    # rad/s command filter, 2 rad/s horizontally and 3 rad/s in z.
    "pd-critical": critical_gains({"phi": 16.0, "theta": 16.0, "psi": 8.0,
                              "z": 3.0, "x": 2.0, "y": 2.0}),
}



class PDParams(FilteredTiltParams):
    """Cascaded PD: a gain preset plus per-channel overrides, the airframe the
    controller believes, the command filter and the tilt limits."""

    PRESETS: ClassVar[dict[str, dict[str, dict[str, float]]]] = PRESETS
    name: Literal["pd"] = "pd"
    gains: Literal["pd-critical"] = Field("pd-critical", description="gain preset")


def pack(p: PDParams, model: Airframe) -> np.ndarray:
    """The parameter vector (``PARAMS``) of a PD controller.

    Parameters
    ----------
    p : PDParams
        The validated parameters.
    model : quadsmc.params.Airframe
        The airframe the controller believes (its inertia scales U2..U4, its
        mass U1).

    Returns
    -------
    ndarray (PARAMS.size,)
    """
    C = np.zeros(PARAMS.size)
    C[PARAMS.slice("airframe")] = model.to_array()
    C[PARAMS.slice("kp")] = p.gain_vector("kp")
    C[PARAMS.slice("kd")] = p.gain_vector("kd")
    C[C_FILT_WN], C[C_FILT_ZETA] = p.filter_wn, p.filter_zeta
    C[C_TILT_MAX], C[C_THRUST_TILT] = p.tilt_max, float(p.thrust_tilt)
    return C


# --- the step -----------------------------------------------------------------------

@jitable
def pd_term(C, k, e, de):
    """kd_k de + kp_k e of channel ``k``."""
    return C[C_KD + k] * de + C[C_KP + k] * e


@jitable
def step(t, dtc, meas, Om, dhat, sat, R, C, cs, out):
    """One PD update (the contract of :func:`quadsmc.control.base.step_signature`).

    Writes U1..U4, the filtered roll/pitch references and the info slots
    (desired accelerations) into ``out``; advances the command filter in ``cs``.
    """
    info = out[N_OUT:]
    xr, dxr, ddxr = ref_eval(R, REF_X, t)
    yr, dyr, ddyr = ref_eval(R, REF_Y, t)
    zr, dzr, ddzr = ref_eval(R, REF_Z, t)
    psr, dpsr, ddpsr = ref_eval(R, REF_PSI, t)
    phi, theta, psi = meas[PHI], meas[THETA], meas[PSI]
    # outer loop: desired world accelerations
    ax = ddxr + pd_term(C, CH_X, xr - meas[X], dxr - meas[DX])
    ay = ddyr + pd_term(C, CH_Y, yr - meas[Y], dyr - meas[DY])
    az = ddzr + pd_term(C, CH_Z, zr - meas[Z], dzr - meas[DZ])
    U1, phi_d, theta_d, az, _, _ = thrust_and_attitude(
        ax, ay, az, phi, theta, psi, C[A_M], C[A_G], C[C_TILT_MAX], C[C_THRUST_TILT],
        C[A_B], C[A_WMAX])
    # command filter: starts at the first desired attitude, at rest
    if cs[S_STARTED] == 0.0:
        cs[S_FILT], cs[S_FILT + 1] = phi_d, 0.0
        cs[S_FILT + 2], cs[S_FILT + 3] = theta_d, 0.0
        cs[S_STARTED] = 1.0
    wn, zeta = C[C_FILT_WN], C[C_FILT_ZETA]
    phr, dphr = cs[S_FILT], cs[S_FILT + 1]
    thr, dthr = cs[S_FILT + 2], cs[S_FILT + 3]
    ddphr = filter_accel(wn, zeta, phi_d, phr, dphr)
    ddthr = filter_accel(wn, zeta, theta_d, thr, dthr)
    # attitude PD through the inertia (no gyroscopic feed-forward)
    U2 = C[A_IXX] * (ddphr + pd_term(C, CH_PHI, phr - phi, dphr - meas[DPHI]))
    U3 = C[A_IYY] * (ddthr + pd_term(C, CH_THETA, thr - theta, dthr - meas[DTHETA]))
    U4 = C[A_IZZ] * (ddpsr + pd_term(C, CH_PSI, psr - psi, dpsr - meas[DPSI]))
    out[0], out[1], out[2], out[3] = U1, U2, U3, U4
    out[OUT_PHI_REF], out[OUT_THETA_REF] = phr, thr
    info[I_AX], info[I_AY], info[I_AZ] = ax, ay, az
    cs[S_FILT], cs[S_FILT + 1] = filter_advance(phr, dphr, ddphr, dtc)
    cs[S_FILT + 2], cs[S_FILT + 3] = filter_advance(thr, dthr, ddthr, dtc)


SPEC = ControllerSpec(
    name="pd", description="cascaded PD: position PD -> thrust and attitude -> attitude PD "
                           "(docs/adding-a-controller.md)",
    params_model=PDParams, params=PARAMS, state=STATE, info=INFO, pack=pack, step=step,
    # one tuned number per channel group (a bare "kp" would be one number for all six)
    tunable=("kp.att", "kd.att", "kp.psi", "kd.psi", "kp.z", "kd.z", "kp.xy", "kd.xy"),
    presets={"gains": "pd-critical (critically damped)"},
    # rotors cannot pull down: in physical mode bound the vertical demand and
    # cap the tilt to the thrust available, unless the scenario says otherwise
    mode_defaults={"physical": {"thrust_tilt": True}})
