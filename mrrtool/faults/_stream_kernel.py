"""One sample of the streaming detector for all joints (compiled with numba; see follow.py).

The arithmetic is that of the batch pipeline: FOH filter recursions (filters.lowpass), the
stick-aware regressor (estimator.joint_regression), the adaptive law (estimator._adapt_py) and
the residual evaluation (thresholds.evaluate / thresholds._cusum_py). Method codes:
0 fixed, 1 bound, 2 adaptive, 3 sliding, 4 cusum.
"""

from __future__ import annotations

import math

import numpy as np


def _step(k, tt, dq, tau_cmd, tau_s,
          P, nom, gam, rho_c, t_c, floor,
          y, x_prev, theta, dq0, e_prev, cs, ring_mu, ring_s, ae_ring, dq_idx, dq_val, dq_head, dq_tail,
          out_e, out_stat, out_level, out_r, out_yf, out_theta):
    (a, b0, b1, aw, bw0, bw1, alpha, beta, adapt, sigma0, rate, eps_n, v_stick, hold_max,
     method, value, eps, bound_pct, delta_bar, margin, drift, h, clip, warmup_k, hold_k, lam, lam_fast,
     g_c, win, guard) = (P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], int(P[8]), P[9], P[10], P[11], P[12],
                         P[13], int(P[14]), P[15], P[16], P[17], P[18], P[19], P[20], P[21], P[22], int(P[23]),
                         int(P[24]), P[25], P[26], int(P[27]), int(P[28]), int(P[29]))
    J = dq.shape[0]
    x = np.empty(8)
    for j in range(J):
        gr = nom[j, 4]
        M = nom[j, 5]
        Fc = nom[j, 1]
        Fs = nom[j, 2]
        Ft = nom[j, 3]
        g1 = nom[j, 6]
        g2 = nom[j, 7]
        v = dq[j]
        ts = tau_s[j]
        xl = ts / gr
        gl = 1.0 + g1 * abs(xl) + g2 * xl * xl
        stuck = abs(v) <= v_stick
        if stuck and v_stick > 0:
            brk = gl * Fc + Fs
            hold = (tau_cmd[j] - xl) / max(brk, 1e-12)
            s = min(max(hold, -hold_max), hold_max)
        else:
            s = 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)
        v2 = v * v
        ex = math.exp(-Ft * v2)
        x[0] = tau_cmd[j]
        x[1] = xl + Fs * Ft * v2 * ex * s
        x[2] = v
        x[3] = gl * s
        x[4] = ex * s
        x[5] = -Fs * v2 * ex * s
        x[6] = v
        x[7] = (gl * Fc + Fs) if stuck else 0.0
        if k == 0:
            for c in range(8):
                y[j, c] = 0.0
                x_prev[j, c] = x[c]
            dq0[j] = v
        else:
            for c in range(8):
                y[j, c] = a * y[j, c] + b0 * x[c] + b1 * x_prev[j, c]
                x_prev[j, c] = x[c]
        accel = M * (alpha * v - beta * y[j, 6] - alpha * math.exp(-beta * tt) * dq0[j])
        r = y[j, 0] - y[j, 1] - accel
        yf0 = y[j, 2]
        yf1 = y[j, 3]
        yf2 = y[j, 4]
        yf3 = y[j, 5]
        th0 = theta[j, 0]
        th1 = theta[j, 1]
        th2 = theta[j, 2]
        th3 = theta[j, 3]
        e = r - (yf0 * th0 + yf1 * th1 + yf2 * th2 + yf3 * th3)
        out_e[j] = e
        out_r[j] = r
        out_yf[j, 0] = yf0
        out_yf[j, 1] = yf1
        out_yf[j, 2] = yf2
        out_yf[j, 3] = yf3
        for c in range(4):
            out_theta[j, c] = theta[j, c]
        if adapt > 0:
            nrm = math.sqrt(th0 * th0 + th1 * th1 + th2 * th2 + th3 * th3)
            m0 = nom[j, 8]
            if nrm < m0:
                sig = 0.0
            elif nrm <= 2.0 * m0:
                sig = sigma0 * (nrm / m0 - 1.0)
            else:
                sig = sigma0
            G0 = gam[j, 0]
            G1 = gam[j, 1]
            G2 = gam[j, 2]
            G3 = gam[j, 3]
            if adapt == 2:
                sc = P[31] * rate / (eps_n + G0 * yf0 * yf0 + G1 * yf1 * yf1 + G2 * yf2 * yf2 + G3 * yf3 * yf3)
                leak = 1.0 - P[31] * rate * sig
                theta[j, 0] = leak * th0 + G0 * sc * yf0 * e
                theta[j, 1] = leak * th1 + G1 * sc * yf1 * e
                theta[j, 2] = leak * th2 + G2 * sc * yf2 * e
                theta[j, 3] = leak * th3 + G3 * sc * yf3 * e
            else:
                dt = P[31]
                theta[j, 0] = th0 + G0 * dt * (yf0 * e - sig * th0)
                theta[j, 1] = th1 + G1 * dt * (yf1 * e - sig * th1)
                theta[j, 2] = th2 + G2 * dt * (yf2 * e - sig * th2)
                theta[j, 3] = th3 + G3 * dt * (yf3 * e - sig * th3)
        ae = abs(e)
        if method == 0:
            out_stat[j] = ae
            out_level[j] = value
        elif method == 1:
            w0 = max(abs(nom[j, 0] * (1 - bound_pct / 100) - th0), abs(nom[j, 0] * (1 + bound_pct / 100) - th0))
            w1 = max(abs(nom[j, 1] * (1 - bound_pct / 100) - th1), abs(nom[j, 1] * (1 + bound_pct / 100) - th1))
            w2 = max(abs(nom[j, 2] * (1 - bound_pct / 100) - th2), abs(nom[j, 2] * (1 + bound_pct / 100) - th2))
            w3 = max(abs(nom[j, 3] * (1 - bound_pct / 100) - th3), abs(nom[j, 3] * (1 + bound_pct / 100) - th3))
            out_stat[j] = ae
            out_level[j] = (abs(yf0) * w0 + abs(yf1) * w1 + abs(yf2) * w2 + abs(yf3) * w3 + delta_bar + eps
                            + bound_pct / 100 * y[j, 7])
        elif method == 2:
            out_stat[j] = ae
            out_level[j] = ae + eps if tt <= t_c[j] else rho_c[j]
        elif method == 3:
            # trailing max over [k-guard-win+1, k-guard] by a monotone deque (arrays, capacity win+1)
            cap = win + 1
            ae_ring[k % (guard + 1), j] = ae
            out_stat[j] = ae
            level = ae + eps
            if k >= guard:
                kin = k - guard
                vin = ae_ring[kin % (guard + 1), j]
                while dq_tail[j] > dq_head[j] and dq_val[(dq_tail[j] - 1) % cap, j] <= vin:
                    dq_tail[j] -= 1
                dq_idx[dq_tail[j] % cap, j] = kin
                dq_val[dq_tail[j] % cap, j] = vin
                dq_tail[j] += 1
                while dq_idx[dq_head[j] % cap, j] <= kin - win:
                    dq_head[j] += 1
                if k >= win + guard:
                    level = margin * dq_val[dq_head[j] % cap, j] + eps
            out_level[j] = level
        else:
            # cusum state cs[j] = [mu, mad, since, gp, gm, started]
            if k > 0:
                w = (e - aw * e_prev[j]) / (bw0 + bw1)
            else:
                w = 0.0
            if cs[j, 5] == 0.0:
                cs[j, 0] = w
                cs[j, 1] = 0.0
                cs[j, 2] = hold_k + 1
                cs[j, 5] = 1.0
            else:
                pass
            if stuck:
                cs[j, 2] = 0.0
            else:
                cs[j, 2] += 1.0
            quiet = cs[j, 2] <= hold_k and not stuck
            if k == 0 or stuck:
                pass
            elif quiet:
                cs[j, 0] = cs[j, 0] + lam_fast * (w - cs[j, 0])
            else:
                cs[j, 0] = cs[j, 0] + lam * (w - cs[j, 0])
                cs[j, 1] = cs[j, 1] + lam * (abs(w - cs[j, 0]) - cs[j, 1])
            i = k % (g_c + 1)
            ring_mu[i, j] = cs[j, 0]
            ring_s[i, j] = cs[j, 1] * 1.2533
            jj = (k - g_c) % (g_c + 1) if k >= g_c else 0
            mud = cs[j, 0] if quiet else ring_mu[jj, j]
            sd = max(ring_s[jj, j], floor[j])
            brk_n = gl * Fc + Fs
            if stuck:
                exc = abs(w) - P[32] * brk_n
                z = 0.0 if exc <= 0 else (exc if w > 0 else -exc) / sd
            elif quiet:
                d = w - mud
                exc = abs(d) - 2.0 * P[32] * brk_n
                z = 0.0 if exc <= 0 else (exc if d > 0 else -exc) / sd
            else:
                z = (w - mud) / sd
            z = min(max(z, -clip), clip)
            if k < warmup_k:
                z = 0.0
            if cs[j, 2] == 1.0:
                cs[j, 3] = 0.0
                cs[j, 4] = 0.0
            cs[j, 3] = max(0.0, cs[j, 3] + z - drift)
            cs[j, 4] = max(0.0, cs[j, 4] - z - drift)
            out_stat[j] = max(cs[j, 3], cs[j, 4])
            out_level[j] = h
        e_prev[j] = e


try:
    from numba import njit

    step_kernel = njit(cache=True, nogil=True)(_step)
except ImportError:  # pragma: no cover
    step_kernel = _step
