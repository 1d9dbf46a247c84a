"""The door-task scenario: the whole of thesis sec. 4.5 in simulation (SPEC §4.5, §5).

Phases (all on one 'rate_hz' time base, ``meta["phases"]`` gives each span):

1. ``estimation`` -- base still, grasp closed, J2 in torque mode, J1, J3, J4, J5 passive; the
   door opens ``estimation_angle_deg`` (default 12) over ``estimation_time`` (3 s) after 0.1 s
   at rest. Closed chain of ``door_plant``: J2's torque follows from the chain's virtual work.
2. ``switch`` -- J2/J3 active, driven back to the *estimated* theta2d, theta3d (Eq. 4.9) while
   J1, J4, J5 stay passive (2 s). With the base still the chain runs backwards: the door
   returns to the angle the start pose holds with J2/J3 locked (``planning.door_state``).
3. ``opening`` -- the tool's own ``mrrtool.door.estimate_door`` on the logged estimation phase,
   then ``mrrtool.planning.plan_path``; the base drives the path (velocity-controlled
   differential drive, kinematic) and the door is pulled open through the passive J1, J4
   (multi-mode) or, with ``all_active``, through J1, J4 position-controlled along the plan's
   nominal q1, q4 (the conventional comparison, thesis Fig. 4.3). ``settle`` s at rest close it.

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
(0.1 m/s, 0.15 rad/s, 0.02 m/s^2; ``run_door_task`` says why). J2's torque in phase 1 is what
the prescribed opening needs (inverse dynamics), so "J2 torque" is logged, not chosen.

Truth: series ``door_angle``, ``base_true_x/y/yaw`` (in the true door frame {G});
scalars ``radius``, ``knob_height`` (above {O}), ``hinge`` = hinge position in {B} at the start
(comparable with the estimate's ``hinge_in_base_m``), ``hinge_side``, ``base_start`` (true pose
in {G}), ``estimate`` (what the robot used), ``success`` and the run's figures (``summary``).

Sensors (``noise="realistic"``): encoder quantisation 2 pi/(4 lines gamma) at the link plus
white angle noise of 2e-5 rad (~5 counts; ours: torsional micro-motion of reducer and grasp,
edge jitter). Without it the only angle error is quantisation, which repeats while a joint is
slow (and per-module sampling jitter is velocity-dependent); both make i.i.d. confidence
intervals of the door estimate too narrow at the 10-micrometre level. Velocity
by differencing + the drive's low-pass, torque sensor noise/bias from ``robot.sensors``, wrist
force sensor noise 0.2 N / 0.02 N m (ours), odometry noise 1 mm / 0.001 rad (ours). The
summary's peak forces and torques are taken from the sensor model before noise.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from ..door import DoorEstimate, estimate_door
from ..errors import BadInput, UsageError
from ..log import MODE_ACTIVE, MODE_PASSIVE, MODE_TORQUE, JointLog
from ..planning import BasePath, DoorGeometry, door_state, plan_path
from ..robot import RobotModel, load_robot
from . import door_plant as dp

WRENCH_NOISE = (0.2, 0.02)  # N, N m (ours)
ODOM_NOISE = (0.001, 0.001)  # m, rad (ours)
ANGLE_NOISE = 2e-5  # rad rms per joint and sample, ~5 counts (ours, see the module docstring)
# success: door opened to at least target - this (a 10 cm base error at ~1 m from the hinge moves the
# final angle by ~5 deg), every joint inside its limits, grasp deflection below 2 cm
DOOR_TOLERANCE_DEG = 5.0


@dataclass(frozen=True, eq=False)
class DoorTaskRun:
    """One simulated door task: the log plus what the robot used and the run's figures."""

    log: JointLog
    estimate: DoorEstimate
    path: BasePath
    summary: dict = field(default_factory=dict)


def _minjerk(u):
    u = np.clip(u, 0.0, 1.0)
    return u ** 3 * (10 - 15 * u + 6 * u * u), 30 * u ** 2 * (1 - u) ** 2, 60 * u * (1 - 3 * u + 2 * u * u)


def _robot(robot) -> RobotModel:
    model = robot if isinstance(robot, RobotModel) else load_robot(robot, default="mobile-mrr")
    if model.n_joints < 5:
        raise BadInput(f"door task: robot {model.name} has {model.n_joints} joints; the door robot needs J1..J5")
    return model


