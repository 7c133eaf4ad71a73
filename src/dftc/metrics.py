"""Per-joint metrics of a run, computed from its Trace alone.

Windows: pre = [1 s, first fault onset); post = [first onset + 1 s, end]; for
a run without faults both are [1 s, end]. Tracking errors in rad, fault terms
in N m. All metrics are recomputable from trace.npz with this module.
"""
from __future__ import annotations

import numpy as np

from .trace import Trace

SETTLE_FRACTION = 0.05
SETTLE_FROM = 1.0  # the pre window starts after the initial transient


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")


def windows(trace: Trace) -> tuple[np.ndarray, np.ndarray, float | None]:
    """Boolean masks (pre, post) over trace.t and the first onset (None if no fault)."""
    t = trace.t
    onset = min(trace.fault_onsets) if trace.fault_onsets else None
    if onset is None:
        m = t >= SETTLE_FROM
        return m, m.copy(), None
    return (t >= SETTLE_FROM) & (t < onset), t >= onset + 1.0, onset


def settling_time(t: np.ndarray, err: np.ndarray, f: np.ndarray, onset: float) -> float | None:
    """Time after onset until |f_hat - f| stays within 5 % of max|f| (None if it never does)."""
    after = t >= onset
    if not after.any():
        return None
    tol = SETTLE_FRACTION * float(np.max(np.abs(f[after])))
    bad = np.flatnonzero(after & (np.abs(err) > tol))
    if bad.size == 0:
        return 0.0
    last = bad[-1]
    if last + 1 >= t.size:
        return None
    return float(t[last + 1] - onset)


def joint_metrics(trace: Trace) -> list[dict]:
    """The per-joint metrics listed in README (one dict per joint, joint numbers 1-based)."""
    pre, post, onset = windows(trace)
    e = trace.q_d - trace.q
    span = trace.t[-1] - trace.t[0] if trace.t.size > 1 else float("nan")
    out = []
    for i in range(trace.n_joints):
        j = i + 1
        faulty = j in trace.fault_joints
        own_onset = min(o for jj, o in zip(trace.fault_joints, trace.fault_onsets) if jj == j) if faulty else None
        err_f = trace.f_a_hat[:, i] - trace.f_a[:, i]
        rmse_f = _rms(err_f[post])
        f_rms = _rms(trace.f_a[post, i])
        u = trace.u[:, i]
        out.append({
            "joint": j,
            "faulty": faulty,
            "fault_onset": own_onset,
            "tracking_rmse_pre": _rms(e[pre, i]),
            "tracking_rmse_post": _rms(e[post, i]),
            "tracking_max_post": float(np.max(np.abs(e[post, i]))) if post.any() else float("nan"),
            "fault_estimate_rmse": rmse_f,
            "fault_estimate_nrmse": (rmse_f / f_rms if f_rms > 0 else None) if faulty else None,
            "fault_settling_time": settling_time(trace.t, err_f, trace.f_a[:, i], own_onset) if faulty else None,
            "coupling_rms": _rms(trace.coupling[:, i]),
            "torque_rms": _rms(u),
            "torque_tv": float(np.sum(np.abs(np.diff(u))) / span) if u.size > 1 else 0.0,
        })
    return out


def run_metrics(trace: Trace) -> dict:
    """The whole metrics.json document of one run."""
    sim_time = trace.steps * trace.dt
    return {
        "scenario": trace.scenario,
        "dt": trace.dt,
        "control_period": trace.control_period,
        "record_period": trace.record_period,
        "duration": trace.duration,
        "simulated_time": sim_time,
        "completed": trace.completed,
        "message": trace.message,
        "wall_time_s": trace.wall_time_s,
        "steps_per_second": trace.steps / trace.wall_time_s if trace.wall_time_s > 0 else None,
        "real_time_factor": sim_time / trace.wall_time_s if trace.wall_time_s > 0 else None,
        "joints": joint_metrics(trace),
    }
