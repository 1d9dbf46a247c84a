"""The Python API: each analysis as one function, with the command line's defaults.

``mrrtool.identify_friction(log)`` means ``mrrtool identify-friction LOG``: options are the
command's options as keywords (``--max-radius-sigma 0.02`` → ``max_radius_sigma=0.02``; a flag
is ``True``; a repeatable option or a list a sequence), parsed and validated by the command
itself, so a default, a unit or a range is the same in both (docs/cli.md lists them). ``log`` is
a :class:`~mrrtool.log.JointLog` or a path; ``robot`` a :class:`~mrrtool.robot.RobotModel`, a
built-in name or a robot file, else the one the log names, else the command's default.
Options that only shape the command's output (``--json``, ``--plot``, ``-o``) are refused.
A bad option is an :class:`~mrrtool.errors.InvalidParameter` naming it.

This module is the command line's layer (it parses options with ``commands/``); the analyses
it calls are the library's (``analyses.py``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import InvalidParameter

if TYPE_CHECKING:
    from .door import DoorEstimate
    from .faults.detector import Detection
    from .friction_id import FrictionFit
    from .log import JointLog
    from .planning import BasePath
    from .replay import ReplayResult
    from .robot import RobotModel


def identify_friction(log: JointLog | str | Path, robot: RobotModel | str | None = None,
                      **options: Any) -> FrictionFit:
    """Friction identification (``mrrtool identify-friction``), Eq. (2.22) fitted per joint."""
    result: FrictionFit = _analyse("identify-friction", log, robot, options)
    return result


def estimate_door(log: JointLog | str | Path, robot: RobotModel | str | None = None,
                  **options: Any) -> DoorEstimate:
    """Door radius, knob height and hinge from a trial opening (``mrrtool estimate-door``), Eq. (4.6)-(4.9)."""
    result: DoorEstimate = _analyse("estimate-door", log, robot, options)
    return result


def detect_faults(log: JointLog | str | Path, robot: RobotModel | str | None = None, *, history: bool = False,
                  **options: Any) -> Detection:
    """Per-joint actuator-fault detection (``mrrtool detect-faults``), Eq. (5.21)-(5.23);
    ``history=True`` keeps each joint's per-sample residual, statistic and threshold (what the
    command's ``--residuals`` and ``--plot`` draw on)."""
    if not isinstance(history, bool):
        raise InvalidParameter("history", f"must be True or False, got {history!r}")
    result: Detection = _analyse("detect-faults", log, robot, options, history=history)
    return result


def replay_controller(log: JointLog | str | Path, robot: RobotModel | str | None = None,
                      **options: Any) -> ReplayResult:
    """The distributed controller over a log (``mrrtool replay-controller``), Eq. (3.11)-(3.35)."""
    result: ReplayResult = _analyse("replay-controller", log, robot, options)
    return result


def plan_path(estimate: DoorEstimate | Mapping | str | Path, robot: RobotModel | str | None = None,
              **options: Any) -> BasePath:
    """The base path that opens the door (``mrrtool plan-path``), Eq. (4.10)-(4.14).

    ``estimate`` is a :class:`~mrrtool.door.DoorEstimate`, its ``to_dict()`` or the path of
    its JSON (``estimate-door --json``)."""
    import json

    from .door import DoorEstimate, door_estimate_from_dict
    from .planning import plan_path as plan

    inputs: tuple = ()
    if isinstance(estimate, (str, Path)):
        inputs = (str(estimate),)
        estimate = door_estimate_from_dict(json.loads(Path(estimate).read_text(encoding="utf-8")),
                                           source=str(estimate))
    elif not isinstance(estimate, DoorEstimate):
        estimate = door_estimate_from_dict(dict(estimate), source="estimate")
    parsed = _parse("plan-path", options)
    return plan(estimate, _robot(robot or parsed["robot"], None, "mobile-mrr"), **parsed["options"], inputs=inputs)


def simulate(scenario: str, **options: Any) -> JointLog:
    """A simulated log with ground truth (``mrrtool simulate SCENARIO``): ``friction-sweep``,
    ``passive-test``, ``fault-experiment`` or ``door-task``.

    The scenario command runs as on the command line into a temporary CSV, which is read back
    (a CSV with its sidecar round-trips exactly)."""
    import contextlib
    import io
    import tempfile

    import click

    from .cli import cli
    from .io import read_log

    command = _command(f"simulate {scenario}")
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "simulated.csv"
        args = ["simulate", scenario, *_arguments(command, options, refused=("out", "fmt")), "-o", str(out)]
        with contextlib.redirect_stderr(io.StringIO()):
            try:  # click's own main: errors are raised, not turned into exit codes
                click.Group.main(cli, args, prog_name="mrrtool", standalone_mode=False)
            except click.UsageError as err:
                raise InvalidParameter("options", err.format_message()) from None
        log = read_log(out)
    return log.replace(meta={k: v for k, v in log.meta.items() if k != "source"})


