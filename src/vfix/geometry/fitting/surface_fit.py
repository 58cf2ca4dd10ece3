"""Bicubic B-spline surfaces fitted to unordered point clouds (a scan, mesh vertices)."""

from __future__ import annotations

import logging
import math
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
from numba import njit
from scipy.interpolate import BSpline
from scipy.linalg import cho_factor, cho_solve

from vfix.errors import InvalidGeometry
from vfix.geometry.bspline_surface import BSplineSurface, clamped_uniform_knots
from vfix.geometry.fitting.report import as_points, make_report, robust_scale

__all__ = ["fit_surface", "plane_frame"]

logger = logging.getLogger(__name__)

N_MIN = 16
MAX_PATCHES = 24
POINTS_PER_PATCH = 40.0
DEFAULT_SMOOTHING = 1e-2
Trim = Literal["support", "bbox"]


def plane_frame(P: np.ndarray, normal: Any = None, u_axis: Any = None) -> np.ndarray:
    """Right-handed frame (origin, e_u, e_v, n) as rows (4, 3) of the best-fit plane of P.

    Principal component analysis: n is the direction of least variance (or ``normal``), e_u
    the direction of largest variance in the plane (or ``u_axis`` projected into it).

    Raises:
        InvalidGeometry: collinear points (no plane).
    """
    c = np.median(P, axis=0)  # robust to outliers
    _, svals, vt = np.linalg.svd(P - c, full_matrices=False)
    if not svals[1] > 1e-9 * max(svals[0], 1e-300):
        raise InvalidGeometry(
            f"points are degenerate: they lie on a line (singular values {svals.tolist()}); a "
            "surface needs a two-dimensional spread",
            name="points",
            value=P,
        )
    n = vt[2] if normal is None else np.asarray(normal, dtype=float)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or not np.linalg.norm(n) > 0:
        raise InvalidGeometry(f"normal must be a nonzero (3,) vector, got {normal!r}",
                              name="normal", value=normal)  # fmt: skip
    n = n / np.linalg.norm(n)
    if normal is None and n[np.argmax(np.abs(n))] < 0:
        n = -n  # deterministic sign: the largest component positive
    a = vt[0] if u_axis is None else np.asarray(u_axis, dtype=float)
    a = a - (a @ n) * n
    if not np.linalg.norm(a) > 1e-9:
        raise InvalidGeometry(f"u_axis must not be parallel to the normal, got {u_axis!r}",
                              name="u_axis", value=u_axis)  # fmt: skip
    eu = a / np.linalg.norm(a)
    ev = np.cross(n, eu)
    return np.array([c, eu, ev, n])


