"""UR e-Series behind the driver contract, on ur_rtde (extra ``vfix[ur]``): the kinematic laws.

What it does each period (500 Hz, the e-Series RTDE rate; docs/hardware.md "UR e-Series")::

    start:          setWatchdog(watchdog)
    wait_and_read:  waitPeriod(t_start) (end of the previous period); t_start = initPeriod()
                    kickWatchdog()
                    q = getActualQ(), q̇ = getActualQd(), w = getActualTCPForce(),
                    t = getTimestamp(), getSafetyStatusBits()
    write:          speedJ(q̇_ref, acceleration, period)     (ur_rtde's speedj example)
    safe_stop:      speedStop(deceleration)
    close:          speedStop, stopScript, disconnect

The loop is ur_rtde's documented one (``t_start = initPeriod(); speedJ(...);
waitPeriod(t_start)``) cut at the read: the wait of period k closes the command of period k−1.

The wrench: ``getActualTCPForce`` is the payload-compensated external wrench at the TCP
configured on the controller (the point; PolyScope's TCP or ``setTcp``), in the controller's
base axes, the force applied to the tool (UR's RTDE guide "actual_TCP_force"; the ROS drivers
read it the same way). vfix's wrench is the operator's force on the tool in world axes about
vfix's TCP: the sign is kept (``wrench_sign=+1``), the axes rotated by ``base_pose`` and the
moment moved by ``tcp_offset`` (vfix's TCP in the controller TCP's axes [m]), read with
``getActualTCPPose`` when the offset is non-zero (:class:`vfix.drivers._vendor.VendorWrench`).
An external F/T sensor replaces it with ``ft_sensor`` (a callable; its raw reading goes to
the controller's ``step_sensor``, which maps it through the vfix model's sensor frame).

UR has no torque interface this adapter uses: :meth:`URAdapter.start` refuses
:attr:`CommandKind.TORQUE` (a dynamic law needs a Franka, ``franka:ADDRESS``, or the simulated
plant, ``sim``).

There is no UR on the machine the tests run on: ``tests/test_drivers_ur.py`` runs this adapter
against stand-ins of ``rtde_control``/``rtde_receive`` (tests/standins/), not a robot.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from vfix.drivers._vendor import ExternalFT, VendorWrench, WrenchFreshness, import_backend
from vfix.drivers.contract import CommandKind, JointLimits, RobotInterface, RobotReading
from vfix.errors import ConfigurationError, ConnectionLost, DriverError

__all__ = ["UR_E_SERIES_LIMITS", "URAdapter", "URRobot", "rotation_from_rotvec"]

logger = logging.getLogger(__name__)

UR_E_SERIES_LIMITS = {
    "q_min": [-2.0 * math.pi] * 6,
    "q_max": [2.0 * math.pi] * 6,
    # the tightest of the UR3e/5e/10e/16e datasheets: 120°/s on base and shoulder, 180°/s else
    "dq_max": [math.radians(120.0)] * 2 + [math.radians(180.0)] * 4,
}
"""Datasheet joint limits of the e-Series (±360° range; joint speeds [rad/s]); RTDE does not
report them. Pass ``limits=`` for a specific arm or the cell's safety configuration."""

SAFETY_STOP_BITS = 0b111_1111_1100
"""Bits 2-10 of ``getSafetyStatusBits`` (protective stop, recovery, safeguard stop, system /
robot / emergency stop, violation, fault, stopped due to safety): the robot is not moving
under our command."""

_SAFETY_BIT_NAMES = (
    "normal",
    "reduced",
    "protective stopped",
    "recovery",
    "safeguard stopped",
    "system emergency stopped",
    "robot emergency stopped",
    "emergency stopped",
    "violation",
    "fault",
    "stopped due to safety",
)


def rotation_from_rotvec(rx: float, ry: float, rz: float) -> np.ndarray:
    """R (3, 3) of the rotation vector (axis · angle [rad]) UR uses for a pose's orientation
    (Rodrigues: R = I + sin θ K + (1 − cos θ) K², K the unit axis' cross-product matrix)."""
    theta = math.sqrt(rx * rx + ry * ry + rz * rz)
    if theta < 1e-12:
        return np.eye(3)
    kx, ky, kz = rx / theta, ry / theta, rz / theta
    K = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
    return np.eye(3) + math.sin(theta) * K + (1.0 - math.cos(theta)) * (K @ K)


def safety_bits_text(bits: int) -> str:
    """The names of the set bits of ``getSafetyStatusBits``."""
    names = [name for i, name in enumerate(_SAFETY_BIT_NAMES) if bits >> i & 1]
    return ", ".join(names) or "none"


