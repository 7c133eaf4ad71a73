"""Halving the plant step (controller period fixed) leaves configuration A's metrics within 5 %."""
from dftc.io import scenario
from dftc.studies.reproduce import STEP_TOLERANCE, step_check

# measured on 9 s of configuration A: the largest change under the halved step is 1.08 % (joint 2,
# tracking_rmse_pre); the rerun with the initial angles moved by 1e-9 rad spreads the metrics by up to
# 0.4 %. The bound is twice the measured change, well inside the 5 % that report.md states.
MEASURED_WORST = 0.0108


def test_config_a_metrics_do_not_hinge_on_the_step():
    sc = scenario.shipped("paper_config_a").with_simulation(duration=9.0)
    s = step_check(sc)
    assert len(s["halved"]["rows"]) == 15   # every numeric metric of both joints (settling time is null)
    bad = [r for r in s["halved"]["rows"] if r["relative_change"] >= STEP_TOLERANCE]
    assert not bad, bad
    assert s["passed"]
    assert s["worst"]["relative_change"] <= 2.0 * MEASURED_WORST, s["worst"]
