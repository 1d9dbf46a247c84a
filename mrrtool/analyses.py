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
- ``"logs"``: ``runner(logs, *, inputs=paths, **options)`` over several logs at once (the demo's
  comparisons across files).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from .errors import InvalidParameter

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .log import JointLog
    from .robot import RobotModel

Reads = Literal["log", "path", "estimate", "logs"]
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

    def run_function(self) -> Callable[..., Any]:
        """The library runner itself (imports its module)."""
        runner: Callable[..., Any] = load_attribute(self.runner)
        return runner

    def run(self, *args: Any, **options: Any) -> Any:
        """Call the library runner (see ``reads`` for its arguments)."""
        return self.run_function()(*args, **options)

    def draw(self, *args: Any, **kwargs: Any) -> Figure:
        """The analysis' figure of a result; InvalidParameter if it has none."""
        if self.plot is None:
            raise InvalidParameter("analysis", f"{self.name} has no figure")
        figure: Figure = load_attribute(self.plot)(*args, **kwargs)
        return figure

    def summarise(self, data: dict) -> Summary | None:
        """(status, finding, key figures) of a result dict; None without a summary function."""
        return None if self.summary is None else load_attribute(self.summary)(data)

    def read(self, path: str, robot: str | None = None, *, topics: dict[str, str] | None = None,
             sort: bool = False, profile: str | None = None) -> tuple[JointLog, RobotModel]:
        """Read ``path`` and pick its robot: ``robot`` if given, else the one the log records
        (a built-in), else this analysis' default; restricted to the log's joints."""
        from .io import read_log
        from .robot import load_robot, robot_for_log

        given = load_robot(robot) if robot else None
        log = read_log(path, robot=given, topics=topics, sort=sort, profile=profile,
                       drop_incomplete_joints=self.per_joint)
        return log, robot_for_log(log, given, default=self.robot).for_joints(log.joint_names)


def _analyses(*entries: Analysis) -> dict[str, Analysis]:
    return {a.name: a for a in entries}


