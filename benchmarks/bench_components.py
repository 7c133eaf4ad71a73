"""User components in the compiled loop, against built-ins of similar work (``make bench``).

Run in a process of its own (registering components gives that process its own compiled loop):
configuration A, 20 s at dt = control period = 1e-4 s, no fault, best of ``repeat``, interleaved:

* super_twisting + disturbance_observer (examples/) against smc + torque_sensor: a sliding-mode
  law on the local model with one state, and a one-state observer that runs beside the DSMO, in
  each pair;
* dftc + local (the paper's scheme) in this process, where the loop also serves the three user
  components, against the same in a process with the built-ins alone: what the extra dispatch
  branches cost the built-ins.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parent / "examples"
PLUGINS = ("super_twisting.py", "disturbance_observer.py", "dead_zone.py")


def _us_per_step(pairs, repeat: int, plugins: bool) -> list[float]:
    import dftc
    from dftc.components import registry
    if plugins:
        for f in PLUGINS:
            registry.load_plugin(str(EXAMPLES / f))
    base = dftc.load("paper_config_a").replace({"faults": []})
    scs = [base.replace({"controller.kind": c, "observer.level": o}) for c, o in pairs]
    for sc in scs:
        dftc.simulate(sc.replace("simulation.duration", 0.01))      # compile or load outside the timing
    best = [float("inf")] * len(scs)
    for _ in range(repeat):
        for k, sc in enumerate(scs):
            tr = dftc.simulate(sc)
            best[k] = min(best[k], tr.wall_time_s / tr.steps * 1e6)
    return best


def _child(args: list[str]) -> None:
    pairs = [tuple(p.split("+")) for p in args[2:]]
    print(json.dumps(_us_per_step(pairs, int(args[0]), args[1] == "plugins")))


def _run(pairs, repeat: int, plugins: bool) -> list[float]:
    out = subprocess.run([sys.executable, __file__, str(repeat), "plugins" if plugins else "builtins",
                          *("+".join(p) for p in pairs)], capture_output=True, text=True, check=True, timeout=1800)
    return json.loads(out.stdout.strip().splitlines()[-1])


def components_bench(repeat: int = 7) -> dict:
    user, builtin, dftc_with = _run([("super_twisting", "disturbance_observer"), ("smc", "torque_sensor"),
                                     ("dftc", "local")], repeat, True)
    dftc_alone, = _run([("dftc", "local")], repeat, False)
    return {"user_components_us_per_step": user, "builtin_smc_torque_sensor_us_per_step": builtin,
            "user_component_step_ratio": user / builtin,
            "dftc_with_user_components_us_per_step": dftc_with, "dftc_builtins_only_us_per_step": dftc_alone,
            "registered_components_cost_ratio": dftc_with / dftc_alone}


if __name__ == "__main__":
    _child(sys.argv[1:])
