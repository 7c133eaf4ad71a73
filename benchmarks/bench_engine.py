"""`make bench`: dftc's compiled closed loop against what users would otherwise run, in one run.

Writes benchmarks/results.json and benchmarks/RESULTS.md, and the figures between README.md's
bench markers unless run with --no-readme. Every figure is measured in this run,
on this machine; every ratio compares numbers from this run. All closed-loop figures are for
configuration A (plant + 2 observers + 2 controllers) at dt = control period = 1e-4 s, except the
realism entries (below).

- dftc_us_per_step: the compiled engine, a 20 s run, wall time per plant step, best of the runs
  back to back with MuJoCo's (pairs for 30 s of wall time, benchmarks/window.py); the pairs' median
  ratio overall and in the machine's fast state (dftc_over_mujoco_euler_*).
- numpy_us_per_step: the same loop written with numpy arrays (benchmarks/reference_numpy.py);
  python_scalar_us_per_step: written with math scalars (benchmarks/reference_loop.py);
  uncompiled_us_per_step: dftc's own source with NUMBA_DISABLE_JIT=1, in a subprocess.
  Each is checked against the engine's trajectory over the short run (max |q| difference).
- solve_ivp_us_per_step: scipy's solve_ivp integrating the plant between samples (default RK45,
  and DOP853 at rtol 1e-10), per simulated dt, with its max |q| difference to the engine.
- python_control_us_per_step: the loop as a python-control NonlinearIOSystem through
  input_output_response.
- mujoco_euler_us_per_step: MuJoCo stepping the same arm (Euler, same dt, a PD torque inside
  MuJoCo, the loop in C through nstep): the physics-engine floor (benchmarks/mujoco_arm.py).
- joint_step_us_compiled / joint_step_us_python: one joint module's observer + controller step
  (benchmarks/joint_step_bench.py), best of 3 processes of its own, each replaying for 4 s
  (each process's figure kept).
- batch: 16 scenarios (different faults) side by side on 1 and 2 threads (simulate_many), one by one,
  and mujoco.rollout of 16 runs, in rounds for 15 s of wall time (best of each, medians of the rounds).
- realism: µs per plant step of configuration B and of configuration A's chain form, each ideal
  and with preset = "realistic" on the same dt and control period (1e-4 s, and 1e-3 s), the same
  gains and faults, interleaved, best of 9 each; realistic / ideal best over best and as the
  median of the back-to-back pairs; and B with one realistic table at a time.
- scaling: µs per step of arms with 2 to 12 joints (benchmarks/bench_scaling.py), and the
  real-time factor of the shipped 6-DOF modular arm.
- peak_mem_600s_mb: peak resident memory of a process that runs 600 s with default recording.
- components: examples/super_twisting.py + disturbance_observer.py against the built-in smc +
  torque_sensor (user_component_step_ratio), and dftc + local where the loop also serves the user
  components against a process with the built-ins alone (registered_components_cost_ratio), in
  processes of their own (benchmarks/bench_components.py).
- reproduce_s, reproduce_peak_mem_mb, reproduce_out_mb: `dftc reproduce` in a process of its own (the
  cache compiled): wall time, peak resident memory, size of its output folder; and the same with
  ``--record-every 1`` (reproduce_every_sample_*).
- first_run_s: `dftc run paper_config_a` (run, twin, metrics, figures) in a new process with an
  empty cache, the cache compiled at install (`dftc precompile`, which make runs) present.
- compile_s_first / compile_s_cached: wall time of a new process that imports dftc and runs a
  0.01 s scenario with nothing compiled (no cache, no installed cache), then with the cache filled.
- mujoco_rollout_scenario_steps_per_s: MuJoCo's multi-threaded batch stepper (mujoco.rollout)
  on the same arm, runs and threads as the batch.
- one_ulp_q0_*: configuration A with joint 1's initial angle moved by one ulp, against the run
  itself (how far rounding moves a run); batch_ceiling_libm_2cores: 2 cores over the cost of the
  transcendental calls of configuration A's step (bench_parts' floor, floor_libm_ns_per_step), the
  most scenario-steps per second lanes that round as single runs do could give.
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
sys.path.insert(0, str(HERE))

from dftc.io import scenario  # noqa: F401
from dftc.engine import sim  # noqa: F401
from dftc.io.machine import cpu_name  # noqa: F401
from dftc.io.trace import SIGNALS  # noqa: F401

SHORT = 0.05          # s of simulated time for the slow loops (500 steps)
FAULT_AT = 0.02       # fault onset inside the short window


def _short_scenario():
    raw = scenario.shipped("paper_config_a").to_dict()
    raw["faults"][0]["onset"] = FAULT_AT
    raw["simulation"]["duration"] = SHORT
    return scenario.from_dict(raw)


def _best(fn, repeat=3):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def closed_loop(seconds: float = 30.0) -> dict:
    """dftc's 20 s run and MuJoCo's 20 s of steps back to back, in pairs for ``seconds`` of wall
    time (benchmarks/window.py): each pair sees one state of the machine. The best of each, the
    median of the pairs' ratios, and that median over the pairs run in the fast state (MuJoCo's
    step within 10 % of its best), with the share of pairs that ran in it."""
    import mujoco_arm
    from window import repeat_within
    sc = scenario.shipped("paper_config_a")
    sim.simulate(sc.replace({"simulation.duration": 0.01, "faults": []}))

    def pair():
        tr = sim.simulate(sc)
        return tr.wall_time_s / tr.steps * 1e6, mujoco_arm.us_per_step(20.0, repeat=1)
    d, m = np.array(repeat_within(pair, seconds, at_least=7)).T
    fast = m <= 1.1 * m.min()
    chk = mujoco_arm.check_dynamics()
    return {"dftc_us_per_step": float(d.min()), "dftc_real_time_factor": 1e2 / float(d.min()),
            "mujoco_euler_us_per_step": float(m.min()),
            "dftc_over_mujoco_euler_paired_median": float(np.median(d / m)),
            "dftc_over_mujoco_euler_fast_state_paired_median": float(np.median(d[fast] / m[fast])),
            "dftc_over_mujoco_euler_slow_state_paired_median":
                float(np.median(d[~fast] / m[~fast])) if (~fast).any() else None,
            "closed_loop_pairs": int(d.size), "closed_loop_fast_state_share": float(fast.mean()),
            "mujoco_mass_matrix_rel_difference": chk["mass_matrix_rel"],
            "mujoco_bias_rel_difference": chk["bias_rel"]}


def references() -> dict:
    import control  # noqa: F401  (import cost kept out of the timing)
    from reference_loop import ReferenceLoop
    from reference_numpy import NumpyReferenceLoop

    sc = _short_scenario()
    tr = sim.simulate(sc)
    n = tr.steps
    res = {"short_run_steps": n}
    paired = scenario.shipped("paper_config_a").replace({"simulation.duration": 2.0, "faults": []})
    for key, loop in (("numpy", NumpyReferenceLoop(sc)), ("python_scalar", ReferenceLoop(sc))):
        walls, ratios = [], []
        for _ in range(5):                   # each timing paired with a dftc run right after it
            t0 = time.perf_counter()
            t, q, dq, u = loop.run_rk4()
            walls.append((time.perf_counter() - t0) / n)
            d = sim.simulate(paired)
            ratios.append(walls[-1] / (d.wall_time_s / d.steps))
        res[f"{key}_us_per_step"] = min(walls) * 1e6
        res[f"{key}_over_dftc_paired_median"] = float(np.median(ratios))
        res[f"{key}_max_abs_q_difference"] = float(np.max(np.abs(q - tr.q)))
    ref = ReferenceLoop(sc)
    for key, kw in (("solve_ivp", {}), ("solve_ivp_tight", dict(method="DOP853", rtol=1e-10, atol=1e-12))):
        wall, (t, q, dq, u) = _best(lambda: ref.run_solve_ivp(n, **kw))
        res[f"{key}_us_per_step"] = wall / n * 1e6
        res[f"{key}_max_abs_q_difference"] = float(np.max(np.abs(q - tr.q)))
        res[f"{key}_max_abs_dq_difference"] = float(np.max(np.abs(dq - tr.dq)))
    wall, (t, q, dq) = _best(lambda: ref.run_python_control(n))
    res["python_control_us_per_step"] = wall / n * 1e6
    res["python_control_max_abs_q_difference"] = float(np.max(np.abs(q[:n] - tr.q)))
    return res


_UNCOMPILED = f"""
import json, sys
from dftc.engine import sim
from dftc.io import scenario
raw = scenario.shipped("paper_config_a").to_dict()
raw["faults"][0]["onset"] = {FAULT_AT}
raw["simulation"]["duration"] = {SHORT}
tr = sim.simulate(scenario.from_dict(raw))
json.dump({{"us": tr.wall_time_s / tr.steps * 1e6, "q": tr.q.tolist()}}, sys.stdout)
"""


def uncompiled() -> dict:
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", _UNCOMPILED], env=env, check=True, capture_output=True, text=True)
    r = json.loads(out.stdout)
    tr = sim.simulate(_short_scenario())
    return {"uncompiled_us_per_step": r["us"],
            "uncompiled_max_abs_q_difference": float(np.max(np.abs(np.array(r["q"]) - tr.q)))}


def joint_step(processes: int = 3) -> dict:
    """Best of ``processes`` processes of their own, each replaying for a window of wall time
    (benchmarks/window.py): the replay takes about 0.19 or about 0.35 µs per step with the state of
    the machine, which one process can see switch from one to the other after some seconds."""
    runs = []
    for _ in range(processes):
        out = subprocess.run([sys.executable, str(HERE / "joint_step_bench.py"), "--json"], check=True,
                             capture_output=True, text=True)
        runs.append(json.loads(out.stdout.splitlines()[-1]))
    best = min(runs, key=lambda r: r["joint_step_us_compiled"])
    return {**best, "joint_step_us_compiled_per_process": [r["joint_step_us_compiled"] for r in runs]}


def _pure_compute_ceiling(repeat: int = 7) -> float:
    """2-thread over 1-thread speedup of a prange kernel that only computes (no memory traffic):
    what this machine's two cores give at best, measured like the batch (median of pairs)."""
    import numba
    from numba import njit, prange

    @njit(parallel=True)
    def kernel(n, m):
        out = np.zeros(n)
        for b in prange(n):
            s, x = 0.0, 0.1 * b
            for _ in range(m):
                x += 1e-7
                s += np.exp(-x) * np.sin(x)
            out[b] = s
        return out

    kernel(2, 10)
    previous = numba.get_num_threads()
    ratios = []
    try:
        for _ in range(repeat):
            pair = {}
            for threads in (1, 2):
                numba.set_num_threads(threads)
                t0 = time.perf_counter()
                kernel(16, 500_000)
                pair[threads] = time.perf_counter() - t0
            ratios.append(pair[1] / pair[2])
    finally:
        numba.set_num_threads(previous)
    return float(np.median(ratios))


