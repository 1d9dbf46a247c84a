"""A bare ``.db3`` opened without rosbags (``db3_store.open_db3``) is what rosbags makes of it.

The connections (ids, topics, types, definitions, hashes, QoS, counts), the message count and the
time span are compared with ``rosbags.rosbag2.Reader``'s on every bundled third-party ``.db3``
and on files written by mrrtool and changed with sqlite3 (the older schemas rosbags reads by the
columns present, rows of an unlisted topic). A file the page reader cannot read exactly is opened
by rosbags, as before, and reads to the same messages.
"""

from __future__ import annotations

import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from mrrtool import BadInput, JointLog, read_log
from mrrtool.io import write_log
from mrrtool.io.db3_store import Db3File, open_db3
from mrrtool.io.ros_read import open_container

EXTERNAL = Path(__file__).resolve().parents[1] / "data" / "external"
T0 = 1_700_000_000 * 10**9


def bag(tmp_path: Path, n: int = 60) -> Path:
    t = np.arange(n) * 1e-3
    log = JointLog(t=t, joint_names=("a", "b"), q=np.column_stack([np.sin(t), np.cos(t)]), t0_ns=T0,
                   meta={"scenario": "store"})
    return write_log(log, tmp_path / "log.db3")


def as_rosbags(path: Path) -> tuple:
    with Reader(path) as r:
        return ([(c.id, c.topic, c.msgtype, c.msgdef, c.digest, c.msgcount, c.ext) for c in r.connections],
                r.message_count, r.start_time, r.end_time)


def as_opened(f: Db3File) -> tuple:
    return ([(c.id, c.topic, c.msgtype, c.msgdef, c.digest, c.msgcount, c.ext) for c in f.connections],
            f.message_count, f.start_time, f.end_time)


def bundled() -> list[Path]:
    return sorted(EXTERNAL.rglob("*.db3"))


@pytest.mark.parametrize("path", bundled(), ids=lambda p: p.parent.name)
def test_a_bundled_db3_opens_as_rosbags_opens_it(path, tmp_path):
    bare = shutil.copy(path, tmp_path / path.name)  # alone: no metadata.yaml beside it
    opened = open_db3(Path(bare))
    assert opened is not None, "a plain rosbag2 store"
    assert as_opened(opened) == as_rosbags(Path(bare))
    assert opened.message_count > 0 and opened.orphans == []


def test_older_schemas_are_read_by_the_columns_present(tmp_path):
    """No ``schema`` table: schema 2 with QoS profiles, 1 without (rosbags' rule); messages of a
    topic added with other QoS count for it; an empty topic counts 0."""
    path = bag(tmp_path)
    talker = sqlite3.connect(f"{(EXTERNAL / 'ros2-rosbag2/talker_sqlite3_v4/talker.db3').as_uri()}?mode=ro&immutable=1",
                             uri=True)  # the bundled file, read only
    qos = talker.execute("SELECT offered_qos_profiles FROM topics WHERE name = '/rosout'").fetchone()[0]
    talker.close()
    with sqlite3.connect(path) as con:
        con.execute("INSERT INTO topics (name, type, serialization_format, offered_qos_profiles, "
                    "type_description_hash) VALUES ('/e', 'std_msgs/msg/String', 'cdr', ?, '')", (qos,))
        con.execute("DROP TABLE schema")
    con.close()
    v2 = open_db3(path)
    assert v2 is not None and as_opened(v2) == as_rosbags(path)
    assert [c.msgcount for c in v2.connections] == [60, 1, 0] and v2.connections[2].ext.offered_qos_profiles
    with sqlite3.connect(path) as con:
        con.execute("ALTER TABLE topics DROP COLUMN offered_qos_profiles")
    con.close()
    v1 = open_db3(path)
    assert v1 is not None and as_opened(v1) == as_rosbags(path)


def test_a_bare_db3_is_read_without_rosbags_and_gives_the_same_log_as_mcap(tmp_path):
    path = bag(tmp_path)
    with open_container(path, "ros2-db3") as cont:
        assert [type(r) for r in cont.readers] == [Db3File]
        assert {t.name: t.count for t in cont.topics.values()} == {"/joint_states": 60, "/mrrtool/meta": 1}
    db3, mcap = read_log(path), read_log(write_log(read_log(path), tmp_path / "log.mcap"))
    assert np.array_equal(db3.q, mcap.q) and np.array_equal(db3.t, mcap.t) and db3.meta["scenario"] == "store"
    assert db3.meta["container"] == {**mcap.meta["container"], "compression": "none"}


