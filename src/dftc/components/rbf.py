"""Gaussian radial-basis-function networks (the sigma(.) of Eqs 11-17 and 42-47).

A network is a set of centres ``c_k`` (K, D) and one width per input dimension
``b_d``; node k responds ``sigma_k(x) = exp(-sum_d (x_d - c_kd)^2 / (2 b_d^2))``.
The weights are *state* (they adapt on line) and live with the observer or the
controller that owns them; the layout here is a parameter.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True)
class RBFLayout:
    """Centres on a regular grid, one width per input dimension."""

    centres: np.ndarray  # (K, D)
    widths: np.ndarray   # (D,)
    axes: tuple = ()     # the grid's per-dimension centre values (K = product of their sizes)

    @property
    def size(self) -> int:
        return int(self.centres.shape[0])

    @property
    def inv_two_b2(self) -> np.ndarray:
        """1 / (2 b_d^2), the form the compiled kernel uses."""
        return 1.0 / (2.0 * self.widths**2)

    def is_axis_of(self, other: "RBFLayout", dim: int) -> bool:
        """True if this 1-input network is axis ``dim`` of the grid ``other`` (same centres, same width),
        so that its basis equals that axis' factors exactly."""
        return (self.centres.shape[1] == 1 and len(other.axes) > dim
                and np.array_equal(self.centres[:, 0], other.axes[dim])
                and self.inv_two_b2[0] == other.inv_two_b2[dim])

    @classmethod
    def grid(cls, ranges: list[tuple[float, float, int]], width_factor: float = 1.0) -> "RBFLayout":
        """A tensor grid: ``ranges[d] = (lo, hi, count)``; width = factor x spacing."""
        axes = [np.linspace(lo, hi, int(cnt)) for lo, hi, cnt in ranges]
        mesh = np.meshgrid(*axes, indexing="ij")
        centres = np.stack([m.ravel() for m in mesh], axis=1).astype(np.float64)
        widths = np.array(
            [width_factor * ((hi - lo) / (cnt - 1) if cnt > 1 else max(abs(hi), 1.0))
             for lo, hi, cnt in ranges], dtype=np.float64)
        return cls(np.ascontiguousarray(centres), widths, tuple(np.ascontiguousarray(a) for a in axes))


@njit(cache=True, inline="always")
def rbf_eval(centres, inv_two_b2, x0, x1, out):
    """Fill ``out`` with sigma_k(x) for a 1-input (x0) or 2-input (x0, x1) network."""
    K = centres.shape[0]
    D = centres.shape[1]
    for k in range(K):
        d0 = x0 - centres[k, 0]
        a = d0 * d0 * inv_two_b2[0]
        if D > 1:
            d1 = x1 - centres[k, 1]
            a += d1 * d1 * inv_two_b2[1]
        out[k] = np.exp(-a)


@njit(cache=True, inline="always")
def rbf_eval_grid2(axis0, axis1, inv_two_b2, x0, x1, out, axis0_out, keep_axis0):
    """``rbf_eval`` for a 2-input tensor grid (node k = (a, b), k = a n1 + b), by separability.

    exp(-(d0^2 s0 + d1^2 s1)) = exp(-d0^2 s0) exp(-d1^2 s1): n0 + n1 exponentials instead of
    n0 n1. The second axis' factors are kept in out[:n1] and the rows filled from the last.
    With ``keep_axis0`` the first axis' factors go to ``axis0_out`` too (a 1-input network on
    the same centres and width is then evaluated for free).
    """
    n0 = axis0.shape[0]
    n1 = axis1.shape[0]
    for b in range(n1):
        d1 = x1 - axis1[b]
        out[b] = np.exp(-(d1 * d1 * inv_two_b2[1]))
    for a in range(n0 - 1, -1, -1):
        d0 = x0 - axis0[a]
        e0 = np.exp(-(d0 * d0 * inv_two_b2[0]))
        if keep_axis0:
            axis0_out[a] = e0
        for b in range(n1):
            out[a * n1 + b] = e0 * out[b]


@njit(cache=True, inline="always")
def dot(w, s, n):
    """Network output theta^T sigma over the first n entries."""
    acc = 0.0
    for k in range(n):
        acc += w[k] * s[k]
    return acc
