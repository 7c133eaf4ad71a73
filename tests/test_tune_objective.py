"""The tune's objective computed by hand on synthetic campaign rows, its caps and constraints, the
best and the Pareto front; the TOML writer the best scenario is written with."""
import math
import tomllib

import numpy as np
import pytest

from dftc.studies.tune import objective as ob

CONSTRAINTS = {"diverged": 0, "false_alarms": 0}


def run(rid, kind="bias", fj=1, recovered=True, completed=True, calibrated=True, detected=True, isolated=True,
        delay=0.02, nrmse=0.3, false_alarms=0):
    return {"run_id": rid, "fault_kind": kind, "faulty_joint": None if kind == "none" else fj, "recovered": recovered,
            "completed": completed, "calibrated": calibrated, "detected": None if kind == "none" else detected,
            "isolated_correctly": None if kind == "none" else isolated,
            "detection_delay": delay if detected and kind != "none" else None,
            "estimate_nrmse": None if kind == "none" else nrmse, "false_alarms": false_alarms}


def joint(rid, j, rmse, tv=100.0, trms=10.0):
    return {"run_id": rid, "joint": j, "tracking_rmse_post": rmse, "torque_tv": tv, "torque_rms": trms}


def test_terms_by_hand():
    runs = [run(0, "none"), run(1, delay=0.01, nrmse=0.2), run(2, fj=2, recovered=False, detected=False, nrmse=0.6),
            run(3, delay=0.05, isolated=False, nrmse=20.0)]
    joints = [joint(0, 1, 0.001), joint(0, 2, 0.002),
              joint(1, 1, 0.010), joint(1, 2, 0.004),
              joint(2, 1, 0.003), joint(2, 2, 0.050, tv=4 * math.sqrt(2) * 10.0 * 300.0),
              joint(3, 1, 0.020), joint(3, 2, None)]
    t = ob.terms(runs, joints, tolerance=0.01, bandwidth=100.0, delay_scale=0.05)
    assert t["recovery"] == pytest.approx(0.25)
    # faulty joints' RMSE / 0.01: 1.0 (run 1), 5.0 (run 2, joint 2), 2.0 (run 3): median 2.0
    assert t["tracking"] == pytest.approx(2.0)
    # worst joints / 0.01: 0.2, 1.0, 5.0, CAP (run 3 has a joint without a value): median 3.0
    assert t["worst_joint"] == pytest.approx(3.0)
    # NRMSE 0.2, 0.6, 20 -> capped 10: median 0.6
    assert t["estimate"] == pytest.approx(0.6)
    # detected and isolated: run 1 only of 3
    assert t["detection"] == pytest.approx(2.0 / 3.0)
    # delays / 0.05: 0.2, missed -> CAP, 1.0: median 1.0
    assert t["delay"] == pytest.approx(1.0)
    # chattering amplitude TV / (4 f_b): 100 / 400 = 0.25 N m on every joint but run 2's joint 2 (42.4 N m),
    # over the default torque scale of 10 N m: median of 0.025, 0.025, 4.24, 0.025
    assert t["chattering"] == pytest.approx(0.025)
    assert ob.terms(runs, joints, 0.01, 100.0, 0.05, torque_scale=0.1)["chattering"] == pytest.approx(2.5)
    assert t["effort"] == pytest.approx(10.0)


def _tv_rate(u, tt):
    return float(np.abs(np.diff(u)).sum() / (tt[-1] - tt[0]))


def test_chattering_amplitude_is_the_swing_at_the_drives_bandwidth_and_ignores_a_held_torque():
    tt = np.arange(200_001) * 1e-4
    at_bandwidth = 3.0 * np.sin(2 * np.pi * 70.0 * tt)
    assert ob.amplitude(_tv_rate(at_bandwidth, tt), 70.0) == pytest.approx(3.0, rel=1e-3)
    # a gravity torque held under it changes nothing; a slow move of the same size costs its frequency share
    assert ob.amplitude(_tv_rate(at_bandwidth + 250.0, tt), 70.0) == pytest.approx(3.0, rel=1e-3)
    slow = 3.0 * np.sin(2 * np.pi * 0.7 * tt)
    assert ob.amplitude(_tv_rate(slow, tt), 70.0) == pytest.approx(0.03, rel=1e-3)
    # 70 times the noise: 70 times the cost, where TV / RMS would see the same frequency
    rng = np.random.default_rng(5)
    noise = rng.standard_normal(tt.size)
    a1, a70 = (ob.amplitude(_tv_rate(k * noise, tt), 70.0) for k in (1.0, 70.0))
    assert a70 / a1 == pytest.approx(70.0, rel=1e-9)
    assert ob.amplitude(None, 70.0) is None


def test_weighted_objective_constraints_and_penalty():
    runs = [run(0, "none", false_alarms=2), run(1), run(2, completed=False)]
    joints = [joint(r, j, 0.001) for r in range(3) for j in (1, 2)]
    res = ob.evaluate(runs, joints, 0.01, 100.0, 0.05, ob.WEIGHTS, (), CONSTRAINTS)
    assert (res["diverged"], res["false_alarms"], res["violation"]) == (1, 2, 3.0)
    assert not res["feasible"]
    assert res["objective"] == pytest.approx(sum(ob.WEIGHTS[k] * res["terms"][k] for k in ob.TERMS))
    assert res["values"] == [pytest.approx(res["objective"] + ob.PENALTY * 3.0)]
    loose = ob.evaluate(runs, joints, 0.01, 100.0, 0.05, ob.WEIGHTS, (), {"diverged": 1, "false_alarms": 2})
    assert loose["feasible"] and loose["values"] == [loose["objective"]]
    multi = ob.evaluate(runs, joints, 0.01, 100.0, 0.05, ob.WEIGHTS, ("tracking", "delay"), CONSTRAINTS)
    assert multi["values"] == [multi["terms"]["tracking"], multi["terms"]["delay"]]


