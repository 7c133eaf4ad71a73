"""Observer level momentum (D25): the generalized-momentum residual of the whole arm on the nominal
model, r = K (M(q) dq - p0 - int (u + C^T dq - G - F + r) dt), sampled at the control period with the
zero-order-hold gain, so that a fault constant over the periods gives r = f (1 - exp(-K t)) at the
samples; the rest is the trapezoidal rule on beta = C^T dq - G - F over each period."""
import numpy as np
import pinocchio as pin
import pytest

from dftc.components import registry
from dftc.components.faults import onset_step
from dftc.engine import central
from dftc.engine.sim import build, simulate
from dftc.io.scenario import ScenarioError, from_dict, shipped
from dftc.robot.chain import to_pinocchio
from dftc.robot.plant import mass_matrix_rate
from dftc.studies.campaign import expand, spec
from dftc.studies.compare import decentralized, variants
from dftc.studies.regimes import observers, variant


def _scenario(name, level, duration, faults, controller="pid", regime="paper", **observer):
    raw = variant(shipped(name), controller, regime, level).to_dict()
    raw["simulation"]["duration"] = duration
    raw["faults"] = faults
    raw["observer"].update(observer)
    return from_dict(raw)


@pytest.mark.parametrize("name", ["paper_config_a", "paper_config_b", "modular_3dof"])
def test_the_model_terms_match_pinocchio(name):
    """M(q) dq (the centralized unit's M, inverted from the forward dynamics), dM/dt dq and
    beta = C^T dq - G = dM/dt dq + M a0 against Pinocchio's crba, Coriolis matrix and gravity
    (configuration A: the closed form's C, against Pinocchio on its chain)."""
    model = build(shipped(name)).model
    n = model.n
    cf, chain = model.compiled()
    work = model.workspace()
    pm = to_pinocchio(model.chain)
    data = pm.createData()
    rng = np.random.default_rng(7)
    a0, col, res, Minv, M, A = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    rate = np.zeros(n)
    for _ in range(5):
        q, dq = rng.uniform(-2.0, 2.0, n), rng.uniform(-3.0, 3.0, n)
        central.free_motion(cf, chain, work, np.zeros((n, 7)), q, dq, np.zeros(n), col, a0, Minv)
        central.invert_spd(Minv, A, res, col, M)
        Mp = pin.crba(pm, data, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        assert np.linalg.norm(M @ dq - Mp @ dq) <= 1e-9 * np.linalg.norm(Mp @ dq)
        C = pin.computeCoriolisMatrix(pm, data, q, dq)
        g = pin.computeGeneralizedGravity(pm, data, q)
        mass_matrix_rate(cf, chain, q, dq, A, work, rate)
        assert np.linalg.norm(rate - (C + C.T) @ dq) <= 1e-9 * np.linalg.norm((C + C.T) @ dq)
        beta = rate + M @ a0
        assert np.linalg.norm(beta - (C.T @ dq - g)) <= 1e-9 * np.linalg.norm(C.T @ dq - g)


@pytest.mark.parametrize("name, joint, tol", [("paper_config_b", 1, 1e-5), ("paper_config_b", 2, 1e-5),
                                             ("paper_config_a", 2, 1e-4)])
def test_the_residual_follows_a_bias_as_the_first_order_lag(name, joint, tol):
    """Ideal, no noise, PID: a bias F on one joint from an onset on the grid. The first sample whose
    period holds the fault is k0 + 1; from there r = F (1 - exp(-K (t - onset))). Measured error on the
    faulty joint, at most: 1.4e-6 F (configuration B), 2.5e-5 F (A, where joint 2 passes through
    0.003 rad/s); healthy joints below 1.5e-3 F, 1e-3 F before the onset. What is left is the
    trapezoidal rule on beta within a period, largest where the friction's Coulomb transition (velocity
    scale 0.01 rad/s) is steep."""
    F, onset = 5.0, 0.5
    sc = _scenario(name, "momentum", 1.0, [{"joint": joint, "onset": onset, "kind": "bias", "value": F}])
    tr = simulate(sc)
    assert tr.completed
    K, Ts = sc.observer["bandwidth"], sc.simulation["control_period"]
    k0 = onset_step(onset, sc.simulation["dt"])
    m = np.arange(tr.t.size) - k0
    after = m >= 1
    want = np.where(after, F * (1.0 - np.exp(-K * np.maximum(m, 0) * Ts)), 0.0)
    err = np.abs(tr.f_a_hat[:, joint - 1] - want)
    assert np.max(err[after]) <= tol * F
    assert tr.f_a_hat[k0 + 1, joint - 1] == pytest.approx(F * -np.expm1(-K * Ts), rel=1e-4)
    assert np.max(err[m * Ts >= 1.0 / K]) <= tol * F             # well inside 2 % of the step after 1/K
    others = [i for i in range(sc.n_joints) if i != joint - 1]
    assert np.max(np.abs(tr.f_a_hat[after][:, others])) <= 5e-3 * F
    assert np.max(np.abs(tr.f_a_hat[~after])) <= 5e-3 * F         # fault-free: r ~ 0 before the onset


def test_momentum_runs_beside_the_others_in_compare_and_campaigns():
    assert {"momentum", "truth"} <= set(observers())
    vs = variants()
    assert sum(o == "momentum" for _, _, o in vs) == sum(o == "local" for _, _, o in vs) == 7
    assert not decentralized("pid", "momentum")
    c = registry.get("observer", "momentum")
    assert c.builtin and c.centre == "momentum" and c.beside == ("local",)
    camp = spec.from_dict({"name": "t", "bases": ["paper_config_a"], "set": {"simulation.duration": 2.0},
                           "axes": {"controller": ["pid"], "observer": ["momentum", "truth"],
                                    "fault_kind": ["bias"], "fault_magnitude": {"bias": [2.0]},
                                    "fault_joint": [1], "fault_onset": [0.5]}})
    rows = expand.runs(camp)
    assert [expand.scenario_of(camp, r, k).observer["level"] for k, r in enumerate(rows)] == ["momentum", "truth"]


def test_the_bandwidth_bound_applies_to_the_momentum_level():
    with pytest.raises(ScenarioError, match=r"observer.bandwidth: must be at most 1 / control_period"):
        _scenario("paper_config_b", "momentum", 1.0, [], bandwidth=2e4)


def test_detection_and_isolation_read_the_momentum_residual():
    """fdi uses the module's estimate as its residual: with the momentum level the bias on joint 2 of
    configuration B (PID) is detected, isolated to joint 2, with no false alarm (thresholds from the
    fault-free twin). Measured: 0.9 ms after the onset (truth: 0.2 ms; local isolates joint 3)."""
    from dftc.analysis import fdi
    faulty = _scenario("paper_config_b", "momentum", 1.5, [{"joint": 2, "onset": 1.0, "kind": "bias", "value": 5.0}])
    twin = _scenario("paper_config_b", "momentum", 1.5, [])
    rep = fdi.report(simulate(faulty), simulate(twin), dict(faulty.fdi))
    assert rep["isolated_joint"] == 2 and rep["false_alarms"] == 0
    assert 0.0 < rep["joints"][1]["detection_delay"] < 0.005
