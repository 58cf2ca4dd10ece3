"""The hot paths of a manifold controller: what one sample calls, as named records.

:class:`FastPath` is the split hot path (``Robot._pass_into`` into the workspace's robot block,
the coordinates' ``_update_ws``, then the law kernel on the workspace), :class:`FusedPath` the
one-kernel sample (``nb_sample_*`` of :mod:`vfix.control.sample_kernels`). Both are built by
:class:`~vfix.control.controller.ManifoldController` (``build_fast_path`` at construction,
``build_fused_path`` at ``reset``) from its robot, coordinates and workspace.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from vfix.control.law_kernels import CoordinateTerms, RobotTerms
from vfix.control.manifold_state import ManifoldState
from vfix.control.sample_kernels import (
    nb_sample_path_dyn,
    nb_sample_path_kin,
    nb_sample_surface_dyn,
    nb_sample_surface_kin,
)
from vfix.control.workspace import (
    L_DMAP,
    L_E,
    L_JHAT,
    L_K,
    L_MARGIN,
    L_SIZE,
    field_offset,
)
from vfix.geometry import _curve_kernels as ck
from vfix.geometry import _surface_kernels as skern

_new_tuple = tuple.__new__


def coordinates_block_size(n: int) -> int:
    """Length of the workspace's coordinates block: the larger of the path (``PC_*``) and the
    surface (``C_*``) coordinates' output layouts for n joints."""
    return max(ck.PC_SIZE0, skern.C_JHAT) + 6 * n


class CoordinateIO(NamedTuple):
    """The coordinates' inputs and output as views of the workspace (``_update_ws``'s arrays)."""

    p: np.ndarray  # (3,) TCP position [m]
    y_dot: np.ndarray  # (6,) ẏ = J q̇ (J_a q̇ for the analytic-Jacobian laws)
    J: np.ndarray  # (6, n) J_g or J_a
    Jdot_qdot: np.ndarray  # (6,) J̇ q̇
    out: np.ndarray  # the coordinates' output block


class FastPath(NamedTuple):
    """The split hot path of one sample (:meth:`ManifoldController._fast_path`)."""

    robot: Any
    coordinates: Any
    pass_into: Callable[..., np.ndarray]  # Robot._pass_into(q, q̇, robot_block, full)
    robot_block: np.ndarray  # the workspace's robot record, a (1,) array view
    full_pass: bool  # the full computeAllTerms pass (dynamic laws)
    robot_state: Any  # RobotState of views of robot_block
    update_ws: Callable[..., bool]  # coordinates._update_ws(ws, io, arrays) -> feasible
    io: np.ndarray  # the coordinates' IO_* offsets into the workspace
    arrays: CoordinateIO
    ms_feasible: ManifoldState  # ManifoldState of views of the coordinates block
    ms_infeasible: ManifoldState  # the same with feasible=False
    layout: np.ndarray  # the law layout (L_* offsets, then io)


class FusedPath(NamedTuple):
    """The one-kernel sample (:meth:`ManifoldController._fused_path`)."""

    robot: Any
    coordinates: Any
    kernel: Callable[..., int]  # nb_sample_*(q, q̇, w, sensor, *args) -> LawStatus + SampleFlag
    pin_pass: Callable[..., Any]  # computeAllTerms (dynamic laws)
    model: Any
    data: Any
    full_pass: bool
    args: tuple[Any, ...]  # the kernel's arguments after (q, q̇, w, sensor)
    ms_feasible: ManifoldState
    ms_infeasible: ManifoldState
    path_out: np.ndarray | None  # the path coordinates' output block (None for a surface)
    robot_state: Any
    entry: Callable[..., int]  # the kernel compiled for these args (see compiled_entry)


def compiled_entry(kernel: Any, args: tuple[Any, ...]) -> Callable[..., int]:
    """The machine-code entry of ``kernel`` (a numba dispatcher) for arguments typed as ``args``.

    Calling it skips the dispatcher's typing of every argument (about 0.06 µs each, 0.7 µs for
    the eleven of a kinematic path sample). It unboxes its arguments as the types of ``args``
    without checking them, so the caller passes only arrays of exactly those kinds (here:
    the static arguments themselves, and q, q̇, the wrench as C-contiguous float64 vectors,
    which :meth:`ManifoldController._sample` checks with their strides).
    """
    from numba import typeof

    sig = tuple(typeof(a) for a in args)
    cres = kernel.overloads.get(sig)
    if cres is None:
        kernel.compile(sig)
        cres = kernel.overloads[sig]
    return cres.entry_point


