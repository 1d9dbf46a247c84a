"""Benchmark of the fault detector: prints figures, asserts nothing.

1. detector core: joint-samples/s of ``faults.detect`` (one compiled pass per joint: filters,
   adaptive law, residual evaluation; isolation of the first alarm) per residual method, with one
   and two worker threads, as a ratio to a memory-bound floor measured in the same run (a compiled
   loop that reads each joint's three input columns once and writes one flag per sample);
2. scaling: detection time of 4× the log (64 vs 16 min at the default --minutes) — linear is 4;
3. memory: peak allocation of ``detect`` (tracemalloc) against the bytes of the log's arrays;
4. end to end: ``mrrtool detect-faults LOG --json`` against a process that only reads LOG with
   ``read_log``, both as fresh processes (interleaved, medians of wall-clock and CPU time), on a
   5-minute 2-joint CSV and on a ``--minutes`` 6-joint MCAP as ``ros2 bag record -s mcap`` writes
   it (zstd chunks; made once in ``$MRRTOOL_BENCH_DIR``, default /tmp/mrrtool-bench, and reused);
5. streaming (--follow core): µs per sample for the 6-joint robot.

The log is the simulator's fault experiment (2-link MRR, realistic noise), three seeds side by
side as joints j1..j6, tiled to the requested length. Wall-clock figures are medians of
interleaved repeats; this machine is shared, so read the ratios, not the absolute values.

    .venv/bin/python bench/bench_faults.py [--minutes 60] [--repeat 3] [--methods glr,sliding,cusum,bound] [--only PART]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from functools import cache
from pathlib import Path

import numpy as np
from numba import njit

from mrrtool import JointLog, load_robot
from mrrtool.faults.detector import detect
from mrrtool.faults.stream import StreamingDetector
from mrrtool.faults.thresholds import parse_threshold
from mrrtool.sim.scenarios import fault_experiment

OUT = Path(os.environ.get("MRRTOOL_BENCH_DIR", "/tmp/mrrtool-bench"))  # the long logs, made once


def six_joint_robot():
    base = load_robot("mrr-2link")
    joints = []
    for k in range(3):
        for i, j in enumerate(base.joints):
            joints.append(dataclasses.replace(j, name=f"j{2 * k + i + 1}"))
    return dataclasses.replace(base, name="mrr-6x", joints=tuple(joints))


@cache
def _minute() -> tuple[JointLog, ...]:
    """The three simulated minutes every log of this benchmark tiles."""
    return tuple(fault_experiment(noise="realistic", seed=s, duration=60.0) for s in range(3))


def big_log(minutes: float) -> JointLog:
    runs = _minute()
    reps = max(1, int(round(minutes)))
    sig = {}
    for name in ("q", "dq", "tau_cmd", "tau_s"):
        block = np.concatenate([getattr(r, name) for r in runs], axis=1)
        sig[name] = np.tile(block, (reps, 1))
    n = sig["q"].shape[0]
    t = np.arange(n) * 1e-3
    return JointLog(t=t, joint_names=tuple(f"j{i + 1}" for i in range(6)), **sig, meta={"robot": "mrr-6x"})


@njit(nogil=True)
def _floor_pass(dq, tau_cmd, tau_s, flag):
    """The floor: every joint's three input columns read once, one flag written per sample."""
    for j in range(dq.shape[1]):
        for k in range(dq.shape[0]):
            flag[k, j] = dq[k, j] + tau_cmd[k, j] > tau_s[k, j]


def floor_rate(log: JointLog) -> float:
    flag = np.empty(log.dq.shape, dtype=np.bool_)
    _floor_pass(log.dq[:10], log.tau_cmd[:10], log.tau_s[:10], flag[:10])
    t0 = time.perf_counter()
    _floor_pass(log.dq, log.tau_cmd, log.tau_s, flag)
    return log.dq.size / (time.perf_counter() - t0)


def timed_detect(log, robot, method: str, workers: int | None) -> tuple[float, float]:
    """Wall-clock and CPU seconds of one ``detect`` (CPU time is steadier on a shared machine)."""
    t0, c0 = time.perf_counter(), time.process_time()
    detect(log, robot, threshold=parse_threshold(method), workers=workers)
    return time.perf_counter() - t0, time.process_time() - c0


