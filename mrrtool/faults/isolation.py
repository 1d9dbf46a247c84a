"""Fault isolation by hypothesis test: which fault of Eq. (5.1), (5.4) explains the residual after
an alarm? (Beyond the thesis, which detects but does not isolate; docs/design.md, Fault isolation
and drift detection.)

Under hypothesis H the fault signal ζ_H = τ_cmd − τ_act,H is known up to the change time T_f:

    free-swinging  ζ = τ_cmd                                  (τ_act = 0; no free parameter)
    saturated      ζ = τ_cmd − L sign(τ_cmd(T_f)), 0 < L ≤ τ_max fitted   (τ_act stuck at a level)
    ramp           ζ = ϑ (t − T_f), ϑ fitted (either sign)     (τ_act = τ_cmd − ϑ(t − T_f))

(the thesis's ramp [M q̈ + N] = ϑ t read as a drift from T_f; docs/design.md, Interpretations of
the thesis)

With θ̂ frozen just before the alarm, e(t) ≈ c0 + c1 (t − T_f) − Y_f(t) θ̃ + f * ζ_H (Eq. 5.16:
e = −Y_f θ̃ + ζ_f; the frozen estimate's error θ̃ is fitted on the ``history`` seconds before the
search window and its −Y_f θ̃ removed, since it changes with the motion after a fault). The
change time is estimated with the fault: for each H and each T_f in the ``search`` seconds before
the alarm (a 5 ms grid, refined to the sample around the best) the least-squares fit is computed
over [alarm − search − pre, alarm + window]. When the joint slides at the alarm, the fault
signal enters only where it slides (at rest the stick model takes the applied torque as held by
friction, so ζ · 1[sliding] is filtered), and what the stuck samples put into e — a command
beyond the breakaway drives it whatever the fault — is taken out before the fit
(``_sliding_part``): a fault that begins while the joint rests at a reversal is then fitted like
one that begins while it slides, and the test window ends where the joint comes to rest after
it first slid. When the joint rests at the alarm, that is the evidence: e is fitted as it is,
ζ on every sample, the window cut where the joint came to rest. The hypotheses are compared
by BIC (c0, c1, T_f, and L or ϑ: free-swinging has one free parameter fewer); ``confidence`` is
the BIC weight of the winner, and every hypothesis's evidence (BIC, weight, explained fraction,
change time, parameter) is reported with the runner-up. If even the winner explains less than
``min_explained`` of the residual's deviation from the linear baseline, the answer is
``unknown``. Readings decide between hypotheses that the samples cannot tell apart (``HOLD`` =
1.2: the most a nominal breakaway may be exceeded while friction holds the joint):

- (sliding at the alarm) the joint must rest where it rested: a fit under which the delivered
  torque, τ_cmd − ζ_H, less the load τ_s/γ exceeds HOLD × breakaway on a stuck sample (before
  the change: the command itself) would have moved it. If the best fit does, the hypotheses are
  compared again on their best fits that keep the joint at rest, and another one that wins there
  (and explains the residual) is the answer (a ramp that began at a reversal and a level reached
  at the breakaway fit the sliding samples alike, since the controller's command follows the
  ramp);
- a level stuck at ≈ 0 (L < 0.25 |τ_cmd(T_f)|) is a free-swinging joint;
- when the joint came to rest within the fit, a ramp steep enough to remove the whole command
  within ``INSTANT_S`` (10 ms), or a ramp that would still leave the joint more than HOLD × its
  nominal breakaway when it came to rest, is a free-swinging joint seen through too few sliding
  samples — if free-swinging explains the residual too;
- a joint at rest at the alarm since (almost) the change time, with a command beyond HOLD × its
  nominal breakaway, receives no torque: free-swinging, whatever the residual's shape (it has
  next to no sliding samples to show one).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .filters import lowpass

HYPOTHESES = ("free-swinging", "saturated", "ramp")
N_PARAMETERS = {"free-swinging": 3, "saturated": 4, "ramp": 4}  # c0, c1, T_f (+ L or ϑ)
COARSE_S = 0.005  # grid of the change-time search before refinement
INSTANT_S = 0.01  # a ramp that removes the whole command within this time is a step
HOLD = 1.2  # × the nominal breakaway: the most friction holds a joint at rest against


@dataclass(frozen=True)
class Isolation:
    """Which fault explains a joint's residual after its first alarm (module docstring).

    Attributes
    ----------
    fault_type : str
        ``free-swinging``, ``saturated``, ``ramp`` or ``unknown``.
    confidence : float
        BIC weight of the winning hypothesis, in [0, 1]; for ``unknown``, 1 − the share the
        best hypothesis explains (0 when the segment was too short to test).
    onset_s : float or None
        Estimated change time T_f, s on the log's time base; None when not tested.
    explained : float
        Share of the residual's deviation from the linear baseline the winner explains.
    ramp_rate : float or None
        ``ramp``: the fitted ϑ, N·m/s (motor side); else None.
    saturation_level : float or None
        ``saturated``: the level L the actuator is stuck at, N·m (motor side); else None.
    runner_up : str or None
        The next hypothesis (for ``unknown``: the best one that explained too little).
    evidence : dict
        Per hypothesis: ``bic``, ``weight``, ``explained``, ``onset_s``, ``parameter``.
    """

    fault_type: str
    confidence: float
    onset_s: float | None
    explained: float
    ramp_rate: float | None = None
    saturation_level: float | None = None
    runner_up: str | None = None
    evidence: dict = field(default_factory=dict)  # hypothesis → bic, weight, explained, onset_s, parameter

    def to_dict(self):
        return {"fault_type": self.fault_type, "confidence": self.confidence, "onset_s": self.onset_s,
                "explained": self.explained, "ramp_rate": self.ramp_rate, "saturation_level": self.saturation_level,
                "runner_up": self.runner_up, "evidence": self.evidence}


def _fit(h: str, j: int, seg_e, seg_u, tau, live, torque_max: float, alpha: float, beta: float, dt: float,
         rest=None, rows=slice(None)):
    """(rss, parameter, rests) of hypothesis ``h`` with the fault starting at sample ``j`` of the
    segment, least squares over the samples ``rows`` (default all). While the joint sticks, the estimator's stick model
    takes the applied torque as held by friction, so the fault signal enters the residual only
    where the joint slides (``live``, bool): ζ · 1[sliding] is filtered (and ``seg_e`` carries
    only the sliding samples' inputs, ``_sliding_part``). ``rests``: the torque the hypothesis
    delivers, τ_cmd − ζ, less the load τ_s/γ stays within ``rest = (stuck, load, hold)``'s hold
    on every stuck sample (always True without ``rest``)."""
    m = seg_e.size
    sign = np.sign(seg_u[j]) or 1.0  # sign(τ_cmd(T_f))
    raw = seg_u
    seg_u = seg_u * live
    A0 = np.column_stack([np.ones(m), tau])
    if h == "free-swinging":
        cols, target, extra = A0, seg_e - _filtered(seg_u, j, alpha, beta, dt), None
    elif h == "ramp":
        cols, target = np.column_stack([A0, _filtered(tau * live, j, alpha, beta, dt)]), seg_e
        extra = 0.0
    else:  # τ_act = L sign(τ_cmd(T_f)), the level L fitted (0 < L ≤ τ_max)
        zc = _filtered(seg_u, j, alpha, beta, dt)
        zs = _filtered(np.where(live, sign, 0.0), j, alpha, beta, dt)
        coef, *_ = np.linalg.lstsq(np.column_stack([A0, -zs])[rows], (seg_e - zc)[rows], rcond=None)
        extra = float(np.clip(coef[-1], 0.0, torque_max))
        cols, target = A0, seg_e - zc + extra * zs
    coef, *_ = np.linalg.lstsq(cols[rows], target[rows], rcond=None)
    rss = float(np.sum((target[rows] - cols[rows] @ coef) ** 2))
    if h == "ramp":
        extra = float(coef[-1])
    if rest is None:
        return rss, extra, True
    held, load, hold = rest
    delivered = np.array(raw, dtype=float)  # τ_act under h: τ_cmd until the change
    if extra is None:  # free-swinging
        delivered[j:] = 0.0
    elif h == "ramp":
        delivered[j:] -= extra * tau[j:]
    else:
        delivered[j:] = extra * sign
    return rss, extra, bool(np.all(np.abs(delivered - load)[held] <= hold[held]))


def _sliding_part(e, sliding, beta: float, dt: float):
    """The residual less the response of the filter to its inputs at the stuck samples.

    While the joint sticks, the stick model takes the applied torque as held by friction up to
    the breakaway; a command beyond it still drives e (by the excess, whatever the fault), and
    the filter carries that into the first sliding samples as a decay e^{−βt} no hypothesis
    describes (a fault that begins at rest, e.g. at a reversal). With a = e^{−βh}, the input of
    sample k is e[k] − a e[k−1]; kept only where the joint slides, the recursion gives the part
    of e the hypotheses explain (``_fit`` filters ζ · 1[sliding])."""
    if sliding.all():
        return e
    a = float(np.exp(-beta * dt))
    out = np.empty(e.size)
    out[0] = e[0]
    for k in range(1, e.size):
        out[k] = a * out[k - 1] + (e[k] - a * e[k - 1] if sliding[k] else 0.0)
    return out


def _filtered(x, j: int, alpha: float, beta: float, dt: float):
    """f * (x · 1[k ≥ j]): the fault starts AT sample j (a jump, not a ramp-in from j − 1), held
    over each step as the drive holds it (ZOH, as ``steps.front_end_step`` takes the command where
    the joint slides; the hypotheses' ζ enter only there)."""
    out = np.zeros(x.size)
    out[j:] = lowpass(x[j:], alpha, beta, dt, "zoh")
    return out


def span(k_alarm: int, n: int, dt: float, window: float = 0.05, search: float = 0.5, pre: float = 0.05,
         history: float = 2.0) -> tuple[int, int]:
    """(first, end): the samples of an N-sample log that ``isolate`` reads for an alarm at
    ``k_alarm`` with the same settings — the history before the search window, up to the end of
    the isolation window. Isolating on these samples alone gives the same result."""
    kw, kp = max(3, int(round(window / dt))), max(2, int(round(pre / dt)))
    ks = max(1, int(round(search / dt)))
    return max(0, k_alarm - ks - kp - int(round(history / dt))), min(n, k_alarm + kw + 1)


def isolate(t, e_frozen, tau_cmd, k_alarm: int, torque_max: float, alpha: float, beta: float, dt: float,
            window: float = 0.05, search: float = 0.5, local: float = 0.02, pre: float = 0.05,
            min_explained: float = 0.7, stuck=None, Yf=None, history: float = 2.0, brk=None,
            load=None) -> Isolation:
    """Classify the fault behind an alarm at sample ``k_alarm`` and estimate its change time
    (see module docstring).

    e_frozen : (N,) residual recomputed with θ̂ frozen before the alarm; tau_cmd : (N,) N·m;
    stuck : (N,) bool, the joint at rest; Yf : (N, 4) the filtered regressor; brk : (N,) the
    nominal breakaway, N·m; load : (N,) τ_s/γ, N·m (default 0). ``search``: how far before the alarm the change time may lie;
    ``local``: the half-width of the change-time search of the final test, s.
    """
    n = t.size
    kw, kp = max(3, int(round(window / dt))), max(2, int(round(pre / dt)))
    ks, kl = max(1, int(round(search / dt))), max(1, int(round(local / dt)))
    k_end = min(n, k_alarm + kw + 1)
    k_lo = max(0, k_alarm - ks - kp)
    if k_end - k_lo < 6:
        return Isolation("unknown", 0.0, None, 0.0)
    e = np.array(e_frozen[k_lo:k_end], dtype=float)
    if Yf is not None:  # −Y_f θ̃: θ̃ (all four) fitted on the fault-free history before the segment and removed
        kh = max(0, k_lo - int(round(history / dt)))
        hist = np.arange(kh, k_lo)
        if stuck is not None:
            hist = hist[~np.asarray(stuck[kh:k_lo], dtype=bool)]
        if hist.size > 20:
            H = np.column_stack([np.ones(hist.size), Yf[hist]])
            coef, *_ = np.linalg.lstsq(H, e_frozen[hist], rcond=None)
            e -= Yf[k_lo:k_end] @ coef[1:]
    u, seg_t = tau_cmd[k_lo:k_end], t[k_lo:k_end]
    # 1. the change time: the best fit of any hypothesis within ``search`` before the alarm (the
    # fault signal enters the residual only where the joint slides)
    live = np.ones(e.size, dtype=bool) if stuck is None else ~np.asarray(stuck[k_lo:k_end], dtype=bool)
    resting_alarm = not live[k_alarm - k_lo]
    if live.sum() < 6:
        live[:] = True
    # at rest at the alarm, the evidence is what the stuck samples put in e (a command beyond the
    # breakaway): e as it is, the change time fitted on the sliding samples
    rows = live if resting_alarm else slice(None)
    if not resting_alarm:
        e = _sliding_part(e, live, beta, dt)
    rest = None  # where the joint rested, the torque a hypothesis delivers must be one friction held
    if stuck is not None and brk is not None and not resting_alarm:
        rest = (np.asarray(stuck[k_lo:k_end], dtype=bool), np.zeros(e.size) if load is None else load[k_lo:k_end],
                HOLD * np.asarray(brk[k_lo:k_end]))
    fits = _search(e, u, seg_t, live, range(max(1, k_alarm - ks - k_lo), max(1, min(k_alarm, k_end - 3) - k_lo) + 1),
                   torque_max, alpha, beta, dt, rest, rows)
    bic, *_ = _compare(fits, e, seg_t, rows)
    best = min(bic, key=lambda h: bic[h])
    resting = {h: f[3] for h, f in fits.items() if f[3] is not None}
    if _moves(fits[best]) and resting:  # the best fit would have moved the joint where it rested
        rbic, *_ = _compare(resting, e, seg_t, rows)
        alt = min(rbic, key=lambda h: rbic[h])
        if alt != best:
            best, fits[alt] = alt, (*resting[alt], resting[alt])
    k_hat = k_lo + fits[best][1]
    # 2. the test: around the change time, up to where the joint comes to rest
    k_lo2 = max(k_lo, k_hat - kl - kp)
    k_end2 = k_end
    if stuck is not None:
        st = np.asarray(stuck[k_hat + 3:k_end], dtype=bool)
        if resting_alarm:  # where it came to rest
            stops = np.flatnonzero(st[1:] & ~st[:-1]) + 1
            if st.size and st[0]:
                stops = np.concatenate([[0], stops])
        else:  # sliding at the alarm: a joint at rest at the change (a reversal) is cut once it slid
            moves = np.flatnonzero(~st)
            stops = np.flatnonzero(st[moves[0]:]) + moves[0] if moves.size else moves
        if stops.size:
            k_end2 = k_hat + 3 + int(stops[0])
    # kinematic evidence: the joint came to rest although the command exceeds what friction can
    # hold (HOLD × nominal breakaway): the actuator delivers no torque
    stopped_loaded = (brk is not None and k_end2 < k_end and abs(tau_cmd[k_end2]) > HOLD * brk[k_end2])
    a, b = k_lo2 - k_lo, k_end2 - k_lo
    e2, u2, t2 = e[a:b], u[a:b], seg_t[a:b]
    onsets = range(max(1, k_hat - kl - k_lo2), max(1, min(k_hat + kl, k_alarm, k_end2 - 3) - k_lo2) + 1)
    live2 = np.ones(b - a, dtype=bool) if resting_alarm else live[a:b]  # at rest: ζ on every sample
    fits = _search(e2, u2, t2, live2, onsets, torque_max, alpha, beta, dt,
                   None if rest is None else tuple(x[a:b] for x in rest))
    bic, weights, explained = _compare(fits, e2, t2)
    evidence = {h: {"bic": bic[h], "weight": weights[h], "explained": max(explained[h], 0.0),
                    "onset_s": float(t2[fits[h][1]]), "parameter": fits[h][2]} for h in HYPOTHESES}
    best = min(bic, key=lambda h: bic[h])
    resting = {h: f[3] for h, f in fits.items() if f[3] is not None}
    if _moves(fits[best]) and resting:  # the best fit would have moved the joint where it rested
        rbic, _, rexplained = _compare(resting, e2, t2)
        alt = min(rbic, key=lambda h: rbic[h])
        if alt != best and rexplained[alt] >= min_explained:
            best = alt
            fits[best], bic[best], explained[best] = (*resting[best], resting[best]), rbic[best], rexplained[best]
            evidence[best].update(bic=bic[best], explained=max(explained[best], 0.0),
                                  onset_s=float(t2[fits[best][1]]), parameter=fits[best][2])
            for h in HYPOTHESES:
                if h != best and _moves(fits[h]):
                    weights[best] += weights[h]
                    weights[h] = 0.0
            evidence.update({h: dict(evidence[h], weight=weights[h]) for h in HYPOTHESES})
    winner = best
    free_ok = explained["free-swinging"] >= min_explained
    if best == "saturated" and fits["saturated"][2] < 0.25 * abs(u2[fits["saturated"][1]]):
        winner = "free-swinging"  # stuck at ≈ 0: that is a free-swinging joint
    elif best == "ramp" and free_ok:
        rate, jr = fits["ramp"][2], fits["ramp"][1]
        left = abs(tau_cmd[k_end2] - rate * (t[k_end2] - t2[jr])) if k_end2 < k_end else 0.0
        if k_end2 < k_end and ((stopped_loaded and left > HOLD * brk[k_end2]) or abs(rate) * INSTANT_S >= abs(u2[jr])):
            winner = "free-swinging"  # a drift that removes the whole command at once is a loss of torque
    rested = (stuck is not None and brk is not None and bool(stuck[k_alarm]) and k_end2 - k_hat < kw
              and abs(tau_cmd[k_alarm]) > HOLD * brk[k_alarm])
    if rested:  # at rest since the change, with a command friction cannot hold: no torque arrives
        winner = "free-swinging"
        for h in ("ramp", "saturated") if best == "ramp" else ():
            weights[winner] += weights[h]
            weights[h] = 0.0
    if winner != best:  # the reading moves the loser's weight to the winner
        weights[winner] += weights[best]
        weights[best] = 0.0
    others = sorted((h for h in HYPOTHESES if h != winner), key=lambda h: -weights[h])
    _, jw, extra, _ = fits[winner]
    if explained[winner] < min_explained and not rested:
        return Isolation("unknown", float(1.0 - max(explained[winner], 0.0)), float(t2[jw]),
                         float(max(explained[winner], 0.0)), runner_up=winner, evidence=evidence)
    return Isolation(winner, float(weights[winner]), float(t2[jw]), float(explained[winner]),
                     extra if winner == "ramp" else None, extra if winner == "saturated" else None,
                     runner_up=others[0], evidence=evidence)


def _search(e, u, t, live, onsets: range, torque_max: float, alpha: float, beta: float, dt: float,
            rest=None, rows=slice(None)) -> dict[str, tuple]:
    """Per hypothesis (rss, onset sample, parameter, resting) of the best change time in
    ``onsets``: a ``COARSE_S`` grid, then every sample around its best. ``resting``: (rss, onset,
    parameter) of the best change time under which the joint rests where it rested (``_fit``), or
    None if there is none."""
    coarse = max(1, int(round(COARSE_S / dt)))
    lo, hi = onsets.start, max(onsets.start, onsets.stop - 1)
    best = {}
    for h in HYPOTHESES:
        def fit(j, h=h):
            return _fit(h, j, e, u, t - t[j], live, torque_max, alpha, beta, dt, rest, rows)

        scores = {j: fit(j) for j in range(lo, hi + 1, coarse)}

        def best_of(keep, scores=scores, fit=fit):
            if not any(keep(s) for s in scores.values()):
                return None
            j0 = min((j for j in scores if keep(scores[j])), key=lambda j: scores[j][0])
            scores.update({j: fit(j) for j in range(max(lo, j0 - coarse + 1), min(hi, j0 + coarse - 1) + 1)
                           if j not in scores})
            return min((j for j in scores if keep(scores[j])), key=lambda j: scores[j][0])
        jb, jr = best_of(lambda s: True), best_of(lambda s: s[2])
        best[h] = (scores[jb][0], jb, scores[jb][1], None if jr is None else (scores[jr][0], jr, scores[jr][1]))
    return best


def _moves(fit: tuple) -> bool:
    """Whether a fit of ``_search`` (rss, onset, parameter, resting) moves the joint where it
    rested: its best change time is not its best resting one."""
    return fit[3] is None or fit[3][1] != fit[1]


def _compare(fits: dict[str, tuple], e, t, rows=slice(None)) -> tuple[dict, dict, dict]:
    """(BIC, BIC weight, explained fraction) per hypothesis of ``fits`` over the samples ``rows``;
    explained is relative to the residual's deviation from a straight line (no fault)."""
    A0 = np.column_stack([np.ones(e.size), t - t[0]])[rows]
    coef, *_ = np.linalg.lstsq(A0, e[rows], rcond=None)
    base_rss = float(np.sum((e[rows] - A0 @ coef) ** 2))
    m = A0.shape[0]
    tiny = 1e-30 + 1e-12 * base_rss
    bic = {h: float(m * np.log(fits[h][0] / m + tiny) + N_PARAMETERS[h] * np.log(m)) for h in fits}
    bmin = min(bic.values())
    raw = {h: float(np.exp(-0.5 * (bic[h] - bmin))) for h in fits}
    total = sum(raw.values())
    explained = {h: (1.0 - fits[h][0] / base_rss) if base_rss > 0 else 0.0 for h in fits}
    return bic, {h: v / total for h, v in raw.items()}, explained
