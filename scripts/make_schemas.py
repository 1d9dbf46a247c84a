"""Regenerate mrrtool/schemas/ (one JSON Schema per ``--json`` output, shipped in the package)
and docs/schemas/README.md, their field reference.

    .venv/bin/python scripts/make_schemas.py [--out mrrtool/schemas] [--reference docs/schemas/README.md]

Runs the commands (``RUNS``) on the bundled samples, as a user would (and ``inspect`` on one
file written here, ``ambiguous_bag``: three JointState topics without joint names and a franka_ros
FrankaState, so that ``ambiguous`` and ``suggested_profiles`` have items), and infers each schema
from the real documents (``mrrtool.schema.infer``): every key, its JSON type, whether it is
always there or can be null. Units and meanings come from the field tables of docs/cli.md
("JSON schema reference"). The results inside a report's sections count as documents of their
own schemas (the demo's give ``mrrtool.formats/1``), and a section's ``result`` in
``mrrtool.report/1`` is checked against the schema its ``schema`` field names (``dispatch``).
Writes ``NAME-VERSION.schema.json`` per schema and the field reference (field, type, unit,
meaning). ``tests/test_schemas.py`` validates fresh outputs against the files with
``jsonschema``. Rerun after changing what a result's ``to_dict()`` writes.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
from pathlib import Path

from click.testing import CliRunner

from mrrtool import samples_dir
from mrrtool.cli import cli
from mrrtool.schema import file_name, infer, joint_names

REPO = Path(__file__).resolve().parents[1]
S = f"{samples_dir()}/"
#: (schema, command line) of each real output the schemas are inferred from; DOOR is the
#: estimate-door JSON, PANDA a robot file from the real Panda URDF (tests/data/urdf), EXCITATION a
#: ``simulate excitation`` log of it, TRIALS a door task with direction trials (so the estimate has its
#: ``opening_direction``), OUT a file in a temporary folder whose content is the document
RUNS = [
    ("mrrtool.inspect/2", ["inspect", S + "fault-free.csv.gz", "--json"]),
    ("mrrtool.inspect/2", ["inspect", S + "formats/fault-free-excerpt.mcap", "--json"]),
    ("mrrtool.inspect/2", ["inspect", S + "door-task.csv.gz", "--json"]),
    ("mrrtool.inspect/2", ["inspect", "AMBIGUOUS", "--json"]),
    ("mrrtool.friction/2", ["identify-friction", S + "friction-sweep.csv.gz", "--json"]),
    ("mrrtool.friction/2", ["identify-friction", S + "friction-sweep.csv.gz", "--method", "filtered", "--json"]),
    ("mrrtool.dynamics/1", ["identify-dynamics", "EXCITATION", "--robot", "PANDA", "--json"]),
    ("mrrtool.dynamics/1", ["identify-dynamics", "EXCITATION", "--robot", "PANDA", "--friction", "thesis", "--json"]),
    ("mrrtool.dynamics/1", ["identify-dynamics", "EXCITATION", "--robot", "PANDA", "--friction", "sigmoid",
                            "--inertia", "urdf", "--json"]),
    ("mrrtool.replay/1", ["replay-controller", S + "fault-free.csv.gz", "--json"]),
    ("mrrtool.replay/1", ["replay-controller", "passive", S + "passive-test.csv.gz", "--json"]),
    ("mrrtool.door/1", ["estimate-door", S + "door-task.csv.gz", "--json"]),
    ("mrrtool.door/1", ["estimate-door", "TRIALS", "--json"]),
    ("mrrtool.path/1", ["plan-path", "DOOR", "--mc-runs", "5", "--json"]),
    ("mrrtool.path/1", ["plan-path", "DOOR", "--mc-runs", "0", "--json"]),
    ("mrrtool.detection/1", ["detect-faults", S + "fault-ramp.csv.gz", "--json"]),
    ("mrrtool.detection/1", ["detect-faults", S + "fault-free.csv.gz", "--threshold", "cusum", "--json"]),
    ("mrrtool.detection/1", ["detect-faults", S + "fault-saturated.csv.gz", "--threshold", "cusum", "--json"]),
    ("mrrtool.detection/1", ["detect-faults", S + "fault-free-swinging.csv.gz", "--threshold", "cusum", "--json"]),
    ("mrrtool.fault-calibration/1", ["detect-faults", "calibrate", S + "fault-free.csv.gz", "-o", "OUT"]),
    ("mrrtool.detector-evaluation/1", ["evaluate-detector", "--runs", "4", "--json"]),
    ("mrrtool.door-task/1", ["simulate", "door-task", "-o", "OUT.csv", "--json"]),
    ("mrrtool.door-task-comparison/1", ["simulate", "door-task", "--compare", "-o", "OUT.md", "--json"]),
    ("mrrtool.report/1", ["report", "--faults", S + "fault-ramp.csv.gz", "--door", S + "door-task.csv.gz",
                          "-o", "OUT", "--json"]),
    ("mrrtool.report/1", ["demo", "-o", "OUT", "--json"]),
]


def ambiguous_bag(folder: Path) -> Path:
    """A ROS2 MCAP whose three JointState topics (no joint names) could each carry q, dq, tau_s,
    with a franka_ros FrankaState topic (its definition from tests/data/franka_msgs)."""
    import numpy as np
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    from rosbags.typesys.base import Nodetype

    store = get_typestore(Stores.ROS2_HUMBLE)
    msgs = REPO / "tests" / "data" / "franka_msgs"
    store.register({**get_types_from_msg((msgs / "Errors.msg").read_text(), "franka_msgs/msg/Errors"),
                    **get_types_from_msg((msgs / "FrankaState.msg").read_text(), "franka_msgs/msg/FrankaState")})
    T = store.types

    def zeros(msgtype: str):  # a message of zeros (its header at stamp 0)
        fields = {}
        for name, (kind, detail) in store.fielddefs[msgtype][1]:
            if kind == Nodetype.NAME:
                fields[name] = zeros(detail)
            elif kind == Nodetype.ARRAY:
                fields[name] = np.zeros(detail[1], dtype=np.float64 if detail[0][1][0] == "float64" else np.uint8)
            elif kind == Nodetype.SEQUENCE:
                fields[name] = []
            else:
                fields[name] = {"bool": False, "string": ""}.get(detail[0], 0.0 if "float" in detail[0] else 0)
        return T[msgtype](**fields)

    path = folder / "ambiguous"
    js, fs = "sensor_msgs/msg/JointState", "franka_msgs/msg/FrankaState"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {t: w.add_connection(t, js, typestore=store) for t in ("/left/joint_states", "/right/joint_states",
                                                                       "/mobile_base/joint_states")}
        franka = w.add_connection("/franka_state_controller/franka_states", fs, typestore=store)
        for i in range(10):
            ns = 1_700_000_000 * 10**9 + i * 10**7
            header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9,
                                                                                     nanosec=ns % 10**9), frame_id="")
            for conn in conns.values():
                msg = T[js](header=header, name=[], position=np.full(2, 0.1 * i), velocity=np.zeros(2),
                            effort=np.zeros(0))
                w.write(conn, ns, store.serialize_cdr(msg, js))
            w.write(franka, ns, store.serialize_cdr(zeros(fs), fs))
    return path


def run(argv: list[str], inputs: dict[str, str], folder: Path) -> dict:
    """The document one command line writes (stdout, or the file at OUT); ``inputs`` replaces the
    placeholders of ``RUNS`` (DOOR, PANDA, EXCITATION, TRIALS) by files."""
    out = folder / f"out{len(list(folder.iterdir()))}"
    args = [str(out) + a[3:] if a.startswith("OUT") else inputs.get(a, a) for a in argv]
    args = [str(ambiguous_bag(folder)) if a == "AMBIGUOUS" else a for a in args]
    res = CliRunner().invoke(cli, args, catch_exceptions=False)
    if res.exit_code not in (0, 1):
        raise SystemExit(f"mrrtool {' '.join(args)}: exit {res.exit_code}: {res.output}")
    if "--json" in args:
        return json.loads(res.stdout)
    return json.loads(out.read_text())


def field_tables(cli_md: str) -> dict[str, dict[str, tuple[str, str]]]:
    """``{schema: {field: (unit, meaning)}}`` from the tables of docs/cli.md's schema reference."""
    tables: dict[str, dict[str, tuple[str, str]]] = {}
    current = "envelope"
    for line in cli_md.splitlines():
        heading = re.match(r"### `(mrrtool\.[a-z-]+/\d+)`", line)
        if heading:
            current = heading.group(1)
            continue
        row = re.match(r"\| `([A-Za-z0-9_]+)`[^|]*\|([^|]*)\|(.*)\|\s*$", line)
        if row:
            cells = [c.strip() for c in row.group(0).strip("|").split("|")]
            unit, meaning = (cells[2], cells[3]) if len(cells) >= 4 else ("—", cells[-1])
            tables.setdefault(current, {}).setdefault(row.group(1), (unit, meaning))
    return tables


