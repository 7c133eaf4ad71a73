"""``dftc robustness``: the scheme measured under the realistic preset, over many seeds.

Every run is a scenario under ``preset = "realistic"`` (docs/REALISM.md) with the 1 kHz control
period written explicitly (the paper files write 1e-4 s), dt unchanged. Studies (``Plan``):

* ``main``: the paper's two faults and the library's, each observer level x the DFTC controllers
  (dftc, dftc_nocomp: regime practical with STUDY_GAINS) and the baselines (pid, smc,
  computed_torque), seeds 1..``seeds``;
* ``practical_as_is``: dftc with the practical regime's gains unchanged (how many runs diverge);
* ``false_alarm``: fault-free runs of paper_config_a, dftc, per observer level, enough of them for
  FALSE_ALARM_HOURS of monitored operation: the main study's seeds, several noise realisations each,
  every one judged by its seed's calibration runs (``false_alarm_plan``);
* ``adaptation``: dftc, local observer, the paper's configurations, the RBF networks' learning on
  and off (ADAPTATION_OFF);
* ``noise_sweep`` / ``mismatch_sweep``: dftc on paper_config_a as the torque sensor's noise grows
  and as the model's spreads grow;
* ``diagnosis``: on the paper's configurations, dftc at every observer level and every variant that
  diverges in most seeds, with one part of the preset removed at a time, all of them together, and the
  preset off (what limits it);
* ``tuned`` / ``false_alarm_tuned``: on the paper's configurations, every controller at every built-in
  observer level with the study gains and with the shipped tuned gains (studies/tuned_gains.py), on
  seeds no tune saw, and the tuned dftc's fault-free hour per level.

Each judged run with a fault is judged by FDI (analysis/fdi.py) against the thresholds of its own
``fdi.calibration_runs`` fault-free runs (reproduce.fault_free_runs: the run's seed, run numbers
1..5, never the run's own noise). Identical runs (the scenario's every field but its name and
description) are simulated once: the calibration runs of the four configuration-A scenarios are
shared, and a sweep point at the preset's value is the main study's run.

Where each part lives: the variants, gains and cases (``Plan``) in robustness_cases.py, the judged
runs in robustness_plan.py, running and the per-run measures in robustness_runs.py, the statistics
in robustness_stats.py; this module re-exports their names.
"""
from __future__ import annotations

import json
import platform
import resource
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from dftc.io.atomic import write_text
from dftc.engine.batch import check_threads
from dftc.io.frozen import thaw
from dftc.io.machine import cpu_name
from dftc.io.scenario import ScenarioError
from dftc.studies.tuned_gains import untuned
from dftc.studies.robustness_cases import (  # noqa: F401  (re-exported)
    ADAPTATION_OFF, BASES, COMMAND, CONTROL_PERIOD, CONTROLLERS, DIAGNOSIS_BASES, DIAGNOSIS_CASES, DIAGNOSIS_SHARE,
    FALSE_ALARM_BASE, FALSE_ALARM_HOURS, LEVELS, MISMATCH_KEYS, MISMATCH_POINTS, NOISE_POINTS, ONSET_SHARE,
    RECORD_BUDGET_MB, RELATIVE_SPREADS, SPREAD_CAP, STUDY_GAINS, SWEEP_BASE, Entry, Plan)
from dftc.studies.robustness_plan import (  # noqa: F401  (re-exported)
    diagnosed, diagnosis_entries, false_alarm_plan, false_alarm_runs, mismatch_changes, plan_entries, realistic,
    study_variant, tuned_entries)
from dftc.studies.robustness_runs import (  # noqa: F401  (re-exported)
    faulty_joint, measure, run_entries, run_key, simulate_unique, tracking_after)
from dftc.studies.robustness_stats import (  # noqa: F401  (re-exported)
    detected_isolated, poisson_interval, quantiles, share, summarize, summarize_false_alarms, summarize_runs)


# ----------------------------------------------------------------------------- the study

MAX_SEEDS = 100_000


def check_seeds(seeds) -> None:
    """``seeds`` is a whole number in [1, MAX_SEEDS], or ScenarioError naming it."""
    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 1 <= seeds <= MAX_SEEDS:
        raise ScenarioError(f"seeds: must be a whole number in [1, {MAX_SEEDS}], got {seeds!r}")


