"""Desired joint trajectories as sums of sinusoids (Eqs 65-66).

q_id(t) = offset_i + sum_k a_ik sin(w_ik t + phi_ik); a cosine term is a sine
with phi = pi/2. Velocity and acceleration are exact, as Assumption 2 asks.
"""
from __future__ import annotations

import numpy as np
from numba import njit


def pack(joints: list[dict]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-joint {offset, cos: [[a, w]...], sin: [[a, w]...]} -> (terms (n,K,3), counts (n,), offsets (n,))."""
    rows = []
    for j in joints:
        terms = [(a, w, np.pi / 2) for a, w in j.get("cos", [])] + [(a, w, 0.0) for a, w in j.get("sin", [])]
        rows.append(terms)
    K = max(1, max(len(r) for r in rows))
    terms = np.zeros((len(rows), K, 3))
    counts = np.zeros(len(rows), dtype=np.int64)
    for i, r in enumerate(rows):
        counts[i] = len(r)
        for k, term in enumerate(r):
            terms[i, k] = term
    offsets = np.array([float(j.get("offset", 0.0)) for j in joints])
    return terms, counts, offsets


@njit(cache=True, inline="always")
def reference(terms, counts, offsets, i, t):
    """(q_id, dq_id, ddq_id) of joint i at time t."""
    q = offsets[i]
    dq = 0.0
    ddq = 0.0
    for k in range(counts[i]):
        a = terms[i, k, 0]
        w = terms[i, k, 1]
        arg = w * t + terms[i, k, 2]
        s = np.sin(arg)
        q += a * s
        dq += a * w * np.cos(arg)
        ddq -= a * w * w * s
    return q, dq, ddq

