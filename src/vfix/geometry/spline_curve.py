"""C² cubic spline path through given points, chord-length parametrized (Example 2)."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from scipy.interpolate import CubicSpline

from vfix._validate import as_array
from vfix.errors import InvalidGeometry
from vfix.geometry import _curve_kernels as ck
from vfix.geometry.curve import KernelCurve

__all__ = ["CubicSplineCurve", "PiecewiseCubicCurve"]

BoundaryCondition = Literal["not-a-knot", "natural", "clamped"]


def _left_limits(knots: np.ndarray, c: np.ndarray, grid: np.ndarray, sub: int) -> np.ndarray:
    """σ..σ''' at the grid nodes as left limits (piece k−1 at knot k), (N+1, 4, 3)."""
    j = np.arange(len(grid))
    piece = np.maximum((j + sub - 1) // sub - 1, 0)
    t = (grid - knots[piece])[:, None]
    c0, c1, c2, c3 = (c[k, piece] for k in range(4))
    out = np.empty((len(grid), 4, 3))
    out[:, 0] = ((c0 * t + c1) * t + c2) * t + c3
    out[:, 1] = (3.0 * c0 * t + 2.0 * c1) * t + c2
    out[:, 2] = 6.0 * c0 * t + 2.0 * c1
    out[:, 3] = 6.0 * c0
    return out


def _min_speed(knots: np.ndarray, c: np.ndarray) -> tuple[float, float]:
    """Exact minimum of ‖σ'‖ over the spline: (min speed, θ where it occurs).

    Per piece ‖σ'(t)‖² is a quartic in the local t; its minimum is at an end or at a real
    root of the cubic derivative.
    """
    best, where = np.inf, float(knots[0])
    for i in range(len(knots) - 1):
        a, b, d = 3.0 * c[0, i], 2.0 * c[1, i], c[2, i]  # σ'(t) = a t² + b t + d
        # ‖σ'‖² = (a·a)t⁴ + 2(a·b)t³ + (b·b + 2a·d)t² + 2(b·d)t + d·d
        q = np.array([a @ a, 2 * (a @ b), b @ b + 2 * (a @ d), 2 * (b @ d), d @ d])
        dq = np.polyder(q)
        h = knots[i + 1] - knots[i]
        ts = [0.0, h]
        if np.any(dq != 0.0):
            ts += [float(r.real) for r in np.roots(dq) if abs(r.imag) < 1e-12 and 0 < r.real < h]
        for t in ts:
            s = float(np.sqrt(max(np.polyval(q, t), 0.0)))
            if s < best:
                best, where = s, float(knots[i] + t)
    return best, where


def _init_piecewise_cubic(
    curve: KernelCurve, knots: np.ndarray, coef: np.ndarray, sub: int, name: str
) -> None:
    """Compile a piecewise cubic σ (scipy ``PPoly`` layout: ``coef`` (4, m, 3) on ``knots``
    (m + 1,)) into the curve kernels, with the transport frame on ``sub`` steps per piece."""
    curve.knots = knots
    steps = np.linspace(0.0, 1.0, sub + 1)[:-1]
    grid = np.concatenate(
        [knots[:-1, None] + np.diff(knots)[:, None] * steps[None, :], knots[-1:, None]],
        axis=None,
    )
    curve._init_kernel(
        ck.KIND_SPLINE,
        np.zeros(15),
        length=float(knots[-1] - knots[0]),
        knots=knots,
        coef=coef,
        max_step=float(np.mean(np.diff(knots))),
        transport_grid=grid,
        transport_left=_left_limits(knots, coef, grid, sub),
        name=name,
    )


class CubicSplineCurve(KernelCurve):
    """Interpolating cubic spline σ(θ) through ``points`` (scipy ``CubicSpline``, C²).

    Knots θ_0 = 0, θ_{i+1} = θ_i + ‖p_{i+1} − p_i‖ (chord length, so θ approximates the arc
    length and ‖σ'‖ ≈ 1); domain [0, Σ chords]. ``closed=True`` adds the closing chord
    p_{n−1} → p_0 and uses periodic boundary conditions (a repeated first point at the end is
    accepted and dropped). σ, σ', σ'' are continuous; σ''' is piecewise constant, so the frame's
    second derivative (and the dynamic PFC's J̇̂q̇) jump at the knots.

    Frame: the generic parallel-transport frame of :mod:`vfix.geometry.curve` on a grid of
    ``subdivisions`` uniform steps per knot interval (initial-normal rule there: for a planar
    closed curve the outward in-plane normal). Arc length: 8-point Gauss-Legendre per grid
    interval. Closest point: safeguarded Newton (warm start) or a global search over the grid
    points followed by Newton from the best local minima (cold start), all compiled.

    Args:
        points: (n, 3) [m]; n >= 2 (open) or n >= 3 distinct (closed); consecutive points
            must differ.
        closed: closed (periodic) curve.
        bc_type: end conditions of an open spline: "not-a-knot" (default), "natural"
            (σ'' = 0 at the ends) or "clamped" (σ' at the ends = the unit direction of the first
            and last chord; scipy's σ' = 0 would not be regular).
        initial_normal: optional (3,) initial normal of the transport frame.
        subdivisions: transport-frame grid steps per knot interval (>= 2).
        orientation: σ_r: Orientation, 3 ZYX Euler angles [rad], or None.

    Raises:
        InvalidGeometry: bad shape, non-finite values, too few or duplicate consecutive points,
            a non-regular result (σ' = 0 somewhere), bad options.
    """

    def __init__(
        self,
        points: Any,
        closed: bool = False,
        *,
        bc_type: BoundaryCondition = "not-a-knot",
        initial_normal: Any = None,
        subdivisions: int = 16,
        orientation: Any = None,
    ) -> None:
        pts = as_array(points, "points", (None, 3), InvalidGeometry)
        closed = bool(closed)
        if closed and len(pts) > 1 and np.array_equal(pts[0], pts[-1]):
            pts = pts[:-1]
        n_min = 3 if closed else 2
        if len(pts) < n_min:
            raise InvalidGeometry(
                f"points must hold at least {n_min} points for a"
                f" {'closed' if closed else 'open'} spline, got {len(pts)}",
                name="points",
                value=points,
            )
        if bc_type not in ("not-a-knot", "natural", "clamped"):
            raise InvalidGeometry(
                "bc_type must be 'not-a-knot', 'natural' or 'clamped', got " + repr(bc_type),
                name="bc_type",
                value=bc_type,
            )
        if closed and bc_type != "not-a-knot":
            raise InvalidGeometry(
                f"bc_type does not apply to a closed (periodic) spline, got {bc_type!r}",
                name="bc_type",
                value=bc_type,
            )
        if int(subdivisions) != subdivisions or int(subdivisions) < 2:
            raise InvalidGeometry(
                f"subdivisions must be an integer >= 2, got {subdivisions!r}",
                name="subdivisions",
                value=subdivisions,
            )
        sub = int(subdivisions)
        ext = np.vstack([pts, pts[:1]]) if closed else pts
        chords = np.linalg.norm(np.diff(ext, axis=0), axis=1)
        total = float(np.sum(chords))
        bad = np.flatnonzero(chords <= 1e-10 * max(total, 1e-300))
        if bad.size:
            i = int(bad[0])
            j = (i + 1) % len(pts)
            raise InvalidGeometry(
                f"points must not repeat consecutively: points[{i}] and points[{j}] coincide"
                f" ({ext[i].tolist()})",
                name="points",
                value=points,
            )
        knots = np.concatenate([[0.0], np.cumsum(chords)])
        bc = "periodic" if closed else bc_type
        if bc == "clamped":
            # scipy's "clamped" means σ' = 0 at the ends: non-regular; use chord tangents
            t0 = (ext[1] - ext[0]) / chords[0]
            t1 = (ext[-1] - ext[-2]) / chords[-1]
            bc = ((1, t0), (1, t1))
        spline = CubicSpline(knots, ext, axis=0, bc_type=bc)
        vmin, at = _min_speed(knots, spline.c)
        if not vmin > 1e-6:  # chord-length parametrization: ‖σ'‖ ≈ 1
            raise InvalidGeometry(
                f"points: the spline through them is not regular (min ‖σ'‖ = {vmin:.3g} at "
                f"θ = {at:.6g}); move or remove points so that the curve has no cusp",
                name="points",
                value=points,
            )
        super().__init__(
            (0.0, float(knots[-1])), closed, orientation=orientation, initial_normal=initial_normal
        )
        self.points = pts
        _init_piecewise_cubic(self, knots, spline.c, sub, "points")

    def __repr__(self) -> str:
        return f"CubicSplineCurve({len(self.points)} points, closed={self.closed})"


class PiecewiseCubicCurve(KernelCurve):
    """A C² piecewise cubic σ(θ) given by its polynomial pieces (scipy ``PPoly`` layout).

    The curve behind :func:`vfix.geometry.fit_curve` (a smoothing B-spline converted to its
    pieces) and the general form of :class:`CubicSplineCurve`: the same compiled evaluation,
    transport frame, arc length and projection. On piece i, with t = θ − knots[i],

        σ(θ) = coef[0, i] t³ + coef[1, i] t² + coef[2, i] t + coef[3, i].

    Args:
        knots: breakpoints (m + 1,), strictly increasing; the domain is [knots[0], knots[-1]].
        coef: (4, m, 3) polynomial coefficients per piece [m/θ^(3−k)].
        closed: periodic curve (σ and its first two derivatives must agree at the two ends).
        initial_normal: optional (3,) initial normal of the transport frame.
        subdivisions: transport-frame grid steps per piece (>= 2).
        orientation: σ_r: Orientation, 3 ZYX Euler angles [rad], or None.

    Raises:
        InvalidGeometry: bad shapes, non-increasing knots, non-finite values, a closed curve
            whose ends do not meet, or a non-regular curve (σ' = 0 somewhere).
    """

    def __init__(
        self,
        knots: Any,
        coef: Any,
        closed: bool = False,
        *,
        initial_normal: Any = None,
        subdivisions: int = 8,
        orientation: Any = None,
    ) -> None:
        x = as_array(knots, "knots", (None,), InvalidGeometry)
        c = np.ascontiguousarray(np.asarray(coef, dtype=np.float64))
        if len(x) < 2 or c.shape != (4, len(x) - 1, 3):
            raise InvalidGeometry(
                f"coef must have shape (4, len(knots) - 1, 3) = (4, {max(len(x) - 1, 0)}, 3) "
                f"with at least 2 knots, got {c.shape}",
                name="coef",
                value=coef,
            )
        if not np.all(np.isfinite(c)):
            raise InvalidGeometry("coef must be finite", name="coef", value=coef)
        if not np.all(np.diff(x) > 0.0):
            i = int(np.argmax(~(np.diff(x) > 0.0)))
            raise InvalidGeometry(
                f"knots must be strictly increasing, got knots[{i}] = {x[i]!r} >= "
                f"knots[{i + 1}] = {x[i + 1]!r}",
                name="knots",
                value=knots,
            )
        if int(subdivisions) != subdivisions or int(subdivisions) < 2:
            raise InvalidGeometry(
                f"subdivisions must be an integer >= 2, got {subdivisions!r}",
                name="subdivisions",
                value=subdivisions,
            )
        closed = bool(closed)
        if closed:
            h = x[-1] - x[-2]
            c0, c1, c2, c3 = c[:, -1]  # σ, σ', σ'' at the right end of the last piece
            end = np.array(
                [
                    ((c0 * h + c1) * h + c2) * h + c3,
                    (3 * c0 * h + 2 * c1) * h + c2,
                    6 * c0 * h + 2 * c1,
                ]
            )
            start = c[[3, 2, 1], 0] * np.array([1.0, 1.0, 2.0])[:, None]
            scale = np.array([1.0, 1.0 / h, 1.0 / h**2]) * max(
                float(np.ptp(c[3], axis=0).max()), 1e-9
            )
            gap = np.max(np.abs(end - start), axis=1) / scale
            if not np.all(gap < 1e-6):
                raise InvalidGeometry(
                    f"a closed curve's ends must meet with equal σ, σ', σ'' (relative gaps "
                    f"{gap.tolist()}); use a periodic spline or closed=False",
                    name="coef",
                    value=coef,
                )
        vmin, at = _min_speed(x, c)
        span = float(x[-1] - x[0])
        size = max(float(np.ptp(c[3], axis=0).max()), 1e-300)
        if not vmin > 1e-9 * size / span:
            raise InvalidGeometry(
                f"the piecewise cubic is not regular (min ‖σ'‖ = {vmin:.3g} at θ = {at:.6g})",
                name="coef",
                value=coef,
            )
        super().__init__(
            (float(x[0]), float(x[-1])),
            closed,
            orientation=orientation,
            initial_normal=initial_normal,
        )
        self.coef = c
        _init_piecewise_cubic(self, x, c, int(subdivisions), "coef")

    def __repr__(self) -> str:
        return f"PiecewiseCubicCurve({len(self.knots) - 1} pieces, closed={self.closed})"
