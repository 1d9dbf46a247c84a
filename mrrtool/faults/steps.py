"""The detector's per-sample arithmetic, written once and compiled with numba.

The batch path (``estimator``, ``thresholds``) loops these steps over one joint's whole log; the
streaming path (``stream``) calls them for every joint at each new sample. Both therefore give
the same numbers bit for bit. One sample k of joint j goes through

- ``front_end_step``: the stick-aware regressor (Eq. 2.24–2.28 with ``friction_sign``), the
  exact FOH/ZOH recursion of the filter f(t) = α e^{−βt} (Eq. 5.6–5.13; ``filters``) on six
  channels (the command taken as held by the drive while the joint slides), and r of Eq. (5.21)
  with the acceleration-free term of Eq. (5.10)–(5.12);
- ``predict_and_adapt``: e = r − Y_f θ̂ (Eq. 5.14, 5.21), then the adaptive law Eq. (5.22) with
  the switching σ-modification Eq. (5.23) (or the normalised law);
- ``residual_step``: the residual evaluation of ``thresholds`` (fixed, bound, adaptive dead
  zone, sliding window maximum, CUSUM, CUSUM with the slope GLR).

Each step works on one joint. Its constants are a named tuple of scalars (``FrontEnd``,
``AdaptiveLaw``, ``ResidualTest``); its scalar memory a named tuple passed in and returned
(``FilterMemory``, θ̂ as a 4-tuple, ``ResidualMemory``), so a batch loop keeps it in registers;
only the windows of past samples are arrays (``ResidualBuffers``). (Arrays inside the constants'
tuples would cost numba a reference count per access, several times the arithmetic.) The
builders that fill the constants from the user's settings live in ``estimator`` and
``thresholds``.

The steps are inlined into the loops that call them (numba's ``inline="always"``): a call to a
compiled function that takes the buffers' arrays costs a reference count per array, more than
the arithmetic of most steps. The glr's baseline model and slope scan (``glr_drift_stat``) take
their state (one float64 array, ``GlrLayout``, with an int64 view, the counters and the fits'
solutions) by pointer instead: the arrays themselves, inside their branches and loops, keep
numba from pairing up the reference counts of *every* array of the buffers at every sample.
Their fits are queued and solved side by side (``fit_pending``), in the order of operations of
one solve, so the result is the same to the bit. ``residual_step``, the run-time choice of method used by the
streaming detector and ``thresholds.evaluate``, is a plain call: inlined, it would bring all six
methods' code into every loop that uses it.
"""

from __future__ import annotations

from math import sqrt
from typing import NamedTuple

import numpy as np
from llvmlite import ir
from numba import carray, types
from numba.extending import intrinsic

from ..jit import njit

# adaptation modes (AdaptiveLaw.mode)
FROZEN, GRADIENT, NORMALIZED, RLS = 0, 1, 2, 3
# residual-evaluation methods (ResidualTest.method)
FIXED, BOUND, ADAPTIVE, SLIDING, CUSUM, GLR = 0, 1, 2, 3, 4, 5
METHOD_CODES = {"fixed": FIXED, "bound": BOUND, "adaptive": ADAPTIVE, "sliding": SLIDING, "cusum": CUSUM, "glr": GLR}
# the filtered channels of the front end (FilterMemory.y[channel])
R_INPUT = 0  # τ_cmd − τ_s/γ − Φσ + βM q̇ (r before the acceleration-free correction)
YF = 1  # Y_f occupies channels YF … YF + 3
STICK = 5  # 1[stuck] · nominal breakaway (the ``bound`` allowance)
MAD_TO_SIGMA = 1.2533  # σ / mean absolute deviation of a normal distribution, √(π/2)
GLR_FLOOR = 0.01  # glr: floor of the residual scale as a fraction of the nominal breakaway
FIT_LANES = 64  # glr: baseline fits solved together (``fit_pending``)


class FrontEnd(NamedTuple):
    """Filter coefficients, stick detection and the nominal model of one joint."""

    a: float  # y[k] = b0 x[k] + (b1 x[k−1] + a y[k−1]), ``filters.coefficients``
    b0: float
    b1: float
    alpha: float
    beta: float
    stick_velocity: float
    stick_hold: float
    gear_ratio: float  # γ
    M: float  # motor-side inertia I_m γ
    Fc: float
    Fs: float
    Ftau: float
    g1: float
    g2: float


class AdaptiveLaw(NamedTuple):
    """Eq. (5.22)–(5.23) of one joint, discretised at the log step."""

    mode: int  # FROZEN, GRADIENT, NORMALIZED or RLS
    dt: float
    sigma0: float
    rate: float  # λ_n of the normalised law
    eps: float  # ε_n of the normalised law
    gamma: tuple[float, float, float, float]  # diag Γ (scaled by θ_nom² for the normalised law)
    m0: float  # M0 of Eq. (5.23)
    scale: tuple[float, float, float, float]  # rls: parameter scales (θ_nom), P is in θ_j / scale_j
    forget: float  # rls: forgetting factor λ per sample
    p_max: float  # rls: bound on trace P (forgetting stops there)
    P: np.ndarray  # (4, 4) rls: the covariance, updated in place (a fresh law per pass; unused otherwise)


