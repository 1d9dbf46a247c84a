"""Shared test fixtures: the path to the bundled third-party data and small synthetic logs with known values."""

from pathlib import Path

import numpy as np
import pytest

from mrrtool import JointLog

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
