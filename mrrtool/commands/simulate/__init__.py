"""``mrrtool simulate SCENARIO -o LOG``: the built-in integrator's scenarios (docs/cli.md).

Each module in this package that defines ``command`` is one scenario (``fault_experiment.py`` →
``simulate fault-experiment``). Scenario commands take ``@scenario_options`` (--robot, --noise,
--seed, --duration, -o, --format) and finish with ``write_simulated(log, out, fmt)``.
"""

from __future__ import annotations

import functools
import importlib
import pkgutil

import click

from ...io import write_log
from ...log import JointLog
from ...validate import DAY_S
from .._common import info
from .._types import SEED, Finite, OutputFile, RobotSpec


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


def scenario_options(default_robot: str, default_duration: float | None):
    """Options every scenario shares."""

    def decorate(func):
        @click.option("--robot", "robot_spec", type=RobotSpec(), default=default_robot, show_default=True, metavar="NAME|FILE",
                      help="Built-in robot or robot TOML.")
        @click.option("--noise", type=click.Choice(["none", "realistic"]), default="realistic", show_default=True,
                      help="Sensor noise: none, or realistic (encoder quantisation, torque-sensor noise and bias "
                           "from the robot's [sensors]).")
        @click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the random generator.")
        @click.option("--duration", type=Finite(0, DAY_S, min_open=True), default=default_duration,
                      show_default=True, help="Simulated time, s.")
        @click.option("-o", "--out", type=OutputFile(), required=True, metavar="LOG",
                      help="Output log (.csv, .bag, .mcap, .db3).")
        @click.option("--format", "fmt", default=None, help="Output format when the extension does not tell.")
        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            return func(*args, **kwargs)

        return wrapper

    return decorate


def write_simulated(log: JointLog, out: str, fmt: str | None = None) -> int:
    """Write the simulated log and say what was written."""
    path = write_log(log, out, fmt)
    info(f"wrote {path}: {log.n_samples} samples, {log.duration:.2f} s, joints {', '.join(log.joint_names)}")
    return 0
