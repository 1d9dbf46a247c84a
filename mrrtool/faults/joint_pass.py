"""The detector's batch pass: one compiled loop over one joint's log.

Each sample goes through the three steps of ``steps`` in turn — the front end (regressor and the
filters of Eq. 5.6–5.13, r of Eq. 5.21), the prediction error and adaptive law (Eq. 5.14,
5.22–5.23), the residual evaluation — so the joint's signals are read once and its state stays in
registers. The streaming detector (``follow``) calls the same steps, so both agree bit for bit.

Per sample the pass writes only the alarm flag. What the result reports about the whole log (the
first alarm, peak residual and statistic, where the statistic came closest to its threshold, how
long it had been quiet before the alarm, θ̂ at the end) is accumulated on the way. The per-sample
history (r, Y_f, stuck, breakaway, stick allowance, e, θ̂, statistic, threshold) is written only
for the samples of an asked-for window: the whole log for ``--residuals``, ``--plot`` or
``detect(history=True)``; the seconds around an alarm that ``isolation`` needs (the pass is then
run again up to the end of that window).

The pass is compiled once per residual method, on first use, with the method a constant: the
compiler then keeps only that method's code in the loop (``_build``).
"""

from __future__ import annotations

import threading
from functools import cache
from typing import NamedTuple

import numpy as np

from ..jit import inputs, njit
from .steps import (
    BOUND,
    CUSUM,
    FIXED,
    GLR,
    SLIDING,
    STICK,
    YF,
    AdaptiveLaw,
    FrontEnd,
    ResidualTest,
    adaptive_step,
    bound_step,
    cusum_step,
    filter_memory,
    fixed_step,
    front_end_step,
    glr_step,
    predict_and_adapt,
    residual_buffers,
    residual_memory,
    sliding_step,
)

QUIET = 0.2  # the statistic counts as quiet at or below this fraction of its threshold


class Summary(NamedTuple):
    """What one pass found over the samples it ran."""

    first_alarm: int  # sample index of the first alarm, −1 if none
    peak_residual: float  # max |e|
    peak_stat: float  # max statistic
    level_at_alarm: float  # threshold at the first alarm (nan if none)
    closest: int  # sample where statistic / threshold was largest
    level_at_closest: float  # threshold there
    last_quiet: int  # last sample before the first alarm with statistic ≤ QUIET · threshold, −1 if none
    theta_final: tuple[float, float, float, float]  # θ̂ after the last sample


class History(NamedTuple):
    """Per-sample values of samples ``lo`` … ``lo + len − 1``."""

    lo: int
    r: np.ndarray  # (m,)
    Yf: np.ndarray  # (m, 4)
    stuck: np.ndarray  # (m,) bool
    brk: np.ndarray  # (m,)
    stick_f: np.ndarray  # (m,)
    e: np.ndarray  # (m,)
    theta: np.ndarray  # (m, 4) θ̂ used at each sample
    stat: np.ndarray  # (m,)
    level: np.ndarray  # (m,)


def history_arrays(lo: int, hi: int) -> History:
    """Empty history for samples ``lo`` … ``hi − 1``."""
    m = max(0, hi - lo)
    return History(lo, np.empty(m), np.empty((m, 4)), np.empty(m, dtype=np.bool_), np.empty(m), np.empty(m),
                   np.empty(m), np.empty((m, 4)), np.empty(m), np.empty(m))


def run_pass(fe: FrontEnd, law: AdaptiveLaw, test: ResidualTest, theta0, dq, tau_cmd, tau_s, delta, joint: int,
             tt, alarm: np.ndarray, n: int | None = None,
             keep: tuple[int, int] | None = None) -> tuple[Summary, History]:
    """Run the detector over samples 0 … n − 1 of column ``joint`` (default all samples); ``alarm``
    (N,) bool is filled; the history of samples ``keep = (lo, hi)`` (hi ≤ n) is returned, empty by
    default.

    ``dq``, ``tau_cmd``, ``tau_s`` are the log's (N, J) arrays, ``delta`` f * δ of the centralized
    estimator (Eq. 5.15), (N, J), or (0, J) without it: the whole arrays rather than a joint's
    columns, so that the kernel sees one type whatever the number of joints (a column of a one-joint
    log is contiguous, of a wider one strided) and is compiled once.
    """
    dq, tau_cmd, tau_s, delta, tt = inputs(dq, tau_cmd, tau_s, delta, tt)
    n = dq.shape[0] if n is None else n
    lo, hi = keep if keep is not None else (n, n)
    hist = history_arrays(lo, hi)
    th0, th1, th2, th3 = (float(x) for x in theta0)
    out = _pass(test.method)(fe, filter_memory(), law, (th0, th1, th2, th3), test, residual_buffers(test),
                             residual_memory(test), dq, tau_cmd, tau_s, delta, joint, tt, n, alarm, hist)
    return Summary(*out), hist


