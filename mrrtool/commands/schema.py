"""``mrrtool schema [NAME]``: the JSON Schema of a ``--json`` output, or the list of them."""

from __future__ import annotations

import json

import click

from ..schema import load_schema, schema_names
from ._base import Command


@click.command("schema", cls=Command)
@click.argument("name", required=False, metavar="[NAME]")
def command(name):
    """Print the JSON Schema (2020-12) of the output NAME, or list the schemas without NAME.

    NAME as in the documents' "schema" field (mrrtool.detection/1), or without the version (the
    newest) or the "mrrtool." prefix. The schemas are shipped with the package; docs/cli.md and
    docs/schemas/README.md describe their fields.

    \b
    Example:
      mrrtool schema                                   # the schemas, one per line
      mrrtool schema detection > detection.schema.json
      mrrtool detect-faults run.mcap --json | check-jsonschema --schemafile detection.schema.json -
    """
    if name is None:
        for n in schema_names():
            click.echo(n)
        return 0
    click.echo(json.dumps(load_schema(name), indent=1, ensure_ascii=False))
    return 0
