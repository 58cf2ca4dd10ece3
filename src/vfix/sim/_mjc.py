"""One plant period in compiled code: MuJoCo's C API called from a numba kernel.

Why hand-written: a control period of the velocity-servo plant is ``mj_applyFT``, then per
substep the PI servo arithmetic, ``mj_step2`` and ``mj_step1``, then the truth queries
(``mj_objectVelocity``). Through the Python bindings that is ~10 Python-level calls and ~60
numba argument unboxings per period, which cost more than MuJoCo's own work on a 6-joint arm
(~25 µs per period at two substeps on the reference machine vs ~70 µs measured through Python).
MuJoCo has no batched "step with my servo callback" entry point (``mujoco.rollout`` takes open-loop
controls), so the kernel calls ``libmujoco``'s exported C functions itself, through the pointers
the bindings expose (``MjModel._address``, ``MjData._address``) and the function addresses of the
same shared library the bindings load. The calls are made by tiny numba intrinsics that cast an
integer address to a C function pointer: the addresses are run-time arguments, so the kernel is
cacheable (numba cannot cache code that captures ctypes function objects).

The arithmetic is that of :mod:`vfix.sim._kernels` (the same njit functions, called from the
kernel instead of from Python), so the compiled period is bit-for-bit the Python-driven one
(``tests/test_plant_compiled.py`` checks it). :func:`available` tells whether the C entry
points were found (else the plant falls back to the Python-driven period).
"""

from __future__ import annotations

import ctypes
import logging
import math
from pathlib import Path

import mujoco
import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from vfix._jit import python_function
from vfix.geometry.primitives import nb_wrench_world_to_sensor
from vfix.sim._kernels import (
    check_state,
    servo_substep,
    servo_torque,
    torque_apply,
)

__all__ = ["FN_SIZE", "PYTHON_CALLS", "WRENCH", "available", "function_table", "joint_offset",
           "period", "period_py", "task_offset", "truth", "truth_py", "ws_size"]  # fmt: skip

_log = logging.getLogger(__name__)

# slots of the function-address table passed to the kernel
FN_STEP1, FN_STEP2, FN_APPLYFT, FN_OBJVEL = 0, 1, 2, 3
FN_SIZE = 4
_NAMES = ("mj_step1", "mj_step2", "mj_applyFT", "mj_objectVelocity")

# integer parameters of ``period`` (``iparams``); I_NJ: the arm's joint count n
I_VELOCITY, I_SUBSTEPS, I_FEEDFORWARD, I_BODY, I_OBJTYPE, I_OBJID, I_FRESH, I_NJ = range(8)
I_SIZE = 8

# The plant's float workspace: first N_JOINT_BLOCKS joint-space blocks of n entries each (block
# k at k·n, :func:`joint_offset`), then the task-space block (:func:`task_offset`, sizes fixed by
# 3-D space: a wrench or twist is WRENCH = 6 numbers whatever the arm's n).
J_TAU_OP = 0  # operator generalized force J_gᵀ w
J_TAU = 1  # applied joint torque (mean over the substeps)
J_TAU_SUM = 2
J_QVEL_REF = 3
J_INTEG = 4
J_HELD = 5
J_SAT = 6
J_KV = 7
J_KI = 8
J_TAU_MAX = 9
J_DQ_MAX = 10
J_VISCOUS = 11
N_JOINT_BLOCKS = 12

WRENCH = 6  # [f; m] or [ω; v]: a task-space 6-vector
T_W_OP = 0  # operator wrench (WRENCH,), world axes about the TCP
T_TWIST = 6  # MuJoCo's [ω; v] of the TCP (WRENCH,)
T_P = 12  # TCP position (3,)
T_R = 15  # TCP orientation, row-major (9,)
T_V = 24  # TCP linear velocity (3,)
T_OMEGA = 27  # TCP angular velocity (3,)
T_WS = 30  # the operator wrench as the sensor sees it at the new pose (sensor axes, WRENCH)
T_SIZE = 36
TRUTH_SIZE = 18  # p, R, v, ω from T_P on


def joint_offset(block: int, nj: int) -> int:
    """Start of joint block ``block`` (a J_* index) in the workspace of an nj-joint arm."""
    return block * nj


def task_offset(offset: int, nj: int) -> int:
    """Start of task-space entry ``offset`` (a T_* offset) in the workspace of an nj-joint arm."""
    return N_JOINT_BLOCKS * nj + offset


