"""The glr's slope statistic as its kernel computes it against a direct evaluation of
max_j S_j² / (2 D_n), and the glr inlined into its pass without reference counts."""

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrrtool.faults import steps
from mrrtool.faults.thresholds import ThresholdSpec, residual_test


def _test(window: float, stride: float):
    return residual_test(ThresholdSpec(method="glr", glr_window=window, glr_stride=stride), 1e-3, 1.0, 10.0,
                         np.zeros(4), None)


def _direct(test, zs, restarts):
    """max over the live candidates j of (Σ_{i=j}^{k} (i − j + 1) z_i)² / (2 D_n), each sum formed afresh."""
    slots, stride = test.glr_slots, test.glr_stride
    out, born = [], []
    for k, restart in enumerate(restarts):
        if restart:
            born = []
            out.append(0.0)
            continue
        if k % stride == 0:
            born = (born + [k])[-slots:]
        g = []
        for j in born:
            n = np.arange(1, k - j + 2, dtype=float)
            s = float(np.dot(n, zs[j:k + 1]))
            g.append(s * s / (2.0 * float(np.dot(n, n))))
        out.append(max((v for v in g if not np.isnan(v)), default=0.0))
    return np.array(out)


sequences = st.integers(100, 400).flatmap(lambda n: st.tuples(
    st.lists(st.floats(-10, 10), min_size=n, max_size=n),  # the kernel sees z clipped to ±clip = 10
    st.lists(st.integers(0, n - 1), max_size=4),  # restarts
    st.lists(st.integers(0, n - 1), max_size=2),  # nan samples
    st.floats(-1.0, 1.0),  # a slope
    st.sampled_from([(0.05, 0.003), (0.1, 0.005), (0.03, 0.001), (0.02, 0.02)])))


@settings(max_examples=25, deadline=None)
@given(sequences)
def test_the_kernels_statistic_is_the_direct_maximum(case):
    zs, restart_at, nan_at, slope, (window, stride) = case
    test = _test(window, stride)
    z = np.clip(np.array(zs) + slope * np.arange(len(zs)) / 50, -10, 10)
    z[nan_at] = np.nan
    restarts = np.zeros(len(z), dtype=bool)
    restarts[restart_at] = True
    buf = steps.residual_buffers(test)
    lay = steps.glr_layout(test.glr_slots, test.glr_stride, test.glr_delay)
    got = np.array([steps.slope_glr(test, buf.glr, buf.glr_i, buf.glr_bits, lay, k, v, r)
                    for k, (v, r) in enumerate(zip(z, restarts))])
    want = _direct(test, z, restarts)
    # to rounding: the kernel adds n z to each sum sample by sample (error in G about 1e-16 · n · max z²)
    bad = np.abs(got - want) > 1e-9 * want + 1e-10 * (1.0 + np.nanmax(np.abs(z), initial=0.0)) ** 2
    assert not bad.any(), np.flatnonzero(bad)[:5]


@pytest.mark.slow  # compiles the cusum and glr passes afresh (about 30 s)
def test_the_glr_is_inlined_into_its_pass_without_reference_counts():
    """The glr's state is taken by pointer (``steps.glr_drift_stat``): inlined into the pass it adds
    no call at every sample (a call copied its arguments and spilled the pass's registers) and no
    reference count (the buffers' arrays used inside its loops took two atomic counts each per
    sample). Compiled afresh here (a kernel loaded from the cache cannot be inspected)."""
    from numba import njit

    from mrrtool.faults import joint_pass
    from mrrtool.faults.estimator import EstimatorSettings, adaptive_law, front_end, m0_for
    from mrrtool.robot import load_robot

    estimator, dt = EstimatorSettings(), 1e-3
    joint = load_robot("mrr-2link").joints[0]
    nominal = joint.friction
    x = np.zeros((16, 1))
    counts, irs = {}, {}
    for method in ("cusum", "glr"):
        test = residual_test(ThresholdSpec(method=method), dt, *estimator.filter_gains, nominal.theta, None)
        kernel = njit(nogil=True)(joint_pass._build.__wrapped__(test.method).py_func)
        law = adaptive_law(estimator, nominal.theta, m0_for(nominal, estimator), dt)
        kernel(front_end(estimator, joint, nominal, dt), steps.filter_memory(), law,
               tuple(float(v) for v in nominal.theta), test, steps.residual_buffers(test), steps.residual_memory(test),
               x, x, x, np.empty((0, 1)), 0, np.arange(16) * dt, 16, np.empty(16, dtype=np.bool_),
               joint_pass.history_arrays(16, 16))
        irs[method] = ir = kernel.inspect_llvm(kernel.signatures[0])
        counts[method] = (ir.count("@NRT_incref"), ir.count("@NRT_decref"))
    called = set(re.findall(r"@_ZN[0-9A-Za-z_]*?\d+(glr_drift_stat|slope_glr|drift_innovation)", irs["glr"]))
    assert not called  # inlined: no function of the glr's per-sample work is called
    assert counts["glr"] == counts["cusum"], counts  # the glr's state adds no reference count