class ResidualTest(NamedTuple):
    """Constants of one residual-evaluation method for one joint (``thresholds.ThresholdSpec`` in samples)."""

    method: int  # FIXED, BOUND, ADAPTIVE, SLIDING, CUSUM or GLR
    value: float  # fixed level
    eps: float  # ε of the dead zones
    theta_lo: tuple[float, float, float, float]  # bound: nominal · (1 − bound_pct/100)
    theta_hi: tuple[float, float, float, float]  # bound: nominal · (1 + bound_pct/100)
    bound_frac: float  # bound_pct / 100
    delta_bar: float
    rho_c: float  # adaptive dead zone after t_c
    t_c: float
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
    floor: float  # floor of the scale of w
    glr_h: float  # glr: decision threshold of the slope statistic
    glr_stride: int  # glr: a candidate change time every this many samples
    glr_slots: int  # glr: candidates kept (window / stride)
    glr_delay: int  # glr: the baseline model is read this many samples late (the window)
    glr_lam: float  # glr: forgetting factor of the baseline model, 1 − dt / baseline_s
    glr_warmup: int  # glr: no slope decision before this sample (the baseline model is learning)


class FilterMemory(NamedTuple):
    """The filter recursion of one joint: channels R_INPUT, Y_f (4), STICK."""

    y: tuple[float, float, float, float, float, float]  # filtered channels
    u: tuple[float, float, float, float, float, float]  # their inputs at the previous sample
    dq0: float  # q̇ at the first sample
    cmd: float  # τ_cmd at the previous sample: the torque the drive holds until this one
    stuck: bool  # the joint stuck at the previous sample


class ResidualMemory(NamedTuple):
    """The scalar memory of the sliding window and the CUSUM of one joint."""

    head: int  # sliding: deque head and tail (positions masked by the deque's power-of-two size)
    tail: int
    e_prev: float  # cusum: e[k−1] for the innovation
    mu: float  # cusum: baseline of w
    mad: float  # cusum: mean absolute deviation of w
    since: int  # cusum: samples since the joint last broke away
    gp: float  # cusum: g⁺
    gm: float  # cusum: g⁻


class ResidualBuffers(NamedTuple):
    """Past samples of one joint."""

    ring: np.ndarray  # (≥ G + 1,) sliding: the last |e| (the guard delay)
    idx: np.ndarray  # (≥ W + 1,) int64 sliding: sample indices in the monotone deque
    val: np.ndarray  # (≥ W + 1,) sliding: their |e|
    ring_mu: np.ndarray  # (≥ cusum_guard + 1,) cusum: delayed baseline
    ring_s: np.ndarray  # (≥ cusum_guard + 1,) cusum: delayed scale
    glr: np.ndarray  # glr: its state (``GlrLayout``; ``glr_buffers``)
    glr_i: np.ndarray  # int64 glr: its counters and the samples of the fits pending (``I_START`` …)
    glr_bits: np.ndarray  # glr: ``glr`` seen as int64 (the same memory; ``slope_glr``)
    glr_fit: np.ndarray  # glr: the solutions of the fits pending, 5 · FIT_LANES (``fit_pending``)

ZERO6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # six channels at rest


def filter_memory() -> FilterMemory:
    """The memory before the first sample."""
    return FilterMemory(ZERO6, ZERO6, 0.0, 0.0, False)


def residual_memory(test: ResidualTest) -> ResidualMemory:
    """The memory before the first sample (the joint counts as long broken away)."""
    return ResidualMemory(0, 0, 0.0, 0.0, 0.0, test.hold + 1, 0.0, 0.0)


def residual_buffers(test: ResidualTest) -> ResidualBuffers:
    """Empty windows sized for ``test``; the rings of past samples (sliding, CUSUM, the glr's
    baseline) hold a power of two samples, at least what they must keep, so positions wrap by
    masking rather than division."""
    cap = _power_of_two(test.window + 1)
    ring = _power_of_two(test.cusum_guard + 1)
    return ResidualBuffers(np.zeros(_power_of_two(test.guard + 1)), np.zeros(cap, dtype=np.int64), np.zeros(cap),
                           np.zeros(ring), np.zeros(ring), *glr_buffers(test))


def _power_of_two(n: int) -> int:
    """The least power of two ≥ n (n ≥ 1)."""
    return 1 << (n - 1).bit_length()


# ------------------------------------------------------------------------------------------------
# front end: regressor, filters, r

@njit(cache=True, nogil=True, inline="always")
def stick_aware_sign(v, tau_cmd, x, brk, stick_velocity, stick_hold):
    """(σ, stuck): sign(q̇), or while stuck clip((τ_cmd − τ_s/γ) / breakaway, ±stick_hold)."""
    stuck = abs(v) <= stick_velocity and stick_velocity > 0
    if stuck:
        h = (tau_cmd - x) / max(brk, 1e-12)
        return min(max(h, -stick_hold), stick_hold), True
    return (1.0 if v > 0 else (-1.0 if v < 0 else 0.0)), False


@njit(cache=True, nogil=True, inline="always")
def _lowpass(fe, u, u_prev, y):
    """y[k] = b0 x[k] + (b1 x[k−1] + a y[k−1]) (the operation order of ``scipy.signal.lfilter``)."""
    return fe.b0 * u + (fe.b1 * u_prev + fe.a * y)


