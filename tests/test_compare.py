"""dftc compare (rows, CSV, figure, CLI) and the evaluation document, on a shortened paper_config_a."""
from __future__ import annotations

import contextlib
import csv
import io
import json
import math

import numpy as np
import pytest

from dftc import cli
from dftc.analysis import fdi
from dftc.studies.compare import HEAD, NO_REGIME, TAIL, columns, explained_share, variant_of, variants
from dftc.studies.evaluation import LIBRARY, SCENARIOS, advice, document, goals
from dftc.analysis.metrics import SETTLE_FROM, joint_metrics
from dftc.io.scenario import SHIPPED, load, shipped
from dftc.engine.sim import simulate

from helpers import run_main, to_toml

ONSET = 1.5
DURATION = 3.0      # post window [2.5 s, 3 s]
CENTRALIZED = ("model_based", "momentum", "truth")   # the observer levels handed a value by the centralized unit


def short_raw() -> dict:
    return shipped("paper_config_a").replace({"simulation.duration": DURATION, "faults[0].onset": ONSET,
                                              "name": "short_a"}).to_dict()


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    """``dftc compare`` of the short scenario through the CLI: (exit code, stdout, out dir, scenario)."""
    d = tmp_path_factory.mktemp("compare")
    path = d / "short_a.toml"
    path.write_text(to_toml(short_raw()), encoding="utf-8")
    buf_out, buf_err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buf_out), contextlib.redirect_stderr(buf_err):   # capsys is per test
        code = cli.main(["compare", str(path), "--out", str(d / "out"), "--threads", "1"])
    return code, buf_out.getvalue(), buf_err.getvalue(), d / "out", load(path)


def _rows(out_dir):
    return json.loads((out_dir / "comparison.json").read_text())["rows"]


# ----------------------------------------------------------------------------- the variants

def test_variants_are_35_with_the_regime_only_on_dftc():
    vs = variants()        # 7 controller x regime pairs x 5 observer levels
    assert len(vs) == 35 and len(set(vs)) == 35
    for c, r, o in vs:
        assert (r in ("paper", "practical")) == c.startswith("dftc")
        assert r != NO_REGIME or not c.startswith("dftc")


def test_explained_share_cases():
    rng = np.random.default_rng(1)
    z = rng.normal(size=500)
    assert explained_share(3.0 * z, z) == pytest.approx(1.0, abs=1e-12)
    assert explained_share(-0.5 * z, z) == pytest.approx(1.0, abs=1e-12)
    assert explained_share(np.zeros(10), rng.normal(size=10)) is None
    assert explained_share(rng.normal(size=10), np.zeros(10)) == 0.0
    for _ in range(20):
        s = explained_share(rng.normal(size=50), rng.normal(size=50))
        assert 0.0 <= s <= 1.0
    # err = beta z + w with w orthogonal to z: the share is |beta z|^2 / |err|^2
    w = rng.normal(size=500)
    w -= (w @ z) / (z @ z) * z
    err = 2.0 * z + w
    assert explained_share(err, z) == pytest.approx((4.0 * z @ z) / (err @ err), rel=1e-12)


# ----------------------------------------------------------------------------- rows and files

def test_cli_compare_exits_0_and_prints_the_summary(compared):
    code, out, err, d, sc = compared
    assert code == 0, err
    assert "max transient [rad]" in out and "detection delay [s]" in out
    # one summary line per variant for the single faulty joint
    assert sum(1 for line in out.splitlines() if line.split()[:1] and line.split()[0] in
               ("dftc", "dftc_nocomp", "pid", "computed_torque", "smc")) == 35


