"""Whole-sample kernels of the manifold laws on the controller's workspace.

One sample of a law on the hot path is one call of an ``nb_sample_*`` kernel: the robot kernel
(kinematic laws: the robot's compiled forward kinematics; dynamic laws: after one
``computeAllTerms``), J_a for the analytic-Jacobian laws (50), the wrench (optionally converted
from sensor axes), the coordinates' kernel and the law of :mod:`vfix.control.law_kernels`, all
on the one workspace record of :mod:`vfix.control.workspace` (``ws``, shape (1,)): the
coordinates' kernel writes the workspace's ``coords`` record (``path_sample_dtype`` or
``surface_sample_dtype`` of :mod:`vfix.geometry`) and the law reads it by field name
(``w.coords.J_hat``, ``w.coords.eta``, …). The ``*_ws`` kernels are the same stages one at a
time (the split path of :class:`~vfix.control.controller.ManifoldController`).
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
    LAW_STATUS_MASK,
    STATUS_OK,
)
from vfix.geometry import _curve_kernels as ck
from vfix.geometry import _surface_kernels as skern
from vfix.geometry.primitives import nb_sensor_wrench
from vfix.robot.robot import (
    OUT_D,
    OUT_EULER,
    OUT_J,
    OUT_JDQ,
    OUT_N,
    OUT_P,
    OUT_R,
    OUT_YDOT,
    _chain_kinematics_into,
    _state_into,
)


@njit(cache=True)
def nb_law_on(w: Any, ori: np.ndarray) -> int:
    """:func:`nb_law_step` on a workspace record ``w``: the robot block (J_g, D, n, φ_e, R_e),
    the coordinates record ``w.coords`` (Ĵ, J̇̂q̇, η, ξ, ŷ̇, E and, with an end law, the
    distances to the ends ``margin`` and their map ``dmap``) and the wrench the sample uses
    (``w.wrench``). The coordinates' fields are passed on as plain C arrays (one compiled
    :func:`nb_law_step` for the workspace and for the general path's arrays)."""
    n = w.J_a.shape[1]
    rb = w.robot
    J_g = rb[OUT_J : OUT_J + 6 * n].reshape((6, n))
    D = rb[OUT_D : OUT_D + n * n].reshape((n, n))
    nle = rb[OUT_N : OUT_N + n]
    euler_e = rb[OUT_EULER : OUT_EULER + 3]
    R_e = rb[OUT_R : OUT_R + 9].reshape((3, 3))
    c = w.coords
    k = c.eta.shape[0]
    end = w.law.end
    if end.mode != 0.0:  # the coordinates' distances to the ends: margin = [lo (k), hi (k)]
        for j in range(k):
            end.lo[j] = c.margin[j]
            end.hi[j] = c.margin[k + j]
            for i in range(k):
                end.dmap[2 * j + i] = c.dmap[j, i]
    return nb_law_step(
        w.dynamic != 0.0,
        w.euler != 0.0,
        c.J_hat.reshape((6, n)),
        c.Jdot_hat_qdot[:],
        J_g,
        D,
        nle,
        c.eta[:],
        c.xi[:],
        euler_e,
        c.y_hat_dot[:],
        c.E.reshape((3, 3)),
        R_e,
        ori,
        w.wrench,
        w.law,
    )


@njit(cache=True)
def nb_law_step_ws(ws: np.ndarray, ori: np.ndarray) -> int:
    """:func:`nb_law_on` on the workspace ``ws`` (its (1,) array)."""
    return nb_law_on(ws[0], ori)


@njit(cache=True)
def nb_torque_on(w: Any, dq: np.ndarray) -> int:
    """:func:`nb_torque_stage` on a workspace record ``w`` (Ĵ from ``w.coords``)."""
    n = w.J_a.shape[1]
    rb = w.robot
    return nb_torque_stage(
        w.coords.J_hat.reshape((6, n)),
        rb[OUT_J : OUT_J + 6 * n].reshape((6, n)),
        rb[OUT_D : OUT_D + n * n].reshape((n, n)),
        rb[OUT_N : OUT_N + n],
        w.wrench,
        dq,
        w.euler != 0.0,
        w.fc,
        w.law.dt,
        w.law.tel,
    )


