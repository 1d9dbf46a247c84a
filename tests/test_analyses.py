"""The analysis registry: every entry's dotted paths resolve, and looking up is cheap and strict."""

import subprocess
import sys

import pytest

from mrrtool import analyses
from mrrtool.analyses import load_attribute
from mrrtool.errors import InvalidParameter


@pytest.mark.parametrize("name", analyses.names())
def test_every_entry_resolves(name):
    """A module moved or a function renamed without updating the table fails here, not in a user's run."""
    a = analyses.get(name)
    assert callable(a.run_function()) and isinstance(load_attribute(a.result_type), type)
    for spec in (a.plot, a.summary, a.section):
        assert spec is None or callable(load_attribute(spec)), spec
    assert a.reads in ("log", "path", "estimate", "logs")


def test_unknown_names_and_schemas():
    with pytest.raises(InvalidParameter, match="unknown analysis 'nope'; known: active-experiment, detect-faults"):
        analyses.get("nope")
    assert analyses.for_schema("mrrtool.door/1").name == "estimate-door"
    assert analyses.for_schema("somebody.else/1") is None


def test_importing_the_registry_imports_no_analysis():
    code = ("import sys, mrrtool.analyses; heavy = ('scipy', 'matplotlib', 'numba', 'mrrtool.door'); "
            "print([m for m in heavy if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
