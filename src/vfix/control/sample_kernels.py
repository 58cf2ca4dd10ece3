"""Whole-sample kernels of the manifold laws on the controller's workspace.

One sample of a law on the hot path is one call of an ``nb_sample_*`` kernel: the robot kernel
(kinematic laws: the robot's compiled forward kinematics; dynamic laws: after one
``computeAllTerms``), J_a for the analytic-Jacobian laws (50), the wrench (optionally converted
from sensor axes), the coordinates' kernel and the law of :mod:`vfix.control.law_kernels`, all
on the one workspace of :mod:`vfix.control.workspace`. The ``*_ws`` kernels are the same
stages one at a time (the split path of :class:`~vfix.control.controller.ManifoldController`).
The kernels return a :class:`~vfix.control.workspace.LawStatus` plus
:class:`~vfix.control.workspace.SampleFlag` bits.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vfix.control.law_kernels import (
    nb_analytic_terms_ydot,
    nb_law_step,
    nb_torque_stage,
)
from vfix.control.workspace import (
    E_DMAP,
    E_HI,
    E_LO,
    E_SIZE,
    F_ANALYTIC,
    F_BAD_INPUT,
    F_COORDS,
    F_INFEASIBLE,
    FC_SIZE,
    L_D,
    L_DMAP,
    L_DYNAMIC,
    L_E,
    L_ETA,
    L_EUL,
    L_EULER,
    L_J,
    L_JDHQ,
    L_JHAT,
    L_K,
    L_MARGIN,
    L_N,
    L_R,
    L_SIZE,
    L_XI,
    L_YHD,
    LAW_STATUS_MASK,
    STATUS_OK,
    TEL_SIZE,
    W_DT,
    W_END,
    W_FC,
    W_JA,
    W_JDQA,
    W_P,
    W_ROBOT,
    W_S,
    W_SENSOR,
    W_TEL,
    W_WRENCH,
    W_YDOTA,
)
from vfix.geometry import _curve_kernels as ck
from vfix.geometry import _surface_kernels as skern
from vfix.geometry.primitives import nb_sensor_wrench
from vfix.robot.robot import (
    OUT_EULER,
    OUT_J,
    OUT_JDQ,
    OUT_R,
    OUT_SIZE,
    _chain_kinematics_into,
    _state_into,
)


@njit(cache=True)
def nb_law_step_ws(
    ws: np.ndarray, lay: np.ndarray, ori: np.ndarray, wrench: np.ndarray, S: np.ndarray
) -> int:
    """:func:`nb_law_step` on views of one workspace (``W_*`` layout, offsets in ``lay``).

    Five arguments instead of nineteen: the dispatch cost of a numba call grows with the
    number of arguments, and this is the hot path of every manifold controller.
    """
    k = lay[L_K]
    o = lay[L_JHAT]
    J_hat = ws[o : o + 36].reshape((6, 6))
    jdhq = ws[lay[L_JDHQ] : lay[L_JDHQ] + 6]
    eta = ws[lay[L_ETA] : lay[L_ETA] + k]
    xi = ws[lay[L_XI] : lay[L_XI] + 3 - k]
    ydh = ws[lay[L_YHD] : lay[L_YHD] + 6]
    o = lay[L_E]
    E = ws[o : o + 9].reshape((3, 3))
    o = lay[L_J]
    J_g = ws[o : o + 36].reshape((6, 6))
    o = lay[L_D]
    D = ws[o : o + 36].reshape((6, 6))
    nle = ws[lay[L_N] : lay[L_N] + 6]
    eul = ws[lay[L_EUL] : lay[L_EUL] + 3]
    o = lay[L_R]
    R_e = ws[o : o + 9].reshape((3, 3))
    P = ws[W_P : W_P + 42].reshape((7, 6))
    tel = ws[W_TEL : W_TEL + TEL_SIZE]
    end = ws[W_END : W_END + E_SIZE]
    o = lay[L_MARGIN]
    if o >= 0:  # the coordinates' distances to the ends: [lo (k), hi (k)]
        for j in range(k):
            end[E_LO + j] = ws[o + j]
            end[E_HI + j] = ws[o + k + j]
        o = lay[L_DMAP]
        if o >= 0:
            for j in range(4):
                end[E_DMAP + j] = ws[o + j]
    return nb_law_step(
        lay[L_DYNAMIC] != 0,
        lay[L_EULER] != 0,
        J_hat,
        jdhq,
        J_g,
        D,
        nle,
        eta,
        xi,
        eul,
        ydh,
        E,
        R_e,
        ori,
        wrench,
        P,
        S,
        ws[W_DT],
        tel,
        end,
    )


@njit(cache=True)
def nb_torque_stage_ws(ws: np.ndarray, lay: np.ndarray, dq: np.ndarray) -> int:
    """:func:`nb_torque_stage` on the workspace (``W_*`` layout, offsets in ``lay``)."""
    o = lay[L_JHAT]
    J_hat = ws[o : o + 36].reshape((6, 6))
    o = lay[L_J]
    J_g = ws[o : o + 36].reshape((6, 6))
    o = lay[L_D]
    D = ws[o : o + 36].reshape((6, 6))
    return nb_torque_stage(
        J_hat,
        J_g,
        D,
        ws[lay[L_N] : lay[L_N] + 6],
        ws[W_WRENCH : W_WRENCH + 6],
        dq,
        lay[L_EULER] != 0,
        ws[W_FC : W_FC + FC_SIZE],
        ws[W_DT],
        ws[W_TEL : W_TEL + TEL_SIZE],
    )


@njit(cache=True)
def nb_wrench_ws(w: np.ndarray, sensor: bool, ws: np.ndarray) -> None:
    """The sample's wrench into ``ws[W_WRENCH:+6]``: ``w`` itself, or (``sensor``) ``w`` in
    sensor axes converted with the TCP rotation of the workspace's robot block."""
    out = ws[W_WRENCH : W_WRENCH + 6]
    if sensor:
        R_t = ws[W_ROBOT + OUT_R : W_ROBOT + OUT_R + 9].reshape((3, 3))
        nb_sensor_wrench(R_t, ws[W_SENSOR : W_SENSOR + 12], w, out)
    else:
        for i in range(6):
            out[i] = w[i]


