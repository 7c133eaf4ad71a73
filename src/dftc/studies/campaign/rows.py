"""One run's rows (columns.py) from its Trace: metrics.json, detection, recovery.

The same functions make a campaign's rows on a worker and a replay's rows on this machine, so a
replay that simulates the same run gives the same rows bit for bit.
"""
from __future__ import annotations

import numpy as np

from dftc.analysis import fdi, tallies
from dftc.analysis.metrics import max_abs, run_metrics, t_end
from dftc.studies.robustness import faulty_joint
from dftc.studies.campaign import nulls
from dftc.studies.campaign.columns import JOINT, RUN

# metrics.json's per-joint keys that a joints row names otherwise (the run's own columns hold these names)
RENAMED = {"fault_onset": "joint_fault_onset"}


def recovery(trace, start: float, tolerance: float) -> list[tuple[float | None, bool]]:
    """(max |q_d - q| over t >= start, within tolerance) per joint; (None, False) without samples
    there or with a non-finite one, and not recovered where the run diverged. From every control
    sample: the tallies from ``start`` on (the campaign hands it to the run's Watch), else the samples."""
    m = trace.t >= start
    out = []
    with np.errstate(over="ignore", invalid="ignore"):
        e = trace.q_d[m] - trace.q[m]
    for j in range(trace.n_joints):
        s = tallies.span(trace, j, start)
        if s is not None:
            err = s.max(tallies.E)
        else:
            err = max_abs(e[:, j]) if m.any() and np.isfinite(e[:, j]).all() else None
        out.append((err, bool(trace.completed and err is not None and err <= tolerance)))
    return out


def _empty(keys) -> dict:
    return {k: None for k in keys}


def error_rows(axes: dict, run_id: int, chunk: int, name: str, n_joints: int, message: str) -> tuple[dict, list]:
    """The rows of a run whose scenario could not be built."""
    run = {**axes, **_empty(RUN), "run_id": run_id, "chunk": chunk, "scenario": name, "n_joints": n_joints,
           "error": message, "completed": False, "recovered": False,
           "estimate_nrmse_null": nulls.NOT_BUILT, "recovery_error_null": nulls.NOT_BUILT}
    return run, [{**run, **_empty(JOINT), "joint": j + 1} for j in range(n_joints)]


def measure(axes: dict, run_id: int, chunk: int, sc, trace, thresholds, why: str | None,
            start: float, tolerance: float) -> tuple[dict, list]:
    """(run row, joint rows) of one simulated run judged against ``thresholds`` (None: ``why``)."""
    m = run_metrics(trace)
    settings = sc.fdi
    det = fdi.detect(trace, thresholds, settings) if thresholds is not None else None
    fj, _ = faulty_joint(trace)
    rec = recovery(trace, start, tolerance)
    errs = [e for e, _ in rec]
    run = {**axes, "run_id": run_id, "chunk": chunk, "scenario": sc.name, "run": sc.run, "n_joints": sc.n_joints,
           "error": None, "completed": bool(trace.completed), "message": trace.message or None,
           "t_end": t_end(trace), "simulated_time": m["simulated_time"],
           "dt": trace.dt, "control_period": trace.control_period, "record_period": trace.record_period,
           "duration": trace.duration, "calibration_runs": int(settings["calibration_runs"]),
           "calibrated": det is not None, "detection_skipped": why if det is None else None,
           "isolated_joint": det["isolated_joint"] if det else None,
           "false_alarms": det["false_alarms"] if det else None,
           "monitored_s": fdi.monitored_s(trace, settings),
           "faulty_joint": fj, "detected": None, "isolated_correctly": None, "detection_delay": None,
           "estimate_nrmse": m["joints"][fj - 1]["fault_estimate_nrmse"] if fj else None,
           "recovery_from": float(start),
           "recovery_error": None if any(e is None for e in errs) else max(errs),
           "recovered": bool(trace.completed and all(ok for _, ok in rec))}
    end, post = run["t_end"], m["windows"][fj - 1]["post"][0] if fj else None
    onset = m["joints"][fj - 1]["fault_onset"] if fj else None
    run["estimate_nrmse_null"] = nulls.estimate(run["estimate_nrmse"], fj, run["completed"], post, end,
                                                trace.duration, onset)
    fault_onset = axes.get("fault_onset")
    run["recovery_error_null"] = nulls.recovery(run["recovery_error"], run["completed"], float(start), end,
                                                trace.duration, fault_onset, start - (fault_onset or 0.0))
    if det is not None and fj is not None:
        delay = det["joints"][fj - 1]["detection_delay"]
        run.update(detected=delay is not None, isolated_correctly=det["isolated_joint"] == fj, detection_delay=delay)
    joints = []
    for j, (jm, w) in enumerate(zip(m["joints"], m["windows"])):
        d = det["joints"][j] if det else {}
        joints.append({**run, **{RENAMED.get(k, k): v for k, v in jm.items()},
                       "pre_start": w["pre"][0], "pre_end": w["pre"][1], "post_start": w["post"][0],
                       "transient_start": w["transient"][0] if w["transient"] else None,
                       "transient_end": w["transient"][1] if w["transient"] else None,
                       "threshold": d.get("threshold"), "first_alarm": d.get("first_alarm"),
                       "joint_detection_delay": d.get("detection_delay"),
                       "joint_recovery_error": rec[j][0], "joint_recovered": rec[j][1]})
    return _exact(run, axes, RUN), [_exact(r, axes, {**RUN, **JOINT}) for r in joints]


def _exact(row: dict, axes: dict, columns: dict) -> dict:
    """``row`` if it holds exactly the axes and ``columns``: a metric that analysis/metrics.py adds or renames
    is never dropped, nor a column left null, without a word."""
    expected = set(axes) | set(columns)
    if set(row) != expected:
        raise KeyError(f"campaign rows: missing {sorted(expected - set(row))}, unknown {sorted(set(row) - expected)}")
    return row
