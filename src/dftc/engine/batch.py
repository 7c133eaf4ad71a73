"""Campaigns: many scenarios of one arm, side by side on the cores.

``simulate_many(scenarios)`` runs scenarios that share the robot model, the RBF layouts and
the time grid (dt, duration, control period, recording), and may differ in everything else:
faults, trajectories, gains, friction, initial state, divergence limit. Each returned Trace is
bit-identical to ``sim.simulate`` of the same scenario.
"""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

from dftc.engine.generate import loops
from dftc.engine.inputs import run_inputs
from dftc.engine.watch import tally_inputs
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
    return a[1] is None or all(np.array_equal(a[1][k], b[1][k]) for k in (0, 1, 2, 6))


def simulate_many(scenarios: list[Scenario], threads: int | None = None, watch: list | None = None) -> list[Trace]:
    """Run every scenario on ``threads`` threads (default: as many as numba may use), each run the
    same compiled ``run_loop`` as a single simulation, which releases the GIL; ``watch``: one
    engine/watch.py Watch (or None) per scenario, how its run is judged beyond its own faults.

    Each Trace's ``wall_time_s`` is its share of the call's wall time (wall time / B).
    """
    _check_compatible(scenarios)
    watch = [None] * len(scenarios) if watch is None else list(watch)
    if len(watch) != len(scenarios):
        raise BatchError(f"watch: one per scenario, got {len(watch)} for {len(scenarios)}")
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
    tallies = [tally_inputs(b, w, every) for b, w in zip(built, watch)]
    out = np.zeros((B, 4), dtype=np.int64)
    made = loops()
    run_loop = made.run_loop

    def run(r: int) -> None:      # the compiled loop releases the GIL: the runs go side by side on threads
        out[r] = run_loop(*run_inputs(made, built[r], initial_states(built[r]), every, rec_t[r], rec[r], tallies[r]))

    # a zero-step call compiles (or loads from the disk cache) outside the timing
    with compiling(engine_kind(b0)):
        run_loop(*run_inputs(made, b0, initial_states(b0), every, rec_t[0, :0], rec[0, :, :0],
                             tally_inputs(b0, None, every), n_steps=0))
    t0 = time.perf_counter()
    workers = min(B, threads or numba.config.NUMBA_NUM_THREADS)
    if workers == 1:
        for r in range(B):
            run(r)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            for f in [pool.submit(run, r) for r in range(B)]:
                f.result()
    wall = time.perf_counter() - t0
    return [make_trace(b, every, rec_t[r], rec[r], *(int(v) for v in out[r]), wall / B, tally=tallies[r])
            for r, b in enumerate(built)]
