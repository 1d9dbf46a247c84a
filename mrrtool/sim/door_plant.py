"""Door + grasp + arm + base physics of the door task (thesis ch. 4, sec. 4.5-4.6), closed loop.

Frames, angles and ``side`` are those of ``mrrtool.kinematics`` (door frame {G}: hinge on the origin,
closed leaf on x_G, the door opening towards +y_G; door angle phi; base pose (x, y, yaw) of the
base centre in {G}; arm frame {O} = {B} turned +90 deg at ``robot.arm.mount``).

Every joint module reads its own sensors (``read_sensors``: encoder, velocity estimate, torque
sensor) once per control sample (the log's samples) and its controller sets the motor torque
held until the next sample: ``mrrtool.control.controller_step``, the code ``replay-controller``
runs -- the distributed law Eq. (3.11)-(3.35) for active joints, Eq. (3.7) for passive ones, an
open-loop torque in torque mode. The physics runs at ``dt`` below that. Models, one per kind of
motion:

1. **Pre-opening (estimation + switch), base still** -- ``closed_chain`` and ``chain_kernel``.
   The arm and the door form a closed chain: the grasp holds the knob's position (3
   constraints) and keeps the approach axis along the leaf's inward normal -n(phi) (2
   constraints); rotation about the knob's own axis is free (a knob turns). Five joints + the
   door angle - five constraints = one degree of freedom, so ``q(phi)`` follows from phi alone
   (Newton on Eq. 4.3-4.5 and the chain's orientation ``Rz(q1) Rx(-q23) Rz(q4) Rx(-q5)``, which
   reproduces Eq. 4.3-4.5). ``chain_kernel`` integrates phi under the joints' motor torques,
   their friction (Eq. 2.22), gravity, the rotor inertias and the door (leaf inertia, hinge
   clamp, viscous, spring, stop), Karnopp stick-slip for the whole chain. Consequence (noted,
   not a choice): with the base still, bringing J2 back to theta2d runs the chain backwards, so
   the door returns to the angle at which ``|J4(phi) - J1| = L`` -- the angle
   ``planning.door_state`` predicts for the start pose.

   Or, with the door task's ``compliant_estimation``, the pre-opening through the opening's
   compliant grasp: ``grasp_kernel`` (below) with the base still, the grasp's rest pose the pose
   of the rigid chain at phi = 0 (it starts unloaded) and carried on into the opening. Five
   joints + the door against a 6-D grasp leave no rigid degree of freedom: the door turns only
   as far as the grasp deflects, J4/J5 stick and slide against it, and the arm's encoders see
   the knob's arc up to that deflection (docs/design.md, "Chapter 4 numbers": the estimate is
   then ~5 cm off, which is why it is not the default).

2. **Opening phase** -- ``grasp_kernel`` (numba), spatial where the grasp is. Frames in {G}
   (z up from {O}'s origin): a = base yaw + q1 the forearm's heading, e_a = (cos a, sin a, 0);
   J2/J3's axis n2 = e_a x z (horizontal; + raises the links), J2 at l1 above J1, link 3 along
   x3 = cos(eps) e_a + sin(eps) z with eps = q2 + q3, J4's axis z4 = -sin(eps) e_a + cos(eps) z
   (vertical only when eps = 0, i.e. J2/J3 exactly at theta2d/theta3d), the wrist x4 = cos q4 x3
   + sin q4 (z x e_a), J5's axis p5 = sin q4 x3 - cos q4 (z x e_a), the approach d = cos q5 x4 +
   sin q5 z4 and the tip = J4 + l4 d -- Eq. (4.3)-(4.5) of ``kinematics.approach_axis`` in space
   (``arm_frames``). The grasp is a 6-D spring-damper (``GraspModel``, ours: k_t = 2e4 N/m on
   all three translations, k_r = 50 N m/rad on all three rotations, about half of critical
   damping) between the tip and a rest pose carried by the leaf (the pose at the phase's start,
   so the grasp starts unloaded): F = -k_t (tip - k) - c_t (v_tip - v_k) and T = -k_r theta -
   c_r (w_grip - w_leaf) component-wise in the gripper frame (x_s, p5, d), theta = 1/2 sum_i r_i
   x g_i the small rotation from the rest axes r_i to the gripper's g_i. Each joint feels the
   moment of (F, T) about its own axis (z at J1, n2 at J2 and J3, z4 and p5 at the DAUJ
   centre), so a vertical grasp force or a pitch/roll torque loads J2, J3, J5 and the wrist's
   tx/ty -- e.g. when J4 turns about an axis tilted by eps. Dynamics: the yaw of body A (links
   1-3, about J1 on the moving base) and body B (links 4-5, about J4) as rigid bodies in the
   plane (their inertia about the tilted axis differs by O(eps^2): neglected), with the base's J1
   acceleration and yaw as inputs (the base is a velocity-controlled differential drive, much
   heavier than the arm: kinematic), rotor inertias I_m gamma^2 on each joint; J2, J3 each turn
   their links (``PitchJoints``) under gravity and the grasp; J5, passive with J4 (the DAUJ is
   one unit, sec. 4.5.1 step 4), turns the gripper under its weight and the grasp; the leaf turns
   about the hinge under the grasp's reaction. Joint friction is Eq.
   (2.22) on the link side (gamma Fr(q', tau_s)); passive joints get the feed-forward of Eq.
   (3.7), so they stick until the external torque passes gamma (g_l Fc + Fs - F_m) ~
   ``Joint.passive_threshold`` (Karnopp stick-slip: a stuck joint holds any torque below that,
   exactly). Passive joints use g_l = 1: a back-driven joint transmits only its own friction,
   and evaluating g_l on it makes the breakaway a fixed point 1/(1 - g1 Fc) times larger (x4.3
   for the mobile MRR's J1), which contradicts the measured Table 3.1 thresholds the robot's
   compensation reproduces (the thesis's ~2 N m for the DAUJ). Driven joints keep
   g_l(tau_s/gamma). Joint limits of J1, J4 are hard stops (stiff spring-dampers). Semi-implicit
   Euler at the door task's ``dt`` (default 1 ms).

   A base yaw about the vertical (the heading error of sec. 4.6) moves none of these axes: with
   J1 vertical (the thesis's assumption iii) it is a symmetry of the model, and a base path
   turned about the hinge is the door at another angle. Only eps tilts J4 (an error of the
   estimated knob height puts the knob above or below the DAUJ centre instead).

Wrist force sensor (``door_signals``): at the DAUJ centre (J4/J5 intersection), tared with the
gripper hanging free, so it reads the grasp wrench the knob exerts on the gripper, moved to the
DAUJ centre: (F, T + l4 d x F). Sensor frame, fixed to the gripper: z along the approach axis d
(towards the knob), x = -sin q5 x4 + cos q5 z4 (up when the wrist is level), y = z x x = p5 (to
the right of the approach). So ``fz`` is the pull (positive = tension), ``fy`` the lateral
force, ``fx`` the vertical one, ``tx`` the torque about J4's axis (the DAUJ's yaw) when level,
``ty`` about J5's (pitch), ``tz`` about the approach axis (roll).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from ..control import controller_step
from ..errors import BadInput, NotConverged
from ..jit import njit
from ..kinematics import approach_axis, arm_base_position, forward_kinematics, wrap_angle
from ..robot import Joint, RobotModel

G_ACC = 9.81


# --------------------------------------------------------------------------------------
# parameters


@dataclass(frozen=True)
class DoorModel:
    """The door simulator (thesis Fig. 4.8). SI units, radians.

    radius : hinge axis to knob, m. knob_height : knob above {O}, m (h of Eq. 4.2).
    side : +1 hinge on the robot's right (a pull door opens ccw), -1 on its left.
    opens : ``pull`` (towards the robot, phi > 0; the frame stop holds phi < 0) or ``push`` (away
    from it, phi < 0; the stop at phi > 0), in both kernels (the opening phase pulls doors open,
    thesis sec. 6.1.2: a push door meets its stop in the pre-opening only).
    leaf_inertia : kg m^2 about the hinge. hinge_friction : the clamp, Coulomb N m (static = same).
    hinge_viscous : N m s/rad (ours, small). spring : closing spring N m/rad (0: none).
    """

    radius: float = 0.84
    knob_height: float = 0.40
    side: int = 1
    opens: str = "pull"
    leaf_inertia: float = 4.0
    hinge_friction: float = 10.0
    hinge_viscous: float = 0.2
    spring: float = 0.0

    @property
    def opening_sign(self) -> float:
        """The sign of phi when the door is open: +1 a pull door, -1 a push door."""
        return 1.0 if self.opens == "pull" else -1.0

    def knob(self, phi):
        phi = np.asarray(phi, dtype=float)
        return np.stack([self.side * self.radius * np.cos(phi), self.radius * np.sin(phi)], axis=-1)

    def normal(self, phi):
        """Inward normal n(phi) of the leaf's face on the robot's side (= opening direction)."""
        phi = np.asarray(phi, dtype=float)
        return np.stack([-self.side * np.sin(phi), np.cos(phi)], axis=-1)


@dataclass(frozen=True)
class GraspModel:
    """Firm grasp as a 6-D spring-damper (ours): translational k (N/m) along all three axes,
    rotational (N m/rad) about all three, each with damping (ours: about 0.5 of critical). The
    opening phase's grasp (``grasp_kernel``), and the pre-opening's with the door task's
    ``compliant_estimation``; else the pre-opening chain is rigid (``chain_kernel``) but for
    ``closed_chain``'s trailing |F|/k_trans."""

    k_trans: float = 2.0e4
    c_trans: float = 250.0
    k_rot: float = 50.0
    c_rot: float = 3.0


