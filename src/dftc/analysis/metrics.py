"""Per-joint metrics of a run, computed from its Trace alone.

Windows, per joint (times in s; ``first`` is the earliest onset of any fault,
``last`` the latest, ``own`` the joint's own earliest onset):

* pre = [1 s, first): the arm's healthy stretch, the same for every joint;
* a faulty joint: post = [own + 1 s, end], transient = [own, own + 1 s];
* a healthy joint, which every fault disturbs through the coupling:
  post = [last + 1 s, end], transient = [first, last + 1 s];
* a run without faults: pre = post = [1 s, end], no transient window.

With one fault (or faults of one onset) every joint's post window is
[onset + 1 s, end]. A sample lies in a window when pre_start <= t < pre_end,
t >= post_start, transient_start <= t <= transient_end. A fault-free twin is
judged over its faulty run's windows with ``windows_of``. Tracking errors in
rad, fault terms in N m. A metric without samples, or whose value is not finite
(a diverged run), is None. Everything is recomputable from trace.npz.

The samples are every control sample, whatever ``simulation.record_every``: a run
recorded at every sample is measured from its samples, one that skipped samples from
what its loop tallied at every one (analysis/tallies.py), the same numbers to
rounding. Over windows the run was not told of (a twin simulated without its faulty
run's onsets in its engine/watch.py Watch), a skipping run falls back to its recorded
samples.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dftc.analysis import tallies
from dftc.engine.watch import POST_DELAY, SETTLE_FRACTION, SETTLE_FROM, own_onsets  # noqa: F401  (the windows')
from dftc.io.trace import Trace


@dataclass(frozen=True)
class JointWindows:
    """One joint's windows [s]: pre = [pre_start, pre_end), post = [post_start, end],
    transient = [transient_start, transient_end] (None without faults); onset: the joint's own
    earliest fault onset (None for a healthy joint)."""

    joint: int
    onset: float | None
    pre_start: float
    pre_end: float
    post_start: float
    transient_start: float | None
    transient_end: float | None

    def as_dict(self) -> dict:
        """For metrics.json: [start, end] per window, None for an end that is the end of the run."""
        transient = None if self.transient_start is None else [self.transient_start, self.transient_end]
        return {"joint": self.joint, "pre": [self.pre_start, _finite(self.pre_end)],
                "post": [self.post_start, None], "transient": transient}


def _finite(x) -> float | None:
    """float(x), or None if x is None or not finite."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def window_bounds(n_joints: int, fault_joints, fault_onsets) -> list[JointWindows]:
    """The windows of every joint (module docstring) of a run with these faults."""
    if not len(fault_onsets):
        return [JointWindows(j, None, SETTLE_FROM, math.inf, SETTLE_FROM, None, None)
                for j in range(1, n_joints + 1)]
    first, last = float(min(fault_onsets)), float(max(fault_onsets))
    own = own_onsets(fault_joints, fault_onsets)
    out = []
    for j in range(1, n_joints + 1):
        if j in own:
            o = own[j]
            out.append(JointWindows(j, o, SETTLE_FROM, first, o + POST_DELAY, o, o + POST_DELAY))
        else:
            out.append(JointWindows(j, None, SETTLE_FROM, first, last + POST_DELAY, first, last + POST_DELAY))
    return out


def trace_windows(trace: Trace, windows_of: Trace | None = None) -> list[JointWindows]:
    """window_bounds of ``trace``, or of ``windows_of`` (a fault-free twin over its faulty run's windows)."""
    src = trace if windows_of is None else windows_of
    if src.n_joints != trace.n_joints:
        raise ValueError(f"windows_of has {src.n_joints} joints, the trace {trace.n_joints}")
    return window_bounds(trace.n_joints, src.fault_joints, src.fault_onsets)


def pre_mask(t: np.ndarray, w: JointWindows) -> np.ndarray:
    return (t >= w.pre_start) & (t < w.pre_end)


def post_mask(t: np.ndarray, w: JointWindows) -> np.ndarray:
    return t >= w.post_start


def transient_mask(t: np.ndarray, w: JointWindows) -> np.ndarray:
    if w.transient_start is None:
        return np.zeros(t.shape, dtype=bool)
    return (t >= w.transient_start) & (t <= w.transient_end)


def _scale(x: np.ndarray) -> tuple[np.ndarray, int]:
    """(x 2^-k, k) with max|x 2^-k| in [0.5, 1): an exact scaling that keeps squares and
    differences of values near the float limit finite."""
    _, k = np.frexp(np.max(np.abs(x)))
    return np.ldexp(x, -k), int(k)


def rms(x) -> float | None:
    """sqrt(mean(x^2)); None without samples or with a non-finite sample."""
    x = np.asarray(x, dtype=float)
    if x.size == 0 or not np.isfinite(x).all():
        return None
    y, k = _scale(x)
    with np.errstate(over="ignore"):
        return _finite(np.ldexp(np.sqrt(np.mean(np.square(y))), k))


def max_abs(x) -> float | None:
    """max|x|; None without samples or with a non-finite sample."""
    x = np.asarray(x, dtype=float)
    return _finite(np.max(np.abs(x))) if x.size else None


