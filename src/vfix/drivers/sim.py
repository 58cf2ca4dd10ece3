"""The MuJoCo plant in real time behind the robot-interface contract: rehearse a hardware run.

:class:`SimRobot` wraps a reset :class:`vfix.sim.plant.MujocoPlant` (and the scenario's
simulated operator) as a :class:`~vfix.drivers.contract.RobotInterface`. Period k starts at
the wall-clock deadline t₀ + k·dt (t₀: :meth:`SimRobot.start`); :meth:`SimRobot.wait_and_read`
waits for it with a hybrid wait — ``time.sleep`` until ``spin`` seconds before the deadline,
then a busy loop on ``time.perf_counter`` (``sleep`` alone overshoots by 50–100 µs on a
stock kernel) — and returns the plant's measurement; :meth:`SimRobot.write` steps the physics
over the period with the command and the operator's wrench (computed from the plant's true
TCP, as :func:`vfix.sim.run` does). A loop that comes back later than one whole period has
missed periods: the plant runs them with the last command held (what a real robot's drives
do), so simulated time stays wall time, and the reading's ``period_index`` jumps by the
number of periods missed (the runner counts them).

Command kind: the plant's (``[plant]`` of the scenario): torque for the dynamic laws (1 kHz
with the scenario's dt = 1 ms, Franka-like), velocity for the kinematic laws (through the
plant's velocity servo; a scenario built with dt = 2 ms runs UR-like at 500 Hz).

The wrench: the plant's F/T sensor model (noise, bias, filter) in sensor axes,
``sensor_wrench = True``: the runner hands the raw reading to the controller's
``step_sensor`` (its compiled conversion to world axes about the TCP), as ``vfix run`` does.

``realtime=False`` drops the pacing (as fast as it computes; never a missed period): the
logic of a real-time run without its timing, for tests.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from vfix.drivers.contract import CommandKind, JointLimits, RobotInterface, RobotReading
from vfix.errors import ConfigurationError, ConnectionLost, DriverError, VfixError

__all__ = ["WARM_UP_HORIZON", "SimRobot", "wait_until"]

WARM_UP_HORIZON = 120.0
"""Time span [s] of the operator's phases visited (not applied) before a run starts."""


def wait_until(
    deadline: float,
    spin: float,
    clock: Callable[[], float] = time.perf_counter,
    sleep: Callable[[float], None] = time.sleep,
) -> float:
    """Wait until ``clock() >= deadline`` [s]: sleep to ``spin`` s before it, then spin.

    Returns:
        The clock at return (>= ``deadline``; late by the OS's wake-up latency when the sleep
        overshoots past the spin window).
    """
    now = clock()
    remaining = deadline - now
    if remaining > spin:
        sleep(remaining - spin)
        now = clock()
    while now < deadline:
        now = clock()
    return now


