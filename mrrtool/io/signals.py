"""From messages to signals: the one place that knows which message field feeds which JointLog
signal, for every reader (ROS1 bags, rosbag2, JSON MCAP).

Per signal (``topics.py`` maps signals to topics):

- ``q``/``dq``/``tau_s``/``tau_cmd``/``q_des``/``mode``/``truth``: ``sensor_msgs/JointState``, the
  mapped field (position / velocity / effort), columns named by the message's joint names (matched
  by name, so topics may list joints in different orders and a message whose names change
  mid-stream still lands in the right columns). Messages whose ``name`` array is empty carry their
  values by position: ``JointNaming`` names them (the robot's joints, the profile's ``joints``, the
  built-in robot the log records, else ``joint1..N``, noted) — ``name_positional``. ``tau_cmd``,
  ``q_des`` and ``mode`` may also be
  ``std_msgs/Float64MultiArray`` in the robot's joint order (needs ``robot``).
  ``q_des`` may also be a ``trajectory_msgs/JointTrajectory`` (first point) or a
  ``control_msgs/JointTrajectoryControllerState`` (its reference point); joint signals may come
  from a ``control_msgs/DynamicJointState`` interface or from a fixed-size array of a message
  without joint names (``franka_msgs/FrankaState``: ``q``, ``dq``, ``q_d``, ``tau_J``, ``tau_J_d``).
- ``base``: ``nav_msgs/Odometry`` (also ``PoseStamped``, ``PoseWithCovarianceStamped``,
  ``TransformStamped``): x, y and the yaw of the orientation quaternion (``quat_to_yaw``), in [-π, π].
- ``wrench``: ``geometry_msgs/WrenchStamped`` (fx fy fz tx ty tz).
- ``meta``: ``std_msgs/String`` with JSON ``{"truth": {...}, "meta": {...}, "t0_ns": int}``.

Messages are ROS objects (rosbags) or JSON dicts with the same field names (message type
``"json"``, ``"json-array"`` for ``{"data": [...]}``). Times are ``header.stamp`` when non-zero,
else the container's log time. ``t0_ns`` is the recorded ``t0_ns`` of the meta message when
present (so a written log reads back on its own time base), else the first time of the ``q``
stream, else the earliest stream's (``choose_t0``).

The readers call these per topic: ``ros_read.read_container`` (ROS1, rosbag2) and
``mcap_json.read_mcap_json``.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import BadInput
from ..log import BASE_FIELDS, JOINT_SIGNALS, WRENCH_FIELDS
from ..profiles import Profile
from ..robot import BUILTIN, RobotModel, load_robot
from . import codec
from .align import Stream
from .errors import JointCountMismatch, JointOrderUnknown, TopicNotFound, one_line
from .topics import Source

JOINT_STATE = "sensor_msgs/msg/JointState"
MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"
STRING = "std_msgs/msg/String"
ODOMETRY = "nav_msgs/msg/Odometry"
WRENCH = "geometry_msgs/msg/WrenchStamped"
TRANSFORM = "geometry_msgs/msg/TransformStamped"
JOINT_TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
CONTROLLER_STATE = "control_msgs/msg/JointTrajectoryControllerState"
DYNAMIC_JOINT_STATE = "control_msgs/msg/DynamicJointState"
BASE_TYPES = {  # type -> path to the geometry_msgs/Pose (or Transform)
    ODOMETRY: ("pose", "pose"),
    "geometry_msgs/msg/PoseStamped": ("pose",),
    "geometry_msgs/msg/PoseWithCovarianceStamped": ("pose", "pose"),
    TRANSFORM: ("transform",),
}
WRENCH_TYPES = {WRENCH: ("wrench",)}
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")  # a base from a chain of them: tf_read.base_from_tf
#: the signals a message type carries when a signal's default topic is absent (``discover.py``);
#: a Float64MultiArray is a command or a reference by its topic name (``discover.py``)
CARRIERS: dict[str, tuple[str, ...]] = {
    JOINT_STATE: ("q", "dq", "tau_s"),
    **{t: ("base",) for t in BASE_TYPES},
    WRENCH: ("wrench",),
    MULTI_ARRAY: ("tau_cmd", "q_des"),
    JOINT_TRAJECTORY: ("q_des",),
    CONTROLLER_STATE: ("q_des",),
}
#: joint names of message types that carry fixed-size joint arrays without names
#: (franka_ros names its joints <arm_id>_joint1..7, arm_id "panda" by default)
FIXED_JOINT_NAMES = {"franka_msgs/msg/FrankaState": tuple(f"panda_joint{i}" for i in range(1, 8))}
JOINT_FIELDS = codec.FIELDS
FIELD_ERRORS = (KeyError, AttributeError, TypeError, ValueError, IndexError)  # a message lacks a field

SignalRequest = tuple[str, Source]  # (signal, where it comes from)


@dataclass
class Samples:
    """One decoded signal: absolute times (ns), column names and an ``(M, K)`` value block."""

    t_ns: np.ndarray
    names: tuple[str, ...]
    values: np.ndarray


@dataclass
class Recorded:
    """What a ``/mrrtool/meta`` document recorded: metadata, scalar truth and ``t0_ns``."""

    meta: dict
    truth: dict
    t0_ns: int | None

    @classmethod
    def from_doc(cls, doc: dict) -> Recorded:
        meta, truth, t0 = doc.get("meta"), doc.get("truth"), doc.get("t0_ns")
        return cls(dict(meta) if isinstance(meta, dict) else {}, dict(truth) if isinstance(truth, dict) else {},
                   t0 if isinstance(t0, int) and not isinstance(t0, bool) else None)


def choose_t0(found: dict[str, Samples], recorded: int | None) -> int:
    """The read's time origin (ns): the recorded ``t0_ns``, else the first ``q`` time, else the earliest."""
    if recorded is not None:
        return int(recorded)
    if "q" in found and found["q"].t_ns.size:
        return int(found["q"].t_ns[0])
    firsts = [int(f.t_ns.min()) for f in found.values() if f.t_ns.size]
    return min(firsts) if firsts else 0


