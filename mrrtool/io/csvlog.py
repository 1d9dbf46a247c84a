"""CSV logs: our canonical wide form (read and write) and the layouts users already have.

Canonical form: the header ``time,j1/q,j1/dq,...,base/x,...,wrist/fx,...,truth/<name>`` on the
first line (so pandas, PlotJuggler and spreadsheets open it with default settings) and one row per
sample; ``time`` is seconds from ``t0_ns``. The rest — absolute start ``t0_ns``, scalar ground
truth, recorded metadata — is in a JSON sidecar beside it, ``NAME.csv.json`` (``NAME.csv.gz.json``
for a gzip file; ``sidecar_path``), which also lists the columns it describes and records the
size and sha256 of the CSV's bytes (``csv_bytes``, ``csv_sha256``, taken while writing). A sidecar
that does not describe the CSV beside it (other columns, or another size or hash: another run
wrote one of the two, or the CSV was edited) is not used, with one warning (``meta["skipped"]``);
older sidecars without the hash are checked by their columns only. Files of the older layout,
with that JSON on a first line ``# mrrtool {json}``, still read. Floats are written with Python's
shortest round-trip repr, so a CSV round trip (with its sidecar) is exact.

``.csv.gz`` (gzip) files are read and written transparently (and gzip data on stdin is read).

Also read:
- PlotJuggler exports: time column ``__time`` or ``time`` (absolute seconds), series named
  ``<topic>/<joint>/<field>`` (``/joint_states/j1/position``), empty cells where a series has no
  sample — each series keeps its own sample times and is aligned afterwards;
- ``rostopic echo -p``: ``%time`` (ns), ``field.header.stamp``, ``field.name0..``,
  ``field.position0..``, ``field.velocity0..``, ``field.effort0..`` — read as a JointState topic;
- any other CSV with a time column (``t``, ``time``, ``timestamp``, ``__time``; seconds) ("plain"):
  its columns are listed, and ``topics={"JOINT:SIGNAL": COLUMN}``, a robot's ``[columns]`` table or
  column patterns (``actual_q_{i}:q``) map them onto named joints (``topics={SIGNAL: COLUMN}``:
  joint ``j1``; see ``columns.py``). UR's RTDE ``record.py`` output is such a file.

Delimiters: comma, tab, semicolon or space, told by the header line (``sniff_delimiter``: the
one found outside quotes; of several, the first of comma, tab, semicolon, space that splits the
first row into as many fields), so sniffing costs a look at the header and the buffered start of
the first row; the rows must use the same one. A UTF-8 byte-order mark before the first line is skipped.

Refused as bad input, naming the file and the line, row or column: damaged gzip data (deflate
stream, CRC, length), any line longer than ``MAX_LINE_BYTES`` (1 MiB: the JSON header, the column
names or a row; also the sidecar), JSON metadata (line or sidecar) nested deeper than
``MAX_HEADER_DEPTH`` or of the wrong types, a sidecar naming a robot at its top level (a recorded
robot is ``meta.robot``), a byte that is not UTF-8 (line and byte named), a carriage return that
ends no line, duplicate column names, more than one time column, an empty or non-finite time, a
text cell in a column that is read as numbers, a row with more fields than the header.

Reading: one sequential pass over the file's bytes (hashed on the way: ``digests.HashingFile``,
so a result's input sha256 costs no second read), decompressed on the fly (ISA-L's inflate,
``isal.igzip``: 2-3× zlib's speed). A canonical file
whose every cell is a number, plain or gzip, is parsed in steps of whole lines by two threads
(``csv_blocks``: exact floats, straight into one array per signal) while this one reads,
decompresses and hashes: by the compiled parser (``csv_kernel``: plain numbers only) once numba
runs in the process or from ``KERNEL_BYTES`` of text (below, numba's start-up would cost more
than it saves), else, or when it refuses a cell, by pandas' C parser; any other file, or one
with a cell neither takes, goes the general path, rows parsed ``CHUNK_ROWS`` at a time. Either way memory follows the resulting
arrays, not the (decompressed) text. pandas reads a column of integer-looking cells as integers,
so ``-0`` (``%.17g``'s -0.0) would read as +0: such a column with a zero is read again as floats
(the general path does so only when the text has a ``-0`` cell).
"""

from __future__ import annotations

import codecs
import contextlib
import csv
import functools
import gzip
import io
import json
import os
import re
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from isal import igzip

from ..digests import HashingFile, HashingWriter
from ..errors import BadInput
from ..log import BASE_FIELDS, JOINT_SIGNALS, SERIES_GROUPS, WRENCH_FIELDS, JointLog
from ..output import json_default
from .align import READER_KEYS, RawLog, Stream
from .columns import ColumnPattern, JointColumns, expand_patterns, merge_columns, plain_columns
from .csv_blocks import (
    GZIP_ERRORS,
    MAX_LINE_BYTES,
    PARSE_THREADS,
    READ_BYTES,
    Retry,
    compiled_code_runs,
    float_options,
    line_steps,
    parse_rows,
)
from .detect import GZIP_MAGIC
from .errors import TopicNotFound
from .topics import DEFAULT_TOPICS, Source

if TYPE_CHECKING:
    import pandas as pd

HEADER_TAG = "# mrrtool "
WRITE_BLOCK_ROWS = 100_000  # rows formatted per write (repr: shortest exact float text)
TIME_COLUMNS = ("time", "__time", "%time", "t", "timestamp")  # seconds; ``%time`` (rostopic) nanoseconds
DELIMITERS = {",": "commas", "\t": "tabs", ";": "semicolons", " ": "spaces"}  # in the order sniffed
BOM = b"\xef\xbb\xbf"  # a UTF-8 byte-order mark, skipped before the first line
_QUOTED = re.compile(r'"[^"]*"')
MAX_HEADER_DEPTH = 32  # nesting of the ``# mrrtool`` JSON header
CHUNK_ROWS = 1 << 16  # rows parsed at a time by the general reader
KERNEL_BYTES = 256 << 20  # text from which a canonical CSV is tried with the compiled parser first (csv_kernel)
_EXTRA = "\x00extra"  # the sentinel column of _Table.read
NAME_COLUMN = re.compile(r"field\.name\d+")
GROUPS = {"base": ("base", BASE_FIELDS), "wrench": ("wrist", WRENCH_FIELDS)}


