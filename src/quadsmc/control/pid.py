"""Cascaded PID controller ("pid"), after PX4's multicopter controllers.

The structure is that of PX4's multicopter position, attitude and rate
controllers (PX4 Autopilot User Guide, "Controller Diagrams: Multicopter
Control Architecture", docs.px4.io; the modules ``mc_pos_control``,
``mc_att_control`` and ``mc_rate_control``): four loops, each a P or a PID
whose output is the next loop's set point.

Position P (per world axis i = x, y, z), with the reference velocity as
feed-forward and the set point limited (``vel_max_xy`` on the horizontal
norm, ``vel_max_z`` vertically)::

    v_sp,i = dr_i + kp_i (r_i - i)

Velocity PID, the reference acceleration as feed-forward, D on the measured
velocity (low-passed), integrator I_i clamped and frozen (anti-windup)::

    a_i  = ddr_i + kv_i (v_sp,i - v_i) + I_i - kd_i dv_i/dt
    I_i' = ki_i (v_sp,i - v_i)

Thrust and attitude: the desired roll/pitch from
:func:`~.outer_loop.thrust_and_attitude` (erratum 10: the thrust direction at
the measured yaw, tilt-limited, and with ``thrust_tilt`` within what the
rotors give), the collective thrust U1 = m_hat (g + a_z) / (cos phi cos
theta) of (4.21), a_z bounded below by -0.9 g with ``thrust_tilt``.  With
``tilt_from_g`` (the default) the direction is that of (a_x, a_y, g), as
PX4's position controller takes it ("assume standard gravity for the
attitude"): the vertical demand, which carries the mass error once the z
integrator has taken it, then leaves the horizontal loop's gain alone (with
(a_x, a_y, g + a_z) a vehicle three times heavier than believed flies its
horizontal loop at a sixth of the gain).

Attitude P on the Euler angles, the yaw reference rate as feed-forward, then
the ZYX kinematics from Euler-angle rates to body rates
(:func:`quadsmc.model.dynamics.body_rates`, the inverse of (3.22)) and a rate limit::

    (dphi_sp, dtheta_sp, dpsi_sp) = (kp_phi (phi_d - phi), kp_theta (theta_d - theta),
                                     dpsi_r + kp_psi (psi_r - psi))
    (p_sp, q_sp, r_sp) = W(phi, theta) (dphi_sp, dtheta_sp, dpsi_sp), each limited

PX4's attitude P acts on a quaternion error and gives the tilt priority over
the yaw (Brescianini, Hehn and D'Andrea, 2013, "Nonlinear quadrocopter
attitude control", ETH Zurich technical report); this one is the small-error
Euler-angle counterpart: the same linearisation about hover, the loops of
roll, pitch and yaw decoupled by construction (no tilt priority).

Body-rate PID on the measured rates (from the measured Euler-angle rates by
the same kinematics), D on the measured rate (low-passed), integrator
clamped and frozen while the actuator saturates; torques through the
inertia the controller believes::

    alpha_j = kv_j (w_sp,j - w_j) + I_j - kd_j dw_j/dt        j = p, q, r
    U2, U3, U4 = Ixx alpha_p, Iyy alpha_q, Izz alpha_r

The gains live in four blocks over the channels ``state.CHANNELS`` (phi,
theta, psi, z, x, y): ``kp`` the outer P (attitude or position), ``kv``,
``ki``, ``kd`` the inner PID (body rate p, q, r for phi, theta, psi; velocity
for z, x, y).  No gyroscopic or Coriolis feed-forward and no use of ``dhat``:
the integrators take the constant part of every disturbance.

Textbook property (tests/test_pid_lqr.py): with a constant disturbance the
integrators drive the steady-state error to zero; with ``ki = 0`` a step d on
the z acceleration leaves the offset z - z_r = d / (kp_z kv_z), and one on the
roll acceleration a roll set point phi_d = -d / (kp_phi kv_phi) and a y offset
y_r - y = g tan(-phi_d) / (kp_y kv_y).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from ..jit import Layout, jitable
from ..model.dynamics import body_rates
from ..params import A_B, A_G, A_IXX, A_IYY, A_IZZ, A_M, A_WMAX, N_AIRFRAME, Airframe
from ..reference import REF_PSI, REF_X, REF_Y, REF_Z, ref_eval
from ..state import (CH_PHI, CH_PSI, CH_THETA, CH_X, CH_Y, CH_Z, CHANNELS, DPHI, DPSI,
                     DTHETA, DX, DY, DZ, N_CH, PHI, PSI, THETA, X, Y, Z)
from .base import (N_OUT, OUT_PHI_REF, OUT_THETA_REF, ChannelGains, ControllerSpec,
                   check_channel_gains, preset_vector)
from .outer_loop import thrust_and_attitude

# --- layouts: declared once, offsets derived by name -------------------------------

PARAMS = Layout(
    ("airframe", N_AIRFRAME),      # what the controller believes (params.Airframe order)
    ("kp", CHANNELS),              # outer P: attitude [1/s] (phi..psi), position [1/s] (z..y)
    ("kv", CHANNELS),              # inner P: body rate [1/s], velocity [1/s]
    ("ki", CHANNELS),              # inner I: [1/s^2]
    ("kd", CHANNELS),              # inner D on the measurement: [-]
    ("i_max", CHANNELS),           # integrator clamp [rad/s^2] (phi..psi), [m/s^2] (z..y)
    ("tilt_max", 1),               # desired roll/pitch limit [rad]
    ("thrust_tilt", 1),            # 1: keep the tilt within the thrust available
    ("tilt_from_g", 1),            # 1: desired tilt from (a_x, a_y, g) (PX4)
    ("rate_max", 1),               # body roll/pitch rate set-point limit [rad/s]
    ("yaw_rate_max", 1),           # body yaw rate set-point limit [rad/s]
    ("vel_max_xy", 1),             # horizontal velocity set-point limit [m/s]
    ("vel_max_z", 1),              # vertical velocity set-point limit [m/s]
    ("d_wc", 1),                   # D-term low-pass cut-off [rad/s]
)
(C_KP, C_KV, C_KI, C_KD, C_IMAX, C_TILT_MAX, C_THRUST_TILT, C_TILT_G, C_RATE_MAX,
 C_YAW_RATE_MAX, C_VXY_MAX, C_VZ_MAX, C_DWC) = PARAMS.starts(
    "kp", "kv", "ki", "kd", "i_max", "tilt_max", "thrust_tilt", "tilt_from_g", "rate_max",
    "yaw_rate_max",
    "vel_max_xy", "vel_max_z", "d_wc")

STATE = Layout(
    ("integ", CHANNELS),   # inner-loop integrators I (rate p, q, r; velocity z, x, y)
    ("prev", CHANNELS),    # the inner loop's previous measurement (p, q, r, vz, vx, vy)
    ("dfilt", CHANNELS),   # its low-passed derivative (for the D terms)
    ("started", 1),        # 0 before the first update
)
S_INTEG, S_PREV, S_DFILT, S_STARTED = STATE.starts("integ", "prev", "dfilt", "started")

INFO = Layout(
    ("p_ref", 1), ("q_ref", 1), ("r_ref", 1),         # body-rate set point [rad/s]
    ("ax_cmd", 1), ("ay_cmd", 1), ("az_cmd", 1),      # velocity loop's demand [m/s^2]
    ("integ", CHANNELS),                              # the integrators I
)
I_P, I_Q, I_R, I_AX, I_AY, I_AZ, I_INTEG = INFO.starts(
    "p_ref", "q_ref", "r_ref", "ax_cmd", "ay_cmd", "az_cmd", "integ")

# --- parameters ---------------------------------------------------------------------

#: gain presets (per channel, order of state.CHANNELS)
PRESETS: dict[str, dict[str, dict[str, float]]] = {
    # Loop by loop from the inside out, each crossover a few times below the
    # one it wraps (linear analysis about hover with the 20 ms motor lag and
    # the 500 Hz hold, python-control margins at the plant input):
    # * roll/pitch rate: kv = 40 1/s, crossover 36 rad/s with the D term,
    #   65 deg phase margin against the motor lag (atan(0.02 * 36) = 36 deg);
    #   the D term kd = 0.4 (zero at kv/kd = 100 rad/s) returns ~20 deg of
    #   that lag; ki = 150 puts the PI corner at 3.75 rad/s (6 deg at
    #   crossover).  PX4's defaults (MC_ROLLRATE_P/I/D, normalised torque)
    #   have like ratios: I/P ~ 1.3-4 rad/s, D/P ~ 0.01-0.02 s.
    # * roll/pitch angle: kp = 10 1/s, a quarter of the rate loop: attitude
    #   crossover 11 rad/s (68 deg), closed attitude bandwidth ~20 rad/s (PX4's
    #   MC_ROLL_P = 6.5 is for larger, slower frames); both loops together
    #   keep 50 deg at the plant input.
    # * yaw: drag-torque authority is weak (U4 <= 2 d w_max^2 = 1.3 N m):
    #   rate kv = 20 (crossover 19 rad/s, 62 deg), ki = 40, no D (PX4's
    #   MC_YAWRATE_D = 0), angle kp = 6 (6.6 rad/s); the yaw reference rate is
    #   fed forward.
    # * horizontal: the velocity loop sees the closed attitude loop as its
    #   actuator: kv = 5 (crossover 4.8 rad/s, a quarter of the attitude
    #   bandwidth, 61 deg), position kp = 2 (2.2 rad/s, 64 deg), ki = 2 slow
    #   (corner 0.4 rad/s); with the reference velocity and acceleration fed
    #   forward |1 - T(j1)| ~ 1 % on the 1 rad/s reference.  No D: the
    #   derivative of a measured velocity is noise (PX4's MPC_Z_VEL_D_ACC = 0).
    # * vertical: thrust acts through the motor lag alone: kv = 10 (crossover
    #   10 rad/s, 72 deg), kp = 3 (3.2 rad/s), ki = 10 (corner 1 rad/s), so
    #   that a wrong mass is integrated out within seconds.
    "pid-px4": {
        "kp": {"phi": 10.0, "theta": 10.0, "psi": 6.0, "z": 3.0, "x": 2.0, "y": 2.0},
        "kv": {"phi": 40.0, "theta": 40.0, "psi": 20.0, "z": 10.0, "x": 5.0, "y": 5.0},
        "ki": {"phi": 150.0, "theta": 150.0, "psi": 40.0, "z": 10.0, "x": 2.0, "y": 2.0},
        "kd": {"phi": 0.4, "theta": 0.4, "psi": 0.0, "z": 0.0, "x": 0.0, "y": 0.0},
        # integrator clamps: 20 rad/s^2 of roll/pitch (0.15 N m, ten times the
        # thesis's 1.8 wind), 10 rad/s^2 of yaw, 5 m/s^2 horizontally; z is
        # bounded by the thrust the rotors have (see pack), not by this
        "i_max": {"phi": 20.0, "theta": 20.0, "psi": 10.0, "z": math.inf,
                  "x": 5.0, "y": 5.0},
    },
}
BLOCKS = ("kp", "kv", "ki", "kd", "i_max")


class PIDParams(BaseModel):
    """Cascaded PID: a gain preset plus per-channel overrides, the airframe the
    controller believes, the set-point limits and the D-term filter."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    name: Literal["pid"] = "pid"
    gains: Literal["pid-px4"] = Field("pid-px4", description="gain preset")
    kp: ChannelGains = Field({}, description="outer P over the preset, per channel (phi, "
                                             "theta, psi: angle -> rate set point; z, x, "
                                             "y: position -> velocity set point) [1/s]")
    kv: ChannelGains = Field({}, description="inner P over the preset (phi, theta, psi: "
                                             "body rate p, q, r; z, x, y: velocity) [1/s]")
    ki: ChannelGains = Field({}, description="inner I over the preset, per channel [1/s^2]")
    kd: ChannelGains = Field({}, description="inner D on the measured rate or velocity "
                                             "over the preset, per channel [-]")
    i_max: ChannelGains = Field({}, description="integrator clamp over the preset, per "
                                                "channel [rad/s^2 for phi, theta, psi; "
                                                "m/s^2 for z, x, y] (z: also within the "
                                                "rotors' thrust)")
    model: dict[str, float] = Field({}, description="airframe overrides the controller "
                                                    "believes (params.Airframe fields)")
    tilt_max: float = Field(0.6, gt=0, lt=math.pi / 2,
                            description="desired roll/pitch limit [rad]")
    thrust_tilt: bool = Field(False, description="bound the vertical demand below and cap "
                                                 "the tilt to the thrust the rotors have")
    tilt_from_g: bool = Field(True, description="desired roll/pitch from (a_x, a_y, g) as "
                                                "PX4 (false: from (a_x, a_y, g + a_z), "
                                                "the thesis's (4.21))")
    rate_max: float = Field(3.5, gt=0, allow_inf_nan=False,
                            description="body roll/pitch rate set-point limit [rad/s] "
                                        "(PX4 MC_ROLLRATE_MAX 220 deg/s)")
    yaw_rate_max: float = Field(3.0, gt=0, allow_inf_nan=False,
                                description="body yaw rate set-point limit [rad/s]")
    vel_max_xy: float = Field(3.0, gt=0, allow_inf_nan=False,
                              description="horizontal velocity set-point limit [m/s]")
    # 1 m/s (PX4's take-off speed MPC_TKO_SPEED is 1.5 m/s): a climb at 2 m/s
    # from the ground to 1 m overshoots 100 %, since only the thrust floor
    # (0.1 m g) is left to brake with and airmode adds collective for the
    # start's large torques
    vel_max_z: float = Field(1.0, gt=0, allow_inf_nan=False,
                             description="vertical velocity set-point limit [m/s]")
    d_cutoff: float = Field(30.0, gt=0, allow_inf_nan=False,
                            description="D-term low-pass cut-off [Hz] (PX4 "
                                        "MC_DTERM_CUTOFF)")

    @field_validator("kp", "kv", "ki", "kd", "i_max")
    @classmethod
    def _channels(cls, v, info):
        if info.field_name != "i_max":
            return check_channel_gains(v)
        return check_channel_gains(v, positive=True, finite=False, what="an integrator clamp")

    def gain_vector(self, block: str) -> np.ndarray:
        """The six values of ``block`` (one of ``BLOCKS``), order of ``state.CHANNELS``."""
        return preset_vector(PRESETS[self.gains][block], getattr(self, block))

    def summary(self) -> dict:
        """What metrics.json records of the controller."""
        return {"adaptive_law": None, "switching": None}


