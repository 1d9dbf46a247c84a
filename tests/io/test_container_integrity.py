"""What the containers hold is what is read: messages in the order they were recorded (a clock
that stepped back is refused, not re-sorted, unless ``sort``), no message dropped for naming an
unknown topic, and no chunk or message inflated past what its container declares.

Files are written here in record order with rosbags' and mcap's writers (which keep the order
they are given); the bombs are real compressed streams of a few KB that inflate to gigabytes.
"""

from __future__ import annotations

import bz2
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from rosbags.typesys import Stores, get_typestore

from mrrtool import BadInput, read_log
from mrrtool.cli import cli
from mrrtool.io.errors import UnsortedTimestamps

TS2 = get_typestore(Stores.ROS2_HUMBLE)
TS1 = get_typestore(Stores.ROS1_NOETIC)
JS = "sensor_msgs/msg/JointState"
T0 = 1_700_000_000 * 10**9
HOUR = 3600 * 10**9
KINDS = ["mcap", "mcap-dir", "db3", "db3-dir", "bag"]


def joint_state(store, stamp_ns, names, pos=(), eff=()):
    T = store.types
    hdr = {"seq": 0} if "seq" in T["std_msgs/msg/Header"].__dataclass_fields__ else {}
    sec, nsec = divmod(int(stamp_ns), 10**9)
    return T[JS](header=T["std_msgs/msg/Header"](**hdr, stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                                                  frame_id=""),
                 name=list(names), position=np.array(pos, float), velocity=np.zeros(0), effort=np.array(eff, float))


def write(kind: str, path: Path, items: list[tuple[str, int, object]]) -> Path:
    """``items``: ``(topic, log_ns, JointState)`` in the order they are written; returns what to read."""
    topics = list(dict.fromkeys(t for t, _, _ in items))
    if kind == "bag":
        from rosbags.rosbag1 import Writer as Ros1Writer

        with Ros1Writer(path) as w:
            conns = {t: w.add_connection(t, JS, typestore=TS1) for t in topics}
            for t, ts, m in items:
                w.write(conns[t], ts, TS1.serialize_ros1(m, JS))
        return path
    from rosbags.rosbag2 import StoragePlugin, Writer

    storage = kind.split("-")[0]
    folder = path.with_suffix("")
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(folder, version=9, storage_plugin=plugin) as w:
        conns = {t: w.add_connection(t, JS, typestore=TS2) for t in topics}
        for t, ts, m in items:
            w.write(conns[t], ts, TS2.serialize_cdr(m, JS))
    if kind.endswith("-dir"):
        return folder
    shutil.move(next(folder.glob(f"*.{storage}")), path)
    shutil.rmtree(folder)
    return path


def stream(kind: str, stamps: np.ndarray, q: np.ndarray) -> list:
    store = TS1 if kind == "bag" else TS2
    return [("/joint_states", int(s), joint_state(store, s, ["a", "b"], q[i])) for i, s in enumerate(stamps)]


def csv_log(path: Path, stamps: np.ndarray, q: np.ndarray) -> Path:
    rows = [f"{(s - T0) / 1e9:.9f},{float(a)!r},{float(b)!r}" for s, (a, b) in zip(stamps, q)]
    path.write_text("time,a/q,b/q\n" + "\n".join(rows) + "\n")
    return path


def make(kind: str, tmp_path: Path, stamps: np.ndarray, q: np.ndarray) -> Path:
    if kind == "csv":
        return csv_log(tmp_path / "log.csv", stamps, q)
    ext = kind.split("-")[0]
    return write(kind, tmp_path / f"log.{ext}", stream(kind, stamps, q))


