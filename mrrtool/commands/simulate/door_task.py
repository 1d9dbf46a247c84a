"""``mrrtool simulate door-task``: the whole door task of thesis ch. 4 (sec. 4.5-4.6)."""

from __future__ import annotations

import click

from ...errors import BadInput
from ...experiments.scenarios import scenario_robot
from .._common import check_plot_path, emit_json, info, warn, write_output, write_plot
from .._types import OutputFile
from . import scenario_command, simulation_progress, write_simulated


@scenario_command(
    "door-task",
    click.option("--compare", is_flag=True,
                 help="Run the thesis's comparison cases instead (multi-mode vs all-active, heading and base "
                      "errors) and print the table; -o receives it (Markdown, or JSON for a .json name)."),
    click.option("--json", "as_json", is_flag=True, help="With --compare: JSON on stdout; else the run's summary."),
    click.option("--plot", "plot_path", type=OutputFile(), callback=check_plot_path, default=None, metavar="FILE",
                 help="Figure of the run (door angle, wrist torques and forces, base path)."),
    flags={"estimation_angle_deg": "open_angle_deg"},
)
def command(out, fmt, compare, as_json, plot_path, **options):
    """Grasped knob -> trial opening by J2 (estimation) -> estimate-door -> plan-path -> J1, J4, J5
    passive, J2/J3 to theta2d/theta3d -> the base drives the path and pulls the door open.

    Every joint runs the thesis's controllers on its own sensors, closed loop: the distributed
    law Eq. (3.11)-(3.35) when active, Eq. (3.7) when passive; the log records their settings,
    so `mrrtool replay-controller LOG` recomputes every command.

    The log's meta "phases" marks the estimation phase, so `mrrtool estimate-door LOG` uses it.
    --duration does not apply (the plan sets the length).

    A push door (--door-opens push) is pushed open for the estimation only: the thesis's method
    pulls doors open, so the command writes the log of the phases run and exits with 3.

    \b
    Examples:
      mrrtool simulate door-task -o door.csv && mrrtool estimate-door door.csv
      mrrtool simulate door-task --heading-offset-deg 2 -o door2.mcap
      mrrtool simulate door-task --compare
    """
    from ...experiments.door_task import (  # the plant (numba, scipy): not at --help
        PushDoorRefused,
        comparison_table,
        door_task_comparison,
        door_task_settings,
        run_door_task,
    )
    from ...output import dumps

    config, case = door_task_settings(options)
    robot = scenario_robot(options["robot"])
    if compare:
        rows = door_task_comparison(robot, config=config)
        data: dict[str, object] = {"schema": "mrrtool.door-task-comparison/1", "rows": [r.to_dict() for r in rows]}
        mm = next((r for r in rows if r.case == "multi-mode, base error 2 cm"), None)
        aa = next((r for r in rows if r.case.startswith("all-active")), None)
        if mm and aa:
            data["internal_force_ratio"] = aa.peak_lateral_force_n / max(mm.peak_lateral_force_n, 1e-9)
            data["wrist_torque_ratio"] = aa.peak_wrist_torque_nm / max(mm.peak_wrist_torque_nm, 1e-9)
        table = comparison_table(rows)
        if as_json:
            emit_json(data)
        else:
            click.echo(table)
            if "internal_force_ratio" in data:
                click.echo(f"\nall-active / multi-mode at 2 cm base error: lateral force x{data['internal_force_ratio']:.1f}, "
                           f"wrist torque x{data['wrist_torque_ratio']:.1f}")
        write_output(out, dumps(data) + "\n" if out.endswith(".json") else table + "\n")
        info(f"wrote {out}")
        return 0
    try:
        with simulation_progress("door-task") as bar:
            run = run_door_task(robot, config=config, progress=bar, **case)
    except PushDoorRefused as refused:  # the log of the phases run, then the refusal (exit 3)
        write_simulated(refused.log, out, fmt)
        raise BadInput(f"{refused}; {out} holds the phases run") from None
    s = run.summary
    for w in run.estimate.warnings:
        warn(f"estimate-door: {w}")
    info(f"{s['mode']}: door {s['final_door_angle_deg']:.1f} deg, peak wrist torque {s['peak_wrist_torque_nm']:.2f} N m, "
         f"peak lateral force {s['peak_lateral_force_n']:.1f} N, joint-limit margin {s['joint_limit_margin_deg']:.1f} deg, "
         f"{'success' if s['success'] else 'FAILED'}")
    if as_json:
        emit_json({"schema": "mrrtool.door-task/1", **s})
    code = write_simulated(run.log, out, fmt)
    write_plot(plot_path, "door-task", run.log)
    return code
