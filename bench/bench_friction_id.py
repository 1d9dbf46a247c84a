"""Benchmark: ``identify_friction`` on 10 minutes of 1 kHz, 3-joint data (target: <= 5 s).

Data: an ideal sweep of mrr-3dof (``mrrtool.friction.excitation.synthetic_sweep``, static
model, realistic noise) stretched to 600 s. Prints wall time per method for the library call
and, with ``--cli``, for the whole command on a CSV of the same log (reading included).
The machine may be shared: figures are then pessimistic. OpenBLAS threads under contention can
cost a lot: compare with OPENBLAS_NUM_THREADS=1.

    .venv/bin/python bench/bench_friction_id.py [--cli] [--model thesis|asymmetric|auto]
"""

from __future__ import annotations

import dataclasses
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mrrtool.friction.excitation import sweep_plan, synthetic_sweep
from mrrtool.friction.identification import identify_friction
from mrrtool.robot import load_robot

DURATION = 600.0


def main() -> None:
    robot = load_robot("mrr-3dof")
    base = sweep_plan(robot.joints[0])
    n_runs = len(base.pairs) * 2
    plan = dataclasses.replace(base, run_time=DURATION / n_runs - base.ramp_time)
    log = synthetic_sweep(robot, plan=plan, seed=0)
    print(f"load average {os.getloadavg()[0]:.1f}; log: {log.n_samples} samples x {log.n_joints} joints, "
          f"{log.duration:.0f} s at {log.rate_hz:.0f} Hz; "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, {os.cpu_count()} CPUs")
    truth = log.truth["friction"]
    model = sys.argv[sys.argv.index("--model") + 1] if "--model" in sys.argv else "thesis"
    for method in ("lsq", "filtered"):
        times, cpu = [], []
        for _ in range(3):
            t0, c0 = time.perf_counter(), time.process_time()
            fit = identify_friction(log, robot, method=method, model=model)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        worst = max(abs(getattr(fr, k) / truth[j.name][k] - 1) for j in fit.joints
                    for fr in (j.directions or (j.friction,)) for k in ("B", "Fc", "Fs", "Ftau", "g1", "g2"))
        print(f"identify_friction method={method:8s} model={model}: wall best {min(times):.2f} s, median "
              f"{np.median(times):.2f} s; CPU best {min(cpu):.2f} s (3 joints x 10 min); "
              f"worst parameter error {100 * worst:.2f} %")
    if "--cli" in sys.argv:
        from click.testing import CliRunner

        from mrrtool.cli import cli
        from mrrtool.io import write_log

        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "sweep10min.csv"
            write_log(log, path)
            from mrrtool.io import read_log

            t0 = time.perf_counter()
            read_log(path)
            print(f"read_log of the 10-minute CSV alone: {time.perf_counter() - t0:.2f} s")
            for method in ("lsq", "filtered"):
                t0 = time.perf_counter()
                res = CliRunner().invoke(cli, ["identify-friction", str(path), "--robot", "mrr-3dof",
                                               "--method", method, "--json"])
                dt = time.perf_counter() - t0
                print(f"mrrtool identify-friction (CSV read + fit + JSON) method={method:8s}: {dt:.2f} s "
                      f"(exit {res.exit_code})")


if __name__ == "__main__":
    main()
