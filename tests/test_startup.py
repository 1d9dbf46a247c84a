"""Start-up stays light: the CLI and ``--help`` import no heavy library and no command module."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

from mrrtool import commands

HEAVY = ("scipy", "numba", "matplotlib", "pandas", "rosbags", "mcap")

LOADED_AFTER = """\
import sys
{body}
print(" ".join(sorted(m for m in sys.modules if m.split(".")[0] in {heavy!r} or m.startswith("mrrtool.commands."))))
"""


def _loaded(body: str) -> list[str]:
    script = LOADED_AFTER.format(body=body, heavy=HEAVY)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return result.stdout.split()


def test_importing_the_cli_loads_no_heavy_library():
    assert _loaded("import mrrtool.cli") == []


def test_help_lists_every_command_without_importing_it():
    body = """\
import contextlib, io
from mrrtool.cli import cli
out = io.StringIO()
with contextlib.redirect_stdout(out):
    cli.main(["--help"], standalone_mode=False)
print(out.getvalue(), file=sys.stderr)"""
    assert _loaded(body) == []


def test_every_command_module_has_a_summary():
    modules = {m.name.replace("_", "-") for m in pkgutil.iter_modules(commands.__path__)
               if not m.name.startswith("_")}
    assert set(commands.SUMMARIES) == modules
    assert all(0 < len(text) <= 59 and text.endswith(".") for text in commands.SUMMARIES.values())


def test_help_shows_the_summaries():
    from click.testing import CliRunner

    from mrrtool.cli import cli

    result = CliRunner().invoke(cli, ["--help"])
    assert result.exit_code == 0
    for name, text in commands.SUMMARIES.items():
        assert f"{name}  " in result.output and text in result.output


def test_plan_path_imports_no_scipy_pandas_or_plotting(tmp_path):
    from click.testing import CliRunner
    from door_logs import synth_log

    from mrrtool.cli import cli
    from mrrtool.io import write_log

    write_log(synth_log(q_noise=5e-5, seed=3), tmp_path / "door.csv")
    res = CliRunner().invoke(cli, ["estimate-door", str(tmp_path / "door.csv"), "--json"])
    assert res.exit_code == 0, res.output
    (tmp_path / "door.json").write_text(res.stdout)
    body = f"""\
import contextlib, io
from mrrtool.cli import cli
with contextlib.redirect_stdout(io.StringIO()):
    cli.main(["plan-path", {str(tmp_path / "door.json")!r}, "-o", {str(tmp_path / "path.csv")!r}], standalone_mode=False)"""
    assert [m for m in _loaded(body) if not m.startswith("mrrtool.commands.")] == []
    assert (tmp_path / "path.csv").stat().st_size > 0