def read_csv(path: str | Path, mapping: dict[str, Source], named: JointColumns | None = None,
             robot_joints: tuple[str, ...] | None = None, data: bytes | None = None,
             patterns: tuple[ColumnPattern, ...] = ()) -> RawLog:
    """Read a CSV log (any layout in the module docstring) into streams; a plain CSV's columns
    are mapped by ``mapping``, the ``named`` joints' columns and the column ``patterns``
    (``columns.expand_patterns``; ``named`` wins per joint and signal), onto ``robot_joints`` if
    given; ``data``: the bytes of ``-`` (stdin) when the caller has read them already."""
    source = str(path)
    raw = (sys.stdin.buffer.read() if data is None else data) if source == "-" else None
    with _open_lines(raw, source) as opened:
        head = _read_head(opened.lines, source, sidecar=raw is None)
        columns, sep = head.columns, head.sep
        fast = columns[0] == "time" and all(_canonical(c) for c in columns[1:])
        parses: list[Callable[..., _Table | Retry | None]] = [_Table.of_float_csv, _Table.of_rows] if fast else [
            _Table.of_rows]
        if fast and (compiled_code_runs() or (opened.text_size or 0) >= KERNEL_BYTES):
            parses.insert(0, functools.partial(_Table.of_float_csv, kernel=True))
        table, digest = parses[0](opened, head), opened.digest()
    while not isinstance(table, _Table):
        if isinstance(table, Retry):  # blank lines, or integer-looking columns with a zero (-0 read as +0)
            how = table
        else:  # a cell the block parse does not take (text, empty, a short row): the general path
            parses, how = parses[1:], Retry()
        with _reopened(raw, source, head) as opened:
            table, digest = parses[0](opened, head, how), opened.digest()
    if table.n_rows == 0:
        raise BadInput(f"{source}: CSV has a header but no rows")
    times_found = [c for c in TIME_COLUMNS if c in columns]
    if not times_found:
        raise BadInput(
            f"{source}: no time column; expected one of {', '.join(TIME_COLUMNS)}, found {columns[:8]} "
            f"(columns separated by {DELIMITERS[sep]}, as the header line is)"
        )
    if len(times_found) > 1:
        raise BadInput(f"{source}: more than one time column ({', '.join(times_found)}); expected exactly one")
    time_col = times_found[0]
    present = [c for c in columns if c != time_col]
    meta: dict[str, Any] = {"source": source, "topics_present": present,
            "topics": [{"topic": c, "type": "csv column", "count": table.counts[c]} for c in present]}
    header_meta, stale = head.meta, _stale_sidecar(head, source, digest)
    if stale:
        header_meta, meta["skipped"] = {}, [stale]
    if sep != ",":
        meta["reader_notes"] = [f"columns separated by {DELIMITERS[sep]} (told by the header line)"]
    if time_col == "%time":
        return _read_rostopic(table, source, meta, mapping)
    times = _seconds(table, time_col)
    if any(c.startswith("/") for c in columns):
        layout, t0_ns = "plotjuggler-csv", int(round(np.nanmin(times) * 1e9))
        t = times - np.nanmin(times)
        streams = _plotjuggler_streams(table, t, mapping)
    elif any(_canonical(c) for c in columns):
        layout, t0_ns, t = "csv", int(header_meta.get("t0_ns", 0)), times
        streams = _canonical_streams(table, t, source)
    else:
        layout, t0_ns, t = "plain-csv", 0, times - times[0]
        matched = expand_patterns(patterns, present, robot_joints, source)
        joint_columns = plain_columns(merge_columns(matched, named or {}), mapping, robot_joints, source)
        streams = _plain_streams(table, t, joint_columns, present, source)
        if joint_columns:
            meta["joint_columns"] = joint_columns
    recorded = header_meta.get("meta", {})
    meta = {**recorded, **meta, "format": layout}
    return RawLog(streams, meta, t0_ns=t0_ns, truth_values=header_meta.get("truth", {}))


@dataclass(frozen=True)
class _Head:
    """What the lines before the rows say: the columns, their delimiter, the metadata (of the
    ``# mrrtool`` line or the sidecar, ``{}`` without), the file line of the first row and the
    number of lines before it."""

    columns: list[str]
    sep: str
    meta: dict
    first_row: int
    lines: int
    from_sidecar: bool
    source: str


def _read_head(fh: io.BufferedReader, source: str, sidecar: bool) -> _Head:
    """Read the header lines of ``fh`` (a byte-order mark skipped), and the sidecar if ``sidecar``."""
    first = fh.readline()
    header_meta: dict = {}
    first = first[len(BOM):] if first.startswith(BOM) else first
    commented = first.startswith(HEADER_TAG.encode())
    if commented:
        header_meta = _parse_header(first[len(HEADER_TAG):], f"{source}: line 1")
        first = fh.readline()
    if not first.strip() and not header_meta:
        raise BadInput(f"{source}: empty file; expected a CSV header line and rows")
    sep = sniff_delimiter(first, _first_row(fh))
    row = 2 if commented else 1
    columns = _header_columns(first, source, row=row, sep=sep)
    if not commented and sidecar:
        header_meta = read_sidecar(source)
    return _Head(columns, sep, header_meta, row + 1, row, bool(header_meta) and not commented, source)


def sidecar_path(path: str | Path) -> Path:
    """The metadata sidecar of a CSV log: ``run.csv`` → ``run.csv.json``, ``run.csv.gz`` → ``run.csv.gz.json``."""
    p = Path(path)
    return p.with_name(p.name + ".json")


