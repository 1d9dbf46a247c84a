"""The rigid-body model of a kinematic chain (Pinocchio), its inverse dynamics and torque regressor.

The model is built from :class:`~mrrtool.chain.KinematicChain` alone (no URDF file): one joint
per chain joint, placed at its ``origin`` in the parent joint's frame, moving about or along its
``axis``, carrying its link's ``inertial``. The base is fixed, gravity is 9.81 m/s² along −z of the
chain's base frame. Continuous joints are modelled as revolute joints without limits (one
coordinate, the angle), so q, q̇, q̈ are the log's columns in chain order.

Inverse dynamics (Khalil & Dombre 2002, ch. 9; recursive Newton–Euler) and its linearity in the
inertial parameters::

    τ = M(q) q̈ + C(q, q̇) q̇ + g(q) = Y(q, q̇, q̈) π

with π the 10 standard parameters of each link (Pinocchio's order: m, m·c_x, m·c_y, m·c_z,
I_xx, I_xy, I_yy, I_xz, I_yz, I_zz, the inertia about the joint frame's origin).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..chain import KinematicChain
from ..errors import BadInput, UsageError

GRAVITY = 9.81  # m/s², along −z of the chain's base frame
#: the standard inertial parameters of one link, in the regressor's column order
LINK_PARAMETERS = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def pinocchio(what: str) -> Any:
    """The ``pinocchio`` module; a one-line UsageError naming the extra when it is not installed."""
    try:
        import pinocchio as pin
    except ImportError:
        raise UsageError(f"{what} needs Pinocchio: pip install 'mrrtool[dynamics]'") from None
    return pin


def _joint_model(pin: Any, kind: str, axis: np.ndarray) -> Any:
    if kind == "prismatic":
        return pin.JointModelPrismaticUnaligned(axis)
    return pin.JointModelRevoluteUnaligned(axis)


@dataclass(frozen=True, eq=False)
class RigidBody:
    """A chain's rigid-body model: inverse dynamics and the joint-torque regressor.

    Attributes
    ----------
    chain : KinematicChain
        The chain it was built from.
    model : pinocchio.Model
        The Pinocchio model (one joint per chain joint).
    """

    chain: KinematicChain
    model: Any

    @classmethod
    def of(cls, chain: KinematicChain, what: str = "rigid-body dynamics") -> RigidBody:
        """The rigid-body model of ``chain`` (``what`` names the caller in the missing-extra error).

        Raises
        ------
        UsageError
            Pinocchio is not installed.
        BadInput
            A link's inertia tensor is not positive semi-definite (named).
        """
        pin = pinocchio(what)
        model = pin.Model()
        model.name = f"{chain.base}->{chain.tip}"
        model.gravity = pin.Motion(np.array([0.0, 0.0, -GRAVITY, 0.0, 0.0, 0.0]))
        parent = 0
        for joint in chain.joints:
            placement = pin.SE3(np.array(joint.origin[:3, :3]), np.array(joint.origin[:3, 3]))
            parent = model.addJoint(parent, _joint_model(pin, joint.kind, np.array(joint.axis)), placement, joint.name)
            inertial = joint.inertial
            try:
                model.appendBodyToJoint(parent, pin.Inertia(inertial.mass, np.array(inertial.com), inertial.matrix),
                                        pin.SE3.Identity())
            except RuntimeError as err:  # Pinocchio refuses an inertia tensor that is not positive semi-definite
                raise BadInput(f"chain: link {joint.child or joint.name}'s inertia {inertial.inertia} (kg m^2, about "
                               f"its centre of mass) is not a rigid body's: {err}") from None
        return cls(chain, model)

    @property
    def n_joints(self) -> int:
        """The number of joints."""
        return self.chain.n_joints

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The standard parameters' names, ``LINK:PARAMETER`` (link = the joint's child link)."""
        return tuple(f"{j.child or j.name}:{p}" for j in self.chain.joints for p in LINK_PARAMETERS)

    def parameters(self) -> np.ndarray:
        """The standard parameters π of the chain's inertials (10 per link), shape (10 n,)."""
        return np.concatenate([self.model.inertias[i].toDynamicParameters() for i in range(1, self.n_joints + 1)])

    def _samples(self, *arrays: np.ndarray) -> list[np.ndarray]:
        out = [np.atleast_2d(np.asarray(a, dtype=float)) for a in arrays]
        for a in out:
            if a.shape[1] != self.n_joints or a.shape != out[0].shape:
                raise ValueError(f"expected (N, {self.n_joints}) arrays, found {[b.shape for b in out]}")
        return out

    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """τ = RNEA(q, q̇, q̈) of the chain's own inertials, shape (N, n)."""
        pin = pinocchio("rigid-body dynamics")
        q, dq, ddq = self._samples(q, dq, ddq)
        data = self.model.createData()
        return np.array([pin.rnea(self.model, data, a, b, c) for a, b, c in zip(q, dq, ddq)])

    def regressor(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """The joint-torque regressor Y(q, q̇, q̈), shape (N, n, 10 n): τ_k = Y_k π."""
        pin = pinocchio("rigid-body dynamics")
        q, dq, ddq = self._samples(q, dq, ddq)
        data = self.model.createData()
        return np.array([pin.computeJointTorqueRegressor(self.model, data, a, b, c).copy()
                         for a, b, c in zip(q, dq, ddq)])
