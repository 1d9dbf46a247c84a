"""What is in a log file: ``mrrtool inspect`` (docs/cli.md).

Reads the raw streams (``read_raw``) so that a file with problems — non-finite samples, gaps,
out-of-order stamps, joint-name mismatches — is still described: problems are reported, not raised.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import BadInput
from .io import READER_KEYS, build_log, read_raw
from .io.align import Stream
from .io.errors import UnsortedTimestamps
from .results import envelope
from .robot import RobotModel

GAP_FACTOR = 5.0  # a step longer than this many median steps is a gap


@dataclass(frozen=True)
class LogSummary:
    source: str
    format: str
    t0_ns: int
    duration_s: float
    n_samples: int
    topics: list[dict]
    joint_names: tuple[str, ...]
    signals: dict[str, list[str]]  # signal -> joints (or fields) found
    gaps: dict[str, dict]
    nonfinite: dict[str, dict]
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    recorded_meta: dict = field(default_factory=dict)
    truth: list[str] = field(default_factory=list)

    @property
    def integrity(self) -> str:
        """What the format lets the reader check against damage (bit rot reads as values otherwise)."""
        return integrity(self.format, self.source)

    @property
    def start_time(self) -> str:
        """ISO-8601 UTC when the stamps are Unix time, else robot/sim time in seconds."""
        if self.t0_ns > 946684800 * 10**9:  # after 2000-01-01: Unix epoch
            stamp = _dt.datetime.fromtimestamp(self.t0_ns / 1e9, tz=_dt.UTC)
            return stamp.isoformat(timespec="milliseconds")
        return f"{self.t0_ns / 1e9:.3f} s (robot/sim time, not Unix time)"

    def to_dict(self) -> dict:
        out = envelope("mrrtool.inspect/1", [self.source])
        out.update(
            source=self.source, format=self.format, start_ns=self.t0_ns, start=self.start_time,
            duration_s=self.duration_s, samples=self.n_samples, topics=self.topics,
            joint_names=list(self.joint_names), signals=self.signals, gaps=self.gaps,
            nonfinite=self.nonfinite, problems=self.problems, notes=self.notes,
            truth=self.truth, recorded_meta=self.recorded_meta, integrity=self.integrity,
        )
        return out


def integrity(fmt: str, source: str) -> str:
    """The checksums a log format carries and the reader checks, as one phrase."""
    if fmt == "ros2-dir":
        fmt = "ros2-mcap" if any(Path(source).glob("*.mcap")) else "ros2-db3"
    if fmt in ("ros2-mcap", "mcap"):
        return "chunk CRCs checked where stored (MCAP)"
    if fmt == "ros1":
        return "no checksums (ROS1 bag)"
    if fmt == "ros2-db3":
        return "no checksums (ROS2 sqlite3)"
    return "gzip CRC checked (CSV)" if source.endswith(".gz") else "no checksums (CSV)"


def summarize(path, robot: RobotModel | None = None, topics: dict | None = None) -> LogSummary:
    """Describe a log: format, start, duration, topics, joints, signals, gaps, non-finite samples."""
    raw = read_raw(path, robot, topics)
    meta = raw.meta
    streams = raw.streams
    problems: list[str] = []
    n_samples, duration, notes = 0, 0.0, []
    joint_names: tuple[str, ...] = ()
    try:
        log = build_log(raw, joint_order=robot.joint_names if robot else None)
        n_samples, duration, joint_names = log.n_samples, log.duration, log.joint_names
        notes = list(log.meta.get("alignment", []))
    except BadInput as err:  # described, not refused
        problems.append(f"{err.detail} (sorting repairs this)" if isinstance(err, UnsortedTimestamps) else str(err))
        ref = streams.get("q") or next(iter(streams.values()), None)
        if ref is not None:
            n_samples, duration, joint_names = ref.t.size, float(np.ptp(ref.t)), ref.names
    problems += [f"skipped: {s}" for s in meta.get("skipped", [])]
    recorded = {k: v for k, v in meta.items() if k not in READER_KEYS}
    truth = sorted(set(raw.truth_values) | set(streams["truth"].names if "truth" in streams else ()))
    return LogSummary(
        source=str(meta.get("source", path)),
        format=str(meta.get("format", "?")),
        t0_ns=raw.t0_ns,
        duration_s=duration,
        n_samples=n_samples,
        topics=list(meta.get("topics", [])),
        joint_names=tuple(joint_names),
        signals={s: list(st.names) for s, st in streams.items() if s != "truth"},
        gaps={s: g for s, st in streams.items() if (g := _gaps(st))},
        nonfinite={s: nf for s, st in streams.items() if (nf := _nonfinite(st))},
        problems=problems,
        notes=notes,
        recorded_meta=recorded,
        truth=truth,
    )


def _gaps(st: Stream) -> dict | None:
    if st.t.size < 3:
        return None
    steps = np.diff(st.t)
    median = float(np.median(steps))
    big = steps > GAP_FACTOR * median if median > 0 else np.zeros_like(steps, bool)
    if not big.any():
        return None
    k = int(np.argmax(steps))
    return {"count": int(big.sum()), "longest_s": float(steps[k]), "longest_at_s": float(st.t[k]),
            "median_step_s": median}


def _nonfinite(st: Stream) -> dict | None:
    bad = ~np.isfinite(st.values)
    if not bad.any():
        return None
    rows, cols = np.nonzero(bad)
    per_column = {st.names[c]: int(n) for c, n in enumerate(bad.sum(axis=0)) if n}
    return {"count": int(bad.sum()), "first_t_s": float(st.t[rows[0]]), "first_column": st.names[cols[0]],
            "per_column": per_column}
