"""DIR/summary.json of a campaign: rates with their intervals, broken down, and the fault-tolerance envelope.

Computed from the rows of DIR/runs alone (dicts as ``pyarrow.Table.to_pylist`` gives them). Over a set
of runs (``rates``):

* recovery: runs with ``recovered`` true over all runs; a run that could not be built or that
  diverged counts as not recovered. 95 % Wilson score interval (``wilson``);
* detection / correct isolation: runs with ``detected`` / ``isolated_correctly`` true over the
  judged faulty runs (a fault on some joint and calibrated thresholds; a diverged run is judged
  on what it recorded). Wilson intervals;
* false alarms per hour: alarm episodes over hours monitored, summed over the calibrated runs that
  completed (faulty runs included: an episode on a healthy joint or before the onset), with the
  exact Poisson interval (robustness.poisson_interval); and the same over the fault-free runs alone
  (``false_alarms_fault_free``: fault kind none), the rate of healthy operation;
* median and 90th percentile: detection delay (detected runs), fault-estimate NRMSE (completed
  faulty runs), recovery error (completed runs); ``null``: why the last two are null where they
  are (nulls.py: {reason: runs}), of ``measured`` runs.

``variants``: per base x controller x observer (x every other varied axis but the seed), the rates of
its faulty runs (every kind, magnitude and joint together), and ``fault_free`` the rates of its
fault-free runs (kind none), if any.

The envelope, per base x fault joint x fault kind x controller x every other varied axis but the
magnitude: the kind's magnitudes ordered from mildest to most severe (``severity``), the most severe
one that is recovered in at least ``envelope_level`` of its runs with every milder one.
"""
from __future__ import annotations

import math
import os
from fractions import Fraction

import numpy as np

from dftc.studies.robustness import poisson_interval, quantiles
from dftc.studies.campaign import nulls
from dftc.studies.campaign.model import FAULT_AXES

Z95 = 1.959963984540054             # the 0.975 quantile of the standard normal
STANDARD = ("base", "controller", "observer", "fault_kind", "fault_magnitude", "fault_joint")
PER_KIND_DROPPED = ("fault_magnitude", "fault_joint")   # the report's per-kind table sums over these
ENVELOPE_LEVEL = 0.95


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float | None, float | None]:
    """The Wilson score interval of a binomial share (95 % with the default z): with p = k / n,
    (p + z²/2n ± z sqrt(p(1 - p)/n + z²/4n²)) / (1 + z²/n); (None, None) for n = 0."""
    if isinstance(successes, bool) or isinstance(n, bool) or int(successes) != successes or int(n) != n:
        raise ValueError(f"wilson: successes and n must be whole numbers, got {successes!r}, {n!r}")
    k, n = int(successes), int(n)
    if n < 0 or not 0 <= k <= n:
        raise ValueError(f"wilson: need 0 <= successes <= n, got {k}, {n}")
    if n == 0:
        return None, None
    p, z2 = k / n, z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return float(lo), float(hi)


def _true(v) -> bool:
    return v is True or (isinstance(v, (bool, np.bool_)) and bool(v))


def _faulty(r: dict) -> bool:
    """A fault acts on some joint (kind 'none' and a fault-free 'base' have none)."""
    return r.get("fault_kind") != "none" and r.get("faulty_joint") is not None


def _share(successes: int, n: int) -> dict:
    lo, hi = wilson(successes, n)
    return {"successes": successes, "n": n, "rate": successes / n if n else None, "interval": [lo, hi]}


def false_alarms(watched: list[dict]) -> dict:
    """Alarm episodes per hour monitored over ``watched`` (completed, calibrated runs), with the
    exact Poisson interval."""
    episodes = int(sum(r.get("false_alarms") or 0 for r in watched))
    hours = float(sum(r.get("monitored_s") or 0.0 for r in watched)) / 3600.0
    lo, hi = poisson_interval(episodes, hours) if hours > 0 else (None, None)
    return {"episodes": episodes, "hours": hours, "runs": len(watched),
            "per_hour": episodes / hours if hours > 0 else None, "interval": [lo, hi]}


def rates(runs: list[dict]) -> dict:
    """Every rate and quantile of one set of runs (module docstring)."""
    n = len(runs)
    completed = [r for r in runs if _true(r.get("completed"))]
    judged = [r for r in runs if _faulty(r) and _true(r.get("calibrated"))]
    watched = [r for r in completed if _true(r.get("calibrated"))]
    detected = [r for r in judged if _true(r.get("detected"))]
    return {
        "runs": n,
        "errored": sum(1 for r in runs if r.get("error") is not None),
        "diverged": sum(1 for r in runs if r.get("error") is None and not _true(r.get("completed"))),
        "completed": {"n": len(completed), "share": len(completed) / n if n else None},
        "recovery": _share(sum(1 for r in runs if _true(r.get("recovered"))), n),
        "detection": _share(len(detected), len(judged)),
        "isolation": _share(sum(1 for r in judged if _true(r.get("isolated_correctly"))), len(judged)),
        "false_alarms": false_alarms(watched),
        "false_alarms_fault_free": false_alarms([r for r in watched if not _faulty(r)]),
        "detection_delay": quantiles(r.get("detection_delay") for r in detected),
        "estimate_nrmse": quantiles(r.get("estimate_nrmse") for r in completed if _faulty(r)),
        "recovery_error": quantiles(r.get("recovery_error") for r in completed),
        # why those values are null where they are: {reason: runs}, over the same runs as the quantiles
        "null": {"estimate_nrmse": nulls.tally([r for r in completed if _faulty(r)], "estimate_nrmse"),
                 "recovery_error": nulls.tally(completed, "recovery_error")},
        "measured": {"estimate_nrmse": sum(1 for r in completed if _faulty(r)), "recovery_error": len(completed)},
    }


