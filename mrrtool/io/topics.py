"""Which topic (and message field) feeds which JointLog signal.

Defaults (issue #2): ``/joint_states`` JointState position→q, velocity→dq, effort→tau_s;
``/joint_commands`` effort→tau_cmd (JointState, or Float64MultiArray in the robot's joint order);
``/joint_references`` position→q_des; ``/joint_modes`` position→mode; ``/odom`` Odometry→base;
``/wrist/wrench`` WrenchStamped→wrench; ``/truth`` JointState position→truth series (names are the
channel names); ``/mrrtool/meta`` std_msgs/String (JSON) → scalar truth and recorded metadata.
Override per signal with ``--topic SIGNAL=TOPIC[:FIELD]`` or a ``[topics]`` table; for plain CSV
files TOPIC is a column name (single-joint logs).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import UsageError

SIGNALS = ("q", "dq", "tau_s", "tau_cmd", "q_des", "mode", "base", "wrench", "truth", "meta")


@dataclass(frozen=True)
class Source:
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
            raise UsageError(f"--topic {signal}=...: unknown signal; expected one of {', '.join(SIGNALS)}")
        topic, _, field = str(spec).partition(":")
        if not topic:
            raise UsageError(f"--topic {signal}={spec}: expected TOPIC[:FIELD]")
        mapping[signal] = Source(topic, field or DEFAULT_TOPICS[signal].field)
    return mapping


def parse_topic_options(values: tuple[str, ...] | list[str]) -> dict[str, str]:
    """``["q=/arm/js:position", ...]`` → ``{"q": "/arm/js:position"}``."""
    out = {}
    for item in values:
        signal, sep, spec = item.partition("=")
        if not sep or not spec:
            raise UsageError(f"--topic {item}: expected SIGNAL=TOPIC[:FIELD], e.g. q=/joint_states:position")
        out[signal.strip()] = spec.strip()
    return out
