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
from hypothesis import given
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
