"""Live fault detection on a growing recording or a live server (``detect-faults --follow``).

``FollowMonitor`` runs a :class:`~mrrtool.faults.stream.StreamingDetector` on the samples of

- a canonical CSV log as it is written (``io.follow.follow_rows``, like ``tail -F``; gzip too),
  or stdin;
- an MCAP file or a ROS1 bag while a recorder writes it (``io.follow_mcap``), its signals found
  by type as for files (``io.follow_messages``);
- a Foxglove WebSocket server, ``ws://HOST:PORT`` (``io.live``).

A bad sample is skipped and counted (or stops the monitor); a new recording at the path (or a
reconnection) starts a fresh detector. The compiled kernels are built in a thread before the first
sample is analysed (``warm_up``), from the moment the source first delivers something: samples
that arrive meanwhile are kept and analysed once they are ready, and the time spent compiling
never counts towards ``idle_timeout``. It reads files, so it
lives above the analyses (docs/design.md, "Layers").
"""

from __future__ import annotations

import functools
import math
import os
import stat
import threading
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from . import jit
from .errors import BadInput, InvalidParameter
from .faults.estimator import EstimatorSettings
from .faults.settings import BAD_ROW_ACTIONS
from .faults.stream import Event, StreamingDetector, stream_step
from .faults.thresholds import JointCalibration, ThresholdSpec
from .io.follow import IDLE, POLL_S, BadRow, Header, Idle, Reopened, Row, Rows, Status, follow_rows
from .io.follow_mcap import BAG_MAGIC, MCAP_MAGIC, BagRecords, McapRecords
from .io.follow_messages import Channel, MessageSamples
from .io.growing import GrowingFile
from .robot import RobotModel

WARN_EVERY_S = 1.0  # at most one bad-row notice per second
LIVE_SCHEMES = ("ws://", "wss://")
USUAL_COMPILE_S = 20  # CPU seconds to compile the stream's kernels, measured on a 2-core machine
WARM_UP_S = 2.5  # synthetic samples that compile every kernel of the stream, alarm and isolation included


def _regular(path: str) -> bool:
    """Whether ``path`` names a regular file (a missing one counts: its error comes on opening)."""
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        return True


def _count(item) -> int:
    """How many samples ``item`` holds."""
    return 1 if isinstance(item, Row) else item.t.size if isinstance(item, Rows) else 0


@dataclass(frozen=True)
class Notice:
    """A one-line message for the user while following (a skipped row, a reopened file)."""

    message: str


def is_live(source: str) -> bool:
    """Whether ``source`` names a live server (``ws://HOST:PORT``) rather than a file."""
    return source.startswith(LIVE_SCHEMES)


