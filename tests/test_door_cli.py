"""estimate-door on the command line: synthetic joint logs with a known door (CSV), --json."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from door_logs import synth_log

from mrrtool.cli import cli
from mrrtool.io import write_log


@pytest.fixture()
def door_log(tmp_path):
    log = synth_log(q_noise=5e-5, seed=3, duration=4.0, pre=1.0, n=800, phases={"estimation": [1.0, 4.0]})
    path = tmp_path / "door.csv"
    write_log(log, path)
    return path


def _run(args):
    res = CliRunner().invoke(cli, args)
    return res


def test_estimate_door_json_matches_truth(door_log, tmp_path):
    res = _run(["estimate-door", str(door_log), "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["schema"] == "mrrtool.door/1" and d["method"] == "geometric"
    assert d["radius_m"] == pytest.approx(0.84, abs=3e-3)
    assert d["knob_height_m"] == pytest.approx(0.40, abs=1e-3)
    np.testing.assert_allclose(d["hinge_in_base_m"], [1.11, -0.84], atol=5e-3)
    np.testing.assert_allclose(d["base_in_door_frame_m"], [0.84, 0.81], atol=5e-3)
    assert d["theta3d_rad"] == pytest.approx(-d["theta2d_rad"])
    assert d["hinge_side"] == "right" and d["opening_sense"] == "ccw"
    assert d["window_s"][0] >= 1.0  # the log's estimation phase
    assert d["arc_deg"] == pytest.approx(12.0, abs=0.3)
    for key in ("radius_m", "knob_height_m", "hinge_in_base_x_m", "hinge_in_base_y_m"):
        lo, hi = d["ci95"][key]
        assert lo < hi
    assert d["ci95"]["radius_m"][0] < 0.84 < d["ci95"]["radius_m"][1]
    assert d["inputs"][0]["sha256"]


def test_kasa_method_and_window_option(door_log):
    res = _run(["estimate-door", str(door_log), "--method", "kasa", "--fit", "position", "--window", "2.0:", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["method"] == "kasa" and d["window_s"][0] >= 2.0
    assert "kasa" in res.stderr


def test_strict_short_arc_exits_4_naming_degrees(tmp_path):
    log = synth_log(arc_deg=3.0, q_noise=3e-4, seed=2)
    path = tmp_path / "short.csv"
    write_log(log, path)
    res = _run(["estimate-door", str(path), "--fit", "position", "--max-radius-sigma", "0.002", "--strict"])
    assert res.exit_code == 4
    assert "too short" in res.stderr and "deg more" in res.stderr
    relaxed = _run(["estimate-door", str(path), "--fit", "position", "--max-radius-sigma", "0.002"])
    assert relaxed.exit_code == 0 and "warning" in relaxed.stderr


def test_human_output_and_plot(door_log, tmp_path):
    png = tmp_path / "door.png"
    res = _run(["estimate-door", str(door_log), "--plot", str(png)])
    assert res.exit_code == 0, res.output
    assert "radius r" in res.stdout and "95%" in res.stdout
    assert png.exists() and png.stat().st_size > 1000


def test_plot_has_arc_circle_and_hinge(door_log):
    from mrrtool.door.estimation import estimate_door
    from mrrtool.io import read_log
    from mrrtool.plots.door import plot_door_estimate
    from mrrtool.robot import load_robot

    robot = load_robot("mobile-mrr")
    est = estimate_door(read_log(door_log, robot=robot), robot)
    ax = plot_door_estimate(est).axes[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert any("fitted circle" in s for s in labels) and "hinge" in labels
    assert any("knob samples" in s for s in labels)
    assert ax.get_xlabel().startswith("x_B")


def test_bad_inputs_exit_codes(tmp_path, door_log):
    assert _run(["estimate-door", str(door_log), "--window", "5:1"]).exit_code == 2
    assert _run(["estimate-door", str(door_log), "--window", "100:200"]).exit_code == 3
    assert _run(["estimate-door", str(tmp_path / "missing.csv")]).exit_code in (2, 3)


def test_non_finite_initial_door_angle_is_a_usage_error(door_log):
    assert _run(["estimate-door", str(door_log), "--initial-door-angle", "nan"]).exit_code == 2