def streams_from_samples(found: dict[str, Samples], found_topic: dict[str, str], t0: int) -> dict[str, Stream]:
    """Streams in seconds from ``t0``; signals of one topic share one time array."""
    streams, times = {}, {}
    for signal, f in found.items():
        if id(f.t_ns) not in times:
            times[id(f.t_ns)] = (f.t_ns - t0) / 1e9
        streams[signal] = Stream(times[id(f.t_ns)], f.values, f.names, found_topic[signal])
    return streams


def joint_columns_from_messages(msgs: Sequence[Any], log_ns: np.ndarray, report: codec.DecodeReport
                                ) -> codec.JointStateColumns:
    """JointState-like messages (ROS objects or JSON dicts with ``name``, ``position``, ...,
    ``header.stamp``) into columns, matched by joint name (by position when ``name`` is empty)."""
    by_key: dict[tuple, list] = {}
    for i, m in enumerate(msgs):
        try:
            names = tuple(str(n) for n in get_field(m, "name"))
            arrays = [np.asarray(m.get(f, []) if isinstance(m, dict) else getattr(m, f), dtype=np.float64).reshape(-1)
                      for f in JOINT_FIELDS]
            names, vals = codec.message_row(names, arrays, report)
        except (KeyError, AttributeError, TypeError, ValueError) as err:
            report.undecodable += 1
            report.first_error = report.first_error or one_line(err)
            continue
        by_key.setdefault((names, tuple(sorted(vals))), []).append((i, stamp_ns(m, 0), vals))
        report.per_message += 1
    asm = codec.Assembler(len(msgs))
    asm.add(np.asarray(log_ns, dtype=np.int64), codec.groups_from_rows(by_key))
    return asm.finish()


def report_notes(topic: str, report: codec.DecodeReport, skipped: list[str]) -> None:
    """What the JointState decoder left out, as ``meta["skipped"]`` lines."""
    if report.undecodable:
        skipped.append(f"{topic}: {report.undecodable} messages could not be decoded ({report.first_error})")
    for f, n in report.bad_arrays.items():
        skipped.append(f"{topic}: {n} messages have a {f} array whose length differs from their name list "
                       "(without names: from their position array); ignored")


