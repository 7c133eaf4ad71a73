"""Campaign files: every field refuses bad input in one line; the grid and the random samples are
the runs the file describes (counts, collapses, seeded draws); the chunks cover every run once."""
from __future__ import annotations

import copy
import math
from collections import Counter

import pytest

from dftc.studies.campaign import expand, spec
from dftc.studies.campaign.spec import MAGNITUDE
from dftc.cli import main
from dftc.io.schema import ScenarioError

BASE = {
    "name": "t",
    "bases": ["paper_config_a"],
    "set": {"simulation.duration": 2.0, "simulation.control_period": 1e-3},
    "axes": {"controller": ["dftc", "pid"], "regime": ["paper", "practical"], "observer": ["local"],
             "seed": {"from": 1, "to": 3}, "fault_kind": ["none", "bias", "stuck"],
             "fault_magnitude": {"bias": [1.0, 2.0]}, "fault_joint": "all", "fault_onset": [1.0]},
    "recovery": {"time": 0.5, "tolerance": 0.05},
}


def with_(path: str, value, raw=None):
    raw = copy.deepcopy(BASE if raw is None else raw)
    node = raw
    keys = path.split("/")
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    if value is DELETE:
        node.pop(keys[-1])
    else:
        node[keys[-1]] = value
    return raw


class _Delete:
    def __repr__(self):
        return "<deleted>"


DELETE = _Delete()      # a stable repr: the test ids are the same in every process

BAD = [
    ("name", DELETE, "name: required"),
    ("name", "a b", "name: use ASCII"),
    ("name", "x" * 101, "name: at most 100"),
    ("description", "", "description: expected a non-empty string"),
    ("bases", [], "bases: required"),
    ("bases", ["nope"], "bases[0]: 'nope' is neither a file nor a shipped scenario"),
    ("bases", ["paper_config_a", "paper_config_a"], "bases: a scenario is listed twice"),
    ("mode", "lattice", "mode: must be one of 'grid', 'random'"),
    ("samples", 10, "samples: only with mode = 'random'"),
    ("sampler_seed", 3, "sampler_seed: only with mode = 'random'"),
    ("chunk_size", 0, "chunk_size: must be an integer in [1, 10000]"),
    ("chunk_size", 2.5, "chunk_size: expected an integer"),
    ("extra", 1, "extra: unknown top-level key"),
    ("set", 3, "set: expected a table"),
    ("set/seed", 4, "set.seed: set by axis seed"),
    ("set/faults", [], "set.faults: set by the fault axes"),
    ("set/controller.k9", 1.0, "set (every run) on paper_config_a: controller.k9: unknown key"),
    ("set/simulation.duration", -1.0, "simulation.duration: must be > 0"),
    ("axes", [], "axes: expected a table"),
    ("axes/controller", ["lqr"], "axes.controller[0]: must be one of"),
    ("axes/controller", [], "axes.controller: expected at least one value"),
    ("axes/controller", ["pid", "pid"], "axes.controller: a value is listed twice"),
    ("axes/observer", ["psychic"], "axes.observer[0]: must be one of"),
    ("axes/regime", ["fast"], "axes.regime[0]: must be one of"),
    ("axes/preset", ["lab"], "axes.preset[0]: must be one of"),
    ("axes/seed", [-1], "axes.seed[0]: must be an integer in [0,"),
    ("axes/seed", {"from": 5, "to": 1}, "axes.seed.to: must be >= from"),
    ("axes/seed", {"uniform": [0.0, 1.0]}, "axes.seed: a sampler is {from = a, to = b}"),
    ("axes/seed", {"from": 1, "to": 100_000}, "axes: the grid has 2100000 runs, more than 200000"),
    ("axes/fault_kind", ["meteor"], "axes.fault_kind[0]: must be one of"),
    ("axes/fault_joint", [3], "axes.fault_joint: 3 is not a joint of paper_config_a (2 joints)"),
    ("axes/fault_joint", [0], "axes.fault_joint[0]: must be an integer in [1, 64]"),
    ("axes/fault_onset", [5.0], "recovery.time: the fault onset 5.0 s"),
    ("axes/fault_onset", [-1.0], "axes.fault_onset[0]: must be >= 0"),
    ("axes/fault_magnitude", {"bias": ["big"]}, "axes.fault_magnitude.bias[0]: expected a finite number"),
    ("axes/fault_magnitude", {"warp": [1.0]}, "axes.fault_magnitude.warp: a kind with a magnitude is one of"),
    ("axes/fault_magnitude", {"bias": [1.0], "saturation": [2.0]}, "axes.fault_magnitude.saturation: 'saturation' "
     "is not in axes.fault_kind"),
    ("axes/fault_magnitude", DELETE, "axes.fault_magnitude: fault kind 'bias' needs magnitudes"),
    ("axes/fault_magnitude", {"bias": {"uniform": [1.0, 2.0]}}, "need mode = 'random'"),
    ("axes/controller.k2", [1.0, "x"], "axes.controller.k2: every value has one type"),
    ("axes/controller.k2", [[1.0]], "axes.controller.k2[0]: an axis value is a number, a string or true/false"),
    ("axes/controller.k2", [-5.0], "axes.controller.k2 = -5.0 on paper_config_a: controller.k2: must be >= 0"),
    ("axes/observer.level", ["local"], "axes.observer.level: set by axis observer"),
    ("axes/faults[0].onset", [1.0], "axes.faults[0].onset: set by the fault axes"),
    ("axes/bad path!", [1], "axes.bad path!: not a scenario field path"),
    ("recovery", 1, "recovery: expected a table"),
    ("recovery/time", -1.0, "recovery.time: must be >= 0"),
    ("recovery/tolerance", 0.0, "recovery.tolerance: must be > 0"),
    ("recovery/within", 1.0, "recovery.within: unknown key"),
    ("fault_parameters", {"bias": {"ramp": 1.0}}, "fault_parameters.bias.ramp: unknown"),
    ("fault_parameters", {"incipient": {"ramp": 0.0}}, "fault_parameters.incipient.ramp: must be > 0"),
    ("fault_parameters", {"stuck": {}}, "fault_parameters.stuck: must be one of"),
]


