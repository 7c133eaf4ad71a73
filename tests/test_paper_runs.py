"""Closed-loop outcomes of the paper's two configurations, and the metrics against the trace."""
import json

import numpy as np
import pytest

from dftc import metrics, scenario, sim
from dftc.outputs import write_run
from dftc.trace import Trace


@pytest.fixture(scope="module", params=["paper_config_a", "paper_config_b"])
def run(request):
    sc = scenario.shipped(request.param)
    return sc, sim.simulate(sc)


def test_tracking_within_1e3_rad_before_and_after_the_fault(run):
    sc, tr = run
    assert tr.completed, tr.message
    for j in metrics.joint_metrics(tr):
        assert j["tracking_rmse_pre"] <= 1e-3, j
        assert j["tracking_rmse_post"] <= 1e-3, j


def test_fault_is_the_scenario_expression_on_its_joint_only(run):
    sc, tr = run
    f = sc.faults[0]
    j = f["joint"] - 1
    before = tr.t < f["onset"]
    assert np.all(tr.f_a[before] == 0.0)
    after = ~before
    prog = sc.programs[0]
    idx = np.flatnonzero(after)[::997]
    expected = [prog.evaluate(tr.q[k, j], tr.dq[k, j], tr.t[k], tr.t[k] - f["onset"]) for k in idx]
    np.testing.assert_allclose(tr.f_a[idx, j], expected, rtol=1e-12, atol=1e-12)
    others = [i for i in range(tr.n_joints) if i != j]
    assert np.all(tr.f_a[:, others] == 0.0)


def test_estimate_follows_the_fault_with_unit_gain(run):
    """The local estimate is noisy (coupling), but regressed on the true fault its gain is ~1.

    Measured: 1.001 (A) and 1.06 (B). A sign error in Eq (26) gives about -1, an estimate that
    loses the fault to delta-hat (Eq 24 without D5) or misses the compensation drifts from 1.
    """
    sc, tr = run
    j = sc.faults[0]["joint"] - 1
    post = tr.t >= sc.faults[0]["onset"] + 1.0
    f, fh = tr.f_a[post, j], tr.f_a_hat[post, j]
    gain = (fh @ f) / (f @ f)
    assert 0.9 < gain < 1.15


def test_metrics_file_agrees_with_the_trace_file(run, tmp_path):
    sc, tr = run
    written = write_run(tr, tmp_path, figures=False)
    on_disk = json.loads((tmp_path / sc.name / "metrics.json").read_text())
    assert on_disk == written
    again = metrics.joint_metrics(Trace.load(tmp_path / sc.name / "trace.npz"))
    for a, b in zip(on_disk["joints"], again):
        for k, v in a.items():
            if isinstance(v, float):
                assert b[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k
            else:
                assert b[k] == v, k


def test_coupling_matches_eq2_from_the_closed_form_model():
    """Z_i recorded by the loop equals Eq (2) written out with M, C, G of configuration A."""
    from dftc.robot.closed_form import config_a_params, two_link_C, two_link_G, two_link_M
    from dftc.robot.friction import friction_eq63
    sc = scenario.shipped("paper_config_a").with_simulation(duration=0.05)
    tr = sim.simulate(sc)
    p = config_a_params()
    M, C, G = np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2)
    b = sim.build(sc)
    for k in range(5, tr.t.size, 37):
        q, dq = tr.q[k], tr.dq[k]
        two_link_M(p, q, M)
        two_link_C(p, q, dq, C)
        two_link_G(p, q, G)
        # actual acceleration from Eq (1): M ddq = u + f_a - F - C dq - G
        F = [friction_eq63(*b.plant.friction[i], q[i], dq[i]) for i in range(2)]
        ddq = np.linalg.solve(M, tr.u[k] + tr.f_a[k] - np.array(F) - C @ dq - G)
        M1 = 0.6066 + 0.36          # M_11 at q2 = 0
        M2 = 0.1233
        Z1 = M[0, 1] * ddq[1] + (M[0, 0] - M1) * ddq[0] + C[0] @ dq + G[0] - (-23.52 * np.sin(q[0]))
        Z2 = M[1, 0] * ddq[0] + (M[1, 1] - M2) * ddq[1] + C[1] @ dq + G[1] - (-5.88 * np.sin(q[1]))
        np.testing.assert_allclose(tr.coupling[k], [Z1, Z2], rtol=1e-9, atol=1e-9)
