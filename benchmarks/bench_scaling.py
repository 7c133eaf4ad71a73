"""Cost of the compiled closed loop against the number of joints (n = 2 ... 12), for `make bench`.

Each arm is assembled from modules (yaw, then pitch and roll joints alternating, links getting
lighter outwards) and runs the paper's controller on every joint with a fault on a middle joint,
dt = control period = 1e-4 s, 1 s simulated, best of 3. The log-log slope of µs per step against
n says how the cost grows; the shipped 6-DOF modular arm gives the real-time factor, best of its
runs over 10 s of wall time (benchmarks/window.py).
"""
from __future__ import annotations

import numpy as np

from dftc.io import scenario
from dftc.engine import sim
from window import repeat_within

AXES = ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0])


def arm(n: int, duration: float = 1.0) -> scenario.Scenario:
    modules = []
    for i in range(n):
        axis = [0.0, 0.0, 1.0] if i == 0 else AXES[(i - 1) % 2]
        mass = max(0.4, 3.0 * 0.8 ** i)
        length = 0.3 if i < 3 else 0.12
        modules.append({"kind": "joint", "axis": axis, "rotor_inertia": 1e-5, "gear_ratio": 60.0,
                        "friction": {"viscous": 1.0, "coulomb": 1.0}})
        modules.append({"kind": "link", "offset": [length, 0.0, 0.0] if i else [0.0, 0.0, 0.25], "mass": mass,
                        "com": [0.5 * length, 0.0, 0.0] if i else [0.0, 0.0, 0.12],
                        "inertia": [0.002 * mass, 0.01 * mass, 0.01 * mass]})
    raw = {
        "name": f"scaling_{n}dof",
        "robot": {"modules": modules, "gravity": [0.0, 0.0, -9.81]},
        "trajectory": [{"cos": [[0.2, 1.0 + 0.3 * i]], "sin": [[0.1, 2.0]]} for i in range(n)],
        "faults": [{"joint": (n + 1) // 2, "onset": 0.5, "expression": "5 + 3*sin(2*t)"}],
        "simulation": {"dt": 1e-4, "duration": duration, "control_period": 1e-4},
    }
    return scenario.from_dict(raw)


def measure(ns=(2, 3, 4, 6, 8, 10, 12), repeat: int = 3) -> dict:
    us = {}
    for n in ns:
        sc = arm(n)
        best = np.inf
        for _ in range(repeat):
            tr = sim.simulate(sc)
            if not tr.completed:
                raise RuntimeError(f"{sc.name}: {tr.message}")
            best = min(best, tr.wall_time_s / tr.steps)
        us[n] = best * 1e6
    big = [n for n in ns if n >= 4]
    slope = float(np.polyfit(np.log(big), np.log([us[n] for n in big]), 1)[0])
    six = scenario.shipped("modular_6dof")
    best6 = min(repeat_within(lambda: sim.simulate(six).wall_time_s / six.simulation["duration"], 10.0, repeat))
    return {"scaling_us_per_step": {str(n): v for n, v in us.items()}, "scaling_loglog_slope_n4_12": slope,
            "modular_6dof_real_time_factor": 1.0 / best6}


if __name__ == "__main__":
    print(measure())
