"""Door-task physics alone (no estimator, no planner): closed chain, grasp, stick-slip kernel."""

import math

import numpy as np
import pytest

from mrrtool.experiments.door_task import hinge_in_base, nominal_start, pose_from_hinge
from mrrtool.kinematics import theta2d_for_height
from mrrtool.planning import DoorGeometry, door_state
from mrrtool.planning.geometry import j4_position, knob_position
from mrrtool.robot import load_robot
from mrrtool.sim import door_plant as dp


@pytest.fixture(scope="module")
def robot():
    return load_robot("mobile-mrr")


@pytest.fixture(scope="module")
def door():
    return dp.DoorModel()


def test_door_conventions_match_planning(robot, door):
    est = type("E", (), {"radius": door.radius, "side": 1, "theta2d": 0.44, "knob_height": door.knob_height})
    geom = DoorGeometry.from_estimate(est, robot)
    phi = np.radians([0.0, 30.0, 90.0])
    np.testing.assert_allclose(door.knob(phi), knob_position(phi, geom), atol=1e-12)
    np.testing.assert_allclose(door.knob(phi) + geom.wrist * door.normal(phi), j4_position(phi, geom), atol=1e-12)


def test_hinge_pose_round_trip(robot, door):
    pose = nominal_start(robot, door)
    hb = hinge_in_base(pose)
    back = pose_from_hinge((hb[0], hb[1], math.degrees(-pose[2])))
    np.testing.assert_allclose(back, pose, atol=1e-12)
    # facing the door squarely (yaw -90 deg): the hinge is ahead and to the right
    assert hb[0] > 0 and hb[1] < 0


def test_closed_chain_holds_the_knob(robot, door):
    """Every sample of q(phi): tip on the knob, approach along -n, z = h (Eq. 4.1-4.5)."""
    pose = nominal_start(robot, door)
    chain = dp.closed_chain(pose, robot, door, math.radians(14), n_grid=31)
    phi = np.radians(np.linspace(0, 14, 57))
    q = dp.refine_chain(chain(phi), phi, np.zeros_like(phi), pose, robot, door, 2e4)
    tip, app = dp.tip_in_door_frame(q, pose, robot)
    np.testing.assert_allclose(tip[:, :2], door.knob(phi), atol=1e-10)
    np.testing.assert_allclose(tip[:, 2], door.knob_height, atol=1e-10)
    np.testing.assert_allclose(app[:, :2], -door.normal(phi), atol=1e-9)
    # the tip in {O} is Eq. (4.3)-(4.5): the knob circle about the hinge has radius r
    assert np.allclose(np.hypot(tip[:, 0], tip[:, 1]), door.radius, atol=1e-10)
    # the joints move as a one-DOF mechanism: J2 rises and J3 folds as the door opens
    assert np.all(np.diff(q[:, 1]) > 0) and np.all(np.diff(q[:, 2]) < 0)


def test_switch_angle_is_the_planar_triangle(robot, door):
    """J2 back at theta2d on the chain <=> J2/J3 locked, q5 = 0 and the door where planning's
    triangle (J2/J3 at theta2d/theta3d: the opening phase is planar) puts it for that base pose."""
    pose = nominal_start(robot, door)
    chain = dp.closed_chain(pose, robot, door, math.radians(12), n_grid=41)
    t2 = theta2d_for_height(door.knob_height, robot)
    phi_t = chain.phi_where_q2(t2)
    q = chain(phi_t)
    assert q[1] + q[2] == pytest.approx(0.0, abs=1e-6)
    assert q[4] == pytest.approx(0.0, abs=1e-6)
    est = type("E", (), {"radius": door.radius, "side": 1, "theta2d": t2, "knob_height": door.knob_height})
    st = door_state(pose, DoorGeometry.from_estimate(est, robot))
    assert phi_t == pytest.approx(float(st["phi"]), abs=1e-5)  # spline-interpolated chain
    assert q[0] == pytest.approx(float(st["q1"]), abs=1e-5)
    assert q[3] == pytest.approx(float(st["q4"]), abs=1e-5)
    # the 1 cm standoff leaves the door ajar by about 0.7 deg
    assert 0.3 < math.degrees(phi_t) < 1.2


