"""Reducing a long signal for drawing: bins of an even number of samples, the min-max-mean
:func:`envelope` of a signal that chatters at the sample rate, the min-max line of a smooth one,
and the duration of one bin for a legend (see figures/plots.py).
"""
from __future__ import annotations

import numpy as np

from dftc.io.trace import Trace  # noqa: F401

MAX_POINTS = 4000           # bins per envelope / per decimated line

__all__ = ["envelope", "MAX_POINTS"]


def _bin_size(n: int, max_points: int) -> int:
    """Samples per bin so that n samples give at most max_points bins: ceil(n / max_points),
    rounded up to an even number when above 1 so that a sign alternation from one
    sample to the next cancels in every full bin's mean."""
    if max_points < 1:
        raise ValueError(f"max_points must be >= 1, got {max_points}")
    k = max(1, -(-n // max_points))
    return k + (k % 2) if k > 1 else k


def envelope(t, x, max_points: int = MAX_POINTS):
    """Reduce a long signal to per-bin (time, min, max, mean).

    The samples are split into contiguous bins of ``k`` samples each (the last one
    may be shorter), with ``k = ceil(N / max_points)`` rounded up to an even number
    when above 1, so there are at most ``max_points`` bins and a signal that
    alternates sign from sample to sample averages out within each full bin.
    Per bin this returns the mean time ``t_c`` and the minimum ``lo``, maximum
    ``hi`` and mean ``mean`` of ``x``.

    It is used to draw a signal that chatters at the sample rate (torque, fault
    estimate) as a shaded ``lo``-``hi`` band, which shows the chattering
    amplitude, plus a line through ``mean``, which shows the low-frequency
    content that a line through every sample would hide.

    ``x`` has shape (N,) or (N, m); the reduction runs along axis 0 and the
    results have shape (n_bins,) or (n_bins, m). Non-finite samples are ignored;
    a bin with none finite gives NaN. With N <= max_points every sample is its
    own bin and lo = hi = mean = x.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or x.shape[:1] != t.shape:
        raise ValueError(f"t must be (N,) and x (N,) or (N, m); got {t.shape} and {x.shape}")
    n = t.size
    k = _bin_size(n, max_points)
    if n == 0:
        empty = np.empty((0,) + x.shape[1:])
        return np.empty(0), empty, empty.copy(), empty.copy()
    starts = np.arange(0, n, k)
    counts = np.diff(np.append(starts, n))
    t_c = np.add.reduceat(t, starts) / counts
    finite = np.isfinite(x)
    if finite.all():
        lo = np.minimum.reduceat(x, starts, axis=0)
        hi = np.maximum.reduceat(x, starts, axis=0)
        with np.errstate(over="ignore", invalid="ignore"):   # a bin mean past the float range: inf
            mean = np.add.reduceat(x, starts, axis=0) / counts.reshape((-1,) + (1,) * (x.ndim - 1))
        return t_c, lo, hi, mean
    xf = np.where(finite, x, np.nan)
    lo = np.fmin.reduceat(xf, starts, axis=0)
    hi = np.fmax.reduceat(xf, starts, axis=0)
    cnt = np.add.reduceat(finite.astype(float), starts, axis=0)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        tot = np.add.reduceat(np.where(finite, x, 0.0), starts, axis=0)
        mean = np.where(cnt > 0, tot / cnt, np.nan)
    return t_c, lo, hi, mean


def _minmax_line(t, x, max_points: int = MAX_POINTS):
    """Points of a line that looks like the full-resolution one: per bin, the samples
    at its minimum and maximum, in time order (at most 2 * max_points points)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    x = np.where(np.isfinite(x), x, np.nan)
    n = t.size
    k = _bin_size(n, max_points)
    if k == 1:
        return t, x
    nb = n // k
    xb = x[:nb * k].reshape(nb, k)
    lo_src = np.where(np.isnan(xb), np.inf, xb)     # argmin/argmax that skip NaN;
    hi_src = np.where(np.isnan(xb), -np.inf, xb)    # an all-NaN bin picks NaN samples
    a = np.argmin(lo_src, axis=1)
    b = np.argmax(hi_src, axis=1)
    sel = (np.sort(np.stack([a, b], axis=1), axis=1) + (np.arange(nb) * k)[:, None]).ravel()
    if nb * k < n:   # the short last bin
        xt = x[nb * k:]
        ta = nb * k + int(np.argmin(np.where(np.isnan(xt), np.inf, xt)))
        tb = nb * k + int(np.argmax(np.where(np.isnan(xt), -np.inf, xt)))
        sel = np.concatenate([sel, np.sort([ta, tb])])
    return t[sel], x[sel]


def _sample_period(trace: Trace) -> float:
    t = np.asarray(trace.t, dtype=float)
    if t.size >= 2:
        d = float(np.median(np.diff(t)))
        if d > 0:
            return d
    return float(trace.record_period)


def _fmt_duration(s: float) -> str:
    """'5 ms', '1 ms' (a median sample spacing of 0.000999999 s too), '200 µs', '2 s'."""
    s = float(f"{s:.6g}")
    if s >= 1.0:
        return f"{s:.3g} s"
    if s >= 1e-3:
        return f"{s * 1e3:.3g} ms"
    return f"{s * 1e6:.3g} \u00b5s"


def _per_sample(trace: Trace, max_points: int = MAX_POINTS) -> bool:
    """Whether every envelope bin is one sample (min = max = mean: no band to draw)."""
    return _bin_size(trace.t.size, max_points) == 1


def _bin_label(trace: Trace, max_points: int = MAX_POINTS) -> str:
    """Duration of one envelope bin of this trace, e.g. '5 ms'."""
    return _fmt_duration(_bin_size(trace.t.size, max_points) * _sample_period(trace))