def _design(x: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Column indices (N, 4) and values (N, 4) of the cubic B-spline basis on [0, 1]."""
    t = clamped_uniform_knots(n)
    B = BSpline.design_matrix(np.clip(x, 0.0, 1.0), t, 3).tocsr()
    B.sort_indices()
    if not np.all(np.diff(B.indptr) == 4):  # exactly 4 basis functions are nonzero
        B = B.toarray()
        idx = np.argsort(-(B != 0), axis=1, kind="stable")[:, :4]
        idx.sort(axis=1)
        return idx, np.take_along_axis(B, idx, 1)
    return B.indices.reshape(-1, 4), B.data.reshape(-1, 4)


def _tensor_design(th: np.ndarray, nu: int, nv: int) -> tuple[np.ndarray, np.ndarray]:
    """The tensor-product design matrix as its 16 nonzeros per row: columns and values
    (N, 16) each (column = i nv + j of the coefficient c_ij)."""
    iu, bu = _design(th[:, 0], nu)
    iv, bv = _design(th[:, 1], nv)
    cols = (iu[:, :, None] * nv + iv[:, None, :]).reshape(-1, 16)
    vals = (bu[:, :, None] * bv[:, None, :]).reshape(-1, 16)
    return cols, vals


@njit(cache=True)
def _normal_equations(cols, vals, z, mask, n):  # pragma: no cover - compiled
    """BᵀB (n, n) and Bᵀz (n, k) over the rows with ``mask`` from the 16 nonzeros per row
    (a compiled accumulation: ~50x faster than a sparse product or a bincount for 100k
    rows)."""
    A = np.zeros((n, n))
    rhs = np.zeros((n, z.shape[1]))
    for r in range(cols.shape[0]):
        if not mask[r]:
            continue
        for a in range(16):
            ca = cols[r, a]
            va = vals[r, a]
            for k in range(z.shape[1]):
                rhs[ca, k] += va * z[r, k]
            for b in range(16):
                A[ca, cols[r, b]] += va * vals[r, b]
    return A, rhs


def _penalty(nu: int, nv: int, lu: float, lv: float) -> sp.csr_matrix:
    """Discrete third-order bending energy ∫∫ h_uuu² + 3h_uuv² + 3h_uvv² + h_vvv² of the
    coefficient grid (differences scaled to the physical knot spacing; the two-dimensional
    P-spline penalty of Eilers & Marx). Third order: it vanishes on every quadratic surface, so
    it does not flatten curved data (a second-order, thin-plate penalty would pull a bowl or a
    saddle towards a plane in holes and sparse regions)."""
    hu = lu / (nu - 3)
    hv = lv / (nv - 3)

    def diff(n: int, order: int) -> sp.csr_matrix:
        return sp.csr_matrix(np.diff(np.eye(n), n=order, axis=0))

    terms = (
        (1.0, sp.kron(diff(nu, 3), sp.identity(nv)) / hu**3),
        (3.0, sp.kron(diff(nu, 2), diff(nv, 1)) / (hu**2 * hv)),
        (3.0, sp.kron(diff(nu, 1), diff(nv, 2)) / (hu * hv**2)),
        (1.0, sp.kron(sp.identity(nu), diff(nv, 3)) / hv**3),
    )
    E = sum(w * (D.T @ D) for w, D in terms)
    return (E * (hu * hv)).tocsr()


def _largest_rectangle(mask: np.ndarray) -> tuple[int, int, int, int]:
    """Largest all-True axis-aligned rectangle (i0, i1, j0, j1) (half-open) of a 2D mask
    (histogram-stack algorithm, O(rows·cols))."""
    rows, cols = mask.shape
    heights = np.zeros(cols, dtype=int)
    best = (0, (0, 0, 0, 0))
    for i in range(rows):
        heights = np.where(mask[i], heights + 1, 0)
        stack: list[int] = []
        for j in range(cols + 1):
            h = heights[j] if j < cols else 0
            while stack and heights[stack[-1]] >= h:
                top = stack.pop()
                left = stack[-1] + 1 if stack else 0
                area = int(heights[top]) * (j - left)
                if area > best[0]:
                    best = (area, (i - int(heights[top]) + 1, i + 1, left, j))
            stack.append(j)
    return best[1]


def _support_domain(th: np.ndarray, nu: int, nv: int) -> tuple[np.ndarray, np.ndarray]:
    """Domain (2, 2) trimmed to where data support the fit, the occupied cells and the
    support mask (occupied + enclosed holes).

    Cells of half a knot span; a cell is supported if a point lies in it, holes enclosed by
    supported cells count as supported (the regularized fit bridges them); the domain is the
    largest rectangle of supported cells.
    """
    from scipy.ndimage import binary_fill_holes

    mu, mv = 2 * (nu - 3), 2 * (nv - 3)
    iu = np.clip((th[:, 0] * mu).astype(int), 0, mu - 1)
    iv = np.clip((th[:, 1] * mv).astype(int), 0, mv - 1)
    occ = np.zeros((mu, mv), dtype=bool)
    occ[iu, iv] = True
    support = binary_fill_holes(occ)
    i0, i1, j0, j1 = _largest_rectangle(support)
    return np.array([[i0 / mu, i1 / mu], [j0 / mv, j1 / mv]]), occ, support


def fit_surface(
    points: Any,
    smoothing: float | None = None,
    *,
    uv: Any = None,
    normal: Any = None,
    u_axis: Any = None,
    n_patches: tuple[int, int] | int | None = None,
    trim: Trim = "support",
    extend: float = 0.0,
    outlier_threshold: float = 4.0,
    orientation: Any = None,
) -> BSplineSurface:
    """A bicubic B-spline surface fitted to an unordered point cloud of a patch.

    Parametrization: by default the best-fit plane of the points (PCA, :func:`plane_frame`;
    ``normal``/``u_axis`` override it): θ = the points' normalized in-plane coordinates over
    their bounding box, and the surface is fitted as a height field h(θ) along the plane
    normal, σ(θ) = o + (u0 + θ1 L_u) e_u + (v0 + θ2 L_v) e_v + h(θ) n — so it suits patches
    that are graphs over some plane (a cylinder section below ~150°, a sphere cap, a saddle).
    The in-plane coordinates are reproduced exactly by control points at the Greville
    abscissae. ``uv`` (N, 2) gives the points' parameters instead (any patch); then all three
    coordinates are fitted.

    Fit: regularized least squares on a uniform knot grid (``n_patches`` spans per direction,
    default from the point count, ~40 points per span, at most 24),

        min_c Σ_i (h(θ_i) − z_i)² + λ E(c),

    with E the discrete third-order bending energy ∫∫ h_uuu² + 3h_uuv² + 3h_uvv² + h_vvv² of
    the coefficients (zero on quadratic surfaces, so holes are bridged without flattening) and
    λ = ``smoothing`` × trace(BᵀB)/trace(E) (default 1e-2: negligible where data are dense, it
    keeps holes and sparse regions from wiggling). Outliers (|residual| > ``outlier_threshold``
    × the robust scale 1.4826·MAD) are dropped and the fit repeated (three rounds).

    Trimmed domain: ``trim="support"`` (default) restricts θ to the largest rectangle of
    half-span cells that hold data (holes enclosed by data count as supported), ``"bbox"``
    keeps the points' whole bounding box [0, 1]². Without ``u_axis`` the in-plane axes follow
    the data's minimum-area bounding rectangle, so the box wastes little.

    Args:
        points: (N, 3) [m], N >= 16, not collinear.
        smoothing: relative weight of the bending energy (>= 0), None: 1e-2.
        uv: optional (N, 2) parameters of the points (scaled to [0, 1]² internally).
        normal, u_axis: optional (3,) directions of the parametrization plane.
        n_patches: knot spans per direction (int or (nu, nv), each 1..60).
        trim: ``"support"`` or ``"bbox"``.
        extend: grow the parameter box by this much [m] on every side beyond the data (the
            penalty extrapolates the surface smoothly; no trimming then). Patches of a
            forbidden region must reach past their intersection curves.
        outlier_threshold: outlier rejection threshold in robust scales (> 1).
        orientation: σ_r of the surface (Orientation or 3 ZYX Euler angles [rad]).

    Returns:
        The :class:`~vfix.geometry.BSplineSurface`, with ``surface.fit_report`` a
        :class:`~vfix.geometry.fitting.FitReport` (signed normal residuals, inliers, θ of each
        point, noise σ = robust scale of the normal residuals; ``details``: frame, n_patches, λ,
        domain, occupied cells and support mask (half-span cells, (2 nu, 2 nv) bool)).

    Raises:
        InvalidGeometry: empty, non-finite, too few, coincident or collinear points; bad
            options.
    """
    P = as_points(points, N_MIN, "fit_surface")
    if trim not in ("support", "bbox"):
        raise InvalidGeometry(f"trim must be 'support' or 'bbox', got {trim!r}", name="trim",
                              value=trim)  # fmt: skip
    lam_rel = DEFAULT_SMOOTHING if smoothing is None else float(smoothing)
    if not (math.isfinite(lam_rel) and lam_rel >= 0.0):
        raise InvalidGeometry(f"smoothing must be finite and >= 0, got {smoothing!r}",
                              name="smoothing", value=smoothing)  # fmt: skip
    if not (math.isfinite(outlier_threshold) and outlier_threshold > 1.0):
        raise InvalidGeometry(f"outlier_threshold must be > 1, got {outlier_threshold!r}",
                              name="outlier_threshold", value=outlier_threshold)  # fmt: skip
    frame = plane_frame(P, normal, u_axis)
    o, eu, ev, n = frame
    if uv is None:
        q = (P - o) @ np.column_stack([eu, ev])
        if u_axis is None:  # align the parameter box with the data's minimum-area rectangle
            eu, ev = _min_area_axes(q, eu, ev)
            frame = np.array([o, eu, ev, n])
            q = (P - o) @ np.column_stack([eu, ev])
        values = ((P - o) @ n)[:, None]
    else:
        q = np.asarray(uv, dtype=float)
        if q.shape != (P.shape[0], 2) or not np.all(np.isfinite(q)):
            raise InvalidGeometry(f"uv must be a finite ({P.shape[0]}, 2) array, got shape "
                                  f"{q.shape}", name="uv", value=uv)  # fmt: skip
        values = P
    if not (math.isfinite(extend) and extend >= 0.0):
        raise InvalidGeometry(f"extend must be >= 0 [m], got {extend!r}", name="extend",
                              value=extend)  # fmt: skip
    if extend > 0.0 and uv is not None:
        raise InvalidGeometry("extend needs the plane parametrization (uv not given)",
                              name="extend", value=extend)  # fmt: skip
    qmin, qmax = q.min(axis=0) - extend, q.max(axis=0) + extend
    L = qmax - qmin
    if not np.all(L > 1e-9 * max(float(L.max()), 1e-300)):
        raise InvalidGeometry(f"points are degenerate: their parameters span {L.tolist()}",
                              name="points", value=points)  # fmt: skip
    th = (q - qmin) / L
    nu, nv = _patch_counts(n_patches, P.shape[0], L)
    cols, vals = _tensor_design(th, nu + 3, nv + 3)
    ncoef = (nu + 3) * (nv + 3)
    E = _penalty(nu + 3, nv + 3, float(L[0]), float(L[1])).toarray()
    inl = np.ones(P.shape[0], dtype=bool)
    noise = math.nan
    lam = math.nan
    coef = np.zeros((ncoef, values.shape[1]))
    for _round in range(4):
        A, rhs = _normal_equations(cols, vals, values, inl, ncoef)
        lam = lam_rel * np.trace(A) / max(np.trace(E), 1e-300)
        M = A + lam * E + 1e-12 * np.trace(A) / ncoef * np.eye(ncoef)
        coef = cho_solve(cho_factor(M, lower=True, check_finite=False), rhs, check_finite=False)
        res = values - np.einsum("nk,nkd->nd", vals, coef[cols])
        r = res[:, 0] if uv is None else np.linalg.norm(res, axis=1)
        noise = robust_scale(r[inl]) if uv is None else float(np.median(r[inl])) / 1.538
        new = np.abs(r) <= outlier_threshold * max(noise, 1e-12)
        if np.array_equal(new, inl) or np.count_nonzero(new) < N_MIN:
            break
        inl = new
    Cu = _greville(nu + 3)
    Cv = _greville(nv + 3)
    if uv is None:
        U = qmin[0] + Cu * L[0]
        V = qmin[1] + Cv * L[1]
        h = coef[:, 0].reshape(nu + 3, nv + 3)
        ctrl = o + U[:, None, None] * eu + V[None, :, None] * ev + h[:, :, None] * n
    else:
        ctrl = coef.reshape(nu + 3, nv + 3, 3)
    if trim == "support" and extend == 0.0:
        domain, occupied, support = _support_domain(th[inl], nu + 3, nv + 3)
    else:
        domain, occupied, support = np.array([[0.0, 1.0], [0.0, 1.0]]), None, None
    surface = BSplineSurface(ctrl, domain=domain, orientation=orientation)
    signed = _signed_residuals(surface, th, P, res, uv is None)
    noise = robust_scale(signed[inl])  # along the normal (height residuals are longer where
    # the surface tilts against the parametrization plane)
    surface.fit_report = make_report(
        "bicubic B-spline",
        signed,
        inl,
        th,
        noise,
        frame=frame,
        n_patches=(nu, nv),
        smoothing=lam_rel,
        lam=float(lam),
        domain=domain,
        occupied=occupied,
        support=support,
    )
    logger.debug("fit_surface: %s", surface.fit_report.summary())
    return surface


def _min_area_axes(q: np.ndarray, eu: np.ndarray, ev: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """In-plane axes along the minimum-area bounding rectangle of the 2D points q (one of
    its sides is collinear with a convex-hull edge: try each edge direction)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = q[ConvexHull(q).vertices]
    except QhullError:
        return eu, ev
    edges = np.diff(np.vstack([hull, hull[:1]]), axis=0)
    ang = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2))
    c, s_ = np.cos(ang), np.sin(ang)
    x = hull @ np.vstack([c, s_])  # (h, a)
    y = hull @ np.vstack([-s_, c])
    area = np.ptp(x, axis=0) * np.ptp(y, axis=0)
    a = float(ang[int(np.argmin(area))])
    return np.cos(a) * eu + np.sin(a) * ev, -np.sin(a) * eu + np.cos(a) * ev


