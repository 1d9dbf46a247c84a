"""Writing a JointLog as a ROS1 bag, a ROS2 MCAP or a ROS2 sqlite3 (``.db3``) file.

The default topics (``WRITE_TOPICS``, ``/odom``, ``/wrist/wrench``, ``/truth``, ``/mrrtool/meta``)
for whatever signals the log has, through rosbags' writers. Payloads are serialized column-wise
(``codec.py``): JointState through ``encode_joint_states``, Odometry and WrenchStamped through a
byte template located with sentinel values; uncompressed bags and MCAP files are filled chunk by
chunk (``rosbags_internals.py``). Float64 values are stored bit-exact and stamps as
``t0_ns + round(t·1e9)`` ns (a time off the ns grid moves by at most 0.5 ns, once); the base yaw
goes through a quaternion chosen (among the nearest representable ones) so that the reader's
formula gives back the same float64 (exact for yaw in [-π, π]; other angles come back wrapped).
Recorded metadata, ``t0_ns`` and scalar truth go to ``/mrrtool/meta``.

Compression (``COMPRESSIONS``): ROS1 bags in lz4 or bz2 chunks, MCAP in zstd chunks (the one
chunk compression rosbags' MCAP writer has); a ``.db3`` is never compressed (rosbag2's
file/message compression would make a bare ``.db3`` unreadable without its metadata). A
``passthrough.PassThrough`` adds the input's other topics, merged in time order.
"""

from __future__ import annotations

import heapq
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys.store import Typestore

from ..errors import BadInput, InvalidParameter
from ..log import JointLog
from ..output import json_default
from .codec import check_stamps, encode_joint_states, sentinel_layout
from .rosbags_internals import bulk_writer, store_crcs
from .signals import JOINT_STATE, ODOMETRY, STRING, WRENCH, quat_to_yaw
from .typestore import stock_store

if TYPE_CHECKING:
    from .passthrough import PassThrough

WRITE_TOPICS = {  # topic -> {JointState field: signal}
    "/joint_states": {"position": "q", "velocity": "dq", "effort": "tau_s"},
    "/joint_commands": {"effort": "tau_cmd"},
    "/joint_references": {"position": "q_des"},
    "/joint_modes": {"position": "mode"},
}
#: chunk compressions each writer supports ("none" everywhere but in a .db3 only)
COMPRESSIONS = {"ros1": ("none", "lz4", "bz2"), "ros2-mcap": ("none", "zstd"), "ros2-db3": ("none",)}
BULK_WRITE = True  # tests switch it off to compare with rosbags' per-message writes
Payload = tuple[str, str, np.ndarray, np.ndarray]  # (topic, msgtype, stamps (n,), (n, L) uint8 messages)


def write_ros(log: JointLog, path: Path, kind: str, persisted_meta: dict, compression: str = "none",
              passthrough: PassThrough | None = None) -> None:
    """Write ``log`` as a ROS1 bag (``ros1``), ROS2 MCAP (``ros2-mcap``) or sqlite3 (``ros2-db3``).

    ``path`` must not exist; exactly one file is created there (rosbag2's folder is written next
    to it and its single storage file moved into place). ``compression`` is one of
    ``COMPRESSIONS[kind]``; ``passthrough`` copies other topics of the input.
    """
    if compression not in COMPRESSIONS.get(kind, ("none",)):
        raise InvalidParameter("compression", f"{compression!r} is not available for {kind}; "
                               f"choose one of {', '.join(COMPRESSIONS.get(kind, ('none',)))}")
    path = Path(path)
    first, last = log.t0_ns + log.t[0] * 1e9, log.t0_ns + log.t[-1] * 1e9
    if first < 0 or last >= 2.0**63:
        raise BadInput(f"{path}: absolute times {first:.0f}..{last:.0f} ns are outside what a ROS bag "
                       "can store (0 to 2^63 ns since the epoch)")
    stamps = log.t0_ns + np.rint(log.t * 1e9).astype(np.int64)
    if np.any(np.diff(stamps) <= 0):
        raise BadInput(f"{path}: time steps below 1 ns cannot be stored in a ROS bag")
    try:
        check_stamps(stamps, "ros1" if kind == "ros1" else "cdr")
    except ValueError as err:
        raise BadInput(f"{path}: the log's {err}") from None
    if kind == "ros1":
        _write_ros1(log, path, stamps, persisted_meta, compression, passthrough)
    elif kind in ("ros2-mcap", "ros2-db3"):
        _write_ros2(log, path, stamps, persisted_meta, kind, compression, passthrough)
    else:
        raise BadInput(f"{path}: cannot write format {kind!r}; expected ros1, ros2-mcap or ros2-db3")