@njit(cache=True, nogil=True)
def filter_columns(x, b0, b1, a, y):
    """y[k] = b0 x[k] + (b1 x[k−1] + a y[k−1]) down each column of the (N, K) ``x``, y[0] = 0
    (``filters.lowpass``; the order of operations of ``_lowpass``)."""
    for c in range(x.shape[1]):
        y[0, c] = 0.0
        for k in range(1, x.shape[0]):
            y[k, c] = b0 * x[k, c] + (b1 * x[k - 1, c] + a * y[k - 1, c])


@njit(cache=True, nogil=True, inline="always")
def front_end_step(fe, mem, k, tt, v, tau_cmd, tau_s):
    """One sample of a joint: (r, stuck, breakaway, memory after the sample).

    The filtered Y_f is then ``memory.y[YF:YF + 4]`` and the filtered stick allowance
    ``memory.y[STICK]``. ``tt`` is the time since the first sample (k = 0), s.
    """
    M = fe.M
    Fs = fe.Fs
    x = tau_s / fe.gear_ratio  # g_l of Eq. (2.23) on the load reflected to the motor (docs/design.md,
    gl = 1.0 + fe.g1 * abs(x) + fe.g2 * x * x  # Interpretations of the thesis), as ``friction.g_load``
    brk = gl * fe.Fc + Fs
    sg, stuck = stick_aware_sign(v, tau_cmd, x, brk, fe.stick_velocity, fe.stick_hold)
    v2 = v * v
    ex = np.exp(-fe.Ftau * v2) * sg
    y3 = v2 * ex
    load = Fs * fe.Ftau * y3
    u = (tau_cmd - x - load + fe.beta * M * v, v, gl * sg, ex, -Fs * y3, brk if stuck else 0.0)
    if k == 0:  # the convolution over an empty interval
        mem = FilterMemory(ZERO6, u, v, tau_cmd, stuck)
    else:
        p, y = mem.u, mem.y
        # the drive holds the command from the previous sample to this one: where the joint moved
        # in the step, the motor integrated τ_cmd[k−1], which takes τ_cmd[k]'s place in the weight b0
        # of this sample (with b1, the exact ZOH term (b0 + b1) τ_cmd[k−1]); stuck at both ends,
        # friction balanced the applied torque at every instant and the stick model, which follows
        # τ_cmd at the samples, is filtered alike (FOH)
        u0 = u[0] if stuck and mem.stuck else mem.cmd - x - load + fe.beta * M * v
        mem = FilterMemory((_lowpass(fe, u0, p[0], y[0]), _lowpass(fe, u[1], p[1], y[1]),
                            _lowpass(fe, u[2], p[2], y[2]), _lowpass(fe, u[3], p[3], y[3]),
                            _lowpass(fe, u[4], p[4], y[4]), _lowpass(fe, u[5], p[5], y[5])), u, mem.dq0, tau_cmd,
                           stuck)
    # the rest of the acceleration-free term: r −= αM q̇ − αM q̇(0) e^{−βt}
    aM = fe.alpha * M
    r = mem.y[R_INPUT] - aM * v
    d0 = aM * mem.dq0
    if d0 != 0.0 and fe.beta * tt < 745.0:  # e^{−βt} underflows after that
        r += d0 * np.exp(-fe.beta * tt)
    return r, stuck, brk, mem


# ------------------------------------------------------------------------------------------------
# estimator: prediction error and adaptive law

@njit(cache=True, nogil=True, inline="always")
def sigma_modification(norm, sigma0, m0):
    """σ_s(‖θ̂‖) of Eq. (5.23): 0 inside M0, rising linearly to σ0 at 2 M0."""
    if norm < m0:
        return 0.0
    if norm <= 2.0 * m0:
        return sigma0 * (norm / m0 - 1.0)
    return sigma0


@njit(cache=True, nogil=True, inline="always")
def predict_and_adapt(law, theta, r, y0, y1, y2, y3):
    """(e, θ̂[k+1]): e = r − Y_f θ̂[k] (Eq. 5.14), then the law Eq. (5.22)–(5.23); θ̂ a 4-tuple."""
    th0, th1, th2, th3 = theta
    e = r - (y0 * th0 + y1 * th1 + y2 * th2 + y3 * th3)
    if law.mode == FROZEN:
        return e, theta
    if law.mode == RLS:
        return e, rls_update(law, theta, e, y0, y1, y2, y3)
    sig = sigma_modification((th0 * th0 + th1 * th1 + th2 * th2 + th3 * th3) ** 0.5, law.sigma0, law.m0)
    g0, g1, g2, g3 = law.gamma
    dt = law.dt
    if law.mode == NORMALIZED:  # θ̇ = λ Γ Yᵀe/(ε + YΓYᵀ) − λ σ_s θ̂ (leakage not scaled by Γ)
        scale = dt * law.rate / (law.eps + g0 * y0 * y0 + g1 * y1 * y1 + g2 * y2 * y2 + g3 * y3 * y3)
        leak = 1.0 - dt * law.rate * sig
        return e, (leak * th0 + g0 * scale * y0 * e, leak * th1 + g1 * scale * y1 * e,
                   leak * th2 + g2 * scale * y2 * e, leak * th3 + g3 * scale * y3 * e)
    # Eq. (5.22): θ̇ = Γ Yᵀ e − Γ σ_s θ̂, forward Euler
    return e, (th0 + g0 * dt * (y0 * e - sig * th0), th1 + g1 * dt * (y1 * e - sig * th1),
               th2 + g2 * dt * (y2 * e - sig * th2), th3 + g3 * dt * (y3 * e - sig * th3))


