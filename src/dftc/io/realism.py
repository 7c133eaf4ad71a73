"""A real arm is not its model: the [uncertainty], [sensors] and [actuators] tables and the presets.

* ``[uncertainty]``: how each module's nominal model differs from the plant (the truth). A relative
  error ``x`` (mass, inertia, rotor_inertia, friction) makes the model's value true x (1 + x + d),
  d drawn uniformly in [-x_spread, x_spread] per link or joint (engine/noise.py, keyed by the seed); the
  com error is an offset in metres. The plant alone has the Stribeck friction term and the
  payload (tip mass, attached at ``payload_at``), which no module knows.
* ``[sensors]``: what each module measures of its own joint (quantised position, velocity
  measured or from a filtered difference, joint-torque sensor, delay in samples).
* ``[actuators]``: the torque each module's actuator delivers for its command (torque-loop lag,
  command resolution).

Each table gives defaults for every joint; ``[[<table>.per_joint]]`` entries (``joint = k`` and any
of the table's per-joint keys) override them for one joint. ``preset = "ideal"`` (the default)
leaves all of it at zero: the modules know their arm exactly and sense perfectly.
``preset = "realistic"`` fills what the file leaves out with the figures of docs/REALISM.md.
"""
from __future__ import annotations

from dftc.io.schema import (LENGTH, MASS, MAX_JOINTS, ScenarioError, choice, integer, list_of_tables, num,
    table, vector)

PRESETS_NAMES = ("ideal", "realistic")


_rel = num(-0.9, 10.0)       # a relative model error: the model's value stays above 10 % of the truth
_spread = num(0.0, 0.9)       # the half-width of a uniform draw of it


# per-joint keys of each table: {key: (check, default)}
UNCERTAINTY_JOINT = {
    "mass": (_rel, 0.0), "mass_spread": (_spread, 0.0),            # link i's mass, relative
    "inertia": (_rel, 0.0), "inertia_spread": (_spread, 0.0),      # link i's inertia about its com
    "com": (vector(1.0, 3), [0.0, 0.0, 0.0]), "com_spread": (num(0.0, 1.0), 0.0),   # metres
    "rotor_inertia": (_rel, 0.0), "rotor_inertia_spread": (_spread, 0.0),
    "friction": (_rel, 0.0), "friction_spread": (_spread, 0.0),   # each friction coefficient
    "stribeck": (num(0.0, 1e6), 0.0), "stribeck_spread": (num(0.0, 1e6), 0.0),   # N m, plant only
    "stribeck_velocity": (num(0.0, 1e3, lo_open=True), 0.05),                   # rad/s
}
UNCERTAINTY_ARM = {
    "payload_mass": (num(0.0, MASS), 0.0), "payload_mass_spread": (num(0.0, MASS), 0.0),   # kg
    "payload_com": (vector(LENGTH, 3), None),   # in the last link's frame; None: 2 x its com
    "payload_at": (num(0.0, 3600.0), 0.0),      # s: when the payload is picked up
}
SENSORS_JOINT = {
    "position_resolution": (num(0.0, 1.0), 0.0),      # rad; 0: exact
    "velocity": (choice("measured", "difference"), "measured"),
    "velocity_noise": (num(0.0, 1e3), 0.0),           # rad/s RMS, measured velocity
    "velocity_cutoff": (num(0.0, 1e6), 0.0),          # Hz, low-pass of the difference; 0: none
    "torque_noise": (num(0.0, 1e6), 0.0),             # N m RMS
    "torque_bias": (num(-1e6, 1e6), 0.0),             # N m
    "torque_bias_spread": (num(0.0, 1e6), 0.0),
    "torque_scale": (num(-0.9, 10.0), 0.0),           # relative gain error
    "torque_scale_spread": (_spread, 0.0),
    "torque_resolution": (num(0.0, 1e6), 0.0),        # N m; 0: exact
    "torque_bandwidth": (num(0.0, 1e9), 0.0),         # Hz, first-order; 0: no filter
    "delay": (integer(0, 1000), 0),                   # whole controller samples
}
ACTUATORS_JOINT = {
    "bandwidth": (num(0.0, 1e9), 0.0),                # Hz, first-order torque loop; 0: ideal
    "resolution": (num(0.0, 1e6), 0.0),               # N m of the command; 0: exact
}
TABLES = {"uncertainty": (UNCERTAINTY_JOINT, UNCERTAINTY_ARM), "sensors": (SENSORS_JOINT, {}),
          "actuators": (ACTUATORS_JOINT, {})}

# docs/REALISM.md gives the source of every figure
REALISTIC = {
    "simulation": {"control_period": 1e-3},
    "fdi": {"calibration_runs": 5},      # thresholds over 5 fault-free noise realisations
    "sensors": {"position_resolution": 1.745e-4, "velocity": "difference", "velocity_cutoff": 100.0,
                "torque_noise": 0.005, "torque_resolution": 0.02, "torque_bias_spread": 0.15, "delay": 1},
    "actuators": {"bandwidth": 100.0},
    "uncertainty": {"mass_spread": 0.1, "inertia_spread": 0.1, "rotor_inertia_spread": 0.1,
                    "com_spread": 0.005, "friction_spread": 0.3, "stribeck": 0.3, "stribeck_velocity": 0.05,
                    "payload_mass": 1.0},
}
PRESETS = {"ideal": {}, "realistic": REALISTIC}