def read_sidecar(source: str) -> dict:
    """The sidecar of the CSV ``source`` (``{}`` if there is none), its types checked (whether it
    describes the CSV is ``_stale_sidecar``'s to tell, once the CSV is read)."""
    side = sidecar_path(source)
    try:
        with open(side, "rb") as fh:
            text = fh.read(MAX_LINE_BYTES + 1)
    except FileNotFoundError:
        return {}
    except OSError as err:
        raise BadInput(f"{side}: cannot read the metadata of {source}: {err.strerror or err}") from None
    if len(text) > MAX_LINE_BYTES:
        raise BadInput(f"{side}: metadata sidecar larger than {MAX_LINE_BYTES} bytes")
    return _parse_header(text, str(side))


def _stale_sidecar(head: _Head, source: str, digest: tuple[int, str] | None) -> str | None:
    """The warning for a sidecar that does not describe the CSV as read (written by another run,
    or the CSV changed since), else None: its columns differ, or the size and sha256 of the CSV
    it records are not those of the bytes read (``digest``). A sidecar without them (written
    before they were recorded) is checked by its columns only."""
    side, why = head.meta, None
    if not head.from_sidecar:
        return None
    described = side.get("columns")
    if described is not None and described != head.columns:
        why = f"it lists the columns {described[:6]}..., the CSV has {head.columns[:6]}..."
    elif "csv_sha256" in side and digest is not None:
        size, sha = digest
        if (side.get("csv_bytes"), side["csv_sha256"]) != (size, sha):
            why = f"it records {side.get('csv_bytes')} bytes, sha256 {str(side['csv_sha256'])[:12]}..., " \
                  f"the CSV has {size} bytes, sha256 {sha[:12]}..."
    if why is None:
        return None
    return f"the metadata in {sidecar_path(source)} does not describe {source} (written by another run?); " \
           f"not used ({why})"


def _parse_header(text: bytes, where: str) -> dict:
    """The JSON metadata (a ``# mrrtool`` line after the tag, or a sidecar), checked (``_check_header``)."""
    try:
        header = json.loads(text.decode("utf-8", errors="replace"))
    except json.JSONDecodeError as err:
        raise BadInput(f"{where}: bad mrrtool header JSON: {err.msg}") from None
    except RecursionError:
        header = None  # nested deeper than Python's stack: reported as too deep below
    if header is None or _depth(header) > MAX_HEADER_DEPTH:
        raise BadInput(f"{where}: mrrtool header nested deeper than {MAX_HEADER_DEPTH} levels")
    _check_header(header, where)
    return header


def _depth(value: object) -> int:
    """Nesting depth of a JSON value (a scalar is 0), without recursion."""
    depth, level = 0, [value]
    while level:
        level = [v for x in level if isinstance(x, (dict, list))
                 for v in (x.values() if isinstance(x, dict) else x)]
        depth += 1
    return depth - 1


def sniff_delimiter(header: bytes | str, row: bytes | str = "") -> str:
    r"""The delimiter of a CSV, told by its header line: the one of comma, tab, semicolon and space
    found outside double quotes; when several are, the first in that order that splits ``row``
    (the first data row, or its start) into as many fields as the header, else the first in
    that order; a comma when none is (a file of one column).

    Examples
    --------
    >>> [sniff_delimiter(h) for h in (b"time,q", b"timestamp actual_q_0", "t;q", 't\t"a b"', b"time")]
    [',', ' ', ';', '\t', ',']
    >>> sniff_delimiter("time\tforce, N\tq", "0.0\t1.5\t2.5"), sniff_delimiter("time\tforce, N\tq")
    ('\t', ',')
    """
    found = [d for d in DELIMITERS if d in _unquoted(header)]
    if len(found) > 1 and row:
        cells = _unquoted(row)
        agree = [d for d in found if cells.count(d) == _unquoted(header).count(d)]
        found = agree or found
    return found[0] if found else ","


def _unquoted(line: bytes | str) -> str:
    """A line without its end and its double-quoted parts."""
    text = line.decode("utf-8", errors="replace") if isinstance(line, bytes) else line
    return _QUOTED.sub("", text.rstrip("\r\n"))


def _first_row(fh: io.BufferedReader) -> bytes:
    """The next line of ``fh`` as far as its buffer holds it, without reading it."""
    ahead = fh.peek(1 << 12)
    end = ahead.find(b"\n")
    return ahead if end < 0 else ahead[:end]


def _header_columns(line: bytes, source: str, row: int, sep: str = ",") -> list[str]:
    """The column names of the header row (fields separated by ``sep``); BadInput for an empty
    or duplicate name."""
    text = _utf8(line, source, row).rstrip("\r\n")
    if "\r" in text:
        raise BadInput(f"{source}: line {row}: a carriage return (\\r) inside the header line, at character "
                       f"{text.index(chr(13)) + 1}; expected lines ended by \\n or \\r\\n")
    if not text.strip():
        raise BadInput(f"{source}: line {row}: empty; expected the CSV header (column names)")
    columns = [c or f"Unnamed: {k}" for k, c in enumerate(next(csv.reader([text], delimiter=sep), []))]
    seen: dict[str, int] = {}
    for k, name in enumerate(columns):
        if name in seen:
            raise BadInput(f"{source}: line {row}: duplicate column {name!r} (columns {seen[name] + 1} and {k + 1})")
        seen[name] = k
    return columns


def _utf8(line: bytes, source: str, row: int) -> str:
    """``line`` (line ``row`` of the file) decoded; BadInput naming the line, the byte and its
    position if it is not UTF-8."""
    try:
        return line.decode("utf-8")
    except UnicodeDecodeError as err:
        byte = line[err.start:err.start + 1]
        raise BadInput(f"{source}: line {row}, byte {err.start + 1}: byte 0x{byte.hex()} is not UTF-8 text "
                       "(a Latin-1 file? convert it: iconv -f latin1 -t utf-8)") from None


