"""Every metric is independent of simulation.record_every: the loop tallies every control sample
(engine/tally.py) and a run that records fewer is measured from its tallies (analysis/tallies.py).

A hand-computed tally of seven samples, then real runs recorded at every sample and at every 10th:
metrics.json and its detection block, campaign rows, a fault-free twin over its faulty run's
windows, a run that diverges, a trace saved and loaded."""
from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from dftc.analysis import fdi, metrics, tallies
from dftc.analysis.metrics import run_metrics
from dftc.engine import layout as L
from dftc.engine import tally as T
from dftc.engine.sim import simulate
from dftc.engine.watch import Watch, breakpoints, new_tally, twin_watch
from dftc.io.scenario import shipped
from dftc.io.trace import Trace
from dftc.studies.compare import explained_share, post_pre_ratios, transient
from dftc.studies.outputs import detection, json_safe, thinned, write_run
from dftc.studies.reproduce import fault_free_runs

RTOL = 1e-9
TIMING = {"wall_time_s", "steps_per_second", "real_time_factor", "record_period", "message"}

# seven samples 0.25 s apart, one joint faulted from 0.25 s: e, u, f_a, f_a_hat, z at each
E_ = [1.0, -2.0, 3.0, 0.5, -1.0, 2.0, 4.0]
U_ = [0.5, 1.5, -0.5, 2.0, 2.0, 1.0, -3.0]
FA = [0.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
FH = [0.0, 0.5, 1.5, 2.25, 1.96875, 2.03125, 1.9375]
Z_ = [1.0, 1.0, 2.0, 2.0, 0.0, 0.0, 1.0]


def _hand_tally():
    tl = new_tally(1, {1: 0.25}, breakpoints([0.25]), [[1.0]], 0.5, {"arm_after": 0.5, "filter": 0.01}, 7, 10)
    stack = np.empty((1, 7, 2))
    jp = np.zeros((1, L.U_MAX + 1))
    jp[0, L.U_MAX] = 2.0
    js = np.zeros((1, L.FA_HAT + 1))
    local = np.array([[1.0, 0.0, 0.0, 0.0]])        # z = net - ddq
    for k in range(7):
        js[0, L.FA_HAT] = FH[k]
        u = np.array([U_[k]])
        T.sample(tl, stack, k * 0.25, k, jp, js, local, np.zeros(1), np.array([E_[k]]), u, u.copy(),
                 u + FA[k], np.array([Z_[k]]), np.zeros(1), np.zeros((1, 1)), -1)
    T.settle(tl, stack, 0.25, 1)
    return SimpleNamespace(tally=tl._asdict())


def test_a_hand_computed_tally_of_seven_samples():
    tr = _hand_tally()
    tl = tr.tally
    # breakpoints (0.25, >=), (1, >=), (1.25, >=), (1.25, >): segments t < 0.25, [0.25, 1), [1, 1.25), 1.25, > 1.25
    assert tl["breaks"].tolist() == [[0.25, 0.0], [1.0, 0.0], [1.25, 0.0], [1.25, 1.0]]
    assert tl["segments"][:, 0, T.N].tolist() == [1, 3, 1, 1, 1]
    assert tl["segments"][1, 0, T.slot(T.E) + T.INV] == 0.25                  # max |e| = 3 < 2^2
    assert tl["segments"][1, 0, T.slot(T.E) + T.SSQ] == (4.0 + 9.0 + 0.25) / 16.0
    transient = tallies.span(tr, 0, 0.25, 1.25, closed=True)                 # e = -2, 3, 0.5, -1, 2
    assert transient.count == 5 and transient.max(T.E) == 3.0
    assert transient.rms(T.E) == pytest.approx(math.sqrt(18.25 / 5), rel=1e-15)
    post = tallies.span(tr, 0, 1.25)                                         # e = 2, 4
    assert post.count == 2 and post.rms(T.E) == pytest.approx(math.sqrt(10.0), rel=1e-15)
    assert tallies.span(tr, 0, 1.0, 0.25).count == 0 and tallies.span(tr, 0, 1.0, 0.25).rms(T.E) is None
    assert tallies.span(tr, 0, 0.5) is None                                  # not a breakpoint
    whole = tallies.span(tr, 0)
    assert whole.count == 7 and whole.saturated == 3 and whole.fault_estimate_max == 2.25
    assert whole.rms(T.U) == pytest.approx(math.sqrt(sum(x * x for x in U_) / 7), rel=1e-15)
    # d = -0.03125, 0.03125, 0.0625 and z = 0, 0, 1 from 1 s on: sum(dz)^2 / (sum d^2 sum z^2) = 2/3
    d = np.array(FH[4:]) - np.array(FA[4:])
    assert tallies.span(tr, 0, 1.0).explained() == pytest.approx(2.0 / 3.0, rel=1e-15)
    assert explained_share(d, np.array(Z_[4:])) == pytest.approx(2.0 / 3.0, rel=1e-15)
    # total variation 1 + 2 + 2.5 + 0 + 1 + 4 over 1.5 s
    assert tallies.variation(tr, 0) == 7.0
    # residual alpha = 0.5 from y0 = 0: 0.25, 0.875, 1.5625, 1.765625, 1.8984375, 1.91796875;
    # counted from 0.5 s; above 1 from 0.75 s on: one episode, 0.5 s after the onset
    assert tl["joints"][0, T.RES_MAX] == 1.91796875 and tl["run"][T.COUNTED] == 5
    alarm = tl["alarms"][0, 0]
    assert (alarm[T.FIRST], alarm[T.AT_OWN], alarm[T.AT_FIRST], alarm[T.RISES], alarm[T.RISES_BEFORE]) == \
        (0.75, 0.75, 0.75, 1.0, 0.0)
    # |f_hat - f| = 1.5, 0.5, 0.25, 0.03125, 0.03125, 0.0625 after the onset, band 5 % of 2: the last
    # sample outside is at 0.75 s, so it settles at 1 s, 0.75 s after the onset
    assert tallies.settling(tr, 0, 0.25) == 0.75
    t = np.arange(7) * 0.25
    assert metrics.settling_time(t, np.array(FH) - np.array(FA), np.array(FA), 0.25) == 0.75


def _same(a, b, path=""):
    """a == b, floats to RTOL, keys in TIMING skipped; returns the number of values compared."""
    if isinstance(a, dict):
        assert set(a) == set(b), path
        return sum(_same(a[k], b[k], f"{path}.{k}") for k in a if k not in TIMING)
    if isinstance(a, list):
        assert len(a) == len(b), path
        return sum(_same(x, y, f"{path}[{i}]") for i, (x, y) in enumerate(zip(a, b)))
    if isinstance(a, float) and isinstance(b, float):
        assert b == pytest.approx(a, rel=RTOL, abs=0.0), path
    else:
        assert type(a) is type(b) and a == b, path
    return 1


def _judged(sc):
    """(trace, its metrics.json with detection, its calibration traces), the calibration runs first."""
    twins = [simulate(tw) for tw in fault_free_runs(sc)]
    tr = simulate(sc, Watch(thresholds=fdi.calibrated(twins, sc.fdi), tally_all=True))
    m = run_metrics(tr)
    m["detection"] = detection(tr, twins, sc.fdi)
    return tr, m, twins


@pytest.fixture(scope="module")
def realistic():
    """realistic_config_a (paper_config_a under the realistic preset, 1 kHz, five calibration runs),
    8 s with the fault at 6 s, recorded at every control sample and at every 10th."""
    base = shipped("realistic_config_a").replace("simulation.duration", 8.0)
    return {every: _judged(base.replace("simulation.record_every", every)) for every in (1, 10)}


def test_metrics_and_detection_do_not_depend_on_record_every(realistic):
    (tr1, m1, _), (tr10, m10, _) = realistic[1], realistic[10]
    assert tr1.t.size == 8000 and tr10.t.size == 800 and m10["record_period"] == 10 * m1["record_period"]
    assert _same(m1, m10) > 60
    det = m10["detection"]
    assert det["calibration_runs"] == 5 and det["isolated_joint"] == 1 and det["false_alarms"] == 0
    assert 0.0 < det["joints"][0]["detection_delay"] < 0.05
    assert det == m1["detection"]                              # bit for bit: the same residual and times
    # what the recorded samples alone would give at record_every 10 (the old way) is not the same
    old = metrics.joint_metrics(dataclasses.replace(tr10, tally=None))
    rel = abs(old[0]["torque_tv"] - m1["joints"][0]["torque_tv"]) / m1["joints"][0]["torque_tv"]
    assert rel > 0.1


def test_tallies_at_record_every_1_give_the_samples_metrics(realistic):
    """The tallies of a run recorded at every sample, read as if it had skipped some, give its metrics."""
    tr, m, twins = realistic[1]
    forced = dataclasses.replace(tr, tally={**tr.tally, "run": tr.tally["run"].copy()})
    forced.tally["run"][T.EVERY] = 2
    assert tallies.used(forced) and not tallies.used(tr)
    mf = run_metrics(forced)
    mf["detection"] = detection(forced, twins, m["detection"]["settings"])
    assert _same(m, mf) > 60
    assert transient(forced) == pytest.approx(transient(tr), rel=RTOL)


def test_a_fault_free_twin_over_its_faulty_runs_windows(realistic):
    sc = shipped("realistic_config_a").replace("simulation.duration", 8.0)
    faulty = realistic[1][0]
    m = {}
    for every in (1, 10):
        tw = fault_free_runs(sc.replace("simulation.record_every", every))[0]
        twin = simulate(tw, twin_watch(sc.faults))
        m[every] = (run_metrics(twin, windows_of=faulty), post_pre_ratios(twin, windows_of=faulty))
        if every == 10:       # not told the faulty run's onsets: its recorded samples, as ever
            blind = simulate(tw)
            assert tallies.span(blind, 0, 7.0) is None
            assert run_metrics(blind, windows_of=faulty)["joints"] == \
                run_metrics(dataclasses.replace(blind, tally=None), windows_of=faulty)["joints"]
    assert m[1][0]["windows"][0]["post"] == [7.0, None]
    assert _same(m[1][0], m[10][0]) > 40
    assert m[10][1] == pytest.approx(m[1][1], rel=RTOL)


def test_a_diverged_run_gives_the_same_metrics(tmp_path):
    """paper_config_a's printed gains under the realistic preset at 1 kHz diverge within a second."""
    base = shipped("paper_config_a").replace({"preset": "realistic", "simulation.control_period": 1e-3,
                                               "simulation.duration": 7.0})
    m = {every: run_metrics(simulate(base.replace("simulation.record_every", every))) for every in (1, 10)}
    assert not m[1]["completed"] and m[1]["simulated_time"] == m[10]["simulated_time"] < 1.0
    assert m[1]["joints"][0]["tracking_rmse_post"] is None and m[1]["joints"][0]["torque_rms"] > 1e3
    assert _same(m[1], m[10]) > 30


def test_a_saved_trace_keeps_its_tallies(realistic, tmp_path):
    tr, m, twins = realistic[10]
    tr.save(tmp_path / "trace.npz")
    back = Trace.load(tmp_path / "trace.npz")
    assert set(back.tally) == set(tr.tally) and tallies.used(back)
    mb = run_metrics(back)            # (trace.npz keeps no step count nor wall time)
    mb["detection"] = detection(back, twins, m["detection"]["settings"])
    assert _same({k: m[k] for k in ("joints", "windows", "detection")},
                 {k: mb[k] for k in ("joints", "windows", "detection")}) > 50


def test_the_settling_time_of_a_settling_estimate():
    """At observer level truth the estimate settles: its settling time is the same either way."""
    base = shipped("paper_config_a").replace({"observer.level": "truth", "simulation.control_period": 1e-3,
                                               "simulation.duration": 7.0})
    m = {every: metrics.joint_metrics(simulate(base.replace("simulation.record_every", every)))[0]
         for every in (1, 10)}
    assert m[1]["fault_settling_time"] is not None and 0.0 <= m[1]["fault_settling_time"] < 0.5
    assert m[10]["fault_settling_time"] == m[1]["fault_settling_time"]


CAMPAIGN = """\
name = "tally"
bases = ["paper_config_a"]
chunk_size = 8

[set]
"simulation.duration" = 2.5
"simulation.control_period" = 1e-3
"simulation.record_every" = EVERY
"controller.k2" = 20.0
"controller.mu" = 20.0
"controller.rho2" = 2.0
"controller.eta_g" = 0.0

[axes]
controller = ["dftc"]
regime = ["practical"]
observer = ["torque_sensor", "local"]
preset = ["realistic"]
seed = [1]
fault_kind = ["none", "bias", "incipient"]
fault_magnitude = { bias = [20.0], incipient = [40.0] }
fault_joint = [1]
fault_onset = [1.5]

[recovery]
time = 0.2
tolerance = 0.05
"""


def test_campaign_rows_do_not_depend_on_record_every(tmp_path):
    from dftc.studies.campaign import expand, spec
    from dftc.studies.campaign.work import run_chunk
    rows = {}
    for every in (1, 10):
        f = tmp_path / f"c{every}.toml"
        f.write_text(CAMPAIGN.replace("EVERY", str(every)))
        c = spec.load(f)
        out = run_chunk(c, 0, list(enumerate(expand.runs(c))))
        rows[every] = {part: out[part].to_pylist() for part in ("runs", "joints")}
    assert [r["record_period"] for r in rows[10]["runs"]] == [0.01] * 6
    faulty = [r for r in rows[1]["runs"] if r["faulty_joint"] is not None]
    assert len(faulty) == 4 and all(r["completed"] and r["calibrated"] for r in faulty)
    assert any(r["detected"] for r in faulty) and all(r["recovery_error"] > 0.0 for r in rows[1]["runs"])
    assert rows[1]["runs"][0]["monitored_s"] == pytest.approx(1.5, rel=1e-12)
    assert _same(rows[1], rows[10]) > 6 * 30 + 12 * 60


def test_thinned_is_what_a_run_recording_every_tenth_sample_writes(realistic, tmp_path):
    """studies/outputs.py thinned(): the record_every 1 run, thinned to every 10th sample, is the
    record_every 10 run (samples and tallies), and write_run keeps it with the same metrics."""
    (tr1, m1, twins), (tr10, m10, _) = realistic[1], realistic[10]
    thin = thinned(tr1, 10)
    assert thin.record_period == tr10.record_period and np.array_equal(thin.t, tr10.t)
    for k in tr10.signals:
        assert np.array_equal(thin.signals[k], tr10.signals[k], equal_nan=True), k
    assert thin.tally.keys() == tr10.tally.keys()
    for k in tr10.tally:
        assert np.array_equal(thin.tally[k], tr10.tally[k], equal_nan=True), k
    assert tr1.tally["run"][T.EVERY] == 1            # the run itself is left as it was
    sc = shipped("realistic_config_a")
    m = write_run(tr1, tmp_path, figures=False, fault_free=twins, fdi_settings=sc.fdi, record_every=10)
    back = Trace.load(tmp_path / tr1.scenario / "trace.npz")
    assert back.t.size == 800 and _same(m1["joints"], m["joints"]) > 20
    assert m["detection"] == m1["detection"]
    assert json_safe(run_metrics(back))["joints"] == m["joints"]
    assert back.scenario_toml == tr1.ran.to_toml() and "realistic" in back.scenario_toml   # for dftc.detect
    with pytest.raises(ValueError, match="tally_all"):
        thinned(tr10, 10)
