"""The scenario tables that the component declarations define, as io/schema.py table specs.

[observer] holds the built-in observers' parameters and ``level`` (any registered observer),
[controller] the dual loop's, how every component uses the module's model, ``kind`` (any
registered controller) and ``regime``; [baselines.<name>] the built-in baselines'; a fault kind
its own keys in [[faults]]; a registered user component its own table [components.<name>].
"""
from __future__ import annotations

from dftc.components import registry
from dftc.components.local_model import USE
from dftc.io.levels import LEVEL_ALIASES
from dftc.io.schema import (MAX_MAGNITUDE, REGIMES, REQUIRED, boolean, choice, defaults, num, sub,
                            text, vector)

# the key order of the built-in tables as written out (Scenario.to_dict)
_ROBUST = ("leakage", "e_leakage", "weight_bound")
_OBSERVER_ORDER = ("kappa1", "kappa2", "sigma", "eta_f", "eta_g", "eta_p", "lambda", "theta_p_max", *_ROBUST,
                   "level", "bandwidth")
_CONTROLLER_ORDER = ("k1", "k2", "rho1", "rho2", "mu", "eta_f", "eta_g", "eta_p", "boundary_layer", "p_deadzone",
                     "theta_p_max", *_ROBUST, "g_band", "compensate", "nominal_model", "kind", "regime")
_cache: dict = {}


def check_of(p):
    """The io/schema.py check of one declared parameter."""
    if p.type == "boolean":
        return boolean
    if p.type == "expression":
        return text(500)
    if p.type == "vector":
        bound = max(abs(x) for x in (p.lo, p.hi) if x is not None) if (p.lo, p.hi) != (None, None) else MAX_MAGNITUDE
        return vector(bound, p.length)
    return num(p.lo, p.hi, p.lo_open, p.hi_open)


def spec_of(params) -> dict:
    return {p.name: (check_of(p), REQUIRED if p.required else (list(p.default) if p.type == "vector" else p.default))
            for p in params}


def _merge(spec: dict, declared: dict, params, where: str) -> None:
    """Add parameters to a shared table; two components may share a key only with one declaration."""
    for p in params:
        if declared.setdefault(p.name, p) != p:
            raise registry.DeclarationError(f"{where}.{p.name}: declared twice, differently")
    spec.update(spec_of(params))


def _ordered(spec: dict, order: tuple) -> dict:
    return {k: spec[k] for k in sorted(spec, key=lambda k: (order.index(k) if k in order else len(order), k))}


def specs() -> dict:
    """{observer, controller, baselines, fault_kinds, components, observer_levels, controller_kinds}
    for the components registered now."""
    key = registry.key()
    if key in _cache:
        return _cache[key]
    obs, ctrl = registry.components("observer"), registry.components("controller")
    observer = {"level": (choice(*(c.name for c in obs), *LEVEL_ALIASES, plugins=True), "local")}
    controller = {"kind": (choice(*(c.name for c in ctrl), plugins=True), "dftc"), "regime": (choice(*REGIMES), "paper")}
    declared = {"observer": {}, "controller": {}}
    _merge(controller, declared["controller"], USE, "controller")
    baselines, components = {}, {}
    for c in obs + ctrl:
        if c.table in ("observer", "controller"):
            _merge(observer if c.table == "observer" else controller, declared[c.table], c.params, c.table)
        elif c.table.startswith("baselines."):
            s = spec_of(c.params)
            baselines[c.table.split(".", 1)[1]] = (sub(s), defaults(s))
        else:
            s = spec_of(c.params)
            components[c.name] = (sub(s), defaults(s))
    faults = {c.name: spec_of(c.params) for c in registry.components("fault")}
    out = {"observer": _ordered(observer, _OBSERVER_ORDER), "controller": _ordered(controller, _CONTROLLER_ORDER),
           "baselines": baselines, "fault_kinds": faults, "components": components,
           "observer_levels": tuple(c.name for c in obs), "controller_kinds": tuple(c.name for c in ctrl)}
    _cache[key] = out
    return out
