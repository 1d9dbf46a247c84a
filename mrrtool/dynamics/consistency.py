"""Physical consistency of identified base parameters, with the URDF's values as the prior.

The base parameters β do not give each link's mass and inertia, so consistency cannot be read off
β. Instead: is there a physically consistent body that reproduces β within its 95 % intervals?
Each link's standard parameters are written through its pseudo-inertia matrix (Wensing, Kim,
Slotine, "Linear matrix inequalities for physically consistent inertial parameter
identification", RA-L 2018)::

    J = [[Σ, h], [hᵀ, m]],   Σ = ½ tr(Ī) I₃ − Ī,   h = m c

(Ī the inertia about the link frame's origin), and J ≻ 0 holds exactly when the mass is positive
and the inertia about the centre of mass satisfies the triangle inequalities. With J = L Lᵀ (L
lower triangular: 10 numbers per link, as many as the standard parameters) every L is a
consistent body, so the fit

    min_L Σ_i ((P π(L) − β)_i / w_i)² + λ Σ_k ((π(L) − π₀)_k / s_k)²

(w the half-widths of β's intervals, π₀ the URDF's parameters, s their scale, λ = ``PRIOR_WEIGHT``)
is unconstrained (``scipy.optimize.least_squares``). The data are taken as consistent when every
base parameter of the fitted body lies within its interval (``worst_sigma`` ≤ 1); the URDF only
fills in what the data cannot determine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PRIOR_WEIGHT = 1e-2
MAX_EVALUATIONS = 200
PD_FLOOR = 1e-9  # added to the URDF's pseudo-inertia before its Cholesky factor (a degenerate URDF link)


@dataclass(frozen=True)
class LinkBody:
    """One link of the fitted consistent body.

    Attributes
    ----------
    link : str
    mass : float
        kg.
    com : tuple of 3 float
        m, in the link frame.
    principal_inertia : tuple of 3 float
        Principal moments about the centre of mass, ascending, kg·m².
    """

    link: str
    mass: float
    com: tuple[float, float, float]
    principal_inertia: tuple[float, float, float]

    def to_dict(self) -> dict:
        """JSON form."""
        return {"link": self.link, "mass": self.mass, "com": list(self.com),
                "principal_inertia": list(self.principal_inertia)}


@dataclass(frozen=True)
class Consistency:
    """The consistent body nearest to the data and the prior.

    Attributes
    ----------
    consistent : bool
        Every base parameter of the body within its 95 % interval.
    worst_sigma : float
        max |P π − β| / half-width over the base parameters.
    worst : tuple of str
        The base parameters outside their intervals (names), worst first.
    links : tuple of LinkBody
    """

    consistent: bool
    worst_sigma: float
    worst: tuple[str, ...]
    links: tuple[LinkBody, ...]

    def to_dict(self) -> dict:
        """JSON form."""
        return {"method": "pseudo-inertia (L L^T) body nearest to the base parameters and the URDF's values",
                "consistent": self.consistent, "worst_sigma": self.worst_sigma, "outside": list(self.worst),
                "links": [c.to_dict() for c in self.links]}


def _pi_of_pseudo(J: np.ndarray) -> np.ndarray:
    """Standard parameters (Pinocchio's order) of a pseudo-inertia J (linear in J)."""
    sigma, h, m = J[:3, :3], J[:3, 3], J[3, 3]
    inertia = np.trace(sigma) * np.eye(3) - sigma
    return np.array([m, *h, inertia[0, 0], inertia[0, 1], inertia[1, 1], inertia[0, 2], inertia[1, 2], inertia[2, 2]])


def _factor_of_pi(p: np.ndarray) -> np.ndarray:
    m, h = p[0], p[1:4]
    ixx, ixy, iyy, ixz, iyz, izz = p[4:]
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    J = np.zeros((4, 4))
    J[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    J[:3, 3] = J[3, :3] = h
    J[3, 3] = m
    w, v = np.linalg.eigh(J)
    return np.linalg.cholesky(v @ np.diag(np.maximum(w, PD_FLOOR)) @ v.T)


_TRIL = np.tril_indices(4)


def consistent_body(P: np.ndarray, beta: np.ndarray, half: np.ndarray, prior: np.ndarray,
                    links: tuple[str, ...], names: tuple[str, ...]) -> Consistency:
    """The consistent body of the module docstring, and whether it reproduces β within ``half``."""
    from scipy.optimize import least_squares

    n = len(links)
    w = np.maximum(half, 1e-12)
    scale = np.abs(prior) + 1e-3 * np.max(np.abs(prior))

    def factors(x: np.ndarray) -> list[np.ndarray]:
        out = []
        for i in range(n):
            L = np.zeros((4, 4))
            L[_TRIL] = x[10 * i:10 * (i + 1)]
            out.append(L)
        return out

    def standard(x: np.ndarray) -> np.ndarray:
        return np.concatenate([_pi_of_pseudo(L @ L.T) for L in factors(x)])

    def residual(x: np.ndarray) -> np.ndarray:
        pi = standard(x)
        return np.concatenate([(P @ pi - beta) / w, np.sqrt(PRIOR_WEIGHT) * (pi - prior) / scale])

    def jacobian(x: np.ndarray) -> np.ndarray:
        dpi = np.zeros((10 * n, 10 * n))  # d pi / d x, block diagonal
        for i, L in enumerate(factors(x)):
            for k, (a, b) in enumerate(zip(*_TRIL)):
                dJ = np.zeros((4, 4))
                dJ[a] += L[:, b]  # d(L L^T)/dL_ab = E_ab L^T + L E_ba
                dJ[:, a] += L[:, b]
                dpi[10 * i:10 * (i + 1), 10 * i + k] = _pi_of_pseudo(dJ)
        return np.vstack([P @ dpi / w[:, None], np.sqrt(PRIOR_WEIGHT) * dpi / scale[:, None]])

    x0 = np.concatenate([_factor_of_pi(p)[_TRIL] for p in prior.reshape(n, 10)])
    x = least_squares(residual, x0, jac=jacobian, method="lm", max_nfev=MAX_EVALUATIONS).x
    pi = standard(x)
    sigma = np.abs(P @ pi - beta) / w
    order = np.argsort(-sigma)
    bodies = []
    for link, p in zip(links, pi.reshape(n, 10)):
        m = float(p[0])
        com = p[1:4] / m
        ixx, ixy, iyy, ixz, iyz, izz = p[4:]
        about_com = (np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
                     - m * (com @ com * np.eye(3) - np.outer(com, com)))
        moments = np.linalg.eigvalsh(about_com)
        bodies.append(LinkBody(link, m, (float(com[0]), float(com[1]), float(com[2])),
                               (float(moments[0]), float(moments[1]), float(moments[2]))))
    return Consistency(bool(sigma.max() <= 1.0), float(sigma.max()),
                       tuple(names[i] for i in order if sigma[i] > 1.0), tuple(bodies))
