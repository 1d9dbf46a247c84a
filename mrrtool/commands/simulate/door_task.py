"""``mrrtool simulate door-task``: the whole door task of thesis ch. 4 (sec. 4.5-4.6)."""

from __future__ import annotations

import click

from ...errors import UsageError
from ...experiments.door_task import MIN_RATE_HZ, DoorTaskConfig, comparison_table, door_task_comparison, run_door_task
from ...output import dumps
from ...robot import load_robot
from .._base import Command
from .._common import check_plot_path, emit_json, info, warn, write_output, write_plot
from .._types import Finite, FiniteList, OutputFile
from . import scenario_options, write_simulated


@click.command("door-task", cls=Command, flags={"estimation_angle_deg": "open_angle_deg"})
@scenario_options("mobile-mrr", None)
@click.option("--radius", type=Finite(0, 10, min_open=True), default=0.84, show_default=True,
              help="Door radius, hinge axis to knob, m.")
@click.option("--knob-height", type=Finite(-5, 5), default=0.40, show_default=True,
              help="Knob height above the arm base {O}, m (0.95 m above the floor with the 0.55 m mount).")
@click.option("--hinge", type=FiniteList(3, -100, 100), default=None, metavar="X,Y,YAW_DEG",
              help="Hinge position in the base frame at the start and the closed leaf's direction in it "
                   "[default: base square to the door, J1 on the knob's normal].")
@click.option("--hinge-side", type=click.Choice(["right", "left"]), default="right", show_default=True,
              help="Hinge side as seen by the robot facing the door.")
@click.option("--leaf-inertia", type=Finite(0, 1e4, min_open=True), default=4.0, show_default=True,
              help="Door leaf inertia about the hinge, kg m^2.")
@click.option("--hinge-friction", type=Finite(0, 1e4), default=10.0, show_default=True,
              help="Hinge friction (the clamp), Coulomb, N m.")
@click.option("--spring", type=Finite(0, 1e4), default=0.0, show_default=True,
              help="Closing spring, N m/rad.")
@click.option("--open-angle-deg", type=Finite(0, 180, min_open=True), default=90.0, show_default=True,
              help="Target door angle, deg.")
@click.option("--base-error", type=Finite(0, 1), default=0.0, show_default=True,
              help="Base tracking error odometry does not see, m (lateral, grows along the path).")
@click.option("--heading-offset-deg", type=Finite(-180, 180), default=0.0, show_default=True,
              help="Error of the base heading the robot believes relative to the door, deg.")
@click.option("--all-active", is_flag=True,
              help="Conventional comparison: J1, J4 position-controlled along the nominal plan.")
@click.option("--unknown-direction", is_flag=True,
              help="Find the opening direction first: J2 pushes, then pulls the knob and the direction with "
                   "the least force build-up wins (meta direction_trials; estimate-door reports it).")
@click.option("--rate", "rate_hz", type=Finite(MIN_RATE_HZ, 1e4), default=250.0, show_default=True,
              help="Log rate = the joints' control rate, Hz (at least 200: below, J2 lags the switch).")
@click.option("--method", type=click.Choice(["geometric", "hyper", "taubin", "kasa"]), default="geometric",
              show_default=True, help="Door estimation method the robot uses (mrrtool.door).")
@click.option("--compare", is_flag=True,
              help="Run the thesis's comparison cases instead (multi-mode vs all-active, heading and base "
                   "errors) and print the table; -o receives it (Markdown, or JSON for a .json name).")
@click.option("--json", "as_json", is_flag=True, help="With --compare: JSON on stdout; else the run's summary.")
@click.option("--plot", "plot_path", type=OutputFile(), callback=check_plot_path, default=None, metavar="FILE",
              help="Figure of the run (door angle, wrist torques and forces, base path).")
def command(robot_spec, noise, seed, duration, out, fmt, radius, knob_height, hinge, hinge_side, leaf_inertia,
            hinge_friction, spring, open_angle_deg, base_error, heading_offset_deg, all_active, unknown_direction, rate_hz,
            method, compare, as_json, plot_path):
    """Grasped knob -> trial opening by J2 (estimation) -> estimate-door -> plan-path -> J1, J4, J5
    passive, J2/J3 to theta2d/theta3d -> the base drives the path and pulls the door open.

    Every joint runs the thesis's controllers on its own sensors, closed loop: the distributed
    law Eq. (3.11)-(3.35) when active, Eq. (3.7) when passive; the log records their settings,
    so `mrrtool replay-controller LOG` recomputes every command.

    The log's meta "phases" marks the estimation phase, so `mrrtool estimate-door LOG` uses it.
    --duration does not apply (the plan sets the length).

    \b
    Examples:
      mrrtool simulate door-task -o door.csv && mrrtool estimate-door door.csv
      mrrtool simulate door-task --heading-offset-deg 2 -o door2.mcap
      mrrtool simulate door-task --compare
    """
    if duration is not None:
        raise UsageError("--duration does not apply to door-task: the planned path sets the length")
    robot = load_robot(robot_spec)
    config = DoorTaskConfig(radius=radius, knob_height=knob_height, hinge=hinge, hinge_side=hinge_side,
                            leaf_inertia=leaf_inertia, hinge_friction=hinge_friction, spring=spring,
                            open_angle_deg=open_angle_deg, noise=noise, seed=seed, rate_hz=rate_hz, method=method,
                            unknown_direction=unknown_direction)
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
    run = run_door_task(robot, config=config, base_error=base_error, heading_offset_deg=heading_offset_deg,
                        all_active=all_active)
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
