"""A one-line progress bar on stderr: runs done / total, rate, time left.

Drawn only when stderr is a terminal (or when asked); quiet otherwise, and with ``--quiet``.
The rate counts the runs finished in this session, not those a resumed campaign found done.
"""
from __future__ import annotations

import sys
import time

WIDTH = 28


def clock(seconds: float) -> str:
    s = int(round(max(seconds, 0.0)))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class Progress:
    def __init__(self, total: int, done: int = 0, enabled: bool | None = None, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else bool(enabled)
        self.total, self.done, self.start_done = total, done, done
        self.t0 = time.monotonic()
        self._draw()

    @property
    def left(self) -> int:
        return self.total - self.done

    def line(self) -> str:
        elapsed = time.monotonic() - self.t0
        ran = self.done - self.start_done
        rate = ran / elapsed if elapsed > 0 and ran else 0.0
        eta = clock(self.left / rate) if rate > 0 else "-:--:--"
        fill = int(WIDTH * self.done / self.total) if self.total else WIDTH
        return (f"[{'#' * fill}{'.' * (WIDTH - fill)}] {self.done}/{self.total} runs  "
                f"{rate:.1f} runs/s  ETA {eta}  elapsed {clock(elapsed)}")

    def _draw(self) -> None:
        if self.enabled:
            self.stream.write("\r" + self.line())
            self.stream.flush()

    def advance(self, n: int) -> None:
        self.done += n
        self._draw()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
            self.enabled = False