@dataclass
class JointNaming:
    """Where the joints of JointState messages that carry no names (an empty ``name`` array) get
    their names, in this order:

    1. the robot model given (``robot``): its joints, in order; a message count of values other
       than its joint count raises ``JointCountMismatch`` (with ``describe``: noted in ``skipped``
       and the generic names used, so that ``inspect`` still describes the file);
    2. the profile's ``joints``, when as many;
    3. the built-in robot the log's recorded metadata names (``recorded_robot``), when as many;
    4. ``joint1..N``, said in ``notes`` (the reader's ``meta["reader_notes"]``).

    A topic whose other messages do name their joints (mixed) takes sources 1-3 only: generic
    names would never match the named joints, so without one of them the unnamed messages are
    left out (noted in ``skipped``).
    """

    source: str = ""
    robot: RobotModel | None = None
    profile: Profile | None = None
    recorded_robot: str | None = None
    describe: bool = False
    notes: list[str] = field(default_factory=list)

    def names_for(self, topic: str, widths: tuple[int, ...], mixed: bool, skipped: list[str]
                  ) -> tuple[tuple[str, ...] | None, str]:
        """The names of the values of ``topic``'s unnamed messages (``widths``: how many values
        they carry), and where the names came from; ``(None, why)`` when they cannot be named."""
        width = max(widths)
        carried = _counts(widths)
        if self.robot is not None:
            n = self.robot.n_joints
            if set(widths) == {n}:
                return tuple(self.robot.joint_names), f"robot {self.robot.name}"
            detail = (f"{topic}: JointState messages without joint names carry {carried} values, but robot "
                      f"{self.robot.name} has {n} joints ({', '.join(self.robot.joint_names)}); expected {n} "
                      "values per message")
            if not self.describe:
                raise JointCountMismatch(f"{self.source}: {detail}" if self.source else detail)
            _once(skipped, detail)
        elif len(widths) == 1:
            if self.profile is not None and len(self.profile.joints) == width:
                return self.profile.joints, f"profile {self.profile.name}"
            recorded = self._recorded()
            if recorded is not None and recorded.n_joints == width:
                return tuple(recorded.joint_names), f"robot {recorded.name}, which the log records"
        if mixed:
            return None, "no robot model, profile or recorded robot with that many joints names them"
        return tuple(f"joint{i}" for i in range(1, width + 1)), ""

    def _recorded(self) -> RobotModel | None:
        if self.recorded_robot not in BUILTIN:
            return None
        return load_robot(self.recorded_robot)

    def note(self, text: str) -> None:
        _once(self.notes, text)


def _once(lines: list[str], text: str) -> None:
    """Append ``text`` unless it is there (a topic's columns are named once per signal read)."""
    if text not in lines:
        lines.append(text)


def _counts(widths: tuple[int, ...]) -> str:
    """``(7,)`` -> ``"7"``, ``(7, 9)`` -> ``"7 or 9"``."""
    return " or ".join(str(w) for w in widths) if len(widths) < 3 else f"{widths[0]} to {widths[-1]}"


def name_positional(cols: codec.JointStateColumns, topic: str, naming: JointNaming | None,
                    skipped: list[str]) -> codec.JointStateColumns:
    """``cols`` with the ``Slot`` columns of messages that name no joints given joint names
    (``JointNaming``), merged by name with the columns of the topic's named messages, if any."""
    slots = [k for k, n in enumerate(cols.names) if codec.is_slot(n)]
    if not slots or cols.unnamed is None:
        return cols
    naming = naming if naming is not None else JointNaming()
    unnamed = cols.unnamed
    mixed = not bool(unnamed.all())
    names, how = naming.names_for(topic, cols.widths, mixed, skipped)
    slot_set = set(slots)
    named = [k for k in range(len(cols.names)) if k not in slot_set]
    m, u = unnamed.size, int(unnamed.sum())
    if names is None:  # mixed, and nothing names the unnamed messages' values
        keep = ~unnamed
        _once(skipped, f"{topic}: {u} of {m} JointState messages name no joints while the others name theirs; "
                       f"left out ({how})")
        return codec.JointStateColumns(cols.stamp_ns[keep], cols.log_ns[keep], tuple(cols.names[k] for k in named),
                                       {f: v[keep][:, named] for f, v in cols.values.items()},
                                       {f: c[keep] for f, c in cols.carried.items()})
    width = max(cols.widths)
    shown = ", ".join(names) if len(names) <= 12 else f"{', '.join(names[:12])}, ..."
    if how:
        naming.note(f"{topic}: {'' if not mixed else f'{u} of {m} '}JointState messages name no joints; their {width} "
                    f"values are read by position as the joints of {how} ({shown})")
    else:
        naming.note(f"{topic}: JointState messages name no joints; their {width} values are named joint1..joint{width} "
                    "by position (no robot model, profile or recorded robot names them: a robot model with "
                    f"{width} joints gives the real names)")
    out_names = [cols.names[k] for k in named]
    source_cols: list[tuple[int | None, int | None]] = [(k, None) for k in named]
    for k in slots:
        name = names[codec.slot_position(cols.names[k]) - 1]
        if name in out_names:
            j = out_names.index(name)
            source_cols[j] = (source_cols[j][0], k)
        else:
            out_names.append(name)
            source_cols.append((None, k))
    if not named and [s for _, s in source_cols] == list(range(len(cols.names))):
        values = cols.values  # slots in column order: a rename, no copy
    else:
        values = {f: _merged(v, source_cols, unnamed) for f, v in cols.values.items()}
    return codec.JointStateColumns(cols.stamp_ns, cols.log_ns, tuple(out_names), values, cols.carried)


