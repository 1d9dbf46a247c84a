import numpy as np
import pytest

from mrrtool import BadInput, JointLog, MissingSignal


def test_shapes_are_validated():
    t = np.arange(3) / 10
    with pytest.raises(BadInput, match=r"signal q: expected shape \(3, 2\), got \(3, 1\)"):
        JointLog(t=t, joint_names=("a", "b"), q=np.zeros((3, 1)))


def test_time_must_increase_and_error_says_where():
    with pytest.raises(BadInput, match=r"sample 2 at t=0.100000 s follows t=0.200000 s"):
        JointLog(t=np.array([0.0, 0.2, 0.1]), joint_names=("a",))


def test_nonfinite_samples_reported_with_count_and_place():
    q = np.zeros((4, 2))
    q[2, 1] = np.nan
    q[3, 1] = np.inf
    with pytest.raises(BadInput, match=r"q has 2 non-finite samples \(first: q\[b\] at t=0.200000 s, sample 2\)"):
        JointLog(t=np.arange(4) / 10, joint_names=("a", "b"), q=q)


def test_arrays_are_copied_and_read_only():
    q = np.zeros((2, 1))
    log = JointLog(t=np.arange(2.0), joint_names=("a",), q=q)
    q[0, 0] = 5.0
    assert log.q[0, 0] == 0.0
    with pytest.raises(ValueError):
        log.q[0, 0] = 1.0


def test_callers_arrays_are_never_aliased_nor_frozen():
    t, dq, base = np.arange(3.0), np.ones((3, 2)), np.zeros((3, 3))
    truth = np.array([1.0, 2.0, 3.0])
    log = JointLog(t=t, joint_names=("a", "b"), dq=dq, base=base, truth={"angle": truth})
    t[0], dq[1, 1], base[2, 0], truth[0] = -5.0, 7.0, 9.0, 4.0  # the caller's arrays stay writable
    assert log.t[0] == 0.0 and log.dq[1, 1] == 1.0 and log.base[2, 0] == 0.0 and log.truth["angle"][0] == 1.0
    for arr in (log.t, log.dq, log.base, log.truth["angle"]):
        assert not arr.flags.writeable and not np.shares_memory(arr, t) and not np.shares_memory(arr, dq)
        with pytest.raises(ValueError):
            arr[0] = 1.0


def test_adopt_keeps_fresh_float64_arrays_read_only_and_copies_the_rest():
    t, q = np.arange(4.0), np.arange(8.0).reshape(4, 2)
    strided = np.zeros((4, 4))[:, ::2]  # not C-contiguous: copied
    log = JointLog.adopt(t=t, joint_names=("a", "b"), q=q, dq=strided, mode=np.zeros((4, 2), dtype=np.int32))
    assert log.t is t and log.q is q and not q.flags.writeable and not t.flags.writeable
    assert not np.shares_memory(log.dq, strided) and log.dq.flags.c_contiguous and log.mode.dtype == np.float64
    with pytest.raises(BadInput, match=r"signal q has 1 non-finite samples \(first: q\[b\] at t=1.000000 s"):
        bad = np.zeros((4, 2))
        bad[1, 1] = np.nan
        JointLog.adopt(t=np.arange(4.0), joint_names=("a", "b"), q=bad)
    with pytest.raises(TypeError, match="unexpected fields"):
        JointLog.adopt(t=t, joint_names=("a", "b"), velocity=q)
    assert JointLog.adopt(t=np.arange(2.0), joint_names=("a",)).meta == {}


def test_select_keeps_its_fresh_arrays_and_copies_slices(full_log):
    mask = full_log.t < 0.05
    part = full_log.select(mask)
    np.testing.assert_array_equal(part.q, full_log.q[mask])
    np.testing.assert_array_equal(part.truth["door_angle"], full_log.truth["door_angle"][mask])
    assert not part.q.flags.writeable and not part.t.flags.writeable
    assert part.meta == full_log.meta and part.meta is not full_log.meta
    sliced = full_log.select(slice(0, 10))
    assert not np.shares_memory(sliced.q, full_log.q) and sliced.n_samples == 10


def test_require_names_missing_and_present_signals():
    log = JointLog(t=np.arange(2.0), joint_names=("a",), q=np.zeros((2, 1)), meta={"source": "x.bag"})
    with pytest.raises(MissingSignal, match=r"x.bag: friction needs tau_cmd, tau_s but the log has only \[q\]"):
        log.require("q", "tau_cmd", "tau_s", what="friction")


def test_window_and_select_keep_truth_series_aligned(full_log):
    w = full_log.window(0.1, 0.2)
    assert w.t[0] == pytest.approx(0.1) and w.t[-1] == pytest.approx(0.2)
    assert w.n_samples == 101
    np.testing.assert_array_equal(w.truth["door_angle"], full_log.truth["door_angle"][100:201])
    assert w.truth["fault_type"] == "ramp"
    with pytest.raises(BadInput, match="holds no samples"):
        full_log.window(5, 6)


def test_joint_index_by_name_or_number(full_log):
    assert full_log.joint_index("j2") == 1
    assert full_log.joint_index("3") == 2
    with pytest.raises(BadInput, match="no joint 'j9'"):
        full_log.joint_index("j9")
