"""A progress bar on stderr for long reads, drawn only when stderr is a terminal.

Library code never prints; readers accept an optional ``progress(done, total)`` callback and the
CLI passes ``progress_bar(...)``, which is ``None`` (no bar, no cost) unless stderr is a TTY.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """``bar(done, total)`` redraws at most every ``interval`` s; ``close()`` ends the line."""

    def __init__(self, label: str, stream: TextIO, width: int = 30, interval: float = 0.2) -> None:
        self.label, self.stream, self.width, self.interval = label, stream, width, interval
        self.start = time.monotonic()
        self.last = -1.0
        self.drawn = False

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if now - self.last < self.interval and done < total:
            return
        self.last = now
        frac = min(done / total, 1.0) if total else 0.0
        fill = int(round(frac * self.width))
        rate = done / max(now - self.start, 1e-9)
        self.stream.write(f"\r{self.label} [{'#' * fill}{'.' * (self.width - fill)}] "
                          f"{frac * 100:5.1f}% {done}/{total} ({rate / 1e3:.0f} k/s)")
        self.stream.flush()
        self.drawn = True

    def close(self) -> None:
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()
            self.drawn = False

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def progress_bar(label: str, stream: TextIO | None = None) -> ProgressBar | None:
    """A ProgressBar on ``stream`` (default stderr) if it is a terminal, else None."""
    stream = sys.stderr if stream is None else stream
    try:
        tty = stream.isatty()
    except (AttributeError, ValueError):
        tty = False
    return ProgressBar(label, stream) if tty else None