class FollowMonitor:
    """``StreamingDetector`` on a recording as it is written, or on a live server (module docstring).

    Parameters
    ----------
    source : str
        The recording's path (followed as it grows, like ``tail -F``: CSV, gzip CSV, MCAP, ROS1
        bag), ``-`` for CSV on stdin (read to its end), or ``ws://HOST:PORT``.
    robot : RobotModel
        The robot; restricted to the recording's joints.
    estimator, threshold, calibration, theta0_pct
        As for ``StreamingDetector``.
    idle_timeout : float, optional
        Stop after this many seconds without a new sample (finite, > 0; compiling does not count);
        default: follow until interrupted.
    on_bad_row : {"skip", "stop"}
        ``skip``: a malformed row is counted and reported as a ``Notice`` (at most one a second);
        ``stop``: it raises ``BadInput``.
    topics : dict, optional
        ``{signal: "TOPIC[:FIELD]"}`` for ROS recordings and live servers, as for ``read_log``.
    poll_s : float
        How long to wait at the end of the input before looking again.

    Notes
    -----
    The counts (``rows``, ``bad_rows``, ``reopened``, ``first_alarm``, ``unanalysed``) are kept up
    to date while iterating, so ``summary`` says what was processed when the iteration is stopped.
    """

    def __init__(self, source: str, robot: RobotModel, *, estimator: EstimatorSettings | None = None,
                 threshold: ThresholdSpec | None = None, calibration: dict[str, JointCalibration] | None = None,
                 theta0_pct: float = 0.0, idle_timeout: float | None = None, on_bad_row: str = "skip",
                 topics: dict[str, str] | None = None, poll_s: float = POLL_S):
        if idle_timeout is not None and not (math.isfinite(idle_timeout) and idle_timeout > 0):
            raise InvalidParameter("idle_timeout", f"expected a finite number of seconds > 0, got {idle_timeout}")
        if on_bad_row not in BAD_ROW_ACTIONS:
            raise InvalidParameter("on_bad_row", f"expected one of {', '.join(BAD_ROW_ACTIONS)}, got {on_bad_row!r}")
        self.source = source
        self.robot = robot
        self._detector = functools.partial(StreamingDetector, robot, estimator=estimator, threshold=threshold,
                                           calibration=calibration, theta0_pct=theta0_pct)
        self._calibration = calibration
        self.idle_timeout = idle_timeout
        self.on_bad_row = on_bad_row
        self.topics = topics
        self.poll_s = poll_s
        self.rows = 0
        self.bad_rows = 0
        self.reopened = 0
        self.unanalysed = 0  # samples read but not analysed yet (waiting for the compiled kernels)
        self.first_alarm: dict[str, float] = {}
        self._samples: MessageSamples | None = None
        self._warm: threading.Thread | None = None
        self._warned_at = -math.inf
        self._unreported = 0

    def events(self) -> Iterator[Event | Notice]:
        """The detector's events and the notices, as the samples arrive, until the input ends.

        Raises
        ------
        BadInput
            The source cannot be read, its header or signals are unusable, or
            (``on_bad_row="stop"``) a row is bad.
        """
        waiting: deque = deque()
        self._det: StreamingDetector | None = None
        warm: threading.Thread | None = None
        last = time.monotonic()
        for item in self._items():
            if warm is None and not isinstance(item, Idle):  # the source speaks: compile while it is read
                warm = self._warm = threading.Thread(target=self._compile, args=(not jit.is_cached(stream_step),),
                                                     name="mrrtool-compile", daemon=True)
                warm.start()
            if warm is not None and warm.is_alive():
                last = time.monotonic()  # compiling is not idleness
                if not isinstance(item, Idle):
                    waiting.append(item)
                    self.unanalysed += _count(item)
                continue
            while waiting:
                yield from self._handle(waiting.popleft())
            if isinstance(item, Idle):
                if self.idle_timeout is not None and time.monotonic() - last >= self.idle_timeout:
                    return
                continue
            last = time.monotonic()
            yield from self._handle(item)
        if warm is None:
            return
        warm.join()
        while waiting:
            yield from self._handle(waiting.popleft())

    @property
    def compiling(self) -> bool:
        """Whether the kernels are still being compiled (the iteration was stopped meanwhile)."""
        return self._warm is not None and self._warm.is_alive()

    @property
    def t0_ns(self) -> int:
        """The absolute time (ns) events' ``t`` counts from: a ROS recording's or server's first
        sample; 0 for CSV (its time column as written)."""
        return self._samples.t0 or 0 if self._samples is not None else 0

    def _compile(self, cold: bool) -> None:
        if cold:
            jit.announce("the streaming detector", USUAL_COMPILE_S)
        start = time.perf_counter()
        try:
            self.warm_up()
        except Exception:  # the same failure is reported where the samples are analysed
            return
        if cold:
            jit.record_compile("the streaming detector", time.perf_counter() - start)

    def warm_up(self) -> None:
        """Compile (or load from the cache) the stream's kernels on synthetic samples of one joint."""
        name = self.robot.joint_names[0]
        cal = {name: next(iter(self._calibration.values()))} if self._calibration else None
        det = self._detector((name,), calibration=cal)
        t = np.arange(0.0, WARM_UP_S, 1e-3)
        v = np.sin(2 * t)[:, None]
        det.step(t[0], v[0], 5 * v[0], 5 * v[0])  # the one-sample path too
        det.steps(t[1:], v[1:], 5 * v[1:], np.where(t[1:, None] < WARM_UP_S - 0.5, 5 * v[1:], 0.0))

    # -- the source --
    def _items(self) -> Iterator:
        if is_live(self.source):
            from .io.live import LiveSource

            mapped = {v.partition(":")[0] for v in (self.topics or {}).values()}
            yield from self._messages(LiveSource(self.source, mapped), None)
            return
        if self.source == "-" or not _regular(self.source):  # stdin, a pipe: CSV, read once
            yield from follow_rows(self.source, poll_s=self.poll_s)
            return
        file = GrowingFile(self.source)
        try:
            while file.regular and file.size() < len(BAG_MAGIC) and not file.read_at(0, 64).count(b"\n"):
                time.sleep(self.poll_s)  # a recording not begun: its kind is not known yet
                yield IDLE
            head = file.read_at(0, len(BAG_MAGIC))
        finally:
            file.close()
        if head.startswith(MCAP_MAGIC):
            yield from self._messages(None, McapRecords)
        elif head.startswith(BAG_MAGIC):
            yield from self._messages(None, BagRecords)
        else:
            yield from follow_rows(self.source, poll_s=self.poll_s)

    def _messages(self, live, reader_type) -> Iterator:
        """Rows from a message source: a live server, or a recording read by ``reader_type``."""
        samples = self._samples = MessageSamples(self.source, self.topics, self.robot.joint_names)
        file = GrowingFile(self.source) if live is None else None
        reader = live if live is not None else reader_type(file)
        try:
            while True:
                if file is not None and (reason := file.renewed()) is not None:
                    reader = reader_type(file)
                    samples.reset(keep_time=False)
                    yield Reopened(reason)
                items = reader.poll(self.poll_s) if live is not None else reader.poll()
                for it in items:
                    if isinstance(it, Channel):
                        samples.channel(it)
                    elif isinstance(it, Reopened):
                        samples.reset(keep_time=True)
                        yield it
                    elif isinstance(it, Status):
                        yield it
                    else:
                        yield from samples.messages(it)
                for note in samples.notes:
                    yield Status(note)
                samples.notes.clear()
                if reader.closed:
                    yield from samples.flush()
                    return
                if not items:
                    if live is None:
                        time.sleep(self.poll_s)
                    yield IDLE
        finally:
            if file is not None:
                file.close()
            if live is not None:
                live.close()

    # -- one item --
    def _handle(self, item) -> Iterator[Event | Notice]:
        if isinstance(item, Header):
            self._det = self._detector(item.joints)
        elif isinstance(item, Reopened):
            self.reopened += 1
            self._det = None
            yield Notice(item.message or f"{self.source} was {item.reason}; reading it again from its start "
                                         "with a fresh detector")
        elif isinstance(item, Status):
            yield Notice(item.message)
        elif isinstance(item, BadRow):
            notice = self._bad_row(item)
            if notice is not None:
                yield notice
        elif isinstance(item, Row | Rows):
            self.unanalysed = max(self.unanalysed - _count(item), 0)
            if self._det is None:  # a reconnection: the header comes again with the first sample
                return
            self.rows += _count(item)
            if isinstance(item, Row):
                found = self._det.step(item.t, item.dq, item.tau_cmd, item.tau_s)
            else:
                found = self._det.steps(item.t, item.dq, item.tau_cmd, item.tau_s)
            for e in found:
                if e.event == "alarm":
                    self.first_alarm.setdefault(e.joint, e.t)
                yield e

    def _bad_row(self, row: BadRow) -> Notice | None:
        if self.on_bad_row == "stop":
            raise BadInput(row.message)
        self.bad_rows += 1
        now = time.monotonic()
        if now - self._warned_at < WARN_EVERY_S:
            self._unreported += 1
            return None
        since = f"; {self._unreported} more since the last warning" if self._unreported else ""
        self._warned_at, self._unreported = now, 0
        return Notice(f"{row.message}; row skipped{since}")

    def summary(self) -> str:
        """One line: samples analysed, the first alarm per joint, bad rows skipped, reopenings, and
        the samples read but not analysed (stopped while the kernels compiled)."""
        alarms = ", ".join(f"{j} at {t:.3f} s" for j, t in self.first_alarm.items()) or "none"
        parts = [f"{self.source}: {self.rows} rows", f"alarms: {alarms}"]
        if self.bad_rows:
            parts.append(f"{self.bad_rows} bad row{'s' if self.bad_rows != 1 else ''} skipped")
        if self.reopened:
            parts.append(f"read again from the start {self.reopened} time{'s' if self.reopened != 1 else ''}")
        if self.unanalysed:
            parts.append(f"stopped while the kernels compiled: {self.unanalysed} more rows read, not analysed")
        return "; ".join(parts)
