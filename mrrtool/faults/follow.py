"""Streaming detection (``detect-faults --follow``): the same pipeline as ``detector.detect``,
one sample at a time, for every joint at once (numpy over joints), so alarms can be reported
while a robot runs.

Each step updates the exact FOH filter recursions of ``filters.lowpass`` (the same coefficients,
so batch and stream agree to rounding), the adaptive law Eq. (5.22)–(5.23) (same update as the
kernel), and the residual evaluation: ``fixed``, ``bound``, ``adaptive`` and ``cusum`` are causal
recursions; ``sliding`` keeps a monotone deque for the trailing window maximum. The step ``dt``
is taken from the first two samples. The per-sample arithmetic is one compiled kernel
(``_stream_kernel``), a few microseconds for a 6-joint robot. After an alarm the last seconds are kept in a ring buffer
and ``isolation.isolate`` classifies the fault once the isolation window has passed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import BadInput
from ..robot import RobotModel
from ._stream_kernel import step_kernel
from .detector import perturbed_theta
from .estimator import EstimatorSettings, m0_for
from .filters import coefficients
from .isolation import isolate
from .thresholds import JointCalibration, ThresholdSpec

HISTORY_S = 2.5  # ring buffer for isolation (history fit 2 s + search + window)


@dataclass
class Event:
    t: float
    joint: str
    event: str  # "alarm" | "clear" | "isolation"
    data: dict

    def to_dict(self):
        return {"t": self.t, "joint": self.joint, "event": self.event, **self.data}


class StreamingDetector:
    def __init__(self, robot: RobotModel, joint_names, estimator: EstimatorSettings | None = None,
                 threshold: ThresholdSpec | None = None, calibration: dict[str, JointCalibration] | None = None,
                 theta0_pct: float = 0.0, isolate_faults: bool = True):
        self.robot = robot.for_joints(tuple(joint_names))
        self.names = self.robot.joint_names
        self.est = estimator or EstimatorSettings()
        if self.est.estimator == "centralized":
            raise BadInput("--follow supports the distributed and nominal estimators (centralized needs batch δ_f)")
        self.thr = threshold or ThresholdSpec()
        self.cal = calibration or {}
        if self.thr.method == "adaptive":
            missing = [n for n in self.names if n not in self.cal]
            if missing:
                raise BadInput(f"--threshold adaptive needs calibration for joints {missing}")
        J = len(self.names)
        js = self.robot.joints
        self.nom = np.array([j.friction.theta for j in js])  # (J, 4)
        self.tmax = np.array([j.torque_limit for j in js])
        self.theta = np.array([perturbed_theta(j.friction, theta0_pct) for j in js])
        self.theta0 = self.theta.copy()
        gam = np.broadcast_to(np.asarray(self.est.gamma, dtype=float), (J, 4)).copy()
        if self.est.adaptation == "normalized":
            gam = gam * np.where(self.nom != 0, self.nom, 1.0) ** 2
        self.gam = gam
        self.m0 = np.array([m0_for(j.friction, self.est) for j in js])
        self.isolate_faults = isolate_faults
        self.k = 0
        self.dt = None
        self.events: list[Event] = []
        self.alarm = np.zeros(J, bool)
        self.first_alarm = [None] * J
        self.pending_iso: list[tuple[int, int]] = []  # (joint, k_alarm)

    # -- set-up on the second sample (dt known) --
    def _init(self, dt: float):
        J = len(self.names)
        est, thr = self.est, self.thr
        self.dt = dt
        b0, b1, a = coefficients(est.alpha, est.beta, dt, est.hold)
        bw0, bw1, aw = coefficients(est.alpha, est.beta, dt, "foh")
        win = max(1, int(round(thr.window / dt)))
        win += 1 - win % 2
        guard = max(0, int(round(thr.guard / dt)))
        g_c = max(1, int(round(thr.cusum_guard / dt)))
        method = {"fixed": 0, "bound": 1, "adaptive": 2, "sliding": 3, "cusum": 4}[thr.method]
        adapt = 0 if est.estimator == "nominal" else (2 if est.adaptation == "normalized" else 1)
        self.P = np.array([a, b0, b1, aw, bw0, bw1, est.alpha, est.beta, adapt, est.sigma0, est.normalized_rate,
                           est.normalized_eps, est.stick_velocity, est.stick_hold, method,
                           thr.value if thr.value is not None else 0.0, thr.eps, thr.bound_pct, thr.delta_bar,
                           thr.margin, thr.drift, thr.h, thr.clip, int(round(thr.warmup / dt)),
                           int(round(thr.release_s / dt)), min(1.0, dt / thr.baseline_s),
                           min(1.0, dt / thr.release_tau), g_c, win, guard, 0.0, dt, thr.stick_allow])
        js = self.robot.joints
        self.nomp = np.column_stack([self.nom, [j.gear_ratio for j in js], [j.M for j in js],
                                     [j.friction.g1 for j in js], [j.friction.g2 for j in js], self.m0])
        cal = self.cal
        self.rho_c = np.array([cal[n].rho_c if n in cal else np.inf for n in self.names])
        self.t_c = np.array([cal[n].t_c if n in cal else 0.0 for n in self.names])
        self.floor = np.array([max(thr.min_scale, (cal[n].scale or 0.0) if n in cal else 0.0) for n in self.names])
        self.y = np.zeros((J, 8))
        self.x_prev = np.zeros((J, 8))
        self.dq0 = np.zeros(J)
        self.e_prev = np.zeros(J)
        self.cs = np.zeros((J, 6))
        self.ring_mu = np.zeros((g_c + 1, J))
        self.ring_s = np.zeros((g_c + 1, J))
        self.ae_ring = np.zeros((guard + 1, J))
        self.dq_idx = np.zeros((win + 1, J), dtype=np.int64)
        self.dq_val = np.zeros((win + 1, J))
        self.dq_head = np.zeros(J, dtype=np.int64)
        self.dq_tail = np.zeros(J, dtype=np.int64)
        self.o_e, self.o_stat, self.o_level, self.o_r = (np.zeros(J) for _ in range(4))
        self.o_yf = np.zeros((J, 4))
        self.o_th = np.zeros((J, 4))
        nh = int(round(HISTORY_S / dt))
        self.hist = {k: np.zeros((nh, J)) for k in ("t", "r", "tau_cmd", "tau_s", "dq", "e")}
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
        step_kernel(k, t - self.t0, dq, tau_cmd, tau_s, self.P, self.nomp, self.gam, self.rho_c, self.t_c,
                    self.floor, self.y, self.x_prev, self.theta, self.dq0, self.e_prev, self.cs, self.ring_mu,
                    self.ring_s, self.ae_ring, self.dq_idx, self.dq_val, self.dq_head, self.dq_tail,
                    self.o_e, self.o_stat, self.o_level, self.o_r, self.o_yf, self.o_th)
        i = k % self.nh
        H = self.hist
        H["t"][i] = t
        H["r"][i] = self.o_r
        H["tau_cmd"][i] = tau_cmd
        H["tau_s"][i] = tau_s
        H["dq"][i] = dq
        H["e"][i] = self.o_e
        H["Yf"][i] = self.o_yf
        H["theta"][i] = self.o_th
        alarm = self.o_stat > self.o_level
        out = []
        if (alarm != self.alarm).any():
            for j in np.flatnonzero(alarm != self.alarm):
                kind = "alarm" if alarm[j] else "clear"
                if alarm[j] and self.first_alarm[j] is None:
                    self.first_alarm[j] = t
                    if self.isolate_faults:
                        self.pending_iso.append((j, k))
                out.append(Event(float(t), self.names[j], kind, {"stat": float(self.o_stat[j]),
                                                                 "threshold": float(self.o_level[j]),
                                                                 "residual": float(self.o_e[j])}))
            self.alarm = alarm
        if self.pending_iso:
            out += self._isolations(k)
        return out

    def _breakaway(self, j, tau_s):
        from ..friction import g_load

        jt = self.robot.joints[j]
        return g_load(tau_s, jt.gear_ratio, jt.friction.g1, jt.friction.g2) * jt.friction.Fc + jt.friction.Fs

    def _isolations(self, k) -> list[Event]:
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
                          self.est.alpha, self.est.beta, self.dt,
                          stuck=np.abs(H["dq"][idx, j]) <= self.est.stick_velocity, Yf=Yf,
                          brk=self._breakaway(j, H["tau_s"][idx, j]))
            out.append(Event(float(H["t"][idx[-1], j]), self.names[j], "isolation", iso.to_dict()))
        self.pending_iso = keep
        return out
