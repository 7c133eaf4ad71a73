"""Observer information levels: local (the DSMO), torque_sensor (motor-side momentum observer on
the module's own output torque) and model_based (centralized, full model)."""
import numpy as np
import pytest

from dftc.engine import layout as L
from dftc.components.faults import onset_step
from dftc.analysis.metrics import joint_metrics
from dftc.studies.regimes import variant
from dftc.io.scenario import ScenarioError, from_dict, shipped
from dftc.engine.sim import build, simulate


def _scenario(name, level, duration=None, controller="dftc", fault=None, regime="paper", **observer):
    sc = variant(shipped(name), controller, regime, level)
    raw = sc.to_dict()
    raw["observer"].update(observer)
    if duration is not None:
        raw["simulation"]["duration"] = duration
    if fault is not None:
        raw["faults"] = [fault]
    return from_dict(raw)


def test_torque_sensor_estimate_is_the_exact_first_order_lag_of_a_bias():
    """J_i = 0 (configuration A): r_k = r_{k-1} + K Ts (f - r_{k-1}); the sensor reads the torque of
    the step that ends at the sample, so the estimate starts one sample after the onset step."""
    F, onset = 8.0, 1.5
    sc = _scenario("paper_config_a", "torque_sensor", duration=1.8,
                   fault={"joint": 1, "onset": onset, "kind": "bias", "value": F})
    tr = simulate(sc)
    K, Ts = sc.observer["bandwidth"], sc.simulation["control_period"]
    k0 = onset_step(onset, sc.simulation["dt"])
    k = np.arange(tr.t.size)
    m = k - k0                       # samples since the onset step; the first estimate is at m = 1
    expected = np.where(m >= 1, F * (1.0 - (1.0 - K * Ts) ** np.maximum(m, 0)), 0.0)
    assert np.max(np.abs(tr.f_a_hat[:, 0] - expected)) <= 1e-9 * F
    assert np.max(np.abs(tr.f_a_hat[:, 1])) <= 1e-9 * F      # the coupled joint sees no fault


@pytest.mark.parametrize("name, duration, regime", [("paper_config_a", 8.0, "paper"),
                                                    ("paper_config_a", 8.0, "practical"),
                                                    ("paper_config_b", 7.0, "practical")])
def test_torque_sensor_meets_the_estimate_goals_on_the_paper_configurations(name, duration, regime):
    tr = simulate(_scenario(name, "torque_sensor", duration=duration, regime=regime))
    m = joint_metrics(tr)
    onset = tr.fault_onsets[0]
    after = tr.t >= onset
    peak = np.max(np.abs(tr.f_a[after, 0]))
    assert m[0]["faulty"] and m[0]["fault_estimate_nrmse"] <= 0.05
    assert m[0]["fault_settling_time"] is not None and m[0]["fault_settling_time"] <= 0.2
    for j in m[1:]:
        assert np.max(np.abs(tr.f_a_hat[after, j["joint"] - 1])) < 0.05 * peak


def test_torque_sensor_under_hard_switching_on_configuration_b():
    """B's fault 10 sin(2 q1) dq1 chatters with dq1 at the sample rate under the printed hard
    switching, faster than the estimate's bandwidth: the estimate misses that part only."""
    tr = simulate(_scenario("paper_config_b", "torque_sensor", duration=7.0))
    m = joint_metrics(tr)[0]
    assert 0.02 < m["fault_estimate_nrmse"] <= 0.1
    after = tr.t >= tr.fault_onsets[0]
    ripple = np.abs(np.diff(tr.f_a[after, 0]))           # sample-to-sample change of the fault itself
    assert np.mean(ripple) > 0.02 * np.sqrt(np.mean(tr.f_a[after, 0] ** 2))


