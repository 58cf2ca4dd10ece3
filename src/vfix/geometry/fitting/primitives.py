"""Planes, spheres and cylinders fitted robustly (RANSAC-style) to point clouds.

Each fit draws minimal samples (plane: 3 points; sphere: 4 points; cylinder: 2 points with
their PCA normals), scores every hypothesis by the median of its squared residuals on a random
subset (least median of squares, LMedS: no threshold to tune, robust to < 50 % outliers),
takes the robust scale σ = 1.4826·√median of the best one, keeps the points within
``outlier_threshold``·σ, and refines the primitive by geometric least squares on them
(scipy ``least_squares``; PCA for the plane). The result is the analytic class (Plane,
Sphere, Cylinder) with its closed-form projection, and ``fit_report`` attached.

(Hand-written on numpy/scipy: scikit-learn's ``RANSACRegressor`` fits regression models
y = f(x), not geometric primitives with orthogonal residuals, and pyransac3d would be another
dependency for the ~100 lines of sampling here.)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from vfix.errors import InvalidGeometry
from vfix.geometry.cylinder import Cylinder
from vfix.geometry.fitting.report import as_points, make_report, robust_scale
from vfix.geometry.plane import Plane
from vfix.geometry.sphere import Sphere

__all__ = ["fit_cylinder", "fit_plane", "fit_sphere"]

N_HYPOTHESES = 256
N_SCORE = 2000


def _check(outlier_threshold: float, seed: Any) -> np.random.Generator:
    if not (math.isfinite(outlier_threshold) and outlier_threshold > 1.0):
        raise InvalidGeometry(f"outlier_threshold must be > 1, got {outlier_threshold!r}",
                              name="outlier_threshold", value=outlier_threshold)  # fmt: skip
    return np.random.default_rng(seed)


def _lmeds(P: np.ndarray, rng: np.random.Generator, sample: int, hypothesis: Any,
           residual: Any) -> tuple[Any, float]:  # fmt: skip
    """The hypothesis with the least median squared residual on a random subset, and σ."""
    sub = P if len(P) <= N_SCORE else P[rng.choice(len(P), N_SCORE, replace=False)]
    best, best_med = None, math.inf
    for _ in range(N_HYPOTHESES):
        idx = rng.choice(len(P), sample, replace=False)
        h = hypothesis(idx)
        if h is None:
            continue
        med = float(np.median(residual(h, sub) ** 2))
        if med < best_med:
            best, best_med = h, med
    if best is None:
        raise InvalidGeometry(
            "points are degenerate for this primitive: no minimal sample defines one",
            name="points",
            value=P,
        )
    n, p = len(sub), sample
    return best, 1.4826 * (1.0 + 5.0 / max(n - p, 1)) * math.sqrt(best_med)


def _inliers(r: np.ndarray, sigma: float, k: float) -> np.ndarray:
    return np.abs(r) <= k * max(sigma, 1e-12)


# -------------------------------------------------------------------------------- plane
def _plane_residual(h: tuple[np.ndarray, np.ndarray], X: np.ndarray) -> np.ndarray:
    c, n = h
    return (X - c) @ n


def fit_plane(
    points: Any,
    *,
    bounded: bool = True,
    outlier_threshold: float = 3.0,
    seed: int = 0,
    orientation: Any = None,
) -> Plane:
    """A :class:`~vfix.geometry.Plane` fitted robustly to points (a table top).

    Args:
        points: (N, 3) [m], N >= 3, not collinear.
        bounded: bound θ to the inliers' extent along the plane's principal axes (else the
            plane is unbounded).
        outlier_threshold: inliers lie within this many robust scales σ of the plane.
        seed: seed of the random minimal samples.
        orientation: σ_r of the surface.

    Returns:
        The plane (origin at the inliers' centroid, u_axis their main direction, normal with
        its largest component positive), ``fit_report.residuals`` the signed distances.
    """
    P = as_points(points, 3, "fit_plane")
    rng = _check(outlier_threshold, seed)

    def hyp(idx: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        a, b, c = P[idx]
        n = np.cross(b - a, c - a)
        nn = np.linalg.norm(n)
        return None if not nn > 1e-12 * max(np.sum((b - a) ** 2), 1e-300) else (a, n / nn)

    h, sigma = _lmeds(P, rng, 3, hyp, _plane_residual)
    for _round in range(2):
        inl = _inliers(_plane_residual(h, P), sigma, outlier_threshold)
        Q = P[inl]
        c = Q.mean(axis=0)
        _, svals, vt = np.linalg.svd(Q - c, full_matrices=False)
        h = (c, vt[2])
        sigma = robust_scale(_plane_residual(h, P))
    inl = _inliers(_plane_residual(h, P), sigma, outlier_threshold)
    if not svals[1] > 1e-9 * svals[0]:
        raise InvalidGeometry(f"points are degenerate: collinear (singular values "
                              f"{svals.tolist()})", name="points", value=points)  # fmt: skip
    n = vt[2] if vt[2][np.argmax(np.abs(vt[2]))] > 0 else -vt[2]
    eu = vt[0]
    ev = np.cross(n, eu)
    uv = (P - c) @ np.column_stack([eu, ev])
    bounds = None
    if bounded:
        lo, hi = uv[inl].min(axis=0), uv[inl].max(axis=0)
        bounds = [[lo[0], hi[0]], [lo[1], hi[1]]]
    plane = Plane(c, n, bounds, eu, orientation=orientation)
    r = (P - c) @ n
    sig = float(np.std(r[inl]))
    plane.fit_report = make_report("plane (LMedS + least squares)", r, inl, uv, sig)
    return plane


# ------------------------------------------------------------------------------- sphere
def _sphere_residual(h: tuple[np.ndarray, float], X: np.ndarray) -> np.ndarray:
    c, R = h
    return np.linalg.norm(X - c, axis=1) - R


def _sphere_through(X: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The sphere through 4 points (|x|² = 2cᵀx + (R² − |c|²), linear in c)."""
    A = np.column_stack([2.0 * X, np.ones(len(X))])
    b = np.sum(X * X, axis=1)
    if len(X) == 4 and abs(np.linalg.det(A)) < 1e-15 * max(np.abs(A).max() ** 4, 1e-300):
        return None
    sol = np.linalg.lstsq(A, b, rcond=None)[0]
    c = sol[:3]
    R2 = sol[3] + c @ c
    return None if not R2 > 0 else (c, math.sqrt(R2))


