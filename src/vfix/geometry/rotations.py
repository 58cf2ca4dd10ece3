"""Rotations in the paper's convention (App. B).

Orientation is given by ZYX Euler angles ``euler_zyx = [phi, theta, psi]`` (the paper's
φ_e = [φ, ϑ, ψ]) with

    R = Rz(phi) @ Ry(theta) @ Rx(psi).

The angular velocity in the world frame is ω = T(φ_e) φ̇_e, eq. (46), with T from eq. (47):
the columns of T are e_z, Rz e_y and Rz Ry e_x. T is singular at cos(theta) = 0.

Names follow pytransform3d's ``<to>_from_<from>``. Frame naming: ``R_a2b`` maps coordinates
in frame a to frame b; a rotation "of frame p relative to frame d" is R_p^d = R_dᵀ R_p, eq. (24).

Singularity behaviour (documented and tested):
  * :func:`euler_zyx_from_matrix` is defined everywhere. At |cos(theta)| < ``GIMBAL_TOL`` only
    φ ± ψ is determined; it then returns ψ = 0 and puts the whole rotation about the vertical
    into φ (so the result still reproduces R).
  * :func:`euler_rate_matrix_zyx_inv` and everything that needs T⁻¹ raise
    :class:`vfix.errors.SingularityError` when |cos(theta)| < ``min_cos`` (default 1e-6).
"""

from __future__ import annotations

import math

import numpy as np

from vfix.errors import SingularityError

__all__ = [
    "GIMBAL_TOL",
    "angular_acceleration_from_euler_zyx",
    "angular_velocity_from_euler_rates",
    "euler_rate_matrix_zyx",
    "euler_rate_matrix_zyx_dot",
    "euler_rate_matrix_zyx_inv",
    "euler_rates_from_angular_velocity",
    "euler_zyx_from_matrix",
    "matrix_from_euler_zyx",
    "relative_rotation",
    "rot_x",
    "rot_y",
    "rot_z",
    "skew",
]

GIMBAL_TOL = 1e-9
"""|cos(theta)| below which :func:`euler_zyx_from_matrix` treats the angles as gimbal-locked."""


