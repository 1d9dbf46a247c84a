"""CSV as robots export it: delimiters told by the header, a byte-order mark, column patterns.

The UR file is shaped as Universal Robots' RTDE client library's ``examples/record.py`` writes it
(github.com/UniversalRobots/RTDE_Python_Client_Library, commit 647788cc3474d7088d6aebdd9edde3bffa7f17ef,
BSD-3-Clause): the recipe of ``examples/record_configuration.xml``, one header line of names
separated by single spaces, a vector field as ``NAME_0 .. NAME_<n-1>``, rows written by Python's
``csv`` module with a space delimiter (floats as ``str``, i.e. the shortest round-trip text,
lines ending in CRLF). The file is generated here; no data of theirs is bundled.
"""

import csv
import gzip
import json

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool.analyses import get as get_analysis
from mrrtool.cli import cli
from mrrtool.errors import BadInput, InvalidParameter
from mrrtool.io import read_log, read_raw, write_log
from mrrtool.io.csvlog import sniff_delimiter
from mrrtool.robot import load_robot, parse_robot

# the output recipe of record_configuration.xml: field name, number of values
RTDE_RECIPE = (
    ("timestamp", 1), ("target_q", 6), ("target_qd", 6), ("target_qdd", 6), ("target_current", 6),
    ("target_moment", 6), ("actual_q", 6), ("actual_qd", 6), ("actual_current", 6),
    ("joint_control_output", 6), ("actual_TCP_pose", 6), ("actual_TCP_speed", 6), ("actual_TCP_force", 6),
    ("target_TCP_pose", 6), ("target_TCP_speed", 6), ("actual_digital_input_bits", 1),
    ("joint_temperatures", 6), ("actual_execution_time", 1), ("robot_mode", 1), ("joint_mode", 6),
    ("safety_status", 1), ("actual_tool_accelerometer", 3), ("speed_scaling", 1), ("target_speed_fraction", 1),
    ("actual_momentum", 1), ("actual_main_voltage", 1), ("actual_robot_voltage", 1), ("actual_robot_current", 1),
    ("actual_joint_voltage", 6), ("actual_digital_output_bits", 1), ("runtime_state", 1),
    ("joint_position_deviation_ratio", 1),
)
INTEGER_FIELDS = {"actual_digital_input_bits", "robot_mode", "joint_mode", "safety_status",
                  "actual_digital_output_bits", "runtime_state"}
UR_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
             "wrist_3_joint")
UR_PATTERNS = ("actual_q_{i}:q", "actual_qd_{i}:dq", "target_moment_{i}:tau_cmd", "target_q_{i}:q_des")


def robot_text(names) -> str:
    joint = ("[[joints]]\nname = {name!r}\ngear_ratio = 100\nrotor_inertia = 1e-5\ntorque_limit = 2.0\n"
             "position_limits = [-6.3, 6.3]\n[joints.friction]\nB = 0.1\nFc = 0.1\nFs = 0.1\nFtau = 50\n")
    return 'name = "ur-like"\n' + "".join(joint.format(name=n).replace("'", '"') for n in names)


def rtde_header() -> list[str]:
    return [name if size == 1 else f"{name}_{k}" for name, size in RTDE_RECIPE for k in range(size)]


def rtde_file(path, n: int = 200, seed: int = 5):
    """A record.py-shaped file at 125 Hz; returns ``{column: values}`` as written (floats exact)."""
    rng = np.random.default_rng(seed)
    values = {}
    for name, size in RTDE_RECIPE:
        for k in range(size):
            column = name if size == 1 else f"{name}_{k}"
            if name == "timestamp":
                values[column] = 8123.456 + np.arange(n) * 0.008
            elif name in INTEGER_FIELDS:
                values[column] = rng.integers(0, 2**40 if "bits" in name else 300, size=n)
            else:
                values[column] = rng.normal(size=n) * 10.0 ** rng.integers(-4, 3)
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, delimiter=" ")
        writer.writerow(list(values))
        for k in range(n):
            writer.writerow([int(v[k]) if v.dtype.kind == "i" else float(v[k]) for v in values.values()])
    return values


def stack(values, prefix: str) -> np.ndarray:
    return np.column_stack([values[f"{prefix}_{k}"] for k in range(6)])


def run(*args, input=None):
    return CliRunner().invoke(cli, [str(a) for a in args], input=input)


def one_line(result) -> str:
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    return lines[0]


