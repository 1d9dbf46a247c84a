"""The base signal from a recorded /tf chain (odom/map -> base_link/base_footprint)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mrrtool import read_log
from mrrtool.errors import BadInput
from tests.tf_logs import Motion, write_tf_log

T0 = 1_700_000_000 * 10**9


def _drive(parent="odom", child="base_link", n=50):
    """The base drives an arc: x, y, yaw known at every stamp (10 ms apart)."""
    t_ns = T0 + np.arange(n) * 10_000_000
    yaw = np.linspace(0.0, 0.8, n)
    pos = np.column_stack([np.sin(yaw), 1 - np.cos(yaw), np.zeros(n)])
    return Motion(parent, child, t_ns, pos, Rotation.from_euler("z", yaw[:, None])), pos, yaw


@pytest.mark.parametrize("kind", ["ros1", "mcap"])
def test_base_found_on_the_tf_chain(tmp_path, kind):
    motion, pos, yaw = _drive()
    tool = Motion("base_link", "tool", motion.t_ns[:1], [[0.3, 0, 0.5]], Rotation.identity(1))
    path = write_tf_log(tmp_path / f"drive.{'bag' if kind == 'ros1' else 'mcap'}", kind, tf=[motion],
                        static=[tool], joint_t_ns=motion.t_ns)
    log = read_log(path)
    np.testing.assert_allclose(log.base[:, 0], pos[:, 0], atol=1e-12)
    np.testing.assert_allclose(log.base[:, 1], pos[:, 1], atol=1e-12)
    np.testing.assert_allclose(log.base[:, 2], yaw, atol=1e-12)
    assert log.meta["topics_used"]["base"] == "/tf:odom>base_link"
    assert log.meta["signal_origins"]["base"] == "found by type"
    assert any("/tf chain odom -> base_link" in note for note in log.meta["discovery"])


def test_tf_chain_named_by_the_user(tmp_path):
    motion, pos, yaw = _drive("map", "base_footprint")
    path = write_tf_log(tmp_path / "drive.bag", tf=[motion], joint_t_ns=motion.t_ns)
    log = read_log(path, topics={"base": "/tf:map>base_footprint"})
    np.testing.assert_allclose(log.base[:, 2], yaw, atol=1e-12)
    with pytest.raises(BadInput, match="frame 'odom' is not in the recorded transforms; frames present: "
                                       "base_footprint, map"):
        read_log(path, topics={"base": "/tf:odom>base_footprint"})


def test_no_base_frames_no_base(tmp_path):
    motion, _, _ = _drive("world", "arm")
    path = write_tf_log(tmp_path / "arm.bag", tf=[motion], joint_t_ns=motion.t_ns)
    log = read_log(path)
    assert log.base is None and "base" not in log.meta["topics_used"]