def test_csv_columns_and_rows(compared):
    _, _, _, d, sc = compared
    with open(d / "comparison.csv", newline="", encoding="utf-8") as fh:
        table = list(csv.reader(fh))
    keys = list(joint_metrics(simulate(variant_of(sc, "pid", NO_REGIME, "local")))[0])
    expected = [*HEAD, *(k for k in keys if k not in ("joint", "faulty")), *TAIL]
    assert table[0] == expected == columns(keys)
    assert len(table) - 1 == 35 * sc.n_joints
    rows = _rows(d)
    assert json.loads((d / "comparison.json").read_text())["scenario"] == "short_a"
    assert len(rows) == 35 * sc.n_joints
    for cells, row in zip(table[1:], rows):
        assert list(row) == expected
        for c, v in zip(expected, cells):
            want = row[c]
            if want is None:
                assert v == ""
            elif isinstance(want, bool):
                assert v == ("true" if want else "false")
            elif isinstance(want, (int, float)):
                assert float(v) == want          # full precision
            else:
                assert v == want
    for row in rows:
        assert row["decentralized"] == (row["observer"] not in CENTRALIZED and row["controller"] != "computed_torque")


def _same(a, b):
    if isinstance(b, float) and not math.isfinite(b):
        return a is None
    return a == b


def test_rows_equal_the_variants_run_alone(compared):
    _, _, _, d, sc = compared
    rows = _rows(d)
    n = sc.n_joints
    for k, (controller, regime, observer) in enumerate(variants()):
        got = rows[k * n:(k + 1) * n]
        assert all((r["controller"], r["regime"], r["observer"]) == (controller, regime, observer) for r in got)
        tr = simulate(variant_of(sc, controller, regime, observer))
        tw = simulate(variant_of(sc, controller, regime, observer, faults=False))
        for r, m in zip(got, joint_metrics(tr)):
            for key, value in m.items():
                assert _same(r[key], value), (controller, regime, observer, key, r[key], value)
        # tracking_max_transient, recomputed from the trace
        win = (tr.t >= ONSET) & (tr.t <= ONSET + 1.0)
        e = np.abs(tr.q_d - tr.q)[win]
        settled = tr.t >= SETTLE_FROM
        after = tr.t >= ONSET
        peak = np.max(np.abs(tr.f_a[after]))
        rep = fdi.report(tr, tw, sc.fdi)
        for i, r in enumerate(got):
            assert r["tracking_max_transient"] == float(np.max(e[:, i]))
            pre, post = r["tracking_rmse_pre"], r["tracking_rmse_post"]
            assert r["post_pre_ratio"] == pytest.approx(post / pre, rel=1e-12)
            ew = (tw.q_d - tw.q)[:, i]
            free = np.sqrt(np.mean(ew[tw.t >= ONSET + 1.0] ** 2)) / np.sqrt(
                np.mean(ew[(tw.t >= SETTLE_FROM) & (tw.t < ONSET)] ** 2))
            assert r["post_pre_ratio_fault_free"] == pytest.approx(free, rel=1e-12)
            err = tr.f_a_hat[settled, i] - tr.f_a[settled, i]
            assert r["coupling_explained"] == explained_share(err, tr.coupling[settled, i])
            assert r["coupling_explained"] is None or 0.0 <= r["coupling_explained"] <= 1.0
            assert r["detection_delay"] == rep["joints"][i]["detection_delay"]   # each joint's own
            if r["faulty"]:
                assert r["false_estimate_ratio"] is None
            else:
                assert r["detection_delay"] is None
                assert r["false_estimate_ratio"] == pytest.approx(np.max(np.abs(tr.f_a_hat[after, i])) / peak,
                                                                  rel=1e-12)
            assert r["isolated_joint"] == rep["isolated_joint"]
            assert r["false_alarms"] == rep["false_alarms"]
            assert r["completed"] is True


def test_figure_is_written(compared):
    _, _, _, d, _ = compared
    png = d / "comparison.png"
    assert png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ----------------------------------------------------------------------------- CLI errors

def test_cli_compare_missing_file(tmp_path, capsys):
    code, _, err = run_main(["compare", tmp_path / "nope.toml", "--out", tmp_path / "o"], capsys)
    assert code == 2
    lines = err.splitlines()
    assert len(lines) == 1 and "Traceback" not in err and "cannot read file" in lines[0]


