"""dftc: decentralized fault-tolerant control of reconfigurable (modular) robot manipulators.

The method is Zhao, Li, Liu, Li, PLoS ONE 10(7): e0129315 (2015): per joint, a
decentralized sliding-mode observer (DSMO) estimates the actuator fault and a
dual closed-loop integral sliding-mode controller compensates it.

Data flow: scenario (TOML) -> build -> compiled engine -> Trace -> metrics -> figures/report.
The common path: ``load``, ``loads``, ``simulate``, ``simulate_many``, ``metrics``, ``detect``, ``plot``,
``compare`` (dftc/api.py); one's own controller, observer or fault: ``Component``, ``Param``, ``register``
(docs/EXTENDING.md).
"""
import os as _os

if _os.environ.get("DFTC_DEBUG", "") not in ("", "0"):     # run uncompiled: numba reads it when imported
    _os.environ["NUMBA_DISABLE_JIT"] = "1"
from ._cache import CACHE_DIR  # noqa: F401,E402  (must run before numba compiles anything)

__version__ = "0.1.0"
__all__ = ["load", "loads", "simulate", "simulate_many", "metrics", "detect", "plot", "compare", "Component",
           "Param", "register", "load_plugin", "Scenario", "ScenarioError", "Trace"]
_WHERE = {"load": "dftc.api", "loads": "dftc.api", "detect": "dftc.api", "simulate": "dftc.api",
          "simulate_many": "dftc.api", "metrics": "dftc.api",
          "plot": "dftc.api", "compare": "dftc.api", "Component": "dftc.components.declare",
          "Param": "dftc.components.declare", "register": "dftc.components.registry",
          "load_plugin": "dftc.components.registry", "Scenario": "dftc.io.scenario",
          "ScenarioError": "dftc.io.schema", "Trace": "dftc.io.trace"}


def __getattr__(name):
    """The public API, imported when first used (``import dftc`` stays light)."""
    if name in _WHERE:
        import importlib
        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'dftc' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
