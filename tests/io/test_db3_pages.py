"""A ``.db3`` read from its pages (``db3_pages``) gives exactly what sqlite gives, row for row.

Every file is compared with the sqlite path (``rosbags_container.sql_batches``), through both
page readers (``page_batches`` topic by topic; ``scan`` once, then ``row_batches``): the message
bytes, their log times and their order. The files are real sqlite3 databases: the bundled
third-party bags, and bags written by mrrtool and then changed with sqlite3 itself (rows of
another topic between, integers of every stored width, payloads spilled to overflow pages,
deleted rows, enough rows for interior pages). Where the page reader cannot read exactly it
must say so (``Unusual``) and sqlite reads on from that row.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest

from mrrtool import BadInput, JointLog, read_log
from mrrtool.io import write_log
from mrrtool.io.db3_pages import (
    BATCH_BYTES,
    Unusual,
    _alike,
    _cell_starts,
    _open_tree,
    _pages,
    _read,
    _records,
    page_batches,
    row_batches,
    scan,
)
from mrrtool.io.rosbags_container import _plain_table, db3_batches, read_only, sql_batches

EXTERNAL = Path(__file__).resolve().parents[1] / "data" / "external"
T0 = 1_700_000_000 * 10**9
PAGES = BATCH_BYTES // 4096  # leaf pages of a batch in rosbag2's (and these files') 4 kB pages


def messages(batches) -> tuple[list[bytes], list[int]]:
    batches = list(batches)
    return ([b.message(i) for b in batches for i in range(b.size)],
            [int(t) for b in batches for t in b.log_ns])


def by_sql(path: Path, name: str, msgtype: str) -> tuple[list[bytes], list[int]]:
    con = read_only(path)
    try:
        ids = [i for (i,) in con.execute("SELECT id FROM topics WHERE name = ? AND type = ?", (name, msgtype))]
        lo, hi = con.execute("SELECT min(id), max(id) FROM messages").fetchone()
        return messages(sql_batches(con, path, name, ids, lo, hi)) if ids and lo is not None else ([], [])
    finally:
        con.close()


def _root_and_ids(path: Path, name: str) -> tuple[int, list[int]]:
    """The messages table's root page and the topic's ids."""
    con = read_only(path)
    try:
        root = _plain_table(con, path)
        ids = [i for (i,) in con.execute("SELECT id FROM topics WHERE name = ?", (name,))]
    finally:
        con.close()
    assert root is not None
    return root, ids


def by_pages(path: Path, name: str) -> tuple[list[bytes], list[int]]:
    """The topic through the page reader alone (``Unusual`` if it cannot read it all)."""
    root, ids = _root_and_ids(path, name)
    return messages(b for _, b in page_batches(path, root, ids))


def by_rows(path: Path, name: str) -> tuple[list[bytes], list[int]]:
    """The topic from one scan of the whole table (``Unusual`` if it cannot read it all)."""
    root, ids = _root_and_ids(path, name)
    assert len(ids) == 1
    return messages(row_batches(path, scan(path, root), ids[0]))



def assert_topics_read_as_sqlite(path: Path) -> None:
    """Each of the bag's topics reads the same through both page readers as through sqlite."""
    for name in ("/a", "/b", "/joint_states"):
        msgtype = dict(topics(path))[name]
        pages = by_pages(path, name)
        assert pages == by_sql(path, name, msgtype) == by_rows(path, name) and len(pages[0]) > 0, name

def topics(path: Path) -> list[tuple[str, str]]:
    con = read_only(path)
    try:
        return con.execute("SELECT name, type FROM topics").fetchall()
    finally:
        con.close()


def bag(tmp_path: Path, n: int = 50) -> Path:
    t = np.arange(n) * 1e-3
    q = np.column_stack([np.sin(t), np.cos(t)])
    return write_log(JointLog(t=t, joint_names=("a", "b"), q=q, t0_ns=T0), tmp_path / "log.db3")


