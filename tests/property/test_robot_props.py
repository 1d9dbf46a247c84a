"""Robot files (``mrrtool.robot.parse_robot``) on generated TOML documents.

Valid documents (every key, in the ranges the robot file documents) load to the values written
and round-trip through ``robot_to_toml``; mutated ones (wrong types, missing or unknown keys,
non-finite or negative numbers, duplicate or empty joints) give ``BadInput`` or a model that
round-trips, never another exception.
"""

import copy
import dataclasses
import math

import pytest
from hypothesis import event, example, given
from hypothesis import strategies as st
from property.budget import examples

from mrrtool.errors import BadInput, InvalidParameter
from mrrtool.io.topics import SIGNALS
from mrrtool.robot import RobotModel, parse_robot, robot_to_toml


# ------------------------------------------------------------------------------------------
# a small TOML writer for generated documents (independent of robot_to_toml)
# ------------------------------------------------------------------------------------------
def toml_value(v) -> str:
    if isinstance(v, str):
        out = []
        for ch in v:
            if ch in '"\\':
                out.append("\\" + ch)
            elif ord(ch) < 0x20 or ord(ch) == 0x7F:
                out.append(f"\\u{ord(ch):04X}")
            else:
                out.append(ch)
        return '"' + "".join(out) + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{toml_value(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    return str(v)


def toml_text(doc: dict) -> str:
    """Top-level keys, then ``[[joints]]`` with their sub-tables, then the other tables."""
    def kv(k, v):
        return f"{toml_value(k)} = {toml_value(v)}"

    def table(header, t):
        return [header] + [kv(k, v) for k, v in t.items()]

    joints = doc.get("joints")
    as_tables = isinstance(joints, list) and joints and all(isinstance(j, dict) for j in joints)
    lines = [kv(k, v) for k, v in doc.items() if not isinstance(v, dict) and not (k == "joints" and as_tables)]
    for joint in joints if as_tables else []:
        lines += table("[[joints]]", {k: v for k, v in joint.items() if not isinstance(v, dict)})
        for k, v in joint.items():
            if isinstance(v, dict):
                lines += table(f"[joints.{toml_value(k)}]", v)
    for k, v in doc.items():
        if isinstance(v, dict):
            lines += table(f"[{toml_value(k)}]", v)
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------
# valid documents
# ------------------------------------------------------------------------------------------
# names as robot files allow them: printable, no commas (they become CSV columns), not blank
names = st.text(st.characters(exclude_categories=("Cs", "Cc", "Cf", "Co", "Cn", "Zl", "Zp"), exclude_characters=","),
                min_size=1, max_size=12).filter(lambda s: s.strip() and s.isprintable())
positive = st.one_of(st.floats(1e-9, 1e9), st.integers(1, 10**6))
non_negative = st.one_of(st.floats(0, 1e9), st.integers(0, 10**6))
anything = st.one_of(st.floats(-1e9, 1e9), st.integers(-(10**6), 10**6))


def vec(n, elements=anything):
    return st.lists(elements, min_size=n, max_size=n)


@st.composite
def joints(draw, name):
    lo = draw(st.floats(-10, 10))
    hi = lo + draw(st.floats(1e-3, 10))
    axis = draw(vec(3, st.floats(-1e3, 1e3)).filter(lambda a: math.hypot(*a) > 1e-3))
    j = {"name": name, "gear_ratio": draw(positive), "rotor_inertia": draw(positive), "torque_limit": draw(positive),
         "position_limits": [lo, hi], "velocity_limit": draw(positive), "origin": draw(vec(3)), "axis": axis}
    if draw(st.booleans()):
        j["passive_compensation"] = draw(vec(2, non_negative))
    # Fc, Fs up to 5e8: the default F_m = 0.8 (Fc + Fs) that robot_to_toml writes stays within 1e9
    coulomb = st.one_of(st.floats(0, 5e8), st.integers(0, 10**6))
    j["friction"] = {"B": draw(non_negative), "Fc": draw(coulomb), "Fs": draw(coulomb),
                     "Ftau": draw(non_negative), "g1": draw(anything), "g2": draw(anything)}
    if draw(st.booleans()):  # its own friction for negative velocity
        j["friction_negative"] = {"B": draw(non_negative), "Fc": draw(coulomb), "Fs": draw(coulomb),
                                  "Ftau": draw(non_negative)}
    if draw(st.booleans()):
        j["link"] = {"mass": draw(positive), "com": draw(vec(3)), "inertia": draw(vec(3, positive))}
    return j


@st.composite
def robot_docs(draw):
    doc = {"name": draw(names), "gravity": draw(vec(3))}
    if draw(st.booleans()):
        doc["description"] = draw(st.text(max_size=30))
    doc["joints"] = [draw(joints(n)) for n in draw(st.lists(names, min_size=1, max_size=6, unique=True))]
    doc["arm"] = {"link_lengths": draw(vec(4, positive)), "mount": draw(vec(3))}
    doc["base"] = {"footprint": draw(vec(2, positive)), "wheel_track": draw(positive), "max_speed": draw(positive),
                   "max_yaw_rate": draw(positive), "max_wheel_speed": draw(positive)}
    doc["sensors"] = {"encoder_lines": draw(st.integers(1, 10**6)), "torque_noise": draw(non_negative),
                      "torque_bias": draw(anything), "velocity_filter_hz": draw(positive)}
    doc["topics"] = draw(st.dictionaries(st.sampled_from(SIGNALS), st.text(min_size=1, max_size=10).map(lambda s: "/" + s)))
    for table in ("arm", "base", "sensors", "topics"):
        if draw(st.booleans()):
            del doc[table]
    return doc


def comparable(model: RobotModel) -> RobotModel:
    """The model without its source, with the (default) passive compensation written out."""
    joints = tuple(dataclasses.replace(j, passive_compensation=j.compensation) for j in model.joints)
    return dataclasses.replace(model, joints=joints, source="")


def assert_holds_document(model: RobotModel, doc: dict):
    """The values written are the values read (axis: normalised)."""
    assert model.name == doc["name"] and model.joint_names == tuple(j["name"] for j in doc["joints"])
    for joint, raw in zip(model.joints, doc["joints"]):
        for key in ("gear_ratio", "rotor_inertia", "torque_limit", "velocity_limit"):
            assert getattr(joint, key) == float(raw[key]), key
        assert joint.position_limits == tuple(map(float, raw["position_limits"]))
        assert all(getattr(joint.friction, k) == float(v) for k, v in raw["friction"].items())
        negative = raw.get("friction_negative")
        assert (joint.friction_negative is None) == (negative is None)
        assert all(getattr(joint.friction_negative, k) == float(v) for k, v in (negative or {}).items())
        norm = math.sqrt(sum(float(a) ** 2 for a in raw["axis"]))
        assert all(math.isclose(a, float(b) / norm, rel_tol=1e-12, abs_tol=1e-15) for a, b in zip(joint.axis, raw["axis"]))
    sensors = doc.get("sensors")
    if sensors:
        assert model.sensors.encoder_lines == sensors["encoder_lines"]
        assert model.sensors.torque_noise == float(sensors["torque_noise"])
    assert model.topics == doc.get("topics", {})


@examples(60)
@given(doc=robot_docs())
@example(doc={"name": "r", "joints": [{"name": "j1", "gear_ratio": 1, "rotor_inertia": 1, "torque_limit": 1,
                                       "position_limits": [0.0, 1.0], "velocity_limit": 1, "axis": [0.0, 1.0, 1.0],
                                       "friction": {"B": 0, "Fc": 0, "Fs": 0, "Ftau": 0}}]})
def test_valid_robot_loads_its_values_and_round_trips_exactly(doc):
    """``robot_to_toml`` promises the same robot back, to the bit: an axis read once is of unit norm
    to rounding and is not normalised again (``[0, 1, 1]`` reads as 0.7071067811865475 twice, of
    computed norm 1 - 1 ulp: dividing by that norm again made it ...476 on the next read)."""
    model = parse_robot(toml_text(doc))
    assert_holds_document(model, doc)
    text = robot_to_toml(model)
    again = parse_robot(text)
    assert comparable(again) == comparable(model) and robot_to_toml(again) == text


# ------------------------------------------------------------------------------------------
# mutated documents
# ------------------------------------------------------------------------------------------
wrong_values = st.one_of(st.text(max_size=5), st.booleans(), st.just([]), st.lists(st.integers(), max_size=4),
                         st.dictionaries(st.sampled_from(["a", "x"]), st.integers(), max_size=2),
                         st.sampled_from([math.inf, -math.inf, math.nan, -1.0, 0.0, -1e-300, 1e308, -(10**18)]),
                         st.floats(-1e300, 0.0), st.integers(-(2**63), 2**63 - 1))


def tables(doc):
    """Every (table, key) of the document, joints and their sub-tables included."""
    out = []
    for k, v in doc.items():
        out.append((doc, k))
        if isinstance(v, dict):
            out += [(v, kk) for kk in v]
        if k == "joints" and isinstance(v, list):
            for j in (j for j in v if isinstance(j, dict)):
                out += [(j, kk) for kk in j]
                out += [(j[kk], kkk) for kk in ("friction", "friction_negative", "link") if isinstance(j.get(kk), dict)
                        for kkk in j[kk]]
    return out


@st.composite
def mutated_docs(draw):
    doc = copy.deepcopy(draw(robot_docs()))
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["value", "delete", "unknown", "duplicate", "no-joints", "vector"]))
        spots = tables(doc)
        table, key = draw(st.sampled_from(spots))
        if kind == "value":
            table[key] = draw(wrong_values)
        elif kind == "delete":
            del table[key]
        elif kind == "unknown":
            table[draw(st.text(min_size=1, max_size=6))] = draw(wrong_values)
        elif kind == "duplicate" and isinstance(doc.get("joints"), list) and doc["joints"]:
            doc["joints"].append(copy.deepcopy(draw(st.sampled_from(doc["joints"]))))
        elif kind == "no-joints":
            doc["joints"] = []
        elif kind == "vector" and isinstance(table[key], list) and table[key]:
            table[key][draw(st.integers(0, len(table[key]) - 1))] = draw(wrong_values)
    return doc


