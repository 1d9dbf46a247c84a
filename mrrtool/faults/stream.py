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


# channels of a block's outputs (n, J, CHANNELS) and of the history ring, per sample and joint: one
# array rather than one per quantity, so that a sample alone costs one allocation, one argument of
# the compiled step and one copy into the ring
T, R, E, STAT, LEVEL, STUCK_CH, BRK, TAU_CMD, YF_CH, THETA = 0, 1, 2, 3, 4, 5, 6, 7, 8, 12  # Y_f, θ̂: 4 each
CHANNELS = 16
HIST_NAMES = {"t": T, "r": R, "e": E, "stuck": STUCK_CH, "brk": BRK, "tau_cmd": TAU_CMD}  # the ring's views


def stream_outputs(n_samples: int, n_joints: int) -> np.ndarray:
    """Zeroed outputs for ``n_samples`` samples of ``n_joints`` joints, (n, J, CHANNELS)."""
    return np.zeros((n_samples, n_joints, CHANNELS))


@njit(cache=True, nogil=True)
def stream_step(joints, states, theta: np.ndarray, alarm: np.ndarray, k0: int, t, t0: float, dq, tau_cmd, tau_s,
                out: np.ndarray) -> int:
    """Samples k0, k0 + 1, ... (times ``t`` (n,), the first sample's ``t0``) of every joint j:
    front end → adaptive law → residual test, in one call for the samples that arrived together.

    ``dq``, ``tau_cmd``, ``tau_s`` are (n, J); ``out`` (n, J, CHANNELS) receives the outputs.
    ``joints`` is a typed list of each joint's constants and windows (``steps``: front end,
    adaptive law, residual test, buffers), ``states`` of its memory (filters, residual
    evaluation), replaced by the next one; ``theta`` (J, 4) holds θ̂, advanced in place. (Two
    lists, not one per kind: unboxing a typed list costs about 1 µs a call.) ``alarm`` (J,) bool
    holds each joint's alarm state, updated in place; returns how many times one changed.
    """
    changes = 0
    for i in range(t.shape[0]):
        k = k0 + i
        tt = t[i] - t0
        for j in range(dq.shape[1]):
            fe, law, test, buf = joints[j]
            fm, rm = states[j]
            r, stuck, brk, fm = front_end_step(fe, fm, k, tt, dq[i, j], tau_cmd[i, j], tau_s[i, j])
            y = fm.y
            yf = (y[YF], y[YF + 1], y[YF + 2], y[YF + 3])
            th = (theta[j, 0], theta[j, 1], theta[j, 2], theta[j, 3])
            e, th_next = predict_and_adapt(law, th, r, yf[0], yf[1], yf[2], yf[3])
            o = out[i, j]
            o[STAT], o[LEVEL], rm = residual_step(test, buf, rm, k, tt, e, yf, th, y[STICK], stuck, brk)
            states[j] = (fm, rm)
            o[T] = t[i]
            o[R] = r
            o[E] = e
            o[STUCK_CH] = 1.0 if stuck else 0.0
            o[BRK] = brk
            o[TAU_CMD] = tau_cmd[i, j]
            for c in range(4):
                o[YF_CH + c] = yf[c]
                o[THETA + c] = th[c]
                theta[j, c] = th_next[c]
            on = o[STAT] > o[LEVEL]
            if on != alarm[j]:
                alarm[j] = on
                changes += 1
    return changes


