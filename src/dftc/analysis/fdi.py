"""Fault detection and isolation (FDI), as post-processing of a run's Trace.

Method. Each joint module's observer already estimates the actuator fault
f_a_hat_i (N m) of its own joint, so the residual of joint i is that estimate,
smoothed by a first-order low-pass filter of time constant ``fdi.filter``
(exactly discretized for the recorded sample spacing) and taken in absolute
value: |r_i(t)|. The threshold of joint i is learned from a fault-free run of
the same scenario: ``fdi.margin`` times the largest residual of that run from
``fdi.arm_after`` on, but never below ``fdi.floor``. An alarm on joint i is
residual_i(t) > threshold_i (strictly; a NaN residual, a diverged estimate, is an
alarm too), counted only from ``fdi.arm_after`` on (the start transient is
ignored). Where sensors are noisy the threshold is learned from ``fdi.calibration_runs``
fault-free runs of the same arm, each with its own noise (scenario ``run`` numbers other than
the run's own, so a calibration never sees the noise of the run it judges): the largest
residual over all of them counts. Each faulty joint is judged at its own earliest onset (analysis/metrics.py's
windows): its detection delay is measured from it, and its alarm episodes that
start before it are false. The joint whose alarm comes first at or after the
run's first fault onset is the isolated (faulty) joint. Alarm episodes (rising
edges) on a healthy joint, or on a faulty joint before its own fault onset, are
false alarms.

Times are those of the control samples, whatever ``simulation.record_every``:
detection times and delays resolve to the control period, not to the integration
step. A run recorded at every sample is judged from its samples; one that skipped
samples from what its loop tallied at every one (analysis/tallies.py): the residual
filtered at the control period (the same recurrence and coefficient, so for a run
that completes the same numbers bit for bit), its largest value from arm_after on,
and its alarms against each set of thresholds the run was handed (engine/watch.py
Watch; the campaign, the robustness study, `dftc run`, compare and reproduce
simulate the calibration runs first to hand them over). Judged against thresholds
it was not handed, such a run falls back to its recorded samples, whose times
resolve to the record period. Everything here is recomputable from trace.npz.
"""
from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from dftc.analysis import tallies
from dftc.analysis.metrics import own_onsets
from dftc.engine import tally as T
from dftc.io.schema import MAX_RUN
from dftc.io.trace import Trace


def calibration_runs(run: int, count: int) -> list[int]:
    """The noise realisations (scenario ``run`` numbers) of the ``count`` fault-free runs that
    calibrate the thresholds of run ``run``: the ones after it, never its own."""
    return [(run + k) % (MAX_RUN + 1) for k in range(1, count + 1)]


def residual(trace: Trace, filter_s: float) -> np.ndarray:
    """``|r_i(t)|``, shape (N, n): trace.f_a_hat low-pass filtered with time constant ``filter_s``.

    r[0] = f_a_hat[0]; r[k] = r[k-1] + alpha_k (f_a_hat[k] - r[k-1]) with
    alpha_k = 1 - exp(-(t[k] - t[k-1]) / filter_s), the exact discretization of
    tau r' = x - r for an input held over each sample interval (taking the new
    sample's value). ``filter_s = 0`` means unfiltered. Uniform spacing (the
    normal case) is filtered with scipy.signal.lfilter, all joints at once; a
    non-uniform time axis falls back to a loop over the samples.
    """
    if filter_s < 0:
        raise ValueError(f"fdi.filter = {filter_s}: the filter time constant must be >= 0 s")
    x = np.asarray(trace.f_a_hat, dtype=float)
    t = np.asarray(trace.t, dtype=float)
    if x.ndim != 2 or x.shape[0] != t.shape[0]:
        raise ValueError(f"f_a_hat has shape {x.shape}, expected ({t.shape[0]}, n_joints)")
    if filter_s == 0 or x.shape[0] < 2:
        return np.abs(x)
    dt = np.diff(t)
    if np.allclose(dt, dt[0], rtol=1e-6, atol=0.0):
        step = (t[-1] - t[0]) / (t.size - 1)
        alpha = -np.expm1(-step / filter_s)
        # y[k] = alpha x[k] + (1 - alpha) y[k-1]; zi makes y[0] = x[0]
        zi = (1.0 - alpha) * x[:1, :]
        r, _ = lfilter([alpha], [1.0, alpha - 1.0], x, axis=0, zi=zi)
    else:
        alpha = -np.expm1(-dt / filter_s)
        r = np.empty_like(x)
        r[0] = x[0]
        with np.errstate(over="ignore", invalid="ignore"):     # a diverged estimate stays non-finite
            for k in range(1, x.shape[0]):
                r[k] = r[k - 1] + alpha[k - 1] * (x[k] - r[k - 1])
    return np.abs(r)


