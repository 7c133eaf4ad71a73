"""A campaign file: base scenarios, axes, grid or random samples, the recovery criterion.

Parsed like a scenario (TOML, never evaluated), every field checked: a problem raises
``ScenarioError`` with one line naming the field and what is allowed (docs/CAMPAIGNS.md lists the
fields). ``load`` returns a ``Campaign``: plain, read-only data; ``expand.py`` turns it into runs.
"""
from __future__ import annotations

import re
from pathlib import Path

from dftc.io import realism
from dftc.studies.regimes import controllers, observers
from dftc.io.scenario import SHIPPED, Scenario, load as load_scenario, name_or_file, packaged, read_toml, shipped
from dftc.io.levels import LEVEL_ALIASES, renamed_level
from dftc.io.schema import (MAX_SEED, REGIMES, TOP as SCENARIO_TOP, ScenarioError, check_tree,
    choice, integer, name as check_name, near, num, show, text)

from dftc.studies.campaign.expand import check_runs, count, variants_run
from dftc.studies.campaign.model import (  # noqa: F401  (the campaign's data, re-exported)
    MAX_RUNS, MAX_VALUES, MAX_BASES, MODES, FAULT_KINDS, GAINS, MAGNITUDE, SEVERITY, FAULT_DEFAULTS, STANDARD,
    FAULT_AXES, SAMPLERS, RESERVED, TOP, RECOVERY, Axis, Campaign)
from dftc.studies.tuned_gains import tuned_changes
_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*(\.([A-Za-z_][A-Za-z0-9_]*(\[\d+\])*|\d+))*")


# ----------------------------------------------------------------------------- the tree

def _flatten(where: str, data, is_leaf) -> dict:
    """Nested tables as dotted paths (``[set.simulation] duration = 2`` is ``"simulation.duration"``);
    a key may also be written dotted and quoted."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{where}: expected a table, got {show(data)}")
    out: dict = {}
    stack = [("", data)]
    while stack:
        prefix, node = stack.pop(0)
        for k, v in node.items():
            path = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict) and not is_leaf(path, v):
                stack.append((path, v))
                continue
            if not _PATH.fullmatch(path):
                raise ScenarioError(f"{where}.{path}: not a scenario field path (keys joined by '.', [k] "
                                    "for an entry, e.g. \"controller.k2\")")
            if path in out:
                raise ScenarioError(f"{where}.{path}: written twice")
            out[path] = v
    return out


# ----------------------------------------------------------------------------- axes

def _axis(where: str, v, check, continuous: bool, integers: bool = False) -> Axis:
    """A list of values (each through ``check``), ``{from, to}`` (every integer between, where
    ``integers``) or, where ``continuous`` (random mode), ``{uniform}`` / ``{loguniform}``."""
    if isinstance(v, list):
        if not v:
            raise ScenarioError(f"{where}: expected at least one value")
        if len(v) > MAX_VALUES:
            raise ScenarioError(f"{where}: at most {MAX_VALUES} values, got {len(v)}")
        vals = tuple(check(f"{where}[{i}]", x) for i, x in enumerate(v))
        if len(set(map(repr, vals))) != len(vals):
            raise ScenarioError(f"{where}: a value is listed twice")
        return Axis("list", vals)
    if isinstance(v, dict) and (continuous or integers):
        keys = sorted(v)
        if keys == ["from", "to"] and integers:
            lo, hi = (integer(0, MAX_SEED)(f"{where}.{k}", v[k]) for k in ("from", "to"))
            if hi < lo:
                raise ScenarioError(f"{where}.to: must be >= from ({lo}), got {hi}")
            return Axis("from", (), lo, hi)
        if len(keys) == 1 and keys[0] in ("uniform", "loguniform") and continuous:
            kind = keys[0]
            pair = v[kind]
            if not (isinstance(pair, list) and len(pair) == 2):
                raise ScenarioError(f"{where}.{kind}: expected [low, high], got {show(pair)}")
            lo, hi = (check(f"{where}.{kind}[{i}]", x) for i, x in enumerate(pair))
            if not isinstance(lo, float) or not isinstance(hi, float) or not hi > lo:
                raise ScenarioError(f"{where}.{kind}: expected numbers with low < high, got {show(pair)}")
            if kind == "loguniform" and not lo > 0:
                raise ScenarioError(f"{where}.loguniform: low must be > 0, got {lo:g}")
            return Axis(kind, (), lo, hi)
        allowed = [*(["{from = a, to = b}"] if integers else []),
                   *(["{uniform = [a, b]}", "{loguniform = [a, b]}"] if continuous else [])]
        raise ScenarioError(f"{where}: a sampler is {' or '.join(allowed)}, got {show(v)}")
    what = "a list of values" + (" or a sampler table" if continuous or integers else "")
    if isinstance(v, dict) and not continuous:
        what += " (uniform and loguniform samplers need mode = 'random')"
    raise ScenarioError(f"{where}: expected {what}, got {show(v)}")


def _unknown(where: str, key: str, allowed, what: str = "key") -> ScenarioError:
    """'where.key: unknown key (did you mean ...?); allowed: ...' naming the campaign's own keys."""
    return ScenarioError(f"{where + '.' if where else ''}{key}: unknown {what}{near(key, allowed)}; "
                         f"allowed: {', '.join(allowed)}")


