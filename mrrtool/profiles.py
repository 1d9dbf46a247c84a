"""Robot-stack profiles: where a software stack publishes each signal, and on which side of the
gear (and in which unit) its torques are.

A profile is a TOML file (docs/cli.md, "Profiles")::

    name = "franka"
    description = "..."
    required = ["q"]                       # signals the log must carry under this profile
    joints = ["panda_joint1", "panda_joint2"]   # names of JointState values that come without names
    types = ["franka_msgs/msg/FrankaState"]    # message types only this stack publishes (inspect suggests it)
    [topics]                               # signal = "TOPIC[:FIELD]" or a list of alternatives
    q = ["/franka_state_controller/franka_states:q", "/joint_states:position"]
    [torques.tau_cmd]
    side = "link"                          # "link" or "motor"
    unit = "N.m"

Alternatives are tried in order and the first topic the log holds is used; ``*`` and ``?`` in
a topic match any characters (``/*/commands``), and a pattern that matches several topics is
ambiguous. One mechanism serves built-ins and user files: the built-ins are TOML files in
``mrrtool/profiles/`` (``BUILTIN_PROFILES``) read by the same validator.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .errors import BadInput, InvalidParameter
from .log import TOPIC_SIGNALS

BUILTIN_PROFILES = ("mrrtool", "ros2_control", "franka")
TORQUE_SIGNALS = ("tau_cmd", "tau_s")
#: the side of the gear each torque signal of a JointLog is on (log.py)
LOG_SIDE = {"tau_cmd": "motor", "tau_s": "link"}
SIDES = ("link", "motor")
#: torque units a profile may name, with their factor to N·m
UNITS = {"N.m": 1.0, "Nm": 1.0, "mN.m": 1e-3, "mNm": 1e-3}


@dataclass(frozen=True)
class TorqueSide:
    """Which side of the gear a stack's torque is on, and its unit."""

    side: str = "link"
    unit: str = "N.m"

    @property
    def to_newton_metre(self) -> float:
        return UNITS[self.unit]


@dataclass(frozen=True)
class Profile:
    """A parsed profile: per signal the topic alternatives in order, and the torque sides."""

    name: str
    description: str = ""
    topics: dict[str, tuple[str, ...]] = field(default_factory=dict)
    required: tuple[str, ...] = ()
    torques: dict[str, TorqueSide] = field(default_factory=dict)
    source: str = ""
    joints: tuple[str, ...] = ()  # the joint names of JointState messages that carry none, in order
    types: tuple[str, ...] = ()  # message types (pkg/msg/Name) that only this stack publishes

    @property
    def origin(self) -> str:
        """How ``inspect`` names a signal this profile placed."""
        return f"profile {self.name}"

    def conversions(self) -> dict[str, TorqueSide]:
        """The torque signals whose side or unit differs from the JointLog convention."""
        return {s: t for s, t in self.torques.items() if t.side != LOG_SIDE[s] or t.to_newton_metre != 1.0}


def builtin_text(name: str) -> str:
    """The TOML text of a built-in profile."""
    return resources.files("mrrtool").joinpath("profiles", f"{name}.toml").read_text()


def load_profile(spec: str | Path) -> Profile:
    """A built-in profile by name, or a profile TOML file by path.

    ``InvalidParameter("profile", ...)`` for a name that is neither; ``BadInput`` for a file
    that is not a valid profile.
    """
    text_spec = str(spec)
    if text_spec in BUILTIN_PROFILES:
        return parse_profile(builtin_text(text_spec), f"profile {text_spec}")
    path = Path(text_spec)
    if not path.is_file():
        raise InvalidParameter("profile", f"{text_spec!r} is neither a built-in profile "
                                          f"({', '.join(BUILTIN_PROFILES)}) nor a profile TOML file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise BadInput(f"{path}: cannot read profile: {err}") from None
    return parse_profile(text, str(path))


def parse_profile(text: str, source: str = "<profile>") -> Profile:
    """Validate a profile TOML document (one-line ``BadInput`` naming the key)."""
    try:
        doc = tomllib.loads(text)
    except (ValueError, RecursionError) as err:
        raise BadInput(f"{source}: not valid TOML: {err}") from None
    unknown = sorted(set(doc) - {"name", "description", "required", "topics", "torques", "joints", "types"})
    if unknown:
        raise BadInput(f"{source}: unknown key(s) {unknown}; expected name, description, required, topics, torques, "
                       "joints, types")
    name = doc.get("name")
    if not isinstance(name, str) or not name:
        raise BadInput(f"{source}: name must be a non-empty string, got {name!r}")
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise BadInput(f"{source}: description must be a string, got {description!r}")
    topics = _topics(doc.get("topics", {}), source)
    required = doc.get("required", [])
    if not isinstance(required, list) or any(r not in topics for r in required):
        raise BadInput(f"{source}: required must list signals of [topics] ({', '.join(topics) or 'none'}), "
                       f"got {required!r}")
    return Profile(name, description, topics, tuple(required), _torques(doc.get("torques", {}), source), source,
                   _names(doc, "joints", source), _names(doc, "types", source))


def _names(doc: dict, key: str, source: str) -> tuple[str, ...]:
    """``joints`` (unique joint names) or ``types`` (message types): a list of non-empty strings."""
    value = doc.get(key, [])
    if (not isinstance(value, list) or any(not isinstance(v, str) or not v.strip() for v in value)
            or len(set(value)) != len(value)):
        raise BadInput(f"{source}: {key} must be a list of distinct non-empty strings, got {value!r}")
    if key == "types":
        bad = [v for v in value if len(v.split("/")) not in (2, 3)]
        if bad:
            raise BadInput(f"{source}: types: {bad[0]!r} is not a message type (pkg/msg/Name or pkg/Name)")
    return tuple(value)


def _topics(table: object, source: str) -> dict[str, tuple[str, ...]]:
    if not isinstance(table, dict):
        raise BadInput(f"{source}: [topics] must be a table, got {table!r}")
    out = {}
    for signal, value in table.items():
        if signal not in TOPIC_SIGNALS:
            raise BadInput(f"{source}: [topics]: key {signal!r} is not a signal; expected one of {', '.join(TOPIC_SIGNALS)}")
        alternatives = [value] if isinstance(value, str) else value
        if (not isinstance(alternatives, list) or not alternatives
                or any(not isinstance(a, str) or not a.partition(":")[0] for a in alternatives)):
            raise BadInput(f"{source}: topics.{signal} must be \"TOPIC[:FIELD]\" or a non-empty list of them, got {value!r}")
        out[signal] = tuple(alternatives)
    return out


def _torques(table: object, source: str) -> dict[str, TorqueSide]:
    if not isinstance(table, dict):
        raise BadInput(f"{source}: [torques] must be a table, got {table!r}")
    out = {}
    for signal, spec in table.items():
        where = f"{source}: torques.{signal}"
        if signal not in TORQUE_SIGNALS:
            raise BadInput(f"{where}: not a torque signal; expected one of {', '.join(TORQUE_SIGNALS)}")
        if not isinstance(spec, dict) or set(spec) - {"side", "unit"}:
            raise BadInput(f"{where}: expected a table with side and unit, got {spec!r}")
        side, unit = spec.get("side", LOG_SIDE[signal]), spec.get("unit", "N.m")
        if side not in SIDES:
            raise BadInput(f"{where}.side: expected one of {', '.join(SIDES)}, got {side!r}")
        if unit not in UNITS:
            raise BadInput(f"{where}.unit: expected one of {', '.join(UNITS)}, got {unit!r}")
        out[signal] = TorqueSide(side, unit)
    return out