@njit(cache=True)
def nb_law_ws(ws: np.ndarray, lay: np.ndarray, ori: np.ndarray, w: np.ndarray, sensor: bool) -> int:
    """:func:`nb_wrench_ws`, then :func:`nb_law_step_ws` with the workspace's wrench and state."""
    nb_wrench_ws(w, sensor, ws)
    return nb_law_step_ws(
        ws, lay, ori, ws[W_WRENCH : W_WRENCH + 6], ws[W_S : W_S + 36].reshape((6, 6))
    )


@njit(cache=True)
def _after_robot(dq: np.ndarray, ws: np.ndarray, lay: np.ndarray) -> int:
    """J_a, J̇_a q̇, J_a q̇ (analytic-Jacobian laws) from the workspace's robot block."""
    if lay[L_EULER] == 0:
        return 0
    o = W_ROBOT
    ok = nb_analytic_terms_ydot(
        ws[o + OUT_J : o + OUT_J + 36].reshape((6, 6)),
        ws[o + OUT_JDQ : o + OUT_JDQ + 6],
        dq,
        ws[o + OUT_EULER : o + OUT_EULER + 3],
        ws[W_JA : W_JA + 36].reshape((6, 6)),
        ws[W_JDQA : W_JDQA + 6],
        ws[W_YDOTA : W_YDOTA + 6],
    )
    return 0 if ok else F_ANALYTIC


@njit(cache=True)
def _path_and_law(
    w: np.ndarray,
    sensor: bool,
    meta: np.ndarray,
    data: np.ndarray,
    st: np.ndarray,
    ori: np.ndarray,
    ws: np.ndarray,
    lay: np.ndarray,
) -> int:
    nb_wrench_ws(w, sensor, ws)
    err = ck.k_path_step_ws(meta, data, st, ws, lay[L_SIZE:])
    flag = 0
    if err != ck.ERR_NONE:
        if err != ck.ERR_INFEASIBLE:
            return F_COORDS
        flag = F_INFEASIBLE
    S = ws[W_S : W_S + 36].reshape((6, 6))
    return nb_law_step_ws(ws, lay, ori, ws[W_WRENCH : W_WRENCH + 6], S) + flag


