"""An all-number CSV's rows parsed on two cores, straight into one float64 array per signal.

The text after the header lines is read (a ``.csv.gz`` decompressed, the file hashed on the way)
in the calling thread, ``READ_BYTES`` at a time, and cut at its last line end into steps of whole
lines (``line_steps``). Each step's rows are counted (its line ends) before it is parsed, so its
place in the result is known; the steps are dealt in turn to ``PARSE_THREADS`` parsers, each one
chunked pandas C reader fed its steps as one stream (one reader per thread for the whole file:
its buffers are reused, no new memory touched per step), which copies each chunk's columns into
the rows of the steps they came from, in arrays preallocated from the text's size and the first
step's lines per byte (``parse_rows``; each in a map of small pages: ``_empty``). pandas'
tokenizer and float converter, zlib, sha256 and numpy's counting run without the GIL, so reading
and parsing share the cores. With ``kernel`` the line ends are counted and the steps parsed by
compiled code instead (``csv_kernel.count_lines`` and ``parse_lines``, also without the GIL):
each step parsed into a scratch buffer of its rows, then copied into its rows of the arrays
under their lock (so growing them never races a parse); it takes plain numbers only and
refuses anything else (the caller then parses the file another way).

Exact floats: pandas 3.1's C parser has one, correctly rounded, converter (older pandas is asked
for ``float_precision="round_trip"``: ``float_options``). Its dtype inference reads a chunk of
integer-looking cells as integers, so ``-0`` would lose its sign: the text is parsed again with
such columns (a zero among their integers) as float64, as a ``Retry`` says (inference is about
1.6× faster than asking for float64 throughout). Blank lines, which pandas skips, make the rows
differ from the line ends: the text is parsed again with them taken out of each step.
"""

from __future__ import annotations

import collections
import contextlib
import io
import mmap
import os
import queue
import re
import sys
import threading
import warnings
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import cast

import numpy as np
from isal import isal_zlib

from ..errors import BadInput

READ_BYTES = 1 << 20  # text read (decompressed, hashed) per step; at most MAX_LINE_BYTES
MAX_LINE_BYTES = 1 << 20  # any one line: the JSON header, the column names, a row
PARSE_CHUNK_ROWS = 1 << 13  # rows per chunk of a parser (its buffers: about 3 MB of 19-column text)
QUEUED = 2  # steps waiting per parser
PARSE_THREADS = max(1, min(2, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1))
# damaged gzip data, inflated by zlib or ISA-L (whose stubs type its error class as an instance)
GZIP_ERRORS: tuple[type[BaseException], ...] = (OSError, EOFError, zlib.error, cast(type[BaseException], isal_zlib.error))
_BLANK = re.compile(rb"\n(?:\r?\n)+")  # blank lines (pandas skips them), after a line end
_LEADING_BLANK = re.compile(rb"\A(?:\r?\n)+")


class LeftToGeneral(Exception):
    """A line longer than ``MAX_LINE_BYTES`` or a carriage return that ends no line: the general
    path reads the file and names the line."""


def float_options() -> dict:
    """pandas' float conversion, exact: from pandas 3.1 its C parser has one converter, correctly
    rounded; before, its default ("high") is not always, so the round-trip converter is asked for."""
    import pandas as pd

    version = tuple(int(p) for p in re.findall(r"\d+", pd.__version__)[:2])
    return {} if version >= (3, 1) else {"float_precision": "round_trip"}


def compiled_code_runs() -> bool:
    """Whether numba has already started in this process (it loads its registries, among them
    ``numba.np.arraymath``, when it first compiles or loads a kernel): then the compiled parser
    (``csv_kernel``) costs no start-up, where otherwise numba's takes about a second."""
    return "numba.np.arraymath" in sys.modules


@dataclass(frozen=True)
class Retry:
    """How to parse a text again: the columns ``floats`` as float64 (integer-looking columns
    with a zero: ``-0``), blank lines taken out of each step first (``clean``)."""

    floats: frozenset[str] = frozenset()
    clean: bool = False


