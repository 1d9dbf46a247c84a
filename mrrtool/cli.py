"""The ``mrrtool`` command group.

Subcommands are discovered: every module in ``mrrtool/commands/`` that defines ``command`` (a
click command) is one, imported only when used; ``mrrtool --help`` lists them from the static
summaries in ``mrrtool.commands`` without importing any. Errors map to exit codes (docs/cli.md):
0 ok · 1 finding asked for · 2 usage · 3 bad input · 4 not converged / not enough excitation ·
70 bug · 74 the system refused a file operation (disk full, permission denied, read-only) ·
130 Ctrl-C · 128 + N signal N (SIGTERM 143, SIGHUP 129), after removing the unfinished output.
A closed stdout (``| head``) ends quietly with 0. Errors are one line on stderr; ``--debug`` (or
MRRTOOL_DEBUG=1) shows the traceback.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pkgutil
import signal
import sys
import threading
import traceback
from collections.abc import Iterator

import click

from . import __version__, commands
from .errors import Interrupted, MrrError

EPILOG = """\b
Exit codes: 0 ok, 1 finding asked for (e.g. --fail-on-fault), 2 usage error,
3 bad input data, 4 not converged / not enough excitation, 70 internal error,
74 the system refused a file operation (disk full, permission denied, read-only),
130 Ctrl-C, 143 SIGTERM, 129 SIGHUP (128 + the signal number).
Run `mrrtool COMMAND --help` for each command's options and an example.
JSON outputs: `mrrtool schema NAME` prints each one's schema; fields in docs/schemas/README.md."""
#: signals that end a run like Ctrl-C does: unfinished outputs are removed first
STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


@contextlib.contextmanager
def _stop_signals_unwind() -> Iterator[None]:
    """While running, SIGTERM/SIGHUP raise :class:`Interrupted` in this process (forked workers
    die as by default); further ones are ignored while it unwinds."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pid = os.getpid()

    def handler(signum, frame):
        if os.getpid() != pid:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        for s in STOP_SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        raise Interrupted(signum)

    previous = {s: signal.signal(s, handler) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def _quiet_stdout() -> None:
    """After a closed pipe: send what is still buffered nowhere, so exiting does not fail again."""
    with contextlib.suppress(AttributeError, OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def _say(message: str) -> None:
    with contextlib.suppress(OSError):  # stderr may be gone too (SIGHUP: the terminal closed)
        click.echo(message, err=True)


def _module_for(name: str) -> str:
    return name.replace("-", "_")


class CommandGroup(click.Group):
    """A click group that finds its commands in ``mrrtool.commands`` and maps errors."""

    def list_commands(self, ctx):
        return sorted(
            m.name.replace("_", "-")
            for m in pkgutil.iter_modules(commands.__path__)
            if not m.name.startswith("_")
        )

    def format_commands(self, ctx, formatter):
        """The command list of ``--help``, from :data:`commands.SUMMARIES` (no command imported)."""
        with formatter.section("Commands"):
            formatter.write_dl([(name, commands.SUMMARIES[name]) for name in self.list_commands(ctx)])

    def get_command(self, ctx, name):
        if name not in self.list_commands(ctx):
            return None
        module = importlib.import_module(f"{commands.__name__}.{_module_for(name)}")
        return module.command

    def invoke(self, ctx):
        try:
            result = super().invoke(ctx)
            sys.stdout.flush()
            return result
        except BrokenPipeError:  # the reader of stdout is gone (| head): it has what it wanted
            _quiet_stdout()
            raise click.exceptions.Exit(0) from None

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        argv = list(sys.argv[1:] if args is None else args)
        debug = "--debug" in argv or os.environ.get("MRRTOOL_DEBUG") == "1"
        with _stop_signals_unwind():
            code = self._run(argv, prog_name, complete_var, debug, **extra)
        if standalone_mode:
            sys.exit(code)
        return code

    def _run(self, argv, prog_name, complete_var, debug, **extra) -> int:
        """Run the command; the exit code of its result or of the error it ended with."""
        try:
            result = super().main(argv, prog_name or "mrrtool", complete_var, standalone_mode=False, **extra)
            return result if isinstance(result, int) else 0
        except click.exceptions.Exit as exc:
            return exc.exit_code
        except click.ClickException as exc:
            exc.show()
            return 2
        except click.exceptions.Abort:
            _say("mrrtool: aborted")
            return 130
        except Interrupted as exc:
            _say(f"mrrtool: terminated by {exc}")
            return 128 + exc.signum
        except MrrError as exc:
            if debug:
                traceback.print_exc()
            _say(f"mrrtool: error: {exc}")
            return exc.exit_code
        except Exception as exc:
            stop = exc.__cause__ if isinstance(exc, SystemError) else None
            if isinstance(stop, KeyboardInterrupt | Interrupted):  # a signal inside compiled (numba) code
                _say("mrrtool: aborted" if isinstance(stop, KeyboardInterrupt) else f"mrrtool: terminated by {stop}")
                return 130 if isinstance(stop, KeyboardInterrupt) else 128 + stop.signum
            if debug:
                traceback.print_exc()
            from .output import environment_failure  # here: numpy-free start-up (docs/design.md "Start-up")

            filename = getattr(exc, "filename", None)
            failure = environment_failure(exc, str(filename or "standard output"))
            if failure is None:  # a bug: say so in one line, traceback with --debug
                _say(f"mrrtool: internal error: {type(exc).__name__}: {exc} (rerun with --debug and report it)")
                return 70
            if filename is None:
                _quiet_stdout()
            _say(f"mrrtool: error: {failure}")
            return failure.exit_code


@click.group(cls=CommandGroup, epilog=EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="mrrtool")
@click.option("--debug", is_flag=True, help="Show tracebacks for errors.")
def cli(debug: bool) -> None:
    """Analyses for mobile modular and reconfigurable robots from their joint logs.

    \b
    Typical use:
      mrrtool inspect run.mcap
      mrrtool estimate-door run.mcap --json | mrrtool plan-path - -o path.csv
      mrrtool detect-faults nightly.bag --fail-on-fault
    """


def main() -> None:
    cli.main()