def yaw_to_quat(yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(z, w) of a pure-yaw quaternion whose ``quat_to_yaw`` is exactly ``yaw``.

    ``z, w = sin(yaw/2), cos(yaw/2)``, nudged by a few ulps where needed so that
    ``2·atan2(z, w)`` reproduces the float64 ``yaw`` bit for bit. Angles outside [-π, π] are
    wrapped first (they come back wrapped).
    """
    yaw = np.asarray(yaw, dtype=np.float64)
    wrapped = np.where((yaw > np.pi) | (yaw < -np.pi), np.arctan2(np.sin(yaw), np.cos(yaw)), yaw)
    z, w = np.sin(wrapped / 2), np.cos(wrapped / 2)
    idx = np.flatnonzero(quat_to_yaw(0.0, 0.0, z, w) != wrapped)
    for dz in (0, 1, -1, 2, -2, 3, -3):
        for dw in (0, 1, -1, 2, -2, 3, -3):
            if not idx.size:
                break
            zc, wc = _ulps(z[idx], dz), _ulps(w[idx], dw)
            ok = quat_to_yaw(0.0, 0.0, zc, wc) == wrapped[idx]
            z[idx[ok]], w[idx[ok]] = zc[ok], wc[ok]
            idx = idx[~ok]
    return z, w


def _ulps(x: np.ndarray, k: int) -> np.ndarray:
    out = x.copy()
    for _ in range(abs(k)):
        out = np.nextafter(out, np.inf if k > 0 else -np.inf)
    return out


def _payloads(log: JointLog, stamps: np.ndarray, persisted_meta: dict, store: Typestore, encoding: str
              ) -> list[Payload]:
    """Every topic the log fills, its messages serialized."""
    out: list[Payload] = []
    names = tuple(log.joint_names)
    for topic, fields in WRITE_TOPICS.items():
        arrays = {f: getattr(log, s) for f, s in fields.items()}
        if all(a is None for a in arrays.values()) or not names:
            continue
        block, _ = encode_joint_states(stamps, names, arrays, encoding)
        out.append((topic, JOINT_STATE, stamps, block))
    if log.truth_series:
        tnames = tuple(log.truth_series)
        tvals = np.column_stack([log.truth_series[k] for k in tnames])
        block, _ = encode_joint_states(stamps, tnames, {"position": tvals}, encoding)
        out.append(("/truth", JOINT_STATE, stamps, block))
    if log.base is not None:
        z, w = yaw_to_quat(log.base[:, 2])
        layout = sentinel_layout(_serializer(store, ODOMETRY, encoding, _build_odometry), 4, encoding)
        out.append(("/odom", ODOMETRY, stamps, layout.fill(stamps, [log.base[:, 0], log.base[:, 1], z, w])))
    if log.wrench is not None:
        layout = sentinel_layout(_serializer(store, WRENCH, encoding, _build_wrench), 6, encoding)
        out.append(("/wrist/wrench", WRENCH, stamps, layout.fill(stamps, [log.wrench[:, k] for k in range(6)])))
    doc = {"format": "mrrtool-ros/1", "t0_ns": int(log.t0_ns), "truth": log.truth_values, "meta": persisted_meta}
    msg = store.types[STRING](data=json.dumps(doc, default=json_default))
    raw = bytes(_serialize(store, msg, STRING, encoding))
    out.append(("/mrrtool/meta", STRING, stamps[:1], np.frombuffer(raw, dtype=np.uint8)[None, :]))
    return out


def _serialize(store: Typestore, msg: object, msgtype: str, encoding: str) -> memoryview:
    return store.serialize_cdr(msg, msgtype) if encoding == "cdr" else store.serialize_ros1(msg, msgtype)


def _serializer(store: Typestore, msgtype: str, encoding: str, build: Callable[..., object]
                ) -> Callable[[int, int, list[float]], bytes]:
    """``serialize(sec, nsec, floats)`` for ``codec.sentinel_layout``."""
    return lambda sec, nsec, floats: bytes(_serialize(store, build(store, sec, nsec, floats), msgtype, encoding))


def _header(store: Typestore, sec: int, nsec: int, frame_id: str = "") -> Any:
    header: Any = store.types["std_msgs/msg/Header"]
    seq = {"seq": 0} if "seq" in header.__dataclass_fields__ else {}  # ROS1 headers carry seq
    return header(**seq, stamp=store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame_id)


def _build_odometry(store: Typestore, sec: int, nsec: int, v: list[float]) -> object:
    T = store.types
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=v[0], y=v[1], z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=v[2], w=v[3]))
    twist = T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                                          angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0))
    return T[ODOMETRY](
        header=_header(store, sec, nsec, "odom"), child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)))


def _build_wrench(store: Typestore, sec: int, nsec: int, v: list[float]) -> object:
    T = store.types
    V = T["geometry_msgs/msg/Vector3"]
    return T[WRENCH](header=_header(store, sec, nsec, "wrist"), wrench=T["geometry_msgs/msg/Wrench"](
        force=V(x=v[0], y=v[1], z=v[2]), torque=V(x=v[3], y=v[4], z=v[5])))


def _interleaved(payloads: list[Payload]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time, topic index, row) of all messages in time order (ties: topic order)."""
    ts = np.concatenate([p[2] for p in payloads])
    which = np.concatenate([np.full(p[2].size, k) for k, p in enumerate(payloads)])
    row = np.concatenate([np.arange(p[2].size) for p in payloads])
    order = np.lexsort((which, ts))
    return ts[order], which[order], row[order]


def _write_all(writer: Any, conns: list[Any], payloads: list[Payload],
               passthrough: PassThrough | None = None) -> None:
    """All messages in time order: in bulk (whole chunks at a time) where the writer's chunk
    bookkeeping is the one we know and nothing is copied, else one ``writer.write`` call per
    message, the copied topics merged in."""
    ts, which, row = _interleaved(payloads)
    blocks = [p[3] for p in payloads]
    bulk = bulk_writer(writer) if BULK_WRITE and passthrough is None else None
    if bulk is not None:
        bulk.write(conns, ts, which, row, blocks)
        return
    ours = ((t, conns[k], blocks[k][r].tobytes()) for t, k, r in zip(ts.tolist(), which.tolist(), row.tolist()))
    copied = passthrough.messages(writer, {p[0] for p in payloads}) if passthrough else iter(())
    write = writer.write
    for t, conn, data in heapq.merge(ours, copied, key=lambda m: m[0]):
        write(conn, t, data)


def _write_ros1(log: JointLog, path: Path, stamps: np.ndarray, persisted_meta: dict, compression: str,
                passthrough: PassThrough | None) -> None:
    store = stock_store("ROS1_NOETIC")
    payloads = _payloads(log, stamps, persisted_meta, store, "ros1")
    writer = Ros1Writer(path)
    if compression != "none":
        writer.set_compression(Ros1Writer.CompressionFormat[compression.upper()])
    with writer:
        conns = [writer.add_connection(topic, mt, typestore=store) for topic, mt, _, _ in payloads]
        _write_all(writer, conns, payloads, passthrough)


def _write_ros2(log: JointLog, path: Path, stamps: np.ndarray, persisted_meta: dict, kind: str,
                compression: str, passthrough: PassThrough | None) -> None:
    from rosbags.rosbag2 import CompressionFormat, CompressionMode

    store = stock_store("ROS2_HUMBLE")
    payloads = _payloads(log, stamps, persisted_meta, store, "cdr")
    folder = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    bag = folder / "bag"
    try:
        plugin = StoragePlugin.MCAP if kind == "ros2-mcap" else StoragePlugin.SQLITE3
        writer = Ros2Writer(bag, version=9, storage_plugin=plugin)
        if compression == "zstd":  # chunk compression inside the MCAP file ("storage" mode)
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        with writer:
            store_crcs(writer)
            conns = [writer.add_connection(topic, mt, typestore=store) for topic, mt, _, _ in payloads]
            _write_all(writer, conns, payloads, passthrough)
        files = [p for p in bag.iterdir() if p.suffix in (".mcap", ".db3")]
        if len(files) != 1:
            raise RuntimeError(f"rosbag2 writer produced {len(files)} storage files, expected 1")
        os.replace(files[0], path)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
