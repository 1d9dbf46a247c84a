"""identify-friction refuses a joint its model explains little of, naming what the rest follows
(gravity in a link-side torque, a load without tau_s), and answers when forced."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.errors import ModelMismatch
from mrrtool.friction import identify_friction
from mrrtool.friction.excitation import sweep_plan, synthetic_sweep
from mrrtool.io import write_log
from mrrtool.robot import load_robot

ROBOT = load_robot("mrr-2link")


def _sweep():
    return synthetic_sweep(ROBOT, plan=sweep_plan(ROBOT.joints[0], run_time=0.4), seed=3)


def _with_gravity(log, link_torque=20.0):
    """A link-side torque that also holds the link's weight, as a Panda's tau_J does (N·m)."""
    tau_s = log.tau_s.copy()
    tau_s[:, 0] += link_torque * np.cos(log.q[:, 0] + 0.3)
    return log.replace(tau_s=tau_s)


def test_a_clean_sweep_is_explained_and_not_forced():
    fit = identify_friction(_sweep(), ROBOT, joints=["j1"])
    assert not fit.forced and fit.joints[0].excitation["variance_explained"] > 0.9


def test_gravity_in_the_link_torque_is_named_and_refused():
    log = _with_gravity(_sweep())
    with pytest.raises(ModelMismatch, match="explains only") as err:
        identify_friction(log, ROBOT, joints=["j1"])
    assert "sin q and cos q" in str(err.value) and "gravity" in str(err.value)
    forced = identify_friction(log, ROBOT, joints=["j1"], force=True)
    joint = forced.joints[0]
    assert forced.forced and forced.to_dict()["forced"] is True
    assert joint.excitation["unexplained"]["cause"] == "gravity" and joint.excitation["unexplained"]["r2"] > 0.5


def test_the_command_exits_4_naming_the_cause_and_force_gives_the_fit(tmp_path):
    path = tmp_path / "gravity.csv"
    write_log(_with_gravity(_sweep()), path)
    refused = CliRunner().invoke(cli, ["identify-friction", str(path), "--joint", "j1", "--json"])
    assert refused.exit_code == 4 and not refused.stdout
    line = refused.stderr.strip().splitlines()[-1]
    assert "gravity" in line and "--force gives the numbers anyway" in line
    forced = CliRunner().invoke(cli, ["identify-friction", str(path), "--joint", "j1", "--json", "--force"])
    assert forced.exit_code == 0, forced.output
    assert json.loads(forced.stdout)["forced"] is True
