"""Robot files: every numeric key finite and in range, names usable, a bounded joint count, deep
nesting refused; each a one-line BadInput (exit 3) naming the key."""

import re

import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from mrrtool import BadInput
from mrrtool.cli import cli
from mrrtool.robot import MAX_JOINTS, load_robot, parse_robot, robot_to_toml

BASE = robot_to_toml(load_robot("mrr-2link"))


def _with(key: str, value: str, text: str = BASE) -> str:
    """``text`` with the first ``key = ...`` line's value replaced."""
    changed, n = re.subn(rf"(?m)^{re.escape(key)} = .*$", lambda _: f"{key} = {value}", text, count=1)
    assert n == 1, key
    return changed


@pytest.mark.parametrize("key, value, message", [
    # ranges that were not checked before
    ("passive_compensation", "[-0.01, 0.02]", "key 'passive_compensation' must be a list of 2 numbers >= 0"),
    ("torque_noise", "-0.1", "key 'torque_noise' must be >= 0"),
    ("encoder_lines", "0.5", "key 'encoder_lines' must be a positive integer"),
    ("encoder_lines", "4096.5", "key 'encoder_lines' must be a positive integer"),
    ("name", '""', "key 'name' must be a non-empty name"),
    ("name", '"   "', "key 'name' must be a non-empty name"),
    # ranges and finiteness kept
    ("gear_ratio", "0", "key 'gear_ratio' must be > 0"),
    ("gear_ratio", "-101.0", "key 'gear_ratio' must be > 0"),
    ("gear_ratio", "inf", "key 'gear_ratio' must be a finite number"),
    ("gear_ratio", "nan", "key 'gear_ratio' must be a finite number"),
    ("rotor_inertia", "0.0", "key 'rotor_inertia' must be > 0"),
    ("torque_limit", "-0.3", "key 'torque_limit' must be > 0"),
    ("B", "-0.1", "friction: key 'B' must be >= 0"),
    ("Ftau", "inf", "friction: key 'Ftau' must be a finite number"),
    ("g1", "nan", "friction: key 'g1' must be a finite number"),
    ("inertia", "[0.0, 0.015, 0.015]", "key 'inertia' must be a list of 3 positive numbers"),
    ("mass", "-inf", "key 'mass' must be a finite number"),
    ("position_limits", "[-inf, 1.0]", "key 'position_limits' must be a list of 2 finite numbers"),
    # magnitudes beyond MAX_NUMBER (a gear ratio of 1e300 overflowed in the simulator, exit 70)
    ("gear_ratio", "1e300", "key 'gear_ratio' must be a finite number of magnitude <= 1e+09"),
    ("Ftau", "-1e10", "friction: key 'Ftau' must be a finite number of magnitude <= 1e+09"),
    ("com", "[1e10, 0.0, 0.0]", "key 'com' must be a list of 3 finite numbers (magnitude <= 1e+09)"),
    ("encoder_lines", "100000000000", "key 'encoder_lines' must be a finite number of magnitude <= 1e+09"),
    ("torque_bias", "nan", "key 'torque_bias' must be a finite number"),
    ("gravity", "[0.0, 0.0, nan]", "key 'gravity' must be a list of 3 finite numbers"),
])
def test_out_of_range_key_is_named(key, value, message):
    with pytest.raises(BadInput, match=re.escape(message)):
        parse_robot(_with(key, value), source="r.toml")


def test_joint_names_must_be_usable_as_csv_columns():
    second = BASE.index('name = "j2"')
    for bad in ('"a,b"', '"j\\n2"', '""'):
        text = BASE[:second] + _with("name", bad, BASE[second:])
        with pytest.raises(BadInput, match=r"r.toml: joints\[1\]: key 'name' must be a non-empty name"):
            parse_robot(text, source="r.toml")
    text = BASE[:second] + _with("name", '"j1"', BASE[second:])
    with pytest.raises(BadInput, match="duplicate joint names"):
        parse_robot(text, source="r.toml")


def test_at_most_max_joints():
    start = BASE.index("[[joints]]")
    end = BASE.index("[[joints]]", start + 1)
    block = BASE[start:end]
    joints = "".join(block.replace('name = "j1"', f'name = "j{k}"') for k in range(MAX_JOINTS + 1))
    text = BASE[:start] + joints + BASE[BASE.index("[arm]"):]
    with pytest.raises(BadInput, match=f"r.toml: \\[\\[joints\\]\\] must hold 1 to {MAX_JOINTS} joints, found {MAX_JOINTS + 1}"):
        parse_robot(text, source="r.toml")
    few = BASE[:start] + "".join(block.replace('name = "j1"', f'name = "j{k}"') for k in range(MAX_JOINTS))
    assert parse_robot(few + BASE[BASE.index("[arm]"):]).n_joints == MAX_JOINTS


@pytest.mark.parametrize("nested", ["[" * 5000 + "]" * 5000, "{a = " * 5000 + "1" + "}" * 5000])
def test_deeply_nested_toml_is_exit_3_not_a_recursion_error(tmp_path, nested):
    path = tmp_path / "deep.toml"
    path.write_text(BASE.replace("gravity = [0.0, 0.0, 0.0]", f"gravity = {nested}"))
    with pytest.raises(BadInput, match="deep.toml: not valid TOML: arrays or inline tables nested too deeply"):
        load_robot(path)
    result = CliRunner().invoke(cli, ["robot", "show", str(path)])
    assert result.exit_code == 3 and len(result.stderr.strip().splitlines()) == 1
    assert "deep.toml" in result.stderr


def test_the_built_in_robots_pass():
    for name in ("mrr-2link", "mrr-3dof", "mobile-mrr"):
        robot = load_robot(name)
        assert parse_robot(robot_to_toml(robot)).joint_names == robot.joint_names


NUMERIC_KEYS = ["gear_ratio", "rotor_inertia", "torque_limit", "velocity_limit", "B", "Fc", "Fs", "Ftau",
                "g1", "mass", "wheel_track", "max_speed", "encoder_lines", "torque_noise", "velocity_filter_hz"]
VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr).map(
    lambda v: {"nan": "nan", "inf": "inf", "-inf": "-inf"}.get(v, v)),
    st.integers(-10**30, 10**30).map(str), st.sampled_from(['"x"', "true", "[1.0]", "{a = 1}"]))


@settings(max_examples=200, deadline=None)
@given(key=st.sampled_from(NUMERIC_KEYS), value=VALUES)
def test_generated_values_load_or_are_bad_input_naming_the_key(key, value):
    try:
        robot = parse_robot(_with(key, value), source="r.toml")
    except BadInput as err:
        assert f"key '{key}'" in str(err) and "\n" not in str(err)
    else:
        assert robot.n_joints == 2


def test_a_topics_key_that_is_not_a_signal_is_refused_naming_it():
    text = robot_to_toml(load_robot("mrr-2link")).replace("[topics]\n", '[topics]\n"a b" = "/x"\n', 1)
    assert '"a b" = "/x"' in text
    with pytest.raises(BadInput, match=r"\[topics\]: key 'a b' is not a signal; expected one of q, dq"):
        parse_robot(text)
