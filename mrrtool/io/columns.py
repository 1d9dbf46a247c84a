"""Named joints of plain CSV logs: which column feeds which joint's signal.

A plain CSV (a time column and columns of any names) carries no joint names. ``topics=`` keys
``JOINT:SIGNAL`` (``{"joint2:dq": "vel2", "joint2:tau_s": "tq2"}``) and a robot file's
``[columns.JOINT]`` tables name them; a key without a joint (``{"dq": "velocity"}``) maps the
column onto joint ``j1``. Joint names may hold colons (the signal is after the last one).

Joints are ordered as the robot lists them when a robot is given (every mapped joint must be
one of its joints), else by first appearance. Every joint must map the same signals: a log
holds each signal for all of its joints or for none.
"""

from __future__ import annotations

from collections.abc import Mapping

from ..errors import BadInput, InvalidParameter
from ..log import JOINT_SIGNALS
from .topics import DEFAULT_TOPICS, Source

UNNAMED_JOINT = "j1"  # the joint of a column mapped without a joint name

JointColumns = dict[str, dict[str, str]]  # joint -> {signal: column}


def split_topics(overrides: Mapping[str, str]) -> tuple[dict[str, str], JointColumns]:
    """``topics=`` overrides split into ``{SIGNAL: "TOPIC[:FIELD]"}`` and the ``JOINT:SIGNAL``
    column mappings ``{joint: {signal: column}}`` (joints in first-appearance order).

    Raises
    ------
    InvalidParameter
        ``topics``: an empty joint name or column, or a signal that is not a joint signal.

    Examples
    --------
    >>> split_topics({"q": "/arm/js", "joint2:dq": "vel2", "joint2:tau_s": "tq2", "a:b:q": "x"})
    ({'q': '/arm/js'}, {'joint2': {'dq': 'vel2', 'tau_s': 'tq2'}, 'a:b': {'q': 'x'}})
    """
    signals: dict[str, str] = {}
    columns: JointColumns = {}
    for key, column in overrides.items():
        joint, sep, signal = key.rpartition(":")
        if not sep:
            signals[key] = column
            continue
        if signal not in JOINT_SIGNALS:
            raise InvalidParameter("topics", f"{key}={column}: {signal!r} is not a joint signal; expected "
                                             f"JOINT:SIGNAL with SIGNAL one of {', '.join(JOINT_SIGNALS)}")
        if not joint.strip() or not str(column).strip():
            raise InvalidParameter("topics", f"{key}={column}: expected JOINT:SIGNAL=COLUMN with a joint "
                                             "name and a column name")
        columns.setdefault(joint, {})[signal] = str(column)
    return signals, columns


def merge_columns(base: Mapping[str, Mapping[str, str]], override: Mapping[str, Mapping[str, str]]) -> JointColumns:
    """``base`` (a robot file's ``[columns]``) with ``override`` (``topics=``) applied per joint
    and signal."""
    merged = {joint: dict(cols) for joint, cols in base.items()}
    for joint, cols in override.items():
        merged.setdefault(joint, {}).update(cols)
    return merged


def plain_columns(columns: Mapping[str, Mapping[str, str]], mapping: Mapping[str, Source],
                  robot_joints: tuple[str, ...] | None, source: str) -> JointColumns:
    """The column of every joint and signal of a plain CSV: the named ``columns`` plus the
    signals ``mapping`` moves off their default topic (joint ``j1``), checked and ordered.

    Raises
    ------
    InvalidParameter
        ``topics``: joint ``j1``'s signal mapped both with and without its name, or joints that
        map different signals.
    BadInput
        A mapped joint is not one of ``robot_joints``.
    """
    merged = {joint: dict(cols) for joint, cols in columns.items()}
    for signal, src in mapping.items():
        if signal in JOINT_SIGNALS and src != DEFAULT_TOPICS[signal]:
            named = merged.setdefault(UNNAMED_JOINT, {})
            if signal in named:
                raise InvalidParameter("topics", f"{signal}={src.topic} and {UNNAMED_JOINT}:{signal}={named[signal]} "
                                                 f"both map joint {UNNAMED_JOINT}'s {signal}; give one")
            named[signal] = src.topic
    merged = {joint: cols for joint, cols in merged.items() if cols}
    if robot_joints is not None:
        for joint, cols in merged.items():
            if joint not in robot_joints:
                signal, column = next(iter(cols.items()))
                raise BadInput(f"{source}: column mapping {joint}:{signal}={column} names joint {joint!r}, "
                               f"which the robot does not have; its joints are {list(robot_joints)}")
        merged = {joint: merged[joint] for joint in robot_joints if joint in merged}
    signal_sets = {joint: tuple(s for s in JOINT_SIGNALS if s in cols) for joint, cols in merged.items()}
    if len(set(signal_sets.values())) > 1:
        detail = "; ".join(f"{joint} maps {', '.join(sigs)}" for joint, sigs in signal_sets.items())
        raise InvalidParameter("topics", f"{detail}: every joint must map the same signals (a log holds a "
                                         "signal for all of its joints)")
    return merged
