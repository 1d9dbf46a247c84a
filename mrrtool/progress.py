"""The one progress display of the command line: a bar on a terminal, a plain line now and then in CI.

Library code never prints; readers, ``run_batch`` and the detector study accept an optional
``progress(done, total)`` callback, and the commands pass ``progress_bar(label)``: on a terminal
(stderr a TTY) click's progress bar; otherwise (CI logs, files) a plain line
``mrrtool: LABEL: DONE/TOTAL (P %), S s`` at most every ``PLAIN_INTERVAL_S`` seconds and at the
end; ``None`` (no display, no cost) with ``--quiet``.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

#: seconds between the plain progress lines when stderr is not a terminal
PLAIN_INTERVAL_S = 30.0


class ProgressBar:
    """``bar(done, total)`` updates the display; ``close()`` ends it (also as a context manager)."""

    def __init__(self, label: str, stream: TextIO, tty: bool, interval: float = PLAIN_INTERVAL_S) -> None:
        self.label, self.stream, self.tty, self.interval = label, stream, tty, interval
        self.start = time.monotonic()
        self.last = self.start
        self.shown = 0
        self.bar: Any = None
        self.final: tuple[int, int] | None = None
        self.printed: tuple[int, int] | None = None

    def __call__(self, done: int, total: int) -> None:
        if self.tty:
            import click

            if self.bar is None:
                self.bar = click.progressbar(length=max(total, 1), label=self.label, file=self.stream,
                                             show_pos=True, show_eta=True)
                self.bar.__enter__()
            self.bar.length = max(total, 1)
            self.bar.update(done - self.shown)
            self.shown = done
            return
        now = time.monotonic()
        self.final = (done, total)
        if now - self.last >= self.interval:
            self._line(done, total, now)

    def _line(self, done: int, total: int, now: float) -> None:
        self.last, self.printed = now, (done, total)
        share = f" ({100.0 * done / total:.0f} %)" if total else ""
        self.stream.write(f"mrrtool: {self.label}: {done}/{total}{share}, {now - self.start:.0f} s\n")
        self.stream.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
            self.bar = None
        elif self.final not in (None, self.printed) and time.monotonic() - self.start >= self.interval:
            self._line(*self.final, time.monotonic())  # where a long task ended, in the CI log
        self.final = None

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def progress_bar(label: str, stream: TextIO | None = None, quiet: bool = False) -> ProgressBar | None:
    """A ProgressBar on ``stream`` (default stderr): a bar on a terminal, plain lines elsewhere;
    None when ``quiet``."""
    if quiet:
        return None
    stream = sys.stderr if stream is None else stream
    try:
        tty = stream.isatty()
    except (AttributeError, ValueError):
        tty = False
    return ProgressBar(label, stream, tty)
