"""What the door robot's sensors log during the door task, from the plant's motion (thesis sec. 4.6).

- ``recorded_signals``: a phase's joint signals from a kernel's record (the joints' sensors and
  controllers run inside ``door_plant``'s kernels: ``door_plant.read_sensors``).
- ``wrist_wrench``: the wrist wrench of a phase from ``door_plant.grasp_kernel``.
- ``wrench_and_odometry_readings``: the wrist force sensor and the odometry that read them.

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

from dataclasses import dataclass

import numpy as np

from . import door_plant as dp

WRENCH_NOISE = (0.2, 0.02)  # N, N m (ours)
ODOM_NOISE = (0.001, 0.001)  # m, rad (ours)
ANGLE_NOISE = 2e-5  # rad rms per joint and sample, ~5 counts (ours, see the module docstring)


@dataclass(frozen=True, eq=False)
class PhaseSignals:
    """One phase's signals, one row per log sample, J1..J5 columns: true angles and reducer
    torques, commands, wrist wrench (true), modes, desired angles, and what the sensors read
    (encoder angle ``qm``, velocity estimate ``dqm``, torque sensor ``tsm``)."""

    q: np.ndarray
    tau_s: np.ndarray
    tau_cmd: np.ndarray
    wrench: np.ndarray
    mode: np.ndarray
    q_des: np.ndarray
    qm: np.ndarray
    dqm: np.ndarray
    tsm: np.ndarray


def recorded_signals(J: np.ndarray, mode: np.ndarray, wrench: np.ndarray) -> PhaseSignals:
    """A phase's signals from a kernel's per-joint record J (N, ``door_plant.N_J``, 5): true and
    sensed angles and torques, the controllers' commands and desired angles."""
    return PhaseSignals(q=J[:, dp.J_Q], tau_s=J[:, dp.J_TS], tau_cmd=J[:, dp.J_CMD], wrench=wrench, mode=mode,
                        q_des=J[:, dp.J_QD], qm=J[:, dp.J_QM], dqm=J[:, dp.J_DQM], tsm=J[:, dp.J_TSM])


def wrist_wrench(out: np.ndarray) -> np.ndarray:
    """The wrist wrench (N, 6; sensor frame, ``door_plant``) of a phase from
    ``door_plant.grasp_kernel``'s rows: the grasp's wrench on the gripper at the DAUJ centre
    (tared, so the gripper's weight is not in it)."""
    return out[:, dp.O_WRENCH:dp.O_WRENCH + 6].copy()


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