def _check_header(header: object, where: str) -> None:
    """BadInput unless the metadata has the types ``read_csv`` relies on (``where``: the file and line)."""
    if not isinstance(header, dict):
        raise BadInput(f"{where}: mrrtool header must be a JSON object, found {type(header).__name__}")
    t0 = header.get("t0_ns", 0)
    if isinstance(t0, bool) or not isinstance(t0, (int, float)) or not 0 <= t0 < 2**63:
        raise BadInput(f"{where}: mrrtool header t0_ns must be an integer (ns) in [0, 2^63), found {t0!r}")
    for key in ("truth", "meta"):
        if not isinstance(header.get(key, {}), dict):
            raise BadInput(f"{where}: mrrtool header {key} must be a JSON object")
    columns = header.get("columns")
    if columns is not None and not (isinstance(columns, list) and all(isinstance(c, str) for c in columns)):
        raise BadInput(f"{where}: mrrtool header columns must be a list of column names")
    size, sha = header.get("csv_bytes", 0), header.get("csv_sha256", "0" * 64)
    if isinstance(size, bool) or not isinstance(size, int) or size < 0 or not (
            isinstance(sha, str) and re.fullmatch("[0-9a-f]{64}", sha)):
        raise BadInput(f"{where}: mrrtool header csv_bytes must be a byte count and csv_sha256 a sha256 "
                       f"(64 hex digits), found {size!r} and {sha!r}")
    robot = header.get("robot")
    if robot is not None:
        from ..robot import BUILTIN

        raise BadInput(f"{where}: names robot {robot!r} at the top level, where mrrtool does not read it; a "
                       f"log's robot is recorded as meta.robot, one of the built-ins ({', '.join(BUILTIN)}), "
                       "else the analysis is given that robot's file")
    taken = sorted(set(header.get("meta", {})) & set(READER_KEYS))
    if taken:
        raise BadInput(f"{where}: mrrtool header meta sets {', '.join(taken)}, which the reader "
                       "fills in (never recorded)")


def write_csv(log: JointLog, path: Path, persisted_meta: dict, compress: bool = False,
              sidecar: Path | None = None) -> None:
    """Write ``log`` in the canonical wide form, header first; gzip it with ``compress``.

    The metadata goes to ``sidecar`` (``sidecar_path`` of the final name), written after the
    CSV with the size and sha256 of the CSV's bytes, hashed as they were written (``csv_stamp``),
    so a reader tells a sidecar that does not describe the CSV beside it. Without a sidecar
    (stdout) ``t0_ns``, scalar truth and recorded metadata are not kept.

    The caller writes both to part files and renames the sidecar's first, then the CSV's
    (``io.write_log``): a reader sees the new CSV only once its sidecar is in place, so it never
    reads a new CSV as one without metadata; between the two renames, or when two runs write the
    same name, it may see a CSV with another run's sidecar, which the recorded hash tells apart
    (the sidecar is not used, with a warning) — a wrong pairing is never read as a right one.
    """
    cols = log.columns()
    block = np.column_stack(list(cols.values()))
    with open(path, "wb") as raw:
        out = HashingWriter(raw)
        with _open_text_out(out, compress) as fh:
            fh.write(",".join(cols) + "\n")
            for start in range(0, block.shape[0], WRITE_BLOCK_ROWS):
                rows = block[start:start + WRITE_BLOCK_ROWS].tolist()
                fh.write("\n".join(",".join(map(repr, row)) for row in rows) + "\n")
    if sidecar is not None:
        header = {"format": "mrrtool-csv/2", "columns": list(cols), "t0_ns": log.t0_ns,
                  "truth": log.truth_values, "meta": persisted_meta, **csv_stamp(out.size, out.hexdigest())}
        sidecar.write_text(json.dumps(header, default=json_default, indent=1) + "\n")


def csv_stamp(size: int, sha256: str) -> dict:
    """What a sidecar records of its CSV: ``{"csv_bytes": size, "csv_sha256": sha256}``."""
    return {"csv_bytes": size, "csv_sha256": sha256}


@contextlib.contextmanager
def _open_text_out(raw: HashingWriter, compress: bool):
    """A text stream into ``raw``; gzip without name or time stamp, so equal data give identical files."""
    if not compress:
        with io.TextIOWrapper(io.BufferedWriter(raw, 1 << 20), encoding="utf-8", newline="") as fh:
            yield fh
        return
    with gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as gz:
        with io.TextIOWrapper(gz, encoding="utf-8", newline="") as fh:
            yield fh


def _is_gzip(source: str) -> bool:
    with open(source, "rb") as fh:
        return fh.read(2) == GZIP_MAGIC


@dataclass
class _Opened:
    """A CSV opened for reading: ``lines`` (the text, through ``_LineLimit``, for the header and
    the general path), ``stream`` (the same text, decompressed, for the block parse that reads
    on from where ``lines`` stopped), and the sha256 of the file's bytes as read."""

    lines: io.BufferedReader[Any]
    stream: Any
    compressed: bool
    text_size: int | None  # bytes of text (decompressed), where the file tells
    hashing: HashingFile | None  # None for bytes from stdin

    def digest(self) -> tuple[int, str] | None:
        """``(bytes, sha256)`` of the file once read to its end, else None."""
        return self.hashing.digest() if self.hashing is not None else None


@contextlib.contextmanager
def _reopened(raw: bytes | None, source: str, head: _Head):
    """The CSV opened again (``_open_lines``), its header lines read."""
    with _open_lines(raw, source) as opened:
        for _ in range(head.lines):
            opened.lines.readline()
        yield opened


@contextlib.contextmanager
def _open_lines(raw: bytes | None, source: str):
    """The file (or ``raw`` bytes), decompressed on the fly, as an ``_Opened``; a file that cannot
    be opened is BadInput. The file's bytes are hashed as they are read (``digests.HashingFile``:
    the input's sha256 of a result costs no second read)."""
    try:
        compressed = raw[:2] == GZIP_MAGIC if raw is not None else _is_gzip(source)
        inner = io.BytesIO(raw) if raw is not None else HashingFile(source)
        size = _text_size(raw, source, compressed)
    except FileNotFoundError:
        raise BadInput(f"{source}: no such file") from None
    except OSError as err:
        raise BadInput(f"{source}: cannot read: {err.strerror or err}") from None
    stream = igzip.GzipFile(fileobj=inner, mode="rb") if compressed else inner  # ISA-L: inflates 2-3x faster than zlib
    with inner, stream, io.BufferedReader(_LineLimit(stream, source), 1 << 16) as fh:
        yield _Opened(fh, stream, compressed, size, inner if isinstance(inner, HashingFile) else None)


