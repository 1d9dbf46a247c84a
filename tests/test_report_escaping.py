"""Text from logs, robot files and the command line is literal in report.md, report.html and the
terminal summary: no raw HTML, no links, no code spans, no broken table rows, no control characters."""

from __future__ import annotations

import re

import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.report import Section, failed_section, make_report, render_html, render_markdown

EVIL = "<script>alert(1)</script> `x` | [x](javascript:alert(1))"
ROBOT_NAME = f"{EVIL}\nsecond line"
JOINT = "<script>alert(2) |j1| `c` [y](javascript:alert(2))"  # no '/': a CSV column is JOINT/q
TITLE = f"T {EVIL}\nnext \x1b[31m"


def _check_markdown(md: str) -> None:
    assert "<script" not in md.lower()
    # <pre> blocks are literal (an HTML block: no Markdown inside), their text HTML-escaped
    assert all("<" not in block for block in re.findall(r"(?s)<pre>\n(.*?)\n</pre>", md))
    md = re.sub(r"(?s)<pre>\n.*?\n</pre>", "<pre></pre>", md)
    assert not re.search(r"(?<!\\)\]\(javascript", md), "a live javascript: link"
    assert re.findall(r"(?<!\\)`", md) == ["`", "`"], "code spans other than the version's"
    assert md.startswith("# T &lt;script&gt;") and "next" in md.splitlines()[0]
    block: list[str] = []
    for line in [*md.splitlines(), ""]:
        if line.startswith("|"):
            block.append(line)
            continue
        cells = {len(re.split(r"(?<!\\)\|", row)) for row in block}
        assert len(cells) <= 1, f"table rows with different cell counts: {block}"
        block = []


def _check_html(page: str) -> None:
    assert page.lower().count("<script") == 1  # the report's own figure check
    for attr in re.findall(r'(?:alt|id|href)="([^"]*)"', page):
        assert "<" not in attr and ">" not in attr


@pytest.fixture(scope="module")
def evil_run(tmp_path_factory):
    """A log whose joint names (and truth) carry markup, a robot file named and titled so, --title."""
    tmp = tmp_path_factory.mktemp("evil")
    runner = CliRunner()
    toml = runner.invoke(cli, ["robot", "show", "mrr-2link"]).stdout
    # robot files refuse control characters in names (the newline case is ROBOT_NAME, given directly below)
    toml = toml.replace('name = "mrr-2link"', f'name = "{EVIL} second line"', 1)
    toml = toml.replace('name = "j1"', f'name = "{JOINT}"', 1).replace('name = "j2"', 'name = "j2 | <b>b</b> *e*"', 1)
    robot = tmp / "r<script>|[x](javascript:1)`.toml"
    robot.write_text(toml)
    log = tmp / "ev<script>|`.mcap"
    sim = runner.invoke(cli, ["simulate", "fault-experiment", "--robot", str(robot), "--duration", "3",
                              "--fault", "ramp", "--fault-joint", "1", "--fault-time", "2", "-o", str(log)])
    assert sim.exit_code == 0, sim.output
    res = runner.invoke(cli, ["report", "--faults", str(log), "--robot", str(robot), "--title", TITLE,
                              "-o", str(tmp / "out")])
    assert res.exit_code == 0, res.output
    return tmp / "out", res


def test_report_md_and_html_keep_log_and_robot_text_literal(evil_run):
    out, _ = evil_run
    md = (out / "report.md").read_text()
    _check_markdown(md)
    assert "&lt;script&gt;alert(2) \\|j1\\| \\`c\\` \\[y\\](javascript:alert(2))" in md  # the joint, escaped
    assert "\\[x\\](javascript:alert(1)) second line" in md  # the robot name, on one line
    _check_html((out / "report.html").read_text())


def test_terminal_summary_shows_control_characters_as_escapes(evil_run):
    _, res = evil_run
    first = res.stdout.splitlines()[0]
    assert first.startswith("T <script>") and "\\nnext \\x1b[31m" in first
    assert "\x1b" not in res.stdout


def test_every_markdown_part_escapes(tmp_path):
    """Error, notes, detail table, intro, key figures, figure-less sections and inputs."""
    log = tmp_path / "a|b`<i>.csv"
    log.write_text("time,j1/q\n0,0\n")
    sections = [
        Section("one", EVIL, status="warning", finding=f"- {EVIL}", key_figures=((EVIL, f"1 | 2\n{EVIL}"),),
                notes=(f"{EVIL}\n> quoted",), table=(("joint", "value"), (JOINT, "|"), ("x\ny", "`z`"))),
        failed_section("two", "Two", f"{EVIL}\nTraceback", inputs=[log], robot=ROBOT_NAME, exit_code=3),
    ]
    report = make_report(TITLE, sections, robots={ROBOT_NAME: f'name = "{EVIL}"\n```\n<script>'}, intro=EVIL)
    md, _ = render_markdown(report)
    _check_markdown(md)
    assert "\n\\- &lt;script&gt;" in md  # a finding starting with '-' is no list item
    assert "<pre>\nname = &quot;" not in md and '<pre>\nname = "&lt;script&gt;' in md
    plain, _ = render_markdown(report, figure_dir=None)
    _check_markdown(plain)
    _check_html(render_html(report))


def test_batch_summary_lines_show_control_characters_as_escapes(tmp_path):
    missing = tmp_path / "nope\x1b[31m\n.csv"
    res = CliRunner().invoke(cli, ["batch", "inspect", str(missing), "-j", "1"])
    assert res.exit_code == 3 and "\x1b" not in res.stderr
    assert "nope\\x1b[31m\\n.csv: exit 3" in res.stderr
