"""``mrrtool detect-faults LOG`` and ``mrrtool detect-faults calibrate LOG -o thresholds.json``.

``detect-faults`` is a click group whose first argument, when it is not a sub-verb, is the LOG of
the default action (``run``), so ``detect-faults LOG --json`` and ``detect-faults calibrate ...``
both work.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys

import click

from .. import analyses
from ..ci import LogOutcome
from ..errors import Interrupted, MrrError, UsageError
from ..faults.options import CALIBRATE_OPTIONS, DETECT_OPTIONS, detector_setup, run_calibration
from ..faults.settings import BAD_ROW_ACTIONS
from ..options import check_options
from ..validate import DAY_S
from ._base import DefaultGroup
from ._ci import ci_options, ci_results
from ._common import (
    check_plot_path,
    emit_json,
    info,
    log_options,
    optional_robot,
    robot_option,
    warn,
    write_output,
    write_plot,
)
from ._options import library_options
from ._types import COMPRESSION, Finite, InputFile, OutputFile


class _Usage(DefaultGroup):
    def format_usage(self, ctx, formatter):
        formatter.write_usage(ctx.command_path, "LOG [OPTIONS] | calibrate FAULT_FREE_LOG -o FILE")

    def format_options(self, ctx, formatter):
        """The options of the default verb ``run`` (what ``detect-faults LOG`` takes), then the sub-verbs."""
        run_cmd = self.commands[self.default]
        rows = [r for r in (p.get_help_record(ctx) for p in run_cmd.get_params(ctx) if isinstance(p, click.Option))
                if r is not None]
        with formatter.section("Options (of `detect-faults LOG`, the default verb `run`)"):
            formatter.write_dl(rows)
        self.format_commands(ctx, formatter)


def _load(log_reader, path, robot_spec, drop_incomplete_joints=False, digest=False):
    from ..jit import start  # numba: not at --help
    from ..robot import robot_for_log

    robot = optional_robot(robot_spec)
    start()  # the kernels run after the read anyway: a CSV is then parsed by compiled code too
    log = log_reader(path, robot, drop_incomplete_joints=drop_incomplete_joints, digest=digest)
    chosen = robot_for_log(log, robot)
    if robot is None:
        where = "the log's robot" if log.meta.get("robot") == chosen.name else "the default robot"
        info(f"no --robot given; using {where} {chosen.name} for each joint's drive and nominal friction")
    return log, chosen


@click.group("detect-faults", cls=_Usage, invoke_without_command=False)
def command():
    """Distributed actuator-fault detection (thesis ch. 5): per joint, from its own τ_cmd, τ_s, q̇.

    \b
    Examples:
      mrrtool detect-faults run.mcap --json
      mrrtool detect-faults calibrate fault_free.mcap -o thresholds.json
      mrrtool detect-faults run.mcap --threshold adaptive --calibration thresholds.json --fail-on-fault
      mrrtool detect-faults run.mcap --threshold cusum --adaptation normalized --plot faults.png
      robot_logger | mrrtool detect-faults - --follow

    \b
    `detect-faults LOG ...` runs the default sub-verb `run`, whose options follow. The default
    residual evaluation is glr: the CUSUM for steps and a GLR slope-change test for drifts, the
    best of the methods in `mrrtool evaluate-detector` (docs/design.md, Fault isolation and drift
    detection); the thesis's sliding window is `--threshold sliding`.
    """


# library parameters of the settings objects → the click parameter that sets them
_FLAGS = {"method": "threshold", "value": "threshold"}


@command.command("run", flags=_FLAGS)
@click.argument("log", type=InputFile(), metavar="LOG")
@robot_option()
@log_options
@library_options(DETECT_OPTIONS)
@click.option("--json", "as_json", is_flag=True, help="Machine output (schema mrrtool.detection/1) on stdout.")
@click.option("--fail-on-fault", is_flag=True, help="Exit 1 if any joint raised an alarm.")
@click.option("--residuals", "residuals_out", type=OutputFile(), default=None, metavar="OUT",
              help="Write e, thresholds, statistic and alarms per joint as a time series (.csv or .mcap/.bag/.db3).")
@click.option("--plot", "plot_out", type=OutputFile(), callback=check_plot_path, default=None, metavar="FILE",
              help="Figure (png/svg/pdf): τ_f vs τ̂_f, e with threshold, zoom on the alarm.")
@click.option("--follow", is_flag=True,
              help="Read LOG as it is written and print alarms as JSON lines, a summary on stderr: a CSV (- for "
                   "stdin, .csv.gz too), an MCAP or ROS1 bag being recorded (signals found by type as for files), "
                   "or a Foxglove WebSocket server ws://HOST:PORT (needs mrrtool[live]; reconnects when it goes "
                   "away). A file is followed like `tail -F` until Ctrl-C, SIGTERM, --idle-timeout or the "
                   "recorder closing it; a new file at the path is read from its start with a fresh detector.")
@click.option("--idle-timeout", type=Finite(0, DAY_S, min_open=True), default=None, metavar="S",
              help="--follow: stop after S seconds without a new sample (compiling does not count) [default: never].")
@click.option("--events", "events_out", type=OutputFile(), default=None, metavar="OUT.mcap",
              help="Also write the events (alarm, clear, isolation) as an MCAP channel /mrrtool/events "
                   "(foxglove.Log JSON) on the recording's time, for Foxglove's timeline; with or without --follow.")
@ci_options
@click.option("--compression", type=COMPRESSION, default=None,
              help="Chunk compression of a --residuals .mcap/.bag [default: zstd in .mcap, none in .bag].")
@click.option("--on-bad-row", type=click.Choice(BAD_ROW_ACTIONS), default="skip", show_default=True,
              help="--follow: skip a malformed row (warned at most once a second, counted in the summary) "
                   "or stop with exit 3.")
def run(log, robot_spec, log_reader, as_json, fail_on_fault, residuals_out, plot_out, follow, idle_timeout, on_bad_row,
        events_out, junit_out, annotate, compression, **options):
    """Detect actuator faults in LOG (the default; `detect-faults LOG` is the same).

    Per joint: filtered torque τ_f vs its estimate τ̂_f (Eq. 5.21), prediction error e and the
    chosen residual evaluation; the first alarm is classified (free-swinging, ramp, saturated,
    unknown). With ground truth in the log (simulated runs) the delay and false alarms are shown.
    """
    from ..output import to_jsonable
    from ..robot import load_robot

    if residuals_out == "-":
        raise UsageError("--residuals -: the residuals are a file of their own (a CSV with its sidecar, or "
                         ".mcap/.bag/.db3) while stdout carries the detection; give a file name")
    if events_out == "-":
        raise UsageError("--events -: the events are an MCAP file of their own; give a file name (OUT.mcap)")
    if follow:
        if junit_out or annotate:
            raise UsageError("--junit and --annotate report a whole log: run without --follow")
        if residuals_out or plot_out:
            raise UsageError("--follow prints alarms as JSON lines as they happen; --residuals and --plot "
                             "need the whole log: run without --follow")
        from ..follow import FollowMonitor  # the compiled kernels: only when following

        setup = detector_setup(check_options(DETECT_OPTIONS, options))
        for note in setup.notes:
            warn(note)
        monitor = FollowMonitor(log, load_robot(robot_spec), estimator=setup.estimator, threshold=setup.threshold,
                                calibration=setup.calibration, theta0_pct=setup.theta0_pct, idle_timeout=idle_timeout,
                                on_bad_row=on_bad_row, topics=log_reader.keywords.get("topics"))
        return _follow(monitor, fail_on_fault, events_out, log)
    if idle_timeout is not None or on_bad_row != "skip":
        raise UsageError("--idle-timeout and --on-bad-row apply to --follow")
    # each joint is detected from its own signals (the registry's per_joint): another joint's missing
    # or NaN column leaves that joint out (noted) instead of refusing the log
    analysis = analyses.get("detect-faults")
    # the result's JSON names the log by its sha256: taken beside the read when it will be written
    data, robot = _load(log_reader, log, robot_spec, drop_incomplete_joints=analysis.per_joint,
                        digest=bool(as_json or junit_out or annotate))
    det = analysis.run(data, robot, inputs=(log,), history=bool(residuals_out or plot_out or events_out), **options)
    for note in det.notes:
        warn(note)
    if events_out:
        from ..faults.stream import detection_events
        from ..io.events import event_file

        with event_file(events_out, inputs=(log,), source=log) as sink:
            for e in detection_events(det):
                sink.add(e.to_dict(), data.t0_ns)
        info(f"wrote {sink.count} events to {events_out}")
    if residuals_out:
        from ..faults.detector import residual_log
        from ..io import write_log

        write_log(residual_log(det, data), residuals_out, inputs=(log,), compression=compression)
        info(f"wrote residuals to {residuals_out}")
    write_plot(plot_out, "detect-faults", det, (log,))
    code = 1 if (fail_on_fault and det.any_alarm) else 0
    doc = to_jsonable(det.to_dict()) if (as_json or junit_out or annotate) else {}  # its sha256: only when written
    if junit_out or annotate:
        ci_results([LogOutcome(log, code, doc)], "detect-faults", junit_out, annotate, (log,))
    if as_json:
        emit_json(doc)
    else:
        click.echo(_table(det))
    return code


def _fmt(v, spec="{:.4g}"):
    return "-" if v is None else spec.format(v)


def _table(det) -> str:
    truth = bool(det.truth)
    unit = det.threshold.unit or "unitless"
    head = (f"{'joint':8s} {'alarm':5s} {'first_s':>9s} {'change_s':>9s} {'type':14s} {'conf':>5s} {'runner-up':14s} "
            f"{'peak|e|':>9s} {'threshold':>9s}")
    if truth:
        head += f" {'T_f':>7s} {'delay_ms':>8s} {'false':>5s}"
    title = (f"detect-faults: estimator {det.estimator.estimator}/{det.estimator.adaptation}, "
             f"threshold {det.threshold.label} ({unit}), {det.t.size} samples, {det.t[-1] - det.t[0]:.2f} s; "
             "peak|e| in N·m")
    lines = [title, head]
    for j in det.joints:
        d = j.to_dict(det.t)
        iso = d["isolation"] or {}
        row = (f"{j.name:8s} {('yes' if d['alarm'] else 'no'):5s} {_fmt(d['first_alarm_s'], '{:.3f}'):>9s} "
               f"{_fmt(d['change_time_s'], '{:.3f}'):>9s} "
               f"{(d['fault_type'] or '-'):14s} {_fmt(d['fault_confidence'], '{:.2f}'):>5s} "
               f"{(iso.get('runner_up') or '-'):14s} "
               f"{d['peak_residual']:9.3g} {d['threshold']:9.3g}")
        if truth:
            row += f" {_fmt(j.truth_fault_s, '{:.3f}'):>7s} {_fmt(j.delay_ms, '{:.1f}'):>8s} {_fmt(j.false_alarms, '{:d}'):>5s}"
        lines.append(row)
    return "\n".join(lines)


def _follow(monitor, fail_on_fault: bool, events_out=None, log="") -> int:
    """Events as JSON lines on stdout (and into ``events_out``), notices on stderr, until the input
    ends or Ctrl-C/SIGTERM."""
    from ..follow import Notice
    from ..io.events import event_file
    from ..output import to_jsonable

    try:
        with event_file(events_out, (log,), log) if events_out else contextlib.nullcontext() as sink:
            with contextlib.suppress(KeyboardInterrupt, Interrupted):  # SIGTERM (Interrupted) ends it as Ctrl-C does
                for item in monitor.events():
                    if isinstance(item, Notice):
                        warn(item.message)
                        continue
                    event = to_jsonable(item.to_dict())
                    sys.stdout.write(json.dumps(event) + "\n")
                    sys.stdout.flush()
                    if sink is not None:
                        sink.add(event, monitor.t0_ns)
    except MrrError as err:
        if not monitor.compiling:
            raise
        _leave_compiling(f"mrrtool: error: {err}", err.exit_code)
    info(monitor.summary())
    code = 1 if (fail_on_fault and monitor.first_alarm) else 0
    if monitor.compiling:
        _leave_compiling("", code)
    return code


def _leave_compiling(message: str, code: int) -> None:
    """Exit at once while the kernels still compile in their thread: tearing the interpreter (and
    LLVM) down under it can abort the process (an LLVM assertion) instead of ending cleanly."""
    with contextlib.suppress(OSError, ValueError):
        if message:
            print(message, file=sys.stderr)
        sys.stdout.flush()
        sys.stderr.flush()
    os._exit(code)


@command.command("calibrate", flags=_FLAGS)
@click.argument("log", type=InputFile(), metavar="FAULT_FREE_LOG")
@click.option("-o", "--out", "out", type=OutputFile(), required=True, metavar="FILE",
              help="thresholds.json to write (- for stdout).")
@robot_option()
@log_options
@library_options(CALIBRATE_OPTIONS)
def calibrate_cmd(log, out, robot_spec, log_reader, **options):
    """Measure ρc, tc per joint on a fault-free log and write thresholds.json.

    ρc, tc are the adaptive dead zone's parameters, Eq. (5.44): use the same estimator options
    here as in the detection that reads the file.
    """
    from ..output import dumps

    data, robot = _load(log_reader, log, robot_spec, digest=True)
    cal = run_calibration(data, robot, inputs=(log,), **check_options(CALIBRATE_OPTIONS, options))
    for note in cal.notes:
        warn(note)
    write_output(out, dumps(cal.to_dict()) + "\n", inputs=(log,))
    for name, c in cal.joints.items():
        info(f"{name}: rho_c = {c.rho_c:.4g} N·m, t_c = {c.t_c:.3f} s")
    return 0