def batch(n_runs: int = 16, duration: float = 2.0, seconds: float = 15.0) -> dict:
    """Rounds for ``seconds`` of wall time (at least 7; benchmarks/window.py) of: the runs one by one,
    simulate_many on 1 and on 2 threads, and ``mujoco.rollout`` of as many runs on 2 threads; the
    best of each, and the medians of each round's ratios, over all rounds and over those run in the
    machine's fast state (MuJoCo's rate within 10 % of its best)."""
    import mujoco_arm
    from dftc.engine.batch import simulate_many
    from window import repeat_within
    base = scenario.shipped("paper_config_a").to_dict()
    exprs = ["8", "3*sin(20*t)", "min(20*tau, 6)", "0.5*dq", "-5", "4*cos(5*t)", "2 + sin(q)", "8*exp(-tau)"]
    scs = []
    for k in range(n_runs):
        raw = json.loads(json.dumps(base))
        raw["name"] = f"batch_{k}"
        raw["simulation"]["duration"] = duration
        raw["faults"][0].update(onset=0.5 + 0.09 * k, expression=exprs[k % len(exprs)])
        scs.append(scenario.from_dict(raw))
    singles = [sim.simulate(sc) for sc in scs]
    identical = [True]

    def round_(rollout):
        serial = sum(sim.simulate(sc).wall_time_s for sc in scs)
        walls = []
        for threads in (1, 2):
            trs = simulate_many(scs, threads=threads)
            walls.append(sum(t.wall_time_s for t in trs))
            identical[0] &= all(np.array_equal(a.signals[k], b.signals[k], equal_nan=True)   # tau_s: NaN unread
                                for a, b in zip(trs, singles) for k in a.signals)
        return serial, walls[0], walls[1], rollout()
    with mujoco_arm.rollouts(n_runs, duration, threads=2) as rollout:
        serial, one, two, mj = np.array(repeat_within(lambda: round_(rollout), seconds, at_least=7)).T
    steps = n_runs * singles[0].steps
    rate = steps / two.min()
    fast = mj >= mj.max() / 1.1          # the rounds in the machine's fast state: MuJoCo within 10 % of its best
    return {"batch_runs": n_runs, "batch_run_duration_s": duration, "batch_rounds": int(two.size),
            "batch_bit_identical_to_single_runs": bool(identical[0]),
            "batch_wall_s_1thread": float(one.min()), "batch_wall_s_2threads": float(two.min()),
            "one_by_one_wall_s": float(serial.min()),
            "batch_scenario_steps_per_s": rate,
            "batch_speedup_2cores": float(np.median(one / two)),
            "batch_speedup_2cores_fast_state": float(np.median((one / two)[fast])),
            "batch_fast_state_share": float(fast.mean()),
            "batch_speedup_2cores_best_over_best": float(one.min() / two.min()),
            "batch_speedup_over_one_by_one": float(serial.min() / two.min()),
            "machine_speedup_2cores_pure_compute": _pure_compute_ceiling(),
            "batch_over_before": rate / BATCH_BEFORE,
            "mujoco_rollout_scenario_steps_per_s": float(mj.max()), "batch_over_mujoco_rollout": rate / float(mj.max()),
            "batch_over_mujoco_rollout_paired_median": float(np.median(steps / two / mj))}


