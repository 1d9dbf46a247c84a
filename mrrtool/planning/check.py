"""Checks of a planned path: every sample against the constraints, and Monte-Carlo tracking errors."""

from __future__ import annotations

import math

import numpy as np

from ..robot import RobotModel
from .constraints import pose_checks, pose_valid
from .geometry import DoorGeometry, canonical_geometry
from .margin import SafeMargin


def validate(pose: np.ndarray, v: np.ndarray, omega: np.ndarray, g: DoorGeometry, margin: SafeMargin,
             robot: RobotModel, cusps: int, choice: dict) -> tuple[dict, dict[str, np.ndarray]]:
    """Check every sample of a timed path (canonical side): constraints (``pose_checks``), depth in
    the safe margin, base speed, yaw-rate and wheel-speed limits. Returns the validation summary
    (with the path's ``cusps`` and the candidate ``choice``) and the per-sample checks."""
    chk = pose_checks(pose, g)
    phi = chk["phi"]
    depth = margin.depth_at(phi, pose[:, :2], g)
    b = robot.base
    wheel = np.abs(v) + np.abs(omega) * b.wheel_track / 2
    validation = {
        "all_valid": bool(chk["valid"].all()),
        "n_invalid": int((~chk["valid"]).sum()),
        "min_q4_margin_deg": math.degrees(float(np.nanmin(chk["q4_margin"]))),
        "min_q1_margin_deg": math.degrees(float(np.nanmin(chk["q1_margin"]))),
        "min_clearance_m": float(np.min(chk["clearance"])),
        "min_position_margin_m": float(max(np.min(depth), 0.0)),
        "max_abs_q4_deg": math.degrees(float(np.nanmax(np.abs(chk["q4"])))),
        "max_speed_mps": float(np.max(np.abs(v))),
        "max_yaw_rate_radps": float(np.max(np.abs(omega))),
        "max_wheel_speed_mps": float(np.max(wheel)),
        "final_door_angle_deg": math.degrees(float(phi[-1])),
        "door_monotonic": bool(np.nanmin(np.diff(phi)) > -math.radians(0.2)),
        "cusps": cusps,
        "within_base_limits": bool(np.max(np.abs(v)) <= b.max_speed + 1e-9
                                   and np.max(np.abs(omega)) <= b.max_yaw_rate * (1 + 1e-3)
                                   and np.max(wheel) <= b.max_wheel_speed * (1 + 1e-3)),
        "choice": choice,
    }
    return validation, chk


CONSTRAINTS = ("reach", "q4", "q1", "clearance")


def first_violation(chk: dict[str, np.ndarray]) -> tuple[np.ndarray, list[str | None]]:
    """For checks (``pose_checks``) of paths (..., N): the first invalid sample of each path
    (-1 if none) and the constraint it violates (``CONSTRAINTS`` order where several do;
    None if none)."""
    failed = {
        "reach": ~chk["reach"],
        "q4": ~(chk["q4_margin"] >= 0),  # NaN (out of reach) counts as violated
        "q1": ~(chk["q1_margin"] >= 0),
        "clearance": chk["clearance"] <= 0,
    }
    bad = ~chk["valid"]
    first = np.where(bad.any(axis=-1), np.argmax(bad, axis=-1), -1)
    names: list[str | None] = []
    for idx, k in np.ndenumerate(first):
        names.append(None if k < 0 else next(c for c in CONSTRAINTS if failed[c][idx + (k,)]))
    return first, names


def offset_validity(pose: np.ndarray, geom: DoorGeometry, error: float, directions: int = 8,
                    every: int = 8) -> np.ndarray:
    """Fraction of checks a path passes with its base displaced, per path: deterministic.

    ``pose`` (..., N, 3), canonical side. Every ``every``-th sample is checked (reach, joint
    limits, collision) with the base moved by ``error`` in each of ``directions`` directions
    and turned by -h, 0, +h, h = atan(error / 1 m) -- the amplitudes of :func:`monte_carlo`'s
    error model, all at once: a wider footprint check and a narrower joint range in one.
    Returns (...) fractions in [0, 1] (ours; docs/design.md, Planner robustness).
    """
    sub = np.asarray(pose, dtype=float)[..., ::every, :]
    h = math.atan(error / 1.0)
    g = canonical_geometry(geom)
    passed = np.zeros(sub.shape[:-2])
    for a in np.linspace(0.0, 2 * np.pi, directions, endpoint=False):
        for dyaw in (-h, 0.0, h):
            moved = sub + np.array([error * math.cos(a), error * math.sin(a), dyaw])
            passed += pose_valid(moved, g).mean(axis=-1)
    return passed / (3 * directions)


