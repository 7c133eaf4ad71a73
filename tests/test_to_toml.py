"""Scenario.to_toml / save and dftc.loads: every shipped scenario and Hypothesis-made ones read back equal;
a description follows replaced faults; a name with a number's point is refused with the allowed form."""
from __future__ import annotations

import copy
import math
import tomllib

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import dftc
from dftc.io.scenario import REPLACED, SHIPPED, ScenarioError, from_dict, loads, shipped

from conftest import budget
from test_fuzz_scenario import BASES, BASE_NAMES, mutated_scenario, short_run


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_reads_back_equal(name, tmp_path):
    sc = shipped(name)
    text = sc.to_toml()
    again = dftc.loads(text)
    assert again == sc and again.to_dict() == sc.to_dict()
    assert [p.text for p in again.programs] == [p.text for p in sc.programs]
    assert tomllib.loads(text)["name"] == name
    path = sc.save(tmp_path / "sub.toml")
    assert dftc.load(path) == sc and dftc.load(path).source == str(path)
    assert loads(again.to_toml()) == sc                 # a second round changes nothing either


def test_a_changed_scenario_reads_back_with_the_change():
    sc = shipped("paper_config_a").replace({"controller.mu": 5.0, "faults[0].expression": "10*sin(t)",
                                            "simulation.duration": 8.0})
    again = loads(sc.to_toml())
    assert again == sc and again.controller["mu"] == 5.0 and again.faults[0]["expression"] == "10*sin(t)"
    assert again != shipped("paper_config_a")         # equality sees the change
    inf = shipped("paper_config_a").replace("robot.joints[0].torque_limit", math.inf)
    assert loads(inf.to_toml()).joints[0]["torque_limit"] == math.inf


def test_control_characters_and_quotes_in_strings_read_back():
    odd = "\x7f DEL, \x00 NUL, \t tab, \" quote, \\ backslash, \u0085 NEL, \u00e9t\u00e9"
    sc = shipped("paper_config_a").replace("description", odd)
    assert loads(sc.to_toml()).description == odd and loads(sc.to_toml()) == sc


def test_loads_refuses_bad_text_in_one_line():
    with pytest.raises(ScenarioError, match=r"^scenario: not valid TOML"):
        loads("name = ")
    with pytest.raises(ScenarioError, match=r"^name: required field is missing$"):
        loads("description = 'x'\n")
    with pytest.raises(ScenarioError, match=r"^scenario: expected TOML text"):
        loads(b"name = 'x'")


def _round_trip(raw: dict) -> None:
    try:
        sc = from_dict(copy.deepcopy(raw))
    except ScenarioError:
        assume(False)                                   # only a valid scenario has a TOML form to check
    again = loads(sc.to_toml())
    assert again == sc
    assert again.to_dict() == sc.to_dict()


@settings(max_examples=budget(2), suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(case=short_run())
def test_hypothesis_short_runs_read_back_equal(case):
    _round_trip(case[0])


@settings(max_examples=budget(2), suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(case=mutated_scenario())
def test_hypothesis_mutated_scenarios_read_back_equal(case):
    _round_trip(case[0])


@settings(max_examples=budget(1), suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(BASE_NAMES), onset=st.floats(0.0, 1.0), value=st.floats(-1e3, 1e3))
def test_hypothesis_changed_faults_read_back_equal(name, onset, value):
    raw = copy.deepcopy(BASES[name])
    raw["faults"] = [{"joint": 1, "onset": onset, "kind": "bias", "value": value}]
    _round_trip(raw)


def test_the_description_follows_replaced_faults():
    sc = shipped("paper_config_a")
    moved = sc.replace("faults[0].onset", 7.0)
    assert moved.description == sc.description + REPLACED
    assert moved.replace("faults[0].onset", 8.0).description == sc.description + REPLACED   # once
    assert moved.given["description"] == moved.description and loads(moved.to_toml()) == moved
    assert sc.replace("controller.mu", 3.0).description == sc.description        # faults unchanged
    assert sc.replace({"faults[0].onset": 7.0, "description": "mine"}).description == "mine"
    assert sc.replace({"faults": [], "description": sc.description}).description == sc.description  # as told
    assert sc.replace("faults[0].onset", 6.0).description == sc.description     # the same faults


@pytest.mark.parametrize("bad,form", [("rho1_0.5", "rho1_0p5"), ("rho1_-0.5", "rho1_m0p5"), ("k+1.5e-3", "k1p5e-3")])
def test_a_name_with_a_number_gets_the_allowed_form(bad, form):
    with pytest.raises(ScenarioError) as exc:
        shipped("paper_config_a").replace("name", bad)
    msg = str(exc.value)
    assert msg.startswith("name: use ASCII letters") and f"allowed form: '{form}'" in msg and "\n" not in msg
    assert shipped("paper_config_a").replace("name", form).name == form      # the form offered is valid
