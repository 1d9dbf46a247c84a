"""Project errors. Each carries the process exit code the CLI maps it to.

Exit codes (ARCHITECTURE.md): 0 ok, 1 finding asked for (e.g. ``--fail-on-fault``),
2 usage error, 3 bad input data, 4 analysis did not converge / not enough excitation, 70 bug.
"""


class MrrError(Exception):
    """Base of every error mrrtool raises on purpose. The message is one line for the user."""

    exit_code = 70


class UsageError(MrrError):
    """The command line or an option value is wrong."""

    exit_code = 2


class BadInput(MrrError):
    """An input file is missing, unreadable, malformed or inconsistent."""

    exit_code = 3


class MissingSignal(BadInput):
    """A signal an analysis needs is not in the log."""


class NotConverged(MrrError):
    """An analysis could not produce a trustworthy answer (no convergence, no excitation)."""

    exit_code = 4
