"""A stand-in of ur_rtde's ``rtde_control`` and ``rtde_receive`` (NOT a UR robot).

``modules(arm)`` returns two module-like namespaces whose ``RTDEControlInterface`` and
``RTDEReceiveInterface`` talk to one :class:`FakeUR`: a 6-joint arm whose joints follow the
last ``speedJ`` target with its acceleration, on a virtual clock that ``waitPeriod`` advances
by one period (no sleeping). Faults are switched on with the arm's attributes.
"""

from __future__ import annotations

import datetime
import math
import types

import numpy as np


class FakeUR:
    """The shared state behind the two interfaces.

    Attributes (set them to inject faults):
        connected: False → ``isConnected()`` False and every call raises RuntimeError.
        refuse_connect: the constructors raise ur_rtde's "Could not connect" RuntimeError.
        freeze_stamp: the RTDE time stamp (and every value) stops updating (stale data).
        wrench_base: the TCP wrench getActualTCPForce reports (base axes, about the TCP).
        tcp_pose: getActualTCPPose (x, y, z, rx, ry, rz).
        safety_bits: getSafetyStatusBits (bit 2: protective stop → speedJ returns False).
        extra_delay: seconds the next waitPeriod overruns by (a late period).
        skip: RTDE packages the next period jumps over (its time stamp advances by 1 + skip
            periods: missed periods).
        drop_at_step: the link drops at the end of this period (``steps`` counts them).
        stop_clocks: the virtual clock at each ``speedStop`` (against the faulty read's).
    """

    def __init__(self, q0=None, frequency: float = 500.0) -> None:
        self.q = np.array(q0 if q0 is not None else [0.0, -1.2, 1.4, -1.8, -1.57, 0.0])
        self.dq = np.zeros(6)
        self.target = np.zeros(6)
        self.acc = 0.5
        self.dt = 1.0 / frequency
        self.clock = 0.0
        self.stamp = 0.0
        self.wrench_base = np.zeros(6)
        self.bias = np.zeros(6)
        self.tcp_pose = [0.4, 0.1, 0.3, 0.0, 0.0, 0.0]
        self.safety_bits = 1
        self.connected = True
        self.refuse_connect = False
        self.freeze_stamp = False
        self.extra_delay = 0.0
        self.skip = 0
        self.steps = 0
        self.drop_at_step: int | None = None
        self.stop_clocks: list[float] = []
        self.kicks = 0
        self.script_running = False
        self.calls: list[tuple] = []
        self.speedj: list[tuple[list[float], float, float]] = []

    def now(self) -> float:
        return self.clock

    def step(self) -> None:
        """One period: q̇ moves toward the target at ``acc`` (speedJ), q integrates."""
        self.steps += 1
        if self.steps == self.drop_at_step:
            self.connected = False
        periods = 1 + self.skip
        self.skip = 0
        self.clock += periods * self.dt + self.extra_delay
        self.extra_delay = 0.0
        if self.freeze_stamp:
            return
        for _ in range(periods):
            dmax = self.acc * self.dt
            self.dq += np.clip(self.target - self.dq, -dmax, dmax)
            self.q += self.dq * self.dt
            self.stamp += self.dt

    def check(self) -> None:
        if not self.connected:
            raise RuntimeError("RTDE: not connected (stand-in)")


def modules(arm: FakeUR) -> tuple[types.SimpleNamespace, types.SimpleNamespace]:
    """(rtde_control, rtde_receive) stand-ins bound to ``arm``."""

    def connect(hostname: str) -> None:
        if arm.refuse_connect:
            raise RuntimeError(f"Error: Could not connect to: {hostname} at 30004, verify the IP")

    class RTDEReceiveInterface:
        def __init__(
            self,
            hostname: str,
            frequency: float = -1.0,
            variables: list[str] | None = None,
            verbose: bool = False,
            use_upper_range_registers: bool = False,
            rt_priority: int = 0,
        ) -> None:
            connect(hostname)
            arm.calls.append(("RTDEReceiveInterface", hostname, frequency, rt_priority))

        def isConnected(self) -> bool:
            return arm.connected

        def initPeriod(self) -> datetime.timedelta:
            return datetime.timedelta(seconds=arm.now())

        def waitPeriod(self, t_start: datetime.timedelta) -> None:
            arm.step()

        def getActualQ(self) -> list[float]:
            arm.check()
            return arm.q.tolist()

        def getActualQd(self) -> list[float]:
            arm.check()
            return arm.dq.tolist()

        def getActualTCPForce(self) -> list[float]:
            arm.check()
            return (arm.wrench_base - arm.bias).tolist()

        def getActualTCPPose(self) -> list[float]:
            arm.check()
            return list(arm.tcp_pose)

        def getTimestamp(self) -> float:
            arm.check()
            return arm.stamp

        def getSafetyStatusBits(self) -> int:
            arm.check()
            return arm.safety_bits

        def disconnect(self) -> None:
            arm.calls.append(("receive.disconnect",))

    class RTDEControlInterface:
        FLAG_UPLOAD_SCRIPT = 1

        def __init__(
            self,
            hostname: str,
            frequency: float = -1.0,
            flags: int = 1,
            ur_cap_port: int = 50002,
            rt_priority: int = 0,
        ) -> None:
            connect(hostname)
            arm.script_running = True
            arm.calls.append(("RTDEControlInterface", hostname, frequency, flags, ur_cap_port))

        def isConnected(self) -> bool:
            return arm.connected

        def initPeriod(self) -> datetime.timedelta:
            return datetime.timedelta(seconds=arm.now())

        def waitPeriod(self, t_start: datetime.timedelta) -> None:
            arm.step()

        def speedJ(self, qd: list[float], acceleration: float = 0.5, time: float = 0.0) -> bool:
            arm.check()
            if len(qd) != 6:
                raise TypeError("speedJ(): qd must have 6 entries")
            if arm.safety_bits & 0b100 or not arm.script_running:
                return False
            arm.speedj.append((list(qd), acceleration, time))
            arm.target[:] = qd
            arm.acc = acceleration
            return True

        def speedStop(self, a: float = 10.0) -> bool:
            arm.stop_clocks.append(arm.clock)  # the attempt, also on a dead link
            arm.check()
            arm.calls.append(("speedStop", a))
            arm.target[:] = 0.0
            arm.acc = a
            return True

        def setWatchdog(self, min_frequency: float = 10.0) -> bool:
            arm.check()
            arm.calls.append(("setWatchdog", min_frequency))
            return True

        def kickWatchdog(self) -> bool:
            arm.check()
            arm.kicks += 1
            return True

        def zeroFtSensor(self) -> bool:
            arm.check()
            arm.bias[:] = arm.wrench_base
            arm.calls.append(("zeroFtSensor",))
            return True

        def stopScript(self) -> None:
            arm.script_running = False
            arm.calls.append(("stopScript",))

        def disconnect(self) -> None:
            arm.calls.append(("control.disconnect",))

    ctl = types.SimpleNamespace(RTDEControlInterface=RTDEControlInterface)
    rcv = types.SimpleNamespace(RTDEReceiveInterface=RTDEReceiveInterface)
    return ctl, rcv


def rotvec(R: np.ndarray) -> list[float]:
    """The rotation vector of R (for tcp_pose), θ < π."""
    c = max(min((np.trace(R) - 1.0) / 2.0, 1.0), -1.0)
    theta = math.acos(c)
    if theta < 1e-12:
        return [0.0, 0.0, 0.0]
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return (theta / (2.0 * math.sin(theta)) * v).tolist()
