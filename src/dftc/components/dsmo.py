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
  integrates e_i2 and would otherwise absorb a lasting fault from the estimate;
* options (off by default, D27): sigma- and e-modification of Eqs (21)-(23)
  and projection of each weight vector onto a ball (components/robust.py).

The observer step is split in two so that the controller can use the estimate
of the current sample before the observer is propagated with the torque the
controller then issues.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from dftc.components.declare import Component, Param
from dftc.components.local_model import clip_g, g_nominal, g_step_allowed
from dftc.components.rbf import dot, rbf_eval
from dftc.components.robust import PARAMS as ROBUST, ball, decay_rate, shrink

PARAMS = (
    Param("kappa1", 10.0, "kappa_i1, position injection gain of Eq (9)", lo=0.0),
    Param("kappa2", 30.0, "kappa_i2, velocity injection gain of Eqs (9), (25)", lo=0.0, lo_open=True),
    Param("sigma", 0.02, "sigma_i, boundary layer of Eq (25) [rad/s]", lo=0.0, lo_open=True),
    Param("eta_f", 0.02, "eta_ifo, learning rate of theta_ifo, Eq (21)", lo=0.0),
    Param("eta_g", 0.02, "eta_igo, learning rate of theta_igo, Eq (22)", lo=0.0),
    Param("eta_p", 0.01, "eta_ipo, learning rate of theta_ipo, Eq (23)", lo=0.0),
    Param("lambda", 1.0, "lambda_i, rate of delta-hat_i, Eq (24)", lo=0.0),
    Param("theta_p_max", 10.0, "upper bound of each theta_ipo weight (projection)", lo=0.0),
) + ROBUST                                            # leakage, e_leakage, weight_bound (D27)
KAPPA1, KAPPA2, SIGMA, ETA_FO, ETA_GO, ETA_PO, LAMBDA, PO_MAX, LEAKAGE, E_LEAKAGE, WEIGHT_BOUND = range(len(PARAMS))
STATES = ("x1_hat", "x2_hat", "delta_hat", "g_hat", "e2", "v2s", "g_raw")
X1_HAT, X2_HAT, DELTA_HAT, G_HAT_O, E2, V2S, G_RAW_O = range(len(STATES))


@njit(cache=True, inline="always")
def observer_estimate(p, m, x, wg, dq, sig_g, kg):
    """Fault estimate of the current sample: f-hat_ia = g-hat_io^-1 (v_i2sigma + delta-hat_i), Eqs (25)-(26).

    delta-hat_i integrates e_i2 (Eq 24) and so takes over, in time, the constant part of the
    injection that Eq (26) reads; the estimate therefore counts both (docs/derivation.md, D5).

    Returns (f_hat_ia, v_i2sigma, g_hat_io, g_hat_io before projection, e_i2); reads ``x`` only.
    """
    e2 = dq - x[X2_HAT]
    v2s = p[KAPPA2] * e2 / (abs(e2) + p[SIGMA])
    g_raw = g_nominal(m) + dot(wg, sig_g, kg)
    g_hat = clip_g(m, g_raw)
    return (v2s + x[DELTA_HAT]) / g_hat, v2s, g_hat, g_raw, e2


