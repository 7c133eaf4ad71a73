"""Scenarios: parse a TOML file, validate every field, fill defaults.

A scenario is plain, read-only data. Every key is checked (io/schema.py): unknown keys, wrong
types and out-of-range values raise ``ScenarioError`` with a one-line message naming the field
and what is allowed, and the limits of io/schema.py (file size, nesting, joints, faults, terms,
steps, record memory) are checked before anything is built. Fault expressions are parsed by
``dftc.components.expr`` (an AST whitelist); scenario text is never evaluated.
"""
from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from dftc.components import expr, registry
from dftc.components.torque_sensor import BANDWIDTH
from dftc.io import component_specs, realism
from dftc.io.frozen import FrozenList, freeze, thaw
from dftc.io.robot_table import robot_table as _robot
from dftc.io.scenario_paths import set_path as _set_path
from dftc.io.textio import read_text
from dftc.io.levels import renamed_level
from dftc.io.schema import (FAULT_BASE, FDI, FRICTION,  # noqa: F401
    GRAVITY_VECTOR, JOINT_MODULE, JOINT_PROPS, LINK_MODULE, MAX_FAULTS, MAX_FILE_BYTES, MAX_JOINTS, MAX_MODULES,
    MAX_NAME, MAX_STRING, MAX_STEPS, NETWORKS, OBSERVER_LEVELS, PLACEMENT, MAX_RUN, MAX_SEED, REGIMES, REQUIRED,
    ROBOT_MODELS, SIMULATION, TOP, TRAJECTORY, ScenarioError, check_tree, choice, defaults, limit, list_of_tables,
    name as check_name, record_bytes, recording, show, integer, sub, table, text)


