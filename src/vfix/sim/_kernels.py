"""numba kernels of the simulated plant's substep loop (tiny arrays: no numpy overhead) and the
runner's per-sample log record (:func:`log_row_dtype`, written by :func:`record_row`)."""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from vfix.errors import ConfigurationError

__all__ = [
    "check_state",
    "log_row_dtype",
    "record_row",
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
_F8 = np.float64


@functools.cache
def log_row_dtype(nj: int) -> np.dtype:
    """The runner's per-sample record for an arm of ``nj`` joints (:func:`record_row` writes it).

    Fields (float64, world axes), named as the :class:`vfix.sim.log.SimLog` arrays the
    runner makes of them (``log.q`` is the ``q`` field of all samples): ``t`` [s]; ``q`` (nj,)
    [rad]; ``dq`` (nj,) [rad/s]; the plant's true TCP ``p_tcp`` (3,) [m], ``R_tcp`` (3, 3),
    ``v_tcp`` (3,) [m/s], ``omega_tcp`` (3,) [rad/s]; the operator wrench
    ``wrench_true`` (6,), the controller's measured wrench ``wrench_meas`` (6,) (world axes,
    about the TCP) and the raw sensor reading ``wrench_sensor`` (6,) [N, N m]; the command
    ``command`` (nj,) (τ_d [N m] or q̇_ref [rad/s]).

    Raises:
        ConfigurationError: ``nj`` < 1.
    """
    n = int(nj)
    if n < 1:
        raise ConfigurationError(f"nj must be at least 1, got {nj!r}", name="nj", value=nj)
    vec, v3, w6 = (n,), (3,), (WRENCH,)
    return np.dtype(
        [
            ("t", _F8),
            ("q", _F8, vec),
            ("dq", _F8, vec),
            ("p_tcp", _F8, v3),
            ("R_tcp", _F8, (3, 3)),
            ("v_tcp", _F8, v3),
            ("omega_tcp", _F8, v3),
            ("wrench_true", _F8, w6),
            ("wrench_meas", _F8, w6),
            ("wrench_sensor", _F8, w6),
            ("command", _F8, vec),
        ]
    )


@njit(cache=True)
def record_row(
    log: np.ndarray,
    k: int,
    t: float,
    q: np.ndarray,
    dq: np.ndarray,
    p: np.ndarray,
    R: np.ndarray,
    v: np.ndarray,
    omega: np.ndarray,
    w_true: np.ndarray,
    w_meas: np.ndarray,
    w_sensor: np.ndarray,
    cmd: np.ndarray,
) -> bool:  # pragma: no cover - compiled
    """Write sample ``k`` into record ``log[k]`` (``log``: (N,) of :func:`log_row_dtype` of
    n = q.shape[0]), field by field; False if ``cmd`` is non-finite.

    ``t`` [s], ``q``/``dq``/``cmd`` (n,), the true TCP ``p`` (3,), ``R`` (3, 3), ``v`` (3,),
    ``omega`` (3,), and the wrenches ``w_true`` (operator), ``w_meas`` (the controller's),
    ``w_sensor`` (the reading), (6,) each.
    """
    nj = q.shape[0]
    r = log[k]
    r.t = t
    for i in range(nj):
        r.q[i] = q[i]
        r.dq[i] = dq[i]
        r.command[i] = cmd[i]
    for j in range(3):
        r.p_tcp[j] = p[j]
        r.v_tcp[j] = v[j]
        r.omega_tcp[j] = omega[j]
        for c in range(3):
            r.R_tcp[j, c] = R[j, c]
    for i in range(WRENCH):
        r.wrench_true[i] = w_true[i]
        r.wrench_meas[i] = w_meas[i]
        r.wrench_sensor[i] = w_sensor[i]
    ok = True
    for i in range(nj):
        if not math.isfinite(cmd[i]):
            ok = False
    return ok
