"""Whole-sample kernels of the manifold laws on the controller's workspace.

One sample of a law on the hot path is one call of an ``nb_sample_*`` kernel, which runs in
order: the robot stage (kinematic laws: the robot's compiled forward kinematics; dynamic laws:
after one ``computeAllTerms``) into the workspace's robot block, J_a for the analytic-Jacobian
laws (50), the wrench (optionally converted from sensor axes), the coordinates' kernel into the
coordinates record ``w.coords`` (``path_sample_dtype`` / ``surface_sample_dtype`` of the
geometry kernels, written and read by field name) and the law stage :func:`nb_law_sample`:
the law's inputs by name
(:func:`nb_coordinate_terms`), the law :func:`vfix.control.law_kernels.nb_law_step` and, for the
dynamic laws, the friction stage :func:`vfix.control.law_kernels.nb_torque_stage`. All of it
on the one workspace record of :mod:`vfix.control.workspace` (``ws``, shape (1,)).
:func:`nb_law_ws` is the law stage alone (with the wrench), for the split and the general
path of :class:`~vfix.control.controller.ManifoldController`. The kernels return a
:class:`~vfix.control.workspace.LawStatus` plus :class:`~vfix.control.workspace.SampleFlag` bits.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from vfix.control.law_kernels import (
    CoordinateTerms,
    nb_analytic_terms_ydot,
    nb_law_step,
    nb_torque_stage,
)
from vfix.control.workspace import (
    F_ANALYTIC,
    F_BAD_INPUT,
    F_COORDS,
    F_INFEASIBLE,
    STATUS_OK,
)
from vfix.geometry import _curve_kernels as ck
from vfix.geometry import _surface_kernels as skern
from vfix.geometry.primitives import nb_sensor_wrench
from vfix.robot.kinematics_kernels import chain_kinematics_into, state_into


@njit(cache=True)
def nb_coordinate_terms(w: Any) -> CoordinateTerms:
    """The coordinates' terms of the law by name from a workspace record ``w``: Ĵ, J̇̂q̇, η, ξ,
    ŷ̇, E of the coordinates record ``w.coords``, passed on as plain C arrays (one compiled law
    for paths and surfaces); with an end law (``end.mode`` not none) the coordinates'
    distances to the ends ``margin`` = [lo (k), hi (k)] and their map ``dmap`` (k, k) go into
    the law's ``end`` record."""
    n = w.J_a.shape[1]
    c = w.coords
    coords = CoordinateTerms(
        c.J_hat.reshape((6, n)),
        c.Jdot_hat_qdot[:],
        c.eta[:],
        c.xi[:],
        c.y_hat_dot[:],
        c.E.reshape((3, 3)),
    )
    end = w.law.end
    if end.mode != 0.0:
        k = c.eta.shape[0]
        for j in range(k):
            end.lo[j] = c.margin[j]
            end.hi[j] = c.margin[k + j]
            for i in range(k):
                end.dmap[2 * j + i] = c.dmap[j, i]
    return coords


@njit(cache=True)
def nb_law_sample(w: Any, dq: np.ndarray) -> int:
    """The law stage on a workspace record ``w`` whose robot and coordinates records and
    wrench are filled: :func:`~vfix.control.law_kernels.nb_law_step` on the law's record, the
    robot record ``w.robot``, the coordinates' terms (:func:`nb_coordinate_terms`), the
    orientation reference ``w.ori`` and the wrench ``w.wrench``; then, for a dynamic law that
    succeeded, the friction stage on ``w.fc``. Returns a LawStatus int."""
    coords = nb_coordinate_terms(w)
    law = w.law
    status = nb_law_step(law, w.robot, coords, w.ori, w.wrench)
    if status == STATUS_OK and law.dynamic != 0.0:
        status = nb_torque_stage(law, w.fc, w.robot, coords, w.wrench, dq)
    return status


@njit(cache=True)
def nb_wrench_on(w_in: np.ndarray, sensor: bool, w: Any) -> None:
    """The sample's wrench into ``w.wrench``: ``w_in`` itself, or (``sensor``) ``w_in`` in
    sensor axes converted with the TCP rotation of the robot block."""
    out = w.wrench
    if sensor:
        nb_sensor_wrench(w.robot.R[:], w.sensor_pose[:], w_in, out[:])
    else:
        for i in range(6):
            out[i] = w_in[i]


@njit(cache=True)
def nb_wrench_ws(w_in: np.ndarray, sensor: bool, ws: np.ndarray) -> None:
    """:func:`nb_wrench_on` on the workspace ``ws`` (its (1,) array)."""
    nb_wrench_on(w_in, sensor, ws[0])


@njit(cache=True)
def nb_law_ws(ws: np.ndarray, w_in: np.ndarray, sensor: bool, dq: np.ndarray) -> int:
    """:func:`nb_wrench_on`, then :func:`nb_law_sample` on the workspace ``ws`` (its (1,)
    array): the law stage of the split and the general path. Returns a LawStatus int."""
    w = ws[0]
    nb_wrench_on(w_in, sensor, w)
    return nb_law_sample(w, dq)


@njit(cache=True)
def _analytic_stage(dq: np.ndarray, w: Any) -> int:
    """J_a, J̇_a q̇, J_a q̇ (50) of an analytic-Jacobian law from the robot block (0 or
    F_ANALYTIC); nothing for the geometric laws."""
    if w.law.analytic == 0.0:
        return 0
    rb = w.robot
    ok = nb_analytic_terms_ydot(
        rb.J[:],
        rb.Jdot_qdot[:],
        dq,
        rb.euler_zyx[:],
        w.J_a,
        w.Jdot_a_qdot,
        w.y_dot_a,
    )
    return 0 if ok else F_ANALYTIC


