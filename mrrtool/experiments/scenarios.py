"""The simulated scenarios by name: what ``mrrtool simulate SCENARIO`` and ``mrrtool.simulate`` run.

Each scenario's keyword options are its library table (``mrrtool.sim.options.*_OPTIONS``,
``mrrtool.dynamics.options.EXCITATION_OPTIONS``, ``mrrtool.experiments.door_task_options.OPTIONS``:
modules without numpy, so the tables, and ``--help``, load no simulator); :func:`simulate_scenario`
checks keywords against it, resolves the robot and returns the log the command writes.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from ..errors import InvalidParameter
from ..options import Option, check_options

if TYPE_CHECKING:
    from ..log import JointLog
    from ..robot import RobotModel

Progress = Callable[[int, int], None]


def _fault_experiment(*, no_pulses: bool, **values: Any) -> JointLog:
    from ..sim.scenarios import fault_experiment

    return fault_experiment(pulses=not no_pulses, **values)


def _door_task(*, robot: RobotModel, progress: Progress | None, **values: Any) -> JointLog:
    from . import door_task

    config, case = door_task.door_task_settings(values)
    return door_task.run_door_task(robot, config=config, progress=progress, **case).log


#: scenario name → ("module:OPTIONS", "module:runner"), imported when used (the door task loads
#: scipy.interpolate, which the bench scenarios do not need); a runner takes the checked values
#: with ``robot`` a RobotModel and ``progress`` (a callback or None) and returns the log
SCENARIOS: dict[str, tuple[str, str]] = {
    "active-experiment": ("mrrtool.sim.options:ACTIVE_EXPERIMENT_OPTIONS", "mrrtool.sim.scenarios:active_experiment"),
    "door-task": ("mrrtool.experiments.door_task_options:OPTIONS", f"{__name__}:_door_task"),
    "excitation": ("mrrtool.dynamics.options:EXCITATION_OPTIONS", "mrrtool.dynamics.excitation:excitation"),
    "fault-experiment": ("mrrtool.sim.options:FAULT_EXPERIMENT_OPTIONS", f"{__name__}:_fault_experiment"),
    "friction-sweep": ("mrrtool.sim.options:FRICTION_SWEEP_OPTIONS", "mrrtool.sim.scenarios:friction_sweep"),
    "passive-test": ("mrrtool.sim.options:PASSIVE_TEST_OPTIONS", "mrrtool.sim.scenarios:passive_test"),
}


def _load(spec: str) -> Any:
    module, _, attribute = spec.partition(":")
    return getattr(importlib.import_module(module), attribute)


def scenario_options(scenario: str) -> tuple[Option, ...]:
    """The options of ``scenario`` (a key of ``SCENARIOS``).

    Raises
    ------
    InvalidParameter
        Naming ``scenario``, for an unknown one (the message lists them).
    """
    if scenario not in SCENARIOS:
        raise InvalidParameter("scenario", f"{scenario!r}: expected one of {', '.join(SCENARIOS)}")
    table: tuple[Option, ...] = _load(SCENARIOS[scenario][0])
    return table


def scenario_robot(robot: str | RobotModel) -> RobotModel:
    """The robot of a scenario's ``robot`` option: a built-in name or a robot file, or a model as it is.

    Raises
    ------
    InvalidParameter
        Naming ``robot``: neither a built-in name nor a file.
    BadInput
        A robot file that cannot be read or is not valid.
    """
    from ..robot import RobotModel, load_robot  # numpy: not at --help

    if isinstance(robot, RobotModel):
        return robot
    try:
        return load_robot(robot)
    except InvalidParameter as err:
        raise InvalidParameter("robot", err.problem) from None


def simulate_scenario(scenario: str, *, progress: Progress | None = None, **options: Any) -> JointLog:
    """Simulate ``scenario`` (``mrrtool simulate SCENARIO``) with keyword ``options``.

    Parameters
    ----------
    scenario : str
        ``active-experiment``, ``door-task``, ``excitation``, ``fault-experiment``,
        ``friction-sweep`` or ``passive-test``.
    **options
        The scenario's options (``scenario_options``; unset ones take their defaults): ``robot``
        (a built-in name, a robot file or a RobotModel), ``noise``, ``seed``, ``duration`` and the
        scenario's own; a joint by name or 1-based number (``"j2"`` or ``"2"``).
    progress : callable, optional
        ``progress(done, total)`` as the simulation advances (control samples; the door task:
        its phases); ``mrrtool.progress.progress_bar`` draws one.

    Returns
    -------
    JointLog
        The simulated log with its ground truth: what the command writes.

    Raises
    ------
    InvalidParameter
        Naming the keyword: an unknown scenario (``scenario``) or option, or a value out of its
        range.
    BadInput
        A robot file that cannot be read, or a scenario the robot cannot run.

    Examples
    --------
    >>> log = simulate_scenario("fault-experiment", fault="ramp", fault_time=0.5, duration=1.0)
    >>> log.truth["fault_type"], log.joint_names
    ('ramp', ('j1', 'j2'))
    """
    from ..robot import RobotModel

    table, run = scenario_options(scenario), _load(SCENARIOS[scenario][1])
    given = dict(options)
    model = given.pop("robot") if isinstance(given.get("robot"), RobotModel) else None
    values = check_options(table, given)
    return run(**{**values, "robot": model or scenario_robot(values["robot"]), "progress": progress})
