"""A serial kinematic chain: joints with their placements, axes, limits and link inertias.

A robot file made from a URDF keeps its arm as a ``KinematicChain`` (``RobotModel.chain``), so
every analysis has the arm's forward kinematics without the URDF file. The convention is the
URDF's: joint i is placed at ``origin`` (a fixed transform, parent link frame -> joint frame at
q = 0) and moves its child link about (revolute, continuous) or along (prismatic) ``axis``, a
unit vector in the joint frame; the child link's frame is the joint frame after that motion.
Fixed joints are folded in: those before a movable joint into its ``origin``, those after the
last one into ``tip_offset``, and the links they carry into the inertial of the link they hang
from (parallel-axis theorem).

Forward kinematics is the product of the joints' transforms (Khalil & Dombre, *Modeling,
identification and control of robots*, 2002, ch. 3):
``T_base_tip(q) = O_1 M_1(q_1) O_2 M_2(q_2) ... O_n M_n(q_n) T_offset`` with ``O_i`` the origin
and ``M_i`` the rotation about (Rodrigues' formula) or translation along axis i.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .errors import InvalidParameter

MOVABLE = ("revolute", "continuous", "prismatic")
AXIS_TOLERANCE = 1e-6  # |axis| may differ from 1 by this much (URDF decimals); it is normalised


def _readonly(array: ArrayLike, shape: tuple[int, ...], name: str) -> np.ndarray:
    """A float copy of ``array`` of the given shape, finite and not writeable."""
    out = np.array(array, dtype=float)
    if out.shape != shape or not np.isfinite(out).all():
        raise InvalidParameter(name, f"expected a finite array of shape {shape}, found shape {out.shape}"
                               + ("" if out.shape != shape else " with non-finite values"))
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Inertial:
    """The mass properties of one link, in the link's own frame (URDF ``<inertial>``).

    Attributes
    ----------
    mass : float
        kg.
    com : tuple of 3 float
        Centre of mass in the link frame, m.
    inertia : tuple of 6 float
        ixx, ixy, ixz, iyy, iyz, izz about the centre of mass, axes of the link frame, kg·m².
    """

    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float, float, float, float] = (0.0,) * 6

    @property
    def matrix(self) -> np.ndarray:
        """The 3x3 inertia tensor about the centre of mass."""
        ixx, ixy, ixz, iyy, iyz, izz = self.inertia
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])

    @classmethod
    def from_matrix(cls, mass: float, com: ArrayLike, matrix: ArrayLike) -> Inertial:
        """The inertial of a mass, centre of mass and 3x3 inertia tensor about it."""
        c, m = np.asarray(com, dtype=float), np.asarray(matrix, dtype=float)
        m = (m + m.T) / 2
        return cls(float(mass), (float(c[0]), float(c[1]), float(c[2])),
                   (float(m[0, 0]), float(m[0, 1]), float(m[0, 2]), float(m[1, 1]), float(m[1, 2]), float(m[2, 2])))

    def moved(self, pose: ArrayLike) -> Inertial:
        """This inertial expressed in another frame; ``pose`` (4x4) maps this frame into that one."""
        pose = np.asarray(pose, dtype=float)
        rotation = pose[:3, :3]
        return Inertial.from_matrix(self.mass, rotation @ np.asarray(self.com) + pose[:3, 3],
                                    rotation @ self.matrix @ rotation.T)

    def __add__(self, other: Inertial) -> Inertial:
        """Two bodies in one frame as one rigid body (parallel-axis theorem)."""
        mass = self.mass + other.mass
        if mass <= 0:
            return Inertial(0.0, (0.0, 0.0, 0.0), tuple(a + b for a, b in zip(self.inertia, other.inertia)))  # type: ignore[arg-type]
        com = (self.mass * np.asarray(self.com) + other.mass * np.asarray(other.com)) / mass
        total = np.zeros((3, 3))
        for part in (self, other):
            d = np.asarray(part.com) - com
            total += part.matrix + part.mass * (d @ d * np.eye(3) - np.outer(d, d))
        return Inertial.from_matrix(mass, com, total)


@dataclass(frozen=True, eq=False)
class ChainJoint:
    """One movable joint of a chain, with the link it moves.

    Attributes
    ----------
    name : str
        The joint's name (the URDF's; the log's joint name).
    kind : str
        "revolute", "continuous" or "prismatic".
    origin : ndarray
        4x4 transform parent link frame -> joint frame at q = 0 (fixed joints before it folded in).
    axis : tuple of 3 float
        Unit axis of the motion in the joint frame.
    lower, upper : float or None
        Position limits (rad or m); None where the URDF gives none (continuous joints).
    velocity, effort : float or None
        The URDF's velocity (rad/s or m/s) and effort (N·m or N) limits; None where absent.
    child : str
        The name of the link this joint moves.
    inertial : Inertial
        The child link's inertial in its frame, with every link fixed to it folded in.
    """

    name: str
    kind: str
    origin: np.ndarray
    axis: tuple[float, float, float]
    lower: float | None = None
    upper: float | None = None
    velocity: float | None = None
    effort: float | None = None
    child: str = ""
    inertial: Inertial = Inertial()

    def __post_init__(self) -> None:
        if self.kind not in MOVABLE:
            raise InvalidParameter("kind", f"joint {self.name!r}: expected one of {', '.join(MOVABLE)}, "
                                   f"found {self.kind!r}")
        object.__setattr__(self, "origin", _readonly(self.origin, (4, 4), "origin"))
        axis = _readonly(self.axis, (3,), "axis")
        norm = float(np.linalg.norm(axis))
        if abs(norm - 1) > AXIS_TOLERANCE:
            raise InvalidParameter("axis", f"joint {self.name!r}: expected a unit vector, found {tuple(axis)} "
                                   f"(length {norm:.6g})")
        object.__setattr__(self, "axis", tuple(float(a) for a in axis / norm))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ChainJoint):
            return NotImplemented
        return all(np.array_equal(getattr(self, f), getattr(other, f)) if f == "origin"
                   else getattr(self, f) == getattr(other, f) for f in self.__dataclass_fields__)

    __hash__ = None  # type: ignore[assignment]

    def motion(self, q: np.ndarray) -> np.ndarray:
        """The joint's motion: (N, 4, 4) transforms joint frame -> child link frame for q of shape (N,)."""
        out = np.zeros((len(q), 4, 4))
        out[:, 3, 3] = 1
        axis = np.asarray(self.axis)
        if self.kind == "prismatic":
            out[:, :3, :3] = np.eye(3)
            out[:, :3, 3] = q[:, None] * axis
            return out
        skew = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        # Rodrigues: R = I + sin q K + (1 - cos q) K²
        out[:, :3, :3] = (np.eye(3) + np.sin(q)[:, None, None] * skew
                          + (1 - np.cos(q))[:, None, None] * (skew @ skew))
        return out


