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


def detection_events(det) -> list[Event]:
    """The events a whole-log ``Detection`` holds, as the stream reports them: per joint, each
    alarm and clear (with the statistic, threshold and residual at that sample when the detection
    kept its history) and the isolation of the first alarm, in time order."""
    out = []
    for j in det.joints:
        change = np.flatnonzero(np.diff(j.alarm.astype(np.int8), prepend=0))
        for k in change:
            data = {}
            if j.history is not None:
                data = {"stat": float(j.history.stat[k]), "threshold": float(j.history.threshold[k]),
                        "residual": float(j.history.e[k])}
            out.append(Event(float(det.t[k]), j.name, "alarm" if j.alarm[k] else "clear", data))
        if j.isolation is not None and j.first_alarm_s is not None:
            out.append(Event(float(j.first_alarm_s), j.name, "isolation", j.isolation.to_dict()))
    return sorted(out, key=lambda e: e.t)


class StreamOutputs(NamedTuple):
    """What a block of n samples produced, per sample and joint."""

    r: np.ndarray  # (n, J)
    yf: np.ndarray  # (n, J, 4)
    theta: np.ndarray  # (n, J, 4) θ̂ used at this sample
    e: np.ndarray  # (n, J)
    stat: np.ndarray  # (n, J)
    level: np.ndarray  # (n, J)
    stuck: np.ndarray  # (n, J) bool
    brk: np.ndarray  # (n, J)


def stream_outputs(n_samples: int, n_joints: int) -> StreamOutputs:
    """Zeroed outputs for ``n_samples`` samples of ``n_joints`` joints."""
    n, J = n_samples, n_joints
    return StreamOutputs(np.zeros((n, J)), np.zeros((n, J, 4)), np.zeros((n, J, 4)), np.zeros((n, J)),
                         np.zeros((n, J)), np.zeros((n, J)), np.zeros((n, J), dtype=np.bool_), np.zeros((n, J)))


