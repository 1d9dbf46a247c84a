"""Report assembly: data model, summaries, HTML/Markdown, and the page in a real headless browser."""

import base64
import json
import re
from pathlib import Path

import numpy as np
import pytest

from mrrtool import __version__
from mrrtool.plots import new_figure
from mrrtool.report import (
    ReportFigure,
    Section,
    browser_check,
    failed_section,
    find_browser,
    make_report,
    render_html,
    render_markdown,
    section_from_result,
    summarise,
    write_report,
)
from mrrtool.results import envelope, sha256_of
from mrrtool.robot import load_robot, robot_to_toml


def _figure(title="trace", n=200):
    fig, axes = new_figure(1, 1, size=(4, 3))
    t = np.linspace(0, 1, n)
    axes[0, 0].plot(t, np.sin(6 * t), label="signal")
    axes[0, 0].set_title(title)
    return fig


class _Result:
    """Stands in for an analysis result: an object with ``to_dict()``."""

    def __init__(self, data):
        self._data = data

    def to_dict(self):
        return self._data


@pytest.fixture
def report(tmp_path):
    log = tmp_path / "run.csv"
    log.write_text("time,j1/q\n0,0\n0.001,0.1\n")
    detection = envelope("mrrtool.detection/1", [log])
    detection["joints"] = [
        {"name": "j1", "alarm": True, "first_alarm_s": 29.0042, "fault_type": "ramp", "delay_ms": 4.2,
         "peak_residual": 1.3, "threshold": 0.2, "false_alarms": 0},
        {"name": "j2", "alarm": False, "first_alarm_s": None, "fault_type": None},
    ]
    friction = envelope("mrrtool.friction/1", [log])
    friction["joints"] = [{"name": "j1", "B": 0.1213, "Fc": 0.01502, "Fs": 0.0153, "Ftau": 99.0,
                           "g1": 4.8, "g2": 0.61, "rms": 0.0021, "ci95": {"B": [0.12, 0.1226]}}]
    sections = [
        section_from_result("friction", "Friction identification", _Result(friction),
                            figures=[ReportFigure.from_matplotlib(_figure("friction curve"), "friction curve")],
                            parameters={"method": "lsq"}, robot="mrr-2link"),
        section_from_result("faults-ramp", "Fault detection: ramp", detection,
                            figures=[ReportFigure.from_matplotlib(_figure("residual"), "residual"),
                                     ReportFigure.from_matplotlib(_figure("zoom"), "zoom", fmt="png")],
                            parameters={"threshold": "bound"}, robot="mrr-2link"),
        failed_section("door", "Door estimation", "run.csv: door estimation needs q but the log has only [tau_s]",
                       inputs=[log]),
    ]
    robots = {"mrr-2link": robot_to_toml(load_robot("mrr-2link"))}
    return make_report("mrrtool test report <&>", sections, robots=robots), log


def test_summaries_from_schemas():
    det = {"schema": "mrrtool.detection/1", "joints": [{"name": "j2", "alarm": True, "first_alarm_s": 12.5,
                                                         "fault_type": "saturated", "delay_ms": 2.0}]}
    status, finding, figs = summarise(det)
    assert status == "finding"
    assert finding == "fault detected on j2 (saturated)"
    assert figs == [("j2", "alarm at 12.5 s, saturated, delay 2 ms")]
    status, finding, _ = summarise({"schema": "mrrtool.detection/1", "joints": [{"name": "j1", "alarm": False}]})
    assert (status, finding) == ("ok", "no fault detected")
    door = {"schema": "mrrtool.door/1", "radius_m": 0.8412, "knob_height_m": 0.4, "arc_deg": 12.0,
            "method": "geometric", "rms_m": 0.001, "ci95": {"radius_m": [0.83, 0.85]}}
    status, finding, figs = summarise(door)
    assert finding == "door r = 0.8412 m from a 12 ° arc (geometric)"
    assert ("radius", "0.8412 m [0.83, 0.85]") in figs and ("fit RMS", "1 mm") in figs
    # an unknown schema still gives key figures; a malformed known one does not crash
    status, _, figs = summarise({"schema": "x/1", "alpha": 2.5, "name": "n", "big": list(range(99))})
    assert status == "ok" and figs == [("alpha", "2.5"), ("name", "n")]
    status, finding, _ = summarise({"schema": "mrrtool.friction/1", "joints": [{"B": 1}]})
    assert "summary incomplete" in finding


def test_section_validation():
    with pytest.raises(ValueError):
        Section(key="a b", title="x")
    with pytest.raises(ValueError):
        Section(key="a", title="x", status="great")


