"""A tuning file: a campaign file (the evaluation set) with a ``[tune]`` table and a ``[held_out]`` set.

Parsed like a scenario (TOML, never evaluated), every field checked: a problem raises
``ScenarioError`` with one line naming the field (docs/TUNING_FILES.md lists the fields). The
campaign part is read by the campaign reader itself; ``[tune.params]`` names the scenario fields to
tune with their ranges, each end checked against the scenario validation on every base, so that
the tuner never draws a value a scenario refuses.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from dftc.io.schema import MAX_SEED, ScenarioError, integer, num, show
from dftc.io.scenario import name_or_file, packaged, read_toml
from dftc.studies.campaign.model import RESERVED, STANDARD, Campaign
from dftc.studies.campaign.spec import _PATH, from_dict as campaign_from_dict
from dftc.studies.tune.objective import NO_LIMIT, TERMS, TORQUE_SCALE, WEIGHTS
from dftc.studies.tune.ranges import declared_range, fit_range, start_value

SAMPLERS = ("tpe", "cmaes", "nsga2", "random")
TUNE_KEYS = {"sampler", "seed", "trials", "generation", "params", "objective", "constraints", "held_out_trials",
             "delay_scale", "torque_scale"}
OBJECTIVE_KEYS = {"weights", "objectives"}
# faulty_false_alarms: false alarms in the faulty runs (healthy joints, or the faulty one before its onset)
CONSTRAINT_KEYS = {"false_alarms": 0, "diverged": 0, "faulty_false_alarms": NO_LIMIT}
MAX_TRIALS = 100_000
MAX_PARAMS = 64


@dataclass(frozen=True)
class Param:
    """One tuned field: its dotted path and range (``log``: drawn uniformly in log)."""

    path: str
    low: float
    high: float
    log: bool
    start: float | None = None    # its value in the campaign's first run, where that lies in the range

    def as_dict(self) -> dict:
        return {"path": self.path, "low": self.low, "high": self.high, "log": self.log, "start": self.start}


@dataclass(frozen=True)
class Tune:
    """A validated tuning file."""

    name: str
    campaign: Campaign            # the evaluation (training) set
    held_out: Campaign            # the seeds and faults tuning never sees
    params: tuple                 # of Param, in file order
    sampler: str
    seed: int
    trials: int
    generation: int               # trials proposed (asked) together, then told in trial order
    weights: dict                 # term -> weight of the single objective
    objectives: tuple             # terms of a multi-objective tune (empty: one weighted objective)
    constraints: dict             # most diverged runs, most false alarms in fault-free and in faulty runs
    held_out_trials: int          # trials of the Pareto front checked on the held-out set
    delay_scale: float            # s: the detection delay that costs as much as one unit of the other terms
    torque_scale: float = TORQUE_SCALE   # N m: the chattering amplitude that costs as much
    source: str = "<dict>"
    raw: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def multi(self) -> bool:
        return len(self.objectives) > 1

    def generations(self) -> int:
        return -(-self.trials // self.generation)

    def normalized(self) -> dict:
        return {"name": self.name, "campaign": self.campaign.normalized(), "held_out": self.held_out.normalized(),
                "params": [p.as_dict() for p in self.params], "sampler": self.sampler, "seed": self.seed,
                "trials": self.trials, "generation": self.generation, "weights": self.weights,
                "objectives": list(self.objectives), "constraints": self.constraints,
                "held_out_trials": self.held_out_trials, "delay_scale": self.delay_scale,
                "torque_scale": self.torque_scale}

    def digest(self) -> str:
        """sha256 of everything that decides the trials and their results."""
        return hashlib.sha256(json.dumps(self.normalized(), sort_keys=True).encode()).hexdigest()


def _table(where: str, v) -> dict:
    if not isinstance(v, dict):
        raise ScenarioError(f"{where}: expected a table, got {show(v)}")
    return v


def _unknown(where: str, data: dict, allowed) -> None:
    for k in data:
        if k not in allowed:
            raise ScenarioError(f"{where}.{k}: unknown key (allowed: {', '.join(sorted(allowed))})")


def _seeds(c: Campaign) -> set:
    a = c.axes.get("seed")
    return set(a.grid()) if a is not None else {sc.seed for sc in c.scenarios.values()}


def _held_out(raw: dict, train: Campaign, source: str) -> Campaign:
    """The held-out campaign: the training campaign with [held_out]'s axes in place of its own."""
    given = _table("held_out", raw.get("held_out"))
    if "seed" not in given:
        raise ScenarioError("held_out.seed: required (the seeds tuning never sees, e.g. {from = 21, to = 25})")
    for k in given:
        if k not in STANDARD and k not in train.paths:
            raise ScenarioError(f"held_out.{k}: unknown axis (allowed: {', '.join(STANDARD)} and the campaign's "
                                "dotted-path axes)")
    axes = {**raw.get("axes", {}), **given}
    body = {k: v for k, v in raw.items() if k not in ("tune", "held_out")}
    body.update(name=f"{train.name}_held_out"[:100], axes=axes)
    try:
        held = campaign_from_dict(body, source)
    except ScenarioError as exc:
        raise ScenarioError(f"held_out: {exc}") from None
    shared = sorted(_seeds(train) & _seeds(held))
    if shared:
        raise ScenarioError(f"held_out.seed: shares seed{'s' if len(shared) > 1 else ''} "
                            f"{', '.join(map(str, shared[:5]))} with the evaluation set; the held-out set uses "
                            "seeds tuning never sees")
    return held


