"""Follow a growing canonical CSV log like ``tail -F`` (``detect-faults --follow``, docs/cli.md).

``follow_lines`` yields the complete lines of a file as they are written: at the end of a regular
file it polls (``POLL_S``) until more arrives, holds back a last line until its newline is
written, and notices when the file at the path is truncated or replaced, then reads the new file
from its start. Stdin and other pipes end at their end. ``follow_rows`` parses those lines: the
header (a time column and ``JOINT/dq``, ``JOINT/tau_cmd``, ``JOINT/tau_s`` per joint), then one
``Row`` per line, or a ``BadRow`` saying what is wrong with it.
"""

from __future__ import annotations

import math
import os
import select
import stat
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import IO

import numpy as np

from ..errors import BadInput
from ..log import MAX_MAGNITUDE

POLL_S = 0.05  # sleep at the end of a followed file
CHUNK = 1 << 16
MAX_LINE = 1 << 20  # bytes without a newline before the input is refused
TIME_COLUMNS = ("time", "t", "__time")
SIGNALS = ("dq", "tau_cmd", "tau_s")


@dataclass(frozen=True)
class Reopened:
    """The file at the path was truncated or replaced; what follows is the new file from its start."""

    reason: str  # "truncated" | "replaced"


@dataclass(frozen=True)
class Header:
    """A header line: the joints of the rows that follow."""

    joints: tuple[str, ...]


@dataclass(frozen=True)
class Row:
    """One sample: time (s) and per joint (in ``Header.joints`` order) q̇, τ_cmd, τ_s."""

    line: int
    t: float
    dq: np.ndarray
    tau_cmd: np.ndarray
    tau_s: np.ndarray


@dataclass(frozen=True)
class BadRow:
    """A line that is not a usable sample; ``message`` names the file and line."""

    line: int
    message: str


class _Input:
    """A file or stdin read in chunks; only a regular file named by its path is followed."""

    def __init__(self, source: str):
        self.source = source
        self.follow = False
        self.file: IO[bytes] = sys.stdin.buffer
        self.fd: int | None = None
        if source != "-":
            self._open()
            return
        try:
            self.fd = self.file.fileno()
        except (OSError, ValueError):  # a stdin without a descriptor (tests, embedding): blocking reads
            pass

    def _open(self) -> None:
        try:
            self.file = open(self.source, "rb", buffering=0)
        except OSError as err:
            raise BadInput(f"{self.source}: cannot read the log: {err.strerror}") from None
        self.fd = self.file.fileno()
        self.follow = stat.S_ISREG(os.fstat(self.fd).st_mode)

    def read(self, wait: float) -> bytes | None:
        """The next bytes; b"" at the end of a pipe, None when nothing came within ``wait`` s."""
        if self.fd is None:
            return self.file.read1(CHUNK)  # type: ignore[attr-defined]
        if not self.follow and not select.select([self.fd], [], [], wait)[0]:
            return None
        data = os.read(self.fd, CHUNK)
        if data or not self.follow:
            return data
        time.sleep(wait)
        return None

    def reopened(self) -> Reopened | None:
        """If the path now names a shorter or another file: open that one and say why."""
        if not self.follow:
            return None
        try:
            now = os.stat(self.source)
        except FileNotFoundError:  # moved away, the new one not made yet: keep reading the old
            return None
        was = os.fstat(self.file.fileno())
        if (now.st_dev, now.st_ino) != (was.st_dev, was.st_ino):
            reason = "replaced"
        elif now.st_size < self.file.tell():
            reason = "truncated"
        else:
            return None
        self.close()
        self._open()
        return Reopened(reason)

    def close(self) -> None:
        if self.source != "-":
            self.file.close()


def follow_lines(source: str, *, idle_timeout: float | None = None,
                 poll_s: float = POLL_S) -> Iterator[tuple[int, str] | Reopened]:
    """The lines of a log as they are written, like ``tail -F``.

    Parameters
    ----------
    source : str
        A file path, or ``-`` for stdin. A regular file is followed as it grows; stdin and other
        pipes end at their end.
    idle_timeout : float, optional
        End after this many seconds without a new line (default: never).
    poll_s : float
        How long to wait before looking again at the end of the input.

    Yields
    ------
    (int, str) or Reopened
        ``(line_number, text)`` of each complete line (without the newline; an unterminated last
        line once the input ends), or ``Reopened`` when the file at the path was truncated or
        replaced; line numbers then start again at 1.

    Raises
    ------
    BadInput
        The file cannot be opened, or a line is longer than ``MAX_LINE`` bytes.
    """
    stream = _Input(source)
    pending = b""
    lineno = 0
    last = time.monotonic()
    try:
        while True:
            chunk = stream.read(poll_s)
            if chunk is None:
                if idle_timeout is not None and time.monotonic() - last >= idle_timeout:
                    break
                moved = stream.reopened()
                if moved is not None:
                    pending, lineno = b"", 0
                    yield moved
                continue
            if not chunk:
                break
            *lines, pending = (pending + chunk).split(b"\n")
            if lines:
                last = time.monotonic()
            for line in lines:
                lineno += 1
                yield lineno, line.decode(errors="replace")
            if len(pending) > MAX_LINE:
                raise BadInput(f"{source}: line {lineno + 1}: more than {MAX_LINE} bytes without a newline")
        if pending:
            yield lineno + 1, pending.decode(errors="replace")
    finally:
        stream.close()


