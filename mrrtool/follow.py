"""Live fault detection on a growing recording (``detect-faults --follow``).

``FollowMonitor`` runs a :class:`~mrrtool.faults.stream.StreamingDetector` on the rows of a
canonical CSV log as it is written (``io.follow.follow_rows``, like ``tail -F``): a bad row is
skipped and counted (or stops the monitor), a truncated or replaced file starts a fresh detector.
It reads files, so it lives above the analyses (docs/design.md, "Layers").
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass

from .errors import BadInput, InvalidParameter
from .faults.estimator import EstimatorSettings
from .faults.stream import Event, StreamingDetector
from .faults.thresholds import JointCalibration, ThresholdSpec
from .io.follow import BadRow, Header, Reopened, follow_rows
from .robot import RobotModel

BAD_ROW_ACTIONS = ("skip", "stop")
WARN_EVERY_S = 1.0  # at most one bad-row notice per second


@dataclass(frozen=True)
class Notice:
    """A one-line message for the user while following (a skipped row, a reopened file)."""

    message: str


class FollowMonitor:
    """``StreamingDetector`` on a canonical CSV log as it is written (``io.follow.follow_rows``).

    Parameters
    ----------
    source : str
        The log's path (followed as it grows, like ``tail -F``) or ``-`` for stdin (read to its end).
    robot : RobotModel
        The robot; restricted to the header's joints.
    estimator, threshold, calibration, theta0_pct
        As for ``StreamingDetector``.
    idle_timeout : float, optional
        Stop after this many seconds without a new row (finite, > 0); default: follow until
        interrupted.
    on_bad_row : {"skip", "stop"}
        ``skip``: a malformed row is counted and reported as a ``Notice`` (at most one a second);
        ``stop``: it raises ``BadInput``.

    Notes
    -----
    When the file at the path is truncated or replaced, its new content is read from the start by
    a fresh detector (a new recording: its time may start again), after a ``Notice``. The counts
    (``rows``, ``bad_rows``, ``reopened``, ``first_alarm``) are kept up to date while iterating.
    """

    def __init__(self, source: str, robot: RobotModel, *, estimator: EstimatorSettings | None = None,
                 threshold: ThresholdSpec | None = None, calibration: dict[str, JointCalibration] | None = None,
                 theta0_pct: float = 0.0, idle_timeout: float | None = None, on_bad_row: str = "skip"):
        if idle_timeout is not None and not (math.isfinite(idle_timeout) and idle_timeout > 0):
            raise InvalidParameter("idle_timeout", f"expected a finite number of seconds > 0, got {idle_timeout}")
        if on_bad_row not in BAD_ROW_ACTIONS:
            raise InvalidParameter("on_bad_row", f"expected one of {', '.join(BAD_ROW_ACTIONS)}, got {on_bad_row!r}")
        self.source = source
        self._detector = functools.partial(StreamingDetector, robot, estimator=estimator, threshold=threshold,
                                           calibration=calibration, theta0_pct=theta0_pct)
        self.idle_timeout = idle_timeout
        self.on_bad_row = on_bad_row
        self.rows = 0
        self.bad_rows = 0
        self.reopened = 0
        self.first_alarm: dict[str, float] = {}
        self._warned_at = -math.inf
        self._unreported = 0

    def events(self) -> Iterator[Event | Notice]:
        """The detector's events and the notices, as the rows arrive, until the input ends.

        Raises
        ------
        BadInput
            The file cannot be read, its header is unusable, or (``on_bad_row="stop"``) a row is bad.
        """
        det: StreamingDetector | None = None
        for item in follow_rows(self.source, idle_timeout=self.idle_timeout):
            if isinstance(item, Header):
                det = self._detector(item.joints)
            elif isinstance(item, Reopened):
                self.reopened += 1
                yield Notice(f"{self.source} was {item.reason}; reading it again from its start with a fresh detector")
            elif isinstance(item, BadRow):
                notice = self._bad_row(item)
                if notice is not None:
                    yield notice
            else:
                assert det is not None  # follow_rows yields the header first
                self.rows += 1
                for e in det.step(item.t, item.dq, item.tau_cmd, item.tau_s):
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
        """One line: rows read, the first alarm per joint, bad rows skipped, reopenings."""
        alarms = ", ".join(f"{j} at {t:.3f} s" for j, t in self.first_alarm.items()) or "none"
        parts = [f"{self.source}: {self.rows} rows", f"alarms: {alarms}"]
        if self.bad_rows:
            parts.append(f"{self.bad_rows} bad row{'s' if self.bad_rows != 1 else ''} skipped")
        if self.reopened:
            parts.append(f"read again from the start {self.reopened} time{'s' if self.reopened != 1 else ''}")
        return "; ".join(parts)