def total_variation_rate(t: np.ndarray, u: np.ndarray) -> float | None:
    """sum |u[k+1] - u[k]| / (t[-1] - t[0]) (per second); None for fewer than two samples,
    a zero span or a value that is not finite."""
    u = np.asarray(u, dtype=float)
    if u.size < 2 or not np.isfinite(u).all() or not t[-1] > t[0]:
        return None
    y, k = _scale(u)
    with np.errstate(over="ignore"):
        return _finite(np.ldexp(np.sum(np.abs(np.diff(y))) / float(t[-1] - t[0]), k))


def settling_time(t: np.ndarray, err: np.ndarray, f: np.ndarray, onset: float) -> float | None:
    """t[k] - onset for the first sample k at or after the onset from which on
    |f_hat - f| <= 5 % of max|f| (over t >= onset) at every sample; None if the last
    sample is still outside, or without samples after the onset. A non-finite error
    is outside; a non-finite fault gives None."""
    after = t >= onset
    if not after.any():
        return None
    peak = max_abs(f[after])
    if peak is None:
        return None
    tol = SETTLE_FRACTION * peak
    with np.errstate(invalid="ignore"):
        outside = after & ~(np.abs(err) <= tol)
    bad = np.flatnonzero(outside)
    k = bad[-1] + 1 if bad.size else int(np.argmax(after))
    if k >= t.size:
        return None
    return float(t[k] - onset)


def t_end(trace: Trace) -> float | None:
    """The time of the run's last control sample (None without one)."""
    if tallies.used(trace):
        return tallies.last_time(trace)
    return float(trace.t[-1]) if trace.t.size else None


def ratio(a: float | None, b: float | None) -> float | None:
    """a / b for finite a and b > 0, else None."""
    a, b = _finite(a), _finite(b)
    return _finite(a / b) if a is not None and b is not None and b > 0.0 else None


def _tallied(trace: Trace, windows: list[JointWindows], own: dict) -> list[dict] | None:
    """joint_metrics' values from the tallies (analysis/tallies.py), None if a window is not tallied."""
    out = []
    for i, w in enumerate(windows):
        pre, post = tallies.span(trace, i, w.pre_start, w.pre_end), tallies.span(trace, i, w.post_start)
        whole = tallies.span(trace, i)
        if pre is None or post is None or whole is None:
            return None
        onset = own.get(w.joint)
        rmse_f = post.rms(tallies.D)
        out.append({
            "joint": w.joint, "faulty": onset is not None, "fault_onset": onset,
            "tracking_rmse_pre": pre.rms(tallies.E), "tracking_rmse_post": post.rms(tallies.E),
            "tracking_max_post": post.max(tallies.E), "fault_estimate_rmse": rmse_f,
            "fault_estimate_nrmse": ratio(rmse_f, post.rms(tallies.F)) if onset is not None else None,
            "fault_settling_time": tallies.settling(trace, i, onset) if onset is not None else None,
            "coupling_rms": whole.rms(tallies.Z), "torque_rms": whole.rms(tallies.U),
            "torque_tv": tallies.variation(trace, i)})
    return out


def joint_metrics(trace: Trace, windows_of: Trace | None = None) -> list[dict]:
    """The per-joint metrics listed in README (one dict per joint, joint numbers 1-based), over
    the windows of ``trace`` or of ``windows_of``; ``faulty``, ``fault_onset`` and the settling
    time are those of ``trace``'s own faults."""
    if tallies.used(trace):
        rows = _tallied(trace, trace_windows(trace, windows_of), own_onsets(trace.fault_joints, trace.fault_onsets))
        if rows is not None:
            return rows
    t = trace.t
    with np.errstate(over="ignore", invalid="ignore"):
        e = trace.q_d - trace.q
        err_f = trace.f_a_hat - trace.f_a
    own = own_onsets(trace.fault_joints, trace.fault_onsets)
    out = []
    for i, w in enumerate(trace_windows(trace, windows_of)):
        pre, post = pre_mask(t, w), post_mask(t, w)
        onset = own.get(w.joint)
        faulty = onset is not None
        rmse_f = rms(err_f[post, i])
        out.append({
            "joint": w.joint,
            "faulty": faulty,
            "fault_onset": onset,
            "tracking_rmse_pre": rms(e[pre, i]),
            "tracking_rmse_post": rms(e[post, i]),
            "tracking_max_post": max_abs(e[post, i]),
            "fault_estimate_rmse": rmse_f,
            "fault_estimate_nrmse": ratio(rmse_f, rms(trace.f_a[post, i])) if faulty else None,
            "fault_settling_time": settling_time(t, err_f[:, i], trace.f_a[:, i], onset) if faulty else None,
            "coupling_rms": rms(trace.coupling[:, i]),
            "torque_rms": rms(trace.u[:, i]),
            "torque_tv": total_variation_rate(t, trace.u[:, i]),
        })
    return out


def run_metrics(trace: Trace, windows_of: Trace | None = None) -> dict:
    """The whole metrics.json document of one run; ``windows`` lists each joint's windows."""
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
        "windows": [w.as_dict() for w in trace_windows(trace, windows_of)],
        "joints": joint_metrics(trace, windows_of),
    }