def pack(p: PIDParams, model: Airframe) -> np.ndarray:
    """The parameter vector (``PARAMS``) of a cascaded PID controller.

    Parameters
    ----------
    p : PIDParams
        The validated parameters.
    model : quadsmc.params.Airframe
        The airframe the controller believes (its inertia scales U2..U4, its
        mass U1).

    Returns
    -------
    ndarray (PARAMS.size,)

    Notes
    -----
    The D-term low-pass is stored as its cut-off angular frequency
    ``2 pi d_cutoff`` [rad/s]; the step turns it into the per-update
    coefficient ``dtc wc / (1 + dtc wc)`` (backward Euler).
    """
    C = np.zeros(PARAMS.size)
    C[PARAMS.slice("airframe")] = model.to_array()
    for block in BLOCKS:
        C[PARAMS.slice(block)] = p.gain_vector(block)
    C[C_TILT_MAX], C[C_THRUST_TILT] = p.tilt_max, float(p.thrust_tilt)
    C[C_TILT_G] = float(p.tilt_from_g)
    C[C_RATE_MAX], C[C_YAW_RATE_MAX] = p.rate_max, p.yaw_rate_max
    C[C_VXY_MAX], C[C_VZ_MAX] = p.vel_max_xy, p.vel_max_z
    C[C_DWC] = 2.0 * math.pi * p.d_cutoff
    return C


