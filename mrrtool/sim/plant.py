"""The built-in plant and closed-loop simulator (Python side of ``kernel.simulate_kernel``).

``simulate(robot, t, inputs)`` runs the joint modules + links + sensors + controllers over a
control-rate time base and returns a ``SimRun`` with measured signals and truth. Scenarios
(``scenarios.py``) build the inputs and turn the run into a JointLog.

Documented choices (ours, where the thesis is silent):

- Reducer: spring-damper between motor and link, stiffness ``PlantOptions.stiffness``
  (1.5e4 N·m/rad, harmonic-drive class), damping for ζ = 0.3 on the reflected rotor inertia.
  The logged ``q`` is the motor encoder reflected through γ, as on the thesis's modules, so it
  differs from the link angle by τ_s/K (≈1e-4 rad at 1.5 N·m); truth keeps the link angle.
- Integration step: ``dt / substeps`` with 10 sub-steps per 1 kHz sample (0.1 ms).
- LuGre (``friction="lugre"``): same B, Fc, Fs, q̇_s = 1/√Fτ, α_s = 2 as the static truth, the
  Coulomb level scaled by g_l(τ_s/γ) like Eq. (2.22) (so the load dependence survives), bristle
  stiffness P0 = (Fc + Fs)/z_b with presliding deflection z_b = 2e-4 rad (link side) and P1 =
  2√(P0 M) (critically damped bristles on the rotor). The thesis's illustration values
  [P0, P1] = [2600, 170] belong to a joint with Fc = 3 N·m and are not used.
- ``noise="realistic"``: motor encoder ``sensors.encoder_lines`` × 4 counts/rev on the rotor,
  i.e. 2π/(4·lines·γ) rad at the link (3.8e-6 rad for 4096 lines, γ = 101); velocity = backward
  difference of the encoder at the control rate, then a first-order low-pass at
  ``sensors.velocity_filter_hz`` (200 Hz); torque sensor + ``sensors.torque_bias`` (same sign on
  every joint) + white Gaussian noise of σ = ``sensors.torque_noise``. ``noise="none"``: the
  exact motor angle, motor velocity and spring torque.
- Actuator: τ_act = clip(τ_cmd, ±torque_limit) unless faulted (see ``scenarios``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..control import Gains, PassiveParams, controller_arrays, new_state
from ..errors import InvalidParameter
from ..robot import RobotModel
from . import layout
from .options import RAMP_ORIGINS

FAULT_CODES = {None: layout.F_NONE, "none": layout.F_NONE, "free-swinging": layout.F_FREE, "ramp": layout.F_RAMP,
               "saturated": layout.F_SAT}
#: control samples between two ``progress`` calls (5 s at 1 kHz)
PROGRESS_SAMPLES = 5000
SIGNALS = ("q", "dq", "tau_s", "tau_cmd", "u", "tau_act", "tau_ext", "q_link", "dq_link",
           "q_motor", "dq_motor", "tau_s_true", "e", "friction")


@dataclass(frozen=True)
class PlantOptions:
    """Numerical and physical choices of the plant not in the robot file (see module doc)."""

    substeps: int = 10
    stiffness: float = 1.5e4
    damping_ratio: float = 0.3
    lugre_deflection: float = 2.0e-4
    hand_stiffness: float = 200.0
    hand_damping: float = 10.0


@dataclass(frozen=True)
class Fault:
    """An actuator fault on one joint, Eq. (5.1), (5.4) (the ramp: docs/design.md, Interpretations).

    ``ramp_origin`` is where the ramp's t counts from: ``"fault"`` (default) gives
    τ_act = τ_cmd − ϑ (t − T_f); ``"start"`` the literal Eq. (5.4), τ_act = τ_cmd − ϑ t, t from the
    start of the run (a step of ϑ T_f at T_f, clipped at the torque limit, then rising).
    """

    kind: str
    joint: str
    time: float
    ramp_rate: float = 1.0
    torque_max: float | None = None
    ramp_origin: str = "fault"

    def __post_init__(self):
        check_ramp_origin(self.ramp_origin)


def check_ramp_origin(value: str) -> str:
    """``value`` if it is one of ``RAMP_ORIGINS``, else InvalidParameter naming ``ramp_origin``."""
    if value not in RAMP_ORIGINS:
        raise InvalidParameter("ramp_origin", f"{value!r}: expected one of {', '.join(RAMP_ORIGINS)}")
    return value


@dataclass(frozen=True, eq=False)
class SimRun:
    """Arrays of one simulation, (N, n) each, keyed as ``SIGNALS``; plus the inputs used."""

    t: np.ndarray
    signals: dict
    mode: np.ndarray
    q_des: np.ndarray
    bias: np.ndarray
    options: PlantOptions = field(default_factory=PlantOptions)

    def __getattr__(self, name):
        try:
            return self.__dict__["signals"][name]
        except KeyError:
            raise AttributeError(name) from None


def plant_arrays(robot: RobotModel, options: PlantOptions = PlantOptions()):
    """Per-joint plant table and geometry arrays for the kernel."""
    n = robot.n_joints
    PP = np.zeros((n, layout.NPP))
    for i, j in enumerate(robot.joints):
        fr = j.friction
        M = j.M
        P0 = (fr.Fc + fr.Fs) / options.lugre_deflection
        PP[i, [layout.GAMMA, layout.IM, layout.TLIM]] = j.gear_ratio, j.rotor_inertia, j.torque_limit
        PP[i, [layout.B, layout.FC, layout.FS, layout.FTAU, layout.G1, layout.G2]] = fr.B, fr.Fc, fr.Fs, fr.Ftau, fr.g1, fr.g2
        neg = j.directions[1]  # the joint's friction for q' < 0 (the same unless friction_negative)
        PP[i, [layout.BN, layout.FCN, layout.FSN, layout.FTAUN]] = neg.B, neg.Fc, neg.Fs, neg.Ftau
        PP[i, layout.P0] = P0
        PP[i, layout.P1] = 2.0 * np.sqrt(P0 * M)
        PP[i, layout.K] = options.stiffness
        PP[i, layout.D] = 2.0 * options.damping_ratio * np.sqrt(options.stiffness * j.rotor_inertia * j.gear_ratio ** 2)
        PP[i, layout.MASS] = j.link.mass
        PP[i, layout.KH] = options.hand_stiffness
        PP[i, layout.DH] = options.hand_damping
    origin = np.array([j.origin for j in robot.joints], float)
    axis = np.array([j.axis for j in robot.joints], float)
    com = np.array([j.link.com for j in robot.joints], float)
    inertia = np.array([j.link.inertia for j in robot.joints], float)
    return PP, origin, axis, com, inertia, np.array(robot.gravity, float)


def static_torques(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Link torques G(q) that hold the robot still at ``q`` (gravity), N·m link side."""
    PP, origin, axis, com, inertia, grav = plant_arrays(robot)
    from .kernel import gravity_torques  # numba: imported where a kernel runs

    return gravity_torques(PP, origin, axis, com, inertia, grav, np.array(q, float))  # a writable copy, as simulate's


