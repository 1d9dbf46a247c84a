"""The canonical CSV path's float converter (pandas' C parser, its default "high" precision) reads
the writer's repr text of any double back bit for bit: the 17-digit round trip holds without
pandas' slower ``float_precision="round_trip"`` (docs/design.md, Performance)."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from property.budget import examples

from mrrtool.io.csvlog import parse_float_csv

doubles = st.floats(allow_nan=False, allow_infinity=False, width=64)


def _parsed(values: np.ndarray) -> np.ndarray:
    """``values`` (N, 2) written as repr text under a header, parsed by the canonical path."""
    head = b"time,a\n"
    body = "".join(f"{x!r},{y!r}\n" for x, y in values.tolist()).encode()
    block = parse_float_csv(head + body, len(head), ["time", "a"], [[0, 1]])
    assert block is not None
    return block[0]


@examples(200)
@given(st.lists(st.tuples(doubles, doubles), min_size=1, max_size=50))
def test_any_double_reads_back_bit_for_bit(rows):
    values = np.array(rows, dtype=np.float64)
    np.testing.assert_array_equal(_parsed(values).view(np.uint64), values.view(np.uint64))


def test_random_bit_patterns_read_back_bit_for_bit():
    rng = np.random.default_rng(14)
    bits = rng.integers(0, 2**64, size=(100_000, 2), dtype=np.uint64, endpoint=False)
    values = bits.view(np.float64)
    values = values[np.isfinite(values).all(axis=1)]  # every exponent, subnormals included
    np.testing.assert_array_equal(_parsed(values).view(np.uint64), values.view(np.uint64))