@pytest.fixture
def rtde(tmp_path):
    path = tmp_path / "robot_data.csv"
    return path, rtde_file(path)


def test_rtde_record_file_is_what_the_recipe_makes(rtde):
    path, _ = rtde
    head = path.read_bytes().split(b"\r\n", 1)[0].decode()
    assert head.split(" ") == rtde_header()
    assert head.startswith("timestamp target_q_0 target_q_1") and " actual_q_5 actual_qd_0 " in head
    assert sniff_delimiter(head) == " "


def test_rtde_file_reads_with_column_patterns_exactly(rtde):
    path, values = rtde
    log = read_log(path, columns=UR_PATTERNS)
    assert log.joint_names == tuple(f"joint{k}" for k in range(1, 7))
    assert np.array_equal(log.q, stack(values, "actual_q"))
    assert np.array_equal(log.dq, stack(values, "actual_qd"))
    assert np.array_equal(log.tau_cmd, stack(values, "target_moment"))
    assert np.array_equal(log.q_des, stack(values, "target_q"))
    ts = values["timestamp"]
    assert np.array_equal(log.t, ts - ts[0])
    assert log.meta["format"] == "plain-csv"
    assert log.meta["joint_columns"]["joint1"] == {"q": "actual_q_0", "dq": "actual_qd_0",
                                                   "tau_cmd": "target_moment_0", "q_des": "target_q_0"}
    assert log.meta["reader_notes"] == ["columns separated by spaces (told by the header line)"]


def test_rtde_joints_take_the_robots_names_in_its_order(rtde, tmp_path):
    path, values = rtde
    robot = parse_robot(robot_text(UR_JOINTS))
    log = read_log(path, robot, columns=UR_PATTERNS[:2])
    assert log.joint_names == UR_JOINTS
    assert np.array_equal(log.q, stack(values, "actual_q"))
    assert log.meta["joint_columns"]["wrist_3_joint"] == {"q": "actual_q_5", "dq": "actual_qd_5"}
    # an explicit JOINT:SIGNAL mapping wins over the pattern for that joint and signal
    fixed = read_log(path, robot, topics={"elbow_joint:q": "target_q_2"}, columns=UR_PATTERNS[:2])
    expect = stack(values, "actual_q")
    expect[:, 2] = values["target_q_2"]
    assert np.array_equal(fixed.q, expect) and np.array_equal(fixed.dq, stack(values, "actual_qd"))


def test_rtde_file_through_the_command_line(rtde, tmp_path):
    path, values = rtde
    robot = tmp_path / "ur.toml"
    robot.write_text(robot_text(UR_JOINTS))
    out = tmp_path / "canonical.csv"
    result = run("convert", path, out, "--robot", robot, *(f"--columns={p}" for p in UR_PATTERNS))
    assert result.exit_code == 0, result.output
    assert "robot_data.csv: columns separated by spaces (told by the header line)" in result.output
    back = read_log(out)
    assert back.joint_names == UR_JOINTS
    assert np.array_equal(back.q, stack(values, "actual_q"))
    assert np.array_equal(back.tau_cmd, stack(values, "target_moment"))
    listed = run("inspect", path, "--json")
    assert listed.exit_code == 0, listed.output
    doc = json.loads(listed.stdout)
    assert doc["format"] == "plain-csv" and len(doc["topics"]) == len(rtde_header()) - 1


def test_rtde_file_on_stdin_reads_the_same(rtde):
    path, values = rtde
    out = run("convert", "-", "-", "--columns", "actual_q_{i}:q", input=path.read_bytes())
    assert out.exit_code == 0, out.output
    header, first = out.stdout.splitlines()[:2]
    assert header == "time," + ",".join(f"joint{k}/q" for k in range(1, 7))
    assert [float(x) for x in first.split(",")[1:]] == [values[f"actual_q_{k}"][0] for k in range(6)]


