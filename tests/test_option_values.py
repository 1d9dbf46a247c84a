"""Every numeric option of every command, given nan, inf, -inf, 0, -1 or 1e308: a usage error
(exit 2) naming the option, or a real result (exit 0, or 4 when the analysis says it cannot, e.g.
no path from that start pose) — never exit 70, never a traceback, never an analysis silently
switched off. The library refuses the same values (``mrrtool.validate``)."""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import click
import pytest
from cli_walk import commands
from click.testing import CliRunner
from door_logs import synth_log

from mrrtool.cli import cli
from mrrtool.commands import _types as T
from mrrtool.errors import InvalidParameter
from mrrtool.experiments.door_task import DoorTaskConfig
from mrrtool.faults.calibrate import calibrate
from mrrtool.faults.estimator import EstimatorSettings
from mrrtool.faults.thresholds import ThresholdSpec, parse_threshold
from mrrtool.friction.identification import FitOptions
from mrrtool.io import write_log
from mrrtool.planning.planner import PlannerSettings
from mrrtool.sim.scenarios import fault_experiment

PANDA_URDF = Path(__file__).parent / "data" / "urdf" / "panda.urdf"

VALUES = ("nan", "inf", "-inf", "0", "-1", "1e308")
CHECKED = (T.Finite, T.Int, T.FiniteList, T.TimeWindow, T.NameValue, T.Threshold)
NUMERIC = (click.types.FloatParamType, click.types.IntParamType, *CHECKED)

# Per command: positional arguments and a cheap valid baseline; {name} are the session's files,
# {out} a fresh output path. PARSE_ONLY commands take seconds per run: an accepted value is
# checked by parsing only.
BASELINES: dict[tuple[str, ...], tuple[list[str], dict[str, str]]] = {
    ("batch",): (["inspect", "{ff}"], {}),
    ("demo",): ([], {"-o": "{out}"}),
    ("detect-faults", "calibrate"): (["{ff}"], {"-o": "{out}.json"}),
    ("detect-faults", "run"): (["{ff}"], {}),
    ("estimate-door",): (["{door}"], {}),
    ("evaluate-detector",): ([], {"--runs": "1"}),
    ("identify-dynamics",): (["{excitation}"], {"--robot": "{panda}"}),
    ("identify-friction",): (["{sweep}"], {}),
    ("plan-path",): (["{door_json}"], {"--mc-runs": "0"}),
    ("replay-controller", "passive"): (["{passive}"], {}),
    ("replay-controller", "run"): (["{ff}"], {}),
    ("report",): ([], {"-o": "{out}", "--faults": "{ff}"}),
    ("simulate", "door-task"): ([], {"-o": "{out}.csv"}),
    ("simulate", "fault-experiment"): ([], {"--duration": "0.2", "-o": "{out}.csv"}),
    ("simulate", "friction-sweep"): ([], {"--duration": "2", "-o": "{out}.csv"}),
    ("simulate", "passive-test"): ([], {"--duration": "2", "-o": "{out}.csv"}),
    ("simulate", "active-experiment"): ([], {"--duration": "0.2", "-o": "{out}.csv"}),
    ("simulate", "excitation"): ([], {"--robot": "{panda}", "--duration": "0.5", "-o": "{out}.csv"}),
}
PARSE_ONLY = {("demo",), ("evaluate-detector",), ("simulate", "door-task")}


def numeric_options(cmd: click.Command) -> list[click.Option]:
    return [p for p in cmd.params if isinstance(p, click.Option) and isinstance(p.type, NUMERIC)]


CASES = [(path, opt.opts[-1], value) for path, cmd in commands() for opt in numeric_options(cmd) for value in VALUES]


def spelled(param: click.Parameter, value: str) -> str:
    """``value`` in the option's syntax (lists, windows, NAME=VALUE, fixed:VALUE)."""
    t = param.type
    if isinstance(t, T.FiniteList):
        return ",".join([value] * (t.count or 1))
    if isinstance(t, T.TimeWindow):
        return f"0:{value}"
    if isinstance(t, T.NameValue):
        return f"lambda={value}"
    if isinstance(t, T.Threshold):
        return f"fixed:{value}"
    return value


