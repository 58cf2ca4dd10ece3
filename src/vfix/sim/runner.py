"""Fixed-step closed-loop runner: plant ↔ controller ↔ simulated operator at the control period.

One iteration k (t_k = k · dt):

1. ``meas = plant.measure()`` (q, q̇, F/T reading at t_k);
2. ``w = robot.wrench_sensor_to_world_tcp(meas.q, meas.wrench_sensor)`` (what the controller
   gets: world axes about the TCP);
3. ``u = controller.step(meas.q, meas.dq, w, t_k)`` (τ_d or q̇_ref, (6,));
4. ``w_op = operator.wrench(t_k, p, R, v, ω)`` from the plant's TRUE TCP pose and twist;
5. ``plant.step(u, w_op)`` (one period, operator wrench held).

The sensor therefore sees the operator wrench of the previous period (one sample of latency,
as a real sampled sensor chain has). Row k of the log holds the values of iteration k, and
``tau`` the joint torque applied over [t_k, t_k + dt).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from vfix._validate import as_positive
from vfix.errors import ConfigurationError, SimulationError, VfixError
from vfix.sim import _kernels
from vfix.sim.log import CORE_KEYS, SimLog

__all__ = ["run"]

_log = logging.getLogger(__name__)


class _Telemetry:
    """Preallocated per-key arrays for controller telemetry (keys may appear late)."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.arrays: dict[str, np.ndarray] = {}

    def record(self, k: int, values: dict[str, Any]) -> None:
        arrays = self.arrays
        for key, value in values.items():
            arr = arrays.get(key)
            if arr is None:
                arr = self._allocate(key, value)
            try:
                arr[k] = value
            except (ValueError, TypeError) as exc:
                raise SimulationError(
                    f"telemetry {key!r} changed shape or type at sample {k}: expected "
                    f"{arr.shape[1:]} of {arr.dtype}, got {np.shape(value)} ({value!r})"
                ) from exc

    def _allocate(self, key: str, value: Any) -> np.ndarray:
        a = np.asarray(value)
        if a.dtype == np.bool_:
            arr = np.zeros((self.n, *a.shape), dtype=np.bool_)
        elif np.issubdtype(a.dtype, np.integer):
            arr = np.zeros((self.n, *a.shape), dtype=np.int64)
        elif np.issubdtype(a.dtype, np.number):
            arr = np.full((self.n, *a.shape), np.nan)
        else:
            raise SimulationError(
                f"telemetry {key!r} must be numeric (float, int, bool or an array of them), "
                f"got {value!r}"
            )
        self.arrays[key] = arr
        return arr


