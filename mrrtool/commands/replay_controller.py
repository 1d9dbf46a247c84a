"""``mrrtool replay-controller LOG`` (open loop / --resimulate) and ``replay-controller passive LOG``."""

from __future__ import annotations

import functools

import click

from .. import analyses
from ..replay_options import PASSIVE_OPTIONS, REPLAY_OPTIONS
from ._base import DefaultGroup
from ._common import (
    check_plot_path,
    emit_json,
    info,
    log_options,
    optional_robot,
    robot_option,
    warn,
    write_plot,
)
from ._options import library_options
from ._types import InputFile, OutputFile


@click.group("replay-controller", cls=DefaultGroup)
def command():
    """Run the distributed controller (Eq. 3.11-3.35) over a recorded log.

    \b
    Open loop (default): recompute u_i, tau_i from the logged q, dq, tau_s, q_des and compare
    with the logged tau_cmd. --resimulate: drive the built-in plant with the logged q_des
    and other gains (--set lambda=30 ...) and report the tracking error.
    `replay-controller passive LOG`: Table 3.1 from a passive-test log.

    \b
    Examples:
      mrrtool replay-controller run.csv
      mrrtool replay-controller run.csv --resimulate --set lambda=15 --json
      mrrtool replay-controller passive passive.csv
    """


def _log_command_options(table, plot_help: str):
    """LOG, --robot, the log reader's options, ``table``'s, --json and --plot (``plot_help``): both subcommands'."""
    decorators = [
        click.argument("log_path", type=InputFile(), metavar="LOG"),
        robot_option(),
        log_options,
        library_options(table),
        click.option("--json", "as_json", is_flag=True, help="Print the result as JSON (schema mrrtool.replay/1)."),
        click.option("--plot", "plot_out", type=OutputFile(), callback=check_plot_path, metavar="FILE",
                     help=plot_help),
    ]

    def decorate(func):
        return functools.reduce(lambda f, decorator: decorator(f), reversed(decorators), func)

    return decorate


@command.command("run", flags={"overrides": "gains"})
@_log_command_options(REPLAY_OPTIONS, "Tracking, error, torque-sensor and command panels.")
def run(log_path, robot_spec, log_reader, as_json, plot_out, **options):
    """Replay the controller over LOG (open loop, or closed loop with --resimulate)."""
    from ..robot import robot_for_log  # numpy: not at --help

    given = optional_robot(robot_spec)
    log = log_reader(log_path, given, digest=as_json)  # --json names the log by its sha256
    robot = robot_for_log(log, given)
    if given is None:
        info(f"no --robot given; using {robot.name}")
    result = analyses.get("replay-controller").run(log, robot, **options, inputs=(log_path,))
    for note in result.notes:
        info(note)
    write_plot(plot_out, "replay-controller", result, (log_path,))
    if as_json:
        emit_json(result.to_dict())
    else:
        click.echo(_table(result))
    return 0


def _fmt(x, spec=".3g"):
    return "-" if x is None else format(x, spec)


def _table(result) -> str:
    lines = [f"controller replay ({result.kind}, robot {result.robot}, lambda {result.gains.lam:g})"]
    if result.kind == "open-loop":
        lines.append(f"{'joint':8s} {'samples':>8s} {'rms dtau':>10s} {'max dtau':>10s} "
                     f"{'rms e':>9s} {'max e':>9s}")
        for j in result.joints:
            lines.append(f"{j.name:8s} {j.n_compared:8d} {_fmt(j.tau_rms_diff):>10s} {_fmt(j.tau_max_diff):>10s} "
                         f"{_fmt(j.tracking_rms_deg, '.4f'):>9s} {_fmt(j.tracking_max_deg, '.4f'):>9s}")
        lines.append("dtau: recomputed minus logged tau_cmd, N m (motor side); e: logged q - q_des, deg")
    else:
        lines.append(f"{'joint':8s} {'rms e':>9s} {'max e':>9s} {'logged rms':>11s} {'logged max':>11s}")
        for j in result.joints:
            lines.append(f"{j.name:8s} {_fmt(j.tracking_rms_deg, '.4f'):>9s} {_fmt(j.tracking_max_deg, '.4f'):>9s} "
                         f"{_fmt(j.logged_tracking_rms_deg, '.4f'):>11s} {_fmt(j.logged_tracking_max_deg, '.4f'):>11s}")
        lines.append("e: resimulated q - logged q_des, deg (logged: the recorded run)")
    return "\n".join(lines)


