"""The analysis registry: every entry's dotted paths resolve, and looking up is cheap and strict."""

import inspect
import subprocess
import sys
import typing

import pytest

from mrrtool import analyses
from mrrtool.analyses import load_attribute
from mrrtool.errors import InvalidParameter
from mrrtool.options import Option


@pytest.mark.parametrize("name", analyses.names())
def test_every_entry_resolves(name):
    """A module moved or a function renamed without updating the table fails here, not in a user's run."""
    a = analyses.get(name)
    assert callable(a.run_function()) and isinstance(load_attribute(a.result_type), type)
    for spec in (a.plot, a.summary, a.section):
        assert spec is None or callable(load_attribute(spec)), spec
    assert a.reads in typing.get_args(analyses.Reads)
    table = a.option_table()
    assert all(isinstance(o, Option) and o.help for o in table), name
    assert len({o.name for o in table}) == len(table) and len({o.cli_flag for o in table}) == len(table)


@pytest.mark.parametrize("name", analyses.names())
def test_runner_defaults_are_the_tables(name):
    """A runner's own keyword defaults (for direct library calls) agree with its option table."""
    a = analyses.get(name)
    parameters = inspect.signature(a.run_function()).parameters
    for opt in a.option_table():
        if opt.name in parameters and parameters[opt.name].default is not inspect.Parameter.empty:
            assert opt.check(parameters[opt.name].default) == opt.check(opt.default), (name, opt.name)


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