def _text_size(raw: bytes | None, source: str, compressed: bool) -> int | None:
    """Bytes of text of the file: its size, or a gzip file's recorded size (modulo 2^32, as gzip
    keeps it: a guess for files of 4 GiB and more); None for a file of no size (a pipe)."""
    if raw is None and not os.path.isfile(source):
        return None
    if not compressed:
        return len(raw) if raw is not None else os.path.getsize(source)
    if raw is not None:
        tail = raw[-4:]
    else:
        with open(source, "rb") as fh:
            fh.seek(-min(4, fh.seek(0, os.SEEK_END)), os.SEEK_END)
            tail = fh.read(4)
    return int.from_bytes(tail, "little") if len(tail) == 4 else None


class _LineLimit(io.RawIOBase):
    """The bytes of ``stream``; BadInput for a line longer than ``MAX_LINE_BYTES`` or damaged gzip
    data (bad deflate stream, CRC or length), so neither a decompression bomb without newlines
    nor a damaged file gets further than one line's worth of memory."""

    def __init__(self, stream, source: str) -> None:
        super().__init__()
        self._stream, self._source = stream, source
        self._line_len = 0  # bytes since the last newline
        self._lines = 0  # newlines passed

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:
        view = memoryview(b)[:MAX_LINE_BYTES]
        try:
            n = self._stream.readinto(view)
        except GZIP_ERRORS as err:
            raise BadInput(f"{self._source}: damaged or truncated gzip data: {err}") from None
        data = view[:n].tobytes() if n else b""
        first_nl = data.find(b"\n")
        head = n if first_nl < 0 else first_nl
        if self._line_len + head > MAX_LINE_BYTES:
            raise BadInput(
                f"{self._source}: line {self._lines + 1} is longer than {MAX_LINE_BYTES} bytes "
                "(the limit for one CSV line; a corrupt or decompression-bomb file?)"
            )
        if first_nl < 0:
            self._line_len += n
        else:
            self._lines += data.count(b"\n")
            self._line_len = n - data.rfind(b"\n") - 1
        return n


class _FieldCount(io.RawIOBase):
    """The rows of ``stream``; BadInput for a row with fewer or more fields (``sep``-separated)
    than the header's ``n_fields`` (pandas pads a short row with empty cells, which would shift no value but
    silently invent empty ones), for a byte that is not UTF-8 and for a carriage return that ends
    no line (pandas would split the row there), each naming the line. Blank lines pass (pandas
    skips them); a file with quotes is left to pandas' own rules (a quoted field may hold commas)."""

    def __init__(self, stream, n_fields: int, source: str, first_row: int, sep: str = ",") -> None:
        super().__init__()
        self._stream, self._commas, self._source = stream, n_fields - 1, source
        self._sep = ord(sep)  # the delimiter's byte (all of DELIMITERS are ASCII)
        self._row = first_row  # file line of the line being scanned
        self._carry = 0  # commas of the unfinished line
        self._carry_len = 0  # its bytes
        self._quoted = False
        self._line = first_row  # file line at the start of the next read, quoted files too
        self._decoder = codecs.getincrementaldecoder("utf-8")()
        self._cr_last = False  # the last read ended with a carriage return
        self._carry_len_all = 0  # bytes of the unfinished line, quoted files too
        self.negative_zero = False  # a cell ``-0`` seen (pandas reads it as the integer 0); quoted files: True
        self._tail = np.array([ord("\n")], dtype=np.uint8)  # the last bytes read (at first a line start)

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:
        n = self._stream.readinto(b)
        if not n:
            tail = bytes(self._tail)  # the file ends with a cell -0 and no line end
            self.negative_zero = self.negative_zero or self._quoted or (
                tail[-2:] == b"-0" and len(tail) == 3 and tail[0] in (ord("\n"), self._sep))
            if self._carry_len > 1 and not self._quoted:  # a last line without its newline
                self._check(np.array([self._carry]), np.array([0]))
            try:
                self._decoder.decode(b"", final=True)
            except UnicodeDecodeError:
                raise BadInput(f"{self._source}: line {self._line}: the file ends inside a UTF-8 character") from None
            return 0
        data = np.frombuffer(memoryview(b)[:n], dtype=np.uint8)
        self._check_text(memoryview(b)[:n], data)
        self._quoted = self._quoted or bool((data == ord('"')).any())
        if self._quoted:
            return n
        newlines = np.flatnonzero(data == ord("\n"))
        commas = np.flatnonzero(data == self._sep)
        if not self.negative_zero:
            self._see_negative_zero(data, commas, newlines)
        if not newlines.size:
            self._carry += commas.size
            self._carry_len += n
            return n
        at = np.searchsorted(commas, newlines)  # commas before each newline
        per_line = np.diff(at, prepend=0)
        per_line[0] += self._carry
        lengths = np.diff(newlines, prepend=-1) - 1
        lengths[0] += self._carry_len
        filled = np.flatnonzero(lengths > 1)  # blank lines (or a bare CR) are skipped, as pandas does
        self._check(per_line[filled], filled)
        self._row += newlines.size
        self._carry = int(commas.size - at[-1])
        self._carry_len = n - int(newlines[-1]) - 1
        return n

    def _see_negative_zero(self, data: np.ndarray, commas: np.ndarray, newlines: np.ndarray) -> None:
        """Set ``negative_zero`` if a cell of ``data`` (its ends: ``commas``, ``newlines``) is
        ``-0``: before its end (a carriage return before a line end skipped) ``0``, ``-`` and a
        delimiter or line end."""
        text = np.concatenate([self._tail, data])
        ends = np.concatenate([commas, newlines]) + len(self._tail)
        ends = ends - (text[ends - 1] == ord("\r"))
        ends = ends[ends >= 3]
        cells = ends[(text[ends - 1] == ord("0")) & (text[ends - 2] == ord("-"))]
        self.negative_zero = bool(np.isin(text[cells - 3], (ord("\n"), self._sep)).any())
        self._tail = text[-3:].copy()

    def _check_text(self, chunk: memoryview, data: np.ndarray) -> None:
        """BadInput for a byte of ``chunk`` that is not UTF-8 or a bare carriage return, naming
        its line and its byte in the line; then counts the chunk's lines."""
        newlines = np.flatnonzero(data == ord("\n"))

        def where(k: int) -> str:
            before = int(np.searchsorted(newlines, k))
            start = int(newlines[before - 1]) + 1 if before else -self._carry_len_all
            return f"line {self._line + before}, byte {k - start + 1}"

        if (data >= 0x80).any():
            pending = len(self._decoder.getstate()[0])  # bytes of a character begun in the last read
            try:
                self._decoder.decode(chunk)
            except UnicodeDecodeError as err:
                k = max(err.start - pending, 0)
                raise BadInput(f"{self._source}: {where(k)}: byte 0x{int(data[k]):02x} is not UTF-8 text (a "
                               "Latin-1 file? convert it: iconv -f latin1 -t utf-8)") from None
        if not self._quoted:
            cr = np.flatnonzero(data == ord("\r"))
            bare = cr[cr + 1 < data.size]
            bare = bare[data[bare + 1] != ord("\n")]
            if self._cr_last and data[0] != ord("\n"):
                bare = np.concatenate([[-1], bare])
            if bare.size:
                raise BadInput(f"{self._source}: {where(int(bare[0]))}: a carriage return (\\r) that ends no line; "
                               "expected lines ended by \\n or \\r\\n")
            self._cr_last = bool(data[-1] == ord("\r"))
        self._carry_len_all = (self._carry_len_all + data.size) if not newlines.size else data.size - int(newlines[-1]) - 1
        self._line += newlines.size

    def _check(self, per_line: np.ndarray, offsets: np.ndarray) -> None:
        """BadInput naming the first line whose comma count differs (``offsets``: its line
        numbers after ``self._row``)."""
        wrong = np.flatnonzero(per_line != self._commas)
        if wrong.size:
            k = int(wrong[0])
            line = self._row + int(offsets[k])
            raise BadInput(f"{self._source}: row {line}: {int(per_line[k]) + 1} fields, expected "
                           f"{self._commas + 1} as in the header")