@njit(cache=True)
def nb_torque_stage_ws(ws: np.ndarray, dq: np.ndarray) -> int:
    """:func:`nb_torque_on` on the workspace ``ws`` (its (1,) array)."""
    return nb_torque_on(ws[0], dq)


@njit(cache=True)
def nb_wrench_on(w_in: np.ndarray, sensor: bool, w: Any) -> None:
    """The sample's wrench into ``w.wrench``: ``w_in`` itself, or (``sensor``) ``w_in`` in
    sensor axes converted with the TCP rotation of the robot block."""
    out = w.wrench
    if sensor:
        R_t = w.robot[OUT_R : OUT_R + 9].reshape((3, 3))
        nb_sensor_wrench(R_t, w.sensor_pose, w_in, out)
    else:
        for i in range(6):
            out[i] = w_in[i]


@njit(cache=True)
def nb_wrench_ws(w_in: np.ndarray, sensor: bool, ws: np.ndarray) -> None:
    """:func:`nb_wrench_on` on the workspace ``ws`` (its (1,) array)."""
    nb_wrench_on(w_in, sensor, ws[0])


@njit(cache=True)
def nb_law_ws(ws: np.ndarray, ori: np.ndarray, w_in: np.ndarray, sensor: bool) -> int:
    """:func:`nb_wrench_on`, then :func:`nb_law_on`: the law of the split hot path."""
    w = ws[0]
    nb_wrench_on(w_in, sensor, w)
    return nb_law_on(w, ori)


@njit(cache=True)
def _after_robot(dq: np.ndarray, w: Any, euler: bool) -> int:
    """J_a, J̇_a q̇, J_a q̇ (analytic-Jacobian laws) from the robot block."""
    if not euler:
        return 0
    n = w.J_a.shape[1]
    rb = w.robot
    ok = nb_analytic_terms_ydot(
        rb[OUT_J : OUT_J + 6 * n].reshape((6, n)),
        rb[OUT_JDQ : OUT_JDQ + 6],
        dq,
        rb[OUT_EULER : OUT_EULER + 3],
        w.J_a,
        w.Jdot_a_qdot,
        w.y_dot_a,
    )
    return 0 if ok else F_ANALYTIC


@njit(cache=True)
def _torque_stage_after(code: int, w: Any, dq: np.ndarray) -> int:
    """The dynamic laws' friction stage after a law sample that succeeded (``code``: its
    LawStatus plus SampleFlag bits; only OK, feasible or not, runs the stage)."""
    if code & LAW_STATUS_MASK == STATUS_OK and code < F_BAD_INPUT:
        return nb_torque_on(w, dq) + code
    return code


