"""Observer levels renamed since a release: the former names a scenario or campaign may still use."""
from __future__ import annotations

import sys

# former names of observer levels, accepted for one release with a notice on stderr: the centralized
# model-based estimate (D17) was level "oracle"
LEVEL_ALIASES = {"oracle": "model_based"}
_NOTICED: set = set()


def renamed_level(level):
    """An observer level by its current name; a former one (LEVEL_ALIASES) is taken with a notice on
    stderr, once per process."""
    new = LEVEL_ALIASES.get(level) if isinstance(level, str) else None
    if new is None:
        return level
    if level not in _NOTICED:
        _NOTICED.add(level)
        print(f"dftc: observer level {level!r} is now {new!r}; the old name is accepted until the next release",
              file=sys.stderr)
    return new
