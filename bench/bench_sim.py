"""Simulator speed: `simulate fault-experiment` (30 s, 2 joints, 1 kHz) must run
at >= 10x real time. Prints figures, asserts nothing. The machine is shared: figures measured
while other jobs run are pessimistic.

    .venv/bin/python bench/bench_sim.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _best(fn, repeat=3):
    """Best wall time and the CPU time of that run (CPU time is less sensitive to a busy machine)."""
    best = None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if best is None or wall < best[0]:
            best = (wall, cpu)
    return best, out


def main() -> None:
    t0 = time.perf_counter()
    from mrrtool.sim.scenarios import fault_experiment, friction_sweep, passive_test

    t_import = time.perf_counter() - t0
    t0 = time.perf_counter()
    fault_experiment(duration=0.01)
    t_first = time.perf_counter() - t0
    print(f"import {t_import:.2f} s; first call (numba kernels from cache, or JIT compile when the cache "
          f"is cold) {t_first:.2f} s")

    def report(label, timing, log):
        wall, cpu = timing
        print(f"{label}: wall {wall:.3f} s -> {log.duration / wall:.1f}x real time "
              f"(CPU {cpu:.3f} s -> {log.duration / cpu:.1f}x)")

    for noise in ("realistic", "none"):
        report(f"fault_experiment 30 s, 2 joints, 1 kHz, noise={noise}",
               *_best(lambda noise=noise: fault_experiment(noise=noise)))
    report("fault_experiment with LuGre friction", *_best(lambda: fault_experiment(friction="lugre")))
    timing, log = _best(lambda: friction_sweep(), repeat=1)
    report(f"friction_sweep (mrr-2link, {log.duration:.0f} s)", timing, log)
    timing, log = _best(lambda: passive_test(), repeat=1)
    report(f"passive_test (mobile-mrr, 5 joints, {log.duration:.0f} s)", timing, log)

    # controller replay (open loop) and the per-sample controller API
    from mrrtool.control import DistributedController
    from mrrtool.replay import replay_open_loop
    from mrrtool.robot import load_robot

    log = fault_experiment()
    robot = load_robot("mrr-2link")
    replay_open_loop(log.window(0, 0.01), robot)
    report("replay_open_loop over the 30 s log", *_best(lambda: replay_open_loop(log, robot))[:1], log)
    ctl = DistributedController(robot)
    ctl.step(0.0, [0, 0], [0, 0], [0, 0], [0, 0])
    t0 = time.perf_counter()
    for k in range(1, 5001):
        ctl.step(k * 1e-3, [0.01, 0], [0.1, 0], [0.5, 0], [0, 0])
    print(f"DistributedController.step (Python call per sample, 2 joints): "
          f"{(time.perf_counter() - t0) / 5000 * 1e6:.1f} µs per sample")

    # end to end through the CLI (process start, imports, simulation, CSV write)
    exe = Path(sys.executable).with_name("mrrtool")
    with tempfile.TemporaryDirectory() as tmp:
        for ext in ("csv", "mcap"):
            out = os.path.join(tmp, f"fe.{ext}")
            t0 = time.perf_counter()
            subprocess.run([str(exe), "simulate", "fault-experiment", "-o", out], check=True,
                           capture_output=True)
            dt = time.perf_counter() - t0
            print(f"CLI `mrrtool simulate fault-experiment -o fe.{ext}`: {dt:.2f} s wall -> {30.0 / dt:.1f}x real time")

    # cold JIT compile cost, measured in a fresh process with numba's cache disabled
    code = ("import time; t=time.perf_counter(); from mrrtool.sim.scenarios import fault_experiment; "
            "fault_experiment(duration=0.01); print(time.perf_counter()-t)")
    env = dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix="numba-cold-"))
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=str(ROOT))
    if res.returncode == 0:
        print(f"cold start with an empty numba cache (one-off JIT compile, then cached): {float(res.stdout):.1f} s")


if __name__ == "__main__":
    main()
