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
import functools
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

__all__ = ["PYTHON_CALLS", "TRUTH_SIZE", "WRENCH", "available", "function_table",
           "mj_functions_dtype", "new_workspace", "period", "period_py", "plant_workspace_dtype",
           "records", "truth", "truth_py", "truth_view"]  # fmt: skip

_log = logging.getLogger(__name__)

WRENCH = 6  # [f; m] or [ω; v]: a task-space 6-vector whatever the arm's n
TRUTH_FIELDS = ("p", "R", "v", "omega")  # the TCP truth, contiguous in the workspace (18 floats)
TRUTH_SIZE = 18
_F8, _I8 = np.float64, np.int64

mj_functions_dtype = np.dtype(
    [
        ("mj_step1", _I8),  # void mj_step1(const mjModel*, mjData*)
        ("mj_step2", _I8),  # void mj_step2(const mjModel*, mjData*)
        ("mj_applyFT", _I8),  # void mj_applyFT(m, d, force[3], torque[3], point[3], body, qfrc)
        ("mj_objectVelocity", _I8),  # void mj_objectVelocity(m, d, objtype, objid, res[6], local)
    ]
)
"""The record of the C function addresses the compiled period calls (:func:`function_table`):
one int64 field per ``libmujoco`` function, named as the function (the kernel reads
``fn[0].mj_step1``)."""


@functools.cache
def plant_workspace_dtype(nj: int) -> np.dtype:
    """The record the compiled period reads and writes, for an arm of ``nj`` joints.

    Parameters set once by the plant (int64), the servo's and the period's state per joint
    ((nj,) float64 each) and the task-space results (world axes). :class:`MujocoPlant`'s
    attributes (``tau_max``, ``servo_kv``, the truth views, …) are views of its fields.
    """
    vec = (nj,)
    return np.dtype(
        [
            # parameters
            ("velocity", _I8),  # 1: velocity-servo command (q̇_ref), 0: torque command
            ("substeps", _I8),  # MuJoCo steps per control period
            ("feedforward", _I8),  # 1: the servo adds the bias torque qfrc_bias
            ("body", _I8),  # body id the operator wrench acts on (mj_applyFT)
            ("objtype", _I8),  # mjtObj of the TCP frame (mj_objectVelocity)
            ("objid", _I8),  # its id
            ("fresh", _I8),  # 1: mj_step1 of the current state has run (after reset)
            # joint space, (nj,) each
            ("tau_op", _F8, vec),  # operator generalized force J_gᵀ w [N m]
            ("tau", _F8, vec),  # applied joint torque, mean over the substeps [N m]
            ("tau_sum", _F8, vec),  # its running sum over the substeps
            ("qvel_ref", _F8, vec),  # velocity command q̇_ref [rad/s]
            ("integ", _F8, vec),  # servo integrator ∫(q̇_ref − q̇) [rad]
            ("held", _F8, vec),  # torque held by a saturated servo [N m]
            ("sat", _F8, vec),  # 1.0 where the servo saturated in the last substep
            ("kv", _F8, vec),  # servo P gains [N m s/rad]
            ("ki", _F8, vec),  # servo I gains [N m/rad]
            ("tau_max", _F8, vec),  # joint torque limits [N m] (inf: none)
            ("dq_max", _F8, vec),  # joint velocity limits [rad/s] (inf: none)
            ("viscous", _F8, vec),  # the arm's viscous friction (dof_damping) [N m s/rad]
            # task space
            ("w_op", _F8, (WRENCH,)),  # operator wrench [f; m], world axes about the TCP
            ("twist", _F8, (WRENCH,)),  # MuJoCo's [ω; v] of the TCP
            ("p", _F8, (3,)),  # TCP position [m]
            ("R", _F8, (3, 3)),  # TCP orientation
            ("v", _F8, (3,)),  # TCP linear velocity [m/s]
            ("omega", _F8, (3,)),  # TCP angular velocity [rad/s]
            ("w_sensor", _F8, (WRENCH,)),  # the operator wrench as the sensor sees it
        ]
    )


