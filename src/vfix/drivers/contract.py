"""The robot-interface contract: what the real-time runner needs from a robot (real or simulated).

One control period k of a driver, paced by the robot (the vendor's clock) or by the wall clock
(the simulated plant, :mod:`vfix.drivers.sim`)::

    iface.wait_and_read(reading)   block until period k starts; fill q, q̇, the operator wrench
    cmd = controller.step(reading.q, reading.dq, reading.wrench, reading.t)
    iface.write(cmd)               τ_d [N m] (TORQUE) or q̇_ref [rad/s] (VELOCITY), (n,)

Units and frames are vfix's (docs/architecture.md, "Conventions"): SI units; joint vectors
(n,) in the robot's joint order; the operator wrench [f (3,) N; m (3,) N m] is the wrench the
operator's hand applies to the tool, in world (= robot base) axes, about the TCP point. An
adapter converts the vendor's values (UR's ``getActualTCPForce``, Franka's
``O_F_ext_hat_K``: frames, signs, reference points) into these before returning them; the
runner never converts.

Life cycle: ``connect()`` (open the link, read the state and the limits; nothing moves) →
``start(kind)`` (enter the control mode; a dry run never calls it) → periods of
``wait_and_read`` / ``write`` → ``safe_stop()`` (zero velocity / hold, within one period) →
``close()``. ``safe_stop`` and ``close`` may be called in any state and more than once.

Errors (all :class:`vfix.errors.DriverError`): ``wait_and_read`` raises
:class:`~vfix.errors.ConnectionLost` when the link drops; an adapter that knows the robot
aborted a motion (libfranka's ``communication_constraints_violation``) raises
:class:`~vfix.errors.DeadlineMissed`; a wrench reading that stopped updating is reported by
:attr:`RobotReading.wrench_age` (the runner's safety layer decides, :mod:`vfix.drivers.safety`).
"""

from __future__ import annotations

import abc
import enum
import math
from dataclasses import dataclass, field

import numpy as np

from vfix.errors import ConfigurationError

__all__ = ["CommandKind", "JointLimits", "RobotInterface", "RobotReading"]


class CommandKind(enum.Enum):
    """What :meth:`RobotInterface.write` takes.

    ``TORQUE``: desired joint torques τ_d (n,) [N m] on top of the robot's own gravity
    compensation where it has one (the dynamic laws, (17)/(39); ``command_mode == "torque"``).
    ``VELOCITY``: joint velocity references q̇_ref (n,) [rad/s] (the kinematic laws, (29)/(43);
    ``command_mode == "velocity"``).
    """

    TORQUE = "torque"
    VELOCITY = "velocity"

    @classmethod
    def of(cls, command_mode: str | CommandKind) -> CommandKind:
        """The kind of a controller's ``command_mode`` (``"torque"`` / ``"velocity"``).

        Raises:
            ConfigurationError: any other value.
        """
        if isinstance(command_mode, CommandKind):
            return command_mode
        try:
            return cls(str(command_mode))
        except ValueError:
            raise ConfigurationError(
                f"command_mode must be 'torque' or 'velocity', got {command_mode!r}",
                name="command_mode",
                value=command_mode,
            ) from None


def _vector(value: object, n: int, name: str, fill: float) -> np.ndarray:
    if value is None:
        return np.full(n, fill)
    a = np.array(value, dtype=np.float64).reshape(-1)
    if a.shape == (1,):
        a = np.full(n, a[0])
    if a.shape != (n,):
        raise ConfigurationError(
            f"joint limit {name} must have {n} entries, got shape {a.shape}", name=name, value=a
        )
    return a


