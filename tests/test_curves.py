"""Curves: analytic derivatives, parallel-transport frames, arc length, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.errors import ConfigurationError, InvalidGeometry
from vfix.geometry.circle import Circle
from vfix.geometry.curve import Curve
from vfix.geometry.helix import Helix
from vfix.geometry.line import Line
from vfix.geometry.orientation import ConstantOrientation
from vfix.geometry.spline_curve import CubicSplineCurve

OPEN_POINTS = np.array(
    [
        [0.80, -0.20, 0.90],
        [0.90, -0.10, 1.00],
        [1.00, 0.05, 0.95],
        [0.95, 0.20, 1.05],
        [1.05, 0.30, 1.10],
        [1.10, 0.25, 0.90],
    ]
)


def trefoil_points(n: int = 12) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, n + 1)[:-1]
    return 0.1 * np.c_[np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), -np.sin(3 * t)]


def tilted_circle_points(n: int = 12) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n points on a circle of radius 0.2 about c, counter-clockwise about the unit normal n."""
    c = np.array([0.9, 0.1, 1.0])
    nrm = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    u = np.cross(nrm, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(nrm, u)
    t = np.linspace(0.0, 2.0 * np.pi, n + 1)[:-1]
    return c + 0.2 * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v), c, nrm


class PyCurve(Curve):
    """A user-defined curve: Python derivatives only, generic frame/arc length/projection."""

    def __init__(self, inner: Curve) -> None:
        self.inner = inner
        super().__init__(tuple(inner.domain[0]), inner.closed)

    def derivatives(self, theta: float) -> np.ndarray:
        return self.inner.derivatives(theta)


def make(name: str) -> Curve:
    if name == "line":
        return Line([0.8, -0.1, 0.9], [1.1, 0.2, 1.0])
    if name == "circle":
        return Circle([0.83, 0.0, 0.9], 0.15, normal=[0.2, -0.3, 1.0])
    if name == "helix":
        return Helix([0.9, 0.0, 0.8], 0.12, 0.05, 2.5, axis=[0.1, 0.2, 1.0])
    if name == "spline_open":
        return CubicSplineCurve(OPEN_POINTS)
    if name == "spline_planar_closed":
        return CubicSplineCurve(tilted_circle_points()[0], closed=True)
    if name == "spline_trefoil":
        return CubicSplineCurve(trefoil_points(), closed=True)
    if name == "py_helix":
        return PyCurve(make("helix"))
    if name == "py_circle":
        return PyCurve(make("circle"))
    raise KeyError(name)


ALL = [
    "line",
    "circle",
    "helix",
    "spline_open",
    "spline_planar_closed",
    "spline_trefoil",
    "py_helix",
    "py_circle",
]
_CACHE: dict[str, Curve] = {}


def curve(name: str) -> Curve:
    if name not in _CACHE:
        _CACHE[name] = make(name)
    return _CACHE[name]


def sample_thetas(c: Curve, n: int, seed: int, margin: float = 1e-3) -> np.ndarray:
    """Seeded random θ in the domain, away from spline knots (σ''' jumps there)."""
    rng = np.random.default_rng(seed)
    lo, hi = c.domain[0]
    knots = getattr(c, "knots", getattr(getattr(c, "inner", None), "knots", None))
    out: list[float] = []
    while len(out) < n:
        t = float(rng.uniform(lo + margin, hi - margin))
        if knots is not None and np.min(np.abs(knots - t)) < margin:
            continue
        out.append(t)
    return np.array(out)


def central(fn, t: float, h: float) -> np.ndarray:
    return (np.asarray(fn(t + h)) - np.asarray(fn(t - h))) / (2.0 * h)


# ----------------------------------------------------------------------------- derivatives
@pytest.mark.parametrize("name", ALL)
def test_sigma_derivatives_match_central_differences_to_1e6_relative(name: str) -> None:
    c = curve(name)
    h = 1e-5
    for t in sample_thetas(c, 12, seed=1):
        d = c.derivatives(t)
        assert d.shape == (4, 3)
        for k in (1, 2, 3):
            fd = central(lambda x, k=k: c.derivatives(x)[k - 1], t, h)
            scale = 1.0 + np.linalg.norm(d[k])
            assert np.linalg.norm(fd - d[k]) <= 1e-6 * scale, (name, k, t)
        np.testing.assert_allclose(c.point_at(t), d[0], rtol=0, atol=0)


