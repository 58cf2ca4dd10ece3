"""Whole-sample kernels of the manifold laws on the controller's workspace.

One sample of a law on the hot path is one call of an ``nb_sample_*`` kernel: the robot kernel
(kinematic laws: the robot's compiled forward kinematics; dynamic laws: after one
``computeAllTerms``), J_a for the analytic-Jacobian laws (50), the wrench (optionally converted
from sensor axes), the coordinates' kernel and the law of :mod:`vfix.control.law_kernels`, all
on the one workspace record of :mod:`vfix.control.workspace` (``ws``, shape (1,); ``flat`` is
its float64 view, which the coordinates' kernels index). The ``*_ws`` kernels are the same
stages one at a time (the split path of :class:`~vfix.control.controller.ManifoldController`).
The kernels return a :class:`~vfix.control.workspace.LawStatus` plus
:class:`~vfix.control.workspace.SampleFlag` bits.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from vfix.control.law_kernels import (
    nb_analytic_terms_ydot,
    nb_law_step,
    nb_torque_stage,
)
from vfix.control.workspace import (
    F_ANALYTIC,
    F_BAD_INPUT,
    F_COORDS,
    F_INFEASIBLE,
    L_DMAP,
    L_DYNAMIC,
    L_E,
    L_ETA,
    L_EULER,
    L_JDHQ,
    L_JHAT,
    L_K,
    L_MARGIN,
    L_SIZE,
    L_XI,
    L_YHD,
    LAW_STATUS_MASK,
    STATUS_OK,
)
from vfix.geometry import _curve_kernels as ck
from vfix.geometry import _surface_kernels as skern
from vfix.geometry.primitives import nb_sensor_wrench
from vfix.robot.kinematics_kernels import chain_kinematics_into, state_into


@njit(cache=True)
def nb_law_on(w: Any, lay: np.ndarray, ori: np.ndarray) -> int:
    """:func:`nb_law_step` on a workspace record ``w``: the robot block (J_g, D, n, φ_e, R_e),
    the coordinates block (Ĵ, J̇̂q̇, η, ξ, ŷ̇, E and the distances to the ends, at the offsets
    ``lay``) and the wrench the sample uses (``w.wrench``)."""
    n = w.J_a.shape[1]
    rb = w.robot
    J_g, D, nle, euler_e, R_e = rb.J, rb.D, rb.nle, rb.euler_zyx, rb.R
    cb = w.coords
    k = lay[L_K]
    o = lay[L_JHAT]
    J_hat = cb[o : o + 6 * n].reshape((6, n))
    jdhq = cb[lay[L_JDHQ] : lay[L_JDHQ] + 6]
    eta = cb[lay[L_ETA] : lay[L_ETA] + k]
    xi = cb[lay[L_XI] : lay[L_XI] + 3 - k]
    ydh = cb[lay[L_YHD] : lay[L_YHD] + 6]
    o = lay[L_E]
    E = cb[o : o + 9].reshape((3, 3))
    end = w.law.end
    o = lay[L_MARGIN]
    if o >= 0:  # the coordinates' distances to the ends: [lo (k), hi (k)]
        for j in range(k):
            end.lo[j] = cb[o + j]
            end.hi[j] = cb[o + k + j]
        o = lay[L_DMAP]
        if o >= 0:
            for j in range(4):
                end.dmap[j] = cb[o + j]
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
        euler_e,
        ydh,
        E,
        R_e,
        ori,
        w.wrench,
        w.law,
    )


@njit(cache=True)
def nb_law_step_ws(ws: np.ndarray, lay: np.ndarray, ori: np.ndarray) -> int:
    """:func:`nb_law_on` on the workspace ``ws`` (its (1,) array)."""
    return nb_law_on(ws[0], lay, ori)


@njit(cache=True)
def nb_torque_on(w: Any, lay: np.ndarray, dq: np.ndarray) -> int:
    """:func:`nb_torque_stage` on a workspace record ``w`` (offsets of Ĵ in ``lay``)."""
    n = w.J_a.shape[1]
    rb = w.robot
    o = lay[L_JHAT]
    return nb_torque_stage(
        w.coords[o : o + 6 * n].reshape((6, n)),
        rb.J,
        rb.D,
        rb.nle,
        w.wrench,
        dq,
        lay[L_EULER] != 0,
        w.fc,
        w.law.dt,
        w.law.tel,
    )


@njit(cache=True)
def nb_torque_stage_ws(ws: np.ndarray, lay: np.ndarray, dq: np.ndarray) -> int:
    """:func:`nb_torque_on` on the workspace ``ws`` (its (1,) array)."""
    return nb_torque_on(ws[0], lay, dq)


@njit(cache=True)
def nb_wrench_on(w_in: np.ndarray, sensor: bool, w: Any) -> None:
    """The sample's wrench into ``w.wrench``: ``w_in`` itself, or (``sensor``) ``w_in`` in
    sensor axes converted with the TCP rotation of the robot block."""
    out = w.wrench
    if sensor:
        nb_sensor_wrench(w.robot.R, w.sensor_pose, w_in, out)
    else:
        for i in range(6):
            out[i] = w_in[i]


@njit(cache=True)
def nb_wrench_ws(w_in: np.ndarray, sensor: bool, ws: np.ndarray) -> None:
    """:func:`nb_wrench_on` on the workspace ``ws`` (its (1,) array)."""
    nb_wrench_on(w_in, sensor, ws[0])


@njit(cache=True)
def nb_law_ws(
    ws: np.ndarray, lay: np.ndarray, ori: np.ndarray, w_in: np.ndarray, sensor: bool
) -> int:
    """:func:`nb_wrench_on`, then :func:`nb_law_on`: the law of the split hot path."""
    w = ws[0]
    nb_wrench_on(w_in, sensor, w)
    return nb_law_on(w, lay, ori)


@njit(cache=True)
def _after_robot(dq: np.ndarray, w: Any, euler: bool) -> int:
    """J_a, J̇_a q̇, J_a q̇ (analytic-Jacobian laws) from the robot block."""
    if not euler:
        return 0
    rb = w.robot
    ok = nb_analytic_terms_ydot(
        rb.J,
        rb.Jdot_qdot,
        dq,
        rb.euler_zyx,
        w.J_a,
        w.Jdot_a_qdot,
        w.y_dot_a,
    )
    return 0 if ok else F_ANALYTIC


@njit(cache=True)
def _torque_stage_after(code: int, w: Any, lay: np.ndarray, dq: np.ndarray) -> int:
    """The dynamic laws' friction stage after a law sample that succeeded (``code``: its
    LawStatus plus SampleFlag bits; only OK, feasible or not, runs the stage)."""
    if code & LAW_STATUS_MASK == STATUS_OK and code < F_BAD_INPUT:
        return nb_torque_on(w, lay, dq) + code
    return code


@njit(cache=True)
def _path_and_law(w_in, sensor, meta, data, st, ori, w, flat, lay):  # type: ignore[no-untyped-def]
    nb_wrench_on(w_in, sensor, w)
    err = ck.k_path_step_ws(meta, data, st, flat, lay[L_SIZE:])
    flag = 0
    if err != ck.ERR_NONE:
        if err != ck.ERR_INFEASIBLE:
            return F_COORDS
        flag = F_INFEASIBLE
    return nb_law_on(w, lay, ori) + flag


@njit(cache=True)
def _surface_and_law(  # type: ignore[no-untyped-def]
    w_in, sensor, prm, kind, state, cdt, ori, w, flat, lay
):
    nb_wrench_on(w_in, sensor, w)
    code = skern.coords_step_ws(prm, kind, state, cdt, flat, lay[L_SIZE:])
    if code == skern.NOT_CONVERGED or code == skern.NONFINITE:
        return F_COORDS
    flag = 0 if code == skern.OK else F_INFEASIBLE
    return nb_law_on(w, lay, ori) + flag


@njit(cache=True)
def _kinematic_robot_stage(q, dq, model, w, euler):  # type: ignore[no-untyped-def]
    """The robot's compiled forward kinematics into the robot block, then J_a (analytic laws).
    Returns 0, F_BAD_INPUT or F_ANALYTIC."""
    if chain_kinematics_into(model, q, dq, w.robot):
        return F_BAD_INPUT
    return _after_robot(dq, w, euler)


@njit(cache=True)
def _dynamic_robot_stage(q, dq, Ri, ti, Jw, Mt, nle, v6, a6, model, w, euler):  # type: ignore[no-untyped-def]
    """The robot block from ``computeAllTerms``'s data, then J_a (analytic laws). Returns 0,
    F_BAD_INPUT or F_ANALYTIC."""
    if state_into(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, model, w.robot):
        return F_BAD_INPUT
    return _after_robot(dq, w, euler)


# One whole sample in one call: robot stage (kinematic laws: the compiled forward kinematics
# of the robot model record; dynamic laws: after computeAllTerms, with analytic terms), wrench,
# coordinates and law. Four variants (kinematic/dynamic × path/surface) so that each takes only
# the arrays it reads.


@njit(cache=True)
def nb_sample_path_kin(q, dq, w_in, sensor, model, meta, data, st, ori, ws, flat, lay):  # type: ignore[no-untyped-def]
    """Kinematic law on a path (compiled forward kinematics). Returns LawStatus + SampleFlag."""
    w = ws[0]
    code = _kinematic_robot_stage(q, dq, model, w, lay[L_EULER] != 0)
    if code != 0:
        return code
    return _path_and_law(w_in, sensor, meta, data, st, ori, w, flat, lay)


@njit(cache=True)
def nb_sample_path_dyn(  # type: ignore[no-untyped-def]
    q, dq, w_in, sensor, Ri, ti, Jw, Mt, nle, v6, a6, model, meta, data, st, ori, ws, flat, lay
):
    """Dynamic law on a path, after ``computeAllTerms``. Returns LawStatus + SampleFlag."""
    w = ws[0]
    code = _dynamic_robot_stage(q, dq, Ri, ti, Jw, Mt, nle, v6, a6, model, w, lay[L_EULER] != 0)
    if code != 0:
        return code
    code = _path_and_law(w_in, sensor, meta, data, st, ori, w, flat, lay)
    return _torque_stage_after(code, w, lay, dq)


@njit(cache=True)
def nb_sample_surface_kin(  # type: ignore[no-untyped-def]
    q, dq, w_in, sensor, model, prm, kind, state, cdt, ori, ws, flat, lay
):
    """Kinematic law on a surface (compiled forward kinematics). Returns LawStatus + SampleFlag."""
    w = ws[0]
    code = _kinematic_robot_stage(q, dq, model, w, lay[L_EULER] != 0)
    if code != 0:
        return code
    return _surface_and_law(w_in, sensor, prm, kind, state, cdt, ori, w, flat, lay)


@njit(cache=True)
def nb_sample_surface_dyn(  # type: ignore[no-untyped-def]
    q,
    dq,
    w_in,
    sensor,
    Ri,
    ti,
    Jw,
    Mt,
    nle,
    v6,
    a6,
    model,
    prm,
    kind,
    state,
    cdt,
    ori,
    ws,
    flat,
    lay,
):
    """Dynamic law on a surface, after ``computeAllTerms``. Returns LawStatus + SampleFlag."""
    w = ws[0]
    code = _dynamic_robot_stage(q, dq, Ri, ti, Jw, Mt, nle, v6, a6, model, w, lay[L_EULER] != 0)
    if code != 0:
        return code
    code = _surface_and_law(w_in, sensor, prm, kind, state, cdt, ori, w, flat, lay)
    return _torque_stage_after(code, w, lay, dq)
