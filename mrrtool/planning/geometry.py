"""Opening-phase geometry: door frame, the grasp triangle hinge–J4–J1, mirrored doors.

J2, J3 are held at theta2d, -theta2d, so J4's axis is vertical, q5 = 0 and the problem is planar
(thesis sec. 4.5.3 with the arm of Eq. (4.1)–(4.9)). The gripper holds the knob with the wrist
link l4 along the leaf's inward normal turned by ``grasp_yaw`` (0: J4 = knob + l4 n(phi)), i.e.
the wrist is fixed to the leaf. J1 sits at the base's arm mount; J1 -> J4 is the locked forearm
of horizontal length L = l2 cos(theta2d) + l3. For a base pose the chain hinge -> J4 -> J1 is a
triangle with sides |J4| (= sqrt(r^2 + l4^2) at grasp_yaw 0) and L, so the door angle, q1 and q4
follow from the base pose alone (``door_state``); q4 = 0 is the "wrist straight" middle of the
margin.

Angles of the joints (s = +1; a mirrored door, s = -1, is planned mirrored in x and every
vertical-axis angle -- yaw, q1, q4, omega -- changes sign in the mirror):

    forearm direction (J1 -> J4) in {G} = yaw + q1
    wrist direction   (J4 -> knob) in {G} = yaw + q1 + q4 = phi - pi/2 (+ grasp_yaw)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from ..door.estimation import DoorEstimate
from ..errors import BadInput
from ..kinematics import locked_forearm_length, wrap_angle
from ..robot import RobotModel


@dataclass(frozen=True)
class DoorGeometry:
    """Everything the planar opening-phase model needs (SI, radians)."""

    radius: float
    side: int
    theta2d: float
    forearm: float  # L = l2 cos(theta2d) + l3
    wrist: float  # l4
    mount_xy: tuple[float, float]
    footprint: tuple[float, float]  # length, width
    door_width: float
    q1_limits: tuple[float, float]
    q4_limits: tuple[float, float]
    grasp_yaw: float = 0.0
    wall: bool = False
    leaf_thickness: float = 0.04

    @classmethod
    def from_estimate(cls, est: DoorEstimate, robot: RobotModel, door_width: float | None = None,
                      wall: bool = False, grasp_yaw: float | None = None) -> DoorGeometry:
        lims = [j.position_limits for j in robot.joints]
        if len(lims) < 5:
            raise BadInput(f"robot {robot.name}: the door task needs 5 joints, the robot has {len(lims)}")
        return cls(
            radius=float(est.radius),
            side=int(est.side),
            theta2d=float(est.theta2d),
            forearm=locked_forearm_length(robot, est.theta2d),
            wrist=float(robot.arm.link_lengths[3]),
            mount_xy=(float(robot.arm.mount[0]), float(robot.arm.mount[1])),
            footprint=(float(robot.base.footprint[0]), float(robot.base.footprint[1])),
            door_width=float(door_width if door_width is not None else est.radius + 0.06),
            q1_limits=(float(lims[0][0]), float(lims[0][1])),
            q4_limits=(float(lims[3][0]), float(lims[3][1])),
            grasp_yaw=float(grasp_yaw if grasp_yaw is not None else getattr(est, "grasp_yaw", 0.0)),
            wall=bool(wall),
        )


def mirror_pose(pose: np.ndarray, side: int) -> np.ndarray:
    """Map poses (..., 3) between the door's own side and the canonical s = +1 (an involution)."""
    pose = np.asarray(pose, dtype=float)
    if side > 0:
        return pose
    out = pose.copy()
    out[..., 0] = -pose[..., 0]
    out[..., 2] = wrap_angle(math.pi - pose[..., 2])
    return out


def knob_position(phi, geom: DoorGeometry) -> np.ndarray:
    """Knob (..., 2) in {G} at door angle phi: (s r cos phi, r sin phi)."""
    phi = np.asarray(phi, dtype=float)
    return np.stack([geom.side * geom.radius * np.cos(phi), geom.radius * np.sin(phi)], axis=-1)


def j4_position(phi, geom: DoorGeometry) -> np.ndarray:
    """J4 (..., 2) in {G}: knob - l4 u(wrist direction); the wrist direction is the leaf's
    outward-facing normal reversed, -n = (s sin phi, -cos phi), turned by ``grasp_yaw``."""
    phi = np.asarray(phi, dtype=float)
    return np.stack(_j4_xy(np.cos(phi), np.sin(phi), geom), axis=-1)


def _j4_xy(c, s, geom: DoorGeometry):
    """J4's x, y from the cosine and sine of the door angle (``j4_position``, the trigonometry shared)."""
    # wrist direction wd = side * phi - pi/2 + grasp_yaw: cos wd = sin(side phi + grasp_yaw), sin wd = -cos(...)
    cg, sg, ss = math.cos(geom.grasp_yaw), math.sin(geom.grasp_yaw), geom.side * s
    w, r = geom.wrist, geom.radius
    return geom.side * r * c - w * (ss * cg + c * sg), r * s + w * (c * cg - ss * sg)