def compiled_for(dispatcher, args):
    """The compiled version of a numba ``dispatcher`` for the types of ``args`` (once called with
    them), to call directly.

    A call through the dispatcher works out the types of its arguments; for typed lists it does so
    in Python, about 5 µs for the stream's two, more than the detection of a sample for six
    joints. The arguments of every call of one detector have the same types (``_run`` makes the
    arrays C-contiguous and writable float64), so their compiled version is looked up once.
    """
    return dispatcher.overloads[tuple(dispatcher.typeof_pyval(a) for a in args)].entry_point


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
        self._kernel = None  # ``stream_step`` compiled for this detector's argument types (``_run``)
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
        self.joints = typed.List([(front_end(self.est, jt, jt.friction, dt), adaptive_law(self.est, self.nom[j], self.m0[j], dt),
                                   tests[j], residual_buffers(tests[j])) for j, jt in enumerate(js)])
        self.states = typed.List([(filter_memory(), residual_memory(t)) for t in tests])
        nh = int(round(HISTORY_S / dt))
        self.ring = np.zeros((nh, J, CHANNELS))  # the last nh samples' outputs, sample k at row k mod nh
        self.hist = {name: self.ring[:, :, c] for name, c in HIST_NAMES.items()}  # (nh, J) views by name
        self.hist["Yf"] = self.ring[:, :, YF_CH:YF_CH + 4]
        self.hist["theta"] = self.ring[:, :, THETA:THETA + 4]
        self.nh = nh

    def step(self, t: float, dq, tau_cmd, tau_s) -> list[Event]:
        """Process one sample (sequences over joints, in ``joint_names`` order); returns its events."""
        dq, tau_cmd, tau_s = (np.array(a, dtype=np.float64, ndmin=1).reshape(1, -1) for a in (dq, tau_cmd, tau_s))
        return self._run(np.array([t], dtype=np.float64), dq, tau_cmd, tau_s)  # fresh, C-contiguous, writable

    def steps(self, t, dq, tau_cmd, tau_s) -> list[Event]:
        """Process the samples that arrived together: ``t`` (n,), the signals (n, J) in
        ``joint_names`` order; one compiled call for all of them. Returns their events, in order
        (the same as ``step`` sample by sample)."""
        # C-contiguous and writable, so that every block runs the one compiled version of the kernel
        # (a read-only or strided array, a log's or a decoded message's, would compile another)
        t = np.require(t, np.float64, ("C", "W"))
        dq, tau_cmd, tau_s = (np.require(a, np.float64, ("C", "W")).reshape(t.size, -1) for a in (dq, tau_cmd, tau_s))
        return self._run(t, dq, tau_cmd, tau_s)

    def _run(self, t, dq, tau_cmd, tau_s) -> list[Event]:
        """``steps`` on C-contiguous writable float64 arrays, ``t`` (n,) and the signals (n, J)."""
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
        before = self.alarm.copy()
        args = (self.joints, self.states, self.theta, self.alarm, k0, t, self.t0, dq, tau_cmd, tau_s, o)
        if self._kernel is None:  # the first block goes through numba's dispatcher, which compiles or loads it
            changes = stream_step(*args)
            self._kernel = compiled_for(stream_step, args)
        else:
            changes = self._kernel(*args)
        self.k = k0 + t.size
        if not changes and not self.pending_iso:  # the usual sample: nothing to report
            self._keep(k0, 0, t.size, o)
            return []
        return self._events(k0, o, before)

    def _events(self, k0: int, o: np.ndarray, before: np.ndarray) -> list[Event]:
        """Keep the block's samples in the ring buffer and report its alarms, clears and isolations,
        each isolation once the history after its alarm is in the buffer (and nothing later);
        ``before`` is the joints' alarm state before the block."""
        n = o.shape[0]
        alarm = o[:, :, STAT] > o[:, :, LEVEL]
        changed = alarm.copy()
        changed[0] ^= before
        changed[1:] ^= alarm[:-1]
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
            self._keep(k0, written, row + 1, o)
            written = row + 1
            if c < change_rows.size and change_rows[c] == row:
                c += 1
                for j in np.flatnonzero(changed[row]):
                    t = float(o[row, j, T])
                    if alarm[row, j] and self.first_alarm[j] is None:
                        self.first_alarm[j] = t
                        if self.isolate_faults:
                            self.pending_iso.append((int(j), k0 + row))
                    out.append(Event(t, self.names[j], "alarm" if alarm[row, j] else "clear",
                                     {"stat": float(o[row, j, STAT]), "threshold": float(o[row, j, LEVEL]),
                                      "residual": float(o[row, j, E])}))
            if self.pending_iso:
                out += self._isolations(k0 + row)
        self._keep(k0, written, n, o)
        return out

    def _keep(self, k0: int, a: int, b: int, o: np.ndarray) -> None:
        """Rows a..b-1 of the block (samples k0 + a ...) into the ring buffer."""
        if b - a == 1:
            self.ring[(k0 + a) % self.nh] = o[a]
        elif b > a:
            self.ring[(k0 + np.arange(a, b)) % self.nh] = o[a:b]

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
                          stuck=H["stuck"][idx, j] > 0.5, Yf=Yf, brk=H["brk"][idx, j])
            out.append(Event(float(H["t"][idx[-1], j]), self.names[j], "isolation", iso.to_dict()))
        self.pending_iso = keep
        return out
