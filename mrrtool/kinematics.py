"""Kinematics of the door-opening arm, Eq. (4.3)-(4.5) and (4.9), and the frames they live in.

Used by the door estimator (``mrrtool.door``), the planner (``mrrtool.planning``) and the
door simulator (``mrrtool.sim.door_plant``).

Frame conventions (keep them stable: estimates, plans and simulated logs all use them)
--------------------------------------------------------------------------------------
All frames are right-handed with z up; angles are radians, positive counter-clockwise seen
from above; positions in metres.

Base frame {B}
    Origin at the base centre on the floor; x forward, y left (ROS REP-103). A base *pose*
    ``(x, y, yaw)`` is the position of {B}'s origin and the angle of its x axis in {G}.

Arm frame {O}
    The thesis's arm base frame. Origin on the J1 (turret) axis at ``robot.arm.mount`` =
    [ahead, left, up] in {B} (default 0.30, 0, 0.55 m). Its axes are {B}'s turned by +90 deg
    about z: x_O = y_B (left), y_O = -x_B (backward). So at q = 0 the arm points along -y_O =
    the base's forward direction, at height l1 (Eq. 4.3-4.5 at q = 0). ``yaw_O = yaw_B + pi/2``.
    Point conversion {O} -> {B}: ``p_B = mount_xy + (-p_O.y, p_O.x)``.

Door frame {G}
    Origin on the hinge axis at the height of {O} (thesis Fig. 4.4), z up, and
    *y_G points to the side the door opens towards* (a pull door: the robot's side), so the
    closed leaf lies along the x_G axis and a robot squarely facing the door has yaw_B = -pi/2
    and {O} parallel to {G} -- exactly the thesis's setting, in which Eq. (4.3)-(4.4) hold
    with the thesis's (x1, y1) = position of {O}'s origin in {G}.
    ``side`` s = +1: the knob is at +x_G (closed knob at (r, 0)); seen from the robot facing
    the door the hinge is on its RIGHT and the door opens counter-clockwise (seen from above).
    s = -1: knob at -x_G, hinge on the robot's LEFT, door opens clockwise.
    The two cases are mirror images (x -> -x): ``mrrtool.planning`` plans s = +1 and mirrors.

Door angle phi
    0 when closed, growing as the door opens (towards +y_G). Knob position in {G}:
    ``(s r cos phi, r sin phi)`` at height 0 of {G}; the knob's height above {O}'s origin is
    ``h`` (Eq. 4.2), above the floor ``h + mount_z``.
    Leaf direction (hinge -> free edge) angle in {G}: ``beta(phi) = phi`` (s = +1) or
    ``pi - phi`` (s = -1). The leaf's face on the robot's side has outward normal
    ``n(phi) = (-s sin phi, cos phi)``. Nominal grasp: the wrist link l4 is horizontal along
    -n (the gripper approaches the leaf along its normal), so J4 sits at ``knob + l4 n``.

"Hinge side" is as seen by the robot facing the door; "opening sense" is the knob's sense of
rotation seen from above ("ccw" or "cw"), the same in {B}, {O} and {G}.

Joint angles ``q`` are (N, 5) [q1..q5] = thesis theta1..theta5, link side, radians, in the
robot's joint order (the first five joints of the ``mobile-mrr`` robot).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import overload

import numpy as np
from numpy.typing import ArrayLike

from .errors import BadInput, InvalidParameter
from .robot import RobotModel

LinkLengths = Sequence[float]


@overload
def wrap_angle(a: float) -> float: ...


@overload
def wrap_angle(a: np.ndarray) -> np.ndarray: ...


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Angle(s) wrapped to [-pi, pi), rad (a numpy scalar for a scalar, an array for an array)."""
    return (np.asarray(a, dtype=float) + np.pi) % (2 * np.pi) - np.pi


def _joint_angles(q: ArrayLike) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] < 5:
        raise InvalidParameter("q", f"door kinematics needs joint angles of shape (N, 5), got {q.shape}")
    return q


def planar_reach(q: ArrayLike, link_lengths: LinkLengths) -> tuple[np.ndarray, np.ndarray]:
    """L_x, L_y of Eq. (4.3)-(4.4): the knob's horizontal offset from {O}'s origin, in {O}.

    Parameters
    ----------
    q : (N, >=5) joint angles, rad (only q1..q5 used).
    link_lengths : (l1, l2, l3, l4), m.

    Returns
    -------
    L_x, L_y : (N,) arrays, m.
    """
    q = _joint_angles(q)
    _, l2, l3, l4 = (float(v) for v in link_lengths)
    t1, t2, t3, t4, t5 = (q[:, k] for k in range(5))
    c1, s1, c2 = np.cos(t1), np.sin(t1), np.cos(t2)
    c4, s4, c5, s5 = np.cos(t4), np.sin(t4), np.cos(t5), np.sin(t5)
    c23, s23 = np.cos(t2 + t3), np.sin(t2 + t3)
    lx = l4 * c5 * (c1 * s4 + s1 * c4 * c23) + l2 * s1 * c2 + l3 * s1 * c23 - l4 * s1 * s5 * s23
    ly = l4 * c5 * (s1 * s4 - c1 * c4 * c23) - l2 * c1 * c2 - l3 * c1 * c23 + l4 * c1 * s5 * s23
    return lx, ly


