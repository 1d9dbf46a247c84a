"""The compiled controller law of :mod:`mrrtool.control`: the numba kernels (thesis sec. 3.3-3.4).

``passive_torque`` is Eq. (3.7), ``controller_step`` one control sample of Eq. (3.11),
(3.15)-(3.35) for every joint, ``run_controller`` the same over recorded arrays; the readings and
departures they implement are in :mod:`mrrtool.control`'s docstring. They live apart from the
parameters (``Gains``, ``controller_arrays``) so that importing those, as the option tables and
``--help`` do, loads no numba; ``mrrtool.control`` exports them by name, imported on first use.
"""

from __future__ import annotations

import numpy as np

from .control import (
    _B,
    _BN,
    _ED,
    _EP,
    _EU,
    _EV,
    _FC,
    _FCN,
    _FMN,
    _FMP,
    _FS,
    _FSN,
    _FTAU,
    _FTAUN,
    _G1,
    _G2,
    _GAMMA,
    _IM,
    _K1,
    _K2,
    _K3,
    _LAM,
    _LOAD,
    _M,
    _RFQ,
    _RFV,
    _RJD,
    _RV,
    _SB,
    _TDB,
    _VDB,
)
from .jit import inputs, njit

__all__ = ["controller_step", "passive_torque", "run_controller"]


@njit(cache=True)
def _sat(x, rho, eps):
    """Scalar saturation-type robust term of Eq. (3.21)."""
    ax = abs(x)
    if ax > eps:
        return -rho * x / ax
    return -rho * x / eps


@njit(cache=True)
def _sat_gain(norm, rho, eps):
    """Factor g with sat-robust(x) = −g·x for a vector of norm ``norm``, Eq. (3.23), (3.28), (3.33)."""
    if norm > eps:
        return rho / norm
    return rho / eps


@njit(cache=True)
def passive_torque(dq, tau_s, fm_pos, fm_neg, v_db, t_db):
    """Passive-mode feed-forward τ = F_m sign(q̇), Eq. (3.7), with the dead-band logic above.

    Parameters
    ----------
    dq : float
        Link velocity q̇ (rad/s).
    tau_s : float
        Torque sensor (N·m, link side); a push τ_ext gives τ_s = −τ_ext.
    fm_pos, fm_neg : float
        F_m for positive and negative motion (N·m, motor side, ``Joint.compensation``).
    v_db, t_db : float
        Velocity (rad/s) and torque (N·m) dead bands (``PassiveParams``).

    Returns
    -------
    float
        Motor torque (N·m): ``fm_pos``, ``-fm_neg`` or 0 inside both dead bands.

    References
    ----------
    Thesis Eq. (3.6)–(3.7), sec. 3.3 (passive working mode).

    Examples
    --------
    Moving forward, pushed forward while still at rest, and at rest with a torque inside the band:

    >>> from mrrtool.control import passive_torque
    >>> passive_torque(0.05, 0.0, 0.046, 0.040, 0.01, 0.1)
    0.046
    >>> passive_torque(0.0, -0.5, 0.046, 0.040, 0.01, 0.1)
    0.046
    >>> passive_torque(0.0, 0.05, 0.046, 0.040, 0.01, 0.1)
    0.0
    """
    if dq > v_db:
        return fm_pos
    if dq < -v_db:
        return -fm_neg
    if tau_s < -t_db:
        return fm_pos
    if tau_s > t_db:
        return -fm_neg
    return 0.0