@pytest.mark.parametrize("path,value,message", BAD, ids=[f"{p}={v!r}"[:60] for p, v, _ in BAD])
def test_bad_field_is_refused_in_one_line(path, value, message):
    with pytest.raises(ScenarioError) as exc:
        spec.from_dict(with_(path, value))
    text = str(exc.value)
    assert message in text and "\n" not in text


def test_random_mode_fields_are_refused():
    raw = with_("mode", "random")
    with pytest.raises(ScenarioError, match="samples: required with mode = 'random'"):
        spec.from_dict(raw)
    raw["samples"] = 0
    with pytest.raises(ScenarioError, match=r"samples: must be an integer in \[1,"):
        spec.from_dict(raw)
    raw["samples"] = 5
    raw["axes"]["fault_magnitude"] = {"bias": {"loguniform": [-1.0, 2.0]}}
    with pytest.raises(ScenarioError, match="axes.fault_magnitude.bias.loguniform: low must be > 0"):
        spec.from_dict(raw)
    raw["axes"]["fault_magnitude"] = {"bias": {"uniform": [2.0, 1.0]}}
    with pytest.raises(ScenarioError, match="low < high"):
        spec.from_dict(raw)


def test_the_grid_is_the_product_with_collapsed_axes():
    c = spec.from_dict(BASE)
    rows = expand.runs(c)
    # dftc: 2 regimes; pid: none. Faults per seed: none (1) + bias 2 magnitudes x 2 joints + stuck 2 joints = 7
    assert len(rows) == expand.count(c) == (2 + 1) * 3 * 7 == 63
    assert Counter(r["controller"] for r in rows) == {"dftc": 42, "pid": 21}
    assert {r["regime"] for r in rows if r["controller"] == "pid"} == {None}
    none = [r for r in rows if r["fault_kind"] == "none"]
    assert len(none) == 9 and all(r["fault_joint"] is None and r["fault_magnitude"] is None for r in none)
    assert {r["fault_magnitude"] for r in rows if r["fault_kind"] == "stuck"} == {None}
    keys = {tuple(sorted((k, repr(v)) for k, v in r.items())) for r in rows}
    assert len(keys) == len(rows)           # no run twice