def parse_outcome(text):
    """The model, or None for the errors a robot file may give (anything else propagates)."""
    try:
        model = parse_robot(text)
    except (BadInput, InvalidParameter):
        event("refused")
        return None
    event("loaded")
    return model


@examples(100)
@given(doc=mutated_docs())
def test_mutated_robot_is_refused_or_round_trips(doc):
    model = parse_outcome(toml_text(doc))
    if model is not None:
        again = parse_robot(robot_to_toml(model))
        assert comparable(again) == comparable(model)


# ------------------------------------------------------------------------------------------
# regression tests of defects these properties found (each failed before its fix)
# ------------------------------------------------------------------------------------------
def one_joint_doc(**changes):
    doc = {"name": "r", "joints": [{"name": "j1", "gear_ratio": 100, "rotor_inertia": 1e-5, "torque_limit": 0.3,
                                    "position_limits": [-1.0, 1.0], "friction": {"B": 0.1, "Fc": 0.01, "Fs": 0.01,
                                                                                 "Ftau": 100.0}}]}
    for path, value in changes.items():
        table = doc
        *parts, last = path.split("__")
        for p in parts:
            table = table["joints"][0] if p == "j" else table.setdefault(p, {})
        table[last] = value
    return toml_text(doc)


def assert_refused(text, key):
    with pytest.raises(BadInput) as err:
        parse_robot(text)
    assert key in str(err.value), str(err.value)


