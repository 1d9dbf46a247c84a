"""Put streams recorded at different rates on one time base and build the JointLog.

A ``Stream`` is one signal as a reader found it: sample times (s, relative to the read's t0) and
an ``(M, K)`` value block with K column names (joint names, base fields, truth channels). The
reference time base is the ``q`` stream's (the joint-state stream), else the first joint signal
present. Continuous signals are interpolated linearly; ``mode`` is held (previous sample);
before a stream's first or after its last sample the edge value is held. Every such choice is
written to ``meta["alignment"]`` (and printed to stderr by the CLI).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import BadInput, listed
from ..log import BASE_FIELDS, JOINT_SIGNALS, SERIES_GROUPS, WRENCH_FIELDS, JointLog
from .errors import NoSignal, UnsortedTimestamps

HELD_SIGNALS = ("mode",)
# meta keys a reader fills in; everything else in meta was recorded and is written back
READER_KEYS = ("source", "format", "topics", "topics_present", "alignment", "time_base",
               "topics_used", "skipped", "message_counts", "reader_notes", "signal_origins", "discovery",
               "profile", "torque_conversion", "container", "joint_columns", "ambiguous")


@dataclass(frozen=True)
class Stream:
    """One signal as a reader found it, on its own sample times.

    Attributes
    ----------
    t : (M,) float64
        Sample times, s from the read's time origin (``RawLog.t0_ns``).
    values : (M, K) float64
        The samples, one column per name, as the file records them: the ``JointLog`` units (rad,
        rad/s, N·m; base m, m, rad; wrench N, N·m) unless a profile says otherwise
        (``torque_side.py`` converts its torques).
    names : tuple of str
        The K column names: joint names, ``BASE_FIELDS``, ``WRENCH_FIELDS`` or truth channels.
    topic : str
        Where the samples came from (topic, CSV columns), for messages and ``meta``.
    """

    t: np.ndarray
    values: np.ndarray
    names: tuple[str, ...]
    topic: str = ""


@dataclass(frozen=True)
class RawLog:
    """What a reader found, before alignment.

    Attributes
    ----------
    streams : dict of str to Stream
        One stream per signal found (``q``, ``tau_cmd``, ``base``, ``truth``...).
    meta : dict
        ``source``, ``format``, recorded metadata and ``topics``: a list of
        ``{"topic", "type", "count", "rate_hz"}`` for everything in the file (used or not); the
        keys a reader fills in are ``READER_KEYS``.
    t0_ns : int
        The time origin of the streams, ns since the Unix epoch (or robot time when not known).
    truth_values : dict
        Recorded scalar ground truth (JSON values), merged into the ``JointLog``'s ``truth``.
    """

    streams: dict[str, Stream]
    meta: dict
    t0_ns: int = 0
    truth_values: dict = field(default_factory=dict)


def prepare(stream: Stream, signal: str, source: str, sort: bool, notes: list[str]) -> Stream:
    """Check a stream's timestamps; with ``sort`` repair decreasing/duplicate ones and say so."""
    t = stream.t
    steps = np.diff(t)
    if steps.size and np.any(steps <= 0):
        bad = int(np.sum(steps <= 0))
        k = int(np.argmax(steps <= 0)) + 1
        if not sort:
            kind = "duplicate" if steps[k - 1] == 0 else "decreasing"
            raise UnsortedTimestamps(
                f"{source}: {signal} ({stream.topic}): {bad} {kind} timestamps "
                f"(first at sample {k}, t={t[k]:.6f} s after t={t[k - 1]:.6f} s)"
            )
        order = np.argsort(t, kind="stable")
        t_sorted = t[order]
        keep = np.concatenate([[True], np.diff(t_sorted) > 0])
        notes.append(
            f"{signal} ({stream.topic}): sorted {bad} out-of-order samples, "
            f"dropped {int((~keep).sum())} duplicate timestamps"
        )
        stream = Stream(t_sorted[keep], stream.values[order][keep], stream.names, stream.topic)
    return stream


def resample(stream: Stream, t_ref: np.ndarray, hold: bool) -> np.ndarray:
    """Values of ``stream`` at ``t_ref``: linear interpolation, or previous-sample hold."""
    if stream.t.shape == t_ref.shape and np.array_equal(stream.t, t_ref):
        return stream.values
    if hold:
        idx = np.clip(np.searchsorted(stream.t, t_ref, side="right") - 1, 0, stream.t.size - 1)
        return stream.values[idx]
    out = np.empty((t_ref.size, stream.values.shape[1]))
    for k in range(stream.values.shape[1]):
        out[:, k] = np.interp(t_ref, stream.t, stream.values[:, k])
    return out


def build_log(raw: RawLog, joint_order: tuple[str, ...] | None = None, sort: bool = False, *,
              fresh: bool = False, drop_incomplete_joints: bool = False) -> JointLog:
    """Align the streams found in one file into a JointLog (see module docstring).

    ``fresh``: the streams' arrays were allocated by the reader for this log alone (``read_log``),
    so the log keeps them (``JointLog.adopt``: made read-only, not copied); otherwise they are
    copied, as a caller's arrays always are.

    ``drop_incomplete_joints``: a joint that some joint signal lacks, or whose samples are not all
    finite (empty CSV cells, NaN gaps), is left out of the log with a note in ``meta["alignment"]``
    naming the joint, the signal and what was found, instead of refusing the log — for analyses
    that treat each joint from its own signals (distributed fault detection, sec. 5.3).
    """
    source = raw.meta.get("source", "log")
    try:
        return _build(raw.streams, source, raw.meta, raw.t0_ns, joint_order, sort, raw.truth_values, fresh,
                      drop_incomplete_joints)
    except BadInput as err:
        if str(err).startswith(source):
            raise
        raise BadInput(f"{source}: {err}") from None