_UNSET = object()
REPLACED = " (as given; faults since replaced)"    # appended to a description whose faults were replaced


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: read-only data, every field filled.

    Its tables cannot be changed in place (io/frozen.py); ``replace`` returns a changed copy,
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
    source: str = field(default="<dict>", compare=False)   # where it was read from (not what it is)
    programs: list = field(default_factory=list, repr=False)
    robot_spec: dict = field(default_factory=dict)   # the validated [robot] table (without joints)
    baselines: dict = field(default_factory=lambda: table("baselines", {}, component_specs.specs()["baselines"]))
    fdi: dict = field(default_factory=lambda: table("fdi", {}, FDI))
    given: dict = field(default_factory=dict, repr=False, compare=False)   # the table as written
    seed: int = 0              # keys every random draw and noise stream (engine/noise.py)
    run: int = 0               # the noise realisation of the seed: 0 the run, 1.. fdi's calibration runs
    preset: str = "ideal"      # what filled the keys the file leaves out (io/realism.py)
    uncertainty: dict = field(default_factory=lambda: realism.validate("uncertainty", {}, 0))
    sensors: dict = field(default_factory=lambda: realism.validate("sensors", {}, 0))
    actuators: dict = field(default_factory=lambda: realism.validate("actuators", {}, 0))
    components: dict = field(default_factory=dict)   # the registered user components' tables (components.<name>)

    def __post_init__(self):
        for name in ("joints", "trajectory", "faults", "simulation", "observer", "controller", "networks",
                     "robot_spec", "baselines", "fdi", "given", "uncertainty", "sensors", "actuators",
                     "components"):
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

        Parameters
        ----------
        changes : str or dict
            A dotted path (``"controller.rho2"``, ``"faults[0].onset"``,
            ``"robot.joints[1].friction.viscous"``) with ``value``, or a dict {path: value}.
        value : optional
            The new value of a single path.

        Returns
        -------
        Scenario
            The changed copy. The change applies to the scenario as written, so defaults and
            presets (``controller.regime``) fill in again.

        Raises
        ------
        ScenarioError
            The changed scenario is not valid (one line naming the field).

        Examples
        --------
        >>> sc.replace("controller.rho2", 5.0)                       # doctest: +SKIP
        >>> sc.replace({"controller.kind": "pid", "name": "pid_run"})  # doctest: +SKIP
        """
        if isinstance(changes, str):
            if value is _UNSET:
                raise TypeError("replace(path, value): the value is missing")
            changes = {changes: value}
        elif value is not _UNSET or not isinstance(changes, dict):
            raise TypeError("replace takes (path, value) or one dict {path: value}")
        filled = self.to_dict()
        raw = thaw(self.given or filled)
        for path, v in changes.items():
            _set_path(raw, filled, path, thaw(v))
        new = from_dict(raw, self.source)
        if new.faults != self.faults and new.description == self.description != "" and "description" not in changes \
                and not new.description.endswith(REPLACED) \
                and len(new.description) + len(REPLACED) <= MAX_STRING:     # the text no longer tells the faults
            raw["description"] = new.description + REPLACED
            new = dataclasses.replace(new, description=raw["description"], given=raw)
        return new

    def to_toml(self) -> str:
        """The scenario as a TOML file, every field filled (defaults and presets written out, URDF
        paths absolute): ``dftc.loads(sc.to_toml()) == sc``."""
        from dftc.io.toml_out import dumps
        return dumps(self.to_dict())

    def save(self, path: str | Path) -> Path:
        """Write ``to_toml()`` into the file ``path`` (atomically); ``dftc.load(path) == sc``."""
        from dftc.io.atomic import write_text
        write_text(Path(path), self.to_toml())
        return Path(path)

    def with_simulation(self, **changes) -> "Scenario":
        """A copy with some [simulation] fields changed (validated again)."""
        return self.replace({f"simulation.{k}": v for k, v in changes.items()})

    def with_uncertainty(self, joint: int | None = None, **values) -> "Scenario":
        """A copy with [uncertainty] keys set for every joint, or for ``joint`` (1-based) only.

        ``sc.with_uncertainty(mass_spread=0.1, payload_mass=1.0)``, ``sc.with_uncertainty(2, friction=0.3)``.
        """
        return self._with_realism("uncertainty", joint, values)

    def with_sensors(self, joint: int | None = None, **values) -> "Scenario":
        """A copy with [sensors] keys set for every joint, or for ``joint`` only (``torque_noise=0.01``)."""
        return self._with_realism("sensors", joint, values)

    def with_actuators(self, joint: int | None = None, **values) -> "Scenario":
        """A copy with [actuators] keys set for every joint, or for ``joint`` only (``bandwidth=100.0``)."""
        return self._with_realism("actuators", joint, values)

    def _with_realism(self, name: str, joint, values: dict) -> "Scenario":
        if joint is None:
            return self.replace({f"{name}.{k}": v for k, v in values.items()})
        table = thaw(getattr(self, name))
        entries = [e for e in table["per_joint"] if e["joint"] != joint]
        old = next((e for e in table["per_joint"] if e["joint"] == joint), {"joint": joint})
        entries.append({**old, **values})
        return self.replace(f"{name}.per_joint", entries)

    def _robot_table(self) -> dict:
        """The [robot] table as a scenario file writes it."""
        table = thaw(self.robot_spec)
        if "modules" not in table:          # modules carry their own joint properties
            table["joints"] = thaw(self.joints)
        if table.get("tip_link", 0) is None:
            del table["tip_link"]
        return table

    @staticmethod
    def _realism_table(filled) -> dict:
        table = thaw(filled)
        if table.get("payload_com", 0) is None:
            del table["payload_com"]
        if not table["per_joint"]:
            del table["per_joint"]
        return table

    def is_ideal(self) -> bool:
        """The modules know their arm exactly, sense perfectly and their actuators are ideal."""
        return all(realism.is_ideal(getattr(self, t), t) for t in realism.TABLES)

    def to_dict(self) -> dict:
        """Every field, defaults filled, as plain (mutable) dicts and lists."""
        sim = {k: v for k, v in self.simulation.items() if v is not None}
        raw = thaw({
            "name": self.name, "description": self.description,
            "robot": self._robot_table(),
            "trajectory": self.trajectory, "faults": self.faults, "simulation": sim,
            "observer": self.observer, "controller": self.controller, "networks": self.networks,
            "baselines": self.baselines, "fdi": self.fdi, "seed": self.seed, "run": self.run,
            "preset": self.preset, "uncertainty": self._realism_table(self.uncertainty),
            "sensors": self._realism_table(self.sensors), "actuators": self._realism_table(self.actuators),
        })
        if not self.description:  # optional; from_dict fills "" but rejects it when given
            del raw["description"]
        if self.components:
            raw["components"] = thaw(self.components)
        return raw


def from_dict(raw: dict, source: str = "<dict>") -> Scenario:
    """Validate a parsed scenario table; raises ScenarioError on the first problem."""
    if not isinstance(raw, dict):
        raise ScenarioError("scenario: expected a table")
    check_tree(raw)
    unknown = sorted(set(raw) - TOP)
    if unknown:
        raise ScenarioError(f"{unknown[0]}: unknown top-level key (allowed: {', '.join(sorted(TOP))})")
    if "name" not in raw:
        raise ScenarioError("name: required field is missing")
    name = check_name("name", raw["name"])
    seed = integer(0, MAX_SEED)("seed", raw["seed"]) if "seed" in raw else 0
    run = integer(0, MAX_RUN)("run", raw["run"]) if "run" in raw else 0
    preset = choice(*realism.PRESETS_NAMES)("preset", raw["preset"]) if "preset" in raw else "ideal"
    given = raw
    raw = realism.apply_preset(raw, preset)
    description = text()("description", raw["description"]) if "description" in raw else ""

    if "robot" not in raw:
        raise ScenarioError("robot: required table is missing ([robot] with model, urdf or modules)")
    label, robot_spec, joints = _robot(raw["robot"], source)
    n = len(joints)

    if "trajectory" not in raw:
        raise ScenarioError("trajectory: required (one [[trajectory]] table per joint)")
    traj_raw = list_of_tables("trajectory", raw["trajectory"])
    if len(traj_raw) != n:
        raise ScenarioError(f"trajectory: expected {n} [[trajectory]] tables (one per joint), got {len(traj_raw)}")
    trajectory = [table(f"trajectory[{i}]", t, TRAJECTORY) for i, t in enumerate(traj_raw)]

    simulation = _simulation(raw.get("simulation", {}), n)
    faults, programs = _faults(raw.get("faults", []), n, simulation["duration"])

    spec = component_specs.specs()
    observer = table("observer", raw.get("observer", {}), spec["observer"])
    observer["level"] = renamed_level(observer["level"])
    if _uses_bandwidth(observer["level"]) and observer["bandwidth"] * simulation["control_period"] > 1.0:
        raise ScenarioError(f"observer.bandwidth: must be at most 1 / control_period = "
                            f"{1.0 / simulation['control_period']:g} 1/s, got {observer['bandwidth']:g}")
    ct_raw = raw.get("controller", {})
    if isinstance(ct_raw, dict) and ct_raw.get("regime") == "practical":
        from dftc.components.dual_loop import PRACTICAL
        ct_raw = {**PRACTICAL, **ct_raw}
    controller = table("controller", ct_raw, spec["controller"])
    band = controller["g_band"]
    if not 0.0 < band[0] <= 1.0 <= band[1]:
        raise ScenarioError(f"controller.g_band: expected [low, high] with 0 < low <= 1 <= high, got {show(band)}")
    networks = table("networks", raw.get("networks", {}), NETWORKS)
    baselines = table("baselines", raw.get("baselines", {}), spec["baselines"])
    components = table("components", raw.get("components", {}), spec["components"])
    fdi = table("fdi", raw.get("fdi", {}), FDI)
    tables = {t: realism.validate(t, raw.get(t, {}), n) for t in realism.TABLES}
    if not round(tables["uncertainty"]["payload_at"] / simulation["dt"]) < recording(simulation)[0]:
        raise ScenarioError(f"uncertainty.payload_at: must be before the last step of the run (simulation.duration"
                            f" = {simulation['duration']:g} s, dt = {simulation['dt']:g} s), got "
                            f"{tables['uncertainty']['payload_at']:g}")
    return Scenario(name, description, label, joints, trajectory, faults, simulation,
                    observer, controller, networks, source, programs, robot_spec, baselines, fdi, given=given,
                    seed=seed, run=run, preset=preset, components=components, **tables)


def _simulation(data, n: int) -> dict:
    """The [simulation] table, with its time grid and record buffer checked against the limits."""
    sim = table("simulation", data, SIMULATION)
    for key in ("q0", "dq0"):
        if sim[key] is not None and len(sim[key]) != n:
            raise ScenarioError(f"simulation.{key}: expected {n} values, got {len(sim[key])}")
    dt = sim["dt"]
    ratio = sim["control_period"] / dt
    if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
        raise ScenarioError(f"simulation.control_period: must be a whole multiple of dt = {dt:g}, "
                            f"got {sim['control_period']:g}")
    steps = sim["duration"] / dt
    if steps > MAX_STEPS:
        raise ScenarioError(f"simulation.duration: at most {MAX_STEPS:.0e} steps of dt, got {steps:.3g}; "
                            "raise dt or shorten the run")
    if abs(steps - round(steps)) > 1e-9 * steps:
        raise ScenarioError(f"simulation.duration: must be a whole multiple of dt = {dt:g}, got {sim['duration']:g}")
    if sim["duration"] < sim["control_period"] * (1.0 - 1e-9):
        raise ScenarioError(f"simulation.duration: must be at least one control period "
                            f"({sim['control_period']:g} s), got {sim['duration']:g}")
    n_rec = recording(sim)[3]
    need = record_bytes(n, n_rec) / 2 ** 20
    if need > sim["max_record_mb"]:
        raise ScenarioError(f"simulation.max_record_mb: the record buffer needs {need:.4g} MiB "
                            f"(8 (19 n + 1) N bytes, n = {n} joints, N = {n_rec} samples), more than the limit "
                            f"{sim['max_record_mb']:g}; raise record_every, lower max_samples or raise max_record_mb")
    return sim


def _faults(data, n: int, duration: float) -> tuple[list[dict], list]:
    """The [[faults]] tables and their expression programs."""
    faults, programs = [], []
    for k, f in enumerate(list_of_tables("faults", data, MAX_FAULTS)):
        kinds = component_specs.specs()["fault_kinds"]
        kind = f.get("kind", "expression" if "expression" in f else None)
        choice(*kinds, plugins=True)(f"faults[{k}].kind", kind)      # a user kind: hints at --plugin
        f = table(f"faults[{k}]", f, {**FAULT_BASE, "kind": (choice(*kinds), kind), **kinds[kind]})
        if f["joint"] > n:
            raise ScenarioError(f"faults[{k}].joint: must be in [1, {n}], got {f['joint']}")
        if not f["onset"] < duration:
            raise ScenarioError(f"faults[{k}].onset: must be before the end of the run "
                                f"(simulation.duration = {duration:g} s), got {f['onset']:g}")
        try:
            programs.append(expr.parse(f["expression"] if kind == "expression" else "0"))
        except expr.ExpressionError as exc:
            raise ScenarioError(f"faults[{k}].expression: {exc}") from None
        faults.append(f)
    return faults, programs


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file."""
    return from_dict(read_toml(path), str(Path(path)))


