"""What is in a log file: ``mrrtool inspect`` (docs/cli.md).

Reads the raw streams (``read_raw(..., describe=True)``) so that a file with problems — non-finite
samples, gaps, out-of-order stamps, joint-name mismatches, several topics that could carry one
signal, a profile's missing topic, a joint count the robot does not have — is still described:
problems are reported, not raised. A message type that a built-in profile reads (its ``types``)
is named as a suggestion when that profile is not in use.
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
from .io.signals import normalize_type
from .profiles import BUILTIN_PROFILES, load_profile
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
    size_bytes: int | None = None
    file_start_ns: int | None = None  # the file's log-time span (message topics)
    file_end_ns: int | None = None
    messages: int | None = None
    compression: str = ""
    sources: dict[str, dict] = field(default_factory=dict)  # signal -> {"topic", "origin"}
    profile: str | None = None
    #: signals left unread because several topics could carry them: one entry per candidate,
    #: {"signal", "topic", "type", "field", "why", "mapping"} (``mapping``: the ``topics=`` entry)
    ambiguous: list[dict] = field(default_factory=list)
    #: built-in profiles that read a message type of the file: {"profile", "topic", "type", "description"}
    suggested_profiles: list[dict] = field(default_factory=list)

    @property
    def integrity(self) -> str:
        """What the format lets the reader check against damage (bit rot reads as values otherwise)."""
        return integrity(self.format, self.source)

    @property
    def start_time(self) -> str:
        """ISO-8601 UTC when the stamps are Unix time, else robot/sim time in seconds."""
        return clock_time(self.t0_ns)

    @property
    def file_span(self) -> tuple[str, str] | None:
        """The file's first and last message time (``clock_time``), when the file tells."""
        if self.file_start_ns is None or self.file_end_ns is None:
            return None
        return clock_time(self.file_start_ns), clock_time(self.file_end_ns)

    def to_dict(self) -> dict:
        out = envelope("mrrtool.inspect/2", [self.source])
        span = self.file_span
        out.update(
            source=self.source, format=self.format, size_bytes=self.size_bytes, compression=self.compression,
            messages=self.messages, file_start_ns=self.file_start_ns, file_end_ns=self.file_end_ns,
            file_start=span[0] if span else None, file_end=span[1] if span else None,
            unix_time=is_unix_time(self.t0_ns), start_ns=self.t0_ns, start=self.start_time,
            duration_s=self.duration_s, samples=self.n_samples, topics=self.topics, profile=self.profile,
            joint_names=list(self.joint_names), signals=self.signals, sources=self.sources,
            ambiguous=[dict(c) for c in self.ambiguous], suggested_profiles=[dict(p) for p in self.suggested_profiles],
            gaps=self.gaps, nonfinite=self.nonfinite, problems=self.problems, notes=self.notes,
            truth=self.truth, recorded_meta=self.recorded_meta, integrity=self.integrity,
        )
        return out


UNIX_FROM_NS = 946684800 * 10**9  # 2000-01-01: stamps after it are taken as Unix time


def is_unix_time(ns: int) -> bool:
    """Whether a stamp looks like Unix time (after 2000-01-01) rather than robot/sim time."""
    return ns > UNIX_FROM_NS


def clock_time(ns: int) -> str:
    """ISO-8601 UTC for a Unix-time stamp, else seconds of robot/sim time."""
    if is_unix_time(ns):
        return _dt.datetime.fromtimestamp(ns / 1e9, tz=_dt.UTC).isoformat(timespec="milliseconds")
    return f"{ns / 1e9:.3f} s (sim time, not Unix time)"


def file_size(path) -> int | None:
    """Bytes of a file, or of the files of a folder (a rosbag2 bag); None for stdin."""
    p = Path(path)
    if str(path) == "-" or not p.exists():
        return None
    return sum(f.stat().st_size for f in p.rglob("*") if f.is_file()) if p.is_dir() else p.stat().st_size


def signal_sources(meta: dict) -> dict[str, dict]:
    """Per signal read: the topic (and field, or CSV column) and who placed it."""
    origins = meta.get("signal_origins", {})
    return {s: {"topic": t, "origin": origins.get(s, "default name")} for s, t in meta.get("topics_used", {}).items()}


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


def ambiguity(meta: dict) -> tuple[list[dict], list[str]]:
    """The candidates of the signals left unread (``meta["ambiguous"]``), each with the
    ``topics=`` entry that picks it, and one problem line per signal."""
    choices = [dict(c, mapping=f"{c['signal']}={c['topic']}:{c['field']}") for c in meta.get("ambiguous", [])]
    by_signal: dict[str, list[dict]] = {}
    for c in choices:
        by_signal.setdefault(c["signal"], []).append(c)
    groups: dict[tuple, list[str]] = {}  # signals with the same candidates share one line
    for signal, cands in by_signal.items():
        groups.setdefault(tuple((c["topic"], c["type"], c["why"]) for c in cands), []).append(signal)
    problems = []
    for topics, signals in groups.items():
        listed = ", ".join(f"{topic} ({kind})" for topic, kind, _ in topics)
        why = "" if topics[0][2] == "found by type" else f", {topics[0][2]}"
        problems.append(f"{', '.join(signals)}: {len(topics)} topics could carry {'them' if len(signals) > 1 else 'it'} "
                        f"({listed}{why}); not read until one is chosen")
    return choices, problems


def profile_suggestions(topics: list[dict], used: str | None) -> list[dict]:
    """The built-in profiles (other than ``used``) that read a message type among ``topics``."""
    found = []
    for name in BUILTIN_PROFILES:
        if name == used:
            continue
        profile = load_profile(name)
        types = {normalize_type(t) for t in profile.types}
        found += [{"profile": name, "topic": t["topic"], "type": t["type"], "description": profile.description}
                  for t in topics if normalize_type(str(t.get("type", ""))) in types]
    return found


def summarize(path, robot: RobotModel | None = None, topics: dict | None = None,
              profile: str | None = None) -> LogSummary:
    """Describe a log: size, compression, span, messages, format, start, duration, topics (type,
    count, rate), joints, signals and where each came from, gaps, non-finite samples; signals
    several topics could carry (``ambiguous``, not read) and built-in profiles that read one of
    the file's message types (``suggested_profiles``)."""
    raw = read_raw(path, robot, topics, profile=profile, describe=True)
    meta = raw.meta
    streams = raw.streams
    choices, problems = ambiguity(meta)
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
    notes += meta.get("reader_notes", [])  # fallbacks the reader took, torque conversions
    problems += [f"skipped: {s}" for s in meta.get("skipped", [])]
    recorded = {k: v for k, v in meta.items() if k not in READER_KEYS}
    truth = sorted(set(raw.truth_values) | set(streams["truth"].names if "truth" in streams else ()))
    container = meta.get("container", {})
    fmt = str(meta.get("format", "?"))
    compression = container.get("compression") or (
        "gzip" if fmt.endswith("csv") and str(path).lower().endswith(".gz") else "none")
    return LogSummary(
        size_bytes=file_size(path),
        file_start_ns=container.get("start_ns"),
        file_end_ns=container.get("end_ns"),
        messages=container.get("messages"),
        compression=compression,
        sources=signal_sources(meta),
        profile=meta.get("profile"),
        ambiguous=choices,
        suggested_profiles=profile_suggestions(list(meta.get("topics", [])), meta.get("profile")),
        source=str(meta.get("source", path)),
        format=fmt,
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
