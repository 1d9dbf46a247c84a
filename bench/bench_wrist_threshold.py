"""Chapter 4 numbers: the multi-mode peak wrist torque follows the DAUJ's passive threshold.

The thesis (sec. 4.6.2) reads wrist torques below 2.3 N·m with a DAUJ threshold of about 2 N·m,
and about 3 N·m with a 2° heading error. This study moves J4's threshold γ(Fc + Fs − F_m) (through
F_m of Eq. (3.7), the robot's friction unchanged) and prints, per threshold and heading offset:
the peak wrist torque of the opening |(tx, ty, tz)|, its margin over the threshold, its yaw (tx,
about J4), pitch (ty, about J5) and roll (tz) parts, J4's speed at the peak and
the part of the peak J4's own sliding friction explains, γ(B|q̇| + Fc + Fs e^(−Fτ q̇²)) − γF_m
(Eq. (2.22) with g_l = 1 on a back-driven joint, docs/design.md), the rest being the wrist's and
rotor's inertia and the grasp's damping. A last block drives the base faster (the passive
joints' viscous friction grows with speed). Findings: docs/design.md, "Chapter 4 numbers".

Run: .venv/bin/python bench/bench_wrist_threshold.py   (noise off: the mechanism, not the sensor;
13 full openings, about 40 s)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from mrrtool.experiments.door_task import run_door_task
from mrrtool.robot import RobotModel, load_robot

THRESHOLDS_NM = (1.0, 1.5, 2.02, 2.5, 3.0)
HEADINGS_DEG = (0.0, 2.0)
J4 = 3  # index of the DAUJ's yaw joint


def with_j4_threshold(robot: RobotModel, threshold: float) -> RobotModel:
    """``robot`` with J4's F_m set so that its passive threshold is ``threshold`` N·m (link side)."""
    joints = list(robot.joints)
    joints[J4] = joints[J4].with_passive_threshold(threshold)
    return dataclasses.replace(robot, joints=tuple(joints))


def peak_breakdown(robot: RobotModel, **options) -> dict:
    """Peak wrist torque of the opening and J4's sliding friction at the peak."""
    run = run_door_task(robot, noise="none", **options)
    log = run.log
    assert log.wrench is not None and log.dq is not None
    opening = log.t >= log.meta["phases"]["opening"][0]
    torque = np.where(opening, np.linalg.norm(log.wrench[:, 3:], axis=1), 0.0)
    k = int(np.argmax(torque))
    j4 = robot.joints[J4]
    fr, gam = j4.friction, j4.gear_ratio
    v = float(log.dq[k, J4])
    fm = j4.compensation[0 if v >= 0 else 1]
    sliding = gam * (fr.B * abs(v) + fr.Fc + fr.Fs * math.exp(-fr.Ftau * v * v) - fm)
    return {"peak": run.summary["peak_wrist_torque_nm"], "threshold": min(j4.passive_threshold), "dq4": v,
            "sliding": sliding, "t_peak": float(log.t[k] - log.meta["phases"]["opening"][0]),
            "door": run.summary["final_door_angle_deg"], "max_dq4": float(np.abs(log.dq[opening, J4]).max()),
            "parts": log.wrench[k, 3:].tolist()}


def main() -> None:
    base = load_robot("mobile-mrr")
    print("threshold  heading  peak wrist  margin  tx, ty, tz at the peak  t_peak  J4 speed  J4 sliding friction  rest"
          "    max J4 speed")
    print("  (N m)     (deg)    (N m)      (N m)          (N m)             (s)    (rad/s)      at the peak (N m)  (N m)"
          "   (rad/s)")
    for thr in THRESHOLDS_NM:
        robot = with_j4_threshold(base, thr)
        for hd in HEADINGS_DEG:
            r = peak_breakdown(robot, heading_offset_deg=hd)
            tx, ty, tz = r["parts"]
            print(f"  {r['threshold']:5.2f}    {hd:5.1f}    {r['peak']:6.3f}    {r['peak'] - r['threshold']:6.3f}  "
                  f"{tx:6.2f} {ty:6.2f} {tz:6.2f}  {r['t_peak']:6.2f}  {r['dq4']:8.4f}  {r['sliding']:12.3f}       "
                  f"{r['peak'] - r['sliding']:6.3f}  {r['max_dq4']:8.3f}")
    print("\nfaster base (threshold 2.02 N m, no heading offset): speed m/s, yaw rate rad/s, accel m/s^2")
    for speed, yaw, accel in ((0.1, 0.15, 0.02), (0.2, 0.3, 0.04), (0.3, 0.45, 0.08)):
        r = peak_breakdown(base, base_speed=speed, base_yaw_rate=yaw, base_accel=accel)
        print(f"  {speed:.1f} {yaw:.2f} {accel:.2f}: peak wrist {r['peak']:.3f} N m, margin {r['peak'] - r['threshold']:.3f}, "
              f"J4 speed at the peak {r['dq4']:.4f} rad/s, max {r['max_dq4']:.3f} rad/s, door {r['door']:.1f} deg")


if __name__ == "__main__":
    main()
