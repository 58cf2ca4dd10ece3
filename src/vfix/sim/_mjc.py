"""One plant period in compiled code: MuJoCo's C API called from a numba kernel.

Why hand-written: a control period of the velocity-servo plant is ``mj_applyFT``, then per
substep the PI servo arithmetic, ``mj_step2`` and ``mj_step1``, then the truth queries
(``mj_objectVelocity``). Through the Python bindings that is ~10 Python-level calls and ~60
numba argument unboxings per period, which cost more than MuJoCo's own work on a 6-DOF arm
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

from vfix.geometry.primitives import nb_wrench_world_to_sensor
from vfix.sim._kernels import (
    check_state,
    servo_substep,
    servo_torque,
    torque_apply,
)

__all__ = ["FN_SIZE", "available", "function_table", "period"]

_log = logging.getLogger(__name__)

# slots of the function-address table passed to the kernel
FN_STEP1, FN_STEP2, FN_APPLYFT, FN_OBJVEL = 0, 1, 2, 3
FN_SIZE = 4
_NAMES = ("mj_step1", "mj_step2", "mj_applyFT", "mj_objectVelocity")

# integer parameters of ``period`` (``iparams``)
I_VELOCITY, I_SUBSTEPS, I_FEEDFORWARD, I_BODY, I_OBJTYPE, I_OBJID, I_FRESH = range(7)
I_SIZE = 7

# blocks of the plant's float workspace (6 entries each unless noted)
W_TAU_OP = 0
W_W_OP = 6
W_TAU = 12
W_TAU_SUM = 18
W_QVEL_REF = 24
W_INTEG = 30
W_HELD = 36
W_SAT = 42
W_KV = 48
W_KI = 54
W_TAU_MAX = 60
W_DQ_MAX = 66
W_VISCOUS = 72
W_TWIST = 78  # MuJoCo's [ω; v] of the TCP
W_P = 84  # TCP position (3,)
W_R = 87  # TCP orientation, row-major (9,)
W_V = 96  # TCP linear velocity (3,)
W_OMEGA = 99  # TCP angular velocity (3,)
W_WS = 102  # the operator wrench as the sensor sees it at the new pose (sensor axes)
W_SIZE = 108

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


# ---------------------------------------------------------------- the period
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
    """Advance one control period; returns the state check (−1: non-finite, else max |q̇|/q̇_max).

    ``ip`` holds the I_* integers, ``ws`` the plant's W_* workspace; MuJoCo arrays are the
    bindings' views of ``mjData``/``mjModel``. Afterwards ``ws`` holds the applied torque
    (W_TAU, mean over the substeps), the TCP truth (W_P, W_R, W_V, W_OMEGA) of the new state and
    the transmitted sensor wrench (W_WS,
    :func:`vfix.geometry.primitives.nb_wrench_world_to_sensor`), and ``mj_step1`` of the new
    state has run (the next period starts with ``mj_step2``).
    """
    for i in range(6):
        if not (math.isfinite(cmd[i]) and math.isfinite(w[i])):
            return -2.0
    if ip[I_FRESH] == 0:
        _call_md(fn[FN_STEP1], ma, da)
    tau_op = ws[W_TAU_OP : W_TAU_OP + 6]
    w_op = ws[W_W_OP : W_W_OP + 6]
    for i in range(6):
        w_op[i] = w[i]
        tau_op[i] = 0.0
    wp = w_op.ctypes.data
    _call_applyft(
        fn[FN_APPLYFT], ma, da, wp, wp + 24, tcp_pos.ctypes.data, ip[I_BODY], tau_op.ctypes.data
    )
    n = ip[I_SUBSTEPS]
    tau = ws[W_TAU : W_TAU + 6]
    tau_max = ws[W_TAU_MAX : W_TAU_MAX + 6]
    if ip[I_VELOCITY] == 0:
        torque_apply(cmd, tau_max, tau_op, tau, qfrc_applied)
        _call_md(fn[FN_STEP2], ma, da)
        for _ in range(n - 1):
            _call_md(fn[FN_STEP1], ma, da)
            _call_md(fn[FN_STEP2], ma, da)
    else:
        qvel_ref = ws[W_QVEL_REF : W_QVEL_REF + 6]
        integ = ws[W_INTEG : W_INTEG + 6]
        held = ws[W_HELD : W_HELD + 6]
        sat = ws[W_SAT : W_SAT + 6]
        kv = ws[W_KV : W_KV + 6]
        ki = ws[W_KI : W_KI + 6]
        viscous = ws[W_VISCOUS : W_VISCOUS + 6]
        tau_sum = ws[W_TAU_SUM : W_TAU_SUM + 6]
        use_ff = ip[I_FEEDFORWARD] != 0
        for i in range(6):
            qvel_ref[i] = cmd[i]
            tau_sum[i] = 0.0
        for s in range(n):
            if s > 0:
                _call_md(fn[FN_STEP1], ma, da)
            servo_substep(
                qvel, qvel_ref, integ, kv, ki, qfrc_bias, use_ff, tau_max, h, viscous, tau_op,
                held, sat, dof_damping, qfrc_applied,
            )  # fmt: skip
            _call_md(fn[FN_STEP2], ma, da)
            servo_torque(qvel, kv, held, sat, tau_sum)
        for i in range(6):
            tau[i] = tau_sum[i] / n
    _call_md(fn[FN_STEP1], ma, da)
    # truth of the new state (== MujocoPlant.truth_into)
    tw = ws[W_TWIST : W_TWIST + 6]
    _call_objvel(fn[FN_OBJVEL], ma, da, ip[I_OBJTYPE], ip[I_OBJID], tw.ctypes.data, 0)
    for j in range(3):
        ws[W_P + j] = tcp_pos[j]
        ws[W_V + j] = tw[3 + j]
        ws[W_OMEGA + j] = tw[j]
    for j in range(9):
        ws[W_R + j] = tcp_mat[j]
    nb_wrench_world_to_sensor(sensor_mat, sensor_pos, tcp_pos, w_op, ws[W_WS : W_WS + 6])
    return check_state(qpos, qvel, ws[W_DQ_MAX : W_DQ_MAX + 6])
