"""Manifolds fitted to data (vfix.geometry.fitting): accuracy against a known truth on noisy,
unevenly sampled data with a hole and outliers; derivatives; primitives; bad data; the hard
fixture on a fitted surface in closed loop on the plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from vfix.errors import InvalidGeometry
from vfix.geometry import (
    BSplineSurface,
    Cylinder,
    PiecewiseCubicCurve,
    Plane,
    Sphere,
    fit_curve,
    fit_cylinder,
    fit_plane,
    fit_sphere,
    fit_surface,
)

SIGMA = 1e-4  # [m] noise per coordinate
RMS_BOUND = 5e-5
MAX_BOUND = 2e-4


def _corrupt(rng: np.random.Generator, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """σ = 0.1 mm Gaussian noise and 2 % outliers displaced 1–5 mm in random directions."""
    P = P + rng.normal(0.0, SIGMA, P.shape)
    out = rng.random(len(P)) < 0.02
    d = rng.normal(size=(int(out.sum()), 3))
    P[out] += d / np.linalg.norm(d, axis=1)[:, None] * rng.uniform(1e-3, 5e-3, (len(d), 1))
    return P, out


# ------------------------------------------------------------------------------- curves
R_H, PITCH = 0.08, 0.03
HOLE = (4.0, 4.4)  # [rad] no samples there


def _helix(t: np.ndarray) -> np.ndarray:
    return np.column_stack([0.9 + R_H * np.cos(t), R_H * np.sin(t), 0.8 + PITCH * t / (2 * np.pi)])


@pytest.fixture(scope="module")
def seam():
    """A helix-like seam: 2000 ordered samples over 2.5 turns, density rising ~3x along it,
    a 32 mm gap, noise and outliers."""
    rng = np.random.default_rng(1)
    T = 2.5 * 2 * np.pi
    t = np.sort(T * rng.random(2200) ** 1.3)
    t = t[(t < HOLE[0]) | (t > HOLE[1])][:2000]
    P, out = _corrupt(rng, _helix(t))
    return t, P, out, fit_curve(P)


def test_fitted_seam_is_within_0p05mm_rms_and_0p2mm_max_of_the_true_helix(seam):
    t, P, out, curve = seam
    assert isinstance(curve, PiecewiseCubicCurve)
    # the truth over the supported domain (within 1 mm of a sample along the seam)
    tt = np.linspace(t.min(), t.max(), 600)
    gap = np.min(np.abs(tt[:, None] - t[None, :]), axis=1) * R_H
    truth = _helix(tt[gap < 1e-3])
    d = np.array([curve.closest_point(y).distance for y in truth])
    rms, mx = float(np.sqrt(np.mean(d**2))), float(d.max())
    print(f"seam: truth→fit RMS {1e3 * rms:.4f} mm, max {1e3 * mx:.4f} mm; ", end="")
    print(curve.fit_report.summary())
    assert rms < RMS_BOUND and mx < MAX_BOUND
    # the fit's own points are on the truth too (dense truth: sample spacing 4 µm)
    dense = _helix(np.linspace(t.min(), t.max(), 300_000))
    th = np.linspace(*curve.domain[0], 3000)
    pts = np.array([curve.point_at(x) for x in th])
    foot = np.array([curve.closest_point(p).theta for p in truth[::10]])
    inside = (th > foot.min()) & (th < foot.max())
    dd, _ = cKDTree(dense).query(pts[inside])
    assert np.sqrt(np.mean(dd**2)) < RMS_BOUND
    # the report: σ recovered within 20 %, ≥ 80 % of the gross outliers rejected, RMS ≈ √2 σ
    rep = curve.fit_report
    assert rep.noise == pytest.approx(SIGMA, rel=0.2)
    far = out & (np.linalg.norm(P - _helix(t), axis=1) > 1e-3)
    assert np.mean(~rep.inliers[far]) > 0.8
    assert rep.rms == pytest.approx(math.sqrt(2) * SIGMA, rel=0.2)
    assert rep.residuals.shape == (len(P),) and rep.parameters.shape == (len(P), 1)


def test_fitted_curve_is_arc_length_like_with_derivatives_matching_finite_differences(seam):
    curve = seam[3]
    lo, hi = curve.domain[0]
    rng = np.random.default_rng(0)
    h = 1e-5
    for x in rng.uniform(lo + 0.01, hi - 0.01, 12):
        D = curve.derivatives(x)
        Dp, Dm = curve.derivatives(x + h), curve.derivatives(x - h)
        for k in range(3):
            fd = (Dp[k] - Dm[k]) / (2 * h)
            assert np.allclose(fd, D[k + 1], atol=1e-6 * max(1.0, np.abs(D[k + 1]).max()))
        assert 0.9 < np.linalg.norm(D[1]) < 1.1  # θ ≈ arc length
        F = curve.frame_jet(x)
        assert np.allclose(F[0].T @ F[0], np.eye(3), atol=1e-12)
        Fp, Fm = curve.frame_jet(x + h), curve.frame_jet(x - h)
        assert np.allclose((Fp[0] - Fm[0]) / (2 * h), F[1], atol=1e-5)
    # C²: σ, σ', σ'' continuous across every knot
    for k in curve.knots[1:-1]:
        a, b = curve.derivatives(k - 1e-9), curve.derivatives(k + 1e-9)
        assert np.allclose(a[:3], b[:3], atol=1e-6)


def test_closed_noisy_loop_fits_a_periodic_curve_with_a_periodic_frame():
    rng = np.random.default_rng(4)
    s = np.sort(rng.uniform(0, 2 * np.pi, 800))
    r = 0.1 + 0.01 * np.cos(3 * s)
    truth = np.column_stack([0.9 + r * np.cos(s), r * np.sin(s), 0.8 + 0.01 * np.sin(2 * s)])
    P, _ = _corrupt(rng, truth)
    c = fit_curve(P, closed=True)
    lo, hi = c.domain[0]
    assert c.closed
    assert np.allclose(c.derivatives(lo)[:3], c.derivatives(hi)[:3], atol=1e-7)
    assert np.allclose(c.frame_jet(lo)[0], c.frame_jet(hi)[0], atol=1e-7)
    u = np.linspace(0, 2 * np.pi, 400_000)
    ru = 0.1 + 0.01 * np.cos(3 * u)
    dense = cKDTree(
        np.column_stack([0.9 + ru * np.cos(u), ru * np.sin(u), 0.8 + 0.01 * np.sin(2 * u)])
    )
    pts = np.array([c.point_at(x) for x in np.linspace(lo, hi, 2000)])
    d, _ = dense.query(pts)
    assert np.sqrt(np.mean(d**2)) < RMS_BOUND and d.max() < MAX_BOUND


def test_given_smoothing_is_the_noise_level_used():
    rng = np.random.default_rng(5)
    t = np.linspace(0, 6, 500)
    P, _ = _corrupt(rng, _helix(t))
    c = fit_curve(P, smoothing=2e-4)
    assert c.fit_report.noise == 2e-4 and not c.fit_report.details["noise_estimated"]
    # twice the true noise allowed: a smoother fit (fewer effective degrees of freedom) whose
    # residual sum of squares stays within 2σ²(N − dof)
    gcv = fit_curve(P)
    assert c.fit_report.details["dof"] < 0.8 * gcv.fit_report.details["dof"]
    r = c.fit_report.residuals[c.fit_report.inliers]
    assert np.sum(r**2) <= 2 * 2e-4**2 * (len(r) - c.fit_report.details["dof"]) * 1.01


# ----------------------------------------------------------------------------- surfaces
def _params(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) in [0, 1]², density ~1/a^0.3 (uneven), a hole of radius 0.06 at (0.6, 0.5)."""
    a, b = rng.random(2 * n) ** 1.4, rng.random(2 * n)
    keep = (a - 0.6) ** 2 + (b - 0.5) ** 2 > 0.06**2
    return a[keep][:n], b[keep][:n]


