"""JSON Schemas of the ``--json`` outputs: inferred from real result documents, shipped, checked.

``infer(docs)`` gives the schema (a subset of JSON Schema 2020-12: ``type``, ``properties``,
``required``, ``items``, ``additionalProperties``, ``description``, plus ``x-unit``) that every
document in ``docs`` satisfies: a key present in every document is required, a value seen as
``null`` in one is nullable, an integer seen as a float is a number, a value only ever seen as
``null`` may be anything; an object of fields admits no other field (``additionalProperties``
false, so a field a result starts writing fails validation until the schemas are regenerated).
Objects keyed by data — signal names, parameter names (``MAP_KEYS``, or keys that are joint
names of the document) — become maps (``additionalProperties``: the schema of their values);
recorded metadata and truth (``FREE_KEYS``) may hold any members. ``check(doc, schema)`` lists
where ``doc`` breaks that subset (no third-party validator is needed).

The schemas are package data, ``mrrtool/schemas/NAME-VERSION.schema.json`` (``schema_names``,
``load_schema``; ``mrrtool schema NAME`` prints one). ``scripts/make_schemas.py`` runs the
commands on the bundled samples and writes them, and the field reference ``docs/schemas/README.md``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .errors import UsageError

#: object keys whose members are data, not fields (their values share one schema)
MAP_KEYS = frozenset({"signals", "gaps", "nonfinite", "nominal", "units", "ci95", "overrides",
                      "theta_hat_initial", "theta_hat_final", "per_column", "hypotheses", "decimals",
                      "by_fault", "by_joint", "by_method", "key_figures"})
#: object keys holding recorded or free-form JSON (any members)
FREE_KEYS = frozenset({"recorded_meta", "truth", "meta", "params", "options", "parameters"})
TYPES = ("null", "boolean", "integer", "number", "string", "array", "object")


def json_type(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "array"
    if isinstance(value, dict):
        return "object"
    raise TypeError(f"not a JSON value: {type(value).__name__}")


def infer(docs: list[Any], key: str = "", names: frozenset[str] = frozenset()) -> dict:
    """The schema every value of ``docs`` satisfies (``key``: the member they are the value of;
    ``names``: joint names, keys of maps)."""
    types = {json_type(d) for d in docs}
    if "number" in types:
        types.discard("integer")
    if types <= {"null"}:
        return {}  # only ever seen empty: any value
    schema: dict[str, Any] = {"type": sorted(types, key=TYPES.index)}
    objects = [d for d in docs if isinstance(d, dict)]
    if key in FREE_KEYS:
        pass
    elif objects:
        keys = [k for d in objects for k in d]
        if key in MAP_KEYS or (keys and all(k in names for k in keys)):
            values = [v for d in objects for v in d.values()]
            schema["additionalProperties"] = infer(values, "", names) if values else {}
        else:
            ordered = list(dict.fromkeys(keys))
            schema["properties"] = {k: infer([d[k] for d in objects if k in d], k, names) for k in ordered}
            schema["required"] = [k for k in ordered if all(k in d for d in objects)]
            schema["additionalProperties"] = False
    arrays = [d for d in docs if isinstance(d, list)]
    items = [v for a in arrays for v in a]
    if items:
        schema["items"] = infer(items, key, names)
    if len(schema["type"]) == 1:
        schema["type"] = schema["type"][0]
    return schema


def check(doc: Any, schema: dict, where: str = "$") -> list[str]:
    """Where ``doc`` breaks ``schema`` (the subset ``infer`` writes), one line each."""
    allowed = schema.get("type")
    kinds = [allowed] if isinstance(allowed, str) else list(allowed or TYPES)
    kind = json_type(doc)
    if not (kind in kinds or (kind == "integer" and "number" in kinds)):
        return [f"{where}: expected {' or '.join(kinds)}, found {kind}"]
    problems: list[str] = []
    if isinstance(doc, dict):
        for k in schema.get("required", []):
            if k not in doc:
                problems.append(f"{where}: missing required field {k!r}")
        props = schema.get("properties", {})
        extra = schema.get("additionalProperties", True)
        for k, v in doc.items():
            if k in props:
                problems += check(v, props[k], f"{where}.{k}")
            elif isinstance(extra, dict):
                problems += check(v, extra, f"{where}.{k}")
            elif extra is False:
                problems.append(f"{where}: unexpected field {k!r}")
    if isinstance(doc, list) and "items" in schema:
        for i, v in enumerate(doc):
            problems += check(v, schema["items"], f"{where}[{i}]")
    return problems


def joint_names(doc: Any) -> frozenset[str]:
    """Every ``name`` of the objects of the ``joints`` lists in ``doc`` (keys of per-joint maps)."""
    found: set[str] = set()
    stack = [doc]
    while stack:
        d = stack.pop()
        if isinstance(d, dict):
            for k, v in d.items():
                if k == "joints" and isinstance(v, list):
                    found |= {j["name"] for j in v if isinstance(j, dict) and isinstance(j.get("name"), str)}
                stack.append(v)
        elif isinstance(d, list):
            stack.extend(d)
    return frozenset(found) | {"j1", "j2", "j3", "j4", "j5"}


SUFFIX = ".schema.json"


def schema_folder() -> Path:
    """The folder of the shipped schemas (``mrrtool/schemas/``, found with importlib.resources)."""
    from importlib.resources import files

    return Path(str(files("mrrtool") / "schemas"))


def file_name(name: str) -> str:
    """``mrrtool.detection/1`` → ``mrrtool.detection-1.schema.json``."""
    return name.replace("/", "-") + SUFFIX


def schema_names() -> list[str]:
    """The names of the shipped schemas (``mrrtool.detection/1``, ...), sorted."""
    found = (p.name[: -len(SUFFIX)] for p in schema_folder().glob(f"*{SUFFIX}"))
    return sorted("/".join(f.rsplit("-", 1)) for f in found)


def load_schema(name: str) -> dict:
    """The shipped schema ``name``: ``mrrtool.detection/1``, or without the version (the
    newest), or without ``mrrtool.`` (``detection``). UsageError naming the known ones otherwise."""
    names = schema_names()
    full = name if name.startswith("mrrtool.") else f"mrrtool.{name}"
    matches = [n for n in names if n == full or n.rsplit("/", 1)[0] == full]
    if not matches:
        raise UsageError(f"no schema {name!r}; the schemas: {', '.join(names)}")
    chosen = max(matches, key=lambda n: int(n.rsplit("/", 1)[1]))
    schema: dict = json.loads((schema_folder() / file_name(chosen)).read_text(encoding="utf-8"))
    return schema