@njit(cache=True, inline="always")
def _coordinate_inputs(w: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The coordinates' inputs (p, ẏ, J̇q̇, J) from the workspace record ``w`` as plain C
    arrays: the robot block's, or J_a q̇, J̇_a q̇, J_a for the analytic-Jacobian laws (50)."""
    n = w.J_a.shape[1]
    rb = w.robot
    p = rb[OUT_P : OUT_P + 3]
    if w.euler != 0.0:
        return p, w.y_dot_a[:], w.Jdot_a_qdot[:], w.J_a.reshape((6, n))
    return (
        p,
        rb[OUT_YDOT : OUT_YDOT + 6],
        rb[OUT_JDQ : OUT_JDQ + 6],
        rb[OUT_J : OUT_J + 6 * n].reshape((6, n)),
    )


@njit(cache=True)
def _path_and_law(w_in, sensor, meta, data, st, ori, w):  # type: ignore[no-untyped-def]
    """Wrench, path coordinates (37)–(38) into ``w.coords``, law. ``st``: (1,) PATH_STATE."""
    nb_wrench_on(w_in, sensor, w)
    p, ydot, jdq, J = _coordinate_inputs(w)
    err = ck.path_step(meta, data, st[0], p, ydot, jdq, J, w.coords)
    flag = 0
    if err != ck.ERR_NONE:
        if err != ck.ERR_INFEASIBLE:
            return F_COORDS
        flag = F_INFEASIBLE
    return nb_law_on(w, ori) + flag


@njit(cache=True)
def _surface_and_law(w_in, sensor, prm, kind, st, ori, w):  # type: ignore[no-untyped-def]
    """Wrench, surface coordinates (7)–(13) into ``w.coords``, law. ``st``: (1,)
    SURFACE_STATE."""
    nb_wrench_on(w_in, sensor, w)
    p, ydot, jdq, J = _coordinate_inputs(w)
    code = skern.surface_step(prm, kind, st[0], p, ydot, jdq, J, w.coords)
    if code == skern.NOT_CONVERGED or code == skern.NONFINITE:
        return F_COORDS
    flag = 0 if code == skern.OK else F_INFEASIBLE
    return nb_law_on(w, ori) + flag


@njit(cache=True)
def _kinematic_robot_stage(q, dq, chain, params, w, euler):  # type: ignore[no-untyped-def]
    """The robot's compiled forward kinematics into the robot block, then J_a (analytic laws).
    Returns 0, F_BAD_INPUT or F_ANALYTIC."""
    if _chain_kinematics_into(chain, q, dq, params, w.robot):
        return F_BAD_INPUT
    return _after_robot(dq, w, euler)


@njit(cache=True)
def _dynamic_robot_stage(q, dq, Ri, ti, Jw, Mt, nle, v6, a6, params, w, euler):  # type: ignore[no-untyped-def]
    """The robot block from ``computeAllTerms``'s data, then J_a (analytic laws). Returns 0,
    F_BAD_INPUT or F_ANALYTIC."""
    if _state_into(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, params, w.robot):
        return F_BAD_INPUT
    return _after_robot(dq, w, euler)


# One whole sample in one call: robot stage (kinematic laws: the compiled forward kinematics
# of Robot._chain; dynamic laws: after computeAllTerms, with analytic terms), wrench,
# coordinates and law. Four variants (kinematic/dynamic × path/surface) so that each takes only
# the arrays it reads.


@njit(cache=True)
def nb_sample_path_kin(q, dq, w_in, sensor, chain, params, meta, data, st, ori, ws):  # type: ignore[no-untyped-def]
    """Kinematic law on a path (compiled forward kinematics). Returns LawStatus + SampleFlag."""
    w = ws[0]
    code = _kinematic_robot_stage(q, dq, chain, params, w, w.euler != 0.0)
    if code != 0:
        return code
    return _path_and_law(w_in, sensor, meta, data, st, ori, w)


@njit(cache=True)
def nb_sample_path_dyn(  # type: ignore[no-untyped-def]
    q, dq, w_in, sensor, Ri, ti, Jw, Mt, nle, v6, a6, params, meta, data, st, ori, ws
):
    """Dynamic law on a path, after ``computeAllTerms``. Returns LawStatus + SampleFlag."""
    w = ws[0]
    code = _dynamic_robot_stage(q, dq, Ri, ti, Jw, Mt, nle, v6, a6, params, w, w.euler != 0.0)
    if code != 0:
        return code
    code = _path_and_law(w_in, sensor, meta, data, st, ori, w)
    return _torque_stage_after(code, w, dq)


@njit(cache=True)
def nb_sample_surface_kin(  # type: ignore[no-untyped-def]
    q, dq, w_in, sensor, chain, params, prm, kind, st, ori, ws
):
    """Kinematic law on a surface (compiled forward kinematics). Returns LawStatus + SampleFlag."""
    w = ws[0]
    code = _kinematic_robot_stage(q, dq, chain, params, w, w.euler != 0.0)
    if code != 0:
        return code
    return _surface_and_law(w_in, sensor, prm, kind, st, ori, w)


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
    params,
    prm,
    kind,
    st,
    ori,
    ws,
):
    """Dynamic law on a surface, after ``computeAllTerms``. Returns LawStatus + SampleFlag."""
    w = ws[0]
    code = _dynamic_robot_stage(q, dq, Ri, ti, Jw, Mt, nle, v6, a6, params, w, w.euler != 0.0)
    if code != 0:
        return code
    code = _surface_and_law(w_in, sensor, prm, kind, st, ori, w)
    return _torque_stage_after(code, w, dq)
