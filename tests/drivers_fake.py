"""A fake RobotInterface for the driver tests (no robot, no wall clock): it replays a script.

Every call is recorded in ``calls`` as ``(name, period)``; ``gaps[k]`` periods elapse before
reading k (1: on time; m > 1: m − 1 missed); ``raise_at[k]`` is raised by reading k;
``wrench_age[k]``, ``q_at[k]`` override the reading's wrench age and q. The clock the runner is
given (:meth:`FakeRobot.clock`) is the fake's own period counter, so no test depends on time.
"""

from __future__ import annotations

import gc

import numpy as np

from vfix.control.contract import ControllerBase
from vfix.drivers.contract import CommandKind, JointLimits, RobotInterface, RobotReading


class FakeRobot(RobotInterface):
    name = "fake"
    hardware = True
    command_kinds = (CommandKind.VELOCITY, CommandKind.TORQUE)

    def __init__(self, n=6, period=0.001, gaps=None, raise_at=None, wrench_age=None, q_at=None,
                 q0=None, wrench=None):  # fmt: skip
        self._n, self._period = n, period
        self.gaps = dict(gaps or {})
        self.raise_at = dict(raise_at or {})
        self.wrench_age = dict(wrench_age or {})
        self.q_at = dict(q_at or {})
        self.q0 = np.zeros(n) if q0 is None else np.asarray(q0, dtype=float)
        self.wrench = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
        self.calls: list[tuple[str, int]] = []
        self.index = 0  # the robot's period counter
        self.reads = 0  # readings since start (the script's k)
        self.started = False
        self.gc_enabled_in_loop: list[bool] = []
        self.written: list[np.ndarray] = []

    @property
    def n_joints(self):
        return self._n

    @property
    def period(self):
        return self._period

    def clock(self) -> float:
        return self.index * self._period

    def joint_limits(self):
        return JointLimits(q_min=[-3.0] * self._n, q_max=[3.0] * self._n, dq_max=2.0,
                           tau_max=50.0, source="robot")  # fmt: skip

    def connect(self):
        self.calls.append(("connect", self.index))

    def start(self, kind):
        self._command_kind = kind
        self.started = True
        self.reads = 0
        self.calls.append(("start", self.index))

    def wait_and_read(self, reading: RobotReading):
        if not self.started:  # the readings before start (the runner's first one)
            self.calls.append(("read_before_start", self.index))
            reading.q[:] = self.q0
            reading.dq[:] = 0.0
            reading.wrench[:] = self.wrench
            reading.t = self.index * self._period
            reading.period_index = self.index
            return
        k = self.reads
        self.reads += 1
        self.index += self.gaps.get(k, 1)
        self.calls.append(("read", k))
        self.gc_enabled_in_loop.append(gc.isenabled())
        if k in self.raise_at:
            raise self.raise_at[k]
        reading.q[:] = self.q_at.get(k, self.q0)
        reading.dq[:] = 0.0
        reading.wrench[:] = self.wrench
        reading.t = self.index * self._period
        reading.wrench_age = self.wrench_age.get(k, 0.0)
        reading.period_index = self.index

    def write(self, command):
        self.calls.append(("write", self.reads - 1))
        self.written.append(np.array(command))

    def safe_stop(self):
        self.calls.append(("safe_stop", self.reads - 1))

    def close(self):
        self.calls.append(("close", self.index))

    def count(self, name):
        return sum(1 for c, _ in self.calls if c == name)

    def first(self, name):
        return next(k for c, k in self.calls if c == name)


class Spring(ControllerBase):
    """q̇_ref = −q + wrench_x (velocity) or τ = −q (torque): a known command per reading."""

    def __init__(self, mode="velocity"):
        self.command_mode = mode
        self.robot = None
        self.resets = 0

    def reset(self, q, dq, t=0.0):
        self.resets += 1

    def step(self, q, dq, wrench, t):
        return -q + wrench[0]

    def telemetry(self):
        return {}
