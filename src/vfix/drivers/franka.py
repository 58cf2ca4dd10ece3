"""Franka (FR3) behind the driver contract, on pylibfranka (extra ``vfix[franka]``): the dynamic
laws.

What it does each period (1 kHz, paced by the robot; docs/hardware.md "Franka")::

    connect:        Robot(address, RealtimeConfig), set_collision_behavior(...), read_once()
    start:          active = start_torque_control()
    wait_and_read:  state, duration = active.readOnce()    (blocks until the next state)
                    q, q̇, τ_J, O_F_ext_hat_K, O_T_EE, EE_T_K from the state
    write:          active.writeOnce(Torques(τ_d − g(q)))
    safe_stop:      writeOnce(Torques(0), motion_finished = True); robot.stop()

**Gravity.** libfranka adds the robot's own gravity compensation to every torque command
(its torque interface takes τ "without gravity"; pylibfranka's joint-impedance example adds only
Coriolis). vfix's dynamic laws return τ_d with their model's gravity g(q) in it (n = Coriolis
+ gravity + friction, (17)/(39)), so the adapter sends τ_d − g(q) of the *vfix* model
(``model.gravity`` or ``gravity=``), exactly; friction stays in vfix's stage. At
:meth:`FrankaAdapter.start` the vfix g(q₀) is compared with libfranka's ``Model.gravity`` and
motion is refused if they differ by more than ``gravity_tolerance`` [N m] (a wrong load or a
wrong model).

**Wrench.** ``O_F_ext_hat_K`` is the estimated external wrench on the stiffness frame K, in
the base frame O, positive for the force the robot applies to the environment (libfranka's
``RobotState`` docs); the operator's force on the robot is its negative: ``wrench_sign = −1``,
the axes rotated by ``base_pose`` and the moment moved from K's origin to vfix's TCP by
``tcp_offset`` (vfix's TCP in K's axes [m]; K's pose is O_T_EE · EE_T_K from the state). It
is exactly zero near a singularity: such readings count as stale
(:attr:`RobotReading.wrench_age`).

**Deadlines.** ``readOnce`` returns the time since the previous read; ``period_index`` adds it
in periods, so a jump of m > 1 is m − 1 missed cycles (the runner counts them). libfranka
itself aborts the motion after too many (``communication_constraints_violation``): that
comes back as :class:`~vfix.errors.DeadlineMissed`; any other abort (a reflex: collision
thresholds, limits) as :class:`~vfix.errors.DriverError`. :meth:`FrankaAdapter.recover` runs
``automatic_error_recovery()`` only if ``max_recoveries`` allows it, counts and logs it.

There is no Franka on the machine the tests run on: ``tests/test_drivers_franka.py`` runs this
adapter against a stand-in of ``pylibfranka`` (tests/standins/), not a robot.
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
from vfix.errors import (
    ConfigurationError,
    ConnectionLost,
    DeadlineMissed,
    DriverError,
    StartupCheckFailed,
)

__all__ = [
    "DEFAULT_COLLISION_FORCE",
    "DEFAULT_COLLISION_TORQUE",
    "FR3_LIMITS",
    "FrankaAdapter",
    "FrankaRobot",
]

logger = logging.getLogger(__name__)

FR3_LIMITS = {
    "q_min": [-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159],
    "q_max": [2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159],
    "dq_max": [2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26],
    "ddq_max": [10.0] * 7,
    "tau_max": [87.0] * 4 + [12.0] * 3,
    "dtau_max": [1000.0] * 7,
}
"""Franka Research 3 joint limits (libfranka's fr3.urdf and rate_limiting.h: position [rad],
velocity [rad/s], acceleration [rad/s²], torque [N m], torque rate [N m/s])."""

DEFAULT_COLLISION_TORQUE = ([20.0] * 7, [40.0] * 7)
"""(lower, upper) joint torque thresholds [N m] of ``set_collision_behavior``: above the upper
one the robot stops with a reflex. Hand-guiding pushes; these are pylibfranka examples'
order of magnitude, below their 100 N m, to stop earlier on a real collision."""

DEFAULT_COLLISION_FORCE = ([20.0] * 6, [40.0] * 6)
"""(lower, upper) Cartesian force/torque thresholds [N, N m] of ``set_collision_behavior``."""

FRANKA_PERIOD = 0.001
"""libfranka's control period [s] (1 kHz)."""


