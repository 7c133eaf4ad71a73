"""What `dftc run` prints (the per-joint table) and dftc.detect / dftc.metrics(detection=True): the
same numbers as metrics.json; runs on different arms in one command run one batch after the other."""
from __future__ import annotations

import json

import pytest

import dftc
from dftc.io.trace import Trace
from dftc.studies.results import HEADER

from conftest import run_cli


def _short(name="short_a", **changes):
    base = {"simulation.duration": 3.0, "faults[0].onset": 1.5, "faults[0].expression": "40", "name": name}
    return dftc.load("paper_config_a").replace({**base, **changes})


def _run(tmp_path, scenarios, *options):
    paths = [sc.save(tmp_path / f"{sc.name}.toml") for sc in scenarios]
    res = run_cli(["run", *paths, "--out", tmp_path / "out", "--no-figures", *options])
    assert res.code == 0, res.err
    return res, [json.loads((tmp_path / "out" / sc.name / "metrics.json").read_text()) for sc in scenarios]


def _table(out: str, name: str) -> list[list[str]]:
    """The rows of the table printed after the line of run ``name``, split at runs of 2+ spaces."""
    import re
    lines = out.splitlines()
    at = next(k for k, line in enumerate(lines) if line.startswith(f"{name}: "))
    assert re.split(r"\s{2,}", lines[at + 1]) == HEADER
    rows = []
    for line in lines[at + 2:]:
        if not line[:1].isdigit():
            break
        rows.append(re.split(r"\s{2,}", line))
    return rows


@pytest.mark.parametrize("every", [1, 10])
def test_detect_is_what_dftc_run_writes(tmp_path, every):
    sc = _short(f"short_a{every}", **{"simulation.record_every": every})
    res, (m,) = _run(tmp_path, [sc])
    trace = dftc.simulate(sc)
    det = dftc.detect(trace)
    assert det == m["detection"]
    assert det["isolated_joint"] == 1 and det["false_alarms"] == 0 and det["calibration_runs"] == 1
    assert det["joints"][0]["first_alarm"] == pytest.approx(1.508, abs=1e-9)     # a control sample, not a record one
    assert det["joints"][0]["detection_delay"] == pytest.approx(0.008, abs=1e-9) and det["joints"][1]["first_alarm"] is None
    assert dftc.metrics(trace, detection=True)["detection"] == det
    assert dftc.metrics(trace)["joints"] == m["joints"] and "detection" not in dftc.metrics(trace)
    saved = Trace.load(tmp_path / "out" / sc.name / "trace.npz")
    assert dftc.detect(saved) == det and dftc.loads(saved.scenario_toml) == sc


def test_detect_of_a_noisy_run_uses_its_five_calibration_runs_as_dftc_run_does(tmp_path):
    sc = dftc.load("realistic_config_a").replace({"simulation.duration": 3.0, "faults[0].onset": 1.5,
                                                  "faults[0].expression": "40", "name": "noisy"})
    _, (m,) = _run(tmp_path, [sc])
    det = dftc.detect(dftc.simulate(sc))
    assert det == m["detection"] and det["calibration_runs"] == 5 and det["isolated_joint"] == 1
    one = dftc.detect(dftc.simulate(sc.replace("fdi.calibration_runs", 1)))
    assert one["thresholds"] != det["thresholds"]           # the noise of five runs sets other thresholds
    assert all(a <= b for a, b in zip(one["thresholds"], det["thresholds"]))   # the largest residual of five


def test_detect_needs_the_scenario_of_a_bare_trace_and_says_so():
    sc = _short()
    trace = dftc.simulate(sc)
    trace.ran = None                  # as a trace.npz written without its scenario
    with pytest.raises(ValueError, match="does not carry its scenario"):
        dftc.detect(trace)
    assert dftc.detect(trace, sc)["thresholds"][0] == pytest.approx(13.53, rel=1e-3)
    assert dftc.metrics(trace, detection=True, scenario=sc)["detection"] == dftc.detect(trace, sc)
    clean = dftc.detect(dftc.simulate(sc.replace("faults", [])))
    assert set(clean) == {"skipped", "settings"} and "no fault" in clean["skipped"]


def test_the_table_shows_the_numbers_of_metrics_json(tmp_path):
    sc = _short()
    res, (m,) = _run(tmp_path, [sc])
    rows = _table(res.out, sc.name)
    det = m["detection"]
    assert len(rows) == 2
    for row, j, dj in zip(rows, m["joints"], det["joints"]):
        assert row[0] == str(j["joint"])
        assert row[2] == f"{j['tracking_rmse_pre']:.4g}" and row[3] == f"{j['tracking_rmse_post']:.4g}"
    assert rows[0][1] == "1.5 s" and rows[0][4] == f"{m['joints'][0]['fault_estimate_nrmse']:.4g}"
    assert rows[0][5] == f"{det['joints'][0]['detection_delay']:.4g}" == "0.008"
    assert rows[0][6] == "1.508 (isolated)"
    assert rows[1][1:2] == ["—"] and rows[1][4:] == ["— healthy joint", "— healthy joint", "— none"]
    assert "isolated joint: 1; false alarms: 0; thresholds from 1 fault-free run" in res.out
    quiet, _ = _run(tmp_path, [sc], "--quiet")
    assert "RMSE pre" not in quiet.out and f"{sc.name}: 3 s simulated" in quiet.out


def test_undefined_values_say_why(tmp_path):
    clean = _short("clean").replace("faults", [])
    late = _short("late", **{"faults[0].onset": 2.5})
    res, (mc, ml) = _run(tmp_path, [clean, late])
    c, late_rows = _table(res.out, "clean"), _table(res.out, "late")
    assert c[0][4:] == ["— no fault", "— no fault", "— no fault"] and c[0][2] == f"{mc['joints'][0]['tracking_rmse_pre']:.4g}"
    assert ml["joints"][0]["tracking_rmse_post"] is None
    assert late_rows[0][3] == "— run ends before 3.5 s" and late_rows[0][4] == "— run ends before 3.5 s"
    assert late_rows[0][2] == f"{ml['joints'][0]['tracking_rmse_pre']:.4g}"
    off, _ = _run(tmp_path, [late], "--no-detection")
    assert _table(off.out, "late")[0][5] == "— not run (--no-detection)"


def test_a_diverged_run_says_so_in_its_table(tmp_path):
    boom = _short("boom", **{"faults[0].expression": "1e9*t"})
    path = boom.save(tmp_path / "boom.toml")
    res = run_cli(["run", path, "--out", tmp_path / "out", "--no-figures"])
    assert res.code == 1 and "dftc: boom: diverged at t = " in res.err
    rows = _table(res.out, "boom")
    assert rows[0][3:6] == ["— diverged", "— diverged", "— not detected"] and rows[1][3] == "— diverged"
    assert "isolated joint: — no alarm after the onset; false alarms: 0" in res.out


def test_files_on_different_arms_run_one_batch_after_the_other(tmp_path):
    a = _short("on_a")
    b = dftc.load("paper_config_b").replace({"simulation.duration": 2.0, "faults[0].onset": 1.2, "name": "on_b"})
    res, (ma, mb) = _run(tmp_path, [a, b], "--threads", "1")
    assert res.out.count("batch of") == 2 and "one batch runs one arm" not in res.err
    for sc, m in ((a, ma), (b, mb)):
        trace = dftc.simulate(sc)
        assert m["joints"] == dftc.metrics(trace)["joints"]          # bit-identical to the run alone
        assert m["detection"] == dftc.detect(trace)
    assert len(mb["joints"]) == dftc.load("paper_config_b").n_joints and len(ma["joints"]) == 2
