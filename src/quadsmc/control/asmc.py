"""The thesis's adaptive sliding mode controller, and classical SMC.

Six channels share one law (the channel order of ``state.CHANNELS``).  For a
channel with error e = r - y (r the reference) and model y'' = f + b U + delta:

    s     = lam e + de                                   PD sliding surface (4.3)
    U     = (r'' - f + lam de + Gamma sw(s/eps)) / b     equivalent control (4.7,
                                                         4.14, 4.17, 4.21) plus
                                                         switching (4.12, 4.15,
                                                         4.18, 4.22)

which gives ds/dt = -Gamma sw(s/eps) - delta, so V = s^2/2 decreases while
Gamma > |delta| and |s| is outside the boundary layer (4.28-4.47).  The
switching sign is the one that makes that argument hold: the thesis's roll law
(4.12) has a minus, pitch and yaw (4.15, 4.18) a plus (erratum 4).

Gamma per law: ``integral`` dGamma/dt = |s|/beta (4.13, the text), integrated
at the control rate with explicit Euler; ``proportional`` Gamma = |s|/beta
(Appendix B's code); ``fixed`` Gamma = K, classical SMC (4.8).  ``sw`` is
tanh (section 4.2) or sign (4.9).

Outer loop: x and y get the same sliding-mode law for a desired acceleration
(a_x, a_y) (Appendix B's s5, s6).  Altitude (4.21, with z''_d added, erratum 5)
gives a_z and U1 = m (g + a_z) / (cos phi cos theta).  The desired roll and
pitch turn the thrust vector towards (a_x, a_y, g + a_z) at the measured yaw
(erratum 10: the appendix feeds Ux, Uy straight into the translational
equations instead).  Desired attitude rates and accelerations come from a
second-order command filter (natural frequency ``filter_wn``, damping
``filter_zeta``) whose states are controller state; yaw's reference is
differentiated analytically.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..jit import jitable
from ..model.rotors import mix
from ..params import (A_B, A_D, A_G, A_IM, A_IXX, A_IYY, A_IZZ, A_L, A_M,
                      Airframe, Gains, N_AIRFRAME)
from ..reference import REF_PSI, REF_X, REF_Y, REF_Z, ref_eval
from ..state import (CH_PHI, CH_PSI, CH_THETA, CH_X, CH_Y, CH_Z, DPHI, DPSI,
                     DTHETA, DX, DY, DZ, PHI, PSI, THETA, X, Y, Z)
from .layout import (C_BETA, C_EPS, C_FILT_WN, C_FILT_ZETA, C_GAMMA0, C_GMAX,
                     C_K, C_LAM, C_TILT_MAX, C_W_OPEN, CTRL_CODES, CTRL_OPENLOOP,
                     I_AX, I_AY, I_GAMMA, I_PHI_REF, I_S, LAW_CODES, LAW_FIXED, LAW_INTEGRAL,
                     LAW_PROPORTIONAL, N_C, N_INFO, N_S, S_FILT, S_GAMMA,
                     S_STARTED, SW_CODES, SW_TANH)


@jitable
def switching_term(k, s, C, cs, law, switching):
    """Gamma_k sw(s / eps_k) and the gain in force, for channel ``k``."""
    if law == LAW_FIXED:
        gam = C[C_K + k]
    elif law == LAW_PROPORTIONAL:
        gam = abs(s) / C[C_BETA + k]
    else:
        gam = cs[S_GAMMA + k]
    if gam > C[C_GMAX + k]:
        gam = C[C_GMAX + k]
    z = s / C[C_EPS + k]
    if switching == SW_TANH:
        return gam * math.tanh(z), gam
    if z > 0.0:
        return gam, gam
    if z < 0.0:
        return -gam, gam
    return 0.0, gam


@jitable
def channel(k, r, dr, ddr, y, dy, f, C, cs, law, switching, info):
    """Desired acceleration-like term (r'' - f + lam de + Gamma sw) of channel k;
    stores s and Gamma in ``info``."""
    lam = C[C_LAM + k]
    e, de = r - y, dr - dy
    s = lam * e + de
    sw, gam = switching_term(k, s, C, cs, law, switching)
    info[I_S + k] = s
    info[I_GAMMA + k] = gam
    return ddr - f + lam * de + sw


@jitable
def smc_update(t, dtc, obs, Om, R, C, law, switching, cs, u):
    """One control update of the sliding-mode family into ``u`` (U1..U4);
    returns nothing, updates ``cs`` and ``info`` (the last slots of ``u``).

    ``u`` has 4 + N_INFO slots: U1..U4 then the info vector."""
    info = u[4:]
    first = cs[S_STARTED] == 0.0
    if first:
        for k in range(6):
            cs[S_GAMMA + k] = C[C_GAMMA0 + k]
    m, g = C[A_M], C[A_G]
    Ixx, Iyy, Izz, Im = C[A_IXX], C[A_IYY], C[A_IZZ], C[A_IM]
    phi, theta, psi = obs[PHI], obs[THETA], obs[PSI]
    dphi, dtheta, dpsi = obs[DPHI], obs[DTHETA], obs[DPSI]
    # outer loop: desired accelerations
    xr, dxr, ddxr = ref_eval(R, REF_X, t)
    yr, dyr, ddyr = ref_eval(R, REF_Y, t)
    zr, dzr, ddzr = ref_eval(R, REF_Z, t)
    ax = channel(CH_X, xr, dxr, ddxr, obs[X], obs[DX], 0.0, C, cs, law, switching, info)
    ay = channel(CH_Y, yr, dyr, ddyr, obs[Y], obs[DY], 0.0, C, cs, law, switching, info)
    az = channel(CH_Z, zr, dzr, ddzr, obs[Z], obs[DZ], -g, C, cs, law, switching, info) - g
    # U1 (4.21): b_z = cos(phi) cos(theta) / m
    tilt = math.cos(phi) * math.cos(theta)
    if tilt < 0.05:
        tilt = 0.05
    U1 = m * (g + az) / tilt
    # desired roll and pitch: thrust direction along (ax, ay, g + az) at yaw psi
    # (an ideal actuator may demand U1 < 0: the body z axis then points
    # against (ax, ay, g + az), so the horizontal demand flips sign)
    gz = g + az
    sg = 1.0 if gz >= 0.0 else -1.0
    gz = abs(gz)
    if gz < 0.1 * g:
        gz = 0.1 * g
    hx, hy = sg * ax, sg * ay
    norm = math.sqrt(hx * hx + hy * hy + gz * gz)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    sphi_d = (spsi * hx - cpsi * hy) / norm
    sphi_d = min(1.0, max(-1.0, sphi_d))
    tmax = C[C_TILT_MAX]
    phi_d = min(tmax, max(-tmax, math.asin(sphi_d)))
    theta_d = min(tmax, max(-tmax, math.atan2(cpsi * hx + spsi * hy, gz)))
    # command filter: phi_f'' = wn^2 (phi_d - phi_f) - 2 zeta wn phi_f'
    if first:
        cs[S_FILT], cs[S_FILT + 1] = phi_d, 0.0
        cs[S_FILT + 2], cs[S_FILT + 3] = theta_d, 0.0
        cs[S_STARTED] = 1.0
    wn, zeta = C[C_FILT_WN], C[C_FILT_ZETA]
    phr, dphr = cs[S_FILT], cs[S_FILT + 1]
    thr, dthr = cs[S_FILT + 2], cs[S_FILT + 3]
    ddphr = wn * wn * (phi_d - phr) - 2.0 * zeta * wn * dphr
    ddthr = wn * wn * (theta_d - thr) - 2.0 * zeta * wn * dthr
    psr, dpsr, ddpsr = ref_eval(R, REF_PSI, t)
    # attitude (4.7, 4.14, 4.17): f from (3.26)-(3.28)
    f_phi = (Iyy - Izz) / Ixx * dtheta * dpsi + Im / Ixx * dtheta * Om
    f_theta = (Izz - Ixx) / Iyy * dphi * dpsi - Im / Iyy * dphi * Om
    f_psi = (Ixx - Iyy) / Izz * dphi * dtheta
    U2 = Ixx * channel(CH_PHI, phr, dphr, ddphr, phi, dphi, f_phi, C, cs, law, switching, info)
    U3 = Iyy * channel(CH_THETA, thr, dthr, ddthr, theta, dtheta, f_theta, C, cs, law,
                       switching, info)
    U4 = Izz * channel(CH_PSI, psr, dpsr, ddpsr, psi, dpsi, f_psi, C, cs, law, switching, info)
    u[0], u[1], u[2], u[3] = U1, U2, U3, U4
    info[I_PHI_REF], info[I_PHI_REF + 1] = phr, dphr
    info[I_PHI_REF + 2], info[I_PHI_REF + 3] = thr, dthr
    info[I_AX], info[I_AY] = ax, ay
    # advance the command filter with its acceleration held over the control
    # period (as the plant's is), then the integral adaptive law (4.13)
    cs[S_FILT] = phr + dtc * dphr + 0.5 * dtc * dtc * ddphr
    cs[S_FILT + 1] = dphr + dtc * ddphr
    cs[S_FILT + 2] = thr + dtc * dthr + 0.5 * dtc * dtc * ddthr
    cs[S_FILT + 3] = dthr + dtc * ddthr
    if law == LAW_INTEGRAL:
        for k in range(6):
            gam = cs[S_GAMMA + k] + dtc * abs(info[I_S + k]) / C[C_BETA + k]
            cs[S_GAMMA + k] = min(gam, C[C_GMAX + k])


@jitable
def openloop_update(t, C, u):
    """Fixed rotor speeds (section 3.8): U from the mixer (3.32)."""
    U1, U2, U3, U4, _ = mix(C[C_W_OPEN], C[C_W_OPEN + 1], C[C_W_OPEN + 2],
                            C[C_W_OPEN + 3], C[A_B], C[A_D], C[A_L])
    u[0], u[1], u[2], u[3] = U1, U2, U3, U4
    for k in range(4, u.shape[0]):
        u[k] = 0.0


@jitable
def control_update(kind, t, dtc, obs, Om, R, C, law, switching, cs, u):
    if kind == CTRL_OPENLOOP:
        openloop_update(t, C, u)
    else:
        smc_update(t, dtc, obs, Om, R, C, law, switching, cs, u)


# --- configuration and the state-passing Python API --------------------------

class ControllerConfig(BaseModel):
    """Which controller, its gains and options (validated)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    name: str = Field("asmc", description="asmc | smc | openloop")
    adaptive_law: str = Field("integral", description="integral | proportional | fixed")
    switching: str = Field("tanh", description="tanh | sign")
    filter_wn: float = Field(60.0, gt=0, allow_inf_nan=False)
    filter_zeta: float = Field(1.0, gt=0, allow_inf_nan=False)
    tilt_max: float = Field(1.2, gt=0, lt=math.pi / 2)
    rotor_speeds: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def codes(self) -> tuple[int, int, int]:
        from ..errors import QuadsmcError
        for key, table, val in (("name", CTRL_CODES, self.name),
                                ("adaptive_law", LAW_CODES, self.adaptive_law),
                                ("switching", SW_CODES, self.switching)):
            if val not in table:
                raise QuadsmcError(f"controller.{key} = {val!r}: unknown; allowed: "
                                   f"{', '.join(table)}")
        law = LAW_FIXED if self.name == "smc" else LAW_CODES[self.adaptive_law]
        return CTRL_CODES[self.name], law, SW_CODES[self.switching]

    def to_array(self, model: Airframe, gains: Gains) -> np.ndarray:
        C = np.zeros(N_C)
        C[:N_AIRFRAME] = model.to_array()
        for off, name in ((C_LAM, "lam"), (C_BETA, "beta"), (C_K, "K"), (C_EPS, "eps"),
                          (C_GAMMA0, "gamma0"), (C_GMAX, "gamma_max")):
            C[off:off + 6] = gains.vector(name)
        C[C_FILT_WN], C[C_FILT_ZETA], C[C_TILT_MAX] = self.filter_wn, self.filter_zeta, self.tilt_max
        C[C_W_OPEN:C_W_OPEN + 4] = self.rotor_speeds
        return C


class Controller:
    """A controller as data: ``init() -> state``, ``step(t, obs, state) -> (u, state, info)``.

    The state (adaptive gains, command-filter states) is passed in and
    returned; nothing is hidden in attributes.  The compiled kernel calls the
    same ``control_update``.
    """

    def __init__(self, config: ControllerConfig, model: Airframe, gains: Gains,
                 reference, dt_control: float):
        self.kind, self.law, self.switching = config.codes()
        self.C = config.to_array(model, gains)
        self.R = reference.to_array()
        self.dtc = float(dt_control)

    def init(self) -> np.ndarray:
        return np.zeros(N_S)

    def step(self, t: float, obs: np.ndarray, state: np.ndarray, Omega: float = 0.0):
        cs = np.array(state, dtype=np.float64)
        u = np.zeros(4 + N_INFO)
        control_update(self.kind, float(t), self.dtc, np.asarray(obs, dtype=np.float64),
                       float(Omega), self.R, self.C, self.law, self.switching, cs, u)
        return u[:4].copy(), cs, u[4:].copy()
