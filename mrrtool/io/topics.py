"""Which topic (and message field) feeds which JointLog signal.

Defaults: ``/joint_states`` JointState position→q, velocity→dq, effort→tau_s;
``/joint_commands`` effort→tau_cmd (JointState, or Float64MultiArray in the robot's joint order);
``/joint_references`` position→q_des; ``/joint_modes`` position→mode; ``/odom`` Odometry→base;
``/wrist/wrench`` WrenchStamped→wrench; ``/truth`` JointState position→truth series (names are the
channel names); ``/mrrtool/meta`` std_msgs/String (JSON) → scalar truth and recorded metadata.
Override per signal with ``topics={SIGNAL: "TOPIC[:FIELD]"}`` or a robot's
``[topics]`` table; for plain CSV files TOPIC is a column name (single-joint logs).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InvalidParameter
from ..log import TOPIC_SIGNALS

SIGNALS = TOPIC_SIGNALS


@dataclass(frozen=True)
class Source:
    """Where a signal is read from: a topic (or CSV column) and a message field."""

    topic: str
    field: str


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
    "meta": Source("/mrrtool/meta", "data"),
}


def topic_map(overrides: dict[str, str] | None = None) -> dict[str, Source]:
    """The default mapping with ``{signal: "TOPIC[:FIELD]"}`` overrides applied."""
    mapping = dict(DEFAULT_TOPICS)
    for signal, spec in (overrides or {}).items():
        if signal not in SIGNALS:
            raise InvalidParameter("topics", f"{signal}=...: unknown signal; expected one of {', '.join(SIGNALS)}")
        topic, _, field = str(spec).partition(":")
        if not topic:
            raise InvalidParameter("topics", f"{signal}={spec}: expected TOPIC[:FIELD]")
        mapping[signal] = Source(topic, field or DEFAULT_TOPICS[signal].field)
    return mapping