def _greville(n: int) -> np.ndarray:
    t = clamped_uniform_knots(n)
    return (t[1 : n + 1] + t[2 : n + 2] + t[3 : n + 3]) / 3.0


def _patch_counts(n_patches: Any, n_points: int, L: np.ndarray) -> tuple[int, int]:
    if n_patches is None:
        m = n_points / POINTS_PER_PATCH
        r = float(L[0] / L[1])
        nu = int(np.clip(round(math.sqrt(m * r)), 1, MAX_PATCHES))
        nv = int(np.clip(round(math.sqrt(m / r)), 1, MAX_PATCHES))
        return nu, nv
    pair = (n_patches, n_patches) if np.isscalar(n_patches) else tuple(n_patches)
    if len(pair) != 2 or not all(int(k) == k and 1 <= int(k) <= 60 for k in pair):
        raise InvalidGeometry(f"n_patches must be an integer or a pair of integers in 1..60, "
                              f"got {n_patches!r}", name="n_patches", value=n_patches)  # fmt: skip
    return int(pair[0]), int(pair[1])


def _signed_residuals(surface: BSplineSurface, th: np.ndarray, P: np.ndarray, res: np.ndarray,
                      height: bool) -> np.ndarray:  # fmt: skip
    """Residuals along the fitted normal e_⊥ at each point's parameter (first order in the
    residual: the height residual times n·e_⊥)."""
    from vfix.geometry import _surface_kernels as kern

    jets = np.empty((th.shape[0], 15, 3))
    kern.eval_jets(surface._prm, surface._kind, np.ascontiguousarray(th), 1, jets)
    nrm = np.cross(jets[:, 1], jets[:, 2])
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    if height:
        return np.sum((P - jets[:, 0]) * nrm, axis=1)
    return np.sum(res * nrm, axis=1)