class _Layout:
    """Where a header puts the time and each joint's signals."""

    def __init__(self, cells: list[str], source: str, line: int):
        where = f"{source}: line {line}"
        seen = set()
        for c in cells:
            if c in seen:
                raise BadInput(f"{where}: column {c} appears twice in the header")
            seen.add(c)
        time_col = next((c for c in TIME_COLUMNS if c in seen), None)
        self.joints = tuple(c[: -len("/tau_cmd")] for c in cells if c.endswith("/tau_cmd"))
        if time_col is None or not self.joints:
            raise BadInput(f"{where}: expected a header with a time column ({', '.join(TIME_COLUMNS)}) and "
                           f"JOINT/dq, JOINT/tau_cmd, JOINT/tau_s columns, found {cells[:8]}")
        wanted = [time_col] + [f"{j}/{s}" for s in SIGNALS for j in self.joints]
        missing = [c for c in wanted if c not in seen]
        if missing:
            raise BadInput(f"{where}: no column {', '.join(missing)} in the header")
        self.source = source
        self.names = cells
        self.columns = [cells.index(c) for c in wanted]
        self.bounds = [math.inf] + [MAX_MAGNITUDE[s] for s in SIGNALS for _ in self.joints]

    def row(self, text: str, line: int) -> Row | BadRow:
        cells = text.split(",")
        where = f"{self.source}: line {line}"
        if len(cells) != len(self.names):
            return BadRow(line, f"{where}: expected {len(self.names)} cells as in the header, found {len(cells)}")
        values = np.empty(len(self.columns))
        for k, i in enumerate(self.columns):
            try:
                values[k] = float(cells[i])
            except ValueError:
                return BadRow(line, f"{where}: column {self.names[i]}: expected a number, found {cells[i][:40]!r}")
            if not math.isfinite(values[k]):
                return BadRow(line, f"{where}: column {self.names[i]}: non-finite value {cells[i]!r}")
            if abs(values[k]) > self.bounds[k]:
                return BadRow(line, f"{where}: column {self.names[i]}: {cells[i]} is beyond the physical bound "
                                    f"{self.bounds[k]:g} of a log's values")
        sig = values[1:].reshape(len(SIGNALS), len(self.joints))
        return Row(line, float(values[0]), sig[0], sig[1], sig[2])


def follow_rows(source: str, *, idle_timeout: float | None = None,
                poll_s: float = POLL_S) -> Iterator[Header | Row | BadRow | Reopened]:
    """The samples of a canonical CSV log as they are written (``follow_lines``).

    Blank lines and ``#`` comments (the ``# mrrtool`` line) are skipped; the first other line is
    the header, again after a ``Reopened``. A row whose time does not increase is a ``BadRow``.

    Parameters
    ----------
    source, idle_timeout, poll_s
        As in ``follow_lines``.

    Yields
    ------
    Header, Row, BadRow or Reopened

    Raises
    ------
    BadInput
        The header lacks a time column or a joint signal, or names a column twice.
    """
    layout: _Layout | None = None
    t_prev = -math.inf
    for item in follow_lines(source, idle_timeout=idle_timeout, poll_s=poll_s):
        if isinstance(item, Reopened):
            layout, t_prev = None, -math.inf
            yield item
            continue
        line, text = item
        text = text.strip()
        if not text or text.startswith("#"):
            continue
        if layout is None:
            layout = _Layout(text.split(","), source, line)
            yield Header(layout.joints)
            continue
        row = layout.row(text, line)
        if isinstance(row, Row):
            if not row.t > t_prev:
                row = BadRow(line, f"{source}: line {line}: time {row.t:g} s does not increase "
                                   f"(previous row {t_prev:g} s)")
            else:
                t_prev = row.t
        yield row
