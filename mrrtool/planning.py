"""Base path planning for the door task: safe margin, Hermite path, time law, validation.

Thesis sec. 4.5.3, Eq. (4.10)-(4.14), Appendix 1; SPEC 4.4. Frames, door angle and ``side``
are those of ``mrrtool.door`` (door frame {G}: hinge at the origin, closed leaf on the x
axis, the door opening towards +y; base pose (x, y, yaw) of the base centre in {G}).

Opening-phase model (SPEC 4.4 geometry hint). J2, J3 are held at theta2d, -theta2d, so J4's
axis is vertical, q5 = 0 and the problem is planar. The gripper holds the knob with the wrist
link l4 along the leaf's inward normal turned by ``grasp_yaw`` (0: J4 = knob + l4 n(phi)), i.e.
the wrist is fixed to the leaf. J1 sits at the base's arm mount; J1 -> J4 is the locked forearm
of horizontal length L = l2 cos(theta2d) + l3. For a base pose the chain hinge -> J4 -> J1 is a
triangle with sides |J4| (= sqrt(r^2 + l4^2) at grasp_yaw 0) and L, so the door angle, q1 and q4
follow from the base pose alone
(``door_state``); q4 = 0 is the "wrist straight" middle of the margin.

Angles of the joints (s = +1; a mirrored door, s = -1, is planned mirrored in x and every
vertical-axis angle -- yaw, q1, q4, omega -- changes sign in the mirror):

    forearm direction (J1 -> J4) in {G} = yaw + q1
    wrist direction   (J4 -> knob) in {G} = yaw + q1 + q4 = phi - pi/2 (+ grasp_yaw)

Where the thesis is silent (choices made here, details in ``plan_path``):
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

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import ndimage

from .door import DoorEstimate
from .errors import BadInput, NotConverged, UsageError
from .kinematics import locked_forearm_length
from .kinematics import wrap_angle as _wrap
from .results import envelope
from .robot import RobotModel
from .spline import HermitePath, hermite_path

SCHEMA = "mrrtool.path/1"


# --------------------------------------------------------------------------------------
# opening-phase geometry


@dataclass(frozen=True)
class DoorGeometry:
    """Everything the planar opening-phase model needs (SI, radians)."""

    radius: float
    side: int
    theta2d: float
    forearm: float  # L = l2 cos(theta2d) + l3
    wrist: float  # l4
    mount_xy: tuple[float, float]
    footprint: tuple[float, float]  # length, width
    door_width: float
    q1_limits: tuple[float, float]
    q4_limits: tuple[float, float]
    grasp_yaw: float = 0.0
    wall: bool = False
    leaf_thickness: float = 0.04

    @classmethod
    def from_estimate(cls, est: DoorEstimate, robot: RobotModel, door_width: float | None = None,
                      wall: bool = False, grasp_yaw: float | None = None) -> DoorGeometry:
        lims = [j.position_limits for j in robot.joints]
        if len(lims) < 5:
            raise BadInput(f"robot {robot.name}: the door task needs 5 joints, the robot has {len(lims)}")
        return cls(
            radius=float(est.radius),
            side=int(est.side),
            theta2d=float(est.theta2d),
            forearm=locked_forearm_length(robot, est.theta2d),
            wrist=float(robot.arm.link_lengths[3]),
            mount_xy=(float(robot.arm.mount[0]), float(robot.arm.mount[1])),
            footprint=tuple(float(v) for v in robot.base.footprint),
            door_width=float(door_width if door_width is not None else est.radius + 0.06),
            q1_limits=tuple(lims[0]),
            q4_limits=tuple(lims[3]),
            grasp_yaw=float(grasp_yaw if grasp_yaw is not None else getattr(est, "grasp_yaw", 0.0)),
            wall=bool(wall),
        )


def mirror_pose(pose: np.ndarray, side: int) -> np.ndarray:
    """Map poses (..., 3) between the door's own side and the canonical s = +1 (an involution)."""
    pose = np.asarray(pose, dtype=float)
    if side > 0:
        return pose
    out = pose.copy()
    out[..., 0] = -pose[..., 0]
    out[..., 2] = _wrap(math.pi - pose[..., 2])
    return out


def knob_position(phi, geom: DoorGeometry) -> np.ndarray:
    """Knob (..., 2) in {G} at door angle phi: (s r cos phi, r sin phi)."""
    phi = np.asarray(phi, dtype=float)
    return np.stack([geom.side * geom.radius * np.cos(phi), geom.radius * np.sin(phi)], axis=-1)


def j4_position(phi, geom: DoorGeometry) -> np.ndarray:
    """J4 (..., 2) in {G}: knob - l4 u(wrist direction); the wrist direction is the leaf's
    outward-facing normal reversed, -n = (s sin phi, -cos phi), turned by ``grasp_yaw``."""
    phi = np.asarray(phi, dtype=float)
    k = knob_position(phi, geom)
    w = geom.wrist
    wd = np.arctan2(-np.cos(phi), geom.side * np.sin(phi)) + geom.grasp_yaw
    return k - w * np.stack([np.cos(wd), np.sin(wd)], axis=-1)


def j1_position(pose: np.ndarray, geom: DoorGeometry) -> np.ndarray:
    """J1 (..., 2) in {G} for base poses (..., 3): base + R(yaw) mount_xy."""
    pose = np.asarray(pose, dtype=float)
    mx, my = geom.mount_xy
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    return np.stack([pose[..., 0] + c * mx - s * my, pose[..., 1] + s * mx + c * my], axis=-1)


