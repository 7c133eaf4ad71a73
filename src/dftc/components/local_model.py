"""A joint module's nominal local model: the M_i, G_i, F_i of Eq (2), and f_i, g_i of Eq (5).

Every observer and controller of the module reads it as ``m``, a row of the MODEL columns below.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from dftc.components.declare import Param
from dftc.robot.friction import friction_eq63

# the columns of a module's model row m (engine/layout.py puts it in the module's parameter row)
MODEL = ("M", "grav_sin", "grav_cos", "grav_const", "fv", "fc", "fp_amp", "fp_freq", "fvc", "g_nom", "u_max",
         "j_rot", "use_nominal", "g_lo", "g_hi")
(M_NOM,         # M_i (constant for a revolute joint of a serial chain)
 GRAV_SIN,      # G_i(q_i) = GRAV_SIN sin q_i + GRAV_COS cos q_i + GRAV_CONST
 GRAV_COS, GRAV_CONST,
 FV,            # friction, Eq (63): FV dq + FP_AMP sin(FP_FREQ q) + FC sgn(dq)
 FC, FP_AMP, FP_FREQ,
 FVC,           # Coulomb regularisation velocity v_c (0: sgn)
 G_NOM,         # g_i = 1 / M_i, Eq (5), kept so that the step does not divide by M_i again
 U_MAX,         # the actuator's torque limit: the module commands at most |u| = U_MAX (inf: none)
 J_ROT,         # the rotor inertia reflected to the output, N^2 J_m (motor side of the torque sensor)
 USE_NOMINAL,   # 1: f-hat = nominal f_i + RBF; 0: RBF alone
 G_LO, G_HI,    # g-hat kept in [G_LO, G_HI] x nominal g (projection)
 ) = range(len(MODEL))

# how a scenario sets the model's use (table [controller]; they serve every observer and controller)
USE = (Param("g_band", [0.2, 5.0], "g-hat of observer and controller kept in [lo, hi] x the nominal g_i",
             lo=-1e6, hi=1e6, type="vector", length=2),
       Param("nominal_model", True, "f-hat = the nominal f_i + the RBF network (false: the network alone)",
             type="boolean"))


@njit(cache=True, inline="always")
def friction(m, q, dq):
    """F_i(q_i, dq_i) of Eqs (63)/(64): viscous + position-dependent + Coulomb."""
    return friction_eq63(m[FV], m[FC], m[FP_AMP], m[FP_FREQ], m[FVC], q, dq)


@njit(cache=True, inline="always")
def gravity(m, q):
    """G_i(q_i): a revolute joint's own gravity torque is a sinusoid of q_i."""
    return m[GRAV_SIN] * np.sin(q) + m[GRAV_COS] * np.cos(q) + m[GRAV_CONST]


@njit(cache=True, inline="always")
def f_nominal(m, q, dq):
    """f_i = M_i^-1 (-C_i dq_i - G_i - F_i), Eq (5); C_i = 0 since M_i is constant."""
    if m[USE_NOMINAL] == 0.0:
        return 0.0
    return -(gravity(m, q) + friction(m, q, dq)) / m[M_NOM]


@njit(cache=True, inline="always")
def g_nominal(m):
    """g_i = M_i^-1, Eq (5)."""
    return m[G_NOM]


@njit(cache=True, inline="always")
def clip_g(m, g):
    """Keep g-hat inside [G_LO, G_HI] x g_i so that Eq (48) never divides by ~0."""
    gn = g_nominal(m)
    lo = m[G_LO] * gn
    hi = m[G_HI] * gn
    if g < lo:
        return lo
    if g > hi:
        return hi
    return g


@njit(cache=True, inline="always")
def g_step_allowed(m, g_raw, step):
    """Projection of an adaptation step on g-hat (Eqs 22, 54): refuse a step that pushes it further out of its band.

    ``step`` multiplies non-negative basis functions, so its sign is the sign of the change of g-hat.
    """
    gn = g_nominal(m)
    return not ((g_raw <= m[G_LO] * gn and step < 0.0) or (g_raw >= m[G_HI] * gn and step > 0.0))