def test_friction_identification_runs_on_an_rtde_shaped_file(tmp_path):
    """A simulated 2-joint sweep written as record.py writes: the CLI and ``run_on`` agree."""
    from mrrtool.sim.scenarios import friction_sweep

    robot = load_robot("mrr-2link")
    log = friction_sweep(robot, ("j1", "j2"), seed=1, duration=12.0)
    path = tmp_path / "sweep.csv"
    cols = {"timestamp": log.t + 100.0}
    for name, signal in (("actual_q", "q"), ("actual_qd", "dq"), ("target_moment", "tau_cmd"),
                         ("joint_torque", "tau_s")):
        for k in range(2):
            cols[f"{name}_{k}"] = getattr(log, signal)[:, k]
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, delimiter=" ")
        writer.writerow(list(cols))
        writer.writerows(np.column_stack(list(cols.values())).tolist())
    patterns = ("actual_q_{i}:q", "actual_qd_{i}:dq", "target_moment_{i}:tau_cmd", "joint_torque_{i}:tau_s")
    out = run("identify-friction", path, "--robot", "mrr-2link", "--json", *(f"--columns={p}" for p in patterns))
    assert out.exit_code == 0, out.output
    cli_fit = json.loads(out.stdout)
    fit = get_analysis("identify-friction").run_on(str(path), "mrr-2link", columns=patterns)
    assert [j["name"] for j in cli_fit["joints"]] == [j.name for j in fit.joints] == ["j1", "j2"]
    assert [(j["B"], j["Fc"]) for j in cli_fit["joints"]] == [(j.value("B"), j.value("Fc")) for j in fit.joints]


def test_seven_joints_take_three_patterns_instead_of_21_mappings(tmp_path):
    rng = np.random.default_rng(11)
    n = 40
    signals = {"pos": "q", "vel": "dq", "tau": "tau_s"}
    values = {f"{p}{k}": rng.normal(size=n) for p in signals for k in range(1, 8)}
    path = tmp_path / "arm.csv"
    with open(path, "w") as fh:
        fh.write("time," + ",".join(values) + "\n")
        for r in range(n):
            fh.write(repr(r * 0.001) + "," + ",".join(repr(float(v[r])) for v in values.values()) + "\n")
    log = read_log(path, columns=[f"{p}{{i}}:{s}" for p, s in signals.items()])
    assert log.joint_names == tuple(f"joint{k}" for k in range(1, 8))  # 1-based: pos1 is joint1
    for p, s in signals.items():
        assert np.array_equal(getattr(log, s), np.column_stack([values[f"{p}{k}"] for k in range(1, 8)]))
    panda = parse_robot(robot_text([f"panda_joint{k}" for k in range(1, 8)]))
    named = read_log(path, panda, columns=["pos{i}:q"])
    assert named.joint_names == panda.joint_names and np.array_equal(named.q[:, 0], values["pos1"])


def test_joint_placeholder_takes_the_robots_joint_names(tmp_path):
    rng = np.random.default_rng(2)
    n = 30
    values = {f"{j}_{f}": rng.normal(size=n) for f in ("pos", "vel") for j in ("elbow", "shoulder")}
    values["elbow_temp"] = rng.normal(size=n)
    path = tmp_path / "named.csv"
    path.write_text("t;" + ";".join(values) + "\n" + "".join(
        repr(r * 0.01) + ";" + ";".join(repr(float(v[r])) for v in values.values()) + "\n" for r in range(n)))
    robot = parse_robot(robot_text(["shoulder", "elbow", "wrist"]))
    log = read_log(path, robot, columns=["{joint}_pos:q", "{joint}_vel:dq"])
    assert log.joint_names == ("shoulder", "elbow")  # the robot's order, a subset of its joints
    assert np.array_equal(log.q, np.column_stack([values["shoulder_pos"], values["elbow_pos"]]))
    bare = read_log(path, columns=["{joint}_pos:q"])  # without a robot: any name, in column order
    assert bare.joint_names == ("elbow", "shoulder")


@pytest.mark.parametrize("sep", [";", "\t"])
def test_semicolon_and_tab_files_read_exactly(tmp_path, sep):
    rng = np.random.default_rng(4)
    n = 64
    values = {f"q_{k}": rng.normal(size=n) * 1e3 for k in range(3)} | {f"dq_{k}": rng.normal(size=n) for k in range(3)}
    t = 1.7e9 + np.arange(n) * 0.002
    path = tmp_path / "export.csv"
    path.write_text(sep.join(["timestamp", *values]) + "\n" + "".join(
        sep.join([repr(float(t[r])), *(repr(float(v[r])) for v in values.values())]) + "\n" for r in range(n)))
    log = read_log(path, columns=["q_{i}:q", "dq_{i}:dq"])
    assert log.joint_names == ("joint1", "joint2", "joint3")  # 0-based: q_0 is joint1
    assert np.array_equal(log.q, np.column_stack([values[f"q_{k}"] for k in range(3)]))
    assert np.array_equal(log.dq, np.column_stack([values[f"dq_{k}"] for k in range(3)]))
    assert np.array_equal(log.t, t - t[0])
    name = {";": "semicolons", "\t": "tabs"}[sep]
    assert log.meta["reader_notes"] == [f"columns separated by {name} (told by the header line)"]


