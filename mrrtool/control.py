"""Working-mode controllers of the joint modules (thesis sec. 3.3–3.4).

- Passive mode, Eq. (3.7): τ_i = F_mi sign(q̇_i) with F_m per direction
  (``Joint.compensation``). Below a velocity dead band the direction comes from the torque
  sensor: the link is being pushed towards −sign(τ_s) (τ_s is the torque the reducer delivers to
  the link, so a static external push τ_ext gives τ_s = −τ_ext). Below both dead bands: τ = 0.
- Active mode, the distributed controller with joint torque sensing, Eq. (3.11), (3.15)–(3.35):
  τ_i = τ_si/γ_i + u_i with u_i built from joint i's own q_i, q̇_i, τ_si and q_id only.
- Torque mode: an open-loop torque given by the caller (e.g. J2 during door estimation).

Readings (docs/design.md, Interpretations of the thesis): exp(−F̂τ q̇²) as in the model (2.21)
(Eq. (3.20), (3.34), (3.35) print +); the inner branch of (3.33) uses ε_v (it prints ε_p); g_l of
(2.23) is evaluated on the motor-side load τ_s/γ. Vector-valued saturation terms use the Euclidean
norm: −ρ x/‖x‖ if ‖x‖ > ε, else −ρ x/ε.
The nominal friction term of (3.20) is (F̂c + F̂s e^{−F̂τ q̇²}) sign q̇ as printed (no g_l); the
load-dependent remainder is left to Y_i(u_pc + u_pv), whose second column carries g_l
(``Gains.load_term=True`` puts g_l(τ_s/γ) F̂c in the nominal term instead). For a joint whose
robot file has ``[joints.friction_negative]`` the nominal B̂, F̂c, F̂s, F̂τ are those of the
direction sign q̇ (docs/design.md, Direction-dependent friction).

Departure (docs/design.md, Departures from the thesis): sign(q̇_i) in the nominal friction term and in Y_i is taken from the motion
trend sign(q̇_id) when |q̇_i| < ``Gains.sign_band`` (0.005 rad/s), the rule sec. 3.3 gives for
passive joints. With a quantised, differentiated encoder velocity, sign(q̇) chatters at every
velocity reversal and the ±(F̂c + F̂s) switching excites the reducer: with the literal sign the
fault-experiment error reaches 0.8–1.3°; with the trend sign it stays below 0.01°.

Discrete implementation (ours; the thesis gives the continuous law): the law runs once per
control sample. q̇_id and q̈_id come from backward differences of the q_id samples, so a
controller fed only the logged q_des reproduces the commands exactly (``replay``). The
integrals of (3.22), (3.27), (3.32) are forward-Euler sums updated before use and only while the
joint is active. θ̂_j^i = z_miᵀ z_j and Θ̂_kj^i = z_miᵀ (z_k × z_j) are the *nominal* alignments,
computed at the home configuration q = 0 (a distributed joint does not know the others' angles;
the adaptive/robust terms absorb the difference, as the thesis intends).

One implementation: the per-sample law is a numba kernel (``controller_step``) used by the
simulator, by ``replay`` and by ``DistributedController`` for other plants. The kernels are in
``control_kernels``; this module exports them by name and imports them on first use, so that the
gains and the option tables built from them load no numba.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import InvalidParameter
from .lazy import lazy_exports
from .log import MODE_ACTIVE, MODE_PASSIVE, MODE_TORQUE
from .robot import RobotModel
from .validate import CONTROL_GAIN_MAX, check_finite

if TYPE_CHECKING:
    from .control_kernels import controller_step, passive_torque, run_controller

__all__ = ["Gains", "PassiveParams", "DistributedController", "controller_arrays",
           "controller_step", "run_controller", "passive_torque", "GAIN_NAMES"]
#: the kernels, in control_kernels (numba), imported on first use
__getattr__ = lazy_exports(__name__, dict.fromkeys(("controller_step", "run_controller", "passive_torque"),
                                                   ".control_kernels"))


@dataclass(frozen=True)
class Gains:
    """Gains of the distributed active controller, Eq. (3.15)–(3.35). Same for every joint.

    Defaults (ours: the thesis gives none) make the controller track the fault-experiment
    trajectory (thesis sec. 5.4) on ``mrr-2link`` with max |e| well below 0.5° per joint, with and
    without realistic sensor noise. Reasoning, motor side with M = I_m γ ≈ 1.7e-3:

    - ``lam`` λ = 30 1/s: error dynamics ë + 2λė + λ²e (critically damped), bandwidth well
      below the 1 kHz loop and the 200 Hz velocity filter.
    - ``rho_fq``/``eps_u`` (3.21): 4 mN·m bound on non-parametric friction error, boundary layer
      0.01 rad/s → robust gain 0.4 N·m·s/rad; with λ keeps dt·(λ + gain/M) < 0.3 (stable at 1 kHz).
    - ``k1`` (3.22): 0.02 → adaptation of the friction error at a few rad/s.
    - ``rho_fv``/``eps_p`` (3.23): 2 mN·m on the variable parametric error, layer 0.01.
    - ``k2``, ``k3`` (3.27), (3.32): 1e7, because the coupling regressors I_j^i, J_kj^i are of
      order I_m ≈ 1.7e-5 (so k·‖I‖² ≈ 6e-3, comparable to k1‖Y‖²).
    - ``rho_jd`` (3.26): 2 rad/s² bound on the lower joints' acceleration; ``rho_v`` = ρ_kvρ_jv
      (3.31): 1 (rad/s)²; ``eps_d``, ``eps_v``: 1e-6 (σ, β are I_m-scaled: I_m·r).
    - ``load_term`` False: (3.20) as printed. For arms whose joints carry large
      τ_s (gravity), set it True: g_l(τ_s/γ) F̂c as in the model (3.8). Measured, 10 s of the
      fault-experiment trajectory on ``mobile-mrr``: max |e| 2.2° (j2) → 0.1°; mrr-2link
      0.006° → 0.0006°.
    - ``sign_band`` 0.005 rad/s: see the module docstring (departure).
    """

    lam: float = 30.0
    k1: float = 0.02
    k2: float = 1.0e7
    k3: float = 1.0e7
    rho_fq: float = 0.004
    eps_u: float = 0.01
    rho_fv: float = 0.002
    eps_p: float = 0.01
    rho_jd: float = 2.0
    eps_d: float = 1.0e-6
    rho_v: float = 1.0
    eps_v: float = 1.0e-6
    load_term: bool = False
    sign_band: float = 0.005

    def with_overrides(self, overrides: dict[str, float]) -> Gains:
        """A copy with ``overrides`` ({name: value}) changed; names as the fields, or ``lambda``
        for ``lam``. Raises InvalidParameter("overrides", ...) for an unknown name or a value out of
        range (finite, at most ``CONTROL_GAIN_MAX``; λ and the ε's > 0, the others >= 0)."""
        changes: dict[str, Any] = {}
        for key, value in overrides.items():
            name = "lam" if key == "lambda" else key
            if name not in GAIN_NAMES:
                raise InvalidParameter("overrides", f"{key}: unknown gain; gains are "
                                                    f"{', '.join(('lambda',) + GAIN_NAMES[1:])}")
            if name == "load_term":
                changes[name] = bool(value)
                continue
            positive = name.startswith("eps") or name == "lam"
            try:
                changes[name] = check_finite(name, value, min=0, max=CONTROL_GAIN_MAX, min_open=positive)
            except InvalidParameter as err:
                raise InvalidParameter("overrides", f"{key}={value}: {err.problem}") from None
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


GAIN_NAMES = tuple(f.name for f in dataclasses.fields(Gains))


@dataclass(frozen=True)
class PassiveParams:
    """Passive-mode direction logic, Eq. (3.7).

    ``velocity_deadband`` (rad/s): above it sign(q̇) gives the direction. ``torque_deadband``
    (N·m, link side): below the velocity band, |τ_s| above it gives the direction −sign(τ_s);
    it must exceed the torque sensor's bias + noise (0.005 + 3·0.02 N·m for the built-ins).
    """

    velocity_deadband: float = 0.01
    torque_deadband: float = 0.1

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


# parameter-table columns of the kernel (one row per joint)
# (_B.._FTAU: the nominal friction for q̇ > 0; _BN.._FTAUN: for q̇ < 0, the same unless the
# robot file gives [joints.friction_negative])
(_GAMMA, _IM, _M, _B, _FC, _FS, _FTAU, _G1, _G2, _LAM, _K1, _K2, _K3, _RFQ, _EU, _RFV, _EP,
 _RJD, _ED, _RV, _EV, _FMP, _FMN, _VDB, _TDB, _LOAD, _SB, _BN, _FCN, _FSN, _FTAUN) = range(31)
_NP = 31


def _home_axes(robot: RobotModel) -> np.ndarray:
    """Joint axes z_j in the base frame at q = 0 (every joint frame has zero rotation)."""
    return np.array([j.axis for j in robot.joints], dtype=float)


def controller_arrays(robot: RobotModel, gains: Gains = Gains(), passive: PassiveParams = PassiveParams(),
                      nominal: RobotModel | None = None, compensation: dict | None = None):
    """Pack the controller's parameters for the kernel.

    Parameters
    ----------
    robot : gives γ, I_m, the axes and (unless ``nominal``) the nominal friction θ̂, F_m.
    nominal : robot whose friction/compensation the controller believes (default ``robot``).
    compensation : optional {joint: (F_m+, F_m−)} overriding ``Joint.compensation``.

    Returns
    -------
    P : (n, 31) per-joint parameters; TH : (n, n) θ̂_j^i; THK : (n, n, n) Θ̂_kj^i.
    """
    nom = robot if nominal is None else nominal.for_joints(robot.joint_names)
    n = robot.n_joints
    P = np.zeros((n, _NP))
    for i, (joint, believed) in enumerate(zip(robot.joints, nom.joints)):
        fr = believed.friction
        fm = (compensation or {}).get(joint.name, believed.compensation)
        P[i, [_GAMMA, _IM, _M]] = joint.gear_ratio, joint.rotor_inertia, joint.M
        P[i, [_B, _FC, _FS, _FTAU, _G1, _G2]] = fr.B, fr.Fc, fr.Fs, fr.Ftau, fr.g1, fr.g2
        neg = believed.directions[1]
        P[i, [_BN, _FCN, _FSN, _FTAUN]] = neg.B, neg.Fc, neg.Fs, neg.Ftau
        P[i, [_LAM, _K1, _K2, _K3]] = gains.lam, gains.k1, gains.k2, gains.k3
        P[i, [_RFQ, _EU, _RFV, _EP]] = gains.rho_fq, gains.eps_u, gains.rho_fv, gains.eps_p
        P[i, [_RJD, _ED, _RV, _EV]] = gains.rho_jd, gains.eps_d, gains.rho_v, gains.eps_v
        P[i, [_FMP, _FMN]] = fm
        P[i, [_VDB, _TDB]] = passive.velocity_deadband, passive.torque_deadband
        P[i, _LOAD] = 1.0 if gains.load_term else 0.0
        P[i, _SB] = gains.sign_band
    z = _home_axes(robot)
    TH = z @ z.T  # TH[i, j] = z_mi . z_j with z_mi = z_i
    THK = np.zeros((n, n, n))
    for i in range(n):
        for k in range(n):
            for j in range(n):
                THK[i, k, j] = z[i] @ np.cross(z[k], z[j])
    return P, TH, THK


def new_state(n: int):
    """Zeroed controller state: ∫Yᵀr (n,4), ∫I_jᵀr (n,n,2), ∫J_kjᵀr (n,n,n,2), q_d history (n,3)."""
    return (np.zeros((n, 4)), np.zeros((n, n, 2)), np.zeros((n, n, n, 2)), np.zeros((n, 3)))


class DistributedController:
    """Per-sample use of the controllers for any n-joint robot (e.g. another plant).

    ``step`` takes one sample of measured signals and returns the motor torques τ (N·m).
    """

    def __init__(self, robot: RobotModel, gains: Gains = Gains(), passive: PassiveParams = PassiveParams(),
                 nominal: RobotModel | None = None, compensation: dict | None = None):
        self.robot, self.gains, self.passive = robot, gains, passive
        self.P, self.TH, self.THK = controller_arrays(robot, gains, passive, nominal, compensation)
        self.reset()

    def reset(self) -> None:
        self._state = new_state(self.robot.n_joints)
        self._t_prev: float | None = None

    def step(self, t: float, q, dq, tau_s, q_des, mode=None, tau_ff=None, compensation=None) -> np.ndarray:
        """Motor torques at time ``t`` (s) from (n,) measurements; ``mode`` defaults to active."""
        n = self.robot.n_joints
        # writable float64 copies, as the simulator's rows (one compiled ``controller_step``)
        f = lambda x, d: np.full(n, d, float) if x is None else np.array(x, float).reshape(n)
        dt = 0.0 if self._t_prev is None else float(t - self._t_prev)
        self._t_prev = float(t)
        mode_arr = f(mode, MODE_ACTIVE)
        if not np.isin(mode_arr, (MODE_PASSIVE, MODE_ACTIVE, MODE_TORQUE)).all():
            raise InvalidParameter("mode", f"expected {MODE_PASSIVE} (passive), {MODE_ACTIVE} (active) or "
                                   f"{MODE_TORQUE} (torque) per joint, got {mode_arr.tolist()}")
        tau, u, e = np.zeros(n), np.zeros(n), np.zeros(n)
        from .control_kernels import controller_step

        controller_step(self.P, self.TH, self.THK, *self._state, mode_arr, f(q, 0), f(dq, 0),
                        f(tau_s, 0), f(q_des, 0), f(tau_ff, 0), f(compensation, 1), dt, tau, u, e)
        return tau


assert (MODE_PASSIVE, MODE_ACTIVE, MODE_TORQUE) == (0, 1, 2)