Step = tuple[list, int]  # (the text's pieces, bytes or memoryviews; its rows)


def line_steps(head: bytes, stream, source: str, step: int = READ_BYTES, clean: bool = False,
               kernel: bool = False) -> Iterator[Step]:
    """The text ``head`` then ``stream`` (read ``step`` bytes at a time) in steps of whole lines
    (the last may lack its line end) with their rows (line ends, counted by the compiled
    ``csv_kernel.count_lines`` with ``kernel``, else by numpy; blank lines taken out with
    ``clean``); BadInput for damaged gzip data, LeftToGeneral for a line longer than
    ``MAX_LINE_BYTES`` or a carriage return that ends no line (pandas would split the row there)."""
    count_lines: Callable[[np.ndarray], int] = _numpy_line_ends
    if kernel:
        from .csv_kernel import count_lines as compiled

        count_lines = compiled
    carry, data = b"", head
    while True:
        if data:
            end = data.rfind(b"\n") + 1
            if len(carry) + (data.find(b"\n") if end else len(data)) > MAX_LINE_BYTES:
                raise LeftToGeneral
            if end:
                yield _step(carry, data, end, clean, count_lines)
                carry = data[end:]
            else:
                carry += data
        try:
            data = stream.read(step)
        except GZIP_ERRORS as err:
            raise BadInput(f"{source}: damaged or truncated gzip data: {err}") from None
        if not data:
            if carry:
                yield _step(b"", carry, len(carry), clean, count_lines, last=True)
            return


def _numpy_line_ends(text: np.ndarray) -> int:
    """The line ends in ``text`` (uint8) by numpy (through a temporary bool array, without the GIL)."""
    return int(np.count_nonzero(text == ord("\n")))


def _step(carry: bytes, data: bytes, end: int, clean: bool, count_lines: Callable[[np.ndarray], int],
          last: bool = False) -> Step:
    """The step ``carry + data[:end]`` (``carry``: the start of its first line, no line end), its
    line ends counted by ``count_lines`` (of a uint8 array, without the GIL)."""
    if data.find(b"\r", 0, end) >= 0 or carry.endswith(b"\r"):
        pairs = data.count(b"\r\n", 0, end) + (carry.endswith(b"\r") and data.startswith(b"\n"))
        if carry.count(b"\r") + data.count(b"\r", 0, end) != pairs + (last and data.endswith(b"\r")):
            raise LeftToGeneral
    if clean:
        text = _BLANK.sub(b"\n", _LEADING_BLANK.sub(b"", carry + data[:end]))
        return [text], text.count(b"\n") + (last and not text.endswith(b"\n") and bool(text))
    rows = int(count_lines(np.frombuffer(data, np.uint8, count=end)))
    first = data.find(b"\n", 0, end) + 1 or end  # the pieces are whole lines: the carry joins its line's end
    return [carry + data[:first], memoryview(data)[first:end]], rows + last