def annotate(schema: dict, described: dict[str, tuple[str, str]]) -> None:
    """Add ``x-unit`` and ``description`` from docs/cli.md to the top-level properties."""
    for name, prop in schema.get("properties", {}).items():
        if name in described:
            unit, meaning = described[name]
            prop["x-unit"] = unit
            prop["description"] = meaning


def reference(schemas: dict[str, dict]) -> str:
    """The Markdown field reference of every schema: field path, JSON type, unit, meaning."""
    lines = ["# Field reference of the JSON outputs", "",
             "Generated by `scripts/make_schemas.py` from the schemas in `mrrtool/schemas/` (regenerate: "
             "`.venv/bin/python scripts/make_schemas.py`). Units and meanings: the tables of "
             "[../cli.md](../cli.md), \"JSON schema reference\"; `[]` marks the items of a list, `*` "
             "the members of a map keyed by data (joint or signal names).", ""]
    for name, schema in schemas.items():
        lines += [f"## `{name}`", "", "| field | type | unit | meaning |", "|---|---|---|---|"]
        for path, prop in _walk(schema, ""):
            kind = prop.get("type", "any")
            kind = " or ".join(kind) if isinstance(kind, list) else kind
            meaning = prop.get("description", "").replace("|", "\\|")
            lines.append(f"| `{path}` | {kind} | {prop.get('x-unit', '')} | {meaning} |")
        lines.append("")
    return "\n".join(lines)