def _saddle(a, b):
    x, y = 0.2 * a - 0.1, 0.2 * b - 0.1
    return np.column_stack([0.85 + x, y, 0.8 + (x**2 - y**2) / 0.6])


def _cylinder_section(a, b):  # R = 80 mm, 120°, 200 mm long
    ang = -np.pi / 3 + 2 * np.pi / 3 * a
    return np.column_stack([0.9 + 0.08 * np.cos(ang), 0.08 * np.sin(ang), 0.7 + 0.2 * b])


def _sphere_cap(a, b):  # R = 100 mm, 50° half angle
    r, phi = np.sin(np.radians(50)) * np.sqrt(a), 2 * np.pi * b
    x, y = 0.1 * r * np.cos(phi), 0.1 * r * np.sin(phi)
    return np.column_stack([0.9 + x, y, 0.7 + np.sqrt(0.01 - x**2 - y**2)])


@pytest.mark.parametrize("shape", [_saddle, _cylinder_section, _sphere_cap])
def test_fitted_surface_is_within_0p05mm_rms_and_0p2mm_max_of_the_truth(shape):
    rng = np.random.default_rng(3)
    a, b = _params(rng, 6000)
    truth_pts = shape(a, b)
    P, out = _corrupt(rng, truth_pts)
    s = fit_surface(P)
    assert isinstance(s, BSplineSurface)
    rep = s.fit_report
    # truth samples over the supported domain: within 2 mm of a data point (the hole's
    # interior is reported separately) and with their foot inside the trimmed domain
    a2, b2 = rng.random(4000) ** 1.4, rng.random(4000)
    T = shape(a2, b2)
    near = cKDTree(truth_pts).query(T)[0] < 2e-3
    d, d_hole = [], []
    for y, nr in zip(T[:800], near[:800], strict=True):
        pr = s.closest_point(y)
        if pr.feasible:
            (d if nr else d_hole).append(abs(pr.distance))
    d = np.array(d)
    rms, mx = float(np.sqrt(np.mean(d**2))), float(d.max())
    print(f"{shape.__name__}: truth→fit RMS {1e3 * rms:.4f} mm, max {1e3 * mx:.4f} mm over "
          f"{len(d)} samples; in the hole max {1e3 * max(d_hole, default=0):.3f} mm; "
          f"{rep.summary()}; domain {np.round(s.domain, 3).tolist()}")  # fmt: skip
    assert len(d) > 400
    assert rms < RMS_BOUND and mx < MAX_BOUND
    assert rep.noise == pytest.approx(SIGMA, rel=0.25)
    far = out & (np.abs(rep.residuals) > 1e-3)
    assert np.all(~rep.inliers[far])
    assert rep.rms == pytest.approx(SIGMA, rel=0.25)


