"""The fault observer of ONE joint module that measures its own output torque (observer level
``torque_sensor``).

The module's motor side, before its link-side torque sensor, obeys
    J_i ddq_i = u_i + f_ia - F_i(q_i, dq_i) - tau_si,
with J_i the rotor inertia reflected to the output (N^2 J_m) and F_i the joint friction, both on
the motor side; tau_si, the torque passed on to the link, is what the sensor reads. The coupling
Z_i of Eq (2) lives on the link side, inside tau_si, so this balance holds exactly with the
module's own signals. The generalized-momentum residual (docs/derivation.md, D16)
    r_i = K (J_i dq_i - int (u_i - F_i - tau_si + r_i) dt)
obeys dr_i/dt = K (f_ia - r_i): the estimate follows the fault through a first-order lag of
bandwidth K, whatever the other joints do. It needs no acceleration and works for J_i = 0.
"""
from __future__ import annotations

from numba import njit

from dftc.components.declare import Component, Param
from dftc.components.local_model import J_ROT, friction

BANDWIDTH = Param("bandwidth", 300.0, "K [1/s], bandwidth of the torque-sensor, model-based and momentum estimates",
                  lo=0.0, hi=1e9, lo_open=True, bound="at most 1 / simulation.control_period")
MO_INT = 0


@njit(cache=True)
def torque_sensor_estimate(p, m, x, q, dq, tau_s, u_last, r_prev, Ts):
    """f-hat_ia of this sample from the sensed tau_si (read at the end of the last period) and the
    torque held over that period, ``u_last``; advances the integral by one period (rectangle rule
    at the sample). ``x[MO_INT]`` starts as NaN: the first sample has no period behind it, so it
    only starts the integral at J_i dq_i, and r_i = 0 there. ``r_prev`` is the last estimate."""
    if x[MO_INT] != x[MO_INT]:
        x[MO_INT] = m[J_ROT] * dq
        return 0.0
    x[MO_INT] += Ts * (u_last - friction(m, q, dq) - tau_s + r_prev)
    return p[0] * (m[J_ROT] * dq - x[MO_INT])


@njit(cache=True, inline="always")
def estimate(p, x, w, s, m, b, Ts):
    return torque_sensor_estimate(p, m, x, s.q, s.dq, s.tau_s, s.u_last, s.fa_last, Ts)


COMPONENT = Component(
    name="torque_sensor", kind="observer", step=estimate, params=(BANDWIDTH,), states=("mo_int",),
    initial={"mo_int": float("nan")}, beside=("local",), needs_torque_sensor=True, table="observer", builtin=True,
    doc="the motor-side generalized-momentum observer on the module's own output-torque sensor (D16)")
