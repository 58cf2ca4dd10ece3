"""Robot model on Pinocchio: kinematics and dynamics at the tool centre point (TCP).

Conventions (SPEC §2, docs/architecture.md):

* output y = [p (3,); φ_e (3,)]: TCP position in the world (robot base) frame [m] and ZYX Euler
  angles [rad] with R = Rz(φ) Ry(ϑ) Rx(ψ) (:func:`vfix.geometry.rotations.euler_zyx_from_matrix`);
* geometric Jacobian J_g (48), shape (6, 6): rows [ṗ; ω], ω in world axes — Pinocchio's
  ``LOCAL_WORLD_ALIGNED`` frame Jacobian at the TCP;
* analytic Jacobian J_a = blockdiag(I, T⁻¹(φ_e)) J_g (50);
* J̇_g q̇ = the TCP's classical acceleration at q̈ = 0 ([m/s²; rad/s²], world axes);
* joint-space model D(q) q̈ + n(q, q̇) = τ (14) with n = C(q, q̇) q̇ + g(q) + τ_f(q̇): the paper's n
  includes the joint friction τ_f (:class:`vfix.robot.friction.JointFriction`);
* wrenches [f (3,); m (3,)] in [N; Nm], world axes, moment about the TCP point.

A :class:`Robot` owns one Pinocchio ``Data`` work buffer: an instance is not thread-safe (use one
instance per thread). Every returned array is a fresh copy.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numba import njit

from vfix._validate import as_array, as_nonnegative, as_vector
from vfix.errors import ConfigurationError, InvalidRobotModel
from vfix.geometry.primitives import (
    nb_wrench_sensor_to_world,
    nb_wrench_world_to_sensor,
    t_add,
    t_mat,
    t_mtv,
    t_mv,
    t_sub,
    t_vec,
    t_wrench_to_sensor,
    t_wrench_to_world,
)
from vfix.geometry.rotations import (
    GIMBAL_TOL,
    euler_rate_matrix_zyx_dot,
    euler_rate_matrix_zyx_inv,
    euler_zyx_from_matrix,
)
from vfix.robot.builtin import (
    BUILTIN_Q_HOME,
    BUILTIN_SENSOR_FRAME,
    BUILTIN_TCP_FRAME,
    builtin_description_path,
)
from vfix.robot.friction import DEFAULT_V_SMOOTH, JointFriction

__all__ = ["Robot", "RobotKinematics", "RobotState"]

logger = logging.getLogger(__name__)

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_NQ = 6
_BIG = 1e300  # Pinocchio's stand-in for "no limit" is +-max(double)
_SHAPE = (_NQ,)
_F64 = np.dtype(np.float64)

# Layout of the packed state buffer written by :func:`_state_into` (RobotState fields are views).
OUT_P = 0  # p (3)
OUT_R = 3  # R (9), row-major
OUT_EULER = 12  # euler_zyx (3)
OUT_JDQ = 15  # J̇_g q̇ (6)
OUT_D = 21  # D (36), row-major
OUT_N = 57  # n (6)
OUT_BAD = 63  # 1.0 if q or q̇ is not finite
OUT_J = 64  # J_g (36), row-major
OUT_YDOT = 100  # J_g q̇ (6)
OUT_SIZE = 106

# Layout of ``Robot._params`` (see :meth:`Robot._set_fast_buffers`).
_PAR_VISCOUS = 0  # (6)
_PAR_COULOMB = 6  # (6)
_PAR_INV_VS = 12
_PAR_GIMBAL = 13
_PAR_T_PL = 14  # TCP placement in its parent joint: translation (3)
_PAR_R_PL = 17  # rotation (9), row-major
_PAR_SUPPORT = 26  # (6) 1.0 if the dof moves the TCP (serial chain: all), else 0.0

# Layout of ``Robot._chain`` (compiled forward kinematics, see :meth:`Robot._build_chain`):
# a header, one record per joint (model order), then scratch space for the kernel's results.
CH_N = 0  # number of joints
CH_TCP = 1  # index (0-based) of the TCP's parent joint
CH_HDR = 2
CH_TYPE = 0  # 0 revolute, 1 prismatic (about/along the unit axis u of the joint frame)
CH_PARENT = 1  # index of the parent joint, −1 for the universe
CH_IQ = 2  # index of the joint's coordinate in q (= its column in J)
CH_AXIS = 3  # u (3)
CH_PL_R = 6  # joint placement in its parent: rotation (9, row-major)
CH_PL_T = 15  # translation (3)
CH_STRIDE = 18
CH_REVOLUTE, CH_PRISMATIC = 0.0, 1.0


class RobotState(NamedTuple):
    """Everything one control step needs, from :meth:`Robot.compute` (one Pinocchio pass).

    Attributes:
        p: TCP position in the world frame, (3,) [m].
        R: TCP orientation (TCP axes in world coordinates), (3, 3).
        euler_zyx: ZYX Euler angles [φ, ϑ, ψ] of ``R``, (3,) [rad].
        J: geometric Jacobian J_g (48), (6, 6): rows [ṗ; ω] in the world frame.
        Jdot_qdot: J̇_g q̇ = TCP classical acceleration at q̈ = 0, (6,) [m/s²; rad/s²].
        D: joint-space mass matrix D(q) (14), symmetric (6, 6) [kg m²].
        n: n(q, q̇) = C q̇ + g + τ_f(q̇) (14), (6,) [Nm].
    """

    p: np.ndarray
    R: np.ndarray
    euler_zyx: np.ndarray
    J: np.ndarray
    Jdot_qdot: np.ndarray
    D: np.ndarray
    n: np.ndarray


class RobotKinematics(NamedTuple):
    """The kinematic part of :class:`RobotState`, from :meth:`Robot.compute_kinematics`.

    Attributes:
        p: TCP position in the world frame, (3,) [m].
        R: TCP orientation (TCP axes in world coordinates), (3, 3).
        euler_zyx: ZYX Euler angles [φ, ϑ, ψ] of ``R``, (3,) [rad].
        J: geometric Jacobian J_g (48), (6, 6): rows [ṗ; ω] in the world frame.
    """

    p: np.ndarray
    R: np.ndarray
    euler_zyx: np.ndarray
    J: np.ndarray


@njit(cache=True, inline="always")
def _euler_into(out, gimbal_tol):  # pragma: no cover - compiled by numba
    """ZYX angles of R = out[OUT_R:OUT_R+9] (row-major) into out[OUT_EULER:OUT_EULER+3].

    Same formulas, branch and gimbal-lock rule as
    :func:`vfix.geometry.rotations.euler_zyx_from_matrix` (tested).
    """
    r00, r10, r20 = out[OUT_R], out[OUT_R + 3], out[OUT_R + 6]
    c_theta = math.hypot(r00, r10)
    out[OUT_EULER + 1] = math.atan2(-r20, c_theta)
    if c_theta < gimbal_tol:
        out[OUT_EULER] = math.atan2(-out[OUT_R + 1], out[OUT_R + 4])
        out[OUT_EULER + 2] = 0.0
    else:
        out[OUT_EULER] = math.atan2(r10, r00)
        out[OUT_EULER + 2] = math.atan2(out[OUT_R + 7], out[OUT_R + 8])


@njit(cache=True, inline="always")
def _dynamics_into(Mt, nle, dq, params, out):  # pragma: no cover - compiled by numba
    """D (symmetrized from the lower triangle of ``Mt`` = Mᵀ, i.e. the upper triangle of
    Pinocchio's M) and n = nle + τ_f(q̇) into out[OUT_D:...], out[OUT_N:...]."""
    inv_vs = params[_PAR_INV_VS]
    for i in range(6):
        out[OUT_D + 7 * i] = Mt[i, i]
        for j in range(i + 1, 6):
            v = Mt[j, i]
            out[OUT_D + 6 * i + j] = v
            out[OUT_D + 6 * j + i] = v
        v = dq[i]
        out[OUT_N + i] = (
            nle[i] + params[_PAR_VISCOUS + i] * v + params[_PAR_COULOMB + i] * math.tanh(v * inv_vs)
        )


@njit(cache=True)
def _finish_state(H, Mt, nle, acc, q, dq, params):  # pragma: no cover - compiled by numba
    """Pack one RobotState into a (64,) buffer from Pinocchio outputs given as arrays.

    Layout (the first 64 entries of the ``OUT_*`` layout): p [0:3], R [3:12] (row-major),
    euler_zyx [12:15], Jdot_qdot [15:21], D [21:57] (row-major, symmetrized from the upper
    triangle of Pinocchio's M, i.e. the lower triangle of ``Mt`` = Mᵀ), n [57:63] = nle +
    τ_f(q̇), and [63] = 1.0 if q or q̇ is not finite. ``H`` (4, 4) is the TCP placement, ``acc``
    (6,) the classical TCP acceleration; ``params`` as in :meth:`Robot._set_fast_buffers`
    (only the friction entries and the gimbal tolerance are read).
    """
    out = np.empty(OUT_J)
    for i in range(3):
        out[OUT_P + i] = H[i, 3]
        for j in range(3):
            out[OUT_R + 3 * i + j] = H[i, j]
    _euler_into(out, params[_PAR_GIMBAL])
    bad = 0.0
    for i in range(6):
        out[OUT_JDQ + i] = acc[i]
        if not (math.isfinite(q[i]) and math.isfinite(dq[i])):
            bad = 1.0
    _dynamics_into(Mt, nle, dq, params, out)
    out[OUT_BAD] = bad
    return out


@njit(cache=True)
def _kinematics_into(Ri, ti, Jw, q, dq, params, out):  # pragma: no cover - compiled by numba
    """p, R, euler_zyx, J_g, J_g q̇ and the finiteness flag into ``out`` (OUT_SIZE,).

    Reads persistent views of Pinocchio's ``Data``: ``Ri``, ``ti`` the placement of the TCP's
    parent joint (``data.oMi[j]``), ``Jw`` the joint Jacobians ``data.J`` (WORLD frame: spatial
    velocity at the world origin). Same formulas as Pinocchio's ``getFrameJacobian``
    (LOCAL_WORLD_ALIGNED) with ``oMf = oMi · placement``: J_lin = J_w,lin − p × J_w,ang on the
    TCP's support, 0 elsewhere. ``params`` as in :meth:`Robot._set_fast_buffers`. Returns True
    if q or q̇ is not finite.
    """
    # oMf = oMi * placement
    for i in range(3):
        out[OUT_P + i] = (
            Ri[i, 0] * params[_PAR_T_PL]
            + Ri[i, 1] * params[_PAR_T_PL + 1]
            + Ri[i, 2] * params[_PAR_T_PL + 2]
        ) + ti[i]
        for j in range(3):
            out[OUT_R + 3 * i + j] = (
                Ri[i, 0] * params[_PAR_R_PL + j]
                + Ri[i, 1] * params[_PAR_R_PL + 3 + j]
                + Ri[i, 2] * params[_PAR_R_PL + 6 + j]
            )
    _euler_into(out, params[_PAR_GIMBAL])
    # frame Jacobian (LOCAL_WORLD_ALIGNED) and ẏ = J q̇
    p0, p1, p2 = out[OUT_P], out[OUT_P + 1], out[OUT_P + 2]
    nv = Jw.shape[1]
    for i in range(6):
        out[OUT_YDOT + i] = 0.0
    for j in range(nv):
        if params[_PAR_SUPPORT + j] > 0.5:
            w0, w1, w2 = Jw[3, j], Jw[4, j], Jw[5, j]
            col = (
                Jw[0, j] - (p1 * w2 - p2 * w1),
                Jw[1, j] - (p2 * w0 - p0 * w2),
                Jw[2, j] - (p0 * w1 - p1 * w0),
                w0,
                w1,
                w2,
            )
        else:
            col = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        for i in range(6):
            out[OUT_J + 6 * i + j] = col[i]
            out[OUT_YDOT + i] += col[i] * dq[j]
    bad = 0.0
    for i in range(6):
        if not (math.isfinite(q[i]) and math.isfinite(dq[i])):
            bad = 1.0
    out[OUT_BAD] = bad
    return bad != 0.0


@njit(cache=True)
def _chain_fk(chain, q):  # pragma: no cover - compiled by numba
    """Joint placements and joint Jacobians (WORLD frame) of a chain of 1-DOF joints.

    The same quantities as Pinocchio's ``computeJointJacobians`` (``data.oMi``, ``data.J``):
    oMi = oMλ(i) · placement_i · exp(q_i S_i); revolute: J_i = [t_i × a_i; a_i], prismatic:
    J_i = [a_i; 0] with the world axis a_i = R_i u_i. Writes them into the scratch part of
    ``chain`` and returns views ``(R (n, 3, 3), t (n, 3), J (6, n))``.

    Why hand-written: the kinematic laws need only these (no D, n), and through the bindings a
    Pinocchio pass plus reading its results costs more than the arithmetic itself (~3 µs vs
    <1 µs for six joints). The model stays Pinocchio's: the table is read from the Pinocchio
    model and checked against ``computeJointJacobians`` when it is built; any other joint
    type keeps the kinematic pass on Pinocchio.
    """
    n = int(chain[CH_N])
    o_R = CH_HDR + CH_STRIDE * n
    o_t = o_R + 9 * n
    o_J = o_t + 3 * n
    oR = chain[o_R : o_R + 9 * n].reshape((n, 3, 3))
    ot = chain[o_t : o_t + 3 * n].reshape((n, 3))
    Jw = chain[o_J : o_J + 6 * n].reshape((6, n))
    for j in range(n):
        o = CH_HDR + CH_STRIDE * j
        u0, u1, u2 = chain[o + CH_AXIS], chain[o + CH_AXIS + 1], chain[o + CH_AXIS + 2]
        x = q[int(chain[o + CH_IQ])]
        P = chain[o + CH_PL_R : o + CH_PL_R + 9]
        pt0, pt1, pt2 = chain[o + CH_PL_T], chain[o + CH_PL_T + 1], chain[o + CH_PL_T + 2]
        revolute = chain[o + CH_TYPE] == CH_REVOLUTE
        # local placement liMi = placement · joint transform
        if revolute:
            c, sn = math.cos(x), math.sin(x)
            k = 1.0 - c
            d0 = 1.0 if u0 * u0 == 1.0 else c + k * u0 * u0
            d1 = 1.0 if u1 * u1 == 1.0 else c + k * u1 * u1
            d2 = 1.0 if u2 * u2 == 1.0 else c + k * u2 * u2
            Rj = (
                d0,
                k * u0 * u1 - sn * u2,
                k * u0 * u2 + sn * u1,
                k * u0 * u1 + sn * u2,
                d1,
                k * u1 * u2 - sn * u0,
                k * u0 * u2 - sn * u1,
                k * u1 * u2 + sn * u0,
                d2,
            )
            lR = (
                P[0] * Rj[0] + P[1] * Rj[3] + P[2] * Rj[6],
                P[0] * Rj[1] + P[1] * Rj[4] + P[2] * Rj[7],
                P[0] * Rj[2] + P[1] * Rj[5] + P[2] * Rj[8],
                P[3] * Rj[0] + P[4] * Rj[3] + P[5] * Rj[6],
                P[3] * Rj[1] + P[4] * Rj[4] + P[5] * Rj[7],
                P[3] * Rj[2] + P[4] * Rj[5] + P[5] * Rj[8],
                P[6] * Rj[0] + P[7] * Rj[3] + P[8] * Rj[6],
                P[6] * Rj[1] + P[7] * Rj[4] + P[8] * Rj[7],
                P[6] * Rj[2] + P[7] * Rj[5] + P[8] * Rj[8],
            )
            lt = (pt0, pt1, pt2)
        else:
            lR = (P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8])
            lt = (
                pt0 + (P[0] * u0 + P[1] * u1 + P[2] * u2) * x,
                pt1 + (P[3] * u0 + P[4] * u1 + P[5] * u2) * x,
                pt2 + (P[6] * u0 + P[7] * u1 + P[8] * u2) * x,
            )
        par = int(chain[o + CH_PARENT])
        if par < 0:
            for a in range(3):
                ot[j, a] = lt[a]
                for b in range(3):
                    oR[j, a, b] = lR[3 * a + b]
        else:
            for a in range(3):
                ot[j, a] = (
                    ot[par, a]
                    + oR[par, a, 0] * lt[0]
                    + oR[par, a, 1] * lt[1]
                    + oR[par, a, 2] * lt[2]
                )
                for b in range(3):
                    oR[j, a, b] = (
                        oR[par, a, 0] * lR[b]
                        + oR[par, a, 1] * lR[3 + b]
                        + oR[par, a, 2] * lR[6 + b]
                    )
        # world axis and the joint's Jacobian column (spatial velocity at the world origin)
        a0 = oR[j, 0, 0] * u0 + oR[j, 0, 1] * u1 + oR[j, 0, 2] * u2
        a1 = oR[j, 1, 0] * u0 + oR[j, 1, 1] * u1 + oR[j, 1, 2] * u2
        a2 = oR[j, 2, 0] * u0 + oR[j, 2, 1] * u1 + oR[j, 2, 2] * u2
        col = int(chain[o + CH_IQ])
        if revolute:
            t0, t1, t2 = ot[j, 0], ot[j, 1], ot[j, 2]
            Jw[0, col] = t1 * a2 - t2 * a1
            Jw[1, col] = t2 * a0 - t0 * a2
            Jw[2, col] = t0 * a1 - t1 * a0
            Jw[3, col] = a0
            Jw[4, col] = a1
            Jw[5, col] = a2
        else:
            Jw[0, col] = a0
            Jw[1, col] = a1
            Jw[2, col] = a2
            Jw[3, col] = 0.0
            Jw[4, col] = 0.0
            Jw[5, col] = 0.0
    return oR, ot, Jw


