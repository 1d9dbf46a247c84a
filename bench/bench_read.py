"""Read speed of mrrtool's log readers (docs/design.md, "Reading fast and lean").

A 1-hour, 1 kHz, 6-joint recording (3.6 M sensor_msgs/JointState with position, velocity and
effort) is generated into /tmp (reused on later runs), written as ROS2 MCAP, ``.db3``, ROS1 bag and
canonical CSV (all with ``mrrtool.write_log``) and as a rosbag2 folder (metadata.yaml and the
MCAP's messages, as ``ros2 bag record`` leaves it, with rosbags' writer), and each is read back with ``mrrtool.read_log`` in a
fresh subprocess. Printed per
format (medians of interleaved rounds): wall time, messages (rows) per second, peak RSS of the
reading process above its RSS after the imports and a small read of the same format, the size of
the resulting JointLog arrays and the ratio of the two, and the time of the read followed by
``sha256_of`` of the input (what ``--json`` adds; taken beside the read by the readers that seek,
``digests.hash_beside``); with ``--before DIR`` (a folder holding an
older ``mrrtool`` package, e.g. from ``git archive``) the same figures for that code, read in the
same rounds, and its time as a ratio to this checkout's. Also: rosbags' own per-message
deserialisation rate on the same MCAP, for comparison, and the read times of the folder and the
``.db3`` as ratios to the bare MCAP's, each from one round. Figures only, no assertions. The machine is shared: figures
measured while other jobs run are pessimistic.

    .venv/bin/python bench/bench_read.py            # full size (3.6 M messages)
    .venv/bin/python bench/bench_read.py --n 600000 # 10 minutes: quicker
    mkdir -p /tmp/before && git archive HEAD~5 mrrtool | tar -x -C /tmp/before
    .venv/bin/python bench/bench_read.py --n 600000 --before /tmp/before
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

OUT = Path(os.environ.get("MRRTOOL_BENCH_DIR", "/tmp/mrrtool-bench"))
JOINTS = 6


def make_log(n: int):
    from mrrtool.log import JointLog

    t = np.arange(n) * 1e-3  # 1 kHz; multiples of 1 ms are exact on the ns grid after rounding
    k = np.arange(JOINTS)
    phase = t[:, None] * (0.5 + 0.1 * k) * 2 * np.pi
    q = 0.8 * np.sin(phase) + 0.01 * k
    dq = 0.8 * (0.5 + 0.1 * k) * 2 * np.pi * np.cos(phase)
    rng = np.random.default_rng(0)
    tau = 2.0 * np.sin(0.7 * phase + 0.3) + 0.05 * rng.standard_normal((n, JOINTS))
    return JointLog(t=t, joint_names=tuple(f"j{i + 1}" for i in range(JOINTS)), q=q, dq=dq, tau_s=tau,
                    meta={"bench": "read"}, t0_ns=1_700_000_000_000_000_000)


def generate(n: int) -> dict[str, Path]:
    from mrrtool.io import write_log

    OUT.mkdir(parents=True, exist_ok=True)
    paths = {fmt: OUT / f"js_{n}.{ext}" for fmt, ext in (("ros2-mcap", "mcap"), ("ros2-dir", "dir"), ("ros2-db3", "db3"),
                                                         ("ros1", "bag"), ("csv", "csv"))}
    log = None
    for fmt, path in paths.items():
        if path.exists():
            continue
        if fmt == "ros2-dir":
            continue  # made from the bare MCAP below
        if log is None:
            t = time.perf_counter()
            log = make_log(n)
            print(f"generated {n} samples in memory in {time.perf_counter() - t:.1f} s", file=sys.stderr)
        t = time.perf_counter()
        write_log(log, path)
        dt = time.perf_counter() - t
        print(f"wrote {path} ({path.stat().st_size / 1e6:.0f} MB) in {dt:.1f} s "
              f"({n / dt / 1e3:.0f} k messages/s)", file=sys.stderr)
    if not paths["ros2-dir"].exists():
        rosbag2_folder(paths["ros2-mcap"], paths["ros2-dir"])
    paths["ros2-mcap-raw"] = next(paths["ros2-dir"].glob("*.mcap"))  # the folder's file, read bare
    return paths


def rosbag2_folder(mcap: Path, folder: Path) -> None:
    """What ``ros2 bag record`` leaves: a folder with metadata.yaml and one .mcap, holding the
    messages of ``mcap`` (copied one by one with rosbags' reader and writer)."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    t = time.perf_counter()
    with Reader(mcap) as reader, Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=store) for c in reader.connections}
        for conn, ts, raw in reader.messages():
            writer.write(conns[conn.id], ts, raw)
    print(f"wrote {folder} (rosbag2 folder) in {time.perf_counter() - t:.1f} s", file=sys.stderr)


