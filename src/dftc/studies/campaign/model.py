"""What a campaign is, as data: its constants, an axis, the Campaign (spec.py reads a file into it,
expand.py turns it into runs)."""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from dftc.io.schema import num
from dftc.studies.tuned_gains import TUNED_DIR

MAX_RUNS = 200_000            # runs of one campaign (the expansion is held in memory)
MAX_VALUES = 10_000           # values of one axis
MAX_BASES = 64
MODES = ("grid", "random")
FAULT_KINDS = ("none", "base", "bias", "incipient", "intermittent", "oscillatory", "loss_of_effectiveness",
               "stuck", "free_swinging", "saturation")
# the parameter a kind's magnitude sets (faults.PARAMETERS' first), and the kinds that have none
MAGNITUDE = {"bias": "value", "incipient": "value", "intermittent": "value", "oscillatory": "amplitude",
             "loss_of_effectiveness": "k", "saturation": "limit"}
# +1: a larger magnitude is a worse fault; -1: a smaller one is (a lower torque limit)
SEVERITY = {**{k: 1 for k in MAGNITUDE}, "saturation": -1}
# the kinds' other parameters where the campaign does not write them ([fault_parameters.<kind>])
FAULT_DEFAULTS = {"incipient": {"ramp": 1.0}, "intermittent": {"period": 0.5, "duty": 0.5},
                  "oscillatory": {"frequency": 31.41592653589793, "phase": 0.0}}
STANDARD = ("controller", "observer", "regime", "gains", "preset", "seed", "fault_kind", "fault_joint",
            "fault_magnitude", "fault_onset")
GAINS = ("file", "tuned")     # axis gains: the run's own, or the tuned file of its (base, controller, observer)
FAULT_AXES = ("fault_kind", "fault_joint", "fault_magnitude", "fault_onset")
SAMPLERS = ("from", "uniform", "loguniform")
# scenario paths that an axis sets: [set] may not write them
RESERVED = {"name": "the run's name", "seed": "axis seed", "preset": "axis preset", "run": "the calibration runs",
            "faults": "the fault axes", "observer.level": "axis observer", "controller.kind": "axis controller",
            "controller.compensate": "axis controller", "controller.regime": "axis regime"}
TOP = {"name", "description", "bases", "mode", "samples", "sampler_seed", "chunk_size", "set", "axes",
       "fault_parameters", "recovery", "tuned"}
RECOVERY = {"time": (num(0.0, 3600.0), 1.0), "tolerance": (num(0.0, 1e3, lo_open=True), 0.05)}



@dataclass(frozen=True)
class Axis:
    """One axis: explicit ``values``, or a sampler (``kind`` "from" (integers lo..hi), "uniform",
    "loguniform") over [lo, hi]. Grids take every value (``from``: every integer)."""

    kind: str                      # "list", "from", "uniform", "loguniform"
    values: tuple = ()
    lo: float | int | None = None
    hi: float | int | None = None

    def grid(self) -> tuple:
        return tuple(range(self.lo, self.hi + 1)) if self.kind == "from" else self.values

    def size(self) -> int:
        return self.hi - self.lo + 1 if self.kind == "from" else len(self.values)

    def as_dict(self) -> dict:
        if self.kind == "list":
            return {"values": list(self.values)}
        return {self.kind: [self.lo, self.hi]}


@dataclass(frozen=True)
class Campaign:
    """A validated campaign file."""

    name: str
    description: str
    bases: tuple                   # as written (shipped names or paths)
    scenarios: dict                # base -> Scenario
    mode: str
    samples: int | None
    sampler_seed: int
    chunk_size: int
    set: dict                      # dotted path -> value, every run
    axes: dict                     # STANDARD name or dotted path -> Axis; fault_magnitude: kind -> Axis
    paths: tuple                   # the dotted-path axes, in file order
    fault_parameters: dict         # kind -> {parameter: value}
    recovery: dict                 # time, tolerance
    source: str = "<dict>"
    raw: dict = field(default_factory=dict, repr=False, compare=False)
    tuned: str | None = None       # the tuned gains' folder (axis gains = "tuned"); None: the shipped ones

    def normalized(self) -> dict:
        """Everything that decides the runs and their results, as plain JSON data."""
        axes = {k: ({kind: a.as_dict() for kind, a in v.items()} if k == "fault_magnitude" else v.as_dict())
                for k, v in self.axes.items()}
        return {"name": self.name, "bases": list(self.bases), "mode": self.mode, "samples": self.samples,
                "sampler_seed": self.sampler_seed, "chunk_size": self.chunk_size, "set": self.set, "axes": axes,
                "paths": list(self.paths), "fault_parameters": self.fault_parameters, "recovery": self.recovery,
                "base_scenarios": {b: sc.to_dict() for b, sc in self.scenarios.items()}, **self._tuned_part()}

    def _tuned_part(self) -> dict:
        """The tuned files the runs take (by content), only for a campaign that takes them: every other
        campaign's digest stays what it was."""
        if "gains" not in self.axes or "tuned" not in self.axes["gains"].grid():
            return {}
        folder = Path(self.tuned or TUNED_DIR)
        return {"tuned": {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
                          for p in sorted(folder.glob("*__*__*.toml"))}}

    def digest(self) -> str:
        """sha256 of normalized(): two campaigns with the same digest run the same runs."""
        return hashlib.sha256(json.dumps(self.normalized(), sort_keys=True).encode()).hexdigest()

