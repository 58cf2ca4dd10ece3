"""Smooth C² paths from ordered, noisy point sequences (a taught seam, a recorded trajectory)."""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import BSpline, PPoly
from scipy.linalg import cho_factor, cho_solve, cholesky, eigh, solve_triangular

from vfix.errors import InvalidGeometry
from vfix.geometry.fitting.report import as_points, make_report
from vfix.geometry.spline_curve import PiecewiseCubicCurve

__all__ = ["fit_curve"]

logger = logging.getLogger(__name__)

N_MIN = 8
MAX_PIECES = 200
ORDER = 4
PTS_PER_PIECE = 10
ORDER_RATIO = 3.0
"""A sequence counts as unordered when the median step between consecutive points exceeds this
multiple of the median distance to the 10th nearest neighbour (ordered samples of a curve step
to one of their nearest neighbours; shuffled ones jump across the whole shape)."""


def _perp_deviation(P: np.ndarray, k: int) -> np.ndarray:
    """‖component of p_i − (p_{i−k} + p_{i+k})/2 normal to the chord p_{i+k} − p_{i−k}‖."""
    mid = 0.5 * (P[2 * k :] + P[: -2 * k])
    ch = P[2 * k :] - P[: -2 * k]
    e = P[k:-k] - mid
    n2 = np.maximum(np.sum(ch * ch, axis=1), 1e-300)
    e = e - (np.sum(e * ch, axis=1) / n2)[:, None] * ch
    return np.linalg.norm(e, axis=1)


def estimate_noise(points: np.ndarray) -> tuple[float, np.ndarray]:
    """Noise σ [m] per coordinate of an ordered sequence, and a per-point outlier score.

    The deviation e_i of p_i from the midpoint of p_{i−k} and p_{i+k}, normal to their chord,
    is noise plus the curvature term h²κ/2 (negligible for a densely sampled curve). With
    i.i.d. noise σ per coordinate each of its two normal components has variance
    σ²(1 + ¼ + ¼), so ‖e_i‖ is Rayleigh distributed with median 1.1774·√1.5·σ; the median makes
    the estimate robust to outliers (each one spoils 3 deviations). The stride k doubles
    until the chords are 30σ long (below that the chord direction itself is noise). Returns
    (σ, score (N,)) with score_i = ‖e_i‖/σ (0 at the ends).
    """
    P = np.asarray(points, dtype=float)
    k = 1
    while True:
        e = _perp_deviation(P, k)
        sigma = float(np.median(e)) / (1.1774 * math.sqrt(1.5))
        chord = float(np.median(np.linalg.norm(P[2 * k :] - P[: -2 * k], axis=1)))
        if chord >= 30.0 * sigma or 4 * k + 1 > len(P) // 4:
            break
        k *= 2
    score = np.zeros(len(P))
    score[k:-k] = e / max(sigma, 1e-300)
    return sigma, score


def _check_ordered(P: np.ndarray) -> None:
    from scipy.spatial import cKDTree

    steps = np.linalg.norm(np.diff(P, axis=0), axis=1)
    k = min(10, len(P) - 1)
    dk, _ = cKDTree(P).query(P, k=k + 1)
    ratio = float(np.median(steps) / max(float(np.median(dk[:, k])), 1e-300))
    if ratio > ORDER_RATIO:
        raise InvalidGeometry(
            f"points look unordered: the median step between consecutive points is "
            f"{ratio:.1f}x the median distance to the 10th nearest neighbour (allowed <= "
            f"{ORDER_RATIO}); fit_curve needs the points in their order along the curve (sort "
            "them, e.g. by time of recording), or use fit_surface for a point cloud",
            name="points",
            value=P,
        )


