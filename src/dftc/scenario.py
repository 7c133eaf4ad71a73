"""The scenario schema: parse a TOML file, validate every field, fill defaults.

A scenario is plain data. Every key is checked: unknown keys, wrong types and
out-of-range values raise ``ScenarioError`` with a one-line message naming the
field and what is allowed. Fault expressions are parsed by ``dftc.expr`` (an
AST whitelist); scenario text is never evaluated.
"""
from __future__ import annotations

import copy
import math
import re
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Callable

from . import expr
from .frozen import FrozenList, freeze, thaw

ROBOT_MODELS = {"config_a": 2, "config_a_chain": 2, "config_b": 4}
OBSERVER_LEVELS = ("local", "torque_sensor", "oracle")
CONTROLLER_KINDS = ("dftc", "pid", "computed_torque", "smc")
REGIMES = ("paper", "practical")


class ScenarioError(ValueError):
    """A scenario field is missing, unknown, of the wrong type or out of range."""


# ----------------------------------------------------------------------------- field checks

def _num(lo: float | None = None, hi: float | None = None, lo_open=False, hi_open=False):
    def check(path, v):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ScenarioError(f"{path}: expected a finite number, got {v!r}")
        v = float(v)
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise ScenarioError(f"{path}: must be {'>' if lo_open else '>='} {lo:g}, got {v:g}")
        if hi is not None and (v > hi or (hi_open and v == hi)):
            raise ScenarioError(f"{path}: must be {'<' if hi_open else '<='} {hi:g}, got {v:g}")
        return v
    check.what = "number"
    return check


def _int(lo: int, hi: int):
    def check(path, v):
        if isinstance(v, bool) or not isinstance(v, int):
            raise ScenarioError(f"{path}: expected an integer, got {v!r}")
        if not lo <= v <= hi:
            raise ScenarioError(f"{path}: must be an integer in [{lo}, {hi}], got {v}")
        return v
    return check


def _bool(path, v):
    if not isinstance(v, bool):
        raise ScenarioError(f"{path}: expected true or false, got {v!r}")
    return v


def _str(path, v):
    if not isinstance(v, str) or not v.strip():
        raise ScenarioError(f"{path}: expected a non-empty string, got {v!r}")
    return v


def _name(path, v):
    v = _str(path, v)
    if not all(c.isalnum() or c in "-_" for c in v):
        raise ScenarioError(f"{path}: use letters, digits, '-' and '_' only, got {v!r}")
    return v


def _choice(*options):
    def check(path, v):
        if v not in options:
            raise ScenarioError(f"{path}: must be one of {', '.join(map(repr, options))}, got {v!r}")
        return v
    return check


def _range3(path, v):
    """[lo, hi, count] for an RBF grid axis."""
    if not isinstance(v, list) or len(v) != 3:
        raise ScenarioError(f"{path}: expected [low, high, count], got {v!r}")
    lo = _num()(f"{path}[0]", v[0])
    hi = _num()(f"{path}[1]", v[1])
    cnt = _int(1, 50)(f"{path}[2]", v[2])
    if cnt > 1 and not hi > lo:
        raise ScenarioError(f"{path}: high must exceed low, got {v!r}")
    return [lo, hi, cnt]


def _pairs(path, v):
    """[[amplitude, frequency], ...] for trajectory terms."""
    if not isinstance(v, list):
        raise ScenarioError(f"{path}: expected a list of [amplitude, frequency] pairs, got {v!r}")
    out = []
    for k, pair in enumerate(v):
        if not isinstance(pair, list) or len(pair) != 2:
            raise ScenarioError(f"{path}[{k}]: expected [amplitude, frequency], got {pair!r}")
        out.append([_num()(f"{path}[{k}][0]", pair[0]), _num(0.0)(f"{path}[{k}][1]", pair[1])])
    return out


