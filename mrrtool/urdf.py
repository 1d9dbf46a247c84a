"""Robot files from URDF robot descriptions.

The URDF is read with the standard library's XML parser (expat through
``xml.etree.ElementTree.TreeBuilder``) with DTDs refused: a ``<!DOCTYPE>`` or ``<!ENTITY>``
declaration is an error, so no entity is ever expanded or fetched. Its joints must form a tree
(one root link, one parent per link, no cycle). ``urdf_to_robot_toml`` turns it into a robot file:

- ``[chain]``: the arm as a serial ``chain.KinematicChain`` (each movable joint's origin, axis
  and limits, each link's inertial with the links fixed to it folded in, base, tip, tip offset
  and the URDF's SHA-256), so the file is standalone and every analysis has the arm's forward
  kinematics. The chain runs from BASE to TIP when given (the arm chain); otherwise it is chosen
  when the tree makes it unambiguous (``auto_chain``: from the root down the single branch that
  holds movable joints, ending before a gripper's branching -- the gripper's joints stay out --
  and on the one fixed frame below, if there is just one); the file's header says which;
- from the URDF: the joint names, ``position_limits`` (lower, upper; a continuous joint gets one
  turn, [-pi, pi]), ``velocity_limit`` and ``effort_limit`` (link side, N m);
- with an arm chain (BASE and TIP links): the chain's joints come first, in chain order (the
  door analyses read q1..q5 of the first five joints), and the door arm's ``[arm]
  link_lengths`` l1..l4 of Eq. (4.3)-(4.5) are the distances between consecutive joint origins
  at q = 0 (l4: J5 to the TIP link's origin) where the geometry allows: five rotary joints, no
  prismatic one, and J4, J5 at one point (the double universal joint at the wrist). ``mount``
  is J1's origin in the BASE link's frame;
- what a URDF does not carry -- gear ratio, rotor inertia, motor torque limit, nominal
  friction -- is the placeholder ``robot.PLACEHOLDER``: the file loads, and an analysis that
  needs such a value refuses to run (``RobotModel.require_values``). The simulation keys
  (origin, axis, link inertia), base and sensors are mrrtool's defaults.

Prismatic, planar and floating joints and mimic joints are left out of ``[[joints]]`` (a joint
module of a robot file is a rotary drive; a prismatic joint of the chain stays in ``[chain]``);
each joint outside the chain is named in the file's header.
"""

from __future__ import annotations

import hashlib
import math
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import NoReturn
from xml.parsers import expat

import numpy as np

from .chain import MOVABLE, ChainJoint, Inertial, KinematicChain, pose
from .errors import BadInput
from .robot import (
    MAX_JOINTS,
    PLACEHOLDER,
    PLACEHOLDER_KEYS,
    Arm,
    Friction,
    Joint,
    RobotModel,
    parse_robot,
    robot_to_toml,
)

ROTARY = ("revolute", "continuous")
JOINT_TYPES = (*ROTARY, "prismatic", "fixed", "floating", "planar")
COINCIDENT_M = 1e-6  # J4 and J5 closer than this are one point (the wrist's universal joint)
GRIPPER_JOINTS = 2  # a branching whose subtree holds at most this many independent joints is a gripper


