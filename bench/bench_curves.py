"""Benchmark: closest-point projection and PFC path coordinates per curve type.

Prints µs per call for a warm-started ``closest_point`` (the 1 kHz tracking case: the point
moves ~0.3 mm per sample and θ0 is the previous θ*), a cold start (global search), and
``PathCoordinates.update`` (projection + arc length + E_p, Ĵ_p, J̇̂_p q̇ with a 6×6 J).

Times are per call, best of 40 runs, measured in process CPU time (``time.process_time``) so
that other jobs on the machine do not inflate them.

Run:  python bench/bench_curves.py
"""

from __future__ import annotations

import math
import time

import numpy as np

from vfix.control.path_coordinates import PathCoordinates
from vfix.geometry import _curve_kernels as ck
from vfix.geometry.circle import Circle
from vfix.geometry.curve import Curve
from vfix.geometry.helix import Helix
from vfix.geometry.line import Line
from vfix.geometry.spline_curve import CubicSplineCurve


def curves() -> dict[str, Curve]:
    t = np.linspace(0.0, 2 * np.pi, 11)[:-1]
    r = 0.2 + 0.05 * np.cos(2 * t)
    loop = np.c_[0.9 + r * np.cos(t), r * np.sin(t), 1.0 + 0.04 * np.sin(3 * t)]
    path = np.array(
        [
            [0.80, -0.20, 0.90],
            [0.90, -0.10, 1.00],
            [1.00, 0.05, 0.95],
            [0.95, 0.20, 1.05],
            [1.05, 0.30, 1.10],
            [1.10, 0.25, 0.90],
        ]
    )
    return {
        "Line": Line([0.8, -0.1, 0.9], [1.1, 0.2, 1.0]),
        "Circle": Circle([0.83, 0.0, 0.9], 0.15),
        "Helix": Helix([0.9, 0.0, 0.8], 0.12, 0.05, 2.5),
        "CubicSpline (6 pts)": CubicSplineCurve(path),
        "CubicSpline closed (10 pts)": CubicSplineCurve(loop, closed=True),
    }


def trajectory(c: Curve, n: int) -> np.ndarray:
    lo, hi = c.domain[0]
    th = np.linspace(lo + 0.1 * (hi - lo), lo + 0.9 * (hi - lo), n)
    rng = np.random.default_rng(0)
    pts = np.array([c.point_at(x) + c.frame(x) @ [0.0, 0.01, 0.005] for x in th])
    return pts + rng.normal(scale=1e-5, size=pts.shape)


def per_call_us(fn, n: int) -> float:
    """Best of 40 runs, in CPU time of this process (robust when other jobs share the CPU)."""
    best = math.inf
    for _ in range(40):
        t0 = time.process_time()
        fn(n)
        best = min(best, (time.process_time() - t0) / n * 1e6)
    return best


def main() -> None:
    n = 2000
    rows = []
    J = np.random.default_rng(1).normal(size=(6, 6))
    ydot = np.r_[0.1, 0.05, -0.02, 0.0, 0.0, 0.0]
    jdq = np.zeros(6)
    for name, c in curves().items():
        pts = trajectory(c, n)
        theta = [c.closest_point(pts[0]).theta]

        def warm(k: int, c=c, pts=pts, theta=theta) -> None:
            t = theta[0]
            for i in range(k):
                t = c.closest_point(pts[i % n], t).theta

        def cold(k: int, c=c, pts=pts) -> None:
            for i in range(k):
                c.closest_point(pts[i % n])

        pc = PathCoordinates(c, 1e-3)

        def coords(k: int, pc=pc, pts=pts) -> None:
            pc.reset()
            for i in range(k):
                pc.update(pts[i % n], ydot, J, jdq)

        warm(10), cold(10), coords(10)  # compile / warm caches
        rows.append(
            (name, per_call_us(warm, 500), per_call_us(cold, 200), per_call_us(coords, 500))
        )
    ref_y = np.zeros(3)
    empty_call = per_call_us(lambda k: [ck.locate(ref_y, 0.5) for _ in range(k)], n)
    alloc = per_call_us(lambda k: [np.empty((3, 3)) for _ in range(k)], n)
    print(
        f"machine reference: empty numba call {empty_call:.2f} µs, np.empty((3, 3)) {alloc:.2f} µs"
        " (typically ~0.2 and ~0.1 µs on an idle machine)"
    )
    head = f"{'curve':<30}{'warm closest_point':>20}{'cold start':>14}{'PathCoords.update':>20}"
    print(head)
    print("-" * len(head))
    for name, w, cs, u in rows:
        print(f"{name:<30}{w:>17.2f} µs{cs:>11.2f} µs{u:>17.2f} µs")


if __name__ == "__main__":
    main()
