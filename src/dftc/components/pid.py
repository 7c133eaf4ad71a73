"""Decentralized PID of ONE joint (scenario ``controller.kind = "pid"``), what most joint modules ship.

u_i = KP e_i + KI int e_i + KD de_i, e_i = q_id - q_i. Gains from the module's nominal inertia M_i
and a bandwidth w: KP = 3 M_i w^2, KD = 3 M_i w, KI = M_i w^3 put the three poles of
M_i s^3 + KD s^2 + KP s + KI at -w. The integral stops while the command is at its limit.
"""
from __future__ import annotations

from numba import njit

from dftc.components.declare import Component, Param
from dftc.components.local_model import U_MAX

KP, KI, KD = 0, 1, 2
PID_INT = 0


@njit(cache=True)
def pid_step(p, m, x, q, dq, qd, dqd, Ts):
    """Decentralized PID torque of one joint; integrates e_i unless the command is saturated."""
    e = qd - q
    u = p[KP] * e + p[KI] * x[PID_INT] + p[KD] * (dqd - dq)
    if abs(u) < m[U_MAX] or u * e < 0.0:   # conditional integration (anti-windup)
        x[PID_INT] += Ts * e
    return u


@njit(cache=True, inline="always")
def step(p, x, w, s, m, b, Ts):
    return pid_step(p, m, x, s.q, s.dq, s.qd, s.dqd, Ts)


def gains(values: dict, model: dict) -> tuple[float, float, float]:
    """(KP, KI, KD): the triple pole at -bandwidth on the module's nominal inertia."""
    mass, w = model["M"], values["bandwidth"]
    return 3.0 * mass * w * w, mass * w ** 3, 3.0 * mass * w


COMPONENT = Component(
    name="pid", kind="controller", step=step, states=("pid_int",), columns=("kp", "ki", "kd"), row=gains,
    params=(Param("bandwidth", 30.0, "w [rad/s]: the closed loop's triple pole at -w on M_i", lo=0.0, hi=1e6,
                  lo_open=True),),
    table="baselines.pid", builtin=True, doc="decentralized PID with conditional integration")