def test_closed_chain_grasp_stretch(robot, door):
    """Under a pull the tip trails the knob by F/k along the opening direction."""
    pose = nominal_start(robot, door)
    chain = dp.closed_chain(pose, robot, door, math.radians(4), pull=lambda p: 20.0, n_grid=9)
    phi = chain.phi
    tip, _ = dp.tip_in_door_frame(chain.q, pose, robot)
    d = tip[:, :2] - door.knob(phi)
    np.testing.assert_allclose(np.sum(d * door.normal(phi), axis=1), 20.0 / 2e4, atol=1e-10)


def test_gravity_loads(robot):
    """J2 carries the whole outboard arm, J3 less, J5 the gripper; J1, J4 nothing."""
    q = np.array([[0.3, 0.0, 0.0, 0.2, 0.0]])
    g = dp.gravity_loads(q, robot)[0]
    j = robot.joints
    m5, d5 = j[4].link.mass, abs(j[4].link.com[1])
    assert g[4] == pytest.approx(9.81 * m5 * d5)
    assert g[1] > g[2] > g[4] > 0
    assert g[0] == 0 and g[3] == 0


def _arm(robot):
    t2 = theta2d_for_height(0.40, robot)
    return dp.PlanarArm.from_robot(robot, t2, -t2)


def _kernel_run(robot, base_rows, n_log, n_sub=4, dt=1e-3, hinge_friction=1e6, active=False, pitch0=0.0):
    """The opening kernel with J2/J3 active at theta2d/theta3d and J1/J4 passive (or ``active``:
    holding q = 0 under the distributed law), noise-free sensors, the default gains."""
    from mrrtool.control import Gains, controller_arrays, new_state

    arm = _arm(robot)
    t2 = theta2d_for_height(0.40, robot)
    rows = np.array([dp.joint_row(j) for j in robot.joints])
    out = np.zeros((n_log, dp.N_OUT))
    J = np.zeros((n_log, dp.N_J, 5))
    mode = np.array([1 if active else 0, 1, 1, 1 if active else 0, 0], dtype=float)  # as door_task's: compiled once
    qd = np.full((n_log, 5), np.nan)
    qd[:, 1], qd[:, 2] = t2, -t2
    if active:
        qd[:, 0], qd[:, 3] = 0.0, 0.0
    x0 = np.zeros(12)
    x0[6], x0[8] = t2, -t2
    ts0 = dp.gravity_loads(np.array([[0.0, t2, -t2, 0.0, 0.0]]), robot)[0]
    S = dp.sensor_state(robot, np.zeros(5), n_sub * dt)
    pitch = dp.PitchJoints.from_robot(robot, t2, -t2, dp.GraspModel())
    arm_row = np.array([arm.forearm, arm.wrist, arm.m_a, arm.c_a, arm.i_a, arm.m_b, arm.c_b, arm.i_b])
    door = np.array([1.0, 0.84, 4.0, hinge_friction, 0.2, 0.0])
    state = np.concatenate([x0, ts0])
    rest = dp.grasp_rest(base_rows[0], x0, np.array([0, 0, 0, pitch0]), door[0], pitch.array(), arm_row[1])
    no_push = np.zeros(9)
    no_push[0] = -1.0  # no torque-mode push
    dp.grasp_kernel(arm_row, door, np.array([2e4, 250.0, 50.0, 3.0]), rows, base_rows, qd, mode, np.zeros(5), no_push,
                    pitch.array(), state, rest, np.arange(n_log) * n_sub * dt, dt, n_sub, n_log, S,
                    np.zeros((n_log, 5)), np.zeros((n_log, 5)), False,
                    *controller_arrays(robot, Gains(load_term=True)), *new_state(5), out, J)
    return arm, out, J


def _base_about_j1(robot, arm, t, yaw_rate):
    """Base rows turning about the J1 axis, with J1 placed so the knob is at rest (q = 0)."""
    yaw0 = -math.pi / 2
    j1 = np.array([0.84, arm.forearm + arm.wrist])
    yaw = yaw0 + yaw_rate * t
    rows = np.zeros((len(t), 9))
    rows[:, 0], rows[:, 1] = j1
    rows[:, 6], rows[:, 7] = yaw, yaw_rate
    return rows


