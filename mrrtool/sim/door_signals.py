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
    qm: np.ndarray | None = None
    dqm: np.ndarray | None = None
    tsm: np.ndarray | None = None


def recorded_signals(J: np.ndarray, mode: np.ndarray, wrench: np.ndarray) -> PhaseSignals:
    """A phase's signals from a kernel's per-joint record J (N, ``door_plant.N_J``, 5): true and
    sensed angles and torques, the controllers' commands and desired angles."""
    return PhaseSignals(q=J[:, dp.J_Q], tau_s=J[:, dp.J_TS], tau_cmd=J[:, dp.J_CMD], wrench=wrench, mode=mode,
                        q_des=J[:, dp.J_QD], qm=J[:, dp.J_QM], dqm=J[:, dp.J_DQM], tsm=J[:, dp.J_TSM])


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


def opening_wrench(out: np.ndarray, q: np.ndarray, base: np.ndarray) -> np.ndarray:
    """The wrist wrench (sensor frame) of the opening phase from ``door_plant.opening_kernel``'s rows.

    fz pull and fy lateral force from the planar grasp force, tx the torque about J4, ty the grasp's
    pitch torque on the gripper (J5) beyond the weight it carried at the start (the sensor is tared).
    """
    w = base[:, 6] + q[:, 0] + q[:, 3]
    cw, sw = np.cos(w), np.sin(w)
    Fx, Fy = out[:, dp.O_FX], out[:, dp.O_FY]
    wrench = np.zeros((len(out), 6))
    wrench[:, 2] = Fx * cw + Fy * sw
    wrench[:, 1] = Fx * sw - Fy * cw
    wrench[:, 3] = out[:, dp.O_TZJ4]
    wrench[:, 4] = out[:, dp.O_TP5]
    return wrench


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