def core(log, robot, methods, repeat):
    js = log.n_samples * log.n_joints
    for m in methods:
        detect(log.select(slice(0, 2000)), robot, threshold=parse_threshold(m))  # compile / load the kernel
    floors: list[float] = []
    times: dict[tuple[str, int], list[float]] = {(m, w): [] for m in methods for w in (1, 2)}
    cpu: dict[str, list[float]] = {m: [] for m in methods}  # one thread
    for _ in range(repeat):  # interleaved
        floors.append(floor_rate(log))
        for m in methods:
            for w in (1, 2):
                wall, used = timed_detect(log, robot, m, w)
                times[m, w].append(wall)
                if w == 1:
                    cpu[m].append(used)
    floor = statistics.median(floors)
    print(f"memory-bound floor (one read of the inputs, one flag out): {floor / 1e6:.0f} M joint-samples/s")
    print("| residual method | 1 thread, M joint-samples/s | 2 threads | 2 threads / floor |")
    print("|---|---|---|---|")
    rates = {}
    for m in methods:
        r1, r2 = (js / statistics.median(times[m, w]) for w in (1, 2))
        rates[m] = r1
        print(f"| {m} | {r1 / 1e6:.1f} | {r2 / 1e6:.1f} | {r2 / floor:.2f} |")
    if "glr" in rates and "cusum" in rates:
        ns = {m: min(cpu[m]) / js * 1e9 for m in ("glr", "cusum")}
        print(f"glr (the default) per thread: {rates['glr'] / 1e6:.1f} M joint-samples/s = "
              f"{rates['cusum'] / rates['glr']:.1f}x slower than cusum in the same run (target: >= 10 M/s, within 3x); "
              f"CPU time, best round: glr {ns['glr']:.0f} ns, cusum {ns['cusum']:.0f} ns per joint-sample = "
              f"{ns['glr'] / ns['cusum']:.1f}x")


def scaling(small: JointLog, large: JointLog, robot, method: str, repeat: int) -> None:
    detect(small.select(slice(0, 2000)), robot, threshold=parse_threshold(method))
    t_small, t_large = [], []
    for _ in range(repeat):
        t_small.append(timed_detect(small, robot, method, None)[0])
        t_large.append(timed_detect(large, robot, method, None)[0])
    ratio = statistics.median(t_large) / statistics.median(t_small)
    print(f"scaling [{method}]: {large.duration / 60:.0f} min / {small.duration / 60:.0f} min of log = {ratio:.2f}x the time "
          "(linear: 4; target <= 4.4)")


def memory(log, robot, method: str) -> None:
    inputs = sum(getattr(log, s).nbytes for s in ("t", "q", "dq", "tau_cmd", "tau_s"))
    tracemalloc.start()
    detect(log, robot, threshold=parse_threshold(method))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(f"memory [{method}]: detect allocates at most {peak / 1e6:.0f} MB beside the log's arrays "
          f"({inputs / 1e6:.0f} MB): peak {(inputs + peak) / inputs:.2f}x the input arrays (target <= 1.5)")