def _strict(chunks):
    """The chunks of a pandas reader, with its data-loss warning (fields beyond the names) an error."""
    import pandas as pd

    with warnings.catch_warnings():
        warnings.simplefilter("error", pd.errors.ParserWarning)
        yield from chunks


def _joined(parts: list[np.ndarray]) -> np.ndarray:
    return parts[0] if len(parts) == 1 else np.concatenate(parts) if parts else np.empty(0)


class _Table:
    """A CSV's columns as numbers: int64 or float64 arrays, NaN where a cell is empty or text.

    ``counts``: non-empty cells per column; ``text``: the first non-numeric cell per column as
    ``(line, cell)``; ``first``: each column's first cell as text (``rostopic`` joint names).
    """

    def __init__(self, values: dict[str, np.ndarray], counts: dict[str, int],
                 text: dict[str, tuple[int, str]], first: dict[str, str], source: str,
                 first_row: int, blocks: dict[tuple[str, ...], np.ndarray] | None = None) -> None:
        self.values, self.counts, self.text, self.first = values, counts, text, first
        self.source, self.first_row = source, first_row  # first_row: file line of the first row
        self.n_rows = len(next(iter(values.values()))) if values else 0
        self.blocks = blocks or {}  # columns parsed together into one (N, K) block: its K names
        self.zeros: set[str] = set()  # see ``read``

    @classmethod
    def of_float_csv(cls, opened: _Opened, head: _Head, how: Retry = Retry(),
                     kernel: bool = False) -> _Table | Retry | None:
        """A canonical all-number CSV parsed into one block per signal (``csv_blocks.parse_rows``,
        parsed as ``how`` tells, by the compiled parser with ``kernel``) from where the header
        lines end; each column is a view of its block. None where the block parse does not apply
        (the next way reads the file again); a ``Retry`` to parse it again (blank lines,
        integer-looking columns with a zero)."""
        columns = head.columns
        groups: dict[str, list[int]] = {}
        for k, column in enumerate(columns):
            groups.setdefault(_signal_of(column)[0] if k else column, []).append(k)
        rest = opened.lines.read1()  # what the line reader holds beyond the header lines
        threads = PARSE_THREADS if (opened.text_size or 0) >= 8 << 20 else 1
        steps = line_steps(rest, opened.stream, head.source, clean=how.clean, kernel=kernel)
        parsed = parse_rows(steps, columns, list(groups.values()), head.sep, opened.text_size, threads, how, kernel)
        if not isinstance(parsed, list):
            return parsed
        named = {tuple(columns[k] for k in ks): block for ks, block in zip(groups.values(), parsed)}
        values = {c: block[:, j] for names, block in named.items() for j, c in enumerate(names)}
        return cls(values, dict.fromkeys(values, len(parsed[0])), {}, {}, head.source, head.first_row, named)

    @classmethod
    def of_rows(cls, opened: _Opened, head: _Head, how: Retry = Retry()) -> _Table | Retry:
        """The general path: the rows of ``opened`` checked line by line (``_FieldCount``) and parsed
        in chunks (``read``; the columns ``how.floats`` as float64). If the text has a ``-0``
        cell and integer-looking columns have a zero, which pandas read as +0: a ``Retry`` with
        those columns as floats (unless ``how`` has some already)."""
        counted = _FieldCount(opened.lines, len(head.columns), head.source, head.first_row, head.sep)
        with io.BufferedReader(counted, 1 << 16) as rows:
            table = cls.read(rows, head.columns, head.source, head.first_row, head.sep, how.floats)
        return Retry(frozenset(table.zeros)) if counted.negative_zero and table.zeros and not how.floats else table

    @classmethod
    def read(cls, fh, columns: list[str], source: str, first_row: int, sep: str = ",",
             floats: frozenset[str] = frozenset()) -> _Table:
        """Parse the rows of ``fh`` (fields separated by ``sep``; the columns ``floats`` as
        float64, others as pandas infers) chunk by chunk (memory: the arrays, not the text).
        ``zeros`` of the result: the columns of integers, within ±2^53 (exact as floats) and
        no text, that have a zero (it may have been ``-0``)."""
        import pandas as pd

        parts: dict[str, list[np.ndarray]] = {c: [] for c in columns}
        counts = dict.fromkeys(columns, 0)
        text: dict[str, tuple[int, str]] = {}
        first: dict[str, str] = {}
        names: dict[str, Any] = {c: str for c in columns if NAME_COLUMN.fullmatch(c)}
        names.update(dict.fromkeys(floats, np.float64))
        zeros, wide = set(), set()  # integer columns with a zero; beyond ±2^53
        row = first_row
        try:  # one column more than the header, so that a row with too many fields is seen
            reader = pd.read_csv(fh, sep=sep, header=None, names=[*columns, _EXTRA], index_col=False, engine="c",
                                 dtype=names, chunksize=CHUNK_ROWS, **float_options())
            for chunk in _strict(reader):
                extra = chunk.pop(_EXTRA).notna().to_numpy()
                if extra.any():
                    raise BadInput(f"{source}: row {row + int(np.argmax(extra))}: more fields than the "
                                   f"header's {len(columns)} columns")
                if not first and len(chunk):
                    first = {c: str(chunk[c].iloc[0]) for c in columns}
                for c in columns:
                    cells = chunk[c]
                    counts[c] += int(cells.notna().sum())
                    if cells.dtype.kind in "iuf":
                        parts[c].append(cells.to_numpy())
                        if cells.dtype.kind in "iu" and len(cells):
                            zeros.update([c] if not parts[c][-1].all() else [])
                            wide.update([c] if max(-int(cells.min()), int(cells.max())) > 2**53 else [])
                        continue
                    try:
                        arr = pd.to_numeric(cells.astype(str) if cells.dtype.kind == "b" else cells,
                                            errors="coerce").to_numpy(dtype=np.float64)
                    except OverflowError:  # an integer cell beyond the float range
                        k = _first_overflow(cells)
                        raise BadInput(f"{source}: column {c}, row {row + k}: {str(cells.iloc[k])[:40]}... is beyond "
                                       "the range of a float") from None
                    bad = np.isnan(arr) & cells.notna().to_numpy()
                    if c not in text and bad.any():
                        k = int(np.argmax(bad))
                        text[c] = (row + k, str(cells.iloc[k]))
                    parts[c].append(arr)
                row += len(chunk)
        except pd.errors.EmptyDataError:
            pass
        except pd.errors.ParserWarning:
            raise BadInput(f"{source}: a row has two or more fields beyond the header's {len(columns)} columns") from None
        except (pd.errors.ParserError, UnicodeDecodeError) as err:
            detail = re.sub(r"line (\d+)", lambda m: f"line {int(m.group(1)) + first_row - 1}",
                            str(err).splitlines()[0])
            raise BadInput(f"{source}: not a readable CSV: {detail}") from None
        values = {c: _joined(parts.pop(c)) for c in columns}  # one column's chunks freed at a time
        table = cls(values, counts, text, first, source, first_row)
        table.zeros = zeros - wide - set(text)
        return table

    def numeric(self, column: str) -> np.ndarray:
        """The column as float64; BadInput naming the line of its first non-numeric cell."""
        if column in self.text:
            line, cell = self.text[column]
            raise BadInput(f"{self.source}: column {column}, row {line}: expected a number, found {cell!r}")
        return self.values[column].astype(np.float64, copy=False)

    def stacked(self, columns: list[str]) -> np.ndarray:
        """The columns as one ``(N, K)`` float64 block: the block they were parsed into when they
        are exactly its columns (no copy), else a new one; BadInput as ``numeric``."""
        block = self.blocks.get(tuple(columns))
        return block if block is not None else np.column_stack([self.numeric(c) for c in columns])


