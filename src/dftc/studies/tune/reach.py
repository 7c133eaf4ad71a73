"""What a perfect estimate could detect within a delay: the bound beside a tune's "isolated within
delay_scale" (report.py).

With f_hat = f exactly, the residual is the first-order low-pass of f (analysis/fdi.py), which never
exceeds max |f| over [onset, t] (a unity-gain first-order filter started at 0 stays within the
bound of its input). So a fault can alarm within ``d`` of its onset only where that maximum over
[onset, onset + d] exceeds its joint's threshold. ``peak`` gives it for the kinds whose torque is a
function of the time since onset alone; the others depend on the command and have none.
"""
from __future__ import annotations

import numpy as np


def peak(kind: str, magnitude: float, params: dict, d: float) -> float | None:
    """max |f(s)| over s in [0, d] of an additive fault of ``kind`` (None: not a function of time alone)."""
    if kind not in ("bias", "incipient", "intermittent", "oscillatory"):
        return None
    m = abs(float(magnitude))
    if kind == "bias":
        return m
    if kind == "incipient":
        return m * min(d / float(params["ramp"]), 1.0)
    if kind == "intermittent":           # on for s % period < duty * period: on at s = 0 when duty > 0
        return m if float(params["duty"]) > 0.0 else 0.0
    s = np.linspace(0.0, d, 4097)
    return float(np.max(np.abs(m * np.sin(float(params["frequency"]) * s + float(params["phase"])))))


def reachable(runs: list[dict], joints: list[dict], fault_parameters: dict, d: float) -> float | None:
    """The share of the calibrated faulty runs whose fault's peak within ``d`` exceeds its joint's
    threshold: the most that any estimate no larger than the true fault could isolate within ``d``
    (None where no run has a time-only kind)."""
    thr = {(j["run_id"], j["joint"]): j["threshold"] for j in joints}
    judged = [r for r in runs if r["fault_kind"] not in ("none", "base") and r["calibrated"]
              and r["faulty_joint"] is not None]
    peaks = [(r, peak(r["fault_kind"], r["fault_magnitude"], fault_parameters.get(r["fault_kind"], {}), d))
             for r in judged]
    known = [(r, p) for r, p in peaks if p is not None]
    if not known:
        return None
    return sum(1 for r, p in known if p > thr[(r["run_id"], r["faulty_joint"])]) / len(known)
