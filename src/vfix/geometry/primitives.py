"""Small compiled primitives that every compiled kernel of vfix shares: rotations, wrench
transforms, small linear solves.

One implementation of each (numba, ``cache=True``); the numpy reference functions of
:mod:`vfix.geometry.rotations` are the specification they are tested against
(``tests/test_primitives.py``). Conventions (SPEC §2): R = Rz(φ) Ry(ϑ) Rx(ψ) with ZYX angles
``e = (φ, ϑ, ψ)``; T(φ_e) of (47) maps ZYX rates to the angular velocity, ω = T φ̇_e; wrenches are
``[f (3,); m (3,)]``.

Two interfaces:

* ``t_*``: on tuples (3-vectors as 3-tuples, 3×3 matrices as row-major 9-tuples). Inside a
  kernel they allocate nothing, which is why the per-sample kernels use them (a numpy 3×3
  temporary per call would cost a heap allocation each).
* ``nb_*``: array interfaces (write into ``out`` where a buffer is given).

Hand-written rather than numpy/scipy because they are called from inside other numba kernels
(numba's ``np.linalg`` needs LAPACK and allocates; a 6×6 LU here is ~10× faster per call).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vfix.geometry.rotations import GIMBAL_TOL

__all__ = [
    "GIMBAL_TOL",
    "MIN_COS",
    "nb_T",
    "nb_T_inv",
    "nb_euler_from_matrices",
    "nb_euler_from_matrix",
    "nb_matrices_from_euler",
    "nb_matrix_from_euler",
    "nb_sensor_wrench",
    "nb_solve",
    "nb_wrap",
    "nb_wrench_sensor_to_world",
    "nb_wrench_world_to_sensor",
    "t_T",
    "t_T_dot",
    "t_T_inv",
    "t_add",
    "t_cross",
    "t_euler",
    "t_mat",
    "t_mm",
    "t_mtm",
    "t_mtv",
    "t_mv",
    "t_rot",
    "t_rotvec",
    "t_scale",
    "t_solve3t",
    "t_sub",
    "t_vec",
    "t_wrench_to_sensor",
    "t_wrench_to_world",
]

MIN_COS = 1e-6  # |cos ϑ| below which T⁻¹(φ_e) of (47) is treated as singular
_GIMBAL_TOL = GIMBAL_TOL  # a module-level float the kernels freeze at compile time
_MIN_COS = MIN_COS
_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def nb_wrap(a: float) -> float:
    """Wrap an angle to [−π, π)."""
    return (a + math.pi) % _TWO_PI - math.pi


@njit(cache=True, inline="always")
def t_vec(a: np.ndarray, o: int = 0) -> tuple[float, float, float]:
    """``(a[o], a[o+1], a[o+2])``. Inlined: called with literal offsets and with many array
    types (plain, nested in a record), it would otherwise compile once per combination."""
    return (a[o], a[o + 1], a[o + 2])


@njit(cache=True, inline="always")
def t_mat(A: np.ndarray) -> tuple:
    """A (3, 3) array as a row-major 9-tuple (inlined, as :func:`t_vec`)."""
    return (A[0, 0], A[0, 1], A[0, 2], A[1, 0], A[1, 1], A[1, 2], A[2, 0], A[2, 1], A[2, 2])


@njit(cache=True)
def t_add(a: tuple, b: tuple) -> tuple:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(cache=True)
def t_sub(a: tuple, b: tuple) -> tuple:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True)
def t_scale(s: float, a: tuple) -> tuple:
    return (s * a[0], s * a[1], s * a[2])


@njit(cache=True)
def t_cross(a: tuple, b: tuple) -> tuple:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True)
def t_mv(M: tuple, v: tuple) -> tuple:
    """M v."""
    return (
        M[0] * v[0] + M[1] * v[1] + M[2] * v[2],
        M[3] * v[0] + M[4] * v[1] + M[5] * v[2],
        M[6] * v[0] + M[7] * v[1] + M[8] * v[2],
    )


@njit(cache=True)
def t_mtv(M: tuple, v: tuple) -> tuple:
    """Mᵀ v."""
    return (
        M[0] * v[0] + M[3] * v[1] + M[6] * v[2],
        M[1] * v[0] + M[4] * v[1] + M[7] * v[2],
        M[2] * v[0] + M[5] * v[1] + M[8] * v[2],
    )


@njit(cache=True)
def t_mm(A: tuple, B: tuple) -> tuple:
    """A B."""
    return (
        A[0] * B[0] + A[1] * B[3] + A[2] * B[6],
        A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
        A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
        A[3] * B[0] + A[4] * B[3] + A[5] * B[6],
        A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
        A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
        A[6] * B[0] + A[7] * B[3] + A[8] * B[6],
        A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
        A[6] * B[2] + A[7] * B[5] + A[8] * B[8],
    )


@njit(cache=True)
def t_mtm(A: tuple, B: tuple) -> tuple:
    """Aᵀ B."""
    return (
        A[0] * B[0] + A[3] * B[3] + A[6] * B[6],
        A[0] * B[1] + A[3] * B[4] + A[6] * B[7],
        A[0] * B[2] + A[3] * B[5] + A[6] * B[8],
        A[1] * B[0] + A[4] * B[3] + A[7] * B[6],
        A[1] * B[1] + A[4] * B[4] + A[7] * B[7],
        A[1] * B[2] + A[4] * B[5] + A[7] * B[8],
        A[2] * B[0] + A[5] * B[3] + A[8] * B[6],
        A[2] * B[1] + A[5] * B[4] + A[8] * B[7],
        A[2] * B[2] + A[5] * B[5] + A[8] * B[8],
    )


@njit(cache=True)
def t_rot(e: tuple) -> tuple:
    """R = Rz(φ) Ry(ϑ) Rx(ψ) of ``e = (φ, ϑ, ψ)``."""
    cf, sf = math.cos(e[0]), math.sin(e[0])
    ct, st = math.cos(e[1]), math.sin(e[1])
    cp, sp = math.cos(e[2]), math.sin(e[2])
    return (
        cf * ct,
        cf * st * sp - sf * cp,
        cf * st * cp + sf * sp,
        sf * ct,
        sf * st * sp + cf * cp,
        sf * st * cp - cf * sp,
        -st,
        ct * sp,
        ct * cp,
    )


@njit(cache=True)
def t_euler(R: tuple) -> tuple:
    """ZYX angles of R (same branch and gimbal-lock rule as ``euler_zyx_from_matrix``)."""
    c_theta = math.hypot(R[0], R[3])
    theta = math.atan2(-R[6], c_theta)
    if c_theta < _GIMBAL_TOL:
        return (math.atan2(-R[1], R[4]), theta, 0.0)
    return (math.atan2(R[3], R[0]), theta, math.atan2(R[7], R[8]))


@njit(cache=True)
def t_T(e: tuple) -> tuple:
    """T(φ_e) of (47): ω = T φ̇_e."""
    cf, sf = math.cos(e[0]), math.sin(e[0])
    ct, st = math.cos(e[1]), math.sin(e[1])
    return (0.0, -sf, cf * ct, 0.0, cf, sf * ct, 1.0, 0.0, -st)


@njit(cache=True)
def t_T_inv(e: tuple) -> tuple:
    """``(ok, T⁻¹(φ_e))``; ok is False (and the matrix zero) if |cos ϑ| < 1e-6."""
    cf, sf = math.cos(e[0]), math.sin(e[0])
    ct, st = math.cos(e[1]), math.sin(e[1])
    if abs(ct) < _MIN_COS:
        return (False, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    return (True, (cf * st / ct, sf * st / ct, 1.0, -sf, cf, 0.0, cf / ct, sf / ct, 0.0))


@njit(cache=True)
def t_T_dot(e: tuple, ed: tuple) -> tuple:
    """Ṫ(φ_e, φ̇_e)."""
    cf, sf = math.cos(e[0]), math.sin(e[0])
    ct, st = math.cos(e[1]), math.sin(e[1])
    dph, dth = ed[0], ed[1]
    return (
        0.0,
        -cf * dph,
        -sf * dph * ct - cf * st * dth,
        0.0,
        -sf * dph,
        cf * dph * ct - sf * st * dth,
        0.0,
        0.0,
        -ct * dth,
    )


@njit(cache=True)
def t_solve3t(A: tuple, b: tuple) -> tuple:
    """``(ok, x)`` with Aᵀ x = b (adjugate formula, A row-major 9-tuple)."""
    # rows of A = columns of Aᵀ: Aᵀ x = b  <=>  x = A⁻ᵀ b
    r0 = (A[0], A[1], A[2])
    r1 = (A[3], A[4], A[5])
    r2 = (A[6], A[7], A[8])
    c12 = t_cross(r1, r2)
    c20 = t_cross(r2, r0)
    c01 = t_cross(r0, r1)
    det = r0[0] * c12[0] + r0[1] * c12[1] + r0[2] * c12[2]
    scale = 0.0
    for i in range(9):
        scale = max(scale, abs(A[i]))
    if not (abs(det) > 1e-13 * scale * scale * scale):
        return (False, (0.0, 0.0, 0.0))
    # A⁻¹ = [c12 c20 c01] / det (columns); A⁻ᵀ has these as rows.
    inv = 1.0 / det
    return (
        True,
        (
            inv * (c12[0] * b[0] + c12[1] * b[1] + c12[2] * b[2]),
            inv * (c20[0] * b[0] + c20[1] * b[1] + c20[2] * b[2]),
            inv * (c01[0] * b[0] + c01[1] * b[1] + c01[2] * b[2]),
        ),
    )


@njit(cache=True)
def nb_matrix_from_euler(e: np.ndarray) -> np.ndarray:
    """R = Rz(φ) Ry(ϑ) Rx(ψ) of ``e = [φ, ϑ, ψ]``. Returns (3, 3)."""
    return np.array(t_rot(t_vec(e))).reshape(3, 3)


@njit(cache=True)
def nb_euler_from_matrix(R: np.ndarray) -> np.ndarray:
    """ZYX angles (3,) of ``R`` (3, 3)."""
    return np.array(t_euler(t_mat(R)))


@njit(cache=True)
def nb_T(e: np.ndarray) -> np.ndarray:
    """T(φ_e) of (47). Returns (3, 3)."""
    return np.array(t_T(t_vec(e))).reshape(3, 3)


@njit(cache=True)
def nb_T_inv(e: np.ndarray, out: np.ndarray) -> bool:
    """Write T⁻¹(φ_e) into ``out`` (3, 3); return False if |cos ϑ| < 1e-6 (singular)."""
    ok, Ti = t_T_inv(t_vec(e))
    for i in range(3):
        for j in range(3):
            out[i, j] = Ti[3 * i + j]
    return ok


@njit(cache=True)
def nb_solve(A: np.ndarray, b: np.ndarray, x: np.ndarray) -> bool:
    """Solve ``A x = b`` (small n) by LU with partial pivoting; False if A is singular."""
    n = b.shape[0]
    M = A.copy()
    r = b.copy()
    scale = 0.0
    for i in range(n):
        for j in range(n):
            scale = max(scale, abs(M[i, j]))
    if scale == 0.0 or not math.isfinite(scale):
        return False
    tol = 1e-13 * scale
    for c in range(n):
        piv = c
        best = abs(M[c, c])
        for i in range(c + 1, n):
            if abs(M[i, c]) > best:
                best = abs(M[i, c])
                piv = i
        if best <= tol:
            return False
        if piv != c:
            for j in range(n):
                tmp = M[c, j]
                M[c, j] = M[piv, j]
                M[piv, j] = tmp
            tmp = r[c]
            r[c] = r[piv]
            r[piv] = tmp
        inv = 1.0 / M[c, c]
        for i in range(c + 1, n):
            f = M[i, c] * inv
            if f != 0.0:
                for j in range(c + 1, n):
                    M[i, j] -= f * M[c, j]
                r[i] -= f * r[c]
    for i in range(n - 1, -1, -1):
        s = r[i]
        for j in range(i + 1, n):
            s -= M[i, j] * x[j]
        x[i] = s / M[i, i]
    return True


@njit(cache=True)
def nb_sensor_wrench(R_t: np.ndarray, sens: np.ndarray, w: np.ndarray, out: np.ndarray) -> None:
    """Sensor wrench → world axes about the TCP, from the TCP rotation (same link).

    With the constant sensor pose in TCP coordinates ``sens`` = [R_ts (9, row-major), p_ts (3)]
    (:meth:`vfix.robot.Robot.sensor_to_tcp`): R_s = R_t R_ts, p_s − p_t = R_t p_ts, so
    f = R_s f_s and m = R_s m_s + (p_s − p_t) × f, as
    :meth:`~vfix.robot.Robot.wrench_sensor_to_world_tcp`. Writes ``out`` (6,); NaN/inf pass
    through.
    """
    a = (
        sens[0] * w[0] + sens[1] * w[1] + sens[2] * w[2],
        sens[3] * w[0] + sens[4] * w[1] + sens[5] * w[2],
        sens[6] * w[0] + sens[7] * w[1] + sens[8] * w[2],
    )
    b = (
        sens[0] * w[3] + sens[1] * w[4] + sens[2] * w[5],
        sens[3] * w[3] + sens[4] * w[4] + sens[5] * w[5],
        sens[6] * w[3] + sens[7] * w[4] + sens[8] * w[5],
    )
    R = t_mat(R_t)
    f, m = t_wrench_to_world(R, t_mv(R, (sens[9], sens[10], sens[11])), a, b)
    for i in range(3):
        out[i] = f[i]
        out[3 + i] = m[i]


@njit(cache=True)
def t_wrench_to_world(R_s: tuple, r: tuple, f_s: tuple, m_s: tuple) -> tuple:
    """A wrench in sensor axes about the sensor origin → world axes about a point p.

    f = R_s f_s, m = R_s m_s + r × f with r = p_s − p (world) [m]: J_sᵀ [f; R_s m_s] = J_pᵀ
    [f; m] (virtual work). ``R_s`` row-major 9-tuple (sensor to world). Returns ``(f, m)``
    3-tuples [N], [Nm].
    """
    f = t_mv(R_s, f_s)
    return f, t_add(t_mv(R_s, m_s), t_cross(r, f))


@njit(cache=True)
def t_wrench_to_sensor(R_s: tuple, r: tuple, f: tuple, m: tuple) -> tuple:
    """Inverse of :func:`t_wrench_to_world`: f_s = R_sᵀ f, m_s = R_sᵀ (m − r × f).

    ``(f, m)``: world axes, moment about p; r = p_s − p [m]. Returns ``(f_s, m_s)`` in sensor
    axes about the sensor origin.
    """
    return t_mtv(R_s, f), t_mtv(R_s, t_sub(m, t_cross(r, f)))


@njit(cache=True)
def nb_wrench_sensor_to_world(
    R_s: np.ndarray, p_s: np.ndarray, p: np.ndarray, w: np.ndarray, out: np.ndarray
) -> None:
    """:func:`t_wrench_to_world` on arrays: ``w`` = [f_s; m_s] (6,) → ``out`` (6,) [N; Nm].

    ``R_s`` (3, 3) or row-major (9,) (MuJoCo's ``xmat``), C-contiguous; ``p_s``, ``p`` (3,)
    [m] in world.
    """
    R = t_mat(R_s.reshape(3, 3))
    f, m = t_wrench_to_world(R, t_sub(t_vec(p_s), t_vec(p)), t_vec(w), t_vec(w, 3))
    for i in range(3):
        out[i] = f[i]
        out[3 + i] = m[i]


@njit(cache=True)
def nb_wrench_world_to_sensor(
    R_s: np.ndarray, p_s: np.ndarray, p: np.ndarray, w: np.ndarray, out: np.ndarray
) -> None:
    """:func:`t_wrench_to_sensor` on arrays: ``w`` = [f; m] (6,) (world, about p) → ``out`` (6,).

    ``R_s`` (3, 3) or row-major (9,), C-contiguous; ``p_s``, ``p`` (3,) [m] in world.
    """
    R = t_mat(R_s.reshape(3, 3))
    f, m = t_wrench_to_sensor(R, t_sub(t_vec(p_s), t_vec(p)), t_vec(w), t_vec(w, 3))
    for i in range(3):
        out[i] = f[i]
        out[3 + i] = m[i]


@njit(cache=True)
def nb_matrices_from_euler(e: np.ndarray) -> np.ndarray:
    """:func:`t_rot` per row: ``e`` (n, 3) ZYX angles [rad] → R (n, 3, 3)."""
    n = e.shape[0]
    out = np.empty((n, 3, 3))
    for k in range(n):
        R = t_rot((e[k, 0], e[k, 1], e[k, 2]))
        for i in range(3):
            for j in range(3):
                out[k, i, j] = R[3 * i + j]
    return out


@njit(cache=True)
def nb_euler_from_matrices(R: np.ndarray) -> np.ndarray:
    """:func:`t_euler` per matrix: ``R`` (n, 3, 3) → ZYX angles (n, 3) [rad] (NaN in, NaN out)."""
    n = R.shape[0]
    out = np.empty((n, 3))
    for k in range(n):
        e = t_euler(t_mat(R[k]))
        for i in range(3):
            out[k, i] = e[i]
    return out


@njit(cache=True, inline="always")
def t_rotvec(R: tuple) -> tuple:
    """Rotation vector (axis · angle, angle in [0, π]) of a rotation matrix, log(R)^∨ [rad].

    ``R`` row-major 9-tuple. Angle from the trace (acos, clamped; NaN passes through); below
    1e-6 rad the first order vee(R − Rᵀ)/2; within 1e-6 of π the axis from the largest
    diagonal entry of (R + I)/2 = a aᵀ, signed by the skew part. Returns a 3-tuple.
    """
    c = 0.5 * (R[0] + R[4] + R[8] - 1.0)
    c = c if c > -1.0 else -1.0  # Python's max(-1.0, c) / min(1.0, c), NaN included
    c = c if c < 1.0 else 1.0
    angle = math.acos(c)
    w0 = R[7] - R[5]
    w1 = R[2] - R[6]
    w2 = R[3] - R[1]
    s = math.sin(angle)
    if angle < 1e-6:
        return 0.5 * w0, 0.5 * w1, 0.5 * w2
    if math.pi - angle > 1e-6:
        f = angle / (2.0 * s)
        return f * w0, f * w1, f * w2
    i = 0
    bi = 0.5 * (R[0] + 1.0)
    for j in range(1, 3):
        bj = 0.5 * (R[4 * j] + 1.0)
        if bj > bi:
            i = j
            bi = bj
    den = math.sqrt(1e-300 if 1e-300 > bi else bi)
    a0 = 0.5 * (R[i] + (1.0 if i == 0 else 0.0)) / den
    a1 = 0.5 * (R[3 + i] + (1.0 if i == 1 else 0.0)) / den
    a2 = 0.5 * (R[6 + i] + (1.0 if i == 2 else 0.0)) / den
    if a0 * w0 + a1 * w1 + a2 * w2 < 0.0:
        a0, a1, a2 = -a0, -a1, -a2
    return angle * a0, angle * a1, angle * a2
