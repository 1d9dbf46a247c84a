"""``--junit FILE`` and ``--annotate github`` of ``detect-faults`` and ``batch``: CI results (``mrrtool.ci``)."""

from __future__ import annotations

from collections.abc import Sequence

import click

from ..ci import LogOutcome, github_annotations, junit_xml
from ._common import info, write_output
from ._types import OutputFile


def ci_options(func):
    """The --junit and --annotate options (keywords ``junit_out``, ``annotate``)."""
    func = click.option("--annotate", type=click.Choice(["github"]), default=None,
                        help="Also print a GitHub Actions annotation (::error file=LOG,title=...::...) on stderr per "
                             "joint with an alarm and per log that could not be analysed.")(func)
    return click.option("--junit", "junit_out", type=OutputFile(), default=None, metavar="FILE",
                        help="Also write JUnit XML for CI: a test suite per log, a test case per joint; an alarm is a "
                             "failure, a log that could not be analysed an error.")(func)


def ci_results(outcomes: Sequence[LogOutcome], name: str, junit_out: str | None, annotate: str | None,
               inputs: tuple = ()) -> None:
    """Write the JUnit file (atomically, never over an input) and print the annotations on stderr
    (the runner reads workflow commands there too; stdout stays the command's result)."""
    if junit_out:
        write_output(junit_out, junit_xml(outcomes, name), inputs)
        info(f"wrote JUnit XML to {junit_out}")
    if annotate == "github":
        for line in github_annotations(outcomes, name):
            click.echo(line, err=True)
