"""Benchmark: closest-point projection and SFC surface coordinates per surface type.

Prints µs per call for a warm-started ``closest_point`` (the 1 kHz tracking case: the point
moves ~0.1 mm per sample along a smooth path near the surface and θ0 is the previous θ*), a
cold start (global search, ``theta0=None``), and ``SurfaceCoordinates.update`` (warm projection
+ η, ξ1, E_s, Ĵ_s, J̇̂_s q̇ with a 6×6 J).

Times are per call, best of 7 runs, measured in process CPU time (``time.process_time``) so that
other jobs on the machine do not inflate them.

Run:  python bench/bench_surfaces.py
"""

from __future__ import annotations

import math
import time

import numpy as np

from vfix.control.surface_coordinates import SurfaceCoordinates
from vfix.geometry import (
    BSplineSurface,
    Cylinder,
    GraphSurface,
    Paraboloid,
    Plane,
    RevolutionSurface,
    Sphere,
    Surface,
)


def surfaces() -> dict[str, Surface]:
    P = np.zeros((10, 10, 3))
    for i in range(10):
        for j in range(10):
            P[i, j] = [0.7 + 0.05 * i, -0.25 + 0.05 * j, 0.9 + 0.03 * math.sin(i) * math.cos(j)]
    zs = np.linspace(0.0, 0.4, 12)

    def prof(z: float) -> tuple[float, float, float, float]:
        s, c = math.sin(6.0 * z), math.cos(6.0 * z)
        return 0.2 + 0.04 * s, 0.24 * c, -1.44 * s, -8.64 * c

    return {
        "Plane": Plane([0.9, 0.0, 0.7], [0.1, 0.0, 1.0]),
        "Sphere": Sphere([0.9, 0.0, 1.0], 0.3),
        "Cylinder (h 0.4)": Cylinder([0.9, 0.0, 0.7], [0.0, 0.0, 1.0], 0.2, 0.4),
        "Paraboloid.paper (36)": Paraboloid.paper(),
        "GraphSurface.polynomial (36)": GraphSurface.paper_paraboloid(polynomial=True),
        "GraphSurface callables (36)": GraphSurface.paper_paraboloid(),
        "RevolutionSurface spline": RevolutionSurface(
            np.column_stack([zs, 0.2 + 0.04 * np.sin(6 * zs)]), [0.9, 0.0, 0.7], [0, 0, 1]
        ),
        "RevolutionSurface callable": RevolutionSurface(
            prof, [0.9, 0.0, 0.7], [0, 0, 1], z_range=(0.0, 0.4)
        ),
        "BSplineSurface 10x10": BSplineSurface(P),
    }


def trajectory(s: Surface, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n samples at 1 kHz of a path 5 mm off the surface, and their velocities."""
    box = s._finite_box(0.1)
    lo = box[:, 0] + 0.3 * (box[:, 1] - box[:, 0])
    hi = box[:, 1] - 0.3 * (box[:, 1] - box[:, 0])
    t = np.linspace(0.0, 1.0, n)[:, None]
    th = lo + (hi - lo) * 0.5 * (1.0 - np.cos(np.pi * t)) * np.array([1.0, 0.7])
    pts = np.array([s.point_at(x) + 0.005 * s.normal_at(x) for x in th])
    vel = np.gradient(pts, 1e-3, axis=0)
    return pts, vel


def per_call_us(fn, n: int, repeat: int = 7) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best / n * 1e6


def bench(name: str, s: Surface) -> tuple[float, float, float]:
    n = 1000
    pts, vel = trajectory(s, n)
    th0 = s.closest_point(pts[0]).theta

    def warm() -> None:
        th = th0
        for y in pts:
            th = s.closest_point(y, th).theta

    n_cold = 50 if s._kind >= 0 else 20
    cold_pts = pts[:: n // n_cold][:n_cold]

    def cold() -> None:
        for y in cold_pts:
            s.closest_point(y)

    J = np.eye(6)
    jdq = np.zeros(6)
    ydots = np.hstack([vel, np.zeros((n, 3))])
    sc = SurfaceCoordinates(s, 1e-3)

    def coords() -> None:
        sc.reset(theta0=th0)
        for y, yd in zip(pts, ydots, strict=True):
            sc.update(y, yd, J, jdq)

    warm()
    cold()
    coords()  # warm-up (numba cache load, KD-tree build)
    return per_call_us(warm, n), per_call_us(cold, len(cold_pts), 3), per_call_us(coords, n)


def main() -> None:
    rows = [(name, *bench(name, s)) for name, s in surfaces().items()]
    w = max(len(r[0]) for r in rows)
    print(f"{'surface':<{w}}  {'warm proj [us]':>14}  {'cold proj [us]':>14}  {'coords [us]':>11}")
    print("-" * (w + 45))
    for name, tw, tc, tu in rows:
        print(f"{name:<{w}}  {tw:14.2f}  {tc:14.1f}  {tu:11.2f}")
    print("\ncoords = SurfaceCoordinates.update (warm projection + η, ξ1, E_s, Ĵ_s, J̇̂_s q̇), 6x6 J")


if __name__ == "__main__":
    main()
