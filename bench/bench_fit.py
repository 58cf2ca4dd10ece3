"""Benchmark: fitting manifolds to data, and projection on the fitted ones.

1. Fit time for 10k and 100k noisy points (σ = 0.1 mm, 2 % outliers): ``fit_surface`` (a
   saddle patch), ``fit_curve`` (a helix seam), ``fit_plane``/``fit_sphere``/``fit_cylinder``.
   Target: ≤ 2 s for 100k points.
2. Accuracy against the known truth: RMS and max distance of the fitted manifold from the true
   one over the supported domain (noise σ = 0.1 mm, uneven density, a hole, 2 % outliers;
   the setups of tests/test_fit.py, 6000 points per surface, 2000 per seam).
3. Closest-point projection, warm (θ0 = the previous θ*, a path 7 mm off the manifold) and
   cold (global search), on the fitted patches next to analytic surfaces and the B-spline
   surfaces of bench_surfaces. Target: cold ≤ 200 µs on a 12 × 12 patch.

Times in process CPU time (``time.process_time``: other jobs on the machine do not inflate
them), best of a few repetitions.

Run:  python bench/bench_fit.py
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

# the fits' dense algebra is small (≤ 203 × 203): one BLAS thread is fastest, and on a loaded
# machine a second one spins on the other core and inflates the CPU time ~10x
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from vfix import geometry as g

SIGMA = 1e-4


def corrupt(rng: np.random.Generator, P: np.ndarray) -> np.ndarray:
    P = P + rng.normal(0.0, SIGMA, P.shape)
    out = rng.random(len(P)) < 0.02
    d = rng.normal(size=(int(out.sum()), 3))
    P[out] += d / np.linalg.norm(d, axis=1)[:, None] * rng.uniform(1e-3, 5e-3, (len(d), 1))
    return P


def cpu(fn, reps: int) -> tuple[float, object]:
    best, out = math.inf, None
    for _ in range(reps):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def saddle(n: int, rng: np.random.Generator) -> np.ndarray:
    a, b = rng.random(n), rng.random(n)
    x, y = 0.2 * a - 0.1, 0.2 * b - 0.1
    return corrupt(rng, np.column_stack([0.85 + x, y, 0.8 + (x**2 - y**2) / 0.6]))


def helix(n: int, rng: np.random.Generator) -> np.ndarray:
    t = np.sort(rng.uniform(0, 5 * np.pi, n))
    P = np.column_stack([0.9 + 0.08 * np.cos(t), 0.08 * np.sin(t), 0.8 + 0.03 * t / (2 * np.pi)])
    return corrupt(rng, P)


def cylinder(n: int, rng: np.random.Generator) -> np.ndarray:
    a, b = rng.random(n), rng.random(n)
    ang = -np.pi / 3 + 2 * np.pi / 3 * a
    return corrupt(
        rng, np.column_stack([0.9 + 0.08 * np.cos(ang), 0.08 * np.sin(ang), 0.7 + 0.2 * b])
    )


def sphere(n: int, rng: np.random.Generator) -> np.ndarray:
    a, b = rng.random(n), rng.random(n)
    lam, ph = -0.5 + b, -1 + 2 * a
    S = np.column_stack([np.cos(lam) * np.cos(ph), np.cos(lam) * np.sin(ph), np.sin(lam)])
    return corrupt(rng, np.array([0.9, 0.0, 0.7]) + 0.1 * S)


def plane(n: int, rng: np.random.Generator) -> np.ndarray:
    a, b = rng.random(n), rng.random(n)
    return corrupt(rng, np.column_stack([0.7 + 0.3 * a, -0.1 + 0.2 * b, 0.75 + 0.05 * a]))


def fit_times() -> dict[str, object]:
    rng = np.random.default_rng(0)
    cases = [
        ("fit_surface (saddle)", saddle, g.fit_surface),
        ("fit_curve (helix seam)", helix, g.fit_curve),
        ("fit_plane", plane, g.fit_plane),
        ("fit_sphere", sphere, g.fit_sphere),
        ("fit_cylinder", cylinder, g.fit_cylinder),
    ]
    g.fit_surface(saddle(2000, rng))  # imports, compiled kernels
    g.fit_curve(helix(2000, rng))
    fitted: dict[str, object] = {}
    print(f"{'fit':<26}{'10k points [s]':>16}{'100k points [s]':>17}   result (100k)")
    print("-" * 100)
    for name, make, fn in cases:
        row = []
        for n in (10_000, 100_000):
            P = make(n, rng)
            t, m = cpu(lambda P=P, fn=fn: fn(P), 2 if n == 10_000 else 1)
            row.append(t)
            fitted[f"{name} {n // 1000}k"] = m
        print(f"{name:<26}{row[0]:>16.3f}{row[1]:>17.3f}   {m!r}"[:140])
    return fitted


def accuracy() -> None:
    import test_fit as T  # noqa: N812 - the test module of the same setups

    print()
    print(f"{'accuracy vs truth':<26}{'RMS [mm]':>10}{'max [mm]':>10}{'samples':>9}"
          f"{'hole max [mm]':>15}   fit report")  # fmt: skip
    print("-" * 100)
    rng = np.random.default_rng(1)
    t = np.sort(5 * np.pi * rng.random(2200) ** 1.3)
    t = t[(t < T.HOLE[0]) | (t > T.HOLE[1])][:2000]
    c = g.fit_curve(T._corrupt(rng, T._helix(t))[0])
    tt = np.linspace(t.min(), t.max(), 600)
    gap = np.min(np.abs(tt[:, None] - t[None, :]), axis=1) * T.R_H
    d = np.array([c.closest_point(y).distance for y in T._helix(tt[gap < 1e-3])])
    dh = np.array([c.closest_point(y).distance for y in T._helix(tt[gap >= 1e-3])])
    print(f"{'helix seam (curve)':<26}{1e3 * np.sqrt(np.mean(d**2)):>10.4f}{1e3 * d.max():>10.4f}"
          f"{len(d):>9}{1e3 * dh.max():>15.4f}   {c.fit_report.summary()}")  # fmt: skip
    from scipy.spatial import cKDTree

    for shape in (T._saddle, T._cylinder_section, T._sphere_cap):
        rng = np.random.default_rng(3)
        a, b = T._params(rng, 6000)
        truth = shape(a, b)
        s = g.fit_surface(T._corrupt(rng, truth)[0])
        a2, b2 = rng.random(4000) ** 1.4, rng.random(4000)
        Q = shape(a2, b2)
        near = cKDTree(truth).query(Q)[0] < 2e-3
        d, dh = [], [0.0]
        for y, nr in zip(Q[:800], near[:800], strict=True):
            pr = s.closest_point(y)
            if pr.feasible:
                (d if nr else dh).append(abs(pr.distance))
        d = np.array(d)
        print(f"{shape.__name__.strip('_') + ' (surface)':<26}{1e3 * np.sqrt(np.mean(d**2)):>10.4f}"
              f"{1e3 * d.max():>10.4f}{len(d):>9}{1e3 * max(dh):>15.4f}   "
              f"{s.fit_report.summary()}")  # fmt: skip


def projection(fitted: dict[str, object]) -> None:
    def bspline(n: int) -> g.BSplineSurface:
        P = np.zeros((n, n, 3))
        for i in range(n):
            for j in range(n):
                P[i, j] = [0.7 + 0.4 * i / (n - 1), -0.2 + 0.4 * j / (n - 1),
                           0.9 + 0.03 * math.sin(1.3 * i) * math.cos(0.9 * j)]  # fmt: skip
        return g.BSplineSurface(P)

    surfaces = {
        "Plane (analytic)": g.Plane([0.9, 0.0, 0.7], [0.1, 0.0, 1.0]),
        "Sphere (analytic)": g.Sphere([0.9, 0.0, 1.0], 0.3),
        "Cylinder (analytic)": g.Cylinder([0.9, 0.0, 0.7], [0.0, 0.0, 1.0], 0.2, 0.4),
        "Paraboloid.paper (36)": g.Paraboloid.paper(),
        "GraphSurface.polynomial (36)": g.GraphSurface.paper_paraboloid(polynomial=True),
        "RevolutionSurface spline": g.RevolutionSurface(
            np.column_stack(
                [np.linspace(0, 0.4, 12), 0.2 + 0.04 * np.sin(6 * np.linspace(0, 0.4, 12))]
            ),
            [0.9, 0.0, 0.7],
            [0, 0, 1],
        ),
        "BSplineSurface 8x8": bspline(8),
        "BSplineSurface 12x12": bspline(12),
        "BSplineSurface 15x15 (12x12 patches)": bspline(15),
    }
    for key, m in fitted.items():
        if getattr(m, "k", 0) == 2 and key.startswith("fit_surface"):
            nu, nv = m.control_points.shape[:2]
            surfaces[f"fitted saddle {key.split()[-1]} ({nu}x{nv})"] = m
    curves = {"Helix (analytic)": g.Helix([0.9, 0.0, 0.8], 0.08, 0.03, 2.5)}
    for key, m in fitted.items():
        if getattr(m, "k", 0) == 1:
            curves[f"fitted seam {key.split()[-1]} ({len(m.knots) - 1} pieces)"] = m
    print()
    print(f"{'projection':<40}{'warm [us]':>11}{'cold [us]':>11}")
    print("-" * 62)
    for name, m in {**surfaces, **curves}.items():
        n = 400
        dom = np.array(m.domain, dtype=float)
        dom = np.where(np.isfinite(dom), dom, np.sign(dom) * 0.1)
        pts = []
        for s in np.linspace(0.1, 0.9, n):
            if m.k == 1:
                th = float(dom[0, 0] + s * (dom[0, 1] - dom[0, 0]))
                F = np.asarray(m.frame_jet(th))[0]
                pts.append(m.point_at(th) + 0.007 * F[:, 1])
            else:
                th = dom[:, 0] + np.array([s, 0.3 + 0.4 * s]) * (dom[:, 1] - dom[:, 0])
                pts.append(m.point_at(th) + 0.007 * m.normal_at(th))
        th0 = m.closest_point(pts[0]).theta

        def warm(m=m, pts=pts, th0=th0) -> None:
            th = th0
            for y in pts:
                th = m.closest_point(y, th).theta

        def cold(m=m, pts=pts) -> None:
            for y in pts[::4]:
                m.closest_point(y)

        tw, _ = cpu(warm, 5)
        tc, _ = cpu(cold, 5)
        print(f"{name:<40}{1e6 * tw / n:>11.1f}{1e6 * tc / (n // 4):>11.1f}")


def main() -> None:
    fitted = fit_times()
    accuracy()
    projection(fitted)


if __name__ == "__main__":
    main()
