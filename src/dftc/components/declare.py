"""What a joint-module component declares: its name and kind, its parameters, its state, its step.

One declaration serves everything: the scenario check of its parameters (io/schema.py), the JSON
Schema (``dftc schema``), the module's parameter and state rows (engine/layout.py) and the compiled
loop, which calls its step through one fixed signature per kind (engine/generate.py):

* ``controller``: ``u = step(p, x, w, s, m, b, Ts)``;
* ``observer``: ``f_hat = step(p, x, w, s, m, b, Ts)`` before the controller, then
  ``update(p, x, w, s, m, b, u, Ts)`` with the torque the module issued (``update`` may be None);
* ``fault``: ``tau = step(p, x, k, prog, t, s, q, dq, tau)`` on the torque of its joint.

``p`` is the component's own parameter row (its ``columns``), ``x`` its own state (its ``states``),
``w`` its own RBF weights (its ``weights``, in order), ``s`` the module's signals (JointSignals),
``m`` the module's nominal local model (engine/layout.py MODEL columns), ``b`` the module's RBF
bases of this sample (Bases) and ``Ts`` the sample period. Nothing of another joint enters, except
for the built-ins labelled ``centre``: they read the value the centralized unit hands the module in
``s.given``, an observer one of FAULT_CENTRES, a controller the computed torque.
"""
from __future__ import annotations

import difflib
import math
import re
import sys
from dataclasses import dataclass, field
from typing import Any, Callable

KINDS = ("observer", "controller", "fault")
NETWORKS = ("f", "g", "p_observer", "p_controller")   # the module's RBF networks (scenario [networks])
# what the centralized unit hands a module's observer: the model-based estimate (D17), the full-model
# momentum residual (D25) or the plant's true fault torque (D26); a controller: the computed torque
FAULT_CENTRES = ("fault", "momentum", "truth")
CENTRE = (None, *FAULT_CENTRES, "torque")
ACTS_ON = ("command", "added")                        # a fault replaces the command's torque, or adds to it
RECORDED = ("x1_hat", "x2_hat", "delta_hat", "g_hat", "e2", "s_p", "s_v")   # states a run records, if declared
_NAME = re.compile(r"[a-z][a-z0-9_]{0,39}")



def short(v, width: int = 40) -> str:
    """repr(v) on one line, cut to ``width`` characters (io.textio.show, which this layer may not import)."""
    try:
        text = " ".join(repr(v).split())
    except Exception:            # noqa: BLE001 (a value whose repr fails still gets a message)
        text = f"<{type(v).__name__}>"
    return text if len(text) <= width else text[:width - 3] + "..."

def _compiled(fn) -> bool:
    """A numba function (or, with NUMBA_DISABLE_JIT, the plain function numba then hands back)."""
    from numba.core import config
    return hasattr(fn, "py_func") or (bool(config.DISABLE_JIT) and callable(fn))


class DeclarationError(ValueError):
    """A component declaration is inconsistent (raised when it is registered)."""


class ComponentCompileError(RuntimeError):
    """A user component's step does not compile (numba's typing), or under DFTC_DEBUG raised an error."""


def _caller() -> str:
    """``file:line`` of the code that declares a component (past the dataclass machinery)."""
    from dftc.components.checks import shown
    skip = (__file__, getattr(sys.modules.get("dataclasses"), "__file__", ""))
    f = sys._getframe(1)
    while f is not None and (f.f_code.co_filename in skip or f.f_code.co_name == "__init__"
                             and f.f_code.co_filename.startswith("<")):
        f = f.f_back
    return "" if f is None else f"{shown(f.f_code.co_filename)}:{f.f_lineno}"


def _as_tuple(v):
    return tuple(v) if isinstance(v, (list, tuple)) else v


