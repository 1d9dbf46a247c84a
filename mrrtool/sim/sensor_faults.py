"""Encoder failures injected into a logged joint: what another joint's centralized detector sees.

The thesis's argument for distributed detection (sec. 5.3) is that the centralized estimate of
joint i, Eq. (5.15), needs the lower joints' q, q̇ for δ_f, so it depends on their sensors. To
measure that, a joint's encoder reading is corrupted after simulation — the channel through which
its state reaches the other joints' detectors; its own control loop ran on the healthy encoder, so
the robot's motion and every other signal are unchanged. Two failures of incremental encoders:

- ``frozen``: from ``t_fail`` the reading stays at its last value (a broken line, a stalled
  counter, a stale bus value);
- ``slip``: from ``t_fail`` the reading is offset by ``counts`` encoder counts (counts lost to an
  electrical glitch or a missed index pulse; the default, one motor revolution of 4 × lines
  counts, is the index-pulse case).

The logged velocity is the drive's: the encoder's backward difference through a first-order
low-pass at ``sensors.velocity_filter_hz`` (``sim.plant``). That filter is linear, so the corrupted
velocity is the logged one plus the filtered difference of the reading's corruption d:
y[k] = y[k−1] + a (Δd[k]/h − y[k−1]), a = 1 − e^{−2π f_v h}.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidParameter
from ..log import JointLog
from ..robot import RobotModel
from ..validate import check_finite

FAILURES = ("frozen", "slip")


def encoder_failure(log: JointLog, robot: RobotModel, joint: str, kind: str, t_fail: float,
                    counts: float | None = None) -> JointLog:
    """``log`` with ``joint``'s q and q̇ as a failed encoder would give them from ``t_fail`` (s).

    ``kind`` is one of ``FAILURES`` (module docstring); ``counts`` is the slip in encoder counts
    (default one motor revolution, 4 × ``robot.sensors.encoder_lines``). The returned log records
    the failure in ``meta["sensor_failure"]``; ``log`` itself is not modified.
    """
    if kind not in FAILURES:
        raise InvalidParameter("kind", f"must be one of {', '.join(FAILURES)}, got {kind!r}")
    if joint not in log.joint_names:
        raise InvalidParameter("joint", f"{joint!r} is not in the log; joints are {list(log.joint_names)}")
    log.require("q", "dq", what="encoder_failure")
    check_finite("t_fail", t_fail, min=float(log.t[0]), max=float(log.t[-1]))
    j = log.joint_names.index(joint)
    jt = robot.joint(joint)
    lines = robot.sensors.encoder_lines
    if counts is None:
        counts = 4.0 * lines
    check_finite("counts", counts, min=-1e9, max=1e9)
    k0 = int(np.searchsorted(log.t, t_fail, side="left"))
    q, dq = np.array(log.q), np.array(log.dq)
    d = np.zeros(log.n_samples)
    if kind == "frozen":
        d[k0:] = q[max(k0 - 1, 0), j] - q[k0:, j]
    else:
        d[k0:] = counts * 2 * np.pi / (4 * lines * jt.gear_ratio)  # link-side rad per count
    h = float(np.median(np.diff(log.t)))
    a = 1.0 - np.exp(-2 * np.pi * robot.sensors.velocity_filter_hz * h)
    q[:, j] += d
    dq[:, j] += _velocity_filter(np.diff(d, prepend=d[0]) / h, a)
    failure = {"joint": joint, "kind": kind, "t_fail": float(t_fail)}
    if kind == "slip":
        failure["counts"] = float(counts)
    return log.replace(q=q, dq=dq, meta={**log.meta, "sensor_failure": failure})


def _velocity_filter(x: np.ndarray, a: float) -> np.ndarray:
    """y[k] = y[k−1] + a (x[k] − y[k−1]) from y[−1] = 0, the drive's velocity low-pass."""
    from scipy.signal import lfilter

    return lfilter([a], [1.0, a - 1.0], x)
