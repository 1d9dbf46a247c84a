"""The JSON Schemas of the --json outputs: shipped in the package (``mrrtool schema``), fresh real
outputs valid under them with the ``jsonschema`` library, strict enough that a new field is
caught, and the field reference is the one the schemas give."""

import copy
import importlib.util
import json
from pathlib import Path

import jsonschema
import pytest
from click.testing import CliRunner
from json_schemas import schema_errors

import mrrtool
from mrrtool import analyses
from mrrtool.cli import cli
from mrrtool.schema import check, infer, load_schema, schema_folder, schema_names

ROOT = Path(__file__).resolve().parents[1]
S = mrrtool.samples_dir()


def schema_of(name: str) -> dict:
    return load_schema(name)


def make_schemas():
    spec = importlib.util.spec_from_file_location("make_schemas", ROOT / "scripts" / "make_schemas.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_schemas_are_package_data_and_valid_json_schemas():
    assert schema_folder() == Path(mrrtool.__file__).parent / "schemas"  # in the package, wherever it is installed
    for name in schema_names():
        schema = load_schema(name)
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["$id"] == name


def test_every_json_output_has_a_schema_file():
    names = {n for n, _ in make_schemas().RUNS}
    registry = {a.schema for a in analyses.ANALYSES.values() if a.schema}
    assert registry <= {n.rsplit("/", 1)[0] for n in schema_names()}  # every analysis, the demo's formats too
    assert names <= set(schema_names())
    for name in names:
        schema = schema_of(name)
        assert schema["$id"] == name and schema["properties"]["schema"]["type"] == "string"


def test_schema_command_lists_and_prints_the_shipped_schemas():
    listed = CliRunner().invoke(cli, ["schema"])
    assert listed.exit_code == 0 and listed.stdout.split() == schema_names()
    for spelled in ("mrrtool.detection/1", "mrrtool.detection", "detection"):
        res = CliRunner().invoke(cli, ["schema", spelled])
        assert res.exit_code == 0 and json.loads(res.stdout) == load_schema("mrrtool.detection/1")
    res = CliRunner().invoke(cli, ["schema", "detections"])
    assert res.exit_code == 2 and "no schema 'detections'; the schemas: mrrtool.detection/1" in res.stderr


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
    assert schema_errors(doc) == []
    assert check(doc, schema_of(doc["schema"])) == []


@pytest.fixture(scope="module")
def detection():
    return _json("detect-faults", S / "fault-ramp.csv.gz")


def test_a_field_the_schema_does_not_know_is_an_error(detection):
    """The schemas are closed: a result that starts writing a field fails until they are regenerated."""
    assert schema_errors(detection) == []
    grown = copy.deepcopy(detection)
    grown["joints"][0]["new_field"] = 1.0
    assert schema_errors(grown) == ["joints/0: Additional properties are not allowed ('new_field' was unexpected)"]
    wrong = copy.deepcopy(detection)
    wrong["joints"][1]["alarm"] = "yes"
    assert schema_errors(wrong) == ["joints/1/alarm: 'yes' is not of type 'boolean'"]
    del wrong["any_alarm"]
    assert "$: 'any_alarm' is a required property" in schema_errors(wrong)


def test_each_kind_of_output_is_valid(tmp_path):
    """identify-friction, replay (both), calibrate, report (a section per result kind)."""
    docs = [_json("identify-friction", S / "friction-sweep.csv.gz", "--method", "lsq"),
            _json("replay-controller", S / "fault-free.csv.gz"),
            _json("replay-controller", "passive", S / "passive-test.csv.gz")]
    res = CliRunner().invoke(cli, ["detect-faults", "calibrate", str(S / "fault-free.csv.gz"), "-o", str(tmp_path / "c.json")])
    assert res.exit_code == 0, res.output
    docs.append(json.loads((tmp_path / "c.json").read_text()))
    docs.append(_json("report", "--faults", S / "fault-saturated.csv.gz", "--friction", S / "friction-sweep.csv.gz",
                      "-o", tmp_path / "rep"))
    assert [d["schema"] for d in docs] == ["mrrtool.friction/2", "mrrtool.replay/1", "mrrtool.replay/1",
                                          "mrrtool.fault-calibration/1", "mrrtool.report/1"]
    for doc in docs:
        assert schema_errors(doc) == [], doc["schema"]
    report = docs[-1]
    report["sections"][0]["result"]["joints"][0]["B"] = "high"  # a section's result is checked by its own schema
    assert any("'high' is not of type 'number'" in e for e in schema_errors(report))


def test_plan_path_output_satisfies_its_schema(tmp_path):
    door = tmp_path / "door.json"
    door.write_text(json.dumps(_json("estimate-door", S / "door-task.csv.gz")))
    doc = _json("plan-path", door, "--mc-runs", "3", "--open-angle", "70")
    assert schema_errors(doc) == []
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
    expected = script.reference({n: schema_of(n) for n in schema_names()})
    assert (ROOT / "docs" / "schemas" / "README.md").read_text() == expected
    assert "| `radius_m` | number | m | r, hinge axis to knob |" in expected