# ------------------------------------------------------------------------------------------
# time going backwards within one signal: refused without sort, repaired with it
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", [*KINDS, "csv"])
def test_a_clock_step_back_of_an_hour_is_refused_naming_file_topic_and_sample(tmp_path, kind):
    n = 2000
    stamps = T0 + np.arange(n) * 10**6
    stamps[1000:] -= HOUR  # the recorder's clock steps back 1 h mid-log
    q = np.random.default_rng(1).normal(size=(n, 2))
    src = make(kind, tmp_path, stamps, q)
    where = "q columns" if kind == "csv" else "/joint_states"
    with pytest.raises(UnsortedTimestamps) as err:
        read_log(src)
    msg = str(err.value)
    assert msg.startswith(f"{src}: q ({where}") and "1 decreasing timestamps" in msg
    assert "first at sample 1000, t=-3599.000000 s after t=0.999000 s" in msg
    res = CliRunner().invoke(cli, ["convert", str(src), str(tmp_path / "o.csv")])
    assert res.exit_code == 3 and str(src) in res.stderr and "--sort" in res.stderr
    assert not (tmp_path / "o.csv").exists()
    log = read_log(src, sort=True)  # --sort repairs: the hour recorded after the step comes first
    order = np.argsort(stamps, kind="stable")
    np.testing.assert_array_equal(log.q, q[order])
    np.testing.assert_allclose(log.t, (stamps[order] - stamps[0]) / 1e9, rtol=0, atol=1e-9)  # from the first recorded
    assert any("sorted 1 out-of-order samples" in a for a in log.meta["alignment"])


@pytest.mark.parametrize("kind", KINDS)
def test_two_swapped_messages_are_refused_not_silently_sorted(tmp_path, kind):
    n = 300
    stamps = T0 + np.arange(n) * 10**6
    stamps[[100, 101]] = stamps[[101, 100]]  # swapped in the file: log time and stamp alike
    q = np.arange(2 * n, dtype=float).reshape(n, 2)
    src = make(kind, tmp_path, stamps, q)
    with pytest.raises(UnsortedTimestamps, match=r"first at sample 101, t=0\.100000 s after t=0\.101000 s"):
        read_log(src)
    log = read_log(src, sort=True)
    np.testing.assert_array_equal(log.q, q[np.argsort(stamps)])
    assert log.q[100, 0] == 202.0 and log.q[101, 0] == 200.0


@pytest.mark.parametrize("kind", KINDS)
def test_topics_interleaving_out_of_log_time_order_are_read_as_recorded(tmp_path, kind):
    """Two topics whose messages reach the recorder out of log-time order between them (each in
    order on its own): normal, read without a word."""
    store = TS1 if kind == "bag" else TS2
    n = 400
    stamps = T0 + np.arange(n) * 10**6
    q = np.random.default_rng(3).normal(size=(n, 2))
    items = []
    for i, s in enumerate(stamps):
        items.append(("/joint_states", int(s), joint_state(store, s, ["a", "b"], q[i])))
        late = s - 5 * 10**6  # the command of 5 ms ago arrives now
        if i >= 5:
            items.append(("/joint_commands", int(late), joint_state(store, late, ["b", "a"], (), q[i - 5, ::-1] + 1)))
    src = write(kind, tmp_path / f"il.{kind.split('-')[0]}", items)
    log = read_log(src)
    np.testing.assert_array_equal(log.q, q)
    np.testing.assert_array_equal(log.tau_cmd[: n - 5], q[: n - 5] + 1)  # at the times they were stamped
    np.testing.assert_array_equal(log.t, (stamps - stamps[0]) / 1e9)


