"""Validating mrrtool's JSON documents against the shipped schemas with the ``jsonschema`` library."""

from __future__ import annotations

import jsonschema

from mrrtool.schema import load_schema


def schema_errors(doc: dict) -> list[str]:
    """Where ``doc`` breaks the schema its ``schema`` field names (JSON Schema 2020-12), one line each."""
    schema = load_schema(doc["schema"])
    assert schema["$id"] == doc["schema"], f"{doc['schema']}: no schema of that version is shipped"
    validator = jsonschema.Draft202012Validator(schema)
    return [f"{'/'.join(map(str, e.absolute_path)) or '$'}: {e.message}" for e in validator.iter_errors(doc)]
