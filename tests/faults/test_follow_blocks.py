"""Samples that arrive together go through the streaming detector in one call (``steps``), with
the same events and estimates as sample by sample (``step``)."""

import numpy as np
import pytest

from mrrtool.faults.stream import StreamingDetector
from mrrtool.faults.thresholds import parse_threshold


@pytest.mark.parametrize("method", ["glr", "sliding", "cusum"])
def test_blocks_equal_samples(robot, simlog, method):
    log = simlog("ramp", "j2", noise="realistic", seed=4, duration=3.0, fault_time=2.2)
    spec = parse_threshold(method, window=0.5, warmup=0.5)
    one = StreamingDetector(robot, log.joint_names, threshold=spec)
    single = [e for k in range(log.n_samples) for e in one.step(log.t[k], log.dq[k], log.tau_cmd[k], log.tau_s[k])]
    blocks = StreamingDetector(robot, log.joint_names, threshold=spec)
    cuts = np.unique(np.concatenate([[0, 1, 2, 3], np.random.default_rng(0).integers(0, log.n_samples, 60),
                                     [log.n_samples]]))
    together = []
    for a, b in zip(cuts[:-1], cuts[1:]):  # blocks of 1 to ~200 samples, the first ones single
        together += blocks.steps(log.t[a:b], log.dq[a:b], log.tau_cmd[a:b], log.tau_s[a:b])
    assert [e.to_dict() for e in together] == [e.to_dict() for e in single]
    assert any(e.event == "isolation" for e in single)
    np.testing.assert_array_equal(blocks.theta, one.theta)
    np.testing.assert_array_equal(blocks.hist["e"], one.hist["e"])
