"""Streaming detection (``detect-faults --follow``): the same pipeline as ``detector.detect``,
one sample at a time, for every joint at once (numpy over joints), so alarms can be reported
while a robot runs.

Each step updates the exact FOH filter recursions of ``filters.lowpass`` (the same coefficients,
so batch and stream agree to rounding), the adaptive law Eq. (5.22)–(5.23) (same update as the
kernel), and the residual evaluation: ``fixed``, ``bound``, ``adaptive`` and ``cusum`` are causal
recursions; ``sliding`` keeps a monotone deque for the trailing window maximum. The step ``dt``
is taken from the first two samples. After an alarm the last seconds are kept in a ring buffer
and ``isolation.isolate`` classifies the fault once the isolation window has passed.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import numpy as np

from ..errors import BadInput
from ..friction import g_load
from ..robot import RobotModel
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
        self.gamma_ratio = np.array([j.gear_ratio for j in js])
        self.M = np.array([j.M for j in js])
        self.nom = np.array([j.friction.theta for j in js])  # (J, 4)
        self.g1 = np.array([j.friction.g1 for j in js])
        self.g2 = np.array([j.friction.g2 for j in js])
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
        self.dt = dt
        b0, b1, a = coefficients(self.est.alpha, self.est.beta, dt, self.est.hold)
        self.b0, self.b1, self.a = b0, b1, a
        self.bw0, self.bw1, self.aw = coefficients(self.est.alpha, self.est.beta, dt, "foh")
        self.y = np.zeros((J, 8))  # filtered [tau_cmd, u, Y0..Y3, dq, breakaway while stuck]
        self.x_prev = self._x0
        self.win = max(1, int(round(self.thr.window / dt)))
        if self.win % 2 == 0:
            self.win += 1
        self.guard = max(0, int(round(self.thr.guard / dt)))
        self.deques = [collections.deque() for _ in range(J)]
        self.ae_hist = collections.deque(maxlen=self.guard + 1)
        self.lam = min(1.0, dt / self.thr.baseline_s)
        self.g_cusum = max(1, int(round(self.thr.guard / dt)))
        self.mu = None
        self.mad = None
        self.lam_fast = min(1.0, dt / self.thr.release_tau)
        self.hold = int(round(self.thr.release_s / dt))
        self.e_prev = np.zeros(J)
        self.gp = np.zeros(J)
        self.gm = np.zeros(J)
        nh = int(round(HISTORY_S / dt))
        self.hist = {k: np.zeros((nh, J)) for k in ("t", "r", "tau_cmd", "dq", "e")}
        self.hist["Yf"] = np.zeros((nh, J, 4))
        self.hist["theta"] = np.zeros((nh, J, 4))
        self.nh = nh

    def _inputs(self, dq, tau_cmd, tau_s):
        """Per-joint [tau_cmd, u, Y0..Y3, dq] with the stick-aware sign (estimator.friction_sign)."""
        B, Fc, Fs, Ft = self.nom.T
        s = np.sign(dq)
        gl = g_load(tau_s, self.gamma_ratio, self.g1, self.g2)
        if self.est.stick_velocity > 0:
            stick = np.abs(dq) <= self.est.stick_velocity
            if stick.any():
                brk = gl * Fc + Fs
                hold = np.clip((tau_cmd - tau_s / self.gamma_ratio) / np.maximum(brk, 1e-12), -self.est.stick_hold, self.est.stick_hold)
                s = np.where(stick, hold, s)
        dq2 = dq * dq
        ex = np.exp(-Ft * dq2)
        Y = np.stack([dq, gl * s, ex * s, -Fs * dq2 * ex * s], axis=1)
        phi = Fs * Ft * dq2 * ex
        u = tau_s / self.gamma_ratio + phi * s
        stuck = np.abs(dq) <= self.est.stick_velocity
        brk = stuck * (gl * Fc + Fs)
        return np.column_stack([tau_cmd, u, Y, dq, brk])

    def step(self, t: float, dq, tau_cmd, tau_s) -> list[Event]:
        """Process one sample (arrays over joints); returns the events it raised."""
        dq = np.asarray(dq, float)
        tau_cmd = np.asarray(tau_cmd, float)
        tau_s = np.asarray(tau_s, float)
        x = self._inputs(dq, tau_cmd, tau_s)
        out: list[Event] = []
        if self.k == 0:
            self.t0 = t
            self._x0 = x
            self._dq0 = dq.copy()
            self._pending_first = (t, x, dq, tau_cmd)
            self.k = 1
            return out
        if self.k == 1:
            self._init(t - self.t0)
            # replay sample 0 (filters start at 0)
            t_first, x_first, dq_first, tc_first = self._pending_first
            self.y[:] = 0.0
            self.x_prev = x_first
            out += self._after_filter(0, t_first, dq_first, tc_first)
        kk = self.k
        self.y = self.a * self.y + self.b0 * x + self.b1 * self.x_prev
        self.x_prev = x
        out += self._after_filter(kk, t, dq, tau_cmd)
        self.k += 1
        return out

    def _after_filter(self, k, t, dq, tau_cmd) -> list[Event]:
        est, thr = self.est, self.thr
        al, be = est.alpha, est.beta
        tt = t - self.t0
        accel = self.M * (al * dq - be * self.y[:, 6] - al * math.exp(-be * tt) * self._dq0)
        r = self.y[:, 0] - self.y[:, 1] - accel
        Yf = self.y[:, 2:6]
        th = self.theta
        e = r - np.einsum("jk,jk->j", Yf, th)
        # ring buffer (before the update: θ̂ used for e[k])
        i = k % self.nh
        H = self.hist
        H["t"][i] = t
        H["r"][i] = r
        H["tau_cmd"][i] = tau_cmd
        H["dq"][i] = dq
        H["e"][i] = e
        H["Yf"][i] = Yf
        H["theta"][i] = th
        # adaptive law (same update as estimator._adapt_py)
        if est.estimator != "nominal":
            norm = np.sqrt(np.sum(th * th, axis=1))
            sig = np.where(norm < self.m0, 0.0, np.where(norm <= 2 * self.m0, est.sigma0 * (norm / self.m0 - 1), est.sigma0))
            if est.adaptation == "normalized":
                scale = self.dt * est.normalized_rate / (est.normalized_eps + np.sum(self.gam * Yf * Yf, axis=1))
                self.theta = (1 - self.dt * est.normalized_rate * sig)[:, None] * th + self.gam * (scale * e)[:, None] * Yf
            else:
                self.theta = th + self.gam * self.dt * (Yf * e[:, None] - sig[:, None] * th)
        stat, level = self._evaluate(k, tt, e, Yf, th, np.abs(dq) <= est.stick_velocity)
        alarm = stat > level
        out = []
        for j in np.flatnonzero(alarm != self.alarm):
            kind = "alarm" if alarm[j] else "clear"
            if alarm[j] and self.first_alarm[j] is None:
                self.first_alarm[j] = t
                if self.isolate_faults:
                    self.pending_iso.append((j, k))
            out.append(Event(float(t), self.names[j], kind, {"stat": float(stat[j]), "threshold": float(level[j]),
                                                             "residual": float(e[j])}))
        self.alarm = alarm
        if self.pending_iso:
            out += self._isolations(k)
        self.e_prev = e
        return out

    def _evaluate(self, k, tt, e, Yf, th, stuck):
        thr = self.thr
        ae = np.abs(e)
        if thr.method == "fixed":
            return ae, np.full_like(ae, thr.value)
        if thr.method == "bound":
            lo = self.nom * (1 - thr.bound_pct / 100)
            hi = self.nom * (1 + thr.bound_pct / 100)
            width = np.maximum(np.abs(lo - th), np.abs(hi - th))
            return ae, (np.sum(np.abs(Yf) * width, axis=1) + thr.delta_bar + thr.eps
                        + thr.bound_pct / 100 * self.y[:, 7])
        if thr.method == "adaptive":
            rc = np.array([self.cal[n].rho_c for n in self.names])
            tc = np.array([self.cal[n].t_c for n in self.names])
            return ae, np.where(tt <= tc, ae + thr.eps, rc)
        if thr.method == "sliding":
            # trailing window [k-g-w+1, k-g] of |e|; deque holds (index, value), decreasing values
            self.ae_hist.append((k, ae.copy()))
            level = ae + thr.eps
            if len(self.ae_hist) == self.ae_hist.maxlen:
                kin, vin = self.ae_hist[0]
                for j, dqe in enumerate(self.deques):
                    while dqe and dqe[-1][1] <= vin[j]:
                        dqe.pop()
                    dqe.append((kin, vin[j]))
                    while dqe[0][0] <= kin - self.win:
                        dqe.popleft()
                if k >= self.win + self.guard:
                    level = np.array([thr.margin * dqe[0][1] + thr.eps for dqe in self.deques])
            return ae, level
        # cusum: the recursion of thresholds._cusum_py, vectorised over joints
        w = (e - self.aw * self.e_prev) / (self.bw0 + self.bw1) if k > 0 else np.zeros_like(e)
        if self.mu is None:
            self.mu = w.copy()
            self.mad = np.zeros_like(w)
            self.since = np.full(e.size, self.hold + 1)
            self.ring_mu = np.zeros((self.g_cusum + 1, e.size))
            self.ring_s = np.zeros((self.g_cusum + 1, e.size))
        self.since = np.where(stuck, 0, self.since + 1)
        quiet = self.since <= self.hold
        self.mu = np.where(quiet, self.mu + self.lam_fast * (w - self.mu), self.mu + self.lam * (w - self.mu))
        self.mad = np.where(quiet, self.mad, self.mad + self.lam * (np.abs(w - self.mu) - self.mad))
        i = k % (self.g_cusum + 1)
        self.ring_mu[i] = self.mu
        self.ring_s[i] = self.mad * 1.2533
        j = (k - self.g_cusum) % (self.g_cusum + 1) if k >= self.g_cusum else 0
        mud = np.where(quiet, self.mu, self.ring_mu[j])
        floor = np.array([max(thr.min_scale, (self.cal[n].scale or 0) if n in self.cal else 0) for n in self.names])
        sd = np.maximum(self.ring_s[j], floor)
        z = np.clip((w - mud) / sd, -thr.clip, thr.clip)
        reset = quiet | (k < int(round(thr.warmup / self.dt)))
        z = np.where(reset, 0.0, z)
        self.gp = np.where(reset, 0.0, self.gp)
        self.gm = np.where(reset, 0.0, self.gm)
        self.gp = np.maximum(0, self.gp + z - thr.drift)
        self.gm = np.maximum(0, self.gm - z - thr.drift)
        return np.maximum(self.gp, self.gm), np.full_like(z, thr.h)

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
                          stuck=np.abs(H["dq"][idx, j]) <= self.est.stick_velocity, Yf=Yf)
            out.append(Event(float(H["t"][idx[-1], j]), self.names[j], "isolation", iso.to_dict()))
        self.pending_iso = keep
        return out
