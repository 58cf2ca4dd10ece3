"""PFC path coordinates (37)–(38): exact Jacobians, J̇̂q̇, arc length, laps, feasibility."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from vfix.control.manifold_state import ManifoldState
from vfix.control.path_coordinates import PathCoordinates
from vfix.errors import ConfigurationError, OutsideFeasibleRegion
from vfix.geometry.circle import Circle
from vfix.geometry.curve import Curve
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


def trefoil_points(n: int = 12) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, n + 1)[:-1]
    return 0.1 * np.c_[np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), -np.sin(3 * t)]


class PyCurve(Curve):
    def __init__(self, inner: Curve) -> None:
        self.inner = inner
        super().__init__(tuple(inner.domain[0]), inner.closed)

    def derivatives(self, theta: float) -> np.ndarray:
        return self.inner.derivatives(theta)


CURVES: dict[str, Callable[[], Curve]] = {
    "line": lambda: Line([0.8, -0.1, 0.9], [1.1, 0.2, 1.0]),
    "circle": lambda: Circle([0.83, 0.0, 0.9], 0.15, normal=[0.2, -0.3, 1.0]),
    "helix": lambda: Helix([0.9, 0.0, 0.8], 0.12, 0.05, 2.5, axis=[0.1, 0.2, 1.0]),
    "spline_open": lambda: CubicSplineCurve(OPEN_POINTS),
    "spline_trefoil": lambda: CubicSplineCurve(trefoil_points(), closed=True),
    "py_helix": lambda: PyCurve(Helix([0.9, 0.0, 0.8], 0.12, 0.05, 2.5, axis=[0.1, 0.2, 1.0])),
}


class Trajectory:
    """y(t) = σ(θ(t)) + offset(t) with analytic ẏ, ÿ (offset small, in the normal plane-ish)."""

    def __init__(self, curve: Curve, theta_a: float, rate: float, amp: float) -> None:
        self.c = curve
        self.ta = theta_a
        self.rate = rate
        self.amp = amp

    def theta(self, t: float) -> tuple[float, float, float]:
        w = 1.7
        return (
            self.ta + self.rate * t + 0.1 * self.rate * math.sin(w * t),
            self.rate * (1 + 0.1 * w * math.cos(w * t)),
            -0.1 * self.rate * w * w * math.sin(w * t),
        )

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        th, thd, thdd = self.theta(t)
        d = self.c.derivatives(th)
        a = self.amp
        off = a * np.array([math.sin(2 * t), math.cos(1.3 * t), 0.5 * math.sin(0.7 * t + 1)])
        offd = a * np.array(
            [2 * math.cos(2 * t), -1.3 * math.sin(1.3 * t), 0.35 * math.cos(0.7 * t + 1)]
        )
        offdd = a * np.array(
            [-4 * math.sin(2 * t), -1.69 * math.cos(1.3 * t), -0.245 * math.sin(0.7 * t + 1)]
        )
        y = d[0] + off
        yd = d[1] * thd + offd
        ydd = d[2] * thd * thd + d[1] * thdd + offdd
        return y, yd, ydd


def evaluate(pc: PathCoordinates, traj: Trajectory, t: float, J: np.ndarray | None = None):
    y, yd, ydd = traj(t)
    rot = np.array([0.1, -0.2, 0.3])
    ydot = np.r_[yd, rot]
    jdq = np.r_[ydd, -0.05, 0.02, 0.01]
    return pc.update(y, ydot, np.eye(6) if J is None else J, jdq)


def knots_of(c: Curve) -> np.ndarray | None:
    return getattr(c, "knots", getattr(getattr(c, "inner", None), "knots", None))


def sample_instants(c: Curve, traj: Trajectory, n: int, seed: int) -> list[float]:
    rng = np.random.default_rng(seed)
    out: list[float] = []
    knots = knots_of(c)
    while len(out) < n:
        t = float(rng.uniform(0.0, 2.0))
        th = traj.theta(t)[0]
        if knots is not None and np.min(np.abs(knots - (th % c.period))) < 1e-3:
            continue
        out.append(t)
    return out


def trajectory_for(name: str, c: Curve) -> Trajectory:
    lo, hi = c.domain[0]
    if c.closed:
        return Trajectory(c, lo + 0.2 * c.period, 0.35 * c.period, 0.01)
    return Trajectory(c, lo + 0.25 * (hi - lo), 0.2 * (hi - lo), 0.01)


@pytest.mark.parametrize("name", list(CURVES))
def test_y_hat_dot_matches_finite_differences_of_eta_xi_to_1e6_relative(name: str) -> None:
    c = CURVES[name]()
    traj = trajectory_for(name, c)
    h = 1e-5
    for t in sample_instants(c, traj, 6, seed=1):
        pc = PathCoordinates(c, 1e-3)
        pc.reset(theta0=traj.theta(t - h)[0])
        sm = evaluate(pc, traj, t - h)
        sp = evaluate(pc, traj, t + h)
        s0 = evaluate(pc, traj, t)
        assert s0.feasible and sm.feasible and sp.feasible
        q = lambda s: np.r_[s.eta, s.xi]  # noqa: E731
        fd = (q(sp) - q(sm)) / (2 * h)
        scale = np.linalg.norm(s0.y_hat_dot[:3])
        assert np.abs(fd - s0.y_hat_dot[:3]).max() <= 1e-6 * scale, (fd, s0.y_hat_dot[:3])
        np.testing.assert_array_equal(s0.y_hat_dot[3:], [0.1, -0.2, 0.3])


@pytest.mark.parametrize("name", list(CURVES))
def test_jdot_hat_qdot_matches_finite_difference_of_y_hat_dot(name: str) -> None:
    c = CURVES[name]()
    traj = trajectory_for(name, c)
    h = 1e-5
    for t in sample_instants(c, traj, 6, seed=2):
        pc = PathCoordinates(c, 1e-3)
        pc.reset(theta0=traj.theta(t - h)[0])
        sm = evaluate(pc, traj, t - h)
        sp = evaluate(pc, traj, t + h)
        s0 = evaluate(pc, traj, t)
        fd = (sp.y_hat_dot[:3] - sm.y_hat_dot[:3]) / (2 * h)
        scale = max(np.linalg.norm(s0.Jdot_hat_qdot[:3]), 1e-2)
        assert np.abs(fd - s0.Jdot_hat_qdot[:3]).max() <= 1e-6 * scale, (fd, s0.Jdot_hat_qdot)
        np.testing.assert_array_equal(s0.Jdot_hat_qdot[3:], [-0.05, 0.02, 0.01])


def test_j_hat_is_l_p_times_j_and_rotational_rows_pass_through() -> None:
    c = CURVES["spline_open"]()
    traj = trajectory_for("spline_open", c)
    rng = np.random.default_rng(3)
    J = rng.normal(size=(6, 7))
    y, _, _ = traj(0.4)
    qd = rng.normal(size=7)
    ydot = J @ qd
    st = PathCoordinates(c, 1e-3).update(y, ydot, J, np.zeros(6))
    L = np.zeros((6, 6))
    L[:3, :3] = st.E
    L[3:, 3:] = np.eye(3)
    np.testing.assert_allclose(st.J_hat, L @ J, atol=1e-14)
    np.testing.assert_allclose(st.J_hat @ qd, st.y_hat_dot, atol=1e-13)
    assert st.J_hat.shape == (6, 7)


def test_on_the_curve_e_p_is_frame_transpose_and_beta_is_one() -> None:
    c = CURVES["spline_trefoil"]()
    for t in (0.3, 1.1, 2.0):
        pc = PathCoordinates(c, 1e-3)  # cold start: a jump along the curve is not tracking
        st = pc.update(c.point_at(t), np.zeros(6), np.eye(6), np.zeros(6))
        assert st.beta[0] == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(st.E, st.frame.T, atol=1e-12)
        np.testing.assert_allclose(st.xi, 0.0, atol=1e-12)


def test_spline_frame_gives_xi1_dot_equal_to_e_perp_dot_ydot_within_twist_bound() -> None:
    """RMF property in the coordinates: ξ̇1 − e_⊥ᵀẏ = (e_⊥'·e_⋔) ξ3 θ̇ is tiny for the
    spline's generic frame (twist ≤ 2e-6 κ_max per metre, see test_curves)."""
    c = CURVES["spline_open"]()
    kappa = max(
        np.linalg.norm(np.cross(d[1], d[2])) / np.linalg.norm(d[1]) ** 3
        for d in (c.derivatives(x) for x in np.linspace(*c.domain[0], 500))
    )
    traj = Trajectory(c, 0.2, 0.3, 0.02)
    pc = PathCoordinates(c, 1e-3)
    worst = 0.0
    for t in np.linspace(0.0, 2.0, 200):
        st = evaluate(pc, traj, float(t))
        _, yd, _ = traj(float(t))
        e_perp, e_trans = st.frame[:, 1], st.frame[:, 2]
        speed_theta_dot = abs(st.y_hat_dot[0])  # |η̇| = ‖σ'‖|θ̇|
        bound1 = 2e-6 * kappa * abs(st.xi[1]) * speed_theta_dot + 1e-15
        bound3 = 2e-6 * kappa * abs(st.xi[0]) * speed_theta_dot + 1e-15
        assert abs(st.y_hat_dot[1] - e_perp @ yd) <= bound1
        assert abs(st.y_hat_dot[2] - e_trans @ yd) <= bound3
        worst = max(worst, abs(st.y_hat_dot[1] - e_perp @ yd))
    assert worst <= 5e-7


def test_trefoil_holonomy_frame_needs_and_has_the_frame_derivative_terms() -> None:
    """The spread holonomy twists the frame: E_p differs from the frame transpose by exactly
    the twist terms, and ŷ̇ still matches finite differences (tested above)."""
    c = CURVES["spline_trefoil"]()
    traj = Trajectory(c, 0.5, 0.5, 0.02)
    st = evaluate(PathCoordinates(c, 1e-3), traj, 0.3)
    twist = -c.holonomy / c.length  # [rad/m]
    _, yd, _ = traj(0.3)
    theta_dot_speed = st.y_hat_dot[0]  # η̇ = ‖σ'‖θ̇
    expected = twist * st.xi[1] * theta_dot_speed
    assert abs(expected) > 1e-5
    assert st.y_hat_dot[1] - st.frame[:, 1] @ yd == pytest.approx(expected, rel=1e-4)


def test_eta_is_arc_length_on_a_line() -> None:
    c = CURVES["line"]()
    pc = PathCoordinates(c, 1e-3)
    for s in (0.05, 0.2, 0.3):
        y = c.point_at(s) + 0.01 * c.frame(s)[:, 1]
        st = pc.update(y, np.zeros(6), np.eye(6), np.zeros(6))
        assert st.eta[0] == pytest.approx(s, abs=1e-15)


def test_eta_on_circle_is_unwrapped_arc_length_over_one_and_a_quarter_laps() -> None:
    """Example 1: 1¼ revolutions; η grows continuously by 2πr per lap, laps are counted."""
    c = Circle([0.83, 0.0, 0.9], 0.15)
    pc = PathCoordinates(c, 1e-3)
    angles = np.linspace(0.0, 2.5 * math.pi, 2501)
    for a in angles:
        y = np.array([0.83 + 0.16 * math.cos(a), 0.16 * math.sin(a), 0.92])
        st = pc.update(y, np.zeros(6), np.eye(6), np.zeros(6))
        assert st.eta[0] == pytest.approx(0.15 * a, abs=1e-12)
        assert st.theta[0] == pytest.approx(a, abs=1e-12)
    assert pc.laps == 1
    # and backwards past the start: negative η
    for a in np.linspace(2.5 * math.pi, -0.5, 2000):
        y = np.array([0.83 + 0.16 * math.cos(a), 0.16 * math.sin(a), 0.92])
        st = pc.update(y, np.zeros(6), np.eye(6), np.zeros(6))
    assert st.eta[0] == pytest.approx(-0.075, abs=1e-12)
    assert pc.laps == -1


def test_reset_with_eta0_and_set_eta_shift_eta_by_an_offset() -> None:
    c = CURVES["line"]()
    pc = PathCoordinates(c, 1e-3)
    pc.reset(eta0=1.0)
    y1 = c.point_at(0.1)
    assert pc.update(y1, np.zeros(6), np.eye(6), np.zeros(6)).eta[0] == pytest.approx(1.0)
    y2 = c.point_at(0.15)
    assert pc.update(y2, np.zeros(6), np.eye(6), np.zeros(6)).eta[0] == pytest.approx(1.05)
    pc.set_eta(-2.0)
    assert pc.update(y2, np.zeros(6), np.eye(6), np.zeros(6)).eta[0] == pytest.approx(-2.0)
    pc.reset()
    assert pc.update(y2, np.zeros(6), np.eye(6), np.zeros(6)).eta[0] == pytest.approx(0.15)


def test_reset_theta0_selects_the_lap_on_a_closed_curve() -> None:
    c = Circle([0.0, 0.0, 0.0], 1.0)
    pc = PathCoordinates(c, 1e-3)
    pc.reset(theta0=0.5 + 2 * c.period)
    st = pc.update(
        np.array([math.cos(0.5), math.sin(0.5), 0.0]), np.zeros(6), np.eye(6), np.zeros(6)
    )
    assert st.theta[0] == pytest.approx(0.5 + 2 * c.period)
    assert st.eta[0] == pytest.approx(0.5 + 2 * c.length)


def test_state_contract_shapes() -> None:
    c = CURVES["helix"]()
    st = PathCoordinates(c, 1e-3).update(c.point_at(3.0), np.zeros(6), np.eye(6), np.zeros(6))
    assert isinstance(st, ManifoldState)
    shapes = dict(
        theta=(1,), point=(3,), frame=(3, 3), eta=(1,), xi=(2,), y_hat_dot=(6,), E=(3, 3),
        J_hat=(6, 6), Jdot_hat_qdot=(6,), beta=(1,),
    )  # fmt: skip
    for k, shape in shapes.items():
        assert getattr(st, k).shape == shape, k
    assert st.feasible is True


def test_outside_the_feasible_region_reports_finite_values_or_raises_when_strict() -> None:
    c = Line([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    y = np.array([1.3, 0.1, 0.0])  # past the end
    st = PathCoordinates(c, 1e-3).update(y, np.ones(6), np.eye(6), np.ones(6))
    assert not st.feasible
    for arr in (st.E, st.y_hat_dot, st.J_hat, st.Jdot_hat_qdot, st.beta, st.eta, st.xi):
        assert np.all(np.isfinite(arr))
    with pytest.raises(OutsideFeasibleRegion) as info:
        PathCoordinates(c, 1e-3, strict=True).update(y, np.ones(6), np.eye(6), np.ones(6))
    assert info.value.beta == pytest.approx(1.0)
    circ = Circle([0.0, 0.0, 0.0], 0.2)
    centre = PathCoordinates(circ, 1e-3).update(np.zeros(3), np.ones(6), np.eye(6), np.ones(6))
    assert not centre.feasible and np.all(np.isfinite(centre.E))
    with pytest.raises(OutsideFeasibleRegion):
        PathCoordinates(circ, 1e-3, strict=True).update(
            np.zeros(3), np.ones(6), np.eye(6), np.ones(6)
        )


def test_bad_inputs_raise_configuration_error_naming_them() -> None:
    c = CURVES["circle"]()
    pc = PathCoordinates(c, 1e-3)
    good = (c.point_at(0.1), np.zeros(6), np.eye(6), np.zeros(6))
    for i, bad, name in (
        (0, np.zeros(2), "p"),
        (0, np.array([math.nan, 0, 0]), "p"),
        (1, np.zeros(5), "ydot"),
        (1, np.full(6, math.inf), "ydot"),
        (2, np.zeros((5, 6)), "J"),
        (2, np.full((6, 6), math.nan), "J"),
        (3, np.full(6, math.nan), "Jdot_qdot"),
    ):
        args = list(good)
        args[i] = bad
        with pytest.raises(ConfigurationError, match=name) as info:
            pc.update(*args)
        assert info.value.name == name
    with pytest.raises(ConfigurationError, match="dt"):
        PathCoordinates(c, 0.0)
    with pytest.raises(ConfigurationError, match="curve"):
        PathCoordinates("circle", 1e-3)  # type: ignore[arg-type]
