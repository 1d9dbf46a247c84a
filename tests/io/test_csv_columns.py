"""Named joints of plain CSV files: JOINT:SIGNAL=COLUMN mappings and a robot file's [columns]."""

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.errors import BadInput, InvalidParameter
from mrrtool.io import read_log
from mrrtool.robot import load_robot, parse_robot, robot_to_toml

ROBOT = """
name = "two-real-joints"
[[joints]]
name = "shoulder_lift"
gear_ratio = 100
rotor_inertia = 1e-5
torque_limit = 2.0
position_limits = [-3.0, 3.0]
[joints.friction]
B = 0.1
Fc = 0.1
Fs = 0.1
Ftau = 50
[[joints]]
name = "elbow"
gear_ratio = 100
rotor_inertia = 1e-5
torque_limit = 2.0
position_limits = [-3.0, 3.0]
[joints.friction]
B = 0.1
Fc = 0.1
Fs = 0.1
Ftau = 50
"""


@pytest.fixture
def plain(tmp_path):
    """A plain CSV with two joints' columns under names of the user's choosing, and its arrays."""
    rng = np.random.default_rng(3)
    n = 50
    t = np.arange(n) * 0.01 + 12.5
    cols = {"vel_elbow": rng.normal(size=n), "tq_elbow": rng.normal(size=n),
            "vel_lift": rng.normal(size=n), "tq_lift": rng.normal(size=n), "temp": rng.normal(size=n)}
    path = tmp_path / "plain.csv"
    with open(path, "w") as fh:
        fh.write("t," + ",".join(cols) + "\n")
        for k in range(n):
            fh.write(repr(float(t[k])) + "," + ",".join(repr(float(c[k])) for c in cols.values()) + "\n")
    return path, t, cols


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def test_named_mapping_gives_exactly_the_arrays_in_first_appearance_order(plain):
    path, t, cols = plain
    log = read_log(path, topics={"elbow:dq": "vel_elbow", "elbow:tau_s": "tq_elbow",
                                 "shoulder_lift:dq": "vel_lift", "shoulder_lift:tau_s": "tq_lift"})
    assert log.joint_names == ("elbow", "shoulder_lift")
    assert np.array_equal(log.dq, np.column_stack([cols["vel_elbow"], cols["vel_lift"]]))
    assert np.array_equal(log.tau_s, np.column_stack([cols["tq_elbow"], cols["tq_lift"]]))
    assert np.allclose(log.t, t - t[0], rtol=0, atol=1e-12)
    assert log.meta["joint_columns"]["elbow"] == {"dq": "vel_elbow", "tau_s": "tq_elbow"}


def test_robot_gives_the_joint_order_and_a_subset_of_its_joints_reads(plain):
    path, _, cols = plain
    robot = parse_robot(ROBOT)
    both = read_log(path, robot, topics={"elbow:dq": "vel_elbow", "shoulder_lift:dq": "vel_lift"})
    assert both.joint_names == ("shoulder_lift", "elbow")
    assert np.array_equal(both.dq, np.column_stack([cols["vel_lift"], cols["vel_elbow"]]))
    one = read_log(path, robot, topics={"elbow:dq": "vel_elbow"})
    assert one.joint_names == ("elbow",) and np.array_equal(one.dq[:, 0], cols["vel_elbow"])


def test_robot_file_columns_table_maps_and_topics_override_it(plain):
    path, _, cols = plain
    text = (ROBOT + '[columns.elbow]\ndq = "vel_elbow"\ntau_s = "tq_elbow"\n'
            '[columns."shoulder_lift"]\ndq = "temp"\ntau_s = "tq_lift"\n')
    robot = parse_robot(text)
    assert robot.columns == {"elbow": {"dq": "vel_elbow", "tau_s": "tq_elbow"},
                             "shoulder_lift": {"dq": "temp", "tau_s": "tq_lift"}}
    assert parse_robot(robot_to_toml(robot)).columns == robot.columns
    assert robot_to_toml(parse_robot(robot_to_toml(robot))) == robot_to_toml(robot)
    log = read_log(path, robot)
    assert np.array_equal(log.dq, np.column_stack([cols["temp"], cols["vel_elbow"]]))
    fixed = read_log(path, robot, topics={"shoulder_lift:dq": "vel_lift"})
    assert np.array_equal(fixed.dq[:, 0], cols["vel_lift"]) and np.array_equal(fixed.tau_s[:, 0], cols["tq_lift"])


def test_robot_file_columns_refused_naming_the_key():
    with pytest.raises(BadInput, match=r"\[columns\]: no joint 'wrist'.*\['shoulder_lift', 'elbow'\]"):
        parse_robot(ROBOT + '[columns.wrist]\ndq = "v"\n')
    with pytest.raises(BadInput, match=r"\[columns.elbow\]: key 'base' is not a joint signal"):
        parse_robot(ROBOT + '[columns.elbow]\nbase = "v"\n')
    with pytest.raises(BadInput, match="columns.elbow.dq must be a column name, got 3"):
        parse_robot(ROBOT + "[columns.elbow]\ndq = 3\n")