# the realism layer's cost: the same arm and time grid, ideal and with every realistic table
REALISM_DURATION = 4.0        # s per run; the faults act from half of it
REALISM_ARMS = (("config_b", "paper_config_b", None), ("config_a_chain", "paper_config_a", "config_a_chain"))
REALISM_PERIODS = (1e-4, 1e-3)
# gains that keep both runs of a pair bounded with one sample of sensor delay (the paper's diverge)
REALISM_GAINS = {"controller.regime": "practical", "controller.k2": 20.0, "controller.mu": 20.0,
                 "controller.rho2": 2.0, "controller.eta_g": 0.0}


def _realism_pair(shipped: str, model, control_period: float, duration: float = REALISM_DURATION):
    """(ideal, realistic) scenarios of one shipped arm: the same dt, control period, duration,
    gains and faults; the realistic one has preset = "realistic" with every table at its
    preset values (the written [simulation] keeps the preset's control period from applying)."""
    sc = scenario.shipped(shipped)
    changes = {"simulation.duration": duration, "simulation.control_period": control_period,
               "faults": [{**f, "onset": duration / 2} for f in sc.to_dict()["faults"]], **REALISM_GAINS}
    if model:
        changes["robot.model"] = model
    ideal = sc.replace(changes)
    real = ideal.replace("preset", "realistic")
    same = ("dt", "control_period", "duration")
    if any(ideal.simulation[k] != real.simulation[k] for k in same) or real.is_ideal() or not ideal.is_ideal():
        raise RuntimeError(f"{shipped}: the realistic twin must differ only in its realism tables")
    return ideal, real


def _paired(a, b, repeat: int) -> dict:
    """a then b back to back, ``repeat`` times: best µs per plant step of each and b / a
    (best over best, and the median of the pairs)."""
    sim.simulate(a), sim.simulate(b)                  # compiled and warm before the timed runs
    best = {"a": np.inf, "b": np.inf}
    ratios, completed = [], {}
    for _ in range(repeat):
        pair = {}
        for key, sc in (("a", a), ("b", b)):
            tr = sim.simulate(sc)
            pair[key] = tr.wall_time_s / tr.steps
            best[key] = min(best[key], pair[key])
            completed[key] = tr.completed and completed.get(key, True)
        ratios.append(pair["b"] / pair["a"])
    return {"ideal_us_per_step": best["a"] * 1e6, "realistic_us_per_step": best["b"] * 1e6,
            "realistic_over_ideal": best["b"] / best["a"],
            "realistic_over_ideal_paired_median": float(np.median(ratios)),
            "ideal_completed": completed["a"], "realistic_completed": completed["b"]}


def realism(repeat: int = 9) -> dict:
    """Per plant step, each shipped chain arm ideal and with preset = "realistic" on the same
    grid (dt, control period), interleaved; then configuration B with one table realistic at a
    time (which layer costs what)."""
    from dftc.io.realism import REALISTIC
    pairs = []
    for arm, shipped, model in REALISM_ARMS:
        for cp in REALISM_PERIODS:
            ideal, real = _realism_pair(shipped, model, cp)
            pairs.append({"arm": arm, "scenario": shipped, "dt": ideal.simulation["dt"], "control_period": cp,
                          **_paired(ideal, real, repeat)})
    ideal, _ = _realism_pair("paper_config_b", None, REALISM_PERIODS[0])
    layers = {}
    for table in ("uncertainty", "sensors", "actuators"):
        one = ideal.replace(table, dict(REALISTIC[table]))
        r = _paired(ideal, one, repeat)
        layers[table] = {"us_per_step": r["realistic_us_per_step"], "over_ideal": r["realistic_over_ideal"],
                         "over_ideal_paired_median": r["realistic_over_ideal_paired_median"],
                         "completed": r["realistic_completed"]}
    out = {"realism_run_duration_s": REALISM_DURATION, "realism_controller": dict(REALISM_GAINS),
           "realism_pairs": pairs, "realism_layers_config_b": layers}
    for p in pairs:
        if p["control_period"] == REALISM_PERIODS[0]:
            out[f"realism_over_ideal_{p['arm']}_paired_median"] = p["realistic_over_ideal_paired_median"]
            out[f"realism_over_ideal_{p['arm']}"] = p["realistic_over_ideal"]
    return out


_MEMORY = """
import json, sys
from dftc.engine import sim
from dftc.io import scenario
from dftc.analysis.metrics import run_metrics
raw = scenario.shipped("paper_config_a").to_dict()
raw["simulation"].pop("record_every", None)      # default recording (bounded)
raw["simulation"]["duration"] = float(sys.argv[1])
raw["faults"] = [f for f in raw["faults"] if f["onset"] < raw["simulation"]["duration"]]
tr = sim.simulate(scenario.from_dict(raw))
run_metrics(tr)
# VmHWM: this process's own peak (ru_maxrss would carry over the parent's peak through fork + exec)
hwm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM:"))
json.dump({"rss_mb": hwm / 1024, "samples": len(tr.t),
           "record_period": tr.record_period, "steps": tr.steps, "completed": tr.completed}, sys.stdout)
"""


# the least a process that runs any numba-compiled function holds: numpy, numba, and numba's
# runtime (its typing and target contexts, LLVM), for one trivial function loaded from a cache
_NUMBA_FLOOR = """
import json, sys, tempfile
import numpy as np
from numba import njit
sys.path.insert(0, sys.argv[1])
from floor_probe import one
one(np.ones(2))
hwm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM:"))
json.dump({"rss_mb": hwm / 1024}, sys.stdout)
"""


