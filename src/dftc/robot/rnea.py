"""Inverse dynamics by Featherstone's recursive Newton-Euler algorithm (RNEA): Eq (1) torques and G(q)."""

from __future__ import annotations

from numba import njit

from .kinematics import _kinematics_and_inertias
from .spatial import _dot6, _inertia_apply
from .workspace import _offsets


@njit(cache=True, fastmath=False)
def _rnea_core(q, dq, ddq, use_dq, use_ddq, gravity, tau_out, work):
    """RNEA on the kinematics/inertias already stored in ``work``."""
    n = q.shape[0]
    _, _, o_s, o_ib, _, o_v, o_a, o_f, _, _, _, _, _ = _offsets(n)
    S = work[o_s : o_s + 6 * n].reshape((n, 6))
    Ib = work[o_ib : o_ib + 13 * n].reshape((n, 13))
    v = work[o_v : o_v + 6 * n].reshape((n, 6))
    a = work[o_a : o_a + 6 * n].reshape((n, 6))
    f = work[o_f : o_f + 6 * n].reshape((n, 6))
    for i in range(n):
        qd = dq[i] if use_dq else 0.0
        qdd = ddq[i] if use_ddq else 0.0
        if i == 0:
            for k in range(6):
                v[0, k] = S[0, k] * qd
                a[0, k] = S[0, k] * qdd
            # base acceleration -g (fictitious upward acceleration)
            a[0, 3] -= gravity[0]
            a[0, 4] -= gravity[1]
            a[0, 5] -= gravity[2]
        else:
            for k in range(6):
                v[i, k] = v[i - 1, k] + S[i, k] * qd
                a[i, k] = a[i - 1, k] + S[i, k] * qdd
        if qd != 0.0:
            # a += (v_i x S_i) qd
            vi = v[i]
            si = S[i]
            a[i, 0] += qd * (vi[1] * si[2] - vi[2] * si[1])
            a[i, 1] += qd * (vi[2] * si[0] - vi[0] * si[2])
            a[i, 2] += qd * (vi[0] * si[1] - vi[1] * si[0])
            a[i, 3] += qd * (vi[1] * si[5] - vi[2] * si[4] + vi[4] * si[2] - vi[5] * si[1])
            a[i, 4] += qd * (vi[2] * si[3] - vi[0] * si[5] + vi[5] * si[0] - vi[3] * si[2])
            a[i, 5] += qd * (vi[0] * si[4] - vi[1] * si[3] + vi[3] * si[1] - vi[4] * si[0])
        # f_i = I a + v x* (I v)
        _inertia_apply(Ib[i], a[i], f[i])
        if use_dq:
            # [n; l] = I v
            Ii = Ib[i]
            vi = v[i]
            m = Ii[0]
            h0 = Ii[1]
            h1 = Ii[2]
            h2 = Ii[3]
            w0 = vi[0]
            w1 = vi[1]
            w2 = vi[2]
            u0 = vi[3]
            u1 = vi[4]
            u2 = vi[5]
            n0 = Ii[4] * w0 + Ii[5] * w1 + Ii[6] * w2 + (h1 * u2 - h2 * u1)
            n1 = Ii[7] * w0 + Ii[8] * w1 + Ii[9] * w2 + (h2 * u0 - h0 * u2)
            n2 = Ii[10] * w0 + Ii[11] * w1 + Ii[12] * w2 + (h0 * u1 - h1 * u0)
            l0 = m * u0 - (h1 * w2 - h2 * w1)
            l1 = m * u1 - (h2 * w0 - h0 * w2)
            l2 = m * u2 - (h0 * w1 - h1 * w0)
            # [w; u] x* [n; l] = [w x n + u x l; w x l]
            f[i, 0] += w1 * n2 - w2 * n1 + u1 * l2 - u2 * l1
            f[i, 1] += w2 * n0 - w0 * n2 + u2 * l0 - u0 * l2
            f[i, 2] += w0 * n1 - w1 * n0 + u0 * l1 - u1 * l0
            f[i, 3] += w1 * l2 - w2 * l1
            f[i, 4] += w2 * l0 - w0 * l2
            f[i, 5] += w0 * l1 - w1 * l0
    for i in range(n - 1, -1, -1):
        tau_out[i] = _dot6(S[i], f[i])
        if i > 0:
            for k in range(6):
                f[i - 1, k] += f[i, k]


@njit(cache=True, fastmath=False)
def rnea(R0, p0, axis, mass, com, inertia, gravity, armature, q, dq, ddq, tau_out, work):
    """Inverse dynamics by recursive Newton-Euler: tau = (M(q) + diag(armature)) q̈ + C(q, q̇) q̇ + G(q).

    Left-hand side of Eq (1) without friction; the armature term
    armature_i q̈_i is added to every joint torque.  ``gravity`` is the (3,)
    gravitational acceleration in the base frame, applied as the base
    acceleration -gravity; pass ``np.zeros(3)`` to evaluate without gravity
    (e.g. ``rnea(..., zeros3, armature, q, dq, zeros_n, ...)`` is the Coriolis /
    centripetal vector C(q, q̇) q̇).  Writes ``tau_out`` (n,); ``work`` has
    length ``workspace_size(n)``.
    """
    _kinematics_and_inertias(R0, p0, axis, mass, com, inertia, q, work)
    _rnea_core(q, dq, ddq, True, True, gravity, tau_out, work)
    for i in range(q.shape[0]):
        tau_out[i] += armature[i] * ddq[i]


@njit(cache=True, fastmath=False)
def gravity_vector(R0, p0, axis, mass, com, inertia, gravity, q, G_out, work):
    """Gravity torques G(q) of Eq (1) (= RNEA with q̇ = q̈ = 0); writes ``G_out`` (n,)."""
    _kinematics_and_inertias(R0, p0, axis, mass, com, inertia, q, work)
    _rnea_core(q, q, q, False, False, gravity, G_out, work)