def test_unnamed_mapping_is_joint_j1_and_joins_named_ones(plain):
    path, _, cols = plain
    log = read_log(path, topics={"dq": "vel_lift", "elbow:dq": "vel_elbow"})
    assert log.joint_names == ("elbow", "j1")
    assert np.array_equal(log.dq, np.column_stack([cols["vel_elbow"], cols["vel_lift"]]))
    with pytest.raises(InvalidParameter, match="dq=vel_lift and j1:dq=temp both map joint j1's dq"):
        read_log(path, topics={"dq": "vel_lift", "j1:dq": "temp"})


def test_bad_mappings_are_one_line_errors_with_exit_codes(plain, tmp_path):
    path, _, _ = plain
    robot_file = tmp_path / "robot.toml"
    robot_file.write_text(ROBOT)
    absent = run("inspect", path, "--robot", robot_file, "--topic", "wrist:dq=vel_elbow")
    assert absent.exit_code == 3
    assert ("column mapping wrist:dq=vel_elbow names joint 'wrist', which the robot does not have; its joints "
            "are ['shoulder_lift', 'elbow']") in absent.output
    missing = run("inspect", path, "--topic", "elbow:dq=velocity")
    assert missing.exit_code == 3
    assert ("--topic elbow:dq=velocity: no such column; columns are ['vel_elbow', 'tq_elbow', 'vel_lift', "
            "'tq_lift', 'temp']") in missing.output and "plain.csv" in missing.output
    twice = run("inspect", path, "--topic", "elbow:dq=vel_elbow", "--topic", "elbow:dq=temp")
    assert twice.exit_code == 2 and "elbow:dq is already mapped (--topic elbow:dq=vel_elbow)" in twice.output
    uneven = run("inspect", path, "--topic", "elbow:dq=vel_elbow", "--topic", "elbow:tau_s=tq_elbow",
                 "--topic", "shoulder_lift:dq=vel_lift")
    assert uneven.exit_code == 2 and "elbow maps dq, tau_s; shoulder_lift maps dq" in uneven.output
    for out in (absent, missing, twice, uneven):
        assert len(out.output.strip().splitlines()) == 1 and "Traceback" not in out.output


def test_named_mapping_for_a_file_that_is_not_plain_csv_is_a_usage_error(external, tmp_path, full_log):
    bag = external / "plotjuggler-datasamples" / "fake_joint_state.bag"
    with pytest.raises(InvalidParameter, match="fake_joint_state.bag is a ros1 log"):
        read_log(bag, topics={"j1:dq": "vel"})
    from mrrtool.io import write_log

    canonical = write_log(full_log, tmp_path / "canonical.csv")
    with pytest.raises(InvalidParameter, match="canonical.csv is a csv log"):
        read_log(canonical, topics={"j1:dq": "j1/dq"})
    # a robot file's [columns] describe its plain CSV logs and leave other files alone
    robot = load_robot("mrr-2link")
    robot = parse_robot(robot_to_toml(robot) + '[columns.j1]\nq = "angle"\n')
    assert read_log(canonical, robot.for_joints(("j1", "j2"))).joint_names == ("j1", "j2")


def test_identify_friction_runs_on_named_columns_with_a_robot_of_real_names(tmp_path):
    """A log that names joint j2 only through the mapping identifies friction against the robot's j2."""
    from mrrtool.io import write_log
    from mrrtool.sim.scenarios import friction_sweep

    robot = load_robot("mrr-2link")
    log = friction_sweep(robot, ("j2",), seed=1, duration=20.0)
    canonical = write_log(log, tmp_path / "sweep.csv")
    lines = canonical.read_text().splitlines()
    header = lines[0].split(",")  # header first (the metadata is in the sidecar)
    keep = [header.index(c) for c in ("time", "j2/dq", "j2/tau_cmd", "j2/tau_s", "j2/q")]
    body = [",".join(row.split(",")[k] for k in keep) for row in lines[1:]]
    plain = tmp_path / "plain.csv"
    plain.write_text("stamp_s,speed,cmd,sensor,angle\n".replace("stamp_s", "time") + "\n".join(body) + "\n")
    out = run("identify-friction", plain, "--robot", "mrr-2link", "--json", "--topic", "j2:dq=speed",
              "--topic", "j2:tau_cmd=cmd", "--topic", "j2:tau_s=sensor", "--topic", "j2:q=angle")
    assert out.exit_code == 0, out.output
    assert '"j2"' in out.output and '"j1"' not in out.output
