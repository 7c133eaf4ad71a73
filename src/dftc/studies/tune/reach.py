"""What a perfect estimate could detect within a delay: the bound beside a tune's "isolated within
delay_scale" (report.py).

With f_hat = f exactly, the residual is the first-order low-pass of f (analysis/fdi.py), which never
exceeds max |f| over [onset, t] (a unity-gain first-order filter started at 0 stays within the
bound of its input). So a fault can alarm within ``d`` of its onset only where that maximum over
[onset, onset + d] exceeds its joint's threshold. ``peak`` takes it, for the kinds whose torque is a
function of the time since onset alone (TIME_ONLY), from the fault library's own steps
(components/fault_library.py) on GRID times over [0, d], its ends included; the other kinds depend
on the joint's state or the command and have none.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from dftc.components import registry
from dftc.studies.campaign.model import MAGNITUDE

TIME_ONLY = ("bias", "incipient", "intermittent", "oscillatory")     # added torques of s alone
GRID = 4097


@lru_cache(maxsize=4096)
def _peak(kind: str, magnitude: float, params: tuple, d: float) -> float:
    c = registry.get("fault", kind)
    values = {**{q.name: q.default for q in c.params}, **dict(params), MAGNITUDE[kind]: magnitude}
    p = np.array([float(values[q.name]) for q in c.params])
    step = c.step.py_func          # the compiled step's own Python: tau = step(p, x, k, prog, t, s, q, dq, tau)
    return max(abs(step(p, None, 0, None, 0.0, float(s), 0.0, 0.0, 0.0)) for s in np.linspace(0.0, d, GRID))


def peak(kind: str, magnitude: float, params: dict, d: float) -> float | None:
    """max |f(s)| over s in [0, d] of an additive fault of ``kind`` (None: not a function of time alone)."""
    if kind not in TIME_ONLY:
        return None
    return _peak(kind, float(magnitude), tuple(sorted(params.items())), float(d))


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
