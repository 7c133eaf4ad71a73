"""report.md: every verdict follows the numbers under it (made-up metrics, no simulation)."""
from __future__ import annotations

import re

from dftc.studies.report import INDEPENDENCE_BAND, write_report
from dftc.studies.reproduce import STEP_TOLERANCE, Reproduction
from dftc.io.scenario import shipped

WINDOWS = [{"joint": 1, "pre": [1.0, 6.0], "post": [7.0, None], "transient": [6.0, 7.0]},
           {"joint": 2, "pre": [1.0, 6.0], "post": [7.0, None], "transient": [6.0, 7.0]}]


def joint(j, faulty, **v):
    m = {"joint": j, "faulty": faulty, "fault_onset": 6.0 if faulty else None, "tracking_rmse_pre": 5e-5,
         "tracking_rmse_post": 5e-5, "tracking_max_post": 2e-4, "fault_estimate_rmse": 0.1,
         "fault_estimate_nrmse": 0.01 if faulty else None, "fault_settling_time": 0.05 if faulty else None,
         "coupling_rms": 3.0, "torque_rms": 10.0, "torque_tv": 100.0}
    m.update(v)
    return m


def run(joints, windows=WINDOWS, completed=True):
    return {"dt": 1e-4, "control_period": 1e-4, "duration": 20.0, "completed": completed, "wall_time_s": 0.4,
            "steps_per_second": 5e5, "windows": windows, "joints": joints}


def step(change):
    return {"worst": {"metric": "tracking_rmse_post", "joint": 2, "base": 1.0, "other": 1.0 + change,
                      "relative_change": change},
            "quartered_same_metric": {"relative_change": change / 2}, "spread_of_worst": 0.001,
            "largest_spread": {"metric": "torque_tv", "joint": 1, "relative_change": 0.002}}


def reproduction(healthy_post=5e-5, free_post=5e-5, free_windows=WINDOWS, steps=(0.01,), **faulty) -> Reproduction:
    names = ["paper_config_a", "paper_config_b"][:len(steps)]
    res = Reproduction({}, {}, {}, {})
    for n, change in zip(names, steps):
        res.metrics[n] = run([joint(1, True, **faulty), joint(2, False, tracking_rmse_post=healthy_post)])
        res.fault_free[n] = run([joint(1, False, tracking_rmse_post=free_post), joint(2, False, tracking_rmse_post=free_post)],
                                windows=free_windows)
        res.scenarios[n] = shipped(n)
        res.step[n] = step(change)
    return res


def section(text, title):
    start = text.index(title)
    nxt = text.find("\n## ", start + 1)
    return text[start:nxt if nxt >= 0 else None]


def test_step_verdict_follows_the_table(tmp_path):
    text = write_report(reproduction(steps=(0.01, 0.0984)), tmp_path / "r.md")
    s = section(text, "## Dependence on the integration step")
    assert "do not hinge" not in s
    assert "| False |" in s and "| True |" in s
    assert ("Verdict: the results depend on the step on paper_config_b, where halving it changes "
            "tracking_rmse_post of joint 2 by 9.84% (quartering it: 4.92%); halving it changes every metric "
            "by less than 5% on paper_config_a.") in s
    text = write_report(reproduction(steps=(0.01, 0.02)), tmp_path / "r.md")
    s = section(text, "## Dependence on the integration step")
    assert "Verdict: the results do not hinge on the step: halving it changes every metric by less than 5% on " \
           "paper_config_a, paper_config_b." in s
    assert "| False |" not in s


def test_a_change_at_the_tolerance_fails_the_step_check(tmp_path):
    text = write_report(reproduction(steps=(STEP_TOLERANCE,)), tmp_path / "r.md")
    assert "results depend on the step on paper_config_a" in text and "| False |" in text


def test_claim_3_compares_over_the_same_windows(tmp_path):
    inside = 1.0 + INDEPENDENCE_BAND - 0.01
    text = write_report(reproduction(healthy_post=inside * 4e-5, free_post=4e-5), tmp_path / "r.md")
    s = section(text, "## Claim 3")
    row = re.search(r"\| paper_config_a \| 2 \| (\S+) \| (\S+) \| (\S+) \|", s)
    assert row.groups() == (f"{inside * 4e-5 / 5e-5:.3g}", "0.8", f"{inside:.3g}")
    assert "Verdict: **holds**." in s
    at_band = write_report(reproduction(healthy_post=(1.0 + INDEPENDENCE_BAND) * 4e-5, free_post=4e-5),
                           tmp_path / "r.md")
    assert "Verdict: **does not hold**." in section(at_band, "## Claim 3")
    # fault-free metrics over their own windows ([1 s, end]) are not compared
    own = [{"joint": j, "pre": [1.0, None], "post": [1.0, None], "transient": None} for j in (1, 2)]
    s = section(write_report(reproduction(free_windows=own), tmp_path / "r.md"), "## Claim 3")
    assert "are not over the faulty run's windows" in s and "Verdict: **does not hold**." in s
    assert "| paper_config_a | 2 | 1 | n/a | n/a |" in s


def test_claim_1_and_2_verdicts_and_missing_values(tmp_path):
    text = write_report(reproduction(), tmp_path / "r.md")
    assert "Verdict: **holds** with observer level local and regime paper." in section(text, "## Claim 1")
    assert "### The coupling torque each observer sees" in text and "### Why" not in text
    assert "Verdict: **holds**." in section(text, "## Claim 2")
    text = write_report(reproduction(fault_settling_time=None, tracking_rmse_post=None), tmp_path / "r.md")
    assert "Verdict: **does not hold** with" in section(text, "## Claim 1")
    assert "### Why: the observer cannot tell its own fault from the coupling torque" in text
    assert "Verdict: **does not hold**." in section(text, "## Claim 2")
    assert "| paper_config_a | 1 | True | 5e-05 | n/a | 0.0002 |" in text
    # the settling bound is inclusive, like the NRMSE bound
    text = write_report(reproduction(fault_settling_time=0.2, fault_estimate_nrmse=0.05), tmp_path / "r.md")
    assert "Verdict: **holds** with" in section(text, "## Claim 1")


def test_a_run_that_did_not_complete_fails_its_claims(tmp_path):
    res = reproduction()
    res.metrics["paper_config_a"]["completed"] = False
    text = write_report(res, tmp_path / "r.md")
    assert "Verdict: **does not hold**" in section(text, "## Claim 1")
    assert "Verdict: **does not hold**." in section(text, "## Claim 2")
    assert "Verdict: **does not hold**." in section(text, "## Claim 3")


def test_the_report_states_the_windows(tmp_path):
    text = write_report(reproduction(), tmp_path / "r.md")
    assert "post = [own onset + 1 s, end] for a faulty joint and [last onset + 1 s, end] for a healthy one" in text
