"""Push doors end to end (thesis sec. 6.1.1, 6.1.2) and the estimation push released by what the robot measures.

A push door has its frame stop on the robot's side (``DoorModel.opens``): the direction trials must
find ``push`` there and ``pull`` on a pull door; the robot then pushes the door open for the
estimation, estimates it, and refuses to plan (the thesis's method pulls doors open).
"""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.errors import BadInput, InvalidParameter
from mrrtool.experiments.door_task import (
    DoorTaskConfig,
    PushDoorRefused,
    _GraspChain,
    _push_settings,
    _set_up,
    door_task_comparison,
    run_door_task,
)
from mrrtool.io import read_log
from mrrtool.kinematics import wrist_direction
from mrrtool.log import MODE_TORQUE
from mrrtool.schema import check, load_schema


def _refused(**options) -> PushDoorRefused:
    with pytest.raises(PushDoorRefused) as info:
        run_door_task(door_opens="push", **options)
    return info.value


def _release(log):
    """Index of the first sample of the estimation phase after J2's push is released (its
    torque-mode command back to its gravity load), and the phase's first sample."""
    t0, t1 = log.meta["phases"]["estimation"]
    est = np.flatnonzero((log.t >= t0) & (log.t <= t1))
    cmd = log.tau_cmd[est, 1]
    assert np.all(log.mode[est, 1] == MODE_TORQUE)
    pushed = np.flatnonzero(np.abs(cmd - cmd[0]) > 1e-9)
    assert pushed.size, "J2 never pushed"
    after = pushed[-1] + 1
    assert after < len(est) and np.all(np.abs(cmd[after:] - cmd[0]) < 1e-9), "the push was not released"
    return int(est[after]), int(est[0])


def test_cli_push_door_found_by_the_trials_estimated_and_refused(tmp_path):
    """simulate door-task on a push door: the trials find push, the estimation opening is pushed,
    the log of those phases is written, one line and exit 3 refuse the plan; estimate-door reads
    push with the trials' force build-up and recovers the door."""
    out = tmp_path / "push.csv"
    runner = CliRunner()
    res = runner.invoke(cli, ["simulate", "door-task", "-o", str(out), "--door-opens", "push", "--unknown-direction"])
    assert res.exit_code == 3, res.output
    errors = [ln for ln in res.stderr.splitlines() if ln.startswith("mrrtool: error")]
    assert len(errors) == 1 and "opens by pushing" in errors[0] and "pulls doors open" in errors[0]
    assert "Traceback" not in res.output
    log = read_log(out)
    assert set(log.meta["phases"]) == {"direction_trials", "estimation"}
    assert log.t[-1] == pytest.approx(log.meta["phases"]["estimation"][1], abs=0.01)
    assert log.truth["door_opens"] == "push" and log.truth["success"] is False
    door = log.truth["door_angle"]
    # pushed open; pulled only into the frame stop's compliance (0.1 deg)
    assert math.degrees(door.min()) < -11.5 and math.degrees(door.max()) < 0.2
    res = runner.invoke(cli, ["estimate-door", str(out), "--json"])
    assert res.exit_code == 0, res.output
    est = json.loads(res.stdout)
    assert check(est, load_schema(est["schema"])) == []  # the closed schema lists opening_direction
    found = est["opening_direction"]
    assert found["direction"] == "push"
    push, pull = (t["force_buildup_n"] for t in found["trials"])
    assert [t["direction"] for t in found["trials"]] == ["push", "pull"]
    assert pull > 1.5 * push  # the pull presses the door into its frame: 45.6 N against 18.1 N measured (seed 0)
    assert est["radius_m"] == pytest.approx(0.84, abs=2e-3)
    assert est["hinge_in_base_m"] == pytest.approx(log.truth["hinge"], abs=2e-3)
    assert est["arc_deg"] == pytest.approx(12.0, abs=0.5)
    # a pushed knob sweeps cw with the hinge on the right: the side follows from the sweep and the trials
    assert (est["hinge_side"], est["opens"], est["opening_sense"]) == (log.truth["hinge_side"], "push", "cw")
    assert est["base_pose_in_door_frame"][:2] == pytest.approx(log.truth["base_start"][:2], abs=5e-3)
    assert est["door_angle_end_deg"] == pytest.approx(-est["arc_deg"], abs=0.1)
    path = tmp_path / "path.csv"
    res = runner.invoke(cli, ["plan-path", "-", "-o", str(path)], input=json.dumps(est))
    assert res.exit_code == 3 and "opens by pushing" in res.stderr and not path.exists(), res.output


