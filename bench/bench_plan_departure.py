"""Benchmark: the thesis's single-intermediate-knot path against ours, for the default door.

Run: .venv/bin/python bench/bench_plan_departure.py [DOOR_JSON] [--runs N]
(DOOR_JSON: ``mrrtool estimate-door mrrtool/samples/door-task.csv.gz --json``; default: that
estimate, computed here.)

The thesis (sec. 4.5.3) joins the estimated start pose, one intermediate point and the final
pose for the desired door angle by a Hermite spline (Eq. (4.10)-(4.14)), heading along the
tangent. Here the final pose holds the door at the target with q4 in {-10, 0, 10} deg and any q1
(10 deg steps) the constraints allow, the intermediate knot ranges over a 5 cm grid around
start and goal, the base drives forwards or backwards, and the end slopes lie along the start
and final headings (heading-continuous). Every candidate is sampled and checked like our path
(reach, joint limits, footprint against the leaf, and the door not pushed through its frame:
door angle >= 0); the best by fraction of valid samples is
timed, reported with the constraint it violates first, and put through the same Monte-Carlo as
ours at 2 cm and 10 cm base error (with our heading error of atan(error / 1 m), and at 10 cm
without it: the thesis names only the Cartesian error, sec. 4.6.1). Our plan (``plan_path``)
follows, with its Monte-Carlo failures by the constraint violated first. Prints a table; takes about a minute.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from mrrtool.door.estimation import door_estimate_from_dict, estimate_door
from mrrtool.io import read_log
from mrrtool.planning import DoorGeometry, plan_path
from mrrtool.planning.check import first_violation, monte_carlo
from mrrtool.planning.constraints import pose_checks
from mrrtool.planning.geometry import canonical_geometry, mirror_pose, pose_for_door
from mrrtool.planning.spline import HermitePath, hermite_path, knot_slopes
from mrrtool.planning.trajectory import PathPiece, timed_samples
from mrrtool.robot import load_robot

SAMPLE_LOG = "mrrtool/samples/door-task.csv.gz"


def door_checks(pose: np.ndarray, g: DoorGeometry) -> dict[str, np.ndarray]:
    """``pose_checks`` and one more: the door cannot close beyond the frame (door angle >= 0);
    ``frame`` marks the samples that would push it through."""
    chk = pose_checks(pose, g)
    frame = np.nan_to_num(chk["phi"], nan=0.0) < 0.0
    return {**chk, "frame": frame, "valid": chk["valid"] & ~frame}


def three_knot_paths(start: np.ndarray, final: np.ndarray, mid: np.ndarray, direction: float,
                     n: int = 80) -> np.ndarray:
    """Poses (M, n, 3) of the Hermite paths start -> mid[m] -> final (canonical side), heading
    along the tangent (reversed when ``direction`` < 0); end slopes along the end headings,
    scaled by the straight-line distance."""
    m = len(mid)
    chord = float(np.hypot(*(final[:2] - start[:2])))
    u0 = direction * chord * np.array([math.cos(start[2]), math.sin(start[2])])
    u1 = direction * chord * np.array([math.cos(final[2]), math.sin(final[2])])
    knots = np.stack([np.broadcast_to(start[:2], (m, 2)), mid, np.broadcast_to(final[:2], (m, 2))])
    p = knots.reshape(3, 2 * m)  # every path's x and y as independent coordinates
    eta = knot_slopes(p, np.tile(u0, m), np.tile(u1, m))
    path = HermitePath(knots=p, eta=eta)
    u = np.linspace(0.0, 2.0, n)
    xy = path.evaluate(u).reshape(n, m, 2).transpose(1, 0, 2)
    d1 = path.evaluate(u, 1).reshape(n, m, 2).transpose(1, 0, 2)
    yaw = np.unwrap(np.arctan2(d1[..., 1], d1[..., 0]) + (math.pi if direction < 0 else 0.0), axis=1)
    return np.concatenate([xy, yaw[..., None]], axis=-1)


def best_three_knot(start: np.ndarray, g: DoorGeometry, phi_t: float) -> dict:
    """The three-knot path with the largest fraction of valid samples (ties: larger q4 margin)."""
    best: dict = {"fraction": -1.0}
    tried = 0
    for q4f in np.radians((-10.0, 0.0, 10.0)):
        for q1f in np.radians(np.arange(-180.0, 180.0, 10.0)):
            final = pose_for_door(phi_t, q1f, q4f, g)
            if not bool(pose_checks(final, g)["valid"]):
                continue
            lo = np.minimum(start[:2], final[:2]) - 0.6
            hi = np.maximum(start[:2], final[:2]) + 0.6
            gx, gy = np.meshgrid(np.arange(lo[0], hi[0], 0.05), np.arange(lo[1], hi[1], 0.05))
            mid = np.column_stack([gx.ravel(), gy.ravel()])
            for direction in (1.0, -1.0):
                pose = three_knot_paths(start, final, mid, direction)
                pose[..., 2] += 2 * np.pi * np.round((start[2] - pose[:, :1, 2]) / (2 * np.pi))
                chk = door_checks(pose, g)
                frac = chk["valid"].mean(axis=1)
                q4m = np.nanmin(np.nan_to_num(chk["q4_margin"], nan=-1), axis=1)
                tried += len(mid)
                k = int(np.lexsort((-q4m, -frac))[0])
                if frac[k] > best["fraction"] or (frac[k] == best["fraction"] and q4m[k] > best["q4_margin"]):
                    best = {"fraction": float(frac[k]), "q4_margin": float(q4m[k]), "mid": mid[k],
                            "final": final, "direction": direction, "q1f": float(q1f), "q4f": float(q4f)}
    best["tried"] = tried
    return best


def timed_three_knot(best: dict, start: np.ndarray, robot, accel_limit: float = 0.3, dt: float = 0.02):
    """The chosen three-knot path as one Hermite piece under our time law."""
    final, dirn = best["final"], best["direction"]
    chord = float(np.hypot(*(final[:2] - start[:2])))
    u0 = dirn * chord * np.array([math.cos(start[2]), math.sin(start[2])])
    u1 = dirn * chord * np.array([math.cos(final[2]), math.sin(final[2])])
    spline = hermite_path(np.stack([start[:2], best["mid"], final[:2]]), u0, u1)
    piece = PathPiece(spline, dirn, float(start[2]), float(final[2]), np.stack([start, start, final]))
    return timed_samples([piece], float(start[2]), robot, accel_limit, dt)


def describe(pose: np.ndarray, t: np.ndarray, g: DoorGeometry, runs: int) -> dict:
    """Validity of a timed path (fraction of samples, first violation) and its Monte-Carlo."""
    chk = door_checks(pose, g)
    first, names = first_violation(chk)
    name = names[0]
    if chk["frame"].any() and (first < 0 or int(np.argmax(chk["frame"])) < first):
        first, name = int(np.argmax(chk["frame"])), "door through the frame"
    return {"fraction": float(chk["valid"].mean()), "first": name,
            "first_door_deg": None if first < 0 else math.degrees(float(chk["phi"][first])),
            "mc": [monte_carlo(pose, t, g, e, runs, 0) for e in (0.02, 0.10)],
            "mc_position_only": monte_carlo(pose, t, g, 0.10, runs, 0, heading=False)}


def _row(label: str, length: float, duration: float, d: dict) -> str:
    first = "none" if d["first"] is None else f"{d['first']} at door {d['first_door_deg']:.1f} deg"
    mcs = "  ".join(f"MC {m['tracking_error_m'] * 100:.0f} cm {m['success_rate'] * 100:5.1f} % "
                    f"(failed first: {', '.join(f'{k} {v}' for k, v in m['failed_first'].items() if v) or '-'})"
                    for m in d["mc"])
    pos = d["mc_position_only"]
    return (f"  {label:<22} {length:5.2f} m {duration:5.1f} s  valid samples {d['fraction'] * 100:5.1f} %, "
            f"first violation {first}\n  {'':<22} {mcs}\n  {'':<22} MC 10 cm without the heading error "
            f"(the thesis's Cartesian error alone) {pos['success_rate'] * 100:5.1f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("door_json", nargs="?")
    ap.add_argument("--runs", type=int, default=1000, help="Monte-Carlo runs per error level")
    args = ap.parse_args()
    robot = load_robot("mobile-mrr")
    if args.door_json:
        with open(args.door_json) as f:
            est = door_estimate_from_dict(json.load(f))
    else:
        est = estimate_door(read_log(SAMPLE_LOG), robot)
    t0 = time.perf_counter()
    ours = plan_path(est, robot, mc_runs=0)
    t_plan = time.perf_counter() - t0
    g = canonical_geometry(ours.geometry)
    start = mirror_pose(ours.pose[0], ours.side)
    t0 = time.perf_counter()
    best = best_three_knot(start, g, ours.open_angle)
    t_search = time.perf_counter() - t0
    three = timed_three_knot(best, start, robot)
    length3 = float(np.sum(np.hypot(*np.diff(three.pose[:, :2], axis=0).T)))
    print(f"bench_plan_departure: door r = {est.radius:.3f} m, "
          f"{math.degrees(float(ours.door_angle[0])):.1f} -> {math.degrees(ours.open_angle):.0f} deg, "
          f"{args.runs} Monte-Carlo runs per error level")
    print(f"  thesis three-knot search: {best['tried']} paths in {t_search:.1f} s; best: final q1 "
          f"{math.degrees(best['q1f']):.0f} deg, q4 {math.degrees(best['q4f']):.0f} deg, "
          f"{'forwards' if best['direction'] > 0 else 'backwards'}, intermediate knot "
          f"({best['mid'][0]:.2f}, {best['mid'][1]:.2f}) m")
    print(_row("thesis (3 knots)", length3, float(three.t[-1]), describe(three.pose, three.t, g, args.runs)))
    ours_c = mirror_pose(ours.pose, ours.side)
    print(_row("ours", ours.length, ours.duration, describe(ours_c, ours.t, g, args.runs)))
    print(f"  ours: {len(ours.knots)} knots, {ours.validation['cusps']} cusp(s), min q4 margin "
          f"{ours.validation['min_q4_margin_deg']:.1f} deg, min clearance {ours.validation['min_clearance_m'] * 100:.1f} cm, "
          f"planned in {t_plan:.2f} s (no Monte-Carlo)")


if __name__ == "__main__":
    main()
