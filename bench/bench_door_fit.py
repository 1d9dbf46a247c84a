"""Benchmark: door radius and hinge errors of the pose-aided and the position-only fit.

Run: .venv/bin/python bench/bench_door_fit.py [ARCS]
Synthetic grasp tracks (tests/door_poses.py): r = 0.84 m, 2000 poses, 1 mm position and 1 mrad
yaw noise, ARCS (default 30) seeded arcs per case; a rigid grasp at 10 and 15 deg and a grasp
slipping 5 deg over a 15 deg arc. Prints the median |radius error| and |hinge error| of both
fits (mm), which fit the default chose, and the median orientation noise it estimated.
Targets: pose-aided median radius error <= 2 mm at 10 deg and <= 1 mm at 15 deg; with the
slipping grasp a warning on every arc and no worse than the position-only fit.
"""

from __future__ import annotations

import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

from mrrtool.door.estimation import estimate_door_from_poses
from mrrtool.robot import load_robot


def main(arcs: int = 30) -> None:
    from door_poses import HINGE_B, RADIUS, grasp_track

    robot = load_robot("mobile-mrr")
    print(f"{'case':<22}{'fit':<16}{'median |dr| mm':>15}{'median |dc| mm':>15}{'used / warned':>16}{'yaw noise mrad':>16}")
    for label, arc, slip in (("rigid, 10 deg", 10.0, 0.0), ("rigid, 15 deg", 15.0, 0.0), ("slip 5 deg, 15 deg", 15.0, 5.0)):
        start = time.perf_counter()
        rows: dict[str, list] = {"auto": [], "position": []}
        for seed in range(arcs):
            t, pos, rot = grasp_track(arc_deg=arc, slip_deg=slip, seed=seed)
            for fit in rows:
                est = estimate_door_from_poses(t, pos, rot, robot, fit=fit)
                warned = any("does not turn with the door" in w for w in est.warnings)
                rows[fit].append((abs(est.radius - RADIUS), float(np.hypot(*(est.hinge_in_base - HINGE_B))),
                                  est.fit, warned, est.yaw_noise))
        for fit, res in rows.items():
            used = sum(r[2] == "pose-aided" for r in res)
            noise = [r[4] for r in res if r[4] is not None]
            print(f"{label:<22}{'default (auto)' if fit == 'auto' else 'position-only':<16}"
                  f"{statistics.median(r[0] for r in res) * 1e3:>15.2f}{statistics.median(r[1] for r in res) * 1e3:>15.2f}"
                  f"{f'{used} pose / {sum(r[3] for r in res)}':>16}"
                  f"{(statistics.median(noise) * 1e3 if noise else float('nan')):>16.3f}")
        print(f"{'':<22}({arcs} arcs, {time.perf_counter() - start:.1f} s)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 30)
