"""Input text read safely, and rendered in one-line messages.

``read_text`` refuses, before it opens anything, what is not a regular file (a FIFO would block,
a device such as /dev/zero never ends), and reads at most ``limit`` bytes; the text must be
UTF-8 (a byte order mark is allowed). ``show`` and ``one_line`` put values and messages that
come from a file or a command line on one printable line.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path


def read_text(path: str | Path, what: str, limit: int) -> str:
    """The UTF-8 text of the regular file ``path`` of at most ``limit`` bytes. Raises OSError when
    it cannot be read, ValueError with a short reason (naming ``what``) when it is not acceptable."""
    try:
        st = os.stat(path)
    except ValueError as exc:                    # a path that no file can have (a NUL byte)
        raise OSError(str(exc)) from None
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"not a regular file (a {what} must be a file)")
    if st.st_size > limit:
        raise ValueError(f"{st.st_size} bytes (allowed: at most {limit})")
    with open(path, "rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:                       # it grew while being read
        raise ValueError(f"more than {limit} bytes (allowed: at most {limit})")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None


def one_line(text) -> str:
    """``text`` with every non-printable character (line breaks included) escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))


def show(v, width: int = 60) -> str:
    """repr(v) on one line, cut to ``width`` characters."""
    try:
        r = repr(v)
    except Exception:            # noqa: BLE001 (a value whose repr fails still gets a message)
        r = f"<{type(v).__name__}>"
    r = " ".join(r.split())
    return r if len(r) <= width else r[:width - 3] + "..."
