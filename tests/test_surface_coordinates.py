"""SFC coordinates (7)–(13): η̇, ξ̇, Ĵ_s and J̇̂_s q̇ vs finite differences along trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.control.surface_coordinates import SurfaceCoordinates
from vfix.errors import ConfigurationError
from vfix.geometry import (
    BSplineSurface,
    Cylinder,
    GraphSurface,
    Paraboloid,
    Plane,
    RevolutionSurface,
    Sphere,
)


def _bspline() -> BSplineSurface:
    P = np.zeros((6, 6, 3))
    for i in range(6):
        for j in range(6):
            P[i, j] = [0.8 + 0.06 * i, -0.15 + 0.06 * j, 0.9 + 0.02 * math.sin(1.3 * i + 0.7 * j)]
    return BSplineSurface(P)


def _revolution_callable() -> RevolutionSurface:
    def prof(z):
        return (0.2 + 0.04 * math.sin(6 * z), 0.24 * math.cos(6 * z), -1.44 * math.sin(6 * z),
                -8.64 * math.cos(6 * z))  # fmt: skip

    return RevolutionSurface(prof, [0.9, 0.0, 0.7], [0.0, 0.1, 1.0], z_range=(0.0, 0.4))


def _revolution_sampled() -> RevolutionSurface:
    # a cubic profile: the not-a-knot spline reproduces it exactly, so σ is C³ across the knots
    zs = np.linspace(0.0, 0.4, 6)
    return RevolutionSurface(
        np.column_stack([zs, 0.2 + 0.1 * zs - 0.3 * zs**2 + 0.4 * zs**3]),
        [0.9, 0.0, 0.7],
        [0, 0, 1],
    )


SURFACES = {
    "plane": lambda: Plane([0.9, 0.1, 0.7], [0.2, -0.1, 1.0]),
    "sphere": lambda: Sphere([0.9, 0.0, 1.0], 0.3, pole_axis=[0.0, 1.0, 1.0]),
    "cylinder": lambda: Cylinder([0.9, 0.0, 0.7], [0.1, 0.0, 1.0], 0.2, 0.4),
    "paraboloid": Paraboloid.paper,
    "graph": GraphSurface.paper_paraboloid,
    "graph_poly": lambda: GraphSurface.paper_paraboloid(polynomial=True),
    "revolution": _revolution_sampled,
    "revolution_callable": _revolution_callable,
    "bspline": _bspline,
}

A = np.array([0.03, -0.02, 0.015])
W = np.array([1.3, 0.7, 2.1])
PH = np.array([0.2, -0.4, 0.9])


def _trajectory(s, theta0, xi0=0.01):
    """Smooth y(t) = σ(θ0) + ξ0 e_⊥(θ0) + A sin(W t + φ) with its first two derivatives."""
    base = s.point_at(theta0) + xi0 * s.normal_at(theta0)

    def y(t):
        return (
            base + A * np.sin(W * t + PH),
            A * W * np.cos(W * t + PH),
            -A * W * W * np.sin(W * t + PH),
        )

    return y


def _theta0(s):
    box = s._finite_box(0.2)
    return box[:, 0] + (box[:, 1] - box[:, 0]) * np.array([0.45, 0.55])


def _state(s, y, t, theta=None):
    p, v, a = y(t)
    c = SurfaceCoordinates(s, 1e-3)
    c.reset(theta0=theta)
    return c.update(p, np.r_[v, 0.0, 0.0, 0.0], np.eye(6), np.r_[a, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_first_order_rows_match_finite_differences_of_theta_and_xi(name: str) -> None:
    s = SURFACES[name]()
    y = _trajectory(s, _theta0(s))
    h = 1e-5
    for t in (0.0, 0.37, 1.1):
        m = _state(s, y, t)
        mp, mm = _state(s, y, t + h), _state(s, y, t - h)
        assert m.feasible
        # η̇ = Υ* θ̇*, Υ* = [t1 t2]ᵀ Σ: compare with Υ* times the FD of independent projections
        d1 = s.derivatives(m.theta).d1
        ups = m.frame[:, :2].T @ d1.T
        dth = mp.theta - mm.theta
        for i in range(2):
            if s.closed[i]:
                per = s.domain[i, 1] - s.domain[i, 0]
                dth[i] = (dth[i] + per / 2) % per - per / 2
        etad = ups @ (dth / (2 * h))
        scale = np.linalg.norm(m.y_hat_dot[:3])
        assert np.max(np.abs(m.y_hat_dot[:2] - etad)) <= 1e-6 * scale
        xid = (mp.xi[0] - mm.xi[0]) / (2 * h)
        assert abs(m.y_hat_dot[2] - xid) <= 1e-6 * scale
        assert abs(m.xi[0] - (m.frame[:, 2] @ (y(t)[0] - m.point))) < 1e-15


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_jdot_hat_qdot_matches_finite_difference_of_y_hat_dot(name: str) -> None:
    # J = I, J̇q̇ := ÿ: then J̇̂q̇ = L̇ẏ + Lÿ is the full time derivative of ŷ̇ = Lẏ
    s = SURFACES[name]()
    y = _trajectory(s, _theta0(s))
    h = 1e-4
    for t in (0.0, 0.61):
        m = _state(s, y, t)
        d = (_state(s, y, t + h).y_hat_dot - _state(s, y, t - h).y_hat_dot) / (2 * h)
        scale = np.linalg.norm(m.Jdot_hat_qdot[:3]) + np.linalg.norm(m.y_hat_dot[:3])
        assert np.max(np.abs(m.Jdot_hat_qdot - d)) <= 1e-6 * scale


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_y_hat_dot_matches_difference_of_euler_integrated_eta(name: str) -> None:
    s = SURFACES[name]()
    y = _trajectory(s, _theta0(s))
    dt = 1e-7
    c = SurfaceCoordinates(s, dt)
    t0 = 0.4
    states = []
    for k in range(3):
        p, v, a = y(t0 + k * dt)
        states.append(c.update(p, np.r_[v, 0, 0, 0], np.eye(6), np.r_[a, 0, 0, 0]))
    # explicit Euler: η_{k+1} = η_k + dt·η̇_k exactly
    np.testing.assert_allclose(
        states[1].eta, states[0].eta + dt * states[0].y_hat_dot[:2], atol=1e-18
    )
    np.testing.assert_allclose(
        states[2].eta, states[1].eta + dt * states[1].y_hat_dot[:2], atol=1e-18
    )
    central = (states[2].eta - states[0].eta) / (2 * dt)
    xid = (states[2].xi - states[0].xi) / (2 * dt)
    scale = np.linalg.norm(states[1].y_hat_dot[:3])
    assert np.max(np.abs(central - states[1].y_hat_dot[:2])) <= 1e-6 * scale
    assert abs(xid[0] - states[1].y_hat_dot[2]) <= 1e-6 * scale


def test_eta_on_a_plane_is_the_in_plane_displacement() -> None:
    s = Plane([0.9, 0.1, 0.7], [0.2, -0.1, 1.0])
    y = _trajectory(s, np.array([0.05, -0.02]), xi0=0.03)
    dt = 1e-3
    c = SurfaceCoordinates(s, dt)
    p0 = y(0.0)[0]
    etas, rates, exact_rates = [], [], []
    for k in range(2001):
        p, v, a = y(k * dt)
        m = c.update(p, np.r_[v, 0, 0, 0], np.eye(6), np.r_[a, 0, 0, 0])
        etas.append(m.eta)
        rates.append(m.y_hat_dot[:2])
        exact_rates.append([s.u @ v, s.v @ v])
    # η̇ is the derivative of the exact η = [uᵀ(p − p0), vᵀ(p − p0)] ...
    np.testing.assert_allclose(rates, exact_rates, atol=1e-15)
    # ... η is its explicit-Euler integral (left Riemann sum) ...
    np.testing.assert_allclose(etas[-1], dt * np.sum(exact_rates[:-1], axis=0), atol=1e-14)
    # ... which converges to the in-plane displacement (O(dt) error)
    exact = np.array([s.u @ (p - p0), s.v @ (p - p0)])
    assert np.max(np.abs(etas[-1] - exact)) < 5e-5
    np.testing.assert_allclose(m.frame[:, 2], s.normal, atol=1e-15)


def test_eta_on_a_cylinder_is_arc_length_around_and_height_along() -> None:
    s = Cylinder([0.9, 0.0, 0.7], [0.0, 0.0, 1.0], 0.2, u_axis=[1, 0, 0])
    R = 0.2
    dt = 1e-3
    c = SurfaceCoordinates(s, dt)

    def y(t):  # more than a full turn at varying radius: tests the unwrapped arc length
        phi, rho, z = 1.2 * t, R + 0.02 * math.sin(t), 0.1 + 0.05 * t
        dphi, drho, dz = 1.2, 0.02 * math.cos(t), 0.05
        p = np.array([0.9 + rho * math.cos(phi), rho * math.sin(phi), 0.7 + z])
        v = np.array(
            [drho * math.cos(phi) - rho * math.sin(phi) * dphi,
             drho * math.sin(phi) + rho * math.cos(phi) * dphi, dz]
        )  # fmt: skip
        return p, v, phi, z

    rates = []
    for k in range(7001):
        p, v, phi, z = y(k * dt)
        m = c.update(p, np.r_[v, 0, 0, 0], np.eye(6), np.zeros(6))
        rates.append(m.y_hat_dot[:2])
    # η̇1 = R φ̇ (arc length on the cylinder, independent of the radius of y), η̇2 = ż
    np.testing.assert_allclose(rates, np.tile([R * 1.2, 0.05], (7001, 1)), atol=1e-13)
    assert phi > 2 * math.pi
    np.testing.assert_allclose(m.eta, [R * phi, z - 0.1], atol=1e-12)
    assert abs(m.xi[0] - (0.02 * math.sin(7.0))) < 1e-12


def test_j_hat_is_l_times_j_and_rotational_rows_pass_through() -> None:
    s = Paraboloid.paper()
    rng = np.random.default_rng(30)
    J = rng.normal(size=(6, 7))
    qd = rng.normal(size=7)
    jdq = rng.normal(size=6)
    c = SurfaceCoordinates(s, 1e-3)
    m = c.update([0.87, 0.02, 0.64], J @ qd, J, jdq)
    L = np.zeros((6, 6))
    L[:3, :3] = m.E
    L[3:, 3:] = np.eye(3)
    np.testing.assert_allclose(m.J_hat, L @ J, atol=1e-14)
    np.testing.assert_allclose(m.y_hat_dot, m.J_hat @ qd, atol=1e-13)
    np.testing.assert_allclose(m.Jdot_hat_qdot[3:], jdq[3:], atol=0)
    # rows of E: ∇g and e_⊥ᵀ; frame right-handed orthonormal, t1 along σ_θ1
    np.testing.assert_allclose(m.E[2], m.frame[:, 2], atol=0)
    np.testing.assert_allclose(m.frame.T @ m.frame, np.eye(3), atol=1e-15)
    assert abs(np.linalg.det(m.frame) - 1.0) < 1e-14
    d1 = s.derivatives(m.theta).d1[0]
    np.testing.assert_allclose(m.frame[:, 0], d1 / np.linalg.norm(d1), atol=1e-15)
    # on the surface, ∇g maps tangential velocities isometrically into (t1, t2) coordinates
    c.reset()
    on = c.update(m.point, np.zeros(6), np.eye(6), np.zeros(6))
    v = 0.3 * on.frame[:, 0] - 0.2 * on.frame[:, 1]
    np.testing.assert_allclose(on.E @ v, [0.3, -0.2, 0.0], atol=1e-14)
    assert on.beta.shape == (2,) and on.beta[0] > 0 and on.beta[1] > 0


def test_reset_and_set_eta_define_the_next_returned_eta() -> None:
    s = Sphere([0.0, 0.0, 0.0], 0.5)
    c = SurfaceCoordinates(s, 0.01)
    args = (np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]), np.eye(6), np.zeros(6))
    c.reset(eta0=[0.2, -0.1])
    m0 = c.update([0.0, 0.5, 0.1], *args)
    np.testing.assert_array_equal(m0.eta, [0.2, -0.1])
    m1 = c.update([0.0, 0.5, 0.1], *args)
    np.testing.assert_allclose(m1.eta, m0.eta + 0.01 * m0.y_hat_dot[:2], atol=1e-16)
    c.set_eta([1.0, 2.0])
    np.testing.assert_array_equal(c.update([0.0, 0.5, 0.1], *args).eta, [1.0, 2.0])
    np.testing.assert_allclose(c.theta, m1.theta)
    c.reset(theta0=[0.3, 0.1])
    np.testing.assert_array_equal(c.eta, [0.0, 0.0])
    np.testing.assert_array_equal(c.theta, [0.3, 0.1])


def test_point_on_cylinder_axis_is_reported_infeasible_with_finite_outputs() -> None:
    s = Cylinder([0.9, 0.0, 0.7], [0.0, 0.0, 1.0], 0.2, 0.4)
    c = SurfaceCoordinates(s, 1e-3)
    c.reset(theta0=[0.0, 0.2])
    m = c.update([0.9, 0.0, 0.9], np.r_[0.1, 0.0, 0.0, 0, 0, 0], np.eye(6), np.zeros(6))
    assert not m.feasible
    assert abs(m.beta[0]) < 1e-15
    assert np.all(np.isfinite(m.J_hat))


def test_warm_start_follows_the_trajectory_across_the_seam_of_a_closed_direction() -> None:
    s = Sphere([0.0, 0.0, 0.0], 0.5)
    c = SurfaceCoordinates(s, 1e-3)
    for k in range(400):
        phi = math.pi - 0.2 + 1e-3 * k  # crosses φ = π
        p = 0.55 * np.array([math.cos(phi), math.sin(phi), 0.0])
        v = 0.55 * np.array([-math.sin(phi), math.cos(phi), 0.0])
        m = c.update(p, np.r_[v, 0, 0, 0], np.eye(6), np.zeros(6))
        assert -math.pi <= m.theta[0] < math.pi
        np.testing.assert_allclose(m.point, p / 1.1, atol=1e-14)
    # η1 = arc length on the sphere's equator (R = 0.5) over 0.399 rad
    np.testing.assert_allclose(m.eta[0], 0.5 * 0.399, atol=1e-12)


def test_bad_inputs_raise_configuration_error() -> None:
    c = SurfaceCoordinates(Paraboloid.paper(), 1e-3)
    ok = ([0.87, 0.02, 0.64], np.zeros(6), np.eye(6), np.zeros(6))
    with pytest.raises(ConfigurationError, match="ydot"):
        c.update(ok[0], np.zeros(5), ok[2], ok[3])
    with pytest.raises(ConfigurationError, match=r"\(6, n\)"):
        c.update(ok[0], ok[1], np.eye(5), ok[3])
    with pytest.raises(ConfigurationError, match="ydot must be finite"):
        c.update(ok[0], np.full(6, np.nan), ok[2], ok[3])
    with pytest.raises(ConfigurationError, match="p must be finite"):
        c.update([np.nan, 0.0, 0.6], *ok[1:])
    c.update(*ok)  # warm now: the kernel path reports it the same way
    with pytest.raises(ConfigurationError, match="p must be finite"):
        c.update([np.nan, 0.0, 0.6], *ok[1:])
    bad_J = np.eye(6)
    bad_J[2, 3] = np.inf
    with pytest.raises(ConfigurationError, match="J must be finite"):
        c.update(ok[0], ok[1], bad_J, ok[3])
    g = SurfaceCoordinates(GraphSurface.paper_paraboloid(), 1e-3)  # Python-callable path
    with pytest.raises(ConfigurationError, match="J must be finite"):
        g.update(ok[0], ok[1], bad_J, ok[3])
    with pytest.raises(ConfigurationError, match="dt"):
        SurfaceCoordinates(Paraboloid.paper(), 0.0)
