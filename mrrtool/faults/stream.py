"""Streaming detection (``detect-faults --follow``): the same pipeline as ``detector.detect``,
one sample at a time, for every joint at once, so alarms can be reported while a robot runs.

Each sample goes through the compiled steps of ``steps`` that the batch path loops over a whole
log (front end, adaptive law, residual evaluation), so batch and stream agree bit for bit when
they use the same step: the stream takes ``dt`` from its first two samples, the batch the median
step of the log. ``stream_step`` is a few microseconds for a 6-joint robot. After an alarm the
last seconds are kept in a ring buffer and ``isolation.isolate`` classifies the fault once the
isolation window has passed.

``mrrtool.follow.FollowMonitor`` runs it on a growing recording.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import typed

from ..errors import InvalidParameter
from ..jit import njit
from ..robot import RobotModel
from .detector import perturbed_theta
from .estimator import EstimatorSettings, adaptive_law, front_end, m0_for
from .isolation import isolate
from .steps import (
    STICK,
    YF,
    filter_memory,
    front_end_step,
    predict_and_adapt,
    residual_buffers,
    residual_memory,
    residual_step,
)
from .thresholds import JointCalibration, ThresholdSpec, require_calibration, residual_test

HISTORY_S = 3.0  # ring buffer for isolation (history fit 2 s + change-time search 0.5 s + pre + window)


@dataclass
class Event:
    t: float
    joint: str
    event: str  # "alarm" | "clear" | "isolation"
    data: dict

    def to_dict(self) -> dict:
        """The event as one JSON line's object."""
        return {"t": self.t, "joint": self.joint, "event": self.event, **self.data}


class StreamOutputs(NamedTuple):
    """What one sample produced, per joint."""

    r: np.ndarray  # (J,)
    yf: np.ndarray  # (J, 4)
    theta: np.ndarray  # (J, 4) θ̂ used at this sample
    e: np.ndarray  # (J,)
    stat: np.ndarray  # (J,)
    level: np.ndarray  # (J,)
    stuck: np.ndarray  # (J,) bool
    brk: np.ndarray  # (J,)


def stream_outputs(n_joints: int) -> StreamOutputs:
    """Zeroed outputs for ``n_joints`` joints."""
    return StreamOutputs(np.zeros(n_joints), np.zeros((n_joints, 4)), np.zeros((n_joints, 4)), np.zeros(n_joints),
                         np.zeros(n_joints), np.zeros(n_joints), np.zeros(n_joints, dtype=np.bool_), np.zeros(n_joints))


@njit(cache=True, nogil=True)
def stream_step(fronts, laws, tests, filters, memories, buffers, theta: np.ndarray, k: int, tt: float, dq, tau_cmd, tau_s,
                out: StreamOutputs) -> None:
    """Sample k (time ``tt`` since the first) of every joint j: front end → adaptive law → residual test.

    ``fronts``, ``laws``, ``tests`` and ``buffers`` are typed lists of each joint's constants and
    windows (``steps``); ``filters`` and ``memories`` of its memory, replaced by the next one;
    ``theta`` (J, 4) holds θ̂, advanced in place.
    """
    for j in range(dq.shape[0]):
        r, stuck, brk, fm = front_end_step(fronts[j], filters[j], k, tt, dq[j], tau_cmd[j], tau_s[j])
        filters[j] = fm
        y = fm.y
        yf = (y[YF], y[YF + 1], y[YF + 2], y[YF + 3])
        th = (theta[j, 0], theta[j, 1], theta[j, 2], theta[j, 3])
        e, th_next = predict_and_adapt(laws[j], th, r, yf[0], yf[1], yf[2], yf[3])
        out.stat[j], out.level[j], memories[j] = residual_step(tests[j], buffers[j], memories[j],
                                                               k, tt, e, yf, th, y[STICK], stuck, brk)
        out.r[j] = r
        out.e[j] = e
        out.stuck[j] = stuck
        out.brk[j] = brk
        for c in range(4):
            out.yf[j, c] = yf[c]
            out.theta[j, c] = th[c]
            theta[j, c] = th_next[c]