@njit(cache=True)
def _chain_kinematics_into(chain, q, dq, params, out):  # pragma: no cover - compiled by numba
    """:func:`_kinematics_into` on :func:`_chain_fk` instead of ``computeJointJacobians``:
    p, R, euler_zyx, J_g, J_g q̇ and the finiteness flag into ``out``, no Pinocchio call.
    Returns True if q or q̇ is not finite."""
    oR, ot, Jw = _chain_fk(chain, q)
    j = int(chain[CH_TCP])
    return _kinematics_into(oR[j], ot[j], Jw, q, dq, params, out)


@njit(cache=True)
def _state_into(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, params, out):  # pragma: no cover
    """All of :class:`RobotState` into ``out`` (OUT_SIZE,) after ``computeAllTerms``.

    :func:`_kinematics_into`, then from ``v6``, ``a6`` = ``data.v[j]``, ``data.a[j]`` (parent
    joint frame; ``a`` at q̈ = 0) the classical TCP acceleration as Pinocchio's
    ``getFrameClassicalAcceleration`` (LOCAL_WORLD_ALIGNED):
    J̇q̇ = [R_i (a + α × t_pl) + ω × v_tcp; R_i α]; D symmetrized from the upper triangle of M
    (the lower triangle of ``Mt`` = Mᵀ); n = nle + τ_f(q̇). Returns True if q or q̇ is not
    finite.
    """
    bad = _kinematics_into(Ri, ti, Jw, q, dq, params, out)
    # classical acceleration of the TCP at q̈ = 0 (LOCAL_WORLD_ALIGNED)
    t0, t1, t2 = params[_PAR_T_PL], params[_PAR_T_PL + 1], params[_PAR_T_PL + 2]
    vl0 = v6[0] + (v6[4] * t2 - v6[5] * t1)
    vl1 = v6[1] + (v6[5] * t0 - v6[3] * t2)
    vl2 = v6[2] + (v6[3] * t1 - v6[4] * t0)
    al0 = a6[0] + (a6[4] * t2 - a6[5] * t1)
    al1 = a6[1] + (a6[5] * t0 - a6[3] * t2)
    al2 = a6[2] + (a6[3] * t1 - a6[4] * t0)
    vlin = (
        Ri[0, 0] * vl0 + Ri[0, 1] * vl1 + Ri[0, 2] * vl2,
        Ri[1, 0] * vl0 + Ri[1, 1] * vl1 + Ri[1, 2] * vl2,
        Ri[2, 0] * vl0 + Ri[2, 1] * vl1 + Ri[2, 2] * vl2,
    )
    vang = (
        Ri[0, 0] * v6[3] + Ri[0, 1] * v6[4] + Ri[0, 2] * v6[5],
        Ri[1, 0] * v6[3] + Ri[1, 1] * v6[4] + Ri[1, 2] * v6[5],
        Ri[2, 0] * v6[3] + Ri[2, 1] * v6[4] + Ri[2, 2] * v6[5],
    )
    for i in range(3):
        out[OUT_JDQ + i] = Ri[i, 0] * al0 + Ri[i, 1] * al1 + Ri[i, 2] * al2
        out[OUT_JDQ + 3 + i] = Ri[i, 0] * a6[3] + Ri[i, 1] * a6[4] + Ri[i, 2] * a6[5]
    out[OUT_JDQ] += vang[1] * vlin[2] - vang[2] * vlin[1]
    out[OUT_JDQ + 1] += vang[2] * vlin[0] - vang[0] * vlin[2]
    out[OUT_JDQ + 2] += vang[0] * vlin[1] - vang[1] * vlin[0]
    _dynamics_into(Mt, nle, dq, params, out)
    return bad


