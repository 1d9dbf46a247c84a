"""The base path planner: the planned path and ``plan_path`` phase by phase (its settings: ``settings``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..display import Displayed
from ..door.estimation import DoorEstimate
from ..errors import BadInput, InvalidParameter, NotConverged
from ..results import envelope
from ..robot import RobotModel
from .candidates import candidate_poses, choose_candidate, configuration_candidates, score_candidates
from .check import monte_carlo, validate
from .constraints import pose_checks
from .geometry import DoorGeometry, canonical_geometry, j1_position, mirror_pose
from .margin import SafeMargin, margin_angles, nominal_poses, safe_margin
from .settings import OPTIONS as OPTIONS  # declared apart from the planner: no numpy at --help
from .settings import PlannerSettings
from .trajectory import PathPiece, TimedPath, path_pieces, timed_samples

SCHEMA = "mrrtool.path/1"


@dataclass(frozen=True, eq=False, repr=False)
class BasePath(Displayed):
    """A planned base path in the door frame {G} (``mrrtool.door`` conventions).

    Samples (uniform ``dt``, the last step shorter so the path ends at the goal): ``t`` s,
    ``x, y`` m (base centre), ``yaw`` rad, ``v`` m/s (signed: < 0 when reversing), ``omega``
    rad/s, ``door_angle`` rad (what the plan expects the door to be at), ``q1, q4`` rad
    (expected passive-joint angles). J2/J3 are held at ``theta2d``/``theta3d`` (Eq. 4.9)
    throughout.

    Attributes
    ----------
    t : (N,) ndarray
        Sample times from the start, s.
    x, y : (N,) ndarray
        Base centre in {G}, m.
    yaw : (N,) ndarray
        Base heading in {G} (unwrapped), rad.
    v : (N,) ndarray
        Base speed along the heading, m/s (< 0 when reversing).
    omega : (N,) ndarray
        Base yaw rate, rad/s.
    door_angle : (N,) ndarray
        The door angle the plan expects at each sample, rad.
    q1, q4 : (N,) ndarray
        Expected angles of the passive joints J1 and J4, rad.
    theta2d, theta3d : float
        J2, J3 angles held throughout, Eq. (4.9), rad (from the estimate).
    side : int
        +1 hinge on the robot's right, -1 on its left (the estimate's ``side``).
    open_angle : float
        Target door angle, rad.
    knots : (K, 3) ndarray
        x, y (m), yaw (rad) of the Hermite knots in {G}, start first, final last.
    spline : list of HermitePath or None
        The Hermite pieces, one per cusp-free stretch (Eq. (4.10)-(4.14)), on the canonical side
        (a left-hinged door's x and yaw mirrored).
    validation : dict
        Checks of every sample: ``all_valid``, ``n_invalid``, the smallest joint-limit and
        clearance margins, the largest speeds, ``final_door_angle_deg``, ``cusps``,
        ``within_base_limits`` and the candidate ``choice``.
    monte_carlo : list of dict
        One per tracking-error amplitude: ``tracking_error_m``, ``runs``, ``success_rate``,
        ``failed_first`` per constraint and the margins reached; empty with ``mc_runs=0``.
    limits : dict
        The limits planned under (base speeds, acceleration, joint limits, footprint, door width,
        margin resolution), SI units named in the keys.
    margin : SafeMargin or None
        The safe margin of allowed base positions per door angle (Fig. 4.5), canonical side.
    geometry : DoorGeometry or None
        The planar opening-phase model planned with.
    estimate : dict
        The door estimate planned for: ``radius_m``, ``knob_height_m``, ``method``, ``hinge_side``.
    warnings : tuple of str
        Invalid samples, a final door angle off the target, a start that differs from the
        estimation phase.
    inputs : tuple of str
        Input paths recorded in the result.
    duration : float
        ``t[-1] - t[0]``, s (property).
    length : float
        Path length of the base centre, m (property).
    pose : (N, 3) ndarray
        Columns x, y, yaw (property).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    door_angle: np.ndarray
    q1: np.ndarray
    q4: np.ndarray
    theta2d: float
    theta3d: float
    side: int
    open_angle: float
    knots: np.ndarray  # (K, 3) x, y, yaw of the Hermite knots, start first, final last
    spline: list | None = field(repr=False, default=None)  # HermitePath per cusp-free piece
    validation: dict = field(default_factory=dict)
    monte_carlo: list = field(default_factory=list)
    limits: dict = field(default_factory=dict)
    margin: SafeMargin | None = field(default=None, repr=False)
    geometry: DoorGeometry | None = field(default=None, repr=False)
    estimate: dict = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    inputs: tuple = ()

    @property
    def duration(self) -> float:
        """Duration of the path, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def length(self) -> float:
        """Path length of the base centre, m."""
        return float(np.sum(np.hypot(np.diff(self.x), np.diff(self.y))))

    @property
    def pose(self) -> np.ndarray:
        """Base poses (N, 3): x, y (m), yaw (rad) in {G}."""
        return np.column_stack([self.x, self.y, self.yaw])

    def samples(self) -> dict[str, np.ndarray]:
        """The per-sample series by name: ``t``, ``x``, ``y``, ``yaw``, ``v``, ``omega``, ``door_angle``, ``q1``, ``q4``."""
        return {"t": self.t, "x": self.x, "y": self.y, "yaw": self.yaw, "v": self.v,
                "omega": self.omega, "door_angle": self.door_angle, "q1": self.q1, "q4": self.q4}

    def to_dataframe(self):
        """The path samples (``samples()``), one row per sample, indexed by ``t`` (s)."""
        import pandas as pd

        return pd.DataFrame(self.samples()).set_index("t")

    def to_dict(self) -> dict:
        """The path as a JSON-ready document (schema ``mrrtool.path/1``; samples not included)."""
        d = envelope(SCHEMA, list(self.inputs))
        pieces = [] if self.spline is None else [
            {"knots": sp.knots, "eta": sp.eta, **sp.coefficients()} for sp in self.spline]
        d.update(
            frame="door frame {G} (mrrtool.door): hinge at origin, closed leaf on x, opening towards +y",
            hinge_side="right" if self.side > 0 else "left",
            open_angle_deg=math.degrees(self.open_angle),
            start_door_angle_deg=math.degrees(float(self.door_angle[0])),
            final_door_angle_deg=math.degrees(float(self.door_angle[-1])),
            theta2d_rad=self.theta2d,
            theta3d_rad=self.theta3d,
            grasp_yaw_rad=self.geometry.grasp_yaw if self.geometry is not None else 0.0,
            duration_s=self.duration,
            length_m=self.length,
            n_samples=int(self.t.size),
            knots=[{"x": k[0], "y": k[1], "yaw": k[2]} for k in self.knots],
            spline_pieces=pieces,
            reversing=bool(_median(self.v) < 0),
            limits=dict(self.limits),
            validation=dict(self.validation),
            monte_carlo=list(self.monte_carlo),
            estimate=dict(self.estimate),
            warnings=list(self.warnings),
        )
        return d


def _median(x: np.ndarray) -> float:
    """``np.median`` of a 1-D array without NaN, without importing ``numpy.ma`` as it does (16 ms)."""
    v = np.sort(x)
    k = v.size // 2
    if not v.size:
        return math.nan  # as np.median of nothing
    return float(v[k] if v.size % 2 else (v[k - 1] + v[k]) / 2)


@dataclass(frozen=True)
class _Start:
    """The start of the opening phase (canonical side): base pose, door angle, q1, q4."""

    pose: np.ndarray
    phi: float
    q1: float
    q4: float


def plan_path(
    estimate: DoorEstimate,
    robot: RobotModel,
    *,
    open_angle_deg: float = 90.0,
    start_pose: tuple[float, float, float] | None = None,
    resolution_deg: float = 1.0,
    resolution_m: float = 0.01,
    door_width: float | None = None,
    wall: bool = False,
    accel_limit: float = 0.3,
    dt: float = 0.02,
    knot_spacing: float = 0.15,
    mc_errors: tuple[float, ...] = (0.02, 0.10),
    mc_runs: int = 200,
    seed: int = 0,
    inputs: tuple = (),
) -> BasePath:
    """Plan the base path that opens the door to ``open_angle_deg`` (sec. 4.5.3, Eq. (4.10)-(4.14)).

    Parameters
    ----------
    estimate : DoorEstimate
        The door estimate (radius, theta2d, side, base pose in {G}, door angle reached).
    robot : RobotModel
        The door robot (link lengths, mount, footprint, base limits, joint limits).
    open_angle_deg : float
        Target door angle, degrees.
    start_pose : (x, y, yaw), optional
        Base pose in {G} (m, m, rad); default the estimate's ``base_pose``.
    resolution_deg, resolution_m : float
        Safe-margin grid: door-angle step (deg) and base-position step (m).
    door_width : float, optional
        Leaf width, m (default r + 0.06).
    wall : bool
        Also keep the base off the wall plane beside the doorway.
    accel_limit : float
        Base acceleration limit for the time law, m/s^2 (ours; not in the thesis).
    dt : float
        Sample period of the output, s.
    knot_spacing : float
        Distance between Hermite knots along the path, m.
    mc_errors : tuple of float
        Base tracking-error amplitudes for the Monte-Carlo check, m (thesis: 2, 10 cm).
    mc_runs : int
        Monte-Carlo runs per amplitude (0: no Monte-Carlo check). The check only reports: the
        choice among candidate motions uses its own fixed Monte-Carlo
        (``candidates.choose_candidate``: 12 cm, a fixed seed, the ``CHOOSE`` stream),
        so the plan is the same with any ``mc_runs``, ``mc_errors`` and ``seed``.
    seed : int
        Seed of the Monte-Carlo errors, on the ``REPORT`` stream (``check.REPORT``): whatever
        the seed, the reported runs are never those the plan was chosen on.
    inputs : tuple of str
        File paths recorded in the result's envelope.

    Returns
    -------
    BasePath
        Samples, knots, spline pieces, validation, Monte-Carlo results and the safe margin.

    Raises
    ------
    InvalidParameter
        ``start_pose`` not three finite numbers, ``open_angle_deg`` not beyond the door
        angle the start pose holds, or another option not finite or out of its range.
    BadInput
        The start pose cannot hold the knob, the robot lacks the door task's 5 joints, or the
        door opens by pushing (``estimate.opens``: the method pulls doors open, sec. 6.1.2).
    NotConverged
        Every candidate path violates reach, a joint limit or collision.

    References
    ----------
    S. Ahmad (2013), sec. 4.5.3 (safe margin, Fig. 4.5), Eq. (4.10)-(4.14) and Appendix 1
    (Hermite spline), sec. 4.6.1 (validation under base tracking errors).

    Notes
    -----
    Method (departs from the thesis where it is silent or where its 3-knot recipe fails):
    the base pose is a function of (door angle, q1, q4) (``pose_for_door``), and a
    differential drive adds one constraint (no sideways motion). Candidate opening motions are
    smooth schedules in that space (``configuration_candidates``); each is checked (reach,
    joint limits, footprint vs leaf) and scored by the share of checks it passes with the base
    displaced by 10 cm and turned (``score_candidates``). The thesis's Hermite spline then runs
    through knots taken from the best few (start, intermediate points every ``knot_spacing``,
    final) with end slopes along the headings; at a cusp (the base stops and reverses) the
    path is split into Hermite pieces. Each such spline path, heading along the tangent and
    timed, is put through the choice's own Monte-Carlo (12 cm, stream ``CHOOSE``), and the one
    that survives most runs -- the "middle of the margin" path -- is validated and returned.

    Examples
    --------
    A door of radius 0.84 m hinged on the robot's right, the base 1.125 m in front of it facing
    the door, opened to 60 degrees (no Monte-Carlo check):

    >>> from mrrtool.door.estimation import DoorEstimate
    >>> from mrrtool.robot import load_robot
    >>> est = DoorEstimate(
    ...     method="geometric", radius=0.84, knob_height=0.4, hinge_in_base=np.array([1.125, -0.84]),
    ...     hinge_in_arm=np.array([-0.84, -0.825]), base_in_door_frame=np.array([0.84, 0.825]),
    ...     base_pose=np.array([0.84, 1.125, -math.pi / 2]), side=1, door_angle_start=0.0,
    ...     door_angle_end=math.radians(12.0), grasp_yaw=0.0, theta2d=0.443, theta3d=-0.443,
    ...     arc_deg=12.0, rms=0.0, n_samples=0, window=(0.0, 3.0))
    >>> path = plan_path(est, load_robot("mobile-mrr"), open_angle_deg=60.0, mc_runs=0)
    >>> path.validation["all_valid"], round(path.validation["final_door_angle_deg"])
    (True, 60)
    """
    settings = PlannerSettings(
        open_angle_deg=open_angle_deg, start_pose=start_pose, resolution_deg=resolution_deg,
        resolution_m=resolution_m, door_width=door_width, wall=wall, accel_limit=accel_limit, dt=dt,
        knot_spacing=knot_spacing, mc_errors=tuple(mc_errors), mc_runs=mc_runs, seed=seed)
    robot.require_arm("base path planning")
    if estimate.opens != "pull":
        raise BadInput(f"door estimate: the door opens by pushing (opens: {estimate.opens}, from the direction "
                       "trials); the thesis's base path pulls doors open (sec. 6.1.2), so no path is planned")
    return _plan(estimate, robot, settings, inputs)


def _plan(estimate: DoorEstimate, robot: RobotModel, cfg: PlannerSettings, inputs: tuple) -> BasePath:
    """The phases: start, choice of motion, safe margin, Hermite pieces, time law, checks, result."""
    geom = DoorGeometry.from_estimate(estimate, robot, door_width=cfg.door_width, wall=cfg.wall)
    g = canonical_geometry(geom)
    start, warnings = _start_state(estimate, geom, cfg)
    cand, best, ideal, timed, rate = _choose_motion(g, start, robot, cfg)
    nominal = nominal_poses(margin_angles(start.phi, cfg.open_angle, cfg.resolution_deg), cand["phi"][best], ideal)
    margin = safe_margin(g, start.phi, cfg.open_angle, nominal, cfg.resolution_deg, cfg.resolution_m)
    cusps = len(timed.pieces) - 1
    validation, chk = validate(timed.pose, timed.v, timed.omega, g, margin, robot, cusps,
                               _choice(cand, best, cusps, rate))
    warnings += _validation_warnings(validation, cfg.open_angle)
    mc = ([monte_carlo(timed.pose, timed.t, g, e, cfg.mc_runs, cfg.seed + k) for k, e in enumerate(cfg.mc_errors)]
          if cfg.mc_runs > 0 else [])
    return _assemble(timed, chk, timed.pieces, margin, geom, estimate, robot, cfg, validation, mc, warnings, inputs)


def _start_state(estimate: DoorEstimate, geom: DoorGeometry,
                 settings: PlannerSettings) -> tuple[_Start, list[str]]:
    """The start pose (canonical side) and what it holds.

    With warnings when it differs from the estimation phase's door angle or violates a
    constraint.
    """
    start = np.array(settings.start_pose if settings.start_pose is not None else estimate.base_pose, dtype=float)
    if start.shape != (3,) or not np.all(np.isfinite(start)):
        raise InvalidParameter("start_pose", f"must be x, y, yaw (finite), got {settings.start_pose!r}")
    start_c = mirror_pose(start, geom.side)
    g = canonical_geometry(geom)
    st0 = pose_checks(start_c, g)
    if not bool(st0["reach"]):
        raise BadInput(
            f"start pose {np.round(start, 4).tolist()} cannot hold the knob: J1 is "
            f"{float(np.hypot(*j1_position(start_c, g))):.3f} m from the hinge (radius {g.radius:.3f} m, "
            f"forearm {g.forearm:.3f} m, wrist {g.wrist:.3f} m)"
        )
    phi_s, q1_s, q4_s = float(st0["phi"]), float(st0["q1"]), float(st0["q4"])
    if not settings.open_angle > phi_s + math.radians(1):
        raise InvalidParameter(
            "open_angle_deg",
            f"{settings.open_angle_deg:g} deg: the door is already at {math.degrees(phi_s):.1f} deg; ask for more")
    warnings: list[str] = []
    if abs(phi_s - estimate.door_angle_end) > math.radians(2):
        warnings.append(
            f"with J2/J3 locked at theta2d/theta3d the arm holds the door at {math.degrees(phi_s):.1f} deg, "
            f"not the {math.degrees(estimate.door_angle_end):.1f} deg the estimation phase left it at "
            "(the arm re-extends); the path starts from there"
        )
    if not bool(st0["valid"]):
        warnings.append(
            f"start pose violates a constraint (q4 {math.degrees(q4_s):.1f} deg, "
            f"clearance {float(st0['clearance']):.3f} m)"
        )
    return _Start(pose=start_c, phi=phi_s, q1=q1_s, q4=q4_s), warnings


def _choose_motion(g: DoorGeometry, start: _Start, robot: RobotModel,
                   settings: PlannerSettings) -> tuple[dict[str, np.ndarray], int, np.ndarray, TimedPath, float]:
    """The candidate motions (with their ``score``), the chosen one's index, poses, timed path and rate.

    The rate is the chosen path's success in the choice's own Monte-Carlo (``choose_candidate``).
    """
    cand = configuration_candidates(g, start.phi, start.q1, start.q4, settings.open_angle)
    pose = candidate_poses(cand, g)
    scored = score_candidates(pose, g)
    score = scored["score"]
    if not np.isfinite(score).any():
        raise NotConverged(
            f"no valid base path to {settings.open_angle_deg:g} deg from the start pose (door at "
            f"{math.degrees(start.phi):.1f} deg, q1 {math.degrees(start.q1):.1f}, q4 {math.degrees(start.q4):.1f} deg): "
            f"every candidate violates reach, a joint limit or collision (best q4 margin "
            f"{math.degrees(np.nanmax(scored['q4_margin'])):.1f} deg)"
        )

    def drive(ideal: np.ndarray) -> TimedPath:
        pieces = path_pieces(ideal, settings.knot_spacing)
        return timed_samples(pieces, float(start.pose[2]), robot, settings.accel_limit, settings.dt)

    best, timed, rate = choose_candidate(pose, score, g, drive)
    return {**cand, "score": score}, best, pose[best], timed, rate


def _choice(cand: dict[str, np.ndarray], best: int, cusps: int, rate: float) -> dict:
    """What was chosen among the candidates (reported in ``validation["choice"]``)."""
    return {"family": "q4 schedule" if cand["family"][best] == 0 else "q1 schedule",
            "door_wait_fraction": float(cand["sigma_a"][best]),
            "schedule_fraction": float(cand["sigma_b"][best]),
            "target_deg": math.degrees(float(cand["target"][best])),
            "late_target_deg": math.degrees(float(cand["late_target"][best])),
            "late_start_fraction": float(cand["late_start"][best]),
            "choice_success_rate": rate,
            "candidates": int(len(cand["phi"])), "valid_candidates": int(np.isfinite(cand["score"]).sum()),
            "cusps": cusps}


def _validation_warnings(validation: dict, phi_t: float) -> list[str]:
    """Warnings for invalid samples and a final door angle off the target."""
    warnings = []
    if not validation["all_valid"]:
        warnings.append(f"{validation['n_invalid']} path samples violate a constraint")
    if abs(validation["final_door_angle_deg"] - math.degrees(phi_t)) > 1.0:
        warnings.append(f"the path ends with the door at {validation['final_door_angle_deg']:.1f} deg, "
                        f"not {math.degrees(phi_t):.1f} deg")
    return warnings


def _assemble(timed: TimedPath, chk: dict[str, np.ndarray], pieces: list[PathPiece], margin: SafeMargin,
              geom: DoorGeometry, estimate: DoorEstimate, robot: RobotModel, settings: PlannerSettings,
              validation: dict, mc: list, warnings: list[str], inputs: tuple) -> BasePath:
    """The :class:`BasePath` on the door's own side (mirrored back from the canonical side)."""
    out = mirror_pose(timed.pose, geom.side)
    s = 1.0 if geom.side > 0 else -1.0
    knots_c = np.concatenate([piece.knot_poses for piece in pieces])
    b = robot.base
    return BasePath(
        t=timed.t, x=out[:, 0], y=out[:, 1], yaw=np.unwrap(out[:, 2]),
        v=timed.v, omega=s * timed.omega, door_angle=chk["phi"], q1=s * chk["q1"], q4=s * chk["q4"],
        theta2d=float(estimate.theta2d), theta3d=float(estimate.theta3d), side=geom.side,
        open_angle=settings.open_angle, knots=mirror_pose(knots_c, geom.side),
        spline=[piece.spline for piece in pieces], validation=validation, monte_carlo=mc,
        limits={"max_speed_mps": b.max_speed, "max_yaw_rate_radps": b.max_yaw_rate,
                "max_wheel_speed_mps": b.max_wheel_speed, "wheel_track_m": b.wheel_track,
                "accel_limit_mps2": settings.accel_limit, "q4_limits_rad": list(geom.q4_limits),
                "q1_limits_rad": list(geom.q1_limits), "footprint_m": list(geom.footprint),
                "door_width_m": geom.door_width, "wall": geom.wall,
                "margin_resolution_deg": math.degrees(float(margin.phi[1] - margin.phi[0])),
                "margin_resolution_m": margin.resolution},
        margin=margin, geometry=geom,
        estimate={"radius_m": estimate.radius, "knob_height_m": estimate.knob_height,
                  "method": estimate.method, "hinge_side": estimate.hinge_side},
        warnings=tuple(warnings), inputs=tuple(inputs),
    )




def plan_from_options(estimate: DoorEstimate, robot: RobotModel, *, start_pose: tuple[float, float, float] | None = None,
                      inputs: tuple = (), **settings) -> BasePath:
    """:func:`plan_path` with ``OPTIONS`` values: the start pose's yaw given in degrees.

    Parameters
    ----------
    estimate : DoorEstimate
        The door estimate.
    robot : RobotModel
        The door robot.
    start_pose : (x, y, yaw_deg), optional
        Base pose in {G}: m, m and degrees; default the estimate's ``base_pose``.
    inputs : tuple of str
        File paths recorded in the result's envelope.
    **settings
        The other keyword options of :func:`plan_path`.

    Returns
    -------
    BasePath
        As :func:`plan_path`.

    Raises
    ------
    InvalidParameter, BadInput, NotConverged
        As :func:`plan_path`.
    """
    pose = None if start_pose is None else (start_pose[0], start_pose[1], math.radians(start_pose[2]))
    return plan_path(estimate, robot, start_pose=pose, inputs=inputs, **settings)