def test_torque_sensor_counts_the_rotor_inertia_before_the_sensor():
    """modular_3dof: armature N^2 J_m of 0.025 to 0.072 kg m^2 on the motor side of every sensor. The estimate
    stays exact only if the sensed torque excludes the rotor's inertia torque and the observer
    counts J_i dq_i in its momentum."""
    sc = _scenario("modular_3dof", "torque_sensor", duration=6.0, regime="practical")
    b = build(sc)
    assert np.all(b.params[:, L.J_ROT] >= 0.025)
    tr = simulate(sc)
    m = joint_metrics(tr)
    after = tr.t >= tr.fault_onsets[0]
    assert m[1]["faulty"] and m[1]["fault_estimate_nrmse"] <= 0.05
    peak = np.max(np.abs(tr.f_a[after, 1]))
    for i in (0, 2):
        assert np.max(np.abs(tr.f_a_hat[after, i])) < 0.02 * peak


def test_local_estimate_carries_the_coupling():
    """Same run at the local level: the healthy joint's estimate is mostly its coupling torque."""
    tr = simulate(_scenario("paper_config_a", "local", duration=8.0))
    m = joint_metrics(tr)
    assert m[0]["fault_estimate_nrmse"] > 0.3
    after = tr.t >= tr.fault_onsets[0]
    assert np.max(np.abs(tr.f_a_hat[after, 1])) > 0.05 * np.max(np.abs(tr.f_a[after, 0]))


def test_model_based_follows_a_bias_through_a_first_order_lag():
    """Centralized observer with the full model, under a smooth controller (PID): the estimate is
    the bias through 1 - exp(-K t) to within 1 % of it plus one sample of that curve's initial slope
    (K Ts F: the estimate starts a sample late), and the healthy joint's stays near zero."""
    F, onset = 8.0, 1.5
    sc = _scenario("paper_config_a", "model_based", duration=2.0, controller="pid",
                   fault={"joint": 1, "onset": onset, "kind": "bias", "value": F})
    tr = simulate(sc)
    K = sc.observer["bandwidth"]
    w = tr.t >= onset
    expected = F * (1.0 - np.exp(-K * (tr.t[w] - onset)))
    assert np.max(np.abs(tr.f_a_hat[w, 0] - expected)) <= 0.01 * F + K * sc.simulation["dt"] * F
    assert np.max(np.abs(tr.f_a_hat[tr.t >= onset + 0.05, 0] - F)) <= 0.01 * F
    assert np.max(np.abs(tr.f_a_hat[tr.t >= 1.0, 1])) <= 0.01 * F


def test_model_based_under_hard_switching_is_within_the_goal():
    tr = simulate(_scenario("paper_config_a", "model_based", duration=8.0))
    assert joint_metrics(tr)[0]["fault_estimate_nrmse"] <= 0.05


@pytest.mark.parametrize("field, value, message", [
    ("level", "sensor", "observer.level: must be one of"),
    ("bandwidth", 20000.0, "observer.bandwidth: must be at most 1 / control_period"),
    ("bandwidth", 0.0, "observer.bandwidth"),
])
def test_bad_observer_fields_give_one_line_errors(field, value, message):
    raw = shipped("paper_config_a").to_dict()
    raw["observer"]["level"] = "torque_sensor"
    raw["observer"][field] = value
    with pytest.raises(ScenarioError, match=message) as exc:
        from_dict(raw)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("name, duration", [("paper_config_a", 8.0), ("paper_config_b", 7.0)])
def test_torque_sensor_detects_and_isolates_the_paper_faults_within_50_ms(name, duration):
    """FDI goal at torque_sensor: thresholds from the fault-free twin, detection <= 50 ms on the
    right joint, no false alarm (analysis/fdi.py; the twin runs in the same batch)."""
    from dftc.analysis import fdi
    from dftc.engine.batch import simulate_many
    sc = _scenario(name, "torque_sensor", duration=duration)
    raw = sc.to_dict()
    raw["faults"], raw["name"] = [], sc.name + "_fault_free"
    tr, twin = simulate_many([sc, from_dict(raw)])
    r = fdi.report(tr, twin, sc.fdi)
    assert r["isolated_joint"] == 1 and r["false_alarms"] == 0
    delay = r["joints"][0]["detection_delay"]
    assert delay is not None and delay <= 0.05
    assert all(j["detection_delay"] is None and j["first_alarm"] is None for j in r["joints"][1:])