def _scenario_path(where: str, path: str, extra=()) -> None:
    """A dotted path must start at a scenario table (a typo of an axis or a table is named as such)."""
    head = re.split(r"[.\[]", path, maxsplit=1)[0]
    if head not in SCENARIO_TOP:
        tables = ", ".join(sorted(SCENARIO_TOP - set(RESERVED)))
        axes = f"the axes {', '.join(extra)}, or " if extra else ""
        raise ScenarioError(f"{where}.{path}: unknown {'axis' if extra else 'scenario field'}"
                            f"{near(head, (*extra, *sorted(SCENARIO_TOP)))}; allowed: {axes}a scenario field's "
                            f"dotted path starting at {tables}")


def _joint(path, v):
    return integer(1, 64)(path, v)


def _number(path, v):
    return float(num()(path, v))


def _scalar(path, v):
    """A dotted-path axis value: a number, a string or a boolean (a table or a list goes in [set])."""
    if isinstance(v, bool) or isinstance(v, str):
        return v
    if isinstance(v, int):
        return v
    if isinstance(v, float):
        return _number(path, v)
    raise ScenarioError(f"{path}: an axis value is a number, a string or true/false, got {show(v)}")


def _is_sampler(path, v) -> bool:
    return bool(v) and set(v) <= {"from", "to", "uniform", "loguniform"}


def _level(check):
    """An observer axis's values by their current names (io/levels.py renamed_level)."""
    def level(path, v):
        return renamed_level(check(path, v))
    level.json = check.json
    return level


def _axes(data, random: bool) -> tuple[dict, tuple]:
    if not isinstance(data, dict):
        raise ScenarioError(f"axes: expected a table, got {show(data)}")
    checks = {"controller": choice(*controllers(), plugins=True),
              "observer": _level(choice(*observers(), *LEVEL_ALIASES, plugins=True)),
              "regime": choice(*REGIMES), "gains": choice(*GAINS),
              "preset": choice(*realism.PRESETS_NAMES), "seed": integer(0, MAX_SEED),
              "fault_kind": choice(*FAULT_KINDS), "fault_joint": _joint, "fault_onset": num(0.0, 3600.0)}
    axes, paths = {}, []
    std = {k: data[k] for k in STANDARD if k in data}
    rest = {k: v for k, v in data.items() if k not in STANDARD}
    for k, v in std.items():
        where = f"axes.{k}"
        if k == "fault_magnitude":
            axes[k] = _magnitudes(v, random)
        elif k == "fault_joint" and v == "all":
            axes[k] = Axis("all")
        elif k == "fault_onset":
            axes[k] = _axis(where, v, lambda p, x: float(num(0.0, 3600.0)(p, x)), random)
        else:
            axes[k] = _axis(where, v, checks[k], False, integers=k in ("seed", "fault_joint"))
    for path, v in _flatten("axes", rest, _is_sampler).items():
        _scenario_path("axes", path, STANDARD)
        if path in RESERVED or path.startswith("faults"):
            raise ScenarioError(f"axes.{path}: set by {RESERVED.get(path, 'the fault axes')}; use that axis")
        axes[path] = _axis(f"axes.{path}", v, _scalar, random, integers=True)
        kinds_ = {"number" if isinstance(x, (int, float)) and not isinstance(x, bool) else type(x).__name__
                  for x in axes[path].values}
        if len(kinds_) > 1:
            raise ScenarioError(f"axes.{path}: every value has one type (numbers, strings or true/false)")
        paths.append(path)
    if any(k in axes for k in ("fault_joint", "fault_magnitude", "fault_onset")) and "fault_kind" not in axes:
        raise ScenarioError("axes.fault_kind: required with fault_joint, fault_magnitude or fault_onset "
                            "(which faults to inject)")
    return axes, tuple(paths)


