"""Shared test fixtures: the path to the bundled third-party data and small synthetic logs with known
values; the hypothesis profiles; the order the tests run in.

Hypothesis profiles, for every test that uses hypothesis (the example counts are
``property/budget.py``'s): ``fast`` (the default, used by CI): derandomized, so a run is
deterministic and the strict xfails stay strict, and no example database is written.
``thorough``: ``budget.THOROUGH_FACTOR`` times the examples, with random generation::

    HYPOTHESIS_PROFILE=thorough pytest tests/property --hypothesis-seed=0 --hypothesis-show-statistics
"""

import os
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from mrrtool import JointLog

# Python's bytecode cache is written while testing, whether PYTHONDONTWRITEBYTECODE is set or not:
# without it pytest's assertion rewriting parses every test module again in every worker (the
# collection 12 s instead of 5.5 s a worker), and every command a test starts compiles the
# modules it imports again.
sys.dont_write_bytecode = False
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)

for _name, _random in (("fast", False), ("thorough", True)):
    settings.register_profile(_name, deadline=None, derandomize=not _random, database=None, print_blob=_random,
                              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "fast"))


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Run the files that hold a test marked ``slow`` first (a stable sort, the same in every xdist
    worker; a file's tests stay together, so its module fixtures are made once): the long tests are
    handed out at the start, and short ones fill the end of a parallel run instead of one worker
    finishing a long test alone."""
    slow_files = {item.path for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.path not in slow_files)

# Unmodified files from public repositories; each folder's README gives its source and license.
EXTERNAL = Path(__file__).resolve().parent / "data" / "external"


@pytest.fixture
def external() -> Path:
    """The folder of bundled third-party recordings (ROS1/ROS2 bags, MCAP, CSV)."""
    return EXTERNAL


@pytest.fixture
def full_log() -> JointLog:
    """A 3-joint log carrying every canonical signal, base, wrench and truth."""
    rng = np.random.default_rng(7)
    n, names = 400, ("j1", "j2", "j3")
    t = np.arange(n) / 1000.0
    sig = {s: rng.normal(size=(n, 3)) for s in ("q", "dq", "tau_cmd", "tau_s", "q_des")}
    mode = np.repeat(rng.integers(0, 3, size=(n // 100, 3)), 100, axis=0).astype(float)
    return JointLog(
        t=t, joint_names=names, mode=mode, base=rng.normal(size=(n, 3)), wrench=rng.normal(size=(n, 6)),
        truth={"door_angle": rng.normal(size=n), "fault_type": "ramp", "fault_time": 0.2,
               "friction": {"j1": {"B": 0.12}}},
        meta={"scenario": "unit-test", "phases": {"estimation": [0.0, 0.1]}},
        t0_ns=1_700_000_000_123_456_789, **sig,
    )