def test_surface_derivatives_match_finite_differences_and_projection_is_a_fixed_point():
    rng = np.random.default_rng(6)
    a, b = _params(rng, 3000)
    s = fit_surface(_corrupt(rng, _saddle(a, b))[0])
    h = 1e-6
    for th in rng.uniform(0.2, 0.8, (6, 2)):
        j = s.derivatives(th)
        for i in range(2):
            e = np.zeros(2)
            e[i] = h
            jp, jm = s.derivatives(th + e), s.derivatives(th - e)
            assert np.allclose((jp.p - jm.p) / (2 * h), j.d1[i], atol=1e-7)
            assert np.allclose((jp.d1 - jm.d1) / (2 * h), j.d2[i], atol=1e-5)
            assert np.allclose(
                (jp.d2 - jm.d2) / (2 * h), j.d3[i], atol=1e-3 * np.abs(j.d3).max() + 1e-6
            )
        y = s.point_at(th) + 0.005 * s.normal_at(th)
        pr = s.closest_point(y)
        assert np.allclose(pr.theta, th, atol=1e-9) and pr.distance == pytest.approx(0.005)
        assert np.allclose(s.closest_point(pr.point).theta, pr.theta, atol=1e-9)


def test_trimmed_bspline_projects_into_its_domain_and_pins_at_its_edges():
    P = np.zeros((7, 7, 3))
    for i in range(7):
        for j in range(7):
            P[i, j] = [0.1 * i, 0.1 * j, 0.02 * math.sin(i + j)]
    dom = [[0.2, 0.7], [0.1, 0.9]]
    s = BSplineSurface(P, domain=dom)
    full = BSplineSurface(P)
    rng = np.random.default_rng(0)
    g = np.linspace(0, 1, 201)
    A, B = np.meshgrid(np.linspace(0.2, 0.7, 201), np.linspace(0.1, 0.9, 201), indexing="ij")
    dense = s.points(np.column_stack([A.ravel(), B.ravel()]))
    for _ in range(40):
        y = full.point_at(rng.uniform(0, 1, 2)) + rng.normal(0, 0.02, 3)
        pr = s.closest_point(y)
        assert dom[0][0] <= pr.theta[0] <= dom[0][1] and dom[1][0] <= pr.theta[1] <= dom[1][1]
        assert np.linalg.norm(y - pr.point) <= np.min(np.linalg.norm(dense - y, axis=1)) + 1e-12
        on_edge = np.isclose(pr.theta, np.array(dom)[:, 0]) | np.isclose(
            pr.theta, np.array(dom)[:, 1]
        )
        if np.any(on_edge):
            assert not pr.feasible
    assert g.size and full.closest_point(full.point_at([0.05, 0.5])).feasible
    with pytest.raises(InvalidGeometry, match=r"inside \[0, 1\]"):
        BSplineSurface(P, domain=[[-0.1, 0.5], [0, 1]])


