"""``mrrtool simulate SCENARIO -o LOG``: the built-in integrator's scenarios (docs/cli.md).

Each module in this package that defines ``command`` is one scenario (``fault_experiment.py`` →
``simulate fault-experiment``), made by ``@scenario_command(NAME)`` from the scenario's library
options (``mrrtool.experiments.scenarios``) plus -o, --format and --compression (kept in the
click context for ``write_simulated``), simulating with ``simulated(NAME, **options)`` (the
progress display) and finishing with ``write_simulated(log, out, fmt)``.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import pkgutil
from collections.abc import Callable
from typing import TYPE_CHECKING

import click

from ...experiments.scenarios import scenario_options, simulate_scenario
from ...progress import progress_bar
from ...sim.options import shared_options
from .._base import Command
from .._common import info, warn
from .._options import library_options
from .._quiet import quiet
from .._types import COMPRESSION, OutputFile

if TYPE_CHECKING:
    from ...log import JointLog

_SHARED = {o.name for o in shared_options("", None)}
_COMPRESSION = "mrrtool.simulate.compression"  # where the command's --compression waits for write_simulated


class ScenarioGroup(click.Group):
    def list_commands(self, ctx):
        return sorted(m.name.replace("_", "-") for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_"))

    def get_command(self, ctx, name):
        if name not in self.list_commands(ctx):
            return None
        return importlib.import_module(f"{__name__}.{name.replace('-', '_')}").command


@click.group("simulate", cls=ScenarioGroup)
def command():
    """Synthesize realistic logs with ground truth (the thesis's experiments, simulated).

    \b
    Example:
      mrrtool simulate fault-experiment --fault ramp --fault-joint j1 -o ramp.mcap
    """


def scenario_command(scenario: str, *extra: Callable, flags: dict[str, str] | None = None) -> Callable:
    """Decorator making ``func`` the click command of library scenario ``scenario``: the options
    every scenario has, -o/--format (``out``, ``fmt``), the scenario's own, then the click-only
    ``extra``; the library options reach ``func`` under their keywords."""
    table = scenario_options(scenario)
    decorators = [
        library_options([o for o in table if o.name in _SHARED]),
        click.option("-o", "--out", type=OutputFile(), required=True, metavar="LOG",
                     help="Output log (.csv, .bag, .mcap, .db3)."),
        click.option("--format", "fmt", default=None, help="Output format when the extension does not tell."),
        click.option("--compression", type=COMPRESSION, default=None,
                     help="Chunk compression of a ROS output [default: zstd in .mcap, none in .bag]."),
        library_options([o for o in table if o.name not in _SHARED]),
        *extra,
    ]

    def decorate(func):
        @functools.wraps(func)
        def run(*args, compression=None, **kwargs):  # --compression is write_simulated's
            if compression is not None:  # refused before simulating when the format has no such chunks
                from ...io import write_format
                from ...io.writers import check_compression

                check_compression(write_format(kwargs["out"], kwargs["fmt"]), compression)
            click.get_current_context().meta[_COMPRESSION] = compression
            return func(*args, **kwargs)

        for decorator in reversed(decorators):
            run = decorator(run)
        return click.command(scenario, cls=Command, flags=flags)(run)

    return decorate


def simulation_progress(scenario: str) -> contextlib.AbstractContextManager:
    """The command line's progress display of a simulation (``None`` inside with ``--quiet``)."""
    return progress_bar(f"simulate {scenario}", quiet=quiet()) or contextlib.nullcontext()


def simulated(scenario: str, **options) -> JointLog:
    """``simulate_scenario(scenario, **options)`` with the progress display."""
    with simulation_progress(scenario) as bar:
        return simulate_scenario(scenario, progress=bar, **options)


def write_simulated(log: JointLog, out: str, fmt: str | None = None) -> int:
    """Warn the scenario's notes, write the simulated log (with the command's --compression) and
    say what was written."""
    from ...io import write_log  # numpy: not at --help

    for note in log.meta.get("notes", []):
        warn(note)
    path = write_log(log, out, fmt, compression=click.get_current_context().meta.get(_COMPRESSION))
    info(f"wrote {path}: {log.n_samples} samples, {log.duration:.2f} s, joints {', '.join(log.joint_names)}")
    return 0