def nominal_start(robot: RobotModel, door: dp.DoorModel, standoff: float = 0.01) -> np.ndarray:
    """Base pose in {G} facing the door squarely, J1 on the knob's normal at L + l4 + standoff.

    L from the true knob height (Eq. 4.9). The standoff (1 cm, at most half the arm's stretch
    beyond L) leaves the door slightly ajar after the switch (a closer base would have to push
    the door into its frame).
    """
    l1, l2, l3, l4 = robot.arm.link_lengths
    t2 = math.asin((door.knob_height - l1) / l2)
    L = l2 * math.cos(t2) + l3
    stretch = math.sqrt(max((l2 + l3) ** 2 - (door.knob_height - l1) ** 2, 0.0)) - L
    standoff = min(standoff, 0.5 * stretch)
    j1 = np.array([door.side * door.radius, l4 + L + standoff])
    yaw = -math.pi / 2
    mx, my = robot.arm.mount[:2]
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([j1[0] - (c * mx - s * my), j1[1] - (s * mx + c * my), yaw])


def hinge_in_base(pose) -> np.ndarray:
    """The hinge (origin of {G}) in {B} for a base pose (x, y, yaw) in {G}."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * (-x) + s * (-y), -s * (-x) + c * (-y)])


def pose_from_hinge(hinge) -> np.ndarray:
    """Base pose in {G} from the hinge pose in {B}: (x, y) m and the closed leaf's direction (deg)."""
    hx, hy, yaw_deg = (float(v) for v in hinge)
    yaw_g = math.radians(yaw_deg)  # x_G in {B}
    yaw = -yaw_g
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([-(c * hx - s * hy), -(s * hx + c * hy), yaw])


def _se2(pose):
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, x], [s, c, y], [0, 0, 1.0]])


def _apply(T, xy_yaw):
    p = np.asarray(xy_yaw, dtype=float)
    xy = (T[:2, :2] @ p[:, :2].T).T + T[:2, 2]
    return np.column_stack([xy, p[:, 2] + math.atan2(T[1, 0], T[0, 0])])


def true_base_path(path: BasePath, belief_start, true_start, base_error: float, sign: float):
    """True base poses (M, 3) on the plan's time base: the believed path offset sideways by the
    unseen tracking error, then mapped by T = P_true P_belief^-1 (heading offset, estimate error)."""
    x, y, yaw, v = path.x, path.y, np.unwrap(path.yaw), path.v
    t = path.t
    ds = np.concatenate([[0.0], np.diff(t) * 0.5 * (v[1:] + v[:-1])])  # signed along x_B
    sabs = np.cumsum(np.abs(ds))
    total = max(sabs[-1], 1e-9)
    u = sabs / total
    e = sign * base_error * 0.5 * (1 - np.cos(np.pi * u))
    de_ds_abs = sign * base_error * 0.5 * np.pi * np.sin(np.pi * u) / total
    de = de_ds_abs * np.sign(np.where(np.abs(v) > 1e-9, v, np.sign(np.median(v)) or 1.0))
    dyaw = np.gradient(yaw)
    dsig = np.gradient(np.cumsum(ds))
    kappa = np.where(np.abs(dsig) > 1e-9, dyaw / np.where(np.abs(dsig) > 1e-9, dsig, 1.0), 0.0)
    kappa = np.clip(kappa, -5.0, 5.0)
    nx, ny = -np.sin(yaw), np.cos(yaw)
    # heading along the offset path's tangent; faded out where the base (nearly) stops, so a
    # reversal does not ask for an instantaneous turn (the turn happens while it slows down)
    fade = v * v / (v * v + 0.01 ** 2)
    off = np.column_stack([x + e * nx, y + e * ny, yaw + fade * np.arctan2(de, 1 - kappa * e)])
    T = _se2(true_start) @ np.linalg.inv(_se2(belief_start))
    return _apply(T, off)


def _base_kinematics(t_fine, t_path, poses, mount):
    """J1 position/velocity/acceleration and yaw/rate/accel (rows, 9) at t_fine from poses."""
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


def _sensors(rng, robot, q, tau_s, dt, noisy: bool):
    """Encoder quantisation + differenced, low-passed velocity; torque-sensor noise + bias."""
    if not noisy:
        dq = np.gradient(q, dt, axis=0)
        return q.copy(), dq, tau_s.copy()
    res = np.array([2 * np.pi / (4 * robot.sensors.encoder_lines * j.gear_ratio) for j in robot.joints[:5]])
    offs = rng.uniform(0, 1, size=5) * res
    # white link-angle noise of a few counts (ours), then the encoder's quantisation
    qm = np.round((q + rng.normal(0.0, ANGLE_NOISE, size=q.shape) + offs) / res) * res - offs
    raw = np.vstack([np.zeros((1, 5)), np.diff(qm, axis=0) / dt])
    alpha = 1.0 - math.exp(-2 * math.pi * robot.sensors.velocity_filter_hz * dt)
    dqm = np.empty_like(raw)
    acc = raw[0].copy()
    for k in range(len(raw)):
        acc = acc + alpha * (raw[k] - acc)
        dqm[k] = acc
    tsm = tau_s + robot.sensors.torque_bias + rng.normal(0.0, robot.sensors.torque_noise, size=tau_s.shape)
    return qm, dqm, tsm


