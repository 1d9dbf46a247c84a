"""What the door robot's sensors log during the door task, from the plant's motion (thesis sec. 4.6).

- ``chain_phase_signals``: joint torques, motor commands and the wrist wrench of a closed-chain
  phase (base still; ``door_plant.closed_chain``), by the chain's virtual work.
- ``opening_signals``: the same for the planar opening phase, from ``door_plant.opening_kernel``'s
  output.
- ``joint_sensor_readings`` / ``wrench_and_odometry_readings``: the sensors (encoders, torque
  sensors, wrist force sensor, odometry) that read them.

Sensor models (``noise="realistic"``): encoder quantisation 2 pi/(4 lines gamma) at the link plus
white angle noise of 2e-5 rad (~5 counts; ours: torsional micro-motion of reducer and grasp,
edge jitter). Without it the only angle error is quantisation, which repeats while a joint is
slow (and per-module sampling jitter is velocity-dependent); both make i.i.d. confidence
intervals of the door estimate too narrow at the 10-micrometre level. Velocity by differencing +
the drive's low-pass, torque sensor noise/bias from ``robot.sensors``, wrist force sensor noise
0.2 N / 0.02 N m (ours), odometry noise 1 mm / 0.001 rad (ours). The wrist force sensor's frame
is described in ``door_plant``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..log import MODE_ACTIVE, MODE_PASSIVE
from ..robot import RobotModel
from . import door_plant as dp

WRENCH_NOISE = (0.2, 0.02)  # N, N m (ours)
ODOM_NOISE = (0.001, 0.001)  # m, rad (ours)
ANGLE_NOISE = 2e-5  # rad rms per joint and sample, ~5 counts (ours, see the module docstring)


@dataclass(frozen=True, eq=False)
class PhaseSignals:
    """The true (noise-free) signals of one phase, one row per log sample, J1..J5 columns."""

    q: np.ndarray
    tau_s: np.ndarray
    tau_cmd: np.ndarray
    wrench: np.ndarray
    mode: np.ndarray
    q_des: np.ndarray


def chain_phase_signals(q, dq, ddq, dq0, tau_door, pull, grav, mode, q_des, driven, rows, gam, i_r) -> PhaseSignals:
    """Joint torques and wrist wrench of a closed-chain phase (quasi-static arm, dynamic door).

    Passive joints: tau_link = gamma (F_m sign q' - Fr(q')) (Eq. 3.7 with Eq. 2.22, smooth
    sign); pitch joints also carry a gravity feed-forward. ``driven`` joints share the chain's
    load by virtual work, all on the first of them: J q' = tau_door - sum_passive tau_i q_i'.
    """
    n = len(q)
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
    return PhaseSignals(q=q, tau_s=tau_s, tau_cmd=tau_cmd, wrench=wrench, mode=mode, q_des=q_des)


def opening_signals(out, q_end, base, model: RobotModel, gam, all_active: bool, qdes, theta_d) -> PhaseSignals:
    """Joint signals and wrist wrench of the opening phase from the kernel's output rows.

    J2/J3 are held at ``theta_d`` (Eq. 4.9 from the estimate); J5 (passive, at rest, unloaded
    in the plane) gets 0 from Eq. (3.7), only the gravity feed-forward.
    """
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
    m = MODE_ACTIVE if all_active else MODE_PASSIVE
    mode = np.tile([m, MODE_ACTIVE, MODE_ACTIVE, m, MODE_PASSIVE], (n, 1))
    q_des = q.copy()
    q_des[:, 1:3] = theta_d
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
    return PhaseSignals(q=q, tau_s=tau_s, tau_cmd=tau_cmd, wrench=wrench, mode=mode, q_des=q_des)


def joint_sensor_readings(rng, robot: RobotModel, q, tau_s, dt: float, noisy: bool):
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


def wrench_and_odometry_readings(rng, wrench, base, noisy: bool) -> tuple[np.ndarray, np.ndarray]:
    """The wrist force sensor's and the odometry's readings: the true values plus white noise."""
    wm, bm = wrench.copy(), base.copy()
    if noisy:
        n = len(wm)
        wm[:, :3] += rng.normal(0, WRENCH_NOISE[0], size=(n, 3))
        wm[:, 3:] += rng.normal(0, WRENCH_NOISE[1], size=(n, 3))
        bm[:, :2] += rng.normal(0, ODOM_NOISE[0], size=(n, 2))
        bm[:, 2] += rng.normal(0, ODOM_NOISE[1], size=n)
    return wm, bm
