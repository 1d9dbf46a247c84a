"""Which topic (and message field) feeds which JointLog signal.

Defaults: ``/joint_states`` JointState position→q, velocity→dq, effort→tau_s;
``/joint_commands`` effort→tau_cmd (JointState, or Float64MultiArray in the robot's joint order);
``/joint_references`` position→q_des; ``/joint_modes`` position→mode; ``/odom`` Odometry→base;
``/wrist/wrench`` WrenchStamped→wrench; ``/truth`` JointState position→truth series (names are the
channel names), ``/mrrtool/derived`` the same for computed series;
``/mrrtool/meta`` std_msgs/String (JSON) → scalar truth and recorded metadata.
Override per signal with ``topics={SIGNAL: "TOPIC[:FIELD]"}`` or a robot's
``[topics]`` table; for plain CSV files TOPIC is a column name (single-joint logs). A default
topic the file lacks is looked for by message type, and a profile places signals too
(``discover.py``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..errors import InvalidParameter
from ..log import TOPIC_SIGNALS

SIGNALS = TOPIC_SIGNALS
# where a mapping came from (a profile's: its ``Profile.origin``, "profile NAME")
DEFAULT, ROBOT, USER, FOUND = "default name", "robot file", "mapped by the user", "found by type"


@dataclass(frozen=True)
class Source:
    """Where a signal is read from: a topic (or CSV column), a message field, and who said so."""

    topic: str
    field: str
    origin: str = dataclasses.field(default=DEFAULT, compare=False)


DEFAULT_TOPICS: dict[str, Source] = {
    "q": Source("/joint_states", "position"),
    "dq": Source("/joint_states", "velocity"),
    "tau_s": Source("/joint_states", "effort"),
    "tau_cmd": Source("/joint_commands", "effort"),
    "q_des": Source("/joint_references", "position"),
    "mode": Source("/joint_modes", "position"),
    "base": Source("/odom", "pose"),
    "wrench": Source("/wrist/wrench", "wrench"),
    "truth": Source("/truth", "position"),
    "derived": Source("/mrrtool/derived", "position"),
    "meta": Source("/mrrtool/meta", "data"),
}


def topic_map(overrides: dict[str, str] | None = None, robot_topics: dict[str, str] | None = None
              ) -> dict[str, Source]:
    """The default mapping, then a robot file's ``[topics]``, then ``{signal: "TOPIC[:FIELD]"}``
    overrides; each ``Source`` says which of the three placed it."""
    mapping = dict(DEFAULT_TOPICS)
    for origin, table in ((ROBOT, robot_topics), (USER, overrides)):
        for signal, spec in (table or {}).items():
            mapping[signal] = parse_source(signal, spec, origin)
    return mapping


def parse_source(signal: str, spec: str, origin: str) -> Source:
    """``"TOPIC[:FIELD]"`` for ``signal`` (the field defaults to the signal's default field)."""
    if signal not in SIGNALS:
        raise InvalidParameter("topics", f"{signal}=...: unknown signal; expected one of {', '.join(SIGNALS)}")
    topic, _, fld = str(spec).partition(":")
    if not topic:
        raise InvalidParameter("topics", f"{signal}={spec}: expected TOPIC[:FIELD]")
    return Source(topic, fld or DEFAULT_TOPICS[signal].field, origin)