ANALYSES: dict[str, Analysis] = _analyses(
    Analysis("inspect", "Log summary", "mrrtool.summary:summarize", "mrrtool.summary:LogSummary",
             reads="path", schema="mrrtool.inspect"),
    Analysis("identify-friction", "Friction identification", "mrrtool.friction_id:identify_friction",
             "mrrtool.friction_id:FrictionFit", schema="mrrtool.friction",
             plot="mrrtool.plots.friction:plot_friction", summary="mrrtool.report:friction_summary",
             section="mrrtool.demo:friction_section", report_options={"method": "lsq"}),
    Analysis("replay-controller", "Controller replay", "mrrtool.analyses:replay_controller",
             "mrrtool.replay:ReplayResult", schema="mrrtool.replay", plot="mrrtool.plots.control:plot_replay",
             section="mrrtool.demo:replay_section"),
    Analysis("active-experiment", "Active-mode experiment (Figs. 3.4-3.7)", "mrrtool.analyses:replay_controller",
             "mrrtool.replay:ReplayResult", plot="mrrtool.plots.control:plot_active_experiment",
             section="mrrtool.demo:replay_section", robot="mrr-3dof"),
    Analysis("replay-controller passive", "Passive-mode test", "mrrtool.analyses:passive_test",
             "mrrtool.replay:PassiveResult", schema="mrrtool.replay", plot="mrrtool.plots.control:plot_passive",
             section="mrrtool.demo:passive_section"),
    Analysis("estimate-door", "Door estimation", "mrrtool.door:estimate_door", "mrrtool.door:DoorEstimate",
             schema="mrrtool.door", plot="mrrtool.plots.door:plot_door_estimate",
             summary="mrrtool.report:door_summary", section="mrrtool.demo:door_section", robot="mobile-mrr"),
    Analysis("plan-path", "Base path planning", "mrrtool.planning:plan_path", "mrrtool.planning:BasePath",
             reads="estimate", schema="mrrtool.path", plot="mrrtool.plots.path:plot_base_path",
             summary="mrrtool.report:path_summary", robot="mobile-mrr"),
    Analysis("detect-faults", "Fault detection", "mrrtool.analyses:detect_faults",
             "mrrtool.faults.detector:Detection", schema="mrrtool.detection",
             plot="mrrtool.plots.faults:plot_detection", summary="mrrtool.report:detection_summary",
             section="mrrtool.demo:faults_section", finding="any_alarm", report_options={"threshold": "glr", "history": True},
             per_joint=True),
    Analysis("door-task", "Door task: multi-mode vs all-active", "mrrtool.demo:compare_door_tasks",
             "mrrtool.demo:DoorTaskComparison", reads="logs", schema="mrrtool.door-task-comparison",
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


# --------------------------------------------------------------------------------------
# runners that give a library function the registry's call (``reads == "log"``)


def detect_faults(log: JointLog, robot: RobotModel, *, threshold: Any = "glr", settings: Any = None,
                  calibration: Any = None, theta0_pct: float = 0.0, isolate_faults: bool = True, history: bool = False,
                  inputs: tuple = (), **fields: Any) -> Any:
    """Fault detection, Eq. (5.21)-(5.23); ``history`` keeps the per-sample residuals (for figures).

    ``threshold`` is a ``ThresholdSpec`` or a method name for ``parse_threshold`` (then ``fields``
    may hold its other fields: ``window``, ``margin``, ``h``...); ``settings`` is the
    ``EstimatorSettings``, or None to build them from ``fields`` (``estimator``, ``adaptation``,
    ``alpha``...)."""
    from dataclasses import fields as fields_of

    from .faults.detector import detect
    from .faults.estimator import EstimatorSettings
    from .faults.thresholds import ThresholdSpec, parse_threshold

    of_estimator = {f.name for f in fields_of(EstimatorSettings)} if settings is None else set()
    of_threshold = ({f.name for f in fields_of(ThresholdSpec)} - {"method", "value"}
                    if not isinstance(threshold, ThresholdSpec) else set())
    for name in fields:
        if name not in of_estimator | of_threshold:
            raise InvalidParameter(name, "not an option of detect-faults (a field of the threshold or "
                                         "estimator settings)")
    if settings is None:
        settings = EstimatorSettings(**{k: v for k, v in fields.items() if k in of_estimator})
    if not isinstance(threshold, ThresholdSpec):
        threshold = parse_threshold(threshold, **{k: v for k, v in fields.items() if k in of_threshold})
    return detect(log, robot, estimator=settings, threshold=threshold, calibration=calibration,
                  theta0_pct=theta0_pct, isolate_faults=isolate_faults, history=history, inputs=tuple(inputs))


def replay_controller(log: JointLog, robot: RobotModel, *, gains: Mapping[str, float] | None = None,
                      resimulate: bool = False, friction: str = "static", noise: str = "realistic",
                      seed: int | None = None, inputs: tuple = ()) -> Any:
    """The controller, Eq. (3.11)-(3.35), over a log: open loop (recompute the command from the
    logged signals), or with ``resimulate`` closed loop on the built-in plant; ``gains`` override
    the robot file's controller gains."""
    from .replay import replay_closed_loop, replay_open_loop

    overrides = dict(gains) if gains else None
    if resimulate:
        return replay_closed_loop(log, robot, overrides=overrides, friction=friction, noise=noise, seed=seed,
                                  inputs=tuple(inputs))
    return replay_open_loop(log, robot, overrides=overrides, inputs=tuple(inputs))


def passive_test(log: JointLog, robot: RobotModel, *, joint: str | None = None, motion_threshold: float = 5e-5,
                 inputs: tuple = ()) -> Any:
    """The passive-mode compensation test, Table 3.1 (the robot gives only the gear ratio and,
    for a load-dependent joint, Fc, g1, g2 for identifying F_m)."""
    from .replay import passive_analysis

    return passive_analysis(log, joint=joint, motion_threshold=motion_threshold, robot=robot,
                            inputs=tuple(inputs))