@njit(cache=True, nogil=True, inline="always")
def rls_update(law, theta, e, y0, y1, y2, y3):
    """θ̂[k+1] by recursive least squares with forgetting and a bounded covariance (beyond the thesis).

    In relative parameters p_j = θ_j / scale_j, φ_j = Y_f,j scale_j: K = Pφ / (λ + φᵀPφ),
    p += K e, P ← (P − K φᵀP) / λ, the division by λ skipped once trace P ≥ p_max (so P cannot
    blow up while the joint rests). ``law.P`` is updated in place.
    """
    s0, s1, s2, s3 = law.scale
    phi = (y0 * s0, y1 * s1, y2 * s2, y3 * s3)
    P = law.P
    pp = (P[0, 0] * phi[0] + P[0, 1] * phi[1] + P[0, 2] * phi[2] + P[0, 3] * phi[3],
          P[1, 0] * phi[0] + P[1, 1] * phi[1] + P[1, 2] * phi[2] + P[1, 3] * phi[3],
          P[2, 0] * phi[0] + P[2, 1] * phi[1] + P[2, 2] * phi[2] + P[2, 3] * phi[3],
          P[3, 0] * phi[0] + P[3, 1] * phi[1] + P[3, 2] * phi[2] + P[3, 3] * phi[3])
    den = law.forget + phi[0] * pp[0] + phi[1] * pp[1] + phi[2] * pp[2] + phi[3] * pp[3]
    trace = P[0, 0] + P[1, 1] + P[2, 2] + P[3, 3]
    inv = 1.0 / law.forget if trace < law.p_max else 1.0
    for i in range(4):
        for j in range(4):
            P[i, j] = (P[i, j] - pp[i] * pp[j] / den) * inv
    g = e / den
    th0, th1, th2, th3 = theta
    return th0 + s0 * pp[0] * g, th1 + s1 * pp[1] * g, th2 + s2 * pp[2] * g, th3 + s3 * pp[3] * g


# ------------------------------------------------------------------------------------------------
# residual evaluation

@njit(cache=True, nogil=True, inline="always")
def bound_level(test, yf, theta, stick_f):
    """ρ = Σ_c |Y_f,c| max(|θ_lo,c − θ̂_c|, |θ_hi,c − θ̂_c|) + δ̄ + ε (+ the stick allowance), App. 2 Eq. (2.9)."""
    level = test.delta_bar + test.eps
    for c in range(4):
        th = theta[c]
        level += abs(yf[c]) * max(abs(test.theta_lo[c] - th), abs(test.theta_hi[c] - th))
    return level + test.bound_frac * stick_f


@njit(cache=True, nogil=True, inline="always")
def sliding_level(test, buf, mem, k, ae):
    """(level, memory): margin · max(|e|[k−G−W+1 … k−G]) + ε once k ≥ W + G, else |e| + ε (Remark 7)."""
    ring, idx, val = buf.ring, buf.idx, buf.val
    g = test.guard
    window = test.window
    ring_mask = ring.shape[0] - 1  # buffer sizes are powers of two: positions by masking
    mask = idx.shape[0] - 1
    ring[k & ring_mask] = ae
    if k < g:
        return ae + test.eps, mem
    kin = k - g  # push |e|[k − G] into the monotone deque, drop what left the window
    vin = ring[kin & ring_mask]
    head, tail = mem.head, mem.tail
    while tail > head and val[(tail - 1) & mask] <= vin:
        tail -= 1
    idx[tail & mask] = kin
    val[tail & mask] = vin
    tail += 1
    while idx[head & mask] <= kin - window:
        head += 1
    level = test.margin * val[head & mask] + test.eps if k >= window + g else ae + test.eps
    return level, ResidualMemory(head, tail, mem.e_prev, mem.mu, mem.mad, mem.since, mem.gp, mem.gm)


@njit(cache=True, nogil=True, inline="always")
def innovation_sample(e, e_prev, w_a, w_b):
    """w = (e[k] − a e[k−1]) / (b0 + b1): the filter of Eq. (5.6) undone, one step."""
    return (e - w_a * e_prev) / w_b


@njit(cache=True, nogil=True, inline="always")
def cusum_update(test, buf, mem, k, e, stuck, brk):
    """(max(g⁺, g⁻), x, memory) of the two-sided CUSUM on the normalised innovation (``thresholds``),
    x the innovation of this sample (``innovation_sample``).

    Baseline μ and scale s are exponentially weighted (λ), read ``cusum_guard`` samples late so a
    fault does not pull them before it is detected. While the joint sticks, and for ``hold``
    samples after it breaks away, μ follows fast (λ_fast) and only deviations beyond
    2·allow × the nominal breakaway accumulate: at every reversal the unfiltered residual steps by
    twice the friction error, which is not a fault. While stuck, the stick model explains up to
    the nominal breakaway; only the excess beyond ``allow`` × breakaway accumulates (a
    free-swinging joint at rest is found when its command exceeds what friction could hold).
    """
    x = innovation_sample(e, mem.e_prev, test.w_a, test.w_b) if k > 0 else 0.0
    since = 0 if stuck else mem.since + 1
    quiet = since <= test.hold and not stuck
    mu, mad = mem.mu, mem.mad
    if stuck:
        pass  # the baseline describes sliding friction: frozen while stuck
    elif quiet:
        mu = mu + test.lam_fast * (x - mu)
    else:
        mu = mu + test.lam * (x - mu)
        mad = mad + test.lam * (abs(x - mu) - mad)
    g = test.cusum_guard
    mask = buf.ring_mu.shape[0] - 1
    buf.ring_mu[k & mask] = mu
    buf.ring_s[k & mask] = mad * MAD_TO_SIGMA
    i = (k - g) & mask if k >= g else 0
    mud = mu if quiet else buf.ring_mu[i]  # during a reversal the delayed baseline must not lag
    sd = max(buf.ring_s[i], test.floor)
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
    gp, gm = mem.gp, mem.gm
    if since == 1:  # breakaway: the sliding statistic starts afresh
        gp = 0.0
        gm = 0.0
    gp = max(0.0, gp + z - test.drift)
    gm = max(0.0, gm - z - test.drift)
    return max(gm, gp), x, ResidualMemory(mem.head, mem.tail, e, mu, mad, since, gp, gm)


