"""Synthetic door-estimation logs with known truth, shared by the door and planning tests:
knob points on an arc about a known hinge, the arm's inverse kinematics, joint-angle noise."""

from __future__ import annotations

import math

import numpy as np

from mrrtool.kinematics import approach_axis, forward_kinematics, theta2d_for_height, wrap_angle, wrist_direction
from mrrtool.log import JointLog
from mrrtool.robot import load_robot

ROBOT = load_robot("mobile-mrr")
LL = ROBOT.arm.link_lengths


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def knob_in_o(phi, r, h, side, base_pose, robot=ROBOT):
    """Knob positions (N, 3) in {O} for door angles phi, door frame {G} conventions."""
    knob_g = np.column_stack([side * r * np.cos(phi), r * np.sin(phi)])
    bx, by, byaw = base_pose
    mount = np.array(robot.arm.mount[:2])
    o_origin = np.array([bx, by]) + _rz(byaw) @ mount
    yaw_o = byaw + math.pi / 2
    p = (knob_g - o_origin) @ _rz(yaw_o)  # = R(-yaw_o) (knob - o)
    return np.column_stack([p, np.full(len(phi), h)])


def inverse_kinematics(target, wrist_o, q0, ll=LL, iters=30):
    """q (N, 5) by Newton with continuation along the samples: FK(q) = target (N, 3), the wrist
    link horizontal and pointing along ``wrist_o`` (N,) in {O} (a rigid grasp on the leaf)."""
    n = len(target)

    def resid(q, sl):
        f = forward_kinematics(q, ll) - target[sl]
        dw = wrap_angle(wrist_direction(q) - wrist_o[sl])
        return np.column_stack([f, 0.15 * dw, 0.15 * approach_axis(q)[:, 2]])  # wrist link horizontal

    guess = np.asarray(q0, dtype=float)
    out = np.empty((n, 5))
    for a in range(0, n, 25):
        sl = slice(a, min(a + 25, n))
        x = np.tile(guess, (sl.stop - sl.start, 1))
        for _ in range(iters):
            f = resid(x, sl)
            J = np.empty((len(x), 5, 5))
            for k in range(5):
                dx = x.copy()
                dx[:, k] += 1e-7
                J[:, :, k] = (resid(dx, sl) - f) / 1e-7
            x -= np.clip(np.linalg.solve(J, f[..., None])[..., 0], -0.2, 0.2)
        assert np.max(np.abs(resid(x, sl))) < 1e-9
        out[sl] = x
        guess = x[-1]
    return out


def synth_log(r=0.84, h=0.40, side=1, base_pose=(0.84, 1.11, -math.pi / 2), arc_deg=12.0, n=600,
              q_noise=0.0, seed=0, duration=3.0, phases=None, pre=0.0, grasp_yaw=0.0):
    """A JointLog of an estimation phase: the door opens 0 -> arc_deg while J2 pulls and the
    other joints follow; the gripper holds the knob rigidly (wrist horizontal, at ``grasp_yaw``
    from the leaf's reversed normal), so q1..q5 follow by inverse kinematics."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n)
    frac = np.clip((t - pre) / (duration - pre), 0, 1)
    phi = np.radians(arc_deg) * (3 * frac**2 - 2 * frac**3)
    th2 = theta2d_for_height(h, ROBOT)
    yaw_o = base_pose[2] + math.pi / 2
    wrist_o = np.arctan2(-np.cos(phi), side * np.sin(phi)) + grasp_yaw - yaw_o
    target = knob_in_o(phi, r, h, side, base_pose)
    q1_0 = math.atan2(target[0, 0], -target[0, 1])
    q = inverse_kinematics(target, wrist_o, [q1_0, th2, -th2, float(wrist_o[0]) + math.pi / 2 - q1_0, 0.0])
    q = q + rng.normal(0, q_noise, q.shape) if q_noise else q
    meta = {"source": "synthetic"}
    if phases:
        meta["phases"] = phases
    return JointLog(t=t, joint_names=ROBOT.joint_names, q=q, meta=meta,
                    truth={"radius": r, "knob_height": h, "door_angle": phi})


def noisy_arc(r, arc_deg, n, sigma, rng, centre=(-0.84, -0.82), a0=None):
    a0 = rng.uniform(0, 2 * np.pi) if a0 is None else a0
    a = a0 + np.radians(arc_deg) * np.linspace(0, 1, n)
    p = np.column_stack([centre[0] + r * np.cos(a), centre[1] + r * np.sin(a)])
    return p + rng.normal(0, sigma, p.shape)


