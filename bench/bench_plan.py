"""Benchmark: plan-path at 1 deg and 1 cm margin resolution + spline + validation (+ Monte-Carlo).

Run: .venv/bin/python bench/bench_plan.py
Prints wall-clock figures (median of repeats). Target: <= 2 s. The machine may be
shared; figures taken while other jobs run are pessimistic.
"""

from __future__ import annotations

import math
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

from mrrtool.door.estimation import estimate_door
from mrrtool.planning import DoorGeometry, plan_path
from mrrtool.planning.geometry import canonical_geometry
from mrrtool.planning.margin import safe_margin
from mrrtool.robot import load_robot


def main(repeats: int = 5) -> None:
    from test_door import synth_log

    robot = load_robot("mobile-mrr")
    est = estimate_door(synth_log(q_noise=5e-5, seed=3), robot)
    plan_path(est, robot, mc_runs=10)  # warm-up
    rows = []
    for label, kw in (("plan, no Monte-Carlo", {"mc_runs": 0}),
                      ("plan + Monte-Carlo 2x200 runs", {"mc_runs": 200})):
        times, cpu = [], []
        for _ in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            bp = plan_path(est, robot, resolution_deg=1.0, resolution_m=0.01, **kw)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        rows.append((label, statistics.median(times), min(times), statistics.median(cpu)))
    g = canonical_geometry(DoorGeometry.from_estimate(est, robot))
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        m = safe_margin(g, float(bp.door_angle[0]), math.radians(90), 0.0, 1.0, 0.01)
        times.append(time.perf_counter() - t0)
    cells = m.valid.size
    print(f"bench_plan: r={est.radius:.3f} m, door {math.degrees(bp.door_angle[0]):.1f} -> 90 deg, "
          f"{len(m.phi)} angle slices x {m.valid.shape[1]}x{m.valid.shape[2]} cells = {cells} margin cells")
    print(f"  safe margin alone (1 deg, 1 cm): median {statistics.median(times):.3f} s, "
          f"{cells / statistics.median(times) / 1e6:.1f} M cells/s")
    for label, med, best, cpu in rows:
        verdict = "OK" if med <= 2.0 else "over the 2 s target"
        print(f"  {label:<32} median {med:.3f} s wall (best {best:.3f} s), {cpu:.3f} s CPU  [{verdict}]")
    print(f"  path: {bp.length:.2f} m, {bp.duration:.1f} s, {bp.t.size} samples; "
          f"min q4 margin {bp.validation['min_q4_margin_deg']:.1f} deg; "
          + ", ".join(f"MC {m_['tracking_error_m'] * 100:.0f} cm {m_['success_rate'] * 100:.1f} %" for m_ in bp.monte_carlo))
    print(f"  cpu count {os.cpu_count()}, load average {os.getloadavg()[0]:.2f} (shared machine: pessimistic)")


if __name__ == "__main__":
    main()
