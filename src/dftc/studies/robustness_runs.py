"""Running and measuring the robustness study's runs: each distinct run (``run_key``) simulated once,
batched by arm and time grid (``simulate_unique``), and judged against its calibration runs.

Per run (``measure``): ``nrmse`` the faulty joint's fault_estimate_nrmse of analysis/metrics.py (RMS(f̂ − f) /
RMS(f) over its post window [onset + 1 s, end]); ``tracking_faulty`` RMS(q_d − q) of the faulty
joint from its onset to the end, ``tracking_worst`` the largest of that over the joints, each from
the first onset (``tracking_after``); ``detection_delay``, ``isolated_joint``, ``false_alarms``
(fdi.detect); ``completed`` (the run did not diverge). The faulty joint is the joint of the first
fault.
"""
from __future__ import annotations

import hashlib
import json
import time
from collections import defaultdict

import numpy as np

from dftc.analysis import fdi
from dftc.io import realism
from dftc.engine.batch import SHARED_SIMULATION, simulate_many
from dftc.engine.watch import Watch
from dftc.io.frozen import thaw
from dftc.analysis import tallies
from dftc.analysis.metrics import joint_metrics, own_onsets, rms, t_end
from dftc.studies.robustness_cases import RECORD_BUDGET_MB, Entry
from dftc.io.scenario import Scenario
from dftc.io.schema import record_bytes, recording


def run_key(sc: Scenario) -> str:
    """What makes two runs the same run: every field but the name and the description."""
    d = sc.to_dict()
    d.pop("name")
    d.pop("description", None)
    return json.dumps(d, sort_keys=True)


def _batch_group(sc: Scenario) -> str:
    """Runs that can share one simulate_many call (one arm, one time grid, one kind of model)."""
    return json.dumps([sc.robot, sc.n_joints, thaw(sc.networks), {k: sc.simulation[k] for k in SHARED_SIMULATION},
                       realism.is_ideal(sc.uncertainty, "uncertainty")], sort_keys=True)


# ----------------------------------------------------------------------------- per-run measures

def faulty_joint(trace) -> tuple[int | None, float | None]:
    """(joint, own onset) of the first fault (earliest onset, lowest joint); (None, None) without faults."""
    own = own_onsets(trace.fault_joints, trace.fault_onsets)
    if not own:
        return None, None
    j = min(own, key=lambda k: (own[k], k))
    return j, own[j]


def tracking_after(trace, joint: int, start: float) -> float | None:
    """RMS(q_d − q) of ``joint`` (1-based) over t >= ``start`` (metrics.rms: None without samples or
    when not finite), of every control sample."""
    s = tallies.span(trace, joint - 1, start)
    if s is not None:
        return s.rms(tallies.E)
    m = trace.t >= start
    with np.errstate(over="ignore", invalid="ignore"):
        e = trace.q_d[m, joint - 1] - trace.q[m, joint - 1]
    return rms(e)


def measure(trace, thresholds: np.ndarray | None, settings: dict) -> dict:
    """The per-run quantities of the module docstring. Without thresholds (no calibration, or one
    that diverged) the FDI fields are None and ``calibrated`` is false."""
    joint, onset = faulty_joint(trace)
    end = t_end(trace)
    out = {"completed": bool(trace.completed), "t_end": 0.0 if end is None else end,
           "calibrated": thresholds is not None, "faulty_joint": joint,
           "monitored_s": fdi.monitored_s(trace, settings),
           "nrmse": None, "tracking_faulty": None, "tracking_worst": None, "detection_delay": None,
           "isolated_joint": None, "false_alarms": None,
           "thresholds": None if thresholds is None else [float(x) for x in thresholds]}
    if joint is not None:
        out["nrmse"] = joint_metrics(trace)[joint - 1]["fault_estimate_nrmse"]
        out["tracking_faulty"] = tracking_after(trace, joint, onset)
        first = min(trace.fault_onsets)
        each = [tracking_after(trace, j, first) for j in range(1, trace.n_joints + 1)]
        out["tracking_worst"] = None if any(x is None for x in each) else max(each)
    if thresholds is not None:
        rep = fdi.detect(trace, thresholds, settings)
        out["false_alarms"] = rep["false_alarms"]
        out["isolated_joint"] = rep["isolated_joint"]
        if joint is not None:
            out["detection_delay"] = rep["joints"][joint - 1]["detection_delay"]
    return out


