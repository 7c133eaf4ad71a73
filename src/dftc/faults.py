"""Actuator faults, Eq (3), and a library of common ones.

The paper's fault is an extra torque that the faulty actuator delivers on top of its command
(the sign convention of Eq 4, under which the compensation -f-hat_ia of Eq 48 cancels it):
f_ia = alpha(t - T_ia) psi_i(q_i, dq_i), here any ``expression`` of the joint's own q, dq and of
t (absolute time) or tau (time since onset), parsed by ``dftc.expr``. The library adds, with
s = time since onset:

* additive: ``bias`` (value), ``incipient`` (value min(s / ramp, 1)), ``intermittent`` (value
  while s mod period < duty period, else 0), ``oscillatory`` (amplitude sin(frequency s + phase));
* on the command u: ``loss_of_effectiveness`` ((1 - k) u), ``stuck`` (the torque frozen at its
  value at the onset step), ``free_swinging`` (0), ``saturation`` (u clipped to +-limit).

Several faults on one joint: the faults on the command act first, in the order the scenario
lists them, each on the torque the one before left; the additive faults are then added. The
recorded f_a is always the delivered torque minus the command.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .expr import OP_DQ, OP_Q, OP_T, OP_TAU, evaluate_program, pack

VARIABLE_OPS = np.array([OP_Q, OP_DQ, OP_T, OP_TAU])


EXPRESSION, BIAS, INCIPIENT, INTERMITTENT, OSCILLATORY = 0, 1, 2, 3, 4
LOSS_OF_EFFECTIVENESS, STUCK, FREE_SWINGING, SATURATION = 5, 6, 7, 8   # >= 5: act on the command
KINDS = {"expression": EXPRESSION, "bias": BIAS, "incipient": INCIPIENT, "intermittent": INTERMITTENT,
         "oscillatory": OSCILLATORY, "loss_of_effectiveness": LOSS_OF_EFFECTIVENESS, "stuck": STUCK,
         "free_swinging": FREE_SWINGING, "saturation": SATURATION}
PARAMETERS = {"bias": ("value",), "incipient": ("value", "ramp"), "intermittent": ("value", "period", "duty"),
              "oscillatory": ("amplitude", "frequency", "phase"), "loss_of_effectiveness": ("k",),
              "saturation": ("limit",)}


@dataclass(frozen=True)
class FaultTable:
    """All faults of a run as arrays for the compiled loop (joints 0-based)."""

    joint: np.ndarray      # (nf,) int64
    onset: np.ndarray      # (nf,) float64
    kind: np.ndarray       # (nf,) int64, KINDS
    params: np.ndarray     # (nf, 3) the kind's PARAMETERS in order
    code: np.ndarray
    consts: np.ndarray
    code_offsets: np.ndarray
    const_offsets: np.ndarray

    @classmethod
    def from_scenario(cls, faults: list[dict], programs: list) -> "FaultTable":
        code, consts, co, ko = pack(programs) if programs else (
            np.zeros(0, np.int64), np.zeros(0), np.zeros(1, np.int64), np.zeros(1, np.int64))
        params = np.zeros((len(faults), 3))
        for r, f in enumerate(faults):
            for c, key in enumerate(PARAMETERS.get(f.get("kind", "expression"), ())):
                params[r, c] = f[key]
        return cls(np.array([f["joint"] - 1 for f in faults], dtype=np.int64),
                   np.array([f["onset"] for f in faults], dtype=np.float64),
                   np.array([KINDS[f.get("kind", "expression")] for f in faults], dtype=np.int64),
                   params, code, consts, co, ko)

    def constants(self) -> tuple[np.ndarray, np.ndarray]:
        """(is_constant (nf,) int64, value (nf,)): faults whose expression reads no variable
        (an abrupt bias) are evaluated once, by the same compiled evaluator, instead of at every stage."""
        nf = self.joint.shape[0]
        is_const = np.zeros(nf, dtype=np.int64)
        value = np.zeros(nf)
        for k in range(nf):
            ops = self.code[self.code_offsets[k]:self.code_offsets[k + 1]:2]
            if self.kind[k] == EXPRESSION and not np.isin(ops, VARIABLE_OPS).any():
                is_const[k] = 1
                value[k] = evaluate_program(self.code, self.consts, self.code_offsets[k], self.code_offsets[k + 1],
                                            self.const_offsets[k], 0.0, 0.0, 0.0, 0.0)
        return is_const, value

    def compiled(self, dt: float) -> tuple:
        """The tuple ``add_fault_torques`` takes, for plant steps of ``dt``."""
        steps = np.array([onset_step(o, dt) for o in self.onset], dtype=np.int64)
        stuck = np.full(self.joint.shape[0], np.nan)     # a stuck actuator's torque, frozen at its onset step
        return (self.joint, self.onset, steps, self.kind, self.params, stuck, *self.constants(), self.code,
                self.consts, self.code_offsets, self.const_offsets)


def onset_step(onset: float, dt: float) -> int:
    """Index of the first plant step that starts at or after ``onset`` (to 1e-9 dt).

    A fault acts in every RK4 stage of the steps from that one on, and in no stage before it:
    a fault switched on by the time of each stage would act in the last stage of the step that
    ends at the onset, a spurious kick of dt/6 of the fault's impulse. For an onset on the time
    grid this is exact; otherwise the onset is delayed to the next step (less than dt).
    """
    return int(math.ceil(onset / dt - 1e-9))


@njit(cache=True, inline="always")
def add_fault_torques(faults, step, t, q, dq, tau):
    """The torque the actuators deliver in plant step ``step``: ``tau`` holds the commands on entry.

    Faults on the command act first, in the listed order; additive faults are then added (each
    fault reads its own joint only).
    """
    joint, onset, onset_k, kind, params, stuck, is_const, value, code, consts, co, ko = faults
    for k in range(joint.shape[0]):
        if kind[k] >= LOSS_OF_EFFECTIVENESS and step >= onset_k[k]:
            j = joint[k]
            if kind[k] == LOSS_OF_EFFECTIVENESS:
                tau[j] = (1.0 - params[k, 0]) * tau[j]
            elif kind[k] == STUCK:
                if stuck[k] != stuck[k]:          # first stage of the onset step: freeze
                    stuck[k] = tau[j]
                tau[j] = stuck[k]
            elif kind[k] == FREE_SWINGING:
                tau[j] = 0.0
            else:
                tau[j] = min(max(tau[j], -params[k, 0]), params[k, 0])
    for k in range(joint.shape[0]):
        if kind[k] < LOSS_OF_EFFECTIVENESS and step >= onset_k[k]:
            j = joint[k]
            s = max(t - onset[k], 0.0)
            if kind[k] == EXPRESSION:
                if is_const[k]:
                    tau[j] += value[k]
                else:
                    tau[j] += evaluate_program(code, consts, co[k], co[k + 1], ko[k], q[j], dq[j], t, s)
            elif kind[k] == BIAS:
                tau[j] += params[k, 0]
            elif kind[k] == INCIPIENT:
                tau[j] += params[k, 0] * min(s / params[k, 1], 1.0)
            elif kind[k] == INTERMITTENT:
                if s % params[k, 1] < params[k, 2] * params[k, 1]:
                    tau[j] += params[k, 0]
            else:
                tau[j] += params[k, 0] * np.sin(params[k, 1] * s + params[k, 2])
