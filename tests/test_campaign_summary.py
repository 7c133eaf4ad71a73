"""A campaign's summary (rates, intervals, the envelope), its heatmaps and its report, on synthetic rows."""
from __future__ import annotations

import json
import math
import random

import numpy as np
import pyarrow as pa
import pytest
from scipy.stats import binomtest, chi2

from dftc.studies.campaign import columns, heatmap, report, summary as S

META = {"campaign": "synthetic", "recovery": {"time": 2.0, "tolerance": 0.05},
        "breakdown": ["base", "controller", "observer", "fault_kind", "fault_magnitude", "fault_joint"],
        "severity": {"bias": 1, "saturation": -1}, "envelope_level": 0.95,
        "magnitude_parameter": {"bias": "value", "saturation": "limit", "loss_of_effectiveness": "k"},
        "command": "make campaign"}


def _row(kind="bias", magnitude=1.0, joint=1, seed=0, recovered=True, **more) -> dict:
    """One row of DIR/runs with every column of columns.RUN."""
    faulty = kind != "none"
    row = {"base": "arm", "controller": "dftc", "observer": "local", "regime": "practical", "preset": "realistic",
           "seed": seed, "fault_kind": kind, "fault_joint": joint if faulty else None,
           "fault_magnitude": magnitude if faulty else None, "fault_onset": 1.0,
           "run_id": 0, "chunk": 0, "scenario": "arm", "run": 0, "n_joints": 2, "error": None, "completed": True,
           "message": "", "t_end": 4.0, "simulated_time": 4.0, "dt": 1e-4, "control_period": 1e-3,
           "record_period": 1e-3, "duration": 4.0, "calibration_runs": 5, "calibrated": True,
           "detection_skipped": None, "isolated_joint": joint if faulty else None, "false_alarms": 0,
           "monitored_s": 3.0, "faulty_joint": joint if faulty else None, "detected": True if faulty else None,
           "isolated_correctly": True if faulty else None, "detection_delay": 0.02 if faulty else None,
           "estimate_nrmse": 0.3 if faulty else None, "recovery_from": 3.0, "recovery_error": 0.01,
           "recovered": recovered}
    row.update(more)
    return row


def _as_parquet_rows(rows):
    """The rows as DIR/runs would give them back: through the runs schema and to_pylist()."""
    schema, _ = columns.schemas({})
    return pa.Table.from_pylist(rows, schema=schema).to_pylist()


def _seeds(n, k, **kw):
    """n runs (seeds 0..n-1) of which the first k recover."""
    return [_row(seed=s, recovered=s < k, **kw) for s in range(n)]


def _entry(doc, **key):
    found = [e for e in doc["envelope"] if all(e["key"][a] == v for a, v in key.items())]
    assert len(found) == 1
    return found[0]


# ----------------------------------------------------------------------------- Wilson

