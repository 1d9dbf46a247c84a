"""The Python API: each analysis as one function, with the options and defaults of its command.

``mrrtool.identify_friction(log, method="filtered")`` is ``mrrtool identify-friction LOG --method
filtered``: the keywords are the analysis' options as its library table declares them
(``mrrtool.options``; docs/cli.md lists them), checked by the library, so a default, a unit or a
range is the same in both. ``log`` is a :class:`~mrrtool.log.JointLog` or a path; ``robot`` a
:class:`~mrrtool.robot.RobotModel`, a built-in name or a robot file, else the one the log names,
else the analysis' default. ``topics``, ``sort`` and ``profile`` say how a path is read
(:func:`mrrtool.io.read_log`). Every function runs its analysis through the registry
(:mod:`mrrtool.analyses`), as the commands and ``mrrtool batch`` do; none imports click.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .door import DoorEstimate
    from .dynamics.identification import DynamicsFit
    from .faults.detector import Detection
    from .friction import FrictionFit
    from .log import JointLog
    from .planning import BasePath
    from .replay import ReplayResult
    from .robot import RobotModel


def identify_friction(log: JointLog | str | Path, robot: RobotModel | str | None = None, *,
                      topics: Mapping[str, str] | None = None, sort: bool = False, profile: str | None = None,
                      columns: Sequence[str] | None = None,
                      **options: Any) -> FrictionFit:
    """Friction identification (``mrrtool identify-friction``): Eq. (2.22) fitted per joint.

    Parameters
    ----------
    log : JointLog or path
        Needs ``tau_cmd`` and ``dq`` or ``q``; ``tau_s`` for the load term.
    robot : RobotModel or str, optional
        Gear ratios, rotor inertias and the nominal friction; default the log's, else ``mrr-2link``.
    topics, sort, profile, columns
        How a path is read (:func:`mrrtool.io.read_log`; ``columns``: a plain CSV's column patterns).
    **options
        ``method``, ``model``, ``joints``, ``beta``, ``fix``, ``fm_fraction``, ``fit_inertia``
        (``mrrtool.friction.identification.OPTIONS``).

    Returns
    -------
    FrictionFit

    Raises
    ------
    InvalidParameter
        An unknown option or a value out of its range, named by its keyword.
    BadInput, MissingSignal
        The log cannot be read or lacks a signal the fit needs.
    NotConverged
        A fit that does not converge.
    """
    return _run("identify-friction", log, robot, topics, sort, profile, columns, options)


def identify_dynamics(log: JointLog | str | Path, robot: RobotModel | str | None = None, *,
                      topics: Mapping[str, str] | None = None, sort: bool = False, profile: str | None = None,
                      columns: Sequence[str] | None = None,
                      **options: Any) -> DynamicsFit:
    """Friction under rigid-body dynamics (``mrrtool identify-dynamics``), jointly with the inertia.

    The base inertial parameters and each joint's friction of a robot file's kinematic chain, by
    weighted least squares on the joint-torque regressor.

    Parameters
    ----------
    log : JointLog or path
        Needs q (dq optional) and ``tau_s`` (or ``tau_cmd`` with gear ratios) of the chain's joints.
    robot : RobotModel or str
        A robot file with a kinematic chain (made from the arm's URDF).
    topics, sort, profile, columns
        How a path is read (:func:`mrrtool.io.read_log`; ``columns``: a plain CSV's column patterns).
    **options
        ``friction``, ``inertia``, ``holdout``, ``torque``, ``cutoff``, ``v_min``, ``sigmoid_velocity``,
        ``max_samples`` (``mrrtool.dynamics.identification.OPTIONS``).

    Returns
    -------
    DynamicsFit

    Raises
    ------
    InvalidParameter
        An unknown option or a value out of its range, named by its keyword.
    BadInput, MissingSignal
        A robot without a chain, a log without one of its joints or a torque.
    NotConverged
        Too little excitation (the joints named).
    UsageError
        Pinocchio (``pip install 'mrrtool[dynamics]'``) is not installed.
    """
    return _run("identify-dynamics", log, robot, topics, sort, profile, columns, options)


def estimate_door(log: JointLog | str | Path, robot: RobotModel | str | None = None, *,
                  topics: Mapping[str, str] | None = None, sort: bool = False, profile: str | None = None,
                  columns: Sequence[str] | None = None,
                  **options: Any) -> DoorEstimate:
    """Door radius, knob height and hinge from a trial opening (``mrrtool estimate-door``), Eq. (4.6)-(4.9).

    Parameters
    ----------
    log : JointLog or path
        The trial opening: the arm's joints, or (with ``ee_frame`` / ``ee_topic``, a path only)
        the grasp poses of its /tf or a pose topic.
    robot : RobotModel or str, optional
        The door robot; default ``mobile-mrr``.
    topics, sort, profile, columns
        How a path is read (:func:`mrrtool.io.read_log`; ``columns``: a plain CSV's column patterns).
    **options
        ``method``, ``fit``, ``ee_frame``, ``base_frame``, ``ee_topic``, ``window``,
        ``max_radius_sigma``, ``initial_door_angle`` (degrees) (``mrrtool.door_source.OPTIONS``).

    Returns
    -------
    DoorEstimate

    Raises
    ------
    InvalidParameter
        An unknown option, a value out of its range, or poses asked of a JointLog.
    BadInput, MissingSignal
        The log cannot be read or lacks the joint angles or poses.
    NotConverged
        The arc does not determine a circle.
    """
    return _run("estimate-door", log, robot, topics, sort, profile, columns, options)


def detect_faults(log: JointLog | str | Path, robot: RobotModel | str | None = None, *,
                  topics: Mapping[str, str] | None = None, sort: bool = False, profile: str | None = None,
                  columns: Sequence[str] | None = None,
                  history: bool = False, **options: Any) -> Detection:
    """Per-joint actuator-fault detection (``mrrtool detect-faults``), Eq. (5.21)-(5.23).

    Parameters
    ----------
    log : JointLog or path
        Needs ``dq``, ``tau_cmd`` and ``tau_s`` per joint; a joint whose signals are incomplete
        is left out with a note.
    robot : RobotModel or str, optional
        M, γ, the nominal friction and τ_max per joint; default the log's, else ``mrr-2link``.
    topics, sort, profile, columns
        How a path is read (:func:`mrrtool.io.read_log`; ``columns``: a plain CSV's column patterns).
    history : bool
        Keep each joint's per-sample residual, statistic and threshold (what the command's
        ``--residuals`` and ``--plot`` draw on).
    **options
        The estimator's, the residual evaluation's and the run's options
        (``mrrtool.faults.options.DETECT_OPTIONS``): e.g. ``threshold="cusum"``, ``h=30``,
        ``adaptation="normalized"``, ``calibration="thresholds.json"``.

    Returns
    -------
    Detection

    Raises
    ------
    InvalidParameter
        An unknown option or a value out of its range; the adaptive threshold without a calibration.
    BadInput, MissingSignal
        The log or the calibration file cannot be read, or a signal is missing.
    """
    from .errors import InvalidParameter

    if not isinstance(history, bool):
        raise InvalidParameter("history", f"must be True or False, got {history!r}")
    return _run("detect-faults", log, robot, topics, sort, profile, columns, {**options, "history": history})


def replay_controller(log: JointLog | str | Path, robot: RobotModel | str | None = None, *,
                      topics: Mapping[str, str] | None = None, sort: bool = False, profile: str | None = None,
                      columns: Sequence[str] | None = None,
                      **options: Any) -> ReplayResult:
    """The distributed controller over a log (``mrrtool replay-controller``), Eq. (3.11)-(3.35).

    Parameters
    ----------
    log : JointLog or path
        Needs ``q``, ``dq``, ``tau_s``, ``q_des`` (and ``tau_cmd`` to compare with).
    robot : RobotModel or str, optional
        The controller gains and joint modules; default the log's, else ``mrr-2link``.
    topics, sort, profile, columns
        How a path is read (:func:`mrrtool.io.read_log`; ``columns``: a plain CSV's column patterns).
    **options
        ``gains`` ((name, value) pairs or a mapping), ``resimulate``, ``friction``, ``noise``,
        ``seed`` (``mrrtool.replay.REPLAY_OPTIONS``).

    Returns
    -------
    ReplayResult

    Raises
    ------
    InvalidParameter
        An unknown option or gain, or a value out of its range.
    BadInput, MissingSignal
        The log cannot be read or lacks a signal the controller needs.
    """
    return _run("replay-controller", log, robot, topics, sort, profile, columns, options)


def plan_path(estimate: DoorEstimate | Mapping | str | Path, robot: RobotModel | str | None = None,
              **options: Any) -> BasePath:
    """The base path that opens the door (``mrrtool plan-path``), Eq. (4.10)-(4.14).

    Parameters
    ----------
    estimate : DoorEstimate, dict or path
        The door estimate, its ``to_dict()`` or the path of its JSON (``estimate-door --json``).
    robot : RobotModel or str, optional
        The door robot; default ``mobile-mrr``.
    **options
        ``open_angle_deg``, ``start_pose`` (x, y, yaw in degrees), ``resolution_deg``,
        ``resolution_m``, ``door_width``, ``wall``, ``accel_limit``, ``dt``, ``mc_errors``,
        ``mc_runs``, ``seed`` (``mrrtool.planning.OPTIONS``).

    Returns
    -------
    BasePath

    Raises
    ------
    InvalidParameter
        An unknown option or a value out of its range.
    BadInput
        An estimate that is not a door estimate.
    NotConverged
        No valid path to the target angle.
    """
    import json

    from . import analyses
    from .door import DoorEstimate, door_estimate_from_dict

    inputs: tuple = ()
    if isinstance(estimate, (str, Path)):
        inputs = (str(estimate),)
        estimate = door_estimate_from_dict(json.loads(Path(estimate).read_text(encoding="utf-8")),
                                           source=str(estimate))
    elif not isinstance(estimate, DoorEstimate):
        estimate = door_estimate_from_dict(dict(estimate), source="estimate")
    return analyses.get("plan-path").run_on(estimate, robot, inputs=inputs, **options)


def simulate(scenario: str, **options: Any) -> JointLog:
    """A simulated log with ground truth (``mrrtool simulate SCENARIO``).

    Parameters, Returns and Raises as :func:`mrrtool.experiments.scenarios.simulate_scenario`, which
    this runs (a scenario's options are those of its command, by keyword).
    """
    from .experiments.scenarios import simulate_scenario

    return simulate_scenario(scenario, **options)


def analyse(name: str, source: Any, robot: RobotModel | str | None = None, *,
            topics: Mapping[str, str] | None = None, sort: bool = False, profile: str | None = None,
            columns: Sequence[str] | None = None,
            **options: Any) -> Any:
    """Any analysis of the registry by name, as ``mrrtool batch NAME`` runs it.

    Parameters
    ----------
    name : str
        The analysis' name (``mrrtool.analyses.names()``), e.g. ``"replay-controller passive"``.
    source : JointLog, path or DoorEstimate
        What the analysis reads (``Analysis.reads``).
    robot : RobotModel or str, optional
        A model, a built-in name or a robot file; default the log's, else the analysis'.
    topics, sort, profile, columns
        How a path is read (:func:`mrrtool.io.read_log`; ``columns``: a plain CSV's column patterns).
    **options
        The analysis' options (``mrrtool.analyses.get(name).option_table()``).

    Returns
    -------
    The analysis' result (``Analysis.result_type``).

    Raises
    ------
    InvalidParameter
        An unknown analysis or option, or a value out of its range.
    """
    return _run(name, source, robot, topics, sort, profile, columns, options)


def plot(result: Any, **options: Any) -> Figure:
    """The figure of an analysis result (its command's ``--plot``), as a matplotlib Figure.

    In a Jupyter kernel the Figure shows as a PNG when it is the cell's value, without
    ``%matplotlib``; elsewhere save it with ``fig.savefig("x.png")``.

    Parameters
    ----------
    result
        A result of an analysis of the registry (``Detection``, ``FrictionFit``, ``BasePath``...).
    **options
        The plot function's keywords (``zoom_s`` of the fault detection figure...).

    Raises
    ------
    InvalidParameter
        ``result`` is not a result with a figure, or lacks what its figure needs (a detection
        without ``history=True``).
    """
    from . import analyses
    from .errors import InvalidParameter

    kind = f"{type(result).__module__}:{type(result).__qualname__}"
    found = [a for a in analyses.ANALYSES.values() if a.result_type == kind and a.plot]
    if not found:
        raise InvalidParameter("result", f"a {type(result).__name__} has no figure")
    figure = found[0].draw(result, **options)
    _show_figures_in_ipython(type(figure))
    return figure


def _show_figures_in_ipython(figure_type: type) -> None:
    """Register a PNG display of ``figure_type`` in a running IPython (a notebook shows it as a value)."""
    import sys

    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    if shell is None:
        return

    def png(fig: Any) -> bytes:
        import io

        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", bbox_inches="tight")
        return buffer.getvalue()

    shell.display_formatter.formatters["image/png"].for_type(figure_type, png)


def _run(name: str, log: JointLog | str | Path, robot: RobotModel | str | None, topics: Mapping[str, str] | None,
         sort: bool, profile: str | None, columns: Sequence[str] | None, options: dict) -> Any:
    """Run analysis ``name`` on ``log`` through the registry, as ``mrrtool batch`` does."""
    from . import analyses

    source = str(log) if isinstance(log, Path) else log
    return analyses.get(name).run_on(source, robot, topics=topics, sort=sort, profile=profile, columns=columns,
                                     **options)