def test_an_uncalibrated_run_counts_as_diverged_and_alarms_count_in_fault_free_runs_only():
    runs = [run(0, "none", calibrated=False), run(1, false_alarms=5), run(2, "none", false_alarms=1)]
    v = ob.violations(runs, CONSTRAINTS)
    assert (v["diverged"], v["false_alarms"], v["faulty_false_alarms"], v["violation"]) == (1, 1, 5, 2.0)
    # a limit on the faulty runs' false alarms counts what exceeds it
    tight = ob.violations(runs, {**CONSTRAINTS, "faulty_false_alarms": 2})
    assert tight["violation"] == 2.0 + 3.0
    assert ob.violations(runs, {**CONSTRAINTS, "faulty_false_alarms": 5})["violation"] == 2.0


def test_an_infeasible_trial_is_never_best_and_the_front_keeps_the_non_dominated():
    def res(n, j, feasible, tracking=0.0, delay=0.0):
        return {"number": n, "objective": j, "feasible": feasible, "terms": {"tracking": tracking, "delay": delay}}
    rs = [res(0, 0.1, False, 0.0, 0.0), res(1, 0.5, True, 1.0, 3.0), res(2, 0.4, True, 2.0, 1.0),
          res(3, 0.4, True, 3.0, 3.0), res(4, 0.9, True, 0.5, 4.0)]
    assert ob.best(rs)["number"] == 2                  # the lowest feasible; ties go to the first trial
    assert ob.best([rs[0]]) is None
    assert [r["number"] for r in ob.front(rs, ("tracking", "delay"))] == [1, 2, 4]


def test_toml_writer_round_trips_every_shipped_scenario():
    from dftc.io.scenario import SHIPPED, from_dict, shipped
    from dftc.io.toml_out import dumps
    for name in SHIPPED:
        sc = shipped(name)
        text = dumps(sc.given)
        assert tomllib.loads(text) == sc.given, name
        again = from_dict(tomllib.loads(text), sc.source)
        assert again.to_dict() == sc.to_dict(), name
    odd = {"a b": 1, "x": [1.5e-300, float("inf"), -0.0], "s": "quote \" and \\ and \n", "t": {"u": [{"v": True}]}}
    back = tomllib.loads(dumps(odd))
    assert back["a b"] == 1 and back["s"] == odd["s"] and back["t"] == odd["t"]
    assert [math.copysign(1, x) for x in back["x"]] == [1, 1, -1] and back["x"][0] == 1.5e-300


def test_the_perfect_estimate_bound_is_the_faults_peak_against_the_threshold():
    from dftc.studies.tune.reach import peak, reachable
    assert peak("incipient", 64.0, {"ramp": 1.0}, 0.05) == pytest.approx(3.2)
    assert peak("incipient", -64.0, {"ramp": 0.02}, 0.05) == 64.0
    assert peak("bias", -16.0, {}, 0.05) == 16.0
    assert peak("oscillatory", 8.0, {"frequency": 10.0, "phase": 0.0}, 0.05) == pytest.approx(8.0 * np.sin(0.5), rel=1e-9)
    assert peak("oscillatory", 8.0, {"frequency": 31.4, "phase": 0.0}, 0.1) == pytest.approx(8.0, rel=1e-6)
    assert peak("intermittent", 4.0, {"period": 0.5, "duty": 0.5}, 0.01) == 4.0
    assert peak("stuck", 0.0, {}, 0.05) is None and peak("loss_of_effectiveness", 0.5, {}, 0.05) is None

    def row(i, kind, m, joint=1, calibrated=True):
        return {"run_id": i, "fault_kind": kind, "fault_magnitude": m, "calibrated": calibrated, "faulty_joint": joint}
    runs = [row(0, "incipient", 64.0), row(1, "incipient", 64.0, 2), row(2, "incipient", 16.0), row(3, "none", None, None),
            row(4, "incipient", 64.0, calibrated=False), row(5, "stuck", None)]
    joints = [{"run_id": i, "joint": j, "threshold": t} for i, j, t in
              [(0, 1, 3.0), (0, 2, 9.0), (1, 1, 1.0), (1, 2, 3.5), (2, 1, 0.5), (2, 2, 0.5), (4, 1, 0.1), (5, 1, 0.1)]]
    # peaks 3.2, 3.2, 0.8 against the faulty joints' thresholds 3.0, 3.5, 0.5: two of three
    assert reachable(runs, joints, {"incipient": {"ramp": 1.0}}, 0.05) == pytest.approx(2 / 3)
    assert reachable([runs[5]], joints, {}, 0.05) is None


def test_the_report_states_a_limit_on_false_alarms_in_the_faulty_runs_only_where_the_file_sets_one():
    from types import SimpleNamespace
    from dftc.studies.tune.objective import NO_LIMIT
    from dftc.studies.tune.report import _faulty_limit
    assert _faulty_limit(SimpleNamespace(constraints={"faulty_false_alarms": NO_LIMIT})) == ""
    assert _faulty_limit(SimpleNamespace(constraints={"faulty_false_alarms": 0})) == \
        ", and 0 in the faulty runs (healthy joints, or before the onset)"
