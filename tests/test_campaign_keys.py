"""A campaign file's misspelt keys are answered with the campaign's own keys; a component name no
built-in has hints at --plugin; an axis over one component's fields crosses only that component's
runs; a null metric says why."""
from __future__ import annotations

import copy
from collections import Counter

import pytest

from dftc.io import scenario
from dftc.io.schema import ScenarioError
from dftc.studies.campaign import expand, nulls, spec

BASE = {
    "name": "t",
    "bases": ["paper_config_a"],
    "set": {"simulation.duration": 3.0, "simulation.control_period": 1e-3},
    "axes": {"controller": ["dftc", "pid", "smc"], "regime": ["practical"], "observer": ["local"],
             "seed": [1, 2], "fault_kind": ["none", "bias"], "fault_magnitude": [4.0], "fault_joint": "all",
             "fault_onset": [1.5]},
    "recovery": {"time": 0.5, "tolerance": 0.05},
}


def _error(change) -> str:
    raw = copy.deepcopy(BASE)
    change(raw)
    with pytest.raises(ScenarioError) as exc:
        spec.from_dict(raw)
    text = str(exc.value)
    assert "\n" not in text
    return text


def test_a_misspelt_axis_is_named_with_the_campaigns_axes():
    text = _error(lambda r: r["axes"].__setitem__("fault_onsets", r["axes"].pop("fault_onset")))
    assert text.startswith("axes.fault_onsets: unknown axis (did you mean 'fault_onset'?); allowed: the axes "
                           "controller, observer, regime, gains, preset, seed, fault_kind, fault_joint, "
                           "fault_magnitude, fault_onset, or a scenario field's dotted path starting at ")
    assert text.count("did you mean") == 1 and "robot" in text.split("starting at ")[1]   # the scenario tables listed
    text = _error(lambda r: r["axes"].__setitem__("controlers", ["pid"]))
    assert text.startswith("axes.controlers: unknown axis (did you mean 'controller'?)")
    text = _error(lambda r: r["axes"].__setitem__("fault_magnitud", {"bias": [1.0]}))   # a table: its first key
    assert text.startswith("axes.fault_magnitud.bias: unknown axis (did you mean 'fault_magnitude'?)")


def test_misspelt_keys_of_the_other_tables_name_their_own_keys():
    assert _error(lambda r: r.__setitem__("chunksize", 4)) == (
        "chunksize: unknown top-level key (did you mean 'chunk_size'?); allowed: axes, bases, chunk_size, "
        "description, fault_parameters, mode, name, recovery, sampler_seed, samples, set, tuned")
    assert _error(lambda r: r["recovery"].__setitem__("tolerence", 0.1)) == (
        "recovery.tolerence: unknown key (did you mean 'tolerance'?); allowed: time, tolerance")
    text = _error(lambda r: r["set"].__setitem__("simulaton.duration", 3.0))
    assert text.startswith("set.simulaton.duration: unknown scenario field (did you mean 'simulation'?)")
    text = _error(lambda r: r.__setitem__("fault_parameters", {"incipient": {"rmap": 1.0}}))
    assert text == "fault_parameters.incipient.rmap: unknown parameter (did you mean 'ramp'?); allowed: ramp"
    text = _error(lambda r: r["set"].__setitem__("controller.k22", 3.0))     # deeper: the scenario's own keys
    assert "controller.k22: unknown key (did you mean 'k2'?) (allowed: boundary_layer," in text


def test_a_component_name_no_built_in_has_hints_at_a_plugin():
    text = _error(lambda r: r["axes"].__setitem__("controller", ["dftc", "super_twisting"]))
    assert text == ("axes.controller[1]: must be one of 'dftc', 'dftc_nocomp', 'pid', 'computed_torque', 'smc', "
                    "got 'super_twisting' (a component of a plugin? pass --plugin FILE)")
    text = _error(lambda r: r["axes"].__setitem__("observer", ["disturbance_observer"]))
    assert text.endswith("got 'disturbance_observer' (a component of a plugin? pass --plugin FILE)")
    assert _error(lambda r: r["axes"].__setitem__("controller", ["pdi"])).endswith("got 'pdi' (did you mean 'pid'?)")
    sc = scenario.shipped("paper_config_a")
    for field, value in (("controller.kind", "super_twisting"), ("observer.level", "disturbance_observer")):
        with pytest.raises(ScenarioError) as exc:
            scenario.from_dict({**sc.to_dict(), field.split(".")[0]: {**sc.to_dict()[field.split(".")[0]],
                                                                       field.split(".")[1]: value}})
        assert str(exc.value).startswith(f"{field}: must be one of 'dftc'" if field == "controller.kind" else
                                         f"{field}: must be one of 'local'")
        assert str(exc.value).endswith(f"got {value!r} (a component of a plugin? pass --plugin FILE)")
    raw = sc.to_dict()
    raw["faults"] = [{"joint": 1, "onset": 1.0, "kind": "dead_zone", "width": 1.0}]
    with pytest.raises(ScenarioError) as exc:
        scenario.from_dict(raw)
    assert str(exc.value).startswith("faults[0].kind: must be one of 'expression', ") and str(exc.value).endswith(
        "got 'dead_zone' (a component of a plugin? pass --plugin FILE)")