def thresholds(fault_free: Trace | list[Trace], settings: dict) -> np.ndarray:
    """Per-joint thresholds (n,) [N m] from one fault-free run or several.

    thr_i = max(margin * max over the runs and t >= arm_after of residual_i(t), floor), with the
    residual filtered by ``settings["filter"]``. Raises ValueError when a
    fault-free trace has no sample at or after ``arm_after`` or its residual
    there is not finite (a diverged run cannot calibrate anything).
    """
    if isinstance(fault_free, (list, tuple)):
        if not fault_free:
            raise ValueError("fdi: no fault-free run to calibrate the thresholds on")
        return np.max([thresholds(ff, settings) for ff in fault_free], axis=0)
    if not fault_free.completed:
        raise ValueError("fdi: the fault-free twin diverged, so it calibrates no threshold")
    arm_after = float(settings["arm_after"])
    if tallies.used(fault_free) and tallies.fdi_matches(fault_free, settings):
        if not tallies.run_value(fault_free, T.COUNTED):
            _unarmed(arm_after, tallies.last_time(fault_free))
        r = fault_free.tally["joints"][None, :, T.RES_MAX]     # the largest residual from arm_after on
    else:
        counted = np.asarray(fault_free.t) >= arm_after
        if not counted.any():
            _unarmed(arm_after, float(fault_free.t[-1]) if fault_free.t.size else None)
        r = residual(fault_free, float(settings["filter"]))[counted]
    with np.errstate(over="ignore"):
        thr = np.maximum(float(settings["margin"]) * r.max(axis=0), float(settings["floor"]))
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(thr))):
        raise ValueError("fdi: the fault-free trace's residual is not finite after fdi.arm_after "
                         "(did the fault-free run diverge?)")
    return thr


def _unarmed(arm_after: float, end: float | None):
    raise ValueError(f"fdi.arm_after = {arm_after} s: the fault-free trace has no sample at or after it "
                     f"(it ends at {end} s)")


def calibrate(fault_free: Trace, settings: dict) -> tuple[list[float] | None, str | None]:
    """(thresholds(), None) of one calibration run as floats, or (None, why it calibrates nothing)."""
    try:
        return [float(x) for x in thresholds(fault_free, settings)], None
    except ValueError as exc:
        return None, str(exc)


def monitored_s(trace: Trace, settings: dict) -> float:
    """The time the run is judged for alarms: its control samples from ``arm_after`` on x the period."""
    if tallies.used(trace) and tallies.fdi_matches(trace, settings):
        return tallies.run_value(trace, T.COUNTED) * trace.control_period
    return float(np.count_nonzero(trace.t >= float(settings["arm_after"]))) * trace.record_period


def calibrated(fault_free: Trace | list[Trace], settings: dict) -> tuple:
    """thresholds() as a run's engine/watch.py Watch takes them: (thresholds,), or () where the
    fault-free run(s) calibrate none."""
    try:
        return (thresholds(fault_free, settings),)
    except ValueError:
        return ()


def combine(per_run: list[tuple]) -> tuple[np.ndarray | None, str | None]:
    """Several calibrate() results together: the largest threshold per joint (thresholds() of the
    list), or (None, the first reason) if one calibrates nothing or there is none."""
    if not per_run:
        return None, "fdi: no fault-free run to calibrate the thresholds on"
    for thr, why in per_run:
        if thr is None:
            return None, why
    return np.max(np.asarray([thr for thr, _ in per_run], dtype=float), axis=0), None


