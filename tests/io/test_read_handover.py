"""read_log keeps its readers' freshly allocated arrays (no second copy); build_log on streams
a caller holds copies them."""

import numpy as np
import pytest

from mrrtool import JointLog, read_log, write_log
from mrrtool.io import build_log, read_raw


@pytest.fixture
def recorded():
    rng = np.random.default_rng(3)
    t = np.arange(2000) * 1e-3
    return JointLog(t=t, joint_names=("a", "b"), q=rng.normal(size=(2000, 2)), dq=rng.normal(size=(2000, 2)),
                    tau_s=rng.normal(size=(2000, 2)), base=rng.normal(size=(2000, 3)))


@pytest.mark.parametrize("name", ["run.mcap", "run.bag", "run.csv"])
def test_fresh_streams_are_kept_and_a_callers_are_copied(tmp_path, recorded, name):
    path = write_log(recorded, tmp_path / name)
    raw = read_raw(path)
    copied = build_log(raw)  # the caller holds raw: its arrays are copied and stay writable
    for signal, stream in raw.streams.items():
        assert not np.shares_memory(getattr(copied, signal), stream.values) and stream.values.flags.writeable
    kept = build_log(read_raw(path), fresh=True)
    back = read_log(path)
    for log in (copied, kept, back):
        for signal in ("q", "dq", "tau_s"):
            np.testing.assert_array_equal(getattr(log, signal), getattr(recorded, signal))
            assert not getattr(log, signal).flags.writeable
        np.testing.assert_allclose(log.t, recorded.t, rtol=0, atol=1e-12)
    fresh = read_raw(path)
    log = build_log(fresh, fresh=True)
    assert all(getattr(log, s) is st.values for s, st in fresh.streams.items())
    assert log.t is fresh.streams["q"].t
