"""Paraboloid of revolution in graph-style parametrization (regular at the apex)."""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np

from vfix.errors import InvalidGeometry
from vfix.geometry import _surface_kernels as kern
from vfix.geometry.surface import (
    Surface,
    SurfaceProjection,
    _as_vec3,
    as_domain,
    as_radius,
    frame_from_axis,
)

__all__ = ["Paraboloid"]

PAPER_ORIENTATION = (0.0, math.pi / 4.0, math.pi - 0.1)
"""σ_r of the paper's experiment (36) [rad]."""


class Paraboloid(Surface):
    """Paraboloid of revolution with apex ``apex``, opening along ``axis``.

    Parametrization (graph style, regular everywhere including the apex):

        σ(θ) = apex + θ1 u + θ2 v + a (θ1² + θ2²) w,

    with w = axis/‖axis‖ and (u, v, w) right-handed orthonormal, θ in [m], ``a`` in [1/m].
    The paper's surface (36), σ_t = [θ1 + 0.83, θ2, 12.5(θ1² + θ2²) + 0.6] m, is
    :meth:`paper`. With ``normal="concave"`` (default, as in (36)) e_⊥ = σ_θ1 × σ_θ2/‖·‖ points
    into the bowl (e_⊥ = w at the apex); ``normal="convex"`` swaps the roles of u and v so that
    e_⊥ points away from the bowl (σ = apex + θ1 v + θ2 u + …).

    The centre of curvature of the apex is at apex + w/(2a): points on the axis beyond it have a
    whole circle of closest points (β2 = 0, reported infeasible). Cold start: the closest point
    lies in the meridian plane of y; its radius ρ solves the cubic
    2a²ρ³ + (1 − 2aZ)ρ − R = 0 (R, Z: distance from the axis and height of y over the apex),
    which gives the global minimum directly.

    Args:
        apex: (3,) [m]. axis: opening direction (3,), nonzero. a: curvature coefficient > 0
            [1/m]. domain: optional (2, 2) box in (θ1, θ2) [m]; None = unbounded.
        u_axis: direction of θ1 (projected normal to the axis).
        normal: "concave" or "convex" (side e_⊥ points to).
        orientation: σ_r, an Orientation (k = 2) or 3 ZYX Euler angles [rad].

    Raises:
        InvalidGeometry: a <= 0 or not finite, zero axis, bad domain, wrong shapes.
    """

    def __init__(
        self,
        apex: Any,
        axis: Any,
        a: float,
        domain: Any = None,
        u_axis: Any = None,
        *,
        normal: Literal["concave", "convex"] = "concave",
        orientation: Any = None,
    ) -> None:
        ap = _as_vec3(apex, "apex")
        aa = as_radius(a, "a")
        u, v, w = frame_from_axis(axis, u_axis)
        if normal == "convex":
            u, v = v, u
        elif normal != "concave":
            raise InvalidGeometry(
                f"normal must be 'concave' or 'convex', got {normal!r}", name="normal", value=normal
            )
        dom = [[-math.inf, math.inf], [-math.inf, math.inf]] if domain is None else domain
        super().__init__(as_domain(dom), (False, False), orientation)
        self.apex, self.a, self.axis = ap, aa, w
        self.u, self.v = u, v
        self.normal_side = normal
        self._set_kernel(
            kern.PARABOLOID,
            kern.pack_params(kern.PARABOLOID_PARAMS, apex=ap, a=aa, u=u, v=v, axis=w),
        )

    @classmethod
    def paper(cls) -> Paraboloid:
        """The surface of the paper's experiment (36): apex [0.83, 0, 0.6] m, axis +z,
        a = 12.5 1/m, θ1 along x, σ_r = [0, π/4, π − 0.1] rad; θ equals the paper's θ."""
        return cls(
            [0.83, 0.0, 0.6], [0.0, 0.0, 1.0], 12.5, u_axis=[1.0, 0.0, 0.0],
            orientation=PAPER_ORIENTATION,
        )  # fmt: skip

    @classmethod
    def dome(
        cls,
        base_center: Any,
        up: Any,
        height: float,
        radius: float,
        u_axis: Any = None,
        *,
        normal: Literal["concave", "convex"] = "convex",
        orientation: Any = None,
    ) -> Paraboloid:
        """A dome of ``height`` h and base ``radius`` r standing on the plane through
        ``base_center`` normal to ``up``: apex = base_center + h·up, opening along −up,
        a = h/r², domain [−r, r]² (the square around the base circle). By default e_⊥ points
        out of the dome (``normal="convex"``)."""
        h = as_radius(height, "height")
        r = as_radius(radius, "radius")
        _, _, w = frame_from_axis(up, None, axis_name="up")
        apex = _as_vec3(base_center, "base_center") + h * w
        return cls(
            apex, -w, h / (r * r), [[-r, r], [-r, r]], u_axis, normal=normal,
            orientation=orientation,
        )  # fmt: skip

    def _global_search(self, y: np.ndarray) -> SurfaceProjection | None:
        d = y - self.apex
        X, Y, Z = float(d @ self.u), float(d @ self.v), float(d @ self.axis)
        R = math.hypot(X, Y)
        a = self.a
        roots = np.roots([2.0 * a * a, 0.0, 1.0 - 2.0 * a * Z, -R])
        real = roots.real[np.abs(roots.imag) <= 1e-9 * np.maximum(1.0, np.abs(roots))]
        g = (real - R) ** 2 + (a * real**2 - Z) ** 2
        rho = float(real[int(np.argmin(g))])
        cu, cv = (X / R, Y / R) if R > 0.0 else (1.0, 0.0)
        seed = np.array([rho * cu, rho * cv])
        inside = bool(np.all(seed >= self.domain[:, 0]) and np.all(seed <= self.domain[:, 1]))
        if inside:
            best = self._best_of(y, seed)
            if best is not None:
                return best
        seeds = np.vstack(
            [np.clip(seed, self.domain[:, 0], self.domain[:, 1]), self._grid_seeds(y)]
        )
        return self._best_of(y, seeds)

    def _search_box(self) -> np.ndarray:
        return self._finite_box()

    def __repr__(self) -> str:
        return (
            f"Paraboloid(apex={self.apex.tolist()}, axis={self.axis.tolist()}, a={self.a}, "
            f"domain={self.domain.tolist()})"
        )