def read_toml(path: str | Path, what: str = "scenario file") -> dict:
    """The parsed TOML of a regular file of at most MAX_FILE_BYTES; ScenarioError naming the file."""
    p = Path(path)
    where = show(str(p), 200).strip("'\"")
    try:
        text_ = read_text(p, what, MAX_FILE_BYTES)
    except OSError as exc:
        raise ScenarioError(f"{where}: cannot read file ({exc.strerror or exc})") from None
    except ValueError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    return parse_toml(text_, where)


def loads(text_: str, source: str = "<string>") -> Scenario:
    """Read and validate a scenario from TOML text (``Scenario.to_toml``), at most MAX_FILE_BYTES."""
    if not isinstance(text_, str):
        raise ScenarioError(f"scenario: expected TOML text (str), got {type(text_).__name__}")
    size = len(text_.encode("utf-8", "surrogatepass"))
    if size > MAX_FILE_BYTES:
        raise ScenarioError(f"scenario: at most {MAX_FILE_BYTES} bytes of TOML, got {size}")
    return from_dict(parse_toml(text_, "scenario"), source)


def parse_toml(text_: str, where: str) -> dict:
    """tomllib.loads, its errors as one-line ScenarioErrors naming ``where``."""
    try:
        raw = tomllib.loads(text_)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{where}: not valid TOML ({' '.join(str(exc).split())})") from None
    except RecursionError:
        raise ScenarioError(f"{where}: not valid TOML here (nested too deeply)") from None
    except ValueError as exc:    # e.g. an integer of more than 4300 digits
        raise ScenarioError(f"{where}: not valid TOML ({show(str(exc), 120)})") from None
    return raw


