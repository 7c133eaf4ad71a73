"""One task of a campaign, run on a worker: a chunk of runs of one arm, simulated with the compiled
batch (batch.simulate_many, one thread), measured into Arrow tables.

A chunk's result depends on its runs alone: the same chunk gives the same tables on any worker.
Each judged run is judged against its own fdi.calibration_runs fault-free runs (reproduce.
fault_free_runs), simulated in the same task before it: their thresholds and the run's recovery
start are handed to its loop (engine/watch.py Watch), which tallies them at every control sample.
The runs of one calibration group (expand.calibration_key: the same axes but the fault) share
them, so they are built once per group.
"""
from __future__ import annotations

import os
import socket
import time
from collections import defaultdict

import numpy as np
import pyarrow as pa

from dftc.analysis import fdi
from dftc.components import registry
from dftc.engine.watch import Watch
from dftc.studies.reproduce import fault_free_runs
from dftc.studies.robustness import run_key, simulate_unique
from dftc.io.schema import ScenarioError
from dftc.studies.campaign.columns import TIMING_SCHEMA, axis_type, schemas
from dftc.studies.campaign.expand import calibration_key, recovery_from, run_name, scenario_of
from dftc.studies.campaign.rows import error_rows, measure
from dftc.studies.campaign.spec import Campaign


def extra_types(c: Campaign) -> dict:
    """The Arrow type of each dotted-path axis."""
    return {p: axis_type(c.axes[p].grid() if c.axes[p].kind in ("list", "from") else (c.axes[p].lo, c.axes[p].hi))
            for p in c.paths}


def build(c: Campaign, run_id: int, axes: dict):
    """(scenario, None) or (None, why it cannot be built)."""
    try:
        return scenario_of(c, axes, run_id), None
    except ScenarioError as exc:
        return None, str(exc)


def _watch(thresholds: list, since: list) -> Watch:
    """One judged run's Watch: its distinct sets of thresholds (None: not calibrated) and recovery starts."""
    sets = []
    for thr in thresholds:
        if thr is not None and not any(np.array_equal(thr, s) for s in sets):
            sets.append(thr)
    return Watch(thresholds=tuple(sets), since=tuple(sorted(set(since))))


def run_chunk(c: Campaign, chunk: int, runs: list[tuple[int, dict]], keep: frozenset = frozenset(),
              components: tuple = ((), ())) -> dict:
    """Simulate and measure the runs (run id, axes) of one chunk. Returns {"chunk", "runs", "joints",
    "timing" (Arrow tables), "traces" (run id -> (Trace, its calibration Traces, its fdi settings), for
    the ids in ``keep``)}. ``components`` is the client's registry.portable(): the user components
    its scenarios may name."""
    registry.restore(components)
    t0 = time.perf_counter()
    built = {rid: (axes, *build(c, rid, axes)) for rid, axes in runs}
    # the calibration runs of a group (the runs that differ only in their fault) are one set: built once
    group_cal: dict[tuple, tuple[str, ...]] = {}
    need, cal_of, key_of = {}, {}, {}
    for rid, (axes, sc, _) in built.items():
        if sc is None:
            continue
        g = calibration_key(axes)
        if g not in group_cal:
            cal = fault_free_runs(sc)
            group_cal[g] = tuple(run_key(x) for x in cal)
            need.update(zip(group_cal[g], cal))
        cal_of[rid] = group_cal[g]
        key_of[rid] = run_key(sc)
    kept_cal = {k for rid in keep if rid in cal_of for k in cal_of[rid]}
    cal_traces, steps, simulating = {}, {"calibration": 0}, 0.0
    cal_key = {id(x): k for k, x in need.items()}     # simulate_unique hands back these very objects

    def reduce_cal(sc, tr):
        steps["calibration"] += tr.steps
        k = cal_key[id(sc)]
        if k in kept_cal:
            cal_traces[k] = tr
        return fdi.calibrate(tr, sc.fdi)

    s0 = time.perf_counter()
    thresholds = simulate_unique(need, reduce_cal, threads=1) if need else {}
    simulating += time.perf_counter() - s0
    judged: dict[str, list[int]] = defaultdict(list)
    scenarios = {}
    for rid, k in key_of.items():
        judged[k].append(rid)
        scenarios.setdefault(k, built[rid][1])
    judged_key = {id(x): k for k, x in scenarios.items()}
    watch = {k: _watch([fdi.combine([thresholds[x] for x in cal_of[r]])[0] for r in rids],
                       [recovery_from(c, built[r][0]) for r in rids]) for k, rids in judged.items()}
    results, traces, timing, measuring = {}, {}, {}, [0.0]

    def reduce(sc, tr):
        m0 = time.perf_counter()
        for rid in judged[judged_key[id(sc)]]:
            axes, own, _ = built[rid]
            thr, why = fdi.combine([thresholds[k] for k in cal_of[rid]])
            results[rid] = measure(axes, rid, chunk, own, tr, thr, why, recovery_from(c, axes),
                                   c.recovery["tolerance"])
            timing[rid] = (tr.wall_time_s, tr.steps)
            if rid in keep:
                traces[rid] = (tr, [cal_traces[k] for k in cal_of[rid]], dict(own.fdi))
        measuring[0] += time.perf_counter() - m0

    s0 = time.perf_counter()
    simulate_unique(scenarios, reduce, threads=1, watch=watch)
    simulating += time.perf_counter() - s0 - measuring[0]
    for rid, (axes, sc, why) in built.items():
        if sc is None:
            results[rid] = error_rows(axes, rid, chunk, run_name(c, rid), c.scenarios[axes["base"]].n_joints, why)
            timing[rid] = (0.0, 0)
    order = [rid for rid, _ in runs]
    run_schema, joint_schema = schemas(extra_types(c))
    wall = time.perf_counter() - t0
    worker = f"{socket.gethostname()}:{os.getpid()}"
    timing_rows = [{"run_id": r, "chunk": chunk, "wall_time_s": timing[r][0], "chunk_wall_s": wall,
                    "steps": timing[r][1], "calibration_steps": steps["calibration"] if k == 0 else 0,
                    "chunk_simulate_s": simulating if k == 0 else 0.0, "worker": worker}
                   for k, r in enumerate(order)]
    return {"chunk": chunk, "runs": pa.Table.from_pylist([results[r][0] for r in order], schema=run_schema),
            "joints": pa.Table.from_pylist([j for r in order for j in results[r][1]], schema=joint_schema),
            "timing": pa.Table.from_pylist(timing_rows, schema=TIMING_SCHEMA), "traces": traces}
