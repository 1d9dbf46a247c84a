"""Filtered torque estimate, prediction error and the adaptive law, Eq. (5.14)–(5.24).

For joint i (motor-side torques, N·m) the detector forms, from that joint's own signals only,

    r(t)  = f * (τ_cmd − τ_s/γ − Φ sign q̇)  −  f * (M q̈)          [q̈-free form, Eq. (5.10)–(5.12)]
    Y_f   = f * Y(q̇, τ_s)                                           Eq. (2.24)–(2.28), (5.12)
    e(t)  = τ_f − τ̂_f = r(t) − Y_f(t) θ̂(t)                         Eq. (5.14), (5.21)

``centralized`` (Eq. 5.15) also subtracts δ_f = f * δ_i computed from the lower joints' motion
(Eq. 3.3–3.5, axes from the robot's kinematics); ``distributed`` (Eq. 5.21, default) leaves δ_f in
e as modelling error; ``nominal`` keeps θ̂ = θ̂(0) (no adaptation).

``momentum`` is the generalized-momentum observer of De Luca & Mattone (2003), per joint from the
same signals: with p = M q̇, r_O(t) = K_O [p(t) − p(0) − ∫₀ᵗ (τ_cmd − τ_s/γ − Y θ̂ + r_O) ds], so
ṙ_O = K_O (ζ − r_O): the fault torque through K_O/(s + K_O), unit gain at DC. That is Eq. (5.14)
with f(t) = K_O e^{−K_O t} (α = β = K_O), so it runs through the same exact filter recursion;
it uses the nominal model (θ̂ = θ̂(0), no adaptation), as the observer does.

Adaptive law, Eq. (5.22)–(5.23), discretised by forward Euler at the log step h (it is the
detector's own design, not a model of physics, so the discretisation is part of the method;
docs/design.md, Interpretations of the thesis):

    θ̂[k+1] = θ̂[k] + h Γ (Y_f[k]ᵀ e[k] − σ_s(‖θ̂[k]‖) θ̂[k])

``adaptation="normalized"`` (beyond the thesis; docs/design.md, Departures from the thesis)
divides the gradient by ε_n + Y_f Γ Y_fᵀ and multiplies it by a rate λ_n (1/s): the error then
decays at about λ_n whatever the signal size. With the thesis gains the plain law's time constant
is 1/(Γ‖Y_f‖²) — for Table 5.1's joints ‖Y_f‖ ≈ 0.1, i.e. tens of seconds to hours per parameter
direction (``adaptation_time_constant``). Both are gradients: along the poorly excited
directions of E[Y_fᵀ Y_f] (Fc against Fs, and Fτ, condition number 10²–10⁴ even in relative
parameters) they do not move in a log's length, although least squares on the same r and Y_f
recovers θ to 0.5 %. ``adaptation="rls"`` (beyond the thesis, same section) is recursive least
squares with forgetting λ = 1 − h/T_mem and trace P bounded: θ̂ within 10 % of the plant after
16 s of a friction sweep, 1 s of the thesis's experiment (bench/bench_adaptation.py). The
per-sample arithmetic is in ``steps`` (compiled, shared with the streaming detector); this module
loops it over a joint's log.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..jit import inputs, njit
from ..robot import Friction, Joint
from .filters import coefficients, lowpass
from .settings import ADAPTATIONS as ADAPTATIONS  # the settings live apart from the kernels (``settings``)
from .settings import ESTIMATORS as ESTIMATORS
from .settings import THESIS_GAMMA, EstimatorSettings
from .steps import (
    FROZEN,
    GRADIENT,
    NORMALIZED,
    RLS,
    STICK,
    YF,
    AdaptiveLaw,
    FrontEnd,
    filter_memory,
    front_end_step,
    predict_and_adapt,
    stick_aware_sign,
)


@dataclass(frozen=True, eq=False)
class JointRegression:
    """The measurable pieces of Eq. (5.21) for one joint: e = r − Y_f θ̂.

    Attributes
    ----------
    r : (N,) ndarray
        The filtered torque balance r(t), N·m, motor side (module docstring).
    Yf : (N, 4) ndarray
        Filtered regressor Y_f, columns for B, Fc, Fs, Fτ.
    tau_cmd : (N,) ndarray
        The raw motor torque command, N·m, motor side (``tau_f`` filters it on demand).
    stuck : (N,) bool ndarray
        Samples with |q̇| ≤ the stick velocity.
    brk : (N,) ndarray
        Nominal breakaway ĝ_l F̂c + F̂s, N·m, motor side, unfiltered.
    stick_f : (N,) ndarray or None
        f * (1[stuck] · breakaway): the filtered hold friction, N·m (``bound``).
    alpha, beta : float
        Gains of the filter f(t) = α e^{−βt}, 1/s.
    dt : float
        Sample step, s.
    hold : str
        Input hold of the filter discretisation, ``foh`` or ``zoh``.
    tau_f : (N,) ndarray
        τ_f = f * τ_cmd, Eq. (5.6), N·m (property).
    """

    r: np.ndarray  # (N,)
    Yf: np.ndarray  # (N, 4)
    tau_cmd: np.ndarray  # (N,) raw command (τ_f is filtered on demand)
    stuck: np.ndarray  # (N,) bool, |q̇| ≤ stick velocity
    brk: np.ndarray  # (N,) nominal breakaway ĝ_l F̂c + F̂s, unfiltered
    stick_f: np.ndarray | None = None  # (N,) f * (1[stuck] · breakaway): the filtered hold friction (``bound``)
    alpha: float = 1.0
    beta: float = 10.0
    dt: float = 1e-3
    hold: str = "foh"

    def filtered(self, x) -> np.ndarray:
        """``x`` through this joint's filter f(t) = α e^{−βt}.

        Parameters
        ----------
        x : (N,) array_like
            A series on this regression's time base.

        Returns
        -------
        (N,) ndarray
            f * x.
        """
        return lowpass(x, self.alpha, self.beta, self.dt, self.hold)

    @property
    def tau_f(self) -> np.ndarray:
        """The filtered command τ_f = f * τ_cmd, Eq. (5.6), N·m."""
        return self.filtered(self.tau_cmd)


@dataclass(frozen=True)
class Estimate:
    """The estimator run over one joint (:func:`estimate`).

    Attributes
    ----------
    e : (N,) ndarray
        Prediction error e(t), Eq. (5.14), N·m (filtered, motor side).
    theta : (N, 4) ndarray
        θ̂ = [B, Fc, Fs, Fτ] used at each sample.
    theta_final : (4,) ndarray
        θ̂ after the last sample.
    m0 : float
        M0 of Eq. (5.23) used.
    """

    e: np.ndarray  # (N,) prediction error, Eq. (5.14)
    theta: np.ndarray  # (N, 4) θ̂ used at each sample
    theta_final: np.ndarray  # (4,)
    m0: float


def front_end(settings: EstimatorSettings, joint: Joint, nominal: Friction, dt: float) -> FrontEnd:
    """The constants of ``steps.front_end_step`` for one joint with nominal friction ``nominal``.

    Parameters
    ----------
    settings : EstimatorSettings
        Filter gains, hold and stick settings.
    joint : Joint
        Gives γ and M = I_m γ.
    nominal : Friction
        The joint's nominal friction (Fc, Fs, Fτ, g1, g2 of the stick model and of Φ).
    dt : float
        Sample step, s.

    Returns
    -------
    FrontEnd
        The per-step constants.
    """
    alpha, beta = settings.filter_gains
    b0, b1, a = coefficients(alpha, beta, dt, settings.hold)
    return FrontEnd(a=a, b0=b0, b1=b1, alpha=float(alpha), beta=float(beta),
                    stick_velocity=float(settings.stick_velocity), stick_hold=float(settings.stick_hold),
                    gear_ratio=float(joint.gear_ratio), M=float(joint.M), Fc=float(nominal.Fc), Fs=float(nominal.Fs),
                    Ftau=float(nominal.Ftau), g1=float(nominal.g1), g2=float(nominal.g2))


def joint_regression(dq, tau_cmd, tau_s, joint: Joint, nominal: Friction, settings: EstimatorSettings,
                     dt: float, t=None, delta=None) -> JointRegression:
    """The regression r and Y_f of one joint from its own q̇, τ_cmd, τ_s (Eq. 5.6–5.13, 5.21).

    One compiled pass of ``steps.front_end_step``: r = f * (τ_cmd − τ_s/γ − Φσ + βM q̇) − αM q̇
    + αM e^{−βt} q̇(0) (the acceleration-free term of Eq. 5.10–5.12 folded in, see ``filters``)
    and the four columns of Y_f. σ is the stick-aware sign (``friction_sign``).
    ``delta`` (N,) is f * δ_i of Eq. (3.3)–(3.5) (centralized only).

    Parameters
    ----------
    dq : (N,) array_like
        Joint velocity q̇, rad/s, link side.
    tau_cmd : (N,) array_like
        Motor torque command, N·m, motor side.
    tau_s : (N,) array_like
        Joint torque-sensor reading, N·m, link side.
    joint : Joint
        Gives γ and M = I_m γ.
    nominal : Friction
        The joint's nominal friction.
    settings : EstimatorSettings
        Filter gains, hold and stick settings.
    dt : float
        Sample step, s.
    t : (N,) array_like, optional
        Sample times, s; default ``arange(N) * dt``.
    delta : (N,) array_like, optional
        f * δ_i, N·m, subtracted from r (centralized estimator).

    Returns
    -------
    JointRegression
        r, Y_f, the stuck flags and the breakaway per sample.
    """
    # contiguous read-only copies of strided columns (smaller than the outputs): one compiled loop
    dq, tau_cmd, tau_s = inputs(*(np.ascontiguousarray(x, dtype=np.float64) for x in (dq, tau_cmd, tau_s)))
    n = dq.size
    tt = np.arange(n) * dt if t is None else np.asarray(t, dtype=np.float64) - t[0]
    r = np.empty(n)
    Yf = np.empty((n, 4))
    stuck = np.empty(n, dtype=np.bool_)
    brk = np.empty(n)
    stick_f = np.empty(n)
    _regression_loop(front_end(settings, joint, nominal, dt), filter_memory(), dq, tau_cmd, tau_s, tt, r, Yf, stuck,
                     brk, stick_f)
    if delta is not None:
        r = r - delta
    alpha, beta = settings.filter_gains
    return JointRegression(r=r, Yf=Yf, tau_cmd=tau_cmd, stuck=stuck, brk=brk, stick_f=stick_f, alpha=alpha,
                           beta=beta, dt=dt, hold=settings.hold)


@njit(cache=True, nogil=True)
def _regression_loop(fe, mem, dq, tau_cmd, tau_s, tt, r, Yf, stuck, brk, stick_f):
    """``steps.front_end_step`` over a whole joint."""
    for k in range(dq.shape[0]):
        r[k], stuck[k], brk[k], mem = front_end_step(fe, mem, k, tt[k], dq[k], tau_cmd[k], tau_s[k])
        for c in range(4):
            Yf[k, c] = mem.y[YF + c]
        stick_f[k] = mem.y[STICK]


def friction_sign(dq, tau_cmd, tau_s, joint: Joint, nominal: Friction, stick_velocity: float,
                  stick_hold: float = 1.0) -> np.ndarray:
    """The stick-aware friction sign: sign(q̇), except while the joint sticks (|q̇| ≤ ``stick_velocity``).

    While stuck the friction balances the applied torque up to breakaway (Karnopp), so the "sign"
    is clip((τ_cmd − τ_s/γ) / (ĝ_l F̂c + F̂s), ±stick_hold). A larger ``stick_hold`` tolerates a
    real breakaway above the nominal one, but hides a free-swinging joint that has come to rest
    longer.

    Departure from the thesis (docs/design.md, Departures from the thesis): Eq. (2.22) with
    sign(0) = 0 says a resting joint has no friction, yet a joint at rest holds up to F̂c + F̂s
    (the simulator and real drives stick at start-up and at every reversal). Uses only this
    joint's own τ_cmd and τ_s, so detection stays distributed. A fault while the joint is stuck
    is only seen once the joint moves (it is harmless before).

    Parameters
    ----------
    dq, tau_cmd, tau_s : (N,) array_like
        As in :func:`joint_regression`.
    joint : Joint
        Gives γ.
    nominal : Friction
        Nominal Fc, Fs, g1, g2 of the breakaway.
    stick_velocity : float
        |q̇| at or below which the joint sticks, rad/s.
    stick_hold : float
        Bound of the "sign" while stuck.

    Returns
    -------
    (N,) ndarray
        The sign, in [−stick_hold, stick_hold] while stuck, else ±1.
    """
    from ..friction.model import g_load

    dq, tau_cmd, tau_s = inputs(*(np.ascontiguousarray(x, dtype=np.float64) for x in (dq, tau_cmd, tau_s)))
    brk = g_load(tau_s, joint.gear_ratio, nominal.g1, nominal.g2) * nominal.Fc + nominal.Fs
    out = np.empty(dq.size)
    _sign_loop(dq, tau_cmd, tau_s / joint.gear_ratio, brk, float(stick_velocity), float(stick_hold), out)
    return out


@njit(cache=True, nogil=True)
def _sign_loop(dq, tau_cmd, x, brk, stick_velocity, stick_hold, out):
    for k in range(dq.shape[0]):
        out[k] = stick_aware_sign(dq[k], tau_cmd[k], x[k], brk[k], stick_velocity, stick_hold)[0]


def m0_for(nominal: Friction, settings: EstimatorSettings) -> float:
    """M0 of Eq. (5.23): ``settings.m0``, or ``m0_factor`` · ‖θ_nominal‖.

    Parameters
    ----------
    nominal : Friction
        The joint's nominal friction (θ_nominal = ``nominal.theta``).
    settings : EstimatorSettings
        Gives ``m0`` and ``m0_factor``.

    Returns
    -------
    float
        M0.
    """
    return float(settings.m0 if settings.m0 is not None else settings.m0_factor * np.linalg.norm(nominal.theta))


def adaptive_law(settings: EstimatorSettings, scale: np.ndarray, m0: float, dt: float) -> AdaptiveLaw:
    """The constants of ``steps.predict_and_adapt`` for a joint whose parameter scales are ``scale`` (4,).

    The normalized law works in relative parameters θ_j/θ̂_nom,j (Γ_eff = Γ diag(θ_nom²)), so
    B, Fc, Fs and Fτ — whose regressor columns differ by four orders of magnitude — adapt at
    comparable relative rates; so does the rls law (P(0) = rls_p0 · I in those units). The rls
    law's covariance is an array updated in place by each step: build one law per pass.

    Parameters
    ----------
    settings : EstimatorSettings
        Adaptation, gains, σ0 and the estimator (``nominal`` and ``momentum`` freeze θ̂).
    scale : (4,) array_like
        Parameter scales of the normalized law, usually the nominal θ.
    m0 : float
        M0 of Eq. (5.23) (:func:`m0_for`).
    dt : float
        Sample step h, s.

    Returns
    -------
    AdaptiveLaw
        The per-step constants.
    """
    gamma = np.asarray(settings.gamma, dtype=np.float64)
    size = np.abs(np.asarray(scale, dtype=np.float64))
    size = np.where(size > 0, size, 1.0)
    if settings.adaptation == "normalized":
        gamma = gamma * size ** 2
    adaptive = {"normalized": NORMALIZED, "rls": RLS}.get(settings.adaptation, GRADIENT)
    mode = FROZEN if settings.estimator in ("nominal", "momentum") else adaptive
    g0, g1, g2, g3 = (float(g) for g in gamma)
    s0, s1, s2, s3 = (float(x) for x in size)
    return AdaptiveLaw(mode=mode, dt=float(dt), sigma0=float(settings.sigma0), rate=float(settings.normalized_rate),
                       eps=float(settings.normalized_eps), gamma=(g0, g1, g2, g3), m0=float(m0),
                       scale=(s0, s1, s2, s3), forget=1.0 - float(dt) / settings.rls_memory,
                       p_max=float(settings.rls_p_max), P=np.eye(4) * settings.rls_p0)


def estimate(reg: JointRegression, theta0, settings: EstimatorSettings, dt: float, m0: float,
             nominal_theta=None) -> Estimate:
    """Run the estimator over a whole joint: θ̂(t) by Eq. (5.22)–(5.23) and e(t) by Eq. (5.14).

    ``nominal_theta`` sets the parameter scales of the normalized law (default ``theta0``).

    Parameters
    ----------
    reg : JointRegression
        r and Y_f of the joint (:func:`joint_regression`).
    theta0 : (4,) array_like
        θ̂(0) = [B, Fc, Fs, Fτ].
    settings : EstimatorSettings
        The adaptive law's settings.
    dt : float
        Sample step h, s.
    m0 : float
        M0 of Eq. (5.23).
    nominal_theta : (4,) array_like, optional
        Parameter scales of the normalized law.

    Returns
    -------
    Estimate
        e(t), θ̂(t) and θ̂ after the last sample.
    """
    theta0 = np.asarray(theta0, dtype=np.float64)
    law = adaptive_law(settings, theta0 if nominal_theta is None else nominal_theta, m0, dt)
    e = np.empty_like(reg.r)
    theta = np.empty((reg.r.size, 4))
    th0, th1, th2, th3 = (float(x) for x in theta0)
    final = _adapt_loop(law, reg.r, reg.Yf, (th0, th1, th2, th3), e, theta)
    return Estimate(e=e, theta=theta, theta_final=np.array(final), m0=m0)


@njit(cache=True, nogil=True)
def _adapt_loop(law, r, Yf, theta, e_out, theta_out):
    """``steps.predict_and_adapt`` over a whole joint from θ̂(0) = ``theta``; returns θ̂ final."""
    for k in range(r.shape[0]):
        for c in range(4):
            theta_out[k, c] = theta[c]
        e_out[k], theta = predict_and_adapt(law, theta, r[k], Yf[k, 0], Yf[k, 1], Yf[k, 2], Yf[k, 3])
    return theta


def adaptation_time_constant(Yf: np.ndarray, gamma=THESIS_GAMMA) -> np.ndarray:
    """Time constants (s) of the plain law Eq. (5.22), slowest last.

    Along the principal directions of Γ^{1/2} E[Y_fᵀ Y_f] Γ^{1/2}: how long θ̂ takes to converge
    per direction.

    Parameters
    ----------
    Yf : (N, 4) ndarray
        Filtered regressor Y_f of a joint.
    gamma : sequence of 4 float
        diag(Γ); default the thesis's.

    Returns
    -------
    (4,) ndarray
        The time constants, s, ascending (inf along a direction Y_f does not excite).
    """
    g = np.sqrt(np.asarray(gamma, dtype=float))
    R = (Yf.T @ Yf) / max(len(Yf), 1)
    lam = np.linalg.eigvalsh(g[:, None] * R * g[None, :])
    with np.errstate(divide="ignore"):
        return np.sort(np.where(lam > 0, 1.0 / lam, np.inf))


# ------------------------------------------------------------------------------------------------
# centralized: the coupling term δ_i of Eq. (3.3)–(3.5), filtered without accelerations

def _rodrigues(axis: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations about a unit axis by angles q."""
    k = np.asarray(axis, dtype=float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
    return np.eye(3)[None] + s * K[None] + (1 - c) * (K @ K)[None]


def joint_axes(joints, q: np.ndarray) -> np.ndarray:
    """(N, J, 3) joint axes z_j in the base frame (rotor axes z_mj = z_j, see robot.py).

    Parameters
    ----------
    joints : sequence of Joint
        The joints from the base outwards (their ``axis``).
    q : (N, J) ndarray
        Joint angles, rad.

    Returns
    -------
    (N, J, 3) ndarray
        Unit axis of each joint at each sample.
    """
    n, nj = q.shape
    R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    z = np.empty((n, nj, 3))
    for j, jt in enumerate(joints):
        ax = np.asarray(jt.axis, dtype=float)
        z[:, j, :] = R @ ax
        R = R @ _rodrigues(ax, q[:, j])
    return z


def filtered_coupling(joints, q: np.ndarray, dq: np.ndarray, settings: EstimatorSettings, dt: float) -> np.ndarray:
    """The filtered coupling f * δ_i of every joint, (N, J), Eq. (3.3)–(3.5), without measured accelerations.

    By parts:

    f * (c q̈_j) = α c q̇_j − β f*(c q̇_j) − α e^{−βt} c(0) q̇_j(0) − f*(ċ q̇_j), c = I_mi z_iᵀ z_j.

    Parameters
    ----------
    joints : sequence of Joint
        The joints from the base outwards (axes, rotor inertias).
    q, dq : (N, J) ndarray
        Joint angles (rad) and velocities (rad/s) of every joint.
    settings : EstimatorSettings
        Filter gains α, β and hold.
    dt : float
        Sample step, s.

    Returns
    -------
    (N, J) ndarray
        f * δ_i, N·m, motor side; column 0 (the base joint) is zero.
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