def ws_size(nj: int) -> int:
    """Length of the float workspace of an nj-joint arm."""
    return N_JOINT_BLOCKS * nj + T_SIZE


_table: np.ndarray | None = None
_tried = False


def _library() -> ctypes.CDLL | None:
    """The libmujoco the bindings load (same file: dlopen returns the loaded instance)."""
    pkg = Path(mujoco.__file__).parent
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco*.dll"):
        for path in sorted(pkg.glob(pattern)):
            try:
                return ctypes.CDLL(str(path))
            except OSError as exc:  # pragma: no cover - platform specific
                _log.debug("cannot load %s: %s", path, exc)
    return None


def function_table() -> np.ndarray | None:
    """Addresses (FN_SIZE,) int64 of the C functions the kernel calls, or None if unavailable."""
    global _table, _tried
    if _tried:
        return _table
    _tried = True
    lib = _library()
    if lib is None:
        _log.info("libmujoco not found next to the bindings: plant periods run through Python")
        return None
    try:
        addr = [ctypes.cast(getattr(lib, name), ctypes.c_void_p).value for name in _NAMES]
    except AttributeError as exc:  # pragma: no cover - a MuJoCo without these symbols
        _log.info("libmujoco lacks %s: plant periods run through Python", exc)
        return None
    _table = np.array(addr, dtype=np.int64)
    return _table


def available() -> bool:
    """True if the compiled period can be used."""
    return function_table() is not None


# ---------------------------------------------------------------- C calls from numba
_VOIDP = ir.IntType(8).as_pointer()
_I32 = ir.IntType(32)


def _ptr(builder: ir.IRBuilder, value: ir.Value) -> ir.Value:
    return builder.inttoptr(value, _VOIDP)


def _i32(builder: ir.IRBuilder, value: ir.Value) -> ir.Value:
    return builder.trunc(value, _I32) if value.type.width > 32 else value


@intrinsic
def _call_md(typingctx, fn, m, d):  # type: ignore[no-untyped-def]
    """void f(const mjModel*, mjData*): mj_step1 / mj_step2."""

    def codegen(context, builder, sig, args):  # type: ignore[no-untyped-def]
        fnty = ir.FunctionType(ir.VoidType(), [_VOIDP, _VOIDP])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [_ptr(builder, args[1]), _ptr(builder, args[2])])
        return context.get_dummy_value()

    return types.void(fn, m, d), codegen


@intrinsic
def _call_applyft(typingctx, fn, m, d, force, torque, point, body, qfrc):  # type: ignore[no-untyped-def]
    """mj_applyFT(m, d, force[3], torque[3], point[3], int body, qfrc_target)."""

    def codegen(context, builder, sig, args):  # type: ignore[no-untyped-def]
        fnty = ir.FunctionType(ir.VoidType(), [_VOIDP] * 5 + [_I32, _VOIDP])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        ptrs = [_ptr(builder, a) for a in args[1:6]]
        builder.call(f, [*ptrs, _i32(builder, args[6]), _ptr(builder, args[7])])
        return context.get_dummy_value()

    return types.void(fn, m, d, force, torque, point, body, qfrc), codegen


@intrinsic
def _call_objvel(typingctx, fn, m, d, objtype, objid, res, local):  # type: ignore[no-untyped-def]
    """mj_objectVelocity(m, d, int objtype, int objid, res[6], int flg_local)."""

    def codegen(context, builder, sig, args):  # type: ignore[no-untyped-def]
        fnty = ir.FunctionType(ir.VoidType(), [_VOIDP, _VOIDP, _I32, _I32, _VOIDP, _I32])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(
            f,
            [
                _ptr(builder, args[1]),
                _ptr(builder, args[2]),
                _i32(builder, args[3]),
                _i32(builder, args[4]),
                _ptr(builder, args[5]),
                _i32(builder, args[6]),
            ],
        )
        return context.get_dummy_value()

    return types.void(fn, m, d, objtype, objid, res, local), codegen


# ---------------------------------------------------------------- MuJoCo calls
# The period is written once (:func:`period_with`) over four MuJoCo operations. Compiled: the C
# functions through the addresses in ``fn`` (ctx = (fn, model address, data address)); Python
# (no libmujoco found, or ``MujocoPlant.compiled = False``): the bindings (ctx = (model, data)).
@njit(cache=True)
def _c_step1(ctx):  # pragma: no cover - compiled
    _call_md(ctx[0][FN_STEP1], ctx[1], ctx[2])


@njit(cache=True)
def _c_step2(ctx):  # pragma: no cover - compiled
    _call_md(ctx[0][FN_STEP2], ctx[1], ctx[2])


