"""The integrator kernel (numba): serial-chain link dynamics, joint modules, sensors, controller.

Model (thesis Eq. 3.1-3.5 with the friction of Eq. 2.16-2.23), per joint i, in link-side angle units:

- motor (rotor reflected through γ): state q_mi, q̇_mi; Eq. (3.1)–(3.5):
  M_i q̈_mi + δ_i + Fr_i(q̇_mi, τ_si) + τ_si/γ_i = τ_act,i,  M_i = I_mi γ_i,
  δ_i = I_mi z_iᵀ ω̇_{i−1} (rotor axis ∥ joint axis), ω̇_{i−1} from the links' q̈, q̇;
- reducer: a stiff spring-damper between motor and link (our choice, so τ_s is a state):
  τ_si = K_i (q_mi − q_i) + D_i (q̇_mi − q̇_i)  (link side; this is what the sensor measures);
- links: rigid serial revolute chain, M_L(q) q̈ + h(q, q̇) = τ_s + τ_ext (h = Coriolis,
  centrifugal and gravity by recursive Newton–Euler; M_L from the link Jacobians). The rotors'
  inertial reaction on the links is neglected, as in the thesis's model.

Friction: static Eq. (2.22) is integrated implicitly in its set-valued part (exact stick–slip:
the motor sticks when the torque impulse over a step cannot overcome g_l Fc + Fs); LuGre
Eq. (2.16) with the bristle state integrated exactly over a step for frozen q̇. Either takes
B, Fc, Fs, Fτ of the direction of motion (at rest: of the push), the robot file's
``friction_negative`` for q̇ < 0 (docs/design.md, Direction-dependent friction).
Integration: semi-implicit (symplectic) Euler at ``dt/n_sub``; controller and sensors at ``dt``
(zero-order hold). Sensors: motor encoder quantised at the link-side resolution, velocity by
differentiation of the encoder followed by the drive's first-order low-pass, torque sensor
+ bias + pre-drawn Gaussian noise.

Caching: the kernels are compiled once and cached by the policy of ``mrrtool.jit`` (a user cache
folder keyed by mrrtool's sources, so editing ``mrrtool/control.py`` rebuilds ``simulate_kernel``).
"""

from __future__ import annotations

import numpy as np

from ..control import controller_step
from ..jit import njit
from .layout import (
    BN,
    DH,
    F_FREE,
    F_NONE,
    F_RAMP,
    F_SAT,
    FC,
    FCN,
    FS,
    FSN,
    FTAU,
    FTAUN,
    G1,
    G2,
    GAMMA,
    IM,
    KH,
    MASS,
    P0,
    P1,
    TLIM,
    B,
    D,
    K,
)


@njit(cache=True)
def _rot(ax, ang, R):
    """Rodrigues rotation matrix about unit axis ``ax`` by ``ang`` into R."""
    c = np.cos(ang)
    s = np.sin(ang)
    v = 1.0 - c
    x, y, z = ax[0], ax[1], ax[2]
    R[0, 0] = c + x * x * v
    R[0, 1] = x * y * v - z * s
    R[0, 2] = x * z * v + y * s
    R[1, 0] = y * x * v + z * s
    R[1, 1] = c + y * y * v
    R[1, 2] = y * z * v - x * s
    R[2, 0] = z * x * v - y * s
    R[2, 1] = z * y * v + x * s
    R[2, 2] = c + z * z * v


