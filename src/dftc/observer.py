"""The decentralized sliding-mode observer (DSMO) of ONE joint, Eqs (8)-(26).

It sees its own joint only: the measured q_i, dq_i, the torque command u_i it
issued, and its module's nominal local model. All derivations and every
deviation from the printed equations are in docs/derivation.md:

* adaptation laws (21)-(23) use the signs their Lyapunov function (30) needs
  (the printed signs make V-dot positive);
* sampled adaptation: e_i2 of a sample answers the torque held over the
  previous period, so Eq (22) uses that torque as its regressor;
* the RBF inputs are the measured q_i, dq_i (the observer's own estimates in
  Eq 13 add an avoidable error term to Eq 18);
* f-hat_io is the nominal f_i plus an RBF correction and g-hat_io is kept
  inside a band around the nominal g_i (projection), so Eq (26) never divides
  by ~0;
* theta_ipo is projected onto [0, PO_MAX];
* the fault estimate of Eq (26) adds delta-hat_i to v_i2sigma: delta-hat_i
  integrates e_i2 and would otherwise absorb a lasting fault from the estimate.

The observer step is split in two so that the controller can use the estimate
of the current sample before the observer is propagated with the torque the
controller then issues.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from . import layout as L
from .local_model import clip_g, g_nominal, g_step_allowed
from .rbf import dot, rbf_eval


@njit(cache=True, inline="always")
def observer_estimate(p, x, q, dq, sig_g, kg, thgo):
    """Fault estimate of the current sample: f-hat_ia = g-hat_io^-1 (v_i2sigma + delta-hat_i), Eqs (25)-(26).

    delta-hat_i integrates e_i2 (Eq 24) and so takes over, in time, the constant part of the
    injection that Eq (26) reads; the estimate therefore counts both (docs/derivation.md, D5).

    Returns (f_hat_ia, v_i2sigma, g_hat_io, g_hat_io before projection, e_i2); reads ``x`` only.
    """
    e2 = dq - x[L.X2_HAT]
    v2s = p[L.KAPPA2] * e2 / (abs(e2) + p[L.SIGMA])
    g_raw = g_nominal(p) + dot(x[thgo:thgo + kg], sig_g, kg)
    g_hat = clip_g(p, g_raw)
    return (v2s + x[L.DELTA_HAT]) / g_hat, v2s, g_hat, g_raw, e2


@njit(cache=True, inline="always")
def observer_propagate(p, x, q, dq, u, v2s, g_hat, g_raw, e2, f_nom, sig_f, sig_g, cpo, bpo, sig_po,
                       kf, kg, kpo, thfo, thgo, thpo, Ts):
    """Advance the observer state by one sample period Ts (forward Euler), Eqs (8), (9), (17), (21)-(24).

    ``f_nom`` is the module's nominal f_i(q_i, dq_i) of Eq (5) (local_model.f_nominal).
    """
    e1 = q - x[L.X1_HAT]
    f_hat = f_nom + dot(x[thfo:thfo + kf], sig_f, kf)
    rbf_eval(cpo, bpo, abs(e2), 0.0, sig_po)
    v_i = np.sign(e2) * dot(x[thpo:thpo + kpo], sig_po, kpo)          # Eq (17)
    x1 = x[L.X1_HAT] + Ts * (x[L.X2_HAT] + p[L.KAPPA1] * np.sign(e1))  # Eq (8), (9)
    x2 = x[L.X2_HAT] + Ts * (f_hat + g_hat * u + v_i + v2s + x[L.DELTA_HAT])
    # Eq (21), sign from dV_i2/dt in Eq (30): theta_ifo' = +eta e_i2 sigma
    ef = Ts * p[L.ETA_FO] * e2
    for k in range(kf):
        x[thfo + k] += ef * sig_f[k]
    # Eq (22), same derivation, with projection of g-hat_io. Sampled: e_i2 of this sample
    # is the response to the torque held over the last period, so that torque is the regressor.
    step = Ts * p[L.ETA_GO] * e2 * x[L.U]
    if g_step_allowed(p, g_raw, step):
        for k in range(kg):
            x[thgo + k] += step * sig_g[k]
    # Eq (23): theta_ipo' = +eta |e_i2| sigma, projected onto [0, PO_MAX]
    ep = Ts * p[L.ETA_PO] * abs(e2)
    for k in range(kpo):
        w = x[thpo + k] + ep * sig_po[k]
        x[thpo + k] = min(max(w, 0.0), p[L.PO_MAX])
    x[L.DELTA_HAT] += Ts * p[L.LAMBDA] * e2                            # Eq (24)
    x[L.X1_HAT] = x1
    x[L.X2_HAT] = x2
