"""Constraints on base poses: footprint clearance to the leaf (and wall), reach and joint limits."""

from __future__ import annotations

import numpy as np

from .geometry import DoorGeometry, canonical_geometry, canonical_state

CHUNK = 4096  # poses checked at a time: the temporaries stay in the CPU cache (1.3-1.6x faster)


def by_chunks(fn, pose: np.ndarray, *per_pose):
    """``fn(pose, *per_pose)`` for poses (..., 3) and per-pose arrays (...), evaluated ``CHUNK``
    poses at a time; ``fn`` is elementwise and returns an array or a dict of arrays (...)."""
    pose = np.asarray(pose, dtype=float)
    lead = pose.shape[:-1]
    n = int(np.prod(lead))
    if n <= CHUNK:
        return fn(pose, *per_pose)
    flat = pose.reshape(n, pose.shape[-1])
    args = [np.broadcast_to(np.asarray(a, dtype=float), lead).reshape(n) for a in per_pose]
    parts = [fn(flat[i : i + CHUNK], *(a[i : i + CHUNK] for a in args)) for i in range(0, n, CHUNK)]
    if isinstance(parts[0], dict):
        return {k: np.concatenate([part[k] for part in parts]).reshape(lead) for k in parts[0]}
    return np.concatenate(parts).reshape(lead)


def footprint_clearance(pose: np.ndarray, seg_a: np.ndarray, seg_b: np.ndarray,
                        footprint: tuple[float, float], cos_sin=None) -> np.ndarray:
    """Distance (m) between the base rectangle at poses (..., 3) and segments a->b (..., 2).

    0 where they intersect. Exact for a rectangle and a segment: the minimum over the
    segment's end points to the rectangle and the rectangle's corners to the segment, and a
    separating-axis test for crossing (the rectangle's two axes and the segment's normal).
    Centre of the footprint = the base centre. ``cos_sin``: the cosine and sine of the poses'
    yaw if already computed.
    """
    pose = np.asarray(pose, dtype=float)
    hx, hy = footprint[0] / 2, footprint[1] / 2
    c, s = cos_sin if cos_sin is not None else (np.cos(pose[..., 2]), np.sin(pose[..., 2]))
    ns = -s

    def to_base(p):
        dx, dy = p[..., 0] - pose[..., 0], p[..., 1] - pose[..., 1]
        return c * dx + s * dy, ns * dx + c * dy

    ax, ay = to_base(seg_a)
    bx, by = to_base(seg_b)

    def point_rect2(px, py):  # squared distance of points to the rectangle
        ex = np.maximum(np.abs(px) - hx, 0.0)
        ey = np.maximum(np.abs(py) - hy, 0.0)
        return ex * ex + ey * ey

    d2 = np.minimum(point_rect2(ax, ay), point_rect2(bx, by))
    ux, uy = bx - ax, by - ay
    ll = np.maximum(ux * ux + uy * uy, 1e-18)
    for cx, cy in ((hx, hy), (hx, -hy), (-hx, hy), (-hx, -hy)):
        t = np.clip(((cx - ax) * ux + (cy - ay) * uy) / ll, 0.0, 1.0)
        ex, ey = ax + t * ux - cx, ay + t * uy - cy
        d2 = np.minimum(d2, ex * ex + ey * ey)
    hit = ((np.minimum(ax, bx) <= hx) & (np.maximum(ax, bx) >= -hx) & (np.minimum(ay, by) <= hy)
           & (np.maximum(ay, by) >= -hy) & (np.abs(ux * ay - uy * ax) <= np.abs(uy) * hx + np.abs(ux) * hy))
    return np.where(hit, 0.0, np.sqrt(d2))


HINGE = np.zeros(2)  # the leaf's segment starts at the hinge, the origin of {G}


def obstacle_clearance(pose: np.ndarray, phi: np.ndarray, geom: DoorGeometry) -> np.ndarray:
    """Clearance (m) of the footprint at poses (..., 3) to the leaf at door angle phi (and wall).

    Canonical side (s = +1) inputs. The leaf is a segment of ``door_width`` from the hinge,
    thickened by half its thickness; the wall (optional) is y = 0 for x <= 0 and x >= width.
    """
    def clearance(p, f):
        f = np.broadcast_to(np.asarray(f, dtype=float), p.shape[:-1])
        return _obstacle_clearance(p, np.cos(f), np.sin(f), geom)

    return by_chunks(clearance, pose, phi)


def _obstacle_clearance(pose: np.ndarray, cos_phi: np.ndarray, sin_phi: np.ndarray, geom: DoorGeometry,
                        cos_sin=None) -> np.ndarray:
    """``obstacle_clearance`` from the cosine and sine of the door angle (and of the yaw, ``cos_sin``)."""
    pose = np.asarray(pose, dtype=float)
    b = np.stack([geom.door_width * cos_phi, geom.door_width * sin_phi], axis=-1)
    clr = footprint_clearance(pose, HINGE, b, geom.footprint, cos_sin) - geom.leaf_thickness / 2
    if geom.wall:
        for x0, x1 in ((-3.0, 0.0), (geom.door_width, geom.door_width + 3.0)):
            clr = np.minimum(clr, footprint_clearance(pose, np.array([x0, 0.0]), np.array([x1, 0.0]),
                                                      geom.footprint, cos_sin))
    return clr


def pose_checks(pose: np.ndarray, geom: DoorGeometry, q_margin: float = 0.0) -> dict[str, np.ndarray]:
    """Door angle, joint angles and constraint margins for base poses (..., 3), canonical side.

    Returns phi, q1, q4, reach, clearance (m), q4_margin and q1_margin (rad to the nearest
    limit; negative = violated) and ``valid`` (reach, joints within limits by ``q_margin``,
    clearance > 0).
    """
    return by_chunks(lambda p: _pose_checks(p, geom, q_margin), pose)


def pose_valid(pose: np.ndarray, geom: DoorGeometry, q_margin: float = 0.0) -> np.ndarray:
    """``pose_checks``' ``valid`` alone (the other checks computed but not gathered)."""
    return by_chunks(lambda p: _pose_checks(p, geom, q_margin)["valid"], pose)


def _pose_checks(pose: np.ndarray, geom: DoorGeometry, q_margin: float) -> dict[str, np.ndarray]:
    st = canonical_state(pose, canonical_geometry(geom))  # door_state's, with its trigonometry
    reach = st["reach"]
    nan = np.where(reach, 1.0, np.nan)
    phi, q1, q4 = st["phi"] * nan, st["q1"] * nan, st["q4"] * nan
    lo4, hi4 = geom.q4_limits
    lo1, hi1 = geom.q1_limits
    q4m = np.minimum(q4 - lo4, hi4 - q4)
    q1m = np.minimum(q1 - lo1, hi1 - q1)
    # the leaf at the door angle, 0 where out of reach (phi NaN): cos 1, sin 0
    clr = _obstacle_clearance(pose, np.where(reach, st["cos_phi"], 1.0), np.where(reach, st["sin_phi"], 0.0), geom,
                              (st["cos_yaw"], st["sin_yaw"]))
    valid = reach & (q4m >= q_margin) & (q1m >= q_margin) & (clr > 0)  # NaN (out of reach) compares False
    return {"phi": phi, "q1": q1, "q4": q4, "reach": reach, "clearance": clr,
            "q4_margin": q4m, "q1_margin": q1m, "valid": valid}
