"""This machine's cost of each operation the floor prices: every transcendental function, a
division and a fused multiply-add, timed in numba loops of independent calls (``op_costs``)."""
from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

TARGET_S = 0.02        # s of wall time per timed call of a part's loop


# ---------------------------------------------------------------------------------------------
# This machine: what a transcendental call, a division and a fused multiply-add cost.
# ---------------------------------------------------------------------------------------------

def _op_loop(fn):
    @njit
    def loop(x, passes):
        a0 = a1 = a2 = a3 = 0.0
        for _ in range(passes):
            for i in range(0, x.shape[0], 4):
                a0 += fn(x[i])
                a1 += fn(x[i + 1])
                a2 += fn(x[i + 2])
                a3 += fn(x[i + 3])
        return a0 + a1 + a2 + a3
    return loop


@njit(fastmath={"contract"})
def _fma_loop(m, c, passes):
    """16 independent chains of a * m + c: as many fused multiply-adds in flight as the core can
    issue (scalar: no two chains share an instruction)."""
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 1.0
    b0 = b1 = b2 = b3 = b4 = b5 = b6 = b7 = 2.0
    for _ in range(passes):
        a0 = a0 * m + c
        a1 = a1 * m + c
        a2 = a2 * m + c
        a3 = a3 * m + c
        a4 = a4 * m + c
        a5 = a5 * m + c
        a6 = a6 * m + c
        a7 = a7 * m + c
        b0 = b0 * m + c
        b1 = b1 * m + c
        b2 = b2 * m + c
        b3 = b3 * m + c
        b4 = b4 * m + c
        b5 = b5 * m + c
        b6 = b6 * m + c
        b7 = b7 * m + c
    return a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7 + b0 + b1 + b2 + b3 + b4 + b5 + b6 + b7


def _inline(f):
    return njit(inline="always")(f)


# each operation, and the arguments it is timed over where the loop gives it none (engine-typical
# ranges: angles and phases of a few rad, RBF exponents down to -12, tanh around its curved part)
OPS = {"sincos": (_inline(lambda v: np.sin(v) + np.cos(v)), -4.0, 4.0), "sin": (np.sin, -4.0, 4.0),
       "cos": (np.cos, -4.0, 4.0), "tan": (np.tan, -1.2, 1.2), "exp": (np.exp, -12.0, 0.0),
       "log": (np.log, 1e-3, 1.0), "sqrt": (np.sqrt, 0.0, 14.0), "tanh": (np.tanh, -5.0, 5.0),
       "atan": (np.arctan, -5.0, 5.0), "atan2": (_inline(lambda v: math.atan2(v, 0.7)), -5.0, 5.0),
       "pow": (_inline(lambda v: v ** 1.7), 0.1, 3.0), "div": (_inline(lambda v: 1.0 / v), 0.5, 3.0)}
_OP_LOOPS: dict = {}


def _best(call, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - t0)
    return best


def op_costs(repeat: int = 5, pools: dict | None = None) -> tuple[dict, dict]:
    """(fixed, per_arm): ns per call of each operation of OPS (throughput: independent calls) over
    OPS's ranges, and for each arm of ``pools`` ({arm: argument_pools}) over the arguments it
    gives the function where it has them; "fma" per fused multiply-add. ``repeat`` rounds over
    all of them, the best of each kept."""
    rng = np.random.default_rng(7)
    jobs = {(None, name): rng.uniform(lo, hi, 4096) for name, (_, lo, hi) in OPS.items()}
    for arm, pool in (pools or {}).items():
        jobs.update({(arm, name): x for name, x in pool.items() if name in OPS and len(x)})
    timed = []
    for (arm, name), x in jobs.items():
        if name not in _OP_LOOPS:
            _OP_LOOPS[name] = _op_loop(OPS[name][0])
        x = np.resize(np.asarray(x, dtype=np.float64), 4 * max(1024, -(-len(x) // 4)))
        _OP_LOOPS[name](x, 1)
        passes = max(1, round(TARGET_S / _best(lambda: _OP_LOOPS[name](x, 1), 1)))
        timed.append(((arm, name), (lambda f=_OP_LOOPS[name], x=x, P=passes: f(x, P)), passes * x.size))
    _fma_loop(0.999999, 1e-7, 10)
    fma = 10_000_000
    timed.append(((None, "fma"), lambda: _fma_loop(0.999999, 1e-7, fma), 16 * fma))
    best = {key: math.inf for key, _, _ in timed}
    for _ in range(repeat):
        for key, call, _ in timed:
            best[key] = min(best[key], _best(call, 1))
    ns = {key: best[key] / calls * 1e9 for key, _, calls in timed}
    fixed = {name: v for (arm, name), v in ns.items() if arm is None}
    return fixed, {arm: {**fixed, **{name: v for (a, name), v in ns.items() if a == arm}} for arm in (pools or {})}