def _merged(v: np.ndarray, source_cols: list[tuple[int | None, int | None]], unnamed: np.ndarray) -> np.ndarray:
    """One field's columns: a named column, a slot column, or the slot's value on the unnamed
    messages and the named column's on the others."""
    out = np.empty((v.shape[0], len(source_cols)))
    for j, (named, slot) in enumerate(source_cols):
        if slot is None:
            out[:, j] = v[:, named]
        elif named is None:
            out[:, j] = v[:, slot]
        else:
            out[:, j] = np.where(unnamed, v[:, slot], v[:, named])
    return out


def joint_state_signals(cols: codec.JointStateColumns, signals: Iterable[SignalRequest], topic: str,
                        skipped: list[str], naming: JointNaming | None = None) -> dict[str, Samples]:
    """The signals mapped to one JointState topic, from its columns (``TopicNotFound`` for a field
    a JointState does not have); messages without joint names are named by ``naming``."""
    out: dict[str, Samples] = {}
    if cols.stamp_ns.size == 0:
        return out
    signals = list(signals)
    if any(signal != "meta" for signal, _ in signals):
        cols = name_positional(cols, topic, naming, skipped)
    t_ns = np.where(cols.stamp_ns != 0, cols.stamp_ns, cols.log_ns)
    for signal, src in signals:
        if signal == "meta":
            skipped.append(f"meta: {topic} is a JointState, expected std_msgs/String JSON")
            continue
        fld = src.field
        if fld not in JOINT_FIELDS:
            raise TopicNotFound("", signal, f"{topic}:{fld}",
                                f"JointState has no field {fld!r}; use one of {', '.join(JOINT_FIELDS)}")
        if fld not in cols.values or not cols.carried[fld].any():
            skipped.append(f"{signal}: {topic} carries no {fld} values")
            continue
        carried = cols.carried[fld]
        values = cols.values[fld]
        if carried.all():
            out[signal] = Samples(t_ns, cols.names, values)
        else:
            skipped.append(f"{signal}: {topic}: {int((~carried).sum())} of {carried.size} messages carry no {fld}; left out")
            out[signal] = Samples(t_ns[carried], cols.names, values[carried])
    return out


def message_signals(signals: Iterable[SignalRequest], msgtype: str, msgs: Sequence[Any], log_ns: np.ndarray,
                    robot: RobotModel | None, topic: str, source: str, skipped: list[str]
                    ) -> tuple[dict[str, Samples], dict | None]:
    """The (non-JointState) signals mapped to one topic: ({signal: Samples}, meta document or None)."""
    out: dict[str, Samples] = {}
    meta_doc = None
    for signal, src in signals:
        if signal == "meta":
            meta_doc = meta_document(msgtype, msgs, topic, skipped)
            continue
        block = message_signal(signal, msgtype, msgs, log_ns, robot, topic, source, skipped, src.field)
        if block is not None:
            out[signal] = block
    return out, meta_doc


