"""Why a run's metric is null: the reason columns of DIR/runs (``estimate_nrmse_null``,
``recovery_error_null``) and their tally over a group of runs for summary.json and report.md.

A reason is one short phrase, the same for every run it applies to (so that a group's reasons
count up): the metric's window holds no sample (and why: how long the run is, when its fault
starts), the run diverged first, it has no fault, or its value is not finite.
"""
from __future__ import annotations

from collections import Counter

from dftc.engine.watch import POST_DELAY

NO_FAULT = "no fault"
NOT_BUILT = "the run could not be built"


def _empty(window: str, start: float, end, duration, onset) -> str | None:
    """The phrase for a window [start, end of run] without a sample, else None."""
    if end is not None and end >= start:
        return None
    where = f"runs {duration:g} s" + ("" if onset is None else f", fault at {onset:g} s")
    return f"{window} empty: {where}"


def estimate(value, faulty_joint, completed: bool, post_start, t_end, duration, onset) -> str | None:
    """Why ``estimate_nrmse`` (the faulty joint's fault_estimate_nrmse over its post window) is null."""
    if value is not None:
        return None
    if faulty_joint is None:
        return NO_FAULT
    window = f"post window [onset + {POST_DELAY:g} s, end]"
    empty = _empty(window, post_start, t_end, duration, onset)
    if empty:
        return f"diverged before its {window}" if not completed else empty
    if not completed:
        return "not finite: the run diverged"
    return "the fault is zero over the post window (the NRMSE divides by its RMS)"


def recovery(value, completed: bool, start: float, t_end, duration, onset, recovery_time: float) -> str | None:
    """Why ``recovery_error`` (max |q_d - q| from ``start`` = onset + recovery.time on) is null."""
    if value is not None:
        return None
    window = f"recovery window [onset + {recovery_time:g} s, end]"
    empty = _empty(window, start, t_end, duration, onset)
    if empty:
        return f"diverged before its {window}" if not completed else empty
    return "not finite: the run diverged"


def tally(runs: list[dict], column: str) -> dict:
    """{reason: runs} of the null ``column`` values among ``runs``, most frequent first."""
    found = Counter(r.get(f"{column}_null") or "unknown" for r in runs if r.get(column) is None)
    return dict(sorted(found.items(), key=lambda kv: (-kv[1], kv[0])))


def explain(reasons: dict, n: int) -> str:
    """' (post window ... empty: runs 2 s, fault at 1 s)' for a metric null in all ``n`` runs, or
    ' (null in 3 of 10: ...)' for some; '' for none. The two most frequent reasons, and how many more."""
    if not reasons:
        return " (no run to measure)" if n == 0 else ""
    total = sum(reasons.values())
    shown = list(reasons.items())[:2]
    parts = [k if len(reasons) == 1 else f"{k}: {v}" for k, v in shown]
    more = len(reasons) - len(shown)
    text = "; ".join(parts) + (f"; {more} more reason{'s' if more > 1 else ''}" if more else "")
    return f" ({text})" if total == n else f" (null in {total} of {n}: {text})"
