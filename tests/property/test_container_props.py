"""Nothing invented: JointState streams whose joints appear, disappear and change order at any
message (so at any position inside a chunk and at chunk boundaries), written to MCAP (several
chunk sizes and compressions, with the ``mcap`` writer), ROS1 bags (several chunk sizes, with
rosbags' writer) and ``.db3`` (rosbags), read back with ``read_raw``: every value read is the
value written for that joint in that message, NaN where that message did not carry the joint,
and the messages are the ones written, in order.
"""

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from property.budget import examples
from rosbags.typesys import Stores, get_typestore

from mrrtool.io import read_raw

TS2 = get_typestore(Stores.ROS2_HUMBLE)
TS1 = get_typestore(Stores.ROS1_NOETIC)
JS = "sensor_msgs/msg/JointState"
POOL = ("j1", "j2", "j3", "j4", "j5")
T0 = 1_700_000_000 * 10**9

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@st.composite
def streams(draw):
    """``[(names, position (K,), velocity (K,) or None)]``: each message its own joint subset, order
    and values; runs of equal layouts (the common case the columnar decoder groups) and changes."""
    n = draw(st.integers(1, 60))
    msgs, names = [], None
    for _ in range(n):
        if names is None or draw(st.integers(0, 4)) == 0:  # a new layout: joints come, go, reorder
            names = tuple(draw(st.permutations(POOL))[: draw(st.integers(1, len(POOL)))])
        k = len(names)
        pos = np.array(draw(st.lists(finite, min_size=k, max_size=k)))
        vel = np.array(draw(st.lists(finite, min_size=k, max_size=k))) if draw(st.booleans()) else None
        msgs.append((names, pos, vel))
    return msgs


def message(store, i, names, pos, vel):
    T = store.types
    hdr = {"seq": i} if store is TS1 else {}
    sec, nsec = divmod(T0 + i * 10**6, 10**9)
    return T[JS](header=T["std_msgs/msg/Header"](**hdr, stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                                                  frame_id="arm"),
                 name=list(names), position=pos, velocity=np.zeros(0) if vel is None else vel, effort=np.zeros(0))


def write_mcap(path: Path, msgs, chunk_size: int, compression: str) -> Path:
    from mcap.writer import CompressionType
    from mcap.writer import Writer as McapWriter

    with open(path, "wb") as fh:
        w = McapWriter(fh, chunk_size=chunk_size, compression=CompressionType[compression])
        w.start(profile="ros2", library="property-test")
        sid = w.register_schema(name=JS, encoding="ros2msg", data=TS2.generate_msgdef(JS, ros_version=2)[0].encode())
        cid = w.register_channel(topic="/joint_states", message_encoding="cdr", schema_id=sid)
        for i, m in enumerate(msgs):
            t = T0 + i * 10**6
            w.add_message(cid, log_time=t, publish_time=t, data=bytes(TS2.serialize_cdr(message(TS2, i, *m), JS)))
        w.finish()
    return path


def write_bag(path: Path, msgs, chunk_size: int) -> Path:
    from rosbags.rosbag1 import Writer

    w = Writer(path)
    w.chunk_threshold = chunk_size
    with w:
        c = w.add_connection("/joint_states", JS, typestore=TS1)
        for i, m in enumerate(msgs):
            w.write(c, T0 + i * 10**6, TS1.serialize_ros1(message(TS1, i, *m), JS))
    return path


