"""make tuning's study on one variant with a tiny budget: the tune, the paper gains' held-out runs,
TUNING.md's rows and the tuned scenario file."""
import json

from dftc.studies.tuned_gains import untuned
from dftc.studies.tuning_study import STUDY_GAINS, run_study, tuning_file, variants, write_base


def test_every_controller_and_observer_level_on_both_arms_with_the_same_budget(tmp_path):
    vs = variants()
    assert {a for a, _, _ in vs} == {"paper_config_a", "paper_config_b"}
    assert {c for _, c, _ in vs} == {"dftc", "dftc_nocomp", "pid", "computed_torque", "smc"}
    base = write_base("paper_config_a", tmp_path)
    files = [tuning_file(a, c, o, str(base), 48) for a, c, o in vs]
    assert {f["tune"]["trials"] for f in files} == {48} and {f["tune"]["generation"] for f in files} == {8}
    seeds = {json.dumps(f["axes"]["seed"]) for f in files}
    assert seeds == {json.dumps({"from": 1, "to": 2})}
    # no divergence and no false alarm in any run, a healthy joint of a faulty run included
    assert all(f["tune"]["constraints"] == {"diverged": 0, "false_alarms": 0, "faulty_false_alarms": 0} for f in files)
    from dftc.io.scenario import load
    sc = load(base)
    assert (sc.controller["k2"], sc.controller["mu"], sc.controller["rho2"], sc.controller["eta_g"]) == (
        STUDY_GAINS["controller.k2"], STUDY_GAINS["controller.mu"], STUDY_GAINS["controller.rho2"], 0.0)
    # the very gains of the robustness study's "study" rows: the practical regime's boundary layer and
    # eta_p, not the printed file's sgn and adaptive robust weight
    from dftc.studies.robustness_plan import realistic, study_variant
    ref = study_variant(realistic("paper_config_a"), "dftc", "torque_sensor", 1).controller
    assert sc.controller["boundary_layer"] == ref["boundary_layer"] == 0.05
    assert sc.controller["eta_p"] == ref["eta_p"] == 0.0
    for k in ("k1", "k2", "rho1", "rho2", "mu", "eta_f", "eta_g", "eta_p", "boundary_layer"):
        assert sc.controller[k] == ref[k], k


def test_one_variant_end_to_end(tmp_path):
    docs = tmp_path / "docs"
    doc = run_study(tmp_path / "out", docs, trials=2, workers=1, only={"paper_config_a__dftc__torque_sensor"},
                    log=None, tuned=tmp_path / "tuned")
    (row,) = doc["variants"]
    assert row["trials"] == 2 and set(row["held_out"]) >= {"paper", "study"}
    # the held-out set: 5 seeds x 2 payloads x (fault-free + 4 faults x 2 joints) = 90 runs per set of gains
    assert {h["runs"] for h in row["held_out"].values()} == {90}
    assert {w["n"] for k, w in row["within_50ms"].items() if k != "paper"} == {80}     # the faulty runs, calibrated
    assert all(w["successes"] <= row["held_out"][k]["isolation"]["successes"] for k, w in row["within_50ms"].items())
    assert row["worker_s"] > 0
    kinds = row["within_50ms_by_kind"]["study"]
    assert set(kinds) == {"bias", "incipient"}
    assert sum(k["n"] for k in kinds.values()) == row["within_50ms"]["study"]["n"]
    assert sum(k["successes"] for k in kinds.values()) == row["within_50ms"]["study"]["successes"]
    # a 64 N m ramp over 1 s reaches 3.2 N m 50 ms after its onset: below the thresholds a bias step passes
    assert 0.0 <= kinds["incipient"]["reachable"] < kinds["bias"]["reachable"] <= 1.0
    text = (docs / "TUNING.md").read_text()
    assert "| dftc | torque_sensor | paper |" in text and "| dftc | torque_sensor | study |" in text
    name = "paper_config_a__dftc__torque_sensor"
    if row["best"] is not None:       # a feasible trial, trial 0 (the file's own gains) included
        assert "| dftc | torque_sensor | tuned |" in text and row["feasible"] >= 1
        assert (tmp_path / "tuned" / f"{name}.toml").is_file() and name not in untuned(tmp_path / "tuned")
    else:                             # neither trial feasible: no file, and the index says so
        assert row["feasible"] == 0 and f"| paper_config_a | dftc | torque_sensor | 0 of 2 | – |" in text
        assert not (tmp_path / "tuned" / f"{name}.toml").exists() and untuned(tmp_path / "tuned") == (name,)
    assert "| dftc, torque sensor: detects and isolates ≥ 95 % of faults within 50 ms | paper_config_a |" in text
    assert "; by kind: bias " in text and "(a perfect estimate: at most " in text


def _held(err):
    return {"recovery_error": {"median": err}}


def test_the_local_goal_compares_each_variant_at_its_better_gains_and_a_missing_tune_runs_the_study_gains():
    from dftc.studies.tuning_doc import best_tracking, shipped_gains
    tuned_worse = {"held_out": {"study": _held(0.025), "tuned": _held(0.064)}}
    assert best_tracking(tuned_worse) == ("study", " (study gains)")
    assert best_tracking({"held_out": {"study": _held(None), "tuned": _held(0.5)}}) == ("tuned", " (tuned gains)")
    assert shipped_gains(tuned_worse) == ("tuned", "")      # what the tuned set ships, better or not
    untuned_row = {"held_out": {"study": _held(0.1)}}
    assert shipped_gains(untuned_row) == ("study", " (no feasible trial: the study gains)")
    assert best_tracking(None) == shipped_gains(None) == (None, "")
