"""Benchmark: the planned path's validity under base tracking errors, on held-out Monte-Carlo seeds.

Run: .venv/bin/python bench/bench_plan_heldout.py [DOOR_JSON ...] [--sets 5] [--runs 200] [--first-seed 0]
(DOOR_JSON: ``mrrtool estimate-door mrrtool/samples/door-task.csv.gz --json``; default: that
estimate and the door of the planning tests, ``tests/door_logs.synth_log(q_noise=5e-5, seed=3)``.)

The planner chooses its path with its own Monte-Carlo runs, drawn from the ``CHOOSE`` random
stream (``planning.check``); every figure here is drawn from the ``REPORT`` stream, which never
shares a run with it whatever the seeds. For each door: the plan (``--mc-runs 0``), then per
error level ``--sets`` sets of ``--runs`` runs (seeds ``--first-seed`` ...), each set's success
rate, their median and worst, and the pooled rate with its 95 % Wilson lower bound; then the
failed runs at 10 cm: the constraint each violates first, the door angle and the share of the
path where it does, and for q4 which limit.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

from mrrtool.door.estimation import door_estimate_from_dict, estimate_door
from mrrtool.io import read_log
from mrrtool.planning import plan_path
from mrrtool.planning.check import CONSTRAINTS, first_violation, perturbed
from mrrtool.planning.constraints import pose_checks
from mrrtool.planning.geometry import canonical_geometry, mirror_pose
from mrrtool.robot import load_robot

SAMPLE_LOG = "mrrtool/samples/door-task.csv.gz"
LEVELS = (0.02, 0.08, 0.10)


def wilson_lower(successes: int, n: int, z: float = 1.96) -> float:
    """Lower end of the Wilson score interval of a binomial rate (95 % two-sided with z = 1.96)."""
    p = successes / n
    centre = p + z * z / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (centre - half) / (1 + z * z / n)


def held_out(bp, g, error: float, sets: int, runs: int, first_seed: int):
    """Per set: the runs' checks (``pose_checks`` of every perturbed sample) on the report stream."""
    pose = mirror_pose(bp.pose, bp.side)
    return [pose_checks(perturbed(pose, bp.t, error, runs, first_seed + k), g) for k in range(sets)]


def failures(checks: list[dict], nominal: dict, g) -> str:
    """The failed runs: constraint violated first, door angle and path share there, q4's limit."""
    by: dict[str, list[tuple[int, float]]] = {c: [] for c in CONSTRAINTS}
    n = nominal["phi"].size
    for chk in checks:
        first, names = first_violation(chk)
        for run, (k, name) in enumerate(zip(first, names)):
            if name is not None:
                by[name].append((int(k), float(chk["q4"][run, k])))
    lines = []
    for name, hits in by.items():
        if not hits:
            continue
        ks = np.array([k for k, _ in hits])
        door = np.degrees(nominal["phi"][ks])
        what = f"    {name:<9} {len(hits):4d} runs: door {door.min():.0f}-{door.max():.0f} deg (median {np.median(door):.0f}), " \
               f"path share {ks.min() / n:.2f}-{ks.max() / n:.2f}"
        if name == "q4":
            upper = sum(q > 0 for _, q in hits)
            what += f"; at the upper limit {upper}, the lower {len(hits) - upper}; nominal q4 there " \
                    f"{np.degrees(nominal['q4'][ks]).min():.1f}-{np.degrees(nominal['q4'][ks]).max():.1f} deg"
        if name == "clearance":
            what += f"; nominal clearance there {nominal['clearance'][ks].min() * 100:.1f}-" \
                    f"{nominal['clearance'][ks].max() * 100:.1f} cm"
        lines.append(what)
    return "\n".join(lines) or "    none"


def report(label: str, est, robot, sets: int, runs: int, first_seed: int) -> None:
    t0 = time.process_time()
    bp = plan_path(est, robot, mc_runs=0)
    cpu = time.process_time() - t0
    g = canonical_geometry(bp.geometry)
    c, v = bp.validation["choice"], bp.validation
    print(f"{label}: r = {est.radius:.3f} m, door {math.degrees(float(bp.door_angle[0])):.1f} -> "
          f"{math.degrees(bp.open_angle):.0f} deg; plan {cpu:.2f} s CPU, {bp.length:.2f} m, {bp.duration:.2f} s, "
          f"{v['cusps']} cusp(s), min q4 margin {v['min_q4_margin_deg']:.1f} deg, min clearance "
          f"{v['min_clearance_m'] * 100:.1f} cm")
    print(f"  chosen: {c['family']}, door waits {c['door_wait_fraction']:.1f}, q4 target {c['target_deg']:.1f} deg, "
          f"late {c['late_target_deg']:.1f} deg from {c['late_start_fraction']:.2f}; its own choosing runs "
          f"(stream CHOOSE): {c['choice_success_rate'] * 100:.0f} %")
    nominal = pose_checks(mirror_pose(bp.pose, bp.side), g)
    for error in LEVELS:
        checks = held_out(bp, g, error, sets, runs, first_seed)
        ok = [int(chk["valid"].all(axis=1).sum()) for chk in checks]
        rates = [o / runs * 100 for o in ok]
        print(f"  {error * 100:3.0f} cm, held-out sets (stream REPORT, seeds {first_seed}-{first_seed + sets - 1}) "
              f"{' '.join(f'{r:5.1f}' for r in rates)} %: median {np.median(rates):.1f} %, worst {min(rates):.1f} %; "
              f"pooled {sum(ok)}/{sets * runs} = {sum(ok) / (sets * runs) * 100:.2f} % "
              f"(95 % lower bound {wilson_lower(sum(ok), sets * runs) * 100:.2f} %)")
        if error == 0.10:
            print("  failed runs at 10 cm, by the constraint violated first:")
            print(failures(checks, nominal, g))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("door_json", nargs="*")
    ap.add_argument("--sets", type=int, default=5, help="held-out seed sets per error level")
    ap.add_argument("--runs", type=int, default=200, help="Monte-Carlo runs per set")
    ap.add_argument("--first-seed", type=int, default=0, help="seed of the first set (stream REPORT)")
    args = ap.parse_args()
    robot = load_robot("mobile-mrr")
    doors = []
    for path in args.door_json:
        with open(path) as f:
            doors.append((path, door_estimate_from_dict(json.load(f))))
    if not doors:
        from door_logs import synth_log

        doors = [(f"sample door ({SAMPLE_LOG})", estimate_door(read_log(SAMPLE_LOG), robot)),
                 ("test door (synth_log seed 3)", estimate_door(synth_log(q_noise=5e-5, seed=3), robot))]
    for label, est in doors:
        report(label, est, robot, args.sets, args.runs, args.first_seed)


if __name__ == "__main__":
    main()
