"""One task of a campaign, run on a worker: a chunk of runs of one arm, simulated with the compiled
batch (batch.simulate_many, one thread), measured into Arrow tables.

A chunk's result depends on its runs alone: the same chunk gives the same tables on any worker.
Each judged run is judged against its own fdi.calibration_runs fault-free runs (reproduce.
fault_free_runs), simulated in the same task; runs of one calibration group share them.
"""
from __future__ import annotations

import os
import socket
import time
from collections import defaultdict

import pyarrow as pa

from ..reproduce import fault_free_runs
from ..robustness import run_key, simulate_unique
from ..schema import ScenarioError
from .columns import TIMING_SCHEMA, schemas
from .expand import recovery_from, run_name, scenario_of
from .rows import calibration, combined, error_rows, measure
from .spec import Campaign


def extra_types(c: Campaign) -> dict:
    """The Arrow type of each dotted-path axis."""
    from .columns import axis_type
    out = {}
    for p in c.paths:
        a = c.axes[p]
        vals = a.grid() if a.kind in ("list", "from") else (a.lo, a.hi)
        out[p] = axis_type(vals)
    return out


def build(c: Campaign, run_id: int, axes: dict):
    """(scenario, None) or (None, why it cannot be built)."""
    try:
        return scenario_of(c, axes, run_id), None
    except ScenarioError as exc:
        return None, str(exc)


def run_chunk(c: Campaign, chunk: int, runs: list[tuple[int, dict]], keep: frozenset = frozenset()) -> dict:
    """Simulate and measure the runs (run id, axes) of one chunk. Returns {"chunk", "runs", "joints",
    "timing" (Arrow tables), "traces" (run id -> Trace, for the ids in ``keep``)}."""
    t0 = time.perf_counter()
    built = {rid: (axes, *build(c, rid, axes)) for rid, axes in runs}
    cal_of: dict[int, tuple] = {}
    need = {}
    for rid, (_, sc, _) in built.items():
        if sc is not None:
            cal = fault_free_runs(sc)
            cal_of[rid] = tuple(run_key(x) for x in cal)
            for x in cal:
                need.setdefault(run_key(x), x)
    steps = {"calibration": 0}

    def reduce_cal(sc, tr):
        steps["calibration"] += tr.steps
        return calibration(tr, sc.fdi)

    s0 = time.perf_counter()
    thresholds = simulate_unique(need, reduce_cal, threads=1) if need else {}
    simulating = time.perf_counter() - s0
    judged: dict[str, list[int]] = defaultdict(list)
    scenarios = {}
    for rid, (_, sc, _) in built.items():
        if sc is not None:
            judged[run_key(sc)].append(rid)
            scenarios.setdefault(run_key(sc), sc)
    results, traces, timing = {}, {}, {}

    measuring = [0.0]

    def reduce(sc, tr):
        m0 = time.perf_counter()
        for rid in judged[run_key(sc)]:
            axes = built[rid][0]
            thr, why = combined([thresholds[k] for k in cal_of[rid]])
            results[rid] = measure(axes, rid, chunk, built[rid][1], tr,
                                   thr, why, recovery_from(c, axes), c.recovery["tolerance"])
            timing[rid] = (tr.wall_time_s, tr.steps)
            if rid in keep:
                traces[rid] = tr
        measuring[0] += time.perf_counter() - m0
        return None

    s0 = time.perf_counter()
    simulate_unique(scenarios, reduce, threads=1)
    simulating += time.perf_counter() - s0     # (measuring the runs, inside reduce, is counted in it)
    for rid, (axes, sc, why) in built.items():
        if sc is None:
            n = c.scenarios[axes["base"]].n_joints
            results[rid] = error_rows(axes, rid, chunk, run_name(c, rid), n, why)
            timing[rid] = (0.0, 0)
    order = [rid for rid, _ in runs]
    run_schema, joint_schema = schemas(extra_types(c))
    run_rows = [results[r][0] for r in order]
    joint_rows = [j for r in order for j in results[r][1]]
    wall = time.perf_counter() - t0
    worker = f"{socket.gethostname()}:{os.getpid()}"
    timing_rows = [{"run_id": r, "chunk": chunk, "wall_time_s": timing[r][0], "chunk_wall_s": wall,
                    "steps": timing[r][1], "calibration_steps": steps["calibration"] if k == 0 else 0,
                    "chunk_simulate_s": (simulating - measuring[0]) if k == 0 else 0.0, "worker": worker}
                   for k, r in enumerate(order)]
    return {"chunk": chunk, "runs": pa.Table.from_pylist(run_rows, schema=run_schema),
            "joints": pa.Table.from_pylist(joint_rows, schema=joint_schema),
            "timing": pa.Table.from_pylist(timing_rows, schema=TIMING_SCHEMA), "traces": traces}