@njit(cache=True)
def _surface_and_law(
    w: np.ndarray,
    sensor: bool,
    prm: np.ndarray,
    kind: int,
    state: np.ndarray,
    cdt: float,
    ori: np.ndarray,
    ws: np.ndarray,
    lay: np.ndarray,
) -> int:
    nb_wrench_ws(w, sensor, ws)
    code = skern.coords_step_ws(prm, kind, state, cdt, ws, lay[L_SIZE:])
    if code == skern.NOT_CONVERGED or code == skern.NONFINITE:
        return F_COORDS
    flag = 0 if code == skern.OK else F_INFEASIBLE
    S = ws[W_S : W_S + 36].reshape((6, 6))
    return nb_law_step_ws(ws, lay, ori, ws[W_WRENCH : W_WRENCH + 6], S) + flag


@njit(cache=True)
def _torque_stage_after(code: int, ws: np.ndarray, lay: np.ndarray, dq: np.ndarray) -> int:
    """The dynamic laws' friction stage after a law sample that succeeded (``code``: its
    LawStatus plus SampleFlag bits; only OK, feasible or not, runs the stage)."""
    if code & LAW_STATUS_MASK == STATUS_OK and code < F_BAD_INPUT:
        return nb_torque_stage_ws(ws, lay, dq) + code
    return code


# One whole sample in one call: robot kernel (kinematic laws: the compiled forward kinematics
# of Robot._chain; dynamic laws: after computeAllTerms), analytic terms, wrench, coordinates
# and law. Four variants (kinematic/dynamic × path/surface) so that each takes only the arrays
# it reads.


@njit(cache=True)
def nb_sample_path_kin(q, dq, w, sensor, chain, params, meta, data, st, ori, ws, lay):  # type: ignore[no-untyped-def]
    """Kinematic law on a path (compiled forward kinematics). Returns an F_* code."""
    if _chain_kinematics_into(chain, q, dq, params, ws[W_ROBOT : W_ROBOT + OUT_SIZE]):
        return F_BAD_INPUT
    code = _after_robot(dq, ws, lay)
    if code != 0:
        return code
    return _path_and_law(w, sensor, meta, data, st, ori, ws, lay)


@njit(cache=True)
def nb_sample_path_dyn(  # type: ignore[no-untyped-def]
    q, dq, w, sensor, Ri, ti, Jw, Mt, nle, v6, a6, params, meta, data, st, ori, ws, lay
):
    """Dynamic law on a path, after ``computeAllTerms``. Returns an F_* code."""
    rb = ws[W_ROBOT : W_ROBOT + OUT_SIZE]
    if _state_into(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, params, rb):
        return F_BAD_INPUT
    code = _after_robot(dq, ws, lay)
    if code != 0:
        return code
    code = _path_and_law(w, sensor, meta, data, st, ori, ws, lay)
    return _torque_stage_after(code, ws, lay, dq)


@njit(cache=True)
def nb_sample_surface_kin(  # type: ignore[no-untyped-def]
    q, dq, w, sensor, chain, params, prm, kind, state, cdt, ori, ws, lay
):
    """Kinematic law on a surface (compiled forward kinematics). Returns an F_* code."""
    if _chain_kinematics_into(chain, q, dq, params, ws[W_ROBOT : W_ROBOT + OUT_SIZE]):
        return F_BAD_INPUT
    code = _after_robot(dq, ws, lay)
    if code != 0:
        return code
    return _surface_and_law(w, sensor, prm, kind, state, cdt, ori, ws, lay)


@njit(cache=True)
def nb_sample_surface_dyn(  # type: ignore[no-untyped-def]
    q, dq, w, sensor, Ri, ti, Jw, Mt, nle, v6, a6, params, prm, kind, state, cdt, ori, ws, lay
):
    """Dynamic law on a surface, after ``computeAllTerms``. Returns an F_* code."""
    rb = ws[W_ROBOT : W_ROBOT + OUT_SIZE]
    if _state_into(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, params, rb):
        return F_BAD_INPUT
    code = _after_robot(dq, ws, lay)
    if code != 0:
        return code
    code = _surface_and_law(w, sensor, prm, kind, state, cdt, ori, ws, lay)
    return _torque_stage_after(code, ws, lay, dq)
