"""Simulator speed (issue #3 "Speed"): `simulate fault-experiment` (30 s, 2 joints, 1 kHz) must run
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
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    t0 = time.perf_counter()
    from mrrtool.sim.scenarios import fault_experiment, friction_sweep, passive_test

    t_import = time.perf_counter() - t0
    t0 = time.perf_counter()
    fault_experiment(duration=0.01)
    t_first = time.perf_counter() - t0
    print(f"import {t_import:.2f} s; first call (numba kernels from cache, or JIT compile when the cache "
          f"is cold) {t_first:.2f} s")

    for noise in ("realistic", "none"):
        dt, log = _best(lambda: fault_experiment(noise=noise))
        print(f"fault_experiment 30 s, 2 joints, 1 kHz, noise={noise}: {dt:.3f} s -> {log.duration / dt:.1f}x real time")
    dt, log = _best(lambda: fault_experiment(friction="lugre"))
    print(f"fault_experiment with LuGre friction: {dt:.3f} s -> {log.duration / dt:.1f}x real time")
    dt, log = _best(lambda: friction_sweep(), repeat=1)
    print(f"friction_sweep (mrr-2link, {log.duration:.0f} s): {dt:.2f} s -> {log.duration / dt:.1f}x real time")
    dt, log = _best(lambda: passive_test(), repeat=1)
    print(f"passive_test (mobile-mrr, 5 joints, {log.duration:.0f} s): {dt:.2f} s -> {log.duration / dt:.1f}x real time")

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
