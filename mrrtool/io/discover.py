"""Which topic feeds each signal once a file's topics and types are known (docs/design.md,
"Signal discovery and profiles").

For each signal, in order: a mapping the user or the robot file gave is used as given; else the
profile's alternatives (the first the file holds; ``*``/``?`` patterns match topics of a type
that carries the signal); else the default topic when the file holds it; else the topics whose
message type carries the signal (``signals.CARRIERS``): one is used and said so, several are
refused with ``AmbiguousTopic`` — or, with ``describe`` (``inspect``), listed in
``Resolution.ambiguous`` and not read. ``candidates`` is the one place that lists them per signal
(``base_candidates`` for the base).

A JointState topic carries ``q``, ``dq``, ``tau_s`` only if its messages hold that field
(``carried``: the fields of a topic's first messages, when the reader can tell): a default
``/joint_states`` with positions only leaves ``dq`` to another JointState topic that has
velocities (``/joint_velocities``), and the two streams are joined by joint name.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Callable
from dataclasses import dataclass, field

from ..profiles import Profile
from .errors import AmbiguousTopic, ProfileTopicMissing, present
from .signals import CARRIERS, JOINT_STATE, MULTI_ARRAY
from .topics import DEFAULT, DEFAULT_TOPICS, FOUND, Source, parse_source

JOINT_STATE_SIBLINGS = ("dq", "tau_s")  # read from the topic q was found on when it is a candidate
#: the JointState fields a topic's first messages carry (None: cannot tell), from the reader
Carried = Callable[[str], frozenset[str] | None]


@dataclass(frozen=True)
class Choice:
    """One candidate topic of a signal left unread because it has others (``describe``)."""

    signal: str
    topic: str
    type: str
    field: str
    why: str  # "found by type", or "profile NAME SIGNAL=PATTERN" for a pattern matching several

    @property
    def mapping(self) -> str:
        """The ``topics=`` entry that picks this candidate: ``SIGNAL=TOPIC:FIELD``."""
        return f"{self.signal}={self.topic}:{self.field}"

    def to_dict(self) -> dict:
        return {"signal": self.signal, "topic": self.topic, "type": self.type, "field": self.field, "why": self.why}


@dataclass
class Resolution:
    """The mapping to read, one line per signal group found by type, candidates left unused, and
    (``describe``) the signals left unread because several topics carry them."""

    mapping: dict[str, Source]
    notes: list[str] = field(default_factory=list)
    unusable: list[str] = field(default_factory=list)
    ambiguous: list[Choice] = field(default_factory=list)


def topic_in(name: str, types: dict[str, str]) -> str | None:
    """The file's name of topic ``name``, with or without its leading ``/`` (None if absent)."""
    if name in types:
        return name
    alt = name[1:] if name.startswith("/") else "/" + name
    return alt if alt in types else None


def base_candidates(types: dict[str, str]) -> list[str]:
    """Topics whose type carries the base pose (Odometry, Pose(WithCovariance)Stamped,
    TransformStamped). When there is none, the reader tries a ``/tf`` chain (``tf_read.base_from_tf``)."""
    return sorted(t for t, k in types.items() if "base" in CARRIERS.get(k, ()))


def candidates(signal: str, types: dict[str, str], carried: Carried | None = None) -> list[str]:
    """The topics whose message type carries ``signal``, sorted.

    A ``Float64MultiArray`` is a reference (``q_des``) when its topic name says ``position``, a
    torque command (``tau_cmd``) unless it says ``position`` or ``velocity`` (a velocity command
    is no signal of a JointLog). Of several JointState topics, those whose messages ``carried``
    says lack the signal's field (``velocity`` for ``dq``) are left out (a single one is not
    peeked at: the read says what it lacks).
    """
    if signal == "base":
        return base_candidates(types)
    found = []
    for topic, msgtype in types.items():
        if signal not in CARRIERS.get(msgtype, ()):
            continue
        if msgtype == MULTI_ARRAY:
            name = topic.lower()
            kind = "q_des" if "position" in name else None if "velocity" in name else "tau_cmd"
            if kind != signal:
                continue
        found.append(topic)
    joint_states = [t for t in found if types[t] == JOINT_STATE]
    if len(joint_states) > 1:
        fld = DEFAULT_TOPICS[signal].field
        found = [t for t in found if not _lacks(t, fld, types, carried)]
    return sorted(found)


def _other_joint_states(topic: str, types: dict[str, str]) -> bool:
    """Whether ``topic`` is a JointState and the file holds other JointState topics."""
    return types.get(topic) == JOINT_STATE and any(k == JOINT_STATE and t != topic for t, k in types.items())


def _lacks(topic: str, fld: str, types: dict[str, str], carried: Carried | None) -> bool:
    """Whether JointState ``topic``'s messages are known to carry no ``fld`` values."""
    if carried is None or types.get(topic) != JOINT_STATE:
        return False
    fields = carried(topic)
    return fields is not None and fld not in fields


