"""ROS logs for the convert tests, written and read back with rosbags alone (not mrrtool's
readers): ``write_messages`` writes messages of any type into a ROS1 bag or a ROS2 MCAP / db3,
``recorded`` reads every connection and message as stored, ``decoded`` every message as nested
dicts, field by field (through the file's own definitions)."""

from __future__ import annotations

import dataclasses
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Reader as Ros1Reader
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import Reader as Ros2Reader
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

T0 = 1_700_000_000_000_000_000
TF = "tf2_msgs/msg/TFMessage"


def stores():
    """(ROS1 Noetic, ROS2 Humble) stores, both knowing tf2_msgs/TFMessage."""
    ros1, ros2 = get_typestore(Stores.ROS1_NOETIC), get_typestore(Stores.ROS2_HUMBLE)
    ros1.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", TF))
    return ros1, ros2


def write_messages(path: Path, store, messages: list[tuple[str, str, int, object]], latched: tuple[str, ...] = ()
                   ) -> Path:
    """``messages`` (topic, type, log time ns, message object) into ``path`` (.bag: ROS1, .mcap /
    .db3: ROS2 with the store's definitions), in the order given."""
    path = Path(path)
    ros1 = path.suffix == ".bag"
    if ros1:
        with Ros1Writer(path) as w:
            conns: dict = {}
            for topic, mt, ns, msg in messages:
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, mt, typestore=store, callerid="/recorder",
                                                    latching=int(topic in latched))
                w.write(conns[topic], ns, bytes(store.serialize_ros1(msg, mt)))
        return path
    folder = path.with_name(path.name + ".d")
    plugin = StoragePlugin.MCAP if path.suffix == ".mcap" else StoragePlugin.SQLITE3
    with Ros2Writer(folder, version=9, storage_plugin=plugin) as w:
        conns = {}
        for topic, mt, ns, msg in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, mt, typestore=store)
            w.write(conns[topic], ns, bytes(store.serialize_cdr(msg, mt)))
    (storage,) = [p for p in folder.iterdir() if p.suffix in (".mcap", ".db3")]
    storage.replace(path)
    shutil.rmtree(folder)
    return path


@dataclass
class Topic:
    msgtype: str
    messages: list[tuple[int, bytes]] = field(default_factory=list)  # (log time, bytes), in log-time order
    connections: list = field(default_factory=list)  # rosbags Connection objects


def _reader(path: Path):
    if path.is_file() and path.suffix == ".bag":
        return Ros1Reader(path)
    return Ros2Reader(path)


def recorded(path: Path) -> dict[str, Topic]:
    """{topic: Topic} of every connection in ``path``, read with rosbags' own readers."""
    out: dict[str, Topic] = {}
    with _reader(Path(path)) as reader:
        for c in reader.connections:
            out.setdefault(c.topic, Topic(c.msgtype)).connections.append(c)
        for c, t, data in reader.messages():
            out[c.topic].messages.append((t, bytes(data)))
    for topic in out.values():
        topic.messages.sort(key=lambda m: m[0])  # a stable sort: ties keep file order
    return out


def store_for(conn, ros1: bool):
    """A store that deserializes ``conn``'s messages: its embedded definition (stock when that
    does not resolve, as for the PR2 bag's ``roslib/Header``)."""
    stock = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    text = conn.msgdef.data
    if text:
        try:
            fresh = get_typestore(Stores.EMPTY)  # the file's definitions alone
            if conn.msgdef.format.name == "IDL":
                fresh.register(get_types_from_idl(text))
            else:
                fresh.register(get_types_from_msg(text, conn.msgtype))
            fresh.generate_msgdef(conn.msgtype, ros_version=1 if ros1 else 2)
            return fresh
        except Exception:
            pass
    return stock


def decoded(path: Path) -> dict[str, list[tuple[int, dict]]]:
    """{topic: [(log time, message as nested dicts without header seq)]} of every message."""
    path = Path(path)
    ros1 = path.is_file() and path.suffix == ".bag"
    out: dict[str, list] = {}
    with _reader(path) as reader:
        stores_ = {(c.id, c.topic): store_for(c, ros1) for c in reader.connections}
        for c, t, data in reader.messages():
            store = stores_[(c.id, c.topic)]
            msg = store.deserialize_ros1(data, c.msgtype) if ros1 else store.deserialize_cdr(data, c.msgtype)
            out.setdefault(c.topic, []).append((t, plain(msg)))
    for msgs in out.values():
        msgs.sort(key=lambda m: m[0])
    return out


def plain(msg, keep_seq: bool = False):
    """A message as nested dicts and lists; a header's ``seq`` is left out unless ``keep_seq``."""
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, list):
        return [plain(x, keep_seq) for x in msg]
    if not dataclasses.is_dataclass(msg):
        return msg
    out = {f.name: plain(getattr(msg, f.name), keep_seq) for f in dataclasses.fields(msg)}
    if not keep_seq and getattr(type(msg), "__msgtype__", "") == "std_msgs/msg/Header":
        out.pop("seq", None)
    return out


def header(T, ns: int, frame: str, seq: int | None):
    stamp = T["builtin_interfaces/msg/Time"](sec=int(ns // 10**9), nanosec=int(ns % 10**9))
    return T["std_msgs/msg/Header"](**({"seq": seq} if seq is not None else {}), stamp=stamp, frame_id=frame)


def pose(T, xyz, quat):
    return T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=xyz[0], y=xyz[1], z=xyz[2]),
                                       orientation=T["geometry_msgs/msg/Quaternion"](x=quat[0], y=quat[1], z=quat[2],
                                                                                     w=quat[3]))


def odometry(T, ns, xyz, quat, seq=None, frame="odom", child="base_link", k=0.0):
    V = T["geometry_msgs/msg/Vector3"]
    twist = T["geometry_msgs/msg/Twist"](linear=V(x=1.0 + k, y=-0.5, z=0.25), angular=V(x=0.01, y=-0.02, z=0.3))
    return T["nav_msgs/msg/Odometry"](
        header=header(T, ns, frame, seq), child_frame_id=child,
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose(T, xyz, quat), covariance=np.arange(36.0) + k),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.arange(36.0) * 0.5))


def transform(T, ns, parent, child, xyz, quat, seq=None):
    V, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    tr = T["geometry_msgs/msg/Transform"](translation=V(x=xyz[0], y=xyz[1], z=xyz[2]),
                                          rotation=Q(x=quat[0], y=quat[1], z=quat[2], w=quat[3]))
    return T["geometry_msgs/msg/TransformStamped"](header=header(T, ns, parent, seq), child_frame_id=child, transform=tr)
