"""The real-time runner: a controller against a :class:`~vfix.drivers.contract.RobotInterface`.

One period k (the robot paces it: :meth:`~vfix.drivers.contract.RobotInterface.wait_and_read`
blocks until it starts)::

    iface.wait_and_read(reading)                     q, q̇, wrench at t_k
    missed_k = period_index_k − period_index_{k−1} − 1   (from the wall clock if no index)
    safety.check(reading)                            stale wrench, joint limits, workspace box
    cmd = controller.step(q, q̇, wrench, t_k)          (step_sensor for a sensor_wrench robot)
    safety.limit(cmd)                                velocity / acceleration / torque-rate limits
    iface.write(cmd)                                 (never in a dry run)
    log row k (preallocated)

The controller step is the same compiled step ``vfix run`` calls (the contract's
``step``/``step_sensor``, with ``telemetry_into`` for the log row). The buffers are allocated
before the loop; the garbage collector is frozen (``gc.freeze``) and disabled in the loop and
restored after; the process may be pinned to a CPU (``os.sched_setaffinity``) and put under
``SCHED_FIFO`` (``os.sched_setscheduler``) where the OS permits — where it does not, the
run's ``realtime.json`` says so under ``"os"`` and the run goes on.

Deadline monitor: missed periods are counted per period and in total; ``max_missed_in_a_row``
consecutive misses (default: 20 ms of periods, libfranka's 20 at 1 kHz, 10 at 500 Hz) stop the
run. A fault — that streak, a safety-layer fault, the link dropping (an exception from
``wait_and_read`` or ``write``) — calls ``iface.safe_stop()`` in the same period, before any
further command, and ends the loop; it is recorded under ``"faults"`` of ``realtime.json``
and in the log's ``meta["driver_faults"]``. A fault of the controller's own checks is the
safety supervisor's (it is always on, :mod:`vfix.drivers.safety`): its latched fallback
command is what the runner writes.

Statistics (:func:`timing_stats`): period = time between consecutive wake-ups (returns of
``wait_and_read``), loop time = wake-up to the end of ``write``, each as p50/p99/p99.9/max
[µs], the missed periods, the longest streak and the overruns (loop time > period).

The log is a :class:`vfix.sim.log.SimLog` (``log.npz``, the format of ``vfix run``): row k
holds reading k, the command written at k, the measured joint torque and, for the simulated
robot, the plant's true TCP and the applied operator wrench; for a real robot the TCP pose
and twist come from the controller's robot model (forward kinematics of the logged q, q̇,
computed after the loop) and ``wrench_true`` is NaN.
"""

from __future__ import annotations

import gc
import logging
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vfix.control.contract import as_controller
from vfix.drivers.contract import CommandKind, RobotInterface, RobotReading
from vfix.errors import ConfigurationError, DriverError
from vfix.sim.log import SimLog
from vfix.sim.runner import flat_telemetry, telemetry_columns

__all__ = [
    "RealtimeConfig",
    "RealtimeResult",
    "default_missed_limit",
    "run_realtime",
    "timing_stats",
]

_log = logging.getLogger(__name__)

PERCENTILES = (50.0, 99.0, 99.9)
"""The percentiles of :func:`timing_stats` (p50, p99, p99.9), plus the maximum."""


WARM_UP_SAMPLES = 25
"""Controller samples computed (never commanded) on the first reading before the clock starts,
then reset: they load the machine code of the step and of what runs every few samples."""


def default_missed_limit(period: float) -> int:
    """Consecutive missed periods that stop a run: 20 ms worth (libfranka aborts after 20 at
    1 kHz; 10 at UR's 500 Hz), at least 1."""
    return max(1, round(0.020 / float(period)))


