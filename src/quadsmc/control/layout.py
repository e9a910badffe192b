"""Flat-array layouts shared by the controllers and the kernel."""

from ..params import N_AIRFRAME

# controller kinds
CTRL_OPENLOOP, CTRL_SMC = 0, 1          # CTRL_SMC: the sliding-mode family (ASMC and SMC)
CTRL_CODES = {"openloop": CTRL_OPENLOOP, "asmc": CTRL_SMC, "smc": CTRL_SMC}
# switching-gain laws
LAW_INTEGRAL, LAW_PROPORTIONAL, LAW_FIXED = 0, 1, 2
LAW_CODES = {"integral": LAW_INTEGRAL, "proportional": LAW_PROPORTIONAL, "fixed": LAW_FIXED}
# switching functions
SW_TANH, SW_SIGN = 0, 1
SW_CODES = {"tanh": SW_TANH, "sign": SW_SIGN}

# controller parameter vector C: the controller's airframe model first
C_LAM = N_AIRFRAME
C_BETA = C_LAM + 6
C_K = C_BETA + 6
C_EPS = C_K + 6
C_GAMMA0 = C_EPS + 6
C_GMAX = C_GAMMA0 + 6
C_FILT_WN = C_GMAX + 6        # command filter natural frequency [rad/s]
C_FILT_ZETA = C_FILT_WN + 1   # command filter damping
C_TILT_MAX = C_FILT_ZETA + 1  # desired roll/pitch limit [rad]
C_W_OPEN = C_TILT_MAX + 1     # open-loop rotor speeds (4) [rad/s]
N_C = C_W_OPEN + 4

# controller state vector: adaptive gains, command-filter states, started flag
S_GAMMA = 0
S_FILT = 6                     # phi_f, dphi_f, theta_f, dtheta_f
S_STARTED = 10
N_S = 11

# info vector: sliding variables, gains in force, attitude references
I_S = 0
I_GAMMA = 6
I_PHI_REF = 12                 # phi_ref, dphi_ref, theta_ref, dtheta_ref
I_AX, I_AY = 16, 17            # outer loop's desired accelerations [m/s^2]
N_INFO = 18