@pytest.mark.parametrize("name", ALL)
def test_frame_jet_first_and_second_derivatives_match_central_differences(name: str) -> None:
    c = curve(name)
    h = 1e-5
    for t in sample_thetas(c, 12, seed=2):
        F = c.frame_jet(t)
        assert F.shape == (3, 3, 3)
        fd1 = central(lambda x: c.frame_jet(x)[0], t, h)
        fd2 = central(lambda x: c.frame_jet(x)[1], t, h)
        assert np.abs(fd1 - F[1]).max() <= 1e-6 * (1.0 + np.abs(F[1]).max()), (name, t)
        assert np.abs(fd2 - F[2]).max() <= 1e-6 * (1.0 + np.abs(F[2]).max()), (name, t)


@pytest.mark.parametrize("name", ALL)
def test_arc_length_derivative_equals_speed(name: str) -> None:
    c = curve(name)
    h = 1e-5
    for t in sample_thetas(c, 12, seed=3):
        fd = (c.arc_length(t + h) - c.arc_length(t - h)) / (2 * h)
        speed = np.linalg.norm(c.derivatives(t)[1])
        assert abs(fd - speed) <= 1e-8 * speed, (name, t)


# ----------------------------------------------------------------------------- frames
@pytest.mark.parametrize("name", ALL)
def test_frame_is_orthonormal_right_handed_with_tangent_first(name: str) -> None:
    c = curve(name)
    for t in sample_thetas(c, 20, seed=4):
        F = c.frame_jet(t)[0]
        np.testing.assert_allclose(F.T @ F, np.eye(3), atol=1e-12)
        assert abs(np.linalg.det(F) - 1.0) <= 1e-12
        d1 = c.derivatives(t)[1]
        np.testing.assert_allclose(F[:, 0], d1 / np.linalg.norm(d1), atol=1e-13)


def twist_per_metre(c: Curve, t: float) -> float:
    """(de_⊥/dθ)·e_⋔ / ‖σ'‖: rotation rate of the frame about the tangent [rad/m]."""
    F = c.frame_jet(t)
    return float(F[1][:, 1] @ F[0][:, 2] / np.linalg.norm(c.derivatives(t)[1]))


def max_curvature(c: Curve, n: int = 400) -> float:
    ks = []
    for t in np.linspace(*c.domain[0], n):
        d = c.derivatives(t)
        ks.append(np.linalg.norm(np.cross(d[1], d[2])) / np.linalg.norm(d[1]) ** 3)
    return float(max(ks))


@pytest.mark.parametrize(
    ("name", "bound"),
    [
        ("line", 0.0),
        ("circle", 1e-14),
        ("helix", 1e-12),  # closed form: exactly rotation minimizing
        ("py_helix", 1e-9),  # generic frame on the 512-interval grid
        ("py_circle", 1e-9),
        ("spline_planar_closed", 1e-12),  # planar: in-plane normal, no twist at all
    ],
)
def test_transport_frame_twist_about_tangent_is_below_bound(name: str, bound: float) -> None:
    c = curve(name)
    tw = [abs(twist_per_metre(c, t)) for t in sample_thetas(c, 200, seed=5)]
    assert max(tw) <= bound, max(tw)


def test_open_spline_generic_frame_twist_is_below_2e6_of_max_curvature() -> None:
    c = curve("spline_open")
    kappa = max_curvature(c)
    tw = [abs(twist_per_metre(c, t)) for t in sample_thetas(c, 1000, seed=6, margin=0.0)]
    assert max(tw) <= 2e-6 * kappa, (max(tw), kappa)


def test_generic_frame_of_helix_matches_closed_form_rmf_to_1e8() -> None:
    c, ref = curve("py_helix"), curve("helix")
    for t in sample_thetas(c, 50, seed=7):
        assert np.abs(c.frame_jet(t) - ref.frame_jet(t)).max() <= 1e-8


def test_generic_frame_of_circle_matches_closed_form_outward_frame_to_1e8() -> None:
    c, ref = curve("py_circle"), curve("circle")
    for t in sample_thetas(c, 50, seed=8):
        assert np.abs(c.frame_jet(t) - ref.frame_jet(t)).max() <= 1e-8


