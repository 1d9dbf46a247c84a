"""``mrrtool simulate passive-test``: Table 3.1, torque to turn a passive joint."""

from __future__ import annotations

from . import scenario_command, simulated, write_simulated


@scenario_command("passive-test")
def command(out, fmt, **options):
    """A compliant hand turns a passive joint (Eq. 3.7) in both directions, without and with the
    friction compensation F_m; the other joints hold. Analyse with
    `mrrtool replay-controller passive LOG`.

    \b
    Example:
      mrrtool simulate passive-test -o passive.csv && mrrtool replay-controller passive passive.csv
    """
    return write_simulated(simulated("passive-test", **options), out, fmt)