def _numba_floor() -> float:
    with tempfile.TemporaryDirectory() as d:
        Path(d, "floor_probe.py").write_text("from numba import njit\n\n\n@njit(cache=True)\n"
                                             "def one(x):\n    return x[0] + 1.0\n")
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(d) / "cache"))
        for _ in range(2):          # the first compiles into the cache; the second loads it, as dftc's runs do
            out = subprocess.run([sys.executable, "-c", _NUMBA_FLOOR, d], check=True, capture_output=True, text=True,
                                 env=env)
        return json.loads(out.stdout)["rss_mb"]


def sensitivity() -> dict:
    """Configuration A again with joint 1's initial angle moved by one ulp (np.nextafter): how far
    the trajectory and the commands move. The sign and saturation terms of the sliding-mode laws
    turn a rounding difference into a different chattering pattern, so runs side by side in vector
    lanes must round as single runs do (one libm call per lane) to give the same result."""
    sc = scenario.shipped("paper_config_a")
    a = sim.simulate(sc)
    q0 = [float(np.nextafter(a.q[0, 0], np.inf)), *(float(v) for v in a.q[0, 1:])]
    b = sim.simulate(sc.replace({"simulation.q0": q0, "simulation.dq0": [float(v) for v in a.dq[0]]}))
    return {"one_ulp_q0_max_abs_q_difference": float(np.max(np.abs(a.q - b.q))),
            "one_ulp_q0_median_abs_q_difference": float(np.median(np.max(np.abs(a.q - b.q), axis=1))),
            "one_ulp_q0_max_abs_u_difference": float(np.max(np.abs(a.u - b.u)))}


def memory() -> dict:
    def run(duration):
        out = subprocess.run([sys.executable, "-c", _MEMORY, str(duration)], check=True, capture_output=True, text=True)
        return json.loads(out.stdout)
    run(0.01)                     # compiles into the disk cache if the code changed; not counted
    idle, long = run(0.01), run(600.0)
    n = 2
    return {"peak_mem_600s_mb": long["rss_mb"], "peak_mem_0.01s_mb": idle["rss_mb"],
            "mem_600s_recorded_samples": long["samples"], "mem_600s_record_period_s": long["record_period"],
            "mem_600s_steps": long["steps"], "mem_600s_completed": long["completed"],
            "mem_600s_record_buffer_mb": 8 * (len(SIGNALS) * n + 1) * long["samples"] / 2**20,
            "peak_mem_numba_floor_mb": _numba_floor()}


def scaling() -> dict:
    import bench_scaling
    return bench_scaling.measure()


def first_run() -> dict:
    """``dftc run paper_config_a`` in a new process with an empty cache right after install (the
    cache ``make`` compiles at install present, as `dftc precompile --if-missing` leaves it):
    wall time of the whole command, run, fault-free twin, metrics and figures included."""
    subprocess.run([sys.executable, "-m", "dftc", "precompile", "--if-missing"], check=True, capture_output=True)
    times = []
    for _ in range(2):
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
            env = dict(os.environ, DFTC_CACHE_DIR=cache)
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "dftc", "run", "paper_config_a", "--out", out], env=env, check=True,
                           capture_output=True)
            times.append(time.perf_counter() - t0)
    return {"first_run_s": min(times)}


