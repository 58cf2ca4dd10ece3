"""Sphere in longitude/latitude parametrization."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vfix.geometry import _surface_kernels as kern
from vfix.geometry.surface import Surface, _as_vec3, as_radius, frame_from_axis

__all__ = ["Sphere"]


class Sphere(Surface):
    """Sphere of ``radius`` R about ``center``.

    Parametrization (θ1 = longitude φ, θ2 = latitude λ, both [rad]):

        σ(θ) = c + R (cos λ cos φ u + cos λ sin φ v + sin λ w),

    with w = ``pole_axis`` and (u, v, w) right-handed orthonormal. e_⊥ = σ_φ × σ_λ/‖·‖ points
    outward, so ξ1 = ‖y − c‖ − R. θ1 is closed (domain [−π, π), wraps); θ2 ∈ [−π/2, π/2].
    The parametrization is regular on the open band |λ| < π/2; at the two poles λ = ±π/2
    (on the line c + s·w) σ_φ = 0: there β1 = β2 = 0 and projections are reported infeasible
    (their point, normal and ξ1 are still correct) — choose ``pole_axis`` away from where the
    fixture is used.

    H = G ‖y − c‖/R, so every point except the centre is in the feasible neighbourhood (6).
    Closest point in closed form.

    Args:
        center: (3,) [m]. radius: R > 0 [m]. pole_axis: (3,) nonzero, default [0, 0, 1].
        u_axis: direction of φ = 0 (projected normal to the pole axis).
        orientation: σ_r, an Orientation (k = 2) or 3 ZYX Euler angles [rad].

    Raises:
        InvalidGeometry: non-positive/NaN radius, zero pole axis, wrong shapes.
    """

    def __init__(
        self,
        center: Any,
        radius: float,
        pole_axis: Any = (0.0, 0.0, 1.0),
        u_axis: Any = None,
        *,
        orientation: Any = None,
    ) -> None:
        c = _as_vec3(center, "center")
        R = as_radius(radius)
        u, v, w = frame_from_axis(pole_axis, u_axis, axis_name="pole_axis")
        super().__init__(
            [[-math.pi, math.pi], [-0.5 * math.pi, 0.5 * math.pi]], (True, False), orientation
        )
        self.center, self.radius = c, R
        self.u, self.v, self.pole_axis = u, v, w
        self._set_kernel(
            kern.SPHERE,
            kern.pack_params(kern.SPHERE_PARAMS, center=c, radius=R, u=u, v=v, pole_axis=w),
        )

    def _global_search(self, y: np.ndarray):  # closed form
        return self._local(y, np.zeros(2))[1]

    def __repr__(self) -> str:
        return f"Sphere(center={self.center.tolist()}, radius={self.radius})"
