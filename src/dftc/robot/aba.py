"""Forward dynamics of Eq (1) by Featherstone's articulated-body algorithm (ABA), O(n).

Base coordinates: every spatial quantity is expressed in the base frame at the
base origin, so that the articulated inertia of a subtree is added to its
parent without a change of frame.  Three passes:

1. outward: link frames, motion subspaces S_i, body inertias I_i,
   velocities v_i, velocity-product accelerations c_i = v_i × S_i q̇_i and
   bias forces p_i = v_i ×* I_i v_i;
2. inward: articulated inertias I^A_i = I_i + Σ_child (I^A - U D^-1 U^T),
   U_i = I^A_i S_i, D_i = S_i^T U_i + armature_i,
   u_i = tau_i - S_i^T p^A_i, with p^A_i = p_i + Σ_child (p^A + I^a c + U D^-1 u);
3. outward: a_i = a_{i-1} + c_i + S_i q̈_i, q̈_i = D_i^-1 (u_i - U_i^T (a_{i-1} + c_i)),
   starting from the base acceleration -gravity.

Everything is unrolled to scalars: the running articulated inertia (a
symmetric 6 × 6 matrix, 21 numbers) and its bias force stay in local
variables, and the per-link values a later pass needs go to the workspace.
The helpers are inlined (``inline="always"``) into one compiled function; the
inward pass stays in its body, where its array accesses compile as they would
written out (an inlined helper taking the arrays would add reference counting).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .spatial import _cross, _mat3_mul, _mat3_vec, _rodrigues
from .workspace import _offsets


@njit(cache=True, fastmath=False, inline="always")
def _artic_apply(A00, A01, A02, A11, A12, A22, B00, B01, B02, B10, B11, B12, B20, B21, B22,
                 C00, C01, C02, C11, C12, C22, x0, x1, x2, x3, x4, x5):
    """[[A, B], [B^T, C]] x for the articulated inertia (A, C symmetric)."""
    return ((A00 * x0 + A01 * x1 + A02 * x2) + (B00 * x3 + B01 * x4 + B02 * x5),
            (A01 * x0 + A11 * x1 + A12 * x2) + (B10 * x3 + B11 * x4 + B12 * x5),
            (A02 * x0 + A12 * x1 + A22 * x2) + (B20 * x3 + B21 * x4 + B22 * x5),
            (B00 * x0 + B10 * x1 + B20 * x2) + (C00 * x3 + C01 * x4 + C02 * x5),
            (B01 * x0 + B11 * x1 + B21 * x2) + (C01 * x3 + C11 * x4 + C12 * x5),
            (B02 * x0 + B12 * x1 + B22 * x2) + (C02 * x3 + C12 * x4 + C22 * x5))


@njit(cache=True, fastmath=False, inline="always")
def _downdate(A00, A01, A02, A11, A12, A22, B00, B01, B02, B10, B11, B12, B20, B21, B22,
              C00, C01, C02, C11, C12, C22, U0, U1, U2, U3, U4, U5, iD):
    """I^A - U D^-1 U^T for the articulated inertia [[A, B], [B^T, C]] (A, C symmetric)."""
    W0 = U0 * iD
    W1 = U1 * iD
    W2 = U2 * iD
    W3 = U3 * iD
    W4 = U4 * iD
    W5 = U5 * iD
    return (A00 - U0 * W0, A01 - U0 * W1, A02 - U0 * W2, A11 - U1 * W1, A12 - U1 * W2, A22 - U2 * W2,
            B00 - U0 * W3, B01 - U0 * W4, B02 - U0 * W5,
            B10 - U1 * W3, B11 - U1 * W4, B12 - U1 * W5,
            B20 - U2 * W3, B21 - U2 * W4, B22 - U2 * W5,
            C00 - U3 * W3, C01 - U3 * W4, C02 - U3 * W5, C11 - U4 * W4, C12 - U4 * W5, C22 - U5 * W5)


@njit(cache=True, fastmath=False, inline="always")
def _body_inertia(R, px, py, pz, m, com, inertia, i):
    """Body inertia of link ``i`` about the base origin (link frame R at p): h = m c and the upper
    triangle of Ibar = R Ic R^T + m (|c|^2 1 - c c^T)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
    c0, c1, c2 = _mat3_vec(R, com[i, 0], com[i, 1], com[i, 2])
    c0 += px
    c1 += py
    c2 += pz
    J00 = inertia[i, 0, 0]
    J01 = inertia[i, 0, 1]
    J02 = inertia[i, 0, 2]
    J11 = inertia[i, 1, 1]
    J12 = inertia[i, 1, 2]
    J22 = inertia[i, 2, 2]
    T00, T01, T02, T10, T11, T12, T20, T21, T22 = _mat3_mul(R, (J00, J01, J02, J01, J11, J12, J02, J12, J22))
    h0 = m * c0
    h1 = m * c1
    h2 = m * c2
    I00 = (T00 * r00 + T01 * r01 + T02 * r02) + (h1 * c1 + h2 * c2)
    I01 = (T00 * r10 + T01 * r11 + T02 * r12) - h0 * c1
    I02 = (T00 * r20 + T01 * r21 + T02 * r22) - h0 * c2
    I11 = (T10 * r10 + T11 * r11 + T12 * r12) + (h0 * c0 + h2 * c2)
    I12 = (T10 * r20 + T11 * r21 + T12 * r22) - h1 * c2
    I22 = (T20 * r20 + T21 * r21 + T22 * r22) + (h0 * c0 + h1 * c1)
    return h0, h1, h2, I00, I01, I02, I11, I12, I22