@lru_cache(maxsize=32)
def j4_closed(geom: DoorGeometry) -> tuple[float, float]:
    """J4 (x, y) in {G} with the door closed (``j4_position`` at 0; J4(phi) is it turned by phi
    about the hinge on the canonical side), cached per geometry."""
    x, y = j4_position(0.0, geom)
    return float(x), float(y)


def j1_position(pose: np.ndarray, geom: DoorGeometry) -> np.ndarray:
    """J1 (..., 2) in {G} for base poses (..., 3): base + R(yaw) mount_xy."""
    pose = np.asarray(pose, dtype=float)
    return np.stack(_j1_xy(pose, np.cos(pose[..., 2]), np.sin(pose[..., 2]), geom), axis=-1)


def _j1_xy(pose: np.ndarray, c, s, geom: DoorGeometry):
    """J1's x, y from the poses and the cosine and sine of their yaw (``j1_position``)."""
    mx, my = geom.mount_xy
    return pose[..., 0] + c * mx - s * my, pose[..., 1] + s * mx + c * my


def door_state(pose: np.ndarray, geom: DoorGeometry) -> dict[str, np.ndarray]:
    """Door angle and passive-joint angles implied by base poses (..., 3), opening phase.

    Returns ``phi`` (door angle), ``q1``, ``q4`` (rad) and ``reach`` (bool: the triangle
    hinge-J4-J1 closes, |a - L| <= |J1| <= a + L). Where ``reach`` is False the angles are NaN.
    Solves the triangle on the branch with J4 clockwise of J1 about the hinge (s = +1), the one
    the arm is in when it faces the door; the mirrored door is handled by mirroring.
    """
    st = canonical_state(mirror_pose(pose, geom.side), canonical_geometry(geom))
    s = 1.0 if geom.side > 0 else -1.0
    nan = np.where(st["reach"], 1.0, np.nan)
    return {"phi": st["phi"] * nan, "q1": s * st["q1"] * nan, "q4": s * st["q4"] * nan, "reach": st["reach"]}


def canonical_state(p: np.ndarray, g: DoorGeometry) -> dict[str, np.ndarray]:
    """``door_state``'s triangle for canonical poses p (..., 3) and geometry g (s = +1), angles
    not yet NaN where out of reach, with the cosine and sine of the yaw (``cos_yaw``, ``sin_yaw``)
    and of the door angle (``cos_phi``, ``sin_phi``) it computed, for the constraint checks."""
    p = np.asarray(p, dtype=float)
    yaw = p[..., 2]
    cy, sy = np.cos(yaw), np.sin(yaw)
    j1x, j1y = _j1_xy(p, cy, sy, g)
    L = g.forearm
    j40 = j4_closed(g)
    a = math.hypot(*j40)
    d = np.hypot(j1x, j1y)
    cosg = (a * a + d * d - L * L) / (2 * a * np.maximum(d, 1e-12))
    reach = np.abs(cosg) <= 1.0
    gam = np.arccos(np.clip(cosg, -1.0, 1.0))
    phi = np.arctan2(j1y, j1x) - gam - math.atan2(j40[1], j40[0])
    cp, sp = np.cos(phi), np.sin(phi)
    j4x, j4y = _j4_xy(cp, sp, g)
    fore = np.arctan2(j4y - j1y, j4x - j1x)
    return {"phi": phi, "q1": wrap_angle(fore - yaw), "q4": wrap_angle(phi - math.pi / 2 + g.grasp_yaw - fore),
            "reach": reach, "cos_yaw": cy, "sin_yaw": sy, "cos_phi": cp, "sin_phi": sp}


def pose_for_door(phi, q1, q4, geom: DoorGeometry) -> np.ndarray:
    """Base pose(s) (..., 3) in {G} that hold the door at phi with the given q1, q4 (inverse of door_state)."""
    g = canonical_geometry(geom)
    s = 1.0 if geom.side > 0 else -1.0
    phi = np.asarray(phi, dtype=float)
    q1 = s * np.asarray(q1, dtype=float)
    q4 = s * np.asarray(q4, dtype=float)
    j4 = j4_position(phi, g)
    fore = phi - math.pi / 2 + g.grasp_yaw - q4
    j1 = j4 - g.forearm * np.stack([np.cos(fore), np.sin(fore)], axis=-1)
    yaw = wrap_angle(fore - q1)
    mx, my = g.mount_xy
    c, sn = np.cos(yaw), np.sin(yaw)
    base = np.stack([j1[..., 0] - (c * mx - sn * my), j1[..., 1] - (sn * mx + c * my), yaw], axis=-1)
    return mirror_pose(base, geom.side)


def canonical_geometry(geom: DoorGeometry) -> DoorGeometry:
    """The geometry of the canonical side s = +1 (a mirrored door planned in the mirror)."""
    if geom.side > 0:
        return geom
    mx, my = geom.mount_xy
    return replace(geom, side=1, mount_xy=(mx, -my), grasp_yaw=-geom.grasp_yaw)

