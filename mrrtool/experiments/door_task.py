"""The door task end to end: thesis sec. 4.5 in simulation, estimated and planned by the tool itself.

The simulator (``mrrtool.sim.door_plant``, ``mrrtool.sim.door_signals``) plays the robot and the
door; the robot uses the tool's own ``mrrtool.door.estimate_door`` and
``mrrtool.planning.plan_path``. Phases (thesis sec. 4.5.1 steps 1-6; all on one ``rate_hz``
time base, ``meta["phases"]`` gives each span):

Every joint runs the thesis's working-mode controllers on its own sensors, closed loop, at the
log's samples (``door_plant``: ``control.controller_step``, Eq. (3.7), (3.11)-(3.35)); the log's
meta ``controller`` records their settings, so ``replay.replay_open_loop`` reproduces every
command.

0. ``direction_trials`` (with ``unknown_direction``; sec. 6.1.1) -- after unlatching, J2 pushes,
   then pulls the knob; ``door.opening_direction`` reads the force build-up off the wrist
   sensor, and the robot opens the door the way it found (without the trials it is told).
1. ``estimation`` (steps 1-2, sec. 4.5.2) -- base still, grasp closed, J2 in torque mode (its
   gravity load plus a small push in the opening direction, ``_push_settings``: released by the
   door angle the arm's encoders show), J1, J3, J4, J5 passive; the door's motion follows from
   the closed chain's dynamics (``door_plant.chain_kernel``): it opens about
   ``estimation_angle_deg`` (default 12) within ``estimation_time`` (3 s) after 0.1 s at rest.
   The robot then estimates the door from its sensed joint angles. A push door
   (``door_opens``) ends here (``PushDoorRefused``): the thesis's method pulls doors open
   (sec. 6.1.2).
2. ``switch`` (steps 4-5) -- J2 active, driven back to the *estimated* theta2d (Eq. 4.9) while
   J1, J3, J4, J5 are passive (2 s; J3 turns active with the opening, see ``_switch``).
   With the base still the chain runs backwards: the door returns to the angle
   the start pose holds with J2/J3 locked (``planning.door_state``).
3. ``opening`` (steps 3 and 6, sec. 4.5.3, 4.6) -- ``plan_path`` on the estimate; the base drives
   the path (velocity-controlled differential drive, kinematic) and the door is pulled open
   through the passive J1, J4, J5 (multi-mode) while J2/J3 hold the posture the switch reached,
   within its error of theta2d/theta3d (the distributed law; ``_opening``)
   or, with ``all_active``, through J1, J4 active along the plan's nominal
   q1, q4 (the conventional comparison, thesis Fig. 4.3). ``settle`` s at rest close it.

The hinge side is given to the planner (the direction trials report what they find), and the
grasp is firm but compliant in the opening (a stiff spring-damper: the thesis assumes a firm
grasp and observed minor relative motion, sec. 6.1.2). With ``compliant_estimation`` the
pre-opening phases run through that same grasp too (``door_plant.grasp_kernel``, base still)
and the opening carries on from the grasp the switch left; off by default, because the arm's
encoders then see the knob's arc distorted by the grasp's deflection and the estimate is ~5 cm
off (docs/design.md, "Chapter 4 numbers").

Base errors (where the thesis is silent; ours):

- ``heading_offset_deg``: the robot's belief of its heading relative to the door is off by this
  angle (the thesis's estimator assumes the base square to the door; here the estimate's door
  frame is turned about the hinge). The plan is made in that belief and executed faithfully, so
  the true path is the plan turned about the hinge.
- ``base_error`` (m): a tracking error odometry does not see (wheel slip): the true path is the
  believed one offset sideways by e(u) = ±base_error (1 - cos(pi u))/2, u = path progress (sign
  from the seed), with the heading kept along the true path's tangent (a differential drive
  cannot slip sideways *and* keep its heading).
- The log's ``base`` is the odometry: the believed pose (in the believed door frame), plus noise.

Other choices (ours): the plan gets the estimate with ``door_angle_end`` replaced by the angle
the robot reads off its arm after the switch (``planning.door_state`` of the start pose), not
the estimation's last angle (the door swung back, see phase 2). The base opens the door slowly
(0.1 m/s, 0.15 rad/s, 0.02 m/s^2; ``DoorTaskConfig`` says why).

Truth: series ``door_angle``, ``base_true_x/y/yaw`` (in the true door frame {G});
scalars ``radius``, ``knob_height`` (above {O}), ``hinge`` = hinge position in {B} at the start
(comparable with the estimate's ``hinge_in_base_m``), ``hinge_side``, ``base_start`` (true pose
in {G}), ``estimate`` (what the robot used), ``success`` and the run's figures (``summary``).
Sensors: ``mrrtool.sim.door_plant.read_sensors`` (joints), ``mrrtool.sim.door_signals`` (wrist,
odometry). The summary's peak forces and torques are taken from the sensor model before noise.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

from ..control import Gains, PassiveParams, controller_arrays, new_state
from ..door.direction import OpeningDirection, opening_direction
from ..door.estimation import DoorEstimate, estimate_door
from ..door.options import DIRECTIONS
from ..errors import BadInput, InvalidParameter
from ..kinematics import arm_base_position, theta2d_for_height
from ..log import MODE_ACTIVE, MODE_PASSIVE, MODE_TORQUE, JointLog
from ..options import check_fields
from ..planning import BasePath, DoorGeometry, door_state, plan_path
from ..robot import RobotModel, load_robot
from ..sim import door_plant as dp
from ..sim import door_signals as ds
from ..sim.scenarios import _controller_meta
from ..validate import check_finite, check_seed
from .door_task_options import CASE_OPTIONS, config_field
from .door_task_options import OPTIONS as OPTIONS  # declared apart from the task: no numpy at --help

# success: door opened to at least target - this (a 10 cm base error at ~1 m from the hinge moves the
# final angle by ~5 deg), every joint inside its limits, grasp deflection below 2 cm
DOOR_TOLERANCE_DEG = 5.0
# pre-opening timing, s (ours): at rest before the trial opening (short: a still encoder repeats
# its quantisation error), held after it, and the switch of J2/J3 to theta2d/theta3d
T_REST, T_HOLD, T_SWITCH = 0.1, 0.05, 2.0
# J2's q_d moves (min-jerk) from theta2d to where the switch left J2 in this time at the opening's
# start, s (ours; ``_opening``)
T_HOLD_POSTURE = 0.5
# with ``compliant_estimation`` the trial opening's push is also held while J2 turns faster than this x
# the yaw's rate limit (ours: the wrist's yaw lags the door while J4, J5 stick or slide in the grasp)
PUSH_JOINT_SPEED = 2.0
PUSH_RATE = 40.0  # J2's push during the trial opening (ours): ramp rate of its link torque, N m/s
# what the pushes are released by (door_plant.chain_kernel's push "measure"): the trials by J2's
# own encoder, the trial opening by the door angle the arm's encoders show (the wrist's yaw)
BY_JOINT, BY_WRIST_YAW = 0.0, 1.0
NO_PUSH = np.array([-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # the kernel's push setting of a phase without one
# trial pushes for the opening direction (sec. 6.1.1; ours): the candidates in order, each trial's
# length (s), J2's travel that counts as "the door yields" (rad, ~0.3 deg of door), the speed
# below which J2 keeps ramping (rad/s, above its velocity estimate's noise) and its torque limit
# (N m on the link, about twice what the default door's chain needs to break away)
DIRECTION_TRIALS = ("push", "pull")
TRIAL_TIME, TRIAL_TRAVEL, TRIAL_SPEED, TRIAL_TORQUE = 1.5, 0.01, 0.02, 40.0
# the grasp chain is solved to this x the trial opening, per opening direction (ours): room for the
# door coasting on after the push (0.4 deg measured); a push door's is shorter, the folded arm must
# reach it from a start where J5 can still level the wrist (nominal_start)
CHAIN_SPAN = {"pull": 1.5, "push": 1.25}
SENSOR_SEED_OFFSET = 7919  # the joints' sensors read with their own generator
WRIST_SEED_OFFSET = 104729  # and the wrist force sensor in the direction trials (``_found_direction``)


@dataclass(frozen=True)
class DoorTaskConfig:
    """Everything a door-task run depends on besides the robot (SI units, degrees where named).

    Attributes
    ----------
    radius, knob_height : the door, m (knob height above {O}; + mount height above the floor).
    hinge : (x, y, yaw_deg) or None
        The hinge position in the base frame {B} at the start and the direction of the closed
        leaf (x_G) in {B}; None: base square to the door with J1 on the knob's normal
        (``nominal_start``).
    hinge_side : "right" or "left" as seen by the robot facing the door.
    door_opens : "pull" (towards the robot) or "push" (away from it): where the frame stop is
        (``door_plant.DoorModel.opens``). The robot is told it unless ``unknown_direction``; a
        push door is opened only for the estimation (the thesis's method pulls doors open, sec.
        6.1.2): the run ends there, refused (``DoorTaskRun.refused``).
    leaf_inertia (kg m^2), hinge_friction (the clamp, N m), spring (N m/rad) : the door.
    open_angle_deg : target angle of the plan.
    estimation_angle_deg, estimation_time : the trial opening, deg over s.
    method : the circle fit the robot's ``estimate_door`` uses.
    settle : s at rest after the path.
    all_active : J1, J4 position-controlled along the plan (conventional comparison).
    base_error (m), heading_offset_deg : base errors (module docstring).
    base_speed, base_yaw_rate : the base's limits while opening (m/s, rad/s; ours, capped by the
        robot's): the passive joints' viscous friction (gamma B, 10 N m s/rad at the DAUJ) adds
        to their threshold in proportion to how fast the base makes them turn, so the door is
        opened slowly, as in the thesis (its wrist torque stayed within 0.3 N m of the threshold).
    base_accel : the plan's acceleration limit, m/s^2 (ours). The plan's yaw acceleration is
        curvature x this; near a cusp (the base stops and reverses while turning) 0.3 m/s^2 gives
        ~4 rad/s^2 (0.02: ~0.25), whose inertial torque on the arm (~2 kg m^2 about J1) alone
        reaches J1's passive threshold and kicks the wrist.
    unknown_direction : trial pushes find the opening direction first (sec. 6.1.1,
        ``mrrtool.door.direction``; the log's meta ``direction_trials``) and the robot opens the
        door the way it found; without them it is told ``door_opens``.
    noise : "none" | "realistic" (``mrrtool.sim.door_signals``). seed : random generator seed.
    rate_hz : log rate = the joints' control rate (the controllers run once per logged sample, so
        a replay reproduces them), at least ``door_task_options.MIN_RATE_HZ``; the physics runs at ``dt`` (s).
    grasp : the grasp's spring-damper.
    compliant_estimation : run the pre-opening phases (direction trials, trial opening, switch)
        with the opening's compliant grasp (``door_plant.grasp_kernel``, the base still) instead of
        the rigid closed chain (``door_plant.chain_kernel``). Off by default: at the default grasp
        the estimate it gives is off by ~5 cm (docs/design.md, "Chapter 4 numbers").
    gains : the distributed controller's gains (``control.Gains``; ``load_term`` on: J2/J3 carry
        the arm's weight, see ``Gains``).

    Raises
    ------
    InvalidParameter
        A value out of its range (checked on construction).
    """

    radius: float = config_field("radius")
    knob_height: float = config_field("knob_height")
    hinge: tuple[float, float, float] | None = config_field("hinge")
    hinge_side: str = config_field("hinge_side")
    door_opens: str = config_field("door_opens")
    leaf_inertia: float = config_field("leaf_inertia")
    hinge_friction: float = config_field("hinge_friction")
    spring: float = config_field("spring")
    open_angle_deg: float = config_field("open_angle_deg")
    estimation_angle_deg: float = 12.0
    estimation_time: float = 3.0
    method: str = config_field("method")
    settle: float = 1.0
    all_active: bool = config_field("all_active")
    base_error: float = config_field("base_error")
    heading_offset_deg: float = config_field("heading_offset_deg")
    base_speed: float = 0.1
    base_yaw_rate: float = 0.15
    base_accel: float = 0.02
    unknown_direction: bool = config_field("unknown_direction")
    noise: str = "realistic"
    seed: int = 0
    rate_hz: float = config_field("rate_hz")
    dt: float = 1e-3
    grasp: dp.GraspModel = dp.GraspModel()
    gains: Gains = Gains(load_term=True)
    compliant_estimation: bool = False

    def __post_init__(self) -> None:
        if self.noise not in ("none", "realistic"):
            raise InvalidParameter("noise", f"{self.noise!r}: expected none or realistic")
        check_fields(self)
        for name, lo, hi in (("dt", 0, 0.1), ("estimation_time", 0, 3600), ("base_speed", 0, 10),
                             ("base_yaw_rate", 0, 10), ("base_accel", 0, 100)):
            check_finite(name, getattr(self, name), min=lo, max=hi, min_open=True)
        check_finite("settle", self.settle, min=0, max=3600)
        check_seed("seed", self.seed)
        if not 0 < self.estimation_angle_deg < self.open_angle_deg:
            raise InvalidParameter(
                "estimation_angle_deg", f"the trial opening of {self.estimation_angle_deg} deg must be > 0 and "
                f"below the target opening of {self.open_angle_deg} deg")

    @property
    def side(self) -> int:
        """+1 hinge on the robot's right (door opens ccw), -1 on its left."""
        return 1 if self.hinge_side == "right" else -1

    @property
    def noisy(self) -> bool:
        return self.noise == "realistic"

    @property
    def estimation_angle(self) -> float:
        """The trial opening, rad."""
        return math.radians(self.estimation_angle_deg)

    def door(self) -> dp.DoorModel:
        """The simulated door (thesis Fig. 4.8's door simulator)."""
        return dp.DoorModel(radius=self.radius, knob_height=self.knob_height, side=self.side, opens=self.door_opens,
                            leaf_inertia=self.leaf_inertia, hinge_friction=self.hinge_friction, spring=self.spring)


