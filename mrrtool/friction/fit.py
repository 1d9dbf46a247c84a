"""Numerics of the friction fit: the f(t) filter, the Eq. (2.22) design, the bounded solver, intervals.

Used by :mod:`mrrtool.friction.identification`, which runs the fit and interprets the results. Two fitting
tools live here:

- the filter f(t) = α e^{−βt} of the acceleration-free estimator (the thesis's filtered
  torques, Eq. (5.6)–(5.13), applied to Eq. (3.1)), discretised exactly for a piecewise-linear
  input and restarted at the start of every run (:class:`SegmentFilter`);
- the regression of Eq. (2.22)–(2.23) on those columns: a grid start over Fτ with linear least
  squares (with Fτ fixed the model is linear in [B, Fc, Fc·g1, Fc·g2, Fs], the form of
  Eq. (2.24)–(2.28)), a bounded Levenberg–Marquardt refinement, and 95 % intervals from a
  sandwich covariance that allows for coloured residuals;
- the same regression with its own B, Fc, Fs, Fτ per direction of motion and g1, g2 shared
  (:class:`DirectionalDesign`, docs/design.md, Direction-dependent friction), and the
  information criterion that chooses between the two.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import NotConverged

FTAU_GRID = np.logspace(0.0, 4.0, 13)
_LOWER = {"B": 0.0, "Fc": 0.0, "Fs": 0.0, "Ftau": 1e-3, "g1": -np.inf, "g2": -np.inf, "M": 0.0}
DIRECTIONS = (("_pos", 1.0), ("_neg", -1.0))  # parameter-name suffix, sign of q̇
DIRECTIONAL = ("B", "Fc", "Fs", "Ftau")  # the parameters an asymmetric fit has per direction


def base_name(k: str) -> str:
    """The Eq. (2.22) parameter a (possibly per-direction) name stands for: ``Fc_neg`` → ``Fc``."""
    return k.split("_")[0]


def for_direction(p: dict, suffix: str) -> dict:
    """The Eq. (2.22) parameters of one direction from a per-direction set (``B_pos`` → ``B``)."""
    shared = {k: v for k, v in p.items() if "_" not in k}
    return {**shared, **{k: p[k + suffix] for k in DIRECTIONAL}}

# --------------------------------------------------------------------------------------
# the filter f(t) = α e^{−βt}


def exp_filter_coefficients(alpha: float, beta: float, h: float) -> tuple[float, float, float]:
    """(a, b0, b1) of y[k+1] = a y[k] + b0 u[k+1] + b1 u[k]: f(t) = α e^{−βt} convolved with a
    piecewise-linear input, exactly (the filter of Eq. (5.6)–(5.13))."""
    a = math.exp(-beta * h)
    c = (1.0 - a) / (beta * h)
    return a, alpha / beta * (1.0 - c), alpha / beta * (c - a)


class SegmentFilter:
    """x ↦ f * x restarted (zero state) at each sample's segment start ``start[k]``.

    One ``lfilter`` over the whole record, then the carried-over state is removed:
    y_seg[k] = y[k] − a^{k−k0} y[k0] (exact for a first-order recursion), so stuck phases
    between runs never leak into a run.
    """

    def __init__(self, start: np.ndarray, coef: tuple[float, float, float]):
        self.start = start
        self.a, self.b0, self.b1 = coef
        self.decay = np.power(self.a, (np.arange(start.size) - start).astype(float))
        # the carried-over state matters only until a^{k−k0} has decayed below rounding
        self._near = np.flatnonzero(self.decay > 1e-17)
        self._near_start = start[self._near]
        self._near_decay = self.decay[self._near]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """x (N,) or (N, K)."""
        from scipy.signal import lfilter
        if x.ndim == 2:
            return np.column_stack([self(c) for c in np.ascontiguousarray(x.T)])
        y = lfilter([self.b0, self.b1], [1.0, -self.a], x)
        y[self._near] -= self._near_decay * y[self._near_start]
        return y


# --------------------------------------------------------------------------------------
# the model and its Jacobian


def dot(a: np.ndarray, b: np.ndarray) -> float:
    """a·b without BLAS: multithreaded BLAS level-1/2 calls are 5-20x slower than this loop
    on a busy machine (measured on the shared 2-core box), and they gain nothing at p ≤ 7."""
    return float(np.einsum("i,i->", a, b))


def _mv(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A (k, n) times b (n,) without BLAS (see ``_dot``)."""
    return np.einsum("ij,j->i", A, b)


