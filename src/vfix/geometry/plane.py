"""Plane σ(θ) = o + θ1 u + θ2 v, optionally bounded to a rectangle in (θ1, θ2)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vfix.geometry import _surface_kernels as kern
from vfix.geometry.surface import Surface, _as_vec3, as_domain, frame_from_axis

__all__ = ["Plane"]


class Plane(Surface):
    """Plane through ``point`` with unit normal e_⊥ = ``normal``/‖normal‖.

    Parametrization: σ(θ) = point + θ1 u + θ2 v with (u, v, e_⊥) right-handed orthonormal, so
    θ are Cartesian coordinates in the plane [m], σ_θ1 × σ_θ2 = e_⊥, H = I and η of (7) equals
    the in-plane displacement. Closest point in closed form: θ* = [uᵀ(y − o), vᵀ(y − o)]
    (clamped to ``bounds``), ξ1 = e_⊥ᵀ(y − o).

    Args:
        point: a point of the plane, (3,) [m].
        normal: normal direction, (3,) (nonzero; normalized).
        bounds: optional rectangle [[θ1_min, θ1_max], [θ2_min, θ2_max]] [m]; None = unbounded.
        u_axis: direction of θ1 (projected into the plane); default: the world axis least
            aligned with the normal.
        orientation: σ_r, an Orientation (k = 2) or 3 ZYX Euler angles [rad].

    Raises:
        InvalidGeometry: NaN/inf or wrong shapes, zero normal, ``u_axis`` parallel to the normal,
            bounds with lo >= hi.
    """

    def __init__(
        self,
        point: Any,
        normal: Any,
        bounds: Any = None,
        u_axis: Any = None,
        *,
        orientation: Any = None,
    ) -> None:
        o = _as_vec3(point, "point")
        u, v, w = frame_from_axis(normal, u_axis, axis_name="normal")
        dom = [[-math.inf, math.inf], [-math.inf, math.inf]] if bounds is None else bounds
        super().__init__(as_domain(dom, "bounds"), (False, False), orientation)
        self.origin = o
        self.u, self.v, self.normal = u, v, w
        self._set_kernel(
            kern.PLANE, kern.pack_params(kern.PLANE_PARAMS, origin=o, u=u, v=v, normal=w)
        )

    def _global_search(self, y: np.ndarray):  # closed form
        return self._local(y, np.zeros(2))[1]

    def __repr__(self) -> str:
        return (
            f"Plane(point={self.origin.tolist()}, normal={self.normal.tolist()}, "
            f"bounds={self.domain.tolist()})"
        )