def reproduce_footprint() -> dict:
    """``dftc reproduce`` in a process of its own (the cache compiled): its wall time, its peak resident
    memory (the largest child's, getrusage) and the size of what it writes, by default and with
    ``--record-every 1`` (every sample kept)."""
    res = {}
    for tag, extra in (("", []), ("_every_sample", ["--record-every", "1"])):
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            code = ("import json, resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, "
                    "capture_output=True); print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
            peak = subprocess.run([sys.executable, "-c", code, sys.executable, "-m", "dftc", "reproduce", "--out", out,
                                   *extra], check=True, capture_output=True, text=True).stdout
            res[f"reproduce{tag}_s"] = time.perf_counter() - t0
            res[f"reproduce{tag}_peak_mem_mb"] = int(peak) / 1024
            res[f"reproduce{tag}_out_mb"] = sum(f.stat().st_size for f in Path(out).rglob("*") if f.is_file()) / 2**20
    return res


def compile_times() -> dict:
    """A 0.01 s run in a new process with nothing compiled (no cache, no installed cache), then
    in the next process."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        env = dict(os.environ, DFTC_CACHE_DIR=cache, DFTC_PRECOMPILED="none")
        code = ("from dftc.io import scenario; from dftc.engine import sim; "
                "sim.simulate(scenario.shipped('paper_config_a').replace({'simulation.duration': 0.01, 'faults': []}))")
        times = []
        for _ in range(2):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", code], env=env, check=True, cwd=out)
            times.append(time.perf_counter() - t0)
    return {"compile_s_first": times[0], "compile_s_cached": times[1]}


# batch_scenario_steps_per_s of the engine before the loop ran without reference counting (one
# parallel kernel over the runs), on this project's 2-core Xeon: `git show
# a6dedd9:benchmarks/results.json` (that engine's make bench); a figure of that machine only
BATCH_BEFORE = 1.215e6

GOALS = [("numpy_over_dftc_paired_median", ">=", 200.0), ("dftc_over_mujoco_euler_paired_median", "<=", 0.5),
         ("joint_step_us_compiled", "<=", 0.2), ("batch_speedup_2cores", ">=", 1.8),
         ("batch_over_before", ">=", 4.0), ("batch_over_mujoco_rollout", ">=", 3.0), ("first_run_s", "<=", 10.0),
         ("peak_mem_600s_mb", "<", 150.0), ("reproduce_peak_mem_mb", "<", 400.0), ("reproduce_out_mb", "<", 60.0),
         ("scaling_loglog_slope_n4_12", "<=", 2.0),
         ("modular_6dof_real_time_factor", ">=", 40.0),
         ("realism_over_ideal_config_b_paired_median", "<=", 1.25),
         ("realism_over_ideal_config_a_chain_paired_median", "<=", 1.25),
         ("campaign_over_simulate_many", ">=", 0.85), ("user_component_step_ratio", "<=", 1.1),
         ("registered_components_cost_ratio", "<=", 1.05), ("user_component_first_run_s", "<=", 15.0)]


def campaign() -> dict:
    """A campaign on a 2-worker LocalCluster against simulate_many on 2 threads (bench_campaign.py)."""
    from bench_campaign import campaign_bench
    return campaign_bench()


def parts() -> dict:
    """Where the loop's time goes, and its floor (benchmarks/bench_parts.py)."""
    import bench_parts
    return bench_parts.measure()


def components() -> dict:
    """User components against built-ins of similar work, in processes of their own (bench_components.py)."""
    from bench_components import components_bench
    return components_bench()


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    from dftc.io.machine import describe
    res = {"machine": describe()}
    every = (closed_loop, references, uncompiled, joint_step, parts, batch, realism, campaign, components,
             scaling, sensitivity, memory, first_run, reproduce_footprint, compile_times)
    only = next((a.split("=", 1)[1].split(",") for a in argv if a.startswith("--only=")), None)
    if only:      # these parts again, over the last results of the same machine (RESULTS.md says so)
        names = {p.__name__: p for p in every}
        if set(only) - set(names):
            print(f"--only: parts of {', '.join(names)}, got {','.join(only)}", file=sys.stderr)
            return 2
        last = json.loads((HERE / "results.json").read_text())
        if last["machine"].get("cpu") != res["machine"]["cpu"] or last["machine"]["cpus"] != res["machine"]["cpus"]:
            print("--only: results.json is of another machine; run make bench", file=sys.stderr)
            return 2
        stamp = time.strftime("%Y-%m-%d")
        res = {**last, "machine": res["machine"],
               "parts_rerun": {**last.get("parts_rerun", {}), **{k: stamp for k in only}}}
        every = tuple(names[k] for k in only)
    for part in every:
        t0 = time.perf_counter()
        res.update(part())
        print(f"{part.__name__}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    d = res["dftc_us_per_step"]
    for key in ("numpy", "python_scalar", "uncompiled", "solve_ivp", "solve_ivp_tight", "python_control"):
        res[f"{key}_over_dftc"] = res[f"{key}_us_per_step"] / d
    res["dftc_over_mujoco_euler"] = d / res["mujoco_euler_us_per_step"]
    # lanes that round as single runs do make one libm call per lane: 2 cores cannot do more
    res["batch_ceiling_libm_2cores"] = 2e9 / res["floor_libm_ns_per_step"]["paper_config_a"]
    res["goals"] = {k: {"goal": f"{op} {v:g}", "met": bool(eval_goal(res[k], op, v))} for k, op, v in GOALS
                    if k in res}         # a part an --only run over older results did not measure: no verdict
    (HERE / "results.json").write_text(json.dumps(res, indent=2) + "\n")
    (HERE / "RESULTS.md").write_text(markdown(res))
    if "--no-readme" not in argv:
        update_readme(res)
    print(markdown(res))
    return 0


def readme_block(r: dict) -> str:
    """The README's figures from this run (between its bench markers)."""
    d = r["dftc_us_per_step"]
    rows = [("dftc compiled engine", d), ("Python + numpy arrays (reference_numpy.py)", r["numpy_us_per_step"]),
            ("plain Python scalars (reference_loop.py)", r["python_scalar_us_per_step"]),
            ("scipy `solve_ivp` between samples, RK45 defaults", r["solve_ivp_us_per_step"]),
            ("python-control `input_output_response`", r["python_control_us_per_step"]),
            ("MuJoCo, same arm, Euler, PD torque, physics only", r["mujoco_euler_us_per_step"])]
    m = r["machine"]
    isa = ", ".join(m.get("instruction_sets", [])) or "not reported"
    lines = [f"Machine: {m['cpu']} ({m.get('llvm_host_cpu', '?')} to LLVM; {isa}), {m['cpus']} cores, "
             f"Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}, MuJoCo {m.get('mujoco', '?')}.", "",
             "| configuration A closed loop | µs per 1e-4 s step | × dftc |", "|---|---|---|"]
    lines += [f"| {name} | {v:.3g} | {v / d:.3g} |" for name, v in rows]
    lines += [
        "",
        f"- measured back to back (median of pairs, as the speed of this machine drifts): numpy reference / dftc "
        f"{r['numpy_over_dftc_paired_median']:.0f}, dftc / MuJoCo {r['dftc_over_mujoco_euler_paired_median']:.2f} "
        f"over {r['closed_loop_pairs']} pairs, {r['dftc_over_mujoco_euler_fast_state_paired_median']:.2f} over the "
        f"{100 * r['closed_loop_fast_state_share']:.0f} % of them run in the machine's fast state (MuJoCo's step "
        "within 10 % of its best; `dftc_over_mujoco_euler_fast_state_paired_median`), "
        + (f"{r['dftc_over_mujoco_euler_slow_state_paired_median']:.2f} over the others;"
           if r["dftc_over_mujoco_euler_slow_state_paired_median"] is not None else "none in a slow state;"),
        f"- one joint module's observer + controller step: {r['joint_step_us_compiled']:.2f} µs compiled "
        f"(`joint_step_us_compiled`, best of processes that gave "
        f"{', '.join(f'{v:.2f}' for v in r['joint_step_us_compiled_per_process'])}), {r['joint_step_us_python']:.1f} µs through `JointModule.step` "
        "(`joint_step_us_python`);",
        f"- a batch of {r['batch_runs']} runs: {r['batch_scenario_steps_per_s']:.3g} scenario-steps per second on "
        f"2 threads, {r['batch_speedup_2cores']:.2f} × the same batch on 1 thread (`batch_speedup_2cores`, median of "
        f"{r['batch_rounds']} rounds; {r['batch_speedup_2cores_fast_state']:.2f} over the "
        f"{100 * r['batch_fast_state_share']:.0f} % of them in the machine's fast state; a "
        f"compute-only kernel gains {r['machine_speedup_2cores_pure_compute']:.2f} here), bit-identical to single runs; "
        f"{r['batch_over_before']:.2f} × the {BATCH_BEFORE:.3g} of the engine before its loop ran without reference "
        f"counting (`batch_over_before`; `git show a6dedd9:benchmarks/results.json`), {r['batch_over_mujoco_rollout']:.2f} × MuJoCo's own batch stepper "
        f"`mujoco.rollout` on the same arm, runs and threads ({r['mujoco_rollout_scenario_steps_per_s']:.3g}, "
        f"`batch_over_mujoco_rollout`; {r['batch_over_mujoco_rollout_paired_median']:.2f} as the median of "
        f"{r['batch_rounds']} rounds);",
        f"- a 600 s run at dt = 1e-4 s with the default recording peaks at {r['peak_mem_600s_mb']:.0f} MiB resident "
        f"(`peak_mem_600s_mb`); the same process after a 0.01 s run holds {r['peak_mem_0.01s_mb']:.0f} MiB "
        "(Python, numpy, numba, the compiled code), and any process that runs one trivial function compiled by "
        f"numba and loaded from its cache holds {r['peak_mem_numba_floor_mb']:.0f} MiB (`peak_mem_numba_floor_mb`: "
        "numba's runtime, its typing and target contexts and LLVM);",
        "- where the time goes (`python benchmarks/bench_parts.py`): the loop takes "
        + ", ".join(f"{r['loop_over_floor'][a]:.2f} × ({a})" for a in r["loop_over_floor"])
        + " the floor its math needs (transcendental calls and fused multiply-adds, priced on this machine; "
        "`loop_over_floor`);",
        f"- runs side by side in vector lanes: configuration A with an initial angle moved by one ulp commands up to "
        f"{r['one_ulp_q0_max_abs_u_difference']:.3g} N m more or less at some sample and moves q by up to "
        f"{r['one_ulp_q0_max_abs_q_difference']:.2g} rad (median over the samples "
        f"{r['one_ulp_q0_median_abs_q_difference']:.2g}; `one_ulp_q0_*`: the sliding-mode laws' switching terms "
        "amplify any rounding difference), so lanes must round as single runs do. With the C library's exp, sin, "
        "tanh and sincos that means one call per lane, and those calls alone cost "
        f"{r['floor_libm_ns_per_step']['paper_config_a']:.0f} ns of a configuration A step here "
        f"(`floor_libm_ns_per_step`): no such batch can exceed {r['batch_ceiling_libm_2cores']:.3g} scenario-steps "
        "per second on 2 cores (`batch_ceiling_libm_2cores`). Vectorisable functions of dftc's own, used by single "
        "runs too, would lift that ceiling and change every stored result;",
        "- cost against the number of joints n (arms from modules): "
        + ", ".join(f"{n}: {v:.1f}" for n, v in r["scaling_us_per_step"].items())
        + f" µs per step; log-log slope {r['scaling_loglog_slope_n4_12']:.2f} from 4 to 12 joints; the 6-DOF "
        f"modular arm runs {r['modular_6dof_real_time_factor']:.1f}× faster than real time on one core;",
        "- the realism layer (preset = \"realistic\": model error, sensors, actuators) on the same grid costs "
        + ", ".join(f"{p['realistic_over_ideal_paired_median']:.2f} × ({p['arm']}, control period "
                    f"{p['control_period']:g} s)" for p in r["realism_pairs"])
        + " the ideal run's time per plant step (`realism_over_ideal_*`);",
        f"- a campaign of {r['campaign_runs']} runs (+ their calibration runs) on a Dask LocalCluster of 2 worker "
        f"processes: {r['campaign_steps_per_s_2workers']:.3g} scenario-steps per second, "
        f"{r['campaign_over_simulate_many']:.2f} × `simulate_many` of the same runs on 2 threads "
        f"(`campaign_over_simulate_many`); per run, measured apart, {r['campaign_overhead_ms_per_run']['worker_ms']:.1f} ms "
        f"of worker time outside the simulation and {r['campaign_overhead_ms_per_run']['client_write_ms']:.2f} ms "
        "writing the parts (the campaign's wall time less the reference's: "
        f"{r['campaign_overhead_ms_per_run']['total_ms']:.1f} ms per run, a difference of two timings); "
        f"on 2 workers the wall time grows by {r['campaign_s_per_run_marginal_2workers'] * 1e3:.0f} ms per run "
        f"(the campaign at {r['campaign_runs_double']} runs against {r['campaign_runs']}; the line through the two "
        f"sizes meets {r['campaign_s_fixed_2workers']:.2f} s at no runs), and 1 worker takes "
        f"{r['campaign_2workers_speedup']:.2f} × "
        f"as long as 2; starting the LocalCluster takes {r['campaign_cluster_start_s']:.1f} s;",
        f"- user components run through the loop's slots, each step compiled apart (engine/slots.py): "
        f"examples/super_twisting.py + disturbance_observer.py run "
        f"at {r['user_components_us_per_step']:.2f} µs per step against {r['builtin_smc_torque_sensor_us_per_step']:.2f} "
        f"for the built-in smc + torque_sensor ({r['user_component_step_ratio']:.2f} ×, `user_component_step_ratio`); "
        f"with them registered, dftc itself runs at {r['dftc_with_user_components_us_per_step']:.2f} against "
        f"{r['dftc_builtins_only_us_per_step']:.2f} µs with the built-ins alone "
        f"({r['registered_components_cost_ratio']:.2f} ×, `registered_components_cost_ratio`);",
        f"- the first run: `dftc run paper_config_a` right after `make` (which compiles the engine at install, "
        f"`dftc precompile`) takes {r['first_run_s']:.1f} s in a new process with an empty cache, the run, its "
        "fault-free twin, the metrics and the figures included (`first_run_s`);",
        f"- the edit-run loop: examples/super_twisting.py with one line added, run on paper_config_a with "
        f"`dftc --plugin FILE run`, the built-ins cached: {r['user_component_first_run_s']:.1f} s for the whole "
        "command (`user_component_first_run_s`);",
        f"- `dftc reproduce` (both paper configurations, twins, step check, figures, report): "
        f"{r['reproduce_s']:.0f} s, peak resident memory {r['reproduce_peak_mem_mb']:.0f} MiB, output "
        f"{r['reproduce_out_mb']:.0f} MiB (`reproduce_*`); with every sample kept (`--record-every 1`) "
        f"{r['reproduce_every_sample_s']:.0f} s, {r['reproduce_every_sample_peak_mem_mb']:.0f} MiB, "
        f"{r['reproduce_every_sample_out_mb']:.0f} MiB; `make bench-fresh` times `make reproduce` on a fresh clone "
        "by phase (benchmarks/fresh_reproduce.json);",
        f"- compiling: {r['compile_s_first']:.1f} s for a short run in a new process with nothing compiled "
        f"(`compile_s_first`), {r['compile_s_cached']:.1f} s in the next process (`compile_s_cached`), "
        "both process wall times with the imports.",
    ]
    return "\n".join(lines)


def update_readme(r: dict) -> None:
    path = HERE.parent / "README.md"
    text = path.read_text(encoding="utf-8")
    a, b = "<!-- bench:start -->", "<!-- bench:end -->"
    if a in text and b in text:
        head, rest = text.split(a, 1)
        _, tail = rest.split(b, 1)
        path.write_text(head + a + "\n" + readme_block(r) + "\n" + b + tail, encoding="utf-8")


def eval_goal(x, op, v):
    return {"<=": x <= v, ">=": x >= v, "<": x < v, ">": x > v}[op]


def realism_section(r: dict) -> list[str]:
    """RESULTS.md's lines on the realism layer's cost."""
    g = ", ".join(f"{k.split('.')[-1]} = {v}" for k, v in r["realism_controller"].items())
    lines = [
        "## Realism layer, per plant step", "",
        f"Each arm ideal and with `preset = \"realistic\"` (every [uncertainty], [sensors] and [actuators] "
        f"value of the preset) on the same dt and control period, the same gains ({g}: the paper's diverge "
        f"with one sample of sensor delay) and faults, {r['realism_run_duration_s']:g} s runs, interleaved, "
        "best of 9 each. The ratio is realistic / ideal: best over best, and the median of the back-to-back "
        "pairs.", "",
        "| arm | dt [s] | control period [s] | ideal µs per step | realistic µs per step | realistic / ideal "
        "(best) | realistic / ideal (paired median) | both completed |", "|---|---|---|---|---|---|---|---|"]
    for p in r["realism_pairs"]:
        done = "yes" if p["ideal_completed"] and p["realistic_completed"] else "NO"
        lines.append(f"| {p['arm']} ({p['scenario']}) | {p['dt']:g} | {p['control_period']:g} | "
                     f"{p['ideal_us_per_step']:.3f} | {p['realistic_us_per_step']:.3f} | "
                     f"{p['realistic_over_ideal']:.3f} | {p['realistic_over_ideal_paired_median']:.3f} | {done} |")
    lines += ["", "Configuration B (control period 1e-4 s) with one table at its realistic values, the others ideal:",
              "", "| realistic table | µs per step | / ideal (best) | / ideal (paired median) |", "|---|---|---|---|"]
    for name, v in r["realism_layers_config_b"].items():
        lines.append(f"| [{name}] | {v['us_per_step']:.3f} | {v['over_ideal']:.3f} | "
                     f"{v['over_ideal_paired_median']:.3f} |")
    return lines + [""]


def campaign_section(r: dict) -> list[str]:
    """RESULTS.md's lines on a campaign's throughput (benchmarks/bench_campaign.py)."""
    o = r["campaign_overhead_ms_per_run"]
    return [
        "## Campaign on Dask", "",
        f"The bench campaign of benchmarks/bench_campaign.py: {r['campaign_runs']} runs of configuration A under the "
        f"realistic preset (3 s, 1 kHz) in {r['campaign_chunks']} chunks, with their calibration runs "
        f"{r['campaign_scenarios_simulated']} scenarios and {r['campaign_plant_steps']:.3g} plant steps. The "
        "reference is one `simulate_many` call over exactly those scenarios on 2 threads; the campaign runs on a "
        "LocalCluster of 2 worker processes (1 thread each), started and warmed beforehand, and its time runs "
        "until the last part is written.", "",
        "| | wall [s] | scenario-steps per s | / reference |", "|---|---|---|---|",
        f"| simulate_many, 2 threads | {r['campaign_reference_wall_s']:.2f} | {r['campaign_reference_steps_per_s']:.3g} | 1 |",
        f"| campaign, 2 workers | {r['campaign_wall_s_2workers']:.2f} | {r['campaign_steps_per_s_2workers']:.3g} | "
        f"{r['campaign_over_simulate_many']:.3f} |",
        f"| campaign, 1 worker | {r['campaign_wall_s_1worker']:.2f} | "
        f"{r['campaign_plant_steps'] / r['campaign_wall_s_1worker']:.3g} | "
        f"{r['campaign_plant_steps'] / r['campaign_wall_s_1worker'] / r['campaign_reference_steps_per_s']:.3f} |",
        f"| campaign, 2 workers, {r['campaign_runs_double']} runs | {r['campaign_wall_s_double']:.2f} | | |", "",
        f"Per run, measured apart: {o['worker_ms']:.1f} ms of worker time building scenarios and measuring, "
        f"{o['client_write_ms']:.2f} ms of the client writing the Parquet parts; the campaign's wall time less the "
        f"reference's, per run: {o['total_ms']:.1f} ms (a difference of two timings, within their noise where it is "
        f"below the parts). Cost against size on 2 workers: "
        f"{r['campaign_s_per_run_marginal_2workers'] * 1e3:.1f} ms per additional run; the line through the two sizes "
        f"meets {r['campaign_s_fixed_2workers']:.2f} s at no runs (expanding, checking, scheduling the first "
        f"chunks, the last chunk alone, where it is above zero); starting a LocalCluster of 2 workers: "
        f"{r['campaign_cluster_start_s']:.1f} s. "
        f"Speedup of 2 workers over 1: {r['campaign_2workers_speedup']:.2f}.", ""]


def bench_parts_table(r: dict) -> str:
    import bench_parts
    return bench_parts.table(r).strip()


def markdown(r: dict) -> str:
    d = r["dftc_us_per_step"]

    def row(name, key, fmt="{:.3g}", ratio=True, err=None):
        cells = [name, fmt.format(r[key]), f"{r[key] / d:.0f}" if ratio else ""]
        cells.append(f"{r[err]:.1e}" if err else "")
        return "| " + " | ".join(cells) + " |"

    m = r["machine"]
    lines = [
        "# Benchmark results", "",
        f"Regenerate with `make bench` (benchmarks/bench_engine.py). All numbers come from one run on one "
        f"machine ({m.get('cpu', 'cpu not recorded')}, {m['cpus']} cores, "
        f"{', '.join(m.get('instruction_sets', [])) or 'instruction sets not recorded'}, Python {m['python']}, "
        f"numpy {m['numpy']}, numba {m['numba']}, llvmlite {m.get('llvmlite', '?')}, MuJoCo {m.get('mujoco', '?')}); ratios "
        "compare numbers of that run. Configuration A's closed loop (plant + 2 observers + 2 controllers), "
        "dt = control period = 1e-4 s, except where a section says otherwise."
        + (" Parts run again later on the same machine (`python benchmarks/bench_engine.py --only=PART,...`), "
           "each part's ratios within that part's own run: " + ", ".join(f"{k} ({v})" for k, v in
                                                                          r["parts_rerun"].items()) + "."
           if r.get("parts_rerun") else ""), "",
        "## Closed loop, per simulated step of 1e-4 s", "",
        "| implementation | µs per step | × dftc | max abs q difference to dftc [rad] |", "|---|---|---|---|",
        f"| dftc compiled engine (20 s run) | {d:.3f} | 1 | — |",
        row("same loop, Python + numpy arrays (reference_numpy.py)", "numpy_us_per_step", err="numpy_max_abs_q_difference"),
        row("same loop, Python + math scalars (reference_loop.py)", "python_scalar_us_per_step",
            err="python_scalar_max_abs_q_difference"),
        row("dftc's source uncompiled (NUMBA_DISABLE_JIT=1)", "uncompiled_us_per_step", err="uncompiled_max_abs_q_difference"),
        row("scipy solve_ivp between samples, RK45 defaults", "solve_ivp_us_per_step", err="solve_ivp_max_abs_q_difference"),
        row("scipy solve_ivp between samples, DOP853 rtol 1e-10", "solve_ivp_tight_us_per_step",
            err="solve_ivp_tight_max_abs_q_difference"),
        row("python-control NonlinearIOSystem, input_output_response", "python_control_us_per_step",
            err="python_control_max_abs_q_difference"),
        f"| MuJoCo, same arm, Euler, PD torque, nstep in C (physics only) | {r['mujoco_euler_us_per_step']:.3f} | "
        f"{r['mujoco_euler_us_per_step'] / d:.2f} | M: {r['mujoco_mass_matrix_rel_difference']:.0e} rel., "
        f"bias: {r['mujoco_bias_rel_difference']:.0e} rel. |",
        "", f"The slow loops ran {r['short_run_steps']} steps (0.05 s, fault at 0.02 s); the difference column "
        "compares their trajectories with the engine's over that run. For MuJoCo it compares the model's mass "
        "matrix and bias forces with dftc's closed form at 50 random states.", "",
        f"dftc runs configuration A {r['dftc_real_time_factor']:.0f}× faster than real time.", "",
        "## One joint module, per observer + controller step", "",
        "| | µs per step |", "|---|---|",
        f"| compiled, inside one numba loop (`joint_step`) | {r['joint_step_us_compiled']:.3f} |",
        f"| through the Python API (`JointModule.step`) | {r['joint_step_us_python']:.2f} |", "",
        f"Replaying joint 1's recorded local signals ({r['replayed_samples']} samples) reproduces its recorded "
        f"torque to {r['max_abs_u_difference_compiled']:.1e} N m (compiled) and "
        f"{r['max_abs_u_difference_python']:.1e} N m (Python API).", "",
        "## Batch", "",
        f"{r['batch_runs']} runs of {r['batch_run_duration_s']:g} s with different faults "
        f"(bit-identical to single runs: {'yes' if r['batch_bit_identical_to_single_runs'] else 'NO'}).", "",
        "| | wall [s] |", "|---|---|",
        f"| one by one (`sim.simulate`) | {r['one_by_one_wall_s']:.3f} |",
        f"| `simulate_many`, 1 thread | {r['batch_wall_s_1thread']:.3f} |",
        f"| `simulate_many`, 2 threads | {r['batch_wall_s_2threads']:.3f} |", "",
        f"{r['batch_scenario_steps_per_s']:.3g} scenario-steps per second on 2 threads; speedup 2 threads over 1 "
        f"(`batch_speedup_2cores`, median of the back-to-back pairs): {r['batch_speedup_2cores']:.2f} "
        f"(best over best: {r['batch_speedup_2cores_best_over_best']:.2f}; in the machine's fast state: "
        f"{r['batch_speedup_2cores_fast_state']:.2f}); over one by one: "
        f"{r['batch_speedup_over_one_by_one']:.2f}. For scale, a kernel that only computes (no memory traffic) "
        f"gains {r['machine_speedup_2cores_pure_compute']:.2f} from the second core on this machine, measured the "
        "same way.", "",
        f"Against the engine before its loop ran without reference counting ({BATCH_BEFORE:.3g} scenario-steps per "
        f"second on this project's machine, `git show a6dedd9:benchmarks/results.json`): {r['batch_over_before']:.2f} ×. MuJoCo's own multi-threaded batch stepper "
        f"(`mujoco.rollout`, Euler, the same arm, runs and threads, every state kept): "
        f"{r['mujoco_rollout_scenario_steps_per_s']:.3g} scenario-steps per second; dftc / MuJoCo "
        f"{r['batch_over_mujoco_rollout']:.2f}.", "",
        *realism_section(r),
        "## Where the time goes", "",
        "Each part of the loop timed alone (benchmarks/bench_parts.py), compiled as the loop is and weighted by "
        "its calls per plant step, against a floor counted from the math: the transcendental calls and fused "
        "multiply-adds each part needs, priced on this machine.", "",
        bench_parts_table(r), "",
        "## Cost against the number of joints", "",
        "Arms of n joints assembled from modules (benchmarks/bench_scaling.py), the paper's controller on every "
        "joint, 1 s simulated, best of 3:", "",
        "| joints | " + " | ".join(r["scaling_us_per_step"]) + " |",
        "|---|" + "---|" * len(r["scaling_us_per_step"]),
        "| µs per step | " + " | ".join(f"{v:.2f}" for v in r["scaling_us_per_step"].values()) + " |", "",
        f"Log-log slope from 4 to 12 joints: {r['scaling_loglog_slope_n4_12']:.2f} (2 would be n²). The shipped "
        f"6-DOF modular arm (modular_6dof, 10 s) runs {r['modular_6dof_real_time_factor']:.1f}× faster than real "
        "time on one core (best of its runs over 10 s of wall time).", "",
        *campaign_section(r),
        "## Memory and first-run cost", "",
        "| | value |", "|---|---|",
        f"| peak resident memory, 600 s run at dt = 1e-4, default recording [MiB] | {r['peak_mem_600s_mb']:.0f} |",
        f"| the same process with a 0.01 s run (interpreter, numpy, numba, compiled code) [MiB] | {r['peak_mem_0.01s_mb']:.0f} |",
        f"| 600 s run: recorded samples / record period | {r['mem_600s_recorded_samples']} / {r['mem_600s_record_period_s']:g} s |",
        f"| 600 s run: record buffer, 8 ({len(SIGNALS)} n + 1) N bytes [MiB] | {r['mem_600s_record_buffer_mb']:.1f} |",
        f"| any process running one trivial numba function from its cache (`peak_mem_numba_floor_mb`) [MiB] | "
        f"{r['peak_mem_numba_floor_mb']:.0f} |",
        f"| `dftc run paper_config_a` after `make`, new process, empty cache (`first_run_s`) [s] | {r['first_run_s']:.1f} |",
        f"| first process, nothing compiled (`compile_s_first`) [s] | {r['compile_s_first']:.1f} |",
        f"| next process, cache filled (`compile_s_cached`) [s] | {r['compile_s_cached']:.1f} |", "",
        "## Goals", "",
        "The ratios are medians of back-to-back pairs (numpy reference then a dftc run; dftc then MuJoCo; "
        "1 then 2 threads): this machine's speed drifts by tens of percent within seconds, and a pair "
        "measured back to back sees the same drift.", "",
        "| quantity | value | goal | met |", "|---|---|---|---|",
    ]
    for k, g in r["goals"].items():
        lines.append(f"| {k} | {r[k]:.3g} | {g['goal']} | {'yes' if g['met'] else 'no'} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