@dataclass(frozen=True)
class PlanarArm:
    """The arm with J2/J3 locked: body A (links 1-3) about J1, body B (links 4-5) about J4.

    forearm : L, horizontal J1 -> J4, m. wrist : l4, m. m_a, c_a, i_a: mass, com distance from
    J1, inertia about the com (vertical). m_b, c_b, i_b likewise from J4. Link com distances
    are taken along each link (|com_y| of the robot file, the links extend along -y there).
    """

    forearm: float
    wrist: float
    m_a: float
    c_a: float
    i_a: float
    m_b: float
    c_b: float
    i_b: float

    @classmethod
    def from_robot(cls, robot: RobotModel, q2: float, q3: float) -> PlanarArm:
        j = robot.joints
        l1, l2, l3, l4 = robot.arm.link_lengths
        dist = [0.0, abs(j[1].link.com[1]) * math.cos(q2),
                l2 * math.cos(q2) + abs(j[2].link.com[1]) * math.cos(q2 + q3)]
        m = [j[k].link.mass for k in range(3)]
        izz = [j[k].link.inertia[2] for k in range(3)]
        m_a = sum(m)
        c_a = sum(mk * dk for mk, dk in zip(m, dist)) / m_a
        i_j1 = sum(iz + mk * dk * dk for iz, mk, dk in zip(izz, m, dist))
        distb = [abs(j[3].link.com[1]), abs(j[4].link.com[1])]
        mb = [j[3].link.mass, j[4].link.mass]
        izb = [j[3].link.inertia[2], j[4].link.inertia[2]]
        m_b = sum(mb)
        c_b = sum(mk * dk for mk, dk in zip(mb, distb)) / m_b
        i_j4 = sum(iz + mk * dk * dk for iz, mk, dk in zip(izb, mb, distb))
        return cls(
            forearm=float(l2 * math.cos(q2) + l3 * math.cos(q2 + q3)), wrist=float(l4),
            m_a=m_a, c_a=c_a, i_a=i_j1 - m_a * c_a * c_a, m_b=m_b, c_b=c_b, i_b=i_j4 - m_b * c_b * c_b,
        )


def joint_row(j: Joint) -> np.ndarray:
    """Kernel parameter row of one joint: gamma, I_r, B, Fc, Fs, Ftau, g1, g2, Fm+, Fm-, tau_max, lo, hi,
    then B, Fc, Fs, Ftau for q' < 0 (columns 13-16: the same unless the joint has ``friction_negative``)."""
    fm = j.compensation
    f, n = j.directions
    return np.array([j.gear_ratio, j.rotor_inertia * j.gear_ratio ** 2, f.B, f.Fc, f.Fs, f.Ftau,
                     f.g1, f.g2, fm[0], fm[1], j.torque_limit, j.position_limits[0],
                     j.position_limits[1], n.B, n.Fc, n.Fs, n.Ftau], dtype=float)


# --------------------------------------------------------------------------------------
# pre-opening: the closed chain (base still)


def tip_in_door_frame(q: np.ndarray, pose, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """Tip (N, 3) [x, y, z above {O}] and approach axis (N, 3) in {G} for joint angles q (N, 5)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    ll = robot.arm.link_lengths
    tip_o = forward_kinematics(q, ll)
    app_o = approach_axis(q)
    yaw_o = float(pose[2]) + math.pi / 2
    c, s = math.cos(yaw_o), math.sin(yaw_o)
    p1 = arm_base_position(pose, robot.arm.mount)
    tip = np.column_stack([p1[0] + c * tip_o[:, 0] - s * tip_o[:, 1],
                           p1[1] + s * tip_o[:, 0] + c * tip_o[:, 1], tip_o[:, 2]])
    app = np.column_stack([c * app_o[:, 0] - s * app_o[:, 1], s * app_o[:, 0] + c * app_o[:, 1], app_o[:, 2]])
    return tip, app


def _chain_residuals(Q, phi, pull, pose, robot, door: DoorModel, k_trans: float) -> np.ndarray:
    """Closed-chain residuals (M, 5) for a batch of joint vectors Q (M, 5) at door angle phi."""
    tip, app = tip_in_door_frame(Q, pose, robot)
    n = door.normal(phi)
    target = door.knob(phi) + (pull / k_trans) * n  # the tip trails the knob by |F|/k
    leaf = np.array([door.side * math.cos(phi), math.sin(phi)])
    return np.column_stack([tip[:, 0] - target[0], tip[:, 1] - target[1], tip[:, 2] - door.knob_height,
                            app[:, 2], app[:, :2] @ leaf])


_H = 1e-7
_STENCIL = np.vstack([np.zeros(5), _H * np.eye(5), -_H * np.eye(5)])


def _newton(q0, phi, pull, pose, robot, door, k_trans, tol=1e-12, iters=30):
    """Newton on the closed chain; returns q."""
    q = np.array(q0, dtype=float)
    for _ in range(iters):
        R = _chain_residuals(q + _STENCIL, phi, pull, pose, robot, door, k_trans)
        r = R[0]
        J = (R[1:6] - R[6:11]).T / (2 * _H)
        if np.max(np.abs(r)) < tol:
            break
        q = q + np.linalg.solve(J, -r)
    r = _chain_residuals(q[None, :], phi, pull, pose, robot, door, k_trans)[0]
    if np.max(np.abs(r)) > 1e-9:
        raise NotConverged(
            f"door task: the arm cannot hold the knob at door angle {math.degrees(phi):.2f} deg from base "
            f"pose {np.round(pose, 3).tolist()} (closed-chain residual {np.max(np.abs(r)):.2e} m)"
        )
    return q


def _chain_residuals_batch(Q, phi, pull, pose, robot, door: DoorModel, k_trans: float) -> np.ndarray:
    """Closed-chain residuals (N, 5) for joint vectors Q (N, 5) at door angles phi (N,)."""
    tip, app = tip_in_door_frame(Q, pose, robot)
    n = door.normal(phi)
    target = door.knob(phi) + (pull / k_trans)[:, None] * n
    leaf = np.column_stack([door.side * np.cos(phi), np.sin(phi)])
    return np.column_stack([tip[:, 0] - target[:, 0], tip[:, 1] - target[:, 1], tip[:, 2] - door.knob_height,
                            app[:, 2], np.sum(app[:, :2] * leaf, axis=1)])


def refine_chain(q, phi, pull, pose, robot, door: DoorModel, k_trans: float, iters: int = 2) -> np.ndarray:
    """Newton steps on the closed chain for every sample at once (q (N, 5) near the solution)."""
    q = np.array(q, dtype=float)
    phi = np.asarray(phi, dtype=float)
    pull = np.asarray(pull, dtype=float)
    n = len(q)
    for _ in range(iters):
        Q = (q[:, None, :] + _STENCIL[None, :, :]).reshape(-1, 5)
        R = _chain_residuals_batch(Q, np.repeat(phi, 11), np.repeat(pull, 11), pose, robot, door,
                                   k_trans).reshape(n, 11, 5)
        J = np.transpose(R[:, 1:6] - R[:, 6:11], (0, 2, 1)) / (2 * _H)
        q = q + np.linalg.solve(J, -R[:, 0, :, None])[..., 0]
    return q


def planar_guess(phi: float, pose, robot: RobotModel, door: DoorModel) -> np.ndarray:
    """A seed for ``closed_chain``: q1/q4 from the plane triangle, J2/J3 (elbow up) reaching J4 at
    the knob's height (with J1 at the locked-arm length L, the Eq. (4.9) angles theta2d, -theta2d)."""
    l1, l2, l3, l4 = robot.arm.link_lengths
    n = door.normal(phi)
    j4 = door.knob(phi) + l4 * n
    p1 = arm_base_position(pose, robot.arm.mount)
    fore = math.atan2(j4[1] - p1[1], j4[0] - p1[0])
    wrist = math.atan2(-n[1], -n[0])
    d, dz = math.hypot(j4[1] - p1[1], j4[0] - p1[0]), door.knob_height - l1
    D = math.hypot(d, dz)
    a2 = math.atan2(dz, d) + math.acos(max(-1.0, min(1.0, (l2 * l2 + D * D - l3 * l3) / (2 * l2 * D))))
    a3 = math.atan2(dz - l2 * math.sin(a2), d - l2 * math.cos(a2))
    return np.array([wrap_angle(fore - pose[2]), a2, a3 - a2, wrap_angle(wrist - fore), 0.0])


@dataclass(frozen=True, eq=False)
class ChainCurve:
    """q(phi) of the closed chain on a grid, with spline interpolation and derivatives."""

    phi: np.ndarray
    q: np.ndarray
    _spline: CubicSpline = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_spline", CubicSpline(self.phi, self.q, axis=0))

    def __call__(self, phi, nu: int = 0) -> np.ndarray:
        return self._spline(np.asarray(phi, dtype=float), nu)

    def phi_where_q2(self, q2: float) -> float | None:
        """Door angle on the chain where J2 is at q2 (first crossing from phi = 0), or None."""
        d = self.q[:, 1] - q2
        idx = np.nonzero(np.sign(d[1:]) != np.sign(d[:-1]))[0]
        if d[0] == 0:
            return float(self.phi[0])
        if idx.size == 0:
            return None
        k = int(idx[0])
        lo, hi = float(self.phi[k]), float(self.phi[k + 1])
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if np.sign(self(mid)[1] - q2) == np.sign(d[k]):
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)


