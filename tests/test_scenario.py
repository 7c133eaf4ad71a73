"""The scenario schema: the shipped files, and rejection of every kind of bad input."""
from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import pytest

from dftc.io.scenario import Scenario, ScenarioError, from_dict, load, shipped

from helpers import setter as _set

PAPER_OBSERVER = {"kappa1": 10.0, "kappa2": 30.0, "sigma": 0.02, "eta_f": 0.02,
                  "eta_g": 0.02, "eta_p": 0.01, "lambda": 1.0}
PAPER_CONTROLLER = {"k1": 0.001, "k2": 200.0, "rho1": 10.0, "rho2": 200.0, "mu": 0.01,
                    "eta_f": 0.001, "eta_g": 0.001, "eta_p": 500.0}


@pytest.fixture(scope="module")
def config_a() -> Scenario:
    return shipped("paper_config_a")


@pytest.fixture(scope="module")
def config_b() -> Scenario:
    return shipped("paper_config_b")


FRICTION_TERMS = ("viscous", "position_amplitude", "position_frequency", "coulomb")


def _paper_friction(f: dict) -> dict:
    """The four coefficients of the paper's friction model (Eqs 63-64)."""
    return {k: f[k] for k in FRICTION_TERMS}


def raw_a() -> dict:
    return shipped("paper_config_a").to_dict()


def one_line_error(raw: dict) -> str:
    with pytest.raises(ScenarioError) as info:
        from_dict(raw)
    msg = str(info.value)
    assert msg and "\n" not in msg and "\r" not in msg, msg
    return msg


# ----------------------------------------------------------------------------- shipped scenarios

def test_config_a_values(config_a):
    sc = config_a
    assert sc.name == "paper_config_a"
    assert sc.robot == "config_a"
    assert sc.n_joints == 2
    assert len(sc.friction) == 2 and len(sc.trajectory) == 2
    # Eq (63), joint 1
    assert _paper_friction(sc.friction[0]) == {"viscous": 1.0, "position_amplitude": 10.0,
                                               "position_frequency": 3.0, "coulomb": 2.0}
    assert _paper_friction(sc.friction[1]) == {"viscous": 1.2, "position_amplitude": 5.0,
                                               "position_frequency": 2.0, "coulomb": 1.0}
    # Eq (65): q1d = 0.5 cos t + 0.2 sin 3t
    assert sc.trajectory[0] == {"offset": 0.0, "cos": [[0.5, 1.0]], "sin": [[0.2, 3.0]]}
    # Eq (67)
    assert sc.faults == [{"joint": 1, "onset": 6.0, "kind": "expression", "expression": "8"}]
    assert len(sc.programs) == 1
    assert sc.programs[0].evaluate(0.3, -1.0, 7.0, 1.0) == 8.0
    assert sc.simulation["dt"] == 1e-4
    assert sc.simulation["duration"] == 20.0
    assert sc.simulation["control_period"] == 1e-4
    assert sc.simulation["q0"] is None and sc.simulation["dq0"] is None


def test_config_b_values(config_b):
    sc = config_b
    assert sc.name == "paper_config_b"
    assert sc.robot == "config_b"
    assert sc.n_joints == 4
    assert len(sc.friction) == 4 and len(sc.trajectory) == 4
    assert _paper_friction(sc.friction[3]) == {"viscous": 3.0, "position_amplitude": 2.0,
                                               "position_frequency": 1.0, "coulomb": 2.0}
    # Eq (68)
    assert sc.faults == [{"joint": 1, "onset": 5.0, "kind": "expression", "expression": "10*sin(2*q)*dq"}]
    assert sc.programs[0].evaluate(0.25, 2.0, 6.0, 1.0) == pytest.approx(10 * 0.479425538604203 * 2.0)


@pytest.mark.parametrize("name", ["paper_config_a", "paper_config_b"])
def test_shipped_use_the_papers_parameters(name):
    sc = shipped(name)
    for key, value in PAPER_OBSERVER.items():
        assert sc.observer[key] == value, f"observer.{key}"
    for key, value in PAPER_CONTROLLER.items():
        assert sc.controller[key] == value, f"controller.{key}"
    assert sc.controller["boundary_layer"] == 0.0
    assert sc.controller["compensate"] is True


def test_shipped_a_and_b_share_observer_controller_networks(config_a, config_b):
    assert config_a.observer == config_b.observer
    assert config_a.controller == config_b.controller
    assert config_a.networks == config_b.networks


