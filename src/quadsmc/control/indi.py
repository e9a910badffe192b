"""Incremental nonlinear dynamic inversion on the attitude loop ("indi").

After Sieberling, Chu & Mulder (2010), "Robust flight control using
incremental nonlinear dynamic inversion and angular acceleration prediction"
(JGCD 33(6)), and Smeur, Chu & de Croon (2016), "Adaptive incremental
nonlinear dynamic inversion for attitude control of micro air vehicles"
(JGCD 39(3)).  Rotational dynamics J dOmega/dt = tau + f(state, disturbance):
instead of modelling f, INDI measures its effect.  With the body angular
acceleration a0 and the torque tau0 acting at the same instant,

    tau_cmd = tau0 + J (nu - a0)                         (the increment J (nu - a0))

makes dOmega/dt follow the virtual control nu whatever f is, as long as f
changes slowly compared with the loop.  No integrator: a constant
disturbance torque is in a0 and is cancelled.

What this controller does at each update k (period h = dtc):

1. Body rates from the measured Euler angles and Euler-angle rates (the
   observation of thesis order (3.34)): the inverse of (3.22),
   :func:`quadsmc.model.dynamics.body_rates` (ZYX: p = phi' - s_theta psi',
   q = c_phi theta' + s_phi c_theta psi', r = -s_phi theta' + c_phi c_theta psi').
2. Angular acceleration estimate: the difference (Omega_k - Omega_{k-1}) / h,
   the mean acceleration over the last period, through a second-order
   low-pass filter H (natural frequency ``lpf_wn``, damping ``lpf_zeta``;
   :func:`lowpass`).
3. Actuator model, driven by the controller's own previous command (held
   over the period, as the kernel holds it), giving the *mean* torque over
   the last period, the same interval as the differenced rate; that mean
   goes through the same filter H, so that the torque estimate tau0 and the
   acceleration estimate a0 carry the same filter delay (synchronisation,
   Smeur et al. 2016).  ``actuator_model = "rotors"`` (physical mode): the
   previous (U1..U4) through the believed ``allocation`` (the actuator's
   :func:`~quadsmc.sim.actuator.allocate_priority` or the clamped inverse
   mixer, believed b, d, L, w_max) gives four rotor-speed commands; each
   modelled rotor follows its command with a first-order lag of time
   constant ``motor_tau`` (default: the believed airframe's, 20 ms), solved
   exactly over the period (:func:`rotor_mean_square`); the mixer (3.32) of
   the mean squared speeds is the mean torque.  So the model never believes
   a torque the rotors cannot give (rotor limits, airmode priorities) and it
   has the w^2 nonlinearity of spin-up and spin-down.  ``actuator_model =
   "torque"`` (ideal mode, whose actuator applies U at once): each torque a
   first-order lag of its own command (:func:`motor_mean`; ``motor_tau``
   defaults to 0 there: the command itself).
4. Virtual control: an attitude PD on the filtered attitude reference (the
   command-filtered roll/pitch of the outer loop, the reference's yaw)
   gives the desired Euler-angle accelerations

       eta''_d = eta''_r + kd (eta'_r - eta') + kp (eta_r - eta)       eta = phi, theta, psi

   and nu = eta''_d (``virtual_control = "euler"``, the default: W ~ I, as
   :mod:`.pd` does), or nu = W(eta) eta''_d + W'(eta, eta') eta', the exact
   body acceleration of that Euler motion (``"body"``, :func:`body_accel`).
   The exact map asks the yaw torque for r' = -s_phi theta''_d + ... (a
   pitch manoeuvre at a roll angle), which the weak drag-torque yaw buys
   with a large rotor-speed spread: under airmode that raises the
   collective, and a light vehicle (physical-mass m0.3) climbs away; "euler"
   flies it (docs/controllers.md, section indi).  Then
   tau_cmd = tau0 + J (nu - a0), J = diag(Ixx, Iyy, Izz) believed.  With
   ``incremental = false`` the increment is dropped: tau_cmd = J nu, the
   attitude PD of :mod:`.pd` (with "euler", the same law): a constant
   disturbance d then leaves the attitude error d / kp.

The outer loop is the one of :mod:`.pd`: position PD -> collective thrust and
desired roll/pitch (:func:`~.outer_loop.thrust_and_attitude`) -> second-order
command filter (:func:`~.outer_loop.filter_accel`,
:func:`~.outer_loop.filter_advance`).  The collective thrust is NOT
incremental: U1 = m_hat (g + a_z) / (c_phi c_theta) with the believed mass
(4.21), so a wrong mass leaves a z offset g (m / m_hat - 1) / kp_z, as in
:mod:`.pd`.  ``sat`` and ``dhat`` are not used: the rotor model already
knows what the rotors gave, and the actuator's ``sat`` flag also reports a
collective that airmode moved with every torque applied
(docs/controllers.md, section indi).

Why the filtered, modelled torque and not the commanded one: with a motor
lag A(s) and a perfect model, tau_cmd = tau0 + J (nu - a0) with
tau0 = H A tau_cmd and a0 = H (A tau_cmd / J + d) gives tau_cmd = J (nu - H d):
the loop from nu to the acceleration is A alone (no filter lag), and the
disturbance is rejected as (1 - A H) d.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ..jit import Layout, jitable
from ..model.dynamics import body_rates
from ..model.rotors import clamped_speed, unmix_squared
from ..params import (
    A_B,
    A_D,
    A_G,
    A_IXX,
    A_IYY,
    A_IZZ,
    A_L,
    A_M,
    A_WMAX,
    N_AIRFRAME,
    Airframe,
)
from ..reference import REF_PSI, REF_X, REF_Y, REF_Z, ref_eval
from ..sim.actuator import ALLOC_AIRMODE, ALLOC_CODES, ALLOC_PRIORITY, allocate_priority
from ..state import (
    CH_PHI,
    CH_PSI,
    CH_THETA,
    CH_X,
    CH_Y,
    CH_Z,
    CHANNELS,
    DPHI,
    DPSI,
    DTHETA,
    DX,
    DY,
    DZ,
    PHI,
    PSI,
    THETA,
    X,
    Y,
    Z,
)
from .base import (N_OUT, OUT_PHI_REF, OUT_THETA_REF, ControllerSpec,
                   FilteredTiltParams, critical_gains)
from .outer_loop import filter_accel, filter_advance, thrust_and_attitude

# --- layouts ------------------------------------------------------------------------

AXES = ("p", "q", "r")

PARAMS = Layout(
    ("airframe", N_AIRFRAME),      # what the controller believes (params.Airframe order)
    ("kp", CHANNELS),              # proportional gains [1/s^2]
    ("kd", CHANNELS),              # derivative gains [1/s]
    ("filter_wn", 1),              # command filter natural frequency [rad/s]
    ("filter_zeta", 1),            # command filter damping [-]
    ("lpf_wn", 1),                 # INDI low-pass natural frequency [rad/s]
    ("lpf_zeta", 1),               # INDI low-pass damping [-]
    ("motor_tau", 1),              # motor time constant the controller believes [s]
    ("incremental", 1),            # 1: tau0 + J (nu - a0); 0: J nu
    ("nu_body", 1),                # 1: nu = W eta''_d + W' eta'; 0: nu = eta''_d
    ("rotor_model", 1),            # 1: actuator model on rotor speeds; 0: on torques
    ("allocation", 1),             # the allocation the rotor model believes (ALLOC_CODES)
    ("tilt_max", 1),               # desired roll/pitch limit [rad]
    ("thrust_tilt", 1),            # 1: keep the tilt within the thrust available
)
(C_KP, C_KD, C_FILT_WN, C_FILT_ZETA, C_LPF_WN, C_LPF_ZETA, C_MOTOR_TAU, C_INCR,
 C_NU_BODY, C_ROTORS, C_ALLOC, C_TILT_MAX, C_THRUST_TILT) = PARAMS.starts(
    "kp", "kd", "filter_wn", "filter_zeta", "lpf_wn", "lpf_zeta", "motor_tau",
    "incremental", "nu_body", "rotor_model", "allocation", "tilt_max", "thrust_tilt")

STATE = Layout(
    ("filt", ("phi", "dphi", "theta", "dtheta")),   # command filter (phi_r, dphi_r, ...)
    ("rate", AXES),                                 # body rates at the last update [rad/s]
    # actuator model: rotor speeds w1..w4 [rad/s] (rotor model) or torques
    # U2..U4 [N m] (torque model, slots 0..2) at the last update, and the
    # command held since then (rotor-speed commands, or the torques)
    ("act", 4),
    ("act_cmd", 4),
    ("lpf_a", ("p", "dp", "q", "dq", "r", "dr")),   # low-pass state of the differenced rates
    ("lpf_t", ("p", "dp", "q", "dq", "r", "dr")),   # low-pass state of the modelled torques
    ("started", 1),                                 # 0 before the first update
)
S_FILT, S_RATE, S_ACT, S_ACT_CMD, S_LPF_A, S_LPF_T, S_STARTED = STATE.starts(
    "filt", "rate", "act", "act_cmd", "lpf_a", "lpf_t", "started")

INFO = Layout(
    ("alpha_hat", AXES),   # filtered body angular acceleration estimate a0 [rad/s^2]
    ("tau_hat", AXES),     # filtered modelled torque tau0 [N m]
    ("dtau", AXES),        # the increment J (nu - a0) [N m]
    ("ax_cmd", 1), ("ay_cmd", 1), ("az_cmd", 1),    # outer loop's demand [m/s^2]
)
I_ALPHA, I_TAU, I_DTAU, I_AX, I_AY, I_AZ = INFO.starts(
    "alpha_hat", "tau_hat", "dtau", "ax_cmd", "ay_cmd", "az_cmd")

# --- parameters ---------------------------------------------------------------------


#: gain presets (per channel, order of state.CHANNELS)
PRESETS: dict[str, dict[str, dict[str, float]]] = {
    # With a synchronised, correct actuator model the loop from the virtual
    # control nu to the angular acceleration is the motor lag alone (module
    # docstring), the plant the pd controller's attitude PD sees without its
    # unmodelled terms: the same critically damped bandwidths (attitude
    # 16 rad/s, yaw 8, z 3, x/y 2 rad/s; the reasoning of pd's preset), so
    # that pd and indi differ only in the increment.
    "indi-critical": critical_gains({"phi": 16.0, "theta": 16.0, "psi": 8.0,
                                "z": 3.0, "x": 2.0, "y": 2.0}),
}


class INDIParams(FilteredTiltParams):
    """INDI attitude loop under the cascaded position PD: a gain preset with
    per-channel overrides, the angular-acceleration filter, the actuator model
    the controller believes, the command filter and the tilt limits."""

    PRESETS: ClassVar[dict[str, dict[str, dict[str, float]]]] = PRESETS
    name: Literal["indi"] = "indi"
    gains: Literal["indi-critical"] = Field("indi-critical", description="gain preset")
    lpf_wn: float = Field(50.0, gt=0, le=1000.0, allow_inf_nan=False,
                          description="natural frequency (cutoff) of the second-order "
                                      "low-pass on the angular acceleration and the modelled "
                                      "torque [rad/s]")
    lpf_zeta: float = Field(0.7, gt=0, le=5.0, allow_inf_nan=False,
                            description="damping of that low-pass [-]")
    virtual_control: Literal["euler", "body"] = Field(
        "euler", description="nu: the PD's Euler-angle accelerations as body accelerations "
                             "(euler, W ~ I as pd) or mapped by the kinematics (body: "
                             "W eta'' + W' eta') [-]")
    actuator_model: Literal["rotors", "torque"] = Field(
        "rotors", description="what the actuator model lags: the four rotor speeds behind "
                              "the believed allocation (rotors), or each torque (torque; "
                              "the ideal mode default) [-]")
    allocation: Literal["airmode", "priority", "clamp"] = Field(
        "airmode", description="the actuator allocation the rotor model believes "
                               "([actuator] allocation; the physical scenarios fly airmode) [-]")
    motor_tau: float | None = Field(None, ge=0, le=1.0, allow_inf_nan=False,
                                    description="motor time constant the actuator model "
                                                "uses [s] (default: the believed airframe's "
                                                "motor_tau; 0 in ideal mode)")
    incremental: bool = Field(True, description="add the increment: tau0 + J (nu - a0); "
                                                "false: J nu (no disturbance rejection)")


def pack(p: INDIParams, model: Airframe) -> np.ndarray:
    """The parameter vector (``PARAMS``) of an INDI controller.

    Parameters
    ----------
    p : INDIParams
        The validated parameters.
    model : quadsmc.params.Airframe
        The airframe the controller believes: inertia J of the increment, mass
        of U1, rotor constants (b, d, L, w_max) of the rotor model,
        ``motor_tau`` of the actuator model unless ``p.motor_tau`` is given.

    Returns
    -------
    ndarray (PARAMS.size,)
    """
    C = np.zeros(PARAMS.size)
    C[PARAMS.slice("airframe")] = model.to_array()
    C[PARAMS.slice("kp")] = p.gain_vector("kp")
    C[PARAMS.slice("kd")] = p.gain_vector("kd")
    C[C_FILT_WN], C[C_FILT_ZETA] = p.filter_wn, p.filter_zeta
    C[C_LPF_WN], C[C_LPF_ZETA] = p.lpf_wn, p.lpf_zeta
    C[C_MOTOR_TAU] = model.motor_tau if p.motor_tau is None else p.motor_tau
    C[C_INCR] = float(p.incremental)
    C[C_NU_BODY] = 1.0 if p.virtual_control == "body" else 0.0
    C[C_ROTORS] = 1.0 if p.actuator_model == "rotors" else 0.0
    C[C_ALLOC] = float(ALLOC_CODES[p.allocation])
    C[C_TILT_MAX], C[C_THRUST_TILT] = p.tilt_max, float(p.thrust_tilt)
    return C


# --- jitable helpers ----------------------------------------------------------------

@jitable
def body_accel(phi, theta, dphi, dtheta, dpsi, ddphi, ddtheta, ddpsi):
    """Body angular acceleration (p', q', r') [rad/s^2] of the Euler-angle
    motion (angles, rates, accelerations): the time derivative of
    :func:`quadsmc.model.dynamics.body_rates`, W eta'' + W' eta'."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    dp = ddphi - sth * ddpsi - cth * dtheta * dpsi
    dq = (cphi * ddtheta + sphi * cth * ddpsi
          - sphi * dphi * dtheta + cphi * cth * dphi * dpsi - sphi * sth * dtheta * dpsi)
    dr = (-sphi * ddtheta + cphi * cth * ddpsi
          - cphi * dphi * dtheta - sphi * cth * dphi * dpsi - cphi * sth * dtheta * dpsi)
    return dp, dq, dr


@jitable
def lowpass(z, k, u, wn, zeta, h):
    """One period of the second-order low-pass x'' = wn^2 (u - x) - 2 zeta wn x'
    with the input ``u`` held (the command filter's discretisation), state
    (x, x') in ``z[k], z[k + 1]`` advanced in place; returns the new x."""
    x, dx = z[k], z[k + 1]
    x, dx = filter_advance(x, dx, filter_accel(wn, zeta, u, x, dx), h)
    z[k], z[k + 1] = x, dx
    return x


@jitable
def motor_mean(a, u, tau, h):
    """The first-order motor lag a' = (u - a) / tau over one period h with the
    command u held, solved exactly: (mean of a over the period, a at its end).
    tau = 0: the command acts at once (ideal actuator)."""
    if tau <= 0.0:
        return u, u
    e = math.exp(-h / tau)
    return u + (a - u) * (tau / h) * (1.0 - e), u + (a - u) * e


@jitable
def rotor_mean_square(w, wc, tau, h):
    """A rotor speed w following its command wc with the first-order lag
    w' = (wc - w) / tau over one period h, solved exactly: (the mean of w^2
    over the period, w at its end).  tau = 0: the command at once."""
    if tau <= 0.0:
        return wc * wc, wc
    e = math.exp(-h / tau)
    dw = w - wc
    c1 = (tau / h) * (1.0 - e)
    c2 = (0.5 * tau / h) * (1.0 - e * e)
    return wc * wc + 2.0 * wc * dw * c1 + dw * dw * c2, wc + dw * e


@jitable
def rotor_commands(U1, U2, U3, U4, b, d, L, w_max, alloc):
    """The four rotor-speed commands [rad/s] the actuator makes of (U1..U4)
    with allocation code ``alloc`` (:mod:`quadsmc.sim.actuator`), for the
    given rotor constants."""
    W = w_max * w_max
    if alloc == ALLOC_PRIORITY or alloc == ALLOC_AIRMODE:
        s1, s2, s3, s4, _ = allocate_priority(U1, U2, U3, U4, b, d, L, W,
                                              alloc == ALLOC_AIRMODE)
    else:
        s1, s2, s3, s4 = unmix_squared(U1, U2, U3, U4, b, d, L)
    return (clamped_speed(s1, w_max), clamped_speed(s2, w_max), clamped_speed(s3, w_max),
            clamped_speed(s4, w_max))


@jitable
def pd_term(C, k, e, de):
    """kd_k de + kp_k e of channel ``k``."""
    return C[C_KD + k] * de + C[C_KP + k] * e


# --- the step -----------------------------------------------------------------------

@jitable
def step(t, dtc, meas, Om, dhat, sat, R, C, cs, out):
    """One INDI update (the contract of :func:`quadsmc.control.base.step_signature`).

    Writes U1..U4, the filtered roll/pitch references and the info slots into
    ``out``; advances the command filter, the actuator model and the two
    low-pass filters in ``cs``.
    """
    info = out[N_OUT:]
    xr, dxr, ddxr = ref_eval(R, REF_X, t)
    yr, dyr, ddyr = ref_eval(R, REF_Y, t)
    zr, dzr, ddzr = ref_eval(R, REF_Z, t)
    psr, dpsr, ddpsr = ref_eval(R, REF_PSI, t)
    phi, theta, psi = meas[PHI], meas[THETA], meas[PSI]
    dphi, dtheta, dpsi = meas[DPHI], meas[DTHETA], meas[DPSI]
    # outer loop: desired world accelerations, thrust and attitude
    ax = ddxr + pd_term(C, CH_X, xr - meas[X], dxr - meas[DX])
    ay = ddyr + pd_term(C, CH_Y, yr - meas[Y], dyr - meas[DY])
    az = ddzr + pd_term(C, CH_Z, zr - meas[Z], dzr - meas[DZ])
    U1, phi_d, theta_d, az, _, _ = thrust_and_attitude(
        ax, ay, az, phi, theta, psi, C[A_M], C[A_G], C[C_TILT_MAX], C[C_THRUST_TILT],
        C[A_B], C[A_WMAX])
    p, q, r = body_rates(phi, theta, dphi, dtheta, dpsi)
    if cs[S_STARTED] == 0.0:
        # command filter at the first desired attitude, at rest; no rate
        # history (first difference zero); motors at rest, no command yet
        cs[S_FILT], cs[S_FILT + 1] = phi_d, 0.0
        cs[S_FILT + 2], cs[S_FILT + 3] = theta_d, 0.0
        cs[S_RATE], cs[S_RATE + 1], cs[S_RATE + 2] = p, q, r
        for i in range(4):
            cs[S_ACT + i] = 0.0
            cs[S_ACT_CMD + i] = 0.0
        for i in range(6):
            cs[S_LPF_A + i] = 0.0
            cs[S_LPF_T + i] = 0.0
        cs[S_STARTED] = 1.0
    wl, zl = C[C_LPF_WN], C[C_LPF_ZETA]
    # angular acceleration: mean over the last period, low-passed
    a_p = lowpass(cs, S_LPF_A, (p - cs[S_RATE]) / dtc, wl, zl, dtc)
    a_q = lowpass(cs, S_LPF_A + 2, (q - cs[S_RATE + 1]) / dtc, wl, zl, dtc)
    a_r = lowpass(cs, S_LPF_A + 4, (r - cs[S_RATE + 2]) / dtc, wl, zl, dtc)
    # actuator model over the same period (the held last command), the same filter
    tau_m = C[C_MOTOR_TAU]
    rotors = C[C_ROTORS] > 0.0
    b, dd, L = C[A_B], C[A_D], C[A_L]
    if rotors:
        q1, cs[S_ACT] = rotor_mean_square(cs[S_ACT], cs[S_ACT_CMD], tau_m, dtc)
        q2, cs[S_ACT + 1] = rotor_mean_square(cs[S_ACT + 1], cs[S_ACT_CMD + 1], tau_m, dtc)
        q3, cs[S_ACT + 2] = rotor_mean_square(cs[S_ACT + 2], cs[S_ACT_CMD + 2], tau_m, dtc)
        q4, cs[S_ACT + 3] = rotor_mean_square(cs[S_ACT + 3], cs[S_ACT_CMD + 3], tau_m, dtc)
        m_p, m_q, m_r = b * L * (q4 - q2), b * L * (q1 - q3), dd * (-q1 + q2 - q3 + q4)
    else:
        m_p, cs[S_ACT] = motor_mean(cs[S_ACT], cs[S_ACT_CMD], tau_m, dtc)
        m_q, cs[S_ACT + 1] = motor_mean(cs[S_ACT + 1], cs[S_ACT_CMD + 1], tau_m, dtc)
        m_r, cs[S_ACT + 2] = motor_mean(cs[S_ACT + 2], cs[S_ACT_CMD + 2], tau_m, dtc)
    t_p = lowpass(cs, S_LPF_T, m_p, wl, zl, dtc)
    t_q = lowpass(cs, S_LPF_T + 2, m_q, wl, zl, dtc)
    t_r = lowpass(cs, S_LPF_T + 4, m_r, wl, zl, dtc)
    # command filter of the desired roll/pitch
    wn, zeta = C[C_FILT_WN], C[C_FILT_ZETA]
    phr, dphr = cs[S_FILT], cs[S_FILT + 1]
    thr, dthr = cs[S_FILT + 2], cs[S_FILT + 3]
    ddphr = filter_accel(wn, zeta, phi_d, phr, dphr)
    ddthr = filter_accel(wn, zeta, theta_d, thr, dthr)
    # virtual control: desired Euler accelerations -> body accelerations
    ddphi_d = ddphr + pd_term(C, CH_PHI, phr - phi, dphr - dphi)
    ddtheta_d = ddthr + pd_term(C, CH_THETA, thr - theta, dthr - dtheta)
    ddpsi_d = ddpsr + pd_term(C, CH_PSI, psr - psi, dpsr - dpsi)
    if C[C_NU_BODY] > 0.0:
        nu_p, nu_q, nu_r = body_accel(phi, theta, dphi, dtheta, dpsi,
                                      ddphi_d, ddtheta_d, ddpsi_d)
    else:
        nu_p, nu_q, nu_r = ddphi_d, ddtheta_d, ddpsi_d
    Jx, Jy, Jz = C[A_IXX], C[A_IYY], C[A_IZZ]
    d_p, d_q, d_r = Jx * (nu_p - a_p), Jy * (nu_q - a_q), Jz * (nu_r - a_r)
    if C[C_INCR] > 0.0:
        U2, U3, U4 = t_p + d_p, t_q + d_q, t_r + d_r
    else:
        U2, U3, U4 = Jx * nu_p, Jy * nu_q, Jz * nu_r
    # what drives the actuator model over the next period
    if rotors:
        c1, c2, c3, c4 = rotor_commands(U1, U2, U3, U4, b, dd, L, C[A_WMAX], C[C_ALLOC])
    else:
        c1, c2, c3, c4 = U2, U3, U4, 0.0
    out[0], out[1], out[2], out[3] = U1, U2, U3, U4
    out[OUT_PHI_REF], out[OUT_THETA_REF] = phr, thr
    info[I_ALPHA], info[I_ALPHA + 1], info[I_ALPHA + 2] = a_p, a_q, a_r
    info[I_TAU], info[I_TAU + 1], info[I_TAU + 2] = t_p, t_q, t_r
    info[I_DTAU], info[I_DTAU + 1], info[I_DTAU + 2] = d_p, d_q, d_r
    info[I_AX], info[I_AY], info[I_AZ] = ax, ay, az
    cs[S_ACT_CMD], cs[S_ACT_CMD + 1], cs[S_ACT_CMD + 2], cs[S_ACT_CMD + 3] = c1, c2, c3, c4
    cs[S_RATE], cs[S_RATE + 1], cs[S_RATE + 2] = p, q, r
    cs[S_FILT], cs[S_FILT + 1] = filter_advance(phr, dphr, ddphr, dtc)
    cs[S_FILT + 2], cs[S_FILT + 3] = filter_advance(thr, dthr, ddthr, dtc)


SPEC = ControllerSpec(
    name="indi", description="INDI attitude loop (Smeur et al. 2016): position PD -> thrust "
                             "and attitude -> tau0 + J (nu - a0), synchronised filters",
    params_model=INDIParams, params=PARAMS, state=STATE, info=INFO, pack=pack, step=step,
    tunable=("kp.att", "kd.att", "kp.psi", "kd.psi", "kp.z", "kd.z", "kp.xy", "kd.xy"),
    presets={"gains": "indi-critical (critically damped, the bandwidths of pd-critical)"},
    # physical: rotors cannot pull down (thrust and tilt limits, as pd); the
    # rotor model's lag is the airframe's motor_tau (the default).  ideal:
    # the ideal actuator applies U at once, unbounded (no rotors, no motors),
    # so the model is the torque command itself
    mode_defaults={"physical": {"thrust_tilt": True},
                   "ideal": {"actuator_model": "torque", "motor_tau": 0.0}})
