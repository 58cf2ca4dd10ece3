"""Graph surface z = f(x, y) with user-supplied derivative functions."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from vfix.errors import InvalidGeometry
from vfix.geometry import _surface_kernels as kern
from vfix.geometry.surface import (
    Surface,
    SurfaceJet,
    SurfaceProjection,
    _as_vec3,
    as_domain,
    as_theta,
)

__all__ = ["GraphSurface"]

ScalarFn = Callable[[float, float], Any]
_new_tuple = tuple.__new__


class GraphSurface(Surface):
    """Graph surface σ(θ) = origin + [θ1, θ2, f(θ1, θ2)] (θ in [m]).

    Always regular (σ_θ1 × σ_θ2 = [−f_x, −f_y, 1]); e_⊥ points to +z (above the graph).

    The user supplies f and its partial derivatives up to third order, each called with two
    floats (x, y) = (θ1, θ2):

    * ``f(x, y) -> float``
    * ``df(x, y) -> (f_x, f_y)``
    * ``d2f(x, y) -> ((f_xx, f_xy), (f_yx, f_yy))``
    * ``d3f(x, y) -> (2, 2, 2)`` nested, ``d3f[i][j][k] = ∂³f/∂θi∂θj∂θk``

    Returning plain floats/tuples is fastest (the warm projection calls f, df, d2f a few times
    per sample). Python callables run the generic Newton of :class:`Surface` as Python (~20 µs
    per warm projection); :meth:`polynomial` is compiled (~4 µs). Values are checked at
    construction on a grid over the (finite part of the) domain, and at every
    :meth:`derivatives` call: a function returning NaN/inf or a wrong shape raises
    :class:`InvalidGeometry`.

    Cold start: with θv = [y_x, y_y] − origin_xy (the vertical foot) and d_v = ‖y − σ(θv)‖,
    every closer point has |θ − θv| ≤ d_v, so the global minimizer lies in the square
    θv ± d_v (∩ domain); it is sampled on a grid and Newton runs from the best samples.

    Args:
        f, df, d2f, d3f: see above.
        origin: (3,) offset [m], default 0.
        domain: (2, 2) box in θ [m], ±inf allowed (default unbounded).
        orientation: σ_r, an Orientation (k = 2) or 3 ZYX Euler angles [rad].
    """

    _cold_grid = 17

    def __init__(
        self,
        f: ScalarFn,
        df: ScalarFn,
        d2f: ScalarFn,
        d3f: ScalarFn,
        *,
        origin: Any = (0.0, 0.0, 0.0),
        domain: Any = None,
        orientation: Any = None,
    ) -> None:
        for name, fn in (("f", f), ("df", df), ("d2f", d2f), ("d3f", d3f)):
            if not callable(fn):
                raise InvalidGeometry(f"{name} must be callable, got {fn!r}", name=name, value=fn)
        dom = [[-math.inf, math.inf], [-math.inf, math.inf]] if domain is None else domain
        super().__init__(as_domain(dom), (False, False), orientation)
        self._f, self._df, self._d2f, self._d3f = f, df, d2f, d3f
        self.origin = _as_vec3(origin, "origin")
        self._o = tuple(float(c) for c in self.origin)
        self._unbounded = not np.any(np.isfinite(self.domain))
        self.check_regular(self._regularity_grid(7))

    @classmethod
    def polynomial(
        cls,
        coefficients: Any,
        *,
        origin: Any = (0.0, 0.0, 0.0),
        domain: Any = None,
        orientation: Any = None,
    ) -> GraphSurface:
        """Polynomial graph f(x, y) = Σ_ij c_ij x^i y^j, evaluated in a numba kernel (fast path).

        Args:
            coefficients: c, (nx, ny) with c[i, j] the coefficient of x^i y^j [m^(1-i-j)];
                nx, ny <= 32.
            origin, domain, orientation: as for the constructor.

        Raises:
            InvalidGeometry: wrong shape, too high a degree, NaN/inf coefficients.
        """
        try:
            c = np.array(coefficients, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InvalidGeometry(
                f"coefficients must be numeric (nx, ny), got {coefficients!r}",
                name="coefficients",
                value=coefficients,
            ) from exc
        if c.ndim != 2 or not (1 <= c.shape[0] <= 32 and 1 <= c.shape[1] <= 32):
            raise InvalidGeometry(
                f"coefficients must have shape (nx, ny) with 1 <= nx, ny <= 32, got {c.shape}",
                name="coefficients",
                value=coefficients,
            )
        if not np.all(np.isfinite(c)):
            raise InvalidGeometry(
                "coefficients must be finite", name="coefficients", value=coefficients
            )
        self = cls.__new__(cls)
        dom = [[-math.inf, math.inf], [-math.inf, math.inf]] if domain is None else domain
        Surface.__init__(self, as_domain(dom), (False, False), orientation)
        self.origin = _as_vec3(origin, "origin")
        self._o = tuple(float(v) for v in self.origin)
        self._unbounded = not np.any(np.isfinite(self.domain))
        self.coefficients = c
        head = kern.pack_params(
            kern.POLY_GRAPH_PARAMS, origin=self.origin, nx=c.shape[0], ny=c.shape[1]
        )
        self._set_kernel(kern.POLY_GRAPH, np.concatenate([head, c.ravel()]))
        return self

    @classmethod
    def paper_paraboloid(cls, polynomial: bool = False) -> GraphSurface:
        """The paper's surface (36): z = 12.5(θ1² + θ2²), origin [0.83, 0, 0.6] m,
        σ_r = [0, π/4, π − 0.1] rad (same geometry as :meth:`Paraboloid.paper`).

        With ``polynomial=True`` it is built by :meth:`polynomial` (numba kernel), otherwise
        from Python callables (the general user-function path)."""
        a = 12.5
        sigma_r = (0.0, math.pi / 4.0, math.pi - 0.1)
        if polynomial:
            c = np.zeros((3, 3))
            c[2, 0] = c[0, 2] = a
            return cls.polynomial(c, origin=(0.83, 0.0, 0.6), orientation=sigma_r)

        def f(x: float, y: float) -> float:
            return a * (x * x + y * y)

        def df(x: float, y: float) -> tuple[float, float]:
            return 2.0 * a * x, 2.0 * a * y

        def d2f(x: float, y: float) -> tuple[tuple[float, float], tuple[float, float]]:
            return (2.0 * a, 0.0), (0.0, 2.0 * a)

        def d3f(x: float, y: float) -> np.ndarray:
            return np.zeros((2, 2, 2))

        return cls(f, df, d2f, d3f, origin=(0.83, 0.0, 0.6), orientation=sigma_r)

    def derivatives(self, theta: Any) -> SurfaceJet:
        """σ and derivatives up to third order at θ (2,); see :class:`SurfaceJet`.

        Raises:
            InvalidGeometry: a user function returned a wrong shape or a non-finite value.
        """
        if self._kind >= 0:
            return super().derivatives(theta)
        th = as_theta(theta, "theta")
        x, y = float(th[0]), float(th[1])
        z = self._checked("f", self._f(x, y), (), th)
        g = self._checked("df", self._df(x, y), (2,), th)
        h = self._checked("d2f", self._d2f(x, y), (2, 2), th)
        t = self._checked("d3f", self._d3f(x, y), (2, 2, 2), th)
        p = self.origin + np.array([x, y, float(z)])
        d1 = np.array([[1.0, 0.0, g[0]], [0.0, 1.0, g[1]]])
        d2 = np.zeros((2, 2, 3))
        d2[:, :, 2] = h
        d3 = np.zeros((2, 2, 2, 3))
        d3[:, :, :, 2] = t
        return SurfaceJet(p, d1, d2, d3)

    def _jet_packed(self, theta: np.ndarray) -> np.ndarray:
        """Packed (15, 3) order-3 jet (see :meth:`Surface.jet_array`), validated once."""
        if self._kind >= 0:
            return self.jet_array(theta)
        t1, t2 = float(theta[0]), float(theta[1])
        g = self._df(t1, t2)
        h = self._d2f(t1, t2)
        t3 = np.asarray(self._d3f(t1, t2), dtype=np.float64)
        jet = np.zeros((15, 3))
        ox, oy, oz = self._o
        jet[0] = (ox + t1, oy + t2, oz + self._f(t1, t2))
        jet[1] = (1.0, 0.0, g[0])
        jet[2] = (0.0, 1.0, g[1])
        jet[3:7, 2] = (h[0][0], h[0][1], h[1][0], h[1][1])
        if t3.size != 8:
            raise InvalidGeometry(
                f"GraphSurface d3f must return shape (2, 2, 2), got {t3.shape}",
                name="d3f",
                value=t3,
            )
        jet[7:15, 2] = t3.ravel()
        if not np.isfinite(jet).all():
            self.derivatives(theta)  # raises InvalidGeometry naming the function
        return jet

    @staticmethod
    def _checked(name: str, value: Any, shape: tuple[int, ...], th: np.ndarray) -> np.ndarray:
        try:
            a = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InvalidGeometry(
                f"GraphSurface {name} must return numbers, got {value!r} at theta = {th.tolist()}",
                name=name,
                value=value,
            ) from exc
        if a.shape != shape:
            raise InvalidGeometry(
                f"GraphSurface {name} must return shape {shape}, got {a.shape} at theta = "
                f"{th.tolist()}",
                name=name,
                value=value,
            )
        if not np.all(np.isfinite(a)):
            raise InvalidGeometry(
                f"GraphSurface {name} is not finite at theta = {th.tolist()}: {a.tolist()}",
                name=name,
                value=value,
            )
        return a

    def _eval2(self, t1: float, t2: float) -> tuple[float, ...]:
        z = self._f(t1, t2)
        g = self._df(t1, t2)
        h = self._d2f(t1, t2)
        h0 = h[0]
        ox, oy, oz = self._o
        return (
            ox + t1, oy + t2, oz + z, 1.0, 0.0, g[0], 0.0, 1.0, g[1],
            0.0, 0.0, h0[0], 0.0, 0.0, h0[1], 0.0, 0.0, h[1][1],
        )  # fmt: skip

    def point_at(self, theta: Any) -> np.ndarray:
        """σ(θ), (3,) [m]."""
        if self._kind >= 0:
            return super().point_at(theta)
        th = as_theta(theta, "theta")
        x, y = float(th[0]), float(th[1])
        return self.origin + np.array([x, y, float(self._f(x, y))])

    def points(self, thetas: Any) -> np.ndarray:
        """σ at many parameters (m, 2) -> (m, 3); f is called on the arrays if it vectorizes."""
        if self._kind >= 0:
            return super().points(thetas)
        th = np.asarray(thetas, dtype=np.float64).reshape(-1, 2)
        z = None
        try:
            z = np.asarray(self._f(th[:, 0], th[:, 1]), dtype=np.float64)
        except Exception:  # f need not accept arrays
            z = None
        if z is None or z.shape != (th.shape[0],):
            z = np.array([float(self._f(float(a), float(b))) for a, b in th])
        return self.origin + np.column_stack([th, z])

    def _global_search(self, y: np.ndarray) -> SurfaceProjection | None:
        lo, hi = self.domain[:, 0], self.domain[:, 1]
        tu = y[:2] - self.origin[:2]
        tv = np.clip(tu, lo, hi)
        dv = float(np.linalg.norm(y - self.point_at(tv)))
        if dv == 0.0:
            return self._best_of(y, tv)
        blo = np.maximum(tu - dv, lo)
        bhi = np.minimum(tu + dv, hi)
        n = self._cold_grid
        a = np.linspace(blo[0], bhi[0], n)
        b = np.linspace(blo[1], bhi[1], n)
        A, B = np.meshgrid(a, b, indexing="ij")
        th = np.column_stack([A.ravel(), B.ravel()])
        pts = self.points(th)
        d2 = np.sum((pts - y) ** 2, axis=1)
        d2[~np.isfinite(d2)] = np.inf
        order = np.argsort(d2)[: self._n_seeds]
        return self._best_of(y, np.vstack([tv, th[order]]))

    def __repr__(self) -> str:
        return f"GraphSurface(origin={self.origin.tolist()}, domain={self.domain.tolist()})"