@njit(cache=True)
def controller_step(P, TH, THK, iY, iI, iJ, hist, mode, q, dq, tau_s, qd, tau_ff, comp, dt,
                    tau_out, u_out, e_out):
    """One control sample for all joints (each joint uses only its own signals).

    Parameters
    ----------
    P, TH, THK : from ``controller_arrays``.
    iY, iI, iJ, hist : controller state (``new_state``), updated in place.
    mode : (n,) MODE_PASSIVE / MODE_ACTIVE / MODE_TORQUE.
    q, dq, tau_s, qd : (n,) measured angle (rad), velocity (rad/s), torque sensor (N·m, link
        side) and desired angle (rad).
    tau_ff : (n,) torque-mode command (N·m, motor side); comp : (n,) passive compensation scale
        (1 = Eq. (3.7), 0 = no compensation).
        Every caller passes these seven as writable float64 arrays (its own scratch rows): one
        compiled version serves the simulator, the replay and ``DistributedController``.
    dt : time since the previous sample (s); 0 on the first sample.
    tau_out, u_out, e_out : (n,) outputs τ_i (Eq. 3.11), u_i (Eq. 3.35; 0 when not active), e_i.

    References
    ----------
    Thesis Eq. (3.11), (3.15)–(3.35) (active mode), Eq. (3.7) (passive mode).

    Examples
    --------
    First sample (dt = 0) of ``mrr-2link`` holding q_d = 0 with joint 1 at 0.01 rad, at rest,
    sensing 0.2 N·m: r = λe = 0.3, a = −λ²e = −9, so u = M a − ρ_fq (robust term, |r| > ε_u)
    = 1.6968e-3 · (−9) − 0.004 and τ = τ_s/γ + u = 0.2/101 + u:

    >>> import numpy as np
    >>> from mrrtool.control import controller_arrays, controller_step, new_state
    >>> from mrrtool.log import MODE_ACTIVE
    >>> from mrrtool.robot import load_robot
    >>> P, TH, THK = controller_arrays(load_robot("mrr-2link"))
    >>> tau, u, e = np.zeros(2), np.zeros(2), np.zeros(2)
    >>> mode = np.full(2, float(MODE_ACTIVE))
    >>> q, zero, tau_s = np.array([0.01, 0.0]), np.zeros(2), np.array([0.2, 0.0])
    >>> controller_step(P, TH, THK, *new_state(2), mode, q, zero, tau_s, zero, zero, np.ones(2), 0.0,
    ...                 tau, u, e)
    >>> round(float(u[0]), 7), round(float(tau[0]), 7), float(u[1]), float(tau[1])
    (-0.0192712, -0.017291, 0.0, 0.0)
    """
    n = q.shape[0]
    for i in range(n):
        # desired velocity/acceleration from the q_d samples (backward differences)
        cnt = hist[i, 2]
        dqd = 0.0
        ddqd = 0.0
        if cnt >= 1.0 and dt > 0.0:
            dqd = (qd[i] - hist[i, 0]) / dt
            if cnt >= 2.0:
                ddqd = (dqd - hist[i, 1]) / dt
        hist[i, 0] = qd[i]
        hist[i, 1] = dqd
        hist[i, 2] = min(cnt + 1.0, 2.0)
        e = q[i] - qd[i]
        e_out[i] = e
        m = mode[i]
        if m == 0:  # passive, Eq. (3.7)
            u_out[i] = 0.0
            tau_out[i] = comp[i] * passive_torque(dq[i], tau_s[i], P[i, _FMP], P[i, _FMN], P[i, _VDB], P[i, _TDB])
            continue
        if m == 2:  # open-loop torque
            u_out[i] = 0.0
            tau_out[i] = tau_ff[i]
            continue
        gam = P[i, _GAMMA]
        im = P[i, _IM]
        M = P[i, _M]
        lam = P[i, _LAM]
        de = dq[i] - dqd
        r = de + lam * e                       # (3.16)
        a = ddqd - 2.0 * lam * de - lam * lam * e  # (3.17)
        v = dq[i]
        # sign(q̇), from the motion trend q̇_d inside the dead band (module docstring)
        s = 0.0
        if v > P[i, _SB]:
            s = 1.0
        elif v < -P[i, _SB]:
            s = -1.0
        elif dqd > 0.0:
            s = 1.0
        elif dqd < 0.0:
            s = -1.0
        if s < 0.0:  # the nominal friction of the direction of motion
            fb, fc, fs, ft = P[i, _BN], P[i, _FCN], P[i, _FSN], P[i, _FTAUN]
        else:
            fb, fc, fs, ft = P[i, _B], P[i, _FC], P[i, _FS], P[i, _FTAU]
        ex = np.exp(-ft * v * v)          # minus sign as in (2.21); (3.20) prints +
        tl = tau_s[i] / gam
        gl = 1.0 + P[i, _G1] * abs(tl) + P[i, _G2] * tl * tl  # g_l (2.23) on τ_s/γ (docs/design.md)
        y0 = v
        y1 = gl * s
        y2 = ex * s
        y3 = -fs * v * v * ex * s
        coul = fc
        if P[i, _LOAD] > 0.5:
            coul = gl * fc
        u = M * a + fb * v + (coul + fs * ex) * s
        u += _sat(r, P[i, _RFQ], P[i, _EU])       # u_u, (3.21)
        # parametric compensators (3.22), (3.23): ς = Yᵀ r
        z0 = y0 * r
        z1 = y1 * r
        z2 = y2 * r
        z3 = y3 * r
        iY[i, 0] += dt * z0
        iY[i, 1] += dt * z1
        iY[i, 2] += dt * z2
        iY[i, 3] += dt * z3
        gv = _sat_gain(np.sqrt(z0 * z0 + z1 * z1 + z2 * z2 + z3 * z3), P[i, _RFV], P[i, _EP])
        k1 = P[i, _K1]
        u += y0 * (-k1 * iY[i, 0] - gv * z0) + y1 * (-k1 * iY[i, 1] - gv * z1)
        u += y2 * (-k1 * iY[i, 2] - gv * z2) + y3 * (-k1 * iY[i, 3] - gv * z3)
        # acceleration coupling of the lower joints (3.24)-(3.28)
        for j in range(i):
            c0 = im * TH[i, j]
            c1 = im
            s0 = c0 * r
            s1 = c1 * r
            iI[i, j, 0] += dt * s0
            iI[i, j, 1] += dt * s1
            g = _sat_gain(np.sqrt(s0 * s0 + s1 * s1), P[i, _RJD], P[i, _ED])
            u += c0 * (-P[i, _K2] * iI[i, j, 0] - g * s0) + c1 * (-P[i, _K2] * iI[i, j, 1] - g * s1)
        # velocity-product coupling (3.29)-(3.33), j = 2..i-1, k < j (1-based)
        for j in range(1, i):
            for k in range(j):
                c0 = im * THK[i, k, j]
                c1 = im
                b0 = c0 * r
                b1 = c1 * r
                iJ[i, k, j, 0] += dt * b0
                iJ[i, k, j, 1] += dt * b1
                g = _sat_gain(np.sqrt(b0 * b0 + b1 * b1), P[i, _RV], P[i, _EV])
                u += c0 * (-P[i, _K3] * iJ[i, k, j, 0] - g * b0) + c1 * (-P[i, _K3] * iJ[i, k, j, 1] - g * b1)
        u_out[i] = u
        tau_out[i] = tau_s[i] / gam + u     # (3.11)


