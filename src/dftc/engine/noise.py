"""Seeded noise: a counter-based random number generator (Philox4x64-10).

Philox (Salmon, Moraes, Dror, Shaw, SC'11, "Parallel random numbers: as easy
as 1, 2, 3") is a keyed bijection of a 256-bit counter, not a stream with a
state. Here the key is ``(seed, run)`` and the counter is
``(counter, joint, signal, 0)``, so a value depends only on
``(seed, run, joint, signal)`` and its sample counter: it is bit-identical in a
single run and in a batch, with any thread count and in any order of
evaluation, and different keys give independent streams. No global state.

numba has no 128-bit integers: the 64x64 -> 128-bit products are formed from
32-bit halves in uint64 arithmetic, every constant typed ``np.uint64``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

_M0 = np.uint64(0xD2E7470EE14C6C93)  # Philox4x64 round multipliers (Random123)
_M1 = np.uint64(0xCA5A826395121157)
_W0 = np.uint64(0x9E3779B97F4A7C15)  # Weyl key increments (golden ratio, sqrt(3) - 1)
_W1 = np.uint64(0xBB67AE8584CAA73B)
_LO32 = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)
_S12 = np.uint64(12)
_TWO_M52 = 2.0**-52
_TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def _mulhilo(a, b):
    """(high, low) 64-bit words of the 128-bit product a * b (a, b uint64)."""
    al = a & _LO32
    ah = a >> _S32
    bl = b & _LO32
    bh = b >> _S32
    ll = al * bl
    lh = al * bh
    hl = ah * bl
    hh = ah * bh
    mid = (ll >> _S32) + (lh & _LO32) + (hl & _LO32)  # < 3 * 2**32, no overflow
    hi = hh + (lh >> _S32) + (hl >> _S32) + (mid >> _S32)
    return hi, a * b


@njit(cache=True)
def philox4x64(c0, c1, c2, c3, k0, k1):
    """Philox4x64-10 of counter (c0, c1, c2, c3) under key (k0, k1): four uint64 words.

    Matches Random123's ``philox4x64_R(10, ctr, key)`` word for word. From Python,
    pass words of 2**63 or more as ``np.uint64`` (numba types a Python int as int64).
    """
    x0 = np.uint64(c0)
    x1 = np.uint64(c1)
    x2 = np.uint64(c2)
    x3 = np.uint64(c3)
    y0 = np.uint64(k0)
    y1 = np.uint64(k1)
    for r in range(10):
        if r > 0:
            y0 = y0 + _W0
            y1 = y1 + _W1
        hi0, lo0 = _mulhilo(_M0, x0)
        hi1, lo1 = _mulhilo(_M1, x2)
        x0, x1, x2, x3 = hi1 ^ x1 ^ y0, lo1, hi0 ^ x3 ^ y1, lo0
    return x0, x1, x2, x3


@njit(cache=True)
def to_unit(word):
    """A uint64 word to the open interval (0, 1): ``((word >> 12) + 1/2) * 2**-52``.

    The top 52 bits, on the midpoint grid from 2**-53 to 1 - 2**-53 (exact
    in binary64, symmetric about 1/2, never 0 or 1; a 53-bit open grid would
    need 1 - 2**-54, which binary64 cannot hold).
    """
    return (float(np.uint64(word) >> _S12) + 0.5) * _TWO_M52


@njit(cache=True)
def uniform(seed, run, joint, signal, counter):
    """Uniform on (0, 1) for sample ``counter`` of the stream (seed, run, joint, signal)."""
    w0, _, _, _ = philox4x64(counter, joint, signal, 0, seed, run)
    return to_unit(w0)


@njit(cache=True)
def normal(seed, run, joint, signal, counter):
    """Standard normal for sample ``counter`` of the stream (seed, run, joint, signal).

    Box-Muller on the first two words of one Philox block, cos branch only:
    one counter value gives one normal.
    """
    w0, w1, _, _ = philox4x64(counter, joint, signal, 0, seed, run)
    return math.sqrt(-2.0 * math.log(to_unit(w0))) * math.cos(_TWO_PI * to_unit(w1))


@njit(cache=True)
def uniforms(seed, run, joint, signal, start, count):
    """Samples ``start .. start + count - 1`` of :func:`uniform` as an array."""
    out = np.empty(count)
    for i in range(count):
        out[i] = uniform(seed, run, joint, signal, start + i)
    return out


@njit(cache=True)
def normals(seed, run, joint, signal, start, count):
    """Samples ``start .. start + count - 1`` of :func:`normal` as an array."""
    out = np.empty(count)
    for i in range(count):
        out[i] = normal(seed, run, joint, signal, start + i)
    return out