def test_unknown_shipped_name():
    with pytest.raises(ScenarioError, match="paper_config_a"):
        shipped("paper_config_c")


# ----------------------------------------------------------------------------- rejection

def _delete(path):
    def mutate(raw):
        node = raw
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]
    return mutate


def _drop_trajectory(raw):
    raw["trajectory"].pop()


def _three_joints(raw):
    raw["robot"]["joints"].append(copy.deepcopy(raw["robot"]["joints"][0]))


# (id, mutation, substrings that the message must contain)
REJECTIONS = [
    # unknown keys
    ("unknown-top", _set(("bogus",), 1), ["bogus", "unknown", "allowed"]),
    ("unknown-observer", _set(("observer", "kappa3"), 1.0), ["observer.kappa3", "unknown", "kappa2"]),
    ("unknown-controller", _set(("controller", "gain"), 1.0), ["controller.gain", "unknown"]),
    ("unknown-simulation", _set(("simulation", "solver"), "euler"), ["simulation.solver", "unknown"]),
    ("unknown-fault", _set(("faults", 0, "start"), 1.0), ["faults[0].start", "unknown", "onset"]),
    ("unknown-friction", _set(("robot", "joints", 0, "friction", "stiction"), 1.0),
     ["robot.joints[0].friction.stiction", "unknown", "coulomb"]),
    # wrong types
    ("string-for-number", _set(("observer", "kappa1"), "10"), ["observer.kappa1", "number"]),
    ("bool-for-number", _set(("controller", "k2"), True), ["controller.k2", "number"]),
    ("list-for-table", _set(("observer",), [1.0, 2.0]), ["observer", "table"]),
    ("list-for-friction-table", _set(("robot", "joints", 1, "friction"), [1.0]),
     ["robot.joints[1].friction", "table"]),
    ("float-for-joint", _set(("faults", 0, "joint"), 1.0), ["faults[0].joint", "integer"]),
    ("string-for-bool", _set(("controller", "compensate"), "yes"), ["controller.compensate", "true or false"]),
    ("table-for-faults", _set(("faults",), {"joint": 1, "onset": 0.0, "expression": "1"}),
     ["faults", "array of tables"]),
    # out of range: the message says what is allowed
    ("negative-kappa2", _set(("observer", "kappa2"), -1.0), ["observer.kappa2", "> 0", "-1"]),
    ("zero-sigma", _set(("observer", "sigma"), 0.0), ["observer.sigma", "> 0"]),
    ("zero-rho1", _set(("controller", "rho1"), 0.0), ["controller.rho1", "> 0"]),
    ("negative-viscous", _set(("robot", "joints", 0, "friction", "viscous"), -0.5),
     ["robot.joints[0].friction.viscous", ">= 0"]),
    ("zero-dt", _set(("simulation", "dt"), 0.0), ["simulation.dt", ">= 1e-06"]),
    ("huge-dt", _set(("simulation", "dt"), 0.1), ["simulation.dt", "<= 0.01"]),
    ("nan-dt", _set(("simulation", "dt"), float("nan")), ["simulation.dt", "finite"]),
    ("negative-duration", _set(("simulation", "duration"), -1.0), ["simulation.duration", "> 0"]),
    ("control-period-not-multiple", _set(("simulation", "control_period"), 1.5e-4),
     ["simulation.control_period", "multiple of dt"]),
    ("control-period-below-dt", _set(("simulation", "control_period"), 5e-5),
     ["simulation.control_period", "multiple of dt"]),
    ("record-every-zero", _set(("simulation", "record_every"), 0), ["simulation.record_every", "[1,"]),
    ("fault-joint-3-of-2", _set(("faults", 0, "joint"), 3), ["faults[0].joint", "[1, 2]", "3"]),
    ("fault-joint-0", _set(("faults", 0, "joint"), 0), ["faults[0].joint", "[1,"]),
    ("negative-onset", _set(("faults", 0, "onset"), -1.0), ["faults[0].onset", ">= 0"]),
    ("g-band-above-one", _set(("controller", "g_band"), [2.0, 3.0]), ["controller.g_band", "0 < low <= 1 <= high"]),
    ("g-band-three-values", _set(("controller", "g_band"), [0.5, 1.0, 2.0]), ["controller.g_band"]),
    ("rbf-count-zero", _set(("networks", "f", "q"), [-1.0, 1.0, 0]), ["networks.f.q[2]", "[1, 50]"]),
    ("rbf-high-below-low", _set(("networks", "g", "q"), [1.0, -1.0, 5]), ["networks.g.q", "high must exceed low"]),
    ("rbf-zero-width", _set(("networks", "p_observer", "width"), 0.0), ["networks.p_observer.width", ">= 1e-06"]),
    ("bad-name", _set(("name",), "../evil"), ["name", "letters, digits"]),
    # wrong counts
    ("one-trajectory-for-two-joints", _drop_trajectory, ["trajectory", "expected 2", "got 1"]),
    ("three-joint-entries", _three_joints, ["robot.joints", "2 joints", "got 3"]),
    ("q0-length-3", _set(("simulation", "q0"), [0.0, 0.0, 0.0]), ["simulation.q0", "expected 2", "got 3"]),
    ("dq0-length-1", _set(("simulation", "dq0"), [0.0]), ["simulation.dq0", "expected 2", "got 1"]),
    ("trajectory-pair-length", _set(("trajectory", 0, "cos"), [[0.5, 1.0, 2.0]]), ["trajectory[0].cos[0]"]),
    # bad expressions: the whitelist of dftc.components.expr
    ("expr-unknown-name", _set(("faults", 0, "expression"), "x+1"), ["faults[0].expression", "'x'", "allowed"]),
    ("expr-import", _set(("faults", 0, "expression"), "__import__('os')"),
     ["faults[0].expression", "__import__"]),
    ("expr-attribute", _set(("faults", 0, "expression"), "q.real"), ["faults[0].expression", "not allowed"]),
    ("expr-empty", _set(("faults", 0, "expression"), ""), ["faults[0].expression"]),
    ("expr-arity", _set(("faults", 0, "expression"), "sin(q,dq)"), ["faults[0].expression", "sin()", "1"]),
    ("expr-syntax", _set(("faults", 0, "expression"), "8 +"), ["faults[0].expression", "syntax"]),
    ("expr-multiline", _set(("faults", 0, "expression"), "1 +\nfoo(q)"), ["faults[0].expression"]),
    ("expr-not-string", _set(("faults", 0, "expression"), 8), ["faults[0].expression", "string"]),
    # missing required fields
    ("missing-name", _delete(("name",)), ["name", "required"]),
    ("missing-robot", _delete(("robot",)), ["robot", "required"]),
    ("missing-robot-model", _delete(("robot", "model")), ["robot: give exactly one of model, urdf, modules"]),
    ("missing-trajectory", _delete(("trajectory",)), ["trajectory", "required"]),
    ("missing-fault-expression", _delete(("faults", 0, "expression")), ["faults[0].expression", "required"]),
    ("missing-fault-joint", _delete(("faults", 0, "joint")), ["faults[0].joint", "required"]),
    # robot model
    ("bad-robot-model", _set(("robot", "model"), "puma560"), ["robot.model", "'config_a'", "'config_b'", "puma560"]),
]


