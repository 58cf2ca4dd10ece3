"""Inverse kinematics of the built-in arm: every SPEC §7 scene is reached with the paper's tool
orientation, inside the joint limits with margin, away from singularities, on the preferred
(elbow-up, wrist-not-flipped) branch; failures raise IKError with the residual."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from vfix.errors import ConfigurationError, IKError
from vfix.geometry.rotations import euler_zyx_from_matrix, matrix_from_euler_zyx
from vfix.robot import Robot
from vfix.robot.ik import inverse_kinematics, solve_ik
from vfix.robot.reachability import PAPER_TOOL_EULER_ZYX, check_reachability, scene_samples

EULER = np.array(PAPER_TOOL_EULER_ZYX)
MIN_SIGMA = 0.30  # smallest singular value of J_g over all scenes (docs/robot.md: 0.33)
MIN_MARGIN = 0.40  # [rad] smallest joint-limit margin over all scenes (docs/robot.md: 0.43)


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


@pytest.fixture(scope="module")
def scene_solutions(robot: Robot) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    out = {}
    for name, pts in scene_samples().items():
        out[name] = [(p, inverse_kinematics(robot, p, EULER)) for p in pts]
    return out


def elbow_height(robot: Robot, q: np.ndarray) -> float:
    """Height of the elbow above the shoulder-wrist line (> 0: elbow up) [m]."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    s, e, w = (data.oMi[i].translation for i in (2, 3, 5))
    u = (w - s) / np.linalg.norm(w - s)
    x = e - s
    return float((x - (x @ u) * u)[2])


def test_every_scene_sample_is_reached_to_1e_9(robot: Robot, scene_solutions) -> None:
    R_d = matrix_from_euler_zyx(EULER)
    for name, sols in scene_solutions.items():
        assert len(sols) >= 1, name
        for p, q in sols:
            p_q, R_q = robot.fk(q)
            assert np.linalg.norm(p_q - p) < 1e-9, (name, p)
            assert np.linalg.norm(pin.log3(R_d @ R_q.T)) < 1e-9, (name, p)


def test_scene_solutions_keep_limit_margin_and_stay_away_from_singularities(
    robot: Robot, scene_solutions
) -> None:
    for name, sols in scene_solutions.items():
        for p, q in sols:
            assert robot.limit_margin(q).min() >= MIN_MARGIN, (name, p, q)
            sigma = np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1]
            assert sigma >= MIN_SIGMA, (name, p, sigma)


def test_scene_solutions_are_elbow_up_and_wrist_not_flipped(robot: Robot, scene_solutions) -> None:
    for name, sols in scene_solutions.items():
        for p, q in sols:
            assert q[4] > 0.3, (name, p, q)  # joint 5 bent the non-flipped way
            assert elbow_height(robot, q) > 0.1, (name, p, q)


def test_reachability_report_agrees_with_bounds(robot: Robot) -> None:
    few = {k: v[::25] for k, v in scene_samples().items()}
    report = check_reachability(robot, few, warm_start=True)
    for name, r in report.items():
        assert r.n_reached == r.n_samples == len(few[name])
        assert r.min_sigma >= MIN_SIGMA and r.min_margin >= MIN_MARGIN
        assert r.max_residual < 1e-9


def test_ik_from_nearby_start_returns_the_nearby_solution(robot: Robot) -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        q_true = np.array(robot.q_home) + rng.uniform(-0.4, 0.4, 6)
        y = robot.output(q_true)
        q = inverse_kinematics(robot, y[:3], y[3:], q0=q_true + rng.uniform(-0.05, 0.05, 6))
        assert np.allclose(q, q_true, atol=1e-9)


def test_ik_result_never_leaves_joint_limits(robot: Robot) -> None:
    rng = np.random.default_rng(4)
    R_target = matrix_from_euler_zyx(EULER)
    for _ in range(30):
        p = rng.uniform([0.2, -1.2, 0.0], [1.8, 1.2, 2.0])
        res = solve_ik(robot, p, R_target, rng.uniform(-4, 4, 6), max_iterations=50)
        assert np.all(res.q >= robot.q_min) and np.all(res.q <= robot.q_max)
        assert res.iterations <= 50


def test_ik_reaches_random_reachable_poses_without_start_value(robot: Robot) -> None:
    rng = np.random.default_rng(5)
    for _ in range(15):
        q_true = rng.uniform(0.6 * robot.q_min, 0.6 * robot.q_max)
        q_true[5] = rng.uniform(-2.0, 2.0)
        p, R = robot.fk(q_true)
        q = inverse_kinematics(robot, p, euler_zyx_from_matrix(R))
        p_q, R_q = robot.fk(q)
        assert np.linalg.norm(p_q - p) < 1e-9
        assert np.linalg.norm(pin.log3(R @ R_q.T)) < 1e-9


def test_unreachable_target_raises_ik_error_with_residual(robot: Robot) -> None:
    with pytest.raises(IKError, match=r"best residual [0-9.e+-]+ m"):
        inverse_kinematics(robot, [3.0, 0.0, 1.0], EULER, n_random_seeds=2)


def test_limit_margin_requirement_rejects_solutions(robot: Robot) -> None:
    p = np.array([1.094, 0.02, 1.077])
    q = inverse_kinematics(robot, p, EULER)
    margin = robot.limit_margin(q).min()
    with pytest.raises(IKError, match="limit margin"):
        inverse_kinematics(robot, p, EULER, q0=q, min_limit_margin=margin + 0.1)


def test_robot_method_wraps_the_function(robot: Robot) -> None:
    p = np.array([0.83, 0.15, 0.9])
    assert np.array_equal(robot.inverse_kinematics(p, EULER), inverse_kinematics(robot, p, EULER))


def test_bad_ik_arguments_raise(robot: Robot) -> None:
    with pytest.raises(ConfigurationError, match=r"p must have shape \(3\)"):
        inverse_kinematics(robot, [1.0, 0.0], EULER)
    with pytest.raises(ConfigurationError, match="tol_position must be > 0"):
        inverse_kinematics(robot, [1.0, 0.0, 1.0], EULER, tol_position=0.0)
    with pytest.raises(ConfigurationError, match=r"q0 must have shape \(6\)"):
        inverse_kinematics(robot, [1.0, 0.0, 1.0], EULER, q0=np.zeros(3))
    assert math.isfinite(robot.limit_margin(robot.q_home).min())