def test_trim_support_keeps_a_disk_inside_its_data_and_bbox_keeps_everything():
    rng = np.random.default_rng(7)
    r, phi = np.sqrt(rng.random(4000)) * 0.1, rng.uniform(0, 2 * np.pi, 4000)
    P = np.column_stack([0.9 + r * np.cos(phi), r * np.sin(phi), 0.8 + 0.1 * r**2])
    s = fit_surface(P)
    corners = s.points(np.array([[a, b] for a in s.domain[0] for b in s.domain[1]]))
    assert np.all(np.hypot(corners[:, 0] - 0.9, corners[:, 1]) <= 0.1 + 1e-3)
    assert np.array_equal(fit_surface(P, trim="bbox").domain, [[0, 1], [0, 1]])


# ---------------------------------------------------------------------------- primitives
def test_primitive_fits_recover_plane_sphere_cylinder_through_outliers():
    rng = np.random.default_rng(0)
    a, b = rng.random(4000), rng.random(4000)
    n = np.array([-0.1, 0.05, 1.0]) / np.linalg.norm([-0.1, 0.05, 1.0])
    u = np.cross(n, [0, 1, 0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    o = np.array([0.85, 0.0, 0.75])
    P, _ = _corrupt(rng, o + np.outer(0.3 * a - 0.15, u) + np.outer(0.2 * b - 0.1, v))
    pl = fit_plane(P)
    assert isinstance(pl, Plane)
    assert abs(abs(pl.normal_at([0, 0]) @ n) - 1) < 1e-6
    assert abs((pl.point_at([0, 0]) - o) @ n) < 2e-5
    c = np.array([0.9, 0.0, 0.7])
    lam, ph = -0.5 + b, -1 + 2 * a
    P, _ = _corrupt(
        rng,
        c
        + 0.1 * np.column_stack([np.cos(lam) * np.cos(ph), np.cos(lam) * np.sin(ph), np.sin(lam)]),
    )
    sp = fit_sphere(P)
    assert isinstance(sp, Sphere)
    assert sp.radius == pytest.approx(0.1, abs=2e-5)
    assert np.linalg.norm(sp.center - c) < 2e-5
    far = np.abs(np.linalg.norm(P - c, axis=1) - 0.1) > 1e-3
    assert far.sum() > 20 and not np.any(sp.fit_report.inliers[far])
    # the data sit on the sphere's equator band, far from its poles: every projection feasible
    assert all(sp.closest_point(p).feasible for p in P[::200])
    ax = np.array([0.3, 0.1, 1.0]) / np.linalg.norm([0.3, 0.1, 1.0])
    e1 = np.cross(ax, [1, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(ax, e1)
    ang = -1 + 2 * a
    P, _ = _corrupt(
        rng,
        c + 0.08 * (np.outer(np.cos(ang), e1) + np.outer(np.sin(ang), e2)) + np.outer(0.2 * b, ax),
    )
    cy = fit_cylinder(P)
    assert isinstance(cy, Cylinder)
    assert cy.radius == pytest.approx(0.08, abs=3e-5)
    assert abs(abs(cy.axis @ ax) - 1) < 1e-6
    assert cy.height == pytest.approx(0.2, abs=2e-3)
    inl = cy.fit_report.inliers
    assert np.sqrt(np.mean(cy.fit_report.residuals[inl] ** 2)) == pytest.approx(SIGMA, rel=0.15)


# ------------------------------------------------------------------------------ bad data
@pytest.mark.parametrize(
    ("fit", "data", "match"),
    [
        (fit_curve, np.zeros((0, 3)), "is empty"),
        (fit_surface, [], "is empty"),
        (fit_curve, np.full((20, 3), np.nan), "must be finite: row 0"),
        (fit_surface, np.where(np.arange(60)[:, None] == 7, np.inf, np.ones((60, 3))), "row 7"),
        (fit_curve, np.ones((50, 3)), "degenerate: all 50 points coincide"),
        (fit_surface, np.column_stack([np.linspace(0, 1, 50)] * 3), "lie on a line"),
        (fit_curve, np.random.default_rng(0).random((5, 3)), "at least 8 points, got 5"),
        (fit_surface, np.random.default_rng(0).random((10, 3)), "at least 16 points, got 10"),
        (fit_plane, np.ones((2, 3)), "at least 3 points"),
        (fit_curve, np.random.default_rng(0).random((40, 2)), r"shape \(N, 3\)"),
        (
            fit_curve,
            _helix(np.random.default_rng(0).permutation(np.linspace(0, 9, 300))),
            "unordered",
        ),
    ],
)
def test_bad_data_raises_invalid_geometry_naming_the_problem(fit, data, match):
    with pytest.raises(InvalidGeometry, match=match):
        fit(data)


# ------------------------------------------------------------------------ closed loop
def test_hard_fixture_on_a_fitted_saddle_keeps_the_plant_tcp_within_0p1mm_of_the_fit():
    """A kinematic hard SFC on the fitted saddle; a 10 N push with components along and into
    the surface moves the TCP by centimetres over it. Plant-measured (MuJoCo's TCP)."""
    from vfix.fixtures import GuidanceFixture
    from vfix.robot import Robot
    from vfix.sim import MujocoPlant, PlantConfig, ScriptedPush, run

    sigma_r = [0.0, math.pi / 4.0, math.pi - 0.1]
    rng = np.random.default_rng(8)
    a, b = _params(rng, 3000)
    truth = _saddle(a, b) + np.array([0.0, 0.0, 0.1])
    s = fit_surface(_corrupt(rng, truth)[0], orientation=sigma_r)
    robot = Robot.builtin()
    ctrl = GuidanceFixture(s, level="hard", law="kinematic").controller(robot)
    plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode="velocity"))
    plant.reset(robot.inverse_kinematics(s.point_at([0.4, 0.5]), sigma_r))
    push = ScriptedPush(start=0.1, duration=1.0, direction=[1.0, 0.6, -1.0], magnitude=10.0,
                        ramp=0.4)  # fmt: skip
    log = run(plant, ctrl, push, 1.2, robot=robot)
    th, xi = None, []
    for p in log.p_tcp:
        pr = s.closest_point(p, th)
        th = pr.theta
        xi.append(pr.distance)
    xi = np.abs(np.array(xi))
    travel = float(np.linalg.norm(log.p_tcp[-1] - log.p_tcp[0]))
    x, y = log.p_tcp[:, 0] - 0.85, log.p_tcp[:, 1]
    to_truth = np.abs(log.p_tcp[:, 2] - (0.9 + (x**2 - y**2) / 0.6))  # vertical, ≈ normal here
    print(f"hard fixture on the fit: max |ξ| {1e3 * xi.max():.4f} mm over {1e3 * travel:.0f} mm "
          f"of travel; TCP to the true saddle max {1e3 * to_truth.max():.4f} mm")  # fmt: skip
    assert travel > 0.02
    assert xi.max() < 1e-4
