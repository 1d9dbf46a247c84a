"""Read speed of mrrtool's log readers (docs/design.md, "Reading fast and lean").

A 1-hour, 1 kHz, 6-joint recording (3.6 M sensor_msgs/JointState with position, velocity and
effort) is generated into /tmp (reused on later runs), written as ROS2 MCAP, ``.db3``, ROS1 bag and
canonical CSV (all with ``mrrtool.write_log``) and as two rosbag2 folders (metadata.yaml and the
MCAP's messages in one ``.mcap``, as ``ros2 bag record`` leaves it; the same with the ``.db3``'s
messages in one ``.db3``, as Humble's default storage leaves it; both with rosbags' writer), and
each is read back with ``mrrtool.read_log`` in a fresh subprocess (``--only``: some formats). Printed per
format (medians of interleaved rounds): wall time, messages (rows) per second, peak RSS of the
reading process above its RSS after the imports and a small read of the same format, the size of
the resulting JointLog arrays and the ratio of the two, and the time of a second read with
``digest=True`` followed by ``sha256_of`` of the input (what ``--json`` adds; taken beside the
read by the readers that seek, ``digests.hash_beside``); with ``--before DIR`` (a folder holding an
older ``mrrtool`` package, e.g. from ``git archive``) the same figures for that code, read in the
same rounds, and its time as a ratio to this checkout's. Also: rosbags' own per-message
deserialisation rate on the same MCAP, for comparison, and the read times of the folder and the
``.db3`` as ratios to the bare MCAP's and of each folder to its own storage file read bare, each
from one round. Figures only, no assertions. The machine is shared: figures
measured while other jobs run are pessimistic.

    .venv/bin/python bench/bench_read.py            # full size (3.6 M messages)
    .venv/bin/python bench/bench_read.py --n 600000 # 10 minutes: quicker
    .venv/bin/python bench/bench_read.py --n 300000 --only ros2-dir,ros2-mcap-raw,ros2-db3,ros2-dir-db3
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


def generate(n: int, only: set[str] | None = None) -> dict[str, Path]:
    """The files of an ``n``-message log, written where missing (``only``: those formats and what
    they are made from)."""
    from mrrtool.io import write_log

    OUT.mkdir(parents=True, exist_ok=True)
    paths = {fmt: OUT / f"js_{n}.{ext}" for fmt, ext in (("ros2-mcap", "mcap"), ("ros2-dir", "dir"), ("ros2-db3", "db3"),
                                                         ("ros2-dir-db3", "db3.dir"), ("ros1", "bag"), ("csv", "csv"))}
    log = None
    made_from = {"ros2-dir": "ros2-mcap", "ros2-mcap-raw": "ros2-mcap", "ros2-dir-db3": "ros2-db3",
                 "ros2-db3-raw": "ros2-db3"}
    wanted = None if only is None else only | {made_from[f] for f in only if f in made_from}
    for fmt, path in paths.items():
        if path.exists() or (wanted is not None and fmt not in wanted):
            continue
        if fmt.startswith("ros2-dir"):
            continue  # made from the bare MCAP and .db3 below
        if log is None:
            t = time.perf_counter()
            log = make_log(n)
            print(f"generated {n} samples in memory in {time.perf_counter() - t:.1f} s", file=sys.stderr)
        t = time.perf_counter()
        write_log(log, path)
        dt = time.perf_counter() - t
        print(f"wrote {path} ({path.stat().st_size / 1e6:.0f} MB) in {dt:.1f} s "
              f"({n / dt / 1e3:.0f} k messages/s)", file=sys.stderr)
    for folder, bare in (("ros2-dir", "ros2-mcap"), ("ros2-dir-db3", "ros2-db3")):
        if (wanted is None or folder in wanted or f"{bare}-raw" in wanted) and not paths[folder].exists():
            rosbag2_folder(paths[bare], paths[folder])
    for raw, folder, ext in (("ros2-mcap-raw", "ros2-dir", "*.mcap"), ("ros2-db3-raw", "ros2-dir-db3", "*.db3")):
        if paths[folder].exists():  # the folders' files, read bare
            paths[raw] = next(paths[folder].glob(ext))
    return {f: p for f, p in paths.items() if p.exists() and (only is None or f in only)}


def rosbag2_folder(bare: Path, folder: Path) -> None:
    """What ``ros2 bag record`` leaves: a folder with metadata.yaml and one storage file of the
    kind of ``bare`` (.mcap or .db3) holding its messages (copied one by one with rosbags'
    reader and writer)."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    t = time.perf_counter()
    plugin = StoragePlugin.MCAP if bare.suffix == ".mcap" else StoragePlugin.SQLITE3
    with Reader(bare) as reader, Writer(folder, version=9, storage_plugin=plugin) as writer:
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
    figures = {"n": log.n_samples, "signals": list(log.signals), "joints": log.n_joints}
    del log
    t = time.perf_counter()  # again, as --json reads: the input's digest taken beside the read, then asked for
    try:
        read_log(path, digest=True)
    except TypeError:  # --before code without the keyword: it hashed beside every read
        read_log(path)
    sha256_of(path)
    hashed = time.perf_counter() - t
    print(json.dumps({**figures, "seconds": dt, "hashed_seconds": hashed, "arrays_bytes": arrays,
                      "peak_rss": peak, "baseline_rss": baseline}))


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
    ap.add_argument("--only", help="comma-separated formats to read (default all): ros2-mcap, ros2-mcap-raw, ros2-dir, "
                                   "ros2-db3, ros2-db3-raw, ros2-dir-db3, ros1, csv")
    ap.add_argument("--measure", nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--baseline", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure:
        return measure(*args.measure)
    if args.baseline:
        return measure_baseline(args.baseline, 200_000)
    only = set(args.only.split(",")) if args.only else None
    paths = generate(args.n, only)
    warm = generate(1000, only)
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
          "a 1000-message read of the same format); +sha256 s: a second read with digest=True and then sha256_of "
          "the input, as --json does")
    # each ratio from one round's pair of reads, then the median; ros2-mcap-raw is the folder's own
    # (uncompressed) .mcap read as a bare file, ros2-mcap the zstd-chunked one write_log makes
    pairs = [("ros2-dir", "ros2-mcap-raw"), ("ros2-dir", "ros2-mcap"), ("ros2-db3", "ros2-mcap-raw"),
             ("ros2-db3", "ros2-mcap"), ("ros2-dir-db3", "ros2-db3-raw"), ("ros2-dir-db3", "ros2-mcap-raw")]
    for fmt, bare in pairs:
        if fmt in paths and bare in paths:
            ratios = [a["seconds"] / b["seconds"] for a, b in zip(results[fmt, "now"], results[bare, "now"])]
            print(f"{fmt} / {bare} read time: median {statistics.median(ratios):.2f}x "
                  f"(rounds: {', '.join(f'{r:.2f}' for r in ratios)})")
    print(f"load average after the run: {os.getloadavg()[0]:.1f} (figures are pessimistic on a shared machine)")
    if "ros2-mcap" in paths:
        b = run(["--baseline", str(paths["ros2-mcap"])])
        print(f"baseline: rosbags AnyReader + deserialize_cdr on the MCAP: {b['n'] / b['seconds'] / 1e3:.0f} k msg/s "
              f"(first {b['n']} messages)")


if __name__ == "__main__":
    main()