# ------------------------------------------------------------------------------------------
# db3 rows that name no topic
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["db3", "db3-dir"])
def test_db3_rows_whose_topic_id_names_no_topic_are_refused(tmp_path, kind):
    n = 50
    stamps = T0 + np.arange(n) * 10**6
    q = np.random.default_rng(5).normal(size=(n, 2))
    src = make(kind, tmp_path, stamps, q)
    db = src if kind == "db3" else next(src.glob("*.db3"))
    assert read_log(src).n_samples == n
    with sqlite3.connect(db) as con:
        data = con.execute("SELECT data FROM messages LIMIT 1").fetchone()[0]
        con.executemany("INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)",
                        [(42, int(stamps[-1]) + k, data) for k in range(1, 8)])
    con.close()
    with pytest.raises(BadInput, match=rf"{db.name}: 7 messages name a topic_id its topics table does not hold: "
                                       r"topic_id 42 \(7 rows\)"):
        read_log(src)
    res = CliRunner().invoke(cli, ["inspect", str(src)])
    assert res.exit_code == 3 and "topic_id 42 (7 rows)" in res.stderr


@pytest.mark.parametrize("kind", ["db3", "db3-dir"])
def test_reading_a_wal_mode_db3_leaves_its_folder_as_it_was(tmp_path, kind):
    """rosbag2 writes in WAL mode; a reader must not leave -wal/-shm files beside the input."""
    n = 40
    stamps = T0 + np.arange(n) * 10**6
    q = np.random.default_rng(6).normal(size=(n, 2))
    src = make(kind, tmp_path, stamps, q)
    db = src if kind == "db3" else next(src.glob("*.db3"))
    with sqlite3.connect(db) as con:
        con.execute("PRAGMA journal_mode=WAL")
    con.close()
    before = sorted(p.name for p in db.parent.iterdir())
    np.testing.assert_array_equal(read_log(src).q, q)
    assert CliRunner().invoke(cli, ["inspect", str(src)]).exit_code == 0
    assert sorted(p.name for p in db.parent.iterdir()) == before


def test_changes_still_in_the_wal_of_an_unclosed_db3_are_read(tmp_path):
    """A recorder killed before it checkpointed leaves its last changes in the -wal file only: they
    are read (here the WAL drops the last 10 rows, which the main file still holds)."""
    n = 40
    stamps = T0 + np.arange(n) * 10**6
    q = np.random.default_rng(7).normal(size=(n, 2))
    db = make("db3", tmp_path, stamps, q)
    con = sqlite3.connect(db)
    con.execute("PRAGMA journal_mode=WAL")
    con.execute("PRAGMA wal_autocheckpoint=0")
    con.execute("DELETE FROM messages WHERE id > (SELECT max(id) FROM messages) - 10")
    con.commit()
    crashed = tmp_path / "crashed"
    crashed.mkdir()
    for f in db.parent.glob(db.name + "*"):  # the database and its -wal, copied while still open
        shutil.copy(f, crashed / f.name)
    con.close()
    assert (crashed / (db.name + "-wal")).stat().st_size > 0
    np.testing.assert_array_equal(read_log(crashed / db.name).q, q[: n - 10])


# ------------------------------------------------------------------------------------------
# decompression bombs: KBs on disk, gigabytes inflated
# ------------------------------------------------------------------------------------------
def bomb(compression: str, gigabytes: float = 2.5) -> bytes:
    """A valid compressed stream of zeros, a few KB (lz4: a few MB, its ratio is ~250)."""
    import lz4.frame
    import zstandard

    piece, size = {"bz2": (lambda d: bz2.compress(d, 9), 40 * 2**20), "zstd": (zstandard.compress, 128 * 2**20),
                   "lz4": (lz4.frame.compress, 64 * 2**20)}[compression]
    one = piece(bytes(size))
    return one * int(gigabytes * 2**30 / size)


