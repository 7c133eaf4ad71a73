"""Timings repeated over a window of wall time rather than a fixed number of times.

The speed of a shared machine moves: on the bench machine it switches between a fast and a slow
state some seconds apart, with nothing else running (`make bench` gives the closed loop's paired
ratios in each), so a best of three runs taken within a second may see only the slow state.
"""
from __future__ import annotations

import time


def repeat_within(fn, seconds: float, at_least: int = 3) -> list:
    """``fn()``'s results, called until ``seconds`` of wall time have passed and at least ``at_least`` times."""
    out = []
    end = time.perf_counter() + seconds
    while len(out) < at_least or time.perf_counter() < end:
        out.append(fn())
    return out