PAPER = ("paper_config_a", "paper_config_b")     # the paper's two simulations
SHIPPED = ("paper_config_a", "paper_config_b", "modular_config_a", "modular_3dof", "modular_5dof", "modular_6dof",
           "ur5_arm", "panda_arm", "library_incipient_a", "library_intermittent_a", "library_loss_of_effectiveness_a",
           "realistic_config_a")


def shipped(name: str) -> Scenario:
    """One of the scenario files that ship inside the package, by name."""
    return packaged("scenario", name, SHIPPED, load)


def resolve(ref: str) -> Scenario:
    """A scenario file, or a shipped scenario by name."""
    return name_or_file("scenario", ref, SHIPPED, shipped, load)


def packaged(what: str, name: str, names: tuple, load_file):
    """``load_file`` of the package's file ``<what>s/<name>.toml``, ``name`` one of ``names``."""
    if name not in names:
        raise ScenarioError(f"{what}: unknown shipped {what} {show(name)} (shipped: {', '.join(names)})")
    with resources.as_file(resources.files("dftc") / f"{what}s" / f"{name}.toml") as p:
        return load_file(p)


def name_or_file(what: str, ref: str, names: tuple, by_name, by_path):
    """The shipped ``what`` called ``ref`` when no file of that name is here, else the file ``ref``."""
    if ref in names and not Path(ref).exists():
        return by_name(ref)
    if not Path(ref).exists() and not ref.endswith(".toml") and "/" not in ref:
        raise ScenarioError(f"{what}: {show(ref)} is neither a file nor a shipped {what} (shipped: {', '.join(names)})")
    return by_path(ref)


def _uses_bandwidth(level: str) -> bool:
    """The observer at ``level`` reads observer.bandwidth (its bound, 1 / control_period, applies)."""
    return BANDWIDTH in registry.get("observer", level).params