def rot_x(a: float) -> np.ndarray:
    """Elementary rotation about x by ``a`` [rad]. Returns (3, 3)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Elementary rotation about y by ``a`` [rad]. Returns (3, 3)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Elementary rotation about z by ``a`` [rad]. Returns (3, 3)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix: ``skew(a) @ b == cross(a, b)``. ``v`` (3,), returns (3, 3)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def matrix_from_euler_zyx(euler_zyx: np.ndarray) -> np.ndarray:
    """R = Rz(φ) Ry(ϑ) Rx(ψ) from ``euler_zyx = [φ, ϑ, ψ]`` in [rad]. Returns (3, 3)."""
    cf, sf = math.cos(euler_zyx[0]), math.sin(euler_zyx[0])
    ct, st = math.cos(euler_zyx[1]), math.sin(euler_zyx[1])
    cp, sp = math.cos(euler_zyx[2]), math.sin(euler_zyx[2])
    return np.array(
        [
            [cf * ct, cf * st * sp - sf * cp, cf * st * cp + sf * sp],
            [sf * ct, sf * st * sp + cf * cp, sf * st * cp - cf * sp],
            [-st, ct * sp, ct * cp],
        ]
    )


def euler_zyx_from_matrix(R: np.ndarray) -> np.ndarray:
    """ZYX Euler angles [φ, ϑ, ψ] in [rad] of a rotation matrix ``R`` (3, 3).

    Ranges: φ, ψ ∈ (-π, π], ϑ ∈ [-π/2, π/2]. At gimbal lock (|cos ϑ| < GIMBAL_TOL) returns
    ψ = 0 and the rotation about the vertical in φ; the result still reproduces ``R``.
    """
    c_theta = math.hypot(R[0, 0], R[1, 0])
    theta = math.atan2(-R[2, 0], c_theta)
    if c_theta < GIMBAL_TOL:
        # Gimbal lock: only phi - psi (theta = +pi/2) or phi + psi (theta = -pi/2) is defined.
        phi = math.atan2(-R[0, 1], R[1, 1])
        return np.array([phi, theta, 0.0])
    phi = math.atan2(R[1, 0], R[0, 0])
    psi = math.atan2(R[2, 1], R[2, 2])
    return np.array([phi, theta, psi])


def euler_rate_matrix_zyx(euler_zyx: np.ndarray) -> np.ndarray:
    """T(φ_e) of eq. (47): ω = T φ̇_e with ω in the world frame. Returns (3, 3)."""
    cf, sf = math.cos(euler_zyx[0]), math.sin(euler_zyx[0])
    ct, st = math.cos(euler_zyx[1]), math.sin(euler_zyx[1])
    return np.array([[0.0, -sf, cf * ct], [0.0, cf, sf * ct], [1.0, 0.0, -st]])


def euler_rate_matrix_zyx_inv(euler_zyx: np.ndarray, min_cos: float = 1e-6) -> np.ndarray:
    """T⁻¹(φ_e), so that φ̇_e = T⁻¹ ω. Returns (3, 3).

    Raises:
        SingularityError: if |cos ϑ| < ``min_cos`` (representation singularity of ZYX angles).
    """
    cf, sf = math.cos(euler_zyx[0]), math.sin(euler_zyx[0])
    ct, st = math.cos(euler_zyx[1]), math.sin(euler_zyx[1])
    if abs(ct) < min_cos:
        raise SingularityError(
            f"ZYX Euler angles are singular at theta = {euler_zyx[1]!r} rad "
            f"(|cos theta| = {abs(ct):.3g} < {min_cos:g}); use the geometric-Jacobian "
            "orientation laws (25)-(27)/(32)-(33), which stay regular there",
            value=float(euler_zyx[1]),
        )
    return np.array([[cf * st / ct, sf * st / ct, 1.0], [-sf, cf, 0.0], [cf / ct, sf / ct, 0.0]])


def euler_rate_matrix_zyx_dot(euler_zyx: np.ndarray, euler_zyx_dot: np.ndarray) -> np.ndarray:
    """Ṫ = dT/dt for angles ``euler_zyx`` and rates ``euler_zyx_dot`` [rad/s]. Returns (3, 3)."""
    cf, sf = math.cos(euler_zyx[0]), math.sin(euler_zyx[0])
    ct, st = math.cos(euler_zyx[1]), math.sin(euler_zyx[1])
    df, dt = euler_zyx_dot[0], euler_zyx_dot[1]
    return np.array(
        [
            [0.0, -cf * df, -sf * df * ct - cf * st * dt],
            [0.0, -sf * df, cf * df * ct - sf * st * dt],
            [0.0, 0.0, -ct * dt],
        ]
    )


def angular_velocity_from_euler_rates(
    euler_zyx: np.ndarray, euler_zyx_dot: np.ndarray
) -> np.ndarray:
    """ω = T(φ_e) φ̇_e, eq. (46). Returns (3,) in [rad/s], world frame."""
    return euler_rate_matrix_zyx(euler_zyx) @ euler_zyx_dot


def euler_rates_from_angular_velocity(
    euler_zyx: np.ndarray, omega: np.ndarray, min_cos: float = 1e-6
) -> np.ndarray:
    """φ̇_e = T⁻¹(φ_e) ω. Returns (3,) in [rad/s]. Raises SingularityError near cos ϑ = 0."""
    return euler_rate_matrix_zyx_inv(euler_zyx, min_cos) @ omega


def angular_acceleration_from_euler_zyx(
    euler_zyx: np.ndarray, euler_zyx_dot: np.ndarray, euler_zyx_ddot: np.ndarray
) -> np.ndarray:
    """ω̇ = T φ̈_e + Ṫ φ̇_e. Returns (3,) in [rad/s²], world frame."""
    return (
        euler_rate_matrix_zyx(euler_zyx) @ euler_zyx_ddot
        + euler_rate_matrix_zyx_dot(euler_zyx, euler_zyx_dot) @ euler_zyx_dot
    )


def relative_rotation(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """Rotation of frame a relative to frame b, R_a^b = R_bᵀ R_a (eq. (24)). Returns (3, 3)."""
    return R_b.T @ R_a
