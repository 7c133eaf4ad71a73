"""dftc: decentralized fault-tolerant control of reconfigurable (modular) robot manipulators.

The method is Zhao, Li, Liu, Li, PLoS ONE 10(7): e0129315 (2015): per joint, a
decentralized sliding-mode observer (DSMO) estimates the actuator fault and a
dual closed-loop integral sliding-mode controller compensates it.

Data flow: scenario (TOML) -> build -> compiled engine -> Trace -> metrics -> figures/report.
"""
from ._cache import CACHE_DIR  # noqa: F401  (must run before numba compiles anything)

__version__ = "0.1.0"