@pytest.fixture(scope="session")
def files(tmp_path_factory):
    """Tiny valid inputs, made once: fault-free, sweep and passive runs, a door log and its estimate, a
    Panda robot file (from the real URDF) and an excitation run of it."""
    d = tmp_path_factory.mktemp("option-values")
    f = {k: str(d / n) for k, n in (("ff", "ff.csv"), ("sweep", "sweep.csv"), ("passive", "passive.csv"),
                                     ("door", "door.csv"), ("door_json", "door.json"), ("panda", "panda.toml"),
                                     ("excitation", "excitation.csv"))}
    runner = CliRunner()
    for args in (["robot", "from-urdf", str(PANDA_URDF), "-o", f["panda"]],
                 ["simulate", "excitation", "--robot", f["panda"], "--duration", "6", "--seed", "1", "-o", f["excitation"]],
                 ["simulate", "fault-experiment", "--duration", "1.5", "-o", f["ff"]],
                 ["simulate", "friction-sweep", "--duration", "5", "-o", f["sweep"]],
                 ["simulate", "passive-test", "--duration", "2", "-o", f["passive"]]):
        assert runner.invoke(cli, args).exit_code == 0
    write_log(synth_log(q_noise=5e-5, seed=3, duration=4.0, pre=1.0, n=800, phases={"estimation": [1.0, 4.0]}),
              f["door"])
    assert runner.invoke(cli, ["estimate-door", f["door"], "-o", f["door_json"]]).exit_code == 0
    f["dir"] = str(d)
    return f


def argv(path, option: str, value: str, files: dict, out: str) -> list[str]:
    positional, options = BASELINES[path]
    options = {**options, option: value}
    flat = [a for k, v in options.items() for a in (k, v)]
    return [a.format(out=out, **files) for a in (*path, *positional, *flat)]


def test_every_numeric_option_uses_a_checked_type():
    loose = [(path, opt.opts[-1], type(opt.type).__name__) for path, cmd in commands() for opt in numeric_options(cmd)
             if not isinstance(opt.type, CHECKED)]
    assert loose == []
    assert {path for path, _, _ in CASES} <= set(BASELINES)


@pytest.mark.parametrize("path", sorted({path for path, _, _ in CASES}))
def test_option_values(path, files, tmp_path):
    """All VALUES for every numeric option of one command (one test per command keeps it fast)."""
    cmd = dict(commands())[path]
    counts = {0: 0, 2: 0, 4: 0}
    for opt in numeric_options(cmd):
        for value in VALUES:
            args = argv(path, opt.opts[-1], spelled(opt, value), files, str(tmp_path / f"out{sum(counts.values())}"))
            if path in PARSE_ONLY:
                try:
                    cmd.make_context(path[-1], args[len(path):])
                    code, output = 0, ""
                except click.UsageError as err:
                    code, output = 2, err.format_message()
            else:
                with warnings.catch_warnings():
                    warnings.simplefilter("error", RuntimeWarning)  # no overflow or nan arithmetic
                    result = CliRunner().invoke(cli, args)
                code, output = result.exit_code, result.output
                assert result.exception is None or isinstance(result.exception, SystemExit), (args, result.exception)
                assert code != 0 or not re.search(r"\bnan\b", result.stdout, re.IGNORECASE), (args, output)
            assert code in counts, (args, code, output)
            assert "Traceback" not in output and "internal error" not in output, (args, output)
            if code == 2:
                assert any(name in output for name in opt.opts), (args, output)
            counts[code] += 1
    assert counts[2] > 0