def add_rows(path: Path, rows: list[tuple[int, int, object]], topic: str = "/other") -> None:
    """Append ``(topic_id or None for a new topic, timestamp, data)`` rows with sqlite3."""
    with sqlite3.connect(path) as con:
        tid = con.execute("SELECT id FROM topics WHERE name = ?", (topic,)).fetchone()
        if tid is None:
            con.execute("INSERT INTO topics (name, type, serialization_format, offered_qos_profiles, "
                        "type_description_hash) VALUES (?, 'std_msgs/msg/String', 'cdr', '', '')", (topic,))
            tid = con.execute("SELECT id FROM topics WHERE name = ?", (topic,)).fetchone()
        con.executemany("INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)",
                        [(tid[0] if t is None else t, ts, d) for t, ts, d in rows])
    con.close()


def db3_files() -> list[Path]:
    return sorted(EXTERNAL.rglob("*.db3"))


@pytest.mark.parametrize("path", db3_files(), ids=lambda p: p.parent.name)
def test_every_bundled_db3_reads_the_same_from_its_pages_as_through_sqlite(path):
    assert db3_files(), "no bundled .db3"
    for name, msgtype in topics(path):
        expected = by_sql(path, name, msgtype)
        assert by_pages(path, name) == expected, name
        assert by_rows(path, name) == expected, name
        assert messages(db3_batches(path, name, msgtype)) == expected, name


def test_integers_of_every_stored_width_and_sign_read_as_sqlite_reads_them(tmp_path):
    """sqlite stores an integer in 0 (the constants 0, 1), 1, 2, 3, 4, 6 or 8 bytes, signed."""
    stamps = [0, 1, -1, 127, -128, 128, 2**15, -(2**23), 2**23, 2**31, -(2**31) - 1, 2**40, -(2**47), 2**47,
              2**62, -(2**63), 2**63 - 1]
    path = bag(tmp_path)
    add_rows(path, [(None, ts, bytes([i]) * i) for i, ts in enumerate(stamps)])
    data, log = by_pages(path, "/other")
    assert log == stamps and data == [bytes([i]) * i for i in range(len(stamps))]  # b"" included
    assert (data, log) == by_sql(path, "/other", "std_msgs/msg/String") == by_rows(path, "/other")


