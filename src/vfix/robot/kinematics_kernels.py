"""The robot's compiled passes: forward kinematics, J_g (48), J̇_g q̇ and D, n of (14) at the TCP.

All kernels write the named output record of :func:`vfix.robot.records.robot_state_dtype`
(``out``, a numba record: a controller's ``ws[0].robot`` or, through the ``pass_*`` entries
that Python calls, element 0 of a (1,) array) and read the robot's model record
(:func:`vfix.robot.records.robot_model_dtype`, a (1,) array ``model``). n joints throughout:
J is (6, n), D (n, n).

* :func:`chain_kinematics_into` — forward kinematics and the joint Jacobians by
  :func:`chain_fk` (no Pinocchio call; the kinematic laws (29)/(43)), then
  :func:`kinematics_into`;
* :func:`state_into` — every field after Pinocchio's ``computeAllTerms`` (the dynamic laws),
  reading Pinocchio's ``Data`` in place;
* :func:`kinematics_into` — p, R, φ_e, J_g, J_g q̇ from the TCP's parent-joint placement and
  the joint Jacobians (Pinocchio's ``getFrameJacobian``, LOCAL_WORLD_ALIGNED, formulas).

Array layouts: the joint rotation ``Ri`` (3, 3) and joint Jacobians ``Jw`` (6, n) are passed
Fortran-ordered, as Pinocchio's ``Data`` views are (Eigen is column-major); the chain's scratch
is stored transposed so that :func:`chain_fk` hands the same array types to
:func:`kinematics_into`: one compiled specialization serves both passes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from vfix.geometry.primitives import t_euler, t_mat
from vfix.robot.records import REVOLUTE, TASK_ROWS

__all__ = [
    "add_friction",
    "chain_fk",
    "chain_kinematics_into",
    "kinematics_into",
    "pass_chain",
    "pass_full",
    "pass_kinematics",
    "state_into",
    "symmetric_from_upper",
]


@njit(cache=True)
def kinematics_into(Ri, ti, Jw, q, dq, par, out) -> bool:  # type: ignore[no-untyped-def]
    """p, R, euler_zyx, J_g (48), y_dot = J_g q̇, q, q̇ and the finiteness flag into ``out``.

    Args:
        Ri: rotation (3, 3) of the TCP's parent joint (``data.oMi[j].rotation``, F order).
        ti: its translation (3,) [m].
        Jw: joint Jacobians (6, n) in the WORLD frame (spatial velocity at the world origin,
            ``data.J``, F order).
        q, dq: joint positions (n,) [rad], velocities (n,) [rad/s].
        par: the robot's parameter record (:func:`~vfix.robot.records.robot_params_dtype`).
        out: the output record (:func:`~vfix.robot.records.robot_state_dtype`).

    The formulas of Pinocchio's ``updateFramePlacement`` (oMf = oMi · placement) and
    ``getFrameJacobian`` (LOCAL_WORLD_ALIGNED): J_lin = J_w,lin − p × J_w,ang on the TCP's
    support, 0 elsewhere; φ_e by :func:`vfix.geometry.primitives.t_euler`. Returns True if q or
    q̇ is not finite.
    """
    t_pl, R_pl = par.t_pl, par.R_pl
    p, R = out.p, out.R
    for i in range(3):
        p[i] = (Ri[i, 0] * t_pl[0] + Ri[i, 1] * t_pl[1] + Ri[i, 2] * t_pl[2]) + ti[i]
        for j in range(3):
            R[i, j] = Ri[i, 0] * R_pl[0, j] + Ri[i, 1] * R_pl[1, j] + Ri[i, 2] * R_pl[2, j]
    e = t_euler(t_mat(R[:]))  # [:]: a plain C array, the type every t_mat caller passes
    for i in range(3):
        out.euler_zyx[i] = e[i]
    # frame Jacobian (LOCAL_WORLD_ALIGNED) and ẏ = J q̇
    p0, p1, p2 = p[0], p[1], p[2]
    J, y_dot, support = out.J, out.y_dot, par.support
    for i in range(TASK_ROWS):
        y_dot[i] = 0.0
    for j in range(Jw.shape[1]):
        if support[j] > 0.5:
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
        for i in range(TASK_ROWS):
            J[i, j] = col[i]
            y_dot[i] += col[i] * dq[j]
    bad = 0.0
    q_out, dq_out = out.q, out.dq
    for i in range(q.shape[0]):
        q_out[i] = q[i]
        dq_out[i] = dq[i]
        if not (math.isfinite(q[i]) and math.isfinite(dq[i])):
            bad = 1.0
    out.bad = bad
    return bad != 0.0


@njit(cache=True)
def chain_fk(model, q) -> None:  # type: ignore[no-untyped-def]
    """Joint placements and joint Jacobians (WORLD frame) of a chain of 1-DOF joints.

    The same quantities as Pinocchio's ``computeJointJacobians`` (``data.oMi``, ``data.J``):
    oMi = oMλ(i) · placement_i · exp(q_i S_i); revolute: J_i = [t_i × a_i; a_i], prismatic:
    J_i = [a_i; 0] with the world axis a_i = R_i u_i. Reads ``model[0].chain`` and writes the
    scratch ``R_T`` (R_i transposed), ``t`` and ``J_T`` (J_w transposed) of ``model[0]``.

    Why hand-written: the kinematic laws need only these (no D, n), and through the bindings a
    Pinocchio pass plus reading its results costs more than the arithmetic itself (~3 µs vs
    <1 µs for six joints). The model stays Pinocchio's: the chain is read from the Pinocchio
    model and checked against ``computeJointJacobians`` when it is built; any other joint type
    keeps the kinematic pass on Pinocchio.
    """
    m = model[0]
    R_T, ot, Jw = m.R_T, m.t, m.J_T.T
    for j in range(m.chain.shape[0]):
        jt = m.chain[j]
        u0, u1, u2 = jt.axis[0], jt.axis[1], jt.axis[2]
        x = q[jt.iq]
        P = t_mat(jt.R_pl[:])
        pt0, pt1, pt2 = jt.t_pl[0], jt.t_pl[1], jt.t_pl[2]
        revolute = jt.type == REVOLUTE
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
            lR = P
            lt = (
                pt0 + (P[0] * u0 + P[1] * u1 + P[2] * u2) * x,
                pt1 + (P[3] * u0 + P[4] * u1 + P[5] * u2) * x,
                pt2 + (P[6] * u0 + P[7] * u1 + P[8] * u2) * x,
            )
        oR = R_T[j].T  # R_i (a view of its transposed storage)
        par = jt.parent
        if par < 0:
            for a in range(3):
                ot[j, a] = lt[a]
                for b in range(3):
                    oR[a, b] = lR[3 * a + b]
        else:
            pR = R_T[par].T
            for a in range(3):
                ot[j, a] = ot[par, a] + pR[a, 0] * lt[0] + pR[a, 1] * lt[1] + pR[a, 2] * lt[2]
                for b in range(3):
                    oR[a, b] = pR[a, 0] * lR[b] + pR[a, 1] * lR[3 + b] + pR[a, 2] * lR[6 + b]
        # world axis and the joint's Jacobian column (spatial velocity at the world origin)
        a0 = oR[0, 0] * u0 + oR[0, 1] * u1 + oR[0, 2] * u2
        a1 = oR[1, 0] * u0 + oR[1, 1] * u1 + oR[1, 2] * u2
        a2 = oR[2, 0] * u0 + oR[2, 1] * u1 + oR[2, 2] * u2
        col = jt.iq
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


@njit(cache=True)
def chain_kinematics_into(model, q, dq, out) -> bool:  # type: ignore[no-untyped-def]
    """:func:`kinematics_into` on :func:`chain_fk` instead of ``computeJointJacobians``:
    p, R, euler_zyx, J_g, J_g q̇ and the finiteness flag into ``out``, no Pinocchio call.
    Returns True if q or q̇ is not finite."""
    chain_fk(model, q)
    m = model[0]
    j = m.tcp
    return kinematics_into(m.R_T[j].T, m.t[j], m.J_T.T, q, dq, m.params, out)


@njit(cache=True, inline="always")
def _dynamics_into(Mt, nle, dq, par, out):  # type: ignore[no-untyped-def]
    """D (symmetrized from the lower triangle of ``Mt`` = Mᵀ, i.e. the upper triangle of
    Pinocchio's M) and n = nle + τ_f(q̇) of (14) into ``out.D``, ``out.nle``."""
    inv_vs = par.inv_v_smooth
    D, n_out, visc, coul = out.D, out.nle, par.viscous, par.coulomb
    n = D.shape[0]
    for i in range(n):
        D[i, i] = Mt[i, i]
        for j in range(i + 1, n):
            v = Mt[j, i]
            D[i, j] = v
            D[j, i] = v
        v = dq[i]
        n_out[i] = nle[i] + visc[i] * v + coul[i] * math.tanh(v * inv_vs)


@njit(cache=True)
def state_into(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, model, out) -> bool:  # type: ignore[no-untyped-def]
    """Every field of ``out`` after ``computeAllTerms``.

    :func:`kinematics_into`, then from ``v6``, ``a6`` = ``data.v[j]``, ``data.a[j]`` (parent
    joint frame; ``a`` at q̈ = 0) the classical TCP acceleration as Pinocchio's
    ``getFrameClassicalAcceleration`` (LOCAL_WORLD_ALIGNED):
    J̇q̇ = [R_i (a + α × t_pl) + ω × v_tcp; R_i α]; D of (14) symmetrized from the upper
    triangle of M (the lower triangle of ``Mt`` = Mᵀ, (n, n) C order); n = nle + τ_f(q̇) of
    (14). Returns True if q or q̇ is not finite.
    """
    par = model[0].params
    bad = kinematics_into(Ri, ti, Jw, q, dq, par, out)
    # classical acceleration of the TCP at q̈ = 0 (LOCAL_WORLD_ALIGNED)
    t0, t1, t2 = par.t_pl[0], par.t_pl[1], par.t_pl[2]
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
    jdq = out.Jdot_qdot
    for i in range(3):
        jdq[i] = Ri[i, 0] * al0 + Ri[i, 1] * al1 + Ri[i, 2] * al2
        jdq[3 + i] = Ri[i, 0] * a6[3] + Ri[i, 1] * a6[4] + Ri[i, 2] * a6[5]
    jdq[0] += vang[1] * vlin[2] - vang[2] * vlin[1]
    jdq[1] += vang[2] * vlin[0] - vang[0] * vlin[2]
    jdq[2] += vang[0] * vlin[1] - vang[1] * vlin[0]
    _dynamics_into(Mt, nle, dq, par, out)
    return bad


# --- entries Python calls (the output record as a (1,) array: a numba call with a record
# scalar argument costs microseconds, a (1,) array a fraction of one) -------------------------
@njit(cache=True)
def pass_chain(model, q, dq, out) -> bool:  # type: ignore[no-untyped-def]
    """:func:`chain_kinematics_into` into ``out[0]`` (``out``: (1,) robot-state array)."""
    return chain_kinematics_into(model, q, dq, out[0])


@njit(cache=True)
def pass_full(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, model, out) -> bool:  # type: ignore[no-untyped-def]
    """:func:`state_into` into ``out[0]`` (``out``: (1,) robot-state array)."""
    return state_into(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, model, out[0])


@njit(cache=True)
def pass_kinematics(Ri, ti, Jw, q, dq, model, out) -> bool:  # type: ignore[no-untyped-def]
    """:func:`kinematics_into` into ``out[0]`` after Pinocchio's ``computeJointJacobians``
    (joints :func:`chain_fk` does not cover)."""
    return kinematics_into(Ri, ti, Jw, q, dq, model[0].params, out[0])


@njit(cache=True)
def symmetric_from_upper(Mt: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """D (n, n) of (14) from the upper triangle of M, given ``Mt`` = Mᵀ (C-contiguous view)."""
    nv = Mt.shape[0]
    D = np.empty((nv, nv))
    for i in range(nv):
        D[i, i] = Mt[i, i]
        for j in range(i + 1, nv):
            D[i, j] = Mt[j, i]
            D[j, i] = Mt[j, i]
    return D


@njit(cache=True)
def add_friction(tau: np.ndarray, dq: np.ndarray, model: Any, sign: float) -> np.ndarray:
    """tau += sign · τ_f(q̇) in place, τ_f = d_v ⊙ q̇ + τ_c ⊙ tanh(q̇ / v_s) (n of (14)) [N m]."""
    par = model[0].params
    inv_vs = par.inv_v_smooth
    for i in range(tau.shape[0]):
        v = dq[i]
        tau[i] += sign * (par.viscous[i] * v + par.coulomb[i] * math.tanh(v * inv_vs))
    return tau
