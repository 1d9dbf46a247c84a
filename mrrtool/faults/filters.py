"""The f(t) = α e^{−βt} filters of the fault detector, Eq. (5.6)–(5.13).

Every filtered signal is the convolution x_f = f * x (transfer α/(s+β), zero initial state at
the first sample). The convolution is discretised *exactly* for an input that is linear between
samples (first-order hold, "foh") or constant between samples (zero-order hold, "zoh") and run
as the exact recursion y[k] = b0 x[k] + b1 x[k−1] + a y[k−1] (compiled, ``steps.filter_columns``;
the order of operations of ``scipy.signal.lfilter``) — no Euler loops. FOH is the default for
measured signals (q̇, τ_s vary continuously); a command held by the drive over each sample
period is exactly ZOH. The detector's front end runs the same recursion sample by sample
(``steps.front_end_step``, in the same order of operations, so its channels agree with
``lowpass`` bit for bit), except that while the joint slides it takes τ_cmd as held: over the
step to sample k the motor integrates τ_cmd[k−1], so f * τ_cmd gains (b0 + b1) τ_cmd[k−1]
(ZOH) rather than b0 τ_cmd[k] + b1 τ_cmd[k−1] (FOH), which would leave b0 (τ_cmd[k] − τ_cmd[k−1])
in r — half the command's change in the innovation, the whole of it for a drive that chatters
between its limits (docs/design.md, Detection on long logs). While the joint sticks, friction
balances the applied torque at every instant and the stick model follows τ_cmd[k]: FOH there.

The acceleration-free term of Eq. (5.10)–(5.12), by integration by parts (the thesis prints f(t) * M q̇
where (5.11) has ḟ(t) * M q̇; docs/design.md, Interpretations of the thesis):

    f * (M q̈) = α M q̇ − β f * (M q̇) − α e^{−βt} M q̇(0)

Sampling: the discretisation uses one step h, the median sample interval; logs with jitter are
accepted and ``timing_jitter`` reports how far they are from uniform.
"""

from __future__ import annotations

import numpy as np

from ..errors import BadInput


def coefficients(alpha: float, beta: float, dt: float, hold: str = "foh") -> tuple[float, float, float]:
    """(b0, b1, a) with y[k] = a y[k−1] + b0 x[k] + b1 x[k−1], the exact discretisation of
    y = (α e^{−βt}) * x over one step ``dt`` for the given input hold."""
    if not (alpha > 0 and beta > 0 and dt > 0):
        raise BadInput(f"filter needs alpha > 0, beta > 0, dt > 0; got alpha={alpha}, beta={beta}, dt={dt}")
    a = float(np.exp(-beta * dt))
    c0 = -np.expm1(-beta * dt) / beta  # ∫_0^h e^{-β(h-s)} ds
    if hold == "zoh":
        return 0.0, float(alpha * c0), a
    if hold != "foh":
        raise BadInput(f"filter hold must be 'foh' or 'zoh', got {hold!r}")
    # c1 = ∫_0^h e^{-β(h-s)} s ds = h c0 − (1 − a − βh a)/β²
    bh = beta * dt
    # series for small βh avoids cancellation: (1 − a − βh a)/β² = h²(1/2 − βh/3 + (βh)²/8 − ...)
    if bh < 1e-3:
        tail = dt * dt * (0.5 - bh / 3.0 + bh * bh / 8.0 - bh**3 / 30.0)
    else:
        tail = (1.0 - a - bh * a) / (beta * beta)
    c1 = dt * c0 - tail
    return float(alpha * c1 / dt), float(alpha * (c0 - c1 / dt)), a


def lowpass(x: np.ndarray, alpha: float, beta: float, dt: float, hold: str = "foh") -> np.ndarray:
    """x_f = f * x along axis 0 (time), f(t) = α e^{−βt}, x_f(t_0) = 0, Eq. (5.6)–(5.7).

    Parameters
    ----------
    x : (N,) or (N, K) samples at a uniform step ``dt`` (s).
    """
    from ..jit import inputs
    from .steps import filter_columns

    # contiguous (a strided column is copied, once, beside its output), read-only: one compiled kernel
    (x,) = inputs(np.ascontiguousarray(x, dtype=np.float64))
    b0, b1, a = coefficients(alpha, beta, dt, hold)
    y = np.empty(x.shape)
    if x.shape[0]:  # y[0] = 0: the convolution integral over an empty interval
        filter_columns(x.reshape(x.shape[0], -1), b0, b1, a, y.reshape(x.shape[0], -1))
    return y


def accel_free_term(dq: np.ndarray, M: float, alpha: float, beta: float, dt: float,
                    t: np.ndarray | None = None, hold: str = "foh") -> np.ndarray:
    """f * (M q̈) without q̈: α M q̇ − β f*(M q̇) − α e^{−βt} M q̇(0), Eq. (5.10)–(5.12).

    ``t`` is the time from the first sample (defaults to k·dt).
    """
    dq = np.asarray(dq, dtype=np.float64)
    tt = (np.arange(dq.shape[0]) * dt) if t is None else (np.asarray(t) - t[0])
    decay = np.exp(-beta * tt)
    if dq.ndim > 1:
        decay = decay[:, None]
    return M * (alpha * dq - beta * lowpass(dq, alpha, beta, dt, hold) - alpha * decay * dq[:1])


def timing_jitter(t: np.ndarray) -> float:
    """max |Δt − median Δt| / median Δt (0 for a uniform log)."""
    if t.size < 3:
        return 0.0
    d = np.diff(t)
    h = float(np.median(d))
    return float(np.max(np.abs(d - h)) / h)
