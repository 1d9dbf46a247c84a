"""Named joints of plain CSV logs: which column feeds which joint's signal.

A plain CSV (a time column and columns of any names) carries no joint names. ``topics=`` keys
``JOINT:SIGNAL`` (``{"joint2:dq": "vel2", "joint2:tau_s": "tq2"}``) and a robot file's
``[columns.JOINT]`` tables name them; a key without a joint (``{"dq": "velocity"}``) maps the
column onto joint ``j1``. Joint names may hold colons (the signal is after the last one).

Joints are ordered as the robot lists them when a robot is given (every mapped joint must be
one of its joints), else by first appearance. Every joint must map the same signals: a log
holds each signal for all of its joints or for none.

Column patterns (``columns=["actual_q_{i}:q", "actual_qd_{i}:dq"]``, ``--columns``) map a whole
signal at once: ``parse_patterns`` checks their form, ``expand_patterns`` finds their columns in a
file's header and names the joints (``{i}``: the robot's k-th joint, else ``joint<k>``; ``{joint}``:
a robot joint's name). An explicit ``JOINT:SIGNAL`` mapping (``topics=`` or ``[columns]``) wins
over a pattern for that joint and signal.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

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


# --------------------------------------------------------------------------------------------
# column patterns: one ``PATTERN:SIGNAL`` per signal instead of one mapping per joint and signal
# --------------------------------------------------------------------------------------------
INDEX, JOINT = "{i}", "{joint}"  # the placeholders of a column pattern
_PLACEHOLDER = re.compile(r"\{\w*\}")
SHOWN_COLUMNS = 30  # columns listed in a "matches no column" message


@dataclass(frozen=True)
class ColumnPattern:
    """``actual_q_{i}:q``: the columns ``actual_q_<index>`` are joint signal ``q``.

    ``prefix`` and ``suffix`` surround the one placeholder, ``INDEX`` (an unsigned decimal
    index) or ``JOINT`` (a joint name); ``spec`` is the text as given.
    """

    spec: str
    prefix: str
    placeholder: str
    suffix: str
    signal: str

    def part(self, column: str) -> str | None:
        """What the placeholder stands for in ``column`` (the index's digits, a joint name), or None."""
        if len(column) <= len(self.prefix) + len(self.suffix) or not column.startswith(self.prefix) \
                or not column.endswith(self.suffix):
            return None
        part = column[len(self.prefix):len(column) - len(self.suffix)]
        if self.placeholder == INDEX and not (part.isascii() and part.isdigit()):
            return None
        return part


def parse_patterns(specs: Sequence[str] | str | None) -> tuple[ColumnPattern, ...]:
    """``["actual_q_{i}:q", "{joint}_vel:dq"]`` → ``ColumnPattern`` s, one signal each.

    A pattern holds exactly one placeholder, ``{i}`` or ``{joint}``; the signal follows its last
    colon (a column name may hold colons).

    Raises
    ------
    InvalidParameter
        ``columns``: no signal, not a joint signal, no placeholder, two placeholders or an unknown
        one (``{x}``), or a signal given by two patterns.

    Examples
    --------
    >>> [(p.prefix, p.placeholder, p.suffix, p.signal) for p in parse_patterns(["actual_q_{i}:q", "v_{joint}:dq"])]
    [('actual_q_', '{i}', '', 'q'), ('v_', '{joint}', '', 'dq')]
    """
    if specs is None:
        return ()
    out: dict[str, ColumnPattern] = {}
    for spec in [specs] if isinstance(specs, str) else specs:
        pattern, sep, signal = str(spec).rpartition(":")
        signal = signal.strip()
        if not sep or not pattern:
            raise InvalidParameter("columns", f"{spec}: expected PATTERN:SIGNAL with {INDEX} or {JOINT} in the "
                                              "pattern (e.g. actual_q_{i}:q)")
        if signal not in JOINT_SIGNALS:
            raise InvalidParameter("columns", f"{spec}: {signal!r} is not a joint signal; expected one of "
                                              f"{', '.join(JOINT_SIGNALS)}")
        holders = _PLACEHOLDER.findall(pattern)
        unknown = [h for h in holders if h not in (INDEX, JOINT)]
        if unknown or len(holders) != 1:
            found = f"unknown placeholder {unknown[0]}" if unknown else (
                "no placeholder" if not holders else f"{len(holders)} placeholders")
            raise InvalidParameter("columns", f"{spec}: {found}; a pattern holds exactly one of {INDEX} (the joint's "
                                              f"index, 0- or 1-based) or {JOINT} (the joint's name)")
        if signal in out:
            raise InvalidParameter("columns", f"{spec}: {signal} is already mapped by {out[signal].spec}; give "
                                              "one pattern per signal")
        prefix, _, suffix = pattern.partition(holders[0])
        out[signal] = ColumnPattern(str(spec), prefix, holders[0], suffix, signal)
    return tuple(out.values())


def expand_patterns(patterns: Sequence[ColumnPattern], columns: Sequence[str],
                    robot_joints: tuple[str, ...] | None, source: str) -> JointColumns:
    """The columns each pattern matches among ``columns`` (the time column left out), per joint.

    ``{i}``: the indices are 0-based when some matched column has index 0, else 1-based; the
    joint of index k (counted from that base) is the robot's k-th joint, else ``joint<k+1>``.
    ``{joint}``: a joint name of the robot, else any non-empty text, taken as the joint's name.
    Joints are in the robot's order, else by index, else by first column.

    Raises
    ------
    BadInput
        A pattern matches no column (the columns are listed); patterns match different joints
        (each pattern's columns are listed); an index beyond the robot's joints; two columns of
        one pattern give the same joint.

    Examples
    --------
    >>> cols = ["timestamp", "actual_q_0", "actual_q_1", "actual_qd_0", "actual_qd_1"]
    >>> expand_patterns(parse_patterns(["actual_q_{i}:q", "actual_qd_{i}:dq"]), cols[1:], None, "r.csv")
    {'joint1': {'q': 'actual_q_0', 'dq': 'actual_qd_0'}, 'joint2': {'q': 'actual_q_1', 'dq': 'actual_qd_1'}}
    """
    if not patterns:
        return {}
    found: dict[ColumnPattern, dict[str, str]] = {}  # pattern: {part: column}
    for pattern in patterns:
        if pattern.placeholder == JOINT and robot_joints is not None:
            joints = set(robot_joints)
            hits = [(part, c) for c in columns if (part := pattern.part(c)) is not None and part in joints]
        else:
            hits = [(part, c) for c in columns if (part := pattern.part(c)) is not None]
        if not hits:
            shown = list(columns[:SHOWN_COLUMNS]) + ([f"... ({len(columns)} columns)"] if len(columns) > SHOWN_COLUMNS else [])
            what = f" naming a joint of the robot ({', '.join(robot_joints)})" if (
                pattern.placeholder == JOINT and robot_joints is not None) else ""
            raise BadInput(f"{source}: column pattern {pattern.spec} matches no column{what}; columns are {shown}")
        by_part: dict[str, str] = {}
        for part, column in hits:
            key = str(int(part)) if pattern.placeholder == INDEX else part
            if key in by_part:
                raise BadInput(f"{source}: column pattern {pattern.spec} matches {by_part[key]} and {column}, "
                               f"both for {'index' if pattern.placeholder == INDEX else 'joint'} {key}")
            by_part[key] = column
        found[pattern] = by_part
    indices = {int(k) for p, parts in found.items() if p.placeholder == INDEX for k in parts}
    base = 0 if 0 in indices else 1
    per_pattern: dict[ColumnPattern, dict[str, str]] = {}  # pattern: {joint: column}
    for pattern, parts in found.items():
        if pattern.placeholder == JOINT:
            per_pattern[pattern] = parts if robot_joints is None else {j: parts[j] for j in robot_joints if j in parts}
            continue
        named = {}
        for index in sorted(parts, key=int):
            k = int(index) - base
            if robot_joints is not None and k >= len(robot_joints):
                raise BadInput(f"{source}: column pattern {pattern.spec} matches {parts[index]}, joint {k + 1} "
                               f"({base}-based index {index}), but the robot has {len(robot_joints)} joints "
                               f"({', '.join(robot_joints)})")
            named[robot_joints[k] if robot_joints is not None else f"joint{k + 1}"] = parts[index]
        per_pattern[pattern] = named
    joint_sets = {tuple(sorted(named)) for named in per_pattern.values()}
    if len(joint_sets) > 1:
        detail = "; ".join(f"{p.spec} matches {len(named)} columns ({', '.join(named.values())})"
                           for p, named in per_pattern.items())
        raise BadInput(f"{source}: column patterns match different joints: {detail}; every pattern must match "
                       "one column per joint")
    first = next(iter(per_pattern.values()))
    order = [j for j in robot_joints if j in first] if robot_joints is not None else list(first)
    return {joint: {p.signal: named[joint] for p, named in per_pattern.items()} for joint in order}