def _presmoothed_chords(P: np.ndarray, closed: bool) -> np.ndarray:
    """Cumulative chord length of a 5-point moving average of P (≈ arc length, not inflated
    by the noise's zig-zag)."""
    w = min(5, len(P) // 2 * 2 - 1)
    if w >= 3:
        pad = w // 2
        ext = (
            np.concatenate([P[-pad:], P, P[:pad]])
            if closed
            else np.concatenate([np.repeat(P[:1], pad, 0), P, np.repeat(P[-1:], pad, 0)])
        )
        kern = np.ones(w) / w
        Q = np.column_stack([np.convolve(ext[:, j], kern, mode="valid") for j in range(3)])
        Q[0], Q[-1] = (Q[0], Q[-1]) if closed else (P[0], P[-1])
    else:
        Q = P
    if closed:
        Q = np.vstack([Q, Q[:1]])
    ch = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    ch = np.maximum(ch, 1e-9 * max(float(ch.sum()), 1e-300))  # standstills: keep u increasing
    return np.concatenate([[0.0], np.cumsum(ch)])


class _PSpline:
    """Penalized cubic regression spline (P-spline, Eilers & Marx 1996) of a parametric curve.

    ``M`` uniform pieces on [lo, hi] (clamped open, or periodic), coefficients c (n, 3),
    penalty λ ∫‖σ⁗‖² du ≈ λ Σ ‖Δ⁴c‖²/h⁷ (zero on cubics; bridges gaps smoothly). One
    Cholesky factorization and one eigendecomposition (a Demmler–Reinsch basis) give the
    residual sum of squares and the effective degrees of freedom tr H for every λ in closed
    form, so λ is chosen by generalized cross-validation (GCV) or by the discrepancy principle
    for a given noise σ. (scipy's ``make_smoothing_spline`` does GCV with a knot at every
    point but fails on nearly coincident parameters, as noisy recorded seams have; FITPACK's
    ``splprep`` chooses knots for a residual bound s and leaves too few of them near gaps.)
    """

    def __init__(self, lo: float, hi: float, M: int, closed: bool) -> None:
        self.lo, self.hi, self.M, self.closed = lo, hi, M, closed
        h = (hi - lo) / M
        self.h = h
        if closed:
            self.t = lo + h * np.arange(-3, M + 4)
            self.n = M
            D = np.zeros((M, M))
            w = np.diff(np.eye(ORDER + 1), n=ORDER, axis=0)[0]
            for i in range(ORDER + 1):
                D[np.arange(M), (np.arange(M) + i) % M] = w[i]
        else:
            self.t = np.concatenate([[lo] * 3, np.linspace(lo, hi, M + 1), [hi] * 3])
            self.n = M + 3
            D = np.diff(np.eye(self.n), n=ORDER, axis=0)
        self.P = D.T @ D / h ** (2 * ORDER - 1)
        self.lam = self.dof = self.rss = math.nan

    def design(self, u: np.ndarray) -> Any:
        if self.closed:
            B = BSpline.design_matrix(u, self.t, 3, extrapolate=True).tocoo()
            return sp.csr_matrix((B.data, (B.row, B.col % self.M)), shape=(len(u), self.M))
        return BSpline.design_matrix(np.clip(u, self.lo, self.hi), self.t, 3)

    def fit(
        self,
        u: np.ndarray,
        X: np.ndarray,
        sigma: float | None,
        dims: float,
        lam: float | None = None,
    ) -> BSpline:
        """Fit X (N, 3) at u; λ (relative to trace G/trace E) given, or by GCV (``sigma``
        None), or from RSS = dims σ² (N − tr H).

        With A = G + E (G = BᵀB, E the penalty scaled to G's trace; positive definite even
        where gaps leave G singular), A = LLᵀ and L⁻¹GL⁻ᵀ = U diag(γ) Uᵀ (0 <= γ <= 1):
        G + λE = L U diag(γ + λ(1 − γ)) Uᵀ Lᵀ, so for every λ the coefficients, RSS and
        tr H = Σ γ/(γ + λ(1 − γ)) follow from z = Uᵀ L⁻¹ BᵀX.
        """
        B = self.design(u)
        G = (B.T @ B).toarray()
        E = self.P * (np.trace(G) / max(np.trace(self.P), 1e-300))
        mean = X.mean(axis=0)
        Xc = X - mean  # (B reproduces constants: fit the centred data, add the mean back)
        b = B.T @ Xc
        N = len(u)
        if lam is not None:  # a given weight: one solve
            cf = cho_factor(G + float(lam) * E, lower=True, check_finite=False)
            c = cho_solve(cf, b, check_finite=False) + mean
            self.lam, self.dof, self.rss = float(lam), math.nan, math.nan
        else:
            L = cholesky(G + E, lower=True, check_finite=False)
            K = solve_triangular(L, solve_triangular(L, G, lower=True).T, lower=True)
            gam, U = eigh(0.5 * (K + K.T), driver="evd", check_finite=False)
            gam = np.clip(gam, 0.0, 1.0)
            z = U.T @ solve_triangular(L, b, lower=True)  # (n, 3)
            s2 = np.sum(z * z, axis=1)
            xx = float(np.sum(Xc * Xc))
            lams = np.logspace(-12, 6, 181)
            e = 1.0 / (gam[None, :] + lams[:, None] * (1.0 - gam[None, :]))
            rss = np.maximum(xx - 2.0 * e @ s2 + (gam[None, :] * e * e) @ s2, 0.0)
            dof = np.sum(gam[None, :] * e, axis=1)
            if sigma is None:
                k = int(np.argmin(rss / np.maximum(N - dof, 1.0) ** 2))
            else:
                ok = np.flatnonzero(rss <= dims * sigma**2 * (N - dof))
                k = int(ok[-1]) if ok.size else 0
            self.lam, self.dof, self.rss = float(lams[k]), float(dof[k]), float(rss[k])
            c = solve_triangular(L, U @ (e[k][:, None] * z), lower=True, trans="T") + mean
        if self.closed:
            return BSpline(self.t, np.vstack([c, c[:3]]), 3, extrapolate="periodic")
        return BSpline(self.t, c, 3)


def _feet(spl: BSpline, P: np.ndarray, u: np.ndarray, lo: float, hi: float,
          closed: bool) -> np.ndarray:  # fmt: skip
    """Three vectorized Gauss–Newton steps of the closest-point problem (4) from ``u``."""
    d1 = spl.derivative(1)
    for _ in range(3):
        r = P - spl(u)
        t = d1(u)
        u = u + np.sum(r * t, axis=1) / np.maximum(np.sum(t * t, axis=1), 1e-300)
        u = lo + np.mod(u - lo, hi - lo) if closed else np.clip(u, lo, hi)
    return u


def _sorted(u: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The points ``idx`` ordered by their parameters, made strictly increasing (noise can swap
    neighbours that lie closer than σ along the curve)."""
    o = idx[np.argsort(u[idx], kind="stable")]
    us = u[o]
    tiny = 1e-12 * max(float(us[-1] - us[0]), 1e-300)
    us = np.maximum.accumulate(us + tiny * np.arange(len(us)))
    return o, us


def fit_curve(
    points: Any,
    smoothing: float | None = None,
    closed: bool = False,
    *,
    outlier_threshold: float = 4.0,
    subdivisions: int = 8,
    initial_normal: Any = None,
    orientation: Any = None,
) -> PiecewiseCubicCurve:
    """A smooth C² path through an ordered, noisy point sequence.

    The points are fitted by a penalized cubic regression spline (P-spline: uniform pieces,
    about one per 10 points and at most 200, and a penalty on ∫‖σ⁗‖² through the fourth
    differences of the coefficients, which leaves cubics unbiased and bridges gaps smoothly)
    and returned as a :class:`vfix.geometry.PiecewiseCubicCurve`: σ, σ', σ'' continuous, σ‴
    piecewise constant, with the compiled projection and parallel-transport frame every path
    fixture uses. Steps:

    1. parameters u_i = cumulative chord length of a 5-point moving average (θ ≈ arc length,
       so ‖σ'‖ ≈ 1 and θ is in metres); a pre-screen drops points far off the line of their
       neighbours (:func:`estimate_noise`);
    2. a heavily smoothed first fit, then three rounds of: move each u_i to its foot point
       (three Gauss–Newton steps, so the tangential noise no longer counts as residual),
       reject points farther than ``outlier_threshold`` × √2 σ (σ from the median residual),
       refit;
    3. the smoothing weight is chosen from the data's noise: by generalized cross-validation
       when ``smoothing`` is None (no noise level needed; the reported σ is then
       √(RSS / 2(N − tr H)), the residual variance per normal component corrected for the
       fit's effective degrees of freedom tr H), or, when the noise σ is given as
       ``smoothing``, the smoothest fit whose residual sum of squares is at most
       2σ²(N − tr H) (the discrepancy principle).

    Args:
        points: (N, 3) [m], N >= 8, in their order along the curve.
        smoothing: noise σ [m] per coordinate the fit may leave as residual; None: chosen by
            generalized cross-validation.
        closed: a closed (periodic) curve; the last point need not repeat the first.
        outlier_threshold: rejection threshold in robust residual scales.
        subdivisions: transport-frame grid steps per spline piece.
        initial_normal: optional (3,) initial normal of the transport frame.
        orientation: σ_r of the curve (Orientation or 3 ZYX Euler angles [rad]).

    Returns:
        The curve, with ``curve.fit_report`` a :class:`~vfix.geometry.fitting.FitReport`
        (per-point distances to the curve, inlier mask, foot parameters, σ, RMS, max).

    Raises:
        InvalidGeometry: empty, non-finite, too few (< 8) or coincident points, points that
            are not ordered along a curve, a bad ``smoothing``, or a non-regular result.
    """
    P = as_points(points, N_MIN, "fit_curve")
    closed = bool(closed)
    if closed and np.allclose(P[0], P[-1], atol=1e-12):
        P = P[:-1]
    if smoothing is not None and not (math.isfinite(float(smoothing)) and smoothing >= 0.0):
        raise InvalidGeometry(
            f"smoothing (noise σ [m]) must be finite and >= 0, got {smoothing!r}",
            name="smoothing",
            value=smoothing,
        )
    if not (math.isfinite(outlier_threshold) and outlier_threshold > 1.0):
        raise InvalidGeometry(
            f"outlier_threshold must be > 1, got {outlier_threshold!r}",
            name="outlier_threshold",
            value=outlier_threshold,
        )
    steps = np.linalg.norm(np.diff(P, axis=0), axis=1)
    keep = np.concatenate([[True], steps > 1e-12])  # drop exact repeats (standstills)
    idx = np.flatnonzero(keep)
    Pk = P[idx]
    if len(Pk) < N_MIN:
        raise InvalidGeometry(
            f"fit_curve needs at least {N_MIN} distinct points, got {len(Pk)}",
            name="points",
            value=points,
        )
    _check_ordered(Pk)
    sigma, score = estimate_noise(Pk)
    given = None if smoothing is None else float(smoothing)
    u_all = _presmoothed_chords(Pk, closed)
    period = float(u_all[-1])
    u = u_all[:-1] if closed else u_all
    lo, hi = 0.0, period
    inl = score <= 2.0 * outlier_threshold  # pre-screen: far off the line of its neighbours
    M = int(np.clip(len(Pk) // PTS_PER_PIECE, 4, MAX_PIECES))
    ps = _PSpline(lo, hi, M, closed)
    # round 0 on the chord parameters, heavily smoothed (their tangential errors are a
    # correlated random walk that cross-validation would follow), then on the foot
    # parameters; outliers: residual > threshold × √2 σ, σ from the median residual
    # (Rayleigh: median = 1.1774 σ for two normal components)
    o, us = _sorted(u, np.flatnonzero(inl))
    spl = ps.fit(us, Pk[o], given, 3.0, lam=1e3)
    for _round in range(3):
        u = _feet(spl, Pk, u, lo, hi, closed)
        r = np.linalg.norm(Pk - spl(u), axis=1)
        sig_r = float(np.median(r[inl])) / 1.1774
        new = r <= outlier_threshold * math.sqrt(2.0) * max(sig_r, 1e-12)
        if np.count_nonzero(new) < N_MIN:
            raise InvalidGeometry(
                f"fit_curve: only {np.count_nonzero(new)} of {len(Pk)} points lie near the fit; "
                "the data do not look like one curve",
                name="points",
                value=points,
            )
        inl = new
        o, us = _sorted(u, np.flatnonzero(inl))
        spl = ps.fit(us, Pk[o], given, 2.0)
    u = _feet(spl, Pk, u, lo, hi, closed)
    sigma = given if given is not None else sigma
    if given is None:  # residual variance per normal component, corrected for the fit's dof
        sigma = math.sqrt(ps.rss / (2.0 * max(len(o) - ps.dof, 1.0)))
    curve = _to_curve(spl, lo, hi, closed, subdivisions, initial_normal, orientation)
    # residuals of every input point (repeats included), feet by two more Newton steps
    u_in = np.empty(len(P))
    u_in[idx] = u
    fill = np.maximum.accumulate(np.where(keep, np.arange(len(P)), 0))
    u_in = u_in[fill]
    r_all = np.linalg.norm(P - spl(u_in), axis=1)
    inl_all = inl[np.cumsum(keep) - 1]
    curve.fit_report = make_report(
        "P-spline (GCV)" if smoothing is None else "P-spline (given noise)",
        r_all,
        inl_all,
        u_in[:, None],
        sigma,
        pieces=len(curve.knots) - 1,
        dof=ps.dof,
        lam=ps.lam,
        noise_estimated=smoothing is None,
        closed=closed,
    )
    logger.debug("fit_curve: %s", curve.fit_report.summary())
    return curve


def _to_curve(spl: Any, lo: float, hi: float, closed: bool, subdivisions: int,
              initial_normal: Any, orientation: Any) -> PiecewiseCubicCurve:  # fmt: skip
    # (PPoly.from_spline takes scalar splines only: one per coordinate, same breakpoints)
    pps = [PPoly.from_spline((spl.t, spl.c[:, j], spl.k)) for j in range(3)]
    x = pps[0].x
    c = np.stack([pp.c for pp in pps], axis=2)  # (4, m, 3)
    mid = 0.5 * (x[:-1] + x[1:])
    ok = (np.diff(x) > 1e-12 * (hi - lo)) & (mid > lo) & (mid < hi)
    pieces = np.flatnonzero(ok)
    knots = np.append(x[pieces], x[pieces[-1] + 1])
    return PiecewiseCubicCurve(
        knots,
        np.ascontiguousarray(c[:, pieces, :]),
        closed,
        subdivisions=subdivisions,
        initial_normal=initial_normal,
        orientation=orientation,
    )