@dataclass(frozen=True)
class Param:
    """One scenario parameter of a component.

    Parameters
    ----------
    name : str
        Its key in the component's table.
    default : float, bool or list
        The value a scenario that leaves it out gets (ignored with ``required``).
    doc : str
        One line, units first: what ``dftc components`` and the JSON Schema show.
    lo, hi : float, optional
        The allowed range of a number (None: +-1e12); ``lo_open`` / ``hi_open`` exclude the ends.
    type : str
        ``"number"``, ``"boolean"``, ``"vector"`` (``length`` numbers) or, for a fault,
        ``"expression"``.
    required : bool
        A scenario must give it.
    bound : str
        A bound that depends on another field, as the scenario check applies it (e.g. "at most
        1 / simulation.control_period"): ``dftc components`` and the JSON Schema state it.
    """

    name: str
    default: Any
    doc: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    type: str = "number"          # "number", "boolean", "vector", or (a fault's) "expression"
    length: int | None = None     # of a vector
    required: bool = False        # no default: a scenario must give it
    bound: str = ""               # a cross-field bound the scenario check applies, in words

    def check(self) -> None:
        if not isinstance(self.name, str) or not _NAME.fullmatch(self.name):
            raise DeclarationError(f"parameter {self.name!r}: lower-case letters, digits and '_', at most 40")
        for end in ("lo", "hi"):
            v = getattr(self, end)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v)):
                raise DeclarationError(f"parameter {self.name}: {end} is a number or None, got {v!r}")
        if self.lo is not None and self.hi is not None and self.lo > self.hi:
            raise DeclarationError(f"parameter {self.name}: lo {self.lo!r} is above hi {self.hi!r}")
        if self.type == "vector" and (not isinstance(self.length, int) or isinstance(self.length, bool)
                                      or not 1 <= self.length <= 1000):
            raise DeclarationError(f"parameter {self.name}: a vector's length is a whole number in [1, 1000], "
                                   f"got {self.length!r}")
        if self.type not in ("number", "boolean", "vector", "expression"):
            raise DeclarationError(f"parameter {self.name}: type is number, boolean, vector or expression")
        if not self.doc:
            raise DeclarationError(f"parameter {self.name}: give it a one-line doc")
        if self.required:
            return
        values = self.default if self.type == "vector" else [self.default]
        if self.type == "boolean":
            if not isinstance(self.default, bool):
                raise DeclarationError(f"parameter {self.name}: the default of a boolean is True or False")
            return
        if self.type == "vector" and (not isinstance(self.default, (list, tuple)) or len(self.default) != self.length):
            raise DeclarationError(f"parameter {self.name}: the default is a list of {self.length} numbers")
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not self.admits(v):
                raise DeclarationError(f"parameter {self.name}: the default {v!r} is outside its own range")

    @property
    def width(self) -> int:
        """Its columns in a parameter row (an expression is compiled to a program instead)."""
        return {"vector": self.length if isinstance(self.length, int) else 0, "expression": 0}.get(self.type, 1)

    @property
    def described(self) -> str:
        """Its doc with its cross-field bound, if any (the JSON Schema's description)."""
        return f"{self.doc}; {self.bound}" if self.bound else self.doc

    def admits(self, v: float) -> bool:
        lo_ok = self.lo is None or (v > self.lo if self.lo_open else v >= self.lo)
        hi_ok = self.hi is None or (v < self.hi if self.hi_open else v <= self.hi)
        return lo_ok and hi_ok


