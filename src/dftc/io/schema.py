"""The scenario schema: one check per field, the tables' specs, and the limits.

Every check takes (path, value) and returns the validated value or raises ScenarioError
with one line that names the field and what is allowed. Numbers are finite and bounded:
|x| <= MAX_MAGNITUDE unless the field names a tighter range (the physical quantities do, so
that no product of them overflows while the arm is assembled).
"""
from __future__ import annotations

import copy
import math
import re
from typing import Any, Callable

from dftc.io.textio import show

ROBOT_MODELS = {"config_a": 2, "config_a_chain": 2, "config_b": 4}
OBSERVER_LEVELS = ("local", "torque_sensor", "model_based")   # the robustness study's levels (registry.names: all)
CONTROLLER_KINDS = ("dftc", "pid", "computed_torque", "smc")
REGIMES = ("paper", "practical")

# ----------------------------------------------------------------------------- limits
MAX_FILE_BYTES = 1 << 20        # a scenario file (TOML) or a URDF is read only up to this size
MAX_DEPTH = 8                   # nesting of tables and arrays (the schema needs 5)
MAX_NODES = 200_000             # values in one scenario, all tables and arrays together
MAX_STRING = 10_000             # characters of any string
MAX_NAME = 200                  # characters of a scenario name (a folder name on every file system)
MAX_JOINTS = 64
MAX_MODULES = 1024              # entries of robot.modules
MAX_FAULTS = 64
MAX_TERMS = 64                  # cos or sin terms of one joint's trajectory
MAX_STEPS = 200_000_000         # plant steps of one run
MAX_MAGNITUDE = 1e12            # any number without a tighter range
INT64 = 2 ** 63                 # TOML integers are 64-bit
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")


class ScenarioError(ValueError):
    """A scenario field is missing, unknown, of the wrong type or out of range."""


def check_tree(raw: Any, what: str = "scenario", field_keys: bool = True) -> None:
    """Nesting depth, size, key types, string lengths and integer range of a parsed scenario (or
    campaign: ``what``), checked without recursion before any field is read. ``field_keys``: every
    key is a field name (a campaign's keys may also be dotted field paths, checked later)."""
    stack = [("", raw, 0)]
    nodes = 0
    while stack:
        path, v, depth = stack.pop()
        nodes += 1
        if nodes > MAX_NODES:
            raise ScenarioError(f"{what}: more than {MAX_NODES} values; the schema needs far fewer")
        if depth > MAX_DEPTH:
            raise ScenarioError(f"{path}: nested deeper than {MAX_DEPTH} levels")
        if isinstance(v, dict):
            for k, x in v.items():
                if not isinstance(k, str) or (field_keys and not _KEY.fullmatch(k)):
                    raise ScenarioError(f"{path or 'scenario'}: {show(k)} is not a field name "
                                        "(ASCII letters, digits and '_')")
                stack.append((f"{path}.{k}" if path else k, x, depth + 1))
        elif isinstance(v, list):
            stack.extend((f"{path}[{i}]", x, depth + 1) for i, x in enumerate(v))
        elif isinstance(v, str):
            if len(v) > MAX_STRING:
                raise ScenarioError(f"{path}: at most {MAX_STRING} characters, got {len(v)}")
        elif isinstance(v, int) and not isinstance(v, bool) and not -INT64 <= v < INT64:
            raise ScenarioError(f"{path}: integer out of the 64-bit range, got {len(str(abs(v)))} digits")


# ----------------------------------------------------------------------------- field checks