@njit(cache=True)
def _c_apply_ft(ctx, force, torque, point, body, qfrc):  # pragma: no cover - compiled
    _call_applyft(ctx[0][FN_APPLYFT], ctx[1], ctx[2], force.ctypes.data, torque.ctypes.data,
                  point.ctypes.data, body, qfrc.ctypes.data)  # fmt: skip


@njit(cache=True)
def _c_object_velocity(ctx, objtype, objid, res):  # pragma: no cover - compiled
    _call_objvel(ctx[0][FN_OBJVEL], ctx[1], ctx[2], objtype, objid, res.ctypes.data, 0)


def _py_step1(ctx: tuple) -> None:
    mujoco.mj_step1(ctx[0], ctx[1])


def _py_step2(ctx: tuple) -> None:
    mujoco.mj_step2(ctx[0], ctx[1])


def _py_apply_ft(ctx: tuple, force, torque, point, body, qfrc) -> None:  # type: ignore[no-untyped-def]
    mujoco.mj_applyFT(ctx[0], ctx[1], force, torque, point, int(body), qfrc)


def _py_object_velocity(ctx: tuple, objtype, objid, res) -> None:  # type: ignore[no-untyped-def]
    mujoco.mj_objectVelocity(ctx[0], ctx[1], int(objtype), int(objid), res, 0)


# ---------------------------------------------------------------- the period
@njit(cache=True, inline="always")
def _jblock(ws, block, nj):
    """Joint block ``block`` (J_*) of the workspace, (nj,) view."""
    return ws[block * nj : (block + 1) * nj]


@njit(cache=True, inline="always")
def _tblock(ws, offset, size, nj):
    """Task-space entry at ``offset`` (T_*) of the workspace, (size,) view."""
    o = N_JOINT_BLOCKS * nj + offset
    return ws[o : o + size]


@njit(cache=True, inline="always")
def truth_with(object_velocity, ctx, ip, ws, tcp_pos, tcp_mat, sensor_pos, sensor_mat):
    """TCP truth of the current state into ``ws`` (T_P, T_R, T_V, T_OMEGA, via T_TWIST) and the
    operator wrench T_W_OP as the sensor sees it (T_WS,
    :func:`vfix.geometry.primitives.nb_wrench_world_to_sensor`)."""
    nj = ip[I_NJ]
    tw = _tblock(ws, T_TWIST, WRENCH, nj)
    object_velocity(ctx, ip[I_OBJTYPE], ip[I_OBJID], tw)
    p = _tblock(ws, T_P, 3, nj)
    v = _tblock(ws, T_V, 3, nj)
    om = _tblock(ws, T_OMEGA, 3, nj)
    R = _tblock(ws, T_R, 9, nj)
    for j in range(3):
        p[j] = tcp_pos[j]
        v[j] = tw[3 + j]
        om[j] = tw[j]
    for j in range(9):
        R[j] = tcp_mat[j]
    w_op = _tblock(ws, T_W_OP, WRENCH, nj)
    nb_wrench_world_to_sensor(sensor_mat, sensor_pos, tcp_pos, w_op, _tblock(ws, T_WS, WRENCH, nj))


@njit(cache=True)
def truth(fn, ma, da, ip, ws, tcp_pos, tcp_mat, sensor_pos, sensor_mat):  # pragma: no cover
    """:func:`truth_with` through the C functions."""
    truth_with(_c_object_velocity, (fn, ma, da), ip, ws, tcp_pos, tcp_mat, sensor_pos,
               sensor_mat)  # fmt: skip


