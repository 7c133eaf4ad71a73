"""A run's actuator faults as arrays for the compiled loop, and where they act.

Each fault is a fault component (components/fault_library.py for the library, or a registered
one) applied to its joint from its onset step on. Several faults on one joint: the faults that act
on the command (``acts_on = "command"``) act first, in the order the scenario lists them, each on
the torque the one before left; the added faults are then added. The recorded f_a is always the
delivered torque minus what the healthy actuator delivers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from dftc.components import registry
from dftc.components.expr import OP_DQ, OP_Q, OP_T, OP_TAU, evaluate_program, pack

VARIABLE_OPS = np.array([OP_Q, OP_DQ, OP_T, OP_TAU])


def parameters(kind: str) -> tuple[str, ...]:
    """The numeric parameters of a fault kind, in the order of its row."""
    return tuple(p.name for p in registry.get("fault", kind).params if p.type != "expression")


@dataclass(frozen=True)
class FaultTable:
    """All faults of a run as arrays for the compiled loop (joints 0-based)."""

    joint: np.ndarray      # (nf,) int64
    onset: np.ndarray      # (nf,) float64
    kind: np.ndarray       # (nf,) int64, the kind's code among the registered faults
    acts: np.ndarray       # (nf,) int64: 1 acts on the command, 0 is added
    params: np.ndarray     # (nf, W) the kind's parameter row
    state: np.ndarray      # (nf, S) the kind's initial state
    code: np.ndarray
    consts: np.ndarray
    code_offsets: np.ndarray
    const_offsets: np.ndarray

    @classmethod
    def from_scenario(cls, faults: list[dict], programs: list) -> "FaultTable":
        code, consts, co, ko = pack(programs) if programs else (
            np.zeros(0, np.int64), np.zeros(0), np.zeros(1, np.int64), np.zeros(1, np.int64))
        kinds = [registry.get("fault", f.get("kind", "expression")) for f in faults]
        width = max([len(c.columns) for c in kinds] + [3])
        params = np.zeros((len(faults), width))
        state = np.zeros((len(faults), max([len(c.states) for c in kinds] + [1])))
        for r, (f, c) in enumerate(zip(faults, kinds)):
            row = c.row_values({k: v for k, v in f.items() if k not in ("joint", "onset", "kind")}, {})
            params[r, :len(row)] = row
            for name, v in c.initial.items():
                state[r, c.states.index(name)] = v
        return cls(np.array([f["joint"] - 1 for f in faults], dtype=np.int64),
                   np.array([f["onset"] for f in faults], dtype=np.float64),
                   np.array([registry.code("fault", c.name) for c in kinds], dtype=np.int64),
                   np.array([c.acts_on == "command" for c in kinds], dtype=np.int64),
                   params, state, code, consts, co, ko)

    def constants(self) -> tuple[np.ndarray, np.ndarray]:
        """(is_constant (nf,) int64, value (nf,)): faults whose expression reads no variable
        (an abrupt bias) are evaluated once, by the same compiled evaluator, instead of at every stage."""
        nf = self.joint.shape[0]
        is_const = np.zeros(nf, dtype=np.int64)
        value = np.zeros(nf)
        expression = registry.code("fault", "expression")
        for k in range(nf):
            ops = self.code[self.code_offsets[k]:self.code_offsets[k + 1]:2]
            if self.kind[k] == expression and not np.isin(ops, VARIABLE_OPS).any():
                is_const[k] = 1
                value[k] = evaluate_program(self.code, self.consts, self.code_offsets[k], self.code_offsets[k + 1],
                                            self.const_offsets[k], 0.0, 0.0, 0.0, 0.0)
        return is_const, value

    def compiled(self, dt: float, slots) -> tuple:
        """The tuple ``add_fault_torques`` takes, for plant steps of ``dt``, with the user faults' ``slots``
        (engine/generate.py Loops.fault_slots: their addresses) at its end."""
        steps = np.array([onset_step(o, dt) for o in self.onset], dtype=np.int64)
        return (self.joint, self.onset, steps, self.kind, self.acts, self.params, self.state.copy(),
                *self.constants(), self.code, self.consts, self.code_offsets, self.const_offsets, slots)


def onset_step(onset: float, dt: float) -> int:
    """Index of the first plant step that starts at or after ``onset`` (to 1e-9 dt).

    A fault acts in every RK4 stage of the steps from that one on, and in no stage before it:
    a fault switched on by the time of each stage would act in the last stage of the step that
    ends at the onset, a spurious kick of dt/6 of the fault's impulse. For an onset on the time
    grid this is exact; otherwise the onset is delayed to the next step (less than dt).
    """
    return int(math.ceil(onset / dt - 1e-9))


@njit(cache=True)
def fault_torque(kind, p, x, k, prog, t, s, q, dq, tau, slots):
    """Replaced by the registered faults' dispatch (engine/generate.py) before anything runs."""
    raise RuntimeError("dftc: the fault dispatch is compiled by dftc.engine.generate.loops()")


@njit(cache=True, inline="always")
def add_fault_torques(faults, step, t, q, dq, tau):
    """The torque the actuators deliver in plant step ``step``: ``tau`` holds the commands on entry.

    Faults on the command act first, in the listed order; added faults are then added (each
    fault reads its own joint only).
    """
    joint, onset, onset_k, kind, acts, params, state, is_const, value, code, consts, co, ko, slots = faults
    prog = (is_const, value, code, consts, co, ko)
    for first in (1, 0):
        for k in range(joint.shape[0]):
            if acts[k] == first and step >= onset_k[k]:
                j = joint[k]
                tau[j] = fault_torque(kind[k], params[k], state[k], k, prog, t, max(t - onset[k], 0.0), q[j], dq[j],
                                      tau[j], slots)