def write_db3(path: Path, msgs) -> Path:
    from rosbags.rosbag2 import StoragePlugin, Writer

    folder = path.parent / "bag"
    with Writer(folder, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        c = w.add_connection("/joint_states", JS, typestore=TS2)
        for i, m in enumerate(msgs):
            w.write(c, T0 + i * 10**6, TS2.serialize_cdr(message(TS2, i, *m), JS))
    return next(folder.glob("*.db3")).rename(path)


def expected(msgs, names: tuple[str, ...], field: int) -> tuple[np.ndarray, np.ndarray]:
    """(message indices that carry the field, their (M, K) values over ``names``, NaN where absent)."""
    rows = [i for i, m in enumerate(msgs) if m[field] is not None]
    out = np.full((len(rows), len(names)), np.nan)
    for r, i in enumerate(rows):
        for name, v in zip(msgs[i][0], msgs[i][field]):
            out[r, names.index(name)] = v
    return np.array(rows, dtype=np.int64), out


def check(path: Path, msgs) -> None:
    raw = read_raw(path)
    seen = tuple(dict.fromkeys(n for m in msgs for n in m[0]))  # every joint written, first-seen order
    for signal, field in (("q", 1), ("dq", 2)):
        rows, want = expected(msgs, seen, field)
        if not rows.size:
            assert signal not in raw.streams
            continue
        s = raw.streams[signal]
        assert sorted(s.names) == sorted(seen), (signal, s.names)
        got = s.values[:, [s.names.index(n) for n in seen]]
        np.testing.assert_array_equal(got, want)  # NaN exactly where the message did not carry the joint
        np.testing.assert_array_equal(np.round(s.t * 1e9) + raw.t0_ns, T0 + rows * 10**6)


@given(streams(), st.sampled_from([64, 700, 4096, 1 << 20]), st.sampled_from(["NONE", "ZSTD", "LZ4"]))
@examples(25)
def test_mcap_reads_back_exactly_what_was_written(msgs, chunk_size, compression):
    with tempfile.TemporaryDirectory() as d:
        check(write_mcap(Path(d) / "p.mcap", msgs, chunk_size, compression), msgs)


@given(streams(), st.sampled_from([64, 700, 4096, 1 << 20]))
@examples(25)
def test_ros1_bag_reads_back_exactly_what_was_written(msgs, chunk_size):
    with tempfile.TemporaryDirectory() as d:
        check(write_bag(Path(d) / "p.bag", msgs, chunk_size), msgs)


@given(streams())
@examples(15)
def test_db3_reads_back_exactly_what_was_written(msgs):
    with tempfile.TemporaryDirectory() as d:
        check(write_db3(Path(d) / "p.db3", msgs), msgs)



ROSBAG2_TABLES = ("CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, "
                  "serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
                  "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, "
                  "timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
                  "CREATE INDEX timestamp_idx ON messages (timestamp ASC);")
rows = st.lists(st.tuples(st.integers(1, 3), st.integers(-(2**63), 2**63 - 1), st.binary(max_size=300)), max_size=400)
spilled = st.none() | st.tuples(st.integers(0, 399), st.integers(1000, 70000))  # (row, bytes) of a large message


@given(rows, spilled, st.sampled_from([512, 1024, 4096, 65536]), st.sets(st.integers(1, 400)))
@examples(25)
def test_db3_rows_read_from_the_pages_are_the_rows_sqlite_reads(messages, big, page_size, deleted):
    """Rows of three topics (any int64 stamp, some rows deleted, sqlite's page sizes from 512 B to
    64 kB, perhaps one message large enough to spill to overflow pages) read by ``db3_batches``
    exactly as written, and as sqlite's own queries read them; without a spilled message the
    pages alone are read (``page_batches`` never gives up)."""
    import sqlite3

    from mrrtool.io.db3_pages import page_batches
    from mrrtool.io.rosbags_container import _plain_table, db3_batches, read_only, sql_batches

    if big is not None and big[0] < len(messages):
        t, ts, _ = messages[big[0]]
        messages[big[0]] = (t, ts, bytes(range(256)) * (big[1] // 256))
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "p.db3"
        con = sqlite3.connect(path)
        con.execute(f"PRAGMA page_size = {page_size}")
        con.executescript(ROSBAG2_TABLES)
        con.executemany("INSERT INTO topics VALUES (?, ?, 'std_msgs/msg/String', 'cdr', '')",
                        [(i, f"/t{i}") for i in (1, 2, 3)])
        con.executemany("INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)", messages)
        con.executemany("DELETE FROM messages WHERE id = ?", [(i,) for i in deleted])
        con.commit()
        con.close()
        kept = [m for i, m in enumerate(messages, 1) if i not in deleted]
        con = read_only(path)
        try:
            for tid in (1, 2, 3):
                def read(batches):
                    return [(int(b.log_ns[i]), b.message(i)) for b in batches for i in range(b.size)]

                got = read(db3_batches(path, f"/t{tid}", "std_msgs/msg/String"))
                assert got == [(ts, data) for t, ts, data in kept if t == tid]
                assert got == read(sql_batches(con, path, f"/t{tid}", [tid], 1, len(messages)))
                if all(len(data) <= 300 for _, _, data in kept):
                    assert got == read(b for _, b in page_batches(path, _plain_table(con, path), [tid]))
        finally:
            con.close()
