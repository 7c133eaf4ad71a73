"""A conventional sliding-mode controller of ONE joint (scenario ``controller.kind = "smc"``) on the
nominal local model of Eq (2):

s_i = de_i + lambda e_i, u_i = M_i (ddq_id + lambda de_i) + G_i(q_i) + F_i(q_i, dq_i) + K sat(s_i / phi).
The coupling Z_i is left to the switching term.
"""
from __future__ import annotations

from numba import njit

from dftc.components.declare import Component, Param
from dftc.components.dual_loop import switching
from dftc.components.local_model import M_NOM, friction, gravity

SMC_LAMBDA, SMC_K, SMC_PHI = 0, 1, 2


@njit(cache=True)
def smc_step(p, m, q, dq, qd, dqd, ddqd):
    """Per-joint sliding-mode torque with a boundary layer on the nominal local model."""
    e = qd - q
    de = dqd - dq
    lam = p[SMC_LAMBDA]
    s = de + lam * e
    return (m[M_NOM] * (ddqd + lam * de) + gravity(m, q) + friction(m, q, dq)
            + p[SMC_K] * switching(s, p[SMC_PHI]))


@njit(cache=True, inline="always")
def step(p, x, w, s, m, b, Ts):
    return smc_step(p, m, s.q, s.dq, s.qd, s.dqd, s.ddqd)


def row(values: dict, model: dict) -> tuple[float, float, float]:
    """(lambda, K = M_i x gain, phi)."""
    return values["lambda"], model["M"] * values["gain"], values["boundary_layer"]


COMPONENT = Component(
    name="smc", kind="controller", step=step, columns=("lambda", "k", "phi"), row=row,
    params=(Param("lambda", 20.0, "lambda [1/s] of s = de + lambda e", lo=0.0, hi=1e6, lo_open=True),
            Param("gain", 50.0, "switching gain [rad/s^2]: the switching torque is K = M_i x gain", lo=0.0, hi=1e9),
            Param("boundary_layer", 0.05, "phi [rad/s] of sat(s / phi)", lo=0.0)),
    table="baselines.smc", builtin=True, doc="per-joint sliding-mode control on the nominal local model")
