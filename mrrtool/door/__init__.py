"""The door: its radius, knob height and hinge from a trial opening, and which way it opens.

Modules: ``estimation`` (Eq. (4.6)-(4.9): circle fits of the grasp point's arc, the estimate
``DoorEstimate``), ``pose_fit`` (the pose-aided arc fit and the rigid-grasp check, when the grasp
orientation is known), ``direction`` (the opening direction from trial pushes, sec. 6.1.1) and
``options`` (the fits' names and the estimation's options, without numpy). The names below are
imported on first use (PEP 562): importing ``options`` (``--help``) does not load the fits.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:
    from .direction import OpeningDirection, has_direction_trials, opening_direction
    from .estimation import DoorEstimate, door_estimate_from_dict, estimate_door, estimate_door_from_poses
    from .pose_fit import GraspCheck, PoseAidedFit

_EXPORTS = {"OpeningDirection": ".direction", "has_direction_trials": ".direction", "opening_direction": ".direction",
            "DoorEstimate": ".estimation", "door_estimate_from_dict": ".estimation", "estimate_door": ".estimation",
            "estimate_door_from_poses": ".estimation", "GraspCheck": ".pose_fit", "PoseAidedFit": ".pose_fit"}
__all__ = ["DoorEstimate", "GraspCheck", "OpeningDirection", "PoseAidedFit", "door_estimate_from_dict",
           "estimate_door", "estimate_door_from_poses", "has_direction_trials", "opening_direction"]
__getattr__ = lazy_exports(__name__, _EXPORTS)