def test_cli_compare_needs_a_fault(tmp_path, capsys):
    raw = short_raw()
    raw["faults"] = []
    path = tmp_path / "healthy.toml"
    path.write_text(to_toml(raw), encoding="utf-8")
    code, _, err = run_main(["compare", path, "--out", tmp_path / "o"], capsys)
    assert code == 2
    assert err.splitlines() == ["dftc: error: faults: compare needs at least one fault"]
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- library scenarios

def test_library_scenarios_are_paper_a_with_another_fault():
    paper = shipped("paper_config_a").to_dict()
    kinds = set()
    assert set(LIBRARY) <= set(SHIPPED) and set(LIBRARY) <= set(SCENARIOS)
    for name in LIBRARY:
        raw = shipped(name).to_dict()
        assert raw["name"] == name and raw["description"] != paper["description"]
        assert len(raw["faults"]) == 1 and raw["faults"][0]["joint"] == 1
        kinds.add(raw["faults"][0]["kind"])
        for key in set(paper) - {"name", "description", "faults"}:
            assert raw[key] == paper[key], (name, key)
    assert {"incipient", "intermittent"} <= kinds and kinds & {"stuck", "loss_of_effectiveness"}


# ----------------------------------------------------------------------------- the document

def fake_rows(n=2, faulty=1, **faulty_values) -> list[dict]:
    """Rows of a made-up comparison: every variant meets every goal unless overridden.
    ``faulty_values``: {"controller/regime/observer": {column: value}} for the faulty joint."""
    rows = []
    for c, r, o in variants():
        for j in range(1, n + 1):
            f = j == faulty
            row = {"controller": c, "regime": r, "observer": o,
                   "decentralized": o not in CENTRALIZED and c != "computed_torque", "joint": j, "faulty": f,
                   "fault_onset": 6.0 if f else None, "tracking_rmse_pre": 1e-4, "tracking_rmse_post": 1e-4,
                   "tracking_max_post": 2e-4, "fault_estimate_rmse": 0.1, "fault_estimate_nrmse": 0.01 if f else None,
                   "fault_settling_time": 0.05 if f else None, "coupling_rms": 3.0, "torque_rms": 10.0,
                   "torque_tv": 100.0 if r == "practical" else 1e6,
                   "tracking_max_transient": 1e-4 if c == "dftc" else 1e-3,
                   "detection_delay": 0.01, "isolated_joint": faulty, "false_alarms": 0,
                   "post_pre_ratio": 1.0, "post_pre_ratio_fault_free": 1.1, "coupling_explained": 0.9,
                   "false_estimate_ratio": None if f else 0.01, "completed": True}
            if f:
                row.update(faulty_values.get(f"{c}/{r}/{o}", {}))
            rows.append(row)
    return rows


def test_goals_met_and_not_met_on_made_up_rows():
    good = goals({"paper_config_a": fake_rows(), "paper_config_b": fake_rows(n=4)})
    assert len(good) == 2 * (6 + 6 + 2) and all(g["met"] for g in good)
    bad_b = fake_rows(n=4, **{
        "dftc/paper/torque_sensor": {"fault_estimate_nrmse": 0.06, "detection_delay": 0.051, "isolated_joint": 2},
        "dftc/practical/torque_sensor": {"fault_settling_time": None, "false_alarms": 1, "torque_tv": 2e6},
        "dftc_nocomp/practical/torque_sensor": {"tracking_max_transient": 2.9e-4}})
    for r in bad_b:     # one healthy joint's false estimate at the goal (not below it)
        if r["joint"] == 3 and (r["controller"], r["regime"], r["observer"]) == ("dftc", "paper", "torque_sensor"):
            r["false_estimate_ratio"] = 0.05
    gs = goals({"paper_config_a": fake_rows(), "paper_config_b": bad_b})
    failed = {(g["scenario"], g["variant"], g["criterion"].split(":")[-1].split()[0]) for g in gs if not g["met"]}
    assert all(g["met"] for g in gs if g["scenario"] == "paper_config_a")
    assert failed == {
        ("paper_config_b", "dftc paper, torque_sensor", "fault_estimate_nrmse"),
        ("paper_config_b", "dftc paper, torque_sensor", "max"),
        ("paper_config_b", "dftc paper, torque_sensor", "detection_delay"),
        ("paper_config_b", "dftc paper, torque_sensor", "isolated_joint"),
        ("paper_config_b", "dftc practical, torque_sensor", "fault_settling_time"),
        ("paper_config_b", "dftc practical, torque_sensor", "false_alarms"),
        ("paper_config_b", "dftc / dftc_nocomp, practical, torque_sensor", "tracking_max_transient"),
        ("paper_config_b", "dftc practical / dftc paper, torque_sensor", "torque_tv"),
    }
    measured = {(g["variant"], g["criterion"]): g["measured"] for g in gs if g["scenario"] == "paper_config_b"}
    assert measured[("dftc / dftc_nocomp, practical, torque_sensor",
                     "joint 1: tracking_max_transient ratio ≤ 1/3")] == pytest.approx(1e-4 / 2.9e-4)


