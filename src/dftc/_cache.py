"""Where numba keeps the compiled engine on disk.

numba checks only the timestamp of the file that defines a cached function, not
of the functions it calls, so a change in, say, observer.py would leave a stale
compiled loop. The cache therefore lives in a folder named by a hash of every
source file of the package: any change compiles afresh, no change loads from disk.
"""
from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path


def source_hash() -> str:
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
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