class URAdapter(RobotInterface):
    """A UR e-Series arm through ur_rtde: joint velocities q̇_ref [rad/s] by ``speedJ`` at
    ``frequency``; the kinematic laws ((29), (43)) only.

    Args:
        address: the robot's IP address or host name.
        frequency: the RTDE rate [Hz] (500 on the e-Series; the period is 1/frequency).
        acceleration: ``speedJ``'s joint acceleration [rad/s²] (leading axis): how fast the
            robot may follow a change of q̇_ref. Too low and the arm lags the law (which
            assumes q̇ = q̇_ref); it is also :attr:`JointLimits.ddq_max`, so the runner's
            acceleration limit and the robot's agree.
        deceleration: ``speedStop``'s deceleration [rad/s²] in :meth:`safe_stop`.
        base_pose: the controller's base frame in vfix's world: None (the same), a rotation
            (3, 3) or a placement (4, 4). With a URDF whose ``base_link`` is UR's (rotated π
            about z from the controller's base), pass ``rot_z(pi)``.
        tcp_offset: vfix's TCP point in the controller TCP's axes [m] (3,), from the TCP
            configured on the robot; (0, 0, 0) when they are the same point.
        wrench_sign: +1 (UR reports the force applied to the tool); −1 only if a check with
            a known push shows the opposite.
        ft_sensor: an external F/T sensor ``read(out (6,)) -> stamp [s]`` (raw, sensor axes
            about its origin) used instead of ``getActualTCPForce``: the adapter then fills
            ``RobotReading.wrench_sensor`` (minus the bias) and sets ``sensor_wrench``, and
            the controller maps it through its model's sensor frame (``step_sensor``).
        limits: the joint limits (default :data:`UR_E_SERIES_LIMITS`).
        watchdog: ur_rtde's communication watchdog [Hz] (``setWatchdog(min_frequency)`` at
            :meth:`start`, ``kickWatchdog()`` every period after): the controller stops the
            control script if the periods stop arriving (a dead PC or link). None: off.
        rt_priority: ur_rtde's receive/control thread priority (0: unchanged).
        backend: the two modules ``(rtde_control, rtde_receive)``; None imports ur_rtde's
            (stand-ins for tests: tests/standins/).
        clock: the clock of :attr:`RobotReading.wrench_age` [s] (``time.monotonic``).

    Raises:
        ConfigurationError: a bad argument.
    """

    name = "ur"
    hardware = True
    command_kinds = (CommandKind.VELOCITY,)

    def __init__(
        self,
        address: str,
        *,
        frequency: float = 500.0,
        acceleration: float = 5.0,
        deceleration: float = 10.0,
        base_pose: Any = None,
        tcp_offset: Any = (0.0, 0.0, 0.0),
        wrench_sign: float = 1.0,
        ft_sensor: Callable[[np.ndarray], float] | None = None,
        limits: JointLimits | None = None,
        watchdog: float | None = 50.0,
        rt_priority: int = 0,
        backend: tuple[Any, Any] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        for name, v in (
            ("frequency", frequency),
            ("acceleration", acceleration),
            ("deceleration", deceleration),
        ):
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ConfigurationError(f"{name} must be > 0, got {v!r}", name=name, value=v)
        if watchdog is not None and not (math.isfinite(watchdog) and 0 < watchdog <= frequency):
            raise ConfigurationError(
                f"watchdog must be in (0, frequency] [Hz] or None, got {watchdog!r}",
                name="watchdog",
                value=watchdog,
            )
        self.watchdog = watchdog
        self.address = str(address)
        self.frequency = float(frequency)
        self.acceleration = float(acceleration)
        self.deceleration = float(deceleration)
        self.rt_priority = int(rt_priority)
        self._wrench = VendorWrench(wrench_sign, base_pose, tcp_offset)
        self._ext = ExternalFT(ft_sensor) if ft_sensor is not None else None
        self.sensor_wrench = self._ext is not None  # the contract: step_sensor converts
        self._limits = limits
        self._backend = backend
        self._clock = clock
        self._fresh = WrenchFreshness(clock)
        self._ctl: Any = None
        self._rcv: Any = None
        self._t_start: Any = None
        self._last_stamp = -math.inf
        self._command_kind: CommandKind | None = None

    # ------------------------------------------------------------------ description
    @property
    def n_joints(self) -> int:
        """6."""
        return 6

    @property
    def period(self) -> float:
        """1 / frequency [s] (0.002 at 500 Hz)."""
        return 1.0 / self.frequency

    def joint_limits(self) -> JointLimits:
        """``limits`` or the e-Series datasheet's, with ``ddq_max`` = ``acceleration``."""
        if self._limits is not None:
            return self._limits
        return JointLimits(
            **UR_E_SERIES_LIMITS, ddq_max=[self.acceleration] * 6, source="datasheet"
        )

    def info(self) -> dict[str, object]:
        """Address, rate, conversion settings for ``realtime.json``."""
        out = super().info()
        out.update(
            address=self.address,
            frequency=self.frequency,
            acceleration=self.acceleration,
            wrench_source="ft_sensor" if self._ext is not None else "getActualTCPForce",
            watchdog=self.watchdog,
            tcp_offset=self._wrench.offset.tolist(),
            base_rotation=self._wrench.R_wb.tolist(),
        )
        return out

    # ------------------------------------------------------------------ life cycle
    def connect(self) -> None:
        """Open RTDE receive and control (the control script is uploaded: the robot must be
        in remote control; it holds still until :meth:`start`).

        Raises:
            ConnectionLost: ur_rtde could not connect (its message is kept).
            MissingDependency: ur_rtde is not installed.
        """
        if self._backend is None:
            self._backend = import_backend(("rtde_control", "rtde_receive"), "ur", "the UR adapter")
        rtde_control, rtde_receive = self._backend
        try:
            self._rcv = rtde_receive.RTDEReceiveInterface(
                self.address, self.frequency, [], False, False, self.rt_priority
            )
            self._ctl = rtde_control.RTDEControlInterface(
                self.address,
                self.frequency,
                rtde_control.RTDEControlInterface.FLAG_UPLOAD_SCRIPT,
                50002,
                self.rt_priority,
            )
        except RuntimeError as exc:
            self.close()
            raise ConnectionLost(
                f"could not connect to the UR at {self.address!r} (RTDE port 30004): {exc}. "
                "Check the network (ping), that the robot is on and in remote control mode "
                "(docs/hardware.md, UR e-Series)",
                value=self.address,
            ) from exc
        self._check_connected("connect")
        self._fresh.reset()

    def start(self, kind: CommandKind) -> None:
        """Enter speed control for ``kind`` = VELOCITY.

        Raises:
            ConfigurationError: ``kind`` is TORQUE (UR e-Series is driven by velocity here).
            ConnectionLost: not connected.
        """
        kind = CommandKind.of(kind)
        if kind is not CommandKind.VELOCITY:
            raise ConfigurationError(
                "the UR adapter drives the kinematic laws only (joint velocities by speedJ); "
                f"got command kind {kind.value!r}. A dynamic (torque) law needs a Franka "
                "(--robot franka:ADDRESS) or the simulated plant (--robot sim); ur_rtde's "
                "directTorque (PolyScope >= 5.26 per ur_rtde) is not used by vfix",
                name="command_kind",
                value=kind.value,
            )
        self._check_connected("start")
        if self.watchdog is not None:
            try:
                self._ctl.setWatchdog(self.watchdog)
            except RuntimeError as exc:
                raise ConnectionLost(
                    f"setWatchdog on the UR at {self.address!r} failed: {exc}", value=self.address
                ) from exc
        self._command_kind = kind
        self._t_start = None

    def _check_connected(self, where: str) -> None:
        ok = False
        try:
            ok = (
                self._rcv is not None
                and self._ctl is not None
                and bool(self._rcv.isConnected())
                and bool(self._ctl.isConnected())
            )
        except RuntimeError:
            ok = False
        if not ok:
            raise ConnectionLost(
                f"the RTDE connection to the UR at {self.address!r} is down ({where})",
                value=self.address,
            )

    def wait_and_read(self, reading: RobotReading) -> None:
        """End the previous period (``waitPeriod``), start this one (``initPeriod``), read.

        ``t`` is the controller's time stamp [s], ``period_index`` = round(t / period);
        ``wrench_age`` grows while the time stamp does not move (no new RTDE package) or the
        wrench is exactly zero.

        Raises:
            ConnectionLost: RTDE is down.
            DriverError: the robot is stopped by its safety system (protective stop, e-stop,
                ...; the message names the bits).
        """
        pacer = self._ctl if self._ctl is not None else self._rcv
        try:
            if self._t_start is not None:
                pacer.waitPeriod(self._t_start)
            self._t_start = pacer.initPeriod()
            self._check_connected("read")
            if self._command_kind is not None and self.watchdog is not None:
                self._ctl.kickWatchdog()
            rcv = self._rcv
            reading.q[:] = rcv.getActualQ()
            reading.dq[:] = rcv.getActualQd()
            stamp = float(rcv.getTimestamp())
            bits = int(rcv.getSafetyStatusBits())
            advanced = stamp > self._last_stamp
            self._last_stamp = stamp
            if self._ext is not None:
                advanced = self._ext.sample(reading.wrench_sensor)
            else:
                R_tcp = None
                if self._wrench.has_offset:
                    pose = rcv.getActualTCPPose()
                    R_tcp = rotation_from_rotvec(pose[3], pose[4], pose[5])
                self._wrench.convert(rcv.getActualTCPForce(), R_tcp, reading.wrench)
        except RuntimeError as exc:
            raise ConnectionLost(
                f"RTDE read from the UR at {self.address!r} failed: {exc}", value=self.address
            ) from exc
        reading.t = stamp
        reading.period_index = round(stamp / self.period)
        reading.wrench_age = self._fresh.age(
            reading.wrench_sensor if self._ext is not None else reading.wrench, advanced
        )
        if bits & SAFETY_STOP_BITS:
            raise DriverError(
                f"the UR at {self.address!r} is stopped by its safety system (safety status "
                f"bits {bits:#05x}: {safety_bits_text(bits)}); clear it on the pendant",
                value=bits,
            )

    def write(self, command: np.ndarray) -> None:
        """``speedJ(q̇_ref, acceleration, period)``, q̇_ref (6,) [rad/s].

        Raises:
            ConfigurationError: not started, or ``command`` not 6 finite numbers.
            ConnectionLost: RTDE is down or the control script stopped (``speedJ`` False).
        """
        if self._command_kind is not CommandKind.VELOCITY:
            raise ConfigurationError(
                "URAdapter.write before start(CommandKind.VELOCITY)", name="command"
            )
        cmd = command.tolist() if isinstance(command, np.ndarray) else list(command)
        if len(cmd) != 6 or not all(math.isfinite(c) for c in cmd):
            raise ConfigurationError(
                f"UR joint velocity command must be 6 finite numbers [rad/s], got {cmd!r}",
                name="command",
                value=cmd,
            )
        try:
            ok = self._ctl.speedJ(cmd, self.acceleration, self.period)
        except RuntimeError as exc:
            raise ConnectionLost(
                f"speedJ to the UR at {self.address!r} failed: {exc}", value=self.address
            ) from exc
        if not ok:
            self._check_connected("speedJ")
            raise ConnectionLost(
                f"the UR at {self.address!r} refused speedJ (the control script is not "
                "running: protective stop, or the program was stopped on the pendant)",
                value=self.address,
            )

    def safe_stop(self) -> None:
        """``speedStop(deceleration)``: the robot decelerates on its own controller from the
        next RTDE package on (within one period); :meth:`write` is refused until
        :meth:`start`. Never raises."""
        if self._ctl is None:
            return
        try:
            self._ctl.speedStop(self.deceleration)
        except Exception as exc:  # a dead link: the robot's own watchdog stops it
            logger.warning("UR speedStop failed (%s); the controller stops on its own", exc)
        self._command_kind = None  # no speedJ until start() again
        self._t_start = None

    def close(self) -> None:
        """Stop speed mode, stop the control script (``stopScript``; servo mode is never
        entered, so no ``servoStop``), disconnect both interfaces. Idempotent."""
        ctl, rcv = self._ctl, self._rcv
        self._ctl = self._rcv = None
        self._command_kind = None
        if ctl is not None:
            for call in (lambda: ctl.speedStop(self.deceleration), ctl.stopScript, ctl.disconnect):
                try:
                    call()
                except Exception as exc:
                    logger.debug("UR close: %s", exc)
        if rcv is not None:
            try:
                rcv.disconnect()
            except Exception as exc:
                logger.debug("UR close: %s", exc)

    # ------------------------------------------------------------------ optional
    def zero_wrench_bias(self) -> bool:
        """``zeroFtSensor()`` (or the external sensor's bias) with the hand off the tool.

        Returns:
            True if zeroed.
        """
        if self._ext is not None:
            ok = self._ext.zero_bias()
        else:
            if self._ctl is None:
                return False
            try:
                ok = bool(self._ctl.zeroFtSensor())
            except RuntimeError as exc:
                logger.warning("UR zeroFtSensor failed: %s", exc)
                return False
        self._fresh.reset()
        return ok


URRobot = URAdapter
"""The name :mod:`vfix.drivers.contract` gives this adapter."""