def apply_preset(raw: dict, preset: str) -> dict:
    """The scenario as written with the preset's values under the keys it leaves out."""
    fill = PRESETS[preset]
    out = dict(raw)
    for name, values in fill.items():
        given = raw.get(name, {})
        if isinstance(given, dict):      # anything else fails its own table's check later
            out[name] = {**values, **given}
    return out


def validate(name: str, data, n: int) -> dict:
    """One of the three tables, filled: its per-joint defaults, its arm keys and ``per_joint``."""
    joint_spec, arm_spec = TABLES[name]
    if not isinstance(data, dict):
        raise ScenarioError(f"{name}: expected a table, got {type(data).__name__}")
    head = {k: v for k, v in data.items() if k != "per_joint"}
    out = table(name, head, {**joint_spec, **arm_spec})
    overrides = []
    seen = set()
    for k, entry in enumerate(list_of_tables(f"{name}.per_joint", data.get("per_joint", []), MAX_JOINTS)):
        path = f"{name}.per_joint[{k}]"
        if "joint" not in entry:
            raise ScenarioError(f"{path}.joint: required field is missing (the joint it overrides, 1 to {n})")
        j = integer(1, n)(f"{path}.joint", entry["joint"])
        if j in seen:
            raise ScenarioError(f"{path}.joint: joint {j} is overridden twice")
        seen.add(j)
        given = {key: v for key, v in entry.items() if key != "joint"}
        unknown = sorted(set(given) - set(joint_spec))
        if unknown:
            raise ScenarioError(f"{path}.{unknown[0]}: unknown key (allowed: joint, {', '.join(sorted(joint_spec))})")
        checked = table(path, given, {key: (check, None) for key, (check, _) in joint_spec.items()})
        overrides.append({"joint": j, **{key: v for key, v in checked.items() if key in given}})
    out["per_joint"] = overrides
    for i, row in enumerate(per_joint(out, name, n)):
        _check_row(name, i, row, out)
    if name == "uncertainty" and out["payload_mass_spread"] > out["payload_mass"]:
        raise ScenarioError(f"uncertainty.payload_mass_spread: must be at most payload_mass = "
                            f"{out['payload_mass']:g} kg, got {out['payload_mass_spread']:g}")
    return out


def _field(name: str, i: int, filled: dict, *keys: str) -> str:
    """The field a broken relation of joint i + 1 names: the first of ``keys`` that joint's
    per-joint entry sets, else the table's own first key."""
    for k, e in enumerate(filled["per_joint"]):
        if e["joint"] == i + 1:
            for key in keys:
                if key in e:
                    return f"{name}.per_joint[{k}].{key}"
    return f"{name}.{keys[0]}"


def per_joint(filled: dict, name: str, n: int) -> list[dict]:
    """The per-joint keys of a filled table for each joint: its defaults with the joint's overrides."""
    joint_spec = TABLES[name][0]
    rows = [{k: filled[k] for k in joint_spec} for _ in range(n)]
    for entry in filled["per_joint"]:
        rows[entry["joint"] - 1].update({k: v for k, v in entry.items() if k != "joint"})
    return rows


def _check_row(name: str, i: int, row: dict, filled: dict) -> None:
    """Relations between keys: a relative error and its spread keep the model's value positive."""
    def where(*keys):
        return _field(name, i, filled, *keys)
    if name == "uncertainty":
        for key in ("mass", "inertia", "rotor_inertia", "friction"):
            if row[key] - row[f"{key}_spread"] <= -0.9:
                raise ScenarioError(f"{where(f'{key}_spread', key)}: {key} - {key}_spread must stay above -0.9 "
                                    f"(a model value of at least 10 % of the true one), got {row[key]:g} - "
                                    f"{row[f'{key}_spread']:g} for joint {i + 1}")
        if row["stribeck_spread"] > row["stribeck"]:
            raise ScenarioError(f"{where('stribeck_spread', 'stribeck')}: stribeck_spread must be at most stribeck = "
                                f"{row['stribeck']:g} N m (the amplitude stays >= 0), got {row['stribeck_spread']:g} "
                                f"for joint {i + 1}")
    elif name == "sensors":
        if row["torque_scale"] - row["torque_scale_spread"] <= -0.9:
            raise ScenarioError(f"{where('torque_scale_spread', 'torque_scale')}: torque_scale - torque_scale_spread "
                                f"must stay above -0.9, got {row['torque_scale']:g} - {row['torque_scale_spread']:g} "
                                f"for joint {i + 1}")


def is_ideal(filled: dict, name: str) -> bool:
    """The table changes nothing (every value at its ideal default)."""
    joint_spec, arm_spec = TABLES[name]
    for k, (_, d) in {**joint_spec, **arm_spec}.items():
        if k in ("stribeck_velocity", "payload_com", "payload_at"):
            continue
        if filled[k] != d:
            return False
    return all(all(k in ("joint", "stribeck_velocity") or v == joint_spec[k][1] for k, v in e.items())
               for e in filled["per_joint"])