@dataclass
class RealtimeConfig:
    """How the runner treats the OS and deadlines.

    Attributes:
        max_missed_in_a_row: consecutive missed periods that stop the run (None:
            :func:`default_missed_limit` of the period).
        cpu: pin the process to this CPU (``os.sched_setaffinity``), or None.
        fifo_priority: run under ``SCHED_FIFO`` at this priority (1–99), or None.
        freeze_gc: freeze and disable the garbage collector in the loop (default True).
        clock: the wall clock [s] of the statistics (default ``time.perf_counter``).
    """

    max_missed_in_a_row: int | None = None
    cpu: int | None = None
    fifo_priority: int | None = None
    freeze_gc: bool = True
    clock: Callable[[], float] = time.perf_counter

    def __post_init__(self) -> None:
        m = self.max_missed_in_a_row
        if m is not None and (isinstance(m, bool) or not isinstance(m, int) or m < 1):
            raise ConfigurationError(
                f"max_missed_in_a_row must be an integer >= 1, got {m!r}",
                name="max_missed_in_a_row",
                value=m,
            )
        p = self.fifo_priority
        if p is not None and (isinstance(p, bool) or not isinstance(p, int) or not 1 <= p <= 99):
            raise ConfigurationError(
                f"fifo_priority must be an integer in 1..99, got {p!r}",
                name="fifo_priority",
                value=p,
            )


@dataclass
class RealtimeResult:
    """What :func:`run_realtime` returns.

    Attributes:
        log: the run's :class:`~vfix.sim.log.SimLog` (the samples done).
        realtime: the ``realtime.json`` content (statistics, OS settings, faults).
        status: ``"ok"`` (ran its duration), ``"stopped"`` (a fault stopped it safely).
        faults: the driver faults (``{"kind", "sample", "time", "message"}``).
    """

    log: SimLog
    realtime: dict[str, Any]
    status: str
    faults: list[dict[str, Any]] = field(default_factory=list)

    @property
    def reason(self) -> str:
        """The first fault's message ('' if none)."""
        return str(self.faults[0]["message"]) if self.faults else ""


# ----------------------------------------------------------------------------- statistics
def _summary_us(values: np.ndarray) -> dict[str, float | None]:
    if values.size == 0:
        return {"p50": None, "p99": None, "p99_9": None, "max": None, "mean": None}
    us = values * 1e6
    p50, p99, p999 = np.percentile(us, PERCENTILES)
    return {
        "p50": float(p50),
        "p99": float(p99),
        "p99_9": float(p999),
        "max": float(us.max()),
        "mean": float(us.mean()),
    }


def timing_stats(
    period: float, wake: np.ndarray, done: np.ndarray, missed: np.ndarray
) -> dict[str, Any]:
    """Period and loop-time statistics of a run.

    Args:
        period: the nominal period [s].
        wake: (N,) wall time of each return of ``wait_and_read`` [s].
        done: (N,) wall time of the end of each period's work (after ``write``) [s].
        missed: (N,) missed periods detected at each reading (>= 0).

    Returns:
        ``{"period_s", "samples", "period_us": {p50, p99, p99_9, max, mean}, "loop_us":
        {...}, "missed_periods", "missed_max_in_a_row", "overruns"}``: the period is
        ``diff(wake)`` (N − 1 values), the loop time ``done − wake``; an overrun is a loop
        time above the period; the longest streak adds up the misses of consecutive
        readings that each saw at least one.
    """
    wake = np.asarray(wake, dtype=np.float64)
    done = np.asarray(done, dtype=np.float64)
    missed = np.asarray(missed, dtype=np.int64)
    loop = done - wake
    streak = longest = 0
    for m in missed:
        streak = streak + int(m) if m > 0 else 0
        longest = max(longest, streak)
    return {
        "period_s": float(period),
        "samples": int(wake.size),
        "period_us": _summary_us(np.diff(wake)),
        "loop_us": _summary_us(loop),
        "missed_periods": int(missed.sum()),
        "missed_max_in_a_row": int(longest),
        "overruns": int(np.count_nonzero(loop > period)),
    }


