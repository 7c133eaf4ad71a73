"""What one batch may and may not mix (batch._check_compatible and the arm check of simulate_many).

A batch runs one compiled arm with one set of RBF layouts on one time grid. Each field that must
be shared is refused, alone, with a one-line BatchError naming it and the run; scenarios that
differ only in the other fields run together, each bit-identical to its single run.
"""
import dataclasses

import numpy as np
import pytest

from dftc.io import scenario
from dftc.engine import sim
from dftc.engine.batch import SHARED_SIMULATION, BatchError, simulate_many


def _short(name: str, **changes) -> scenario.Scenario:
    """A shipped scenario cut to 0.05 s, its fault moved to 0.02 s, with ``changes`` ({path: value})."""
    sc = scenario.shipped(name)
    faults = [{**f, "onset": 0.02} for f in sc.to_dict()["faults"]]
    return sc.replace({"simulation.duration": 0.05, "faults": faults, **changes})


def _refused(scenarios, field: str, threads: int = 1) -> str:
    with pytest.raises(BatchError) as info:
        simulate_many(scenarios, threads=threads)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(field), msg
    return msg


NETWORKS = {   # one change per network layout field
    "networks.f": {"q": [-1.5, 1.5, 4], "dq": [-4.0, 4.0, 5], "width": 1.0},
    "networks.g": {"q": [-1.5, 1.5, 5], "width": 0.9},
    "networks.p_observer": {"x": [0.0, 0.2, 5], "width": 1.0},
    "networks.p_controller": {"x": [0.0, 1.0, 6], "width": 1.0},
}


@pytest.mark.parametrize("path", NETWORKS)
def test_networks_must_be_shared(path):
    a = _short("paper_config_a")
    _refused([a, a, a.replace(path, NETWORKS[path])], "scenarios[2].networks")


SIMULATION = {"dt": 5e-5, "duration": 0.04, "control_period": 2e-4, "record_every": 2, "max_samples": 50}


@pytest.mark.parametrize("key", SHARED_SIMULATION)
def test_time_grid_must_be_shared(key):
    a = _short("paper_config_a")
    if key == "integrator":       # one integrator exists today; a second one must still be refused
        b = dataclasses.replace(a, simulation={**a.simulation, "integrator": "another"})
    else:
        b = a.with_simulation(**{key: SIMULATION[key]})
    msg = _refused([a, b], f"scenarios[1].simulation.{key}")
    assert repr(a.simulation[key]) in msg and repr(b.simulation[key]) in msg


def test_every_shared_simulation_field_is_tested():
    assert set(SHARED_SIMULATION) == set(SIMULATION) | {"integrator"}


def test_another_model_is_refused():
    _refused([_short("paper_config_a"), _short("paper_config_b")], "scenarios[1].robot")


def test_another_joint_count_under_the_same_label_is_refused():
    a, b = _short("modular_config_a"), _short("modular_3dof")
    assert a.robot == b.robot == "modules"
    _refused([a, b], "scenarios[1].robot")


@pytest.mark.parametrize("path, value", [
    ("robot.modules[1].offset", [0.0, 0.31, 0.0]),  # a link's length
    ("robot.modules[2].axis", [0.0, 1.0, 0.0]),     # a joint's axis
    ("robot.gravity", [0.0, -9.7, 0.0]),
])
def test_another_arm_under_the_same_label_is_refused(path, value):
    a = _short("modular_config_a")
    msg = _refused([a, a.replace(path, value)], "scenarios[1].robot")
    assert "its joints or its kind of model" in msg


@pytest.mark.parametrize("path, value", [
    ("robot.modules[1].mass", 4.6),                 # a link's mass (a payload changes it too)
    ("robot.modules[2].rotor_inertia", 1e-3),       # a joint module's rotor (armature)
])
def test_masses_and_rotors_may_differ_in_a_batch(path, value):
    a = _short("modular_config_a")
    b = a.replace({path: value, "name": "heavier"})
    runs = simulate_many([a, b], threads=2)
    for sc, tb in zip((a, b), runs):
        ts = sim.simulate(sc)
        for key in ts.signals:
            assert np.array_equal(tb.signals[key], ts.signals[key], equal_nan=True), (sc.name, key)
    assert not np.array_equal(runs[0].q, runs[1].q)


def test_threads_out_of_range_are_refused():
    a = _short("paper_config_a")
    for bad in (0, 10_000):
        assert f"got {bad}" in _refused([a, a], "threads", threads=bad)


ALLOWED = {   # one scenario per group of fields a batch may mix, each different from the base
    "faults": {"faults": [{"joint": 2, "onset": 0.01, "kind": "bias", "value": -3.0}]},
    "trajectory": {"trajectory[0]": {"offset": 0.1, "cos": [[0.4, 2.0], [0.1, 5.0]], "sin": [[0.2, 3.0]]}},
    "observer": {"observer.kappa2": 25.0, "observer.eta_f": 0.5, "observer.lambda": 3.0},
    "observer_level": {"observer.level": "torque_sensor", "observer.bandwidth": 200.0},
    "controller": {"controller.rho2": 150.0, "controller.boundary_layer": 0.05, "controller.eta_p": 100.0},
    "controller_kind": {"controller.kind": "pid", "baselines.pid.bandwidth": 25.0},
    "joints": {"robot.joints[0].friction.viscous": 2.0, "robot.joints[1].torque_limit": 20.0},
    "initial_state": {"simulation.q0": [0.45, 0.31], "simulation.dq0": [0.1, -0.2],
                      "simulation.divergence_limit": 50.0},
    "labels": {"name": "other", "description": "another run", "fdi.margin": 3.0},
}


def test_allowed_differences_run_together_bit_identical_to_single_runs():
    base = _short("paper_config_a")
    scs = [base] + [base.replace({"name": f"v_{k}", **ch}) if k != "labels" else base.replace(ch)
                    for k, ch in ALLOWED.items()]
    assert len({sc.name for sc in scs}) == len(scs)
    batch = simulate_many(scs, threads=2)
    for sc, tb in zip(scs, batch):
        ts = sim.simulate(sc)
        assert tb.completed and ts.completed and tb.steps == ts.steps == 500, sc.name
        assert np.array_equal(tb.t, ts.t)
        for key in ts.signals:
            assert np.array_equal(tb.signals[key], ts.signals[key], equal_nan=True), (sc.name, key)
    # each variant but the labels really is another run
    for k, tb in zip(ALLOWED, batch[1:]):
        assert np.array_equal(tb.u, batch[0].u) == (k == "labels"), k
