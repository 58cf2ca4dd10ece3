"""Graph surface z = f(x, y) with user-supplied derivative functions."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from vfix.errors import InvalidGeometry
from vfix.geometry import _surface_kernels as kern
from vfix.geometry.surface import (
    EPS_PD,
    MAX_ITER,
    QUAD_TOL,
    STEP_TOL,
    Surface,
    SurfaceJet,
    SurfaceProjection,
    _as_vec3,
    _clamp,
    _direction,
    _safeguarded_step,
    as_domain,
    as_theta,
    escape_saddle,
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
    per sample). Values are checked at construction on a grid over the (finite part of the)
    domain, and at every :meth:`derivatives` call: a function returning NaN/inf or a wrong
    shape raises :class:`InvalidGeometry`.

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
        self._set_kernel(kern.POLY_GRAPH, np.concatenate([self.origin, c.shape, c.ravel()]))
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

    def _local_py(
        self, y: np.ndarray, th: np.ndarray, box: tuple[float, float, float, float]
    ) -> tuple[int, SurfaceProjection | None]:
        """Newton for (4) specialized to graphs: σ_1 = [1, 0, f_x], σ_2 = [0, 1, f_y],
        σ_ij = [0, 0, f_ij]; same safeguards as :func:`vfix.geometry.surface.newton_py`."""
        ox, oy, oz = self._o
        Y0, Y1, Y2 = y.tolist()
        Y0 -= ox
        Y1 -= oy
        Y2 -= oz
        t1, t2 = th.tolist()
        if not (math.isfinite(Y0 + Y1 + Y2) and math.isfinite(t1 + t2)):
            return kern.NONFINITE, None
        lo1, hi1, lo2, hi2 = box
        free = self._unbounded and box == self._box
        if not free:
            t1 = _clamp(t1, lo1, hi1, False)
            t2 = _clamp(t2, lo2, hi2, False)
        f, df, d2f = self._f, self._df, self._d2f
        z = f(t1, t2)
        g = df(t1, t2)
        h = d2f(t1, t2)
        fx, fy = g[0], g[1]
        h0 = h[0]
        fxx, fxy, fyy = h0[0], h0[1], h[1][1]
        r0, r1, r2 = Y0 - t1, Y1 - t2, Y2 - z
        F = 0.5 * (r0 * r0 + r1 * r1 + r2 * r2)
        if not math.isfinite(F + fx + fy + fxx + fxy + fyy):
            return kern.NONFINITE, None
        code = kern.NOT_CONVERGED
        for _ in range(MAX_ITER):
            g1 = -(r0 + fx * r2)
            g2 = -(r1 + fy * r2)
            G11 = 1.0 + fx * fx
            G12 = fx * fy
            G22 = 1.0 + fy * fy
            H11 = G11 - fxx * r2
            H12 = G12 - fxy * r2
            H22 = G22 - fyy * r2
            if free:
                detH = H11 * H22 - H12 * H12
                detG = G11 * G22 - G12 * G12
                if H11 > EPS_PD * G11 and detH > EPS_PD * detG:
                    d1 = -(H22 * g1 - H12 * g2) / detH
                    d2 = -(H11 * g2 - H12 * g1) / detH
                    is_newton = True
                else:
                    d1 = -(G22 * g1 - G12 * g2) / detG
                    d2 = -(G11 * g2 - G12 * g1) / detG
                    is_newton = False
            else:
                d1, d2, is_newton = _direction(
                    g1, g2, G11, G12, G22, H11, H12, H22, t1, t2, lo1, hi1, lo2, hi2,
                    False, False,
                )  # fmt: skip
            # unbounded domain (free): the clamps inside are the identity
            D1, D2, slope, step, is_newton = _safeguarded_step(
                g1, g2, G11, G12, G22, t1, t2, d1, d2, is_newton, lo1, hi1, lo2, hi2, False, False
            )
            if step <= STEP_TOL:
                moved = None
                if not is_newton:  # H not positive definite: saddle or maximum?
                    moved = escape_saddle(
                        self._eval2, y[0], y[1], y[2], t1, t2, F,
                        (G11, G12, G22, H11, H12, H22), box, (False, False),
                    )  # fmt: skip
                if moved is None:
                    code = kern.OK
                    break
                t1, t2, e, F = moved
                z = e[2] - oz
                r0, r1, r2 = Y0 - t1, Y1 - t2, Y2 - z
                fx, fy, fxx, fxy, fyy = e[5], e[8], e[11], e[14], e[17]
                continue
            alpha = 1.0
            slack = 4.0 * 2.3e-16 * math.sqrt(2.0 * F) * (abs(Y0) + abs(Y1) + abs(Y2) + 1.0)
            quad = is_newton and step <= QUAD_TOL
            for _ls in range(60):
                n1 = t1 + alpha * D1
                n2 = t2 + alpha * D2
                zn = f(n1, n2)
                q0, q1, q2 = Y0 - n1, Y1 - n2, Y2 - zn
                Fn = 0.5 * (q0 * q0 + q1 * q1 + q2 * q2)
                if quad or (math.isfinite(Fn) and Fn <= F + 1e-4 * alpha * slope + slack):
                    break
                alpha *= 0.5
            else:
                code = kern.OK if step < 1e-7 else kern.NOT_CONVERGED
                break
            t1, t2, z, F = n1, n2, zn, Fn
            r0, r1, r2 = q0, q1, q2
            g = df(t1, t2)
            h = d2f(t1, t2)
            fx, fy = g[0], g[1]
            h0 = h[0]
            fxx, fxy, fyy = h0[0], h0[1], h[1][1]
        cn = math.sqrt(1.0 + fx * fx + fy * fy)
        nx, ny, nz = -fx / cn, -fy / cn, 1.0 / cn
        H11 = 1.0 + fx * fx - fxx * r2
        H12 = fx * fy - fxy * r2
        H22 = 1.0 + fy * fy - fyy * r2
        detH = H11 * H22 - H12 * H12
        dist = nx * r0 + ny * r1 + nz * r2
        if not math.isfinite(dist + detH):
            return kern.NONFINITE, None
        status = code
        if status == kern.OK:
            b = self._box
            if t1 <= b[0] or t1 >= b[1] or t2 <= b[2] or t2 >= b[3]:
                status = kern.PINNED
            elif not (H11 > EPS_PD * (1.0 + fx * fx) and detH > EPS_PD * cn * cn):
                status = kern.INFEASIBLE
        proj = _new_tuple(
            SurfaceProjection,
            (
                np.array((t1, t2)), np.array((ox + t1, oy + t2, oz + z)), dist,
                np.array((nx, ny, nz)), H11, detH, np.array(((H11, H12), (H12, H22))),
                status == kern.OK,
            ),
        )  # fmt: skip
        return status, proj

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