@dataclass(frozen=True, eq=False)
class DoorTaskRun:
    """One simulated door task: the log plus what the robot used and the run's figures."""

    log: JointLog
    estimate: DoorEstimate
    path: BasePath
    summary: dict = field(default_factory=dict)


class PushDoorRefused(BadInput):
    """The door opens by pushing and the thesis's method pulls doors open (sec. 6.1.2): the task
    ends after the estimation opening, which the robot pushed.

    Attributes
    ----------
    log : JointLog
        The phases run: the direction trials (when run) and the estimation opening, with the
        truth and the meta of a full run's log (no switch or opening phase).
    estimate : DoorEstimate
        The robot's estimate from the estimation opening.
    """

    def __init__(self, message: str, log: JointLog, estimate: DoorEstimate):
        super().__init__(message)
        self.log = log
        self.estimate = estimate


# ------------------------------------------------------------------------------------------
# geometry of the set-up


def _robot(robot: str | RobotModel) -> RobotModel:
    model = robot if isinstance(robot, RobotModel) else load_robot(robot, default="mobile-mrr")
    if model.n_joints < 5:
        raise BadInput(f"door task: robot {model.name} has {model.n_joints} joints; the door robot needs J1..J5")
    model.require_values("the door-task simulation")
    return model


def nominal_start(robot: RobotModel, door: dp.DoorModel, standoff: float = 0.01, push_reach: float = 0.0) -> np.ndarray:
    """Base pose in {G} facing the door squarely, J1 on the knob's normal.

    A pull door: J1 at L + l4 + standoff from the knob, L from the true knob height (Eq. 4.9).
    The standoff (1 cm, at most half the arm's stretch beyond L) leaves the door slightly ajar
    after the switch (a closer base would have to push the door into its frame).
    A push door (``door.opens``; ours): the knob moves away as the door opens, so J1 stands
    where the arm, folded at the start, reaches the wrist (J4) ``standoff`` short of its
    stretch when the door has been pushed ``push_reach`` rad open.
    """
    l1, l2, l3, l4 = robot.arm.link_lengths
    t2 = theta2d_for_height(door.knob_height, robot)
    L = l2 * math.cos(t2) + l3
    reach = math.sqrt(max((l2 + l3) ** 2 - (door.knob_height - l1) ** 2, 0.0))
    standoff = min(standoff, 0.5 * (reach - L))
    if door.opens == "push":
        phi = -abs(push_reach)
        wrist = door.knob(phi) + l4 * door.normal(phi) - np.array([door.side * door.radius, l4])
        j1 = np.array([door.side * door.radius, l4 + wrist[1] + math.sqrt((reach - standoff) ** 2 - wrist[0] ** 2)])
    else:
        j1 = np.array([door.side * door.radius, l4 + L + standoff])
    yaw = -math.pi / 2
    mx, my = robot.arm.mount[:2]
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([j1[0] - (c * mx - s * my), j1[1] - (s * mx + c * my), yaw])


