"""Engine benchmarks: compiled loop vs the same code uncompiled, and the cost of compiling.

Writes benchmarks/results.json and benchmarks/RESULTS.md. Every figure is measured in this
run; ratios compare numbers from the same run. Run with `make bench`.

- dftc_us_per_step: configuration A's closed loop (plant + 2 observers + 2 controllers),
  dt = 1e-4 s, 20 s, best of 3, wall time per plant step.
- uncompiled_us_per_step: the same functions with NUMBA_DISABLE_JIT=1 (plain Python + numpy),
  0.2 s of the same run, in a subprocess; its trajectory is compared with the compiled one.
- compile_s_first / compile_s_cached: wall time of one `dftc run` of a 0.01 s scenario in a
  new process with an empty numba cache, then again with the cache filled.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SHORT = 0.2


def _compiled(duration: float):
    from dftc import scenario, sim
    sc = scenario.shipped("paper_config_a").with_simulation(duration=duration)
    best, tr = np.inf, None
    for _ in range(3):
        tr = sim.simulate(sc)
        best = min(best, tr.wall_time_s / tr.steps)
    return best * 1e6, tr


_UNCOMPILED = f"""
import json, sys
from dftc import scenario, sim
sc = scenario.shipped("paper_config_a").with_simulation(duration={SHORT})
tr = sim.simulate(sc)
json.dump({{"us": tr.wall_time_s / tr.steps * 1e6, "q": tr.q.tolist()}}, sys.stdout)
"""


def _uncompiled():
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", _UNCOMPILED], env=env, check=True, capture_output=True, text=True)
    r = json.loads(out.stdout)
    return r["us"], np.array(r["q"])


def _compile_times():
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        env = dict(os.environ, DFTC_CACHE_DIR=cache)
        code = ("from dftc import scenario, sim; "
                "sim.simulate(scenario.shipped('paper_config_a').with_simulation(duration=0.01))")
        times = []
        for _ in range(2):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", code], env=env, check=True, cwd=out)
            times.append(time.perf_counter() - t0)
    return times


def main() -> int:
    dftc_us, _ = _compiled(20.0)
    _, tr_short = _compiled(SHORT)
    numpy_us, q_unc = _uncompiled()
    first, cached = _compile_times()
    res = {
        "machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]},
        "dftc_us_per_step": dftc_us,
        "uncompiled_us_per_step": numpy_us,
        "uncompiled_over_dftc": numpy_us / dftc_us,
        "uncompiled_max_abs_q_difference": float(np.max(np.abs(q_unc - tr_short.q))),
        "real_time_factor_config_a": 1e6 / dftc_us * 1e-4,
        "compile_s_first": first,
        "compile_s_cached": cached,
    }
    (HERE / "results.json").write_text(json.dumps(res, indent=2) + "\n")
    rows = [("dftc compiled loop, config A [µs/step]", f"{dftc_us:.3f}"),
            ("same code uncompiled (Python + numpy) [µs/step]", f"{numpy_us:.1f}"),
            ("uncompiled / compiled", f"{numpy_us / dftc_us:.0f}"),
            (f"max abs(q) difference, uncompiled vs compiled over {SHORT} s [rad]",
             f"{res['uncompiled_max_abs_q_difference']:.2e}"),
            ("real-time factor, config A at dt = 1e-4", f"{res['real_time_factor_config_a']:.1f}"),
            ("first run in a new process, empty cache [s]", f"{first:.1f}"),
            ("next process, cache filled [s]", f"{cached:.1f}")]
    md = ["# Benchmark results", "", "Regenerate with `make bench` (benchmarks/bench_engine.py); all numbers are "
          "from one run on this machine.", "", "| quantity | value |", "|---|---|"]
    md += [f"| {a} | {b} |" for a, b in rows]
    (HERE / "RESULTS.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    sys.exit(main())