def friction_terms(p: dict, dq, s, tl, atl, tl2):
    """Eq. (2.22) with g_l of Eq. (2.23) on tl = τ_s/γ; returns Fr, e^{−Fτ q̇²}, g_l."""
    if "B_pos" in p:  # per direction: each sample from its own direction's parameters
        pos, neg = (friction_terms(for_direction(p, sfx), dq, s, tl, atl, tl2) for sfx, _ in DIRECTIONS)
        up = np.asarray(s) > 0
        return tuple(np.where(up, a, b) for a, b in zip(pos, neg))
    e = np.exp(-p["Ftau"] * dq * dq)
    gl = 1.0 + p["g1"] * atl + p["g2"] * tl2
    fr = p["B"] * dq + (p["Fc"] * gl + p["Fs"] * e) * s
    return fr, e, gl


class Design:
    """The columns Eq. (2.22) is built from, already filtered (``filtered``) and restricted to
    the fitted rows: D = q̇, S = sign q̇, A = |τ_l| sign q̇, T = τ_l² sign q̇ once; E = e sign q̇ and
    Q = q̇² e sign q̇ per value of Fτ (cached). Then

        Fr = B D + Fc (S + g1 A + g2 T) + Fs E
        ∂Fr/∂[B, Fc, Fs, Fτ, g1, g2] = [D, S + g1 A + g2 T, E, −Fs Q, Fc A, Fc T]
    """

    def __init__(self, dq, s, atl, tl2, idx, filt=None, K=None):
        self.dq, self.s, self.idx, self.filt, self.K = dq, s, idx, filt, K
        self.dq2 = dq * dq
        self.D, self.S = self.rows(dq), self.rows(s)
        self.A, self.T = self.rows(atl * s), self.rows(tl2 * s)
        # one cached column per kind: (the Fτ it was made for, the column)
        self._es: tuple[float | None, np.ndarray | None] = (None, None)
        self._E: tuple[float | None, np.ndarray | None] = (None, None)
        self._Q: tuple[float | None, np.ndarray | None] = (None, None)

    def rows(self, x):
        """Filter (if filtered) and keep the fitted rows of a full-length (N,) column."""
        return (self.filt(x) if self.filt is not None else x)[self.idx]

    def initial(self, p0: dict, fixed: set, yk: np.ndarray) -> dict:
        """Starting values (:func:`_initial`)."""
        return _initial(p0, fixed, self, yk)

    def _es_full(self, ftau):
        if self._es[0] != ftau:
            self._es = (ftau, np.exp(-ftau * self.dq2) * self.s)
        return self._es[1]

    def E_sub(self, ftau: float, step: int):
        """E on every ``step``-th fitted row (unfiltered design only)."""
        rows = self.idx[::step]
        dq = self.dq[rows]
        return np.exp(-ftau * dq * dq) * self.s[rows]

    def E(self, ftau: float):
        if self._E[0] != ftau:
            self._E = (ftau, self.rows(self._es_full(ftau)))
        return self._E[1]

    def Q(self, ftau: float):
        if self._Q[0] != ftau:
            self._Q = (ftau, self.rows(self.dq2 * self._es_full(ftau)))
        return self._Q[1]

    def model(self, p):
        E = self.E(p["Ftau"])
        fr = p["B"] * self.D + p["Fc"] * (self.S + p["g1"] * self.A + p["g2"] * self.T) + p["Fs"] * E
        return fr if self.K is None else fr + p["M"] * self.K

    def jacobian(self, p, names):
        f = p["Ftau"]
        cols = {"B": lambda: self.D, "Fc": lambda: self.S + p["g1"] * self.A + p["g2"] * self.T,
                "Fs": lambda: self.E(f), "Ftau": lambda: -p["Fs"] * self.Q(f),
                "g1": lambda: p["Fc"] * self.A, "g2": lambda: p["Fc"] * self.T, "M": lambda: self.K}
        Jt = np.empty((len(names), self.D.size))  # transposed: contiguous rows, fast JᵀJ
        for i, k in enumerate(names):
            Jt[i] = cols[k]()
        return Jt