def test_circle_frame_is_outward_radial_and_binormal_is_minus_plane_normal() -> None:
    c = curve("circle")
    n = c.normal
    for t in sample_thetas(c, 20, seed=9):
        p = c.point_at(t)
        F = c.frame(t)
        np.testing.assert_allclose(F[:, 1], (p - c.center) / c.radius, atol=1e-14)
        np.testing.assert_allclose(F[:, 2], -n, atol=1e-14)
        # counter-clockwise about the normal
        assert np.cross(p - c.center, c.derivatives(t)[1]) @ n > 0


def test_circle_with_z_normal_starts_on_x_axis_as_example_3() -> None:
    c = Circle([0.83, 0.0, 0.9], 0.15)
    np.testing.assert_allclose(c.point_at(0.0), [0.98, 0.0, 0.9], atol=1e-15)
    np.testing.assert_allclose(c.point_at(math.pi / 2), [0.83, 0.15, 0.9], atol=1e-15)
    np.testing.assert_allclose(c.frame(0.3)[:, 1], [math.cos(0.3), math.sin(0.3), 0], atol=1e-15)


def test_planar_closed_spline_normal_is_outward_and_binormal_is_minus_plane_normal() -> None:
    _, centre, nrm = tilted_circle_points()
    c = curve("spline_planar_closed")
    for t in sample_thetas(c, 50, seed=10):
        F = c.frame(t)
        radial = c.point_at(t) - centre
        assert F[:, 1] @ radial / np.linalg.norm(radial) > 0.999
        assert abs(F[:, 2] @ nrm + 1.0) <= 1e-12


def test_helix_frame_starts_outward_radial() -> None:
    c = curve("helix")
    F = c.frame(0.0)
    radial = c.point_at(0.0) - c.center
    radial -= (radial @ c.axis) * c.axis
    np.testing.assert_allclose(F[:, 1], radial / np.linalg.norm(radial), atol=1e-14)


@pytest.mark.parametrize("name", ["circle", "spline_planar_closed", "spline_trefoil", "py_circle"])
def test_closed_curve_frame_and_derivative_are_periodic(name: str) -> None:
    c = curve(name)
    lo, hi = c.domain[0]
    eps = 1e-7
    a, b = c.frame_jet(lo), c.frame_jet(hi - eps)
    assert np.abs(a[0] - b[0]).max() <= 10 * eps * (1 + np.abs(a[1]).max())
    assert np.abs(a[1] - b[1]).max() <= 10 * eps * (1 + np.abs(a[2]).max()) + 1e-9
    np.testing.assert_allclose(
        c.frame_jet(lo + 0.3 + 2 * c.period), c.frame_jet(lo + 0.3), rtol=0, atol=1e-9
    )


def test_trefoil_holonomy_is_spread_as_constant_twist_per_metre() -> None:
    c = curve("spline_trefoil")
    assert abs(c.holonomy) > 0.1  # a non-planar closed curve: the transported normal rotates
    expected = -c.holonomy / c.length
    tw = np.array([twist_per_metre(c, t) for t in sample_thetas(c, 300, seed=11, margin=0)])
    assert np.abs(tw - expected).max() <= 1e-5, (tw.min(), tw.max(), expected)


def test_initial_normal_option_sets_the_starting_normal() -> None:
    c = CubicSplineCurve(OPEN_POINTS, initial_normal=[0.0, 0.0, 1.0])
    F = c.frame(0.0)
    z = np.array([0.0, 0.0, 1.0])
    m = z - (z @ F[:, 0]) * F[:, 0]
    np.testing.assert_allclose(F[:, 1], m / np.linalg.norm(m), atol=1e-12)