# ----------------------------------------------------------------------------- the OS
class _RealtimeEnv:
    """Pinning, SCHED_FIFO and the frozen GC for the loop; restores all of it on exit."""

    def __init__(self, config: RealtimeConfig) -> None:
        self.config = config
        self.notes: dict[str, Any] = {}
        self._affinity: set[int] | None = None
        self._policy: tuple[int, Any] | None = None
        self._gc_was_enabled = False

    def __enter__(self) -> _RealtimeEnv:
        cfg = self.config
        notes = self.notes
        if cfg.cpu is not None:
            try:
                self._affinity = set(os.sched_getaffinity(0))
                os.sched_setaffinity(0, {int(cfg.cpu)})
                notes["cpu_pinning"] = f"pinned to CPU {int(cfg.cpu)}"
            except (AttributeError, OSError, ValueError) as exc:
                self._affinity = None
                notes["cpu_pinning"] = f"not permitted here ({_why(exc)}); not pinned"
        else:
            notes["cpu_pinning"] = "off"
        if cfg.fifo_priority is not None:
            try:
                self._policy = (os.sched_getscheduler(0), os.sched_getparam(0))
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(cfg.fifo_priority))
                notes["sched_fifo"] = f"SCHED_FIFO priority {cfg.fifo_priority}"
            except (AttributeError, OSError) as exc:
                self._policy = None
                notes["sched_fifo"] = f"not permitted here ({_why(exc)}); SCHED_OTHER"
        else:
            notes["sched_fifo"] = "off"
        for key in ("cpu_pinning", "sched_fifo"):
            if "not permitted" in str(notes[key]):
                _log.warning("real-time runner: %s %s", key.replace("_", " "), notes[key])
        if cfg.freeze_gc:
            gc.collect()
            gc.freeze()
            self._gc_was_enabled = gc.isenabled()
            gc.disable()
            notes["gc"] = "frozen and disabled in the loop"
        else:
            notes["gc"] = "on"
        return self

    def __exit__(self, *exc: object) -> None:
        if self.config.freeze_gc:
            if self._gc_was_enabled:
                gc.enable()
            gc.unfreeze()
        if self._policy is not None:
            try:
                os.sched_setscheduler(0, self._policy[0], self._policy[1])
            except OSError:  # pragma: no cover - we could set it, we can reset it
                pass
        if self._affinity is not None:
            try:
                os.sched_setaffinity(0, self._affinity)
            except OSError:  # pragma: no cover
                pass


def _why(exc: BaseException) -> str:
    if isinstance(exc, PermissionError):
        return "EPERM: needs CAP_SYS_NICE or an rtprio limit"
    return f"{type(exc).__name__}: {exc}"