def _check_start(start, model: RobotModel, door: dp.DoorModel) -> None:
    """The grasp chain needs |J4 - J1| (J4 = knob + l4 n, door closed) between the locked-arm
    length L (Eq. 4.9; else J2/J3 could not reach theta2d without pushing the door into its
    frame) and the stretched arm's horizontal reach at the knob's height."""
    l1, l2, l3, l4 = model.arm.link_lengths
    if abs(door.knob_height - l1) > l2 + l3:
        raise BadInput(f"door task: knob {door.knob_height} m above the arm base is out of reach (l1={l1}, l2+l3={l2 + l3})")
    t2 = math.asin(max(-1.0, min(1.0, (door.knob_height - l1) / l2)))
    lo = l2 * math.cos(t2) + l3
    hi = math.sqrt((l2 + l3) ** 2 - (door.knob_height - l1) ** 2)
    j4 = door.knob(0.0) + l4 * door.normal(0.0)
    d = float(np.hypot(*(j4 - dp._j1(start, model.arm.mount))))
    if not lo <= d <= hi:
        raise BadInput(
            f"door task: base start pose {np.round(start, 3).tolist()} puts J1 {d:.3f} m from the grasped "
            f"wrist (J4); the task needs {lo:.3f}..{hi:.3f} m (J2/J3 at theta2d reach {lo:.3f} m, the "
            f"stretched arm {hi:.3f} m): move --hinge by {(lo - d if d < lo else hi - d) * 100:+.1f} cm "
            "along the door's normal"
        )


