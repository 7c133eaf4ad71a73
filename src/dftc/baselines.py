"""Per-joint baseline controllers (scenario ``controller.kind``), fed the joint's own signals only.

* ``pid``: decentralized PID, what most joint modules ship:
  u_i = KP e_i + KI int e_i + KD de_i, e_i = q_id - q_i. Gains from the module's nominal
  inertia M_i and a bandwidth w: KP = 3 M_i w^2, KD = 3 M_i w, KI = M_i w^3 put the three poles
  of M_i s^3 + KD s^2 + KP s + KI at -w. The integral stops while the command is at its limit.
* ``smc``: a conventional per-joint sliding-mode controller on the nominal local model of Eq (2):
  s_i = de_i + lambda e_i, u_i = M_i (ddq_id + lambda de_i) + G_i(q_i) + F_i(q_i, dq_i) + K sat(s_i / phi).
  The coupling Z_i is left to the switching term.

Centralized computed torque is in engine/central.py: it needs the whole arm's state.
"""
from __future__ import annotations

from numba import njit

from . import layout as L
from .controller import switching
from .local_model import friction, gravity


@njit(cache=True)
def pid_step(p, x, q, dq, qd, dqd, Ts):
    """Decentralized PID torque of one joint; integrates e_i unless the command is saturated."""
    e = qd - q
    u = p[L.PID_KP] * e + p[L.PID_KI] * x[L.PID_INT] + p[L.PID_KD] * (dqd - dq)
    if abs(u) < p[L.U_MAX] or u * e < 0.0:   # conditional integration (anti-windup)
        x[L.PID_INT] += Ts * e
    return u


@njit(cache=True)
def smc_step(p, q, dq, qd, dqd, ddqd):
    """Per-joint sliding-mode torque with a boundary layer on the nominal local model."""
    e = qd - q
    de = dqd - dq
    lam = p[L.SMC_LAMBDA]
    s = de + lam * e
    return (p[L.M_NOM] * (ddqd + lam * de) + gravity(p, q) + friction(p, q, dq)
            + p[L.SMC_K] * switching(s, p[L.SMC_PHI]))