# --- the step -----------------------------------------------------------------------

@jitable
def clamp(v, lo, hi):
    """``v`` within [lo, hi]."""
    return min(hi, max(lo, v))


@jitable
def pid_output(C, cs, k, e, w, dtc):
    """The inner-loop PID of channel ``k`` before its update: ``(kv e + I -
    kd dw/dt, dw/dt)``, the derivative of the measurement ``w`` low-passed
    (first order, backward Euler, cut-off ``C[C_DWC]`` rad/s)."""
    wc = C[C_DWC]
    a = dtc * wc / (1.0 + dtc * wc)
    df = cs[S_DFILT + k] + a * ((w - cs[S_PREV + k]) / dtc - cs[S_DFILT + k])
    return C[C_KV + k] * e + cs[S_INTEG + k] - C[C_KD + k] * df, df


@jitable
def pid_advance(C, cs, k, e, w, df, dtc, freeze, lo, hi):
    """The inner-loop PID's update: the integrator advanced by ``ki e dtc``
    unless ``freeze`` and clamped to [lo, hi]; the measurement and its
    filtered derivative kept for the next D term."""
    integ = cs[S_INTEG + k]
    if not freeze:
        integ = integ + C[C_KI + k] * e * dtc
    cs[S_INTEG + k] = clamp(integ, lo, hi)
    cs[S_PREV + k] = w
    cs[S_DFILT + k] = df


