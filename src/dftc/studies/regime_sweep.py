"""Why the practical regime's gains: DFTC at the torque-sensor level with the printed gains, the
chosen preset (regimes.PRACTICAL) and presets around it, with and without fault compensation.

For each preset and paper configuration: the faulty joint's tracking_max_transient with
compensation over without it (what compensation buys), its torque_tv (chatter), and the worst
healthy joint's tracking_rmse_post (what the lower gains cost the joints the fault does not touch).
"""
from __future__ import annotations

from dftc.engine.batch import simulate_many
from dftc.studies.compare import transient
from dftc.analysis.metrics import joint_metrics
from dftc.studies.regimes import PRACTICAL, variant
from dftc.io.scenario import PAPER, shipped

# (label, changes to the practical preset; None: the paper regime, the scenario's printed gains)
PRESETS = (
    ("printed gains (paper regime)", None),
    ("practical (chosen)", {}),
    ("practical, mu = 20", {"mu": 20.0}),
    ("practical, mu = 50", {"mu": 50.0}),
    ("practical, mu = 200", {"mu": 200.0}),
    ("practical, rho2 = 2", {"rho2": 2.0}),
    ("practical, rho2 = 20", {"rho2": 20.0}),
    ("practical, boundary_layer = 0.01", {"boundary_layer": 0.01}),
)


def _scenario(name: str, changes: dict | None, controller: str):
    sc = variant(shipped(name), controller, "paper" if changes is None else "practical", "torque_sensor")
    if not changes:
        return sc
    tag = "_".join(f"{k}{v:g}".replace(".", "p") for k, v in changes.items())
    return sc.replace({**{f"controller.{k}": v for k, v in changes.items()}, "name": f"{sc.name}__{tag}"})


def sweep(threads: int | None = None, names=PAPER, log=None) -> list[dict]:
    """One row per preset and scenario (see the module docstring)."""
    rows = []
    for name in names:
        if log:
            log(f"regime sweep on {name} ({len(PRESETS)} presets) ...")
        for label, changes in PRESETS:      # one pair at a time: only its rows are kept
            runs = [_scenario(name, changes, c) for c in ("dftc", "dftc_nocomp")]
            tr, tn = simulate_many(runs, threads)
            j = min(runs[0].faults, key=lambda f: f["onset"])["joint"] - 1
            a, b = transient(tr)[j], transient(tn)[j]
            m = joint_metrics(tr)
            healthy = [x["tracking_rmse_post"] for x in m if not x["faulty"] and x["tracking_rmse_post"] is not None]
            rows.append({"scenario": name, "preset": label,
                         "gains": "as written" if changes is None else
                         ", ".join(f"{key} = {v:g}" for key, v in {**PRACTICAL, **changes}.items()),
                         "transient_ratio": a / b if a is not None and b else None,
                         "torque_tv": m[j]["torque_tv"], "healthy_rmse_post_max": max(healthy) if healthy else None,
                         "completed": tr.completed and tn.completed})
    return rows