def _vector(path, v):
    if not isinstance(v, list) or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v):
        raise ScenarioError(f"{path}: expected a list of finite numbers, got {v!r}")
    return [float(x) for x in v]


def _table(path: str, data: Any, spec: dict[str, tuple[Callable, Any]]) -> dict:
    """Validate one TOML table against ``spec`` = {key: (check, default)}; default REQUIRED = must be given."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: expected a table, got {type(data).__name__}")
    unknown = sorted(set(data) - set(spec))
    if unknown:
        raise ScenarioError(f"{path}.{unknown[0]}: unknown key (allowed: {', '.join(sorted(spec))})")
    out = {}
    for key, (check, default) in spec.items():
        p = f"{path}.{key}" if path else key
        if key in data:
            out[key] = check(p, data[key])
        elif default is REQUIRED:
            raise ScenarioError(f"{p}: required field is missing")
        else:
            out[key] = copy.deepcopy(default)
    return out


REQUIRED = object()

# ----------------------------------------------------------------------------- the schema

def _limit(path, v):
    """A torque limit: a positive number or inf (TOML ``inf``)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v) or not v > 0:
        raise ScenarioError(f"{path}: expected a number > 0 or inf, got {v!r}")
    return float(v)


def _vec3(path, v):
    v = _vector(path, v)
    if len(v) != 3:
        raise ScenarioError(f"{path}: expected 3 numbers, got {len(v)}")
    return v


def _inertia(path, v):
    """3 principal moments [Ixx, Iyy, Izz] or a 3x3 matrix [[...], [...], [...]]."""
    if isinstance(v, list) and len(v) == 3 and all(isinstance(r, list) for r in v):
        return [_vec3(f"{path}[{i}]", r) for i, r in enumerate(v)]
    return _vec3(path, v)


def _defaults(spec):
    return {k: copy.deepcopy(d) for k, (_, d) in spec.items()}


