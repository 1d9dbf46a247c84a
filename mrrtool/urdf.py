"""Robot files from URDF robot descriptions.

A URDF (parsed with ``yourdfpy``) gives each joint's name, type, limits and place in the
kinematic tree. ``urdf_to_robot_toml`` turns its rotary (revolute and continuous) joints into a
robot file:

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

Prismatic, planar and floating joints and mimic joints are left out (a joint module of a robot
file is a rotary drive) and named in the file's header.
"""

from __future__ import annotations

import contextlib
import logging
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .errors import BadInput
from .robot import (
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


def urdf_to_robot_toml(path: str | Path, arm_chain: tuple[str, str] | None = None) -> str:
    """A commented robot TOML (``robot.robot_to_toml`` with a header) made from a URDF file.

    Parameters
    ----------
    path : str or Path
        The URDF file.
    arm_chain : (BASE, TIP), optional
        Link names: the door arm runs from BASE to TIP (see the module docstring).

    Returns
    -------
    str
        The robot file; it parses (``robot.parse_robot``), with the placeholder keys unfilled.

    Raises
    ------
    BadInput
        The file is missing or not a URDF, a joint is malformed (named), the chain's links are
        not in the URDF (named, with the links present) or TIP is not below BASE.
    """
    robot = _load(Path(path))
    links = [link.name for link in robot.links]
    joints = list(robot.joints)
    _check_tree(joints, links, path)
    chain = _chain(joints, links, arm_chain, path) if arm_chain else []
    chain_names = [j.name for j in chain if j.type in ROTARY]
    movable = [j for j in joints if j.type in ROTARY and j.mimic is None]
    ordered = [j for name in chain_names for j in movable if j.name == name]
    ordered += [j for j in movable if j.name not in chain_names]
    if not ordered:
        raise BadInput(f"{path}: the URDF has no revolute or continuous joint (types found: "
                       f"{sorted({j.type for j in joints}) or 'none'})")
    model_joints = tuple(_joint(j, path) for j in ordered)
    notes = [f"made from the URDF {Path(path).name} (robot {robot.name!r}): joint names, position_limits, "
             "velocity_limit and effort_limit are the URDF's."]
    arm = Arm()
    unstated: tuple[str, ...] = ("arm.link_lengths", "arm.mount")
    if arm_chain:
        arm, arm_note = _door_arm(chain, arm_chain)
        unstated = ()
        notes.append(arm_note)
    else:
        notes.append("[arm] is not stated (the door analyses refuse this robot until it is): give the arm chain "
                     "(BASE and TIP links) for the door arm's link lengths, or write them in.")
    notes += [f"joint {j.name!r} ({j.type}): {note}" for j in ordered if (note := _limit_note(j))]
    left_out = [f"{j.name} ({j.type}{', mimic' if j.mimic is not None else ''})"
                for j in joints if j.type not in ("fixed", *ROTARY) or (j.type in ROTARY and j.mimic is not None)]
    if left_out:
        notes.append(f"left out (a robot-file joint is an actuated rotary drive): {', '.join(left_out)}.")
    notes.append(f"keys set to \"{PLACEHOLDER}\" are not in a URDF ({', '.join(PLACEHOLDER_KEYS)}): fill them in "
                 "before friction identification, fault detection, controller replay or simulation.")
    notes.append("origin, axis, [joints.link], [base] and [sensors] are mrrtool's defaults, not the URDF's.")
    model = RobotModel(name=_name(robot.name, Path(path)), joints=model_joints,
                       description=f"made from the URDF {Path(path).name}", arm=arm, unstated=unstated)
    text = "\n".join(f"# {note}" for note in notes) + "\n" + robot_to_toml(model)
    parse_robot(text, source=f"{path} (as a robot file)")  # what is written loads
    return text


@contextlib.contextmanager
def _parser_messages() -> Iterator[list[str]]:
    """The error messages ``yourdfpy`` logs while it parses (kept off stderr)."""
    messages: list[str] = []

    class Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            messages.append(record.getMessage())

    logger = logging.getLogger("yourdfpy")
    handler, propagate = Collect(logging.ERROR), logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield messages
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate


def _load(path: Path) -> Any:
    """The parsed ``yourdfpy`` robot (no meshes loaded, no scene built)."""
    if not path.is_file():
        raise BadInput(f"{path}: no such file (expected a URDF robot description)")
    import yourdfpy

    with _parser_messages() as messages:
        try:
            urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                      build_collision_scene_graph=False, load_collision_meshes=False)
        except Exception as err:  # the parser raises KeyError, TypeError, ValueError, lxml errors, ...
            detail = (messages[0] if messages else f"an element lacks its required attribute {err}"
                      if isinstance(err, KeyError) else f"{type(err).__name__}: {err}")
            raise BadInput(f"{path}: not a URDF robot description ({detail})") from None
    if not urdf.robot.links:
        raise BadInput(f"{path}: not a URDF robot description (no <link> in a <robot> element)")
    return urdf.robot


