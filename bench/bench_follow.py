"""Benchmark of ``detect-faults --follow``: prints figures, asserts nothing.

1. cost: µs per sample (reading + detection) for 6 joints, from a CSV and an MCAP, with the rows
   arriving together (a whole read) and one by one (each sample its own block);
2. latency, growing MCAP: a writer process appends to an MCAP (no chunks, flushed after every
   sample, as a recorder writing straight to disk) at 1 kHz × 6 joints with intermittent faults;
   ``mrrtool detect-faults FILE --follow`` runs as a separate process, and each alarm line's
   arrival on its stdout is timed against the moment its sample was flushed (the first
   ``PRIME_S`` are written at once and the pacing starts when the follower has reported their
   alarm: its start-up and any compile are not in the figures);
3. latency, live server: the same samples published at 1 kHz by the ``foxglove-sdk`` WebSocket
   server, from the ``log`` call of the sample to its alarm line.

The samples: the simulator's fault-free runs as 6 joints (``bench_faults.six_joint_robot``),
with a +0.5 N·m step on one joint's τ_s for 0.3 s every 0.5 s, rotating over the joints, and the
sliding-window threshold, so that alarms and clears keep coming. Medians and 99th percentiles over all alarms; this machine is
shared, so the absolute values move with its load.

    .venv/bin/python bench/bench_follow.py [--seconds 30] [--only cost|mcap|live]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_faults import six_joint_robot

from mrrtool import JointLog
from mrrtool.sim.scenarios import fault_experiment

T0_NS = 1_700_000_000_000_000_000
JOINTS = tuple(f"j{i}" for i in range(1, 7))
JS = "sensor_msgs/msg/JointState"
STEP_NM, STEP_S, EVERY_S = 0.5, 0.3, 0.5
DETECT = ("--threshold", "sliding", "--window", "0.5")  # alarms and clears at every step
PRIME_S = 3.0  # sent at once; timed from the follower's first alarm on


def faulty_log(seconds: float) -> JointLog:
    runs = [fault_experiment(noise="realistic", seed=s, duration=seconds) for s in range(3)]
    t = runs[0].t
    tau_s = np.hstack([r.tau_s for r in runs])
    for n, start in enumerate(np.arange(2.0, seconds - STEP_S, EVERY_S)):
        tau_s[(t >= start) & (t < start + STEP_S), n % 6] += STEP_NM
    return JointLog(t=t, q=np.hstack([r.q for r in runs]), dq=np.hstack([r.dq for r in runs]),
                    tau_cmd=np.hstack([r.tau_cmd for r in runs]), tau_s=tau_s, joint_names=JOINTS)


def robot_file(folder: Path) -> Path:
    """The 6-joint robot as a robot file, for the follower process."""
    from mrrtool.robot import robot_to_toml

    path = folder / "six.toml"
    path.write_text(robot_to_toml(six_joint_robot()))
    return path


def cost(log: JointLog, folder: Path) -> None:
    from mrrtool.faults.thresholds import parse_threshold
    from mrrtool.follow import FollowMonitor
    from mrrtool.io import write_log
    from mrrtool.io.follow import Idle, Rows

    robot = six_joint_robot()
    for ext in ("csv", "mcap"):
        path = folder / f"cost.{ext}"
        write_log(log, path)
        m = FollowMonitor(str(path), robot, poll_s=0.001, threshold=parse_threshold("sliding", window=0.5))
        m.warm_up()
        items = []
        t0 = time.perf_counter()
        for item in m._items():
            if isinstance(item, Idle) and m.source.endswith("csv"):
                break
            items.append(item)
        read = time.perf_counter() - t0
        t0 = time.perf_counter()
        for item in items:
            for _ in m._handle(item):
                pass
        detect = time.perf_counter() - t0
        n = m.rows
        singles = []  # the same samples, each its own block (a sample arriving alone)
        for item in items:
            if isinstance(item, Rows):
                singles += [Rows(item.lines[i : i + 1], item.t[i : i + 1], item.dq[i : i + 1], item.tau_cmd[i : i + 1],
                                 item.tau_s[i : i + 1]) for i in range(item.t.size)]
            else:
                singles.append(item)
        m.rows = 0
        t0 = time.perf_counter()
        for item in singles:
            for _ in m._handle(item):
                pass
        alone = time.perf_counter() - t0
        print(f"cost, {ext}, 6 joints, {n} samples: read {read / n * 1e6:.1f} + detect {detect / n * 1e6:.1f} "
              f"= {(read + detect) / n * 1e6:.1f} us/sample as read together; detect alone per sample "
              f"{alone / n * 1e6:.1f} us (target <= 60)")


def _alarm_lines(proc, arrivals: list, stop: threading.Event) -> None:
    for line in proc.stdout:
        now = time.monotonic()
        ev = json.loads(line)
        if ev["event"] == "alarm":
            arrivals.append((ev["t"], now))
    stop.set()


def _latency(name: str, written: np.ndarray, arrivals: list, proc) -> None:
    if not arrivals:
        print(f"latency, {name}: no alarm line; the follower said: {proc.stderr.read()[-500:]}")
        return
    lat = np.array([now - written[int(round(t * 1000))] for t, now in arrivals
                    if not np.isnan(written[int(round(t * 1000))])]) * 1e3
    if os.environ.get("BENCH_VERBOSE"):
        print(np.round(lat).astype(int).tolist())
    print(f"latency, {name}, 1 kHz x 6 joints: {lat.size} alarms, median {np.median(lat):.1f} ms, "
          f"p99 {np.percentile(lat, 99):.1f} ms, max {lat.max():.1f} ms (target median <= 50, p99 <= 200)")


def warm_cache(log: JointLog, folder: Path, robot: Path) -> None:
    """One follower run on a short CSV from stdin, so the measured ones load compiled kernels."""
    from mrrtool.io import write_log

    csv = folder / "warm.csv"
    write_log(log.window(0.0, 3.0), csv)
    subprocess.run([sys.executable, "-m", "mrrtool", "detect-faults", "-", "--follow", "--robot", str(robot), *DETECT],
                   stdin=open(csv), capture_output=True, check=False)


def _follower(source: str, robot: Path, *extra: str):
    return subprocess.Popen([sys.executable, "-m", "mrrtool", "detect-faults", source, "--follow", "--robot",
                             str(robot), *DETECT, *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _messages(log: JointLog) -> list[tuple[bytes, bytes]]:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    out = []
    for k in range(log.n_samples):
        ns = T0_NS + int(round(log.t[k] * 1e9))
        header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                                          frame_id="")
        state = T[JS](header=header, name=list(JOINTS), position=log.q[k], velocity=log.dq[k], effort=log.tau_s[k])
        command = T[JS](header=header, name=list(JOINTS), position=np.zeros(0), velocity=np.zeros(0),
                        effort=log.tau_cmd[k])
        out.append((bytes(store.serialize_cdr(state, JS)), bytes(store.serialize_cdr(command, JS))))
    return out


def _paced(msgs, send, arrivals: list) -> np.ndarray:
    """Send the first PRIME_S at once and wait for the follower's first alarm (it has started,
    loaded or compiled its kernels and caught up), then the rest at 1 kHz; the send times."""
    written = np.full(len(msgs), np.nan)
    prime = int(PRIME_S * 1000)
    for k in range(prime):
        send(k, *msgs[k])
    deadline = time.monotonic() + 900
    while not arrivals and time.monotonic() < deadline:
        time.sleep(0.05)
    start = time.monotonic() - prime * 1e-3
    for k in range(prime, len(msgs)):
        while time.monotonic() < start + k * 1e-3:
            pass
        send(k, *msgs[k])
        written[k] = time.monotonic()
    return written


def mcap_latency(log: JointLog, folder: Path, robot: Path) -> None:
    from mcap.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    msgs = _messages(log)
    definition = get_typestore(Stores.ROS2_HUMBLE).generate_msgdef(JS, ros_version=2)[0]
    path = folder / "growing.mcap"
    fh = open(path, "wb")
    w = Writer(fh, use_chunking=False)
    w.start(profile="ros2", library="bench recorder")
    schema = w.register_schema(JS, "ros2msg", definition.encode())
    states, commands = w.register_channel("/joint_states", "cdr", schema), w.register_channel("/joint_commands", "cdr", schema)
    fh.flush()
    proc = _follower(str(path), robot)
    arrivals: list = []
    done = threading.Event()
    threading.Thread(target=_alarm_lines, args=(proc, arrivals, done), daemon=True).start()
    time.sleep(1)
    def send(k, state, command):
        ns = T0_NS + int(round(log.t[k] * 1e9))
        w.add_message(states, log_time=ns, data=state, publish_time=ns)
        w.add_message(commands, log_time=ns, data=command, publish_time=ns)
        fh.flush()

    written = _paced(msgs, send, arrivals)
    w.finish()
    fh.close()
    proc.wait(timeout=120)
    done.wait(10)
    _latency("growing MCAP (unchunked, flushed per sample)", written, arrivals, proc)


def live_latency(log: JointLog, folder: Path, robot: Path) -> None:
    import socket

    import foxglove
    from rosbags.typesys import Stores, get_typestore

    msgs = _messages(log)
    definition = get_typestore(Stores.ROS2_HUMBLE).generate_msgdef(JS, ros_version=2)[0]
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    subscribed = threading.Event()
    topics: set = set()

    class Listener(foxglove.ServerListener):
        def on_subscribe(self, client, channel):
            topics.add(channel.topic)
            if len(topics) == 2:
                subscribed.set()

    ctx = foxglove.Context()
    schema = foxglove.Schema(name=JS, encoding="ros2msg", data=definition.encode())
    ch = {t: foxglove.Channel(t, schema=schema, message_encoding="cdr", context=ctx)
          for t in ("/joint_states", "/joint_commands")}
    server = foxglove.start_server(host="127.0.0.1", port=port, server_listener=Listener(), context=ctx,
                                   message_backlog_size=1 << 16)  # the first PRIME_S come at once
    proc = _follower(f"ws://127.0.0.1:{port}", robot)
    arrivals: list = []
    done = threading.Event()
    threading.Thread(target=_alarm_lines, args=(proc, arrivals, done), daemon=True).start()
    subscribed.wait(300)
    time.sleep(1)
    def send(k, state, command):
        ns = T0_NS + int(round(log.t[k] * 1e9))
        ch["/joint_states"].log(state, log_time=ns)
        ch["/joint_commands"].log(command, log_time=ns)

    written = _paced(msgs, send, arrivals)
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=120)
    server.stop()
    done.wait(10)
    _latency("live Foxglove server", written, arrivals, proc)
    print(f"  {len(msgs)} samples sent; the follower: {proc.stderr.read().strip().splitlines()[-1]}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--only", choices=("cost", "mcap", "live"))
    args = ap.parse_args()
    log = faulty_log(args.seconds)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        if args.only in (None, "cost"):
            cost(log, folder)
        robot = robot_file(folder)
        warm_cache(log, folder, robot)
        if args.only in (None, "mcap"):
            mcap_latency(log, folder, robot)
        if args.only in (None, "live"):
            live_latency(log, folder, robot)


if __name__ == "__main__":
    main()