FRICTION = {
    "viscous": (_num(0.0), 0.0),
    "coulomb": (_num(0.0), 0.0),
    "position_amplitude": (_num(), 0.0),
    "position_frequency": (_num(), 0.0),
    "coulomb_velocity": (_num(0.0, 1.0), 0.01),
}
JOINT_PROPS = {   # a joint module's properties, for a named model or a URDF arm
    "friction": (lambda p, v: _table(p, v, FRICTION), None),
    "rotor_inertia": (_num(0.0), 0.0),
    "gear_ratio": (_num(0.0, lo_open=True), 1.0),
    "torque_limit": (_limit, math.inf),
}
JOINT_MODULE = {**JOINT_PROPS, "kind": (_choice("joint"), REQUIRED), "axis": (_vec3, [0.0, 0.0, 1.0])}
LINK_MODULE = {
    "kind": (_choice("link"), REQUIRED),
    "offset": (_vec3, REQUIRED),
    "mass": (_num(0.0), REQUIRED),
    "com": (_vec3, [0.0, 0.0, 0.0]),
    "inertia": (_inertia, [0.0, 0.0, 0.0]),
    "twist": (_vec3, [0.0, 0.0, 0.0]),
}
PLACEMENT = {"xyz": (_vec3, [0.0, 0.0, 0.0]), "rpy": (_vec3, [0.0, 0.0, 0.0])}
TRAJECTORY = {
    "offset": (_num(), 0.0),
    "cos": (_pairs, []),
    "sin": (_pairs, []),
}
FAULT_BASE = {"joint": (_int(1, 64), REQUIRED), "onset": (_num(0.0), REQUIRED)}
FAULT_KINDS = {   # the fault library; every kind's own keys (docs: README, faults.py)
    "expression": {"expression": (_str, REQUIRED)},
    "bias": {"value": (_num(), REQUIRED)},
    "incipient": {"value": (_num(), REQUIRED), "ramp": (_num(0.0, lo_open=True), REQUIRED)},
    "intermittent": {"value": (_num(), REQUIRED), "period": (_num(0.0, lo_open=True), REQUIRED),
                     "duty": (_num(0.0, 1.0, lo_open=True, hi_open=True), REQUIRED)},
    "oscillatory": {"amplitude": (_num(), REQUIRED), "frequency": (_num(0.0, lo_open=True), REQUIRED),
                    "phase": (_num(), 0.0)},
    "loss_of_effectiveness": {"k": (_num(0.0, 1.0), REQUIRED)},
    "stuck": {},
    "free_swinging": {},
    "saturation": {"limit": (_num(0.0, lo_open=True), REQUIRED)},
}
SIMULATION = {
    "dt": (_num(1e-6, 1e-2), 1e-4),
    "duration": (_num(0.0, 3600.0, lo_open=True), 20.0),
    "control_period": (_num(1e-6, 0.1), 1e-4),
    "record_every": (_int(1, 1_000_000), None),   # None: the smallest that keeps max_samples
    "max_samples": (_int(2, 100_000_000), 100_000),
    "integrator": (_choice("rk4"), "rk4"),
    "q0": (_vector, None),
    "dq0": (_vector, None),
    "divergence_limit": (_num(0.0, lo_open=True), 100.0),
}
OBSERVER = {
    "kappa1": (_num(0.0), 10.0),
    "kappa2": (_num(0.0, lo_open=True), 30.0),
    "sigma": (_num(0.0, lo_open=True), 0.02),
    "eta_f": (_num(0.0), 0.02),
    "eta_g": (_num(0.0), 0.02),
    "eta_p": (_num(0.0), 0.01),
    "lambda": (_num(0.0), 1.0),
    "theta_p_max": (_num(0.0), 10.0),
    "level": (_choice(*OBSERVER_LEVELS), "local"),
    "bandwidth": (_num(0.0, lo_open=True), 300.0),   # 1/s, torque_sensor and oracle estimates
}
CONTROLLER = {
    "k1": (_num(0.0), 0.001),
    "k2": (_num(0.0), 200.0),
    "rho1": (_num(0.0, lo_open=True), 10.0),
    "rho2": (_num(0.0), 200.0),
    "mu": (_num(0.0), 0.01),
    "eta_f": (_num(0.0), 0.001),
    "eta_g": (_num(0.0), 0.001),
    "eta_p": (_num(0.0), 500.0),
    "boundary_layer": (_num(0.0), 0.0),
    "p_deadzone": (_num(0.0), 0.05),
    "theta_p_max": (_num(0.0), 20.0),
    "g_band": (_vector, [0.2, 5.0]),
    "compensate": (_bool, True),
    "nominal_model": (_bool, True),
    "kind": (_choice(*CONTROLLER_KINDS), "dftc"),
    "regime": (_choice(*REGIMES), "paper"),
}
BASELINE_PID = {"bandwidth": (_num(0.0, lo_open=True), 30.0)}
BASELINE_CT = {"bandwidth": (_num(0.0, lo_open=True), 30.0)}
BASELINE_SMC = {"lambda": (_num(0.0, lo_open=True), 20.0),   # 1/s, s = de + lambda e
                "gain": (_num(0.0), 50.0),                    # rad/s^2: switching torque K = M_i x gain
                "boundary_layer": (_num(0.0), 0.05)}          # rad/s, of sat(s / phi)
