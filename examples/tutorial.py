"""dftc from Python, from a shipped scenario to your own controller next to the paper's.

Run it with ``python examples/tutorial.py [OUT_DIR]`` (default out/tutorial); the tests run it too.
Each step prints what it measured.
"""
import sys
from pathlib import Path

import dftc

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/tutorial")

# 1. A scenario: a shipped name, a TOML file or a dict. It is read-only; replace() returns a
#    changed copy, checked again like a file.
sc = dftc.load("paper_config_a")
sc = sc.replace({"simulation.duration": 4.0,
                 "faults": [{"joint": 1, "onset": 2.0, "kind": "bias", "value": 10.0}]})
print(f"{sc.name}: {sc.n_joints} joints, controller {sc.controller['kind']}, observer {sc.observer['level']}")

# 2. Simulate: the Trace holds every recorded signal, and how the run ended.
trace = dftc.simulate(sc)
print(f"simulated {trace.t[-1]:.2f} s in {trace.wall_time_s:.3f} s, completed: {trace.completed}")

# 3. Metrics: per joint, tracking before and after the fault, the fault estimate's error, ...
metrics = dftc.metrics(trace)
for j in metrics["joints"]:
    print(f"joint {j['joint']}: tracking RMSE before {j['tracking_rmse_pre']:.2e} rad, "
          f"after {j['tracking_rmse_post']:.2e} rad")

# 4. Figures.
for path in dftc.plot(trace, out / "paper_config_a"):
    print(f"figure: {path}")

# 5. Your own components: examples/ declares a controller, an observer and a fault. A plugin file
#    registers what its COMPONENTS lists (from your own code: dftc.register(component)); a scenario
#    then selects them by name, their parameters checked like the built-ins'.
here = Path(__file__).resolve().parent
for name in ("super_twisting", "disturbance_observer", "dead_zone"):
    dftc.load_plugin(str(here / f"{name}.py"))
mine = sc.replace({"name": "super_twisting", "controller.kind": "super_twisting",
                   "components.super_twisting.alpha": 40.0, "observer.level": "disturbance_observer"})
for tr in dftc.simulate_many([sc, mine]):
    worst = max(j["tracking_rmse_post"] for j in dftc.metrics(tr)["joints"])
    print(f"{tr.scenario}: worst tracking RMSE after the fault {worst:.2e} rad")