def run_controller(P, TH, THK, t, mode, q, dq, tau_s, qd, tau_ff, comp):
    """The controller over recorded arrays (N, n), open loop. Returns τ, u, e (N, n).

    The recorded arrays reach the compiled loop as read-only float64 views (``jit.inputs``): a
    log's arrays and arrays made by the caller run the same compiled code.
    """
    return _run_controller(P, TH, THK, *inputs(t, mode, q, dq, tau_s, qd, tau_ff, comp))


@njit(cache=True)
def _run_controller(P, TH, THK, t, mode, q, dq, tau_s, qd, tau_ff, comp):
    """``run_controller``'s loop; each sample's rows are copied into writable scratch rows for
    ``controller_step``."""
    N, n = q.shape
    iY = np.zeros((n, 4))
    iI = np.zeros((n, n, 2))
    iJ = np.zeros((n, n, n, 2))
    hist = np.zeros((n, 3))
    tau = np.zeros((N, n))
    u = np.zeros((N, n))
    e = np.zeros((N, n))
    row = np.empty((7, n))
    for k in range(N):
        dt = 0.0
        if k > 0:
            dt = t[k] - t[k - 1]
        row[0], row[1], row[2], row[3] = mode[k], q[k], dq[k], tau_s[k]
        row[4], row[5], row[6] = qd[k], tau_ff[k], comp[k]
        controller_step(P, TH, THK, iY, iI, iJ, hist, row[0], row[1], row[2], row[3], row[4],
                        row[5], row[6], dt, tau[k], u[k], e[k])
    return tau, u, e
