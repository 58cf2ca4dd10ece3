"""Time series of a run from plant truth: manifold coordinates, orientation error, windows.

Manifold coordinates from plant truth (:func:`manifold_series`): the closest point θ* of every
logged TCP position p (warm-started at the previous sample), the signed transversal coordinates
ξ (surface: ξ1 = e_⊥ᵀ(p − σ) of (9); path: [ξ1, ξ3] = [e_⊥ᵀ r, e_⋔ᵀ r] of App. A), and the true
operator force in manifold coordinates τ = E⁻ᵀ f_op of (22) evaluated at θ*: for a surface
τ = [b1ᵀf, b2ᵀf, e_⊥ᵀf] with the orthonormal tangent basis b1 = σ_θ1/‖σ_θ1‖, b2 = e_⊥ × b1 of
(7) (E_s = [∇g; e_⊥ᵀ] and ∇g = [b1 b2]ᵀ on the surface); for a path τ = [e_∥ᵀf/β, e_⊥ᵀf,
e_⋔ᵀf] (E_p = [β e_∥ᵀ; e_⊥ᵀ; e_⋔ᵀ]).

Also: the ZYX orientation error relative to σ_r, the deviation Δσ(t) of a dynamic fixture,
fits and error statistics, the controller's mode statistics, the labelled time windows of the
scenario's ``[analysis]`` table and the distances / depths of a forbidden region. Used by
:mod:`vfix.report.targets`, :mod:`vfix.report.summary` and :mod:`vfix.report.figures`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from vfix.errors import ConfigurationError, VfixError
from vfix.geometry.primitives import nb_euler_from_matrices, nb_matrices_from_euler
from vfix.report.metrics import manifold_dimension

__all__ = [
    "ManifoldSeries",
    "deviation_series",
    "linear_fit",
    "manifold_series",
    "mode_statistics",
    "parse_segments",
    "region_depths",
    "region_distances",
    "relative_euler_series",
    "sinusoid_tracking_error",
]

logger = logging.getLogger(__name__)


# ================================================================ manifold series (plant)
class ManifoldSeries(NamedTuple):
    """Plant-truth manifold coordinates of a logged run (see the module docstring).

    Attributes:
        t: (n,) sample times [s].
        index: (n,) indices into the log.
        theta: (n, k) closest-point parameters θ*.
        xi: (n, 3 − k) signed transversal coordinates [m] (surface ξ1; path ξ1, ξ3).
        force: (n, 3) true operator force in manifold coordinates τ = E⁻ᵀ f_op [N]
            (surface [τ_∥1, τ_∥2, τ_⊥]; path [τ_∥, τ_⊥, τ_⋔]).
        force_tangential: (n,) norm of the true force's tangential part ‖f − f_normal‖ [N].
        euler_ref: (n, 3) σ_r(θ*) [rad] (NaN if the manifold has no orientation).
        feasible: (n,) bool, the projection reported a feasible point.
        distance: (n,) plant-truth distance ‖p − σ(θ*)‖ [m] of the TCP from the manifold
            itself: θ* is the closest point over the bounded domain, so beyond an open end
            or a patch edge this is the distance to the end / the edge (ξ is not).
    """

    t: np.ndarray
    index: np.ndarray
    theta: np.ndarray
    xi: np.ndarray
    force: np.ndarray
    force_tangential: np.ndarray
    euler_ref: np.ndarray
    feasible: np.ndarray
    distance: np.ndarray


def _window_indices(t: np.ndarray, t_start: float, t_end: float | None, stride: int) -> np.ndarray:
    if int(stride) < 1:
        raise ConfigurationError(
            f"stride must be >= 1, got {stride!r}", name="stride", value=stride
        )
    mask = t >= t_start
    if t_end is not None:
        mask &= t <= t_end
    return np.flatnonzero(mask)[:: int(stride)]


def manifold_series(
    log: Any,
    manifold: Any,
    *,
    stride: int = 1,
    t_start: float = 0.0,
    t_end: float | None = None,
) -> ManifoldSeries:
    """Project the logged TRUE TCP positions onto a curve or surface (module docstring).

    Args:
        log: a :class:`~vfix.sim.log.SimLog` (uses ``t``, ``p_tcp``, ``wrench_true``).
        manifold: a vfix Curve (``k = 1``) or Surface (``k = 2``).
        stride: use every ``stride``-th sample.
        t_start, t_end: time window [s] (inclusive).

    Returns:
        A :class:`ManifoldSeries`; samples whose projection fails are NaN (and infeasible).

    Raises:
        ConfigurationError: ``manifold`` is neither a curve nor a surface, or bad stride.
    """
    k = manifold_dimension(manifold)
    t_all = np.asarray(log.t, dtype=np.float64)
    idx = _window_indices(t_all, t_start, t_end, stride)
    p = np.asarray(log.p_tcp, dtype=np.float64)
    f = np.asarray(log.wrench_true, dtype=np.float64)[:, :3]
    n = idx.size
    theta = np.full((n, k), np.nan)
    xi = np.full((n, 3 - k), np.nan)
    force = np.full((n, 3), np.nan)
    f_tan = np.full(n, np.nan)
    feasible = np.zeros(n, dtype=bool)
    dist = np.full(n, np.nan)
    warm: Any = None
    for j, i in enumerate(idx):
        try:
            proj = manifold.closest_point(p[i], warm)
        except VfixError as exc:
            logger.debug("projection failed at t=%g: %s", t_all[i], exc)
            warm = None
            continue
        warm = proj.theta
        fi = f[i]
        theta[j] = proj.theta
        feasible[j] = bool(proj.feasible)
        dist[j] = math.sqrt(float(np.sum((p[i] - np.asarray(proj.point)) ** 2)))
        if k == 1:
            F = proj.frame
            xi[j] = proj.xi
            along = float(F[:, 0] @ fi)
            beta = float(proj.beta)
            force[j, 0] = along / beta if beta != 0.0 else math.nan
            force[j, 1] = float(F[:, 1] @ fi)
            force[j, 2] = float(F[:, 2] @ fi)
            f_tan[j] = abs(along)
        else:
            nrm = proj.normal
            d1 = manifold.derivatives(proj.theta).d1
            b1 = d1[0] / math.sqrt(float(d1[0] @ d1[0]))
            b2 = np.cross(nrm, b1)
            fn = float(nrm @ fi)
            xi[j, 0] = proj.distance
            force[j] = (float(b1 @ fi), float(b2 @ fi), fn)
            f_tan[j] = math.sqrt(max(float(fi @ fi) - fn * fn, 0.0))
    euler_ref = _orientation_series(manifold, theta)
    return ManifoldSeries(t_all[idx], idx, theta, xi, force, f_tan, euler_ref, feasible, dist)


def _orientation_series(manifold: Any, theta: np.ndarray) -> np.ndarray:
    n = theta.shape[0]
    out = np.full((n, 3), np.nan)
    ori = getattr(manifold, "orientation", None)
    if ori is None:
        return out
    if getattr(ori, "is_constant", False):
        out[:] = np.asarray(ori.jet(np.zeros(theta.shape[1])).euler_zyx, dtype=np.float64)
        return out
    for j in range(n):
        if np.all(np.isfinite(theta[j])):
            out[j] = ori.jet(theta[j]).euler_zyx
    return out


def _matrices_from_euler(e: np.ndarray) -> np.ndarray:
    """R = Rz(φ) Ry(ϑ) Rx(ψ) for (n, 3) angles. Returns (n, 3, 3)."""
    return nb_matrices_from_euler(np.ascontiguousarray(e, dtype=np.float64).reshape(-1, 3))


def relative_euler_series(euler_ref: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """φ_ed = ZYX(R_dᵀ R_e) and the rotation angle of R_dᵀ R_e, per sample.

    Args:
        euler_ref: (n, 3) reference ZYX angles σ_r [rad] (R_d = R(σ_r)).
        R: (n, 3, 3) actual orientations R_e (tool to world).

    Returns:
        ``(phi_ed (n, 3) [rad], angle (n,) [rad])``; NaN rows where σ_r is NaN.
    """
    e = np.asarray(euler_ref, dtype=np.float64).reshape(-1, 3)
    R = np.asarray(R, dtype=np.float64).reshape(-1, 3, 3)
    if e.shape[0] != R.shape[0]:
        raise ConfigurationError(
            f"euler_ref has {e.shape[0]} rows and R {R.shape[0]}; they must match",
            name="R",
            value=R.shape,
        )
    Rd = _matrices_from_euler(e)
    M = np.einsum("nji,njk->nik", Rd, R)
    tr = np.clip((np.trace(M, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    return nb_euler_from_matrices(np.ascontiguousarray(M)), np.arccos(tr)


# ========================================================================== small pieces
def deviation_series(deviation: Any, t: np.ndarray) -> np.ndarray | None:
    """Δσ(t) of a :class:`~vfix.control.references.Deviation` at the times ``t`` (n,).

    Returns:
        (n, m) values [m], or None if ``deviation`` is not callable.
    """
    if deviation is None or not callable(deviation):
        return None
    t = np.asarray(t, dtype=np.float64).ravel()
    rows = [np.atleast_1d(np.asarray(deviation(float(ti)).value, dtype=np.float64)) for ti in t]
    if not rows:
        return np.zeros((0, int(getattr(deviation, "dim", 1))))
    return np.vstack(rows)


def sinusoid_tracking_error(
    t: np.ndarray,
    xi: np.ndarray,
    amplitude: float,
    frequency: float,
    phase: float = 0.0,
    offset: float = 0.0,
) -> dict[str, float]:
    """Tracking error of a transversal coordinate against ξ^p = offset + a sin(2πft + φ).

    Example 3 (Sec. V-C): ξ1^p = a_rp sin(2π f_rp t), a_rp = 20 mm, f_rp = 0.5 Hz.

    Args:
        t: (n,) times [s].
        xi: (n,) measured ξ [m] (plant truth).
        amplitude: a [m]. frequency: f [Hz]. phase: φ [rad]. offset: [m].

    Returns:
        ``rms``, ``max`` (of |ξ − ξ^p|) and ``mean`` (signed) [m] over the finite samples.
    """
    t = np.asarray(t, dtype=np.float64).ravel()
    xi = np.asarray(xi, dtype=np.float64).ravel()
    if t.shape != xi.shape:
        raise ConfigurationError(
            f"t {t.shape} and xi {xi.shape} must have the same shape", name="xi", value=xi.shape
        )
    ref = offset + amplitude * np.sin(2.0 * math.pi * frequency * t + phase)
    return _error_stats(xi - ref)


def _error_stats(err: np.ndarray) -> dict[str, float]:
    e = np.asarray(err, dtype=np.float64).ravel()
    e = e[np.isfinite(e)]
    if e.size == 0:
        return {"rms": math.nan, "max": math.nan, "mean": math.nan}
    return {
        "rms": float(np.sqrt(np.mean(e * e))),
        "max": float(np.max(np.abs(e))),
        "mean": float(np.mean(e)),
    }


def linear_fit(x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Least-squares line y ≈ slope·x + intercept and Pearson's r over the finite pairs.

    Returns:
        ``slope``, ``intercept``, ``r``, ``samples``, ``x_range`` (max − min of x); slope and r
        are NaN if x does not vary.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    out = {"slope": math.nan, "intercept": math.nan, "r": math.nan, "samples": int(x.size)}
    out["x_range"] = float(np.ptp(x)) if x.size else math.nan
    if x.size < 2:
        return out
    xm, ym = float(np.mean(x)), float(np.mean(y))
    dx, dy = x - xm, y - ym
    sxx, syy, sxy = float(dx @ dx), float(dy @ dy), float(dx @ dy)
    if not sxx > 0.0:
        return out
    slope = sxy / sxx
    out["slope"] = slope
    out["intercept"] = ym - slope * xm
    out["r"] = sxy / math.sqrt(sxx * syy) if syy > 0.0 else math.nan
    return out


def mode_statistics(log: Any) -> dict[str, Any]:
    """Time in each controller mode, number of switches and the visited sequence.

    Returns:
        ``time_in_mode`` {name: s}, ``switches`` int, ``sequence`` [names of consecutive runs]
        (at most 200 entries), ``names`` (index -> name).
    """
    mode = np.asarray(log.mode).astype(np.int64).ravel()
    names = list(getattr(log, "mode_names", []) or [])
    dt = float(log.dt)
    dt = dt if math.isfinite(dt) else 0.0

    def name(i: int) -> str:
        return names[i] if 0 <= i < len(names) else f"mode{i}"

    time_in: dict[str, float] = {}
    for value, count in zip(*np.unique(mode, return_counts=True), strict=True):
        time_in[name(int(value))] = float(count) * dt
    starts = np.flatnonzero(np.diff(mode)) + 1 if mode.size > 1 else np.zeros(0, int)
    seq = [name(int(mode[0]))] if mode.size else []
    seq += [name(int(mode[s])) for s in starts[:199]]
    return {
        "time_in_mode": time_in,
        "switches": int(starts.size),
        "sequence": seq,
        "names": [name(i) for i in range(max(len(names), int(mode.max()) + 1 if mode.size else 0))],
    }


def parse_segments(analysis: dict[str, Any]) -> list[tuple[str, float, float]]:
    """``analysis["segments"]`` as a list of (label, t0, t1) with t0 < t1 (empty if absent).

    Raises:
        ConfigurationError: an entry is not ``[label, t0, t1]`` with finite t0 < t1.
    """
    raw = (analysis or {}).get("segments", [])
    out = []
    for i, seg in enumerate(raw):
        if not (isinstance(seg, Sequence) and not isinstance(seg, str) and len(seg) == 3):
            raise ConfigurationError(
                f"analysis.segments[{i}] must be [label, t0, t1], got {seg!r}",
                name="analysis.segments",
                value=seg,
            )
        label, t0, t1 = str(seg[0]), float(seg[1]), float(seg[2])
        if not (math.isfinite(t0) and math.isfinite(t1) and t0 < t1):
            raise ConfigurationError(
                f"analysis.segments[{i}] needs finite t0 < t1 [s], got {seg!r}",
                name="analysis.segments",
                value=seg,
            )
        out.append((label, t0, t1))
    return out


def _window_from_analysis(analysis: dict[str, Any], key: str) -> tuple[float, float] | None:
    raw = (analysis or {}).get(key)
    if raw is None:
        return None
    if not (isinstance(raw, Sequence) and not isinstance(raw, str) and len(raw) == 2):
        raise ConfigurationError(
            f"analysis.{key} must be [t0, t1] in [s], got {raw!r}",
            name=f"analysis.{key}",
            value=raw,
        )
    t0, t1 = float(raw[0]), float(raw[1])
    if not t0 < t1:
        raise ConfigurationError(
            f"analysis.{key} needs t0 < t1, got {raw!r}", name=f"analysis.{key}", value=raw
        )
    return t0, t1


def _push_windows(built: Any, analysis: dict[str, Any]) -> list[tuple[float, float]] | None:
    """Windows [s] of the deliberate push: ``analysis.push_window``, else the scripted pushes."""
    window = _window_from_analysis(analysis, "push_window")
    if window is not None:
        return [window]
    op = getattr(built, "operator", None)
    ops = list(getattr(op, "operators", None) or ([op] if op is not None else []))
    out = []
    for o in ops:
        if type(o).__name__ == "ScriptedPush" and hasattr(o, "start") and hasattr(o, "duration"):
            out.append((float(o.start), float(o.start) + float(o.duration)))
    return out or None


def _push_mask(
    t: np.ndarray, normal_force: np.ndarray, windows: list[tuple[float, float]] | None
) -> np.ndarray:
    """Samples of the deliberate transversal push: in the windows, else |f_n| > max(5 N, ½ peak)."""
    if windows:
        mask = np.zeros(t.shape, dtype=bool)
        for t0, t1 in windows:
            mask |= (t >= t0) & (t <= t1)
        return mask
    fn = np.nan_to_num(np.asarray(normal_force, dtype=np.float64), nan=0.0)
    if fn.size == 0:
        return np.zeros(0, dtype=bool)
    return fn > max(5.0, 0.5 * float(np.max(fn)))


def _as2d(a: Any) -> np.ndarray | None:
    if a is None:
        return None
    arr = np.asarray(a, dtype=np.float64)
    return arr[:, None] if arr.ndim == 1 else arr.reshape(arr.shape[0], -1)


def _stats(x: np.ndarray) -> tuple[float, float]:
    x = np.asarray(x, dtype=np.float64).ravel()
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan
    return float(np.max(np.abs(x))), float(np.sqrt(np.mean(x * x)))


def _norm_rows(a: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum(np.asarray(a, dtype=np.float64) ** 2, axis=1))


def region_distances(region: Any, points: Any, times: Any = None) -> np.ndarray:
    """Signed distance [m] of points (e.g. the logged TRUE TCP positions) to a forbidden region.

    Uses ``region.signed_distances(points, times)`` (warm-started, time-aware for moving
    regions) if the region has it, else ``region.signed_distance(p)`` per point. Positive is
    feasible, negative forbidden, +inf where no patch bounds the point.

    Args:
        region: a :class:`vfix.fixtures.ForbiddenRegion` (or anything with ``signed_distance``).
        points: (N, 3) [m]. times: (N,) [s] or None (t = 0).

    Returns:
        (N,) [m].
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if hasattr(region, "signed_distances"):
        t = np.zeros(len(p)) if times is None else np.asarray(times, dtype=np.float64)
        return np.asarray(region.signed_distances(p, t), dtype=np.float64).reshape(-1)
    return np.array([float(region.signed_distance(q)) for q in p])