def _magnitudes(v, random: bool) -> dict:
    """fault_magnitude: one list (or sampler) for every kind with a magnitude, or a table by kind."""
    if isinstance(v, dict) and not _is_sampler("", v):
        out = {}
        for kind, x in v.items():
            if kind not in MAGNITUDE:
                raise ScenarioError(f"axes.fault_magnitude.{kind}: a kind with a magnitude is one of "
                                    f"{', '.join(MAGNITUDE)}{near(kind, MAGNITUDE)}")
            out[kind] = _axis(f"axes.fault_magnitude.{kind}", x, _number, random)
        return out
    a = _axis("axes.fault_magnitude", v, _number, random)
    return {kind: a for kind in MAGNITUDE}


# ----------------------------------------------------------------------------- the file

def _table(where: str, data, spec: dict) -> dict:
    if not isinstance(data, dict):
        raise ScenarioError(f"{where}: expected a table, got {show(data)}")
    for k in data:
        if k not in spec:
            raise _unknown(where, k, tuple(spec))
    return {k: check(f"{where}.{k}", data[k]) if k in data else default for k, (check, default) in spec.items()}


def _fault_parameters(data) -> dict:
    from dftc.io.component_specs import specs
    KIND_KEYS = specs()["fault_kinds"]
    if not isinstance(data, dict):
        raise ScenarioError(f"fault_parameters: expected a table, got {show(data)}")
    out = {k: dict(v) for k, v in FAULT_DEFAULTS.items()}
    for kind, params in data.items():
        if kind not in MAGNITUDE:
            raise ScenarioError(f"fault_parameters.{kind}: must be one of {', '.join(MAGNITUDE)}"
                                f"{near(kind, MAGNITUDE)}")
        if not isinstance(params, dict):
            raise ScenarioError(f"fault_parameters.{kind}: expected a table, got {show(params)}")
        keys = {k for k in KIND_KEYS[kind] if k != MAGNITUDE[kind]}
        for k, x in params.items():
            if k not in keys:
                if not keys:
                    raise ScenarioError(f"fault_parameters.{kind}.{k}: unknown; allowed: none (its magnitude is "
                                        "the axis)")
                raise _unknown(f"fault_parameters.{kind}", k, sorted(keys), "parameter")
            out.setdefault(kind, {})[k] = KIND_KEYS[kind][k][0](f"fault_parameters.{kind}.{k}", x)
    return out


def _base(ref, where: str, source: str) -> Scenario:
    if not isinstance(ref, str) or not ref:
        raise ScenarioError(f"{where}: expected a shipped scenario name or a .toml path, got {show(ref)}")
    if ref in SHIPPED and "/" not in ref:
        return shipped(ref)
    p = Path(ref)
    if not p.is_absolute() and source not in ("<dict>", ""):
        p = Path(source).resolve().parent / p
    if not p.exists():
        raise ScenarioError(f"{where}: {show(ref)} is neither a file nor a shipped scenario "
                            f"(shipped: {', '.join(SHIPPED)})")
    try:
        return load_scenario(p)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def _tuned_folder(raw: dict, source: str) -> str | None:
    """``tuned``: a folder of tuned files, relative to the campaign file (None: the shipped ones)."""
    if "tuned" not in raw:
        return None
    v = raw["tuned"]
    if not isinstance(v, str) or not v:
        raise ScenarioError(f"tuned: a folder of tuned gains (<arm>__<controller>__<observer>.toml), got {show(v)}")
    folder = Path(v) if Path(v).is_absolute() or source.startswith("<") else Path(source).parent / v
    if not folder.is_dir():
        raise ScenarioError(f"tuned: {v} is not a folder")
    return str(folder)


def _check_tuned(c: Campaign) -> None:
    """With axis gains = "tuned", every (base, controller, observer) it runs has its tuned file."""
    if "gains" not in c.axes or "tuned" not in c.axes["gains"].grid():
        if "tuned" in c.raw:
            raise ScenarioError("tuned: only with axes.gains = [..., \"tuned\"] (the runs that take the tuned gains)")
        return
    for arm, ctrl, level in variants_run(c):
        tuned_changes(arm, ctrl, level, c.tuned)