@pytest.mark.parametrize("sep", [";", "\t", " "])
def test_canonical_file_with_another_delimiter_reads_exactly(tmp_path, full_log, sep):
    """The block parser takes the sniffed delimiter too."""
    text = write_log(full_log, tmp_path / "log.csv").read_text()
    other = tmp_path / "other.csv"
    other.write_text(text.replace(",", sep))
    back = read_log(other)
    for signal in ("q", "dq", "tau_cmd", "tau_s", "q_des", "mode", "base", "wrench"):
        assert np.array_equal(getattr(back, signal), getattr(full_log, signal)), signal
    assert np.array_equal(back.t, full_log.t)


@pytest.mark.parametrize("name", ["log.csv", "log.csv.gz"])
def test_byte_order_mark_is_skipped(tmp_path, full_log, name):
    canonical = write_log(full_log, tmp_path / name)
    raw = canonical.read_bytes()
    body = gzip.decompress(raw) if name.endswith(".gz") else raw
    marked = tmp_path / ("marked" + name[3:])
    marked.write_bytes(gzip.compress(b"\xef\xbb\xbf" + body, mtime=0) if name.endswith(".gz") else b"\xef\xbb\xbf" + body)
    back = read_log(marked)
    assert np.array_equal(back.q, full_log.q) and np.array_equal(back.t, full_log.t)
    assert back.joint_names == full_log.joint_names


def test_byte_order_mark_before_a_plain_header_and_an_mrrtool_line(tmp_path, rtde):
    path, values = rtde
    marked = tmp_path / "marked.csv"
    marked.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    log = read_log(marked, columns=["actual_q_{i}:q"])
    assert np.array_equal(log.q, stack(values, "actual_q"))
    old = tmp_path / "old.csv"
    old.write_bytes(b'\xef\xbb\xbf# mrrtool {"format": "mrrtool-csv/1", "t0_ns": 42}\ntime,j1/q\n0.0,1.5\n0.5,2.5\n')
    back = read_log(old)
    assert back.t0_ns == 42 and back.q[:, 0].tolist() == [1.5, 2.5]


def test_comma_file_whose_names_hold_spaces_stays_comma(tmp_path):
    path = tmp_path / "names.csv"
    path.write_text("time,joint 1 pos;x,joint 2 pos\n0.0,1.0,2.0\n0.1,3.0,4.0\n")
    log = read_log(path, columns=["joint {i} pos:q"])
    assert log.q.tolist() == [[2.0], [4.0]] and log.joint_names == ("joint2",)
    assert "reader_notes" not in log.meta


def test_sniffer_reads_quoted_names_and_falls_back_to_a_comma():
    assert sniff_delimiter(b'time "a,b" c\r\n') == " "
    assert sniff_delimiter('"t;x"\t"q"') == "\t"
    assert sniff_delimiter(b"time\n") == ","


# ------------------------------------------------------------------------------------------
# errors: one line each, exit 2 for a pattern of the wrong form, exit 3 for a file it does not fit
# ------------------------------------------------------------------------------------------
def ur_columns(*patterns):
    return [a for p in patterns for a in ("--columns", p)]


def test_pattern_matching_nothing_is_exit_3_listing_the_columns(rtde):
    path, _ = rtde
    out = run("convert", path, "-", *ur_columns("actual_q_{i}:q", "actual_qdd_{i}:dq"))
    assert out.exit_code == 3
    line = one_line(out)
    assert "robot_data.csv: column pattern actual_qdd_{i}:dq matches no column; columns are ['target_q_0'" in line
    assert "... (" in line  # the RTDE file has more columns than are listed


def test_patterns_matching_unequal_counts_are_exit_3_naming_each(tmp_path):
    path = tmp_path / "short.csv"
    path.write_text("timestamp " + " ".join([f"actual_q_{k}" for k in range(6)] + [f"actual_current_{k}" for k in range(5)])
                    + "\n" + "\n".join(" ".join([str(r)] + ["0.5"] * 11) for r in range(3)) + "\n")
    out = run("convert", path, "-", *ur_columns("actual_q_{i}:q", "actual_current_{i}:tau_cmd"))
    assert out.exit_code == 3
    assert one_line(out).endswith(
        "short.csv: column patterns match different joints: actual_q_{i}:q matches 6 columns (actual_q_0, "
        "actual_q_1, actual_q_2, actual_q_3, actual_q_4, actual_q_5); actual_current_{i}:tau_cmd matches 5 columns "
        "(actual_current_0, actual_current_1, actual_current_2, actual_current_3, actual_current_4); every pattern "
        "must match one column per joint")