def closed_chain(pose, robot: RobotModel, door: DoorModel, phi_max: float, pull=None,
                 k_trans: float = 2.0e4, n_grid: int = 241, limits_upto: float | None = None) -> ChainCurve:
    """Solve the pre-opening closed chain q(phi) from phi = 0 to phi_max by continuation.

    ``phi_max`` < 0 for a push door (``DoorModel.opens``); the curve is returned on increasing
    phi either way. ``pull(phi)`` (N, optional) is the knob force along the opening direction;
    the tip trails the knob by pull/k_trans.
    Raises NotConverged if the knob leaves the arm's reach and BadInput if a joint leaves its
    limits (checked up to ``limits_upto``, default phi_max, of the same sign).
    """
    phis = np.linspace(0.0, phi_max, n_grid)
    qs = np.empty((n_grid, 5))
    q = planar_guess(0.0, pose, robot, door)
    for k, ph in enumerate(phis):
        f = 0.0 if pull is None else float(pull(ph))
        q = _newton(q if k == 0 else 2 * qs[k - 1] - (qs[k - 2] if k > 1 else qs[k - 1]),
                    ph, f, pose, robot, door, k_trans)
        qs[k] = q
    lo = np.array([j.position_limits[0] for j in robot.joints[:5]])
    hi = np.array([j.position_limits[1] for j in robot.joints[:5]])
    upto = phi_max if limits_upto is None else limits_upto
    bad = ((qs < lo) | (qs > hi)) & (np.abs(phis[:, None]) <= abs(upto) + 1e-12)
    if bad.any():
        k, i = np.argwhere(bad)[0]
        raise BadInput(
            f"door task: holding the knob from base pose {np.round(pose, 3).tolist()} needs "
            f"{robot.joints[i].name} = {math.degrees(qs[k, i]):.1f} deg at door angle "
            f"{math.degrees(phis[k]):.1f} deg, outside its limits; open less during estimation "
            "or move the base start"
        )
    order = np.argsort(phis)
    return ChainCurve(phi=phis[order], q=qs[order])


def gravity_loads(q: np.ndarray, robot: RobotModel) -> np.ndarray:
    """Static gravity torques (N, 5) the pitch joints J2, J3, J5 carry (link side, + = holding up).

    Horizontal lever arms of the link masses along the thesis geometry (link k's com at
    |com_y| along link k); J1, J4 (vertical axes in the opening phase) carry none.
    """
    q = np.atleast_2d(q)
    j = robot.joints
    _, l2, l3, _ = robot.arm.link_lengths
    m2, m3, m4, m5 = (j[k].link.mass for k in (1, 2, 3, 4))
    d2, d3, d4, d5 = (abs(j[k].link.com[1]) for k in (1, 2, 3, 4))
    c2, c23 = np.cos(q[:, 1]), np.cos(q[:, 1] + q[:, 2])
    wrist = m4 * d4 + m5 * d5
    out = np.zeros((len(q), 5))
    out[:, 4] = G_ACC * m5 * d5
    out[:, 2] = G_ACC * (m3 * d3 * c23 + (m4 + m5) * l3 * c23 + wrist)
    out[:, 1] = G_ACC * (m2 * d2 * c2 + m3 * (l2 * c2 + d3 * c23) + (m4 + m5) * (l2 * c2 + l3 * c23) + wrist)
    return out


def link_friction(dq, tau_s, row: np.ndarray, smooth: float = 1e-3):
    """Link-side friction gamma Fr(q', tau_s) of Eq. (2.22), each direction with its own B, Fc, Fs,
    Ftau (smooth sign for prescribed motion)."""
    dq = np.asarray(dq)
    gam, g1, g2 = row[0], row[6], row[7]
    B, Fc, Fs, Ft = (np.where(dq < 0, row[13 + k], row[2 + k]) for k in range(4))
    tau = np.asarray(tau_s) / gam
    gl = 1.0 + g1 * np.abs(tau) + g2 * tau * tau
    sg = np.tanh(np.asarray(dq) / smooth)
    return gam * (B * dq + (gl * Fc + Fs * np.exp(-Ft * dq * dq)) * sg)


# --------------------------------------------------------------------------------------
# the joints' sensors and controllers inside the loop

# per-joint record of both kernels (J[k, column, joint]): true angle, encoder angle, velocity
# estimate, true and sensed reducer torque, the controller's command, the desired angle
(J_Q, J_QM, J_DQM, J_TS, J_TSM, J_CMD, J_QD) = range(7)
N_J = 7
# sensor state rows (``sensor_state``): resolution, encoder offset, torque bias, velocity filter
# gain, previous encoder angle, filtered velocity; row 6: [samples read, time of the last one]
(S_RES, S_OFF, S_BIAS, S_ALPHA, S_PREV, S_DQ, S_CLOCK) = range(7)


def sensor_state(robot: RobotModel, offsets: np.ndarray, dt_log: float) -> np.ndarray:
    """Initial state of the joints' sensors (``read_sensors``) for J1..J5 at the log rate.

    Encoder resolution 2 pi/(4 lines gamma) at the link, the drive's first-order velocity filter,
    the torque sensors' bias (``robot.sensors``); ``offsets`` (5,) the encoders' phase, rad.
    """
    joints = robot.joints[:5]
    S = np.zeros((7, 5))
    S[S_RES] = [2 * np.pi / (4 * robot.sensors.encoder_lines * j.gear_ratio) for j in joints]
    S[S_OFF] = offsets
    S[S_BIAS] = robot.sensors.torque_bias
    S[S_ALPHA] = 1.0 - math.exp(-2 * math.pi * robot.sensors.velocity_filter_hz * dt_log)
    return S