@njit(cache=True, fastmath=False, inline="always")
def _bias_force(m, h0, h1, h2, I00, I01, I02, I11, I12, I22, w0, w1, w2, v0, v1, v2):
    """Bias force p = v ×* (I v) of a body moving with [w; v]."""
    n0, n1, n2 = _mat3_vec((I00, I01, I02, I01, I11, I12, I02, I12, I22), w0, w1, w2)
    t0, t1, t2 = _cross(h0, h1, h2, v0, v1, v2)
    n0 += t0
    n1 += t1
    n2 += t2
    t0, t1, t2 = _cross(h0, h1, h2, w0, w1, w2)
    l0 = m * v0 - t0
    l1 = m * v1 - t1
    l2 = m * v2 - t2
    t0, t1, t2 = _cross(w0, w1, w2, n0, n1, n2)
    u0, u1, u2 = _cross(v0, v1, v2, l0, l1, l2)
    f3, f4, f5 = _cross(w0, w1, w2, l0, l1, l2)
    return t0 + u0, t1 + u1, t2 + u2, f3, f4, f5


@njit(cache=True, fastmath=False, inline="always")
def _outward_pass(R0, p0, axis, mass, com, inertia, q, dq, work, o_s, o_ib, o_c, o_p):
    """Pass 1: link frames, S_i, body inertias I_i, c_i = v_parent × S_i q̇_i and p_i, into ``work``."""
    n = q.shape[0]
    # parent frame (R, p) and parent velocity [w; v]
    R = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    px = 0.0
    py = 0.0
    pz = 0.0
    w0 = 0.0
    w1 = 0.0
    w2 = 0.0
    v0 = 0.0
    v1 = 0.0
    v2 = 0.0
    for i in range(n):
        # joint frame A = R_parent R0_i at P = p_parent + R_parent p0_i
        A = _mat3_mul(R, (R0[i, 0, 0], R0[i, 0, 1], R0[i, 0, 2], R0[i, 1, 0], R0[i, 1, 1], R0[i, 1, 2],
                          R0[i, 2, 0], R0[i, 2, 1], R0[i, 2, 2]))
        e0, e1, e2 = _mat3_vec(R, p0[i, 0], p0[i, 1], p0[i, 2])
        px += e0
        py += e1
        pz += e2
        # joint rotation E = Rot(axis, q_i) (Rodrigues), link frame R = A E
        x0 = axis[i, 0]
        x1 = axis[i, 1]
        x2 = axis[i, 2]
        R = _mat3_mul(A, _rodrigues(x0, x1, x2, q[i]))
        # motion subspace S = [z; p x z], z the joint axis in the base frame
        z0, z1, z2 = _mat3_vec(R, x0, x1, x2)
        s0, s1, s2 = _cross(px, py, pz, z0, z1, z2)
        k = o_s + 6 * i
        work[k] = z0
        work[k + 1] = z1
        work[k + 2] = z2
        work[k + 3] = s0
        work[k + 4] = s1
        work[k + 5] = s2
        # body inertia about the base origin: m, h, the upper triangle of Ibar
        m = mass[i]
        h0, h1, h2, I00, I01, I02, I11, I12, I22 = _body_inertia(R, px, py, pz, m, com, inertia, i)
        k = o_ib + 13 * i
        work[k] = m
        work[k + 1] = h0
        work[k + 2] = h1
        work[k + 3] = h2
        work[k + 4] = I00
        work[k + 5] = I01
        work[k + 6] = I02
        work[k + 7] = I11
        work[k + 8] = I12
        work[k + 9] = I22
        # joint velocity S q̇_i and c_i = v_parent x S q̇_i
        qd = dq[i]
        j0 = z0 * qd
        j1 = z1 * qd
        j2 = z2 * qd
        j3 = s0 * qd
        j4 = s1 * qd
        j5 = s2 * qd
        k = o_c + 6 * i
        work[k], work[k + 1], work[k + 2] = _cross(w0, w1, w2, j0, j1, j2)
        t0, t1, t2 = _cross(w0, w1, w2, j3, j4, j5)
        u0, u1, u2 = _cross(v0, v1, v2, j0, j1, j2)
        work[k + 3] = t0 + u0
        work[k + 4] = t1 + u1
        work[k + 5] = t2 + u2
        w0 += j0
        w1 += j1
        w2 += j2
        v0 += j3
        v1 += j4
        v2 += j5
        k = o_p + 6 * i
        (work[k], work[k + 1], work[k + 2],
         work[k + 3], work[k + 4], work[k + 5]) = _bias_force(m, h0, h1, h2, I00, I01, I02, I11, I12, I22,
                                                              w0, w1, w2, v0, v1, v2)


