"""What `dftc run` does with its scenarios: run them (one alone, several as a batch), each after
its fault-free twins for detection (their thresholds are handed to the run, whose loop tallies
its alarms at every control sample), and write each run's metrics, trace and figures."""
from __future__ import annotations

import sys
from pathlib import Path

from dftc.cli_parser import EXIT_DIVERGED


def run_scenarios(scenarios: list, out, threads: int | None = None, figures: bool = True,
                  detection: bool = True, log=print) -> int:
    """Run ``scenarios`` into ``out``/<name>/; returns the exit code (EXIT_DIVERGED if any diverged)."""
    from dftc.analysis import fdi
    from dftc.engine.batch import BatchError, simulate_many
    from dftc.engine.sim import simulate
    from dftc.engine.watch import Watch
    from dftc.studies.outputs import prepare_output, write_run
    from dftc.studies.reproduce import fault_free_runs
    names = [sc.name for sc in scenarios]
    for k, name in enumerate(names):
        if name in names[:k]:
            raise BatchError(f"scenario[{k}].name: {name!r} is used twice; each run needs its own output folder")
    calibrated = [sc for sc in scenarios if sc.faults and detection]
    twins = [tw for sc in calibrated for tw in fault_free_runs(sc)]
    prepare_output(out, names)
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
        if not tr.completed:
            print(f"dftc: {sc.name}: {tr.message}", file=sys.stderr)
            code = EXIT_DIVERGED
    if len(scenarios) > 1:
        log(f"batch of {len(traces)} runs ({len(twins)} fault-free twins for detection) in "
            f"{sum(t.wall_time_s for t in traces):.2f} s, the twins first")
    elif twins:
        what = "its fault-free twin" if len(twins) == 1 else f"its {len(twins)} fault-free runs"
        log(f"{what} (detection thresholds) ran in {sum(t.wall_time_s for t in traces[1:]):.2f} s")
    return code