@njit(cache=True)
def read_sensors(S, q, dq, ts, qn, tn, dt, noisy, qm, dqm, tsm):
    """One sample of every joint's encoder, velocity estimate and torque sensor (in place).

    Noisy: angle noise ``qn`` then quantisation, velocity = low-passed encoder difference, torque
    = ``ts`` + bias + ``tn``. Otherwise the true values.
    """
    first = S[S_CLOCK, 0] < 0.5
    for i in range(q.shape[0]):
        if noisy:
            res, off = S[S_RES, i], S[S_OFF, i]
            enc = math.floor((q[i] + qn[i] + off) / res + 0.5) * res - off
            if first or dt <= 0.0:
                S[S_DQ, i] = 0.0
            else:
                S[S_DQ, i] += S[S_ALPHA, i] * ((enc - S[S_PREV, i]) / dt - S[S_DQ, i])
            S[S_PREV, i] = enc
            qm[i] = enc
            dqm[i] = S[S_DQ, i]
            tsm[i] = ts[i] + S[S_BIAS, i] + tn[i]
        else:
            qm[i] = q[i]
            dqm[i] = dq[i]
            tsm[i] = ts[i]
    S[S_CLOCK, 0] += 1.0


@njit(cache=True)
def _control_sample(S, t, q, dq, ts, qn, tn, noisy, P, TH, THK, iY, iI, iJ, hist, mode, qd_in, tff,
                    comp, rec):
    """Sensors, then the joints' controllers (``control.controller_step``) for one sample.

    ``qd_in`` NaN entries take the sensed angle (passive and torque-mode joints). Fills ``rec``
    (N_J, 5) and returns nothing; the command is rec[J_CMD].
    """
    n = q.shape[0]
    dt = t - S[S_CLOCK, 1] if S[S_CLOCK, 0] > 0.5 else 0.0
    S[S_CLOCK, 1] = t
    qm, dqm, tsm = np.empty(n), np.empty(n), np.empty(n)
    read_sensors(S, q, dq, ts, qn, tn, dt, noisy, qm, dqm, tsm)
    qd = np.empty(n)
    for i in range(n):
        qd[i] = qm[i] if math.isnan(qd_in[i]) else qd_in[i]
    tau, u, e = np.empty(n), np.empty(n), np.empty(n)
    controller_step(P, TH, THK, iY, iI, iJ, hist, mode, qm, dqm, tsm, qd, tff, comp, dt, tau, u, e)
    for i in range(n):
        rec[J_Q, i], rec[J_QM, i], rec[J_DQM, i] = q[i], qm[i], dqm[i]
        rec[J_TS, i], rec[J_TSM, i], rec[J_CMD, i], rec[J_QD, i] = ts[i], tsm[i], tau[i], qd[i]


@njit(cache=True)
def _fric(dq, taus, r):
    """Link-side friction gamma Fr(q', tau_s) of Eq. (2.22) (sign 0 at rest), each direction with
    its own B, Fc, Fs, Ftau, and the breakaway for a push in the positive and the negative sense."""
    gam = r[0]
    tau = taus / gam
    gl = 1.0 + r[6] * abs(tau) + r[7] * tau * tau
    sg = 1.0 if dq > 0 else (-1.0 if dq < 0 else 0.0)
    c = 13 if dq < 0 else 2  # the columns of this direction's B, Fc, Fs, Ftau
    fr = gam * (r[c] * dq + (gl * r[c + 1] + r[c + 2] * math.exp(-r[c + 3] * dq * dq)) * sg)
    return fr, gam * (gl * r[3] + r[4]), gam * (gl * r[14] + r[15])


@njit(cache=True)
def joint_step(q, dq, tm, ext, inertia, r, load, dt, v_eps):
    """One semi-implicit Euler step of a single joint whose link has ``inertia`` (kg m^2) and an
    external link torque ``ext``: (inertia + I_m gamma^2) q'' = gamma tm - gamma Fr + ext.

    Friction Eq. (2.22) with g_l on ``load`` (the reducer torque; 0 for a back-driven joint),
    Karnopp stick-slip. Returns (q, dq, reducer torque on the link, q'').
    """
    m = r[0] * tm
    net = m + ext
    total = inertia + r[1]
    f, brk_pos, brk_neg = _fric(dq, load, r)
    brk = brk_pos if net > 0 else brk_neg  # the breakaway in the sense the joint is pushed
    if abs(dq) < v_eps and abs(net + total * dq / dt) <= brk:
        ddq = -dq / dt
        fr = net - total * ddq
    else:
        if abs(dq) < v_eps:
            fr = brk if net > 0 else -brk
        else:
            fr = f
        ddq = (net - fr) / total
    ts = m - fr - r[1] * ddq
    new = dq + ddq * dt
    if abs(dq) < v_eps and abs(net + total * dq / dt) <= brk:
        new = 0.0
    elif dq * new < 0.0:
        new = 0.0
    return q + new * dt, new, ts, ddq


# --------------------------------------------------------------------------------------
# estimation phase: the closed chain under J2's torque (base still)

# columns of the chain kernel's door record X (one row per log sample)
(X_PHI, X_DPHI, X_PULL, X_PUSH) = range(4)
N_X = 4


@njit(cache=True)
def _interp_row(G, phi, grid, out):
    """Linear interpolation of the uniform grid G (M, 5) (phi_0 = grid[0], step grid[1]) at phi."""
    x = (phi - grid[0]) / grid[1]
    m = G.shape[0]
    k = int(math.floor(x))
    if k < 0:
        k = 0
    if k > m - 2:
        k = m - 2
    w = x - k
    for i in range(G.shape[1]):
        out[i] = (1.0 - w) * G[k, i] + w * G[k + 1, i]


@njit(cache=True)
def _wrist_yaw(q):
    """Horizontal direction in {O} of the approach axis for joint angles q (5,), rad
    (``kinematics.wrist_direction``: the l4 column of Eq. 4.3-4.4)."""
    c1, s1, c4, s4 = math.cos(q[0]), math.sin(q[0]), math.cos(q[3]), math.sin(q[3])
    c5, s5, c23, s23 = math.cos(q[4]), math.sin(q[4]), math.cos(q[1] + q[2]), math.sin(q[1] + q[2])
    return math.atan2(c5 * (s1 * s4 - c1 * c4 * c23) + c1 * s5 * s23, c5 * (c1 * s4 + s1 * c4 * c23) - s1 * s5 * s23)


@njit(cache=True)
def _push_reading(rec, pj, measure, dt):
    """What a push is released by: the pushing joint's encoder angle (``measure`` 0) or the
    wrist's yaw from every encoder (1; with a firm grasp it turns with the door), and its rate
    from the joints' velocity estimates over ``dt``."""
    if measure == 0:
        return rec[J_QM, pj], rec[J_DQM, pj]
    ahead = rec[J_QM] + dt * rec[J_DQM]
    yaw = _wrist_yaw(rec[J_QM])
    return yaw, _wrap(_wrist_yaw(ahead) - yaw) / dt


