"""Fault isolation: which fault of Eq. (5.1), (5.4) explains the residual after an alarm?
(Beyond the thesis, which detects but does not isolate; docs/design.md, Departures from the thesis.)

Under hypothesis H the fault signal ζ_H = τ_cmd − τ_act,H is known up to the onset T_f (and ϑ):

    free-swinging  ζ = τ_cmd                                  (τ_act = 0)
    saturated      ζ = τ_cmd − L sign(τ_cmd(T_f)), 0 < L ≤ τ_max fitted   (τ_act stuck at a level)
    ramp           ζ = ϑ (t − T_f), ϑ fitted (either sign)     (τ_act = τ_cmd − ϑ(t − T_f))

(the thesis's ramp [M q̈ + N] = ϑ t read as a drift from T_f; docs/design.md, Interpretations of
the thesis)

With θ̂ frozen just before the alarm, e(t) ≈ c0 + c1 (t − T_f) − Y_f(t) θ̃ + f * ζ_H (Eq. 5.16:
e = −Y_f θ̃ + ζ_f; the frozen estimate's error θ̃ is fitted on the ``history`` seconds before the
search window and its −Y_f θ̃ removed, since it changes with the motion after a fault). For each
H and each T_f on a 1 ms grid before the alarm the least-squares fit is computed over
[alarm − pre, alarm + window]; hypotheses are compared by BIC (ramp and saturated have one more
parameter than free-swinging, which is saturated with L = 0). ``confidence`` is the BIC weight of
the winner; if even the winner explains less than ``min_explained`` of the residual's deviation from the linear baseline,
the answer is ``unknown``. The fit stops where the joint sticks (|q̇| ≤ the estimator's stick
velocity): a free-swinging joint soon comes to rest, and at rest its friction is indeterminate.
Coming to rest while the command exceeds 1.2 × the nominal breakaway is itself evidence of lost
torque: a ``ramp`` verdict is then changed to ``free-swinging`` if that fit also explains the
residual (``min_explained``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .filters import lowpass

HYPOTHESES = ("free-swinging", "saturated", "ramp")


@dataclass(frozen=True)
class Isolation:
    fault_type: str
    confidence: float
    onset_s: float | None
    explained: float
    ramp_rate: float | None = None
    saturation_level: float | None = None

    def to_dict(self):
        return {"fault_type": self.fault_type, "confidence": self.confidence, "onset_s": self.onset_s,
                "explained": self.explained, "ramp_rate": self.ramp_rate, "saturation_level": self.saturation_level}


def isolate(t, e_frozen, tau_cmd, k_alarm: int, torque_max: float, alpha: float, beta: float, dt: float,
            window: float = 0.05, search: float = 0.08, pre: float = 0.05, min_explained: float = 0.7,
            stuck=None, Yf=None, history: float = 2.0, brk=None) -> Isolation:
    """Classify the fault behind an alarm at sample ``k_alarm`` (see module docstring).

    e_frozen : (N,) residual recomputed with θ̂ frozen before the alarm; tau_cmd : (N,) N·m.
    """
    n = t.size
    kw = max(3, int(round(window / dt)))
    ks = max(1, int(round(search / dt)))
    kp = max(2, int(round(pre / dt)))
    k_end = min(n, k_alarm + kw + 1)
    k_lo = max(0, k_alarm - ks - kp)
    if stuck is not None:  # a stuck joint's friction is indeterminate: fit only until it sticks
        st = stuck[k_lo:k_end]
        into = np.flatnonzero(st[1:] & ~st[:-1]) + 1  # transitions into sticking
        into = into[into > kp + 2]
        if into.size:
            k_end = k_lo + int(into[0])
    # kinematic evidence: the joint came to rest right after the fault although the command exceeds
    # what friction can hold (1.2 × nominal breakaway): the actuator delivers no torque
    stopped_loaded = (stuck is not None and brk is not None and k_end < min(n, k_alarm + kw + 1)
                      and abs(tau_cmd[k_end]) > 1.2 * brk[k_end])
    seg_t = t[k_lo:k_end]
    seg_e = e_frozen[k_lo:k_end]
    seg_u = tau_cmd[k_lo:k_end]
    m = seg_t.size
    if Yf is not None:  # −Y_f θ̃: the frozen estimate's own error changes with the motion after a fault;
        # θ̃ (all four) is fitted on the fault-free history before the search window and removed
        kh = max(0, k_lo - int(round(history / dt)))
        if k_lo - kh > 20:
            H = np.column_stack([np.ones(k_lo - kh), Yf[kh:k_lo]])
            coef, *_ = np.linalg.lstsq(H, e_frozen[kh:k_lo], rcond=None)
            seg_e = seg_e - Yf[k_lo:k_end] @ coef[1:]
    if m < 6:
        return Isolation("unknown", 0.0, None, 0.0)
    best: dict[str, tuple] = {}
    base_rss = None
    onsets = range(max(k_lo + 1, k_alarm - ks), min(k_alarm, k_end - 3) + 1)
    for kf in onsets:
        j = kf - k_lo
        tau = seg_t - seg_t[j]
        A0 = np.column_stack([np.ones(m), tau])
        if base_rss is None:
            coef, *_ = np.linalg.lstsq(A0, seg_e, rcond=None)
            base_rss = float(np.sum((seg_e - A0 @ coef) ** 2))
        step = (np.arange(m) >= j).astype(float)
        sign = np.sign(seg_u[j]) or 1.0
        for h in HYPOTHESES:
            if h == "free-swinging":
                zeta = seg_u * step
            elif h == "saturated":
                zeta = (seg_u - torque_max * sign) * step
            else:
                zeta = tau * step
            zf = np.zeros(m)  # the fault starts AT t_j (a jump, not a ramp-in from t_{j-1})
            zf[j:] = lowpass(zeta[j:], alpha, beta, dt, "foh")
            if h == "saturated":  # τ_act = L sign(τ_cmd(T_f)), the level L fitted (0 < L ≤ τ_max)
                zc = np.zeros(m)
                zc[j:] = lowpass(seg_u[j:], alpha, beta, dt, "foh")
                zs = np.zeros(m)
                zs[j:] = lowpass(np.full(m - j, sign), alpha, beta, dt, "foh")
                A = np.column_stack([A0, -zs])
                coef, *_ = np.linalg.lstsq(A, seg_e - zc, rcond=None)
                level = float(np.clip(coef[-1], 0.0, torque_max))
                coef0, *_ = np.linalg.lstsq(A0, seg_e - zc + level * zs, rcond=None)
                rss = float(np.sum((seg_e - zc + level * zs - A0 @ coef0) ** 2))
                extra = level
            elif h == "ramp":
                A = np.column_stack([A0, zf])
                coef, *_ = np.linalg.lstsq(A, seg_e, rcond=None)
                rss = float(np.sum((seg_e - A @ coef) ** 2))
                extra = float(coef[-1])
            else:
                coef, *_ = np.linalg.lstsq(A0, seg_e - zf, rcond=None)
                rss = float(np.sum((seg_e - zf - A0 @ coef) ** 2))
                extra = None
            if h not in best or rss < best[h][0]:
                best[h] = (rss, kf, extra)
    n_par = {"free-swinging": 3, "saturated": 4, "ramp": 4}  # c0, c1, T_f (+ L or ϑ)
    tiny = 1e-30 + 1e-12 * (base_rss or 0.0)
    bic = {h: m * np.log(best[h][0] / m + tiny) + n_par[h] * np.log(m) for h in HYPOTHESES}
    bmin = min(bic.values())
    weights = {h: np.exp(-0.5 * (bic[h] - bmin)) for h in HYPOTHESES}
    total = sum(weights.values())
    winner = min(bic, key=lambda h: bic[h])
    if winner == "saturated" and best["saturated"][2] < 0.25 * abs(tau_cmd[best["saturated"][1]]):
        winner = "free-swinging"  # stuck at ≈ 0: that is a free-swinging joint
        weights[winner] += weights["saturated"]
        weights["saturated"] = 0.0
    free_ok = base_rss and base_rss > 0 and 1.0 - best["free-swinging"][0] / base_rss >= min_explained
    if stopped_loaded and winner == "ramp" and free_ok:
        winner = "free-swinging"
        weights[winner] += weights["ramp"]
        weights["ramp"] = 0.0
    rss, kf, extra = best[winner]
    explained = 1.0 - rss / base_rss if base_rss and base_rss > 0 else 0.0
    conf = float(weights[winner] / total)
    if explained < min_explained:
        return Isolation("unknown", float(1.0 - explained), float(t[kf]), float(max(explained, 0.0)))
    return Isolation(winner, conf, float(t[kf]), float(explained), extra if winner == "ramp" else None,
                     extra if winner == "saturated" else None)