@pytest.mark.parametrize("mutate, needles", [r[1:] for r in REJECTIONS], ids=[r[0] for r in REJECTIONS])
def test_rejected(mutate, needles):
    raw = raw_a()
    from_dict(copy.deepcopy(raw))  # the unmutated copy is valid
    mutate(raw)
    msg = one_line_error(raw)
    for needle in needles:
        assert needle in msg, f"{needle!r} not in {msg!r}"


def test_first_path_component_names_the_field():
    """Messages start with the field path, so the user sees where to look."""
    raw = raw_a()
    raw["observer"]["kappa2"] = -3.0
    assert one_line_error(raw).startswith("observer.kappa2:")
    raw = raw_a()
    raw["faults"][0]["joint"] = 3
    assert one_line_error(raw).startswith("faults[0].joint:")


def test_not_a_table():
    assert "\n" not in one_line_error([1, 2])


def test_defaults_are_filled():
    raw = raw_a()
    for key in ("simulation", "observer", "controller", "networks", "faults", "description"):
        del raw[key]
    raw["robot"] = {"model": "config_a"}
    sc = from_dict(raw)
    assert sc.observer == shipped("paper_config_a").observer  # the paper's values are the defaults
    assert sc.controller["k2"] == 200.0 and sc.controller["g_band"] == [0.2, 5.0]
    assert sc.simulation["dt"] == 1e-4 and sc.simulation["integrator"] == "rk4"
    assert sc.faults == [] and sc.programs == []
    assert sc.description == ""
    assert [_paper_friction(f) for f in sc.friction] == [
        {"viscous": 0.0, "coulomb": 0.0, "position_amplitude": 0.0, "position_frequency": 0.0}] * 2
    assert sc.friction[0] == sc.friction[1] and sc.friction[0] is not sc.friction[1]