def axis_order(v):
    """Sort key of an axis value or a tuple of them: None last, tuples element by element (an axis
    null in some runs: a component's field)."""
    if isinstance(v, tuple):
        return tuple(axis_order(x) for x in v)
    return (1,) if v is None else (0, v)


def _groups(runs: list[dict], axes: list[str]) -> list[tuple[dict, list[dict]]]:
    out: dict[tuple, list[dict]] = {}
    for r in runs:
        out.setdefault(tuple(r.get(a) for a in axes), []).append(r)
    keys = sorted(out, key=axis_order)
    return [(dict(zip(axes, k)), out[k]) for k in keys]


def passes(successes: int, n: int, level: float) -> bool:
    """successes / n >= level, exactly (the level as the decimal it is written as)."""
    return n > 0 and Fraction(successes, n) >= Fraction(repr(float(level)))


def envelope(runs: list[dict], severity: int, level: float) -> dict:
    """The envelope of one key's runs (one joint, kind, controller, ...) over their magnitudes."""
    by = _groups(runs, ["fault_magnitude"])
    mags = [k["fault_magnitude"] for k, _ in by]
    if all(m is None for m in mags):
        k = sum(1 for r in runs if _true(r.get("recovered")))
        return {"has_magnitude": False, "severity": None, "levels": [], "envelope": None, "first_failure": None,
                "beyond_range": None, "monotone": None, "recovery": _share(k, len(runs)),
                "passes": passes(k, len(runs), level)}
    if any(m is None for m in mags):
        raise ValueError(f"fault_magnitude: null beside numeric magnitudes for kind {runs[0].get('fault_kind')!r}")
    if severity not in (1, -1):
        raise ValueError(f"severity: must be +1 or -1, got {severity!r}")
    steps = []
    for key, rows in sorted(by, key=lambda kr: severity * kr[0]["fault_magnitude"]):
        k = sum(1 for r in rows if _true(r.get("recovered")))
        lo, hi = wilson(k, len(rows))
        steps.append({"magnitude": float(key["fault_magnitude"]), "n": len(rows), "recovered": k,
                      "rate": k / len(rows), "interval": [lo, hi], "passes": passes(k, len(rows), level)})
    env = first = None
    for s in steps:
        if not s["passes"]:
            first = s["magnitude"]
            break
        env = s["magnitude"]
    after = steps[[s["magnitude"] for s in steps].index(first) + 1:] if first is not None else []
    return {"has_magnitude": True, "severity": severity, "levels": steps, "envelope": env, "first_failure": first,
            "beyond_range": first is None, "monotone": not any(s["passes"] for s in after),
            "recovery": _share(sum(s["recovered"] for s in steps), sum(s["n"] for s in steps)), "passes": None}


def _clean(x):
    """JSON-safe: numpy scalars as Python ones, NaN and infinities as None, tuples as lists, paths as text."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    return x


def summarize(runs: list[dict], meta: dict) -> dict:
    """The DIR/summary.json document of a campaign's runs table.

    ``meta``: "campaign" (name), "recovery" {"time", "tolerance"}, "breakdown" (the axis columns
    to break down by, in order), "severity" (kind -> +1 when a larger magnitude is more severe,
    -1 when a smaller one is; +1 when absent), "envelope_level" (0.95 when absent),
    "magnitude_parameter" (kind -> its parameter's name); the whole of it is kept under "meta".
    The groups always carry STANDARD's axes, constant ones too, after the breakdown's."""
    breakdown = list(meta.get("breakdown", STANDARD))
    axes = [*breakdown, *(a for a in STANDARD if a not in breakdown)]
    axes = [a for a in axes if a != "seed"]
    level = float(meta.get("envelope_level", ENVELOPE_LEVEL))
    if not 0.0 < level <= 1.0:
        raise ValueError(f"envelope_level: must be in (0, 1], got {level!r}")
    severity = dict(meta.get("severity", {}))
    parameter = dict(meta.get("magnitude_parameter", {}))
    per_kind = [a for a in axes if a not in PER_KIND_DROPPED]
    env_axes = [a for a in axes if a != "fault_magnitude"]
    env = []
    for key, rows in _groups(runs, env_axes):
        kind = key.get("fault_kind")
        e = envelope(rows, int(severity.get(kind, 1)), level)
        env.append({"key": key, "parameter": parameter.get(kind) if e["has_magnitude"] else None, **e})
    faulty = [r for r in runs if r.get("fault_kind") != "none"]
    arm_axes = [a for a in axes if a not in FAULT_AXES]
    free = {tuple(k.items()): rates(v) for k, v in _groups([r for r in runs if r.get("fault_kind") == "none"],
                                                           arm_axes)}
    variants = [{"key": k, **rates(v), "fault_free": free.get(tuple(k.items()))}
                for k, v in _groups(faulty, arm_axes)]
    doc = {
        "campaign": meta.get("campaign"),
        "recovery": dict(meta.get("recovery", {})),
        "envelope_level": level,
        "breakdown": breakdown,
        "axes": axes,
        "overall": rates(runs),
        "variants": variants,
        "kinds": [{"key": k, **rates(v)} for k, v in _groups(runs, per_kind)],
        "cells": [{"key": k, **rates(v)} for k, v in _groups(runs, axes)],
        "envelope": env,
        "meta": dict(meta),
    }
    return _clean(doc)


__all__ = ["wilson", "rates", "envelope", "passes", "summarize", "STANDARD", "Z95"]
