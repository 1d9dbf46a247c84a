"""Assertions shared by the I/O tests."""

import numpy as np

from mrrtool import JointLog
from mrrtool.log import JOINT_SIGNALS


def assert_same_log(a: JointLog, b: JointLog) -> None:
    """Every signal, time stamp and truth value equal, bit for bit."""
    assert a.joint_names == b.joint_names and a.t0_ns == b.t0_ns
    np.testing.assert_array_equal(a.t, b.t)
    for name in (*JOINT_SIGNALS, "base", "wrench"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            np.testing.assert_array_equal(x, y, err_msg=name)
    assert a.truth_values == b.truth_values
    assert a.truth_series.keys() == b.truth_series.keys()
    for k in a.truth_series:
        np.testing.assert_array_equal(a.truth_series[k], b.truth_series[k])
