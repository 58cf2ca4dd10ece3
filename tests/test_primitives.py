"""The compiled primitives of vfix.geometry.primitives agree with the numpy references of
vfix.geometry.rotations (the specification) and with numpy's linear algebra."""

from __future__ import annotations

import numpy as np
import pytest

from vfix.geometry import primitives as pr
from vfix.geometry import rotations as rot

RNG = np.random.default_rng(20261221)
ANGLES = [RNG.uniform([-np.pi, -np.pi / 2, -np.pi], [np.pi, np.pi / 2, np.pi]) for _ in range(40)]


@pytest.mark.parametrize("e", ANGLES[:20])
def test_rotation_matrix_and_angles_match_the_numpy_reference(e):
    R = rot.matrix_from_euler_zyx(e)
    np.testing.assert_allclose(pr.nb_matrix_from_euler(e), R, atol=1e-15)
    np.testing.assert_allclose(pr.nb_euler_from_matrix(R), rot.euler_zyx_from_matrix(R), atol=1e-12)
    np.testing.assert_allclose(pr.nb_euler_from_matrix(R), e, atol=1e-9)


def test_angles_at_gimbal_lock_follow_the_reference_rule():
    for theta in (np.pi / 2, -np.pi / 2):
        R = rot.matrix_from_euler_zyx(np.array([0.4, theta, -0.3]))
        np.testing.assert_allclose(
            pr.nb_euler_from_matrix(R), rot.euler_zyx_from_matrix(R), atol=1e-12
        )


@pytest.mark.parametrize("e", ANGLES[20:30])
def test_euler_rate_matrix_its_inverse_and_rate(e):
    T = rot.euler_rate_matrix_zyx(e)
    np.testing.assert_allclose(pr.nb_T(e), T, atol=1e-15)
    Ti = np.empty((3, 3))
    assert pr.nb_T_inv(e, Ti)
    np.testing.assert_allclose(Ti, rot.euler_rate_matrix_zyx_inv(e), atol=1e-12)
    ed = RNG.normal(size=3)
    Td = np.array(pr.t_T_dot(tuple(e), tuple(ed))).reshape(3, 3)
    np.testing.assert_allclose(Td, rot.euler_rate_matrix_zyx_dot(e, ed), atol=1e-12)
    # and T-dot is the time derivative of T along e + t ed (central difference)
    h = 1e-6
    fd = (rot.euler_rate_matrix_zyx(e + h * ed) - rot.euler_rate_matrix_zyx(e - h * ed)) / (2 * h)
    np.testing.assert_allclose(Td, fd, atol=1e-8)


def test_T_inverse_reports_the_singularity():
    out = np.full((3, 3), np.nan)
    assert not pr.nb_T_inv(np.array([0.1, np.pi / 2, 0.0]), out)
    assert not np.any(out)


@pytest.mark.parametrize("n", [3, 6, 7])
def test_small_solve_matches_numpy_and_reports_singular(n):
    A = RNG.normal(size=(n, n)) + n * np.eye(n)
    b = RNG.normal(size=n)
    x = np.empty(n)
    assert pr.nb_solve(A, b, x)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-12, atol=1e-12)
    A[-1] = A[0]
    assert not pr.nb_solve(A, b, x)
    assert not pr.nb_solve(np.full((n, n), np.nan), b, x)


def test_transposed_3x3_solve():
    A = RNG.normal(size=(3, 3)) + 3 * np.eye(3)
    b = RNG.normal(size=3)
    ok, x = pr.t_solve3t(tuple(A.ravel()), tuple(b))
    assert ok
    np.testing.assert_allclose(np.array(x), np.linalg.solve(A.T, b), rtol=1e-12)
    ok, _ = pr.t_solve3t(tuple(np.zeros(9)), tuple(b))
    assert not ok


def test_sensor_wrench_transform_matches_the_rigid_body_formula():
    R_t = rot.matrix_from_euler_zyx(ANGLES[30])
    R_ts = rot.matrix_from_euler_zyx(ANGLES[31])
    p_ts = RNG.normal(size=3) * 0.1
    w_s = RNG.normal(size=6) * 10
    out = np.empty(6)
    pr.nb_sensor_wrench(R_t, np.concatenate([R_ts.ravel(), p_ts]), w_s, out)
    R_s = R_t @ R_ts
    f = R_s @ w_s[:3]
    m = R_s @ w_s[3:] + np.cross(R_t @ p_ts, f)
    np.testing.assert_allclose(out, np.concatenate([f, m]), atol=1e-12)


def test_wrap_is_into_minus_pi_to_pi():
    a = np.linspace(-20, 20, 401)
    w = np.array([pr.nb_wrap(float(x)) for x in a])
    assert np.all(w >= -np.pi) and np.all(w < np.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)


@pytest.mark.parametrize("flat", [False, True])
def test_wrench_sensor_world_transforms_are_inverse_and_conserve_virtual_work(flat):
    R_s = rot.matrix_from_euler_zyx(ANGLES[32])
    p_s = RNG.normal(size=3)
    p = p_s + RNG.normal(size=3) * 0.1
    w_s = RNG.normal(size=6) * 10
    R_arg = R_s.ravel() if flat else R_s
    w = np.empty(6)
    pr.nb_wrench_sensor_to_world(R_arg, p_s, p, w_s, w)
    # the rigid-body formula, written out with numpy
    f = R_s @ w_s[:3]
    np.testing.assert_allclose(w, np.concatenate([f, R_s @ w_s[3:] + np.cross(p_s - p, f)]),
                               atol=1e-12)  # fmt: skip
    # the same twist (v at p, ω) does the same work on both wrenches
    v_p, omega = RNG.normal(size=3), RNG.normal(size=3)
    v_s = v_p + np.cross(omega, p_s - p)
    work_s = w_s[:3] @ (R_s.T @ v_s) + w_s[3:] @ (R_s.T @ omega)
    np.testing.assert_allclose(w[:3] @ v_p + w[3:] @ omega, work_s, rtol=1e-12)
    back = np.empty(6)
    pr.nb_wrench_world_to_sensor(R_arg, p_s, p, w, back)
    np.testing.assert_allclose(back, w_s, atol=1e-12)


def test_batch_rotations_match_the_per_sample_reference_and_pass_nan_through():
    e = np.array([*ANGLES[:10], [0.4, np.pi / 2, -0.3]])
    R = pr.nb_matrices_from_euler(e)
    for k in range(10):
        np.testing.assert_allclose(R[k], rot.matrix_from_euler_zyx(e[k]), atol=1e-15)
    back = pr.nb_euler_from_matrices(R)
    for k in range(11):
        np.testing.assert_allclose(back[k], rot.euler_zyx_from_matrix(R[k]), atol=1e-12)
    assert np.all(np.isnan(pr.nb_euler_from_matrices(np.full((1, 3, 3), np.nan))))


@pytest.mark.parametrize("angle", [0.0, 1e-7, 1e-3, 0.7, 2.5, np.pi - 1e-7, np.pi])
def test_rotation_vector_inverts_rodrigues(angle):
    for _ in range(5):
        a = RNG.normal(size=3)
        a /= np.linalg.norm(a)
        K = rot.skew(a)
        R = np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)
        r = np.array(pr.t_rotvec(tuple(R.ravel())))
        if angle < np.pi - 1e-6:
            np.testing.assert_allclose(r, angle * a, atol=1e-8)
        else:  # ±a: the same rotation at π
            assert min(np.linalg.norm(r - angle * a), np.linalg.norm(r + angle * a)) < 1e-6
