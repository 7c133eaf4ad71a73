"""Joint-space inertia matrix M(q) of Eq (1) by the composite-rigid-body algorithm (CRBA)."""

from __future__ import annotations

from numba import njit

from .kinematics import _kinematics_and_inertias
from .spatial import _dot6, _inertia_apply
from .workspace import _offsets


@njit(cache=True, fastmath=False)
def _composite_core(n, M_out, work):
    """Composite inertias Ic, F_j = Ic_j S_j and M_ij = S_i . F_j (needs kinematics)."""
    _, _, o_s, o_ib, o_ic, _, _, _, o_F, _, _, _, _ = _offsets(n)
    S = work[o_s : o_s + 6 * n].reshape((n, 6))
    Ib = work[o_ib : o_ib + 13 * n].reshape((n, 13))
    Ic = work[o_ic : o_ic + 13 * n].reshape((n, 13))
    F = work[o_F : o_F + 6 * n].reshape((n, 6))
    for j in range(n - 1, -1, -1):
        for k in range(13):
            Ic[j, k] = Ib[j, k]
        if j < n - 1:
            for k in range(13):
                Ic[j, k] += Ic[j + 1, k]
        _inertia_apply(Ic[j], S[j], F[j])
    for j in range(n):
        for i in range(j + 1):
            mij = _dot6(S[i], F[j])
            M_out[i, j] = mij
            M_out[j, i] = mij


@njit(cache=True, fastmath=False)
def mass_matrix(R0, p0, axis, mass, com, inertia, armature, q, M_out, work):
    """Joint-space inertia matrix M(q) + diag(armature) of Eq (1) by the composite-rigid-body algorithm.

    Writes the full symmetric ``M_out`` (n, n).
    """
    n = q.shape[0]
    _kinematics_and_inertias(R0, p0, axis, mass, com, inertia, q, work)
    _composite_core(n, M_out, work)
    for i in range(n):
        M_out[i, i] += armature[i]
