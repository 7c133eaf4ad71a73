"""Every field of the realism layer refuses bad input in one line that names it, exit 2, through
the CLI (``dftc run FILE --out DIR``, before anything runs or is written) and through
Scenario.replace: seed, run, preset, every key of [uncertainty], [sensors] and [actuators]
(wrong type, out of range), the per_joint entries, the relations between a value and its
spread, payload_at against the run's end, unknown keys."""
from __future__ import annotations

import copy
import functools
import re

import pytest

from dftc.io import realism
from dftc.io.scenario import ScenarioError, shipped

from helpers import run_main, shortened, to_toml

DURATION = 0.25


@functools.lru_cache(maxsize=None)
def base():
    return shortened(shipped("paper_config_a"), DURATION)


def base_raw() -> dict:
    """base() as a dict without the realism layer's fields (all at their defaults), so that a
    preset fills them as it would in a file that leaves them out."""
    raw = base().to_dict()
    assert base().is_ideal() and raw["seed"] == 0 and raw["run"] == 0 and raw["preset"] == "ideal"
    for key in ("seed", "run", "preset", *realism.TABLES):
        del raw[key]
    return raw


# out-of-range values of every key (the preset fills none of them: the default ideal preset)
OUT_OF_RANGE = {
    "uncertainty": {
        "mass": -0.95, "mass_spread": 0.95, "inertia": 10.5, "inertia_spread": -0.1,
        "com": [0.0, 0.0, 1.5], "com_spread": 1.5, "rotor_inertia": -1.0, "rotor_inertia_spread": 1.0,
        "friction": -0.91, "friction_spread": 0.91, "stribeck": -0.1, "stribeck_spread": 2e6,
        "stribeck_velocity": 0.0, "payload_mass": 2e6, "payload_mass_spread": -1.0,
        "payload_com": [0.0, 0.0, 2e3], "payload_at": -0.1,
    },
    "sensors": {
        "position_resolution": 1.5, "velocity": "estimated", "velocity_noise": -0.1, "velocity_cutoff": -1.0,
        "torque_noise": 2e6, "torque_bias": -2e6, "torque_bias_spread": -0.1, "torque_scale": -0.95,
        "torque_scale_spread": 0.95, "torque_resolution": -0.02, "torque_bandwidth": 2e9, "delay": 1001,
    },
    "actuators": {"bandwidth": -1.0, "resolution": 2e6},
}


def wrong_type(table: str, key: str):
    return 1.0 if (table, key) == ("sensors", "velocity") else "x"


def field_of(table, key, value):
    """The field an error about ``value`` at table.key names (an entry of a vector: its index)."""
    if key in ("com", "payload_com") and isinstance(value, list) and len(value) == 3:
        bad = next(i for i, x in enumerate(value) if abs(x) > 1.0)
        return f"{table}.{key}[{bad}]"
    return f"{table}.{key}"


CASES = []          # (id, {dotted path: value}, the field the error names)


def case(id_, changes, field):
    CASES.append(pytest.param(changes, field, id=id_))


for t, keys in OUT_OF_RANGE.items():
    for k, v in keys.items():
        case(f"{t}.{k}-range", {f"{t}.{k}": v}, field_of(t, k, v))
        case(f"{t}.{k}-type", {f"{t}.{k}": wrong_type(t, k)}, f"{t}.{k}")
        case(f"{t}.{k}-bool", {f"{t}.{k}": True}, f"{t}.{k}")
        if k in realism.TABLES[t][0]:             # a per-joint key: the same in an override
            case(f"{t}.per_joint.{k}-range", {f"{t}.per_joint": [{"joint": 2, k: v}]},
                 field_of(f"{t}.per_joint[0]", k, v))
for k in ("uncertainty.mass", "sensors.torque_noise", "actuators.bandwidth"):
    case(f"{k}-nan", {k: float("nan")}, k)
    case(f"{k}-inf", {k: float("inf")}, k)
case("sensors.delay-float", {"sensors.delay": 1.0}, "sensors.delay")
case("sensors.delay-negative", {"sensors.delay": -1}, "sensors.delay")
case("uncertainty.com-short", {"uncertainty.com": [0.0, 0.0]}, "uncertainty.com")
case("uncertainty.payload_com-long", {"uncertainty.payload_com": [0.0, 0.0, 0.0, 0.0]}, "uncertainty.payload_com")

for v, id_ in ((-1, "negative"), (2**63, "2**63"), (1.5, "float"), ("7", "string"), (True, "bool")):
    case(f"seed-{id_}", {"seed": v}, "seed")
for v, id_ in ((-1, "negative"), (2**32, "2**32"), (0.5, "float"), ("x", "string")):
    case(f"run-{id_}", {"run": v}, "run")
for v, id_ in (("real", "unknown"), ("Realistic", "case"), (1, "number"), ("", "empty")):
    case(f"preset-{id_}", {"preset": v}, "preset")

