"""Properties of the baseline fixtures (vfix.baselines): QP constraint satisfaction at the
sample instants, the proximity spring's force law, the reference-direction projection, and
their shared kernels (orientation hold, admittance filter)."""

from __future__ import annotations

import math
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from vfix.baselines._common import ForceAdmittance, orientation_rate
from vfix.baselines.proximity_spring import ProximitySpringFixture
from vfix.baselines.reference_direction import ReferenceDirectionFixture
from vfix.control.gains import KinematicGains
from vfix.errors import ConfigurationError, MissingDependency
from vfix.geometry import Circle, Line, Plane
from vfix.geometry.rotations import matrix_from_euler_zyx, rot_z
from vfix.robot import Robot

SIGMA_R = np.array([0.0, math.pi / 4, math.pi - 0.1])
GAINS = KinematicGains(a_eta=10.0, a_xi=15.0, a_r=12.0)


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


@pytest.fixture(scope="module")
def q_ref(robot: Robot) -> np.ndarray:
    return np.asarray(robot.inverse_kinematics([0.85, 0.0, 0.9], SIGMA_R), dtype=float)


def _configs(robot: Robot, q_ref: np.ndarray, n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [q_ref + rng.uniform(-0.08, 0.08, 6) for _ in range(n)]


def _manifolds_through(p: np.ndarray, offset: np.ndarray) -> list:
    """A line, a plane and a circle, each passing through p + offset (offset 0: through p)."""
    c = p + offset
    return [
        Line(c - np.array([0.1, 0.05, 0.02]), c + np.array([0.1, 0.05, 0.02]), orientation=SIGMA_R),
        Plane(c, [0.2, -0.1, 1.0], orientation=SIGMA_R),
        Circle(c - np.array([0.12, 0.0, 0.0]), 0.12, [0.0, 0.3, 1.0], orientation=SIGMA_R),
    ]


def _normals(manifold, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N rows, r = p − σ(θ*)) computed independently of the baselines."""
    proj = manifold.closest_point(p)
    if manifold.k == 1:
        N = proj.frame[:, 1:3].T
    else:
        N = np.asarray(proj.normal).reshape(1, 3)
    return N, p - proj.point


# =============================================================================== shared kernels
@pytest.mark.parametrize("angle", [0.3, -1.1, 2.5])
def test_orientation_rate_is_a_r_times_rotation_vector_of_the_error(angle: float) -> None:
    R_d = matrix_from_euler_zyx(SIGMA_R)
    R = rot_z(angle) @ R_d  # R_d Rᵀ = Rz(−angle): log = −angle e_z
    w = orientation_rate(R, R_d, 12.0)
    np.testing.assert_allclose(w, [0.0, 0.0, -12.0 * angle], atol=1e-12)


def test_orientation_rate_near_pi_has_magnitude_a_r_pi_about_the_error_axis() -> None:
    R_d = np.eye(3)
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + 2.0 * K @ K  # rotation by π about axis
    w = orientation_rate(R, R_d, 2.0)
    assert abs(np.linalg.norm(w) - 2.0 * math.pi) < 1e-9
    assert abs(abs(w @ axis) - 2.0 * math.pi) < 1e-9


def test_force_admittance_step_response_matches_explicit_euler_closed_form() -> None:
    m, d, dt = 3.0, 90.0, 1e-3
    adm = ForceAdmittance(m, d, dt)
    f = np.array([9.0, -4.5, 1.8])
    alpha = dt * d / m
    for k in range(200):
        v = adm.step(f)
        np.testing.assert_allclose(v, f / d * (1.0 - (1.0 - alpha) ** k), rtol=1e-12, atol=1e-15)


def test_force_admittance_without_mass_is_the_pure_gain_1_over_d() -> None:
    adm = ForceAdmittance(0.0, 90.0, 1e-3)
    f = np.array([9.0, 0.0, -3.0])
    np.testing.assert_allclose(adm.step(f), f / 90.0, rtol=0, atol=1e-15)


def test_force_admittance_rejects_unstable_euler_step() -> None:
    with pytest.raises(ConfigurationError, match="dt < 2 m/d"):
        ForceAdmittance(0.01, 90.0, 1e-3)


# ====================================================================== (v) reference direction
def test_reference_direction_velocity_is_tangent_when_the_tool_is_on_the_manifold(
    robot: Robot, q_ref: np.ndarray
) -> None:
    rng = np.random.default_rng(1)
    for q in _configs(robot, q_ref, 4, seed=2):
        p = robot.fk(q)[0]
        J = robot.jacobian(q)
        for manifold in _manifolds_through(p, np.zeros(3)):
            ctrl = ReferenceDirectionFixture(robot, manifold, gains=GAINS, mass=0.0)
            ctrl.reset(q, np.zeros(6))
            f = np.concatenate((rng.normal(0.0, 20.0, 3), np.zeros(3)))
            cmd = ctrl.step(q, np.zeros(6), f, 0.0)
            v = (J @ cmd)[:3]
            N, _ = _normals(manifold, p)
            assert np.linalg.norm(v) > 1e-3  # the force does move the tool
            assert np.max(np.abs(N @ v)) <= 1e-9, (manifold, N @ v)


def test_reference_direction_points_towards_the_manifold_when_off_it(
    robot: Robot, q_ref: np.ndarray
) -> None:
    rng = np.random.default_rng(3)
    for q in _configs(robot, q_ref, 4, seed=4):
        p = robot.fk(q)[0]
        J = robot.jacobian(q)
        for manifold in _manifolds_through(p, rng.normal(0.0, 0.004, 3)):
            ctrl = ReferenceDirectionFixture(robot, manifold, gains=GAINS, mass=0.0)
            ctrl.reset(q, np.zeros(6))
            cmd = ctrl.step(q, np.zeros(6), np.zeros(6), 0.0)
            v = (J @ cmd)[:3]
            N, r = _normals(manifold, p)
            r_n = N.T @ (N @ r)  # the normal part of the distance vector
            assert v @ r_n < 0.0
            # no force: v = −a_ξ Nᵀξ exactly (proportional pull along the normal offset)
            np.testing.assert_allclose(v, -GAINS.a_xi * r_n, atol=1e-9)


def test_soft_reference_direction_passes_the_fraction_alpha_of_the_normal_force(
    robot: Robot, q_ref: np.ndarray
) -> None:
    p = robot.fk(q_ref)[0]
    J = robot.jacobian(q_ref)
    plane = Plane(p, [0.0, 0.0, 1.0], orientation=SIGMA_R)
    alpha, d = 0.25, 90.0
    ctrl = ReferenceDirectionFixture(
        robot, plane, gains=GAINS, mass=0.0, damping=d, normal_fraction=alpha
    )
    ctrl.reset(q_ref, np.zeros(6))
    f = np.array([6.0, -3.0, -40.0, 0.0, 0.0, 0.0])
    v = (J @ ctrl.step(q_ref, np.zeros(6), f, 0.0))[:3]
    np.testing.assert_allclose(v, [6.0 / d, -3.0 / d, alpha * -40.0 / d], atol=1e-9)


def test_reference_direction_holds_sigma_r(robot: Robot, q_ref: np.ndarray) -> None:
    """ω_ref = a_r log(R_d Rᵀ) with R_d = R(σ_r): zero on σ_r, restoring off it."""
    p, R = robot.fk(q_ref)
    line = Line(p, p + np.array([0.1, 0.0, 0.0]), orientation=SIGMA_R)
    ctrl = ReferenceDirectionFixture(robot, line, gains=GAINS, mass=0.0)
    ctrl.reset(q_ref, np.zeros(6))
    ctrl.step(q_ref, np.zeros(6), np.zeros(6), 0.0)
    np.testing.assert_allclose(ctrl.telemetry()["omega_ref"], 0.0, atol=1e-8)
    sigma_off = SIGMA_R + np.array([0.0, 0.0, 0.05])
    line2 = Line(p, p + np.array([0.1, 0.0, 0.0]), orientation=sigma_off)
    ctrl2 = ReferenceDirectionFixture(robot, line2, gains=GAINS, mass=0.0)
    ctrl2.reset(q_ref, np.zeros(6))
    ctrl2.step(q_ref, np.zeros(6), np.zeros(6), 0.0)
    expected = orientation_rate(R, matrix_from_euler_zyx(sigma_off), GAINS.a_r)
    np.testing.assert_allclose(ctrl2.telemetry()["omega_ref"], expected, atol=1e-12)


def test_reference_direction_rejects_bad_arguments(robot: Robot) -> None:
    line = Line([0.8, 0.0, 0.9], [0.9, 0.0, 0.9])
    with pytest.raises(ConfigurationError, match="normal_fraction"):
        ReferenceDirectionFixture(robot, line, normal_fraction=1.5)
    with pytest.raises(ConfigurationError, match="Curve"):
        ReferenceDirectionFixture(robot, object())
    with pytest.raises(ConfigurationError, match="before reset"):
        ReferenceDirectionFixture(robot, line).step(np.zeros(6), np.zeros(6), np.zeros(6), 0.0)


# ========================================================================= (i) proximity spring
def test_proximity_spring_force_equals_minus_k_times_distance_vector(
    robot: Robot, q_ref: np.ndarray
) -> None:
    rng = np.random.default_rng(5)
    p0 = robot.fk(q_ref)[0]
    for manifold in _manifolds_through(p0, np.zeros(3)):
        k = 3000.0
        ctrl = ProximitySpringFixture(robot, manifold, stiffness=k, damping=200.0)
        for _ in range(5):
            p = p0 + rng.normal(0.0, 0.01, 3)
            f = ctrl.fixture_force(p, np.zeros(3))
            _, r = _normals(manifold, p)
            np.testing.assert_allclose(f, -k * r, rtol=0, atol=1e-9 * k)


def test_proximity_spring_damper_acts_on_the_normal_velocity_only(
    robot: Robot, q_ref: np.ndarray
) -> None:
    p0 = robot.fk(q_ref)[0]
    plane = Plane(p0, [0.0, 0.0, 1.0])
    c = 150.0
    ctrl = ProximitySpringFixture(robot, plane, stiffness=0.0, damping=c)
    np.testing.assert_allclose(ctrl.fixture_force(p0, np.array([0.3, -0.2, 0.0])), 0.0, atol=1e-12)
    np.testing.assert_allclose(
        ctrl.fixture_force(p0, np.array([0.3, -0.2, 0.1])), [0.0, 0.0, -c * 0.1], atol=1e-12
    )


def test_proximity_spring_region_force_only_when_penetrating_or_within_margin(
    robot: Robot,
) -> None:
    from vfix.fixtures.region import Patch

    floor = Patch(Plane([0.9, 0.0, 0.7], [0.0, 0.0, 1.0]), feasible_side=1)
    region = SimpleNamespace(patches=[floor])
    k = 4000.0
    spring = ProximitySpringFixture(robot, region, stiffness=k, damping=0.0)
    for z in (0.71, 0.7001, 0.70):
        np.testing.assert_allclose(spring.fixture_force(np.array([0.9, 0.0, z]), np.zeros(3)), 0.0)
    for depth in (1e-4, 3e-3, 2e-2):
        f = spring.fixture_force(np.array([0.9, 0.05, 0.7 - depth]), np.zeros(3))
        np.testing.assert_allclose(f, [0.0, 0.0, k * depth], atol=1e-9)
    margin = 5e-3
    soft = ProximitySpringFixture(robot, region, stiffness=k, damping=0.0, margin=margin)
    f = soft.fixture_force(np.array([0.9, 0.0, 0.702]), np.zeros(3))
    np.testing.assert_allclose(f, [0.0, 0.0, k * (margin - 0.002)], atol=1e-9)


def test_proximity_spring_adds_its_force_to_the_admittance_input(
    robot: Robot, q_ref: np.ndarray
) -> None:
    p = robot.fk(q_ref)[0]
    offset = np.array([0.0, 0.004, 0.0])
    line = Line(p + offset, p + offset + np.array([0.1, 0.0, 0.0]), orientation=SIGMA_R)
    ctrl = ProximitySpringFixture(robot, line, stiffness=2000.0, damping=0.0)
    ctrl.reset(q_ref, np.zeros(6))
    w = np.array([1.0, 2.0, 3.0, 0.0, 0.0, 0.0])
    ctrl.step(q_ref, np.zeros(6), w, 0.0)
    tel = ctrl.telemetry()
    np.testing.assert_allclose(tel["fixture_force"], [0.0, 2000.0 * 0.004, 0.0], atol=1e-8)
    np.testing.assert_allclose(tel["force"], w[:3] + tel["fixture_force"], atol=1e-12)


def test_proximity_spring_rejects_margin_on_guidance(robot: Robot) -> None:
    with pytest.raises(ConfigurationError, match="margin"):
        ProximitySpringFixture(robot, Line([0.8, 0, 0.9], [0.9, 0, 0.9]), margin=0.01)


# ================================================================================ (iv) QP
def _qp_module():
    pytest.importorskip(
        "qpsolvers", reason="QP baseline needs the 'qp' extra: pip install 'vfix[qp]'"
    )
    pytest.importorskip("daqp", reason="QP baseline default backend: pip install 'vfix[qp]'")
    from vfix.baselines import qp_fixture

    return qp_fixture


def test_qp_guidance_equality_rows_hold_at_the_sample_instant(
    robot: Robot, q_ref: np.ndarray
) -> None:
    qpf = _qp_module()
    rng = np.random.default_rng(6)
    for q in _configs(robot, q_ref, 4, seed=7):
        p = robot.fk(q)[0]
        J = robot.jacobian(q)
        for manifold in _manifolds_through(p, rng.normal(0.0, 0.003, 3)):
            ctrl = qpf.QPFixture(robot, manifold, gains=GAINS, mass=0.0)
            ctrl.reset(q, np.zeros(6))
            f = np.concatenate((rng.normal(0.0, 30.0, 3), np.zeros(3)))
            cmd = ctrl.step(q, np.zeros(6), f, 0.0)
            cons = ctrl.last_constraints
            N, r = _normals(manifold, p)
            # the rows are the linearized constraint n_iᵀ J_t q̇ = −a_ξ ξ_i
            np.testing.assert_allclose(cons.A_eq, N @ J[:3], atol=1e-9)
            np.testing.assert_allclose(cons.b_eq, -GAINS.a_xi * (N @ r), atol=1e-12)
            np.testing.assert_allclose(cons.A_eq @ cmd, cons.b_eq, rtol=0, atol=1e-9)
            assert np.all(cmd <= cons.ub + 1e-9) and np.all(cmd >= cons.lb - 1e-9)


def test_qp_guidance_without_limits_active_equals_the_tangent_projection(
    robot: Robot, q_ref: np.ndarray
) -> None:
    """With J square and bounds inactive, the QP's task velocity is the admittance velocity
    projected on the tangent plus the pull-back: the reference-direction law (up to λ)."""
    qpf = _qp_module()
    p = robot.fk(q_ref)[0]
    J = robot.jacobian(q_ref)
    plane = Plane(p + np.array([0.0, 0.0, 0.002]), [0.0, 0.0, 1.0], orientation=SIGMA_R)
    ctrl = qpf.QPFixture(robot, plane, gains=GAINS, mass=0.0, regularization=0.0)
    ctrl.reset(q_ref, np.zeros(6))
    f = np.array([9.0, -18.0, 45.0, 0.0, 0.0, 0.0])
    v = (J @ ctrl.step(q_ref, np.zeros(6), f, 0.0))[:3]
    np.testing.assert_allclose(v, [9.0 / 90.0, -18.0 / 90.0, GAINS.a_xi * 0.002], atol=1e-7)


def test_qp_region_rows_never_violated_at_the_sample_instant(
    robot: Robot, q_ref: np.ndarray
) -> None:
    qpf = _qp_module()
    from vfix.fixtures.region import Patch

    rng = np.random.default_rng(8)
    binding = 0
    for q in _configs(robot, q_ref, 6, seed=9):
        p = robot.fk(q)[0]
        J = robot.jacobian(q)
        # two walls and a floor meeting near p, p within ±3 mm of each (inside or outside)
        off = rng.uniform(-0.003, 0.003, 3)
        patches = [
            Patch(Plane(p - np.array([0, 0, off[0]]), [0.0, 0.0, 1.0]), feasible_side=1),
            Patch(Plane(p - np.array([off[1], 0, 0]), [1.0, 0.0, 0.0]), feasible_side=1),
            Patch(Plane(p + np.array([0, off[2], 0]), [0.0, 1.0, 0.0]), feasible_side=-1),
        ]
        region = SimpleNamespace(patches=patches)
        gamma = 20.0
        ctrl = qpf.QPFixture(robot, region, gains=GAINS, gamma=gamma, mass=0.0)
        ctrl.reset(q, np.zeros(6))
        f = np.array([-60.0, 60.0, -60.0, 0.0, 0.0, 0.0])  # push into all three
        cmd = ctrl.step(q, np.zeros(6), f, 0.0)
        cons = ctrl.last_constraints
        assert cons.G_ge.shape == (3, 6)
        d = np.array([off[0], off[1], off[2]])
        n = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, -1.0, 0]])
        np.testing.assert_allclose(cons.G_ge, n @ J[:3], atol=1e-9)
        np.testing.assert_allclose(cons.h_ge, -gamma * d, atol=1e-9)
        slack = cons.G_ge @ cmd - cons.h_ge
        assert np.all(slack >= -1e-9), slack
        binding += int(np.sum(slack < 1e-7))
        assert np.all(cmd <= cons.ub + 1e-9) and np.all(cmd >= cons.lb - 1e-9)
    assert binding >= 6  # the pushes do make the rows active


def test_qp_region_far_patches_get_no_row(robot: Robot, q_ref: np.ndarray) -> None:
    qpf = _qp_module()
    from vfix.fixtures.region import Patch

    p = robot.fk(q_ref)[0]
    region = SimpleNamespace(patches=[Patch(Plane(p - np.array([0, 0, 0.2]), [0.0, 0.0, 1.0]))])
    ctrl = qpf.QPFixture(robot, region, gains=GAINS, mass=0.0, activation_distance=0.05)
    ctrl.reset(q_ref, np.zeros(6))
    ctrl.step(q_ref, np.zeros(6), np.array([0, 0, -10.0, 0, 0, 0]), 0.0)
    assert ctrl.last_constraints.G_ge.shape == (0, 6)
    assert ctrl.telemetry()["rows"] == 0


def test_qp_missing_qpsolvers_raises_missing_dependency_naming_the_extra(
    robot: Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    from vfix.baselines import qp_fixture

    monkeypatch.setitem(sys.modules, "qpsolvers", None)  # import raises ImportError
    with pytest.raises(MissingDependency, match=r"pip install 'vfix\[qp\]'"):
        qp_fixture.QPFixture(robot, Line([0.8, 0, 0.9], [0.9, 0, 0.9]))


def test_qp_unknown_backend_raises_missing_dependency_naming_it(robot: Robot) -> None:
    qpf = _qp_module()
    with pytest.raises(MissingDependency, match=r"qpsolvers\[nosuchsolver\]"):
        qpf.QPFixture(robot, Line([0.8, 0, 0.9], [0.9, 0, 0.9]), solver="nosuchsolver")


@pytest.mark.filterwarnings("ignore::PendingDeprecationWarning")
def test_qp_osqp_backend_satisfies_the_equality_rows_to_its_tolerance(
    robot: Robot, q_ref: np.ndarray
) -> None:
    qpf = _qp_module()
    pytest.importorskip("osqp", reason="optional qpsolvers backend osqp not installed")
    p = robot.fk(q_ref)[0]
    line = Line(p, p + np.array([0.1, 0.02, 0.0]), orientation=SIGMA_R)
    ctrl = qpf.QPFixture(
        robot, line, gains=GAINS, mass=0.0, solver="osqp", solver_options={"eps_abs": 1e-9}
    )
    ctrl.reset(q_ref, np.zeros(6))
    cmd = ctrl.step(q_ref, np.zeros(6), np.array([10.0, 5.0, -20.0, 0, 0, 0]), 0.0)
    cons = ctrl.last_constraints
    np.testing.assert_allclose(cons.A_eq @ cmd, cons.b_eq, atol=1e-6)


# ============================================================================= region culling
def _dome_and_cylinder():
    from vfix.geometry import Cylinder, Paraboloid

    cyl = Cylinder([0.9, 0.0, 0.7], [0.0, 0.0, 1.0], 0.2, 0.4)
    dome = Paraboloid(
        [0.95, 0.0, 0.9], [0.0, 0.0, -1.0], 34.626038781163434, [[-0.076, 0.076], [-0.076, 0.076]]
    )
    return cyl, dome


def test_patch_box_contains_the_surface_on_a_fine_grid() -> None:
    from vfix.baselines._common import patch_box

    for surface in _dome_and_cylinder():
        lo, hi = patch_box(surface)
        dom = np.asarray(surface.domain)
        for a in np.linspace(dom[0, 0], dom[0, 1], 97):
            for b in np.linspace(dom[1, 0], dom[1, 1], 13):
                x = surface.point_at(np.array([a, b]))
                assert np.all(x >= lo) and np.all(x <= hi)
    assert patch_box(Plane([0, 0, 0], [0, 0, 1.0])) is None  # unbounded: never culled


def test_region_tracker_culling_keeps_every_nearby_patch() -> None:
    """The bounding-box culling returns exactly the patches a brute-force search finds."""
    from vfix.baselines._common import RegionTracker
    from vfix.fixtures.region import Patch

    cyl, dome = _dome_and_cylinder()
    tiles = [
        Patch(
            Plane([0.75 + 0.1 * i, -0.15 + 0.1 * j, 0.7], [0.0, 0.0, 1.0], [[-0.05, 0.05]] * 2),
            feasible_side=1,
        )
        for i in range(3)
        for j in range(3)
    ]
    patches = [Patch(cyl, feasible_side=-1), Patch(dome, feasible_side=-1), *tiles]
    act = 0.02
    tracker = RegionTracker(SimpleNamespace(patches=patches), act)
    rng = np.random.default_rng(11)
    lo, hi = np.array([0.66, -0.24, 0.67]), np.array([1.14, 0.24, 0.9])
    seen: set[int] = set()
    for k in range(400):
        if k % 20 == 0:  # 20 short walks, each from near a random point of a random patch
            tracker.reset()
            surface = patches[k // 20 % len(patches)].surface
            dom = np.asarray(surface.domain)
            th = dom[:, 0] + rng.uniform(0.1, 0.9, 2) * (dom[:, 1] - dom[:, 0])
            p = surface.point_at(th) + rng.uniform(-0.005, 0.015) * surface.normal_at(th)
        p = np.clip(p + rng.normal(0.0, 0.005, 3), lo, hi)
        got = {pp.index: pp.distance for pp in tracker.update(p)}
        want = {}
        for i, patch in enumerate(patches):
            proj = patch.surface.closest_point(p)
            d = patch.feasible_side * proj.distance
            if patch.interior(proj.theta) and d < act:
                want[i] = d
        assert set(got) == set(want), (p, got, want)
        for i in got:
            assert abs(got[i] - want[i]) < 1e-9
        seen |= set(want)
    assert {0, 1} <= seen and len(seen) >= 5  # the walk does visit the wall, dome and tiles