@pytest.mark.parametrize("table, value, message", [
    ("fdi", {"margin": 0.5}, "fdi.margin: must be >= 1"),
    ("fdi", {"window": 1.0}, "fdi.window: unknown key"),
    ("baselines", {"pid": {"bandwidth": -1.0}}, "baselines.pid.bandwidth: must be > 0"),
    ("baselines", {"lqr": {}}, "baselines.lqr: unknown key"),
])
def test_bad_baseline_and_detection_fields_give_one_line_errors(table, value, message):
    raw = shipped("paper_config_a").to_dict()
    raw[table] = value
    with pytest.raises(ScenarioError, match=message) as exc:
        from_dict(raw)
    assert "\n" not in str(exc.value)


def test_sensed_torque_is_the_link_side_inverse_dynamics():
    """tau_s against Pinocchio: RNEA of the arm without its rotors at the plant's own acceleration
    (the rotors' inertia torque J ddq stays on the motor side of the sensor), with a fault acting."""
    import pinocchio as pin
    from dftc.engine.generate import loops
    from dftc.components.faults import FaultTable
    from dftc.robot.chain import to_pinocchio
    sc = _scenario("modular_3dof", "torque_sensor",
                   fault={"joint": 2, "onset": 0.0, "kind": "bias", "value": 3.0})
    b = build(sc)
    cf, chain = b.plant.compiled()
    armature = b.plant.chain.arrays().armature
    assert np.all(armature > 0.0)
    model = to_pinocchio(b.plant.chain)
    model.armature = np.zeros(b.plant.n)        # the link side: no rotor
    data = model.createData()
    faults = FaultTable.from_scenario(sc.faults, sc.programs).compiled(sc.simulation["dt"], loops().fault_slots)
    work, n = b.plant.workspace(), b.plant.n
    rng = np.random.default_rng(11)
    for _ in range(10):
        q, dq, u = rng.uniform(-1.5, 1.5, n), rng.uniform(-2, 2, n), rng.uniform(-20, 20, n)
        tau, ddq, tau_s = np.zeros(n), np.zeros(n), np.zeros(n)
        loops().sensed_torques(cf, chain, work, b.plant.friction, faults, 5, 0.0, q, dq, u, tau, armature, ddq, tau_s)
        link = pin.rnea(model, data, q, dq, ddq)
        assert np.max(np.abs(tau_s - link)) <= 1e-9 * max(1.0, np.max(np.abs(link)))
        assert abs(tau[1] - u[1] - 3.0) <= 1e-12            # the bias acts in that step
        assert np.max(np.abs(armature * ddq)) > 1e-3          # the rotor term is not negligible here


def test_bandwidth_limit_applies_only_to_the_levels_that_use_it():
    raw = shipped("paper_config_a").to_dict()
    raw["simulation"].update(dt=1e-3, control_period=5e-3)        # K Ts = 300 x 5e-3 > 1
    assert from_dict(raw).observer["level"] == "local"
    raw["observer"]["level"] = "torque_sensor"
    with pytest.raises(ScenarioError, match="observer.bandwidth: must be at most 1 / control_period = 200"):
        from_dict(raw)


def test_the_dsmo_runs_beside_the_estimating_observer():
    """At the torque-sensor and model-based levels the DSMO still runs (its estimate unused), so its
    recorded states follow the joint as closely as at level local. Measured, paper gains, 1 s:
    max |x1_hat - q| 1.1e-3 and 1.3e-3 rad, max |x2_hat - dq| 0.12 and 2.4 rad/s, at every level."""
    err = {}
    for level in ("local", "torque_sensor", "model_based"):
        sc = shipped("paper_config_a").replace({"observer.level": level, "simulation.duration": 1.0, "faults": [],
                                                "simulation.record_every": 1})
        tr = simulate(sc)
        s, late = tr.signals, tr.t > 0.1
        err[level] = (np.max(np.abs(s["x1_hat"][late] - s["q_sensed"][late]), axis=0),
                      np.max(np.abs(s["x2_hat"][late] - s["dq_sensed"][late]), axis=0))
    for level in ("torque_sensor", "model_based"):
        for k in range(2):
            assert np.all(err[level][k] < 1.5 * err["local"][k]), (level, k, err[level][k], err["local"][k])
    assert np.all(err["local"][0] < 5e-3)
