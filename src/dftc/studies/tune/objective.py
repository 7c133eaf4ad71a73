"""A trial's objective, from its campaign rows alone (docs/TUNING_FILES.md, "The objective").

Every term is dimensionless, zero at best, and capped at CAP, so that one diverged or chattering
run cannot hide the others and a weighted sum stays finite. Over the trial's runs R, its faulty runs
F (a fault on a joint) and its fault-free runs H:

* ``recovery``: 1 - the share of R recovered (campaign ``recovered``);
* ``tracking``: median over F of the faulty joint's post-onset tracking RMSE / recovery.tolerance;
* ``worst_joint``: median over R of the largest joint's post tracking RMSE / recovery.tolerance;
* ``estimate``: median over F of the fault estimate's NRMSE;
* ``detection``: 1 - the share of F detected on the faulty joint and isolated to it;
* ``delay``: median over F of the detection delay / ``delay_scale`` (a missed fault counts CAP);
* ``chattering``: median over R of the largest joint's chattering amplitude / ``torque_scale``. A
  torque's chattering amplitude is that of the sinusoid at the actuator's bandwidth f_b with the
  torque's total-variation rate, TV / (4 f_b) N m (TV = 4 A f for A sin(2 pi f t)): the torque a
  drive of that bandwidth would have to swing at full speed to make the command's moves. It holds
  no DC (a held gravity torque costs nothing) and grows with the amplitude of fast moves (a 70 N m
  noise costs 70 times a 1 N m one, where a frequency, TV / RMS, sees them alike);
* ``effort``: median over R of the largest joint's torque RMS [N m] (capped at 1e6; weight 0 by default).

Constraints: runs that did not complete (their calibration runs included) and false alarms in
the fault-free runs H, each at most the file's limit. A trial that breaks one is infeasible: it is
told to the sampler with its violation (and, for one objective, the value plus PENALTY times the
violation) and is never the best.
"""
from __future__ import annotations

import math

import numpy as np

CAP = 10.0
PENALTY = 100.0
EFFORT_CAP = 1e6       # N m: the effort term of a run without a finite torque
TORQUE_SCALE = 10.0    # N m: the chattering amplitude worth one unit of the other terms (tune.torque_scale)
TERMS = ("recovery", "tracking", "worst_joint", "estimate", "detection", "delay", "chattering", "effort")
WEIGHTS = {"recovery": 2.0, "tracking": 1.0, "worst_joint": 1.0, "estimate": 0.5, "detection": 1.0, "delay": 0.5,
           "chattering": 0.5, "effort": 0.0}


def _num(x) -> float | None:
    return None if x is None or not math.isfinite(float(x)) else float(x)


def _capped(x, cap: float = CAP) -> float:
    x = _num(x)
    return cap if x is None else min(max(x, 0.0), cap)


def _scaled(x, scale: float) -> float:
    """x / scale, capped; CAP where x is missing or not finite."""
    x = _num(x)
    return CAP if x is None else _capped(x / scale)


def _median(xs) -> float:
    return float(np.median(xs)) if len(xs) else 0.0


def amplitude(torque_tv: float | None, bandwidth: float) -> float | None:
    """N m: the amplitude of the sinusoid at ``bandwidth`` Hz with this total-variation rate [N m/s]
    (None without a torque)."""
    tv = _num(torque_tv)
    return None if tv is None else max(tv, 0.0) / (4.0 * bandwidth)


def terms(runs: list[dict], joints: list[dict], tolerance: float, bandwidth: float, delay_scale: float,
          torque_scale: float = TORQUE_SCALE) -> dict:
    """The terms (module docstring) of one trial's rows; ``bandwidth`` in Hz, ``torque_scale`` in N m."""
    by_run: dict[int, list[dict]] = {}
    for j in joints:
        by_run.setdefault(j["run_id"], []).append(j)
    faulty = [r for r in runs if r["faulty_joint"] is not None and r["fault_kind"] != "none"]

    def joint_of(r, k):
        return next((j for j in by_run.get(r["run_id"], []) if j["joint"] == k), {})

    def worst(r, key):
        vals = [_num(j.get(key)) for j in by_run.get(r["run_id"], [])]
        return None if not vals or any(v is None for v in vals) else max(vals)

    chatter = []
    for r in runs:
        amps = [amplitude(j.get("torque_tv"), bandwidth) for j in by_run.get(r["run_id"], [])]
        chatter.append(CAP if not amps or any(a is None for a in amps) else _capped(max(amps) / torque_scale))
    found = [bool(r["detected"]) and bool(r["isolated_correctly"]) for r in faulty]
    delays = [_scaled(r["detection_delay"], delay_scale) if r["detected"] else CAP for r in faulty]
    return {
        "recovery": 1.0 - (sum(bool(r["recovered"]) for r in runs) / len(runs) if runs else 0.0),
        "tracking": _median([_scaled(joint_of(r, r["faulty_joint"]).get("tracking_rmse_post"), tolerance)
                             for r in faulty]),
        "worst_joint": _median([_scaled(worst(r, "tracking_rmse_post"), tolerance) for r in runs]),
        "estimate": _median([_capped(r["estimate_nrmse"]) for r in faulty]),
        "detection": 1.0 - (sum(found) / len(found) if found else 1.0),
        "delay": _median(delays),
        "chattering": _median(chatter),
        "effort": _median([_capped(worst(r, "torque_rms"), EFFORT_CAP) for r in runs]),
    }