def test_document_from_made_up_rows():
    results = {"paper_config_a": fake_rows(), "paper_config_b": fake_rows(n=4, **{
        "dftc/paper/torque_sensor": {"fault_estimate_nrmse": 0.5}}), "library_incipient_a": fake_rows()}
    text = document(results)
    assert text.startswith("# Evaluation")
    assert "make evaluation" in text and "dftc evaluate --out out/evaluation --docs docs" in text
    assert "## Choosing a controller for a modular arm" in text
    assert "`computed_torque`, **centralized**" in text and "`model_based`, **centralized**" in text
    assert "27 of 28 criteria met" in text
    assert text.count("**not met**") == 1
    for name in results:
        assert f"### {name}" in text and f"]({name}/comparison.png)" in text
    assert "](figures/evaluation/paper_config_b.png)" in document(results, image=lambda n: f"figures/evaluation/{n}.png")
    # the advice follows the rows: dftc has the smallest made-up transient
    lines = advice(results)
    assert any(s.startswith("Smallest faulty-joint transient") and "dftc paper, local (0.0001 rad)" in s
               for s in lines)
    assert any("reaches NRMSE ≤ 0.05 in 6 of 6 runs with the local observer and in 5 of 6 with the torque sensor"
               in s for s in lines)


def test_goals_and_advice_judge_every_faulty_joint():
    """paper_config_b with faults on joints 1 (6 s) and 3 (8 s): each faulty joint has its own goals,
    isolation is judged against the first fault, and the advice counts faulty joints."""
    rows = fake_rows(n=4)
    for r in rows:
        if r["joint"] == 3:
            r.update({"faulty": True, "fault_onset": 8.0, "false_estimate_ratio": None,
                      "fault_estimate_nrmse": 0.01, "fault_settling_time": 0.05})
            if (r["controller"], r["regime"], r["observer"]) == ("dftc", "practical", "torque_sensor"):
                r["detection_delay"] = 0.07
    results = {"paper_config_a": fake_rows(), "paper_config_b": rows}
    gs = [g for g in goals(results) if g["scenario"] == "paper_config_b"]
    assert len(gs) == 6 + 6 + 2 + 2 * 2 + 2 * 1 + 2        # per faulty joint: 2 x 2 estimate, 2 delay, 2 regime
    assert {g["criterion"] for g in gs if not g["met"]} == {"joint 3: detection_delay ≤ 0.05 s"}
    assert [g["criterion"] for g in gs if g["criterion"].startswith("isolated")] == ["isolated_joint = 1"] * 2
    lines = advice(results)
    assert any("on 3 of 3 faulty joints" in s for s in lines), lines
    assert any(s.startswith("Smallest faulty-joint transient") and "paper_config_b joint 3: " in s for s in lines)
    assert any(s.startswith("Detection within 0.05 s") and "torque_sensor): 2 of 3 faulty joints" in s for s in lines)
