"""Door estimation from a trial opening, Eq. (4.6)-(4.9): circle fits, uncertainty, the estimate.

Frames ({B} base, {O} arm, {G} door), the door angle and ``side`` are those of
``mrrtool.kinematics``, which also holds the arm's forward kinematics, Eq. (4.3)-(4.5).
The knob's path comes from one of three sources: the thesis arm's kinematics (a robot file that
states ``[arm]``), the forward kinematics of the robot file's ``[chain]`` (any serial arm, a robot
file made from a URDF) or recorded grasp poses; the last two are reported in their base frame
(``PoseDoorEstimate``).

Estimation assumption (where the thesis is silent): the door is closed (phi = 0) at the
first sample of the estimation window (it was latched when grasped); this fixes the
direction of x_G and hence the base heading in {G}. ``initial_door_angle`` overrides it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..chain import KinematicChain
from ..display import Displayed
from ..errors import BadInput, InvalidParameter, ModelMismatch, NotConverged
from ..kinematics import base_to_o, forward_kinematics, o_to_base, theta2d_for_height, wrap_angle, wrist_direction
from ..log import JointLog
from ..results import envelope
from ..robot import RobotModel
from .arc_check import ArcCheck, check_arc
from .direction import OpeningDirection
from .options import DIRECTIONS, FIT_CHOICES, METHODS
from .pose_fit import GraspCheck, check_rigid_grasp, fit_arc_with_yaw

SCHEMA = "mrrtool.door/1"
TILT_TOLERANCE_DEG = 2.0  # projecting a circle tilted this much onto the horizontal shrinks it by 0.06 %


# --------------------------------------------------------------------------------------
# circle fits on planar points (N, 2); each returns (cx, cy, r)


def fit_circle_kasa(p: np.ndarray) -> tuple[float, float, float]:
    """The thesis's linear least squares, Eq. (4.6)-(4.8), in its own parameterisation.

    Rows of P are [1, 2 L_x, 2 L_y], W = L_x^2 + L_y^2, lambda = [r^2 - x1^2 - y1^2, -x1, -y1];
    with {O} parallel to {G} the centre (hinge) in {O} is (-x1, -y1) = (lambda_2, lambda_3).
    Biased towards small radii on short noisy arcs (the thesis's own caveat, sec. 4.5.2).

    Parameters
    ----------
    p : (N, 2) array_like
        Planar knob points, m.

    Returns
    -------
    cx, cy, r : float
        Centre and radius, m.
    """
    p = np.asarray(p, dtype=float)
    P = np.column_stack([np.ones(len(p)), 2 * p[:, 0], 2 * p[:, 1]])
    W = p[:, 0] ** 2 + p[:, 1] ** 2
    lam, *_ = np.linalg.lstsq(P, W, rcond=None)
    x1, y1 = -lam[1], -lam[2]
    r2 = lam[0] + x1 * x1 + y1 * y1
    return float(-x1), float(-y1), float(math.sqrt(max(r2, 0.0)))


def _centred(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The points' mean c and the centred X, Y with Z = X^2 + Y^2 (the algebraic fits' prelude)."""
    p = np.asarray(p, dtype=float)
    c = p.mean(axis=0)
    X, Y = p[:, 0] - c[0], p[:, 1] - c[1]
    return c, X, Y, X * X + Y * Y


def fit_circle_taubin(p: np.ndarray) -> tuple[float, float, float]:
    """Taubin's algebraic fit (SVD form, after Chernov): nearly unbiased, never fails.

    Parameters and Returns as :func:`fit_circle_kasa`.
    """
    c, X, Y, Z = _centred(p)
    zm = Z.mean()
    z0 = (Z - zm) / (2 * math.sqrt(zm))
    _, _, vt = np.linalg.svd(np.column_stack([z0, X, Y]), full_matrices=False)
    a = vt[2].copy()
    a0 = a[0] / (2 * math.sqrt(zm))
    a3 = -zm * a0
    cx, cy = -a[1] / (2 * a0), -a[2] / (2 * a0)
    r = math.sqrt(a[1] ** 2 + a[2] ** 2 - 4 * a0 * a3) / (2 * abs(a0))
    return float(cx + c[0]), float(cy + c[1]), float(r)


def fit_circle_hyper(p: np.ndarray) -> tuple[float, float, float]:
    """Al-Sharadqah & Chernov's 'hyper' fit (HyperSVD): algebraic, essential bias removed.

    Parameters and Returns as :func:`fit_circle_kasa`.
    """
    c, X, Y, Z = _centred(p)
    M = np.column_stack([Z, X, Y, np.ones_like(Z)])
    _, s, vt = np.linalg.svd(M, full_matrices=False)
    v = vt.T
    if s[3] / s[0] < 1e-12:
        a = v[:, 3]
    else:
        Wm = v @ np.diag(s) @ vt
        R = M.mean(axis=0)
        N = np.array([[8 * R[0], 4 * R[1], 4 * R[2], 2.0],
                      [4 * R[1], 1.0, 0.0, 0.0],
                      [4 * R[2], 0.0, 1.0, 0.0],
                      [2.0, 0.0, 0.0, 0.0]])
        ev, evec = np.linalg.eig(Wm @ np.linalg.inv(N) @ Wm)
        ev = ev.real
        order = np.argsort(ev)
        pos = [k for k in order if ev[k] > 0]
        k = pos[0] if pos else order[0]
        a = np.linalg.solve(Wm, evec[:, k].real)
    cx, cy = -a[1] / (2 * a[0]), -a[2] / (2 * a[0])
    r = math.sqrt(a[1] ** 2 + a[2] ** 2 - 4 * a[0] * a[3]) / (2 * abs(a[0]))
    return float(cx + c[0]), float(cy + c[1]), float(r)


def fit_circle_geometric(p: np.ndarray, seed: tuple[float, float, float] | None = None
                         ) -> tuple[float, float, float]:
    """Orthogonal-distance (geometric) fit: minimise sum (|p_k - c| - r)^2, Levenberg-Marquardt.

    Seeded by the hyper fit. Unlike Eq. (4.8) this is the maximum-likelihood estimate for
    isotropic Gaussian noise on the knob positions, hence accurate on short arcs.

    Parameters
    ----------
    p : (N, 2) array_like
        Planar knob points, m.
    seed : (cx, cy, r), optional
        Start of the iteration, m; default the hyper fit.

    Returns
    -------
    cx, cy, r : float
        Centre and radius, m.

    Raises
    ------
    NotConverged
        The Levenberg-Marquardt iteration did not converge.
    """
    from scipy import optimize

    p = np.asarray(p, dtype=float)
    x0 = np.array(seed if seed is not None else fit_circle_hyper(p), dtype=float)
    shift = p.mean(axis=0)
    q = p - shift
    x0[:2] -= shift

    def fun(x):
        return np.hypot(q[:, 0] - x[0], q[:, 1] - x[1]) - x[2]

    def jac(x):
        d = np.hypot(q[:, 0] - x[0], q[:, 1] - x[1])
        d = np.where(d > 0, d, 1e-12)
        return np.column_stack([-(q[:, 0] - x[0]) / d, -(q[:, 1] - x[1]) / d, -np.ones(len(q))])

    sol = optimize.least_squares(fun, x0, jac=jac, method="lm", xtol=1e-12, ftol=1e-12)
    if not sol.success or not np.all(np.isfinite(sol.x)):
        raise NotConverged(f"geometric circle fit did not converge: {sol.message}")
    cx, cy, r = sol.x
    return float(cx + shift[0]), float(cy + shift[1]), float(abs(r))


FITS = {
    "kasa": fit_circle_kasa,
    "taubin": fit_circle_taubin,
    "hyper": fit_circle_hyper,
    "geometric": fit_circle_geometric,
}


def circle_covariance(p: np.ndarray, cx: float, cy: float, r: float) -> tuple[np.ndarray, float]:
    """Linearised covariance of (cx, cy, r) under the geometric residual model, and the rms.

    cov = s^2 (J^T J)^-1 with s^2 = RSS / (N - 3): the Gauss-Newton covariance of the
    orthogonal-distance fit (valid for the geometric fit; for the algebraic fits it describes
    the spread, not their bias).

    Parameters
    ----------
    p : (N, 2) array_like
        Planar knob points, m.
    cx, cy, r : float
        The fitted circle, m.

    Returns
    -------
    cov : (3, 3) ndarray
        Covariance of (cx, cy, r), m² (all inf when J^T J is singular).
    rms : float
        RMS radial residual, m.
    """
    p = np.asarray(p, dtype=float)
    dx, dy = p[:, 0] - cx, p[:, 1] - cy
    d = np.hypot(dx, dy)
    res = d - r
    J = np.column_stack([-dx / d, -dy / d, -np.ones(len(p))])
    dof = max(len(p) - 3, 1)
    s2 = float(res @ res) / dof
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((3, 3), np.inf)
    return cov, float(math.sqrt(float(res @ res) / len(p)))


# --------------------------------------------------------------------------------------
# the estimate


@dataclass(frozen=True, eq=False, repr=False)
class DoorEstimate(Displayed):
    """Door parameters and the base's pose from a trial opening, Eq. (4.1)-(4.9).

    SI units and radians; frames {B} (base), {O} (arm) and {G} (door) as in the module docstring.

    Attributes
    ----------
    method : str
        The position-only circle fit asked for: ``geometric``, ``hyper``, ``taubin`` or ``kasa``.
    radius : float
        r, hinge axis to knob, m.
    knob_height : float
        h, knob above {O}'s origin, m (Eq. 4.2).
    hinge_in_base : (2,) ndarray
        Hinge axis position in {B}, m -- needs no base heading (the fit runs in {O}).
    hinge_in_arm : (2,) ndarray
        Hinge axis position in {O}, m.
    base_in_door_frame : (2,) ndarray
        The thesis's (x1, y1): {O}'s origin in {G}, m.
    base_pose : (3,) ndarray
        Base pose (x, y, yaw) in {G}, m, m, rad (needs the closed-at-start assumption).
    side : int
        +1 hinge on the robot's right, -1 on its left.
    opens : str
        "pull" (the door opens towards the robot) or "push" (away from it; its door angle
        decreases as it opens, ``door_angle_end`` < ``door_angle_start``).
    door_angle_start, door_angle_end : float
        Door angle at the window's first / last sample, rad.
    grasp_yaw : float
        Horizontal angle of the wrist link (J4 -> knob) from the leaf's inward normal reversed
        (-n), ccw in {G}, rad; 0 = gripper square to the leaf. The grasp is rigid, so this is
        constant; the planner uses it. 0 when the knob poses came from a recording.
    theta2d, theta3d : float
        J2, J3 angles that hold the knob height, Eq. (4.9), rad (nan, with a warning, when
        recorded knob poses are out of the robot's reach).
    arc_deg : float
        Angle the knob swept about the fitted hinge, degrees.
    rms : float
        RMS residual of the knob points about the fit, m.
    n_samples : int
        Samples in the estimation window.
    window : tuple of 2 float
        Times of the window's first and last sample, s.
    sigma : dict of str to float
        1-sigma of ``radius_m``, ``knob_height_m``, ``hinge_in_base_x_m``, ``hinge_in_base_y_m``
        (m) and ``theta2d_rad`` (rad).
    ci95 : dict of str to (float, float)
        95 % intervals of the same quantities.
    warnings : tuple of str
        Short arc, tilted arc, slipping grasp, unreachable knob, kasa's bias...
    robot : str
        Name of the robot used.
    link_lengths : tuple of 4 float
        The robot's l1..l4, m (``Arm.link_lengths``).
    mount : tuple of 3 float
        The robot's arm mount [ahead, left, up], m (``Arm.mount``).
    max_radius_sigma : float or None
        The requested largest 1-sigma of r, m; None: not checked.
    extra_degrees_needed : float
        About how many more degrees of opening would bring the 1-sigma of r down to
        ``max_radius_sigma``; 0 when it is met.
    inputs : tuple of str
        Input paths recorded in the result.
    fit : str
        "pose-aided" (position and yaw, ``pose_fit``) or "position-only" (``method``).
    pose_source : str
        Where the knob poses came from (the arm's kinematics, a /tf chain, a topic).
    yaw_noise : float or None
        Orientation noise the pose-aided fit's residuals show, rad (None: not used).
    grasp_check : GraspCheck or None
        The rigid-grasp check (``pose_fit.GraspCheck``; None without orientation).
    arc_tilt, arc_tilt_sigma : float
        Tilt of the arc's plane from the horizontal and its 1-sigma, rad.
    points_base : (N, 2) ndarray or None
        Knob points in {B}, m (for plots; not in ``to_dict``).
    opening_direction : OpeningDirection or None
        The opening direction from trial pushes before the estimation, when the log has them.
    arc_check : ArcCheck or None
        Whether the knob's path is a circular arc: fit residual against the path's noise, the
        curvature's significance (``arc_check``).
    forced : bool
        The path failed the arc test and the estimate was asked for anyway (``force``).
    hinge_side : str
        ``right`` or ``left`` (property).
    opening_sense : str
        ``ccw`` or ``cw``: how the door turns as it opens, seen from above (property).
    arc_too_short : bool
        Whether ``extra_degrees_needed`` > 0 (property).
    """

    method: str
    radius: float
    knob_height: float
    hinge_in_base: np.ndarray
    hinge_in_arm: np.ndarray
    base_in_door_frame: np.ndarray
    base_pose: np.ndarray
    side: int
    door_angle_start: float
    door_angle_end: float
    grasp_yaw: float
    theta2d: float
    theta3d: float
    arc_deg: float
    rms: float
    n_samples: int
    window: tuple[float, float]
    sigma: dict = field(default_factory=dict)
    ci95: dict = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    robot: str = ""
    link_lengths: tuple[float, float, float, float] = (0.25, 0.35, 0.35, 0.15)
    mount: tuple[float, float, float] = (0.30, 0.0, 0.55)
    max_radius_sigma: float | None = None
    extra_degrees_needed: float = 0.0
    inputs: tuple = ()
    fit: str = "position-only"
    pose_source: str = ""
    yaw_noise: float | None = None
    grasp_check: GraspCheck | None = None
    arc_tilt: float = float("nan")
    arc_tilt_sigma: float = float("nan")
    points_base: np.ndarray | None = field(default=None, repr=False)
    opening_direction: OpeningDirection | None = None
    arc_check: ArcCheck | None = None
    forced: bool = False
    opens: str = "pull"

    @property
    def hinge_side(self) -> str:
        """``right`` (hinge on the robot's right, ``side`` +1) or ``left``."""
        return "right" if self.side > 0 else "left"

    @property
    def opening_sense(self) -> str:
        """``ccw`` or ``cw``: how the door turns as it opens, seen from above.

        A door hinged on the robot's right turns ccw pulled, cw pushed.
        """
        return "ccw" if (self.side > 0) == (self.opens == "pull") else "cw"

    @property
    def arc_too_short(self) -> bool:
        """Whether the 1-sigma of r exceeds ``max_radius_sigma`` (more opening needed)."""
        return self.extra_degrees_needed > 0

    def to_dict(self) -> dict:
        """The estimate as a JSON-ready document (schema ``mrrtool.door/1``, units in the keys)."""
        d = envelope(SCHEMA, list(self.inputs))
        d.update(
            method=self.method,
            fit=self.fit,
            pose_source=self.pose_source,
            orientation_noise_rad=self.yaw_noise,
            grasp_check=None if self.grasp_check is None else self.grasp_check.to_dict(),
            arc_tilt_deg=math.degrees(self.arc_tilt),
            arc_tilt_sigma_deg=math.degrees(self.arc_tilt_sigma),
            robot=self.robot,
            radius_m=self.radius,
            knob_height_m=self.knob_height,
            knob_height_above_floor_m=self.knob_height + self.mount[2],
            hinge_in_base_m=list(self.hinge_in_base),
            hinge_in_arm_frame_m=list(self.hinge_in_arm),
            base_in_door_frame_m=list(self.base_in_door_frame),
            base_pose_in_door_frame=list(self.base_pose),
            hinge_side=self.hinge_side,
            opens=self.opens,
            opening_sense=self.opening_sense,
            door_angle_start_deg=math.degrees(self.door_angle_start),
            door_angle_end_deg=math.degrees(self.door_angle_end),
            grasp_yaw_rad=self.grasp_yaw,
            theta2d_rad=self.theta2d,
            theta3d_rad=self.theta3d,
            arc_deg=self.arc_deg,
            rms_m=self.rms,
            n_samples=self.n_samples,
            window_s=list(self.window),
            sigma=dict(self.sigma),
            ci95={k: list(v) for k, v in self.ci95.items()},
            max_radius_sigma_m=self.max_radius_sigma,
            arc_too_short=self.arc_too_short,
            extra_degrees_needed=self.extra_degrees_needed,
            warnings=list(self.warnings),
            link_lengths_m=list(self.link_lengths),
            mount_m=list(self.mount),
            frames=("{B} base: x fwd, y left; {O} arm: {B} turned +90 deg about z at mount; "
                    "{G} door: origin on hinge at {O} height, closed leaf on x, y to the opening side"),
        )
        if self.arc_check is not None:
            d["arc_check"] = self.arc_check.to_dict()
        d["forced"] = self.forced
        if self.opening_direction is not None:
            d["opening_direction"] = self.opening_direction.to_dict()
        return d


@dataclass(frozen=True, eq=False)
class PoseDoorEstimate(DoorEstimate):
    """A door estimate from grasp poses (recorded, or the chain's forward kinematics), in their base frame.

    ``knob_height`` is the knob's height in it (not above the robot file's arm mount) and
    ``knob_height_above_floor_m`` is null (where the floor lies is not known); the hinge is in it
    already (docs/design.md, "Door estimation from recorded poses").
    """

    @classmethod
    def in_base_frame(cls, est: DoorEstimate, robot: RobotModel, notes: tuple[str, ...] = ()) -> PoseDoorEstimate:
        """``estimate_door_from_poses``'s result (heights above the mount of ``robot``) in the base frame."""
        mz = float(robot.arm.mount[2])
        lo, hi = est.ci95["knob_height_m"]
        fields = {f.name: getattr(est, f.name) for f in dataclasses.fields(est)}
        fields.update(knob_height=est.knob_height + mz, ci95={**est.ci95, "knob_height_m": (lo + mz, hi + mz)},
                      warnings=est.warnings + tuple(notes))
        return cls(**fields)

    def to_dict(self) -> dict:
        """As :meth:`DoorEstimate.to_dict`, with ``knob_height_above_floor_m`` null."""
        d = super().to_dict()
        d["knob_height_above_floor_m"] = None
        return d


def door_estimate_from_dict(d: dict, source: str = "door JSON") -> DoorEstimate:
    """Rebuild a DoorEstimate from its ``to_dict()`` (what ``plan-path`` reads).

    Parameters
    ----------
    d : dict
        A ``mrrtool.door/1`` document.
    source : str
        Where it came from, for the messages.

    Returns
    -------
    DoorEstimate
        The estimate; fields the document does not carry back (``grasp_check``,
        ``points_base``, the arc tilt, ``opening_direction``...) keep their defaults.

    Raises
    ------
    BadInput
        Another schema, a missing or malformed key, a null ``theta2d_rad`` (knob out of reach
        when estimated), or a radius that is not positive.
    """
    if not isinstance(d, dict) or d.get("schema") != SCHEMA:
        found = d.get("schema") if isinstance(d, dict) else type(d).__name__
        raise BadInput(f"{source}: expected a {SCHEMA} document (the JSON of a door estimate), found {found!r}")
    if "theta2d_rad" in d and d["theta2d_rad"] is None:
        why = next((w for w in d.get("warnings", ()) if isinstance(w, str) and "theta2d" in w), None)
        raise BadInput(f"{source}: theta2d_rad is null: " + (
            why or f"the knob was out of reach of robot {d.get('robot')!r} when it was estimated")
            + "; planning needs the thesis door arm's theta2d: estimate again with the robot file used for planning")
    try:
        if d["hinge_side"] not in ("right", "left"):
            raise ValueError(f"hinge_side must be 'right' or 'left', got {d['hinge_side']!r}")
        side = 1 if d["hinge_side"] == "right" else -1
        if d.get("opens", "pull") not in DIRECTIONS:
            raise ValueError(f"opens must be 'pull' or 'push', got {d['opens']!r}")
        est = DoorEstimate(
            method=str(d["method"]),
            fit=str(d.get("fit", "position-only")),
            pose_source=str(d.get("pose_source", "")),
            yaw_noise=None if d.get("orientation_noise_rad") is None else float(d["orientation_noise_rad"]),
            radius=float(d["radius_m"]),
            knob_height=float(d["knob_height_m"]),
            hinge_in_base=np.array(d["hinge_in_base_m"], dtype=float),
            hinge_in_arm=np.array(d.get("hinge_in_arm_frame_m", [np.nan, np.nan]), dtype=float),
            base_in_door_frame=np.array(d["base_in_door_frame_m"], dtype=float),
            base_pose=np.array(d["base_pose_in_door_frame"], dtype=float),
            side=side,
            opens=str(d.get("opens", "pull")),
            door_angle_start=math.radians(float(d.get("door_angle_start_deg", 0.0))),
            door_angle_end=math.radians(float(d.get("door_angle_end_deg", 0.0))),
            grasp_yaw=float(d.get("grasp_yaw_rad", 0.0)),
            theta2d=float(d["theta2d_rad"]),
            theta3d=float(d["theta3d_rad"]),
            arc_deg=float(d.get("arc_deg", float("nan"))),
            rms=float(d.get("rms_m", float("nan"))),
            n_samples=int(d.get("n_samples", 0)),
            window=tuple(d.get("window_s", (float("nan"), float("nan")))),
            sigma=dict(d.get("sigma", {})),
            ci95={k: tuple(v) for k, v in d.get("ci95", {}).items()},
            warnings=tuple(d.get("warnings", ())),
            robot=str(d.get("robot", "")),
            link_lengths=tuple(d.get("link_lengths_m", (0.25, 0.35, 0.35, 0.15))),
            mount=tuple(d.get("mount_m", (0.30, 0.0, 0.55))),
        )
    except (KeyError, TypeError, ValueError, AttributeError) as err:
        raise BadInput(f"{source}: malformed {SCHEMA} document: {type(err).__name__}: {err}") from None
    shapes = {"hinge_in_base_m": (est.hinge_in_base, (2,)), "base_in_door_frame_m": (est.base_in_door_frame, (2,)),
              "base_pose_in_door_frame": (est.base_pose, (3,))}
    for key, (arr, shape) in shapes.items():
        if arr.shape != shape or not np.all(np.isfinite(arr)):
            raise BadInput(f"{source}: {key} must be {shape[0]} finite numbers, found {d[key]!r}")
    if not (math.isfinite(est.radius) and est.radius > 0):
        raise BadInput(f"{source}: radius_m must be a positive number, found {d['radius_m']!r}")
    return est


def estimation_window(log: JointLog, window: tuple[float | None, float | None] | None) -> tuple[float, float]:
    """The window to use: ``window`` if given, else meta ``phases["estimation"]``, else the whole log.

    Parameters
    ----------
    log : JointLog
        The log (its ``t`` and ``meta``).
    window : (t0, t1) or None
        The window asked for, s; either side None for the log's edge.

    Returns
    -------
    t0, t1 : float
        The window, s.

    Raises
    ------
    BadInput
        ``meta["phases"]["estimation"]`` is not [t0, t1].
    """
    return _window(log.t, log.meta, window)


def _window(t: np.ndarray, meta: dict, window: tuple[float | None, float | None] | None) -> tuple[float, float]:
    if window is not None:
        lo = t[0] if window[0] is None else float(window[0])
        hi = t[-1] if window[1] is None else float(window[1])
        return float(lo), float(hi)
    phases = meta.get("phases") or {}
    est = phases.get("estimation") if isinstance(phases, dict) else None
    if est is not None:
        try:
            lo, hi = float(est[0]), float(est[1])
        except (TypeError, ValueError, IndexError):
            raise BadInput(f"{meta.get('source', 'log')}: meta phases.estimation must be [t0, t1], got {est!r}") from None
        return lo, hi
    return float(t[0]), float(t[-1])


def _edge_angle(t: np.ndarray, ang: np.ndarray, first: bool) -> float:
    """Knob angle at the window's first (last) sample.

    A quadratic fitted to the first (last) 2 % of samples, evaluated there (averages the noise
    without the drift bias of a mean).
    """
    k = min(len(ang), max(5, len(ang) // 50))
    sl = slice(0, k) if first else slice(len(ang) - k, len(ang))
    tt, aa = t[sl] - t[sl][0], ang[sl]
    if np.ptp(tt) <= 0:
        return float(np.mean(aa))
    c = np.polyfit(tt, aa, 2 if k >= 10 else 1)
    return float(np.polyval(c, tt[0] if first else tt[-1]))


def arc_tilt(points: np.ndarray) -> tuple[float, float]:
    """Tilt of the arc's plane from the horizontal and its 1-sigma, rad.

    The plane z = a + b x + c y by least squares on the knob points (N, 3) (vertical residuals:
    the plane is near horizontal when the hinge is vertical); tilt = atan(|(b, c)|), its sigma
    from the regression covariance propagated through |(b, c)|. On a short arc the direction
    across the chord is poorly determined (a few millimetres of sagitta), so the sigma matters.

    Parameters
    ----------
    points : (N, 3) array_like
        Knob points, m.

    Returns
    -------
    tilt, sigma : float
        The tilt and its 1-sigma, rad (nan, inf when the plane is undetermined).
    """
    p = np.asarray(points, dtype=float)
    xy = p[:, :2] - p[:, :2].mean(axis=0)
    A = np.column_stack([np.ones(len(p)), xy])
    coef, *_ = np.linalg.lstsq(A, p[:, 2], rcond=None)
    res = p[:, 2] - A @ coef
    s2 = float(res @ res) / max(len(p) - 3, 1)
    try:
        cov = s2 * np.linalg.inv(A.T @ A)[1:, 1:]
    except np.linalg.LinAlgError:
        return float("nan"), float("inf")
    g = np.hypot(coef[1], coef[2])
    grad = coef[1:] / g if g > 0 else np.zeros(2)
    sd = math.sqrt(max(float(grad @ cov @ grad), 0.0)) if g > 0 else math.sqrt(max(float(np.trace(cov)) / 2, 0.0))
    return float(math.atan(g)), float(sd / (1 + g * g))


def estimate_door(
    log: JointLog,
    robot: RobotModel,
    *,
    method: str = "geometric",
    fit: str = "auto",
    window: tuple[float | None, float | None] | None = None,
    max_radius_sigma: float | None = 0.01,
    initial_door_angle: float = 0.0,
    opens: str = "pull",
    force: bool = False,
    inputs: tuple = (),
) -> DoorEstimate:
    """Estimate r, h, the hinge and the base pose from the knob's arc, Eq. (4.1)-(4.9).

    A robot that states no ``[arm]`` but has a ``chain`` (a robot file from a URDF) is estimated
    through the chain's forward kinematics instead (:func:`estimate_door_from_chain`).

    Parameters
    ----------
    log : JointLog
        ``q`` for (at least) the first five joints of ``robot`` (J1..J5), rad; for a chain
        robot, of every joint of its chain.
    robot : RobotModel
        The door robot (``robot.arm.link_lengths``, ``robot.arm.mount``), or a robot with a
        ``chain``.
    method : str
        "geometric" (default: orthogonal-distance fit seeded by the hyper fit), "hyper",
        "taubin", or "kasa" (the thesis's linear least squares, Eq. 4.8): the position-only fit.
    fit : str
        "auto" (default): the pose-aided fit (knob position and the wrist's yaw,
        ``pose_fit.fit_arc_with_yaw``) unless the rigid-grasp check fails, then the
        position-only ``method`` with a warning; "pose": the pose-aided fit even then;
        "position": the position-only fit.
    window : (t0, t1) or None
        Estimation window, s (either side None: the log's edge); None: meta
        ``phases["estimation"]``, else the whole log.
    max_radius_sigma : float or None
        m; when the 1-sigma of r exceeds it, a warning names how many more degrees of opening
        would be needed, assuming the same sampling per degree (sigma_r ~ arc^-2.5 at fixed
        samples per degree, arc^-2 at fixed N, for the position-only fit; arc^-1.5 and arc^-1
        for the pose-aided fit, whose radius comes from the chord). None: no check.
    initial_door_angle : float
        Door angle at the window's first sample, rad (0: closed).
    opens : str
        "pull" (towards the robot, the thesis's doors) or "push" (away from it; the direction
        trials' answer, ``door.direction``): the knob of a door hinged on the same side sweeps
        the other way, so the hinge side follows from the sweep and this.
    force : bool
        Give the estimate even when the knob's path is not a circular arc (``arc_check``),
        marked ``forced``; else such a path is refused.
    inputs : tuple
        Input file names recorded in the result's JSON envelope.

    Returns
    -------
    DoorEstimate
        r, h, the hinge in {B} and {O}, the base pose in {G}, theta2d/theta3d, 1-sigma and
        95 % intervals (of the fit used), warnings; a ``PoseDoorEstimate`` (in the chain's base
        frame) for a chain robot.

    Raises
    ------
    InvalidParameter
        Unknown ``method`` or ``fit``.
    MissingSignal
        No ``q`` in the log.
    BadInput
        Fewer than five joints, a window without samples, a malformed estimation phase in meta,
        or a knob height out of the arm's reach.
    NotConverged
        Fewer than 10 samples in the window, a knob that did not move, or a failed fit.

    Notes
    -----
    The fit runs in {O} (no base heading needed); the hinge in {B} follows by the fixed
    mount transform. h is the mean of z_e, Eq. (4.2); theta2d, theta3d by Eq. (4.9).
    The knob is at the end of the wrist link, whose horizontal direction (q1 + q4 in {O})
    turns with the leaf when the grasp is rigid: that is the yaw of the pose-aided fit.
    95 % intervals: Gauss-Newton covariance of the fit, t quantile; h: t interval of the mean.
    Both assume independent noise on the samples. The geometric and pose-aided fits and the
    intervals go beyond the thesis's Eq. (4.8): see docs/design.md (Departures from the thesis).

    References
    ----------
    S. Ahmad (2013), sec. 4.5.2, Eq. (4.1)-(4.9); forward kinematics Eq. (4.3)-(4.5).

    Examples
    --------
    A knob swept by J1 alone, J2/J3 at +-0.3 rad, wrist straight: the arc's centre is J1's axis
    ({O}'s origin, 0.30 m ahead of the base centre), its radius the arm's horizontal reach
    l2 cos 0.3 + l3 + l4, and theta2d = 0.3 rad:

    >>> import numpy as np
    >>> from mrrtool.log import JointLog
    >>> from mrrtool.robot import load_robot
    >>> robot = load_robot("mobile-mrr")
    >>> q1 = np.linspace(0.0, 0.2, 50)
    >>> q = np.column_stack([q1, np.full(50, 0.3), np.full(50, -0.3), np.zeros(50), np.zeros(50)])
    >>> log = JointLog(t=np.linspace(0.0, 1.0, 50), joint_names=robot.joint_names[:5], q=q)
    >>> est = estimate_door(log, robot)
    >>> round(est.radius, 4), round(est.theta2d, 4), est.hinge_in_base.round(4).tolist() == [0.3, 0.0], est.fit
    (0.8344, 0.3, True, 'pose-aided')
    """
    _check_choices(method, fit, opens)
    log.require("q", what="door estimation")
    src = log.meta.get("source", "log")
    if robot.unstated and robot.chain is not None:
        return estimate_door_from_chain(log, robot, method=method, fit=fit, window=window,
                                        max_radius_sigma=max_radius_sigma, initial_door_angle=initial_door_angle,
                                        opens=opens, force=force, inputs=inputs)
    robot.require_arm("the door estimate from the arm's joint angles")
    arm = robot.joint_names[:5]
    missing = [n for n in arm if n not in log.joint_names]
    if len(arm) < 5 or missing:
        raise BadInput(f"{src}: door estimation from the arm's joint angles needs the five arm joints of robot "
                       f"{robot.name} ({', '.join(arm)}); the log has {', '.join(log.joint_names)}: give the robot "
                       "file of this arm (`mrrtool robot from-urdf URDF -o robot.toml` makes one) or take the grasp "
                       "pose from the recording (ee_frame, ee_topic)")
    t0, t1 = estimation_window(log, window)
    part = log.window(t0, t1)
    n = part.n_samples
    if n < 10:
        raise NotConverged(f"{src}: estimation window {t0:.3f}:{t1:.3f} s holds {n} samples; need at least 10")
    assert part.q is not None  # log.require above
    q = part.q[:, [log.joint_index(name) for name in arm]]
    tip = forward_kinematics(q, robot.arm.link_lengths)
    wrist = wrist_direction(q)
    return _estimate(part.t, tip, wrist, wrist, robot, src=src, method=method, fit=fit, span=(t0, t1),
                     max_radius_sigma=max_radius_sigma, initial_door_angle=initial_door_angle, opens=opens,
                     inputs=inputs, pose_source="kinematics, Eq. (4.3)-(4.5)", force=force)


def grasp_path(log: JointLog, chain: KinematicChain) -> tuple[np.ndarray, np.ndarray]:
    """The tip's positions (N, 3) and rotations (N, 3, 3) in the chain's base frame, by its forward kinematics.

    Parameters
    ----------
    log : JointLog
        The log; the chain's joints are taken by name.
    chain : KinematicChain
        The arm.

    Returns
    -------
    position, rotation : ndarray

    Raises
    ------
    BadInput, MissingSignal
        The log lacks one of the chain's joints (named), or its angles, or an angle is not finite.
    """
    src = log.meta.get("source", "log")
    missing = [name for name in chain.joint_names if name not in log.joint_names]
    if missing:
        raise BadInput(f"{src}: door estimation by the forward kinematics of the chain {chain.base} -> {chain.tip} "
                       f"needs its joints {', '.join(chain.joint_names)}; the log lacks {', '.join(missing)} (it has "
                       f"{', '.join(log.joint_names)})")
    log.require("q", what="door estimation")  # finite angles at every sample
    assert log.q is not None
    tip = chain.forward(log.q[:, [log.joint_index(name) for name in chain.joint_names]])
    return tip[:, :3, 3], tip[:, :3, :3]


def estimate_door_from_chain(log: JointLog, robot: RobotModel, *, method: str = "geometric", fit: str = "auto",
                             window: tuple[float | None, float | None] | None = None,
                             max_radius_sigma: float | None = 0.01, initial_door_angle: float = 0.0,
                             opens: str = "pull", force: bool = False, inputs: tuple = ()) -> PoseDoorEstimate:
    """Estimate the door from the joint log through the robot file's kinematic chain (any serial arm).

    The grasp point's path and orientation are the chain's forward kinematics
    (``KinematicChain.forward``) of the logged joint angles, taken by the chain's joint names; the
    fit is :func:`estimate_door_from_poses` (pose-aided: the tip's yaw turns with the door when
    the grasp is rigid), reported in the chain's base frame. This replaces the thesis's
    Eq. (4.3)-(4.5), which hold for its 5-link arm only.

    Parameters
    ----------
    log : JointLog
        The trial opening, with the angles of every joint of ``robot.chain``.
    robot : RobotModel
        A robot with a ``chain``.
    method, fit, window, max_radius_sigma, initial_door_angle, opens, force, inputs
        As :func:`estimate_door`.

    Returns
    -------
    PoseDoorEstimate
        Radius, hinge (``hinge_in_base``) and knob height in the chain's base frame.

    Raises
    ------
    InvalidParameter
        The robot has no chain, or an unknown ``method`` or ``fit``.
    BadInput
        The log lacks a chain joint or its angles.
    NotConverged
        As :func:`estimate_door_from_poses`.
    """
    from scipy.spatial.transform import Rotation

    if robot.chain is None:
        raise InvalidParameter("robot", f"robot {robot.name} has no kinematic chain ([chain] of a robot file made "
                                        "from a URDF)")
    chain = robot.chain
    position, rotation = grasp_path(log, chain)
    est = estimate_door_from_poses(log.t, position, Rotation.from_matrix(rotation), robot, meta=log.meta,
                                   pose_source=f"chain {chain.base} -> {chain.tip}, forward kinematics",
                                   method=method, fit=fit, window=window, max_radius_sigma=max_radius_sigma,
                                   initial_door_angle=initial_door_angle, opens=opens, force=force, inputs=inputs)
    return PoseDoorEstimate.in_base_frame(est, robot)


def estimate_door_from_poses(
    t: np.ndarray,
    position: np.ndarray,
    rotation,
    robot: RobotModel,
    *,
    meta: dict | None = None,
    pose_source: str = "recorded poses",
    method: str = "geometric",
    fit: str = "auto",
    window: tuple[float | None, float | None] | None = None,
    max_radius_sigma: float | None = 0.01,
    initial_door_angle: float = 0.0,
    opens: str = "pull",
    force: bool = False,
    inputs: tuple = (),
) -> DoorEstimate:
    """Estimate the door from a recorded grasp pose track instead of the arm's kinematics.

    Parameters
    ----------
    t : (N,) s
        Sample times (the log's time base, ``io.tf.PoseTrack.times``).
    position : (N, 3) m
        The grasp point in the base frame {B} (x forward, y left, z up), e.g. the /tf chain
        base -> tool.
    rotation : scipy ``Rotation`` of N, or None
        The grasp's orientation in {B}; its yaw increments (rotation about {B}'s z relative to
        the first sample) feed the pose-aided fit. None: position only.
    robot : RobotModel
        Only for the arm frame {O} (``robot.arm.mount``) and theta2d (Eq. 4.9, link lengths);
        the hinge in {B}, r and the knob height above {B} do not depend on it.
    meta : dict
        The log's metadata (``source``, ``phases["estimation"]``).
    pose_source : str
        Where the poses came from, recorded in the result.
    method, fit, window, max_radius_sigma, initial_door_angle, force, inputs
        As ``estimate_door``.

    Returns
    -------
    DoorEstimate
        As ``estimate_door``; ``grasp_yaw`` is 0 (the tool's axis towards the leaf is not known
        from a pose) and theta2d is NaN, with a warning, when the knob is out of the robot's reach.

    Raises
    ------
    InvalidParameter
        Unknown ``method`` or ``fit``, or ``position`` not (N, 3) for the N times.
    BadInput
        No pose in the window, or a malformed estimation phase in ``meta``.
    NotConverged
        Fewer than 10 poses in the window, a knob that did not move, or a failed fit.

    Notes
    -----
    The thesis computes the knob from the joint angles, Eq. (4.3)-(4.5); here the pose comes
    from the log, so any arm works. The hinge axis is assumed vertical (``arc_tilt`` warns).
    """
    _check_choices(method, fit, opens)
    meta = meta or {}
    src = meta.get("source", "poses")
    t = np.asarray(t, dtype=float)
    position = np.asarray(position, dtype=float)
    if position.shape != (len(t), 3) or len(t) == 0:
        raise InvalidParameter("position", f"must be (N, 3) for N = {len(t)} times, got {position.shape}")
    t0, t1 = _window(t, meta, window)
    keep = (t >= t0) & (t <= t1)
    n = int(keep.sum())
    if n == 0:
        raise BadInput(f"{src}: estimation window {t0:.3f}:{t1:.3f} s holds no pose; the poses span "
                       f"{t[0]:.3f}:{t[-1]:.3f} s")
    if n < 10:
        raise NotConverged(f"{src}: estimation window {t0:.3f}:{t1:.3f} s holds {n} poses; need at least 10")
    p = position[keep]
    mz = robot.arm.mount[2]
    tip = np.column_stack([base_to_o(p[:, :2], robot), p[:, 2] - mz])
    yaw = None
    if rotation is not None:
        rot = rotation[np.flatnonzero(keep)]
        yaw = np.unwrap((rot * rot[0].inv()).as_euler("ZYX")[:, 0])
    return _estimate(t[keep], tip, yaw, None, robot, src=src, method=method, fit=fit, span=(t0, t1),
                     max_radius_sigma=max_radius_sigma, initial_door_angle=initial_door_angle, opens=opens,
                     inputs=inputs, pose_source=pose_source, force=force)


def _check_choices(method: str, fit: str, opens: str) -> None:
    if opens not in DIRECTIONS:
        raise InvalidParameter("opens", f"{opens!r}: choose pull or push")
    if method not in FITS:
        raise InvalidParameter("method", f"{method!r}: choose one of {', '.join(METHODS)}")
    if fit not in FIT_CHOICES:
        raise InvalidParameter("fit", f"{fit!r}: choose one of {', '.join(FIT_CHOICES)}")


def _estimate(t: np.ndarray, tip: np.ndarray, yaw: np.ndarray | None, wrist: np.ndarray | None,
              robot: RobotModel, *, src: str, method: str, fit: str, span: tuple[float, float],
              max_radius_sigma: float | None, initial_door_angle: float, opens: str, inputs: tuple,
              pose_source: str, force: bool) -> DoorEstimate:
    """The estimate from knob points ``tip`` (N, 3) in {O}, the grasp's yaw and the wrist direction.

    ``yaw`` (N,) is the grasp's yaw in {O} (or None), ``wrist`` (N,) the wrist direction in {O}
    for the grasp yaw (None: 0).
    """
    t0, t1 = span
    n = len(t)
    pts = tip[:, :2]
    spread = float(np.hypot(*np.ptp(pts, axis=0)))
    if spread < 1e-4:
        raise NotConverged(f"{src}: the knob did not move in the window {t0:.3f}:{t1:.3f} s (it spans "
                           f"{spread * 1000:.3f} mm); the door must open a few degrees")
    try:
        cx, cy, r = FITS[method](pts)
    except (np.linalg.LinAlgError, ValueError, ZeroDivisionError) as err:
        raise NotConverged(f"{src}: circle fit ({method}) failed on the window {t0:.3f}:{t1:.3f} s: {err}") from None
    if not (np.isfinite(r) and r > 0):
        raise NotConverged(f"{src}: circle fit ({method}) gave no finite radius; is the door moving in the window?")
    cov, rms = circle_covariance(pts, cx, cy, r)
    warnings: list[str] = []
    used, grasp, yaw_noise, n_par = "position-only", None, None, 3
    if yaw is not None and fit != "position":
        grasp = check_rigid_grasp(pts, yaw, (cx, cy), cov[:2, :2])
        if grasp.rigid or fit == "pose":
            try:
                pf = fit_arc_with_yaw(pts, yaw, (cx, cy, r))
            except NotConverged as err:
                warnings.append(f"{err}; using the position-only fit")
            else:
                used, n_par, yaw_noise = "pose-aided", 4, pf.sigma_yaw
                cx, cy, r, rms = pf.cx, pf.cy, pf.r, pf.rms
                cov = pf.cov[:3, :3]
        if not grasp.rigid:
            what = "using it anyway (fit='pose')" if fit == "pose" else "using the position-only fit"
            how = (f"the knob's angle changes {grasp.ratio:.3f} x the gripper's yaw ({grasp.z:+.1f} sigma from 1; "
                   "a slipping or compliant grasp)" if math.isfinite(grasp.ratio) else "the gripper's yaw never changes")
            warnings.append(f"the grasp does not turn with the door: {how}; {what}")
    arc = check_arc(pts, cx, cy, r, curvature=used == "position-only")
    if not arc.ok:
        if not force:
            raise ModelMismatch(f"{src}: window {t0:.3f}:{t1:.3f} s: {arc.problem}")
        warnings.append(f"forced: {arc.problem}")
    ang = np.unwrap(np.arctan2(pts[:, 1] - cy, pts[:, 0] - cx))
    a_start, a_end = _edge_angle(t, ang, True), _edge_angle(t, ang, False)
    sweep = a_end - a_start
    arc_deg = float(np.degrees(ang.max() - ang.min()))
    if abs(sweep) < 1e-6 or arc_deg < 0.05:
        raise NotConverged(f"{src}: the knob did not move in the window {t0:.3f}:{t1:.3f} s (arc {arc_deg:.3g} deg); "
                           "the door must open a few degrees")
    tilt, sd_tilt = arc_tilt(tip)
    if tilt - 2 * sd_tilt > math.radians(TILT_TOLERANCE_DEG):
        warnings.append(f"the arc is tilted {math.degrees(tilt):.1f} deg (+- {math.degrees(sd_tilt):.1f}) from the "
                        f"horizontal, more than {TILT_TOLERANCE_DEG:g} deg: the hinge axis is assumed vertical")
    # the door angle grows along the leaf's opening; a pulled knob turns ccw (seen from above) when
    # the hinge is on the robot's right, a pushed one cw
    opening = int(DIRECTIONS[opens])
    side = opening * (1 if sweep > 0 else -1)
    door_start = float(initial_door_angle)
    door_end = door_start + opening * abs(sweep)

    z = tip[:, 2]
    h = float(z.mean())
    sd_h = float(z.std(ddof=1) / math.sqrt(n)) if n > 1 else float("inf")
    if robot.unstated:  # a robot file without the thesis arm (e.g. a URDF chain): Eq. (4.9) does not apply
        theta2d = float("nan")
        warnings.append(f"theta2d, theta3d (Eq. (4.9)) are the thesis door arm's set points: robot {robot.name} does "
                        f"not state {', '.join(robot.unstated)}, so they are undefined (planning needs them)")
    else:
        try:
            theta2d = theta2d_for_height(h, robot)
        except BadInput as err:
            if wrist is not None:  # the robot's own kinematics: an unreachable knob is inconsistent
                raise
            theta2d = float("nan")
            warnings.append(f"{err} of robot {robot.name}: theta2d, theta3d are undefined (planning needs them)")
    theta3d = -theta2d

    # frames: hinge in {B}; {G} from the closed-leaf direction (closed at window start)
    hinge_o = np.array([cx, cy])
    hinge_b = o_to_base(hinge_o, robot)
    a_closed = a_start - side * door_start  # knob angle in {O} with the door closed
    xg_in_o = a_closed if side > 0 else a_closed + math.pi
    yaw_o = wrap_angle(-xg_in_o)
    Rg = _rot(yaw_o)
    x1y1 = -(Rg @ hinge_o)
    yaw_b = wrap_angle(yaw_o - math.pi / 2)
    mx, my, mz = robot.arm.mount
    mount_xy = np.array([mx, my])
    base_xy = x1y1 - _rot(yaw_b) @ mount_xy
    base_pose = np.array([base_xy[0], base_xy[1], yaw_b])
    grasp_yaw = 0.0
    if wrist is not None:  # wrist direction (in {G}) against the reversed leaf normal, per sample
        phi_k = door_start + side * (ang - a_start)
        gy = wrap_angle(wrist + yaw_o - np.arctan2(-np.cos(phi_k), side * np.sin(phi_k)))
        grasp_yaw = float(math.atan2(np.mean(np.sin(gy)), np.mean(np.cos(gy))))

    # uncertainty: (cx, cy, r) in {O} -> hinge in {B} by the rotation (x_B = -y_O, y_B = x_O)
    dof = max(n - n_par, 1) if used == "position-only" else max(2 * n - n_par, 1)
    tq = float(stats_t_975(dof))
    A = np.array([[0.0, -1.0], [1.0, 0.0]])
    cov_hb = A @ cov[:2, :2] @ A.T
    sd_r = float(math.sqrt(max(cov[2, 2], 0.0)))
    sd_hx, sd_hy = (float(math.sqrt(max(v, 0.0))) for v in np.diag(cov_hb))
    l1, l2, l3, l4 = robot.arm.link_lengths
    sd_t2 = sd_h / (l2 * math.cos(theta2d)) if abs(math.cos(theta2d)) > 0 else float("inf")
    sigma = {
        "radius_m": sd_r,
        "knob_height_m": sd_h,
        "hinge_in_base_x_m": sd_hx,
        "hinge_in_base_y_m": sd_hy,
        "theta2d_rad": sd_t2,
    }
    th = float(stats_t_975(max(n - 1, 1)))
    ci95 = {
        "radius_m": (r - tq * sd_r, r + tq * sd_r),
        "knob_height_m": (h - th * sd_h, h + th * sd_h),
        "hinge_in_base_x_m": (hinge_b[0] - tq * sd_hx, hinge_b[0] + tq * sd_hx),
        "hinge_in_base_y_m": (hinge_b[1] - tq * sd_hy, hinge_b[1] + tq * sd_hy),
        "theta2d_rad": (theta2d - th * sd_t2, theta2d + th * sd_t2),
    }
    extra = 0.0
    if max_radius_sigma is not None and sd_r > max_radius_sigma:
        power = 2.5 if used == "position-only" else 1.5  # sigma_r ~ arc^-power at fixed samples per degree
        need = arc_deg * (sd_r / max_radius_sigma) ** (1 / power)
        extra = float(max(need - arc_deg, 0.1))
        warnings.append(
            f"arc of {arc_deg:.1f} deg too short: radius sigma {sd_r * 1000:.1f} mm exceeds "
            f"the requested maximum of {max_radius_sigma * 1000:.1f} mm; open the door about "
            f"{extra:.1f} deg more (~{need:.1f} deg in all) during estimation"
        )
    if method == "kasa" and used == "position-only":
        warnings.append("kasa (Eq. 4.8) is biased towards small radii on short noisy arcs; its intervals ignore that bias")
    return DoorEstimate(
        method=method, radius=float(r), knob_height=h, hinge_in_base=hinge_b, hinge_in_arm=hinge_o,
        base_in_door_frame=x1y1, base_pose=base_pose, side=side, opens=opens,
        door_angle_start=door_start, door_angle_end=float(door_end), grasp_yaw=grasp_yaw,
        theta2d=theta2d, theta3d=theta3d, arc_deg=arc_deg, rms=rms, n_samples=n,
        window=(float(t[0]), float(t[-1])), sigma=sigma,
        ci95={k: (float(a), float(b)) for k, (a, b) in ci95.items()}, warnings=tuple(warnings),
        robot=robot.name, link_lengths=(float(l1), float(l2), float(l3), float(l4)),
        mount=(float(mx), float(my), float(mz)),
        max_radius_sigma=max_radius_sigma, extra_degrees_needed=extra, inputs=tuple(inputs),
        fit=used, pose_source=pose_source, yaw_noise=yaw_noise, grasp_check=grasp,
        arc_tilt=tilt, arc_tilt_sigma=sd_tilt, points_base=o_to_base(pts, robot), arc_check=arc,
        forced=not arc.ok,
    )


def stats_t_975(dof: int) -> float:
    """The 97.5 % quantile of Student's t with ``dof`` degrees of freedom (two-sided 95 %).

    Parameters
    ----------
    dof : int
        Degrees of freedom.

    Returns
    -------
    float
        The quantile.
    """
    from scipy import stats

    return float(stats.t.ppf(0.975, dof))


def _rot(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])

