"""Actuator faults, Eq (3): f_ia = alpha(t - T_ia) psi_i(q_i, dq_i).

The fault is an extra torque that the faulty actuator delivers on top of its
command (the sign convention of Eq 4, under which the compensation -f-hat_ia of
Eq 48 cancels it). psi is an expression of the joint's own q, dq and of t
(absolute time) or tau (time since onset), parsed by ``dftc.expr``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .expr import OP_DQ, OP_Q, OP_T, OP_TAU, evaluate_program, pack

VARIABLE_OPS = np.array([OP_Q, OP_DQ, OP_T, OP_TAU])


@dataclass(frozen=True)
class FaultTable:
    """All faults of a run as arrays for the compiled loop (joints 0-based)."""

    joint: np.ndarray      # (nf,) int64
    onset: np.ndarray      # (nf,) float64
    code: np.ndarray
    consts: np.ndarray
    code_offsets: np.ndarray
    const_offsets: np.ndarray

    @classmethod
    def from_scenario(cls, faults: list[dict], programs: list) -> "FaultTable":
        code, consts, co, ko = pack(programs) if programs else (
            np.zeros(0, np.int64), np.zeros(0), np.zeros(1, np.int64), np.zeros(1, np.int64))
        return cls(np.array([f["joint"] - 1 for f in faults], dtype=np.int64),
                   np.array([f["onset"] for f in faults], dtype=np.float64), code, consts, co, ko)

    def constants(self) -> tuple[np.ndarray, np.ndarray]:
        """(is_constant (nf,) int64, value (nf,)): faults whose expression reads no variable
        (an abrupt bias) are evaluated once, by the same compiled evaluator, instead of at every stage."""
        nf = self.joint.shape[0]
        is_const = np.zeros(nf, dtype=np.int64)
        value = np.zeros(nf)
        for k in range(nf):
            ops = self.code[self.code_offsets[k]:self.code_offsets[k + 1]:2]
            if not np.isin(ops, VARIABLE_OPS).any():
                is_const[k] = 1
                value[k] = evaluate_program(self.code, self.consts, self.code_offsets[k], self.code_offsets[k + 1],
                                            self.const_offsets[k], 0.0, 0.0, 0.0, 0.0)
        return is_const, value

    def compiled(self, dt: float) -> tuple:
        """The tuple ``add_fault_torques`` takes, for plant steps of ``dt``."""
        steps = np.array([onset_step(o, dt) for o in self.onset], dtype=np.int64)
        return (self.joint, self.onset, steps, *self.constants(), self.code, self.consts, self.code_offsets,
                self.const_offsets)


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
    """tau_i += f_ia(t, q_i, dq_i) for every fault active in plant step ``step`` (each reads its own joint only)."""
    joint, onset, onset_k, is_const, value, code, consts, co, ko = faults
    for k in range(joint.shape[0]):
        if step >= onset_k[k]:
            j = joint[k]
            if is_const[k]:
                tau[j] += value[k]
            else:
                tau[j] += evaluate_program(code, consts, co[k], co[k + 1], ko[k], q[j], dq[j], t,
                                           max(t - onset[k], 0.0))
