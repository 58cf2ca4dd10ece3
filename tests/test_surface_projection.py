"""Closest-point projection (4): closed forms, brute-force global comparison, feasibility (6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.errors import ConfigurationError
from vfix.geometry import (
    BSplineSurface,
    Cylinder,
    GraphSurface,
    Paraboloid,
    Plane,
    RevolutionSurface,
    Sphere,
    Surface,
    SurfaceJet,
)
from vfix.geometry import _surface_kernels as kern

N_POINTS = 1000


def _wavy_bspline() -> BSplineSurface:
    P = np.zeros((8, 7, 3))
    for i in range(8):
        for j in range(7):
            P[i, j] = [0.8 + 0.05 * i, -0.15 + 0.05 * j, 0.9 + 0.02 * math.sin(1.7 * i + j)]
    return BSplineSurface(P)


def _revolution() -> RevolutionSurface:
    zs = np.linspace(0.0, 0.4, 11)
    return RevolutionSurface(
        np.column_stack([zs, 0.2 + 0.04 * np.sin(6.0 * zs)]), [0.9, 0.0, 0.7], [0.0, 0.1, 1.0]
    )


def _brute_force(s, ys: np.ndarray, box: np.ndarray, n: int = 121, levels: int = 40):
    """Dense grid over ``box`` then 5 × 5 zoom grids halving around the best sample."""
    a = np.linspace(box[0, 0], box[0, 1], n)
    b = np.linspace(box[1, 0], box[1, 1], n)
    A, B = np.meshgrid(a, b, indexing="ij")
    grid = np.column_stack([A.ravel(), B.ravel()])
    pts = s.points(grid)
    best = np.empty((len(ys), 2))
    for k, y in enumerate(ys):
        best[k] = grid[np.argmin(np.sum((pts - y) ** 2, axis=1))]
    hw = 2.0 * (box[:, 1] - box[:, 0]) / (n - 1)
    off = np.linspace(-1.0, 1.0, 5)
    O1, O2 = np.meshgrid(off, off, indexing="ij")
    offs = np.column_stack([O1.ravel(), O2.ravel()])
    lo, hi = s.domain[:, 0], s.domain[:, 1]
    for _ in range(levels):
        cand = best[:, None, :] + offs[None, :, :] * hw
        for i in range(2):
            if not s.closed[i]:
                cand[:, :, i] = np.clip(cand[:, :, i], lo[i], hi[i])
        cp = s.points(cand.reshape(-1, 2)).reshape(len(ys), -1, 3)
        d2 = np.sum((cp - ys[:, None, :]) ** 2, axis=2)
        best = cand[np.arange(len(ys)), np.argmin(d2, axis=1)]
        hw = hw / 2.0
    dist = np.linalg.norm(s.points(best) - ys, axis=1)
    return best, dist


def _near_points(s, n, rng, margin, xi_lo, xi_hi):
    box = s._finite_box(0.2)
    lo = box[:, 0] + margin * (box[:, 1] - box[:, 0])
    hi = box[:, 1] - margin * (box[:, 1] - box[:, 0])
    th = rng.uniform(lo, hi, size=(n, 2))
    xi = rng.uniform(xi_lo, xi_hi, size=n)
    ys = np.array([s.point_at(t) + x * s.normal_at(t) for t, x in zip(th, xi, strict=True)])
    return th, ys


CASES = {
    # name: (factory, brute-force box, margin, xi range): points in the feasible neighbourhood
    "bspline": (_wavy_bspline, np.array([[0.0, 1.0], [0.0, 1.0]]), 0.1, (-0.02, 0.02)),
    "graph_paper": (
        GraphSurface.paper_paraboloid,
        np.array([[-0.35, 0.35], [-0.35, 0.35]]),
        0.0,
        (-0.05, 0.015),
    ),
    "revolution": (_revolution, np.array([[-math.pi, math.pi], [0.0, 0.4]]), 0.12, (-0.05, 0.05)),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_cold_projection_matches_dense_brute_force_to_1e_9(name: str) -> None:
    factory, box, margin, (xlo, xhi) = CASES[name]
    s = factory()
    rng = np.random.default_rng(20)
    if name == "graph_paper":  # unbounded domain: sample θ in [-0.2, 0.2]²
        th = rng.uniform(-0.2, 0.2, size=(N_POINTS, 2))
        xi = rng.uniform(xlo, xhi, size=N_POINTS)
        ys = np.array([s.point_at(t) + x * s.normal_at(t) for t, x in zip(th, xi, strict=True)])
    else:
        th, ys = _near_points(s, N_POINTS, rng, margin, xlo, xhi)
    _, d_ref = _brute_force(s, ys, box)
    d = np.empty(N_POINTS)
    feasible = np.empty(N_POINTS, dtype=bool)
    for k, y in enumerate(ys):
        pr = s.closest_point(y)
        d[k] = np.linalg.norm(y - pr.point)
        feasible[k] = pr.feasible
        assert abs(abs(pr.distance) - d[k]) < 1e-12  # interior: y − σ is along e_⊥
    assert np.max(np.abs(d - d_ref)) <= 1e-9
    assert np.all(d <= d_ref + 1e-12)  # never farther than any sampled point
    assert np.all(feasible)


def test_paraboloid_and_graph_forms_of_eq36_project_identically() -> None:
    par, graph = Paraboloid.paper(), GraphSurface.paper_paraboloid()
    poly = GraphSurface.paper_paraboloid(polynomial=True)
    rng = np.random.default_rng(21)
    th = rng.uniform(-0.25, 0.25, size=(300, 2))
    for t, x in zip(th, rng.uniform(-0.1, 0.015, size=300), strict=True):
        y = par.point_at(t) + x * par.normal_at(t)
        a, b, c = par.closest_point(y), graph.closest_point(y), poly.closest_point(y)
        np.testing.assert_allclose(a.theta, t, atol=1e-10)
        for other in (b, c):
            np.testing.assert_allclose(other.theta, a.theta, atol=1e-10)
            assert abs(other.distance - a.distance) < 1e-12
            np.testing.assert_allclose(other.hessian, a.hessian, atol=1e-8)
        assert abs(a.distance - x) < 1e-12


def test_plane_closed_form_distance_and_coordinates() -> None:
    o = np.array([0.9, 0.1, 0.7])
    n = np.array([0.2, -0.1, 1.0]) / np.linalg.norm([0.2, -0.1, 1.0])
    p = Plane(o, n)
    for y in np.random.default_rng(22).normal(size=(50, 3)):
        pr = p.closest_point(y)
        assert abs(pr.distance - n @ (y - o)) < 1e-14
        np.testing.assert_allclose(pr.point, y - (n @ (y - o)) * n, atol=1e-14)
        np.testing.assert_allclose(pr.theta, [p.u @ (y - o), p.v @ (y - o)], atol=1e-14)
        np.testing.assert_allclose(pr.normal, n, atol=1e-15)
        np.testing.assert_allclose(pr.hessian, np.eye(2), atol=1e-15)
        assert pr.feasible


def test_bounded_plane_outside_rectangle_is_clamped_and_infeasible() -> None:
    p = Plane([0, 0, 0], [0, 0, 1], bounds=[[-0.1, 0.1], [-0.2, 0.2]], u_axis=[1, 0, 0])
    pr = p.closest_point([0.3, 0.05, 0.02])
    np.testing.assert_allclose(pr.theta, [0.1, 0.05])
    np.testing.assert_allclose(pr.point, [0.1, 0.05, 0.0])
    assert not pr.feasible
    assert p.closest_point([0.05, 0.05, 0.02]).feasible


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_sphere_closed_form_signed_distance_and_outward_normal(sign: float) -> None:
    c = np.array([0.9, 0.0, 1.0])
    s = Sphere(c, 0.3, pole_axis=[0.0, 1.0, 1.0])
    rng = np.random.default_rng(23)
    for _ in range(50):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        rho = 0.3 + sign * rng.uniform(0.01, 0.25)
        y = c + rho * d
        pr = s.closest_point(y)
        assert abs(pr.distance - (rho - 0.3)) < 1e-14
        np.testing.assert_allclose(pr.normal, d, atol=1e-13)
        np.testing.assert_allclose(pr.point, c + 0.3 * d, atol=1e-14)
        # H = G ρ/R
        G = s.derivatives(pr.theta).d1 @ s.derivatives(pr.theta).d1.T
        np.testing.assert_allclose(pr.hessian, G * rho / 0.3, atol=1e-13)
        assert pr.feasible
        assert -math.pi <= pr.theta[0] < math.pi


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_cylinder_closed_form_signed_distance_and_outward_normal(sign: float) -> None:
    c = Cylinder([0.9, 0.0, 0.7], [0.0, 0.0, 1.0], 0.2, 0.4, u_axis=[1, 0, 0])
    rng = np.random.default_rng(24)
    for _ in range(50):
        phi = rng.uniform(-math.pi, math.pi)
        z = rng.uniform(0.01, 0.39)
        rho = 0.2 + sign * rng.uniform(0.01, 0.15)
        radial = np.array([math.cos(phi), math.sin(phi), 0.0])
        y = np.array([0.9, 0.0, 0.7 + z]) + rho * radial
        pr = c.closest_point(y)
        assert abs(pr.distance - (rho - 0.2)) < 1e-14
        np.testing.assert_allclose(pr.normal, radial, atol=1e-14)
        np.testing.assert_allclose(pr.theta, [0.2 * phi, z], atol=1e-13)
        np.testing.assert_allclose(pr.hessian, np.diag([rho / 0.2, 1.0]), atol=1e-13)
        assert pr.feasible


def test_cylinder_beyond_its_end_projects_to_the_rim_and_is_infeasible() -> None:
    c = Cylinder([0.9, 0.0, 0.7], [0.0, 0.0, 1.0], 0.2, 0.4)
    pr = c.closest_point([1.2, 0.0, 1.2])
    assert abs(pr.theta[1] - 0.4) < 1e-15
    assert not pr.feasible


def test_sphere_pole_is_infeasible_but_keeps_point_normal_and_distance() -> None:
    s = Sphere([0.9, 0.0, 1.0], 0.3)  # pole axis +z
    pr = s.closest_point([0.9, 0.0, 1.5], [0.4, 0.0])
    assert not pr.feasible
    np.testing.assert_allclose(pr.point, [0.9, 0.0, 1.3], atol=1e-15)
    np.testing.assert_allclose(pr.normal, [0.0, 0.0, 1.0], atol=1e-15)
    assert abs(pr.distance - 0.2) < 1e-15


def test_centre_of_sphere_and_axis_of_cylinder_are_infeasible() -> None:
    s = Sphere([0.9, 0.0, 1.0], 0.3)
    pr = s.closest_point([0.9, 0.0, 1.0])
    assert not pr.feasible
    assert abs(pr.distance + 0.3) < 1e-15
    c = Cylinder([0.9, 0.0, 0.7], [0.0, 0.0, 1.0], 0.2)
    pr = c.closest_point([0.9, 0.0, 0.9], [0.1, 0.0])
    assert not pr.feasible
    assert abs(pr.distance + 0.2) < 1e-15
    assert abs(pr.theta[0] - 0.1) < 1e-15  # the warm start resolves the undefined angle


@pytest.mark.parametrize(
    "factory",
    [Paraboloid.paper, GraphSurface.paper_paraboloid, lambda: GraphSurface.paper_paraboloid(True)],
)
def test_paraboloid_axis_beyond_centre_of_curvature_is_infeasible(factory) -> None:
    s = factory()
    apex = np.array([0.83, 0.0, 0.6])
    rc = 1.0 / (2.0 * 12.5)  # radius of curvature at the apex
    for theta0 in (None, np.array([0.0, 0.0]), np.array([0.01, -0.02])):
        beyond = s.closest_point(apex + np.array([0.0, 0.0, 1.5 * rc]), theta0)
        assert not beyond.feasible
        assert abs(beyond.beta2) < 1e-7
        # the closest points form a circle of radius sqrt((2aZ - 1)/(2a²)) around the axis
        rho = math.hypot(*beyond.theta)
        assert abs(rho - math.sqrt((2 * 12.5 * 1.5 * rc - 1) / (2 * 12.5**2))) < 1e-8
        below = s.closest_point(apex + np.array([0.0, 0.0, 0.9 * rc]), theta0)
        assert below.feasible
        np.testing.assert_allclose(below.theta, [0.0, 0.0], atol=1e-12)


def test_warm_start_at_a_maximum_on_the_normal_line_moves_to_a_closer_point() -> None:
    s = Paraboloid.paper()
    t0 = np.array([0.05, 0.02])
    p0, n0 = s.point_at(t0), s.normal_at(t0)
    y = p0 + 0.2 * n0  # far beyond the centre of curvature of σ(t0): t0 is stationary, not a min
    pr = s.closest_point(y, t0)
    assert np.linalg.norm(y - pr.point) < 0.2 - 1e-3
    ref = s.closest_point(y)
    assert abs(np.linalg.norm(y - pr.point) - np.linalg.norm(y - ref.point)) < 1e-9
    assert pr.feasible == ref.feasible


@pytest.mark.parametrize("name", sorted(CASES))
def test_projecting_the_projection_is_a_fixed_point(name: str) -> None:
    factory, _, margin, (xlo, xhi) = CASES[name]
    s = factory()
    _, ys = _near_points(s, 40, np.random.default_rng(25), max(margin, 0.1), xlo, xhi)
    for y in ys:
        pr = s.closest_point(y)
        again = s.closest_point(pr.point, pr.theta)
        np.testing.assert_allclose(again.theta, pr.theta, atol=1e-10)
        assert abs(again.distance) < 1e-12
        shifted = s.closest_point(pr.point + 0.5 * pr.distance * pr.normal)
        np.testing.assert_allclose(shifted.theta, pr.theta, atol=1e-9)
        assert abs(shifted.distance - 0.5 * pr.distance) < 1e-12


@pytest.mark.parametrize("name", sorted(CASES))
def test_warm_start_agrees_with_cold_start(name: str) -> None:
    factory, _, margin, (xlo, xhi) = CASES[name]
    s = factory()
    rng = np.random.default_rng(26)
    th, ys = _near_points(s, 40, rng, max(margin, 0.1), xlo, xhi)
    for t, y in zip(th, ys, strict=True):
        cold = s.closest_point(y)
        warm = s.closest_point(y, t + rng.normal(scale=0.01, size=2))
        assert abs(np.linalg.norm(y - warm.point) - np.linalg.norm(y - cold.point)) < 1e-12
        assert warm.feasible


def test_bspline_point_beyond_the_edge_is_pinned_and_infeasible() -> None:
    s = _wavy_bspline()
    p, n = s.point_at([1.0, 0.5]), s.normal_at([1.0, 0.5])
    d1 = s.derivatives([1.0, 0.5]).d1[0]
    y = p + 0.05 * d1 / np.linalg.norm(d1) + 0.01 * n
    for theta0 in (None, np.array([0.9, 0.5])):
        pr = s.closest_point(y, theta0)
        assert pr.theta[0] == 1.0
        assert not pr.feasible


def test_closed_direction_wraps_into_the_domain() -> None:
    c = Cylinder([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.2, u_axis=[1, 0, 0])
    y = np.array([-0.3, -1e-3, 0.1])  # just past the seam at φ = ±π
    pr = c.closest_point(y, [0.2 * math.pi - 1e-3, 0.1])
    assert -0.2 * math.pi <= pr.theta[0] < 0.2 * math.pi
    r = _revolution()
    y = r.point_at([math.pi - 1e-3, 0.2]) + 0.01 * r.normal_at([math.pi - 1e-3, 0.2])
    pr = r.closest_point(y, [-math.pi + 0.05, 0.2])  # warm start across the seam
    np.testing.assert_allclose(pr.theta, [math.pi - 1e-3, 0.2], atol=1e-10)
    pr = r.closest_point(r.point_at([math.pi + 0.01, 0.2]), [math.pi, 0.2])
    np.testing.assert_allclose(pr.theta, [-math.pi + 0.01, 0.2], atol=1e-10)


def _wavy_graph() -> GraphSurface:
    def f(x, y):
        return 0.03 * np.sin(8.0 * x) * np.cos(6.0 * y)

    def df(x, y):
        return 0.24 * math.cos(8 * x) * math.cos(6 * y), -0.18 * math.sin(8 * x) * math.sin(6 * y)

    def d2f(x, y):
        fxy = -1.44 * math.cos(8 * x) * math.sin(6 * y)
        return ((-1.92 * math.sin(8 * x) * math.cos(6 * y), fxy),
                (fxy, -1.08 * math.sin(8 * x) * math.cos(6 * y)))  # fmt: skip

    def d3f(x, y):
        return np.zeros((2, 2, 2))  # not used by the projection

    return GraphSurface(f, df, d2f, d3f, origin=(0.9, 0.0, 0.8), domain=[[-0.3, 0.3], [-0.3, 0.3]])


def test_wavy_graph_cold_start_agrees_with_brute_force() -> None:
    g = _wavy_graph()
    _, ys = _near_points(g, 100, np.random.default_rng(29), 0.1, -0.03, 0.03)
    _, d_ref = _brute_force(g, ys, np.array([[-0.3, 0.3], [-0.3, 0.3]]))
    d = np.array([np.linalg.norm(y - g.closest_point(y).point) for y in ys])
    assert np.max(np.abs(d - d_ref)) <= 1e-9


def test_callable_revolution_agrees_with_brute_force() -> None:
    def prof(z):  # vectorizes over arrays of z
        return (0.2 + 0.04 * np.sin(6 * z), 0.24 * np.cos(6 * z), -1.44 * np.sin(6 * z),
                -8.64 * np.cos(6 * z))  # fmt: skip

    r = RevolutionSurface(prof, [0.9, 0.0, 0.7], [0, 0, 1], z_range=(0.0, 0.4))
    _, ys = _near_points(r, 60, np.random.default_rng(27), 0.12, -0.05, 0.05)
    _, d_ref = _brute_force(r, ys, np.array([[-math.pi, math.pi], [0.0, 0.4]]), n=61)
    d = np.array([np.linalg.norm(y - r.closest_point(y).point) for y in ys])
    assert np.max(np.abs(d - d_ref)) <= 1e-9


def test_bad_query_points_raise_configuration_error() -> None:
    s = Paraboloid.paper()
    with pytest.raises(ConfigurationError, match="finite"):
        s.closest_point([0.0, np.nan, 1.0])
    with pytest.raises(ConfigurationError, match="finite"):
        s.closest_point([0.0, np.nan, 1.0], [0.0, 0.0])
    with pytest.raises(ConfigurationError, match=r"shape \(3,\)"):
        s.closest_point([0.0, 1.0])
    with pytest.raises(ConfigurationError, match=r"shape \(2,\)"):
        s.closest_point([0.0, 1.0, 0.0], [0.0])
    with pytest.raises(ConfigurationError, match="finite"):
        GraphSurface.paper_paraboloid().closest_point([0.0, np.inf, 1.0], [0.0, 0.0])


def test_far_warm_start_still_finds_the_global_minimum_on_a_wavy_bspline() -> None:
    s = _wavy_bspline()
    rng = np.random.default_rng(28)
    th, ys = _near_points(s, 30, rng, 0.1, -0.01, 0.01)
    for t, y in zip(th, ys, strict=True):
        cold = s.closest_point(y)
        np.testing.assert_allclose(cold.theta, t, atol=1e-9)
        # a warm start from the opposite corner reaches some local minimum: never closer than
        # the global one found by the cold start
        warm = s.closest_point(y, 1.0 - t)
        assert np.linalg.norm(y - warm.point) >= np.linalg.norm(y - cold.point) - 1e-12


class Torus(Surface):
    """A user surface that only implements ``derivatives`` (generic Python Newton + KD-tree)."""

    def __init__(self, R: float, r: float) -> None:
        super().__init__([[-math.pi, math.pi], [-math.pi, math.pi]], (True, True))
        self.R, self.r = R, r

    def derivatives(self, theta) -> SurfaceJet:
        u, v = float(theta[0]), float(theta[1])
        R, r = self.R, self.r
        cu, su, cv, sv = math.cos(u), math.sin(u), math.cos(v), math.sin(v)
        ru = np.array([cu, su, 0.0])
        dru = np.array([-su, cu, 0.0])
        ez = np.array([0.0, 0.0, 1.0])
        p = (R + r * cv) * ru + r * sv * ez
        d1 = np.array([(R + r * cv) * dru, -r * sv * ru + r * cv * ez])
        d2 = np.empty((2, 2, 3))
        d2[0, 0] = -(R + r * cv) * ru
        d2[0, 1] = d2[1, 0] = -r * sv * dru
        d2[1, 1] = -r * cv * ru - r * sv * ez
        d3 = np.empty((2, 2, 2, 3))
        d3[0, 0, 0] = -(R + r * cv) * dru
        d3[0, 0, 1] = d3[0, 1, 0] = d3[1, 0, 0] = r * sv * ru
        d3[0, 1, 1] = d3[1, 0, 1] = d3[1, 1, 0] = -r * cv * dru
        d3[1, 1, 1] = r * sv * ru - r * cv * ez
        return SurfaceJet(p, d1, d2, d3)


def test_user_subclass_gets_generic_newton_and_global_search() -> None:
    t = Torus(0.3, 0.1)
    rng = np.random.default_rng(31)
    th = rng.uniform(-math.pi, math.pi, size=(60, 2))
    xi = rng.uniform(-0.05, 0.05, size=60)
    ys = np.array([t.point_at(a) + x * t.normal_at(a) for a, x in zip(th, xi, strict=True)])
    # reference: the distance to the tube's centre circle minus the tube radius
    d_ref = np.abs(np.hypot(np.hypot(ys[:, 0], ys[:, 1]) - 0.3, ys[:, 2]) - 0.1)
    for y, d, a, x in zip(ys, d_ref, th, xi, strict=True):
        cold = t.closest_point(y)
        assert abs(np.linalg.norm(y - cold.point) - d) <= 1e-9
        assert abs(cold.distance - x) < 1e-9
        assert cold.feasible
        warm = t.closest_point(y, a + 0.02)
        np.testing.assert_allclose(warm.theta, cold.theta, atol=1e-9)
    # the centre circle of the tube (ρ = R) is beyond the centre of curvature: infeasible
    assert not t.closest_point([0.3, 0.0, 0.0], [0.0, 0.5]).feasible


class _PythonParaboloid(Surface):
    """Paraboloid.paper() served by the generic (Python-evaluator) path: no kernel kind."""

    def __init__(self) -> None:
        self._inner = Paraboloid.paper()
        super().__init__(self._inner.domain, self._inner.closed)

    def derivatives(self, theta) -> SurfaceJet:
        return self._inner.derivatives(theta)


def test_kernel_and_python_evaluator_paths_share_one_newton() -> None:
    """The compiled kind and a Python evaluator of the same surface run the same Newton: same
    θ* and status from the same warm starts, and both report NONFINITE (not NOT_CONVERGED)
    where σ is not finite at the start (the twins used to disagree there)."""
    par, py = Paraboloid.paper(), _PythonParaboloid()
    rng = np.random.default_rng(41)
    for t, x in zip(rng.uniform(-0.25, 0.25, size=(40, 2)), rng.uniform(-0.1, 0.01, 40),
                    strict=True):  # fmt: skip
        y = par.point_at(t) + x * par.normal_at(t)
        th0 = np.ascontiguousarray(t + rng.normal(size=2) * 0.05)
        sa, a = par._local(y, th0)
        sb, b = py._local(y, th0)
        assert sa == sb
        np.testing.assert_allclose(b.theta, a.theta, atol=1e-12)
        assert abs(a.distance - b.distance) < 1e-12
    y = np.array([0.0, 0.0, 0.1])
    far = np.array([1e200, 0.0])  # σ = inf there
    assert par._local(y, far)[0] == py._local(y, far)[0] == kern.NONFINITE
