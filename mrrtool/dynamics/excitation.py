"""A Fourier-series excitation of a chain arm with known friction: logs to check ``identify_dynamics``.

The trajectory of every joint is a finite Fourier series (Swevers et al. 1997, "Optimal robot
excitation and identification", IEEE T-RA 13(5))::

    q_j(t) = q0_j + Σ_{l=1..L} a_jl / (ω_f l) sin(ω_f l t) − b_jl / (ω_f l) cos(ω_f l t)

periodic with the base frequency ω_f = 2π f_f, so q̇, q̈ are exact and any whole number of periods
averages the noise evenly. Swevers optimise a, b for the regressor's condition number; here they
are random (``seed``), then each joint's series is scaled so that its samples stay within ``RANGE_FRACTION`` of its
position range about the range's middle q0, of its velocity limit and of ``ACCELERATION_MAX``
(self-collisions are not checked). The measured link-side torque (``tau_s``) is

    τ = RNEA(q, q̇, q̈) + τ_f(q̇) + e,   e ~ N(0, σ²) per sample and joint

with the chain's URDF inertials and the asymmetric friction τ_f = Fc_pos + B_pos q̇ (q̇ > 0),
−Fc_neg + B_neg q̇ (q̇ < 0) of ``friction_truth``.

Truth: ``friction_link`` {joint: {Fc_pos, Fc_neg, B_pos, B_neg}}, ``torque_noise`` (σ, N·m), and
the series ``tau_rigid_<joint>`` (the RNEA torque), ``tau_friction_<joint>`` and ``ddq_<joint>``.
Meta: ``scenario``, ``robot``, ``noise``, ``seed``, ``excitation`` (f_f, L, q0, a, b).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..chain import ChainJoint, KinematicChain
from ..errors import BadInput
from ..log import JointLog
from ..robot import RobotModel
from ..validate import check_seed
from .friction import asymmetric_torque
from .options import EXCITATION_OPTIONS as EXCITATION_OPTIONS  # declared apart: no numpy at --help
from .rigid_body import RigidBody

RANGE_FRACTION = 0.6  # of the half range about its middle
VELOCITY_FRACTION = 0.8  # of the URDF's velocity limit
VELOCITY_DEFAULT = 2.0  # rad/s or m/s where the URDF gives none
ACCELERATION_MAX = {"revolute": 10.0, "continuous": 10.0, "prismatic": 2.0}  # rad/s², m/s²
EFFORT_DEFAULT = 50.0  # N·m, for the friction truth where the URDF gives no effort limit

def friction_truth(joint: ChainJoint) -> dict[str, float]:
    """The simulated friction of a joint, link side, scaled by its effort limit τ_max (N·m).

    Fc_pos = 0.01 τ_max (at least 0.05 N·m), Fc_neg = 0.8 Fc_pos, B_pos = 0.004 τ_max s/rad,
    B_neg = 1.25 B_pos: for the Panda's 87 N·m joints 0.87 N·m and 0.35 N·m·s/rad, the order of
    the published values (Gaz et al. 2019), and a different level each way.
    """
    effort = joint.effort or EFFORT_DEFAULT
    fc = max(0.01 * effort, 0.05)
    b = 0.004 * effort
    return {"Fc_pos": fc, "Fc_neg": 0.8 * fc, "B_pos": b, "B_neg": 1.25 * b}


def fourier_trajectory(chain: KinematicChain, t: np.ndarray, harmonics: int, base_frequency: float,
                       seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
    """q, q̇, q̈ (N, n) of the scaled random Fourier series (module docstring) and its coefficients."""
    rng = np.random.default_rng(seed)
    n = chain.n_joints
    w = 2 * np.pi * base_frequency
    ell = np.arange(1, harmonics + 1)
    a, b = rng.standard_normal((2, n, harmonics))
    phase = w * np.outer(t, ell)  # (N, L)
    sin, cos = np.sin(phase), np.cos(phase)
    q0, scale = np.zeros(n), np.zeros(n)
    for j, joint in enumerate(chain.joints):
        lower = -np.pi if joint.lower is None else joint.lower
        upper = np.pi if joint.upper is None else joint.upper
        q0[j] = 0.5 * (lower + upper)
        p = sin @ (a[j] / (w * ell)) - cos @ (b[j] / (w * ell))
        v = cos @ a[j] + sin @ b[j]
        acc = -sin @ (a[j] * w * ell) + cos @ (b[j] * w * ell)
        scale[j] = min(RANGE_FRACTION * 0.5 * (upper - lower) / np.max(np.abs(p)),
                       VELOCITY_FRACTION * (joint.velocity or VELOCITY_DEFAULT) / np.max(np.abs(v)),
                       ACCELERATION_MAX[joint.kind] / np.max(np.abs(acc)))
    a, b = a * scale[:, None], b * scale[:, None]
    q = q0 + sin @ (a / (w * ell)).T - cos @ (b / (w * ell)).T
    dq = cos @ a.T + sin @ b.T
    ddq = -sin @ (a * w * ell).T + cos @ (b * w * ell).T
    return q, dq, ddq, {"base_frequency_hz": base_frequency, "harmonics": harmonics, "q0": q0.tolist(),
                        "a": a.tolist(), "b": b.tolist()}


def excitation(robot: RobotModel, noise: str = "realistic", seed: int = 0, duration: float = 30.0,
               rate: float = 500.0, torque_noise: float = 0.03, harmonics: int = 5,
               base_frequency: float = 0.1, progress: Callable[[int, int], None] | None = None) -> JointLog:
    """A Fourier-series excitation log of ``robot``'s chain with known friction (module docstring).

    Parameters
    ----------
    robot : RobotModel
        With a kinematic chain (a robot file made from a URDF).
    noise : ``"realistic"`` (torque noise of ``torque_noise``) or ``"none"``.
    seed, duration, rate, torque_noise, harmonics, base_frequency
        ``EXCITATION_OPTIONS``.
    progress : callable, optional
        ``progress(done, total)`` in samples, once the inverse dynamics of all of them is done.

    Returns
    -------
    JointLog
        q, dq, tau_s of the chain's joints with the ground truth.

    Raises
    ------
    BadInput
        The robot has no chain.
    UsageError
        Pinocchio is not installed.
    """
    chain = getattr(robot, "chain", None)
    if chain is None:
        raise BadInput(f"robot {robot.name} has no kinematic chain; an excitation needs a robot file made "
                       "from the arm's URDF")
    check_seed("seed", seed)
    body = RigidBody.of(chain, "simulate excitation")
    t = np.arange(int(round(duration * rate)) + 1) / rate
    q, dq, ddq, coefficients = fourier_trajectory(chain, t, harmonics, base_frequency, seed)
    truth_friction = {j.name: friction_truth(j) for j in chain.joints}
    params = {k: np.array([truth_friction[j.name][k] for j in chain.joints]) for k in ("Fc_pos", "Fc_neg", "B_pos", "B_neg")}
    rigid = body.inverse_dynamics(q, dq, ddq)
    if progress is not None:
        progress(t.size, t.size)
    tau_f = asymmetric_torque(dq, **params)
    sigma = torque_noise if noise == "realistic" else 0.0
    rng = np.random.default_rng([seed, 1])
    tau = rigid + tau_f + sigma * rng.standard_normal(rigid.shape)
    names = chain.joint_names
    series = {}
    for j, name in enumerate(names):
        series[f"tau_rigid_{name}"] = rigid[:, j]
        series[f"tau_friction_{name}"] = tau_f[:, j]
        series[f"ddq_{name}"] = ddq[:, j]
    meta = {"scenario": "excitation", "robot": robot.name, "noise": noise, "seed": int(seed),
            "urdf_sha256": chain.urdf_sha256, "excitation": coefficients}
    return JointLog(t=t, joint_names=names, q=q, dq=dq, tau_s=tau,
                    truth={"friction_link": truth_friction, "torque_noise": sigma, **series}, meta=meta)
