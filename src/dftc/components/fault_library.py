"""The fault library, Eq (3): each kind is a fault component with its own parameters.

The paper's fault is an extra torque the faulty actuator delivers on top of its command (the sign
convention of Eq 4, under which the compensation -f-hat_ia of Eq 48 cancels it). With s the time
since onset:

* added to the torque: ``expression`` (any function of the joint's own q, dq and of t, absolute
  time, or tau, time since onset, parsed by components/expr.py), ``bias`` (value), ``incipient``
  (value min(s / ramp, 1)), ``intermittent`` (value while s mod period < duty period, else 0),
  ``oscillatory`` (amplitude sin(frequency s + phase));
* on the command u: ``loss_of_effectiveness`` ((1 - k) u), ``stuck`` (the torque frozen at its value
  at the onset step), ``free_swinging`` (0), ``saturation`` (u clipped to +-limit).

A fault's step is ``tau = step(p, x, k, prog, t, s, q, dq, tau)``: its parameter row, its state,
its index in the run's fault table, the run's expression programs, the time, the time since
onset, its joint's q and dq, and the torque before it; it returns the torque after it.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from dftc.components.declare import Component, Param
from dftc.components.expr import evaluate_program

MAGNITUDE = 1e12
ANGLE = 1e3


@njit(cache=True, inline="always")
def expression(p, x, k, prog, t, s, q, dq, tau):
    is_const, value, code, consts, co, ko = prog
    if is_const[k]:
        return tau + value[k]
    return tau + evaluate_program(code, consts, co[k], co[k + 1], ko[k], q, dq, t, s)


@njit(cache=True, inline="always")
def bias(p, x, k, prog, t, s, q, dq, tau):
    return tau + p[0]


@njit(cache=True, inline="always")
def incipient(p, x, k, prog, t, s, q, dq, tau):
    return tau + p[0] * min(s / p[1], 1.0)


@njit(cache=True, inline="always")
def intermittent(p, x, k, prog, t, s, q, dq, tau):
    if s % p[1] < p[2] * p[1]:
        return tau + p[0]
    return tau


@njit(cache=True, inline="always")
def oscillatory(p, x, k, prog, t, s, q, dq, tau):
    return tau + p[0] * np.sin(p[1] * s + p[2])


@njit(cache=True, inline="always")
def loss_of_effectiveness(p, x, k, prog, t, s, q, dq, tau):
    return (1.0 - p[0]) * tau


@njit(cache=True, inline="always")
def stuck(p, x, k, prog, t, s, q, dq, tau):
    if x[0] != x[0]:          # first stage of the onset step: freeze
        x[0] = tau
    return x[0]


@njit(cache=True, inline="always")
def free_swinging(p, x, k, prog, t, s, q, dq, tau):
    return 0.0


@njit(cache=True, inline="always")
def saturation(p, x, k, prog, t, s, q, dq, tau):
    return min(max(tau, -p[0]), p[0])


def _value(doc):
    return Param("value", 0.0, doc, lo=-MAGNITUDE, hi=MAGNITUDE, required=True)


def _fault(name, step, params=(), acts_on="added", doc="", **kw):
    return Component(name=name, kind="fault", step=step, params=params, acts_on=acts_on, table=f"faults.{name}",
                     builtin=True, doc=doc, **kw)


COMPONENTS = (
    _fault("expression", expression, (Param("expression", "", "f_ia as an expression of q, dq, t and tau",
                                            type="expression", required=True),),
           doc="any expression of the joint's q, dq, t and tau (time since onset), Eq (3)"),
    _fault("bias", bias, (_value("value [N m]"),), doc="a constant torque"),
    _fault("incipient", incipient, (_value("value [N m] reached at the end of the ramp"),
                                    Param("ramp", 1.0, "ramp [s]", lo=0.0, hi=3600.0, lo_open=True, required=True)),
           doc="value min(s / ramp, 1)"),
    _fault("intermittent", intermittent, (
        _value("value [N m] while on"),
        Param("period", 1.0, "period [s]", lo=0.0, hi=3600.0, lo_open=True, required=True),
        Param("duty", 0.5, "fraction of each period on", lo=0.0, hi=1.0, lo_open=True, hi_open=True,
              required=True)), doc="value while s mod period < duty period, else 0"),
    _fault("oscillatory", oscillatory, (
        Param("amplitude", 0.0, "amplitude [N m]", lo=-MAGNITUDE, hi=MAGNITUDE, required=True),
        Param("frequency", 1.0, "frequency [rad/s]", lo=0.0, hi=1e9, lo_open=True, required=True),
        Param("phase", 0.0, "phase [rad]", lo=-ANGLE, hi=ANGLE)), doc="amplitude sin(frequency s + phase)"),
    _fault("loss_of_effectiveness", loss_of_effectiveness,
           (Param("k", 0.5, "k: the actuator delivers (1 - k) u", lo=0.0, hi=1.0, required=True),),
           acts_on="command", doc="(1 - k) u"),
    _fault("stuck", stuck, acts_on="command", states=("frozen",), initial={"frozen": float("nan")},
           doc="the torque frozen at its value at the onset step"),
    _fault("free_swinging", free_swinging, acts_on="command", doc="no torque at all"),
    _fault("saturation", saturation, (Param("limit", 1.0, "limit [N m]", lo=0.0, hi=MAGNITUDE, lo_open=True,
                                            required=True),), acts_on="command", doc="u clipped to +-limit"),
)
