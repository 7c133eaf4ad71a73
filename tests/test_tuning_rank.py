"""docs/TUNING_RANK.md's agreement of two lengths of run: Spearman's rho and the best's rank, by hand."""
import pytest

from dftc.studies.tune import from_dict
from dftc.studies.tuning_rank import FILE, agreement, document, spread, with_duration
from dftc.studies.tuning_study import tuning_file, write_base


def test_agreement_is_spearmans_rho_over_the_sets_feasible_on_both():
    a = {"0": 1.0, "1": 2.0, "2": 3.0, "3": 4.0, FILE: 0.5}
    b = {"0": 1.5, "1": 1.0, "2": 3.5, "3": 9.0}          # FILE infeasible on b: left out
    g = agreement(a, b)
    # ranks over 0..3: a = 1 2 3 4, b = 2 1 3 4; d^2 = 1 + 1 = 2; rho = 1 - 6 * 2 / (4 * 15) = 0.8
    assert g["n"] == 4 and g["spearman"] == pytest.approx(0.8, abs=1e-12)
    assert g["best"] == "0" and g["best_rank"] == 2 and g["best_of_b"] == "1"
    assert agreement({"0": 1.0, "1": 2.0}, {"0": 1.0, "1": 2.0})["spearman"] is None     # too few to rank
    same = agreement(a, {k: 3 * v + 1 for k, v in a.items()})
    assert same["spearman"] == pytest.approx(1.0) and same["best_rank"] == 1


def test_the_held_out_set_at_another_length_changes_only_the_length(tmp_path):
    base = write_base("paper_config_a", tmp_path)
    tune = from_dict(tuning_file("paper_config_a", "dftc", "torque_sensor", str(base), 8), str(tmp_path / "t.toml"))
    long = with_duration(tune.held_out, 20.0)
    assert long.set["simulation.duration"] == 20.0 and tune.held_out.set["simulation.duration"] == 3.0
    assert {k: v for k, v in long.set.items() if k != "simulation.duration"} == \
        {k: v for k, v in tune.held_out.set.items() if k != "simulation.duration"}
    assert long.axes == tune.held_out.axes and long.name != tune.held_out.name
    assert long.digest() != tune.held_out.digest()
    doc = {"durations": [3.0, 20.0], "trials": 24, "variants": [
        {"variant": "v", "sets": {"3": 3, "20": 3}, "objective": {"3": {"0": 1.0, "1": 2.0, FILE: 3.0}, "20": {"0": 2.0, "1": 1.0, FILE: 4.0}},
         "feasible": {"3": ["0", "1", FILE], "20": ["0", "1", FILE]},
         "agreement": agreement({"0": 1.0, "1": 2.0, FILE: 3.0}, {"0": 2.0, "1": 1.0, FILE: 4.0})}]}
    text = document(doc)
    assert "| v | 3 / 3 | 3 | 3 | 0.5 | 2 of 3 | 1 → 2 | trial 1 (1) |" in text


def test_the_long_runs_check_sets_spread_over_the_short_ranking():
    objectives = {i: float(i) for i in range(25)}
    objectives[7] = None                                    # infeasible: last
    picked = spread(objectives, 12)
    assert len(picked) == 12 == len(set(picked)) and picked[0] == 0 and picked[-1] == 7
    assert picked[:3] == [0, 2, 4] and spread({1: 2.0, 2: 1.0}, 12) == [2, 1]
