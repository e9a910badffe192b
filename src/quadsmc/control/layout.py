"""Flat-array layouts shared by the controllers and the kernel."""

from ..params import N_AIRFRAME

# controller kinds
CTRL_OPENLOOP, CTRL_SMC = 0, 1          # CTRL_SMC: the sliding-mode family
CTRL_CODES = {"openloop": CTRL_OPENLOOP, "asmc": CTRL_SMC, "smc": CTRL_SMC,
              "asmc-physical": CTRL_SMC}
# switching-gain laws
LAW_INTEGRAL, LAW_PROPORTIONAL, LAW_FIXED = 0, 1, 2
LAW_CODES = {"integral": LAW_INTEGRAL, "proportional": LAW_PROPORTIONAL, "fixed": LAW_FIXED}
# switching functions
SW_TANH, SW_SIGN = 0, 1
SW_CODES = {"tanh": SW_TANH, "sign": SW_SIGN}
# control allocation (rotor actuator)
# clamp: inverse mixer, each rotor clamped (Appendix B); airmode: torques first,
# the collective raised or lowered to fit them (PX4 with airmode); priority:
# torques first at the top, but at the bottom the torques shrink with the
# collective rather than lifting it (PX4 without airmode)
ALLOC_CLAMP, ALLOC_PRIORITY, ALLOC_AIRMODE = 0, 1, 2
ALLOC_CODES = {"clamp": ALLOC_CLAMP, "priority": ALLOC_PRIORITY, "airmode": ALLOC_AIRMODE}

# controller parameter vector C: the controller's airframe model first, then
# blocks of six (one per channel, order of state.CHANNELS)
C_LAM = N_AIRFRAME
C_BETA = C_LAM + 6
C_K = C_BETA + 6
C_EPS = C_K + 6
C_GAMMA0 = C_EPS + 6
C_GMAX = C_GAMMA0 + 6
C_KP = C_GMAX + 6             # proportional reaching term  ds/dt = -kp s - ...
C_KI = C_KP + 6               # integral term of the sliding surface
C_SIGMA = C_KI + 6            # leakage of the integral adaptive law
C_DEAD = C_SIGMA + 6          # dead zone of the integral adaptive law (|s| below it)
C_FILT_WN = C_DEAD + 6        # command filter natural frequency [rad/s]
C_FILT_ZETA = C_FILT_WN + 1   # command filter damping
C_TILT_MAX = C_FILT_ZETA + 1  # desired roll/pitch limit [rad]
C_W_OPEN = C_TILT_MAX + 1     # open-loop rotor speeds (4) [rad/s]
C_GAMMA_M = C_W_OPEN + 4      # mass (thrust-gain) adaptation rate, 0 = off
C_M_LO = C_GAMMA_M + 1        # mass estimate bounds [kg]
C_M_HI = C_M_LO + 1
C_THRUST_TILT = C_M_HI + 1    # 1: limit the tilt so that the thrust stays available
C_FREEZE = C_THRUST_TILT + 1  # 1: freeze adaptation and integrals while saturated
C_NOISE = C_FREEZE + 1        # sensor noise std: angle, rate, position, velocity
C_DELAY = C_NOISE + 4         # measurement delay [control periods]
C_SEED = C_DELAY + 1          # noise seed
C_PREFILTER = C_SEED + 1      # initial-error prefilter rate [rad/s], 0 = off
C_LIFT = C_PREFILTER + 1      # hold the horizontal loop until z - z0 exceeds this [m], 0 = off
C_TCAP = C_LIFT + 1           # torque cap: |U2|,|U3| <= tcap L U1/2, |U4| <= tcap d U1/(2b); 0 = off
C_MSCALE = C_TCAP + 1         # attitude loop scaled with the lift-off mass (floor; 0 = off)
C_MSCALE_XY = C_MSCALE + 1    # 1: scale the x/y loop likewise
C_MREL = C_MSCALE_XY + 1      # 1: mass adaptation rate proportional to m_hat
C_LIFT_MASS = C_MREL + 1      # 1: identify the mass at lift-off from the climb
C_MKNEE = C_LIFT_MASS + 1     # mass ratio below which the scaling starts
N_C = C_MKNEE + 1

# anti-windup modes (C_FREEZE)
FREEZE_OFF, FREEZE_ALL, FREEZE_CHANNEL = 0.0, 1.0, 2.0

# controller state vector
S_GAMMA = 0                    # adaptive gains (6)
S_FILT = 6                     # phi_f, dphi_f, theta_f, dtheta_f
S_STARTED = 10
S_INT = 11                     # error integrals (6)
S_MHAT = 17                    # mass estimate
S_SAT = 18                     # 1 if the last command saturated the actuators
S_RNG = 19                     # noise generator state
S_E0 = 20                      # initial errors of x, y, z, psi (prefilter)
S_DE0 = 24                     # and their rates
S_T0 = 28                      # time of the first update
S_AIR = 29                     # 1 once airborne (horizontal hold released)
S_T0XY = 30                    # start time of the x/y prefilter (lift-off)
S_Z0 = 31                      # initial altitude
S_DDE0 = 32                    # initial reference accelerations of x, y, z, psi (prefilter)
S_FLAG = 36                    # the thrust command through the motors' lag [N]
S_ID_T = 37                    # lift-off identification: window start time (0: not started)
S_ID_V = 38                    # vertical speed at the window start
S_ID_F = 39                    # integral of the lagged thrust over the window [N s]
S_ID_M = 40                    # the mass identified at lift-off (0: none)
N_S = 41

# info vector: sliding variables, gains in force, attitude references
I_S = 0
I_GAMMA = 6
I_PHI_REF = 12                 # phi_ref, dphi_ref, theta_ref, dtheta_ref
I_AX, I_AY = 16, 17            # outer loop's desired accelerations [m/s^2]
I_MHAT = 18
N_INFO = 19

MAX_DELAY = 32                 # measurement delay buffer [control periods]