def run(
    plant: Any,
    controller: Any,
    operator: Any,
    duration: float,
    *,
    robot: Any,
    progress: Callable[[float], None] | None = None,
    telemetry: bool = True,
) -> SimLog:
    """Simulate the closed loop for ``duration`` seconds at the plant's control period.

    The controller is reset with the plant's current state (``controller.reset(q, dq, t)``),
    the operator with ``operator.reset()`` (if it has one); the plant must have been reset.

    Args:
        plant: a :class:`vfix.sim.plant.MujocoPlant` (already ``reset``).
        controller: Controller protocol (docs/architecture.md): ``command_mode``,
            ``reset(q, dq, t)``, ``step(q, dq, wrench, t) -> (6,)``, ``telemetry() -> dict``,
            optional ``mode_names``.
        operator: an operator (``wrench(t, p, R, v, omega) -> (6,)``) or None (no operator).
        duration: simulated time [s] (> 0); N = round(duration / dt) samples are recorded.
        robot: the :class:`vfix.robot.Robot` whose ``wrench_sensor_to_world_tcp`` converts the
            sensor reading for the controller.
        progress: optional callback receiving the completed fraction in (0, 1], called about
            100 times.
        telemetry: record ``controller.telemetry()`` every sample (the key ``'mode'`` goes to
            ``log.mode``, others to ``log.telemetry``).

    Returns:
        The :class:`~vfix.sim.log.SimLog` of the run.

    Raises:
        ConfigurationError: bad duration, or ``controller.command_mode`` differs from the
            plant's.
        SimulationError: a non-finite or mis-shaped command, or a diverged plant. The exception
            carries the log of the samples completed before the failure as ``exc.log`` (also
            attached to other vfix errors raised by the controller or operator).
    """
    dur = as_positive(duration, "duration")
    dt = float(plant.dt)
    n = round(dur / dt)
    if n < 1:
        raise ConfigurationError(
            f"duration must cover at least one period dt={dt}, got {duration!r}",
            name="duration",
            value=duration,
        )
    mode = getattr(controller, "command_mode", None)
    if mode != plant.command_mode:
        raise ConfigurationError(
            f"controller.command_mode {mode!r} does not match the plant's command mode "
            f"{plant.command_mode!r}",
            name="controller.command_mode",
            value=mode,
        )
    logs = {key: np.zeros((n, *shape)) for key, shape in CORE_KEYS.items()}
    logs["mode"] = np.zeros(n, dtype=np.int64)
    tm = _Telemetry(n)
    L_t, L_q, L_dq = logs["t"], logs["q"], logs["dq"]
    L_p, L_R, L_v, L_w = logs["p_tcp"], logs["R_tcp"], logs["v_tcp"], logs["omega_tcp"]
    L_wt, L_wm, L_ws = logs["wrench_true"], logs["wrench_meas"], logs["wrench_sensor"]
    L_cmd, L_tau, L_mode = logs["command"], logs["tau"], logs["mode"]

    meas0 = plant.measure()
    controller.reset(meas0.q, meas0.dq, meas0.t)
    if operator is not None and hasattr(operator, "reset"):
        operator.reset()
    op_wrench = operator.wrench if operator is not None else None
    zero6 = np.zeros(6)
    convert = robot.wrench_sensor_to_world_tcp
    ctrl_step = controller.step
    ctrl_tm = controller.telemetry if telemetry else None
    measure, plant_step = plant.measure, plant.step
    joint_torque = plant.joint_torque
    truth = getattr(plant, "truth_into", None) or _truth_fallback(plant)
    every = max(1, n // 100)
    asarray, float64 = np.asarray, np.float64
    check_finite = _kernels.check_state
    inf6 = np.full(6, np.inf)
    wall0 = time.perf_counter()
    k = 0

    def partial(k_done: int) -> SimLog:
        return _make_log(logs, tm, k_done, controller, plant, robot, wall0)

    try:
        for k in range(n):
            meas = measure()
            t = meas.t
            w_ctrl = convert(meas.q, meas.wrench_sensor)
            cmd = asarray(ctrl_step(meas.q, meas.dq, w_ctrl, t), dtype=float64)
            if cmd.shape != (6,):
                raise SimulationError(
                    f"controller returned a command of shape {cmd.shape} at t={t:.6f} s, "
                    "expected (6,)"
                )
            if check_finite(cmd, cmd, inf6) < 0.0:
                raise SimulationError(
                    f"controller returned a non-finite command at t={t:.6f} s: {cmd.tolist()}"
                )
            p, R, v, om = L_p[k], L_R[k], L_v[k], L_w[k]
            truth(p, R, v, om)
            w_op = zero6 if op_wrench is None else op_wrench(t, p, R, v, om)
            L_t[k] = t
            L_q[k] = meas.q
            L_dq[k] = meas.dq
            L_wt[k] = w_op
            L_wm[k] = w_ctrl
            L_ws[k] = meas.wrench_sensor
            L_cmd[k] = cmd
            if ctrl_tm is not None:
                values = ctrl_tm()
                if values:
                    if "mode" in values:
                        values = dict(values)
                        L_mode[k] = int(values.pop("mode"))
                    tm.record(k, values)
            plant_step(cmd, w_op)
            L_tau[k] = joint_torque()
            if progress is not None and ((k + 1) % every == 0 or k + 1 == n):
                progress((k + 1) / n)
    except VfixError as exc:
        exc.log = partial(k)  # type: ignore[attr-defined]
        raise
    return partial(n)


def _truth_fallback(plant: Any) -> Callable[..., None]:
    """``truth_into`` for plants that only offer ``tcp_pose`` / ``tcp_velocity``."""

    def truth(p: np.ndarray, R: np.ndarray, v: np.ndarray, om: np.ndarray) -> None:
        p[:], R[:] = plant.tcp_pose()
        v[:], om[:] = plant.tcp_velocity()

    return truth


def _make_log(
    logs: dict[str, np.ndarray],
    tm: _Telemetry,
    n: int,
    controller: Any,
    plant: Any,
    robot: Any,
    wall0: float,
) -> SimLog:
    names = [str(s) for s in getattr(controller, "mode_names", None) or []]
    info = plant.info() if hasattr(plant, "info") else {}
    wall = time.perf_counter() - wall0
    meta = {
        "dt": float(plant.dt),
        "samples": int(n),
        "command_mode": str(plant.command_mode),
        "controller": type(controller).__name__,
        "plant": info,
        "robot_description": str(getattr(robot, "description_path", "")),
        "wall_time_s": wall,
        "realtime_factor": (n * float(plant.dt) / wall) if wall > 0 else None,
        "velocity_limit_violations": int(getattr(plant, "velocity_limit_violations", 0)),
        "max_velocity_ratio": float(getattr(plant, "max_velocity_ratio", 0.0)),
    }
    core = {k: v[:n] for k, v in logs.items()}
    tel = {k: v[:n] for k, v in tm.arrays.items()}
    _log.debug("run finished: %d samples in %.3f s wall", n, wall)
    return SimLog(**core, mode_names=names, telemetry=tel, meta=meta)