class GlrLayout(NamedTuple):
    """Where the glr's per-candidate state and coefficient ring lie in ``ResidualBuffers.glr``, after
    its fixed part (``R_AT`` … ``PEND_AT``, at constant offsets)."""

    sums: int  # 2 · slots: S_j = Σ (i − j + 1) z_i of the live candidate change times j, oldest first
    n: int  # stride · slots: n = k − j + 1 of a candidate by phase k mod stride, then age, oldest first
    scale: int  # stride · slots: 1 / (2 D_n), D_n = n(n + 1)(2n + 1)/6, laid out as ``n``
    g: int  # 1: the statistic's maximum, read back as a float from its bit pattern
    coef: int  # ring · 6: baseline coefficients and the residual's MAD, per sample (ring ≥ delay + 1)
    ring: int  # rows of ``coef``, a power of two
    size: int  # length of ``glr``


# The fixed part of ``glr``: at constant offsets its indices are constants, which the compiler
# takes as they are; an index computed from a run-time offset is tested for wrap-around (a compare
# and a conditional move at every access of the baseline model, about as much as its arithmetic).
R_AT = 0  # 15: Σ λ^{k−i} φ φᵀ of the baseline model, its lower triangle packed by rows
S_AT = 15  # 5: Σ λ^{k−i} φ w
YPREV_AT = 20  # 4: Y_f at the previous sample
PEND_AT = 24  # 21 · FIT_LANES: the pending baseline fits by lane: R as packed, s, the ridge
FIXED_SIZE = PEND_AT + 21 * FIT_LANES
# glr_i: the first live candidate in ``sums``, their count, the fits pending, then their samples
I_START, I_COUNT, I_PENDING, I_PHASE, I_SAMPLES = 0, 1, 2, 3, 4
INF_BITS = 0x7FF0000000000000  # +inf as int64: every larger non-negative pattern is a nan


@njit(cache=True, nogil=True, inline="always")
def glr_layout(slots, stride, delay):
    """The ``GlrLayout`` of a glr with these sizes (``ResidualTest.glr_slots`` …)."""
    ring = 1
    while ring < delay + 1:
        ring *= 2
    sums = FIXED_SIZE
    n = sums + 2 * slots
    scale = n + stride * slots
    g = scale + stride * slots
    coef = g + 1
    return GlrLayout(sums, n, scale, g, coef, ring, coef + 6 * ring)


