"""``detect-faults --follow`` on an MCAP or ROS1 bag being written, and on a live Foxglove server.

The samples are the built-in simulator's (a free-swinging fault on j2 at 1.5 s) as
``sensor_msgs/JointState`` CDR/ROS1 messages on ``/joint_states`` and ``/joint_commands``; the MCAP
is written by the ``mcap`` library's writer as a recorder would (chunks flushed as they fill, or no
chunks), the bag by rosbags' writer and revealed chunk by chunk, the live stream by the
``foxglove-sdk`` package's own WebSocket server. The follower is a separate process.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from faults.test_follow_tail import DETECT, FAULT_T, assert_fault_found, events, follower, wait_caught_up
from rosbags.typesys import Stores, get_typestore

T0_NS = 1_700_000_000_000_000_000
STORE = get_typestore(Stores.ROS2_HUMBLE)
JS = "sensor_msgs/msg/JointState"
JS_DEF = STORE.generate_msgdef(JS, ros_version=2)[0]


@pytest.fixture(scope="module")
def sim():
    from mrrtool.sim.scenarios import fault_experiment

    return fault_experiment(fault="free-swinging", fault_joint="j2", fault_time=FAULT_T, duration=2.0)


def joint_state(t_ns: int, names, position, velocity, effort, ros1: bool = False) -> bytes:
    """One sensor_msgs/JointState, serialized (CDR, or ROS1 with ``ros1``)."""
    m = STORE.types
    header = m["std_msgs/msg/Header"](stamp=m["builtin_interfaces/msg/Time"](sec=t_ns // 10**9, nanosec=t_ns % 10**9),
                                      frame_id="")
    msg = m[JS](header=header, name=list(names), position=np.asarray(position, float),
                velocity=np.asarray(velocity, float), effort=np.asarray(effort, float))
    if ros1:
        return bytes(STORE.serialize_ros1(msg, JS))
    return bytes(STORE.serialize_cdr(msg, JS))


def messages(log, ros1=False):
    """(log time ns, topic, bytes) of the log's samples, states then commands per sample."""
    out = []
    for k in range(log.n_samples):
        t = T0_NS + int(round(log.t[k] * 1e9))
        out.append((t, "/joint_states", joint_state(t, log.joint_names, log.q[k], log.dq[k], log.tau_s[k], ros1)))
        empty = np.zeros(0)
        out.append((t, "/joint_commands", joint_state(t, log.joint_names, empty, empty, log.tau_cmd[k], ros1)))
    return out


def n_before(log) -> int:
    return int(np.searchsorted(log.t, FAULT_T - 0.1))


class McapRecorder:
    """An MCAP being recorded with the ``mcap`` library's writer, flushed as a recorder does."""

    def __init__(self, path: Path, chunked: bool, compression: str = "zstd"):
        from mcap.writer import CompressionType, Writer

        self.fh = open(path, "wb")
        self.writer = Writer(self.fh, chunk_size=8192, use_chunking=chunked,
                             compression=CompressionType[compression.upper()])
        self.writer.start(profile="ros2", library="test recorder")
        schema = self.writer.register_schema(JS, "ros2msg", JS_DEF.encode())
        self.ids = {t: self.writer.register_channel(t, "cdr", schema) for t in ("/joint_states", "/joint_commands")}
        self.fh.flush()

    def write(self, msgs):
        for t, topic, data in msgs:
            self.writer.add_message(self.ids[topic], log_time=t, data=data, publish_time=t)
        self.fh.flush()

    def close(self):
        self.writer.finish()
        self.fh.close()


@pytest.mark.slow
@pytest.mark.parametrize("chunked,compression", [(True, "zstd"), (True, "lz4"), (False, "none")])
def test_growing_mcap(sim, tmp_path, chunked, compression):
    """No summary until the recorder closes the file: every complete record (chunk) is read as it
    lands, the fault written after the follower caught up is found, the closed file ends the run."""
    msgs = messages(sim)
    k = 2 * n_before(sim)
    path = tmp_path / "rec.mcap"
    rec = McapRecorder(path, chunked, compression)
    rec.write(msgs[:k])
    proc = follower(str(path), "--follow", "--fail-on-fault", *DETECT)
    wait_caught_up(proc, path)
    time.sleep(0.5)
    assert proc.poll() is None, proc.communicate()
    rec.write(msgs[k:])
    rec.close()
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    evs = events(out)
    assert_fault_found(evs)
    # t counts from the first sample, as the CSV's time column does
    assert abs(evs[0]["t"] - [e for e in evs if e["event"] == "alarm"][0]["t"]) < 1e-9
    summary = err.strip().splitlines()[-1]
    assert summary.startswith(f"mrrtool: {path}: {sim.n_samples} rows"), err


