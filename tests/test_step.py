"""Halving the plant step (controller period fixed) leaves configuration A's metrics within 5 %."""
from dftc import scenario
from dftc.reproduce import STEP_TOLERANCE, step_check


def test_config_a_metrics_do_not_hinge_on_the_step():
    sc = scenario.shipped("paper_config_a").with_simulation(duration=9.0)
    s = step_check(sc)
    assert len(s["halved"]["rows"]) == 15   # every numeric metric of both joints (settling time is null)
    bad = [r for r in s["halved"]["rows"] if r["relative_change"] >= STEP_TOLERANCE]
    assert not bad, bad
    assert s["passed"]