def new_workspace(nj: int) -> np.ndarray:
    """A zeroed plant workspace, shape (1,) (the kernels' argument: a plain ndarray, which
    numba's dispatcher types fast; :func:`records` gives the view Python code reads by
    attribute)."""
    return np.zeros(1, dtype=plant_workspace_dtype(nj))


def records(ws: np.ndarray) -> np.recarray:
    """``ws`` as a record array: ``records(ws)[0].tau`` in Python reads like ``ws[0].tau`` in a
    kernel (the Python-driven period :func:`period_py` runs on it)."""
    return ws.view(np.recarray)


def truth_view(ws: np.ndarray) -> np.ndarray:
    """The TCP truth (p, R row-major, v, ω) of workspace ``ws`` as one (18,) float64 view."""
    start = ws.dtype.fields[TRUTH_FIELDS[0]][1]
    return np.ndarray((TRUTH_SIZE,), np.float64, buffer=ws, offset=start)


_table: np.ndarray | None = None  # (1,) of mj_functions_dtype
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
    """The addresses of the C functions the kernel calls, as one record (shape (1,) of
    :data:`mj_functions_dtype`, a plain ndarray: the kernels' argument), or None if
    unavailable (no libmujoco next to the bindings, or a symbol missing)."""
    global _table, _tried
    if _tried:
        return _table
    _tried = True
    lib = _library()
    if lib is None:
        _log.info("libmujoco not found next to the bindings: plant periods run through Python")
        return None
    try:
        addr = {
            name: ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
            for name in mj_functions_dtype.names
        }
    except AttributeError as exc:  # pragma: no cover - a MuJoCo without these symbols
        _log.info("libmujoco lacks %s: plant periods run through Python", exc)
        return None
    table = np.zeros(1, dtype=mj_functions_dtype)
    for name, value in addr.items():
        table[0][name] = value
    _table = table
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
# functions through the addresses in the record ``fn`` (:data:`mj_functions_dtype`; ctx = (fn,
# model address, data address)); Python
# (no libmujoco found, or ``MujocoPlant.compiled = False``): the bindings (ctx = (model, data)).
@njit(cache=True)
def _c_step1(ctx):  # pragma: no cover - compiled
    _call_md(ctx[0][0].mj_step1, ctx[1], ctx[2])


@njit(cache=True)
def _c_step2(ctx):  # pragma: no cover - compiled
    _call_md(ctx[0][0].mj_step2, ctx[1], ctx[2])


@njit(cache=True)
def _c_apply_ft(ctx, force, torque, point, body, qfrc):  # pragma: no cover - compiled
    _call_applyft(ctx[0][0].mj_applyFT, ctx[1], ctx[2], force.ctypes.data, torque.ctypes.data,
                  point.ctypes.data, body, qfrc.ctypes.data)  # fmt: skip


@njit(cache=True)
def _c_object_velocity(ctx, objtype, objid, res):  # pragma: no cover - compiled
    _call_objvel(ctx[0][0].mj_objectVelocity, ctx[1], ctx[2], objtype, objid, res.ctypes.data, 0)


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
def truth_with(object_velocity, ctx, ws, tcp_pos, tcp_mat, sensor_pos, sensor_mat):
    """TCP truth of the current state into the workspace record ``ws[0]`` (``p``, ``R``, ``v``,
    ``omega``, via ``twist``) and the operator wrench ``w_op`` as the sensor sees it
    (``w_sensor``, :func:`vfix.geometry.primitives.nb_wrench_world_to_sensor`)."""
    s = ws[0]
    tw = s.twist
    object_velocity(ctx, s.objtype, s.objid, tw)
    for j in range(3):
        s.p[j] = tcp_pos[j]
        s.v[j] = tw[3 + j]
        s.omega[j] = tw[j]
        for c in range(3):
            s.R[j, c] = tcp_mat[3 * j + c]
    # slices: plain arrays, so the primitive is compiled once for every caller
    nb_wrench_world_to_sensor(sensor_mat, sensor_pos, tcp_pos, s.w_op[:], s.w_sensor[:])