@njit(cache=True, inline="always")
def observer_propagate(p, m, x, w, q, dq, u, u_last, v2s, g_hat, g_raw, e2, f_nom, sig_f, sig_g, cpo, bpo,
                       sig_po, kf, kg, kpo, Ts):
    """Advance the observer state by one sample period Ts (forward Euler), Eqs (8), (9), (17), (21)-(24).

    ``f_nom`` is the module's nominal f_i(q_i, dq_i) of Eq (5) (local_model.f_nominal); ``w`` holds
    theta_ifo, theta_igo, theta_ipo in turn; ``u_last`` is the torque held over the last period.
    Where switched on, Eqs (21)-(23) leak by -eta (sigma_w + nu |e_i2|) theta and each weight vector
    is then projected onto ||theta|| <= M (D27).
    """
    thfo, thgo, thpo = 0, kf, kf + kg
    e1 = q - x[X1_HAT]
    f_hat = f_nom + dot(w[thfo:thfo + kf], sig_f, kf)
    rbf_eval(cpo, bpo, abs(e2), 0.0, sig_po)
    v_i = np.sign(e2) * dot(w[thpo:thpo + kpo], sig_po, kpo)          # Eq (17)
    x1 = x[X1_HAT] + Ts * (x[X2_HAT] + p[KAPPA1] * np.sign(e1))  # Eq (8), (9)
    x2 = x[X2_HAT] + Ts * (f_hat + g_hat * u + v_i + v2s + x[DELTA_HAT])
    # Eq (21), sign from dV_i2/dt in Eq (30): theta_ifo' = +eta e_i2 sigma
    ef = Ts * p[ETA_FO] * e2
    shrink(w, thfo, kf, decay_rate(Ts, p[ETA_FO], p[LEAKAGE], p[E_LEAKAGE], e2))
    for k in range(kf):
        w[thfo + k] += ef * sig_f[k]
    # Eq (22), same derivation, with projection of g-hat_io. Sampled: e_i2 of this sample
    # is the response to the torque held over the last period, so that torque is the regressor.
    step = Ts * p[ETA_GO] * e2 * u_last
    shrink(w, thgo, kg, decay_rate(Ts, p[ETA_GO], p[LEAKAGE], p[E_LEAKAGE], e2))
    if g_step_allowed(m, g_raw, step):
        for k in range(kg):
            w[thgo + k] += step * sig_g[k]
    # Eq (23): theta_ipo' = +eta |e_i2| sigma, projected onto [0, PO_MAX]
    ep = Ts * p[ETA_PO] * abs(e2)
    shrink(w, thpo, kpo, decay_rate(Ts, p[ETA_PO], p[LEAKAGE], p[E_LEAKAGE], e2))
    for k in range(kpo):
        wk = w[thpo + k] + ep * sig_po[k]
        w[thpo + k] = min(max(wk, 0.0), p[PO_MAX])
    ball(w, thfo, kf, p[WEIGHT_BOUND])
    ball(w, thgo, kg, p[WEIGHT_BOUND])
    ball(w, thpo, kpo, p[WEIGHT_BOUND])
    x[DELTA_HAT] += Ts * p[LAMBDA] * e2                            # Eq (24)
    x[X1_HAT] = x1
    x[X2_HAT] = x2


@njit(cache=True, inline="always")
def estimate(p, x, w, s, m, b, Ts):
    """The DSMO's estimate of this sample, Eq (26); keeps what the update needs in its state."""
    kf = b.sig_f.shape[0]
    kg = b.sig_g.shape[0]
    fa, v2s, g_hat, g_raw, e2 = observer_estimate(p, m, x, w[kf:kf + kg], s.dq, b.sig_g, kg)
    x[V2S] = v2s
    x[G_HAT_O] = g_hat
    x[G_RAW_O] = g_raw
    x[E2] = e2
    return fa


@njit(cache=True, inline="always")
def update(p, x, w, s, m, b, u, Ts):
    """The DSMO's propagation with the torque ``u`` the module issued."""
    observer_propagate(p, m, x, w, s.q, s.dq, u, s.u_last, x[V2S], x[G_HAT_O], x[G_RAW_O], x[E2], s.f_nom,
                       b.sig_f, b.sig_g, b.cpo, b.bpo, b.sig_po, b.sig_f.shape[0], b.sig_g.shape[0],
                       b.cpo.shape[0], Ts)


COMPONENT = Component(
    name="local", kind="observer", step=estimate, update=update, params=PARAMS, states=STATES,
    weights=("f", "g", "p_observer"), initial={"x1_hat": "q", "x2_hat": "dq"},
    records={"x1_hat": "x1_hat", "x2_hat": "x2_hat", "delta_hat": "delta_hat", "g_hat": "g_hat", "e2": "e2"},
    table="observer", builtin=True,
    doc="the decentralized sliding-mode observer with adaptive RBF networks (DSMO), Eqs (8)-(26)")
