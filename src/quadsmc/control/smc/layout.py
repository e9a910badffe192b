"""Parameter, state and info layouts of the sliding-mode family (declared
once; the offsets below are derived from them for the compiled code)."""

from ...jit import Layout
from ...params import N_AIRFRAME
from ...state import CHANNELS

# switching-gain laws and switching functions (codes in the parameter vector)
LAW_INTEGRAL, LAW_PROPORTIONAL, LAW_FIXED = 0, 1, 2
LAW_CODES = {"integral": LAW_INTEGRAL, "proportional": LAW_PROPORTIONAL, "fixed": LAW_FIXED}
SW_TANH, SW_SIGN = 0, 1
SW_CODES = {"tanh": SW_TANH, "sign": SW_SIGN}
# anti-windup modes
FREEZE_OFF, FREEZE_ALL, FREEZE_CHANNEL = 0.0, 1.0, 2.0
# outer loops: the thrust-vector reading (default) | Appendix B's literal one
OUTER_THRUST_VECTOR, OUTER_LITERAL = 0.0, 1.0
OUTER_CODES = {"thrust-vector": OUTER_THRUST_VECTOR, "literal": OUTER_LITERAL}

#: per-channel gain blocks (order of state.CHANNELS)
GAIN_BLOCKS = ("lam", "beta", "K", "eps", "gamma0", "gamma_max", "kp", "ki", "sigma", "dead")

PARAMS = Layout(
    ("airframe", N_AIRFRAME),      # what the controller believes (params.Airframe order)
    *((g, CHANNELS) for g in GAIN_BLOCKS),
    ("law", 1),                    # LAW_* code
    ("switching", 1),              # SW_* code
    ("filter_wn", 1),              # command filter natural frequency [rad/s]
    ("filter_zeta", 1),            # command filter damping
    ("tilt_max", 1),               # desired roll/pitch limit [rad]
    ("gamma_m", 1),                # mass (thrust-gain) adaptation rate, 0 = off
    ("m_lo", 1), ("m_hi", 1),      # mass estimate bounds [kg]
    ("thrust_tilt", 1),            # 1: limit the tilt so that the thrust stays available
    ("freeze", 1),                 # FREEZE_*: anti-windup while saturated
    ("prefilter", 1),              # initial-error prefilter rate of x, y [rad/s], 0 = off
    ("lift", 1),                   # hold the horizontal loop until z - z0 exceeds this [m]
    ("tcap", 1),                   # torque cap multiple, 0 = off
    ("mscale", 1),                 # attitude loop scaled with the lift-off mass (floor; 0 = off)
    ("mscale_xy", 1),              # 1: scale the x/y loop likewise
    ("mrel", 1),                   # 1: mass adaptation rate proportional to m_hat
    ("lift_mass", 1),              # 1: identify the mass at lift-off from the climb
    ("mknee", 1),                  # mass ratio below which the scaling starts
    ("dhat", 1),                   # 1: the estimator's dhat in the equivalent control (dob-asmc)
    ("prefilter_z", 1),            # the prefilter rate of z [rad/s] (= prefilter if one rate)
    ("prefilter_psi", 1),          # the prefilter rate of psi [rad/s]
    ("outer", 1),                  # OUTER_*: the outer loop's reading (thesis-notes row 10)
    ("yaw_react", 1),              # 1: yaw command shaped for the rotors' reaction torque
)
(C_LAM, C_BETA, C_K, C_EPS, C_GAMMA0, C_GMAX, C_KP, C_KI, C_SIGMA, C_DEAD) = PARAMS.starts(
    *GAIN_BLOCKS)
(C_LAW, C_SWITCH, C_FILT_WN, C_FILT_ZETA, C_TILT_MAX, C_GAMMA_M, C_M_LO, C_M_HI,
 C_THRUST_TILT, C_FREEZE, C_PREFILTER, C_LIFT, C_TCAP, C_MSCALE, C_MSCALE_XY, C_MREL,
 C_LIFT_MASS, C_MKNEE, C_DHAT, C_PREFILTER_Z, C_PREFILTER_PSI, C_OUTER,
 C_YAW_REACT) = PARAMS.starts(
    "law", "switching", "filter_wn", "filter_zeta", "tilt_max", "gamma_m", "m_lo", "m_hi",
    "thrust_tilt", "freeze", "prefilter", "lift", "tcap", "mscale", "mscale_xy", "mrel",
    "lift_mass", "mknee", "dhat", "prefilter_z", "prefilter_psi", "outer", "yaw_react")

STATE = Layout(
    ("gamma", CHANNELS),           # adaptive gains
    ("filt", ("phi", "dphi", "theta", "dtheta")),   # command filter
    ("started", 1),
    ("int", CHANNELS),             # error integrals
    ("m_hat", 1),                  # mass estimate [kg]
    ("e0", ("x", "y", "z", "psi")),     # initial errors (prefilter)
    ("de0", ("x", "y", "z", "psi")),    # and their rates
    ("t0", 1),                     # time of the first update
    ("air", 1),                    # 1 once airborne (horizontal hold released)
    ("t0xy", 1),                   # start time of the x/y prefilter (lift-off)
    ("z0", 1),                     # initial altitude
    ("dde0", ("x", "y", "z", "psi")),   # initial reference accelerations (prefilter)
    ("flag", 1),                   # the thrust command through the motors' lag [N]
    ("id_t", 1),                   # lift-off identification: window start (0: not started)
    ("id_v", 1),                   # vertical speed at the window start
    ("id_f", 1),                   # integral of the lagged thrust over the window [N s]
    ("id_m", 1),                   # the mass identified at lift-off (0: none)
    ("u4f", 1),                    # the shaped yaw command (yaw_react) [N m]
)
(S_GAMMA, S_FILT, S_STARTED, S_INT, S_MHAT, S_E0, S_DE0, S_T0, S_AIR, S_T0XY, S_Z0, S_DDE0,
 S_FLAG, S_ID_T, S_ID_V, S_ID_F, S_ID_M, S_U4F) = STATE.starts(
    "gamma", "filt", "started", "int", "m_hat", "e0", "de0", "t0", "air", "t0xy", "z0",
    "dde0", "flag", "id_t", "id_v", "id_f", "id_m", "u4f")

_INFO_BLOCKS = (
    ("gamma", CHANNELS),           # switching gain in force
    ("s", CHANNELS),               # sliding variables
    ("dphi_ref", 1), ("dtheta_ref", 1),   # command-filtered attitude rates [rad/s]
    ("ax_cmd", 1), ("ay_cmd", 1),  # outer loop's desired accelerations [m/s^2]
    ("m_hat", 1),                  # mass estimate [kg]
)
INFO = Layout(*_INFO_BLOCKS)
I_GAMMA, I_S, I_DPHI_REF, I_DTHETA_REF, I_AX, I_AY, I_MHAT = INFO.starts(
    "gamma", "s", "dphi_ref", "dtheta_ref", "ax_cmd", "ay_cmd", "m_hat")
#: the info of a member that uses the estimator's dhat (dob-asmc): the
#: family's, then the estimate it subtracted (roll, pitch, yaw [rad/s^2], z [m/s^2])
INFO_DHAT = Layout(*_INFO_BLOCKS, ("dhat", ("phi", "theta", "psi", "z")))
I_DHAT, = INFO_DHAT.starts("dhat")
