"""Kernel configuration and log layouts."""

from ..state import CHANNELS

# integer configuration per vehicle
(CFG_MODEL, CFG_ACTUATOR, CFG_GROUND, CFG_CTRL, CFG_LAW, CFG_SWITCH, CFG_SATURATE,
 CFG_ALLOC) = range(8)
N_CFG = 8
ACT_IDEAL, ACT_ROTORS = 0, 1
ACTUATOR_CODES = {"ideal": ACT_IDEAL, "rotors": ACT_ROTORS}

# run status
FINISHED, DIVERGED, LEFT_ENVELOPE = 0, 1, 2
STATUS_NAMES = {FINISHED: "finished", DIVERGED: "diverged", LEFT_ENVELOPE: "left-envelope"}

# flight envelope vector
E_MAX_TILT, E_MAX_POS, E_MAX_VEL = range(3)
N_ENV = 3

# log columns
COLUMNS = (
    ("t", "x", "y", "z", "phi", "theta", "psi", "dx", "dy", "dz", "dphi", "dtheta", "dpsi",
     "U1", "U2", "U3", "U4", "w1", "w2", "w3", "w4",
     "x_ref", "y_ref", "z_ref", "phi_ref", "theta_ref", "psi_ref")
    + tuple(f"gamma_{c}" for c in CHANNELS)
    + tuple(f"s_{c}" for c in CHANNELS)
    + ("U1_applied", "U2_applied", "U3_applied", "U4_applied", "ax_cmd", "ay_cmd", "m_hat",
       "saturated")
)
N_COL = len(COLUMNS)
COL = {name: i for i, name in enumerate(COLUMNS)}