def _empty(rows: int, width: int) -> np.ndarray:
    """An uninitialized ``(rows, width)`` float64 array in a private anonymous map of its own, in
    small pages: ``np.empty`` asks the kernel for transparent huge pages for a large array, whose
    first touch (with the copies into it) took from 0.01 s to 0.18 s for the 61 MB of a 143 MB
    CSV's blocks from one run to the next (small pages: 0.03-0.05 s every time). ``np.empty``
    where there is no such map; MemoryError where the system refuses the map."""
    if not hasattr(mmap, "MAP_PRIVATE"):  # Windows
        return np.empty((rows, width))
    size = max(1, rows * width) * 8
    try:
        pages = mmap.mmap(-1, size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    except OSError as err:  # refused as np.empty would be: a MemoryError, the commands' "out of memory"
        raise MemoryError(f"Unable to allocate {size / 2**30:.2f} GiB for the blocks: {err.strerror}") from None
    return np.ndarray((rows, width), np.float64, buffer=pages)  # its views have it as their base


class _Arrays:
    """The result: one ``(capacity, len(g))`` float64 array per group ``g`` of column indices
    (``_empty``), grown (by the dealing thread) under the lock the parsers write under."""

    def __init__(self, groups: list[list[int]]) -> None:
        self.groups = groups
        self.blocks: list[np.ndarray] = []
        self.lock = threading.Lock()

    def reserve(self, rows: int, guess: int) -> None:
        """Room for ``rows`` rows: ``guess`` rows at first, 1.25× more whenever short."""
        if not self.blocks:
            self.blocks = [_empty(max(rows, guess), len(g)) for g in self.groups]
        elif rows > self.blocks[0].shape[0]:
            cap = int(rows * 1.25) + 1024
            with self.lock:
                old, self.blocks = self.blocks, [_empty(cap, len(g)) for g in self.groups]
                for new, b in zip(self.blocks, old):
                    new[: b.shape[0]] = b

    def put_step(self, start: int, scratch: np.ndarray, n: int) -> None:
        """The ``n`` rows of ``scratch`` (its groups' ``(n, len(g))`` blocks one after the other)
        as rows ``start:start + n``."""
        with self.lock:
            first = 0
            for g, block in zip(self.groups, self.blocks):
                block[start : start + n] = scratch[first * n : (first + len(g)) * n].reshape(n, len(g))
                first += len(g)

    def put(self, start: int, cells: list[np.ndarray], at: int, n: int) -> None:
        """Rows ``at:at + n`` of the chunk's columns ``cells`` as rows ``start:start + n``."""
        with self.lock:
            for g, block in zip(self.groups, self.blocks):
                for j, k in enumerate(g):
                    block[start : start + n, j] = cells[k][at : at + n]


class _Feed(io.RawIOBase):
    """The steps dealt to one parser, as one stream: ``pull()`` gives the next step's pieces
    (None: the end)."""

    def __init__(self, pull) -> None:
        super().__init__()
        self._pull = pull
        self._pieces: collections.deque = collections.deque()
        self._ended = False

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:
        while not self._pieces:
            pieces = None if self._ended else self._pull()
            if pieces is None:
                self._ended = True
                return 0
            self._pieces.extend(memoryview(p) for p in pieces if len(p))
        view = self._pieces[0]
        n = min(len(b), len(view))
        b[:n] = view[:n]
        if n == len(view):
            self._pieces.popleft()
        else:
            self._pieces[0] = view[n:]
        return n


class _NotNumbers(Exception):
    """A cell that is not a number (text, empty, nan)."""


class _OtherRows(Exception):
    """Rows other than the steps' line ends (blank lines, which pandas skips, or quoted line ends)."""


class _Worker:
    """A parser of the steps dealt to it: ``spans`` (each step's first row in the result and its
    rows, in the order dealt), the integer-looking columns with a zero it read (``zeros``: read
    again as floats), the failure that stopped it (``error``)."""

    def __init__(self) -> None:
        self.spans: collections.deque[tuple[int, int]] = collections.deque()
        self.zeros: set[str] = set()
        self.error: BaseException | None = None

    def run(self) -> None:
        """Parse until the feed ends; a failure is kept in ``error``."""
        try:
            self._parse()
        except BaseException as err:  # handed to the dealing thread
            self.error = err

    def _parse(self) -> None:
        raise NotImplementedError


class _Parser(_Worker):
    """One pandas C reader over the steps dealt to it, writing each chunk's rows where they belong."""

    def __init__(self, pull, columns: list[str], sep: str, floats: frozenset[str], arrays: _Arrays) -> None:
        super().__init__()
        self.feed = _Feed(pull)
        self.columns, self.sep, self.floats, self.arrays = columns, sep, floats, arrays

    def _parse(self) -> None:
        import pandas as pd

        dtype = {c: np.float64 for c in self.floats} or None
        done = 0  # rows of the first span parsed
        try:
            reader = pd.read_csv(io.BufferedReader(self.feed, 1 << 18), sep=self.sep, header=None, names=self.columns,
                                 index_col=False, engine="c", dtype=dtype, chunksize=PARSE_CHUNK_ROWS, **float_options())
        except pd.errors.EmptyDataError:  # no steps dealt to this parser
            reader = iter(())
        for chunk in reader:
            cells = [self._numbers(c, chunk[c].to_numpy(copy=False)) for c in self.columns] if len(chunk) else []
            m, at = len(chunk), 0
            while at < m:
                if not self.spans:
                    raise _OtherRows
                start, rows = self.spans[0]
                n = min(rows - done, m - at)
                self.arrays.put(start + done, cells, at, n)
                at, done = at + n, done + n
                if done == rows:
                    self.spans.popleft()
                    done = 0
        if self.spans:
            raise _OtherRows

    def _numbers(self, column: str, values: np.ndarray) -> np.ndarray:
        if values.dtype.kind in "iu":
            if column not in self.floats and not values.all():
                self.zeros.add(column)  # a zero read as an integer: "-0" would lose its sign
            return values
        if values.dtype.kind != "f" or np.isnan(values).any():
            raise _NotNumbers(column)
        return values


class _KernelParser(_Worker):
    """The compiled kernel (``csv_kernel.parse_lines``) over the steps dealt to it: each step
    parsed into a scratch buffer of its rows, its fields of more than 19 digits converted by
    Python's ``float``, then copied into its rows of the result (every cell read as a float: no
    ``zeros``)."""

    def __init__(self, pull, columns: list[str], sep: str, arrays: _Arrays) -> None:
        super().__init__()
        self.pull, self.sep, self.arrays = pull, ord(sep), arrays
        places = {k: (first, len(g), j) for first, g in zip(np.cumsum([0] + [len(g) for g in arrays.groups]),
                                                             arrays.groups) for j, k in enumerate(g)}
        self.layout = np.array([places[k] for k in range(len(columns))], dtype=np.int64)

    def _parse(self) -> None:
        from .csv_kernel import BLANK, parse_lines

        ncols, odd = len(self.layout), np.empty((1024, 4), dtype=np.int64)
        while (pieces := self.pull()) is not None:
            if not any(len(p) for p in pieces):  # a step of blank lines only, taken out: no rows
                continue
            start, n = self.spans.popleft()
            scratch, row = np.empty(n * ncols), 0
            for piece in pieces:
                text = np.frombuffer(piece, dtype=np.uint8)
                listed, parsed = parse_lines(text, ncols, self.sep, scratch, n, row, self.layout, odd)
                if listed < 0:
                    raise _OtherRows if listed == BLANK else _NotNumbers
                for r, k, first, end in odd[:listed].tolist():
                    first_col, width, place = self.layout[k].tolist()
                    scratch[first_col * n + r * width + place] = float(bytes(text[first:end]))
                row += parsed
            if row != n:
                raise _OtherRows
            self.arrays.put_step(start, scratch, n)


def parse_rows(steps: Iterable[Step], columns: list[str], groups: list[list[int]], sep: str = ",",
               text_size: int | None = None, threads: int = 1, how: Retry = Retry(),
               kernel: bool = False) -> list[np.ndarray] | Retry | None:
    """The rows of ``steps`` (an all-number CSV's text after its header: ``line_steps``) as one
    ``(N, len(g))`` float64 array per group ``g`` of column indices.

    Parsed by ``threads`` parsers (in threads when more than one, else in this thread): with
    ``kernel`` the compiled one (``csv_kernel``: plain numbers only, every cell a float), else
    pandas' C reader, the columns ``how.floats`` as float64, the others by pandas' inference.
    Returns None if there are no rows, a cell is empty, text or nan (with ``kernel``: anything
    the kernel does not take), a row has another field count, or a line is too long or has a
    bare carriage return (the general path reads the file and names the line); a ``Retry`` if
    the text is to be parsed again (its blank lines taken out, or integer-looking columns with a
    zero as floats: ``-0``), None if ``how`` did that already. Memory: the arrays (their capacity
    from ``text_size`` and the first step's lines per byte, +2 %), and a few steps and parser
    chunks.
    """
    arrays = _Arrays(groups)
    parsers: list[_Worker] = []
    rows = 0
    quiet: contextlib.AbstractContextManager = contextlib.nullcontext()
    not_ours: tuple[type[BaseException], ...] = (_NotNumbers, _OtherRows)
    if kernel:

        def make(pull) -> _Worker:
            return _KernelParser(pull, columns, sep, arrays)
    else:
        import pandas as pd

        quiet = warnings.catch_warnings()
        not_ours = (_NotNumbers, _OtherRows, ValueError, pd.errors.ParserError, pd.errors.ParserWarning,
                    pd.errors.EmptyDataError)

        def make(pull) -> _Worker:
            return _Parser(pull, columns, sep, how.floats, arrays)

    def deal(step: Step, parser: _Worker) -> list:
        """Make room for the rows of ``step`` and give them to ``parser``; its pieces."""
        nonlocal rows
        pieces, n = step
        if n:
            size = sum(len(p) for p in pieces)
            arrays.reserve(rows + n, int(text_size * n / size * 1.02) + 1024 if text_size else 16 * n + 1024)
            parser.spans.append((rows, n))
            rows += n
        return pieces

    with quiet:
        if not kernel:
            warnings.simplefilter("error", pd.errors.ParserWarning)  # a first row longer than the header
        try:
            if threads <= 1:
                ahead = iter(steps)

                def pull() -> list | None:
                    step = next(ahead, None)
                    return None if step is None else deal(step, parsers[0])

                parsers.append(make(pull))
                parsers[0].run()
            else:
                _run_threads(steps, parsers, threads, make, deal)
        except LeftToGeneral:
            return None
    errors = [p.error for p in parsers if p.error is not None]
    for error in errors:  # anything but "not this path" is raised
        if not isinstance(error, (*not_ours, LeftToGeneral)):
            raise error
    if errors:
        only_rows = all(isinstance(e, _OtherRows) for e in errors)
        return Retry(how.floats, clean=True) if only_rows and not how.clean else None
    zeros = frozenset().union(*(p.zeros for p in parsers))
    if zeros:
        return None if how.floats else Retry(zeros, how.clean)
    return [b[:rows] for b in arrays.blocks] if rows else None


def _run_threads(steps: Iterable[Step], parsers: list, threads: int, make, deal) -> None:
    """Deal ``steps`` in turn to ``threads`` parsers (``make(pull)``) in threads (``QUEUED``
    waiting for each); on a failure in any thread, the others stop at their next step."""
    stop = threading.Event()
    queues: list[queue.Queue[list | None]] = [queue.Queue(QUEUED) for _ in range(threads)]

    def pull_from(q: queue.Queue):
        def pull() -> list | None:
            while not stop.is_set():
                try:
                    return q.get(timeout=0.05)
                except queue.Empty:
                    pass
            return None
        return pull

    def put(q: queue.Queue, item: list | None) -> bool:
        """``item`` queued for its parser; False once a parser failed (all stop)."""
        while not stop.is_set():
            if any(p.error is not None for p in parsers):
                stop.set()
                break
            try:
                q.put(item, timeout=0.05)
                return True
            except queue.Full:
                pass
        return False

    parsers += [make(pull_from(q)) for q in queues]
    workers = [threading.Thread(target=p.run, daemon=True) for p in parsers]
    for w in workers:
        w.start()
    try:
        for k, step in enumerate(steps):
            if not put(queues[k % threads], deal(step, parsers[k % threads])):
                return
        for q in queues:
            put(q, None)
    except BaseException:
        stop.set()
        raise
    finally:
        for w in workers:
            w.join()
