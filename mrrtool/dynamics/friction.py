"""Joint friction models under rigid-body dynamics: the columns they add to the torque regressor.

Friction is link-side torque τ_f(q̇) per joint (the measured torque is link side), linear in its
parameters so it is identified jointly with the base inertial parameters:

``asymmetric``
    τ_f = Fc_pos + B_pos q̇ for q̇ > 0, −Fc_neg + B_neg q̇ for q̇ < 0 (Fc, B magnitudes, as
    ``identify-friction`` with the asymmetric model). A constant torque offset is not separable
    from the two Coulomb levels and is absorbed by them.
``thesis``
    Eq. (2.22) without the load terms (g1 = g2 = 0: they need the torque of the joint's own
    sensor as the load, which under rigid-body dynamics is the output, not an input):
    τ_f = B q̇ + (Fc + Fs e^{−Fτ q̇²}) sign q̇ + offset. Linear given Fτ; Fτ is chosen per joint
    from a grid (``STRIBECK_GRID``) by the lowest residual, the others held (coordinate descent).
``sigmoid``
    τ_f = Fc tanh(q̇ / v_s) + B q̇ + offset, a smooth Coulomb term (v_s the option
    ``sigmoid_velocity``), as in Gaz et al. (RA-L 2019).

The symmetric models (thesis, sigmoid) carry a constant ``offset`` per joint (the torque
sensor's bias); their Fc_pos = Fc_neg = Fc and B_pos = B_neg = B.
"""

from __future__ import annotations

import numpy as np

#: each model's parameters per joint, in column order (the models: ``options.FRICTION_MODELS``)
PARAMETERS = {
    "asymmetric": ("Fc_pos", "Fc_neg", "B_pos", "B_neg"),
    "thesis": ("B", "Fc", "Fs", "offset"),
    "sigmoid": ("Fc", "B", "offset"),
}
UNITS = {"Fc_pos": "N m", "Fc_neg": "N m", "B_pos": "N m s/rad", "B_neg": "N m s/rad", "Fc": "N m",
         "B": "N m s/rad", "Fs": "N m", "offset": "N m", "Ftau": "s^2/rad^2"}
STRIBECK_GRID = np.geomspace(1.0, 1e4, 25)  # Fτ, s²/rad²
STRIBECK_SWEEPS = 2


def columns(model: str, dq: np.ndarray, sigmoid_velocity: float = 0.05, ftau: float = 100.0) -> np.ndarray:
    """The friction columns of one joint's velocities ``dq`` (N,), shape (N, k), ``PARAMETERS[model]`` order."""
    pos, neg = (dq > 0).astype(float), (dq < 0).astype(float)
    sign = pos - neg
    if model == "asymmetric":
        return np.column_stack([pos, -neg, dq * pos, dq * neg])
    if model == "thesis":
        return np.column_stack([dq, sign, np.exp(-ftau * dq * dq) * sign, np.ones_like(dq)])
    return np.column_stack([np.tanh(dq / sigmoid_velocity), dq, np.ones_like(dq)])


def asymmetric_torque(dq: np.ndarray, Fc_pos, Fc_neg, B_pos, B_neg) -> np.ndarray:
    """τ_f of the asymmetric model for velocities ``dq`` (N, n) and per-joint parameters (n,)."""
    return np.where(dq > 0, Fc_pos + B_pos * dq, np.where(dq < 0, -np.asarray(Fc_neg) + B_neg * dq, 0.0))


def directional(model: str, values: dict) -> dict:
    """Fc_pos, Fc_neg, B_pos, B_neg of a joint's fitted ``values`` (symmetric models: Fc, B both ways)."""
    if model == "asymmetric":
        return {k: values[k] for k in PARAMETERS["asymmetric"]}
    return {"Fc_pos": values["Fc"], "Fc_neg": values["Fc"], "B_pos": values["B"], "B_neg": values["B"]}
