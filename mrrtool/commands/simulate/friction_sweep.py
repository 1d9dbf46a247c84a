"""``mrrtool simulate friction-sweep``: constant-velocity runs for friction identification."""

from __future__ import annotations

from . import scenario_command, simulated, write_simulated


@scenario_command("friction-sweep")
def command(out, fmt, **options):
    """Constant-velocity runs in both directions over the Stribeck and viscous regions at several
    loads (Fig. 2.4 data). Truth: the plant's friction parameters; meta: the hold segments.
    The default length is about 110 s; --duration rescales every segment.

    \b
    Example:
      mrrtool simulate friction-sweep -o sweep.csv && mrrtool identify-friction sweep.csv
    """
    return write_simulated(simulated("friction-sweep", **options), out, fmt)
