"""dftc robustness: its statistics, its calibration runs, and one short study end to end."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.stats import chi2

from dftc.analysis import fdi
from dftc.studies import robustness as R
from dftc.engine.batch import simulate_many
from dftc.io.scenario import ScenarioError, load
from dftc.studies.robustness_cases import TUNED_LEVELS
from dftc.studies.robustness_tuned import gains_view
from dftc.studies.tuned_gains import tuned_path


def _row(rng, completed=True, calibrated=True, **more):
    row = {"completed": completed, "calibrated": calibrated, "t_end": 20.0 if completed else float(rng.uniform(0, 5)),
           "faulty_joint": 1, "nrmse": float(rng.lognormal()), "tracking_faulty": float(rng.lognormal(-6)),
           "tracking_worst": float(rng.lognormal(-5)), "isolated_joint": int(rng.integers(1, 3)),
           "detection_delay": None if rng.random() < 0.3 else float(rng.uniform(0, 0.1)),
           "false_alarms": int(rng.integers(0, 3)), "monitored_s": 19.0}
    row.update(more)
    return row


def test_summary_statistics_match_numpy_on_synthetic_rows():
    rng = np.random.default_rng(7)
    rows = [_row(rng, completed=rng.random() > 0.2, calibrated=rng.random() > 0.1) for _ in range(57)]
    rows[3]["nrmse"] = None                          # a metric without samples is left out
    got = R.summarize_runs(rows)
    done = [r for r in rows if r["completed"]]
    judged = [r for r in done if r["calibrated"]]
    for key in ("nrmse", "tracking_faulty", "tracking_worst"):
        x = np.array([r[key] for r in done if r[key] is not None])
        assert got[key]["n"] == x.size
        assert got[key]["median"] == pytest.approx(np.median(x), rel=1e-15)
        assert got[key]["p90"] == pytest.approx(np.percentile(x, 90), rel=1e-15)
    d = np.array([r["detection_delay"] for r in judged if r["detection_delay"] is not None])
    assert got["detection_delay"]["median"] == pytest.approx(np.median(d), rel=1e-15)
    assert got["diverged"] == pytest.approx(np.mean([not r["completed"] for r in rows]))
    ok = [r["completed"] and r["calibrated"] and r["detection_delay"] is not None and r["isolated_joint"] == 1
          for r in rows]
    assert got["detected_isolated"] == pytest.approx(np.mean(ok))
    assert got["any_false_alarm"] == pytest.approx(np.mean([r["false_alarms"] > 0 for r in judged]))
    assert got["uncalibrated"] == sum(not r["calibrated"] for r in rows)
    assert R.quantiles([None, math.inf, float("nan")]) == {"n": 0, "median": None, "p90": None}


def test_poisson_interval_is_garwoods():
    # textbook values of the exact 95 % interval for k = 0 and k = 1 events in one unit of exposure
    assert R.poisson_interval(0, 1.0) == (0.0, pytest.approx(3.688879, rel=1e-6))
    lo, hi = R.poisson_interval(1, 1.0)
    assert lo == pytest.approx(0.0253178, rel=1e-5) and hi == pytest.approx(5.571643, rel=1e-6)
    lo, hi = R.poisson_interval(17, 2.5, level=0.9)
    assert lo == pytest.approx(chi2.ppf(0.05, 34) / 2 / 2.5, rel=1e-14)
    assert hi == pytest.approx(chi2.ppf(0.95, 36) / 2 / 2.5, rel=1e-14)
    rows = [_row(np.random.default_rng(k), false_alarms=k % 3, monitored_s=19.0) for k in range(40)]
    rows[0]["completed"] = False
    got = R.summarize_false_alarms(rows)
    ok = rows[1:]
    hours = 19.0 * len(ok) / 3600.0
    episodes = sum(r["false_alarms"] for r in ok)
    assert got["hours"] == pytest.approx(hours) and got["episodes"] == episodes and got["diverged"] == 1
    assert got["rate_per_hour"] == pytest.approx(episodes / hours)
    assert got["interval"] == pytest.approx(list(R.poisson_interval(episodes, hours)))
    assert got["any_false_alarm"] == pytest.approx(np.mean([r["false_alarms"] > 0 for r in ok]))


SMALL = R.Plan(seeds=2, bases=("paper_config_a", "library_incipient_a"), controllers=("dftc", "pid"), duration=2.5,
               divergence_seeds=1, diagnosis_seeds=1, false_alarm_runs=4, sweep_seeds=1, noise=(2.0,), mismatch=(0.0,),
               tuned_seeds=1, tuned_false_alarm_runs=2)


def test_calibration_runs_have_their_own_noise_and_are_shared():
    entries = R.plan_entries(SMALL)
    main = [e for e in entries if e.labels["study"] == "main"]
    for e in main:
        assert len(e.calibration) == 5 and e.run.faults
        assert {c.seed for c in e.calibration} == {e.run.seed}
        assert sorted(c.run for c in e.calibration) == [1, 2, 3, 4, 5] and e.run.run == 0
        assert all(not c.faults for c in e.calibration)
    by = {}
    for e in main:
        by.setdefault((e.labels["controller"], e.labels["observer"], e.labels["seed"]), []).append(e)
    for pair in by.values():
        a, b = pair                                   # the two configuration-A scenarios
        assert a.labels["scenario"] != b.labels["scenario"]
        assert [R.run_key(c) for c in a.calibration] == [R.run_key(c) for c in b.calibration]
        assert R.run_key(a.run) != R.run_key(b.run)
    keys = {R.run_key(c) for e in main for c in e.calibration}
    assert len(keys) == 2 * 3 * 2 * 5            # controllers x levels x seeds x calibration runs
    # the false-alarm runs are judged by the main study's calibration runs, and are none of them
    fa = [e for e in entries if e.labels["study"] == "false_alarm"]
    assert len(fa) == 3 * 4
    for e in fa:
        assert not e.run.faults and {R.run_key(c) for c in e.calibration} <= keys
        assert R.run_key(e.run) not in keys and e.run.run not in {c.run for c in e.calibration}
    assert sorted({e.run.run for e in fa}) == [0, 6]


def test_tuned_entries_carry_the_shipped_tuned_gains_and_the_control_rows(tmp_path):
    entries = R.tuned_entries(SMALL)
    tuned = [e for e in entries if e.labels["study"] == "tuned"]
    for e in tuned:
        c, lv = e.labels["controller"], e.labels["observer"]
        file = load(tuned_path("paper_config_a", c, lv)).given
        assert e.run.observer["level"] == lv and e.run.seed == 21 and len(e.calibration) == 5
        if e.labels["gains"] == "tuned":
            assert all(e.run.fdi[k] == v for k, v in file.get("fdi", {}).items() if k in ("margin", "filter"))
            if c == "dftc":
                assert all(e.run.controller[k] == file["controller"][k] for k in ("k2", "mu", "rho1", "rho2"))
            else:
                assert e.run.baselines["pid"]["bandwidth"] == file["baselines"]["pid"]["bandwidth"]
        elif c == "dftc":
            assert e.run.controller["k2"] == R.STUDY_GAINS["controller.k2"]
    assert any(e.run.controller["k2"] != R.STUDY_GAINS["controller.k2"] for e in tuned
               if e.labels["gains"] == "tuned" and e.labels["controller"] == "dftc")
    # the tuned and the study gains of one variant are different runs, with calibrations of their own,
    # except where its tune found no feasible trial (untuned: the study gains, the very same run) or its
    # best was trial 0, the file's own (the study) gains: the same run for a DFTC controller, and for a
    # baseline the same gains it uses (its [baselines] table and thresholds; the tuned file's unused
    # [controller] fields are the base's)
    from dftc.studies.tuned_gains import untuned
    keys, runs = {}, {}
    for e in tuned:
        keys.setdefault((e.labels["controller"], e.labels["observer"]), {})[e.labels["gains"]] = R.run_key(e.run)
        runs.setdefault((e.labels["controller"], e.labels["observer"]), {})[e.labels["gains"]] = e.run
    for (c, lv), k in keys.items():
        if f"paper_config_a__{c}__{lv}" in untuned():
            assert k["study"] == k["tuned"], (c, lv)
            continue
        trial_0 = "with trial 0's gains" in load(tuned_path("paper_config_a", c, lv)).description
        if c.startswith("dftc") or not trial_0:
            assert (k["study"] == k["tuned"]) == trial_0, (c, lv)
        else:
            st, tu = runs[(c, lv)]["study"], runs[(c, lv)]["tuned"]
            assert st.baselines == tu.baselines and st.fdi == tu.fdi and st.observer == tu.observer, (c, lv)
    assert sum(k["study"] != k["tuned"] for k in keys.values()) >= len(keys) // 2
    # every part removed together is the union of the cases; the preset off keeps the rate
    together = R.DIAGNOSIS_CASES["every part removed"]
    assert together["sensors.delay"] == 0 and together["actuators.bandwidth"] == 0.0
    assert together["uncertainty.payload_mass"] == 0.0 and together["sensors.velocity"] == "measured"
    off = R.study_variant(R.realistic("paper_config_a"), "dftc", "local", 1, changes=R.DIAGNOSIS_CASES["preset off"])
    assert off.preset == "ideal" and off.simulation["control_period"] == R.CONTROL_PERIOD and off.is_ideal()
    with pytest.raises(ScenarioError, match="no tuned gains for arm paper_config_a, controller dftc"):
        R.tuned_entries(R.Plan(bases=("paper_config_a",), tuned=str(tmp_path)))


def test_a_short_study_end_to_end(tmp_path):
    doc = R.robustness(tmp_path / "out", docs_dir=tmp_path / "docs", threads=1, _plan=SMALL)
    saved = json.loads((tmp_path / "out" / "robustness.json").read_text())
    rows = saved["rows"]
    assert len(rows) == saved["meta"]["rows"] == len(doc["rows"])
    count = lambda study: sum(r["study"] == study for r in rows)      # noqa: E731
    assert count("main") == 2 * 2 * 3 * 2
    assert count("practical_as_is") == 2 * 3 * 1
    assert count("adaptation") == 1 * 2 * 2
    assert count("false_alarm") == 3 * 4
    assert count("noise_sweep") == count("mismatch_sweep") == 1 * 3 * 1
    assert count("diagnosis") == 3 * len(R.DIAGNOSIS_CASES) * 1      # dftc at every level of paper_config_a
    # the shipped tuned gains against the study gains on paper_config_a, seed 21, every built-in level
    assert count("tuned") == 2 * len(TUNED_LEVELS) * 2 * 1
    assert count("false_alarm_tuned") == len(TUNED_LEVELS) * 2
    assert {r["seed"] for r in rows if r["study"] in ("tuned", "false_alarm_tuned")} == {21}
    tuned_view = gains_view(saved, "tuned")
    assert {r["observer"] for r in tuned_view.s["false_alarm"]} == set(TUNED_LEVELS)
    assert len(tuned_view.s["main"]) == 2 * len(TUNED_LEVELS)
    text = (tmp_path / "docs" / "ROBUSTNESS.md").read_text()
    assert "## After tuning" in text and "### False alarms with the tuned gains" in text
    # calibration runs: the two configuration-A scenarios share theirs; each sweep point has its own
    # the tuned study's: 5 per (variant, gains) with a distinct run; its fault-free hours share them
    tuned_cal = {R.run_key(c) for e in R.tuned_entries(SMALL) for c in e.calibration}
    assert len(tuned_cal) == 5 * len({R.run_key(e.run) for e in R.tuned_entries(SMALL) if e.labels["study"] == "tuned"})
    assert saved["meta"]["calibration_runs_simulated"] == 2 * 3 * 2 * 5 + 2 * 3 * 1 * 5 + len(tuned_cal)
    for r in rows:
        if r["completed"] and r["study"] not in ("false_alarm", "false_alarm_tuned"):
            for key in ("nrmse", "tracking_faulty", "tracking_worst"):
                assert isinstance(r[key], float) and math.isfinite(r[key]), (r["study"], key)
        if r["calibrated"]:
            assert all(math.isfinite(x) and x >= 0.1 for x in r["thresholds"])
    # the dftc runs at the decentralized levels complete: the study gains hold at 1 kHz
    assert all(r["completed"] for r in rows if r["study"] == "main" and r["controller"] == "dftc"
               and r["observer"] != "model_based")
    # the practical regime as it is diverges within the first second
    assert all(not r["completed"] and r["t_end"] < 1.0 for r in rows if r["study"] == "practical_as_is")
    assert (tmp_path / "docs" / "ROBUSTNESS.md").read_text().startswith("# Robustness")
    assert (tmp_path / "docs" / "figures" / "robustness_sweeps.png").stat().st_size > 10_000
    # one row against fdi.report on its own runs, simulated again
    e = next(e for e in R.plan_entries(SMALL) if e.labels["study"] == "main" and e.labels["observer"] == "torque_sensor"
             and e.labels["controller"] == "dftc" and e.labels["seed"] == 2)
    tr, *cal = simulate_many([e.run, *e.calibration], threads=1)
    rep = fdi.report(tr, cal, e.run.fdi)
    row = next(r for r in rows if r["study"] == "main" and all(r[k] == v for k, v in e.labels.items()))
    assert row["thresholds"] == rep["thresholds"]
    assert row["detection_delay"] == rep["joints"][0]["detection_delay"] is not None
    assert row["isolated_joint"] == rep["isolated_joint"] == 1
    assert row["false_alarms"] == rep["false_alarms"]
