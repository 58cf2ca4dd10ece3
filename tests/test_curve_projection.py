"""Closest-point problem (4) on curves: closed forms, brute force, fixed points, feasibility."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from vfix.errors import ConfigurationError
from vfix.geometry.circle import Circle
from vfix.geometry.curve import Curve, CurveProjection
from vfix.geometry.helix import Helix
from vfix.geometry.line import Line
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


def closed_points(n: int = 10) -> np.ndarray:
    """A closed non-planar loop (bean shape with vertical wave)."""
    t = np.linspace(0.0, 2 * np.pi, n + 1)[:-1]
    r = 0.2 + 0.05 * np.cos(2 * t)
    return np.c_[0.9 + r * np.cos(t), r * np.sin(t), 1.0 + 0.04 * np.sin(3 * t)]


class PyCurve(Curve):
    """User-defined curve (Python derivatives): exercises the generic projection."""

    def __init__(self, inner: Curve) -> None:
        self.inner = inner
        super().__init__(tuple(inner.domain[0]), inner.closed)

    def derivatives(self, theta: float) -> np.ndarray:
        return self.inner.derivatives(theta)


def random_unit_normals(F: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    phi = rng.uniform(0, 2 * np.pi)
    return math.cos(phi) * F[:, 1] + math.sin(phi) * F[:, 2]


# ----------------------------------------------------------------------------- closed forms
def test_line_projection_is_clipped_dot_product_and_ends_are_infeasible() -> None:
    a, b = np.array([0.8, -0.1, 0.9]), np.array([1.1, 0.2, 1.0])
    c = Line(a, b)
    t_hat = (b - a) / np.linalg.norm(b - a)
    rng = np.random.default_rng(0)
    for _ in range(200):
        y = a + rng.uniform(-0.5, 1.5) * (b - a) + rng.normal(scale=0.1, size=3)
        s = float((y - a) @ t_hat)
        pr = c.closest_point(y)
        theta = min(max(s, 0.0), c.length)
        assert pr.theta == pytest.approx(theta, abs=1e-14)
        np.testing.assert_allclose(pr.point, a + theta * t_hat, atol=1e-14)
        assert pr.distance == pytest.approx(np.linalg.norm(y - pr.point), abs=1e-15)
        assert pr.feasible == (0.0 < s < c.length)
        if pr.feasible:
            assert pr.beta == pytest.approx(1.0, abs=1e-15)
            assert pr.denominator == pytest.approx(1.0, abs=1e-15)
            r = y - pr.point
            np.testing.assert_allclose(pr.xi, [pr.frame[:, 1] @ r, pr.frame[:, 2] @ r])
            assert math.hypot(*pr.xi) == pytest.approx(pr.distance, rel=1e-12)


def test_circle_projection_closed_form_with_beta_r_over_rho() -> None:
    c = Circle([0.83, 0.0, 0.9], 0.15, normal=[0.2, -0.3, 1.0])
    rng = np.random.default_rng(1)
    for _ in range(200):
        y = c.center + rng.normal(scale=0.2, size=3)
        q = y - c.center
        x, z = q @ c.u, q @ c.v
        rho = math.hypot(x, z)
        h_axis = q @ c.normal
        pr = c.closest_point(y, theta0=rng.uniform(0, 7))  # warm start irrelevant
        assert pr.theta == pytest.approx(math.atan2(z, x) % (2 * math.pi), abs=1e-13)
        assert pr.distance == pytest.approx(math.hypot(rho - 0.15, h_axis), abs=1e-14)
        assert pr.denominator == pytest.approx(0.15 * rho, rel=1e-12)
        assert pr.beta == pytest.approx(0.15 / rho, rel=1e-12)
        assert pr.feasible
        np.testing.assert_allclose(pr.xi, [rho - 0.15, -h_axis], atol=1e-14)


def test_circle_centre_and_axis_are_infeasible() -> None:
    c = Circle([0.83, 0.0, 0.9], 0.15)
    for y in ([0.83, 0.0, 0.9], [0.83, 0.0, 1.3], [0.83, 1e-15, 0.5]):
        pr = c.closest_point(y, theta0=1.0)
        assert not pr.feasible
        assert pr.theta == pytest.approx(1.0)
        assert pr.distance == pytest.approx(np.linalg.norm(np.asarray(y) - pr.point))


@pytest.mark.parametrize("generic", [False, True])
def test_helix_points_offset_along_the_normal_plane_project_back(generic: bool) -> None:
    """y = σ(θ) + ρ(cos φ e_⊥ + sin φ e_⋔), ρ < 0.5 × (radius of curvature): θ* = θ, d = ρ."""
    h = Helix([0.9, 0.0, 0.8], 0.12, 0.05, 2.5, axis=[0.1, 0.2, 1.0])
    c: Curve = PyCurve(h) if generic else h
    b = 0.05 / (2 * math.pi)
    rho_max = 0.5 * min((0.12**2 + b**2) / 0.12, 0.05 / 2)  # curvature radius, half the pitch
    rng = np.random.default_rng(2)
    lo, hi = c.domain[0]
    for _ in range(60 if generic else 300):
        t = rng.uniform(lo + 0.3, hi - 0.3)
        rho = rng.uniform(0, rho_max)
        y = c.point_at(t) + rho * random_unit_normals(c.frame(t), rng)
        for pr in (c.closest_point(y), c.closest_point(y, theta0=t + 0.2)):
            assert pr.feasible
            assert pr.theta == pytest.approx(t, abs=1e-9)
            assert pr.distance == pytest.approx(rho, abs=1e-12)


def test_helix_point_beyond_the_last_turn_is_an_infeasible_endpoint() -> None:
    c = Helix([0.0, 0.0, 0.0], 0.1, 0.05, 2.0)
    end = c.point_at(c.domain[0, 1])
    pr = c.closest_point(end + np.array([0.0, 0.0, 0.03]))
    assert not pr.feasible
    assert pr.theta == pytest.approx(c.domain[0, 1])


# ----------------------------------------------------------------------------- brute force
def brute_force(spline: CubicSpline, lo: float, hi: float, ys: np.ndarray, closed: bool):
    """Independent global minimum: dense sampling + vectorized golden-section refinement."""
    n = 20001
    ts = np.linspace(lo, hi, n)
    pts = spline(ts)
    step = ts[1] - ts[0]
    best_d = np.full(len(ys), np.inf)
    best_t = np.zeros(len(ys))
    pp = np.sum(pts * pts, axis=1)
    m = len(ys)
    order = np.zeros((m, 2), dtype=np.int64)
    valid_min = np.zeros((m, 2), dtype=bool)
    for a0 in range(0, m, 200):  # the two best discrete local minima of every row, chunked
        yc = ys[a0 : a0 + 200]
        d2 = np.sum(yc * yc, axis=1)[:, None] - 2.0 * yc @ pts.T + pp[None, :]
        left = np.roll(d2, 1, axis=1)
        right = np.roll(d2, -1, axis=1)
        if closed:  # samples 0 and n-1 coincide
            left[:, 0] = d2[:, -2]
            right[:, -1] = d2[:, 1]
        else:
            left[:, 0] = np.inf
            right[:, -1] = np.inf
        masked = np.where((d2 <= left) & (d2 <= right), d2, np.inf)
        idx = np.argpartition(masked, 1, axis=1)[:, :2]
        order[a0 : a0 + 200] = idx
        valid_min[a0 : a0 + 200] = np.isfinite(np.take_along_axis(masked, idx, axis=1))
    gr = (math.sqrt(5) - 1) / 2
    for k in range(2):
        idx = order[:, k]
        valid = valid_min[:, k]
        a = ts[idx] - step
        b = ts[idx] + step
        if not closed:
            a = np.maximum(a, lo)
            b = np.minimum(b, hi)
        for _ in range(80):
            c1 = b - gr * (b - a)
            c2 = a + gr * (b - a)
            f1 = np.sum((ys - spline(c1)) ** 2, axis=1)
            f2 = np.sum((ys - spline(c2)) ** 2, axis=1)
            left_better = f1 < f2
            b = np.where(left_better, c2, b)
            a = np.where(left_better, a, c1)
        t = 0.5 * (a + b)
        d = np.linalg.norm(ys - spline(t), axis=1)
        upd = valid & (d < best_d)
        best_d = np.where(upd, d, best_d)
        best_t = np.where(upd, t, best_t)
    return best_t, best_d


@pytest.mark.parametrize("closed", [False, True])
def test_cold_start_matches_dense_brute_force_on_1000_points_to_1e9_m(closed: bool) -> None:
    pts = closed_points() if closed else OPEN_POINTS
    c = CubicSplineCurve(pts, closed=closed)
    ext = np.vstack([pts, pts[:1]]) if closed else pts
    ref = CubicSpline(c.knots, ext, axis=0, bc_type="periodic" if closed else "not-a-knot")
    rng = np.random.default_rng(3 + closed)
    lo, hi = c.domain[0]
    kappa = max(
        np.linalg.norm(np.cross(d[1], d[2])) / np.linalg.norm(d[1]) ** 3
        for d in (c.derivatives(t) for t in np.linspace(lo, hi, 500))
    )
    m = 1000
    ys = np.empty((m, 3))
    margin = 0.0 if closed else 0.05 * (hi - lo)
    for i in range(m):
        t = rng.uniform(lo + margin, hi - margin)
        rho = rng.uniform(0.0, 0.5 / kappa)
        ys[i] = c.point_at(t) + rho * random_unit_normals(c.frame(t), rng)
    t_ref, d_ref = brute_force(ref, lo, hi, ys, closed)
    for y, tr, dr in zip(ys, t_ref, d_ref, strict=True):
        pr = c.closest_point(y)
        assert pr.feasible
        assert pr.distance <= dr + 1e-12  # never farther than the brute-force optimum
        assert abs(pr.distance - dr) <= 1e-9
        gap = abs(pr.theta - tr)
        if closed:
            gap = min(gap, c.period - gap)
        assert gap <= 1e-5


@pytest.mark.parametrize("closed", [False, True])
def test_projection_is_never_farther_than_any_sampled_curve_point(closed: bool) -> None:
    c = CubicSplineCurve(closed_points() if closed else OPEN_POINTS, closed=closed)
    samples = c._derivatives_grid(np.linspace(*c.domain[0], 5001))[:, 0]
    rng = np.random.default_rng(5)
    for _ in range(200):
        y = samples[rng.integers(len(samples))] + rng.normal(scale=0.15, size=3)
        pr = c.closest_point(y)
        assert pr.distance <= np.min(np.linalg.norm(samples - y, axis=1)) + 1e-15


@pytest.mark.parametrize("closed", [False, True])
def test_projecting_the_projection_is_a_fixed_point(closed: bool) -> None:
    c = CubicSplineCurve(closed_points() if closed else OPEN_POINTS, closed=closed)
    rng = np.random.default_rng(6)
    lo, hi = c.domain[0]
    for _ in range(100):
        t = rng.uniform(lo + 0.05, hi - 0.05)
        y = c.point_at(t) + 0.01 * random_unit_normals(c.frame(t), rng)
        pr = c.closest_point(y, theta0=t)
        again = c.closest_point(pr.point, theta0=pr.theta)
        cold = c.closest_point(pr.point)
        for p2 in (again, cold):
            assert p2.theta == pytest.approx(pr.theta, abs=1e-9)
            assert p2.distance <= 1e-12
            assert p2.beta == pytest.approx(1.0, abs=1e-9)


def test_warm_start_recovers_from_a_poor_initial_guess_on_closed_spline() -> None:
    c = CubicSplineCurve(closed_points(), closed=True)
    rng = np.random.default_rng(7)
    for _ in range(100):
        t = rng.uniform(*c.domain[0])
        y = c.point_at(t) + 0.01 * random_unit_normals(c.frame(t), rng)
        pr = c.closest_point(y, theta0=t + 0.3 * c.period)
        # converges to a local minimum: stationary, h > 0
        r = y - pr.point
        assert abs(c.derivatives(pr.theta)[1] @ r) <= 1e-12
        assert pr.feasible and pr.denominator > 0


def test_warm_and_cold_start_agree_near_the_curve() -> None:
    c = CubicSplineCurve(OPEN_POINTS)
    rng = np.random.default_rng(8)
    for _ in range(100):
        t = rng.uniform(0.05, c.domain[0, 1] - 0.05)
        y = c.point_at(t) + 0.02 * random_unit_normals(c.frame(t), rng)
        w, k = c.closest_point(y, theta0=t + 0.01), c.closest_point(y)
        assert w.theta == pytest.approx(k.theta, abs=1e-10)


def test_generic_python_curve_projection_matches_compiled_projection() -> None:
    s = CubicSplineCurve(closed_points(), closed=True)
    g = PyCurve(s)
    rng = np.random.default_rng(9)
    for _ in range(30):
        y = s.point_at(rng.uniform(0, s.period)) + rng.normal(scale=0.02, size=3)
        a, b = s.closest_point(y), g.closest_point(y)
        assert a.distance == pytest.approx(b.distance, abs=1e-12)
        assert a.theta == pytest.approx(b.theta, abs=1e-8)
        assert a.feasible == b.feasible


# ----------------------------------------------------------------------------- feasibility
def test_open_spline_points_past_either_end_are_infeasible_endpoints() -> None:
    c = CubicSplineCurve(OPEN_POINTS)
    lo, hi = c.domain[0]
    for t_end, sign in ((lo, -1.0), (hi, 1.0)):
        d = c.derivatives(t_end)
        tangent = d[1] / np.linalg.norm(d[1])
        y = d[0] + sign * 0.05 * tangent
        near = t_end - sign * 0.05
        for pr in (c.closest_point(y), c.closest_point(y, theta0=near)):
            assert not pr.feasible
            assert pr.theta == t_end


def test_line_point_past_the_end_is_infeasible_endpoint() -> None:
    c = Line([0, 0, 0], [1, 0, 0])
    pr = c.closest_point([1.2, 0.1, 0.0])
    assert not pr.feasible and pr.theta == 1.0
    assert pr.distance == pytest.approx(math.hypot(0.2, 0.1))


def test_denominator_shrinks_as_one_minus_rho_kappa_towards_the_centre_of_curvature() -> None:
    """y = σ(t) + ρN: h = ‖σ'‖²(1 − ρκ) > 0 below the radius of curvature; at the centre of
    curvature (ρκ = 1) the solution at t is degenerate: reported infeasible, or a different,
    closer foot point is found."""
    c = CubicSplineCurve(closed_points(), closed=True)
    for t in (0.4, 0.9, 1.2):
        d = c.derivatives(t)
        sp2 = float(d[1] @ d[1])
        kn = c.frame_jet(t)[1][:, 0] / math.sqrt(sp2)  # curvature vector κN
        kappa = float(np.linalg.norm(kn))
        normal = kn / kappa
        for frac in (0.2, 0.5, 0.8, 0.95):
            pr = c.closest_point(d[0] + frac / kappa * normal, theta0=t)
            assert pr.theta == pytest.approx(t, abs=1e-9)
            assert pr.denominator == pytest.approx(sp2 * (1.0 - frac), rel=1e-8)
            assert pr.beta == pytest.approx(1.0 / (1.0 - frac), rel=1e-8)
            assert pr.feasible
        pr = c.closest_point(d[0] + normal / kappa, theta0=t)
        if abs(pr.theta - t) <= 1e-6:
            assert not pr.feasible or pr.beta > 1e6  # h vanishes up to round-off
        else:
            assert pr.feasible and pr.distance < 1.0 / kappa


def test_projection_result_types_and_shapes() -> None:
    pr = Circle([0, 0, 0], 1.0).closest_point(np.array([2.0, 0.0, 0.0]))
    assert isinstance(pr, CurveProjection)
    assert isinstance(pr.theta, float) and isinstance(pr.beta, float)
    assert isinstance(pr.feasible, bool)
    assert pr.point.shape == (3,) and pr.frame.shape == (3, 3) and pr.xi.shape == (2,)
    assert pr.distance >= 0.0


@pytest.mark.parametrize(
    "curve", [Line([0, 0, 0], [1, 0, 0]), Circle([0, 0, 0], 1.0), CubicSplineCurve(OPEN_POINTS)]
)
def test_non_finite_or_misshaped_input_raises_configuration_error(curve: Curve) -> None:
    with pytest.raises(ConfigurationError, match="y must be finite"):
        curve.closest_point(np.array([math.nan, 0.0, 0.0]))
    with pytest.raises(ConfigurationError, match="shape"):
        curve.closest_point([0.0, 0.0])
    with pytest.raises(ConfigurationError, match="theta0"):
        curve.closest_point([0.0, 0.0, 0.0], theta0=math.inf)
