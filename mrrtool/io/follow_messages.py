"""Samples from ROS messages as they arrive (growing MCAP or bag, a live WebSocket server).

A message source (``follow_mcap.McapRecords``, ``follow_mcap.BagRecords``, ``live.LiveSource``)
hands over ``Channel`` s as it learns of them and ``Messages`` (the raw bytes of one channel, in
arrival order); ``MessageSamples`` turns them into the rows ``detect-faults --follow`` runs on
(``follow.Header`` / ``Rows`` / ``BadRow``), as ``read_log`` would for the finished file:

- the signals are found as for files (``topics.topic_map`` then ``discover.resolve``: the default
  topics, else the topics whose type carries them), once the first message has arrived (so that a
  recorder's later channels are seen); messages until then are kept;
- ``sensor_msgs/JointState`` decode by the columnar decoder (``codec.decode_joint_states``, rosbags
  for the rest), ``std_msgs/Float64MultiArray`` commands in the robot's joint order;
- times are ``header.stamp`` (the log time when it is zero), ``t`` in seconds since the first
  sample of the ``dq`` topic (the time base), the joints those of its first message;
- a signal from another topic is interpolated linearly at the time-base samples, as
  ``align.build_log`` does, once a sample at or after that time has arrived (before its first sample
  its first value is held; at the end of the stream, ``flush``, its last);
- a sample lacking a joint's value, or whose time does not increase, is a ``BadRow``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import BadInput
from ..log import MAX_MAGNITUDE
from . import codec
from .discover import resolve, topic_in
from .errors import MissingSignal
from .follow import BadRow, Header, Rows
from .signals import JOINT_STATE, MULTI_ARRAY, normalize_type
from .topics import topic_map

SIGNALS = ("dq", "tau_cmd", "tau_s")
MAX_WAITING = 200_000  # messages kept before the signals' topics are known


@dataclass(frozen=True)
class Channel:
    """A channel of a message source: its key in ``Messages``, topic, type and how it decodes."""

    key: Any
    topic: str
    msgtype: str
    encoding: str  # "cdr" | "ros1"
    deserialize: Callable[[bytes], Any] | None

    @classmethod
    def of(cls, key: Any, topic: str, msgtype: str, encoding: str, deserialize) -> Channel:
        return cls(key, topic, normalize_type(msgtype), encoding, deserialize)


@dataclass
class Messages:
    """Raw messages of one channel, in arrival order, with their log times (ns)."""

    key: Any
    log_ns: list[int] = field(default_factory=list)
    datas: list[bytes] = field(default_factory=list)


class MessageSamples:
    """``Channel`` s and ``Messages`` in, ``Header`` / ``Rows`` / ``BadRow`` out (module docstring).

    Parameters
    ----------
    source : str
        Names the recording or server in messages.
    topics : dict, optional
        ``{signal: "TOPIC[:FIELD]"}`` overrides, as for ``read_log``.
    robot_joints : tuple of str
        The robot's joint order (for ``Float64MultiArray`` commands).
    """

    def __init__(self, source: str, topics: dict[str, str] | None = None, robot_joints: tuple[str, ...] = ()):
        self.source = source
        self.mapping = topic_map({k: v for k, v in (topics or {}).items() if ":" not in k.split("=")[0]} or None)
        self.robot_joints = robot_joints
        self.notes: list[str] = []
        self.reset(keep_time=False)

    def reset(self, keep_time: bool) -> None:
        """Forget the channels (a new recording, or a reconnection: ``keep_time`` keeps ``t``'s origin)."""
        self.channels: dict[Any, Channel] = {}
        self.used: dict[str, tuple[str, str]] | None = None  # signal -> (topic, field)
        self.waiting: list[Messages] = []
        self.joints: tuple[str, ...] | None = None
        self.pending: list[_Block] = []  # time-base samples waiting for the other topics
        self.other: dict[str, _Block] = {}  # signal -> its recent samples, from a topic other than the time base's
        self.early: list[tuple[str, np.ndarray, tuple[str, ...], np.ndarray]] = []
        self.header_sent = False
        self.count = 0
        self.t_prev = -math.inf
        if not keep_time:
            self.t0: int | None = None

    def channel(self, ch: Channel) -> None:
        """A channel the source announced."""
        self.channels[ch.key] = ch

    def messages(self, batch: Messages) -> Iterator[Header | Rows | BadRow]:
        """The rows ``batch`` completes."""
        if batch.key not in self.channels:
            return
        if self.used is None:
            self.waiting.append(batch)
            if not self._resolve():
                if sum(len(b.datas) for b in self.waiting) > MAX_WAITING:
                    raise BadInput(self._missing())
                return
            batches, self.waiting = self.waiting, []
        else:
            batches = [batch]
        for b in batches:
            yield from self._decode(b)
        yield from self._ready(final=False)

    def flush(self) -> Iterator[Header | Rows | BadRow]:
        """At the end of the stream: the time-base samples still waiting for another topic.

        Raises
        ------
        BadInput
            Messages came, but not on topics that carry every signal.
        """
        if self.used is None and self.waiting:
            raise BadInput(self._missing())
        yield from self._ready(final=True)

    # -- which topics --
    def _types(self) -> dict[str, str]:
        return {c.topic: c.msgtype for c in self.channels.values() if c.msgtype in (JOINT_STATE, MULTI_ARRAY)}

    def _resolve(self) -> bool:
        types = self._types()
        try:
            res = resolve(self.mapping, types, self.source, has_robot=bool(self.robot_joints))
        except MissingSignal as err:
            raise BadInput(str(err)) from None
        used = {}
        for s in SIGNALS:
            topic = topic_in(res.mapping[s].topic, types)
            if topic is None:
                return False
            used[s] = (topic, res.mapping[s].field)
        self.used = used
        self.notes += res.notes
        return True

    def _missing(self) -> str:
        types = self._types()
        return (f"{self.source}: expected topics for dq, tau_s (sensor_msgs/JointState, e.g. /joint_states) and "
                f"tau_cmd (e.g. /joint_commands), found {', '.join(f'{t} ({k})' for t, k in types.items()) or 'none'}")

    # -- decoding --
    def _decode(self, batch: Messages) -> Iterator[BadRow]:
        ch = self.channels[batch.key]
        assert self.used is not None
        signals = [(s, fld) for s, (topic, fld) in self.used.items() if topic == ch.topic]
        if not signals:
            return
        base = ch.topic == self.used["dq"][0]
        for t_ns, names, values in self._decoded(ch, batch):
            index = self.count + 1 + np.arange(t_ns.size)
            self.count += t_ns.size
            if not base:
                for s, fld in signals:
                    v = values.get(fld)
                    if v is None:
                        continue
                    if self.joints is None:  # before the time base's first message: kept until its joints are known
                        self.early.append((s, t_ns, names, v))
                    else:
                        self._other(s, t_ns, names, v)
                continue
            if self.joints is None:
                self.joints = tuple(names)
                for s, t, early_names, v in self.early:
                    self._other(s, t, early_names, v)
                self.early = []
            cols = {s: self._columns(names, values.get(fld)) for s, fld in signals}
            missing = next((fld for s, fld in signals if cols[s] is None), None)
            if missing is not None:
                for i in index:
                    yield BadRow(int(i), f"{self.source}: {ch.topic} message {i}: no {missing} value for every "
                                         f"joint of {', '.join(self.joints)}")
                continue
            self.pending.append(_Block(t_ns, index, {s: v for s, v in cols.items() if v is not None}))

    def _other(self, s: str, t_ns: np.ndarray, names: tuple[str, ...], values: np.ndarray) -> None:
        """Samples of a signal from another topic than the time base's (messages lacking a joint are left out)."""
        v = self._columns(names, values)
        if v is None:
            return
        old = self.other.get(s)
        if old is not None:
            t_ns, v = np.concatenate([old.t_ns, t_ns]), np.concatenate([old.values[s], v])
        keep = np.concatenate([[True], np.diff(t_ns) > 0])  # a sample not later than the one before is left out
        self.other[s] = _Block(t_ns[keep], t_ns[keep], {s: v[keep]})

    def _decoded(self, ch: Channel, batch: Messages) -> Iterator[tuple[np.ndarray, tuple[str, ...], dict[str, np.ndarray]]]:
        """(times ns, joint names, {field: (n, K)}) per group of decodable messages sharing names, in order."""
        log_ns = np.asarray(batch.log_ns, dtype=np.int64)
        if ch.msgtype == MULTI_ARRAY:
            for t, raw in zip(log_ns, batch.datas):
                try:
                    data = np.asarray(ch.deserialize(raw).data, dtype=np.float64)  # type: ignore[misc]
                except (ValueError, AttributeError, TypeError):
                    continue
                yield np.array([t]), self.robot_joints[: data.size], {"effort": data[None], "position": data[None]}
            return
        groups = codec.decode_joint_states(codec.RawBatch.from_messages(batch.datas, log_ns), ch.encoding,
                                           ch.deserialize, codec.DecodeReport())
        for g in sorted(groups, key=lambda g: int(g.index[0]) if g.index.size else 0):
            if g.index.size:
                t = np.where(g.stamp_ns != 0, g.stamp_ns, log_ns[g.index])
                yield t, g.names, g.values

    def _columns(self, names: tuple[str, ...], values: np.ndarray | None) -> np.ndarray | None:
        """``values`` (n, K) over ``names`` as (n, J) in the time base's joint order (None: a joint is missing)."""
        assert self.joints is not None
        if values is None:
            return None
        if tuple(names) == self.joints:
            return np.asarray(values, dtype=np.float64)
        where = {n: k for k, n in enumerate(names)}
        if any(j not in where for j in self.joints):
            return None
        return np.asarray(values, dtype=np.float64)[:, [where[j] for j in self.joints]]

    # -- aligning --
    def _ready(self, final: bool) -> Iterator[Header | Rows | BadRow]:
        if self.joints is None or not self.pending:
            return
        assert self.used is not None
        base = _Block.join(self.pending)
        if self.t0 is None:
            self.t0 = int(base.t_ns[0])
        if not self.header_sent:
            self.header_sent = True
            yield Header(self.joints)
        n = base.t_ns.size
        others = [s for s in SIGNALS if self.used[s][0] != self.used["dq"][0]]
        for s in others:
            o = self.other.get(s)
            if o is None or not o.t_ns.size:
                if final:
                    raise BadInput(f"{self.source}: no {s} sample on {self.used[s][0]} before the end")
                return
            if not final:
                n = min(n, int(np.searchsorted(base.t_ns, o.t_ns[-1], side="right")))
        if n == 0:
            return
        values = {s: v[:n] for s, v in base.values.items()}
        t_ns = base.t_ns[:n]
        for s in others:
            o = self.other[s]
            values[s] = _interp(t_ns, o.t_ns, o.values[s])
            k = max(int(np.searchsorted(o.t_ns, t_ns[-1], side="right")) - 1, 0)
            self.other[s] = _Block(o.t_ns[k:], o.index[k:], {s: o.values[s][k:]})
        rest = _Block(base.t_ns[n:], base.index[n:], {s: v[n:] for s, v in base.values.items()})
        self.pending = [rest] if rest.t_ns.size else []
        yield from self._rows(t_ns, base.index[:n], values)

    def _rows(self, t_ns: np.ndarray, index: np.ndarray, values: dict[str, np.ndarray]) -> Iterator[Rows | BadRow]:
        """The samples as ``Rows`` blocks, with a ``BadRow`` for each whose time does not increase or
        whose values are not finite or beyond the physical bounds."""
        assert self.t0 is not None
        t = (t_ns - self.t0) / 1e9
        bad = np.zeros(t.size, dtype=bool)
        why = [""] * t.size
        for s in SIGNALS:
            v = values[s]
            finite = np.isfinite(v).all(axis=1)
            beyond = (np.abs(np.where(np.isfinite(v), v, 0.0)) > MAX_MAGNITUDE[s]).any(axis=1)
            for i in np.flatnonzero((~finite | beyond) & ~bad):
                why[i] = f"{s} is not finite" if not finite[i] else (
                    f"{s} {np.abs(v[i]).max():g} is beyond the physical bound {MAX_MAGNITUDE[s]:g} of a log's values")
            bad |= ~finite | beyond
        prev = np.maximum.accumulate(np.concatenate([[self.t_prev], np.where(bad, -np.inf, t)]))[:-1]
        late = ~bad & ~(t > prev)
        for i in np.flatnonzero(late):
            why[i] = f"time {t[i]:g} s does not increase (previous sample {prev[i]:g} s)"
        bad |= late
        where = self.used["dq"][0] if self.used else ""
        start = 0
        for i in [*np.flatnonzero(bad), t.size]:
            if i > start:
                sl = slice(start, i)
                yield Rows(index[sl], t[sl], values["dq"][sl], values["tau_cmd"][sl], values["tau_s"][sl])
            if i < t.size:
                yield BadRow(int(index[i]), f"{self.source}: {where} message {index[i]}: {why[i]}")
            start = i + 1
        good = t[~bad]
        if good.size:
            self.t_prev = float(good[-1])


@dataclass
class _Block:
    """Samples of one or more signals: times (ns), message numbers, {signal: (n, J)}."""

    t_ns: np.ndarray
    index: np.ndarray
    values: dict[str, np.ndarray]

    @classmethod
    def join(cls, blocks: list[_Block]) -> _Block:
        if len(blocks) == 1:
            return blocks[0]
        return cls(np.concatenate([b.t_ns for b in blocks]), np.concatenate([b.index for b in blocks]),
                   {s: np.concatenate([b.values[s] for b in blocks]) for s in blocks[0].values})


def _interp(t: np.ndarray, ts: np.ndarray, vs: np.ndarray) -> np.ndarray:
    """(n, J): linear interpolation of the samples ``vs`` at ``ts`` to ``t`` (edge values held outside)."""
    x, xp = (t - ts[0]).astype(np.float64), (ts - ts[0]).astype(np.float64)
    return np.column_stack([np.interp(x, xp, vs[:, j]) for j in range(vs.shape[1])])


def add_message(out: list, batches: dict, key: Any, log_ns: int, data: bytes) -> None:
    """Append one message to the ``Messages`` of its channel in ``out`` (one batch per channel and poll)."""
    batch = batches.get(key)
    if batch is None:
        batch = batches[key] = Messages(key)
        out.append(batch)
    batch.log_ns.append(log_ns)
    batch.datas.append(data)