class DirectionalDesign:
    """Eq. (2.22) with B, Fc, Fs, Fτ per direction of motion (``B_pos``, ``B_neg``, ...) and
    g1, g2 (and M) shared: one :class:`Design` per direction on the columns masked to that
    direction's samples, summed. Runs never change direction and the filter restarts with every
    run, so the masked columns of one direction are zero on the other's rows."""

    def __init__(self, dq, s, atl, tl2, idx, filt=None, K=None):
        self.parts = []
        for sfx, d in DIRECTIONS:
            m = (s == d).astype(float)
            rows_d = m[idx] if K is not None else None
            self.parts.append((sfx, Design(dq * m, s * m, atl, tl2, idx, filt,
                                           None if rows_d is None else K * rows_d)))
        self.D = self.parts[0][1].D + self.parts[1][1].D

    def rows(self, x):
        """Filter (if filtered) and keep the fitted rows of a full-length (N,) column (as :meth:`Design.rows`)."""
        return self.parts[0][1].rows(x)

    def initial(self, p0: dict, fixed: set, yk: np.ndarray) -> dict:
        """Each direction's own grid start; the shared g1, g2, M are the mean of the two."""
        p = dict(p0)
        shared: dict[str, list[float]] = {k: [] for k in ("g1", "g2", "M")}
        for sfx, part in self.parts:
            fixed_d = {base_name(k) for k in fixed if "_" not in k or k.endswith(sfx)}
            start = part.initial(for_direction(p0, sfx), fixed_d, yk)
            p.update({k + sfx: start[k] for k in DIRECTIONAL})
            for k in shared:
                shared[k].append(start[k])
        p.update({k: float(np.mean(v)) for k, v in shared.items() if k not in fixed})
        return p

    def model(self, p):
        return sum(part.model(for_direction(p, sfx)) for sfx, part in self.parts)

    def jacobian(self, p, names):
        Jt = np.zeros((len(names), self.D.size))
        for sfx, part in self.parts:
            pd = for_direction(p, sfx)
            for i, k in enumerate(names):
                if "_" not in k:  # shared: g1, g2, M
                    Jt[i] += part.jacobian(pd, [k])[0]
                elif k.endswith(sfx):
                    Jt[i] = part.jacobian(pd, [base_name(k)])[0]
        return Jt


# --------------------------------------------------------------------------------------
# the solver: grid start and bounded Levenberg–Marquardt


def solve(design: Design | DirectionalDesign, yk: np.ndarray, p0: dict, fixed: set, free: list, where: str):
    """Grid start (:func:`_initial`) and Levenberg–Marquardt for the ``free`` parameters."""
    p_start = design.initial(p0, fixed, yk)

    def unpack(x):
        p = dict(p0)
        p.update(zip(free, x))
        return p

    def fun(x):
        return design.model(unpack(x)) - yk

    def jac(x):
        return design.jacobian(unpack(x), free)

    x0 = np.array([p_start[k] for k in free])
    lb = np.array([_LOWER[base_name(k)] for k in free])
    x0 = np.maximum(x0, np.where(np.isfinite(lb), lb + 1e-9, x0))
    sol = _levenberg_marquardt(fun, jac, x0, lb)
    if not sol.success or not np.all(np.isfinite(sol.x)):
        raise NotConverged(f"{where}: friction fit did not converge ({sol.message}); "
                           "check the excitation or hold parameters at their nominal values (fix)")
    return sol, unpack


@dataclass(frozen=True)
class _Solution:
    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray  # transposed Jacobian Jᵀ (p, n)
    nfev: int
    success: bool
    message: str


def _levenberg_marquardt(fun, jac, x0, lb, max_iter: int = 200, ftol: float = 1e-12,
                         xtol: float = 1e-10) -> _Solution:
    """Bounded (projected) Levenberg–Marquardt with Marquardt's diagonal scaling; ``jac``
    returns the transposed Jacobian (p, n).

    Works on the p×p normal equations (p ≤ 6), so one step costs one Jacobian evaluation and a
    JᵀJ product; scipy's ``least_squares`` (trust-region, SVD of the N×p Jacobian every step)
    was several times slower on 10-minute 1 kHz logs for the same answer.
    """
    x = np.array(x0, dtype=float)
    r = fun(x)
    cost = dot(r, r)
    nfev, lam = 1, 1e-3
    if not np.isfinite(cost):
        return _Solution(x, r, jac(x), nfev, False, "non-finite residual at the start")
    J = jac(x)
    for _ in range(max_iter):
        A = J @ J.T
        g = _mv(J, r)
        d = np.maximum(np.diag(A), 1e-300)
        # active set: parameters on their bound whose gradient points outwards stay there
        on_bound = np.isfinite(lb) & (x <= np.where(np.isfinite(lb), lb, 0.0) + 1e-12)
        free = ~(on_bound & (g > 0))
        if not free.any():
            return _Solution(x, r, J, nfev, True, "all parameters on their bounds")
        Af, gf = A[np.ix_(free, free)], g[free]
        improved = False
        while lam < 1e16:
            dx = np.zeros_like(x)
            try:
                dx[free] = np.linalg.solve(Af + lam * np.diag(d[free]), -gf)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            x_new = np.maximum(x + dx, lb)
            r_new = fun(x_new)
            nfev += 1
            cost_new = dot(r_new, r_new)
            if np.isfinite(cost_new) and cost_new <= cost:
                improved = True
                break
            lam *= 10.0
        if not improved:
            return _Solution(x, r, J, nfev, True, "no further decrease (at the minimum)")
        step = np.max(np.abs(x_new - x) / (np.abs(x) + xtol))
        drop = (cost - cost_new) / max(cost, 1e-300)
        x, r, cost = x_new, r_new, cost_new
        J = jac(x)
        lam = max(lam / 10.0, 1e-12)
        if drop < ftol or step < xtol:
            return _Solution(x, r, J, nfev, True, "converged")
    return _Solution(x, r, J, nfev, False, f"no convergence in {max_iter} iterations")


