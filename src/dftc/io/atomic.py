"""Files written whole or not at all: write beside the target, flush to disk, then rename.

An interrupted run leaves either the previous file or none, never a torn one; a reader never
sees a half-written file.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

_UMASK = os.umask(0)
os.umask(_UMASK)


@contextlib.contextmanager
def replacing(path: str | Path):
    """Yield a temporary path beside ``path`` with the same suffix (so that numpy and matplotlib
    pick the same format); when the block ends without an exception it replaces ``path``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem[:40]}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_text(path: str | Path, text: str) -> None:
    """``path`` holds ``text`` (UTF-8), written atomically."""
    with replacing(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def copy(src: str | Path, dst: str | Path) -> None:
    """``dst`` becomes a copy of ``src``, written atomically."""
    with replacing(dst) as tmp:
        tmp.write_bytes(Path(src).read_bytes())
