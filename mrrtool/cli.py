"""The ``mrrtool`` command group.

Subcommands are discovered: every module in ``mrrtool/commands/`` that defines ``command`` (a
click command) is one, imported only when used. Errors map to exit codes (docs/cli.md):
0 ok · 1 finding asked for · 2 usage · 3 bad input · 4 not converged / not enough excitation ·
70 bug. Errors are one line on stderr; ``--debug`` (or MRRTOOL_DEBUG=1) shows the traceback.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import sys
import traceback

import click

from . import __version__, commands
from .errors import MrrError

EPILOG = """\b
Exit codes: 0 ok, 1 finding asked for (e.g. --fail-on-fault), 2 usage error,
3 bad input data, 4 not converged / not enough excitation, 70 internal error.
Run `mrrtool COMMAND --help` for each command's options and an example."""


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

    def get_command(self, ctx, name):
        if name not in self.list_commands(ctx):
            return None
        module = importlib.import_module(f"{commands.__name__}.{_module_for(name)}")
        return module.command

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        argv = list(sys.argv[1:] if args is None else args)
        debug = "--debug" in argv or os.environ.get("MRRTOOL_DEBUG") == "1"
        try:
            result = super().main(argv, prog_name or "mrrtool", complete_var, standalone_mode=False, **extra)
            code = result if isinstance(result, int) else 0
        except click.exceptions.Exit as exc:
            code = exc.exit_code
        except click.ClickException as exc:
            exc.show()
            code = 2
        except click.exceptions.Abort:
            click.echo("mrrtool: aborted", err=True)
            code = 130
        except MrrError as exc:
            if debug:
                traceback.print_exc()
            click.echo(f"mrrtool: error: {exc}", err=True)
            code = exc.exit_code
        except BrokenPipeError:
            code = 0
        except Exception as exc:  # a bug: say so in one line, traceback with --debug
            if debug:
                traceback.print_exc()
            click.echo(f"mrrtool: internal error: {type(exc).__name__}: {exc} (rerun with --debug and report it)", err=True)
            code = 70
        if standalone_mode:
            sys.stdout.flush()
            sys.exit(code)
        return code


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