def detect(trace: Trace, thr: np.ndarray, settings: dict) -> dict:
    """Alarms, detection delays, isolation and false alarms of one run against thresholds ``thr``.

    alarm_i(t) = residual_i(t) > thr_i (or residual_i(t) NaN), counted for t >=
    ``settings["arm_after"]`` only. Per joint (1-based): ``first_alarm`` (time of
    the first counted alarm, s, or None) and ``detection_delay`` (faulty joints
    only: first alarm at or after the joint's earliest onset minus that onset;
    None if never, and None for healthy joints). ``isolated_joint``: the joint whose first alarm at or
    after the run's first onset is earliest (ties -> lowest joint number; None
    without a fault or without such an alarm). ``false_alarms``: alarm episodes
    (rising edges; an alarm already on at the first counted sample is one
    episode) on healthy joints, plus those on a faulty joint that start before
    its earliest onset; in a run without faults every episode is false. Times
    are those of the control samples: the run's tallies where it skipped samples and was
    handed ``thr`` (engine/watch.py Watch), else trace.t.
    """
    thr = np.asarray(thr, dtype=float).reshape(-1)
    n = trace.n_joints
    if thr.shape != (n,):
        raise ValueError(f"fdi: {thr.size} thresholds for a trace with {n} joints")
    if tallies.used(trace) and tallies.fdi_matches(trace, settings):
        alarms = tallies.alarms_of(trace, thr)
        if alarms is not None:
            return _tallied(trace, thr, alarms)
    t = np.asarray(trace.t, dtype=float)
    counted = t >= float(settings["arm_after"])
    r = residual(trace, float(settings["filter"]))
    alarm = ((r > thr) | np.isnan(r)) & counted[:, None]
    before = np.zeros_like(alarm)
    before[1:] = alarm[:-1]
    rising = alarm & ~before

    onsets = own_onsets(trace.fault_joints, trace.fault_onsets)
    first_onset = min(trace.fault_onsets) if trace.fault_onsets else None
    joints, false_alarms = [], 0
    best_time, isolated = np.inf, None
    for i in range(n):
        j = i + 1
        hits = np.flatnonzero(alarm[:, i])
        first_alarm = float(t[hits[0]]) if hits.size else None
        starts = t[rising[:, i]]
        own = onsets.get(j)
        delay = None
        if own is None:
            false_alarms += int(starts.size)
        else:
            false_alarms += int(np.count_nonzero(starts < own))
            after = hits[t[hits] >= own]
            if after.size:
                delay = float(t[after[0]] - own)
        if first_onset is not None:
            after_run = hits[t[hits] >= first_onset]
            if after_run.size and t[after_run[0]] < best_time:   # strict: ties keep the lower joint
                best_time, isolated = float(t[after_run[0]]), j
        joints.append({"joint": j, "threshold": float(thr[i]), "first_alarm": first_alarm,
                       "detection_delay": delay})
    return {"joints": joints, "isolated_joint": isolated, "false_alarms": false_alarms}


def _tallied(trace: Trace, thr: np.ndarray, alarms: np.ndarray) -> dict:
    """detect() from the alarms the loop tallied against ``thr`` (engine/tally.py)."""
    onsets = own_onsets(trace.fault_joints, trace.fault_onsets)
    joints, false_alarms, best_time, isolated = [], 0, np.inf, None
    for i, a in enumerate(alarms):
        own = onsets.get(i + 1)
        false_alarms += int(a[T.RISES] if own is None else a[T.RISES_BEFORE])
        if np.isfinite(a[T.AT_FIRST]) and a[T.AT_FIRST] < best_time:    # strict: ties keep the lower joint
            best_time, isolated = float(a[T.AT_FIRST]), i + 1
        joints.append({"joint": i + 1, "threshold": float(thr[i]),
                       "first_alarm": float(a[T.FIRST]) if np.isfinite(a[T.FIRST]) else None,
                       "detection_delay": float(a[T.AT_OWN] - own) if own is not None and np.isfinite(a[T.AT_OWN])
                       else None})
    return {"joints": joints, "isolated_joint": isolated if trace.fault_onsets else None,
            "false_alarms": false_alarms}


def report(trace: Trace, fault_free: Trace | list[Trace], settings: dict) -> dict:
    """detect() of ``trace`` with thresholds calibrated on ``fault_free`` (one run or several), plus
    "thresholds" (list of floats) and "calibration_runs" (how many fault-free runs set them)."""
    thr = thresholds(fault_free, settings)
    out = detect(trace, thr, settings)
    out["thresholds"] = [float(v) for v in thr]
    out["calibration_runs"] = len(fault_free) if isinstance(fault_free, (list, tuple)) else 1
    return out