def test_a_run_is_the_scenario_its_axes_say():
    c = spec.from_dict(with_("axes/controller.k2", [20.0, 40.0]))
    rows = expand.runs(c)
    k = next(i for i, r in enumerate(rows) if r["fault_kind"] == "bias" and r["controller"] == "dftc"
             and r["regime"] == "practical" and r["controller.k2"] == 40.0 and r["fault_magnitude"] == 2.0
             and r["fault_joint"] == 2 and r["seed"] == 3)
    sc = expand.scenario_of(c, rows[k], k)
    assert sc.faults == [{"joint": 2, "onset": 1.0, "kind": "bias", "value": 2.0}]
    assert (sc.seed, sc.controller["k2"], sc.controller["regime"], sc.controller["kind"]) == (3, 40.0, "practical", "dftc")
    assert sc.simulation["duration"] == 2.0 and sc.name == f"t__run{k}"
    assert expand.recovery_from(c, rows[k]) == 1.5


def test_chunks_cover_every_run_once_and_keep_calibration_groups_whole():
    c = spec.from_dict(with_("chunk_size", 5))
    rows = expand.runs(c)
    chunks = expand.chunks(c, rows)
    ids = [r for ch in chunks for r in ch]
    assert sorted(ids) == list(range(len(rows))) and all(len(ch) <= 5 for ch in chunks)
    # a group of 7 (one seed's faults) is split in two near-equal parts, never mixed with another group
    for ch in chunks:
        assert len({expand.calibration_key(rows[r]) for r in ch}) == 1
    c = spec.from_dict(with_("chunk_size", 16))
    chunks = expand.chunks(c, expand.runs(c))
    assert [len(ch) for ch in chunks] == [14, 14, 14, 14, 7]


def test_random_samples_are_seeded_and_independent_of_each_other():
    raw = with_("mode", "random")
    raw.update(samples=400, sampler_seed=7)
    raw["axes"]["fault_magnitude"] = {"bias": {"loguniform": [0.1, 10.0]}}
    raw["axes"]["fault_onset"] = {"uniform": [0.5, 1.25]}
    c = spec.from_dict(raw)
    rows = expand.runs(c)
    assert rows == expand.runs(spec.from_dict(raw))                      # replayable
    assert all(expand.sample(c, r) == rows[r] for r in (0, 123, 399))   # a run's draw is its own
    other = spec.from_dict({**raw, "sampler_seed": 8})
    assert expand.runs(other) != rows
    mags = [r["fault_magnitude"] for r in rows if r["fault_kind"] == "bias"]
    logs = [math.log10(m) for m in mags]
    assert all(0.1 <= m <= 10.0 for m in mags)
    # log10 of a loguniform magnitude is uniform on [-1, 1]: mean 0, sd 1/sqrt(3) / sqrt(n)
    n = len(logs)
    assert n > 80 and abs(sum(logs) / n) < 5 * (1 / math.sqrt(3)) / math.sqrt(n)
    counts = Counter(r["seed"] for r in rows)
    assert set(counts) == {1, 2, 3} and all(abs(v - 400 / 3) < 5 * math.sqrt(400 * 2 / 9) for v in counts.values())
    onsets = [r["fault_onset"] for r in rows if r["fault_kind"] != "none"]
    assert min(onsets) >= 0.5 and max(onsets) <= 1.25
    assert {r["fault_joint"] for r in rows if r["fault_kind"] in ("bias", "stuck")} == {1, 2}


def test_digest_changes_with_what_decides_the_runs():
    c = spec.from_dict(BASE)
    assert c.digest() == spec.from_dict(copy.deepcopy(BASE)).digest()
    assert spec.from_dict(with_("recovery/tolerance", 0.1)).digest() != c.digest()
    assert spec.from_dict(with_("description", "words only")).digest() == c.digest()