def wait_read_to(proc, path: Path, offset: int, timeout: float = 300.0) -> None:
    """Until the follower's read position in ``path`` (/proc/PID/fdinfo) is at ``offset``."""
    target, deadline = str(path.resolve()), time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        for fd in Path(f"/proc/{proc.pid}/fd").iterdir():
            try:
                if os.readlink(fd) == target and int(Path(f"/proc/{proc.pid}/fdinfo/{fd.name}").read_text().split()[1]) >= offset:
                    return
            except OSError:
                pass
        time.sleep(0.02)


def bag_records(data: bytes):
    """(start, header start, header length, data length) of each top-level record of a bag."""
    pos, out = 13, []
    while pos < len(data):
        hlen = int.from_bytes(data[pos : pos + 4], "little")
        dlen = int.from_bytes(data[pos + 4 + hlen : pos + 8 + hlen], "little")
        out.append((pos, pos + 4, hlen, dlen))
        pos += 8 + hlen + dlen
    return out


@pytest.mark.slow
def test_growing_bag(sim, tmp_path):
    """A ROS1 bag written as ``rosbag record`` does: a chunk's header first with sizes 0, its
    records, then the sizes filled in; the open chunk is waited for, nothing read twice or lost."""
    from mrrtool.io import write_log

    full = tmp_path / "full.bag"
    write_log(sim, full, compression="none")
    data = full.read_bytes()
    chunks = [r for r in bag_records(data) if b"op=\x05" in data[r[1] : r[1] + r[2]]]
    assert len(chunks) >= 2
    start, hstart, hlen, dlen = chunks[-1]
    header = data[hstart : hstart + hlen]
    size_at = header.index(b"size=") + 5
    open_header = header[:size_at] + b"\0\0\0\0" + header[size_at + 4 :]
    path = tmp_path / "rec.bag"
    path.write_bytes(data[:hstart] + open_header + b"\0\0\0\0" + data[hstart + hlen + 4 : hstart + hlen + 4 + dlen])
    proc = follower(str(path), "--follow", "--idle-timeout", "5", *DETECT)
    wait_read_to(proc, path, start)  # at the open chunk: waiting for it
    time.sleep(0.5)
    assert proc.poll() is None
    with open(path, "r+b") as f:  # the recorder closes the chunk: its sizes, then what follows
        f.seek(hstart)
        f.write(header + dlen.to_bytes(4, "little"))
        f.seek(0, 2)
        f.write(data[hstart + hlen + 4 + dlen :])
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert_fault_found(events(out))
    assert err.strip().splitlines()[-1].startswith(f"mrrtool: {path}: {sim.n_samples} rows"), err


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LiveRobot:
    """The foxglove-sdk's WebSocket server publishing the run's JointStates (CDR, ros2msg schema)."""

    def __init__(self, port: int):
        import foxglove

        self.subscribed = threading.Event()
        topics: set[str] = set()

        class Listener(foxglove.ServerListener):
            def on_subscribe(self, client, channel):
                topics.add(channel.topic)
                if topics >= {"/joint_states", "/joint_commands"}:
                    outer.subscribed.set()

        outer = self

        self.ctx = foxglove.Context()
        schema = foxglove.Schema(name=JS, encoding="ros2msg", data=JS_DEF.encode())
        self.channels = {t: foxglove.Channel(t, schema=schema, message_encoding="cdr", context=self.ctx)
                         for t in ("/joint_states", "/joint_commands")}
        self.server = foxglove.start_server(host="127.0.0.1", port=port, server_listener=Listener(), context=self.ctx)

    def publish(self, msgs, rate_hz: float = 4000.0):
        start = time.perf_counter()
        for i, (t, topic, data) in enumerate(msgs):
            self.channels[topic].log(data, log_time=t)
            while time.perf_counter() - start < i / rate_hz:
                pass

    def stop(self):
        self.server.stop()