BASELINES = {
    "pid": (lambda p, v: _table(p, v, BASELINE_PID), _defaults(BASELINE_PID)),
    "computed_torque": (lambda p, v: _table(p, v, BASELINE_CT), _defaults(BASELINE_CT)),
    "smc": (lambda p, v: _table(p, v, BASELINE_SMC), _defaults(BASELINE_SMC)),
}
FDI = {
    "margin": (_num(1.0), 2.0),          # threshold = margin x the fault-free run's peak residual ...
    "floor": (_num(0.0, lo_open=True), 0.1),   # ... and at least this many N m
    "arm_after": (_num(0.0), 1.0),       # s; alarms before this time are not counted (start transient)
    "filter": (_num(0.0), 0.005),        # s; time constant of the residual's low-pass filter
}
RBF_2D = {"q": (_range3, [-1.5, 1.5, 5]), "dq": (_range3, [-4.0, 4.0, 5]), "width": (_num(0.0, lo_open=True), 1.0)}
RBF_Q = {"q": (_range3, [-1.5, 1.5, 5]), "width": (_num(0.0, lo_open=True), 1.0)}
RBF_ABS = {"x": (_range3, [0.0, 0.1, 5]), "width": (_num(0.0, lo_open=True), 1.0)}
TOP = {"name", "description", "robot", "trajectory", "faults", "simulation", "observer", "controller", "networks",
       "baselines", "fdi"}


