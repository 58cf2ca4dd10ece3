"""Properties of the simulated operators and hand-target trajectories (vfix.sim)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.errors import ConfigurationError
from vfix.geometry import Circle, Plane
from vfix.geometry.rotations import matrix_from_euler_zyx
from vfix.sim.operator import (
    CompositeOperator,
    ConstantWrench,
    HandOperator,
    ScriptedPush,
    TremorNoise,
    ZeroOperator,
    rotation_vector,
    smooth_window,
)
from vfix.sim.trajectory import (
    CircleTrajectory,
    FunctionTrajectory,
    WaypointTrajectory,
)

I3 = np.eye(3)
Z3 = np.zeros(3)


# ----------------------------------------------------------------------------- hand model


def test_hand_force_equals_stiffness_times_error_exactly_for_a_static_target():
    rng = np.random.default_rng(0)
    K = np.array([300.0, 500.0, 800.0])
    target = np.array([0.9, 0.1, 1.0])
    hand = HandOperator(K, 40.0, target)
    for _ in range(20):
        p = target + rng.normal(0.0, 0.05, 3)
        w = hand.wrench(rng.random(), p, I3, Z3, Z3)
        assert np.array_equal(w[:3], K * (target - p))
        assert np.array_equal(w[3:], Z3)


def test_hand_force_adds_damping_on_velocity_error_of_a_moving_target():
    traj = FunctionTrajectory(lambda t: np.array([t, 0.0, 0.0]), lambda t: np.array([1.0, 0, 0]))
    hand = HandOperator(200.0, 30.0, traj)
    p, v = np.array([0.4, 0.1, 0.0]), np.array([0.5, 0.0, -0.2])
    w = hand.wrench(0.5, p, I3, v, Z3)
    expected = 200.0 * (np.array([0.5, 0, 0]) - p) + 30.0 * (np.array([1.0, 0, 0]) - v)
    assert np.allclose(w[:3], expected, rtol=0, atol=1e-12)


def test_hand_force_saturates_at_max_force_keeping_its_direction():
    hand = HandOperator(1000.0, 0.0, np.zeros(3), max_force=20.0)
    p = np.array([0.3, -0.4, 0.0])
    f = hand.wrench(0.0, p, I3, Z3, Z3)[:3]
    assert math.isclose(np.linalg.norm(f), 20.0, rel_tol=1e-12)
    assert np.allclose(f / 20.0, -p / np.linalg.norm(p), atol=1e-12)


def test_hand_moment_is_rotational_stiffness_times_rotation_vector_to_target():
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    angle = 0.3
    Rd = I3
    R = _rodrigues(axis, angle)  # tool turned by +angle about axis from the target
    hand = HandOperator(0.0, 0.0, np.zeros(3), rot_stiffness=10.0, rot_damping=2.0, rot_target=Rd)
    omega = np.array([0.1, 0.0, 0.2])
    m = hand.wrench(0.0, Z3, R, Z3, omega)[3:]
    assert np.allclose(m, -10.0 * angle * axis - 2.0 * omega, atol=1e-12)


def test_hand_without_rot_target_holds_the_first_seen_orientation():
    hand = HandOperator(0.0, 0.0, np.zeros(3), rot_stiffness=5.0)
    R0 = matrix_from_euler_zyx(np.array([0.1, 0.2, 0.3]))
    assert np.allclose(hand.wrench(0.0, Z3, R0, Z3, Z3)[3:], 0.0, atol=1e-12)
    R1 = R0 @ _rodrigues(np.array([0.0, 0.0, 1.0]), 0.1)
    assert np.linalg.norm(hand.wrench(0.001, Z3, R1, Z3, Z3)[3:]) == pytest.approx(0.5, rel=1e-9)
    hand.reset()
    assert np.allclose(hand.wrench(0.0, Z3, R1, Z3, Z3)[3:], 0.0, atol=1e-12)


@pytest.mark.parametrize("cutoff", [None, 10.0])
def test_hand_tremor_noise_has_configured_std_and_is_reproducible_by_seed(cutoff):
    def samples(seed):
        hand = HandOperator(
            0.0, 0.0, np.zeros(3), force_noise_std=0.8, noise_cutoff_hz=cutoff, seed=seed
        )
        return np.array([hand.wrench(k * 1e-3, Z3, I3, Z3, Z3)[:3] for k in range(20000)])

    a, b = samples(5), samples(5)
    assert np.array_equal(a, b)
    # filtered noise is correlated: fewer effective samples, so a looser tolerance
    tol = 0.03 if cutoff is None else 0.12
    assert np.all(np.abs(a.std(axis=0) / 0.8 - 1.0) < tol)
    assert not np.array_equal(a, samples(6))


def test_tremor_noise_restarts_its_sequence_on_reset_and_has_no_moment():
    tremor = TremorNoise(0.5, cutoff_hz=8.0, seed=3)
    a = np.array([tremor.wrench(k * 1e-3, Z3, I3, Z3, Z3) for k in range(3000)])
    tremor.reset()
    b = np.array([tremor.wrench(k * 1e-3, Z3, I3, Z3, Z3) for k in range(3000)])
    assert np.array_equal(a, b)
    assert np.all(a[:, 3:] == 0.0)
    # low-passed at 8 Hz: successive samples are strongly correlated
    x = a[:, 0]
    assert np.corrcoef(x[:-1], x[1:])[0, 1] > 0.9


def test_hand_is_silent_before_its_start_time():
    hand = HandOperator(100.0, 0.0, np.ones(3), start_time=1.0)
    assert np.array_equal(hand.wrench(0.5, Z3, I3, Z3, Z3), np.zeros(6))
    assert np.linalg.norm(hand.wrench(1.0, Z3, I3, Z3, Z3)) > 0


def test_hand_rejects_negative_stiffness():
    with pytest.raises(ConfigurationError, match="stiffness must be >= 0"):
        HandOperator([100.0, -1.0, 0.0], 0.0, np.zeros(3))


def test_rotation_vector_inverts_rodrigues_including_near_pi():
    rng = np.random.default_rng(2)
    for angle in [1e-8, 0.1, 1.0, 2.5, math.pi - 1e-7]:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        rv = rotation_vector(_rodrigues(axis, angle))
        assert np.allclose(rv, angle * axis, atol=1e-6)


# ----------------------------------------------------------------------------- trajectories


def test_waypoint_trajectory_passes_through_waypoints_at_scheduled_times():
    pts = np.array([[0.9, 0.0, 1.0], [1.0, 0.1, 1.0], [1.0, 0.1, 0.8], [0.95, -0.05, 0.85]])
    traj = WaypointTrajectory(pts, durations=[1.0, 2.0, 0.5], start_time=0.25)
    assert np.allclose(traj.times, [0.25, 1.25, 3.25, 3.75])
    for point, t in zip(pts, traj.times, strict=True):
        p, v = traj.evaluate(t)
        assert np.allclose(p, point, atol=1e-12)
        assert np.allclose(v, 0.0, atol=1e-12)  # minimum jerk: rest at waypoints
    assert np.allclose(traj.position(-1.0), pts[0])
    assert np.allclose(traj.position(10.0), pts[-1])


def test_waypoint_speeds_set_segment_durations_as_length_over_average_speed():
    pts = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.3, 0.4, 0.0]])
    traj = WaypointTrajectory(pts, speeds=0.1)
    assert np.allclose(traj.segment_durations, [3.0, 4.0])
    # minimum jerk peak speed = 1.875 × average at the segment midpoint
    assert np.linalg.norm(traj.velocity(1.5)) == pytest.approx(1.875 * 0.1, rel=1e-12)


@pytest.mark.parametrize("profile", ["minimum_jerk", "linear"])
def test_waypoint_velocity_is_the_derivative_of_position(profile):
    pts = np.array([[0.0, 0.0, 0.0], [0.2, 0.1, 0.0], [0.2, 0.3, 0.1]])
    traj = WaypointTrajectory(pts, durations=[1.3, 0.7], profile=profile)
    h = 1e-6
    for t in np.linspace(0.05, 1.95, 17):
        fd = (traj.position(t + h) - traj.position(t - h)) / (2 * h)
        assert np.allclose(traj.velocity(t), fd, atol=1e-6)


def test_waypoint_trajectory_rejects_both_speeds_and_durations():
    with pytest.raises(ConfigurationError, match="exactly one of speeds and durations"):
        WaypointTrajectory([[0, 0, 0], [1, 0, 0]], speeds=1.0, durations=1.0)


def test_circle_trajectory_stays_on_its_circle_and_covers_its_angle():
    c = np.array([0.83, 0.0, 0.9])
    traj = CircleTrajectory(c, 0.15, angle=2.5 * math.pi, duration=6.0, start_time=1.0)
    for t in np.linspace(0.0, 8.0, 41):
        p = traj.position(t)
        assert abs(np.linalg.norm(p - c) - 0.15) < 1e-12
        assert abs(p[2] - 0.9) < 1e-12
    assert traj.angle_at(7.0) == pytest.approx(2.5 * math.pi, rel=1e-12)
    h = 1e-6
    for t in np.linspace(1.1, 6.9, 9):
        fd = (traj.position(t + h) - traj.position(t - h)) / (2 * h)
        assert np.allclose(traj.velocity(t), fd, atol=1e-6)


def test_circle_trapezoid_profile_cruises_at_its_speed_and_takes_length_over_speed_plus_ramp():
    traj = CircleTrajectory(
        np.zeros(3), 0.2, angle=math.pi, speed=0.1, ramp_time=0.5, profile="trapezoid"
    )
    length = 0.2 * math.pi
    assert traj.duration == pytest.approx(length / 0.1 + 0.5, rel=1e-12)
    assert np.linalg.norm(traj.velocity(traj.duration / 2)) == pytest.approx(0.1, rel=1e-12)
    assert np.linalg.norm(traj.velocity(0.0)) == 0.0
    assert traj.angle_at(traj.duration) == pytest.approx(math.pi, rel=1e-12)
    h = 1e-6
    for t in np.linspace(0.05, traj.duration - 0.05, 23):
        fd = (traj.position(t + h) - traj.position(t - h)) / (2 * h)
        assert np.allclose(traj.velocity(t), fd, atol=1e-6)


def test_function_trajectory_finite_difference_velocity_matches_analytic():
    traj = FunctionTrajectory(lambda t: np.array([math.sin(t), t * t, 1.0]))
    assert np.allclose(traj.velocity(0.7), [math.cos(0.7), 1.4, 0.0], atol=1e-8)


# ----------------------------------------------------------------------------- scripted pushes


def test_scripted_push_has_configured_magnitude_duration_and_direction():
    push = ScriptedPush(2.0, 1.5, [0.0, 0.0, -2.0], 40.0, ramp=0.2)
    t = np.arange(0.0, 5.0, 1e-3)
    f = np.array([push.wrench(tk, Z3, I3, Z3, Z3) for tk in t])
    mag = np.linalg.norm(f[:, :3], axis=1)
    assert np.allclose(f[:, 3:], 0.0)
    assert mag.max() == pytest.approx(40.0, rel=1e-12)
    active = t[mag > 0]
    assert active.min() > 2.0 - 1e-12 and active.max() < 3.5 + 1e-12
    assert active.max() - active.min() == pytest.approx(1.5, abs=2e-3)
    plateau = (t >= 2.2) & (t <= 3.3)
    assert np.allclose(f[plateau, 2], -40.0, rtol=0, atol=1e-12)
    # C¹ ramps: no jump larger than the cosine ramp's maximum slope allows
    assert np.max(np.abs(np.diff(mag))) <= 40.0 * math.pi / (2 * 0.2) * 1e-3 * 1.001


def test_smooth_window_is_zero_outside_and_one_on_plateau():
    assert smooth_window(0.99, 1.0, 2.0, 0.5) == 0.0
    assert smooth_window(3.01, 1.0, 2.0, 0.5) == 0.0
    assert smooth_window(2.0, 1.0, 2.0, 0.5) == 1.0
    assert smooth_window(1.25, 1.0, 2.0, 0.5) == pytest.approx(0.5)


def test_manifold_push_on_a_circle_points_along_the_outward_radial_normal():
    circle = Circle([0.83, 0.0, 0.9], 0.15)
    push = ScriptedPush(0.0, 1.0, "normal", 30.0, frame="manifold", manifold=circle)
    p = np.array([0.83, 0.0, 0.9]) + np.array([0.1, 0.12, 0.02])
    f = push.wrench(0.5, p, I3, Z3, Z3)[:3]
    radial = np.array([0.1, 0.12, 0.0]) / np.linalg.norm([0.1, 0.12, 0.0])
    assert np.allclose(f, 30.0 * radial, atol=1e-9)


def test_manifold_push_on_a_plane_follows_its_normal_and_named_axes_are_orthonormal():
    n = np.array([0.0, 0.6, 0.8])
    plane = Plane([0.9, 0.0, 0.8], n)
    p = np.array([1.0, 0.1, 0.9])
    forces = {}
    for name in ("tangent1", "tangent2", "normal"):
        push = ScriptedPush(0.0, 1.0, name, 10.0, frame="manifold", manifold=plane)
        forces[name] = push.wrench(0.5, p, I3, Z3, Z3)[:3] / 10.0
    F = np.column_stack([forces["tangent1"], forces["tangent2"], forces["normal"]])
    assert np.allclose(F.T @ F, np.eye(3), atol=1e-9)
    assert np.allclose(np.cross(F[:, 0], F[:, 1]), F[:, 2], atol=1e-9)
    assert abs(abs(forces["normal"] @ n) - 1.0) < 1e-9


def test_manifold_push_rejects_unknown_axis_name():
    with pytest.raises(ConfigurationError, match="direction must be one of"):
        ScriptedPush(0.0, 1.0, "sideways", 1.0, frame="manifold", manifold=Circle(Z3, 1.0))


# ----------------------------------------------------------------------------- combinations


def test_constant_wrench_acts_only_in_its_window():
    w = np.arange(1.0, 7.0)
    op = ConstantWrench(w, start=1.0, stop=2.0)
    assert np.array_equal(op.wrench(0.5, Z3, I3, Z3, Z3), np.zeros(6))
    assert np.array_equal(op.wrench(1.5, Z3, I3, Z3, Z3), w)
    assert np.array_equal(op.wrench(2.0, Z3, I3, Z3, Z3), np.zeros(6))


def test_composite_operator_is_the_sum_and_resets_members():
    hand = HandOperator(100.0, 0.0, np.ones(3), rot_stiffness=1.0)
    const = ConstantWrench(np.array([1.0, 2.0, 3.0, 0.0, 0.0, 0.0]))
    comp = hand + const + ZeroOperator()
    assert isinstance(comp, CompositeOperator) and len(comp.operators) == 3
    p = np.array([0.5, 0.2, 0.1])
    total = comp.wrench(0.0, p, I3, Z3, Z3)
    assert np.allclose(total, hand.wrench(0.0, p, I3, Z3, Z3) + const.wrench(0.0, p, I3, Z3, Z3))
    comp.reset()
    assert hand._R_hold is None


def _rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