@jitable
def step(t, dtc, meas, Om, dhat, sat, R, C, cs, out):
    """One PID update (the contract of :func:`quadsmc.control.base.step_signature`).

    Writes U1..U4, the desired roll/pitch and the info slots (rate set
    point, desired accelerations, integrators) into ``out``; advances the
    integrators and the D-term filters in ``cs``.
    """
    info = out[N_OUT:]
    xr, dxr, ddxr = ref_eval(R, REF_X, t)
    yr, dyr, ddyr = ref_eval(R, REF_Y, t)
    zr, dzr, ddzr = ref_eval(R, REF_Z, t)
    psr, dpsr, _ = ref_eval(R, REF_PSI, t)
    phi, theta, psi = meas[PHI], meas[THETA], meas[PSI]
    p, q, r = body_rates(phi, theta, meas[DPHI], meas[DTHETA], meas[DPSI])
    vx, vy, vz = meas[DX], meas[DY], meas[DZ]
    if cs[S_STARTED] == 0.0:
        # the D terms start from the first measurement, at rest
        cs[S_PREV + CH_PHI], cs[S_PREV + CH_THETA], cs[S_PREV + CH_PSI] = p, q, r
        cs[S_PREV + CH_Z], cs[S_PREV + CH_X], cs[S_PREV + CH_Y] = vz, vx, vy
        cs[S_STARTED] = 1.0
    # position P: velocity set point (reference velocity feed-forward), limited
    vsx = dxr + C[C_KP + CH_X] * (xr - meas[X])
    vsy = dyr + C[C_KP + CH_Y] * (yr - meas[Y])
    vsz = clamp(dzr + C[C_KP + CH_Z] * (zr - meas[Z]), -C[C_VZ_MAX], C[C_VZ_MAX])
    vh = math.sqrt(vsx * vsx + vsy * vsy)
    if vh > C[C_VXY_MAX]:
        vsx, vsy = vsx * C[C_VXY_MAX] / vh, vsy * C[C_VXY_MAX] / vh
    # velocity PID (reference acceleration feed-forward) -> desired accelerations
    ex, ey, ez = vsx - vx, vsy - vy, vsz - vz
    ux, dfx = pid_output(C, cs, CH_X, ex, vx, dtc)
    uy, dfy = pid_output(C, cs, CH_Y, ey, vy, dtc)
    uz, dfz = pid_output(C, cs, CH_Z, ez, vz, dtc)
    ax, ay, az = ddxr + ux, ddyr + uy, ddzr + uz
    m_hat, g = C[A_M], C[A_G]
    # desired roll/pitch: thrust along (a_x, a_y, g + a_z), or with
    # tilt_from_g along (a_x, a_y, g) as PX4 does (the vertical demand,
    # which carries the mass error through the z integrator, then does not
    # scale the horizontal loop's gain)
    az_dir = 0.0 if C[C_TILT_G] > 0.0 else az
    _, phi_d, theta_d, _, capped, _ = thrust_and_attitude(
        ax, ay, az_dir, phi, theta, psi, m_hat, g, C[C_TILT_MAX], C[C_THRUST_TILT],
        C[A_B], C[A_WMAX])
    # collective thrust (4.21) at the measured attitude, the vertical demand
    # bounded below by -0.9 g with thrust_tilt (rotors cannot pull down)
    z_floor = C[C_THRUST_TILT] > 0.0 and az < -0.9 * g
    az_b = -0.9 * g if z_floor else az
    U1 = m_hat * (g + az_b) / max(math.cos(phi) * math.cos(theta), 0.05)
    # anti-windup: freeze while the actuator saturated or a limit of this
    # update is active (the tilt cap horizontally; the thrust floor or the
    # rotors' full thrust vertically); the z integrator within what the
    # rotors can give (0.1 m g .. 4 b w_max^2, with the mass believed)
    t_max = 4.0 * C[A_B] * C[A_WMAX] * C[A_WMAX]
    z_lo = max(-C[C_IMAX + CH_Z], -0.9 * g)
    z_hi = min(C[C_IMAX + CH_Z], t_max / m_hat - g)
    ix, iy = C[C_IMAX + CH_X], C[C_IMAX + CH_Y]
    pid_advance(C, cs, CH_X, ex, vx, dfx, dtc, sat or capped, -ix, ix)
    pid_advance(C, cs, CH_Y, ey, vy, dfy, dtc, sat or capped, -iy, iy)
    pid_advance(C, cs, CH_Z, ez, vz, dfz, dtc, sat or z_floor or U1 > t_max, z_lo, z_hi)
    # attitude P (yaw reference rate feed-forward): Euler-rate set point ->
    # body-rate set point (ZYX kinematics), limited
    dph_sp = C[C_KP + CH_PHI] * (phi_d - phi)
    dth_sp = C[C_KP + CH_THETA] * (theta_d - theta)
    dps_sp = dpsr + C[C_KP + CH_PSI] * (psr - psi)
    p_sp, q_sp, r_sp = body_rates(phi, theta, dph_sp, dth_sp, dps_sp)
    rm, ym = C[C_RATE_MAX], C[C_YAW_RATE_MAX]
    p_sp, q_sp, r_sp = clamp(p_sp, -rm, rm), clamp(q_sp, -rm, rm), clamp(r_sp, -ym, ym)
    # body-rate PID, D on the measured rate, through the inertia believed
    ep, eq, er = p_sp - p, q_sp - q, r_sp - r
    al_p, dfp = pid_output(C, cs, CH_PHI, ep, p, dtc)
    al_q, dfq = pid_output(C, cs, CH_THETA, eq, q, dtc)
    al_r, dfr = pid_output(C, cs, CH_PSI, er, r, dtc)
    i_p, i_q, i_r = C[C_IMAX + CH_PHI], C[C_IMAX + CH_THETA], C[C_IMAX + CH_PSI]
    pid_advance(C, cs, CH_PHI, ep, p, dfp, dtc, sat, -i_p, i_p)
    pid_advance(C, cs, CH_THETA, eq, q, dfq, dtc, sat, -i_q, i_q)
    pid_advance(C, cs, CH_PSI, er, r, dfr, dtc, sat, -i_r, i_r)
    out[0], out[1], out[2], out[3] = U1, C[A_IXX] * al_p, C[A_IYY] * al_q, C[A_IZZ] * al_r
    out[OUT_PHI_REF], out[OUT_THETA_REF] = phi_d, theta_d
    info[I_P], info[I_Q], info[I_R] = p_sp, q_sp, r_sp
    info[I_AX], info[I_AY], info[I_AZ] = ax, ay, az_b
    for k in range(N_CH):
        info[I_INTEG + k] = cs[S_INTEG + k]


SPEC = ControllerSpec(
    name="pid", description="cascaded PID after PX4: position P -> velocity PID -> thrust "
                            "and attitude -> attitude P -> body-rate PID (docs/controllers.md)",
    params_model=PIDParams, params=PARAMS, state=STATE, info=INFO, pack=pack, step=step,
    # one tuned number per channel group and loop (attitude, yaw, z, horizontal)
    tunable=("kp.att", "kv.att", "ki.att", "kd.att", "kp.psi", "kv.psi", "ki.psi",
             "kp.z", "kv.z", "ki.z", "kp.xy", "kv.xy", "ki.xy"),
    presets={"gains": "pid-px4 (loop by loop, each a few times below the one it wraps)"},
    # rotors cannot pull down: in physical mode bound the vertical demand and
    # cap the tilt to the thrust available, unless the scenario says otherwise
    mode_defaults={"physical": {"thrust_tilt": True}})