@njit(cache=True, nogil=True)
def stream_step(fronts, laws, tests, filters, memories, buffers, theta: np.ndarray, k0: int, tt, dq, tau_cmd, tau_s,
                out: StreamOutputs) -> None:
    """Samples k0, k0 + 1, ... (times ``tt`` (n,) since the first) of every joint j: front end →
    adaptive law → residual test, in one call for the samples that arrived together.

    ``dq``, ``tau_cmd``, ``tau_s`` are (n, J). ``fronts``, ``laws``, ``tests`` and ``buffers`` are
    typed lists of each joint's constants and windows (``steps``); ``filters`` and ``memories`` of
    its memory, replaced by the next one; ``theta`` (J, 4) holds θ̂, advanced in place.
    """
    for i in range(tt.shape[0]):
        k = k0 + i
        for j in range(dq.shape[1]):
            r, stuck, brk, fm = front_end_step(fronts[j], filters[j], k, tt[i], dq[i, j], tau_cmd[i, j], tau_s[i, j])
            filters[j] = fm
            y = fm.y
            yf = (y[YF], y[YF + 1], y[YF + 2], y[YF + 3])
            th = (theta[j, 0], theta[j, 1], theta[j, 2], theta[j, 3])
            e, th_next = predict_and_adapt(laws[j], th, r, yf[0], yf[1], yf[2], yf[3])
            out.stat[i, j], out.level[i, j], memories[j] = residual_step(tests[j], buffers[j], memories[j],
                                                                         k, tt[i], e, yf, th, y[STICK], stuck, brk)
            out.r[i, j] = r
            out.e[i, j] = e
            out.stuck[i, j] = stuck
            out.brk[i, j] = brk
            for c in range(4):
                out.yf[i, j, c] = yf[c]
                out.theta[i, j, c] = th[c]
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
        nh = int(round(HISTORY_S / dt))
        self.hist = {k: np.zeros((nh, J)) for k in ("t", "r", "tau_cmd", "brk", "e")}
        self.hist["stuck"] = np.zeros((nh, J), dtype=np.bool_)
        self.hist["Yf"] = np.zeros((nh, J, 4))
        self.hist["theta"] = np.zeros((nh, J, 4))
        self.nh = nh

    def step(self, t: float, dq, tau_cmd, tau_s) -> list[Event]:
        """Process one sample (sequences over joints, in ``joint_names`` order); returns its events."""
        return self.steps([t], np.asarray(dq, dtype=np.float64)[None], np.asarray(tau_cmd, dtype=np.float64)[None],
                          np.asarray(tau_s, dtype=np.float64)[None])

    def steps(self, t, dq, tau_cmd, tau_s) -> list[Event]:
        """Process the samples that arrived together: ``t`` (n,), the signals (n, J) in
        ``joint_names`` order; one compiled call for all of them. Returns their events, in order
        (the same as ``step`` sample by sample)."""
        # C-contiguous and writable, so that every block runs the one compiled version of the kernel
        # (a read-only or strided array, a log's or a decoded message's, would compile another)
        t = np.require(t, np.float64, ("C", "W"))
        dq, tau_cmd, tau_s = (np.require(a, np.float64, ("C", "W")).reshape(t.size, -1) for a in (dq, tau_cmd, tau_s))
        if not t.size:
            return []
        if self.k == 0:
            self.t0 = float(t[0])
            self._first = (t[:1], dq[:1], tau_cmd[:1], tau_s[:1])
            self.k = 1
            if t.size == 1:
                return []
            t, dq, tau_cmd, tau_s = t[1:], dq[1:], tau_cmd[1:], tau_s[1:]
        k0 = self.k
        if self.k == 1:  # the second sample: dt known, the first one goes through too
            self._init(float(t[0]) - self.t0)
            t, dq, tau_cmd, tau_s = (np.concatenate([a, b]) for a, b in zip(self._first, (t, dq, tau_cmd, tau_s)))
            k0 = 0
        o = stream_outputs(t.size, len(self.names))
        stream_step(self.fronts, self.laws, self.tests, self.filters, self.memories, self.buffers, self.theta, k0,
                    t - self.t0, dq, tau_cmd, tau_s, o)
        self.k = k0 + t.size
        return self._events(k0, t, tau_cmd, o)

    def _events(self, k0: int, t: np.ndarray, tau_cmd: np.ndarray, o: StreamOutputs) -> list[Event]:
        """Keep the block's samples in the ring buffer and report its alarms, clears and isolations,
        each isolation once the history after its alarm is in the buffer (and nothing later)."""
        n = t.size
        alarm = o.stat > o.level
        changed = alarm != np.vstack([self.alarm[None], alarm[:-1]])
        change_rows = np.flatnonzero(changed.any(axis=1))
        kw = int(round(0.05 / self.dt))
        out: list[Event] = []
        written = 0
        c = 0
        while True:
            due = min((ka + kw - k0 for _, ka in self.pending_iso), default=n)
            row = min(int(change_rows[c]) if c < change_rows.size else n, max(due, written))
            if row >= n:
                break
            self._keep(k0, written, row + 1, t, tau_cmd, o)
            written = row + 1
            if c < change_rows.size and change_rows[c] == row:
                c += 1
                for j in np.flatnonzero(changed[row]):
                    if alarm[row, j] and self.first_alarm[j] is None:
                        self.first_alarm[j] = float(t[row])
                        if self.isolate_faults:
                            self.pending_iso.append((int(j), k0 + row))
                    out.append(Event(float(t[row]), self.names[j], "alarm" if alarm[row, j] else "clear",
                                     {"stat": float(o.stat[row, j]), "threshold": float(o.level[row, j]),
                                      "residual": float(o.e[row, j])}))
            if self.pending_iso:
                out += self._isolations(k0 + row)
        self._keep(k0, written, n, t, tau_cmd, o)
        self.alarm = alarm[-1].copy()
        return out

    def _keep(self, k0: int, a: int, b: int, t, tau_cmd, o: StreamOutputs) -> None:
        """Rows a..b-1 of the block (samples k0 + a ...) into the ring buffer."""
        if b <= a:
            return
        i = (k0 + np.arange(a, b)) % self.nh
        H = self.hist
        H["t"][i] = t[a:b, None]
        H["r"][i] = o.r[a:b]
        H["tau_cmd"][i] = tau_cmd[a:b]
        H["stuck"][i] = o.stuck[a:b]
        H["brk"][i] = o.brk[a:b]
        H["e"][i] = o.e[a:b]
        H["Yf"][i] = o.yf[a:b]
        H["theta"][i] = o.theta[a:b]

    def _isolations(self, k: int) -> list[Event]:
        out = []
        kw = int(round(0.05 / self.dt))
        keep = []
        for j, ka in self.pending_iso:
            if k - ka < kw:
                keep.append((j, ka))
                continue
            n = min(k + 1, self.nh)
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
