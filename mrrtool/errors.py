"""Project errors. Each carries the process exit code the CLI maps it to.

Exit codes (``docs/cli.md``): 0 ok, 1 finding asked for (e.g. ``--fail-on-fault``),
2 usage error, 3 bad input data, 4 analysis did not converge / not enough excitation, 70 bug,
74 the system refused a file operation (disk full, permission denied, read-only, I/O error).

Library code raises these with messages that name Python parameters, never command-line flags;
the commands translate (``mrrtool.commands._base``).
"""

from __future__ import annotations

import signal


class MrrError(Exception):
    """Base of every error mrrtool raises on purpose. The message is one line for the user."""

    exit_code = 70


class UsageError(MrrError):
    """The command line or an option value is wrong."""

    exit_code = 2


class InvalidParameter(UsageError, ValueError):
    """A library function was called with a value it cannot use.

    ``parameter`` is the name of the Python parameter (``window_s``); the commands show the
    matching command-line flag instead. Being a ``ValueError`` too, it is what Python callers
    expect from a bad argument.
    """

    def __init__(self, parameter: str, problem: str):
        super().__init__(f"{parameter}: {problem}")
        self.parameter = parameter
        self.problem = problem


class BadInput(MrrError):
    """An input file is missing, unreadable, malformed or inconsistent."""

    exit_code = 3


class MissingSignal(BadInput):
    """A signal an analysis needs is not in the log.

    ``signals`` names the missing signals (``("tau_cmd",)``) so callers can react without
    matching on the message text.
    """

    def __init__(self, message: str, signals: tuple[str, ...] = ()):
        super().__init__(message)
        self.signals = tuple(signals)


class NotConverged(MrrError):
    """An analysis could not produce a trustworthy answer (no convergence, no excitation)."""

    exit_code = 4


class ModelMismatch(NotConverged):
    """The data do not fit the analysis' model; the option ``override`` gives the numbers anyway.

    ``detail`` says why (one sentence, naming the file and what was found); the message adds how to
    proceed, naming the Python keyword (the commands name their flag instead).
    """

    def __init__(self, detail: str, override: str = "force"):
        super().__init__(f"{detail}; {override}=True gives the numbers anyway (marked as forced)")
        self.detail = detail
        self.override = override


class EnvironmentFailure(MrrError):
    """The system refused a file operation: disk full, permission denied, read-only, I/O error.

    Not the user's input and not a bug; exit 74 as in sysexits' ``EX_IOERR``.
    """

    exit_code = 74


class Interrupted(BaseException):
    """A stop signal (SIGTERM, SIGHUP) arrived: unwinds like ``KeyboardInterrupt``.

    Outputs being written are cleaned up on the way out; the CLI exits 128 + ``signum``.
    """

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def listed(names, limit: int = 8) -> str:
    """Names for a one-line message: all of a short list, else the first ``limit`` and the count.

    >>> listed(["a", "b"])
    "['a', 'b']"
    >>> listed([f"j{k}" for k in range(1, 43)], limit=2)
    "['j1', 'j2', ... 42 in all]"
    """
    names = list(names)
    if len(names) <= limit:
        return str(names)
    return str(names[:limit])[:-1] + f", ... {len(names)} in all]"