def _param(where: str, path: str, v, train: Campaign) -> Param:
    if not _PATH.fullmatch(path):
        raise ScenarioError(f"{where}: not a scenario field path (e.g. \"controller.k2\")")
    if path in RESERVED or path.startswith("faults") or path in STANDARD:
        raise ScenarioError(f"{where}: {path!r} is set by the campaign's axes, not tuned")
    if path.startswith("simulation."):
        raise ScenarioError(f"{where}: the time grid is not tuned; put simulation fields in [set]")
    if path in train.set or path in train.paths:
        raise ScenarioError(f"{where}: {path!r} is also in [set] or [axes]; a tuned field is set by the tuner only")
    spec = _table(where, v)
    _unknown(where, spec, {"low", "high", "log"})
    if "low" in spec or "high" in spec:
        if "low" not in spec or "high" not in spec:
            raise ScenarioError(f"{where}: give both low and high, or neither (the declared range)")
        lo, hi = (float(num()(f"{where}.{k}", spec[k])) for k in ("low", "high"))
        if not hi > lo:
            raise ScenarioError(f"{where}.high: must be > low ({lo:g}), got {hi:g}")
        log = spec.get("log", lo > 0 and hi / lo >= 10.0)
        if not isinstance(log, bool):
            raise ScenarioError(f"{where}.log: expected true or false, got {show(log)}")
        if log and not lo > 0:
            raise ScenarioError(f"{where}.log: a log range needs low > 0, got {lo:g}")
        fit_range(where, train, path, lo, hi, shrink=False)
        return Param(path, lo, hi, log, start_value(train, path, lo, hi))
    lo, hi = declared_range(where, train, path)
    lo, hi = fit_range(where, train, path, lo, hi, shrink=True)
    log = spec.get("log", lo > 0 and hi / lo >= 10.0)
    if not isinstance(log, bool) or (log and not lo > 0):
        raise ScenarioError(f"{where}.log: expected true (with a range above 0) or false, got {show(log)}")
    return Param(path, lo, hi, log, start_value(train, path, lo, hi))


def _objective(data: dict) -> tuple[dict, tuple]:
    _unknown("tune.objective", data, OBJECTIVE_KEYS)
    weights = dict(WEIGHTS)
    given = _table("tune.objective.weights", data.get("weights", {}))
    for k, w in given.items():
        if k not in TERMS:
            raise ScenarioError(f"tune.objective.weights.{k}: unknown term (allowed: {', '.join(TERMS)})")
        weights[k] = float(num(0.0, 1e6)(f"tune.objective.weights.{k}", w))
    objectives = data.get("objectives", [])
    if not isinstance(objectives, list) or any(o not in TERMS for o in objectives) or len(set(objectives)) != len(objectives):
        raise ScenarioError(f"tune.objective.objectives: a list of distinct terms of {', '.join(TERMS)}, "
                            f"got {show(objectives)}")
    if len(objectives) == 1:
        raise ScenarioError("tune.objective.objectives: name two or more terms (one objective is the weighted sum)")
    if not objectives and not any(weights.values()):
        raise ScenarioError("tune.objective.weights: at least one weight must be > 0")
    return weights, tuple(objectives)


