"""Robot files (TOML), the RobotModel they describe, and the built-in robots.

A robot file needs only the keys shown in the README (name, joints with gear ratio, rotor
inertia, torque limit, position limits and nominal friction, and ``[arm] link_lengths`` where a
door analysis uses them); every other key has a documented default, listed with its meaning in
``KEY_DOCS`` and printed as a comment by ``mrrtool robot show``. One mechanism serves built-ins
and user files: built-ins are TOML files in ``mrrtool/robots/`` read by the same validator.
The drive values a URDF does not carry (``PLACEHOLDER_KEYS``) may be the string "FILL IN"
in a file made from one (``mrrtool.urdf``): the file loads, and ``RobotModel.require_values``
refuses them where an analysis would use them. ``[columns.JOINT]`` tables name a plain CSV's
columns per joint (``io/columns.py``).

Kinematic convention for simulation: joint i sits at ``origin`` (m) in the frame of link i-1
(zero rotation at q = 0) and turns about ``axis`` (unit vector in that frame). Link i's centre of
mass ``com`` and principal inertia ``inertia`` are in link i's frame. The rotor axis of module i is
taken parallel to its joint axis (z_mi = z_i), as in a modular joint.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, TypeVar

import numpy as np

from .chain import MOVABLE, ChainJoint, Inertial, KinematicChain, pose, rpy_of
from .errors import BadInput, InvalidParameter, listed
from .log import JOINT_SIGNALS, TOPIC_SIGNALS
from .robot_keys import FRICTION_KEYS

if TYPE_CHECKING:
    from .log import JointLog

# A value the user must fill in (a robot file made from a URDF, which carries none of these):
# the file loads, the key reads as nan, and ``RobotModel.require_values`` refuses to use it.
PLACEHOLDER = "FILL IN"
PLACEHOLDER_KEYS = ("gear_ratio", "rotor_inertia", "torque_limit", "friction.B", "friction.Fc",
                    "friction.Fs", "friction.Ftau")
DIRECTIONAL_KEYS = ("B", "Fc", "Fs", "Ftau")  # what [joints.friction_negative] may set


@dataclass(frozen=True)
class Friction:
    """Load-dependent Stribeck friction, Eq. (2.22), motor side (N·m, N·m·s/rad, s²/rad²).

    Fr(q̇, τ_s) = B q̇ + (g_l Fc + Fs e^{−Fτ q̇²}) sign q̇ with g_l = 1 + g1 |τ| + g2 τ², τ = τ_s/γ
    (Eq. (2.23)); q̇ is the link velocity. As a joint's ``friction_negative`` the levels B, Fc, Fs
    are magnitudes for q̇ < 0.

    Attributes
    ----------
    B : float
        Viscous friction, N·m·s/rad (motor-side torque per link rad/s).
    Fc : float
        Coulomb friction, N·m, motor side.
    Fs : float
        Static (Stribeck) friction above the Coulomb level, N·m, motor side.
    Ftau : float
        Stribeck shape Fτ = 1/q̇_s², s²/rad² (q̇_s the link-side Stribeck velocity).
    g1 : float
        Linear load factor of g_l, 1/(N·m), on the motor-side load τ_s/γ.
    g2 : float
        Quadratic load factor of g_l, 1/(N·m)², on τ_s/γ.
    theta : ndarray
        θ = [B, Fc, Fs, Fτ] of Eq. (2.27), shape (4,) (property).
    """

    B: float
    Fc: float
    Fs: float
    Ftau: float
    g1: float = 0.0
    g2: float = 0.0

    @property
    def theta(self) -> np.ndarray:
        """θ = [B, Fc, Fs, Fτ], Eq. (2.27)."""
        return np.array([self.B, self.Fc, self.Fs, self.Ftau])


@dataclass(frozen=True)
class Link:
    """Rigid link carried by a joint (simulation only).

    Attributes
    ----------
    mass : float
        Link mass, kg.
    com : tuple of 3 float
        Centre of mass in the link's own frame, m.
    inertia : tuple of 3 float
        Principal moments of inertia about the centre of mass, kg·m².
    """

    mass: float = 1.0
    com: tuple[float, float, float] = (0.1, 0.0, 0.0)
    inertia: tuple[float, float, float] = (0.001, 0.005, 0.005)


@dataclass(frozen=True)
class Joint:
    """One joint module: motor, harmonic drive (ratio γ), joint torque sensor.

    Attributes
    ----------
    name : str
        Joint name, as in the logs.
    gear_ratio : float
        Speed-reducer ratio γ (motor angle per link angle); nan while a ``PLACEHOLDER``.
    rotor_inertia : float
        Rotor inertia I_m, kg·m²; nan while a ``PLACEHOLDER``.
    torque_limit : float
        Motor torque limit τ_max, N·m, motor side; nan while a ``PLACEHOLDER``.
    position_limits : tuple of 2 float
        (lower, upper) link angle, rad.
    friction : Friction
        Nominal friction, Eq. (2.22), motor side: both directions, or q̇ > 0 when
        ``friction_negative`` is given.
    velocity_limit : float
        Link speed limit, rad/s.
    passive_compensation : tuple of 2 float or None
        Passive-mode feed-forward F_m (positive, negative direction), N·m, motor side, Eq. (3.7),
        as the robot file sets it; None for the default (see ``compensation``).
    origin : tuple of 3 float
        Joint position in the previous link's frame at q = 0, m (simulation).
    axis : tuple of 3 float
        Unit joint axis in the previous link's frame (simulation).
    link : Link
        The link this joint carries (simulation).
    effort_limit : float or None
        Joint torque limit, N·m, link side (a URDF's effort); None when not given.
    placeholders : tuple of str
        Keys still ``"FILL IN"`` in the robot file (``PLACEHOLDER_KEYS``), e.g. ``friction.Fc``.
    friction_negative : Friction or None
        B, Fc, Fs, Fτ for q̇ < 0 (magnitudes; g1, g2 are ``friction``'s); None: symmetric.
    directions : tuple of 2 Friction
        Friction for q̇ > 0 and q̇ < 0 (property).
    M : float
        Reflected rotor inertia M = I_m γ, Eq. (3.1), kg·m² (property).
    compensation : tuple of 2 float
        F_m (positive, negative), N·m, motor side, in effect: ``passive_compensation`` or
        0.8 (Fc + Fs) per direction (property).
    passive_threshold : tuple of 2 float
        External torque a passive joint needs before it moves, per direction, N·m, link side
        (property).
    """

    name: str
    gear_ratio: float
    rotor_inertia: float
    torque_limit: float
    position_limits: tuple[float, float]
    friction: Friction
    velocity_limit: float = 3.0
    passive_compensation: tuple[float, float] | None = None
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    link: Link = field(default_factory=Link)
    effort_limit: float | None = None
    placeholders: tuple[str, ...] = ()
    friction_negative: Friction | None = None

    @property
    def directions(self) -> tuple[Friction, Friction]:
        """Friction for q̇ > 0 and q̇ < 0.

        ``friction`` twice, unless ``friction_negative`` gives the negative direction its own
        B, Fc, Fs, Fτ (g1, g2 are always ``friction``'s: the load factor is shared; docs/design.md,
        Direction-dependent friction).
        """
        if self.friction_negative is None:
            return self.friction, self.friction
        shared = {"g1": self.friction.g1, "g2": self.friction.g2}
        return self.friction, dataclasses.replace(self.friction_negative, **shared)

    @property
    def M(self) -> float:
        """Reflected rotor inertia M_i = I_mi γ_i, Eq. (3.1) (kg·m²·γ, motor-side units)."""
        return self.rotor_inertia * self.gear_ratio

    @property
    def compensation(self) -> tuple[float, float]:
        """Passive-mode feed-forward F_m [positive, negative direction], Eq. (3.7), motor side.

        Default 0.8·(Fc + Fs): most of the breakaway friction, as in Table 3.1 (~80 % less
        external torque needed). Where F_m exceeds the sliding friction (Fc + B q̇) a passive joint
        that has started to move keeps moving slowly on its own compensation, as a compensated
        drive does; set ``passive_compensation`` explicitly to trade breakaway reduction for that.
        """
        if self.passive_compensation is not None:
            return self.passive_compensation
        positive, negative = (0.8 * (fr.Fc + fr.Fs) for fr in self.directions)
        return (positive, negative)

    @property
    def passive_threshold(self) -> tuple[float, float]:
        """Link-side torque a passive joint needs before it moves, per direction (N·m)."""
        positive, negative = (max(0.0, self.gear_ratio * (fr.Fc + fr.Fs - c))
                              for fr, c in zip(self.directions, self.compensation))
        return (positive, negative)

    def with_passive_threshold(self, threshold: float) -> Joint:
        """This joint with F_m of Eq. (3.7) chosen for a given ``passive_threshold``.

        F_m = Fc + Fs − threshold/γ in both directions (from ``friction``, the positive
        direction's); the friction itself is unchanged.

        Parameters
        ----------
        threshold : float
            The external torque the passive joint should need before it moves, N·m, link side.

        Returns
        -------
        Joint
            A copy with ``passive_compensation`` = (F_m, F_m).
        """
        fm = self.friction.Fc + self.friction.Fs - float(threshold) / self.gear_ratio
        return dataclasses.replace(self, passive_compensation=(fm, fm))


@dataclass(frozen=True)
class Arm:
    """Door-robot arm geometry, Eq. (4.3)-(4.5).

    Attributes
    ----------
    link_lengths : tuple of 4 float
        l1..l4 of the door robot's arm, m, Eq. (4.3)-(4.5).
    mount : tuple of 3 float
        Origin of the arm frame {O} relative to the base centre, [ahead, left, up], m.
    """

    link_lengths: tuple[float, float, float, float] = (0.25, 0.35, 0.35, 0.15)
    mount: tuple[float, float, float] = (0.30, 0.0, 0.55)


@dataclass(frozen=True)
class Base:
    """Differential-drive mobile base (door task).

    Attributes
    ----------
    footprint : tuple of 2 float
        Base rectangle (length, width), m, centred on the base centre.
    wheel_track : float
        Distance between the drive wheels, m.
    max_speed : float
        Base speed limit, m/s.
    max_yaw_rate : float
        Base yaw-rate limit, rad/s.
    max_wheel_speed : float
        Wheel rim speed limit, m/s.
    """

    footprint: tuple[float, float] = (0.90, 0.65)
    wheel_track: float = 0.50
    max_speed: float = 0.3
    max_yaw_rate: float = 1.0
    max_wheel_speed: float = 0.4


@dataclass(frozen=True)
class Sensors:
    """Sensor models used by the simulator (the ``realistic`` noise level).

    Attributes
    ----------
    encoder_lines : int
        Motor encoder lines per rotor revolution (× 4 quadrature: 2π/(4·lines·γ) rad at the link).
    torque_noise : float
        σ of the joint torque sensor's white noise, N·m, link side.
    torque_bias : float
        Bias of the joint torque sensor, N·m, link side.
    velocity_filter_hz : float
        Cut-off of the drive's first-order velocity filter, Hz.
    """

    encoder_lines: int = 4096
    torque_noise: float = 0.02
    torque_bias: float = 0.005
    velocity_filter_hz: float = 200.0


class _Named(Protocol):
    @property
    def name(self) -> str: ...


_J = TypeVar("_J", bound=_Named)


def named_joint(joints: Sequence[_J], name: str, missing: str) -> _J:
    """The joint called ``name`` of a robot's or a result's ``joints``.

    Parameters
    ----------
    joints : sequence
        Joints or per-joint results, each with a ``name``.
    name : str
        The name wanted.
    missing : str
        Start of the error message should there be none.

    Returns
    -------
    object
        The first of ``joints`` called ``name``.

    Raises
    ------
    BadInput
        None is called ``name``: ``missing``, then the joints' names.
    """
    for j in joints:
        if j.name == name:
            return j
    raise BadInput(f"{missing}; joints are {[j.name for j in joints]}")


@dataclass(frozen=True)
class RobotModel:
    """A robot as a robot file describes it: joints in order, arm geometry, base, sensors.

    Attributes
    ----------
    name : str
        Robot name, as its robot file gives it.
    joints : tuple of Joint
        The joints from the base outwards.
    description : str
        Free text.
    gravity : tuple of 3 float
        Gravity vector in the base frame, m/s² (simulation).
    arm : Arm
        Door-robot arm geometry.
    base : Base
        Mobile base geometry and limits.
    sensors : Sensors
        Sensor models of the simulator.
    topics : dict of str to str
        Per-signal topic overrides, signal → ``"TOPIC[:FIELD]"``.
    columns : dict of str to dict
        Plain-CSV column names per joint, joint → {signal: column}.
    source : str
        Where the robot came from: ``built-in:NAME``, the file's path, or ``parse_robot``'s
        ``source``.
    profile : str
        Robot-stack profile for its logs (``mrrtool profile list``); "" for none.
    unstated : tuple of str
        Keys of ``[arm]`` the robot file does not state (``"arm.link_lengths"``, ``"arm.mount"``):
        they hold the defaults, which no analysis may take for this robot's geometry
        (:meth:`require_arm`).
    chain : KinematicChain or None
        The arm's serial chain (``[chain]``, written by ``mrrtool.urdf`` from a URDF): its
        forward kinematics; None for a robot file without one (the thesis's robots).
    joint_names : tuple of str
        The joints' names, in order (property).
    n_joints : int
        Number of joints (property).
    """

    name: str
    joints: tuple[Joint, ...]
    description: str = ""
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    arm: Arm = field(default_factory=Arm)
    base: Base = field(default_factory=Base)
    sensors: Sensors = field(default_factory=Sensors)
    topics: dict[str, str] = field(default_factory=dict)
    columns: dict[str, dict[str, str]] = field(default_factory=dict)
    source: str = ""
    profile: str = ""
    unstated: tuple[str, ...] = ()
    chain: KinematicChain | None = None

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints' names, in order."""
        return tuple(j.name for j in self.joints)

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return len(self.joints)

    def joint(self, name: str) -> Joint:
        """The joint called ``name``.

        Parameters
        ----------
        name : str
            A joint name of ``joint_names``.

        Returns
        -------
        Joint
            That joint.

        Raises
        ------
        BadInput
            The robot has no such joint.
        """
        return named_joint(self.joints, name, f"robot {self.name}: no joint {name!r}")

    def for_joints(self, names: tuple[str, ...], where: str = "") -> RobotModel:
        """This robot restricted/reordered to a log's joint names (must all exist).

        Parameters
        ----------
        names : tuple of str
            Joint names, e.g. ``log.joint_names``, in the order wanted.
        where : str
            Where the names come from (a log's source), for the message.

        Returns
        -------
        RobotModel
            A copy whose ``joints`` are those joints in that order.

        Raises
        ------
        BadInput
            Some of ``names`` are not joints of this robot.
        """
        missing = [n for n in names if n not in self.joint_names]
        if missing:
            raise BadInput(
                f"{where + ': ' if where else ''}joint-name mismatch: log joints {listed(missing)} are not in robot {self.name} "
                f"(robot joints {listed(self.joint_names)}); use a robot file whose joint names match the log "
                "(`mrrtool robot from-urdf URDF -o robot.toml` makes one from the arm's URDF)"
            )
        return dataclasses.replace(self, joints=tuple(self.joint(n) for n in names))

    def require_arm(self, what: str) -> None:
        """Refuse a robot whose file does not state the door arm's geometry.

        Parameters
        ----------
        what : str
            What needs it (e.g. "the door estimate from the arm's joint angles"), for the message.

        Raises
        ------
        BadInput
            Naming the ``[arm]`` keys the robot file leaves out (and, for a robot with a
            ``chain``, that the chain serves the door estimate only).
        """
        if self.unstated:
            keys = ", ".join(self.unstated)
            chain = "" if self.chain is None else (
                f" (its [chain] {self.chain.base} -> {self.chain.tip} gives the door estimate by forward kinematics; "
                "the thesis's door-arm set points and base planning need the 5-link arm)")
            raise BadInput(f"{self.source or self.name}: robot {self.name} does not state {keys} ([arm]); {what} "
                           f"needs the door arm's geometry (Eq. (4.3)-(4.5)): give it in the robot file{chain}")

    def require_values(self, what: str) -> None:
        """Refuse a robot whose drive values are still placeholders.

        An analysis needs the drive values a URDF does not carry (``PLACEHOLDER_KEYS``).

        Parameters
        ----------
        what : str
            The analysis that needs them (e.g. "friction identification"), for the message.

        Raises
        ------
        BadInput
            Naming the placeholder keys (``PLACEHOLDER``) of the first joint that has any.
        """
        for j in self.joints:
            if j.placeholders:
                one = len(j.placeholders) == 1
                raise BadInput(f"{self.source or self.name}: joint {j.name!r}: {', '.join(j.placeholders)} "
                               f"{'is' if one else 'are'} still \"{PLACEHOLDER}\"; {what} needs "
                               f"{'it' if one else 'them'}: fill {'it' if one else 'them'} in the robot file")

    def with_friction(self, friction: dict[str, Friction],
                      negative: dict[str, Friction] | None = None) -> RobotModel:
        """This robot with other friction for the joints in ``friction``; the others unchanged.

        Parameters
        ----------
        friction : dict of str to Friction
            New ``Joint.friction`` per joint name.
        negative : dict of str to Friction, optional
            ``Joint.friction_negative`` (q̇ < 0) per joint name; a joint of ``friction`` not in it
            becomes symmetric.

        Returns
        -------
        RobotModel
            The changed copy.
        """
        negative = negative or {}
        joints = tuple(dataclasses.replace(j, friction=friction[j.name], friction_negative=negative.get(j.name))
                       if j.name in friction else j for j in self.joints)
        return dataclasses.replace(self, joints=joints)


# --------------------------------------------------------------------------------------
# loading and validation

BUILTIN = ("mrr-2link", "mrr-3dof", "mobile-mrr")
MAX_JOINTS = 64  # a modular arm of more joints is not a robot file mistake we can analyse
MAX_NUMBER = 1e9  # largest magnitude of any number in a robot file: beyond any robot, and small
#                  enough that the models' products (M = I_m gamma, gamma tau, ...) stay finite

KEY_DOCS = {
    "name": "robot name",
    "description": "free text",
    "gravity": "gravity vector in the base frame, m/s^2 (simulation)",
    "joints.name": "joint name, as in the logs' JointState.name",
    "joints.gear_ratio": "speed-reducer ratio gamma (harmonic drive)",
    "joints.rotor_inertia": "rotor inertia I_m, kg m^2",
    "joints.torque_limit": "motor torque limit tau_max, N m, motor side (effort_limit / gear_ratio when the motor limits)",
    "joints.effort_limit": "joint torque limit, N m, link side (the URDF's effort; optional)",
    "joints.position_limits": "[lower, upper] link angle, rad",
    "joints.velocity_limit": "link speed limit, rad/s (default 3.0)",
    "joints.passive_compensation": "passive-mode F_m [positive, negative], N m motor side, Eq. (3.7) (default 0.8*(Fc+Fs))",
    "joints.origin": "joint position in the previous link's frame at q = 0, m (simulation)",
    "joints.axis": "joint axis in the previous link's frame (simulation; default [0, 0, 1])",
    "joints.friction.B": "viscous friction, N m s/rad, motor side, Eq. (2.22)",
    "joints.friction.Fc": "Coulomb friction, N m, motor side",
    "joints.friction.Fs": "static (Stribeck) friction, N m, motor side",
    "joints.friction.Ftau": "Stribeck shape F_tau = 1/dq_s^2, s^2/rad^2",
    "joints.friction.g1": "load dependence g_l = 1 + g1|tau| + g2 tau^2, Eq. (2.23), on tau = tau_s/gamma "
                           "(docs/design.md, Interpretations of the thesis)",
    "joints.friction.g2": "see g1",
    "joints.friction_negative": "optional: B, Fc, Fs, Ftau for negative velocity (levels as magnitudes; "
                                "g1, g2 from [joints.friction]); absent = symmetric friction",
    "joints.link.mass": "link mass, kg (simulation; default 1.0)",
    "joints.link.com": "link centre of mass in its own frame, m",
    "joints.link.inertia": "principal inertia about the centre of mass, kg m^2",
    "arm.link_lengths": "l1..l4 of the door robot, m, Eq. (4.3)-(4.5) (default 0.25, 0.35, 0.35, 0.15)",
    "arm.mount": "arm base {O} relative to the base centre [ahead, left, up], m (default 0.30, 0, 0.55)",
    "base.footprint": "base rectangle [length, width], m (default 0.90 x 0.65, PowerBot-sized)",
    "base.wheel_track": "distance between the drive wheels, m",
    "base.max_speed": "base speed limit, m/s",
    "base.max_yaw_rate": "base yaw-rate limit, rad/s",
    "base.max_wheel_speed": "wheel rim speed limit, m/s",
    "sensors.encoder_lines": "motor encoder lines (x4 quadrature, x gear ratio at the link)",
    "sensors.torque_noise": "torque-sensor noise sigma, N m",
    "sensors.torque_bias": "torque-sensor bias, N m",
    "sensors.velocity_filter_hz": "cut-off of the drive's velocity filter, Hz",
    "topics": "per-signal topic overrides, e.g. q = \"/arm/joint_states:position\"",
    "profile": "robot-stack profile for its logs (mrrtool profile list), e.g. \"franka\"",
    "columns": "plain-CSV columns per joint, e.g. [columns.j2] dq = \"vel2\" (docs/design.md, Named CSV joints)",
    "chain": "the arm's serial kinematic chain, the URDF's convention (docs/design.md, Kinematic chains)",
    "chain.base": "base link: poses are in its frame",
    "chain.tip": "tip link (the grasp or tool frame)",
    "chain.urdf_sha256": "SHA-256 of the URDF the chain came from",
    "chain.tip_xyz": "last joint's child link -> tip link: translation, m",
    "chain.tip_rpy": "last joint's child link -> tip link: roll, pitch, yaw, rad",
    "chain.joints.name": "joint name, as in the logs",
    "chain.joints.type": "revolute, continuous or prismatic",
    "chain.joints.child": "the link the joint moves",
    "chain.joints.xyz": "joint frame in the parent link's frame at q = 0: translation, m",
    "chain.joints.rpy": "joint frame in the parent link's frame at q = 0: roll, pitch, yaw, rad",
    "chain.joints.axis": "unit axis in the joint frame",
    "chain.joints.lower": "lower position limit, rad or m (optional)",
    "chain.joints.upper": "upper position limit, rad or m (optional)",
    "chain.joints.velocity": "velocity limit, rad/s or m/s (optional)",
    "chain.joints.effort": "effort limit, N m or N (optional)",
    "chain.joints.mass": "child link's mass with the links fixed to it, kg",
    "chain.joints.com": "its centre of mass in the child link's frame, m",
    "chain.joints.inertia": "its inertia about the centre of mass [ixx, ixy, ixz, iyy, iyz, izz], kg m^2",
}


def load_robot(robot_spec: str | Path | None, default: str = "mrr-2link") -> RobotModel:
    """A built-in robot by name, or a robot TOML file by path.

    Parameters
    ----------
    robot_spec : str, Path or None
        A built-in name (``BUILTIN``) or the path of a robot TOML file; None for ``default``.
    default : str
        The built-in used when ``robot_spec`` is None.

    Returns
    -------
    RobotModel
        The validated robot; ``source`` says where it came from.

    Raises
    ------
    InvalidParameter
        ``robot_spec`` is neither a built-in name nor an existing file.
    BadInput
        The file cannot be read or is not a valid robot file (the message names the key).

    Examples
    --------
    >>> from mrrtool.robot import load_robot
    >>> robot = load_robot("mrr-2link")
    >>> robot.joint_names, robot.source
    (('j1', 'j2'), 'built-in:mrr-2link')
    >>> load_robot(None, default="mobile-mrr").n_joints
    5
    """
    spec = default if robot_spec is None else robot_spec
    text_spec = str(spec)
    if text_spec in BUILTIN:
        text = resources.files("mrrtool").joinpath("robots", f"{text_spec}.toml").read_text()
        return parse_robot(text, source=f"built-in:{text_spec}")
    path = Path(text_spec)
    if not path.exists():
        raise InvalidParameter(
            "robot_spec", f"{text_spec}: neither a built-in robot ({', '.join(BUILTIN)}) nor a file"
        )
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as err:
        raise BadInput(f"{path}: cannot read robot file: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise BadInput(f"{path}: a robot file is UTF-8 TOML; byte 0x{err.object[err.start]:02x} at offset {err.start} "
                       "is not UTF-8") from None
    return parse_robot(text, source=str(path))


def robot_for_log(log: JointLog, robot_spec: str | Path | RobotModel | None = None, *,
                  default: str = "mrr-2link") -> RobotModel:
    """The robot to analyse ``log`` with.

    The one given, else the built-in robot the log was recorded with (``log.meta["robot"]``,
    written by the simulator), else ``default``. The robot is not restricted to the log's joints
    (:meth:`RobotModel.for_joints` does that).

    Parameters
    ----------
    log : JointLog
        The log; only its ``meta["robot"]`` is read.
    robot_spec : RobotModel, str, Path or None
        A :class:`RobotModel` (returned as is), a built-in name or a robot file
        (:func:`load_robot`), or None.
    default : str
        The built-in used when neither ``robot_spec`` nor the log names a built-in robot.

    Returns
    -------
    RobotModel
        The robot.

    Raises
    ------
    InvalidParameter
        ``robot_spec`` is neither a built-in name nor an existing file.
    BadInput
        The robot file cannot be read or is not a valid robot file.
    """
    if isinstance(robot_spec, RobotModel):
        return robot_spec
    if robot_spec is not None:
        return load_robot(robot_spec)
    recorded = log.meta.get("robot")
    if recorded is not None and recorded not in BUILTIN:
        raise BadInput(f"{log.meta.get('source', 'log')}: its metadata names robot {recorded!r}, which is not a "
                       f"built-in ({', '.join(BUILTIN)}): give that robot's file")
    return load_robot(recorded or default)


def parse_robot(text: str, source: str = "<robot>") -> RobotModel:
    """Validate a robot TOML document into a RobotModel (one-line errors naming the key).

    Parameters
    ----------
    text : str
        The TOML document.
    source : str
        Where it came from, for the messages and ``RobotModel.source``.

    Returns
    -------
    RobotModel
        The robot; keys not given take the defaults of ``KEY_DOCS``.

    Raises
    ------
    BadInput
        Not valid TOML, a missing required key, a value of the wrong type or out of range, an
        unknown key, or duplicate joint names.
    """
    try:
        doc = tomllib.loads(text)
    except ValueError as err:  # TOMLDecodeError, or an integer literal beyond Python's digit limit
        raise BadInput(f"{source}: not valid TOML: {err}") from None
    except RecursionError:  # tomllib recurses once per nested array / inline table
        raise BadInput(f"{source}: not valid TOML: arrays or inline tables nested too deeply") from None
    reader = _Keys(doc, source)
    joints_raw = reader.take("joints", list, required=True)
    if not 1 <= len(joints_raw) <= MAX_JOINTS:
        raise BadInput(f"{source}: [[joints]] must hold 1 to {MAX_JOINTS} joints, found {len(joints_raw)}")
    joints = tuple(_parse_joint(j, f"{source}: joints[{k}]") for k, j in enumerate(joints_raw))
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        raise BadInput(f"{source}: duplicate joint names {names}")
    arm_raw = _Keys(reader.take("arm", dict, default={}), f"{source}: [arm]")
    base_raw = _Keys(reader.take("base", dict, default={}), f"{source}: [base]")
    sens_raw = _Keys(reader.take("sensors", dict, default={}), f"{source}: [sensors]")
    topics = reader.take("topics", dict, default={})
    for k, v in topics.items():
        if k not in TOPIC_SIGNALS:
            raise BadInput(f"{source}: [topics]: key {k!r} is not a signal; expected one of {', '.join(TOPIC_SIGNALS)}")
        if not isinstance(v, str):
            raise BadInput(f"{source}: topics.{k} must be a string \"TOPIC[:FIELD]\", got {v!r}")
    columns = _parse_columns(reader.take("columns", dict, default={}), names, source)
    model = RobotModel(
        name=reader.name("name"),
        description=reader.take("description", str, default=""),
        gravity=reader.vector("gravity", 3, default=(0.0, 0.0, -9.81)),
        joints=joints,
        arm=Arm(
            link_lengths=arm_raw.vector("link_lengths", 4, default=Arm.link_lengths, positive=True),
            mount=arm_raw.vector("mount", 3, default=Arm.mount),
        ),
        unstated=tuple(f"arm.{k}" for k in ("link_lengths", "mount") if k not in arm_raw.table),
        base=Base(
            footprint=base_raw.vector("footprint", 2, default=Base.footprint, positive=True),
            wheel_track=base_raw.number("wheel_track", Base.wheel_track, positive=True),
            max_speed=base_raw.number("max_speed", Base.max_speed, positive=True),
            max_yaw_rate=base_raw.number("max_yaw_rate", Base.max_yaw_rate, positive=True),
            max_wheel_speed=base_raw.number("max_wheel_speed", Base.max_wheel_speed, positive=True),
        ),
        sensors=Sensors(
            encoder_lines=sens_raw.count("encoder_lines", Sensors.encoder_lines),
            torque_noise=sens_raw.number("torque_noise", Sensors.torque_noise, nonnegative=True),
            torque_bias=sens_raw.number("torque_bias", Sensors.torque_bias),
            velocity_filter_hz=sens_raw.number(
                "velocity_filter_hz", Sensors.velocity_filter_hz, positive=True
            ),
        ),
        topics=dict(topics),
        columns=columns,
        source=source,
        profile=reader.take("profile", str, default=""),
        chain=_parse_chain(reader.take("chain", dict, default=None), source),
    )
    for part in (reader, arm_raw, base_raw, sens_raw):
        part.reject_unknown()
    return model


def _parse_chain(raw: dict | None, source: str) -> KinematicChain | None:
    """The ``[chain]`` table and its ``[[chain.joints]]``."""
    if raw is None:
        return None
    keys = _Keys(raw, f"{source}: [chain]")
    joints_raw = keys.take("joints", list, required=True)
    if not 1 <= len(joints_raw) <= MAX_JOINTS:
        raise BadInput(f"{source}: [[chain.joints]] must hold 1 to {MAX_JOINTS} joints, found {len(joints_raw)}")
    joints = []
    for k, one in enumerate(joints_raw):
        if not isinstance(one, dict):
            raise BadInput(f"{source}: chain.joints[{k}]: expected a table, got {type(one).__name__}")
        jk = _Keys(one, f"{source}: chain.joints[{k}]")
        name = jk.name("name")
        jk.where = f"{source}: chain.joints[{k}] ({name})"
        kind = jk.take("type", str, required=True)
        if kind not in MOVABLE:
            raise BadInput(f"{jk.where}: key 'type' must be one of {', '.join(MOVABLE)}, got {kind!r}")
        axis = np.array(jk.vector("axis", 3, required=True))
        if abs(float(np.linalg.norm(axis)) - 1) > 1e-6:
            raise BadInput(f"{jk.where}: key 'axis' must be a unit vector, got {axis.tolist()}")
        limits = {key: jk.number(key, None) if key in one else None for key in ("lower", "upper")}
        limits |= {key: jk.number(key, None, positive=True) if key in one else None for key in ("velocity", "effort")}
        if limits["lower"] is not None and limits["upper"] is not None and not limits["lower"] <= limits["upper"]:
            raise BadInput(f"{jk.where}: lower must be <= upper, got {limits['lower']} and {limits['upper']}")
        inertia = jk.vector("inertia", 6, required=True)
        joints.append(ChainJoint(
            name=name, kind=kind, origin=pose(jk.vector("xyz", 3, required=True), jk.vector("rpy", 3, required=True)),
            axis=tuple(axis), child=jk.take("child", str, required=True),
            inertial=Inertial(jk.number("mass", None, nonnegative=True), jk.vector("com", 3, required=True), inertia),
            **limits))
        jk.reject_unknown()
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        raise BadInput(f"{source}: [chain]: duplicate joint names {names}")
    chain = KinematicChain(base=keys.name("base"), tip=keys.name("tip"), joints=tuple(joints),
                           tip_offset=pose(keys.vector("tip_xyz", 3, default=(0.0, 0.0, 0.0)),
                                           keys.vector("tip_rpy", 3, default=(0.0, 0.0, 0.0))),
                           urdf_sha256=keys.take("urdf_sha256", str, default=None))
    keys.reject_unknown()
    return chain


def _parse_columns(table: dict, joints: list[str], source: str) -> dict[str, dict[str, str]]:
    """The ``[columns.JOINT]`` tables: ``SIGNAL = "COLUMN"`` of a plain CSV, per robot joint."""
    out = {}
    for joint, cols in table.items():
        if joint not in joints:
            raise BadInput(f"{source}: [columns]: no joint {joint!r} in this robot; its joints are {joints}")
        if not isinstance(cols, dict):
            raise BadInput(f"{source}: columns.{joint} must be a table of SIGNAL = \"COLUMN\", got {cols!r}")
        for signal, column in cols.items():
            if signal not in JOINT_SIGNALS:
                raise BadInput(f"{source}: [columns.{joint}]: key {signal!r} is not a joint signal; expected one "
                               f"of {', '.join(JOINT_SIGNALS)}")
            if not isinstance(column, str) or not column.strip():
                raise BadInput(f"{source}: columns.{joint}.{signal} must be a column name, got {column!r}")
        out[joint] = dict(cols)
    return out


def _parse_joint(raw: Any, where: str) -> Joint:
    if not isinstance(raw, dict):
        raise BadInput(f"{where}: expected a table, got {type(raw).__name__}")
    keys = _Keys(raw, where)
    name = keys.name("name")
    where = f"{where} ({name})"
    keys.where = where
    fr = _Keys(keys.take("friction", dict, required=True), f"{where}: friction")
    placeholders: list[str] = []

    def drive_value(table: _Keys, key: str, prefix: str = "", **sign) -> float:
        """A required number, or nan for the ``PLACEHOLDER`` string (remembered in ``placeholders``)."""
        if table.table.get(key) == PLACEHOLDER:
            table.used.add(key)
            placeholders.append(prefix + key)
            return float("nan")
        return table.number(key, None, **sign)

    friction = Friction(**{k: drive_value(fr, k, "friction.", nonnegative=True) if k not in ("g1", "g2")
                           else fr.number(k, 0.0) for k in FRICTION_KEYS})
    neg_raw = keys.take("friction_negative", dict, default=None)
    neg = None if neg_raw is None else _Keys(neg_raw, f"{where}: friction_negative")
    friction_negative = None if neg is None else dataclasses.replace(
        friction, **{k: neg.number(k, None, nonnegative=True) for k in DIRECTIONAL_KEYS})
    lk = _Keys(keys.take("link", dict, default={}), f"{where}: link")
    lo, hi = keys.vector("position_limits", 2, required=True)
    if not lo < hi:
        raise BadInput(f"{where}: position_limits must be [lower, upper] with lower < upper, got [{lo}, {hi}]")
    comp = keys.vector("passive_compensation", 2, default=None, nonnegative=True)
    ax, ay, az = _unit_axis(keys.vector("axis", 3, default=(0.0, 0.0, 1.0)), where)
    gear_ratio = drive_value(keys, "gear_ratio", positive=True)
    rotor_inertia = drive_value(keys, "rotor_inertia", positive=True)
    torque_limit = drive_value(keys, "torque_limit", positive=True)
    joint = Joint(
        name=name,
        gear_ratio=gear_ratio,
        rotor_inertia=rotor_inertia,
        torque_limit=torque_limit,
        effort_limit=keys.number("effort_limit", None, positive=True) if "effort_limit" in raw else None,
        position_limits=(lo, hi),
        friction=friction,
        velocity_limit=keys.number("velocity_limit", 3.0, positive=True),
        passive_compensation=comp,
        origin=keys.vector("origin", 3, default=(0.0, 0.0, 0.0)),
        axis=(ax, ay, az),
        link=Link(
            mass=lk.number("mass", Link.mass, positive=True),
            com=lk.vector("com", 3, default=Link.com),
            inertia=lk.vector("inertia", 3, default=Link.inertia, positive=True),
        ),
        placeholders=tuple(k for k in PLACEHOLDER_KEYS if k in placeholders),
        friction_negative=friction_negative,
    )
    for part in (keys, fr, lk, *((neg,) if neg is not None else ())):
        part.reject_unknown()
    return joint


def _unit_axis(axis: tuple[float, ...], where: str) -> tuple[float, ...]:
    """``axis`` divided by its norm; kept as written when that norm is 1 to rounding (4 ulps).

    Normalising is thus idempotent, so the axis ``robot_to_toml`` writes reads back to the same
    bits (a unit axis has a computed norm within 1 ulp of 1, and dividing by that norm again moved
    it by an ulp on every round trip). The axis is scaled by its largest component first, so tiny
    components neither underflow the norm nor lose digits.
    """
    scale = max(abs(a) for a in axis)
    if not scale > 0:
        raise BadInput(f"{where}: axis must be a non-zero 3-vector, got {list(axis)}")
    if abs(math.hypot(*axis) - 1.0) <= 4 * sys.float_info.epsilon:
        return axis
    scaled = [a / scale for a in axis]
    norm = math.hypot(*scaled)
    return tuple(a / norm for a in scaled)


def _sane(value: Any) -> bool:
    """A TOML number (not a boolean), finite, of magnitude at most ``MAX_NUMBER``."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and abs(value) <= MAX_NUMBER


class _Keys:
    """Reads typed keys from one TOML table and remembers which were used."""

    def __init__(self, table: dict, where: str):
        self.table, self.where = table, where
        self.used: set[str] = set()

    def take(self, key, kind, required=False, default=None):
        if key not in self.table:
            if required:
                raise BadInput(f"{self.where}: missing required key '{key}'")
            return default
        self.used.add(key)
        value = self.table[key]
        if not isinstance(value, kind):
            kinds = kind if isinstance(kind, tuple) else (kind,)
            expected = "number" if float in kinds else " or ".join(k.__name__ for k in kinds)
            raise BadInput(f"{self.where}: key '{key}' must be a {expected}, got {type(value).__name__} {value!r}")
        return value

    def number(self, key, default, positive=False, nonnegative=False) -> float:
        value = self.take(key, (int, float), required=default is None, default=default)
        if not _sane(value):
            raise BadInput(f"{self.where}: key '{key}' must be a finite number of magnitude <= {MAX_NUMBER:g}, "
                           f"got {value!r}")
        if (positive and not value > 0) or (nonnegative and not value >= 0):
            raise BadInput(f"{self.where}: key '{key}' must be {'> 0' if positive else '>= 0'}, got {value!r}")
        return float(value)

    def count(self, key, default) -> int:
        """A positive integer (a float with an integral value is accepted)."""
        value = self.number(key, default, positive=True)
        if value != int(value):
            raise BadInput(f"{self.where}: key '{key}' must be a positive integer, got {value!r}")
        return int(value)

    def name(self, key) -> str:
        """A required non-empty name without commas or control characters.

        Names become CSV column names ``<joint>/<signal>``.
        """
        value = self.take(key, str, required=True)
        if not value.strip() or any(c == "," or not c.isprintable() for c in value):
            raise BadInput(f"{self.where}: key '{key}' must be a non-empty name without commas or "
                           f"control characters, got {value!r}")
        return value

    def vector(self, key, n, default=None, required=False, positive=False, nonnegative=False):
        value = self.take(key, list, required=required, default=default)
        if value is None:
            return None
        ok = len(value) == n and all(_sane(v) for v in value)
        if not ok or (positive and any(v <= 0 for v in value)) or (nonnegative and any(v < 0 for v in value)):
            kind = "positive numbers" if positive else "numbers >= 0" if nonnegative else "finite numbers"
            raise BadInput(f"{self.where}: key '{key}' must be a list of {n} {kind} "
                           f"(magnitude <= {MAX_NUMBER:g}), got {value!r}")
        return tuple(float(v) for v in value)

    def reject_unknown(self) -> None:
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            raise BadInput(f"{self.where}: unknown key '{unknown[0]}' (see `mrrtool robot show` for the keys)")


# --------------------------------------------------------------------------------------
# writing


def robot_to_toml(model: RobotModel) -> str:
    """A complete, commented TOML document describing ``model``.

    Every key is written, each with its meaning, unit and default as a comment (``KEY_DOCS``),
    so the output is a template for a new robot file. It parses back to the same robot (with the
    default passive compensation written out as explicit values) and to the same text.

    Parameters
    ----------
    model : RobotModel
        The robot to describe.

    Returns
    -------
    str
        The TOML text, ending with a newline.

    Examples
    --------
    >>> from mrrtool.robot import load_robot, parse_robot, robot_to_toml
    >>> robot = load_robot("mrr-3dof")
    >>> text = robot_to_toml(robot)
    >>> text.splitlines()[1]
    'name = "mrr-3dof"  # robot name'
    >>> again = parse_robot(text)
    >>> robot_to_toml(again) == text
    True
    >>> again.joint("j1").friction == robot.joint("j1").friction
    True
    >>> [round(f, 4) for f in again.joint("j1").compensation]
    [0.0459, 0.0459]
    """
    out = ["# mrrtool robot file. Every key is shown; comments give meaning, unit and default."]
    out += _kv("name", model.name, "name")
    if model.description:
        out += _kv("description", model.description, "description")
    out += _kv("gravity", model.gravity, "gravity")
    if model.profile:
        out += _kv("profile", model.profile, "profile")
    for j in model.joints:
        out += ["", "[[joints]]"]
        for key in ("name", "gear_ratio", "rotor_inertia", "torque_limit", "effort_limit", "position_limits",
                    "velocity_limit"):
            if key in j.placeholders:
                out += _placeholder(key, f"joints.{key}")
            elif getattr(j, key) is not None:
                out += _kv(key, getattr(j, key), f"joints.{key}")
        if j.passive_compensation is None and any(k.startswith("friction.") for k in j.placeholders):
            out.append(f"# passive_compensation: {KEY_DOCS['joints.passive_compensation']}")  # from the friction
        else:
            out += _kv("passive_compensation", j.compensation, "joints.passive_compensation")
            if not j.placeholders:
                thr = ", ".join(f"{v:.3g}" for v in j.passive_threshold)
                out.append(f"# -> passive joint needs about [{thr}] N m (link side) before it moves")
        out += _kv("origin", j.origin, "joints.origin")
        out += _kv("axis", j.axis, "joints.axis")
        out.append("[joints.friction]")
        for key in FRICTION_KEYS:
            if f"friction.{key}" in j.placeholders:
                out += _placeholder(key, f"joints.friction.{key}")
            else:
                out += _kv(key, getattr(j.friction, key), f"joints.friction.{key}")
        if j.friction_negative is not None:
            out += [f"# {KEY_DOCS['joints.friction_negative']}", "[joints.friction_negative]"]
            out += [f"{key} = {_toml_value(getattr(j.friction_negative, key))}" for key in DIRECTIONAL_KEYS]
        out.append("[joints.link]")
        for key in ("mass", "com", "inertia"):
            out += _kv(key, getattr(j.link, key), f"joints.link.{key}")
    for section in ("arm", "base", "sensors"):
        obj = getattr(model, section)
        out += ["", f"[{section}]"]
        for f in dataclasses.fields(obj):
            line = _kv(f.name, getattr(obj, f.name), f"{section}.{f.name}")
            out += [f"# {line[0]} (not stated: the default)"] if f"{section}.{f.name}" in model.unstated else line
    out += ["", f"# {KEY_DOCS['topics']}", "[topics]"]
    out += [f"{k} = {_toml_value(v)}" for k, v in model.topics.items()]
    out += ["", f"# {KEY_DOCS['columns']}"]
    for joint, cols in model.columns.items():
        out.append(f"[columns.{_toml_value(joint)}]")
        out += [f"{k} = {_toml_value(v)}" for k, v in cols.items()]
    if model.chain is not None:
        out += _chain_toml(model.chain)
    return "\n".join(out) + "\n"


def _chain_toml(chain: KinematicChain) -> list[str]:
    """The ``[chain]`` table (origins as the URDF's xyz and rpy)."""
    out = ["", f"# {KEY_DOCS['chain']}", "[chain]"]
    out += _kv("base", chain.base, "chain.base") + _kv("tip", chain.tip, "chain.tip")
    if chain.urdf_sha256 is not None:
        out += _kv("urdf_sha256", chain.urdf_sha256, "chain.urdf_sha256")
    out += _kv("tip_xyz", chain.tip_offset[:3, 3], "chain.tip_xyz")
    out += _kv("tip_rpy", _rpy(chain.tip_offset), "chain.tip_rpy")
    for j in chain.joints:
        out += ["", "[[chain.joints]]"]
        values = {"name": j.name, "type": j.kind, "child": j.child, "xyz": j.origin[:3, 3],
                  "rpy": _rpy(j.origin), "axis": j.axis, "lower": j.lower, "upper": j.upper,
                  "velocity": j.velocity, "effort": j.effort, "mass": j.inertial.mass, "com": j.inertial.com,
                  "inertia": j.inertial.inertia}
        for key, value in values.items():
            if value is not None:
                out += _kv(key, value, f"chain.joints.{key}")
    return out


def _rpy(transform: np.ndarray) -> tuple[float, ...]:
    """Roll, pitch, yaw of a transform, with -0.0 written as 0.0."""
    return tuple(a + 0.0 for a in rpy_of(transform[:3, :3]))


def _kv(key: str, value: Any, doc_key: str) -> list[str]:
    return [f"{key} = {_toml_value(value)}  # {KEY_DOCS[doc_key]}"]


def _placeholder(key: str, doc_key: str) -> list[str]:
    return [f"{key} = {_toml_value(PLACEHOLDER)}  # PLACEHOLDER, fill in: {KEY_DOCS[doc_key]}"]


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        # a TOML basic string: JSON's escapes (\\ \" \n \t \uXXXX ...) are all valid TOML ones
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, (tuple, list, np.ndarray)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))
