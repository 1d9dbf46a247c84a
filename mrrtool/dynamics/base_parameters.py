"""Base inertial parameters: the combinations of the standard parameters the joint torques determine.

Not every standard parameter π (10 per link) changes the joint torques: some never act (the
first link's mass on a fixed base), some only in fixed combinations (a link's mass with the next
link's first moment along their common axis). The base parameters β are the largest set of
independent combinations (Khalil & Dombre 2002, ch. 12; Gautier 1990, "Numerical calculation of
the base inertial parameters of robots"): stack the regressor Y(q, q̇, q̈) at random samples into
W, and factor W P = Q R by QR with column pivoting. The first b pivoted columns (b = rank of R)
are independent; the others are combinations of them, R₁₁⁻¹ R₁₂. Then

    Y π = Y_b β,   β = π_b + K π_d,   K = R₁₁⁻¹ R₁₂

with π_b the independent, π_d the dependent standard parameters. β depends only on the
chain, not on the data; whether a log excites all of β is a separate question (its condition
number, in the identification).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rigid_body import RigidBody

N_RANDOM = 40  # random samples per joint for the numerical rank
RANK_TOLERANCE = 1e-8  # |R_ii| / |R_11| below which a pivoted column is dependent
SEED = 12345


@dataclass(frozen=True)
class BaseParameters:
    """The chain's base parameters.

    Attributes
    ----------
    independent : (b,) int ndarray
        Indices into π of the independent standard parameters (π_b), in pivot order.
    dependent : (d,) int ndarray
        Indices of the dependent ones (π_d).
    K : (b, d) ndarray
        β = π_b + K π_d.
    names : tuple of str
        A name per base parameter: its independent standard parameter's, with ``+`` when
        dependent ones are combined into it.
    """

    independent: np.ndarray
    dependent: np.ndarray
    K: np.ndarray
    names: tuple[str, ...]

    @property
    def n(self) -> int:
        """b, the number of base parameters."""
        return len(self.independent)

    def projection(self, n_standard: int) -> np.ndarray:
        """P with β = P π, shape (b, 10 n)."""
        P = np.zeros((self.n, n_standard))
        P[np.arange(self.n), self.independent] = 1.0
        P[:, self.dependent] = self.K
        return P

    def of(self, pi: np.ndarray) -> np.ndarray:
        """β of standard parameters π."""
        return self.projection(len(pi)) @ pi


def base_parameters(body: RigidBody, seed: int = SEED) -> BaseParameters:
    """The base parameters of ``body``'s chain, from its regressor at random samples.

    Positions are drawn within the joint limits (±π where there are none), velocities and
    accelerations from a standard normal: random samples have no special structure, so the rank
    found is the structural one.
    """
    from scipy.linalg import qr

    n = body.n_joints
    rng = np.random.default_rng(seed)
    lower = np.array([-np.pi if j.lower is None else j.lower for j in body.chain.joints])
    upper = np.array([np.pi if j.upper is None else j.upper for j in body.chain.joints])
    m = N_RANDOM * n
    q = lower + (upper - lower) * rng.random((m, n))
    W = body.regressor(q, rng.standard_normal((m, n)), rng.standard_normal((m, n))).reshape(m * n, -1)
    _, R, pivots = qr(W, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    b = int(np.sum(diag > RANK_TOLERANCE * diag[0]))
    independent, dependent = pivots[:b], pivots[b:]
    K = np.linalg.solve(R[:b, :b], R[:b, b:])
    K[np.abs(K) < 1e-10] = 0.0
    names = body.parameter_names
    labels = tuple(names[i] + ("+" if np.any(K[k] != 0) else "") for k, i in enumerate(independent))
    return BaseParameters(independent, dependent, K, labels)
