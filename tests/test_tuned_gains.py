"""The shipped tuned set's index of variants without a feasible trial (studies/tuned_gains.py): such a
variant keeps its own gains, a stale file of it is removed, and a folder without the file or the index
is an error naming the file."""
import json
import shutil

import pytest

from dftc.io.scenario import ScenarioError
from dftc.studies.tuned_gains import TUNED_DIR, UNTUNED, tuned_changes, untuned, write_untuned

TUNED = "paper_config_a__dftc__torque_sensor"


def test_an_untuned_variant_keeps_its_own_gains_and_loses_a_stale_file(tmp_path):
    shutil.copyfile(TUNED_DIR / f"{TUNED}.toml", tmp_path / f"{TUNED}.toml")
    stale = tmp_path / "paper_config_a__smc__local.toml"
    shutil.copyfile(TUNED_DIR / f"{TUNED}.toml", stale)
    write_untuned(["paper_config_a__smc__local"], ["paper_config_a__smc__local", TUNED], tmp_path)
    assert not stale.exists() and untuned(tmp_path) == ("paper_config_a__smc__local",)
    assert tuned_changes("paper_config_a", "smc", "local", tmp_path) == {}
    mine = tuned_changes("paper_config_a", "dftc", "torque_sensor", tmp_path)
    assert mine == tuned_changes("paper_config_a", "dftc", "torque_sensor") and "fdi.margin" in mine
    with pytest.raises(ScenarioError, match="no tuned gains for arm paper_config_a, controller pid, observer local"):
        tuned_changes("paper_config_a", "pid", "local", tmp_path)


def test_the_index_follows_the_variants_a_study_tuned(tmp_path):
    write_untuned(["a__x__y", "a__x__z"], ["a__x__y", "a__x__z"], tmp_path)
    write_untuned(["a__p__q"], ["a__p__q", "a__x__y"], tmp_path)   # y is now tuned, z was not retuned
    assert untuned(tmp_path) == ("a__p__q", "a__x__z")
    assert json.loads((tmp_path / UNTUNED).read_text()) == {"variants": ["a__p__q", "a__x__z"]}


@pytest.mark.parametrize("text", ["[1, 2]", "{\"variants\": 3}", "{\"variants\": [1]}", "not json"])
def test_a_broken_index_is_an_error_naming_it(tmp_path, text):
    (tmp_path / UNTUNED).write_text(text)
    with pytest.raises(ScenarioError, match=UNTUNED):
        untuned(tmp_path)
