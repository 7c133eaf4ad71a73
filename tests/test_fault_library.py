"""The fault library: each kind delivers the torque its definition says, faults combine by the stated
rule, batches keep each run's faults apart, and bad fault tables are refused naming the field."""
import numpy as np
import pytest

from dftc.io import scenario
from dftc.engine import sim
from dftc.engine.batch import simulate_many

from helpers import shortened
from dftc.io.scenario import ScenarioError

ONSET = 0.1


def _run(faults, duration=0.3):
    d = shortened(scenario.shipped("paper_config_a"), duration).to_dict()
    d["faults"] = [{"onset": ONSET, **f} for f in faults]
    return sim.simulate(scenario.from_dict(d))


def _after(tr):
    k = int(np.searchsorted(tr.t, ONSET - 1e-12))
    assert tr.t[k] == pytest.approx(ONSET)
    return k


@pytest.mark.parametrize("fault, formula", [
    ({"kind": "bias", "value": -6.5}, lambda s: np.full_like(s, -6.5)),
    ({"kind": "incipient", "value": 9.0, "ramp": 0.1}, lambda s: 9.0 * np.minimum(s / 0.1, 1.0)),
    ({"kind": "intermittent", "value": 4.0, "period": 0.04, "duty": 0.25},
     lambda s: np.where(np.mod(s, 0.04) < 0.01, 4.0, 0.0)),
    ({"kind": "oscillatory", "amplitude": 3.0, "frequency": 40.0, "phase": 0.5}, lambda s: 3.0 * np.sin(40.0 * s + 0.5)),
    ({"kind": "expression", "expression": "2*sin(q) + tau"}, None),
])
def test_additive_faults_deliver_their_formula(fault, formula):
    tr = _run([{"joint": 1, **fault}])
    k = _after(tr)
    assert np.all(tr.f_a[:k, 0] == 0.0) and np.all(tr.f_a[:, 1] == 0.0)
    s = np.maximum(tr.t[k:] - ONSET, 0.0)
    want = 2.0 * np.sin(tr.q[k:, 0]) + s if formula is None else formula(s)
    np.testing.assert_allclose(tr.f_a[k:, 0], want, rtol=1e-12, atol=1e-12)
    assert tr.completed


def test_faults_on_the_command():
    u_of = lambda tr: tr.u[:, 1]                                   # noqa: E731
    for fault, delivered in [
        ({"kind": "loss_of_effectiveness", "k": 0.4}, lambda u: 0.6 * u),
        ({"kind": "free_swinging"}, lambda u: 0.0 * u),
        ({"kind": "saturation", "limit": 3.0}, lambda u: np.clip(u, -3.0, 3.0)),
    ]:
        tr = _run([{"joint": 2, **fault}])
        k = _after(tr)
        u = u_of(tr)
        np.testing.assert_allclose(u[k:] + tr.f_a[k:, 1], delivered(u[k:]), rtol=1e-12, atol=1e-12)
        assert np.all(tr.f_a[:k, 1] == 0.0)
    tr = _run([{"joint": 2, "kind": "stuck"}])
    k = _after(tr)
    delivered = tr.u[k:, 1] + tr.f_a[k:, 1]
    np.testing.assert_allclose(delivered, tr.u[k, 1], rtol=1e-12, atol=1e-12)   # frozen at the onset step's command
    assert np.ptp(tr.u[k:, 1]) > 1.0                                           # while the command goes on moving


def test_several_faults_on_one_joint_follow_the_stated_rule():
    sat, loe, bias = ({"joint": 1, "kind": "saturation", "limit": 5.0}, {"joint": 1, "kind": "loss_of_effectiveness", "k": 0.5},
                      {"joint": 1, "kind": "bias", "value": 2.0})
    a = _run([sat, loe, bias])
    b = _run([bias, sat, loe])          # additive faults come after the command faults, wherever listed
    assert np.array_equal(a.q, b.q) and np.array_equal(a.f_a, b.f_a)
    k = _after(a)
    np.testing.assert_allclose(a.u[k:, 0] + a.f_a[k:, 0], 0.5 * np.clip(a.u[k:, 0], -5, 5) + 2.0, rtol=1e-12, atol=1e-12)
    c = _run([loe, sat, bias])          # command faults act in the listed order
    np.testing.assert_allclose(c.u[k:, 0] + c.f_a[k:, 0], np.clip(0.5 * c.u[k:, 0], -5, 5) + 2.0, rtol=1e-12, atol=1e-12)
    assert not np.array_equal(a.q, c.q)


def test_faults_on_different_joints_at_once():
    tr = _run([{"joint": 1, "kind": "bias", "value": 3.0}, {"joint": 2, "kind": "loss_of_effectiveness", "k": 0.2}])
    k = _after(tr)
    np.testing.assert_allclose(tr.f_a[k:, 0], 3.0)
    np.testing.assert_allclose(tr.f_a[k:, 1], -0.2 * tr.u[k:, 1], rtol=1e-12, atol=1e-12)


def test_a_batch_keeps_each_runs_stuck_actuator():
    base = shortened(scenario.shipped("paper_config_a"), 0.25).to_dict()
    scs = []
    for i, onset in enumerate((0.05, 0.12, 0.2)):
        d = {**base, "name": f"stuck_{i}", "faults": [{"joint": 1 + i % 2, "onset": onset, "kind": "stuck"},
                                                      {"joint": 1, "onset": 0.1, "kind": "oscillatory",
                                                       "amplitude": 2.0, "frequency": 30.0}]}
        scs.append(scenario.from_dict(d))
    for sc, tb in zip(scs, simulate_many(scs, threads=2)):
        ts = sim.simulate(sc)
        assert np.array_equal(ts.q, tb.q) and np.array_equal(ts.f_a, tb.f_a)


@pytest.mark.parametrize("fault, needle", [
    ({"kind": "melted"}, "faults[0].kind: must be one of"),
    ({"kind": "bias"}, "faults[0].value: required"),
    ({"kind": "intermittent", "value": 1.0, "period": 0.1, "duty": 1.5}, "faults[0].duty"),
    ({"kind": "incipient", "value": 1.0, "ramp": 0.0}, "faults[0].ramp"),
    ({"kind": "loss_of_effectiveness", "k": 1.2}, "faults[0].k"),
    ({"kind": "saturation", "limit": -1.0}, "faults[0].limit"),
    ({"kind": "bias", "value": 1.0, "expression": "8"}, "faults[0].expression: unknown key"),
    ({"kind": "stuck", "value": 1.0}, "faults[0].value: unknown key"),
    ({}, "faults[0].kind"),
])
def test_bad_faults_are_refused_naming_the_field(fault, needle):
    d = scenario.shipped("paper_config_a").to_dict()
    d["faults"] = [{"joint": 1, "onset": 1.0, **fault}]
    with pytest.raises(ScenarioError) as exc:
        scenario.from_dict(d)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_the_schema_and_the_engine_know_the_same_kinds():
    from dftc.components import registry
    from dftc.components.faults import parameters
    from dftc.io.component_specs import specs
    FAULT_KINDS = specs()["fault_kinds"]
    assert tuple(FAULT_KINDS) == registry.names("fault") == (
        "expression", "bias", "incipient", "intermittent", "oscillatory", "loss_of_effectiveness", "stuck",
        "free_swinging", "saturation")
    for kind, keys in FAULT_KINDS.items():
        assert tuple(k for k in keys if k != "expression") == parameters(kind), kind
    assert parameters("oscillatory") == ("amplitude", "frequency", "phase")