@pytest.mark.slow
def test_live_server_and_reconnection():
    """Subscribes by schema name, decodes CDR through the advertised definition, finds the fault;
    when the server goes away and comes back on the same port, connects again (a fresh detector)."""
    from mrrtool.sim.scenarios import fault_experiment

    log = fault_experiment(fault="free-swinging", fault_joint="j2", fault_time=FAULT_T, duration=2.0)
    msgs = messages(log)
    port = free_port()
    robot = LiveRobot(port)
    proc = follower(f"ws://127.0.0.1:{port}", "--follow", "--idle-timeout", "4", "--fail-on-fault", *DETECT)
    try:
        assert robot.subscribed.wait(120), "the follower did not subscribe"
        robot.publish(msgs)
        time.sleep(1.0)
        robot.stop()
        time.sleep(0.5)
        robot = LiveRobot(port)
        assert robot.subscribed.wait(30), "the follower did not connect again"
        robot.publish(msgs)
        out, err = proc.communicate(timeout=60)
    finally:
        robot.stop()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    evs = events(out)
    alarms = [e for e in evs if e["event"] == "alarm" and e["joint"] == "j2"]
    assert len(alarms) == 2 and all(FAULT_T <= a["t"] <= FAULT_T + 0.05 for a in alarms), evs
    assert "connection lost" in err and "connected again" in err
    assert err.strip().splitlines()[-1].startswith(f"mrrtool: ws://127.0.0.1:{port}: {2 * log.n_samples} rows"), err


def test_live_needs_a_server_address():
    r = subprocess.run([sys.executable, "-m", "mrrtool", "detect-faults", "ws://", "--follow", "--idle-timeout", "1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 3, r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("mrrtool: error: ws://: not a WebSocket address")


@pytest.mark.slow
def test_sigterm_while_compiling_is_clean(tmp_path):
    """A cold kernel cache (an empty NUMBA_CACHE_DIR): the compile is announced before anything is
    read; a SIGTERM during it ends with the summary of what was processed, no traceback."""
    from mrrtool.sim.scenarios import fault_experiment

    log = fault_experiment(fault="free-swinging", fault_joint="j2", fault_time=FAULT_T, duration=2.0)
    path = tmp_path / "run.csv"
    from mrrtool.io import write_log

    write_log(log, path)
    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    proc = subprocess.Popen([sys.executable, "-m", "mrrtool", "detect-faults", str(path), "--follow", *DETECT],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    first = proc.stderr.readline()
    assert first.startswith("mrrtool: compiling the numerical kernels of the streaming detector"), first
    wait_caught_up(proc, path)
    time.sleep(0.3)
    assert proc.poll() is None
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert out == ""
    assert "Traceback" not in err and "Exception ignored" not in err, err
    summary = err.strip().splitlines()[-1]
    assert summary.startswith(f"mrrtool: {path}: 0 rows; alarms: none; stopped while the kernels compiled: "), summary
    assert summary.endswith(f"{log.n_samples} more rows read, not analysed"), summary


def test_events_mcap_from_a_whole_log(sim, tmp_path):
    """--events writes the alarms as foxglove.Log JSON on /mrrtool/events, on the log's own time."""
    from mcap.reader import make_reader

    from mrrtool.io import write_log

    path = tmp_path / "run.mcap"
    write_log(sim.replace(t0_ns=T0_NS), path)
    out = tmp_path / "events.mcap"
    r = subprocess.run([sys.executable, "-m", "mrrtool", "detect-faults", str(path), "--events", str(out), *DETECT],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    with open(out, "rb") as f:
        reader = make_reader(f)
        found = [(schema.name, channel.topic, msg.log_time, json.loads(msg.data))
                 for schema, channel, msg in reader.iter_messages()]
    assert {(s, c) for s, c, _, _ in found} == {("foxglove.Log", "/mrrtool/events")}
    alarm = next(d for _, _, _, d in found if d["event"] == "alarm")
    assert alarm["joint"] == "j2" and FAULT_T <= alarm["t"] <= FAULT_T + 0.05 and alarm["level"] == 4
    t_ns = next(t for _, _, t, d in found if d is alarm)
    assert t_ns == T0_NS + round(alarm["t"] * 1e9)
    assert any(d["event"] == "isolation" and d["fault_type"] == "free-swinging" for _, _, _, d in found)


@pytest.mark.slow
def test_events_mcap_with_follow(sim, tmp_path):
    """With --follow the MCAP holds the events printed on stdout, on the recording's time (a bag's
    first sample plus t); the file appears when the run ends."""
    from mcap.reader import make_reader

    from mrrtool.io import write_log

    path = tmp_path / "run.bag"
    write_log(sim.replace(t0_ns=T0_NS), path)
    out = tmp_path / "events.mcap"
    proc = follower(str(path), "--follow", "--events", str(out), *DETECT)
    stdout, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    printed = events(stdout)
    assert_fault_found(printed)
    with open(out, "rb") as f:
        found = [(msg.log_time, json.loads(msg.data)) for _, _, msg in make_reader(f).iter_messages()]
    assert [{k: v for k, v in d.items() if k not in ("timestamp", "level", "message", "name", "file", "line")}
            for _, d in found] == printed
    first_sample = T0_NS + round(sim.t[0] * 1e9)
    assert [t for t, _ in found] == [first_sample + round(e["t"] * 1e9) for e in printed]