@command.command("passive")
@_log_command_options(PASSIVE_OPTIONS, "Torque sensor and angle per push.")
def passive(log_path, robot_spec, log_reader, as_json, plot_out, **options):
    """Table 3.1: external torque needed to turn a passive joint, with/without compensation."""
    robot = optional_robot(robot_spec)
    log = log_reader(log_path, robot, digest=as_json)
    result = analyses.get("replay-controller passive").run(log, robot, inputs=(log_path,), **options)
    for note in result.notes:
        warn(note) if "did not turn" in note else info(note)
    write_plot(plot_out, "replay-controller passive", result, (log_path,))
    if as_json:
        emit_json(result.to_dict())
        return 0
    lines = [f"passive joint {result.joint}: external torque to turn it (link side, N m)",
             f"{'direction':10s} {'without (a)':>12s} {'with (b)':>10s} {'b/a':>6s} {'reduction':>10s}"]
    for d, row in result.table.items():
        a = _fmt(row.get("without")) if row.get("without") is not None else (
            f">{row['without_max_reached']:.3g}" if row.get("without_max_reached") is not None else "-")
        b = _fmt(row.get("with")) if row.get("with") is not None else (
            f">{row['with_max_reached']:.3g}" if row.get("with_max_reached") is not None else "-")
        ratio = "-" if row.get("ratio") is None else f"{100 * row['ratio']:.0f} %"
        red = "-" if row.get("reduction") is None else f"{100 * row['reduction']:.0f} %"
        lines.append(f"{d:10s} {a:>12s} {b:>10s} {ratio:>6s} {red:>10s}")
    pred = result.truth.get("breakaway_predicted")
    if pred:
        lines.append("model prediction (truth): " + ", ".join(
            f"{d} {_fmt(v.get('without'))} / {_fmt(v.get('with'))}" for d, v in pred.items()))
    lines += _identified_lines(result.identified)
    click.echo("\n".join(lines))
    return 0


def _identified_lines(ident: dict) -> list[str]:
    """The identified F_m and the reduction computed from it, next to the thesis's Table 3.1."""
    lines = [f"F_m identified from the log ({ident['method']}), N m motor side; reduction = 1 - b/a:",
             f"{'direction':10s} {'F_m':>8s} {'95 % interval':>18s} {'set':>7s} {'reduction':>10s} "
             f"{'95 % interval':>16s} {'thesis':>7s}"]
    for d in ("positive", "negative"):
        row = ident[d]
        fm = row.get("F_m")
        ci = "-" if fm is None else f"[{row['F_m_ci95'][0]:.4f}, {row['F_m_ci95'][1]:.4f}]"
        red = row.get("reduction")
        rci = "-" if red is None else f"[{100 * row['reduction_ci95'][0]:.1f}, {100 * row['reduction_ci95'][1]:.1f}] %"
        lines.append(f"{d:10s} {_fmt(fm, '.4f'):>8s} {ci:>18s} {_fmt(row.get('F_m_set'), '.4f'):>7s} "
                     f"{'-' if red is None else format(100 * red, '.1f') + ' %':>10s} {rci:>16s} "
                     f"{100 * row['thesis_reduction']:.0f} %".rstrip())
    set_from = ident.get("set_source") or "not recorded"
    lines.append(f"measured: a, b, F_m, reduction; set: the F_m the controller ran with ({set_from}); "
                 "thesis: Table 3.1")
    return lines