def _coordinates_offsets(k: int) -> tuple[Any, tuple[int, ...], int, int]:
    """The coordinates kernels' module, the offsets (Ĵ, J̇̂q̇, η, ξ, ŷ̇, E) of the law's inputs
    in their block, the margins' and the edge map's offsets (-1: none) for k = 1 or 2."""
    if k == 1:
        km = ck
        offs = (km.PC_JHAT, km.PC_JDHQ, km.PC_ETA, km.PC_XI, km.PC_YHD, km.PC_E)
        return km, offs, km.PC_MARGIN, -1
    km = skern
    offs = (km.C_JHAT, km.C_JDHQ, km.C_ETA, km.C_XI, km.C_YHD, km.C_E)
    return km, offs, km.C_MARGIN, km.C_DMAP


def general_law_inputs(ctl: Any) -> tuple[RobotTerms, CoordinateTerms, np.ndarray]:
    """Views of the workspace's robot and coordinates blocks by the law's names, and the law
    layout that finds them (no margins: the general path sets the ends' distances itself).
    The general path copies ``robot.compute``'s and ``coordinates.update``'s values into them
    and runs the law stage of the hot path (:func:`vfix.control.sample_kernels.nb_law_ws`)."""
    n, k = ctl.nq, ctl.k
    w = ctl._fields
    rbuf, cbuf = w["robot"], w["coords"]
    km, offs, _margin, _dmap = _coordinates_offsets(k)
    lay = np.zeros(L_SIZE + km.IO_SIZE, dtype=np.int64)
    lay[L_K] = k
    lay[L_JHAT : L_E + 1] = offs
    lay[L_MARGIN] = -1
    lay[L_DMAP] = -1
    o_jhat, o_jdhq, o_eta, o_xi, o_yhd, o_e = offs
    robot = RobotTerms(rbuf["J"], rbuf["D"], rbuf["nle"], rbuf["euler_zyx"], rbuf["R"])
    coords = CoordinateTerms(
        cbuf[o_jhat : o_jhat + 6 * n].reshape(6, n),
        cbuf[o_jdhq : o_jdhq + 6],
        cbuf[o_eta : o_eta + k],
        cbuf[o_xi : o_xi + 3 - k],
        cbuf[o_yhd : o_yhd + 6],
        cbuf[o_e : o_e + 9].reshape(3, 3),
    )
    return robot, coords, lay