@njit(cache=True, inline="always")
def _coordinate_inputs(w: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The coordinates' inputs (p, ẏ, J̇q̇, J) from the workspace record ``w`` as plain C
    arrays: the robot block's, or J_a q̇, J̇_a q̇, J_a for the analytic-Jacobian laws (50). Plain
    arrays, not the record's nested ones: the Python API calls the same compiled step."""
    n = w.J_a.shape[1]
    rb = w.robot
    p = rb.p[:]
    if w.law.analytic != 0.0:
        return p, w.y_dot_a[:], w.Jdot_a_qdot[:], w.J_a.reshape((6, n))
    return p, rb.y_dot[:], rb.Jdot_qdot[:], rb.J[:]


@njit(cache=True)
def _path_stage(meta, data, st, w):  # type: ignore[no-untyped-def]
    """The path coordinates (37)–(38) into ``w.coords`` (``st``: the (1,) PATH_STATE):
    0, F_INFEASIBLE or F_COORDS."""
    p, ydot, jdq, J = _coordinate_inputs(w)
    err = ck.path_step(meta, data, st[0], p, ydot, jdq, J, w.coords)
    if err == ck.ERR_NONE:
        return 0
    return F_INFEASIBLE if err == ck.ERR_INFEASIBLE else F_COORDS


@njit(cache=True)
def _surface_stage(prm, kind, st, w):  # type: ignore[no-untyped-def]
    """The surface coordinates (7)–(13) into ``w.coords`` (``st``: the (1,) SURFACE_STATE):
    0, F_INFEASIBLE or F_COORDS."""
    p, ydot, jdq, J = _coordinate_inputs(w)
    code = skern.surface_step(prm, kind, st[0], p, ydot, jdq, J, w.coords)
    if code == skern.NOT_CONVERGED or code == skern.NONFINITE:
        return F_COORDS
    return 0 if code == skern.OK else F_INFEASIBLE


# One whole sample in one call, four variants (kinematic/dynamic × path/surface) so that each
# takes only the arrays it reads, first the ones bound once per reset (build_fused_path binds
# them by name into FusedPath.sample): the robot's compiled forward kinematics (``model``, the
# robot's model record of Robot._hot_kit) or the state after computeAllTerms (``Ri`` …
# ``a6``, views of Pinocchio's data, and ``model``), the coordinates' arrays (path: the
# curve's ``meta``, ``data`` and the coordinates' state ``st``; surface: ``prm``, ``kind`` and
# the coordinates' state ``st``) and the workspace ``ws``; then the sample's inputs q, q̇, the
# wrench and whether it is in sensor axes.


@njit(cache=True)
def nb_sample_path_kin(model, meta, data, st, ws, q, dq, w_in, sensor):  # type: ignore[no-untyped-def]
    """Kinematic law on a path (compiled forward kinematics). Returns LawStatus + SampleFlag."""
    w = ws[0]
    if chain_kinematics_into(model, q, dq, w.robot):
        return F_BAD_INPUT
    code = _analytic_stage(dq, w)
    if code != 0:
        return code
    nb_wrench_on(w_in, sensor, w)
    flag = _path_stage(meta, data, st, w)
    if flag == F_COORDS:
        return flag
    return nb_law_sample(w, dq) + flag


@njit(cache=True)
def nb_sample_path_dyn(  # type: ignore[no-untyped-def]
    Ri, ti, Jw, Mt, nle, v6, a6, model, meta, data, st, ws, q, dq, w_in, sensor
):
    """Dynamic law on a path, after ``computeAllTerms``. Returns LawStatus + SampleFlag."""
    w = ws[0]
    if state_into(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, model, w.robot):
        return F_BAD_INPUT
    code = _analytic_stage(dq, w)
    if code != 0:
        return code
    nb_wrench_on(w_in, sensor, w)
    flag = _path_stage(meta, data, st, w)
    if flag == F_COORDS:
        return flag
    return nb_law_sample(w, dq) + flag


@njit(cache=True)
def nb_sample_surface_kin(  # type: ignore[no-untyped-def]
    model, prm, kind, st, ws, q, dq, w_in, sensor
):
    """Kinematic law on a surface (compiled forward kinematics). Returns LawStatus + SampleFlag."""
    w = ws[0]
    if chain_kinematics_into(model, q, dq, w.robot):
        return F_BAD_INPUT
    code = _analytic_stage(dq, w)
    if code != 0:
        return code
    nb_wrench_on(w_in, sensor, w)
    flag = _surface_stage(prm, kind, st, w)
    if flag == F_COORDS:
        return flag
    return nb_law_sample(w, dq) + flag


@njit(cache=True)
def nb_sample_surface_dyn(  # type: ignore[no-untyped-def]
    Ri, ti, Jw, Mt, nle, v6, a6, model, prm, kind, st, ws, q, dq, w_in, sensor
):
    """Dynamic law on a surface, after ``computeAllTerms``. Returns LawStatus + SampleFlag."""
    w = ws[0]
    if state_into(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, model, w.robot):
        return F_BAD_INPUT
    code = _analytic_stage(dq, w)
    if code != 0:
        return code
    nb_wrench_on(w_in, sensor, w)
    flag = _surface_stage(prm, kind, st, w)
    if flag == F_COORDS:
        return flag
    return nb_law_sample(w, dq) + flag
