"""The safe margin's grid operations in numpy: the same cells and distances as scipy.ndimage."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

from mrrtool.planning.grid import distance_to_false, region_of

GRIDS = st.tuples(st.integers(1, 4), st.integers(1, 25), st.integers(1, 25)).flatmap(
    lambda shape: arrays(bool, shape, elements=st.booleans()))


def _scipy_region(mask, seed):
    out = np.zeros_like(mask)
    for k in range(mask.shape[0]):
        lab, _ = ndimage.label(mask[k])
        for i, j in zip(*np.nonzero(seed[k] & mask[k])):
            out[k] |= lab == lab[i, j]
    return out


@settings(max_examples=200, deadline=None)
@given(GRIDS, st.integers(0, 2**32 - 1))
def test_region_is_the_labelled_component_of_the_seed(mask, seed_int):
    rng = np.random.default_rng(seed_int)
    seed = rng.random(mask.shape) < 0.02
    np.testing.assert_array_equal(region_of(mask, seed), _scipy_region(mask, seed))


@settings(max_examples=200, deadline=None)
@given(GRIDS)
def test_distance_equals_distance_transform_edt_bit_for_bit(mask):
    got = distance_to_false(mask)
    for k in range(mask.shape[0]):
        if mask[k].all():
            assert np.isinf(got[k]).all()  # no False cell: no finite distance
        else:
            np.testing.assert_array_equal(got[k], ndimage.distance_transform_edt(mask[k]))


def test_worked_example():
    mask = np.ones((1, 5, 5), dtype=bool)
    mask[0, 0, 0] = False
    d = distance_to_false(mask)[0]
    assert d[0, 0] == 0 and d[0, 3] == 3 and d[4, 4] == pytest.approx(np.hypot(4, 4), abs=0)
    ring = np.zeros((1, 5, 5), dtype=bool)
    ring[0, 0, :] = ring[0, 4, :] = ring[0, :, 0] = ring[0, :, 4] = True  # a ring, its hole apart
    ring[0, 2, 2] = True
    seed = np.zeros_like(ring)
    seed[0, 0, 3] = True
    kept = region_of(ring, seed)[0]
    assert kept.sum() == 16 and not kept[2, 2]