def _cpu_seconds() -> float:
    """User and system time of this process, all its threads."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def robustness(out_dir, docs_dir=None, threads=None, seeds=20, log=None, _plan: Plan | None = None,
               tuned=None) -> dict:
    """Run the studies; write DIR/robustness.json (every row, the summaries and how they were made),
    DIR/ROBUSTNESS.md and DIR/robustness_sweeps.png, and with ``docs_dir`` DOCS/ROBUSTNESS.md and
    DOCS/figures/robustness_sweeps.png. Returns the JSON document."""
    check_threads(threads)
    check_seeds(seeds)
    plan = _plan or Plan(seeds=seeds, tuned=None if tuned is None else str(tuned))
    t0, cpu0 = time.perf_counter(), _cpu_seconds()
    out = Path(out_dir)
    entries = plan_entries(plan) + tuned_entries(plan)
    if log:
        log(f"robustness: {len(entries)} judged runs planned ({plan.seeds} seeds per variant)")
    calibrations: dict = {}
    rows, counts = run_entries(entries, threads, log, calibrations)
    if plan.diagnose:
        main = {(r["scenario"], r["controller"], r["observer"], r["seed"]): r for r in rows if r["study"] == "main"}
        more = diagnosis_entries(list(main.values()), plan)
        same = [e for e in more if not DIAGNOSIS_CASES[e.labels["case"]]]      # the main study's own runs
        new = [e for e in more if DIAGNOSIS_CASES[e.labels["case"]]]
        rows += [{**main[tuple(e.labels[k] for k in ("scenario", "controller", "observer", "seed"))], **e.labels}
                 for e in same]
        if new:
            if log:
                log(f"diagnosis: {len(new)} runs with one part of the preset removed")
            extra, c2 = run_entries(new, threads, log, calibrations)
            rows += extra
            counts = {k: counts[k] + c2[k] for k in counts}
    wall, cpu = time.perf_counter() - t0, _cpu_seconds() - cpu0
    probe = realistic(FALSE_ALARM_BASE, plan)
    meta = {
        "command": COMMAND, "cpu": cpu_name(), "platform": platform.platform(), "python": platform.python_version(),
        "threads": threads, "plan": {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(plan).items()},
        "calibration_runs": probe.fdi["calibration_runs"], "fdi": thaw(probe.fdi),
        "control_period": probe.simulation["control_period"], "dt": probe.simulation["dt"],
        "study_gains": STUDY_GAINS, "tuned_gains": plan.tuned or "src/dftc/tuned", "untuned": list(untuned(plan.tuned)),
        "adaptation_off": ADAPTATION_OFF, "spread_cap": SPREAD_CAP,
        "mismatch": {str(x): mismatch_changes(x) for x in plan.mismatch},
        "diagnosis_cases": DIAGNOSIS_CASES, "rows": len(rows), **counts,
        "runs_simulated": counts["calibration_runs_simulated"] + counts["judged_runs_simulated"],
        "wall_time_s": wall, "cpu_time_s": cpu,
    }
    doc = {"meta": meta, "summary": summarize(rows), "rows": rows}
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "robustness.json", json.dumps(doc, indent=1, default=_json) + "\n")
    write_documents(doc, out, docs_dir)
    if log:
        log(f"robustness: {meta['runs_simulated']} runs simulated in {wall:.0f} s")
    return doc


def write_documents(doc: dict, out_dir, docs_dir=None) -> None:
    """From the JSON document alone: DIR/ROBUSTNESS.md and DIR/robustness_sweeps.png, and with
    ``docs_dir`` DOCS/ROBUSTNESS.md and DOCS/figures/robustness_sweeps.png."""
    from dftc.studies.robustness_doc import document
    from dftc.studies.robustness_plot import plot_sweeps
    out = Path(out_dir)
    plot_sweeps(doc["summary"], out / "robustness_sweeps.png")
    write_text(out / "ROBUSTNESS.md", document(doc, image_prefix=""))
    if docs_dir is not None:
        docs = Path(docs_dir)
        (docs / "figures").mkdir(parents=True, exist_ok=True)
        plot_sweeps(doc["summary"], docs / "figures" / "robustness_sweeps.png")
        write_text(docs / "ROBUSTNESS.md", document(doc, image_prefix="figures/"))


def _json(x):
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, np.bool_):
        return bool(x)
    raise TypeError(f"not JSON: {type(x).__name__}")


__all__ = ["robustness", "Plan", "plan_entries", "run_entries", "measure", "summarize", "quantiles", "share",
           "poisson_interval", "STUDY_GAINS", "ADAPTATION_OFF"]