@pytest.mark.slow
def test_cli_pull_door_found_by_the_trials(tmp_path):
    """The same trials on the default pull door find pull, and the task opens the door."""
    out = tmp_path / "pull.csv"
    runner = CliRunner()
    res = runner.invoke(cli, ["simulate", "door-task", "-o", str(out), "--door-opens", "pull", "--unknown-direction",
                              "--open-angle-deg", "15"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(cli, ["estimate-door", str(out), "--json"])
    assert res.exit_code == 0, res.output
    found = json.loads(res.stdout)["opening_direction"]
    assert found["direction"] == "pull"
    push, pull = (t["force_buildup_n"] for t in found["trials"])
    assert push > 1.5 * pull
    assert read_log(out).truth["success"] is True


def test_a_push_door_told_is_pushed_without_trials():
    """Without the trials the robot is given the direction: it pushes the door open straight away."""
    refused = _refused(noise="none")
    assert "given" in str(refused) and "direction_trials" not in refused.log.meta
    assert math.degrees(refused.log.truth["door_angle"].min()) == pytest.approx(-12.0, abs=0.5)
    assert refused.estimate.radius == pytest.approx(0.84, abs=1e-3)


def test_the_push_is_released_by_the_door_angle_the_encoders_show():
    """The estimation push stops when the wrist's yaw read from the five encoders has turned the
    estimation angle, whatever the true door: on a 0.84 m and a 0.60 m door the release comes at
    12 deg of the measured yaw while J2 has travelled different angles. (4 s to open: the folded
    arm's chain breaks away late, and at 3 s the estimation ends at 11.7 deg before the release.)"""
    travels = []
    for radius in (0.84, 0.60):
        log = _refused(radius=radius, noise="none", estimation_time=4.0).log
        k, k0 = _release(log)
        yaw = wrist_direction(log.q)
        seen = abs(yaw[k - 1] - yaw[k0])  # the reading the release was decided on (one sample back)
        assert math.degrees(seen) == pytest.approx(12.0, abs=0.05)
        assert math.degrees(abs(log.truth["door_angle"][k - 1] - log.truth["door_angle"][k0])) == pytest.approx(
            12.0, abs=0.1)
        travels.append(abs(log.q[k - 1, 1] - log.q[k0, 1]))
    assert abs(travels[0] - travels[1]) > math.radians(1.0), travels  # J2's travel follows the door, not a set value


def test_the_push_settings_hold_no_truth():
    """The robot's push (``_push_settings``) is the same on doors of another radius, friction or
    knob height: it is set by what the robot wants to see (the estimation angle), not by the true
    chain's travel."""
    settings = []
    for kw in ({}, {"radius": 0.60}, {"hinge_friction": 4.0}, {"knob_height": 0.45}):
        cfg = DoorTaskConfig(noise="none", **kw)
        task = _set_up("mobile-mrr", cfg)
        settings.append(_push_settings(_GraspChain.solve(task, cfg), cfg, 0.1, "pull"))
    for s in settings[1:]:
        np.testing.assert_array_equal(s, settings[0])
    assert settings[0][3] == pytest.approx(math.radians(12.0))


def test_push_door_refusals_and_options(tmp_path):
    with pytest.raises(InvalidParameter, match="door_opens"):
        DoorTaskConfig(door_opens="sideways")
    with pytest.raises(BadInput, match="opens by pushing"):
        door_task_comparison(config=DoorTaskConfig(door_opens="push", noise="none"))
    out = tmp_path / "never.csv"
    res = CliRunner().invoke(cli, ["simulate", "door-task", "-o", str(out), "--door-opens", "sideways"])
    assert res.exit_code == 2 and "sideways" in res.output and not out.exists()