def run_door_task(
    robot="mobile-mrr",
    radius: float = 0.84,
    knob_height: float = 0.40,
    hinge=None,
    hinge_side: str = "right",
    leaf_inertia: float = 4.0,
    hinge_friction: float = 10.0,
    spring: float = 0.0,
    open_angle_deg: float = 90.0,
    base_error: float = 0.0,
    heading_offset_deg: float = 0.0,
    all_active: bool = False,
    noise: str = "realistic",
    seed: int = 0,
    rate_hz: float = 250.0,
    estimation_angle_deg: float = 12.0,
    estimation_time: float = 3.0,
    method: str = "geometric",
    settle: float = 1.0,
    dt: float = 1e-3,
    grasp: dp.GraspModel = dp.GraspModel(),
    gains: dp.ActiveGains = dp.ActiveGains(),
    base_speed: float = 0.1,
    base_yaw_rate: float = 0.15,
    base_accel: float = 0.02,
) -> DoorTaskRun:
    """Simulate the door task end to end; see the module docstring.

    Parameters
    ----------
    robot : built-in name or RobotModel (J1..J5 of the door robot).
    radius, knob_height : the door, m (knob height above {O}; + mount height above the floor).
    hinge : (x, y, yaw_deg): the hinge position in the base frame {B} at the start and the
        direction of the closed leaf (x_G) in {B}; default: base square to the door with J1 on
        the knob's normal (``nominal_start``).
    hinge_side : "right" or "left" as seen by the robot facing the door.
    leaf_inertia (kg m^2), hinge_friction (the clamp, N m), spring (N m/rad): the door.
    open_angle_deg : target angle of the plan. base_error (m), heading_offset_deg: base errors.
    all_active : J1, J4 position-controlled along the plan (conventional comparison).
    noise : "none" | "realistic". seed : random generator seed.
    rate_hz : log rate; the physics runs at ``dt`` (s).
    base_speed, base_yaw_rate : the base's limits while opening (m/s, rad/s; ours, capped by the
        robot's): the passive joints' viscous friction (gamma B, 10 N m s/rad at the DAUJ) adds
        to their threshold in proportion to how fast the base makes them turn, so the door is
        opened slowly, as in the thesis (its wrist torque stayed within 0.3 N m of the threshold).
    base_accel : the plan's acceleration limit, m/s^2 (ours). The plan's yaw acceleration is
        curvature x this; near a cusp (the base stops and reverses while turning) 0.3 m/s^2 gives
        ~4 rad/s^2 (0.02: ~0.25), whose inertial torque on the arm (~2 kg m^2 about J1) alone
        reaches J1's passive threshold and kicks the wrist.
    """
    if noise not in ("none", "realistic"):
        raise UsageError(f"--noise {noise!r}: expected none or realistic")
    if hinge_side not in ("right", "left"):
        raise UsageError(f"--hinge-side {hinge_side!r}: expected right or left")
    for name, val in (("radius", radius), ("leaf-inertia", leaf_inertia), ("rate", rate_hz)):
        if not val > 0:
            raise UsageError(f"--{name} must be > 0, got {val}")
    if hinge_friction < 0 or spring < 0 or base_error < 0:
        raise UsageError("--hinge-friction, --spring and --base-error must be >= 0")
    if not 0 < estimation_angle_deg < open_angle_deg:
        raise UsageError(f"estimation angle {estimation_angle_deg} deg must be > 0 and below the target "
                         f"{open_angle_deg} deg")
    model = _robot(robot)
    rng = np.random.default_rng(seed)
    noisy = noise == "realistic"
    side = 1 if hinge_side == "right" else -1
    door = dp.DoorModel(radius=radius, knob_height=knob_height, side=side, leaf_inertia=leaf_inertia,
                        hinge_friction=hinge_friction, spring=spring)
    l1, l2, _, _ = model.arm.link_lengths
    if abs(knob_height - l1) > l2:  # theta2d of Eq. (4.9) must exist (nominal_start, truth)
        raise BadInput(f"door task: knob {knob_height} m above the arm base is out of reach: Eq. (4.9) "
                       f"needs |knob height - l1| <= l2 (l1={l1}, l2={l2}); try --knob-height between "
                       f"{l1 - l2:.2f} and {l1 + l2:.2f} m")
    start = nominal_start(model, door) if hinge is None else pose_from_hinge(hinge)
    _check_start(start, model, door)
    j = model.joints[:5]
    rows = [dp.joint_row(jj) for jj in j]
    gam = np.array([r[0] for r in rows])
    i_r = np.array([r[1] for r in rows])
    dt_log = 1.0 / rate_hz
    ll = model.arm.link_lengths

    # ---------------------------------------------------------------- pre-opening
    phi_e = math.radians(estimation_angle_deg)
    # the chain at three grasp loads; q(phi, pull) quadratic in the pull, then Newton-refined
    f_ref = max(20.0, 1.5 * (hinge_friction + spring * phi_e + leaf_inertia * 6 * phi_e / estimation_time ** 2)
                / radius)
    chain0, chain_p, chain_m = (
        dp.closed_chain(start, model, door, phi_e * 1.15, pull=(lambda p, f=f: f), k_trans=grasp.k_trans, n_grid=61,
                        limits_upto=phi_e)
        for f in (0.0, f_ref, -f_ref))
    t_pre, t_hold = 0.1, 0.05  # short: a still encoder repeats its quantisation error
    t_est_end = t_pre + estimation_time + t_hold
    t_switch = 2.0
    n_pre = int(round((t_est_end + t_switch) / dt_log))
    t_a = np.arange(n_pre) * dt_log
    u1 = (t_a - t_pre) / estimation_time
    s1, ds1, dds1 = _minjerk(u1)
    in_est = t_a <= t_est_end
    # switch: J2 to the estimate's theta2d -- known only after the estimate, so estimate first
    phi = np.where(in_est, phi_e * s1, phi_e)
    dphi = np.where(in_est, phi_e * ds1 / estimation_time, 0.0)
    ddphi = np.where(in_est, phi_e * dds1 / estimation_time ** 2, 0.0)

    def chain_samples(phi, dphi, ddphi):
        tau_door = door.resisting_torque(phi, dphi, ddphi)
        pull = tau_door / door.radius
        q0, dq0, ddq0 = chain0(phi), chain0(phi, 1), chain0(phi, 2)
        qp, qm_ = chain_p(phi), chain_m(phi)
        f = pull[:, None] / f_ref
        q = q0 + f * (qp - qm_) / 2 + f * f * (qp - 2 * q0 + qm_) / 2
        q = dp.refine_chain(q, phi, pull, start, model, door, grasp.k_trans)
        dq = dq0 * dphi[:, None]
        ddq = ddq0 * dphi[:, None] ** 2 + dq0 * ddphi[:, None]
        return q, dq, ddq, dq0, tau_door, pull

    q_e, dq_e, ddq_e, dq0_e, taud_e, pull_e = chain_samples(phi[in_est], dphi[in_est], ddphi[in_est])
    grav_e = dp.gravity_loads(q_e, model)
    modes_e = np.tile([MODE_PASSIVE, MODE_TORQUE, MODE_PASSIVE, MODE_PASSIVE, MODE_PASSIVE], (len(q_e), 1))
    pre_log = _pre_log(t_a[in_est], q_e, dq_e, ddq_e, dq0_e, taud_e, pull_e, grav_e, modes_e,
                       driven=(1,), rows=rows, gam=gam, i_r=i_r)
    # what the robot sees: the estimation phase through its sensors, estimated with the tool
    qm, _, _ = _sensors(np.random.default_rng(seed + 7919), model, q_e, pre_log["tau_s"], dt_log, noisy)
    est_log = JointLog(t=t_a[in_est], joint_names=model.joint_names[:5], q=qm)
    est = estimate_door(est_log, model, method=method, window=(0.0, t_est_end))

    # switch: back along the chain to q2 = estimated theta2d
    phi_t = chain0.phi_where_q2(est.theta2d)
    if phi_t is None:
        raise BadInput(
            f"door task: from base pose {np.round(start, 3).tolist()} J2 cannot reach theta2d = "
            f"{math.degrees(est.theta2d):.1f} deg on the grasp chain (base too close to the door)"
        )
    in_sw = ~in_est
    u2 = (t_a[in_sw] - t_est_end) / t_switch
    s2, ds2, dds2 = _minjerk(u2)
    phi_sw = phi_e + (phi_t - phi_e) * s2
    dphi_sw = (phi_t - phi_e) * ds2 / t_switch
    ddphi_sw = (phi_t - phi_e) * dds2 / t_switch ** 2
    q_s, dq_s, ddq_s, dq0_s, taud_s, pull_s = chain_samples(phi_sw, dphi_sw, ddphi_sw)
    grav_s = dp.gravity_loads(q_s, model)
    modes_s = np.tile([MODE_PASSIVE, MODE_ACTIVE, MODE_ACTIVE, MODE_PASSIVE, MODE_PASSIVE], (len(q_s), 1))
    sw_log = _pre_log(t_a[in_sw], q_s, dq_s, ddq_s, dq0_s, taud_s, pull_s, grav_s, modes_s,
                      driven=(1, 2), rows=rows, gam=gam, i_r=i_r)
    q_end = q_s[-1]
    phi0 = float(phi_sw[-1])
    lim = np.array([jj.torque_limit for jj in j])
    for name, part in (("estimation", pre_log), ("switch", sw_log)):
        over = np.abs(part["tau_cmd"]) > lim
        if over.any():
            k, i = np.argwhere(over)[0]
            raise BadInput(
                f"door task: the {name} phase needs {j[i].name} motor torque {part['tau_cmd'][k, i]:.2f} N m, "
                f"beyond its limit {lim[i]:g} N m; open slower (estimation time) or reduce the hinge friction"
            )

    # ---------------------------------------------------------------- plan
    dpsi = math.radians(heading_offset_deg)
    c, s = math.cos(-dpsi), math.sin(-dpsi)
    bp = est.base_pose
    belief_start = np.array([c * bp[0] - s * bp[1], s * bp[0] + c * bp[1], bp[2] - dpsi])
    slow = dataclasses.replace(model, base=dataclasses.replace(
        model.base, max_speed=min(base_speed, model.base.max_speed),
        max_yaw_rate=min(base_yaw_rate, model.base.max_yaw_rate)))
    # the door angle at the start of the opening, as the robot derives it from its arm after the
    # switch (J2/J3 locked, wrist along the leaf normal: ``planning.door_state``); the door did
    # not stay at the estimation's last angle (see door_plant: the chain ran backwards)
    geom = DoorGeometry.from_estimate(est, model)
    phi_now = float(door_state(belief_start, geom)["phi"])
    if not np.isfinite(phi_now):
        raise BadInput(f"door task: the base start pose {np.round(start, 3).tolist()} cannot hold the knob "
                       "with J2/J3 at theta2d/theta3d")
    est_now = dataclasses.replace(est, door_angle_end=phi_now)
    path = plan_path(est_now, slow, open_angle_deg=open_angle_deg, start_pose=tuple(belief_start),
                     accel_limit=base_accel, mc_errors=(), seed=seed)
    sign = float(rng.choice([-1.0, 1.0]))
    true_poses = true_base_path(path, belief_start, start, base_error, sign)

    # ---------------------------------------------------------------- opening (planar kernel)
    t_open0 = t_a[-1] + dt_log
    T_open = float(path.t[-1]) + settle
    n_log = int(round(T_open / dt_log))
    n_sub = max(1, int(round(dt_log / dt)))
    h = dt_log / n_sub
    t_fine = np.arange(n_log * n_sub + 1) * h
    base = _base_kinematics(t_fine, path.t - path.t[0], true_poses, model.arm.mount[:2])
    arm = dp.PlanarArm.from_robot(model, float(q_end[1]), float(q_end[2]))
    # initial planar state from the end of the switch; the grasp's rest pose = that pose
    yaw0 = base[0, 6]
    a0 = yaw0 + q_end[0]
    w0 = a0 + q_end[3]
    tip0 = base[0, :2] + arm.forearm * np.array([math.cos(a0), math.sin(a0)]) + arm.wrist * np.array(
        [math.cos(w0), math.sin(w0)])
    knob0 = door.knob(phi0)
    lx, ly = side * math.cos(phi0), math.sin(phi0)
    nx, ny = -side * math.sin(phi0), math.cos(phi0)
    d = tip0 - knob0
    rest = np.array([d @ [lx, ly], d @ [nx, ny], dp._wrap(w0 - (-math.pi / 2 + side * phi0))])
    omega_b = 2 * math.pi * gains.bandwidth_hz
    M11 = arm.m_a * arm.c_a ** 2 + arm.i_a + arm.m_b * arm.forearm ** 2 + arm.m_b * arm.c_b ** 2 + arm.i_b + rows[0][1]
    M22 = arm.m_b * arm.c_b ** 2 + arm.i_b + rows[3][1]
    act = np.array([1.0 if all_active else 0.0, 1.0 if all_active else 0.0,
                    M11 * omega_b ** 2, 2 * gains.damping * M11 * omega_b,
                    M22 * omega_b ** 2, 2 * gains.damping * M22 * omega_b])
    qdes = np.zeros((len(t_fine), 6))
    if all_active:
        # nominal plan: q1, q4 the plan expects (IK of the nominal knob path), offset so that
        # the controllers start where the arm is (the plan's own start differs by the estimate error)
        tp = path.t - path.t[0]
        for col, key, k0 in ((0, "q1", 0), (3, "q4", 3)):
            qq = np.asarray(getattr(path, key), dtype=float)
            qq = qq - qq[0] + q_end[k0]
            cs = CubicSpline(tp, qq, bc_type="clamped")
            tt = np.clip(t_fine, tp[0], tp[-1])
            qdes[:, col], qdes[:, col + 1], qdes[:, col + 2] = cs(tt), cs(tt, 1), cs(tt, 2)
            qdes[t_fine > tp[-1], col + 1:col + 3] = 0.0
    out = np.zeros((n_log, dp.N_OUT))
    x0 = np.array([phi0, 0.0, q_end[0], 0.0, q_end[3], 0.0])
    dp.opening_kernel(
        np.array([arm.forearm, arm.wrist, arm.m_a, arm.c_a, arm.i_a, arm.m_b, arm.c_b, arm.i_b]),
        np.array([float(side), radius, leaf_inertia, hinge_friction, door.hinge_viscous, spring]),
        np.array([grasp.k_trans, grasp.c_trans, grasp.k_rot, grasp.c_rot]),
        rows[0], rows[3], base, qdes, act, x0, rest, h, n_sub, n_log, out)
    t_o = t_open0 + np.arange(n_log) * dt_log
    op = _opening_log(out, q_end, base[n_sub::n_sub][:n_log], model, gam, all_active,
                      qdes[n_sub::n_sub][:n_log], (est.theta2d, est.theta3d))

    # ---------------------------------------------------------------- assemble
    t = np.concatenate([t_a, t_o])
    q = np.vstack([pre_log["q"], sw_log["q"], op["q"]])
    tau_s = np.vstack([pre_log["tau_s"], sw_log["tau_s"], op["tau_s"]])
    tau_cmd = np.vstack([pre_log["tau_cmd"], sw_log["tau_cmd"], op["tau_cmd"]])
    mode = np.vstack([modes_e, modes_s, op["mode"]]).astype(float)
    q_des = np.vstack([pre_log["q"] * np.nan, sw_log["q"], op["q_des"]])
    wrench = np.vstack([pre_log["wrench"], sw_log["wrench"], op["wrench"]])
    door_angle = np.concatenate([phi[in_est], phi_sw, out[:, dp.O_PHI]])
    belief = np.vstack([np.tile(belief_start, (n_pre, 1)), _interp_poses(path, t_o - t_open0)])
    truth_pose = np.vstack([np.tile(start, (n_pre, 1)), _interp_poses_arr(path.t - path.t[0], true_poses, t_o - t_open0)])
    qm, dqm, tsm = _sensors(rng, model, q, tau_s, dt_log, noisy)
    qm[:len(q_e)] = _sensors(np.random.default_rng(seed + 7919), model, q_e, pre_log["tau_s"], dt_log, noisy)[0]
    wm, bm = wrench.copy(), belief.copy()
    if noisy:
        wm[:, :3] += rng.normal(0, WRENCH_NOISE[0], size=(len(t), 3))
        wm[:, 3:] += rng.normal(0, WRENCH_NOISE[1], size=(len(t), 3))
        bm[:, :2] += rng.normal(0, ODOM_NOISE[0], size=(len(t), 2))
        bm[:, 2] += rng.normal(0, ODOM_NOISE[1], size=len(t))
    q_des_j = np.where(np.isnan(q_des), q, q_des)

    summary = _summary(model, t, q, wrench, door_angle, out, op, t_open0, open_angle_deg, grasp, all_active)
    est_d = {"method": est.method, "radius_m": est.radius, "knob_height_m": est.knob_height,
             "hinge_in_base_m": [float(v) for v in est.hinge_in_base], "theta2d_rad": est.theta2d,
             "base_pose_in_door_frame": [float(v) for v in est.base_pose],
             "ci95": {k: list(v) for k, v in est.ci95.items()}, "arc_deg": est.arc_deg}
    truth = {
        "door_angle": door_angle, "base_true_x": truth_pose[:, 0], "base_true_y": truth_pose[:, 1],
        "base_true_yaw": truth_pose[:, 2],
        "radius": radius, "knob_height": knob_height, "hinge": [float(v) for v in hinge_in_base(start)],
        "hinge_side": hinge_side, "base_start": [float(v) for v in start],
        "theta2d": math.asin((knob_height - ll[0]) / ll[1]),
        "leaf_inertia": leaf_inertia, "hinge_friction": hinge_friction, "spring": spring,
        "base_error": base_error, "base_error_sign": sign, "heading_offset_deg": heading_offset_deg,
        "all_active": bool(all_active), "open_angle_deg": open_angle_deg,
        "passive_threshold_j4": float(min(j[3].passive_threshold)),
        "estimate": est_d, "success": bool(summary["success"]), "summary": summary,
    }
    t_end = float(t[-1])
    meta = {
        "scenario": "door-task", "robot": model.name, "noise": noise, "seed": seed, "rate_hz": rate_hz,
        "phases": {"estimation": [0.0, float(t_est_end)], "switch": [float(t_est_end), float(t_a[-1])],
                   "opening": [float(t_open0), t_end]},
        "wrench_frame": "DAUJ centre; z approach (pull +), x up, y right of approach; tx yaw (J4), ty pitch (J5)",
        "base_frame": "odometry: believed pose in the believed door frame {G}",
        "mode": "all-active" if all_active else "multi-mode",
    }
    log = JointLog(t=t, joint_names=model.joint_names[:5], q=qm, dq=dqm, tau_cmd=tau_cmd, tau_s=tsm,
                   q_des=q_des_j, mode=mode, base=bm, wrench=wm, truth=truth, meta=meta)
    return DoorTaskRun(log=log, estimate=est, path=path, summary=summary)