@dataclass
class JointLimits:
    """The limits read from the robot (or its model), per joint (n,), SI units.

    Attributes:
        q_min, q_max: position limits [rad].
        dq_max: velocity limit [rad/s] (> 0).
        ddq_max: acceleration limit [rad/s²] (inf: not known).
        tau_max: torque limit [N m] (inf: not known).
        dtau_max: torque-rate limit [N m/s] (inf: not known; Franka 1000).
        source: where they come from (``"robot"``, ``"model"``, ``"datasheet"``).
    """

    q_min: np.ndarray
    q_max: np.ndarray
    dq_max: np.ndarray
    ddq_max: np.ndarray | None = None
    tau_max: np.ndarray | None = None
    dtau_max: np.ndarray | None = None
    source: str = "robot"

    def __post_init__(self) -> None:
        q_min = np.array(self.q_min, dtype=np.float64).reshape(-1)
        n = q_min.shape[0]
        self.q_min = q_min
        self.q_max = _vector(self.q_max, n, "q_max", math.inf)
        self.dq_max = _vector(self.dq_max, n, "dq_max", math.inf)
        self.ddq_max = _vector(self.ddq_max, n, "ddq_max", math.inf)
        self.tau_max = _vector(self.tau_max, n, "tau_max", math.inf)
        self.dtau_max = _vector(self.dtau_max, n, "dtau_max", math.inf)
        if not np.all(self.q_min < self.q_max):
            raise ConfigurationError(
                f"joint limits need q_min < q_max, got q_min={self.q_min.tolist()}, "
                f"q_max={self.q_max.tolist()}",
                name="q_min",
                value=self.q_min,
            )
        for name in ("dq_max", "ddq_max", "tau_max", "dtau_max"):
            v = getattr(self, name)
            if not np.all(v > 0):
                raise ConfigurationError(
                    f"joint limit {name} must be > 0, got {v.tolist()}", name=name, value=v
                )

    @property
    def n(self) -> int:
        """Joint count."""
        return int(self.q_min.shape[0])

    @classmethod
    def of_robot(cls, robot: object, source: str = "model") -> JointLimits:
        """The limits of a :class:`vfix.robot.Robot` model (``q_min``, ``q_max``, ``dq_max``,
        ``tau_max``)."""
        return cls(
            q_min=robot.q_min,  # type: ignore[attr-defined]
            q_max=robot.q_max,  # type: ignore[attr-defined]
            dq_max=robot.dq_max,  # type: ignore[attr-defined]
            tau_max=robot.tau_max,  # type: ignore[attr-defined]
            source=source,
        )

    def to_dict(self) -> dict[str, object]:
        """JSON-ready lists (inf as None)."""

        def lst(a: np.ndarray) -> list[float | None]:
            return [float(x) if math.isfinite(x) else None for x in a]

        return {
            "q_min": lst(self.q_min),
            "q_max": lst(self.q_max),
            "dq_max": lst(self.dq_max),
            "ddq_max": lst(self.ddq_max),  # type: ignore[arg-type]
            "tau_max": lst(self.tau_max),  # type: ignore[arg-type]
            "dtau_max": lst(self.dtau_max),  # type: ignore[arg-type]
            "source": self.source,
        }


@dataclass
class RobotReading:
    """One period's reading, preallocated once and filled in place by
    :meth:`RobotInterface.wait_and_read` (no allocation in the loop).

    Attributes:
        q: (n,) joint positions [rad].
        dq: (n,) joint velocities [rad/s].
        wrench: (6,) operator wrench [f N; m N m] on the tool, world (base) axes, about the TCP.
        wrench_sensor: (6,) the raw F/T reading [N; N m] in sensor axes about the sensor origin
            (logged as ``wrench_sensor``), NaN where the robot has no separate sensor.
        tau: (n,) measured joint torque [N m] (logged as ``tau``), NaN if not measured.
        t: monotonic time of the reading [s] (the robot's clock if it has one, else
            ``time.monotonic()``; only differences matter).
        wrench_age: age of the wrench reading at ``t`` [s] (0: fresh this period). An adapter
            whose wrench comes from a slower or separate source reports its age here.
        period_index: the robot's period counter at this reading (libfranka's ``duration``
            accumulated in periods, RTDE's sample count, the simulated plant's step count), or
            -1 if it has none. A jump of m > 1 means m − 1 periods were missed.
    """

    q: np.ndarray
    dq: np.ndarray
    wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))
    wrench_sensor: np.ndarray = field(default_factory=lambda: np.full(6, np.nan))
    tau: np.ndarray | None = None
    t: float = 0.0
    wrench_age: float = 0.0
    period_index: int = -1

    def __post_init__(self) -> None:
        self.q = np.ascontiguousarray(self.q, dtype=np.float64)
        n = self.q.shape[0]
        self.dq = np.ascontiguousarray(self.dq, dtype=np.float64)
        self.wrench = np.ascontiguousarray(self.wrench, dtype=np.float64)
        self.wrench_sensor = np.ascontiguousarray(self.wrench_sensor, dtype=np.float64)
        self.tau = (
            np.full(n, np.nan)
            if self.tau is None
            else np.ascontiguousarray(self.tau, dtype=np.float64)
        )
        for name, shape in (
            ("q", (n,)),
            ("dq", (n,)),
            ("wrench", (6,)),
            ("wrench_sensor", (6,)),
            ("tau", (n,)),
        ):
            got = getattr(self, name).shape
            if got != shape:
                raise ConfigurationError(
                    f"RobotReading.{name} must have shape {shape}, got {got}",
                    name=name,
                    value=got,
                )

    @classmethod
    def zeros(cls, n: int) -> RobotReading:
        """A reading for an n-joint arm (zeros; NaN for the unmeasured sensor and torques)."""
        return cls(q=np.zeros(n), dq=np.zeros(n))