def from_dict(raw: dict, source: str = "<dict>") -> Campaign:
    """Validate a parsed campaign table (ScenarioError on the first problem)."""
    if not isinstance(raw, dict):
        raise ScenarioError("campaign: expected a table")
    check_tree(raw, what="campaign", field_keys=False)
    for k in raw:
        if k not in TOP:
            raise _unknown("", k, sorted(TOP), "top-level key")
    if "name" not in raw:
        raise ScenarioError("name: required field is missing")
    name = check_name("name", raw["name"])
    if len(name) > 100:
        raise ScenarioError(f"name: at most 100 characters, got {len(name)}")
    description = text()("description", raw["description"]) if "description" in raw else ""
    mode = choice(*MODES)("mode", raw.get("mode", "grid"))
    random = mode == "random"
    if random and "samples" not in raw:
        raise ScenarioError("samples: required with mode = 'random' (how many runs to draw)")
    if not random and ("samples" in raw or "sampler_seed" in raw):
        key = "samples" if "samples" in raw else "sampler_seed"
        raise ScenarioError(f"{key}: only with mode = 'random' (a grid runs every combination)")
    samples = integer(1, MAX_RUNS)("samples", raw["samples"]) if random else None
    sampler_seed = integer(0, MAX_SEED)("sampler_seed", raw.get("sampler_seed", 0))
    chunk_size = integer(1, 10_000)("chunk_size", raw.get("chunk_size", 32))
    bases_raw = raw.get("bases")
    if not isinstance(bases_raw, list) or not bases_raw:
        raise ScenarioError(f"bases: required, a list of shipped scenario names or .toml paths, got {show(bases_raw)}")
    if len(bases_raw) > MAX_BASES:
        raise ScenarioError(f"bases: at most {MAX_BASES}, got {len(bases_raw)}")
    if len(set(map(repr, bases_raw))) != len(bases_raw):
        raise ScenarioError("bases: a scenario is listed twice")
    scenarios = {b: _base(b, f"bases[{i}]", source) for i, b in enumerate(bases_raw)}
    sets = _flatten("set", raw.get("set", {}), lambda p, v: False)
    for path in sets:
        _scenario_path("set", path)
        if path in RESERVED or path.startswith("faults"):
            raise ScenarioError(f"set.{path}: set by {RESERVED.get(path, 'the fault axes')}; use that axis")
    axes, paths = _axes(raw.get("axes", {}), random)
    for path in paths:
        if path in sets:
            raise ScenarioError(f"set.{path}: is also an axis")
    kinds = axes["fault_kind"].grid() if "fault_kind" in axes else ()
    mags = axes.get("fault_magnitude", {})
    for kind in kinds:
        if kind in MAGNITUDE and kind not in mags:
            raise ScenarioError(f"axes.fault_magnitude: fault kind {kind!r} needs magnitudes "
                                f"(its {MAGNITUDE[kind]}); write fault_magnitude = [...] or {kind} = [...] in it")
    for kind in mags:
        if kind not in kinds and isinstance(raw.get("axes", {}).get("fault_magnitude"), dict):
            raise ScenarioError(f"axes.fault_magnitude.{kind}: {kind!r} is not in axes.fault_kind")
    campaign = Campaign(name, description, tuple(bases_raw), scenarios, mode, samples, sampler_seed, chunk_size,
                        sets, axes, paths, _fault_parameters(raw.get("fault_parameters", {})),
                        _table("recovery", raw.get("recovery", {}), RECOVERY), source, raw,
                        _tuned_folder(raw, source))
    _check_tuned(campaign)
    n = count(campaign)
    if n > MAX_RUNS:
        raise ScenarioError(f"axes: the grid has {n} runs, more than {MAX_RUNS}; use fewer values or "
                            "mode = 'random'")
    check_runs(campaign)
    return campaign


def load(path: str | Path) -> Campaign:
    """Read and validate a campaign TOML file."""
    return from_dict(read_toml(path, "campaign file"), str(Path(path)))


SHIPPED_CAMPAIGNS = ("campaign_smoke", "campaign_paper")


def shipped_campaign(name: str) -> Campaign:
    """A campaign file that ships inside the package, by name."""
    return packaged("campaign", name, SHIPPED_CAMPAIGNS, load)


def resolve(ref: str) -> Campaign:
    """A campaign file, or a shipped campaign by name."""
    return name_or_file("campaign", ref, SHIPPED_CAMPAIGNS, shipped_campaign, load)
