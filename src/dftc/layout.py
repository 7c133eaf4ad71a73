"""Where each joint module keeps its parameters and its state.

The compiled loop stores every joint's parameters as one row of a float array
and every joint's state as one row of another; these names say which column is
which. A joint module reads and writes only its own row.
"""
from __future__ import annotations

from numba import njit

# --- parameter columns (one row per joint module) ------------------------------
# observer, Eqs (8)-(26)
KAPPA1 = 0      # kappa_i1, position injection gain, Eq (9)
KAPPA2 = 1      # kappa_i2, velocity injection gain, Eqs (9), (25)
SIGMA = 2       # sigma_i, boundary layer of Eq (25)
ETA_FO = 3      # eta_ifo, Eq (21)
ETA_GO = 4      # eta_igo, Eq (22)
ETA_PO = 5      # eta_ipo, Eq (23)
LAMBDA = 6      # lambda_i, Eq (24)
# controller, Eqs (34)-(55)
K1 = 7          # k_i1, position integral sliding surface, Eq (35)
K2 = 8          # k_i2, velocity integral sliding surface, Eq (40)
RHO1 = 9        # rho_i1, position loop gain, Eq (39)
RHO2 = 10       # rho_i2, switching gain, Eq (48)
MU = 11         # mu_i, Eq (48)
ETA_F = 12      # eta_if, Eq (53)
ETA_G = 13      # eta_ig, Eq (54)
ETA_P = 14      # eta_ip, Eq (55)
PHI = 15        # boundary layer of the switching term (0: hard sgn, as printed)
P_DEADZONE = 16  # |s_iv| below which theta_ip does not adapt (see docs/derivation.md)
P_MAX = 17      # upper bound of each theta_ip weight (projection)
G_LO = 18       # g-hat kept in [G_LO, G_HI] x nominal g (projection)
G_HI = 19
COMPENSATE = 20  # 1: subtract the fault estimate in Eq (48); 0: do not
PO_MAX = 21     # upper bound of each theta_ipo weight (projection)
# the module's nominal local model, Eq (2): M_i, G_i(q_i), F_i(q_i, dq_i)
M_NOM = 22      # M_i (constant for a revolute joint of a serial chain)
GRAV_SIN = 23   # G_i(q_i) = GRAV_SIN sin q_i + GRAV_COS cos q_i + GRAV_CONST
GRAV_COS = 24
GRAV_CONST = 25
FV = 26         # friction, Eq (63): FV dq + FP_AMP sin(FP_FREQ q) + FC sgn(dq)
FC = 27
FP_AMP = 28
FP_FREQ = 29
USE_NOMINAL = 30  # 1: f-hat = nominal f_i + RBF; 0: RBF alone
FVC = 31        # Coulomb regularisation velocity v_c (0: sgn)
G_NOM = 32      # g_i = 1 / M_i, Eq (5), kept so that the step does not divide by M_i again
U_MAX = 33      # the actuator's torque limit: the module commands at most |u| = U_MAX (inf: none)
# which observer and which controller the module runs (scenario observer.level, controller.kind)
OBS_LEVEL = 34  # OBS_LOCAL: the DSMO; OBS_TORQUE_SENSOR: motor-side momentum observer; OBS_ORACLE: given
OBS_BW = 35     # bandwidth K [1/s] of the torque-sensor and oracle estimates (first-order response to f_ia)
J_ROT = 36      # the module's rotor inertia reflected to the output, N^2 J_m (motor side of the sensor)
CTRL_KIND = 37  # CTRL_DFTC, CTRL_PID, CTRL_COMPUTED_TORQUE, CTRL_SMC
PID_KP = 38     # decentralized PID: u = KP e + KI int e + KD de (triple pole at -bandwidth on M_i)
PID_KI = 39
PID_KD = 40
SMC_LAMBDA = 41  # per-joint SMC: s = de + lambda e
SMC_K = 42      # switching gain [N m]
SMC_PHI = 43    # boundary layer of sat(s / phi)
CT_KP = 44      # computed torque: ddq_d + KD de + KP e (centralized, nominal model)
CT_KD = 45
N_PARAMS = 46

OBS_LOCAL, OBS_TORQUE_SENSOR, OBS_ORACLE = 0, 1, 2
CTRL_DFTC, CTRL_PID, CTRL_COMPUTED_TORQUE, CTRL_SMC = 0, 1, 2, 3

# --- state columns (one row per joint module) -----------------------------------
X1_HAT = 0      # observer state x-hat_i1
X2_HAT = 1      # observer state x-hat_i2
DELTA_HAT = 2   # delta-hat_i, Eq (24)
INT_EP = 3      # integral of e_ip, Eq (35)
INT_EV = 4      # integral of e_iv, Eq (40)
U = 5           # torque command held until the next sample
FA_HAT = 6      # fault estimate f-hat_ia, Eq (26)
G_HAT_O = 7     # observer's g-hat_io (diagnostic)
S_P = 8         # s_ip (diagnostic)
S_V = 9         # s_iv (diagnostic)
E2 = 10         # observer velocity error e_i2 (diagnostic)
UC = 11         # controller torque before fault compensation, u_ic, of the last sample
MO_INT = 12     # torque-sensor observer: integral of (u - F_i - tau_s + r) (torque_observer.py)
PID_INT = 13    # PID baseline: integral of e_i
WEIGHTS = 14    # first RBF weight; see weight_offsets()


@njit(cache=True, inline="always")
def weight_offsets(kf, kg, kpo, kpc):
    """Start columns of theta_ifo, theta_igo, theta_ipo, theta_if, theta_ig, theta_ip, and the row width."""
    thfo = WEIGHTS
    thgo = thfo + kf
    thpo = thgo + kg
    thf = thpo + kpo
    thg = thf + kf
    thp = thg + kg
    return thfo, thgo, thpo, thf, thg, thp, thp + kpc
