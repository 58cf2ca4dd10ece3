"""numba kernels of the simulated plant's substep loop (tiny arrays: no numpy overhead)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from vfix._jit import python_function

__all__ = [
    "RowLayout",
    "check_state",
    "record_row",
    "row_layout",
    "servo_substep",
    "servo_torque",
    "torque_apply",
]


@njit(cache=True)
def torque_apply(
    command: np.ndarray,
    tau_max: np.ndarray,
    tau_op: np.ndarray,
    tau_out: np.ndarray,
    qfrc_out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """τ = clip(command, ±τ_max); qfrc = τ + τ_op (operator generalized force)."""
    for i in range(command.shape[0]):
        u = command[i]
        if u > tau_max[i]:
            u = tau_max[i]
        elif u < -tau_max[i]:
            u = -tau_max[i]
        tau_out[i] = u
        qfrc_out[i] = u + tau_op[i]


@njit(cache=True)
def servo_substep(
    qvel: np.ndarray,
    qvel_ref: np.ndarray,
    integ: np.ndarray,
    kv: np.ndarray,
    ki: np.ndarray,
    feedforward: np.ndarray,
    use_ff: bool,
    tau_max: np.ndarray,
    h: float,
    viscous: np.ndarray,
    tau_op: np.ndarray,
    held: np.ndarray,
    saturated: np.ndarray,
    damping_out: np.ndarray,
    qfrc_out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Set up one substep of the PI joint-velocity servo (before ``mj_step2``).

    τ = ff + k_v (q̇_ref − q̇) + k_i z. Unsaturated joints get the explicit part
    ff + k_v q̇_ref + k_i z as applied force and −k_v q̇ as extra joint damping, which MuJoCo's
    implicit integrators treat implicitly (unconditionally stable velocity feedback). A joint whose
    estimate at the current q̇ exceeds ±τ_max gets the clipped torque explicitly (no extra
    damping). z += (q̇_ref − q̇) h before use, except in saturation when it would wind up further
    (conditional-integration anti-windup). A damping change is compensated in the applied
    force, because qfrc_passive of the substep still holds the old damping. ``held`` receives
    the explicit part (or the clipped torque), ``saturated`` 1.0/0.0 per joint.
    """
    for i in range(qvel.shape[0]):
        damping_old = damping_out[i]
        e = qvel_ref[i] - qvel[i]
        z = integ[i] + e * h  # integrate first (symplectic-Euler-like: less phase lag)
        u = kv[i] * qvel_ref[i] + ki[i] * z
        if use_ff:
            u += feedforward[i]
        est = u - kv[i] * qvel[i]
        if est > tau_max[i]:
            held[i] = tau_max[i]
            saturated[i] = 1.0
            damping_out[i] = viscous[i]
            if e < 0.0:
                integ[i] = z
        elif est < -tau_max[i]:
            held[i] = -tau_max[i]
            saturated[i] = 1.0
            damping_out[i] = viscous[i]
            if e > 0.0:
                integ[i] = z
        else:
            held[i] = u
            saturated[i] = 0.0
            damping_out[i] = viscous[i] + kv[i]
            integ[i] = z
        # qfrc_passive of this substep was computed (mj_step1) with the old damping: correct
        qfrc_out[i] = held[i] + tau_op[i] - (damping_out[i] - damping_old) * qvel[i]


@njit(cache=True)
def servo_torque(
    qvel_new: np.ndarray,
    kv: np.ndarray,
    held: np.ndarray,
    saturated: np.ndarray,
    tau_sum: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """After ``mj_step2``: add the servo torque of the substep, held − k_v q̇_{k+1}, to tau_sum."""
    for i in range(qvel_new.shape[0]):
        if saturated[i] > 0.0:
            tau_sum[i] += held[i]
        else:
            tau_sum[i] += held[i] - kv[i] * qvel_new[i]


@njit(cache=True)
def check_state(
    qpos: np.ndarray, qvel: np.ndarray, dq_max: np.ndarray
) -> float:  # pragma: no cover
    """Return −1 if qpos/qvel hold NaN/inf, else max_i |q̇_i| / q̇_max,i (0 if no limits)."""
    ratio = 0.0
    for i in range(qpos.shape[0]):
        if not (math.isfinite(qpos[i]) and math.isfinite(qvel[i])):
            return -1.0
        r = abs(qvel[i]) / dq_max[i]
        if r > ratio:
            ratio = r
    return ratio


WRENCH = 6  # a task-space wrench [f; m]
TRUTH = 18  # TCP truth: p (3), R row-major (9), v (3), ω (3)


class RowLayout(NamedTuple):
    """Columns of the runner's per-sample row for an arm of n joints (:func:`row_layout`)."""

    t: int
    q: int
    dq: int
    truth: int
    wrench_true: int
    wrench_meas: int
    wrench_sensor: int
    command: int
    size: int


@njit(cache=True, inline="always")
def _row_offsets(nj):  # pragma: no cover - compiled
    """(q, dq, truth, wrench_true, wrench_meas, wrench_sensor, command, size) columns."""
    q = 1
    dq = q + nj
    truth = dq + nj
    wt = truth + TRUTH
    wm = wt + WRENCH
    ws = wm + WRENCH
    cmd = ws + WRENCH
    return q, dq, truth, wt, wm, ws, cmd, cmd + nj


def row_layout(nj: int) -> RowLayout:
    """The runner's row layout for nj joints: t, q (n), q̇ (n), TCP truth (18), operator wrench
    (6), measured wrench (6), sensor reading (6), command (n)."""
    return RowLayout(0, *python_function(_row_offsets)(int(nj)))


@njit(cache=True)
def record_row(
    log: np.ndarray,
    k: int,
    t: float,
    q: np.ndarray,
    dq: np.ndarray,
    truth: np.ndarray,
    w_true: np.ndarray,
    w_meas: np.ndarray,
    w_sensor: np.ndarray,
    cmd: np.ndarray,
) -> bool:  # pragma: no cover - compiled
    """Write sample k into row k of the runner's (N, size) log; False if cmd is non-finite.

    Row layout (:func:`row_layout` of n = q.shape[0]): t, q (n), q̇ (n), TCP truth (18: p, R
    row-major, v, ω), operator wrench (6), measured wrench (6), sensor reading (6), command (n).
    """
    nj = q.shape[0]
    c_q, c_dq, c_truth, c_wt, c_wm, c_ws, c_cmd, _ = _row_offsets(nj)
    row = log[k]
    row[0] = t
    for i in range(nj):
        row[c_q + i] = q[i]
        row[c_dq + i] = dq[i]
        row[c_cmd + i] = cmd[i]
    for i in range(WRENCH):
        row[c_wt + i] = w_true[i]
        row[c_wm + i] = w_meas[i]
        row[c_ws + i] = w_sensor[i]
    for i in range(TRUTH):
        row[c_truth + i] = truth[i]
    ok = True
    for i in range(nj):
        if not math.isfinite(cmd[i]):
            ok = False
    return ok