def _walk(schema: dict, prefix: str):
    for name, prop in schema.get("properties", {}).items():
        path = f"{prefix}{name}"
        yield path, prop
        yield from _nested(prop, path)


def _nested(prop: dict, path: str):
    if "items" in prop:
        yield from _walk(prop["items"], f"{path}[].")
        yield from _nested_map(prop["items"], f"{path}[]")
    yield from _nested_map(prop, path)


def _nested_map(prop: dict, path: str):
    extra = prop.get("additionalProperties")
    if isinstance(extra, dict) and extra:
        yield f"{path}.*", extra
        yield from _walk(extra, f"{path}.*.")


def dispatch(report: dict, schemas: dict[str, dict]) -> None:
    """Make a report section's ``result`` valid when it is valid under the schema its own
    ``schema`` field names (those schemas as ``$defs`` of the report schema)."""
    section = report["properties"]["sections"]["items"]
    names = sorted(n for n in schemas if n != report["$id"])
    key = {n: n.replace("/", "-") for n in names}  # a "/" would split the $ref's JSON pointer
    report["$defs"] = {key[n]: {k: v for k, v in schemas[n].items() if k not in ("$schema", "$id")} for n in names}
    section["properties"]["result"] = {
        "type": "object", "required": ["schema"], "properties": {"schema": {"enum": names}},
        "allOf": [{"if": {"properties": {"schema": {"const": n}}}, "then": {"$ref": f"#/$defs/{key[n]}"}} for n in names]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "mrrtool" / "schemas"), help="output folder of the schemas")
    ap.add_argument("--reference", default=str(REPO / "docs" / "schemas" / "README.md"), help="the field reference")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    docs: dict[str, list[dict]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        door_doc = run(["estimate-door", S + "door-task.csv.gz", "--json"], {}, folder)
        inputs = {"DOOR": str(folder / "door.json"), "PANDA": str(folder / "panda.toml"),
                  "EXCITATION": str(folder / "excitation.csv"), "TRIALS": str(folder / "trials.csv")}
        Path(inputs["DOOR"]).write_text(json.dumps(door_doc))
        for argv in (["robot", "from-urdf", str(REPO / "tests" / "data" / "urdf" / "panda.urdf"), "-o", inputs["PANDA"]],
                     ["simulate", "excitation", "--robot", inputs["PANDA"], "--duration", "20", "-o",
                      inputs["EXCITATION"]],
                     ["simulate", "door-task", "--unknown-direction", "--open-angle-deg", "15", "-o",
                      inputs["TRIALS"]]):
            res = CliRunner().invoke(cli, argv, catch_exceptions=False)
            if res.exit_code:
                raise SystemExit(f"mrrtool {' '.join(argv)}: exit {res.exit_code}: {res.output}")
        for name, argv in RUNS:
            print(f"mrrtool {' '.join(argv)}", file=sys.stderr)
            doc = run(argv, inputs, folder)
            if doc.get("schema") != name:
                raise SystemExit(f"mrrtool {' '.join(argv)} wrote schema {doc.get('schema')!r}, expected {name}")
            docs.setdefault(name, []).append(doc)
            for section in doc.get("sections", []) if name.startswith("mrrtool.report/") else ():
                if isinstance(section.get("result"), dict):
                    docs.setdefault(section["result"]["schema"], []).append(section["result"])
    tables = field_tables((REPO / "docs" / "cli.md").read_text())
    schemas = {}
    for name, found in docs.items():
        names = frozenset().union(*(joint_names(d) for d in found))
        schema = {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": f"{name}",
                  "title": f"{name} (mrrtool --json output)", **infer(found, "", names)}
        annotate(schema, {**tables.get("envelope", {}), **tables.get(name, {})})
        schemas[name] = schema
    for name, schema in schemas.items():
        if name.startswith("mrrtool.report/"):
            dispatch(schema, schemas)
        (out / file_name(name)).write_text(json.dumps(schema, indent=1, ensure_ascii=False) + "\n")
    shipped = {json.loads(f.read_text())["$id"]: json.loads(f.read_text()) for f in out.glob("*.schema.json")}
    Path(args.reference).write_text(reference(dict(sorted(shipped.items()))))  # with schemas written elsewhere
    print(f"wrote {len(schemas)} schemas to {out} and the field reference {args.reference}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
