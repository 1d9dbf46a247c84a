"""Follow a growing canonical CSV log like ``tail -F`` (``detect-faults --follow``, docs/cli.md).

``follow_lines`` yields the complete lines of a file as they are written: at the end of a regular
file it polls (``POLL_S``) until more arrives, holds back a last line until its newline is
written, and notices when the path names a new recording (truncated, replaced, or rewritten past
the read offset: ``growing.GrowingFile``), then reads the new file from its start. A gzip file is
decompressed as it grows. Stdin and other pipes end at their end. ``follow_rows`` parses those lines: the
header (a time column and ``JOINT/dq``, ``JOINT/tau_cmd``, ``JOINT/tau_s`` per joint), then one
``Row`` per line, or a ``BadRow`` saying what is wrong with it.
"""

from __future__ import annotations

import math
import os
import select
import sys
import time
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from typing import IO, Any

import numpy as np

from ..errors import BadInput
from ..log import MAX_MAGNITUDE
from .growing import GrowingFile

POLL_S = 0.05  # sleep at the end of a followed file
CHUNK = 1 << 16
MAX_LINE = 1 << 20  # bytes without a newline before the input is refused
TIME_COLUMNS = ("time", "t", "__time")
SIGNALS = ("dq", "tau_cmd", "tau_s")
GZIP_MAGIC = b"\x1f\x8b"


@dataclass(frozen=True)
class Reopened:
    """The source starts again: a new recording at the path (``truncated``, ``replaced``,
    ``rewritten``), or a reconnection to a live server (``message`` says so); what follows is read
    from its start."""

    reason: str
    message: str = ""


@dataclass(frozen=True)
class Status:
    """Something the user should know about the source (a lost connection)."""

    message: str


@dataclass(frozen=True)
class Idle:
    """Nothing new arrived within one poll (the caller decides when a silence is long enough to stop)."""


IDLE = Idle()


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
class Rows:
    """Consecutive samples that arrived together: ``t`` (n,), per joint ``dq``, ``tau_cmd``,
    ``tau_s`` (n, J); ``lines`` their line or message numbers."""

    lines: np.ndarray
    t: np.ndarray
    dq: np.ndarray
    tau_cmd: np.ndarray
    tau_s: np.ndarray


@dataclass(frozen=True)
class BadRow:
    """A line that is not a usable sample; ``message`` names the file and line."""

    line: int
    message: str


class _Input:
    """A file or stdin read in chunks; a regular file named by its path is followed
    (``growing.GrowingFile``), a gzip-compressed one decompressed as it grows."""

    def __init__(self, source: str):
        self.source = source
        self.follow = False
        self.file: GrowingFile | None = None
        self.stdin: IO[bytes] = sys.stdin.buffer
        self.fd: int | None = None
        self.gzip: Any = None
        if source != "-":
            self.file = GrowingFile(source)
            self.follow = self.file.regular
            self.fd = self.file.fd
            return
        try:
            self.fd = self.stdin.fileno()
        except (OSError, ValueError):  # a stdin without a descriptor (tests, embedding): blocking reads
            pass

    def read(self, wait: float) -> bytes | None:
        """The next bytes; b"" at the end of a pipe, None when nothing came within ``wait`` s."""
        if self.file is None and self.fd is None:
            return self.stdin.read1(CHUNK)  # type: ignore[attr-defined]
        if self.gzip is not None and self.gzip.unconsumed_tail:
            return self._inflate(b"")
        if not self.follow and self.fd is not None and not select.select([self.fd], [], [], wait)[0]:
            return None
        data = self.file.read(CHUNK) if self.file is not None else os.read(self.fd, CHUNK)  # type: ignore[arg-type]
        if self.file is not None and self.file.offset <= len(data) and data[:2] == GZIP_MAGIC and self.gzip is None:
            self.gzip = zlib.decompressobj(wbits=31)
        if data and self.gzip is not None:
            return self._inflate(data)
        if data or not self.follow:
            return data
        time.sleep(wait)
        return None

    def _inflate(self, data: bytes) -> bytes | None:
        """Decompressed bytes of a growing gzip file, a chunk at a time (so a bomb is never held whole)."""
        try:
            out = self.gzip.decompress(self.gzip.unconsumed_tail + data, CHUNK)
        except zlib.error as err:
            raise BadInput(f"{self.source}: cannot decompress the gzip stream: {err}") from None
        return out or None

    def reopened(self) -> Reopened | None:
        """If the path now names a new recording: read it from its start and say why."""
        if self.file is None:
            return None
        reason = self.file.renewed()
        if reason is None:
            return None
        self.fd = self.file.fd
        self.gzip = None
        return Reopened(reason)

    def close(self) -> None:
        if self.file is not None:
            self.file.close()