def resolve(mapping: dict[str, Source], types: dict[str, str], source: str, profile: Profile | None = None,
            has_robot: bool = False, *, describe: bool = False, carried: Carried | None = None) -> Resolution:
    """The mapping for a file whose topics have ``types`` ({topic: message type}).

    ``source`` names the file in messages; without ``has_robot`` a Float64MultiArray found by
    type is not used (it needs the robot's joint order) and is listed in ``unusable``.
    ``carried(topic)``: the fields a JointState topic's messages hold (None: unknown), so that
    a default topic without the signal's field is passed over for one that has it.

    Raises ``AmbiguousTopic`` (several candidates) and ``ProfileTopicMissing`` (a signal the
    profile requires, none of whose topics the file holds). With ``describe`` neither is raised:
    the candidates are listed in ``Resolution.ambiguous`` (their signal is not read) and the
    missing profile topic in ``unusable``.
    """
    out: dict[str, Source] = {}
    res = Resolution(out)
    ambiguous: dict[tuple[str, ...], list[str]] = {}
    found_by: dict[str, list[str]] = {}
    why: dict[str, str] = {}
    for signal, src in mapping.items():
        if src.origin != DEFAULT:
            out[signal] = src
            continue
        if profile is not None and signal in profile.topics:
            chosen = _profile_choice(signal, profile, types, source, res.ambiguous if describe else None)
            if chosen is _UNREAD:
                continue
            if chosen is not None:
                out[signal] = chosen
                continue
            if signal in profile.required:
                detail = (f"profile {profile.name} needs {signal} from {' or '.join(profile.topics[signal])}; "
                          f"none is in the file (decodable topics: {present(types)})")
                if not describe:
                    raise ProfileTopicMissing(f"{source}: {detail}", signals=(signal,))
                res.unusable.append(f"{signal}: {detail}")
        out[signal] = src
        default = topic_in(src.topic, types)
        if default is not None and not (_other_joint_states(default, types) and _lacks(default, src.field, types, carried)):
            continue  # the default topic (a JointState lacking the field goes to another that has it)
        found = [t for t in candidates(signal, types, carried) if t != default]
        if not has_robot and any(types[t] == MULTI_ARRAY for t in found):
            res.unusable += [f"{signal}: {t} ({MULTI_ARRAY}) carries it but has no joint names; "
                             "read with a robot model for their order" for t in found if types[t] == MULTI_ARRAY]
            found = [t for t in found if types[t] != MULTI_ARRAY]
        q_topic = out["q"].topic if "q" in out else None
        if len(found) > 1 and signal in JOINT_STATE_SIBLINGS and q_topic in found:
            found = [q_topic]
        if len(found) == 1:
            out[signal] = Source(found[0], src.field, FOUND)
            found_by.setdefault(found[0], []).append(signal)
            why[signal] = (f"{src.topic} is not in the file" if default is None
                           else f"{default} carries no {src.field} values")
        elif found:
            ambiguous.setdefault(tuple(found), []).append(signal)
    if ambiguous and not describe:
        raise AmbiguousTopic(source, [(tuple(sigs), [(t, types[t]) for t in cands]) for cands, sigs in ambiguous.items()])
    for cands, sigs in ambiguous.items():
        res.ambiguous += [Choice(s, t, types[t], mapping[s].field, FOUND) for s in sigs for t in cands]
    for topic, signals in found_by.items():
        reasons = ", ".join(dict.fromkeys(why[s] for s in signals))
        res.notes.append(f"{', '.join(signals)}: read from {topic} ({types[topic]}), found by type; {reasons}")
    return res


_UNREAD = Source("", "")  # a profile's pattern matched several topics (``describe``): the signal is not read


def _profile_choice(signal: str, profile: Profile, types: dict[str, str], source: str,
                    ambiguous: list[Choice] | None = None) -> Source | None:
    """The first of the profile's alternatives for ``signal`` that the file holds; a pattern
    matching several topics raises ``AmbiguousTopic``, or with ``ambiguous`` (a list) adds them
    to it and returns ``_UNREAD``."""
    for spec in profile.topics[signal]:
        src = parse_source(signal, spec, profile.origin)
        if any(c in src.topic for c in "*?["):
            matches = sorted(t for t in types if fnmatch.fnmatchcase(t, src.topic)
                             and signal in CARRIERS.get(types[t], ()))
            if len(matches) > 1:
                if ambiguous is None:
                    raise AmbiguousTopic(f"{source}: profile {profile.name} {signal}={spec}",
                                         [((signal,), [(t, types[t]) for t in matches])])
                ambiguous += [Choice(signal, t, types[t], src.field, f"{profile.origin} {signal}={spec}")
                              for t in matches]
                return _UNREAD
            if matches:
                return Source(matches[0], src.field, src.origin)
        elif (name := topic_in(src.topic, types)) is not None:
            return Source(name, src.field, src.origin)
    return None


def provenance(mapping: dict[str, Source], used: dict[str, str], resolution: Resolution) -> dict:
    """The reader's ``meta`` entries on where the signals came from: ``signal_origins``
    ({signal: origin} of the signals read) and ``discovery`` (the found-by-type lines)."""
    out: dict[str, object] = {"signal_origins": {s: mapping[s].origin for s in used},
                              "discovery": list(resolution.notes)}
    if resolution.ambiguous:
        out["ambiguous"] = [c.to_dict() for c in resolution.ambiguous]
    return out
