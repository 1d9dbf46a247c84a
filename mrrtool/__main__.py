"""``python -m mrrtool``: the command line, as the ``mrrtool`` script."""

from .cli import cli

cli.main(prog_name="mrrtool")