# ----------------------------------------------------------------------------- running

def _chunks(keys: list[str], scenarios: dict[str, Scenario], budget_mb: float):
    """``keys`` in runs-per-call pieces whose record buffers stay within ``budget_mb``."""
    sc = scenarios[keys[0]]
    per_run = record_bytes(sc.n_joints, recording(sc.simulation)[3]) / 2 ** 20
    size = max(1, int(min(budget_mb, sc.simulation["max_record_mb"]) // max(per_run, 1e-9)))
    for k in range(0, len(keys), size):
        yield keys[k:k + size]


def _spread_order(key: str) -> str:
    """A fixed order unrelated to the variants: the runs of one variant (which may all stop early) do not
    crowd one thread's share of a batch (numba divides a batch into equal contiguous parts)."""
    return hashlib.sha256(key.encode()).hexdigest()


def simulate_unique(scenarios: dict[str, Scenario], reduce, threads=None, log=None, what="runs",
                    watch: dict | None = None) -> dict:
    """reduce(scenario, trace) of every scenario (keyed by run_key), batched by arm and time grid;
    ``watch``: the engine/watch.py Watch of some of the keys."""
    watch = watch or {}
    groups: dict[str, list[str]] = defaultdict(list)
    for k in sorted(scenarios, key=_spread_order):
        groups[_batch_group(scenarios[k])].append(k)
    out, done, t0 = {}, 0, time.perf_counter()
    for keys in groups.values():
        for chunk in _chunks(keys, scenarios, RECORD_BUDGET_MB):
            traces = simulate_many([scenarios[k] for k in chunk], threads, [watch.get(k) for k in chunk])
            for k, tr in zip(chunk, traces):
                out[k] = reduce(scenarios[k], tr)
            del traces
            done += len(chunk)
            if log:
                log(f"{what}: {done} of {len(scenarios)} simulated ({time.perf_counter() - t0:.0f} s)")
    return out


def run_entries(entries: list[Entry], threads=None, log=None, calibrations: dict | None = None) -> tuple[list, dict]:
    """Simulate what ``entries`` need, each distinct run once, and return (rows, counts): one row per
    entry, its labels and measure(). ``calibrations`` (run_key -> fdi.calibrate of that run) is reused
    and extended."""
    calibrations = {} if calibrations is None else calibrations
    need: dict[str, Scenario] = {}
    for e in entries:
        for c in e.calibration:
            k = run_key(c)
            if k not in calibrations:
                need.setdefault(k, c)
    calibrations.update(simulate_unique(need, lambda sc, tr: fdi.calibrate(tr, sc.fdi), threads, log,
                                        "calibration runs"))
    runs: dict[str, Scenario] = {}
    judged_as: dict[str, set] = defaultdict(set)     # a run judged against several calibration sets keeps each
    keys = []
    for e in entries:
        rk, cal = run_key(e.run), tuple(run_key(c) for c in e.calibration)
        runs.setdefault(rk, e.run)
        judged_as[rk].add(cal)
        keys.append((rk, cal))

    def thresholds(cal):
        return fdi.combine([calibrations[c] for c in cal])[0]

    def reduce(sc, tr):
        return {cal: measure(tr, thresholds(cal), sc.fdi) for cal in judged_as[run_key(sc)]}

    # each judged run is handed its thresholds, so that its loop tallies its alarms at every sample
    watch = {rk: Watch(thresholds=tuple(t for t in map(thresholds, cals) if t is not None))
             for rk, cals in judged_as.items()}
    measured = simulate_unique(runs, reduce, threads, log, "judged runs", watch)
    rows = [{**e.labels, **measured[rk][cal]} for e, (rk, cal) in zip(entries, keys)]
    return rows, {"calibration_runs_simulated": len(need), "judged_runs_simulated": len(runs)}