# ----------------------------------------------------------------------------- the loop
def run_realtime(
    iface: RobotInterface,
    controller: Any,
    duration: float,
    *,
    robot: Any,
    safety: Any = None,
    config: RealtimeConfig | None = None,
    dry_run: bool = False,
    on_sample: Callable[[int, RobotReading, np.ndarray], None] | None = None,
    every: int | None = None,
) -> RealtimeResult:
    """Run ``controller`` on the connected ``iface`` for ``duration`` seconds (module docstring).

    Args:
        iface: a connected :class:`~vfix.drivers.contract.RobotInterface`; the runner calls
            ``start`` (not in a dry run), ``wait_and_read``, ``write``, ``safe_stop``; it
            does not close it.
        controller: a controller of the contract (:mod:`vfix.control.contract`); its
            ``command_mode`` selects the command kind. Reset at the first reading.
        duration: run time [s] (> 0): N = round(duration / period) periods.
        robot: the controller's :class:`vfix.robot.Robot` model (the log's TCP for a real
            robot; the default sensor conversion of duck-typed controllers).
        safety: a :class:`vfix.drivers.safety.SafetyLayer` (``reset(reading)``,
            ``check(reading) -> str | None``, ``limit(cmd)``), or None.
        config: :class:`RealtimeConfig` (default: defaults).
        dry_run: read and compute, never ``start`` nor ``write``.
        on_sample: called every ``every`` periods with (k, reading, command) (the dry run's
            printout); outside the timed part of the period.
        every: the period count between ``on_sample`` calls (default: 0.5 s of periods).

    Returns:
        The :class:`RealtimeResult` (log, realtime.json content, status, faults).

    Raises:
        ConfigurationError: bad duration, or a command kind the robot does not take.
        DriverError: the first reading failed (nothing was commanded).
        BaseException: an interrupt or a bug in the loop, after ``safe_stop``; the exception
            carries the samples done as ``exc.log`` and the statistics as ``exc.realtime``.
    """
    cfg = RealtimeConfig() if config is None else config
    period = float(iface.period)
    if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > 0):
        raise ConfigurationError(
            f"duration must be a finite number > 0 [s], got {duration!r}",
            name="duration",
            value=duration,
        )
    N = max(1, round(float(duration) / period))
    ctl = as_controller(controller, robot)
    kind = CommandKind.of(ctl.command_mode)
    if kind not in iface.command_kinds:
        raise ConfigurationError(
            f"the controller commands {kind.value} but the robot {iface.name!r} takes "
            f"{[k.value for k in iface.command_kinds]}",
            name="command_mode",
            value=kind.value,
        )
    limit = cfg.max_missed_in_a_row or default_missed_limit(period)
    n = int(iface.n_joints)
    clock = cfg.clock

    # ---- preallocated buffers
    reading = RobotReading.zeros(n)
    L_t = np.zeros(N)
    L_q, L_dq, L_cmd, L_tau = (np.full((N, n), np.nan) for _ in range(4))
    L_w, L_ws, L_wt = (np.full((N, 6), np.nan) for _ in range(3))
    L_truth = np.full((N, 18), np.nan)
    L_wake, L_done = np.zeros(N), np.zeros(N)
    L_missed = np.zeros(N, dtype=np.int64)

    # ---- the first reading: the controller starts at the measured state
    iface.wait_and_read(reading)
    sensor = bool(iface.sensor_wrench)
    step = ctl.step_sensor if sensor else ctl.step
    wvec = reading.wrench_sensor if sensor else reading.wrench
    q0, dq0, t0 = reading.q.copy(), reading.dq.copy(), float(reading.t)
    # warm-up samples on the first reading, not commanded, then the reset again: the first
    # call of a compiled step loads its machine code (~70 ms), and so does the first call of
    # what runs every m samples (the supervisor's observer every 10): none of it may fall
    # into a real-time period
    ctl.reset(q0, dq0, t0)
    tel = flat_telemetry(ctl, N)
    w0 = wvec.copy()
    logging.disable(logging.WARNING)  # a frozen reading may trip the supervisor: not news
    try:
        for i in range(WARM_UP_SAMPLES):
            step(q0, dq0, w0, t0 + i * period)
            if tel is not None:
                tel[0](tel[1][0])
    finally:
        logging.disable(logging.NOTSET)
    ctl.reset(q0, dq0, t0)
    if safety is not None:
        safety.reset(reading)
    tel_into, tel_rows = (tel[0], tel[1]) if tel is not None else (None, None)
    truth_fn = getattr(iface, "truth_vector", None)
    truth = truth_fn() if truth_fn is not None else None
    applied = getattr(iface, "applied_wrench", None)
    applied_tau = getattr(iface, "applied_torque", None)
    q, dq, w_meas = reading.q, reading.dq, reading.wrench
    check = safety.check if safety is not None else None
    limit_cmd = safety.limit if safety is not None else None
    write = None if dry_run else iface.write
    read = iface.wait_and_read
    every = max(1, round(0.5 / period)) if every is None else max(1, int(every))
    faults: list[dict[str, Any]] = []
    streak = 0
    k = 0
    last_index = int(reading.period_index)
    last_wake = clock()
    env = _RealtimeEnv(cfg)

    def fault(kind_: str, message: str) -> None:
        faults.append(
            {"kind": kind_, "sample": int(k), "time": float(reading.t), "message": message}
        )
        _log.warning("real-time runner: %s at sample %d: %s -> safe stop", kind_, k, message)
        try:
            iface.safe_stop()
        except Exception as exc:  # the stop must not mask the fault
            faults.append({"kind": "safe_stop_failed", "sample": int(k), "message": str(exc)})

    done = 0
    try:
        with env:
            if not dry_run:
                iface.start(kind)  # the schedule starts now: after the GC's collection
            for k in range(N):
                try:
                    read(reading)
                except DriverError as exc:
                    fault(type(exc).__name__, str(exc))
                    break
                wake = clock()
                index = reading.period_index
                if index >= 0 and last_index >= 0:
                    missed = index - last_index - 1
                elif k:
                    missed = round((wake - last_wake) / period) - 1
                else:
                    missed = 0
                missed = missed if missed > 0 else 0
                last_index, last_wake = index, wake
                L_missed[k] = missed
                streak = streak + missed if missed else 0
                L_t[k] = reading.t
                L_q[k] = q
                L_dq[k] = dq
                L_ws[k] = reading.wrench_sensor
                L_tau[k] = reading.tau
                if truth is not None:
                    L_truth[k] = truth
                L_wake[k] = wake
                if streak >= limit:
                    fault(
                        "DeadlineMissed",
                        f"{streak} periods missed in a row (limit {limit} at {period * 1e3:g} ms)",
                    )
                    L_done[k] = clock()
                    done = k + 1
                    break
                if check is not None:
                    why = check(reading)
                    if why is not None:
                        fault(why[0], why[1])
                        L_done[k] = clock()
                        done = k + 1
                        break
                cmd = step(q, dq, wvec, reading.t)
                if limit_cmd is not None:
                    cmd = limit_cmd(cmd)
                if write is not None:
                    try:
                        write(cmd)
                    except DriverError as exc:
                        fault(type(exc).__name__, str(exc))
                        L_done[k] = clock()
                        done = k + 1
                        break
                L_done[k] = clock()
                L_cmd[k] = cmd
                L_w[k] = ctl.last_wrench if sensor else w_meas
                if applied is not None:
                    L_wt[k] = applied
                if applied_tau is not None:
                    L_tau[k] = applied_tau
                if tel_into is not None:
                    tel_into(tel_rows[k])
                done = k + 1
                if on_sample is not None and k % every == 0:
                    on_sample(k, reading, cmd)
    except BaseException as exc:
        # an interrupt, a controller error, a bug: stop the robot first, then report
        try:
            iface.safe_stop()
        finally:
            rt = _realtime_json(iface, cfg, env, period, limit, L_wake, L_done, L_missed, done)
            rt["faults"] = [
                *faults,
                {"kind": type(exc).__name__, "sample": int(k), "message": str(exc)[:300]},
            ]
            try:
                exc.log = _make_log(  # type: ignore[attr-defined]
                    ctl, controller, robot, iface, rt, done, L_t, L_q, L_dq, L_truth, L_wt,
                    L_w, L_ws, L_cmd, L_tau, tel, dry_run, L_wake, L_done, L_missed,
                )  # fmt: skip
                exc.realtime = rt  # type: ignore[attr-defined]
            except Exception:  # pragma: no cover - keep the original exception
                pass
        raise
    if not faults and not dry_run:
        iface.safe_stop()  # the run's end: stop, as after a fault
    rt = _realtime_json(iface, cfg, env, period, limit, L_wake, L_done, L_missed, done)
    rt["faults"] = faults
    rt["status"] = "stopped" if faults else "ok"
    log = _make_log(
        ctl, controller, robot, iface, rt, done, L_t, L_q, L_dq, L_truth, L_wt, L_w, L_ws,
        L_cmd, L_tau, tel, dry_run, L_wake, L_done, L_missed,
    )  # fmt: skip
    return RealtimeResult(log=log, realtime=rt, status=rt["status"], faults=faults)


