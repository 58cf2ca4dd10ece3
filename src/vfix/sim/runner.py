"""Fixed-step closed-loop runner: plant ↔ controller ↔ simulated operator at the control period.

One iteration k (t_k = k · dt):

1. ``meas = plant.measure()`` (q, q̇, F/T reading at t_k);
2. ``u = controller.step_sensor(meas.q, meas.dq, meas.wrench_sensor, t_k)`` (τ_d or q̇_ref,
   (6,)): ``step`` on the reading converted to world axes about the TCP
   (``robot.wrench_sensor_to_world_tcp``, or the law's own compiled conversion), logged from
   ``controller.last_wrench``;
3. ``w_op = operator.wrench(t_k, p, R, v, ω)`` from the plant's TRUE TCP pose and twist;
4. ``plant.step(u, w_op)`` (one period, operator wrench held).

The controller is used only through the contract of :mod:`vfix.control.contract` (a duck-typed
one is adapted once at the start); the runner never looks at its class.

The sensor therefore sees the operator wrench of the previous period (one sample of latency,
as a real sampled sensor chain has). Row k of the log holds the values of iteration k, and
``tau`` the joint torque applied over [t_k, t_k + dt).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from vfix._validate import as_positive
from vfix.control.contract import as_controller
from vfix.errors import ConfigurationError, SimulationError, VfixError
from vfix.sim import _kernels
from vfix.sim.log import SimLog

__all__ = ["flat_telemetry", "run", "telemetry_columns"]

_F64 = np.dtype(np.float64)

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
    reset: bool = True,
    describe: bool = True,
) -> SimLog:
    """Simulate the closed loop for ``duration`` seconds at the plant's control period.

    The controller is reset with the plant's current state (``controller.reset(q, dq, t)``),
    the operator with ``operator.reset()`` (if it has one); the plant must have been reset.

    Args:
        plant: a :class:`vfix.sim.plant.MujocoPlant` (already ``reset``).
        controller: a :class:`vfix.control.contract.ControllerBase` (docs/architecture.md,
            "Controller contract"), or any object with ``command_mode``, ``reset(q, dq, t)``,
            ``step(q, dq, wrench, t) -> (6,)``, ``telemetry() -> dict`` and optional
            ``mode_names``, which is adapted once (:func:`~vfix.control.contract.as_controller`).
            The runner calls ``step_sensor`` with the raw F/T reading and logs ``last_wrench``;
            with ``telemetry_spec()`` not None it records ``telemetry_into`` rows, else the
            ``telemetry()`` dicts.
        operator: an operator (``wrench(t, p, R, v, omega) -> (6,)``) or None (no operator).
        duration: simulated time [s] (> 0); N = round(duration / dt) samples are recorded.
        robot: the :class:`vfix.robot.Robot` whose ``wrench_sensor_to_world_tcp`` converts the
            sensor reading for the controller.
        progress: optional callback receiving the completed fraction in (0, 1], called about
            100 times.
        telemetry: record ``controller.telemetry()`` every sample (the key ``'mode'`` goes to
            ``log.mode``, others to ``log.telemetry``).
        reset: reset the controller and the operator first (default). False continues a run
            from where the previous call left plant, controller and operator: a live loop
            (``vfix play``) calls ``run`` once per chunk of periods, and the chunks' logs
            joined by :meth:`~vfix.sim.log.SimLog.concatenate` equal one long run's.
        describe: put the plant's description (``plant.info()``: configuration, limits,
            servo gains) and the robot's file into ``log.meta``. A live loop's later chunks
            skip it (False): it costs about 1 ms per call, a fifth of a 5 ms chunk.

    Returns:
        The :class:`~vfix.sim.log.SimLog` of the run.

    Raises:
        ConfigurationError: bad duration, or ``controller.command_mode`` differs from the
            plant's.
        SimulationError: a non-finite or mis-shaped command, or a diverged plant. The exception
            carries the log of the samples completed before the failure as ``exc.log`` (also
            attached to other vfix errors raised by the controller or operator, and to an
            interrupt such as ``KeyboardInterrupt``). A numerical failure
            (``ArithmeticError``, ``LinAlgError``) in the loop is re-raised as this error.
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
    ctl = as_controller(controller, robot)
    mode = ctl.command_mode
    if mode != plant.command_mode:
        raise ConfigurationError(
            f"controller.command_mode {mode!r} does not match the plant's command mode "
            f"{plant.command_mode!r}",
            name="controller.command_mode",
            value=mode,
        )
    nj = int(plant.nq)  # the arm's joint count: q, dq, command and tau columns
    row = _kernels.log_row_dtype(nj)  # the per-sample record, written by _kernels.record_row
    try:
        rows = np.zeros(n, dtype=row)
        L_tau = np.zeros((n, nj))
        L_mode = np.zeros(n, dtype=np.int64)
    except MemoryError as exc:
        gib = n * (row.itemsize + (nj + 1) * 8) / 2**30
        raise ConfigurationError(
            f"a log of {n} samples (duration {dur:g} s at dt {dt:g} s) needs {gib:.1f} GiB, "
            "more than is available: shorten the duration or raise dt",
            name="duration",
            value=duration,
        ) from exc
    tm = _Telemetry(n)

    if reset:
        meas0 = plant.measure()
        try:
            ctl.reset(meas0.q, meas0.dq, meas0.t)
        except (ArithmeticError, np.linalg.LinAlgError) as exc:
            raise SimulationError(
                f"numerical failure in controller.reset at t={meas0.t:.6f} s: "
                f"{type(exc).__name__}: {exc} (a degenerate manifold or start pose?)"
            ) from exc
        if operator is not None and hasattr(operator, "reset"):
            operator.reset()
    op_wrench = operator.wrench if operator is not None else None
    zero6 = np.zeros(6)  # no operator: a zero wrench (task space, 6 whatever nj)
    cmd_shape = (nj,)
    # the controller converts the sensor reading (the manifold laws inside their compiled
    # sample, the contract's default with the robot model)
    step_sensor = ctl.step_sensor
    measure, plant_step = plant.measure, plant.step
    joint_torque = plant.joint_torque
    fill_truth, truth = _truth_source(plant)
    p, R, v, om = truth[0:3], truth[3:12].reshape(3, 3), truth[12:15], truth[15:18]
    tel = flat_telemetry(ctl, n) if telemetry else None
    ctrl_tm = ctl.telemetry if telemetry and tel is None else None
    tel_into, tel_rows = (tel[0], tel[1]) if tel is not None else (None, None)
    every = max(1, n // 100)
    asarray, float64 = np.asarray, np.float64
    record = _kernels.record_row
    wall0 = time.perf_counter()
    k = 0

    def partial(k_done: int) -> SimLog:
        return _make_log(
            rows, L_tau, L_mode, tm, tel, k_done, controller, ctl, plant, robot, wall0, describe
        )

    try:
        for k in range(n):
            meas = measure()
            t = meas.t
            cmd = step_sensor(meas.q, meas.dq, meas.wrench_sensor, t)
            w_ctrl = ctl.last_wrench
            if cmd.__class__ is not np.ndarray or cmd.dtype is not _F64 or cmd.shape != cmd_shape:
                cmd = asarray(cmd, dtype=float64)
                if cmd.shape != cmd_shape:
                    raise SimulationError(
                        f"controller returned a command of shape {cmd.shape} at t={t:.6f} s, "
                        f"expected {cmd_shape}"
                    )
            if fill_truth is not None:
                fill_truth()
            w_op = zero6 if op_wrench is None else op_wrench(t, p, R, v, om)
            if not record(
                rows, k, t, meas.q, meas.dq, p, R, v, om, w_op, w_ctrl, meas.wrench_sensor, cmd
            ):
                raise SimulationError(
                    f"controller returned a non-finite command at t={t:.6f} s: {cmd.tolist()}"
                )
            if tel_into is not None:
                tel_into(tel_rows[k])
            elif ctrl_tm is not None:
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
    except (ArithmeticError, np.linalg.LinAlgError) as exc:
        # a numerical failure inside the controller, operator or plant (division by zero,
        # overflow, a singular solve) is a failed simulation, reported as a vfix error
        err = SimulationError(
            f"numerical failure at sample {k} (t={k * dt:.6f} s): {type(exc).__name__}: {exc}"
        )
        err.log = partial(k)  # type: ignore[attr-defined]
        raise err from exc
    except BaseException as exc:
        # KeyboardInterrupt, SystemExit (SIGTERM handlers), bugs: keep the samples done so far
        try:
            exc.log = partial(k)  # type: ignore[attr-defined]
        except Exception:  # pragma: no cover - exceptions without attributes
            pass
        raise
    return partial(n)


def _truth_source(plant: Any) -> tuple[Callable[[], None] | None, np.ndarray]:
    """The plant's TCP truth as an (18,) vector [p, R row-major, v, ω] and how to refresh it.

    A plant with ``truth_vector()`` keeps that view current itself (no refresh: None); others
    are queried through ``truth_into`` or ``tcp_pose`` / ``tcp_velocity`` into a buffer. The
    vector is read-only either way (``MujocoPlant.truth_vector`` is), so the operators' kernels
    see one array type and compile once.
    """
    vector = getattr(plant, "truth_vector", None)
    if vector is not None:
        return None, vector()
    buf = np.zeros(18)
    p, R, v, om = buf[0:3], buf[3:12].reshape(3, 3), buf[12:15], buf[15:18]
    view = buf.view()
    view.flags.writeable = False
    into = getattr(plant, "truth_into", None)
    if into is not None:
        return (lambda: into(p, R, v, om)), view

    def fill() -> None:
        p[:], R[:] = plant.tcp_pose()
        v[:], om[:] = plant.tcp_velocity()

    return fill, view


def flat_telemetry(controller: Any, n: int) -> tuple[Any, np.ndarray, tuple] | None:
    """(``telemetry_into``, (n, m) rows, spec) if the controller has a fixed telemetry layout.

    The contract (:class:`vfix.control.contract.ControllerBase`): ``telemetry_spec()`` ->
    ((key, shape, kind), ...) with kind 'f', 'i' or 'b', fixed after ``reset``, or None (no
    fixed layout: the runner records ``telemetry()`` dicts); ``telemetry_into(out)`` writes the
    last sample's values flattened in spec order into a float64 row.
    """
    raw = controller.telemetry_spec()
    if raw is None:
        return None
    into = controller.telemetry_into
    spec = tuple((str(key), tuple(int(x) for x in shape), str(kind)) for key, shape, kind in raw)
    width = sum(math.prod(shape) for _key, shape, _kind in spec)
    return into, np.full((n, width), np.nan), spec


def telemetry_columns(
    tel_rows: np.ndarray, spec: tuple, n: int
) -> tuple[np.ndarray | None, dict[str, np.ndarray]]:
    """The log's telemetry arrays from the first ``n`` flat rows ``tel_rows`` (n, m) of
    ``telemetry_into`` in the layout ``spec`` ((key, shape, kind), ...): key -> (n, *shape)
    (kind 'b' as bool, 'i' as int64, 'f' copied), with ``mode`` returned apart ((n,) int64,
    or None if the spec has none). The real-time runner (:mod:`vfix.drivers.runner`) builds
    its log with it too."""
    columns: dict[str, np.ndarray] = {}
    mode = None
    offset = 0
    for key, shape, kind in spec:
        size = math.prod(shape)
        block = tel_rows[:n, offset : offset + size].reshape(n, *shape)
        offset += size
        if kind == "b":
            values = block != 0.0
        elif kind == "i":  # a row never written (a real-time run's fault sample) reads 0
            values = np.where(np.isnan(block), 0.0, block).astype(np.int64)
        else:
            values = block.copy()
        if key == "mode":
            mode = values.reshape(n).astype(np.int64)
        else:
            columns[key] = values
    return mode, columns


def _make_log(
    rows: np.ndarray,
    tau: np.ndarray,
    mode: np.ndarray,
    tm: _Telemetry,
    tel: tuple[Any, np.ndarray, tuple] | None,
    n: int,
    controller: Any,
    ctl: Any,
    plant: Any,
    robot: Any,
    wall0: float,
    describe: bool = True,
) -> SimLog:
    names = [str(s) for s in ctl.mode_names or []]
    info = plant.info() if describe and hasattr(plant, "info") else {}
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
    # the record's fields are named as the log's arrays (_kernels.log_row_dtype)
    r = rows[:n]
    core = {name: r[name].copy() for name in rows.dtype.names}
    core["tau"] = tau[:n].copy()
    core["mode"] = mode[:n].copy()
    telemetry = {k: v[:n] for k, v in tm.arrays.items()}
    if tel is not None:
        _into, tel_rows, spec = tel
        mode_col, columns = telemetry_columns(tel_rows, spec, n)
        telemetry.update(columns)
        if mode_col is not None:
            core["mode"] = mode_col
    _log.debug("run finished: %d samples in %.3f s wall", n, wall)
    return SimLog(**core, mode_names=names, telemetry=telemetry, meta=meta)