@njit(cache=True)
def _wrap(a):
    """An angle wrapped to [-pi, pi), rad (``kinematics.wrap_angle`` for the kernels)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def _push_torque(push, ps, J, k, t, dt_log):
    """The torque-mode joint's push (N m on the link) at sample k, from the readings of sample k - 1
    in J (the kernels' ``push`` settings; ``ps`` = [torque, state (0 pushing, 2 released), the
    reading at the start], carried between samples): released (0) once the reading has travelled
    push[3] rad or the torque has reached push[6]; else ramped at push[1] N m/s (sign push[4]) from
    push[2] s while the reading's rate is below push[5] and the pushing joint's velocity estimate
    below push[8] rad/s."""
    pj = int(push[0])
    if k > 0 and ps[1] == 0.0 and pj >= 0:
        seen, rate = _push_reading(J[k - 1], pj, int(push[7]), dt_log)
        if abs(_wrap(seen - ps[2])) > push[3] or abs(ps[0]) >= push[6]:
            ps[1] = 2.0
            ps[0] = 0.0
        elif t[k] > push[2] and abs(rate) < push[5] and abs(J[k - 1, J_DQM, pj]) < push[8]:
            ps[0] += push[1] * (t[k] - t[k - 1]) * push[4]
    return ps[0]


@njit(cache=True)
def chain_kernel(grid, Q0, D0, DD0, GRV, rows, door, mode, tff, push, qd_log, t, dt_log, n_sub,
                 S, qn, tn, noisy, P, TH, THK, iY, iI, iJ, hist, x0, J, X):
    """The estimation phase as one degree of freedom phi (the closed chain q(phi)), closed loop.

    Chain tables on the phi grid (``grid`` = [phi_0, step]): q(phi) = Q0, D0 = dq/dphi, DD0 =
    d2q/dphi2 and GRV the joints' gravity loads. The grasp is rigid here: its trailing (|F|/k,
    ``closed_chain``'s ``pull``) is left out, because near the closed door the chain is nearly
    singular (|dq/dphi| up to 15) and quasi-static trailing would make the angles jump with the
    force. ``rows`` (5, 13) ``joint_row``; door = [side, r, I, F_h, b_h, k_s, opening sign] (the
    frame stop holds phi against the opening sign, ``DoorModel.opens``); mode (5,) the
    joints' working modes; tff (5,) the torque-mode command (motor side) before the push;
    qd_log (N, 5) the active joints' q_d (NaN: not active).
    push = [joint (-1: none), rate, t_start, travel, sign, speed, limit, measure, joint speed]: the
    torque-mode joint's link torque rises at ``rate`` (N m/s) from ``t_start`` while the measured
    rate is below ``speed`` rad/s and the joint's own below ``joint speed``, is held while above,
    and is released (0) once the measured angle has travelled ``travel`` rad or the torque has
    reached ``limit`` N m (``_push_torque``). Measured (``_push_reading``, from the sensors'
    readings): ``measure`` 0 the pushing joint's own encoder, 1 the wrist's yaw (the door's angle
    as the arm's encoders see it).

    Dynamics (Lagrange on phi): (I + sum I_r q_i'^2) phi'' + sum I_r q_i' q_i'' phi'^2 = sum gamma
    (tau_i - Fr_i) q_i' - sum G_i q_i' - b_h phi' - k_s phi - F_h sign phi'; the links are
    quasi-static (their inertia is small next to the leaf's). Karnopp for the chain: it sticks
    while the net drive stays within the sum of the breakaways F_h + sum |q_i'| brk_i; a stuck
    chain's friction is shared in proportion to those breakaways. The reducer torque of joint i
    is gamma tau_i - Fr_i - I_r q_i''. x0 = [phi, phi', reducer torques (5)]. Fills J (N, N_J, 5)
    and X (N, N_X); returns x0's final values.
    """
    n = 5
    N = t.shape[0]
    rad, Id, Fh, bh, ks = door[1], door[2], door[3], door[4], door[5]
    pj = int(push[0])
    measure = int(push[7])
    osign = door[6]
    phi, dphi = x0[0], x0[1]
    ts = x0[2:7].copy()
    v_eps = 1e-5
    h = dt_log / n_sub
    d0, dd0, grv = np.empty(n), np.empty(n), np.empty(n)
    q, dq = np.empty(n), np.empty(n)
    comp = np.ones(n)
    tq = np.empty(n)
    fr = np.empty(n)
    brk = np.empty(n)
    brk_pos, brk_neg = np.empty(n), np.empty(n)
    pull = 0.0
    ps = np.zeros(3)  # the push: torque, state, start reading (``_push_torque``)
    for k in range(N):
        _interp_row(Q0, phi, grid, q)
        _interp_row(D0, phi, grid, d0)
        for i in range(n):
            dq[i] = d0[i] * dphi
        # the torque-mode joint's push, from its own encoder
        rec = J[k]
        for i in range(n):
            tq[i] = tff[i]
        tau_push = _push_torque(push, ps, J, k, t, dt_log)
        if pj >= 0:
            tq[pj] += tau_push / rows[pj, 0]
        _control_sample(S, t[k], q, dq, ts, qn[k], tn[k], noisy, P, TH, THK, iY, iI, iJ, hist, mode,
                        qd_log[k], tq, comp, rec)
        if k == 0 and pj >= 0:
            ps[2] = _push_reading(rec, pj, measure, dt_log)[0]
        X[k, X_PHI], X[k, X_DPHI], X[k, X_PULL], X[k, X_PUSH] = phi, dphi, pull, tau_push
        for i in range(n):
            lim = rows[i, 10]
            tq[i] = min(max(rec[J_CMD, i], -lim), lim)
        for _sub in range(n_sub):
            _interp_row(D0, phi, grid, d0)
            _interp_row(DD0, phi, grid, dd0)
            _interp_row(GRV, phi, grid, grv)
            ieff = Id
            stop = -2.0e4 * phi - 100.0 * dphi if phi * osign < 0.0 else 0.0  # the door stop (frame)
            drive = -bh * dphi - ks * phi + stop
            cap = Fh
            for i in range(n):
                ri = rows[i]
                ieff += ri[1] * d0[i] * d0[i]
                drive += ri[0] * tq[i] * d0[i] - grv[i] * d0[i] - ri[1] * d0[i] * dd0[i] * dphi * dphi
                load = ts[i] if mode[i] != 0 else 0.0  # g_l only on driven joints (module docstring)
                fr[i], brk_pos[i], brk_neg[i] = _fric(d0[i] * dphi, load, ri)
            # each joint's breakaway in the sense the chain pushes it (the door's motion, or the drive at rest)
            sense = (1.0 if dphi > 0 else -1.0) if abs(dphi) >= v_eps else (1.0 if drive > 0 else -1.0)
            for i in range(n):
                brk[i] = brk_pos[i] if sense * d0[i] >= 0 else brk_neg[i]
                cap += brk[i] * abs(d0[i])
            if abs(dphi) < v_eps and abs(drive + ieff * dphi / h) <= cap:
                ddphi = -dphi / h
                fh_used = (drive - ieff * ddphi) / cap * Fh
                for i in range(n):
                    # joint i's own friction takes its own motor torque first (up to its
                    # breakaway); its link carries its share of the rest of the chain's load
                    ri = rows[i]
                    own = min(max(ri[0] * tq[i], -brk[i]), brk[i])
                    rest_load = drive - ieff * ddphi - own * d0[i]
                    fr[i] = ri[0] * tq[i] + brk[i] * (1.0 if d0[i] >= 0 else -1.0) * rest_load / cap
                stuck = True
            else:
                sgn = (1.0 if dphi > 0 else -1.0) if abs(dphi) >= v_eps else (1.0 if drive > 0 else -1.0)
                fh_used = sgn * Fh
                resist = fh_used
                for i in range(n):
                    if abs(dphi) < v_eps:
                        fr[i] = sgn * brk[i] * (1.0 if d0[i] >= 0 else -1.0)
                    resist += fr[i] * d0[i]
                ddphi = (drive - resist) / ieff
                stuck = False
            for i in range(n):
                ts[i] = rows[i, 0] * tq[i] - fr[i] - rows[i, 1] * (d0[i] * ddphi + dd0[i] * dphi * dphi)
            pull = (Id * ddphi + fh_used + bh * dphi + ks * phi - stop) / rad
            new = dphi + ddphi * h
            if stuck or dphi * new < 0.0:
                new = 0.0
            dphi = new
            phi += dphi * h
    out = np.empty(7)
    out[0], out[1] = phi, dphi
    out[2:] = ts
    return out


# --------------------------------------------------------------------------------------
# the spatial kernel: the opening phase (and the pre-opening through the compliant grasp)

# output columns of the kernel (one row per log sample)
(O_PHI, O_DPHI, O_Q1, O_DQ1, O_Q4, O_DQ4, O_TS1, O_TS4, O_TM1, O_TM4, O_FX, O_FY, O_TG,
 O_TZJ4, O_DDQ1, O_DDQ4, O_STUCK1, O_STUCK4, O_TP5, O_FZ) = range(20)
O_WRENCH = 20  # first of the wrist sensor's fx, fy, fz, tx, ty, tz (module docstring)
O_PUSH = 26  # the torque-mode joint's push, N m on the link
O_DEFL = 27  # first of the grasp's deflection x, y, z in {G}: the tip minus its rest point, m
N_OUT = 30


def base_inputs(t_fine, t_path, poses, mount) -> np.ndarray:
    """The kernel's base rows (``grasp_kernel``'s ``base``) at t_fine from base poses (M, 3) at t_path.

    J1 position/velocity/acceleration and yaw/rate/acceleration (rows, 9) of a base that follows
    the poses exactly (clamped cubic splines; at rest after the last pose).
    """
    cs = [CubicSpline(t_path, poses[:, k], bc_type="clamped") for k in range(3)]
    tt = np.clip(t_fine, t_path[0], t_path[-1])
    x, y, yaw = (c(tt) for c in cs)
    vx, vy, w = (c(tt, 1) for c in cs)
    ax, ay, dw = (c(tt, 2) for c in cs)
    after = t_fine > t_path[-1]
    for arr in (vx, vy, w, ax, ay, dw):
        arr[after] = 0.0
    mx, my = mount
    c, s = np.cos(yaw), np.sin(yaw)
    rx, ry = c * mx - s * my, s * mx + c * my  # R m
    px, py = x + rx, y + ry
    pvx, pvy = vx - w * ry, vy + w * rx
    pax = ax - dw * ry - w * w * rx
    pay = ay + dw * rx - w * w * ry
    return np.column_stack([px, py, pvx, pvy, pax, pay, yaw, w, dw])


@dataclass(frozen=True)
class PitchJoints:
    """The opening phase's joints about horizontal axes (J2, J3, J5) and the arm's spatial geometry.

    J2, J3 (active): the links beyond them (inertia ``i2``, ``i3`` kg m^2 about their axes) under
    gravity G2 = a2 cos q2 + b cos(q2 + q3) + w, G3 = b cos(q2 + q3) + w (``gravity_loads``) and
    the grasp's wrench. J5 (passive, with J4): the gripper (``i5`` about J5) under its weight
    (moment ``g5`` = m5 g d5 when level) and the grasp's wrench; ``k5``, ``c5`` are the grasp's
    stiffness and damping about J5's axis (``GraspModel.k_rot``, ``c_rot``). ``l1`` .. ``l3``
    place J2, J3 and J4 (the DAUJ centre; Eq. 4.3-4.5, the tip is l4 = ``PlanarArm.wrist`` on).
    """

    a2: float
    b: float
    w: float
    i2: float
    i3: float
    i5: float
    k5: float
    c5: float
    g5: float
    l1: float
    l2: float
    l3: float

    @classmethod
    def from_robot(cls, robot: RobotModel, q2: float, q3: float, grasp: GraspModel) -> PitchJoints:
        j = robot.joints
        l1, l2, l3, _ = robot.arm.link_lengths
        m2, m3, m4, m5 = (j[k].link.mass for k in (1, 2, 3, 4))
        d2, d3, d4, d5 = (abs(j[k].link.com[1]) for k in (1, 2, 3, 4))
        c2, c23 = math.cos(q2), math.cos(q2 + q3)
        # horizontal distances of the link masses from J2 and from J3
        r3 = [d3 * c23, l3 * c23 + d4, l3 * c23 + d5]
        r2 = [d2 * c2] + [l2 * c2 + x for x in r3]
        masses = [m2, m3, m4, m5]
        inertia = [j[k].link.inertia[0] for k in (1, 2, 3, 4)]
        return cls(a2=G_ACC * (m2 * d2 + (m3 + m4 + m5) * l2), b=G_ACC * (m3 * d3 + (m4 + m5) * l3),
                   w=G_ACC * (m4 * d4 + m5 * d5),
                   i2=sum(i + m * r * r for i, m, r in zip(inertia, masses, r2)),
                   i3=sum(i + m * r * r for i, m, r in zip(inertia[1:], masses[1:], r3)),
                   i5=inertia[3] + m5 * d5 * d5, k5=grasp.k_rot, c5=grasp.c_rot, g5=G_ACC * m5 * d5,
                   l1=l1, l2=l2, l3=l3)

    def array(self) -> np.ndarray:
        return np.array([self.a2, self.b, self.w, self.i2, self.i3, self.i5, self.k5, self.c5, self.g5,
                         self.l1, self.l2, self.l3])


# small 3-vector algebra on tuples for the opening kernel (no allocation inside the loop)


@njit(cache=True)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True)
def _lin(s, a, r, b):
    """s a + r b."""
    return (s * a[0] + r * b[0], s * a[1] + r * b[1], s * a[2] + r * b[2])


@njit(cache=True)
def _rot_z(a, c, s):
    """a turned about the vertical by the angle whose cosine and sine are c, s."""
    return (c * a[0] - s * a[1], s * a[0] + c * a[1], a[2])


@njit(cache=True)
def _rot(v, k, ang):
    """v turned by ``ang`` about the unit axis k (Rodrigues)."""
    c, s = math.cos(ang), math.sin(ang)
    kv = _cross(k, v)
    f = _dot(k, v) * (1.0 - c)
    return (v[0] * c + kv[0] * s + k[0] * f, v[1] * c + kv[1] * s + k[1] * f, v[2] * c + kv[2] * s + k[2] * f)


@njit(cache=True)
def arm_frames(px, py, a, q2, q3, q4, q5, l1, l2, l3, l4):
    """The arm's joint points and axes in {G} (z up from {O}), thesis Eq. (4.3)-(4.5) in space.

    ``a`` = base yaw + q1 (the forearm's heading). Returns P2, P3, P4 (J2, J3 and the DAUJ
    centre), the tip, the J2/J3 axis n2, J4's axis z4, J5's axis p5, the approach axis d and the
    gripper's "up" axis xs (sensor x) -- see the module docstring.
    """
    ca, sa = math.cos(a), math.sin(a)
    c2, s2 = math.cos(q2), math.sin(q2)
    ce, se = math.cos(q2 + q3), math.sin(q2 + q3)
    c4, s4 = math.cos(q4), math.sin(q4)
    c5, s5 = math.cos(q5), math.sin(q5)
    n2 = (sa, -ca, 0.0)
    u = (-sa, ca, 0.0)
    x3 = (ce * ca, ce * sa, se)
    z4 = (-se * ca, -se * sa, ce)
    x4 = _lin(c4, x3, s4, u)
    p5 = _lin(s4, x3, -c4, u)
    d = _lin(c5, x4, s5, z4)
    xs = _lin(-s5, x4, c5, z4)
    p2 = (px, py, l1)
    p3 = (px + l2 * c2 * ca, py + l2 * c2 * sa, l1 + l2 * s2)
    p4 = _lin(1.0, p3, l3, x3)
    tip = _lin(1.0, p4, l4, d)
    return p2, p3, p4, tip, n2, z4, p5, d, xs


@njit(cache=True)
def grasp_rest(base0, x0, rest, side, pitch, l4):
    """The grasp's rest pose (12,): the gripper's pose for the state ``x0`` (as ``grasp_kernel``'s,
    base row ``base0``) moved by ``rest`` = [d_t, d_n, yaw, pitch] (turned by ``pitch`` about J5's
    axis and ``yaw`` about the vertical, both through the DAUJ centre, then moved d_t along the
    leaf and d_n along its normal; zeros: that pose), in the leaf's frame at phi = 0: the knob
    point, then the rest axes of the gripper's x_s, p5 and d."""
    phi, q1, q4, q2, q3, q5 = x0[0], x0[2], x0[4], x0[6], x0[8], x0[10]
    p2, p3, p4, tip, n2, z4, p5, d, xs = arm_frames(base0[0], base0[1], base0[6] + q1, q2, q3, q4, q5, pitch[9],
                                                    pitch[10], pitch[11], l4)
    rd, rx = _rot(d, p5, rest[3]), _rot(xs, p5, rest[3])
    cy, sy = math.cos(rest[2]), math.sin(rest[2])
    rd, rx, ry = _rot_z(rd, cy, sy), _rot_z(rx, cy, sy), _rot_z(p5, cy, sy)
    cp, sp = math.cos(phi), math.sin(phi)
    rk = _lin(1.0, p4, l4, rd)
    rk = (rk[0] + rest[0] * side * cp - rest[1] * side * sp, rk[1] + rest[0] * sp + rest[1] * cp, rk[2])
    c0, s0 = math.cos(side * phi), math.sin(side * phi)
    out = np.empty(12)
    for i, v in enumerate((rk, rx, ry, rd)):
        w = _rot_z(v, c0, -s0)
        out[3 * i], out[3 * i + 1], out[3 * i + 2] = w[0], w[1], w[2]
    return out


@njit(cache=True)
def grasp_kernel(arm, door, grasp, rows, base, qd_log, mode, tff, push, pitch, x0, rest, t, dt, n_sub, n_log,
                 S, qn, tn, noisy, P, TH, THK, iY, iI, iJ, hist, out, J):
    """Integrate the arm, the grasp and the door closed loop; fills ``out`` (n_log, N_OUT) and J
    (n_log, N_J, 5). Every phase of the door task: the pre-opening ones with the base still, the
    opening with the base driving its path.

    arm = [L, l4, m_a, c_a, i_a, m_b, c_b, i_b] (``PlanarArm``: the yaw dynamics); door = [side, r,
    I, F_h, b_h, k_s(, opening sign: the frame stop holds phi against it, default +1)]; grasp =
    [k_t, c_t, k_r, c_r] (k_r, c_r about the gripper's x_s and d axes, ``PitchJoints``' k5, c5
    about J5's); rows (5, 17) ``joint_row``; base (n_log*n_sub+1, 9) per step: J1 x, y, vx, vy,
    ax, ay, yaw, yaw rate, yaw accel; qd_log (n_log, 5) the active joints' q_d (NaN: not
    active); mode (5,); tff (5,) the torque-mode command (motor side) besides the push; push
    the torque-mode joint's push (as ``chain_kernel``'s, ``_push_torque``); pitch
    ``PitchJoints.array``; x0 = [phi, dphi, q1, dq1, q4, dq4, q2, dq2, q3, dq3, q5, dq5, reducer
    torques (5)]; rest (12,) the grasp's rest pose (``grasp_rest``); t (n_log,) the control
    samples' times.
    At every sample the sensors are read and every joint's controller (``control.controller_step``:
    Eq. (3.11)-(3.35) active, (3.7) passive) sets the motor torques held until the next one.
    Returns the final state (as x0).
    """
    L, l4, m_a, c_a, i_a, m_b, c_b, i_b = arm[0], arm[1], arm[2], arm[3], arm[4], arm[5], arm[6], arm[7]
    side, Id, Fh, bh, ks = door[0], door[2], door[3], door[4], door[5]
    osign = door[6] if door.shape[0] > 6 else 1.0
    kt, ct, kr, cr = grasp[0], grasp[1], grasp[2], grasp[3]
    a2, bb, ww, i2, i3, i5, k5, c5, g5 = (pitch[0], pitch[1], pitch[2], pitch[3], pitch[4], pitch[5], pitch[6],
                                          pitch[7], pitch[8])
    l1, l2, l3 = pitch[9], pitch[10], pitch[11]
    j1r, j2r, j3r, j4r, j5r = rows[0], rows[1], rows[2], rows[3], rows[4]
    phi, dphi, q1, dq1, q4, dq4 = x0[0], x0[1], x0[2], x0[3], x0[4], x0[5]
    q2, dq2, q3, dq3, q5, dq5 = x0[6], x0[7], x0[8], x0[9], x0[10], x0[11]
    v_eps = 1e-4
    k_stop, c_stop = 2000.0, 20.0
    zz = (0.0, 0.0, 1.0)
    # the grasp's rest pose, carried by the leaf: stored in the leaf's frame at phi = 0
    rk, rx = (rest[0], rest[1], rest[2]), (rest[3], rest[4], rest[5])
    ry, rd = (rest[6], rest[7], rest[8]), (rest[9], rest[10], rest[11])
    # the torque-mode joint's push (state 0 pushing, 2 released)
    pj = int(push[0])
    measure = int(push[7])
    ps = np.zeros(3)  # the push: torque, state, start reading (``_push_torque``)
    tau_push = 0.0
    load2 = mode[1] != 0  # g_l only on driven joints (module docstring)
    load3 = mode[2] != 0
    tq = np.empty(5)
    kp = (0.0, 0.0, 0.0)
    tip = kp
    ts = x0[12:17].copy()
    qv, dqv = np.empty(5), np.empty(5)
    comp = np.ones(5)
    act = np.zeros(5)
    active1 = mode[0] == 1.0
    active4 = mode[3] == 1.0
    F = (0.0, 0.0, 0.0)
    T = (0.0, 0.0, 0.0)
    M4 = (0.0, 0.0, 0.0)
    Q4, Q5, a1, a4 = 0.0, 0.0, 0.0, 0.0
    stuck1, stuck4 = True, True
    step = 0
    for k in range(n_log):
        qv[0], qv[1], qv[2], qv[3], qv[4] = q1, q2, q3, q4, q5
        dqv[0], dqv[1], dqv[2], dqv[3], dqv[4] = dq1, dq2, dq3, dq4, dq5
        rec = J[k]
        tau_push = _push_torque(push, ps, J, k, t, dt * n_sub)
        for i in range(5):
            tq[i] = tff[i]
        if pj >= 0:
            tq[pj] += tau_push / rows[pj, 0]
        _control_sample(S, t[k], qv, dqv, ts, qn[k], tn[k], noisy, P, TH, THK, iY, iI, iJ, hist, mode,
                        qd_log[k], tq, comp, rec)
        if k == 0 and pj >= 0:
            ps[2] = _push_reading(rec, pj, measure, dt * n_sub)[0]
        for i in range(5):
            lim = rows[i, 10]
            act[i] = min(max(rec[J_CMD, i], -lim), lim)
        tm1, tm4 = act[0], act[3]
        for _sub in range(n_sub):
            b = base[step]
            px, py, vx, vy, ax_, ay_, psi, dpsi, ddpsi = b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7], b[8]
            a = psi + q1
            w = a + q4
            da = dpsi + dq1
            dw = da + dq4
            ca, sa, cw, sw = math.cos(a), math.sin(a), math.cos(w), math.sin(w)
            p2, p3, p4, tip, n2, z4, p5, d, xs = arm_frames(px, py, a, q2, q3, q4, q5, l1, l2, l3, l4)
            # the tip's velocity and the gripper's angular velocity: sum of the joints' twists
            r1 = (tip[0] - px, tip[1] - py, tip[2])
            vt = _lin(1.0, (vx, vy, 0.0), da, _cross(zz, r1))
            vt = _lin(1.0, vt, dq2, _cross(n2, _lin(1.0, tip, -1.0, p2)))
            vt = _lin(1.0, vt, dq3, _cross(n2, _lin(1.0, tip, -1.0, p3)))
            r4 = _lin(1.0, tip, -1.0, p4)
            vt = _lin(1.0, vt, 1.0, _lin(dq4, _cross(z4, r4), dq5, _cross(p5, r4)))
            om = _lin(1.0, _lin(da, zz, dq2 + dq3, n2), 1.0, _lin(dq4, z4, dq5, p5))
            # the grasp's rest pose now (carried by the leaf) and its velocity
            cl, sl = math.cos(side * phi), math.sin(side * phi)
            kp = _rot_z(rk, cl, sl)
            gx, gy, gd = _rot_z(rx, cl, sl), _rot_z(ry, cl, sl), _rot_z(rd, cl, sl)
            vk = _lin(side * dphi, _cross(zz, kp), 0.0, zz)
            # the 6-D spring-damper: force and torque of the knob on the gripper
            F = _lin(-kt, _lin(1.0, tip, -1.0, kp), -ct, _lin(1.0, vt, -1.0, vk))
            th = _lin(0.5, _cross(gx, xs), 0.5, _lin(1.0, _cross(gy, p5), 1.0, _cross(gd, d)))
            orel = (om[0], om[1], om[2] - side * dphi)
            T = _lin(-(kr * _dot(th, xs) + cr * _dot(orel, xs)), xs, -(k5 * _dot(th, p5) + c5 * _dot(orel, p5)), p5)
            T = _lin(1.0, T, -(kr * _dot(th, d) + cr * _dot(orel, d)), d)
            # the wrench's moment about each joint's axis (generalised forces; J1's vertical axis
            # passes through J2, so M2's vertical component is J1's)
            M4 = _lin(1.0, T, 1.0, _cross(r4, F))
            M3 = _lin(1.0, M4, 1.0, _cross(_lin(1.0, p4, -1.0, p3), F))
            M2 = _lin(1.0, M3, 1.0, _cross(_lin(1.0, p3, -1.0, p2), F))
            Q4, Q5 = _dot(z4, M4), _dot(p5, M4)
            Q3, Q2 = _dot(n2, M3), _dot(n2, M2)
            # yaw dynamics of bodies A (links 1-3, about J1) and B (links 4-5, about J4): mass
            # matrix in the relative coordinates q1, q4, coriolis and the base's acceleration
            Maa = m_a * c_a * c_a + i_a + m_b * L * L
            Mww = m_b * c_b * c_b + i_b
            Maw = m_b * L * c_b * math.cos(q4)
            hh = m_b * L * c_b * math.sin(q4)
            ba = (m_a * c_a + m_b * L) * (-sa * ax_ + ca * ay_)
            bw = m_b * c_b * (-sw * ax_ + cw * ay_)
            M11 = Maa + 2 * Maw + Mww + j1r[1]
            M12 = Maw + Mww
            M22 = Mww + j4r[1]
            R1 = M2[2] + hh * (dw * dw - da * da) - ba - bw - (Maa + 2 * Maw + Mww) * ddpsi
            R2 = Q4 - hh * da * da - bw - (Maw + Mww) * ddpsi
            # hard stops
            if q1 < j1r[11]:
                R1 += -k_stop * (q1 - j1r[11]) - c_stop * dq1
            elif q1 > j1r[12]:
                R1 += -k_stop * (q1 - j1r[12]) - c_stop * dq1
            if q4 < j4r[11]:
                R2 += -k_stop * (q4 - j4r[11]) - c_stop * dq4
            elif q4 > j4r[12]:
                R2 += -k_stop * (q4 - j4r[12]) - c_stop * dq4
            # joint friction; g_l(tau_s/gamma) only for driven joints: see the module docstring
            f1, brk1_pos, brk1_neg = _fric(dq1, ts[0] if active1 else 0.0, j1r)
            f4, brk4_pos, brk4_neg = _fric(dq4, ts[3] if active4 else 0.0, j4r)
            m1 = j1r[0] * tm1
            m4 = j4r[0] * tm4
            u1 = m1 - f1
            u4 = m4 - f4
            # Karnopp stick-slip (every joint): a joint at rest sticks while the friction it
            # needs, |h - m|, stays below the breakaway; else it slides with kinetic friction
            stuck1 = abs(dq1) < v_eps
            stuck4 = abs(dq4) < v_eps
            for _it in range(3):
                if stuck1 and stuck4:
                    a1 = -dq1 / dt
                    a4 = -dq4 / dt
                    h1 = M11 * a1 + M12 * a4 - R1
                    h4 = M12 * a1 + M22 * a4 - R2
                elif stuck1:
                    a1 = -dq1 / dt
                    a4 = (R2 + u4 - M12 * a1) / M22
                    h1 = M11 * a1 + M12 * a4 - R1
                    h4 = u4
                elif stuck4:
                    a4 = -dq4 / dt
                    a1 = (R1 + u1 - M12 * a4) / M11
                    h4 = M12 * a1 + M22 * a4 - R2
                    h1 = u1
                else:
                    det = M11 * M22 - M12 * M12
                    a1 = (M22 * (R1 + u1) - M12 * (R2 + u4)) / det
                    a4 = (M11 * (R2 + u4) - M12 * (R1 + u1)) / det
                    h1, h4 = u1, u4
                changed = False
                brk1 = brk1_pos if h1 - m1 > 0 else brk1_neg
                brk4 = brk4_pos if h4 - m4 > 0 else brk4_neg
                if stuck1 and abs(h1 - m1) > brk1:
                    stuck1 = False
                    u1 = m1 + (brk1 if h1 - m1 > 0 else -brk1)
                    changed = True
                if stuck4 and abs(h4 - m4) > brk4:
                    stuck4 = False
                    u4 = m4 + (brk4 if h4 - m4 > 0 else -brk4)
                    changed = True
                if not changed:
                    break
            if stuck1:
                u1 = h1
            if stuck4:
                u4 = h4
            # door (its own Karnopp): the grasp's reaction on the leaf about the hinge, sense of phi
            tau_k = -side * (kp[0] * F[1] - kp[1] * F[0] + T[2])
            tau_d = tau_k - bh * dphi - ks * phi
            if phi * osign < 0.0:  # the frame stop
                tau_d += -k_stop * 10.0 * phi - c_stop * 5.0 * dphi
            if abs(dphi) < v_eps and abs(tau_d + Id * dphi / dt) <= Fh:
                ddphi = -dphi / dt
            else:
                sd = dphi if abs(dphi) >= v_eps else tau_d
                ddphi = (tau_d - (Fh if sd > 0 else -Fh)) / Id
            # reducer torques on the links (sensor), the rotor inertia is on the motor side
            ts[0] = u1 - j1r[1] * a1
            ts[3] = u4 - j4r[1] * a4
            # J2/J3 under gravity and the grasp, J5 under the gripper's weight and the grasp
            c23 = math.cos(q2 + q3)
            g3 = bb * c23 + ww
            g2 = a2 * math.cos(q2) + g3
            grip = -g5 * _dot(p5, _cross(d, zz))
            q2n, dq2n, ts[1], _ = joint_step(q2, dq2, act[1], Q2 - g2, i2, j2r, ts[1] if load2 else 0.0, dt,
                                             v_eps)
            q3n, dq3n, ts[2], _ = joint_step(q3, dq3, act[2], Q3 - g3, i3, j3r, ts[2] if load3 else 0.0, dt,
                                             v_eps)
            q5, dq5, ts[4], _ = joint_step(q5, dq5, act[4], Q5 + grip, i5, j5r, 0.0, dt, v_eps)
            q2, dq2, q3, dq3 = q2n, dq2n, q3n, dq3n
            # semi-implicit Euler; a sliding joint (or the door) whose velocity reverses within
            # a step stops there (Karnopp: it is checked for sticking next step)
            o1, o4, od = dq1, dq4, dphi
            dq1 += a1 * dt
            dq4 += a4 * dt
            dphi += ddphi * dt
            if stuck1 or o1 * dq1 < 0.0:
                dq1 = 0.0
            if stuck4 or o4 * dq4 < 0.0:
                dq4 = 0.0
            if od * dphi < 0.0 or (abs(od) < v_eps and ddphi == -od / dt):
                dphi = 0.0
            q1 += dq1 * dt
            q4 += dq4 * dt
            phi += dphi * dt
            step += 1
        o = out[k]
        o[0], o[1], o[2], o[3], o[4], o[5] = phi, dphi, q1, dq1, q4, dq4
        o[6], o[7], o[8], o[9] = ts[0], ts[3], tm1, tm4
        o[10], o[11], o[12], o[13] = F[0], F[1], T[2], Q4
        o[14], o[15] = a1, a4
        o[16] = 1.0 if stuck1 else 0.0
        o[17] = 1.0 if stuck4 else 0.0
        o[18], o[19] = Q5, F[2]
        # the wrist sensor (module docstring): the wrench at the DAUJ centre in the gripper's frame
        o[20], o[21], o[22] = _dot(F, xs), _dot(F, p5), _dot(F, d)
        o[23], o[24], o[25] = _dot(M4, xs), _dot(M4, p5), _dot(M4, d)
        o[O_PUSH] = tau_push
        o[O_DEFL], o[O_DEFL + 1], o[O_DEFL + 2] = tip[0] - kp[0], tip[1] - kp[1], tip[2] - kp[2]
    end = np.empty(17)
    end[:12] = np.array([phi, dphi, q1, dq1, q4, dq4, q2, dq2, q3, dq3, q5, dq5])
    end[12:] = ts
    return end