def test_index_beyond_the_robot_and_a_repeated_index_are_exit_3(rtde, tmp_path):
    path, _ = rtde
    robot = tmp_path / "five.toml"
    robot.write_text(robot_text(UR_JOINTS[:5]))
    out = run("convert", path, "-", "--robot", robot, *ur_columns("actual_q_{i}:q"))
    assert out.exit_code == 3
    assert "column pattern actual_q_{i}:q matches actual_q_5, joint 6 (0-based index 5), but the robot has 5 joints" \
        in one_line(out)
    twice = tmp_path / "twice.csv"
    twice.write_text("t,q1,q01\n0,1,2\n1,3,4\n")
    again = run("convert", twice, "-", *ur_columns("q{i}:q"))
    assert again.exit_code == 3 and "column pattern q{i}:q matches q1 and q01, both for index 1" in one_line(again)
    named = run("convert", path, "-", "--robot", robot, *ur_columns("{joint}_q:q"))
    assert named.exit_code == 3
    assert "column pattern {joint}_q:q matches no column naming a joint of the robot (shoulder_pan_joint" in one_line(named)


@pytest.mark.parametrize("pattern, words", [
    ("actual_q_", "--columns actual_q_: expected PATTERN:SIGNAL with {i} or {joint}"),
    ("actual_q_:q", "--columns actual_q_:q: no placeholder; a pattern holds exactly one of {i}"),
    ("q_{i}_{i}:q", "--columns q_{i}_{i}:q: 2 placeholders"),
    ("q_{n}:q", "--columns q_{n}:q: unknown placeholder {n}"),
    ("q_{i}:speed", "--columns q_{i}:speed: 'speed' is not a joint signal; expected one of q, dq"),
])
def test_pattern_of_the_wrong_form_is_exit_2(rtde, pattern, words):
    out = run("convert", rtde[0], "-", "--columns", pattern)
    assert out.exit_code == 2 and words in one_line(out)


def test_two_patterns_for_one_signal_and_a_pattern_for_another_format_are_exit_2(rtde, tmp_path, full_log):
    path, _ = rtde
    out = run("convert", path, "-", *ur_columns("actual_q_{i}:q", "target_q_{i}:q"))
    assert out.exit_code == 2
    assert "--columns target_q_{i}:q: q is already mapped by actual_q_{i}:q; give one pattern per signal" in one_line(out)
    canonical = write_log(full_log, tmp_path / "canonical.csv")
    other = run("convert", canonical, "-", *ur_columns("j{i}/q:q"))
    assert other.exit_code == 2
    assert "a column pattern maps the columns of a plain CSV file; " in one_line(other)
    bag = write_log(full_log, tmp_path / "log.bag")
    with pytest.raises(InvalidParameter, match=r"log.bag is a ros1 log"):
        read_raw(bag, columns=["q_{i}:q"])


def test_patterns_and_named_joints_must_give_every_joint_the_same_signals(rtde):
    path, _ = rtde
    with pytest.raises(InvalidParameter, match="joint1 maps q, dq; .*joint6 maps q, dq; extra maps q"):
        read_log(path, topics={"extra:q": "target_q_0"}, columns=["actual_q_{i}:q", "actual_qd_{i}:dq"])


def test_space_file_with_a_short_row_names_the_row(tmp_path):
    path = tmp_path / "cut.csv"
    path.write_text("timestamp actual_q_0 actual_q_1\n0.0 1.0 2.0\n0.008 1.5\n")
    with pytest.raises(BadInput, match=r"cut.csv: row 3: 2 fields, expected 3 as in the header"):
        read_log(path, columns=["actual_q_{i}:q"])


def test_no_time_column_names_the_delimiter(tmp_path):
    path = tmp_path / "notime.csv"
    path.write_text("stamp;q_0\n0;1\n")
    with pytest.raises(BadInput, match=r"no time column; expected one of time, __time, %time, t, timestamp, "
                                       r"found \['stamp', 'q_0'\] \(columns separated by semicolons"):
        read_log(path)