def _first_overflow(cells: pd.Series) -> int:
    """Position of the first cell whose integer value does not fit a float."""
    for k, value in enumerate(cells):
        try:
            float(value)
        except OverflowError:
            return k
        except (TypeError, ValueError):
            pass
    return 0


def _canonical(column: str) -> tuple[str, str] | None:
    head, sep, tail = column.rpartition("/")
    if not sep or not head:
        return None
    if tail in JOINT_SIGNALS or head in SERIES_GROUPS or (head, tail) in _GROUP_COLUMNS:
        return head, tail
    return None


_GROUP_COLUMNS = {(prefix, f) for prefix, fields in GROUPS.values() for f in fields}


def _signal_of(column: str) -> tuple[str, str]:
    """``(signal, name)`` of a canonical column: ``j1/q`` → ``("q", "j1")``, ``base/x`` →
    ``("base", "x")``, ``wrist/fx`` → ``("wrench", "fx")``, ``truth/door`` → ``("truth", "door")``
    (``derived/e_j1`` alike);
    ``("", "")`` for another column."""
    parsed = _canonical(column)
    if parsed is None:
        return "", ""
    head, tail = parsed
    if head in SERIES_GROUPS:
        return head, tail
    if (head, tail) in _GROUP_COLUMNS:
        return ("base" if head == "base" else "wrench"), tail
    return tail, head


def _canonical_streams(table: _Table, t: np.ndarray, source: str) -> dict[str, Stream]:
    per_signal: dict[str, dict[str, str]] = {}  # signal: {name: column}
    for column in table.values:
        signal, name = _signal_of(column)
        if signal:
            per_signal.setdefault(signal, {})[name] = column
    streams = {}
    for signal, cols in per_signal.items():
        expected = {"base": BASE_FIELDS, "wrench": WRENCH_FIELDS}.get(signal)
        if expected and set(cols) != set(expected):
            raise BadInput(f"{source}: {signal} columns {sorted(cols)} incomplete; expected {list(expected)}")
        names = tuple(cols)
        streams[signal] = Stream(t, table.stacked(list(cols.values())), names, f"{signal} columns")
    return streams  # joints that differ between signals: ``align.build_log`` refuses or leaves them out


