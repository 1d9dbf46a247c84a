"""Hermite cubic splines through knots, Eq. (4.10)-(4.14) and Appendix 1 of the thesis.

Per segment i (local parameter s in [0, 1]), in each coordinate:

    X_i(s) = a_i (s-1)^2 (2s+1) + b_i s^2 (3-2s) + c_i s (s-1)^2 - d_i s^2 (1-s)     (4.10)

with a_i = p_i, b_i = p_{i+1}, c_i = eta_{i-1}, d_i = eta_i (4.14; 1-based segments, 0-based
eta). C2 continuity at the interior knots gives the tridiagonal system (4.13), with row i's
right-hand side read as 3 (p_{i+1} - p_{i-1}) (docs/design.md, Interpretations of the thesis):

    eta_0 = v_init;  eta_{i-1} + 4 eta_i + eta_{i+1} = 3 (p_{i+1} - p_{i-1});  eta_{n-1} = v_final

solved here by forward elimination and back substitution (the Thomas algorithm), all
coordinates at once: the matrix is diagonally dominant, so no pivoting is needed, and this is the
elimination LAPACK's banded solver performs on it (the same numbers as ``scipy.linalg.solve_banded``,
without importing ``scipy.linalg`` on the path of ``plan-path``; docs/design.md, Performance).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import BadInput


def knot_slopes(p: np.ndarray, v_init, v_final) -> np.ndarray:
    """eta (n, d) of Eq. (4.13) for knots p (n, d) and end slopes v_init, v_final (d,)."""
    p = np.asarray(p, dtype=float)
    if p.ndim == 1:
        p = p[:, None]
    n = p.shape[0]
    if n < 2:
        raise BadInput(f"a Hermite path needs at least 2 knots, got {n}")
    eta = np.empty_like(p)
    eta[0] = np.broadcast_to(np.asarray(v_init, dtype=float), p.shape[1:])
    eta[-1] = np.broadcast_to(np.asarray(v_final, dtype=float), p.shape[1:])
    if n > 2:
        eta[1:-1] = 3.0 * (p[2:] - p[:-2])
    # rows: eta_0 alone; 1, 4, 1 on rows 1..n-2; eta_{n-1} alone
    diag = [1.0] + [4.0] * (n - 2) + [1.0]
    upper = [0.0] + [1.0] * (n - 2)  # row i's entry in column i+1
    lower = [1.0] * (n - 2) + [0.0]  # row i+1's entry in column i
    for i in range(n - 1):  # forward elimination: diag becomes U's diagonal
        factor = lower[i] / diag[i]
        diag[i + 1] = diag[i + 1] - factor * upper[i]
        eta[i + 1] = eta[i + 1] - factor * eta[i]
    eta[-1] = eta[-1] / diag[-1]
    for i in range(n - 2, -1, -1):  # back substitution
        eta[i] = (eta[i] - eta[i + 1] * upper[i]) / diag[i]
    return eta


@dataclass(frozen=True, eq=False)
class HermitePath:
    """Piecewise Hermite cubic through knots (n, d); segment i spans u in [i, i+1]."""

    knots: np.ndarray
    eta: np.ndarray

    @property
    def n_segments(self) -> int:
        return self.knots.shape[0] - 1

    def coefficients(self) -> dict[str, np.ndarray]:
        """a, b, c, d per segment (n-1, d), Eq. (4.14)."""
        return {"a": self.knots[:-1], "b": self.knots[1:], "c": self.eta[:-1], "d": self.eta[1:]}

    def evaluate(self, u: np.ndarray, order: int = 0) -> np.ndarray:
        """Position (order 0) or d^k/du^k (order 1, 2) at global parameters u (M,) -> (M, d)."""
        u = np.asarray(u, dtype=float)
        i = np.clip(np.floor(u).astype(int), 0, self.n_segments - 1)
        s = u - i
        if order == 0:
            h = ((s - 1) ** 2 * (2 * s + 1), s * s * (3 - 2 * s), s * (s - 1) ** 2, -s * s * (1 - s))
        elif order == 1:
            h = (6 * s * s - 6 * s, 6 * s - 6 * s * s, 3 * s * s - 4 * s + 1, 3 * s * s - 2 * s)
        elif order == 2:
            h = (12 * s - 6, 6 - 12 * s, 6 * s - 4, 6 * s - 2)
        else:
            raise ValueError("order must be 0, 1 or 2")
        a, b, c, d = np.take(self._segments, i, axis=2)  # (d, M) each: coordinates first, products along u
        return (h[0] * a + h[1] * b + h[2] * c + h[3] * d).T

    @cached_property
    def _segments(self) -> np.ndarray:
        """(4, d, n-1): a, b, c, d of Eq. (4.14) per coordinate and segment."""
        return np.stack([self.knots[:-1].T, self.knots[1:].T, self.eta[:-1].T, self.eta[1:].T])


def hermite_path(p: np.ndarray, v_init, v_final) -> HermitePath:
    """The C2 Hermite spline of Eq. (4.10)-(4.14) through knots p (n, d).

    Parameters
    ----------
    p : array_like, (n, d)
        Knots, n >= 2 (a 1-D array is one coordinate).
    v_init, v_final : array_like, (d,)
        Slopes dX/du at the first and last knot (per unit segment parameter).

    Returns
    -------
    HermitePath
        Knots and knot slopes eta of Eq. (4.13); segment i spans u in [i, i+1].

    Raises
    ------
    BadInput
        Fewer than 2 knots.

    References
    ----------
    S. Ahmad (2013), Eq. (4.10)-(4.14) and the worked example of Appendix 1.

    Examples
    --------
    Appendix 1: knots (1, 1), (2, 1), (3, 2) with zero end velocities.

    >>> path = hermite_path([[1, 1], [2, 1], [3, 2]], [0, 0], [0, 0])
    >>> path.eta.tolist()
    [[0.0, 0.0], [1.5, 0.75], [0.0, 0.0]]
    >>> path.evaluate([0.0, 1.0, 2.0]).tolist()
    [[1.0, 1.0], [2.0, 1.0], [3.0, 2.0]]
    """
    p = np.asarray(p, dtype=float)
    if p.ndim == 1:
        p = p[:, None]
    return HermitePath(knots=p.copy(), eta=knot_slopes(p, v_init, v_final))
