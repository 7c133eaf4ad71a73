"""A run's results where a researcher looks for them: its detection as ``dftc run`` computes it
(calibration runs first), and the per-joint table ``dftc run`` prints from its metrics.json."""
from __future__ import annotations

from dftc.io.scenario import Scenario, loads
from dftc.io.trace import Trace

NONE = "—"


def scenario_of(trace: Trace, scenario: Scenario | None = None) -> Scenario:
    """``scenario``, or the Scenario ``trace`` ran (``trace.ran``: every simulated run; or
    ``trace.scenario_toml``, read from trace.npz); ValueError where there is neither."""
    if scenario is not None:
        return scenario
    if trace.ran is not None:
        return trace.ran
    if not trace.scenario_toml:
        raise ValueError(f"trace {trace.scenario!r} does not carry its scenario: pass it, detect(trace, scenario)")
    return loads(trace.scenario_toml)


def detect(trace: Trace | None, scenario: Scenario) -> dict:
    """The ``detection`` entry ``dftc run`` writes into metrics.json for ``scenario``: its
    ``fdi.calibration_runs`` fault-free runs simulated first, their thresholds, and ``trace`` judged
    against them (simulated again, handed the thresholds, where it skipped samples and was not handed
    them; simulated where ``trace`` is None). A scenario without faults: {"skipped": why}."""
    from dftc.analysis import fdi, tallies
    from dftc.engine.sim import simulate
    from dftc.engine.watch import Watch
    from dftc.studies.outputs import detection, json_safe
    from dftc.studies.reproduce import fault_free_runs
    if not scenario.faults:
        return {"skipped": "the scenario has no fault, so dftc run calibrates no threshold",
                "settings": dict(scenario.fdi)}
    twins = [simulate(r) for r in fault_free_runs(scenario)]
    thr = fdi.calibrated(twins, scenario.fdi)
    if trace is None or (thr and tallies.used(trace) and tallies.alarms_of(trace, thr[0]) is None):
        trace = simulate(scenario, Watch(thresholds=thr))
    return json_safe(detection(trace, twins, scenario.fdi))


def _num(x) -> str:
    return f"{x:.4g}"


def _why_empty(m: dict, k: int, window: str) -> str:
    """Why joint k's value over ``window`` (pre or post) is None in metrics ``m``."""
    if not m["completed"]:
        return f"{NONE} diverged"
    start, end = m["windows"][k][window]
    t_end = m["simulated_time"]
    if end is not None and end <= start:
        return f"{NONE} onset before {start:g} s"
    if start >= t_end:
        return f"{NONE} run ends before {start:g} s"
    return f"{NONE} no samples"


def joint_rows(m: dict) -> list[list[str]]:
    """One row of text per joint of metrics ``m`` (metrics.json): fault onset, tracking RMSE
    before and after the onset, estimate NRMSE, detection delay and first alarm."""
    det = m.get("detection")
    faulty_run = any(j["fault_onset"] is not None for j in m["joints"])
    rows = []
    for k, j in enumerate(m["joints"]):
        pre, post = j["tracking_rmse_pre"], j["tracking_rmse_post"]
        onset = j["fault_onset"]
        if onset is None:
            nrmse = f"{NONE} no fault" if not faulty_run else f"{NONE} healthy joint"
        elif j["fault_estimate_nrmse"] is not None:
            nrmse = _num(j["fault_estimate_nrmse"])
        elif j["tracking_rmse_post"] is None:
            nrmse = _why_empty(m, k, "post")
        else:
            nrmse = f"{NONE} fault is 0 after onset"
        if det is None:
            delay = alarm = f"{NONE} {'no fault' if not faulty_run else 'not run (--no-detection)'}"
        elif "skipped" in det:
            delay = alarm = f"{NONE} not calibrated"
        else:
            dj = det["joints"][k]
            if onset is None:
                delay = f"{NONE} healthy joint"
            else:
                delay = _num(dj["detection_delay"]) if dj["detection_delay"] is not None else f"{NONE} not detected"
            alarm = f"{NONE} none" if dj["first_alarm"] is None else f"{dj['first_alarm']:.6g}"
            if det["isolated_joint"] == j["joint"]:
                alarm += " (isolated)"
        rows.append([str(j["joint"]), f"{onset:g} s" if onset is not None else NONE,
                     _num(pre) if pre is not None else _why_empty(m, k, "pre"),
                     _num(post) if post is not None else _why_empty(m, k, "post"), nrmse, delay, alarm])
    return rows


HEADER = ["joint", "fault onset", "RMSE pre [rad]", "RMSE post [rad]", "estimate NRMSE", "detection delay [s]",
          "first alarm [s]"]


def joint_table(m: dict) -> str:
    """The per-joint table ``dftc run`` prints for one run's metrics ``m``, and a line on its detection."""
    rows = [HEADER, *joint_rows(m)]
    width = [max(len(r[c]) for r in rows) for c in range(len(HEADER))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(r, width)).rstrip() for r in rows]
    det = m.get("detection")
    if det is not None and "skipped" in det:
        lines.append(f"detection: none ({det['skipped']})")
    elif det is not None:
        iso = det["isolated_joint"]
        n = det["calibration_runs"]
        lines.append(f"isolated joint: {iso if iso is not None else NONE + ' no alarm after the onset'}; "
                     f"false alarms: {det['false_alarms']}; thresholds from {n} fault-free run{'s' if n > 1 else ''}")
    return "\n".join(lines)