def hinge_in_base(pose: np.ndarray | Sequence[float]) -> np.ndarray:
    """The hinge (origin of {G}) in {B} for a base pose (x, y, yaw) in {G}."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * (-x) + s * (-y), -s * (-x) + c * (-y)])


def pose_from_hinge(hinge: Sequence[float]) -> np.ndarray:
    """Base pose in {G} from the hinge pose in {B}: (x, y) m and the closed leaf's direction (deg)."""
    hx, hy, yaw_deg = (float(v) for v in hinge)
    yaw_g = math.radians(yaw_deg)  # x_G in {B}
    yaw = -yaw_g
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([-(c * hx - s * hy), -(s * hx + c * hy), yaw])


def _check_start(start: np.ndarray, model: RobotModel, door: dp.DoorModel) -> None:
    """The grasp chain needs |J4 - J1| (J4 = knob + l4 n, door closed) between the locked-arm
    length L (Eq. 4.9; else J2/J3 could not reach theta2d without pushing the door into its
    frame; a push door is not driven back to theta2d: 0) and the stretched arm's horizontal reach
    at the knob's height."""
    l1, l2, l3, l4 = model.arm.link_lengths
    if abs(door.knob_height - l1) > l2 + l3:
        raise BadInput(f"door task: knob {door.knob_height} m above the arm base is out of reach (l1={l1}, l2+l3={l2 + l3})")
    t2 = math.asin(max(-1.0, min(1.0, (door.knob_height - l1) / l2)))
    lo = l2 * math.cos(t2) + l3 if door.opens == "pull" else 0.0
    hi = math.sqrt((l2 + l3) ** 2 - (door.knob_height - l1) ** 2)
    j4 = door.knob(0.0) + l4 * door.normal(0.0)
    d = float(np.hypot(*(j4 - arm_base_position(start, model.arm.mount))))
    if not lo <= d <= hi:
        raise BadInput(
            f"door task: base start pose {np.round(start, 3).tolist()} puts J1 {d:.3f} m from the grasped "
            f"wrist (J4); the task needs {lo:.3f}..{hi:.3f} m ({f'J2/J3 at theta2d reach {lo:.3f} m, ' if lo else ''}"
            f"the stretched arm {hi:.3f} m): move the hinge by {(lo - d if d < lo else hi - d) * 100:+.1f} cm "
            "along the door's normal"
        )


@dataclass(frozen=True, eq=False)
class _Task:
    """The robot, the door and the true base start of one run, and the joints' kernel rows."""

    model: RobotModel
    door: dp.DoorModel
    start: np.ndarray
    rows: list[np.ndarray]
    dt_log: float

    @property
    def gam(self) -> np.ndarray:
        return np.array([r[0] for r in self.rows])


def _set_up(robot: str | RobotModel, cfg: DoorTaskConfig) -> _Task:
    """Sec. 4.5.1 step 1: the robot grasps the knob of the closed door from its start pose."""
    model = _robot(robot)
    door = cfg.door()
    l1, l2, _, _ = model.arm.link_lengths
    if abs(cfg.knob_height - l1) > l2:  # theta2d of Eq. (4.9) must exist (nominal_start, truth)
        raise BadInput(f"door task: knob {cfg.knob_height} m above the arm base is out of reach: Eq. (4.9) "
                       f"needs |knob height - l1| <= l2 (l1={l1}, l2={l2}); try a knob height between "
                       f"{l1 - l2:.2f} and {l1 + l2:.2f} m")
    start = nominal_start(model, door, push_reach=CHAIN_SPAN["push"] * cfg.estimation_angle) if cfg.hinge is None \
        else pose_from_hinge(cfg.hinge)
    _check_start(start, model, door)
    return _Task(model=model, door=door, start=start, rows=[dp.joint_row(j) for j in model.joints[:5]],
                 dt_log=1.0 / cfg.rate_hz)


# ------------------------------------------------------------------------------------------
# pre-opening: the closed grasp chain with the base still


def _minjerk(u):
    u = np.clip(u, 0.0, 1.0)
    return u ** 3 * (10 - 15 * u + 6 * u * u), 30 * u ** 2 * (1 - u) ** 2, 60 * u * (1 - 3 * u + 2 * u * u)


@dataclass(frozen=True, eq=False)
class _Phase:
    """One phase on the log's time base: its times, the true door angle, the true signals, the
    plant's state at its end (the x0 of the phase's kernel: ``door_plant.chain_kernel``'s or
    ``grasp_kernel``'s) and the ``grasp_kernel``'s rows (``door_plant.O_*`` columns; None on the
    rigid chain)."""

    t: np.ndarray
    door_angle: np.ndarray
    signals: ds.PhaseSignals
    door_rate: np.ndarray
    end: np.ndarray
    out: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class _GraspChain:
    """The grasp at the start: q(phi) of the arm and the door as a rigid chain
    (``door_plant.closed_chain``, solved to CHAIN_SPAN x the trial opening: the arm's reach and
    limits, the sense of J2's pull), J2's gravity hold (motor side), the plant's state when the
    grasp has closed on the knob of the closed door (the first pre-opening phase's x0: at rest;
    with ``compliant_estimation`` the rigid chain's pose at phi = 0, J2/J3/J5 carrying their
    links' weight) and the compliant grasp's rest pose, that pose (``door_plant.grasp_rest``: the
    grasp starts unloaded)."""

    task: _Task
    unloaded: dp.ChainCurve
    hold: float
    start: np.ndarray
    rest: np.ndarray

    @classmethod
    def solve(cls, task: _Task, cfg: DoorTaskConfig) -> _GraspChain:
        phi_e = cfg.estimation_angle * task.door.opening_sign  # the way the true door opens
        span = CHAIN_SPAN[task.door.opens]
        chain = dp.closed_chain(task.start, task.model, task.door, phi_e * span, k_trans=cfg.grasp.k_trans,
                                n_grid=61, limits_upto=phi_e)
        q = chain.q[np.argmin(np.abs(chain.phi))]
        start = np.zeros(17)
        start[[2, 4, 6, 8, 10]] = q[[0, 3, 1, 2, 4]]
        start[12:] = dp.gravity_loads(q[None, :], task.model)[0]
        pitch = dp.PitchJoints.from_robot(task.model, float(q[1]), float(q[2]), cfg.grasp)
        rest = dp.grasp_rest(_still_base(task, 1)[0], start[:12], np.zeros(4), float(task.door.side), pitch.array(),
                             float(task.model.arm.link_lengths[3]))
        hold = float(dp.gravity_loads(chain.q[:1], task.model)[0, 1] / task.gam[1])
        return cls(task, chain, hold, start if cfg.compliant_estimation else np.zeros(7), rest)


def _still_base(task: _Task, n: int) -> np.ndarray:
    """``door_plant.grasp_kernel``'s base rows (n, 9) of the base standing at its start pose."""
    j1 = arm_base_position(task.start, task.model.arm.mount)
    row = np.array([j1[0], j1[1], 0.0, 0.0, 0.0, 0.0, task.start[2], 0.0, 0.0])
    return np.tile(row, (n, 1))


@dataclass(frozen=True)
class _PreOpeningTimes:
    """The direction trials', estimation and switch phases' samples (one time base from 0)."""

    t: np.ndarray
    t_est_start: float
    t_est_end: float

    @classmethod
    def of(cls, cfg: DoorTaskConfig, dt_log: float) -> _PreOpeningTimes:
        t_est_start = len(DIRECTION_TRIALS) * TRIAL_TIME if cfg.unknown_direction else 0.0
        t_est_end = t_est_start + T_REST + cfg.estimation_time + T_HOLD
        t = np.arange(int(round((t_est_end + T_SWITCH) / dt_log))) * dt_log
        return cls(t=t, t_est_start=t_est_start, t_est_end=t_est_end)

    @property
    def in_trials(self) -> np.ndarray:
        return self.t < self.t_est_start - 1e-9

    @property
    def in_estimation(self) -> np.ndarray:
        return ~self.in_trials & (self.t <= self.t_est_end)

    @property
    def in_switch(self) -> np.ndarray:
        return self.t > self.t_est_end


