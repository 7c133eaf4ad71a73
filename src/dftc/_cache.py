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


def installed_dir() -> Path | None:
    """The cache compiled at install (``dftc precompile``, which ``make`` runs): beside the
    environment dftc is installed in, or ``DFTC_PRECOMPILED``; None where that is "none"."""
    chosen = os.environ.get("DFTC_PRECOMPILED")
    if chosen == "none":
        return None
    return Path(chosen or Path(sys.prefix) / "share" / "dftc" / "numba")


_ENTRY = re.compile(r"^(.*)\.py\d+\.(\d+\.)?nb[ic]$")   # numba's index (.nbi) and data (.nbc) files


def _seed(path: Path, h: str) -> None:
    """Copy into ``path`` what the installed cache holds for these sources and ``path`` lacks: a
    compiled function's index and data files together, only where ``path`` has none of that
    function's files (an index of its own would name other data), each file copied beside its
    place and renamed, so that a reader never sees a torn file."""
    into = installed_dir()
    if into is None:
        return
    src = into / h
    if src == path or not src.is_dir():
        return
    for folder in src.iterdir():
        if not folder.is_dir():
            continue
        dest = path / folder.name
        have = {m.group(1) for f in (dest.iterdir() if dest.is_dir() else ()) if (m := _ENTRY.match(f.name))}
        for f in sorted(folder.iterdir(), key=lambda f: f.suffix == ".nbi"):    # each index after its data
            m = _ENTRY.match(f.name)
            if not m or m.group(1) in have:
                continue
            try:
                dest.mkdir(parents=True, exist_ok=True)
                tmp = dest / f".{f.name}.{os.getpid()}"
                shutil.copyfile(f, tmp)
                os.replace(tmp, dest / f.name)
            except OSError:       # not writable: numba compiles what it lacks
                return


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