for t in realism.TABLES:
    case(f"{t}-not-a-table", {t: 3}, t)
    case(f"{t}-unknown-key", {f"{t}.foo": 1.0}, f"{t}.foo")
    case(f"{t}.per_joint-not-an-array", {f"{t}.per_joint": {"joint": 1}}, f"{t}.per_joint")
    case(f"{t}.per_joint-joint-missing", {f"{t}.per_joint": [{}]}, f"{t}.per_joint[0].joint")
    case(f"{t}.per_joint-joint-0", {f"{t}.per_joint": [{"joint": 0}]}, f"{t}.per_joint[0].joint")
    case(f"{t}.per_joint-joint-3", {f"{t}.per_joint": [{"joint": 3}]}, f"{t}.per_joint[0].joint")
    case(f"{t}.per_joint-joint-float", {f"{t}.per_joint": [{"joint": 1.0}]}, f"{t}.per_joint[0].joint")
    case(f"{t}.per_joint-joint-twice", {f"{t}.per_joint": [{"joint": 2}, {"joint": 1}, {"joint": 2}]},
         f"{t}.per_joint[2].joint")
    case(f"{t}.per_joint-unknown-key", {f"{t}.per_joint": [{"joint": 1, "foo": 1.0}]}, f"{t}.per_joint[0].foo")
for k in realism.UNCERTAINTY_ARM:     # the arm's keys have no per-joint value
    case(f"uncertainty.per_joint-{k}", {"uncertainty.per_joint": [{"joint": 1, k: 0.0}]},
         f"uncertainty.per_joint[0].{k}")
for v, id_ in ((0, "zero"), (101, "101"), (2.5, "float"), ("5", "string"), (True, "bool")):
    case(f"fdi.calibration_runs-{id_}", {"fdi.calibration_runs": v}, "fdi.calibration_runs")

# relations between a value and its spread
for k in ("mass", "inertia", "rotor_inertia", "friction"):
    case(f"uncertainty.{k}-minus-spread", {f"uncertainty.{k}": -0.5, f"uncertainty.{k}_spread": 0.4},
         f"uncertainty.{k}_spread")
case("uncertainty.stribeck_spread-above", {"uncertainty.stribeck": 0.1, "uncertainty.stribeck_spread": 0.2},
     "uncertainty.stribeck_spread")
case("uncertainty.payload_mass_spread-above", {"uncertainty.payload_mass": 0.5,
                                              "uncertainty.payload_mass_spread": 0.6},
     "uncertainty.payload_mass_spread")
case("sensors.torque_scale-minus-spread", {"sensors.torque_scale": -0.5, "sensors.torque_scale_spread": 0.4},
     "sensors.torque_scale_spread")
case("uncertainty.payload_at-end", {"uncertainty.payload_mass": 1.0, "uncertainty.payload_at": DURATION},
     "uncertainty.payload_at")
case("uncertainty.payload_at-after", {"uncertainty.payload_at": DURATION + 0.1}, "uncertainty.payload_at")
case("uncertainty.payload_at-beyond-limit", {"uncertainty.payload_at": 4000.0}, "uncertainty.payload_at")
# a preset fills only what the file leaves out; what the file says is checked
case("realistic-sensors.delay", {"preset": "realistic", "sensors.delay": -1}, "sensors.delay")
case("realistic-sensors-not-a-table", {"preset": "realistic", "sensors": 3}, "sensors")
case("realistic-uncertainty.mass_spread", {"preset": "realistic", "uncertainty.mass": -0.85},
     "uncertainty.mass_spread")

# a relation broken by a per-joint override: the error names that entry as a field path
PER_JOINT_RELATIONS = [
    pytest.param({"uncertainty.mass_spread": 0.45, "uncertainty.per_joint": [{"joint": 2, "mass": -0.5}]},
                 "uncertainty.per_joint[0]", id="uncertainty.per_joint-mass-minus-spread"),
    pytest.param({"uncertainty.per_joint": [{"joint": 1, "stribeck": 0.1, "stribeck_spread": 0.2}]},
                 "uncertainty.per_joint[0]", id="uncertainty.per_joint-stribeck_spread"),
    pytest.param({"sensors.per_joint": [{"joint": 2}, {"joint": 1, "torque_scale": -0.5,
                                                       "torque_scale_spread": 0.45}]},
                 "sensors.per_joint[1]", id="sensors.per_joint-torque_scale-minus-spread"),
]


def apply(raw: dict, changes: dict) -> dict:
    """raw (a scenario as a dict) with each dotted path set."""
    raw = copy.deepcopy(raw)
    for path, value in changes.items():
        node = raw
        *parents, last = path.split(".")
        for key in parents:
            node = node.setdefault(key, {})
        node[last] = value
    return raw


def names(message: str, field: str) -> bool:
    """The message is about exactly that field: it starts with its path and a colon."""
    return message.startswith(field + ": ") and len(message) > len(field) + 10