def test_interleaved_topics_deleted_rows_and_interior_pages_read_in_row_order(tmp_path):
    """Enough rows for a b-tree of interior pages over more than one batch of leaves; rows
    of two topics alternate, some deleted; each topic comes back in the order it was written."""
    path = bag(tmp_path, n=10)
    n = 24 * PAGES  # ~22 rows of ~175 bytes a 4 kB page: more than one batch of leaves
    add_rows(path, [(None, T0 + (n - i) * 7, i.to_bytes(4, "little") * 40) for i in range(n)], "/a")
    add_rows(path, [(None, T0 + i, bytes(i % 300)) for i in range(n // 3)], "/b")
    with sqlite3.connect(path) as con:
        con.execute("DELETE FROM messages WHERE id % 11 = 0")
    con.close()
    assert_topics_read_as_sqlite(path)
    assert by_pages(path, "/a")[1] == sorted(by_pages(path, "/a")[1], reverse=True)  # written order, not time
    con = read_only(path)
    root = _plain_table(con, path)
    con.close()
    assert sum(1 for _ in page_batches(path, root, [1])) > 1


def test_a_payload_on_overflow_pages_is_read_by_sqlite_from_its_batch_on(tmp_path):
    """A message larger than a page spills to overflow pages: the page reader stops before the
    batch that holds it (``Unusual``) and sqlite reads from there; the topic is read whole."""
    path = bag(tmp_path, n=10)
    small = [(None, T0 + i, i.to_bytes(4, "little") * 50) for i in range(30 * PAGES)]
    add_rows(path, [*small, (None, T0, bytes(range(256)) * 40), *small[:100]], "/a")
    with pytest.raises(Unusual, match="overflow"):
        by_pages(path, "/a")
    with pytest.raises(Unusual, match="overflow"):
        by_rows(path, "/joint_states")  # the scan checks every row, whichever topic is read
    con = read_only(path)
    root, ids = _plain_table(con, path), [con.execute("SELECT id FROM topics WHERE name = '/a'").fetchone()[0]]
    con.close()
    read = []
    with pytest.raises(Unusual):
        for last, _ in page_batches(path, root, ids):
            read.append(last)
    assert read, "the batches before the overflow page are read from the pages"
    expected = by_sql(path, "/a", "std_msgs/msg/String")
    assert messages(db3_batches(path, "/a", "std_msgs/msg/String")) == expected
    assert len(expected[0]) == len(small) + 101 and expected[0][len(small)] == bytes(range(256)) * 40


def test_a_timestamp_that_is_not_an_integer_is_refused_by_sqlite_naming_the_rows(tmp_path):
    """The page reader leaves it to sqlite, whose query counts it (it once reached ``np.fromstring``)."""
    path = bag(tmp_path, n=30)
    with sqlite3.connect(path) as con:
        con.execute("UPDATE messages SET timestamp = 1.5 WHERE id = 3")
    con.close()
    with pytest.raises(Unusual):
        by_pages(path, "/joint_states")
    with pytest.raises(BadInput, match=r"log\.db3: /joint_states: rows 1\.\.16384 hold messages that are not blobs or "
                                       r"timestamps that are not integers"):
        read_log(path)


def test_a_joint_state_db3_reads_the_same_log_from_its_pages(tmp_path):
    """End to end: the JointLog of a .db3 equals that of the same log as MCAP."""
    n = 3000
    t = np.arange(n) * 1e-3
    rng = np.random.default_rng(3)
    log = JointLog(t=t, joint_names=("a", "b", "c"), q=rng.normal(size=(n, 3)), dq=rng.normal(size=(n, 3)),
                   tau_s=rng.normal(size=(n, 3)), t0_ns=T0)
    db3, mcap = (read_log(write_log(log, tmp_path / f"log.{ext}")) for ext in ("db3", "mcap"))
    for s in ("t", "q", "dq", "tau_s"):
        assert np.array_equal(getattr(db3, s), getattr(mcap, s)), s
    assert np.array_equal(db3.q, log.q)


def test_the_scan_keeps_12_bytes_a_row_and_needs_little_more_while_it_runs(tmp_path):
    """What a row leaves after the scan (its stamp, 2-byte offset and length, its leaf by run) and
    the most the scan holds at once beyond that, as tracemalloc counts numpy's buffers: one batch's
    pages and temporaries, whatever the file's size (here 37 MB, 9 batches). The earlier scan kept
    20 bytes a row and peaked at ~145 (its pieces concatenated, then sorted by topic)."""
    import tracemalloc

    n = 300_000
    path = bag(tmp_path, n=10)
    add_rows(path, [(None, T0 + i, bytes(100)) for i in range(n)], "/a")
    root, ids = _root_and_ids(path, "/a")
    tracemalloc.start()
    try:
        rows = scan(path, root)
        kept, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert rows.counts()[ids[0]] == n and rows.total == n + 11  # the log's 10 rows and its metadata message
    assert kept < 13 * rows.total
    assert peak < kept + 3 * BATCH_BYTES
    stamps = [int(t) for b in row_batches(path, rows, ids[0]) for t in b.log_ns]
    assert stamps == [T0 + i for i in range(n)]


def alike(path: Path, name: str) -> tuple[int, int]:
    """(cells read as alike to their batch's middle cell, cells) of the table holding ``name``,
    batch by batch as ``scan`` parses them."""
    root, _ = _root_and_ids(path, name)
    same = cells = 0
    with open(path, "rb") as fh:
        size, usable, leaves = _open_tree(fh, root)
        for a in range(0, leaves.size, PAGES):
            buf, bases = _read(fh, size, leaves[a : a + PAGES])
            cell, page, _ = _cell_starts(buf, bases, usable)
            found = _alike(buf, cell, page, usable)
            cells += cell.size
            same += 0 if found is None else cell.size if found[0] is None else int(found[0].sum())
    return same, cells


def test_records_alike_to_their_batchs_middle_cell_are_read_from_their_values_and_the_others_exactly(tmp_path):
    """Rows of one size are read from their values (their payload size and record header the
    middle cell's, each rowid one more); rows between that differ (another length, a timestamp stored
    in fewer bytes, another topic, a gap of deleted rows, rowid varints that grow a byte at 128 and
    16384) are read exactly, and every topic reads as through sqlite."""
    path = bag(tmp_path, n=10)
    n = 17_000  # past rowid 16384: a third byte in the rowid's varint
    rows: list[tuple[int | None, int, bytes]] = [(None, T0 + i, i.to_bytes(4, "little") * 25) for i in range(n)]
    odd = {500: (None, T0 + 500, bytes(7)), 900: (None, 5, bytes(100)), 1300: (2, T0 + 1300, bytes(100)),
           9000: (None, -(2**40), bytes(100))}
    add_rows(path, [odd.get(i, r) for i, r in enumerate(rows)], "/a")
    add_rows(path, [(None, T0 + i, bytes(100)) for i in range(50)], "/b")
    with sqlite3.connect(path) as con:
        con.execute("DELETE FROM messages WHERE id BETWEEN 3000 AND 3003")
    con.close()
    assert_topics_read_as_sqlite(path)
    data, log = by_pages(path, "/a")
    assert len(data) == n - 5 and data[500] == bytes(7) and log[900] == 5 and log[8995] == -(2**40)  # 1 moved, 4 gone
    same, cells = alike(path, "/a")
    assert cells == n + 11 + 50 - 4 and 0.75 * cells < same < cells  # most alike (a gap: its batch's rows
    # before it are read exactly, their rowids not those counted from the middle cell's), the changed rows not


def test_a_record_alike_but_for_its_data_being_text_is_refused(tmp_path):
    """A value of another type changes the record's header: the cell is read exactly, and refused."""
    path = bag(tmp_path, n=10)
    add_rows(path, [(None, T0 + i, bytes(100)) for i in range(2000)], "/a")
    with sqlite3.connect(path) as con:
        con.execute("UPDATE messages SET data = CAST(data AS TEXT) WHERE id = 1500")
    con.close()
    with pytest.raises(Unusual, match=r"not \(rowid, integer, integer, blob\)"):
        by_pages(path, "/a")
    with pytest.raises(Unusual, match=r"not \(rowid, integer, integer, blob\)"):
        by_rows(path, "/joint_states")


def test_large_messages_in_64_kb_pages_are_read_alike(tmp_path):
    """In 64 kB pages a message of 9 kB has a 3-byte blob size: a 7-byte record header."""
    path = bag(tmp_path, n=10)
    with sqlite3.connect(path) as con:
        con.execute("PRAGMA journal_mode = DELETE")
        con.execute("PRAGMA page_size = 65536")
        con.execute("VACUUM")
    con.close()
    add_rows(path, [(None, T0 + i, i.to_bytes(4, "little") * 2250) for i in range(300)], "/a")
    assert by_pages(path, "/a") == by_sql(path, "/a", "std_msgs/msg/String") == by_rows(path, "/a")
    assert by_pages(path, "/a")[0][299] == (299).to_bytes(4, "little") * 2250
    root, _ = _root_and_ids(path, "/a")
    with open(path, "rb") as fh:
        size, usable, leaves = _open_tree(fh, root)
        buf = _pages(fh, size, leaves[-10:-1])
    assert size == 65536
    cell, page, _ = _cell_starts(buf, np.arange(9) * size, usable)
    found = _alike(buf, cell, page, usable)
    assert found is not None and found[0] is None and found[-1][0] == 7  # all alike, the header 7 bytes


def test_timestamps_and_topic_ids_of_every_width_are_read_from_the_values_of_alike_records(tmp_path):
    """Runs of rows whose timestamps take 3, 6 or 8 bytes (negative ones too) and whose topic ids
    take none (the constants 0 and 1), 1 or 2 bytes, parsed 16 leaf pages at a time: most rows are
    read from their values (alike to their batch's middle cell, of one run or the next), and every
    row, rowid, topic id, timestamp and data, is what sqlite reads."""
    path = bag(tmp_path, n=10)
    runs = [(0, -(2**23) + 5), (1, 2**40), (300, -(2**47)), (7, 2**23 - 900), (1, 2**62)]
    add_rows(path, [(tid, base + i, i.to_bytes(4, "little") * 50) for tid, base in runs for i in range(400)])
    con = read_only(path)
    expected = con.execute("SELECT id, topic_id, timestamp, data FROM messages ORDER BY id").fetchall()
    con.close()
    root, _ = _root_and_ids(path, "/joint_states")
    got, same = [], 0
    with open(path, "rb") as fh:
        size, usable, leaves = _open_tree(fh, root)
        for a in range(0, leaves.size, 16):
            buf, bases = _read(fh, size, leaves[a : a + 16])
            cell, page, _ = _cell_starts(buf, bases, usable)
            found = _alike(buf, cell, page, usable)
            same += 0 if found is None else cell.size if found[0] is None else int(found[0].sum())
            rowid, topic, _, at, length, stamp = _records(buf, cell, page, usable, None)
            got += [(int(r), int(t), int(s), buf[x : x + n].tobytes()) for r, t, s, x, n in zip(rowid, topic, stamp, at, length)]
    assert got == expected and len(got) == 2011
    assert same > 0.75 * len(got)  # (a batch across two runs: the rows of the run not its middle's read exactly)


def test_a_three_level_b_tree_whose_leaves_lie_among_another_tables_pages(tmp_path):
    """512-byte pages: a b-tree of root, interior pages and leaves; each leaf between pages of
    another table, so that the leaves are read page by page rather than with the pages between."""
    path = bag(tmp_path, n=10)
    with sqlite3.connect(path) as con:
        con.execute("PRAGMA journal_mode = DELETE")
        con.execute("PRAGMA page_size = 512")
        con.execute("VACUUM")
        con.execute("CREATE TABLE filler (x BLOB)")
        tid = con.execute("SELECT id FROM topics WHERE name = '/joint_states'").fetchone()[0]
        for i in range(7000):
            con.execute("INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)",
                        (tid, T0 + i, i.to_bytes(4, "little") * 50))
            con.execute("INSERT INTO filler VALUES (?)", (bytes(450),))
    con.close()
    root, _ = _root_and_ids(path, "/joint_states")
    with open(path, "rb") as fh:
        size, usable, leaves = _open_tree(fh, root)
        top = _pages(fh, size, np.array([root]))
        below = _pages(fh, size, np.array([int.from_bytes(top[8:12].tobytes(), "big")]))
        buf, bases = _read(fh, size, leaves[:64])
    assert size == 512 and top[0] == below[0] == 0x05  # root and the level below: interior pages
    assert buf.size == 64 * size and np.array_equal(bases, np.arange(64) * size)  # the leaves alone
    data, log = by_rows(path, "/joint_states")
    assert (data, log) == by_sql(path, "/joint_states", "sensor_msgs/msg/JointState") == by_pages(path, "/joint_states")
    assert log[-7000:] == [T0 + i for i in range(7000)] and data[-1] == (6999).to_bytes(4, "little") * 50


def test_messages_of_one_length_are_handed_over_packed_and_others_where_they_lie(tmp_path):
    """A batch of messages all of one length holds them end to end (the decoder takes them as one
    block); a batch of several lengths points into its pages. Both read as sqlite reads them."""
    path = bag(tmp_path, n=10)
    add_rows(path, [(None, T0 + i, i.to_bytes(4, "little") * 60) for i in range(3000)], "/a")
    add_rows(path, [(None, T0 + i, bytes(i % 300)) for i in range(3000)], "/b")
    root, ids = _root_and_ids(path, "/a")
    rows = scan(path, root)
    packed = list(row_batches(path, rows, ids[0]))
    assert packed and all(np.array_equal(b.offsets, np.arange(b.size) * 240) and b.buf.size == 240 * b.size
                          for b in packed)
    other = list(row_batches(path, rows, _root_and_ids(path, "/b")[1][0]))
    assert other and all(b.buf.size % rows.size == 0 for b in other)  # its pages
    assert messages(packed) == by_sql(path, "/a", "std_msgs/msg/String")
    assert messages(other) == by_sql(path, "/b", "std_msgs/msg/String")
