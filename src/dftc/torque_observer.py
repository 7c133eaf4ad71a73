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

from . import layout as L
from .local_model import friction


@njit(cache=True)
def torque_sensor_estimate(p, x, q, dq, tau_s, Ts):
    """f-hat_ia of this sample from the sensed tau_si (read at the end of the last period) and the
    torque held over that period, x[U]; advances the integral by one period (rectangle rule at the
    sample). ``x[MO_INT]`` starts as NaN (initial_states): the first sample has no period behind
    it, so it only starts the integral at J_i dq_i, and r_i = 0 there."""
    if x[L.MO_INT] != x[L.MO_INT]:
        x[L.MO_INT] = p[L.J_ROT] * dq
        return 0.0
    r_prev = x[L.FA_HAT]
    x[L.MO_INT] += Ts * (x[L.U] - friction(p, q, dq) - tau_s + r_prev)
    return p[L.OBS_BW] * (p[L.J_ROT] * dq - x[L.MO_INT])
