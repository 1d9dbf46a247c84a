"""From poses to a timed path: cusp-free pieces, Hermite splines (Eq. (4.10)-(4.14)), time law."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..robot import RobotModel
from .spline import HermitePath, hermite_path


def _heading(d1: np.ndarray, direction: float) -> np.ndarray:
    yaw = np.arctan2(d1[..., 1], d1[..., 0]) + (math.pi if direction < 0 else 0.0)
    return np.unwrap(yaw, axis=-1)


def direction_runs(pose: np.ndarray, min_len: float = 0.02) -> list[tuple[int, int, float]]:
    """Split a pose sequence (N, 3) at cusps: [(i0, i1, direction)] with inclusive ends."""
    d = np.diff(pose[:, :2], axis=0)
    w = d[:, 0] * np.cos(pose[:-1, 2]) + d[:, 1] * np.sin(pose[:-1, 2])
    sgn = np.where(w >= 0, 1.0, -1.0)
    runs = []
    start = 0
    for k in range(1, len(sgn) + 1):
        if k == len(sgn) or sgn[k] != sgn[start]:
            runs.append([start, k, float(sgn[start]), float(np.sum(np.abs(w[start:k])))])
            start = k
    merged: list[list] = []
    for r in runs:  # fold short runs into the previous one
        if merged and (r[3] < min_len or merged[-1][3] < min_len):
            prev = merged[-1]
            keep = prev if prev[3] >= r[3] else r
            merged[-1] = [prev[0], r[1], keep[2], prev[3] + r[3]]
        else:
            merged.append(r)
    return [(a, b, dirn) for a, b, dirn, _ in merged]


def piece_spline(pose: np.ndarray, direction: float, knot_spacing: float) -> tuple[HermitePath, np.ndarray]:
    """Hermite spline (Eq. 4.10-4.14) through knots picked from one cusp-free run of poses, and the knot poses."""
    xy = pose[:, :2]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    nk = max(3, int(math.ceil(s[-1] / knot_spacing)) + 1)
    idx = np.rint(np.interp(np.linspace(0, s[-1], nk), s, np.arange(len(s)))).astype(int)
    idx = idx[np.concatenate([[True], np.diff(idx) > 0])]  # non-decreasing: np.unique without importing numpy.ma
    if len(idx) < 2:
        idx = np.array([0, len(s) - 1])
    knots = xy[idx]
    seg0 = float(np.hypot(*(knots[1] - knots[0])))
    seg1 = float(np.hypot(*(knots[-1] - knots[-2])))
    u0 = direction * np.array([math.cos(pose[0, 2]), math.sin(pose[0, 2])])
    u1 = direction * np.array([math.cos(pose[-1, 2]), math.sin(pose[-1, 2])])
    return hermite_path(knots, u0 * seg0, u1 * seg1), pose[idx]


def _accel_pass(w: np.ndarray, ds: np.ndarray, accel_limit: float) -> np.ndarray:
    """Squared speeds w limited by acceleration from the first point on: the smallest of w[j] plus
    2 a (S[i] - S[j]) over j <= i (S the cumulative ``ds``)."""
    s = 2 * accel_limit * np.concatenate([[0.0], np.cumsum(ds)])
    return np.maximum(s + np.minimum.accumulate(w - s), 0.0)


def time_law(path: HermitePath, robot: RobotModel, accel_limit: float, n: int = 2001):
    """Speed profile along a path under the base limits; returns (u, t, speed, curvature).

    Speed limit per point: min(max_speed, max_yaw_rate / |kappa|,
    max_wheel_speed / (1 + |kappa| track / 2)) (wheel rim speeds |v| +- |omega| track / 2),
    then forward/backward passes with ``accel_limit``, at rest at both ends. Each pass is a
    running minimum on the squared speed, w[i + 1] = min(w_lim[i + 1], w[i] + 2 a ds[i]), i.e.
    w = 2 a S + cummin(w_lim - 2 a S) with S the arc length (``_accel_pass``), vectorised.
    """
    u = np.linspace(0.0, path.n_segments, n)
    d1, d2 = path.evaluate(u, 1), path.evaluate(u, 2)
    sp = np.hypot(d1[:, 0], d1[:, 1])
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.maximum(sp, 1e-12) ** 3
    ds = 0.5 * (sp[1:] + sp[:-1]) * np.diff(u)
    b = robot.base
    ak = np.abs(kappa)
    vlim = np.minimum.reduce([
        np.full(n, b.max_speed),
        b.max_yaw_rate / np.maximum(ak, 1e-12),
        b.max_wheel_speed / (1 + ak * b.wheel_track / 2),
    ])
    w = vlim * vlim
    w[0] = w[-1] = 0.0
    w = _accel_pass(w, ds, accel_limit)
    v = np.sqrt(_accel_pass(w[::-1], ds[::-1], accel_limit)[::-1])
    vm = np.maximum(v[1:] + v[:-1], 1e-9)
    t = np.concatenate([[0.0], np.cumsum(2 * ds / vm)])
    return u, t, v, kappa


class PathPiece(NamedTuple):
    """One cusp-free piece of the path: its Hermite spline, driving direction (+1 forward,
    -1 reversing), the planned headings at its ends and the knot poses (canonical side)."""

    spline: HermitePath
    direction: float
    yaw_start: float
    yaw_end: float
    knot_poses: np.ndarray


def path_pieces(ideal: np.ndarray, knot_spacing: float) -> list[PathPiece]:
    """Split the chosen pose sequence at its cusps and fit each run's Hermite spline."""
    pieces = []
    for i0, i1, dirn in direction_runs(ideal):
        seg = ideal[i0:i1 + 1]
        if len(seg) >= 2:
            spline, knot_poses = piece_spline(seg, dirn, knot_spacing)
            pieces.append(PathPiece(spline, dirn, seg[0, 2], seg[-1, 2], knot_poses))
    return pieces