@dataclass(eq=False)
class _Loop:
    """The joints' controllers and sensors, carried through every phase on one time base.

    ``controller_arrays`` of J1..J5 with the run's gains, their state (``control.new_state``),
    the sensors' state (``door_plant.sensor_state``) and the noise generator of the readings.
    """

    model: RobotModel
    gains: Gains
    passive: PassiveParams
    arrays: tuple
    state: tuple
    sensors: np.ndarray
    rng: np.random.Generator
    noisy: bool

    @classmethod
    def new(cls, task: _Task, cfg: DoorTaskConfig, rng: np.random.Generator) -> _Loop:
        model = task.model.for_joints(task.model.joint_names[:5])
        passive = PassiveParams()
        res = np.array([2 * np.pi / (4 * model.sensors.encoder_lines * j.gear_ratio) for j in model.joints])
        offsets = rng.uniform(0, 1, size=5) * res
        return cls(model=model, gains=cfg.gains, passive=passive,
                   arrays=controller_arrays(model, cfg.gains, passive), state=new_state(5),
                   sensors=dp.sensor_state(model, offsets, task.dt_log), rng=rng, noisy=cfg.noisy)

    def noise(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Angle and torque-sensor noise (n, 5) of the next n samples (zeros without noise)."""
        if not self.noisy:
            return np.zeros((n, 5)), np.zeros((n, 5))
        return (self.rng.normal(0.0, ds.ANGLE_NOISE, size=(n, 5)),
                self.rng.normal(0.0, self.model.sensors.torque_noise, size=(n, 5)))

    def meta(self) -> dict:
        return _controller_meta(self.model, self.gains, self.passive, None, None)


def _push_settings(chain: _GraspChain, cfg: DoorTaskConfig, t_start: float, direction: str) -> np.ndarray:
    """J2's torque-mode push during the trial opening (``door_plant.chain_kernel``'s ``push``).

    The robot ramps J2's link torque at PUSH_RATE from T_REST into the estimation in ``direction``
    (``pull`` or ``push``, what it knows or found: ``_pull_sign``) while the door, as its encoders
    see it, turns slower than twice the trial's mean rate, and releases it once the door has
    turned ``estimation_angle_deg``. The door's angle it sees is the wrist's yaw from the five
    encoders (``kinematics.wrist_direction``): the firm grasp keeps the approach axis on the
    leaf's normal, so the yaw turns with the door whatever its radius or hinge (sec. 4.5.2: "a
    small torque ... to slightly open the door").
    """
    rate = 2 * cfg.estimation_angle / cfg.estimation_time
    sign = _pull_sign(chain) * DIRECTIONS[direction]
    joint_speed = PUSH_JOINT_SPEED * rate if cfg.compliant_estimation else np.inf
    return np.array([1.0, PUSH_RATE, t_start, cfg.estimation_angle, sign, rate, np.inf, BY_WRIST_YAW, joint_speed])


def _pull_sign(chain: _GraspChain) -> float:
    """The sense of J2's torque that pulls the knob towards the robot (the arm's kinematics at the
    grasp, dq2/dphi at the closed door)."""
    return 1.0 if chain.unloaded(np.zeros(1), 1)[0, 1] >= 0 else -1.0


def _direction_trials(chain: _GraspChain, cfg: DoorTaskConfig, times: _PreOpeningTimes,
                      loop: _Loop) -> tuple[_Phase, list[dict]]:
    """Sec. 6.1.1: after unlatching, J2 pushes the knob in each candidate direction (push, then
    pull): its torque ramps at PUSH_RATE while J2 is still and is released once J2 has turned
    TRIAL_TRAVEL (the door yields) or the torque reaches TRIAL_TORQUE (it does not). Returns the
    phase and the trials for the log's meta ``direction_trials``."""
    mode = [MODE_PASSIVE, MODE_TORQUE, MODE_PASSIVE, MODE_PASSIVE, MODE_PASSIVE]
    tff = np.zeros(5)
    tff[1] = chain.hold
    x0, parts, specs = chain.start, [], []
    t_all = times.t[times.in_trials]
    for k, name in enumerate(DIRECTION_TRIALS):
        t0 = k * TRIAL_TIME
        t = t_all[(t_all >= t0 - 1e-9) & (t_all < t0 + TRIAL_TIME - 1e-9)]
        sign = _pull_sign(chain) * DIRECTIONS[name]
        push = np.array([1.0, PUSH_RATE, t0 + T_REST, TRIAL_TRAVEL, sign, TRIAL_SPEED, TRIAL_TORQUE, BY_JOINT, TRIAL_SPEED])
        part = _pre_phase(chain, cfg, loop, t, mode, tff, push, np.full((len(t), 5), np.nan), x0)
        x0 = part.end
        parts.append(part)
        specs.append({"name": f"trial-{k + 1}", "direction": name, "t_start": float(t[0]), "t_end": float(t[-1])})
    return _join(parts), specs


def _found_direction(task: _Task, cfg: DoorTaskConfig, trials: _Phase,
                     specs: list[dict]) -> tuple[OpeningDirection, np.ndarray]:
    """Sec. 6.1.1: the direction the robot finds, from its wrist force sensor's readings of the
    trials (``door.opening_direction``), and those readings (the log records them)."""
    n = len(trials.t)
    rng = np.random.default_rng(cfg.seed + WRIST_SEED_OFFSET)
    read = ds.wrench_and_odometry_readings(rng, trials.signals.wrench, np.zeros((n, 3)), cfg.noisy)[0]
    log = JointLog(t=trials.t, joint_names=task.model.joint_names[:5], q=trials.signals.qm, wrench=read,
                   meta={"source": "door task"})
    return opening_direction(log, specs), read


def _join(parts: list[_Phase]) -> _Phase:
    """Consecutive phases as one."""
    sig = [p.signals for p in parts]
    fields = {f.name: np.concatenate([getattr(s, f.name) for s in sig]) for f in dataclasses.fields(ds.PhaseSignals)}
    return _Phase(t=np.concatenate([p.t for p in parts]), door_angle=np.concatenate([p.door_angle for p in parts]),
                  signals=ds.PhaseSignals(**fields), door_rate=np.concatenate([p.door_rate for p in parts]),
                  end=parts[-1].end)


def _trial_opening(chain: _GraspChain, cfg: DoorTaskConfig, times: _PreOpeningTimes, loop: _Loop,
                   x0: np.ndarray, direction: str) -> _Phase:
    """Sec. 4.5.1 step 2, sec. 4.5.2: J2 pulls (``direction`` ``push``: pushes) the door a few
    degrees open, every other joint passive.

    Closed loop (``door_plant.grasp_kernel``, base still): J2 in torque mode holds its gravity
    load plus a small push (``_push_settings``), the passive joints run Eq. (3.7); the door's
    motion follows from the dynamics of the arm, the compliant grasp and the door.
    """
    mode = [MODE_PASSIVE, MODE_TORQUE, MODE_PASSIVE, MODE_PASSIVE, MODE_PASSIVE]
    t = times.t[times.in_estimation]
    tff = np.zeros(5)
    tff[1] = chain.hold
    push = _push_settings(chain, cfg, times.t_est_start + T_REST, direction)
    return _pre_phase(chain, cfg, loop, t, mode, tff, push, np.full((len(t), 5), np.nan), x0)


def _pre_phase(chain: _GraspChain, cfg: DoorTaskConfig, loop: _Loop, t: np.ndarray, mode: list[int],
               tff: np.ndarray, push: np.ndarray, qd: np.ndarray, x0: np.ndarray) -> _Phase:
    """A pre-opening phase from the plant's state x0, closed loop, base still: on the rigid chain
    (``_chain_phase``) or, with ``compliant_estimation``, through the compliant grasp
    (``_grasp_phase``)."""
    phase = (_grasp_phase if cfg.compliant_estimation else _chain_phase)(chain, cfg, loop, t, mode, tff, push, qd, x0)
    phi = phase.door_angle
    if np.abs(phi).max() > np.abs(chain.unloaded.phi).max():
        raise BadInput(f"door task: the trial opening overshot to {math.degrees(np.abs(phi).max()):.1f} deg; "
                       "lower the estimation angle")
    return phase