def test_kernel_at_rest_stays_at_rest(robot):
    t = np.arange(2001) * 2.5e-4
    arm = _arm(robot)
    _, out, J = _kernel_run(robot, _base_about_j1(robot, arm, t, 0.0), 500)
    assert np.all(out[:, [dp.O_DQ1, dp.O_DQ4, dp.O_DPHI]] == 0.0)
    assert np.abs(out[:, [dp.O_FX, dp.O_FY]]).max() < 1e-9
    # J2/J3 hold theta2d/theta3d against gravity under the distributed law, J5 stays where the grasp holds it
    assert np.abs(J[:, dp.J_Q, 1:3] - J[0, dp.J_Q, 1:3]).max() < 1e-6
    assert np.all(J[:, dp.J_Q, 4] == 0.0)


def test_kernel_passive_breakaway_at_threshold(robot):
    """The base turns about J1 with the door locked: the passive joints stick, then slip when the
    torque passes Joint.passive_threshold (Eq. 3.7 with Eq. 2.22, Karnopp)."""
    t = np.arange(4 * 3000 + 1) * 2.5e-4
    arm = _arm(robot)
    _, out, _ = _kernel_run(robot, _base_about_j1(robot, arm, t, 0.05), 3000)
    thr1 = robot.joints[0].passive_threshold
    thr4 = robot.joints[3].passive_threshold
    # J1 turned with the base at first, then slipped (the base turns, the arm must stay)
    moving1 = np.abs(out[:, dp.O_DQ1]) > 1e-3
    assert moving1.any()
    k = int(np.argmax(moving1))
    # as J1 breaks away (turning negative: its 5.76 N m side) it carries its breakaway torque
    held = np.abs(out[k:k + 5, dp.O_TS1])
    assert np.all((held >= thr1[1] - 0.05) & (held <= thr1[1] + 1.0))
    # meanwhile J4 (threshold 2.02 N m) is loaded below its threshold and stays stuck
    assert np.all(out[k:k + 5, dp.O_STUCK4] == 1.0)
    assert np.all(np.abs(out[k:k + 5, dp.O_TS4]) < min(thr4))
    # the wrist torque never goes far beyond J4's threshold while it can slip
    assert np.abs(out[:, dp.O_TZJ4]).max() <= max(thr4) + 0.6


def test_kernel_active_joint_is_stiff(robot):
    """Active J1, J4 (the distributed law) holding q = 0 against the same motion: far larger internal
    forces, the motor torques within their limits."""
    t = np.arange(4 * 3000 + 1) * 2.5e-4
    arm = _arm(robot)
    _, out_a, J = _kernel_run(robot, _base_about_j1(robot, arm, t, 0.05), 3000, active=True)
    _, out_p, _ = _kernel_run(robot, _base_about_j1(robot, arm, t, 0.05), 3000)
    force = lambda o: np.hypot(o[:, dp.O_FX], o[:, dp.O_FY]).max()
    assert np.isfinite(out_a).all()
    assert np.abs(out_a[:, dp.O_TZJ4]).max() > 5 * np.abs(out_p[:, dp.O_TZJ4]).max()
    assert force(out_a) > 10 * force(out_p)
    # the applied motor torques never exceed the limits (the commands may)
    assert np.abs(out_a[:, dp.O_TM1]).max() <= robot.joints[0].torque_limit + 1e-12
    assert np.abs(out_a[:, dp.O_TM4]).max() <= robot.joints[3].torque_limit + 1e-12


def test_kernel_dauj_pitch_is_passive_not_locked(robot):
    """J5 runs Eq. (3.7) with J4 (the DAUJ as one unit): a grasp pitched 0.1 rad from the gripper
    (5 N m through the grasp's 50 N m/rad, beyond J5's 2.02 N m threshold) turns it until the
    grasp's torque falls below that threshold (sliding, only the kinetic remainder of its friction
    resists: it stops at ~0.9 N m), where the passive joint sticks again."""
    t = np.arange(4 * 1000 + 1) * 2.5e-4
    arm = _arm(robot)
    _, out, J = _kernel_run(robot, _base_about_j1(robot, arm, t, 0.0), 1000, pitch0=0.1)
    q5 = J[:, dp.J_Q, 4]
    assert q5[-1] > 0.05  # it moved more than half-way
    held = abs(out[-1, dp.O_TP5])
    thr = max(robot.joints[4].passive_threshold)
    assert 0.3 < held < thr
    assert np.all(J[-50:, dp.J_Q, 4] == q5[-1])  # and stuck there
