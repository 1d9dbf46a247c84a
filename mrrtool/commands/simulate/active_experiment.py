"""``mrrtool simulate active-experiment``: the 3-DOF active-mode experiment (sec. 3.4.2, Figs. 3.4–3.7)."""

from __future__ import annotations

from . import scenario_command, simulated, write_simulated


@scenario_command("active-experiment")
def command(out, fmt, **options):
    """3-DOF MRR of Table 3.2, every joint active under the distributed controller
    (Eq. 3.11-3.35) at 1 kHz, tracking 0.5·Amp·(1 − cos(πnt/20)) with (Amp, n) = (30°, 4),
    (20°, 6), (15°, 8) for j1, j2, j3. The log holds the signals of Figs. 3.4-3.7 (reference and
    measured angle, tracking error, torque sensor, command) and the controller settings, so the
    controller replay reproduces the logged command and the report draws the four figures.

    \b
    Examples:
      mrrtool simulate active-experiment -o active.mcap
      mrrtool replay-controller active.mcap
      mrrtool report --active active.mcap -o report/
    """
    return write_simulated(simulated("active-experiment", **options), out, fmt)
