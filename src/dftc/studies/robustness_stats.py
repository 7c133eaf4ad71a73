"""The robustness study's statistics: per-run verdicts, quantiles, shares and every study's table."""
from __future__ import annotations

import math

import numpy as np
from scipy.stats import chi2


def detected_isolated(row: dict) -> bool:
    """The fault was detected and isolated on its joint, in a run that completed."""
    return bool(row["completed"] and row["calibrated"] and row["detection_delay"] is not None
                and row["isolated_joint"] == row["faulty_joint"])


# ----------------------------------------------------------------------------- statistics

def quantiles(values) -> dict:
    """n, median and 90th percentile (numpy's linear interpolation) of the values that are not None
    and finite; median and p90 None without any."""
    x = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if x.size == 0:
        return {"n": 0, "median": None, "p90": None}
    return {"n": int(x.size), "median": float(np.median(x)), "p90": float(np.percentile(x, 90))}


def share(flags) -> float | None:
    """The share of true values; None without any."""
    flags = [bool(f) for f in flags]
    return sum(flags) / len(flags) if flags else None


def poisson_interval(count: int, exposure: float, level: float = 0.95) -> tuple[float, float]:
    """The exact (Garwood) interval of a Poisson rate: ``count`` events in ``exposure``:
    [chi2(a/2; 2k) / 2, chi2(1 - a/2; 2k + 2) / 2] / exposure, the lower end 0 for k = 0."""
    a = 1.0 - level
    lo = 0.0 if count == 0 else chi2.ppf(a / 2.0, 2 * count) / 2.0
    hi = chi2.ppf(1.0 - a / 2.0, 2 * count + 2) / 2.0
    return float(lo / exposure), float(hi / exposure)


def _group(rows: list[dict], keys: tuple) -> dict[tuple, list[dict]]:
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        out.setdefault(tuple(r[k] for k in keys), []).append(r)
    return out


def summarize_runs(rows: list[dict]) -> dict:
    """The distribution of one set of runs (one variant's seeds): quantiles over the completed runs
    (detection delay: those that detected), shares over all runs."""
    done = [r for r in rows if r["completed"]]
    judged = [r for r in done if r["calibrated"]]
    return {
        "runs": len(rows),
        "diverged": share(not r["completed"] for r in rows),
        "divergence_time": quantiles(r["t_end"] for r in rows if not r["completed"]),
        "uncalibrated": sum(1 for r in rows if not r["calibrated"]),
        "nrmse": quantiles(r["nrmse"] for r in done),
        "detection_delay": quantiles(r["detection_delay"] for r in judged),
        "tracking_faulty": quantiles(r["tracking_faulty"] for r in done),
        "tracking_worst": quantiles(r["tracking_worst"] for r in done),
        "detected_isolated": share(detected_isolated(r) for r in rows) if any(r["calibrated"] for r in rows) else None,
        "any_false_alarm": share((r["false_alarms"] or 0) > 0 for r in judged) if judged else None,
    }


def summarize_false_alarms(rows: list[dict], level: float = 0.95) -> dict:
    """Alarm episodes per hour of monitored fault-free operation over the runs that completed and were
    calibrated, with its Poisson interval, and the share of those runs with any alarm."""
    ok = [r for r in rows if r["completed"] and r["calibrated"]]
    hours = sum(r["monitored_s"] for r in ok) / 3600.0
    episodes = sum(r["false_alarms"] for r in ok)
    lo, hi = poisson_interval(episodes, hours, level) if hours > 0 else (None, None)
    return {"runs": len(rows), "judged": len(ok), "diverged": sum(1 for r in rows if not r["completed"]),
            "uncalibrated": sum(1 for r in rows if r["completed"] and not r["calibrated"]),
            "hours": hours, "episodes": episodes, "rate_per_hour": episodes / hours if hours > 0 else None,
            "interval": [lo, hi], "level": level,
            "any_false_alarm": share(r["false_alarms"] > 0 for r in ok) if ok else None}


def summarize(rows: list[dict]) -> dict:
    """Every study's table, computed from the rows alone."""
    by = {s: [r for r in rows if r["study"] == s] for s in
          ("main", "practical_as_is", "false_alarm", "adaptation", "noise_sweep", "mismatch_sweep", "diagnosis",
           "tuned", "false_alarm_tuned")}
    out = {
        "main": [{"scenario": k[0], "controller": k[1], "observer": k[2], **summarize_runs(v)}
                 for k, v in _group(by["main"], ("scenario", "controller", "observer")).items()],
        "practical_as_is": [{"scenario": k[0], "observer": k[1], **summarize_runs(v)}
                            for k, v in _group(by["practical_as_is"], ("scenario", "observer")).items()],
        "false_alarm": [{"observer": k[0], **summarize_false_alarms(v)}
                        for k, v in _group(by["false_alarm"], ("observer",)).items()],
        "adaptation": [{"scenario": k[0], "adaptation": k[1], **summarize_runs(v)}
                       for k, v in _group(by["adaptation"], ("scenario", "adaptation")).items()],
        "diagnosis": [{"scenario": k[0], "controller": k[1], "observer": k[2], "case": k[3], **summarize_runs(v)}
                      for k, v in _group(by["diagnosis"], ("scenario", "controller", "observer", "case")).items()],
        "tuned": [{"scenario": k[0], "controller": k[1], "observer": k[2], "gains": k[3], **summarize_runs(v)}
                  for k, v in _group(by["tuned"], ("scenario", "controller", "observer", "gains")).items()],
        "false_alarm_tuned": [{"scenario": k[0], "observer": k[1], **summarize_false_alarms(v)}
                              for k, v in _group(by["false_alarm_tuned"], ("scenario", "observer")).items()],
    }
    for s in ("noise_sweep", "mismatch_sweep"):
        out[s] = [{"point": k[0], "observer": k[1], **summarize_runs(v)}
                  for k, v in _group(by[s], ("point", "observer")).items()]
    return out

