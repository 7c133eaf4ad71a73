"""Closed-form dynamics of the paper's configuration A: a 2-link vertical-plane arm.

Eq (1) of the paper, M(q) q̈ + C(q, q̇) q̇ + G(q) + F(q, q̇) = u, without the
friction F (added elsewhere).  Joint angles are measured from the upright
position (both links pointing up at q = 0), q2 relative to link 1.  With

    a = m1 lc1² + I1 + m2 (l1² + lc2²) + I2,   b = m2 l1 lc2,   d = m2 lc2² + I2,
    h = -b sin q2,

the model is

    M11 = a + 2 b cos q2,   M12 = M21 = d + b cos q2,   M22 = d,
    C11 = h q̇2,   C12 = h (q̇1 + q̇2),   C21 = -h q̇1,   C22 = 0,
    G1 = -(m1 lc1 + m2 l1) g sin q1 - m2 lc2 g sin(q1 + q2),
    G2 = -m2 lc2 g sin(q1 + q2),

which for the paper's values (see :func:`config_a_params`) gives
M11 = 0.6066 + 0.36 cos q2, M12 = 0.1233 + 0.18 cos q2, M22 = 0.1233,
h = -0.18 sin q2, G1 = -17.64 sin q1 - 5.88 sin(q1 + q2),
G2 = -5.88 sin(q1 + q2).

``params`` is a float64 array ordered (m1, lc1, I1, l1, m2, lc2, I2, g):
link masses [kg], distances joint -> centre of mass [m], inertias about the
centre of mass [kg m²], length of link 1 [m] and gravity [m/s²].  I1 and I2
are the moments about the axis normal to the plane of motion.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .chain import Chain, Link

__all__ = [
    "PARAM_NAMES",
    "config_a_params",
    "config_a_chain",
    "two_link_M",
    "two_link_C",
    "two_link_G",
    "two_link_forward_dynamics",
    "two_link_potential_energy",
]

#: Order of the entries of ``params``.
PARAM_NAMES = ("m1", "lc1", "I1", "l1", "m2", "lc2", "I2", "g")


def config_a_params() -> np.ndarray:
    """Paper's configuration A: m1=4.5, lc1=0.2, I1=0.0333, l1=0.3, m2=3, lc2=0.2, I2=0.0033, g=9.8."""
    return np.array([4.5, 0.2, 0.0333, 0.3, 3.0, 0.2, 0.0033, 9.8], dtype=np.float64)


def config_a_chain(params=None, *, minor_inertia: float = 1e-4) -> Chain:
    """Configuration A as a :class:`Chain` (both axes +z, links along +y at q = 0).

    Gravity is (0, -g, 0); joint 2 sits at (0, l1, 0) in link 1's frame; the
    centres of mass are (0, lc, 0).  The inertia about the com is
    diag(I, ``minor_inertia``, I): the moment about z is the planar one, the
    moment about the link axis (y) is a small rod-radius term and the moment
    about x equals I, which keeps the tensor physical (triangle inequality);
    the x and y moments do not affect motion in the x-y plane.
    """
    p = config_a_params() if params is None else np.asarray(params, dtype=np.float64)
    m1, lc1, I1, l1, m2, lc2, I2, g = (float(v) for v in p)
    z3 = np.zeros(3)
    ez = np.array([0.0, 0.0, 1.0])
    link1 = Link(
        origin_xyz=z3,
        origin_rpy=z3,
        axis=ez,
        mass=m1,
        com=np.array([0.0, lc1, 0.0]),
        inertia=np.diag([I1, minor_inertia, I1]),
    )
    link2 = Link(
        origin_xyz=np.array([0.0, l1, 0.0]),
        origin_rpy=z3,
        axis=ez,
        mass=m2,
        com=np.array([0.0, lc2, 0.0]),
        inertia=np.diag([I2, minor_inertia, I2]),
    )
    return Chain(links=(link1, link2), gravity=np.array([0.0, -g, 0.0]), name="config_a")