def refused_by_the_cli(tmp_path, capsys, changes, field):
    src = tmp_path / "bad.toml"
    src.write_text(to_toml(apply(base_raw(), changes)), encoding="utf-8")
    out = tmp_path / "out"
    code, stdout, err = run_main(["run", src, "--out", out], capsys)
    assert code == 2, (code, stdout, err)
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("dftc: error: "), err
    assert "Traceback" not in err and stdout == ""
    assert not out.exists() or not any(out.iterdir())            # nothing ran, nothing written
    return lines[0][len("dftc: error: "):]


def refused_by_replace(changes):
    with pytest.raises(ScenarioError) as info:
        base().replace(changes)
    message = str(info.value)
    assert "\n" not in message and len(message) < 400, message
    return message


@pytest.mark.parametrize("changes, field", CASES)
def test_bad_input_is_one_line_naming_the_field_exit_2(tmp_path, capsys, changes, field):
    message = refused_by_the_cli(tmp_path, capsys, changes, field)
    assert names(message, field), message
    message = refused_by_replace(changes)
    assert names(message, field), message


@pytest.mark.parametrize("changes, entry", PER_JOINT_RELATIONS)
def test_a_relation_broken_in_a_per_joint_entry_is_refused(tmp_path, capsys, changes, entry):
    for message in (refused_by_the_cli(tmp_path, capsys, changes, entry), refused_by_replace(changes)):
        assert "spread" in message, message


@pytest.mark.parametrize("changes, entry", PER_JOINT_RELATIONS)
def test_a_relation_broken_in_a_per_joint_entry_names_that_entry(changes, entry):
    message = refused_by_replace(changes)
    assert re.match(re.escape(entry) + r"\.[a-z_]+: ", message), message


@pytest.mark.parametrize("table, entry, field", [
    ("sensors", "joint = 5\ndelay = 2", "sensors.per_joint[1].joint"),
    ("actuators", "joint = 1\nbandwidth = -3.0", "actuators.per_joint[1].bandwidth"),
    ("uncertainty", "joint = 1\npayload_at = 0.1", "uncertainty.per_joint[1].payload_at"),
])
def test_per_joint_entries_written_as_arrays_of_tables(tmp_path, capsys, table, entry, field):
    src = tmp_path / "bad.toml"
    text = to_toml(base_raw()) + f"\n[[{table}.per_joint]]\njoint = 2\n\n[[{table}.per_joint]]\n{entry}\n"
    src.write_text(text, encoding="utf-8")
    code, _, err = run_main(["run", src, "--out", tmp_path / "out"], capsys)
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith(f"dftc: error: {field}: "), err


def test_every_field_of_the_three_tables_has_bad_input_cases():
    covered = {(t, k) for t, keys in OUT_OF_RANGE.items() for k in keys}
    every = {(t, k) for t, (joint, arm) in realism.TABLES.items() for k in (*joint, *arm)}
    assert covered == every, every ^ covered


def test_good_values_at_the_edges_are_accepted():
    sc = base().replace({
        "seed": 2**63 - 1, "run": 2**32 - 1, "preset": "realistic",
        "uncertainty.mass": -0.5, "uncertainty.mass_spread": 0.39, "uncertainty.stribeck": 0.2,
        "uncertainty.stribeck_spread": 0.2, "uncertainty.payload_mass": 0.5, "uncertainty.payload_mass_spread": 0.5,
        "uncertainty.payload_at": DURATION - 1e-4, "sensors.delay": 1000, "sensors.torque_scale": -0.5,
        "sensors.torque_scale_spread": 0.39, "sensors.per_joint": [{"joint": 2, "velocity": "measured"}],
        "actuators.per_joint": [{"joint": 1, "bandwidth": 0.0}, {"joint": 2}]})
    assert sc.seed == 2**63 - 1 and sc.run == 2**32 - 1 and sc.sensors["delay"] == 1000
    assert realism.per_joint(sc.sensors, "sensors", 2)[1]["velocity"] == "measured"
    assert realism.per_joint(sc.sensors, "sensors", 2)[0]["velocity"] == "difference"   # the preset's


def test_the_realism_fields_survive_a_round_trip_through_a_file(tmp_path):
    from dftc.io.scenario import load
    sc = base().replace({"preset": "realistic", "seed": 5, "run": 3, "uncertainty.payload_com": [0.1, 0.0, 0.0],
                         "sensors.per_joint": [{"joint": 2, "delay": 3}], "actuators.resolution": 0.01})
    p = tmp_path / "again.toml"
    p.write_text(to_toml(sc.to_dict()), encoding="utf-8")
    again = load(p)
    for field in ("seed", "run", "preset", "uncertainty", "sensors", "actuators", "simulation"):
        assert getattr(again, field) == getattr(sc, field), field


@pytest.mark.parametrize("seeds", ["0", "-3", "2.5", "x", "100001"])
def test_the_robustness_study_refuses_a_bad_seed_count_in_one_line(tmp_path, capsys, seeds):
    code, out, err = run_main(["robustness", "--seeds", seeds, "--out", tmp_path / "out"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "--seeds: must be a whole number in [1, 100000]" in err and not (tmp_path / "out").exists()