def test_an_axis_over_a_components_fields_crosses_only_its_runs():
    raw = copy.deepcopy(BASE)
    raw["axes"]["baselines.smc.gain"] = [10.0, 20.0, 40.0]
    c = spec.from_dict(raw)
    rows = expand.runs(c)
    per_seed = 1 + 2                  # none, bias on joints 1 and 2
    assert len(rows) == expand.count(c) == (1 + 1 + 3) * 2 * per_seed == 30
    assert Counter((r["controller"], r["baselines.smc.gain"]) for r in rows) == {
        ("dftc", None): 6, ("pid", None): 6, ("smc", 10.0): 6, ("smc", 20.0): 6, ("smc", 40.0): 6}
    k = next(i for i, r in enumerate(rows) if r["controller"] == "smc" and r["baselines.smc.gain"] == 40.0)
    assert expand.scenario_of(c, rows[k], k).baselines["smc"]["gain"] == 40.0
    k = next(i for i, r in enumerate(rows) if r["controller"] == "pid")
    assert expand.scenario_of(c, rows[k], k).baselines["smc"]["gain"] == 50.0      # the base's own
    assert expand.owner("baselines.smc.gain") == ("controller", "smc") and expand.owner("controller.k2") is None
    from dftc.studies.campaign.report_files import breakdown
    assert "baselines.smc.gain" in breakdown(c, rows)
    raw.update(mode="random", samples=200)
    drawn = expand.runs(spec.from_dict(raw))
    assert {r["baselines.smc.gain"] for r in drawn if r["controller"] != "smc"} == {None}
    assert {r["baselines.smc.gain"] for r in drawn if r["controller"] == "smc"} == {10.0, 20.0, 40.0}


def test_a_null_metric_says_why():
    # the smoke campaign as it was: 2 s runs, the fault at 1 s, so the post window [2 s, end] has no sample
    assert nulls.estimate(None, 1, True, 2.0, 1.999, 2.0, 1.0) == \
        "post window [onset + 1 s, end] empty: runs 2 s, fault at 1 s"
    assert nulls.estimate(None, 1, False, 2.0, 1.2, 2.0, 1.0) == "diverged before its post window [onset + 1 s, end]"
    assert nulls.estimate(0.3, 1, True, 2.0, 2.999, 3.0, 1.0) is None
    assert nulls.estimate(None, None, True, None, 2.999, 3.0, None) == "no fault"
    assert nulls.recovery(None, True, 3.5, 2.999, 3.0, 2.5, 1.0) == \
        "recovery window [onset + 1 s, end] empty: runs 3 s, fault at 2.5 s"
    runs = [{"estimate_nrmse": None, "estimate_nrmse_null": "a"}] * 3 + [{"estimate_nrmse": 0.2}] + \
        [{"estimate_nrmse": None, "estimate_nrmse_null": "b"}]
    assert nulls.tally(runs, "estimate_nrmse") == {"a": 3, "b": 1}
    assert nulls.explain({"a": 3, "b": 1}, 5) == " (null in 4 of 5: a: 3; b: 1)"
    assert nulls.explain({"a": 4}, 4) == " (a)" and nulls.explain({}, 4) == "" and nulls.explain({}, 0) == \
        " (no run to measure)"


def test_an_axis_over_a_plugin_components_fields_crosses_only_its_runs():
    from pathlib import Path
    from dftc.components import registry
    with registry.isolated():
        registry.load_plugin(str(Path(__file__).resolve().parents[1] / "examples" / "super_twisting.py"))
        raw = copy.deepcopy(BASE)
        raw["axes"].update({"controller": ["dftc", "super_twisting"], "seed": [1],
                            "components.super_twisting.alpha": [20.0, 40.0]})
        c = spec.from_dict(raw)
        rows = expand.runs(c)
        assert expand.owner("components.super_twisting.alpha") == ("controller", "super_twisting")
        assert Counter((r["controller"], r["components.super_twisting.alpha"]) for r in rows) == {
            ("dftc", None): 3, ("super_twisting", 20.0): 3, ("super_twisting", 40.0): 3}
        k = next(i for i, r in enumerate(rows) if r["components.super_twisting.alpha"] == 40.0)
        assert expand.scenario_of(c, rows[k], k).to_dict()["components"]["super_twisting"]["alpha"] == 40.0


def test_an_axis_over_a_component_no_run_runs_is_refused(tmp_path):
    text = _error(lambda r: (r["axes"].__setitem__("controller", ["dftc", "pid"]),
                             r["axes"].__setitem__("baselines.smc.gain", [10.0, 20.0])))
    assert text == ("axes.baselines.smc.gain: no run runs controller 'smc' (axes.controller), so the axis would "
                    "change nothing")
    from dftc.studies.campaign.columns import read_dataframe
    with pytest.raises(ValueError, match="holds no campaign results"):
        read_dataframe(tmp_path / "typo")