def test_rows_of_an_unlisted_topic_are_refused_from_the_scan(tmp_path):
    path = bag(tmp_path)
    with sqlite3.connect(path) as con:
        con.executemany("INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)",
                        [(7, T0 + i, b"x") for i in range(3)])
    con.close()
    opened = open_db3(path)
    assert opened is not None and opened.orphans == [(7, 3)] and opened.message_count == 64
    with pytest.raises(BadInput, match=r"log\.db3: 3 messages name a topic_id its topics table does not hold: "
                                       r"topic_id 7 \(3 rows\); the file is damaged"):
        read_log(path)


def test_a_file_the_pages_cannot_give_exactly_is_opened_by_rosbags(tmp_path):
    """A message spilled to overflow pages: rosbags opens the file, sqlite reads from that batch on."""
    path = bag(tmp_path)
    with sqlite3.connect(path) as con:
        con.execute("INSERT INTO messages (topic_id, timestamp, data) VALUES (2, ?, ?)", (T0 + 5, bytes(9000)))
    con.close()
    assert open_db3(path) is None
    with open_container(path, "ros2-db3") as cont:
        assert [type(r).__name__ for r in cont.readers] == ["Reader"]
        assert cont.topics["/mrrtool/meta"].count == 2
    assert read_log(path).n_samples == 60


@pytest.mark.parametrize("folder", ["ros2-rosbag2/cdr_test_sqlite3", "plotjuggler-datasamples/rosbag2_test"])
def test_a_folders_db3_is_opened_from_its_pages_inside_rosbags_folder_reader(folder):
    """The storage connections and counts are rosbags' own; every topic reads to the messages
    rosbags' iterator yields through the folder (the copy of other topics reads that way)."""
    path = EXTERNAL / folder
    with open_container(path, "ros2-dir") as cont:
        (reader,) = cont.readers
        (storage,) = reader.storage.storages
        assert isinstance(storage.opened, Db3File)  # no counting join
        with Reader(path) as plain:
            (theirs,) = plain.storage.storages
            assert [c[:7] for c in storage.connections] == [c[:7] for c in theirs.connections]
            expected = {}
            for conn, ts, data in plain.messages():
                expected.setdefault(conn.topic, []).append((ts, bytes(data)))
        for name, topic in cont.topics.items():
            got = [(int(b.log_ns[i]), b.message(i)) for b in cont.batches(topic) for i in range(b.size)]
            assert sorted(got) == sorted(expected.get(name, [])), name
        copied = {}
        for conn, ts, data in reader.messages():  # rosbags' iterator: sqlite opened for it
            copied.setdefault(conn.topic, []).append((ts, bytes(data)))
        assert copied == expected


def test_a_folder_whose_metadata_yields_nothing_reads_its_db3_bare_from_its_pages():
    """talker_sqlite3_v4: its v4 metadata lists other QoS than its file, so rosbags yields nothing
    through it and the file is read bare (noted), opened from its pages too."""
    with open_container(EXTERNAL / "ros2-rosbag2/talker_sqlite3_v4", "ros2-dir") as cont:
        assert [type(r) for r in cont.readers] == [Db3File]
        assert any("yields none through it" in n for n in cont.notes)
        assert sum(t.count for t in cont.topics.values()) == cont.readers[0].message_count > 0


def test_a_topic_under_two_ids_reads_in_row_order(tmp_path):
    """Not rosbag2's way, but sqlite reads it: the rows of both ids, in the order written."""
    path = bag(tmp_path, n=20)
    with sqlite3.connect(path) as con:
        con.execute("INSERT INTO topics (name, type, serialization_format, offered_qos_profiles, type_description_hash) "
                    "SELECT name, type, serialization_format, offered_qos_profiles, type_description_hash FROM topics "
                    "WHERE name = '/joint_states'")
        con.execute("INSERT INTO messages (topic_id, timestamp, data) SELECT 3, timestamp + 500000, data FROM messages "
                    "WHERE topic_id = 1")
    con.close()
    with open_container(path, "ros2-db3") as cont:
        topic = cont.topics["/joint_states"]
        assert topic.count == 40
        stamps = [int(t) for b in cont.batches(topic) for t in b.log_ns]
    assert stamps == [T0 + i * 10**6 for i in range(20)] + [T0 + i * 10**6 + 500000 for i in range(20)]
