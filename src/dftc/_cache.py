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

A new cache starts from the one compiled at install (``installed_dir``), where it has the same
sources: a first run after ``make`` loads the engine instead of compiling it.
"""
from __future__ import annotations

import hashlib
import os
import re
import shutil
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


def installed_dir() -> Path:
    """The cache compiled at install (``dftc precompile``, which ``make`` runs): beside the
    environment dftc is installed in, or ``DFTC_PRECOMPILED`` ("none": no such cache)."""
    return Path(os.environ.get("DFTC_PRECOMPILED") or Path(sys.prefix) / "share" / "dftc" / "numba")


def _seed(path: Path, h: str) -> None:
    """Copy into ``path`` what the installed cache holds for these sources and ``path`` lacks:
    one folder per source folder (numba's own layout), each copied whole and renamed into place,
    so that a reader never sees half a folder and two processes seeding at once both succeed."""
    if os.environ.get("DFTC_PRECOMPILED") == "none":
        return
    src = installed_dir() / h
    if src == path or not src.is_dir():
        return
    for folder in src.iterdir():
        if (path / folder.name).exists():
            continue
        try:
            path.mkdir(parents=True, exist_ok=True)
            tmp = path / f".{folder.name}.{os.getpid()}"
            shutil.copytree(folder, tmp)
            os.rename(tmp, path / folder.name)
        except OSError:      # another process was first, or the cache is not writable: numba compiles
            shutil.rmtree(path / f".{folder.name}.{os.getpid()}", ignore_errors=True)


def configure() -> Path:
    base = os.environ.get("DFTC_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache"), "dftc", "numba")
    h = source_hash()
    path = Path(base) / h
    _seed(path, h)
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    if "numba" in sys.modules:
        from numba.core import config
        config.CACHE_DIR = str(path)
    return path


CACHE_DIR = configure()
