"""Whole-sample kernels of the manifold laws on the controller's workspace.

One sample of a law on the hot path is one call of :func:`nb_sample`, written once for the
kinematic and dynamic laws on paths and surfaces. Its inputs bound at reset are two named
records of arrays whose types choose the stages at compile time (numba compiles one
specialisation per pair, four in all): the robot's (:class:`KinematicInputs`: the robot's
compiled forward kinematics; :class:`DynamicInputs`: views of Pinocchio's data after one
``computeAllTerms``) and the coordinates' (:class:`PathInputs`: the curve's arrays and the path
coordinates' state; :class:`SurfaceInputs`: the surface's). It runs in order: the robot stage
(:func:`robot_stage`) into the workspace's robot block, J_a for the analytic-Jacobian laws
(50), the wrench (optionally converted from sensor axes), the coordinates stage
(:func:`coordinates_stage`: the coordinates' kernel into the coordinates record ``w.coords``,
``path_sample_dtype`` / ``surface_sample_dtype`` of the geometry kernels, written and read by
field name) and the law stage :func:`nb_law_sample`: the law's inputs by name
(:func:`nb_coordinate_terms`), the law :func:`vfix.control.law_kernels.nb_law_step` and, for the
dynamic laws, the friction stage :func:`vfix.control.law_kernels.nb_torque_stage`. All of it
on the one workspace record of :mod:`vfix.control.workspace` (``ws``, shape (1,)).
:func:`nb_law_ws` is the law stage alone (with the wrench), for the split and the general
path of :class:`~vfix.control.controller.ManifoldController`. The kernels return a
:class:`~vfix.control.workspace.LawStatus` plus :class:`~vfix.control.workspace.SampleFlag` bits.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numba import njit
from numba.extending import overload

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


# The inputs of one sample that are bound once per reset (build_fused_path binds them by name
# into FusedPath.sample), one NamedTuple of arrays per robot stage and per coordinates stage.
# The type of each chooses its stage at compile time (robot_stage / coordinates_stage below),
# so nb_sample is written once and compiled once per pair of types. Module-level classes: numba
# caches the compiled kernel with their qualified names.


class KinematicInputs(NamedTuple):
    """The robot stage of a kinematic law: the robot's compiled forward kinematics
    (:func:`~vfix.robot.kinematics_kernels.chain_kinematics_into`, no Pinocchio call)."""

    model: np.ndarray  # (1,) the robot's model record (robot.records.robot_model_dtype)


class DynamicInputs(NamedTuple):
    """The robot stage of a dynamic law after ``computeAllTerms``
    (:func:`~vfix.robot.kinematics_kernels.state_into`): persistent views of the robot's
    Pinocchio ``Data`` (valid for the robot's lifetime) and its model record."""

    Ri: np.ndarray  # (3, 3) rotation of the TCP's parent joint (data.oMi[j].rotation)
    ti: np.ndarray  # (3,) its position [m] (data.oMi[j].translation)
    Jw: np.ndarray  # (6, n) joint Jacobians, world axes (data.J)
    Mt: np.ndarray  # (n, n) Mᵀ: the joint-space inertia matrix [kg m²] transposed
    nle: np.ndarray  # (n,) nonlinear effects C q̇ + g [N m]
    v6: np.ndarray  # (6,) the joint's spatial velocity (data.v[j], joint frame)
    a6: np.ndarray  # (6,) its spatial acceleration at q̈ = 0 (data.a[j], joint frame)
    model: np.ndarray  # (1,) the robot's model record (robot.records.robot_model_dtype)


class PathInputs(NamedTuple):
    """The coordinates stage of a path: the path coordinates (37)–(38) of a compiled curve
    (:func:`vfix.geometry._curve_kernels.path_step`)."""

    meta: np.ndarray  # the curve's packed metadata (_curve_kernels.pack)
    data: np.ndarray  # the curve's packed data
    state: np.ndarray  # (1,) the coordinates' PATH_STATE record (updated in place)


class SurfaceInputs(NamedTuple):
    """The coordinates stage of a surface: the surface coordinates (7)–(13) of a compiled
    surface (:func:`vfix.geometry._surface_kernels.surface_step`)."""

    prm: np.ndarray  # the surface's packed parameters
    kind: int  # the surface's kind (_surface_kernels)
    state: np.ndarray  # (1,) the coordinates' SURFACE_STATE record (updated in place)


RobotInputs = KinematicInputs | DynamicInputs
CoordinateInputs = PathInputs | SurfaceInputs


def _kinematic_stage(robot_in, q, dq, out):  # type: ignore[no-untyped-def]
    """p, R, euler_zyx, J_g, J_g q̇ into the robot record ``out`` from the compiled forward
    kinematics. True if q or q̇ is not finite."""
    return chain_kinematics_into(robot_in.model, q, dq, out)


def _dynamic_stage(robot_in, q, dq, out):  # type: ignore[no-untyped-def]
    """Every field of the robot record ``out`` (J_g, J̇q̇, D and n of (14), …) from the state
    after ``computeAllTerms``. True if q or q̇ is not finite."""
    r = robot_in
    return state_into(r.Ri, r.ti, r.Jw, r.Mt, r.nle, r.v6, r.a6, q, dq, r.model, out)


def _path_stage(coords_in, w):  # type: ignore[no-untyped-def]
    """The path coordinates (37)–(38) into ``w.coords``: 0, F_INFEASIBLE or F_COORDS."""
    p, ydot, jdq, J = _coordinate_inputs(w)
    c = coords_in
    err = ck.path_step(c.meta, c.data, c.state[0], p, ydot, jdq, J, w.coords)
    if err == ck.ERR_NONE:
        return 0
    return F_INFEASIBLE if err == ck.ERR_INFEASIBLE else F_COORDS


def _surface_stage(coords_in, w):  # type: ignore[no-untyped-def]
    """The surface coordinates (7)–(13) into ``w.coords``: 0, F_INFEASIBLE or F_COORDS."""
    p, ydot, jdq, J = _coordinate_inputs(w)
    c = coords_in
    code = skern.surface_step(c.prm, c.kind, c.state[0], p, ydot, jdq, J, w.coords)
    if code == skern.NOT_CONVERGED or code == skern.NONFINITE:
        return F_COORDS
    return 0 if code == skern.OK else F_INFEASIBLE


# The stage of each input type, one table for the compiled and the pure-Python dispatch (the
# stages' parameters are not annotated: numba requires the overload's and the implementation's
# signatures to be equal, annotations included).
_ROBOT_STAGES: dict[type, Callable[..., bool]] = {
    KinematicInputs: _kinematic_stage,
    DynamicInputs: _dynamic_stage,
}
_COORDINATE_STAGES: dict[type, Callable[..., int]] = {
    PathInputs: _path_stage,
    SurfaceInputs: _surface_stage,
}


def robot_stage(robot_in: RobotInputs, q: np.ndarray, dq: np.ndarray, out: Any) -> bool:
    """The robot stage of one sample into the robot record ``out``, chosen by the type of
    ``robot_in`` (:class:`KinematicInputs` or :class:`DynamicInputs`; in compiled code at
    compile time). Returns True if q or q̇ is not finite."""
    return _ROBOT_STAGES[type(robot_in)](robot_in, q, dq, out)


def coordinates_stage(coords_in: CoordinateInputs, w: Any) -> int:
    """The coordinates stage of one sample into ``w.coords``, chosen by the type of
    ``coords_in`` (:class:`PathInputs` or :class:`SurfaceInputs`; in compiled code at compile
    time). Returns 0, F_INFEASIBLE or F_COORDS (the coordinates' kernel failed)."""
    return _COORDINATE_STAGES[type(coords_in)](coords_in, w)


def _stage_of(table: dict[type, Callable[..., Any]], inputs: Any) -> Callable[..., Any] | None:
    """The stage for the numba type ``inputs`` (a named tuple of one of ``table``'s classes)."""
    return table.get(getattr(inputs, "instance_class", None))


@overload(robot_stage)
def _robot_stage_typed(robot_in, q, dq, out):  # type: ignore[no-untyped-def]
    return _stage_of(_ROBOT_STAGES, robot_in)


@overload(coordinates_stage)
def _coordinates_stage_typed(coords_in, w):  # type: ignore[no-untyped-def]
    return _stage_of(_COORDINATE_STAGES, coords_in)


@njit(cache=True)
def nb_sample(  # type: ignore[no-untyped-def]
    robot_in: RobotInputs,
    coords_in: CoordinateInputs,
    ws: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    w_in: np.ndarray,
    sensor: bool,
):
    """One whole sample of a manifold law on the workspace ``ws`` (its (1,) array).

    In order: the robot stage (:func:`robot_stage` of ``robot_in``) into the robot record, J_a
    of an analytic-Jacobian law (50), the wrench ``w_in`` (6,) [N; N m] (``sensor``: in sensor
    axes, converted with the TCP rotation), the coordinates stage (:func:`coordinates_stage`
    of ``coords_in``) into the coordinates record and the law stage :func:`nb_law_sample`
    ((17)/(39) or (29)/(43)). q, dq: (n,) [rad, rad/s]. Compiled once per pair of input types
    (kinematic/dynamic × path/surface).

    Returns the LawStatus plus SampleFlag bits (F_BAD_INPUT, F_ANALYTIC, F_COORDS: stopped
    there, the law did not run; F_INFEASIBLE: outside the feasible neighbourhood).
    """
    w = ws[0]
    if robot_stage(robot_in, q, dq, w.robot):
        return F_BAD_INPUT
    code = _analytic_stage(dq, w)
    if code != 0:
        return code
    nb_wrench_on(w_in, sensor, w)
    flag = coordinates_stage(coords_in, w)
    if flag == F_COORDS:
        return flag
    return nb_law_sample(w, dq) + flag
