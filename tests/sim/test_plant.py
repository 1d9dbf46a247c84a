"""Plant physics against closed forms: link dynamics, stick-slip friction, breakaway."""

import numpy as np
import pytest

from mrrtool.friction.model import stribeck
from mrrtool.log import MODE_PASSIVE, MODE_TORQUE
from mrrtool.robot import load_robot
from mrrtool.sim import kernel as kn
from mrrtool.sim.plant import plant_arrays, simulate, static_torques
from mrrtool.sim.scenarios import breakaway_torque


def _dyn(robot, q, dq):
    PP, origin, axis, com, inertia, grav = plant_arrays(robot)
    ML, h, z = kn.link_terms(PP, origin, axis, com, inertia, grav, np.asarray(q, float), np.asarray(dq, float))
    return ML, h


def test_two_link_planar_matches_closed_form():
    robot = load_robot("mrr-2link")
    m1, m2 = 2.0, 1.5
    l1, c1, c2 = 0.30, 0.15, 0.125
    I1, I2 = 0.015, 0.008
    q = np.array([0.4, 0.9])
    dq = np.array([1.3, -0.7])
    ML, h = _dyn(robot, q, dq)
    cq, sq = np.cos(q[1]), np.sin(q[1])
    M11 = I1 + I2 + m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cq)
    M12 = I2 + m2 * (c2**2 + l1 * c2 * cq)
    M22 = I2 + m2 * c2**2
    np.testing.assert_allclose(ML, [[M11, M12], [M12, M22]], rtol=1e-12)
    hh = m2 * l1 * c2 * sq
    np.testing.assert_allclose(h, [-hh * (2 * dq[0] * dq[1] + dq[1] ** 2), hh * dq[0] ** 2], rtol=1e-12)


def test_gravity_of_pitch_joints():
    robot = load_robot("mrr-3dof")
    # j2 pitch (axis y), links 2 and 3 stretched along x: gravity torque = sum m g r (about -y)
    G = static_torques(robot, np.zeros(3))
    g = 9.81
    # gravity's moment about +y of a mass at +x is +x·m·g; the joint must supply the opposite
    assert G[0] == pytest.approx(0.0, abs=1e-12)
    assert G[1] == pytest.approx(-(2.0 * g * 0.15 + 1.5 * g * (0.30 + 0.125)), rel=1e-12)
    assert G[2] == pytest.approx(-(1.5 * g * 0.125), rel=1e-12)


def test_open_loop_torque_reaches_steady_friction_velocity():
    """A constant motor torque on joint 2 (joint 1 passive, uncompensated) settles at the speed
    where Eq. (2.22) friction balances it: τ = Fr(q̇) (τ_s ≈ 0 at constant speed)."""
    robot = load_robot("mrr-2link")
    t = np.arange(4001) / 1000.0
    N = t.size
    mode = np.column_stack([np.full(N, MODE_PASSIVE), np.full(N, MODE_TORQUE)])
    tau = 0.06
    run = simulate(robot, t, np.zeros((N, 2)), mode, tau_ff=np.column_stack([np.zeros(N), np.full(N, tau)]),
                   compensation_on=np.zeros((N, 2)), noise="none")
    v = run.dq_motor[-1, 1]
    fr = robot.joint("j2").friction
    assert stribeck(v, run.tau_s_true[-1, 1], fr, 101.0) == pytest.approx(tau, rel=2e-3)
    assert v == pytest.approx(0.476, rel=0.01)  # 0.1 v + 0.0124 + 0.0143 e^{-90 v²} = 0.06


@pytest.mark.parametrize("compensation", [0.0, 1.0])
def test_passive_breakaway_matches_static_model(compensation):
    """A slowly rising external torque on passive joint 1: the motor starts to turn when the torque
    reaches γ(g_l Fc + Fs − F_m), ``breakaway_torque``."""
    robot = load_robot("mrr-2link")
    t = np.arange(6001) / 1000.0
    N = t.size
    ext = np.zeros((N, 2))
    ext[:, 0] = 1.0 * t  # 1 N·m/s
    mode = np.column_stack([np.full(N, MODE_PASSIVE), np.full(N, MODE_PASSIVE)])
    run = simulate(robot, t, np.zeros((N, 2)), mode, tau_ext=ext,
                   compensation_on=np.full((N, 2), compensation), noise="none")
    moving = np.abs(run.dq_motor[:, 0]) > 0
    k = int(np.argmax(moving))
    assert moving.any()
    fm = robot.joint("j1").compensation[0] * compensation
    assert ext[k, 0] == pytest.approx(breakaway_torque(robot.joint("j1"), fm), abs=0.02)


def test_lugre_steady_state_and_presliding():
    """LuGre (2.16) with our parameters: at constant speed its friction equals Eq. (2.22); below
    breakaway the motor only deflects the bristles (presliding, < 2·z_b) instead of sticking dead."""
    robot = load_robot("mrr-2link")
    fr = robot.joint("j2").friction
    t = np.arange(3001) / 1000.0
    N = t.size
    mode = np.column_stack([np.full(N, MODE_PASSIVE), np.full(N, MODE_TORQUE)])
    for tau, sliding in ((0.06, True), (0.02, False)):
        run = simulate(robot, t, np.zeros((N, 2)), mode, tau_ff=np.column_stack([np.zeros(N), np.full(N, tau)]),
                       compensation_on=np.zeros((N, 2)), noise="none", friction="lugre")
        v = run.dq_motor[-1, 1]
        if sliding:
            assert stribeck(v, run.tau_s_true[-1, 1], fr, 101.0) == pytest.approx(tau, rel=5e-3)
        else:
            assert abs(v) < 1e-6
            assert 0 < run.q_motor[-1, 1] < 2 * 2e-4


def test_motor_equation_includes_rotor_coupling_delta():
    """Eq. (3.2) for joint 2 of the planar 2-link: M q̈_m2 + I_m2 q̈_1 + Fr + τ_s/γ = τ_act; the
    residual with δ_2 = I_m2 z_2ᵀz_1 q̈_1 is far smaller than δ_2 itself."""
    robot = load_robot("mrr-2link")
    t = np.arange(3001) / 1000.0
    N = t.size
    tff = np.column_stack([0.15 * np.sin(2 * np.pi * t), np.full(N, 0.08)])
    run = simulate(robot, t, np.zeros((N, 2)), np.full((N, 2), MODE_TORQUE), tau_ff=tff, noise="none")
    acc_m = (run.dq_motor[2:, 1] - run.dq_motor[:-2, 1]) / 2e-3
    acc_1 = (run.dq_link[2:, 0] - run.dq_link[:-2, 0]) / 2e-3
    k = slice(1, -1)
    j2 = robot.joint("j2")
    fr = stribeck(run.dq_motor[k, 1], run.tau_s_true[k, 1], j2.friction, 101.0)
    without = j2.M * acc_m + fr + run.tau_s_true[k, 1] / 101.0 - run.tau_act[k, 1]
    delta = j2.rotor_inertia * acc_1
    rms = lambda x: np.sqrt(np.mean(x * x))
    assert rms(without + delta) < 0.25 * rms(without)
    assert rms(without) == pytest.approx(rms(delta), rel=0.1)
