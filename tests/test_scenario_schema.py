"""The JSON Schema of scenario files (docs/scenario.schema.json, ``dftc schema``) against the check.

jsonschema, an independent validator, must accept every shipped scenario file and refuse what
``dftc validate`` refuses for a type, a range, a choice, a missing or an unknown key.
"""
import copy
import json
import tomllib
from pathlib import Path

import jsonschema
import pytest

from dftc.io import scenario
from dftc.io.json_schema import scenario_schema
from dftc.io.schema import ScenarioError

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "src" / "dftc" / "scenarios").glob("*.toml"))


@pytest.fixture(scope="module")
def validator():
    schema = scenario_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_the_committed_schema_is_what_dftc_schema_writes():
    committed = json.loads((ROOT / "docs" / "scenario.schema.json").read_text())
    assert committed == json.loads(json.dumps(scenario_schema())), "run: dftc schema --out docs/scenario.schema.json"


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_scenario_file_is_valid_under_the_schema(validator, path):
    raw = tomllib.loads(path.read_text())
    errors = sorted(validator.iter_errors(raw), key=str)
    assert not errors, errors[0].message
    assert len(SHIPPED) >= 8


def test_the_filled_scenarios_are_valid_too(validator):
    """Every default written out (Scenario.to_dict) is inside its own range."""
    for name in scenario.SHIPPED:
        d = scenario.shipped(name).to_dict()
        errors = list(validator.iter_errors(d))
        assert not errors, (name, errors[0].json_path, errors[0].message)


@pytest.mark.parametrize("path, value", [
    ("controller.rho1", 0.0),                     # exclusive minimum
    ("controller.kind", "lqr"),                   # not a registered controller
    ("observer.kappa2", "30"),                    # a string for a number
    ("simulation.dt", 1.0),                       # above 1e-2
    ("baselines.smc.gain", -1.0),
    ("faults", [{"joint": 1, "onset": 1.0, "kind": "bias"}]),   # bias without its value
    ("faults", [{"joint": 1, "onset": 1.0, "kind": "bias", "value": 1.0, "ramp": 2.0}]),  # a key of another kind
    ("networks.f.width", 0.0),
    ("sensors.delay", 2.5),                       # an integer
    ("controller.compensate", 1),                 # a boolean
    ("uncertainty.per_joint", [{"mass": 0.1}]),   # per_joint without its joint
])
def test_what_the_check_refuses_the_schema_refuses(validator, path, value):
    raw = tomllib.loads((ROOT / "src" / "dftc" / "scenarios" / "paper_config_a.toml").read_text())
    node = raw
    keys = path.split(".")
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = copy.deepcopy(value)
    with pytest.raises(ScenarioError):
        scenario.from_dict(copy.deepcopy(raw))
    assert list(validator.iter_errors(raw)), f"the schema accepts {path} = {value!r}"


def test_an_unknown_key_is_refused_at_every_level(validator):
    raw = tomllib.loads((ROOT / "src" / "dftc" / "scenarios" / "paper_config_a.toml").read_text())
    for where in (raw, raw.setdefault("simulation", {}), raw.setdefault("observer", {})):
        where["typo"] = 1.0
        assert list(validator.iter_errors(raw))
        del where["typo"]
    assert not list(validator.iter_errors(raw))