def simulate(
    robot: RobotModel,
    t: np.ndarray,
    q_des: np.ndarray,
    mode: np.ndarray,
    *,
    tau_ff: np.ndarray | None = None,
    compensation_on: np.ndarray | None = None,
    tau_ext: np.ndarray | None = None,
    hand_on: np.ndarray | None = None,
    q_hand: np.ndarray | None = None,
    faults: tuple[Fault, ...] = (),
    friction: str = "static",
    noise: str = "realistic",
    seed: int = 0,
    gains: Gains = Gains(),
    passive: PassiveParams = PassiveParams(),
    nominal: RobotModel | None = None,
    compensation: dict | None = None,
    q0: np.ndarray | None = None,
    options: PlantOptions = PlantOptions(),
    progress: Callable[[int, int], None] | None = None,
) -> SimRun:
    """Closed-loop run of ``robot`` (plant truth = the robot's friction) over samples ``t``.

    Parameters
    ----------
    t : (N,) control-sample times, s (uniform in the scenarios; 1 kHz).
    q_des, mode : (N, n) desired angles (rad) and per-joint modes (``log.MODE_*``).
    tau_ff : (N, n) motor torque for MODE_TORQUE joints, N·m.
    compensation_on : (N, n) scale of the passive feed-forward (1 = Eq. (3.7), 0 = off).
    tau_ext : (N, n) external generalized torques on the links, N·m (zero-order hold).
    hand_on, q_hand : (N, n) a compliant "hand" pulling link i towards its angle at the sample
        the hand engaged plus q_hand, with ``options.hand_stiffness`` / ``hand_damping``, where
        hand_on > 0 (passive tests).
    faults : actuator faults; friction : "static" (Eq. 2.22) or "lugre" (Eq. 2.16).
    nominal, compensation, gains, passive : what the controller believes / uses.
    q0 : (n,) initial link angles (default q_des[0]); the plant starts at rest in static
        equilibrium (reducers preloaded with G(q0)).
    progress : ``progress(done, total)`` in control samples, every ``PROGRESS_SAMPLES`` (the run
        goes in pieces then, bit for bit the same).
    """
    if friction not in ("static", "lugre"):
        raise InvalidParameter("friction", f"{friction!r}: expected static or lugre")
    if noise not in ("none", "realistic"):
        raise InvalidParameter("noise", f"{noise!r}: expected none or realistic")
    t = np.ascontiguousarray(t, float)
    N, n = t.size, robot.n_joints
    z = lambda: np.zeros((N, n))
    tau_ff = z() if tau_ff is None else np.asarray(tau_ff, float)
    comp = np.ones((N, n)) if compensation_on is None else np.asarray(compensation_on, float)
    tau_ext = z() if tau_ext is None else np.asarray(tau_ext, float)
    hand_on = z() if hand_on is None else np.asarray(hand_on, float)
    q_hand = z() if q_hand is None else np.asarray(q_hand, float)
    q_des = np.ascontiguousarray(q_des, float)
    mode = np.ascontiguousarray(mode, float)
    for name, arr in (("q_des", q_des), ("mode", mode), ("tau_ff", tau_ff), ("compensation_on", comp),
                      ("tau_ext", tau_ext), ("hand_on", hand_on), ("q_hand", q_hand)):
        if arr.shape != (N, n):
            raise InvalidParameter(name, f"must have shape {(N, n)}, got {arr.shape}")
    from ..jit import inputs
    from . import kernel  # numba: imported where a kernel runs

    given = inputs(t, mode, q_des, tau_ff, comp, tau_ext, hand_on, q_hand)  # read-only views: one compiled kernel
    PP, origin, axis, com, inertia, grav = plant_arrays(robot, options)
    CP, TH, THK = controller_arrays(robot, gains, passive, nominal, compensation)

    ftype = np.zeros(n, np.int64)
    fk = np.zeros(n, np.int64)
    ramp_t0 = np.zeros(n)  # the time the ramp's ϑ·(t − t0) counts from
    framp = np.zeros(n)
    ftmax = np.zeros(n)
    for f in faults:
        i = robot.joint_names.index(robot.joint(f.joint).name)
        if f.kind not in FAULT_CODES:
            raise InvalidParameter("faults", f"{f.kind!r}: expected free-swinging, ramp or saturated")
        ftype[i] = FAULT_CODES[f.kind]
        fk[i] = int(np.searchsorted(t, f.time - 1e-9))
        if fk[i] >= N:
            ftype[i] = layout.F_NONE
        ramp_t0[i] = f.time if f.ramp_origin == "fault" else float(t[0])
        framp[i] = f.ramp_rate
        ftmax[i] = robot.joints[i].torque_limit if f.torque_max is None else f.torque_max

    rng = np.random.default_rng(seed)
    noisy = noise == "realistic"
    res = np.array([2 * np.pi / (4 * robot.sensors.encoder_lines * j.gear_ratio) for j in robot.joints])
    dt = float(np.median(np.diff(t))) if N > 1 else 1e-3
    alpha = np.full(n, 1.0 - np.exp(-2 * np.pi * robot.sensors.velocity_filter_hz * dt))
    tau_noise = rng.normal(0.0, robot.sensors.torque_noise, size=(N, n)) if noisy else np.zeros((N, n))
    bias = np.full(n, robot.sensors.torque_bias if noisy else 0.0)

    q0 = q_des[0].copy() if q0 is None else np.array(q0, float)
    g0 = kernel.gravity_torques(PP, origin, axis, com, inertia, grav, q0) - tau_ext[0]
    x0 = np.zeros((5, n))
    x0[0] = q0
    x0[2] = q0 + g0 / PP[:, layout.K]
    out = np.zeros((len(SIGNALS), N, n))
    memory, controllers = np.zeros((layout.MEMORY_ROWS, n)), new_state(n)
    step = max(N, 1) if progress is None else PROGRESS_SAMPLES
    for k0 in range(0, N, step):
        k1 = min(k0 + step, N)
        kernel.simulate_kernel(PP, origin, axis, com, inertia, grav, np.array([1.0 if friction == "lugre" else 0.0]),
                           int(options.substeps), given[0], CP, TH, THK, *given[1:], ftype, fk, ramp_t0, framp,
                           ftmax, res, alpha, noisy, tau_noise, bias, x0,
                           memory, *controllers, k0, k1, out)
        if progress is not None:
            progress(k1, N)
    signals = {name: out[k] for k, name in enumerate(SIGNALS)}
    return SimRun(t=t, signals=signals, mode=mode, q_des=q_des, bias=bias, options=options)
