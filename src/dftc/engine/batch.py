"""Campaigns: many scenarios of one arm in one compiled call, parallel over the cores.

``simulate_many(scenarios)`` runs scenarios that share the robot model, the RBF layouts and
the time grid (dt, duration, control period, recording), and may differ in everything else:
faults, trajectories, gains, friction, initial state, divergence limit. Each returned Trace is
bit-identical to ``sim.simulate`` of the same scenario.
"""
from __future__ import annotations

import time

import numba
import numpy as np

from dftc.engine.generate import loops
from dftc.engine.inputs import Arms, Grid, Models, Modules, Record
from dftc.components.faults import FaultTable
from dftc.robot.plant import local_array
from dftc.io.scenario import Scenario
from dftc.engine.compile_notice import compiling
from dftc.io.schema import record_bytes, recording
from dftc.engine.build import build, engine_kind, initial_states, make_trace, record_buffers, record_every
from dftc.io.trace import Trace

SHARED_SIMULATION = ("dt", "duration", "control_period", "record_every", "max_samples", "integrator")


class BatchError(ValueError):
    """Scenarios that cannot share one batch; the message names the field."""


def check_threads(threads: int | None) -> None:
    """A thread count is None (all numba may use) or a whole number in [1, that]."""
    limit = numba.config.NUMBA_NUM_THREADS
    if threads is not None and not 1 <= threads <= limit:
        raise BatchError(f"threads: must be a whole number in [1, {limit}] (the cores numba may use), got {threads}")


def _check_compatible(scenarios: list[Scenario]) -> None:
    if not scenarios:
        raise BatchError("scenarios: expected at least one scenario")
    first = scenarios[0]
    for k, sc in enumerate(scenarios[1:], start=1):
        if sc.robot != first.robot:
            raise BatchError(f"scenarios[{k}].robot: one batch runs one arm, the first scenario's "
                             f"{first.robot!r}; got {sc.robot!r}")
        if sc.n_joints != first.n_joints:
            raise BatchError(f"scenarios[{k}].robot: {sc.n_joints} joints, the first scenario has {first.n_joints}")
        if sc.networks != first.networks:
            raise BatchError(f"scenarios[{k}].networks: must equal the first scenario's in one batch")
        for key in SHARED_SIMULATION:
            if sc.simulation[key] != first.simulation[key]:
                raise BatchError(f"scenarios[{k}].simulation.{key}: must equal the first scenario's "
                                 f"{first.simulation[key]!r} in one batch, got {sc.simulation[key]!r}")


def _check_memory(scenarios: list[Scenario]) -> None:
    """The batch's record buffers together stay within the smallest ``simulation.max_record_mb`` of its runs."""
    first = scenarios[0]
    need = len(scenarios) * record_bytes(first.n_joints, recording(first.simulation)[3]) / 2 ** 20
    k, sc = min(enumerate(scenarios), key=lambda r: r[1].simulation["max_record_mb"])
    if need > sc.simulation["max_record_mb"]:
        raise BatchError(f"scenarios[{k}].simulation.max_record_mb: a batch of {len(scenarios)} runs records "
                         f"{need:.4g} MiB, more than its limit {sc.simulation['max_record_mb']:g}; "
                         "run fewer at a time or record less")


def _kinematics(p) -> tuple | None:
    """(R0, p0, axis, gravity) of a Plant.compiled() chain, None for the closed form."""
    return None if p[1] is None else (p[1][0], p[1][1], p[1][2], p[1][6])


def _same_arm(a: tuple, b: tuple) -> bool:
    """Two Plant.compiled() tuples describe the same kinematic arm (one kind, one closed form,
    one set of joint placements, axes and gravity); masses and inertias may differ."""
    if not np.array_equal(a[0], b[0]) or (a[1] is None) != (b[1] is None):
        return False
    return a[1] is None or all(np.array_equal(x, y) for x, y in zip(_kinematics(a), _kinematics(b)))


def _inertial(compiled: list[tuple]) -> tuple:
    """Each run's (mass, com, inertia, armature), stacked; unused (empty) for the closed form."""
    if compiled[0][1] is None:
        return tuple(np.zeros((len(compiled), 0)) for _ in range(4))
    return tuple(np.stack([c[1][k] for c in compiled]) for k in (3, 4, 5, 7))