def _realtime_json(
    iface: RobotInterface,
    cfg: RealtimeConfig,
    env: _RealtimeEnv,
    period: float,
    limit: int,
    wake: np.ndarray,
    done_t: np.ndarray,
    missed: np.ndarray,
    done: int,
) -> dict[str, Any]:
    stats = timing_stats(period, wake[:done], done_t[:done], missed[:done])
    try:
        info = iface.info()
    except Exception as exc:  # pragma: no cover - a broken adapter's info
        info = {"name": iface.name, "error": str(exc)}
    return {
        "robot": info,
        **stats,
        "max_missed_in_a_row_limit": int(limit),
        "os": {
            **env.notes,
            "cpu_count": os.cpu_count(),
            "requested_cpu": cfg.cpu,
            "requested_fifo_priority": cfg.fifo_priority,
        },
        "missed_per_sample_nonzero": [
            [int(i), int(missed[i])] for i in np.flatnonzero(missed[:done])[:1000]
        ],
    }


def _make_log(
    ctl: Any,
    controller: Any,
    robot: Any,
    iface: RobotInterface,
    rt: dict[str, Any],
    n: int,
    L_t: np.ndarray,
    L_q: np.ndarray,
    L_dq: np.ndarray,
    L_truth: np.ndarray,
    L_wt: np.ndarray,
    L_w: np.ndarray,
    L_ws: np.ndarray,
    L_cmd: np.ndarray,
    L_tau: np.ndarray,
    tel: tuple[Any, np.ndarray, tuple] | None,
    dry_run: bool,
    L_wake: np.ndarray,
    L_done: np.ndarray,
    L_missed: np.ndarray,
) -> SimLog:
    """The :class:`SimLog` of the first ``n`` samples (module docstring)."""
    truth = L_truth[:n].copy()
    source = "plant" if n and np.isfinite(truth[:, 0]).all() else "model"
    if source == "model" and n and robot is not None:
        for i in range(n):  # after the loop: forward kinematics of the logged state
            if not np.all(np.isfinite(L_q[i])):
                continue
            p, R = robot.fk(L_q[i])
            J = np.asarray(robot.jacobian(L_q[i]))
            tw = J @ L_dq[i] if np.all(np.isfinite(L_dq[i])) else np.full(6, np.nan)
            truth[i, 0:3], truth[i, 3:12] = p, np.asarray(R).reshape(9)
            truth[i, 12:15], truth[i, 15:18] = tw[:3], tw[3:]
    mode = np.zeros(n, dtype=np.int64)
    telemetry: dict[str, np.ndarray] = {}
    if tel is not None:
        mode_col, telemetry = telemetry_columns(tel[1], tel[2], n)
        if mode_col is not None:
            mode = mode_col
    telemetry["rt_wake"] = L_wake[:n].copy()
    telemetry["rt_loop"] = L_done[:n] - L_wake[:n]
    telemetry["rt_missed"] = L_missed[:n].copy()
    meta = {
        "dt": float(iface.period),
        "samples": int(n),
        "command_mode": str(ctl.command_mode),
        "controller": type(controller).__name__,
        "robot_description": str(getattr(robot, "description_path", "")),
        "driver": str(iface.name),
        "hardware": bool(iface.hardware),
        "dry_run": bool(dry_run),
        "tcp_source": source,
        "driver_faults": list(rt.get("faults", [])),
        "realtime": {k: rt[k] for k in ("period_us", "loop_us", "missed_periods") if k in rt},
    }
    return SimLog(
        t=L_t[:n].copy(),
        q=L_q[:n].copy(),
        dq=L_dq[:n].copy(),
        p_tcp=truth[:, 0:3].copy(),
        R_tcp=truth[:, 3:12].reshape(n, 3, 3).copy(),
        v_tcp=truth[:, 12:15].copy(),
        omega_tcp=truth[:, 15:18].copy(),
        wrench_true=L_wt[:n].copy(),
        wrench_meas=L_w[:n].copy(),
        wrench_sensor=L_ws[:n].copy(),
        command=L_cmd[:n].copy(),
        tau=L_tau[:n].copy(),
        mode=mode,
        mode_names=[str(s) for s in ctl.mode_names or []],
        telemetry=telemetry,
        meta=meta,
    )