def _chain_phase(chain: _GraspChain, cfg: DoorTaskConfig, loop: _Loop, t: np.ndarray, mode: list[int],
                 tff: np.ndarray, push: np.ndarray, qd: np.ndarray, x0: np.ndarray) -> _Phase:
    """A pre-opening phase on the rigid closed chain (``door_plant.chain_kernel``)."""
    task = chain.task
    phis = np.linspace(chain.unloaded.phi[0], chain.unloaded.phi[-1], 1201)
    q0 = chain.unloaded(phis)
    grid = np.array([phis[0], phis[1] - phis[0]])
    n = len(t)
    J = np.zeros((n, dp.N_J, 5))
    X = np.zeros((n, dp.N_X))
    qn, tn = loop.noise(n)
    modes = np.array(mode, dtype=float)  # float64 as every caller's: one compiled controller_step
    dp.chain_kernel(grid, q0, chain.unloaded(phis, 1), chain.unloaded(phis, 2),
                    dp.gravity_loads(q0, task.model), np.array(task.rows), _door_row(task.door),
                    modes, tff, push, qd, t, task.dt_log, _n_sub(cfg, task), loop.sensors, qn, tn, loop.noisy,
                    *loop.arrays, *loop.state, x0, J, X)
    end = np.concatenate([X[-1, [dp.X_PHI, dp.X_DPHI]], J[-1, dp.J_TS]])  # the last sample's
    wrench = np.zeros((n, 6))
    wrench[:, 2] = X[:, dp.X_PULL]
    wrench[:, 3] = -J[:, dp.J_TS, 3]
    wrench[:, 4] = -J[:, dp.J_TS, 4]
    return _Phase(t=t, door_angle=X[:, dp.X_PHI], signals=ds.recorded_signals(J, np.tile(modes, (n, 1)), wrench),
                  door_rate=X[:, dp.X_DPHI], end=end)


def _grasp_phase(chain: _GraspChain, cfg: DoorTaskConfig, loop: _Loop, t: np.ndarray, mode: list[int],
                 tff: np.ndarray, push: np.ndarray, qd: np.ndarray, x0: np.ndarray) -> _Phase:
    """A pre-opening phase through the compliant grasp (``door_plant.grasp_kernel``: the opening's)."""
    task = chain.task
    n = len(t) * _n_sub(cfg, task) + 1
    return _run_kernel(task, cfg, loop, t, mode, _still_base(task, n), qd, tff, push, x0, chain.rest)


def _run_kernel(task: _Task, cfg: DoorTaskConfig, loop: _Loop, t: np.ndarray, mode: Sequence[int],
                base: np.ndarray, qd: np.ndarray, tff: np.ndarray, push: np.ndarray, x0: np.ndarray,
                rest: np.ndarray) -> _Phase:
    """One phase through ``door_plant.grasp_kernel`` from the plant's state x0: the arm's yaw and
    pitch dynamics at x0's posture (``PlanarArm``, ``PitchJoints``), the base's rows ``base``."""
    model = task.model
    n = len(t)
    n_sub = _n_sub(cfg, task)
    q2, q3 = float(x0[6]), float(x0[8])
    arm = dp.PlanarArm.from_robot(model, q2, q3)
    pitch = dp.PitchJoints.from_robot(model, q2, q3, cfg.grasp)
    out = np.zeros((n, dp.N_OUT))
    J = np.zeros((n, dp.N_J, 5))
    qn, tn = loop.noise(n)
    modes = np.array(mode, dtype=float)  # float64 as every caller's: one compiled controller_step
    g = cfg.grasp
    end = dp.grasp_kernel(
        np.array([arm.forearm, arm.wrist, arm.m_a, arm.c_a, arm.i_a, arm.m_b, arm.c_b, arm.i_b]),
        _door_row(task.door), np.array([g.k_trans, g.c_trans, g.k_rot, g.c_rot]), np.array(task.rows), base, qd,
        modes, tff, push, pitch.array(), x0, rest, t, task.dt_log / n_sub, n_sub, n, loop.sensors, qn, tn,
        loop.noisy, *loop.arrays, *loop.state, out, J)
    return _Phase(t=t, door_angle=out[:, dp.O_PHI], signals=ds.recorded_signals(J, np.tile(modes, (n, 1)),
                                                                               ds.wrist_wrench(out)),
                  door_rate=out[:, dp.O_DPHI], end=end, out=out)


def _door_row(door: dp.DoorModel) -> np.ndarray:
    return np.array([float(door.side), door.radius, door.leaf_inertia, door.hinge_friction, door.hinge_viscous,
                     door.spring, door.opening_sign])


def _n_sub(cfg: DoorTaskConfig, task: _Task) -> int:
    return max(1, int(round(task.dt_log / cfg.dt)))


def _robot_estimate(task: _Task, cfg: DoorTaskConfig, trial: _Phase, times: _PreOpeningTimes) -> DoorEstimate:
    """Sec. 4.5.2, Eq. (4.1)-(4.9): the robot estimates the door from its encoders' reading of the
    trial opening (``estimate_door``)."""
    log = JointLog(t=trial.t, joint_names=task.model.joint_names[:5], q=trial.signals.qm)
    return estimate_door(log, task.model, method=cfg.method, window=(times.t_est_start, times.t_est_end))


def _switch(chain: _GraspChain, cfg: DoorTaskConfig, times: _PreOpeningTimes, est: DoorEstimate, trial: _Phase,
            loop: _Loop) -> _Phase:
    """Sec. 4.5.1 steps 4-5: J1, J4, J5 passive, J2/J3 commanded to the estimate's theta2d, theta3d (Eq. 4.9).

    Closed loop on the chain: J2 runs the distributed law along a minimum-jerk q_d from where its
    encoder reads it to theta2d; with the base still the chain runs back to the door angle where
    J2 reaches theta2d, which brings J3 to about theta3d (the knob's height fixes it). Departure:
    J3 follows passively here and turns active where it is when the opening starts; the chain has
    one degree of freedom, and two position-controlled joints on it fight (docs/design.md).
    """
    if chain.unloaded.phi_where_q2(est.theta2d) is None:
        raise BadInput(
            f"door task: from base pose {np.round(chain.task.start, 3).tolist()} J2 cannot reach theta2d = "
            f"{math.degrees(est.theta2d):.1f} deg on the grasp chain (base too close to the door)"
        )
    t = times.t[times.in_switch]
    s2 = _minjerk((t - times.t_est_end) / T_SWITCH)[0]
    start = trial.signals.qm[-1, 1:2]
    qd = np.full((len(t), 5), np.nan)
    qd[:, 1] = start[0] + (est.theta2d - start[0]) * s2
    mode = [MODE_PASSIVE, MODE_ACTIVE, MODE_PASSIVE, MODE_PASSIVE, MODE_PASSIVE]
    return _pre_phase(chain, cfg, loop, t, mode, np.zeros(5), NO_PUSH, qd, trial.end)


def _check_motor_torques(task: _Task, phases: dict[str, _Phase]) -> None:
    """The pre-opening phases must stay within every motor's torque limit."""
    joints = task.model.joints[:5]
    lim = np.array([j.torque_limit for j in joints])
    for name, phase in phases.items():
        tau_cmd = phase.signals.tau_cmd
        over = np.abs(tau_cmd) > lim
        if over.any():
            k, i = np.argwhere(over)[0]
            raise BadInput(
                f"door task: the {name} phase needs {joints[i].name} motor torque {tau_cmd[k, i]:.2f} N m, "
                f"beyond its limit {lim[i]:g} N m; open slower (estimation time) or reduce the hinge friction"
            )


# ------------------------------------------------------------------------------------------
# the plan and how the base really drives it


@dataclass(frozen=True, eq=False)
class _Drive:
    """The plan in the robot's belief and how the base really drives it."""

    path: BasePath
    belief_start: np.ndarray
    true_poses: np.ndarray
    error_sign: float


def _drive(task: _Task, cfg: DoorTaskConfig, est: DoorEstimate, rng: np.random.Generator) -> _Drive:
    """Sec. 4.5.1 step 3, sec. 4.5.3: the base path from the estimate, in the robot's belief, and
    the true poses the base drives (``true_base_path``: heading offset and unseen tracking error).

    The believed start pose is the estimate's, turned by the heading offset. The plan starts
    from the door angle the robot derives from its arm after the switch (J2/J3 locked, wrist
    along the leaf normal: ``planning.door_state``); the door did not stay at the estimation's
    last angle (the chain ran backwards).
    """
    model = task.model
    dpsi = math.radians(cfg.heading_offset_deg)
    c, s = math.cos(-dpsi), math.sin(-dpsi)
    bp = est.base_pose
    belief_start = np.array([c * bp[0] - s * bp[1], s * bp[0] + c * bp[1], bp[2] - dpsi])
    slow = dataclasses.replace(model, base=dataclasses.replace(
        model.base, max_speed=min(cfg.base_speed, model.base.max_speed),
        max_yaw_rate=min(cfg.base_yaw_rate, model.base.max_yaw_rate)))
    geom = DoorGeometry.from_estimate(est, model)
    phi_now = float(door_state(belief_start, geom)["phi"])
    if not np.isfinite(phi_now):
        raise BadInput(f"door task: the base start pose {np.round(task.start, 3).tolist()} cannot hold the knob "
                       "with J2/J3 at theta2d/theta3d")
    est_now = dataclasses.replace(est, door_angle_end=phi_now)
    path = plan_path(est_now, slow, open_angle_deg=cfg.open_angle_deg, start_pose=tuple(belief_start),
                     accel_limit=cfg.base_accel, mc_errors=(), seed=cfg.seed)
    sign = float(rng.choice([-1.0, 1.0]))
    true_poses = true_base_path(path, belief_start, task.start, cfg.base_error, sign)
    return _Drive(path=path, belief_start=belief_start, true_poses=true_poses, error_sign=sign)


