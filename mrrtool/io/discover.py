"""Which topic feeds each signal once a file's topics and types are known (docs/design.md,
"Signal discovery and profiles").

For each signal, in order: a mapping the user or the robot file gave is used as given; else the
profile's alternatives (the first the file holds; ``*``/``?`` patterns match topics of a type
that carries the signal); else the default topic when the file holds it; else the topics whose
message type carries the signal (``signals.CARRIERS``): one is used and said so, several are
refused with ``AmbiguousTopic``. ``candidates`` is the one place that lists them per signal
(``base_candidates`` for the base).
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field

from ..profiles import Profile
from .errors import AmbiguousTopic, ProfileTopicMissing, present
from .signals import CARRIERS, MULTI_ARRAY
from .topics import DEFAULT, FOUND, Source, parse_source

JOINT_STATE_SIBLINGS = ("dq", "tau_s")  # read from the topic q was found on when it is a candidate


@dataclass
class Resolution:
    """The mapping to read, one line per signal group found by type, and candidates left unused."""

    mapping: dict[str, Source]
    notes: list[str] = field(default_factory=list)
    unusable: list[str] = field(default_factory=list)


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


def candidates(signal: str, types: dict[str, str]) -> list[str]:
    """The topics whose message type carries ``signal``, sorted.

    A ``Float64MultiArray`` is a reference (``q_des``) when its topic name says ``position``, a
    torque command (``tau_cmd``) unless it says ``position`` or ``velocity`` (a velocity command
    is no signal of a JointLog).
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
    return sorted(found)


def resolve(mapping: dict[str, Source], types: dict[str, str], source: str, profile: Profile | None = None,
            has_robot: bool = False) -> Resolution:
    """The mapping for a file whose topics have ``types`` ({topic: message type}).

    ``source`` names the file in messages; without ``has_robot`` a Float64MultiArray found by
    type is not used (it needs the robot's joint order) and is listed in ``unusable``.

    Raises ``AmbiguousTopic`` (several candidates) and ``ProfileTopicMissing`` (a signal the
    profile requires, none of whose topics the file holds).
    """
    out: dict[str, Source] = {}
    res = Resolution(out)
    ambiguous: dict[tuple[str, ...], list[str]] = {}
    found_by: dict[str, list[str]] = {}
    for signal, src in mapping.items():
        if src.origin != DEFAULT:
            out[signal] = src
            continue
        if profile is not None and signal in profile.topics:
            chosen = _profile_choice(signal, profile, types, source)
            if chosen is not None:
                out[signal] = chosen
                continue
            if signal in profile.required:
                raise ProfileTopicMissing(
                    f"{source}: profile {profile.name} needs {signal} from {' or '.join(profile.topics[signal])}; "
                    f"none is in the file (decodable topics: {present(types)})", signals=(signal,))
        out[signal] = src
        if topic_in(src.topic, types) is not None:
            continue
        found = candidates(signal, types)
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
        elif found:
            ambiguous.setdefault(tuple(found), []).append(signal)
    if ambiguous:
        raise AmbiguousTopic(source, [(tuple(sigs), [(t, types[t]) for t in cands]) for cands, sigs in ambiguous.items()])
    for topic, signals in found_by.items():
        defaults = sorted({mapping[s].topic for s in signals})
        res.notes.append(f"{', '.join(signals)}: read from {topic} ({types[topic]}), found by type; "
                         f"{', '.join(defaults)} is not in the file")
    return res


def _profile_choice(signal: str, profile: Profile, types: dict[str, str], source: str) -> Source | None:
    """The first of the profile's alternatives for ``signal`` that the file holds."""
    for spec in profile.topics[signal]:
        src = parse_source(signal, spec, profile.origin)
        if any(c in src.topic for c in "*?["):
            matches = sorted(t for t in types if fnmatch.fnmatchcase(t, src.topic)
                             and signal in CARRIERS.get(types[t], ()))
            if len(matches) > 1:
                raise AmbiguousTopic(f"{source}: profile {profile.name} {signal}={spec}",
                                     [((signal,), [(t, types[t]) for t in matches])])
            if matches:
                return Source(matches[0], src.field, src.origin)
        elif (name := topic_in(src.topic, types)) is not None:
            return Source(name, src.field, src.origin)
    return None


def provenance(mapping: dict[str, Source], used: dict[str, str], resolution: Resolution) -> dict:
    """The reader's ``meta`` entries on where the signals came from: ``signal_origins``
    ({signal: origin} of the signals read) and ``discovery`` (the found-by-type lines)."""
    return {"signal_origins": {s: mapping[s].origin for s in used}, "discovery": list(resolution.notes)}