def _plotjuggler_streams(table: _Table, t: np.ndarray, mapping: dict[str, Source]) -> dict[str, Stream]:
    """Series ``<topic>/<joint>/<field>`` for each mapped signal, each with its own samples."""
    streams = {}
    for signal, src in mapping.items():
        if signal not in JOINT_SIGNALS:
            continue
        pattern = re.compile(re.escape(src.topic) + r"/([^/]+)/" + re.escape(src.field) + r"$")
        cols = {m.group(1): c for c in table.values if (m := pattern.match(c))}
        if not cols:
            continue
        names = tuple(cols)
        block = table.stacked([cols[n] for n in names])
        rows = ~np.isnan(block).any(axis=1)
        if rows.any():
            streams[signal] = Stream(t[rows], block[rows], names, src.topic)
    return streams


def _plain_streams(table: _Table, t: np.ndarray, joint_columns: JointColumns, present: list[str],
                   source: str) -> dict[str, Stream]:
    """One stream per mapped signal, a column per joint (``columns.plain_columns``)."""
    streams = {}
    names = tuple(joint_columns)
    for signal in JOINT_SIGNALS:
        if names and signal in joint_columns[names[0]]:
            picked = [joint_columns[joint][signal] for joint in names]
            for joint, column in zip(names, picked):
                if column not in table.values:
                    raise TopicNotFound(source, f"{joint}:{signal}", column,
                                        f"no such column; columns are {present}")
            streams[signal] = Stream(t, table.stacked(picked), names, ", ".join(dict.fromkeys(picked)))
    return streams


def _read_rostopic(table: _Table, source: str, meta: dict, mapping: dict[str, Source]) -> RawLog:
    """``rostopic echo -p`` of a JointState topic: stamps from ``field.header.stamp`` (ns) where
    all are set, else ``%time``."""
    stamp = "field.header.stamp"
    ns = _nanoseconds(table, stamp) if stamp in table.values else None
    if ns is None or not (ns > 0).all():
        ns = _nanoseconds(table, "%time")
    t0 = int(ns.min())
    t = (ns - t0) / 1e9
    name_cols = sorted((c for c in table.values if NAME_COLUMN.fullmatch(c)), key=lambda c: int(c[10:]))
    names = tuple(table.first.get(c, "") for c in name_cols)
    streams = {}
    for signal, src in mapping.items():
        if signal not in JOINT_SIGNALS or src.topic != DEFAULT_TOPICS["q"].topic:
            continue
        cols = [f"field.{src.field}{k}" for k in range(len(names))]
        if all(c in table.values for c in cols) and names:
            streams[signal] = Stream(t, table.stacked(cols), names, "rostopic echo -p")
    if not streams:
        raise BadInput(f"{source}: rostopic CSV without field.nameK/field.positionK columns (not a JointState echo)")
    return RawLog(streams, {**meta, "format": "rostopic-csv"}, t0_ns=t0)


def _seconds(table: _Table, column: str) -> np.ndarray:
    """A time column in seconds; BadInput naming the first empty, non-finite or out-of-range
    cell (|t| below 2^63 ns, so that every time converts to integer nanoseconds)."""
    times = table.numeric(column)
    bad = ~(np.abs(times) < 2.0**63 / 1e9)
    if bad.any():
        k = int(np.argmax(bad))
        found = "an empty cell" if np.isnan(times[k]) else repr(float(times[k]))
        raise BadInput(f"{table.source}: column {column}, row {table.first_row + k}: expected a time in seconds "
                       f"below 2^63 ns in magnitude, found {found}")
    return times


def _nanoseconds(table: _Table, column: str) -> np.ndarray:
    """An integer-ns time column as int64; BadInput naming the first empty or text cell."""
    table.numeric(column)
    values = table.values[column]
    if values.dtype.kind == "f":
        bad = ~((values >= 0) & (values < 2.0**63))
        if bad.any():
            k = int(np.argmax(bad))
            raise BadInput(f"{table.source}: column {column}, row {table.first_row + k}: expected integer "
                           f"nanoseconds in [0, 2^63), found {'an empty cell' if np.isnan(values[k]) else values[k]}")
        values = np.round(values)
    return values.astype(np.int64)


def parse_float_csv(src: str | bytes, body_start: int, columns: list[str], groups: list[list[int]],
                    threads: int | None = None, min_split: int = 8 << 20, sep: str = ",",
                    step: int = READ_BYTES, kernel: bool = False) -> list[np.ndarray] | None:
    """Parse the rows of a CSV whose every cell is a number straight into one ``(N, len(g))``
    float64 block per group ``g`` of column indices (a signal's joints): the block path of
    ``read_csv`` (``csv_blocks.parse_rows``) on a file (``src`` a path) or its bytes.

    ``body_start`` is the byte offset of the first data row. With ``threads`` > 1 (default
    ``PARSE_THREADS``) a text of ``min_split`` bytes or more is parsed by that many threads.
    Blank lines are skipped; "inf" reads as inf (as on the general path). Returns None if any
    cell is empty, text or nan, or a row has the wrong width (with ``kernel``, by the compiled
    parser: None also for anything else it does not take). ``sep``: the delimiter; ``step``:
    the bytes read at a time.
    """
    size = len(src) if isinstance(src, bytes) else os.path.getsize(src)
    threads = (threads or PARSE_THREADS) if size - body_start >= min_split else 1
    parsed: list[np.ndarray] | Retry | None = Retry()
    while isinstance(parsed, Retry):  # again: blank lines taken out, or integer-looking columns as floats
        how = parsed
        with io.BytesIO(src) if isinstance(src, bytes) else open(src, "rb") as fh:
            fh.seek(body_start)
            steps = line_steps(b"", fh, src if isinstance(src, str) else "<bytes>", step, how.clean, kernel)
            parsed = parse_rows(steps, columns, groups, sep, size - body_start, threads, how, kernel)
    return parsed