def _se2(pose):
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, x], [s, c, y], [0, 0, 1.0]])


def _apply(T, xy_yaw):
    p = np.asarray(xy_yaw, dtype=float)
    xy = (T[:2, :2] @ p[:, :2].T).T + T[:2, 2]
    return np.column_stack([xy, p[:, 2] + math.atan2(T[1, 0], T[0, 0])])


def true_base_path(path: BasePath, belief_start, true_start, base_error: float, sign: float) -> np.ndarray:
    """True base poses (M, 3) on the plan's time base: the believed path offset sideways by the
    unseen tracking error, then mapped by T = P_true P_belief^-1 (heading offset, estimate error)."""
    x, y, yaw, v = path.x, path.y, np.unwrap(path.yaw), path.v
    t = path.t
    ds_ = np.concatenate([[0.0], np.diff(t) * 0.5 * (v[1:] + v[:-1])])  # signed along x_B
    sabs = np.cumsum(np.abs(ds_))
    total = max(sabs[-1], 1e-9)
    u = sabs / total
    e = sign * base_error * 0.5 * (1 - np.cos(np.pi * u))
    de_ds_abs = sign * base_error * 0.5 * np.pi * np.sin(np.pi * u) / total
    de = de_ds_abs * np.sign(np.where(np.abs(v) > 1e-9, v, np.sign(np.median(v)) or 1.0))
    dyaw = np.gradient(yaw)
    dsig = np.gradient(np.cumsum(ds_))
    kappa = np.where(np.abs(dsig) > 1e-9, dyaw / np.where(np.abs(dsig) > 1e-9, dsig, 1.0), 0.0)
    kappa = np.clip(kappa, -5.0, 5.0)
    nx, ny = -np.sin(yaw), np.cos(yaw)
    # heading along the offset path's tangent; faded out where the base (nearly) stops, so a
    # reversal does not ask for an instantaneous turn (the turn happens while it slows down)
    fade = v * v / (v * v + 0.01 ** 2)
    off = np.column_stack([x + e * nx, y + e * ny, yaw + fade * np.arctan2(de, 1 - kappa * e)])
    T = _se2(true_start) @ np.linalg.inv(_se2(belief_start))
    return _apply(T, off)


# ------------------------------------------------------------------------------------------
# opening: the spatial kernel


def _nominal_joint_targets(path: BasePath, q_end: np.ndarray, t_fine: np.ndarray, all_active: bool) -> np.ndarray:
    """q1, q4 (and rates, accelerations) the plan expects (IK of the nominal knob path), offset so that
    the controllers start where the arm is (the plan's own start differs by the estimate error).

    Thesis Fig. 4.3's conventional all-active arm follows them; zeros in multi-mode.
    """
    qdes = np.zeros((len(t_fine), 6))
    if not all_active:
        return qdes
    tp = path.t - path.t[0]
    for col, key, k0 in ((0, "q1", 0), (3, "q4", 3)):
        qq = np.asarray(getattr(path, key), dtype=float)
        qq = qq - qq[0] + q_end[k0]
        cs = CubicSpline(tp, qq, bc_type="clamped")
        tt = np.clip(t_fine, tp[0], tp[-1])
        qdes[:, col], qdes[:, col + 1], qdes[:, col + 2] = cs(tt), cs(tt, 1), cs(tt, 2)
        qdes[t_fine > tp[-1], col + 1:col + 3] = 0.0
    return qdes


def _opening_start(task: _Task, cfg: DoorTaskConfig, chain: _GraspChain, switch: _Phase,
                   base0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The plant's state (``door_plant.grasp_kernel``'s x0) and the grasp's rest pose at the
    opening's start. With ``compliant_estimation`` the grasp is the pre-opening's, as the switch
    left it; else the arm at rest where the rigid chain left it, J1/J4 loaded as the switch left
    them, J2/J3/J5 with their links' weight, and the grasp unloaded (its rest pose that pose,
    ``base0`` the base's first row)."""
    if cfg.compliant_estimation:
        return switch.end, chain.rest
    q_end = switch.signals.q[-1]
    x0 = np.zeros(17)
    x0[0] = switch.door_angle[-1]
    x0[[2, 4, 6, 8, 10]] = q_end[[0, 3, 1, 2, 4]]
    x0[12:] = switch.signals.tau_s[-1]
    x0[[13, 14, 16]] = dp.gravity_loads(switch.signals.q[-1:], task.model)[0, [1, 2, 4]]
    pitch = dp.PitchJoints.from_robot(task.model, float(q_end[1]), float(q_end[2]), cfg.grasp)
    rest = dp.grasp_rest(base0, x0[:12], np.zeros(4), float(task.door.side), pitch.array(),
                         float(task.model.arm.link_lengths[3]))
    return x0, rest


def _opening(task: _Task, cfg: DoorTaskConfig, est: DoorEstimate, chain: _GraspChain, switch: _Phase,
             drive: _Drive, loop: _Loop) -> _Phase:
    """Sec. 4.5.1 step 6, sec. 4.6: the base drives the path (true poses) and pulls the door open.

    Multi-mode: J1, J4, J5 passive (Eq. 3.7), J2/J3 active (the distributed law, Eq. 3.11-3.35)
    holding the posture the switch reached: J3 where it is, J2's q_d moved from theta2d to where
    it is in T_HOLD_POSTURE (a jump of q_d kicks the law's q_d' term). Departure from step 5
    (J2/J3 at theta2d/theta3d): with the knob grasped, correcting the switch's residual error
    one joint at a time lifts or lowers the wrist against the grasp (docs/design.md).
    ``all_active``: J1, J4 active too, along the plan's nominal angles (``door_plant.grasp_kernel``
    from ``_opening_start``).
    """
    model, dt_log, path = task.model, task.dt_log, drive.path
    q_end = switch.signals.q[-1]
    n_log = int(round((float(path.t[-1]) + cfg.settle) / dt_log))
    n_sub = _n_sub(cfg, task)
    t_fine = np.arange(n_log * n_sub + 1) * (dt_log / n_sub)
    base = dp.base_inputs(t_fine, path.t - path.t[0], drive.true_poses, model.arm.mount[:2])
    t = (round(float(switch.t[-1]) / dt_log) + 1 + np.arange(n_log)) * dt_log
    targets = _nominal_joint_targets(path, q_end, np.arange(n_log) * dt_log, cfg.all_active)
    qd = np.full((n_log, 5), np.nan)
    q_held = switch.signals.qm[-1]
    to_held = _minjerk(np.arange(1, n_log + 1) * dt_log / T_HOLD_POSTURE)[0]
    qd[:, 1], qd[:, 2] = est.theta2d + (q_held[1] - est.theta2d) * to_held, q_held[2]
    active = MODE_ACTIVE if cfg.all_active else MODE_PASSIVE
    if cfg.all_active:
        qd[:, 0], qd[:, 3] = targets[:, 0], targets[:, 3]
    mode = [active, MODE_ACTIVE, MODE_ACTIVE, active, MODE_PASSIVE]
    x0, rest = _opening_start(task, cfg, chain, switch, base[0])
    return _run_kernel(task, cfg, loop, t, mode, base, qd, np.zeros(5), NO_PUSH, x0, rest)


# ------------------------------------------------------------------------------------------
# the run