@pytest.mark.parametrize("args, option", [
    *[(["detect-faults", "{ff}", "--threshold", "cusum", "--cusum-h", v], "--cusum-h") for v in ("nan", "inf", "-1")],
    *[(["detect-faults", "{ff}", "--threshold", "cusum", "--drift", v], "--drift") for v in ("nan", "inf")],
    (["detect-faults", "{ff}", "--margin", "nan"], "--margin"),
    *[(["detect-faults", "{ff}", "--eps", v], "--eps") for v in ("nan", "-1")],
    (["detect-faults", "{ff}", "--alpha", "inf"], "--alpha"),
    (["detect-faults", "{ff}", "--beta", "inf"], "--beta"),
    (["detect-faults", "{ff}", "--gamma", "nan,2,2,3"], "--gamma"),
    (["detect-faults", "{ff}", "--threshold", "bound", "--bound-pct", "nan"], "--bound-pct"),
    (["detect-faults", "{ff}", "--threshold", "fixed:inf"], "--threshold"),
    *[(["detect-faults", "{ff}", "--window", v], "--window") for v in ("0", "-1", "inf", "nan")],
    *[(["simulate", "fault-experiment", "--duration", v, "-o", "{dir}/x.csv"], "--duration") for v in ("inf", "1e308")],
    (["simulate", "fault-experiment", "--seed", "-1", "-o", "{dir}/x.csv"], "--seed"),
    *[(["identify-friction", "{sweep}", "--beta", v], "--beta") for v in ("nan", "inf", "1e-320")],
    (["estimate-door", "{door}", "--window", "nan:2"], "--window"),
    (["replay-controller", "{ff}", "--set", "lambda=nan"], "--set"),
])
def test_switch_offs_from_the_issue_are_usage_errors(args, option, files):
    result = CliRunner().invoke(cli, [a.format(**files) for a in args])
    assert result.exit_code == 2, result.output
    assert f"Invalid value for '{option}'" in result.output, result.output


@pytest.mark.parametrize(("extra", "option"), [("--threshold cusum --cusum-h nan", "--cusum-h"),
                                              ("--threshold cusum --drift=inf", "--drift")])
def test_batch_args_refuse_non_finite_numbers_before_running(extra, option, files):
    """batch parses --args with the command's own option types."""
    result = CliRunner().invoke(cli, ["batch", "detect-faults", files["ff"], "--args", extra])
    assert result.exit_code == 2 and not result.stdout
    assert f"Invalid value for '{option}'" in result.output and "expected a finite number" in result.output
    assert '"log"' not in result.stdout  # no log was run


@pytest.mark.parametrize("make, parameter", [
    (lambda: ThresholdSpec(method="cusum", h=math.nan), "h"),
    (lambda: ThresholdSpec(drift=math.inf), "drift"),
    (lambda: ThresholdSpec(window=0.0), "window"),
    (lambda: ThresholdSpec(eps=-1.0), "eps"),
    (lambda: ThresholdSpec(bound_pct=math.nan), "bound_pct"),
    (lambda: parse_threshold("fixed:inf"), "value"),
    (lambda: EstimatorSettings(alpha=math.inf), "alpha"),
    (lambda: EstimatorSettings(beta=1e-320), "beta"),
    (lambda: EstimatorSettings(gamma=(math.nan, 2.0, 2.0, 3.0)), "gamma"),
    (lambda: FitOptions(beta=math.nan), "beta"),
    (lambda: PlannerSettings(accel_limit=math.inf), "accel_limit"),
    (lambda: PlannerSettings(seed=-1), "seed"),
    (lambda: DoorTaskConfig(radius=math.nan), "radius"),
    (lambda: fault_experiment(duration=math.inf), "duration"),
    (lambda: fault_experiment(duration=0.2, seed=-1), "seed"),
    (lambda: calibrate(None, None, margin=math.nan), "margin"),  # type: ignore[arg-type]
])
def test_library_refuses_non_finite_parameters(make, parameter):
    with pytest.raises(InvalidParameter) as err:
        make()
    assert err.value.parameter == parameter
