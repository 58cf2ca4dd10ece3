"""The compiled projection of a surface given by Python callables (geometry._py_surface).

Properties: the callback path finds the same closest point as the compiled polynomial form of
the same surface; an exception of a user function propagates with its type; a user function
that itself projects another Python surface (re-entrancy) leaves both projections correct;
concurrent threads each project their own surface.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

from vfix.geometry import GraphSurface

A = 12.5  # the paper's paraboloid (36): z = 12.5 (θ1² + θ2²)


def _graph(f=None) -> GraphSurface:
    def f0(x: float, y: float) -> float:
        return A * (x * x + y * y)

    def df(x: float, y: float) -> tuple[float, float]:
        return 2.0 * A * x, 2.0 * A * y

    def d2f(x: float, y: float) -> tuple[tuple[float, float], tuple[float, float]]:
        return (2.0 * A, 0.0), (0.0, 2.0 * A)

    def d3f(x: float, y: float) -> np.ndarray:
        return np.zeros((2, 2, 2))

    return GraphSurface(f or f0, df, d2f, d3f, origin=(0.83, 0.0, 0.6))


def _points(n: int) -> np.ndarray:
    rng = np.random.default_rng(3)
    th = rng.uniform(-0.08, 0.08, (n, 2))
    poly = GraphSurface.paper_paraboloid(polynomial=True)
    return np.array([poly.point_at(t) + 0.004 * poly.normal_at(t) for t in th])


def test_callback_projection_matches_compiled_polynomial() -> None:
    cb, poly = _graph(), GraphSurface.paper_paraboloid(polynomial=True)
    th0 = np.array([0.01, -0.01])
    for y in _points(40):
        a, b = cb.closest_point(y, th0), poly.closest_point(y, th0)
        assert np.allclose(a.theta, b.theta, atol=1e-10)
        assert a.distance == pytest.approx(b.distance, abs=1e-12)
        assert a.feasible == b.feasible


def test_user_function_exception_propagates() -> None:
    class Boom(RuntimeError):
        pass

    def f(x: float, y: float) -> float:
        raise Boom(f"f failed at {x}, {y}")

    with pytest.raises(Boom, match="f failed"):
        _graph(f).closest_point(np.array([0.85, 0.0, 0.7]), np.array([0.0, 0.0]))
    # the next projection of another surface is not affected
    p = _graph().closest_point(np.array([0.85, 0.0, 0.7]), np.array([0.0, 0.0]))
    assert np.all(np.isfinite(p.theta))


def test_reentrant_projection_inside_a_user_function() -> None:
    inner = _graph()
    y_in = np.array([0.86, 0.01, 0.64])
    expected_inner = inner.closest_point(y_in, np.array([0.0, 0.0])).theta.copy()
    seen: list[np.ndarray] = []

    def f(x: float, y: float) -> float:
        seen.append(inner.closest_point(y_in, np.array([0.0, 0.0])).theta.copy())
        return A * (x * x + y * y)

    outer = _graph(f)
    ref = _graph()
    y = np.array([0.84, -0.02, 0.65])
    got = outer.closest_point(y, np.array([0.01, 0.01]))
    want = ref.closest_point(y, np.array([0.01, 0.01]))
    assert seen, "the user function was called"
    assert all(np.array_equal(s, expected_inner) for s in seen)
    assert np.array_equal(got.theta, want.theta)
    assert got.distance == want.distance


def test_threads_project_their_own_surfaces() -> None:
    surfaces = [_graph(), GraphSurface(
        lambda x, y: 2.0 * A * (x * x + y * y),
        lambda x, y: (4.0 * A * x, 4.0 * A * y),
        lambda x, y: ((4.0 * A, 0.0), (0.0, 4.0 * A)),
        lambda x, y: np.zeros((2, 2, 2)),
        origin=(0.83, 0.0, 0.6),
    )]  # fmt: skip
    pts = _points(60)
    th0 = np.array([0.0, 0.0])
    want = [[s.closest_point(y, th0).theta.copy() for y in pts] for s in surfaces]
    got: list[list[np.ndarray]] = [[], []]

    def run(k: int) -> None:
        for y in pts:
            got[k].append(surfaces[k].closest_point(y, th0).theta.copy())

    threads = [threading.Thread(target=run, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(2):
        assert all(np.array_equal(a, b) for a, b in zip(got[k], want[k], strict=True))