def test_html_is_self_contained_and_complete(report):
    rep, log = report
    page = render_html(rep)
    # summary table first, then a section per analysis, then provenance
    order = [page.index(s) for s in ('id="summary"', 'id="friction"', 'id="faults-ramp"', 'id="door"', 'id="provenance"')]
    assert order == sorted(order)
    assert "mrrtool test report &lt;&amp;&gt;" in page  # escaped
    assert "fault detected on j1 (ramp)" in page and "alarm at 29.0042 s, ramp, delay 4.2 ms" in page
    assert page.count("<img ") == 3
    srcs = re.findall(r'<img src="([^"]+)"', page)
    assert [s.split(";")[0] for s in srcs] == ["data:image/svg+xml", "data:image/svg+xml", "data:image/png"]
    svg = base64.b64decode(srcs[0].split(",", 1)[1])
    assert svg.startswith(b"<svg") and b"friction curve" in svg
    png = base64.b64decode(srcs[2].split(",", 1)[1])
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    # no external assets of any kind
    assert not re.search(r'(src|href)="(?!data:|#)', page)
    assert "http://" not in page.replace("http://www.w3.org", "")
    assert sha256_of(log) in page and __version__ in page
    assert "gear_ratio" in page  # the robot file
    assert 'class="status st-failed"' in page and "door estimation needs q" in page


def test_report_json_and_status(report):
    rep, log = report
    assert rep.status == "failed"
    d = rep.to_dict()
    assert d["schema"] == "mrrtool.report/1"
    assert [s["key"] for s in d["sections"]] == ["friction", "faults-ramp", "door"]
    assert d["inputs"] == [{"path": str(log), "sha256": sha256_of(log)}]  # once, though used 3 times
    assert d["sections"][1]["figures"][1]["mime"] == "image/png"
    json.dumps(d)


def test_markdown_and_write(report, tmp_path):
    rep, log = report
    md, files = render_markdown(rep)
    assert md.startswith("# mrrtool test report")
    assert md.index("## Summary") < md.index("## Friction identification")
    assert "| [Fault detection: ramp](#faults-ramp) | finding | fault detected on j1 (ramp) |" in md
    assert sorted(files) == ["figures/faults-ramp-1.svg", "figures/faults-ramp-2.png", "figures/friction-1.svg"]
    assert "![residual](figures/faults-ramp-1.svg)" in md
    assert "<pre>\n" in md and sha256_of(log) in md  # the robot file, a literal block
    md_plain, none = render_markdown(rep, figure_dir=None)
    assert none == {} and "- figure: zoom" in md_plain
    out = tmp_path / "out"
    paths = write_report(rep, out)
    assert paths["html"].read_text() .count("<img ") == 3
    assert (out / "report-figures" / "friction-1.svg").read_bytes().startswith(b"<svg")
    assert json.loads(paths["json"].read_text())["status"] == "failed"
    assert not list(out.glob(".*part"))  # atomic writes left nothing behind
    # a smaller report in the same folder leaves no stale figure behind
    write_report(make_report("smaller", rep.sections[:1], robots=rep.robots), out)
    assert sorted(p.name for p in (out / "report-figures").iterdir()) == ["friction-1.svg"]


def test_large_svg_falls_back_to_png(monkeypatch):
    import mrrtool.report as rpt

    monkeypatch.setattr(rpt, "MAX_SVG_BYTES", 1000)
    assert ReportFigure.from_matplotlib(_figure(), "dense").mime == "image/png"


# ------------------------------------------------------------------------------------------
# the page in a real browser


def _check(page):
    if find_browser() is None:
        pytest.skip("no chromium/chrome found (apt-get install -y chromium, or set MRRTOOL_BROWSER); "
                    "the browser check of the report is skipped")
    return browser_check(page)


def test_report_loads_in_headless_browser(report, tmp_path):
    rep, _ = report
    paths = write_report(rep, tmp_path / "out")
    check = _check(paths["html"])
    assert check.console == (), f"console messages: {check.console}"
    assert check.figure_error is None
    assert check.figures_decoded == 3 and check.ok


def test_browser_check_catches_a_broken_image_and_console_errors(tmp_path):
    page = tmp_path / "broken.html"
    html = render_html(make_report("broken", [Section(key="x", title="x", figures=(
        ReportFigure("bad", "image/png", b"not a png"),))]))
    page.write_text(html.replace("</body>", "<script>console.error('boom');</script></body>"))
    check = _check(page)
    assert check.figure_error is not None and check.figures_decoded is None
    assert any("boom" in line for line in check.console)
    assert not check.ok


# ------------------------------------------------------------------------------------------
# the command

SAMPLES = Path(__file__).resolve().parents[1] / "mrrtool" / "samples"