def simulate_door_task(robot="mobile-mrr", **kwargs) -> JointLog:
    """The door task as a JointLog (``run_door_task(...).log``); same parameters."""
    return run_door_task(robot, **kwargs).log


# ------------------------------------------------------------------------------------------
# phase helpers


def _pre_log(t, q, dq, ddq, dq0, tau_door, pull, grav, modes, driven, rows, gam, i_r):
    """Joint torques and wrist wrench of a closed-chain phase (quasi-static arm, dynamic door).

    Passive joints: tau_link = gamma (F_m sign q' - Fr(q')) (Eq. 3.7 with Eq. 2.22, smooth
    sign); pitch joints also carry a gravity feed-forward. ``driven`` joints share the chain's
    load by virtual work, all on the first of them: J q' = tau_door - sum_passive tau_i q_i'.
    """
    n = len(t)
    tau_link = np.zeros((n, 5))
    tau_m = np.zeros((n, 5))
    for i in range(5):
        if i in driven:
            continue
        r = rows[i]
        fm = np.where(dq[:, i] >= 0, r[8], r[9])
        sg = np.tanh(dq[:, i] / 1e-3)
        tau_m[:, i] = fm * sg
        fr = dp.link_friction(dq[:, i], 0.0, r)  # g_l = 1 when back-driven (door_plant)
        tau_link[:, i] = gam[i] * tau_m[:, i] - fr
    lead = driven[0]
    passive = [i for i in range(5) if i not in driven]
    work = tau_door - np.sum(tau_link[:, passive] * dq0[:, passive], axis=1)
    d2 = dq0[:, lead]
    d2 = np.where(np.abs(d2) > 1e-6, d2, np.sign(d2) * 1e-6 + (d2 == 0) * 1e-6)
    tau_link[:, lead] = work / d2
    tau_s = tau_link - i_r[None, :] * ddq + grav
    for i in driven:
        r = rows[i]
        fr = dp.link_friction(dq[:, i], tau_s[:, i], r)
        tau_m[:, i] = (tau_s[:, i] + i_r[i] * ddq[:, i] - grav[:, i] + fr) / gam[i]
    tau_cmd = tau_m + grav / gam[None, :]
    wrench = np.zeros((n, 6))
    wrench[:, 2] = pull
    wrench[:, 3] = -tau_link[:, 3]
    wrench[:, 4] = -tau_link[:, 4]
    return {"q": q, "tau_s": tau_s, "tau_cmd": tau_cmd, "wrench": wrench, "tau_link": tau_link}


