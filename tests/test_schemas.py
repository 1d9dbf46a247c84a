"""docs/schemas/: every --json output has a schema, fresh real outputs satisfy it, the field
reference is the one the schemas give."""

import importlib.util
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from mrrtool import analyses
from mrrtool.cli import cli
from mrrtool.schema import check, infer

ROOT = Path(__file__).resolve().parents[1]
SCHEMAS = ROOT / "docs" / "schemas"
S = ROOT / "data" / "samples"


def schema_of(name: str) -> dict:
    return json.loads((SCHEMAS / f"{name.replace('/', '-')}.schema.json").read_text())


def make_schemas():
    spec = importlib.util.spec_from_file_location("make_schemas", ROOT / "scripts" / "make_schemas.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_json_output_has_a_schema_file():
    names = {n for n, _ in make_schemas().RUNS}
    registry = {a.schema for a in analyses.ANALYSES.values() if a.schema and a.reads != "logs"}
    assert registry <= {n.rsplit("/", 1)[0] for n in names}  # every analysis, in its current version
    for name in names:
        schema = schema_of(name)
        assert schema["$id"] == name and schema["properties"]["schema"]["type"] == "string"


def _json(*args) -> dict:
    res = CliRunner().invoke(cli, [*map(str, args), "--json"])
    assert res.exit_code in (0, 1), res.output
    return json.loads(res.stdout)


@pytest.mark.parametrize("args", [
    ("inspect", "EXTERNAL/ros-robot_state_publisher/joint_states_indexed.bag"),
    ("inspect", S / "formats" / "fault-free-excerpt.db3"),
    ("detect-faults", S / "formats" / "fault-free-excerpt.bag", "--threshold", "bound"),
    ("detect-faults", S / "fault-saturated.csv.gz", "--threshold", "sliding", "--window", "4",
     "--adaptation", "normalized"),
    ("replay-controller", S / "formats" / "fault-free-excerpt.mcap"),
    ("estimate-door", S / "door-task-all-active.csv.gz", "--method", "kasa"),
], ids=lambda a: " ".join(str(x).rsplit("/", 1)[-1] for x in a) if isinstance(a, tuple) else str(a))
def test_fresh_outputs_satisfy_their_schema(args, external):
    args = [str(a).replace("EXTERNAL", str(external)) for a in args]
    doc = _json(*args)
    assert check(doc, schema_of(doc["schema"])) == []


def test_plan_path_output_satisfies_its_schema(tmp_path):
    door = tmp_path / "door.json"
    door.write_text(json.dumps(_json("estimate-door", S / "door-task.csv.gz")))
    doc = _json("plan-path", door, "--mc-runs", "3", "--open-angle", "70")
    assert check(doc, schema_of("mrrtool.path/1")) == []


def test_the_checker_finds_what_breaks_a_schema():
    schema = infer([{"name": "a", "n": 1, "x": 0.5, "tags": ["u"], "opt": None},
                    {"name": "b", "n": 2, "x": 1, "tags": [], "extra": True}])
    assert schema["required"] == ["name", "n", "x", "tags"]
    assert schema["properties"]["x"]["type"] == "number" and schema["properties"]["n"]["type"] == "integer"
    good = {"name": "c", "n": 3, "x": 2, "tags": ["v", "w"]}
    assert check(good, schema) == []
    assert check({**good, "n": 1.5}, schema) == ["$.n: expected integer, found number"]
    assert check({k: v for k, v in good.items() if k != "x"}, schema) == ["$: missing required field 'x'"]
    assert check({**good, "tags": ["v", 3]}, schema) == ["$.tags[1]: expected string, found integer"]
    assert check({**good, "opt": {"any": "thing"}}, schema) == []  # only ever seen as null: anything


def test_joint_keyed_maps_accept_other_joint_names():
    schema = infer([{"joints": [{"name": "j1"}], "peak": {"j1": 1.0}}], names=frozenset({"j1"}))
    assert check({"joints": [{"name": "elbow"}], "peak": {"elbow": 2.0}}, schema) == []
    assert check({"joints": [{"name": "elbow"}], "peak": {"elbow": "high"}}, schema) != []


def test_field_reference_is_generated_from_the_schemas():
    script = make_schemas()
    names = sorted({n for n, _ in script.RUNS}, key=[n for n, _ in script.RUNS].index)
    expected = script.reference({n: schema_of(n) for n in names})
    assert (SCHEMAS / "README.md").read_text() == expected
    assert "| `radius_m` | number | m | r, hinge axis to knob |" in expected