def meta_document(msgtype: str, msgs: Sequence[Any], topic: str, skipped: list[str]) -> dict | None:
    """The last JSON object of a ``std_msgs/String`` meta topic."""
    if msgtype != STRING and msgtype != "json":
        skipped.append(f"meta: {topic} is {msgtype}, expected std_msgs/String")
        return None
    for msg in reversed(msgs):
        try:
            doc = json.loads(get_field(msg, "data"))
        except (ValueError, TypeError, KeyError, AttributeError) as err:
            skipped.append(f"meta: {topic}: not JSON ({one_line(err)})")
            return None
        if isinstance(doc, dict):
            return doc
    return None


def normalize_type(name: str) -> str:
    """A ROS message type name in rosbags' form: ``nav_msgs/Odometry`` -> ``nav_msgs/msg/Odometry``."""
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 and all(parts) else name


def get_field(obj: Any, *path: str) -> Any:
    """``obj.a.b`` or ``obj["a"]["b"]`` (ROS objects and JSON dicts alike)."""
    for p in path:
        obj = obj[p] if isinstance(obj, dict) else getattr(obj, p)
    return obj


def _has(obj: Any, *path: str) -> bool:
    try:
        get_field(obj, *path)
    except (KeyError, AttributeError, TypeError):
        return False
    return True


def stamp_ns(msg: Any, log_ns: int) -> int:
    """``header.stamp`` in ns, or ``log_ns`` when it is missing, zero or out of range."""
    try:
        st = get_field(msg, "header", "stamp")
        sec = get_field(st, "sec")
        nsec = get_field(st, "nanosec") if not isinstance(st, dict) or "nanosec" in st else st.get("nsec", 0)
        ns = int(sec) * 1_000_000_000 + int(nsec)
    except (AttributeError, KeyError, TypeError, ValueError, OverflowError):  # e.g. JSON "sec": "x"
        return log_ns
    return ns if 0 < ns < 2**63 else log_ns


def quat_to_yaw(x, y, z, w) -> np.ndarray:
    """Yaw (rad, in [-π, π]) of a quaternion, vectorised.

    The Z-Y-X yaw ``atan2(2(wz + xy), 1 - 2(y² + z²))`` in general; for a pure-yaw quaternion
    (x = y = 0, what planar odometry publishes) the equivalent, better-conditioned and
    scale-invariant ``2·atan2(z, w)``, wrapped into [-π, π].
    """
    x, y, z, w = (np.asarray(v, dtype=np.float64) for v in (x, y, z, w))
    general = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    pure = 2.0 * np.arctan2(z, w)
    pure = np.where(pure > np.pi, pure - 2 * np.pi, np.where(pure < -np.pi, pure + 2 * np.pi, pure))
    return np.where((x == 0) & (y == 0), pure, general)


def message_signal(signal: str, msgtype: str, msgs: Sequence[Any], log_ns: np.ndarray, robot: RobotModel | None,
                   topic: str, source: str, skipped: list[str], field: str = "") -> Samples | None:
    """One non-JointState, non-meta signal from decoded messages (None, noted in ``skipped``,
    when the topic's type does not carry it). ``field`` is the mapped message field: the
    interface of a DynamicJointState, the point of a controller state (``reference``,
    ``feedback``, ``error``; ROS1 ``desired``, ``actual``), the array of a message with
    fixed-size joint arrays (FrankaState ``q``, ``tau_J``, ...)."""
    if not msgs:
        return None
    t_ns = np.array([stamp_ns(m, int(lt)) for m, lt in zip(msgs, log_ns)], dtype=np.int64)
    if signal == "base":
        return _base_signal(msgtype, msgs, t_ns, topic, skipped)
    if signal == "wrench":
        return _wrench_signal(msgtype, msgs, t_ns, topic, skipped)
    if signal in JOINT_SIGNALS and msgtype in (MULTI_ARRAY, "json-array"):
        return _array_signal(signal, msgtype, msgs, log_ns, robot, topic, source, skipped)
    if signal in JOINT_SIGNALS and msgtype in (JOINT_TRAJECTORY, CONTROLLER_STATE):
        return _trajectory_signal(signal, msgtype, msgs, t_ns, field, topic, skipped)
    if signal in JOINT_SIGNALS and msgtype == DYNAMIC_JOINT_STATE:
        return _dynamic_signal(signal, msgs, t_ns, field, topic, skipped)
    if signal in JOINT_SIGNALS and field and _has(msgs[0], field) and np.ndim(get_field(msgs[0], field)) == 1:
        return _fixed_array_signal(signal, msgtype, msgs, t_ns, field, robot, topic, source, skipped)
    skipped.append(f"{signal}: {topic} is {msgtype}, which does not carry {signal}")
    return None