@njit(cache=True, fastmath=False)
def two_link_M(params, q, M_out):
    """Mass matrix M(q) of Eq (1) for the 2-link arm; writes ``M_out`` (2, 2)."""
    m1 = params[0]
    lc1 = params[1]
    I1 = params[2]
    l1 = params[3]
    m2 = params[4]
    lc2 = params[5]
    I2 = params[6]
    a = m1 * lc1 * lc1 + I1 + m2 * (l1 * l1 + lc2 * lc2) + I2
    b = m2 * l1 * lc2
    d = m2 * lc2 * lc2 + I2
    c2 = np.cos(q[1])
    M_out[0, 0] = a + 2.0 * b * c2
    M_out[0, 1] = d + b * c2
    M_out[1, 0] = d + b * c2
    M_out[1, 1] = d


@njit(cache=True, fastmath=False)
def two_link_C(params, q, dq, C_out):
    """Coriolis/centripetal matrix C(q, q̇) of Eq (1) (Ṁ − 2C skew); writes ``C_out`` (2, 2)."""
    h = -params[4] * params[3] * params[5] * np.sin(q[1])
    C_out[0, 0] = h * dq[1]
    C_out[0, 1] = h * (dq[0] + dq[1])
    C_out[1, 0] = -h * dq[0]
    C_out[1, 1] = 0.0


@njit(cache=True, fastmath=False)
def two_link_G(params, q, G_out):
    """Gravity vector G(q) of Eq (1) (angles from the upright); writes ``G_out`` (2,)."""
    m1 = params[0]
    lc1 = params[1]
    l1 = params[3]
    m2 = params[4]
    lc2 = params[5]
    g = params[7]
    s12 = np.sin(q[0] + q[1])
    G_out[0] = -(m1 * lc1 + m2 * l1) * g * np.sin(q[0]) - m2 * lc2 * g * s12
    G_out[1] = -m2 * lc2 * g * s12


@njit(cache=True, fastmath=False, inline="always")
def two_link_forward_dynamics(params, q, dq, tau, ddq_out):
    """q̈ = M(q)^{-1} (tau − C(q, q̇) q̇ − G(q)) of Eq (1) without friction (explicit 2x2 inverse)."""
    m1 = params[0]
    lc1 = params[1]
    I1 = params[2]
    l1 = params[3]
    m2 = params[4]
    lc2 = params[5]
    I2 = params[6]
    g = params[7]
    a = m1 * lc1 * lc1 + I1 + m2 * (l1 * l1 + lc2 * lc2) + I2
    b = m2 * l1 * lc2
    d = m2 * lc2 * lc2 + I2
    c2 = np.cos(q[1])
    s2 = np.sin(q[1])
    M11 = a + 2.0 * b * c2
    M12 = d + b * c2
    M22 = d
    h = -b * s2
    s12 = np.sin(q[0] + q[1])
    G1 = -(m1 * lc1 + m2 * l1) * g * np.sin(q[0]) - m2 * lc2 * g * s12
    G2 = -m2 * lc2 * g * s12
    r1 = tau[0] - (h * dq[1] * dq[0] + h * (dq[0] + dq[1]) * dq[1]) - G1
    r2 = tau[1] - (-h * dq[0] * dq[0]) - G2
    det = M11 * M22 - M12 * M12
    ddq_out[0] = (M22 * r1 - M12 * r2) / det
    ddq_out[1] = (M11 * r2 - M12 * r1) / det


@njit(cache=True, fastmath=False)
def two_link_potential_energy(params, q):
    """Potential energy with ∂V/∂q = G(q): g[(m1 lc1 + m2 l1) cos q1 + m2 lc2 cos(q1 + q2)]."""
    m1 = params[0]
    lc1 = params[1]
    l1 = params[3]
    m2 = params[4]
    lc2 = params[5]
    g = params[7]
    return g * ((m1 * lc1 + m2 * l1) * np.cos(q[0]) + m2 * lc2 * np.cos(q[0] + q[1]))
