"""The reconfiguration report: every shipped arm keeps the paper's parameters; the report's numbers."""
import numpy as np

from dftc.studies import configurations
from dftc.io import scenario
from dftc.engine import sim
from dftc.analysis.metrics import run_metrics

from helpers import shortened


def test_every_listed_arm_ships_with_the_paper_parameters_and_a_middle_fault():
    paper = scenario.shipped("paper_config_a")
    ns = []
    for name in configurations.CHAINS:
        sc = scenario.shipped(name)
        assert configurations._same_parameters(sc, paper), name
        ns.append(sc.n_joints)
        if not name.startswith("paper_"):
            assert [f["joint"] for f in sc.faults] == [(sc.n_joints + 1) // 2]
    assert min(ns) == 2 and max(ns) == 7 and len(set(ns)) >= 5


def test_report_rows_carry_the_runs_numbers():
    sc = shortened(scenario.shipped("ur5_arm"), 2.5, onset=0.6)
    tr = sim.simulate(sc)
    m = run_metrics(tr)
    sat = configurations.saturation(sc, tr)
    # the shoulder of the UR5 meets its 150 N m effort limit, the wrist joints have 28 N m
    assert len(sat) == 6 and all(0.0 <= s <= 1.0 for s in sat)
    assert np.max(np.abs(tr.u[:, :3])) <= 150.0 and np.max(np.abs(tr.u[:, 3:])) <= 28.0
    text = configurations.report([{"scenario": sc, "metrics": m, "same_parameters": True, "saturation": sat}])
    row = next(line for line in text.splitlines() if line.startswith("| ur5_arm |"))
    fj = m["joints"][2]
    assert f"{fj['tracking_rmse_post']:.3g}, {fj['fault_estimate_nrmse']:.3g}" in row
    assert "URDF ur5 |" in row and "| 6 |" in row