@njit(cache=True)
def truth(fn, ma, da, ws, tcp_pos, tcp_mat, sensor_pos, sensor_mat):  # pragma: no cover
    """:func:`truth_with` through the C functions."""
    truth_with(_c_object_velocity, (fn, ma, da), ws, tcp_pos, tcp_mat, sensor_pos, sensor_mat)


@njit(cache=True, inline="always")
def period_with(
    step1, step2, apply_ft, object_velocity, truth_fn, ctx, h, cmd, w, ws, qpos, qvel,
    qfrc_applied, qfrc_bias, dof_damping, tcp_pos, tcp_mat, sensor_pos, sensor_mat,
):  # fmt: skip
    """Advance one control period; returns the state check (−2: non-finite input, −1:
    non-finite state, else max |q̇|/q̇_max).

    The one implementation of the plant period: ``step1(ctx)``, ``step2(ctx)``,
    ``apply_ft(ctx, force, torque, point, body, qfrc)``, ``object_velocity(ctx, objtype, objid,
    res)`` are MuJoCo's ``mj_step1``, ``mj_step2``, ``mj_applyFT``, ``mj_objectVelocity``
    (:func:`period`: compiled C calls; :func:`period_py`: the bindings), ``truth_fn`` is
    :func:`truth_with` (its Python function for :func:`period_py`). ``ws`` is the plant's
    workspace (:func:`plant_workspace_dtype`, shape (1,)), ``cmd`` the command (nj,) (torque
    [N m] or q̇_ref [rad/s]), ``w`` the operator wrench (6,) [N, N m] (world axes, about the
    TCP), ``h`` the MuJoCo time step [s]; MuJoCo arrays are the bindings' views of
    ``mjData``/``mjModel``. Afterwards ``ws[0]`` holds the applied torque (``tau``, mean over
    the substeps) and :func:`truth_with` of the new state, and ``mj_step1`` of the new state
    has run (the next period starts with ``mj_step2``).
    """
    s = ws[0]
    nj = cmd.shape[0]
    for i in range(nj):
        if not math.isfinite(cmd[i]):
            return -2.0
    for i in range(WRENCH):
        if not math.isfinite(w[i]):
            return -2.0
    if s.fresh == 0:
        step1(ctx)
    w_op = s.w_op
    tau_op = s.tau_op
    for i in range(WRENCH):
        w_op[i] = w[i]
    for i in range(nj):
        tau_op[i] = 0.0
    apply_ft(ctx, w_op[0:3], w_op[3:6], tcp_pos, s.body, tau_op[:])
    n = s.substeps
    tau = s.tau
    if s.velocity == 0:
        torque_apply(cmd, s.tau_max[:], tau_op[:], tau[:], qfrc_applied)
        step2(ctx)
        for _ in range(n - 1):
            step1(ctx)
            step2(ctx)
    else:
        qvel_ref = s.qvel_ref
        tau_sum = s.tau_sum
        use_ff = s.feedforward != 0
        for i in range(nj):
            qvel_ref[i] = cmd[i]
            tau_sum[i] = 0.0
        for k in range(n):
            if k > 0:
                step1(ctx)
            servo_substep(
                qvel, qvel_ref[:], s.integ[:], s.kv[:], s.ki[:], qfrc_bias, use_ff,
                s.tau_max[:], h, s.viscous[:], tau_op[:], s.held[:], s.sat[:], dof_damping,
                qfrc_applied,
            )  # fmt: skip
            step2(ctx)
            servo_torque(qvel, s.kv[:], s.held[:], s.sat[:], tau_sum[:])
        for i in range(nj):
            tau[i] = tau_sum[i] / n
    step1(ctx)
    truth_fn(object_velocity, ctx, ws, tcp_pos, tcp_mat, sensor_pos, sensor_mat)
    return check_state(qpos, qvel, s.dq_max[:])


@njit(cache=True)
def period(
    fn: np.ndarray,
    ma: int,
    da: int,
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
    """:func:`period_with` through MuJoCo's C functions (``fn``: their addresses,
    :func:`function_table`; ``ma``/``da``: the mjModel/mjData addresses)."""
    return period_with(
        _c_step1, _c_step2, _c_apply_ft, _c_object_velocity, truth_with, (fn, ma, da), h,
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
