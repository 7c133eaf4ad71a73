"""Where numba keeps the compiled engine on disk.

numba checks only the timestamp of the file that defines a cached function, not
of the functions it calls, so a change in, say, components/dsmo.py would leave a stale
compiled loop. The cache therefore lives in a folder named by a hash of the
engine's sources: every file of the package that defines a compiled function
(``@njit``, ``@intrinsic``, ``@overload``) or says it is ``# read by compiled code`` (the
records components receive, the dispatch engine/generate.py writes, the registry's order). Those files import only each other
and hold every constant the compiled code reads, so a change in any of them
compiles afresh, and an edit anywhere else (scenario checks, metrics, figures,
the command line) loads the engine from disk.
"""
from __future__ import annotations

import hashlib
import os
import re
import sys
from pathlib import Path

_COMPILED = re.compile(rb"^\s*(@(njit|intrinsic|overload)\b|# read by compiled code)", re.MULTILINE)


def engine_sources(root: Path | None = None) -> list[Path]:
    """The package's files that define compiled functions, sorted."""
    root = root or Path(__file__).resolve().parent
    return [p for p in sorted(root.rglob("*.py")) if _COMPILED.search(p.read_bytes())]


def source_hash() -> str:
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in engine_sources(root):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    h.update(sys.version.encode())
    return h.hexdigest()[:16]


def configure() -> Path:
    base = os.environ.get("DFTC_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache"), "dftc", "numba")
    path = Path(base) / source_hash()
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    if "numba" in sys.modules:
        from numba.core import config
        config.CACHE_DIR = str(path)
    return path


CACHE_DIR = configure()