@njit(cache=True)
def _symmetric_from_upper(Mt):  # pragma: no cover - compiled by numba
    """D (n, n) from the upper triangle of M, given ``Mt`` = Mᵀ (C-contiguous view)."""
    nv = Mt.shape[0]
    D = np.empty((nv, nv))
    for i in range(nv):
        D[i, i] = Mt[i, i]
        for j in range(i + 1, nv):
            D[i, j] = Mt[j, i]
            D[j, i] = Mt[j, i]
    return D


@njit(cache=True)
def _add_friction(tau, dq, params, sign):  # pragma: no cover - compiled by numba
    """tau += sign · τ_f(q̇) in place; ``params`` as in :meth:`Robot._set_fast_buffers`."""
    inv_vs = params[12]
    for i in range(6):
        v = dq[i]
        tau[i] += sign * (params[i] * v + params[6 + i] * math.tanh(v * inv_vs))
    return tau


@njit(cache=True)
def _wrench_transform(Hs, Ht, w, to_tcp):  # pragma: no cover - compiled by numba
    """Sensor wrench (sensor axes, about the sensor origin) <-> world wrench about the TCP.

    to_tcp: f = R_s f_s, m = R_s m_s + (p_s − p_t) × f. Otherwise the inverse. ``Hs``, ``Ht``:
    the frames' homogeneous placements (from the frame placements; the methods use
    :func:`_wrench_fk`, which reads the joint placements directly).
    """
    out = np.empty(6)
    R_s = np.ascontiguousarray(Hs[:3, :3])
    if to_tcp:
        nb_wrench_sensor_to_world(R_s, Hs[:3, 3], Ht[:3, 3], w, out)
    else:
        nb_wrench_world_to_sensor(R_s, Hs[:3, 3], Ht[:3, 3], w, out)
    return out


