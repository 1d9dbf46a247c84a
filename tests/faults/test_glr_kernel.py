"""The glr's slope statistic as its kernel computes it against a direct evaluation of
max_j S_j² / (2 D_n), and the glr's compiled call: few arguments, no reference counts."""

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


@pytest.mark.slow  # compiles the glr step afresh (about 5 s)
def test_the_glr_call_copies_few_arguments_and_takes_no_reference_counts():
    """A call of the glr's compiled function copies every scalar of its arguments: with
    ``ResidualTest`` and four arrays about 80, which cost more than its arithmetic, and each array
    took an atomic reference count. It takes a small tuple of constants and pointers. Compiled
    afresh here (a kernel loaded from the cache cannot be inspected)."""
    from numba import njit

    test = residual_test(ThresholdSpec(method="glr"), 1e-3, 1.0, 10.0, np.array([0.5, 0.1, 0.3, 0.1]), None)
    buf = steps.residual_buffers(test)
    c = steps.GlrConstants(test.glr_slots, test.glr_stride, test.glr_delay, test.glr_warmup, test.glr_lam,
                           test.w_a, test.w_b, test.floor, test.clip)
    stat = njit(nogil=True)(steps.glr_drift_stat.py_func)

    @njit
    def call(c, w, wi, bits, fit):
        return stat(c, steps._data_pointer(w), steps._data_pointer(wi), steps._data_pointer(bits),
                    steps._data_pointer(fit), 0, 0.1, 0.1, 0.2, 0.3, 0.4, False, 1.0)

    assert call(c, buf.glr, buf.glr_i, buf.glr_bits, buf.glr_fit) == 0.0  # in the warm-up
    ir = stat.inspect_llvm(stat.signatures[0])
    define = next(m for m in re.finditer(r"define [^\n]*?@\"?(_ZN[^\"(]+)\"?(\([^\n]*)\{\n(.*?)\n}\n", ir, re.S)
                  if "glr_drift_stat" in m.group(1))
    params, body = define.group(2), define.group(3)
    # the result, the exception and 9 constants, 4 pointers, 8 scalars (with ResidualTest and arrays: 74)
    assert params.count(",") + 1 <= 24, params
    assert "NRT_incref" not in body and "NRT_decref" not in body