def _frame(a: Any) -> np.ndarray:
    """A column-major 4×4 (16,) of libfranka as a (4, 4) matrix."""
    return np.asarray(a, dtype=np.float64).reshape(4, 4).T


class FrankaAdapter(RobotInterface):
    """A Franka arm through pylibfranka: joint torques at 1 kHz, the dynamic laws ((17), (39)).

    Args:
        address: the robot's IP address or host name (the FCI interface).
        model: the vfix :class:`~vfix.robot.Robot` the law runs on; its ``gravity(q)`` is
            subtracted from every command (libfranka adds its own).
        gravity: instead of ``model``, a callable g(q (7,)) -> (7,) [N m].
        base_pose: Franka's base frame O in vfix's world: None, a rotation (3, 3) or a
            placement (4, 4).
        tcp_offset: vfix's TCP point in the stiffness frame K's axes [m] (3,).
        ft_sensor: an external F/T sensor ``read(out (6,)) -> stamp [s]`` used instead of
            ``O_F_ext_hat_K``: its raw reading (minus the bias) goes to
            ``RobotReading.wrench_sensor`` and the controller's ``step_sensor``
            (``sensor_wrench``), which maps it through its model's sensor frame.
        collision_torque, collision_force: (lower, upper) thresholds of
            ``set_collision_behavior`` ((7,) [N m], (6,) [N, N m]).
        realtime: True: ``RealtimeConfig.kEnforce`` (libfranka refuses a non-real-time
            kernel); False: ``kIgnore`` (rehearsals only).
        gravity_tolerance: the largest |g_vfix(q₀) − g_franka(q₀)| [N m] :meth:`start`
            accepts (None: no check).
        max_recoveries: how many ``automatic_error_recovery()`` calls :meth:`recover` may make
            (0: none; the runner allows them).
        limits: the joint limits (default :data:`FR3_LIMITS`).
        backend: the ``pylibfranka`` module (None imports it; stand-ins for tests).
        clock: the clock of :attr:`RobotReading.wrench_age` [s].

    Raises:
        ConfigurationError: a bad argument.
    """

    name = "franka"
    hardware = True
    command_kinds = (CommandKind.TORQUE,)

    def __init__(
        self,
        address: str,
        *,
        model: Any = None,
        gravity: Callable[[np.ndarray], np.ndarray] | None = None,
        base_pose: Any = None,
        tcp_offset: Any = (0.0, 0.0, 0.0),
        ft_sensor: Callable[[np.ndarray], float] | None = None,
        collision_torque: tuple[Any, Any] = DEFAULT_COLLISION_TORQUE,
        collision_force: tuple[Any, Any] = DEFAULT_COLLISION_FORCE,
        realtime: bool = True,
        gravity_tolerance: float | None = 2.0,
        max_recoveries: int = 0,
        limits: JointLimits | None = None,
        backend: Any = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.address = str(address)
        if gravity is None and model is not None:
            gravity = model.gravity
        if gravity is not None and not callable(gravity):
            raise ConfigurationError(
                f"gravity must be a callable g(q) -> (7,), got {gravity!r}",
                name="gravity",
                value=gravity,
            )
        self._gravity = gravity
        self._collision = tuple(
            [float(x) for x in v]
            for v in (*collision_torque, *collision_force)  # lower/upper τ, lower/upper F
        )
        for v, n, what in zip(
            self._collision, (7, 7, 6, 6), ("torque", "torque", "force", "force"), strict=True
        ):
            if len(v) != n or not all(math.isfinite(x) and x > 0 for x in v):
                raise ConfigurationError(
                    f"collision {what} thresholds must be {n} numbers > 0, got {v!r}",
                    name=f"collision_{what}",
                    value=v,
                )
        if gravity_tolerance is not None and not gravity_tolerance > 0:
            raise ConfigurationError(
                f"gravity_tolerance must be > 0 or None, got {gravity_tolerance!r}",
                name="gravity_tolerance",
                value=gravity_tolerance,
            )
        if int(max_recoveries) < 0:
            raise ConfigurationError(
                f"max_recoveries must be >= 0, got {max_recoveries!r}",
                name="max_recoveries",
                value=max_recoveries,
            )
        self.realtime = bool(realtime)
        self.gravity_tolerance = gravity_tolerance
        self.max_recoveries = int(max_recoveries)
        self.recoveries = 0
        self._wrench = VendorWrench(-1.0, base_pose, tcp_offset)
        self._ext = ExternalFT(ft_sensor) if ft_sensor is not None else None
        self.sensor_wrench = self._ext is not None  # the contract: step_sensor converts
        self._limits = limits
        self._fl = backend
        self._fresh = WrenchFreshness(clock)
        self._robot: Any = None
        self._active: Any = None
        self._state: Any = None
        self._franka_model: Any = None
        self._q = np.zeros(7)
        self._tau = np.zeros(7)
        self._ticks = 0
        self._read_pending = False
        self._command_kind: CommandKind | None = None

    # ------------------------------------------------------------------ description
    @property
    def n_joints(self) -> int:
        """7."""
        return 7

    @property
    def period(self) -> float:
        """0.001 s (libfranka's 1 kHz)."""
        return FRANKA_PERIOD

    def joint_limits(self) -> JointLimits:
        """``limits`` or :data:`FR3_LIMITS`."""
        if self._limits is not None:
            return self._limits
        return JointLimits(**FR3_LIMITS, source="datasheet")

    def info(self) -> dict[str, object]:
        """Address, real-time mode, collision thresholds, recoveries for ``realtime.json``."""
        out = super().info()
        out.update(
            address=self.address,
            realtime=self.realtime,
            collision_behavior=[list(v) for v in self._collision],
            wrench_source="ft_sensor" if self._ext is not None else "O_F_ext_hat_K",
            tcp_offset=self._wrench.offset.tolist(),
            recoveries=self.recoveries,
            max_recoveries=self.max_recoveries,
        )
        return out

    # ------------------------------------------------------------------ life cycle
    def connect(self) -> None:
        """Connect (FCI), set the collision behaviour, read the state once, load libfranka's
        model (for the gravity check). Nothing moves.

        Raises:
            ConnectionLost: libfranka could not connect (its message is kept).
            MissingDependency: pylibfranka is not installed.
        """
        if self._fl is None:
            (self._fl,) = import_backend(("pylibfranka",), "franka", "the Franka adapter")
        fl = self._fl
        cfg = fl.RealtimeConfig.kEnforce if self.realtime else fl.RealtimeConfig.kIgnore
        try:
            self._robot = fl.Robot(self.address, cfg)
            self._robot.set_collision_behavior(*self._collision)
            self._state = self._robot.read_once()
            self._franka_model = self._robot.load_model()
        except (fl.NetworkException, fl.FrankaException, RuntimeError) as exc:
            self.close()
            raise ConnectionLost(
                f"could not connect to the Franka at {self.address!r}: "
                f"{str(exc).rstrip('.')}. Check the network, that FCI is enabled in Desk and "
                "the brakes are open (docs/hardware.md, Franka)",
                value=self.address,
            ) from exc
        self._fresh.reset()

    def start(self, kind: CommandKind) -> None:
        """Check gravity, enter torque control (``start_torque_control``).

        Raises:
            ConfigurationError: ``kind`` is VELOCITY, or no gravity model was given.
            StartupCheckFailed: vfix's g(q₀) and libfranka's differ by > gravity_tolerance.
            ConnectionLost: not connected.
        """
        kind = CommandKind.of(kind)
        if kind is not CommandKind.TORQUE:
            raise ConfigurationError(
                "the Franka adapter drives the dynamic laws only (joint torques); got command "
                f"kind {kind.value!r}: run a torque law, or a kinematic law on a UR "
                "(--robot ur:ADDRESS) or the simulated plant (--robot sim)",
                name="command_kind",
                value=kind.value,
            )
        if self._gravity is None:
            raise ConfigurationError(
                "the Franka adapter needs the vfix model's gravity (model= or gravity=): "
                "libfranka adds its own, so vfix sends τ_d − g(q)",
                name="gravity",
            )
        if self._robot is None:
            raise ConnectionLost(f"the Franka at {self.address!r} is not connected (start)")
        self.check_gravity()
        try:
            self._active = self._robot.start_torque_control()
        except (self._fl.ControlException, self._fl.CommandException, RuntimeError) as exc:
            raise self._fault(exc, "start_torque_control") from exc
        self._command_kind = kind
        self._read_pending = False

    def check_gravity(self) -> np.ndarray:
        """g_vfix(q) − g_franka(q) (7,) [N m] at the last state (libfranka's ``Model.gravity``
        uses the state's configured end effector and load).

        Raises:
            StartupCheckFailed: some |difference| > ``gravity_tolerance``.
        """
        state = self._state
        q = np.asarray(state.q, dtype=np.float64)
        g_vfix = np.asarray(self._gravity(q), dtype=np.float64).reshape(-1)
        g_franka = np.asarray(self._franka_model.gravity(state), dtype=np.float64)
        d = g_vfix - g_franka
        tol = self.gravity_tolerance
        if tol is not None and np.max(np.abs(d)) > tol:
            worst = int(np.argmax(np.abs(d)))
            raise StartupCheckFailed(
                f"vfix's gravity torques differ from libfranka's by {d[worst]:+.2f} N m at "
                f"joint {worst + 1} (tolerance {tol} N m; vfix {np.round(g_vfix, 2).tolist()}, "
                f"libfranka {np.round(g_franka, 2).tolist()}): check the model's end effector "
                "and load against the one set in Desk",
                value=d,
            )
        return d

    def _fault(self, exc: BaseException, where: str) -> DriverError:
        """The vfix error of a libfranka exception in ``where``."""
        fl = self._fl
        text = str(exc)
        if isinstance(exc, fl.NetworkException):
            return ConnectionLost(
                f"the link to the Franka at {self.address!r} dropped ({where}): {text}",
                value=self.address,
            )
        self._active = None
        self._command_kind = None
        if isinstance(exc, fl.RealtimeException):
            return DriverError(
                f"libfranka refused real-time control ({where}): {text}. It needs a real-time "
                "kernel and rtprio for the user with RealtimeConfig.kEnforce (docs/hardware.md, "
                "Franka); realtime=False (kIgnore) is for rehearsals only",
                value=text,
            )
        if "communication_constraints_violation" in text:
            return DeadlineMissed(
                f"libfranka aborted the motion for missed cycles ({where}): {text}. The loop "
                "did not hold 1 kHz (docs/hardware.md, Franka: real-time kernel, CPU)",
                value=text,
            )
        return DriverError(
            f"the Franka at {self.address!r} aborted the motion ({where}): {text}; "
            f"recoveries used {self.recoveries} of {self.max_recoveries}",
            value=text,
        )

    def wait_and_read(self, reading: RobotReading) -> None:
        """``readOnce()`` (blocks until the robot's next state) in torque control, else
        ``read_once()``; fill ``reading``.

        ``t`` is the state's ``time`` [s]; ``period_index`` adds ``readOnce``'s duration in
        periods (a jump of m > 1: m − 1 missed cycles).

        Raises:
            ConnectionLost: the link dropped.
            DeadlineMissed: libfranka aborted for missed cycles.
            DriverError: another abort (a reflex).
        """
        fl = self._fl
        if self._robot is None:
            raise ConnectionLost(f"the Franka at {self.address!r} is not connected (read)")
        try:
            if self._active is not None:
                state, duration = self._active.readOnce()
                ticks = max(round(duration.to_sec() / FRANKA_PERIOD), 1)
            else:
                state = self._robot.read_once()
                ticks = 1
        except (fl.ControlException, fl.NetworkException, RuntimeError) as exc:
            raise self._fault(exc, "readOnce") from exc
        self._state = state
        self._read_pending = True
        self._ticks += ticks
        reading.q[:] = state.q
        reading.dq[:] = state.dq
        reading.tau[:] = state.tau_J
        self._q[:] = reading.q
        if self._ext is not None:
            advanced = self._ext.sample(reading.wrench_sensor)
        else:
            R_k = None
            if self._wrench.has_offset:
                R_k = (_frame(state.O_T_EE) @ _frame(state.EE_T_K))[:3, :3]
            self._wrench.convert(state.O_F_ext_hat_K, R_k, reading.wrench)
            advanced = True
        reading.t = float(state.time.to_sec())
        reading.period_index = self._ticks
        reading.wrench_age = self._fresh.age(
            reading.wrench_sensor if self._ext is not None else reading.wrench, advanced
        )

    def write(self, command: np.ndarray) -> None:
        """``writeOnce(Torques(τ_d − g(q)))``, τ_d (7,) [N m] from the law, g of the vfix model
        at this period's q.

        Raises:
            ConfigurationError: not started, or ``command`` not 7 finite numbers.
            DeadlineMissed, DriverError, ConnectionLost: libfranka aborted.
        """
        if self._active is None or self._command_kind is not CommandKind.TORQUE:
            raise ConfigurationError(
                "FrankaAdapter.write before start(CommandKind.TORQUE)", name="command"
            )
        tau = self._tau
        tau[:] = command
        if not np.all(np.isfinite(tau)):
            raise ConfigurationError(
                f"Franka torque command must be 7 finite numbers [N m], got {tau.tolist()}",
                name="command",
                value=tau.copy(),
            )
        tau -= self._gravity(self._q)
        fl = self._fl
        try:
            self._active.writeOnce(fl.Torques(tau.tolist()))
        except (fl.ControlException, fl.NetworkException, RuntimeError) as exc:
            raise self._fault(exc, "writeOnce") from exc
        self._read_pending = False

    def safe_stop(self) -> None:
        """Zero torque with ``motion_finished`` (libfranka ends the motion; the robot holds
        itself, its gravity compensated), then ``robot.stop()``. Never raises."""
        active, self._active = self._active, None
        self._command_kind = None
        if active is not None:
            try:
                if not self._read_pending:
                    active.readOnce()
                stop = self._fl.Torques([0.0] * 7)
                stop.motion_finished = True
                active.writeOnce(stop)
            except Exception as exc:
                logger.warning("Franka zero-torque stop failed (%s); calling stop()", exc)
            self._read_pending = False
        if self._robot is not None:
            try:
                self._robot.stop()
            except Exception as exc:
                logger.warning("Franka stop() failed: %s", exc)

    def close(self) -> None:
        """Stop any motion and drop the connection. Idempotent."""
        if self._active is not None:
            self.safe_stop()
        self._robot = None
        self._franka_model = None

    def zero_wrench_bias(self) -> bool:
        """The external F/T sensor's bias, with the hand off the tool.

        Returns:
            True if zeroed; False without ``ft_sensor``: libfranka's ``O_F_ext_hat_K`` is a
            model-based estimate with no bias to zero (an offset at rest means the end effector
            or load set in Desk is wrong).
        """
        if self._ext is None:
            return False
        ok = self._ext.zero_bias()
        self._fresh.reset()
        return ok

    # ------------------------------------------------------------------ faults
    def recover(self) -> bool:
        """``automatic_error_recovery()`` after an abort (a reflex), if ``max_recoveries``
        allows another one; counted (:attr:`recoveries`) and logged. The runner decides
        whether to :meth:`start` again.

        Returns:
            True if the recovery ran, False if none is allowed (nothing is sent).

        Raises:
            DriverError: the recovery itself failed.
        """
        if self._robot is None or self.recoveries >= self.max_recoveries:
            logger.warning(
                "Franka error recovery not allowed (%d of %d used)",
                self.recoveries,
                self.max_recoveries,
            )
            return False
        self.recoveries += 1
        logger.warning(
            "Franka automatic_error_recovery (%d of %d)", self.recoveries, self.max_recoveries
        )
        try:
            self._robot.automatic_error_recovery()
            self._state = self._robot.read_once()
        except Exception as exc:
            raise DriverError(
                f"automatic_error_recovery on the Franka at {self.address!r} failed: {exc}",
                value=str(exc),
            ) from exc
        return True


FrankaRobot = FrankaAdapter
"""The name :mod:`vfix.drivers.contract` gives this adapter."""