def _named_rows(signal: str, msgs: Sequence[Any], t_ns: np.ndarray, row: Callable[[Any], tuple[tuple, list]],
                topic: str, skipped: list[str]) -> Samples | None:
    """Rows ``row(msg) -> (joint names, values)``; messages whose names differ from the first
    usable message's are left out (and noted), like messages lacking a field."""
    names: tuple | None = None
    keep, vals = [], []
    for i, m in enumerate(msgs):
        try:
            n, raw = row(m)
            arr = np.asarray(raw, dtype=np.float64)
        except FIELD_ERRORS:
            continue
        if arr.shape != (len(n),) or not n or (names is not None and n != names):
            continue
        names = names or n
        keep.append(i)
        vals.append(arr)
    if len(keep) < len(msgs):
        skipped.append(f"{signal}: {topic}: {len(msgs) - len(keep)} of {len(msgs)} messages lack the expected "
                       "fields or name other joints; left out")
    if names is None:
        return None
    return Samples(t_ns[np.asarray(keep)], tuple(str(n) for n in names), np.vstack(vals))


def _trajectory_signal(signal: str, msgtype: str, msgs: Sequence[Any], t_ns: np.ndarray, field: str,
                       topic: str, skipped: list[str]) -> Samples | None:
    """Positions of a ``JointTrajectory``'s first point (at its header stamp plus the point's
    time_from_start) or of one point of a ``JointTrajectoryControllerState`` (the reference —
    ROS1 ``desired`` — unless ``field`` names another)."""
    if msgtype == JOINT_TRAJECTORY:
        def row(m):
            point = get_field(m, "points")[0]
            return tuple(get_field(m, "joint_names")), get_field(point, "positions")

        def offset(m):
            d = get_field(m, "points")[0].time_from_start
            return int(d.sec) * 1_000_000_000 + int(getattr(d, "nanosec", getattr(d, "nsec", 0)))

        shift = []
        for m in msgs:
            try:
                shift.append(offset(m))
            except FIELD_ERRORS:
                shift.append(0)
        t_ns = t_ns + np.asarray(shift, dtype=np.int64)
    else:
        point_name = field if field in ("reference", "feedback", "error", "desired", "actual") else (
            "reference" if _has(msgs[0], "reference") else "desired")

        def row(m):
            return tuple(get_field(m, "joint_names")), get_field(m, point_name, "positions")

    return _named_rows(signal, msgs, t_ns, row, topic, skipped)


def _dynamic_signal(signal: str, msgs: Sequence[Any], t_ns: np.ndarray, field: str, topic: str,
                    skipped: list[str]) -> Samples | None:
    """One state interface (``field``: position, velocity, effort) of a ``DynamicJointState``."""
    def row(m):
        names = tuple(get_field(m, "joint_names"))
        values = []
        for iv in get_field(m, "interface_values"):
            interfaces = list(get_field(iv, "interface_names"))
            values.append(get_field(iv, "values")[interfaces.index(field)])
        return names, values

    return _named_rows(signal, msgs, t_ns, row, topic, skipped)


def _fixed_array_signal(signal: str, msgtype: str, msgs: Sequence[Any], t_ns: np.ndarray, field: str,
                        robot: RobotModel | None, topic: str, source: str, skipped: list[str]) -> Samples | None:
    """A joint signal from a fixed-size array field of a message without joint names (FrankaState's
    ``q``, ``tau_J``, ...): the robot's joint names when it has that many joints, else the type's
    own (``FIXED_JOINT_NAMES``)."""
    width = len(get_field(msgs[0], field))
    if robot is not None and robot.n_joints == width:
        names = tuple(robot.joint_names)
    elif len(FIXED_JOINT_NAMES.get(msgtype, ())) == width:
        names = FIXED_JOINT_NAMES[msgtype]
    else:
        raise JointOrderUnknown(f"{source}: {signal}: {topic}:{field} ({msgtype}) carries {width} values "
                                "without joint names")
    return _named_rows(signal, msgs, t_ns, lambda m: (names, get_field(m, field)), topic, skipped)