@njit(cache=True)
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def kinematics(origin, axis, com, inertia, q, z, o, c, Iw, R, Rj, R2):
    """World-frame joint axes z, joint origins o, centres of mass c, inertias Iw at q.
    R, Rj, R2: (3, 3) scratch."""
    n = q.shape[0]
    for a in range(3):
        for b in range(3):
            R[a, b] = 1.0 if a == b else 0.0
    for i in range(n):
        for a in range(3):
            o[i, a] = (o[i - 1, a] if i > 0 else 0.0) + R[a, 0] * origin[i, 0] + R[a, 1] * origin[i, 1] + R[a, 2] * origin[i, 2]
            z[i, a] = R[a, 0] * axis[i, 0] + R[a, 1] * axis[i, 1] + R[a, 2] * axis[i, 2]
        _rot(axis[i], q[i], Rj)
        for a in range(3):
            for b in range(3):
                R2[a, b] = R[a, 0] * Rj[0, b] + R[a, 1] * Rj[1, b] + R[a, 2] * Rj[2, b]
        for a in range(3):
            for b in range(3):
                R[a, b] = R2[a, b]
        for a in range(3):
            c[i, a] = o[i, a] + R[a, 0] * com[i, 0] + R[a, 1] * com[i, 1] + R[a, 2] * com[i, 2]
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for m in range(3):
                    acc += R[a, m] * inertia[i, m] * R[b, m]
                Iw[i, a, b] = acc


@njit(cache=True)
def mass_matrix(mass, z, o, c, Iw, ML, v3):
    """Link inertia matrix M_L(q) = Σ_k m_k Jv_kᵀ Jv_k + Jω_kᵀ Iw_k Jω_k. v3: (3, 3) scratch."""
    n = z.shape[0]
    tmp_a = v3[0]
    tmp_b = v3[1]
    d = v3[2]
    for a in range(n):
        for b in range(a, n):
            acc = 0.0
            for k in range(b, n):
                for m in range(3):
                    d[m] = c[k, m] - o[a, m]
                _cross(z[a], d, tmp_a)
                for m in range(3):
                    d[m] = c[k, m] - o[b, m]
                _cross(z[b], d, tmp_b)
                acc += mass[k] * (tmp_a[0] * tmp_b[0] + tmp_a[1] * tmp_b[1] + tmp_a[2] * tmp_b[2])
                for m in range(3):
                    for p in range(3):
                        acc += z[a, m] * Iw[k, m, p] * z[b, p]
            ML[a, b] = acc
            ML[b, a] = acc


@njit(cache=True)
def bias_torques(mass, z, o, c, Iw, dq, grav, h, w, wd, ao, F, N, v9):
    """h(q, q̇) = C(q, q̇) q̇ + G(q) by recursive Newton–Euler with q̈ = 0.
    w, wd, ao, F, N: (n, 3) scratch; v9: (9, 3) scratch."""
    n = z.shape[0]
    t1 = v9[0]
    t2 = v9[1]
    d = v9[2]
    wp = v9[3]
    wdp = v9[4]
    aop = v9[5]
    op = v9[6]
    f = v9[7]
    nn = v9[8]
    for m in range(3):
        aop[m] = -grav[m]
        wp[m] = 0.0
        wdp[m] = 0.0
        op[m] = 0.0
        f[m] = 0.0
        nn[m] = 0.0
    for i in range(n):
        for m in range(3):
            d[m] = o[i, m] - op[m]
        _cross(wdp, d, t1)
        _cross(wp, d, t2)
        _cross(wp, t2, d)
        for m in range(3):
            ao[i, m] = aop[m] + t1[m] + d[m]
        _cross(wp, z[i], t1)
        for m in range(3):
            w[i, m] = wp[m] + z[i, m] * dq[i]
            wd[i, m] = wdp[m] + t1[m] * dq[i]
        # com acceleration and link wrench
        for m in range(3):
            d[m] = c[i, m] - o[i, m]
        _cross(wd[i], d, t1)
        _cross(w[i], d, t2)
        _cross(w[i], t2, d)
        for m in range(3):
            F[i, m] = mass[i] * (ao[i, m] + t1[m] + d[m])
        for m in range(3):
            t1[m] = Iw[i, m, 0] * w[i, 0] + Iw[i, m, 1] * w[i, 1] + Iw[i, m, 2] * w[i, 2]
            t2[m] = Iw[i, m, 0] * wd[i, 0] + Iw[i, m, 1] * wd[i, 1] + Iw[i, m, 2] * wd[i, 2]
        _cross(w[i], t1, d)
        for m in range(3):
            N[i, m] = t2[m] + d[m]
        for m in range(3):
            wp[m] = w[i, m]
            wdp[m] = wd[i, m]
            aop[m] = ao[i, m]
            op[m] = o[i, m]
    for i in range(n - 1, -1, -1):
        # moment about o_i: N_i + (c_i - o_i) x F_i + n_{i+1} + (o_{i+1} - o_i) x f_{i+1}
        if i < n - 1:
            for m in range(3):
                d[m] = o[i + 1, m] - o[i, m]
            _cross(d, f, t1)
        else:
            t1[:] = 0.0
        for m in range(3):
            d[m] = c[i, m] - o[i, m]
        _cross(d, F[i], t2)
        for m in range(3):
            nn[m] = N[i, m] + t2[m] + nn[m] + t1[m]
            f[m] = F[i, m] + f[m]
        h[i] = z[i, 0] * nn[0] + z[i, 1] * nn[1] + z[i, 2] * nn[2]


