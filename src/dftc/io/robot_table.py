"""A scenario's [robot] table: a named model, a URDF arm or an assembly of modules, checked by
building it once (so that a scenario that validates also assembles)."""
from __future__ import annotations

import math
from pathlib import Path

from dftc.io.schema import (FRICTION, GRAVITY_VECTOR, JOINT_MODULE, JOINT_PROPS, LINK_MODULE, MAX_JOINTS,
                            MAX_MODULES, PLACEMENT, REQUIRED, ROBOT_MODELS, ScenarioError, choice, defaults, limit,
                            list_of_tables, show, sub, table, text)


def robot_table(data, source: str) -> tuple[str, dict, list[dict]]:
    """The [robot] table: exactly one of ``model``, ``urdf``, ``modules``.

    Returns (label, canonical table, one property table per joint module).
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"robot: expected a table, got {type(data).__name__}")
    kinds = [k for k in ("model", "urdf", "modules") if k in data]
    if len(kinds) != 1:
        raise ScenarioError("robot: give exactly one of model, urdf, modules"
                            + (f", got {', '.join(kinds)}" if kinds else ""))
    if kinds[0] == "modules":
        return _modules(data)
    if kinds[0] == "urdf":
        t = table("robot", data, {"urdf": (text(4096), REQUIRED), "tip_link": (text(1000), None),
                                  "gravity": GRAVITY_VECTOR, "joints": (list_of_tables, [])})
        t["urdf"] = _urdf_path(t["urdf"], source)
        from dftc.robot.arms import load_urdf_arm
        from dftc.robot.urdf import UrdfError
        try:
            arm = load_urdf_arm(t)
        except UrdfError as exc:
            raise ScenarioError(f"robot.urdf: {exc}") from None
        n, limits = arm.chain.n, list(arm.effort_limits)
        if n > MAX_JOINTS:
            raise ScenarioError(f"robot.urdf: at most {MAX_JOINTS} joints, the arm has {n}")
        label = "urdf:" + Path(t["urdf"]).stem
    else:
        t = table("robot", data, {"model": (choice(*ROBOT_MODELS), REQUIRED), "joints": (list_of_tables, [])})
        n, limits, label = ROBOT_MODELS[t["model"]], [math.inf] * ROBOT_MODELS[t["model"]], t["model"]
    raw_joints = t.pop("joints")
    if raw_joints and len(raw_joints) != n:
        raise ScenarioError(f"robot.joints: the arm has {n} joints, got {len(raw_joints)} entries")
    joints = []
    for i in range(n):
        j = table(f"robot.joints[{i}]", raw_joints[i] if raw_joints else {},
                  {**JOINT_PROPS, "torque_limit": (limit, limits[i])})
        j["friction"] = table(f"robot.joints[{i}].friction", j["friction"] or {}, FRICTION)
        joints.append(j)
    if label == "config_a" and any(j["rotor_inertia"] > 0.0 for j in joints):
        raise ScenarioError("robot.joints: the closed-form model config_a has no rotor inertia; "
                            "use model = \"config_a_chain\" for rotor_inertia > 0")
    return label, t, joints


def _modules(data) -> tuple[str, dict, list[dict]]:
    """``robot.modules``: joint and link modules from the base out, assembled once to check them."""
    t = table("robot", data, {"modules": (lambda p, v: list_of_tables(p, v, MAX_MODULES), REQUIRED),
                              "gravity": GRAVITY_VECTOR, "base": (sub(PLACEMENT), defaults(PLACEMENT))})
    modules = []
    for k, m in enumerate(t["modules"]):
        path = f"robot.modules[{k}]"
        kind = m.get("kind")
        if kind not in ("joint", "link"):
            raise ScenarioError(f"{path}.kind: must be 'joint' or 'link', got {show(kind)}")
        mod = table(path, m, JOINT_MODULE if kind == "joint" else LINK_MODULE)
        if kind == "joint":
            mod["friction"] = table(f"{path}.friction", mod["friction"] or {}, FRICTION)
        modules.append(mod)
    joints = [{k: m[k] for k in JOINT_PROPS} for m in modules if m["kind"] == "joint"]
    if len(joints) > MAX_JOINTS:
        raise ScenarioError(f"robot.modules: at most {MAX_JOINTS} joint modules, got {len(joints)}")
    t["modules"] = modules
    from dftc.robot.arms import assemble_modules
    from dftc.robot.modules import AssemblyError
    try:
        assemble_modules(t)
    except AssemblyError as exc:
        raise ScenarioError(f"robot.{exc}") from None
    return "modules", t, joints


def _urdf_path(ref: str, source: str) -> str:
    """A shipped URDF name, or a path (relative paths from the scenario file's folder)."""
    from dftc.robot.urdf import SHIPPED_URDFS
    if ref in SHIPPED_URDFS:
        return ref
    p = Path(ref)
    if not p.is_absolute() and source not in ("<dict>", "<string>", ""):
        p = Path(source).resolve().parent / p
    try:
        is_file = p.is_file()
    except (OSError, ValueError):
        is_file = False
    if not is_file:
        raise ScenarioError(f"robot.urdf: no such file {show(str(p), 200)} (or a shipped name: "
                            f"{', '.join(SHIPPED_URDFS)})")
    return str(p)
