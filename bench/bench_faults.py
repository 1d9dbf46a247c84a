"""Benchmark of the fault detector: prints figures, asserts nothing.

1. detector core: joint-samples/s of ``faults.detect`` (filters + adaptive law + residual
   evaluation + isolation) on 1 h of a 6-joint, 1 kHz log (target ≥ 5 M/s, i.e. ≤ 5 s);
2. end to end from a ROS2 MCAP: time to read the file into a JointLog vs time to detect (target:
   detection ≤ 50 % of the read time);
3. streaming (--follow core): µs per sample for the 6-joint robot.

The log is the simulator's fault experiment (2-link MRR, realistic noise), three seeds side by side
as joints j1..j6, tiled to the requested length. The machine is shared: wall-clock figures
measured while other work runs are pessimistic; CPU time (process_time) is printed beside them.

    .venv/bin/python bench/bench_faults.py [--minutes 60] [--no-mcap]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from mrrtool import JointLog, load_robot, read_log, write_log
from mrrtool.faults.detector import detect
from mrrtool.faults.estimator import EstimatorSettings
from mrrtool.faults.follow import StreamingDetector
from mrrtool.faults.thresholds import parse_threshold
from mrrtool.sim.scenarios import fault_experiment


def six_joint_robot():
    base = load_robot("mrr-2link")
    joints = []
    for k in range(3):
        for i, j in enumerate(base.joints):
            joints.append(dataclasses.replace(j, name=f"j{2 * k + i + 1}"))
    return dataclasses.replace(base, name="mrr-6x", joints=tuple(joints))


def big_log(minutes: float) -> JointLog:
    runs = [fault_experiment(noise="realistic", seed=s, duration=60.0) for s in range(3)]
    reps = max(1, int(round(minutes)))
    sig = {}
    for name in ("q", "dq", "tau_cmd", "tau_s"):
        block = np.concatenate([getattr(r, name) for r in runs], axis=1)
        sig[name] = np.tile(block, (reps, 1))
    n = sig["q"].shape[0]
    t = np.arange(n) * 1e-3
    return JointLog(t=t, joint_names=tuple(f"j{i + 1}" for i in range(6)), **sig, meta={"robot": "mrr-6x"})


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--no-mcap", action="store_true")
    args = ap.parse_args()
    robot = six_joint_robot()
    log = big_log(args.minutes)
    js = log.n_samples * log.n_joints
    print(f"log: {log.n_samples} samples x {log.n_joints} joints = {js / 1e6:.1f} M joint-samples "
          f"({log.duration / 60:.1f} min at 1 kHz)")
    detect(log.replace(t=log.t[:2000], q=log.q[:2000], dq=log.dq[:2000], tau_cmd=log.tau_cmd[:2000],
                       tau_s=log.tau_s[:2000]), robot)  # compile / warm caches
    for label, est, thr in [("distributed/gradient + sliding (defaults)", EstimatorSettings(), "sliding"),
                            ("distributed/normalized + cusum", EstimatorSettings(adaptation="normalized"), "cusum"),
                            ("distributed/gradient + bound", EstimatorSettings(), "bound")]:
        t0, c0 = time.perf_counter(), time.process_time()
        det = detect(log, robot, estimator=est, threshold=parse_threshold(thr))
        el, cpu = time.perf_counter() - t0, time.process_time() - c0
        print(f"detector core [{label}]: wall {el:.2f} s -> {js / el / 1e6:.1f} M joint-samples/s; "
              f"CPU {cpu:.2f} s -> {js / cpu / 1e6:.1f} M/s (target >= 5 M/s); "
              f"alarms: {sum(j.alarm_any for j in det.joints)}")
        del det

    sd = StreamingDetector(robot, log.joint_names, threshold=parse_threshold("sliding"))
    m = 20000
    t0 = time.perf_counter()
    for k in range(m):
        sd.step(log.t[k], log.dq[k], log.tau_cmd[k], log.tau_s[k])
    el = time.perf_counter() - t0
    print(f"streaming (--follow core, 6 joints): {el / m * 1e6:.1f} us/sample (1 kHz budget: 1000 us)")

    if not args.no_mcap:
        tmp = Path(tempfile.mkdtemp(prefix="bench_faults_", dir="/tmp"))
        path = tmp / "big.mcap"
        t0 = time.perf_counter()
        write_log(log, path)
        print(f"wrote {path} ({path.stat().st_size / 1e6:.0f} MB) in {time.perf_counter() - t0:.1f} s")
        t0, c0 = time.perf_counter(), time.process_time()
        back = read_log(path, robot=robot)
        t_read, c_read = time.perf_counter() - t0, time.process_time() - c0
        t0, c0 = time.perf_counter(), time.process_time()
        detect(back, robot)
        t_det, c_det = time.perf_counter() - t0, time.process_time() - c0
        print(f"end to end from ROS2 MCAP: read wall {t_read:.2f} s (CPU {c_read:.2f} s), detect wall {t_det:.2f} s "
              f"(CPU {c_det:.2f} s) -> detection adds {100 * t_det / t_read:.0f} % of the read time "
              f"(CPU: {100 * c_det / c_read:.0f} %; target <= 50 %)")
        os.remove(path)
        tmp.rmdir()


if __name__ == "__main__":
    main()