@njit(cache=True)
def _solve_spd(A, b, x, L, y):
    """x = A⁻¹ b for a small symmetric positive-definite A (Cholesky; L (n, n), y (n,) scratch)."""
    n = b.shape[0]
    for i in range(n):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                L[i, i] = np.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@njit(cache=True)
def new_work(n):
    """Scratch arrays of ``link_accel`` (allocated once per simulation)."""
    return (np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3, 3)), np.zeros((n, n)), np.zeros(n),
            np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((n, 3)),
            np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((9, 3)),
            np.zeros(n), np.zeros((n, n)), np.zeros(n))


@njit(cache=True)
def link_accel(PP, origin, axis, com, inertia, grav, q, dq, tau, ddq, z, wk):
    """Link accelerations q̈ = M_L⁻¹ (τ − h) for generalized link torques τ; fills z (axes).
    wk: ``new_work(n)``."""
    o, c, Iw, ML, h, R, Rj, R2, v3, w, wd, ao, F, N, v9, rhs, L, y = wk
    kinematics(origin, axis, com, inertia, q, z, o, c, Iw, R, Rj, R2)
    mass_matrix(PP[:, MASS], z, o, c, Iw, ML, v3)
    bias_torques(PP[:, MASS], z, o, c, Iw, dq, grav, h, w, wd, ao, F, N, v9)
    for i in range(q.shape[0]):
        rhs[i] = tau[i] - h[i]
    _solve_spd(ML, rhs, ddq, L, y)


@njit(cache=True)
def link_terms(PP, origin, axis, com, inertia, grav, q, dq):
    """(M_L(q), h(q, q̇), z(q)) for tests and callers outside the kernel."""
    n = q.shape[0]
    wk = new_work(n)
    o, c, Iw, ML, h, R, Rj, R2, v3, w, wd, ao, F, N, v9, rhs, L, y = wk
    z = np.zeros((n, 3))
    kinematics(origin, axis, com, inertia, q, z, o, c, Iw, R, Rj, R2)
    mass_matrix(PP[:, MASS], z, o, c, Iw, ML, v3)
    bias_torques(PP[:, MASS], z, o, c, Iw, dq, grav, h, w, wd, ao, F, N, v9)
    return ML.copy(), h.copy(), z


@njit(cache=True)
def gravity_torques(PP, origin, axis, com, inertia, grav, q):
    """G(q): the static link torques the reducers must deliver (for initial equilibrium)."""
    return link_terms(PP, origin, axis, com, inertia, grav, q, np.zeros(q.shape[0]))[1]


@njit(cache=True)
def _g_load(tau_s, gam, g1, g2):
    t = tau_s / gam
    return 1.0 + g1 * abs(t) + g2 * t * t