def test_line_normal_option_and_default_rule() -> None:
    c = Line([0, 0, 0], [2, 0, 0])
    np.testing.assert_allclose(c.frame(0.5), [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=0)
    v = Line([0, 0, 0], [0, 0, 1])  # vertical: world x is used
    np.testing.assert_allclose(v.frame(0.1)[:, 1], [1, 0, 0])
    w = Line([0, 0, 0], [1, 1, 0], normal=[1, -1, 0.0])
    np.testing.assert_allclose(w.frame(0.0)[:, 1], np.array([1, -1, 0]) / math.sqrt(2))


# ----------------------------------------------------------------------------- arc length
def test_line_is_arc_length_parametrized() -> None:
    c = curve("line")
    for t in sample_thetas(c, 10, seed=12):
        assert c.arc_length(t) == pytest.approx(t, abs=1e-15)
        assert np.linalg.norm(c.derivatives(t)[1]) == pytest.approx(1.0, abs=1e-15)
    assert c.length == pytest.approx(np.linalg.norm([0.3, 0.3, 0.1]), rel=1e-15)


def test_circle_arc_length_is_r_theta_and_unwraps_whole_laps() -> None:
    c = curve("circle")
    assert c.length == pytest.approx(2 * math.pi * 0.15, rel=1e-15)
    for t in (0.1, 2.0, 6.0):
        assert c.arc_length(t) == pytest.approx(0.15 * t, rel=1e-14)
        assert c.arc_length(t + 2 * c.period) == pytest.approx(0.15 * t + 2 * c.length, rel=1e-14)
        assert c.arc_length(t - c.period) == pytest.approx(0.15 * t - c.length, rel=1e-14)


def test_helix_length_is_turns_times_turn_length() -> None:
    c = curve("helix")
    turn = math.hypot(2 * math.pi * 0.12, 0.05)
    assert c.length == pytest.approx(2.5 * turn, rel=1e-14)


@pytest.mark.parametrize("name", ["spline_open", "spline_trefoil"])
def test_spline_length_matches_dense_polyline_to_1e10_relative(name: str) -> None:
    c = curve(name)
    t = np.linspace(*c.domain[0], 200001)
    pts = np.array([c.point_at(x) for x in t[::50]])  # coarse check of point_at
    dense = c._derivatives_grid(t)[:, 0]
    np.testing.assert_allclose(pts, dense[::50], atol=1e-15)
    fine = np.sum(np.linalg.norm(np.diff(dense, axis=0), axis=1))
    coarse = np.sum(np.linalg.norm(np.diff(dense[::2], axis=0), axis=1))
    poly = (4.0 * fine - coarse) / 3.0  # Richardson: the polyline error is O(h²)
    assert c.length == pytest.approx(poly, rel=1e-10)
    assert c.arc_length(c.domain[0, 1]) == pytest.approx(c.length, rel=1e-13)


# ----------------------------------------------------------------------------- splines
def test_spline_interpolates_points_at_chord_length_knots() -> None:
    c = curve("spline_open")
    chords = np.linalg.norm(np.diff(OPEN_POINTS, axis=0), axis=1)
    np.testing.assert_allclose(c.knots, np.r_[0, np.cumsum(chords)], rtol=1e-15)
    for k, p in zip(c.knots, OPEN_POINTS, strict=True):
        np.testing.assert_allclose(c.point_at(k), p, atol=1e-14)


def test_closed_spline_is_periodic_c2_and_accepts_repeated_first_point() -> None:
    pts = trefoil_points()
    c = CubicSplineCurve(np.vstack([pts, pts[:1]]), closed=True)
    assert c.closed and len(c.points) == len(pts)
    lo, hi = c.domain[0]
    a = c.derivatives(lo)
    b = c.derivatives(hi - 1e-9)
    np.testing.assert_allclose(a[:3], b[:3], atol=1e-7)


def test_non_regular_spline_is_rejected() -> None:
    # chord parametrization of a back-and-forth polyline: x(θ) = θ(2 − θ) has x'(1) = 0
    with pytest.raises(InvalidGeometry, match="not regular"):
        CubicSplineCurve([[0, 0, 0], [1, 0, 0], [0, 0, 0]])
    # collinear back-and-forth: x(θ) turns around inside a piece, between grid nodes
    with pytest.raises(InvalidGeometry, match="not regular") as info:
        CubicSplineCurve([[0, 0, 0], [1, 0, 0], [0.5, 0, 0], [2, 0, 0]])
    assert info.value.name == "points"


def test_non_regular_user_curve_is_rejected_when_its_frame_is_built() -> None:
    class Cusp(Curve):
        def __init__(self) -> None:
            super().__init__((-1.0, 1.0), False)

        def derivatives(self, theta: float) -> np.ndarray:
            t = float(theta)
            return np.array([[t**3, t**2, 0], [3 * t**2, 2 * t, 0], [6 * t, 2, 0], [6, 0, 0]])

    with pytest.raises(InvalidGeometry, match="not regular"):
        Cusp().frame_jet(0.5)


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("build", "param"),
    [
        (lambda: Circle([0, 0, 0], 0.0), "radius"),
        (lambda: Circle([0, 0, 0], -0.1), "radius"),
        (lambda: Circle([0, 0, 0], math.nan), "radius"),
        (lambda: Circle([0, 0, 0], 0.1, normal=[0, 0, 0]), "normal"),
        (lambda: Circle([0, 0], 0.1), "center"),
        (lambda: Circle([0, 0, math.inf], 0.1), "center"),
        (lambda: Circle([0, 0, 0], 0.1, normal=[0, 0, 1], reference=[0, 0, 2]), "reference"),
        (lambda: Line([0, 0, 0], [0, 0, 0]), "end"),
        (lambda: Line([0, 0, 0], [1, 0, 0], normal=[2, 0, 0]), "normal"),
        (lambda: Line([0, 0, math.nan], [1, 0, 0]), "start"),
        (lambda: Helix([0, 0, 0], 0.0, 0.1, 2), "radius"),
        (lambda: Helix([0, 0, 0], 0.1, 0.0, 2), "pitch"),
        (lambda: Helix([0, 0, 0], 0.1, 0.1, 0), "turns"),
        (lambda: Helix([0, 0, 0], 0.1, 0.1, 2, axis=[0, 0, 0]), "axis"),
        (lambda: CubicSplineCurve([[0, 0, 0]]), "points"),
        (lambda: CubicSplineCurve([[0, 0, 0], [1, 0, 0]], closed=True), "points"),
        (lambda: CubicSplineCurve([[0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 1, 0]]), "points"),
        (lambda: CubicSplineCurve([[0, 0], [1, 0], [2, 1]]), "points"),
        (lambda: CubicSplineCurve([[0, 0, 0], [1, math.nan, 0], [2, 1, 0]]), "points"),
        (lambda: CubicSplineCurve(OPEN_POINTS, bc_type="periodic"), "bc_type"),
        (lambda: CubicSplineCurve(OPEN_POINTS, subdivisions=1), "subdivisions"),
        (lambda: CubicSplineCurve(OPEN_POINTS, initial_normal=curve("spline_open").frame(0)[:, 0]),
         "initial_normal"),
        (lambda: Line([0, 0, 0], [1, 0, 0], orientation=[0, 1]), "orientation"),
        (lambda: Line([0, 0, 0], [1, 0, 0], orientation=ConstantOrientation([0, 0, 0], k=2)),
         "orientation"),
    ],
)  # fmt: skip
def test_bad_parameters_raise_invalid_geometry_naming_the_parameter(build, param: str) -> None:
    with pytest.raises(InvalidGeometry) as info:
        build()
    assert info.value.name == param
    assert param in str(info.value)


def test_duplicate_point_message_names_the_indices() -> None:
    with pytest.raises(InvalidGeometry, match=r"points\[1\] and points\[2\]"):
        CubicSplineCurve([[0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 1, 0]])


def test_non_finite_theta_is_rejected() -> None:
    with pytest.raises(ConfigurationError, match="theta"):
        curve("circle").derivatives(math.nan)


def test_orientation_euler_angles_become_constant_orientation_with_k1() -> None:
    c = Circle([0, 0, 0], 0.1, orientation=[0.0, math.pi / 4, math.pi - 0.1])
    assert isinstance(c.orientation, ConstantOrientation) and c.orientation.k == 1
    np.testing.assert_allclose(
        c.orientation.jet(np.zeros(1)).euler_zyx, [0, math.pi / 4, math.pi - 0.1]
    )
    assert Line([0, 0, 0], [1, 0, 0]).orientation is None


def test_curve_contract_attributes() -> None:
    for name in ALL:
        c = curve(name)
        assert c.k == 1
        assert c.domain.shape == (1, 2)
        assert c.period == pytest.approx(c.domain[0, 1] - c.domain[0, 0])
    assert curve("circle").closed and not curve("helix").closed
