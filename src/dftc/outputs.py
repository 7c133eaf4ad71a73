"""Write one run's files: metrics.json, trace.npz and its figures."""
from __future__ import annotations

import json
import math
from pathlib import Path

from .metrics import run_metrics
from .trace import Trace


def json_safe(x):
    """JSON has no NaN: write null instead."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, list):
        return [json_safe(v) for v in x]
    return x


def detection(trace: Trace, fault_free: Trace, settings: dict) -> dict:
    """The ``detection`` entry of metrics.json: fdi.report against the fault-free twin's thresholds,
    or, when the runs are too short or the twin diverged, why there is none."""
    from . import fdi
    try:
        return {**fdi.report(trace, fault_free, settings), "settings": dict(settings)}
    except ValueError as exc:
        return {"skipped": str(exc), "settings": dict(settings)}


def write_run(trace: Trace, out_dir: str | Path, figures: bool = True, fault_free: Trace | None = None,
              fdi_settings: dict | None = None) -> dict:
    """Write DIR/<scenario>/{metrics.json, trace.npz, *.png}; returns the metrics. With the run's
    fault-free twin, metrics.json also holds its fault detection (``detection``, fdi.py)."""
    d = Path(out_dir) / trace.scenario
    d.mkdir(parents=True, exist_ok=True)
    m = run_metrics(trace)
    if fault_free is not None:
        m["detection"] = detection(trace, fault_free, fdi_settings)
    m = json_safe(m)
    (d / "metrics.json").write_text(json.dumps(m, indent=2) + "\n", encoding="utf-8")
    trace.save(d / "trace.npz")
    if figures:
        from .plots import plot_run
        plot_run(trace, d)
    return m
