"""The door task's options, apart from the task and its plant: building them (``--help``) imports no numpy.

Each option of a run that is a field of :class:`~mrrtool.experiments.door_task.DoorTaskConfig`
is declared here once, with its default; the field reads both from here (``config_field``), so
``field_options(DoorTaskConfig, ...)`` and ``check_fields`` see the same option. ``OPTIONS`` is the
table of ``mrrtool simulate door-task``: the scenarios' shared options (its length is the plan's:
``duration`` is refused) and these.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ..door.options import DIRECTIONS, METHODS
from ..options import Option
from ..sim.options import shared_options

# below this control rate (Hz) the distributed law's J2 lags the switch by tens of degrees (100 Hz:
# the chain stops 3.4 deg short of theta2d, J3 6.6 deg off theta3d; 200 Hz: within 0.4 deg)
MIN_RATE_HZ = 200.0

#: the door and the plan's target (``DoorTaskConfig``'s fields)
DOOR_OPTIONS = (
    Option("radius", 0.84, min=0, max=10, min_open=True, unit="m", help="Door radius, hinge axis to knob, m."),
    Option("knob_height", 0.40, min=-5, max=5, unit="m",
           help="Knob height above the arm base {O}, m (0.95 m above the floor with the 0.55 m mount)."),
    Option("hinge", None, kind="floats", count=3, min=-100, max=100, metavar="X,Y,YAW_DEG",
           help="Hinge position in the base frame at the start and the closed leaf's direction in it.",
           default_text="base square to the door, J1 on the knob's normal"),
    Option("hinge_side", "right", kind="choice", choices=("right", "left"),
           help="Hinge side as seen by the robot facing the door."),
    Option("door_opens", "pull", kind="choice", choices=tuple(DIRECTIONS),
           help="Which way the door opens: pull (towards the robot) or push (away from it; the task then ends after "
                "the estimation)."),
    Option("leaf_inertia", 4.0, min=0, max=1e4, min_open=True, unit="kg m^2", help="Door leaf inertia about the hinge, kg m^2."),
    Option("hinge_friction", 10.0, min=0, max=1e4, unit="N m", help="Hinge friction (the clamp), Coulomb, N m."),
    Option("spring", 0.0, min=0, max=1e4, unit="N m/rad", help="Closing spring, N m/rad."),
    Option("open_angle_deg", 90.0, min=0, max=180, min_open=True, unit="deg", help="Target door angle, deg."),
)
#: what the comparison's cases set (``COMPARISON_CASES``): options of a run, not of its ``DoorTaskConfig``
CASE_OPTIONS = (
    Option("base_error", 0.0, min=0, max=1, unit="m",
           help="Base tracking error odometry does not see, m (lateral, grows along the path)."),
    Option("heading_offset_deg", 0.0, min=-180, max=180, unit="deg",
           help="Error of the base heading the robot believes relative to the door, deg."),
    Option("all_active", False, kind="flag",
           help="Conventional comparison: J1, J4 position-controlled along the nominal plan."),
)
#: how the robot goes about the task (``DoorTaskConfig``'s fields)
ROBOT_OPTIONS = (
    Option("unknown_direction", False, kind="flag",
           help="Find the opening direction first: J2 pushes, then pulls the knob and the direction with the least "
                "force build-up wins (meta direction_trials; estimate-door reports it)."),
    Option("rate_hz", 250.0, min=MIN_RATE_HZ, max=1e4, unit="Hz", flag="rate",
           help="Log rate = the joints' control rate, Hz (at least 200: below, J2 lags the switch)."),
    Option("method", "geometric", kind="choice", choices=METHODS,
           help="Door estimation method the robot uses (mrrtool.door)."),
)
#: the options of ``mrrtool simulate door-task`` (``door_task.door_task_settings``)
OPTIONS = (*shared_options("mobile-mrr", None), *DOOR_OPTIONS, *CASE_OPTIONS, *ROBOT_OPTIONS)

_FIELDS = {o.name: o for o in (*DOOR_OPTIONS, *CASE_OPTIONS, *ROBOT_OPTIONS)}


def config_field(name: str) -> Any:
    """The ``DoorTaskConfig`` field of option ``name``: its default, and the option as the field's
    metadata (``mrrtool.options.field_options``)."""
    opt = _FIELDS[name]
    return dataclasses.field(default=opt.default, metadata={"option": opt})
