"""What only a centralized unit can compute: it sees every joint's state and knows the whole model.

Two users, both labelled as not decentralized wherever they are reported:

* observer level ``model_based``: a model-based reference for fault observers that measure no torque
  (q, dq and u of every joint, the exact model). Over one sample period the
  plant with the nominal model predicts dq(t_k) from dq(t_{k-1}) by the trapezoidal rule on the
  fault-free accelerations; the misprediction, times M(q), is the fault torque, low-passed with
  the bandwidth K of the torque-sensor level (docs/derivation.md, D17).
* observer level ``momentum``: the generalized-momentum residual of the whole arm on the nominal model
  (De Luca & Mattone 2003), r = K (M(q) dq - p0 - int (u + C^T dq - G - F + r) dt), a first-order lag
  of the fault torque with bandwidth K that needs no acceleration (D25, ``momentum_residual``).
* controller ``computed_torque`` with the nominal model: u = M(q) (ddq_d + KD de + KP e) + C dq + G + F.

All use the fault-free accelerations a(q, dq, tau) = a0 + M^-1 tau of Eq (1), which the plant
gives column by column (it is linear in tau). Nothing here raises: where M(q)^-1 is not positive
definite or not finite (a diverging state) the results are NaN, and the loop stops on the
non-finite command or estimate they give.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from dftc.engine import layout as L
from ..robot.chain import _cholesky_solve_inplace
from ..robot.plant import accelerations, mass_matrix_rate


@njit(cache=True, error_model="numpy")
def free_motion(plant_cf, plant_chain, work, friction, q, dq, tau, col, a0, Minv):
    """a0 = ddq at zero torque (friction, Coriolis and gravity only) and the columns of M(q)^-1."""
    n = q.shape[0]
    for i in range(n):
        tau[i] = 0.0
    for j in range(-1, n):          # j = -1: zero torque; then a unit torque on joint j
        if j >= 0:
            tau[j] = 1.0
        accelerations(plant_cf, plant_chain, work, friction, q, dq, tau, col)
        if j < 0:
            for i in range(n):
                a0[i] = col[i]
        else:
            tau[j] = 0.0
            for i in range(n):
                Minv[i, j] = col[i] - a0[i]


@njit(cache=True, error_model="numpy")
def invert_spd(Minv, A, e, col, M):
    """M = (M^-1)^-1 column by column (Cholesky; n is a handful of joints); A, e, col are work."""
    n = Minv.shape[0]
    for j in range(n):
        for i in range(n):
            e[i] = 0.0
            for k in range(n):
                A[i, k] = Minv[i, k]
        e[j] = 1.0
        _cholesky_solve_inplace(A, e, col)
        for i in range(n):
            M[i, j] = col[i]


@njit(cache=True, error_model="numpy")
def before_modules(plant_cf, plant_chain, work, friction, jp, q, dq, u, qd, dqd, ddqd, Ts, first,
                   model_based, central_ctrl, cw, tau, f_hat, u_ct):
    """At a sample, before the modules step: the model terms at (q, dq), then the model-based
    estimate ``f_hat`` (``u`` is the torque held since the last sample) and/or the computed
    torque ``u_ct``. ``cw`` holds the arrays the centralized unit keeps between samples and works in,
    (a0, col, a_prev, dq_prev, res, Minv, M, A): five vectors of n and three n x n (engine/loop.py
    carves them from its arena)."""
    a0, col, a_prev, dq_prev, res, Minv, M, A = cw
    free_motion(plant_cf, plant_chain, work, friction, q, dq, tau, col, a0, Minv)
    invert_spd(Minv, A, res, col, M)
    n = q.shape[0]
    if model_based and not first:
        accel_with(Minv, a0, u, res)         # fault-free acceleration now, with the torque held
        for i in range(n):
            res[i] = (dq[i] - dq_prev[i]) / Ts - 0.5 * (a_prev[i] + res[i])
        for i in range(n):
            raw = 0.0
            for j in range(n):
                raw += M[i, j] * res[j]
            f_hat[i] += jp[i, L.MODEL_BASED_BW] * Ts * (raw - f_hat[i])
    if central_ctrl:    # u = M(q) (v - a0), v_i = ddq_id + KD_i de_i + KP_i e_i: cancels C dq + G + F
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += M[i, j] * (ddqd[j] + jp[j, L.CT_KD] * (dqd[j] - dq[j]) + jp[j, L.CT_KP] * (qd[j] - q[j])
                                  - a0[j])
            u_ct[i] = acc


@njit(cache=True, error_model="numpy")
def after_modules(cw, u, dq):
    """After the modules step: the fault-free acceleration with the torque they issued, and dq,
    for the model-based estimate's next sample."""
    a0, col, a_prev, dq_prev, res, Minv, M, A = cw
    accel_with(Minv, a0, u, a_prev)
    for i in range(dq.shape[0]):
        dq_prev[i] = dq[i]


@njit(cache=True, error_model="numpy")
def accel_with(Minv, a0, u, out):
    """a0 + M^-1 u."""
    n = a0.shape[0]
    for i in range(n):
        acc = a0[i]
        for j in range(n):
            acc += Minv[i, j] * u[j]
        out[i] = acc


@njit(cache=True, error_model="numpy")
def momentum_residual(model_cf, model_chain, work, jp, q, dq, u, Ts, first, cw, mw, r):
    """The momentum residual ``r`` of this sample (D25), after ``before_modules`` left M(q) and
    a0 = M^-1 (-C dq - G - F) at (q, dq) in ``cw``; ``u`` is the torque held since the last sample.

    beta = C^T dq - G - F = dM/dt dq + M a0 (as M a0 = -C dq - G - F and dM/dt = C + C^T). The integral
    I_k = I_{k-1} + Ts (u + (beta_{k-1} + beta_k) / 2 + r_{k-1}) starts at I_0 = p_0 = M(q_0) dq_0, and
    r_k = K_d (M(q_k) dq_k - I_k) with K_d = (1 - exp(-K Ts)) / Ts: a fault torque f constant over the
    periods gives r_k = f (1 - exp(-K t)) at the samples, t from the period it starts in. ``mw`` holds
    (I, beta_{k-1}); ``col`` and ``res`` of ``cw`` are work."""
    a0, col, a_prev, dq_prev, res, Minv, M, A = cw
    mo_int, beta_prev = mw
    n = q.shape[0]
    mass_matrix_rate(model_cf, model_chain, q, dq, A, work, res)
    for i in range(n):
        p = 0.0
        for j in range(n):
            res[i] += M[i, j] * a0[j]
            p += M[i, j] * dq[j]
        col[i] = p
    for i in range(n):
        if first:
            mo_int[i] = col[i]
            r[i] = 0.0
        else:
            mo_int[i] += Ts * (u[i] + 0.5 * (beta_prev[i] + res[i]) + r[i])
            r[i] = -np.expm1(-jp[i, L.MOMENTUM_BW] * Ts) / Ts * (col[i] - mo_int[i])
        beta_prev[i] = res[i]
