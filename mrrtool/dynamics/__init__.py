"""Rigid-body dynamics of a robot file's kinematic chain, and friction identified under it.

Modules: ``rigid_body`` (the chain as a Pinocchio model: inverse dynamics, joint-torque regressor),
``base_parameters`` (the identifiable combinations of the inertial parameters), ``derivatives``
(q̇, q̈ from a zero-phase filter), ``friction`` (the joint friction models' regressor columns),
``consistency`` (a physically consistent body behind identified parameters), ``identification``
(``identify_dynamics`` and its result ``DynamicsFit``) and ``excitation`` (Fourier-excitation logs
with known friction); ``options`` holds the fit's options and names, without numpy. Pinocchio is
an optional extra: ``pip install 'mrrtool[dynamics]'``. The names below are imported on first use
(PEP 562): importing ``options`` (``--help``) does not load the fit.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:
    from .identification import DynamicsFit, JointDynamics, JointValidation, identify_dynamics

__all__ = ["DynamicsFit", "JointDynamics", "JointValidation", "identify_dynamics"]
__getattr__ = lazy_exports(__name__, dict.fromkeys(__all__, ".identification"))