def build_fast_path(ctl: Any) -> FastPath | None:
    """Views of the allocation-free sample, or None if robot/coordinates are not ours.

    Used when the robot is a :class:`vfix.robot.Robot` and the coordinates are a
    ``PathCoordinates``/``SurfaceCoordinates`` (exact types: wrappers and proxies take the
    general path through ``robot.compute`` and ``coordinates.update``). One sample then is
    ``Robot._pass_into`` into the workspace's robot block (kinematic laws: joint Jacobians
    only, no D, n, J̇q̇ — the coordinates get J̇q̇ = 0, their J̇̂q̇ is not used by
    (29)/(43)), ``coordinates._update_ws`` from that block into the coordinates block and
    :func:`nb_law_step_ws` on the workspace: the same arithmetic as the general path.

    Returns:
        A :class:`FastPath`.
    """
    from vfix.control import path_coordinates as pcm
    from vfix.control import surface_coordinates as scm
    from vfix.robot import robot as rob

    robot, coords = ctl.robot, ctl.coordinates
    if type(robot) is not rob.Robot:
        return None
    n = ctl.nq
    w = ctl._wsr[0]
    cbuf = w["coords"]
    if type(coords) is pcm.PathCoordinates:
        km, offs, margin, dmap = _coordinates_offsets(1)
        size = km.PC_SIZE0 + 6 * n
        views = pcm._views(cbuf[:size], n)
    elif type(coords) is scm.SurfaceCoordinates:
        km, offs, margin, dmap = _coordinates_offsets(2)
        size = km.C_JHAT + 6 * n
        views = scm._views(cbuf[:size], n)
    else:
        return None
    rbuf = ctl._wsr["robot"]  # (1,) view of the robot record
    rs = rob.RobotState.from_record(rbuf)
    if ctl.euler_mode:
        ydot, J, jdq = ctl._ydot_a, ctl._J_a, ctl._jdq_a
    else:
        ydot, J, jdq = rbuf["y_dot"][0], rs.J, rs.Jdot_qdot
    lay = np.zeros(L_SIZE + km.IO_SIZE, dtype=np.int64)
    lay[L_K] = ctl.k
    lay[L_JHAT : L_E + 1] = offs  # in the coordinates block
    ends_on = ctl._end["mode"] != 0.0
    lay[L_MARGIN] = margin if ends_on else -1
    lay[L_DMAP] = dmap if ends_on else -1
    # the coordinates' inputs/output (their IO_* layout) as offsets into the flat view
    dtype = ctl._wsr.dtype
    io = lay[L_SIZE:]
    io[km.IO_P] = field_offset(dtype, "robot", "p")
    if ctl.euler_mode:
        io[km.IO_YDOT] = field_offset(dtype, "y_dot_a")
        io[km.IO_JDQ] = field_offset(dtype, "Jdot_a_qdot")
        io[km.IO_J] = field_offset(dtype, "J_a")
    else:
        io[km.IO_YDOT] = field_offset(dtype, "robot", "y_dot")
        io[km.IO_JDQ] = field_offset(dtype, "robot", "Jdot_qdot")
        io[km.IO_J] = field_offset(dtype, "robot", "J")
    io[km.IO_N] = n
    io[km.IO_OUT] = field_offset(dtype, "coords")
    return FastPath(
        robot=robot,
        coordinates=coords,
        pass_into=robot._pass_into,
        robot_block=rbuf,
        full_pass=ctl.dynamic,
        robot_state=rs,
        update_ws=coords._update_ws,
        io=io,
        arrays=CoordinateIO(rs.p, ydot, J, jdq, cbuf[:size]),
        ms_feasible=_new_tuple(ManifoldState, (*views, True)),
        ms_infeasible=_new_tuple(ManifoldState, (*views, False)),
        layout=lay,
    )


def build_fused_path(ctl: Any) -> FusedPath | None:
    """The one-kernel sample (``nb_sample_*``), or None where the split path must run.

    Needs :meth:`_fast_path`, a constant σ_r (no Python between the coordinates and the
    law), for the kinematic laws the robot's compiled forward kinematics, and compiled
    coordinates: a ``PathCoordinates`` on a compiled curve (not
    ``strict``: that raises between the coordinates and the law) or a
    ``SurfaceCoordinates`` on a compiled surface (per sample it also needs a warm
    projection; a lost one is redone in Python). The kernel then does
    ``Robot._pass_into``'s kernel, the analytic terms, the wrench, the coordinates'
    ``_update_ws`` kernel and :func:`nb_law_step_ws` on the workspace: the same
    arithmetic as the split path. Built at :meth:`reset` (it snapshots the coordinates'
    arrays and the surface coordinates' dt).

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
    lay = fast.layout
    cbuf = None
    if type(coords) is pcm.PathCoordinates:
        if not coords._fused or coords.strict:
            return None
        c = coords.curve
        kernel = nb_sample_path_dyn if ctl.dynamic else nb_sample_path_kin
        cargs: tuple[Any, ...] = (c._meta, c._data, coords._st)
        cbuf = fast.arrays.out
    else:  # SurfaceCoordinates (checked by _fast_path)
        if not coords._kernel:
            return None
        srf = coords.surface
        kernel = nb_sample_surface_dyn if ctl.dynamic else nb_sample_surface_kin
        cargs = (srf._prm, int(srf._kind), coords._state, float(coords.dt))
    static = (*views, *cargs, ctl._wsr, lay)
    vec = np.zeros(ctl.nq)
    entry = compiled_entry(kernel, (vec, vec, np.zeros(6), False, *static))
    return FusedPath(
        robot=robot,
        coordinates=coords,
        kernel=kernel,
        pin_pass=pin_pass,
        model=m,
        data=d,
        full_pass=ctl.dynamic,
        args=static,
        ms_feasible=fast.ms_feasible,
        ms_infeasible=fast.ms_infeasible,
        path_out=cbuf,
        robot_state=fast.robot_state,
        entry=entry,
    )
