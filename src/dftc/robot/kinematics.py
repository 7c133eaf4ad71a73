"""Forward kinematics of the chain: link frames, joint motion subspaces and body spatial inertias."""

from __future__ import annotations

from numba import njit

from .spatial import _rodrigues
from .workspace import _offsets


@njit(cache=True, fastmath=False)
def forward_kinematics(R0, p0, axis, q, Rw_out, pw_out):
    """World rotation Rw_out[i] (n,3,3) and origin pw_out[i] (n,3) of every link frame."""
    n = q.shape[0]
    for i in range(n):
        # Rodrigues rotation about the joint axis
        E00, E01, E02, E10, E11, E12, E20, E21, E22 = _rodrigues(axis[i, 0], axis[i, 1], axis[i, 2], q[i])
        # A = Rparent R0_i, P = pparent + Rparent p0_i
        if i == 0:
            for r in range(3):
                for k in range(3):
                    Rw_out[0, r, k] = R0[0, r, k]
                pw_out[0, r] = p0[0, r]
        else:
            for r in range(3):
                acc = pw_out[i - 1, r]
                for k in range(3):
                    acc += Rw_out[i - 1, r, k] * p0[i, k]
                pw_out[i, r] = acc
                for k in range(3):
                    Rw_out[i, r, k] = (
                        Rw_out[i - 1, r, 0] * R0[i, 0, k]
                        + Rw_out[i - 1, r, 1] * R0[i, 1, k]
                        + Rw_out[i - 1, r, 2] * R0[i, 2, k]
                    )
        for r in range(3):
            x0 = Rw_out[i, r, 0]
            x1 = Rw_out[i, r, 1]
            x2 = Rw_out[i, r, 2]
            Rw_out[i, r, 0] = x0 * E00 + x1 * E10 + x2 * E20
            Rw_out[i, r, 1] = x0 * E01 + x1 * E11 + x2 * E21
            Rw_out[i, r, 2] = x0 * E02 + x1 * E12 + x2 * E22


@njit(cache=True, fastmath=False)
def _kinematics_and_inertias(R0, p0, axis, mass, com, inertia, q, work):
    """Fill Rw, pw, S and the body spatial inertias Ib in the workspace."""
    n = q.shape[0]
    o_rw, o_pw, o_s, o_ib, _, _, _, _, _, _, _, _, _ = _offsets(n)
    Rw = work[o_rw : o_rw + 9 * n].reshape((n, 3, 3))
    pw = work[o_pw : o_pw + 3 * n].reshape((n, 3))
    S = work[o_s : o_s + 6 * n].reshape((n, 6))
    Ib = work[o_ib : o_ib + 13 * n].reshape((n, 13))
    forward_kinematics(R0, p0, axis, q, Rw, pw)
    for i in range(n):
        # joint axis in the world (the joint rotation leaves it unchanged)
        z0 = Rw[i, 0, 0] * axis[i, 0] + Rw[i, 0, 1] * axis[i, 1] + Rw[i, 0, 2] * axis[i, 2]
        z1 = Rw[i, 1, 0] * axis[i, 0] + Rw[i, 1, 1] * axis[i, 1] + Rw[i, 1, 2] * axis[i, 2]
        z2 = Rw[i, 2, 0] * axis[i, 0] + Rw[i, 2, 1] * axis[i, 1] + Rw[i, 2, 2] * axis[i, 2]
        px = pw[i, 0]
        py = pw[i, 1]
        pz = pw[i, 2]
        S[i, 0] = z0
        S[i, 1] = z1
        S[i, 2] = z2
        S[i, 3] = py * z2 - pz * z1
        S[i, 4] = pz * z0 - px * z2
        S[i, 5] = px * z1 - py * z0
        # centre of mass in the world
        c0 = px + Rw[i, 0, 0] * com[i, 0] + Rw[i, 0, 1] * com[i, 1] + Rw[i, 0, 2] * com[i, 2]
        c1 = py + Rw[i, 1, 0] * com[i, 0] + Rw[i, 1, 1] * com[i, 1] + Rw[i, 1, 2] * com[i, 2]
        c2 = pz + Rw[i, 2, 0] * com[i, 0] + Rw[i, 2, 1] * com[i, 1] + Rw[i, 2, 2] * com[i, 2]
        m = mass[i]
        Ib[i, 0] = m
        Ib[i, 1] = m * c0
        Ib[i, 2] = m * c1
        Ib[i, 3] = m * c2
        # Ibar = Rw Ic Rw^T + m (|c|^2 1 - c c^T)
        cc = c0 * c0 + c1 * c1 + c2 * c2
        for r in range(3):
            for k in range(3):
                acc = 0.0
                for u in range(3):
                    tmp = (
                        inertia[i, u, 0] * Rw[i, k, 0]
                        + inertia[i, u, 1] * Rw[i, k, 1]
                        + inertia[i, u, 2] * Rw[i, k, 2]
                    )
                    acc += Rw[i, r, u] * tmp
                Ib[i, 4 + 3 * r + k] = acc
        Ib[i, 4] += m * (cc - c0 * c0)
        Ib[i, 5] -= m * c0 * c1
        Ib[i, 6] -= m * c0 * c2
        Ib[i, 7] -= m * c1 * c0
        Ib[i, 8] += m * (cc - c1 * c1)
        Ib[i, 9] -= m * c1 * c2
        Ib[i, 10] -= m * c2 * c0
        Ib[i, 11] -= m * c2 * c1
        Ib[i, 12] += m * (cc - c2 * c2)