class TimedPath(NamedTuple):
    """Uniform samples of the timed path (canonical side): t, poses (N, 3), signed speed v, omega,
    and the pieces it was timed from."""

    t: np.ndarray
    pose: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    pieces: list[PathPiece]


def timed_samples(pieces: list[PathPiece], yaw0: float, robot: RobotModel, accel_limit: float,
                  dt: float) -> TimedPath:
    """Time law per piece (at rest at both ends, every cusp a stop), resampled every ``dt`` (the
    last step shorter so the path ends at the goal); heading along the tangent, continuous from
    ``yaw0``."""
    laws = [time_law(piece.spline, robot, accel_limit) for piece in pieces]
    ends = np.cumsum([law[1][-1] for law in laws])
    T_total = float(ends[-1])
    t = np.arange(0.0, T_total, dt)
    if T_total - t[-1] > 1e-9:
        t = np.append(t, T_total)
    which = np.minimum(np.searchsorted(ends, t, side="right"), len(pieces) - 1)
    which[-1] = len(pieces) - 1
    starts = np.concatenate([[0.0], ends[:-1]])
    p = np.empty((len(t), 2))
    yaw = np.empty(len(t))
    v = np.empty(len(t))
    omega = np.empty(len(t))
    yaw_prev = float(yaw0)
    for k, (piece, (u_d, t_d, v_d, k_d)) in enumerate(zip(pieces, laws)):
        sel = which == k
        if not sel.any():
            continue
        spline, dirn = piece.spline, piece.direction
        tl = np.clip(t[sel] - starts[k], 0.0, t_d[-1])
        u = np.interp(tl, t_d, u_d)
        d1 = spline.evaluate(u, 1)
        yw = _heading(d1, dirn)
        # the tangent vanishes only at the ends of a piece: use the planned headings there
        small = np.hypot(d1[:, 0], d1[:, 1]) < 1e-9
        yw = np.where(small, np.interp(u, [0, spline.n_segments], [piece.yaw_start, piece.yaw_end]), yw)
        yw = yw + 2 * np.pi * np.round((yaw_prev - yw[0]) / (2 * np.pi))
        yaw_prev = float(yw[-1])
        speed = np.interp(tl, t_d, v_d)
        p[sel] = spline.evaluate(u)
        yaw[sel] = yw
        v[sel] = dirn * speed
        omega[sel] = np.interp(u, u_d, k_d) * speed
    return TimedPath(t=t, pose=np.column_stack([p, yaw]), v=v, omega=omega, pieces=pieces)