def test_defaults_are_not_shared_between_scenarios():
    raw = raw_a()
    del raw["controller"]
    first = from_dict(copy.deepcopy(raw))
    with pytest.raises(TypeError, match="replace"):
        first.controller["g_band"].append(99.0)
    band = copy.deepcopy(first.controller["g_band"])   # a plain copy may change ...
    band.append(99.0)
    second = from_dict(copy.deepcopy(raw))
    assert second.controller["g_band"] == [0.2, 5.0] and first.controller["g_band"] == [0.2, 5.0]


# ----------------------------------------------------------------------------- files

def test_load_not_toml(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text('name = "x"\n[robot\nmodel = "config_a"\n', encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load(p)
    msg = str(info.value)
    assert "\n" not in msg and "not valid TOML" in msg and "broken.toml" in msg


def test_load_binary_file(tmp_path):
    p = tmp_path / "image.toml"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00\x00")
    with pytest.raises(ScenarioError) as info:
        load(p)
    msg = str(info.value)
    assert "\n" not in msg and "image.toml" in msg


def test_load_missing_file(tmp_path):
    p = tmp_path / "nowhere.toml"
    with pytest.raises(ScenarioError) as info:
        load(p)
    msg = str(info.value)
    assert "\n" not in msg and "nowhere.toml" in msg and "cannot read" in msg


def test_load_directory(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load(tmp_path)
    assert "\n" not in str(info.value)


def test_load_valid_file_reports_its_source(tmp_path, config_a):
    text = Path(config_a.source).read_text(encoding="utf-8")
    p = tmp_path / "copy.toml"
    p.write_text(text, encoding="utf-8")
    sc = load(p)
    assert sc.source == str(p)
    assert _fields(sc) == _fields(config_a)


# ----------------------------------------------------------------------------- copies

def _fields(sc: Scenario) -> dict:
    """Every field except where it came from; programs by their text."""
    out = {f.name: getattr(sc, f.name) for f in dataclasses.fields(sc) if f.name not in ("source", "programs", "given")}
    out["programs"] = [p.text for p in sc.programs]
    return out


def test_with_simulation(config_a):
    before = copy.deepcopy(_fields(config_a))
    half = config_a.with_simulation(dt=5e-5)
    assert half is not config_a
    assert half.simulation["dt"] == 5e-5
    assert {k: v for k, v in half.simulation.items() if k != "dt"} == \
           {k: v for k, v in config_a.simulation.items() if k != "dt"}
    a, h = _fields(config_a), _fields(half)
    a.pop("simulation"), h.pop("simulation")
    assert a == h
    assert half.source == config_a.source
    assert _fields(config_a) == before  # the original is untouched


def test_with_simulation_is_validated(config_a):
    with pytest.raises(ScenarioError, match="simulation.dt"):
        config_a.with_simulation(dt=0.0)
    with pytest.raises(ScenarioError, match="simulation.control_period"):
        config_a.with_simulation(dt=3e-5)  # 1e-4 is not a whole multiple of 3e-5
    with pytest.raises(ScenarioError, match="simulation.bogus"):
        config_a.with_simulation(bogus=1)


@pytest.mark.parametrize("name", ["paper_config_a", "paper_config_b"])
def test_to_dict_round_trip(name):
    sc = shipped(name)
    raw = sc.to_dict()
    again = from_dict(raw)
    assert _fields(again) == _fields(sc)
    assert again.to_dict() == raw
    raw["observer"]["kappa1"] = 99.0  # to_dict is a deep copy
    assert sc.observer["kappa1"] == 10.0


def test_round_trip_without_optional_fields():
    raw = raw_a()
    del raw["description"]
    raw["simulation"]["q0"] = [0.1, -0.2]
    sc = from_dict(raw)
    again = from_dict(sc.to_dict())
    assert _fields(again) == _fields(sc)
    assert again.simulation["q0"] == [0.1, -0.2] and again.simulation["dq0"] is None
    assert sc.with_simulation(duration=7.0).simulation["duration"] == 7.0
