"""`mrrtool report` reads logs as the commands do: --topic, --profile, --ee-frame, --model; no "truth"
where the log has none."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner
from door_poses import RADIUS, write_grasp_log

import mrrtool
from mrrtool.cli import cli

SAMPLES = Path(__file__).resolve().parents[1] / "mrrtool" / "samples"


def _report(tmp_path, *args):
    res = CliRunner().invoke(cli, ["report", *map(str, args), "-o", str(tmp_path / "out"), "--json"])
    return res, (json.loads(res.stdout) if res.stdout.strip().startswith("{") else None)


def _section(doc, key):
    return next(s for s in doc["sections"] if s["key"] == key)


def test_report_estimates_the_door_from_tf_with_ee_frame(tmp_path):
    path, *_ = write_grasp_log(tmp_path / "grasp.bag", seed=2)
    res, doc = _report(tmp_path, "--door", path, "--ee-frame", "tool", "--base-frame", "base_link")
    door = _section(doc, "door")
    assert door["status"] in ("ok", "warning"), res.output
    single = mrrtool.estimate_door(path, ee_frame="tool", base_frame="base_link")
    assert door["result"]["pose_source"] == "/tf base_link -> tool"
    assert door["result"]["radius_m"] == single.radius and abs(single.radius - RADIUS) < 8e-3
    assert all("truth" not in cell for row in door["table"] for cell in row)  # a recording has no truth
    assert "truth" not in json.dumps(door["key_figures"])


def test_report_friction_model_and_topics_reach_the_analysis(tmp_path):
    sweep = mrrtool.read_log(SAMPLES / "friction-sweep.csv.gz")
    plain = tmp_path / "joint1.csv"  # a plain CSV: one joint, its own column names
    columns = {"pos": sweep.q[:, 0], "vel": sweep.dq[:, 0], "cmd": sweep.tau_cmd[:, 0], "sens": sweep.tau_s[:, 0]}
    lines = ["time," + ",".join(columns)] + [
        ",".join(repr(float(v)) for v in (t, *(c[k] for c in columns.values()))) for k, t in enumerate(sweep.t)]
    plain.write_text("\n".join(lines) + "\n")
    mapping = [w for signal, column in (("q", "pos"), ("dq", "vel"), ("tau_cmd", "cmd"), ("tau_s", "sens"))
               for w in ("--topic", f"j1:{signal}={column}")]
    res, doc = _report(tmp_path, "--friction", plain, *mapping, "--model", "asymmetric", "--robot", "mrr-2link")
    friction = _section(doc, "friction")
    assert friction["status"] != "failed", res.output
    assert [j["model"] for j in friction["result"]["joints"]] == ["asymmetric"]
    assert friction["table"][0] == ["joint", "parameter", "estimate", "95 % interval"]  # no truth columns
    assert "vs truth" not in json.dumps(friction["key_figures"])