def _vm_hwm() -> int:
    """Peak resident set of this process (bytes). VmHWM belongs to the process image, whereas
    ru_maxrss survives exec and would report the RSS of the parent at fork time."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def _rss() -> int:
    """Current resident set of this process (bytes)."""
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def measure(path: str, warm: str) -> None:
    """Run in a subprocess: read_log once, print JSON figures. ``warm``: a small file of the same
    format read first, so that the modules the reader imports on first use are in the baseline."""
    from mrrtool.io import read_log
    from mrrtool.results import sha256_of

    read_log(warm)
    baseline = _rss()
    t = time.perf_counter()
    log = read_log(path)
    dt = time.perf_counter() - t
    arrays = log.t.nbytes + sum(getattr(log, s).nbytes for s in log.signals)
    peak = _vm_hwm()
    sha256_of(path)  # what --json adds: the input's digest (taken during the read where the reader can)
    hashed = time.perf_counter() - t
    print(json.dumps({"n": log.n_samples, "seconds": dt, "hashed_seconds": hashed, "arrays_bytes": arrays,
                      "peak_rss": peak, "baseline_rss": baseline, "signals": list(log.signals), "joints": log.n_joints}))


def measure_baseline(path: str, limit: int) -> None:
    """rosbags alone: iterate the MCAP and deserialize each JointState (first ``limit``)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    t = time.perf_counter()
    n = 0
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic != "/joint_states":
                continue
            reader.deserialize(raw, conn.msgtype)
            n += 1
            if n >= limit:
                break
    print(json.dumps({"n": n, "seconds": time.perf_counter() - t}))


def run(cmd: list[str], tree: str | None = None) -> dict:
    """One measurement in a fresh interpreter; ``tree``: a folder holding another ``mrrtool``
    package to measure instead of this checkout's (e.g. ``git archive`` of an older commit)."""
    env = dict(os.environ, PYTHONPATH=tree) if tree else None
    out = subprocess.run([sys.executable, __file__, *cmd], check=True, capture_output=True, text=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=3_600_000, help="messages (default 3.6 M = 1 h at 1 kHz)")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds; medians printed")
    ap.add_argument("--before", help="folder with an older mrrtool package, measured in the same rounds")
    ap.add_argument("--measure", nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--baseline", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure:
        return measure(*args.measure)
    if args.baseline:
        return measure_baseline(args.baseline, 200_000)
    paths = generate(args.n)
    warm = generate(1000)
    trees = {"now": None, **({"before": args.before} if args.before else {})}
    results: dict[tuple[str, str], list[dict]] = {(f, k): [] for f in paths for k in trees}
    for _ in range(args.rounds):  # interleaved: each round reads every file with every tree
        for fmt, path in paths.items():
            for key, tree in trees.items():
                results[fmt, key].append(run(["--measure", str(path), str(warm[fmt])], tree))
    print(f"read_log of a {args.n}-message, {JOINTS}-joint JointState recording "
          f"(position, velocity, effort); nproc={os.cpu_count()}, medians of {args.rounds} interleaved rounds")
    print(f"{'format':14} {'code':7} {'seconds':>8} {'k msg/s':>9} {'peak MB':>8} {'arrays MB':>10} "
          f"{'peak/arrays':>12} {'before/now':>11} {'+sha256 s':>10}")
    for fmt in paths:
        for key in trees:
            rs = results[fmt, key]
            if any(r["n"] != args.n for r in rs):
                print(f"{fmt}: read a wrong number of messages (expected {args.n}): figure not meaningful")
            sec = statistics.median(r["seconds"] for r in rs)
            peak = statistics.median(r["peak_rss"] - r["baseline_rss"] for r in rs)
            arrays = rs[0]["arrays_bytes"]
            speedup = ""
            if key == "before":
                speedup = f"{sec / statistics.median(r['seconds'] for r in results[fmt, 'now']):10.2f}x"
            hashed = statistics.median(r.get("hashed_seconds", r["seconds"]) for r in rs)
            print(f"{fmt:14} {key:7} {sec:8.2f} {args.n / sec / 1e3:9.0f} {peak / 1e6:8.0f} "
                  f"{arrays / 1e6:10.0f} {peak / arrays:12.2f} {speedup:>11} {hashed:10.2f}")
    print("peak MB: peak RSS of the reading process minus its RSS before the read (after the imports and "
          "a 1000-message read of the same format); +sha256 s: the read and then sha256_of the input, as --json does")
    # each ratio from one round's pair of reads, then the median; ros2-mcap-raw is the folder's own
    # (uncompressed) .mcap read as a bare file, ros2-mcap the zstd-chunked one write_log makes
    for fmt in ("ros2-dir", "ros2-db3"):
        for bare in ("ros2-mcap-raw", "ros2-mcap"):
            ratios = [a["seconds"] / b["seconds"] for a, b in zip(results[fmt, "now"], results[bare, "now"])]
            print(f"{fmt} / {bare} read time: median {statistics.median(ratios):.2f}x "
                  f"(rounds: {', '.join(f'{r:.2f}' for r in ratios)})")
    b = run(["--baseline", str(paths["ros2-mcap"])])
    print(f"baseline: rosbags AnyReader + deserialize_cdr on the MCAP: {b['n'] / b['seconds'] / 1e3:.0f} k msg/s "
          f"(first {b['n']} messages)")
    print(f"load average after the run: {os.getloadavg()[0]:.1f} (figures are pessimistic on a shared machine)")


if __name__ == "__main__":
    main()
