"""A small exact plant for the detector's unit tests (independent of the project simulator).

Each joint obeys Eq. (3.1) with δ = 0: M q̈ + Fr(q̇, τ_s) + τ_s/γ = τ_act, and carries a rigid link
of inertia J_L driven by the sensed torque: J_L q̈ = τ_s + τ_ext. So
(M + J_L/γ) q̈ = τ_act − Fr(q̇, τ_s) + τ_ext/γ with τ_s = J_L q̈ − τ_ext (solved by fixed point).
A PD + friction feed-forward controller runs at the log rate (command held, ZOH), the plant is
integrated with RK4 substeps. Faults as Eq. (5.1), (5.4) (the ramp read as τ_act = τ_cmd − ϑ (t − T_f)).
"""

from __future__ import annotations

import numpy as np

from mrrtool import JointLog, load_robot
from mrrtool.friction.model import stribeck


def qdes(t, amp=np.deg2rad(10.0), tex=30.0, n=12):
    w = np.pi * n / tex
    return 0.5 * amp * (1 - np.cos(w * t)), 0.5 * amp * w * np.sin(w * t), 0.5 * amp * w * w * np.cos(w * t)


def plant_log(duration=6.0, fault=None, fault_joint="j1", fault_time=4.0, ramp_rate=1.0, rate=1000.0,
              substeps=4, J_L=(0.05, 0.03), pulses=(), noise=0.0, seed=0, friction_scale=None):
    robot = load_robot("mrr-2link")
    joints = robot.joints
    nj = len(joints)
    h = 1.0 / rate
    n = int(round(duration * rate)) + 1
    t = np.arange(n) * h
    fr_true = [j.friction for j in joints]
    if friction_scale is not None:
        import dataclasses
        fr_true = [dataclasses.replace(f, B=f.B * friction_scale[0], Fc=f.Fc * friction_scale[1],
                                       Fs=f.Fs * friction_scale[2]) for f in fr_true]
    q = np.zeros(nj)
    dq = np.zeros(nj)
    Q, DQ, TC, TS, TA = (np.zeros((n, nj)) for _ in range(5))
    kp, kd = 4.0, 0.4
    tau_f0 = {}
    rng = np.random.default_rng(seed)

    def ext(tt):
        out = np.zeros(nj)
        for (t0, t1, amp) in pulses:
            if t0 <= tt < t1:
                out[0] += amp
        return out

    M = np.array([j.M for j in joints])
    G = np.array([j.gear_ratio for j in joints])
    JL = np.asarray(J_L, dtype=float)[:nj]
    Bv, Fc, Fs, Ft, g1, g2 = (np.array([getattr(f, name) for f in fr_true]) for name in ("B", "Fc", "Fs", "Ftau", "g1", "g2"))

    def accel(qq, vv, tau_act, tt):
        te = ext(tt)
        a = np.zeros(nj)
        sg = np.sign(vv)
        ex = Fs * np.exp(-Ft * vv * vv)
        for _ in range(3):
            s = JL * a - te
            x = s / G
            fr = Bv * vv + ((1 + g1 * np.abs(x) + g2 * x * x) * Fc + ex) * sg
            a = (tau_act - fr + te / G) / (M + JL / G)
        return a, JL * a - te

    for k in range(n):
        tk = t[k]
        qd, dqd, ddqd = qdes(tk)
        tau = np.zeros(nj)
        for i, jt in enumerate(joints):
            g = jt.gear_ratio
            ff = (jt.M + J_L[i] / g) * ddqd + stribeck(dqd, J_L[i] * ddqd, jt.friction, g)
            tau[i] = ff + kp * (qd - q[i]) + kd * (dqd - dq[i])
        tau = np.clip(tau, -0.3, 0.3)
        act = tau.copy()
        if fault and tk >= fault_time:
            i = robot.joint_names.index(fault_joint)
            if fault == "free-swinging":
                act[i] = 0.0
            elif fault == "saturated":
                s = tau_f0.setdefault(i, np.sign(tau[i]) or 1.0)
                act[i] = 0.3 * s
            elif fault == "ramp":
                act[i] = tau[i] - ramp_rate * (tk - fault_time)
        _, ts_now = accel(q, dq, act, tk)
        Q[k], DQ[k], TC[k], TS[k], TA[k] = q, dq, tau, ts_now, act
        hs = h / substeps
        for s in range(substeps):
            ts0 = tk + s * hs

            def f(x, tt, act=act):
                a, _ = accel(x[:nj], x[nj:], act, tt)
                return np.concatenate([x[nj:], a])

            x = np.concatenate([q, dq])
            k1 = f(x, ts0)
            k2 = f(x + hs / 2 * k1, ts0 + hs / 2)
            k3 = f(x + hs / 2 * k2, ts0 + hs / 2)
            k4 = f(x + hs * k3, ts0 + hs)
            x = x + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            q, dq = x[:nj], x[nj:]
    if noise:
        TS = TS + rng.normal(0, noise, TS.shape)
    truth = {"fault_type": fault or "none", "fault_joint": fault_joint if fault else "", "fault_time": fault_time}
    for i, name in enumerate(robot.joint_names):
        truth[f"tau_act_{name}"] = TA[:, i]
    return JointLog(t=t, joint_names=robot.joint_names, q=Q, dq=DQ, tau_cmd=TC, tau_s=TS, truth=truth)
