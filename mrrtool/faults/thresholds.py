"""Residual evaluation: when is e(t) a fault? SPEC §3.5, Eq. (5.18)–(5.20), (5.44), Remark 7,
Appendix 2 Eq. (2.9), and a CUSUM change detector (sec. 5.4 names it; the thesis does not build it).

Every method returns ``stat`` (the quantity tested) and ``threshold`` series; alarm = stat > threshold.

- ``bound``: stat = |e|, ρ(t) = Σ_j |Y_f,j| max(|θ_lo,j − θ̂_j|, |θ_hi,j − θ̂_j|) + δ̄ + ε, App. 2 Eq. (2.9),
  with θ_lo/hi = nominal · (1 ∓ bound_pct/100) unless given.
- ``adaptive``: Eq. (5.44): ϱ = |e| + ε for t ≤ tc, ρc after (ρc, tc from ``calibrate``).
- ``sliding``: Remark 7: ρ(t) = margin · max |e| over the trailing window [t − G − W, t − G] (+ ε),
  active once a whole window has been seen (before: |e| + ε as in Eq. 5.44). The guard G keeps a
  fault's own onset out of its threshold. Longer W → fewer false alarms.
- ``fixed:VALUE``: ρ = VALUE (N·m, filtered torque).
- ``cusum``: two-sided CUSUM on the normalised *innovation* of e. The filtered residual obeys
  e[k] = a e[k−1] + b u[k] (a = e^{−βh}); w = (e[k] − a e[k−1]) / b recovers the unfiltered
  prediction error u, in which a fault is a *step* of size ζ rather than a slow rise. w is centred
  and scaled by exponentially weighted mean and mean-absolute-deviation (time constant
  ``baseline_s``, delayed by the guard), n = clip((w − μ)/s, ±clip), and
  g⁺ = max(0, g⁺ + n − ν), g⁻ = max(0, g⁻ − n − ν); stat = max(g⁺, g⁻), threshold = h.
  While the joint sticks, and for ``release_s`` after it breaks away, only deviations beyond a
  multiple of the nominal breakaway count and the baseline re-learns fast: at each reversal w steps
  by twice the friction error (see ``_cusum_py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import UsageError
from .filters import coefficients

METHODS = ("bound", "adaptive", "sliding", "fixed", "cusum")


@dataclass(frozen=True)
class ThresholdSpec:
    """Residual-evaluation settings (defaults documented in the module docstring)."""

    method: str = "sliding"
    value: float | None = None  # fixed
    eps: float = 5e-5  # ε of Eq. (5.44): allowance for one-sample discretisation mismatch, N·m filtered
    bound_pct: float = 50.0  # bound: θ within nominal ± this %
    delta_bar: float = 0.0  # bound: |δ_f| allowance in the distributed case
    window: float = 10.0  # sliding: W, s
    guard: float = 0.2  # sliding: G, s (cusum has its own cusum_guard)
    margin: float = 1.5  # sliding: factor on the window maximum
    drift: float = 2.0  # cusum: ν (in units of the residual scale)
    h: float = 20.0  # cusum: decision threshold
    baseline_s: float = 2.0  # cusum: time constant of the mean/scale tracker, s
    min_scale: float = 1e-4  # cusum: floor of the scale of w (N·m, unfiltered)
    clip: float = 10.0  # cusum: |n| clipped here (one-sample spikes cannot alarm alone)
    warmup: float = 2.0  # cusum: no decision before this time, s (baseline learning)
    release_s: float = 0.15  # cusum: no decision while stuck and this long after breakaway, s
    release_tau: float = 0.02  # cusum: baseline time constant during that time, s
    cusum_guard: float = 0.05  # cusum: delay of the baseline, s (must be < release_s)
    stick_allow: float = 0.5  # cusum: while stuck, torque beyond (1 + this) × nominal breakaway is a fault

    def __post_init__(self):
        if self.method not in METHODS:
            raise UsageError(f"--threshold must be one of bound, adaptive, sliding, fixed:VALUE, cusum; got {self.method!r}")
        if self.method == "fixed" and (self.value is None or not self.value > 0):
            raise UsageError(f"--threshold fixed:VALUE needs a positive VALUE (N·m), got {self.value!r}")

    @property
    def label(self) -> str:
        return f"fixed:{self.value:g}" if self.method == "fixed" else self.method

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def parse_threshold(text: str, **overrides) -> ThresholdSpec:
    """``bound|adaptive|sliding|cusum|fixed:VALUE`` → ThresholdSpec."""
    text = text.strip()
    if text.startswith("fixed"):
        _, _, val = text.partition(":")
        try:
            value = float(val)
        except ValueError:
            raise UsageError(f"--threshold {text}: expected fixed:VALUE with VALUE a number (N·m), e.g. fixed:2e-4") from None
        return ThresholdSpec(method="fixed", value=value, **overrides)
    return ThresholdSpec(method=text, **overrides)


@dataclass(frozen=True)
class JointCalibration:
    """ρc, tc of Eq. (5.44) for one joint, and the CUSUM scale, measured on a fault-free run."""

    rho_c: float
    t_c: float
    scale: float | None = None

    def to_dict(self):
        return {"rho_c": self.rho_c, "t_c": self.t_c, "scale": self.scale}


def evaluate(spec: ThresholdSpec, t: np.ndarray, e: np.ndarray, dt: float, Yf=None, theta=None, nominal=None,
             calibration: JointCalibration | None = None, alpha: float = 1.0, beta: float = 10.0,
             joint: str = "", stuck=None, stick_f=None, brk=None) -> tuple[np.ndarray, np.ndarray]:
    """(stat, threshold) series for one joint's residual e (see module docstring).

    ``stuck`` (bool) and ``stick_f`` (filtered breakaway while stuck) come from
    ``estimator.joint_regression``: ``bound`` adds bound_pct % of ``stick_f`` (the hold friction
    is as uncertain as the parameters), ``cusum`` does not accumulate while the joint sticks.
    """
    ae = np.abs(e)
    tt = t - t[0]
    if spec.method == "fixed":
        return ae, np.full_like(e, spec.value)
    if spec.method == "bound":
        theta_lo = nominal * (1 - spec.bound_pct / 100.0)
        theta_hi = nominal * (1 + spec.bound_pct / 100.0)
        rho = np.full(e.shape, spec.delta_bar + spec.eps)
        for c in range(4):  # column by column: Y_f is a strided view, θ̂ may be a broadcast
            th = theta[:, c]
            width = np.maximum(np.abs(theta_lo[c] - th), np.abs(theta_hi[c] - th))
            rho += np.abs(Yf[:, c]) * width
        if stick_f is not None:
            rho = rho + spec.bound_pct / 100.0 * stick_f
        return ae, rho
    if spec.method == "adaptive":
        if calibration is None:
            raise UsageError(f"--threshold adaptive needs ρc and tc for joint {joint}: run "
                             "`mrrtool detect-faults calibrate FAULT_FREE_LOG -o thresholds.json` and pass --calibration")
        thr = np.where(tt <= calibration.t_c, ae + spec.eps, calibration.rho_c)
        return ae, thr
    if spec.method == "sliding":
        return ae, sliding_threshold(ae, tt, dt, spec)
    return cusum(e, dt, spec, alpha, beta, calibration, stuck, brk)


def sliding_threshold(ae: np.ndarray, tt: np.ndarray, dt: float, spec: ThresholdSpec) -> np.ndarray:
    """ρ[k] = margin · max(|e|[k−G−W+1 … k−G]) + ε once k ≥ W + G, else |e| + ε (Remark 7)."""
    w = max(1, int(round(spec.window / dt)))
    g = max(0, int(round(spec.guard / dt)))
    if w % 2 == 0:
        w += 1
    out = np.empty(ae.size)
    trailing_max_kernel(np.ascontiguousarray(ae), w, g, spec.margin, spec.eps, out)
    return out


def _trailing_max_py(ae, w, g, margin, eps, out):
    """Monotone-deque running maximum (O(N)); the same recursion as the streaming kernel."""
    n = ae.shape[0]
    cap = w + 1
    idx = np.empty(cap, dtype=np.int64)
    val = np.empty(cap)
    head = 0
    tail = 0
    for k in range(n):
        level = ae[k] + eps
        if k >= g:
            kin = k - g
            vin = ae[kin]
            while tail > head and val[(tail - 1) % cap] <= vin:
                tail -= 1
            idx[tail % cap] = kin
            val[tail % cap] = vin
            tail += 1
            while idx[head % cap] <= kin - w:
                head += 1
            if k >= w + g:
                level = margin * val[head % cap] + eps
        out[k] = level


def innovation(e: np.ndarray, dt: float, alpha: float, beta: float) -> np.ndarray:
    """w[k] = (e[k] − a e[k−1]) / (b0 + b1): the filter of Eq. (5.6) undone (one-step), N·m."""
    b0, b1, a = coefficients(alpha, beta, dt, "foh")
    w = np.empty_like(e)
    w[0] = 0.0
    w[1:] = (e[1:] - a * e[:-1]) / (b0 + b1)
    return w


def cusum(e: np.ndarray, dt: float, spec: ThresholdSpec, alpha: float, beta: float,
          calibration: JointCalibration | None = None, stuck=None, brk=None) -> tuple[np.ndarray, np.ndarray]:
    """Two-sided CUSUM on the normalised innovation (module docstring), one pass of ``cusum_kernel``."""
    w = innovation(e, dt, alpha, beta)
    floor = spec.min_scale
    if calibration is not None and calibration.scale:
        floor = max(floor, calibration.scale)
    st = np.zeros(e.size, dtype=np.bool_) if stuck is None else np.ascontiguousarray(stuck, dtype=np.bool_)
    bk = np.zeros(e.size) if brk is None else np.ascontiguousarray(brk, dtype=np.float64)
    stat = cusum_kernel(w, st, bk, spec.stick_allow, min(1.0, dt / spec.baseline_s), min(1.0, dt / spec.release_tau),
                        max(1, int(round(spec.cusum_guard / dt))), int(round(spec.release_s / dt)),
                        int(round(spec.warmup / dt)), spec.drift, spec.clip, floor)
    return stat, np.full_like(e, spec.h)


def _cusum_py(w, stuck, brk, allow, lam, lam_fast, guard, hold, warmup, drift, clip, floor):
    """CUSUM recursion. Baseline μ and scale s are exponentially weighted (λ), read ``guard`` samples
    late so a fault does not pull them before it is detected. While the joint sticks, and for
    ``hold`` samples after it breaks away, μ follows fast (λ_fast) and only deviations beyond
    2·allow × the nominal breakaway accumulate: at every reversal the unfiltered residual steps by
    twice the friction error, which is not a fault. While stuck, the stick
    model explains up to the nominal breakaway; only the excess beyond ``allow`` × breakaway more
    accumulates (a free-swinging joint at rest is found when its command exceeds what friction
    could hold)."""
    n = w.shape[0]
    out = np.empty(n)
    ring_mu = np.empty(guard + 1)
    ring_s = np.empty(guard + 1)
    mu = w[0]
    mad = 0.0
    gp = 0.0
    gm = 0.0
    since = hold + 1  # samples since the joint last broke away
    for k in range(n):
        x = w[k]
        if stuck[k]:
            since = 0
        else:
            since += 1
        quiet = since <= hold and not stuck[k]
        if stuck[k]:
            pass  # the baseline describes sliding friction: frozen while stuck
        elif quiet:
            mu = mu + lam_fast * (x - mu)
        else:
            mu = mu + lam * (x - mu)
            mad = mad + lam * (abs(x - mu) - mad)
        i = k % (guard + 1)
        ring_mu[i] = mu
        ring_s[i] = mad * 1.2533
        if k >= guard:
            j = (k - guard) % (guard + 1)
            mud = ring_mu[j]
            sd = ring_s[j]
        else:
            mud = ring_mu[0]
            sd = ring_s[0]
        if quiet:  # during a reversal the guard-delayed baseline must not lag: use the current one
            mud = mu
        sd = max(sd, floor)
        if stuck[k]:  # stuck: only torque beyond (1 + allow) × the nominal breakaway counts
            ex = abs(x) - allow * brk[k]
            z = 0.0 if ex <= 0 else (ex if x > 0 else -ex) / sd
        elif quiet:  # just broke away: the residual may step by up to 2·allow × breakaway
            d = x - mud
            ex = abs(d) - 2.0 * allow * brk[k]
            z = 0.0 if ex <= 0 else (ex if d > 0 else -ex) / sd
        else:
            z = (x - mud) / sd
        if z > clip:
            z = clip
        elif z < -clip:
            z = -clip
        if k < warmup:
            z = 0.0
        if since == 1:  # breakaway: the sliding statistic starts afresh
            gp = 0.0
            gm = 0.0
        gp = max(0.0, gp + z - drift)
        gm = max(0.0, gm - z - drift)
        out[k] = max(gm, gp)
    return out


try:
    from numba import njit

    cusum_kernel = njit(cache=True, nogil=True)(_cusum_py)
    trailing_max_kernel = njit(cache=True, nogil=True)(_trailing_max_py)
except ImportError:  # pragma: no cover
    cusum_kernel = _cusum_py
    trailing_max_kernel = _trailing_max_py


def alarm_episodes(alarm: np.ndarray) -> np.ndarray:
    """Indices where an alarm episode starts (rising edges)."""
    a = alarm.astype(np.int8)
    starts = np.flatnonzero(np.diff(a, prepend=0) == 1)
    return starts


__all__ = ["METHODS", "JointCalibration", "ThresholdSpec", "alarm_episodes", "evaluate", "parse_threshold"]
