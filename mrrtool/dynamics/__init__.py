"""Rigid-body dynamics of a robot file's kinematic chain, and friction identified under it.

Modules: ``rigid_body`` (the chain as a Pinocchio model: inverse dynamics, joint-torque regressor),
``base_parameters`` (the identifiable combinations of the inertial parameters), ``derivatives``
(q̇, q̈ from a zero-phase filter), ``friction`` (the joint friction models' regressor columns),
``consistency`` (a physically consistent body behind identified parameters), ``identification``
(``identify_dynamics`` and its result ``DynamicsFit``) and ``excitation`` (Fourier-excitation logs
with known friction). Pinocchio is an optional extra: ``pip install 'mrrtool[dynamics]'``.
"""

from .identification import DynamicsFit, JointDynamics, JointValidation, identify_dynamics

__all__ = ["DynamicsFit", "JointDynamics", "JointValidation", "identify_dynamics"]
