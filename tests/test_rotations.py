"""Properties of the ZYX Euler conventions of App. B (eqs. (46), (47), (50))."""

from __future__ import annotations

import numpy as np
import pytest

from vfix.errors import SingularityError
from vfix.geometry import rotations as rot

RNG = np.random.default_rng(1)


def _random_euler(n: int) -> np.ndarray:
    e = RNG.uniform(-np.pi, np.pi, size=(n, 3))
    e[:, 1] = RNG.uniform(-1.4, 1.4, size=n)
    return e


def test_matrix_is_rz_ry_rx_product():
    for e in _random_euler(20):
        R = rot.rot_z(e[0]) @ rot.rot_y(e[1]) @ rot.rot_x(e[2])
        assert np.allclose(rot.matrix_from_euler_zyx(e), R, atol=1e-14)


def test_euler_from_matrix_inverts_matrix_from_euler():
    for e in _random_euler(200):
        back = rot.euler_zyx_from_matrix(rot.matrix_from_euler_zyx(e))
        assert np.allclose(back, e, atol=1e-12)


@pytest.mark.parametrize("theta", [np.pi / 2, -np.pi / 2])
def test_gimbal_lock_returns_psi_zero_and_reproduces_the_rotation(theta):
    for phi, psi in RNG.uniform(-np.pi, np.pi, size=(20, 2)):
        R = rot.matrix_from_euler_zyx(np.array([phi, theta, psi]))
        e = rot.euler_zyx_from_matrix(R)
        assert e[2] == 0.0
        assert abs(abs(e[1]) - np.pi / 2) < 1e-7
        assert np.allclose(rot.matrix_from_euler_zyx(e), R, atol=1e-7)


def test_T_maps_euler_rates_to_world_angular_velocity():
    """ω = T(φ) φ̇ (46): compare with the finite difference Ṙ Rᵀ = skew(ω)."""
    h = 1e-6
    for e in _random_euler(50):
        de = RNG.normal(size=3)
        Rp = rot.matrix_from_euler_zyx(e + h * de)
        Rm = rot.matrix_from_euler_zyx(e - h * de)
        R = rot.matrix_from_euler_zyx(e)
        W = (Rp - Rm) / (2 * h) @ R.T
        omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
        assert np.allclose(rot.angular_velocity_from_euler_rates(e, de), omega, atol=1e-8)


def test_T_columns_are_ez_rz_ey_rzry_ex():
    for e in _random_euler(10):
        T = rot.euler_rate_matrix_zyx(e)
        assert np.allclose(T[:, 0], [0, 0, 1])
        assert np.allclose(T[:, 1], rot.rot_z(e[0]) @ [0, 1, 0])
        assert np.allclose(T[:, 2], rot.rot_z(e[0]) @ rot.rot_y(e[1]) @ [1, 0, 0])


def test_T_inverse_is_the_inverse():
    for e in _random_euler(50):
        T = rot.euler_rate_matrix_zyx(e)
        assert np.allclose(rot.euler_rate_matrix_zyx_inv(e) @ T, np.eye(3), atol=1e-10)


def test_T_dot_matches_finite_difference():
    h = 1e-6
    for e in _random_euler(50):
        de = RNG.normal(size=3)
        fd = (rot.euler_rate_matrix_zyx(e + h * de) - rot.euler_rate_matrix_zyx(e - h * de)) / (
            2 * h
        )
        assert np.allclose(rot.euler_rate_matrix_zyx_dot(e, de), fd, atol=1e-8)


def test_angular_acceleration_matches_finite_difference_of_omega():
    h = 1e-6
    for e in _random_euler(20):
        de, dde = RNG.normal(size=3), RNG.normal(size=3)

        def omega(s: float, e=e, de=de, dde=dde) -> np.ndarray:
            es = e + s * de + 0.5 * s * s * dde
            return rot.angular_velocity_from_euler_rates(es, de + s * dde)

        fd = (omega(h) - omega(-h)) / (2 * h)
        assert np.allclose(rot.angular_acceleration_from_euler_zyx(e, de, dde), fd, atol=1e-7)


@pytest.mark.parametrize("theta", [np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-8])
def test_T_inverse_raises_singularity_error_at_cos_theta_zero(theta):
    e = np.array([0.3, theta, -0.2])
    with pytest.raises(SingularityError, match="theta"):
        rot.euler_rate_matrix_zyx_inv(e)
    with pytest.raises(SingularityError):
        rot.euler_rates_from_angular_velocity(e, np.ones(3))


def test_relative_rotation_is_rbt_ra():
    Ra = rot.matrix_from_euler_zyx(np.array([0.1, 0.2, 0.3]))
    Rb = rot.matrix_from_euler_zyx(np.array([-0.4, 0.5, 1.0]))
    Rab = rot.relative_rotation(Ra, Rb)
    assert np.allclose(Rb @ Rab, Ra)


def test_skew_is_cross_product():
    a, b = RNG.normal(size=3), RNG.normal(size=3)
    assert np.allclose(rot.skew(a) @ b, np.cross(a, b))