def end_to_end_logs(tmp: Path, minutes: float) -> list[tuple[str, Path, list[str]]]:
    """The two logs of the end-to-end part: (label, path, detect-faults options).

    A 5-minute 2-joint CSV (``mrrtool simulate``, a ramp at 200 s) made in ``tmp``, and a
    ``minutes``-long 6-joint MCAP (``big_log``; ROS2 messages in zstd chunks, as ``ros2 bag record
    -s mcap`` writes them) with its robot file, made once in ``$MRRTOOL_BENCH_DIR``
    (``/tmp/mrrtool-bench``) and reused.
    """
    from mrrtool.io import write_log
    from mrrtool.robot import robot_to_toml

    exe = Path(sys.executable).with_name("mrrtool")
    csv = tmp / "run.csv"
    subprocess.run([str(exe), "simulate", "fault-experiment", "--duration", "300", "--fault", "ramp",
                    "--fault-time", "200", "-o", str(csv)], check=True, capture_output=True)
    OUT.mkdir(parents=True, exist_ok=True)
    mcap, robot = OUT / f"faults_{minutes:g}min_6j.mcap", OUT / "mrr-6x.toml"
    if not mcap.exists():
        t0 = time.perf_counter()
        write_log(big_log(minutes), mcap)
        print(f"wrote {mcap} in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    robot.write_text(robot_to_toml(six_joint_robot()))
    return [("5 min 2-joint CSV", csv, []),
            (f"{minutes:g} min 6-joint MCAP", mcap, ["--robot", str(robot)])]


def timed_run(cmd: list[str]) -> tuple[float, float]:
    """Wall-clock and CPU seconds (user + system, its threads included) of one process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)}: exit {done.returncode}: {done.stderr.decode()[-300:]}")
    return wall, (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)


def end_to_end(repeat: int, minutes: float) -> None:
    """``mrrtool detect-faults LOG --json`` against a process that only runs ``read_log`` on LOG,
    both fresh processes in interleaved rounds (the first, not counted, warms the file cache and
    the kernel cache); medians of wall-clock and CPU time, and the load average meanwhile."""
    exe = Path(sys.executable).with_name("mrrtool")
    with tempfile.TemporaryDirectory(prefix="bench_faults_") as tmp:
        for label, path, options in end_to_end_logs(Path(tmp), minutes):
            runs = {"read_log": [sys.executable, "-c", f"from mrrtool import read_log; read_log({str(path)!r})"],
                    "detect-faults": [str(exe), "detect-faults", str(path), "--json", *options]}
            times: dict[str, list[tuple[float, float]]] = {k: [] for k in runs}
            load = []
            for _ in range(repeat + 1):
                for k, cmd in runs.items():
                    times[k].append(timed_run(cmd))
                load.append(os.getloadavg()[0])
            wall, cpu = ({k: statistics.median(x[i] for x in v[1:]) for k, v in times.items()} for i in (0, 1))
            print(f"end to end, {label} ({path.stat().st_size / 1e6:.0f} MB), {repeat} interleaved rounds, "
                  f"load average {min(load):.1f}-{max(load):.1f}: read_log process {wall['read_log']:.2f} s "
                  f"(CPU {cpu['read_log']:.2f} s), detect-faults {wall['detect-faults']:.2f} s "
                  f"(CPU {cpu['detect-faults']:.2f} s) = {wall['detect-faults'] / wall['read_log']:.2f}x wall, "
                  f"{cpu['detect-faults'] / cpu['read_log']:.2f}x CPU (target <= 1.6x wall)")


def streaming(log, robot) -> None:
    sd = StreamingDetector(robot, log.joint_names, threshold=parse_threshold("sliding"))
    m = 20000
    t0 = time.perf_counter()
    for k in range(m):
        sd.step(log.t[k], log.dq[k], log.tau_cmd[k], log.tau_s[k])
    el = time.perf_counter() - t0
    print(f"streaming (--follow core, 6 joints): {el / m * 1e6:.1f} us/sample (1 kHz budget: 1000 us)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--methods", default="glr,sliding,cusum,bound")
    ap.add_argument("--only", choices=("core", "scaling", "end-to-end", "streaming"), help="run one part")
    args = ap.parse_args()
    methods = args.methods.split(",")
    robot = six_joint_robot()
    if args.only in (None, "core"):
        log = big_log(args.minutes)
        print(f"log: {log.n_samples} samples x {log.n_joints} joints = {log.n_samples * log.n_joints / 1e6:.1f} M "
              f"joint-samples ({log.duration / 60:.1f} min at 1 kHz)")
        core(log, robot, methods, args.repeat)
        for m in methods:
            memory(log, robot, m)
        del log
    if args.only in (None, "scaling"):
        minutes = args.minutes * 64 / 60
        small, large = big_log(minutes / 4), big_log(minutes)
        for m in methods:
            scaling(small, large, robot, m, args.repeat)
        del small, large
    if args.only in (None, "end-to-end"):
        end_to_end(args.repeat + 2, args.minutes)
    if args.only in (None, "streaming"):
        streaming(big_log(1), robot)


if __name__ == "__main__":
    main()