def run_door_task(robot: str | RobotModel = "mobile-mrr", *, config: DoorTaskConfig | None = None,
                  progress: Callable[[int, int], None] | None = None, **options: Any) -> DoorTaskRun:
    """Simulate the door task end to end (thesis sec. 4.5-4.6); see the module docstring.

    Parameters
    ----------
    robot : str or RobotModel
        Built-in name, robot TOML path, or model (J1..J5 of the door robot).
    config : DoorTaskConfig, optional
        The run's settings (default ``DoorTaskConfig()``).
    progress : callable, optional
        ``progress(done, total)`` after each phase (direction trials, estimation opening, switch,
        opening).
    **options
        ``DoorTaskConfig`` fields overriding ``config`` (``base_error=0.02``, ``noise="none"``).

    Returns
    -------
    DoorTaskRun
        The log (sensor readings, modes, base odometry, wrench; ``truth`` and ``meta["phases"]``),
        the estimate and the path the robot used, and the run's figures (``summary``).

    Raises
    ------
    InvalidParameter
        A setting out of its range.
    PushDoorRefused
        The robot pushed the door open for the estimation (``door_opens`` "push", told or found
        by the trials): the thesis's method pulls doors open, so the task ends there; the
        exception carries the log of the phases run and the estimate.
    BadInput
        A door or start pose the arm cannot reach, or a phase beyond a motor's torque limit.
    NotConverged
        The closed chain or the door estimate could not be solved.

    References
    ----------
    S. Ahmad (2013), sec. 4.5.1 (method, steps 1-6), 4.5.2 (Eq. 4.1-4.9), 4.5.3 (path),
    4.6 (simulation and experiments), Fig. 4.3 (the all-active comparison).

    Examples
    --------
    >>> cfg = DoorTaskConfig(noise="none", open_angle_deg=40.0)
    >>> cfg.side, round(cfg.estimation_angle, 4)
    (1, 0.2094)
    >>> run = run_door_task(config=cfg)  # doctest: +SKIP
    >>> run.summary["success"], round(run.summary["final_door_angle_deg"])  # doctest: +SKIP
    (True, 40)
    """
    cfg = dataclasses.replace(config or DoorTaskConfig(), **options)
    phase_done = _phase_counter(progress, 3 + int(cfg.unknown_direction))
    task = _set_up(robot, cfg)
    rng = np.random.default_rng(cfg.seed)
    loop = _Loop.new(task, cfg, np.random.default_rng(cfg.seed + SENSOR_SEED_OFFSET))
    chain = _GraspChain.solve(task, cfg)
    times = _PreOpeningTimes.of(cfg, task.dt_log)
    x0, trials, specs, found, read = chain.start, None, list[dict](), None, None
    if cfg.unknown_direction:
        trials, specs = _direction_trials(chain, cfg, times, loop)
        found, read = _found_direction(task, cfg, trials, specs)
        x0 = trials.end
        phase_done()
    direction = cfg.door_opens if found is None else found.direction
    trial = _trial_opening(chain, cfg, times, loop, x0, direction)
    phase_done()
    est = _robot_estimate(task, cfg, trial, times)
    pre = trial if trials is None else _join([trials, trial])
    if direction == "push":
        _check_motor_torques(task, {"estimation": trial})
        raise _push_refused(task, cfg, rng, est, times, pre, loop, specs, found, read)
    switch = _switch(chain, cfg, times, est, trial, loop)
    _check_motor_torques(task, {"estimation": trial})
    phase_done()
    drive = _drive(task, cfg, est, rng)
    opening = _opening(task, cfg, est, chain, switch, drive, loop)
    phase_done()
    return _record(task, cfg, rng, est, drive, times, (pre, switch, opening), loop, specs, read)


def _push_refused(task: _Task, cfg: DoorTaskConfig, rng: np.random.Generator, est: DoorEstimate,
                  times: _PreOpeningTimes, pre: _Phase, loop: _Loop, specs: list[dict], found: OpeningDirection | None,
                  read: np.ndarray | None) -> PushDoorRefused:
    """Sec. 6.1.2: the refusal of a push door, with the log of the phases run (``pre``; the base
    stood still at the start, its odometry the believed start pose)."""
    n = len(pre.t)
    log = _log(task, cfg, rng, est, times, (pre,), np.tile(est.base_pose, (n, 1)), np.tile(task.start, (n, 1)), {},
               loop, specs, read, success=False)
    why = "given, no trials" if found is None else "trials: " + ", ".join(
        f"{t.direction} {t.force_buildup_n:.1f} N" for t in found.trials)
    return PushDoorRefused(f"door task: the door opens by pushing ({why}); the thesis's method pulls doors open "
                           "(sec. 6.1.2), so no base path is planned and the run ends after the estimation opening",
                           log, est)


def _phase_counter(progress: Callable[[int, int], None] | None, total: int) -> Callable[[], None]:
    """A call per phase done, reported as ``progress(done, total)`` (nothing without ``progress``)."""
    done = [0]

    def phase_done() -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], total)

    return phase_done


def simulate_door_task(robot: str | RobotModel = "mobile-mrr", **options: Any) -> JointLog:
    """The door task as a JointLog (``run_door_task(...).log``); same parameters."""
    return run_door_task(robot, **options).log


def door_task_settings(values: Mapping[str, Any]) -> tuple[DoorTaskConfig, dict[str, Any]]:
    """The ``DoorTaskConfig`` and the case options (``CASE_OPTIONS``) of checked ``OPTIONS`` values.

    A run is ``run_door_task(robot, config=config, **case)``, the comparison
    ``door_task_comparison(robot, config=config)`` (its cases set their own); ``robot`` is the caller's.

    Raises
    ------
    InvalidParameter
        A ``duration``: the planned path sets the length of the run.
    """
    if values["duration"] is not None:
        raise InvalidParameter("duration", "does not apply to door-task: the planned path sets the length")
    case = {o.name: values[o.name] for o in CASE_OPTIONS}
    config = DoorTaskConfig(**{k: v for k, v in values.items() if k not in ("robot", "duration", *case)})
    return config, case


# ------------------------------------------------------------------------------------------
# the log and the run's figures


def _record(task: _Task, cfg: DoorTaskConfig, rng: np.random.Generator, est: DoorEstimate, drive: _Drive,
            times: _PreOpeningTimes, phases: tuple[_Phase, _Phase, _Phase],
            loop: _Loop, trials: list[dict], read: np.ndarray | None) -> DoorTaskRun:
    """The phases through the robot's sensors as one log (``_log``) and the run's figures."""
    model, path = task.model, drive.path
    trial, switch, opening = phases
    n_pre = len(trial.t) + len(switch.t)
    t_open0 = float(opening.t[0])
    t = np.concatenate([p.t for p in phases])
    t_o = opening.t - t_open0
    belief = np.vstack([np.tile(drive.belief_start, (n_pre, 1)), _interp_poses(path, t_o)])
    truth_pose = np.vstack([np.tile(task.start, (n_pre, 1)), _interp_poses_arr(path.t - path.t[0], drive.true_poses, t_o)])
    summary = _summary(model, t, np.vstack([p.signals.q for p in phases]), np.vstack([p.signals.wrench for p in phases]),
                       np.concatenate([p.door_angle for p in phases]), opening.out, t_open0, cfg)
    spans = {"switch": [float(times.t_est_end), float(switch.t[-1])], "opening": [t_open0, float(t[-1])]}
    log = _log(task, cfg, rng, est, times, phases, belief, truth_pose, spans, loop, trials, read,
               base_error=cfg.base_error, base_error_sign=drive.error_sign, heading_offset_deg=cfg.heading_offset_deg,
               all_active=bool(cfg.all_active), open_angle_deg=cfg.open_angle_deg,
               passive_threshold_j4=float(min(model.joints[3].passive_threshold)),
               success=bool(summary["success"]), summary=summary)
    return DoorTaskRun(log=log, estimate=est, path=path, summary=summary)


