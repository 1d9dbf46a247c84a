"""estimate-door refuses a grasp path that is not a circular arc (a line, an L-shape, a random walk)
unless forced, and says why; a real arc passes with its figures in the JSON."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from door_poses import RADIUS, grasp_track
from scipy.spatial.transform import Rotation
from tf_logs import Motion, write_tf_log

from mrrtool.cli import cli
from mrrtool.door.arc_check import NOISE_FACTOR, check_arc, path_noise
from mrrtool.door.estimation import estimate_door_from_poses, fit_circle_geometric
from mrrtool.errors import ModelMismatch
from mrrtool.robot import load_robot

ROBOT = load_robot("mobile-mrr")
T0 = 1_700_000_000_000_000_000


def _l_shape(n=2000, noise=2e-4, turn_deg=93.0, seed=1):
    """A base driving 1 m, turning ``turn_deg`` and driving 1 m more (a mobile robot's odometry)."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 2.0, n)
    first = np.column_stack([np.minimum(s, 1.0), np.zeros(n)])
    turn = math.radians(turn_deg)
    second = np.maximum(s - 1.0, 0.0)[:, None] * np.array([math.cos(turn), math.sin(turn)])
    return first + second + rng.normal(0.0, noise, (n, 2))


def _poses(xy, z=0.4):
    n = len(xy)
    return np.linspace(0.0, 20.0, n), np.column_stack([xy, np.full(n, z)])


def test_path_noise_reads_the_noise_of_a_smooth_path():
    t, pos, _ = grasp_track(noise=1e-3, seed=3)
    assert path_noise(pos[:, :2]) == pytest.approx(1e-3, rel=0.1)
    assert path_noise(grasp_track(noise=0.0)[1][:, :2]) < 1e-6


def test_a_noisy_arc_passes_with_its_figures():
    t, pos, rot = grasp_track(noise=1e-3, seed=4)
    est = estimate_door_from_poses(t, pos, rot, ROBOT)
    check = est.to_dict()["arc_check"]
    assert check["arc"] and check["problem"] is None and not est.forced
    assert check["rms_m"] <= NOISE_FACTOR * check["noise_m"] and check["noise_m"] == pytest.approx(1e-3, rel=0.15)
    assert abs(est.radius - RADIUS) < 8e-3


@pytest.mark.parametrize("shape, what", [
    (_l_shape(), "not a circular arc"),
    (np.cumsum(np.random.default_rng(7).normal(0.0, 2e-3, (2000, 2)), axis=0), "not a circular arc"),
    (np.column_stack([np.linspace(0.0, 0.3, 2000), np.zeros(2000)]) + np.random.default_rng(2).normal(0, 3e-4, (2000, 2)),
     "no better than a straight line"),
])
def test_a_path_that_is_not_an_arc_is_refused_and_forced_on_request(shape, what):
    t, pos = _poses(shape)
    with pytest.raises(ModelMismatch, match=what) as err:
        estimate_door_from_poses(t, pos, None, ROBOT)
    assert "force=True gives the numbers anyway" in str(err.value)
    forced = estimate_door_from_poses(t, pos, None, ROBOT, force=True)
    assert forced.forced and forced.to_dict()["forced"] and not forced.arc_check.ok
    assert any(w.startswith("forced: ") for w in forced.warnings)


def test_the_l_shape_figures_are_what_a_user_sees():
    xy = _l_shape()
    cx, cy, r = fit_circle_geometric(xy)
    check = check_arc(xy, cx, cy, r)
    assert check.rms > 0.05 and check.noise == pytest.approx(2e-4, rel=0.2) and not check.ok


def test_the_command_refuses_an_l_shaped_tf_path_with_exit_4_and_force_answers(tmp_path):
    xy = _l_shape(n=1500)
    t_ns = T0 + np.rint(np.linspace(0.0, 15.0, len(xy)) * 1e9).astype(np.int64)
    motion = Motion("odom", "base_link", t_ns, np.column_stack([xy, np.zeros(len(xy))]),
                    Rotation.from_euler("z", np.zeros((len(xy), 1))))
    path = tmp_path / "drive.bag"
    write_tf_log(path, "ros1", tf=[motion], static=[], poses={}, joint_t_ns=t_ns[::10])
    args = ["estimate-door", str(path), "--ee-frame", "base_link", "--base-frame", "odom", "--json"]
    refused = CliRunner().invoke(cli, args)
    assert refused.exit_code == 4 and not refused.stdout
    message = refused.stderr.strip()
    assert len(message.splitlines()) == 1 and "not a circular arc" in message and "--force gives the numbers" in message
    forced = CliRunner().invoke(cli, [*args, "--force"])
    assert forced.exit_code == 0, forced.output
    doc = json.loads(forced.stdout)
    assert doc["forced"] is True and doc["arc_check"]["arc"] is False and doc["arc_check"]["rms_m"] > 0.05