def test_report_command_runs_analyses_and_adds_saved_results(tmp_path):
    from click.testing import CliRunner

    from mrrtool.cli import cli

    ramp = str(SAMPLES / "fault-ramp.csv.gz")
    saved = tmp_path / "door.json"
    saved.write_text(json.dumps({"schema": "mrrtool.door/1", "radius_m": 0.83, "arc_deg": 14.0,
                                 "method": "kasa", "knob_height_m": 0.4}))
    missing = str(tmp_path / "missing.csv")
    out = tmp_path / "rep"
    res = CliRunner().invoke(cli, ["report", "--faults", ramp, "--faults", missing, "--result", str(saved),
                                   "-o", str(out), "--title", "nightly", "--json"])
    assert res.exit_code == 3, res.output  # the missing log's bad-input code, after writing the report
    data = json.loads(res.stdout)
    assert data["title"] == "nightly" and data["exit_code"] == 3
    secs = {s["key"]: s for s in data["sections"]}
    assert list(secs) == ["faults-1", "faults-2", "result-1"]
    det = secs["faults-1"]
    assert det["status"] == "ok" and det["figures"]  # the injected ramp found: a pass
    assert det["finding"].startswith("fault detected on j2") and "truth: ramp on j2 at 9.5 s (pass" in det["finding"]
    assert det["inputs"] == [{"path": ramp, "sha256": sha256_of(ramp)}]
    assert secs["faults-2"]["status"] == "failed" and "missing.csv" in secs["faults-2"]["error"]
    assert secs["result-1"]["finding"] == "door r = 0.83 m from a 14 ° arc (kasa)"
    assert (out / "report.html").is_file() and (out / "report.md").is_file()
    assert "mrr-2link" in data["robots"]


def test_report_command_usage():
    from click.testing import CliRunner

    from mrrtool.cli import cli

    res = CliRunner().invoke(cli, ["report", "-o", "x"])
    assert res.exit_code == 2 and "nothing to report" in res.stderr


def test_report_refuses_an_output_folder_that_is_a_file(tmp_path):
    from click.testing import CliRunner

    from mrrtool.cli import cli

    saved = tmp_path / "det.json"
    saved.write_text(json.dumps({"schema": "mrrtool.detection/1"}))
    other = tmp_path / "notes.txt"
    other.write_text("keep")
    res = CliRunner().invoke(cli, ["report", "--result", str(saved), "-o", str(other)])
    assert res.exit_code == 2 and "is not a folder" in res.stderr
    assert other.read_text() == "keep"
    same = CliRunner().invoke(cli, ["report", "--result", str(saved), "-o", str(saved)])  # the input itself
    assert same.exit_code == 2 and "is the input file --result" in same.stderr
    assert json.loads(saved.read_text()) == {"schema": "mrrtool.detection/1"}


def test_report_from_batch_json_lines(tmp_path):
    from click.testing import CliRunner

    from mrrtool.cli import cli

    det = {"schema": "mrrtool.detection/1", "joints": [{"name": "j1", "alarm": True, "first_alarm_s": 3.5,
                                                         "fault_type": "ramp"}]}
    lines = [{"log": "/runs/a.mcap", "sha256": "ab", "exit_code": 1, "result": det},
             {"log": "/runs/b.mcap", "sha256": None, "exit_code": 3, "error": "/runs/b.mcap: no such file"}]
    jsonl = tmp_path / "nightly.jsonl"
    jsonl.write_text("\n".join(json.dumps(x) for x in lines) + "\n")
    res = CliRunner().invoke(cli, ["report", "--result", str(jsonl), "-o", str(tmp_path / "o"), "--json"])
    assert res.exit_code == 3, res.output
    secs = json.loads(res.stdout)["sections"]
    assert [(s["key"], s["title"], s["status"]) for s in secs] == [
        ("result-1-1", "detection: a.mcap", "finding"), ("result-1-2", "batch: b.mcap", "failed")]
    assert secs[0]["finding"] == "fault detected on j1 (ramp)" and secs[1]["exit_code"] == 3
    bad = tmp_path / "bad.json"
    bad.write_text("{nope")
    assert CliRunner().invoke(cli, ["report", "--result", str(bad), "-o", str(tmp_path / "o2")]).exit_code == 3


@pytest.mark.parametrize("doc, code", [
    ({"schema": "x", "inputs": "abc"}, 0),
    ({"schema": "x", "inputs": [5]}, 0),
    ({"log": "a.mcap", "exit_code": "x", "error": "e"}, 3),
    ({"log": ["a.mcap"], "exit_code": 3, "error": "e"}, 3),
])
def test_report_from_odd_saved_results_gives_an_exit_code_not_a_crash(tmp_path, doc, code):
    from click.testing import CliRunner

    from mrrtool.cli import cli

    saved = tmp_path / "saved.json"
    saved.write_text(json.dumps(doc))
    res = CliRunner().invoke(cli, ["report", "--result", str(saved), "-o", str(tmp_path / "out")])
    assert res.exit_code == code, res.output
    assert "internal error" not in res.stderr
