"""Base path planning for the door task: safe margin, Hermite path, time law, validation.

Thesis sec. 4.5.3, Eq. (4.10)-(4.14), Appendix 1. Frames, door angle and ``side`` are those of
``mrrtool.door`` (door frame {G}: hinge at the origin, closed leaf on the x axis, the door
opening towards +y; base pose (x, y, yaw) of the base centre in {G}).

Modules, in the order the planner uses them: ``geometry`` (the planar opening-phase model,
the grasp triangle hinge-J4-J1), ``constraints`` (reach, joint limits, footprint clearance),
``candidates`` (nonholonomic opening motions and their choice), ``margin`` (the safe margin,
Fig. 4.5), ``trajectory`` (Hermite pieces, time law, samples), ``check`` (validation and
Monte-Carlo), ``planner`` (``plan_path`` and its result ``BasePath``); ``settings`` holds
``PlannerSettings`` and the options, without numpy. The names below are imported on first use
(PEP 562): importing ``settings`` (``--help``) does not load the planner.

Where the thesis is silent (choices made here; docs/design.md, Departures from the thesis):

- the start is the estimated base pose; the door angle there is what the grasp triangle gives
  with J2/J3 locked (``door_state``), which may differ from the angle the estimation phase
  reached (the arm re-extends when J2/J3 go to theta2d/theta3d);
- the grasp is rigid at the yaw the estimation measured (``DoorEstimate.grasp_yaw``);
- the base heading is the path tangent (a differential drive cannot move sideways; reversing
  and stops to reverse -- cusps -- allowed). The thesis's single intermediate knot between a
  start facing the door and the final pose gives no valid path for our default geometry, so
  the path is designed in (door angle, q1, q4) space under the nonholonomic constraint
  (``configuration_candidates``), checked, chosen for robustness, and then represented by the
  thesis's Hermite spline through knots taken from it (split at cusps);
- the door leaf is a segment of width ``door_width`` (default r + 0.06 m) from the hinge; the
  wall is optional (``wall=True``) and is the line y = 0 outside the doorway;
- time law: under the speed, yaw-rate, wheel-speed limits of ``robot.base`` and an acceleration
  limit (default 0.3 m/s^2, ours), at rest at the start, the end and every cusp.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:
    from .geometry import DoorGeometry, door_state
    from .planner import BasePath, plan_from_options, plan_path
    from .settings import OPTIONS, PlannerSettings

_EXPORTS = {"OPTIONS": ".settings", "PlannerSettings": ".settings", "BasePath": ".planner",
            "plan_from_options": ".planner", "plan_path": ".planner", "DoorGeometry": ".geometry",
            "door_state": ".geometry"}
__all__ = ["OPTIONS", "BasePath", "DoorGeometry", "PlannerSettings", "door_state", "plan_from_options", "plan_path"]
__getattr__ = lazy_exports(__name__, _EXPORTS)