def _opening_log(out, q_end, base, model, gam, all_active, qdes, theta_d):
    n = len(out)
    q = np.tile(q_end, (n, 1))
    q[:, 0] = out[:, dp.O_Q1]
    q[:, 3] = out[:, dp.O_Q4]
    grav = dp.gravity_loads(q, model)
    tau_s = grav.copy()
    tau_s[:, 0] = out[:, dp.O_TS1]
    tau_s[:, 3] = out[:, dp.O_TS4]
    tau_cmd = grav / gam[None, :]
    tau_cmd[:, 0] = out[:, dp.O_TM1]
    tau_cmd[:, 3] = out[:, dp.O_TM4]
    # J5 (passive, at rest, unloaded in the plane): Eq. (3.7) gives 0, only the gravity feed-forward
    m = MODE_ACTIVE if all_active else MODE_PASSIVE
    mode = np.tile([m, MODE_ACTIVE, MODE_ACTIVE, m, MODE_PASSIVE], (n, 1))
    q_des = q.copy()
    q_des[:, 1:3] = theta_d  # what J2/J3 are commanded to (Eq. 4.9 from the estimate)
    if all_active:
        q_des[:, 0] = qdes[:, 0]
        q_des[:, 3] = qdes[:, 3]
    # wrist wrench in the sensor frame
    w = base[:, 6] + q[:, 0] + q[:, 3]
    cw, sw = np.cos(w), np.sin(w)
    Fx, Fy = out[:, dp.O_FX], out[:, dp.O_FY]
    wrench = np.zeros((n, 6))
    wrench[:, 2] = Fx * cw + Fy * sw
    wrench[:, 1] = Fx * sw - Fy * cw
    wrench[:, 3] = out[:, dp.O_TZJ4]
    return {"q": q, "tau_s": tau_s, "tau_cmd": tau_cmd, "mode": mode, "q_des": q_des, "wrench": wrench}