_UNSET = object()


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: read-only data, every field filled.

    Its tables cannot be changed in place (frozen.py); ``replace`` returns a changed copy,
    validated again, so whatever runs is what the object says.
    """

    name: str
    description: str
    robot: str             # model name, "urdf:<file stem>" or "modules"
    joints: list[dict]     # one property table per joint module (friction, rotor, gear, torque limit)
    trajectory: list[dict]
    faults: list[dict]
    simulation: dict
    observer: dict
    controller: dict
    networks: dict
    source: str = "<dict>"
    programs: list = field(default_factory=list, repr=False)
    robot_spec: dict = field(default_factory=dict)   # the validated [robot] table (without joints)
    baselines: dict = field(default_factory=lambda: _table("baselines", {}, BASELINES))
    fdi: dict = field(default_factory=lambda: _table("fdi", {}, FDI))
    given: dict = field(default_factory=dict, repr=False, compare=False)   # the table as written

    def __post_init__(self):
        for name in ("joints", "trajectory", "faults", "simulation", "observer", "controller", "networks",
                     "robot_spec", "baselines", "fdi", "given"):
            object.__setattr__(self, name, freeze(getattr(self, name)))
        object.__setattr__(self, "programs", FrozenList(self.programs))

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def friction(self) -> list[dict]:
        return [j["friction"] for j in self.joints]

    def replace(self, changes: str | dict, value=_UNSET) -> "Scenario":
        """A copy with some fields changed, validated again like a file.

        ``sc.replace("controller.rho2", 5.0)`` or ``sc.replace({"controller.rho2": 5.0, "name": "b"})``;
        a path is dotted table keys with ``[k]`` for the k-th entry of an array of tables
        (``"faults[0].onset"``, ``"robot.joints[1].friction.viscous"``). The change applies to the
        scenario as written, so defaults and presets (``controller.regime``) fill in again.
        """
        if isinstance(changes, str):
            if value is _UNSET:
                raise TypeError("replace(path, value): the value is missing")
            changes = {changes: value}
        elif value is not _UNSET or not isinstance(changes, dict):
            raise TypeError("replace takes (path, value) or one dict {path: value}")
        raw = thaw(self.given) if self.given else self.to_dict()
        filled = self.to_dict()
        for path, v in changes.items():
            _set_path(raw, filled, path, thaw(v))
        return from_dict(raw, self.source)

    def with_simulation(self, **changes) -> "Scenario":
        """A copy with some [simulation] fields changed (validated again)."""
        return self.replace({f"simulation.{k}": v for k, v in changes.items()})

    def _robot_table(self) -> dict:
        """The [robot] table as a scenario file writes it."""
        table = thaw(self.robot_spec)
        if "modules" not in table:          # modules carry their own joint properties
            table["joints"] = thaw(self.joints)
        if table.get("tip_link", 0) is None:
            del table["tip_link"]
        return table

    def to_dict(self) -> dict:
        """Every field, defaults filled, as plain (mutable) dicts and lists."""
        sim = {k: v for k, v in self.simulation.items() if v is not None}
        raw = thaw({
            "name": self.name, "description": self.description,
            "robot": self._robot_table(),
            "trajectory": self.trajectory, "faults": self.faults, "simulation": sim,
            "observer": self.observer, "controller": self.controller, "networks": self.networks,
            "baselines": self.baselines, "fdi": self.fdi,
        })
        if not self.description:  # optional; from_dict fills "" but rejects it when given
            del raw["description"]
        return raw


_STEP = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def _path_steps(path: str) -> list:
    """``"faults[0].onset"`` -> ["faults", 0, "onset"]; a ``.k`` step of digits is an index too."""
    if not isinstance(path, str) or not path:
        raise ScenarioError(f"replace: a path is a string such as 'controller.rho2', got {path!r}")
    steps: list = []
    for part in path.split("."):
        if part.isdigit():
            steps.append(int(part))
            continue
        m = _STEP.match(part)
        if not m:
            raise ScenarioError(f"replace: {path!r} is not a field path (keys joined by '.', [k] for an entry)")
        steps.append(m.group(1))
        steps += [int(k) for k in re.findall(r"\[(\d+)\]", m.group(2))]
    return steps


def _set_path(raw, filled, path: str, value) -> None:
    """Set ``path`` in ``raw`` (the scenario as written); a table or entry the file left out
    is taken from ``filled`` (the same scenario with defaults) before descending into it."""
    steps = _path_steps(path)
    node, full = raw, filled
    for depth, key in enumerate(steps):
        where = path if depth == len(steps) - 1 else ".".join(map(str, steps[:depth + 1]))
        last = depth == len(steps) - 1
        if isinstance(key, int):
            if not isinstance(node, list) or key >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise ScenarioError(f"replace: {where}: no entry {key} (the array has {size})")
        elif not isinstance(node, dict):
            raise ScenarioError(f"replace: {where}: {'.'.join(map(str, steps[:depth]))} is not a table")
        if last:
            node[key] = value
            return
        sub_full = _get(full, key)
        if isinstance(key, str) and key not in node:
            node[key] = thaw(sub_full) if isinstance(sub_full, (dict, list)) else {}
        node, full = node[key], sub_full


def _get(node, key):
    if isinstance(key, int):
        return node[key] if isinstance(node, list) and key < len(node) else None
    return node.get(key) if isinstance(node, dict) else None


def from_dict(raw: dict, source: str = "<dict>") -> Scenario:
    """Validate a parsed scenario table; raises ScenarioError on the first problem."""
    if not isinstance(raw, dict):
        raise ScenarioError("scenario: expected a table")
    unknown = sorted(set(raw) - TOP)
    if unknown:
        raise ScenarioError(f"{unknown[0]}: unknown top-level key (allowed: {', '.join(sorted(TOP))})")
    name = _name("name", raw["name"]) if "name" in raw else _raise("name: required field is missing")
    description = _str("description", raw["description"]) if "description" in raw else ""

    if "robot" not in raw:
        raise ScenarioError("robot: required table is missing ([robot] with model, urdf or modules)")
    label, robot_spec, joints = _robot(raw["robot"], source)
    n = len(joints)

    if "trajectory" not in raw:
        raise ScenarioError("trajectory: required (one [[trajectory]] table per joint)")
    traj_raw = _list_of_tables("trajectory", raw["trajectory"])
    if len(traj_raw) != n:
        raise ScenarioError(f"trajectory: expected {n} [[trajectory]] tables (one per joint), got {len(traj_raw)}")
    trajectory = [_table(f"trajectory[{i}]", t, TRAJECTORY) for i, t in enumerate(traj_raw)]

    faults, programs = [], []
    for k, f in enumerate(_list_of_tables("faults", raw.get("faults", []))):
        kind = f.get("kind", "expression" if "expression" in f else None)
        if kind not in FAULT_KINDS:
            raise ScenarioError(f"faults[{k}].kind: must be one of {', '.join(map(repr, FAULT_KINDS))}, got {kind!r}")
        f = _table(f"faults[{k}]", f, {**FAULT_BASE, "kind": (_choice(*FAULT_KINDS), kind), **FAULT_KINDS[kind]})
        if f["joint"] > n:
            raise ScenarioError(f"faults[{k}].joint: must be in [1, {n}], got {f['joint']}")
        try:
            programs.append(expr.parse(f["expression"] if kind == "expression" else "0"))
        except expr.ExpressionError as exc:
            raise ScenarioError(f"faults[{k}].expression: {exc}") from None
        faults.append(f)

    simulation = _table("simulation", raw.get("simulation", {}), SIMULATION)
    for key in ("q0", "dq0"):
        if simulation[key] is not None and len(simulation[key]) != n:
            raise ScenarioError(f"simulation.{key}: expected {n} values, got {len(simulation[key])}")
    ratio = simulation["control_period"] / simulation["dt"]
    if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
        raise ScenarioError(f"simulation.control_period: must be a whole multiple of dt = {simulation['dt']:g}, "
                            f"got {simulation['control_period']:g}")
    if simulation["duration"] / simulation["dt"] > 2e8:
        raise ScenarioError("simulation.duration: more than 2e8 steps; raise dt or shorten the run")

    observer = _table("observer", raw.get("observer", {}), OBSERVER)
    if observer["level"] != "local" and observer["bandwidth"] * simulation["control_period"] > 1.0:
        raise ScenarioError(f"observer.bandwidth: must be at most 1 / control_period = "
                            f"{1.0 / simulation['control_period']:g} 1/s, got {observer['bandwidth']:g}")
    ct_raw = raw.get("controller", {})
    if isinstance(ct_raw, dict) and ct_raw.get("regime") == "practical":
        from .regimes import PRACTICAL       # the preset fills the keys the table does not write
        ct_raw = {**PRACTICAL, **ct_raw}
    controller = _table("controller", ct_raw, CONTROLLER)
    band = controller["g_band"]
    if len(band) != 2 or not 0.0 < band[0] <= 1.0 <= band[1]:
        raise ScenarioError(f"controller.g_band: expected [low, high] with 0 < low <= 1 <= high, got {band!r}")
    networks = _table("networks", raw.get("networks", {}), {
        "f": (lambda p, v: _table(p, v, RBF_2D), _defaults(RBF_2D)),
        "g": (lambda p, v: _table(p, v, RBF_Q), _defaults(RBF_Q)),
        "p_observer": (lambda p, v: _table(p, v, RBF_ABS), _defaults(RBF_ABS)),
        "p_controller": (lambda p, v: _table(p, v, {**RBF_ABS, "x": (_range3, [0.0, 1.0, 5])}),
                         {"x": [0.0, 1.0, 5], "width": 1.0}),
    })
    baselines = _table("baselines", raw.get("baselines", {}), BASELINES)
    fdi = _table("fdi", raw.get("fdi", {}), FDI)
    return Scenario(name, description, label, joints, trajectory, faults, simulation,
                    observer, controller, networks, source, programs, robot_spec, baselines, fdi, given=raw)


def _robot(data, source: str) -> tuple[str, dict, list[dict]]:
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
        t = _table("robot", data, {"modules": (_list_of_tables, REQUIRED), "gravity": (_vec3, [0.0, 0.0, -9.81]),
                                   "base": (lambda p, v: _table(p, v, PLACEMENT), _defaults(PLACEMENT))})
        modules = []
        for k, m in enumerate(t["modules"]):
            path = f"robot.modules[{k}]"
            kind = m.get("kind")
            if kind not in ("joint", "link"):
                raise ScenarioError(f"{path}.kind: must be 'joint' or 'link', got {kind!r}")
            mod = _table(path, m, JOINT_MODULE if kind == "joint" else LINK_MODULE)
            if kind == "joint":
                mod["friction"] = _table(f"{path}.friction", mod["friction"] or {}, FRICTION)
            modules.append(mod)
        t["modules"] = modules
        from .robot.arms import assemble_modules
        from .robot.modules import AssemblyError
        try:
            assemble_modules(t)
        except AssemblyError as exc:
            raise ScenarioError(f"robot.{exc}") from None
        joints = [{k: m[k] for k in JOINT_PROPS} for m in modules if m["kind"] == "joint"]
        return "modules", t, joints
    if kinds[0] == "urdf":
        t = _table("robot", data, {"urdf": (_str, REQUIRED), "tip_link": (_str, None),
                                   "gravity": (_vec3, [0.0, 0.0, -9.81]), "joints": (_list_of_tables, [])})
        t["urdf"] = _urdf_path(t["urdf"], source)
        from .robot.arms import load_urdf_arm
        from .robot.urdf import UrdfError
        try:
            arm = load_urdf_arm(t)
        except UrdfError as exc:
            raise ScenarioError(f"robot.urdf: {exc}") from None
        n, limits = arm.chain.n, list(arm.effort_limits)
        label = "urdf:" + Path(t["urdf"]).stem
    else:
        t = _table("robot", data, {"model": (_choice(*ROBOT_MODELS), REQUIRED), "joints": (_list_of_tables, [])})
        n, limits, label = ROBOT_MODELS[t["model"]], [math.inf] * ROBOT_MODELS[t["model"]], t["model"]
    raw_joints = t.pop("joints")
    if raw_joints and len(raw_joints) != n:
        raise ScenarioError(f"robot.joints: the arm has {n} joints, got {len(raw_joints)} entries")
    joints = []
    for i in range(n):
        j = _table(f"robot.joints[{i}]", raw_joints[i] if raw_joints else {},
                   {**JOINT_PROPS, "torque_limit": (_limit, limits[i])})
        j["friction"] = _table(f"robot.joints[{i}].friction", j["friction"] or {}, FRICTION)
        joints.append(j)
    if label == "config_a" and any(j["rotor_inertia"] > 0.0 for j in joints):
        raise ScenarioError("robot.joints: the closed-form model config_a has no rotor inertia; "
                            "use model = \"config_a_chain\" for rotor_inertia > 0")
    return label, t, joints


def _urdf_path(ref: str, source: str) -> str:
    """A shipped URDF name, or a path (relative paths from the scenario file's folder)."""
    from .robot.urdf import SHIPPED_URDFS
    if ref in SHIPPED_URDFS:
        return ref
    p = Path(ref)
    if not p.is_absolute() and source not in ("<dict>", ""):
        p = Path(source).resolve().parent / p
    if not p.is_file():
        raise ScenarioError(f"robot.urdf: no such file {str(p)!r} (or a shipped name: {', '.join(SHIPPED_URDFS)})")
    return str(p)


def _raise(msg):
    raise ScenarioError(msg)


def _list_of_tables(path, v):
    if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
        raise ScenarioError(f"{path}: expected an array of tables ([[{path}]]), got {type(v).__name__}")
    return v


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot read file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{p}: not valid TOML (not UTF-8 text: {exc.reason} at byte {exc.start})") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p}: not valid TOML ({exc})") from None
    return from_dict(raw, str(p))


PAPER = ("paper_config_a", "paper_config_b")     # the paper's two simulations
SHIPPED = ("paper_config_a", "paper_config_b", "modular_config_a", "modular_3dof", "modular_5dof", "modular_6dof",
           "ur5_arm", "panda_arm", "library_incipient_a", "library_intermittent_a", "library_loss_of_effectiveness_a")


def shipped(name: str) -> Scenario:
    """One of the scenario files that ship inside the package, by name."""
    if name not in SHIPPED:
        raise ScenarioError(f"scenario: unknown shipped scenario {name!r} (available: {', '.join(SHIPPED)})")
    ref = resources.files("dftc") / "scenarios" / f"{name}.toml"
    with resources.as_file(ref) as p:
        return load(p)