def door_state(pose: np.ndarray, geom: DoorGeometry) -> dict[str, np.ndarray]:
    """Door angle and passive-joint angles implied by base poses (..., 3), opening phase.

    Returns ``phi`` (door angle), ``q1``, ``q4`` (rad) and ``reach`` (bool: the triangle
    hinge-J4-J1 closes, |a - L| <= |J1| <= a + L). Where ``reach`` is False the angles are NaN.
    Solves the triangle on the branch with J4 clockwise of J1 about the hinge (s = +1), the one
    the arm is in when it faces the door; the mirrored door is handled by mirroring.
    """
    p = mirror_pose(pose, geom.side)
    g = _canonical(geom)
    j1 = j1_position(p, g)
    L = g.forearm
    j40 = j4_position(0.0, g)
    a = float(np.hypot(*j40))
    d = np.hypot(j1[..., 0], j1[..., 1])
    cosg = (a * a + d * d - L * L) / (2 * a * np.maximum(d, 1e-12))
    reach = np.abs(cosg) <= 1.0
    gam = np.arccos(np.clip(cosg, -1.0, 1.0))
    alpha = np.arctan2(j1[..., 1], j1[..., 0])
    phi = alpha - gam - math.atan2(j40[1], j40[0])
    j4 = j4_position(phi, g)
    fore = np.arctan2(j4[..., 1] - j1[..., 1], j4[..., 0] - j1[..., 0])
    q1 = _wrap(fore - p[..., 2])
    q4 = _wrap(phi - math.pi / 2 + g.grasp_yaw - fore)
    nan = np.where(reach, 1.0, np.nan)
    s = 1.0 if geom.side > 0 else -1.0
    return {"phi": phi * nan, "q1": s * q1 * nan, "q4": s * q4 * nan, "reach": reach}


def pose_for_door(phi, q1, q4, geom: DoorGeometry) -> np.ndarray:
    """Base pose(s) (..., 3) in {G} that hold the door at phi with the given q1, q4 (inverse of door_state)."""
    g = _canonical(geom)
    s = 1.0 if geom.side > 0 else -1.0
    phi = np.asarray(phi, dtype=float)
    q1 = s * np.asarray(q1, dtype=float)
    q4 = s * np.asarray(q4, dtype=float)
    j4 = j4_position(phi, g)
    fore = phi - math.pi / 2 + g.grasp_yaw - q4
    j1 = j4 - g.forearm * np.stack([np.cos(fore), np.sin(fore)], axis=-1)
    yaw = _wrap(fore - q1)
    mx, my = g.mount_xy
    c, sn = np.cos(yaw), np.sin(yaw)
    base = np.stack([j1[..., 0] - (c * mx - sn * my), j1[..., 1] - (sn * mx + c * my), yaw], axis=-1)
    return mirror_pose(base, geom.side)


def _canonical(geom: DoorGeometry) -> DoorGeometry:
    if geom.side > 0:
        return geom

    mx, my = geom.mount_xy
    return replace(geom, side=1, mount_xy=(mx, -my), grasp_yaw=-geom.grasp_yaw)


# --------------------------------------------------------------------------------------
# collision: base footprint (rectangle) vs segments (door leaf, wall)


