"""The JSON Schema of a scenario file (``dftc schema``, docs/scenario.schema.json).

Written from the same tables the scenario check uses: every check of io/schema.py carries its
JSON Schema fragment (``check.json``), and the observer, controller, baseline, fault and user
component tables come from the component declarations (io/component_specs.py), each parameter's
doc as its description. An editor with a TOML language server (Taplo, Even Better TOML) checks
a scenario against it as it is typed: ``#:schema ./scenario.schema.json`` on a file's first line.
The schema states types, ranges, required keys and choices; the checks that relate fields to each
other (the joint count of a trajectory, a fault's onset before the run's end) stay with ``dftc validate``.
"""
from __future__ import annotations

import math

from dftc.components import registry
from dftc.io import realism, schema as S
from dftc.components.local_model import USE
from dftc.io.component_specs import specs

DIALECT = "https://json-schema.org/draft/2020-12/schema"


def _json_default(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (list, tuple)):
        items = [_json_default(x) for x in v]
        return None if any(x is None for x in items) else items
    if isinstance(v, dict):
        return {k: _json_default(x) for k, x in v.items()}
    return v


def field(check, default=None, doc: str | None = None) -> dict:
    """One field's schema: its check's fragment, its default, its description."""
    out = dict(getattr(check, "json", {}))
    if default is not None and default is not S.REQUIRED:
        d = _json_default(default)
        if d is not None:
            out["default"] = d
    if doc:
        out["description"] = doc
    return out


def table(spec: dict, docs: dict | None = None) -> dict:
    """An object with exactly the keys of a spec {key: (check, default)}."""
    docs = docs or {}
    return {"type": "object", "additionalProperties": False,
            "properties": {k: field(c, d, docs.get(k)) for k, (c, d) in spec.items()},
            **({"required": req} if (req := [k for k, (_, d) in spec.items() if d is S.REQUIRED]) else {})}


def _docs(kind: str, table_name: str) -> dict:
    """Each declared parameter's doc, for the components whose parameters live in ``table_name``."""
    out = {}
    for c in registry.components(kind):
        if c.table == table_name:
            out.update({p.name: p.described for p in c.params})
    return out


def _realism(name: str) -> dict:
    joint_spec, arm_spec = realism.TABLES[name]
    t = table({**joint_spec, **arm_spec})
    per = table({k: (c, None) for k, (c, _) in joint_spec.items()})
    per["properties"]["joint"] = {"type": "integer", "minimum": 1, "maximum": S.MAX_JOINTS}
    per["required"] = ["joint"]
    t["properties"]["per_joint"] = {"type": "array", "maxItems": S.MAX_JOINTS, "items": per}
    return t


def _robot() -> dict:
    joint = table({**S.JOINT_PROPS})
    joint["properties"]["friction"] = table(S.FRICTION)
    joints = {"type": "array", "maxItems": S.MAX_JOINTS, "items": joint}
    gravity = field(*S.GRAVITY_VECTOR)
    jm = table(S.JOINT_MODULE)
    jm["properties"]["friction"] = table(S.FRICTION)
    module = {"oneOf": [jm, table(S.LINK_MODULE)]}
    return {"oneOf": [
        {"type": "object", "additionalProperties": False, "required": ["model"],
         "properties": {"model": {"enum": list(S.ROBOT_MODELS)}, "joints": joints}},
        {"type": "object", "additionalProperties": False, "required": ["urdf"],
         "properties": {"urdf": {"type": "string", "maxLength": 4096,
                                 "description": "a URDF file (relative to the scenario) or a shipped arm's name"},
                        "tip_link": {"type": "string", "maxLength": 1000}, "gravity": gravity, "joints": joints}},
        {"type": "object", "additionalProperties": False, "required": ["modules"],
         "properties": {"modules": {"type": "array", "maxItems": S.MAX_MODULES, "items": module},
                        "gravity": gravity, "base": table(S.PLACEMENT)}},
    ]}


def _faults(sp: dict) -> dict:
    kinds = []
    for c in registry.components("fault"):
        spec = {**S.FAULT_BASE, "kind": (S.choice(c.name), S.REQUIRED), **sp["fault_kinds"][c.name]}
        t = table(spec, {p.name: p.described for p in c.params})
        t["description"] = c.doc
        if c.name == "expression":        # the kind may be left out where an expression is given
            t["required"] = [k for k in t["required"] if k != "kind"]
        kinds.append(t)
    return {"type": "array", "maxItems": S.MAX_FAULTS, "items": {"oneOf": kinds}}


def scenario_schema() -> dict:
    """The JSON Schema (draft 2020-12) of a scenario file, for the components registered now."""
    sp = specs()
    nets = {k: (check, d) for k, (check, d) in S.NETWORKS.items()}
    networks = {"type": "object", "additionalProperties": False,
                "properties": {k: table(getattr(check, "spec", {}), None) for k, (check, _) in nets.items()}}
    baselines = {"type": "object", "additionalProperties": False,
                 "properties": {k: table(getattr(check, "spec", {}), _docs("controller", f"baselines.{k}"))
                                for k, (check, _) in sp["baselines"].items()}}
    components = {"type": "object", "additionalProperties": False, "properties": {}}
    for c in registry.components():
        if c.table.startswith("components."):
            t = table(getattr(sp["components"][c.name][0], "spec", {}), {p.name: p.described for p in c.params})
            t["description"] = f"{c.kind} {c.name}: {c.doc}"
            components["properties"][c.name] = t
    props = {
        "name": {"type": "string", "minLength": 1, "maxLength": S.MAX_NAME, "pattern": "^[A-Za-z0-9_-]+$"},
        "description": {"type": "string", "minLength": 1, "maxLength": S.MAX_STRING},
        "seed": {"type": "integer", "minimum": 0, "maximum": S.MAX_SEED},
        "run": {"type": "integer", "minimum": 0, "maximum": S.MAX_RUN},
        "preset": {"enum": list(realism.PRESETS_NAMES), "default": "ideal"},
        "robot": _robot(),
        "trajectory": {"type": "array", "minItems": 1, "maxItems": S.MAX_JOINTS, "items": table(S.TRAJECTORY)},
        "faults": _faults(sp),
        "simulation": table(S.SIMULATION),
        "observer": table(sp["observer"], _docs("observer", "observer")),
        "controller": table(sp["controller"], {**_docs("controller", "controller"),
                                               **{p.name: p.doc for p in USE}}),
        "networks": networks,
        "baselines": baselines,
        "fdi": table(S.FDI),
        "components": components,
        **{name: _realism(name) for name in realism.TABLES},
    }
    return {"$schema": DIALECT, "$id": "https://dftc.invalid/scenario.schema.json", "title": "dftc scenario",
            "description": "A dftc scenario file (TOML): the arm, its trajectory, its faults, the simulation, "
                           "and each joint module's observer and controller.",
            "type": "object", "additionalProperties": False, "required": ["name", "robot", "trajectory"],
            "properties": props}