def _stack_trajectories(built) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    K = max(b.trajectory[0].shape[1] for b in built)
    n = built[0].plant.n
    terms = np.zeros((len(built), n, K, 3))
    for r, b in enumerate(built):
        terms[r, :, :b.trajectory[0].shape[1]] = b.trajectory[0]
    counts = np.stack([b.trajectory[1] for b in built])
    offsets = np.stack([b.trajectory[2] for b in built])
    return terms, counts, offsets


def simulate_many(scenarios: list[Scenario], threads: int | None = None) -> list[Trace]:
    """Run every scenario in one compiled call on ``threads`` cores (default: all numba may use).

    Each Trace's ``wall_time_s`` is its share of the call's wall time (wall time / B).
    """
    _check_compatible(scenarios)
    check_threads(threads)
    _check_memory(scenarios)
    built = [build(sc) for sc in scenarios]
    b0 = built[0]
    plants = [b.plant.compiled() for b in built]
    models = [b.model.compiled() for b in built]
    for k in range(1, len(built)):
        if not (_same_arm(plants[k], plants[0]) and _same_arm(models[k], models[0])):
            raise BatchError(f"scenarios[{k}].robot: one batch runs one arm; its joints or its kind of model "
                             "(closed form or chain, which [uncertainty] decides) differ from the first scenario's")
    B = len(built)
    every = record_every(b0.scenario)
    rec_t, rec = record_buffers(b0, runs=(B,))
    faults = FaultTable.from_scenario([f for b in built for f in b.scenario.faults],
                                      [p for b in built for p in b.scenario.programs])
    fault_start = np.zeros(B + 1, dtype=np.int64)
    np.cumsum([len(b.scenario.faults) for b in built], out=fault_start[1:])
    terms, counts, offsets = _stack_trajectories(built)
    cf = plants[0][0]
    work = np.stack([b.plant.workspace() for b in built])
    friction = np.stack([b.plant.friction for b in built])
    jp = np.stack([b.params for b in built])
    q0 = np.stack([b.q0 for b in built])
    dq0 = np.stack([b.dq0 for b in built])
    div = np.array([b.scenario.simulation["divergence_limit"] for b in built], dtype=np.float64)
    networks = b0.networks.arrays()
    out = np.zeros((B, 4), dtype=np.int64)
    dt = b0.scenario.simulation["dt"]
    local = np.stack([local_array(b.local) for b in built])
    arms = Arms(cf, _kinematics(plants[0]), _inertial(plants), work, friction, local,
                np.stack([b.pickup for b in built]))
    models_ = Models(models[0][0], _kinematics(models[0]), _inertial(models), np.stack([b.model.friction for b in built]))
    hw, key = np.stack([b.hw for b in built]), np.stack([b.key for b in built])
    trajs = (terms, counts, offsets)
    run_batch = loops().run_batch
    previous = numba.get_num_threads()
    numba.set_num_threads(threads or previous)
    try:
        # a zero-step call compiles (or loads from the disk cache) outside the timing
        with compiling(engine_kind(b0) if B == 1 else f"batches of {engine_kind(b0)}"):
            run_batch(arms, models_, faults.compiled(dt), fault_start, trajs,
                      Modules(jp, np.stack([initial_states(b) for b in built]), networks, hw, key),
                      Grid(q0, dq0, dt, 0, b0.ctrl_every, 1, div), Record(rec_t[:, :0], rec[:, :, :0]), out)
        js = np.stack([initial_states(b) for b in built])
        t0 = time.perf_counter()
        run_batch(arms, models_, faults.compiled(dt), fault_start, trajs, Modules(jp, js, networks, hw, key),
                  Grid(q0, dq0, dt, b0.n_steps, b0.ctrl_every, every, div), Record(rec_t, rec), out)
        wall = time.perf_counter() - t0
    finally:
        numba.set_num_threads(previous)
    return [make_trace(b, every, rec_t[r], rec[r], *(int(v) for v in out[r]), wall / B) for r, b in enumerate(built)]
