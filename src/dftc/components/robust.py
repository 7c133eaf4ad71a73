"""Robust modifications of the RBF weight laws (docs/derivation.md D27), options of the DSMO and the dual loop.

Each law of Eqs (21)-(23) and (53)-(55) is theta' = (paper law); the options add, for a network's
weights theta with learning rate eta and the law's own error e (e_i2 of the observer, s_iv of the
controller):

* sigma-modification (leakage): - eta sigma_w theta (``leakage`` = sigma_w);
* e-modification: - eta nu |e| theta (``e_leakage`` = nu);
* projection onto the ball ||theta|| <= M after each update (``weight_bound`` = M).

A parameter of 0 leaves the paper's law as it is: each option is a branch taken only when it is
on, so that the default runs round exactly as before.
"""
from __future__ import annotations

import math

from numba import njit

from dftc.components.declare import Param

PARAMS = (
    Param("leakage", 0.0, "sigma_w, sigma-modification: each weight law gains -eta sigma_w theta (0: off)", lo=0.0),
    Param("e_leakage", 0.0, "nu, e-modification: each weight law gains -eta nu |e| theta (0: off)", lo=0.0),
    Param("weight_bound", 0.0, "M, each weight vector (f, g, p) is projected onto ||theta|| <= M (0: no ball)",
          lo=0.0),
)


@njit(cache=True, inline="always")
def decay_rate(Ts, eta, leakage, e_leakage, e):
    """Ts eta (sigma_w + nu |e|): the fraction of theta one Euler step of the modification removes."""
    r = 0.0
    if leakage > 0.0:
        r += leakage
    if e_leakage > 0.0:
        r += e_leakage * abs(e)
    return Ts * eta * r


@njit(cache=True, inline="always")
def shrink(w, lo, n, rate):
    """theta <- theta - rate theta on w[lo:lo + n], only when rate > 0 (the old theta of the Euler step)."""
    if rate > 0.0:
        for k in range(n):
            w[lo + k] -= rate * w[lo + k]


@njit(cache=True, inline="always")
def ball(w, lo, n, bound):
    """Scale w[lo:lo + n] back onto ||theta|| = bound when it lies outside (bound > 0 only)."""
    if bound > 0.0:
        nn = 0.0
        for k in range(n):
            nn += w[lo + k] * w[lo + k]
        if nn > bound * bound:
            r = bound / math.sqrt(nn)
            for k in range(n):
                w[lo + k] *= r
