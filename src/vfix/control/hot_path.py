"""The hot paths of a manifold controller: what one sample calls, as named records.

:class:`FastPath` is the split hot path (``Robot._pass_into`` into the workspace's robot block,
the coordinates' ``_update_into`` into the workspace's ``coords`` record, then the law kernel
on the workspace), :class:`FusedPath` the
one-kernel sample (:func:`~vfix.control.sample_kernels.nb_sample` with the robot's and the
coordinates' inputs bound by name). Both are built by
:class:`~vfix.control.controller.ManifoldController` (``build_fast_path`` at construction,
``build_fused_path`` at ``reset``) from its robot, coordinates and workspace.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from vfix._jit import compiled_entry
from vfix.control.law_kernels import CoordinateTerms
from vfix.control.manifold_state import ManifoldState
from vfix.control.sample_kernels import (
    CoordinateInputs,
    DynamicInputs,
    KinematicInputs,
    PathInputs,
    RobotInputs,
    SurfaceInputs,
    nb_sample,
)
from vfix.geometry import _curve_kernels as ck
from vfix.geometry import _surface_kernels as skern

_new_tuple = tuple.__new__


def coordinates_dtype(k: int, n: int) -> np.dtype:
    """The workspace's ``coords`` record of a manifold of dimension k for n joints: the path
    coordinates' sample (k = 1, (37)–(38)) or the surface coordinates' (k = 2, (7)–(13))."""
    return ck.path_sample_dtype(n) if k == 1 else skern.surface_sample_dtype(n)


class CoordinateIO(NamedTuple):
    """The coordinates' inputs and output as views of the workspace (``_update_into``'s
    arguments, in its order)."""

    p: np.ndarray  # (3,) TCP position [m]
    y_dot: np.ndarray  # (6,) ẏ = J q̇ (J_a q̇ for the analytic-Jacobian laws)
    J: np.ndarray  # (6, n) J_g or J_a
    Jdot_qdot: np.ndarray  # (6,) J̇ q̇
    out: np.ndarray  # (1,) view of the workspace's ``coords`` record


class FastPath(NamedTuple):
    """The split hot path of one sample (:meth:`ManifoldController._fast_path`)."""

    robot: Any
    coordinates: Any
    pass_into: Callable[..., np.ndarray]  # Robot._pass_into(q, q̇, robot_block, full)
    robot_block: np.ndarray  # the workspace's robot block
    full_pass: bool  # the full computeAllTerms pass (dynamic laws)
    robot_state: Any  # RobotState of views of robot_block
    update_into: Callable[..., bool]  # coordinates._update_into(*arrays) -> feasible
    arrays: CoordinateIO
    ms_feasible: ManifoldState  # ManifoldState of views of the coordinates record
    ms_infeasible: ManifoldState  # the same with feasible=False


class FusedPath(NamedTuple):
    """The one-kernel sample (:meth:`ManifoldController._fused_path`): ``sample`` is
    ``nb_sample(robot_inputs, coordinate_inputs, workspace, q, q̇, w, sensor)`` with its first
    three arguments bound."""

    robot: Any
    coordinates: Any
    robot_inputs: RobotInputs  # KinematicInputs or DynamicInputs of the robot
    coordinate_inputs: CoordinateInputs  # PathInputs or SurfaceInputs of the coordinates
    sample: Callable[..., int]  # sample(q, q̇, w, sensor) -> LawStatus + SampleFlag (compiled entry)
    sample_any: Callable[..., int]  # the same through the dispatcher (any array layout)
    pin_pass: Callable[..., Any]  # computeAllTerms (dynamic laws)
    model: Any
    data: Any
    full_pass: bool
    ms_feasible: ManifoldState
    ms_infeasible: ManifoldState
    path_out: np.ndarray | None  # the path coordinates' record ((1,) view; None: a surface)
    robot_state: Any


def general_law_inputs(ctl: Any) -> tuple[dict[str, np.ndarray], CoordinateTerms, np.ndarray]:
    """Views of the workspace's robot block and coordinates record by the law's names, and
    of the coordinates' distances to the ends (``margin``). The general path copies
    ``robot.compute``'s and ``coordinates.update``'s values into them and runs the law stage
    of the hot path (:func:`vfix.control.sample_kernels.nb_law_ws`)."""
    rbuf = ctl._wsr["robot"]  # (1,) view of the robot record
    cbuf = ctl._wsr["coords"]  # (1,) view of the coordinates record
    robot = {name: rbuf[name][0] for name in ("J", "D", "nle", "euler_zyx", "R")}
    coords = CoordinateTerms(*(cbuf[name][0] for name in CoordinateTerms._fields))
    return robot, coords, cbuf["margin"][0]


def build_fast_path(ctl: Any) -> FastPath | None:
    """Views of the allocation-free sample, or None if robot/coordinates are not ours.

    Used when the robot is a :class:`vfix.robot.Robot` and the coordinates are a
    ``PathCoordinates``/``SurfaceCoordinates`` (exact types: wrappers and proxies take the
    general path through ``robot.compute`` and ``coordinates.update``). One sample then is
    ``Robot._pass_into`` into the workspace's robot block (kinematic laws: joint Jacobians
    only, no D, n, J̇q̇ — the coordinates get J̇q̇ = 0, their J̇̂q̇ is not used by
    (29)/(43)), ``coordinates._update_into`` from that block into the coordinates record
    and the law stage on the workspace: the same arithmetic as the general path.

    Returns:
        A :class:`FastPath`.
    """
    from vfix.control import path_coordinates as pcm
    from vfix.control import surface_coordinates as scm
    from vfix.robot import robot as rob

    robot, coords = ctl.robot, ctl.coordinates
    if type(robot) is not rob.Robot:
        return None
    cbuf = ctl._wsr["coords"]  # (1,) view of the coordinates record
    if type(coords) is pcm.PathCoordinates:
        views = pcm._views(cbuf)
    elif type(coords) is scm.SurfaceCoordinates:
        views = scm._views(cbuf)
    else:
        return None
    rbuf = ctl._wsr["robot"]  # (1,) view of the robot record
    rs = rob.RobotState.from_record(rbuf)
    if ctl.euler_mode:
        ydot, J, jdq = ctl._ydot_a, ctl._J_a, ctl._jdq_a
    else:
        ydot, J, jdq = rbuf["y_dot"][0], rs.J, rs.Jdot_qdot
    return FastPath(
        robot=robot,
        coordinates=coords,
        pass_into=robot._pass_into,
        robot_block=rbuf,
        full_pass=ctl.dynamic,
        robot_state=rs,
        update_into=coords._update_into,
        arrays=CoordinateIO(rs.p, ydot, J, jdq, cbuf),
        ms_feasible=_new_tuple(ManifoldState, (*views, True)),
        ms_infeasible=_new_tuple(ManifoldState, (*views, False)),
    )


def build_fused_path(ctl: Any) -> FusedPath | None:
    """The one-kernel sample (:func:`~vfix.control.sample_kernels.nb_sample`), or None where
    the split path must run.

    Needs :meth:`_fast_path`, a constant σ_r (no Python between the coordinates and the
    law), for the kinematic laws the robot's compiled forward kinematics, and compiled
    coordinates: a ``PathCoordinates`` on a compiled curve (not
    ``strict``: that raises between the coordinates and the law) or a
    ``SurfaceCoordinates`` on a compiled surface (per sample it also needs a warm
    projection; a lost one is redone in Python). The kernel then does
    ``Robot._pass_into``'s kernel, the analytic terms, the wrench, the coordinates'
    kernel (``path_step``/``surface_step`` into the ``coords`` record) and the law stage
    on the workspace: the same arithmetic as the split path. Built at :meth:`reset` (it
    snapshots the coordinates' arrays).

    Returns:
        A :class:`FusedPath`.
    """
    from vfix.control import path_coordinates as pcm

    fast = ctl._fast
    if fast is None or not ctl._constant_orientation:
        return None
    robot, coords = ctl.robot, ctl.coordinates
    kit = robot._hot_kit(ctl.dynamic)
    if kit is None:  # joints the compiled forward kinematics does not cover
        return None
    pin_pass, m, d, views = kit
    robot_in: RobotInputs
    if ctl.dynamic:  # the state after computeAllTerms (views of Pinocchio's data)
        Ri, ti, Jw, Mt, nle, v6, a6, model = views
        robot_in = DynamicInputs(Ri=Ri, ti=ti, Jw=Jw, Mt=Mt, nle=nle, v6=v6, a6=a6, model=model)
    else:  # the compiled forward kinematics
        (model,) = views
        robot_in = KinematicInputs(model=model)
    coords_in: CoordinateInputs
    path_out = None
    if type(coords) is pcm.PathCoordinates:
        if not coords._fused or coords.strict:
            return None
        c = coords.curve
        coords_in = PathInputs(meta=c._meta, data=c._data, state=coords._st)
        path_out = fast.arrays.out
    else:  # SurfaceCoordinates (checked by _fast_path)
        if not coords._kernel:
            return None
        srf = coords.surface
        coords_in = SurfaceInputs(prm=srf._prm, kind=int(srf._kind), state=coords._st)
    # what is left unbound are the sample's inputs (q, q̇, the wrench, sensor axes or not)
    ws = ctl._wsr
    vec = np.zeros(ctl.nq)
    entry = compiled_entry(nb_sample, (robot_in, coords_in, ws, vec, vec, np.zeros(6), False))
    return FusedPath(
        robot=robot,
        coordinates=coords,
        robot_inputs=robot_in,
        coordinate_inputs=coords_in,
        sample=functools.partial(entry, robot_in, coords_in, ws),
        sample_any=functools.partial(nb_sample, robot_in, coords_in, ws),
        pin_pass=pin_pass,
        model=m,
        data=d,
        full_pass=ctl.dynamic,
        ms_feasible=fast.ms_feasible,
        ms_infeasible=fast.ms_infeasible,
        path_out=path_out,
        robot_state=fast.robot_state,
    )