@njit(cache=True)
def _wrench_fk(Rs_i, ts_i, Rt_i, tt_i, pl, w, to_tcp):  # pragma: no cover - compiled by numba
    """:func:`_wrench_transform` from the placements of the frames' parent joints.

    ``Rs_i``, ``ts_i`` (``Rt_i``, ``tt_i``): ``data.oMi`` of the sensor's (TCP's) parent joint
    after ``forwardKinematics``; ``pl`` (24,): the sensor frame's placement in its joint
    (rotation row-major (9), translation (3)), then the TCP frame's. Same formulas as
    ``updateFramePlacement`` (oMf = oMi · placement); the wrench transform is
    :func:`vfix.geometry.primitives.t_wrench_to_world` with R_s = Rs_i R_pl applied as two
    rotations.
    """
    Rs = t_mat(Rs_i)
    R_pl = (pl[0], pl[1], pl[2], pl[3], pl[4], pl[5], pl[6], pl[7], pl[8])
    # p_s − p_t = (Rs_i t_pl,s + ts_i) − (Rt_i t_pl,t + tt_i)
    r = t_sub(
        t_add(t_mv(Rs, (pl[9], pl[10], pl[11])), t_vec(ts_i)),
        t_add(t_mv(t_mat(Rt_i), (pl[21], pl[22], pl[23])), t_vec(tt_i)),
    )
    if to_tcp:
        f, m = t_wrench_to_world(Rs, r, t_mv(R_pl, t_vec(w)), t_mv(R_pl, t_vec(w, 3)))
    else:
        f, m = t_wrench_to_sensor(Rs, r, t_vec(w), t_vec(w, 3))
        f, m = t_mtv(R_pl, f), t_mtv(R_pl, m)
    out = np.empty(6)
    for i in range(3):
        out[i] = f[i]
        out[3 + i] = m[i]
    return out


def _limit_vector(values: np.ndarray) -> np.ndarray:
    """Pinocchio limits with +-max(double) ("no limit") mapped to +-inf; read-only copy."""
    out = np.array(values, dtype=np.float64)
    out[out >= _BIG] = np.inf
    out[out <= -_BIG] = -np.inf
    out.setflags(write=False)
    return out


def _readonly(values: Any) -> np.ndarray:
    out = np.array(values, dtype=np.float64)
    out.setflags(write=False)
    return out