def _initial(p0: dict, fixed: set, design: Design, yk) -> dict:
    """Grid over Fτ; with Fτ fixed the model is linear in [B, Fc, Fc g1, Fc g2, Fs]."""
    grid = [p0["Ftau"]] if "Ftau" in fixed else FTAU_GRID
    base_cols, names = [], []
    y0 = yk.copy()
    if "B" in fixed:
        y0 -= p0["B"] * design.D
    else:
        base_cols.append(design.D)
        names.append("B")
    if {"g1", "g2"} <= fixed:
        gl_s = design.S + p0["g1"] * design.A + p0["g2"] * design.T
        if "Fc" in fixed:
            y0 -= p0["Fc"] * gl_s
        else:
            base_cols.append(gl_s)
            names.append("Fc")
    else:
        base_cols += [design.S, design.A, design.T]
        names += ["Fc", "Fcg1", "Fcg2"]
    if design.K is not None:
        base_cols.append(design.K)
        names.append("M")
    # normal equations: the Gram of the fixed columns once, only the e column per grid point;
    # unfiltered, a subsample of rows is plenty for a starting value
    step = 1 if design.filt is not None else max(1, yk.size // 100_000)
    X0 = np.array(base_cols)[:, ::step] if base_cols else np.zeros((0, yk[::step].size))  # (k, n)
    y0 = y0[::step]
    G0, b0, yy = X0 @ X0.T, _mv(X0, y0), dot(y0, y0)
    best: tuple[float, float, np.ndarray] | None = None
    cols = names + ([] if "Fs" in fixed else ["Fs"])
    nonneg = np.array([k in ("B", "Fc", "Fs", "M") for k in cols])
    for ftau in grid:
        e_col = design.E(float(ftau)) if step == 1 else design.E_sub(float(ftau), step)
        if "Fs" in fixed:
            y = y0 - p0["Fs"] * e_col
            G, b, c = G0, _mv(X0, y), dot(y, y)
        else:
            xe = _mv(X0, e_col)
            G = np.block([[G0, xe[:, None]], [xe[None, :], np.array([[dot(e_col, e_col)]])]])
            b, c = np.append(b0, dot(e_col, y0)), yy
        if G.shape[0] == 0:
            coef, rss = np.zeros(0), c
        else:
            coef = _bounded_normal_solve(G, b, nonneg)
            rss = c - 2.0 * float(b @ coef) + float(coef @ G @ coef)
        if best is None or rss < best[0]:
            best = (rss, ftau, coef)
    assert best is not None  # the grid has at least one point
    _, ftau, coef = best
    p = dict(p0)
    vals = dict(zip(cols, coef))
    if "Ftau" not in fixed:
        p["Ftau"] = float(ftau)
    for k in ("B", "Fc", "Fs", "M"):
        if k in vals:
            p[k] = max(float(vals[k]), 1e-6)
    if "Fcg1" in vals:
        p["g1"] = float(vals["Fcg1"]) / p["Fc"]
        p["g2"] = float(vals["Fcg2"]) / p["Fc"]
        for k in ("g1", "g2"):
            if k in fixed:
                p[k] = p0[k]
    return p


def _bounded_normal_solve(G: np.ndarray, b: np.ndarray, nonneg: np.ndarray) -> np.ndarray:
    """argmin xᵀGx − 2bᵀx with x_i ≥ 0 where ``nonneg``: the linear least-squares problem given by
    its normal equations, solved as ‖Rx − R⁻ᵀb‖ with G = RᵀR (B, Fc, Fs, M cannot be negative;
    clipping an unconstrained solution gave poor starts on narrow speed ranges)."""
    from scipy.optimize import lsq_linear

    k = G.shape[0]
    scale = np.sqrt(np.maximum(np.diag(G), 1e-300))
    Gs = G / np.outer(scale, scale) + 1e-12 * np.eye(k)
    bs = b / scale
    try:
        R = np.linalg.cholesky(Gs).T
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(G, b, rcond=None)[0]
    z = np.linalg.solve(R.T, bs)
    lb = np.where(nonneg, 0.0, -np.inf)
    sol = lsq_linear(R, z, bounds=(lb, np.full(k, np.inf)), method="bvls")
    return sol.x / scale


# --------------------------------------------------------------------------------------
# 95 % intervals


def half_widths(cov: np.ndarray, names) -> dict[str, float]:
    """Half-widths of 95 % intervals from a parameter covariance (:func:`covariance`)."""
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return {nm: float(1.96 * sd[i]) for i, nm in enumerate(names)}


def covariance(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Parameter covariance: per parameter the larger variance of the classical s²(JᵀJ)⁻¹ and the
    sandwich covariance with a batch-means long-run covariance of the score (coloured
    residuals); the correlations are the sandwich's. Infinite when JᵀJ is singular."""
    n, k = J.shape
    if k == 0:
        return np.zeros((0, 0))
    A = J.T @ J
    try:
        Ainv = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return np.full((k, k), np.inf)
    dof = max(n - k, 1)
    s2 = dot(r, r) / dof
    cov_iid = s2 * Ainv
    L = _block_length(r)
    nb = n // L
    if nb >= 2 * k:
        G = (J[: nb * L] * r[: nb * L, None]).reshape(nb, L, k).sum(axis=1)
        omega = G.T @ G * (n / (nb * L)) * (n / dof)
        cov_hac = Ainv @ omega @ Ainv
        d_hac = np.sqrt(np.maximum(np.diag(cov_hac), 1e-300))
        scale = np.sqrt(np.maximum(np.diag(cov_iid), np.diag(cov_hac))) / d_hac
        return cov_hac * np.outer(scale, scale)
    return cov_iid * L


def effective_samples(r: np.ndarray, n_params: int = 0) -> float:
    """n_eff = n / (1 + 2 Σ ρ_k) of coloured residuals, the sum over the autocorrelation up to its
    first non-positive lag (the residuals are coloured by the velocity filter, the differentiator
    and f(t), so their samples are not independent); at least n_params + 1."""
    rho = _autocorrelation(r)[1:]
    stop = np.flatnonzero(rho <= 0)
    tail = float(np.sum(rho[: stop[0] if stop.size else rho.size]))
    return max(float(n_params + 1), r.size / (1.0 + 2.0 * tail))


def information_criterion(rms: float, n_params: int, n_eff: float) -> float:
    """BIC = n_eff ln(rms²) + k ln(n_eff) of a least-squares fit on n_eff effective samples
    (:func:`effective_samples`; with the raw n, a few extra parameters always "win" on coloured
    residuals). Two models are compared on the same n_eff."""
    return float(n_eff * math.log(max(rms * rms, 1e-300)) + n_params * math.log(n_eff))


def _block_length(r: np.ndarray) -> int:
    """Block length for batch means: 10 × the lag where the residual ACF first drops below 1/e."""
    acf = _autocorrelation(r)
    if acf[0] <= 0:
        return 1
    below = np.flatnonzero(acf < math.exp(-1.0))
    lag = int(below[0]) if below.size else acf.size
    return int(min(max(20, 10 * lag), max(r.size // 20, 1)))


def _autocorrelation(r: np.ndarray) -> np.ndarray:
    """Normalised autocorrelation of r (its first 2^17 samples) at lags 0 … 4999, by FFT; all
    zero for a constant r."""
    x = r[: 1 << 17] - r[: 1 << 17].mean()
    m = 1 << int(np.ceil(np.log2(2 * x.size)))
    spec = np.fft.rfft(x, m)
    acf = np.fft.irfft(spec * np.conj(spec), m)[: min(x.size, 5000)]
    return acf / acf[0] if acf[0] > 0 else np.zeros_like(acf)