@njit(cache=True, fastmath=False, inline="always")
def _acceleration_pass(gravity, ddq_out, work, n, o_s, o_c, o_u, o_d, o_x):
    """Pass 3: q̈_i and a_i outward from the base acceleration -gravity."""
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = -gravity[0]
    a4 = -gravity[1]
    a5 = -gravity[2]
    for i in range(n):
        k = o_c + 6 * i
        a0 += work[k]
        a1 += work[k + 1]
        a2 += work[k + 2]
        a3 += work[k + 3]
        a4 += work[k + 4]
        a5 += work[k + 5]
        k = o_u + 6 * i
        qdd = (
            work[o_x + i]
            - ((work[k] * a0 + work[k + 1] * a1 + work[k + 2] * a2)
               + (work[k + 3] * a3 + work[k + 4] * a4 + work[k + 5] * a5))
        ) * work[o_d + i]
        ddq_out[i] = qdd
        k = o_s + 6 * i
        a0 += work[k] * qdd
        a1 += work[k + 1] * qdd
        a2 += work[k + 2] * qdd
        a3 += work[k + 3] * qdd
        a4 += work[k + 4] * qdd
        a5 += work[k + 5] * qdd


@njit(cache=True, fastmath=False)
def forward_dynamics(R0, p0, axis, mass, com, inertia, gravity, armature, q, dq, tau, ddq_out, work):
    """Forward dynamics of Eq (1) without friction by ABA, O(n):

        q̈ = (M(q) + diag(armature))^{-1} (tau - C(q, q̇) q̇ - G(q)).

    ``work`` has length ``workspace_size(n)``; nothing is allocated.  Writes
    ``ddq_out`` (n,); if an articulated inertia D_i is not positive (e.g. a
    non-finite q) every entry is NaN, which the caller detects (it raises
    nothing inside compiled code).
    """
    n = q.shape[0]
    _, _, o_s, o_ib, _, o_c, o_p, o_u, _, _, o_d, o_x, _ = _offsets(n)
    _outward_pass(R0, p0, axis, mass, com, inertia, q, dq, work, o_s, o_ib, o_c, o_p)
    # pass 2, inward.  The articulated inertia [[A, B], [B^T, C]] (A, C symmetric) and bias force P
    # of link i; on entry they hold the child's contribution I^a, p^a (zero for the tip).
    A00 = A01 = A02 = A11 = A12 = A22 = 0.0
    B00 = B01 = B02 = B10 = B11 = B12 = B20 = B21 = B22 = 0.0
    C00 = C01 = C02 = C11 = C12 = C22 = 0.0
    P0 = P1 = P2 = P3 = P4 = P5 = 0.0
    for i in range(n - 1, -1, -1):
        # add the body inertia: A += Ibar, B += [h]x, C += m 1
        k = o_ib + 13 * i
        m = work[k]
        h0 = work[k + 1]
        h1 = work[k + 2]
        h2 = work[k + 3]
        A00 += work[k + 4]
        A01 += work[k + 5]
        A02 += work[k + 6]
        A11 += work[k + 7]
        A12 += work[k + 8]
        A22 += work[k + 9]
        B01 -= h2
        B02 += h1
        B10 += h2
        B12 -= h0
        B20 -= h1
        B21 += h0
        C00 += m
        C11 += m
        C22 += m
        k = o_p + 6 * i
        P0 += work[k]
        P1 += work[k + 1]
        P2 += work[k + 2]
        P3 += work[k + 3]
        P4 += work[k + 4]
        P5 += work[k + 5]
        k = o_s + 6 * i
        z0 = work[k]
        z1 = work[k + 1]
        z2 = work[k + 2]
        s0 = work[k + 3]
        s1 = work[k + 4]
        s2 = work[k + 5]
        # U = I^A S, D = S^T U + armature, u = tau - S^T p^A
        U0, U1, U2, U3, U4, U5 = _artic_apply(A00, A01, A02, A11, A12, A22, B00, B01, B02, B10, B11, B12,
                                              B20, B21, B22, C00, C01, C02, C11, C12, C22, z0, z1, z2, s0, s1, s2)
        D = (z0 * U0 + z1 * U1 + z2 * U2) + (s0 * U3 + s1 * U4 + s2 * U5) + armature[i]
        if not D > 0.0:   # not positive (e.g. a non-finite q): no acceleration to give
            for j in range(n):
                ddq_out[j] = np.nan
            return
        iD = 1.0 / D
        ui = tau[i] - ((z0 * P0 + z1 * P1 + z2 * P2) + (s0 * P3 + s1 * P4 + s2 * P5))
        k = o_u + 6 * i
        work[k] = U0
        work[k + 1] = U1
        work[k + 2] = U2
        work[k + 3] = U3
        work[k + 4] = U4
        work[k + 5] = U5
        work[o_d + i] = iD
        work[o_x + i] = ui
        if i > 0:
            # I^a = I^A - U D^-1 U^T, p^a = P + I^a c + U D^-1 u: the parent's share
            (A00, A01, A02, A11, A12, A22, B00, B01, B02, B10, B11, B12, B20, B21, B22,
             C00, C01, C02, C11, C12, C22) = _downdate(A00, A01, A02, A11, A12, A22, B00, B01, B02, B10, B11, B12,
                                                       B20, B21, B22, C00, C01, C02, C11, C12, C22,
                                                       U0, U1, U2, U3, U4, U5, iD)
            k = o_c + 6 * i
            e0 = work[k]
            e1 = work[k + 1]
            e2 = work[k + 2]
            e3 = work[k + 3]
            e4 = work[k + 4]
            e5 = work[k + 5]
            ud = ui * iD
            g0, g1, g2, g3, g4, g5 = _artic_apply(A00, A01, A02, A11, A12, A22, B00, B01, B02, B10, B11, B12,
                                                  B20, B21, B22, C00, C01, C02, C11, C12, C22, e0, e1, e2, e3, e4, e5)
            P0 += g0 + U0 * ud
            P1 += g1 + U1 * ud
            P2 += g2 + U2 * ud
            P3 += g3 + U3 * ud
            P4 += g4 + U4 * ud
            P5 += g5 + U5 * ud
    _acceleration_pass(gravity, ddq_out, work, n, o_s, o_c, o_u, o_d, o_x)