class RobotInterface(abc.ABC):
    """A robot behind one small contract (module docstring): read, command, stop.

    Subclasses: :class:`vfix.drivers.sim.SimRobot` (the MuJoCo plant in real time),
    ``vfix.drivers.ur.URRobot`` (ur_rtde, VELOCITY at 500 Hz), ``vfix.drivers.franka.FrankaRobot``
    (pylibfranka, TORQUE at 1 kHz).

    Class attributes:
        name: a short name for logs (``"sim"``, ``"ur"``, ``"franka"``).
        hardware: True for a real robot: the safety layer then requires the explicit
            ``enable_motion`` (``--enable-motion``) before :meth:`start`.
        command_kinds: the :class:`CommandKind` values this robot accepts.
        sensor_wrench: False (default): :attr:`RobotReading.wrench` is filled (world axes about
            the TCP) and the runner calls the controller's ``step``. True: the robot carries
            the F/T sensor of the controller's robot model (its sensor frame) and fills
            :attr:`RobotReading.wrench_sensor` only; the runner hands that raw reading to the
            controller's ``step_sensor`` (which converts it inside its compiled sample, as
            ``vfix run`` does) and logs the converted wrench.
    """

    name: str = "robot"
    hardware: bool = True
    command_kinds: tuple[CommandKind, ...] = (CommandKind.TORQUE, CommandKind.VELOCITY)
    sensor_wrench: bool = False

    # ------------------------------------------------------------------ description
    @property
    @abc.abstractmethod
    def n_joints(self) -> int:
        """Joint count n (7 for Franka, 6 for UR)."""

    @property
    @abc.abstractmethod
    def period(self) -> float:
        """The control period [s] the robot paces (Franka 0.001, UR e-Series 0.002)."""

    @property
    def command_kind(self) -> CommandKind | None:
        """The control mode :meth:`start` entered (None before)."""
        return getattr(self, "_command_kind", None)

    @abc.abstractmethod
    def joint_limits(self) -> JointLimits:
        """The joint limits read from the robot (after :meth:`connect`)."""

    # ------------------------------------------------------------------ life cycle
    @abc.abstractmethod
    def connect(self) -> None:
        """Open the link and read the state; nothing moves.

        Raises:
            ConnectionLost: the robot does not answer.
        """

    @abc.abstractmethod
    def start(self, kind: CommandKind) -> None:
        """Enter the control mode ``kind`` (torque or velocity control); from now on every
        period wants a :meth:`write`. A dry run never calls it.

        Raises:
            ConfigurationError: ``kind`` not in :attr:`command_kinds`.
        """

    @abc.abstractmethod
    def wait_and_read(self, reading: RobotReading) -> None:
        """Block until the next period starts and fill ``reading`` in place.

        The vendor's pacing: libfranka ``readOnce``, RTDE ``initPeriod``/``waitPeriod``, the
        wall clock for the simulated plant. Before :meth:`start` it reads without pacing
        guarantees (a dry run's reads).

        Raises:
            ConnectionLost: the link dropped.
            DeadlineMissed: the robot aborted the motion because periods were missed.
        """

    @abc.abstractmethod
    def write(self, command: np.ndarray) -> None:
        """Send this period's command (n,) (τ_d [N m] or q̇_ref [rad/s], :attr:`command_kind`).

        Raises:
            ConnectionLost: the link dropped.
        """

    @abc.abstractmethod
    def safe_stop(self) -> None:
        """Stop within one period: zero velocity (VELOCITY: ``speedStop``/q̇_ref = 0) or hold
        (TORQUE: zero extra torque with the robot's damping / brakes). Never raises for a
        robot that is already stopped or disconnected."""

    @abc.abstractmethod
    def close(self) -> None:
        """Leave the control mode and close the link (idempotent)."""

    # ------------------------------------------------------------------ optional
    def zero_wrench_bias(self) -> bool:
        """Zero the F/T sensor's bias with the hand off the tool (UR ``zeroFtSensor``).

        Returns:
            True if the bias was zeroed, False if the robot cannot (the start-up check then
            reports it).
        """
        return False

    def info(self) -> dict[str, object]:
        """A JSON-ready description for the run's ``realtime.json`` (address, versions)."""
        return {"name": self.name, "hardware": self.hardware, "period": self.period}

    def __enter__(self) -> RobotInterface:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            self.safe_stop()
        finally:
            self.close()