class SimRobot(RobotInterface):
    """A :class:`vfix.sim.plant.MujocoPlant` paced to the wall clock (module docstring).

    Args:
        plant: a reset :class:`~vfix.sim.plant.MujocoPlant` (its ``dt`` is the period, its
            ``command_mode`` the one command kind).
        robot: the controller's :class:`vfix.robot.Robot` model (limits; g(q) and D(q) of the
            torque-mode safe stop).
        operator: the scenario's simulated operator (``wrench(t, p, R, v, ω) -> (6,)``) or
            None (no hand on the tool).
        realtime: pace to the wall clock (default); False: no pacing (tests).
        spin: busy-wait window before each deadline [s] (default 300 µs).
        max_catch_up: most periods a late loop runs with the held command at once (default:
            1 s of periods); beyond it the plant falls behind wall time.
        clock, sleep: the time source [s] and sleep (tests may inject).
    """

    name = "sim"
    hardware = False
    sensor_wrench = True

    def __init__(
        self,
        plant: Any,
        robot: Any,
        operator: Any = None,
        *,
        realtime: bool = True,
        spin: float = 3e-4,
        max_catch_up: int | None = None,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.plant = plant
        self.robot = robot
        self.operator = operator
        self.realtime = bool(realtime)
        if not (isinstance(spin, int | float) and 0.0 <= spin < 1.0):
            raise ConfigurationError(f"spin must be in [0, 1) s, got {spin!r}", name="spin")
        self.spin = float(spin)
        self._dt = float(plant.dt)
        self.max_catch_up = (
            max(1, round(1.0 / self._dt)) if max_catch_up is None else int(max_catch_up)
        )
        self.command_kinds = (CommandKind.of(plant.command_mode),)
        self._clock, self._sleep = clock, sleep
        n = int(plant.nq)
        self._cmd = np.zeros(n)
        self._zero6 = np.zeros(6)
        self._w_op = np.zeros(6)
        self._tau = np.zeros(n)
        self._truth = plant.truth_vector()
        t = self._truth
        self._p, self._R = t[0:3], t[3:12].reshape(3, 3)
        self._v, self._om = t[12:15], t[15:18]
        self._connected = False
        self._started = False
        self._stopped = False
        self._t0 = 0.0
        self._k = 0  # plant periods since start (or reads since connect, before start)
        self.catch_up_steps = 0
        """Periods the plant ran with the held command because the loop was late."""

    # ------------------------------------------------------------------ description
    @property
    def n_joints(self) -> int:
        return int(self.plant.nq)

    @property
    def period(self) -> float:
        return self._dt

    def joint_limits(self) -> JointLimits:
        """The limits of the plant's robot model (``source = "model"``)."""
        return JointLimits.of_robot(self.robot, source="model")

    def info(self) -> dict[str, object]:
        return {
            **super().info(),
            "realtime": self.realtime,
            "spin_s": self.spin,
            "command_mode": str(self.plant.command_mode),
            "catch_up_steps": int(self.catch_up_steps),
        }

    # ------------------------------------------------------------------ life cycle
    def connect(self) -> None:
        if self._connected:
            return
        self._connected = True
        self._stopped = False
        self._k = 0
        self._t0 = self._clock()
        self._warm_up()
        op = self.operator
        if op is not None and hasattr(op, "reset"):
            op.reset()

    def _warm_up(self) -> None:
        """One period of a just-reset plant, then the reset again: the first calls of the
        plant's compiled period, its sensor and the operator load their machine code (20–70 ms
        each), which must not fall into the first real-time period. A plant that has run
        already (t > 0) is not touched."""
        plant = self.plant
        if plant.t != 0.0:
            return
        q, dq = plant.q.copy(), plant.dq.copy()
        plant.measure()
        op = self.operator
        if op is not None:
            # an operator's phases (a push that starts at 0.1 s) load their code when they
            # begin: visit them all, every 5 ms of the horizon (then reset)
            try:
                for t in np.arange(0.0, WARM_UP_HORIZON, 0.005):
                    op.wrench(float(t), self._p, self._R, self._v, self._om)
            except VfixError:  # an operator that refuses the visit: warmed as far as it went
                pass
        plant.step(self._cmd, self._zero6)
        plant.joint_torque()
        plant.reset(q, dq)

    def start(self, kind: CommandKind) -> None:
        kind = CommandKind.of(kind)
        if kind not in self.command_kinds:
            raise ConfigurationError(
                f"the simulated plant takes {self.command_kinds[0].value} commands (its "
                f"command_mode), not {kind.value}",
                name="command_kind",
                value=kind.value,
            )
        self._require_connected()
        self._command_kind = kind
        self._started = True
        self._stopped = False
        self._k = 0
        self._t0 = self._clock()
        self._cmd[:] = 0.0

    def _require_connected(self) -> None:
        if not self._connected:
            raise ConnectionLost("the simulated robot is not connected (call connect())")

    def wait_and_read(self, reading: RobotReading) -> None:
        self._require_connected()
        if self.realtime:
            deadline = self._t0 + self._k * self._dt
            now = self._clock()
            if now < deadline:  # (a sleep that overshoots a whole period is a miss too)
                now = wait_until(deadline, self.spin, self._clock, self._sleep)
            late = int((now - deadline) / self._dt)
            if late >= 1 and self._started and not self._stopped:
                # the loop missed `late` periods: the drives ran them with the held command
                for _ in range(min(late, self.max_catch_up)):
                    self._step(self._cmd)
                self.catch_up_steps += min(late, self.max_catch_up)
                if late > self.max_catch_up:  # fell behind: restart the schedule from now
                    self._t0 = now - self._k * self._dt
            elif late >= 1 and not self._started:
                self._k += late  # a dry run's reads: count the periods that went by
        m = self.plant.measure()
        reading.q[:] = m.q
        reading.dq[:] = m.dq
        reading.wrench_sensor[:] = m.wrench_sensor
        reading.tau[:] = self.plant.joint_torque()
        reading.t = float(m.t)  # the plant's time: it does not move before start()
        reading.wrench_age = 0.0
        reading.period_index = self._k
        if not self._started:
            self._k += 1

    def _step(self, cmd: np.ndarray) -> None:
        op = self.operator
        if op is None:
            w = self._zero6
        else:
            w = op.wrench(self.plant.t, self._p, self._R, self._v, self._om)
        self._w_op[:] = w
        self.plant.step(cmd, w)
        self._tau[:] = self.plant.joint_torque()
        self._k += 1

    def write(self, command: np.ndarray) -> None:
        if not self._started:
            raise DriverError("SimRobot.write before start(): a dry run never commands")
        if self._stopped:
            raise DriverError("SimRobot.write after safe_stop()")
        self._cmd[:] = command
        self._step(self._cmd)

    def safe_stop(self) -> None:
        """Velocity mode: q̇_ref = 0 for one period (the servo brakes); torque mode: hold with
        damping, τ = g(q) − 20 diag(D(q)) q̇ for one period. Then no more commands."""
        if not (self._connected and self._started) or self._stopped:
            self._stopped = self._started
            return
        if self._command_kind is CommandKind.VELOCITY:
            self._cmd[:] = 0.0
        else:
            q, dq = self.plant.q, self.plant.dq
            D = np.asarray(self.robot.mass_matrix(q), dtype=np.float64)
            g = np.asarray(self.robot.gravity(q), dtype=np.float64)
            self._cmd[:] = g - 20.0 * np.diag(D) * dq
        try:
            self._step(self._cmd)
        finally:
            self._stopped = True

    def close(self) -> None:
        self._connected = False
        self._started = False

    # ------------------------------------------------------------------ what the log records
    def truth_vector(self) -> np.ndarray:
        """The plant's true TCP pose and twist (18,) (:meth:`vfix.sim.plant.MujocoPlant.
        truth_vector`), current after every period."""
        return self._truth

    @property
    def applied_torque(self) -> np.ndarray:
        """The plant's joint torque (n,) [N m] applied over the last period (a view the plant
        updates in place), what ``vfix run`` logs as ``tau``."""
        return self._tau

    @property
    def applied_wrench(self) -> np.ndarray:
        """The operator wrench (6,) applied over the last period (world axes, about the TCP)."""
        return self._w_op
