"""What `dftc run` does with its scenarios: run them (one alone, several as batches of one arm and
time grid each, one batch after the other), each after its fault-free twins for detection (their
thresholds are handed to the run, whose loop tallies its alarms at every control sample), write each
run's metrics, trace and figures, and print its per-joint table (studies/results.py)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from dftc.cli_parser import EXIT_DIVERGED


def batches(scenarios: list) -> list[list]:
    """The scenarios in groups that can share one batch (one arm, one time grid), in order of first appearance."""
    from dftc.engine.batch import SHARED_SIMULATION
    from dftc.io import realism
    from dftc.io.frozen import thaw
    groups: dict = {}
    for sc in scenarios:
        arm = {k: v for k, v in thaw(sc.robot_spec).items() if k != "joints"}   # placements, axes, gravity
        key = json.dumps([sc.robot, arm, sc.n_joints, thaw(sc.networks),
                          {k: sc.simulation[k] for k in SHARED_SIMULATION},
                          realism.is_ideal(sc.uncertainty, "uncertainty")], sort_keys=True)
        groups.setdefault(key, []).append(sc)
    return list(groups.values())


def run_scenarios(scenarios: list, out, threads: int | None = None, figures: bool = True,
                  detection: bool = True, log=print, table: bool = True) -> int:
    """Run ``scenarios`` into ``out``/<name>/; returns the exit code (EXIT_DIVERGED if any diverged)."""
    from dftc.engine.batch import BatchError
    from dftc.studies.outputs import prepare_output
    from dftc.studies.reproduce import fault_free_runs
    names = [sc.name for sc in scenarios]
    for k, name in enumerate(names):
        if name in names[:k]:
            raise BatchError(f"scenario[{k}].name: {name!r} is used twice; each run needs its own output folder")
    for sc in scenarios:
        if sc.faults and detection:
            fault_free_runs(sc)                 # their names fit (one line, exit 2) before anything runs
    prepare_output(out, names)
    groups = batches(scenarios) if len(scenarios) > 1 else [scenarios]
    code = 0
    for group in groups:
        code = max(code, _run_batch(group, out, threads, figures, detection, log, table, single=len(scenarios) == 1))
    return code


def _run_batch(scenarios: list, out, threads, figures: bool, detection: bool, log, table: bool,
               single: bool) -> int:
    from dftc.analysis import fdi
    from dftc.engine.batch import simulate_many
    from dftc.engine.sim import simulate
    from dftc.engine.watch import Watch
    from dftc.studies.outputs import write_run
    from dftc.studies.reproduce import fault_free_runs
    from dftc.studies.results import joint_table
    calibrated = [sc for sc in scenarios if sc.faults and detection]
    twins = [tw for sc in calibrated for tw in fault_free_runs(sc)]
    one = len(scenarios) == 1       # one file: its own timing
    twin_traces = [simulate(r) for r in twins] if one else simulate_many(twins, threads) if twins else []
    twin_of, at = {}, 0
    for sc in calibrated:
        k = sc.fdi["calibration_runs"]
        twin_of[sc.name], at = twin_traces[at:at + k], at + k
    watch = [Watch(thresholds=fdi.calibrated(twin_of[sc.name], sc.fdi)) if sc.name in twin_of else None
             for sc in scenarios]
    traces = [simulate(scenarios[0], watch[0])] if one else simulate_many(scenarios, threads, watch)
    traces += twin_traces
    code = 0
    for sc, tr in zip(scenarios, traces):
        m = write_run(tr, out, figures=figures, fault_free=twin_of.get(sc.name), fdi_settings=sc.fdi)
        log(f"{sc.name}: {m['simulated_time']:g} s simulated in {m['wall_time_s']:.2f} s -> {Path(out) / sc.name}")
        if table:
            log(joint_table(m))
        if not tr.completed:
            print(f"dftc: {sc.name}: {tr.message}", file=sys.stderr)
            code = EXIT_DIVERGED
    if not single:
        log(f"batch of {len(traces)} runs ({len(twins)} fault-free twins for detection) in "
            f"{sum(t.wall_time_s for t in traces):.2f} s, the twins first")
    elif twins:
        what = "its fault-free twin" if len(twins) == 1 else f"its {len(twins)} fault-free runs"
        log(f"{what} (detection thresholds) ran in {sum(t.wall_time_s for t in traces[1:]):.2f} s")
    return code
