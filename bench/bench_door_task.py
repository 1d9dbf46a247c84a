"""Speed of ``simulate door-task`` (target: a full opening at >= 5x real time).

Prints the simulated duration, the wall time, the real-time factor of the whole task and of its
parts (the closed chain q(phi) and its closed-loop kernel for the trial opening and the switch, the
tool's own estimate-door and plan-path, the spatial grasp kernel of the opening).
Run: .venv/bin/python bench/bench_door_task.py [repeats]
The machine is shared: figures measured while others run are pessimistic.
"""

from __future__ import annotations

import sys
import time

import mrrtool.experiments.door_task as dt
import mrrtool.sim.door_plant as dp


def main(repeats: int = 3) -> None:
    timers = {"plan_path": 0.0, "estimate_door": 0.0, "grasp_kernel": 0.0, "closed_chain": 0.0, "chain_kernel": 0.0}

    def timed(name, fn):
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                timers[name] += time.perf_counter() - t0
        return wrapper

    dt.plan_path = timed("plan_path", dt.plan_path)
    dt.estimate_door = timed("estimate_door", dt.estimate_door)
    dp.closed_chain = timed("closed_chain", dp.closed_chain)
    dp.chain_kernel = timed("chain_kernel", dp.chain_kernel)
    dp.grasp_kernel = timed("grasp_kernel", dp.grasp_kernel)
    t0 = time.perf_counter()
    dt.run_door_task(noise="none", open_angle_deg=20.0)  # numba compile / cache load
    print(f"warm-up (numba JIT or cache load): {time.perf_counter() - t0:.2f} s")
    for k in timers:
        timers[k] = 0.0
    wall = 0.0
    sim = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        run = dt.run_door_task()
        wall += time.perf_counter() - t0
        sim += run.log.duration
    opening = sum(r.summary["opening_duration_s"] for r in [run]) * repeats
    print(f"door task, defaults (90 deg, realistic noise, 250 Hz log, 1 ms physics step), {repeats} runs")
    print(f"  simulated {sim / repeats:.1f} s per run in {wall / repeats:.2f} s wall: {sim / wall:.1f}x real time")
    for name, secs in timers.items():
        print(f"  {name:15s} {secs / repeats:6.3f} s per run")
    print(f"  opening phase physics alone: {opening / max(timers['grasp_kernel'], 1e-9):.0f}x real time")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