def test_wilson_matches_textbook_values_and_scipy():
    lo, hi = S.wilson(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    assert S.wilson(0, 10) == (0.0, pytest.approx(0.2775, abs=1e-4))
    assert S.wilson(10, 10) == (pytest.approx(0.7225, abs=1e-4), 1.0)
    assert S.wilson(0, 0) == (None, None)
    for n in (1, 2, 7, 19, 20, 137, 4000):
        for k in sorted({0, 1, n // 3, n // 2, n - 1, n}):
            ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
            got = S.wilson(k, n)
            assert got[0] == pytest.approx(ci.low, abs=1e-12) and got[1] == pytest.approx(ci.high, abs=1e-12)
            assert got[0] <= k / n <= got[1]
    for bad in ((11, 10), (-1, 10), (1.5, 3), (True, 3)):
        with pytest.raises(ValueError):
            S.wilson(*bad)


# ----------------------------------------------------------------------------- the envelope

def test_envelope_is_the_last_magnitude_before_the_first_failure():
    rows = [*_seeds(10, 10, magnitude=1.0), *_seeds(10, 10, magnitude=2.0), *_seeds(10, 5, magnitude=4.0)]
    doc = S.summarize(_as_parquet_rows(rows), META)
    e = _entry(doc, fault_kind="bias")
    assert e["envelope"] == 2.0 and e["first_failure"] == 4.0
    assert e["beyond_range"] is False and e["monotone"] is True and e["parameter"] == "value"
    assert [(s["magnitude"], s["rate"], s["n"], s["passes"]) for s in e["levels"]] == \
        [(1.0, 1.0, 10, True), (2.0, 1.0, 10, True), (4.0, 0.5, 10, False)]
    assert e["levels"][2]["interval"] == list(S.wilson(5, 10))
    assert e["recovery"]["successes"] == 25 and e["recovery"]["n"] == 30


def test_envelope_of_saturation_runs_from_large_limits_to_small_ones():
    # 19 of 20 is exactly the 95 % level: it passes
    rows = [*_seeds(10, 10, kind="saturation", magnitude=20.0), *_seeds(20, 19, kind="saturation", magnitude=10.0),
            *_seeds(10, 3, kind="saturation", magnitude=5.0)]
    e = _entry(S.summarize(rows, META), fault_kind="saturation")
    assert [s["magnitude"] for s in e["levels"]] == [20.0, 10.0, 5.0]
    assert e["envelope"] == 10.0 and e["first_failure"] == 5.0 and e["severity"] == -1
    # read the other way (larger limit more severe) the mildest, 5, already fails
    flipped = S.summarize(rows, {**META, "severity": {"saturation": 1}})
    e = _entry(flipped, fault_kind="saturation")
    assert e["envelope"] is None and e["first_failure"] == 5.0 and e["monotone"] is False
    # 18 of 19 (94.7 %) is below the level
    rows = [*_seeds(19, 18, kind="saturation", magnitude=20.0)]
    assert _entry(S.summarize(rows, META), fault_kind="saturation")["envelope"] is None


def test_envelope_none_when_the_mildest_fails_even_if_a_severer_one_passes():
    rows = [*_seeds(10, 4, magnitude=1.0), *_seeds(10, 10, magnitude=2.0)]
    e = _entry(S.summarize(rows, META), fault_kind="bias")
    assert e["envelope"] is None and e["first_failure"] == 1.0
    assert e["monotone"] is False and e["beyond_range"] is False


def test_envelope_beyond_range_and_kinds_without_a_magnitude():
    rows = [*_seeds(10, 10, magnitude=1.0), *_seeds(10, 10, magnitude=3.0),
            *_seeds(10, 9, kind="stuck", magnitude=None), *_seeds(10, 10, kind="none")]
    doc = S.summarize(rows, META)
    e = _entry(doc, fault_kind="bias")
    assert e["envelope"] == 3.0 and e["first_failure"] is None and e["beyond_range"] is True
    stuck = _entry(doc, fault_kind="stuck")
    assert stuck["has_magnitude"] is False and stuck["passes"] is False and stuck["recovery"]["rate"] == 0.9
    none = _entry(doc, fault_kind="none")
    assert none["passes"] is True and none["key"]["fault_joint"] is None
    # one envelope per joint x controller (and observer, which is in the key)
    rows = [*_seeds(10, 10), *_seeds(10, 0, joint=2), *_seeds(10, 10, controller="pid"),
            *_seeds(10, 10, observer="model_based", magnitude=2.0)]
    doc = S.summarize(rows, META)
    assert len(doc["envelope"]) == 4
    assert _entry(doc, fault_joint=2)["envelope"] is None
    assert _entry(doc, observer="model_based")["envelope"] == 2.0


# ----------------------------------------------------------------------------- rates

def test_rates_use_the_documented_denominators():
    rows = [
        *_seeds(6, 6, kind="none", false_alarms=1, monitored_s=3600.0),              # fault-free: not judged
        _row(seed=10, detected=None, isolated_correctly=None, calibrated=False, false_alarms=50),  # uncalibrated
        _row(seed=11, detected=True, isolated_correctly=False, false_alarms=2, monitored_s=1800.0),
        _row(seed=12, detected=False, isolated_correctly=False, detection_delay=None, recovered=False),
        _row(seed=13, detected=True, isolated_correctly=True, detection_delay=0.05, estimate_nrmse=0.9),
        _row(seed=14, completed=False, recovered=False, recovery_error=None, detected=False,          # diverged
             isolated_correctly=False, detection_delay=None, false_alarms=40, estimate_nrmse=7.0),
        _row(seed=15, error="bad", completed=False, calibrated=None, recovered=None, detected=None,    # not built
             isolated_correctly=None, faulty_joint=None, false_alarms=None, monitored_s=None,
             recovery_error=None, detection_delay=None, estimate_nrmse=None),
    ]
    doc = S.summarize(_as_parquet_rows(rows), META)
    o = doc["overall"]
    assert o["runs"] == 12 and o["errored"] == 1 and o["diverged"] == 1 and o["completed"]["n"] == 10
    assert o["recovery"]["successes"] == 6 + 3 and o["recovery"]["n"] == 12     # seeds 10, 11, 13 recover
    # detection: calibrated faulty runs 11, 12, 13, 14 (the diverged one judged on what it recorded)
    assert (o["detection"]["successes"], o["detection"]["n"]) == (2, 4)
    assert (o["isolation"]["successes"], o["isolation"]["n"]) == (1, 4)
    assert o["detection"]["interval"] == list(S.wilson(2, 4))
    # false alarms: calibrated runs that completed: 6 x 1 h + 0.5 h + 2 x 3 s
    hours = 6.0 + 0.5 + 6.0 / 3600.0
    fa = o["false_alarms"]
    assert fa["episodes"] == 8 and fa["runs"] == 9 and fa["hours"] == pytest.approx(hours, rel=1e-14)
    assert fa["per_hour"] == pytest.approx(8 / hours, rel=1e-14)
    assert fa["interval"][0] == pytest.approx(chi2.ppf(0.025, 16) / 2 / hours, rel=1e-12)
    assert fa["interval"][1] == pytest.approx(chi2.ppf(0.975, 18) / 2 / hours, rel=1e-12)
    assert o["detection_delay"] == {"n": 2, "median": pytest.approx(0.035), "p90": pytest.approx(0.047)}
    nrmse = [0.3, 0.3, 0.3, 0.9]                      # completed faulty runs 10..13
    assert o["estimate_nrmse"]["median"] == pytest.approx(np.median(nrmse))
    assert o["estimate_nrmse"]["p90"] == pytest.approx(np.percentile(nrmse, 90))
    assert o["recovery_error"]["n"] == 10


def test_breakdown_is_sorted_deterministic_and_json_safe():
    rng = random.Random(3)
    rows = []
    for ctl in ("pid", "dftc"):
        for j in (2, 1):
            for m in (4.0, 1.0):
                rows += _seeds(5, rng.randint(0, 5), controller=ctl, joint=j, magnitude=m)
    rows += _seeds(4, 4, kind="none")
    rows[0]["estimate_nrmse"] = math.nan
    doc = S.summarize(rows, META)
    shuffled = rows[:]
    rng.shuffle(shuffled)
    assert json.dumps(S.summarize(shuffled, META)) == json.dumps(doc)
    json.dumps(doc, allow_nan=False)
    keys = [tuple(c["key"][a] for a in ("controller", "fault_kind", "fault_magnitude", "fault_joint"))
            for c in doc["cells"]]
    assert keys[:3] == [("dftc", "bias", 1.0, 1), ("dftc", "bias", 1.0, 2), ("dftc", "bias", 4.0, 1)]
    assert keys[4] == ("dftc", "none", None, None) and keys[5] == ("pid", "bias", 1.0, 1) and len(keys) == 9
    assert sum(c["runs"] for c in doc["cells"]) == len(rows)
    # the per-kind rows sum over magnitudes and joints
    kinds = {(k["key"]["controller"], k["key"]["fault_kind"]): k for k in doc["kinds"]}
    pid = [r for r in rows if r["controller"] == "pid"]
    assert kinds[("pid", "bias")]["recovery"]["successes"] == sum(r["recovered"] for r in pid)
    assert kinds[("pid", "bias")]["runs"] == 20
    assert doc["meta"]["command"] == "make campaign" and doc["axes"][:2] == ["base", "controller"]


# ----------------------------------------------------------------------------- figures and report

def test_figures_and_report_hold_the_envelope(tmp_path):
    rows = []
    for obs in ("local", "model_based"):
        for ctl in ("dftc", "pid"):
            for j in (1, 2):
                for m, k in ((1.0, 5), (2.0, 5 if ctl == "dftc" else 4), (8.0, 2)):
                    rows += _seeds(5, k, observer=obs, controller=ctl, joint=j, magnitude=m)
                for m, k in ((20.0, 5), (5.0, 1)):
                    rows += _seeds(5, k, kind="saturation", observer=obs, controller=ctl, joint=j, magnitude=m)
                rows += _seeds(5, 3, kind="stuck", magnitude=None, observer=obs, controller=ctl, joint=j)
            rows += _seeds(5, 5, kind="none", observer=obs, controller=ctl)
    for r in rows:
        r["base"] = "arms/my arm.toml"
    doc = S.summarize(rows, META)
    paths = heatmap.figures(doc, tmp_path / "figures")
    assert [p.name for p in paths] == ["recovery_arms-my-arm.toml_local.png", "recovery_arms-my-arm.toml_model_based.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 20_000
    with pytest.raises(ValueError, match="observer"):
        heatmap.plot_recovery(doc, tmp_path / "x.png", "arms/my arm.toml")      # two observers: name one
    path = report.write_report(doc, tmp_path)
    text = path.read_text()
    assert text == report.document(doc, "figures/")
    # envelope (first failure: its recovery rate), one column per controller
    assert "| kind | magnitudes tested (mildest … most severe) | joint | observer | dftc | pid |" in text
    assert "| bias | value 1 … 8 N m (3) | 1 | local | 2 (8: 40 %) | 1 (2: 80 %) |" in text
    assert "| saturation | limit 20 … 5 N m (2) | 2 | model_based | 20 (5: 20 %) | 20 (5: 20 %) |" in text
    assert "| stuck | 1 | local | fails 60 % | fails 60 % |" in text and "| none | — | model_based | passes 100 % |" in text
    assert "(figures/recovery_arms-my-arm.toml_model_based.png)" in text and "`make campaign`" in text
    o = doc["overall"]
    assert f"{o['recovery']['successes']} of {o['runs']} runs" in text


def test_heatmap_pools_many_magnitudes_into_bins_mildest_first():
    few = [4.0, 1.0, 2.0]
    assert heatmap._columns(few, 1) == ([("1", (1.0,)), ("2", (2.0,)), ("4", (4.0,))], False)
    assert [m for _, (m,) in heatmap._columns(few, -1)[0]] == [4.0, 2.0, 1.0]
    mags = [float(m) for m in np.geomspace(0.1, 100.0, 200)]           # a random campaign: one run each
    cols, binned = heatmap._columns(mags, 1)
    assert binned and len(cols) == heatmap.BINS
    assert sorted(m for _, b in cols for m in b) == mags               # every magnitude in exactly one bin
    assert all(max(a) < min(b) for (_, a), (_, b) in zip(cols, cols[1:]))
    assert [len(b) for _, b in cols] == [20] * 10                      # geometric bins over three decades
    cols, _ = heatmap._columns([float(m) for m in range(2, 32)], -1)   # saturation limits 2..31: linear, largest first
    assert cols[0][1][0] == 31.0 and cols[-1][1][-1] == 2.0 and len(cols) == 10


def test_heatmap_is_colour_blind_safe_and_counts_the_runs_of_each_cell(tmp_path, monkeypatch):
    from matplotlib.figure import Figure
    rows = _seeds(4, 3, magnitude=1.0) + _seeds(2, 2, magnitude=2.0) + _seeds(3, 0, kind="stuck", magnitude=None)
    rows += _seeds(5, 5, kind="none")
    doc = S.summarize(rows, META)
    seen = {}

    def spy(fig, path, *args, **kwargs):
        seen["cmaps"] = {im.get_cmap().name for ax in fig.axes for im in ax.images}
        seen["texts"] = [[t.get_text() for t in ax.texts] for ax in fig.axes if ax.images]
        r = fig.canvas.get_renderer()
        seen["title"] = fig._suptitle.get_window_extent(r)
        seen["width"] = fig.bbox.width
    monkeypatch.setattr(Figure, "savefig", spy)
    heatmap.plot_recovery(doc, tmp_path / "h.png", "arm", "local")
    assert seen["cmaps"] == {"cividis"}
    bias, plain = seen["texts"]
    assert bias == ["75", "n=4", "100", "n=2"]                 # per cell: % recovered, then its runs
    assert plain == ["100", "n=5", "0", "n=3"]                 # none (every joint), stuck
    assert 0 <= seen["title"].x0 and seen["title"].x1 <= seen["width"]      # the header is not cut


def test_the_report_says_why_a_metric_is_null():
    why = "post window [onset + 1 s, end] empty: runs 2 s, fault at 1 s"
    rows = [_row(seed=s, estimate_nrmse=None, estimate_nrmse_null=why) for s in range(3)]
    rows += [_row(kind="none", seed=s, estimate_nrmse_null="no fault") for s in range(2)]
    doc = S.summarize(_as_parquet_rows(rows), META)
    assert doc["overall"]["null"]["estimate_nrmse"] == {why: 3} and doc["overall"]["measured"]["estimate_nrmse"] == 3
    text = report.document(doc)
    assert f"fault-estimate NRMSE — ({why}), recovery error 0.01 (0.01) rad." in text
    assert "| dftc | local | bias | 3 | 100 % | 44–100 % | 100 % | 100 % | 0 | 0.02 (0.02) | — (1) |" in text
    assert f"NRMSE null: (1) {why}." in text
    rows[0]["estimate_nrmse"] = 0.25                           # measured in one run of three
    doc = S.summarize(_as_parquet_rows(rows), META)
    assert f"fault-estimate NRMSE 0.25 (0.25) (null in 2 of 3: {why})" in report.document(doc)


def test_a_components_axis_null_in_the_other_runs_gets_its_own_figure_and_no_split(tmp_path):
    path = "baselines.smc.gain"
    rows = [_row(seed=s, **{path: None}) for s in range(2)]
    rows += [_row(seed=s, controller="smc", **{path: g}) for s in range(2) for g in (10.0, 50.0)]
    meta = {**META, "breakdown": ["base", "controller", "observer", path, *META["breakdown"][3:]]}
    doc = S.summarize(rows, meta)
    assert [(k["key"]["controller"], k["key"][path]) for k in doc["kinds"]] == [
        ("dftc", None), ("smc", 10.0), ("smc", 50.0)]
    names = [p.name for p in heatmap.figures(doc, tmp_path)]
    assert names == ["recovery_arm_local_baselines.smc.gain-10.0.png", "recovery_arm_local_baselines.smc.gain-50.0.png",
                     "recovery_arm_local.png"]
    assert "(figures/recovery_arm_local.png)" in report.document(doc) and "gain None" not in report.document(doc)
