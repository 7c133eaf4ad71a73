"""The range a tuned field is drawn from: given, or the declared one, and always one validation accepts.

A declared range is the component's ``Param`` range (``dftc components``) narrowed to a decade on
either side of the field's value in the campaign's first run, since most gains are declared on
[0, inf). Both ends are then checked by building the first run's scenario of every base with that
value: an end that the scenario check refuses (a cross-field bound such as a bandwidth at most
1 / control_period) is an error for a given range and is moved, by bisection, to the last accepted
value for a declared one.
"""
from __future__ import annotations

import dataclasses
import math

from dftc.components import registry
from dftc.io.schema import ScenarioError
from dftc.studies.campaign.expand import _outer, scenario_of
from dftc.studies.campaign.model import Campaign

# [fdi] fields (io/schema.py FDI): their lower and upper bounds
FDI_BOUNDS = {"fdi.margin": (1.0, None), "fdi.filter": (0.0, 3600.0), "fdi.floor": (0.0, None),
              "fdi.arm_after": (0.0, 3600.0)}
BISECTIONS = 60


def first_axes(c: Campaign, base: str) -> dict:
    """The axes of a fault-free run with the campaign's first outer values on ``base``."""
    return {**_outer(c, base)[0], "fault_kind": "none", "fault_joint": None, "fault_magnitude": None,
            "fault_onset": None}


def _scenario(c: Campaign, base: str, path: str | None = None, value=None):
    sets = c.set if path is None else {**c.set, path: value}
    return scenario_of(dataclasses.replace(c, set=sets), first_axes(c, base), 0)


def value_at(tree: dict, path: str):
    """The value at a dotted path of a scenario's to_dict() (None where there is none)."""
    node = tree
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _declared(sc, path: str):
    """(lo, hi, lo_open) of the Param at ``path`` in the component the scenario selects, or None."""
    if path in FDI_BOUNDS:
        return (*FDI_BOUNDS[path], False)
    table, _, key = path.rpartition(".")
    chosen = {"observer": sc.observer["level"], "controller": sc.controller["kind"]}.get(table)
    for comp in registry.components():
        if comp.table != table or (chosen is not None and comp.name != chosen):
            continue
        for p in comp.params:
            if p.name == key and p.type == "number":
                return p.lo, p.hi, p.lo_open
    return None


def declared_range(where: str, c: Campaign, path: str) -> tuple[float, float]:
    """A decade either side of the field's value, within its declared range."""
    base = c.bases[0]
    try:
        sc = _scenario(c, base)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    bounds = _declared(sc, path)
    if bounds is None:
        raise ScenarioError(f"{where}: no declared range for this field in the component the runs select; "
                            "give low and high")
    v = value_at(sc.to_dict(), path)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{where}: not a number in {base} (got {v!r}); only numbers are tuned")
    lo, hi, lo_open = bounds
    if not v > 0:
        raise ScenarioError(f"{where}: its value in {base} is {v:g}, so its declared range gives no scale; "
                            "give low and high")
    a, b = v / 10.0, v * 10.0
    if lo is not None:
        a = max(a, lo) if not (lo_open and a <= lo) else math.nextafter(lo, math.inf)
    if hi is not None:
        b = min(b, hi)
    return float(a), float(b)


def start_value(c: Campaign, path: str, lo: float, hi: float) -> float | None:
    """The field's number in the campaign's first run, where it lies in [lo, hi]; else None."""
    try:
        v = value_at(_scenario(c, c.bases[0]).to_dict(), path)
    except ScenarioError:
        return None
    ok = not isinstance(v, bool) and isinstance(v, (int, float)) and lo <= v <= hi
    return float(v) if ok else None


def _accepted(c: Campaign, path: str, value: float) -> str | None:
    """None if every base takes ``value`` at ``path``, else the first refusal."""
    for base in c.bases:
        try:
            _scenario(c, base, path, value)
        except ScenarioError as exc:
            return f"{base}: {exc}"
    return None


def fit_range(where: str, c: Campaign, path: str, lo: float, hi: float, shrink: bool) -> tuple[float, float]:
    """(lo, hi) with both ends accepted on every base; a refused end is an error, or with ``shrink``
    is bisected (in log where lo > 0) towards the other end to the last accepted value."""
    out = [lo, hi]
    for k, end in ((0, "low"), (1, "high")):
        why = _accepted(c, path, out[k])
        if why is None:
            continue
        if not shrink:
            raise ScenarioError(f"{where}.{end}: {out[k]:g} is refused ({why})")
        good, bad = out[1 - k], out[k]
        if _accepted(c, path, good) is not None:
            raise ScenarioError(f"{where}: no value of the declared range is accepted ({why}); give low and high")
        for _ in range(BISECTIONS):
            mid = math.sqrt(good * bad) if good > 0 and bad > 0 else 0.5 * (good + bad)
            if _accepted(c, path, mid) is None:
                good = mid
            else:
                bad = mid
        out[k] = good
    if not out[1] > out[0]:
        raise ScenarioError(f"{where}: the accepted range is empty ([{out[0]:g}, {out[1]:g}]); give low and high")
    return out[0], out[1]