def measured(args: list[str]) -> tuple[int, str, int]:
    """(exit code, stderr, peak RSS in MB) of ``mrrtool ARGS`` in a child capped at 1.5 GB of
    address space beyond its imports (so a bomb that gets through fails fast, not the machine)."""
    code = ("import atexit, resource, sys\n"
            "from mrrtool.cli import cli\n"
            "import numpy, mrrtool.io\n"
            "vm = int([l for l in open('/proc/self/status') if l.startswith('VmSize')][0].split()[1]) * 1024\n"
            "resource.setrlimit(resource.RLIMIT_AS, (vm + 1536 * 2**20, resource.RLIM_INFINITY))\n"
            "atexit.register(lambda: print('VmHWM', [l for l in open('/proc/self/status')"
            " if l.startswith('VmHWM')][0].split()[1], file=sys.stderr))\n"
            f"cli.main({args!r}, prog_name='mrrtool')\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    lines = res.stderr.strip().splitlines()
    hwm = int(lines[-1].split()[1]) // 1024 if lines and lines[-1].startswith("VmHWM") else -1
    return res.returncode, "\n".join(lines[:-1]), hwm


def assert_refused(src: Path, tmp_path: Path, what: str) -> None:
    for args in (["inspect", str(src)], ["convert", str(src), str(tmp_path / "out.csv")]):
        rc, err, hwm = measured(args)
        assert rc == 3, err
        assert err.startswith("mrrtool: ") and len(err.splitlines()) == 1, err
        assert what in err and "inflates past" in err, err
        assert 0 < hwm < 700, f"peak RSS {hwm} MB"
    assert not (tmp_path / "out.csv").exists()


@pytest.mark.parametrize("compression", ["bz2", "lz4"])
def test_a_ros1_chunk_that_inflates_past_its_declared_size_is_refused(tmp_path, compression):
    from rosbags.rosbag1 import Writer as Ros1Writer

    data = bomb(compression, 2.5 if compression == "bz2" else 1.6)
    src = tmp_path / "bomb.bag"
    w = Ros1Writer(src)
    w.set_compression(Ros1Writer.CompressionFormat[compression.upper()])
    w.compressor = lambda _: data  # the chunk records are declared in the header, the data is the bomb
    with w:
        c = w.add_connection("/joint_states", JS, typestore=TS1)
        for i in range(100):
            w.write(c, T0 + i * 10**6, TS1.serialize_ros1(joint_state(TS1, T0 + i * 10**6, ["a"], [0.5]), JS))
    assert src.stat().st_size < (8 << 20 if compression == "lz4" else 64 << 10)
    assert_refused(src, tmp_path, f"{src}: chunk at byte ")


def test_rosbags_ros1_reader_inflates_within_the_declared_size_too(tmp_path):
    """The rosbags fallback for bags our index reader refuses gets the same bound."""
    from rosbags.rosbag1 import Reader
    from rosbags.rosbag1 import Writer as Ros1Writer

    from mrrtool.io.rosbags_internals import bound_ros1_chunks

    src = tmp_path / "b.bag"
    w = Ros1Writer(src)
    w.set_compression(Ros1Writer.CompressionFormat.BZ2)
    w.compressor = lambda _: bz2.compress(bytes(50 << 20))
    with w:
        c = w.add_connection("/joint_states", JS, typestore=TS1)
        w.write(c, T0, TS1.serialize_ros1(joint_state(TS1, T0, ["a"], [0.5]), JS))
    with Reader(src) as reader:
        bound_ros1_chunks(reader, src)
        with pytest.raises(BadInput, match=r"b\.bag: chunk at byte \d+: bz2 data inflates past its declared \d+ bytes"):
            list(reader.messages())


def mcap_with_chunks(path: Path, compression: str, monkeypatch, index: bool = True) -> Path:
    """A ROS2 MCAP of one chunk whose compressed data is a bomb (the chunk declares its real size)."""
    import lz4.frame
    import zstandard
    from mcap.writer import CompressionType, IndexType
    from mcap.writer import Writer as McapWriter

    data = bomb(compression, 2.5 if compression == "zstd" else 1.6)
    monkeypatch.setattr(zstandard if compression == "zstd" else lz4.frame, "compress", lambda _: data)
    with open(path, "wb") as fh:
        mw = McapWriter(fh, compression=CompressionType[compression.upper()],
                        index_types=IndexType.ALL if index else IndexType.CHUNK)
        mw.start(profile="ros2", library="test")
        sid = mw.register_schema(name=JS, encoding="ros2msg", data=TS2.generate_msgdef(JS, ros_version=2)[0].encode())
        cid = mw.register_channel(topic="/joint_states", message_encoding="cdr", schema_id=sid)
        for i in range(100):
            t = T0 + i * 10**6
            mw.add_message(cid, log_time=t, publish_time=t, data=bytes(TS2.serialize_cdr(joint_state(TS2, t, ["a"], [1.0]), JS)))
        mw.finish()
    monkeypatch.undo()
    return path


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
@pytest.mark.parametrize("index", [True, False], ids=["indexed", "no-message-index"])
def test_an_mcap_chunk_that_inflates_past_its_declared_size_is_refused(tmp_path, monkeypatch, compression, index):
    src = mcap_with_chunks(tmp_path / "bomb.mcap", compression, monkeypatch, index)
    assert src.stat().st_size < (8 << 20 if compression == "lz4" else 128 << 10)
    assert_refused(src, tmp_path, f"{src}: chunk at byte ")


def test_a_rosbag2_message_that_inflates_past_a_sane_ratio_is_refused(tmp_path):
    """rosbag2 per-message compression declares no size: at most 1024x (and 16 MB) is inflated."""
    import zstandard
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

    folder = tmp_path / "msgz"
    w = Writer(folder, version=9, storage_plugin=StoragePlugin.SQLITE3)
    w.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
    with w:
        c = w.add_connection("/joint_states", JS, typestore=TS2)
        for i in range(20):
            t = T0 + i * 10**6
            w.write(c, t, TS2.serialize_cdr(joint_state(TS2, t, ["a"], [float(i)]), JS))
    assert read_log(folder).q[:, 0].tolist() == [float(i) for i in range(20)]  # per-message zstd is read
    db = next(folder.glob("*.db3"))
    with sqlite3.connect(db) as con:
        con.execute("UPDATE messages SET data = ? WHERE id = 3", (zstandard.compress(bytes(1 << 30)),))
    con.close()
    assert db.stat().st_size < 1 << 20
    rc, err, hwm = measured(["inspect", str(folder)])
    assert rc == 3 and "/joint_states: a message logged at" in err and "inflates past" in err, err
    assert 0 < hwm < 700, f"peak RSS {hwm} MB"


def test_a_rosbag2_file_that_inflates_past_a_sane_ratio_is_refused_before_rosbags_inflates_it(tmp_path):
    """rosbag2 file compression: rosbags inflates each file to a temporary copy on opening the
    folder; a file inflating past 1024x its size is refused first (with a few MB of memory)."""
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

    folder = tmp_path / "filez"
    w = Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP)
    w.set_compression(CompressionMode.FILE, CompressionFormat.ZSTD)
    with w:
        c = w.add_connection("/joint_states", JS, typestore=TS2)
        for i in range(20):
            t = T0 + i * 10**6
            w.write(c, t, TS2.serialize_cdr(joint_state(TS2, t, ["a"], [float(i)]), JS))
    assert read_log(folder).q[:, 0].tolist() == [float(i) for i in range(20)]
    storage = next(folder.glob("*.zstd"))
    storage.write_bytes(bomb("zstd"))
    assert storage.stat().st_size < 128 << 10
    with pytest.raises(BadInput, match=rf"filez: {storage.name}: zstd data inflates past \d+ bytes \(1024x its size\)"):
        read_log(folder)


def test_a_db3_message_that_is_not_a_blob_is_refused(tmp_path):
    n = 30
    src = make("db3", tmp_path, T0 + np.arange(n) * 10**6, np.zeros((n, 2)))
    with sqlite3.connect(src) as con:
        con.execute("UPDATE messages SET data = 12345 WHERE id = 3")
    con.close()
    with pytest.raises(BadInput, match=r"log\.db3: /joint_states: rows 1\.\.16384 hold messages that are not blobs"):
        read_log(src)
