"""The ``--topic [JOINT:]SIGNAL=COLUMN`` parser on generated mappings.

Any set of (joint, signal) → column mappings written as options parses back to exactly that set
(joint names with colons, columns with colons and equals signs included); any repeated
(joint, signal) is a usage error; a plain CSV read with the mapping gives exactly its columns.
Robot files keep their ``[columns]`` and their placeholders through ``robot_to_toml``.
"""

import math
import re

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from property.budget import examples
from property.test_robot_props import robot_docs, toml_text

from mrrtool.commands._common import parse_topic_options
from mrrtool.errors import BadInput, UsageError
from mrrtool.io import read_log
from mrrtool.io.columns import split_topics
from mrrtool.log import JOINT_SIGNALS
from mrrtool.robot import FRICTION_KEYS, PLACEHOLDER, PLACEHOLDER_KEYS, parse_robot, robot_to_toml

# printable names without the separators of the option ('=' ends the key) and of CSV (',', quotes)
NAME = st.text(st.characters(codec="utf-8", exclude_categories=("Cc", "Cs", "Zl", "Zp"), exclude_characters="=,\"'"),
               min_size=1, max_size=12).map(str.strip).filter(bool)
COLUMN = st.text(st.characters(codec="utf-8", exclude_categories=("Cc", "Cs", "Zl", "Zp"), exclude_characters=",\"'"),
                 min_size=1, max_size=12).map(str.strip).filter(bool)
MAPPINGS = st.dictionaries(st.tuples(NAME, st.sampled_from(JOINT_SIGNALS)), COLUMN, min_size=1, max_size=8)


@given(MAPPINGS)
@examples(150)
def test_options_parse_back_to_the_mapping(mapping):
    options = [f"{joint}:{signal}={column}" for (joint, signal), column in mapping.items()]
    signals, columns = split_topics(parse_topic_options(options))
    assert signals == {}
    assert {(j, s): c for j, cols in columns.items() for s, c in cols.items()} == mapping
    first_seen = list(dict.fromkeys(joint for joint, _ in mapping))
    assert list(columns) == first_seen


@given(MAPPINGS, st.data())
@examples(100)
def test_a_repeated_joint_signal_is_a_usage_error(mapping, data):
    options = [f"{joint}:{signal}={column}" for (joint, signal), column in mapping.items()]
    joint, signal = data.draw(st.sampled_from(list(mapping)))
    other = data.draw(COLUMN)
    at = data.draw(st.integers(0, len(options)))
    options.insert(at, f"{joint}:{signal}={other}")
    with pytest.raises(UsageError, match="already mapped"):
        parse_topic_options(options)


@given(st.lists(NAME.filter(lambda n: ":" not in n), min_size=1, max_size=4, unique=True),
       st.lists(st.sampled_from(("q", "dq", "tau_s", "tau_cmd")), min_size=1, max_size=4, unique=True),
       st.integers(2, 30), st.data())
@examples(60)
def test_plain_csv_read_with_a_mapping_gives_exactly_the_columns(tmp_path_factory, joints, signals, n, data):
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    values = {(j, s): rng.normal(size=n) * 10.0 ** rng.integers(-5, 5) for j in joints for s in signals}
    names = {key: f"c{k}" for k, key in enumerate(values)}
    path = tmp_path_factory.mktemp("plain") / "log.csv"
    with open(path, "w") as fh:
        fh.write("time," + ",".join(names.values()) + "\n")
        for k in range(n):
            fh.write(repr(k * 0.01) + "," + ",".join(repr(float(v[k])) for v in values.values()) + "\n")
    log = read_log(path, topics={f"{j}:{s}": names[(j, s)] for j, s in values})
    assert log.joint_names == tuple(joints)
    for s in signals:
        assert np.array_equal(getattr(log, s), np.column_stack([values[(j, s)] for j in joints]))


@st.composite
def robots_with_columns_and_placeholders(draw):
    """A valid robot document, with some drive values left as the placeholder and a ``[columns]`` table."""
    doc = draw(robot_docs())
    for joint in doc["joints"]:
        for key in draw(st.lists(st.sampled_from(PLACEHOLDER_KEYS), unique=True, max_size=len(PLACEHOLDER_KEYS))):
            table, _, name = key.rpartition(".")
            (joint[table] if table else joint)[name] = PLACEHOLDER
    names = [j["name"] for j in doc["joints"]]
    doc["columns"] = draw(st.dictionaries(st.sampled_from(names),
                                          st.dictionaries(st.sampled_from(JOINT_SIGNALS), COLUMN, min_size=1), max_size=3))
    return doc


@given(robots_with_columns_and_placeholders())
@examples(80)
def test_robot_files_keep_columns_and_placeholders_through_robot_show(doc):
    model = parse_robot(toml_text(doc), source="gen.toml")
    assert model.columns == doc["columns"]
    for joint, raw in zip(model.joints, doc["joints"]):
        left = tuple(k for k in PLACEHOLDER_KEYS
                     if (raw[k.split(".")[0]][k.split(".")[1]] if "." in k else raw[k]) == PLACEHOLDER)
        assert joint.placeholders == left
        values = {"gear_ratio": joint.gear_ratio, "rotor_inertia": joint.rotor_inertia,
                  "torque_limit": joint.torque_limit, **{f"friction.{k}": getattr(joint.friction, k) for k in FRICTION_KEYS}}
        assert all(math.isnan(values[k]) == (k in left) for k in PLACEHOLDER_KEYS)
    again = parse_robot(robot_to_toml(model))
    assert again.columns == model.columns
    assert [j.placeholders for j in again.joints] == [j.placeholders for j in model.joints]
    for joint, back in zip(model.joints, again.joints):  # an explicit F_m survives placeholder friction
        if joint.passive_compensation is not None:
            assert back.passive_compensation == joint.passive_compensation
    first = next((j for j in model.joints if j.placeholders), None)
    if first is None:
        model.require_values("simulation")
    else:
        with pytest.raises(BadInput, match=f"gen.toml: joint {re.escape(repr(first.name))}: "
                                           f"{re.escape(', '.join(first.placeholders))} (is|are) still"):
            model.require_values("simulation")


