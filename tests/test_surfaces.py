"""Surfaces: derivatives vs finite differences, closed forms, parameter validation, regularity."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import NdBSpline

from vfix.errors import InvalidGeometry
from vfix.geometry import (
    BSplineSurface,
    ConstantOrientation,
    Cylinder,
    GraphSurface,
    Paraboloid,
    Plane,
    RevolutionSurface,
    Sphere,
)
from vfix.geometry.bspline_surface import clamped_uniform_knots


def _wavy_bspline() -> BSplineSurface:
    P = np.zeros((7, 6, 3))
    for i in range(7):
        for j in range(6):
            P[i, j] = [
                0.8 + 0.06 * i,
                -0.15 + 0.06 * j,
                0.9 + 0.03 * math.sin(1.3 * i) * math.cos(j),
            ]
    return BSplineSurface(P)


def _profile(z: float) -> tuple[float, float, float, float]:
    return (
        0.2 + 0.04 * math.sin(6.0 * z),
        0.24 * math.cos(6.0 * z),
        -1.44 * math.sin(6.0 * z),
        -8.64 * math.cos(6.0 * z),
    )


def _graph_callable() -> GraphSurface:
    def f(x, y):
        return 0.05 * np.sin(3.0 * x) * np.cos(2.0 * y) + 0.3 * x * y

    def df(x, y):
        return (
            0.15 * math.cos(3 * x) * math.cos(2 * y) + 0.3 * y,
            -0.1 * math.sin(3 * x) * math.sin(2 * y) + 0.3 * x,
        )

    def d2f(x, y):
        fxy = -0.3 * math.cos(3 * x) * math.sin(2 * y) + 0.3
        return (
            (-0.45 * math.sin(3 * x) * math.cos(2 * y), fxy),
            (fxy, -0.2 * math.sin(3 * x) * math.cos(2 * y)),
        )

    def d3f(x, y):
        s3, c3, s2, c2 = math.sin(3 * x), math.cos(3 * x), math.sin(2 * y), math.cos(2 * y)
        fxxx = -1.35 * c3 * c2
        fxxy = 0.9 * s3 * s2
        fxyy = -0.6 * c3 * c2
        fyyy = 0.4 * s3 * s2
        return [[[fxxx, fxxy], [fxxy, fxyy]], [[fxxy, fxyy], [fxyy, fyyy]]]

    return GraphSurface(f, df, d2f, d3f, origin=(0.9, 0.0, 0.8), domain=[[-0.3, 0.3], [-0.3, 0.3]])


def make_surfaces() -> dict[str, object]:
    zs = np.linspace(0.0, 0.4, 9)
    return {
        "plane": Plane([0.9, 0.1, 0.7], [0.2, -0.1, 1.0], u_axis=[1.0, 0.0, 0.0]),
        "sphere": Sphere([0.9, 0.0, 1.0], 0.3, pole_axis=[0.0, 1.0, 1.0]),
        "cylinder": Cylinder([0.9, 0.0, 0.7], [0.1, 0.0, 1.0], 0.2, 0.4),
        "paraboloid": Paraboloid.paper(),
        "paraboloid_convex": Paraboloid([0.9, 0.0, 1.0], [0.0, 0.3, -1.0], 20.0, normal="convex"),
        "graph": GraphSurface.paper_paraboloid(),
        "graph_wavy": _graph_callable(),
        "graph_poly": GraphSurface.polynomial(
            [[0.0, 0.1, 0.5], [0.2, -0.3, 0.0], [1.5, 0.0, 0.0], [0.7, 0.0, 0.0]],
            origin=(0.8, 0.0, 0.9),
        ),
        "revolution": RevolutionSurface(
            np.column_stack([zs, [_profile(z)[0] for z in zs]]), [0.9, 0.0, 0.7], [0, 0, 1]
        ),
        "revolution_callable": RevolutionSurface(
            _profile, [0.9, 0.0, 0.7], [0.0, 0.2, 1.0], z_range=(0.0, 0.4)
        ),
        "bspline": _wavy_bspline(),
    }


SURFACES = make_surfaces()


def _random_thetas(s, n: int, rng: np.random.Generator, margin: float = 0.1) -> np.ndarray:
    box = s._finite_box(0.2)
    lo = box[:, 0] + margin * (box[:, 1] - box[:, 0])
    hi = box[:, 1] - margin * (box[:, 1] - box[:, 0])
    return rng.uniform(lo, hi, size=(n, 2))


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_derivatives_match_central_differences(name: str) -> None:
    s = SURFACES[name]
    rng = np.random.default_rng(1)
    h = 1e-5
    for th in _random_thetas(s, 6, rng):
        j = s.derivatives(th)
        scale = 1.0 + max(np.abs(j.d1).max(), np.abs(j.d2).max(), np.abs(j.d3).max())
        for i in range(2):
            e = np.zeros(2)
            e[i] = h
            jp, jm = s.derivatives(th + e), s.derivatives(th - e)
            np.testing.assert_allclose((jp.p - jm.p) / (2 * h), j.d1[i], atol=1e-8 * scale)
            np.testing.assert_allclose((jp.d1 - jm.d1) / (2 * h), j.d2[i], atol=1e-8 * scale)
            np.testing.assert_allclose((jp.d2 - jm.d2) / (2 * h), j.d3[i], atol=1e-8 * scale)


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_higher_derivatives_are_symmetric(name: str) -> None:
    s = SURFACES[name]
    for th in _random_thetas(s, 3, np.random.default_rng(2)):
        j = s.derivatives(th)
        np.testing.assert_array_equal(j.d2[0, 1], j.d2[1, 0])
        for perm in [(0, 1, 2), (1, 0, 2), (2, 1, 0), (0, 2, 1)]:
            np.testing.assert_array_equal(j.d3, np.transpose(j.d3, (*perm, 3)))


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_normal_is_unit_cross_of_finite_difference_tangents(name: str) -> None:
    s = SURFACES[name]
    h = 1e-6
    for th in _random_thetas(s, 5, np.random.default_rng(3)):
        e1, e2 = np.array([h, 0.0]), np.array([0.0, h])
        t1 = (s.point_at(th + e1) - s.point_at(th - e1)) / (2 * h)
        t2 = (s.point_at(th + e2) - s.point_at(th - e2)) / (2 * h)
        c = np.cross(t1, t2)
        n = s.normal_at(th)
        np.testing.assert_allclose(n, c / np.linalg.norm(c), atol=1e-8)
        assert abs(np.linalg.norm(n) - 1.0) < 1e-14


def test_point_at_and_points_agree_with_derivatives() -> None:
    rng = np.random.default_rng(4)
    for s in SURFACES.values():
        th = _random_thetas(s, 5, rng)
        pts = s.points(th)
        for t, p in zip(th, pts, strict=True):
            np.testing.assert_allclose(s.point_at(t), s.derivatives(t).p, atol=1e-15)
            np.testing.assert_allclose(p, s.derivatives(t).p, atol=1e-15)


def test_paper_paraboloid_is_eq36() -> None:
    rng = np.random.default_rng(5)
    surfaces = [
        Paraboloid.paper(),
        GraphSurface.paper_paraboloid(),
        GraphSurface.paper_paraboloid(polynomial=True),
    ]
    for th in rng.uniform(-0.2, 0.2, size=(10, 2)):
        want = [th[0] + 0.83, th[1], 12.5 * (th[0] ** 2 + th[1] ** 2) + 0.6]
        for s in surfaces:
            np.testing.assert_allclose(s.point_at(th), want, atol=1e-15)
            np.testing.assert_allclose(s.derivatives(th).d2[0, 0], [0, 0, 25.0], atol=1e-14)
    for s in surfaces:
        assert isinstance(s.orientation, ConstantOrientation)
        np.testing.assert_allclose(s.orientation.euler_zyx, [0, math.pi / 4, math.pi - 0.1])
        np.testing.assert_allclose(s.normal_at([0.0, 0.0]), [0, 0, 1], atol=1e-15)


def test_paraboloid_convex_normal_points_out_of_the_bowl() -> None:
    concave = Paraboloid([0, 0, 0], [0, 0, 1], 5.0)
    convex = Paraboloid([0, 0, 0], [0, 0, 1], 5.0, normal="convex")
    for th in np.random.default_rng(6).uniform(-0.3, 0.3, size=(5, 2)):
        p = concave.point_at(th)
        # the axis point above p is inside the bowl
        inside = np.array([0.0, 0.0, p[2] + 0.1]) - p
        assert concave.normal_at(th) @ inside > 0
        q = convex.point_at(th)
        assert convex.normal_at(th) @ (np.array([0.0, 0.0, q[2] + 0.1]) - q) < 0


def test_dome_stands_on_its_base_with_given_height_and_radius() -> None:
    d = Paraboloid.dome([0.95, 0.0, 0.7], [0, 0, 1], 0.2, 0.076)
    np.testing.assert_allclose(d.point_at([0.0, 0.0]), [0.95, 0.0, 0.9])
    np.testing.assert_allclose(d.point_at([0.076, 0.0])[2], 0.7, atol=1e-15)
    assert d.normal_at([0.0, 0.0])[2] > 0.99  # convex: out of the dome, upwards
    np.testing.assert_allclose(d.domain, [[-0.076, 0.076], [-0.076, 0.076]])


def test_cylinder_parameters_are_arc_length_and_height() -> None:
    c = SURFACES["cylinder"]
    rng = np.random.default_rng(7)
    for th in _random_thetas(c, 5, rng):
        j = c.derivatives(th)
        np.testing.assert_allclose(np.linalg.norm(j.d1, axis=1), [1.0, 1.0], atol=1e-15)
        assert abs(j.d1[0] @ j.d1[1]) < 1e-15
        # outward normal: from the axis to the point
        p = j.p
        axis_pt = c.point + ((p - c.point) @ c.axis) * c.axis
        radial = (p - axis_pt) / np.linalg.norm(p - axis_pt)
        np.testing.assert_allclose(c.normal_at(th), radial, atol=1e-14)
        assert abs(np.linalg.norm(p - axis_pt) - 0.2) < 1e-15
    assert c.closed == (True, False)
    np.testing.assert_allclose(c.domain, [[-0.2 * math.pi, 0.2 * math.pi], [0.0, 0.4]])


def test_sphere_normal_is_outward_radial_and_poles_are_singular() -> None:
    s = SURFACES["sphere"]
    for th in _random_thetas(s, 5, np.random.default_rng(8)):
        p = s.point_at(th)
        np.testing.assert_allclose(np.linalg.norm(p - s.center), 0.3, atol=1e-15)
        np.testing.assert_allclose(s.normal_at(th), (p - s.center) / 0.3, atol=1e-14)
    with pytest.raises(InvalidGeometry, match="not regular"):
        s.normal_at([0.3, math.pi / 2])


def test_plane_coordinates_are_orthonormal() -> None:
    p = SURFACES["plane"]
    j = p.derivatives([0.3, -0.2])
    np.testing.assert_allclose(j.d1 @ j.d1.T, np.eye(2), atol=1e-15)
    n = np.array([0.2, -0.1, 1.0]) / np.linalg.norm([0.2, -0.1, 1.0])
    np.testing.assert_allclose(p.normal_at([0.0, 0.0]), n, atol=1e-15)
    ex = np.array([1.0, 0.0, 0.0])
    u = ex - (ex @ n) * n  # u_axis = x projected into the plane
    np.testing.assert_allclose(j.d1[0], u / np.linalg.norm(u), atol=1e-15)


def test_bspline_matches_scipy_ndbspline_with_derivatives() -> None:
    s = SURFACES["bspline"]
    P = s.control_points
    t = (clamped_uniform_knots(P.shape[0]), clamped_uniform_knots(P.shape[1]))
    ref = NdBSpline(t, P, 3)
    rng = np.random.default_rng(9)
    th = rng.uniform(0.0, 1.0, size=(20, 2))
    th[0] = [0.0, 0.0]
    th[1] = [1.0, 1.0]
    th[2] = [1.0 / 4.0, 0.5]  # on knot lines
    for x in th:
        j = s.derivatives(x)
        np.testing.assert_allclose(j.p, ref(x), atol=1e-14)
        np.testing.assert_allclose(j.d1[0], ref(x, nu=(1, 0)), atol=1e-12)
        np.testing.assert_allclose(j.d1[1], ref(x, nu=(0, 1)), atol=1e-12)
        np.testing.assert_allclose(j.d2[0, 1], ref(x, nu=(1, 1)), atol=1e-11)
        np.testing.assert_allclose(j.d2[1, 1], ref(x, nu=(0, 2)), atol=1e-11)
    np.testing.assert_allclose(s.point_at([0.0, 0.0]), P[0, 0], atol=1e-15)
    np.testing.assert_allclose(s.point_at([1.0, 1.0]), P[-1, -1], atol=1e-15)


def test_bspline_of_planar_grid_is_that_plane() -> None:
    def greville(n):  # linear precision: Σ ξ_i N_i(θ) = θ
        t = clamped_uniform_knots(n)
        return np.array([t[i + 1 : i + 4].mean() for i in range(n)])

    u, v = 0.5 * greville(5), 0.3 * greville(4)
    P = np.stack([*np.meshgrid(u, v, indexing="ij"), np.full((5, 4), 0.8)], axis=-1)
    s = BSplineSurface(P)
    for th in np.random.default_rng(10).uniform(0, 1, size=(10, 2)):
        np.testing.assert_allclose(s.point_at(th), [0.5 * th[0], 0.3 * th[1], 0.8], atol=1e-15)
        np.testing.assert_allclose(s.normal_at(th), [0, 0, 1], atol=1e-14)


def test_sampled_revolution_reproduces_a_cubic_profile_exactly() -> None:
    def prof(z):
        return (
            0.2 + 0.1 * z - 0.3 * z**2 + 0.5 * z**3,
            0.1 - 0.6 * z + 1.5 * z**2,
            -0.6 + 3.0 * z,
            3.0,
        )

    zs = np.linspace(0.0, 0.5, 7)
    sampled = RevolutionSurface(
        np.column_stack([zs, [prof(z)[0] for z in zs]]), [0, 0, 0], [0, 0, 1]
    )
    exact = RevolutionSurface(prof, [0, 0, 0], [0, 0, 1], z_range=(0.0, 0.5))
    for th in np.random.default_rng(11).uniform([-3.0, 0.0], [3.0, 0.5], size=(10, 2)):
        a, b = sampled.derivatives(th), exact.derivatives(th)
        for x, y in zip(a, b, strict=True):
            np.testing.assert_allclose(x, y, atol=1e-12)


def test_orientation_from_euler_angles_is_constant_k2() -> None:
    s = Sphere([0, 0, 0], 1.0, orientation=[0.1, 0.2, 0.3])
    assert isinstance(s.orientation, ConstantOrientation)
    assert s.orientation.k == 2
    np.testing.assert_allclose(s.orientation.jet(np.zeros(2)).euler_zyx, [0.1, 0.2, 0.3])
    assert s.orientation.jet(np.zeros(2)).d1.shape == (3, 2)
    assert Plane([0, 0, 0], [0, 0, 1]).orientation is None


@pytest.mark.parametrize(
    ("factory", "name", "value"),
    [
        (lambda: Sphere([0, 0, 0], 0.0), "radius", "0.0"),
        (lambda: Sphere([0, 0, 0], -1.0), "radius", "-1.0"),
        (lambda: Sphere([0, 0, 0], float("nan")), "radius", "nan"),
        (lambda: Sphere([0, 0, np.inf], 1.0), "center", "inf"),
        (lambda: Sphere([0, 0], 1.0), "center", "(2,)"),
        (lambda: Cylinder([0, 0, 0], [0, 0, 0], 0.2), "axis", "[0.0, 0.0, 0.0]"),
        (lambda: Cylinder([0, 0, 0], [0, 0, 1], 0.2, height=-0.1), "height", "-0.1"),
        (lambda: Cylinder([0, 0, 0], [0, 0, 1], -0.2), "radius", "-0.2"),
        (lambda: Plane([0, 0, 0], [0, 0, 0]), "normal", "[0.0, 0.0, 0.0]"),
        (lambda: Plane([0, 0, 0], [0, 0, 1], u_axis=[0, 0, 2]), "u_axis", "[0.0, 0.0, 2.0]"),
        (lambda: Plane([0, 0, 0], [0, 0, 1], bounds=[[1, 0], [0, 1]]), "bounds", "lo < hi"),
        (lambda: Plane([0, 0, 0], [0, 0, 1], bounds=[[0, 1]]), "bounds", "(1, 2)"),
        (lambda: Paraboloid([0, 0, 0], [0, 0, 1], 0.0), "a", "0.0"),
        (lambda: Paraboloid([0, 0, 0], [0, 0, 1], 1.0, normal="up"), "normal", "'up'"),
        (lambda: BSplineSurface(np.zeros((3, 4, 3))), "control_points", "3 x 4"),
        (lambda: BSplineSurface(np.zeros((4, 4))), "control_points", "(4, 4)"),
        (lambda: BSplineSurface(np.full((4, 4, 3), np.nan)), "control_points", "finite"),
        (
            lambda: RevolutionSurface([[0, 1], [1, 1], [2, 1]], [0, 0, 0], [0, 0, 1]),
            "profile",
            "N >= 4",
        ),
        (
            lambda: RevolutionSurface([[0, 1], [1, 1], [1, 1], [2, 1]], [0, 0, 0], [0, 0, 1]),
            "profile",
            "increasing",
        ),
        (
            lambda: RevolutionSurface([[0, 1], [1, 0], [2, 1], [3, 1]], [0, 0, 0], [0, 0, 1]),
            "profile",
            "> 0",
        ),
        (lambda: RevolutionSurface(_profile, [0, 0, 0], [0, 0, 1]), "z_range", "required"),
        (
            lambda: Sphere([0, 0, 0], 1.0, orientation=ConstantOrientation([0, 0, 0], k=1)),
            "orientation",
            "k = 1",
        ),
        (lambda: GraphSurface.polynomial(np.zeros((2, 2, 2))), "coefficients", "(2, 2, 2)"),
    ],
)
def test_bad_parameters_raise_invalid_geometry_naming_parameter_and_value(factory, name, value):
    with pytest.raises(InvalidGeometry) as err:
        factory()
    assert err.value.name == name
    assert value in str(err.value)


def test_regularity_check_fires_on_collinear_control_points() -> None:
    P = np.zeros((5, 4, 3))
    for i in range(5):
        for j in range(4):
            P[i, j] = [0.1 * i + 0.05 * j, 0.0, 0.2 * (0.1 * i + 0.05 * j)]  # all on one line
    with pytest.raises(InvalidGeometry, match="not regular"):
        BSplineSurface(P)


def test_regularity_check_fires_on_a_degenerate_bspline_edge() -> None:
    P = np.random.default_rng(12).normal(size=(4, 4, 3))
    P[:, 0] = P[0, 0]  # the whole edge θ2 = 0 collapses to a point: σ_θ1 = 0 there
    with pytest.raises(InvalidGeometry, match="not regular"):
        BSplineSurface(P)


def test_graph_producing_nan_is_rejected() -> None:
    def f(x, y):
        return math.sqrt(0.5 - x)  # NaN for x > 0.5

    def df(x, y):
        return (-0.5 / math.sqrt(0.5 - x) if x < 0.5 else math.nan, 0.0)

    def d2f(x, y):
        return ((0.0, 0.0), (0.0, 0.0))

    def d3f(x, y):
        return np.zeros((2, 2, 2))

    with pytest.raises(InvalidGeometry, match="not finite") as err:
        GraphSurface(lambda x, y: math.nan if x > 0.5 else f(x, y), df, d2f, d3f)
    assert err.value.name == "f"


def test_graph_with_wrong_derivative_shape_is_rejected() -> None:
    with pytest.raises(InvalidGeometry, match=r"shape \(2,\)") as err:
        GraphSurface(lambda x, y: 0.0, lambda x, y: 0.0, lambda x, y: np.zeros((2, 2)),
                     lambda x, y: np.zeros((2, 2, 2)))  # fmt: skip
    assert err.value.name == "df"


def test_revolution_profile_reaching_zero_radius_is_rejected() -> None:
    with pytest.raises(InvalidGeometry, match="r > 0"):
        RevolutionSurface(
            lambda z: (0.3 - z, -1.0, 0.0, 0.0), [0, 0, 0], [0, 0, 1], z_range=(0, 0.5)
        )


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_packed_jet_equals_surface_jet(name: str) -> None:
    s = SURFACES[name]
    for th in _random_thetas(s, 3, np.random.default_rng(13)):
        j = s.derivatives(th)
        packed = s._jet_packed(th)
        np.testing.assert_array_equal(packed[0], j.p)
        np.testing.assert_array_equal(packed[1:3], j.d1)
        np.testing.assert_array_equal(packed[3:7].reshape(2, 2, 3), j.d2)
        np.testing.assert_array_equal(packed[7:15].reshape(2, 2, 2, 3), j.d3)


def test_plane_normal_of_huge_magnitude_is_still_a_direction():
    """‖n‖² of n = [0, 0, 1e300] overflows; the normal must still come out as e_z (issue 11)."""
    from vfix.geometry.plane import Plane

    p = Plane(np.zeros(3), [0.0, 0.0, 1e300], u_axis=[1e300, 0.0, 0.0])
    np.testing.assert_allclose(p.normal, [0.0, 0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(p.u, [1.0, 0.0, 0.0], atol=1e-15)
