"""``mrrtool simulate fault-experiment``: the thesis's fault-detection run (sec. 5.4)."""

from __future__ import annotations

from . import scenario_command, simulated, write_simulated


@scenario_command("fault-experiment")
def command(out, fmt, **options):
    """2-link MRR tracking 0.5·10°·(1 − cos(12πt/30)) at 1 kHz with the distributed controller,
    hand torques ±3 N·m on link 1 at 8 s and 14 s, optional fault. Truth (fault type/joint/time,
    true friction, delivered torque) is stored in the log.

    \b
    Examples:
      mrrtool simulate fault-experiment -o nominal.csv
      mrrtool simulate fault-experiment --fault ramp --fault-joint j2 --ramp-rate 0.05 -o ramp.mcap
    """
    return write_simulated(simulated("fault-experiment", **options), out, fmt)