def follow_lines(source: str, *, poll_s: float = POLL_S) -> Iterator[tuple[int, str] | Reopened | Idle]:
    """The lines of a log as they are written, like ``tail -F``.

    Parameters
    ----------
    source : str
        A file path, or ``-`` for stdin. A regular file is followed as it grows (a gzip-compressed
        one is decompressed as it grows); stdin and other pipes end at their end.
    poll_s : float
        How long to wait before looking again at the end of the input.

    Yields
    ------
    (int, str), Reopened or Idle
        ``(line_number, text)`` of each complete line (without the newline; an unterminated last
        line once the input ends); ``Reopened`` when the path names a new recording (checked on
        every read, so a reader that lags behind notices too: ``growing.GrowingFile``), line numbers
        then start again at 1; ``IDLE`` after each poll that brought nothing.

    Raises
    ------
    BadInput
        The file cannot be opened or decompressed, or a line is longer than ``MAX_LINE`` bytes.
    """
    for item in _line_batches(source, poll_s):
        if isinstance(item, list):
            yield from item
        else:
            yield item


def _line_batches(source: str, poll_s: float) -> Iterator[list[tuple[int, str]] | Reopened | Idle]:
    """``follow_lines``, the lines of each read together."""
    stream = _Input(source)
    pending = b""
    lineno = 0
    try:
        while True:
            chunk = stream.read(poll_s)
            moved = stream.reopened()  # after the read: the bytes just read may be the new file's
            if moved is not None:
                pending, lineno = b"", 0
                yield moved
                continue
            if chunk is None:
                yield IDLE
                continue
            if not chunk:
                break
            *lines, pending = (pending + chunk).split(b"\n")
            if lines:
                yield [(lineno + 1 + i, line.decode(errors="replace")) for i, line in enumerate(lines)]
                lineno += len(lines)
            if len(pending) > MAX_LINE:
                raise BadInput(f"{source}: line {lineno + 1}: more than {MAX_LINE} bytes without a newline")
        if pending:
            yield [(lineno + 1, pending.decode(errors="replace"))]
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

    def block(self, lines: list[tuple[int, str]], t_prev: float) -> Rows | None:
        """All ``lines`` as one ``Rows`` when every one is a good sample after ``t_prev``, else None."""
        try:
            cells = np.array([text.split(",") for _, text in lines], dtype=np.float64)
        except ValueError:  # a cell that is no number, or a line with another cell count
            return None
        if cells.ndim != 2 or cells.shape[1] != len(self.names):
            return None
        values = cells[:, self.columns]
        t = values[:, 0]
        if not (np.isfinite(values).all() and (np.abs(values) <= self.bounds).all() and t[0] > t_prev
                and (np.diff(t) > 0).all()):
            return None
        J = len(self.joints)
        sig = values[:, 1:]
        return Rows(np.array([line for line, _ in lines]), t, sig[:, :J], sig[:, J : 2 * J], sig[:, 2 * J :])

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


def follow_rows(source: str, *, poll_s: float = POLL_S) -> Iterator[Header | Rows | Row | BadRow | Reopened | Idle]:
    """The samples of a canonical CSV log as they are written (``follow_lines``).

    Blank lines and ``#`` comments (the ``# mrrtool`` line) are skipped; the first other line is
    the header, again after a ``Reopened``. A row whose time does not increase is a ``BadRow``.
    The lines of one read are parsed together into one ``Rows`` block when they are all good;
    otherwise each line is a ``Row`` or a ``BadRow``.

    Parameters
    ----------
    source, poll_s
        As in ``follow_lines``.

    Yields
    ------
    Header, Rows, Row, BadRow, Reopened or Idle

    Raises
    ------
    BadInput
        The header lacks a time column or a joint signal, or names a column twice.
    """
    layout: _Layout | None = None
    t_prev = -math.inf
    for item in _line_batches(source, poll_s):
        if not isinstance(item, list):
            if isinstance(item, Reopened):
                layout, t_prev = None, -math.inf
            yield item
            continue
        lines = [(line, text.strip()) for line, text in item]
        lines = [(line, text) for line, text in lines if text and not text.startswith("#")]
        if layout is None and lines:
            line, text = lines.pop(0)
            layout = _Layout(text.split(","), source, line)
            yield Header(layout.joints)
        if layout is None or not lines:
            continue
        block = layout.block(lines, t_prev)
        if block is not None:
            t_prev = float(block.t[-1])
            yield block
            continue
        for line, text in lines:
            row = layout.row(text, line)
            if isinstance(row, Row):
                if not row.t > t_prev:
                    row = BadRow(line, f"{source}: line {line}: time {row.t:g} s does not increase "
                                       f"(previous row {t_prev:g} s)")
                else:
                    t_prev = row.t
            yield row