# ----------------------------------------------------------------------------------------------
def _analyse(name: str, log: JointLog | str | Path, robot: RobotModel | str | None, options: dict,
             **extra: Any) -> Any:
    """Run analysis ``name`` on ``log`` with the command's options (as ``mrrtool batch`` does) and
    the runner's ``extra`` keywords."""
    from . import analyses
    from .io import read_log
    from .log import JointLog

    analysis = analyses.get(name)
    parsed = _parse(name, options)
    spec = robot if robot is not None else parsed["robot"]
    if isinstance(log, JointLog):
        return analysis.run(log, _robot(spec, log, analysis.robot), **parsed["options"], **extra)
    if isinstance(spec, str) or spec is None:
        data, chosen = analysis.read(str(log), spec, topics=parsed["topics"], sort=parsed["sort"])
    else:  # a RobotModel: it orders the joints of the read too
        data = read_log(str(log), robot=spec, topics=parsed["topics"], sort=parsed["sort"],
                        drop_incomplete_joints=analysis.per_joint)
        chosen = spec.for_joints(data.joint_names)
    return analysis.run(data, chosen, inputs=(str(log),), **parsed["options"], **extra)


def _robot(spec: RobotModel | str | None, log: JointLog | None, default: str) -> RobotModel:
    """The robot of ``spec``, else the one ``log`` names, else ``default``; restricted to the log's joints."""
    from .robot import RobotModel, load_robot, robot_for_log

    given = load_robot(spec) if isinstance(spec, str) else spec if isinstance(spec, RobotModel) else None
    if log is None:
        return given or load_robot(default)
    return robot_for_log(log, given, default=default).for_joints(log.joint_names)


def _parse(name: str, options: dict) -> dict:
    """The runner's options (and robot, topics, sort) from ``options`` through the command's parser."""
    import click

    from .commands.batch import batch_options
    from .errors import UsageError

    words = _arguments(_command(name), options)
    try:
        return batch_options(name, "-", words)
    except click.BadParameter as err:
        long = [o[2:] for o in (err.param.opts if err.param else ()) if o.startswith("--")]
        raise InvalidParameter(long[0].replace("-", "_") if long else "options", err.message) from None
    except (click.UsageError, UsageError) as err:
        message = err.format_message() if isinstance(err, click.UsageError) else str(err)
        message = message.replace("--args: ", "").replace("in batch (each log's result is its JSON line)",
                                                          "in the Python API (it shapes the command's output)")
        raise InvalidParameter("options", message) from None


def _command(name: str) -> Any:
    from .commands.batch import _command_of

    command = _command_of(name)
    if command is None:
        raise InvalidParameter("name", f"{name!r} is not a command with library options")
    return command


def _arguments(command: Any, options: dict, refused: Sequence[str] = ()) -> list[str]:
    """Command-line words for keyword ``options`` (``max_radius_sigma=0.02`` → ``--max-radius-sigma 0.02``)."""
    import click

    by_flag = {}
    for param in command.params:
        if isinstance(param, click.Option) and param.name not in refused:
            for opt in param.opts:
                if opt.startswith("--"):
                    by_flag[opt[2:].replace("-", "_")] = (opt, param)
    words: list[str] = []
    for key, value in options.items():
        if key not in by_flag:
            raise InvalidParameter(key, f"not an option of this analysis; options: {', '.join(sorted(by_flag))}")
        opt, param = by_flag[key]
        if param.is_flag:
            words += [opt] if value else []
        elif param.multiple:
            words += [w for v in _sequence(value) for w in (opt, _word(v))]
        elif value is not None:
            words += [opt, _word(value)]
    return words


def _sequence(value: Any) -> list:
    if isinstance(value, Mapping):
        return [f"{k}={_word(v)}" for k, v in value.items()]
    return list(value) if isinstance(value, (list, tuple)) else [value]


def _word(value: Any) -> str:
    """One option value as the command line spells it (floats exactly, lists comma-separated)."""
    if isinstance(value, (list, tuple)):
        return ",".join(_word(v) for v in value)
    return repr(value) if isinstance(value, float) else str(value)