def _as_float(path, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{path}: expected a finite number, got {show(v)}")
    try:
        x = float(v)
    except OverflowError:
        raise ScenarioError(f"{path}: expected a finite number, got an integer of {len(str(abs(v)))} digits") \
            from None
    if not math.isfinite(x):
        raise ScenarioError(f"{path}: expected a finite number, got {show(v)}")
    return x


def num(lo: float | None = None, hi: float | None = None, lo_open=False, hi_open=False):
    """A finite number in [lo, hi] (open ends where asked); a missing end is +-MAX_MAGNITUDE."""
    lo_ = -MAX_MAGNITUDE if lo is None else lo
    hi_ = MAX_MAGNITUDE if hi is None else hi

    def check(path, v):
        x = _as_float(path, v)
        if x < lo_ or (lo_open and x == lo_):
            raise ScenarioError(f"{path}: must be {'>' if lo_open else '>='} {lo_:g}, got {x:g}")
        if x > hi_ or (hi_open and x == hi_):
            raise ScenarioError(f"{path}: must be {'<' if hi_open else '<='} {hi_:g}, got {x:g}")
        return x
    check.json = {"type": "number", ("exclusiveMinimum" if lo_open else "minimum"): lo_,
                  ("exclusiveMaximum" if hi_open else "maximum"): hi_}
    return check


def integer(lo: int, hi: int):
    def check(path, v):
        if isinstance(v, bool) or not isinstance(v, int):
            raise ScenarioError(f"{path}: expected an integer, got {show(v)}")
        if not lo <= v <= hi:
            raise ScenarioError(f"{path}: must be an integer in [{lo}, {hi}], got {show(v)}")
        return v
    check.json = {"type": "integer", "minimum": lo, "maximum": hi}
    return check


def boolean(path, v):
    if not isinstance(v, bool):
        raise ScenarioError(f"{path}: expected true or false, got {show(v)}")
    return v


boolean.json = {"type": "boolean"}


def text(limit: int = MAX_STRING):
    def check(path, v):
        if not isinstance(v, str) or not v.strip():
            raise ScenarioError(f"{path}: expected a non-empty string, got {show(v)}")
        if len(v) > limit:
            raise ScenarioError(f"{path}: at most {limit} characters, got {len(v)}")
        return v
    check.json = {"type": "string", "minLength": 1, "maxLength": limit}
    return check


def name(path, v):
    v = text(MAX_NAME)(path, v)
    if not all(c.isascii() and (c.isalnum() or c in "-_") for c in v):
        hint = ""
        if "." in v or "+" in v:     # a number in the name: rho1_0.5 -> rho1_0p5
            hint = f" (allowed form: {show(_name_form(v))}, a number's '.' written as p and its '-' as m)"
        raise ScenarioError(f"{path}: use ASCII letters, digits, '-' and '_' only, got {show(v)}{hint}")
    return v


def _name_form(v: str) -> str:
    """``v`` in the allowed form: '.' as p, '+' dropped, '-' before a digit as m, anything else as '_'."""
    out = []
    for k, c in enumerate(v):
        nxt = v[k + 1:k + 2]
        if c == ".":
            out.append("p")
        elif c == "+":
            continue
        elif c == "-" and nxt.isdigit() and (k == 0 or not v[k - 1].isalnum()):
            out.append("m")
        else:
            out.append(c if c.isascii() and (c.isalnum() or c in "-_") else "_")
    return "".join(out)


PLUGIN_HINT = " (a component of a plugin? pass --plugin FILE)"


def near(word, options) -> str:
    """' (did you mean 'x'?)' for the closest of ``options`` to a misspelt ``word``, else ''."""
    import difflib
    if not isinstance(word, str):
        return ""
    found = difflib.get_close_matches(word, [str(o) for o in options], n=1, cutoff=0.6)
    return f" (did you mean {found[0]!r}?)" if found else ""


def choice(*options, plugins: bool = False):
    """One of ``options``; a near miss is named, and with ``plugins`` (a component's name) a name
    that is no near miss is hinted to come from a plugin."""
    def check(path, v):
        if not isinstance(v, str) or v not in options:
            hint = near(v, options) or (PLUGIN_HINT if plugins and isinstance(v, str) else "")
            raise ScenarioError(f"{path}: must be one of {', '.join(map(repr, options))}, got {show(v)}{hint}")
        return v
    check.json = {"enum": list(options)}
    return check


def vector(bound: float = MAX_MAGNITUDE, length: int | None = None):
    """A list of finite numbers with |x| <= bound (``length`` of them if given)."""
    def check(path, v):
        if not isinstance(v, list):
            raise ScenarioError(f"{path}: expected a list of numbers, got {show(v)}")
        if length is not None and len(v) != length:
            raise ScenarioError(f"{path}: expected {length} numbers, got {len(v)}")
        return [num(-bound, bound)(f"{path}[{i}]", x) for i, x in enumerate(v)]
    check.json = {"type": "array", "items": {"type": "number", "minimum": -bound, "maximum": bound},
                  **({"minItems": length, "maxItems": length} if length is not None else {})}
    return check


def range3(bound: float):
    """[lo, hi, count] for an RBF grid axis."""
    def check(path, v):
        if not isinstance(v, list) or len(v) != 3:
            raise ScenarioError(f"{path}: expected [low, high, count], got {show(v)}")
        lo = num(-bound, bound)(f"{path}[0]", v[0])
        hi = num(-bound, bound)(f"{path}[1]", v[1])
        cnt = integer(1, 50)(f"{path}[2]", v[2])
        if cnt > 1 and not hi > lo:
            raise ScenarioError(f"{path}: high must exceed low, got {show(v)}")
        return [lo, hi, cnt]
    check.json = {"type": "array", "prefixItems": [{"type": "number", "minimum": -bound, "maximum": bound}] * 2
                  + [{"type": "integer", "minimum": 1, "maximum": 50}], "minItems": 3, "maxItems": 3,
                  "description": "[low, high, count] of a grid axis"}
    return check


def pairs(amplitude: float, frequency: float):
    """[[amplitude, frequency], ...] for trajectory terms, at most MAX_TERMS of them."""
    def check(path, v):
        if not isinstance(v, list):
            raise ScenarioError(f"{path}: expected a list of [amplitude, frequency] pairs, got {show(v)}")
        if len(v) > MAX_TERMS:
            raise ScenarioError(f"{path}: at most {MAX_TERMS} terms, got {len(v)}")
        out = []
        for k, pair in enumerate(v):
            if not isinstance(pair, list) or len(pair) != 2:
                raise ScenarioError(f"{path}[{k}]: expected [amplitude, frequency], got {show(pair)}")
            out.append([num(-amplitude, amplitude)(f"{path}[{k}][0]", pair[0]),
                        num(0.0, frequency)(f"{path}[{k}][1]", pair[1])])
        return out
    check.json = {"type": "array", "maxItems": MAX_TERMS, "items": {
        "type": "array", "minItems": 2, "maxItems": 2, "description": "[amplitude, frequency]",
        "prefixItems": [{"type": "number", "minimum": -amplitude, "maximum": amplitude},
                        {"type": "number", "minimum": 0.0, "maximum": frequency}]}}
    return check


def limit(path, v):
    """A torque limit: a number in (0, MAX_MAGNITUDE] or inf (TOML ``inf``)."""
    if isinstance(v, float) and v == math.inf:
        return v
    return num(0.0, lo_open=True)(path, v)


limit.json = {"type": "number", "exclusiveMinimum": 0.0, "description": "N m (inf: no limit)"}


def inertia(bound: float):
    """3 principal moments [Ixx, Iyy, Izz] or a 3x3 matrix [[...], [...], [...]]."""
    def check(path, v):
        if isinstance(v, list) and len(v) == 3 and all(isinstance(r, list) for r in v):
            return [vector(bound, 3)(f"{path}[{i}]", r) for i, r in enumerate(v)]
        return vector(bound, 3)(path, v)
    three = vector(bound, 3).json
    check.json = {"anyOf": [three, {"type": "array", "minItems": 3, "maxItems": 3, "items": three}],
                  "description": "principal moments [Ixx, Iyy, Izz] or a 3x3 matrix"}
    return check


def name_json():
    return {"type": "string", "minLength": 1, "maxLength": MAX_NAME, "pattern": "^[A-Za-z0-9_-]+$"}


def list_of_tables(path, v, most: int | None = None):
    if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
        raise ScenarioError(f"{path}: expected an array of tables ([[{path}]]), got {type(v).__name__}")
    if most is not None and len(v) > most:
        raise ScenarioError(f"{path}: at most {most} entries, got {len(v)}")
    return v


REQUIRED = object()


def table(path: str, data: Any, spec: dict[str, tuple[Callable, Any]]) -> dict:
    """Validate one table against ``spec`` = {key: (check, default)}; default REQUIRED = must be given."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: expected a table, got {type(data).__name__}")
    unknown = sorted(set(data) - set(spec))
    if unknown:
        raise ScenarioError(f"{path}.{unknown[0]}: unknown key{near(unknown[0], spec)} "
                            f"(allowed: {', '.join(sorted(spec))})")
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


def defaults(spec):
    return {k: copy.deepcopy(d) for k, (_, d) in spec.items()}


def sub(spec):
    """The check of a nested table (``.spec`` is its spec, for the JSON Schema)."""
    def check(p, v):
        return table(p, v, spec)
    check.spec = spec
    check.json = {"type": "object"}
    return check


# ----------------------------------------------------------------------------- the tables
# bounds of the physical quantities, in SI units: lengths [m], masses [kg], inertias [kg m^2]
LENGTH, MASS, INERTIA, ANGLE, GRAVITY = 1e3, 1e6, 1e6, 1e3, 1e3

FRICTION = {
    "viscous": (num(0.0, 1e6), 0.0),
    "coulomb": (num(0.0, 1e6), 0.0),
    "position_amplitude": (num(-1e6, 1e6), 0.0),
    "position_frequency": (num(-1e6, 1e6), 0.0),
    "coulomb_velocity": (num(0.0, 1.0), 0.01),
}
JOINT_PROPS = {   # a joint module's properties, for a named model or a URDF arm
    "friction": (lambda p, v: table(p, v, FRICTION), None),
    "rotor_inertia": (num(0.0, 100.0), 0.0),
    "gear_ratio": (num(0.0, 1e5, lo_open=True), 1.0),
    "torque_limit": (limit, math.inf),
}
JOINT_MODULE = {**JOINT_PROPS, "kind": (choice("joint"), REQUIRED), "axis": (vector(LENGTH, 3), [0.0, 0.0, 1.0])}
LINK_MODULE = {
    "kind": (choice("link"), REQUIRED),
    "offset": (vector(LENGTH, 3), REQUIRED),
    "mass": (num(0.0, MASS), REQUIRED),
    "com": (vector(LENGTH, 3), [0.0, 0.0, 0.0]),
    "inertia": (inertia(INERTIA), [0.0, 0.0, 0.0]),
    "twist": (vector(ANGLE, 3), [0.0, 0.0, 0.0]),
}
PLACEMENT = {"xyz": (vector(LENGTH, 3), [0.0, 0.0, 0.0]), "rpy": (vector(ANGLE, 3), [0.0, 0.0, 0.0])}
GRAVITY_VECTOR = (vector(GRAVITY, 3), [0.0, 0.0, -9.81])
TRAJECTORY = {
    "offset": (num(-ANGLE, ANGLE), 0.0),
    "cos": (pairs(ANGLE, 1e5), []),
    "sin": (pairs(ANGLE, 1e5), []),
}
FAULT_BASE = {"joint": (integer(1, MAX_JOINTS), REQUIRED), "onset": (num(0.0, 3600.0), REQUIRED)}
SIMULATION = {
    "dt": (num(1e-6, 1e-2), 1e-4),
    "duration": (num(0.0, 3600.0, lo_open=True), 20.0),
    "control_period": (num(1e-6, 0.1), 1e-4),
    "record_every": (integer(1, 1_000_000), None),   # None: the smallest that keeps max_samples
    "max_samples": (integer(2, 100_000_000), 100_000),
    "max_record_mb": (num(1.0, 1e6), 1024.0),          # the record buffer's limit, 8 (19 n + 1) N bytes
    "integrator": (choice("rk4"), "rk4"),
    "q0": (vector(ANGLE), None),
    "dq0": (vector(1e6), None),
    "divergence_limit": (num(0.0, 1e6, lo_open=True), 100.0),
}
FDI = {
    "margin": (num(1.0), 2.0),          # threshold = margin x the fault-free run's peak residual ...
    "floor": (num(0.0, lo_open=True), 0.1),   # ... and at least this many N m
    "arm_after": (num(0.0, 3600.0), 1.0),     # s; alarms before this time are not counted (start transient)
    "filter": (num(0.0, 3600.0), 0.005),      # s; time constant of the residual's low-pass filter
    "calibration_runs": (integer(1, 100), 1),  # fault-free runs, each with its own noise, set the thresholds
}
RBF_WIDTH = (num(1e-6, 1e6), 1.0)
RBF_2D = {"q": (range3(1e6), [-1.5, 1.5, 5]), "dq": (range3(1e6), [-4.0, 4.0, 5]), "width": RBF_WIDTH}
RBF_Q = {"q": (range3(1e6), [-1.5, 1.5, 5]), "width": RBF_WIDTH}
RBF_ABS = {"x": (range3(1e6), [0.0, 0.1, 5]), "width": RBF_WIDTH}
RBF_P_CONTROLLER = {**RBF_ABS, "x": (range3(1e6), [0.0, 1.0, 5])}
NETWORKS = {
    "f": (sub(RBF_2D), defaults(RBF_2D)),
    "g": (sub(RBF_Q), defaults(RBF_Q)),
    "p_observer": (sub(RBF_ABS), defaults(RBF_ABS)),
    "p_controller": (sub(RBF_P_CONTROLLER), defaults(RBF_P_CONTROLLER)),
}
TOP = {"name", "description", "robot", "trajectory", "faults", "simulation", "observer", "controller", "networks",
       "baselines", "fdi", "seed", "run", "preset", "uncertainty", "sensors", "actuators", "components"}
# the tables of observers, controllers, baselines, faults and user components: io/component_specs.py
MAX_SEED = 2 ** 63 - 1          # seed: any non-negative 64-bit integer
MAX_RUN = 2 ** 32 - 1           # run: the noise realisation of a seed


def record_bytes(n_joints: int, n_samples: int) -> int:
    """The record buffer of one run: 8 (19 n + 1) N bytes (19 signals of n joints and the time)."""
    return 8 * (19 * n_joints + 1) * n_samples


def recording(simulation: dict) -> tuple[int, int, int, int]:
    """(plant steps, steps per controller sample, samples per recorded sample, recorded samples) of a
    validated [simulation] table. Without ``record_every``, the smallest that records at most
    ``max_samples`` samples."""
    n_steps = int(round(simulation["duration"] / simulation["dt"]))
    ctrl_every = int(round(simulation["control_period"] / simulation["dt"]))
    n_samples = (n_steps + ctrl_every - 1) // ctrl_every
    every = simulation["record_every"]
    if every is None:
        every = max(1, -(-n_samples // simulation["max_samples"]))
    return n_steps, ctrl_every, int(every), (n_samples + every - 1) // every
