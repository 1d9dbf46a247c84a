"""What a friction-identification run must contain, and ideal logs that contain it.

:func:`sweep_plan` turns a joint's nominal friction into the constant-speed runs and load levels
that excite every parameter of Eq. (2.22): speeds from 0.2 to ~10 Stribeck velocities
(q̇_s = 1/sqrt(Fτ)) in both directions, and loads whose reflected value τ_s/γ changes g_l by tens
of per cent. :func:`synthetic_sweep` integrates nothing: it writes the exact single-joint
equation Eq. (3.1) (without δ) for a prescribed velocity profile with the static friction model,
plus optional sensor noise — a known-truth check for the identification independent of the
full simulator (``mrrtool.sim``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..log import JointLog
from ..robot import Friction, RobotModel
from .model import LuGre, stribeck, stribeck_directional


@dataclass(frozen=True)
class SweepPlan:
    """Constant-speed runs (rad/s, positive; each run is done in both directions) per load level
    (link-side τ_s, N·m). ``runs`` lists the (speed, load) pairs actually run, in order (default:
    every speed at every load)."""

    speeds: tuple[float, ...]
    loads: tuple[float, ...]
    run_time: float
    ramp_time: float
    runs: tuple[tuple[float, float], ...] = ()

    @property
    def pairs(self) -> tuple[tuple[float, float], ...]:
        return self.runs or tuple((v, load) for load in self.loads for v in self.speeds)

    @property
    def duration(self) -> float:
        return len(self.pairs) * 2 * (self.run_time + self.ramp_time)


def sweep_plan(joint, *, n_speeds: int = 9, run_time: float = 1.0, ramp_time: float = 0.15,
               torque_margin: float = 0.9) -> SweepPlan:
    """Runs that excite B, Fc, Fs, Fτ (speeds 0.2…10 q̇_s, log-spaced) and g1, g2 (four load
    levels, zero and both signs, the largest making g1·|τ_s/γ| ≈ 2 or as much as the motor can
    hold), within the motor's torque limit: at a load, only the speeds whose steady torque
    B q̇ + g_l Fc + Fs + |τ_s|/γ stays below ``torque_margin`` × τ_max are run — heavy loads at
    low speeds only. The thesis's own sweep is not described (its values were "determined
    off-line"); this is what the identification needs."""
    fr = joint.friction
    qs = 1.0 / math.sqrt(fr.Ftau) if fr.Ftau > 0 else 0.1
    speeds = tuple(float(v) for v in np.geomspace(0.2 * qs, 10.0 * qs, n_speeds))
    g1 = max(abs(fr.g1), 1.0)
    gamma, limit = joint.gear_ratio, torque_margin * joint.torque_limit

    def steady(v, load):
        return float(stribeck(v, load, fr, gamma)) + abs(load) / gamma

    top = 2.0 * gamma / g1  # g1 |tau_s/gamma| = 2 at the largest load
    while top > 0 and steady(speeds[1], top) > limit:  # at least two speeds at every load
        top *= 0.95
    loads = tuple(float(x) for x in (0.0, 0.5 * top, -0.75 * top, top))
    runs = tuple((v, load) for load in loads for v in speeds if steady(v, load) <= limit)
    return SweepPlan(speeds=speeds, loads=loads, run_time=run_time, ramp_time=ramp_time, runs=runs)


def velocity_profile(plan: SweepPlan, rate_hz: float = 1000.0):
    """t, q̇, q̈, τ_s (link side) of the plan: cosine ramps between constant-speed runs."""
    h = 1.0 / rate_hz
    levels, loads = [], []
    for v, load in plan.pairs:
        for d in (1.0, -1.0):
            levels.append(d * v)
            loads.append(load)
    n_run = int(round(plan.run_time / h))
    n_ramp = max(2, int(round(plan.ramp_time / h)))
    w = 0.5 - 0.5 * np.cos(np.pi * np.arange(n_ramp) / n_ramp)
    dq_parts: list[np.ndarray] = []
    load_parts: list[np.ndarray] = []
    prev_v, prev_l = 0.0, plan.pairs[0][1]
    for v, load in zip(levels, loads):
        dq_parts += [prev_v + (v - prev_v) * w, np.full(n_run, v)]
        load_parts += [prev_l + (load - prev_l) * w, np.full(n_run, load)]
        prev_v, prev_l = v, load
    dq = np.concatenate(dq_parts)
    tau_s = np.concatenate(load_parts)
    t = h * np.arange(dq.size)
    ddq = np.gradient(dq, h)
    return t, dq, ddq, tau_s