def _base_signal(msgtype: str, msgs: Sequence[Any], t_ns: np.ndarray, topic: str, skipped: list[str]) -> Samples | None:
    pose_path = BASE_TYPES.get(msgtype)
    if pose_path is None and msgtype == "json":
        pose_path = ("transform",) if _has(msgs[0], "transform") else (
            ("pose", "pose") if _has(msgs[0], "pose", "pose") else ("pose",))
    if pose_path is None:
        skipped.append(f"base: {topic} is {msgtype}, expected nav_msgs/Odometry or a Pose(Stamped) type")
        return None

    def pose_row(m):
        p = get_field(m, *pose_path)
        if pose_path == ("transform",):
            pos, ori = get_field(p, "translation"), get_field(p, "rotation")
        else:
            pos, ori = get_field(p, "position"), get_field(p, "orientation")
        return [get_field(pos, "x"), get_field(pos, "y"), get_field(ori, "x"), get_field(ori, "y"),
                get_field(ori, "z"), get_field(ori, "w")]

    keep, vals = _rows(msgs, pose_row, 6, "base", topic, skipped)
    if vals is None:
        return None
    yaw = quat_to_yaw(vals[:, 2], vals[:, 3], vals[:, 4], vals[:, 5])
    return Samples(t_ns[keep], BASE_FIELDS, np.column_stack([vals[:, 0], vals[:, 1], yaw]))


def _wrench_signal(msgtype: str, msgs: Sequence[Any], t_ns: np.ndarray, topic: str, skipped: list[str]) -> Samples | None:
    wpath = WRENCH_TYPES.get(msgtype) or (("wrench",) if msgtype == "json" else None)
    if wpath is None:
        skipped.append(f"wrench: {topic} is {msgtype}, expected geometry_msgs/WrenchStamped")
        return None

    def wrench_row(m):
        w = get_field(m, *wpath)
        f, tq = get_field(w, "force"), get_field(w, "torque")
        return [get_field(f, "x"), get_field(f, "y"), get_field(f, "z"),
                get_field(tq, "x"), get_field(tq, "y"), get_field(tq, "z")]

    keep, vals = _rows(msgs, wrench_row, 6, "wrench", topic, skipped)
    return None if vals is None else Samples(t_ns[keep], WRENCH_FIELDS, vals)


def _array_signal(signal: str, msgtype: str, msgs: Sequence[Any], log_ns: np.ndarray, robot: RobotModel | None,
                  topic: str, source: str, skipped: list[str]) -> Samples | None:
    """A joint signal from ``Float64MultiArray`` (or JSON ``{"data": [...]}``) in the robot's joint order."""
    if signal in ("q", "dq", "tau_s"):
        skipped.append(f"{signal}: {topic} is {msgtype}; joint states need sensor_msgs/JointState")
        return None
    if robot is None:
        raise JointOrderUnknown(f"{source}: {signal}: {topic} is std_msgs/Float64MultiArray, which carries no "
                                "joint names")
    names = tuple(robot.joint_names)
    keep, _ = _rows(msgs, lambda m: [float(len(get_field(m, "data")))], 1, signal, topic, skipped)
    if not keep.any():
        return None
    rows = [np.asarray(get_field(m, "data"), dtype=np.float64) for m, k in zip(msgs, keep) if k]
    lengths = {r.size for r in rows}
    if lengths != {len(names)}:
        raise BadInput(f"{source}: {signal}: {topic} has arrays of length {sorted(lengths)}, "
                       f"expected {len(names)} (robot joints {list(names)})")
    # no header: the log time is the only time
    return Samples(log_ns[keep].copy(), names, np.vstack(rows))


def _rows(msgs: Sequence[Any], row: Callable[[Any], list], width: int, signal: str, topic: str,
          skipped: list[str]) -> tuple[np.ndarray, np.ndarray | None]:
    """Apply ``row`` to every message; messages lacking a field are left out (and noted)."""
    keep = np.ones(len(msgs), dtype=bool)
    out = np.empty((len(msgs), width))
    first = ""
    for i, m in enumerate(msgs):
        try:
            out[i] = row(m)
        except FIELD_ERRORS as err:
            keep[i] = False
            first = first or one_line(err)
    if not keep.all():
        skipped.append(f"{signal}: {topic}: {int((~keep).sum())} of {keep.size} messages lack the "
                       f"expected fields ({first}); left out")
    if not keep.any():
        return keep, None
    return keep, out[keep]
