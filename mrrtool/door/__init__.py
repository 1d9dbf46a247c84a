"""The door: its radius, knob height and hinge from a trial opening, and which way it opens.

Modules: ``estimation`` (Eq. (4.6)-(4.9): circle fits of the grasp point's arc, the estimate
``DoorEstimate``), ``pose_fit`` (the pose-aided arc fit and the rigid-grasp check, when the grasp
orientation is known) and ``direction`` (the opening direction from trial pushes, sec. 6.1.1).
"""

from .direction import OpeningDirection, has_direction_trials, opening_direction
from .estimation import DoorEstimate, door_estimate_from_dict, estimate_door, estimate_door_from_poses
from .pose_fit import GraspCheck, PoseAidedFit

__all__ = ["DoorEstimate", "GraspCheck", "OpeningDirection", "PoseAidedFit", "door_estimate_from_dict",
           "estimate_door", "estimate_door_from_poses", "has_direction_trials", "opening_direction"]