def synthetic_sweep(
    robot: RobotModel,
    plan: SweepPlan | None = None,
    *,
    noise: bool = True,
    seed: int = 0,
    rate_hz: float = 1000.0,
    velocity_noise: float = 2e-3,
    torque_cmd_noise: float = 2e-4,
    friction: str = "static",
    negative: dict[str, Friction] | None = None,
) -> JointLog:
    """An ideal identification log for every joint of ``robot`` (static model, Eq. (2.22)).

    τ_cmd = M q̈ + Fr(q̇, τ_s) + τ_s/γ exactly (Fr = 0 at rest); with ``noise`` the logged ``dq`` carries white
    noise (σ ``velocity_noise``) through the drive's first-order velocity filter, ``tau_s`` the
    robot's torque-sensor σ and bias, ``tau_cmd`` white noise σ ``torque_cmd_noise`` (current
    ripple). ``friction="lugre"`` uses the LuGre model Eq. (2.16) instead (default bristle
    parameters of :class:`mrrtool.friction.LuGre`, no load term), its bristle state advanced
    exactly for the velocity held over each sample. ``negative`` gives a joint its own static
    friction for q̇ < 0 (direction-dependent friction, :func:`mrrtool.friction.stribeck_directional`).
    Truth ``friction`` = {joint: {B, Fc, Fs, Ftau, g1, g2}} as the simulator stores it, and
    ``friction_negative`` likewise for the joints in ``negative``.
    """
    from scipy.signal import lfilter
    rng = np.random.default_rng(seed)
    cols: dict[str, list[np.ndarray]] = {"q": [], "dq": [], "tau_cmd": [], "tau_s": []}
    profiles = [velocity_profile(plan or sweep_plan(joint), rate_hz)[1:] for joint in robot.joints]
    n = max(p[0].size for p in profiles)
    t = np.arange(n) / rate_hz
    for joint, (dq, ddq, tau_s) in zip(robot.joints, profiles):
        # a joint whose plan is shorter rests (at its last load) until the others finish
        pad = n - dq.size
        dq, ddq = np.pad(dq, (0, pad)), np.pad(ddq, (0, pad))
        tau_s = np.pad(tau_s, (0, pad), mode="edge")
        if friction == "lugre":
            fr = _lugre_torque(LuGre(joint.friction), dq, 1.0 / rate_hz)
        elif negative and joint.name in negative:
            fr = stribeck_directional(dq, tau_s, joint.friction, negative[joint.name], joint.gear_ratio)
        else:
            fr = stribeck(dq, tau_s, joint.friction, joint.gear_ratio)
        tau = joint.M * ddq + fr + tau_s / joint.gear_ratio
        q = np.concatenate([[0.0], np.cumsum(0.5 * (dq[1:] + dq[:-1]) / rate_hz)])
        dq_m, tau_s_m, tau_m = dq, tau_s, tau
        if noise:
            a = math.exp(-2 * math.pi * robot.sensors.velocity_filter_hz / rate_hz)
            white = rng.normal(0.0, velocity_noise, dq.size)
            dq_m = dq + lfilter([1 - a], [1, -a], white) / math.sqrt((1 - a) / (1 + a))
            tau_s_m = tau_s + robot.sensors.torque_bias + rng.normal(0.0, robot.sensors.torque_noise, dq.size)
            tau_m = tau + rng.normal(0.0, torque_cmd_noise, dq.size)
        for k, v in zip(cols, (q, dq_m, tau_m, tau_s_m)):
            cols[k].append(v)
    arrays = {k: np.column_stack(v) for k, v in cols.items()}
    keys = ("B", "Fc", "Fs", "Ftau", "g1", "g2")
    truth: dict = {"friction": {j.name: {k: getattr(j.friction, k) for k in keys} for j in robot.joints}}
    if negative:
        truth["friction_negative"] = {n: {k: getattr(f, k) for k in keys} for n, f in negative.items()}
    return JointLog(t=t, joint_names=robot.joint_names, truth=truth,
                    meta={"scenario": "synthetic-friction-sweep", "robot": robot.name},
                    q=arrays["q"], dq=arrays["dq"], tau_cmd=arrays["tau_cmd"], tau_s=arrays["tau_s"])


def _lugre_torque(model: LuGre, dq: np.ndarray, h: float) -> np.ndarray:
    """LuGre friction along a sampled velocity: ż = q̇ − λ z, λ = P0|q̇|/g(q̇), solved exactly
    over each sample with q̇ held, z(0) = 0."""
    lam = model.P0 * np.abs(dq) / model.g(dq)
    z = np.empty_like(dq)
    zk = 0.0
    for k in range(dq.size):
        lk = lam[k]
        if lk > 0:
            zss = dq[k] / lk
            zk = zss + (zk - zss) * math.exp(-lk * h)
        else:
            zk = zk + dq[k] * h
        z[k] = zk
    return model.force(z, dq)
