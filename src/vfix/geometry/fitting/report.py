"""The record every fit returns next to its manifold, and the validation of point data."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vfix.errors import InvalidGeometry

__all__ = ["FitReport", "as_points", "robust_scale"]


@dataclass(frozen=True)
class FitReport:
    """How well a fitted manifold matches its data (attached as ``manifold.fit_report``).

    Attributes:
        method: what was fitted (``"smoothing spline"``, ``"bicubic B-spline"``,
            ``"plane (RANSAC)"``, ...).
        residuals: (N,) [m] per input point: the distance to the fitted manifold (curves,
            ≥ 0) or the signed distance along the fitted normal e_⊥ (surfaces).
        inliers: (N,) bool, the points the final fit used (False: rejected as outliers).
        parameters: (N, k) θ of each point's foot on the manifold (NaN where not computed).
        noise: σ [m], the noise level the fit assumed (given or estimated from the data).
        rms: root mean square of the inlier residuals [m].
        max: largest inlier |residual| [m].
        details: method-specific numbers (knots, smoothing weight, trimmed domain, ...).
    """

    method: str
    residuals: np.ndarray
    inliers: np.ndarray
    parameters: np.ndarray
    noise: float
    rms: float
    max: float
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        """Number of input points."""
        return int(self.residuals.shape[0])

    @property
    def n_outliers(self) -> int:
        """Number of points rejected as outliers."""
        return int(np.count_nonzero(~self.inliers))

    def summary(self) -> str:
        """One line: method, points, outliers, RMS and max residual [mm], noise σ [mm]."""
        return (
            f"{self.method}: {self.n_points} points, {self.n_outliers} outliers rejected, "
            f"residual RMS {1e3 * self.rms:.4f} mm, max {1e3 * self.max:.4f} mm, "
            f"noise σ {1e3 * self.noise:.4f} mm"
        )


def make_report(
    method: str,
    residuals: np.ndarray,
    inliers: np.ndarray,
    parameters: np.ndarray,
    noise: float,
    **details: Any,
) -> FitReport:
    """A :class:`FitReport` with RMS and max computed over the inliers."""
    r = np.asarray(residuals, dtype=float)[inliers]
    rms = float(np.sqrt(np.mean(r * r))) if r.size else float("nan")
    mx = float(np.max(np.abs(r))) if r.size else float("nan")
    for a in (residuals, inliers, parameters):
        a.setflags(write=False)
    return FitReport(method, residuals, inliers, parameters, float(noise), rms, mx, details)


def as_points(points: Any, n_min: int, what: str, name: str = "points") -> np.ndarray:
    """Validate point data: a finite float (N, 3) array with N >= ``n_min`` and a nonzero extent.

    Raises:
        InvalidGeometry: not numeric, wrong shape, empty, too few points, NaN/inf (the first
            offending row is named), or all points (nearly) coincident.
    """
    try:
        P = np.array(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidGeometry(
            f"{name} must be a numeric (N, 3) array, got {type(points).__name__}",
            name=name,
            value=points,
        ) from exc
    if P.size == 0:
        raise InvalidGeometry(
            f"{name} is empty; {what} needs at least {n_min} points (N, 3) [m]",
            name=name,
            value=points,
        )
    if P.ndim != 2 or P.shape[1] != 3:
        raise InvalidGeometry(
            f"{name} must have shape (N, 3), got {P.shape}", name=name, value=points
        )
    bad = ~np.all(np.isfinite(P), axis=1)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise InvalidGeometry(
            f"{name} must be finite: row {i} is {P[i].tolist()} ({int(bad.sum())} non-finite "
            f"rows); drop them before fitting",
            name=name,
            value=points,
        )
    if P.shape[0] < n_min:
        raise InvalidGeometry(
            f"{what} needs at least {n_min} points, got {P.shape[0]}", name=name, value=points
        )
    extent = float(np.linalg.norm(np.ptp(P, axis=0)))
    if not extent > 1e-9:
        raise InvalidGeometry(
            f"{name} are degenerate: all {P.shape[0]} points coincide (bounding-box diagonal "
            f"{extent:.3g} m)",
            name=name,
            value=points,
        )
    return P


def robust_scale(x: np.ndarray) -> float:
    """1.4826·median(|x − median x|): the standard deviation of Gaussian data, robust to
    outliers."""
    x = np.asarray(x, dtype=float).ravel()
    return float(1.4826 * np.median(np.abs(x - np.median(x))))
