"""Result type of the manifold coordinate transformations (12)–(14) and (37)–(38)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["ManifoldState"]


class ManifoldState(NamedTuple):
    """Manifold coordinates of the TCP at one sample (surface: k = 2, path: k = 1).

    Attributes:
        theta: θ*, the closest-point parameter, (k,).
        point: σ_t(θ*), (3,) [m].
        frame: (3, 3) orthonormal right-handed frame at θ*, as columns.
            Surface: (t1, t2, e_⊥) with t1 = σ_θ1/‖σ_θ1‖ and t2 = e_⊥ × t1 (the basis in which
            Υ* of (7) expresses η̇). Path: (e_∥, e_⊥, e_⋔), the parallel-transport frame.
        eta: tangential coordinates η1, (k,) [m]. Surface: integrated by explicit Euler (7).
            Path: arc length s(θ*) (unwrapped on closed curves).
        xi: transversal coordinates, (3 − k,) [m]. Surface: [ξ1] (9). Path: [ξ1, ξ3].
        y_hat_dot: Ĵ q̇ = L ẏ, (6,): [η̇ (k), ξ̇ (3 − k), rotational rows of J q̇ (3)].
        E: E_s (8)–(13) or E_p (38), (3, 3): [η̇; ξ̇] = E ẏ_t.
        J_hat: Ĵ = L J, (6, n).
        Jdot_hat_qdot: J̇̂ q̇ = L̇ ẏ + L J̇ q̇, (6,).
        beta: feasibility measures. Surface: (β1, β2) of (6). Path: (β,) with
            β = ‖σ'‖²/(‖σ'‖² − σ''ᵀ r) (SPEC §3).
        feasible: True inside the feasible neighbourhood (all β > 0, projection converged,
            interior point of a bounded manifold).
    """

    theta: np.ndarray
    point: np.ndarray
    frame: np.ndarray
    eta: np.ndarray
    xi: np.ndarray
    y_hat_dot: np.ndarray
    E: np.ndarray
    J_hat: np.ndarray
    Jdot_hat_qdot: np.ndarray
    beta: np.ndarray
    feasible: bool