def test_shipped_campaigns_load_and_size():
    smoke = spec.shipped_campaign("campaign_smoke")
    assert expand.count(smoke) <= 40 and smoke.set["simulation.duration"] <= 3.0
    onset, end = smoke.axes["fault_onset"].grid()[0], smoke.set["simulation.duration"]
    assert 1.0 < onset and onset + 1.0 < end       # samples in the pre [1 s, onset) and post [onset + 1 s, end] windows
    paper = spec.shipped_campaign("campaign_paper")
    rows = expand.runs(paper)
    assert len(rows) >= 2000
    kinds = {r["fault_kind"] for r in rows}
    assert kinds >= set(MAGNITUDE) | {"stuck", "free_swinging"}
    assert {r["controller"] for r in rows} == {"dftc", "dftc_nocomp", "pid", "smc", "computed_torque"}
    assert {r["observer"] for r in rows} == {"local", "torque_sensor", "model_based", "momentum", "truth"}
    assert {r["gains"] for r in rows} == {"tuned"} and min(r["seed"] for r in rows) > 2    # not the tunes' seeds
    assert len({r["seed"] for r in rows}) >= 5 and {r["preset"] for r in rows} == {"realistic"}
    assert {(r["base"], r["fault_joint"]) for r in rows if r["fault_joint"]} == \
        {("paper_config_a", j) for j in (1, 2)} | {("paper_config_b", j) for j in (1, 2, 3, 4)}


