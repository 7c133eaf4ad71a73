"""Gain regimes of the DFTC controller, and the variants ``dftc compare`` runs.

``paper``: the scenario's [controller] table as written (the paper files carry the printed
gains with hard switching). ``practical``: a boundary layer on the switching term and moderate
gains (PRACTICAL, chosen in docs/EVALUATION.md); the preset fills every key of it that the
scenario's [controller] table does not write itself.
"""
from __future__ import annotations

from .scenario import CONTROLLER, Scenario, from_dict

PRACTICAL = {
    "rho2": 5.0,             # switching gain of Eq (48), 1/40 of the printed 200
    "boundary_layer": 0.05,  # sat(s_iv / 0.05) instead of sgn(s_iv): no chatter at the sample rate
    "mu": 100.0,             # linear s_iv gain of Eq (48) (printed: 0.01), the loop's stiffness
    "eta_p": 0.0,            # the robust weight theta_ip of Eq (55) does not adapt: it would grow
                             # with the unmodelled coupling and act as a hidden high gain
}

CONTROLLERS = ("dftc", "dftc_nocomp", "pid", "computed_torque", "smc")


def variant(sc: Scenario, controller: str, regime: str = "paper", observer: str = "local",
            faults: bool = True) -> Scenario:
    """``sc`` with one controller (CONTROLLERS), DFTC gain regime, observer level, and its faults
    kept or removed (the fault-free twin sets the detection thresholds). The name says which."""
    if controller not in CONTROLLERS:
        raise ValueError(f"controller: must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    raw = sc.to_dict()
    ct = raw["controller"]
    if controller.startswith("dftc"):
        if regime == "practical":
            ct = {k: v for k, v in ct.items() if k not in PRACTICAL}
        elif sc.controller["regime"] == "practical":    # back to the printed values of those keys
            ct.update({k: CONTROLLER[k][1] for k in PRACTICAL})
        ct["regime"] = regime
        ct["kind"] = "dftc"
        ct["compensate"] = controller == "dftc"
    else:
        ct["kind"] = controller
    raw["controller"] = ct
    raw["observer"]["level"] = observer
    tag = controller if not controller.startswith("dftc") else f"{controller}_{regime}"
    raw["name"] = f"{sc.name}__{tag}__{observer}" + ("" if faults else "__fault_free")
    if not faults:
        raw["faults"] = []
    return from_dict(raw, sc.source)