@njit(cache=True)
def simulate_kernel(PP, origin, axis, com, inertia, grav, lugre, n_sub, t,
                    CP, TH, THK, mode, qd, tau_ff, comp, tau_ext_in, hand_on, q_hand,
                    ftype, fk, ftime, framp, ftmax, res, vel_alpha, noisy, tau_noise, bias,
                    x, mem, iY, iI, iJ, hist, k0, k1, out):
    """Closed-loop simulation over the control samples ``t[k0:k1]`` of ``t`` (N,).

    The run's state is in the arrays passed in and carried over from one call to the next, so a
    run in pieces (``k0, k1`` consecutive ranges) is bit for bit the run in one call:

    x : (5, n) [q, q̇, q_m, q̇_m, z_lugre], the initial state on the first call.
    mem : (``layout.MEMORY_ROWS``, n) zeros on the first call: the sensors' and actuators' memory.
    iY, iI, iJ, hist : the controllers' state (``control.new_state``).
    out : (14, N, n) filled at ``k0:k1`` with: 0 q_meas, 1 dq_meas, 2 tau_s_meas, 3 tau_cmd, 4 u,
        5 tau_act, 6 tau_ext, 7 q_link, 8 dq_link, 9 q_motor, 10 dq_motor, 11 tau_s_true, 12 e,
        13 friction (motor-side friction torque at the sample).
    """
    N = t.shape[0]
    n = PP.shape[0]
    q = x[0]
    dq = x[1]
    qm = x[2]
    dqm = x[3]
    zl = x[4]
    dqmeas = mem[0]
    prev_enc = mem[1]
    tau_cmd = mem[2]
    u = mem[3]
    e = mem[4]
    sat_sign = mem[5]
    fr_rec = mem[6]
    hand_ref = mem[7]
    z = np.zeros((n, 3))
    ddq = np.zeros(n)
    tau_s = np.zeros(n)
    tl = np.zeros(n)
    qmeas = np.zeros(n)
    tsmeas = np.zeros(n)
    tau_act = np.zeros(n)
    text = np.zeros(n)
    ref = np.empty((4, n))  # the sample's mode, q_d, τ_ff, compensation as writable rows for controller_step
    wk = new_work(n)
    for k in range(k0, k1):
        dt = t[k + 1] - t[k] if k + 1 < N else (t[k] - t[k - 1] if k > 0 else 1e-3)
        dt_prev = t[k] - t[k - 1] if k > 0 else 0.0
        # ---- sensors at t_k
        for i in range(n):
            ts = PP[i, K] * (qm[i] - q[i]) + PP[i, D] * (dqm[i] - dq[i])
            tau_s[i] = ts
            if noisy:
                enc = np.floor(qm[i] / res[i] + 0.5) * res[i]
                if k == 0:
                    dqmeas[i] = 0.0
                else:
                    raw = (enc - prev_enc[i]) / dt_prev
                    dqmeas[i] += vel_alpha[i] * (raw - dqmeas[i])
                prev_enc[i] = enc
                qmeas[i] = enc
                tsmeas[i] = ts + bias[i] + tau_noise[k, i]
            else:
                qmeas[i] = qm[i]
                dqmeas[i] = dqm[i]
                tsmeas[i] = ts
        # ---- controller
        ref[0], ref[1], ref[2], ref[3] = mode[k], qd[k], tau_ff[k], comp[k]
        controller_step(CP, TH, THK, iY, iI, iJ, hist, ref[0], qmeas, dqmeas, tsmeas, ref[1],
                        ref[2], ref[3], dt_prev, tau_cmd, u, e)
        # ---- actuator (limits, faults)
        for i in range(n):
            lim = PP[i, TLIM]
            cmd = tau_cmd[i]
            act = min(max(cmd, -lim), lim)
            if ftype[i] != F_NONE and k >= fk[i]:
                if ftype[i] == F_FREE:
                    act = 0.0
                elif ftype[i] == F_RAMP:
                    act = min(max(cmd - framp[i] * (t[k] - ftime[i]), -lim), lim)
                elif ftype[i] == F_SAT:
                    if k == fk[i]:
                        sat_sign[i] = 1.0 if cmd >= 0.0 else -1.0
                    act = ftmax[i] * sat_sign[i]
            tau_act[i] = act
        # ---- record
        for i in range(n):
            out[0, k, i] = qmeas[i]
            out[1, k, i] = dqmeas[i]
            out[2, k, i] = tsmeas[i]
            out[3, k, i] = tau_cmd[i]
            out[4, k, i] = u[i]
            out[5, k, i] = tau_act[i]
            out[7, k, i] = q[i]
            out[8, k, i] = dq[i]
            out[9, k, i] = qm[i]
            out[10, k, i] = dqm[i]
            out[11, k, i] = tau_s[i]
            out[12, k, i] = e[i]
        # ---- hand engagement: its target is relative to the link angle at engagement
        for i in range(n):
            if hand_on[k, i] > 0.0 and (k == 0 or hand_on[k - 1, i] <= 0.0):
                hand_ref[i] = q[i]
        # ---- integrate to t_{k+1}
        h = dt / n_sub
        for sub in range(n_sub):
            for i in range(n):
                tau_s[i] = PP[i, K] * (qm[i] - q[i]) + PP[i, D] * (dqm[i] - dq[i])
                te = tau_ext_in[k, i]
                if hand_on[k, i] > 0.0:
                    te += PP[i, KH] * (hand_ref[i] + q_hand[k, i] - q[i]) - PP[i, DH] * dq[i]
                text[i] = te
                tl[i] = tau_s[i] + te
            if sub == 0:
                for i in range(n):
                    out[6, k, i] = text[i]
            link_accel(PP, origin, axis, com, inertia, grav, q, dq, tl, ddq, z, wk)
            # motors (δ from the links' motion before this sub-step's update)
            for i in range(n):
                im = PP[i, IM]
                gam = PP[i, GAMMA]
                M = im * gam
                dl = 0.0
                if i > 0:
                    # ω̇_{i-1} = Σ_{j<i} z_j q̈_j + Σ_{k<j<i} (z_k × z_j) q̇_k q̇_j
                    w0 = 0.0
                    w1 = 0.0
                    w2 = 0.0
                    for j in range(i):
                        w0 += z[j, 0] * ddq[j]
                        w1 += z[j, 1] * ddq[j]
                        w2 += z[j, 2] * ddq[j]
                        for kk in range(j):
                            cx = z[kk, 1] * z[j, 2] - z[kk, 2] * z[j, 1]
                            cy = z[kk, 2] * z[j, 0] - z[kk, 0] * z[j, 2]
                            cz = z[kk, 0] * z[j, 1] - z[kk, 1] * z[j, 0]
                            pq = dq[kk] * dq[j]
                            w0 += cx * pq
                            w1 += cy * pq
                            w2 += cz * pq
                    dl = im * (z[i, 0] * w0 + z[i, 1] * w1 + z[i, 2] * w2)
                v = dqm[i]
                gl = _g_load(tau_s[i], gam, PP[i, G1], PP[i, G2])
                drive = tau_act[i] - tau_s[i] / gam - dl
                # the friction of the direction of motion (at rest: of the push)
                if v < 0.0 or (v == 0.0 and drive < 0.0):
                    fb, fc, fs, ft = PP[i, BN], PP[i, FCN], PP[i, FSN], PP[i, FTAUN]
                else:
                    fb, fc, fs, ft = PP[i, B], PP[i, FC], PP[i, FS], PP[i, FTAU]
                if lugre[0] > 0.5:
                    gv = gl * fc + fs * np.exp(-ft * v * v)
                    a = PP[i, P0] * abs(v) / gv
                    if a * h < 1e-9:
                        znew = zl[i] + h * v
                    else:
                        zss = v / a
                        znew = zss + (zl[i] - zss) * np.exp(-a * h)
                    zdot = (znew - zl[i]) / h
                    fr = PP[i, P0] * znew + PP[i, P1] * zdot + fb * v
                    zl[i] = znew
                    vn = v + h * (drive - fr) / M
                    if sub == 0:
                        fr_rec[i] = fr
                else:
                    fmax = gl * fc + fs * np.exp(-ft * v * v)
                    vs = v + h * (drive - fb * v) / M
                    imp = h * fmax / M
                    if abs(vs) <= imp:
                        vn = 0.0
                    elif vs > 0.0:
                        vn = vs - imp
                    else:
                        vn = vs + imp
                    if sub == 0:
                        fr_rec[i] = drive - M * (vn - v) / h
                dqm[i] = vn
                qm[i] += h * vn
            for i in range(n):
                dq[i] += h * ddq[i]
                q[i] += h * dq[i]
        for i in range(n):
            out[13, k, i] = fr_rec[i]
    return out