def region_depths(region: Any, points: Any, times: Any, signed: Any) -> np.ndarray:
    """Set penetration depth [m] of points (the logged TRUE TCP positions) into a forbidden
    region: ``region.penetration_depths`` (the distance to the feasible region as a set,
    :meth:`vfix.fixtures.ForbiddenRegion.penetration_depth`) if the region has it, else the
    per-face depth max(0, −d) of the signed distances ``signed`` (N,); 0 where no patch bounds
    a point.

    Returns:
        (N,) [m], >= 0.
    """
    d = np.asarray(signed, dtype=np.float64).reshape(-1)
    if hasattr(region, "penetration_depths"):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        t = np.zeros(len(p)) if times is None else np.asarray(times, dtype=np.float64)
        return np.asarray(region.penetration_depths(p, t, signed=d), dtype=np.float64)
    return np.where(np.isfinite(d), np.maximum(-d, 0.0), 0.0)


class _CachedDistance:
    """A signed-distance callable answering precomputed samples (one pass over the log)."""

    def __init__(self, fn: Callable[[np.ndarray], float], points: np.ndarray, values: Any):
        self.values = np.asarray(values, dtype=np.float64)
        self._lookup = {p.tobytes(): v for p, v in zip(points, self.values, strict=True)}
        self._fn = fn

    def __call__(self, p: np.ndarray) -> float:
        v = self._lookup.get(np.asarray(p, dtype=np.float64).tobytes())
        return float(self._fn(p)) if v is None else float(v)