def _build(streams, source, meta, t0_ns, joint_order, sort, truth_values, fresh, drop_incomplete) -> JointLog:
    notes: list[str] = list(meta.get("alignment", []))
    streams = {s: prepare(st, s, source, sort, notes) for s, st in streams.items()}
    if drop_incomplete:
        streams, joint_order = _complete_joints(streams, joint_order, notes)
    elif meta.get("format") == "csv":
        _check_joint_sets(streams, source)
    joint_streams = {s: st for s, st in streams.items() if s in JOINT_SIGNALS}
    ref_name = "q" if "q" in joint_streams else next(iter(joint_streams), None)
    if ref_name is None:
        ref_name = next(iter(streams), None)
    if ref_name is None:
        present = ", ".join(t["topic"] for t in meta.get("topics", [])) or "none"
        raise NoSignal(f"{source}: no recognised signal in the file (topics/columns present: {present})")
    ref = streams[ref_name]
    names = _joint_names(joint_streams, joint_order)
    fields: dict = {}
    for signal, st in streams.items():
        expected = {"base": BASE_FIELDS, "wrench": WRENCH_FIELDS}.get(signal)
        if signal in JOINT_SIGNALS:
            st = _reorder(st, names)
        elif expected is not None:
            st = _reorder(st, expected)
        values = resample(st, ref.t, hold=signal in HELD_SIGNALS)
        if values is not st.values:
            how = "held (previous sample)" if signal in HELD_SIGNALS else "interpolated linearly"
            rate = st.t.size / max(st.t[-1] - st.t[0], 1e-12) if st.t.size > 1 else 0.0
            notes.append(f"{signal} ({st.topic}, {st.t.size} samples, ~{rate:.0f} Hz): {how} onto {ref_name}'s time base")
            outside = int(np.sum((ref.t < st.t[0]) | (ref.t > st.t[-1])))
            if outside:
                notes.append(f"{signal}: {outside} samples outside its recorded span, edge value held")
        if signal in SERIES_GROUPS:
            fields[signal] = {n: values[:, k].copy() for k, n in enumerate(st.names)}
        else:
            fields[signal] = values
    truth = dict(fields.pop("truth", {}))
    truth.update(truth_values)
    meta = dict(meta, alignment=notes, time_base=f"{ref_name} ({ref.topic})")
    make = JointLog.adopt if fresh else JointLog
    return make(t=ref.t, joint_names=names, truth=truth, meta=meta, t0_ns=t0_ns, **fields)


def _check_joint_sets(streams: dict[str, Stream], source: str) -> None:
    """A canonical CSV names each signal's joints column by column, so the sets can disagree."""
    sets = {s: set(st.names) for s, st in streams.items() if s in JOINT_SIGNALS}
    if len({frozenset(v) for v in sets.values()}) > 1:
        detail = "; ".join(f"{s}: {sorted(v)}" for s, v in sets.items())
        raise BadInput(f"{source}: joint-name mismatch between signals ({detail})")


def _complete_joints(streams: dict[str, Stream], joint_order, notes: list[str]):
    """The streams restricted to the joints every joint signal carries with finite samples only,
    and ``joint_order`` restricted likewise; one note per joint left out. When no joint is
    complete nothing is left out (the usual errors then name the problem)."""
    joint_streams = {s: st for s, st in streams.items() if s in JOINT_SIGNALS}
    names = list(dict.fromkeys(n for st in joint_streams.values() for n in st.names))
    why = {n: _incomplete(n, joint_streams) for n in names}
    keep = tuple(n for n in names if why[n] is None)
    if not keep or len(keep) == len(names):
        return streams, joint_order
    for n in names:
        if why[n] is not None:
            notes.append(f"joint {n} left out: {why[n]}")
    out = dict(streams)
    for s, st in joint_streams.items():
        idx = [st.names.index(n) for n in keep]
        out[s] = Stream(st.t, st.values[:, idx], keep, st.topic)
    order = None if joint_order is None else tuple(n for n in joint_order if n in keep)
    return out, order


def _incomplete(name: str, joint_streams: dict[str, Stream]) -> str | None:
    """Why joint ``name``'s signals cannot make a log (None when they can)."""
    for signal, st in joint_streams.items():
        if name not in st.names:
            return f"no {signal} for it (the {signal} signal has joints {list(st.names)})"
        bad = ~np.isfinite(st.values[:, st.names.index(name)])
        if bad.any():
            k = int(np.argmax(bad))
            return (f"its {signal} has {int(bad.sum())} empty or non-finite samples of {bad.size} "
                    f"(first at t={st.t[k]:.6f} s, sample {k})")
    return None


def _joint_names(joint_streams, joint_order) -> tuple[str, ...]:
    if joint_order:
        return tuple(joint_order)
    first = joint_streams.get("q") or next(iter(joint_streams.values()), None)
    return first.names if first is not None else ()


def _reorder(st: Stream, names: tuple[str, ...]) -> Stream:
    if st.names == tuple(names):
        return st
    missing = [n for n in names if n not in st.names]
    if missing:
        raise BadInput(
            f"joint-name mismatch: {st.topic} carries {listed(st.names)} but {listed(missing)} "
            f"are expected (joints {listed(names)}); use a robot file whose joints are the log's "
            "(`mrrtool robot from-urdf URDF -o robot.toml` makes one from the arm's URDF)"
        )
    idx = [st.names.index(n) for n in names]
    return Stream(st.t, st.values[:, idx], tuple(names), st.topic)
