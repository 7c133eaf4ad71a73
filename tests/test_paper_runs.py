"""Closed-loop outcomes of the paper's two configurations, and the metrics against the trace."""
import json

import numpy as np
import pytest

from dftc.analysis import metrics
from dftc.io import scenario
from dftc.engine import sim
from dftc.studies.outputs import write_run
from dftc.io.trace import Trace


@pytest.fixture(scope="module", params=["paper_config_a", "paper_config_b"])
def run(request):
    sc = scenario.shipped(request.param)
    return sc, sim.simulate(sc)


# measured per joint (this engine, 20 s runs): tracking RMS before / after the fault and largest error
# after it (rad), and the faulty joint's fault-estimate RMS (N m). The bounds are 1.5 x these: a 2x
# regression of any of them fails. The runs chatter (hard sgn) and are sensitive to rounding: a 1e-9 rad
# change of the initial state moves the max-type metrics by a few percent (docs/derivation.md).
MEASURED = {
    "paper_config_a": {"rmse_pre": [5.28e-5, 6.65e-5], "rmse_post": [5.21e-5, 1.48e-4],
                       "max_post": [1.63e-4, 4.76e-4], "estimate_rmse": 5.26},
    "paper_config_b": {"rmse_pre": [3.20e-5, 1.82e-5, 1.59e-4, 2.16e-4],
                       "rmse_post": [3.00e-5, 4.47e-5, 1.51e-4, 2.10e-4],
                       "max_post": [1.28e-4, 2.47e-4, 7.72e-4, 7.51e-4], "estimate_rmse": 3.85},
}
MARGIN = 1.5


def test_tracking_within_1_5x_the_measured_errors(run):
    """Tracking is recovered on every joint, to 1.5 x the measured errors (MEASURED), before and after the fault."""
    sc, tr = run
    assert tr.completed, tr.message
    m = MEASURED[sc.name]
    for i, j in enumerate(metrics.joint_metrics(tr)):
        assert j["tracking_rmse_pre"] <= MARGIN * m["rmse_pre"][i], j
        assert j["tracking_rmse_post"] <= MARGIN * m["rmse_post"][i], j
        assert j["tracking_max_post"] <= MARGIN * m["max_post"][i], j


def test_fault_estimate_error_within_1_5x_the_measured(run):
    sc, tr = run
    j = metrics.joint_metrics(tr)[sc.faults[0]["joint"] - 1]
    assert j["fault_estimate_rmse"] <= MARGIN * MEASURED[sc.name]["estimate_rmse"], j


def test_recorded_reference_is_eq65_or_eq66(run):
    """The recorded q_d is the paper's printed trajectory (tests/test_trajectory.py: PRINTED) at the
    recorded times, which are the controller samples k Ts."""
    from test_trajectory import PRINTED
    sc, tr = run
    np.testing.assert_allclose(tr.t, np.arange(tr.t.size) * sc.simulation["control_period"], rtol=0, atol=1e-12)
    assert tr.t[-1] == pytest.approx(20.0 - 1e-4)
    for i, qd in enumerate(PRINTED[sc.name]):
        want = np.array([qd(t) for t in tr.t])
        np.testing.assert_allclose(tr.q_d[:, i], want, rtol=0, atol=1e-14, err_msg=f"joint {i + 1}")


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

    Measured: 1.0014 (A) and 1.059 (B); the bounds allow twice the measured |gain - 1| and at least 0.01.
    A sign error in Eq (26) gives about -1, an estimate that loses the fault to delta-hat (Eq 24
    without D5) or misses the compensation drifts from 1.
    """
    sc, tr = run
    j = sc.faults[0]["joint"] - 1
    post = tr.t >= sc.faults[0]["onset"] + 1.0
    f, fh = tr.f_a[post, j], tr.f_a_hat[post, j]
    gain = (fh @ f) / (f @ f)
    allowed = {"paper_config_a": 0.01, "paper_config_b": 0.12}[sc.name]
    assert abs(gain - 1.0) < allowed, gain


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
    sc = scenario.shipped("paper_config_a").replace({"simulation.duration": 0.05, "faults[0].onset": 0.02})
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
        F = [friction_eq63(*b.plant.friction[i, :5], q[i], dq[i]) for i in range(2)]
        ddq = np.linalg.solve(M, tr.u[k] + tr.f_a[k] - np.array(F) - C @ dq - G)
        M1 = 0.6066 + 0.36          # M_11 at q2 = 0
        M2 = 0.1233
        Z1 = M[0, 1] * ddq[1] + (M[0, 0] - M1) * ddq[0] + C[0] @ dq + G[0] - (-23.52 * np.sin(q[0]))
        Z2 = M[1, 0] * ddq[0] + (M[1, 1] - M2) * ddq[1] + C[1] @ dq + G[1] - (-5.88 * np.sin(q[1]))
        np.testing.assert_allclose(tr.coupling[k], [Z1, Z2], rtol=1e-9, atol=1e-9)
