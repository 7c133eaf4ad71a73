"""The metrics of a run from what its loop tallied at every control sample (engine/tally.py).

A run recorded at every sample is measured from its samples (bit for bit as ever); one that
recorded fewer (``record_every`` > 1) from its tallies, which hold every control sample, so
that its metrics do not depend on ``record_every``. ``span`` gives one joint's tallies over a
window whose bounds are breakpoints of the run (engine/watch.py), else None: the caller then
measures the samples (a window the run was not told of, a Trace made outside the loop).
"""
from __future__ import annotations

import math

import numpy as np

from dftc.engine import tally as T
from dftc.engine.tally import D, E, F, U, Z  # noqa: F401  (the signals, for the callers of Span)


def used(trace) -> bool:
    """The metrics of ``trace`` come from its tallies: it carries them and skipped samples."""
    tl = getattr(trace, "tally", None)
    return tl is not None and tl["run"][T.EVERY] > 1


def _finite(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _exponent(inv) -> int:
    """m of a scale 2^-m."""
    return 1 - int(np.frexp(inv)[1])


class Span:
    """One joint's tallies over a run of segments (rows (S, K) of engine/tally.py)."""

    def __init__(self, rows: np.ndarray):
        self.rows = rows
        self.count = int(rows[:, T.N].sum())

    def max(self, k: int) -> float | None:
        """max|x| of signal k; None without samples or if not finite."""
        return _finite(np.max(self.rows[:, T.slot(k) + T.MAX])) if self.count else None

    def _sum(self, k: int) -> tuple[float, float]:
        """(sum of squares of signal k in the scale 2^-m of its largest sample, that 2^-m)."""
        inv = self.rows[:, T.slot(k) + T.INV]
        least = inv.min()
        with np.errstate(over="ignore", invalid="ignore"):
            return float(np.sum(self.rows[:, T.slot(k) + T.SSQ] * np.square(least / inv))), float(least)

    def rms(self, k: int) -> float | None:
        """sqrt(mean(x^2)) of signal k (metrics.rms); None without samples or if not finite."""
        if not self.count:
            return None
        total, inv = self._sum(k)
        return _finite(np.ldexp(np.sqrt(total / self.count), _exponent(inv)))

    def explained(self) -> float | None:
        """compare.explained_share of d by z: sum(d z)^2 / (sum d^2 sum z^2), the least-squares
        share, in [0, 1]; None without samples, if either is not finite or d is zero."""
        if not self.count or self.max(D) is None or self.max(Z) is None:
            return None
        ee, inv_d = self._sum(D)
        zz, inv_z = self._sum(Z)
        if not ee > 0.0:
            return None
        ez = float(np.sum(self.rows[:, T.X] * (inv_d / self.rows[:, T.slot(D) + T.INV])
                          * (inv_z / self.rows[:, T.slot(Z) + T.INV])))
        share = ez * ez / (ee * zz) if zz > 0.0 else 0.0
        return min(1.0, max(0.0, share)) if math.isfinite(share) else None

    @property
    def fault_estimate_max(self) -> float | None:
        """max|f_a_hat|."""
        return _finite(np.max(self.rows[:, T.H])) if self.count else None

    @property
    def saturated(self) -> int:
        """Samples with |u| at the module's torque limit."""
        return int(self.rows[:, T.SAT].sum())


def _at(breaks: np.ndarray, time: float, strict: float) -> int | None:
    hit = np.flatnonzero((breaks[:, 0] == time) & (breaks[:, 1] == strict))
    return int(hit[0]) if hit.size else None


def span(trace, joint: int, start: float = -math.inf, end: float = math.inf, closed: bool = False) -> Span | None:
    """The tallies of joint ``joint`` (0-based) over start <= t < end (t <= end if ``closed``),
    if the metrics read them (``used``) and both bounds are breakpoints; else None."""
    if not used(trace):
        return None
    tl = trace.tally
    breaks = tl["breaks"]
    lo = 0 if start == -math.inf else _at(breaks, float(start), 0.0)
    hi = breaks.shape[0] if end == math.inf else _at(breaks, float(end), 1.0 if closed else 0.0)
    if lo is None or hi is None:
        return None
    lo += start != -math.inf          # the segments past (start, t >= start)
    return Span(tl["segments"][lo:hi + 1, joint])


def run_value(trace, slot: int) -> float:
    """A run slot of engine/tally.py (COUNT, T_LAST, COUNTED, ...)."""
    return float(trace.tally["run"][slot])


def samples(trace) -> int:
    """The control samples the run took (as many as a record of every sample keeps)."""
    return int(run_value(trace, T.COUNT))


def last_time(trace) -> float | None:
    """The time of the run's last control sample (None without one)."""
    return run_value(trace, T.T_LAST) if samples(trace) else None


def variation(trace, joint: int) -> float | None:
    """metrics.total_variation_rate of u over every control sample of joint ``joint`` (0-based)."""
    jr = trace.tally["joints"][joint]
    span_s = run_value(trace, T.T_LAST) - run_value(trace, T.T_FIRST)
    if samples(trace) < 2 or not span_s > 0.0:
        return None
    with np.errstate(over="ignore"):
        return _finite(np.ldexp(jr[T.TV_SUM] / span_s, _exponent(jr[T.TV_INV])))


def settling(trace, joint: int, onset: float) -> float | None:
    """metrics.settling_time of joint ``joint`` (0-based) at its own onset."""
    at = float(trace.tally["joints"][joint, T.SETTLED])
    return float(at - onset) if math.isfinite(at) else None


def fdi_matches(trace, settings: dict) -> bool:
    """The tallied residual is the one of these [fdi] settings (its filter, counted from arm_after)."""
    spec = trace.tally["spec"]
    return float(settings["filter"]) == spec[T.FILTER] and float(settings["arm_after"]) == spec[T.ARM_AFTER]


def alarms_of(trace, thr: np.ndarray) -> np.ndarray | None:
    """alarms (n, A) of engine/tally.py against thresholds ``thr``, if the run was handed them."""
    sets = trace.tally["thresholds"]
    for m in range(sets.shape[0]):
        if np.array_equal(sets[m], thr):
            return trace.tally["alarms"][m]
    return None
