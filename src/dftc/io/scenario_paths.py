"""Dotted paths into a scenario's tables (``Scenario.replace``): ``"controller.rho2"``,
``"faults[0].onset"``, ``"robot.joints[1].friction.viscous"``."""
from __future__ import annotations

import re

from dftc.io.frozen import thaw
from dftc.io.schema import ScenarioError, show


_STEP = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def _path_steps(path: str) -> list:
    """``"faults[0].onset"`` -> ["faults", 0, "onset"]; a ``.k`` step of digits is an index too."""
    if not isinstance(path, str) or not path:
        raise ScenarioError(f"replace: a path is a string such as 'controller.rho2', got {path!r}")
    steps: list = []
    for part in path.split("."):
        if part.isdigit():
            steps.append(int(part))
            continue
        m = _STEP.match(part)
        if not m:
            raise ScenarioError(f"replace: {path!r} is not a field path (keys joined by '.', [k] for an entry)")
        steps.append(m.group(1))
        steps += [int(k) for k in re.findall(r"\[(\d+)\]", m.group(2))]
    return steps


def set_path(raw, filled, path: str, value) -> None:
    """Set ``path`` in ``raw`` (the scenario as written). A table the file left out starts empty
    (defaults and presets fill it again, as they did); an array the file left out is taken
    from ``filled`` (the same scenario with defaults) before descending into it."""
    steps = _path_steps(path)
    node, full = raw, filled
    for depth, key in enumerate(steps):
        where = "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in steps[:depth + 1]).lstrip(".")
        last = depth == len(steps) - 1
        if isinstance(key, int):
            if not isinstance(node, list) or key >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise ScenarioError(f"replace: {where}: no entry {key} (the array has {size})")
        elif not isinstance(node, dict):
            raise ScenarioError(f"replace: {where}: {'.'.join(map(str, steps[:depth]))} is not a table")
        if last:
            node[key] = value
            return
        sub_full = _get(full, key)
        if isinstance(key, str) and key not in node:
            node[key] = thaw(sub_full) if isinstance(sub_full, list) else {}
        node, full = node[key], sub_full


def _get(node, key):
    if isinstance(key, int):
        return node[key] if isinstance(node, list) and key < len(node) else None
    return node.get(key) if isinstance(node, dict) else None