class StreamingDetector:
    """``detect`` sample by sample: ``step(t, dq, tau_cmd, tau_s)`` returns the events of that sample."""

    def __init__(self, robot: RobotModel, joint_names: Sequence[str], *, estimator: EstimatorSettings | None = None,
                 threshold: ThresholdSpec | None = None, calibration: dict[str, JointCalibration] | None = None,
                 theta0_pct: float = 0.0, isolate_faults: bool = True):
        self.robot = robot.for_joints(tuple(joint_names))
        self.robot.require_values("fault detection")
        self.names = self.robot.joint_names
        self.est = estimator or EstimatorSettings()
        if self.est.estimator == "centralized":
            raise InvalidParameter("estimator", "streaming detection supports the distributed, nominal and momentum "
                                   "estimators (centralized needs the whole log for δ_f)")
        self.thr = threshold or ThresholdSpec()
        self.cal = calibration or {}
        require_calibration(self.thr, self.cal, self.names)
        js = self.robot.joints
        self.nom = np.array([j.friction.theta for j in js])  # (J, 4)
        self.tmax = np.array([j.torque_limit for j in js])
        self.theta = np.array([perturbed_theta(j.friction, theta0_pct) for j in js])
        self.theta0 = self.theta.copy()
        self.m0 = np.array([m0_for(j.friction, self.est) for j in js])
        self.isolate_faults = isolate_faults
        self.k = 0
        self.dt: float = 0.0
        self.t0 = 0.0
        self._first: tuple = ()
        self.events: list[Event] = []
        self.alarm = np.zeros(len(js), bool)
        self.first_alarm: list[float | None] = [None] * len(js)
        self.pending_iso: list[tuple[int, int]] = []  # (joint, k_alarm)

    # -- set-up on the second sample (dt known) --
    def _init(self, dt: float):
        J = len(self.names)
        self.dt = dt
        js = self.robot.joints
        tests = [residual_test(self.thr, dt, *self.est.filter_gains, self.nom[j], self.cal.get(n))
                 for j, n in enumerate(self.names)]
        self.fronts = typed.List([front_end(self.est, jt, jt.friction, dt) for jt in js])
        self.laws = typed.List([adaptive_law(self.est, self.nom[j], self.m0[j], dt) for j in range(J)])
        self.tests = typed.List(tests)
        self.buffers = typed.List([residual_buffers(t) for t in tests])
        self.filters = typed.List([filter_memory() for _ in range(J)])
        self.memories = typed.List([residual_memory(t) for t in tests])
        self.out = stream_outputs(J)
        nh = int(round(HISTORY_S / dt))
        self.hist = {k: np.zeros((nh, J)) for k in ("t", "r", "tau_cmd", "brk", "e")}
        self.hist["stuck"] = np.zeros((nh, J), dtype=np.bool_)
        self.hist["Yf"] = np.zeros((nh, J, 4))
        self.hist["theta"] = np.zeros((nh, J, 4))
        self.nh = nh

    def step(self, t: float, dq, tau_cmd, tau_s) -> list[Event]:
        """Process one sample (sequences over joints, in ``joint_names`` order); returns its events."""
        dq = np.asarray(dq, dtype=np.float64)
        tau_cmd = np.asarray(tau_cmd, dtype=np.float64)
        tau_s = np.asarray(tau_s, dtype=np.float64)
        if self.k == 0:
            self.t0 = t
            self._first = (t, dq, tau_cmd, tau_s)
            self.k = 1
            return []
        out: list[Event] = []
        if self.k == 1:
            self._init(t - self.t0)
            out += self._sample(0, *self._first)
        out += self._sample(self.k, t, dq, tau_cmd, tau_s)
        self.k += 1
        return out

    def _sample(self, k, t, dq, tau_cmd, tau_s) -> list[Event]:
        o = self.out
        stream_step(self.fronts, self.laws, self.tests, self.filters, self.memories, self.buffers, self.theta, k,
                    t - self.t0, dq, tau_cmd, tau_s, o)
        i = k % self.nh
        H = self.hist
        H["t"][i] = t
        H["r"][i] = o.r
        H["tau_cmd"][i] = tau_cmd
        H["stuck"][i] = o.stuck
        H["brk"][i] = o.brk
        H["e"][i] = o.e
        H["Yf"][i] = o.yf
        H["theta"][i] = o.theta
        alarm = o.stat > o.level
        out = []
        if (alarm != self.alarm).any():
            for j in np.flatnonzero(alarm != self.alarm):
                kind = "alarm" if alarm[j] else "clear"
                if alarm[j] and self.first_alarm[j] is None:
                    self.first_alarm[j] = t
                    if self.isolate_faults:
                        self.pending_iso.append((int(j), k))
                out.append(Event(float(t), self.names[j], kind, {"stat": float(o.stat[j]),
                                                                 "threshold": float(o.level[j]),
                                                                 "residual": float(o.e[j])}))
            self.alarm = alarm
        if self.pending_iso:
            out += self._isolations(k)
        return out

    def _isolations(self, k: int) -> list[Event]:
        out = []
        kw = int(round(0.05 / self.dt))
        keep = []
        for j, ka in self.pending_iso:
            if k - ka < kw:
                keep.append((j, ka))
                continue
            n = min(self.k + 1, self.nh)
            idx = (np.arange(k - n + 1, k + 1)) % self.nh
            H = self.hist
            kf = max(0, n - 1 - (k - ka) - int(round(0.1 / self.dt)))
            th = H["theta"][idx[kf], j]
            Yf = H["Yf"][idx, j]
            e_frozen = H["r"][idx, j] - Yf @ th
            iso = isolate(H["t"][idx, j], e_frozen, H["tau_cmd"][idx, j], n - 1 - (k - ka), float(self.tmax[j]),
                          *self.est.filter_gains, self.dt,
                          stuck=H["stuck"][idx, j], Yf=Yf, brk=H["brk"][idx, j])
            out.append(Event(float(H["t"][idx[-1], j]), self.names[j], "isolation", iso.to_dict()))
        self.pending_iso = keep
        return out