def _log(task: _Task, cfg: DoorTaskConfig, rng: np.random.Generator, est: DoorEstimate, times: _PreOpeningTimes,
         phases: tuple[_Phase, ...], belief: np.ndarray, truth_pose: np.ndarray, spans: dict[str, list[float]],
         loop: _Loop, trials: list[dict], read: np.ndarray | None, **truth: Any) -> JointLog:
    """The phases through the robot's sensors as one log: the readings, the base odometry from the
    believed poses ``belief``, the truth (the door, the true poses, ``truth``) and the meta (the
    pre-opening phases' spans and ``spans``). ``read``: the wrist readings the robot took in the
    direction trials (``_found_direction``), recorded as they were."""
    model = task.model
    sig = [p.signals for p in phases]
    qm, dqm, tsm, q_des = (np.vstack([getattr(s, k) for s in sig]) for k in ("qm", "dqm", "tsm", "q_des"))
    wm, bm = ds.wrench_and_odometry_readings(rng, np.vstack([s.wrench for s in sig]), belief, cfg.noisy)
    if read is not None:
        wm[:len(read)] = read
    truth = {
        "door_angle": np.concatenate([p.door_angle for p in phases]), "base_true_x": truth_pose[:, 0],
        "base_true_y": truth_pose[:, 1], "base_true_yaw": truth_pose[:, 2],
        "radius": cfg.radius, "knob_height": cfg.knob_height, "hinge": [float(v) for v in hinge_in_base(task.start)],
        "hinge_side": cfg.hinge_side, "door_opens": cfg.door_opens, "base_start": [float(v) for v in task.start],
        "theta2d": theta2d_for_height(cfg.knob_height, model),
        "leaf_inertia": cfg.leaf_inertia, "hinge_friction": cfg.hinge_friction, "spring": cfg.spring,
        "estimate": _estimate_summary(est), **truth,
    }
    phase_spans: dict[str, list[float]] = {"direction_trials": [0.0, float(times.t_est_start)]} if trials else {}
    meta = {
        "scenario": "door-task", "robot": model.name, "noise": cfg.noise, "seed": cfg.seed, "rate_hz": cfg.rate_hz,
        "phases": {**phase_spans, "estimation": [float(times.t_est_start), float(times.t_est_end)], **spans},
        "wrench_frame": "DAUJ centre; z approach (pull +), x up, y right of approach; tx yaw (J4), ty pitch (J5)",
        "base_frame": "odometry: believed pose in the believed door frame {G}",
        "mode": "all-active" if cfg.all_active else "multi-mode",
        "controller": loop.meta(),
    }
    if trials:
        meta["direction_trials"] = trials
    return JointLog(t=np.concatenate([p.t for p in phases]), joint_names=model.joint_names[:5], q=qm, dq=dqm,
                    tau_cmd=np.vstack([s.tau_cmd for s in sig]), tau_s=tsm, q_des=q_des,
                    mode=np.vstack([s.mode for s in sig]).astype(float), base=bm, wrench=wm, truth=truth, meta=meta)


def _interp_poses(path: BasePath, t):
    return _interp_poses_arr(path.t - path.t[0], np.column_stack([path.x, path.y, np.unwrap(path.yaw)]), t)


def _interp_poses_arr(tp, poses, t):
    tt = np.clip(t, tp[0], tp[-1])
    return np.column_stack([np.interp(tt, tp, poses[:, k]) for k in range(3)])


def _estimate_summary(est: DoorEstimate) -> dict:
    """What the robot used, for the log's truth (a subset of ``DoorEstimate.to_dict``)."""
    return {"method": est.method, "radius_m": est.radius, "knob_height_m": est.knob_height,
            "hinge_in_base_m": [float(v) for v in est.hinge_in_base], "theta2d_rad": est.theta2d,
            "base_pose_in_door_frame": [float(v) for v in est.base_pose],
            "ci95": {k: list(v) for k, v in est.ci95.items()}, "arc_deg": est.arc_deg}


def _summary(model: RobotModel, t, q, wrench, door_angle, out, t_open0: float, cfg: DoorTaskConfig) -> dict:
    """Thesis sec. 4.6's figures of a run: success, final door angle, joint-limit margins, peak
    wrist forces and torques during the opening, grasp deflection."""
    lo = np.array([j.position_limits[0] for j in model.joints[:5]])
    hi = np.array([j.position_limits[1] for j in model.joints[:5]])
    margin = np.minimum(q - lo, hi - q)
    per_joint = np.degrees(margin.min(axis=0))
    opening = t >= t_open0
    w = wrench[opening]
    torque = np.hypot(np.hypot(w[:, 3], w[:, 4]), w[:, 5])
    lateral = np.hypot(w[:, 0], w[:, 1])
    force = np.linalg.norm(w[:, :3], axis=1)
    defl = np.linalg.norm(out[:, [dp.O_FX, dp.O_FY, dp.O_FZ]], axis=1) / cfg.grasp.k_trans
    final = math.degrees(float(door_angle[-1]))
    limits_ok = bool(margin.min() >= 0)
    door_ok = final >= cfg.open_angle_deg - DOOR_TOLERANCE_DEG
    grasp_ok = bool(defl.max() < 0.02)
    thr = float(min(model.joints[3].passive_threshold))
    return {
        "mode": "all-active" if cfg.all_active else "multi-mode",
        "success": bool(limits_ok and door_ok and grasp_ok),
        "final_door_angle_deg": final,
        "door_reached_target": bool(door_ok),
        "joints_within_limits": limits_ok,
        "grasp_held": grasp_ok,
        "joint_limit_margin_deg": float(per_joint.min()),
        "joint_limit_margin_per_joint_deg": {n: float(v) for n, v in zip(model.joint_names[:5], per_joint)},
        "peak_wrist_force_n": float(force.max()),
        "peak_pull_force_n": float(np.max(np.abs(w[:, 2]))),
        "peak_lateral_force_n": float(lateral.max()),
        "peak_wrist_torque_nm": float(torque.max()),
        "peak_grasp_deflection_m": float(defl.max()),
        "passive_threshold_nm": thr,
        "peak_j4_stuck_fraction": float(out[:, dp.O_STUCK4].mean()),
        "opening_duration_s": float(t[-1] - t_open0),
    }


# ------------------------------------------------------------------------------------------
# the comparison of thesis sec. 4.6 and Fig. 4.3: multi-mode vs all-active, heading and base errors

COMPARISON_CASES: tuple[tuple[str, dict[str, Any]], ...] = (
    ("multi-mode", {}),
    ("multi-mode, heading offset 2 deg", {"heading_offset_deg": 2.0}),
    ("multi-mode, base error 10 cm", {"base_error": 0.10}),
    ("multi-mode, base error 2 cm", {"base_error": 0.02}),
    ("all-active, base error 2 cm", {"base_error": 0.02, "all_active": True}),
)


@dataclass(frozen=True)
class ComparisonRow:
    """One row of ``door_task_comparison`` (figures from ``DoorTaskRun.summary``)."""

    case: str
    success: bool
    final_door_angle_deg: float
    peak_wrist_force_n: float
    peak_lateral_force_n: float
    peak_wrist_torque_nm: float
    joint_limit_margin_deg: float
    estimate_in_ci95: bool

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def estimate_covers_truth(run: DoorTaskRun) -> bool:
    """True when r, h and the hinge in {B} of the truth lie inside the estimate's own 95 % CIs."""
    tr = run.log.truth
    ci = run.estimate.ci95
    checks = (("radius_m", tr["radius"]), ("knob_height_m", tr["knob_height"]),
              ("hinge_in_base_x_m", tr["hinge"][0]), ("hinge_in_base_y_m", tr["hinge"][1]))
    return all(ci[k][0] <= v <= ci[k][1] for k, v in checks)


def door_task_comparison(robot: str | RobotModel = "mobile-mrr", *, cases=COMPARISON_CASES,
                         config: DoorTaskConfig | None = None, **options: Any) -> list[ComparisonRow]:
    """Run the comparison cases (``config`` + ``options``, then each case's overrides) and tabulate them.

    Thesis sec. 4.6: multi-mode opening, with a 2 deg heading offset, with 10 cm and 2 cm base
    errors, and the conventional all-active arm (Fig. 4.3) with the same 2 cm error as the
    multi-mode row before it; ``internal_force_ratio`` in the CLI divides their lateral forces.
    """
    base = dataclasses.replace(config or DoorTaskConfig(), **options)
    rows = []
    for name, kw in cases:
        run = run_door_task(robot, config=dataclasses.replace(base, **kw))
        s = run.summary
        rows.append(ComparisonRow(
            case=name, success=bool(s["success"]), final_door_angle_deg=s["final_door_angle_deg"],
            peak_wrist_force_n=s["peak_wrist_force_n"], peak_lateral_force_n=s["peak_lateral_force_n"],
            peak_wrist_torque_nm=s["peak_wrist_torque_nm"], joint_limit_margin_deg=s["joint_limit_margin_deg"],
            estimate_in_ci95=estimate_covers_truth(run)))
    return rows


def comparison_table(rows: list[ComparisonRow]) -> str:
    """Markdown table of the comparison rows (README/report)."""
    head = ("| case | success | final door angle (deg) | peak wrist force (N) | peak lateral force (N) "
            "| peak wrist torque (N m) | joint-limit margin (deg) | estimate within its 95 % CI |")
    out = [head, "|" + "---|" * 8]
    for r in rows:
        out.append(f"| {r.case} | {'yes' if r.success else 'no'} | {r.final_door_angle_deg:.1f} | "
                   f"{r.peak_wrist_force_n:.1f} | {r.peak_lateral_force_n:.1f} | {r.peak_wrist_torque_nm:.2f} | "
                   f"{r.joint_limit_margin_deg:.1f} | {'yes' if r.estimate_in_ci95 else 'no'} |")
    return "\n".join(out)