class Robot:
    """A 6-DOF serial arm on Pinocchio, seen at its tool centre point.

    Build it with :meth:`builtin`, :meth:`from_urdf` or :meth:`from_mjcf`; the constructor takes a
    ready ``pinocchio.Model`` (it is copied, never modified).

    Args:
        model: Pinocchio model with six 1-DOF joints (nq = nv = 6).
        description_path: file the model came from (kept for MuJoCo and for messages).
        tcp_frame: name of the TCP frame in the model.
        sensor_frame: name of the force/torque-sensor frame, or None (no wrench transforms).
        friction: joint friction model; default: from the model's ``damping`` (viscous) and
            ``friction`` (Coulomb) read from the file, smoothed with ``friction_smoothing``.
        friction_smoothing: smoothing velocity v_s of the Coulomb term [rad/s].
        q_home: ready posture (6,) [rad] that inverse kinematics prefers; default: zeros moved
            inside the joint limits.

    Attributes:
        description_path: the description file (URDF or MJCF).
        tcp_frame, sensor_frame: frame names.
        nq: number of joints (6).
        joint_names: the six joint names, base to tool.
        q_min, q_max: position limits (6,) [rad] (±inf where the file gives none).
        dq_max: velocity limits (6,) [rad/s]; tau_max: effort limits (6,) [Nm].
        friction: :class:`JointFriction`.
        q_home: preferred posture (6,) [rad].
        payload_mass: extra mass added by :meth:`with_payload` [kg] (0 for a plain model).

    Raises:
        InvalidRobotModel: not 6 DOF, a joint with nq != 1, missing frame, bad limits, or a mass
            matrix that is not positive definite.
    """

    description: Any = None
    """:class:`vfix.robot.description.Description` of a robot loaded from a file (the plant
    rebuilds the same arm from it), None for a robot built from a ``pinocchio.Model``."""

    def __init__(
        self,
        model: pin.Model,
        *,
        description_path: str | Path,
        tcp_frame: str,
        sensor_frame: str | None = None,
        friction: JointFriction | None = None,
        friction_smoothing: float = DEFAULT_V_SMOOTH,
        q_home: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        self.description_path = Path(description_path)
        where = str(self.description_path)
        if not isinstance(model, pin.Model):
            raise InvalidRobotModel(
                f"{where}: model must be a pinocchio.Model, got {type(model).__name__}",
                name="model",
                value=model,
            )
        self._model = pin.Model(model)  # own copy: never touch the caller's object
        m = self._model
        joints = [f"{m.names[i]} ({m.joints[i].shortname()})" for i in range(1, m.njoints)]
        if m.nq != _NQ or m.nv != _NQ:
            raise InvalidRobotModel(
                f"{where}: the robot must have exactly 6 degrees of freedom (nq = nv = 6), got "
                f"nq = {m.nq}, nv = {m.nv}; joints: {joints}",
                name="model",
                value=(m.nq, m.nv),
            )
        for i in range(1, m.njoints):
            if m.joints[i].nq != 1 or m.joints[i].nv != 1:
                raise InvalidRobotModel(
                    f"{where}: every joint must have one coordinate (revolute or prismatic); "
                    f"joint {m.names[i]!r} is {m.joints[i].shortname()} with nq = "
                    f"{m.joints[i].nq}; joints: {joints}",
                    name="model",
                    value=m.names[i],
                )
        self.nq = _NQ
        self.joint_names: tuple[str, ...] = tuple(m.names[i] for i in range(1, m.njoints))
        self.tcp_frame = str(tcp_frame)
        self.sensor_frame = None if sensor_frame is None else str(sensor_frame)
        self._frame_ids: dict[str, int] = {}
        self._tcp_id = self._resolve_frame(self.tcp_frame, "tcp_frame", InvalidRobotModel)
        self._sensor_id = (
            None
            if self.sensor_frame is None
            else self._resolve_frame(self.sensor_frame, "sensor_frame", InvalidRobotModel)
        )

        self.q_min = _limit_vector(m.lowerPositionLimit)
        self.q_max = _limit_vector(m.upperPositionLimit)
        if np.any(self.q_min >= self.q_max):
            raise InvalidRobotModel(
                f"{where}: joint position limits must satisfy lower < upper, got lower = "
                f"{self.q_min.tolist()}, upper = {self.q_max.tolist()}",
                name="limits",
                value=(self.q_min, self.q_max),
            )
        self.dq_max = _limit_vector(m.velocityLimit)
        self.tau_max = _limit_vector(m.effortLimit)
        if friction is None:
            friction = JointFriction(
                np.array(m.damping), np.array(m.friction), v_smooth=friction_smoothing
            )
        elif not isinstance(friction, JointFriction) or friction.n != _NQ:
            raise ConfigurationError(
                f"friction must be a JointFriction for 6 joints, got {friction!r}",
                name="friction",
                value=friction,
            )
        self.friction = friction

        if q_home is None:
            home = np.clip(np.zeros(_NQ), self.q_min, self.q_max)
        else:
            home = as_vector(q_home, "q_home", _NQ)
            if np.any(home < self.q_min) or np.any(home > self.q_max):
                raise ConfigurationError(
                    f"q_home must lie inside the joint limits [{self.q_min.tolist()}, "
                    f"{self.q_max.tolist()}], got {home.tolist()}",
                    name="q_home",
                    value=home,
                )
        self.q_home = _readonly(home)
        self.payload_mass = 0.0

        self._data = m.createData()
        self._zeros = np.zeros(_NQ)
        self._set_fast_buffers()
        D = self.mass_matrix(self.q_home)
        try:
            np.linalg.cholesky(D)
        except np.linalg.LinAlgError:
            raise InvalidRobotModel(
                f"{where}: the joint-space mass matrix is not positive definite at q_home = "
                f"{self.q_home.tolist()} (links without mass/inertia?): D = {D.tolist()}",
                name="inertia",
                value=D,
            ) from None
        logger.debug("loaded %s: joints %s, tcp %r", where, self.joint_names, self.tcp_frame)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def builtin(cls, **kwargs: Any) -> Robot:
        """The built-in six-axis arm ``vfix6`` (docs/robot.md), TCP ``tcp``, sensor ``ft_sensor``.

        Keyword arguments go to the constructor (``friction_smoothing``, ``friction``, ``q_home``).
        """
        kwargs.setdefault("q_home", BUILTIN_Q_HOME)
        return cls.from_urdf(
            builtin_description_path(),
            tcp_frame=BUILTIN_TCP_FRAME,
            sensor_frame=BUILTIN_SENSOR_FRAME,
            **kwargs,
        )

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        tcp_frame: str | None = "tcp",
        sensor_frame: str | None = None,
        *,
        package_dirs: Sequence[str | Path] | None = None,
        locked_joints: Sequence[str] | Mapping[str, float] | None = None,
        **kwargs: Any,
    ) -> Robot:
        """Load a fixed-base 6-DOF arm from a URDF file (``pin.buildModelFromUrdf``).

        Args:
            path: the URDF file. Limits come from ``<limit>``, friction from ``<dynamics>``.
            tcp_frame: link or fixed-joint name of the TCP; None: the only link at the end of
                a chain (:func:`vfix.robot.description.tcp_candidates`).
            sensor_frame: link or fixed-joint name of the force/torque sensor, or None.
            package_dirs: directories searched first for ``package://`` mesh paths (the
                plant's meshes; :mod:`vfix.robot.description`).
            locked_joints: joints fixed at a position (names: at 0 clipped into the limits;
                or a mapping name → position [rad or m]); joints that do not move the TCP
                (gripper fingers) are locked in any case.
            **kwargs: further constructor arguments (``friction_smoothing``, ``q_home``, ...).

        Raises:
            InvalidRobotModel: file missing or unparsable, not 6 DOF, frame or joint missing.
        """
        return cls._from_description(
            path, "urdf", tcp_frame, sensor_frame, package_dirs, locked_joints, kwargs
        )

    @classmethod
    def from_mjcf(
        cls,
        path: str | Path,
        tcp_frame: str | None,
        sensor_frame: str | None = None,
        *,
        package_dirs: Sequence[str | Path] | None = None,
        locked_joints: Sequence[str] | Mapping[str, float] | None = None,
        **kwargs: Any,
    ) -> Robot:
        """Load a fixed-base 6-DOF arm from a MuJoCo MJCF file (``pin.buildModelFromMJCF``).

        Args:
            path: the MJCF file. Friction from joint ``damping`` / ``frictionloss``; limits from
                ``range`` (velocity limits are +inf: MJCF has none).
            tcp_frame: body name of the TCP (None: the only body at the end of a chain).
            sensor_frame: body name of the force/torque sensor, or None.
            package_dirs, locked_joints: as in :meth:`from_urdf`.
            **kwargs: further constructor arguments.

        Raises:
            InvalidRobotModel: file missing or unparsable, not 6 DOF (e.g. a free joint), frame
                missing.
        """
        return cls._from_description(
            path, "mjcf", tcp_frame, sensor_frame, package_dirs, locked_joints, kwargs
        )

    @classmethod
    def _from_description(
        cls,
        path: str | Path,
        kind: Any,
        tcp_frame: str | None,
        sensor_frame: str | None,
        package_dirs: Any,
        locked_joints: Any,
        kwargs: dict[str, Any],
    ) -> Robot:
        """:func:`vfix.robot.description.load_model`, then the constructor."""
        from vfix.robot.description import load_model

        loaded = load_model(
            path,
            kind,
            tcp_frame=tcp_frame,
            sensor_frame=sensor_frame,
            package_dirs=package_dirs,
            locked_joints=locked_joints,
        )
        robot = cls(
            loaded.model,
            description_path=Path(path),
            tcp_frame=loaded.tcp_frame,
            sensor_frame=sensor_frame,
            **kwargs,
        )
        robot.description = loaded.description
        return robot

    # ------------------------------------------------------------------ helpers
    @property
    def model(self) -> pin.Model:
        """The (private copy of the) Pinocchio model. Read it; do not modify it."""
        return self._model

    @property
    def frame_names(self) -> tuple[str, ...]:
        """All frame names of the model."""
        return tuple(f.name for f in self._model.frames)

    def _resolve_frame(
        self, name: str, what: str = "frame", error: type[ConfigurationError] = ConfigurationError
    ) -> int:
        fid = self._frame_ids.get(name)
        if fid is not None:
            return fid
        if not isinstance(name, str) or not self._model.existFrame(name):
            raise error(
                f"{self.description_path}: {what} {name!r} is not a frame of the model; "
                f"frames: {list(self.frame_names)}",
                name=what,
                value=name,
            )
        fid = self._model.getFrameId(name)
        self._frame_ids[name] = fid
        return fid

    def _frame_id(self, frame: str | None) -> int:
        return self._tcp_id if frame is None else self._resolve_frame(frame)

    def _set_fast_buffers(self) -> None:
        m, d = self._model, self._data
        pin.computeAllTerms(m, d, self._zeros, self._zeros)
        # Persistent numpy views of Data buffers that the algorithms overwrite in place (the
        # vectors of Data are sized once by createData, so the views stay valid).
        self._Mt_view = d.M.T  # C-contiguous view (Eigen is column-major)
        self._nle_view = d.nle
        if not (self._Mt_view.flags.c_contiguous and self._nle_view.flags.c_contiguous):
            raise RuntimeError("unexpected memory layout of pinocchio Data.M / Data.nle")
        frame = m.frames[self._tcp_id]
        joint = frame.parentJoint
        support = np.zeros(_NQ)
        for i in m.supports[joint]:
            if i > 0:
                jm = m.joints[i]
                support[jm.idx_v : jm.idx_v + jm.nv] = 1.0
        self._params = np.concatenate(
            (
                self.friction.viscous,
                self.friction.coulomb,
                [1.0 / self.friction.v_smooth, GIMBAL_TOL],
                np.asarray(frame.placement.translation, dtype=np.float64),
                np.asarray(frame.placement.rotation, dtype=np.float64).ravel(),  # row-major
                support,
            )
        )
        # views for _state_into: oMi of the TCP's parent joint, joint Jacobians, v and a
        self._views = (
            d.oMi[joint].rotation,
            d.oMi[joint].translation,
            d.J,
            self._Mt_view,
            self._nle_view,
            d.v[joint].vector,
            d.a[joint].vector,
        )
        self._fast = (m, d, *self._views, self._params)  # everything _pass_into needs
        self._chain = self._build_chain()
        # sensor wrench transforms: oMi views of both frames' parent joints and placements
        self._wrench_fast: tuple[Any, ...] | None = None
        self._sensor_tcp: tuple[np.ndarray, np.ndarray] | None = None
        if self._sensor_id is not None:
            sframe = m.frames[self._sensor_id]
            sjoint = sframe.parentJoint
            pl = np.concatenate(
                (
                    np.asarray(sframe.placement.rotation, dtype=np.float64).ravel(),
                    np.asarray(sframe.placement.translation, dtype=np.float64),
                    np.asarray(frame.placement.rotation, dtype=np.float64).ravel(),
                    np.asarray(frame.placement.translation, dtype=np.float64),
                )
            )
            self._wrench_fast = (
                m,
                d,
                d.oMi[sjoint].rotation,
                d.oMi[sjoint].translation,
                d.oMi[joint].rotation,
                d.oMi[joint].translation,
                pl,
            )
            if sjoint == joint:
                H_ts = frame.placement.inverse() * sframe.placement
                self._sensor_tcp = (
                    _readonly(H_ts.rotation),
                    _readonly(H_ts.translation),
                )

    def _build_chain(self) -> np.ndarray | None:
        """The joint table of :func:`_chain_fk` (``CH_*`` layout), or None if a joint is not
        a plain revolute or prismatic joint (then the kinematic pass stays on Pinocchio).

        Each joint's motion subspace S = [v; ω] (Pinocchio's, at q = 0) gives its type and
        unit axis u; its transform is checked against exp(q u) at a few q, and the table's
        placements and Jacobians against ``computeJointJacobians`` at random postures.
        """
        m = self._model
        n = m.njoints - 1
        chain = np.zeros(CH_HDR + CH_STRIDE * n + (9 + 3 + 6) * n)
        chain[CH_N] = n
        chain[CH_TCP] = m.frames[self._tcp_id].parentJoint - 1
        qz = np.zeros(m.nq)
        for i in range(1, m.njoints):
            jm = m.joints[i]
            jd = jm.createData()
            jm.calc(jd, qz)
            S = np.asarray(jd.S, dtype=np.float64).reshape(6)
            lin, ang = S[:3], S[3:]
            if np.all(lin == 0.0) and abs(np.linalg.norm(ang) - 1.0) < 1e-12:
                kind, u = CH_REVOLUTE, ang
            elif np.all(ang == 0.0) and abs(np.linalg.norm(lin) - 1.0) < 1e-12:
                kind, u = CH_PRISMATIC, lin
            else:
                return None
            for x in (0.3, -1.2, 2.5):
                qx = qz.copy()
                qx[jm.idx_q] = x
                jm.calc(jd, qx)
                M = pin.exp6(pin.Motion(np.concatenate((lin, ang)) * x))
                if not np.allclose(jd.M.homogeneous, M.homogeneous, rtol=0.0, atol=1e-12):
                    return None
            o = CH_HDR + CH_STRIDE * (i - 1)
            pl = m.jointPlacements[i]
            chain[o + CH_TYPE] = kind
            chain[o + CH_PARENT] = m.parents[i] - 1
            chain[o + CH_IQ] = jm.idx_v
            chain[o + CH_AXIS : o + CH_AXIS + 3] = u
            chain[o + CH_PL_R : o + CH_PL_R + 9] = np.asarray(pl.rotation).ravel()
            chain[o + CH_PL_T : o + CH_PL_T + 3] = np.asarray(pl.translation)
        d = m.createData()
        rng = np.random.default_rng(0)
        for _ in range(3):
            q = rng.uniform(-2.0, 2.0, m.nq)
            pin.computeJointJacobians(m, d, q)
            oR, ot, Jw = _chain_fk(chain, q)
            for i in range(1, m.njoints):
                if not (
                    np.allclose(oR[i - 1], d.oMi[i].rotation, rtol=0.0, atol=1e-12)
                    and np.allclose(ot[i - 1], d.oMi[i].translation, rtol=0.0, atol=1e-12)
                ):
                    return None
            if not np.allclose(Jw, d.J, rtol=0.0, atol=1e-12):
                return None
        return chain

    def _q(self, q: Any, name: str = "q") -> np.ndarray:
        """Fast check of a (6,) float64 vector; falls back to the full validator."""
        if q.__class__ is np.ndarray and q.shape == _SHAPE and q.dtype is _F64:
            if math.isfinite(q @ q):
                return q
        return as_vector(q, name, _NQ)

    def limit_margin(self, q: Any) -> np.ndarray:
        """Distance of each joint to its nearer position limit, (6,) [rad] (< 0: outside)."""
        q = self._q(q)
        return np.minimum(q - self.q_min, self.q_max - q)

    # ------------------------------------------------------------------ kinematics
    def fk(self, q: Any, frame: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics of the TCP (or of ``frame``).

        Args:
            q: joint positions (6,) [rad].
            frame: frame name; default the TCP.

        Returns:
            ``(p, R)``: position (3,) [m] in the world frame and rotation (3, 3) (frame axes in
            world coordinates).
        """
        q = self._q(q)
        fid = self._frame_id(frame)
        pin.forwardKinematics(self._model, self._data, q)
        H = pin.updateFramePlacement(self._model, self._data, fid).homogeneous
        return np.ascontiguousarray(H[:3, 3]), np.ascontiguousarray(H[:3, :3])

    def output(self, q: Any) -> np.ndarray:
        """Output y = [p; φ_e] (6,): TCP position [m] and ZYX Euler angles [rad] (SPEC §2)."""
        p, R = self.fk(q)
        return np.concatenate((p, euler_zyx_from_matrix(R)))

    def jacobian(self, q: Any, frame: str | None = None) -> np.ndarray:
        """Geometric Jacobian J_g (48) at the TCP (or ``frame``), (6, 6): rows [ṗ; ω], world."""
        q = self._q(q)
        return pin.computeFrameJacobian(self._model, self._data, q, self._frame_id(frame), _LWA)

    def jacobian_analytic(self, q: Any) -> np.ndarray:
        """Analytic Jacobian J_a = blockdiag(I, T⁻¹(φ_e)) J_g (50), (6, 6): ẏ = J_a q̇.

        Raises:
            SingularityError: at the ZYX representation singularity |cos ϑ| ≈ 0.
        """
        q = self._q(q)
        m, d = self._model, self._data
        pin.computeJointJacobians(m, d, q)
        H = pin.updateFramePlacement(m, d, self._tcp_id).homogeneous
        J = pin.getFrameJacobian(m, d, self._tcp_id, _LWA)
        Tinv = euler_rate_matrix_zyx_inv(euler_zyx_from_matrix(H[:3, :3]))
        J[3:] = Tinv @ J[3:]
        return J

    def jdot_qdot(self, q: Any, dq: Any, frame: str | None = None) -> np.ndarray:
        """J̇_g q̇ (6,): classical acceleration of the TCP at q̈ = 0 [m/s²; rad/s²], world axes.

        Args:
            q: joint positions (6,) [rad].
            dq: joint velocities (6,) [rad/s].
            frame: frame name; default the TCP.
        """
        q = self._q(q)
        dq = self._q(dq, "dq")
        fid = self._frame_id(frame)
        pin.forwardKinematics(self._model, self._data, q, dq, self._zeros)
        pin.updateFramePlacement(self._model, self._data, fid)
        acc = pin.getFrameClassicalAcceleration(self._model, self._data, fid, _LWA)
        return np.array(acc.vector)

    def analytic_terms(self, q: Any, dq: Any) -> tuple[np.ndarray, np.ndarray]:
        """J_a (50) and J̇_a q̇ for the Euler-angle output y = [p; φ_e].

        With ω = J_g,rot q̇, φ̇_e = T⁻¹ ω and ω̇ = T φ̈_e + Ṫ φ̇_e:
        J̇_a q̇ = [J̇_g q̇ (linear); T⁻¹ (J̇_g q̇ (angular) − Ṫ(φ_e, φ̇_e) φ̇_e)].

        Returns:
            ``(J_a (6, 6), Jdot_a_qdot (6,))``.

        Raises:
            SingularityError: at |cos ϑ| ≈ 0.
        """
        q = self._q(q)
        dq = self._q(dq, "dq")
        m, d = self._model, self._data
        pin.forwardKinematics(m, d, q, dq, self._zeros)
        H = pin.updateFramePlacement(m, d, self._tcp_id).homogeneous
        acc = pin.getFrameClassicalAcceleration(m, d, self._tcp_id, _LWA)
        jdq = np.array(acc.vector)
        pin.computeJointJacobians(m, d, q)
        J = pin.getFrameJacobian(m, d, self._tcp_id, _LWA)
        eul = euler_zyx_from_matrix(H[:3, :3])
        Tinv = euler_rate_matrix_zyx_inv(eul)
        deul = Tinv @ (J[3:] @ dq)
        jdq[3:] = Tinv @ (jdq[3:] - euler_rate_matrix_zyx_dot(eul, deul) @ deul)
        J[3:] = Tinv @ J[3:]
        return J, jdq

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q: Any) -> np.ndarray:
        """Joint-space mass matrix D(q) (14), symmetric (6, 6) [kg m²] (CRBA)."""
        pin.crba(self._model, self._data, self._q(q))
        return _symmetric_from_upper(self._Mt_view)

    def gravity(self, q: Any) -> np.ndarray:
        """Gravity torques g(q) (6,) [Nm] (the model's gravity, default 9.81 m/s² along −z)."""
        return pin.computeGeneralizedGravity(self._model, self._data, self._q(q))

    def coriolis(self, q: Any, dq: Any) -> np.ndarray:
        """Coriolis and centrifugal torques C(q, q̇) q̇ (6,) [Nm] (no gravity, no friction)."""
        q = self._q(q)
        dq = self._q(dq, "dq")
        nle = pin.nonLinearEffects(self._model, self._data, q, dq)
        return nle - pin.computeGeneralizedGravity(self._model, self._data, q)

    def coriolis_matrix(self, q: Any, dq: Any) -> np.ndarray:
        """Coriolis matrix C(q, q̇) (6, 6) with Ḋ − 2C skew-symmetric (Pinocchio's choice)."""
        q = self._q(q)
        dq = self._q(dq, "dq")
        return np.array(pin.computeCoriolisMatrix(self._model, self._data, q, dq))

    def nonlinear_effects(self, q: Any, dq: Any, *, friction: bool = True) -> np.ndarray:
        """n(q, q̇) = C(q, q̇) q̇ + g(q) [+ τ_f(q̇)] (14), (6,) [Nm].

        Args:
            q: joint positions (6,) [rad].
            dq: joint velocities (6,) [rad/s].
            friction: include the joint friction τ_f (the paper's n does); False omits it.
        """
        q = self._q(q)
        dq = self._q(dq, "dq")
        n = pin.nonLinearEffects(self._model, self._data, q, dq)
        if friction:
            _add_friction(n, dq, self._params, 1.0)
        return n

    def inverse_dynamics(self, q: Any, dq: Any, ddq: Any, *, friction: bool = True) -> np.ndarray:
        """τ = D(q) q̈ + n(q, q̇) (14), (6,) [Nm] (RNEA; friction included unless False)."""
        q = self._q(q)
        dq = self._q(dq, "dq")
        ddq = self._q(ddq, "ddq")
        tau = pin.rnea(self._model, self._data, q, dq, ddq)
        if friction:
            _add_friction(tau, dq, self._params, 1.0)
        return tau

    def forward_dynamics(self, q: Any, dq: Any, tau: Any, *, friction: bool = True) -> np.ndarray:
        """q̈ = D⁻¹ (τ − n(q, q̇)) (6,) [rad/s²] (ABA): the exact plant of the model.

        Args:
            q: joint positions (6,) [rad]; dq: velocities (6,) [rad/s].
            tau: joint torques (6,) [Nm].
            friction: subtract the (smoothed) joint friction; False: frictionless plant.
        """
        q = self._q(q)
        dq = self._q(dq, "dq")
        tau = self._q(tau, "tau")
        if friction:
            tau = _add_friction(tau.copy(), dq, self._params, -1.0)
        return pin.aba(self._model, self._data, q, dq, tau)

    def compute(self, q: Any, dq: Any) -> RobotState:
        """All terms of one control step in one pass (the hot path).

        One ``pin.computeAllTerms`` (kinematics, joint Jacobians, CRBA, RNEA at q̈ = 0; the
        latter leaves the zero-acceleration spatial accelerations in ``data.a``), then one
        compiled kernel that reads Pinocchio's buffers in place: TCP placement, frame Jacobian
        and classical acceleration (Pinocchio's formulas), the symmetrized D, n with friction
        and the Euler angles.

        Args:
            q: joint positions (6,) [rad].
            dq: joint velocities (6,) [rad/s].

        Returns:
            :class:`RobotState` ``(p, R, euler_zyx, J, Jdot_qdot, D, n)``, fresh arrays (views
            of one new buffer per call).
        """
        out = np.empty(OUT_SIZE)
        self._pass_into(q, dq, out, True)
        return RobotState(
            out[OUT_P : OUT_P + 3],
            out[OUT_R : OUT_R + 9].reshape(3, 3),
            out[OUT_EULER : OUT_EULER + 3],
            out[OUT_J : OUT_J + 36].reshape(6, 6),
            out[OUT_JDQ : OUT_JDQ + 6],
            out[OUT_D : OUT_D + 36].reshape(6, 6),
            out[OUT_N : OUT_N + 6],
        )

    def compute_kinematics(self, q: Any) -> RobotKinematics:
        """TCP pose and geometric Jacobian only (what the kinematic laws (29)/(43) need).

        Forward kinematics and joint Jacobians in one compiled kernel (:func:`_chain_fk`, the
        formulas of Pinocchio's ``computeJointJacobians``; for joints other than plain
        revolute/prismatic ones that call itself), then the same kernel as :meth:`compute`:
        the values are those of :meth:`compute` to round-off (~1e-15).

        Args:
            q: joint positions (6,) [rad].

        Returns:
            :class:`RobotKinematics` ``(p, R, euler_zyx, J)``, fresh arrays.
        """
        out = np.empty(OUT_SIZE)
        self._pass_into(q, self._zeros, out, False)
        return RobotKinematics(
            out[OUT_P : OUT_P + 3],
            out[OUT_R : OUT_R + 9].reshape(3, 3),
            out[OUT_EULER : OUT_EULER + 3],
            out[OUT_J : OUT_J + 36].reshape(6, 6),
        )

    def _hot_kit(self, full: bool) -> tuple[Any, Any, Any, tuple[np.ndarray, ...]] | None:
        """What a controller needs to make :meth:`_pass_into` itself inside one kernel.

        Returns:
            ``full``: ``(computeAllTerms, model, data, (Ri, ti, Jw, Mt, nle, v6, a6,
            params))``: call ``computeAllTerms(model, data, q, dq)``, then
            :func:`_state_into` with these persistent views of this robot's Pinocchio
            ``Data`` (valid for its lifetime). Otherwise ``(None, None, None, (chain,
            params))`` for :func:`_chain_kinematics_into` (no Pinocchio call), or None if
            the joints are not all plain revolute/prismatic joints.
        """
        m, d, Ri, ti, Jw, Mt, nle, v6, a6, params = self._fast
        if full:
            return pin.computeAllTerms, m, d, (Ri, ti, Jw, Mt, nle, v6, a6, params)
        if self._chain is None:
            return None
        return None, None, None, (self._chain, params)

    def _pass_into(self, q: Any, dq: Any, out: np.ndarray, full: bool) -> np.ndarray:
        """One Pinocchio pass into ``out`` (OUT_SIZE,) laid out as the ``OUT_*`` offsets.

        ``full``: ``computeAllTerms`` and every field (:func:`_state_into`); otherwise only
        p, R, euler_zyx, J and J q̇ (:func:`_chain_kinematics_into`, or
        ``computeJointJacobians`` and :func:`_kinematics_into`; the other fields keep their
        old contents). Internal hot-path entry: the controllers
        call it with a persistent buffer. Returns ``dq`` as a validated float64 array.

        Raises:
            ConfigurationError: q or dq not (6,) or not finite.
        """
        if not (
            q.__class__ is np.ndarray
            and dq.__class__ is np.ndarray
            and q.dtype is _F64
            and dq.dtype is _F64
            and q.shape == _SHAPE
            and dq.shape == _SHAPE
        ):
            q = as_vector(q, "q", _NQ)
            dq = as_vector(dq, "dq", _NQ)
        m, d, Ri, ti, Jw, Mt, nle, v6, a6, params = self._fast
        if full:
            pin.computeAllTerms(m, d, q, dq)
            bad = _state_into(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, params, out)
        elif self._chain is not None:
            bad = _chain_kinematics_into(self._chain, q, dq, params, out)
        else:
            pin.computeJointJacobians(m, d, q)
            bad = _kinematics_into(Ri, ti, Jw, q, dq, params, out)
        if bad:
            as_vector(q, "q", _NQ)  # raises with the offending value
            as_vector(dq, "dq", _NQ)
        return dq

    # ------------------------------------------------------------------ wrenches
    def _no_sensor_error(self) -> ConfigurationError:
        return ConfigurationError(
            f"{self.description_path}: this Robot has no sensor_frame; pass "
            "sensor_frame=... when loading it to transform sensor wrenches",
            name="sensor_frame",
            value=None,
        )

    def _wrench_args(self, q: Any, w: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Validated (q, w) and ``forwardKinematics(q)`` for :func:`_wrench_fk`."""
        q = self._q(q)
        if not (w.__class__ is np.ndarray and w.dtype is _F64 and w.shape == _SHAPE):
            w_in = w
            w = np.asarray(w_in, dtype=np.float64)
            if w.shape != _SHAPE:
                w = self._q(w_in, name)
        if self._wrench_fast is None:
            raise self._no_sensor_error()
        pin.forwardKinematics(self._model, self._data, q)
        return q, w

    def sensor_to_tcp(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The constant pose of the sensor frame in TCP coordinates, if there is one.

        Returns:
            ``(R_ts (3, 3), p_ts (3,) [m])`` (read-only): the sensor axes and origin in TCP
            axes, H_ts = H_tcp⁻¹ H_sensor, so that R_s = R_tcp R_ts and p_s − p_tcp =
            R_tcp p_ts at every q. None if the two frames hang on different joints (their
            relative pose then depends on q; use :meth:`wrench_sensor_to_world_tcp`).

        Raises:
            ConfigurationError: if the robot has no sensor frame.
        """
        if self._sensor_id is None:
            raise self._no_sensor_error()
        return self._sensor_tcp

    def wrench_sensor_to_world_tcp(self, q: Any, w_sensor: Any) -> np.ndarray:
        """Map a sensor wrench to world axes about the TCP point.

        f = R_s f_s, m = R_s m_s + (p_s − p_tcp) × f, so that J_sensorᵀ [f; R_s m_s] =
        J_tcpᵀ [f; m] (virtual work). One ``forwardKinematics`` and one compiled kernel.

        Args:
            q: joint positions (6,) [rad].
            w_sensor: [f_s; m_s] (6,) [N; Nm] in sensor axes, moment about the sensor origin.

        Returns:
            [f; m] (6,) [N; Nm], world axes, moment about the TCP point. A non-finite reading
            (a faulty sensor) is passed through as NaN/inf so that a supervisor downstream can
            detect it; it is not an error here.

        Raises:
            ConfigurationError: if the robot has no sensor frame or on a bad shape.
        """
        q, w = self._wrench_args(q, w_sensor, "w_sensor")
        _m, _d, Rs, ts, Rt, tt, pl = self._wrench_fast
        return _wrench_fk(Rs, ts, Rt, tt, pl, w, True)

    def wrench_world_tcp_to_sensor(self, q: Any, w_world_tcp: Any) -> np.ndarray:
        """Inverse of :meth:`wrench_sensor_to_world_tcp`: what the sensor reads, (6,) [N; Nm].

        Args:
            q: joint positions (6,) [rad].
            w_world_tcp: [f; m] (6,) in world axes, moment about the TCP point.
        """
        w = self._q(w_world_tcp, "w_world_tcp")
        q, w = self._wrench_args(q, w, "w_world_tcp")
        _m, _d, Rs, ts, Rt, tt, pl = self._wrench_fast
        return _wrench_fk(Rs, ts, Rt, tt, pl, w, False)

    # ------------------------------------------------------------------ variants
    def with_payload(
        self,
        mass: float,
        com: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
        inertia: Any = None,
    ) -> Robot:
        """A copy with an extra rigid payload fixed to the TCP's link (model-mismatch studies).

        The description file is unchanged (``description_path`` still names it); only this
        copy's Pinocchio model carries the payload.

        Args:
            mass: payload mass >= 0 [kg].
            com: payload centre of mass in TCP-frame coordinates (3,) [m].
            inertia: payload inertia about its CoM in TCP axes (3, 3) [kg m²], symmetric positive
                semidefinite; default zero (point mass).

        Returns:
            A new :class:`Robot`; ``payload_mass`` accumulates.
        """
        mass = as_nonnegative(mass, "mass")
        com_arr = as_vector(com, "com", 3)
        if inertia is None:
            I = np.zeros((3, 3))
        else:
            I = as_array(inertia, "inertia", (3, 3))
            if not np.allclose(I, I.T, rtol=0.0, atol=1e-12) or np.linalg.eigvalsh(I)[0] < -1e-12:
                raise ConfigurationError(
                    f"inertia must be symmetric positive semidefinite, got {I.tolist()}",
                    name="inertia",
                    value=I,
                )
        model = pin.Model(self._model)
        frame = model.frames[self._tcp_id]
        joint = frame.parentJoint
        extra = frame.placement.act(pin.Inertia(mass, com_arr, I))
        model.inertias[joint] = model.inertias[joint] + extra
        new = Robot(
            model,
            description_path=self.description_path,
            tcp_frame=self.tcp_frame,
            sensor_frame=self.sensor_frame,
            friction=self.friction,
            q_home=self.q_home,
        )
        new.payload_mass = self.payload_mass + mass
        new.description = self.description
        return new

    def inverse_kinematics(
        self, p: Any, euler_zyx: Any, q0: Any = None, **kwargs: Any
    ) -> np.ndarray:
        """Joint positions reaching TCP position ``p`` and orientation ``euler_zyx``.

        See :func:`vfix.robot.ik.inverse_kinematics` for the keyword arguments.

        Raises:
            IKError: if no solution inside the joint limits is found.
        """
        from vfix.robot.ik import inverse_kinematics

        return inverse_kinematics(self, p, euler_zyx, q0=q0, **kwargs)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # Rebuild on unpickling/deepcopy: the numpy views of Data must point into the new Data.
        return (
            _rebuild_robot,
            (
                self._model,
                str(self.description_path),
                self.tcp_frame,
                self.sensor_frame,
                self.friction,
                self.q_home.tolist(),
                self.payload_mass,
                self.description,
            ),
        )

    def __repr__(self) -> str:
        payload = f", payload_mass={self.payload_mass:g}" if self.payload_mass else ""
        return (
            f"Robot({self.description_path.name!r}, tcp_frame={self.tcp_frame!r}, "
            f"sensor_frame={self.sensor_frame!r}{payload})"
        )


def _rebuild_robot(
    model: pin.Model,
    description_path: str,
    tcp_frame: str,
    sensor_frame: str | None,
    friction: JointFriction,
    q_home: list[float],
    payload_mass: float,
    description: Any = None,
) -> Robot:
    robot = Robot(
        model,
        description_path=description_path,
        tcp_frame=tcp_frame,
        sensor_frame=sensor_frame,
        friction=friction,
        q_home=q_home,
    )
    robot.payload_mass = payload_mass
    robot.description = description
    return robot
