"""A trial as a campaign: the evaluation (or held-out) set with the trial's parameters in [set], and
its result from its rows (objective.py)."""
from __future__ import annotations

import dataclasses

from dftc.studies.campaign.store import Store
from dftc.studies.tune import objective
from dftc.studies.tune.ranges import _scenario
from dftc.studies.tune.store import trial_label

# every trial records every control sample, so that its metrics are those of the full-rate module
# signals whatever the base scenarios' record_every
RECORDING = {"simulation.record_every": 1}


def trial_campaign(c, label, params: dict):
    """The evaluation (or held-out) campaign with a trial's parameters in [set]."""
    name = f"{c.name}_{trial_label(label).replace('-', '')}"[:100]
    sets = {**params, **RECORDING}
    raw = {**c.raw, "name": name, "set": {**c.raw.get("set", {}), **sets}}
    return dataclasses.replace(c, name=name, set={**c.set, **sets}, raw=raw)


def actuator_bandwidth(c) -> float:
    """Hz: the actuators' bandwidth in the campaign's first run, or the Nyquist rate where ideal."""
    sc = _scenario(c, c.bases[0])
    bw = float(sc.actuators["bandwidth"])
    return bw if bw > 0 else 0.5 / float(sc.simulation["control_period"])


def result_of(tune, c, store: Store, number, params: dict) -> dict:
    """A trial's result from its stored rows."""
    return result_from(tune, c, store.read("runs").to_pylist(), store.read("joints").to_pylist(), number, params)


def result_from(tune, c, runs: list[dict], joints: list[dict], number, params: dict) -> dict:
    """A trial's result (objective.evaluate) from its rows, in run-id order."""
    res = objective.evaluate(runs, joints, c.recovery["tolerance"], actuator_bandwidth(c), tune.delay_scale,
                             tune.weights, tune.objectives, tune.constraints, tune.torque_scale)
    return {"number": number, "params": params, "runs": len(runs), **res}