NO_LIMIT = 10 ** 9        # a constraint the file leaves out: no limit


def violations(runs: list[dict], constraints: dict) -> dict:
    """{"diverged", "false_alarms", "faulty_false_alarms", "violation"}: runs that did not complete or were
    not calibrated, false alarms in the fault-free runs and in the faulty runs, and by how much they exceed
    the file's limits together (faulty_false_alarms: no limit unless the file sets one)."""
    diverged = sum(1 for r in runs if not r["completed"] or not r["calibrated"])
    alarms = sum(int(r["false_alarms"] or 0) for r in runs if r["fault_kind"] == "none" and r["calibrated"])
    faulty = sum(int(r["false_alarms"] or 0) for r in runs if r["fault_kind"] != "none" and r["calibrated"])
    over = (max(0, diverged - constraints["diverged"]) + max(0, alarms - constraints["false_alarms"])
            + max(0, faulty - constraints.get("faulty_false_alarms", NO_LIMIT)))
    return {"diverged": diverged, "false_alarms": alarms, "faulty_false_alarms": faulty, "violation": float(over)}


def weighted(t: dict, weights: dict) -> float:
    """The single objective: sum of weight x term."""
    return float(sum(weights[k] * t[k] for k in TERMS if weights.get(k)))


def in_time(runs: list[dict], delay: float) -> float | None:
    """The share of the faulty runs detected on the faulty joint and isolated to it within ``delay`` s
    of the onset (None without faulty runs); reported, not a term."""
    faulty = [r for r in runs if r["faulty_joint"] is not None and r["fault_kind"] != "none"]
    ok = sum(1 for r in faulty if r["detected"] and r["isolated_correctly"] and r["detection_delay"] <= delay)
    return ok / len(faulty) if faulty else None


def evaluate(runs: list[dict], joints: list[dict], tolerance: float, bandwidth: float, delay_scale: float,
             weights: dict, objectives: tuple, constraints: dict, torque_scale: float = TORQUE_SCALE) -> dict:
    """A trial's result: its terms, its objective, its constraints, the values told to the sampler, and
    the share of faults detected and isolated within ``delay_scale`` (``in_time``)."""
    t = terms(runs, joints, tolerance, bandwidth, delay_scale, torque_scale)
    v = violations(runs, constraints)
    j = weighted(t, weights)
    feasible = v["violation"] == 0.0
    if objectives:
        told = [t[k] for k in objectives]
    else:
        told = [j if feasible else j + PENALTY * v["violation"]]
    return {"terms": t, "objective": j, **v, "feasible": feasible, "values": told,
            "in_time": in_time(runs, delay_scale)}


def best(results: list[dict]) -> dict | None:
    """The feasible trial of least objective (the first such in trial order); None if none is feasible."""
    ok = [r for r in results if r["feasible"]]
    return min(ok, key=lambda r: (r["objective"], r["number"])) if ok else None


def front(results: list[dict], objectives: tuple) -> list[dict]:
    """The feasible trials no other feasible trial dominates on ``objectives``, in trial order."""
    ok = [r for r in results if r["feasible"]]

    def dominates(a, b):
        va, vb = [a["terms"][k] for k in objectives], [b["terms"][k] for k in objectives]
        return all(x <= y for x, y in zip(va, vb)) and any(x < y for x, y in zip(va, vb))

    return [r for r in ok if not any(dominates(o, r) for o in ok if o is not r)]
