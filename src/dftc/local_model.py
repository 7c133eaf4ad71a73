"""A joint module's nominal local model: the M_i, G_i, F_i of Eq (2), and f_i, g_i of Eq (5)."""
from __future__ import annotations

import numpy as np
from numba import njit

from . import layout as L
from .robot.friction import friction_eq63


@njit(cache=True, inline="always")
def friction(p, q, dq):
    """F_i(q_i, dq_i) of Eqs (63)/(64): viscous + position-dependent + Coulomb."""
    return friction_eq63(p[L.FV], p[L.FC], p[L.FP_AMP], p[L.FP_FREQ], p[L.FVC], q, dq)


@njit(cache=True, inline="always")
def gravity(p, q):
    """G_i(q_i): a revolute joint's own gravity torque is a sinusoid of q_i."""
    return p[L.GRAV_SIN] * np.sin(q) + p[L.GRAV_COS] * np.cos(q) + p[L.GRAV_CONST]


@njit(cache=True, inline="always")
def f_nominal(p, q, dq):
    """f_i = M_i^-1 (-C_i dq_i - G_i - F_i), Eq (5); C_i = 0 since M_i is constant."""
    if p[L.USE_NOMINAL] == 0.0:
        return 0.0
    return -(gravity(p, q) + friction(p, q, dq)) / p[L.M_NOM]


@njit(cache=True, inline="always")
def g_nominal(p):
    """g_i = M_i^-1, Eq (5)."""
    return p[L.G_NOM]


@njit(cache=True, inline="always")
def clip_g(p, g):
    """Keep g-hat inside [G_LO, G_HI] x g_i so that Eq (48) never divides by ~0."""
    gn = g_nominal(p)
    lo = p[L.G_LO] * gn
    hi = p[L.G_HI] * gn
    if g < lo:
        return lo
    if g > hi:
        return hi
    return g


@njit(cache=True, inline="always")
def g_step_allowed(p, g_raw, step):
    """Projection of an adaptation step on g-hat (Eqs 22, 54): refuse a step that pushes it further out of its band.

    ``step`` multiplies non-negative basis functions, so its sign is the sign of the change of g-hat.
    """
    gn = g_nominal(p)
    return not ((g_raw <= p[L.G_LO] * gn and step < 0.0) or (g_raw >= p[L.G_HI] * gn and step > 0.0))
