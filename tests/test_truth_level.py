"""Observer level truth (D26): each module is handed the plant's own actuator fault torque at the
sample, the fault torque of the plant step that ends there, on the torque held over that step.

"Exactly" under zero-order hold: at sample k (time t_k, true state q_k, dq_k) the loop takes
f_a_hat[k] = fl(fl(u_a[k-1] + f(t_k, q_k, dq_k)) - u_a[k-1]), with u_a[k-1] the healthy actuator's
torque over the last period (the trace's u_actuator of sample k-1); the recorded f_a[k] is the same
fault torque f taken on the new command, fl(fl(u_a[k] + f) - u_a[k]). For faults that do not read
the torque (bias, incipient, any function of t, q, dq) the two differ by the rounding of the sum
only, by at most 2^-51 (|u_a[k-1]| + |u_a[k]| + |f|); at the onset sample itself f_a_hat is 0 (the step that
ends there has no fault yet) and f_a the fault."""
import numpy as np
import pytest

from dftc.components.faults import onset_step
from dftc.components import registry
from dftc.engine.sim import simulate
from dftc.io.scenario import from_dict, shipped
from dftc.studies.compare import decentralized
from dftc.studies.regimes import variant

ONSET = 0.4
CASES = {   # scenario -> (duration, faults); each time-varying one is an incipient ramp (exact in numpy)
    "paper_config_a": (1.0, [{"joint": 1, "onset": ONSET, "kind": "bias", "value": 7.0},
                             {"joint": 2, "onset": ONSET, "kind": "incipient", "value": -3.0, "ramp": 0.3}]),
    "paper_config_b": (0.8, [{"joint": 2, "onset": ONSET, "kind": "bias", "value": 4.0},
                             {"joint": 3, "onset": ONSET, "kind": "incipient", "value": 2.5, "ramp": 0.2},
                             {"joint": 1, "onset": ONSET, "kind": "expression",
                              "expression": "10 * sin(2 * q) * dq"}]),
}


def _run(name):
    duration, faults = CASES[name]
    raw = variant(shipped(name), "dftc", "practical", "truth").to_dict()
    raw["simulation"]["duration"] = duration
    raw["faults"] = faults
    sc = from_dict(raw)
    tr = simulate(sc)
    assert tr.completed, tr.message
    assert np.allclose(np.diff(tr.t), sc.simulation["control_period"])    # every sample recorded
    assert sc.simulation["control_period"] == sc.simulation["dt"]
    return sc, tr


def _loop_fault(fault, t):
    """The fault torque f(t) of an added fault that reads only time, as the loop evaluates it."""
    s = np.maximum(t - fault["onset"], 0.0)
    if fault["kind"] == "bias":
        return np.full_like(t, fault["value"])
    return fault["value"] * np.minimum(s / fault["ramp"], 1.0)


@pytest.mark.parametrize("name", list(CASES))
def test_truth_is_the_fault_torque_of_the_step_that_ends_at_the_sample(name):
    sc, tr = _run(name)
    k0 = onset_step(ONSET, sc.simulation["dt"])
    ua = tr.signals["u_actuator"]
    for fault in CASES[name][1]:
        j = fault["joint"] - 1
        got = tr.f_a_hat[:, j]
        assert np.all(got[:k0 + 1] == 0.0)                     # to the onset sample: no fault in the last step
        assert fault["kind"] == "incipient" or tr.f_a[k0, j] != 0.0   # ... while the recorded f_a has it at k0
        tol = 2.0 * np.finfo(float).eps * (np.abs(ua[k0:-1, j]) + np.abs(ua[k0 + 1:, j]) + np.abs(tr.f_a[k0 + 1:, j]))
        diff = np.abs(got[k0 + 1:] - tr.f_a[k0 + 1:, j])
        assert np.all(diff <= tol), (fault, diff.max())        # the recorded f_a, to the rounding of u_a + f
        if fault["kind"] in ("bias", "incipient"):             # bit for bit: the loop's own arithmetic
            f = _loop_fault(fault, tr.t[k0 + 1:])
            want = (ua[k0:-1, j] + f) - ua[k0:-1, j]
            assert got[k0 + 1:].tobytes() == want.tobytes()
    healthy = [i for i in range(sc.n_joints) if i not in {f["joint"] - 1 for f in CASES[name][1]}]
    assert all(np.all(tr.f_a_hat[:, i] == 0.0) and np.all(tr.f_a[:, i] == 0.0) for i in healthy)


def test_truth_is_a_declared_centralized_observer():
    c = registry.get("observer", "truth")
    assert c.builtin and c.centre == "truth" and c.beside == ("local",) and c.params == ()
    assert not decentralized("dftc", "truth") and decentralized("dftc", "torque_sensor")


def test_oracle_is_the_former_name_of_model_based_and_gives_the_same_numbers(tmp_path, capsys):
    """Level oracle is model_based's former name: a scenario that says it runs model_based bit for bit,
    with one notice line on stderr per process, and validates with exit 0."""
    from dftc import cli
    from dftc.io import levels as schema
    from helpers import to_toml
    traces = []
    for level in ("model_based", "oracle"):
        schema._NOTICED.clear()
        raw = variant(shipped("paper_config_a"), "pid", "paper", "local").to_dict()
        raw["observer"]["level"] = level
        raw["simulation"]["duration"] = 0.3
        raw["faults"] = [{"joint": 1, "onset": 0.1, "kind": "bias", "value": 3.0}]
        sc = from_dict(raw)
        from_dict(raw)
        assert sc.observer["level"] == "model_based"
        notice = capsys.readouterr().err
        assert notice == ("" if level == "model_based" else
                          "dftc: observer level 'oracle' is now 'model_based'; the old name is accepted until the "
                          "next release\n")
        traces.append(simulate(sc))
        path = tmp_path / f"{level}.toml"
        path.write_text(to_toml(raw))
        assert cli.main(["validate", str(path)]) == 0
        assert capsys.readouterr().err == ""         # noticed once in this process
    a, b = traces
    assert a.f_a_hat.tobytes() == b.f_a_hat.tobytes() and a.q.tobytes() == b.q.tobytes()
    assert np.max(np.abs(a.f_a_hat[-1000:, 0] - 3.0)) < 0.05        # the model-based estimate of the bias
