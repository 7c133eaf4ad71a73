"""make tuning's study on one variant with a tiny budget: the tune, the paper gains' held-out runs,
TUNING.md's rows and the tuned scenario file."""
import json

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
    from dftc.io.scenario import load
    sc = load(base)
    assert (sc.controller["k2"], sc.controller["mu"], sc.controller["rho2"], sc.controller["eta_g"]) == (
        STUDY_GAINS["controller.k2"], STUDY_GAINS["controller.mu"], STUDY_GAINS["controller.rho2"], 0.0)


def test_one_variant_end_to_end(tmp_path):
    docs = tmp_path / "docs"
    doc = run_study(tmp_path / "out", docs, trials=2, workers=1, only={"paper_config_a__dftc__torque_sensor"},
                    log=None, tuned=tmp_path / "tuned")
    (row,) = doc["variants"]
    assert row["trials"] == 2 and set(row["held_out"]) >= {"paper", "study"}
    # the held-out set: 5 seeds x 2 payloads x (fault-free + 3 faults x 2 joints) = 70 runs per set of gains
    assert {h["runs"] for h in row["held_out"].values()} == {70}
    assert {w["n"] for k, w in row["within_50ms"].items() if k != "paper"} == {60}     # the faulty runs, calibrated
    assert all(w["successes"] <= row["held_out"][k]["isolation"]["successes"] for k, w in row["within_50ms"].items())
    assert row["worker_s"] > 0
    text = (docs / "TUNING.md").read_text()
    assert "| dftc | torque_sensor | paper |" in text and "| dftc | torque_sensor | study |" in text
    assert row["best"] is not None      # a trial, or the file's own gains where no trial beats them
    assert "| dftc | torque_sensor | tuned |" in text
    assert (tmp_path / "tuned" / "paper_config_a__dftc__torque_sensor.toml").is_file()
    assert "| dftc, torque sensor: detects and isolates ≥ 95 % of faults within 50 ms | paper_config_a |" in text