# ------------------------------------------------------------------------------------------
# column patterns: PATTERN:SIGNAL with {i} or {joint}, expanded against a header
# ------------------------------------------------------------------------------------------
# a name part without digits (the index), underscores (the separator here), braces or colons
PART = st.text(st.characters(codec="utf-8", exclude_categories=("Cc", "Cs", "Nd", "No", "Nl"),
                             exclude_characters="_{}:"), min_size=1, max_size=6)
JOINT_NAME = st.text(st.characters(codec="utf-8", exclude_categories=("Cc", "Cs"), exclude_characters="_{}"),
                     min_size=1, max_size=8)


@st.composite
def pattern_headers(draw):
    """``(patterns, header, robot joints or None, expected {joint: {signal: column}})``."""
    n_joints = draw(st.integers(1, 12))
    signals = draw(st.lists(st.sampled_from(JOINT_SIGNALS), min_size=1, max_size=4, unique=True))
    prefixes = draw(st.lists(PART, min_size=len(signals), max_size=len(signals), unique=True))
    suffixes = [draw(st.sampled_from(["", "_" + draw(PART)])) for _ in signals]
    by_name = draw(st.booleans())  # {joint} (a robot's names) rather than {i}
    robot = None
    if by_name or draw(st.booleans()):
        robot = tuple(draw(st.lists(JOINT_NAME, min_size=n_joints, max_size=n_joints + 3, unique=True)))
    base = draw(st.sampled_from((0, 1)))
    picked = sorted(draw(st.lists(st.integers(0, n_joints - 1), min_size=n_joints, max_size=n_joints, unique=True)))
    if robot is not None:  # a subset of the robot's joints, by position
        picked = sorted(draw(st.lists(st.integers(0, len(robot) - 1), min_size=1, max_size=n_joints, unique=True)))
        if base == 0 and not by_name:  # a 0-based file is told by its index 0 (else it reads as 1-based)
            picked = sorted({0, *picked[1:]})
    joints = [robot[k] if robot is not None else f"joint{k + 1}" for k in picked]
    expected: dict[str, dict[str, str]] = {j: {} for j in joints}
    patterns, header = [], []
    for signal, prefix, suffix in zip(signals, prefixes, suffixes):
        patterns.append(f"{prefix}_{{joint}}{suffix}:{signal}" if by_name else f"{prefix}_{{i}}{suffix}:{signal}")
        for k, joint in zip(picked, joints):
            column = f"{prefix}_{joint if by_name else k + base}{suffix}"
            expected[joint][signal] = column
            header.append(column)
    header += draw(st.lists(PART, max_size=4, unique=True).map(lambda xs: [x for x in xs if x not in header]))
    return patterns, draw(st.permutations(header)), robot, expected


@given(pattern_headers())
@examples(150)
def test_patterns_expand_to_exactly_one_column_per_joint_and_signal(doc):
    from mrrtool.io.columns import expand_patterns, parse_patterns

    patterns, header, robot, expected = doc
    got = expand_patterns(parse_patterns(patterns), header, robot, "x.csv")
    assert got == expected
    order = list(got)
    if robot is not None:
        assert order == [j for j in robot if j in expected]
    elif "{i}" in patterns[0]:
        assert order == sorted(order, key=lambda j: int(j[5:]))


@given(pattern_headers(), st.data())
@examples(80)
def test_a_missing_column_is_one_line_naming_every_pattern(doc, data):
    from mrrtool.io.columns import expand_patterns, parse_patterns

    patterns, header, robot, expected = doc
    assume(len(patterns) > 1 or len(expected) == 1)  # one pattern a column short: one joint fewer, no error
    joint = data.draw(st.sampled_from(sorted(expected)))
    signal = data.draw(st.sampled_from(sorted(expected[joint])))
    column = expected[joint][signal]
    cut = [c for c in header if c != column]
    with pytest.raises(BadInput) as err:
        expand_patterns(parse_patterns(patterns), cut, robot, "x.csv")
    message = str(err.value)
    assert "\n" not in message and message.startswith("x.csv: column pattern")
    assert next(p for p in patterns if p.endswith(f":{signal}")) in message
    if len(expected) == 1:
        assert "matches no column" in message and "; columns are [" in message
    else:  # each pattern named with the columns it matched
        assert "column patterns match different joints: " in message
        for spec in patterns:
            named = [c for j, cols in got_columns(expected, spec) for c in [cols] if c != column]
            assert f"{spec} matches {len(named)} columns ({', '.join(named)})" in message


def got_columns(expected, spec):
    """``(joint, column)`` of ``spec``'s signal, in the order the message lists them."""
    signal = spec.rpartition(":")[2]
    return [(j, cols[signal]) for j, cols in expected.items()]
