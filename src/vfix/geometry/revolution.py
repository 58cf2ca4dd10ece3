"""Surface of revolution from a profile curve r(z)."""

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
    as_theta,
    frame_from_axis,
)

__all__ = ["RevolutionSurface"]

ProfileFn = Callable[[float], Any]


class RevolutionSurface(Surface):
    """Surface swept by the profile r(z) > 0 rotating about an axis.

    Parametrization (θ1 = angle φ [rad], closed, domain [−π, π); θ2 = z [m] along the axis
    from ``axis_point``, domain ``z_range``):

        σ(θ) = c + r(z) (cos φ u + sin φ v) + z w.

    σ_φ × σ_z = r (e_ρ − r'(z) w): e_⊥ points away from the axis. Regular iff r(z) > 0.

    The profile is either

    * a callable ``profile(z) -> (r, r', r'', r''')`` (then ``z_range`` is required), or
    * sampled points, an (N, 2) array of [z_i, r_i] with N >= 4 and increasing z, interpolated
      by :class:`scipy.interpolate.CubicSpline` (not-a-knot). A cubic spline is C²: σ_zzz is
      piecewise constant, so J̇̂q̇ of the dynamic SFC jumps at the sample heights. This variant
      runs in a numba kernel; the callable variant in Python.

    Cold start: the closest point lies in the meridian half-plane of y (φ = atan2 of y's
    components), which reduces (4) to a 1-D search over z (dense samples, then Newton).

    Args:
        profile: callable or (N, 2) samples, see above.
        axis_point: c, (3,) [m]. axis: w, (3,) nonzero.
        z_range: (z_min, z_max) [m]; default (and maximum) for samples: their z range.
        u_axis: direction of φ = 0 (projected normal to the axis).
        orientation: σ_r, an Orientation (k = 2) or 3 ZYX Euler angles [rad].

    Raises:
        InvalidGeometry: bad samples (shape, N < 4, non-increasing z, r <= 0, NaN), missing or
            bad ``z_range``, zero axis, a profile returning NaN or r <= 0 (regularity check).
    """

    _n_meridian = 257

    def __init__(
        self,
        profile: ProfileFn | Any,
        axis_point: Any,
        axis: Any,
        z_range: Any = None,
        u_axis: Any = None,
        *,
        orientation: Any = None,
    ) -> None:
        c = _as_vec3(axis_point, "axis_point")
        u, v, w = frame_from_axis(axis, u_axis)
        self.axis_point, self.u, self.v, self.axis = c, u, v, w
        self._uvwc = tuple(tuple(x.tolist()) for x in (u, v, w, c))
        self._spline = None
        if callable(profile):
            if z_range is None:
                raise InvalidGeometry(
                    "z_range is required with a callable profile", name="z_range", value=None
                )
            zr = self._as_range(z_range)
            self._profile = profile
        else:
            from scipy.interpolate import CubicSpline

            pts = self._as_samples(profile)
            zr = (float(pts[0, 0]), float(pts[-1, 0]))
            if z_range is not None:
                zr = self._as_range(z_range)
                if zr[0] < pts[0, 0] or zr[1] > pts[-1, 0]:
                    raise InvalidGeometry(
                        f"z_range {list(zr)} must lie within the sampled z range "
                        f"[{pts[0, 0]}, {pts[-1, 0]}]",
                        name="z_range",
                        value=z_range,
                    )
            self._spline = CubicSpline(pts[:, 0], pts[:, 1])
            self._profile = None
        self.z_range = zr
        super().__init__([[-math.pi, math.pi], list(zr)], (True, False), orientation)
        if self._spline is not None:
            x = np.asarray(self._spline.x, dtype=np.float64)
            co = np.asarray(self._spline.c, dtype=np.float64)  # (4, m-1), highest power first
            head = kern.pack_params(
                kern.REVOLUTION_PARAMS, axis_point=c, u=u, v=v, axis=w, n_breaks=x.size
            )
            self._set_kernel(kern.REVOLUTION, np.concatenate([head, x, co.ravel()]))
        self._check_profile()

    @staticmethod
    def _as_range(z_range: Any) -> tuple[float, float]:
        try:
            zr = np.asarray(z_range, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InvalidGeometry(
                f"z_range must be numeric, got {z_range!r}", name="z_range", value=z_range
            ) from exc
        if zr.shape != (2,) or not np.all(np.isfinite(zr)) or not zr[0] < zr[1]:
            raise InvalidGeometry(
                f"z_range must be finite (z_min, z_max) with z_min < z_max, got {z_range!r}",
                name="z_range",
                value=z_range,
            )
        return float(zr[0]), float(zr[1])

    @staticmethod
    def _as_samples(profile: Any) -> np.ndarray:
        try:
            pts = np.asarray(profile, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InvalidGeometry(
                f"profile must be callable or (N, 2) samples, got {profile!r}",
                name="profile",
                value=profile,
            ) from exc
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 4:
            raise InvalidGeometry(
                f"profile samples must have shape (N, 2) with N >= 4, got {pts.shape}",
                name="profile",
                value=profile,
            )
        if not np.all(np.isfinite(pts)):
            raise InvalidGeometry("profile samples must be finite", name="profile", value=profile)
        if not np.all(np.diff(pts[:, 0]) > 0.0):
            raise InvalidGeometry(
                f"profile z samples must be strictly increasing, got {pts[:, 0].tolist()}",
                name="profile",
                value=profile,
            )
        if not np.all(pts[:, 1] > 0.0):
            raise InvalidGeometry(
                f"profile radii must be > 0 (regularity), got {pts[:, 1].tolist()}",
                name="profile",
                value=profile,
            )
        return pts

    def _check_profile(self) -> None:
        z = np.linspace(self.z_range[0], self.z_range[1], 65)
        r = self._radii(z)
        bad = ~np.isfinite(r) | ~(r > 0.0)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise InvalidGeometry(
                f"RevolutionSurface is not regular: r(z) = {r[i]} at z = {z[i]} (need r > 0)",
                name="profile",
                value=r[i],
            )
        self.check_regular(self._regularity_grid(9))

    def _radii(self, z: np.ndarray) -> np.ndarray:
        """r(z) for an array of heights (the callable is tried on the whole array first)."""
        z = np.asarray(z, dtype=np.float64)
        if self._spline is not None:
            return np.asarray(self._spline(z), dtype=np.float64)
        r = None
        try:
            r = np.asarray(self._profile(z)[0], dtype=np.float64)
        except Exception:  # the profile need not accept arrays
            r = None
        if r is None or r.shape != z.shape:
            r = np.array([float(np.asarray(self._profile(float(zz)))[0]) for zz in z.ravel()])
        return r.reshape(z.shape)

    def points(self, thetas: Any) -> np.ndarray:
        """σ at many parameters (m, 2) -> (m, 3) [m]."""
        if self._kind >= 0:
            return super().points(thetas)
        th = np.asarray(thetas, dtype=np.float64).reshape(-1, 2)
        r = self._radii(th[:, 1])
        A = np.cos(th[:, :1]) * self.u + np.sin(th[:, :1]) * self.v
        return self.axis_point + r[:, None] * A + th[:, 1:2] * self.axis

    def _prof(self, z: float) -> tuple[float, float, float, float]:
        vals = self._profile(z)
        r, r1, r2, r3 = (float(x) for x in vals)
        return r, r1, r2, r3

    def derivatives(self, theta: Any) -> SurfaceJet:
        """σ and derivatives up to third order at θ = [φ, z]; see :class:`SurfaceJet`."""
        if self._kind >= 0:
            return super().derivatives(theta)
        th = as_theta(theta, "theta")
        phi, z = float(th[0]), float(th[1])
        r, r1, r2, r3 = self._prof(z)
        if not all(math.isfinite(x) for x in (r, r1, r2, r3)):
            raise InvalidGeometry(
                f"RevolutionSurface profile is not finite at z = {z}: {(r, r1, r2, r3)}",
                name="profile",
                value=(r, r1, r2, r3),
            )
        A = math.cos(phi) * self.u + math.sin(phi) * self.v
        B = -math.sin(phi) * self.u + math.cos(phi) * self.v
        w = self.axis
        p = self.axis_point + r * A + z * w
        d1 = np.array([r * B, r1 * A + w])
        d2 = np.empty((2, 2, 3))
        d2[0, 0] = -r * A
        d2[0, 1] = d2[1, 0] = r1 * B
        d2[1, 1] = r2 * A
        d3 = np.empty((2, 2, 2, 3))
        d3[0, 0, 0] = -r * B
        d3[0, 0, 1] = d3[0, 1, 0] = d3[1, 0, 0] = -r1 * A
        d3[0, 1, 1] = d3[1, 0, 1] = d3[1, 1, 0] = r2 * B
        d3[1, 1, 1] = r3 * A
        return SurfaceJet(p, d1, d2, d3)

    def _eval2(self, t1: float, t2: float) -> tuple[float, ...]:
        r, r1, r2, _ = self._prof(t2)
        cp, sp = math.cos(t1), math.sin(t1)
        u, v, w, c = self._uvwc
        out = []
        for q in range(3):
            A = cp * u[q] + sp * v[q]
            B = -sp * u[q] + cp * v[q]
            out.append((c[q] + r * A + t2 * w[q], r * B, r1 * A + w[q], -r * A, r1 * B, r2 * A))
        return tuple(out[q][k] for k in range(6) for q in range(3))

    def _global_search(self, y: np.ndarray) -> SurfaceProjection | None:
        d = y - self.axis_point
        X, Y, Z = float(d @ self.u), float(d @ self.v), float(d @ self.axis)
        R = math.hypot(X, Y)
        phi = math.atan2(Y, X) if R > 0.0 else 0.0
        z0, z1 = self.z_range
        z = np.linspace(z0, z1, self._n_meridian)
        if self._spline is not None:
            x = self._spline.x
            z = np.union1d(z, x[(x >= z0) & (x <= z1)])
        h = (self._radii(z) - R) ** 2 + (z - Z) ** 2
        # local minima of the sampled meridian distance (and the ends), best first
        idx = [i for i in range(z.size) if (i == 0 or h[i] <= h[i - 1]) and (
            i == z.size - 1 or h[i] <= h[i + 1])]  # fmt: skip
        idx = sorted(idx, key=lambda i: h[i])[: self._n_seeds]
        seeds = np.array([[phi, z[i]] for i in idx])
        return self._best_of(y, seeds)

    def __repr__(self) -> str:
        kind = "spline" if self._spline is not None else "callable"
        return (
            f"RevolutionSurface({kind} profile, axis_point={self.axis_point.tolist()}, "
            f"axis={self.axis.tolist()}, z_range={list(self.z_range)})"
        )
