"""The planner's settings and the options of ``plan_path``, apart from the planner.

:class:`PlannerSettings` (the safe margin's grid, Fig. 4.5; the time law; the Monte-Carlo check)
declares each option once on its fields; ``OPTIONS`` is the table of ``mrrtool plan-path`` and
``mrrtool.plan_path``. This module imports no numpy: building the options (``--help``) does not
load the planner (``planner``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..options import Option, check_fields, field_options, option
from ..validate import SEED_MAX, check_finite


@dataclass(frozen=True)
class PlannerSettings:
    """The options of :func:`plan_path` (SI units but angles in degrees where named ``_deg``).

    Attributes
    ----------
    open_angle_deg : float
        Target door angle, degrees.
    start_pose : tuple of 3 float or None
        Base pose (x, y, yaw) in the door frame {G} to start from, m, m, rad; None: the
        estimate's ``base_pose``.
    resolution_deg : float
        Safe-margin grid: door-angle step, degrees.
    resolution_m : float
        Safe-margin grid: base-position step, m.
    door_width : float or None
        Leaf width, m; None: the door radius + 0.06 m.
    wall : bool
        Also keep the base off the wall plane (y = 0) beside the doorway.
    accel_limit : float
        Base acceleration limit of the time law, m/s² (ours; not in the thesis).
    dt : float
        Sample period of the planned path, s.
    knot_spacing : float
        Distance between Hermite knots along the path, m.
    mc_errors : tuple of float
        Base tracking-error amplitudes of the Monte-Carlo check, m.
    mc_runs : int
        Monte-Carlo runs per amplitude (0: no check; the plan does not depend on it).
    seed : int
        Seed of the Monte-Carlo errors (the ``REPORT`` stream, never the choice's runs).
    open_angle : float
        ``open_angle_deg`` in rad (property).

    Raises
    ------
    InvalidParameter
        A setting that is not finite or out of its range.
    """

    open_angle_deg: float = field(default=90.0, metadata=option(min=0, max=180, min_open=True, unit="deg",
                                                                 flag="open-angle", metavar="DEG",
                                                                 help="Target door angle, degrees."))
    start_pose: tuple[float, float, float] | None = None
    resolution_deg: float = field(default=1.0, metadata=option(min=0.05, max=90, unit="deg",
                                                                help="Safe-margin door-angle step, deg."))
    resolution_m: float = field(default=0.01, metadata=option(min=0.002, max=1, unit="m",
                                                               help="Safe-margin base-position step, m."))
    door_width: float | None = field(default=None, metadata=option(min=0, max=10, min_open=True, unit="m",
                                                                    help="Leaf width, m.", default_text="radius + 0.06"))
    wall: bool = field(default=False, metadata=option(kind="flag",
                                                      help="Also keep the base off the wall plane beside the doorway."))
    accel_limit: float = field(default=0.3, metadata=option(min=0, max=100, min_open=True, unit="m/s^2",
                                                             help="Base acceleration limit, m/s^2."))
    dt: float = field(default=0.02, metadata=option(min=1e-3, max=10, unit="s", help="Output sample period, s."))
    knot_spacing: float = 0.15
    mc_errors: tuple[float, ...] = field(default=(0.02, 0.10), metadata=option(
        min=0, max=10, multiple=True, unit="m", flag="mc-error",
        help="Base tracking-error amplitude for the Monte-Carlo check, m (repeatable)."))
    mc_runs: int = field(default=200, metadata=option(
        kind="int", min=0, max=100_000,
        help="Monte-Carlo runs per error level (a check only: the plan is the same with any number of runs, "
             "error levels and seed; 0 skips it)."))
    seed: int = field(default=0, metadata=option(kind="int", min=0, max=SEED_MAX,
                                                  help="Seed of the Monte-Carlo check (its runs are never those "
                                                       "the plan was chosen on, whatever the seed)."))

    def __post_init__(self) -> None:
        check_fields(self)
        check_finite("knot_spacing", self.knot_spacing, min=0, max=100, min_open=True)

    @property
    def open_angle(self) -> float:
        """Target door angle, rad."""
        return math.radians(self.open_angle_deg)


#: the options of ``mrrtool plan-path`` and ``mrrtool.plan_path`` (``start_pose``'s yaw in degrees)
OPTIONS = (
    *field_options(PlannerSettings, ("open_angle_deg",)),
    Option("start_pose", None, kind="floats", count=3, min=-100, max=100, metavar="X,Y,YAW_DEG",
           help="Base start pose in the door frame (m, m, deg).", default_text="the estimate's"),
    *field_options(PlannerSettings, ("resolution_deg", "resolution_m", "door_width", "wall", "accel_limit", "dt",
                                     "mc_errors", "mc_runs", "seed")),
)