_BUILDING = threading.Lock()  # joints run in threads: each method's kernel is built once


def _pass(method: int):
    """The kernel of ``method`` (``_build``), built on the first call from any thread."""
    with _BUILDING:
        return _build(method)


@cache
def _build(method: int):
    """The pass compiled for one residual method, on its first use.

    ``method`` is a constant of the kernel (a closure variable, part of numba's cache key): the
    compiler drops the other methods' branches before it inlines the steps, so the loop holds
    only that method's code and compiles only what a run uses (one loop holding all six, as
    ``steps.residual_step`` does, runs several times slower and compiles several times longer).
    """

    def kernel(fe, fmem, law, theta, test, buf, rmem, dq, tau_cmd, tau_s, delta, j, tt, n, alarm, hist):
        lo, r_out, yf_out, stuck_out, brk_out, stick_out, e_out, theta_out, stat_out, level_out = hist
        first, last_quiet, closest = -1, -1, 0
        peak_e, peak_stat, best = 0.0, -np.inf, -np.inf
        level_first, level_closest = np.nan, np.nan
        coupled = delta.shape[0] > 0
        for k in range(n):
            t = tt[k]
            r, stuck, brk, fmem = front_end_step(fe, fmem, k, t, dq[k, j], tau_cmd[k, j], tau_s[k, j])
            if coupled:
                r -= delta[k, j]
            y = fmem.y
            yf = (y[YF], y[YF + 1], y[YF + 2], y[YF + 3])
            e, theta_next = predict_and_adapt(law, theta, r, yf[0], yf[1], yf[2], yf[3])
            if method == SLIDING:
                stat, level, rmem = sliding_step(test, buf, rmem, k, t, e, yf, theta, y[STICK], stuck, brk)
            elif method == CUSUM:
                stat, level, rmem = cusum_step(test, buf, rmem, k, t, e, yf, theta, y[STICK], stuck, brk)
            elif method == GLR:
                stat, level, rmem = glr_step(test, buf, rmem, k, t, e, yf, theta, y[STICK], stuck, brk)
            elif method == BOUND:
                stat, level, rmem = bound_step(test, buf, rmem, k, t, e, yf, theta, y[STICK], stuck, brk)
            elif method == FIXED:
                stat, level, rmem = fixed_step(test, buf, rmem, k, t, e, yf, theta, y[STICK], stuck, brk)
            else:
                stat, level, rmem = adaptive_step(test, buf, rmem, k, t, e, yf, theta, y[STICK], stuck, brk)
            on = stat > level
            alarm[k] = on
            if abs(e) > peak_e:
                peak_e = abs(e)
            if stat > peak_stat:
                peak_stat = stat
            ratio = stat / level if 0.0 < level < np.inf else 0.0
            if ratio > best:
                best, closest, level_closest = ratio, k, level
            if first < 0:
                if on:
                    first, level_first = k, level
                elif stat <= QUIET * level:
                    last_quiet = k
            if k >= lo:
                i = k - lo
                r_out[i] = r
                stuck_out[i] = stuck
                brk_out[i] = brk
                stick_out[i] = y[STICK]
                e_out[i] = e
                stat_out[i] = stat
                level_out[i] = level
                for c in range(4):
                    yf_out[i, c] = yf[c]
                    theta_out[i, c] = theta[c]
            theta = theta_next
        return first, peak_e, peak_stat, level_first, closest, level_closest, last_quiet, theta

    # a name per method gives each kernel its own cache index file: numba's index is not locked
    # across processes, and two runs compiling different methods at once must not share one
    kernel.__qualname__ += f"_{method}"
    return njit(cache=True, nogil=True)(kernel)