def from_dict(raw: dict, source: str = "<dict>") -> Tune:
    """Validate a parsed tuning table (ScenarioError on the first problem)."""
    if not isinstance(raw, dict):
        raise ScenarioError("tuning file: expected a table")
    tune = _table("tune", raw.get("tune"))
    _unknown("tune", tune, TUNE_KEYS)
    train = campaign_from_dict({k: v for k, v in raw.items() if k not in ("tune", "held_out")}, source)
    for path in ("simulation.record_every", "simulation.max_samples"):
        if path in train.set or path in train.paths:
            raise ScenarioError(f"{'set' if path in train.set else 'axes'}.{path}: a tune records every control "
                                "sample (its metrics are those of the full-rate signals); remove it")
    held = _held_out(raw, train, source)
    sampler = tune.get("sampler", "tpe")
    if sampler not in SAMPLERS:
        raise ScenarioError(f"tune.sampler: must be one of {', '.join(map(repr, SAMPLERS))}, got {show(sampler)}")
    seed = integer(0, MAX_SEED)("tune.seed", tune.get("seed", 0))
    trials = integer(1, MAX_TRIALS)("tune.trials", tune.get("trials", 100))
    generation = integer(1, 1000)("tune.generation", tune.get("generation", 8))
    weights, objectives = _objective(_table("tune.objective", tune.get("objective", {})))
    if objectives and sampler not in ("nsga2", "tpe", "random"):
        raise ScenarioError(f"tune.sampler: {sampler!r} tunes one objective; several objectives take nsga2, tpe or random")
    if sampler == "nsga2" and generation < 2:
        raise ScenarioError("tune.generation: nsga2's population is the generation; at least 2")
    cons = _table("tune.constraints", tune.get("constraints", {}))
    _unknown("tune.constraints", cons, CONSTRAINT_KEYS)
    constraints = {k: integer(0, NO_LIMIT)(f"tune.constraints.{k}", cons.get(k, d)) for k, d in CONSTRAINT_KEYS.items()}
    params_raw = tune.get("params")
    if params_raw is None:
        raise ScenarioError("tune.params: required, a table of dotted scenario paths and their ranges "
                            "(e.g. \"controller.k2\" = {low = 1.0, high = 100.0}, or {} for the declared range)")
    params_raw = _table("tune.params", params_raw)
    if not params_raw or len(params_raw) > MAX_PARAMS:
        raise ScenarioError(f"tune.params: 1 to {MAX_PARAMS} fields, got {len(params_raw)}")
    flat = _flatten_params(params_raw)
    params = tuple(_param(f"tune.params.{p}", p, v, train) for p, v in flat.items())
    return Tune(train.name, train, held, params, sampler, seed, trials, generation, weights, objectives, constraints,
                integer(1, 100)("tune.held_out_trials", tune.get("held_out_trials", 5)),
                float(num(1e-6, 3600.0)("tune.delay_scale", tune.get("delay_scale", 0.05))),
                float(num(1e-6, 1e6)("tune.torque_scale", tune.get("torque_scale", TORQUE_SCALE))), source, raw)


def _flatten_params(data: dict) -> dict:
    """``[tune.params.controller] k2 = {...}`` is ``"controller.k2" = {...}``: a leaf is a range table
    (keys low, high, log, or none)."""
    out, stack = {}, [("", data)]
    while stack:
        prefix, node = stack.pop(0)
        for k, v in node.items():
            path = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict) and v and not set(v) & {"low", "high", "log"}:
                stack.append((path, v))
            elif path in out:
                raise ScenarioError(f"tune.params.{path}: written twice")
            else:
                out[path] = v
    return out


def load(path: str | Path) -> Tune:
    """Read and validate a tuning TOML file."""
    return from_dict(read_toml(path, "tuning file"), str(Path(path)))


SHIPPED_TUNINGS = ("tune_smoke",)


def resolve(ref: str) -> Tune:
    """A tuning file, or a shipped one by name."""
    return name_or_file("tuning", ref, SHIPPED_TUNINGS, lambda n: packaged("tuning", n, SHIPPED_TUNINGS, load), load)
