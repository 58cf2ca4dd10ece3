"""Tensor-product cubic B-spline surface with clamped uniform knots on θ ∈ [0, 1]²."""

from __future__ import annotations

from typing import Any

import numpy as np

from vfix.errors import InvalidGeometry
from vfix.geometry import _surface_kernels as kern
from vfix.geometry.surface import Surface, SurfaceProjection, as_domain, projection_from_res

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

    Cold start (compiled, ``_surface_kernels.patch_search``): Newton from the nearest of
    6 × 6 precomputed samples per knot patch, then every patch whose bounding box (of its 4 × 4
    control points: convex-hull property; oriented along the patch's tangents and normal) is
    closer than the best distance found so far gets a
    Newton search restricted to that patch (nearest patch first), and the best candidate is
    polished on the whole domain. This is a global search over all patches that can contain a
    closer point.

    A trimmed surface (``domain`` a sub-box of [0, 1]², e.g. where fitted data support it,
    :func:`vfix.geometry.fit_surface`) keeps its polynomial pieces; projections stay inside
    the domain and are flagged infeasible (pinned) on its edges.

    Args:
        control_points: (nu, nv, 3) [m], nu, nv >= 4.
        domain: optional parameter box (2, 2) inside [0, 1]² (default the whole square).
        orientation: σ_r, an Orientation (k = 2) or 3 ZYX Euler angles [rad].

    Raises:
        InvalidGeometry: wrong shape, grid smaller than 4 × 4, NaN/inf, a domain outside
            [0, 1]², or a non-regular surface (σ_θ1 × σ_θ2 = 0 at a sample, e.g. collinear
            control points).
    """

    _samples_per_patch = 6

    def __init__(self, control_points: Any, *, domain: Any = None, orientation: Any = None) -> None:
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
        dom = as_domain([[0.0, 1.0], [0.0, 1.0]] if domain is None else domain)
        if np.any(dom[:, 0] < 0.0) or np.any(dom[:, 1] > 1.0):
            raise InvalidGeometry(
                f"domain must lie inside [0, 1]², got {dom.tolist()}", name="domain", value=domain
            )
        super().__init__(dom, (False, False), orientation)
        nu, nv = P.shape[:2]
        self.control_points = P
        self.control_points.setflags(write=False)
        self.knots_u = clamped_uniform_knots(nu)
        self.knots_v = clamped_uniform_knots(nv)
        head = kern.pack_params(kern.BSPLINE_PARAMS, nu=nu, nv=nv)
        self._set_kernel(
            kern.BSPLINE, np.concatenate([head, self.knots_u, self.knots_v, P.ravel()])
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
        """Per patch inside the domain: samples θ (np, m², 2), points (np, m², 3), the patch's
        θ box clipped to the domain (np, 4), oriented bounding boxes of the control points:
        axes (np, 3, 3) (rows: tangent, binormal, normal at the patch centre) and the extents
        lo, hi (np, 3) along them."""
        if self._patch_data is None:
            m = self._samples_per_patch
            pu, pv = self.n_patches
            ku, kv = self.knots_u[3 : 3 + pu + 1], self.knots_v[3 : 3 + pv + 1]
            d = self.domain
            s = np.linspace(0.0, 1.0, m)
            P = self.control_points
            th, boxes, axes, lo, hi = [], [], [], [], []
            for i in range(pu):
                a0, a1 = max(ku[i], d[0, 0]), min(ku[i + 1], d[0, 1])
                if a1 <= a0:
                    continue
                for j in range(pv):
                    b0, b1 = max(kv[j], d[1, 0]), min(kv[j + 1], d[1, 1])
                    if b1 <= b0:
                        continue
                    A, B = np.meshgrid(a0 + s * (a1 - a0), b0 + s * (b1 - b0), indexing="ij")
                    th.append(np.column_stack([A.ravel(), B.ravel()]))
                    boxes.append((a0, a1, b0, b1))
                    cp = P[i : i + 4, j : j + 4].reshape(-1, 3)
                    R = self._patch_axes(0.5 * (ku[i] + ku[i + 1]), 0.5 * (kv[j] + kv[j + 1]))
                    local = cp @ R.T
                    axes.append(R)
                    lo.append(local.min(axis=0))
                    hi.append(local.max(axis=0))
            tha = np.ascontiguousarray(np.array(th))
            pts = self.points(tha.reshape(-1, 2)).reshape(tha.shape[0], m * m, 3)
            self._patch_data = (
                tha,
                np.ascontiguousarray(pts),
                np.ascontiguousarray(np.array(axes)),
                np.ascontiguousarray(np.array(boxes)),
                np.ascontiguousarray(np.array(lo)),
                np.ascontiguousarray(np.array(hi)),
            )
        return self._patch_data

    def _patch_axes(self, t1: float, t2: float) -> np.ndarray:
        """Rows (tangent σ_θ1, binormal, normal) at θ, orthonormal (world axes if degenerate)."""
        jet = self.jet_array(np.array([t1, t2]), 1)
        a = jet[1] / max(np.linalg.norm(jet[1]), 1e-300)
        n = np.cross(jet[1], jet[2])
        if not np.linalg.norm(n) > 1e-12 or not np.linalg.norm(jet[1]) > 1e-12:
            return np.eye(3)
        n /= np.linalg.norm(n)
        return np.array([a, np.cross(n, a), n])

    def _global_search(self, y: np.ndarray) -> SurfaceProjection | None:
        th, pts, axes, boxes, lo, hi = self._patches()
        res = np.empty(kern.RES_SIZE)
        st = kern.patch_search(
            self._prm,
            self._kind,
            y,
            th,
            pts,
            axes,
            lo,
            hi,
            boxes,
            kern.MAX_ITER,
            res,
            self._jet,
            self._wk,
        )
        if st == kern.NOT_CONVERGED:
            return None
        return projection_from_res(res)

    def __repr__(self) -> str:
        nu, nv = self.control_points.shape[:2]
        trimmed = (
            ""
            if np.array_equal(self.domain, [[0, 1], [0, 1]])
            else f", domain={self.domain.tolist()}"
        )
        return f"BSplineSurface({nu} x {nv} control points{trimmed})"