@dataclass(frozen=True)
class UrdfLimit:
    """A joint's ``<limit>``: None for an attribute the URDF leaves out."""

    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` as the URDF states it (origin: 4x4 parent link -> joint frame)."""

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray
    axis: tuple[float, float, float]
    limit: UrdfLimit | None
    mimic: str | None


@dataclass(frozen=True)
class Urdf:
    """A parsed URDF: its name, links (with their inertials, in order) and joints, a tree."""

    name: str
    links: dict[str, Inertial]
    joints: tuple[UrdfJoint, ...]
    sha256: str

    @property
    def root(self) -> str:
        """The link no joint has as its child."""
        children = {j.child for j in self.joints}
        return next(link for link in self.links if link not in children)

    @cached_property
    def _children(self) -> dict[str, list[UrdfJoint]]:
        out: dict[str, list[UrdfJoint]] = {link: [] for link in self.links}
        for j in self.joints:
            out[j.parent].append(j)
        return out

    def children(self, link: str) -> list[UrdfJoint]:
        """The joints whose parent is ``link``."""
        return self._children[link]

    @cached_property
    def independent_below(self) -> dict[str, int]:
        """Per link, the independent (non-mimic) movable joints in the subtree below it."""
        return self._count_below(lambda j: j.type in MOVABLE and j.mimic is None)

    @cached_property
    def movable_below(self) -> dict[str, int]:
        """Per link, the movable joints (mimic ones too) in the subtree below it."""
        return self._count_below(lambda j: j.type in MOVABLE)

    def _count_below(self, counts: Callable[[UrdfJoint], bool]) -> dict[str, int]:
        order = [self.root]  # breadth first from the root, then children before parents
        for link in order:
            order += [j.child for j in self.children(link)]
        below = dict.fromkeys(self.links, 0)
        for link in reversed(order):
            below[link] = sum(int(counts(j)) + below[j.child] for j in self.children(link))
        return below


def read_urdf(path: str | Path) -> Urdf:
    """Parse a URDF file (no meshes read, no entity expanded) and check its joints form a tree.

    Parameters
    ----------
    path : str or Path
        The URDF file.

    Returns
    -------
    Urdf
        Its links, joints and SHA-256.

    Raises
    ------
    BadInput
        The file is missing, not XML, declares a DTD or entities, is not a URDF, a joint or link
        is malformed (named), or the joints do not form a tree (the joint or link named).
    """
    path = Path(path)
    if not path.is_file():
        raise BadInput(f"{path}: no such file (expected a URDF robot description)")
    try:
        data = path.read_bytes()
    except OSError as err:
        raise BadInput(f"{path}: cannot read the URDF: {err.strerror}") from None
    root = _parse_xml(data, path)

    def fail(detail: str) -> NoReturn:
        raise BadInput(f"{path}: not a URDF robot description ({detail})")

    if root.tag != "robot":
        fail(f"the root element is <{root.tag}>, expected <robot>")
    links: dict[str, Inertial] = {}
    for element in root.findall("link"):
        name = _attribute(element, "name", fail)
        if name in links:
            raise BadInput(f"{path}: link {name!r} is defined twice")
        links[name] = _inertial(element, f"{path}: link {name!r}")
    if not links:
        fail("no <link> in a <robot> element")
    joints = tuple(_joint(element, path, fail) for element in root.findall("joint"))
    urdf = Urdf(name=_attribute(root, "name", fail), links=links, joints=joints, sha256=hashlib.sha256(data).hexdigest())
    _check_tree(urdf, path)
    return urdf


def _parse_xml(data: bytes, path: Path) -> ET.Element:
    """The XML document's root element; a DTD (DOCTYPE, ENTITY) is refused before any expansion."""
    builder = ET.TreeBuilder()
    parser = expat.ParserCreate()

    def refuse(*_args: object) -> NoReturn:
        raise BadInput(f"{path}: the URDF declares a DOCTYPE or ENTITY (line {parser.CurrentLineNumber}); "
                       "entities are not allowed in a URDF read by mrrtool: remove the declaration")

    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    parser.StartElementHandler = builder.start
    parser.EndElementHandler = builder.end
    try:
        parser.Parse(data, True)
        return builder.close()
    except expat.ExpatError as err:
        raise BadInput(f"{path}: not a URDF robot description (not well-formed XML: {err})") from None
    except AssertionError:  # TreeBuilder.close with no element
        raise BadInput(f"{path}: not a URDF robot description (no XML element)") from None


def _attribute(element: ET.Element, key: str, fail: Callable[[str], NoReturn]) -> str:
    value = element.get(key)
    if value is None:
        fail(f"a <{element.tag}> lacks its required attribute {key!r}")
    return str(value)


def _numbers(element: ET.Element | None, key: str, n: int, default: tuple[float, ...], where: str) -> tuple:
    """The ``n`` finite numbers of attribute ``key`` (the default where absent)."""
    text = None if element is None else element.get(key)
    if element is None or text is None:
        return default
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        values = ()
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise BadInput(f"{where}: <{element.tag}> {key}={text!r}: expected {n} finite number{'s' if n > 1 else ''}")
    return values


def _origin(element: ET.Element | None, where: str) -> np.ndarray:
    """The 4x4 pose of an ``<origin xyz rpy>`` (identity where absent)."""
    origin = None if element is None else element.find("origin")
    return pose(_numbers(origin, "xyz", 3, (0.0, 0.0, 0.0), where), _numbers(origin, "rpy", 3, (0.0, 0.0, 0.0), where))


def _inertial(link: ET.Element, where: str) -> Inertial:
    """A link's ``<inertial>`` in the link frame (zero mass where absent)."""
    element = link.find("inertial")
    if element is None:
        return Inertial()
    (mass,) = _numbers(element.find("mass"), "value", 1, (0.0,), f"{where}: <inertial>")
    if mass < 0:
        raise BadInput(f"{where}: <inertial><mass value={mass!r}>: expected a mass >= 0")
    ixx, ixy, ixz, iyy, iyz, izz = (_numbers(element.find("inertia"), k, 1, (0.0,), f"{where}: <inertial>")[0]
                                    for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    frame = _origin(element, f"{where}: <inertial>")
    at_com = Inertial.from_matrix(mass, (0.0, 0.0, 0.0), [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return at_com.moved(frame)


def _joint(element: ET.Element, path: Path, fail: Callable[[str], NoReturn]) -> UrdfJoint:
    name = _attribute(element, "name", fail)
    kind = _attribute(element, "type", fail)
    where = f"{path}: joint {name!r}"
    if kind not in JOINT_TYPES:
        raise BadInput(f"{where}: type {kind!r}; expected one of {', '.join(JOINT_TYPES)}")
    ends = []
    for role in ("parent", "child"):
        end = element.find(role)
        if end is None or end.get("link") is None:
            raise BadInput(f"{where}: expected <{role} link=\"...\"/>")
        ends.append(end.get("link", ""))
    axis = _numbers(element.find("axis"), "xyz", 3, (1.0, 0.0, 0.0), where)  # the URDF's default axis is x
    norm = math.hypot(*axis)
    if kind in MOVABLE and not norm > 0:
        raise BadInput(f"{where}: <axis xyz=\"0 0 0\">: expected a non-zero axis")
    limit_element = element.find("limit")
    values = [_numbers(limit_element, k, 1, (math.nan,), where)[0] for k in ("lower", "upper", "effort", "velocity")]
    limit = None if limit_element is None else UrdfLimit(*(None if math.isnan(v) else v for v in values))
    mimic = element.find("mimic")
    return UrdfJoint(name=name, type=kind, parent=ends[0], child=ends[1], origin=_origin(element, where),
                     axis=tuple(a / norm for a in axis) if norm > 0 else axis,
                     limit=limit, mimic=None if mimic is None else mimic.get("joint", ""))


def _check_tree(urdf: Urdf, path: Path) -> None:
    """BadInput naming the joint or link that keeps the joints from forming a tree."""
    links = list(urdf.links)
    parent_of: dict[str, UrdfJoint] = {}
    names: set[str] = set()
    for j in urdf.joints:
        if j.name in names:
            raise BadInput(f"{path}: joint {j.name!r} is defined twice")
        names.add(j.name)
        for role, link in (("parent", j.parent), ("child", j.child)):
            if link not in urdf.links:
                raise BadInput(f"{path}: joint {j.name!r}: {role} link {link!r} is not a <link> of the URDF; "
                               f"links are {links}")
        if j.parent == j.child:
            raise BadInput(f"{path}: joint {j.name!r} joins link {j.child!r} to itself; a URDF's joints form a tree")
        if j.child in parent_of:
            raise BadInput(f"{path}: link {j.child!r} has two parents (joints {parent_of[j.child].name!r} and "
                           f"{j.name!r}); a URDF's joints form a tree")
        parent_of[j.child] = j
    rooted: set[str] = set()  # links whose ancestors end at a root
    for start in links:
        walk, link = [start], start
        while link not in rooted and link in parent_of:
            link = parent_of[link].parent
            if link in walk:
                cycle = [repr(parent_of[x].name) for x in walk[walk.index(link):]]
                named = ", ".join(cycle) if len(cycle) <= 6 else f"{', '.join(cycle[:5])}, ... ({len(cycle)} joints)"
                raise BadInput(f"{path}: the joints {named} form a cycle through link {link!r}; a URDF's joints "
                               "form a tree")
            walk.append(link)
        rooted.update(walk)
    roots = [link for link in links if link not in parent_of]
    if len(roots) > 1:
        raise BadInput(f"{path}: links {', '.join(map(repr, roots))} have no parent joint; a URDF has one root "
                       "link (its joints form one tree)")


# --------------------------------------------------------------------------------------
# the chain


def chain_joints(urdf: Urdf, base: str, tip: str, path: str | Path) -> list[UrdfJoint]:
    """The joints from link ``base`` down to link ``tip``, in order.

    Raises
    ------
    BadInput
        A link is not in the URDF, or ``tip`` is not below ``base``.
    """
    links = list(urdf.links)
    missing = [name for name in (base, tip) if name not in urdf.links]
    if missing:
        raise BadInput(f"{path}: arm chain link{'s' if len(missing) > 1 else ''} {', '.join(map(repr, missing))} "
                       f"not in the URDF; links are {links}")
    by_child = {j.child: j for j in urdf.joints}
    chain: list[UrdfJoint] = []
    link = tip
    while link != base:
        if link not in by_child:
            raise BadInput(f"{path}: arm chain: link {tip!r} is not below link {base!r} (from {tip!r} up to the "
                           f"root the links are {[tip, *[j.parent for j in chain]]})")
        chain.append(by_child[link])
        link = by_child[link].parent
    return chain[::-1]


def auto_chain(urdf: Urdf) -> tuple[tuple[str, str] | None, str]:
    """The chain's (BASE, TIP) links when the tree makes them unambiguous, and why (or why not).

    From the root link down the single branch that holds movable joints; where the tree branches
    into several such branches after the first movable joint and they hold at most
    ``GRIPPER_JOINTS`` independent (non-mimic) joints, they are a gripper and the chain stops;
    then down the one fixed joint (to a tool frame) if there is exactly one.
    """
    def moves(j: UrdfJoint) -> bool:
        """Whether joint ``j`` or one below it is movable."""
        return j.type in MOVABLE or urdf.movable_below[j.child] > 0

    root = link = urdf.root
    movable = 0
    while True:
        branches = [j for j in urdf.children(link) if moves(j)]
        if len(branches) != 1:
            break
        movable += branches[0].type in MOVABLE
        link = branches[0].child
    if len(branches) > 1:
        names = ", ".join(j.name for j in branches)
        if not movable:
            return None, f"the tree branches at link {link!r} (joints {names}) before any movable joint"
        if urdf.independent_below[link] > GRIPPER_JOINTS:
            return None, (f"the tree branches at link {link!r} (joints {names}) into more than a gripper's "
                          f"{GRIPPER_JOINTS} independent joints")
    if not movable:
        return None, "the URDF has no movable joint"
    why = f"from the root link {root!r} down the one branch with movable joints"
    while len(fixed := [j for j in urdf.children(link) if not moves(j)]) == 1:
        link = fixed[0].child
    if len(fixed) > 1:
        why += f"; the tip is link {link!r}: the frames fixed to it ({', '.join(j.child for j in fixed)}) are several"
    return (root, link), why


def kinematic_chain(urdf: Urdf, base: str, tip: str, path: str | Path) -> KinematicChain:
    """The serial chain from link ``base`` to link ``tip``, fixed joints folded in.

    Each movable joint's ``origin`` takes the fixed joints before it; ``tip_offset`` the fixed
    joints after the last one. A velocity or effort limit of 0 (a URDF's way of giving none)
    is kept as None. Each chain link's inertial takes, by the parallel-axis theorem, the
    links fixed to it and those moved by joints outside the chain (at their zero position).

    Raises
    ------
    BadInput
        The links are not a chain of the URDF, the chain has no movable joint, or one of its
        joints is planar, floating or mimic, or a revolute or prismatic joint without limits.
    """
    path_joints = chain_joints(urdf, base, tip, path)
    on_chain = {j.name for j in path_joints}
    joints: list[ChainJoint] = []
    pending = np.eye(4)
    for j in path_joints:
        if j.type == "fixed":
            pending = pending @ j.origin
            continue
        if j.type not in MOVABLE or j.mimic is not None:
            kind = "mimic" if j.mimic is not None else j.type
            raise BadInput(f"{path}: arm chain {base} -> {tip}: joint {j.name!r} is {kind}; a chain's joints are "
                           f"independent {', '.join(MOVABLE)} joints")
        limit = j.limit or UrdfLimit(None, None, None, None)
        lower, upper = (None, None) if j.type == "continuous" else (limit.lower, limit.upper)
        if j.type != "continuous" and (lower is None or upper is None or not lower < upper):
            raise BadInput(f"{path}: joint {j.name!r} ({j.type}): expected <limit lower=... upper=...> with "
                           f"lower < upper, found {'no <limit>' if j.limit is None else f'lower={lower}, upper={upper}'}")
        velocity, effort = (v if v is not None and v > 0 else None for v in (limit.velocity, limit.effort))
        joints.append(ChainJoint(name=j.name, kind=j.type, origin=pending @ j.origin, axis=j.axis, lower=lower,
                                 upper=upper, velocity=velocity, effort=effort, child=j.child,
                                 inertial=_carried(urdf, j.child, on_chain)))
        pending = np.eye(4)
    if not joints:
        raise BadInput(f"{path}: arm chain {base} -> {tip} has no movable joint")
    return KinematicChain(base=base, tip=tip, joints=tuple(joints), tip_offset=pending, urdf_sha256=urdf.sha256)


def _carried(urdf: Urdf, link: str, on_chain: set[str]) -> Inertial:
    """The inertial of ``link`` and every link it carries up to the next movable joint of the chain."""
    total, stack = Inertial(), [(link, np.eye(4))]  # (a carried link, its pose in link's frame)
    while stack:
        at, frame = stack.pop()
        total = total + urdf.links[at].moved(frame)
        stack += [(j.child, frame @ j.origin) for j in urdf.children(at) if not (j.name in on_chain and j.type != "fixed")]
    return total


# --------------------------------------------------------------------------------------
# the robot file


def urdf_to_robot_toml(path: str | Path, arm_chain: tuple[str, str] | None = None) -> str:
    """A commented robot TOML (``robot.robot_to_toml`` with a header) made from a URDF file.

    Parameters
    ----------
    path : str or Path
        The URDF file.
    arm_chain : (BASE, TIP), optional
        Link names: the arm runs from BASE to TIP (see the module docstring); None to choose
        the chain from the tree where it is unambiguous.

    Returns
    -------
    str
        The robot file; it parses (``robot.parse_robot``), with the placeholder keys unfilled.

    Raises
    ------
    BadInput
        The file is missing or not a URDF, a joint is malformed (named), the joints do not form a
        tree, the chain's links are not in the URDF (named, with the links present) or TIP is not
        below BASE.
    """
    urdf = read_urdf(path)
    name = Path(path).name
    ends, why = (arm_chain, "the arm chain given") if arm_chain else auto_chain(urdf)
    chain = kinematic_chain(urdf, *ends, path) if ends else None
    chain_names = chain.joint_names if chain else ()
    movable = {j.name: j for j in urdf.joints if j.type in ROTARY and j.mimic is None}
    ordered = [movable[n] for n in chain_names if n in movable]
    ordered += [j for n, j in movable.items() if n not in chain_names]
    if not ordered:
        raise BadInput(f"{path}: the URDF has no revolute or continuous joint (types found: "
                       f"{sorted({j.type for j in urdf.joints}) or 'none'})")
    if len(ordered) > MAX_JOINTS:
        raise BadInput(f"{path}: the URDF has {len(ordered)} revolute and continuous joints; a robot file holds at "
                       f"most {MAX_JOINTS}")
    model_joints = tuple(_robot_joint(j, path) for j in ordered)
    notes = [f"made from the URDF {name} (robot {urdf.name!r}): joint names, position_limits, "
             "velocity_limit and effort_limit are the URDF's."]
    arm = Arm()
    unstated: tuple[str, ...] = ("arm.link_lengths", "arm.mount")
    if arm_chain:
        door_arm, arm_note = _door_arm(chain_joints(urdf, *arm_chain, path), arm_chain)
        if door_arm is not None:  # else [arm] stays unstated: the thesis's lengths are not this arm's
            arm, unstated = door_arm, ()
        notes.append(arm_note)
    else:
        notes.append("[arm] is not stated (the door analyses of the thesis's arm refuse it): give the arm chain "
                     "(BASE and TIP links) for the door arm's link lengths, or write them in.")
    if chain is not None:
        count = f"{chain.n_joints} joint{'s' if chain.n_joints > 1 else ''}"
        notes.append(f"[chain] {chain.base} -> {chain.tip} ({count}: {', '.join(chain_names)}): "
                     f"{why}; origins, axes, limits and inertials are the URDF's, fixed joints folded in.")
        notes += [f"left out of [chain]: joint {j.name!r} ({j.type}{', mimic' if j.mimic is not None else ''}): "
                  f"{'a gripper or tool joint' if _below(urdf, j, chain.joints[-1].child) else 'off the chain'}."
                  for j in urdf.joints if j.type != "fixed" and j.name not in chain_names]
    else:
        notes.append(f"no [chain]: {why}; give the arm chain (BASE and TIP links) for the arm's kinematics.")
    notes += [f"joint {j.name!r} ({j.type}): {note}" for j in ordered if (note := _limit_note(j))]
    left_out = [f"{j.name} ({j.type}{', mimic' if j.mimic is not None else ''})"
                for j in urdf.joints if j.type not in ("fixed", *ROTARY) or (j.type in ROTARY and j.mimic is not None)]
    if left_out:
        notes.append(f"left out (a robot-file joint is an actuated rotary drive): {', '.join(left_out)}.")
    notes.append(f"keys set to \"{PLACEHOLDER}\" are not in a URDF ({', '.join(PLACEHOLDER_KEYS)}): fill them in "
                 "before friction identification, fault detection, controller replay or simulation.")
    notes.append("origin, axis, [joints.link], [base] and [sensors] are mrrtool's defaults, not the URDF's.")
    model = RobotModel(name=_name(urdf.name, Path(path)), joints=model_joints,
                       description=f"made from the URDF {name}", arm=arm, unstated=unstated, chain=chain)
    text = "\n".join(f"# {note}" for note in notes) + "\n" + robot_to_toml(model)
    parse_robot(text, source=f"{path} (as a robot file)")  # what is written loads
    return text


def _below(urdf: Urdf, joint: UrdfJoint, link: str) -> bool:
    """Whether ``joint`` hangs below ``link`` (a gripper's or tool's joint) rather than off the chain."""
    by_child = {j.child: j for j in urdf.joints}
    at = joint.parent
    while at != link and at in by_child:
        at = by_child[at].parent
    return at == link


def _door_arm(chain: list[UrdfJoint], arm_chain: tuple[str, str]) -> tuple[Arm | None, str]:
    """The door arm's link lengths and mount from the chain at q = 0 (None where Eq. (4.3)-(4.5)
    do not fit the chain), and a note on where they came from (or why not)."""
    base, tip = arm_chain
    at, origins = np.eye(4), []
    for j in chain:
        at = at @ j.origin
        if j.type in ROTARY:
            origins.append(at[:3, 3].copy())
    rotary = len(origins)
    prismatic = [j.name for j in chain if j.type not in ("fixed", *ROTARY)]
    why = None
    if prismatic:
        why = f"the chain {base} -> {tip} has non-rotary joints ({', '.join(prismatic)})"
    elif rotary != 5:
        why = f"the chain {base} -> {tip} has {rotary} rotary joints; the door arm of Eq. (4.3)-(4.5) has 5"
    elif np.linalg.norm(origins[4] - origins[3]) > COINCIDENT_M:
        why = (f"J4 and J5 of the chain {base} -> {tip} are {np.linalg.norm(origins[4] - origins[3]):.4g} m apart; "
               "Eq. (4.3)-(4.5) have them at one point")
    if why is None:
        o1, o2, o3, o4, o5 = origins
        # rounded to the nanometre: the URDF gives decimals, the products of its poses add float noise
        lengths = tuple(round(float(np.linalg.norm(b - a)), 9) for a, b in ((o1, o2), (o2, o3), (o3, o4), (o5, at[:3, 3])))
        if min(lengths) > 0:
            mount = tuple(round(float(v), 9) for v in o1)
            return (Arm(link_lengths=lengths, mount=mount),  # type: ignore[arg-type]
                    f"[arm] link_lengths and mount from the chain {base} -> {tip} at q = 0: distances between "
                    "consecutive joint origins (l4: J5 to the tip), J1's origin in the base link's frame. "
                    "Eq. (4.3)-(4.5) also fix each joint's axis and sense: check the URDF's agree.")
        why = f"a link of the chain {base} -> {tip} has zero length"
    return None, f"[arm] is not stated (the door analyses of the thesis's arm refuse it): {why}."


def _limit_note(j: UrdfJoint) -> str | None:
    """What the URDF does not say about a joint's limits (the file then holds a default)."""
    if j.type == "continuous":
        return "continuous, position_limits are one turn [-pi, pi]" + (
            "" if j.limit is not None and (j.limit.velocity or 0) > 0 else "; no velocity limit, velocity_limit is 3.0")
    if j.limit is None or (j.limit.velocity or 0) <= 0:
        return "no velocity limit in the URDF, velocity_limit is 3.0"
    return None


def _robot_joint(j: UrdfJoint, path: str | Path) -> Joint:
    """A robot-file joint: the URDF's limits, placeholders for the drive values."""
    limit = j.limit
    lower, upper = (-math.pi, math.pi) if j.type == "continuous" else (None, None) if limit is None else (
        limit.lower, limit.upper)
    if lower is None or upper is None or not lower < upper:
        found = "no <limit>" if limit is None else f"lower={lower}, upper={upper}"
        raise BadInput(f"{path}: joint {j.name!r} (revolute): expected <limit lower=... upper=...> with "
                       f"lower < upper, found {found}")
    velocity = (limit.velocity or 0.0) if limit is not None else 0.0
    effort = (limit.effort or 0.0) if limit is not None else 0.0
    nan = float("nan")
    return Joint(name=j.name, gear_ratio=nan, rotor_inertia=nan, torque_limit=nan,
                 position_limits=(lower, upper), friction=Friction(nan, nan, nan, nan),
                 velocity_limit=velocity if velocity > 0 else 3.0, effort_limit=effort if effort > 0 else None,
                 placeholders=PLACEHOLDER_KEYS)


def _name(name: str | None, path: Path) -> str:
    """The robot's name, else the file's stem."""
    return name.strip() if name and name.strip() else path.stem

