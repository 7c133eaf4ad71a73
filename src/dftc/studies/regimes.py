"""Gain regimes of the DFTC controller, and the variants ``dftc compare`` runs.

``paper``: the scenario's [controller] table as written (the paper files carry the printed
gains with hard switching). ``practical``: a boundary layer on the switching term and moderate
gains (PRACTICAL, chosen in docs/EVALUATION.md); the preset fills every key of it that the
scenario's [controller] table does not write itself.
"""
from __future__ import annotations

from dftc.components.dual_loop import PRACTICAL  # noqa: F401  (the regime's gains)
from dftc.io.frozen import thaw
from dftc.io.scenario import MAX_NAME, Scenario, ScenarioError

CONTROLLERS = ("dftc", "dftc_nocomp", "pid", "computed_torque", "smc")


def variant_name(name: str, controller: str, regime: str, observer: str, faults: bool = True) -> str:
    """The name of a variant of scenario ``name``: it says the controller, regime, observer level and
    whether the faults were removed."""
    tag = controller if not controller.startswith("dftc") else f"{controller}_{regime}"
    return f"{name}__{tag}__{observer}" + ("" if faults else "__fault_free")


def check_name_room(name: str, derived: str) -> None:
    """``derived`` (``name`` with a suffix) fits the scenario name limit, or ScenarioError naming ``name``."""
    if len(derived) > MAX_NAME:
        raise ScenarioError(f"name: at most {MAX_NAME - (len(derived) - len(name))} characters here "
                            f"({derived[len(name):]!r} is appended), got {len(name)}")


def controllers() -> tuple[str, ...]:
    """CONTROLLERS and then every registered user controller (its own name)."""
    from dftc.components import registry
    return CONTROLLERS + tuple(c.name for c in registry.components("controller") if not c.builtin)


def observers() -> tuple[str, ...]:
    """The built-in observer levels and then every registered user observer."""
    from dftc.components import registry
    return tuple(c.name for c in registry.components("observer") if c.builtin) + tuple(
        c.name for c in registry.components("observer") if not c.builtin)


def variant(sc: Scenario, controller: str, regime: str = "paper", observer: str = "local",
            faults: bool = True) -> Scenario:
    """``sc`` with one controller (CONTROLLERS), DFTC gain regime, observer level, and its faults
    kept or removed (the fault-free twin sets the detection thresholds). The name says which.

    The [controller] table is the one the scenario writes. In the scenario's own regime its gains
    stay as written; in the other regime the keys of PRACTICAL take that regime's values (the
    preset's, or the printed defaults for ``paper``), since the file wrote them for its own.
    """
    allowed = controllers()
    if controller not in allowed:
        raise ValueError(f"controller: must be one of {', '.join(allowed)}, got {controller!r}")
    ct = thaw(sc.given.get("controller", {})) if sc.given else sc.to_dict()["controller"]
    if controller.startswith("dftc"):
        if regime != sc.controller["regime"]:
            for key in PRACTICAL:
                ct.pop(key, None)
        ct["regime"] = regime
        ct["kind"] = "dftc"
        ct["compensate"] = controller == "dftc"
    else:
        ct["kind"] = controller
    name = variant_name(sc.name, controller, regime, observer, faults)
    check_name_room(sc.name, name)
    changes = {"controller": ct, "observer.level": observer, "name": name}
    if not faults:
        changes["faults"] = []
    return sc.replace(changes)
