"""The components that are not decentralized: the centralized unit (engine/central.py, engine/loop.py),
which sees every joint and knows the whole model, hands each module a value in ``s.given``.

* observer ``model_based`` (its former name ``oracle`` still accepted, io/schema.py io/levels.py): the
  model-based fault estimate of the centralized unit (D17), low-passed with the bandwidth K of D16;
* observer ``momentum``: the generalized-momentum residual on the nominal model of the whole arm (D25),
  r = K (M(q) dq - p0 - int (u + C^T dq - G - F + r) dt), a first-order lag of bandwidth K;
* observer ``truth``: the plant's true actuator fault torque at the sample (D26), the bound of what
  compensation can buy;
* controller ``computed_torque``: u = M(q) (ddq_d + KD de + KP e) + C dq + G + F, nominal model.
"""
from __future__ import annotations

from numba import njit

from dftc.components.declare import Component, Param
from dftc.components.torque_sensor import BANDWIDTH


@njit(cache=True, inline="always")
def given(p, x, w, s, m, b, Ts):
    """What the centralized unit computed for this module."""
    return s.given


def ct_gains(values: dict, model: dict) -> tuple[float, float]:
    """(KP, KD) = (w^2, 2 w): a critically damped error at bandwidth w."""
    w = values["bandwidth"]
    return w * w, 2.0 * w


MODEL_BASED = Component(
    name="model_based", kind="observer", step=given, params=(BANDWIDTH,), beside=("local",), centre="fault",
    table="observer", builtin=True, doc="CENTRALIZED: the model-based fault estimate of a unit that knows the whole arm (D17)")
MOMENTUM = Component(
    name="momentum", kind="observer", step=given, params=(BANDWIDTH,), beside=("local",), centre="momentum",
    table="observer", builtin=True,
    doc="CENTRALIZED: the generalized-momentum residual on the nominal model of the whole arm (D25)")
TRUTH = Component(
    name="truth", kind="observer", step=given, beside=("local",), centre="truth", table="observer", builtin=True,
    doc="CENTRALIZED: the plant's true fault torque at the sample, with the torque held since the last (D26)")
COMPUTED_TORQUE = Component(
    name="computed_torque", kind="controller", step=given, columns=("kp", "kd"), row=ct_gains, centre="torque",
    params=(Param("bandwidth", 30.0, "w [rad/s] of the critically damped error", lo=0.0, hi=1e6, lo_open=True),),
    table="baselines.computed_torque", builtin=True,
    doc="CENTRALIZED: computed torque on the nominal model of the whole arm")