@dataclass(frozen=True, eq=False)
class KinematicChain:
    """A serial chain of movable joints from a base link to a tip link.

    Attributes
    ----------
    base : str
        The base link's name: poses are in its frame.
    tip : str
        The tip link's name (the grasp or tool frame).
    joints : tuple of ChainJoint
        The movable joints from base to tip, in order.
    tip_offset : ndarray
        4x4 transform last joint's child link frame -> tip link frame (fixed joints after it).
    urdf_sha256 : str or None
        The SHA-256 of the URDF file the chain came from.
    """

    base: str
    tip: str
    joints: tuple[ChainJoint, ...]
    tip_offset: np.ndarray
    urdf_sha256: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "joints", tuple(self.joints))
        if not self.joints:
            raise InvalidParameter("joints", f"the chain {self.base} -> {self.tip} has no movable joint")
        names = [j.name for j in self.joints]
        if len(set(names)) != len(names):
            raise InvalidParameter("joints", f"joint names repeat in the chain: {names}")
        object.__setattr__(self, "tip_offset", _readonly(self.tip_offset, (4, 4), "tip_offset"))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, KinematicChain):
            return NotImplemented
        return (self.base, self.tip, self.joints, self.urdf_sha256) == (
            other.base, other.tip, other.joints, other.urdf_sha256) and np.array_equal(self.tip_offset, other.tip_offset)

    __hash__ = None  # type: ignore[assignment]

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The movable joints' names, base to tip."""
        return tuple(j.name for j in self.joints)

    @property
    def n_joints(self) -> int:
        """The number of movable joints."""
        return len(self.joints)

    def _positions(self, q: ArrayLike) -> tuple[np.ndarray, bool]:
        """The positions ``q`` as (N, n) floats, and whether one configuration was given."""
        arr = np.asarray(q, dtype=float)
        single = arr.ndim == 1
        arr = np.atleast_2d(arr)
        if arr.ndim != 2 or arr.shape[1] != self.n_joints:
            raise InvalidParameter("q", f"expected shape ({self.n_joints},) or (N, {self.n_joints}) for the joints "
                                   f"{', '.join(self.joint_names)}; found shape {np.shape(q)}")
        return arr, single

    def joint_frames(self, q: ArrayLike) -> np.ndarray:
        """Base -> child link frame of each joint (its frame after its motion).

        Parameters
        ----------
        q : array_like, shape (n,) or (N, n)
            Joint positions, rad or m, in chain order.

        Returns
        -------
        ndarray, shape (n, 4, 4) or (N, n, 4, 4)
            Frame i's origin lies on joint i's axis, and its rotation maps ``axis`` of joint i
            to the axis in the base frame (a joint's motion leaves its own axis unchanged).
        """
        arr, single = self._positions(q)
        frames = np.empty((len(arr), self.n_joints, 4, 4))
        pose = np.broadcast_to(np.eye(4), (len(arr), 4, 4))
        for i, joint in enumerate(self.joints):
            pose = pose @ joint.origin @ joint.motion(arr[:, i])
            frames[:, i] = pose
        return frames[0] if single else frames

    def forward(self, q: ArrayLike) -> np.ndarray:
        """Forward kinematics: base -> tip transform(s).

        Parameters
        ----------
        q : array_like, shape (n,) or (N, n)
            Joint positions, rad or m, in chain order.

        Returns
        -------
        ndarray, shape (4, 4) or (N, 4, 4)
        """
        frames = self.joint_frames(q)
        return frames[..., -1, :, :] @ self.tip_offset

    def axes(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Each joint's axis direction and a point on it, in the base frame.

        Returns
        -------
        directions, points : ndarray, shape (n, 3) or (N, n, 3)
        """
        frames = self.joint_frames(q)
        axes = np.array([j.axis for j in self.joints])
        directions = np.einsum("...ij,...j->...i", frames[..., :3, :3], axes)
        return directions, frames[..., :3, 3]

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        """The tip's geometric Jacobian in the base frame (rows: linear then angular velocity).

        Returns
        -------
        ndarray, shape (6, n) or (N, 6, n)
        """
        directions, points = self.axes(q)
        tip = self.forward(q)[..., None, :3, 3]
        revolute = np.array([j.kind != "prismatic" for j in self.joints])[:, None]
        linear = np.where(revolute, np.cross(directions, tip - points), directions)
        angular = np.where(revolute, directions, 0.0)
        return np.swapaxes(np.concatenate([linear, angular], axis=-1), -1, -2)


def pose(xyz: Sequence[float] = (0.0, 0.0, 0.0), rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """The 4x4 transform of a URDF ``<origin xyz rpy>``: R = Rz(yaw) Ry(pitch) Rx(roll), then xyz."""
    roll, pitch, yaw = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    out = np.eye(4)
    out[:3, :3] = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                   [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                   [-sp, cp * sr, cp * cr]]
    out[:3, 3] = [float(v) for v in xyz]
    return out


def rpy_of(rotation: Any) -> tuple[float, float, float]:
    """Roll, pitch, yaw of a rotation matrix (the inverse of ``pose``'s rotation)."""
    r = np.asarray(rotation, dtype=float)
    pitch = float(np.arctan2(-r[2, 0], np.hypot(r[0, 0], r[1, 0])))
    if np.hypot(r[0, 0], r[1, 0]) < 1e-12:  # gimbal lock: yaw and roll share one axis; put it all in roll
        return float(np.arctan2(-r[1, 2], r[1, 1])), pitch, 0.0
    return float(np.arctan2(r[2, 1], r[2, 2])), pitch, float(np.arctan2(r[1, 0], r[0, 0]))
