"""Hermite splines, Eq. (4.10)-(4.14): the thesis's Appendix 1 example, continuity, banded solve."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrrtool.errors import BadInput
from mrrtool.planning.spline import hermite_path, knot_slopes


def test_appendix_1_worked_example_exactly():
    p = np.array([[1.0, 1.0], [2.0, 1.0], [3.0, 2.0]])
    path = hermite_path(p, [0.0, 0.0], [0.0, 0.0])
    np.testing.assert_array_equal(path.eta[:, 0], [0.0, 1.5, 0.0])
    np.testing.assert_array_equal(path.eta[:, 1], [0.0, 0.75, 0.0])
    c = path.coefficients()
    np.testing.assert_array_equal(c["a"][:, 0], [1, 2])
    np.testing.assert_array_equal(c["b"][:, 0], [2, 3])
    np.testing.assert_array_equal(c["c"][:, 0], [0, 1.5])
    np.testing.assert_array_equal(c["d"][:, 0], [1.5, 0])
    np.testing.assert_array_equal(c["a"][:, 1], [1, 1])
    np.testing.assert_array_equal(c["b"][:, 1], [1, 2])
    np.testing.assert_array_equal(c["c"][:, 1], [0, 0.75])
    np.testing.assert_array_equal(c["d"][:, 1], [0.75, 0])


def test_banded_solve_equals_the_dense_tridiagonal_system():
    rng = np.random.default_rng(0)
    n = 12
    p = rng.normal(size=(n, 2))
    v0, v1 = np.array([0.3, -0.2]), np.array([1.0, 0.5])
    A = np.zeros((n, n))
    A[0, 0] = A[-1, -1] = 1
    rhs = np.zeros((n, 2))
    rhs[0], rhs[-1] = v0, v1
    for i in range(1, n - 1):
        A[i, i - 1:i + 2] = [1, 4, 1]
        rhs[i] = 3 * (p[i + 1] - p[i - 1])
    np.testing.assert_allclose(knot_slopes(p, v0, v1), np.linalg.solve(A, rhs), atol=1e-12)


def test_spline_interpolates_with_c2_continuity_and_end_slopes():
    rng = np.random.default_rng(1)
    p = np.cumsum(rng.normal(size=(7, 2)), axis=0)
    v0, v1 = np.array([1.0, 0.0]), np.array([0.0, -2.0])
    path = hermite_path(p, v0, v1)
    np.testing.assert_allclose(path.evaluate(np.arange(7.0)), p, atol=1e-12)
    np.testing.assert_allclose(path.evaluate(np.array([0.0]), 1)[0], v0, atol=1e-12)
    np.testing.assert_allclose(path.evaluate(np.array([6.0]), 1)[0], v1, atol=1e-12)
    eps = 1e-9
    for k in range(1, 6):
        left, right = np.array([k - eps]), np.array([k + eps])
        for order in (0, 1, 2):
            np.testing.assert_allclose(path.evaluate(left, order), path.evaluate(right, order), atol=1e-6)


def test_formula_is_eq_4_10():
    path = hermite_path(np.array([[2.0], [5.0]]), [1.0], [-3.0])
    s = 0.3
    want = 2 * (s - 1) ** 2 * (2 * s + 1) + 5 * s**2 * (3 - 2 * s) + 1 * s * (s - 1) ** 2 - (-3) * s**2 * (1 - s)
    assert path.evaluate(np.array([s]))[0, 0] == pytest.approx(want)


def test_needs_two_knots():
    with pytest.raises(BadInput):
        hermite_path(np.array([[0.0, 0.0]]), [0, 0], [0, 0])


@settings(max_examples=300, deadline=None)
@given(st.integers(2, 40), st.integers(1, 3), st.floats(-3, 3), st.integers(0, 2**32 - 1))
def test_elimination_gives_lapacks_banded_solution_bit_for_bit(n, d, scale, seed):
    from scipy.linalg import solve_banded

    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n, d)) * 10.0**scale
    v0, v1 = rng.normal(size=d), rng.normal(size=d)
    ab = np.zeros((3, n))
    ab[1, :] = 4.0
    ab[1, 0] = ab[1, -1] = 1.0
    ab[0, 2:] = ab[2, :-2] = 1.0
    rhs = np.concatenate([v0[None], 3.0 * (p[2:] - p[:-2]), v1[None]])
    np.testing.assert_array_equal(knot_slopes(p, v0, v1), solve_banded((1, 1), ab, rhs))