@njit(cache=True, inline="always")
def period_with(
    step1, step2, apply_ft, object_velocity, truth_fn, ctx, ip, h, cmd, w, ws, qpos, qvel,
    qfrc_applied, qfrc_bias, dof_damping, tcp_pos, tcp_mat, sensor_pos, sensor_mat,
):  # fmt: skip
    """Advance one control period; returns the state check (−2: non-finite input, −1:
    non-finite state, else max |q̇|/q̇_max).

    The one implementation of the plant period: ``step1(ctx)``, ``step2(ctx)``,
    ``apply_ft(ctx, force, torque, point, body, qfrc)``, ``object_velocity(ctx, objtype, objid,
    res)`` are MuJoCo's ``mj_step1``, ``mj_step2``, ``mj_applyFT``, ``mj_objectVelocity``
    (:func:`period`: compiled C calls; :func:`period_py`: the bindings), ``truth_fn`` is
    :func:`truth_with` (its Python function for :func:`period_py`). ``ip`` holds the I_*
    integers (I_NJ: the joint count n), ``ws`` the plant's workspace (J_* joint blocks, T_* task
    entries); MuJoCo arrays are the bindings' views of ``mjData``/``mjModel``.
    Afterwards ``ws`` holds the applied torque (J_TAU, mean over the substeps) and
    :func:`truth_with` of the new state, and ``mj_step1`` of the new state has run
    (the next period starts with ``mj_step2``).
    """
    nj = ip[I_NJ]
    for i in range(nj):
        if not math.isfinite(cmd[i]):
            return -2.0
    for i in range(WRENCH):
        if not math.isfinite(w[i]):
            return -2.0
    if ip[I_FRESH] == 0:
        step1(ctx)
    tau_op = _jblock(ws, J_TAU_OP, nj)
    w_op = _tblock(ws, T_W_OP, WRENCH, nj)
    for i in range(WRENCH):
        w_op[i] = w[i]
    for i in range(nj):
        tau_op[i] = 0.0
    apply_ft(ctx, w_op[0:3], w_op[3:6], tcp_pos, ip[I_BODY], tau_op)
    n = ip[I_SUBSTEPS]
    tau = _jblock(ws, J_TAU, nj)
    tau_max = _jblock(ws, J_TAU_MAX, nj)
    if ip[I_VELOCITY] == 0:
        torque_apply(cmd, tau_max, tau_op, tau, qfrc_applied)
        step2(ctx)
        for _ in range(n - 1):
            step1(ctx)
            step2(ctx)
    else:
        qvel_ref = _jblock(ws, J_QVEL_REF, nj)
        integ = _jblock(ws, J_INTEG, nj)
        held = _jblock(ws, J_HELD, nj)
        sat = _jblock(ws, J_SAT, nj)
        kv = _jblock(ws, J_KV, nj)
        ki = _jblock(ws, J_KI, nj)
        viscous = _jblock(ws, J_VISCOUS, nj)
        tau_sum = _jblock(ws, J_TAU_SUM, nj)
        use_ff = ip[I_FEEDFORWARD] != 0
        for i in range(nj):
            qvel_ref[i] = cmd[i]
            tau_sum[i] = 0.0
        for s in range(n):
            if s > 0:
                step1(ctx)
            servo_substep(
                qvel, qvel_ref, integ, kv, ki, qfrc_bias, use_ff, tau_max, h, viscous, tau_op,
                held, sat, dof_damping, qfrc_applied,
            )  # fmt: skip
            step2(ctx)
            servo_torque(qvel, kv, held, sat, tau_sum)
        for i in range(nj):
            tau[i] = tau_sum[i] / n
    step1(ctx)
    truth_fn(object_velocity, ctx, ip, ws, tcp_pos, tcp_mat, sensor_pos, sensor_mat)
    return check_state(qpos, qvel, _jblock(ws, J_DQ_MAX, nj))


@njit(cache=True)
def period(
    fn: np.ndarray,
    ma: int,
    da: int,
    ip: np.ndarray,
    h: float,
    cmd: np.ndarray,
    w: np.ndarray,
    ws: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    qfrc_applied: np.ndarray,
    qfrc_bias: np.ndarray,
    dof_damping: np.ndarray,
    tcp_pos: np.ndarray,
    tcp_mat: np.ndarray,
    sensor_pos: np.ndarray,
    sensor_mat: np.ndarray,
) -> float:  # pragma: no cover - compiled
    """:func:`period_with` through MuJoCo's C functions (``fn``: their addresses, ``ma``/``da``:
    the mjModel/mjData addresses)."""
    return period_with(
        _c_step1, _c_step2, _c_apply_ft, _c_object_velocity, truth_with, (fn, ma, da), ip, h,
        cmd, w, ws,
        qpos, qvel, qfrc_applied, qfrc_bias, dof_damping, tcp_pos, tcp_mat, sensor_pos,
        sensor_mat,
    )  # fmt: skip


period_py = python_function(period_with)
""":func:`period_with` run as Python with :data:`PYTHON_CALLS` (ctx = (model, data)): the same
period when the C functions are not available."""
truth_py = python_function(truth_with)
PYTHON_CALLS = (_py_step1, _py_step2, _py_apply_ft, _py_object_velocity, truth_py)
"""The bindings' versions of the MuJoCo operations (and :func:`truth_with` as Python), the
first arguments of :func:`period_py`."""