def glr_buffers(test: ResidualTest) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``ResidualBuffers.glr``, ``glr_i``, ``glr_bits`` and ``glr_fit`` for ``test`` (small placeholders for
    another method)."""
    glr = test.method == GLR
    slots, stride, delay = (test.glr_slots, test.glr_stride, test.glr_delay) if glr else (1, 1, 0)
    lay = glr_layout(slots, stride, delay)
    w = np.zeros(lay.size)
    # n = p + 1 + stride · age for phase p; per phase the ages run from the oldest (slots − 1) to the
    # newest (0), so that the live candidates, oldest first, read one run of each table
    n = (np.arange(stride)[:, None] + 1 + stride * np.arange(slots - 1, -1, -1)[None, :]).astype(np.float64).ravel()
    w[lay.n:lay.n + n.size] = n
    w[lay.scale:lay.scale + n.size] = 3.0 / (n * (n + 1.0) * (2.0 * n + 1.0))
    return w, np.zeros(I_SAMPLES + FIT_LANES, dtype=np.int64), w.view(np.int64), np.zeros(5 * FIT_LANES)


@njit(cache=True, nogil=True, error_model="numpy")  # IEEE division: no test for zero in the lanes
def fit_pending(w, wi, fit, lay):
    """Solve the pending baseline fits c = (R + ridge·I)⁻¹ s of ``drift_innovation`` and store
    each in the coefficient ring at its sample.

    A Cholesky factorisation and two triangular solves written out in the order of operations
    of an element-by-element solve (so each fit is the same to the bit as one solved alone), over
    all FIT_LANES lanes at once: the compiler vectorises across the fits, where one fit alone is a
    chain of square roots and divisions. It does so only because the solutions go to an array of
    their own (``fit``) and the lanes' count is a constant: written into ``w`` beside the normal
    equations, or with a run-time count, the 26 streams of one array need more overlap checks than
    the compiler makes, and the loop stayed scalar (40 ns per fit instead of 10).
    """
    p, lanes = PEND_AT, FIT_LANES
    for ln in range(lanes):  # every lane; only the pending ones are stored
        rd = w[p + 20 * lanes + ln]
        l00 = sqrt(w[p + ln] + rd)
        l10 = (w[p + lanes + ln] + 0.0) / l00
        l11 = sqrt((w[p + 2 * lanes + ln] + rd) - l10 * l10)
        l20 = (w[p + 3 * lanes + ln] + 0.0) / l00
        l21 = ((w[p + 4 * lanes + ln] + 0.0) - l20 * l10) / l11
        l22 = sqrt(((w[p + 5 * lanes + ln] + rd) - l20 * l20) - l21 * l21)
        l30 = (w[p + 6 * lanes + ln] + 0.0) / l00
        l31 = ((w[p + 7 * lanes + ln] + 0.0) - l30 * l10) / l11
        l32 = (((w[p + 8 * lanes + ln] + 0.0) - l30 * l20) - l31 * l21) / l22
        l33 = sqrt((((w[p + 9 * lanes + ln] + rd) - l30 * l30) - l31 * l31) - l32 * l32)
        l40 = (w[p + 10 * lanes + ln] + 0.0) / l00
        l41 = ((w[p + 11 * lanes + ln] + 0.0) - l40 * l10) / l11
        l42 = (((w[p + 12 * lanes + ln] + 0.0) - l40 * l20) - l41 * l21) / l22
        l43 = ((((w[p + 13 * lanes + ln] + 0.0) - l40 * l30) - l41 * l31) - l42 * l32) / l33
        l44 = sqrt(((((w[p + 14 * lanes + ln] + rd) - l40 * l40) - l41 * l41) - l42 * l42) - l43 * l43)
        y0 = w[p + 15 * lanes + ln] / l00  # L y = s
        y1 = (w[p + 16 * lanes + ln] - l10 * y0) / l11
        y2 = ((w[p + 17 * lanes + ln] - l20 * y0) - l21 * y1) / l22
        y3 = (((w[p + 18 * lanes + ln] - l30 * y0) - l31 * y1) - l32 * y2) / l33
        y4 = ((((w[p + 19 * lanes + ln] - l40 * y0) - l41 * y1) - l42 * y2) - l43 * y3) / l44
        x4 = y4 / l44  # Lᵀ c = y
        x3 = (y3 - l43 * x4) / l33
        x2 = ((y2 - l32 * x3) - l42 * x4) / l22
        x1 = (((y1 - l21 * x2) - l31 * x3) - l41 * x4) / l11
        fit[ln] = ((((y0 - l10 * x1) - l20 * x2) - l30 * x3) - l40 * x4) / l00
        fit[lanes + ln] = x1
        fit[2 * lanes + ln] = x2
        fit[3 * lanes + ln] = x3
        fit[4 * lanes + ln] = x4
    mask = lay.ring - 1
    for ln in range(wi[I_PENDING]):
        r = np.uint64(lay.coef + 6 * (wi[I_SAMPLES + ln] & mask))
        for c in range(5):
            w[r + np.uint64(c)] = fit[c * lanes + ln]
    wi[I_PENDING] = 0


@njit(cache=True, nogil=True, inline="always")
def slope_glr(test, w, wi, bits, lay, k, z, restart):
    """The GLR statistic for a change in slope of z (Basseville & Nikiforov 1993, sec. 2.4.3):

    under H₁ z_i = b (i − j + 1) for i ≥ j (unit-variance noise), so with n = k − j + 1,
    S_j = Σ_{i=j}^{k} (i − j + 1) z_i and D_n = Σ_{m=1}^{n} m² = n(n + 1)(2n + 1)/6, the
    log-likelihood ratio maximised over b is S_j² / (2 D_n); the statistic is its maximum over
    the candidate change times j in the last ``glr_slots`` · ``glr_stride`` samples (one every ``glr_stride``).
    ``restart`` drops every candidate (the joint sticks or has just broken away).

    The live candidates lie oldest first in one run of ``sums``, their n and 1 / (2 D_n) in one
    run of the tables (``glr_buffers``): the scan is one loop without division, branch or gather,
    which the compiler vectorises. Each S_j² / (2 D_n) is ≥ 0 or nan, and non-negative floats
    order as their bit patterns: the loop takes the integer maximum of the patterns (``_bits``),
    which vectorises where a floating-point maximum (which must skip nan) does not.
    """
    phase = wi[I_PHASE]  # k mod stride, counted (the callers step k by one from 0): no division
    wi[I_PHASE] = phase + 1 if phase + 1 < test.glr_stride else 0
    if restart:
        wi[I_START] = 0
        wi[I_COUNT] = 0
        return 0.0
    slots = test.glr_slots
    start, count = wi[I_START], wi[I_COUNT]
    if phase == 0:  # a new candidate change time; the oldest leaves a full window
        if count == slots:
            start += 1
            count -= 1
        if start + count == 2 * slots:  # the run reached the end of ``sums``: back to the front
            for i in range(count):
                w[lay.sums + i] = w[lay.sums + start + i]
            start = 0
        w[lay.sums + start + count] = 0.0
        count += 1
        wi[I_START] = start
        wi[I_COUNT] = count
    s = np.uint64(lay.sums + start)
    o = np.uint64(lay.n + phase * slots + slots - count)
    d = np.uint64(lay.scale - lay.n)  # from a candidate's n to its 1 / (2 D_n)
    best = 0
    for i in range(count):  # S_j += n z, then the bits of S_j² / (2 D_n) (unsigned indices: no wrap-around test)
        u = np.uint64(i)
        v = w[s + u] + w[o + u] * z
        w[s + u] = v
        b = _bits(v * v * w[o + d + u])  # type: ignore[call-arg,var-annotated]  # (numba types the intrinsic)
        if b > best:
            best = b
    if best <= INF_BITS:
        bits[lay.g] = best  # read back as the float it is (``bits`` is ``w``'s memory)
        return w[lay.g]
    top = 0.0  # a nan among them: the maximum of the others, as comparisons find it
    for i in range(count):
        u = np.uint64(i)
        g = w[s + u] * w[s + u] * w[o + d + u]
        if g > top:
            top = g
    return top


@njit(cache=True, nogil=True, inline="always")
def drift_innovation(test, w, wi, fit, lay, k, x, yf, learn):
    """(ε, scale): the innovation x less a baseline model fitted on data at least ``glr_delay``
    samples old, and that model's residual scale.

    The baseline is w ≈ c₀ + Y c (Y the unfiltered regressor, recovered from Y_f as w is from e),
    fitted by exponentially weighted least squares (forgetting ``glr_lam``): it takes up what the
    nominal friction model misses as the motion changes (a drifted B or Fc), which would
    otherwise look like slopes. Read ``glr_delay`` samples late, it cannot learn a drift that
    started inside the GLR window — the same separation that keeps the adaptive law (5.22),
    whose time constant is tens of seconds, from absorbing it in time.

    The fit of a sample is read only ``glr_delay`` samples later: its normal equations are
    accumulated at the sample and queued, and ``FIT_LANES`` fits solved together
    (``fit_pending``) when the queue is full, when a coefficient still queued is to be read, or
    when the model stops learning; each fit is the one a solve at its sample would give.
    """
    phi = (1.0, 0.0, 0.0, 0.0, 0.0)
    if k > 0:
        phi = (1.0, innovation_sample(yf[0], w[YPREV_AT], test.w_a, test.w_b),
               innovation_sample(yf[1], w[YPREV_AT + 1], test.w_a, test.w_b),
               innovation_sample(yf[2], w[YPREV_AT + 2], test.w_a, test.w_b),
               innovation_sample(yf[3], w[YPREV_AT + 3], test.w_a, test.w_b))
    for c in range(4):
        w[YPREV_AT + c] = yf[c]
    mask = lay.ring - 1
    eps = x
    scale = 0.0
    if k >= test.glr_delay:
        if wi[I_PENDING] > 0 and wi[I_SAMPLES] <= k - test.glr_delay:
            fit_pending(w, wi, fit, lay)
        i = np.uint64(lay.coef + 6 * ((k - test.glr_delay) & mask))
        for c in range(5):
            eps -= phi[c] * w[i + np.uint64(c)]
        scale = w[i + np.uint64(5)] * MAD_TO_SIGMA
    new = np.uint64(lay.coef + 6 * (k & mask))
    prev = np.uint64(lay.coef + 6 * ((k - 1) & mask))
    if not learn:
        if wi[I_PENDING] > 0:
            fit_pending(w, wi, fit, lay)
        for c in range(6):
            w[new + np.uint64(c)] = w[prev + np.uint64(c)] if k > 0 else 0.0
    else:
        lam = test.glr_lam
        lane = wi[I_PENDING]
        p = np.uint64(PEND_AT + lane)
        a = 0
        for r in range(5):
            w[S_AT + r] = lam * w[S_AT + r] + phi[r] * x
            w[p + np.uint64((15 + r) * FIT_LANES)] = w[S_AT + r]
            for c in range(r + 1):
                w[R_AT + a] = lam * w[R_AT + a] + phi[r] * phi[c]
                w[p + np.uint64(a * FIT_LANES)] = w[R_AT + a]
                a += 1
        # the ridge, from R's diagonal
        ridge = 1e-9 * ((((w[R_AT] + w[R_AT + 2]) + w[R_AT + 5]) + w[R_AT + 9]) + w[R_AT + 14]) + 1e-300
        w[p + np.uint64(20 * FIT_LANES)] = ridge
        wi[I_SAMPLES + lane] = k
        wi[I_PENDING] = lane + 1
        w[new + np.uint64(5)] = w[prev + np.uint64(5)] + (1.0 - lam) * (abs(eps) - w[prev + np.uint64(5)]) if k > 0 else abs(eps)
        if lane + 1 == FIT_LANES:
            fit_pending(w, wi, fit, lay)
    return eps, scale


@intrinsic
def _bits(typingctx, x):
    """The bit pattern of a float64 as an int64 (for the scan's maximum in ``slope_glr``)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


@intrinsic
def _data_pointer(typingctx, arr):
    """The pointer to the first element of a contiguous array (for ``glr_drift_stat``)."""
    def codegen(context, builder, signature, args):
        return context.make_array(arr)(context, builder, args[0]).data
    return types.CPointer(arr.dtype)(arr), codegen


@njit(cache=True, nogil=True, inline="always")
def glr_drift_stat(test, w_at, wi_at, bits_at, fit_at, k, x, y0, y1, y2, y3, quiet, brk):
    """The slope GLR of ``glr_stat`` on the innovation x less its delayed baseline model.

    It takes its state by pointer (``w_at`` … of ``ResidualBuffers.glr`` …), so that inlined into
    the pass it adds no reference count: the buffers' arrays themselves, used inside its loops and
    branches, kept numba from pairing the reference counts of every array of the buffers at
    every sample (docs/design.md, "What the glr costs"). The views on the pointers hold no
    reference count; they are valid while the caller holds the arrays, so they must not outlive
    the call.
    """
    lay = glr_layout(test.glr_slots, test.glr_stride, test.glr_delay)
    w = carray(w_at, (lay.size,))
    wi = carray(wi_at, (I_SAMPLES + FIT_LANES,))
    bits = carray(bits_at, (lay.size,))
    fit = carray(fit_at, (5 * FIT_LANES,))
    eps, scale = drift_innovation(test, w, wi, fit, lay, k, x, (y0, y1, y2, y3), not quiet)
    z = eps / max(scale, test.floor, GLR_FLOOR * brk)  # a noise-free log: the model's own precision
    z = min(max(z, -test.clip), test.clip)
    return slope_glr(test, w, wi, bits, lay, k, z, quiet or k < test.glr_warmup)


@njit(cache=True, nogil=True, inline="always")
def glr_stat(test, buf, mem, k, e, yf, stuck, brk):
    """(max(g/h, G/h_G), memory): the CUSUM for steps, and the slope GLR for drifts on the
    innovation less its delayed baseline model (``drift_innovation``), each against its own
    threshold (alarm when the result exceeds 1)."""
    g, x, mem = cusum_update(test, buf, mem, k, e, stuck, brk)
    quiet = stuck or mem.since <= test.hold
    # (numba supplies the intrinsic's typing context)
    slope = glr_drift_stat(test, _data_pointer(buf.glr), _data_pointer(buf.glr_i),  # type: ignore[call-arg]
                           _data_pointer(buf.glr_bits), _data_pointer(buf.glr_fit),  # type: ignore[call-arg]
                           k, x, yf[0], yf[1], yf[2], yf[3], quiet, brk)
    return max(g / test.h, slope / test.glr_h), mem


@njit(cache=True, nogil=True, inline="always")
def fixed_step(test, buf, mem, k, tt, e, yf, theta, stick_f, stuck, brk):
    """fixed: |e| against the constant level."""
    return abs(e), test.value, mem


@njit(cache=True, nogil=True, inline="always")
def bound_step(test, buf, mem, k, tt, e, yf, theta, stick_f, stuck, brk):
    """bound: |e| against the parameter-error bound (App. 2 Eq. 2.9)."""
    return abs(e), bound_level(test, yf, theta, stick_f), mem


@njit(cache=True, nogil=True, inline="always")
def adaptive_step(test, buf, mem, k, tt, e, yf, theta, stick_f, stuck, brk):
    """adaptive: |e| against |e| + ε until t_c, then the calibrated dead zone ρ_c (Eq. 5.44)."""
    ae = abs(e)
    return ae, (ae + test.eps if tt <= test.t_c else test.rho_c), mem


@njit(cache=True, nogil=True, inline="always")
def sliding_step(test, buf, mem, k, tt, e, yf, theta, stick_f, stuck, brk):
    """sliding: |e| against the window maximum (Remark 7, ``sliding_level``)."""
    ae = abs(e)
    level, mem = sliding_level(test, buf, mem, k, ae)
    return ae, level, mem


@njit(cache=True, nogil=True, inline="always")
def cusum_step(test, buf, mem, k, tt, e, yf, theta, stick_f, stuck, brk):
    """cusum: max(g⁺, g⁻) against h (``cusum_update``)."""
    g, _, mem = cusum_update(test, buf, mem, k, e, stuck, brk)
    return g, test.h, mem


@njit(cache=True, nogil=True, inline="always")
def glr_step(test, buf, mem, k, tt, e, yf, theta, stick_f, stuck, brk):
    """glr: max(g/h, G/h_G) against 1 (``glr_stat``)."""
    stat, mem = glr_stat(test, buf, mem, k, e, yf, stuck, brk)
    return stat, 1.0, mem


@njit(cache=True, nogil=True)
def residual_step(test, buf, mem, k, tt, e, yf, theta, stick_f, stuck, brk):
    """(stat, level, memory) of sample k by ``test.method``; alarm = stat > level.

    ``yf`` and ``theta`` are Y_f and θ̂[k] (4-tuples), ``stick_f`` the filtered stick allowance.
    A loop over many samples of one method calls that method's step instead (``joint_pass``):
    this run-time choice keeps all six in the loop, which then runs several times slower.
    """
    if test.method == SLIDING:
        return sliding_step(test, buf, mem, k, tt, e, yf, theta, stick_f, stuck, brk)
    if test.method == CUSUM:
        return cusum_step(test, buf, mem, k, tt, e, yf, theta, stick_f, stuck, brk)
    if test.method == GLR:
        return glr_step(test, buf, mem, k, tt, e, yf, theta, stick_f, stuck, brk)
    if test.method == BOUND:
        return bound_step(test, buf, mem, k, tt, e, yf, theta, stick_f, stuck, brk)
    if test.method == FIXED:
        return fixed_step(test, buf, mem, k, tt, e, yf, theta, stick_f, stuck, brk)
    return adaptive_step(test, buf, mem, k, tt, e, yf, theta, stick_f, stuck, brk)
