"""Tensor-product cubic B-spline surface with clamped uniform knots on θ ∈ [0, 1]²."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vfix.errors import InvalidGeometry
from vfix.geometry import _surface_kernels as kern
from vfix.geometry.surface import Surface, SurfaceProjection

__all__ = ["BSplineSurface"]


def clamped_uniform_knots(n: int) -> np.ndarray:
    """Knot vector (n + 4,) of a clamped cubic B-spline with n control points on [0, 1]."""
    inner = np.linspace(0.0, 1.0, n - 2)
    return np.concatenate([[0.0] * 3, inner, [1.0] * 3])


class BSplineSurface(Surface):
    """σ(θ) = Σ_i Σ_j N_i(θ1) M_j(θ2) P_ij, cubic in both directions, θ ∈ [0, 1]².

    Knots are clamped and uniform (the surface interpolates the four corner control points and
    is C² inside, with derivatives up to third order computed exactly by Piegl–Tiller's
    basis-derivative algorithm in a numba kernel). The third derivatives are piecewise
    polynomial (constant in the cubic direction) and jump across knot lines. e_⊥ =
    σ_θ1 × σ_θ2/‖·‖ follows the orientation of the control net (swap the index order of
    ``control_points`` to flip it). Outside [0, 1]² the end polynomial pieces are extrapolated.

    Cold start: KD-tree seeds on 6 × 6 samples per knot patch, then every patch whose bounding
    box (of its 4 × 4 control points: convex-hull property) is closer than the best distance
    found so far gets a Newton search restricted to that patch, and the best candidate is
    polished on the whole domain. This is a global search over all patches that can contain a
    closer point.

    Args:
        control_points: (nu, nv, 3) [m], nu, nv >= 4.
        orientation: σ_r, an Orientation (k = 2) or 3 ZYX Euler angles [rad].

    Raises:
        InvalidGeometry: wrong shape, grid smaller than 4 × 4, NaN/inf, or a non-regular
            surface (σ_θ1 × σ_θ2 = 0 at a sample, e.g. collinear control points).
    """

    _samples_per_patch = 6

    def __init__(self, control_points: Any, *, orientation: Any = None) -> None:
        try:
            P = np.array(control_points, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InvalidGeometry(
                f"control_points must be numeric (nu, nv, 3), got {control_points!r}",
                name="control_points",
                value=control_points,
            ) from exc
        if P.ndim != 3 or P.shape[2] != 3:
            raise InvalidGeometry(
                f"control_points must have shape (nu, nv, 3), got {P.shape}",
                name="control_points",
                value=control_points,
            )
        if P.shape[0] < 4 or P.shape[1] < 4:
            raise InvalidGeometry(
                f"a cubic B-spline surface needs at least 4 x 4 control points, got "
                f"{P.shape[0]} x {P.shape[1]}",
                name="control_points",
                value=control_points,
            )
        if not np.all(np.isfinite(P)):
            raise InvalidGeometry(
                "control_points must be finite", name="control_points", value=control_points
            )
        super().__init__([[0.0, 1.0], [0.0, 1.0]], (False, False), orientation)
        nu, nv = P.shape[:2]
        self.control_points = P
        self.control_points.setflags(write=False)
        self.knots_u = clamped_uniform_knots(nu)
        self.knots_v = clamped_uniform_knots(nv)
        self._set_kernel(
            kern.BSPLINE, np.concatenate([[nu, nv], self.knots_u, self.knots_v, P.ravel()])
        )
        self._patch_data: tuple[np.ndarray, ...] | None = None
        self.check_regular(self._patch_samples(5)[0].reshape(-1, 2))

    @property
    def n_patches(self) -> tuple[int, int]:
        """Number of knot spans (polynomial patches) per direction."""
        return self.control_points.shape[0] - 3, self.control_points.shape[1] - 3

    def _patch_samples(self, m: int) -> tuple[np.ndarray, np.ndarray]:
        """θ samples (npatch, m², 2) on every patch and the patch boxes in θ (npatch, 4)."""
        pu, pv = self.n_patches
        ku, kv = self.knots_u[3 : 3 + pu + 1], self.knots_v[3 : 3 + pv + 1]
        s = np.linspace(0.0, 1.0, m)
        th = np.empty((pu * pv, m * m, 2))
        boxes = np.empty((pu * pv, 4))
        for i in range(pu):
            a = ku[i] + s * (ku[i + 1] - ku[i])
            for j in range(pv):
                b = kv[j] + s * (kv[j + 1] - kv[j])
                A, B = np.meshgrid(a, b, indexing="ij")
                th[i * pv + j, :, 0] = A.ravel()
                th[i * pv + j, :, 1] = B.ravel()
                boxes[i * pv + j] = (ku[i], ku[i + 1], kv[j], kv[j + 1])
        return th, boxes

    def _sample_thetas(self) -> np.ndarray:
        return self._patches()[0].reshape(-1, 2)

    def _patches(self) -> tuple[np.ndarray, ...]:
        if self._patch_data is None:
            m = self._samples_per_patch
            th, boxes = self._patch_samples(m)
            pts = self.points(th.reshape(-1, 2)).reshape(th.shape[0], m * m, 3)
            P = self.control_points
            pu, pv = self.n_patches
            lo = np.empty((pu * pv, 3))
            hi = np.empty((pu * pv, 3))
            for i in range(pu):
                for j in range(pv):
                    cp = P[i : i + 4, j : j + 4].reshape(-1, 3)
                    lo[i * pv + j] = cp.min(axis=0)
                    hi[i * pv + j] = cp.max(axis=0)
            self._patch_data = (th, boxes, pts, lo, hi)
        return self._patch_data

    def _global_search(self, y: np.ndarray) -> SurfaceProjection | None:
        th, boxes, pts, lo, hi = self._patches()
        best = self._best_of(y, self._grid_seeds(y))
        bd = math.inf if best is None else float(np.linalg.norm(y - best.point))
        # lower bound of the distance from y to every patch (convex-hull bounding boxes)
        gap = np.maximum(np.maximum(lo - y, y - hi), 0.0)
        lb = np.sqrt(np.sum(gap * gap, axis=1))
        for p in np.argsort(lb):
            if lb[p] >= bd - 1e-12:
                break
            d2 = np.sum((pts[p] - y) ** 2, axis=1)
            seed = th[p, int(np.argmin(d2))]
            cand = self._best_of(y, seed, tuple(float(b) for b in boxes[p]), best)
            if cand is not None and cand is not best:
                best = cand
                bd = float(np.linalg.norm(y - best.point))
        if best is None:
            return None
        polished = self._best_of(y, best.theta)
        return polished if polished is not None else best

    def __repr__(self) -> str:
        nu, nv = self.control_points.shape[:2]
        return f"BSplineSurface({nu} x {nv} control points)"