#: Monte-Carlo random streams: the planner's choice among candidates draws its errors from CHOOSE,
#: the reported validation (and the benches) from REPORT. A run is drawn from
#: ``SeedSequence(seed, spawn_key=(stream,))``, so the two streams are independent whatever the
#: seeds: the runs that choose a plan are never the runs that report it (docs/design.md).
CHOOSE, REPORT = 0, 1


def perturbed(pose: np.ndarray, t: np.ndarray, error: float, runs: int = 200, seed: int = 0,
              heading: bool = True, stream: int = REPORT) -> np.ndarray:
    """The poses (runs, N, 3) of a path (N, 3) under random base tracking errors of amplitude ``error``.

    Error model (ours; the thesis only names the amplitude, sec. 4.6.1): a smooth random 2-D
    position offset, the sum of three sinusoids per axis with 0.5-3 cycles over the run,
    scaled so its largest norm is ``error``, faded in over the first 10 % of the run (the
    base starts where it was estimated); plus (``heading``; the thesis names only the
    Cartesian error) a heading error of amplitude atan(error / 1 m) of the same kind. The
    errors are drawn from random stream ``stream`` (``CHOOSE`` or ``REPORT``) with ``seed``.
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(stream,)))
    T = max(float(t[-1] - t[0]), 1e-9)
    tau = (t - t[0]) / T

    tau32 = tau.astype(np.float32)

    def smooth(shape_runs, dims):  # (runs, dims, N)
        f = rng.uniform(0.5, 3.0, size=(shape_runs, dims, 3))
        ph = rng.uniform(0, 2 * np.pi, size=(shape_runs, dims, 3))
        a = rng.normal(size=(shape_runs, dims, 3))
        # single precision: a shape needs no more, and numpy's float32 sine is vectorised (~20x faster)
        wave = (2 * np.pi * f[..., None]).astype(np.float32) * tau32
        wave += ph[..., None].astype(np.float32)
        np.sin(wave, out=wave)
        sig = a[..., 0, None] * wave[:, :, 0]  # the sum over the three sinusoids, in float64
        for k in (1, 2):
            sig += a[..., k, None] * wave[:, :, k]
        return sig

    fade = 1 - np.exp(-tau / 0.1)
    dp = smooth(runs, 2) * fade
    dp *= error / np.maximum(np.max(np.hypot(dp[:, 0], dp[:, 1]), axis=1), 1e-12)[:, None, None]
    dy = smooth(runs, 1)[:, 0] * fade
    dy *= (math.atan(error / 1.0) if heading else 0.0) / np.maximum(np.max(np.abs(dy), axis=1), 1e-12)[:, None]
    pert = np.empty((runs,) + pose.shape)
    for k, offset in enumerate((dp[:, 0], dp[:, 1], dy)):
        np.add(pose[:, k], offset, out=pert[..., k])
    return pert


def monte_carlo(pose: np.ndarray, t: np.ndarray, geom: DoorGeometry, error: float, runs: int = 200,
                seed: int = 0, heading: bool = True, stream: int = REPORT) -> dict:
    """Validate a path (canonical side) under random base tracking errors of amplitude ``error``.

    The runs are those of :func:`perturbed` (its error model, ``seed`` and ``stream``). Every
    sample of every run is checked (reach, joint limits, collision); ``failed_first`` counts
    the failed runs by the constraint each violates first.
    """
    chk = pose_checks(perturbed(pose, t, error, runs, seed, heading, stream), canonical_geometry(geom))
    ok = chk["valid"].all(axis=1)
    _, names = first_violation(chk)
    return {
        "tracking_error_m": float(error),
        "runs": int(runs),
        "success_rate": float(ok.mean()),
        "failed_first": {c: names.count(c) for c in CONSTRAINTS},
        "min_q4_margin_deg": math.degrees(float(np.nanmin(chk["q4_margin"]))) if np.isfinite(chk["q4_margin"]).any() else None,
        "min_clearance_m": float(np.min(chk["clearance"])),
        "all_reachable": bool(chk["reach"].all()),
        "max_abs_q4_deg": math.degrees(float(np.nanmax(np.abs(chk["q4"])))),
        "final_door_angle_deg": [math.degrees(float(np.nanmin(chk["phi"][:, -1]))),
                                 math.degrees(float(np.nanmax(chk["phi"][:, -1])))],
    }


def success_rate(pose: np.ndarray, t: np.ndarray, geom: DoorGeometry, error: float, runs: int = 200,
                 seed: int = 0, heading: bool = True, stream: int = REPORT) -> float:
    """The share of :func:`monte_carlo`'s runs (the same arguments) valid at every sample, alone."""
    pert = perturbed(pose, t, error, runs, seed, heading, stream)
    return float(pose_valid(pert, canonical_geometry(geom)).all(axis=1).mean())
