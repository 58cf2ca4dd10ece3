"""C² cubic spline path through given points, chord-length parametrized (Example 2)."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from scipy.interpolate import CubicSpline

from vfix._validate import as_array
from vfix.errors import InvalidGeometry
from vfix.geometry import _curve_kernels as ck
from vfix.geometry.curve import KernelCurve

__all__ = ["CubicSplineCurve"]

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
        self.knots = knots
        steps = np.linspace(0.0, 1.0, sub + 1)[:-1]
        grid = np.concatenate(
            [knots[:-1, None] + np.diff(knots)[:, None] * steps[None, :], knots[-1:, None]],
            axis=None,
        )
        self._init_kernel(
            ck.KIND_SPLINE,
            np.zeros(15),
            length=total,
            knots=knots,
            coef=spline.c,
            max_step=float(np.mean(chords)),
            transport_grid=grid,
            transport_left=_left_limits(knots, spline.c, grid, sub),
            name="points",
        )

    def __repr__(self) -> str:
        return f"CubicSplineCurve({len(self.points)} points, closed={self.closed})"
