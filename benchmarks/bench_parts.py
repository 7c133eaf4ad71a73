"""Where the compiled closed loop's time goes, and how far it is from the floor (``make bench``).

For three arms (configuration A: the closed-form 2-link arm; configuration B: a 4-joint serial
chain; the shipped 6-DOF modular arm, ``modular_6dof``), each run 3 s with its faults from 0.5 s
at dt = control period = 1e-4 s:

* each part of the loop is timed inside its own numba loop over the states of a recorded run of
  that scenario, compiled with run_loop's options and called on borrowed inputs as run_loop is,
  in ns per call: one plant RK4 stage (``accelerations``, friction included), the friction alone,
  the fault torques (after onset), the references, recording, the loop's own RK4 combinations,
  copies and checks, the sensors (hardware.sense with the realistic preset's rows, all three
  sensors read; not in these ideal loops), and per joint module its RBF bases, its local model
  f_i, each observer and its controller (the component steps called as the generated dispatch
  calls them) and ``joint_step`` whole. A module's parts are timed cumulatively (RBF; + f_i;
  + observer; + controller) and taken by difference; the module's rest is ``joint_step`` less them;
* the whole loop per plant step (``sim.simulate``, wall / steps) against the sum of the parts,
  each weighted by its calls per plant step (4 RK4 stages; the modules and the references once
  per control period; recording once per record period). ``repeat`` rounds, each timing every
  part and one run, the best of each kept;
* the floor: per part, the transcendental calls and the flops its math needs (each count derived
  in a comment of parts_floor.py), at this machine's cost of each: every function timed in a numba
  loop of independent calls over the arguments the parts give it in that arm's run (gathered from
  the parts run in pure Python), a flop as a fused multiply-add of a dependency-free loop, a part
  needing at least max(multiplies, adds) of them. The transcendental counts are checked against
  the calls each timed part makes, run in pure Python with numpy and math counted
  (``mismatches``, parts_calls.py; tests/test_bench_parts.py).

Here: the timing of the parts and of the loop (``time_parts``), their sum and floor per arm
(``summarise``), ``measure()``, ``table()`` and the command line. The pieces: parts_floor.py (the
analytic counts, ``floor_ns``), parts_kernels.py (the timed numba loops, ``compiled``), parts_cases.py
(an arm's parts, ``Case``), parts_calls.py (the calls counted in pure Python), parts_ops.py (this
machine's cost of each operation).

``python benchmarks/bench_parts.py`` prints the tables, ``--json`` the dict of ``measure()``.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter

import numpy as np

from dftc.engine import sim
from dftc.io.machine import cpu_name
from dftc.robot.plant import CLOSED_FORM_2LINK
from parts_calls import mismatches, pure_calls, subsample
from parts_cases import DURATION, ONSET, Case, arm_scenario, signals_of
from parts_floor import PRICED, _times, floor_ns, libm_ns
from parts_ops import TARGET_S, _best, op_costs

ARMS = ("paper_config_a", "paper_config_b", "modular_6dof")


# ---------------------------------------------------------------------------------------------
# Timing, summing up, the floor.
# ---------------------------------------------------------------------------------------------

def time_parts(case: Case, sc, repeat: int = 5) -> tuple[dict, float]:
    """(ns per call of every part over all its samples, the loop's ns per plant step): ``repeat``
    rounds, each timing every part once (a call of about TARGET_S) and one run of ``sc``, the best
    of each kept; interleaved, so that the machine's drift reaches all alike."""
    passes = []
    for part in case.parts:
        part.run(part.samples, 1)                     # compiles, or loads from the disk cache
        passes.append(max(1, round(TARGET_S / max(_best(lambda: part.run(part.samples, 1), 1), 1e-6))))
    best = [math.inf] * len(case.parts)
    loop = math.inf
    for _ in range(repeat):
        tr = sim.simulate(sc)
        loop = min(loop, tr.wall_time_s / tr.steps)
        for j, part in enumerate(case.parts):
            args = part.args(part.samples, passes[j])     # fresh module states each time
            t0 = time.perf_counter()
            part.loop[1](args)
            best[j] = min(best[j], time.perf_counter() - t0)
    ns = {(p.name, p.joint): best[j] / (passes[j] * p.samples) * 1e9 for j, p in enumerate(case.parts)}
    return ns, loop * 1e9


SUMMED = ("plant_stage", "faults", "references", "joint_step", "recording", "integrator")   # the loop's parts


def summarise(case: Case, ns: dict, loop_ns: float, ops: dict) -> dict:
    """The parts of one arm: ``ns`` maps (part name, joint) to ns per call (time_parts)."""
    n, ce = case.b.plant.n, case.b.ctrl_every
    per_joint, counts_joint = {}, {}
    for i in range(n):
        k2 = ns["local_model+", i]
        obs = {f"observer_{o}": ns[f"observer_{o}+", i] - k2 for o in case.observers}
        ctrl = {f"controller_{case.controller}": ns[f"controller_{case.controller}+", i] - k2}
        row = {"rbf": ns["rbf", i], "local_model": k2 - ns["rbf", i], **obs, **ctrl,
               "module_rest": ns["joint_step", i] - k2 - sum(obs.values()) - sum(ctrl.values()),
               "joint_step": ns["joint_step", i]}
        for name, v in row.items():
            per_joint.setdefault(name, []).append(v)
        c = {p.name: p.counts for p in case.parts if p.joint == i}
        cum = {f"observer_{o}": c[f"observer_{o}+"] for o in case.observers}
        cum[f"controller_{case.controller}"] = c[f"controller_{case.controller}+"]
        row_c = {"rbf": c["rbf"], "local_model": c["local_model+"] - c["rbf"],
                 **{k: None if v is None else v - c["local_model+"] for k, v in cum.items()},
                 "module_rest": None if c["joint_step"] is None else Counter(), "joint_step": c["joint_step"]}
        for name, v in row_c.items():
            counts_joint.setdefault(name, []).append(v)
    arm = {p.name: ns[p.name, None] for p in case.parts if p.joint is None}
    arm["rigid_body"] = arm["plant_stage"] - arm["friction"]
    counts = {p.name: p.counts for p in case.parts if p.joint is None}
    counts["rigid_body"] = counts["plant_stage"] - counts["friction"]
    calls = {"plant_stage": 4.0, "friction": 4.0, "rigid_body": 4.0, "faults": 4.0 * case.fault_fraction,
             "references": 1.0 / ce, "recording": 1.0 / (ce * case.record_every), "integrator": 1.0,
             "sensors_realistic": 1.0 / ce}
    per_call = {**arm, **{k: float(np.mean(v)) for k, v in per_joint.items()}}
    per_step = {k: v * calls[k] for k, v in arm.items()}
    per_step.update({k: sum(v) / ce for k, v in per_joint.items()})
    calls.update({k: n / ce for k in per_joint})
    floor_call, floor_step, counts_step, libm_step = {}, {}, {}, {}
    for k, c in counts.items():
        floor_call[k] = floor_ns(c, ops)
        floor_step[k] = None if c is None else floor_call[k] * calls[k]
        libm_step[k] = None if c is None else libm_ns(c, ops) * calls[k]
        counts_step[k] = None if c is None else dict(_times(c, calls[k]))
    for k, cs in counts_joint.items():
        fs = [floor_ns(c, ops) for c in cs]
        floor_call[k] = None if None in fs else float(np.mean(fs))
        floor_step[k] = None if None in fs else sum(fs) / ce
        libm_step[k] = None if None in fs else sum(libm_ns(c, ops) for c in cs) / ce
        counts_step[k] = None if None in cs else dict(_times(sum(cs, Counter()), 1.0 / ce))
    total = sum(per_step[k] for k in SUMMED if k in per_step)
    floor = None if any(floor_step.get(k, 0.0) is None for k in SUMMED) else sum(
        floor_step[k] for k in SUMMED if k in floor_step)
    libm = None if floor is None else sum(libm_step[k] for k in SUMMED if k in libm_step)
    order = ["plant_stage", "friction", "rigid_body", "faults", "references", "rbf", "local_model",
             *[f"observer_{o}" for o in case.observers], f"controller_{case.controller}", "module_rest",
             "joint_step", "recording", "integrator", "sensors_realistic"]
    order = [k for k in order if k in per_call]
    return {"ns_per_call": {k: per_call[k] for k in order}, "per_joint": per_joint,
            "calls_per_step": {k: calls[k] for k in order}, "ns_per_step": {k: per_step[k] for k in order},
            "share_of_step": {k: per_step[k] / loop_ns for k in order},
            "floor_ns_per_call": {k: floor_call[k] for k in order},
            "floor_ns_per_step_parts": {k: floor_step[k] for k in order},
            "floor_counts_per_step": {k: counts_step[k] for k in order},
            "loop_ns_per_step": loop_ns, "sum_of_parts_ns_per_step": total,
            "in_context_ns_per_step": loop_ns - total, "floor_ns_per_step": floor,
            "floor_libm_ns_per_step": libm,
            "loop_over_floor": None if floor is None else loop_ns / floor}


KEYS = {"ns_per_call": "parts", "per_joint": "parts_per_joint", "calls_per_step": "parts_calls_per_step",
        "ns_per_step": "parts_ns_per_step", "share_of_step": "parts_share_of_step"}   # else the same name


def measure(repeat: int = 5, arms=ARMS, duration: float = DURATION, pool_samples: int = 300) -> dict:
    """Every arm's parts, the loop, the floor and this machine's costs, for results.json."""
    import numba
    cases = []
    for name in arms:
        sc = arm_scenario(name, duration)
        tr = sim.simulate(sc.replace("simulation.record_every", 1))      # the inputs; compiles the loop
        if not tr.completed:
            raise RuntimeError(f"{name}: {tr.message}")
        cases.append((sc, Case.of(sc, signals_of(tr))))
    answer = pure_calls([(sc.name, duration, subsample(c.sig, pool_samples), 2) for sc, c in cases])
    generic, ops = op_costs(repeat, {a["arm"]: a["pools"] for a in answer})
    per_arm, info = {}, {}
    for sc, case in cases:
        ns, loop_ns = time_parts(case, sc, repeat)
        per_arm[sc.name] = summarise(case, ns, loop_ns, ops[sc.name])
        info[sc.name] = {"joints": case.b.plant.n, "dt": sc.simulation["dt"],
                         "plant": "closed form" if case.b.plant.kind == CLOSED_FORM_2LINK else "serial chain (ABA)",
                         "control_period": sc.simulation["control_period"], "record_every": case.record_every,
                         "fault_fraction": case.fault_fraction, "duration_s": duration, "onset_s": ONSET}
    bad = mismatches(answer)
    out = {KEYS.get(k, k): {a: r[k] for a, r in per_arm.items()} for k in next(iter(per_arm.values()))}
    out.update({"parts_arms": info, "op_ns": ops, "op_ns_generic": generic, "floor_counts_verified": not bad,
                "floor_count_mismatches": bad,
                "parts_machine": {"cpu": cpu_name(), "python": sys.version.split()[0], "numpy": np.__version__,
                                  "numba": numba.__version__}})
    return out


LABELS = {"plant_stage": "plant RK4 stage (`accelerations`)", "friction": "· of which friction",
          "rigid_body": "· of which rigid-body dynamics (by difference)", "faults": "fault torques, after onset",
          "references": "references q_d, dq_d, ddq_d", "rbf": "module: RBF bases f, g",
          "local_model": "module: local model f_i (by difference)",
          "module_rest": "module: rest of `joint_step` (by difference)", "joint_step": "module: `joint_step` whole",
          "recording": "recording (`_record`)", "integrator": "RK4 combinations, copies and checks (the loop's own)",
          "sensors_realistic": "sensors, realistic preset (not in this ideal loop)"}
SUBPARTS = ("friction", "rigid_body", "rbf", "local_model", "module_rest")     # inside a row of the sum


def _label(k: str) -> str:
    if k.startswith("observer_"):
        return f"module: observer `{k[9:]}` (by difference)"
    if k.startswith("controller_"):
        return f"module: controller `{k[11:]}` (by difference)"
    return LABELS[k]


def _counts_text(c: dict | None) -> str:
    if c is None:
        return "—"
    trans = ", ".join(f"{c[t]:.3g} {t}" for t in PRICED if c.get(t))
    flops = f"{max(c.get('mul', 0), c.get('add', 0)):.4g} fma" + (f", {c['div']:.3g} div" if c.get("div") else "")
    return f"{trans}; {flops}" if trans else flops


def _f(v, fmt=".3g") -> str:
    return "—" if v is None else format(v, fmt)


def table(r: dict) -> str:
    """The markdown of ``measure()``'s result."""
    m = r["parts_machine"]
    lines = [f"Machine: {m['cpu']}, Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}.", "",
             "| arm | loop ns per step | sum of the parts | in context (loop − parts) | floor ns per step | "
             "of which transcendental calls | loop / floor |", "|---|---|---|---|---|---|---|"]
    for a in r["parts"]:
        lines.append(f"| {a} | {r['loop_ns_per_step'][a]:.0f} | {r['sum_of_parts_ns_per_step'][a]:.0f} | "
                     f"{r['in_context_ns_per_step'][a]:.0f} | {_f(r['floor_ns_per_step'][a], '.0f')} | "
                     f"{_f(r['floor_libm_ns_per_step'][a], '.0f')} | {_f(r['loop_over_floor'][a], '.2f')} |")
    for a, info in r["parts_arms"].items():
        loop = r["loop_ns_per_step"][a]
        lines += ["", f"### {a}: {info['joints']} joints, {info['plant']}, {loop:.0f} ns per plant step", "",
                  "| part | ns per call | calls per step | ns per step | share | floor ns per call | × floor | "
                  "floor per step: counts |", "|---|---|---|---|---|---|---|---|"]
        for k, v in r["parts"][a].items():
            fc = r["floor_ns_per_call"][a][k]
            lines.append(f"| {_label(k)} | {v:.1f} | {r['parts_calls_per_step'][a][k]:.3g} | "
                         f"{r['parts_ns_per_step'][a][k]:.1f} | {100 * r['parts_share_of_step'][a][k]:.1f} % | "
                         f"{_f(fc, '.1f')} | {_f(None if not fc else v / fc, '.2f')} | "
                         f"{_counts_text(r['floor_counts_per_step'][a][k])} |")
        rest = r["in_context_ns_per_step"][a]
        lines.append(f"| in context: the loop's time beyond its parts timed alone | | | {rest:.1f} | "
                     f"{100 * rest / loop:.1f} % | | | |")
        lines.append(f"| whole loop ({info['duration_s']:g} s run, best of the rounds) | | | {loop:.1f} | 100 % "
                     "| | | |")
    ops = r["op_ns"]
    names = [k for k in (*PRICED, "div", "fma") if any(k in o for o in ops.values())]
    lines += ["", "| ns per call | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    lines += [f"| {a} | " + " | ".join(f"{o[k]:.2f}" for k in names) + " |" for a, o in ops.items()]
    lines.append("| fixed ranges | " + " | ".join(f"{r['op_ns_generic'][k]:.2f}" for k in names) + " |")
    lines += ["", "Calls per step: 4 RK4 stages (the faults' share: the steps after onset), the modules and the "
              "references once per control period, recording once per record period; module parts summed over "
              "the joints, their ns per call the mean of the joints; rows marked · or by difference are inside "
              "the row above them or inside `joint_step`, not added again. The sum of the parts: the stage, "
              "faults, references, `joint_step`, recording and the loop's own RK4 work. The floor: the "
              "transcendental calls and the max(multiplies, adds) fused multiply-adds the math of each part "
              "needs (a sine and cosine of one argument one sincos call), each function priced over the "
              "arguments it gets in that arm's run (last table; fixed ranges where it gets none, and the "
              "Philox rounds of the sensors' noise not counted); transcendental counts checked against the "
              "calls of the timed code: "
              + ("yes." if r["floor_counts_verified"] else "NO: " + "; ".join(r["floor_count_mismatches"]))]
    return "\n".join(lines) + "\n"


class _Parser(argparse.ArgumentParser):
    def error(self, message):            # one line, exit 2
        self.exit(2, f"bench_parts: error: {message}\n")


def main(argv=None) -> int:
    ap = _Parser(description="Per-part cost of dftc's compiled loop and its floor.")
    ap.add_argument("--json", action="store_true", help="print measure()'s dict as JSON")
    ap.add_argument("--repeat", type=int, default=5, help="timing rounds, the best of each part kept (default 5)")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error(f"--repeat: must be a whole number of at least 1, got {args.repeat}")
    r = measure(repeat=args.repeat)
    print(json.dumps(r, indent=2) if args.json else table(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
