"""plan-path on the command line: estimate-door --json | plan-path -, output formats, plot."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner
from door_logs import synth_log

from mrrtool.cli import cli
from mrrtool.io import write_log
from mrrtool.io.pathfile import read_path_bag, read_path_csv
from mrrtool.io.tum import read_tum


@pytest.fixture(scope="module")
def door_json(tmp_path_factory):
    d = tmp_path_factory.mktemp("door")
    log = d / "door.csv"
    write_log(synth_log(q_noise=5e-5, seed=3), log)
    res = CliRunner().invoke(cli, ["estimate-door", str(log), "--json"])
    assert res.exit_code == 0, res.output
    return res.stdout


def test_pipe_from_estimate_door_to_csv(door_json, tmp_path):
    out = tmp_path / "path.csv"
    res = CliRunner().invoke(cli, ["plan-path", "-", "-o", str(out), "--mc-runs", "30", "--json"], input=door_json)
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["schema"] == "mrrtool.path/1"
    assert summary["validation"]["all_valid"]
    assert summary["final_door_angle_deg"] == pytest.approx(90, abs=0.5)
    assert [m["tracking_error_m"] for m in summary["monte_carlo"]] == [0.02, 0.10]
    cols = read_path_csv(out)
    assert set(cols) >= {"time", "x", "y", "yaw", "v", "omega", "door_angle"}
    assert cols["time"].size == summary["n_samples"]
    assert math.degrees(cols["door_angle"][-1]) == pytest.approx(90, abs=0.5)
    assert out.read_text().startswith("time,x,y,yaw,v,omega,door_angle,q1,q4\n")  # "time" as in the logs
    side = json.loads((tmp_path / "path.csv.json").read_text())
    assert side["frame"] == "door" and side["theta3d_rad"] == pytest.approx(-side["theta2d_rad"])


def test_open_angle_and_csv_on_stdout(door_json):
    res = CliRunner().invoke(cli, ["plan-path", "-", "--open-angle", "60", "--mc-runs", "0", "-o", "-"], input=door_json)
    assert res.exit_code == 0, res.output
    lines = res.stdout.splitlines()
    assert lines[0].startswith("time,x,y,yaw,v,omega")
    last = np.array(lines[-1].split(","), dtype=float)
    assert math.degrees(last[6]) == pytest.approx(60, abs=0.5)


@pytest.mark.parametrize("ext", ["mcap", "bag", "json", "tum"])
def test_path_formats_round_trip(door_json, tmp_path, ext):
    door = tmp_path / "door.json"
    door.write_text(door_json)
    out = tmp_path / f"path.{ext}"
    csv = tmp_path / "path.csv"
    for target in (out, csv):
        res = CliRunner().invoke(cli, ["plan-path", str(door), "--mc-runs", "0", "-o", str(target)])
        assert res.exit_code == 0, res.output
    ref = read_path_csv(csv)
    if ext == "json":
        got = json.loads(out.read_text())["samples"]
        got = {k: np.array(v) for k, v in got.items()}
        assert json.loads(out.read_text())["inputs"][0]["sha256"]
    elif ext == "tum":
        traj = read_tum(out)
        got = {"t": traj.t, "x": traj.xyz[:, 0], "y": traj.xyz[:, 1], "yaw": traj.yaw}
        assert all(len(line.split(" ")) == 8 for line in out.read_text().splitlines())
    else:
        got = read_path_bag(out)
    np.testing.assert_allclose(got["x"], ref["x"], atol=1e-12)
    np.testing.assert_allclose(got["y"], ref["y"], atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (got["yaw"] - ref["yaw"]))), 0, atol=1e-9)
    np.testing.assert_allclose(got["t"], ref["time"], atol=1e-9)


def test_plot_and_human_output(door_json, tmp_path):
    png = tmp_path / "path.png"
    res = CliRunner().invoke(cli, ["plan-path", "-", "--mc-runs", "20", "--plot", str(png)], input=door_json)
    assert res.exit_code == 0, res.output
    assert "every sample valid: yes" in res.stdout and "Monte-Carlo 10 cm" in res.stdout
    assert png.exists() and png.stat().st_size > 5000


def test_plot_axes(door_json):
    from mrrtool.door.estimation import door_estimate_from_dict
    from mrrtool.planning import plan_path
    from mrrtool.plots.path import plot_base_path
    from mrrtool.robot import load_robot

    bp = plan_path(door_estimate_from_dict(json.loads(door_json)), load_robot("mobile-mrr"), mc_runs=0)
    fig = plot_base_path(bp)
    ax, ax2 = fig.axes[:2]
    labels = [line.get_label() for line in ax.get_lines()]
    for want in ("base path", "door leaf", "hinge", "Hermite knots", "base footprint and heading"):
        assert want in labels
    assert any("safe margin" in s for s in labels)
    assert len(ax.patches) >= 6  # footprints
    assert {line.get_label() for line in ax2.get_lines()} >= {"door angle", "q1 (passive)", "q4 (passive)"}
    np.testing.assert_allclose(ax.get_lines()[labels.index("base path")].get_xdata(), bp.x)


def test_every_reference_line_of_the_path_plot_is_in_its_legend(door_json):
    """A drawn line is either in the legend itself or drawn in the style of a legend entry."""
    from matplotlib.colors import to_rgba

    from mrrtool.door.estimation import door_estimate_from_dict
    from mrrtool.planning import plan_path
    from mrrtool.plots.path import plot_base_path
    from mrrtool.robot import load_robot

    bp = plan_path(door_estimate_from_dict(json.loads(door_json)), load_robot("mobile-mrr"), mc_runs=0)
    for ax in plot_base_path(bp).axes[:2]:
        legend = ax.get_legend()
        shown = {t.get_text() for t in legend.get_texts()}
        styles = {(to_rgba(h.get_color()), h.get_linestyle()) for h in legend.legend_handles if hasattr(h, "get_color")}
        for line in ax.get_lines():
            if len(line.get_xdata()) == 0:
                continue  # a legend proxy
            assert line.get_label() in shown or (to_rgba(line.get_color()), line.get_linestyle()) in styles, \
                f"{line.get_label()} ({line.get_color()}, {line.get_linestyle()}) is not in the legend {sorted(shown)}"
    assert "q4 limits" in {t.get_text() for t in plot_base_path(bp).axes[1].get_legend().get_texts()}


def test_bad_door_json_exit_codes(tmp_path):
    assert CliRunner().invoke(cli, ["plan-path", "-"], input="").exit_code == 3
    assert CliRunner().invoke(cli, ["plan-path", "-"], input="{not json").exit_code == 3
    assert CliRunner().invoke(cli, ["plan-path", "-"], input='{"schema": "mrrtool.path/1"}').exit_code == 3
    assert CliRunner().invoke(cli, ["plan-path", str(tmp_path / "none.json")]).exit_code == 3
    binary = tmp_path / "log.csv.gz"
    binary.write_bytes(b"\x1f\x8b\x08\x00\xff\xfe")
    res = CliRunner().invoke(cli, ["plan-path", str(binary)])
    assert res.exit_code == 3 and "not a text file" in res.stderr
    assert CliRunner().invoke(cli, ["plan-path", "-", "--start-pose", "1,2"], input="{}").exit_code in (2, 3)


def test_malformed_door_fields_are_bad_input(door_json):
    for key, value in (("radius_m", -1.0), ("hinge_in_base_m", [1.0]), ("base_pose_in_door_frame", [1.0, 2.0]),
                       ("ci95", [1]), ("hinge_side", "up")):
        doc = json.loads(door_json)
        doc[key] = value
        res = CliRunner().invoke(cli, ["plan-path", "-", "--mc-runs", "0"], input=json.dumps(doc))
        assert res.exit_code == 3, (key, res.output)
        assert key.split("_m")[0] in res.stderr or key in res.stderr or "malformed" in res.stderr


def test_stdout_follows_format_and_bad_extension_is_usage_error(door_json, tmp_path):
    res = CliRunner().invoke(cli, ["plan-path", "-", "--mc-runs", "0", "-o", "-", "--format", "json"], input=door_json)
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["schema"] == "mrrtool.path/1"
    assert CliRunner().invoke(cli, ["plan-path", "-", "-o", "-", "--format", "bag"], input=door_json).exit_code == 2
    assert CliRunner().invoke(cli, ["plan-path", "-", "-o", str(tmp_path / "p.txt")], input=door_json).exit_code == 2


def test_bad_mc_error_is_usage_error(door_json):
    for e in ("nan", "-0.05"):
        assert CliRunner().invoke(cli, ["plan-path", "-", "--mc-error", e], input=door_json).exit_code == 2


def test_the_monte_carlo_check_does_not_change_the_plan(door_json, tmp_path):
    """The choice among candidate motions has its own fixed robustness check."""
    paths = []
    for extra in (["--mc-runs", "0"], ["--mc-runs", "10", "--seed", "7", "--mc-error", "0.05"]):
        out = tmp_path / f"p{len(paths)}.csv"
        res = CliRunner().invoke(cli, ["plan-path", "-", "-o", str(out), *extra], input=door_json)
        assert res.exit_code == 0, res.output
        paths.append(read_path_csv(out))
    for column in ("time", "x", "y", "yaw"):
        np.testing.assert_array_equal(paths[0][column], paths[1][column])


def test_json_summary_imports_no_numpy_ma(door_json, tmp_path):
    """``--json``: the summary's ``reversing`` (the median speed's sign) without ``np.median``,
    which imports ``numpy.ma`` (16 ms of a plan-path run)."""
    (tmp_path / "door.json").write_text(door_json)
    script = f"""\
import contextlib, io, json, sys
from mrrtool.cli import cli
out = io.StringIO()
with contextlib.redirect_stdout(out):
    cli.main(["plan-path", {str(tmp_path / "door.json")!r}, "--json", "--mc-runs", "0"], standalone_mode=False)
print(json.loads(out.getvalue())["reversing"] in (True, False), "numpy.ma" in sys.modules)"""
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["True", "False"]
