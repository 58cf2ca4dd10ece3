"""Circular cylinder parametrized by arc length around and height along the axis."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vfix.geometry import _surface_kernels as kern
from vfix.geometry.surface import Surface, _as_vec3, as_radius, frame_from_axis

__all__ = ["Cylinder"]


class Cylinder(Surface):
    """Cylinder of ``radius`` R about the line ``point`` + s·``axis``.

    Parametrization: θ1 = arc length around the axis [m] (closed, domain [−πR, πR), period
    2πR), θ2 = height along the axis measured from ``point`` [m] (domain [0, height], or
    unbounded if ``height`` is None):

        σ(θ) = p0 + R (cos(θ1/R) u + sin(θ1/R) v) + θ2 w.

    Both tangents are unit and orthogonal, so η of (7) is the physical displacement along the
    surface (arc length around, height along). e_⊥ = σ_θ1 × σ_θ2 points radially **outward**;
    ξ1 = ρ − R with ρ the distance from the axis. H = diag(ρ/R, 1): feasible everywhere except
    on the axis (and at the end circles of a finite cylinder). Closest point in closed form.

    Args:
        point: base point on the axis, (3,) [m]. axis: (3,) nonzero (normalized).
        radius: R > 0 [m]. height: None (infinite) or > 0 [m].
        u_axis: direction of θ1 = 0 (projected normal to the axis).
        orientation: σ_r, an Orientation (k = 2) or 3 ZYX Euler angles [rad].

    Raises:
        InvalidGeometry: non-positive/NaN radius or height, zero axis, wrong shapes.
    """

    def __init__(
        self,
        point: Any,
        axis: Any,
        radius: float,
        height: float | None = None,
        u_axis: Any = None,
        *,
        orientation: Any = None,
    ) -> None:
        p0 = _as_vec3(point, "point")
        R = as_radius(radius)
        u, v, w = frame_from_axis(axis, u_axis)
        if height is None:
            h_dom = [-math.inf, math.inf]
        else:
            h_dom = [0.0, as_radius(height, "height")]
        super().__init__([[-math.pi * R, math.pi * R], h_dom], (True, False), orientation)
        self.point, self.radius, self.height = p0, R, None if height is None else h_dom[1]
        self.u, self.v, self.axis = u, v, w
        self._set_kernel(
            kern.CYLINDER,
            kern.pack_params(kern.CYLINDER_PARAMS, point=p0, radius=R, u=u, v=v, axis=w),
        )

    def _global_search(self, y: np.ndarray):  # closed form
        return self._local(y, np.zeros(2))[1]

    def __repr__(self) -> str:
        return (
            f"Cylinder(point={self.point.tolist()}, axis={self.axis.tolist()}, "
            f"radius={self.radius}, height={self.height})"
        )