@dataclass(frozen=True, eq=False)
class Component:
    """A joint-module component: its declaration and its compiled step.

    Parameters
    ----------
    name : str
        What a scenario selects it by (``controller.kind``, ``observer.level``, a fault's ``kind``).
    kind : str
        ``"observer"``, ``"controller"`` or ``"fault"``; the module docstring gives each kind's
        step signature.
    step : numba function
        The compiled step (``@njit``, best with ``inline="always"``).
    params : tuple of Param
    states : tuple of str
        Its state variables, kept between samples.
    weights : tuple of str
        The RBF networks it learns weights for (``"f"``, ``"g"``, ``"p_observer"``, ``"p_controller"``).
    update : numba function, optional
        An observer's update with the command the module issued.
    doc : str
        One line.

    Notes
    -----
    ``columns`` names the entries of its parameter row; by default they are its parameters (a
    boolean as 1/0, a vector entry by entry), else ``row(values, model)`` computes them from its
    validated parameter values and the module's nominal local model (a dict of engine/layout.py
    MODEL names). ``initial`` sets states at the start of a run: a number, or "q" / "dq" for the
    joint's measured initial position / velocity. ``records`` names, for some recorded signals of a
    run (x1_hat, x2_hat, delta_hat, g_hat, e2, s_p, s_v), the state that fills it. An observer
    runs the observers named in ``beside`` next to it (their estimates are not used: the DSMO's
    states stay comparable). ``table`` is where a scenario keeps its parameters (default
    ``components.<name>``).
    """

    name: str
    kind: str
    step: Any
    params: tuple[Param, ...] = ()
    states: tuple[str, ...] = ()
    weights: tuple[str, ...] = ()
    update: Any = None
    doc: str = ""
    columns: tuple[str, ...] | None = None
    row: Callable | None = None
    initial: dict = field(default_factory=dict)
    records: dict = field(default_factory=dict)
    beside: tuple[str, ...] = ()
    centre: str | None = None
    needs_torque_sensor: bool = False
    acts_on: str = "added"
    table: str | None = None
    builtin: bool = False
    origin: str = field(default="", init=False, repr=False)     # file:line of its declaration

    def __post_init__(self):
        object.__setattr__(self, "origin", _caller())
        for name in ("params", "states", "weights", "beside"):
            object.__setattr__(self, name, _as_tuple(getattr(self, name)))
        if self.columns is None and isinstance(self.params, tuple) and all(isinstance(p, Param) for p in self.params):
            cols = []
            for p in self.params:
                cols += [f"{p.name}[{i}]" for i in range(p.width)] if p.type == "vector" else [p.name] * p.width
            object.__setattr__(self, "columns", tuple(cols))
        elif self.columns is not None:
            object.__setattr__(self, "columns", _as_tuple(self.columns))
        if self.table is None:
            object.__setattr__(self, "table", f"faults.{self.name}" if self.kind == "fault" else
                               f"components.{self.name}")

    def check(self) -> None:
        """Refuse an inconsistent declaration in one line that starts with where it is declared."""
        try:
            self._check()
        except DeclarationError as exc:
            raise DeclarationError(f"{self.origin}: {exc}" if self.origin else str(exc)) from None
        from dftc.components.checks import check_functions

        def fail(message):            # the step's own file and line lead its messages
            raise DeclarationError(message)
        check_functions(self, f"{self.kind} {self.name!r}", fail)

    def _check(self) -> None:
        what = f"{self.kind} {self.name!r}"
        if not isinstance(self.name, str) or not _NAME.fullmatch(self.name):
            raise DeclarationError(f"{what}: a name is lower-case letters, digits and '_', at most 40")
        if not isinstance(self.kind, str) or self.kind not in KINDS:
            close = difflib.get_close_matches(str(self.kind), KINDS, n=1)
            raise DeclarationError(f"component {self.name!r}: kind {self.kind!r} is not one of {', '.join(KINDS)}"
                                   + (f" (did you mean {close[0]}?)" if close else ""))
        if not _compiled(self.step):
            raise DeclarationError(f"{what}: step must be a numba @njit function (it runs inside the compiled loop)")
        if self.update is not None and (self.kind != "observer" or not _compiled(self.update)):
            raise DeclarationError(f"{what}: only an observer has an update, a numba @njit function")
        for name, kind in (("params", "dftc.Param declarations"), ("columns", "names"), ("states", "names"),
                           ("weights", "names"), ("beside", "observer names")):
            v = getattr(self, name)
            if not isinstance(v, tuple) or not all(isinstance(p, Param if name == "params" else str) for p in v):
                raise DeclarationError(f"{what}: {name} is a tuple of {kind}, got {short(v, 60)}")
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise DeclarationError(f"{what}: a parameter is declared twice")
        for p in self.params:
            p.check()
        if len(set(self.states)) != len(self.states) or not all(_NAME.fullmatch(s) for s in self.states):
            raise DeclarationError(f"{what}: states are distinct names of lower-case letters, digits and '_'")
        if not isinstance(self.initial, dict) or not isinstance(self.records, dict):
            raise DeclarationError(f"{what}: initial and records are dicts")
        if self.kind != "fault" and self.acts_on != "added":
            raise DeclarationError(f"{what}: acts_on is a fault's field (a {self.kind} computes a torque or an estimate)")
        if self.kind != "observer" and self.needs_torque_sensor:
            raise DeclarationError(f"{what}: needs_torque_sensor is an observer's field")
        if any(w not in NETWORKS for w in self.weights) or len(set(self.weights)) != len(self.weights):
            raise DeclarationError(f"{what}: weights are distinct networks of {', '.join(NETWORKS)}")
        if self.kind == "fault" and self.weights:
            raise DeclarationError(f"{what}: a fault has no RBF weights")
        if any(p.type == "expression" for p in self.params) and self.kind != "fault":
            raise DeclarationError(f"{what}: only a fault takes an expression")
        if self.row is None and len(self.columns) != sum(p.width for p in self.params):
            raise DeclarationError(f"{what}: without a row function, columns are its parameters")
        for k, v in self.initial.items():
            if k not in self.states or not (v in ("q", "dq") or isinstance(v, float)):
                raise DeclarationError(f"{what}: initial maps its states to a float, 'q' or 'dq'")
        if any(s not in self.states for s in self.records.values()) or not set(self.records) <= set(RECORDED):
            raise DeclarationError(f"{what}: records maps recorded signals ({', '.join(RECORDED)}) to its own states")
        if self.centre not in CENTRE or (self.centre and not self.builtin):
            raise DeclarationError(f"{what}: only the built-in centralized components (observers model_based, momentum, "
                                   "truth; controller computed_torque) use the centralized unit")
        if self.centre and (self.centre in FAULT_CENTRES) != (self.kind == "observer"):
            raise DeclarationError(f"{what}: an observer is handed one of {', '.join(FAULT_CENTRES)}, "
                                   "a controller the torque")
        if self.acts_on not in ACTS_ON:
            raise DeclarationError(f"{what}: acts_on is 'command' or 'added'")
        if self.beside and self.kind != "observer":
            raise DeclarationError(f"{what}: only an observer runs others beside it")
        if not self.builtin and self.table != (f"faults.{self.name}" if self.kind == "fault" else
                                               f"components.{self.name}"):
            raise DeclarationError(f"{what}: a user component's parameters live in its own table components.<name> "
                                   "(a fault's in its [[faults]] entry)")

    def defaults(self) -> dict:
        return {p.name: (list(p.default) if p.type == "vector" else p.default) for p in self.params if not p.required}

    def row_values(self, values: dict, model: dict) -> list[float]:
        """Its parameter row from validated values and the module's nominal model (floats)."""
        if self.row is not None:
            out = [float(v) for v in self.row(values, model)]
        else:
            out = []
            for p in self.params:
                if p.width:
                    v = values[p.name]
                    out += [float(x) for x in v] if p.type == "vector" else [float(v)]
        if len(out) != len(self.columns):
            raise DeclarationError(f"{self.kind} {self.name!r}: its row has {len(out)} values for "
                                   f"{len(self.columns)} columns")
        return out