def forward_kinematics(q: ArrayLike, link_lengths: LinkLengths) -> np.ndarray:
    """Gripper tip in the arm frame {O}, Eq. (4.3)-(4.5) with (x1, y1) = 0.

    Parameters
    ----------
    q : (N, >=5) joint angles q1..q5, rad.
    link_lengths : (l1, l2, l3, l4), m.

    Returns
    -------
    (N, 3) array [L_x, L_y, z_e], m. Add (x1, y1) -- {O}'s origin in {G} -- to the first two
    columns for the thesis's (x_e, y_e) in {G} when {O} is parallel to {G}.

    Raises
    ------
    InvalidParameter
        ``q`` is not (N, >=5).

    References
    ----------
    S. Ahmad (2013), Eq. (4.3)-(4.5).

    Examples
    --------
    At q = 0 the arm points straight ahead (-y_O) at height l1; with J2 raised by 30 deg and J3
    folded back by as much the forearm stays horizontal, l2 sin(30 deg) higher:

    >>> import numpy as np
    >>> ll = (0.25, 0.35, 0.35, 0.15)
    >>> forward_kinematics(np.zeros((1, 5)), ll).round(4).tolist()
    [[0.0, -0.85, 0.25]]
    >>> q = np.radians([[0.0, 30.0, -30.0, 0.0, 0.0]])
    >>> forward_kinematics(q, ll).round(4).tolist()
    [[0.0, -0.8031, 0.425]]
    """
    q = _joint_angles(q)
    lx, ly = planar_reach(q, link_lengths)
    l1, l2, l3, l4 = (float(v) for v in link_lengths)
    t2, t3, t4, t5 = (q[:, k] for k in range(1, 5))
    c23, s23 = np.cos(t2 + t3), np.sin(t2 + t3)
    ze = l1 + l4 * np.sin(t5) * c23 + l4 * np.cos(t4) * np.cos(t5) * s23 + l2 * np.sin(t2) + l3 * s23
    return np.column_stack([lx, ly, ze])


def approach_axis(q: ArrayLike) -> np.ndarray:
    """Unit approach axis (J5 -> tip) in {O} for q (N, 5): the l4 column of Eq. (4.3)-(4.5)."""
    q = _joint_angles(q)
    t1, t2, t3, t4, t5 = (q[:, k] for k in range(5))
    c1, s1, c4, s4, c5, s5 = np.cos(t1), np.sin(t1), np.cos(t4), np.sin(t4), np.cos(t5), np.sin(t5)
    c23, s23 = np.cos(t2 + t3), np.sin(t2 + t3)
    ax = c5 * (c1 * s4 + s1 * c4 * c23) - s1 * s5 * s23
    ay = c5 * (s1 * s4 - c1 * c4 * c23) + c1 * s5 * s23
    az = s5 * c23 + c4 * c5 * s23
    return np.column_stack([ax, ay, az])


def wrist_direction(q: ArrayLike) -> np.ndarray:
    """Horizontal direction (N,) in {O} of the wrist link J4 -> tip (the l4 terms of Eq. 4.3-4.4), rad."""
    a = approach_axis(q)
    return np.arctan2(a[:, 1], a[:, 0])


def locked_forearm_length(robot: RobotModel, theta2d: float) -> float:
    """Horizontal J1->J4 length with J2, J3 locked at theta2d, -theta2d: l2 cos(theta2d) + l3."""
    _, l2, l3, _ = robot.arm.link_lengths
    return float(l2 * math.cos(theta2d) + l3)


def theta2d_for_height(h: float, robot: RobotModel) -> float:
    """Eq. (4.9): theta2d = asin((h - l1) / l2); raises BadInput when the knob is out of reach (or the
    robot file does not state the arm)."""
    robot.require_arm("theta2d of Eq. (4.9)")
    l1, l2, _, _ = robot.arm.link_lengths
    ratio = (h - l1) / l2
    if abs(ratio) > 1:
        raise BadInput(
            f"knob height {h:.3f} m above the arm base is out of reach for l1={l1}, l2={l2} "
            f"(Eq. 4.9 needs |h - l1| <= l2)"
        )
    return float(math.asin(ratio))


def o_to_base(p_o: ArrayLike, robot: RobotModel) -> np.ndarray:
    """Planar points (..., 2) from {O} to {B}: p_B = mount_xy + (-y_O, x_O)."""
    p_o = np.asarray(p_o, dtype=float)
    mx, my, _ = robot.arm.mount
    return np.stack([mx - p_o[..., 1], my + p_o[..., 0]], axis=-1)


def base_to_o(p_b: ArrayLike, robot: RobotModel) -> np.ndarray:
    """Planar points (..., 2) from {B} to {O} (inverse of ``o_to_base``)."""
    p_b = np.asarray(p_b, dtype=float)
    mx, my, _ = robot.arm.mount
    return np.stack([p_b[..., 1] - my, mx - p_b[..., 0]], axis=-1)


def arm_base_position(pose: ArrayLike, mount: Sequence[float]) -> np.ndarray:
    """J1's axis ({O}'s origin) in {G}, (2,), for a base pose (x, y, yaw) in {G}: base + R(yaw) mount_xy."""
    x, y, yaw = (float(v) for v in np.asarray(pose, dtype=float))
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([x + c * mount[0] - s * mount[1], y + s * mount[0] + c * mount[1]])
