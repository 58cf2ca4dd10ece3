"""Intersection curves of two surfaces and vertices of three (vfix.fixtures.intersection)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.errors import ConfigurationError
from vfix.fixtures.intersection import intersect_surfaces, intersect_three
from vfix.geometry import (
    BSplineSurface,
    Circle,
    CubicSplineCurve,
    Cylinder,
    GraphSurface,
    Line,
    Paraboloid,
    Plane,
    Sphere,
)

TOL = 1e-9


def curve_samples(curve, n: int = 401) -> np.ndarray:
    """Points of a curve at n parameters, including the midpoints between spline knots."""
    lo, hi = float(curve.domain[0, 0]), float(curve.domain[0, 1])
    ss = np.linspace(lo, hi, n, endpoint=not curve.closed)
    if isinstance(curve, CubicSplineCurve):
        k = curve.knots
        ss = np.concatenate([ss, 0.5 * (k[1:] + k[:-1])])
    return np.array([curve.point_at(float(s)) for s in ss])


# implicit distance functions (exact, independent of the projections under test)
def d_plane(plane: Plane, x: np.ndarray) -> np.ndarray:
    return np.abs((x - plane.origin) @ plane.normal)


def d_cylinder(cyl: Cylinder, x: np.ndarray) -> np.ndarray:
    r = x - cyl.point
    rho = np.linalg.norm(r - np.outer(r @ cyl.axis, cyl.axis), axis=1)
    return np.abs(rho - cyl.radius)


def d_sphere(s: Sphere, x: np.ndarray) -> np.ndarray:
    return np.abs(np.linalg.norm(x - s.center, axis=1) - s.radius)


def d_paraboloid_vertical(p: Paraboloid, x: np.ndarray) -> np.ndarray:
    """|axial residual| of σ = apex + θ1 u + θ2 v + a‖θ‖² w: an upper bound of the distance."""
    d = x - p.apex
    t1, t2, z = d @ p.u, d @ p.v, d @ p.axis
    return np.abs(z - p.a * (t1**2 + t2**2))


def d_projection(surface, x: np.ndarray) -> np.ndarray:
    out = np.empty(len(x))
    th = None
    for i, p in enumerate(x):
        pr = surface.closest_point(p, th)
        th = pr.theta
        out[i] = np.linalg.norm(p - pr.point)
    return out


def test_plane_normal_to_cylinder_axis_meets_it_in_the_exact_circle():
    floor = Plane([0.9, 0.0, 0.7], [0.0, 0.0, 1.0])
    cyl = Cylinder([0.9, 0.0, 0.69], [0.0, 0.0, 1.0], 0.2, height=0.41)
    (c,) = intersect_surfaces(floor, cyl)
    assert isinstance(c, Circle)
    assert c.radius == pytest.approx(0.2, abs=1e-15)
    x = curve_samples(c)
    assert d_plane(floor, x).max() < 1e-12
    assert d_cylinder(cyl, x).max() < 1e-12


def test_plane_meets_paraboloid_dome_in_a_circle_on_both_surfaces():
    floor = Plane([0.9, 0.0, 0.7], [0.0, 0.0, 1.0])
    a = 0.2 / 0.076**2
    dome = Paraboloid([0.95, 0, 0.9], [0, 0, -1], a, [[-0.09, 0.09]] * 2, normal="convex")
    for closed_form in (True, False):
        (c,) = intersect_surfaces(floor, dome, closed_form=closed_form)
        assert isinstance(c, Circle)  # the traced curve is recognized as the exact circle
        assert c.radius == pytest.approx(0.076, abs=1e-12)
        x = curve_samples(c)
        assert d_plane(floor, x).max() < TOL
        assert d_paraboloid_vertical(dome, x).max() < TOL


def test_plane_meets_sphere_in_the_circle_of_radius_sqrt_r2_minus_h2():
    plane = Plane([0.0, 0.0, 0.7], [0.0, 0.0, 1.0])
    s = Sphere([1.0, 0.0, 0.75], 0.1)
    for closed_form in (True, False):
        (c,) = intersect_surfaces(plane, s, closed_form=closed_form)
        assert c.radius == pytest.approx(math.sqrt(0.1**2 - 0.05**2), abs=1e-12)
        x = curve_samples(c)
        assert d_plane(plane, x).max() < TOL
        assert d_sphere(s, x).max() < TOL


def test_two_unbounded_planes_meet_in_a_line_centred_at_the_point_nearest_center():
    a = Plane([0.0, 0.0, 0.0], [1.0, 1.0, 0.0])
    b = Plane([0.0, 0.0, 0.3], [0.0, 0.2, 1.0])
    center = np.array([0.5, -0.2, 0.4])
    (line,) = intersect_surfaces(a, b, center=center, extent=0.7)
    assert isinstance(line, Line)
    x = curve_samples(line)
    assert d_plane(a, x).max() < 1e-12
    assert d_plane(b, x).max() < 1e-12
    assert line.length == pytest.approx(1.4, abs=1e-12)
    mid = 0.5 * (line.start + line.end)
    assert np.dot(mid - center, line.direction) == pytest.approx(0.0, abs=1e-12)


def test_two_bounded_planes_meet_in_the_segment_clipped_to_both_rectangles():
    a = Plane([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], bounds=[[-0.1, 0.3], [-0.2, 0.2]])
    b = Plane([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], bounds=[[-0.5, 0.5], [-0.05, 0.4]])
    (line,) = intersect_surfaces(a, b)
    x = curve_samples(line)
    for p in (a, b):
        assert d_plane(p, x).max() < 1e-12
        uv = np.column_stack([(x - p.origin) @ p.u, (x - p.origin) @ p.v])
        assert np.all(uv >= p.domain[:, 0] - 1e-12) and np.all(uv <= p.domain[:, 1] + 1e-12)
    # the segment is the full overlap: both ends lie on an edge of one of the rectangles
    for end in (line.start, line.end):
        on_edge = False
        for p in (a, b):
            uv = np.array([(end - p.origin) @ p.u, (end - p.origin) @ p.v])
            on_edge |= bool(np.any(np.isclose(uv[:, None], p.domain, atol=1e-12)))
        assert on_edge


def test_parallel_planes_and_disjoint_spheres_do_not_intersect():
    assert intersect_surfaces(Plane([0, 0, 0], [0, 0, 1]), Plane([0, 0, 1], [0, 0, 1])) == []
    assert intersect_surfaces(Sphere([0, 0, 0], 0.1), Sphere([1, 0, 0], 0.1)) == []
    assert intersect_surfaces(Plane([0, 0, 1], [0, 0, 1]), Sphere([0, 0, 0], 0.5)) == []


def test_oblique_plane_cuts_cylinder_in_a_closed_spline_on_both_surfaces_to_1e9():
    tilt = Plane([0.9, 0.0, 0.8], [0.3, 0.1, 1.0])
    cyl = Cylinder([0.9, 0.0, 0.5], [0.0, 0.0, 1.0], 0.2, height=0.6)
    (c,) = intersect_surfaces(tilt, cyl)
    assert isinstance(c, CubicSplineCurve) and c.closed
    x = curve_samples(c)
    assert d_plane(tilt, x).max() < TOL
    assert d_cylinder(cyl, x).max() < TOL


def test_graph_surface_meets_sphere_in_a_traced_closed_curve_on_both_to_1e9():
    g = GraphSurface.polynomial(
        [[0.8, 0.0, 0.5], [0.0, 0.3, 0.0], [0.4, 0.0, 0.0]], domain=[[-0.3, 0.3], [-0.3, 0.3]]
    )
    s = Sphere([0.1, 0.0, 0.85], 0.2)
    (c,) = intersect_surfaces(g, s)
    assert c.closed
    x = curve_samples(c)
    z = 0.8 + 0.5 * x[:, 1] ** 2 + 0.3 * x[:, 0] * x[:, 1] + 0.4 * x[:, 0] ** 2
    assert np.abs(x[:, 2] - z).max() < TOL  # vertical residual >= distance to the graph
    assert d_sphere(s, x).max() < TOL


def test_bspline_patch_cut_by_a_plane_gives_an_open_curve_ending_on_the_patch_edges():
    rng = np.random.default_rng(3)
    P = np.zeros((5, 5, 3))
    for i in range(5):
        for j in range(5):
            P[i, j] = [0.05 * i, 0.05 * j, 0.02 * rng.normal()]
    bs = BSplineSurface(P)
    plane = Plane([0.1, 0.0, 0.0], [1.0, 0.2, 0.05])
    curves = intersect_surfaces(plane, bs)
    assert len(curves) == 1
    (c,) = curves
    assert not c.closed
    x = curve_samples(c)
    assert d_plane(plane, x).max() < TOL
    assert d_projection(bs, x).max() < TOL
    for end in (c.point_at(float(c.domain[0, 0])), c.point_at(float(c.domain[0, 1]))):
        th = bs.closest_point(end).theta
        assert np.min(np.abs(np.concatenate([th, 1.0 - th]))) < 1e-9  # on the domain edge


def test_three_planes_meet_in_the_solution_of_their_linear_system():
    rng = np.random.default_rng(11)
    for _ in range(5):
        planes = [Plane(rng.normal(size=3) * 0.2, rng.normal(size=3)) for _ in range(3)]
        (v,) = intersect_three(*planes)
        for p in planes:
            assert abs((v - p.origin) @ p.normal) < 1e-12


def test_floor_cylinder_and_meridian_plane_meet_in_two_vertices_on_all_three():
    floor = Plane([0.9, 0.0, 0.7], [0.0, 0.0, 1.0])
    cyl = Cylinder([0.9, 0.0, 0.69], [0.0, 0.0, 1.0], 0.2, height=0.41)
    wall = Plane([0.9, 0.0, 0.7], [0.0, 1.0, 0.0])
    vs = intersect_three(floor, cyl, wall)
    assert len(vs) == 2
    x = np.array(vs)
    assert np.allclose(sorted(x[:, 0]), [0.7, 1.1], atol=1e-12)
    for s in (floor, wall):
        assert d_plane(s, x).max() < 1e-12
    assert d_cylinder(cyl, x).max() < 1e-12


def test_intersect_surfaces_rejects_non_surfaces_and_bad_options():
    p = Plane([0, 0, 0], [0, 0, 1])
    with pytest.raises(ConfigurationError, match="must be a Surface"):
        intersect_surfaces(p, Circle([0, 0, 0], 1.0))
    with pytest.raises(ConfigurationError, match="grid"):
        intersect_surfaces(p, p, grid=2)
    with pytest.raises(ConfigurationError, match="min_step"):
        intersect_surfaces(p, p, max_step=1e-3, min_step=1e-2)
