"""The analysis registry: one table from an analysis' name to everything that runs and shows it.

Each :class:`Analysis` names, as ``"module:attribute"`` strings imported only when used (so
importing this module stays cheap: no numpy, scipy, matplotlib or numba), its library
``runner``, the ``result_type`` it returns, the ``plot`` function that draws it, the ``summary``
that turns a saved result into a report line, and the ``section`` that presents a live result
in the demo and the report. The single commands (``write_plot``), ``mrrtool batch``,
``mrrtool demo`` and ``mrrtool report`` all look analyses up here (docs/design.md, "Data flow").

How a runner is called depends on what the analysis ``reads``:

- ``"log"``: ``runner(log, robot, *, inputs=(path,), **options)`` on a :class:`~mrrtool.log.JointLog`;
- ``"path"``: ``runner(path, robot, **options)`` on the file itself (``inspect`` describes files
  that do not read as a log);
- ``"estimate"``: ``runner(door_estimate, robot, *, inputs, **options)`` (``plan-path``);
- ``"source"``: ``runner(source, robot, *, read, inputs=(path,), **options)`` on a path or a
  :class:`~mrrtool.log.JointLog`: the runner reads what its options ask for (``estimate-door``:
  the joint log, or the grasp poses of /tf) through ``read(path, robot)``, a ``read_log``;
- ``"logs"``: ``runner(logs, *, inputs=paths, **options)`` over several logs at once (the demo's
  comparisons across files).

An analysis' ``options`` name its table of :class:`~mrrtool.options.Option` (each keyword's
default, range, unit and help, declared once in the library): :meth:`Analysis.run` checks the
options against it, the commands build their click options from it, and ``mrrtool batch`` and the
Python API accept exactly those keywords.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from .errors import InvalidParameter
from .options import Option, check_options

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .log import JointLog
    from .robot import RobotModel

Reads = Literal["log", "path", "source", "estimate", "logs"]
#: (status, finding, key figures) of a saved result, for the report's summary table
Summary = tuple[str, str, list[tuple[str, str]]]


def load_attribute(spec: str) -> Any:
    """The object a ``"module:attribute"`` string names (imports the module)."""
    module, _, attribute = spec.partition(":")
    return getattr(importlib.import_module(module), attribute)


@dataclass(frozen=True)
class Analysis:
    """One analysis: what runs it, what it returns, how it is drawn and summarised.

    Parameters
    ----------
    name : the analysis' name, the command's name where there is one (``"estimate-door"``).
    title : a human title for reports.
    runner : ``"module:function"`` of the library function; its call depends on ``reads``.
    result_type : ``"module:Class"`` of what the runner returns.
    reads : ``"log"``, ``"path"``, ``"estimate"`` or ``"logs"`` (module docstring).
    schema : the name (before ``/``) of the result's ``schema`` key, e.g. ``"mrrtool.door"``.
    plot : ``"module:function"`` drawing a :class:`matplotlib.figure.Figure` from the result
        (for ``door-task``: from a door-task log).
    summary : ``"module:function"`` mapping a result dict to (status, finding, key figures).
    section : ``"module:function"`` presenting a live result as report sections (demo, report).
    robot : the built-in robot used when neither the caller nor the log names one.
    finding : the result's attribute that is true for a finding (exit code 1 when asked for).
    report_options : options the demo and the report pass unless a job sets them.
    per_joint : each joint is analysed from its own signals alone, so ``read`` leaves out (with a
        note in ``meta["alignment"]``) a joint whose columns are absent or not finite instead of
        refusing the log (``io.read_log(..., drop_incomplete_joints=True)``).
    options : ``"module:TABLE"`` of the runner's options, a tuple of :class:`~mrrtool.options.Option`.
    keywords : runner keywords outside the table, passed through (``history``: per-sample arrays
        for figures; ``topics``, ``profile`` of a ``"path"`` runner).
    """

    name: str
    title: str
    runner: str
    result_type: str
    reads: Reads = "log"
    schema: str | None = None
    plot: str | None = None
    summary: str | None = None
    section: str | None = None
    robot: str = "mrr-2link"
    finding: str | None = None
    report_options: Mapping[str, Any] = field(default_factory=dict)
    per_joint: bool = False
    options: str | None = None
    keywords: tuple[str, ...] = ()

    def option_table(self) -> tuple[Option, ...]:
        """The runner's options (imports the module that declares them)."""
        table: tuple[Option, ...] = () if self.options is None else load_attribute(self.options)
        return table

    def run_function(self) -> Callable[..., Any]:
        """The library runner itself (imports its module)."""
        runner: Callable[..., Any] = load_attribute(self.runner)
        return runner

    def run(self, *args: Any, inputs: tuple = (), **options: Any) -> Any:
        """Call the library runner (see ``reads`` for its arguments).

        ``options`` are checked against the table (the defaults filled in); the pass-through
        ``keywords`` go to the runner as given.

        Raises
        ------
        InvalidParameter
            Naming the keyword, for an option the analysis does not have or a value it refuses.
        """
        passed = {k: options.pop(k) for k in self.keywords if k in options}
        values = check_options(self.option_table(), options)
        extra = {"inputs": tuple(inputs)} if self.reads != "path" else {}
        return self.run_function()(*args, **extra, **values, **passed)

    def draw(self, *args: Any, **kwargs: Any) -> Figure:
        """The analysis' figure of a result; InvalidParameter if it has none."""
        if self.plot is None:
            raise InvalidParameter("analysis", f"{self.name} has no figure")
        figure: Figure = load_attribute(self.plot)(*args, **kwargs)
        return figure

    def summarise(self, data: dict) -> Summary | None:
        """(status, finding, key figures) of a result dict; None without a summary function."""
        return None if self.summary is None else load_attribute(self.summary)(data)

    def robot_for(self, log: JointLog | None, given: RobotModel | str | None) -> RobotModel:
        """The robot of a run, restricted to the log's joints.

        ``given`` (a model, built-in name or robot file), else the one ``log`` records (a
        built-in), else this analysis' default.
        """
        from .robot import load_robot, robot_for_log

        model = _model(given)
        if log is None:
            return model or load_robot(self.robot)
        return robot_for_log(log, model, default=self.robot).for_joints(log.joint_names, log.meta.get("source", "log"))

    def reader(self, *, topics: Mapping[str, str] | None = None, sort: bool = False,
               profile: str | None = None, columns: Sequence[str] | None = None,
               digest: bool = False) -> Callable[..., JointLog]:
        """A ``read(path, robot)`` → JointLog with these read settings (``io.read_log``).

        ``digest``: the caller will name the input by its sha256, so it is taken beside the read.
        A ``per_joint`` analysis leaves out a joint whose signals are incomplete, with a note.
        """
        from .io import read_log

        def read(path: str, robot: RobotModel | None) -> JointLog:
            return read_log(path, robot=robot, topics=dict(topics or {}), sort=sort, profile=profile,
                            drop_incomplete_joints=self.per_joint, columns=columns, digest=digest)

        return read

    def read(self, path: str, robot: RobotModel | str | None = None, **settings: Any) -> tuple[JointLog, RobotModel]:
        """Read ``path`` (``settings``: those of :meth:`reader`) and pick its robot (:meth:`robot_for`)."""
        log = self.reader(**settings)(path, _model(robot))
        return log, self.robot_for(log, robot)

    def run_on(self, source: Any, robot: RobotModel | str | None = None, *,
               read: Callable[..., JointLog] | None = None, topics: Mapping[str, str] | None = None,
               sort: bool = False, profile: str | None = None, columns: Sequence[str] | None = None,
               **options: Any) -> Any:
        """Run the analysis on ``source`` as its ``reads`` says.

        Read it, pick the robot, call the runner with ``options`` checked: what a command,
        ``mrrtool batch`` and the Python API do.

        Parameters
        ----------
        source : str or JointLog or DoorEstimate
            A path (``"log"``, ``"path"``, ``"source"``), a log already read (``"log"``, ``"source"``)
            or, for ``"estimate"``, the door estimate.
        robot : RobotModel or str, optional
            A model, a built-in name or a robot file; default the log's, else the analysis'.
        read : callable, optional
            ``read(path, robot)`` → JointLog; default :meth:`reader` with ``topics``, ``sort``,
            ``profile``, ``columns``.
        topics, sort, profile, columns
            How a path is read (``io.read_log``; ``columns``: a plain CSV's column patterns).
        **options
            The analysis' options (its table) and pass-through ``keywords``.

        Returns
        -------
        The runner's result (``result_type``).

        Raises
        ------
        InvalidParameter
            An option the analysis does not have, or a value its table refuses.
        """
        from .log import JointLog

        read = read or self.reader(topics=topics, sort=sort, profile=profile, columns=columns)
        inputs = () if not isinstance(source, str) else (source,)
        if self.reads == "path":
            extra: dict[str, Any] = {k: v for k, v in (("topics", dict(topics or {})), ("profile", profile)) if v}
            return self.run(source, self.robot_for(None, robot) if robot else None, **extra, **options)
        if self.reads == "source":
            return self.run(source, self.robot_for(None, robot), read=read, topics=dict(topics or {}),
                            inputs=inputs, **options)
        if self.reads == "estimate":
            return self.run(source, self.robot_for(None, robot), inputs=options.pop("inputs", ()), **options)
        log = source if isinstance(source, JointLog) else read(str(source), _model(robot))
        return self.run(log, self.robot_for(log, robot), inputs=inputs, **options)


