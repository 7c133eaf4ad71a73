"""Actuator faults, Eq (3): f_ia = alpha(t - T_ia) psi_i(q_i, dq_i).

The fault is an extra torque that the faulty actuator delivers on top of its
command (the sign convention of Eq 4, under which the compensation -f-hat_ia of
Eq 48 cancels it). psi is an expression of the joint's own q, dq and of t
(absolute time) or tau (time since onset), parsed by ``dftc.expr``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .expr import evaluate_program, pack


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

    def compiled(self) -> tuple:
        return (self.joint, self.onset, self.code, self.consts, self.code_offsets, self.const_offsets)


@njit(cache=True)
def add_fault_torques(faults, t, q, dq, tau):
    """tau_i += f_ia(t, q_i, dq_i) for every active fault (each reads its own joint only)."""
    joint, onset, code, consts, co, ko = faults
    for k in range(joint.shape[0]):
        if t >= onset[k]:
            j = joint[k]
            tau[j] += evaluate_program(code, consts, co[k], co[k + 1], ko[k], q[j], dq[j], t, t - onset[k])
