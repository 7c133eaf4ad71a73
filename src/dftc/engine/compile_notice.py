"""One line on stderr while numba compiles the engine, so that a first run does not look like a hang.

The compiled loop is cached on disk (_cache.py); compiling happens once per kind of arm (the
closed-form configuration A, serial chains) and of call (one run, a batch) after an install or
a change to the engine's sources. A call that has not returned after ``AFTER`` seconds is
compiling, and the line says so; a cached call returns long before.
"""
from __future__ import annotations

import contextlib
import sys
import threading

AFTER = 3.0        # s
ESTIMATE = "about 30 s to 1 min on 2 cores, once; `dftc precompile` does it ahead"


@contextlib.contextmanager
def compiling(what: str, stream=None):
    """Around a zero-step call of a compiled function: print the notice if it takes longer than AFTER."""
    out = stream or sys.stderr

    def say():
        print(f"dftc: compiling the engine for {what} ({ESTIMATE}; later runs load it from the cache) ...",
              file=out, flush=True)
    timer = threading.Timer(AFTER, say)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
