"""Filtered torque estimate, prediction error and the adaptive law, Eq. (5.14)–(5.24), SPEC §3.3–3.4.

For joint i (motor-side torques, N·m) the detector forms, from that joint's own signals only,

    r(t)  = f * (τ_cmd − τ_s/γ − Φ sign q̇)  −  f * (M q̈)          [q̈-free form, SPEC §3.2]
    Y_f   = f * Y(q̇, τ_s)                                           Eq. (2.24)–(2.28), (5.12)
    e(t)  = τ_f − τ̂_f = r(t) − Y_f(t) θ̂(t)                         Eq. (5.14), (5.21)

``centralized`` (Eq. 5.15) also subtracts δ_f = f * δ_i computed from the lower joints' motion
(Eq. 3.3–3.5, axes from the robot's kinematics); ``distributed`` (Eq. 5.21, default) leaves δ_f in
e as modelling error; ``nominal`` keeps θ̂ = θ̂(0) (no adaptation).

Adaptive law, Eq. (5.22)–(5.23), discretised by forward Euler at the log step h (it is the
detector's own design, not a model of physics, so the discretisation is part of the method):

    θ̂[k+1] = θ̂[k] + h Γ (Y_f[k]ᵀ e[k] − σ_s(‖θ̂[k]‖) θ̂[k])

``adaptation="normalized"`` (beyond the thesis) divides the gradient by ε_n + Y_f Γ Y_fᵀ and
multiplies it by a rate λ_n (1/s): the error then decays at about λ_n whatever the signal size.
With the thesis gains the plain law's time constant is 1/(Γ‖Y_f‖²) — for Table 5.1's joints
‖Y_f‖ ≈ 0.1, i.e. tens of seconds to hours per parameter direction (``adaptation_time_constant``).
The recursion is the one small kernel compiled with numba (pure-Python fallback if absent).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import BadInput
from ..robot import Friction, Joint
from .filters import lowpass

ESTIMATORS = ("distributed", "centralized", "nominal")
ADAPTATIONS = ("gradient", "normalized")
THESIS_GAMMA = (3.5, 2.0, 2.25, 3.0)


@dataclass(frozen=True)
class EstimatorSettings:
    """Detector front end. Defaults are the thesis's (sec. 5.5): α 1, β 10, σ0 0.1, Γ diag(3.5, 2, 2.25, 3).

    m0 : M0 of Eq. (5.23); None → ``m0_factor`` · ‖θ_nominal‖ (the thesis: "from the nominal
        parameters"; it must exceed ‖θ‖).
    normalized_rate : λ_n (1/s) of the normalized law; normalized_eps : ε_n.
    hold : input hold of the filter discretisation ('foh' or 'zoh').
    stick_velocity : |q̇| (rad/s) at or below which the joint is taken as stuck (``friction_sign``);
        0 gives the thesis's plain sign(q̇).
    """

    estimator: str = "distributed"
    alpha: float = 1.0
    beta: float = 10.0
    adaptation: str = "gradient"
    gamma: tuple[float, float, float, float] = THESIS_GAMMA
    sigma0: float = 0.1
    m0: float | None = None
    m0_factor: float = 1.5
    normalized_rate: float = 2.0
    normalized_eps: float = 1e-10
    hold: str = "foh"
    stick_velocity: float = 5e-3
    stick_hold: float = 1.0

    def __post_init__(self):
        if self.estimator not in ESTIMATORS:
            raise BadInput(f"estimator must be one of {', '.join(ESTIMATORS)}, got {self.estimator!r}")
        if self.adaptation not in ADAPTATIONS:
            raise BadInput(f"adaptation must be one of {', '.join(ADAPTATIONS)}, got {self.adaptation!r}")
        if len(self.gamma) != 4 or min(self.gamma) <= 0:
            raise BadInput(f"gamma must be 4 positive numbers (diag of Γ), got {list(self.gamma)}")
        if self.alpha <= 0 or self.beta <= 0:
            raise BadInput(f"filter needs alpha > 0 and beta > 0, got alpha={self.alpha}, beta={self.beta}")

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True, eq=False)
class JointRegression:
    """The measurable pieces of Eq. (5.21) for one joint: e = r − Y_f θ̂."""

    r: np.ndarray  # (N,)
    Yf: np.ndarray  # (N, 4) (a view of a row-major (4, N) block)
    tau_cmd: np.ndarray  # (N,) raw command (τ_f is filtered on demand)
    stuck: np.ndarray  # (N,) bool, |q̇| ≤ stick velocity
    brk: np.ndarray  # (N,) nominal breakaway ĝ_l F̂c + F̂s, unfiltered
    alpha: float = 1.0
    beta: float = 10.0
    dt: float = 1e-3
    hold: str = "foh"

    def filtered(self, x) -> np.ndarray:
        return lowpass(x, self.alpha, self.beta, self.dt, self.hold)

    @property
    def tau_f(self) -> np.ndarray:
        """f * τ_cmd, Eq. (5.6)."""
        return self.filtered(self.tau_cmd)

    @property
    def stick_f(self) -> np.ndarray:
        """f * (1[stuck] · breakaway): the filtered hold friction while stuck (``bound``)."""
        return self.filtered(self.stuck * self.brk)


@dataclass(frozen=True)
class Estimate:
    e: np.ndarray  # (N,) prediction error, Eq. (5.14)
    theta: np.ndarray  # (N, 4) θ̂ used at each sample
    theta_final: np.ndarray  # (4,)
    m0: float


def joint_regression(dq, tau_cmd, tau_s, joint: Joint, nominal: Friction, settings: EstimatorSettings,
                     dt: float, t=None, delta=None) -> JointRegression:
    """r and Y_f of one joint from its own q̇, τ_cmd, τ_s (Eq. 5.6–5.13, 5.21).

    By linearity of f * the five filtered channels are one ``lfilter`` call over a row-major
    (5, N) block (the elementwise front end before it is one compiled loop): r = f * (τ_cmd − τ_s/γ − Φσ + βM q̇) − αM q̇ + αM e^{−βt} q̇(0) (the q̈-free term of
    SPEC §3.2 folded in) and the four columns of Y_f. σ is the stick-aware sign (``friction_sign``).
    ``delta`` (N,) is f * δ_i of Eq. (3.3)–(3.5) (centralized only).
    """
    dq = np.asarray(dq, dtype=np.float64)  # columns of (N, J) arrays: strided views, no copies
    tau_cmd = np.asarray(tau_cmd, dtype=np.float64)
    tau_s = np.asarray(tau_s, dtype=np.float64)
    n = dq.size
    al, be, M = settings.alpha, settings.beta, joint.M
    rows = np.empty((5, n))
    stuck = np.empty(n, dtype=np.bool_)
    brk = np.empty(n)
    regressor_rows(dq, tau_cmd, tau_s, joint.gear_ratio, M, be, nominal.Fc, nominal.Fs, nominal.Ftau, nominal.g1,
                   nominal.g2, settings.stick_velocity, settings.stick_hold, rows, stuck, brk)
    filt = _lowpass_rows(rows, al, be, dt, settings.hold)
    if t is None:
        tt = np.arange(n) * dt
    else:
        tt = np.asarray(t, dtype=np.float64) - t[0]
    r = filt[0]
    acc_correction(r, dq, tt, al * M, be)
    if delta is not None:
        r = r - delta
    return JointRegression(r=r, Yf=filt[1:5].T, tau_cmd=tau_cmd, stuck=stuck, brk=brk, alpha=al, beta=be, dt=dt,
                           hold=settings.hold)


def _regressor_rows_py(dq, tau_cmd, tau_s, g, M, beta, Fc, Fs, Ft, g1, g2, v_stick, hold_max, rows, stuck, brk):
    """Elementwise front end (fused, no temporaries): rows = [τ_cmd − τ_s/γ − Φσ + βM q̇, Y0..Y3]
    with σ the stick-aware sign, plus the stuck mask and the nominal breakaway. Same arithmetic as
    ``friction.regressor`` (Eq. 2.24–2.28) with sign → σ (``friction_sign``)."""
    for k in range(dq.shape[0]):
        v = dq[k]
        x = tau_s[k] / g
        gl = 1.0 + g1 * abs(x) + g2 * x * x
        b = gl * Fc + Fs
        brk[k] = b
        st = abs(v) <= v_stick
        stuck[k] = st and v_stick > 0
        if stuck[k]:
            h = (tau_cmd[k] - x) / max(b, 1e-12)
            sg = min(max(h, -hold_max), hold_max)
        else:
            sg = 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)
        v2 = v * v
        ex = np.exp(-Ft * v2) * sg
        y3 = v2 * ex
        rows[0, k] = tau_cmd[k] - x - Fs * Ft * y3 + beta * M * v
        rows[1, k] = v
        rows[2, k] = gl * sg
        rows[3, k] = ex
        rows[4, k] = -Fs * y3


def _acc_correction_py(r, dq, tt, aM, beta):
    """r −= αM q̇ − αM q̇(0) e^{−βt} (the rest of the q̈-free term, SPEC §3.2), in place."""
    d0 = aM * dq[0]
    for k in range(r.shape[0]):
        r[k] -= aM * dq[k]
        if d0 != 0.0 and beta * tt[k] < 745.0:  # e^{−βt} underflows after that
            r[k] += d0 * np.exp(-beta * tt[k])


def _lowpass_rows(rows: np.ndarray, alpha, beta, dt, hold) -> np.ndarray:
    """``filters.lowpass`` along the last axis of a row-major block (contiguous, twice as fast)."""
    from scipy.signal import lfilter

    from .filters import coefficients

    b0, b1, a = coefficients(alpha, beta, dt, hold)
    y, _ = lfilter([b0, b1], [1.0, -a], rows, axis=-1, zi=-b0 * rows[:, :1])
    return y


def _sign_and_stuck(dq, tau_cmd, tau_s, g, brk, stick_velocity, stick_hold):
    s = np.sign(dq)
    stuck = np.abs(dq) <= stick_velocity
    if stick_velocity > 0 and stuck.any():
        hold = (tau_cmd[stuck] - tau_s[stuck] / g) / np.maximum(brk[stuck], 1e-12)
        s[stuck] = np.clip(hold, -stick_hold, stick_hold)
    elif stick_velocity <= 0:
        stuck = np.zeros_like(stuck)
    return s, stuck


def friction_sign(dq, tau_cmd, tau_s, joint: Joint, nominal: Friction, stick_velocity: float,
                  stick_hold: float = 1.0) -> np.ndarray:
    """sign(q̇), except while the joint sticks (|q̇| ≤ ``stick_velocity``): there the friction
    balances the applied torque up to breakaway (Karnopp), so the "sign" is
    clip((τ_cmd − τ_s/γ) / (ĝ_l F̂c + F̂s), ±stick_hold). A larger ``stick_hold`` tolerates a real
    breakaway above the nominal one, but hides a free-swinging joint that has come to rest longer.

    Departure from the thesis: Eq. (2.22) with sign(0) = 0 says a resting joint has no friction,
    yet a joint at rest holds up to F̂c + F̂s (the simulator and real drives stick at start-up and
    at every reversal). Uses only this joint's own τ_cmd and τ_s, so detection stays distributed.
    A fault while the joint is stuck is only seen once the joint moves (it is harmless before).
    """
    from ..friction import g_load

    dq = np.asarray(dq, dtype=np.float64)
    tau_s = np.asarray(tau_s, dtype=np.float64)
    brk = g_load(tau_s, joint.gear_ratio, nominal.g1, nominal.g2) * nominal.Fc + nominal.Fs
    return _sign_and_stuck(dq, np.asarray(tau_cmd, dtype=np.float64), tau_s, joint.gear_ratio, brk,
                           stick_velocity, stick_hold)[0]


def m0_for(nominal: Friction, settings: EstimatorSettings) -> float:
    return float(settings.m0 if settings.m0 is not None else settings.m0_factor * np.linalg.norm(nominal.theta))


def estimate(reg: JointRegression, theta0, settings: EstimatorSettings, dt: float, m0: float,
             nominal_theta=None) -> Estimate:
    """Run the estimator over a whole joint: θ̂(t) by Eq. (5.22)–(5.23) and e(t) by Eq. (5.14).

    The normalized law works in relative parameters θ_j/θ̂_nom,j (Γ_eff = Γ diag(θ_nom²)), so
    B, Fc, Fs and Fτ — whose regressor columns differ by four orders of magnitude — adapt at
    comparable relative rates.
    """
    theta0 = np.asarray(theta0, dtype=np.float64)
    gamma = np.asarray(settings.gamma, dtype=np.float64)
    if settings.adaptation == "normalized":
        scale = np.abs(np.asarray(theta0 if nominal_theta is None else nominal_theta, dtype=np.float64))
        gamma = gamma * np.where(scale > 0, scale, 1.0) ** 2
    if settings.estimator == "nominal":
        e = reg.r - reg.Yf @ theta0
        theta = np.broadcast_to(theta0, reg.Yf.shape)
        return Estimate(e=e, theta=theta, theta_final=theta0.copy(), m0=m0)
    e = np.empty_like(reg.r)
    theta = np.empty_like(reg.Yf)
    final = adapt_kernel(reg.r, reg.Yf, theta0, gamma, settings.sigma0, m0,
                         dt, settings.adaptation == "normalized", settings.normalized_rate,
                         settings.normalized_eps, e, theta)
    return Estimate(e=e, theta=theta, theta_final=final, m0=m0)


def adaptation_time_constant(Yf: np.ndarray, gamma=THESIS_GAMMA) -> np.ndarray:
    """Time constants (s) of the plain law Eq. (5.22) along the principal directions of
    Γ^{1/2} E[Y_fᵀ Y_f] Γ^{1/2}, slowest last: how long θ̂ takes to converge per direction."""
    g = np.sqrt(np.asarray(gamma, dtype=float))
    R = (Yf.T @ Yf) / max(len(Yf), 1)
    lam = np.linalg.eigvalsh(g[:, None] * R * g[None, :])
    with np.errstate(divide="ignore"):
        return np.sort(np.where(lam > 0, 1.0 / lam, np.inf))


# ------------------------------------------------------------------------------------------------
# the recursive kernel (Eq. 5.22–5.23)

def _adapt_py(r, Yf, theta0, gamma, sigma0, m0, dt, normalized, rate, eps, e_out, th_out):
    th0, th1, th2, th3 = theta0[0], theta0[1], theta0[2], theta0[3]
    g0, g1, g2, g3 = gamma[0], gamma[1], gamma[2], gamma[3]
    n = r.shape[0]
    for k in range(n):
        y0 = Yf[k, 0]
        y1 = Yf[k, 1]
        y2 = Yf[k, 2]
        y3 = Yf[k, 3]
        th_out[k, 0] = th0
        th_out[k, 1] = th1
        th_out[k, 2] = th2
        th_out[k, 3] = th3
        ek = r[k] - (y0 * th0 + y1 * th1 + y2 * th2 + y3 * th3)
        e_out[k] = ek
        norm = (th0 * th0 + th1 * th1 + th2 * th2 + th3 * th3) ** 0.5
        if norm < m0:
            sig = 0.0
        elif norm <= 2.0 * m0:
            sig = sigma0 * (norm / m0 - 1.0)
        else:
            sig = sigma0
        if normalized:  # θ̇ = λ Γ Yᵀe/(ε + YΓYᵀ) − λ σ_s θ̂ (leakage not scaled by Γ)
            scale = dt * rate / (eps + g0 * y0 * y0 + g1 * y1 * y1 + g2 * y2 * y2 + g3 * y3 * y3)
            leak = 1.0 - dt * rate * sig
            th0 = leak * th0 + g0 * scale * y0 * ek
            th1 = leak * th1 + g1 * scale * y1 * ek
            th2 = leak * th2 + g2 * scale * y2 * ek
            th3 = leak * th3 + g3 * scale * y3 * ek
        else:  # Eq. (5.22): θ̇ = Γ Yᵀ e − Γ σ_s θ̂
            th0 += g0 * dt * (y0 * ek - sig * th0)
            th1 += g1 * dt * (y1 * ek - sig * th1)
            th2 += g2 * dt * (y2 * ek - sig * th2)
            th3 += g3 * dt * (y3 * ek - sig * th3)
    out = np.empty(4)
    out[0] = th0
    out[1] = th1
    out[2] = th2
    out[3] = th3
    return out


try:  # numba is a declared dependency; the fallback keeps the library importable without it
    from numba import njit

    adapt_kernel = njit(cache=True, nogil=True)(_adapt_py)
    regressor_rows = njit(cache=True, nogil=True)(_regressor_rows_py)
    acc_correction = njit(cache=True, nogil=True)(_acc_correction_py)
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    adapt_kernel = _adapt_py
    regressor_rows = _regressor_rows_py
    acc_correction = _acc_correction_py
    HAVE_NUMBA = False


# ------------------------------------------------------------------------------------------------
# centralized: the coupling term δ_i of Eq. (3.3)–(3.5), filtered without accelerations

def _rodrigues(axis: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations about a unit axis by angles q."""
    k = np.asarray(axis, dtype=float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
    return np.eye(3)[None] + s * K[None] + (1 - c) * (K @ K)[None]


def joint_axes(joints, q: np.ndarray) -> np.ndarray:
    """(N, J, 3) joint axes z_j in the base frame (rotor axes z_mj = z_j, see robot.py)."""
    n, nj = q.shape
    R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    z = np.empty((n, nj, 3))
    for j, jt in enumerate(joints):
        ax = np.asarray(jt.axis, dtype=float)
        z[:, j, :] = R @ ax
        R = R @ _rodrigues(ax, q[:, j])
    return z


def filtered_coupling(joints, q: np.ndarray, dq: np.ndarray, settings: EstimatorSettings, dt: float) -> np.ndarray:
    """f * δ_i for every joint, (N, J), Eq. (3.3)–(3.5), without measured accelerations:

    f * (c q̈_j) = α c q̇_j − β f*(c q̇_j) − α e^{−βt} c(0) q̇_j(0) − f*(ċ q̇_j), c = I_mi z_iᵀ z_j.
    """
    n, nj = q.shape
    z = joint_axes(joints, q)
    a, b = settings.alpha, settings.beta
    t = np.arange(n) * dt
    out = np.zeros((n, nj))
    for i in range(1, nj):
        Im = joints[i].rotor_inertia
        acc = np.zeros(n)
        for j in range(i):
            c = Im * np.einsum("nk,nk->n", z[:, i], z[:, j])
            cdot = np.gradient(c, dt)
            x = c * dq[:, j]
            acc += a * x - b * lowpass(x, a, b, dt, settings.hold) - a * np.exp(-b * t) * x[0]
            acc -= lowpass(cdot * dq[:, j], a, b, dt, settings.hold)
        vel = np.zeros(n)
        for jj in range(1, i):
            for k in range(jj):
                cr = np.cross(z[:, k], z[:, jj])
                vel += Im * np.einsum("nk,nk->n", z[:, i], cr) * dq[:, k] * dq[:, jj]
        out[:, i] = acc + lowpass(vel, a, b, dt, settings.hold)
    return out
