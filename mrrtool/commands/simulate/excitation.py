"""``mrrtool simulate excitation``: a Fourier-series excitation of a URDF arm with known friction."""

from __future__ import annotations

from . import scenario_command, simulated, write_simulated


@scenario_command("excitation")
def command(out, fmt, **options):
    """Every joint of the robot file's chain follows a random 5-harmonic Fourier series (Swevers et
    al. 1997) within its position and velocity limits; tau_s = the URDF inertials' inverse dynamics +
    asymmetric friction (truth: friction_link) + noise. Needs Pinocchio (pip install 'mrrtool[dynamics]').

    \b
    Example:
      mrrtool robot from-urdf panda.urdf -o panda.toml
      mrrtool simulate excitation --robot panda.toml -o excitation.csv
      mrrtool identify-dynamics excitation.csv --robot panda.toml --json
    """
    return write_simulated(simulated("excitation", **options), out, fmt)
