"""The transcendental calls each part makes, counted in pure Python in a process of its own
(``pure_calls``), and checked against the analytic counts (``mismatches``)."""
from __future__ import annotations

import math
import os
import pickle
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from parts_cases import Case, arm_scenario
from parts_floor import TRANSCENDENTAL, _n, _times

HERE = Path(__file__).resolve().parent
BENCH = ("bench_parts", "parts_calls", "parts_cases", "parts_floor", "parts_kernels", "parts_ops")   # its modules


# ---------------------------------------------------------------------------------------------
# The transcendental calls a part makes, counted in pure Python: in a process of its own with
# NUMBA_DISABLE_JIT=1 (the engine's uncompiled form), numpy and math replaced in the modules of
# dftc and of this benchmark (BENCH) by stand-ins that count.
# ---------------------------------------------------------------------------------------------

_ALIASES = {"arctan": "atan", "arctan2": "atan2", "power": "pow"}
VERIFIED = tuple(t for t in TRANSCENDENTAL if t != "pow")     # x ** y is an operator, not a call


class _Counted:
    """numpy or math, with every call of a transcendental function counted in ``tally`` and its
    first argument kept in ``seen`` under the function's name."""

    def __init__(self, module, tally: Counter, seen: dict):
        self._module, self._tally, self._seen = module, tally, seen

    def __getattr__(self, name):
        f = getattr(self._module, name)
        key = _ALIASES.get(name, name)
        if key not in TRANSCENDENTAL:
            return f
        tally, seen = self._tally, self._seen

        def counted(*args):
            tally[key] += 1
            seen.setdefault(key, []).append(float(args[0]))
            return f(*args)
        return counted


def _count_calls(tally: Counter, seen: dict) -> None:
    """From now on, numpy and math count in every loaded module of dftc and of this benchmark."""
    for name, mod in list(sys.modules.items()):
        if name.startswith("dftc") or name in BENCH:
            for k, v in list(vars(mod).items()):
                if v is np or v is math:
                    setattr(mod, k, _Counted(v, tally, seen))


def _calls_of(c: Counter) -> Counter:
    """The calls counts ``c`` make: a sincos is a sin and a cos call (the compiler merges them)."""
    return Counter({t: c[t] for t in VERIFIED if c[t]}) + _n(sin=c["sincos"], cos=c["sincos"])


def _pools(seen: dict) -> dict:
    """Arguments per function; "sincos" those of both a sin and a cos call, taken from each."""
    sin, cos = Counter(seen.pop("sin", [])), Counter(seen.pop("cos", []))
    both = sin & cos
    out = {k: np.array(v) for k, v in seen.items()}
    for name, pool in (("sin", sin - both), ("cos", cos - both), ("sincos", both)):
        if pool:
            out[name] = np.array(list(pool.elements()))
    return out


def _pure_child() -> None:
    """The counting process: reads [(arm, duration, signals, samples)] (pickle, stdin); writes per
    arm each part's analytic counts and the calls its first ``samples`` samples make, and the
    arguments each function gets over all the samples (pickle, stdout)."""
    jobs = pickle.load(sys.stdin.buffer)
    tally, seen = Counter(), {}
    cases = [(Case.of(arm_scenario(name, duration), sig), samples) for name, duration, sig, samples in jobs]
    _count_calls(tally, seen)
    out = []
    with np.errstate(all="ignore"):     # the noise's Philox words wrap, as they do compiled
        for case, samples in cases:
            parts = []
            for p in case.parts:
                tally.clear()
                k = min(samples, p.samples)
                p.loop[0](*p.args(k, 1))
                parts.append({"name": p.name, "joint": p.joint, "samples": k, "calls": dict(tally),
                              "counts": None if p.counts is None else dict(p.counts)})
            seen.clear()
            for p in case.parts:
                if not p.name.endswith("+"):       # the cumulative module loops: their arguments again
                    p.loop[0](*p.args(p.samples, 1))
            out.append({"arm": case.name, "parts": parts, "pools": _pools(seen)})
    sys.stdout.buffer.write(pickle.dumps(out))


def pure_calls(jobs: list) -> list:
    """``_pure_child``'s answer for ``jobs`` [(arm, duration, signals, samples)]."""
    code = f"import sys; sys.path.insert(0, {str(HERE)!r}); import parts_calls; parts_calls._pure_child()"
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    done = subprocess.run([sys.executable, "-c", code], input=pickle.dumps(jobs), env=env, capture_output=True,
                          check=False, timeout=1800)
    if done.returncode:
        raise RuntimeError(f"bench_parts: the counting process failed: {done.stderr.decode()[-2000:]}")
    return pickle.loads(done.stdout)


def mismatches(answer: list) -> list[str]:
    """Every part whose counted calls differ from its analytic transcendental counts, one line each."""
    bad = []
    for arm in answer:
        for p in arm["parts"]:
            if p["counts"] is None:
                continue
            want = _times(_calls_of(Counter(p["counts"])), p["samples"])
            if Counter(p["calls"]) != want:
                where = "" if p["joint"] is None else f" (joint {p['joint'] + 1})"
                bad.append(f"{arm['arm']} {p['name']}{where}: calls {p['calls']}, analytic {dict(want)}")
    return bad


def subsample(sig: dict, samples: int) -> dict:
    """About ``samples`` samples spread over the run."""
    step = max(1, sig["q"].shape[0] // samples)
    return {k: v[::step] for k, v in sig.items()}
