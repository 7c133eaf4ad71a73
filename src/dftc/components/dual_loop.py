"""The dual closed-loop integral sliding-mode controller of ONE joint, Eqs (34)-(55).

Outer position loop: e_ip = q_id - q_i, s_ip = e_ip + k_i1 int e_ip (Eqs 34-35)
and the virtual velocity w_id. Inner velocity loop: e_iv = w_id - dq_i,
s_iv = e_iv + k_i2 int e_iv (Eqs 37, 40) and the torque of Eq (48) with the
fault compensation -f-hat_ia. It sees its own joint's signals only.

Deviations from the printed text (derived in docs/derivation.md):

* Eq (39) is circular (e_iv stands on both sides); the law that makes Eq (59)
  true is w_id = dq_id + k_i1 e_ip + rho_i1 s_ip.
* dw_id/dt in Eq (48) is computed analytically from local signals.
* Eq (54) multiplies by the torque before fault compensation, u_ic, of the
  previous sample (the one s_iv of this sample answers).
* Eq (55): theta_ip' = +eta_ip |s_iv| sigma_ip (the printed minus sign makes
  V-dot in Eq 62 grow), with a dead zone and an upper bound so that the weight
  does not grow without bound while s_iv chatters.
* g-hat_i is kept inside a band around the nominal g_i (projection).
* optional boundary layer PHI on the switching term (PHI = 0: the printed sgn).
* options (off by default, D27): sigma- and e-modification of Eqs (53)-(55)
  and projection of each weight vector onto a ball (components/robust.py).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from dftc.components.declare import Component, Param
from dftc.components.local_model import USE, clip_g, g_nominal, g_step_allowed
from dftc.components.rbf import dot, rbf_eval
from dftc.components.robust import PARAMS as ROBUST, ball, decay_rate, shrink

PARAMS = (
    Param("k1", 0.001, "k_i1, position integral sliding surface, Eq (35)", lo=0.0),
    Param("k2", 200.0, "k_i2, velocity integral sliding surface, Eq (40)", lo=0.0),
    Param("rho1", 10.0, "rho_i1, position loop gain, Eq (39)", lo=0.0, lo_open=True),
    Param("rho2", 200.0, "rho_i2, switching gain, Eq (48)", lo=0.0),
    Param("mu", 0.01, "mu_i, Eq (48)", lo=0.0),
    Param("eta_f", 0.001, "eta_if, learning rate of theta_if, Eq (53)", lo=0.0),
    Param("eta_g", 0.001, "eta_ig, learning rate of theta_ig, Eq (54)", lo=0.0),
    Param("eta_p", 500.0, "eta_ip, learning rate of theta_ip, Eq (55)", lo=0.0),
    Param("boundary_layer", 0.0, "boundary layer of the switching term (0: the printed sgn)", lo=0.0),
    Param("p_deadzone", 0.05, "|s_iv| below which theta_ip does not adapt", lo=0.0),
    Param("theta_p_max", 20.0, "upper bound of each theta_ip weight (projection)", lo=0.0),
    Param("compensate", True, "subtract the fault estimate in Eq (48)", type="boolean"),
) + ROBUST                                            # leakage, e_leakage, weight_bound (D27)
# the practical gain regime (scenario controller.regime = "practical", docs/EVALUATION.md): the
# keys a [controller] table does not write take these values
PRACTICAL = {
    "rho2": 5.0,             # switching gain of Eq (48), 1/40 of the printed 200
    "boundary_layer": 0.05,  # sat(s_iv / 0.05) instead of sgn(s_iv): no chatter at the sample rate
    "mu": 100.0,             # linear s_iv gain of Eq (48) (printed: 0.01), the loop's stiffness
    "eta_p": 0.0,            # the robust weight theta_ip of Eq (55) does not adapt: it would grow
                             # with the unmodelled coupling and act as a hidden high gain
}

(K1, K2, RHO1, RHO2, MU, ETA_F, ETA_G, ETA_P, PHI, P_DEADZONE, P_MAX, COMPENSATE, LEAKAGE, E_LEAKAGE,
 WEIGHT_BOUND) = range(len(PARAMS))
STATES = ("int_ep", "int_ev", "s_p", "s_v", "uc")
INT_EP, INT_EV, S_P, S_V, UC = range(len(STATES))


@njit(cache=True, inline="always")
def switching(s, phi):
    """sgn(s) for phi = 0, else the saturation sat(s / phi)."""
    if phi <= 0.0:
        return np.sign(s)
    r = s / phi
    if r > 1.0:
        return 1.0
    if r < -1.0:
        return -1.0
    return r


@njit(cache=True, inline="always")
def controller_step(p, m, x, w, q, dq, qd, dqd, ddqd, fa_hat, f_nom, sig_f, sig_g, cpc, bpc, sig_pc,
                    kf, kg, kpc, Ts):
    """One sample of the dual closed loop; returns the torque command u_i, Eq (48).

    ``f_nom`` is the module's nominal f_i(q_i, dq_i) of Eq (5) (local_model.f_nominal); ``w`` holds
    theta_if, theta_ig, theta_ip in turn. Where switched on, Eqs (53)-(55) leak by
    -eta (sigma_w + nu |s_iv|) theta and each weight vector is then projected onto ||theta|| <= M (D27).
    """
    thf, thg, thp = 0, kf, kf + kg
    k1 = p[K1]
    rho1 = p[RHO1]
    e_p = qd - q                                                   # Eq (34)
    s_p = e_p + k1 * x[INT_EP]                                   # Eq (35)
    w_d = dqd + k1 * e_p + rho1 * s_p                              # Eq (39), derived form
    e_v = w_d - dq                                                 # Eq (37)
    s_v = e_v + p[K2] * x[INT_EV]                              # Eq (40)
    de_p = dqd - dq
    dw_d = ddqd + k1 * de_p + rho1 * (de_p + k1 * e_p)             # d/dt of w_id
    f_hat = f_nom + dot(w[thf:thf + kf], sig_f, kf)                # Eq (42)
    g_raw = g_nominal(m) + dot(w[thg:thg + kg], sig_g, kg)         # Eq (43)
    g_hat = clip_g(m, g_raw)
    rbf_eval(cpc, bpc, abs(s_v), 0.0, sig_pc)
    v_i = -np.sign(s_v) * dot(w[thp:thp + kpc], sig_pc, kpc)       # Eq (49)
    u_c = (-f_hat - v_i + dw_d + p[K2] * e_v + p[MU] * s_v
           + p[RHO2] * switching(s_v, p[PHI])) / g_hat         # Eq (48) before -f_hat_ia
    u = u_c - p[COMPENSATE] * fa_hat                             # Eq (48)
    # adaptation, Eqs (53)-(55)
    ef = -Ts * p[ETA_F] * s_v
    shrink(w, thf, kf, decay_rate(Ts, p[ETA_F], p[LEAKAGE], p[E_LEAKAGE], s_v))
    for k in range(kf):
        w[thf + k] += ef * sig_f[k]
    step = -Ts * p[ETA_G] * s_v * x[UC]   # s_iv now answers the last sample's u_ic
    shrink(w, thg, kg, decay_rate(Ts, p[ETA_G], p[LEAKAGE], p[E_LEAKAGE], s_v))
    if g_step_allowed(m, g_raw, step):
        for k in range(kg):
            w[thg + k] += step * sig_g[k]
    excess = abs(s_v) - p[P_DEADZONE]
    shrink(w, thp, kpc, decay_rate(Ts, p[ETA_P], p[LEAKAGE], p[E_LEAKAGE], s_v))
    if excess > 0.0:
        ep = Ts * p[ETA_P] * excess
        for k in range(kpc):
            w[thp + k] = min(w[thp + k] + ep * sig_pc[k], p[P_MAX])
    ball(w, thf, kf, p[WEIGHT_BOUND])
    ball(w, thg, kg, p[WEIGHT_BOUND])
    ball(w, thp, kpc, p[WEIGHT_BOUND])
    x[INT_EP] += Ts * e_p
    x[INT_EV] += Ts * e_v
    x[S_P] = s_p
    x[S_V] = s_v
    x[UC] = u_c
    return u


@njit(cache=True, inline="always")
def step(p, x, w, s, m, b, Ts):
    """The dual closed loop's torque of this sample, Eq (48)."""
    return controller_step(p, m, x, w, s.q, s.dq, s.qd, s.dqd, s.ddqd, s.fa_hat, s.f_nom, b.sig_f, b.sig_g, b.cpc,
                           b.bpc, b.sig_pc, b.sig_f.shape[0], b.sig_g.shape[0], b.cpc.shape[0], Ts)


COMPONENT = Component(
    name="dftc", kind="controller", step=step, params=PARAMS, states=STATES, weights=("f", "g", "p_controller"),
    records={"s_p": "s_p", "s_v": "s_v"}, table="controller", builtin=True,
    doc="the dual closed-loop integral sliding-mode controller with fault compensation, Eqs (34)-(55)")
MODULE_USE = USE     # [controller] also holds how every component uses the module's model
