"""Coriolis matrix C(q, q̇) of Eq (1) from Christoffel symbols of the analytic ∂M/∂q (CRBA composites)."""

from __future__ import annotations

from numba import njit

from .crba import _composite_core
from .kinematics import _kinematics_and_inertias
from .spatial import _inertia_apply, _motion_cross_dot
from .workspace import _offsets


@njit(cache=True, fastmath=False)
def _dmass_core(n, dM, work):
    """dM[i, j, k] = dM_ij/dq_k, analytic, from S and the composite inertias."""
    _, _, o_s, _, o_ic, o_v, o_a, _, o_F, _, _, _, _ = _offsets(n)
    S = work[o_s : o_s + 6 * n].reshape((n, 6))
    Ic = work[o_ic : o_ic + 13 * n].reshape((n, 13))
    F = work[o_F : o_F + 6 * n].reshape((n, 6))
    # two 6-vector scratch buffers in the (here unused) velocity/acceleration blocks
    t1 = work[o_v : o_v + 6]
    t2 = work[o_a : o_a + 6]
    for i in range(n):
        for j in range(i, n):
            for k in range(n):
                if k <= i:
                    d = 0.0
                elif k <= j:
                    # i < k <= j: (S_i x S_k) . (Ic_j S_j)
                    d = _motion_cross_dot(S[i], S[k], F[j])
                else:
                    # k > j: (S_i x S_k) . (Ic_k S_j) + (S_j x S_k) . (Ic_k S_i)
                    _inertia_apply(Ic[k], S[j], t1)
                    _inertia_apply(Ic[k], S[i], t2)
                    d = _motion_cross_dot(S[i], S[k], t1) + _motion_cross_dot(S[j], S[k], t2)
                dM[i, j, k] = d
                dM[j, i, k] = d


@njit(cache=True, fastmath=False)
def mass_matrix_derivatives(R0, p0, axis, mass, com, inertia, q, dM_out, work):
    """Analytic partial derivatives dM_out[i, j, k] = ∂M_ij/∂q_k of the mass matrix of Eq (1).

    For a serial chain with motion subspaces S_i and composite inertias
    Ic_j (base frame), and i <= j: ∂M_ij/∂q_k = 0 for k <= i,
    (S_i × S_k)·(Ic_j S_j) for i < k <= j, and
    (S_i × S_k)·(Ic_k S_j) + (S_j × S_k)·(Ic_k S_i) for k > j.  The armature
    is constant and does not enter.
    """
    n = q.shape[0]
    _, _, _, _, _, _, _, _, _, o_m, _, _, _ = _offsets(n)
    Mw = work[o_m : o_m + n * n].reshape((n, n))
    _kinematics_and_inertias(R0, p0, axis, mass, com, inertia, q, work)
    _composite_core(n, Mw, work)
    _dmass_core(n, dM_out, work)


@njit(cache=True, fastmath=False)
def coriolis_matrix(R0, p0, axis, mass, com, inertia, q, dq, C_out, work):
    """Coriolis/centripetal matrix C(q, q̇) of Eq (1) from Christoffel symbols.

    C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k with the analytic
    mass-matrix derivatives of :func:`mass_matrix_derivatives`; C q̇ equals the
    velocity terms of RNEA and Ṁ − 2C is skew-symmetric (the constant armature
    does not enter C).  Writes ``C_out`` (n, n).
    """
    n = q.shape[0]
    _, _, _, _, _, _, _, _, _, o_m, _, _, o_dm = _offsets(n)
    Mw = work[o_m : o_m + n * n].reshape((n, n))
    dM = work[o_dm : o_dm + n * n * n].reshape((n, n, n))
    _kinematics_and_inertias(R0, p0, axis, mass, com, inertia, q, work)
    _composite_core(n, Mw, work)
    _dmass_core(n, dM, work)
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += (dM[i, j, k] + dM[i, k, j] - dM[j, k, i]) * dq[k]
            C_out[i, j] = 0.5 * acc