def fit_sphere(
    points: Any,
    *,
    outlier_threshold: float = 3.0,
    seed: int = 0,
    orientation: Any = None,
) -> Sphere:
    """A :class:`~vfix.geometry.Sphere` fitted robustly to points (a bowl, a dome).

    The pole axis is chosen normal to the data's mean direction from the centre, so that the
    data lie around the equator, far from the parametrization's singular poles.

    Args:
        points: (N, 3) [m], N >= 4, not coplanar.
        outlier_threshold: inliers lie within this many robust scales σ of the sphere.
        seed: seed of the random minimal samples.
        orientation: σ_r of the surface.
    """
    P = as_points(points, 4, "fit_sphere")
    rng = _check(outlier_threshold, seed)
    h, sigma = _lmeds(P, rng, 4, lambda idx: _sphere_through(P[idx]), _sphere_residual)
    for _round in range(2):
        inl = _inliers(_sphere_residual(h, P), sigma, outlier_threshold)
        Q = P[inl]
        sol = least_squares(
            lambda x, Q=Q: np.linalg.norm(Q - x[:3], axis=1) - x[3],
            np.append(h[0], h[1]),
            method="lm",
        )
        h = (sol.x[:3], abs(float(sol.x[3])))
        sigma = robust_scale(_sphere_residual(h, P))
    inl = _inliers(_sphere_residual(h, P), sigma, outlier_threshold)
    Q = P[inl]
    c, R = h
    mean_dir = np.mean(Q - c, axis=0)
    if not np.linalg.norm(mean_dir) > 1e-9 * R:
        mean_dir = np.array([1.0, 0.0, 0.0])
    m = mean_dir / np.linalg.norm(mean_dir)
    e = np.zeros(3)
    e[int(np.argmin(np.abs(m)))] = 1.0
    pole = e - (e @ m) * m
    sphere = Sphere(c, R, pole, m, orientation=orientation)
    r = _sphere_residual((c, R), P)
    sphere.fit_report = make_report(
        "sphere (LMedS + geometric least squares)", r, inl, np.full((len(P), 2), np.nan),
        float(np.std(r[inl])),
    )  # fmt: skip
    return sphere