@examples(10)
@given(noise=st.floats(max_value=-1e-300, allow_infinity=False))
def test_negative_torque_noise_is_refused(noise):
    assert_refused(one_joint_doc(sensors__torque_noise=noise), "torque_noise")


@examples(10)
@given(comp=vec(2, st.floats(-1e9, 1e9)).filter(lambda c: min(c) < 0))
def test_negative_passive_compensation_is_refused(comp):
    assert_refused(one_joint_doc(j__passive_compensation=comp), "passive_compensation")


def test_empty_joint_name_is_refused():
    assert_refused(one_joint_doc(j__name=""), "name")


@examples(10)
@given(lines=st.one_of(st.floats(1e-9, 1e9).filter(lambda x: x != int(x)), st.floats(1e-300, 0.999)))
def test_fractional_encoder_lines_are_refused(lines):
    """``encoder_lines = 0.5`` loaded as 0 lines before its fix (``int()`` truncated silently)."""
    assert_refused(one_joint_doc(sensors__encoder_lines=lines), "encoder_lines")


@examples(10)
@given(digits=st.integers(310, 4000), key=st.sampled_from(["j__gear_ratio", "j__friction__B", "gravity"]))
def test_integer_too_large_for_a_float_is_refused(digits, key):
    """A TOML integer beyond float range is refused naming its key (no OverflowError)."""
    value = int("1" + "0" * digits)
    text = one_joint_doc(**{key: [0, 0, value] if key == "gravity" else value})
    assert_refused(text, key.rpartition("__")[2])


def test_integer_beyond_pythons_digit_limit_is_bad_input():
    """tomllib raises a plain ValueError past Python's 4300-digit limit: still one BadInput line."""
    text = one_joint_doc(j__gear_ratio=1).replace("\"gear_ratio\" = 1\n", "\"gear_ratio\" = 1" + "0" * 5000 + "\n", 1)
    assert "0" * 5000 in text
    with pytest.raises(BadInput, match="not valid TOML: Exceeds the limit"):
        parse_robot(text)


@examples(5)
@given(depth=st.integers(2_000, 100_000), where=st.sampled_from(["description", "j__origin", "topics__q"]))
def test_deeply_nested_robot_is_refused(depth, where):
    """tomllib recurses per nesting level: a deep array was a RecursionError (exit 70) before its fix."""
    text = one_joint_doc(**{where: "NESTED"}).replace('"NESTED"', "[" * depth + "]" * depth)
    with pytest.raises(BadInput):
        parse_robot(text)


@examples(10)
@given(axis=vec(3, st.floats(1e200, 1e308)))
@example(axis=[1e308, 1e308, 0.0])
def test_huge_axis_normalises_to_a_unit_vector(axis):
    """A finite axis whose norm overflows normalised to (0, 0, 0) before its fix (a joint about no axis)."""
    try:
        joint = parse_robot(one_joint_doc(j__axis=axis)).joints[0]
    except BadInput:
        return
    assert math.isclose(math.hypot(*joint.axis), 1.0, rel_tol=1e-9)


@examples(10)
@given(key=st.text(min_size=1, max_size=8).filter(lambda k: k not in SIGNALS))
@example(key="a b")
def test_topics_key_parse_robot_accepts_round_trips_or_is_refused(key):
    """A ``[topics]`` key that is not a signal is refused (``robot_to_toml`` writes keys bare)."""
    try:
        model = parse_robot(one_joint_doc(topics__X="/x").replace('"X" = "/x"', f'{toml_value(key)} = "/x"'))
    except BadInput:
        return
    assert parse_robot(robot_to_toml(model)).topics == model.topics
