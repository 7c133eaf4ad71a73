"""User components in the compiled loop, against built-ins of similar work (``make bench``).

Run in a process of its own (the loop calls user components through its slots, engine/slots.py):
configuration A, 20 s at dt = control period = 1e-4 s, no fault, best of ``repeat``, interleaved:

* super_twisting + disturbance_observer (examples/) against smc + torque_sensor: a sliding-mode
  law on the local model with one state, and a one-state observer that runs beside the DSMO, in
  each pair;
* dftc + local (the paper's scheme) in this process, where the loop also serves the three user
  components, against the same in a process with the built-ins alone: what the slots cost the
  built-ins.

``user_component_first_run_s``: the edit-run loop. examples/super_twisting.py with one line added
(a new source, so nothing of it is cached) run on paper_config_a with ``dftc --plugin FILE run``
in a new process, the built-ins' cache present: the wall time of the whole command (run, twin,
metrics, figures), best of two edits.
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
import uuid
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
            "registered_components_cost_ratio": dftc_with / dftc_alone, **user_component_first_run()}


def _user_scenario(folder: Path) -> Path:
    """paper_config_a with the super_twisting controller, as a scenario file."""
    import dftc
    from dftc.components import registry
    from dftc.io.toml_out import dumps
    with registry.isolated():
        registry.load_plugin(str(EXAMPLES / "super_twisting.py"))
        sc = dftc.load("paper_config_a").replace({"controller.kind": "super_twisting"})
        path = folder / "user.toml"
        path.write_text(dumps(sc.given), encoding="utf-8")
    return path


def user_component_first_run(edits: int = 2) -> dict:
    """``user_component_first_run_s`` (module docstring)."""
    times = []
    subprocess.run([sys.executable, "-m", "dftc", "run", "paper_config_a", "--out", tempfile.mkdtemp()],
                   check=True, capture_output=True)                  # the built-ins cached, as after any run
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        scenario = _user_scenario(tmp)
        for k in range(edits):
            plugin = tmp / f"super_twisting_{k}.py"
            plugin.write_text((EXAMPLES / "super_twisting.py").read_text(encoding="utf-8")
                              + f"\nEDIT = {uuid.uuid4().int % 10 ** 9}    # an edit: a source numba has not seen\n",
                              encoding="utf-8")
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "dftc", "--plugin", str(plugin), "run", str(scenario),
                            "--out", str(tmp / f"out{k}")], check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
    return {"user_component_first_run_s": min(times), "user_component_first_run_s_each": times}


if __name__ == "__main__":
    _child(sys.argv[1:])