def footprint_clearance(pose: np.ndarray, seg_a: np.ndarray, seg_b: np.ndarray,
                        footprint: tuple[float, float]) -> np.ndarray:
    """Distance (m) between the base rectangle at poses (..., 3) and segments a->b (..., 2).

    0 where they intersect. Exact for a rectangle and a segment: the minimum over the
    segment's end points to the rectangle and the rectangle's corners to the segment, with a
    Liang-Barsky test for crossing. Centre of the footprint = the base centre.
    """
    pose = np.asarray(pose, dtype=float)
    hx, hy = footprint[0] / 2, footprint[1] / 2
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])

    def to_base(p):
        dx, dy = p[..., 0] - pose[..., 0], p[..., 1] - pose[..., 1]
        return c * dx + s * dy, -s * dx + c * dy

    ax, ay = to_base(seg_a)
    bx, by = to_base(seg_b)

    def point_rect(px, py):
        ex = np.maximum(np.abs(px) - hx, 0.0)
        ey = np.maximum(np.abs(py) - hy, 0.0)
        return np.hypot(ex, ey)

    dist = np.minimum(point_rect(ax, ay), point_rect(bx, by))
    ux, uy = bx - ax, by - ay
    ll = np.maximum(ux * ux + uy * uy, 1e-18)
    for cx, cy in ((hx, hy), (hx, -hy), (-hx, hy), (-hx, -hy)):
        t = np.clip(((cx - ax) * ux + (cy - ay) * uy) / ll, 0.0, 1.0)
        dist = np.minimum(dist, np.hypot(ax + t * ux - cx, ay + t * uy - cy))
    # Liang-Barsky: does the segment cross the rectangle?
    t0 = np.zeros_like(ax)
    t1 = np.ones_like(ax)
    inside = np.ones(ax.shape, dtype=bool)
    for p_, q_ in ((-ux, ax + hx), (ux, hx - ax), (-uy, ay + hy), (uy, hy - ay)):
        par = np.abs(p_) < 1e-15
        inside &= ~(par & (q_ < 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(par, 0.0, q_ / np.where(par, 1.0, p_))
        t0 = np.where(~par & (p_ < 0), np.maximum(t0, r), t0)
        t1 = np.where(~par & (p_ > 0), np.minimum(t1, r), t1)
    hit = inside & (t0 <= t1)
    return np.where(hit, 0.0, dist)


def obstacle_clearance(pose: np.ndarray, phi: np.ndarray, geom: DoorGeometry) -> np.ndarray:
    """Clearance (m) of the footprint at poses (..., 3) to the leaf at door angle phi (and wall).

    Canonical side (s = +1) inputs. The leaf is a segment of ``door_width`` from the hinge,
    thickened by half its thickness; the wall (optional) is y = 0 for x <= 0 and x >= width.
    """
    pose = np.asarray(pose, dtype=float)
    phi = np.broadcast_to(np.asarray(phi, dtype=float), pose.shape[:-1])
    a = np.zeros(phi.shape + (2,))
    b = np.stack([geom.door_width * np.cos(phi), geom.door_width * np.sin(phi)], axis=-1)
    clr = footprint_clearance(pose, a, b, geom.footprint) - geom.leaf_thickness / 2
    if geom.wall:
        for x0, x1 in ((-3.0, 0.0), (geom.door_width, geom.door_width + 3.0)):
            wa = np.broadcast_to(np.array([x0, 0.0]), a.shape)
            wb = np.broadcast_to(np.array([x1, 0.0]), a.shape)
            clr = np.minimum(clr, footprint_clearance(pose, wa, wb, geom.footprint))
    return clr


# --------------------------------------------------------------------------------------
# validity of base poses (canonical side), the safe margin


def pose_checks(pose: np.ndarray, geom: DoorGeometry, q_margin: float = 0.0) -> dict[str, np.ndarray]:
    """Door angle, joint angles and constraint margins for base poses (..., 3), canonical side.

    Returns phi, q1, q4, reach, clearance (m), q4_margin and q1_margin (rad to the nearest
    limit; negative = violated) and ``valid`` (reach, joints within limits by ``q_margin``,
    clearance > 0).
    """
    st = door_state(pose, _canonical(geom))
    phi, q1, q4, reach = st["phi"], st["q1"], st["q4"], st["reach"]
    lo4, hi4 = geom.q4_limits
    lo1, hi1 = geom.q1_limits
    q4m = np.minimum(q4 - lo4, hi4 - q4)
    q1m = np.minimum(q1 - lo1, hi1 - q1)
    clr = obstacle_clearance(pose, np.nan_to_num(phi), geom)
    valid = reach & (np.nan_to_num(q4m, nan=-1) >= q_margin) & (np.nan_to_num(q1m, nan=-1) >= q_margin) & (clr > 0)
    return {"phi": phi, "q1": q1, "q4": q4, "reach": reach, "clearance": clr,
            "q4_margin": q4m, "q1_margin": q1m, "valid": valid}


@dataclass(frozen=True, eq=False)
class SafeMargin:
    """The margin of allowed base positions per door angle (thesis Fig. 4.5), canonical side.

    Slice k (door angle ``phi[k]``) is a grid in a frame attached to J4(phi): origin J4,
    axis ``e_n`` = the leaf's inward normal (towards the robot), ``e_t`` = the leaf direction;
    cell (i, j) is the base centre at J4 + t[i] e_t + n[j] e_n, with the base heading on the
    branch nearest the nominal heading. ``valid[k, i, j]``: reachable within the joint limits
    and no collision, kept only if connected to the nominal point (the thesis's stepping "until
    a check fails"). ``depth`` is each valid cell's distance to the nearest invalid one, m.
    """

    phi: np.ndarray
    t: np.ndarray
    n: np.ndarray
    valid: np.ndarray
    depth: np.ndarray
    resolution: float

    def cell_centres(self, k: int, geom: DoorGeometry) -> np.ndarray:
        """(len(t), len(n), 2) base positions of slice k in {G} (canonical side)."""
        j4, et, en = _j4_frame(self.phi[k], geom)
        return j4 + self.t[:, None, None] * et + self.n[None, :, None] * en

    def depth_at(self, phi: np.ndarray, xy: np.ndarray, geom: DoorGeometry) -> np.ndarray:
        """Margin depth (m) at base positions xy (M, 2) for door angles phi (M,); <0 outside."""
        phi = np.asarray(phi, dtype=float)
        step = max(self.phi[1] - self.phi[0], 1e-12) if len(self.phi) > 1 else 1.0
        k = np.clip(np.rint(np.nan_to_num((phi - self.phi[0]) / step)).astype(int), 0, len(self.phi) - 1)
        j4, et, en = _j4_frame(self.phi[k], geom)
        d = np.asarray(xy) - j4
        tt = np.einsum("...i,...i->...", d, et)
        nn = np.einsum("...i,...i->...", d, en)
        i = np.rint((tt - self.t[0]) / self.resolution).astype(int)
        j = np.rint((nn - self.n[0]) / self.resolution).astype(int)
        inside = (i >= 0) & (i < len(self.t)) & (j >= 0) & (j < len(self.n)) & np.isfinite(phi)
        out = np.full(len(phi), -1.0)
        out[inside] = self.depth[k[inside], i[inside], j[inside]]
        out[inside & (out <= 0)] = -1.0
        return out


def _j4_frame(phi, geom: DoorGeometry):
    phi = np.asarray(phi, dtype=float)
    j4 = j4_position(phi, _canonical(geom))
    et = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    en = np.stack([-np.sin(phi), np.cos(phi)], axis=-1)
    return j4, et, en


def margin_angles(phi_from: float, phi_to: float, resolution_deg: float) -> np.ndarray:
    """Door angles of the margin slices: from ``phi_from`` to ``phi_to`` in steps <= resolution."""
    n_ang = max(int(math.ceil(abs(phi_to - phi_from) / math.radians(resolution_deg) - 1e-9)) + 1, 2)
    return np.linspace(phi_from, phi_to, n_ang)


def safe_margin(geom: DoorGeometry, phi_from: float, phi_to: float, nominal_q1=0.0,
                resolution_deg: float = 1.0, resolution_m: float = 0.01) -> SafeMargin:
    """Safe-margin algorithm of sec. 4.5.3 (Fig. 4.5), vectorised over angles and cells.

    For each door angle (step ``resolution_deg``) and each base position on a grid of
    ``resolution_m`` around J4: the heading is solved from the grasp triangle (the branch
    nearest the nominal heading, q1 = ``nominal_q1``, q4 = 0), then arm IK within the joint
    limits and footprint-vs-leaf collision are checked. Canonical side (s = +1).
    """
    g = _canonical(geom)
    phi = margin_angles(phi_from, phi_to, resolution_deg)
    L, (mx, my) = g.forearm, g.mount_xy
    m = math.hypot(mx, my)
    lo4, hi4 = g.q4_limits
    # J1 lies on an arc of radius L about J4 within the q4 limits; base centre within m of J1
    fore = -math.pi / 2 + g.grasp_yaw - np.linspace(lo4, hi4, 61)  # forearm direction at phi = 0
    arc_t = -L * np.cos(fore)  # J1 - J4 = -L u(fore), in (e_t, e_n) = the axes at phi = 0
    arc_n = -L * np.sin(fore)
    pad = m + 2 * resolution_m
    t = np.arange(arc_t.min() - pad, arc_t.max() + pad + resolution_m / 2, resolution_m)
    n = np.arange(arc_n.min() - pad, arc_n.max() + pad + resolution_m / 2, resolution_m)
    j4, et, en = _j4_frame(phi, g)
    # Reach and joint angles are invariant in the J4-attached frame (the whole triangle turns
    # with the leaf), so they are solved once on the grid of slice 0 and turned by phi_k;
    # only the collision check is per slice.
    tt, nn = np.meshgrid(t, n, indexing="ij")
    D = -np.stack([tt, nn], axis=-1)  # J4 - base in the J4 frame
    dn = np.hypot(D[..., 0], D[..., 1])
    # heading from |base + R(yaw) m - J4| = L: cos(yaw + mu - angle(D)) = (m^2 + |D|^2 - L^2) / (2 m |D|)
    cosb = (m * m + dn * dn - L * L) / (2 * m * np.maximum(dn, 1e-12))
    ok = np.abs(cosb) <= 1
    beta = np.arccos(np.clip(cosb, -1, 1))
    mu = math.atan2(my, mx)
    base_ang = np.arctan2(D[..., 1], D[..., 0]) - mu
    cand = np.stack([base_ang + beta, base_ang - beta])  # the two heading branches
    j40 = j4_position(0.0, g)
    lo1, hi1 = g.q1_limits
    branch_ok = []
    for yb in cand:
        st = door_state(np.stack([j40[0] + tt, j40[1] + nn, yb], axis=-1), g)
        q1b, q4b = np.nan_to_num(st["q1"], nan=9.0), np.nan_to_num(st["q4"], nan=9.0)
        branch_ok.append(ok & st["reach"] & (q4b >= lo4) & (q4b <= hi4) & (q1b >= lo1) & (q1b <= hi1))
    nominal = np.asarray(nominal_q1, dtype=float)
    if nominal.ndim == 2:  # nominal base poses per slice (canonical {G})
        nom = nominal
    else:
        nom = pose_for_door(phi, np.broadcast_to(nominal, phi.shape), 0.0, g)
    nom_yaw0 = nom[:, 2] - phi  # nominal heading in the J4 frame
    pick = np.argmin(np.abs(_wrap(cand[:, None] - nom_yaw0[None, :, None, None])), axis=0)  # (K, T, N)
    yaw0 = np.where(pick == 0, cand[0][None], cand[1][None])
    joint_ok = np.where(pick == 0, branch_ok[0][None], branch_ok[1][None])
    kk, ii, jj = np.nonzero(joint_ok)
    valid = np.zeros((len(phi),) + tt.shape, dtype=bool)
    c, s_ = np.cos(phi[kk]), np.sin(phi[kk])
    px = j4[kk, 0] + c * tt[ii, jj] - s_ * nn[ii, jj]
    py = j4[kk, 1] + s_ * tt[ii, jj] + c * nn[ii, jj]
    pose = np.stack([px, py, yaw0[kk, ii, jj] + phi[kk]], axis=-1)
    valid[kk, ii, jj] = obstacle_clearance(pose, phi[kk], g) > 0
    # the thesis steps outward from the nominal position until a check fails: keep the
    # connected region containing the nominal point of each slice
    kept = np.zeros_like(valid)
    depth = np.zeros(valid.shape)
    for k in range(len(phi)):
        lab, _ = ndimage.label(valid[k])
        d = nom[k, :2] - j4[k]
        i = int(round((d @ et[k] - t[0]) / resolution_m))
        j = int(round((d @ en[k] - n[0]) / resolution_m))
        if 0 <= i < len(t) and 0 <= j < len(n) and lab[i, j] > 0:
            kept[k] = lab == lab[i, j]
        else:
            kept[k] = valid[k]
        depth[k] = ndimage.distance_transform_edt(kept[k]) * resolution_m
    return SafeMargin(phi=phi, t=t, n=n, valid=kept, depth=depth, resolution=resolution_m)


# --------------------------------------------------------------------------------------
# path, time law, validation


@dataclass(frozen=True, eq=False)
class BasePath:
    """A planned base path in the door frame {G} (``mrrtool.door`` conventions).

    Samples (uniform ``dt``, the last step shorter so the path ends at the goal): ``t`` s, ``x, y`` m (base centre), ``yaw`` rad, ``v`` m/s
    (signed: < 0 when reversing), ``omega`` rad/s, ``door_angle`` rad (what the plan expects
    the door to be at), ``q1, q4`` rad (expected passive-joint angles). J2/J3 are held at
    ``theta2d``/``theta3d`` (Eq. 4.9) throughout.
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
        return float(self.t[-1] - self.t[0])

    @property
    def length(self) -> float:
        return float(np.sum(np.hypot(np.diff(self.x), np.diff(self.y))))

    @property
    def pose(self) -> np.ndarray:
        return np.column_stack([self.x, self.y, self.yaw])

    def samples(self) -> dict[str, np.ndarray]:
        return {"t": self.t, "x": self.x, "y": self.y, "yaw": self.yaw, "v": self.v,
                "omega": self.omega, "door_angle": self.door_angle, "q1": self.q1, "q4": self.q4}

    def to_dict(self) -> dict:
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
            reversing=bool(np.median(self.v) < 0),
            limits=dict(self.limits),
            validation=dict(self.validation),
            monte_carlo=list(self.monte_carlo),
            estimate=dict(self.estimate),
            warnings=list(self.warnings),
        )
        return d


def _sample_spline(path: HermitePath, n: int):
    u = np.linspace(0.0, path.n_segments, n)
    return u, path.evaluate(u), path.evaluate(u, 1), path.evaluate(u, 2)


def _heading(d1: np.ndarray, direction: float) -> np.ndarray:
    yaw = np.arctan2(d1[..., 1], d1[..., 0]) + (math.pi if direction < 0 else 0.0)
    return np.unwrap(yaw, axis=-1)


def rigid_q1(geom: DoorGeometry, near: float = 0.0) -> float:
    """q1 (canonical side) that puts the hinge on the base's wheel axle line with q4 = 0.

    Then J1 . u(yaw) = mount_x (J1 relative to the hinge), so the base's instantaneous centre
    of rotation can be the hinge and base, arm and leaf turn together as one rigid body.
    Of the two solutions the one nearest ``near`` is returned.
    """
    g = _canonical(geom)
    mx = g.mount_xy[0]
    j1 = j1_position(pose_for_door(0.0, 0.0, 0.0, g), g)  # J1 does not depend on q1
    d = float(np.hypot(*j1))
    if abs(mx) > d:
        return float(near)
    alpha = math.atan2(j1[1], j1[0])
    fore = -math.pi / 2 + g.grasp_yaw  # forearm = wrist direction at phi = 0, q4 = 0
    sols = []
    for sgn in (1.0, -1.0):
        yaw = alpha + sgn * math.acos(mx / d)  # (hinge - base) . u(yaw) = 0  <=>  J1 . u(yaw) = mx
        sols.append(float(_wrap(fore - yaw)))
    return min(sols, key=lambda q: abs(float(_wrap(q - near))))


def _lateral_coeffs(phi, q1, q4, g: DoorGeometry):
    """n . dp/d(phi, q1, q4): sideways base velocity per unit rate of each, canonical side.

    With p the base centre relative to the hinge and u, n the heading and its left normal:
    the whole configuration turns rigidly with phi, so n . dp/dphi = u . p; turning the base
    about J1 (q1) gives mount_x; bending the wrist (q4) gives L cos(q1) + mount_x.
    """
    P = pose_for_door(phi, q1, q4, g)
    D = np.cos(P[..., 2]) * P[..., 0] + np.sin(P[..., 2]) * P[..., 1]
    mx = g.mount_xy[0]
    M = np.full_like(D, mx)
    K = g.forearm * np.cos(np.asarray(q1, dtype=float)) + mx
    return D, M, K + 0 * D


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def configuration_candidates(g: DoorGeometry, phi_s: float, q1_s: float, q4_s: float, phi_t: float,
                             n: int = 161) -> dict[str, np.ndarray]:
    """Nonholonomic opening motions as schedules in (door angle, q1, q4), canonical side.

    A differential drive cannot move sideways: n . dp = 0, i.e.
    ``D dphi + M dq1 + K dq4 = 0`` with the lateral coefficients of ``_lateral_coeffs``
    (M = mount_x > 0 for the default mount). Family "q4": q4 follows a smooth schedule from
    its start value to q4_f and q1 integrates (q4_f = 0 keeps the wrist straight: the force-free
    middle of the margin); family "q1": q1 goes smoothly to a target near the rigid value
    (``rigid_q1``) and q4 integrates. The door angle may wait (sigma_A) while the base first
    re-orients. Returns (C, n) arrays phi, q1, q4 and the family parameters.
    """
    sig = np.linspace(0.0, 1.0, n)
    rows = []
    for sa in (0.0, 0.2, 0.4):
        for sb in (0.3, 0.6, 1.0):
            for q4f in np.radians(np.arange(-20.0, 20.1, 2.5)):
                rows.append((0, sa, sb, q4f))
    q1r = {rigid_q1(g, q1_s), rigid_q1(g, q1_s + math.pi)}
    for sa in (0.0, 0.3):
        for sb in (0.3, 0.7, 1.0):
            for base in q1r:
                for dq in np.radians(np.arange(-20.0, 20.1, 5.0)):
                    rows.append((1, sa, sb, q1_s + float(_wrap(base + dq - q1_s))))
    fam, sa, sb, tgt = (np.array(c, dtype=float)[:, None] for c in zip(*rows))
    phi = phi_s + (phi_t - phi_s) * _smoothstep((sig[None] - sa) / (1 - sa))
    sched = _smoothstep(sig[None] / sb)
    q1 = np.where(fam == 1, q1_s + (tgt - q1_s) * sched, q1_s)
    q4 = np.where(fam == 0, q4_s + (tgt - q4_s) * sched, q4_s)
    is_q4 = fam[:, 0] == 0
    for k in range(n - 1):  # midpoint rule on the constraint
        dphi = phi[:, k + 1] - phi[:, k]
        for _ in range(2):
            pm, q1m, q4m = 0.5 * (phi[:, k] + phi[:, k + 1]), 0.5 * (q1[:, k] + q1[:, k + 1]), 0.5 * (q4[:, k] + q4[:, k + 1])
            D, M, K = _lateral_coeffs(pm, q1m, q4m, g)
            K = np.where(np.abs(K) < 1e-6, 1e-6, K)
            M = np.where(np.abs(M) < 1e-6, 1e-6, M)
            q1[:, k + 1] = np.where(is_q4, q1[:, k] - (D * dphi + K * (q4[:, k + 1] - q4[:, k])) / M, q1[:, k + 1])
            q4[:, k + 1] = np.where(is_q4, q4[:, k + 1], q4[:, k] - (D * dphi + M * (q1[:, k + 1] - q1[:, k])) / K)
    return {"phi": phi, "q1": q1, "q4": q4, "family": fam[:, 0], "sigma_a": sa[:, 0], "sigma_b": sb[:, 0], "target": tgt[:, 0]}


def _direction_runs(pose: np.ndarray, min_len: float = 0.02) -> list[tuple[int, int, float]]:
    """Split a pose sequence (N, 3) at cusps: [(i0, i1, direction)] with inclusive ends."""
    d = np.diff(pose[:, :2], axis=0)
    w = d[:, 0] * np.cos(pose[:-1, 2]) + d[:, 1] * np.sin(pose[:-1, 2])
    sgn = np.where(w >= 0, 1.0, -1.0)
    runs = []
    start = 0
    for k in range(1, len(sgn) + 1):
        if k == len(sgn) or sgn[k] != sgn[start]:
            runs.append([start, k, float(sgn[start]), float(np.sum(np.abs(w[start:k])))])
            start = k
    merged: list[list] = []
    for r in runs:  # fold short runs into the previous one
        if merged and (r[3] < min_len or merged[-1][3] < min_len):
            prev = merged[-1]
            keep = prev if prev[3] >= r[3] else r
            merged[-1] = [prev[0], r[1], keep[2], prev[3] + r[3]]
        else:
            merged.append(r)
    return [(a, b, dirn) for a, b, dirn, _ in merged]


def _piece_spline(pose: np.ndarray, direction: float, knot_spacing: float) -> tuple[HermitePath, np.ndarray]:
    """Hermite spline (Eq. 4.10-4.14) through knots picked from one cusp-free run of poses, and the knot poses."""
    xy = pose[:, :2]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    nk = max(3, int(math.ceil(s[-1] / knot_spacing)) + 1)
    idx = np.unique(np.rint(np.interp(np.linspace(0, s[-1], nk), s, np.arange(len(s)))).astype(int))
    if len(idx) < 2:
        idx = np.array([0, len(s) - 1])
    knots = xy[idx]
    seg0 = float(np.hypot(*(knots[1] - knots[0])))
    seg1 = float(np.hypot(*(knots[-1] - knots[-2])))
    u0 = direction * np.array([math.cos(pose[0, 2]), math.sin(pose[0, 2])])
    u1 = direction * np.array([math.cos(pose[-1, 2]), math.sin(pose[-1, 2])])
    return hermite_path(knots, u0 * seg0, u1 * seg1), pose[idx]


def plan_path(
    estimate: DoorEstimate,
    robot: RobotModel,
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
    """Plan the base path that opens the door to ``open_angle_deg`` (sec. 4.5.3, Eq. 4.10-4.14).

    Parameters
    ----------
    estimate : the door estimate (radius, theta2d, side, base pose in {G}, door angle reached).
    robot : the door robot (link lengths, mount, footprint, base limits, joint limits).
    open_angle_deg : target door angle, degrees.
    start_pose : base pose (x, y, yaw) in {G}; default the estimate's ``base_pose``.
    resolution_deg, resolution_m : safe-margin grid (door angle step, base position step).
    door_width : leaf width, m (default r + 0.06); wall : also avoid the wall plane.
    accel_limit : base acceleration limit for the time law, m/s^2 (ours; not in the thesis).
    dt : sample period of the output, s.
    knot_spacing : distance between Hermite knots along the path, m.
    mc_errors : base tracking-error amplitudes for the Monte-Carlo check, m (thesis: 2, 10 cm).
    mc_runs : Monte-Carlo runs per amplitude.

    Method (departs from the thesis where it is silent or where its 3-knot recipe fails):
    the base pose is a function of (door angle, q1, q4) (``pose_for_door``), and a
    differential drive adds one constraint (no sideways motion). Candidate opening motions are
    smooth schedules in that space (``configuration_candidates``); each is checked at every
    sample (reach, joint limits, footprint vs leaf) and scored by its smallest q4 margin, leaf
    clearance and length. The best is the "middle of the margin" path. The thesis's Hermite
    spline then runs through knots taken from it (start, intermediate points every
    ``knot_spacing``, final) with end slopes along the headings; at a cusp (the base stops and
    reverses) the path is split into Hermite pieces. The spline samples, with heading along
    the tangent, are what is validated, timed and returned.
    """
    geom = DoorGeometry.from_estimate(estimate, robot, door_width=door_width, wall=wall)
    phi_t = math.radians(open_angle_deg)
    start = np.array(start_pose if start_pose is not None else estimate.base_pose, dtype=float)
    if start.shape != (3,) or not np.all(np.isfinite(start)):
        raise UsageError(f"start pose must be x, y, yaw (finite), got {start_pose!r}")
    start_c = mirror_pose(start, geom.side)
    g = _canonical(geom)
    st0 = pose_checks(start_c, g)
    if not bool(st0["reach"]):
        raise BadInput(
            f"start pose {np.round(start, 4).tolist()} cannot hold the knob: J1 is "
            f"{float(np.hypot(*j1_position(start_c, g))):.3f} m from the hinge (radius {g.radius:.3f} m, "
            f"forearm {g.forearm:.3f} m, wrist {g.wrist:.3f} m)"
        )
    phi_s, q1_s, q4_s = float(st0["phi"]), float(st0["q1"]), float(st0["q4"])
    if not phi_t > phi_s + math.radians(1):
        raise UsageError(
            f"--open-angle {open_angle_deg:g} deg: the door is already at {math.degrees(phi_s):.1f} deg; ask for more"
        )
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

    cand = configuration_candidates(g, phi_s, q1_s, q4_s, phi_t)
    pose = pose_for_door(cand["phi"], cand["q1"], cand["q4"], g)
    pose[..., 2] = pose[..., 2][:, :1] + np.cumsum(
        np.concatenate([np.zeros_like(pose[:, :1, 2]), _wrap(np.diff(pose[..., 2], axis=1))], axis=1), axis=1)
    chk = pose_checks(pose, g)
    ok = chk["valid"].all(axis=1)
    d = np.diff(pose[..., :2], axis=1)
    w = d[..., 0] * np.cos(pose[:, :-1, 2]) + d[..., 1] * np.sin(pose[:, :-1, 2])
    cusps = np.sum(np.abs(np.diff(np.sign(np.where(np.abs(w) < 1e-5, 0, w)), axis=1)) > 1, axis=1)
    length = np.sum(np.hypot(d[..., 0], d[..., 1]), axis=1)
    q4m = np.nanmin(chk["q4_margin"], axis=1)
    q1m = np.nanmin(chk["q1_margin"], axis=1)
    clr = np.min(chk["clearance"], axis=1)
    # robustness proxy: the base position error each margin tolerates (m). A sideways J1 error
    # d turns the forearm by about d / L, and a heading error moves J1 by mount_x * dyaw, so a
    # q4 margin of x rad tolerates roughly x * L / 2 of base error (an empirical factor; the
    # Monte-Carlo below decides among the best candidates)
    tol = np.minimum.reduce([clr, q4m * g.forearm / 2, 0.3 * q1m])
    score = np.where(ok, tol - 0.02 * cusps - 0.01 * length, -np.inf)
    if not np.isfinite(score).any():
        raise NotConverged(
            f"no valid base path to {open_angle_deg:g} deg from the start pose (door at "
            f"{math.degrees(phi_s):.1f} deg, q1 {math.degrees(q1_s):.1f}, q4 {math.degrees(q4_s):.1f} deg): every "
            f"candidate violates reach, a joint limit or collision (best q4 margin {math.degrees(np.nanmax(q4m)):.1f} deg)"
        )
    # the best few by the proxy are checked by Monte-Carlo at the largest tracking error
    top = np.argsort(-score)[: min(16, int(np.isfinite(score).sum()))]
    if mc_errors and mc_runs > 0:
        e_max = float(max(mc_errors))
        tt = np.linspace(0.0, 1.0, pose.shape[1])
        rate = [monte_carlo(pose[i], tt, g, e_max, 40, seed)["success_rate"] for i in top]
        order = sorted(range(len(top)), key=lambda k: (-rate[k], -score[top[k]]))
        score_best = top[order[0]]
    else:
        score_best = top[0]
    best = int(score_best)
    ideal = pose[best]
    nominal = _nominal_per_slice(margin_angles(phi_s, phi_t, resolution_deg), cand["phi"][best], ideal)
    margin = safe_margin(g, phi_s, phi_t, nominal, resolution_deg, resolution_m)
    pieces = []
    for i0, i1, dirn in _direction_runs(ideal):
        seg = ideal[i0:i1 + 1]
        if len(seg) >= 2:
            spline, knot_poses = _piece_spline(seg, dirn, knot_spacing)
            pieces.append((spline, dirn, seg[0, 2], seg[-1, 2], knot_poses))
    choice = {"family": "q4 schedule" if cand["family"][best] == 0 else "q1 schedule",
              "door_wait_fraction": float(cand["sigma_a"][best]),
              "schedule_fraction": float(cand["sigma_b"][best]),
              "target_deg": math.degrees(float(cand["target"][best])),
              "candidates": int(len(score)), "valid_candidates": int(np.isfinite(score).sum()),
              "cusps": int(len(pieces) - 1)}
    return _finish(pieces, start_c, margin, geom, g, estimate, robot, phi_t, accel_limit, dt,
                   mc_errors, mc_runs, seed, warnings, inputs, choice)


def _nominal_per_slice(phi_grid, phi_path, pose_path):
    """The path's pose at each margin slice (the first sample reaching that door angle)."""
    idx = np.searchsorted(np.maximum.accumulate(phi_path), phi_grid - 1e-9)
    return pose_path[np.clip(idx, 0, len(phi_path) - 1)]


def time_law(path: HermitePath, robot: RobotModel, accel_limit: float, n: int = 2001):
    """Speed profile along a path under the base limits; returns (u, t, speed, curvature).

    Speed limit per point: min(max_speed, max_yaw_rate / |kappa|,
    max_wheel_speed / (1 + |kappa| track / 2)) (wheel rim speeds |v| +- |omega| track / 2),
    then forward/backward passes with ``accel_limit``, at rest at both ends.
    """
    u, p, d1, d2 = _sample_spline(path, n)
    sp = np.hypot(d1[:, 0], d1[:, 1])
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.maximum(sp, 1e-12) ** 3
    ds = 0.5 * (sp[1:] + sp[:-1]) * np.diff(u)
    b = robot.base
    ak = np.abs(kappa)
    vlim = np.minimum.reduce([
        np.full(n, b.max_speed),
        b.max_yaw_rate / np.maximum(ak, 1e-12),
        b.max_wheel_speed / (1 + ak * b.wheel_track / 2),
    ])
    v = vlim.copy()
    v[0] = 0.0
    for i in range(n - 1):
        v[i + 1] = min(v[i + 1], math.sqrt(v[i] ** 2 + 2 * accel_limit * ds[i]))
    v[-1] = 0.0
    for i in range(n - 2, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2 * accel_limit * ds[i]))
    vm = np.maximum(v[1:] + v[:-1], 1e-9)
    t = np.concatenate([[0.0], np.cumsum(2 * ds / vm)])
    return u, t, v, kappa


def _finish(pieces, start_c, margin, geom, g, estimate, robot, phi_t, accel_limit, dt,
            mc_errors, mc_runs, seed, warnings, inputs, choice) -> BasePath:
    """Time law per cusp-free piece (at rest at both ends), uniform resampling, validation."""
    laws = [time_law(sp, robot, accel_limit) for sp, *_ in pieces]
    ends = np.cumsum([law[1][-1] for law in laws])
    T_total = float(ends[-1])
    t = np.arange(0.0, T_total, dt)
    if T_total - t[-1] > 1e-9:
        t = np.append(t, T_total)
    which = np.minimum(np.searchsorted(ends, t, side="right"), len(pieces) - 1)
    which[-1] = len(pieces) - 1
    starts = np.concatenate([[0.0], ends[:-1]])
    p = np.empty((len(t), 2))
    yaw = np.empty(len(t))
    v = np.empty(len(t))
    omega = np.empty(len(t))
    yaw_prev = float(start_c[2])
    for k, ((spline, dirn, yaw_a, yaw_b, _), (u_d, t_d, v_d, k_d)) in enumerate(zip(pieces, laws)):
        sel = which == k
        if not sel.any():
            continue
        tl = np.clip(t[sel] - starts[k], 0.0, t_d[-1])
        u = np.interp(tl, t_d, u_d)
        d1 = spline.evaluate(u, 1)
        yw = _heading(d1, dirn)
        # the tangent vanishes only at the ends of a piece: use the planned headings there
        small = np.hypot(d1[:, 0], d1[:, 1]) < 1e-9
        yw = np.where(small, np.interp(u, [0, spline.n_segments], [yaw_a, yaw_b]), yw)
        yw = yw + 2 * np.pi * np.round((yaw_prev - yw[0]) / (2 * np.pi))
        yaw_prev = float(yw[-1])
        speed = np.interp(tl, t_d, v_d)
        p[sel] = spline.evaluate(u)
        yaw[sel] = yw
        v[sel] = dirn * speed
        omega[sel] = np.interp(u, u_d, k_d) * speed
    pose_c = np.column_stack([p, yaw])
    chk = pose_checks(pose_c, g)
    phi = chk["phi"]
    depth = margin.depth_at(phi, p, g)
    b = robot.base
    wheel = np.abs(v) + np.abs(omega) * b.wheel_track / 2
    validation = {
        "all_valid": bool(chk["valid"].all()),
        "n_invalid": int((~chk["valid"]).sum()),
        "min_q4_margin_deg": math.degrees(float(np.nanmin(chk["q4_margin"]))),
        "min_q1_margin_deg": math.degrees(float(np.nanmin(chk["q1_margin"]))),
        "min_clearance_m": float(np.min(chk["clearance"])),
        "min_position_margin_m": float(max(np.min(depth), 0.0)),
        "max_abs_q4_deg": math.degrees(float(np.nanmax(np.abs(chk["q4"])))),
        "max_speed_mps": float(np.max(np.abs(v))),
        "max_yaw_rate_radps": float(np.max(np.abs(omega))),
        "max_wheel_speed_mps": float(np.max(wheel)),
        "final_door_angle_deg": math.degrees(float(phi[-1])),
        "door_monotonic": bool(np.nanmin(np.diff(phi)) > -math.radians(0.2)),
        "cusps": int(len(pieces) - 1),
        "within_base_limits": bool(np.max(np.abs(v)) <= b.max_speed + 1e-9
                                   and np.max(np.abs(omega)) <= b.max_yaw_rate * (1 + 1e-3)
                                   and np.max(wheel) <= b.max_wheel_speed * (1 + 1e-3)),
        "choice": choice,
    }
    if not validation["all_valid"]:
        warnings.append(f"{validation['n_invalid']} path samples violate a constraint")
    if abs(validation["final_door_angle_deg"] - math.degrees(phi_t)) > 1.0:
        warnings.append(f"the path ends with the door at {validation['final_door_angle_deg']:.1f} deg, "
                        f"not {math.degrees(phi_t):.1f} deg")
    mc = [monte_carlo(pose_c, t, g, e, mc_runs, seed + k) for k, e in enumerate(mc_errors)] if mc_runs > 0 else []
    out = mirror_pose(pose_c, geom.side)
    s = 1.0 if geom.side > 0 else -1.0
    knots_c = np.concatenate([kp for *_, kp in pieces])
    return BasePath(
        t=t, x=out[:, 0], y=out[:, 1], yaw=np.unwrap(out[:, 2]),
        v=v, omega=s * omega, door_angle=phi, q1=s * chk["q1"], q4=s * chk["q4"],
        theta2d=float(estimate.theta2d), theta3d=float(estimate.theta3d), side=geom.side,
        open_angle=phi_t, knots=mirror_pose(knots_c, geom.side), spline=[sp for sp, *_ in pieces],
        validation=validation, monte_carlo=mc,
        limits={"max_speed_mps": b.max_speed, "max_yaw_rate_radps": b.max_yaw_rate,
                "max_wheel_speed_mps": b.max_wheel_speed, "wheel_track_m": b.wheel_track,
                "accel_limit_mps2": accel_limit, "q4_limits_rad": list(geom.q4_limits),
                "q1_limits_rad": list(geom.q1_limits), "footprint_m": list(geom.footprint),
                "door_width_m": geom.door_width, "wall": geom.wall,
                "margin_resolution_deg": math.degrees(float(margin.phi[1] - margin.phi[0])),
                "margin_resolution_m": margin.resolution},
        margin=margin, geometry=geom,
        estimate={"radius_m": estimate.radius, "knob_height_m": estimate.knob_height,
                  "method": estimate.method, "hinge_side": estimate.hinge_side},
        warnings=tuple(warnings), inputs=tuple(inputs),
    )


def monte_carlo(pose: np.ndarray, t: np.ndarray, geom: DoorGeometry, error: float, runs: int = 200,
                seed: int = 0) -> dict:
    """Validate a path (canonical side) under random base tracking errors of amplitude ``error``.

    Error model (ours; the thesis only names the amplitude, sec. 4.6.1): a smooth random 2-D
    position offset, the sum of three sinusoids per axis with 0.5-3 cycles over the run,
    scaled so its largest norm is ``error``, faded in over the first 10 % of the run (the
    base starts where it was estimated); plus a heading error of amplitude atan(error / 1 m)
    of the same kind. Every sample of every run is checked (reach, joint limits, collision).
    """
    rng = np.random.default_rng(seed)
    T = max(float(t[-1] - t[0]), 1e-9)
    tau = (t - t[0]) / T

    def smooth(shape_runs, dims):
        f = rng.uniform(0.5, 3.0, size=(shape_runs, dims, 3))
        ph = rng.uniform(0, 2 * np.pi, size=(shape_runs, dims, 3))
        a = rng.normal(size=(shape_runs, dims, 3))
        sig = np.sum(a[..., None] * np.sin(2 * np.pi * f[..., None] * tau + ph[..., None]), axis=2)
        return np.moveaxis(sig, 1, 2)  # (runs, N, dims)

    fade = 1 - np.exp(-tau / 0.1)
    dp = smooth(runs, 2) * fade[None, :, None]
    dp *= error / np.maximum(np.max(np.hypot(dp[..., 0], dp[..., 1]), axis=1), 1e-12)[:, None, None]
    dy = smooth(runs, 1)[..., 0] * fade[None]
    dy *= math.atan(error / 1.0) / np.maximum(np.max(np.abs(dy), axis=1), 1e-12)[:, None]
    pert = pose[None].repeat(runs, axis=0)
    pert[..., :2] += dp
    pert[..., 2] += dy
    chk = pose_checks(pert, _canonical(geom))
    ok = chk["valid"].all(axis=1)
    return {
        "tracking_error_m": float(error),
        "runs": int(runs),
        "success_rate": float(ok.mean()),
        "min_q4_margin_deg": math.degrees(float(np.nanmin(chk["q4_margin"]))) if np.isfinite(chk["q4_margin"]).any() else None,
        "min_clearance_m": float(np.min(chk["clearance"])),
        "all_reachable": bool(chk["reach"].all()),
        "max_abs_q4_deg": math.degrees(float(np.nanmax(np.abs(chk["q4"])))),
        "final_door_angle_deg": [math.degrees(float(np.nanmin(chk["phi"][:, -1]))),
                                 math.degrees(float(np.nanmax(chk["phi"][:, -1])))],
    }
