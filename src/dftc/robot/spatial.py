"""Small spatial-algebra helpers of the chain kernels (6-D motion/force vectors, 3 x 3 scalar algebra).

Spatial vectors follow Featherstone: motion ``[ω; v]``, force ``[n; f]``; a
packed spatial inertia is ``(m, h = m c, Ibar[9])`` about the base origin.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, fastmath=False)
def _motion_cross_dot(u, w, f):
    """(u x w) . f for motion vectors u, w and force vector f."""
    c0 = u[1] * w[2] - u[2] * w[1]
    c1 = u[2] * w[0] - u[0] * w[2]
    c2 = u[0] * w[1] - u[1] * w[0]
    c3 = u[1] * w[5] - u[2] * w[4] + u[4] * w[2] - u[5] * w[1]
    c4 = u[2] * w[3] - u[0] * w[5] + u[5] * w[0] - u[3] * w[2]
    c5 = u[0] * w[4] - u[1] * w[3] + u[3] * w[1] - u[4] * w[0]
    return c0 * f[0] + c1 * f[1] + c2 * f[2] + c3 * f[3] + c4 * f[4] + c5 * f[5]


@njit(cache=True, fastmath=False)
def _inertia_apply(I, u, out):
    """out = I u for a packed spatial inertia I = (m, h[3], Ibar[9])."""
    m = I[0]
    h0 = I[1]
    h1 = I[2]
    h2 = I[3]
    w0 = u[0]
    w1 = u[1]
    w2 = u[2]
    v0 = u[3]
    v1 = u[4]
    v2 = u[5]
    out[0] = I[4] * w0 + I[5] * w1 + I[6] * w2 + (h1 * v2 - h2 * v1)
    out[1] = I[7] * w0 + I[8] * w1 + I[9] * w2 + (h2 * v0 - h0 * v2)
    out[2] = I[10] * w0 + I[11] * w1 + I[12] * w2 + (h0 * v1 - h1 * v0)
    out[3] = m * v0 - (h1 * w2 - h2 * w1)
    out[4] = m * v1 - (h2 * w0 - h0 * w2)
    out[5] = m * v2 - (h0 * w1 - h1 * w0)


@njit(cache=True, fastmath=False)
def _dot6(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@njit(cache=True, fastmath=False, inline="always")
def _rodrigues(a0, a1, a2, angle):
    """Rot(axis, angle) by Rodrigues' formula, row by row (axis a unit vector)."""
    s = np.sin(angle)
    c = np.cos(angle)
    t = 1.0 - c
    return (c + t * a0 * a0, t * a0 * a1 - s * a2, t * a0 * a2 + s * a1,
            t * a0 * a1 + s * a2, c + t * a1 * a1, t * a1 * a2 - s * a0,
            t * a0 * a2 - s * a1, t * a1 * a2 + s * a0, c + t * a2 * a2)


# Scalar 3 x 3 algebra for the unrolled ABA (aba.py): matrices are 9 numbers row by row, and each
# sum is taken in the same order everywhere (bit-identical to writing it out).
@njit(cache=True, fastmath=False, inline="always")
def _mat3_mul(a, b):
    """A B for 9-tuples."""
    return (a[0] * b[0] + a[1] * b[3] + a[2] * b[6], a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
            a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
            a[3] * b[0] + a[4] * b[3] + a[5] * b[6], a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
            a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
            a[6] * b[0] + a[7] * b[3] + a[8] * b[6], a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
            a[6] * b[2] + a[7] * b[5] + a[8] * b[8])


@njit(cache=True, fastmath=False, inline="always")
def _mat3_vec(a, x0, x1, x2):
    """A x for a 9-tuple A."""
    return (a[0] * x0 + a[1] * x1 + a[2] * x2, a[3] * x0 + a[4] * x1 + a[5] * x2,
            a[6] * x0 + a[7] * x1 + a[8] * x2)


@njit(cache=True, fastmath=False, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    """a x b."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
