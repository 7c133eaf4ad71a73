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
"""
from __future__ import annotations

import numpy as np
from numba import njit

from . import layout as L
from .local_model import clip_g, g_nominal, g_step_allowed
from .rbf import dot, rbf_eval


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
def controller_step(p, x, q, dq, qd, dqd, ddqd, fa_hat, f_nom, sig_f, sig_g, cpc, bpc, sig_pc,
                    kf, kg, kpc, thf, thg, thp, Ts):
    """One sample of the dual closed loop; returns the torque command u_i, Eq (48).

    ``f_nom`` is the module's nominal f_i(q_i, dq_i) of Eq (5) (local_model.f_nominal).
    """
    k1 = p[L.K1]
    rho1 = p[L.RHO1]
    e_p = qd - q                                                   # Eq (34)
    s_p = e_p + k1 * x[L.INT_EP]                                   # Eq (35)
    w_d = dqd + k1 * e_p + rho1 * s_p                              # Eq (39), derived form
    e_v = w_d - dq                                                 # Eq (37)
    s_v = e_v + p[L.K2] * x[L.INT_EV]                              # Eq (40)
    de_p = dqd - dq
    dw_d = ddqd + k1 * de_p + rho1 * (de_p + k1 * e_p)             # d/dt of w_id
    f_hat = f_nom + dot(x[thf:thf + kf], sig_f, kf)                # Eq (42)
    g_raw = g_nominal(p) + dot(x[thg:thg + kg], sig_g, kg)         # Eq (43)
    g_hat = clip_g(p, g_raw)
    rbf_eval(cpc, bpc, abs(s_v), 0.0, sig_pc)
    v_i = -np.sign(s_v) * dot(x[thp:thp + kpc], sig_pc, kpc)       # Eq (49)
    u_c = (-f_hat - v_i + dw_d + p[L.K2] * e_v + p[L.MU] * s_v
           + p[L.RHO2] * switching(s_v, p[L.PHI])) / g_hat         # Eq (48) before -f_hat_ia
    u = u_c - p[L.COMPENSATE] * fa_hat                             # Eq (48)
    # adaptation, Eqs (53)-(55)
    ef = -Ts * p[L.ETA_F] * s_v
    for k in range(kf):
        x[thf + k] += ef * sig_f[k]
    step = -Ts * p[L.ETA_G] * s_v * x[L.UC]   # s_iv now answers the last sample's u_ic
    if g_step_allowed(p, g_raw, step):
        for k in range(kg):
            x[thg + k] += step * sig_g[k]
    excess = abs(s_v) - p[L.P_DEADZONE]
    if excess > 0.0:
        ep = Ts * p[L.ETA_P] * excess
        for k in range(kpc):
            x[thp + k] = min(x[thp + k] + ep * sig_pc[k], p[L.P_MAX])
    x[L.INT_EP] += Ts * e_p
    x[L.INT_EV] += Ts * e_v
    x[L.S_P] = s_p
    x[L.S_V] = s_v
    x[L.UC] = u_c
    return u
