"""Numeric options of a handful of commands on generated values (click's ``CliRunner``).

Any value (floats with NaN and ±inf, huge and tiny ones, integers, other spellings, arbitrary
text) gives exit 0, 2 (usage error), or 3/4 (valid value, the analysis cannot run on this log),
never 70; a non-finite value is a usage error naming the option.
"""

from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import event, example, given
from hypothesis import strategies as st
from property.budget import examples

from mrrtool.cli import cli

LOG = str(Path(__file__).resolve().parents[2] / "mrrtool" / "samples" / "formats" / "fault-free-excerpt.csv")
# id -> (command line before the option, option, how the drawn text becomes the option's value)
CASES = {
    "detect-faults --alpha": (["detect-faults", LOG], "--alpha", "{}"),
    "detect-faults --beta": (["detect-faults", LOG], "--beta", "{}"),
    "detect-faults --gamma": (["detect-faults", LOG], "--gamma", "3.5,2,{},3"),
    "detect-faults --sigma0": (["detect-faults", LOG], "--sigma0", "{}"),
    "detect-faults --m0": (["detect-faults", LOG], "--m0", "{}"),
    "detect-faults --rate": (["detect-faults", LOG, "--adaptation", "normalized"], "--rate", "{}"),
    "detect-faults --theta0-pct": (["detect-faults", LOG], "--theta0-pct", "{}"),
    "detect-faults --window": (["detect-faults", LOG], "--window", "{}"),
    "detect-faults --margin": (["detect-faults", LOG], "--margin", "{}"),
    "detect-faults --eps": (["detect-faults", LOG], "--eps", "{}"),
    "detect-faults --bound-pct": (["detect-faults", LOG, "--threshold", "bound"], "--bound-pct", "{}"),
    "detect-faults --drift": (["detect-faults", LOG, "--threshold", "cusum"], "--drift", "{}"),
    "detect-faults --cusum-h": (["detect-faults", LOG, "--threshold", "cusum"], "--cusum-h", "{}"),
    "detect-faults --threshold fixed:": (["detect-faults", LOG], "--threshold", "fixed:{}"),
    "detect-faults calibrate --margin": (["detect-faults", "calibrate", LOG, "-o", "-"], "--margin", "{}"),
    "detect-faults calibrate --eps": (["detect-faults", "calibrate", LOG, "-o", "-"], "--eps", "{}"),
    "identify-friction --beta": (["identify-friction", LOG, "--method", "filtered"], "--beta", "{}"),
    "identify-friction --fm-fraction": (["identify-friction", LOG], "--fm-fraction", "{}"),
}
CASE_IDS = pytest.mark.parametrize("case", list(CASES))


SPECIAL = ["nan", "NaN", "-nan", "inf", "+inf", "-inf", "Infinity", "1e308", "-1e308", "1e309", "1e-320", "0", "-0",
           "-1", " 1 ", "1_0", "\u0661\u0662", "", "0x10", "1e", "--"]
values = st.one_of(st.floats().map(repr), st.integers(-(10**30), 10**30).map(str), st.sampled_from(SPECIAL),
                   st.text(max_size=8))
non_finite_values = st.sampled_from(["nan", "NaN", "-nan", "+NAN", "inf", "+inf", "-inf", "INF", "Infinity", "-infinity",
                                     "1e309", "-1e999", " inf", "nan "])


def run(case: str, text: str):
    prefix, option, shape = CASES[case]
    result = CliRunner().invoke(cli, [*prefix, option, shape.format(text)])
    event(f"exit {result.exit_code}")
    return result


@CASE_IDS
@examples(12)
@given(text=values)
@example(text="nan")
@example(text="inf")
@example(text="-inf")
@example(text="0")
@example(text="-1")
@example(text="1e308")
@example(text="1e-320")
def test_any_option_value_is_a_result_or_a_usage_error(case, text):
    result = run(case, text)
    assert result.exit_code in (0, 2, 3, 4), result.output


@CASE_IDS
@examples(6)
@given(text=non_finite_values)
@example(text="nan")
@example(text="inf")
@example(text="-inf")
def test_non_finite_option_value_is_a_usage_error_naming_the_option(case, text):
    result = run(case, text)
    assert result.exit_code == 2 and CASES[case][1] in result.output, result.output


# options whose meaning needs a sign: a window length and a CUSUM threshold > 0, an allowance ε ≥ 0
# (the largest value of the wrong sign)
WRONG_SIGN = {"detect-faults --window": 0.0, "detect-faults --cusum-h": 0.0, "detect-faults --eps": -5e-324,
              "detect-faults calibrate --eps": -5e-324}


@pytest.mark.parametrize("case", WRONG_SIGN)
@examples(6)
@given(data=st.data())
def test_value_of_the_wrong_sign_is_a_usage_error(case, data):
    value = data.draw(st.floats(max_value=WRONG_SIGN[case], allow_infinity=False))
    result = run(case, repr(value))
    assert result.exit_code == 2 and CASES[case][1] in result.output, result.output


@examples(6)
@given(text=st.one_of(st.sampled_from(["inf", "nan", "-inf", "0", "-1", "1e308"]),
                      st.floats(min_value=1e30).map(repr), st.floats(max_value=0).map(repr)))
@example(text="inf")
def test_simulate_duration_that_cannot_run_is_a_usage_error(tmp_path_factory, text):
    """Non-finite, non-positive or astronomically long (≥ 1e30 s) durations are refused up front."""
    out = tmp_path_factory.mktemp("sim") / "run.csv"
    result = CliRunner().invoke(cli, ["simulate", "passive-test", "--duration", text, "-o", str(out)])
    event(f"exit {result.exit_code}")
    assert result.exit_code == 2 and "--duration" in result.output and not out.exists(), result.output


@examples(4)
@given(seed=st.integers(max_value=-1))
@example(seed=-1)
def test_negative_simulate_seed_is_a_usage_error(tmp_path_factory, seed):
    out = tmp_path_factory.mktemp("sim") / "run.csv"
    result = CliRunner().invoke(cli, ["simulate", "passive-test", "--duration", "0.01", "--seed", str(seed), "-o", str(out)])
    event(f"exit {result.exit_code}")
    assert result.exit_code == 2 and "--seed" in result.output and not out.exists(), result.output