# ----------------------------------------------------------------------------- cylinder
def point_normals(P: np.ndarray, k: int = 12) -> np.ndarray:
    """Unit normals (N, 3) by PCA of each point's k nearest neighbours (sign arbitrary)."""
    from scipy.spatial import cKDTree

    k = min(k, len(P))
    _, idx = cKDTree(P).query(P, k=k)
    nb = P[idx] - P[idx].mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", nb, nb)
    _, vec = np.linalg.eigh(cov)
    return vec[:, :, 0]


def _cyl_residual(h: tuple[np.ndarray, np.ndarray, float], X: np.ndarray) -> np.ndarray:
    p0, a, R = h
    d = X - p0
    d = d - np.outer(d @ a, a)
    return np.linalg.norm(d, axis=1) - R


def fit_cylinder(
    points: Any,
    *,
    outlier_threshold: float = 3.0,
    seed: int = 0,
    orientation: Any = None,
) -> Cylinder:
    """A :class:`~vfix.geometry.Cylinder` fitted robustly to points (a pipe section).

    Minimal samples are 2 points with their normals (:func:`point_normals`): the axis is
    n1 × n2 and the centre the intersection of the two normal lines in the plane across it.
    The result's ``point`` is on the axis level with the lowest inlier, ``height`` the inliers'
    extent along the axis and ``u_axis`` towards their mean angular position (the seam of the
    closed θ1 direction lies opposite the data).

    Args:
        points: (N, 3) [m], N >= 6.
        outlier_threshold: inliers lie within this many robust scales σ of the cylinder.
        seed: seed of the random minimal samples.
        orientation: σ_r of the surface.
    """
    P = as_points(points, 6, "fit_cylinder")
    rng = _check(outlier_threshold, seed)
    N = point_normals(P)

    def hyp(idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, float] | None:
        (p1, p2), (n1, n2) = P[idx], N[idx]
        a = np.cross(n1, n2)
        na = np.linalg.norm(a)
        if not na > 1e-3:
            return None
        a /= na
        # in the plane ⊥ a: p1 + s n1 = p2 + t n2 (least squares)
        M = np.column_stack([n1, -n2])
        s, t = np.linalg.lstsq(M, p2 - p1, rcond=None)[0]
        c = 0.5 * (p1 + s * n1 + p2 + t * n2)
        R = 0.5 * (abs(s) + abs(t))
        return None if not R > 0 else (c, a, R)

    h, sigma = _lmeds(P, rng, 2, hyp, _cyl_residual)
    for _round in range(3):  # the minimal samples' normals are noisy: refine, re-select
        inl = _inliers(_cyl_residual(h, P), sigma, outlier_threshold)
        Q = P[inl]
        p0, a, R0 = h
        u0 = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        u0 /= np.linalg.norm(u0)
        v0 = np.cross(a, u0)

        def model(x: np.ndarray, p0=p0, a=a, u0=u0, v0=v0) -> tuple[np.ndarray, np.ndarray, float]:
            ax = a + x[0] * u0 + x[1] * v0
            ax /= np.linalg.norm(ax)
            return p0 + x[2] * u0 + x[3] * v0, ax, x[4]

        sol = least_squares(
            lambda x, Q=Q: _cyl_residual(model(x), Q), [0, 0, 0, 0, R0], method="lm"
        )
        c, ax, R = model(sol.x)
        h = (c, ax, abs(float(R)))
        sigma = robust_scale(_cyl_residual(h, P))
    inl = _inliers(_cyl_residual(h, P), sigma, outlier_threshold)
    Q = P[inl]
    c, ax, R = h
    hts = (Q - c) @ ax
    base = c + hts.min() * ax
    height = float(np.ptp(hts))
    if not height > 0:
        raise InvalidGeometry("points are degenerate: no extent along the cylinder axis",
                              name="points", value=points)  # fmt: skip
    radial = (Q - base) - np.outer((Q - base) @ ax, ax)
    mdir = radial.mean(axis=0)
    if not np.linalg.norm(mdir) > 1e-9 * R:
        mdir = u0
    cyl = Cylinder(base, ax, R, height, mdir, orientation=orientation)
    r = _cyl_residual((base, ax, R), P)
    cyl.fit_report = make_report(
        "cylinder (LMedS + geometric least squares)", r, inl, np.full((len(P), 2), np.nan),
        float(np.std(r[inl])),
    )  # fmt: skip
    return cyl
