"""The detector's per-sample arithmetic, written once and compiled with numba.

The batch path (``estimator``, ``thresholds``) loops these steps over one joint's whole log; the
streaming path (``follow``) calls them for every joint at each new sample. Both therefore give
the same numbers bit for bit. One sample k of joint j goes through

- ``front_end_step``: the stick-aware regressor (Eq. 2.24–2.28 with ``friction_sign``), the
  exact FOH/ZOH recursion of the filter f(t) = α e^{−βt} (Eq. 5.6–5.13; ``filters``) on six
  channels, and r of Eq. (5.21) with the acceleration-free term of Eq. (5.10)–(5.12);
- ``predict_and_adapt``: e = r − Y_f θ̂ (Eq. 5.14, 5.21), then the adaptive law Eq. (5.22) with
  the switching σ-modification Eq. (5.23) (or the normalised law);
- ``residual_step``: the residual evaluation of ``thresholds`` (fixed, bound, adaptive dead
  zone, sliding window maximum, CUSUM).

Constants come in named tuples of scalars and per-joint arrays (``FrontEnd``, ``AdaptiveLaw``,
``ResidualTest``); the recursions' memory in named tuples of arrays indexed by joint
(``FilterState``, ``SlidingState``, ``CusumState``). The builders that fill them from the user's
settings live in ``estimator`` and ``thresholds``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

# adaptation modes (AdaptiveLaw.mode)
FROZEN, GRADIENT, NORMALIZED = 0, 1, 2
# residual-evaluation methods (ResidualTest.method)
FIXED, BOUND, ADAPTIVE, SLIDING, CUSUM = 0, 1, 2, 3, 4
METHOD_CODES = {"fixed": FIXED, "bound": BOUND, "adaptive": ADAPTIVE, "sliding": SLIDING, "cusum": CUSUM}
# the filtered channels of the front end (FilterState.y[j, channel])
R_INPUT = 0  # τ_cmd − τ_s/γ − Φσ + βM q̇ (r before the acceleration-free correction)
YF = 1  # Y_f occupies channels YF … YF + 3
STICK = 5  # 1[stuck] · nominal breakaway (the ``bound`` allowance)
N_CHANNELS = 6
MAD_TO_SIGMA = 1.2533  # σ / mean absolute deviation of a normal distribution, √(π/2)


class FrontEnd(NamedTuple):
    """Filter coefficients, stick detection and the nominal model of each joint (arrays over joints)."""

    a: float  # y[k] = b0 x[k] + (b1 x[k−1] + a y[k−1]), ``filters.coefficients``
    b0: float
    b1: float
    alpha: float
    beta: float
    stick_velocity: float
    stick_hold: float
    gear_ratio: np.ndarray  # γ
    M: np.ndarray  # motor-side inertia I_m γ
    Fc: np.ndarray
    Fs: np.ndarray
    Ftau: np.ndarray
    g1: np.ndarray
    g2: np.ndarray


class AdaptiveLaw(NamedTuple):
    """Eq. (5.22)–(5.23) discretised at the log step, per joint gains."""

    mode: int  # FROZEN, GRADIENT or NORMALIZED
    dt: float
    sigma0: float
    rate: float  # λ_n of the normalised law
    eps: float  # ε_n of the normalised law
    gamma: np.ndarray  # (J, 4) diag Γ (scaled by θ_nom² for the normalised law)
    m0: np.ndarray  # (J,) M0 of Eq. (5.23)


class ResidualTest(NamedTuple):
    """Constants of one residual-evaluation method (``thresholds.ThresholdSpec`` in samples)."""

    method: int  # FIXED, BOUND, ADAPTIVE, SLIDING or CUSUM
    value: float  # fixed level
    eps: float  # ε of the dead zones
    theta_lo: np.ndarray  # (J, 4) bound: nominal · (1 − bound_pct/100)
    theta_hi: np.ndarray  # (J, 4) bound: nominal · (1 + bound_pct/100)
    bound_frac: float  # bound_pct / 100
    delta_bar: float
    rho_c: np.ndarray  # (J,) adaptive dead zone after t_c
    t_c: np.ndarray  # (J,)
    window: int  # sliding: W samples (odd)
    guard: int  # sliding: G samples
    margin: float
    w_a: float  # innovation w = (e[k] − w_a e[k−1]) / w_b
    w_b: float
    lam: float  # cusum: baseline rate dt / baseline_s
    lam_fast: float  # cusum: baseline rate after breakaway, dt / release_tau
    cusum_guard: int  # cusum: baseline delay, samples
    hold: int  # cusum: samples after breakaway with the reversal allowance
    warmup: int  # cusum: no decision before this sample
    drift: float
    h: float
    clip: float
    stick_allow: float
    floor: np.ndarray  # (J,) floor of the scale of w


class FilterState(NamedTuple):
    y: np.ndarray  # (J, N_CHANNELS) filtered channels
    x_prev: np.ndarray  # (J, N_CHANNELS) previous inputs
    dq0: np.ndarray  # (J,) q̇ at the first sample


class SlidingState(NamedTuple):
    """Trailing window maximum by a monotone deque (capacity W + 1) fed G samples late."""

    ring: np.ndarray  # (G + 1, J) the last |e| (the guard delay)
    idx: np.ndarray  # (W + 1, J) int64 sample indices in the deque
    val: np.ndarray  # (W + 1, J) their |e|
    head: np.ndarray  # (J,) int64
    tail: np.ndarray  # (J,) int64


class CusumState(NamedTuple):
    e_prev: np.ndarray  # (J,) e[k−1] for the innovation
    mu: np.ndarray  # (J,) baseline of w
    mad: np.ndarray  # (J,) mean absolute deviation of w
    since: np.ndarray  # (J,) int64 samples since the joint last broke away
    gp: np.ndarray  # (J,) g⁺
    gm: np.ndarray  # (J,) g⁻
    ring_mu: np.ndarray  # (guard + 1, J) delayed baseline
    ring_s: np.ndarray  # (guard + 1, J) delayed scale


def filter_state(n_joints: int) -> FilterState:
    return FilterState(np.zeros((n_joints, N_CHANNELS)), np.zeros((n_joints, N_CHANNELS)), np.zeros(n_joints))


def sliding_state(test: ResidualTest, n_joints: int) -> SlidingState:
    cap = test.window + 1
    return SlidingState(np.zeros((test.guard + 1, n_joints)), np.zeros((cap, n_joints), dtype=np.int64),
                        np.zeros((cap, n_joints)), np.zeros(n_joints, dtype=np.int64), np.zeros(n_joints, dtype=np.int64))


def cusum_state(test: ResidualTest, n_joints: int) -> CusumState:
    ring = (test.cusum_guard + 1, n_joints)
    return CusumState(np.zeros(n_joints), np.zeros(n_joints), np.zeros(n_joints),
                      np.full(n_joints, test.hold + 1, dtype=np.int64), np.zeros(n_joints), np.zeros(n_joints),
                      np.zeros(ring), np.zeros(ring))


# ------------------------------------------------------------------------------------------------
# front end: regressor, filters, r

@njit(cache=True, nogil=True)
def stick_aware_sign(v, tau_cmd, x, brk, stick_velocity, stick_hold):
    """(σ, stuck): sign(q̇), or while stuck clip((τ_cmd − τ_s/γ) / breakaway, ±stick_hold)."""
    stuck = abs(v) <= stick_velocity and stick_velocity > 0
    if stuck:
        h = (tau_cmd - x) / max(brk, 1e-12)
        return min(max(h, -stick_hold), stick_hold), True
    return (1.0 if v > 0 else (-1.0 if v < 0 else 0.0)), False


@njit(cache=True, nogil=True)
def _filter_channel(fe, st, j, c, u, first):
    if first:
        st.y[j, c] = 0.0
    else:
        st.y[j, c] = fe.b0 * u + (fe.b1 * st.x_prev[j, c] + fe.a * st.y[j, c])
    st.x_prev[j, c] = u


@njit(cache=True, nogil=True)
def front_end_step(fe, st, j, k, tt, v, tau_cmd, tau_s):
    """One sample of joint j: filter the regressor channels; return (r, stuck, breakaway).

    Y_f is then ``st.y[j, YF:YF + 4]`` and the filtered stick allowance ``st.y[j, STICK]``.
    ``tt`` is the time since the first sample (k = 0), s.
    """
    M = fe.M[j]
    Fs = fe.Fs[j]
    x = tau_s / fe.gear_ratio[j]
    gl = 1.0 + fe.g1[j] * abs(x) + fe.g2[j] * x * x
    brk = gl * fe.Fc[j] + Fs
    sg, stuck = stick_aware_sign(v, tau_cmd, x, brk, fe.stick_velocity, fe.stick_hold)
    v2 = v * v
    ex = np.exp(-fe.Ftau[j] * v2) * sg
    y3 = v2 * ex
    first = k == 0
    if first:
        st.dq0[j] = v
    _filter_channel(fe, st, j, R_INPUT, tau_cmd - x - Fs * fe.Ftau[j] * y3 + fe.beta * M * v, first)
    _filter_channel(fe, st, j, YF, v, first)
    _filter_channel(fe, st, j, YF + 1, gl * sg, first)
    _filter_channel(fe, st, j, YF + 2, ex, first)
    _filter_channel(fe, st, j, YF + 3, -Fs * y3, first)
    _filter_channel(fe, st, j, STICK, brk if stuck else 0.0, first)
    # the rest of the acceleration-free term: r −= αM q̇ − αM q̇(0) e^{−βt}
    aM = fe.alpha * M
    r = st.y[j, R_INPUT] - aM * v
    d0 = aM * st.dq0[j]
    if d0 != 0.0 and fe.beta * tt < 745.0:  # e^{−βt} underflows after that
        r += d0 * np.exp(-fe.beta * tt)
    return r, stuck, brk


# ------------------------------------------------------------------------------------------------
# estimator: prediction error and adaptive law

@njit(cache=True, nogil=True)
def sigma_modification(norm, sigma0, m0):
    """σ_s(‖θ̂‖) of Eq. (5.23): 0 inside M0, rising linearly to σ0 at 2 M0."""
    if norm < m0:
        return 0.0
    if norm <= 2.0 * m0:
        return sigma0 * (norm / m0 - 1.0)
    return sigma0


@njit(cache=True, nogil=True)
def predict_and_adapt(law, theta, j, r, y0, y1, y2, y3):
    """e = r − Y_f θ̂[k] (Eq. 5.14), then θ̂[k+1] into ``theta[j]`` (Eq. 5.22–5.23); returns e."""
    th0, th1, th2, th3 = theta[j, 0], theta[j, 1], theta[j, 2], theta[j, 3]
    e = r - (y0 * th0 + y1 * th1 + y2 * th2 + y3 * th3)
    if law.mode == FROZEN:
        return e
    sig = sigma_modification((th0 * th0 + th1 * th1 + th2 * th2 + th3 * th3) ** 0.5, law.sigma0, law.m0[j])
    g0, g1, g2, g3 = law.gamma[j, 0], law.gamma[j, 1], law.gamma[j, 2], law.gamma[j, 3]
    dt = law.dt
    if law.mode == NORMALIZED:  # θ̇ = λ Γ Yᵀe/(ε + YΓYᵀ) − λ σ_s θ̂ (leakage not scaled by Γ)
        scale = dt * law.rate / (law.eps + g0 * y0 * y0 + g1 * y1 * y1 + g2 * y2 * y2 + g3 * y3 * y3)
        leak = 1.0 - dt * law.rate * sig
        theta[j, 0] = leak * th0 + g0 * scale * y0 * e
        theta[j, 1] = leak * th1 + g1 * scale * y1 * e
        theta[j, 2] = leak * th2 + g2 * scale * y2 * e
        theta[j, 3] = leak * th3 + g3 * scale * y3 * e
    else:  # Eq. (5.22): θ̇ = Γ Yᵀ e − Γ σ_s θ̂, forward Euler
        theta[j, 0] = th0 + g0 * dt * (y0 * e - sig * th0)
        theta[j, 1] = th1 + g1 * dt * (y1 * e - sig * th1)
        theta[j, 2] = th2 + g2 * dt * (y2 * e - sig * th2)
        theta[j, 3] = th3 + g3 * dt * (y3 * e - sig * th3)
    return e


# ------------------------------------------------------------------------------------------------
# residual evaluation

@njit(cache=True, nogil=True)
def bound_level(test, j, yf, theta, stick_f):
    """ρ = Σ_c |Y_f,c| max(|θ_lo,c − θ̂_c|, |θ_hi,c − θ̂_c|) + δ̄ + ε (+ the stick allowance), App. 2 Eq. (2.9)."""
    level = test.delta_bar + test.eps
    for c in range(4):
        th = theta[c]
        level += abs(yf[c]) * max(abs(test.theta_lo[j, c] - th), abs(test.theta_hi[j, c] - th))
    return level + test.bound_frac * stick_f


@njit(cache=True, nogil=True)
def sliding_level(test, st, j, k, ae):
    """margin · max(|e|[k−G−W+1 … k−G]) + ε once k ≥ W + G, else |e| + ε (Remark 7)."""
    cap = test.window + 1
    g = test.guard
    st.ring[k % (g + 1), j] = ae
    level = ae + test.eps
    if k >= g:
        kin = k - g
        vin = st.ring[kin % (g + 1), j]
        while st.tail[j] > st.head[j] and st.val[(st.tail[j] - 1) % cap, j] <= vin:
            st.tail[j] -= 1
        st.idx[st.tail[j] % cap, j] = kin
        st.val[st.tail[j] % cap, j] = vin
        st.tail[j] += 1
        while st.idx[st.head[j] % cap, j] <= kin - test.window:
            st.head[j] += 1
        if k >= test.window + g:
            level = test.margin * st.val[st.head[j] % cap, j] + test.eps
    return level


@njit(cache=True, nogil=True)
def innovation_sample(e, e_prev, w_a, w_b):
    """w = (e[k] − a e[k−1]) / (b0 + b1): the filter of Eq. (5.6) undone, one step."""
    return (e - w_a * e_prev) / w_b


@njit(cache=True, nogil=True)
def cusum_stat(test, st, j, k, e, stuck, brk):
    """max(g⁺, g⁻) of the two-sided CUSUM on the normalised innovation (``thresholds``).

    Baseline μ and scale s are exponentially weighted (λ), read ``cusum_guard`` samples late so a
    fault does not pull them before it is detected. While the joint sticks, and for ``hold``
    samples after it breaks away, μ follows fast (λ_fast) and only deviations beyond
    2·allow × the nominal breakaway accumulate: at every reversal the unfiltered residual steps by
    twice the friction error, which is not a fault. While stuck, the stick model explains up to
    the nominal breakaway; only the excess beyond ``allow`` × breakaway accumulates (a
    free-swinging joint at rest is found when its command exceeds what friction could hold).
    """
    x = innovation_sample(e, st.e_prev[j], test.w_a, test.w_b) if k > 0 else 0.0
    st.e_prev[j] = e
    if stuck:
        st.since[j] = 0
    else:
        st.since[j] += 1
    quiet = st.since[j] <= test.hold and not stuck
    mu = st.mu[j]
    if stuck:
        pass  # the baseline describes sliding friction: frozen while stuck
    elif quiet:
        mu = mu + test.lam_fast * (x - mu)
    else:
        mu = mu + test.lam * (x - mu)
        st.mad[j] = st.mad[j] + test.lam * (abs(x - mu) - st.mad[j])
    st.mu[j] = mu
    g = test.cusum_guard
    st.ring_mu[k % (g + 1), j] = mu
    st.ring_s[k % (g + 1), j] = st.mad[j] * MAD_TO_SIGMA
    i = (k - g) % (g + 1) if k >= g else 0
    mud = mu if quiet else st.ring_mu[i, j]  # during a reversal the delayed baseline must not lag
    sd = max(st.ring_s[i, j], test.floor[j])
    if stuck:  # stuck: only torque beyond (1 + allow) × the nominal breakaway counts
        ex = abs(x) - test.stick_allow * brk
        z = 0.0 if ex <= 0 else (ex if x > 0 else -ex) / sd
    elif quiet:  # just broke away: the residual may step by up to 2·allow × breakaway
        d = x - mud
        ex = abs(d) - 2.0 * test.stick_allow * brk
        z = 0.0 if ex <= 0 else (ex if d > 0 else -ex) / sd
    else:
        z = (x - mud) / sd
    if z > test.clip:
        z = test.clip
    elif z < -test.clip:
        z = -test.clip
    if k < test.warmup:
        z = 0.0
    if st.since[j] == 1:  # breakaway: the sliding statistic starts afresh
        st.gp[j] = 0.0
        st.gm[j] = 0.0
    st.gp[j] = max(0.0, st.gp[j] + z - test.drift)
    st.gm[j] = max(0.0, st.gm[j] - z - test.drift)
    return max(st.gm[j], st.gp[j])


@njit(cache=True, nogil=True)
def residual_step(test, sl, cs, j, k, tt, e, yf, theta, stick_f, stuck, brk):
    """(stat, level) of sample k of joint j; alarm = stat > level. ``yf``, ``theta``: Y_f and θ̂[k]."""
    ae = abs(e)
    if test.method == FIXED:
        return ae, test.value
    if test.method == BOUND:
        return ae, bound_level(test, j, yf, theta, stick_f)
    if test.method == ADAPTIVE:  # Eq. (5.44)
        return ae, (ae + test.eps if tt <= test.t_c[j] else test.rho_c[j])
    if test.method == SLIDING:
        return ae, sliding_level(test, sl, j, k, ae)
    return cusum_stat(test, cs, j, k, e, stuck, brk), test.h
