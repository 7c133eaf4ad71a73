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


def write_run(trace: Trace, out_dir: str | Path, figures: bool = True) -> dict:
    """Write DIR/<scenario>/{metrics.json, trace.npz, *.png}; returns the metrics."""
    d = Path(out_dir) / trace.scenario
    d.mkdir(parents=True, exist_ok=True)
    m = json_safe(run_metrics(trace))
    (d / "metrics.json").write_text(json.dumps(m, indent=2) + "\n", encoding="utf-8")
    trace.save(d / "trace.npz")
    if figures:
        from .plots import plot_run
        plot_run(trace, d)
    return m