def test_cli_refuses_a_bad_campaign_file_with_exit_2(tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text('name = "x"\nbases = ["paper_config_a"]\n[axes]\nseed = [1, 1]\n')
    assert main(["campaign", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "dftc: error: axes.seed: a value is listed twice"
    f.write_text('name = "x"\nbases = [\n')
    assert main(["campaign", str(f), "--out", str(tmp_path / "o")]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    assert main(["campaign", "no_such_campaign", "--out", str(tmp_path / "o")]) == 2
    assert "neither a file nor a shipped campaign" in capsys.readouterr().err
    f.write_text('name = "x"\nbases = ["paper_config_a"]\n')
    assert main(["campaign", str(f), "--out", str(tmp_path / "o"), "--keep-traces", "5"]) == 2
    assert capsys.readouterr().err.strip() == "dftc: error: --keep-traces: run 5 is not in the campaign (run ids 0..0)"
    with pytest.raises(SystemExit) as exc:
        main(["campaign", str(f), "--out", str(tmp_path / "o"), "--keep-traces", "3-1"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["campaign", str(f), "--out", str(tmp_path / "o"), "--workers", "0"])
    assert exc.value.code == 2
    assert main(["campaign", "replay", str(tmp_path / "nothing"), "0"]) == 2
    assert "holds no campaign" in capsys.readouterr().err


def test_recovery_is_the_largest_error_after_its_start():
    import numpy as np
    from dftc.studies.campaign.rows import recovery
    from dftc.io.trace import Trace
    t = np.arange(0.0, 2.0, 0.01)
    q_d = np.stack([np.sin(t), np.cos(t)], axis=1)
    e = np.stack([0.2 * np.exp(-5 * t), np.where(t > 1.7, 0.08, 0.01)], axis=1)
    tr = Trace("x", 1e-3, 1e-2, 1e-2, 2.0, [1], [0.5], t, {"q": q_d - e, "q_d": q_d})
    (e1, ok1), (e2, ok2) = recovery(tr, 1.0, 0.05)
    assert e1 == pytest.approx(0.2 * math.exp(-5 * 1.0), rel=1e-12) and ok1          # largest at t = 1.0
    assert e2 == pytest.approx(0.08, rel=1e-12) and not ok2                           # beyond 0.05 after 1.7 s
    assert [ok for _, ok in recovery(tr, 1.0, 0.09)] == [True, True]
    tr.completed = False                       # a diverged run never recovers
    assert [ok for _, ok in recovery(tr, 1.0, 0.09)] == [False, False]
    assert recovery(tr, 5.0, 0.09) == [(None, False), (None, False)]   # no sample after the start


def test_progress_bar_counts_runs_and_is_quiet_off_a_terminal():
    import io
    from dftc.studies.campaign.progress import Progress, clock
    out = io.StringIO()
    bar = Progress(40, done=10, enabled=True, stream=out)
    bar.advance(5)
    line = out.getvalue().rsplit("\r", 1)[-1]
    assert line.startswith("[" + "#" * 10 + "." * 18 + "] 15/40 runs  ") and "runs/s  ETA " in line
    bar.close()
    assert out.getvalue().endswith("\n") and bar.left == 25
    quiet = io.StringIO()                      # a StringIO is not a terminal
    Progress(40, stream=quiet).advance(3)
    assert quiet.getvalue() == ""
    assert clock(3725.4) == "1:02:05"


def test_the_example_campaign_files_in_docs_are_valid():
    from pathlib import Path
    files = sorted((Path(__file__).parents[1] / "docs" / "campaigns").glob("*.toml"))
    assert len(files) >= 2
    for f in files:
        c = spec.load(f)
        assert expand.count(c) == len(expand.runs(c)) > 0


def test_the_breakdown_pools_continuous_and_many_valued_axes():
    from dftc.studies.campaign.report_files import breakdown
    grid = spec.from_dict(with_("axes/fault_onset", [0.8, 1.0]))
    assert breakdown(grid, expand.runs(grid)) == ["base", "controller", "observer", "regime", "fault_kind",
                                                  "fault_magnitude", "fault_joint", "fault_onset"]
    raw = with_("mode", "random")
    raw.update(samples=50)
    raw["axes"]["fault_onset"] = {"uniform": [0.5, 1.25]}
    raw["axes"]["sensors.delay"] = {"from": 0, "to": 30}
    c = spec.from_dict(raw)
    assert breakdown(c, expand.runs(c)) == ["base", "controller", "observer", "regime", "fault_kind",
                                            "fault_magnitude", "fault_joint"]


def test_a_chunk_holds_every_metric_of_its_runs():
    """run_chunk on a worker's terms: the rows carry every per-joint metric of analysis/metrics.py, equal to
    those of the kept trace, and the run's detection against its own calibration runs."""
    from dftc.analysis import fdi
    from dftc.studies.campaign.columns import AXES, JOINT, RUN
    from dftc.studies.campaign.work import run_chunk
    from dftc.analysis.metrics import joint_metrics
    raw = with_("set/simulation.duration", 2.4)
    raw["axes"].update(controller=["dftc"], regime=["practical"], seed=[1], fault_kind=["bias"], fault_onset=[1.2],
                       fault_magnitude={"bias": [5.0]}, fault_joint=[2])
    c = spec.from_dict(raw)
    rows = expand.runs(c)
    assert len(rows) == 1
    res = run_chunk(c, 0, [(0, rows[0])], frozenset({0}))
    trace, calibration, settings = res["traces"][0]
    joints = res["joints"].to_pylist()
    assert res["joints"].column_names == [*AXES, *RUN, *JOINT]
    for jm, jr in zip(joint_metrics(trace), joints):
        assert jm["tracking_rmse_pre"] is not None and jm["tracking_rmse_post"] is not None
        for key, value in jm.items():
            assert jr["joint_fault_onset" if key == "fault_onset" else key] == value, key
    report = fdi.report(trace, calibration, settings)
    run = res["runs"].to_pylist()[0]
    assert len(calibration) == settings["calibration_runs"] == run["calibration_runs"]
    assert [j["threshold"] for j in joints] == report["thresholds"]
    assert (run["isolated_joint"], run["false_alarms"]) == (report["isolated_joint"], report["false_alarms"])
    assert run["detection_delay"] == report["joints"][1]["detection_delay"]


def test_axis_gains_takes_the_tuned_file_of_each_variant(tmp_path):
    import shutil
    from dftc.io.scenario import load
    from dftc.io.frozen import thaw
    from dftc.io.toml_out import dumps
    from dftc.studies.tuned_gains import tuned_path
    raw = with_("axes/gains", ["file", "tuned"])
    raw["axes"]["observer"] = ["torque_sensor"]
    raw["set"]["controller.k2"] = 20.0
    c = spec.from_dict(raw)
    rows = expand.runs(c)
    assert len(rows) == 2 * expand.count(spec.from_dict(with_("axes/observer", ["torque_sensor"])))
    assert {r["gains"] for r in rows} == {"file", "tuned"}
    # a run with gains "tuned" carries its (arm, controller, observer)'s tuned fields over [set]'s
    for ctrl in ("dftc", "pid"):
        file = load(tuned_path("paper_config_a", ctrl, "torque_sensor")).given
        k = next(i for i, r in enumerate(rows) if r["gains"] == "tuned" and r["controller"] == ctrl)
        sc = expand.scenario_of(c, rows[k], k)
        assert sc.observer["bandwidth"] == file["observer"]["bandwidth"] and sc.observer["level"] == "torque_sensor"
        assert sc.controller["kind"] == ctrl and sc.controller["k2"] == file["controller"]["k2"]
        if ctrl == "pid":
            assert sc.baselines["pid"]["bandwidth"] == file["baselines"]["pid"]["bandwidth"]
        same = next(i for i, r in enumerate(rows) if {**r, "gains": "tuned"} == rows[k] and r["gains"] == "file")
        assert expand.scenario_of(c, rows[same], same).controller["k2"] == 20.0
    # the two gains are two calibration groups; a campaign without the axis runs "file" and keeps its digest
    assert len({expand.calibration_key(r) for r in rows}) == 2 * len({expand.calibration_key(r) for r in
                                                                     expand.runs(spec.from_dict(with_("axes/observer", ["torque_sensor"])))})
    assert {r["gains"] for r in expand.runs(spec.from_dict(BASE))} == {"file"}
    # the digest follows the tuned files' content
    folder = tmp_path / "tuned"
    shutil.copytree(tuned_path("paper_config_a", "dftc", "local").parent, folder)
    raw["tuned"] = str(folder)
    d0 = spec.from_dict(raw).digest()
    p = folder / "paper_config_a__pid__torque_sensor.toml"
    given = thaw(load(p).given)
    given["baselines"]["pid"]["bandwidth"] = 12.5
    p.write_text(dumps(given))
    assert spec.from_dict(raw).digest() != d0
    k = next(i for i, r in enumerate(expand.runs(spec.from_dict(raw))) if r["gains"] == "tuned" and r["controller"] == "pid")
    assert expand.scenario_of(spec.from_dict(raw), expand.runs(spec.from_dict(raw))[k], k).baselines["pid"]["bandwidth"] == 12.5


@pytest.mark.parametrize("change, message", [
    ({"tuned": "nowhere"}, "tuned: nowhere is not a folder"),
    ({"tuned": 3}, "tuned: a folder of tuned gains"),
    ({"axes/gains": ["best"]}, "axes.gains"),
])
def test_bad_tuned_gains_are_refused_in_one_line(change, message):
    raw = copy.deepcopy(BASE)
    for path, value in change.items():
        raw = with_(path, value, raw)
    with pytest.raises(ScenarioError, match=message) as exc:
        spec.from_dict(raw)
    assert "\n" not in str(exc.value)


def test_tuned_gains_need_a_file_for_every_variant_and_the_axis(tmp_path):
    raw = with_("axes/gains", ["tuned"])
    raw["tuned"] = str(tmp_path)
    with pytest.raises(ScenarioError, match="no tuned gains for arm paper_config_a, controller dftc, observer local"):
        spec.from_dict(raw)
    with pytest.raises(ScenarioError, match="tuned: only with axes.gains"):
        spec.from_dict({**copy.deepcopy(BASE), "tuned": str(tmp_path)})