def _model(robot: RobotModel | str | None) -> RobotModel | None:
    """The robot model of a model, a built-in name or a robot file; None for None."""
    from .robot import load_robot

    return load_robot(robot) if isinstance(robot, str) else robot


def _analyses(*entries: Analysis) -> dict[str, Analysis]:
    return {a.name: a for a in entries}


ANALYSES: dict[str, Analysis] = _analyses(
    Analysis("inspect", "Log summary", "mrrtool.summary:summarize", "mrrtool.summary:LogSummary",
             reads="path", schema="mrrtool.inspect", keywords=("topics", "profile")),
    Analysis("identify-friction", "Friction identification", "mrrtool.friction.identification:identify_friction",
             "mrrtool.friction.identification:FrictionFit", schema="mrrtool.friction",
             options="mrrtool.friction.identification:OPTIONS",
             plot="mrrtool.plots.friction:plot_friction", summary="mrrtool.report:friction_summary",
             section="mrrtool.demo:friction_section", report_options={"method": "lsq"}),
    Analysis("identify-dynamics", "Friction under rigid-body dynamics", "mrrtool.dynamics.identification:identify_dynamics",
             "mrrtool.dynamics.identification:DynamicsFit", schema="mrrtool.dynamics",
             options="mrrtool.dynamics.identification:OPTIONS"),
    Analysis("replay-controller", "Controller replay", "mrrtool.replay:replay_controller",
             "mrrtool.replay:ReplayResult", schema="mrrtool.replay", plot="mrrtool.plots.control:plot_replay",
             section="mrrtool.demo:replay_section", options="mrrtool.replay:REPLAY_OPTIONS"),
    Analysis("active-experiment", "Active-mode experiment (Figs. 3.4-3.7)", "mrrtool.replay:replay_controller",
             "mrrtool.replay:ReplayResult", plot="mrrtool.plots.control:plot_active_experiment",
             section="mrrtool.demo:replay_section", robot="mrr-3dof", options="mrrtool.replay:REPLAY_OPTIONS"),
    Analysis("replay-controller passive", "Passive-mode test", "mrrtool.replay:passive_test",
             "mrrtool.replay:PassiveResult", schema="mrrtool.replay", plot="mrrtool.plots.control:plot_passive",
             section="mrrtool.demo:passive_section", options="mrrtool.replay:PASSIVE_OPTIONS"),
    Analysis("estimate-door", "Door estimation", "mrrtool.door_source:estimate_door_from_source",
             "mrrtool.door:DoorEstimate", reads="source", schema="mrrtool.door",
             plot="mrrtool.plots.door:plot_door_estimate", summary="mrrtool.report:door_summary",
             section="mrrtool.demo:door_section", robot="mobile-mrr", options="mrrtool.door_source:OPTIONS",
             keywords=("read", "topics")),
    Analysis("plan-path", "Base path planning", "mrrtool.planning:plan_from_options", "mrrtool.planning:BasePath",
             reads="estimate", schema="mrrtool.path", plot="mrrtool.plots.path:plot_base_path",
             summary="mrrtool.report:path_summary", robot="mobile-mrr", options="mrrtool.planning:OPTIONS"),
    Analysis("detect-faults", "Fault detection", "mrrtool.faults.options:run_detection",
             "mrrtool.faults.detector:Detection", schema="mrrtool.detection",
             plot="mrrtool.plots.faults:plot_detection", summary="mrrtool.report:detection_summary",
             section="mrrtool.demo:faults_section", finding="any_alarm", report_options={"threshold": "glr", "history": True},
             per_joint=True, options="mrrtool.faults.options:DETECT_OPTIONS", keywords=("history",)),
    Analysis("door-task", "Door task: multi-mode vs all-active", "mrrtool.demo:compare_door_tasks",
             "mrrtool.demo:DoorTaskComparison", reads="logs", schema="mrrtool.door-task-logs",
             plot="mrrtool.plots.door_task:plot_door_task", section="mrrtool.demo:door_task_section",
             robot="mobile-mrr"),
    Analysis("formats", "Log formats (every reader)", "mrrtool.demo:check_formats", "mrrtool.demo:FormatCheck",
             reads="logs", schema="mrrtool.formats", section="mrrtool.demo:formats_section"),
)


def get(name: str) -> Analysis:
    """The analysis called ``name``.

    Parameters
    ----------
    name : an analysis' name (``names()`` lists them).

    Returns
    -------
    Analysis

    Raises
    ------
    InvalidParameter
        For a name that is not in the registry.

    Examples
    --------
    >>> from mrrtool import analyses
    >>> door = analyses.get("estimate-door")
    >>> door.result_type, door.plot
    ('mrrtool.door:DoorEstimate', 'mrrtool.plots.door:plot_door_estimate')
    >>> analyses.get("detect-faults").summarise({"schema": "mrrtool.detection/1", "joints": []})
    ('ok', 'no fault detected', [])
    """
    try:
        return ANALYSES[name]
    except KeyError:
        raise InvalidParameter("analysis", f"unknown analysis {name!r}; known: {', '.join(names())}") from None


def names() -> list[str]:
    """Every analysis' name, sorted."""
    return sorted(ANALYSES)


def for_schema(schema: str) -> Analysis | None:
    """The analysis whose results carry ``schema`` (the name before ``/``, or a full schema)."""
    name = schema.split("/")[0]
    return next((a for a in ANALYSES.values() if a.schema == name), None)