def _check_tree(joints: list, links: list[str], path: str | Path) -> None:
    """BadInput naming the first joint of an unknown type or whose parent/child is not a link."""
    for j in joints:
        if j.type not in JOINT_TYPES:
            raise BadInput(f"{path}: joint {j.name!r}: type {j.type!r}; expected one of {', '.join(JOINT_TYPES)}")
        for role, link in (("parent", j.parent), ("child", j.child)):
            if link not in links:
                raise BadInput(f"{path}: joint {j.name!r}: {role} link {link!r} is not a <link> of the URDF; "
                               f"links are {links}")
        if j.origin is not None and not (np.shape(j.origin) == (4, 4) and np.isfinite(j.origin).all()):
            raise BadInput(f"{path}: joint {j.name!r}: <origin> is not a finite xyz/rpy pose")


def _chain(joints: list, links: list[str], arm_chain: tuple[str, str], path: str | Path) -> list:
    """The joints from link BASE down to link TIP, in order."""
    base, tip = arm_chain
    missing = [name for name in (base, tip) if name not in links]
    if missing:
        raise BadInput(f"{path}: arm chain link{'s' if len(missing) > 1 else ''} {', '.join(map(repr, missing))} "
                       f"not in the URDF; links are {links}")
    by_child = {j.child: j for j in joints}
    chain: list[Any] = []
    link = tip
    while link != base:
        if link not in by_child:
            raise BadInput(f"{path}: arm chain: link {tip!r} is not below link {base!r} (from {tip!r} up to the "
                           f"root the links are {[tip, *[j.parent for j in chain]]})")
        chain.append(by_child[link])
        link = by_child[link].parent
        if len(chain) > len(joints):
            raise BadInput(f"{path}: the joints form a loop through link {link!r}; a URDF is a tree")
    return chain[::-1]


def _door_arm(chain: list, arm_chain: tuple[str, str]) -> tuple[Arm, str]:
    """The door arm's link lengths and mount from the chain at q = 0, and a note on where they
    came from (or why the defaults stay)."""
    base, tip = arm_chain
    pose, origins = np.eye(4), []
    for j in chain:
        pose = pose @ (np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float))
        if j.type in ROTARY:
            origins.append(pose[:3, 3].copy())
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
        lengths = tuple(round(float(np.linalg.norm(b - a)), 9) for a, b in ((o1, o2), (o2, o3), (o3, o4), (o5, pose[:3, 3])))
        if min(lengths) > 0:
            mount = tuple(round(float(v), 9) for v in o1)
            return (Arm(link_lengths=lengths, mount=mount),  # type: ignore[arg-type]
                    f"[arm] link_lengths and mount from the chain {base} -> {tip} at q = 0: distances between "
                    "consecutive joint origins (l4: J5 to the tip), J1's origin in the base link's frame. "
                    "Eq. (4.3)-(4.5) also fix each joint's axis and sense: check the URDF's agree.")
        why = f"a link of the chain {base} -> {tip} has zero length"
    return Arm(), f"[arm] is mrrtool's default: {why}."


def _limit_note(j: Any) -> str | None:
    """What the URDF does not say about a joint's limits (the file then holds a default)."""
    if j.type == "continuous":
        return "continuous, position_limits are one turn [-pi, pi]" + (
            "" if j.limit is not None and (j.limit.velocity or 0) > 0 else "; no velocity limit, velocity_limit is 3.0")
    if j.limit is None or (j.limit.velocity or 0) <= 0:
        return "no velocity limit in the URDF, velocity_limit is 3.0"
    return None


def _joint(j: Any, path: str | Path) -> Joint:
    """A robot-file joint: the URDF's limits, placeholders for the drive values."""
    limit = j.limit
    if j.type == "continuous":
        lower, upper = -math.pi, math.pi
    elif limit is None or limit.lower is None or limit.upper is None or not limit.lower < limit.upper:
        found = "no <limit>" if limit is None else f"lower={limit.lower}, upper={limit.upper}"
        raise BadInput(f"{path}: joint {j.name!r} (revolute): expected <limit lower=... upper=...> with "
                       f"lower < upper, found {found}")
    else:
        lower, upper = float(limit.lower), float(limit.upper)
    velocity = float(limit.velocity) if limit is not None and (limit.velocity or 0) > 0 else 3.0
    effort = float(limit.effort) if limit is not None and (limit.effort or 0) > 0 else None
    nan = float("nan")
    return Joint(name=j.name, gear_ratio=nan, rotor_inertia=nan, torque_limit=nan,
                 position_limits=(lower, upper), friction=Friction(nan, nan, nan, nan),
                 velocity_limit=velocity, effort_limit=effort, placeholders=PLACEHOLDER_KEYS)


def _name(name: str | None, path: Path) -> str:
    """The robot's name, else the file's stem."""
    return name.strip() if name and name.strip() else path.stem