def _interp_poses(path: BasePath, t):
    return _interp_poses_arr(path.t - path.t[0], np.column_stack([path.x, path.y, np.unwrap(path.yaw)]), t)


def _interp_poses_arr(tp, poses, t):
    tt = np.clip(t, tp[0], tp[-1])
    return np.column_stack([np.interp(tt, tp, poses[:, k]) for k in range(3)])


def _summary(model, t, q, wrench, door_angle, out, op, t_open0, open_angle_deg, grasp, all_active):
    lo = np.array([j.position_limits[0] for j in model.joints[:5]])
    hi = np.array([j.position_limits[1] for j in model.joints[:5]])
    margin = np.minimum(q - lo, hi - q)
    per_joint = np.degrees(margin.min(axis=0))
    opening = t >= t_open0
    w = wrench[opening]
    torque = np.hypot(np.hypot(w[:, 3], w[:, 4]), w[:, 5])
    lateral = np.hypot(w[:, 0], w[:, 1])
    force = np.linalg.norm(w[:, :3], axis=1)
    defl = np.hypot(out[:, dp.O_FX], out[:, dp.O_FY]) / grasp.k_trans
    final = math.degrees(float(door_angle[-1]))
    limits_ok = bool(margin.min() >= 0)
    door_ok = final >= open_angle_deg - DOOR_TOLERANCE_DEG
    grasp_ok = bool(defl.max() < 0.02)
    thr = float(min(model.joints[3].passive_threshold))
    return {
        "mode": "all-active" if all_active else "multi-mode",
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
# the comparison table of issue #5 §4

COMPARISON_CASES = (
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


def door_task_comparison(cases=COMPARISON_CASES, **common) -> list[ComparisonRow]:
    """Run the issue #5 §4 cases (defaults + ``common`` overrides) and tabulate them.

    The all-active row is the conventional comparison with the same base error as the
    multi-mode row before it; ``internal_force_ratio`` in the CLI divides their lateral forces.
    """
    rows = []
    for name, kw in cases:
        run = run_door_task(**{**common, **kw})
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
