"""Plain data (tables, arrays, strings, numbers, booleans) as TOML text that ``tomllib`` reads back equal.

Tables become [headers], lists of tables [[headers]], everything else key = value lines; keys that
are not bare words are quoted. Floats are written by repr (shortest round trip), so the numbers
read back are the same bits.
"""
from __future__ import annotations

import json
import math
import re

_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _string(s: str) -> str:
    """A TOML basic string: JSON's escapes, and DEL escaped too (TOML allows no control character)."""
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _key(k: str) -> str:
    return k if _BARE.fullmatch(k) else _string(k)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"TOML cannot hold {type(v).__name__}")


def _is_tables(v) -> bool:
    return isinstance(v, (list, tuple)) and bool(v) and all(isinstance(x, dict) for x in v)


def dumps(data: dict) -> str:
    """``data`` as a TOML document."""
    lines: list[str] = []

    def emit(table: dict, prefix: str) -> None:
        for k, v in table.items():
            if not isinstance(v, dict) and not _is_tables(v):
                lines.append(f"{_key(k)} = {_value(v)}")
        for k, v in table.items():
            path = f"{prefix}.{_key(k)}" if prefix else _key(k)
            if isinstance(v, dict):
                lines.extend(["", f"[{path}]"])
                emit(v, path)
            elif _is_tables(v):
                for entry in v:
                    lines.extend(["", f"[[{path}]]"])
                    emit(entry, path)

    emit(data, "")
    return "\n".join(lines).lstrip("\n") + "\n"
